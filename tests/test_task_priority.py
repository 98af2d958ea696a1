"""Task-priority redundancy resolution on the planar 3R arm of urdf/s0_arm:
primary task exact, Nakamura's secondary exact / least squares, Chiaverini's closed form and
boundedness through an algorithmic singularity, damped least squares at a kinematic
singularity, the clearance task, the predicted deflection of the spheres of influence."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.control.task_priority import (
    DampingSettings,
    Obstacle,
    chiaverini,
    clearance_task,
    damped_pinv,
    influence_distance,
    nakamura,
    position_task,
    predicted_deflection,
    predicted_modal_coordinates,
    progress_task,
)
from flexdyn.flexarm import FlexArm, static_deflection
from flexdyn.rigid import load_arm
from helpers import REPO
from tolerances import (
    TASK_CLOSED_FORM_REL,
    TASK_POINT_JACOBIAN_FD,
    TASK_PRIMARY_ABS,
    TASK_SECONDARY_REL,
)

S0_ARM = REPO / "urdf" / "s0_arm.urdf"
TWO = REPO / "urdf" / "two_link_flexible.urdf"


@pytest.fixture(scope="module")
def arm3r():
    arm = load_arm(S0_ARM)
    return arm, arm.create_data()


def _tip(arm3r, q):
    arm, data = arm3r
    return position_task(arm, data, q, arm.ee_frame)


def test_primary_exact_and_nakamura_secondary(arm3r, rng):
    """Away from singularities, damping off: J1 qdot = x1dot to 1e-12 (both forms);
    Nakamura's secondary exact when J2 P1 has full row rank (orientation row), the
    numpy.linalg.lstsq solution otherwise (a 2-row secondary on the one-dimensional null
    space)."""
    for _ in range(5):
        q = np.array([rng.uniform(-1, 1), rng.uniform(0.4, 2.0), rng.uniform(0.4, 2.0)])
        _, J1 = _tip(arm3r, q)
        assert np.linalg.svd(J1, compute_uv=False).min() > 0.05
        dx1 = rng.normal(size=2)
        J2 = np.ones((1, 3))  # end-effector orientation rate
        dx2 = rng.normal(size=1)
        for form in (nakamura, chiaverini):
            qd = form(J1, dx1, J2, dx2)
            assert np.abs(J1 @ qd - dx1).max() < TASK_PRIMARY_ABS
        qd = nakamura(J1, dx1, J2, dx2)
        assert np.abs(J2 @ qd - dx2).max() < TASK_SECONDARY_REL * max(1.0, np.abs(dx2).max())
        # two secondary rows on a one-dimensional null space: least squares
        J2b = rng.normal(size=(2, 3))
        dx2b = rng.normal(size=2)
        qd = nakamura(J1, dx1, J2b, dx2b)
        J1p = J1.T @ np.linalg.inv(J1 @ J1.T)
        P1 = np.eye(3) - J1p @ J1
        z = np.linalg.lstsq(J2b @ P1, dx2b - J2b @ J1p @ dx1, rcond=None)[0]
        assert np.abs(qd - (J1p @ dx1 + z)).max() < TASK_SECONDARY_REL * np.abs(qd).max()
        assert np.abs(J2b @ qd - dx2b).max() > 1e-6  # really not attainable


def test_chiaverini_closed_form_and_bounded_through_algorithmic_singularity(arm3r, rng):
    """Chiaverini's form equals J1^T (J1 J1^T)^-1 x1dot + P1 J2^T (J2 J2^T)^-1 x2dot; along a
    path through an algorithmic singularity (J2 P1 = 0 with J1, J2 of full rank) it stays
    bounded by |J1^+ x1dot| + |J2^+ x2dot| while Nakamura's form blows up."""
    # closed form at random regular configurations
    for _ in range(3):
        q = np.array([rng.uniform(-1, 1), rng.uniform(0.4, 2.0), rng.uniform(0.4, 2.0)])
        _, J1 = _tip(arm3r, q)
        J2 = rng.normal(size=(1, 3))
        dx1, dx2 = rng.normal(size=2), rng.normal(size=1)
        J1p = J1.T @ np.linalg.inv(J1 @ J1.T)
        ref = J1p @ dx1 + (np.eye(3) - J1p @ J1) @ (J2.T @ np.linalg.inv(J2 @ J2.T) @ dx2)
        err = np.abs(chiaverini(J1, dx1, J2, dx2) - ref).max()
        assert err < TASK_CLOSED_FORM_REL * np.abs(ref).max()
    # an algorithmic singularity: the null vector of the tip Jacobian n = J1[0] x J1[1] has
    # 1 . n = l1 l2 sin(q2), so at q2 = 0 (q3 away from 0 and pi) the orientation row is
    # orthogonal to the self-motion while J1 and J2 keep full rank
    qs = np.array([0.0, 0.0, 1.2])
    _, J1s = _tip(arm3r, qs)
    assert abs(np.ones(3) @ np.cross(J1s[0], J1s[1])) < 1e-15
    dx1, dx2 = np.array([0.1, -0.05]), np.array([0.2])
    J2 = np.ones((1, 3))
    bound = 0.0
    nak, chi = [], []
    for s in np.concatenate([np.linspace(-0.05, 0.05, 21), [1e-7, -1e-7]]):
        _, J1 = _tip(arm3r, qs + s * np.array([0.0, 1.0, 0.0]))
        assert np.linalg.svd(J1, compute_uv=False).min() > 0.05  # not kinematically singular
        nak.append(np.linalg.norm(nakamura(J1, dx1, J2, dx2)))
        chi.append(np.linalg.norm(chiaverini(J1, dx1, J2, dx2)))
        bound = max(bound, np.linalg.norm(np.linalg.pinv(J1) @ dx1)
                    + np.linalg.norm(np.linalg.pinv(J2) @ dx2))
    assert max(chi) <= bound * (1 + 1e-12)
    assert max(nak) > 1e3 * max(chi)


