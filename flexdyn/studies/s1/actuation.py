"""The S1 study's sampled actuation: the composite laws of :mod:`flexdyn.control.dynamic_surface`
held over one control period (:class:`CompositeActuation`), the flexible-joint fourth-order
dynamic surface law (:class:`FlexJointDSC`), the assembly-model system that carries them
(:class:`S1StudySystem`) and the compiled sample of the composite law on the closed-form model
(:class:`CompiledCompositeTick`, tested against the Python law to round-off). Equations and choices:
:mod:`flexdyn.studies.s1.runner` (module docstring).

Compiled kernels here never call kernels of another file (numba's on-disk cache is keyed on the
defining file only)."""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from flexdyn.control.chaotic import JerkReference
from flexdyn.control.dynamic_surface import (
    BacksteppingFast,
    FastLQR,
    FlexibleMeasurement,
    SingularPerturbationComposite,
    inverse_blocks,
    manifold_terms,
)
from flexdyn.control.flexible_arm_models import FlexibleJointModel, FlexibleLinkModel
from flexdyn.control.sampled import SampleClock
from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm import FlexArm, FlexArmSystem
from flexdyn.flexarm.closed_form import ClosedFormArm, closed_form_terms
from flexdyn.jit import njit

Array = NDArray[np.float64]


class _ModalShape:
    """Dimensions of the controlled modal subsystem (n coordinates) for BacksteppingFast.law
    (its model is only used for shapes; K = I)."""

    def __init__(self, n: int) -> None:
        self.n = self.m = n
        self.K = np.eye(n)
        self.D = np.zeros((n, n))
        self.Dr = np.zeros((n, n))


class CompositeActuation:
    """The composite law sampled every ``dt`` [s] with a zero-order hold, as the ``torque`` of a
    :class:`FlexArmSystem`. ``latch(t, q, v)`` measures the arm (S1 coordinates through the
    adapter), evaluates tau = tau_s + tau_f and holds it; ``__call__`` returns the held torque.
    :attr:`tau_s`, :attr:`tau_f` (nj,) the held parts. The fast part: the composite's
    :class:`~flexdyn.control.dynamic_surface.FastLQR` (link reading, ``fast_law = "lqr"``) or S1's
    backstepping selected by ``fast_modes``; ``fast_modes = "none"`` switches either off."""

    _compilable = True  # simulate_closed_form may sample it through CompiledCompositeTick

    def __init__(self, arm: FlexArm, adapter: FlexibleLinkModel | FlexibleJointModel,
                 composite: SingularPerturbationComposite, dt: float,
                 fast_modes: str = "all") -> None:
        self.arm, self.adapter, self.composite = arm, adapter, composite
        self.dt = float(dt)
        if fast_modes not in ("lowest", "all", "none"):
            raise NonPhysicalError(f"fast_modes: expected 'lowest', 'all' or 'none', got "
                                   f"{fast_modes!r}", name="fast_modes",
                                   expected=("lowest", "all", "none"), got=fast_modes)
        self.fast_modes = fast_modes
        fast = composite.fast
        self._Ks = fast.eps * np.asarray(adapter.K, float)
        n = adapter.n
        if isinstance(fast, BacksteppingFast):
            # the same backstepping law (gains k1b, k2b) on the n controlled modal coordinates
            self._modal = BacksteppingFast(_ModalShape(n), fast.k1b[:n], fast.k2b[:n],
                                           cross_term=fast.cross_term)
        n = arm.nj
        self.tau = np.zeros(n)
        self.tau_s = np.zeros(n)
        self.tau_f = np.zeros(n)
        self.clock = SampleClock(self.dt)
        self.n_samples = 0

    def measure(self, q: Array, v: Array) -> FlexibleMeasurement:
        arm = self.arm
        return self.measure_nu(arm.nu_of(q), arm.S @ v)

    def measure_nu(self, nu: Array, nud: Array) -> FlexibleMeasurement:
        """S1 coordinates of the arm's minimal coordinates nu and rates nud (n_nu,)."""
        arm = self.arm
        if isinstance(self.adapter, FlexibleJointModel):
            return FlexibleMeasurement(*self.adapter.split_state(nu, nud))
        n = arm.nj
        return FlexibleMeasurement(nu[:n], nud[:n], nu[n:], nud[n:])

    def latch(self, t: float, q: Array, v: Array) -> None:
        """Sample at t_k = k dt (integer counter, :class:`~flexdyn.control.sampled.SampleClock`)
        when one is due at the step start t [s]."""
        if self.clock.due(t):
            self.update(self.clock.take(t), self.measure(q, v))

    def update(self, t: float, m: FlexibleMeasurement) -> None:
        """One controller sample at t [s] from the measurement m; holds tau."""
        self.n_samples += 1
        ad = self.adapter
        ad.prime(m.theta, m.thetad)
        mt = manifold_terms(ad, m.theta, m.thetad)
        tau_s = self.composite.slow(t, m, mt)
        fast = self.composite.fast
        if isinstance(fast, FastLQR):  # Siciliano-Book composite, sampled LQR fast law
            tau_f = (np.zeros(ad.n) if self.fast_modes == "none" else
                     fast(t, m, tau_s, self.composite._slow_acc(), mt))
            self.tau_s, self.tau_f = tau_s, tau_f
            self.tau = tau_s + tau_f
            return
        bl = inverse_blocks(ad, m.theta, B=mt.B0)
        z1, z2 = fast.fast_state(m, tau_s, mt)
        if self.fast_modes == "none":
            tau_f = np.zeros(ad.n)
        elif self.fast_modes == "all" or ad.m == ad.n:
            tau_f = fast.law(z1, z2, bl.B22 @ self._Ks, bl.B21)
        else:
            # the n lowest fast modes: B22 Ks V = V Lambda <=> Ks V = B22^-1 V Lambda
            # (symmetric-definite pencil), left eigenvectors W = V^T B22^-1 (W V = I)
            B22i = np.linalg.inv(bl.B22)
            lam, V = scipy.linalg.eigh(self._Ks, 0.5 * (B22i + B22i.T),
                                       subset_by_index=[0, ad.n - 1])
            W = V.T @ B22i
            tau_f = self._modal.law(W @ z1, W @ z2, np.diag(lam), W @ bl.B21)
        self.tau_s, self.tau_f = tau_s, tau_f
        self.tau = tau_s + tau_f

    def __call__(self, t: float, q: Array, v: Array) -> Array:
        return self.tau


