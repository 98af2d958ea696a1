"""Static equilibrium with more than two holders: three S0 arms welded to one flexible beam at
both ends and at mid-span. With the three held slopes and the mid-span offset at zero, the beam is
a continuous beam clamped at three points in line, i.e. two clamped-clamped spans of length
l = L/2 under the uniform weight w: end reactions w l / 2, a middle reaction w l (two spans),
fixed-end moments +/- w l^2 / 12 and no middle moment (the two spans' moments cancel), exact
for cubic Hermite elements whatever the number of fixed-interface modes (Przemieniecki, *Theory
of Matrix Structural Analysis*, 1968, ch. 5)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from flexdyn.assembly.planar import ArmBody, Assembly, Attachment, FlexBody, constrained_dynamics
from flexdyn.assembly.statics import static_hold
from flexdyn.beam.fem_basis import CraigBamptonBasis
from flexdyn.beam.floating import FloatingBeam
from flexdyn.beam.section import BeamProperties, Material, Section
from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.rigid.robots import load_arm
from tolerances import STATIC_ACCEL, STATIC_EXACT_REL, STATIC_WELD

L = 0.9
G = 9.81
PROPS = BeamProperties.from_material(L, Material(E=71e9, rho=2700.0), Section.rect(0.056, 0.01))
X = (0.0, 0.1, 0.0)


def _arm(name: str, x: float, y: float, yaw: float):  # noqa: ANN202 - test builder
    base = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw), np.array([x, y, 0.0]))
    return load_arm("s0_arm", base=base, name=name, gravity=(0.0, -G, 0.0))


@pytest.fixture(scope="module")
def three():
    cb = CraigBamptonBasis(PROPS, 16, fixed=[(0.0, "v"), (L, "v")],
                           interface=[(0.0, "theta"), (L / 2, "v"), (L / 2, "theta"),
                                      (L, "theta")], n_modes=3)
    fb = FloatingBeam(cb, s_ref=L / 2, s_origin=L / 2, gravity=(0.0, -G),
                      points={"left": 0.0, "mid": L / 2, "right": L})
    a1 = _arm("a1", -0.725, -0.26, 0.0)
    a2 = _arm("a2", 0.0, -0.26, 0.0)
    a3 = _arm("a3", 0.725, -0.26, math.pi)
    asm = Assembly([ArmBody(a1), ArmBody(a2), ArmBody(a3), FlexBody("beam", fb)],
                   [Attachment("left", "weld", "a1", "ee", "beam", "left"),
                    Attachment("mid", "weld", "a2", "ee", "beam", "mid"),
                    Attachment("right", "weld", "a3", "ee", "beam", "right", np.pi)])
    return asm


def test_three_holders_continuous_beam(three) -> None:
    asm = three
    sol = static_hold(asm, "beam", X, elbows=("up", "up", "down"))
    assert sol.holders == ("left", "mid", "right")
    # the assembly's own KKT dynamics at the solution: at rest, welds closed
    a, lam = constrained_dynamics(asm, sol.q, np.zeros(asm.nv), sol.tau)
    assert np.max(np.abs(a)) < STATIC_ACCEL
    assert sol.constraint_residual < STATIC_WELD
    assert np.allclose(lam, sol.lam, rtol=0.0, atol=STATIC_ACCEL)
    w = asm.by_name["beam"].body.mass_total * G / L
    ls = L / 2
    Wl, Wm, Wr = (sol.wrenches[k] for k in ("left", "mid", "right"))
    scale_f, scale_m = w * ls, w * ls**2 / 12
    assert abs(Wl[1] - w * ls / 2) < STATIC_EXACT_REL * scale_f
    assert abs(Wr[1] - w * ls / 2) < STATIC_EXACT_REL * scale_f
    assert abs(Wm[1] - w * ls) < STATIC_EXACT_REL * scale_f
    assert abs(Wl[2] - w * ls**2 / 12) < STATIC_EXACT_REL * scale_m
    assert abs(Wr[2] + w * ls**2 / 12) < STATIC_EXACT_REL * scale_m
    assert abs(Wm[2]) < STATIC_EXACT_REL * scale_m
    # no net horizontal force, zero segment tensions as prescribed
    assert abs(sol.metrics["horizontal_force_sum_n"]) < STATIC_EXACT_REL * scale_f
    assert abs(sol.metrics["vertical_force_sum_n"] - w * L) < STATIC_EXACT_REL * scale_f


def test_three_holders_prescribed_offset_and_tension(three) -> None:
    """A mid-span offset d lifts the middle station by exactly d; prescribed segment tensions
    are met; the wrenches change (the beam is bent between the holders)."""
    d = 1.0e-4
    sol0 = static_hold(three, "beam", X, elbows=("up", "up", "down"))
    sol = static_hold(three, "beam", X, offsets=(0.0, d, 0.0), tension=(3.0, -2.0),
                      elbows=("up", "up", "down"))
    fb = three.by_name["beam"].body
    eta = sol.q[three.slices["beam"]][3:]
    assert abs(fb.station("mid").phi_v[0] @ eta - d) < 1e-12
    W = np.array([sol.wrenches[k] for k in ("left", "mid", "right")])
    e = np.array([1.0, 0.0])
    T = [0.5 * (W[1:, :2].sum(0) - W[:1, :2].sum(0)) @ e,
         0.5 * (W[2:, :2].sum(0) - W[:2, :2].sum(0)) @ e]
    assert np.allclose(T, [3.0, -2.0], rtol=0.0, atol=1e-9)
    assert abs(sol.wrenches["mid"][1] - sol0.wrenches["mid"][1]) > 1.0
    a, _ = constrained_dynamics(three, sol.q, np.zeros(three.nv), sol.tau)
    assert np.max(np.abs(a)) < STATIC_ACCEL


def test_three_holders_bad_inputs(three) -> None:
    with pytest.raises(ShapeError):
        static_hold(three, "beam", X, slopes=(0.0, 0.0))
    with pytest.raises(ShapeError):
        static_hold(three, "beam", X, tension=(1.0, 2.0, 3.0))
    with pytest.raises(NonPhysicalError, match="elbows"):
        static_hold(three, "beam", X, elbows=("up", "down"))
    # the basis fixes v at the outer stations: an offset there is not admissible
    with pytest.raises(NonPhysicalError, match="offsets"):
        static_hold(three, "beam", X, offsets=(1e-3, 0.0, 0.0), elbows=("up", "up", "down"))
