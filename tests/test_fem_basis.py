"""FEM modal bases and Craig-Bampton reductions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from flexdyn.beam import fem
from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.basis import gauss_points
from flexdyn.beam.fem_basis import CraigBamptonBasis, FEMBasis, fem_basis
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.errors import NonPhysicalError, ShapeError, SingularConfigurationError
from tests.tolerances import (
    AMM_VS_FEM_REL,
    FEM_32_ELEMENTS_REL,
    FEM_QUADRATURE,
    FEM_ROUNDOFF,
    FEM_STATIC_REL,
    MODE_ORTHONORMAL,
    POINT_JACOBIAN_FD,
)

L = 0.45
PROPS = BeamProperties.from_material(L, ALUMINIUM, Section.rect(0.05, 0.01))
TIP_M, TIP_J = 0.12, 2.0e-4


@pytest.fixture(scope="module")
def frame_basis() -> FEMBasis:
    """Both planes + torsion, clamped-free with a tip body."""
    return fem_basis(PROPS, "clamped-free", 16, 8, planes=("v", "w"), include_torsion=True,
                     tip_mass=TIP_M, tip_inertia=TIP_J, tip_polar_inertia=1e-5)


def quadrature_matrices(b: FEMBasis | CraigBamptonBasis, order: int = 4):
    """K and M by piecewise Gauss over the basis's breakpoints (exact for cubics)."""
    x, w = gauss_points(b.breakpoints, order)
    p = PROPS
    K = np.zeros((b.n, b.n))
    M = np.zeros((b.n, b.n))
    for comp, EI in (("v", p.EIz), ("w", p.EIy)):
        d2 = b.shapes(x, comp, 2)
        d0 = b.shapes(x, comp, 0)
        K += (d2.T * (w * EI)) @ d2
        M += (d0.T * (w * p.rhoA)) @ d0
    K += (b.shapes(x, "phi", 1).T * (w * p.GJ)) @ b.shapes(x, "phi", 1)
    M += (b.shapes(x, "phi", 0).T * (w * p.rhoIp)) @ b.shapes(x, "phi", 0)
    return K, M


def test_fem_basis_orthonormal_and_diagonal(frame_basis: FEMBasis) -> None:
    b = frame_basis
    np.testing.assert_allclose(b.mass, np.eye(b.n), atol=MODE_ORTHONORMAL)
    om2 = (2 * math.pi * b.frequencies_hz) ** 2
    np.testing.assert_allclose(b.stiffness, np.diag(om2), atol=FEM_ROUNDOFF * om2.max())
    assert np.all(np.diff(b.frequencies_hz) >= 0)
    assert set(b.family) == {"v", "w", "phi"}
    # each column is a single family: the others' components vanish
    tip = np.array([L])
    for k, fam in enumerate(b.family):
        for comp in {"v", "w", "phi"} - {fam}:
            assert b.shapes(tip, comp)[0, k] == 0.0


def test_hermite_interpolation_matches_nodal_values(frame_basis: FEMBasis) -> None:
    b = frame_basis
    beam = b.beam
    x = beam.nodes
    V = b.vectors
    for comp, dof, d, sign in (("v", "v", 0, 1), ("v", "theta_z", 1, 1), ("w", "w", 0, 1),
                               ("w", "theta_y", 1, -1), ("phi", "theta_x", 0, 1)):
        nodal = sign * V[beam.dofs_named([dof])]
        np.testing.assert_allclose(b.shapes(x, comp, d), nodal, rtol=0,
                                   atol=1e-13 * np.abs(nodal).max())


def test_shapes_and_derivatives_consistent_with_matrices(frame_basis: FEMBasis) -> None:
    """Gauss quadrature of EI phi'' phi'' (+ GJ phi' phi') equals Phi^T K Phi, and of
    rhoA phi phi plus the tip body equals Phi^T M Phi."""
    b = frame_basis
    K, M = quadrature_matrices(b)
    np.testing.assert_allclose(K, b.stiffness, atol=FEM_QUADRATURE * np.abs(b.stiffness).max())
    tip = np.array([L])
    for comp in ("v", "w"):
        s0, s1 = b.shapes(tip, comp, 0)[0], b.shapes(tip, comp, 1)[0]
        M += TIP_M * np.outer(s0, s0) + TIP_J * np.outer(s1, s1)
    M += 1e-5 * np.outer(b.shapes(tip, "phi")[0], b.shapes(tip, "phi")[0])
    np.testing.assert_allclose(M, b.mass, atol=FEM_QUADRATURE)


