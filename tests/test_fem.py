"""FEM beam elements and assembled beams vs closed forms.

Every analytic reference is computed here (brentq on the frequency equations, closed forms),
independently of flexdyn.beam.analytic.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from flexdyn.beam import fem
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.errors import NonPhysicalError, ShapeError, SingularConfigurationError
from tests.tolerances import (
    FEM_8_ELEMENTS_REL,
    FEM_32_ELEMENTS_REL,
    FEM_CONVERGENCE_ORDER,
    FEM_QUADRATURE,
    FEM_ROUNDOFF,
    FEM_STATIC_REL,
    SPINNING_REL,
)

L = 0.45
PROPS = BeamProperties.from_material(L, ALUMINIUM, Section.rect(0.05, 0.01))  # weak axis: 'v'


# --- independent references ----------------------------------------------------------------------
_FREQ_EQ = {  # scaled by 1 / cosh(z) where needed (no overflow)
    "clamped-free": lambda z: math.cos(z) + 1.0 / math.cosh(z),
    "free-free": lambda z: math.cos(z) - 1.0 / math.cosh(z),
    "clamped-clamped": lambda z: math.cos(z) - 1.0 / math.cosh(z),
    "pinned-pinned": math.sin,
    "clamped-pinned": lambda z: math.sin(z) - math.cos(z) * math.tanh(z),
}


def roots(f, n: int, start: float = 0.5, step: float = 0.05) -> np.ndarray:
    """First n roots of f on (start, ...) by a sign-change scan and brentq."""
    out, a = [], start
    fa = f(a)
    while len(out) < n:
        b = a + step
        fb = f(b)
        if fa * fb < 0.0:
            out.append(brentq(f, a, b, xtol=1e-15, rtol=1e-15))
        a, fa = b, fb
    return np.array(out)


def analytic_hz(bc: str, n: int, EI: float, props: BeamProperties = PROPS) -> np.ndarray:
    bl = roots(_FREQ_EQ[bc], n, start=1.0)  # start past the z = 0 root of cos - 1/cosh
    return bl**2 / props.length**2 * math.sqrt(EI / props.rhoA) / (2 * math.pi)


def poly_hermite(le: float) -> list[np.polynomial.Polynomial]:
    """Cubic polynomials with unit value/slope conditions at 0 and le (solved, not tabulated)."""
    V = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [1, le, le**2, le**3], [0, 1, 2 * le, 3 * le**2]])
    C = np.linalg.solve(V, np.eye(4))
    return [np.polynomial.Polynomial(C[:, k]) for k in range(4)]


def quad(f, le: float, order: int = 8) -> float:
    xi, wi = np.polynomial.legendre.leggauss(order)
    x = 0.5 * le * (xi + 1)
    return float(0.5 * le * wi @ f(x))


# --- element matrices ----------------------------------------------------------------------------
def test_planar_element_equals_quadrature_of_shape_functions() -> None:
    EI, EA, rhoA, le, N = 3.0, 50.0, 2.0, 0.37, 7.0
    Ke, Me = fem.planar_element(EI, EA, rhoA, le)
    KG = fem.planar_geometric(N, le)
    H = poly_hermite(le)
    lin = [np.polynomial.Polynomial([1, -1 / le]), np.polynomial.Polynomial([0, 1 / le])]
    bend, axial = [1, 2, 4, 5], [0, 3]
    for a, pa in zip(bend, H, strict=True):
        for b, pb in zip(bend, H, strict=True):
            assert Ke[a, b] == pytest.approx(quad(EI * pa.deriv(2) * pb.deriv(2), le), rel=1e-12)
            assert Me[a, b] == pytest.approx(quad(rhoA * pa * pb, le), rel=1e-12)
            assert KG[a, b] == pytest.approx(quad(N * pa.deriv() * pb.deriv(), le), rel=1e-12)
    for a, pa in zip(axial, lin, strict=True):
        for b, pb in zip(axial, lin, strict=True):
            assert Ke[a, b] == pytest.approx(quad(EA * pa.deriv() * pb.deriv(), le), rel=1e-12)
            assert Me[a, b] == pytest.approx(quad(rhoA * pa * pb, le), rel=1e-12)
    # no axial-bending coupling, symmetric
    assert np.all(Ke[np.ix_(axial, bend)] == 0) and np.all(Me[np.ix_(axial, bend)] == 0)
    np.testing.assert_array_equal(Ke, Ke.T)


def test_frame_element_rigid_modes_and_signs() -> None:
    """The six rigid motions of a 12-dof element strain nothing: this fixes theta_y = -w'."""
    le = 0.2
    Ke, Me = fem.frame_element(PROPS, le)
    a, b = 0.0, le
    rigid = []
    for k in range(3):  # translations
        r = np.zeros(12)
        r[k] = r[6 + k] = 1.0
        rigid.append(r)
    r = np.zeros(12)
    r[[3, 9]] = 1.0  # rotation about x: twist
    rigid.append(r)
    r = np.zeros(12)  # rotation about y: w = -x, theta_y = 1
    r[[2, 8]] = -a, -b
    r[[4, 10]] = 1.0
    rigid.append(r)
    r = np.zeros(12)  # rotation about z: v = x, theta_z = 1
    r[[1, 7]] = a, b
    r[[5, 11]] = 1.0
    rigid.append(r)
    scale = np.abs(Ke).max()
    for r in rigid:
        assert np.abs(Ke @ r).max() < 1e-13 * scale
    # the rotation about y with the wrong sign (theta_y = +w') is strained
    wrong = rigid[4].copy()
    wrong[[4, 10]] = -1.0
    assert np.abs(Ke @ wrong).max() > 1e-3 * scale
    # kinetic energy of a unit translation is the element mass
    assert rigid[0] @ Me @ rigid[0] == pytest.approx(PROPS.rhoA * le, rel=1e-14)
    assert rigid[3] @ Me @ rigid[3] == pytest.approx(PROPS.rhoIp * le, rel=1e-14)
    KG = fem.frame_geometric(5.0, le)
    np.testing.assert_allclose(KG[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])],
                               fem.planar_geometric(5.0, le)[np.ix_([1, 2, 4, 5], [1, 2, 4, 5])])


