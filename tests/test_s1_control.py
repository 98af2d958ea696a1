"""S1 controllers (control/dynamic_surface.py):
dynamic surface control on a rigid two-link arm tracking the
chaotic reference, its tau1 -> 0 limit (computed torque), backstepping on linear fast plants
(closed-form error dynamics), the composite on a two-link arm with linearly coupled elastic
coordinates (singular-perturbation limit of the closed-loop eigenvalues, time response), the
sampled fast LQR (gain against python-control's dlqr, zero on the slow manifold)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import cumulative_trapezoid, solve_ivp

from flexdyn.control.chaotic import JerkReference
from flexdyn.control.dynamic_surface import (
    BacksteppingFast,
    DynamicSurfaceControl,
    FastLQR,
    FlexibleMeasurement,
    JointComputedTorque,
    JointMeasurement,
    JointPD,
    SingularPerturbationComposite,
    SingularPerturbationModel,
    fast_lqr_gain,
    fast_model,
    inverse_blocks,
    perturbation_parameter,
    quasi_static_deflection,
    slow_inertia,
)
from flexdyn.errors import NonPhysicalError, ShapeError
from tolerances import (
    BACKSTEP_CLOSED_FORM,
    DSC_FILTER_RK4,
    DSC_SURFACE_ODE,
    FAST_LQR_DLQR_REL,
    NLE_IDENTITY,
    S0_CTC_CLOSED_FORM,
    SP_EIG_SQRT_EPS_RATIO,
    TAU1_LINEAR_RATIO,
)

# ---------------------------------------------------------------------------------------------
# test models: planar 2R arm (uniform links, tip payload, hub inertias; S1 Table 4 masses and
# lengths) in S1 form, optionally with m elastic coordinates coupled through constant inertia
# ---------------------------------------------------------------------------------------------
L1 = L2 = 0.201
M1, M2, MP = 0.15268, 0.0535, 0.145
JH1, JH2 = 0.002035, 0.0007204
MRF = np.array([[0.003, 0.001], [0.0, 0.0015]])
MFF = np.diag([0.004, 0.0025])
K1, K2, TAU1, K1B, K2B = 10.0, 7.0, 0.02, 10.0, 5.0  # S1 gains; tau1 the documented choice
NONE = np.zeros(0)


class TwoLink:
    """B = [[M(theta), Mrf], [Mrf^T, Mff]] with the closed-form 2R inertia
    M = [[a + 2 b c2, c + b c2], [c + b c2, c]]; H = [C(theta, thetad) thetad; 0]
    (Spong et al. 2006, sec. 7.4); K, D on the elastic rows, Dr on the joints."""

    def __init__(self, K=None, D=None, Mrf=None, Mff=None, Dr=(0.02, 0.01), coriolis=True):
        I1, I2 = M1 * L1 ** 2 / 12, M2 * L2 ** 2 / 12
        self.a = (JH1 + I1 + M1 * (L1 / 2) ** 2 + JH2 + I2 + M2 * (L1 ** 2 + (L2 / 2) ** 2)
                  + MP * (L1 ** 2 + L2 ** 2))
        self.b = (M2 * L1 * L2 / 2 + MP * L1 * L2) if coriolis else 0.0
        self.c = JH2 + I2 + M2 * (L2 / 2) ** 2 + MP * L2 ** 2
        self.K = np.zeros((0, 0)) if K is None else np.asarray(K, float)
        self.m, self.n = self.K.shape[0], 2
        self.D = np.zeros((self.m, self.m)) if D is None else np.asarray(D, float)
        self.Dr = np.diag(Dr)
        self._B = np.zeros((2 + self.m, 2 + self.m))
        if self.m:
            self._B[:2, 2:], self._B[2:, :2], self._B[2:, 2:] = Mrf, Mrf.T, Mff

    def B(self, theta, delta):
        c2 = np.cos(theta[1])
        B = self._B.copy()
        B[0, 0] = self.a + 2 * self.b * c2
        B[0, 1] = B[1, 0] = self.c + self.b * c2
        B[1, 1] = self.c
        return B

    def H(self, theta, thetad, delta, deltad):
        s2 = np.sin(theta[1])
        h = np.zeros(2 + self.m)
        h[0] = -self.b * s2 * (2 * thetad[0] * thetad[1] + thetad[1] ** 2)
        h[1] = self.b * s2 * thetad[0] ** 2
        return h

    def accel(self, theta, thetad, delta, deltad, tau):
        rhs = np.concatenate((tau, np.zeros(self.m))) - self.H(theta, thetad, delta, deltad)
        rhs[:2] -= self.Dr @ thetad
        rhs[2:] -= self.K @ delta + self.D @ deltad
        return np.linalg.solve(self.B(theta, delta), rhs)


def flex(kscale: float, coriolis: bool = True) -> TwoLink:
    """Two elastic coordinates, K = kscale diag(1, 0.5), small fixed damping."""
    return TwoLink(K=kscale * np.diag([1.0, 0.5]), D=1e-3 * np.diag([1.0, 0.5]), Mrf=MRF,
                   Mff=MFF, coriolis=coriolis)


@pytest.fixture(scope="module")
def ref() -> JerkReference:
    return JerkReference(t_end=20.0)


def _rk4(f, x, h, n, t0=0.0):
    for i in range(n):
        t = t0 + i * h
        k1 = f(t, x)
        k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
        k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
        k4 = f(t + h, x + h * k3)
        x = x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        yield t + h, x


def _run_dsc(rig, ref, tau1, T, rtol=1e-10):
    """Rigid arm + DSC with the filter state integrated with the plant (pure law)."""
    dsc = DynamicSurfaceControl(rig, ref, K1, K2, tau1)
    th0 = np.array([0.1, 0.1])
    x0 = np.concatenate((th0, [0.0, 0.0], dsc.filter_initial(0.0, th0)))

    def f(t, x):
        tau, x2dd = dsc.law(t, x[:2], x[2:4], x[4:])
        return np.concatenate((x[2:4], rig.accel(x[:2], x[2:4], NONE, NONE, tau), x2dd))

    return solve_ivp(f, (0.0, T), x0, method="DOP853", rtol=rtol, atol=rtol * 1e-2,
                     dense_output=True)


# ---------------------------------------------------------------------------------------------
# model terms
# ---------------------------------------------------------------------------------------------
def test_model_terms_identities(rng):
    mod = flex(100.0)
    assert isinstance(mod, SingularPerturbationModel)
    for _ in range(5):
        th, thd = rng.uniform(-np.pi, np.pi, 2), rng.standard_normal(2)
        bl = inverse_blocks(mod, th)
        literal = np.linalg.inv(bl.B11 - bl.B12 @ np.linalg.solve(bl.B22, bl.B21))
        Br = slow_inertia(mod, th)
        assert np.max(np.abs(Br - literal)) < NLE_IDENTITY * np.max(np.abs(Br))
        # the source's form of the manifold: K delta_bar = B22^-1 B21 (tau - Hr - Dr thd) - Hf
        tau = rng.standard_normal(2) * 0.1
        H0 = mod.H(th, thd, np.zeros(2), np.zeros(2))
        literal_dbar = np.linalg.solve(mod.K, np.linalg.solve(bl.B22, bl.B21 @ (
            tau - H0[:2] - mod.Dr @ thd)) - H0[2:])
        dbar = quasi_static_deflection(mod, th, thd, tau)
        assert np.allclose(dbar, literal_dbar, rtol=1e-10, atol=0)
        # at the quasi-static deflection (deltad = 0) the elastic accelerations vanish: the
        # eps = 0 rows hold exactly for this model (B independent of delta, Hf = 0)
        acc = mod.accel(th, thd, dbar, np.zeros(2), tau)
        assert np.max(np.abs(acc[2:])) < NLE_IDENTITY * np.max(np.abs(acc[:2]))
        # and the joints then accelerate as the slow model says
        hr = mod.H(th, thd, np.zeros(2), np.zeros(2))[:2] + mod.Dr @ thd
        assert np.allclose(acc[:2], np.linalg.solve(Br, tau - hr), rtol=1e-10, atol=0)
        # fast model: A_f eigenvalues = +-i sqrt(eps) x the free arm's elastic frequencies
        fm = fast_model(mod, th)
        w_free = np.sqrt(np.sort(np.linalg.eigvals(bl.B22 @ mod.K).real))
        w_fast = np.sort(np.abs(np.linalg.eigvals(fm.A_f).imag))[::2]
        assert np.allclose(w_fast, np.sqrt(fm.eps) * w_free, rtol=1e-10)
        assert fm.B_f.shape == (4, 2) and np.all(fm.B_f[:2] == 0)
    assert perturbation_parameter(mod) == pytest.approx(1.0 / 50.0, rel=1e-14)


# ---------------------------------------------------------------------------------------------
# dynamic surface control on the rigid arm
# ---------------------------------------------------------------------------------------------
def test_dsc_tracks_chaotic_reference_with_derived_surface_dynamics(ref):
    rig = TwoLink()
    T = 6.0
    sol = _run_dsc(rig, ref, TAU1, T)
    t = np.linspace(0.0, T, 6001)
    X, R = sol.sol(t), ref.evaluate(t)
    S1 = X[:2] - R[0]
    S2 = X[2:4] - X[4:]
    xbar = R[1] - K1 * S1
    y = X[4:] - xbar
    # S2' = -k2 S2 exactly on the slow (= rigid) model
    assert np.max(np.abs(S2 - S2[:, :1] * np.exp(-K2 * t))) < S0_CTC_CLOSED_FORM
    # S1' = -k1 S1 + S2 + y: variation of constants with the recorded S2, y
    g = S2 + y
    conv = np.exp(-K1 * t) * (S1[:, :1] + cumulative_trapezoid(np.exp(K1 * t) * g, t, initial=0))
    assert np.max(np.abs(conv - S1)) < DSC_SURFACE_ODE
    # filter error bound |y| <= tau1 sup |x2_bar'| (y' = -y/tau1 - x2_bar', y(0) = 0)
    xbar_dot = R[2] - K1 * (X[2:4] - R[1])
    assert np.all(np.abs(y).max(axis=1) <= TAU1 * np.abs(xbar_dot).max(axis=1))
    # ultimate bound: for t >= 3 s, |S1| <= e^{-2 k1} |S1(1)| + sup_{t>=1} |S2 + y| / k1
    i1, late = np.searchsorted(t, 1.0), t >= 3.0
    bound = (np.exp(-2 * K1) * np.abs(S1[:, i1]) + np.abs(g[:, t >= 1.0]).max(axis=1) / K1)
    late_err = np.abs(S1[:, late]).max(axis=1)
    assert np.all(late_err <= bound)
    # the errors converge from 0.1 rad to the O(tau1) residual set (measured 4.9e-3 rad)
    assert np.all(late_err < 0.1 * np.abs(S1[:, 0]))


def test_dsc_tends_to_computed_torque_as_tau1_vanishes(ref):
    """tau1 -> 0: DSC -> backstepping = CTC with Kp = k1 k2, Kv = k1 + k2; the difference is
    O(tau1) (halving tau1 halves it)."""
    rig = TwoLink()
    T = 4.0
    ctc = JointComputedTorque(rig, ref, K1 * K2, K1 + K2)

    def f(t, x):
        tau = ctc(t, JointMeasurement(x[:2], x[2:]))
        return np.concatenate((x[2:], rig.accel(x[:2], x[2:], NONE, NONE, tau)))

    sc = solve_ivp(f, (0.0, T), np.array([0.1, 0.1, 0.0, 0.0]), method="DOP853", rtol=1e-10,
                   atol=1e-12, dense_output=True)
    t = np.linspace(0.0, T, 4001)
    Xc = sc.sol(t)
    e = ref.evaluate(t)[0] - Xc[:2]
    e0 = -0.1  # e'' + (k1 + k2) e' + k1 k2 e = 0, e(0) = -0.1, e'(0) = 0: roots -k1, -k2
    closed = (K2 * e0 * np.exp(-K1 * t) - K1 * e0 * np.exp(-K2 * t)) / (K2 - K1)
    assert np.max(np.abs(e - closed)) < S0_CTC_CLOSED_FORM
    diffs = []
    for tau1 in (0.02, 0.01, 0.005):
        Xd = _run_dsc(rig, ref, tau1, T, rtol=1e-9).sol(t)
        diffs.append(np.max(np.abs(Xd[:2] - Xc[:2])))
    ratios = np.array(diffs[:-1]) / np.array(diffs[1:])
    lo, hi = TAU1_LINEAR_RATIO
    assert np.all((ratios > lo) & (ratios < hi)), (diffs, ratios)
    assert diffs[-1] < 2e-3  # measured 1.2e-3 rad at tau1 = 5 ms


def test_dsc_stateful_filter_matches_augmented_integration(ref):
    """The controller's own filter stepping (exact under a first-order hold between call times)
    inside a fixed-step RK4 at 1 ms reproduces the filter integrated with the plant."""
    rig = TwoLink()
    T, h = 2.0, 1e-3
    exact = _run_dsc(rig, ref, TAU1, T)
    dsc = DynamicSurfaceControl(rig, ref, K1, K2, TAU1)

    def f(t, x):
        tau = dsc(t, JointMeasurement(x[:2], x[2:]))
        return np.concatenate((x[2:], rig.accel(x[:2], x[2:], NONE, NONE, tau)))

    err = 0.0
    for t, x in _rk4(f, np.array([0.1, 0.1, 0.0, 0.0]), h, int(round(T / h))):
        err = max(err, float(np.max(np.abs(x[:2] - exact.sol(t)[:2]))))
    assert err < DSC_FILTER_RK4
    # calls before the committed time are refused; reset() restarts
    with pytest.raises(NonPhysicalError, match="expected call times"):
        dsc(0.5, JointMeasurement(np.zeros(2), np.zeros(2)))
    dsc.reset()
    dsc(0.5, JointMeasurement(np.zeros(2), np.zeros(2)))
    S1, S2, x2d, x2dd, xbar = dsc.last
    assert np.array_equal(x2d, xbar) and np.all(x2dd == 0.0)  # x2d(t0) = x2_bar(t0)


# ---------------------------------------------------------------------------------------------
# backstepping on linear fast plants
# ---------------------------------------------------------------------------------------------
class _Dummy:
    """Minimal SingularPerturbationModel to host the fast law's gains (its K sets eps only)."""

    def __init__(self, n, m):
        self.n, self.m = n, m
        self.K, self.D, self.Dr = np.eye(m), np.zeros((m, m)), np.zeros((n, n))

    def B(self, theta, delta):  # pragma: no cover - not used by law()
        return np.eye(self.n + self.m)

    def H(self, theta, thetad, delta, deltad):  # pragma: no cover
        return np.zeros(self.n + self.m)


