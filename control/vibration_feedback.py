"""Active vibration damping laws for piezoelectric sensor/actuator patches (and IFF for a
collocated force or torque sensor), as controllers ``(t, measurement) -> command`` and as
linear realisations for closed-loop eigen-analysis.

Laws (Preumont, *Vibration Control of Active Structures*, 3rd ed., 2011, ch. 6-7; Fanson &
Caughey, "Positive position feedback control for large space structures", AIAA J. 28(4), 1990):

- direct velocity feedback (DVF) on the sensor current i = dQ/dt [A]:
  V = -g s i, s = sgn(r) the sign of the collocated residues (``DirectVelocityFeedback``);
  it adds the damping matrix g s b c^T, hence to first order zeta_k = zeta_s + g |r_k| /
  (2 omega_k), and for a collocated pair (c = b, G(s) s positive real) it is stable for every
  g >= 0;
- positive position feedback (PPF) on the sensor charge Q [C]: a second-order filter
  xi'' + 2 zeta_f omega_f xi' + omega_f^2 xi = omega_f^2 Q, V = g s xi; stable iff
  g G(0) < 1 on a collocated pair, G(0) the static charge per volt (``PositivePositionFeedback``);
- PD on the sensor voltage V_s = Q / C_p: V = -s (K_p V_s + K_v dV_s/dt), its derivative part
  is DVF with g = K_v / C_p (``VoltagePD``);
- integral force feedback (IFF): u = -(g / s) F on a force/torque sensor next to the actuator
  (``IntegralForceFeedback``), stable for every g >= 0 when the transfer function F/u has a
  positive high-frequency gain and its zeros below its poles; on a patch pair (poles below
  zeros) it is refused with :class:`~flexdyn.errors.UnsuitableSensorError`.

Measurement of the patch laws: :class:`PatchMeasurement` (charge and current of each sensor
patch). Each law has a linear realisation (Ak, Bk, Ck, Dk) on its measured signal y
(``measured`` names the model output), u = Ck xk + Dk y, xk' = Ak xk + Bk y; called as a
controller, the law advances xk exactly over the time since the previous call with y held
(zero-order hold: the sampled-data semantics of a control period) and saturates the command
at the actuator voltage limits.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.electromechanical import (
    PiezoBeamModel,
    closed_loop_matrix,
    match_modes,
    zoh,
)
from flexdyn.errors import NonPhysicalError, ShapeError, UnsuitableSensorError, check_positive

Array = NDArray[np.float64]
Realisation = tuple[Array, Array, Array, Array]


@dataclass(slots=True)
class PatchMeasurement:
    """Sensor patch readings: charge (m,) [C] and current (m,) [A] (i = dQ/dt)."""

    charge: Array
    current: Array


def _gains(name: str, value: float | ArrayLike, m: int) -> Array:
    a = np.asarray(value, dtype=float).reshape(-1)
    if a.size not in (1, m):
        raise ShapeError(f"{name}: expected 1 or {m} values, got {a.size}", name=name,
                         expected=(1, m), got=a.size)
    a = np.broadcast_to(a, (m,)).copy()
    if np.any(a < 0) or not np.all(np.isfinite(a)):
        raise NonPhysicalError(f"{name}: expected values >= 0, got {value!r}", name=name,
                               expected=">= 0", got=value)
    return a


def _signs(sign: float | ArrayLike, m: int) -> Array:
    s = np.broadcast_to(np.asarray(sign, dtype=float).reshape(-1), (m,)).copy()
    if not np.all(np.isin(s, (-1.0, 1.0))):
        raise NonPhysicalError(f"sign: expected +1 or -1 per channel, got {sign!r}",
                               name="sign", expected="+1 | -1", got=sign)
    return s


def residue_sign(model: PiezoBeamModel, actuator: int = 0, sensor: int = 0) -> float:
    """sgn of the residues of the channel (that of the largest |r_k| when they differ)."""
    r = model.residues(actuator, sensor)
    return float(np.sign(r[np.argmax(np.abs(r))]))


class VibrationLaw:
    """Base of the active vibration laws on patch measurements: the zero-order-hold state
    update, voltage saturation, and the continuous and sampled closed loops with a
    :class:`~flexdyn.beam.electromechanical.PiezoBeamModel`."""

    measured: str = "current"
    m: int
    limits: Array | None

    def realisation(self) -> Realisation:
        raise NotImplementedError

    def _init_runtime(self, limits: float | ArrayLike | None) -> None:
        if limits is None:
            self.limits = None
        else:
            lim = np.broadcast_to(np.asarray(limits, dtype=float).reshape(-1),
                                  (self.m,)).copy()
            if np.any(~(lim > 0)):
                raise NonPhysicalError(f"voltage_limit: expected values > 0 V, got {limits!r}",
                                       name="voltage_limit", expected="> 0", got=limits)
            self.limits = lim
        self._real = self.realisation()  # the law's constants are fixed once built
        self.x = np.zeros(self._real[0].shape[0])
        self._t: float | None = None
        self._y = np.zeros(self.m)
        self._zoh: dict[float, tuple[Array, Array]] = {}

    def reset(self) -> None:
        """Zero the controller state and forget the previous call."""
        self.x[:] = 0.0
        self._t = None

    def _signal(self, measurement: Any) -> Array:
        if isinstance(measurement, PatchMeasurement):
            y = np.asarray(measurement.current if self.measured == "current"
                           else measurement.charge, dtype=float).reshape(-1)
        else:
            y = np.asarray(measurement, dtype=float).reshape(-1)
        if y.shape != (self.m,):
            raise ShapeError(f"measurement: expected {self.m} values, got {y.shape}",
                             name="measurement", expected=(self.m,), got=y.shape)
        return y

    def __call__(self, t: float, measurement: PatchMeasurement | ArrayLike) -> Array:
        """Command (m,) [V] at time t [s] from the measurement (PatchMeasurement or the
        measured signal itself), saturated at the voltage limits."""
        y = self._signal(measurement)
        Ak, Bk, Ck, Dk = self._real
        if Ak.size and self._t is not None and t > self._t:
            dt = round(float(t - self._t), 15)
            if dt not in self._zoh:
                self._zoh[dt] = zoh(Ak, Bk, dt)
            Phi, Gam = self._zoh[dt]
            self.x = Phi @ self.x + Gam @ self._y
        self._t = float(t)
        self._y = y
        u = Dk @ y
        if Ak.size:
            u += Ck @ self.x
        return u if self.limits is None else np.minimum(np.maximum(u, -self.limits),
                                                        self.limits)

    # --- linear analysis --------------------------------------------------------------------
    def plant_output(self, model: PiezoBeamModel) -> tuple[Array, Array]:
        """(C, D) of the signal this law measures on ``model``."""
        return model.output(self.measured)

    def closed_loop(self, model: PiezoBeamModel) -> Array:
        """Continuous closed-loop matrix of ``model`` under this law (state (x, xk))."""
        C, D = self.plant_output(model)
        self._check_model(model, C)
        return closed_loop_matrix(model.A, model.B, C, D, self.realisation())

    def _check_model(self, model: PiezoBeamModel, C: Array) -> None:
        if C.shape[0] != self.m or model.B.shape[1] != self.m:
            raise ShapeError(f"model: expected {self.m} sensors and actuators, got "
                             f"{C.shape[0]} and {model.B.shape[1]}", name="model",
                             expected=self.m, got=(C.shape[0], model.B.shape[1]))

    def modal_damping(self, model: PiezoBeamModel) -> tuple[Array, Array]:
        """(zeta (n,), lambda (n,)) of the closed loop, matched to the open-loop modes (MAC)."""
        lam, zeta, _ = match_modes(model, self.closed_loop(model))
        return zeta, lam

    def sampled_closed_loop(self, model: PiezoBeamModel, dt: float) -> Array:
        """Transition matrix of the sampled loop (plant and controller ZOH over dt [s]; y
        sampled at the start of each period)."""
        check_positive("dt", dt)
        C, D = self.plant_output(model)
        self._check_model(model, C)
        if np.any(D):
            raise NonPhysicalError("sampled loop: expected a strictly proper measured output "
                                   "(no feedthrough)", name="feedthrough", expected=0.0,
                                   got=float(np.abs(D).max()))
        Phi, Gam = zoh(model.A, model.B, dt)
        Ak, Bk, Ck, Dk = self.realisation()
        if not Ak.size:
            return Phi + Gam @ Dk @ C
        Pk, Gk = zoh(Ak, Bk, dt)
        return np.block([[Phi + Gam @ Dk @ C, Gam @ Ck], [Gk @ C, Pk]])


class DirectVelocityFeedback(VibrationLaw):
    """V = -g s i per channel (decentralised), g (m,) [V/A] >= 0, s = +/-1 (module doc)."""

    measured = "current"

    def __init__(self, gain: float | ArrayLike, sign: float | ArrayLike = 1.0, *, m: int = 1,
                 voltage_limit: float | ArrayLike | None = None) -> None:
        self.m = int(m)
        self.gain = _gains("gain", gain, self.m)
        self.sign = _signs(sign, self.m)
        self._init_runtime(voltage_limit)

    @classmethod
    def for_model(cls, model: PiezoBeamModel, gain: float | ArrayLike,
                  voltage_limit: float | ArrayLike | None = None) -> DirectVelocityFeedback:
        """DVF on the diagonal channels of ``model`` with s = sgn(r) of each channel."""
        m = len(model.sensors)
        s = [residue_sign(model, k, k) for k in range(m)]
        return cls(gain, s, m=m, voltage_limit=voltage_limit)

    def realisation(self) -> Realisation:
        z = np.zeros((0, 0))
        return (z, np.zeros((0, self.m)), np.zeros((self.m, 0)),
                np.diag(-self.gain * self.sign))


class PositivePositionFeedback(VibrationLaw):
    """PPF on the sensor charge: filter omega_f [rad/s], zeta_f, V = g s xi, g (m,) [V/C]."""

    measured = "charge"

    def __init__(self, gain: float | ArrayLike, omega_f: float | ArrayLike,
                 zeta_f: float | ArrayLike = 0.5, sign: float | ArrayLike = 1.0, *, m: int = 1,
                 voltage_limit: float | ArrayLike | None = None) -> None:
        self.m = int(m)
        self.gain = _gains("gain", gain, self.m)
        self.omega_f = _gains("omega_f", omega_f, self.m)
        self.zeta_f = _gains("zeta_f", zeta_f, self.m)
        if np.any(self.omega_f <= 0):
            raise NonPhysicalError(f"omega_f: expected > 0 rad/s, got {omega_f!r}",
                                   name="omega_f", expected="> 0", got=omega_f)
        self.sign = _signs(sign, self.m)
        self._init_runtime(voltage_limit)

    def realisation(self) -> Realisation:
        m = self.m
        Ak = np.zeros((2 * m, 2 * m))
        Bk = np.zeros((2 * m, m))
        Ck = np.zeros((m, 2 * m))
        for k in range(m):
            w, z = self.omega_f[k], self.zeta_f[k]
            Ak[2 * k: 2 * k + 2, 2 * k: 2 * k + 2] = [[0.0, 1.0], [-w * w, -2.0 * z * w]]
            Bk[2 * k + 1, k] = w * w
            Ck[k, 2 * k] = self.gain[k] * self.sign[k]
        return Ak, Bk, Ck, np.zeros((m, m))

    @staticmethod
    def stability_limit(model: PiezoBeamModel, actuator: int = 0, sensor: int = 0) -> float:
        """The gain g = 1 / |G(0)| at which a collocated PPF loop loses stability [V/C]."""
        return 1.0 / abs(model.dc_gain(actuator, sensor))


class VoltagePD(VibrationLaw):
    """V = -s (K_p V_s + K_v dV_s/dt) on the sensor voltage V_s = Q / C_p, realised on the
    charge and current of each sensor: V = -s (K_p Q + K_v i) / C_p."""

    measured = "charge+current"

    def __init__(self, kp: float | ArrayLike, kv: float | ArrayLike,
                 capacitance: float | ArrayLike, sign: float | ArrayLike = 1.0, *, m: int = 1,
                 voltage_limit: float | ArrayLike | None = None) -> None:
        self.m = int(m)
        self.kp = _gains("kp", kp, self.m)
        self.kv = _gains("kv", kv, self.m)
        self.capacitance = _gains("capacitance", capacitance, self.m)
        if np.any(self.capacitance <= 0):
            raise NonPhysicalError(f"capacitance: expected > 0 F, got {capacitance!r}",
                                   name="capacitance", expected="> 0", got=capacitance)
        self.sign = _signs(sign, self.m)
        self._init_runtime(voltage_limit)

    def realisation(self) -> Realisation:
        m = self.m
        Dk = np.hstack([np.diag(-self.sign * self.kp / self.capacitance),
                        np.diag(-self.sign * self.kv / self.capacitance)])
        return np.zeros((0, 0)), np.zeros((0, 2 * m)), np.zeros((m, 0)), Dk

    def derivative_part(self) -> DirectVelocityFeedback:
        """The derivative term as DVF: g = K_v / C_p, same sign."""
        return DirectVelocityFeedback(self.kv / self.capacitance, self.sign, m=self.m)

    def _signal(self, measurement: Any) -> Array:
        if isinstance(measurement, PatchMeasurement):
            y = np.concatenate([np.asarray(measurement.charge, dtype=float).reshape(-1),
                                np.asarray(measurement.current, dtype=float).reshape(-1)])
        else:
            y = np.asarray(measurement, dtype=float).reshape(-1)
        if y.shape != (2 * self.m,):
            raise ShapeError(f"measurement: expected charge and current ({2 * self.m} "
                             f"values), got {y.shape}", name="measurement",
                             expected=(2 * self.m,), got=y.shape)
        return y

    def plant_output(self, model: PiezoBeamModel) -> tuple[Array, Array]:
        Cq, Dq = model.output("charge")
        Ci, Di = model.output("current")
        return np.vstack([Cq, Ci]), np.vstack([Dq, Di])

    def _check_model(self, model: PiezoBeamModel, C: Array) -> None:
        if C.shape[0] != 2 * self.m or model.B.shape[1] != self.m:
            raise ShapeError(f"model: expected {self.m} sensors and actuators, got "
                             f"{C.shape[0] // 2} and {model.B.shape[1]}", name="model",
                             expected=self.m, got=(C.shape[0] // 2, model.B.shape[1]))


FORCE_SENSORS = ("joint-torque", "force")


class IntegralForceFeedback(VibrationLaw):
    """u = -(g / s) y on a collocated force or torque sensor y [N or N m], g >= 0 [1/s per
    unit of u/y]; ``sensor`` must be one of FORCE_SENSORS (a patch model is refused).

    Sign: y is taken with the convention that the high-frequency gain of y / u is positive
    (for an active strut, the strut's own stiffness: y is the compression force).
    """

    measured = "force"

    def __init__(self, gain: float | ArrayLike, sensor: str | Any = "joint-torque", *,
                 m: int = 1, voltage_limit: float | ArrayLike | None = None) -> None:
        if isinstance(sensor, PiezoBeamModel) or sensor not in FORCE_SENSORS:
            got = type(sensor).__name__ if not isinstance(sensor, str) else sensor
            raise UnsuitableSensorError(
                "integral force feedback: expected a force or torque sensor next to the "
                f"actuator {FORCE_SENSORS}, got {got!r} (a piezo patch pair has its poles "
                "below its zeros: IFF on it is unstable)", law="IFF", sensor=got,
                expected=FORCE_SENSORS)
        self.sensor = sensor
        self.m = int(m)
        self.gain = _gains("gain", gain, self.m)
        self._init_runtime(voltage_limit)

    def realisation(self) -> Realisation:
        m = self.m
        return np.zeros((m, m)), np.eye(m), np.diag(-self.gain), np.zeros((m, m))

    def closed_loop(self, model: Any) -> Array:
        if isinstance(model, PiezoBeamModel):
            raise UnsuitableSensorError("integral force feedback: the model's sensors are "
                                        "piezo patches, expected a force/torque output",
                                        law="IFF", sensor="patch", expected=FORCE_SENSORS)
        A, B, C, D = model
        return closed_loop_matrix(A, B, C, D, self.realisation())

    def closed_loop_plant(self, A: ArrayLike, B: ArrayLike, C: ArrayLike,
                          D: ArrayLike) -> Array:
        """Closed-loop matrix of a plant (A, B, C, D) whose output is the force signal."""
        return closed_loop_matrix(A, B, C, D, self.realisation())


# --------------------------------------------------------------------------------------------
# sampled-data stability
# --------------------------------------------------------------------------------------------
def spectral_radius(Phi: ArrayLike) -> float:
    """max |mu| of a transition matrix."""
    return float(np.max(np.abs(np.linalg.eigvals(np.asarray(Phi, dtype=float)))))


def largest_stable_gain(model: PiezoBeamModel, make_law: Callable[[float], VibrationLaw], dt: float,
                        g_max: float, *, g_min: float | None = None, rel_tol: float = 1e-3
                        ) -> float:
    """Largest gain g in (g_min, g_max] for which the loop sampled at dt [s] is stable
    (spectral radius < 1), by bisection in log g between a stable g_min (default
    g_max * 1e-8) and the first unstable gain; returns g_max when g_max itself is stable.
    ``make_law(g)`` builds the law at gain g."""
    check_positive("g_max", g_max)
    lo = g_max * 1e-8 if g_min is None else check_positive("g_min", g_min)

    def stable(g: float) -> bool:
        return spectral_radius(make_law(g).sampled_closed_loop(model, dt)) < 1.0

    if stable(g_max):
        return float(g_max)
    if not stable(lo):
        raise NonPhysicalError(f"g_min: expected a stable lower gain, got {lo!r} unstable",
                               name="g_min", expected="stable", got=lo)
    hi = float(g_max)
    while hi / lo > 1.0 + rel_tol:
        mid = float(np.sqrt(lo * hi))
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return lo


def critical_gain(model: PiezoBeamModel, make_law: Callable[[float], VibrationLaw], g_lo: float,
                  g_hi: float, rel_tol: float = 1e-4) -> float:
    """Gain [law units] where the continuous loop crosses into instability, by bisection in
    log g between a stable g_lo and an unstable g_hi (max Re(eig) of the closed loop)."""
    def growth(g: float) -> float:
        return float(np.max(np.linalg.eigvals(make_law(g).closed_loop(model)).real))

    if growth(g_lo) >= 0.0 or growth(g_hi) < 0.0:
        raise NonPhysicalError("critical gain: expected g_lo stable and g_hi unstable, got "
                               f"[{g_lo}, {g_hi}]", name="gains", expected="bracket",
                               got=(g_lo, g_hi))
    lo, hi = float(g_lo), float(g_hi)
    while hi / lo > 1.0 + rel_tol:
        mid = float(np.sqrt(lo * hi))
        if growth(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return float(np.sqrt(lo * hi))


def first_order_dvf_damping(model: PiezoBeamModel, gain: float, actuator: int = 0,
                            sensor: int = 0) -> Array:
    """First-order DVF damping ratios zeta_k = zeta_s,k + g |r_k| / (2 omega_k) (n,) for the
    channel with V = -g sgn(r) i (modal damping models only)."""
    if model.zeta is None:
        raise NonPhysicalError("model: expected modal damping ratios, got a damping matrix",
                               name="damping", expected="modal ratios", got="matrix")
    r = model.residues(actuator, sensor)
    s = residue_sign(model, actuator, sensor)
    return model.zeta + gain * s * r / (2.0 * model.omega)


def solve_lyapunov_margin(A_cl: ArrayLike) -> float:
    """Smallest eigenvalue of P solving A_cl^T P + P A_cl = -I (scipy): > 0 iff A_cl is
    Hurwitz; an independent check of stability beside the eigenvalues."""
    A = np.asarray(A_cl, dtype=float)
    P = scipy.linalg.solve_continuous_lyapunov(A.T, -np.eye(A.shape[0]))
    return float(np.min(np.linalg.eigvalsh(0.5 * (P + P.T))))


@dataclass
class SampledRun:
    """Result of :func:`simulate_sampled`: t (N + 1,) [s], x (N + 1, 2 n) modal states,
    u (N, m) [V] commands held over each period, tip (N + 1,) [m] tip displacement, charge
    (N + 1, m_s) [C] sensor charges."""

    t: Array
    x: Array
    u: Array
    tip: Array
    charge: Array


def simulate_sampled(model: PiezoBeamModel, law: Callable[[float, PatchMeasurement], Array]
                     | None, x0: ArrayLike, dt: float, duration: float) -> SampledRun:
    """Time response of ``model`` under a sampled law: the plant is stepped exactly over each
    period dt [s] (ZOH, one matrix exponential) with the command u_k = law(t_k, measurement
    at t_k) held; ``law`` None is the open loop. x0 (2 n,) the initial modal state."""
    check_positive("dt", dt)
    N = int(round(check_positive("duration", duration) / dt))
    Phi, Gam = zoh(model.A, model.B, dt)
    Cq, _ = model.output("charge")
    Ci, _ = model.output("current")
    Ct, _ = model.output("tip")
    x = np.asarray(x0, dtype=float).copy()
    if x.shape != (2 * model.n,):
        raise ShapeError(f"x0: expected shape ({2 * model.n},), got {x.shape}", name="x0",
                         expected=(2 * model.n,), got=x.shape)
    X = np.empty((N + 1, 2 * model.n))
    U = np.zeros((N, model.B.shape[1]))
    X[0] = x
    if law is None:  # linear and input-free: x_k = V diag(mu^k) V^-1 x0, all k at once
        mu, V = np.linalg.eig(Phi)
        c = np.linalg.solve(V, x.astype(complex))
        k = np.arange(N + 1)[:, None]
        X[:] = ((np.exp(k * np.log(mu)[None, :]) * c[None, :]) @ V.T).real
    else:
        for k in range(N):
            U[k] = law(k * dt, PatchMeasurement(Cq @ X[k], Ci @ X[k]))
            X[k + 1] = Phi @ X[k] + Gam @ U[k]
    t = dt * np.arange(N + 1)
    return SampledRun(t=t, x=X, u=U, tip=X @ Ct[0], charge=X @ Cq.T)
