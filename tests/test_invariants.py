"""Planar floating-frame terms from modal inertia invariants (flexdyn.beam.invariants, the
default ``FloatingBeam(..., terms="invariants")``) against the point sums they reorder
(``terms="points"``), against classical integrals of the basis, and against the energy
identity; and the compiled assembly step with invariant beams against the point-sum beams."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.beam import floating as fl
from flexdyn.beam import invariants as iv
from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.basis import gauss_points
from flexdyn.beam.fem import FEMBeam
from flexdyn.beam.fem_basis import CraigBamptonBasis, FEMBasis
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.errors import NonPhysicalError
from tolerances import (
    INVARIANT_ASSEMBLY_REL,
    INVARIANT_ENERGY_RATE_REL,
    INVARIANT_EQUIV_REL,
    INVARIANT_SHAPE_INTEGRAL_REL,
)

L = 0.8
PROPS = BeamProperties.from_material(L, ALUMINIUM, Section.rect(0.02, 0.006))
TIP_M, TIP_J = 0.05, 2e-4


def _analytic(terms: str, backend: str, n: int = 4) -> fl.FloatingBeam:
    basis = AnalyticBasis(PROPS, "clamped-free", n, tip_mass=TIP_M, tip_inertia=TIP_J)
    return fl.FloatingBeam(basis, tip_mass=TIP_M, tip_inertia=TIP_J, terms=terms,
                           backend=backend, damping=np.diag(0.01 * (1.0 + np.arange(n))),
                           gravity=(0.3, -9.81), points={"tip": L, "mid": L / 2})


def _fem(terms: str, backend: str) -> fl.FloatingBeam:
    basis = FEMBasis(FEMBeam(PROPS, 6, bc="clamped-free"), 5)
    return fl.FloatingBeam(basis, tip_mass=TIP_M, terms=terms, backend=backend,
                           points={"tip": L, "mid": L / 2})


def _craig_bampton(terms: str, backend: str) -> fl.FloatingBeam:
    """S0's held beam: end slopes + 3 fixed-interface modes, chord frame at mid-span."""
    cb = CraigBamptonBasis(PROPS, 8, fixed=[(0.0, "v"), (L, "v")],
                           interface=[(0.0, "theta"), (L, "theta")], n_modes=3)
    return fl.FloatingBeam(cb, s_ref=L / 2, s_origin=L / 2, terms=terms, backend=backend,
                           points={"left": 0.0, "mid": L / 2, "right": L})


def _free_free(terms: str, backend: str) -> fl.FloatingBeam:
    basis = AnalyticBasis(PROPS, "free-free", 3)
    return fl.FloatingBeam(basis, s_ref=L / 2, s_origin=L / 2, terms=terms, backend=backend,
                           foreshortening=True, points={"tip": L})


MAKERS = [_analytic, _fem, _craig_bampton, _free_free]
IDS = ["analytic", "fem", "craig-bampton", "free-free"]


def _rel(a, b, scale=None) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    s = float(np.max(np.abs(b), initial=0.0)) if scale is None else scale
    return float(np.max(np.abs(a - b), initial=0.0)) / (s if s > 0 else 1.0)