@pytest.mark.parametrize("cross_term", [False, True])
def test_backstepping_square_plant_closed_form(rng, cross_term):
    """z1' = z2, z2' = -A z1 + B u (A, B known, B invertible), z_d(s) = a sin(w s):
    e' = E e with E = [[-k1b, I], [0 | -I, -k2b]] exactly."""
    m = 3
    A = rng.standard_normal((m, m))
    A = A @ A.T + m * np.eye(m)
    Bm = rng.standard_normal((m, m)) + 2.0 * np.eye(m)
    k1b, k2b = np.array([10.0, 6.0, 8.0]), np.array([5.0, 4.0, 7.0])
    bs = BacksteppingFast(_Dummy(m, m), k1b, k2b, cross_term=cross_term)
    amp, w = rng.uniform(0.5, 1.0, m), rng.uniform(1.0, 3.0, m)

    def zd(s):
        return amp * np.sin(w * s), amp * w * np.cos(w * s), -amp * w * w * np.sin(w * s)

    def f(s, x):
        u = bs.law(x[:m], x[m:], A, Bm, zd(s))
        return np.concatenate((x[m:], -A @ x[:m] + Bm @ u))

    x0 = rng.standard_normal(2 * m)
    S = 2.0
    sol = solve_ivp(f, (0.0, S), x0, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)

    def errors(s, x):
        z_d, z_dd, _ = zd(s)
        e1 = z_d - x[:m]
        return np.concatenate((e1, z_dd + k1b * e1 - x[m:]))

    E = np.block([[-np.diag(k1b), np.eye(m)],
                  [-np.eye(m) if cross_term else np.zeros((m, m)), -np.diag(k2b)]])
    e0 = errors(0.0, x0)
    scale = np.max(np.abs(e0))
    for s in np.linspace(0.1, S, 20):
        pred = scipy.linalg.expm(E * s) @ e0
        assert np.max(np.abs(errors(s, sol.sol(s)) - pred)) < BACKSTEP_CLOSED_FORM * scale
    # driven to zero: slowest designed rate 4 -> |e(2)| ~ (1 + 2 |E|) e^{-8} |e(0)| ~ 1e-3
    assert np.max(np.abs(errors(S, sol.sol(S)))) < 2e-3 * scale


