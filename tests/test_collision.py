"""Collision geometry of the deformed flexible arm: signed distance against
closed forms for a straight arm and a circle, converged sampling of a deformed arm, the
deformed centre line's tip at the arm's tip, contact time."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.flexarm import FlexArm
from flexdyn.flexarm.collision import (
    Obstacle,
    centre_line,
    clearance_history,
    contact_time,
    point_jacobian,
    polyline_distance,
    signed_distance,
)
from helpers import REPO
from tolerances import (
    COLLISION_CLOSED_FORM_ABS,
    COLLISION_CONVERGED_ABS,
    CONTACT_TIME_ABS,
    TASK_POINT_JACOBIAN_FD,
)

TWO = REPO / "urdf" / "two_link_flexible.urdf"
L1, L2 = 0.5, 0.4


@pytest.fixture(scope="module")
def arm():
    return FlexArm(TWO, n_modes=2, gravity=None)


def _segment_distance(a, b, c):
    """Closed form: distance from c to the segment [a, b]."""
    a, b, c = map(np.asarray, (a, b, c))
    t = np.clip(np.dot(c - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(a + t * (b - a) - c))


@pytest.mark.parametrize("centre", [(0.3, 0.25), (1.2, 0.1), (-0.2, -0.1), (0.7, 0.45)])
def test_straight_arm_against_closed_form(arm, centre):
    """Undeformed arm at theta = (0.4, -0.6): the signed distance equals min over the two
    links of the point-segment closed form minus the radii (the vertex, interior and far cases
    of the segment formula); an obstacle on the centre line gives -(R + r)."""
    th = np.array([0.4, -0.6])
    q, _ = arm.configure(np.r_[th, np.zeros(arm.nd)])
    j2 = L1 * np.array([np.cos(th[0]), np.sin(th[0])])
    tip = j2 + L2 * np.array([np.cos(th.sum()), np.sin(th.sum())])
    R, r = 0.05, 0.01
    ref = min(_segment_distance((0, 0), j2, centre), _segment_distance(j2, tip, centre))
    cl = signed_distance(arm, q, Obstacle(centre, R), link_radius=r)
    assert cl.distance == pytest.approx(ref - R - r, abs=COLLISION_CLOSED_FORM_ABS)
    on_line = tuple(0.5 * (j2 + tip))
    assert signed_distance(arm, q, Obstacle(on_line, R), r).distance == pytest.approx(
        -(R + r), abs=COLLISION_CLOSED_FORM_ABS)


def test_deformed_arm_sampling_converges(arm):
    """Modal coordinates giving ~5 cm tip deflections: the converged distance is within 1 mm
    of a 256-chord reference (chord error k h^2 / 8 < 1e-6 m), the centre line ends at the
    arm's own tip point, and the deformation changes the distance (the deformed line is used,
    not the chord)."""
    nu = np.r_[0.4, -0.6, np.zeros(arm.nd)]
    nu[arm.nj:] = [0.06, -0.004, 0.05, 0.003]
    q, _ = arm.configure(nu)
    defl = arm.tip_deflections(q)
    assert np.abs(defl).max() > 0.02
    ob = Obstacle((0.55, 0.35), 0.05)
    cl = signed_distance(arm, q, ob, link_radius=0.01, tol=1e-3)
    ref = min(polyline_distance(p, ob.centre)[0] for p in centre_line(arm, q, 256))
    assert abs(cl.distance - (ref - 0.06)) < COLLISION_CONVERGED_ABS
    line = centre_line(arm, q, 8)
    tip = arm.asm.by_name["link2"].point_pose(q[arm.asm.slices["link2"]], "tip")[:2]
    assert np.allclose(line[-1][-1], tip, rtol=0, atol=1e-12)
    assert np.allclose(line[0][-1], line[1][0], rtol=0, atol=1e-12)  # pinned joint
    q0, _ = arm.configure(np.r_[0.4, -0.6, np.zeros(arm.nd)])
    assert abs(signed_distance(arm, q0, ob, 0.01).distance - cl.distance) > 5e-3


def test_contact_time_of_a_sweeping_arm(arm):
    """Link 1 sweeping at a constant rate towards a circle: the interpolated contact time
    equals the closed-form instant within the interpolation error."""
    R, r, w = 0.05, 0.01, 1.0
    c = np.array([0.3 * np.cos(0.5), 0.3 * np.sin(0.5)])
    # the straight arm touches when the perpendicular distance 0.3 sin(0.5 - theta1) = R + r
    t_ref = 0.5 - np.arcsin((R + r) / 0.3)
    t = np.linspace(0.0, 0.5, 51)
    qs = [arm.configure(np.r_[w * tk, 0.0, np.zeros(arm.nd)])[0] for tk in t]
    d = clearance_history(arm, qs, [Obstacle(tuple(c), R)], link_radius=r)[:, 0]
    assert d[0] > 0 and d[-1] < 0
    assert contact_time(t, d) == pytest.approx(t_ref, abs=CONTACT_TIME_ABS)
    assert contact_time(t, d + 1.0) is None


def test_point_jacobian_of_the_deformed_arm(arm):
    """Position and minimal-coordinate Jacobian of the nearest point: the position is the
    centre-line point, the Jacobian matches central differences in nu (h = 1e-6)."""
    nu = np.r_[0.4, -0.6, 0.03, -0.002, 0.02, 0.001]
    q, _ = arm.configure(nu)
    ob = Obstacle((0.55, 0.35), 0.05)
    cl = signed_distance(arm, q, ob, 0.01)
    p, J = point_jacobian(arm, q, cl.link, cl.station)
    assert np.linalg.norm(p - ob.centre) - 0.06 == pytest.approx(cl.distance,
                                                                 abs=COLLISION_CONVERGED_ABS)
    Jfd = np.empty_like(J)
    for k in range(arm.n_nu):
        d = np.zeros(arm.n_nu)
        d[k] = 1e-6
        Jfd[:, k] = (point_jacobian(arm, arm.configure(nu + d)[0], cl.link, cl.station)[0]
                     - point_jacobian(arm, arm.configure(nu - d)[0], cl.link, cl.station)[0]
                     ) / 2e-6
    assert np.abs(J - Jfd).max() < TASK_POINT_JACOBIAN_FD
