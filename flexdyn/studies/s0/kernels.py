"""Compiled kernels of the S0 study: the object-space computed torque at the measured chord
pose (:func:`chord_ctc`), the whole control tick from the joint encoders (:func:`chord_tick`, the
arms' terms from the planar-chain kernel :func:`flexdyn.beam.floating_kernels.chain_terms`) and
the coupled closed loop (:func:`s0_closed_loop`: tick, ETD2 step of the planar assembly,
projection, outputs). The numpy path of :class:`flexdyn.studies.s0.laws.CooperativeComposite` is the
reference they are tested against (tests/test_s0_study.py). They use :func:`flexdyn.jit.njit`,
whose package-wide source stamp recompiles them when a callee in another file changes."""

from __future__ import annotations

import math

import numpy as np

from flexdyn.beam.floating_kernels import chain_terms, etd2_assembly_step
from flexdyn.jit import njit

__all__ = ["chord_ctc", "chord_tick", "s0_closed_loop"]


# --------------------------------------------------------------------------------------------
# S0's object-space computed torque at the measured chord pose (the coupled study's control
# tick, flexdyn.studies.s0.laws.CooperativeComposite with distribution="chord"). The numpy path in
# object_space.py / flexdyn/studies/s0/laws.py is the reference (tests/test_s0_study.py).
# The algebra of
# flexdyn.assembly.object_space._evaluate in chord mode, then the law and, optionally, the
# boundary fast law of flexdyn.studies.s0.laws.BoundaryRateFeedback; the rigid-body terms (M_i,
# nle_i, frame Jacobians, Jdot_i qd_i, end-effector points) are inputs.
#
# Equations (SEEDS.md S0 eq. 12-13, 26; object_space.py module docstring):
#
#     chord:  d = g_2 - g_1, theta = atan2(d) - atan2(p_2 - p_1),
#             (x0, y0) = (g_1 + g_2)/2 - Rot(theta) (p_1 + p_2)/2,  Xd = J_X qd
#     A = J^-1 R (6, 3),  a0 = J^-1 (-theta'^2 r - Jdot qd)  (r_i = Rot(theta) p_i)
#     M_cr = A^T M_m A + M_o,  c = A^T (M_m a0 + nle),  a = Xdd_d + Kv (Xd_d - Xd) + Kp (X_d - X)
#     tau_s = J_X^T (M_cr a + c + G_o)
#     tau_f = -c_b (w_i - theta') Jw_i  (w_i the end-effector angular rate, Jw_i its row)
#
# Shapes: J6_i (6, 3) frame Jacobians (LOCAL_WORLD_ALIGNED: rows vx, vy, vz, wx, wy, wz),
# M_i (3, 3), nle_i (3,), bias_i (6,) classical Jdot_i qd_i, g_i (3,) end-effector points [m],
# p (2, 2) grasp offsets in the object frame [m], qd (6,) [rad/s], reference (3,) each, Kp, Kv
# (3,), M_o (3, 3), G_o (3,). Units SI.
# --------------------------------------------------------------------------------------------
@njit(nogil=True)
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


@njit(nogil=True)
def chord_tick(q, qd, Xr, Xdr, Xddr, ttab, tpar, tsgn, to0, tc0, tm, tizz, tdamp, tfb, tf0,
               tgrav, p, Mo, Go, Kp, Kv, c_b, tau, X, Xd):
    """S0's chord CTC tick from the joint encoders q[:6], qd[:6] (arm i's coordinates at
    ttab[i, 0], its chain constants as in :func:`etd2_assembly_step`'s tables, one end-effector
    frame each): the arms' M, nle, frame Jacobian, Jdot qd and grasp point by
    :func:`chain_terms`, then :func:`chord_ctc` (tau (6,), X, Xd written; returns
    (det J_1, det J_2)). The compiled tick of ``flexdyn.studies.s0.laws.CooperativeComposite``
    and of :func:`s0_closed_loop`."""
    Mi = np.zeros((3, 3))
    hi = np.zeros(3)
    posei = np.zeros((1, 3))
    PJi = np.zeros((1, 3, 3))
    pbi = np.zeros((1, 3))
    J6 = np.zeros((2, 6, 3))
    b6 = np.zeros((2, 6))
    g3 = np.zeros((2, 3))
    Ms = np.zeros((2, 3, 3))
    ns = np.zeros((2, 3))
    for i in range(2):
        o, nv, _, nf, ja, fa = (ttab[i, 0], ttab[i, 1], ttab[i, 2], ttab[i, 3], ttab[i, 4],
                                ttab[i, 5])
        chain_terms(q[o:o + nv].copy(), qd[o:o + nv].copy(), tpar[ja:ja + nv], tsgn[ja:ja + nv],
                    to0[ja:ja + nv], tc0[ja:ja + nv], tm[ja:ja + nv], tizz[ja:ja + nv],
                    tdamp[ja:ja + nv], tfb[fa:fa + nf], tf0[fa:fa + nf], tgrav, 0, Mi, hi, 0,
                    posei, PJi, pbi)
        for c in range(3):
            J6[i, 0, c] = PJi[0, 0, c]
            J6[i, 1, c] = PJi[0, 1, c]
            J6[i, 5, c] = PJi[0, 2, c]
            ns[i, c] = hi[c]
            for r in range(3):
                Ms[i, r, c] = Mi[r, c]
        b6[i, 0] = pbi[0, 0]
        b6[i, 1] = pbi[0, 1]
        b6[i, 5] = pbi[0, 2]
        g3[i, 0] = posei[0, 0]
        g3[i, 1] = posei[0, 1]
    return chord_ctc(J6[0], J6[1], Ms[0], Ms[1], ns[0], ns[1], b6[0], b6[1], g3[0], g3[1], p,
                     qd[:6].copy(), Xr, Xdr, Xddr, Kp, Kv, Mo, Go, c_b, tau, X, Xd)


