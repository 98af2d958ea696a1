"""Static equilibrium of the S0 assembly (two s0 arms welded to a flexible Craig-Bampton beam):
KKT accelerations and weld residuals at the solution, force balance, clamped-clamped fixed-end
moments, tilted chord, prescribed end slopes (slope-deflection equations), tension, convergence
in the number of fixed-interface modes against the analytic clamped-clamped modal series,
three holders (two clamped spans, with and without a lifted middle holder, against the
closed-form fixed-end forces), and named errors for bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.assembly.planar import (
    ArmBody,
    Assembly,
    Attachment,
    FlexBody,
    RigidBody2D,
    constrained_dynamics,
)
from flexdyn.assembly.statics import static_hold
from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.basis import gauss_points
from flexdyn.beam.fem_basis import CraigBamptonBasis
from flexdyn.beam.floating import FloatingBeam
from flexdyn.beam.section import BeamProperties, Material, Section
from flexdyn.errors import (
    NonPhysicalError,
    ShapeError,
    SingularConfigurationError,
    UnknownFrameError,
    UnreachablePoseError,
)
from flexdyn.studies.s0.model import s0_model
from tolerances import (
    CB_VS_MODAL_SERIES_REL,
    STATIC_ACCEL,
    STATIC_BALANCE_REL,
    STATIC_EXACT_REL,
    STATIC_HELD_MIDSPAN_M,
    STATIC_NONLINEAR_REL,
    STATIC_WELD,
)

L = 0.45
G = 9.81
N_EL = 16
PROPS = BeamProperties.from_material(L, Material(E=71e9, rho=2700.0), Section.rect(0.056, 0.01))
X_LEVEL = (0.0, 0.1, 0.0)


@pytest.fixture(scope="module")
def model():
    return s0_model()


def assemble(model, basis) -> Assembly:
    fb = FloatingBeam(basis, s_ref=L / 2, s_origin=L / 2, gravity=(0.0, -G),
                      points={"left": 0.0, "right": L})
    a1, a2 = model.arms
    return Assembly([ArmBody(a1), ArmBody(a2), FlexBody("beam", fb)],
                    [Attachment("left", "weld", a1.name, "ee", "beam", "left"),
                     Attachment("right", "weld", a2.name, "ee", "beam", "right", np.pi)])


def cb_basis(n_modes: int) -> CraigBamptonBasis:
    return CraigBamptonBasis(PROPS, N_EL, fixed=[(0.0, "v"), (L, "v")],
                             interface=[(0.0, "theta"), (L, "theta")], n_modes=n_modes)


@pytest.fixture(scope="module")
def s0(model):
    return {n: assemble(model, cb_basis(n)) for n in (2, 4, 8)}


def mass(asm) -> float:
    return asm.by_name["beam"].body.mass_total


def test_equilibrium_is_static(s0) -> None:
    """(1) At the solution the assembly's own KKT dynamics give zero accelerations and the welds
    are closed; the multipliers are the KKT ones and the wrenches on the beam are -lam."""
    asm = s0[2]
    sol = static_hold(asm, "beam", X_LEVEL)
    a, lam = constrained_dynamics(asm, sol.q, np.zeros(asm.nv), sol.tau)
    assert np.max(np.abs(a)) < STATIC_ACCEL
    assert sol.acceleration_residual < STATIC_ACCEL
    assert sol.constraint_residual < STATIC_WELD
    assert sol.residual == max(sol.acceleration_residual, sol.constraint_residual)
    assert np.allclose(lam, sol.lam, rtol=0.0, atol=STATIC_ACCEL)
    assert np.array_equal(sol.wrenches["left"], -sol.lam[0:3])
    assert np.array_equal(sol.wrenches["right"], -sol.lam[3:6])
    assert np.all(sol.tau[asm.slices["beam"]] == 0.0)
    assert np.array_equal(sol.q[asm.slices["beam"]][:3], X_LEVEL)
    # the torques are needed: without them the assembly falls
    a0, _ = constrained_dynamics(asm, sol.q, np.zeros(asm.nv), np.zeros(asm.nv))
    assert np.max(np.abs(a0)) > 1.0
    # S0's layout is mirror-symmetric about x = 0 (right base turned by pi, elbows mirrored):
    # at X = (0, y, 0) the right arm's joint angles and torques are the left's negated
    s1, s2 = asm.slices["s0_arm_1"], asm.slices["s0_arm_2"]
    assert np.allclose(sol.q[s2], -sol.q[s1], rtol=0.0, atol=1e-12)
    assert np.allclose(sol.tau[s2], -sol.tau[s1], rtol=0.0, atol=1e-9 * np.abs(sol.tau).max())


def test_vertical_forces_carry_the_weight(s0) -> None:
    """(2) Sum of the vertical end forces = m g; no net horizontal force; each end m g / 2."""
    asm = s0[2]
    sol = static_hold(asm, "beam", X_LEVEL)
    m = sol.metrics
    mg = mass(asm) * G
    assert m["beam_weight_n"] == pytest.approx(mg, rel=1e-15)
    assert m["vertical_force_sum_n"] == pytest.approx(mg, rel=STATIC_BALANCE_REL)
    assert abs(m["horizontal_force_sum_n"]) < STATIC_BALANCE_REL * mg
    assert sol.wrench_left[1] == pytest.approx(mg / 2, rel=STATIC_EXACT_REL)
    assert sol.wrench_right[1] == pytest.approx(mg / 2, rel=STATIC_EXACT_REL)
    assert abs(m["tension_n"]) < STATIC_EXACT_REL * mg


def test_end_moments_are_clamped_clamped_fixed_end_moments(s0) -> None:
    """(3) M_left = +w L^2/12, M_right = -w L^2/12 (w = m g / L, moments of the arms on the beam
    about +z). Asked to 1 %; the Craig-Bampton constraint modes are the exact static cubics,
    so the model reproduces them to round-off (module docstring of statics.py)."""
    asm = s0[2]
    sol = static_hold(asm, "beam", X_LEVEL)
    fem = mass(asm) * G / L * L**2 / 12.0
    assert sol.metrics["end_moment_left_nm"] == pytest.approx(fem, rel=STATIC_EXACT_REL)
    assert sol.metrics["end_moment_right_nm"] == pytest.approx(-fem, rel=STATIC_EXACT_REL)
    assert abs(sol.metrics["end_slope_left_rad"]) < 1e-15
    assert abs(sol.metrics["end_slope_right_rad"]) < 1e-15
    assert sol.metrics["midspan_deflection_m"] < 0.0  # it sags


def test_tilted_chord(s0) -> None:
    """(4) theta = 0.2: gravity splits into a transverse load w cos(theta) per metre (bending)
    and an axial one w sin(theta) (carried by the inextensible axis). Expected: vertical sum
    m g, horizontal sum 0 (exact); along the chord e each end carries m g sin(theta) / 2 (exact
    with tension 0); along the normal n = (-sin, cos) each end m g cos(theta) / 2 and the end
    moments (a scalar about z, unchanged by the rotation) +-w cos(theta) L^2/12, up to the
    geometric non-linearity (axial force times deflection)."""
    asm = s0[2]
    th = 0.2
    sol = static_hold(asm, "beam", (0.0, 0.1, th))
    assert sol.acceleration_residual < STATIC_ACCEL
    assert sol.constraint_residual < STATIC_WELD
    m = sol.metrics
    mg = mass(asm) * G
    assert m["vertical_force_sum_n"] == pytest.approx(mg, rel=STATIC_BALANCE_REL)
    assert abs(m["horizontal_force_sum_n"]) < STATIC_BALANCE_REL * mg
    e = np.array([math.cos(th), math.sin(th)])
    for w in (sol.wrench_left, sol.wrench_right):
        assert w[:2] @ e == pytest.approx(mg * math.sin(th) / 2, rel=STATIC_BALANCE_REL)
    for key in ("shear_left_n", "shear_right_n"):
        assert m[key] == pytest.approx(mg * math.cos(th) / 2, rel=STATIC_NONLINEAR_REL)
    fem = mg / L * math.cos(th) * L**2 / 12.0
    assert m["end_moment_left_nm"] == pytest.approx(fem, rel=STATIC_NONLINEAR_REL)
    assert m["end_moment_right_nm"] == pytest.approx(-fem, rel=STATIC_NONLINEAR_REL)
    # not the level answer: the cos(theta) factor is resolved (1 - cos 0.2 = 2 %)
    assert abs(m["end_moment_left_nm"] / (mg * L / 12.0) - 1.0) > 100 * STATIC_NONLINEAR_REL


def test_prescribed_slopes_follow_slope_deflection(s0) -> None:
    """End rotations (t_L, t_R) relative to the chord add the slope-deflection moments
    (2 EI / L)(2 t_L + t_R) and (2 EI / L)(t_L + 2 t_R) to the fixed-end values (e.g. Hibbeler,
    *Structural Analysis*, slope-deflection equations), and moment balance about mid-span,
    M_L + M_R = (L / 2)(S_L - S_R) with S the end forces along the normal, adds the shear pair
    +-(6 EI / L^2)(t_L + t_R) to m g / 2; exact for the CB constraint modes (cubics) up to the
    foreshortening coupling."""
    asm = s0[4]
    tl, tr = 2e-3, -0.5e-3
    sol = static_hold(asm, "beam", X_LEVEL, slopes=(tl, tr))
    assert sol.residual < STATIC_ACCEL
    mg = mass(asm) * G
    fem = mg * L / 12.0
    k = 2.0 * PROPS.EIz / L
    m = sol.metrics
    assert m["end_slope_left_rad"] == pytest.approx(tl, rel=1e-12)
    assert m["end_slope_right_rad"] == pytest.approx(tr, rel=1e-12)
    assert m["end_moment_left_nm"] == pytest.approx(fem + k * (2 * tl + tr),
                                                    rel=STATIC_NONLINEAR_REL)
    assert m["end_moment_right_nm"] == pytest.approx(-fem + k * (tl + 2 * tr),
                                                     rel=STATIC_NONLINEAR_REL)
    v = 6.0 * PROPS.EIz / L**2 * (tl + tr)
    assert m["shear_left_n"] == pytest.approx(mg / 2 + v, rel=STATIC_NONLINEAR_REL)
    assert m["shear_right_n"] == pytest.approx(mg / 2 - v, rel=STATIC_NONLINEAR_REL)


def test_tension_is_prescribed_and_weakly_coupled(s0) -> None:
    """The inextensible beam leaves the axial force free: a prescribed 50 N tension appears as
    +-50 N along the chord at the ends, the welds still close, and the bending answer moves only
    by tension stiffening (through the foreshortening: geometric stiffness T int phi' phi'^T).
    To first order in T the sag drops by T int v'^2 / (EI int v''^2) of the sagged shape v,
    which is <= T / P_cr by the Rayleigh quotient of the clamped-clamped buckling load
    P_cr = 4 pi^2 EI / L^2, and close to it since v is near the buckling shape 1 - cos(2 pi x/L)
    (measured 0.99 T / P_cr)."""
    asm = s0[4]
    t = 50.0
    sol0 = static_hold(asm, "beam", X_LEVEL)
    sol = static_hold(asm, "beam", X_LEVEL, tension=t)
    assert sol.residual < STATIC_ACCEL
    assert sol.metrics["tension_n"] == pytest.approx(t, rel=1e-12)
    assert sol.wrench_left[0] == pytest.approx(-t, rel=STATIC_BALANCE_REL)
    assert sol.wrench_right[0] == pytest.approx(t, rel=STATIC_BALANCE_REL)
    p_cr = 4 * math.pi**2 * PROPS.EIz / L**2
    drop = 1.0 - sol.metrics["midspan_deflection_m"] / sol0.metrics["midspan_deflection_m"]
    assert 0.95 * t / p_cr < drop < t / p_cr
    assert not np.allclose(sol.tau, sol0.tau)  # the arms do the squeezing


def test_insensitive_to_fixed_interface_modes(s0) -> None:
    """(5) The end wrenches come from the constraint modes alone (K-orthogonal to the
    fixed-interface modes): identical for 2, 4, 8 modes. The sag is carried by the
    fixed-interface modes: with 2k modes it equals the first-2k-term clamped-clamped modal series
    (symmetric modes 1, 3, ...) sum_j -w phi_j(L/2) int phi_j / omega_j^2 of the analytic modes,
    which converges to w L^4 / (384 EI)."""
    sols = {n: static_hold(asm, "beam", X_LEVEL) for n, asm in s0.items()}
    mg = mass(s0[2]) * G
    for n in (4, 8):
        for name in ("left", "right"):
            assert np.allclose(sols[n].wrenches[name], sols[2].wrenches[name], rtol=0.0,
                               atol=STATIC_EXACT_REL * mg)
    w = mg / L
    ab = AnalyticBasis(PROPS, "clamped-clamped", 8)
    x, wq = gauss_points(np.linspace(0.0, L, N_EL + 1), 10)
    om2 = (2 * np.pi * np.asarray(ab.frequencies_hz)) ** 2
    terms = -w * ab.shapes([L / 2], "v", 0)[0] * (wq @ ab.shapes(x, "v", 0)) / om2
    closed = -w * L**4 / (384 * PROPS.EIz)
    errs = []
    for n, sol in sols.items():
        sag = sol.metrics["midspan_deflection_m"]
        assert sag == pytest.approx(terms[:n].sum(), rel=CB_VS_MODAL_SERIES_REL)
        errs.append(abs(sag / closed - 1.0))
    assert errs[0] > errs[1] > errs[2]
    assert errs[0] < 0.02  # one symmetric mode already within 2 % of the closed form


def test_tilted_insensitive_to_modes(s0) -> None:
    """At theta = 0.2 the modes enter only through the non-linear coupling: differences between
    2 and 8 modes stay within the non-linear size."""
    th = (0.0, 0.1, 0.2)
    a, b = (static_hold(s0[n], "beam", th) for n in (2, 8))
    mg = mass(s0[2]) * G
    scale = np.array([mg, mg, mg * L / 12.0])  # forces, fixed-end moment
    for name in ("left", "right"):
        assert np.all(np.abs(a.wrenches[name] - b.wrenches[name]) < STATIC_NONLINEAR_REL * scale)


def test_q_seed_selects_the_branch(s0) -> None:
    """A seed on the other elbow branch gives the other (equally static) solution with the same
    beam wrenches; the default follows S0's elbows."""
    asm = s0[2]
    ref = static_hold(asm, "beam", X_LEVEL)
    other = static_hold(asm, "beam", X_LEVEL, elbows=("down", "up"))
    assert other.residual < STATIC_ACCEL
    assert not np.allclose(other.q[:6], ref.q[:6], atol=1e-3)
    seeded = static_hold(asm, "beam", X_LEVEL, q_seed=other.q + 1e-3)
    assert np.allclose(seeded.q, other.q, rtol=0.0, atol=1e-10)
    assert np.allclose(other.lam, ref.lam, rtol=0.0, atol=STATIC_EXACT_REL * 10)


