"""Real-time factor of ``dual-arm-3d-beam`` (two UR5 + a flexible tube in 3-D, RK4 at 0.25 ms,
5 s) on the compiled spatial path and on the numpy reference path.

    python bench/bench_spatial.py [--repeats 3] [--reference-duration 0.25] [--out PATH]

Compiled ("after"): ``flexdyn run dual-arm-3d-beam`` as a user runs it (subprocess, default
environment, warm numba cache: one short warm-up run first), ``repeats`` times; the median of
metrics.json's ``realtime_factor`` (post-processing included, compilation excluded), the wall
and compile times, and the child's CPU time (``resource.getrusage``; on a shared machine wall
time at full load is CPU time divided by the CPU share). Reference ("before"): the same
scenario with ``analysis.path = "reference"`` (the numpy path: each body's ``terms`` from
Python, KKT and projection in numpy, the Python RK4 loop), in-process over
``reference_duration`` seconds only (the 5-s run takes minutes; its per-step cost is
stationary), once. The load average is recorded before and after; ``speedup_wall`` and
``speedup_cpu`` compare the two per simulated second. Writes ``bench/results/spatial.json``.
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

RESULTS = Path(__file__).resolve().parent / "results" / "spatial.json"
SCENARIO = "dual-arm-3d-beam"


def _cli() -> list[str]:
    return [sys.executable, "-m", "flexdyn.cli"]


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def compiled_runs(repeats: int) -> dict:
    """``repeats`` CLI runs of the shipped scenario (after a short warm-up run)."""
    from flexdyn.runners.assembly import run_assembly
    from flexdyn.scenario.loader import load_scenario

    # warm numba's on-disk cache (shared with the CLI processes)
    run_assembly(load_scenario(SCENARIO).with_overrides({"simulation.duration": 0.01,
                                                         "outputs.plots": False}),
                 progress=False)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            out = Path(tmp) / f"run{k}"
            cpu0 = _child_cpu()
            t0 = time.perf_counter()
            proc = subprocess.run(_cli() + ["run", SCENARIO, "--out", str(out),
                                            "--no-progress"], cwd=tmp, capture_output=True,
                                  text=True)
            wall = time.perf_counter() - t0
            if proc.returncode != 0:
                raise RuntimeError(proc.stderr)
            m = json.loads((out / "metrics.json").read_text())["cases"]["main"]
            runs.append({"realtime_factor": m["realtime_factor"],
                         "wall_time_s": m["wall_time_s"],
                         "compile_time_s": m["compile_time_s"],
                         "path": m.get("path"), "process_wall_s": wall,
                         "process_cpu_s": _child_cpu() - cpu0,
                         "max_constraint_residual_m": m["max_constraint_residual_m"],
                         "energy_balance_rel": m["energy_balance_rel"],
                         "load": os.getloadavg()})
    rtf = [r["realtime_factor"] for r in runs]
    return {"runs": runs, "realtime_factor_median": statistics.median(rtf),
            "simulated_s": 5.0}


def reference_run(duration: float) -> dict:
    from flexdyn.runners.assembly import run_assembly
    from flexdyn.scenario.loader import load_scenario

    sc = load_scenario(SCENARIO).with_overrides({"simulation.duration": duration,
                                                 "outputs.plots": False,
                                                 "analysis.path": "reference"})
    cpu0 = time.process_time()
    res = run_assembly(sc, progress=False)["main"]
    cpu = time.process_time() - cpu0
    m = res.metrics
    return {"duration_s": duration, "realtime_factor": m["realtime_factor"],
            "wall_time_s": m["wall_time_s"], "process_cpu_s": cpu, "path": m["path"],
            "load": os.getloadavg()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--reference-duration", type=float, default=0.25)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    load0 = os.getloadavg()
    after = compiled_runs(args.repeats)
    before = reference_run(args.reference_duration)
    wall_after = statistics.median(r["wall_time_s"] for r in after["runs"]) / 5.0
    cpu_after = statistics.median(r["process_cpu_s"] for r in after["runs"]) / 5.0
    out = {"scenario": SCENARIO, "python": sys.version.split()[0],
           "machine": platform.machine(), "cpus": os.cpu_count(),
           "load_before": load0, "load_after": os.getloadavg(),
           "compiled": after, "reference": before,
           "speedup_wall": (before["wall_time_s"] / before["duration_s"]) / wall_after,
           "speedup_cpu": (before["process_cpu_s"] / before["duration_s"]) / cpu_after,
           "note": "compiled: CLI runs, median of repeats; reference: in-process, short run; "
                   "speedup_cpu compares CPU seconds per simulated second (the compiled "
                   "process's CPU includes start-up and scenario set-up)"}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps({k: out[k] for k in ("speedup_wall", "speedup_cpu")}
                     | {"rtf_compiled": after["realtime_factor_median"],
                        "rtf_reference": before["realtime_factor"],
                        "load": out["load_after"]}))


if __name__ == "__main__":
    main()
