"""The spatial assembly's constrained dynamics against Pinocchio's ``constraintDynamics`` on a
rigid closed chain in 3-D: two UR5 arms (example-robot-data) whose tool0 frames are welded with
a fixed relative rotation, six non-redundant constraint rows on twelve joints. Pinocchio solves
the same KKT system (Carpentier et al., "Proximal and sparse resolution of constrained dynamic
equations", RSS 2021) with its proximal iterations run to convergence, which removes the
regularisation; the two must agree to round-off in accelerations and multipliers (Pinocchio
reports the constraint force in the LOCAL frame of the first constraint placement, flexdyn in
world axes: lam = (R1 f, R1 m)). Both arm backends: the compiled serial-chain kernel and the
Pinocchio calls."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from flexdyn.assembly.spatial import ArmBody3D, Assembly3D, Weld3D, constrained_dynamics, evaluate
from flexdyn.rigid import arm as A
from flexdyn.rigid.ik import solve_ik
from flexdyn.rigid.robots import load_arm
from helpers import renamed_model
from tolerances import CONSTRAINT_DYNAMICS_3D_REL

G = (0.0, 0.0, -9.81)
R_OFF = pin.rpy.rpyToMatrix(0.0, np.pi, 0.3)


@pytest.fixture(scope="module", params=["compiled", "pinocchio"])
def chain(request):
    left = load_arm("ur5", name="left", gravity=G)
    base = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, np.pi), np.array([0.8, 0.1, 0.0]))
    right = load_arm("ur5", base=base, name="right", gravity=G)
    asm = Assembly3D([ArmBody3D(left, backend=request.param),
                      ArmBody3D(right, backend=request.param)],
                     [Weld3D("grip", "weld", "left", "tool0", "right", "tool0", R_OFF)])
    full = pin.appendModel(renamed_model(left.model, "l_"), renamed_model(right.model, "r_"),
                           0, pin.SE3.Identity())
    full.gravity = pin.Motion(np.array(G), np.zeros(3))
    f1 = full.frames[full.getFrameId("l_tool0")]
    f2 = full.frames[full.getFrameId("r_tool0")]
    cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, full, f1.parentJoint,
                                  f1.placement, f2.parentJoint,
                                  f2.placement * pin.SE3(R_OFF, np.zeros(3)), pin.LOCAL)
    return left, right, asm, full, [cm]


def _closed_configuration(left, right, qL):  # noqa: ANN001, ANN202
    """qR closing the weld for the left arm at qL (R1 = R2 R_off, p1 = p2)."""
    oMl = A.frame_placement(left, left.create_data(), qL, "tool0")
    target = pin.SE3(oMl.rotation @ R_OFF.T, oMl.translation.copy())
    ik = solve_ik(right, right.create_data(), "tool0", target,
                  np.array([0.5, -1.5, 1.5, -0.5, 1.2, 0.0]), tol=1e-14)
    return ik.q, oMl.rotation


def test_accelerations_and_multipliers_equal_pinocchio(chain) -> None:
    left, right, asm, full, cms = chain
    cds = [c.createData() for c in cms]
    pdata = full.createData()
    pin.initConstraintDynamics(full, pdata, cms, cds)
    prox = pin.ProximalSettings(1e-14, 1e-10, 200)
    rng = np.random.default_rng(7)
    checked = 0
    for qL in ([-0.5, -1.2, 1.4, -0.6, -1.2, 0.3], [-0.3, -1.0, 1.2, -0.9, -1.4, 0.8],
               [-0.6, -1.4, 1.6, -0.4, -1.0, -0.2]):
        qL = np.array(qL)
        qR, R1 = _closed_configuration(left, right, qL)
        q = np.r_[qL, qR]
        _, _, phi, Amat, _ = evaluate(asm, q, np.zeros(asm.nv))
        assert np.max(np.abs(phi)) < 1e-12  # the chain is closed
        assert np.linalg.matrix_rank(Amat) == 6  # non-redundant welds
        null = np.linalg.svd(Amat)[2][6:].T
        for _ in range(2):
            v = null @ rng.normal(size=6)  # a velocity the weld admits
            tau = rng.normal(scale=5.0, size=asm.nv)
            a, lam = constrained_dynamics(asm, q, v, tau)
            a_pin = pin.constraintDynamics(full, pdata, q, v, tau, cms, cds, prox)
            lam_pin = pdata.lambda_c.copy()
            assert np.max(np.abs(a - a_pin)) <= CONSTRAINT_DYNAMICS_3D_REL * np.max(np.abs(a))
            want = np.r_[R1 @ lam_pin[:3], R1 @ lam_pin[3:]]
            assert np.max(np.abs(lam - want)) <= CONSTRAINT_DYNAMICS_3D_REL * np.max(np.abs(lam))
            checked += 1
    assert checked == 6
