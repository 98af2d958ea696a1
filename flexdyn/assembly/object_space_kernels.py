"""Compiled object-space model of two planar arms rigidly holding one rigid object, its
computed-torque law and a fixed-step closed loop.

The same equations as :mod:`flexdyn.assembly.object_space` (its module docstring derives
them; Siciliano et al., *Robotics: Modelling, Planning and Control*, 2009, sec. 7.8 and 7.11;
Siciliano and Khatib (eds.), *Springer Handbook of Robotics*, 2016, ch. 39), with every arm
term from the compiled serial-chain kernel (:data:`flexdyn.rigid.chain.KERNELS`, Featherstone
2008) and the joint configuration from the closed-form planar 3R inverse kinematics. At the
object state (X, Xd), X = (x0, y0, theta)::

    q = IK(X),  J_i A_i = R_i,  qd = A Xd,  J_i a0_i = (-thetad^2 r_i - Jd_i qd_i),
    M_cr = A^T M_m A + M_o,   c_cr + G_cr = A^T (M_m a0 + n_m) + G_o,   G_cr = A^T G_m + G_o,

with J_i the planar (x, y, theta_z) end-effector Jacobian of arm i (from the joint origins of
the closed-form kinematics: column j = (-(e - p_j)_y, (e - p_j)_x, 1)), R_i the grasp map,
n_m = C_m qd + G_m. The 3 x 3 blocks are solved by LU with partial
pivoting, whose diagonal gives det J_i as LAPACK's ``dgesv`` does for the reference.

The computed-torque law (S0 eq. 26 on the slow model; Siciliano et al. 2009 sec. 8.5.2 in
operational space) follows a circle in the plane (S0 eq. 33)::

    X_d = (a sin(w t) + x_c, a cos(w t) + y_c, theta_d),
    U = M_cr (Xdd_d + K_v (Xd_d - Xd) + K_p (X_d - X)) + c_cr + G_cr,

and the load distribution turns U into joint torques with zero internal wrench:
f_o = Q^-1 R (R^T Q^-1 R)^-1 (M_o Xdd + G_o), tau = M_m qdd + n_m + J^T f_o.

:func:`ctc_loop` integrates x = (X, Xd, W_in), W_in' = U . Xd (the work of the input), with
Euler, Heun or RK4 at a fixed step, evaluating the law at every stage, and records one row of
outputs (:data:`ROW`) every ``every`` steps. Constants are packed in
:class:`ObjectSpaceSpec` (namedtuple of arrays, chain specs nested), work arrays in
:class:`ObjectSpaceWork`, so one compiled version serves every pair of arms and numba's cache
keeps working. The numpy reference is the Python path of :mod:`flexdyn.assembly.object_space`
and :class:`flexdyn.runners.object_space.ObjectSpaceSystem` (tests/test_object_space_compiled.py
checks them against each other to round-off).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from flexdyn.jit import njit
from flexdyn.rigid.chain import KERNELS, WHAT, ChainSpec, ChainWork

__all__ = ["LAW", "OK", "ROW", "ROW_WIDTH", "SINGULAR", "UNREACHABLE", "DIVERGED",
           "ObjectSpaceSpec", "ObjectSpaceWork", "ctc_loop", "evaluate", "ctc_force"]

_chain_evaluate = KERNELS["evaluate"]
_DYNAMICS = WHAT["mass_matrix"] | WHAT["nle"] | WHAT["frame_bias"]  # M, g, nle, Jdot qd at qd
_ENERGY = WHAT["energy"]  # (T, U)
_EDGE_TOL = 1e-12  # |cos q2| up to 1 + this is the workspace boundary (as flexdyn.rigid.ik)

OK = 0
UNREACHABLE = 1  # a wrist point outside its reach annulus: no closed chain at X
SINGULAR = 2  # |det J_i| < det_tol
DIVERGED = 3  # non-finite state or |x|_inf above the limit after a step

LAW = {"amplitude": 0, "omega": 1, "center_x": 2, "center_y": 3, "theta": 4, "Kp": 5, "Kv": 8}
"""Columns of the law's parameter vector (11,) of :func:`ctc_force`: circle amplitude a (m),
angular rate w (rad/s), centre (x_c, y_c) (m), orientation theta_d (rad), K_p (3,) (1/s^2),
K_v (3,) (1/s)."""

ROW = {"X": (0, 3), "Xd": (3, 6), "U": (6, 9), "q": (9, 15), "v": (15, 21),
       "kinetic_energy": (21, 22), "potential_energy": (22, 23), "work_in": (23, 24),
       "workspace_margin": (24, 25), "det_J": (25, 27), "X_ref": (27, 30), "tau": (30, 36),
       "f_o": (36, 42), "closure": (42, 48)}
"""Column ranges of one recorded row of :func:`ctc_loop` (SI units: m, rad, N, N m, J)."""
ROW_WIDTH = 48


class ObjectSpaceSpec(NamedTuple):
    """Constants of the closed chain, read-only.

    Attributes
    ----------
    arm1, arm2 : ChainSpec
        The two arms (:func:`flexdyn.rigid.chain.chain_spec` with the end-effector frame as
        the only frame).
    grasp : float64 (2, 3)
        Per grasp: offset (px, py) in the object frame (m) and angle offset phi_i (rad).
    ik : float64 (2, 7)
        Per arm: link lengths l1, l2, l3 (m), base (x_b, y_b) (m) and yaw (rad), elbow sign
        (-1 ``"up"``, +1 ``"down"``) of the closed-form 3R inverse kinematics.
    body : float64 (5,)
        Object mass m (kg), centroidal inertia I (kg m^2), G_o = -m g (x, y) (N), det_tol
        (m^2).
    q_weight : float64 (6,)
        Q^-1 of the load distribution: (1, 1, L_c^2, 1, 1, L_c^2).
    """

    arm1: ChainSpec
    arm2: ChainSpec
    grasp: np.ndarray
    ik: np.ndarray
    body: np.ndarray
    q_weight: np.ndarray


class ObjectSpaceWork(NamedTuple):
    """Work arrays, overwritten by every evaluation (the last state's values).

    Attributes
    ----------
    arm1, arm2 : ChainWork
        The arms' kernel outputs (M, nle, g, J, Jdv, energy at q, qd).
    q, qd : (6,)
        Joint angles (rad) and rates (rad/s) of both arms.
    J : (6, 3)
        Planar Jacobians J_1 (rows 0-2) and J_2 (rows 3-5), rows x, y, theta_z.
    lu : (6, 3)
        LU factors of J_1 (rows 0-2) and J_2 (rows 3-5).
    piv : int64 (6,)
        Row permutations of the two factorizations.
    A : (6, 3)
        J^-1 R.
    a0 : (6,)
        J^-1 (Rd Xd - Jd qd).
    Mcr : (3, 3)
        Object-space inertia M_cr.
    cg : (3,)
        A^T (M_m a0 + n_m) = c_cr + G_cr - G_o.
    Garm : (3,)
        A^T G_m.
    dets : (2,)
        det J_1, det J_2 (m^2), signed as the LU diagonal product.
    r : (4,)
        World grasp offsets r_1 = Rot(theta) p_1, r_2 (m).
    margin : (1,)
        Workspace margin (m): smallest distance of a wrist point inside its reach annulus.
    """

    arm1: ChainWork
    arm2: ChainWork
    q: np.ndarray
    qd: np.ndarray
    J: np.ndarray
    lu: np.ndarray
    piv: np.ndarray
    A: np.ndarray
    a0: np.ndarray
    Mcr: np.ndarray
    cg: np.ndarray
    Garm: np.ndarray
    dets: np.ndarray
    r: np.ndarray
    margin: np.ndarray


# --------------------------------------------------------------------------------------------
# small dense algebra
# --------------------------------------------------------------------------------------------
@njit(nogil=True)
def _lu3(J, lu, piv, k):
    """LU with partial pivoting of the 3 x 3 matrix J into rows k..k+2 of lu / piv; returns
    the product of U's diagonal (det J times the permutation's sign, as LAPACK's dgetrf)."""
    for i in range(3):
        for j in range(3):
            lu[k + i, j] = J[i, j]
    for c in range(3):
        p = c
        big = abs(lu[k + c, c])
        for i in range(c + 1, 3):
            if abs(lu[k + i, c]) > big:
                big = abs(lu[k + i, c])
                p = i
        piv[k + c] = p
        if p != c:
            for j in range(3):
                tmp = lu[k + c, j]
                lu[k + c, j] = lu[k + p, j]
                lu[k + p, j] = tmp
        d = lu[k + c, c]
        if d != 0.0:
            for i in range(c + 1, 3):
                lu[k + i, c] /= d
                for j in range(c + 1, 3):
                    lu[k + i, j] -= lu[k + i, c] * lu[k + c, j]
    return lu[k, 0] * lu[k + 1, 1] * lu[k + 2, 2]


@njit(nogil=True)
def _solve3(lu, piv, k, b, x):
    """x (3,) = J^-1 b from the factors in rows k..k+2."""
    y0, y1, y2 = b[0], b[1], b[2]
    for c in range(3):
        p = piv[k + c]
        if p != c:  # c = 0 swaps with 1 or 2, c = 1 with 2
            if c == 0:
                if p == 1:
                    y0, y1 = y1, y0
                else:
                    y0, y2 = y2, y0
            else:
                y1, y2 = y2, y1
    y1 -= lu[k + 1, 0] * y0
    y2 -= lu[k + 2, 0] * y0 + lu[k + 2, 1] * y1
    x2 = y2 / lu[k + 2, 2]
    x1 = (y1 - lu[k + 1, 2] * x2) / lu[k + 1, 1]
    x[0] = (y0 - lu[k, 1] * x1 - lu[k, 2] * x2) / lu[k, 0]
    x[1] = x1
    x[2] = x2


@njit(nogil=True)
def _solve3_transposed(lu, piv, k, b, x):
    """x (3,) = J^-T b from the factors of J in rows k..k+2 (P J = L U: U^T L^T P x = b)."""
    z0 = b[0] / lu[k, 0]
    z1 = (b[1] - lu[k, 1] * z0) / lu[k + 1, 1]
    z2 = (b[2] - lu[k, 2] * z0 - lu[k + 1, 2] * z1) / lu[k + 2, 2]
    w = np.array((0.0, 0.0, z2))
    w[1] = z1 - lu[k + 2, 1] * z2
    w[0] = z0 - lu[k + 1, 0] * w[1] - lu[k + 2, 0] * z2
    for c in range(2, -1, -1):
        p = piv[k + c]
        if p != c:
            tmp = w[c]
            w[c] = w[p]
            w[p] = tmp
    x[0], x[1], x[2] = w[0], w[1], w[2]


@njit(nogil=True)
def _solve_spd3(M, b):
    """M^-1 b (3,) by Cholesky of the symmetric positive definite 3 x 3 M."""
    l00 = math.sqrt(M[0, 0])
    l10 = M[1, 0] / l00
    l20 = M[2, 0] / l00
    l11 = math.sqrt(M[1, 1] - l10 * l10)
    l21 = (M[2, 1] - l20 * l10) / l11
    l22 = math.sqrt(M[2, 2] - l20 * l20 - l21 * l21)
    y0 = b[0] / l00
    y1 = (b[1] - l10 * y0) / l11
    y2 = (b[2] - l20 * y0 - l21 * y1) / l22
    x = np.empty(3)
    x[2] = y2 / l22
    x[1] = (y1 - l21 * x[2]) / l11
    x[0] = (y0 - l10 * x[1] - l20 * x[2]) / l00
    return x


@njit(nogil=True)
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# --------------------------------------------------------------------------------------------
# model
# --------------------------------------------------------------------------------------------
@njit(nogil=True)
def _inverse_kinematics(grasp, ik, X, q, J, r, margin_out):
    """Both arms' joint angles at object pose X into q (6,) (closed-form planar 3R, as
    :func:`flexdyn.rigid.ik.ik_planar_3r` in each arm's base frame), their planar Jacobians J
    (6, 3), the world grasp offsets r (4,) and the workspace margin (1,) (arrays of
    :class:`ObjectSpaceSpec` / :class:`ObjectSpaceWork`); returns OK or UNREACHABLE."""
    c, s = math.cos(X[2]), math.sin(X[2])
    margin = math.inf
    for i in range(2):
        px, py, phi_i = grasp[i, 0], grasp[i, 1], grasp[i, 2]
        rx, ry = c * px - s * py, s * px + c * py
        r[2 * i] = rx
        r[2 * i + 1] = ry
        l1, l2, l3 = ik[i, 0], ik[i, 1], ik[i, 2]
        bx, by, yaw, elbow = ik[i, 3], ik[i, 4], ik[i, 5], ik[i, 6]
        x, y, phi = X[0] + rx, X[1] + ry, X[2] + phi_i
        # reach margin of the wrist point, world frame
        wxw = x - l3 * math.cos(phi) - bx
        wyw = y - l3 * math.sin(phi) - by
        rr = math.hypot(wxw, wyw)
        margin = min(margin, rr - abs(l1 - l2), l1 + l2 - rr)
        cy, sy = math.cos(yaw), math.sin(yaw)
        dx, dy = x - bx, y - by
        lx, ly, lphi = cy * dx + sy * dy, -sy * dx + cy * dy, phi - yaw
        wx = lx - l3 * math.cos(lphi)
        wy = ly - l3 * math.sin(lphi)
        r2 = wx * wx + wy * wy
        c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if abs(c2) > 1.0 + _EDGE_TOL:
            margin_out[0] = margin
            return UNREACHABLE
        c2 = min(1.0, max(-1.0, c2))
        q2 = elbow * math.acos(c2)
        q1 = _wrap(math.atan2(wy, wx) - math.atan2(l2 * math.sin(q2), l1 + l2 * c2))
        q3 = _wrap(lphi - q1 - q2)
        q[3 * i] = q1
        q[3 * i + 1] = q2
        q[3 * i + 2] = q3
        # planar Jacobian, rows (x, y, theta_z): column j = (-(e - p_j)_y, (e - p_j)_x, 1)
        # with p_j the world origin of joint j and e the end-effector point
        a1 = yaw + q1
        a2 = a1 + q2
        a3 = a2 + q3
        p2x, p2y = bx + l1 * math.cos(a1), by + l1 * math.sin(a1)
        p3x, p3y = p2x + l2 * math.cos(a2), p2y + l2 * math.sin(a2)
        ex, ey = p3x + l3 * math.cos(a3), p3y + l3 * math.sin(a3)
        k = 3 * i
        J[k, 0], J[k + 1, 0] = -(ey - by), ex - bx
        J[k, 1], J[k + 1, 1] = -(ey - p2y), ex - p2x
        J[k, 2], J[k + 1, 2] = -(ey - p3y), ex - p3x
        J[k + 2, 0] = J[k + 2, 1] = J[k + 2, 2] = 1.0
    margin_out[0] = margin
    return OK


@njit(nogil=True)
def evaluate(spec, work, X, Xd, energy):
    """Fill ``work`` at the object state (X, Xd) (3,) each (module docstring): q by inverse
    kinematics, qd = A Xd, M_cr, cg = c_cr + G_cr - G_o, Garm = A^T G_m, det J_i, and with
    ``energy`` (bool) the arms' energies (work.arm1.energy, work.arm2.energy). Returns OK,
    UNREACHABLE or SINGULAR (|det J_i| < det_tol)."""
    status = _inverse_kinematics(spec.grasp, spec.ik, X, work.q, work.J, work.r, work.margin)
    if status != OK:
        return status
    rcol = np.empty(3)
    col = np.empty(3)
    for i in range(2):
        d = _lu3(work.J[3 * i:3 * i + 3], work.lu, work.piv, 3 * i)
        work.dets[i] = d
        if not abs(d) >= spec.body[4]:
            return SINGULAR
        # A_i = J_i^-1 R_i, R_i = [[1, 0, -r_iy], [0, 1, r_ix], [0, 0, 1]]
        for j in range(3):
            rcol[0] = 1.0 if j == 0 else 0.0
            rcol[1] = 1.0 if j == 1 else 0.0
            rcol[2] = 1.0 if j == 2 else 0.0
            if j == 2:
                rcol[0] = -work.r[2 * i + 1]
                rcol[1] = work.r[2 * i]
            _solve3(work.lu, work.piv, 3 * i, rcol, col)
            for a in range(3):
                work.A[3 * i + a, j] = col[a]
    for a in range(6):
        work.qd[a] = work.A[a, 0] * Xd[0] + work.A[a, 1] * Xd[1] + work.A[a, 2] * Xd[2]
    w2 = Xd[2] * Xd[2]
    for k in range(3):
        work.Mcr[k, :] = 0.0
        work.cg[k] = 0.0
        work.Garm[k] = 0.0
    Ma = np.empty(3)
    what = _DYNAMICS | _ENERGY if energy else _DYNAMICS
    for i in range(2):
        # each arm's kernel call names its own spec and work (no copy of the packed tuples)
        if i == 0:
            _chain_evaluate(spec.arm1, work.arm1, work.q[0:3], work.qd[0:3], what)
            b, M, nle, g = work.arm1.Jdv[0], work.arm1.M, work.arm1.nle, work.arm1.g
        else:
            _chain_evaluate(spec.arm2, work.arm2, work.q[3:6], work.qd[3:6], what)
            b, M, nle, g = work.arm2.Jdv[0], work.arm2.M, work.arm2.nle, work.arm2.g
        rcol[0] = -w2 * work.r[2 * i] - b[0]
        rcol[1] = -w2 * work.r[2 * i + 1] - b[1]
        rcol[2] = -b[5]
        _solve3(work.lu, work.piv, 3 * i, rcol, col)
        for a in range(3):
            work.a0[3 * i + a] = col[a]
        for a in range(3):
            Ma[a] = M[a, 0] * col[0] + M[a, 1] * col[1] + M[a, 2] * col[2] + nle[a]
        for j in range(3):
            aj = work.A[3 * i:3 * i + 3, j]
            work.cg[j] += aj[0] * Ma[0] + aj[1] * Ma[1] + aj[2] * Ma[2]
            work.Garm[j] += aj[0] * g[0] + aj[1] * g[1] + aj[2] * g[2]
            for m in range(3):
                MA = (M[0, 0] * work.A[3 * i, m] + M[0, 1] * work.A[3 * i + 1, m]
                      + M[0, 2] * work.A[3 * i + 2, m]) * aj[0]
                MA += (M[1, 0] * work.A[3 * i, m] + M[1, 1] * work.A[3 * i + 1, m]
                       + M[1, 2] * work.A[3 * i + 2, m]) * aj[1]
                MA += (M[2, 0] * work.A[3 * i, m] + M[2, 1] * work.A[3 * i + 1, m]
                       + M[2, 2] * work.A[3 * i + 2, m]) * aj[2]
                work.Mcr[j, m] += MA
    work.Mcr[0, 0] += spec.body[0]
    work.Mcr[1, 1] += spec.body[0]
    work.Mcr[2, 2] += spec.body[1]
    return OK


@njit(nogil=True)
def _reference(law, t):
    a, w = law[0], law[1]
    s, c = math.sin(w * t), math.cos(w * t)
    Xr = np.array((a * s + law[2], a * c + law[3], law[4]))
    Xdr = np.array((a * w * c, -a * w * s, 0.0))
    Xddr = np.array((-a * w * w * s, -a * w * w * c, 0.0))
    return Xr, Xdr, Xddr


@njit(nogil=True)
def ctc_force(law, t, X, Xd, Mcr, cg, Garm, body):
    """U (3,) of the computed-torque law (module docstring) at time t and state (X, Xd), with
    M_cr, cg, Garm of :class:`ObjectSpaceWork` evaluated there and ``body`` of
    :class:`ObjectSpaceSpec`; ``law`` the parameters (:data:`LAW`)."""
    Xr, Xdr, Xddr = _reference(law, t)
    U = np.empty(3)
    acc = np.empty(3)
    for k in range(3):
        acc[k] = Xddr[k] + law[8 + k] * (Xdr[k] - Xd[k]) + law[5 + k] * (Xr[k] - X[k])
    for k in range(3):
        G = Garm[k] + (body[2 + k] if k < 2 else 0.0)
        U[k] = (Mcr[k, 0] * acc[0] + Mcr[k, 1] * acc[1] + Mcr[k, 2] * acc[2]
                + (cg[k] - Garm[k]) + G)
    return U


@njit(nogil=True)
def _object_acceleration(body, Mcr, cg, Garm, U):
    """Xdd = M_cr^-1 (U - c_cr - G_cr) (3,)."""
    b = np.empty(3)
    for k in range(3):
        G = Garm[k] + (body[2 + k] if k < 2 else 0.0)
        b[k] = (U[k] - (cg[k] - Garm[k])) - G
    return _solve_spd3(Mcr, b)


@njit(nogil=True)
def _rhs(spec, work, law, t, x, dx, fresh):
    """dx/dt of x = (X, Xd, W_in) under the law (``fresh``: ``work`` is already evaluated at
    x); returns the status of the evaluation."""
    if not fresh:
        status = evaluate(spec, work, x[0:3], x[3:6], False)
        if status != OK:
            return status
    U = ctc_force(law, t, x[0:3], x[3:6], work.Mcr, work.cg, work.Garm, spec.body)
    Xdd = _object_acceleration(spec.body, work.Mcr, work.cg, work.Garm, U)
    for k in range(3):
        dx[k] = x[3 + k]
        dx[3 + k] = Xdd[k]
    dx[6] = U[0] * x[3] + U[1] * x[4] + U[2] * x[5]
    return OK


@njit(nogil=True)
def _distribute(spec, work, U, tau, f_o):
    """Joint torques tau (6,) realising U with zero internal wrench, and the grasp wrenches on
    the object f_o (6,) of the closed-chain motion they produce (work evaluated)."""
    b = np.empty(3)
    for k in range(3):
        b[k] = U[k] - work.cg[k] - (spec.body[2 + k] if k < 2 else 0.0)
    Xdd = _solve_spd3(work.Mcr, b)
    Uo = np.array((spec.body[0] * Xdd[0] + spec.body[2], spec.body[0] * Xdd[1] + spec.body[3],
                   spec.body[1] * Xdd[2]))
    # f_o = Q^-1 R (R^T Q^-1 R)^-1 U_o
    QiR = np.zeros((6, 3))
    for i in range(2):
        qx, qy, qt = (spec.q_weight[3 * i], spec.q_weight[3 * i + 1],
                      spec.q_weight[3 * i + 2])
        QiR[3 * i, 0] = qx
        QiR[3 * i + 1, 1] = qy
        QiR[3 * i + 2, 2] = qt
        QiR[3 * i, 2] = -qx * work.r[2 * i + 1]
        QiR[3 * i + 1, 2] = qy * work.r[2 * i]
    G = np.zeros((3, 3))
    for i in range(2):
        rx, ry = work.r[2 * i], work.r[2 * i + 1]
        for a in range(3):
            G[0, a] += QiR[3 * i, a]
            G[1, a] += QiR[3 * i + 1, a]
            G[2, a] += -ry * QiR[3 * i, a] + rx * QiR[3 * i + 1, a] + QiR[3 * i + 2, a]
    y = _solve_spd3(G, Uo)
    f = np.empty(6)
    for a in range(6):
        f[a] = QiR[a, 0] * y[0] + QiR[a, 1] * y[1] + QiR[a, 2] * y[2]
    qdd = np.empty(3)
    col = np.empty(3)
    for i in range(2):
        cw = work.arm1 if i == 0 else work.arm2
        for a in range(3):
            qdd[a] = (work.A[3 * i + a, 0] * Xdd[0] + work.A[3 * i + a, 1] * Xdd[1]
                      + work.A[3 * i + a, 2] * Xdd[2] + work.a0[3 * i + a])
        for a in range(3):
            s = cw.M[a, 0] * qdd[0] + cw.M[a, 1] * qdd[1] + cw.M[a, 2] * qdd[2] + cw.nle[a]
            for m in range(3):
                s += work.J[3 * i + m, a] * f[3 * i + m]
            tau[3 * i + a] = s
    # the wrenches of the motion tau produces: Xdd = M_cr^-1 (A^T tau - cg - G_o),
    # f_o = J^-T (tau - M_m qdd - n_m)
    for k in range(3):
        s = 0.0
        for a in range(6):
            s += work.A[a, k] * tau[a]
        b[k] = s - work.cg[k] - (spec.body[2 + k] if k < 2 else 0.0)
    Xdd = _solve_spd3(work.Mcr, b)
    r = np.empty(3)
    for i in range(2):
        cw = work.arm1 if i == 0 else work.arm2
        for a in range(3):
            qdd[a] = (work.A[3 * i + a, 0] * Xdd[0] + work.A[3 * i + a, 1] * Xdd[1]
                      + work.A[3 * i + a, 2] * Xdd[2] + work.a0[3 * i + a])
        for a in range(3):
            r[a] = (tau[3 * i + a] - (cw.M[a, 0] * qdd[0] + cw.M[a, 1] * qdd[1]
                                      + cw.M[a, 2] * qdd[2]) - cw.nle[a])
        _solve3_transposed(work.lu, work.piv, 3 * i, r, col)
        for a in range(3):
            f_o[3 * i + a] = col[a]


@njit(nogil=True)
def _record(spec, work, law, t, x, row):
    """One output row (:data:`ROW`) at (t, x); returns the status of the evaluation."""
    X, Xd = x[0:3], x[3:6]
    status = evaluate(spec, work, X, Xd, True)
    if status != OK:
        return status
    U = ctc_force(law, t, X, Xd, work.Mcr, work.cg, work.Garm, spec.body)
    for k in range(3):
        row[k] = X[k]
        row[3 + k] = Xd[k]
        row[6 + k] = U[k]
    for a in range(6):
        row[9 + a] = work.q[a]
        row[15 + a] = work.qd[a]
    T = 0.0
    for a in range(3):
        for b in range(3):
            T += Xd[a] * work.Mcr[a, b] * Xd[b]
    row[21] = 0.5 * T
    row[22] = (work.arm1.energy[1] + work.arm2.energy[1] + spec.body[2] * X[0]
               + spec.body[3] * X[1])
    row[23] = x[6]
    row[24] = work.margin[0]
    row[25] = work.dets[0]
    row[26] = work.dets[1]
    Xr, _, _ = _reference(law, t)
    for k in range(3):
        row[27 + k] = Xr[k]
    _distribute(spec, work, U, row[30:36], row[36:42])
    for i in range(2):
        cw = work.arm1 if i == 0 else work.arm2
        oM = cw.oMf[0]
        d = math.atan2(oM[1, 0], oM[0, 0]) - (X[2] + spec.grasp[i, 2])
        d -= 2.0 * math.pi * round(d / (2.0 * math.pi))
        row[42 + 3 * i] = abs(oM[0, 3] - (X[0] + work.r[2 * i]))
        row[43 + 3 * i] = abs(oM[1, 3] - (X[1] + work.r[2 * i + 1]))
        row[44 + 3 * i] = abs(d)
    return OK


@njit(nogil=True)
def ctc_loop(spec, work, law, x, clock, steps, every, method, rows):
    """Integrate x = (X, Xd, W_in) (7,) in place under the computed-torque law, the law at
    every stage, with ``method`` 0 Euler, 1 Heun, 2 RK4 (as
    :func:`flexdyn.sim.integrators.integrate` steps them).

    ``clock`` (4,) = (t_origin, h, t_end, max_state): step K starts at t_origin + K h, the
    last (K = n - 1) ends at t_end and is min(h, t_end - t) long; ``steps`` (3,) int64 =
    (k_first, n_here, n): this call takes steps k_first .. k_first + n_here - 1 of n. With
    ``rows[0]`` the row (:data:`ROW`) at the start when k_first = 0, one row is written after
    every step K with (K + 1) % every = 0 and after step n - 1.

    Returns (steps done, rows written, status): OK; UNREACHABLE or SINGULAR (an evaluation
    failed in the step after the steps done, x the state before it); DIVERGED (that step gave
    a non-finite state or |x|_inf > max_state)."""
    t_origin, h, t_end, max_state = clock[0], clock[1], clock[2], clock[3]
    k0, n_here, n_all = steps[0], steps[1], steps[2]
    n = x.size
    nrow = 0
    t = t_origin + k0 * h
    fresh = False  # work evaluated at (t, x) by the last row: the next first stage reuses it
    if k0 == 0:
        status = _record(spec, work, law, t, x, rows[0])
        if status != OK:
            return 0, 0, status
        nrow = 1
        fresh = True
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xs = np.empty(n)
    for j in range(n_here):
        K = k0 + j
        hk = min(h, t_end - t)
        status = _rhs(spec, work, law, t, x, k1, fresh)
        fresh = False
        if status != OK:
            return j, nrow, status
        if method == 0:
            for a in range(n):
                xs[a] = x[a] + hk * k1[a]
        elif method == 1:
            for a in range(n):
                xs[a] = x[a] + hk * k1[a]
            status = _rhs(spec, work, law, t + hk, xs, k2, False)
            if status != OK:
                return j, nrow, status
            for a in range(n):
                xs[a] = x[a] + 0.5 * hk * (k1[a] + k2[a])
        else:
            for a in range(n):
                xs[a] = x[a] + 0.5 * hk * k1[a]
            status = _rhs(spec, work, law, t + 0.5 * hk, xs, k2, False)
            if status != OK:
                return j, nrow, status
            for a in range(n):
                xs[a] = x[a] + 0.5 * hk * k2[a]
            status = _rhs(spec, work, law, t + 0.5 * hk, xs, k3, False)
            if status != OK:
                return j, nrow, status
            for a in range(n):
                xs[a] = x[a] + hk * k3[a]
            status = _rhs(spec, work, law, t + hk, xs, k4, False)
            if status != OK:
                return j, nrow, status
            for a in range(n):
                xs[a] = x[a] + (hk / 6.0) * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a])
        for a in range(n):
            if not abs(xs[a]) <= max_state:
                return j, nrow, DIVERGED
        for a in range(n):
            x[a] = xs[a]
        t = t_origin + (K + 1) * h if K + 1 < n_all else t_end
        if (K + 1) % every == 0 or K + 1 == n_all:
            status = _record(spec, work, law, t, x, rows[nrow])
            if status != OK:
                return j + 1, nrow, status
            nrow += 1
            fresh = True
    return n_here, nrow, OK
