"""Object-space tracking controllers for two arms carrying a rigid object (S3): an adaptive law
that uses POSITIONS ONLY, the Slotine-Li adaptive law with velocity feedback, and a
computed-torque law with fixed (wrong) parameters.

Plant (S0 eq. 12-13, S3 eq. 10; :mod:`flexdyn.assembly.object_space`), object pose
X = (x0, y0, theta) (m, m, rad), object-space force U = (Fx, Fy, Mz) (N, N, N m)::

    M(X) Xdd + C(X, Xd) Xd + G(X) = U,        dM/dt - 2 C skew-symmetric,
    M(X) a + C(X, v) b + G(X) = Y(X, v, b, a) theta        (linear in the base parameters theta)

with Y the (3, 20) regressor of :mod:`flexdyn.assembly.regressor` (``regressor(reg, data, X, Xd,
Xd_r, Xdd_r)``). Desired motion X_d(t) (three times differentiable), tracking error
e = X_d - X (positive when the object lags), ``Y_d(t) = Y(X_d, Xd_d, Xd_d, Xdd_d)``: the
regressor evaluated on the DESIRED trajectory only, hence known ahead of time and free of
measurement noise (desired compensation, Sadegh and Horowitz 1990).

Position-only law (:class:`PositionOnlyAdaptive`)
-------------------------------------------------
The structure is the one S3 takes from Su and Stepanenko (1998): a lead filter of the position
error stands in for the velocity error, the feed-forward and the parameter update use the
desired-trajectory regressor. The version implemented (our derivation; the same family as
Zhang, Dawson, de Queiroz and Dixon, IEEE TAC 45(6), 2000) is, with diagonal SPD gains
Lambda (1/s), K_p (N/m | N m/rad), K_f (kg | kg m^2) and scalars beta, gamma > 0 (1/s)::

    lead filter    p' = -(beta + gamma) p + B e,   B = gamma (beta + gamma) I + K_f^-1 K_p
                                                       - gamma Lambda,       p(0) = gamma e(0)
                   e_f = p - gamma e               (units of a velocity, m/s | rad/s)
    control        U = Y_d theta_hat + K_p e - gamma K_f e_f
    update         theta_hat' = Gamma Y_d^T r,     r = e' + Lambda e + e_f (never formed)

e_f is a lead (high-pass) filter of e: (s + beta + gamma) e_f = -(gamma s + gamma Lambda -
K_f^-1 K_p) e, so for frequencies well below beta + gamma the feedback -gamma K_f e_f is a PD
action gamma K_f (e' + Lambda e) - K_p e: the law behaves like the Slotine-Li law below with
K_D = gamma K_f, which is how the gains of the three controllers are matched. The update uses
the unmeasurable r only through integration by parts, theta_hat(t) = theta_hat(0) +
Gamma [int Y_d^T de + int Y_d^T (Lambda e + e_f) dt], where int Y_d^T de is a Stieltjes
integral of the measured e against the known Y_d(t) (equal to Y_d^T e - int Y_d'^T e dt):
no velocity is read or estimated anywhere.

Lyapunov argument. From the filter, e_f' = -beta e_f + K_f^-1 K_p e - gamma r, and the plant
written in r (using Xd = Xd_d - r + Lambda e + e_f) is::

    M r' = -C(X, Xd) r - gamma M r + Y_d theta - U + chi,
    chi = M(X) Xdd_d + C(X, Xd)(Xd_d + Lambda e + e_f) + G(X) - Y_d theta
          + M Lambda (r - Lambda e - e_f) + M (K_f^-1 K_p e - beta e_f),

chi = 0 at z = (e, e_f, r) = 0 and, on a region where the arms stay away from singularities,
|chi| <= rho_1 |z| + rho_2 |z|^2 (rho_2 from C linear in Xd; rho_1, rho_2 depend on the bounds of
the desired trajectory and on Lambda, K_p, K_f, beta but NOT on gamma). With
V = e^T K_p e / 2 + e_f^T K_f e_f / 2 + r^T M r / 2 + theta_tilde^T Gamma^-1 theta_tilde / 2
(theta_tilde = theta - theta_hat), skew-symmetry of dM/dt - 2C, the update and the control (the
cross terms e^T K_p e_f, e^T K_p r and e_f^T gamma K_f r cancel)::

    V' = -e^T K_p Lambda e - beta e_f^T K_f e_f - gamma r^T M r + r^T chi
       <= -(l_0 / 4) |z|^2 - [gamma m_1 - l_0 - rho_1^2 / (2 l_0) - rho_2^2 |z|^2 / l_0] |r|^2,

with l_0 = min(lambda_min(K_p Lambda), beta lambda_min(K_f)) and m_1 = min lambda_min(M(X)).
SUFFICIENT GAIN CONDITION (semi-global): with l_a = min(lambda_min K_p, lambda_min K_f, m_1,
1 / lambda_max Gamma) / 2 (so |z|^2 <= V / l_a),

    gamma > [l_0 + rho_1^2 / (2 l_0) + rho_2^2 V(0) / (l_0 l_a)] / m_1

makes V' <= -(l_0 / 4) |z|^2 on {V <= V(0)}: every signal stays bounded (theta_hat included), z
is square integrable with bounded derivative, and e, e_f, r -> 0 (Barbalat). Parameter
convergence is not implied (it needs persistent excitation of Y_d). The condition is only
sufficient and rho_1, rho_2 are not computed; gamma is the gain that the condition asks to be
large, and the other gains fix the closed-loop shape (see :func:`lead_filter_gains`).

Baselines
---------
:class:`SlotineLiAdaptive` (Slotine and Li, IJRR 6(3), 1987), velocity feedback::

    s = e' + Lambda e,  Xd_r = Xd_d + Lambda e,  Xdd_r = Xdd_d + Lambda e',
    U = Y(X, Xd, Xd_r, Xdd_r) theta_hat + K_D s,   theta_hat' = Gamma Y^T s;

V = s^T M s / 2 + theta_tilde^T Gamma^-1 theta_tilde / 2 gives V' = -s^T K_D s (no gain
condition). :class:`ComputedTorque`: the same law with theta_hat frozen at its initial value
(model-based computed torque M_hat Xdd_r + C_hat Xd_r + G_hat plus the PD K_D s; with exact
parameters M s' + (C + K_D) s = 0, exponential tracking). The three laws share Lambda and
K_D = gamma K_f.

Discretisation (sampled at period h, zero-order hold on U by the caller)
-----------------------------------------------------------------------
* lead filter: exact for e linear between samples (first-order hold; causal, e_k is measured
  at t_k): with sigma = beta + gamma, a = exp(-sigma h),
  p_k = a p_(k-1) + B [(1 - a) / sigma e_(k-1) + (1 / sigma - (1 - a) / (sigma^2 h))
  (e_k - e_(k-1))]; then e_f,k = p_k - gamma e_k. (A zero-order hold of e would delay the
  large p ~ gamma e by h / 2 and cost a 2 % error at 3 rad/s; tests/test_s3.py);
* position-only update: theta_hat_k = theta_hat_(k-1) + Gamma [ (Y_d,k + Y_d,(k-1))^T
  (e_k - e_(k-1)) / 2 + h Y_d,(k-1)^T (Lambda e_(k-1) + e_f,(k-1)) ] (trapezoidal Stieltjes sum
  plus forward Euler);
* Slotine-Li update: forward Euler theta_hat_k = theta_hat_(k-1) + h Gamma Y_(k-1)^T s_(k-1).

Measurements (one call signature for every controller, ``controller(t, measurement) -> U``):
:class:`PositionMeasurement` carries X (3,) and the joint angles q (6,) and has NO velocity
field; :class:`StateMeasurement` adds Xd (3,) and qd (6,). A controller reports
``uses_velocity``. Units SI throughout, world axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexdyn.errors import NonPhysicalError, ShapeError, check_positive

__all__ = [
    "CircleTrajectory",
    "ComputedTorque",
    "Gains",
    "PositionMeasurement",
    "PositionOnlyAdaptive",
    "SlotineLiAdaptive",
    "StateMeasurement",
    "lead_filter_gains",
]


# --------------------------------------------------------------------------------------------
# measurements and desired motion
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class PositionMeasurement:
    """Positions only: object pose X (3,) (m, m, rad) and joint angles q (6,) (rad). No velocity
    field exists on this type."""

    X: np.ndarray
    q: np.ndarray


@dataclass(frozen=True, slots=True)
class StateMeasurement:
    """Positions and velocities: X (3,), q (6,), Xd (3,) (m/s, m/s, rad/s), qd (6,) (rad/s)."""

    X: np.ndarray
    q: np.ndarray
    Xd: np.ndarray
    qd: np.ndarray


@dataclass(frozen=True, slots=True)
class CircleTrajectory:
    """X_d(t) = (cx + a sin(w t), cy + a cos(w t), theta0) (S3's (sin t, cos t, 0) scaled by
    a = ``radius`` m and shifted to ``center``; S0 uses a = 0.1 m, center (0, 0.1) m, w = 1
    rad/s). ``__call__(t)`` returns (X_d, Xd_d, Xdd_d), each (3,)."""

    radius: float = 0.1
    center: tuple[float, float] = (0.0, 0.1)
    omega: float = 1.0
    theta0: float = 0.0

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, w = self.radius, self.omega
        s, c = math.sin(w * t), math.cos(w * t)
        return (np.array([self.center[0] + a * s, self.center[1] + a * c, self.theta0]),
                np.array([a * w * c, -a * w * s, 0.0]),
                np.array([-a * w * w * s, -a * w * w * c, 0.0]))


# --------------------------------------------------------------------------------------------
# gains
# --------------------------------------------------------------------------------------------
def _diag(name: str, v: Any) -> np.ndarray:
    a = np.broadcast_to(np.asarray(v, dtype=float), (3,)).copy()
    if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        raise NonPhysicalError(f"{name}: expected 3 positive finite gains, got {a.tolist()}",
                               name=name, expected="> 0", got=a.tolist())
    return a


@dataclass(frozen=True)
class Gains:
    """Feedback gains shared by the three laws (diagonals, per coordinate x, y, theta).

    lam: Lambda (1/s); k_f: K_f (kg, kg, kg m^2), the filter's inertia weight; gamma (1/s): the
    lead-filter gain (Slotine-Li damping K_D = gamma K_f); beta (1/s): the filter's own pole
    (the filter pole is beta + gamma); k_p: K_p (N/m, N/m, N m/rad), the position-only law's
    proportional term. ``k_d`` = gamma K_f.
    """

    lam: np.ndarray
    k_f: np.ndarray
    gamma: float
    beta: float
    k_p: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "lam", _diag("lam", self.lam))
        object.__setattr__(self, "k_f", _diag("k_f", self.k_f))
        object.__setattr__(self, "k_p", _diag("k_p", self.k_p))
        object.__setattr__(self, "gamma", check_positive("gamma", self.gamma))
        object.__setattr__(self, "beta", check_positive("beta", self.beta))

    @property
    def k_d(self) -> np.ndarray:
        return self.gamma * self.k_f


def lead_filter_gains(lam: float, gamma: float, beta: float, k_f: Any,
                      k_p: Any = None) -> Gains:
    """:class:`Gains` of the position-only law from Lambda = ``lam`` [1/s], the lead-filter gain
    ``gamma`` [1/s], the filter pole offset ``beta`` [1/s] and the diagonal K_f (scalar or (3,);
    kg, kg, kg m^2); K_D = gamma K_f, so K_f ~ diag M_cr makes K_D ~ gamma M and the nominal
    Slotine-Li error dynamics s^2 + gamma s + gamma Lambda. K_p defaults to K_f Lambda beta
    (l_0 = beta lambda_min(K_f Lambda) balances e and e_f). The values a study uses and why
    live with the study (S3: ``flexdyn/scenarios/s3.toml``)."""
    k_f = _diag("k_f", k_f)
    if k_p is None:
        k_p = k_f * lam * beta
    return Gains(lam=lam, k_f=k_f, gamma=gamma, beta=beta, k_p=k_p)


# --------------------------------------------------------------------------------------------
# controllers
# --------------------------------------------------------------------------------------------
def _theta(reg: Any, theta0: Any) -> np.ndarray:
    th = np.array(theta0, dtype=float).reshape(-1)
    if th.shape != (reg.n_params,):
        raise ShapeError(f"theta0: expected ({reg.n_params},), got {th.shape}", name="theta0",
                         expected=(reg.n_params,), got=th.shape)
    return th


def _gamma(reg: Any, Gamma: Any) -> np.ndarray:
    G = np.asarray(Gamma, dtype=float)
    n = reg.n_params
    G = G * np.eye(n) if G.ndim == 0 else (np.diag(G) if G.ndim == 1 else G)
    if G.shape != (n, n):
        raise ShapeError(f"Gamma: expected a scalar, ({n},) or ({n}, {n}), got {G.shape}",
                         name="Gamma", expected=(n, n), got=G.shape)
    if not np.allclose(G, G.T) or np.min(np.linalg.eigvalsh(G)) < 0.0:
        raise NonPhysicalError("Gamma: expected a symmetric positive semi-definite matrix",
                               name="Gamma", expected="Gamma = Gamma^T >= 0", got=G.tolist())
    return G


class _Sampled:
    """Shared bookkeeping: the sample period h, the regressor, the desired trajectory."""

    uses_velocity = True
    measurement_type: type = StateMeasurement

    def __init__(self, reg: Any, trajectory: Any, gains: Gains, theta0: Any, Gamma: Any,
                 dt: float) -> None:
        from flexdyn.assembly import regressor as rg

        self._rg = rg
        self.reg = reg
        self.rdata = reg.create_data()
        self.trajectory = trajectory
        self.gains = gains
        self.theta0 = _theta(reg, theta0)
        self.Gamma = _gamma(reg, Gamma)
        self.dt = check_positive("dt", dt)
        self.reset()

    def reset(self) -> None:
        """Back to the initial state: estimate theta0, no sample taken yet."""
        self.theta_hat = self.theta0.copy()
        self.t_last: float | None = None

    def _check_time(self, t: float) -> None:
        if self.t_last is not None:
            step = t - self.t_last
            if abs(step - self.dt) > 1e-9 * max(1.0, self.dt) + 1e-12:
                raise NonPhysicalError(f"{type(self).__name__}: expected calls every dt = "
                                       f"{self.dt:g} s, got a step of {step:g} s", name="t",
                                       expected=self.dt, got=step)


class PositionOnlyAdaptive(_Sampled):
    """The position-only adaptive law of the module docstring (lead filter + desired-trajectory
    regressor), sampled at period ``dt``.

    Call ``(t, measurement) -> U`` (3,) at t = t0, t0 + dt, ...; only ``measurement.X`` is
    read.

    Parameters
    ----------
    reg : ObjectRegressor
        The object's regressor (:class:`~flexdyn.assembly.regressor.ObjectRegressor`).
    trajectory : callable
        ``t -> (X_d, Xd_d, Xdd_d)``, the desired object pose (x, y, theta) [m, m, rad] and
        its first two derivatives.
    gains : Gains
        The law's gains.
    theta0 : array_like, shape (n_params,)
        Initial parameter estimate.
    Gamma : float or array_like
        Adaptation gain: a scalar, (n_params,) diagonal or (n_params, n_params) symmetric
        positive semi-definite matrix.
    dt : float
        Sample period [s]; calls must come every ``dt``.
    """

    uses_velocity = False
    measurement_type = PositionMeasurement

    def reset(self) -> None:
        super().reset()
        self.p = np.zeros(3)
        self.e_f = np.zeros(3)
        self.e_last = np.zeros(3)
        self.Y_last = np.zeros((3, self.reg.n_params))
        g = self.gains
        pole = g.beta + g.gamma
        self._a = math.exp(-pole * self.dt)
        B = g.gamma * pole + g.k_p / g.k_f - g.gamma * g.lam
        self._b0 = (1.0 - self._a) / pole * B
        self._b1 = (1.0 / pole - (1.0 - self._a) / (pole * pole * self.dt)) * B

    def desired_regressor(self, t: float) -> np.ndarray:
        """Y_d(t) = Y(X_d, Xd_d, Xd_d, Xdd_d) (3, n_params).

        Parameters
        ----------
        t : float
            Time [s].
        """
        Xd_, Vd, Ad = self.trajectory(t)
        return self._rg.regressor(self.reg, self.rdata, Xd_, Vd, Vd, Ad)

    def __call__(self, t: float, measurement: PositionMeasurement) -> np.ndarray:
        g = self.gains
        Xdes = self.trajectory(t)[0]
        e = Xdes - measurement.X
        e[2] = math.remainder(e[2], 2.0 * math.pi)
        Y = self.desired_regressor(t)
        if self.t_last is None:
            self.p = g.gamma * e  # e_f(0) = 0
        else:
            self._check_time(t)
            de = e - self.e_last
            self.p = self._a * self.p + self._b0 * self.e_last + self._b1 * de
            self.theta_hat = self.theta_hat + self.Gamma.dot(
                0.5 * (Y + self.Y_last).T.dot(de)
                + self.dt * self.Y_last.T.dot(g.lam * self.e_last + self.e_f))
        self.e_f = self.p - g.gamma * e
        self.e_last, self.Y_last, self.t_last = e, Y, t
        return Y.dot(self.theta_hat) + g.k_p * e - g.gamma * g.k_f * self.e_f


class SlotineLiAdaptive(_Sampled):
    """Slotine-Li adaptive law (module docstring) with velocity feedback, sampled at ``dt``;
    reads ``measurement.X``, ``.q``, ``.Xd``. Same parameters as :class:`PositionOnlyAdaptive`;
    K_D = gains.k_d = gamma K_f."""

    adaptive = True

    def reset(self) -> None:
        super().reset()
        self.Ys_last = np.zeros(self.reg.n_params)

    def __call__(self, t: float, measurement: StateMeasurement) -> np.ndarray:
        g = self.gains
        X, q, Xd = measurement.X, measurement.q, measurement.Xd
        Xdes, Vd, Ad = self.trajectory(t)
        e = Xdes - X
        e[2] = math.remainder(e[2], 2.0 * math.pi)
        ed = Vd - Xd
        s = ed + g.lam * e
        Y = self._rg.regressor(self.reg, self.rdata, X, Xd, Vd + g.lam * e, Ad + g.lam * ed, q=q)
        if self.t_last is not None:
            self._check_time(t)
            if self.adaptive:
                self.theta_hat = self.theta_hat + self.dt * self.Gamma.dot(self.Ys_last)
        self.Ys_last = Y.T.dot(s)
        self.t_last = t
        return Y.dot(self.theta_hat) + g.k_d * s


class ComputedTorque(SlotineLiAdaptive):
    """Computed torque with fixed parameters ``theta0`` (module docstring): the Slotine-Li law
    without adaptation, U = Y(X, Xd, Xd_r, Xdd_r) theta0 + K_D s.

    Parameters
    ----------
    reg : ObjectRegressor
        The object's regressor (:class:`~flexdyn.assembly.regressor.ObjectRegressor`).
    trajectory : callable
        ``t -> (X_d, Xd_d, Xdd_d)``, the desired object pose (x, y, theta) [m, m, rad] and
        its first two derivatives.
    gains : Gains
        The law's gains.
    theta0 : array_like, shape (n_params,)
        Initial parameter estimate.
    Gamma : object
        Ignored (the signature of :class:`SlotineLiAdaptive`).
    dt : float
        Sample period [s]; calls must come every ``dt``.
    """

    adaptive = False

    def __init__(self, reg: Any, trajectory: Any, gains: Gains, theta0: Any, dt: float,
                 Gamma: Any = 0.0) -> None:
        super().__init__(reg, trajectory, gains, theta0, 0.0, dt)
