"""Space frames (flexdyn.beam.frame) against closed forms and an exact dynamic-stiffness
solution computed here, independently of the finite elements."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from flexdyn.beam import fem
from flexdyn.beam.frame import FrameMember, SpaceFrame, member_axes
from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.flexarm import read_skeleton
from tolerances import FEM_ROUNDOFF, FRAME_CLOSED_FORM_REL, FRAME_DYNAMIC_STIFFNESS_REL

BEAM = read_skeleton("two_link_flexible").links[0].beam  # 20 x 3 mm aluminium strip


# ---- exact dynamic stiffness of a straight member (Euler-Bernoulli, axial, torsion) ----------
def _bending(EI: float, rhoA: float, le: float, w: float) -> np.ndarray:
    """(4, 4) exact dynamic stiffness on (v_a, v'_a, v_b, v'_b): the general solution
    C1 cos bx + C2 sin bx + C3 cosh bx + C4 sinh bx, b^4 = rhoA w^2 / EI; end forces EI v''',
    -EI v'' at a and -EI v''', EI v'' at b (the signs of the Hermite element's K)."""
    b = (rhoA * w * w / EI) ** 0.25

    def d(x: float, k: int) -> np.ndarray:  # k-th derivative of the four basis functions
        c, s, ch, sh = math.cos(b * x), math.sin(b * x), math.cosh(b * x), math.sinh(b * x)
        trig = [(c, s), (-s, c), (-c, -s), (s, -c)][k]
        hyp = [(ch, sh), (sh, ch)][k % 2]
        return b ** k * np.array([trig[0], trig[1], hyp[0], hyp[1]])

    A = np.array([d(0, 0), d(0, 1), d(le, 0), d(le, 1)])
    B = EI * np.array([d(0, 3), -d(0, 2), -d(le, 3), d(le, 2)])
    return B @ np.linalg.inv(A)


def _bar(EA: float, rhoA: float, le: float, w: float) -> np.ndarray:
    """(2, 2) exact dynamic stiffness of an axial (or torsion) bar: u = C1 cos kx + C2 sin kx,
    k^2 = rhoA w^2 / EA; end forces -EA u'(0), EA u'(l)."""
    k = w * math.sqrt(rhoA / EA)
    A = np.array([[1.0, 0.0], [math.cos(k * le), math.sin(k * le)]])
    B = EA * k * np.array([[0.0, -1.0], [-math.sin(k * le), math.cos(k * le)]])
    return B @ np.linalg.inv(A)


def _member(p, a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    """(12, 12) exact member dynamic stiffness in global axes (x along the member, z = global
    Z, y = z x x; theta_y = -w' in the x-z plane)."""
    le = float(np.linalg.norm(b - a))
    x = (b - a) / le
    z = np.array([0.0, 0.0, 1.0])
    R = np.vstack([x, np.cross(z, x), z])
    D = np.zeros((12, 12))
    D[np.ix_([0, 6], [0, 6])] = _bar(p.EA, p.rhoA, le, w)
    D[np.ix_([3, 9], [3, 9])] = _bar(p.GJ, p.rhoIp, le, w)
    D[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] = _bending(p.EIz, p.rhoA, le, w)
    S = np.diag([1.0, -1.0, 1.0, -1.0])
    D[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] = S @ _bending(p.EIy, p.rhoA, le, w) @ S
    T = np.kron(np.eye(4), R)
    return T.T @ D @ T


def _exact_frequency(nodes: np.ndarray, p, f_guess: float) -> float:
    """A root of det D(omega) of the two-member frame clamped at node 0, within 0.5 % of
    ``f_guess``; the smallest singular value there confirms a root (not a pole)."""
    def D(f: float) -> np.ndarray:
        w = 2 * math.pi * f
        G = np.zeros((18, 18))
        for i, j in ((0, 1), (1, 2)):
            idx = np.r_[6 * i:6 * i + 6, 6 * j:6 * j + 6]
            G[np.ix_(idx, idx)] += _member(p, nodes[i], nodes[j], w)
        return G[6:, 6:]

    def det(f: float) -> float:
        s = np.linalg.svd(D(f), compute_uv=False)
        sign = np.sign(np.linalg.det(D(f)))
        return sign * float(np.exp(np.mean(np.log(s))))  # scaled determinant, same roots

    tol = FRAME_DYNAMIC_STIFFNESS_REL
    lo, hi = f_guess * (1 - tol), f_guess * (1 + tol)
    f0 = brentq(det, lo, hi, xtol=1e-12 * f_guess)
    s = np.linalg.svd(D(f0), compute_uv=False)
    assert s[-1] < 1e-8 * s[0]  # a root of the dynamic stiffness, not a pole
    return f0


def test_straight_member_is_the_fem_beam() -> None:
    """One member along X, 8 elements: the same matrices as flexdyn.beam.fem's frame beam."""
    fr = SpaceFrame([[0, 0, 0], [BEAM.length, 0, 0]], [FrameMember(0, 1, BEAM, 8)])
    ref = fem.FEMBeam(BEAM, 8, kind="frame", bc="clamped-free")
    np.testing.assert_allclose(np.sort(fr.frequencies_hz(8)),
                               np.sort(ref.eigen(8)[0]), rtol=FEM_ROUNDOFF)


def test_frequencies_do_not_depend_on_the_member_orientation() -> None:
    rng = np.random.default_rng(7)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    ref = SpaceFrame([[0, 0, 0], [BEAM.length, 0, 0]], [FrameMember(0, 1, BEAM, 6)])
    b = Q @ np.array([BEAM.length, 0, 0])
    rot = SpaceFrame([[0, 0, 0], b], [FrameMember(0, 1, BEAM, 6, up=tuple(Q[:, 2]))])
    np.testing.assert_allclose(rot.frequencies_hz(8), ref.frequencies_hz(8), rtol=FEM_ROUNDOFF)


def test_straight_clamped_strip_against_closed_forms() -> None:
    """Clamped-free: bending (beta L)_1 = 1.87510 in each plane, torsion f = sqrt(GJ / rhoIp) /
    (4 L)."""
    L = BEAM.length
    fr = SpaceFrame([[0, 0, 0], [L, 0, 0]], [FrameMember(0, 1, BEAM, 8)])
    f = fr.frequencies_hz(10)
    c = 1.8751040687 ** 2 / (2 * math.pi * L * L)
    for ref in (c * math.sqrt(BEAM.EIz / BEAM.rhoA), c * math.sqrt(BEAM.EIy / BEAM.rhoA),
                math.sqrt(BEAM.GJ / BEAM.rhoIp) / (4 * L)):
        assert np.min(np.abs(f / ref - 1)) <= FRAME_CLOSED_FORM_REL


@pytest.mark.parametrize("deg", [45.0, 90.0, 135.0])
def test_bent_frame_against_exact_dynamic_stiffness(deg: float) -> None:
    """Two strips of 0.5 m and 0.4 m joined rigidly at an angle, clamped at the root, 8
    elements each: the first six frequencies (in-plane, out-of-plane and torsion coupled at the
    joint) against the roots of the exact dynamic stiffness."""
    th = math.radians(deg)
    nodes = np.array([[0, 0, 0], [0.5, 0, 0], [0.5 + 0.4 * math.cos(th), 0.4 * math.sin(th), 0]])
    fr = SpaceFrame(nodes, [FrameMember(0, 1, BEAM, 8), FrameMember(1, 2, BEAM, 8)])
    for f in fr.frequencies_hz(6):
        exact = _exact_frequency(nodes, BEAM, f)
        assert abs(f / exact - 1) <= FRAME_DYNAMIC_STIFFNESS_REL


def test_lumped_body_and_errors() -> None:
    """A tip mass m on a massless-limit check: the clamped strip with a tip mass much heavier
    than the strip tends to sqrt(3 EI / (m L^3)); bad input is named."""
    L, m = BEAM.length, 50.0
    fr = SpaceFrame([[0, 0, 0], [L, 0, 0]], [FrameMember(0, 1, BEAM, 8)],
                    bodies={1: (m, np.zeros((3, 3)))})
    f1 = fr.frequencies_hz(1)[0]
    ref = math.sqrt(3 * BEAM.EIz / ((m + 0.2235 * BEAM.rhoA * L) * L ** 3)) / (2 * math.pi)
    assert abs(f1 / ref - 1) < 1e-3  # Rayleigh's effective mass 33/140 of the beam
    with pytest.raises(ShapeError):
        SpaceFrame([[0, 0]], [])
    with pytest.raises(ShapeError):
        SpaceFrame([[0, 0, 0], [1, 0, 0]], [FrameMember(0, 2, BEAM)])
    with pytest.raises(NonPhysicalError):
        member_axes([0, 0, 0], [0, 0, 0])
    with pytest.raises(NonPhysicalError):
        member_axes([0, 0, 0], [1, 0, 0], up=(2.0, 0.0, 0.0))
    with pytest.raises(NonPhysicalError):
        SpaceFrame([[0, 0, 0], [L, 0, 0]], [FrameMember(0, 1, BEAM, 4)], clamped=()).modes(2)