class FlexJointDSC(CompositeActuation):
    """Joint reading: dynamic surface control of the whole flexible-joint chain (link angle ->
    link rate -> joint deflection -> deflection rate -> motor torque), sampled every ``dt``
    with a zero-order hold; the ``joint_law = "dsc4"`` alternative to S1's composite (module
    docstring, "Joint reading"). Arm coordinates nu = (theta_l, q_m) (nj each), deflection
    delta = theta_l - q_m, link rows M_ll theta_l'' + M_lm q_m'' + h_l + K delta = 0, motor rows
    M_ml theta_l'' + M_mm q_m'' + h_m - K delta + B q_m' = tau (Spong 1987).

    Surfaces (first-order filters tau x_d' + x_d = x_bar, x_d(0) = x_bar(0),
    advanced exactly over a sample with x_bar linear in between, as DSC in
    control/dynamic_surface.py):
    S1 = theta_l - theta_d, x2_bar = theta_d' - k1 S1 (filter tau1);
    S2 = theta_l' - x2d, link torque tau_l = M_ll (x2d' - k2 S2) + h_l, x3_bar = -K^-1 tau_l
    (the quasi-static deflection that delivers it: theta_m,d = theta_l + K^-1 tau_l) (filter
    tau3); S3 = delta - x3d, x4_bar = x3d' - k3 S3 (filter tau3); S4 = delta' - x4d, desired
    deflection acceleration a_d = x4d' - k4 S4. The link row with theta_l'' - q_m'' = a_d gives
    (M_ll + M_lm) theta_l'' = -h_l - K delta + M_lm a_d, q_m'' = theta_l'' - a_d, and
    tau = M_ml theta_l'' + g M_mm q_m'' + h_m - K delta + B q_m'. ``zoh_damping`` (default):
    g_i = alpha_i dt / (1 - exp(-alpha_i dt)), alpha_i = B_i / (M_mm)_ii, the exact ZOH
    inverse of J q'' + B q' = u + d (d constant over the hold; 1.12 on Table 4's motor 2,
    alpha_2 = 233 1/s; M_mm is constant in this model, g computed once); g = 1 otherwise.
    Reported split: tau_s = Br(theta_l) (x2d' - k2 S2) +
    h_r + B q_m' (the rigid slow law, Br = M_ll + M_lm + M_ml + M_mm and h_r = h_l + h_m at the
    measured state), tau_f = tau - tau_s.
    The model terms come from the closed-form model ``cf``. ``compiled`` (default) runs the
    sample through the compiled tick :func:`_dsc4_tick`, else through its numpy reference
    :func:`dsc4_tick_reference` (the same arithmetic; tests/test_s1_study.py compares them)."""

    _compilable = False

    def __init__(self, arm: FlexArm, adapter: FlexibleJointModel,
                 composite: SingularPerturbationComposite, cf: ClosedFormArm, dt: float,
                 k3: float, k4: float, tau3: float,
                 zoh_damping: bool = True, compiled: bool = True) -> None:
        super().__init__(arm, adapter, composite, dt, "none")
        self._tick = _dsc4_tick if compiled else dsc4_tick_reference
        self.cf = cf
        n = arm.nj
        self.n = n
        slow = composite.slow
        self.reference = slow.reference
        self.k1, self.k2 = np.asarray(slow.k1, float), np.asarray(slow.k2, float)
        self.k3, self.k4 = float(k3), float(k4)
        self.K = np.asarray(adapter.K, float)
        self.K_inv = np.linalg.inv(self.K)
        self.B = np.diag(np.asarray(adapter.Dr, float)).copy()
        self.zoh_damping = bool(zoh_damping)
        self._coef = np.array([[math.exp(-self.dt / tc), 1.0 + math.expm1(-self.dt / tc)
                                / (self.dt / tc), tc]
                               for tc in (float(slow.tau1), float(tau3), float(tau3))])
        self._fstate = np.zeros((6, n))
        self._started = False
        jm = np.diag(cf.mass(np.zeros(cf.n_nu))[n:, n:])
        ad = self.B / jm * self.dt
        self._g = ad / -np.expm1(-ad) if self.zoh_damping else np.ones(n)
        self._nu = np.zeros(2 * n)
        self._nud = np.zeros(2 * n)
        self._out = np.zeros((2, n))
        # compile (or load from numba's cache) outside any timed loop: a throw-away sample
        z = np.zeros(n)
        M0 = cf.mass(np.zeros(cf.n_nu))
        _dsc4_tick(z, z, z, z, z, z, M0, np.zeros(2 * n), self._fstate.copy(), False,
                   self._coef, self.k1, self.k2, self.k3, self.k4, self.K, self.K_inv, self.B,
                   self._g, self._out.copy())

    def update(self, t: float, m: FlexibleMeasurement) -> None:
        """One sample at t [s] from the S1-coordinate measurement m (q_m, q_m', delta,
        delta'); holds tau (class docstring; compiled: :func:`_dsc4_tick`)."""
        self.n_samples += 1
        n = self.n
        qm, qmd = np.asarray(m.theta, float), np.asarray(m.thetad, float)
        de, ded = np.asarray(m.delta, float), np.asarray(m.deltad, float)
        self._nu[:n] = qm + de
        self._nu[n:] = qm
        self._nud[:n] = qmd + ded
        self._nud[n:] = qmd
        M, h = self.cf.terms(self._nu, self._nud)
        x1d, x1dd, _ = self.reference.joints(t)
        self._tick(qm, qmd, de, ded, np.asarray(x1d, float), np.asarray(x1dd, float), M, h,
                   self._fstate, self._started, self._coef, self.k1, self.k2, self.k3,
                   self.k4, self.K, self.K_inv, self.B, self._g, self._out)
        self._started = True
        self.tau = self._out[0].copy()
        self.tau_s = self._out[1].copy()
        self.tau_f = self.tau - self.tau_s


