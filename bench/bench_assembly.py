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

``s0_composite`` times the S0 coupled composite case (two arms + the held beam with 4 modes,
chord CTC at 1 kHz, etd2 at 1 ms) per 1 ms step for the beam's two ways of evaluating its
terms (``FloatingBeam(..., terms=...)``: "invariants", the default, and "points", the point-sum
reference), interleaved: the fused compiled step alone (``AssemblySystem.etd2_step`` from one
state: three assembly evaluations, KKT solves, projection), the Python loop over fused steps
(``integrate``) and the compiled closed loop
(``flexdyn.studies.s0.runner.integrate_compiled``, the path of
``flexdyn run s0``), both including the amortised expm every 100 steps. ``beam_terms_us``
(numba rows) is one compiled beam evaluation (M, bias, two end points) timed inside a compiled
loop (no Python call overhead). The ``s0_composite`` and ``beam_terms_us`` times are this
process's CPU time (``time.process_time``, best of the repeats: on a shared machine other
processes do not inflate it; wall time at full load is that divided by the CPU share). BLAS /
LAPACK run on one thread (threadpoolctl, when installed: ``blas_threads``); the load average is
recorded before and after.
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


def _backend(backend: str, terms: str = "invariants") -> None:
    """New FloatingBeam / Assembly objects default to ``backend`` and beam ``terms``."""
    from flexdyn.assembly import planar
    from flexdyn.beam import floating

    floating.DEFAULT_BACKEND = backend
    floating.DEFAULT_TERMS = terms
    planar.DEFAULT_BACKEND = backend


def s0_coupled(n_modes: int, backend: str = "numba", terms: str = "invariants"):  # noqa: ANN201
    from flexdyn.runners.assembly import build_assembly
    from flexdyn.scenario.loader import load_scenario

    _backend(backend, terms)
    try:
        sc = load_scenario("s0-passive")
        sc.data["beams"][0]["modes"] = n_modes
        asm, q0, info = build_assembly(sc)
    finally:
        _backend("numba")
    return asm, q0, info["beams"]["beam"]


def beam_terms_us(fb, number: int = 2000, repeat: int = 30) -> float:
    """One compiled evaluation of the beam (M, bias, its two end points) [us], timed inside a
    compiled loop (cache=False: this loop calls the library's kernel)."""
    import numba

    from flexdyn.beam import floating_kernels as fk

    terms = fk._terms

    @numba.njit(cache=False)
    def loop(q, v, kc, pt, M, b, pose, PJ, pb, reps):  # noqa: ANN001, ANN202
        V = 0.0
        for _ in range(reps):
            V += terms(q, v, kc, pt, 0, 0, M, b, pose, PJ, pb)
        return V

    n = fb.n
    q = np.r_[0.01, -0.02, 0.03, 1e-3 * np.arange(1, n + 1)]
    v = np.r_[0.1, -0.2, 0.3, 1e-2 * np.arange(1, n + 1)]
    pt = fb.point_tables((0.0, fb.length))
    M, b = np.zeros((fb.nv, fb.nv)), np.zeros(fb.nv)
    pose, PJ, pb = np.zeros((2, 3)), np.zeros((2, 3, fb.nv)), np.zeros((2, 3))
    return 1e6 * min_time(lambda: loop(q, v, fb._kc, pt, M, b, pose, PJ, pb, number),
                          number=1, repeat=repeat, clock=time.process_time) / number


