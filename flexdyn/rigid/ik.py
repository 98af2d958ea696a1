"""Inverse kinematics: damped least squares on Pinocchio frames, and the closed-form planar 3R
solution used by S0.

* :func:`solve_ik` - iterative damped least squares (Levenberg-Marquardt damping schedule) on
  the SE(3) log error ``log6(target^-1 oMf(q))`` or on the planar error (x, y, theta), with the
  joint limits enforced by clamping every iterate (Siciliano et al., *Robotics: Modelling,
  Planning and Control*, 2009, sec. 3.7; Buss, "Introduction to inverse kinematics with Jacobian
  transpose, pseudoinverse and damped least squares methods", 2004).
* :func:`ik_planar_3r` - wrist point, then the 2R law of cosines (Siciliano et al. 2009,
  sec. 2.12.1; S0 eq. (1) is the forward map it inverts).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from flexdyn.errors import (
    FlexdynError,
    ShapeError,
    UnreachablePoseError,
    check_positive,
)
from flexdyn.rigid.arm import (
    ArmData,
    ArmModel,
    _as_vector,
    _check_data,
    _fid,
    planar_jacobian,
    planar_pose,
)

__all__ = ["IKResult", "ik_planar_3r", "solve_ik", "wrap_angle"]

_LAMBDA_MAX = 1e10  # damping at which the iteration is declared stuck (step ~ 1e-10 |J^T e|)
_MAX_STEP = 0.5  # rad (or m): largest joint change per iteration (keeps the linearisation local)
_EDGE_TOL = 1e-12  # |cos q2| up to 1 + this counts as the workspace boundary (round-off)


@dataclass(frozen=True, slots=True)
class IKResult:
    """Outcome of :func:`solve_ik`.

    Attributes
    ----------
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    residual : float
        Final error norm (SE(3): the norm of log6, mixing metres and radians; planar: the
        norm of (dx, dy, dtheta)).
    iterations : int
        Number of Jacobian evaluations.
    converged : bool
        residual <= tol.
    """

    q: np.ndarray
    residual: float
    iterations: int
    converged: bool


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped to [-pi, pi).

    Parameters
    ----------
    a : float or ndarray
        Angle(s) [rad].
    """
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi if isinstance(a, np.ndarray) else (
        (a + math.pi) % (2.0 * math.pi) - math.pi)


def _as_target(target: Any, planar: bool) -> pin.SE3 | np.ndarray:
    if planar:
        return _as_vector(target, 3, "target").copy()
    if isinstance(target, pin.SE3):
        return pin.SE3(target)
    T = np.asarray(target, dtype=np.float64)
    if T.shape != (4, 4):
        raise ShapeError(f"target: expected a pin.SE3 or a (4, 4) homogeneous matrix, got "
                         f"shape {T.shape}", name="target", expected=(4, 4), got=T.shape)
    return pin.SE3(T)


