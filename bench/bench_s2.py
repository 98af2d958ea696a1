"""Speed of the S2 study's cases: realtime factor of each closed-loop run.

    python bench/bench_s2.py [--quick] [--out PATH]

Runs every distinct simulation of the shipped ``s2`` scenario (``flexdyn run s2 --case ...``:
the arm cases on the scene ``two_obstacles``, whose closed loop is the same on every scene, and
``platform_free``, ``libration``) through :func:`flexdyn.scenario.runner.run_scenario`, 3 times
each (``--quick``: once), and writes ``bench/results/s2.json``: per case the median of the
study's own ``realtime_factor`` metric (simulated time / integration wall time),
``cpu_realtime_factor`` (simulated time / process CPU seconds of the whole case, its
post-processing included), the wall and CPU seconds and the load average before each run.
Acceptance (issue 15): ``realtime_factor_median`` >= 1 for every case except ``libration``,
quiet machine (``all_but_libration_min`` holds the smallest).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results" / "s2.json"
CASES = ("two_obstacles/rigid_pd", "two_obstacles/flex_pd", "two_obstacles/flex_pd_1pct",
         "two_obstacles/flt_4hz", "two_obstacles/flt_5hz_z05", "platform_free", "libration")


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    from flexdyn.scenario.loader import load_scenario
    from flexdyn.scenario.runner import run_scenario

    base = load_scenario("s2")
    runs = 1 if args.quick else 3
    out: dict = {}
    for case in CASES:
        rows = []
        for _ in range(runs):
            load = os.getloadavg()
            c0, w0 = time.process_time(), time.perf_counter()
            res = run_scenario(base.with_overrides({"s2.cases": [case]}), progress=False)[case]
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            rows.append({"realtime_factor": res.metrics["realtime_factor"],
                         "cpu_realtime_factor": res.metrics["simulated_time_s"] / cpu,
                         "cpu_s": cpu, "wall_s": wall, "load_avg": load,
                         "simulated_time_s": res.metrics["simulated_time_s"],
                         "status": res.status})
        out[case] = {"realtime_factor_median": statistics.median(r["realtime_factor"]
                                                                for r in rows),
                     "cpu_realtime_factor_median": statistics.median(r["cpu_realtime_factor"]
                                                                    for r in rows),
                     "runs": rows}
        print(case, out[case]["realtime_factor_median"], out[case]["cpu_realtime_factor_median"],
              flush=True)
    doc = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                       "cpu_count": os.cpu_count(), "load_avg": os.getloadavg()},
           "date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick, "cases": out,
           "all_but_libration_min": min(v["realtime_factor_median"] for k, v in out.items()
                                        if k != "libration"),
           "floor": 1.0}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    return doc


if __name__ == "__main__":
    main()
