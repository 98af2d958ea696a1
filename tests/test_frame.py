"""Space frames (flexdyn.beam.frame) against closed forms and an exact dynamic-stiffness
solution computed here, independently of the finite elements."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exact_beams import exact_frame_frequency
from flexdyn.beam import fem
from flexdyn.beam.frame import FrameMember, SpaceFrame, member_axes
from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.flexarm import read_skeleton
from tolerances import FEM_ROUNDOFF, FRAME_CLOSED_FORM_REL, FRAME_DYNAMIC_STIFFNESS_REL

BEAM = read_skeleton("two_link_flexible").links[0].beam  # 20 x 3 mm aluminium strip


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
        exact = exact_frame_frequency(nodes, BEAM, f, FRAME_DYNAMIC_STIFFNESS_REL)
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