@njit
def _dsc4_tick(qm, qmd, de, ded, x1d, x1dd, M, h, fst, started, coef, k1, k2, k3, k4, K,
               K_inv, B, g, out):  # pragma: no cover - compiled
    """FlexJointDSC.update (class docstring), compiled. fst (6, n): filter states (x, x_bar of
    the previous sample) of the three levels; coef (3, 3): (exp(-dt/tau), FOH weight, tau) per
    level. out (2, n) = (tau, tau_s)."""
    n = qm.shape[0]
    thl = qm + de
    thld = qmd + ded
    Mll = np.ascontiguousarray(M[:n, :n])
    Mlm = np.ascontiguousarray(M[:n, n:])
    Mml = np.ascontiguousarray(M[n:, :n])
    Mmm = np.ascontiguousarray(M[n:, n:])
    hl = h[:n].copy()
    hm = h[n:].copy()
    xbar = x1dd - k1 * (thl - x1d)
    dx = np.zeros((3, n))
    for lev in range(3):
        if lev == 1:
            acc = dx[0] - k2 * (thld - fst[0])
            xbar = -(K_inv @ (Mll @ acc + hl))
        elif lev == 2:
            xbar = dx[1] - k3 * (de - fst[2])
        e, lin, tau = coef[lev, 0], coef[lev, 1], coef[lev, 2]
        if started:
            fst[2 * lev] = (e * fst[2 * lev] + (1.0 - e) * fst[2 * lev + 1]
                            + lin * (xbar - fst[2 * lev + 1]))
        else:
            fst[2 * lev] = xbar
        fst[2 * lev + 1] = xbar
        dx[lev] = (xbar - fst[2 * lev]) / tau
    acc = dx[0] - k2 * (thld - fst[0])
    a_d = dx[2] - k4 * (ded - fst[4])
    Kd = K @ de
    thl_acc = np.linalg.solve(Mll + Mlm, -hl - Kd + Mlm @ a_d)
    qm_acc = thl_acc - a_d
    out[0] = Mml @ thl_acc + Mmm @ (g * qm_acc) + hm - Kd + B * qmd
    out[1] = (Mll + Mlm + Mml + Mmm) @ acc + hl + hm + B * qmd