# --- cantilever frequencies and convergence ------------------------------------------------------
def cantilever_errors(n_elements: int, n: int) -> np.ndarray:
    f = fem.beam_frequencies(PROPS, "clamped-free", n_elements, n)
    return f / analytic_hz("clamped-free", n, PROPS.EIz) - 1.0


def test_cantilever_8_and_32_elements() -> None:
    assert PROPS.weak_plane() == "v"
    assert np.all(np.abs(cantilever_errors(8, 2)) < FEM_8_ELEMENTS_REL)
    assert np.all(np.abs(cantilever_errors(32, 4)) < FEM_32_ELEMENTS_REL)


def test_convergence_order_is_four() -> None:
    errs = np.array([cantilever_errors(ne, 2) for ne in (4, 8, 16, 32)])  # (4, 2)
    assert np.all(errs > 0)  # consistent mass: upper bounds (Rayleigh-Ritz)
    order = np.log2(errs[:-1] / errs[1:])
    lo, hi = FEM_CONVERGENCE_ORDER
    assert np.all((order > lo) & (order < hi)), order


@pytest.mark.parametrize("bc", list(_FREQ_EQ))
@pytest.mark.parametrize("plane", ["v", "w"])
def test_boundary_conditions_vs_beta_l(bc: str, plane: str) -> None:
    f = fem.beam_frequencies(PROPS, bc, 32, 4, plane=plane)
    ref = analytic_hz(bc, 4, PROPS.bending(plane))
    assert np.all(np.abs(f / ref - 1) < FEM_32_ELEMENTS_REL), (f, ref)


def test_tip_mass_frequency_equation() -> None:
    """Cantilever with tip mass M: 1 + c C + mu z (c S - s C) = 0, mu = M / (rhoA L)."""
    mt = 0.3
    mu = mt / PROPS.mass

    def eq(z: float) -> float:
        return (1 + math.cos(z) * math.cosh(z)
                + mu * z * (math.cos(z) * math.sinh(z) - math.sin(z) * math.cosh(z))) / math.cosh(z)

    ref = roots(eq, 4, start=0.3)**2 / L**2 * math.sqrt(PROPS.EIz / PROPS.rhoA) / (2 * math.pi)
    f = fem.beam_frequencies(PROPS, "clamped-free", 32, 4, tip_mass=mt)
    assert np.all(np.abs(f / ref - 1) < FEM_32_ELEMENTS_REL), (f, ref)


