"""Linearised planar assemblies and S0's fast (beam-modal) subsystem.

S0 assembly: two s0 arms welded to the ends of a Craig-Bampton beam (L = 0.45 m, aluminium,
rect(0.056, 0.01)) held horizontal at X = (0, 0.1, 0). Checks: locked-joint frequencies vs the
analytic clamped-clamped beam; the rank deficiency of the locked welds; interlacing with the free
arms; the linear free response vs an RK4 run of the nonlinear assembly; fast-model
reachability, eigenvalues and python-control export; the slow model vs object_space."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.assembly import linear as lin
from flexdyn.assembly import object_space as osm
from flexdyn.assembly import planar
from flexdyn.assembly.planar import ArmBody, Assembly, Attachment, FlexBody
from flexdyn.beam.fem_basis import CraigBamptonBasis
from flexdyn.beam.floating import FloatingBeam
from flexdyn.beam.section import BeamProperties, Material, Section
from flexdyn.errors import NonPhysicalError, ShapeError, UnknownFrameError
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.studies.s0.model import s0_model
from tolerances import (
    FEM_QUADRATURE,
    FEM_ROUNDOFF,
    LINEAR_SIM_FULL_REL,
    LINEAR_SIM_REL,
    LOCKED_FREQ_REL,
    OBJECT_SPACE_KKT,
    POINT_JACOBIAN_FD,
)

L = 0.45
BETA_L_CC = np.array([4.730040744863, 7.853204624096, 10.995607838002, 14.137165491257])
ARMS = ("s0_arm_1", "s0_arm_2")
X0 = np.array([0.0, 0.1, 0.0])


def props() -> BeamProperties:
    return BeamProperties.from_material(L, Material(E=71e9, rho=2700.0), Section.rect(0.056, 0.01))


def s0_assembly(g: float, n_elements: int = 16, n_modes: int = 4, arm_damping: float = 0.0):
    """(assembly, basis, q at X0 with eta = 0, holding torques of the rigid-beam statics)."""
    model = s0_model(mass=props().rhoA * L, gravity=(0.0, -g, 0.0))
    cb = CraigBamptonBasis(props(), n_elements, fixed=[(0.0, "v"), (L, "v")],
                           interface=[(0.0, "theta"), (L, "theta")], n_modes=n_modes)
    fb = FloatingBeam(cb, s_ref=L / 2, s_origin=L / 2, gravity=(0.0, -g),
                      points={"left": 0.0, "right": L})
    a1, a2 = model.arms
    asm = Assembly([ArmBody(a1, arm_damping), ArmBody(a2, arm_damping), FlexBody("beam", fb)],
                   [Attachment("left", "weld", a1.name, "ee", "beam", "left"),
                    Attachment("right", "weld", a2.name, "ee", "beam", "right", np.pi)])
    data = model.create_data()
    q = osm.joint_configuration(model, data, X0)
    _, _, G = osm.terms(model, data, X0, np.zeros(3), q)
    tau = osm.distribute(model, data, q, np.zeros(6), G)
    return (asm, cb, np.concatenate([q, X0, np.zeros(cb.n)]),
            np.concatenate([tau, np.zeros(3 + cb.n)]), model)


def analytic_cc_hz() -> np.ndarray:
    p = props()
    return BETA_L_CC**2 / (2 * np.pi * L**2) * np.sqrt(p.EIz / p.rhoA)


@pytest.fixture(scope="module")
def zero_g():
    return s0_assembly(0.0)


def test_locked_joint_frequencies_match_analytic_clamped_clamped(zero_g) -> None:
    """Zero gravity: q0 (beam straight, tau = 0, lam = 0) is an exact equilibrium with no axial
    preload, the setting of the analytic clamped-clamped values. The two axial weld rows are
    identical at first order, so the locked Jacobian has rank 5 of 6 and 4 modal dof remain."""
    asm, cb, q0, tau0, _ = zero_g
    lm = lin.linearize(asm, q0, tau0, locked=ARMS)
    assert lm.rank == 5
    assert lm.singular_values[-1] < 1e-12 * lm.singular_values[0]
    assert lm.n == 4
    f = lm.frequencies_hz
    fa = analytic_cc_hz()
    assert np.max(np.abs(f / fa - 1.0)) < LOCKED_FREQ_REL
    # inside the assembly the locked beam is exactly the FEM fixed-interface problem
    assert np.max(np.abs(f / cb.fixed_interface_frequencies_hz - 1.0)) < FEM_ROUNDOFF
    # the mode shapes live on the beam only (arms locked) and are mass-normalised
    S = lm.mode_shapes
    assert np.max(np.abs(S[:6])) == 0.0
    M = planar.mass_matrix(asm, q0)
    assert np.allclose(S.T @ M @ S, np.eye(4), atol=1e-10)


def test_free_arms_add_rigid_modes_and_lower_frequencies(zero_g) -> None:
    """Arms passive: rank 6 (the arms' columns make the weld rows independent), 3 zero
    frequencies (free drift of the unloaded chain in zero gravity), and by Rayleigh's
    interlacing theorem (the locked system is the free one with 5 more constraints)
    lambda_k(free) <= lambda_k(locked) <= lambda_{k+5}(free)."""
    asm, _, q0, tau0, _ = zero_g
    lf = lin.linearize(asm, q0, tau0)
    ll = lin.linearize(asm, q0, tau0, locked=ARMS)
    assert lf.rank == 6 and lf.n == asm.nv - 6
    w2f, w2l = lf.omega2, ll.omega2
    assert np.max(np.abs(w2f[:3])) < FEM_ROUNDOFF * w2f[3]
    assert w2f[3] > 1e3
    r = lf.n - ll.n
    assert r == 5
    for k in range(ll.n):
        assert w2f[k] <= w2l[k] * (1 + FEM_ROUNDOFF)
        if k + r < lf.n:
            assert w2l[k] <= w2f[k + r] * (1 + FEM_ROUNDOFF)
    assert lf.frequencies_hz[3] < 0.5 * ll.frequencies_hz[0]  # arm inertia participates


def test_gravity_equilibrium_and_inextensible_chord_row() -> None:
    """Gravity: Newton equilibrium at the rigid-beam holding torques (the beam sags, the
    grips are moment-free, lam_M ~ 0). Locked at that state, the axial weld rows are no longer
    exactly dependent (relative singular value ~3e-4: the foreshortening of the sagged
    inextensible beam); kept (default rank_tol) the chord-length row suppresses one symmetric
    mode, dropped (rank_tol = 1e-3) the analytic frequencies come back."""
    asm, _, q0, tau0, _ = s0_assembly(9.81)
    with pytest.raises(NonPhysicalError):
        lin.linearize(asm, q0, tau0)  # the straight beam is not an equilibrium under gravity
    q, lam = lin.equilibrium(asm, q0, tau0)
    a, _ = planar.constrained_dynamics(asm, q, np.zeros(asm.nv), tau0)
    assert np.max(np.abs(a)) < 1e-6
    assert -(lam[1] + lam[4]) == pytest.approx(props().rhoA * L * 9.81, rel=1e-9)
    keep = lin.linearize(asm, q, tau0, lam, locked=ARMS)
    drop = lin.linearize(asm, q, tau0, lam, locked=ARMS, rank_tol=1e-3)
    ratio = keep.singular_values[-1] / keep.singular_values[0]
    assert 1e-5 < ratio < 1e-3
    assert keep.rank == 6 and keep.n == 3
    assert drop.rank == 5 and drop.n == 4
    assert np.max(np.abs(drop.frequencies_hz / analytic_cc_hz() - 1.0)) < LOCKED_FREQ_REL
    # passive arms at constant torques are unstable in gravity (three rigid directions)
    free = lin.linearize(asm, q, tau0, lam)
    assert np.all(free.omega2[:3] < 0.0) and free.omega2[3] > 0.0


def test_rigid_beam_stiffness_matches_object_space_model() -> None:
    """Independent check of K_r including the constraint-curvature term A^T lam0: the rigid-beam
    assembly (arms passive at the rigid statics torques, gravity) against the object-space
    model, K_X = d/dX (G_cr(X) - U_cr(q(X), tau0)) by central differences, eigenvalues of
    (K_X, M_cr) (coordinate-invariant). Without the lam0 term they differ by 15-30 %."""
    model = s0_model()
    data = model.create_data()
    beam = planar.RigidBody2D("beam", model.mass, model.inertia)
    a1, a2 = model.arms
    asm = Assembly([ArmBody(a1), ArmBody(a2), beam],
                   [Attachment("left", "weld", a1.name, "ee", "beam", (-L / 2, 0.0)),
                    Attachment("right", "weld", a2.name, "ee", "beam", (L / 2, 0.0, np.pi))])
    q = osm.joint_configuration(model, data, X0)
    Mcr, _, G = osm.terms(model, data, X0, np.zeros(3), q)
    tau = osm.distribute(model, data, q, np.zeros(6), G)
    lm = lin.linearize(asm, np.concatenate([q, X0]), np.concatenate([tau, np.zeros(3)]))

    def static(X: np.ndarray) -> np.ndarray:
        qq = osm.joint_configuration(model, data, X)
        return (osm.terms(model, data, X, np.zeros(3), qq)[2]
                - osm.generalized_force(model, data, qq, tau))

    h = 1e-6
    K = np.column_stack([(static(X0 + h * e) - static(X0 - h * e)) / (2 * h) for e in np.eye(3)])
    w2 = np.linalg.eigvals(np.linalg.solve(Mcr, K)).real
    assert lm.n == 3
    assert np.max(np.abs(np.sort(w2) / lm.omega2 - 1.0)) < POINT_JACOBIAN_FD


def test_linear_response_matches_nonlinear_simulation() -> None:
    """Gravity equilibrium, arms passive at the holding torques: an initial displacement of
    2e-5 along the first elastic mode (projected onto phi = 0) against RK4 at 2e-5 s (the
    highest mode, ~1.1 kHz, at omega h = 0.15) over 5 periods."""
    asm, _, q0, tau0, _ = s0_assembly(9.81, n_modes=2)
    q, lam = lin.equilibrium(asm, q0, tau0)
    lm = lin.linearize(asm, q, tau0, lam)
    k = 3
    f, shape = lm.frequencies_hz[k], lm.mode_shapes[:, k]
    eps = 2e-5
    qi, vi = planar.project(asm, q + eps * shape, np.zeros(asm.nv))
    system = planar.AssemblySystem(asm, torque=lambda t, qq, vv: tau0)
    traj = integrate(system, np.concatenate([qi, vi, [0.0, 0.0]]),
                     IntegratorSettings(method="rk4", dt=2e-5, duration=5.0 / f, output_dt=1e-4),
                     progress=False)
    t, x, _ = traj.arrays()
    dq = x[:, :asm.nv] - q
    M = planar.mass_matrix(asm, q)
    modal = dq @ M @ shape
    assert np.max(np.abs(modal - eps * np.cos(2 * np.pi * f * t))) < LINEAR_SIM_REL * eps
    lin_dq = lm.free_response(qi - q, t)
    assert np.max(np.abs(dq - lin_dq)) < LINEAR_SIM_FULL_REL * np.max(np.abs(eps * shape))


def test_state_space_and_damping(zero_g) -> None:
    """(A, B, C, D): eigenvalues +-i omega (locked, undamped); with joint damping d the reduced
    damping is N^T diag(d) N on the arm coordinates (beam undamped)."""
    asm, _, q0, tau0, _ = zero_g
    ll = lin.linearize(asm, q0, tau0, locked=ARMS)
    Bq = lin.selector(asm, "beam")
    A, B, C, D = ll.state_space(inputs=Bq)
    assert A.shape == (8, 8) and B.shape == (8, Bq.shape[1]) and C.shape == (asm.nv, 8)
    assert D.shape == (asm.nv, Bq.shape[1])
    ev = np.linalg.eigvals(A)
    w = np.sort(np.abs(ev.imag))[::2] / (2 * np.pi)
    assert np.max(np.abs(w / ll.frequencies_hz - 1.0)) < FEM_ROUNDOFF
    assert np.max(np.abs(ev.real)) < FEM_ROUNDOFF * np.max(np.abs(ev))
    asm_d, _, q0d, tau0d, _ = s0_assembly(0.0, arm_damping=0.3)
    ld = lin.linearize(asm_d, q0d, tau0d)
    dvec = np.zeros(asm_d.nv)
    dvec[:6] = 0.3
    Cexp = ld.N.T @ np.diag(dvec[ld.free]) @ ld.N
    assert np.allclose(ld.C, Cexp, rtol=0, atol=1e-9 * 0.3)
    with pytest.raises(UnknownFrameError):
        lin.linearize(asm, q0, tau0, locked=["s0_arm_3"])
    with pytest.raises(ShapeError):
        ll.state_space(inputs=np.eye(3))


# --------------------------------------------------------------------------------------------
# fast / slow
# --------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def fast():
    asm, cb, q0, _, model = s0_assembly(9.81, n_modes=6)
    return asm, cb, q0, lin.fast_model(asm, "beam", q0)


def _parity(cb) -> np.ndarray:
    """+1 symmetric / -1 antisymmetric fixed-interface mode (about mid-span), from the shapes."""
    s = np.linspace(0.05, 0.2, 7)
    a = cb.shapes(s, "v", 0)[:, 2:]
    b = cb.shapes(L - s, "v", 0)[:, 2:]
    sym = np.max(np.abs(a - b), axis=0) < 1e-9 * np.max(np.abs(a), axis=0)
    anti = np.max(np.abs(a + b), axis=0) < 1e-9 * np.max(np.abs(a), axis=0)
    assert np.all(sym ^ anti)
    return np.where(sym, 1, -1)


def test_fast_model_reachability(fast) -> None:
    """y0dd and S0's F_ff reach only symmetric modes, thetadd only antisymmetric, x0dd none (at
    eta = 0), the end slopes all; F_ff f is a uniform transverse acceleration field, so the
    F1y column is -(y0dd column)/m."""
    asm, cb, q0, fm = fast
    par = _parity(cb)
    assert list(par) == [1, -1, 1, -1, 1, -1]  # ascending clamped-clamped modes alternate
    Bm = fm.B_f[fm.n:]
    names = fm.input_names
    col = {nm: Bm[:, names.index(nm)] for nm in names}
    scale = np.max(np.abs(Bm[:, :5]))
    tiny = 1e-10 * scale
    sym, anti = par == 1, par == -1
    assert np.all(np.abs(col["x0dd"]) < tiny)
    assert np.all(np.abs(col["y0dd"][anti]) < tiny)
    assert np.all(np.abs(col["y0dd"][sym]) > 1e3 * tiny)
    assert np.all(np.abs(col["thetadd"][sym]) < tiny)
    assert np.all(np.abs(col["thetadd"][anti]) > 1e3 * tiny)
    for nm in ("etab1dd", "etab2dd"):
        assert np.all(np.abs(col[nm]) > 1e3 * tiny)
    lscale = np.max(np.abs(Bm[:, 5:]))
    for nm in ("F1y", "F2y"):
        assert np.all(np.abs(col[nm][anti]) < 1e-10 * lscale)
        assert np.all(np.abs(col[nm][sym]) > 1e-3 * lscale)
    for nm in ("F1x", "F2x", "M1", "M2"):  # horizontal beam: no transverse component
        assert np.all(np.abs(col[nm]) < 1e-10 * lscale)
    m = cb.props.rhoA * L
    assert np.allclose(col["F1y"], -col["y0dd"] / m, rtol=1e-12, atol=1e-12 * lscale)


def test_fast_model_eigenvalues_and_statespace(fast) -> None:
    """A_f eigenvalues = +-i omega of the FEM fixed-interface modes; python-control export."""
    control = pytest.importorskip("control")
    _, cb, _, fm = fast
    ev = np.linalg.eigvals(fm.A_f)
    w_fem = 2 * np.pi * cb.fixed_interface_frequencies_hz
    assert np.max(np.abs(ev.real)) < FEM_QUADRATURE * w_fem.max()
    w = np.sort(ev.imag[ev.imag > 0])
    assert np.max(np.abs(w / w_fem - 1.0)) < FEM_QUADRATURE
    f_ratio = fm.frequencies_hz / cb.fixed_interface_frequencies_hz
    assert np.max(np.abs(f_ratio - 1.0)) < FEM_QUADRATURE
    ss = fm.as_statespace()
    assert isinstance(ss, control.StateSpace)
    assert ss.nstates == 2 * fm.n and ss.ninputs == 11 and ss.noutputs == 2
    # static deflection at mid-span under a unit y0dd equals -(sum of modal statics)
    g = control.dcgain(fm.as_statespace("motion"))
    phi_mid = cb.shapes([L / 2], "v", 0)[0, 2:]
    expected = phi_mid @ np.linalg.solve(fm.K_mm, -fm.M_mB[:, 1])
    assert g[1, 1] == pytest.approx(expected, rel=1e-9)
    with pytest.raises(NonPhysicalError):
        fm.as_statespace("torques")


def test_fast_model_static_mid_span_sag_matches_clamped_clamped_formula(fast) -> None:
    """Physics check: gravity enters as the input y0dd - g_y = +g (the beam's weight); with the end
    slopes held (clamped) the modal statics of 6 fixed-interface modes give the mid-span sag
    w L^4 / (384 EI), w = rhoA g (Timoshenko), to the modal truncation (~1e-4)."""
    _, cb, _, fm = fast
    p = cb.props
    sag = -(p.rhoA * 9.81) * L**4 / (384 * p.EIz)
    phi_mid = cb.shapes([L / 2], "v", 0)[0, 2:]
    model_sag = phi_mid @ np.linalg.solve(fm.K_mm, -fm.M_mB[:, 1] * 9.81)
    assert model_sag == pytest.approx(sag, rel=1e-3)


def test_slow_model_is_the_rigid_beam_limit(fast, rng) -> None:
    """S0's slow model is object_space's M_cr Xdd + c_cr + G_cr = U_cr; the flexible assembly
    with the modal accelerations constrained to zero reproduces it (undeformed beam)."""
    asm, cb, _, _ = fast
    model = s0_model(mass=cb.props.rhoA * L)
    data = model.create_data()
    for _ in range(3):
        X = X0 + np.array([0.05, 0.05, 0.2]) * rng.uniform(-1, 1, 3)
        Xd = rng.normal(size=3)
        q = osm.joint_configuration(model, data, X)
        qd = osm.joint_velocity(model, data, q, X, Xd)
        tau = rng.normal(scale=5.0, size=6)
        a, lam = lin.slow_accelerations(asm, "beam", np.concatenate([q, X, np.zeros(cb.n)]),
                                        np.concatenate([qd, Xd, np.zeros(cb.n)]),
                                        np.concatenate([tau, np.zeros(3 + cb.n)]))
        Xdd = osm.accelerations(model, data, q, qd, tau)
        assert np.max(np.abs(a[6:9] - Xdd)) < OBJECT_SPACE_KKT * max(1.0, np.max(np.abs(Xdd)))
        assert np.max(np.abs(a[9:])) < 1e-12
    with pytest.raises(NonPhysicalError):
        lin.fast_model(asm, "s0_arm_1", np.zeros(asm.nv))
    with pytest.raises(UnknownFrameError):
        lin.slow_accelerations(asm, "rod", np.zeros(asm.nv), np.zeros(asm.nv),
                               np.zeros(asm.nv))