def _large_state(body: fl.FloatingBeam, rng) -> tuple[np.ndarray, np.ndarray]:
    """Deflections up to ~0.3 L (foreshortening ~5 % of L), fast frame and modal rates."""
    phi = body._mass_points.phi_v
    eta = rng.normal(size=body.n)
    eta *= 0.3 * L / np.max(np.abs(phi @ eta))
    q = np.concatenate([rng.normal(size=2), [rng.uniform(-np.pi, np.pi)], eta])
    v = np.concatenate([rng.normal(size=2), [5.0 * rng.normal()], 40.0 * eta * rng.normal()])
    return q, v


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("make", MAKERS, ids=IDS)
def test_invariant_terms_equal_point_sums(make, backend, rng):
    ref = make("points", "numpy")
    body = make("invariants", backend)
    assert body.terms == "invariants" and ref.terms == "points"
    dr, db = ref.create_data(), body.create_data()
    pts = tuple(ref.point_names) + (0.37 * L,)
    worst = 0.0
    for _ in range(4):
        q, v = _large_state(ref, rng)
        assert np.max(np.abs(ref._kin(dr, q)[0] @ q[3:])) > 1e-3 * L  # foreshortening matters
        Mr, br, pr = ref.planar_terms(dr, q, v, pts)
        Mi, bi, pi_ = body.planar_terms(db, q, v, pts)
        # velocity and gravity forces alone (the elastic K eta + D etad would dominate)
        el = np.zeros(ref.nv)
        el[3:] = ref.K @ q[3:] + (ref.D @ v[3:] if ref.D is not None else 0.0)
        errs = [_rel(Mi, Mr), _rel(bi - el, br - el)]
        for (p1, J1, a1), (p2, J2, a2) in zip(pi_, pr, strict=True):
            errs += [_rel(p1, p2), _rel(J1, J2), _rel(a1, a2)]
        errs.append(_rel(body.mass_matrix(db, q), ref.mass_matrix(dr, q)))
        errs.append(_rel(body.bias(db, q, v), ref.bias(dr, q, v)))
        T = ref.kinetic_energy(dr, q, v)
        errs.append(abs(body.kinetic_energy(db, q, v) - T) / T)
        # potential: relative to the weight's scale m |g| (|p| + L) and the elastic energy
        V = ref.potential_energy(dr, q)
        V_scale = (ref.mass_total * np.linalg.norm(ref.gravity) * (np.abs(q[:2]).sum() + L)
                   + 0.5 * q[3:] @ ref.K @ q[3:])
        errs.append(abs(body.potential_energy(db, q) - V) / V_scale)
        Q = rng.normal(size=ref.nv)
        ar = ref.forward_dynamics(dr, q, v, Q)
        errs.append(_rel(body.forward_dynamics(db, q, v, Q), ar) / np.linalg.cond(Mr))
        worst = max(worst, *errs)
    assert worst <= INVARIANT_EQUIV_REL, worst