def test_frame_reproduces_planar_in_each_plane() -> None:
    ne = 12
    frame = fem.FEMBeam(PROPS, ne, kind="frame", bc="clamped-free")
    for EI, dofs in ((PROPS.EIz, ("v", "theta_z")), (PROPS.EIy, ("w", "theta_y"))):
        planar = fem.FEMBeam(BeamProperties.planar(L, EI, PROPS.rhoA), ne, bc="clamped-free")
        fp, _ = planar.eigen(5, dofs=("v", "theta"))
        ff, _ = frame.eigen(5, dofs=dofs)
        np.testing.assert_allclose(ff, fp, rtol=FEM_ROUNDOFF)
    # the full coupled frame spectrum holds both planes' frequencies
    f_all, _ = frame.eigen(12)
    for plane in ("v", "w"):
        for f in fem.beam_frequencies(PROPS, "clamped-free", ne, 2, plane=plane):
            assert np.min(np.abs(f_all / f - 1)) < FEM_ROUNDOFF


def test_torsion_closed_form_and_discrete_dispersion() -> None:
    c = math.sqrt(PROPS.GJ / PROPS.rhoIp)
    k = (2 * np.arange(1, 4) - 1) * math.pi / (2 * L)
    ne = 40
    h = L / ne
    # exact eigenvalues of the linear-element chain (consistent mass): mirror of a fixed-fixed
    # chain of length 2L, modes sin(k x_j): omega^2 = (6 c^2 / h^2) (1 - cos kh) / (2 + cos kh)
    discrete = np.sqrt(6 * c**2 / h**2 * (1 - np.cos(k * h)) / (2 + np.cos(k * h))) / (2 * math.pi)
    f = fem.torsion_frequencies(PROPS, "clamped-free", ne, 3)
    np.testing.assert_allclose(f, discrete, rtol=FEM_ROUNDOFF)
    # and it converges as h^2 to the closed form (2k - 1) pi / (2L) sqrt(GJ / rhoIp)
    exact = k * c / (2 * math.pi)
    e1 = fem.torsion_frequencies(PROPS, "clamped-free", 64, 2) / exact[:2] - 1
    e2 = fem.torsion_frequencies(PROPS, "clamped-free", 128, 2) / exact[:2] - 1
    np.testing.assert_allclose(np.log2(e1 / e2), 2.0, atol=0.01)
    assert np.all(np.abs(e2) < FEM_32_ELEMENTS_REL)  # linear elements need 128 for 0.01 %
    # free-free: rigid twist excluded, next is k pi / L
    ff = fem.torsion_frequencies(PROPS, "free-free", 128, 1)
    assert ff[0] == pytest.approx(math.pi / L * c / (2 * math.pi), rel=FEM_32_ELEMENTS_REL)


# --- static --------------------------------------------------------------------------------------
def test_static_tip_deflection_and_twist() -> None:
    P, T = 12.0, 3.0
    beam = fem.FEMBeam(PROPS, 7, kind="frame", bc="clamped-free")
    f = np.zeros(beam.ndof)
    f[beam.dof_index(-1, "v")] = P
    f[beam.dof_index(-1, "w")] = P
    f[beam.dof_index(-1, "theta_x")] = T
    u = beam.static(f)
    G_J = PROPS.GJ
    assert u[beam.dof_index(-1, "v")] == pytest.approx(P * L**3 / (3 * PROPS.EIz),
                                                       rel=FEM_STATIC_REL)
    assert u[beam.dof_index(-1, "theta_z")] == pytest.approx(P * L**2 / (2 * PROPS.EIz),
                                                             rel=FEM_STATIC_REL)
    assert u[beam.dof_index(-1, "w")] == pytest.approx(P * L**3 / (3 * PROPS.EIy),
                                                       rel=FEM_STATIC_REL)
    # theta_y = -w'
    assert u[beam.dof_index(-1, "theta_y")] == pytest.approx(-P * L**2 / (2 * PROPS.EIy),
                                                             rel=FEM_STATIC_REL)
    assert u[beam.dof_index(-1, "theta_x")] == pytest.approx(T * L / G_J, rel=FEM_STATIC_REL)
    # planar kind, interior node: v(x) = P x^2 (3L - x) / (6 EI)
    planar = fem.FEMBeam(PROPS, 9, bc="clamped-free")
    g = np.zeros(planar.ndof)
    g[planar.dof_index(-1, "v")] = P
    u = planar.static(g)
    x = planar.nodes
    np.testing.assert_allclose(u[planar.dofs_named(["v"])],
                               P * x**2 * (3 * L - x) / (6 * PROPS.EIz), rtol=FEM_STATIC_REL,
                               atol=FEM_STATIC_REL * P * L**3 / PROPS.EIz)


