"""Joint-space inverse-dynamics control of rigid-model arms: computed torque, computed torque
with integral action, and the robust inverse-dynamics law (Spong, Hutchinson & Vidyasagar,
2006, *Robot Modeling and Control*, ch. 8: secs. 8.3 and 8.4).

Each law is ``law(t, q, v) -> tau`` [N m] on joint angles q [rad] and rates v [rad/s], its
model terms M_hat(q) (nv, nv) and h_hat(q, v) = C_hat v + g_hat (nv,) from an
:class:`~flexdyn.rigid.arm.ArmModel` (Pinocchio); the reference ``reference(t) -> (q_d, qd_d,
qdd_d)``, each (nv,). With the error e = q_d - q:

* computed torque: tau = M_hat (qdd_d + K_v e' + K_p e) + h_hat. On the exact model the error
  obeys e'' + K_v e' + K_p e = 0 per joint; with K_p = w^2, K_v = 2 w (critical damping) from
  rest e(t) = e0 (1 + w t) exp(-w t). With a model error at rest (e' = 0, q_d constant) the
  error settles where K_p e = M_hat(q)^-1 (g(q) - g_hat(q)).
* integral action: the outer loop adds K_i integral e dt; evaluated as a sampled law (one call
  per sample, the integral advanced by the rectangle rule over the period), it removes a
  constant steady error.
* robust (sec. 8.4.2): tau = M_hat (qdd_d + K_v e' + K_p e + dv) + h_hat with
  dv = rho z / |z| for |z| > eps and rho z / eps inside the boundary layer, z = B^T P x,
  x = (e, e'), B = (0, I), P the solution of A^T P + P A = -Q for the error dynamics
  A = [[0, I], [-K_p, -K_v]]; rho bounds the uncertainty |eta| of the outer loop. The error
  then enters and stays in a neighbourhood of zero that shrinks with eps (uniform ultimate
  boundedness).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.rigid import arm as A
from flexdyn.rigid.arm import ArmModel

__all__ = ["ComputedTorque", "IntegralComputedTorque", "RobustInverseDynamics",
           "critical_gains", "hold_reference"]

Array = NDArray[np.float64]
Reference = Callable[[float], tuple[ArrayLike, ArrayLike, ArrayLike]]


def critical_gains(omega: ArrayLike) -> tuple[Array, Array]:
    """(K_p, K_v) = (w^2, 2 w) per joint: critically damped error dynamics at w [rad/s]."""
    w = np.asarray(omega, float)
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise NonPhysicalError(f"omega: expected finite rates > 0 rad/s, got {w.tolist()}",
                               name="omega", expected="> 0", got=w.tolist())
    return w * w, 2.0 * w


def _gains(name: str, value: ArrayLike, nv: int, positive: bool = True) -> Array:
    g = np.broadcast_to(np.asarray(value, float), (nv,)).copy() if np.ndim(value) == 0 else \
        np.asarray(value, float)
    if g.shape != (nv,):
        raise ShapeError(f"{name}: expected a value or shape ({nv},), got {np.shape(value)}",
                         name=name, expected=(nv,), got=np.shape(value))
    if not np.all(np.isfinite(g)) or np.any(g < 0) or (positive and np.any(g == 0)):
        raise NonPhysicalError(f"{name}: expected finite gains {'>' if positive else '>='} 0, "
                               f"got {g.tolist()}", name=name,
                               expected="> 0" if positive else ">= 0", got=g.tolist())
    return g


class ComputedTorque:
    """tau = M_hat(q) (qdd_d + K_v e' + K_p e) + h_hat(q, v) (module docstring).

    Parameters
    ----------
    model : ArmModel
        The design model (M_hat, h_hat); may differ from the plant.
    reference : callable
        ``reference(t) -> (q_d, qd_d, qdd_d)`` [rad, rad/s, rad/s^2], each (nv,).
    kp, kv : float or array_like, shape (nv,)
        Position [1/s^2] and rate [1/s] gains.
    """

    def __init__(self, model: ArmModel, reference: Reference, kp: ArrayLike,
                 kv: ArrayLike) -> None:
        self.model, self.data = model, model.create_data()
        self.reference = reference
        self.kp, self.kv = _gains("kp", kp, model.nv), _gains("kv", kv, model.nv)

    def outer(self, t: float, q: Array, v: Array) -> Array:
        """The commanded acceleration qdd_d + K_v e' + K_p e [rad/s^2], (nv,)."""
        qd, vd, ad = (np.asarray(x, float) for x in self.reference(t))
        return ad + self.kv * (vd - v) + self.kp * (qd - q)

    def torque(self, q: Array, v: Array, a: Array) -> Array:
        """M_hat(q) a + h_hat(q, v) [N m]."""
        return (A.mass_matrix(self.model, self.data, q) @ a
                + A.nle(self.model, self.data, q, v))

    def __call__(self, t: float, q: ArrayLike, v: ArrayLike) -> Array:
        q, v = np.asarray(q, float), np.asarray(v, float)
        return self.torque(q, v, self.outer(t, q, v))


class IntegralComputedTorque(ComputedTorque):
    """Computed torque with K_i integral e dt in the outer loop, as a sampled law: each call is
    one sample (wrap it in :class:`flexdyn.control.sampled.ZeroOrderHold` at ``period``); the
    integral adds e(t_k) T after the command of sample k is formed.

    Parameters
    ----------
    model, reference, kp, kv
        As :class:`ComputedTorque`.
    ki : float or array_like, shape (nv,)
        Integral gains [1/s^3].
    period : float
        The sample period T [s] the law is called at.
    """

    def __init__(self, model: ArmModel, reference: Reference, kp: ArrayLike, kv: ArrayLike,
                 ki: ArrayLike, period: float) -> None:
        super().__init__(model, reference, kp, kv)
        self.ki = _gains("ki", ki, model.nv, positive=False)
        if not (np.isfinite(period) and period > 0):
            raise NonPhysicalError(f"period: expected a period > 0 s, got {period!r}",
                                   name="period", expected="> 0", got=period)
        self.period = float(period)
        self.integral = np.zeros(model.nv)

    def reset(self) -> None:
        """Zero the integral (a new run)."""
        self.integral[:] = 0.0

    def __call__(self, t: float, q: ArrayLike, v: ArrayLike) -> Array:
        q, v = np.asarray(q, float), np.asarray(v, float)
        e = np.asarray(self.reference(t)[0], float) - q
        a = self.outer(t, q, v) + self.ki * self.integral
        self.integral += e * self.period
        return self.torque(q, v, a)


class RobustInverseDynamics(ComputedTorque):
    """Computed torque with the robust outer-loop term dv (module docstring).

    Parameters
    ----------
    model, reference, kp, kv
        As :class:`ComputedTorque`.
    rho : float
        Bound on the outer-loop uncertainty [rad/s^2] (> 0).
    eps : float
        Width of the boundary layer of the saturated unit vector (> 0).
    Q : array_like, shape (2 nv, 2 nv), optional
        Positive definite weight of the Lyapunov equation (default the identity).
    """

    def __init__(self, model: ArmModel, reference: Reference, kp: ArrayLike, kv: ArrayLike,
                 rho: float, eps: float, Q: ArrayLike | None = None) -> None:
        super().__init__(model, reference, kp, kv)
        for name, val in (("rho", rho), ("eps", eps)):
            if not (np.isfinite(val) and val > 0):
                raise NonPhysicalError(f"{name}: expected a value > 0, got {val!r}", name=name,
                                       expected="> 0", got=val)
        self.rho, self.eps = float(rho), float(eps)
        n = model.nv
        Aerr = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(self.kp), -np.diag(self.kv)]])
        Qm = np.eye(2 * n) if Q is None else np.asarray(Q, float)
        self.P = scipy.linalg.solve_continuous_lyapunov(Aerr.T, -Qm)
        self.BtP = self.P[n:, :]  # B^T P with B = (0, I)

    def robust_term(self, e: Array, ed: Array) -> Array:
        """dv [rad/s^2], (nv,): rho z / max(|z|, eps) with z = B^T P (e, e')."""
        z = self.BtP @ np.concatenate([e, ed])
        return self.rho * z / max(float(np.linalg.norm(z)), self.eps)

    def __call__(self, t: float, q: ArrayLike, v: ArrayLike) -> Array:
        q, v = np.asarray(q, float), np.asarray(v, float)
        qd, vd, _ = (np.asarray(x, float) for x in self.reference(t))
        a = self.outer(t, q, v) + self.robust_term(qd - q, vd - v)
        return self.torque(q, v, a)


def hold_reference(q_d: ArrayLike) -> Callable[[float], tuple[Array, Array, Array]]:
    """A constant reference q_d [rad] (zero rate and acceleration)."""
    q = np.asarray(q_d, float)
    z = np.zeros_like(q)

    def ref(t: float) -> tuple[Array, Array, Array]:
        return q, z, z

    return ref
