"""Speed of a user-built system that no study ships: ``dual-panda-tube`` (two Panda arms holding
an aluminium tube in 3-D, RK4 at 0.25 ms, welds projected every step), the shipped model
unchanged, the duration shortened (``--duration``, default 0.25 s of the shipped 2 s).

Per repeat (after one warm-up run that fills the numba cache): the run's ``realtime_factor`` as
metrics.json reports it (simulated time over the wall time of the integration loop, compilation
excluded), the CPU-time ratio of the loop (simulated time over the process CPU time of the whole
``Scenario.run``, setup included: less sensitive to the other processes on the machine), the
``path`` taken (``compiled`` or ``reference``), the weld residual; ``blas``: the BLAS pools'
thread counts inside the integrator's single-thread limit; ``cpu_breakdown``: CPU
microseconds per part (``bench_spatial.cpu_breakdown``). The median of the repeats is
compared with the floor (5x real time). The load average is recorded at start and end.
Writes bench/results/user_system.json.

Run: .venv/bin/python bench/bench_user_system.py [--duration 0.25] [--repeats 3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

from threadpoolctl import threadpool_info

import flexdyn

ROOT = Path(__file__).resolve().parents[1]
NAME = "dual-panda-tube"
FLOOR = 5.0  # realtime factor (acceptance floor)
TARGET = 20.0


def one_run(duration: float, out: Path) -> dict:
    sc = flexdyn.load_scenario(NAME).with_overrides({"simulation.duration": duration,
                                                     "outputs.plots": False})
    c0, w0 = time.process_time(), time.perf_counter()
    run = sc.run(out=out)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    res = run["main"]
    m = res.metrics
    return {"realtime_factor": m["realtime_factor"], "loop_wall_s": m["wall_time_s"],
            "compile_time_s": m["compile_time_s"], "run_wall_s": wall, "run_cpu_s": cpu,
            "cpu_realtime_factor": m["simulated_time_s"] / cpu,
            "path": getattr(res, "path", None),
            "max_constraint_residual_m": m["max_constraint_residual_m"],
            "max_constraint_residual_rad": m["max_constraint_residual_rad"],
            "energy_balance_rel": m["energy_balance_rel"],
            "rhs_calls": m.get("rhs_calls")}


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.25, help="simulated time per run [s]")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "user_system.json")
    ap.add_argument("--quick", action="store_true", help="one repeat of 0.1 s (checks the bench)")
    args = ap.parse_args()
    if args.quick:
        args.duration, args.repeats = 0.1, 1
    doc: dict = {"machine": {"platform": platform.platform(),
                             "python": platform.python_version(), "cpus": os.cpu_count()},
                 "date": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
                 "scenario": NAME, "duration_s": args.duration,
                 "load_average_start": os.getloadavg()}
    with tempfile.TemporaryDirectory() as tmp:
        warm = one_run(min(args.duration, 0.01), Path(tmp) / "warm")
        doc["warmup_compile_time_s"] = warm["compile_time_s"]
        runs = [one_run(args.duration, Path(tmp) / f"r{k}") for k in range(args.repeats)]
    from flexdyn.sim.integrators import single_threaded_blas

    with single_threaded_blas():  # the limit the integration loop runs under
        doc["blas"] = [{k: i.get(k) for k in ("internal_api", "user_api", "num_threads")}
                       for i in threadpool_info()]
    doc["runs"] = runs
    from bench_spatial import cpu_breakdown

    doc["cpu_breakdown"] = cpu_breakdown(NAME, args.duration)
    rtf = statistics.median(r["realtime_factor"] for r in runs)
    doc["realtime_factor_median"] = rtf
    doc["cpu_realtime_factor_median"] = statistics.median(r["cpu_realtime_factor"]
                                                          for r in runs)
    doc["path"] = sorted({r["path"] for r in runs})
    doc["floor"], doc["target"] = FLOOR, TARGET
    doc["meets_floor"] = rtf >= FLOOR
    doc["load_average_end"] = os.getloadavg()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps(doc, indent=2))
    return doc


if __name__ == "__main__":
    main()