def test_derivative_chain_by_central_differences(frame_basis: FEMBasis) -> None:
    """d/dx of derivative k equals derivative k + 1 inside elements; deriv 3 piecewise constant."""
    b = frame_basis
    le = b.beam.le
    x = (np.arange(16) + 0.37) * le  # interior points of every element
    h = 1e-6 * le
    for comp in ("v", "w"):
        for k in range(3):
            fd = (b.shapes(x + h, comp, k) - b.shapes(x - h, comp, k)) / (2 * h)
            ex = b.shapes(x, comp, k + 1)
            assert np.abs(fd - ex).max() < POINT_JACOBIAN_FD * np.abs(ex).max()
        d3 = b.shapes(np.concatenate([x, x + 0.5 * le]), comp, 3)
        np.testing.assert_allclose(d3[:16], d3[16:], rtol=1e-12, atol=0)
    fd = (b.shapes(x + h, "phi", 0) - b.shapes(x - h, "phi", 0)) / (2 * h)
    np.testing.assert_allclose(fd, b.shapes(x, "phi", 1), atol=POINT_JACOBIAN_FD * np.abs(fd).max())


def test_fem_basis_frequencies_equal_beam_frequencies() -> None:
    b = fem_basis(PROPS, "free-free", 24, 4)  # rigid modes left out
    ref = fem.beam_frequencies(PROPS, "free-free", 24, 4)
    np.testing.assert_allclose(b.frequencies_hz, ref, rtol=FEM_ROUNDOFF)
    assert b.components == ("v",)
    assert np.all(b.shapes([0.1, 0.2], "w") == 0.0)
    keep = FEMBasis(fem.FEMBeam(PROPS, 24, bc="free-free"), 4, keep_rigid=True)
    assert np.all((keep.frequencies_hz[:2] / ref[0]) ** 2 < 1e-6)  # numerical zeros


def test_amm_vs_fem_tip_body() -> None:
    """Clamped-free with tip mass and inertia, first four frequencies."""
    amm = AnalyticBasis(PROPS, "clamped-free", 4, tip_mass=TIP_M, tip_inertia=TIP_J)
    f = fem.beam_frequencies(PROPS, "clamped-free", 32, 4, tip_mass=TIP_M, tip_inertia=TIP_J)
    np.testing.assert_allclose(f, amm.frequencies_hz, rtol=AMM_VS_FEM_REL)
    b = fem_basis(PROPS, "clamped-free", 32, 4, tip_mass=TIP_M, tip_inertia=TIP_J)
    np.testing.assert_allclose(b.frequencies_hz, amm.frequencies_hz, rtol=AMM_VS_FEM_REL)
    # same mode shapes (sign-aligned at the tip), mass-normalised in both
    x = np.linspace(0, L, 41)
    sa, sf = amm.shapes(x), b.shapes(x)
    sf = sf * np.sign(sf[-1] * sa[-1])
    assert np.abs(sa - sf).max() < AMM_VS_FEM_REL * np.abs(sa).max()  # measured 7.5e-6


# --- Craig-Bampton -------------------------------------------------------------------------------
def chord_cb(n_modes: int, ne: int = 32) -> CraigBamptonBasis:
    return CraigBamptonBasis(PROPS, ne, fixed=[(0.0, "v"), (L, "v")],
                             interface=[(0.0, "theta"), (L, "theta")], n_modes=n_modes)


def test_craig_bampton_structure() -> None:
    cb = chord_cb(4)
    assert cb.n == 6 and cb.frequencies_hz is None
    ends = np.array([0.0, L])
    np.testing.assert_array_equal(cb.shapes(ends, "v"), 0.0)  # fixed in every column
    np.testing.assert_allclose(cb.shapes(ends, "v", 1)[:, :2], np.eye(2), atol=1e-15)
    np.testing.assert_allclose(cb.shapes(ends, "v", 1)[:, 2:], 0.0, atol=1e-15)
    K, M = quadrature_matrices(cb)
    np.testing.assert_allclose(K, cb.stiffness, atol=FEM_QUADRATURE * np.abs(K).max())
    np.testing.assert_allclose(M, cb.mass, atol=FEM_QUADRATURE * np.abs(M).max())
    # constraint modes are K-orthogonal to the fixed-interface modes
    assert np.abs(cb.stiffness[:2, 2:]).max() < FEM_ROUNDOFF * np.abs(cb.stiffness).max()
    b = cb.beam
    assert list(cb.interface_dofs) == [b.dof_index(0, "theta"), b.dof_index(-1, "theta")]


