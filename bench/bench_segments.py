"""Segmented flexible links (large deflections): convergence study segments x modes and speed.

``static``: link 2 of ``two_link_flexible`` (L = 0.4 m, EI = 3.195 N m^2) as a horizontal
cantilever under its weight and a 2 kg tip mass (tip rotation 0.459 rad), tip displacement
error against the inextensible elastica (shooting with solve_ivp, computed here) for
segments x modes per segment.

``dynamic``: the hard-driven two-link arm, the shipped ``two-link-bang-bang`` file with its
bang-bang torques raised to 2.0 and 0.667 N m (max |w|/L of link 1 = 0.29 on the
single-segment model), joint angles q1, q2 at 0.5 s and 1 s for segments x modes per segment,
RK4 at min(0.5 ms, 0.8 x the stability limit); the differences are given against the finest
runs (8 segments x 2 modes and 16 x 1), whose mutual difference bounds their own error.

``exact``: the same hard-driven arm undamped against an independent geometrically exact
model: a Hencky bar-chain (each link as rigid elements of length h = L/N, half elements at the
ends, joined by rotational springs EI/h at the element midpoints; large rotations exact,
inextensible, converging as h^2 to the Euler-Bernoulli elastica dynamics), built as a rigid
serial chain in Pinocchio (ABA) and integrated by scipy's DOP853 (rtol 1e-9) piecewise between
the torque switches; N = 8, 16, 32 per link and the Richardson extrapolation from 16 and 32 as
the reference. (Exudyn's ANCF beams installed here, but the comparison is built on Pinocchio:
rigid joints and torques without a cable-to-rigid clamp to validate.)

``speed``: realtime factor (wall clock and process CPU time, run_scenario with
post-processing, compilation excluded, median of 3 warm runs) of the shipped bang-bang arm
with 4 segments per link, 1 and 2 modes per segment, at the largest round step the RK4
stability check allows; the unsegmented 4-mode figure is bench_flexarm.py's ``speed``.

Run: .venv/bin/python bench/bench_segments.py [static|dynamic|speed|exact|all] ->
bench/results/segments.json (each part updates its own entry).
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.integrate
import scipy.optimize

from flexdyn.flexarm import FlexArm, read_skeleton
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.flexarm.skeleton import RigidPart, Skeleton
from flexdyn.scenario.loader import load_scenario
from flexdyn.scenario.runner import run_scenario

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "results"
G = 9.81
TIP_MASS = 2.0


def _machine() -> dict:
    return {"python": sys.version.split()[0], "platform": platform.platform(),
            "cpus": os.cpu_count(), "load_average": list(os.getloadavg())}


def _elastica(L: float, EI: float, q: float, P: float) -> tuple[np.ndarray, float]:
    """Tip (x, y) [m] and tip angle [rad] of the inextensible elastica clamped horizontally:
    x' = cos th, y' = sin th, th' = M / EI, M' = (P + q (L - s)) cos th, th(0) = 0, M(L) = 0,
    dead loads q [N/m] and P [N] along -y (shooting on M(0))."""

    def rhs(s, z):
        return [np.cos(z[2]), np.sin(z[2]), z[3] / EI, (P + q * (L - s)) * np.cos(z[2])]

    def shoot(M0):
        return scipy.integrate.solve_ivp(rhs, (0.0, L), [0.0, 0.0, 0.0, M0], rtol=1e-12,
                                         atol=1e-14).y[:, -1]

    M0 = scipy.optimize.brentq(lambda m: shoot(m)[3], -(P * L + 0.5 * q * L * L), 0.0,
                               xtol=1e-14, rtol=1e-14)
    z = shoot(M0)
    return z[:2], float(z[2])


def static() -> dict:
    sk = read_skeleton("two_link_flexible")
    lk = dataclasses.replace(sk.links[1], hub=None, tip=RigidPart("load", TIP_MASS, 0.0))
    cant = Skeleton("cantilever", (0.0, 0.0, 0.0), (lk,), sk.urdf_path)
    L, EI, rhoA = lk.length, lk.beam.EIz, lk.beam.rhoA
    ref, ang = _elastica(L, EI, rhoA * G, TIP_MASS * G)
    disp = float(np.linalg.norm(ref - [L, 0.0]))
    rows = []
    for n in (1, 2, 4):
        for k in (1, 2, 4, 8, 16):
            cf = ClosedFormArm(FlexArm(cant, [0], n_modes=n, gravity=(0.0, -G)), k)
            nu, _ = cf.static_deflection(np.zeros(1))
            p = cf.tip_kinematics(nu, np.zeros(cf.n_nu))[0][0]
            rows.append({"modes_per_segment": n, "segments": k,
                         "rel_err_tip_displacement": float(np.linalg.norm(p[:2] - ref) / disp),
                         "tip_angle_rad": float(p[2])})
    return {"case": "cantilever L = 0.4 m, EI = 3.195 N m^2, rhoA g + 2 kg tip mass",
            "elastica_tip_m": ref.tolist(), "elastica_tip_angle_rad": ang,
            "elastica_tip_displacement_m": disp, "rows": rows}


def _bang_bang(segments: int, modes: int, amplitude: tuple[float, float], dt: float | None,
               duration: float, zeta: float | None = None
               ) -> tuple[dict, np.ndarray, np.ndarray, float, float]:
    sc = load_scenario("two-link-bang-bang")
    fa = dict(sc.data["flexarm"], modes=modes, segments=segments)
    if zeta is not None:
        fa["modal_damping_ratio"] = zeta
    fa["torques"] = [dict(t, amplitude=a) for t, a in zip(fa["torques"], amplitude, strict=True)]
    sim = dict(sc.data["simulation"], duration=duration, allow_unstable_step=True)
    if dt is None:  # the largest round step within 0.8 x the RK4 stability limit
        probe = dataclasses.replace(sc, data=dict(sc.data, flexarm=fa,
                                                  simulation=dict(sim, duration=1e-3)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            lim = run_scenario(probe)["main"].metrics["max_stable_dt_s"]
        dt = min(5e-4, 0.8 * lim)
        dt = 1e-3 / np.ceil(1e-3 / dt)  # a whole number of steps per output sample
    sim["dt"] = dt
    sim["allow_unstable_step"] = False
    sc = dataclasses.replace(sc, data=dict(sc.data, flexarm=fa, simulation=sim))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        c0 = time.process_time()
        r = run_scenario(sc)["main"]
        cpu = time.process_time() - c0
    return r.metrics, r.t, r["theta"], cpu, dt


HARD = (2.0, 2.0 / 3.0)


def dynamic() -> dict:
    runs = {}
    grid = [(k, n) for n in (1, 2) for k in (1, 2, 4, 8, 16) if (k, n) != (16, 2)]
    for k, n in grid:
        m, t, th, cpu, dt = _bang_bang(k, n, HARD, None, 1.0)
        i05, i1 = int(np.argmin(abs(t - 0.5))), int(np.argmin(abs(t - 1.0)))
        runs[(k, n)] = {"segments": k, "modes_per_segment": n, "dt_s": dt, "cpu_s": cpu,
                        "q_0.5s": th[i05].tolist(), "q_1s": th[i1].tolist(),
                        "link1_max_deflection_ratio": m["link1_max_deflection_ratio"],
                        "energy_balance_rel": m.get("energy_balance_rel")}
        print(runs[(k, n)], flush=True)
    refs = [runs[(8, 2)], runs[(16, 1)]]
    ref = {key: np.array(refs[0][key]) for key in ("q_0.5s", "q_1s")}
    for r in runs.values():
        for key in ("q_0.5s", "q_1s"):
            r[f"rel_diff_{key}"] = (np.abs(np.array(r[key]) - ref[key])
                                    / np.abs(ref[key])).tolist()
    spread = {key: (np.abs(np.array(refs[0][key]) - np.array(refs[1][key]))
                    / np.abs(ref[key])).tolist() for key in ("q_0.5s", "q_1s")}
    return {"case": "two-link-bang-bang with amplitudes 2.0, 0.667 N m (width 0.3 s)",
            "reference": "8 segments x 2 modes", "reference_spread_vs_16x1": spread,
            "rows": list(runs.values())}


def _hencky(N: int, amps: tuple[float, float], rtol: float = 1e-9
            ) -> tuple[dict[float, np.ndarray], float]:
    """Joint angles of the actuated joints at the torque-switch times and 1 s, and CPU [s],
    of the Hencky bar-chain two-link arm (module docstring), from rest."""
    import pinocchio as pin

    sk = read_skeleton("two_link_flexible")
    model = pin.Model()
    parent, place = 0, pin.SE3.Identity()
    act, K = [], []
    tiny = 1e-12  # out-of-plane moments of the point-like parts (planar motion)
    for li, lk in enumerate(sk.links):
        L, rA, EI = lk.length, lk.beam.rhoA, lk.beam.EIz
        h = L / N
        lens = [h / 2] + [h] * (N - 1) + [h / 2]
        for e, le in enumerate(lens):
            jid = model.addJoint(parent, pin.JointModelRZ(), place, f"j{li}_{e}")
            m = rA * le
            inertia = pin.Inertia(m, np.array([le / 2, 0, 0]),
                                  np.diag([tiny, tiny, m * le**2 / 12]))
            if e == 0 and lk.hub:
                inertia += pin.Inertia(lk.hub.m, np.zeros(3), np.diag([tiny, tiny, lk.hub.izz]))
            if e == len(lens) - 1 and lk.tip:
                inertia += pin.Inertia(lk.tip.m, np.array([le, 0, 0]),
                                       np.diag([tiny, tiny, lk.tip.izz]))
            model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
            if e == 0:
                act.append(jid - 1)
            K.append(0.0 if e == 0 else EI / h)
            parent, place = jid, pin.SE3(np.eye(3), np.array([le, 0, 0]))
    data = model.createData()
    Kv, nv = np.array(K), model.nv

    def torque(t: float, a: float) -> float:
        return a if t < 0.3 else (-a if t < 0.6 else 0.0)

    def f(t: float, x: np.ndarray) -> np.ndarray:
        q, v = x[:nv], x[nv:]
        tau = -Kv * q
        tau[act[0]] += torque(t, amps[0])
        tau[act[1]] += torque(t, amps[1])
        return np.concatenate([v, pin.aba(model, data, q, v, tau)])

    x, out = np.zeros(2 * nv), {}
    c0 = time.process_time()
    ts = (0.0, 0.3, 0.5, 0.6, 1.0)
    for a, b in zip(ts[:-1], ts[1:], strict=True):
        x = scipy.integrate.solve_ivp(f, (a, b), x, method="DOP853", rtol=rtol,
                                      atol=rtol * 1e-2).y[:, -1]
        out[b] = x[act].copy()
    return out, time.process_time() - c0


def exact() -> dict:
    hen = {}
    for N in (8, 16, 32):
        o, c = _hencky(N, HARD)
        hen[N] = {"elements_per_link": N, "cpu_s": c, "q_0.5s": o[0.5].tolist(),
                  "q_1s": o[1.0].tolist()}
        print(hen[N], flush=True)
    ref = {key: np.array(hen[32][key]) + (np.array(hen[32][key]) - np.array(hen[16][key])) / 3
           for key in ("q_0.5s", "q_1s")}
    orig = load_scenario("two-link-bang-bang")
    rows = []
    for k, n in ((1, 4), (2, 2), (4, 1), (4, 2), (8, 1), (8, 2)):
        m, t, th, cpu, dt = _bang_bang(k, n, HARD, None, 1.0, zeta=0.0)
        i05, i1 = int(np.argmin(abs(t - 0.5))), int(np.argmin(abs(t - 1.0)))
        r = {"segments": k, "modes_per_segment": n, "dt_s": dt, "cpu_s": cpu,
             "q_0.5s": th[i05].tolist(), "q_1s": th[i1].tolist()}
        for key in ("q_0.5s", "q_1s"):
            r[f"rel_err_{key}"] = (np.abs(np.array(r[key]) - ref[key]) / np.abs(ref[key])).tolist()
        rows.append(r)
        print(r, flush=True)
    return {"case": "two-link-bang-bang, amplitudes 2.0, 0.667 N m, undamped",
            "scenario_file": str(orig.path), "hencky": list(hen.values()),
            "reference": "Hencky chain, Richardson from 16 and 32 elements per link",
            "reference_q_0.5s": ref["q_0.5s"].tolist(), "reference_q_1s": ref["q_1s"].tolist(),
            "rows": rows}


def speed(repeats: int = 3, duration: float = 2.0) -> dict:
    rows = []
    for k, n in ((4, 1), (4, 2)):
        _bang_bang(k, n, (0.3, 0.1), None, 0.05)  # warm: compilation
        rf, cpu = [], []
        for _ in range(repeats):
            m, _, _, c, dt = _bang_bang(k, n, (0.3, 0.1), None, duration)
            rf.append(m["realtime_factor"])
            cpu.append(duration / c)
        rows.append({"segments_per_link": k, "modes_per_segment": n,
                     "dt_s": dt, "max_stable_dt_s": m["max_stable_dt_s"],
                     "realtime_factors": sorted(rf), "realtime_factor_median": sorted(rf)[1],
                     "cpu_realtime_factors": sorted(cpu)})
        print(rows[-1], flush=True)
    unseg = json.loads((OUT / "flexarm_speed.json").read_text())
    return {"scenario": "two-link-bang-bang (0.3 / 0.1 N m), RK4, 1 kHz outputs",
            "duration_s": duration, "floor": 2.0, "rows": rows,
            "unsegmented_4_modes": {k: unseg[k] for k in ("realtime_factor_median",
                                                          "cpu_realtime_factors", "machine")},
            "machine": _machine()}


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "segments.json"
    res = json.loads(path.read_text()) if path.exists() else {}
    for name, fn in (("static", static), ("dynamic", dynamic), ("speed", speed),
                     ("exact", exact)):
        if what in (name, "all"):
            res[name] = fn()
            res[name]["machine"] = _machine()
            path.write_text(json.dumps(res, indent=1))
    print(json.dumps({k: v.get("rows", v) for k, v in res.items()}, indent=1)[:4000])