def test_bad_inputs(model, s0) -> None:
    """(6) Named errors."""
    asm = s0[2]
    with pytest.raises(UnknownFrameError, match="bodies"):
        static_hold(asm, "plank", X_LEVEL)
    with pytest.raises(ShapeError):
        static_hold(asm, "beam", (0.0, 0.1))
    with pytest.raises(ShapeError):
        static_hold(asm, "beam", X_LEVEL, q_seed=np.zeros(3))
    with pytest.raises(NonPhysicalError):
        static_hold(asm, "beam", X_LEVEL, slopes=(np.nan, 0.0))
    with pytest.raises(UnreachablePoseError):
        static_hold(asm, "beam", (0.0, 1.5, 0.0))
    # the arms are not a beam: an arm is a body of the assembly but not a FlexBody
    with pytest.raises(NonPhysicalError, match="FlexBody"):
        static_hold(asm, "s0_arm_1", X_LEVEL)
    # a rigid beam: statically indeterminate
    a1, a2 = model.arms
    rigid = Assembly([ArmBody(a1), ArmBody(a2), RigidBody2D("beam", 0.68, 0.68 * L**2 / 12)],
                     [Attachment("left", "weld", a1.name, "ee", "beam", (-L / 2, 0.0)),
                      Attachment("right", "weld", a2.name, "ee", "beam", (L / 2, 0.0, np.pi))])
    with pytest.raises(NonPhysicalError, match="indeterminate"):
        static_hold(rigid, "beam", X_LEVEL)
    # a pure clamped-clamped modal basis has no end-slope coordinates: singular equations
    cc = assemble(model, AnalyticBasis(PROPS, "clamped-clamped", 4))
    with pytest.raises(SingularConfigurationError):
        static_hold(cc, "beam", X_LEVEL)
    # a basis that is not chord-framed (v(0) != 0)
    cf = assemble(model, AnalyticBasis(PROPS, "free-free", 4))
    with pytest.raises(NonPhysicalError, match="chord"):
        static_hold(cf, "beam", X_LEVEL)
    # a pin instead of a weld
    fb = asm.by_name["beam"]
    pinned = Assembly([ArmBody(a1), ArmBody(a2), fb],
                      [Attachment("left", "pin", a1.name, "ee", "beam", "left"),
                       Attachment("right", "weld", a2.name, "ee", "beam", "right", np.pi)])
    with pytest.raises(NonPhysicalError, match="weld"):
        static_hold(pinned, "beam", X_LEVEL)