def solve_ik(arm: ArmModel, data: ArmData, frame: str | int, target: pin.SE3 | np.ndarray,
             q0: np.ndarray, *, planar: bool = False, tol: float = 1e-10, max_iter: int = 200,
             damping: float = 1e-6, raise_on_failure: bool = True) -> IKResult:
    """Damped least-squares inverse kinematics of ``frame``.

    Error and Jacobian:

    * SE(3) target (``pin.SE3`` or a 4x4 matrix, world frame): e = log6(target^-1 oMf(q)) (6,),
      J_e = Jlog6(target^-1 oMf) J_local(q);
    * planar target (``planar=True``, (x, y, theta) in m, m, rad): e = planar_pose - target with
      the angle wrapped to [-pi, pi), J_e = :func:`planar_jacobian`.

    Step: dq = -J_e^T (J_e J_e^T + lambda I)^-1 e, q <- clamp(q (+) dq, lower, upper) (joint
    limits; (+) is ``pin.integrate``); joints already at a limit whose step points outwards
    are removed from J_e for that step (active set, as in Baerlocher and Boulic 2004). Each
    step is capped at 0.5 rad (m for prismatic joints) in max-norm. lambda starts at
    ``damping``; a step that does not lower |e| is rejected and lambda grows tenfold; an
    accepted step divides it by ten, never below
    min(damping, |e|^2) (error-dependent damping as in Sugihara 2011: Gauss-Newton speed near
    the solution, even close to singular configurations). Stops when |e| <= tol (converged),
    after ``max_iter`` Jacobian evaluations, or when lambda exceeds 1e10 (a local minimum of
    |e|: the target is out of reach or blocked by the limits).

    The solver is LOCAL: start it near the solution (previous sample of a trajectory, or
    :func:`ik_planar_3r` for planar 3R arms); from an arbitrary start it may stop at a local
    minimum created by the joint limits, and then raises.

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm``; overwritten.
    frame : str or int
        The frame placed on the target (name or index).
    target : pinocchio.SE3 or ndarray
        SE(3) target in the world (``pin.SE3`` or (4, 4)), or with ``planar`` (x [m], y [m],
        theta [rad]).
    q0 : ndarray, shape (nq,)
        Start configuration [rad, m].
    planar : bool
        Planar target and error (see above).
    tol : float
        Convergence threshold on the error norm [m, rad mixed].
    max_iter : int
        Largest number of Jacobian evaluations.
    damping : float
        Initial (and smallest) damping lambda.
    raise_on_failure : bool
        Raise :class:`~flexdyn.errors.UnreachablePoseError` when not converged (else return
        the best configuration with ``converged`` False).

    Returns
    -------
    IKResult

    Raises
    ------
    UnreachablePoseError
        Not converged and ``raise_on_failure`` (fields ``target``, ``residual``, ``q``
        (best configuration), ``iterations``, ``reach`` = None).
    ShapeError, NonPhysicalError, UnknownFrameError
        Bad ``q0``, ``target`` or ``frame``.
    """
    tol = check_positive("tol", tol)
    damping = check_positive("damping", damping)
    fid = _fid(arm, frame)
    d = _check_data(arm, data)
    model = arm.model
    tgt = _as_target(target, planar)
    q = np.clip(_as_vector(q0, arm.nq, "q0"), arm.lower, arm.upper)
    if arm.nq != arm.nv:
        q = pin.normalize(model, q)

    if planar:
        def error(qq: np.ndarray) -> np.ndarray:
            e = planar_pose(arm, data, qq, fid) - tgt
            e[2] = wrap_angle(float(e[2]))
            return e

        def jacobian(qq: np.ndarray) -> np.ndarray:
            return planar_jacobian(arm, data, qq, fid)
        tgt_inv = None
    else:
        tgt_inv = tgt.inverse()

        def error(qq: np.ndarray) -> np.ndarray:
            pin.forwardKinematics(model, d, qq)
            return pin.log6(tgt_inv * pin.updateFramePlacement(model, d, fid)).vector

        def jacobian(qq: np.ndarray) -> np.ndarray:
            # forwardKinematics at qq was run by error(qq) just before (same qq)
            dMf = tgt_inv * d.oMf[fid]
            J = pin.computeFrameJacobian(model, d, qq, fid, pin.ReferenceFrame.LOCAL)
            return pin.Jlog6(dMf) @ J

    e = error(q)
    r = float(np.linalg.norm(e))
    lam = damping
    m = e.shape[0]
    eye = np.eye(m)
    it = 0
    J = None
    same_size = arm.nq == arm.nv
    while r > tol and it < max_iter:
        if J is None:
            J = jacobian(q)
            it += 1
        dq = -J.T @ np.linalg.solve(J @ J.T + lam * eye, e)
        if same_size:  # active set: joints at a limit and pushed outwards leave the step
            blocked = ((q <= arm.lower) & (dq < 0.0)) | ((q >= arm.upper) & (dq > 0.0))
            if blocked.any():
                Jf = J.copy()
                Jf[:, blocked] = 0.0
                dq = -Jf.T @ np.linalg.solve(Jf @ Jf.T + lam * eye, e)
        peak = np.abs(dq).max()
        if peak > _MAX_STEP:
            dq *= _MAX_STEP / peak
        q_new = np.clip(pin.integrate(model, q, dq), arm.lower, arm.upper)
        e_new = error(q_new)
        r_new = float(np.linalg.norm(e_new))
        if r_new < r:
            q, e, r = q_new, e_new, r_new
            lam = max(lam * 0.1, min(damping, r * r))
            J = None
        else:
            lam *= 10.0  # J at q is kept: no new Jacobian (data now holds q_new, unused)
            if lam > _LAMBDA_MAX:
                break
    converged = r <= tol
    if not converged and raise_on_failure:
        shown = tgt.homogeneous.tolist() if not planar else tgt.tolist()
        raise UnreachablePoseError(
            f"solve_ik({arm.name!r}, frame {arm.frame_names[fid]!r}): expected residual <= "
            f"{tol:g}, got {r:.3e} after {it} iterations for target {shown}",
            target=tgt, residual=r, q=q, iterations=it, reach=None, expected=tol, got=r)
    return IKResult(q=q, residual=r, iterations=it, converged=converged)


