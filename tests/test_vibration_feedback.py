"""Electromechanical models and active damping laws: residue signs, pole/zero
interlacing, reciprocity, DVF (unconditional stability when collocated, non-collocated
critical gain, first-order damping), PPF stability limit, PD vs DVF, IFF, sampled loops and
the controller protocol."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import control as pycontrol
from flexdyn.beam.electromechanical import (
    PiezoBeamModel,
    match_modes,
    max_real_part,
    static_correction,
    zoh,
)
from flexdyn.beam.fem_basis import FEMBasis
from flexdyn.beam.piezo import PZT_5H, Patch, PatchedBeam, collocated_pair
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.control.vibration_feedback import (
    DirectVelocityFeedback,
    IntegralForceFeedback,
    PatchMeasurement,
    PositivePositionFeedback,
    VoltagePD,
    critical_gain,
    first_order_dvf_damping,
    largest_stable_gain,
    residue_sign,
    simulate_sampled,
    solve_lyapunov_margin,
    spectral_radius,
)
from flexdyn.errors import UnsuitableSensorError
from tolerances import (
    DVF_CRITICAL_GAIN_REL,
    DVF_FIRST_ORDER_REL,
    PD_DVF_EQUAL,
    PIEZO_CANCELLATION,
    PIEZO_RECIPROCITY_REL,
    PPF_LIMIT_REL,
    SAMPLED_LIMIT_REL,
)

L, B, H, TP = 0.5, 0.03, 2e-3, 0.5e-3
SPAN = (0.02, 0.12)  # collocated pair near the root [m]
ZETA_S = 0.01  # structural damping ratio of every mode
PROPS = BeamProperties.from_material(L, ALUMINIUM, Section.rect(B, H))


def _collocated(n: int = 10, zeta: float = ZETA_S, elements: int = 50, span=SPAN):
    act, sen = collocated_pair(PZT_5H, *span, TP, B)
    pb = PatchedBeam(PROPS, [act, sen], depth_y=H)
    beam = pb.fem_beam(elements)
    return PiezoBeamModel(FEMBasis(beam, n), pb, damping=zeta), pb, beam


@pytest.fixture(scope="module")
def colloc():
    return _collocated()


def _noncollocated(n: int):
    """Actuator near the root, sensor at [0.3, 0.4] m: residues + - - + + (modes 1-5)."""
    act = Patch(PZT_5H, *SPAN, TP, B, face="+y")
    sen = Patch(PZT_5H, 0.3, 0.4, TP, B, face="-y", poling=-1)
    pb = PatchedBeam(PROPS, [act, sen], depth_y=H)
    return PiezoBeamModel(FEMBasis(pb.fem_beam(50), n), pb, damping=ZETA_S)


# --- open loop --------------------------------------------------------------------------------
@pytest.mark.parametrize("span", [SPAN, (0.02, 0.07)])  # the second: mode 4 cancels
def test_collocated_residues_positive_and_zeros_interlace(span):
    model, pb, beam = _collocated(span=span)
    r = model.residues()
    big = np.abs(r) >= PIEZO_CANCELLATION * np.abs(r).max()
    assert np.all(r[big] > 0)  # the documented sign: positive
    np.testing.assert_array_equal(model.Cm[0], model.Bm[:, 0])  # reciprocal collocated pair
    undamped = PiezoBeamModel(model.basis, pb, damping=0.0)
    for ft in (None, static_correction(pb, beam, undamped)):
        m0 = PiezoBeamModel(model.basis, pb, damping=0.0, feedthrough=ft)
        z = m0.zeros()
        wz = np.sort(np.abs(z.imag[z.imag > 0]))
        w = m0.omega
        # a cancelled mode (|r_k| < 1e-6 max r) brings a zero onto its own pole: drop the pair
        zs = list(wz)
        for wk in w[~big]:
            j = int(np.argmin(np.abs(np.asarray(zs) - wk)))
            assert abs(zs[j] / wk - 1) < 1e-3
            zs.pop(j)
        wp = w[big]
        zs_a = np.asarray(zs)
        assert len(zs_a) == len(wp) - (1 if ft is None else 0)
        # the rest interlace strictly: w_1 < z_1 < w_2 < z_2 < ... (< z_n with the correction)
        assert np.all(wp[: len(zs_a)] < zs_a)
        assert np.all(zs_a[: len(wp) - 1] < wp[1:])


def test_state_space_export_and_frequency_response(colloc):
    model = colloc[0]
    ss = model.state_space(("charge", "tip"))
    assert isinstance(ss, pycontrol.StateSpace) and ss.noutputs == 2
    w = np.array([10.0, 300.0, 2000.0])
    G = model.frequency_response(w)
    r = model.residues()
    s = 1j * w[:, None]
    ref = np.sum(r / (s**2 + 2 * ZETA_S * model.omega * s + model.omega**2), axis=1)
    np.testing.assert_allclose(G, ref, rtol=1e-10)
    assert model.dc_gain() == pytest.approx(np.sum(r / model.omega**2), rel=1e-12)


def test_reciprocity_two_patches_at_different_places():
    p1 = Patch(PZT_5H, *SPAN, TP, B, face="+y")
    p2 = Patch(PZT_5H, 0.3, 0.35, TP, B, face="+y")
    pb = PatchedBeam(PROPS, [p1, p2], depth_y=H)
    basis = FEMBasis(pb.fem_beam(50), 10)
    w = np.logspace(1, 4, 7)
    g12 = PiezoBeamModel(basis, pb, actuators=(1,), sensors=(0,), damping=ZETA_S)
    g21 = PiezoBeamModel(basis, pb, actuators=(0,), sensors=(1,), damping=ZETA_S)
    a, b = g12.frequency_response(w), g21.frequency_response(w)
    assert np.max(np.abs(a - b)) <= PIEZO_RECIPROCITY_REL * np.max(np.abs(a))


# --- DVF ------------------------------------------------------------------------------------
def test_collocated_dvf_stable_for_every_gain(colloc):
    model = colloc[0]
    s = residue_sign(model)
    assert s == 1.0
    g1 = 2 * 1e-3 * model.omega[0] / model.residues()[0]
    growth = [max_real_part(DirectVelocityFeedback(g, s).closed_loop(model))
              for g in g1 * np.logspace(-3, 9, 25)]
    assert max(growth) < 0.0
    # the argument: V = -g i adds the damping g b b^T (b = c, collocated), PSD for g >= 0,
    # so the energy rate -z'^T (D + g b b^T) z' <= 0; and i / V = s G(s) is positive real
    b = model.Bm[:, 0]
    Dcl = model.Dm + 1e6 * np.outer(b, model.Cm[0])
    assert np.min(np.linalg.eigvalsh(0.5 * (Dcl + Dcl.T))) >= -1e-12 * np.abs(Dcl).max()
    w = np.logspace(0, 5, 400)
    Gi = model.frequency_response(w, output="current")
    assert np.min(Gi.real) >= -1e-12 * np.max(np.abs(Gi))
    # and a Lyapunov certificate at one large gain
    assert solve_lyapunov_margin(DirectVelocityFeedback(1e4 * g1).closed_loop(model)) > 0


def test_dvf_first_order_damping_formula():
    model = _collocated(zeta=0.0)[0]
    r = model.residues()
    g = 2 * 1e-3 * model.omega[0] / r[0]  # the formula gives 1e-3 on mode 1
    law = DirectVelocityFeedback.for_model(model, g)
    zeta, _ = law.modal_damping(model)
    zf = first_order_dvf_damping(model, g)
    assert zf[0] == pytest.approx(1e-3, rel=1e-12)
    np.testing.assert_allclose(zeta[:3], zf[:3], rtol=DVF_FIRST_ORDER_REL)


@pytest.mark.parametrize("n", [5, 10])
def test_noncollocated_dvf_critical_gain(n):
    model = _noncollocated(n)
    r = model.residues()
    s = np.sign(r[0])  # DVF signed for mode 1
    wrong = [k for k in range(n) if np.sign(r[k]) != s]
    assert wrong and wrong[0] < 5  # the residues change sign within five modes
    pred = 2 * ZETA_S * model.omega[wrong] / np.abs(r[wrong])
    k = wrong[int(np.argmin(pred))]  # the wrong-sign mode with the smallest margin
    if n == 5:
        assert k == wrong[0]  # five modes: the first mode of the wrong sign goes first
    g_pred = float(pred.min())
    g_crit = critical_gain(model, lambda g: DirectVelocityFeedback(g, s), g_pred / 100,
                           g_pred * 100)
    assert abs(g_crit / g_pred - 1) < DVF_CRITICAL_GAIN_REL
    _, zeta, _ = match_modes(model, DirectVelocityFeedback(1.01 * g_crit, s).closed_loop(model))
    assert int(np.argmin(zeta)) == k and zeta[k] < 0  # that mode, by MAC


# --- PPF, PD, IFF ----------------------------------------------------------------------------
def test_ppf_stable_iff_static_loop_gain_below_one(colloc):
    model = colloc[0]
    limit = PositivePositionFeedback.stability_limit(model)
    assert limit == pytest.approx(1 / model.dc_gain(), rel=1e-14)

    def law(g):
        return PositivePositionFeedback(g, omega_f=model.omega[0], zeta_f=0.3)

    gains = limit * np.logspace(-2, 1, 31)
    stable = np.array([max_real_part(law(g).closed_loop(model)) < 0 for g in gains])
    assert stable[gains < limit].all() and not stable[gains > limit].any()
    g_sweep = critical_gain(model, law, gains[stable].max(), gains[~stable].min())
    assert abs(g_sweep / limit - 1) < PPF_LIMIT_REL
    # the filter damps mode 1 at a moderate gain
    zeta, _ = law(0.5 * limit).modal_damping(model)
    assert zeta[0] > 2 * ZETA_S


def test_pd_derivative_part_is_dvf(colloc):
    model = colloc[0]
    Cp = model.capacitance[0]
    kv = 3e-2 * Cp * model.omega[0] / model.residues()[0]
    pd = VoltagePD(0.0, kv, Cp)
    dvf = pd.derivative_part()
    assert dvf.gain[0] == pytest.approx(kv / Cp, rel=1e-15)
    a = np.sort_complex(np.linalg.eigvals(pd.closed_loop(model)))
    b = np.sort_complex(np.linalg.eigvals(DirectVelocityFeedback(kv / Cp).closed_loop(model)))
    assert np.max(np.abs(a - b) / np.abs(b)) < PD_DVF_EQUAL
    # with K_p > 0 the voltage law stiffens (PD on a collocated pair): still stable
    assert max_real_part(VoltagePD(1.0, kv, Cp).closed_loop(model)) < 0
    out = VoltagePD(2.0, kv, Cp)(0.0, PatchMeasurement(np.array([1e-9]), np.array([1e-6])))
    assert out[0] == pytest.approx(-(2.0 * 1e-9 + kv * 1e-6) / Cp)


def test_iff_refused_on_patches_and_stable_on_an_active_strut(colloc):
    with pytest.raises(UnsuitableSensorError):
        IntegralForceFeedback(1.0, sensor="patch")
    with pytest.raises(UnsuitableSensorError):
        IntegralForceFeedback(1.0, sensor=colloc[0])
    with pytest.raises(UnsuitableSensorError):
        IntegralForceFeedback(1.0, sensor="force").closed_loop(colloc[0])
    # two masses on springs, an active strut (stiffness ka, extension u) between them; the
    # measured compression y = ka (u - (x2 - x1)) has its zeros below its poles
    m1, m2, k1, k2, ka = 1.0, 0.5, 1e4, 8e3, 2e4
    M = np.diag([m1, m2])
    K = np.array([[k1 + ka, -ka], [-ka, ka + k2]])
    F = np.array([[-ka], [ka]])  # u pushes the masses apart
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), np.zeros((2, 2))]])
    Bu = np.vstack([np.zeros((2, 1)), np.linalg.solve(M, F)])
    C = np.array([[ka, -ka, 0.0, 0.0]])
    D = np.array([[ka]])
    for g in np.logspace(-3, 3, 13):
        iff = IntegralForceFeedback(g, sensor="force")
        lam = np.linalg.eigvals(iff.closed_loop_plant(A, Bu, C, D))
        assert lam.real.max() < 0.0


# --- sampled loop and the controller protocol ------------------------------------------------
def test_sampled_dvf_largest_stable_gain(colloc):
    model = colloc[0]
    g1 = 2 * 1e-3 * model.omega[0] / model.residues()[0]
    limits = []
    for dt in (2e-4, 1e-4):
        g = largest_stable_gain(model, lambda g: DirectVelocityFeedback(g), dt, g1 * 1e6)
        assert g < g1 * 1e6  # finite, where the continuous loop is stable for every gain
        rho_in = spectral_radius(DirectVelocityFeedback(g * (1 - SAMPLED_LIMIT_REL))
                                 .sampled_closed_loop(model, dt))
        rho_out = spectral_radius(DirectVelocityFeedback(g * (1 + SAMPLED_LIMIT_REL))
                                  .sampled_closed_loop(model, dt))
        assert rho_in < 1.0 < rho_out
        limits.append(g)
    assert limits[1] > limits[0]  # a faster loop tolerates more gain


def test_controller_call_reproduces_the_sampled_loop(colloc):
    model = colloc[0]
    dt = 1e-4
    law = PositivePositionFeedback(0.5 * PositivePositionFeedback.stability_limit(model),
                                   omega_f=model.omega[0], zeta_f=0.3, voltage_limit=1e6)
    Phi, Gam = zoh(model.A, model.B, dt)
    Cq, _ = model.output("charge")
    Ci, _ = model.output("current")
    rng = np.random.default_rng(3)
    x = rng.standard_normal(2 * model.n) * 1e-6
    xs = [x]
    for k in range(50):
        u = law(k * dt, PatchMeasurement(Cq @ x, Ci @ x))
        x = Phi @ x + Gam @ u
        xs.append(x)
    T = law.sampled_closed_loop(model, dt)
    z = np.concatenate([xs[0], np.zeros(2)])
    for _ in range(50):
        z = T @ z
    np.testing.assert_allclose(xs[-1], z[: 2 * model.n], rtol=1e-9,
                               atol=1e-9 * np.abs(xs[-1]).max())
    dvf = DirectVelocityFeedback(2.0, voltage_limit=100.0)
    assert dvf(0.0, PatchMeasurement(np.zeros(1), np.array([10.0])))[0] == -20.0
    assert dvf(0.0, PatchMeasurement(np.zeros(1), np.array([1e3])))[0] == -100.0


def test_time_response_dvf_shortens_settling_and_saturates(colloc):
    model = colloc[0]
    x0 = np.zeros(2 * model.n)
    x0[0] = 1e-3  # mode 1 displaced: tip ~ 7 mm
    dt, T = 1e-4, 2.0  # 10 kHz: sampled DVF on ten modes allows ~2 % added on mode 1
    free = simulate_sampled(model, None, x0, dt, T)
    # the open loop is the exact solution expm(A t) x0 (independent: scipy's expm at t = T)
    ref = scipy.linalg.expm(model.A * T) @ x0
    assert np.abs(free.tip).max() > 5e-3
    np.testing.assert_allclose(free.x[-1], ref, rtol=1e-8, atol=1e-10 * np.abs(x0).max())
    g = 2 * 0.015 * model.omega[0] / model.residues()[0]  # ~1.5 % added on mode 1
    assert g < largest_stable_gain(model, lambda g: DirectVelocityFeedback(g), dt, 1e3 * g)
    run = simulate_sampled(model, DirectVelocityFeedback(g, voltage_limit=20.0), x0, dt, T)
    assert np.abs(run.u).max() == 20.0  # saturated at the start (30 V unsaturated)

    # envelope over the last 0.2 s against the open loop's: exp(-0.015 omega_1 1.9) ~ 0.26
    tail = run.t > T - 0.2
    ratio = np.abs(run.tip[tail]).max() / np.abs(free.tip[tail]).max()
    assert ratio < 0.4