# --- three holders ---------------------------------------------------------------------------
def three_holder_assembly(n_modes: int) -> Assembly:
    """The S0 beam welded at both ends and at mid-span to three s0 arms (the third standing
    below the middle, its end effector pointing up): a Craig-Bampton basis whose interface
    coordinates are the end slopes and the mid-span displacement and slope."""
    from flexdyn.rigid.robots import load_arm

    def base(x: float, y: float, yaw: float):  # noqa: ANN202
        import pinocchio as pin

        return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw), np.array([x, y, 0.0]))

    arms = [load_arm("s0_arm", base=base(-0.5, -0.26, 0.0), name="a1", gravity=(0.0, -G, 0.0)),
            load_arm("s0_arm", base=base(0.0, -0.3, np.pi / 2), name="a2",
                     gravity=(0.0, -G, 0.0)),
            load_arm("s0_arm", base=base(0.5, -0.26, np.pi), name="a3", gravity=(0.0, -G, 0.0))]
    cb = CraigBamptonBasis(PROPS, N_EL, fixed=[(0.0, "v"), (L, "v")],
                           interface=[(0.0, "theta"), (L / 2, "v"), (L / 2, "theta"),
                                      (L, "theta")], n_modes=n_modes)
    fb = FloatingBeam(cb, s_ref=L / 2, s_origin=L / 2, gravity=(0.0, -G),
                      points={"left": 0.0, "mid": L / 2, "right": L})
    return Assembly([ArmBody(a) for a in arms] + [FlexBody("beam", fb)],
                    [Attachment("right", "weld", "a3", "ee", "beam", "right", np.pi),
                     Attachment("left", "weld", "a1", "ee", "beam", "left"),
                     Attachment("mid", "weld", "a2", "ee", "beam", "mid", np.pi / 2)])