def dsc4_tick_reference(qm: Array, qmd: Array, de: Array, ded: Array, x1d: Array, x1dd: Array,
                        M: Array, h: Array, fst: Array, started: bool, coef: Array, k1: Array,
                        k2: Array, k3: float, k4: float, K: Array, K_inv: Array, B: Array,
                        g: Array, out: Array) -> None:
    """One sample of :class:`FlexJointDSC` in numpy: the reference of the compiled
    :func:`_dsc4_tick` (the same equations, class docstring; Spong 1987 flexible-joint model,
    dynamic surface control after Swaroop et al., 2000, "Dynamic surface control for a class
    of nonlinear systems").

    Parameters
    ----------
    qm, qmd, de, ded : ndarray, shape (n,)
        Motor angles [rad], their rates [rad/s], joint deflections delta = theta_l - q_m [rad]
        and their rates [rad/s].
    x1d, x1dd : ndarray, shape (n,)
        Reference link angles [rad] and rates [rad/s] at the sample.
    M : ndarray, shape (2n, 2n)
        Mass matrix of nu = (theta_l, q_m) [kg m^2].
    h : ndarray, shape (2n,)
        Velocity and gravity terms of nu [N m].
    fst : ndarray, shape (6, n)
        Filter states (x_d, x_bar of the previous sample) of the three levels; updated.
    started : bool
        False at the first sample (filters start at x_bar).
    coef : ndarray, shape (3, 3)
        Per level (exp(-dt/tau), first-order-hold weight, tau [s]).
    k1, k2 : ndarray, shape (n,)
        Surface gains [1/s]; k3, k4 (float) likewise for the deflection levels.
    K, K_inv : ndarray, shape (n, n)
        Joint stiffness [N m/rad] and its inverse.
    B : ndarray, shape (n,)
        Motor viscous damping [N m s/rad].
    g : ndarray, shape (n,)
        Zero-order-hold damping factors.
    out : ndarray, shape (2, n)
        Written: (tau, tau_s) [N m].
    """
    n = qm.shape[0]
    thl = qm + de
    thld = qmd + ded
    Mll, Mlm, Mml, Mmm = M[:n, :n], M[:n, n:], M[n:, :n], M[n:, n:]
    hl, hm = h[:n], h[n:]
    xbar = x1dd - k1 * (thl - x1d)
    dx = np.zeros((3, n))
    for lev in range(3):
        if lev == 1:
            xbar = -(K_inv @ (Mll @ (dx[0] - k2 * (thld - fst[0])) + hl))
        elif lev == 2:
            xbar = dx[1] - k3 * (de - fst[2])
        e, lin, tau = coef[lev]
        fst[2 * lev] = (e * fst[2 * lev] + (1.0 - e) * fst[2 * lev + 1]
                        + lin * (xbar - fst[2 * lev + 1])) if started else xbar
        fst[2 * lev + 1] = xbar
        dx[lev] = (xbar - fst[2 * lev]) / tau
    acc = dx[0] - k2 * (thld - fst[0])
    a_d = dx[2] - k4 * (ded - fst[4])
    Kd = K @ de
    thl_acc = np.linalg.solve(Mll + Mlm, -hl - Kd + Mlm @ a_d)
    qm_acc = thl_acc - a_d
    out[0] = Mml @ thl_acc + Mmm @ (g * qm_acc) + hm - Kd + B * qmd
    out[1] = (Mll + Mlm + Mml + Mmm) @ acc + hl + hm + B * qmd