def test_backstepping_underactuated_projection(rng):
    """m = 4 deflections, n = 2 torques (S1's case): the least-squares law assigns exactly the
    projection P e2 (P = B B^+), d(P e2)/ds = -k2b P e2 for a scalar k2b."""
    m, n, k1b, k2b = 4, 2, 10.0, 5.0
    A = rng.standard_normal((m, m))
    A = A @ A.T + np.eye(m)
    Bm = rng.standard_normal((m, n))
    P = Bm @ np.linalg.pinv(Bm)
    bs = BacksteppingFast(_Dummy(n, m), k1b, k2b)

    def f(s, x):
        return np.concatenate((x[m:], -A @ x[:m] + Bm @ bs.law(x[:m], x[m:], A, Bm)))

    x0 = rng.standard_normal(2 * m)
    sol = solve_ivp(f, (0.0, 1.0), x0, method="DOP853", rtol=1e-11, atol=1e-13, dense_output=True)
    e2 = lambda x: -k1b * x[:m] - x[m:]  # noqa: E731 (z_d = 0: e1 = -z1, v_d = k1b e1)
    Pe0 = P @ e2(x0)
    for s in np.linspace(0.05, 1.0, 20):
        got = P @ e2(sol.sol(s))
        assert np.max(np.abs(got - Pe0 * np.exp(-k2b * s))) < BACKSTEP_CLOSED_FORM * np.max(
            np.abs(Pe0))
    # while the complement is not assigned (it is governed by the plant): not exponential
    Q = np.eye(m) - P
    s = 1.0
    assert np.max(np.abs(Q @ e2(sol.sol(s)) - Q @ e2(x0) * np.exp(-k2b * s))) > 1e-3


