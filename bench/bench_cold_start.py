"""Cold-cache start of ``flexdyn run s0``, the same run from the warm cache, and start-up times.

    python bench/bench_cold_start.py [--quick] [--repeats N] [--out PATH]

Cold: each repetition points ``NUMBA_CACHE_DIR`` at a fresh empty temporary folder (numba then
reads and writes kernels only there: :mod:`flexdyn.jit` keeps its package-wide stamp in that
location too; the user's own cache is neither read nor touched), runs ``flexdyn run s0`` (the
whole shipped study; ``--quick``: ``[s0_study] duration = 0.5`` through a file that extends
``s0``, the compile work is the same) in a fresh process and records metrics.json's
``run.compile_time_s`` and ``run.wall_time_s`` and the process's wall and CPU time. Warm: a
second fresh process with the same cache folder runs the same file; every kernel is loaded
from the cache, so its ``compile_time_s`` is ~0. Start-up: ``flexdyn --help`` and ``flexdyn
list`` in fresh processes (wall and CPU, median of ``--repeats``).

Target (quiet machine): cold ``compile_time_s`` <= 40 s and the cold process
finishes within 60 s (``cold.compile_time_s_median``, ``cold.process_wall_s_median``); warm
``compile_time_s`` ~ 0 (``warm.compile_time_s_median``); ``startup.help.wall_s_median`` and
``startup.list.wall_s_median`` target 0.3 s. Writes ``bench/results/cold_start.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results" / "cold_start.json"
TARGETS = {"compile_time_s_max": 40.0, "cold_process_wall_s_max": 60.0,
           "startup_wall_s_target": 0.3}


def timed(cmd: list[str], cwd: Path, env: dict[str, str]) -> tuple[subprocess.CompletedProcess,
                                                                     float, float]:
    """Run ``cmd``; (process, wall [s], CPU [s] of the child, user + system)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return proc, wall, cpu


def base_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("FLEXDYN_FAST", "NUMBA_CACHE_DIR")}


def flexdyn_run(target: str, out: Path, cache: Path) -> dict:
    env = dict(base_env(), NUMBA_CACHE_DIR=str(cache))
    proc, wall, cpu = timed([sys.executable, "-P", "-m", "flexdyn.cli", "run", target, "--out",
                             str(out), "--no-progress"], out.parent, env)
    if proc.returncode != 0:
        raise SystemExit(f"flexdyn run failed ({proc.returncode}): {proc.stderr[-3000:]}")
    doc = json.loads((out / "metrics.json").read_text())
    return {"compile_time_s": doc["run"]["compile_time_s"],
            "wall_time_s": doc["run"]["wall_time_s"], "status": doc["status"],
            "process_wall_s": wall, "process_cpu_s": cpu,
            "cache_files": sum(1 for _ in cache.rglob("*.nbi"))}


def summary(runs: list[dict], keys: tuple[str, ...]) -> dict:
    return {"runs": runs, **{f"{k}_median": statistics.median(r[k] for r in runs) for k in keys}}


def startup(args: list[str], repeats: int, cwd: Path) -> dict:
    runs = []
    for _ in range(repeats):
        proc, wall, cpu = timed([sys.executable, "-P", "-m", "flexdyn.cli", *args], cwd,
                                base_env())
        if proc.returncode != 0:
            raise SystemExit(f"flexdyn {' '.join(args)} failed: {proc.stderr[-2000:]}")
        runs.append({"wall_s": wall, "cpu_s": cpu})
    return summary(runs, ("wall_s", "cpu_s"))


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="s0 with [s0_study] duration = 0.5 s, one cold/warm pair")
    parser.add_argument("--repeats", type=int, default=None,
                        help="cold/warm pairs (default 3, --quick 1); start-up runs: 3")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    repeats = args.repeats if args.repeats is not None else (1 if args.quick else 3)
    doc: dict = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                             "cpu_count": os.cpu_count()},
                 "date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick,
                 "repeats": repeats, "load_avg_start": os.getloadavg(), "targets": TARGETS}
    cold, warm = [], []
    with tempfile.TemporaryDirectory(prefix="flexdyn-bench-cold-") as name:
        tmp = Path(name)
        target = "s0"
        if args.quick:
            target = str(tmp / "s0-short.toml")
            Path(target).write_text('extends = "s0"\n[s0_study]\nduration = 0.5\n')
        doc["scenario"] = "s0" if not args.quick else "s0 with [s0_study] duration = 0.5"
        for i in range(repeats):
            cache = tmp / f"numba-cache-{i}"
            cache.mkdir()
            cold.append(flexdyn_run(target, tmp / f"cold{i}", cache))
            warm.append(flexdyn_run(target, tmp / f"warm{i}", cache))
        keys = ("compile_time_s", "wall_time_s", "process_wall_s", "process_cpu_s")
        doc["cold"] = summary(cold, keys)
        doc["warm"] = summary(warm, keys)
        doc["startup"] = {"help": startup(["--help"], 3, tmp), "list": startup(["list"], 3, tmp)}
    doc["load_avg_end"] = os.getloadavg()
    doc["acceptance"] = {
        "cold_compile_time_s_le_40": doc["cold"]["compile_time_s_median"]
        <= TARGETS["compile_time_s_max"],
        "cold_finishes_within_60_s": doc["cold"]["process_wall_s_median"]
        <= TARGETS["cold_process_wall_s_max"],
        "warm_compiles_nothing": all(r["compile_time_s"] < 0.05 for r in warm),
        "help_within_0_3_s": doc["startup"]["help"]["wall_s_median"]
        <= TARGETS["startup_wall_s_target"],
        "list_within_0_3_s": doc["startup"]["list"]["wall_s_median"]
        <= TARGETS["startup_wall_s_target"]}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps({k: doc[k] for k in ("acceptance",)}, indent=2))
    print(f"cold: compile {doc['cold']['compile_time_s_median']:.3g} s, process "
          f"{doc['cold']['process_wall_s_median']:.3g} s; warm: compile "
          f"{doc['warm']['compile_time_s_median']:.3g} s; --help "
          f"{doc['startup']['help']['wall_s_median']:.3g} s, list "
          f"{doc['startup']['list']['wall_s_median']:.3g} s; written to {args.out}")
    return doc


if __name__ == "__main__":
    main()
