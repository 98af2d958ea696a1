"""Trajectory control of the two-link arm (study S4, group ``control``): joint-space
inverse-dynamics laws (:mod:`flexdyn.control.inverse_dynamics`) designed on the rigid model of
the arm (Pinocchio, the URDF's links, hubs and payload) and run on that rigid model and on the
flexible arm (:class:`flexdyn.flexarm.closed_loop.ClosedFormLoop`) as plants.

Paths: a quintic point-to-point move of the joints (``point``), and a circle of the tip at
constant speed (``circle``) turned into joint references by the planar two-link inverse
kinematics (elbow sign kept; rates and accelerations from the Jacobian: qd_d = J^-1 xd_d,
qdd_d = J^-1 (xdd_d - Jd qd_d); Spong, Hutchinson & Vidyasagar, 2006, ch. 3-4).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from flexdyn.control.trajectories import PointToPoint
from flexdyn.errors import NonPhysicalError
from flexdyn.rigid.arm import ArmModel

__all__ = ["DecentralisedPD", "circle_reference", "joint_reference", "two_link_fk",
           "with_payload_error"]

Array = np.ndarray


def joint_reference(q0: Array, qf: Array, t0: float, tf: float
                    ) -> Callable[[float], tuple[Array, Array, Array]]:
    """Quintic point-to-point joint reference from q0 at t0 to qf at tf (rest to rest),
    holding qf after tf."""
    sig = [PointToPoint(t0, tf, (float(a), 0.0, 0.0), (float(b), 0.0, 0.0), 5)
           for a, b in zip(q0, qf, strict=True)]

    def ref(t: float) -> tuple[Array, Array, Array]:
        v = np.array([s(t) for s in sig])
        return v[:, 0], v[:, 1], v[:, 2]

    return ref


def two_link_fk(l1: float, l2: float, q: Array) -> Array:
    """Tip position (2,) [m] of a planar two-link chain with links l1, l2 at q (2,)."""
    return np.array([l1 * math.cos(q[0]) + l2 * math.cos(q[0] + q[1]),
                     l1 * math.sin(q[0]) + l2 * math.sin(q[0] + q[1])])


def circle_reference(l1: float, l2: float, center: Array, radius: float, period: float,
                     elbow: float = 1.0) -> Callable[[float], tuple[Array, Array, Array]]:
    """Joint reference that moves the tip of a planar two-link chain around a circle
    x_d(t) = c + r (cos(2 pi t / T), sin(2 pi t / T)) [m].

    Raises
    ------
    NonPhysicalError
        Part of the circle is out of reach (|x| > l1 + l2 or < |l1 - l2|).
    """
    c = np.asarray(center, float)
    d = np.linalg.norm(c)
    if d + radius >= l1 + l2 or d - radius <= abs(l1 - l2):
        raise NonPhysicalError(f"circle: expected a path within reach ({abs(l1 - l2):.3g} m < "
                               f"|x| < {l1 + l2:.3g} m), got centre distance {d:.3g} m and "
                               f"radius {radius:.3g} m", name="radius",
                               expected="within reach", got=radius)
    w = 2 * math.pi / period

    def ref(t: float) -> tuple[Array, Array, Array]:
        x = c + radius * np.array([math.cos(w * t), math.sin(w * t)])
        xd = radius * w * np.array([-math.sin(w * t), math.cos(w * t)])
        xdd = -w * w * (x - c)
        c2 = (x @ x - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        q2 = elbow * math.acos(max(-1.0, min(1.0, c2)))
        q1 = math.atan2(x[1], x[0]) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        s1, s12, c1, c12 = math.sin(q1), math.sin(q1 + q2), math.cos(q1), math.cos(q1 + q2)
        J = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
        qd = np.linalg.solve(J, xd)
        w1, w12 = qd[0], qd[0] + qd[1]
        Jd_qd = np.array([-l1 * c1 * w1 ** 2 - l2 * c12 * w12 ** 2,
                          -l1 * s1 * w1 ** 2 - l2 * s12 * w12 ** 2])
        qdd = np.linalg.solve(J, xdd - Jd_qd)
        return np.array([q1, q2]), qd, qdd

    return ref


def with_payload_error(arm: ArmModel, dm: float, lever: float) -> ArmModel:
    """The arm's model with a point mass dm [kg] added to its last body at ``lever`` [m] along
    that body's x axis (a negative dm removes payload): a design model with a payload error."""
    model = arm.model.copy()
    j = model.njoints - 1
    model.inertias[j] = model.inertias[j] + pin.Inertia(float(dm), np.array([lever, 0.0, 0.0]),
                                                        np.zeros((3, 3)))
    if model.inertias[j].mass <= 0:
        raise NonPhysicalError(f"payload error: expected a positive mass of the last body, got "
                               f"{model.inertias[j].mass:.3g} kg", name="dm", expected="> 0",
                               got=float(dm))
    return ArmModel(model, name=f"{arm.name}-design", gravity=arm.gravity)


class DecentralisedPD:
    """tau_j = m_jj (K_p,j e_j + K_v,j e'_j) per joint, m_jj the diagonal of the rigid model's
    M at ``q_scale`` [kg m^2]: joint PD with the computed-torque gains scaled to each joint's
    own inertia and no model coupling, so that each torque feeds back only its own (collocated)
    hub angle (Spong, Hutchinson & Vidyasagar, 2006, sec. 8.2)."""

    def __init__(self, model: ArmModel, reference: Callable[[float], tuple[Array, Array, Array]],
                 kp: Array, kv: Array, q_scale: Array) -> None:
        from flexdyn.rigid import arm as A

        m = np.diag(A.mass_matrix(model, model.create_data(), np.asarray(q_scale, float)))
        self.reference = reference
        self.kp, self.kv = m * np.asarray(kp, float), m * np.asarray(kv, float)

    def __call__(self, t: float, q: Array, v: Array) -> Array:
        qd, vd, _ = self.reference(t)
        return self.kp * (np.asarray(qd) - q) + self.kv * (np.asarray(vd) - v)
