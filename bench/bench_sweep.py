"""Throughput of ``flexdyn sweep`` on a LocalCluster and the per-task overhead of Dask.

    python bench/bench_sweep.py [--points N] [--duration S] [--out PATH]

64 points (``--points``) of ``s0-arm-swing`` at 2 s (``--duration``; the points differ in the
joint damping) run with 1 and then 2 worker processes (one thread each), each on a fresh
LocalCluster after the client's numba warm-up; writes ``bench/results/sweep.json``: per worker
count the wall time of the sweep (first submission to last row), points per second, the median
run time of one point (``wall_time_s`` of the rows) and the median per-task overhead of Dask:
on the one-worker cluster, where tasks run back to back, the gap between one task's end and the
next task's start on the worker (scheduling, serialisation of the task and its row, the row's
trip to the client). Targets (quiet machine): 2 workers >= 1.7x the single-worker
throughput; median overhead <= 50 ms and <= 10 % of one run. The load average is recorded:
on a shared 2-core machine the ratio measures the other load as much as the sweep.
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

RESULTS = Path(__file__).resolve().parent / "results" / "sweep.json"

SWEEP = """
[sweep]
name = "bench-swing"
scenario = "s0-arm-swing"
metrics = ["main.energy_balance_rel", "main.max_joint_torque_nm"]
[sweep.fixed]
"simulation.duration" = {duration}
"outputs.plots" = false
[space]
kind = "grid"
[[parameters]]
path = "robots[name=arm].damping"
name = "damping"
range = [0.0, 0.5]
num = {points}
"""


def one(workers: int, sweep_file: Path, tmp: Path) -> dict:
    from flexdyn.sweep.runner import run_sweep

    t0 = time.perf_counter()
    run = run_sweep(sweep_file, tmp / f"w{workers}", workers=workers, warm=workers == 1,
                    progress=False, dashboard=False)
    df = run.frame
    assert (df["status"] == "ok").all(), df[df["status"] != "ok"]["reason"].tolist()
    span = float(df["finished_at"].max() - df["started_at"].min())
    out = {"workers": workers, "points": len(df), "total_wall_s": time.perf_counter() - t0,
           "sweep_wall_s": span, "points_per_s": len(df) / span,
           "median_point_s": float(df["wall_time_s"].median()),
           "compile_time_s_max": float(df["compile_time_s"].max())}
    if workers == 1:
        d = df.sort_values("started_at")
        gaps = (d["started_at"].to_numpy()[1:] - d["finished_at"].to_numpy()[:-1])
        out["median_overhead_s"] = float(statistics.median(gaps))
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=64)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "bench.toml"
        f.write_text(SWEEP.format(duration=args.duration, points=args.points))
        r1 = one(1, f, Path(tmp))
        r2 = one(2, f, Path(tmp))
    ratio = r2["points_per_s"] / r1["points_per_s"]
    doc = {"bench": "sweep", "scenario": "s0-arm-swing", "duration_s": args.duration,
           "points": args.points, "one_worker": r1, "two_workers": r2,
           "throughput_ratio": ratio,
           "median_overhead_s": r1["median_overhead_s"],
           "overhead_fraction_of_run": r1["median_overhead_s"] / r1["median_point_s"],
           "targets": {"throughput_ratio_min": 1.7, "overhead_s_max": 0.05,
                       "overhead_fraction_max": 0.10},
           "reduced": (args.points, args.duration) != (64, 2.0),
           "note": ("" if (args.points, args.duration) == (64, 2.0) else
                    f"reduced from the issue's 64 points at 2 s to {args.points} points at "
                    f"{args.duration:g} s: the shared machine was too loaded") + (
                    "; load average above the core count: the 2-worker ratio measures the "
                    "other load as much as the sweep" if load0[0] > (os.cpu_count() or 1)
                    else ""),
           "loadavg_before": load0, "loadavg_after": os.getloadavg(),
           "cpu_count": os.cpu_count(), "python": platform.python_version(),
           "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps({k: doc[k] for k in ("throughput_ratio", "median_overhead_s",
                                          "overhead_fraction_of_run", "loadavg_before")}))
    return doc


if __name__ == "__main__":
    main()
