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
the reference.

``ancf``: the same undamped arm with Exudyn's ANCF cable elements (the ``peers`` extra; the
part is skipped without exudyn), hubs and payload as 2D rigid bodies clamped to the cables,
converged in elements per link and fixed generalized-alpha steps (the grid ``ANCF_GRID``, the
last run the reference); the JSON records its difference to the Hencky reference and the
segmented rows of ``exact`` against it (q1, q2 at 0.5 s and 1 s).

``bases``: configurations with at most 4 modal coordinates per link (segments x modes 1x4,
2x2, 4x1, 1x2, 2x1) with each segment basis (``carried``: clamped-free, clamped with the carried
mass, with mass and inertia) against both references.

``speed``: realtime factor (wall clock and process CPU time, run_scenario with
post-processing, compilation excluded, median of 3 warm runs) of the shipped bang-bang arm
with 4 segments per link, 1 and 2 modes per segment, at the largest round step the RK4
stability check allows, and the CPU per RK4 step of the fused compiled step against the
reference step (bench_flexarm.kernel_cpu: ``integration_cpu_realtime_factor``,
``kernel_speedup_cpu``); the unsegmented 4-mode figure is bench_flexarm.py's ``speed``.

``converged``: the 2 % check of the large-deflection acceptance against a reference
converged in mesh and step: the same undamped hard-driven arm under the ramped bang-bang
torques (:func:`ramped_bang_bang`, identical in every model, every ramp corner on every step
grid), Exudyn ANCF cables on fixed generalized-alpha steps for the meshes and steps of
``CONV_ANCF`` (Richardson estimates of the remaining step and mesh errors at the observed
orders), the Hencky chain for ``CONV_HENCKY`` beside it, and flexdyn's segmented links
``CONV_CHECK`` against the reference: ``converged.check[*].within_2pct`` per configuration,
``converged.reference.error_est_rel``, the CPU of every run. Skipped without exudyn. About
8 CPU minutes; ``--quick`` reuses the runs cached in the JSON (about a minute).

Run: .venv/bin/python bench/bench_segments.py
[static|dynamic|speed|exact|ancf|bases|converged|all] [--quick] ->
bench/results/segments.json (each part updates its own entry).
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.integrate
import scipy.optimize
from bench_flexarm import kernel_cpu