# --------------------------------------------------------------------------------------------
# the S0 coupled closed loop, compiled (flexdyn.studies.s0.runner: the coupled cases under
# etd2 with the chord CTC sampled at every step and the linear boundary fast law). Per step k:
# the tick at t_k = t0 + k h from the joint encoders q[:6], qd[:6] (the controller's own arm
# constants: chain tables ttab.. from flexdyn.studies.s0.laws.CooperativeComposite, reference
# S0 eq. 33 X_d = (a sin wt, a cos wt + c, theta)) by :func:`chord_tick`, held over the step,
# plus G_v v; then :func:`etd2_assembly_step`. The same operations as CoupledTorque.latch +
# AssemblySystem.etd2_step in Python (tests/test_s0_study.py: the two runs agree to round-off).
# --------------------------------------------------------------------------------------------
@njit(nogil=True)
def s0_closed_loop(x, t0, hs, n_steps, Gv, Dq, L, E, P1, P2, idx, tol, max_iter, max_state,
                   ttab, tpar, tsgn, to0, tc0, tm, tizz, tdamp, tfb, tf0, tgrav, p, Mo, Go, Kp,
                   Kv, ref, det_tol, ctab, cpar, csgn, co0, cc0, cm, cizz, cdamp, cfb, cf0, grav,
                   kc, pt, ftab, M, h, pose, PJ, pbias, att, offset, phi, A, ad, K, rhs, out_x,
                   out_tau, out_lam, out_e, out_held):
    """n_steps closed-loop steps from x at t0 (section comment above); row j of out_x (state
    after step j), out_tau, out_lam, out_e (kinetic and potential energy, largest position and
    angle residual) as :meth:`AssemblySystem.outputs` records them; out_held (6,) the last
    sampled command (the tick's tau_s). Returns (steps done,
    status: 0 ok, 1 singular arm Jacobian at the tick (|det J_i| < det_tol), 2 state non-finite
    or above max_state); the rows of the steps done are valid."""
    n = M.shape[0]
    tau_s = np.zeros(6)
    Xc = np.zeros(3)
    Xdc = np.zeros(3)
    tau0 = np.zeros(n)
    tau = np.zeros(n)
    lam = np.zeros(A.shape[0])
    fresh = False
    for k in range(n_steps):
        t = t0 + k * hs
        a, w, off, th = ref[0], ref[1], ref[2], ref[3]
        sw = math.sin(w * t)
        cw = math.cos(w * t)
        Xr = np.array((a * sw, a * cw + off, th))
        Xdr = np.array((a * w * cw, -a * w * sw, 0.0))
        Xddr = np.array((-a * w * w * sw, -a * w * w * cw, 0.0))
        det1, det2 = chord_tick(x[:n], x[n:2 * n], Xr, Xdr, Xddr, ttab, tpar, tsgn, to0, tc0,
                                tm, tizz, tdamp, tfb, tf0, tgrav, p, Mo, Go, Kp, Kv, 0.0, tau_s,
                                Xc, Xdc)
        if abs(det1) < det_tol or abs(det2) < det_tol:
            return k, 1
        for c in range(6):
            tau0[c] = tau_s[c]
            out_held[c] = tau_s[c]
        x1, T, V, rm, ra = etd2_assembly_step(x, hs, tau0, Gv, Dq, L, E, P1, P2, idx, fresh,
                                              tol, max_iter, ctab, cpar, csgn, co0, cc0, cm,
                                              cizz, cdamp, cfb, cf0, grav, kc, pt, ftab, M, h,
                                              pose, PJ, pbias, att, offset, phi, A, ad, K, rhs,
                                              tau, lam)
        big = 0.0
        for c in range(x1.shape[0]):
            big = max(big, abs(x1[c]))
        if not big <= max_state:
            return k, 2
        out_x[k] = x1
        out_tau[k] = tau
        out_lam[k] = lam
        out_e[k, 0] = T
        out_e[k, 1] = V
        out_e[k, 2] = rm
        out_e[k, 3] = ra
        x = x1
        fresh = True
    return n_steps, 0
