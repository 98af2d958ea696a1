"""Speed of the object-space reduced model: the S0 study's ``slow_ctc`` case (and, for the
record, one S3 case).

    python bench/bench_object_space.py [--quick] [--out PATH]

``slow_ctc`` runs exactly as ``flexdyn run s0`` runs it (:func:`flexdyn.studies.s0.runner.
simulate_slow` with the shipped ``s0`` scenario's model, gains, reference, Heun at
``slow_dt`` = 1 ms, output every 1 ms, 10 s; ``--quick``: 2 s), after a warm-up run that loads
the compiled kernels from numba's cache (compilation is reported apart and excluded, as in
metrics.json). Three timed runs; per run the case's ``realtime_factor`` metric (what
metrics.json reports: simulated time / integration wall time), the whole case's factor
(``case_realtime_factor``: simulated time / wall time of the whole ``simulate_slow`` call, post-
processing included), wall and CPU time, the load average before and after, and the path
(``compiled`` or ``reference``). JSON keys for the acceptance (at least 50x):
``slow_ctc.realtime_factor_median`` and ``slow_ctc.case_realtime_factor_median``; the CPU-time
figure ``slow_ctc.cpu_realtime_factor_median`` (simulated time / CPU time) is the one to read on
a busy machine. ``--reference`` adds the same case on the Python path (one run) for the ratio.

The S3 case ``adaptive_position_only`` (plant: the planar assembly, controller in Python) is
timed once over 0.5 s after a 10 ms warm-up (``s3.adaptive_position_only``) to record where
it stands.

Writes ``bench/results/object_space.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results" / "object_space.json"


def _slow_parts() -> tuple:
    from flexdyn.scenario.loader import load_scenario
    from flexdyn.sim.integrators import IntegratorSettings
    from flexdyn.studies.s0.laws import ObjectComputedTorque, S0Reference
    from flexdyn.studies.s0.model import s0_model

    sc = load_scenario("s0")
    st = sc.data["s0_study"]
    model = s0_model(mass=0.68, length=0.45, gravity=tuple(sc.data["world"]["gravity"]))
    ctc = ObjectComputedTorque(model, S0Reference(amplitude=st["amplitude"],
                                                  offset_y=st["offset_y"]),
                               Kp=st["Kp"], Kv=st["Kv"])
    return model, ctc, st, IntegratorSettings


def _timed(fn: object) -> tuple[object, float, float, tuple[float, float, float]]:
    load = os.getloadavg()
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0, load


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--reference", action="store_true",
                        help="also time slow_ctc on the Python path (one run)")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    import flexdyn.studies.s0.runner as s0r
    from flexdyn.sim.integrators import single_threaded_blas

    model, ctc, st, Settings = _slow_parts()
    T = 2.0 if args.quick else float(st["duration"])
    settings = Settings("heun", st["slow_dt"], T, st["output_dt"])
    X0 = st["pose0"]
    warm = s0r.simulate_slow(model, ctc, X0, Settings("heun", st["slow_dt"], 0.01,
                                                      st["output_dt"]), False)
    runs = []
    for _ in range(3):
        res, wall, cpu, load = _timed(lambda: s0r.simulate_slow(model, ctc, X0, settings, False))
        sim = res.metrics["simulated_time_s"]
        runs.append({"realtime_factor": res.metrics["realtime_factor"],
                     "case_realtime_factor": sim / wall, "cpu_realtime_factor": sim / cpu,
                     "wall_s": wall, "cpu_s": cpu, "loadavg_before": load,
                     "loadavg_after": os.getloadavg(), "path": res.path,
                     "compile_time_s": res.metrics["compile_time_s"],
                     "settle_time_s": res.metrics["settle_time_s"],
                     "rmse_x_m": res.metrics["rmse_x_m"],
                     "energy_balance_rel": res.metrics["energy_balance_rel"]})
    slow = {"simulated_time_s": T, "integrator": "heun", "dt_s": st["slow_dt"],
            "output_dt_s": st["output_dt"], "warmup_compile_time_s":
            warm.metrics["compile_time_s"], "runs": runs}
    for key in ("realtime_factor", "case_realtime_factor", "cpu_realtime_factor"):
        slow[f"{key}_median"] = statistics.median(r[key] for r in runs)
    if args.reference:
        res, wall, cpu, load = _timed(lambda: s0r.simulate_slow(model, ctc, X0, settings, False,
                                                                compiled=False))
        slow["reference"] = {"realtime_factor": res.metrics["realtime_factor"],
                             "cpu_realtime_factor": T / cpu, "wall_s": wall, "cpu_s": cpu,
                             "loadavg_before": load, "path": res.path}
        slow["compiled_over_reference_cpu"] = slow["cpu_realtime_factor_median"] / (T / cpu)

    # one S3 case for the record (planar-assembly plant, Python controller)
    import flexdyn.studies.s3.runner as s3r
    from flexdyn.scenario.loader import load_scenario

    sc3 = load_scenario("s3")
    m3, reg, cfg = s3r.build_s3(sc3)
    s3_T = 0.5
    sim3 = sc3.data["simulation"]
    with single_threaded_blas():
        s3r.run_case(m3, reg, cfg, "adaptive_position_only",  # warm-up: kernels loaded
                     Settings("rk4", sim3["dt"], 0.01, sim3["output_dt"]))
        st3 = Settings("rk4", sim3["dt"], s3_T, sim3["output_dt"])
        res, wall, cpu, load = _timed(lambda: s3r.run_case(m3, reg, cfg,
                                                           "adaptive_position_only", st3))
    s3 = {"adaptive_position_only": {"simulated_time_s": s3_T,
                                     "realtime_factor": res.metrics["realtime_factor"],
                                     "cpu_realtime_factor": s3_T / cpu, "wall_s": wall,
                                     "cpu_s": cpu, "loadavg_before": load, "path": res.path,
                                     "compile_time_s": res.metrics["compile_time_s"]}}
    doc = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                       "cpu_count": os.cpu_count()},
           "date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick,
           "slow_ctc": slow, "s3": s3,
           "targets": {"realtime_factor_min": 50.0}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps(doc, indent=2))
    return doc


if __name__ == "__main__":
    main()