def s0_composite(duration: float, repeat: int) -> dict:
    """Per-step times of the S0 coupled composite case for both beam terms (module docstring),
    interleaved repeats, best of ``repeat``."""
    import flexdyn.studies.s0.runner as s0r
    from flexdyn.assembly.planar import AssemblySystem, FlexBody
    from flexdyn.scenario.loader import load_scenario
    from flexdyn.sim.exponential import ExponentialStepper
    from flexdyn.sim.integrators import IntegratorSettings, integrate
    from flexdyn.studies.s0.laws import CooperativeComposite

    settings = IntegratorSettings("etd2", 1e-3, duration, linearize_every=100)
    cases = {}
    for terms in ("points", "invariants"):
        _backend("numba", terms)
        try:
            parts = s0r.build_s0(load_scenario("s0"))
        finally:
            _backend("numba")
        asm = parts["asm"]
        fb = next(b.body for b in asm.bodies if isinstance(b, FlexBody))
        assert fb.terms == terms
        law = CooperativeComposite(parts["ctc"], parts["coupled_fast"], distribution="chord")
        x0 = np.concatenate([parts["hold"].q, np.zeros(asm.nv), [0.0, 0.0]])

        def system(asm=asm, law=law) -> AssemblySystem:
            return AssemblySystem(asm, torque=s0r.CoupledTorque(asm, "beam", law, 1e-3, 2, True))

        sysm = system()
        st = ExponentialStepper(sysm, 10**9)
        st.linearize(0.0, x0)
        st.functions(1e-3)
        sysm.begin_step(0.0, x0)
        assert sysm.etd2_step(0.0, x0, 1e-3, st.L, st.E, st.P1, st.P2, st.idx) is not None
        cases[terms] = dict(system=system, x0=x0, sysm=sysm, st=st, fb=fb,
                            fused=[], python=[], compiled=[])
    n_steps = settings.n_steps
    for _ in range(repeat):
        for c in cases.values():
            sysm, st, x0 = c["sysm"], c["st"], c["x0"]
            c["fused"].append(min_time(lambda sysm=sysm, st=st, x0=x0: sysm.etd2_step(
                0.0, x0, 1e-3, st.L, st.E, st.P1, st.P2, st.idx), number=100, repeat=1,
                clock=time.process_time))
            t = time.process_time()
            tr = integrate(c["system"](), x0, settings)
            c["python"].append((time.process_time() - t) / n_steps)
            assert tr.stats["fused_steps"] == n_steps
            t = time.process_time()
            tr = s0r.integrate_compiled(c["system"](), x0, settings)
            c["compiled"].append((time.process_time() - t) / n_steps)
            assert tr.stats.get("compiled_loop") == 1
    out = {}
    for terms, c in cases.items():
        out[terms] = {"fused_step_us": 1e6 * min(c["fused"]),
                      "python_loop_step_us": 1e6 * min(c["python"]),
                      "compiled_loop_step_us": 1e6 * min(c["compiled"]),
                      "compiled_loop_realtime_factor": 1e-3 / min(c["compiled"]),
                      "beam_terms_us": beam_terms_us(c["fb"]),
                      "mass_points": int(c["fb"].m.size), "modes": int(c["fb"].n)}
    return out


def min_time(fn, number: int = 200, repeat: int = 50,  # noqa: ANN001
             clock=time.perf_counter) -> float:  # noqa: ANN001
    """Best mean over short windows [s]: robust to other processes on a shared machine
    (``clock=time.process_time``: this process's CPU time, which other processes on the
    cores do not inflate)."""
    fn()
    best = float("inf")
    for _ in range(repeat):
        t = clock()
        for _ in range(number):
            fn()
        best = min(best, (clock() - t) / number)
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
    # load every BLAS / LAPACK the run uses (numpy's, scipy's) before limiting their threads:
    # threadpoolctl limits the libraries loaded when its context is entered
    import scipy.linalg  # noqa: F401

    import flexdyn.studies.s0.runner  # noqa: F401
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # BLAS threads as the environment sets them (recorded)
        return _run(args, "default")
    with threadpool_limits(1):
        return _run(args, 1)