@pytest.mark.parametrize("n_modes", [2, 6])
def test_three_holders_two_clamped_spans(n_modes: int) -> None:
    """(8) Three arms hold the beam level at both ends and at mid-span, slopes clamped along the
    chord. Each half is then a clamped-clamped span l = L/2 under w = m g / L, so (closed form,
    Przemieniecki 1968 ch. 5) the vertical forces are w l / 2, w l, w l / 2, the end moments
    +-w l^2 / 12 and the mid-span moment 0 (the two spans' fixed-end moments cancel); lifting
    the middle holder by d adds the clamped-clamped settlement terms 12 EI d / l^3 (twice at the
    middle, down at the ends) and -+6 EI d / l^2 at the ends. The Craig-Bampton interface rows
    make both exact whatever the number of fixed-interface modes; holders are sorted by station
    whatever the attachment order; the assembly's own KKT dynamics are at rest."""
    asm = three_holder_assembly(n_modes)
    elbows = ("up", "up", "down")  # station order: left, mid, right
    sol = static_hold(asm, "beam", X_LEVEL, elbows=elbows)
    assert sol.holders == ("left", "mid", "right")
    assert (sol.left, sol.right) == ("left", "right")
    a, lam = constrained_dynamics(asm, sol.q, np.zeros(asm.nv), sol.tau)
    assert np.max(np.abs(a)) < STATIC_ACCEL and sol.acceleration_residual < STATIC_ACCEL
    assert sol.constraint_residual < STATIC_WELD
    assert np.allclose(lam, sol.lam, rtol=0.0, atol=STATIC_ACCEL)
    mg = mass(asm) * G
    w, l = mg / L, L / 2
    W = sol.wrenches
    assert sol.metrics["vertical_force_sum_n"] == pytest.approx(mg, rel=STATIC_BALANCE_REL)
    for name, fy in (("left", w * l / 2), ("mid", w * l), ("right", w * l / 2)):
        assert W[name][1] == pytest.approx(fy, rel=STATIC_EXACT_REL)
        assert abs(W[name][0]) < STATIC_EXACT_REL * mg
    m_fe = w * l ** 2 / 12
    assert W["left"][2] == pytest.approx(m_fe, rel=STATIC_EXACT_REL)
    assert W["right"][2] == pytest.approx(-m_fe, rel=STATIC_EXACT_REL)
    assert abs(W["mid"][2]) < STATIC_EXACT_REL * m_fe
    assert abs(sol.metrics["midspan_deflection_m"]) < STATIC_HELD_MIDSPAN_M  # held there

    d = 1e-4
    lifted = static_hold(asm, "beam", X_LEVEL, offsets=(0.0, d, 0.0), elbows=elbows)
    assert lifted.constraint_residual < STATIC_WELD
    assert lifted.acceleration_residual < STATIC_ACCEL
    EI = PROPS.EIz
    F, M = 12 * EI * d / l ** 3, 6 * EI * d / l ** 2
    dW = {k: lifted.wrenches[k] - W[k] for k in W}
    for name, dfy, dmz in (("left", -F, -M), ("mid", 2 * F, 0.0), ("right", -F, M)):
        assert dW[name][1] == pytest.approx(dfy, rel=STATIC_EXACT_REL)
        assert dW[name][2] == pytest.approx(dmz, rel=STATIC_EXACT_REL, abs=STATIC_EXACT_REL * M)
    assert lifted.metrics["midspan_deflection_m"] == pytest.approx(d, rel=STATIC_EXACT_REL)