# ---------------------------------------------------------------------------------------------
# composite
# ---------------------------------------------------------------------------------------------
def _slow_design_eigs() -> np.ndarray:
    """Closed loop of the slow design per joint, state (S1, S2, y), zero reference:
    S1' = -k1 S1 + S2 + y, S2' = -k2 S2, y' = -y/tau1 - x2_bar', x2_bar' = -k1 S1'."""
    A = np.array([[-K1, 1.0, 1.0], [0.0, -K2, 0.0], [-K1 ** 2, K1, K1 - 1.0 / TAU1]])
    return np.linalg.eigvals(A)


def test_composite_singular_perturbation_limit():
    """Linear model (constant inertia, no velocity terms), zero reference: the full closed-loop
    eigenvalues tend to the slow design's (x2 joints) and the fast design's -k1b, -k2b (per
    elastic coordinate, divided by sqrt(eps)) with O(sqrt(eps)) corrections (Kokotovic et al.
    1986, ch. 7)."""
    zero = lambda t: (0.0, 0.0, 0.0)  # noqa: E731
    slow_pred = np.sort_complex(np.repeat(_slow_design_eigs(), 2))
    fast_pred = np.sort(np.repeat([-K1B, -K2B], 2))
    errs = []
    for ks in (1e4, 1e6, 1e8):
        mod = flex(ks, coriolis=False)
        comp = SingularPerturbationComposite(DynamicSurfaceControl(mod, zero, K1, K2, TAU1),
                           BacksteppingFast(mod, K1B, K2B))

        def f(x, mod=mod, comp=comp):
            m = FlexibleMeasurement(x[:2], x[2:4], x[4:6], x[6:8])
            tau, x2dd = comp.law(0.0, m, x[8:])
            a = mod.accel(x[:2], x[2:4], x[4:6], x[6:8], tau)
            return np.concatenate((x[2:4], a[:2], x[6:8], a[2:], x2dd))

        Acl = np.column_stack([f(e) for e in np.eye(10)])  # the map is linear, f(0) = 0
        ev = np.linalg.eigvals(Acl)
        ev = ev[np.argsort(np.abs(ev))]
        eps = perturbation_parameter(mod)
        slow = np.sort_complex(ev[:6])
        fast = np.sort(ev[6:].real) * np.sqrt(eps)
        assert np.max(np.abs(ev[6:].imag)) < 1e-6 * np.max(np.abs(ev))
        errs.append((np.max(np.abs(slow - slow_pred)), np.max(np.abs(fast - fast_pred))))
    errs = np.array(errs)
    ratios = errs[:-1] / errs[1:]
    lo, hi = SP_EIG_SQRT_EPS_RATIO
    assert np.all((ratios > lo) & (ratios < hi)), (errs, ratios)
    assert errs[-1, 0] < 1e-2 * np.max(np.abs(slow_pred))
    assert errs[-1, 1] < 1e-3 * K1B