def test_damped_least_squares_at_kinematic_singularity(arm3r):
    """Stretched arm (tip Jacobian of rank 1): with variable damping the rates stay below
    |x1dot| / (2 lambda_max) per singular direction, and the damping vanishes above eps."""
    _, J1 = _tip(arm3r, np.zeros(3))
    s = np.linalg.svd(J1, compute_uv=False)
    assert s.min() < 1e-12
    damp = DampingSettings(threshold=0.05, max_damping=0.1)
    dx1 = np.array([0.3, 0.4])
    qd = damped_pinv(J1, damp) @ dx1
    assert np.isfinite(qd).all() and np.linalg.norm(qd) <= (np.linalg.norm(dx1)
                                                              / (2 * 0.1) + 1e-12)
    _, Jr = _tip(arm3r, np.array([0.2, 1.0, 1.0]))
    assert np.allclose(damped_pinv(Jr, damp), np.linalg.pinv(Jr), rtol=0, atol=1e-14)


def test_clearance_task_and_progress_task(arm3r):
    """Straight arm along x, a circle above link 2: the clearance equals the closed form, the
    task is active inside the influence distance only; with the progress task held at zero, a
    Chiaverini step increases the clearance at first order."""
    arm, data = arm3r
    def sampled(q):
        pts, jac = [], []
        for f in ["joint1", "joint2", "joint3", arm.ee_frame]:
            p, J = position_task(arm, data, q, f)
            pts.append(p)
            jac.append(J)
        P, JP = [], []  # the centre line between frame origins (straight rigid links)
        for a in range(3):
            for s in np.linspace(0, 1, 101)[:-1]:
                P.append((1 - s) * pts[a] + s * pts[a + 1])
                JP.append((1 - s) * jac[a] + s * jac[a + 1])
        return np.array(P + [pts[-1]]), np.array(JP + [jac[-1]]), pts

    P, JP, pts = sampled(np.zeros(3))
    xm = 0.5 * (pts[1][0] + pts[2][0])  # mid-link 2: a sample point
    ob = Obstacle((xm, 0.1), 0.03)
    J2, dx2, clear = clearance_task(P, JP, [ob], influence=0.2, gain=1.0, link_radius=0.01)
    assert clear[0] == pytest.approx(0.1 - 0.03 - 0.01, abs=1e-12)
    assert J2.shape == (1, 3) and dx2[0] > 0
    assert clearance_task(P, JP, [ob], influence=0.01, gain=1.0)[0].shape == (0, 3)
    q = np.array([0.0, 0.4, -0.6])  # off the kinematic singularity, link 2 under the obstacle
    P, JP, _ = sampled(q)
    J2, dx2, _ = clearance_task(P, JP, [ob], influence=0.2, gain=1.0, link_radius=0.01)
    _, Jt = _tip(arm3r, q)
    J1 = progress_task(Jt, (1.0, 0.0))
    assert J1.shape == (1, 3) and np.allclose(J1, Jt[:1])
    qd = chiaverini(J1, [0.0], J2, dx2)
    assert abs(J1 @ qd)[0] < TASK_PRIMARY_ABS
    assert (J2 @ qd)[0] > 0  # the clearance grows