def _run(args: argparse.Namespace, blas_threads: int | str) -> dict:
    load_before = os.getloadavg()
    from flexdyn.assembly import object_space as osm
    from flexdyn.assembly import planar
    from flexdyn.assembly.planar import AssemblySystem
    from flexdyn.rigid import arm as A
    from flexdyn.sim.integrators import rk4_step
    from flexdyn.studies.s0.model import s0_model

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
        asm_p, _, fb_p = s0_coupled(n, "numba", "points")
        system_p = AssemblySystem(asm_p)
        xp = system_p.project(0.0, np.concatenate([q0, np.zeros(asm_p.nv), [0.0, 0.0]]))
        timings["numba"]["rhs_cpu_s_min"] = min_time(
            lambda system=system, x=x: system.rhs(0.0, x), clock=time.process_time)
        timings["numba"]["rhs_cpu_s_min_points"] = min_time(
            lambda system=system_p, x=xp: system.rhs(0.0, x), clock=time.process_time)
        timings["numba"]["beam_terms_us"] = beam_terms_us(fb)
        timings["numba"]["beam_terms_us_points"] = beam_terms_us(fb_p)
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
                        "rhs_cpu_s_min": timings["numba"]["rhs_cpu_s_min"],
                        "rhs_cpu_s_min_points": timings["numba"]["rhs_cpu_s_min_points"],
                        "beam_terms_us": timings["numba"]["beam_terms_us"],
                        "beam_terms_us_points": timings["numba"]["beam_terms_us_points"],
                        "rhs_parts_us": timings["numba"]["rhs_parts_us"],
                        "reference_numpy": timings["numpy"]}
    model = s0_model()
    data = model.create_data()
    X = np.array([0.0, 0.1, 0.05])
    Xd = np.array([0.1, -0.2, 0.3])
    q = osm.joint_configuration(model, data, X)
    qd = osm.joint_velocity(model, data, q, X, Xd)
    tau = np.ones(6)
    obj = {"terms_s": median_time(lambda: osm.terms(model, data, X, Xd, q), reps),
           "accelerations_s": median_time(lambda: osm.accelerations(model, data, q, qd, tau),
                                          reps)}
    composite = s0_composite(0.3 if args.quick else 1.0, 3 if args.quick else 7)
    out = {"machine": {"platform": platform.platform(), "python": sys.version.split()[0],
                       "cpu_count": os.cpu_count()},
           "date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick,
           "blas_threads": blas_threads,
           "s0_coupled": rows, "object_space": obj,
           "flexarm": {b: flexarm_rhs(b, reps) for b in ("numpy", "numba")},
           "s0_composite": composite,
           "load_average_before_after": [list(load_before), list(os.getloadavg())]}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    for n, r in rows.items():
        ref = r["reference_numpy"]
        print(f"{n} modes: rhs {r['rhs_s'] * 1e6:.1f} us (min {r['rhs_s_min'] * 1e6:.1f}; numpy "
              f"{ref['rhs_s'] * 1e6:.1f}), step {r['rk4_step_s'] * 1e6:.0f} us (numpy "
              f"{ref['rk4_step_s'] * 1e6:.0f}), f_max {r['basis_max_freq_hz']:.0f}"
              f" Hz, real-time factor {r['realtime_factor_at_stable_step']:.2f} at the stable step")
    for n, r in rows.items():
        print(f"{n} modes: beam terms {r['beam_terms_us']:.2f} us (points "
              f"{r['beam_terms_us_points']:.2f}), rhs CPU {r['rhs_cpu_s_min'] * 1e6:.1f} us "
              f"(points {r['rhs_cpu_s_min_points'] * 1e6:.1f})")
    for terms, r in composite.items():
        print(f"s0 composite, {terms}: beam terms {r['beam_terms_us']:.2f} us, fused step "
              f"{r['fused_step_us']:.1f} us, python loop {r['python_loop_step_us']:.1f} us/step, "
              f"compiled loop {r['compiled_loop_step_us']:.1f} us/step "
              f"({r['compiled_loop_realtime_factor']:.1f}x real time)")
    for b, r in out["flexarm"].items():
        print(f"flexarm {b}: rhs {r['rhs_s_median'] * 1e6:.1f} us (min {r['rhs_s_min'] * 1e6:.1f})")
    print(f"object space: terms {obj['terms_s'] * 1e6:.1f} us, accelerations "
          f"{obj['accelerations_s'] * 1e6:.1f} us")
    return out


if __name__ == "__main__":
    main()
