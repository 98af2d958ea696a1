"""Rigid limit of the flexible-beam assembly: with EI scaled by 1e6 the S0
assembly's object trajectory over 2 s of the same controlled motion matches the rigid-beam
assembly (inertia m L^2 / 12, the Euler-Bernoulli value) to 1e-6 m and 1e-6 rad, both integrated
adaptively at rtol 1e-10 (the stiff one with Radau: its beam modes are ~1000x faster).
Accelerations differ instantaneously (the modal coordinates carry inertia), so trajectories are
compared."""

from __future__ import annotations

import numpy as np

from flexdyn.assembly.planar import ArmBody, Assembly, AssemblySystem, Attachment, RigidBody2D
from flexdyn.assembly.statics import static_hold
from flexdyn.runners.assembly import build_assembly
from flexdyn.scenario.loader import load_scenario
from flexdyn.sim.integrators import IntegratorSettings, integrate
from tolerances import STIFF_RIGID_LIMIT

L = 0.45


def joint_pd(q_hold: np.ndarray, tau_hold: np.ndarray, nv: int):  # noqa: ANN201
    """Joint-space PD about the holding posture with a slow asymmetric sinusoidal reference."""
    shape = np.array([1.0, 0.5, 0.0, -0.3, 0.0, 0.2])

    def torque(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau = np.zeros(nv)
        ref = q_hold + 0.05 * np.sin(np.pi * t) * shape
        tau[:6] = tau_hold + 400.0 * (ref - q[:6]) - 40.0 * v[:6]
        return tau

    return torque


def test_stiff_flexible_assembly_matches_rigid_beam_assembly() -> None:
    sc = load_scenario("s0-passive")
    sc.data["beams"][0]["stiffness_scale"] = 1e6
    asm_f, q_seed, info = build_assembly(sc)
    hold = static_hold(asm_f, "beam", sc.data["initial"]["pose"], q_seed=q_seed)
    m = info["beams"]["beam"].mass_total
    arms = [b for b in asm_f.bodies if isinstance(b, ArmBody)]
    asm_r = Assembly([*arms, RigidBody2D("beam", m, m * L**2 / 12.0)],
                     [Attachment("l", "weld", "left", "ee", "beam", (-L / 2, 0.0)),
                      Attachment("r", "weld", "right", "ee", "beam", (L / 2, 0.0, np.pi))])
    runs = {}
    for name, asm, q0, solver in (("rigid", asm_r, hold.q[:9], "DOP853"),
                                  ("flexible", asm_f, hold.q, "Radau")):
        system = AssemblySystem(asm, torque=joint_pd(hold.q[:6], hold.tau[:6], asm.nv))
        x0 = np.concatenate([q0, np.zeros(asm.nv), [0.0, 0.0]])
        traj = integrate(system, x0, IntegratorSettings(
            method="adaptive", dt=0.01, duration=2.0, rtol=1e-10, atol=1e-12, solver=solver),
            progress=False)
        runs[name] = np.asarray(traj.x)[:, 6:9]
    X_r, X_f = runs["rigid"], runs["flexible"]
    assert np.ptp(X_r[:, 0]) > 1e-3 and np.ptp(X_r[:, 2]) > 1e-3  # it really moves and turns
    err = np.abs(X_r - X_f).max(axis=0)
    print("rigid-limit max |X_rigid - X_flexible| (m, m, rad):", err)
    assert err[0] < STIFF_RIGID_LIMIT and err[1] < STIFF_RIGID_LIMIT, err
    assert err[2] < STIFF_RIGID_LIMIT, err