from flexdyn.errors import StepSizeError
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
               duration: float, zeta: float | None = None, carried: str = "mass+inertia",
               ramp: float | None = None
               ) -> tuple[dict, np.ndarray, np.ndarray, float, float]:
    """Run the shipped bang-bang arm with these torque amplitudes, segments and modes per
    segment: (metrics, t (nt,), theta (nt, 2), CPU [s], dt [s]). ``ramp`` a time [s]: the
    ramped bang-bang torques (:func:`ramped_bang_bang`) as a ``samples`` profile sampled at
    the midpoint of every RK4 step (the runner holds the value at the step's start, so the
    file's knots are moved dt/2 earlier): the held torque is then the midpoint-rule average
    over the step, exact on the ramps' linear pieces."""
    sc = load_scenario("two-link-bang-bang")
    fa = dict(sc.data["flexarm"], modes=modes, segments=segments, carried=carried)
    if zeta is not None:
        fa["modal_damping_ratio"] = zeta
    fa["torques"] = [dict(t, amplitude=a) for t, a in zip(fa["torques"], amplitude, strict=True)]
    sim = dict(sc.data["simulation"], duration=duration, allow_unstable_step=True)
    if dt is None:  # the largest round step within 0.8 x the RK4 stability limit
        probe = dataclasses.replace(sc, data=dict(sc.data, flexarm=fa, simulation=dict(
            sim, duration=1e-3, allow_unstable_step=False)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            try:
                lim = run_scenario(probe)["main"].metrics["max_stable_dt_s"]
            except StepSizeError as exc:  # the file's step is beyond the limit: its value
                lim = exc.expected
        dt = min(5e-4, 0.8 * lim)
        dt = 1e-3 / np.ceil(1e-3 / dt)  # a whole number of steps per output sample
    sim["dt"] = dt
    sim["allow_unstable_step"] = False
    with tempfile.TemporaryDirectory() as tmp:
        if ramp is not None:
            knots = np.array([0.0, ramp, 0.3, 0.3 + ramp, 0.6, 0.6 + ramp])
            fa["torques"] = []
            for j, a in enumerate(amplitude, start=1):
                f = Path(tmp) / f"tau{j}.txt"
                np.savetxt(f, np.column_stack([knots - dt / 2, ramped_bang_bang(knots, a, ramp)]))
                fa["torques"].append({"joint": j, "profile": "samples", "file": str(f)})
        sc = dataclasses.replace(sc, data=dict(sc.data, flexarm=fa, simulation=sim))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            c0 = time.process_time()
            r = run_scenario(sc)["main"]
            cpu = time.process_time() - c0
    return r.metrics, r.t, r["theta"], cpu, dt


HARD = (2.0, 2.0 / 3.0)
#: ramp time [s] of the ramped bang-bang torques of the converged comparison
RAMP = 0.01
#: switch times [s] of the shipped bang-bang profile (width 0.3 s from t = 0)
SWITCHES = (0.0, 0.3, 0.6)


def ramped_bang_bang(t: float | np.ndarray, a: float, ramp: float = RAMP) -> np.ndarray:
    """The bang-bang torque (a on [0, 0.3 s), -a on [0.3 s, 0.6 s), 0 after) averaged over
    the preceding ``ramp`` seconds: linear ramps on [t_s, t_s + ramp] after each switch t_s
    (0 -> a, a -> -a, -a -> 0), the same impulse per half as the bang-bang [N m]."""
    knots = [0.0, ramp, 0.3, 0.3 + ramp, 0.6, 0.6 + ramp]
    return np.interp(t, knots, [0.0, a, a, -a, -a, 0.0])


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


def _hencky(N: int, amps: tuple[float, float], rtol: float = 1e-9, ramp: float | None = None
            ) -> tuple[dict[float, np.ndarray], float]:
    """Joint angles of the actuated joints at the torque-switch times and 1 s, and CPU [s],
    of the Hencky bar-chain two-link arm (module docstring), from rest; ``ramp`` a time [s]:
    under the ramped bang-bang torques (:func:`ramped_bang_bang`), integrated piecewise
    between the ramps' corners."""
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
        if ramp is not None:
            return float(ramped_bang_bang(t, a, ramp))
        return a if t < 0.3 else (-a if t < 0.6 else 0.0)

    def f(t: float, x: np.ndarray) -> np.ndarray:
        q, v = x[:nv], x[nv:]
        tau = -Kv * q
        tau[act[0]] += torque(t, amps[0])
        tau[act[1]] += torque(t, amps[1])
        return np.concatenate([v, pin.aba(model, data, q, v, tau)])

    x, out = np.zeros(2 * nv), {}
    c0 = time.process_time()
    ts = (0.0, 0.3, 0.5, 0.6, 1.0) if ramp is None else \
        (0.0, ramp, 0.3, 0.3 + ramp, 0.5, 0.6, 0.6 + ramp, 1.0)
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


def _ancf(N: int, steps_per_s: int, amps: tuple[float, float] = HARD, T: float = 1.0,
          rho_inf: float = 0.8, ramp: float | None = None, scheme: str = "alpha",
          adaptive: bool = True, newton_rtol: float = 1e-8, newton_atol: float = 1e-10
          ) -> tuple[dict[float, list[float]], float]:
    """Joint angles (q1, q2) [rad] at 0.5 s and 1 s, and CPU [s], of the two-link arm with
    Exudyn's ANCF cable elements (ObjectANCFCable2D: Gerstmayr & Irschik 2008, cubic Hermite
    position and slope nodes, nonlinear axial strain and curvature, geometrically exact; EA of
    the strip, so practically inextensible): each link N elements, undamped, its hub a 2D rigid
    body (mass, izz) at the link root clamped to the cable's first element (a generic joint on
    x, y and the rotation), the payload a rigid body clamped to link 2's last element; joint 1 a
    revolute joint hub 1 - ground, joint 2 a revolute joint link 1's tip - hub 2; the bang-bang
    torques as torque loads (joint 2: +tau on hub 2, -tau on link 1's tip section). Generalized-
    alpha (``scheme = "alpha"``, spectral radius rho_inf) or the trapezoidal rule with index-2
    constraints (``"trapezoidal"``: Newmark beta = 1/4, gamma = 1/2, no numerical damping),
    full Newton, steps_per_s fixed steps per second (the torque switches at 0.3 s and 0.6 s
    and the ramp ends fall on steps). ``ramp`` None: the bang-bang torques; a time [s]: the
    ramped bang-bang (:func:`ramped_bang_bang`). q2 = hub 2's angle - the slope angle of
    link 1's tip."""
    import exudyn as exu
    from exudyn import itemInterface as ei
    from exudyn.beams import GenerateStraightLineANCFCable2D

    sk = read_skeleton("two_link_flexible")
    l1, l2 = sk.links
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(ei.ObjectGround(referencePosition=[0, 0, 0]))

    def rigid(x: float, part: RigidPart) -> tuple[int, int]:
        n = mbs.AddNode(ei.NodeRigidBody2D(referenceCoordinates=[x, 0.0, 0.0]))
        return n, mbs.AddObject(ei.RigidBody2D(physicsMass=part.m, inertia=part.izz,
                                               nodeNumber=n))

    def cable(x0: float, lk) -> tuple[list, list]:  # noqa: ANN001 - a LinkSpec
        tmpl = ei.Cable2D(massPerLength=lk.beam.rhoA, bendingStiffness=lk.beam.EIz,
                          axialStiffness=lk.beam.EA)
        r = GenerateStraightLineANCFCable2D(mbs, [x0, 0, 0], [x0 + lk.length, 0, 0], N, tmpl,
                                            fixedConstraintsNode0=None)
        return r[0], r[1]

    def rigid_marker(body: int, x: float = 0.0) -> int:
        return mbs.AddMarker(ei.MarkerBodyRigid(bodyNumber=body, localPosition=[x, 0, 0]))

    def clamp(body: int, element: int, x: float) -> None:
        mbs.AddObject(ei.GenericJoint(markerNumbers=[rigid_marker(body),
                                                     rigid_marker(element, x)],
                                      constrainedAxes=[1, 1, 0, 0, 0, 1]))

    def pin(b0: int, x0: float, b1: int) -> None:
        m0 = mbs.AddMarker(ei.MarkerBodyPosition(bodyNumber=b0, localPosition=[x0, 0, 0]))
        m1 = mbs.AddMarker(ei.MarkerBodyPosition(bodyNumber=b1, localPosition=[0, 0, 0]))
        mbs.AddObject(ei.RevoluteJoint2D(markerNumbers=[m0, m1]))

    n1, h1 = rigid(0.0, l1.hub)
    pin(ground, 0.0, h1)
    c1n, c1 = cable(0.0, l1)
    clamp(h1, c1[0], 0.0)
    n2, h2 = rigid(l1.length, l2.hub)
    pin(c1[-1], l1.length / N, h2)
    _, c2 = cable(l1.length, l2)
    clamp(h2, c2[0], 0.0)
    _, pl = rigid(l1.length + l2.length, l2.tip)
    clamp(pl, c2[-1], l2.length / N)

    def bang(a: float):  # noqa: ANN202 - an Exudyn load user function
        if ramp is not None:
            return lambda mbs, t, load: [0.0, 0.0, float(ramped_bang_bang(t, a, ramp))]
        return lambda mbs, t, load: [0.0, 0.0, a if t < 0.3 else (-a if t < 0.6 else 0.0)]

    for marker, a in ((rigid_marker(h1), amps[0]), (rigid_marker(h2), amps[1]),
                      (rigid_marker(c1[-1], l1.length / N), -amps[1])):
        mbs.AddLoad(ei.LoadTorqueVector(markerNumber=marker, loadVector=[0, 0, 0],
                                        loadVectorUserFunction=bang(a)))
    coords = exu.OutputVariableType.Coordinates
    sens = [mbs.AddSensor(ei.SensorNode(nodeNumber=n, storeInternal=True,
                                        outputVariableType=coords)) for n in (n1, n2, c1n[-1])]
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.timeIntegration.endTime = T
    ss.timeIntegration.numberOfSteps = int(round(steps_per_s * T))
    ss.timeIntegration.generalizedAlpha.spectralRadius = rho_inf
    ss.timeIntegration.newton.useModifiedNewton = False
    ss.timeIntegration.adaptiveStep = adaptive  # False: every step on the fixed grid
    ss.timeIntegration.newton.relativeTolerance = newton_rtol
    ss.timeIntegration.newton.absoluteTolerance = newton_atol
    ss.timeIntegration.verboseMode = int(os.environ.get("SEG_VERBOSE", "0"))
    ss.solutionSettings.writeSolutionToFile = False
    ss.solutionSettings.sensorsWritePeriod = 0.05
    ss.displayStatistics = False
    solver = {"alpha": exu.DynamicSolverType.GeneralizedAlpha,
              "trapezoidal": exu.DynamicSolverType.TrapezoidalIndex2}[scheme]
    c0 = time.process_time()
    mbs.SolveDynamic(ss, solverType=solver)
    cpu = time.process_time() - c0
    d1, d2, dc = (mbs.GetSensorStoredData(k) for k in sens)
    out = {}
    for ts in (0.5, 1.0):
        r = int(np.argmin(abs(d1[:, 0] - ts)))
        if abs(d1[r, 0] - ts) > 1e-9:
            raise RuntimeError(f"ANCF sensor sample at {d1[r, 0]} s, expected {ts} s")
        slope = np.array([1.0, 0.0]) + dc[r, 3:5]  # reference slope (1, 0) + displacement
        out[ts] = [float(d1[r, 3]), float(d2[r, 3] - np.arctan2(slope[1], slope[0]))]
    return out, cpu


def ancf() -> dict:
    """The hard-driven arm undamped with Exudyn's ANCF cables (:func:`_ancf`), converged in
    elements and step, against the Hencky chain's reference (``exact``) and flexdyn's
    segmented rows there. Skipped (``{"skipped": ...}``) without exudyn."""
    try:
        import exudyn  # noqa: F401
    except ImportError:
        return {"skipped": "exudyn not installed (pip install '.[peers]')"}
    path = OUT / "segments.json"
    ex = json.loads(path.read_text()).get("exact", {}) if path.exists() else {}
    runs = []
    for N, S in ANCF_GRID:
        o, c = _ancf(N, S)
        runs.append({"elements_per_link": N, "steps_per_s": S, "cpu_s": c,
                     "q_0.5s": o[0.5], "q_1s": o[1.0]})
        print(runs[-1], flush=True)
    best = runs[-1]
    res = {"case": "two-link-bang-bang, amplitudes 2.0, 0.667 N m, undamped",
           "model": "Exudyn ANCFCable2D, generalized-alpha rho_inf 0.8 (_ancf)",
           "runs": runs, "reference": f"{best['elements_per_link']} elements per link, "
                                      f"{best['steps_per_s']} steps/s",
           "reference_q_0.5s": best["q_0.5s"], "reference_q_1s": best["q_1s"]}
    for r in runs:
        for key in ("q_0.5s", "q_1s"):
            r[f"rel_diff_{key}"] = (np.abs(np.array(r[key]) - best[key])
                                    / np.abs(best[key])).tolist()
    if ex:
        res["hencky_rel_diff"] = {key: (np.abs(np.array(ex[f"reference_{key}"]) - best[key])
                                        / np.abs(best[key])).tolist()
                                  for key in ("q_0.5s", "q_1s")}
        res["segmented_rel_err"] = [
            {"segments": r["segments"], "modes_per_segment": r["modes_per_segment"],
             **{f"rel_err_{key}": (np.abs(np.array(r[key]) - best[key])
                                   / np.abs(best[key])).tolist() for key in ("q_0.5s", "q_1s")}}
            for r in ex.get("rows", [])]
    return res


def bases() -> dict:
    """Few modal coordinates per link (at most 4: segments x modes 1x4, 2x2, 4x1, and 1x2,
    2x1) with the three segment bases (``carried``: clamped-free "none", clamped with the
    carried mass "mass", with mass and inertia "mass+inertia", the default), the hard-driven
    arm undamped, against the Hencky reference (``exact``) and the ANCF reference (``ancf``)
    when present. The smallest configurations within 2 % need more coordinates (``exact``)."""
    prev = json.loads((OUT / "segments.json").read_text())
    refs = {"hencky": {key: np.array(prev["exact"][f"reference_{key}"])
                       for key in ("q_0.5s", "q_1s")}}
    if "reference_q_1s" in prev.get("ancf", {}):
        refs["ancf"] = {key: np.array(prev["ancf"][f"reference_{key}"])
                        for key in ("q_0.5s", "q_1s")}
    rows = []
    for carried in ("none", "mass", "mass+inertia"):
        for k, n in ((1, 4), (2, 2), (4, 1), (1, 2), (2, 1)):
            m, t, th, cpu, dt = _bang_bang(k, n, HARD, None, 1.0, zeta=0.0, carried=carried)
            i05, i1 = int(np.argmin(abs(t - 0.5))), int(np.argmin(abs(t - 1.0)))
            r = {"segments": k, "modes_per_segment": n, "carried": carried, "dt_s": float(dt),
                 "q_0.5s": th[i05].tolist(), "q_1s": th[i1].tolist()}
            for name, ref in refs.items():
                err = [float(np.max(np.abs(np.array(r[key]) - ref[key]) / np.abs(ref[key])))
                       for key in ("q_0.5s", "q_1s")]
                r[f"max_rel_err_{name}"] = max(err)
            rows.append(r)
            print(r, flush=True)
    return {"case": "two-link-bang-bang, amplitudes 2.0, 0.667 N m, undamped; max over q1, q2 "
                    "at 0.5 s and 1 s of the relative error", "rows": rows}


#: (elements per link, steps per second) of the ANCF runs; the last is the reference
ANCF_GRID = ((4, 2000), (8, 1000), (8, 2000), (8, 4000), (16, 2000), (16, 4000), (16, 8000))


# ---------------------------------------------------------------------------------------------
# converged reference (ramped bang-bang) and the 2 % check
# ---------------------------------------------------------------------------------------------

#: ANCF runs of the converged reference (generalized-alpha, spectral radius CONV_RHO, fixed
#: steps, the ramped torques): elements per link -> steps per second, each a halving of the
#: step of the one before; the step is converged where the largest relative change of q1, q2
#: at 0.5 s and 1 s over a halving is below CONV_STEP_TOL
CONV_ANCF = {8: (1000, 2000, 4000, 8000, 16000), 16: (4000, 8000, 16000), 32: (8000, 16000)}
CONV_RHO = 0.9
CONV_STEP_TOL = 1e-3
#: Hencky chain elements per link (DOP853, rtol 1e-9; 32 per link costs about 6 CPU minutes)
CONV_HENCKY = (8, 16)
#: flexdyn configurations checked (segments per link, modes per segment)
CONV_CHECK = ((8, 2), (8, 4), (8, 1), (4, 4), (4, 2), (2, 2), (1, 4))
#: configurations also run at half their step (flexdyn's step convergence)
CONV_STEP_CHECK = ((4, 2), (2, 2))
KEYS = ("q_0.5s", "q_1s")
READING = ("'at most 8 segments and 4 modes per link' read as at most 8 segments per link, "
           "each segment with at most 4 modes (8 segments of 4 modes each could not be 4 "
           "modes per link); 8 x 2 = 16 modal coordinates per link is admissible")


def _qvec(r: dict) -> np.ndarray:
    """(q1(0.5 s), q2(0.5 s), q1(1 s), q2(1 s)) of a run record [rad]."""
    return np.concatenate([np.asarray(r[k], dtype=float) for k in KEYS])


def _rel(a: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return np.abs(a - ref) / np.abs(ref)


def _richardson(coarse: np.ndarray, fine: np.ndarray, order: np.ndarray | float
                ) -> np.ndarray:
    """Richardson estimate |fine - exact| ~ |fine - coarse| / (2^p - 1) for a halving."""
    return np.abs(fine - coarse) / (2.0 ** np.asarray(order) - 1.0)


def _observed_order(q: list[np.ndarray]) -> np.ndarray:
    """Observed convergence order per quantity from the last three of a halving sequence,
    log2 |q1 - q0| / |q2 - q1|, clipped to [1, 4] (1 where the changes do not decrease:
    the conservative choice)."""
    d0, d1 = np.abs(q[-2] - q[-3]), np.abs(q[-1] - q[-2])
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.log2(d0 / d1)
    return np.clip(np.where(np.isfinite(p), p, 1.0), 1.0, 4.0)


def converged(quick: bool = False) -> dict:
    """The ramped hard-driven arm (:func:`ramped_bang_bang`, ramp RAMP), undamped: a reference
    converged in mesh and step (Exudyn ANCF cables, trapezoidal rule), the Hencky chain beside
    it, and flexdyn's segmented links (CONV_CHECK) against it. ``quick``: reuse the runs cached
    in bench/results/segments.json ``converged`` (same model, elements, step and ramp); the
    record is written after every run, so an interrupted run resumes."""
    path = OUT / "segments.json"
    res = json.loads(path.read_text()) if path.exists() else {}
    old = res.get("converged", {}) if quick else {}
    cache = {(r["model"], r["elements_per_link"], r.get("steps_per_s")): r
             for r in old.get("reference_runs", []) if r.get("ramp_s") == RAMP}
    out = {"case": "two-link-bang-bang, amplitudes 2.0, 0.667 N m, undamped, the bang-bang "
                   f"torques ramped linearly over {RAMP * 1e3:g} ms after each switch "
                   "(ramped_bang_bang), identically in every model",
           "ramp_s": RAMP, "reading": READING,
           "newton": "full Newton, relative tolerance 1e-4, absolute 1e-7 (the residual's "
                     "round-off floor is above 1e-5 relative on the first steps of the "
                     "32-element mesh); 8 elements x 4000 steps/s at 1e-6 / 1e-10 gives the "
                     "same q to 1e-6 relative (newton_tolerance_check)",
           "reference_runs": []}
    if "newton_tolerance_check" in old:
        out["newton_tolerance_check"] = old["newton_tolerance_check"]

    def save() -> None:
        out["machine"] = _machine()
        res["converged"] = out
        path.write_text(json.dumps(res, indent=1))

    def run(model: str, N: int, S: int | None) -> dict:
        if (model, N, S) in cache:
            r = cache[(model, N, S)]
        else:
            if model == "ancf":
                o, c = _ancf(N, S, ramp=RAMP, scheme="alpha", rho_inf=CONV_RHO,
                             adaptive=False, newton_rtol=1e-4, newton_atol=1e-7)
            else:
                oh, c = _hencky(N, HARD, ramp=RAMP)
                o = {k: oh[k].tolist() for k in (0.5, 1.0)}
            r = {"model": model, "elements_per_link": N, "steps_per_s": S, "ramp_s": RAMP,
                 "cpu_s": c, "q_0.5s": list(o[0.5]), "q_1s": list(o[1.0])}
        out["reference_runs"].append(r)
        print(r, flush=True)
        save()
        return r

    # ANCF: step halving per mesh; the step's order observed on the finest mesh with three
    # steps; the mesh sequence at the finest step all meshes share; the reference is the
    # finest mesh at its finest step, its error the step estimate plus the mesh estimate
    seqs = {N: [run("ancf", N, S) for S in steps] for N, steps in CONV_ANCF.items()}
    table = []
    p_step = np.full(4, 2.0)
    for N, seq in seqs.items():
        qs = [_qvec(r) for r in seq]
        for a, b in zip(seq[:-1], seq[1:], strict=True):
            b["max_rel_change_vs_twice_the_step"] = float(np.max(_rel(_qvec(b), _qvec(a))))
        if len(qs) >= 3:
            p_step = _observed_order(qs)
        row = {"elements_per_link": N, "steps_per_s": seq[-1]["steps_per_s"],
               "q": qs[-1].tolist(), "step_order_observed": p_step.tolist()}
        if len(qs) >= 2:
            est = _richardson(qs[-2], qs[-1], p_step) / np.abs(qs[-1])
            row.update(max_rel_change_last_halving=seq[-1]["max_rel_change_vs_twice_the_step"],
                       step_converged=bool(seq[-1]["max_rel_change_vs_twice_the_step"]
                                           < CONV_STEP_TOL),
                       step_error_est_rel=est.tolist())
        table.append(row)
    out["ancf_convergence"] = table
    common = max(set.intersection(*(set(v) for v in CONV_ANCF.values())))
    mesh_q = [_qvec(next(r for r in seq if r["steps_per_s"] == common))
              for seq in seqs.values()]
    pm = _observed_order(mesh_q) if len(mesh_q) >= 3 else np.full(4, 4.0)
    s_max = max(max(v) for v in CONV_ANCF.values())
    n_ref = max(N for N, v in CONV_ANCF.items() if s_max in v)
    ref = _qvec(seqs[n_ref][-1])
    mesh_est = _richardson(mesh_q[-2], mesh_q[-1], pm) / np.abs(mesh_q[-1])
    step_est = np.array(next(r for r in table if r["elements_per_link"] == n_ref)
                        ["step_error_est_rel"])
    ref_err = mesh_est + step_est
    out["reference"] = {"model": "Exudyn ANCFCable2D, generalized-alpha (spectral radius "
                                 f"{CONV_RHO}), fixed steps",
                        "elements_per_link": n_ref, "steps_per_s": s_max,
                        "q_0.5s": ref[:2].tolist(), "q_1s": ref[2:].tolist(),
                        "mesh_sequence_steps_per_s": common,
                        "mesh_sequence_q": [q.tolist() for q in mesh_q],
                        "mesh_order_observed": pm.tolist(),
                        "mesh_error_est_rel": mesh_est.tolist(),
                        "step_error_est_rel": step_est.tolist(),
                        "error_est_rel": ref_err.tolist(),
                        "max_error_est_rel": float(np.max(ref_err))}
    save()

    # Hencky chain: q1 converges as h^2; q2 is measured against link 1's last (half) rigid
    # element while that tip carries the joint-2 torque's reaction (curvature M / EI there), so
    # its angle differs from the tip slope by O(h): Richardson with p = 1 and p = 2 bracket the
    # limit. The certifying reference is ANCF.
    hq = [_qvec(run("hencky", N, None)) for N in CONV_HENCKY]
    h1 = hq[-1] + (hq[-1] - hq[-2])
    h2 = hq[-1] + (hq[-1] - hq[-2]) / 3.0
    lo, hi = np.minimum(h1, h2), np.maximum(h1, h2)
    gap = np.maximum(np.maximum(lo - ref, ref - hi), 0.0) / np.abs(ref)
    out["hencky"] = {"elements_per_link": list(CONV_HENCKY),
                     "q": [q.tolist() for q in hq],
                     "richardson_p1_q": h1.tolist(), "richardson_p2_q": h2.tolist(),
                     "finest_rel_diff_vs_reference": _rel(hq[-1], ref).tolist(),
                     "richardson_p1_rel_diff_vs_reference": _rel(h1, ref).tolist(),
                     "richardson_p2_rel_diff_vs_reference": _rel(h2, ref).tolist(),
                     "reference_outside_bracket_rel": gap.tolist(),
                     "agrees_within_0.1pct": bool(np.all(gap <= 1e-3))}
    save()

    # flexdyn segmented links against the reference
    rows = []
    prev = {(r["segments"], r["modes_per_segment"], r["dt_s"]): r
            for r in old.get("check", [])}
    for k, n in CONV_CHECK:
        hit = [r for key, r in prev.items() if key[:2] == (k, n)]
        if hit:
            r = hit[0]
        else:
            m, t, th, cpu, dt = _bang_bang(k, n, HARD, None, 1.0, zeta=0.0, ramp=RAMP)
            i05, i1 = int(np.argmin(abs(t - 0.5))), int(np.argmin(abs(t - 1.0)))
            r = {"segments": k, "modes_per_segment": n, "modal_coordinates_per_link": k * n,
                 "dt_s": dt, "cpu_s": cpu, "steps": int(round(1.0 / dt)),
                 "q_0.5s": th[i05].tolist(), "q_1s": th[i1].tolist(),
                 "link1_max_deflection_ratio": m.get("link1_max_deflection_ratio")}
        err = _rel(_qvec(r), ref)
        r["rel_err"] = err.tolist()
        r["max_rel_err"] = float(np.max(err))
        r["within_2pct"] = bool(np.max(err) <= 0.02)
        r["within_2pct_with_reference_error"] = bool(np.max(err + ref_err) <= 0.02)
        r["admissible"] = bool(k <= 8 and n <= 4)
        rows.append(r)
        print(r, flush=True)
        out["check"] = rows
        save()
    ok = [f"{r['segments']}x{r['modes_per_segment']}" for r in rows
          if r["admissible"] and r["within_2pct_with_reference_error"]]
    out["acceptance"] = {"holds": bool(ok), "configurations_within_2pct": ok,
                         "reading": READING}
    # flexdyn's own step convergence: the checked rows rerun at half their RK4 step
    halves = {(r["segments"], r["modes_per_segment"]): r for r in old.get("step_check", [])}
    out["step_check"] = []
    for r in rows:
        k, n = r["segments"], r["modes_per_segment"]
        if (k, n) not in CONV_STEP_CHECK:
            continue
        h = halves.get((k, n))
        if h is None:
            _, t, th, cpu, dt = _bang_bang(k, n, HARD, r["dt_s"] / 2, 1.0, zeta=0.0, ramp=RAMP)
            i05, i1 = int(np.argmin(abs(t - 0.5))), int(np.argmin(abs(t - 1.0)))
            h = {"segments": k, "modes_per_segment": n, "dt_s": dt, "cpu_s": cpu,
                 "q_0.5s": th[i05].tolist(), "q_1s": th[i1].tolist()}
        h["max_rel_change_vs_twice_the_step"] = float(np.max(_rel(_qvec(h), _qvec(r))))
        out["step_check"].append(h)
        print(h, flush=True)
        save()
    return out


def speed(repeats: int = 3, duration: float = 2.0) -> dict:
    rows = []
    for k, n in ((4, 1), (4, 2)):
        _bang_bang(k, n, (0.3, 0.1), None, 0.05)  # warm: compilation
        rf, cpu = [], []
        for _ in range(repeats):
            m, _, _, c, dt = _bang_bang(k, n, (0.3, 0.1), None, duration)
            rf.append(m["realtime_factor"])
            cpu.append(duration / c)
        sc = load_scenario("two-link-bang-bang")
        sc = dataclasses.replace(sc, data=dict(sc.data, flexarm=dict(sc.data["flexarm"],
                                                                     modes=n)))
        rows.append({"segments_per_link": k, "modes_per_segment": n,
                     "dt_s": float(dt), "max_stable_dt_s": m["max_stable_dt_s"],
                     "realtime_factors": sorted(rf), "realtime_factor_median": sorted(rf)[1],
                     "cpu_realtime_factors": sorted(cpu),
                     **kernel_cpu(sc, k, dt, steps=max(200, int(0.2 / dt)))})
        print(rows[-1], flush=True)
    unseg = json.loads((OUT / "flexarm_speed.json").read_text())
    return {"scenario": "two-link-bang-bang (0.3 / 0.1 N m), RK4, 1 kHz outputs",
            "duration_s": duration, "floor": 2.0, "rows": rows,
            "unsegmented_4_modes": {k: unseg[k] for k in ("realtime_factor_median",
                                                          "cpu_realtime_factors", "machine")},
            "machine": _machine()}


if __name__ == "__main__":
    quick = "--quick" in sys.argv
    args = [a for a in sys.argv[1:] if a != "--quick"]
    what = args[0] if args else "all"
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / "segments.json"
    for name, fn in (("static", static), ("dynamic", dynamic), ("speed", speed),
                     ("exact", exact), ("ancf", ancf), ("bases", bases),
                     ("converged", converged)):
        if what in (name, "all"):
            if name == "converged":
                try:
                    import exudyn  # noqa: F401
                except ImportError:
                    res = json.loads(path.read_text()) if path.exists() else {}
                    res.setdefault("converged", {})["skipped"] = \
                        "exudyn not installed (pip install '.[peers]')"
                    path.write_text(json.dumps(res, indent=1))
                    continue
                out = converged(quick)
            else:
                out = fn()
            res = json.loads(path.read_text()) if path.exists() else {}
            res[name] = out
            res[name]["machine"] = _machine()
            path.write_text(json.dumps(res, indent=1))
    res = json.loads(path.read_text())
    print(json.dumps({k: v.get("rows", v) for k, v in res.items()}, indent=1)[:4000])