def test_composite_tracks_and_suppresses_vibration(ref):
    """Nonlinear arm with elastic coordinates (K = 100 diag(1, 0.5): free elastic frequencies
    ~150-220 rad/s), chaotic reference, RK4 at 1 ms with the stateful laws: the composite keeps the
    DSC tracking and removes the elastic oscillation the slow law alone leaves."""
    mod = flex(100.0)
    T, h = 4.0, 1e-3
    laws = {"dsc": DynamicSurfaceControl(mod, ref, K1, K2, TAU1)}
    laws["comp"] = SingularPerturbationComposite(DynamicSurfaceControl(mod, ref, K1, K2, TAU1),
                               BacksteppingFast(mod, K1B, K2B))
    out = {}
    for name, law in laws.items():
        def f(t, x, law=law):
            tau = law(t, FlexibleMeasurement(x[:2], x[2:4], x[4:6], x[6:8]))
            a = mod.accel(x[:2], x[2:4], x[4:6], x[6:8], tau)
            return np.concatenate((x[2:4], a[:2], x[6:8], a[2:]))

        x0 = np.array([0.1, 0.1, 0, 0, 0, 0, 0, 0], float)
        e_late, rate_late = [], []
        for t, x in _rk4(f, x0, h, int(round(T / h))):
            assert np.all(np.isfinite(x))
            if t >= 2.0:
                e_late.append(np.max(np.abs(x[:2] - ref(t)[0])))
                rate_late.append(x[6:8])
        out[name] = (max(e_late), float(np.sqrt(np.mean(np.square(rate_late)))))
    # tracking: both within the DSC residual set O(tau1 sup|x2_bar'| / k1) ~ 5e-3 rad
    assert out["dsc"][0] < 5e-3 and out["comp"][0] < 5e-3, out
    # vibration (elastic rates, late RMS): removed by the fast law (measured ~120x)
    assert out["comp"][1] < 0.05 * out["dsc"][1], out
    tau_s, tau_f = laws["comp"].last
    assert tau_s.shape == tau_f.shape == (2,)