def test_craig_bampton_fixed_interface_modes_are_clamped_clamped() -> None:
    cb = chord_cb(4)
    ref = fem.beam_frequencies(PROPS, "clamped-clamped", 32, 4)
    np.testing.assert_allclose(cb.fixed_interface_frequencies_hz, ref, rtol=FEM_ROUNDOFF)
    z = np.array([brentq(lambda s: math.cos(s) - 1 / math.cosh(s), a, a + 1.5)
                  for a in (4.0, 7.2, 10.4, 13.5)])
    analytic = z**2 / L**2 * math.sqrt(PROPS.EIz / PROPS.rhoA) / (2 * math.pi)
    np.testing.assert_allclose(cb.fixed_interface_frequencies_hz, analytic,
                               rtol=FEM_32_ELEMENTS_REL)


def test_craig_bampton_converges_to_pinned_pinned() -> None:
    ref_fem = fem.beam_frequencies(PROPS, "pinned-pinned", 32, 3)
    errs = []
    for n_modes in (2, 4, 8, 16):
        f = chord_cb(n_modes).reduced_frequencies_hz(3)
        assert np.all(f >= ref_fem * (1 - FEM_ROUNDOFF))  # Rayleigh-Ritz: upper bounds
        errs.append(np.max(np.abs(f / ref_fem - 1)))
    assert all(b < a for a, b in zip(errs, errs[1:], strict=False)), errs
    assert errs[-1] < FEM_ROUNDOFF * 1e3  # 16 modes: 1e-6 of the full FEM
    analytic = (np.arange(1, 4) * math.pi / L) ** 2 * math.sqrt(PROPS.EIz / PROPS.rhoA)
    f = chord_cb(8).reduced_frequencies_hz(3)
    np.testing.assert_allclose(f, analytic / (2 * math.pi), rtol=FEM_32_ELEMENTS_REL)


def test_craig_bampton_end_moments_exact() -> None:
    """End moments -M0 at x = 0 and +M0 at x = L: uniform curvature, v = M0 x (x - L) / (2 EI)."""
    M0 = 2.5
    cb = chord_cb(5, ne=10)
    b = cb.beam
    f = np.zeros(b.ndof)
    f[b.dof_index(0, "theta")] = -M0
    f[b.dof_index(-1, "theta")] = M0
    q = np.linalg.solve(cb.stiffness, cb.vectors.T @ f)
    EI = PROPS.EIz
    np.testing.assert_allclose(q[:2], [-M0 * L / (2 * EI), M0 * L / (2 * EI)],
                               rtol=FEM_STATIC_REL)
    assert np.abs(q[2:]).max() < FEM_STATIC_REL * np.abs(q[:2]).max()
    x = np.linspace(0, L, 23)
    v = cb.shapes(x) @ q
    ref = M0 * x * (x - L) / (2 * EI)
    np.testing.assert_allclose(v, ref, rtol=0, atol=FEM_STATIC_REL * np.abs(ref).max())
    np.testing.assert_allclose(cb.shapes(x, "v", 2) @ q, M0 / EI, rtol=FEM_STATIC_REL)


# --- bad input ------------------------------------------------------------------------------------
def test_bad_input_raises_named_errors(frame_basis: FEMBasis) -> None:
    with pytest.raises(NonPhysicalError, match="x"):
        frame_basis.shapes([L * 1.01])
    with pytest.raises(NonPhysicalError, match="component"):
        frame_basis.shapes([0.1], "u")
    with pytest.raises(NonPhysicalError, match="deriv"):
        frame_basis.shapes([0.1], "v", 4)
    with pytest.raises(NonPhysicalError, match="planes"):
        FEMBasis(fem.FEMBeam(PROPS, 4, bc="clamped-free"), 2, planes=("w",))
    with pytest.raises(ShapeError, match="n"):
        fem_basis(PROPS, "clamped-free", 2, 9)
    with pytest.raises(NonPhysicalError, match="node"):
        CraigBamptonBasis(PROPS, 4, fixed=[(0.1, "v")], interface=[], n_modes=1)
    with pytest.raises(NonPhysicalError, match="interface"):
        CraigBamptonBasis(PROPS, 4, fixed=[(0.0, "v")], interface=[(0.0, "v")], n_modes=1)
    with pytest.raises(SingularConfigurationError):  # nothing holds the rigid modes
        CraigBamptonBasis(PROPS, 4, fixed=[], interface=[(0.0, "theta")], n_modes=1)
    with pytest.raises(NonPhysicalError, match="axial"):
        CraigBamptonBasis(PROPS, 4, fixed=[(0.0, "u")], interface=[], n_modes=1)