class S1StudySystem(FlexArmSystem):
    """:class:`FlexArmSystem` under :class:`CompositeActuation`; adds the channels theta_ref (nj,)
    [rad], tau_slow, tau_fast (nj,) [N m] (held values), joint_deflection (nj,) [rad]
    (theta_link - q_m; zeros for rigid joints)."""

    def __init__(self, arm: FlexArm, actuation: CompositeActuation, reference: JerkReference
                 ) -> None:
        super().__init__(arm, torque=actuation)
        self.actuation = actuation
        self.reference = reference
        self.units.update({"theta_ref": "rad", "tau_slow": "N m", "tau_fast": "N m",
                           "joint_deflection": "rad"})

    def outputs(self, t: float, x: Array) -> dict[str, Array]:
        out = super().outputs(t, x)
        arm = self.arm
        out["theta_ref"] = self.reference.joints(t)[0]
        out["tau_slow"] = self.actuation.tau_s.copy()
        out["tau_fast"] = self.actuation.tau_f.copy()
        jd = np.zeros(arm.nj)
        if arm.nm:  # every joint flexible (build_arm): nu = (theta_link, q_m)
            nu = arm.nu_of(x[:arm.nv])
            jd = nu[:arm.nj] - nu[arm.nj + arm.nd:]
        out["joint_deflection"] = jd
        return out


@njit
def _law(z1, z2, A3, B2, k1b, k2b, cross):  # pragma: no cover - compiled
    """BacksteppingFast.law with z_d = 0 (control/dynamic_surface.py), compiled."""
    e1 = -z1
    vd = k1b * e1
    vdd = -k1b * z2
    e2 = vd - z2
    rhs = vdd + A3 @ z1 + k2b * e2
    if cross:
        rhs = rhs + e1
    if B2.shape[0] == B2.shape[1]:
        return np.linalg.solve(B2, rhs)
    return np.linalg.solve(B2.T @ B2, B2.T @ rhs)