# ---------------------------------------------------------------------------------------------
# fast LQR (Siciliano-Book composite fast law)
# ---------------------------------------------------------------------------------------------
def test_fast_lqr_gain_matches_python_control_dlqr():
    """fast_lqr_gain (Van Loan ZOH, scipy DARE) vs python-control's c2d(zoh) + dlqr on the
    fast model (A_f, B_f) in physical time at a frozen theta, Q = dt blockdiag(K, B22^-1),
    R = dt r I; and the sampled closed loop Ad - Bd G is stable."""
    import control

    mod = flex(100.0)
    dt, r = 1e-3, 0.03
    B0 = mod.B(np.array([0.1, 0.4]), np.zeros(2))
    G = fast_lqr_gain(mod, B0, dt, r)
    bl = inverse_blocks(mod, None, B=B0)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-bl.B22 @ mod.K, -bl.B22 @ mod.D]])
    Bc = np.vstack((np.zeros((2, 2)), bl.B21))
    sysd = control.c2d(control.ss(A, Bc, np.eye(4), np.zeros((4, 2))), dt, "zoh")
    Q = dt * scipy.linalg.block_diag(mod.K, np.linalg.inv(bl.B22))
    Gc, _, _ = control.dlqr(sysd.A, sysd.B, Q, dt * r * np.eye(2))
    assert np.max(np.abs(G - Gc)) <= FAST_LQR_DLQR_REL * np.max(np.abs(Gc))
    assert np.max(np.abs(np.linalg.eigvals(sysd.A - sysd.B @ G))) < 1.0


