"""Speed of the S0 study's coupled_composite case and of one composite control tick.

    python bench/bench_s0.py [--quick] [--out PATH]

Runs exactly the study's code path (:func:`flexdyn.studies.s0.runner.simulate_coupled` with
the shipped ``s0`` scenario's coupled integrator (etd2 at 1 ms, the compiled closed loop
``integrate_compiled``), 1 kHz zero-order-hold CTC, fast law at every stage), with 4
fixed-interface beam modes, for 10 s (``--quick``: 1 s), after a 10 ms warm-up run (kernels
loaded from numba's cache, as in the study where coupled_composite follows coupled_ctc), and
writes ``bench/results/s0.json``: simulated / wall time (the study's own ``realtime_factor``
metric of that run), the run's tracking and vibration metrics (so a fast but wrong run
shows), and the median wall time of one composite tick
(``CooperativeComposite.__call__``: chord CTC + boundary fast law, compiled kernel) over 3000
calls at varying states. Targets:
coupled_composite >= 50x real time (must >= 10x); tick <= 20 us (must <= 50 us).

Cases as a user runs them (``cases`` in the JSON; ``--cases-only`` runs only these): the
shipped ``s0-passive`` (``flexdyn run s0-passive``) and the ``s0`` study's ``coupled_composite``
case alone (``flexdyn run`` of a file extending ``s0`` with ``cases = ["coupled_composite"]``),
each in a fresh process after one warm-up run (numba cache warm), 3 runs (``--quick``: 1):
``realtime_factor`` as metrics.json reports it (median ``realtime_factor_median``), the child
processes' CPU seconds (``cpu_s``, loading and post-processing included) and the machine load
before each run. Floors: s0-passive >= 20x (target 50x), coupled_composite >= 20x
(target 50x), quiet machine.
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

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "s0.json"


COMPOSITE_ONLY = 'extends = "s0"\n\n[s0_study]\ncases = ["coupled_composite"]\n'


def _run_case(target: str, out: Path) -> dict:
    """One ``flexdyn run TARGET`` in a fresh process: its metrics (every case), wall and CPU
    seconds of the child, and the load average before the run."""
    load = os.getloadavg()
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "flexdyn.cli", "run", target, "--out", str(out),
                           "--no-progress"], capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise RuntimeError(f"flexdyn run {target} failed: {proc.stderr[-2000:]}")
    doc = json.loads((out / "metrics.json").read_text())
    return {"cases": doc["cases"], "process_wall_s": wall,
            "cpu_s": (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime),
            "load_avg": load}


def bench_cases(runs: int) -> dict:
    """The user-facing cases (module docstring): realtime factors from metrics.json."""
    keep = ("realtime_factor", "wall_time_s", "compile_time_s", "simulated_time_s",
            "energy_balance_rel", "max_constraint_residual_m", "max_constraint_residual_rad",
            "path", "fused_steps", "rhs_calls", "rmse_x_m", "vibration_suppressed_time_s")
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        comp = Path(tmp) / "s0-composite-only.toml"
        comp.write_text(COMPOSITE_ONLY)
        for label, target, case in (("s0_passive", "s0-passive", "main"),
                                    ("coupled_composite", str(comp), "coupled_composite")):
            _run_case(target, Path(tmp) / f"{label}-warm")  # warm the numba cache
            rows = [_run_case(target, Path(tmp) / f"{label}-{i}") for i in range(runs)]
            metrics = [{k: r["cases"][case].get(k) for k in keep} for r in rows]
            rtf = [m["realtime_factor"] for m in metrics]
            out[label] = {"realtime_factor_median": statistics.median(rtf),
                          "realtime_factor_runs": rtf,
                          "cpu_s_runs": [r["cpu_s"] for r in rows],
                          "process_wall_s_runs": [r["process_wall_s"] for r in rows],
                          "load_avg_runs": [r["load_avg"] for r in rows],
                          "metrics_first_run": metrics[0]}
    out["floors"] = {"s0_passive": 20.0, "coupled_composite": 20.0}
    out["targets"] = {"s0_passive": 50.0, "coupled_composite": 50.0}
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--cases-only", action="store_true")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    cases = bench_cases(1 if args.quick else 3)
    if args.cases_only:
        doc = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                           "cpu_count": os.cpu_count(), "load_avg": os.getloadavg()},
               "date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick,
               "cases": cases}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(doc, indent=2) + "\n")
        print(json.dumps(doc, indent=2))
        return doc
    import flexdyn.studies.s0.runner as s0r
    from flexdyn.scenario.loader import load_scenario
    from flexdyn.studies.s0.laws import CompositeMeasurement, CooperativeComposite

    sc = load_scenario("s0")
    st = sc.data["s0_study"]
    sc.data["beams"][0]["modes"] = 4
    parts = s0r.build_s0(sc)
    law = CooperativeComposite(parts["ctc"], parts["coupled_fast"], distribution=st["distribution"])
    T = 1.0 if args.quick else 10.0
    # warm-up: load the compiled kernels from numba's cache (a one-time cost per process, as in
    # the study, where coupled_composite runs after coupled_ctc)
    s0r.simulate_coupled(parts["asm"], parts["beam"], parts["fb"], parts["hold"].q, law,
                         s0r.coupled_settings(st, 0.01), st["control_rate_hz"], True,
                         parts["hold"].tau, parts["model"], False)
    settings = s0r.coupled_settings(st, T)
    res = s0r.simulate_coupled(parts["asm"], parts["beam"], parts["fb"], parts["hold"].q, law,
                               settings, st["control_rate_hz"], True, parts["hold"].tau,
                               parts["model"], False)
    keep = ("realtime_factor", "wall_time_s", "simulated_time_s", "settle_time_s",
            "rmse_x_m", "rmse_y_m", "rmse_theta_rad", "vibration_suppressed_time_s",
            "energy_balance_rel", "max_constraint_residual_m", "control_ticks", "beam_modes",
            "rhs_calls", "jacobian_evals", "newton_iterations_mean", "linearizations",
            "fused_steps")
    run = {k: res.metrics[k] for k in keep if k in res.metrics}
    run.update(status=res.status, integrator=settings.method, dt_s=settings.dt)
    # tick: states around the hold, new reference time each call
    q0 = parts["hold"].q
    bs = parts["asm"].slices["beam"]
    rng = np.random.default_rng(7)
    m = CompositeMeasurement(q0[:6].copy(), np.zeros(6), float(q0[bs][2]), np.zeros(4))
    law(0.0, m)  # compile / warm up
    reps = 300 if args.quick else 3000
    states = q0[:6] + 1e-3 * rng.standard_normal((reps, 6))
    rates = 0.1 * rng.standard_normal((reps, 6))
    samples = []
    for k in range(reps):
        m.q, m.qd = states[k], rates[k]
        t0 = time.perf_counter()
        law(1e-3 * k, m)
        samples.append(time.perf_counter() - t0)
    doc = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                       "cpu_count": os.cpu_count(), "load_avg": os.getloadavg()},
           "date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick,
           "coupled_composite": run,
           "composite_tick_median_s": statistics.median(samples),
           "composite_tick_p90_s": float(np.percentile(samples, 90)),
           "cases": cases,
           "targets": {"realtime_factor_target": 50.0, "realtime_factor_min": 10.0,
                       "tick_target_s": 20e-6, "tick_max_s": 50e-6}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps(doc, indent=2))
    return doc


if __name__ == "__main__":
    main()
