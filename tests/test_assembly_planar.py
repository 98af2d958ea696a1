"""Planar assembly (attachments + KKT + projection): the rigid-beam assembly against the
object-space model, and a flexible (Craig-Bampton) beam welded between the two S0 arms, passive:
energy balance, constraint residuals, boundary-wrench statics."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.assembly import object_space as osm
from flexdyn.assembly.planar import (
    ArmBody,
    Assembly,
    AssemblySystem,
    Attachment,
    RigidBody2D,
    constrained_dynamics,
    constraints,
)
from flexdyn.errors import UnknownFrameError
from flexdyn.scenario.runner import simulate_system
from flexdyn.sim.integrators import IntegratorSettings
from flexdyn.studies.s0.model import s0_model
from helpers import s0_flexible
from tolerances import OBJECT_SPACE_KKT

L, MASS = 0.45, 0.68


@pytest.fixture(scope="module")
def model():
    return s0_model()


def rigid_assembly(model) -> Assembly:
    beam = RigidBody2D("beam", MASS, MASS * L**2 / 12.0)
    a1, a2 = model.arms
    return Assembly([ArmBody(a1), ArmBody(a2), beam],
                    [Attachment("left", "weld", a1.name, "ee", "beam", (-L / 2, 0.0)),
                     Attachment("right", "weld", a2.name, "ee", "beam", (L / 2, 0.0, np.pi))])


def test_rigid_beam_assembly_matches_object_space_model(model, rng) -> None:
    asm = rigid_assembly(model)
    data = model.create_data()
    for _ in range(10):
        X = np.array([0.1 * rng.uniform(-1, 1), 0.1 + 0.1 * rng.uniform(-1, 1),
                      0.2 * rng.uniform(-1, 1)])
        Xd = rng.normal(size=3)
        q = osm.joint_configuration(model, data, X)
        qd = osm.joint_velocity(model, data, q, X, Xd)
        tau = rng.normal(scale=5.0, size=6)
        qa = np.concatenate([q, X])
        va = np.concatenate([qd, Xd])
        assert np.max(np.abs(constraints(asm, qa)[0])) < 1e-12
        a, lam = constrained_dynamics(asm, qa, va, np.concatenate([tau, np.zeros(3)]))
        Xdd = osm.accelerations(model, data, q, qd, tau)
        assert np.max(np.abs(a[6:] - Xdd)) < OBJECT_SPACE_KKT * max(1.0, np.max(np.abs(Xdd)))
        # the multipliers are the wrenches of the arms on the beam with sign -lam (world axes)
        f_o = osm.grasp_wrenches(model, data, q, qd, tau)
        assert np.allclose(-lam, f_o, rtol=1e-9, atol=1e-9)


def test_flexible_beam_held_by_two_arms_passive(model) -> None:
    """Released from a horizontal, undeformed beam under gravity: the beam starts vibrating, the
    welds hold to round-off (projection) and the energy balance closes at RK4 accuracy."""
    asm, qa, _ = s0_flexible(model)
    assert np.max(np.abs(constraints(asm, qa)[0])) < 1e-12
    sysm = AssemblySystem(asm)
    x0 = np.concatenate([qa, np.zeros(asm.nv), [0.0, 0.0]])
    res = simulate_system(sysm, x0, IntegratorSettings(method="rk4", dt=1e-4, duration=0.03),
                          False)
    assert res.metrics["max_constraint_residual_m"] < 1e-9
    assert res.metrics["max_constraint_residual_rad"] < 1e-9
    assert res.metrics["energy_balance_rel"] < 1e-6
    eta = res["q"][:, 9:]
    assert np.max(np.abs(eta)) > 1e-6  # the beam really deforms


def test_static_boundary_forces_sum_to_weight(model) -> None:
    """Rigid beam held level at rest with the static torques of the object-space model: zero
    acceleration, and the vertical forces of the arms on the beam carry its weight."""
    asm = rigid_assembly(model)
    data = model.create_data()
    X = np.array([0.0, 0.1, 0.0])
    q = osm.joint_configuration(model, data, X)
    _, _, G = osm.terms(model, data, X, np.zeros(3), q)
    tau = osm.distribute(model, data, q, np.zeros(6), G)
    a, lam = constrained_dynamics(asm, np.concatenate([q, X]), np.zeros(9),
                                  np.concatenate([tau, np.zeros(3)]))
    assert np.max(np.abs(a)) < 1e-9
    wrench_on_beam = -lam
    assert wrench_on_beam[1] + wrench_on_beam[4] == pytest.approx(MASS * 9.81, rel=1e-12)


def test_bad_attachment_point(model) -> None:
    a1, a2 = model.arms
    with pytest.raises(UnknownFrameError):
        Assembly([ArmBody(a1), RigidBody2D("b", 1.0, 1.0)],
                 [Attachment("x", "weld", a1.name, "hand", "b", (0.0, 0.0))])