def test_predicted_deflection_is_the_quasi_static_one():
    """At rest in gravity the predicted modal coordinates are the static deflection of the
    model to first order in the deflection (stiff links: w/L ~ 1e-3); with a joint
    acceleration they are linear in it; the influence distance grows with them."""
    arm = FlexArm(TWO, n_modes=2, gravity=(0.0, -9.81), stiffness_scale=50.0)
    th = np.array([0.2, 0.5])
    pred = predicted_modal_coordinates(arm, th, np.zeros(2), np.zeros(2))
    stat = static_deflection(arm, th)[0][arm.nj:arm.nj + arm.nd]
    assert np.abs(pred - stat).max() < 2e-2 * np.abs(stat).max()
    a = np.array([3.0, -2.0])
    lin = (predicted_modal_coordinates(arm, th, np.zeros(2), a) - pred)
    lin2 = (predicted_modal_coordinates(arm, th, np.zeros(2), 2 * a) - pred)
    assert np.allclose(lin2, 2 * lin, rtol=1e-9, atol=0)
    # the deflection at the tip of link 2 is the arm's own tip deflection at those coordinates
    q, _ = arm.configure(np.r_[th, pred])
    w_tip = predicted_deflection(arm, th, np.zeros(2), np.zeros(2), 1, 0.4)
    assert w_tip == pytest.approx(arm.tip_deflections(q)[1], rel=1e-12)
    assert abs(w_tip) > 1e-4
    assert influence_distance(0.1, w_tip) == pytest.approx(0.1 + 2 * abs(w_tip))


def test_point_jacobian_on_a_link_matches_finite_differences(arm3r, rng):
    """A point fixed in link 2's frame: position from the frame placement, Jacobian against
    central differences (h = 1e-6: truncation ~1e-12, round-off ~1e-10)."""
    arm, data = arm3r
    off = np.array([0.1, 0.02, 0.0])
    q = rng.uniform(-1, 1, 3)
    p, J = position_task(arm, data, q, "joint2", offset=off)
    Jfd = np.empty_like(J)
    for k in range(3):
        dq = np.zeros(3)
        dq[k] = 1e-6
        Jfd[:, k] = (position_task(arm, data, q + dq, "joint2", offset=off)[0]
                     - position_task(arm, data, q - dq, "joint2", offset=off)[0]) / 2e-6
    assert np.abs(J - Jfd).max() < TASK_POINT_JACOBIAN_FD
    assert p.shape == (2,) and J.shape == (2, 3)