def test_fast_lqr_vanishes_on_the_slow_manifold(ref):
    """FastLQR acts on the fast variables only: with delta on the quasi-static manifold of the
    slow torque and deltad equal to the rate of the DSC's quasi-static deflection (backward
    difference between two samples), tau_f = 0; off the manifold tau_f = -G zeta exactly. A
    repeated call at the latest time recomputes the same torque; a time before the committed
    one raises."""
    mod = flex(100.0)
    dt = 1e-3
    dsc = DynamicSurfaceControl(mod, ref, K1, K2, TAU1)
    lqr = FastLQR(mod, dt, r=0.03)  # TwoLink inertia depends on theta_2 only: scheduled
    assert lqr.table is not None
    comp = SingularPerturbationComposite(dsc, lqr)
    th, thd = np.array([0.1, 0.1]), np.array([0.3, -0.2])
    dbs = []
    for k, t in enumerate((0.0, dt)):
        th_k, thd_k = th + k * dt * thd, thd
        m0 = FlexibleMeasurement(th_k, thd_k, np.zeros(2), np.zeros(2))
        tau_s = dsc(t, m0)
        x2dd = dsc.last[3]
        H = mod.H(th_k, thd_k, np.zeros(2), np.zeros(2))
        B = mod.B(th_k, np.zeros(2))
        dbs.append(np.linalg.solve(mod.K, -H[2:] - B[2:, :2] @ x2dd))
        dbar = quasi_static_deflection(mod, th_k, thd_k, tau_s)
        rate = np.zeros(2) if k == 0 else (dbs[1] - dbs[0]) / dt
        m = FlexibleMeasurement(th_k, thd_k, dbar, rate)
        tau_f = lqr(t, m, tau_s, x2dd)
        assert np.max(np.abs(tau_f)) <= 1e-12 * np.max(np.abs(lqr.last[2])), tau_f
    z = np.array([1e-4, -2e-4, 3e-3, 1e-3])
    m = FlexibleMeasurement(th_k, thd_k, dbar + z[:2], rate + z[2:])
    tau_f = lqr(dt, m, tau_s, x2dd)
    G = lqr.gain(th_k)
    assert np.allclose(tau_f, -G @ z, rtol=1e-12, atol=0.0)
    assert np.array_equal(lqr(dt, m, tau_s, x2dd), tau_f)  # same time: recomputed
    lqr(2 * dt, m, tau_s, x2dd)  # commits the state at dt
    with pytest.raises(NonPhysicalError, match="call times"):
        lqr(0.5 * dt, m, tau_s, x2dd)
    comp.slow.reset()
    lqr.reset()
    assert comp(2 * dt, m).shape == (2,)
    with pytest.raises(NonPhysicalError, match="sampled law"):
        comp.law(0.0, m, np.zeros(2))