def test_static_free_free_is_singular() -> None:
    beam = fem.FEMBeam(PROPS, 4, bc="free-free")
    with pytest.raises(SingularConfigurationError):
        beam.static(np.ones(beam.ndof))


# --- geometric stiffness -------------------------------------------------------------------------
@pytest.mark.parametrize("ratio", [-0.5, 0.0, 2.0])
def test_axially_loaded_pinned_pinned(ratio: float) -> None:
    """omega^2 = (k pi/L)^4 EI/rhoA + N (k pi/L)^2 / rhoA (tension > 0), N = ratio P_Euler."""
    EI, rhoA = PROPS.EIz, PROPS.rhoA
    N = ratio * EI * (math.pi / L) ** 2
    beam = fem.FEMBeam(PROPS, 32, bc="pinned-pinned")
    KG = beam.geometric_stiffness(np.full(32, N))
    f, _ = beam.eigen(4, K_extra=KG, dofs=("v", "theta"))
    k = np.arange(1, 5) * math.pi / L
    ref = np.sqrt(k**4 * EI / rhoA + N * k**2 / rhoA) / (2 * math.pi)
    assert np.all(np.abs(f / ref - 1) < FEM_32_ELEMENTS_REL), (f, ref)
    # constant-force field integration = element-wise constant form
    KGf = beam.geometric_stiffness_field(lambda x: np.full_like(x, N))
    np.testing.assert_allclose(KGf, KG, atol=FEM_QUADRATURE * max(np.abs(KG).max(), 1.0))


def test_euler_buckling_load() -> None:
    """At the Euler load the first frequency vanishes (to the discretisation error)."""
    P = PROPS.EIz * (math.pi / L) ** 2
    beam = fem.FEMBeam(PROPS, 32, bc="pinned-pinned")
    f, _ = beam.eigen(2, K_extra=beam.geometric_stiffness(-P), dofs=("v", "theta"))
    f0 = analytic_hz("pinned-pinned", 1, PROPS.EIz)[0]
    assert abs(f[0]) < 1e-2 * f0  # omega^2 error ~ 1e-5 omega_0^2 -> |f| ~ 3e-3 f0
    f, _ = beam.eigen(1, K_extra=beam.geometric_stiffness(-1.1 * P), dofs=("v", "theta"))
    assert f[0] < 0  # beyond buckling: unstable, reported as a negative frequency


# --- spinning cantilever -------------------------------------------------------------------------
def southwell_rayleigh() -> float:
    """S_1 = int (L^2 - x^2)/2 phi'^2 dx / int phi^2 dx, phi the analytic first cantilever mode."""
    z = roots(_FREQ_EQ["clamped-free"], 1)[0]
    b = z / L
    s = (math.cos(z) + math.cosh(z)) / (math.sin(z) + math.sinh(z))
    xi, wi = np.polynomial.legendre.leggauss(60)
    x, w = 0.5 * L * (xi + 1), 0.5 * L * wi
    phi = np.cosh(b * x) - np.cos(b * x) - s * (np.sinh(b * x) - np.sin(b * x))
    dphi = b * (np.sinh(b * x) + np.sin(b * x) - s * (np.cosh(b * x) - np.cos(b * x)))
    return float(w @ ((L**2 - x**2) / 2 * dphi**2) / (w @ phi**2))


def test_spinning_southwell_coefficients() -> None:
    S_ref = southwell_rayleigh()
    assert S_ref == pytest.approx(1.193, abs=1e-3)
    w0 = 2 * math.pi * fem.spinning_frequencies(PROPS, 16, 0.0, "out", n=1)[0]
    for ratio in (0.01, 0.1, 0.2, 0.3):
        Om = ratio * w0
        wo = 2 * math.pi * fem.spinning_frequencies(PROPS, 16, Om, "out", n=1)[0]
        wi = 2 * math.pi * fem.spinning_frequencies(PROPS, 16, Om, "in", n=1)[0]
        S_out = (wo**2 - w0**2) / Om**2
        S_in = (wi**2 - w0**2) / Om**2
        assert S_out == pytest.approx(S_ref, rel=SPINNING_REL), ratio
        assert S_in == pytest.approx(S_ref - 1.0, rel=SPINNING_REL), ratio
        # M_t = M on the bending dofs (no tip inertia): the in-plane shift is exactly -Omega^2
        assert S_in == pytest.approx(S_out - 1.0, abs=FEM_ROUNDOFF * w0**2 / Om**2)
    # small Omega: the Rayleigh (first-order perturbation) value, up to the 16-element error
    Om = 0.01 * w0
    wo = 2 * math.pi * fem.spinning_frequencies(PROPS, 16, Om, "out", n=1)[0]
    assert (wo**2 - w0**2) / Om**2 == pytest.approx(S_ref, rel=FEM_32_ELEMENTS_REL)