@njit
def _tick(nu, nud, x1d, x1dd, t, fstate, P, n, Dr, k1, k2, tau1, Ks, K_inv, eps,
          k1b, k2b, cross, mode, M, h, out):  # pragma: no cover - compiled
    """One sample of CompositeActuation.update (fast_modes all / lowest / none: mode 0 / 1 / 2) for
    the closed-form model: S1 coordinates s = P^-1 nu (P = I for flexible links), manifold
    terms B = P^T B_arm P, H = P^T H_arm from the arm's M, h at (theta, 0) (inputs, filled by
    :meth:`CompiledCompositeTick.update` through the closed-form model's own kernel: a kernel never
    calls another file's kernel, numba's cache does not track them), DSC with the
    first-order-hold filter (fstate = (t_c, started, x2d_c (n), x2_bar_c (n)), updated),
    quasi-static deflection, backstepping. out = (tau_s, tau_f) (2, n)."""
    Pi = np.linalg.inv(P)
    s = Pi @ nu
    sd = Pi @ nud
    th = s[:n].copy()
    thd = sd[:n].copy()
    de = s[n:]
    ded = sd[n:]
    B = P.T @ M @ P
    H = P.T @ h
    # dynamic surface control (DynamicSurfaceControl.__call__)
    xbar = x1dd - k1 * (th - x1d)
    x2d = xbar.copy()
    if fstate[1] != 0.0:
        r = (t - fstate[0]) / tau1
        if r > 0.0:
            e = np.exp(-r)
            lin = r / 2.0 - r * r / 6.0 if r < 1e-4 else 1.0 + np.expm1(-r) / r
            x2d = (e * fstate[2:2 + n] + (1.0 - e) * fstate[2 + n:2 + 2 * n]
                   + lin * (xbar - fstate[2 + n:2 + 2 * n]))
        else:
            x2d = fstate[2:2 + n].copy()
    fstate[0] = t
    fstate[1] = 1.0
    fstate[2:2 + n] = x2d
    fstate[2 + n:2 + 2 * n] = xbar
    x2dd = (xbar - x2d) / tau1
    Br = np.ascontiguousarray(B[:n, :n])
    hr = H[:n] + Dr @ thd
    tau_s = Br @ (x2dd - k2 * (thd - x2d)) + hr
    out[0, :] = tau_s
    out[1, :] = 0.0
    if mode == 2:
        return
    Bi = np.linalg.inv(B)
    B21 = np.ascontiguousarray(Bi[n:, :n])
    B22 = np.ascontiguousarray(Bi[n:, n:])
    acc = np.linalg.solve(Br, tau_s - H[:n] - Dr @ thd)
    dbar = K_inv @ (-H[n:] - np.ascontiguousarray(B[n:, :n]) @ acc)
    z1 = (de - dbar) / eps
    z2 = ded / np.sqrt(eps)
    if mode == 0 or B21.shape[0] == n:
        out[1, :] = _law(z1, z2, B22 @ Ks, B21, k1b, k2b, cross)
        return
    # the n lowest modes of B22 Ks: Ks V = B22^-1 V Lambda, through C = L^-1 Ks L^-T
    B22i = np.linalg.inv(B22)
    L = np.linalg.cholesky(0.5 * (B22i + B22i.T))
    Li = np.linalg.inv(L)
    C = Li @ Ks @ Li.T
    w, U = np.linalg.eigh(0.5 * (C + C.T))
    V = Li.T @ np.ascontiguousarray(U[:, :n])
    W = V.T @ B22i
    out[1, :] = _law(W @ z1, W @ z2, np.diag(w[:n]), W @ B21, k1b[:n], k2b[:n], cross)


@njit
def _lqr_tail(nu, nud, t, fstate, n, Dr, tau1, K_inv, table, n_grid, lstate, M, h,
              out):  # pragma: no cover - compiled
    """FastLQR.__call__ (control/dynamic_surface.py)
    after a mode-2 :func:`_tick` of the link reading
    (S1 coordinates = nu): tau_s = out[0], x2d' = (x2_bar - x2d) / tau1 from the DSC state
    fstate, manifold terms M, h at (theta, 0). lstate = (t_prev, started, delta_bar_s (m))
    (updated); out[1] = tau_f."""
    m = nu.shape[0] - n
    th1 = nu[1]
    thd = nud[:n].copy()
    x2dd = (fstate[2 + n:2 + 2 * n] - fstate[2:2 + n]) / tau1
    Br = np.ascontiguousarray(M[:n, :n])
    Bfr = np.ascontiguousarray(M[n:, :n])
    acc = np.linalg.solve(Br, out[0] - h[:n] - Dr @ thd)
    dbar = K_inv @ (-h[n:] - Bfr @ acc)
    dbs = K_inv @ (-h[n:] - Bfr @ x2dd)
    rate = np.zeros(m)
    if lstate[1] != 0.0 and t > lstate[0]:
        rate = (dbs - lstate[2:]) / (t - lstate[0])
    if lstate[1] == 0.0 or t > lstate[0]:
        lstate[0] = t
        lstate[1] = 1.0
        lstate[2:] = dbs
    u = (th1 + np.pi) % (2.0 * np.pi) / (2.0 * np.pi) * n_grid
    j = min(int(u), n_grid - 1)
    w = u - j
    G = (1.0 - w) * table[j] + w * table[j + 1]
    z1 = nu[n:] - dbar
    z2 = nud[n:] - rate
    out[1, :] = -(np.ascontiguousarray(G[:, :m]) @ z1 + np.ascontiguousarray(G[:, m:]) @ z2)


