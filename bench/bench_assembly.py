"""Time per step of the S0 coupled system (two S0 arms welded to the flexible S0 beam, 2, 4 and
8 fixed-interface modes) and per call of the object-space (rigid-beam) model.

    python bench/bench_assembly.py [--quick] [--out PATH]

Writes ``bench/results/assembly.json``: for each mode count the median wall time of one RK4
step with projection (4 stages + projection) and of one stage, the highest frequency of the
beam's own basis (free interface: an upper bound of the assembly's, whose interface slopes are
tied to the arms) with the RK4 step it would need (omega_max h < 2.8), and the real-time factors
at that step and at s0-passive's 0.2 ms; plus the object-space model's ``terms`` and
``accelerations``. Both backends of the planar assembly and floating beam are timed: the
default compiled one ("numba", the top-level numbers) and the numpy reference
(``reference_numpy``); ``rhs_parts_us`` splits the compiled rhs (evaluate, constrained_dynamics,
one arm's Pinocchio terms). ``flexarm`` times ``FlexArmSystem.rhs`` of the two-link flexible
arm (3 modes per link) for both backends.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "assembly.json"


def _backend(backend: str) -> None:
    """New FloatingBeam / Assembly objects default to ``backend``."""
    from flexdyn.assembly import planar
    from flexdyn.beam import floating

    floating.DEFAULT_BACKEND = backend
    planar.DEFAULT_BACKEND = backend


def s0_coupled(n_modes: int, backend: str = "numba"):  # noqa: ANN201
    from flexdyn.scenario.assembly_runner import build_assembly
    from flexdyn.scenario.loader import load_scenario

    _backend(backend)
    try:
        sc = load_scenario("s0-passive")
        sc.data["beams"][0]["modes"] = n_modes
        asm, q0, info = build_assembly(sc)
    finally:
        _backend("numba")
    return asm, q0, info["beams"]["beam"]


def min_time(fn, number: int = 200, repeat: int = 50) -> float:  # noqa: ANN001
    """Best mean over short windows [s]: robust to other processes on a shared machine."""
    fn()
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t) / number)
    return best


def flexarm_rhs(backend: str, reps: int) -> dict:
    from flexdyn.flexarm import FlexArm, FlexArmSystem

    _backend(backend)
    try:
        arm = FlexArm(Path(__file__).resolve().parents[1] / "urdf" / "two_link_flexible.urdf",
                      n_modes=3)
    finally:
        _backend("numba")
    system = FlexArmSystem(arm)
    x = system.initial_state(np.r_[0.3, -0.5, np.full(arm.nd, 1e-3), np.zeros(arm.nm)],
                             np.r_[0.2, 0.1, np.zeros(arm.nd), np.zeros(arm.nm)])
    return {"nv": arm.nv, "rhs_s_median": median_time(lambda: system.rhs(0.0, x), reps),
            "rhs_s_min": min_time(lambda: system.rhs(0.0, x))}


def median_time(fn, repeats: int) -> float:  # noqa: ANN001
    fn()
    samples = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t)
    return statistics.median(samples)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    from flexdyn.assembly import object_space as osm
    from flexdyn.assembly import planar
    from flexdyn.assembly.planar import AssemblySystem
    from flexdyn.rigid import arm as A
    from flexdyn.sim.integrators import rk4_step

    reps = 20 if args.quick else 200
    rows = {}
    for n in (2, 4, 8):
        timings = {}
        for backend in ("numpy", "numba"):
            asm, q0, fb = s0_coupled(n, backend)
            system = AssemblySystem(asm)
            x = np.concatenate([q0, np.zeros(asm.nv), [0.0, 0.0]])
            x[asm.nv + 9:asm.nv + 9 + fb.n] = 1e-3  # some modal velocity: a generic state
            x = system.project(0.0, x)  # ... made consistent with the welds (as after any step)

            def step(system=system, x=x) -> None:
                y = rk4_step(system.rhs, 0.0, x, 2e-4, lambda a, b: a + b)
                system.project(0.0, y)

            q, v = x[:asm.nv].copy(), x[asm.nv:2 * asm.nv].copy()
            tau = np.zeros(asm.nv)
            arm_body = asm.bodies[0]
            sl = asm.slices[arm_body.name]
            qa, va = q[sl].copy(), v[sl].copy()
            timings[backend] = {
                "rk4_step_s": median_time(step, reps),
                "rhs_s": median_time(lambda system=system, x=x: system.rhs(0.0, x), reps),
                "rhs_s_min": min_time(lambda system=system, x=x: system.rhs(0.0, x)),
                "rhs_parts_us": {
                    "evaluate": 1e6 * min_time(
                        lambda asm=asm, q=q, v=v: planar.evaluate(asm, q, v)),
                    "constrained_dynamics": 1e6 * min_time(
                        lambda asm=asm, q=q, v=v, tau=tau: planar.constrained_dynamics(
                            asm, q, v, tau)),
                    "arm_planar_terms": 1e6 * min_time(
                        lambda b=arm_body, qa=qa, va=va, f=asm._points[0]: A.planar_terms(
                            b.arm, b.data, qa, va, f)),
                },
            }
        t_step, t_rhs = timings["numba"]["rk4_step_s"], timings["numba"]["rhs_s"]
        # highest frequency of the held beam's basis (interface + fixed-interface modes)
        K, M = fb.basis.stiffness, fb.basis.mass
        w_max = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)))
        h = 2.8 / w_max
        rows[str(n)] = {"rk4_step_s": t_step, "rhs_s": t_rhs, "basis_max_freq_hz":
                        w_max / (2 * np.pi), "rk4_stable_step_s": h,
                        "realtime_factor_at_stable_step": h / t_step,
                        "realtime_factor_at_0.2ms": 2e-4 / t_step,
                        "rhs_s_min": timings["numba"]["rhs_s_min"],
                        "rhs_parts_us": timings["numba"]["rhs_parts_us"],
                        "reference_numpy": timings["numpy"]}
    model = osm.s0_model()
    data = model.create_data()
    X = np.array([0.0, 0.1, 0.05])
    Xd = np.array([0.1, -0.2, 0.3])
    q = osm.joint_configuration(model, data, X)
    qd = osm.joint_velocity(model, data, q, X, Xd)
    tau = np.ones(6)
    obj = {"terms_s": median_time(lambda: osm.terms(model, data, X, Xd, q), reps),
           "accelerations_s": median_time(lambda: osm.accelerations(model, data, q, qd, tau),
                                          reps)}
    out = {"machine": {"platform": platform.platform(), "python": sys.version.split()[0],
                       "cpu_count": os.cpu_count()},
           "date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick,
           "s0_coupled": rows, "object_space": obj,
           "flexarm": {b: flexarm_rhs(b, reps) for b in ("numpy", "numba")}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    for n, r in rows.items():
        ref = r["reference_numpy"]
        print(f"{n} modes: rhs {r['rhs_s'] * 1e6:.1f} us (min {r['rhs_s_min'] * 1e6:.1f}; numpy "
              f"{ref['rhs_s'] * 1e6:.1f}), step {r['rk4_step_s'] * 1e6:.0f} us (numpy "
              f"{ref['rk4_step_s'] * 1e6:.0f}), f_max {r['basis_max_freq_hz']:.0f}"
              f" Hz, real-time factor {r['realtime_factor_at_stable_step']:.2f} at the stable step")
    for b, r in out["flexarm"].items():
        print(f"flexarm {b}: rhs {r['rhs_s_median'] * 1e6:.1f} us (min {r['rhs_s_min'] * 1e6:.1f})")
    print(f"object space: terms {obj['terms_s'] * 1e6:.1f} us, accelerations "
          f"{obj['accelerations_s'] * 1e6:.1f} us")
    return out


if __name__ == "__main__":
    main()
