"""Realtime factor of S0's coupled case alone and with two CPU-bound processes beside it.

    python bench/bench_busy.py [--quick] [--repeats N] [--out PATH]

The run is ``flexdyn run`` of the shipped ``s0`` study reduced to its ``coupled_composite``
case (a scenario file ``extends = "s0"`` with ``[s0_study] cases = ["coupled_composite"]`` and
plots off; ``--quick``: 1 s of simulated time instead of the shipped 10 s), each run a fresh
process after one warm-up run that fills numba's cache, so every timed run loads its kernels
from the cache (default environment, no thread variables set). The figure is the case's
``realtime_factor`` in metrics.json (simulated time / wall time of the case, post-processing
included, compilation excluded). Phases: ``alone`` (median of ``--repeats`` runs), then
``busy``: the same runs while two ``python -c "while True: pass"`` processes spin (started
before, killed after, by their pids). Also recorded per run: the process's wall and CPU time
(``resource.getrusage`` of the child), and the load average before and after each phase.

Target (quiet machine): with the two spinning processes the realtime factor
falls by at most 2x, i.e. ``ratio_alone_over_busy`` <= 2. Writes ``bench/results/busy.json``.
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

RESULTS = Path(__file__).resolve().parent / "results" / "busy.json"
CASE = "coupled_composite"
MAX_RATIO = 2.0


def scenario_text(duration: float | None) -> str:
    """The s0 study with only the coupled_composite case (and ``duration`` if given)."""
    lines = ['extends = "s0"', "[outputs]", "plots = false", "[s0_study]",
             f'cases = ["{CASE}"]']
    if duration is not None:
        lines.append(f"duration = {duration!r}")
    return "\n".join(lines) + "\n"


def run_once(scenario: Path, out: Path) -> dict:
    """One ``flexdyn run`` in a fresh process: the case's realtime factor and the process's
    wall and CPU time."""
    env = {k: v for k, v in os.environ.items() if k != "FLEXDYN_FAST"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-P", "-m", "flexdyn.cli", "run", str(scenario),
                           "--out", str(out), "--no-progress"], cwd=out.parent, env=env,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"flexdyn run failed ({proc.returncode}): {proc.stderr[-3000:]}")
    doc = json.loads((out / "metrics.json").read_text())
    case = doc["cases"][CASE]
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"realtime_factor": case["realtime_factor"], "case_wall_time_s": case["wall_time_s"],
            "status": case["status"], "compile_time_s": doc["run"]["compile_time_s"],
            "process_wall_s": wall, "process_cpu_s": cpu}


def phase(scenario: Path, tmp: Path, name: str, repeats: int) -> dict:
    load0 = os.getloadavg()
    runs = [run_once(scenario, tmp / f"{name}{i}") for i in range(repeats)]
    return {"runs": runs, "load_avg_before": load0, "load_avg_after": os.getloadavg(),
            "realtime_factor_median": statistics.median(r["realtime_factor"] for r in runs),
            "process_wall_s_median": statistics.median(r["process_wall_s"] for r in runs),
            "process_cpu_s_median": statistics.median(r["process_cpu_s"] for r in runs)}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 s of simulated time")
    parser.add_argument("--repeats", type=int, default=3, help="runs per phase (median)")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    duration = 1.0 if args.quick else None
    doc: dict = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                             "cpu_count": os.cpu_count()},
                 "date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick,
                 "case": CASE, "duration_s": duration if duration is not None else "shipped",
                 "repeats": args.repeats}
    with tempfile.TemporaryDirectory(prefix="flexdyn-bench-busy-") as name:
        tmp = Path(name)
        scenario = tmp / "s0-coupled-composite.toml"
        scenario.write_text(scenario_text(duration))
        doc["warm_up"] = run_once(scenario, tmp / "warm")  # fills numba's cache if cold
        doc["alone"] = phase(scenario, tmp, "alone", args.repeats)
        spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
                    for _ in range(2)]
        try:
            time.sleep(1.0)
            doc["busy"] = phase(scenario, tmp, "busy", args.repeats)
        finally:
            for p in spinners:
                p.kill()
                p.wait()
    doc["ratio_alone_over_busy"] = (doc["alone"]["realtime_factor_median"]
                                    / doc["busy"]["realtime_factor_median"])
    doc["acceptance"] = {"max_ratio": MAX_RATIO,
                         "holds": doc["ratio_alone_over_busy"] <= MAX_RATIO}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps({k: doc[k] for k in ("ratio_alone_over_busy", "acceptance")}, indent=2))
    print(f"alone {doc['alone']['realtime_factor_median']:.3g}x, busy "
          f"{doc['busy']['realtime_factor_median']:.3g}x real time; written to {args.out}")
    return doc


if __name__ == "__main__":
    main()