class CompiledCompositeTick:
    """The sampled composite law of a :class:`CompositeActuation` on the closed-form model,
    compiled (:func:`_tick`; with a :class:`~flexdyn.control.dynamic_surface.FastLQR` fast law
    the DSC in :func:`_tick` and the fast law in :func:`_lqr_tail`): the same equations as
    ``CompositeActuation.update`` (tests: the same torques to round-off), ~5 us per sample
    instead of ~90 us. ``update(t, nu, nud)`` sets
    ``act.tau``, ``act.tau_s``, ``act.tau_f``. Needs a DynamicSurfaceControl slow law with the
    reference of the case (called here once per sample)."""

    def __init__(self, act: CompositeActuation, cf: ClosedFormArm) -> None:
        ad, comp = act.adapter, act.composite
        slow, fast = comp.slow, comp.fast
        n = ad.n
        self.act, self.cf, self.n = act, cf, n
        self.P = (np.asarray(ad.P, float) if isinstance(ad, FlexibleJointModel)
                  else np.eye(ad.n + ad.m))
        self.ref = slow.reference
        self.fstate = np.zeros(2 + 2 * n)
        self._Pi = np.linalg.inv(self.P)
        self._pars = cf._pars
        self._z = np.zeros(cf.n_nu)
        self._zd = np.zeros(cf.n_nu)
        mode = {"all": 0, "lowest": 1, "none": 2}[act.fast_modes]
        self.lqr = isinstance(fast, FastLQR) and mode != 2
        if isinstance(fast, FastLQR):
            if fast.table is None or isinstance(ad, FlexibleJointModel):
                raise NonPhysicalError("CompiledCompositeTick: expected a FastLQR with a theta_2 "
                                       "gain table on a flexible-link arm", name="fast",
                                       expected="scheduled FastLQR, link reading",
                                       got=(fast.table is None, type(ad).__name__))
            k1b = k2b = np.zeros(n)
            cross = False
            mode = 2  # DSC only in _tick; the fast law in _lqr_tail
            self.lstate = np.zeros(2 + ad.m)
            self._lqr_args = (n, np.asarray(ad.Dr, float), float(slow.tau1), fast._K_inv,
                              fast.table, fast.n_grid, self.lstate)
        else:
            k1b, k2b, cross = fast.k1b, fast.k2b, bool(fast.cross_term)
        self.args = (self.P, n, np.asarray(ad.Dr, float), slow.k1, slow.k2,
                     float(slow.tau1), np.asarray(act._Ks, float), fast._K_inv,
                     float(fast.eps), k1b, k2b, cross, mode)
        self.out = np.zeros((2, n))
        self._M = np.zeros((cf.n_nu, cf.n_nu))
        self._h = np.zeros(cf.n_nu)
        self._one = np.ones(n)
        # compile (or load from numba's cache) outside any timed loop: a throw-away sample
        z = np.zeros(cf.n_nu)
        self._manifold_terms(z, z)
        _tick(z, z, self._one * 0.0, self._one * 0.0, 0.0, self.fstate.copy(), *self.args,
              self._M, self._h, self.out.copy())
        if self.lqr:
            a = self._lqr_args
            _lqr_tail(z, z, 0.0, self.fstate.copy(), *a[:-1], self.lstate.copy(), self._M,
                      self._h, self.out.copy())

    def _manifold_terms(self, nu: Array, nud: Array) -> None:
        """The arm's M, h at the slow manifold (theta, 0) of the S1 coordinates of (nu, nud),
        into self._M, self._h (closed-form kernel)."""
        n, z, zd = self.n, self._z, self._zd
        z[:n] = (self._Pi @ nu)[:n]
        zd[:n] = (self._Pi @ nud)[:n]
        closed_form_terms(self.P @ z, self.P @ zd, *self._pars, self._M, self._h, True)

    def update(self, t: float, nu: Array, nud: Array) -> None:
        x, xd, _ = self.ref(t)
        self._manifold_terms(nu, nud)
        _tick(nu, nud, x * self._one, xd * self._one, float(t), self.fstate, *self.args,
              self._M, self._h, self.out)
        if self.lqr:
            _lqr_tail(nu, nud, float(t), self.fstate, *self._lqr_args, self._M, self._h,
                      self.out)
        act = self.act
        act.n_samples += 1
        act.tau_s, act.tau_f = self.out[0].copy(), self.out[1].copy()
        act.tau = act.tau_s + act.tau_f


