"""Compiled kernel of S0's object-space computed torque at the measured chord pose (hot path of
the coupled study's control tick).

:func:`chord_ctc` performs, in one call, the algebra of
:func:`flexdyn.assembly.object_space._evaluate` in chord mode followed by the law of
:class:`flexdyn.control.s0.CompositeS0` with ``distribution="chord"`` and, optionally, the
boundary fast law of :class:`flexdyn.control.s0.BoundaryRateFeedback`. The rigid-body terms
(M_i, nle_i, frame Jacobians, Jdot_i qd_i, end-effector points) come from Pinocchio; the numpy
path in object_space.py / control/s0.py is the reference implementation and
tests/test_s0_study.py checks that both agree to round-off.

Equations (SEEDS.md S0 eq. 12-13, 26; object_space.py module docstring):

    chord:  d = g_2 - g_1, theta = atan2(d) - atan2(p_2 - p_1),
            (x0, y0) = (g_1 + g_2)/2 - Rot(theta) (p_1 + p_2)/2,  Xd = J_X qd
    A = J^-1 R (6, 3),  a0 = J^-1 (-theta'^2 r - Jdot qd)  (r_i = Rot(theta) p_i)
    M_cr = A^T M_m A + M_o,  c = A^T (M_m a0 + nle),  a = Xdd_d + Kv (Xd_d - Xd) + Kp (X_d - X)
    tau_s = J_X^T (M_cr a + c + G_o)
    tau_f = -c_b (w_i - theta') Jw_i  (w_i the end-effector angular rate, Jw_i its row)

Shapes: J6_i (6, 3) frame Jacobians (LOCAL_WORLD_ALIGNED: rows vx, vy, vz, wx, wy, wz), M_i (3, 3),
nle_i (3,), bias_i (6,) classical Jdot_i qd_i, g_i (3,) end-effector points [m], p (2, 2) grasp
offsets in the object frame [m], qd (6,) [rad/s], reference (3,) each, Kp, Kv (3,), M_o (3, 3),
G_o (3,). Units SI.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def chord_ctc(J61: np.ndarray, J62: np.ndarray, M1: np.ndarray, M2: np.ndarray,
              n1: np.ndarray, n2: np.ndarray, b1: np.ndarray, b2: np.ndarray,
              g1: np.ndarray, g2: np.ndarray, p: np.ndarray, qd: np.ndarray,
              Xr: np.ndarray, Xdr: np.ndarray, Xddr: np.ndarray, Kp: np.ndarray,
              Kv: np.ndarray, Mo: np.ndarray, Go: np.ndarray, c_b: float,
              tau: np.ndarray, X: np.ndarray, Xd: np.ndarray) -> tuple[float, float]:
    """Fill ``tau`` (6,) with tau_s (+ tau_f when c_b > 0), ``X``, ``Xd`` (3,) with the chord
    pose and rate; return (det J_1, det J_2) of the planar (x, y, theta_z) Jacobians."""
    # planar Jacobians (rows x, y, theta_z)
    Jp1 = np.empty((3, 3))
    Jp2 = np.empty((3, 3))
    for k in range(3):
        Jp1[0, k] = J61[0, k]
        Jp1[1, k] = J61[1, k]
        Jp1[2, k] = J61[5, k]
        Jp2[0, k] = J62[0, k]
        Jp2[1, k] = J62[1, k]
        Jp2[2, k] = J62[5, k]
    det1 = np.linalg.det(Jp1)
    det2 = np.linalg.det(Jp2)
    # chord pose and Jacobian
    dx = g2[0] - g1[0]
    dy = g2[1] - g1[1]
    th = math.atan2(dy, dx) - math.atan2(p[1, 1] - p[0, 1], p[1, 0] - p[0, 0])
    L2 = dx * dx + dy * dy
    nx = -dy / L2
    ny = dx / L2
    c = math.cos(th)
    s = math.sin(th)
    pmx = 0.5 * (p[0, 0] + p[1, 0])
    pmy = 0.5 * (p[0, 1] + p[1, 1])
    rmx = c * pmx - s * pmy
    rmy = s * pmx + c * pmy
    JX = np.zeros((3, 6))
    for k in range(3):
        JX[2, k] = -(nx * Jp1[0, k] + ny * Jp1[1, k])
        JX[2, 3 + k] = nx * Jp2[0, k] + ny * Jp2[1, k]
    for k in range(3):
        JX[0, k] = 0.5 * Jp1[0, k] + rmy * JX[2, k]
        JX[1, k] = 0.5 * Jp1[1, k] - rmx * JX[2, k]
        JX[0, 3 + k] = 0.5 * Jp2[0, k] + rmy * JX[2, 3 + k]
        JX[1, 3 + k] = 0.5 * Jp2[1, k] - rmx * JX[2, 3 + k]
    X[0] = 0.5 * (g1[0] + g2[0]) - rmx
    X[1] = 0.5 * (g1[1] + g2[1]) - rmy
    X[2] = th
    for r in range(3):
        acc = 0.0
        for k in range(6):
            acc += JX[r, k] * qd[k]
        Xd[r] = acc
    w = Xd[2]
    # grasp map rows of each arm: R_i = [[1, 0, -r_iy], [0, 1, r_ix], [0, 0, 1]]
    r1x = c * p[0, 0] - s * p[0, 1]
    r1y = s * p[0, 0] + c * p[0, 1]
    r2x = c * p[1, 0] - s * p[1, 1]
    r2y = s * p[1, 0] + c * p[1, 1]
    R1 = np.eye(3)
    R1[0, 2] = -r1y
    R1[1, 2] = r1x
    R2 = np.eye(3)
    R2[0, 2] = -r2y
    R2[1, 2] = r2x
    rhs1 = np.array((-w * w * r1x - b1[0], -w * w * r1y - b1[1], -b1[5]))
    rhs2 = np.array((-w * w * r2x - b2[0], -w * w * r2y - b2[1], -b2[5]))
    A1 = np.linalg.solve(Jp1, R1)
    A2 = np.linalg.solve(Jp2, R2)
    a01 = np.linalg.solve(Jp1, rhs1)
    a02 = np.linalg.solve(Jp2, rhs2)
    Mcr = A1.T @ (M1 @ A1) + A2.T @ (M2 @ A2) + Mo
    cc = A1.T @ (M1 @ a01 + n1) + A2.T @ (M2 @ a02 + n2)
    a = np.empty(3)
    for k in range(3):
        a[k] = Xddr[k] + Kv[k] * (Xdr[k] - Xd[k]) + Kp[k] * (Xr[k] - X[k])
    U = Mcr @ a + cc + Go
    for k in range(6):
        tau[k] = JX[0, k] * U[0] + JX[1, k] * U[1] + JX[2, k] * U[2]
    if c_b > 0.0:
        w1 = 0.0
        w2 = 0.0
        for k in range(3):
            w1 += J61[5, k] * qd[k]
            w2 += J62[5, k] * qd[3 + k]
        m1 = -c_b * (w1 - w)
        m2 = -c_b * (w2 - w)
        for k in range(3):
            tau[k] += J61[5, k] * m1
            tau[3 + k] += J62[5, k] * m2
    return det1, det2
