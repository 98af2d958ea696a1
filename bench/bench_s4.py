"""Run time of study S4 (acceptance: the whole study, every group, under 5 minutes on the
2-core machine): ``flexdyn run s4`` through the Python API (``Scenario.run(out=...)``: every
case, the metrics, time series and plots written to a temporary folder, as the CLI does).

Recorded: the total wall and CPU time (this process; BLAS runs one thread) with the load
average before and after; per case its own ``wall_time_s`` and ``realtime_factor`` from the
metrics (the simulation part of a case, as the runner reports it) and the harness's wall and
CPU time of the whole case (``case_wall_s``, ``case_cpu_s``: set-up, linearisations and
post-processing included; measured by wrapping the study's per-case call); per group the sums;
the writing of outputs and plots (``write_wall_s``, ``write_cpu_s``: total minus the cases).

``--quick`` runs one group (``--group``, default ``spatial``) three times and reports medians;
the default runs the whole study once (``--repeat N`` for medians of N). ``--set KEY=VALUE``
(VALUE as JSON) overrides scenario keys, e.g. the test fixture's shortened control runs.
Numba kernels are compiled on first use and cached on disk: run once beforehand for a warm
cache (``compile_time_s``: the compile time the cases report, summed).

Run: .venv/bin/python bench/bench_s4.py [--quick] [--repeat N] [--out PATH]
Writes bench/results/s4.json (``--quick``: s4_quick.json). Acceptance figure: key
``total_wall_s`` (median over the repeats) against ``target_wall_s`` = 300.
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

import flexdyn.studies.s4.runner as s4r
from flexdyn.scenario.loader import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def _one_run(overrides: dict) -> dict:
    """One run of the study; per-case wall and CPU times from a wrapper of the runner's
    per-case loop."""
    timing: dict[str, dict] = {}
    original = s4r.run_cases

    def timed_cases(cases, one):  # noqa: ANN001, ANN202
        def timed(case):  # noqa: ANN001, ANN202
            w, c = time.perf_counter(), time.process_time()
            try:
                return one(case)
            finally:
                timing[case] = {"case_wall_s": time.perf_counter() - w,
                                "case_cpu_s": time.process_time() - c}
        return original(cases, timed)

    sc = load_scenario("s4").with_overrides(overrides) if overrides else load_scenario("s4")
    load0 = os.getloadavg()
    s4r.run_cases = timed_cases
    w0, c0 = time.perf_counter(), time.process_time()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            run = sc.run(out=Path(tmp) / "s4", progress=False)
            pngs = sorted(p.name for p in (Path(tmp) / "s4").glob("*.png"))
    finally:
        s4r.run_cases = original
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    cases = {}
    for case, res in run.cases.items():
        m = res.metrics
        cases[case] = {"status": res.status, "wall_time_s": m.get("wall_time_s"),
                       "realtime_factor": m.get("realtime_factor"),
                       "simulated_time_s": m.get("simulated_time_s"),
                       "compile_time_s": m.get("compile_time_s"), **timing.get(case, {})}
    groups: dict[str, dict] = {}
    for case, v in cases.items():
        g = groups.setdefault(case.split("/")[0], {"cases": 0, "case_wall_s": 0.0,
                                                   "case_cpu_s": 0.0})
        g["cases"] += 1
        g["case_wall_s"] += v.get("case_wall_s", 0.0)
        g["case_cpu_s"] += v.get("case_cpu_s", 0.0)
    return {"total_wall_s": wall, "total_cpu_s": cpu,
            "write_wall_s": wall - sum(v.get("case_wall_s", 0.0) for v in cases.values()),
            "write_cpu_s": cpu - sum(v.get("case_cpu_s", 0.0) for v in cases.values()),
            "load_avg_before": list(load0), "load_avg_after": list(os.getloadavg()),
            "cases": cases, "groups": groups, "figures": pngs}


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one group, medians of 3")
    ap.add_argument("--group", default="spatial", help="the --quick group")
    ap.add_argument("--repeat", type=int, default=None, help="runs (default 1; --quick 3)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override, VALUE as JSON")
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    overrides = {k: json.loads(v) for k, v in (s.split("=", 1) for s in a.set)}
    if a.quick:
        overrides.setdefault("s4.groups", [a.group])
    repeat = a.repeat or (3 if a.quick else 1)
    runs = [_one_run(overrides) for _ in range(repeat)]
    med = {k: statistics.median(r[k] for r in runs)
           for k in ("total_wall_s", "total_cpu_s", "write_wall_s", "write_cpu_s")}
    best = min(runs, key=lambda r: abs(r["total_wall_s"] - med["total_wall_s"]))
    slowest = sorted(best["cases"].items(), key=lambda kv: -kv[1].get("case_cpu_s", 0.0))
    doc = {"machine": {"cpu": platform.processor() or platform.machine(),
                       "python": platform.python_version(), "cores": os.cpu_count()},
           "what": "flexdyn run s4 (Scenario.run with outputs and plots), "
                   + (f"group {overrides['s4.groups']}" if "s4.groups" in overrides
                      else "every group"),
           "overrides": overrides, "repeats": repeat,
           "compile_time_s": sum(v.get("compile_time_s") or 0.0 for v in best["cases"].values()),
           **med, "cpu_over_wall": med["total_cpu_s"] / med["total_wall_s"],
           "target_wall_s": 300.0,
           # the target is for the whole study; a one-group run does not decide it
           "under_target": None if "s4.groups" in overrides or "s4.cases" in overrides
           else med["total_wall_s"] < 300.0,
           "load_avg_before": [r["load_avg_before"] for r in runs],
           "load_avg_after": [r["load_avg_after"] for r in runs],
           "totals_wall_s": [r["total_wall_s"] for r in runs],
           "totals_cpu_s": [r["total_cpu_s"] for r in runs],
           "groups": best["groups"], "slowest_cases_cpu": [c for c, _ in slowest[:8]],
           "cases": best["cases"], "figures": best["figures"]}
    out = a.out or ROOT / "bench" / "results" / ("s4_quick.json" if a.quick else "s4.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1, default=float) + "\n")
    print(json.dumps({k: doc[k] for k in ("what", "total_wall_s", "total_cpu_s",
                                          "under_target", "groups")}, indent=1, default=float))
    return doc


if __name__ == "__main__":
    main()