def ik_planar_3r(lengths: np.ndarray | tuple[float, float, float],
                 pose: np.ndarray | tuple[float, float, float], elbow: str = "up",
                 base: tuple[float, float] | np.ndarray = (0.0, 0.0)) -> np.ndarray:
    """Closed-form inverse kinematics of a planar 3R arm (joint axes +z, links along +x at
    q = 0, base at ``base``): the forward map is S0 eq. (1),
    x = x_b + sum_k l_k cos(q_1 + ... + q_k), y likewise with sin, phi = q_1 + q_2 + q_3.

    Wrist point w = (x, y) - base - l_3 (cos phi, sin phi); with r = |w|,
    cos q_2 = (r^2 - l_1^2 - l_2^2) / (2 l_1 l_2), q_2 = -acos (``elbow="up"``: the elbow on the
    counter-clockwise side of the shoulder-to-wrist line, i.e. above it when the wrist is to
    the right) or +acos (``"down"``); q_1 = atan2(w_y, w_x) - atan2(l_2 sin q_2,
    l_1 + l_2 cos q_2); q_3 = phi - q_1 - q_2. q_1 and q_3 are wrapped to [-pi, pi) (so the
    orientation phi is reproduced modulo 2 pi); q_2 lies in [-pi, pi].

    Parameters
    ----------
    lengths : array_like, shape (3,)
        Link lengths l_1, l_2, l_3 [m].
    pose : array_like, shape (3,)
        Target (x [m], y [m], phi [rad]) of the end of link 3.
    elbow : str
        ``"up"`` or ``"down"`` (see above).
    base : array_like, shape (2,)
        Base position (x_b, y_b) [m].

    Returns
    -------
    ndarray, shape (3,)
        Joint angles [rad].

    Raises
    ------
    UnreachablePoseError
        The wrist point is out of reach (fields ``target`` the pose, ``reach`` =
        (abs(l_1 - l_2), l_1 + l_2) the admissible wrist distances, ``distance`` the actual
        one).
    """
    lv = _as_vector(lengths, 3, "lengths")
    l1, l2, l3 = (check_positive(f"lengths[{k}]", lv[k]) for k in range(3))
    x, y, phi = _as_vector(pose, 3, "pose")
    bx, by = _as_vector(base, 2, "base")
    if elbow not in ("up", "down"):
        raise FlexdynError(f"elbow: expected 'up' or 'down', got {elbow!r}", name="elbow",
                           expected=("up", "down"), got=elbow)
    wx = x - bx - l3 * math.cos(phi)
    wy = y - by - l3 * math.sin(phi)
    r2 = wx * wx + wy * wy
    c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if abs(c2) > 1.0 + _EDGE_TOL:
        reach = (abs(l1 - l2), l1 + l2)
        dist = math.sqrt(r2)
        raise UnreachablePoseError(
            f"ik_planar_3r: wrist point at distance {dist:.6g} m from the base, expected within "
            f"[{reach[0]:.6g}, {reach[1]:.6g}] m, for pose {[x, y, phi]}",
            target=(x, y, phi), reach=reach, distance=dist, expected=reach, got=dist)
    c2 = min(1.0, max(-1.0, c2))
    q2 = math.acos(c2)
    if elbow == "up":
        q2 = -q2
    q1 = math.atan2(wy, wx) - math.atan2(l2 * math.sin(q2), l1 + l2 * c2)
    q1 = wrap_angle(q1)
    q3 = wrap_angle(phi - q1 - q2)
    return np.array((q1, q2, q3))