# ---------------------------------------------------------------------------------------------
# comparison laws and errors
# ---------------------------------------------------------------------------------------------
def test_joint_pd_regulates_rigid_arm():
    """Tracking PD to a constant reference without gravity converges to it (Takegaki & Arimoto
    1981: V = qd^T M qd / 2 + e^T Kp e / 2)."""
    rig = TwoLink()
    target = np.array([0.5, -0.3])
    pd = JointPD(2, lambda t: (target, np.zeros(2), np.zeros(2)), Kp=1.0, Kd=0.2)

    def f(t, x):
        tau = pd(t, JointMeasurement(x[:2], x[2:]))
        return np.concatenate((x[2:], rig.accel(x[:2], x[2:], NONE, NONE, tau)))

    sol = solve_ivp(f, (0.0, 10.0), np.zeros(4), method="DOP853", rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(sol.y[:2, -1] - target)) < 1e-8
    assert np.max(np.abs(sol.y[2:, -1])) < 1e-8


def test_input_errors(ref):
    rig = TwoLink()
    with pytest.raises(NonPhysicalError, match="positive"):
        DynamicSurfaceControl(rig, ref, k1=-1.0)
    with pytest.raises(ShapeError, match="diagonal"):
        DynamicSurfaceControl(rig, ref, k1=np.ones((2, 2)))
    with pytest.raises(ShapeError, match=r"expected a scalar, \(2,\)"):
        JointComputedTorque(rig, ref, Kp=np.ones(3))
    with pytest.raises(NonPhysicalError, match="tau1"):
        DynamicSurfaceControl(rig, ref, tau1=0.0)
    with pytest.raises(NonPhysicalError, match="m >= 1"):
        BacksteppingFast(rig)
    dsc = DynamicSurfaceControl(rig, ref)
    with pytest.raises(ShapeError, match=r"theta: expected shape \(2,\)"):
        dsc(0.0, JointMeasurement(np.zeros(3), np.zeros(2)))
    mod = flex(100.0)
    other = flex(100.0)
    bad_ref = DynamicSurfaceControl(rig, lambda t: (np.zeros(3), np.zeros(3), np.zeros(3)))
    with pytest.raises(ShapeError, match="reference: expected scalars or"):
        bad_ref(0.0, JointMeasurement(np.zeros(2), np.zeros(2)))
    with pytest.raises(NonPhysicalError, match="same model"):
        SingularPerturbationComposite(DynamicSurfaceControl(mod, ref), BacksteppingFast(other))
    with pytest.raises(NonPhysicalError, match="m >= 1"):
        FastLQR(rig, 1e-3)
    with pytest.raises(NonPhysicalError, match="r"):
        FastLQR(mod, 1e-3, r=0.0)
    with pytest.raises(NonPhysicalError, match="n_grid"):
        FastLQR(mod, 1e-3, n_grid=-1)
    bad = TwoLink(K=np.diag([1.0, -1.0]), Mrf=MRF, Mff=MFF)
    with pytest.raises(NonPhysicalError, match="smallest stiffness"):
        perturbation_parameter(bad)
