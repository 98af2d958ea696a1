"""A rigid arm driven by joint torque profiles and prescribed joint motions, as a system for
:func:`flexdyn.sim.integrators.integrate`.

Equations (Featherstone, *Rigid Body Dynamics Algorithms*, ch. 7; terms from Pinocchio):

    M(q) a + h(q, v) = tau + tau_c - D v,

with h = C v + G (``nle``), D the diagonal joint viscous damping [N m s/rad], tau the applied
torque profiles (optionally saturated at the URDF effort limits), and tau_c the torques that
enforce prescribed joint motions (nonzero only on prescribed joints P). The free joints F obey
M_FF a_F = (tau - D v - h)_F - M_FP a_P; then tau_c,P = (M a + h + D v - tau)_P.

State x = (q_F, v_F, W_in, W_diss): the work of inputs W_in' = (tau + tau_c) . v and the
dissipated energy W_diss' = v^T D v are integrated as states of their own (energy bookkeeping,
:mod:`flexdyn.sim.result`). Units: rad, rad/s, N m, J.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np

from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.rigid import arm as A
from flexdyn.rigid.arm import ArmModel

if TYPE_CHECKING:  # the simulation layer sits below control/: annotations only
    from flexdyn.control.trajectories import Signal


class ArmSystem:
    """Arm + inputs. ``torques`` and ``motions`` map joint index (0-based, velocity index) to a
    :class:`~flexdyn.control.trajectories.Signal`; a joint cannot be in both.

    Parameters
    ----------
    arm : ArmModel
        The arm.
    torques : mapping of int to Signal, optional
        Joint index -> applied torque signal [N m] (its value's first component).
    motions : mapping of int to Signal, optional
        Joint index -> prescribed motion signal (position [rad], velocity, acceleration).
    damping : float or ndarray, shape (nv,)
        Joint viscous damping [N m s/rad].
    saturate : bool
        Clip the applied torques to the effort limits (:func:`flexdyn.rigid.arm.saturate`).
    frames : tuple of str
        Frames whose world position and rotation are recorded (channels ``FRAME/position``,
        ``FRAME/rotation``).
    law : callable, optional
        Feedback ``law(t, q, v) -> (nv,)`` [N m] added to the torque profiles, evaluated at
        every integrator stage; a law with a ``latch(t, q, v)`` method (a sampled law such as
        :class:`flexdyn.control.sampled.ZeroOrderHold`) is latched at the start of every step.
    """

    def __init__(self, arm: ArmModel, *, torques: Mapping[int, Signal] | None = None,
                 motions: Mapping[int, Signal] | None = None,
                 damping: float | np.ndarray = 0.0, saturate: bool = False,
                 frames: tuple[str, ...] = (),
                 law: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None
                 ) -> None:
        if arm.nq != arm.nv:
            raise NonPhysicalError(f"ArmSystem: expected nq == nv (revolute/prismatic joints), "
                                   f"got nq={arm.nq}, nv={arm.nv}", name="arm", expected="nq == nv",
                                   got=(arm.nq, arm.nv))
        self.arm = arm
        self.data = arm.create_data()
        nv = arm.nv
        self.torques = dict(torques or {})
        self.motions = dict(motions or {})
        for j in (*self.torques, *self.motions):
            if not 0 <= j < nv:
                raise ShapeError(f"input joint index: expected 0..{nv - 1}, got {j}", name="joint",
                                 expected=f"0..{nv - 1}", got=j)
        both = set(self.torques) & set(self.motions)
        if both:
            raise NonPhysicalError(f"joints {sorted(both)} have both a torque and a prescribed "
                                   "motion", name="inputs", expected="one input per joint",
                                   got=sorted(both))
        d = np.asarray(damping, dtype=float)
        if d.size not in (1, nv):
            raise ShapeError(f"damping: expected one value or {nv} values, got {d.size}",
                             name="damping", expected=(1, nv), got=d.size)
        d = np.broadcast_to(d.reshape(-1) if d.size == nv else d.reshape(()), (nv,)).copy()
        if (d < 0).any() or not np.isfinite(d).all():
            raise NonPhysicalError(f"damping: expected finite values >= 0, got {d.tolist()}",
                                   name="damping", expected=">= 0", got=d.tolist())
        self.damping = d
        self.saturate = saturate
        if law is not None and not callable(law):
            raise NonPhysicalError(f"law: expected a callable law(t, q, v), got "
                                   f"{type(law).__name__}", name="law", expected="callable",
                                   got=type(law).__name__)
        self.law = law
        if callable(getattr(law, "latch", None)):
            self.begin_step = self._latch_law
        self.frames = tuple(frames)
        for f in self.frames:
            arm.frame_id(f)
        self.P = np.array(sorted(self.motions), dtype=int)
        self.F = np.array([j for j in range(nv) if j not in self.motions], dtype=int)
        self.nF = len(self.F)
        self._tau_idx = np.array(sorted(self.torques), dtype=int)
        self._tau_sig = [self.torques[j] for j in self._tau_idx]
        self._mot_sig = [self.motions[j] for j in self.P]
        self.units = {"q": "rad", "v": "rad/s", "tau": "N m", "kinetic_energy": "J",
                      "potential_energy": "J", "work_in": "J", "work_diss": "J"}
        for f in self.frames:
            self.units[f"{f}/position"] = "m"
            self.units[f"{f}/rotation"] = "1"
        # work arrays, allocated once
        self._q = np.zeros(nv)
        self._v = np.zeros(nv)
        self._a = np.zeros(nv)
        self._tau = np.zeros(nv)
        self._xdot = np.zeros(2 * self.nF + 2)

    # -- state -------------------------------------------------------------------------------
    def initial_state(self, q0: np.ndarray, v0: np.ndarray) -> np.ndarray:
        """x0 from full joint vectors; prescribed joints take their signal's value at t = 0.

        Parameters
        ----------
        q0 : ndarray, shape (nq,)
            Initial joint configuration [rad].
        v0 : ndarray, shape (nv,)
            Initial joint velocities [rad/s].
        """
        q0 = np.asarray(q0, dtype=float)
        v0 = np.asarray(v0, dtype=float)
        for name, vec in (("q0", q0), ("v0", v0)):
            if vec.shape != (self.arm.nv,):
                raise ShapeError(f"{name}: expected shape ({self.arm.nv},), got {vec.shape}",
                                 name=name, expected=(self.arm.nv,), got=vec.shape)
            if not np.isfinite(vec).all():
                raise NonPhysicalError(f"{name}: expected finite values, got {vec.tolist()}",
                                       name=name, expected="finite", got=vec.tolist())
        return np.concatenate([q0[self.F], v0[self.F], [0.0, 0.0]])

    def full_state(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, v, a_P-filled a) at time t: prescribed joints from their signals.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            State (q_F, v_F, W_in, W_diss) of the free joints F.
        """
        nF = self.nF
        q, v, a = self._q, self._v, self._a
        q[self.F] = x[:nF]
        v[self.F] = x[nF:2 * nF]
        a[:] = 0.0
        for j, sig in zip(self.P, self._mot_sig, strict=True):
            q[j], v[j], a[j] = sig(t)
        return q, v, a

    def applied_torque(self, t: float) -> np.ndarray:
        """Applied joint torques (nv,) [N m] at time t (saturated when ``saturate``; a work
        array, copy to keep).

        Parameters
        ----------
        t : float
            Time [s].
        """
        tau = self._tau
        tau[:] = 0.0
        for j, sig in zip(self._tau_idx, self._tau_sig, strict=True):
            tau[j] = sig(t)[0]
        if self.saturate:
            tau[:] = A.saturate(self.arm, tau)
        return tau

    def _latch_law(self, t: float, x: np.ndarray) -> None:
        """``begin_step`` of an arm under a sampled law: latch it at the start of a step (the
        attribute exists only then, so continuous runs keep the integrator's derivative reuse).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            State (q_F, v_F, W_in, W_diss) of the free joints F.
        """
        q, v, _ = self.full_state(t, x)
        self.law.latch(t, q.copy(), v.copy())

    def _solve(self, t: float, x: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        q, v, a = self.full_state(t, x)
        tau = self.applied_torque(t)
        if self.law is not None:
            tau = tau + np.asarray(self.law(t, q.copy(), v.copy()), float)
            if self.saturate:
                tau = A.saturate(self.arm, tau)
        rhs = tau - self.damping * v
        if len(self.P) == 0:
            a[:] = A.forward_dynamics(self.arm, self.data, q, v, rhs)
            tau_total = tau
        else:
            M = A.mass_matrix(self.arm, self.data, q)
            h = A.nle(self.arm, self.data, q, v)
            F, P = self.F, self.P
            if self.nF:
                b = (rhs - h)[F] - M[np.ix_(F, P)] @ a[P]
                a[F] = np.linalg.solve(M[np.ix_(F, F)], b)
            tau_total = tau.copy()
            tau_total[P] = (M[P] @ a + h[P] + self.damping[P] * v[P])
        return q, v, a, tau_total

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """State derivative: free-joint velocities and accelerations, input power and
        dissipated power.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            State (q_F, v_F, W_in, W_diss) of the free joints F.
        """
        q, v, a, tau_total = self._solve(t, x)
        nF = self.nF
        out = self._xdot
        out[:nF] = v[self.F]
        out[nF:2 * nF] = a[self.F]
        out[2 * nF] = tau_total @ v
        out[2 * nF + 1] = v @ (self.damping * v)
        return out.copy()

    def outputs(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]:
        """Recorded channels: q, v, tau, energies, work and the frames' poses.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray
            State (q_F, v_F, W_in, W_diss) of the free joints F.
        """
        q, v, a, tau_total = self._solve(t, x)
        out = {"q": q.copy(), "v": v.copy(), "tau": np.array(tau_total, copy=True),
               "kinetic_energy": np.array(A.kinetic_energy(self.arm, self.data, q, v)),
               "potential_energy": np.array(A.potential_energy(self.arm, self.data, q)),
               "work_in": np.array(x[2 * self.nF]), "work_diss": np.array(x[2 * self.nF + 1])}
        for f in self.frames:
            oMf = A.frame_placement(self.arm, self.data, q, f)
            out[f"{f}/position"] = np.array(oMf.translation)
            out[f"{f}/rotation"] = np.array(oMf.rotation)
        return out

    def metrics(self, channels: Mapping[str, np.ndarray]) -> dict[str, float | None]:
        """``max_torque_ratio``: peak |tau| / effort limit over joints with a finite positive
        limit (None when no joint has one).

        Parameters
        ----------
        channels : mapping of str to ndarray
            Recorded time series by channel name.
        """
        lim = np.asarray(self.arm.effort_limit, dtype=float)
        ok = np.isfinite(lim) & (lim > 0)
        if not ok.any() or "tau" not in channels:
            return {"max_torque_ratio": None}
        tau = np.abs(np.asarray(channels["tau"]))[:, ok]
        return {"max_torque_ratio": float(np.max(tau / lim[ok])) if tau.size else None}
