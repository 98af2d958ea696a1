"""Benchmark and convergence study of flexdyn.flexarm: frequency error versus run
time for assumed modes (modes per link) and FEM (elements per link, min(6, 2 x elements) modes),
the first four joints-locked frequencies versus theta2 (plot), rhs cost and the passive
energy balance.

``speed`` (the shipped ``two-link-bang-bang`` scenario: two flexible links, 4 modes
each, open-loop torques, RK4 at 0.5 ms on the compiled closed-form model, 1 kHz outputs;
realtime_factor of metrics.json, post-processing included, compilation excluded, median of 3
warm runs, load average recorded) and ``validity`` (the single floating-frame link against the
elastica at growing load: the comparison behind the validity monitor's default bounds).

Run: .venv/bin/python bench/bench_flexarm.py [speed|validity|all]  ->  bench/results/
flexarm.json, flexarm_speed.json, flexarm_validity.json and
bench/results/flexarm_frequencies.png. Reference frequencies: FEM with 64 elements and 8 modes
per link (Hermite cubics converge as h^4: its error is far below the smallest one studied).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from flexdyn.flexarm import FlexArm, FlexArmSystem, frequencies
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.sim.result import energy_balance_rel

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf" / "two_link_flexible.urdf"
OUT = ROOT / "bench" / "results"
THETAS = ([0.0, 0.0], [0.0, 1.0], [0.0, 2.0], [0.5, -2.5])


def _freqs(arm: FlexArm) -> tuple[np.ndarray, float]:
    t0 = time.perf_counter()
    f = np.array([frequencies(arm, th) for th in THETAS])
    return f, (time.perf_counter() - t0) / len(THETAS)


def _rhs_us(arm: FlexArm) -> float:
    s = FlexArmSystem(arm)
    x = s.initial_state(np.r_[0.2, 0.5, np.zeros(arm.nd)], np.r_[1.0, -1.0, np.zeros(arm.nd)])
    s.rhs(0.0, x)
    t0 = time.perf_counter()
    for _ in range(300):
        s.rhs(0.0, x)
    return (time.perf_counter() - t0) / 300 * 1e6


def main() -> dict:
    OUT.mkdir(parents=True, exist_ok=True)
    ref, _ = _freqs(FlexArm(URDF, gravity=None, method="fem", n_elements=64, n_modes=8))
    study = {"reference": "FEM 64 elements, 8 modes per link", "thetas": list(THETAS),
             "reference_hz": ref.tolist(), "amm": [], "fem": []}
    for n in (1, 2, 3, 4, 6, 8):
        arm = FlexArm(URDF, gravity=None, method="amm", n_modes=n)
        f, tf = _freqs(arm)
        k = min(4, f.shape[1])
        err = float(np.max(np.abs(f[:, :k] / ref[:, :k] - 1)))
        study["amm"].append({"modes_per_link": n, "n_freqs_compared": k, "max_rel_err": err,
                             "freq_time_s": tf, "rhs_us": _rhs_us(arm)})
    for ne in (1, 2, 4, 8, 16, 32):
        arm = FlexArm(URDF, gravity=None, method="fem", n_modes=min(6, 2 * ne), n_elements=ne)
        f, tf = _freqs(arm)
        k = min(4, f.shape[1])
        err = float(np.max(np.abs(f[:, :k] / ref[:, :k] - 1)))
        study["fem"].append({"elements_per_link": ne, "modes_per_link": min(6, 2 * ne),
                             "max_rel_err": err, "freq_time_s": tf, "rhs_us": _rhs_us(arm)})

    # first four joints-locked frequencies versus theta2 (theta1 irrelevant without gravity)
    arm = FlexArm(URDF, gravity=None, n_modes=4)
    th2 = np.linspace(-np.pi, np.pi, 61)
    sweep = np.array([frequencies(arm, [0.0, t]) for t in th2])
    study["sweep_theta2"] = {"theta2": th2.tolist(), "freqs_hz": sweep.tolist(),
                             "joints": "locked", "modes_per_link": 4}
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axs = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
        for k, ax in enumerate(axs.ravel()):
            ax.plot(np.degrees(th2), sweep[:, k])
            ax.set_title(f"mode {k + 1}")
            ax.set_ylabel("f [Hz]")
            ax.grid(True)
        for ax in axs[1]:
            ax.set_xlabel("theta2 [deg]")
        fig.suptitle("two_link_flexible: joints-locked frequencies vs theta2 (AMM, 4 modes/link)")
        fig.tight_layout()
        fig.savefig(OUT / "flexarm_frequencies.png", dpi=110)
        study["plot"] = "bench/results/flexarm_frequencies.png"
    except ImportError:  # pragma: no cover
        study["plot"] = None

    # passive energy balance, horizontal plane, RK4 1 ms, 10 s
    energy = []
    for zeta, jd in ((0.0, 0.0), (0.02, 0.02)):
        a = FlexArm(URDF, n_modes=2, gravity=None, modal_damping_ratio=zeta, joint_damping=jd)
        s = FlexArmSystem(a)
        x0 = s.initial_state(np.r_[0.0, 0.5, np.zeros(a.nd)], np.r_[2.0, -3.0, np.zeros(a.nd)])
        tr = integrate(s, x0, IntegratorSettings(method="rk4", dt=1e-3, duration=10.0,
                                                 output_dt=0.01))
        _, _, ch = tr.arrays()
        energy.append({"modal_zeta": zeta, "joint_damping": jd, "dt": 1e-3, "duration": 10.0,
                       "energy_balance_rel": energy_balance_rel(
                           ch["kinetic_energy"], ch["potential_energy"], ch["work_in"],
                           ch["work_diss"]),
                       "work_diss_J": float(ch["work_diss"][-1]),
                       "kinetic0_J": float(ch["kinetic_energy"][0]),
                       "wall_time_s": tr.wall_time_s, "realtime_factor": 10.0 / tr.wall_time_s})
    study["energy"] = energy
    (OUT / "flexarm.json").write_text(json.dumps(study, indent=1))
    return study


def _machine() -> dict:
    return {"python": sys.version.split()[0], "platform": platform.platform(),
            "cpus": os.cpu_count(), "load_average": list(os.getloadavg())}


def speed(repeats: int = 3, duration: float = 5.0) -> dict:
    """realtime_factor of the shipped two-link-bang-bang scenario (module docstring)."""
    import dataclasses

    from flexdyn.scenario.loader import load_scenario
    from flexdyn.scenario.runner import run_scenario

    sc = load_scenario("two-link-bang-bang")
    data = dict(sc.data, simulation=dict(sc.data["simulation"], duration=duration))
    sc = dataclasses.replace(sc, data=data)
    run_scenario(sc)  # warm: compilation and caches
    rows, cpu = [], []
    for _ in range(repeats):
        c0 = time.process_time()
        rows.append(run_scenario(sc)["main"].metrics)
        cpu.append(duration / (time.process_time() - c0))
    rf = sorted(r["realtime_factor"] for r in rows)
    kern = kernel_cpu(sc)
    out = {"scenario": "two-link-bang-bang", "modes_per_link": 4, "integrator": "rk4",
           "dt_s": data["simulation"]["dt"], "output_dt_s": data["simulation"]["output_dt"],
           "duration_s": duration, "realtime_factors": rf,
           "realtime_factor_median": rf[len(rf) // 2],
           "energy_balance_rel": rows[0]["energy_balance_rel"], "floor": 10.0,
           "cpu_realtime_factors": sorted(cpu),
           "cpu_note": "simulated time / process CPU time of the whole run_scenario call "
                       "(model build included): the speed without waiting for a core",
           **kern, "machine": _machine()}
    (OUT / "flexarm_speed.json").write_text(json.dumps(out, indent=1))
    return out


def kernel_cpu(sc, segments: int = 1, dt: float | None = None, repeats: int = 3,
               steps: int = 2000) -> dict:
    """CPU time per RK4 step of the scenario's closed-form chain: the fused compiled step
    (``ClosedFormArm.rk4_step``: reduced kernel, work arrays, Cholesky) and the reference step
    (``rk4_step_reference``: point-by-point kernel, LAPACK solve), interleaved, medians of
    ``repeats``; their ratio is the load-independent figure of the kernel's speed-up, and
    dt / (fused step CPU) the integration-only CPU realtime factor."""
    from flexdyn.flexarm.closed_form import ClosedFormArm
    from flexdyn.runners.flexarm import build_flexarm

    cf = ClosedFormArm(build_flexarm(sc), segments)
    dt = float(sc.data["simulation"]["dt"]) if dt is None else float(dt)
    tau = np.array([0.3, 0.1])
    fused, ref = [], []
    for _ in range(repeats):
        for fn, acc in ((cf.rk4_step, fused), (cf.rk4_step_reference, ref)):
            x = np.zeros(2 * cf.n_nu + 2)
            c0 = time.process_time()
            fn(x, dt, tau, steps)
            acc.append((time.process_time() - c0) / steps)
    f, r = sorted(fused)[repeats // 2], sorted(ref)[repeats // 2]
    return {"step_cpu_us_fused": f * 1e6, "step_cpu_us_reference": r * 1e6,
            "kernel_speedup_cpu": r / f, "integration_cpu_realtime_factor": dt / f,
            "kernel_note": "CPU per RK4 step at the scenario's dt, fused compiled step vs the "
                           "reference step (point-by-point kernel + LAPACK), interleaved"}


def _elastica_tip(EI: float, q: float, P: float, L: float) -> tuple[float, float]:
    """Tip deflection [m] (downward positive) and tip rotation [rad] of the inextensible
    elastica, a horizontal cantilever under a dead distributed load q [N/m] and tip load P [N]:
    EI theta'' = cos(theta) (q (L - s) + P), theta(0) = 0, theta'(L) = 0 (scipy solve_bvp;
    y(L) = int sin theta ds by the trapezoid on the refined mesh)."""
    from scipy.integrate import solve_bvp, trapezoid

    s = np.linspace(0.0, L, 201)

    def f(s, y):
        return np.vstack([y[1], np.cos(y[0]) * (q * (L - s) + P) / EI])

    def bc(ya, yb):
        return np.array([ya[0], yb[1]])

    sol = solve_bvp(f, bc, s, np.zeros((2, s.size)), tol=1e-10, max_nodes=100000)
    ss = np.linspace(0.0, L, 20001)
    th = sol.sol(ss)[0]
    return -float(trapezoid(np.sin(th), ss)), -float(th[-1])


def validity() -> dict:
    """Link 2 of two_link_flexible (link 1 rigid), horizontal, under gravity and a growing
    payload: the single floating-frame beam (4 clamped-mass modes, static_deflection) against
    the elastica. Errors of the tip deflection and the tip rotation against max |w|/L."""
    from flexdyn.scenario.loader import loads_scenario
    from flexdyn.scenario.runner import run_scenario

    rows = []
    lk = FlexArm(URDF, [1], n_modes=1).skeleton.links[1]
    EI, rhoA, L, g = lk.beam.EIz, lk.beam.rhoA, lk.length, 9.81
    for payload in (0.0, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2, 2.0):
        text = f"""
