"""Joint-space PD control with optional gravity compensation (Spong, Hutchinson & Vidyasagar,
*Robot Modeling and Control*, ch. 8):

    tau = G(q) + Kp (q_ref(t) - q) - Kd qdot,       q_ref(t) = q_c + a sin(2 pi f t),

for one arm (nv joints) with diagonal gains Kp [N m/rad], Kd [N m s/rad]; q_c is the posture the
controller is built around (the initial one in scenarios), a (nv,) [rad] and f [Hz] an optional
slow sinusoidal excursion. Call signature: ``controller(t, q, v) -> tau`` (all (nv,), SI).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.rigid import arm as A
from flexdyn.rigid.arm import ArmModel


class JointPD:
    """The law in the module docstring, for ``arm`` (gains scalar or per joint, >= 0).

    Parameters
    ----------
    arm : ArmModel
        The controlled arm (nv joints).
    q_center : sequence of float, shape (nv,)
        Posture q_c [rad] the reference oscillates about.
    kp : float or sequence of float
        Position gains Kp [N m/rad].
    kd : float or sequence of float
        Velocity gains Kd [N m s/rad].
    gravity_compensation : bool
        Add G(q).
    amplitude : float or sequence of float
        Excursion a [rad] of the reference.
    frequency : float
        Frequency f [Hz] of the reference (>= 0).
    """

    def __init__(self, arm: ArmModel, q_center: Sequence[float], kp: float | Sequence[float],
                 kd: float | Sequence[float], *, gravity_compensation: bool = True,
                 amplitude: float | Sequence[float] = 0.0, frequency: float = 0.0) -> None:
        nv = arm.nv
        self.arm = arm
        self.data = arm.create_data()
        vals = {}
        for name, val in (("kp", kp), ("kd", kd), ("amplitude", amplitude)):
            a = np.asarray(val, dtype=float)
            if a.size not in (1, nv):
                raise ShapeError(f"{name}: expected one value or {nv} values, got {a.size}",
                                 name=name, expected=(1, nv), got=a.size)
            vals[name] = np.broadcast_to(a.reshape(-1) if a.size == nv else a.reshape(()),
                                         (nv,)).copy()
        if (vals["kp"] < 0).any() or (vals["kd"] < 0).any() or frequency < 0:
            raise NonPhysicalError("joint PD: expected kp, kd, frequency >= 0, got "
                                   f"kp={kp}, kd={kd}, frequency={frequency}", name="gains",
                                   expected=">= 0", got=(kp, kd, frequency))
        self.kp, self.kd, self.amplitude = vals["kp"], vals["kd"], vals["amplitude"]
        self.q_center = np.asarray(q_center, dtype=float).copy()
        if self.q_center.shape != (nv,):
            raise ShapeError(f"q_center: expected shape ({nv},), got {self.q_center.shape}",
                             name="q_center", expected=(nv,), got=self.q_center.shape)
        self.frequency = float(frequency)
        self.gravity_compensation = gravity_compensation

    def reference(self, t: float) -> np.ndarray:
        """Reference posture q_ref(t) = q_c + a sin(2 pi f t), shape (nv,) [rad].

        Parameters
        ----------
        t : float
            Time [s].
        """
        return self.q_center + self.amplitude * math.sin(2.0 * math.pi * self.frequency * t)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau = self.kp * (self.reference(t) - q) - self.kd * v
        if self.gravity_compensation:
            tau += A.gravity(self.arm, self.data, q)
        return tau
