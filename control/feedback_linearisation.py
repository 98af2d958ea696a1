"""Feedback linearisation of a flexible arm's joint outputs, and prescribed joint motions.

The law (De Luca & Siciliano, "Inversion-based nonlinear control of robot arms with flexible
links", J. Guidance, Control, and Dynamics 16(6), 1993; Spong, Hutchinson & Vidyasagar, *Robot
Modeling and Control*, 2006, ch. 11, feedback linearisation incl. elastic joints): with y the
actuated coordinates of a :class:`~flexdyn.flexarm.model.FlexArm` (joint angles of rigid
joints, link-side motor angles of elastic joints) and y_d(t) a reference with rate and
acceleration,

    w   = y_d'' - 2 zeta omega (ydot - y_d') - omega^2 (y - y_d),
    tau = S_a(q) w + drift(q, v)            (:mod:`flexdyn.flexarm.inversion`),

imposes yddot = w exactly, so the error e = y - y_d obeys e'' + 2 zeta omega e' + omega^2 e = 0
(omega [rad/s], zeta per joint or shared) while the elastic coordinates follow their internal
dynamics. Evaluated inside the plant's ``rhs`` the law acts at every integrator stage (the
error dynamics hold to the integrator's accuracy); sampled, it goes through
:class:`flexdyn.control.sampled.ZeroOrderHold` (``ZeroOrderHold(law, period)`` as the
``torque`` of :class:`~flexdyn.flexarm.model.FlexArmSystem`, which latches it in
``begin_step``).

Behind an elastic joint the law linearises the MOTOR angle (relative degree 2); the link angle
itself has relative degree 4 (3 with transmission damping,
:func:`flexdyn.flexarm.inversion.relative_degree`) and is not an output of this law.

With omega = 0 and a consistent initial state (y(0) = y_d(0), ydot(0) = y_d'(0)) the law is
pure inversion: :func:`prescribed_joint_motion` integrates the flexible arm under it and returns
the joint torques that make it follow the trajectory, with the elastic response.

Call signature: ``law(t, q, v) -> tau`` (assembly coordinates and velocities (nv,), torques
(nj,) [N m]), the protocol of :class:`~flexdyn.flexarm.model.FlexArmSystem`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.control.trajectories import Signal, stack
from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.flexarm.inversion import actuated_coordinates, closed_form_inversion, inversion
from flexdyn.flexarm.minimal_form import static_deflection
from flexdyn.flexarm.model import FlexArm, FlexArmSystem
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.sim.metrics import energy_balance_rel

Array = NDArray[np.float64]

__all__ = ["FeedbackLinearisingLaw", "PrescribedMotion", "error_response",
           "prescribed_joint_motion"]


def _per_joint(name: str, value: float | Sequence[float], n: int) -> Array:
    a = np.asarray(value, float).reshape(-1)
    if a.size not in (1, n):
        raise ShapeError(f"{name}: expected one value or {n} values, got {a.size}", name=name,
                         expected=(1, n), got=a.size)
    a = np.broadcast_to(a, (n,)).copy()
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise NonPhysicalError(f"{name}: expected finite values >= 0, got {value}", name=name,
                               expected=">= 0", got=value)
    return a


class FeedbackLinearisingLaw:
    """The law of the module docstring.

    Parameters
    ----------
    arm : FlexArm
        The plant model (coupling "full").
    reference : sequence of Signal or array_like
        One :class:`~flexdyn.control.trajectories.Signal` per joint (value [rad], rate,
        acceleration), or a constant target (nj,) [rad].
    omega : float or sequence of float
        Natural frequency of the error dynamics [rad/s] (>= 0).
    zeta : float or sequence of float
        Damping ratio of the error dynamics (>= 0).
    closed_form : ClosedFormArm, optional
        The arm's compiled closed-form model: the law then evaluates the inversion on it
        (:func:`flexdyn.flexarm.inversion.closed_form_inversion`, the same equations, much
        faster); :meth:`torque_minimal` takes minimal coordinates directly.
    """

    def __init__(self, arm: FlexArm, reference: Sequence[Signal] | ArrayLike,
                 omega: float | Sequence[float], zeta: float | Sequence[float] = 1.0,
                 closed_form: ClosedFormArm | None = None) -> None:
        self.arm = arm
        self.closed_form = closed_form
        n = arm.nj
        self.omega = _per_joint("omega", omega, n)
        self.zeta = _per_joint("zeta", zeta, n)
        self.act = actuated_coordinates(arm)
        self._coords = (self.act, np.setdiff1d(np.arange(arm.n_nu), self.act))
        if isinstance(reference, Sequence) and reference and isinstance(reference[0], Signal):
            if len(reference) != n:
                raise ShapeError(f"reference: expected {n} signals, got {len(reference)}",
                                 name="reference", expected=n, got=len(reference))
            self.signals: tuple[Signal, ...] | None = tuple(reference)
            self.target = None
        else:
            tgt = np.asarray(reference, float).reshape(-1)
            if tgt.shape != (n,):
                raise ShapeError(f"reference: expected {n} targets, got {tgt.shape}",
                                 name="reference", expected=(n,), got=tgt.shape)
            self.signals, self.target = None, tgt

    def reference(self, t: float) -> tuple[Array, Array, Array]:
        """(y_d, y_d', y_d'') at time t [s], each (nj,).

        Parameters
        ----------
        t : float
            Time [s].
        """
        if self.signals is None:
            z = np.zeros(self.arm.nj)
            return self.target.copy(), z, z.copy()
        return stack(self.signals, t)

    def command(self, t: float, nu: Array, nudot: Array) -> Array:
        """The outer-loop acceleration w (nj,) [rad/s^2] at minimal coordinates nu and rates
        nudot (n_nu,).

        Parameters
        ----------
        t : float
            Time [s].
        nu : ndarray, shape (n_nu,)
            Minimal coordinates.
        nudot : ndarray, shape (n_nu,)
            Their rates.
        """
        yd, yd1, yd2 = self.reference(t)
        e, e1 = nu[self.act] - yd, nudot[self.act] - yd1
        return yd2 - 2.0 * self.zeta * self.omega * e1 - self.omega ** 2 * e

    def torque_minimal(self, t: float, nu: ArrayLike, nudot: ArrayLike) -> Array:
        """tau (nj,) [N m] at minimal coordinates nu and rates nudot (n_nu,) (on the
        closed-form model when given, else through the assembly).

        Parameters
        ----------
        t : float
            Time [s].
        nu : array_like, shape (n_nu,)
            Minimal coordinates.
        nudot : array_like, shape (n_nu,)
            Their rates.
        """
        nu = np.asarray(nu, float)
        nudot = np.asarray(nudot, float)
        w = self.command(t, nu, nudot)
        if self.closed_form is not None:
            return closed_form_inversion(self.closed_form, nu, nudot, self._coords).torque(w)
        q, v = self.arm.configure(nu, nudot)
        return inversion(self.arm, q, v).torque(w)

    def __call__(self, t: float, q: ArrayLike, v: ArrayLike) -> Array:
        q = np.asarray(q, float)
        v = np.asarray(v, float)
        arm = self.arm
        nu, nud = arm.nu_of(q), arm.S @ v
        w = self.command(t, nu, nud)
        if self.closed_form is not None:
            return closed_form_inversion(self.closed_form, nu, nud, self._coords).torque(w)
        return inversion(arm, q, v).torque(w)


def error_response(e0: float, e0dot: float, omega: float, zeta: float, t: ArrayLike) -> Array:
    """Closed-form solution of e'' + 2 zeta omega e' + omega^2 e = 0 with e(0) = e0,
    e'(0) = e0dot, at the times t (any shape) [s] (under-, critically and over-damped cases).

    Parameters
    ----------
    e0 : float
        Initial error [rad].
    e0dot : float
        Initial error rate [rad/s].
    omega : float
        Natural frequency [rad/s] (> 0).
    zeta : float
        Damping ratio (>= 0).
    t : array_like
        Times [s].
    """
    t = np.asarray(t, float)
    if not omega > 0:
        raise NonPhysicalError(f"omega: expected > 0, got {omega}", name="omega",
                               expected="> 0", got=omega)
    if zeta < 1.0:
        wd = omega * math.sqrt(1.0 - zeta * zeta)
        a = zeta * omega
        return np.exp(-a * t) * (e0 * np.cos(wd * t) + (e0dot + a * e0) / wd * np.sin(wd * t))
    if zeta == 1.0:
        return np.exp(-omega * t) * (e0 + (e0dot + omega * e0) * t)
    s = omega * math.sqrt(zeta * zeta - 1.0)
    r1, r2 = -zeta * omega + s, -zeta * omega - s
    c1 = (e0dot - r2 * e0) / (r1 - r2)
    return c1 * np.exp(r1 * t) + (e0 - c1) * np.exp(r2 * t)


@dataclass(frozen=True)
class PrescribedMotion:
    """The flexible arm driven along a prescribed joint trajectory (module docstring).

    Parameters
    ----------
    t : ndarray
        Sample times (ns,) [s].
    tau : ndarray
        Joint torques (ns, nj) [N m].
    y : ndarray
        Actuated coordinates (ns, nj) [rad].
    y_ref : ndarray
        The prescribed values (ns, nj) [rad].
    delta : ndarray
        Modal coordinates (ns, nd).
    tip_deflection : ndarray
        Tip deflections of the links in their root frames (ns, nj) [m].
    energy_balance_rel : float or None
        Energy balance of the plant under these torques (:mod:`flexdyn.sim.metrics`).
    """

    t: Array
    tau: Array
    y: Array
    y_ref: Array
    delta: Array
    tip_deflection: Array
    energy_balance_rel: float | None


def prescribed_joint_motion(arm: FlexArm, signals: Sequence[Signal], duration: float,
                            dt: float = 1e-3, free0: ArrayLike | None = None,
                            output_dt: float | None = None, omega: float = 0.0,
                            zeta: float = 1.0) -> PrescribedMotion:
    """Integrate the flexible arm under the inversion torque that makes its actuated
    coordinates follow ``signals`` (RK4 at dt, the law at every stage; the elastic
    coordinates start at ``free0`` at rest). With omega = 0 this is pure inversion: exact for
    references whose acceleration is continuous (quintics); a cubic's acceleration jumps at
    its ends, the first RK4 stage of a step takes the left limit and leaves a rate error
    a_jump dt / 6 that pure inversion keeps: give omega > 0 (error dynamics of the law) to
    remove it.

    Parameters
    ----------
    arm : FlexArm
        The arm (coupling "full").
    signals : sequence of Signal
        One per joint (value [rad], rate, acceleration),
        e.g. :class:`~flexdyn.control.trajectories.PointToPoint`.
    duration : float
        Simulated time [s].
    dt : float
        RK4 step [s].
    free0 : array_like, optional
        Initial free coordinates (modal coordinates; link angles of elastic joints), shape
        (n_nu - nj,). Default: rigid joints, the static deflection at y_d(0); elastic joints,
        zero modal coordinates and the link angles at the motor angles.
    output_dt : float, optional
        Recording interval [s] (default dt).
    omega : float
        Natural frequency of the law's error dynamics [rad/s] (0: pure inversion).
    zeta : float
        Their damping ratio.
    """
    law = FeedbackLinearisingLaw(arm, list(signals), omega=omega, zeta=zeta)
    y0, y0d, _ = law.reference(0.0)
    nu0 = np.zeros(arm.n_nu)
    nud0 = np.zeros(arm.n_nu)
    nu0[law.act] = y0
    nud0[law.act] = y0d
    free = np.setdiff1d(np.arange(arm.n_nu), law.act)
    if free0 is None and not arm.nm:
        nu0[free] = static_deflection(arm, y0)[0][free]
    elif free0 is None:
        for k, i in enumerate(arm.flex_joints):  # elastic joints: link angle = motor angle
            nu0[i] = nu0[arm.nj + arm.nd + k]
            nud0[i] = nud0[arm.nj + arm.nd + k]
    else:
        f0 = np.asarray(free0, float)
        if f0.shape != (free.size,):
            raise ShapeError(f"free0: expected shape ({free.size},), got {f0.shape}",
                             name="free0", expected=(free.size,), got=f0.shape)
        nu0[free] = f0
    system = FlexArmSystem(arm, torque=law)
    tr = integrate(system, system.initial_state(nu0, nud0),
                   IntegratorSettings(method="rk4", dt=dt, duration=duration,
                                      output_dt=output_dt), progress=False)
    t, x, ch = tr.arrays()
    nu = np.array([arm.nu_of(xi[:arm.nv]) for xi in x])
    y_ref = np.array([stack(law.signals, ti)[0] for ti in t])
    return PrescribedMotion(t=np.asarray(t), tau=np.asarray(ch["tau"]), y=nu[:, law.act],
                            y_ref=y_ref, delta=nu[:, arm.nj:arm.nj + arm.nd],
                            tip_deflection=np.asarray(ch["tip_deflection"]),
                            energy_balance_rel=energy_balance_rel(
                                ch["kinetic_energy"], ch["potential_energy"], ch["work_in"],
                                ch["work_diss"]))
