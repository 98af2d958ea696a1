"""Task-priority redundancy resolution with damped least squares and obstacle clearance.

Two tasks x1 = f1(q) (primary, m1 rows) and x2 = f2(q) (secondary, m2 rows) with Jacobians
J1 (m1, n), J2 (m2, n); P1 = I - J1^+ J1 projects onto the null space of J1.

* Nakamura's form (Nakamura, Hanafusa & Yoshikawa, "Task-priority based redundancy control of
  robot manipulators", IJRR 6(2), 1987; Nakamura, *Advanced Robotics: Redundancy and
  Optimization*, 1991):

      qdot = J1^+ x1dot + (J2 P1)^+ (x2dot - J2 J1^+ x1dot).

  The secondary task is met exactly where J2 P1 has full row rank, in the least-squares sense
  (the minimum-norm ``numpy.linalg.lstsq`` solution of (J2 P1) z = x2dot - J2 J1^+ x1dot)
  otherwise. Near an ALGORITHMIC singularity (J2 P1 loses rank while J1 and J2 do not) the
  pseudo-inverse of J2 P1 grows without bound.
* Chiaverini's singularity-robust form (Chiaverini, "Singularity-robust task-priority
  redundancy resolution for real-time kinematic control of robot manipulators", IEEE Trans.
  Robotics and Automation 13(3), 1997):

      qdot = J1^+ x1dot + P1 J2^+ x2dot,

  which keeps the primary task exact (J1 P1 = 0) and stays bounded through algorithmic
  singularities (|qdot| <= |J1^+ x1dot| + |J2^+ x2dot|), at the price of a secondary-task error.
* Damped least squares near kinematic singularities (Nakamura & Hanafusa, "Inverse kinematic
  solutions with singularity robustness for robot manipulator control", J. Dyn. Sys. Meas.
  Control 108, 1986; Wampler, "Manipulator inverse kinematic solutions based on vector
  formulations and damped least-squares methods", IEEE Trans. SMC 16(1), 1986):
  J^# = J^T (J J^T + lambda^2 I)^-1, with a damping that acts only near a singularity, in the
  singular-value form used with numerical filtering (Maciejewski & Klein, "Numerical filtering
  for the operation of robotic manipulators through kinematically singular configurations",
  J. Robotic Systems 5(6), 1988; Nakamura & Hanafusa schedule it on the manipulability instead):
  lambda^2 = (1 - (sigma_min / eps)^2) lambda_max^2 when the smallest singular value sigma_min
  is below eps, else 0 (the pseudo-inverse).

Obstacle clearance (the secondary task of the obstacle-avoidance literature, e.g. Maciejewski
& Klein, "Obstacle avoidance for kinematically redundant manipulators in dynamically varying
environments", IJRR 4(3), 1985): for each obstacle, the point of the arm nearest to it at
distance d; inside the influence distance d_i the task is the scalar clearance with Jacobian
n^T J_p (n the unit normal from the obstacle to that point, J_p the point's (2 or 3, n)
position Jacobian) and the commanded rate x2dot = k (d_i - d) > 0 (push out); outside d_i it is
inactive.

Spheres of influence (the rule is this project's: the source asks only that the zone grows
with the link flexibility and the aggressiveness of the motion): the influence distance around
an obstacle is

    d_i = d_0 + kappa |w_pred|,

with d_0 the clearance a rigid arm keeps, w_pred the elastic deflection of the arm at the point
nearest to the obstacle predicted from the model on the quasi-static manifold of the planned
motion (:func:`predicted_modal_coordinates`: the elastic rows of B nuddot + H + K nu = 0 with
the planned joint rates and accelerations, B_dt thetaddot + H_d + K_dd delta = 0), and kappa = 2
the dynamic amplification of an undamped mode under a suddenly applied load (the largest
response to a step is twice the static one).

A 2-joint planar arm has no redundancy for a 2-D tip task. What a study of such an arm can use
is a SCALAR primary task, the progress along the planned path (s = u^T (p_tip - p_start) with u
the unit direction of the current path segment: J1 = u^T J_tip, one row), which leaves a
one-dimensional null space for the clearance task. :func:`progress_task` builds it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.flexarm.collision import Obstacle
from flexdyn.flexarm.minimal_form import flexible_arm_terms
from flexdyn.flexarm.model import FlexArm
from flexdyn.rigid import arm as rigid_arm
from flexdyn.rigid.arm import ArmData, ArmModel

Array = NDArray[np.float64]

__all__ = ["DampingSettings", "Obstacle", "damped_pinv", "null_projector", "nakamura",
           "chiaverini", "clearance_task", "progress_task", "predicted_modal_coordinates",
           "influence_distance", "position_task", "predicted_deflection",
           "DYNAMIC_AMPLIFICATION"]

#: kappa of the sphere-of-influence rule: a suddenly applied load deflects an undamped mode up
#: to twice its static deflection.
DYNAMIC_AMPLIFICATION = 2.0


@dataclass(frozen=True)
class DampingSettings:
    """Variable damping of the least-squares inverse (module docstring).

    Parameters
    ----------
    threshold : float
        eps: damping starts when the smallest singular value is below it (>= 0; 0: never).
    max_damping : float
        lambda_max (>= 0), the damping at sigma_min = 0.
    """

    threshold: float = 0.0
    max_damping: float = 0.0

    def __post_init__(self) -> None:
        if not (self.threshold >= 0.0 and self.max_damping >= 0.0):
            raise NonPhysicalError("damping: expected threshold, max_damping >= 0, got "
                                   f"{self.threshold}, {self.max_damping}", name="damping",
                                   expected=">= 0", got=(self.threshold, self.max_damping))

    def lambda2(self, sigma_min: float) -> float:
        """lambda^2 at the smallest singular value sigma_min.

        Parameters
        ----------
        sigma_min : float
            Smallest singular value of the Jacobian.
        """
        if self.threshold == 0.0 or sigma_min >= self.threshold:
            return 0.0
        return (1.0 - (sigma_min / self.threshold) ** 2) * self.max_damping ** 2


NO_DAMPING = DampingSettings()


def damped_pinv(J: ArrayLike, damping: DampingSettings = NO_DAMPING,
                rcond: float = 1e-12) -> Array:
    """J^# (n, m) of J (m, n): V diag(sigma / (sigma^2 + lambda^2)) U^T with lambda from
    ``damping`` (module docstring); without damping the Moore-Penrose pseudo-inverse
    (singular values below rcond sigma_max dropped, as ``numpy.linalg.pinv``).

    Parameters
    ----------
    J : array_like, shape (m, n)
        Jacobian.
    damping : DampingSettings
        Variable damping (default none).
    rcond : float
        Relative cut-off of the undamped pseudo-inverse.
    """
    J = np.atleast_2d(np.asarray(J, float))
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    smin = float(s.min()) if s.size else 0.0
    lam2 = damping.lambda2(smin)
    if lam2 == 0.0:
        return np.linalg.pinv(J, rcond=rcond)
    return (Vt.T * (s / (s * s + lam2))) @ U.T


def null_projector(J: ArrayLike, J_pinv: ArrayLike | None = None) -> Array:
    """P = I - J^+ J (n, n), the orthogonal projector onto the null space of J (m, n).

    Parameters
    ----------
    J : array_like, shape (m, n)
        Jacobian.
    J_pinv : array_like, shape (n, m), optional
        Its pseudo-inverse (default ``numpy.linalg.pinv(J)``).
    """
    J = np.atleast_2d(np.asarray(J, float))
    Jp = np.linalg.pinv(J) if J_pinv is None else np.asarray(J_pinv, float)
    return np.eye(J.shape[1]) - Jp @ J


def _tasks(J1: ArrayLike, dx1: ArrayLike, J2: ArrayLike, dx2: ArrayLike
           ) -> tuple[Array, Array, Array, Array]:
    J1 = np.atleast_2d(np.asarray(J1, float))
    J2 = np.atleast_2d(np.asarray(J2, float))
    dx1 = np.asarray(dx1, float).reshape(-1)
    dx2 = np.asarray(dx2, float).reshape(-1)
    if (J1.shape[1] != J2.shape[1] or dx1.size != J1.shape[0] or dx2.size != J2.shape[0]):
        raise ShapeError(f"tasks: expected J1 (m1, n), dx1 (m1,), J2 (m2, n), dx2 (m2,), got "
                         f"{J1.shape}, {dx1.shape}, {J2.shape}, {dx2.shape}", name="tasks",
                         expected="consistent shapes",
                         got=(J1.shape, dx1.shape, J2.shape, dx2.shape))
    return J1, dx1, J2, dx2


def nakamura(J1: ArrayLike, dx1: ArrayLike, J2: ArrayLike, dx2: ArrayLike,
             damping: DampingSettings = NO_DAMPING) -> Array:
    """Joint rates (n,) of Nakamura's task-priority form (module docstring); the damping
    applies to both inverses (J1 and J2 P1).

    Parameters
    ----------
    J1 : array_like, shape (m1, n)
        Primary Jacobian.
    dx1 : array_like, shape (m1,)
        Primary task rate.
    J2 : array_like, shape (m2, n)
        Secondary Jacobian.
    dx2 : array_like, shape (m2,)
        Secondary task rate.
    damping : DampingSettings
        Variable damping of the least-squares inverses.
    """
    J1, dx1, J2, dx2 = _tasks(J1, dx1, J2, dx2)
    J1p = damped_pinv(J1, damping)
    q1 = J1p @ dx1
    P1 = null_projector(J1, np.linalg.pinv(J1))
    return q1 + damped_pinv(J2 @ P1, damping) @ (dx2 - J2 @ q1)


def chiaverini(J1: ArrayLike, dx1: ArrayLike, J2: ArrayLike, dx2: ArrayLike,
               damping: DampingSettings = NO_DAMPING) -> Array:
    """Joint rates (n,) of Chiaverini's singularity-robust form (module docstring); the
    damping applies to both inverses (J1 and J2).

    Parameters
    ----------
    J1 : array_like, shape (m1, n)
        Primary Jacobian.
    dx1 : array_like, shape (m1,)
        Primary task rate.
    J2 : array_like, shape (m2, n)
        Secondary Jacobian.
    dx2 : array_like, shape (m2,)
        Secondary task rate.
    damping : DampingSettings
        Variable damping of the least-squares inverses.
    """
    J1, dx1, J2, dx2 = _tasks(J1, dx1, J2, dx2)
    P1 = null_projector(J1, np.linalg.pinv(J1))
    return damped_pinv(J1, damping) @ dx1 + P1 @ (damped_pinv(J2, damping) @ dx2)


# ---------------------------------------------------------------------------------------------
# obstacles, clearance task, progress task, spheres of influence
# ---------------------------------------------------------------------------------------------

def clearance_task(points: ArrayLike, jacobians: ArrayLike, obstacles: Sequence[Obstacle],
                   influence: float | Sequence[float], gain: float, link_radius: float = 0.0
                   ) -> tuple[Array, Array, Array]:
    """The clearance tasks of the obstacles whose clearance is inside their influence
    distance (module docstring).

    Parameters
    ----------
    points : array_like, shape (p, k)
        Points sampled along the arm (k = 2 or 3) [m].
    jacobians : array_like, shape (p, k, n)
        Their position Jacobians.
    obstacles : sequence of Obstacle
        Circles / spheres (:class:`flexdyn.flexarm.collision.Obstacle`).
    influence : float or sequence of float
        Influence distance d_i per obstacle [m] (clearance below it activates the task).
    gain : float
        k [1/s] of the commanded clearance rate k (d_i - d).
    link_radius : float
        Radius of the arm's cross-section [m]: clearance = |p - c| - R - link_radius.

    Returns
    -------
    J2 : ndarray, shape (a, n)
        Rows n^T J_p of the active obstacles.
    dx2 : ndarray, shape (a,)
        Commanded clearance rates [m/s].
    clearance : ndarray, shape (len(obstacles),)
        Clearance of every obstacle [m] (negative: penetration).
    """
    P = np.asarray(points, float)
    Jp = np.asarray(jacobians, float)
    if P.ndim != 2 or Jp.shape[:2] != P.shape:
        raise ShapeError(f"points (p, k) and jacobians (p, k, n): got {P.shape}, {Jp.shape}",
                         name="points", expected="(p, k), (p, k, n)", got=(P.shape, Jp.shape))
    di = np.broadcast_to(np.asarray(influence, float), (len(obstacles),))
    rows, rates, clear = [], [], []
    for ob, d_inf in zip(obstacles, di, strict=True):
        c = np.asarray(ob.centre, float)
        r = P - c
        dist = np.linalg.norm(r, axis=1)
        k = int(np.argmin(dist))
        d = float(dist[k]) - ob.radius - link_radius
        clear.append(d)
        if d < d_inf:
            n = r[k] / max(float(dist[k]), 1e-300)
            rows.append(n @ Jp[k])
            rates.append(gain * (d_inf - d))
    nv = Jp.shape[2]
    return (np.array(rows).reshape(-1, nv), np.array(rates, float), np.array(clear, float))


def position_task(arm: ArmModel, data: ArmData, q: ArrayLike, frame: str | int,
                  planar: bool | None = None, offset: ArrayLike | None = None
                  ) -> tuple[Array, Array]:
    """Position p and position Jacobian J_p of a point fixed in a frame of any arm from URDF
    (Pinocchio, world axes): the frame origin, or the point at ``offset`` (3,) in the frame's
    axes, J_p = J_o - [p - o]_x J_w (J_o, J_w the ``local_world_aligned`` linear and angular
    rows). (2,), (2, nv) rows (x, y) for a planar arm, else (3,), (3, nv).

    Parameters
    ----------
    arm : ArmModel
        The arm (:func:`flexdyn.rigid.load_arm`).
    data : ArmData
        Its work data; overwritten.
    q : array_like, shape (nq,)
        Joint configuration [rad, m].
    frame : str or int
        Frame name or index.
    planar : bool, optional
        Planar rows (default: ``arm.is_planar``).
    offset : array_like, shape (3,), optional
        The point in the frame's axes [m] (default: the origin).
    """
    q = np.asarray(q, float)
    M = rigid_arm.frame_placement(arm, data, q, frame)
    J = rigid_arm.frame_jacobian(arm, data, q, frame)
    o = np.array(M.translation)
    if offset is None:
        p, Jp = o, J[:3].copy()
    else:
        r = np.asarray(M.rotation) @ np.asarray(offset, float)
        p = o + r
        skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        Jp = J[:3] - skew @ J[3:]
    if arm.is_planar if planar is None else planar:
        return p[:2], Jp[:2]
    return p, Jp


def progress_task(tip_jacobian: ArrayLike, direction: ArrayLike) -> Array:
    """J1 = u^T J_tip (1, n): the rate of progress of the tip along the unit direction u of
    the planned path (module docstring; the primary task of a 2-joint planar arm).

    Parameters
    ----------
    tip_jacobian : array_like, shape (k, n)
        Position Jacobian of the tip (k = 2 or 3).
    direction : array_like, shape (k,)
        Path direction (normalised here).
    """
    u = np.asarray(direction, float)
    nu = float(np.linalg.norm(u))
    if not nu > 0.0:
        raise NonPhysicalError("progress task: expected a non-zero direction, got "
                               f"{direction}", name="direction", expected="|u| > 0", got=nu)
    return ((u / nu) @ np.asarray(tip_jacobian, float)).reshape(1, -1)


def predicted_modal_coordinates(arm: FlexArm, theta: ArrayLike, thetadot: ArrayLike,
                                thetaddot: ArrayLike) -> Array:
    """Quasi-static modal coordinates delta (nd,) of a flexible-link arm moving with joint
    angles, rates and accelerations (nj,) each: the elastic rows of B nuddot + H + K nu = E tau
    with the modal rates and accelerations zero, solved for delta at the configuration
    (theta, delta = 0): K_dd delta = -(B_dt thetaddot + H_d) (module docstring; gravity, the
    centrifugal and the inertial loads of the planned motion).

    Parameters
    ----------
    arm : FlexArm
        A flexible-link arm with rigid joints.
    theta : array_like, shape (nj,)
        Joint angles [rad].
    thetadot : array_like, shape (nj,)
        Joint rates [rad/s].
    thetaddot : array_like, shape (nj,)
        Joint accelerations [rad/s^2].
    """
    if arm.nm or not arm.nd:
        raise NonPhysicalError("predicted deflection: expected flexible links and rigid joints, "
                               f"got {arm.nd} modal coordinates, {arm.nm} elastic joints",
                               name="arm", expected="nd > 0, nm = 0", got=(arm.nd, arm.nm))
    n, d = arm.nj, arm.nd
    nu = np.concatenate([np.asarray(theta, float), np.zeros(d)])
    nud = np.concatenate([np.asarray(thetadot, float), np.zeros(d)])
    q, v = arm.configure(nu, nud)
    t = flexible_arm_terms(arm, q, v)
    load = t.B[n:n + d, :n] @ np.asarray(thetaddot, float) + t.H[n:n + d]
    return -np.linalg.solve(t.K[n:n + d, n:n + d], load)


def predicted_deflection(arm: FlexArm, theta: ArrayLike, thetadot: ArrayLike,
                         thetaddot: ArrayLike, link: int, station: float) -> float:
    """w_pred [m]: the transverse deflection v(s) = phi_v(s) . delta_link of link ``link`` at
    ``station`` s [m] under the quasi-static modal coordinates of
    :func:`predicted_modal_coordinates` (0 for a rigid link).

    Parameters
    ----------
    arm : FlexArm
        A flexible-link arm with rigid joints.
    theta : array_like, shape (nj,)
        Joint angles [rad].
    thetadot : array_like, shape (nj,)
        Joint rates [rad/s].
    thetaddot : array_like, shape (nj,)
        Joint accelerations [rad/s^2].
    link : int
        Link index (0-based), e.g. :attr:`flexdyn.flexarm.collision.Clearance.link`.
    station : float
        s [m] on that link, e.g. :attr:`flexdyn.flexarm.collision.Clearance.station`.
    """
    if link not in arm.flexible:
        return 0.0
    delta = predicted_modal_coordinates(arm, theta, thetadot, thetaddot)
    phi = arm.body(link).body.station(float(station)).phi_v[0]
    return float(phi @ delta[arm.delta_slices[link]])


def influence_distance(base: float, predicted_deflection: float,
                       amplification: float = DYNAMIC_AMPLIFICATION) -> float:
    """Sphere-of-influence distance d_i = d_0 + kappa |w_pred| [m] (module docstring).

    Parameters
    ----------
    base : float
        d_0 [m], the influence distance of a rigid arm (>= 0).
    predicted_deflection : float
        w_pred [m], the predicted elastic deflection near the obstacle.
    amplification : float
        kappa (>= 0).
    """
    if not (base >= 0.0 and amplification >= 0.0):
        raise NonPhysicalError(f"influence distance: expected base, amplification >= 0, got "
                               f"{base}, {amplification}", name="base", expected=">= 0",
                               got=(base, amplification))
    return float(base + amplification * abs(predicted_deflection))