[scenario]
name = "v"
kind = "flexarm"
[world]
gravity = [0.0, -9.81, 0.0]
[flexarm]
urdf = "{URDF}"
flexible = [1]
modes = 4
analysis = "static"
payload_mass = {payload}
[outputs]
plots = false
[simulation]
duration = 1.0
"""
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = run_scenario(loads_scenario(text))["main"]
        w_model = -r.metrics["link2_tip_deflection_m"]
        w_ref, rot_ref = _elastica_tip(EI, rhoA * g, payload * g, L)
        cf_lin = rhoA * g * L ** 4 / (8 * EI) + payload * g * L ** 3 / (3 * EI)
        rows.append({"payload_kg": payload, "max_deflection_ratio": r.metrics[
            "max_deflection_ratio"], "max_slope_rad": r.metrics["max_slope_rad"],
            "tip_deflection_model_m": w_model, "tip_deflection_elastica_m": w_ref,
            "tip_deflection_linear_m": cf_lin, "rel_err_tip_deflection": w_model / w_ref - 1,
            "tip_rotation_elastica_rad": rot_ref})
    out = {"study": "single floating-frame link vs elastica, static, growing payload",
           "link": "two_link_flexible link2 (L = 0.4 m, EI = 3.195 N m^2), 4 modes",
           "rows": rows, "machine": _machine()}
    (OUT / "flexarm_validity.json").write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    OUT.mkdir(parents=True, exist_ok=True)
    if what in ("validity", "all"):
        for row in validity()["rows"]:
            print(row)
    if what in ("speed", "all"):
        print(speed())
    if what == "all":
        res = main()
        for key in ("amm", "fem"):
            for row in res[key]:
                print(key, row)
        for row in res["energy"]:
            print(row)