def test_centrifugal_force_and_exact_kg_integration() -> None:
    Om, R, mt = 30.0, 0.1, 0.2
    x = np.linspace(0, L, 7)
    N = fem.centrifugal_axial_force(PROPS, Om, x, hub_radius=R, tip_mass=mt)
    # root: the whole beam (mass at R + L/2) plus the tip mass; tip: the tip mass only
    assert N[0] == pytest.approx(Om**2 * (PROPS.mass * (R + L / 2) + mt * (R + L)), rel=1e-14)
    assert N[-1] == pytest.approx(Om**2 * mt * (R + L), rel=1e-14)
    # equilibrium dN/dx = -rhoA Omega^2 (R + x)
    h = 1e-4
    dN = (fem.centrifugal_axial_force(PROPS, Om, x[1:-1] + h, R, mt)
          - fem.centrifugal_axial_force(PROPS, Om, x[1:-1] - h, R, mt)) / (2 * h)
    np.testing.assert_allclose(dN, -PROPS.rhoA * Om**2 * (R + x[1:-1]), rtol=1e-8)
    # exact integration of the quadratic N: one element's K_G vs an independent 10-point rule
    beam = fem.FEMBeam(PROPS, 1, bc="clamped-free")
    KG = beam.geometric_stiffness_field(lambda s: fem.centrifugal_axial_force(PROPS, Om, s, R, mt))
    H = poly_hermite(L)
    Np = np.polynomial.Polynomial([PROPS.rhoA * ((R + L) ** 2 - R**2) / 2 + mt * (R + L),
                                   -PROPS.rhoA * R, -PROPS.rhoA / 2]) * Om**2
    for a, pa in zip([1, 2, 4, 5], H, strict=True):
        for b, pb in zip([1, 2, 4, 5], H, strict=True):
            ref = quad(Np * pa.deriv() * pb.deriv(), L, order=10)
            assert KG[a, b] == pytest.approx(ref, rel=1e-12, abs=1e-12 * np.abs(KG).max())


def test_spinning_with_hub_and_tip_mass_stiffens() -> None:
    f0 = fem.spinning_frequencies(PROPS, 16, 0.0, "out", n=2, tip_mass=0.1)
    f1 = fem.spinning_frequencies(PROPS, 16, 50.0, "out", n=2, tip_mass=0.1)
    f2 = fem.spinning_frequencies(PROPS, 16, 50.0, "out", n=2, tip_mass=0.1, hub_radius=0.2)
    assert np.all(f1 > f0) and np.all(f2 > f1)
    assert np.allclose(f0, fem.beam_frequencies(PROPS, "clamped-free", 16, 2, tip_mass=0.1),
                       rtol=FEM_ROUNDOFF)


# --- bad input -----------------------------------------------------------------------------------
def test_bad_input_raises_named_errors() -> None:
    with pytest.raises(NonPhysicalError, match="bc"):
        fem.FEMBeam(PROPS, 4, bc="glued-free")
    with pytest.raises(NonPhysicalError, match="kind"):
        fem.FEMBeam(PROPS, 4, kind="shell")
    with pytest.raises(ShapeError, match="n_elements"):
        fem.FEMBeam(PROPS, 0)
    beam = fem.FEMBeam(PROPS, 4, bc="clamped-free")
    with pytest.raises(NonPhysicalError, match="dof name"):
        beam.dof_index(0, "w")
    with pytest.raises(ShapeError, match="node"):
        beam.dof_index(5, "v")
    with pytest.raises(ShapeError, match="f_full"):
        beam.static(np.zeros(3))
    with pytest.raises(ShapeError, match="N_elem"):
        beam.geometric_stiffness(np.zeros(3))
    with pytest.raises(ShapeError, match="n"):
        fem.beam_frequencies(PROPS, "clamped-free", 2, 10)
    with pytest.raises(NonPhysicalError, match="plane"):
        fem.spinning_frequencies(PROPS, 4, 1.0, plane="sideways")
    with pytest.raises(NonPhysicalError, match="EIy"):
        fem.FEMBeam(BeamProperties.planar(L, 1.0, 1.0), 4, kind="frame")
    with pytest.raises(NonPhysicalError, match="le"):
        fem.planar_element(1.0, 1.0, 1.0, -0.1)