@pytest.mark.parametrize("make", MAKERS, ids=IDS)
def test_mass_matrix_symmetric_positive_definite(make, rng):
    body = make("invariants", "numba")
    data = body.create_data()
    for _ in range(4):
        q, _ = _large_state(body, rng)
        M = body.mass_matrix(data, q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0
        Mn = iv.mass_matrix(body.invariants, q)
        assert _rel(Mn, Mn.T) <= INVARIANT_EQUIV_REL


@pytest.mark.parametrize("make", MAKERS, ids=IDS)
def test_energy_rate_identity(make, rng):
    """dE/dt = v^T Q - etad^T D etad along the motion (E = T + V, M a + b = Q): the bias is
    consistent with the mass matrix and potential (equivalent to Mdot - 2C skew along v).
    Fourth-order central difference of E along (q + t v, v + t a), step h: error O(h^4)."""
    body = make("invariants", "numba")
    data = body.create_data()
    h = 1e-5
    worst = 0.0
    for _ in range(4):
        q, v = _large_state(body, rng)
        Q = 50.0 * rng.normal(size=body.nv)
        a = body.forward_dynamics(data, q, v, Q).copy()

        def E(t, q=q, v=v, a=a):
            qt, vt = q + t * v, v + t * a
            return body.kinetic_energy(data, qt, vt) + body.potential_energy(data, qt)

        rate = (8.0 * (E(h / 2) - E(-h / 2)) - (E(h) - E(-h))) / (6.0 * h)
        want = float(v @ Q) - fl.dissipation_power(body, data, q, v)
        scale = abs(float(v @ Q)) + abs(float(v @ body.bias(data, q, v)))
        worst = max(worst, abs(rate - want) / scale)
    assert worst <= INVARIANT_ENERGY_RATE_REL, worst


def test_invariants_match_shape_integrals():
    """Against the basis's own integrals on a fine independent quadrature: mass, first
    moments, modal mass (+ tip rotary = the basis's mass matrix) and the foreshortening
    invariants of a clamped cantilever, sum m S = int rhoA (L - x) phi' phi'^T dx + m_tip S(L)
    and sum m a S = int rhoA (L^2 - x^2) / 2 phi' phi'^T dx + m_tip L S(L) (the classical
    centrifugal-stiffening integrals)."""
    body = _analytic("invariants", "numpy", n=5)
    inv = body.invariants
    x, w = gauss_points(np.linspace(0.0, L, 41), 10)
    rhoA = PROPS.rhoA
    phi = body.basis.shapes(x, "v", 0)
    d1 = body.basis.shapes(x, "v", 1)
    phiL = body.basis.shapes(np.array([L]), "v", 0)[0]
    SL = (d1.T * w) @ d1
    mw = rhoA * w
    checks = [
        (inv.mass, rhoA * L + TIP_M),
        (inv.axial_moment, rhoA * L**2 / 2 + TIP_M * L),
        (inv.axial_inertia, rhoA * L**3 / 3 + TIP_M * L**2),
        (inv.modal_moment, mw @ phi + TIP_M * phiL),
        (inv.axial_modal, (mw * x) @ phi + TIP_M * L * phiL),
        (inv.modal_mass + inv.rotary[3:, 3:], body.basis.mass),
        (inv.fs_mass, (d1.T * (mw * (L - x))) @ d1 + TIP_M * SL),
        (inv.fs_axial, (d1.T * (mw * (L**2 - x**2) / 2)) @ d1 + TIP_M * L * SL),
    ]
    for got, want in checks:
        assert _rel(got, want) <= INVARIANT_SHAPE_INTEGRAL_REL, (got, want)
    # the tensors' symmetries
    T, Q = inv.fs_modal, inv.fs_fs
    assert _rel(T, T.transpose(0, 2, 1)) <= INVARIANT_EQUIV_REL
    assert _rel(Q, Q.transpose(2, 3, 0, 1)) <= INVARIANT_EQUIV_REL
    assert _rel(Q, Q.transpose(1, 0, 2, 3)) <= INVARIANT_EQUIV_REL


def test_terms_argument_is_checked(monkeypatch):
    basis = AnalyticBasis(PROPS, "clamped-free", 2)
    with pytest.raises(NonPhysicalError, match="terms"):
        fl.FloatingBeam(basis, terms="gauss")
    assert fl.FloatingBeam(basis).terms == "invariants"
    monkeypatch.setattr(fl, "DEFAULT_TERMS", "points")
    body = fl.FloatingBeam(basis)
    assert body.terms == "points" and body.invariants is None


def test_compiled_s0_step_equal_with_point_sums(monkeypatch):
    """The fused compiled ETD2 step of the S0 coupled composite case (two arms + held beam,
    chord CTC) with the invariant beam against the same with the point-sum beam, 100 steps of
    1 ms from the static hold: the same model, different summation order."""
    import flexdyn.studies.s0.runner as s0r
    from flexdyn.assembly import planar as P
    from flexdyn.scenario.loader import load_scenario
    from flexdyn.sim.integrators import IntegratorSettings, integrate
    from flexdyn.studies.s0.laws import CooperativeComposite

    runs = []
    for terms in ("invariants", "points"):
        monkeypatch.setattr(fl, "DEFAULT_TERMS", terms)
        parts = s0r.build_s0(load_scenario("s0"))
        asm = parts["asm"]
        beams = [b.body for b in asm.bodies if isinstance(b, P.FlexBody)]
        assert [b.terms for b in beams] == [terms] and asm._ftab.shape[0] == 1
        law = CooperativeComposite(parts["ctc"], parts["coupled_fast"], distribution="chord")
        system = P.AssemblySystem(asm, torque=s0r.CoupledTorque(asm, "beam", law, 1e-3, 2, True))
        x0 = np.concatenate([parts["hold"].q, np.zeros(asm.nv), [0.0, 0.0]])
        tr = integrate(system, x0, IntegratorSettings("etd2", 1e-3, 0.1, linearize_every=100))
        assert tr.stats["fused_steps"] == 100
        runs.append(tr.arrays())
    (_, xi, ci), (_, xp, cp) = runs
    assert _rel(xi, xp) <= INVARIANT_ASSEMBLY_REL
    for key in ("tau", "lam", "kinetic_energy", "potential_energy"):
        assert _rel(ci[key], cp[key]) <= INVARIANT_ASSEMBLY_REL, key
