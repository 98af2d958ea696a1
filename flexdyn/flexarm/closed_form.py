"""Closed-form minimal-coordinate model of a planar :class:`~flexdyn.flexarm.FlexArm` (numba).

Model (De Luca & Siciliano, "Closed-form dynamic model of planar multilink lightweight robots",
IEEE Trans. SMC 21(4), 1991: the chain written directly in the minimal coordinates
nu = (theta, delta, q_m), kinetic energy summed over the links' mass elements), built from the
SAME data as the arm's assembly: every flexible link's assumed-mode (or FEM) basis, its Gauss
mass points (``gauss_points(basis.breakpoints, quad_order)``, masses rhoA w_g, the tip body as
the last point at s = L), its foreshortening matrices S(s) (:func:`foreshortening_matrices`),
hub and tip rotary inertias, rigid links as (m, COM, izz), motors and joint-rate hub rotors
(``hub_rotors="joint"``) as constant diagonal inertias.

Kinematics (same as :mod:`flexdyn.beam.floating` + :mod:`flexdyn.flexarm.model`): link i has a
root frame with origin o_i (world) and angle alpha_i, LINEAR in nu:

    alpha_1 = yaw0 + theta_1,   alpha_{i+1} = alpha_i + phi_i'(L_i) eta_i + theta_{i+1},
    o_1 = base,                 o_{i+1} = o_i + R(alpha_i) r_i(L_i),

and a mass point at station s of link i sits at p = o_i + R(alpha_i) r_i(s) with
r_i(s) = (s - eta^T S(s) eta / 2, phi(s) eta) (inextensible beam, foreshortening u_f). With
the angle row J_alpha (constant), the point's Jacobian and velocity-product acceleration are

    J_p = J_o + R [ (E r) J_alpha + [0 .. (-S eta; phi) .. 0] ],   E = [[0, -1], [1, 0]],
    a_p = a_o + R [ -alphad^2 r + 2 alphad E rdot + (-etad^T S etad, 0) ],

propagated from root to tip (o_{i+1} = the tip point of link i). Kane's equations then give

    B(nu) = sum_g m_g J_g^T J_g + sum_b I_b J_w,b^T J_w,b + B_motors + B_rotor,
    H(nu, nud) = sum_g m_g J_g^T (a_g - g)       (velocity and gravity terms),
    B nudd + H + K nu + D nud = E tau,

K = K_body + K_joint, D = D_body + D_joint, E the arm's input map (identical matrices). Rotary
inertias (hubs: J_w = J_alpha; tip bodies: J_alpha + phi'(L) on eta) have constant angle rows,
hence no velocity terms in the plane. This is the same Lagrangian as the assembly's projected
equations (:mod:`flexdyn.flexarm.minimal_form`: B = T^T M T), so B and H agree to round-off (tests:
1e-10 relative at random states) and trajectories to integration accuracy.

Speed: one :func:`ClosedFormArm.terms` call is a compiled loop over the mass points
(~2-4 us for the S1 arm against ~1 ms for the assembly + null-space route);
:meth:`ClosedFormArm.rk4_step` is a whole RK4 step under a held torque (zero-order hold).
Per body the point sums are taken in the body's frame, where a point's Jacobian factors as
C_g U (U common to the body's points, :func:`_terms_points`), so B_i = U^T Q_i U with Q_i the
(3 + n)^2 frame sums; the RK4 loop takes Q_i and the frame forces from the body's modal inertia
invariants (:mod:`flexdyn.beam.invariants`, no loop over points: :func:`_terms_invariants`),
works in preallocated arrays and solves by a Cholesky factor. The point-by-point kernel
(:meth:`ClosedFormArm.terms_reference`) and the array-operation step with LAPACK's solve
(:meth:`ClosedFormArm.rk4_step_reference`) are the reference, equal to round-off
(tests/test_flexarm_segments.py).
Only ``coupling="full"`` arms (the alternate model is not a Lagrangian chain).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.basis import ModalBasis
from flexdyn.beam.invariants import planar_invariants
from flexdyn.errors import NonPhysicalError, ShapeError, SingularConfigurationError
from flexdyn.flexarm.model import FlexArm
from flexdyn.flexarm.segments import chain_bodies, segment_counts
from flexdyn.jit import njit

Array = NDArray[np.float64]

__all__ = ["ClosedFormArm"]


@njit
def closed_form_terms(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL,
                      Lr, Jframe, Jtip, Mconst, jidx, ncol, M, h,
                      want_h):  # pragma: no cover - compiled
    """Mass matrix and velocity + gravity terms of the closed-form chain (compiled kernel).

    B(nu) = sum_g m_g J_g^T J_g + sum_b I_b J_w,b^T J_w,b + constant inertias and
    H(nu, nud) = sum_g m_g J_g^T (a_g - g) (module docstring; De Luca & Siciliano 1991).

    Parameters
    ----------
    nu, nud : ndarray, shape (nv,)
        Minimal coordinates (theta [rad], delta, q_m [rad]) and their rates.
    base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr, Jframe, Jtip, Mconst
        The arm's packed tables in the order of ``ClosedFormArm`` (base pose (3,) [m, rad],
        gravity (2,) [m/s^2], per-link mode counts and offsets, mass-point stations, masses
        [kg], shapes, foreshortening matrices, tip values, rigid link data).
    jidx, ncol
        Jacobian column tables of the same.
    M : ndarray, shape (nv, nv)
        Output: B(nu) (SI), overwritten.
    h : ndarray, shape (nv,)
        Output: H(nu, nud) [N m, N], overwritten when ``want_h``.
    want_h : bool
        Also compute H (False: only M and the potential).

    Returns
    -------
    float
        The gravity potential energy [J] at nu.
    """
    return _terms_points(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL,
                         slopeL, Lr, Jframe, Jtip, Mconst, jidx, ncol, M, h, want_h,
                         np.empty((0, 3)), np.empty((0, 3, 0)), np.empty((0, 3)))


@njit
def _terms_pointwise(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL,
                     Lr, Jframe, Jtip, Mconst, jidx, ncol, M, h, want_h, tipP, tipJ,
                     tipA):  # pragma: no cover - compiled
    """The reference form of :func:`_terms_points`: every mass point's world Jacobian J_g
    (2, nv) formed and m_g J_g^T J_g, m_g J_g^T (a_g - g) added into B and H point by point
    (O(points nv^2) per body). Same arguments and outputs."""
    nv = nu.size
    want_pts = tipP.shape[0] > 0
    nl = nmode.size
    for a in range(nv):
        h[a] = 0.0
        for b in range(nv):
            M[a, b] = Mconst[a, b]
    Ja = np.zeros(nv)
    Jo = np.zeros((2, nv))
    Jp = np.zeros((2, nv))
    JF = np.zeros((2, nv))
    ao = np.zeros(2)
    o = np.zeros(2)
    o[0] = base[0]
    o[1] = base[1]
    alpha = base[2]
    Vg = 0.0
    Se = np.zeros(8)
    for i in range(nl):
        j = jidx[i]
        if j >= 0:  # a joint; j < 0: a rigid clamp to the previous body's tip
            alpha += nu[j]
            Ja[j] += 1.0
        nc = ncol[i]  # columns 0..nc-1 hold every nonzero of this body's Jacobians
        ad = 0.0
        for a in range(nc):
            ad += Ja[a] * nud[a]
        c = np.cos(alpha)
        s = np.sin(alpha)
        n = nmode[i]
        off = doff[i]
        # hub / rigid-link rotary inertia on the frame angle
        jf = Jframe[i]
        if jf != 0.0:
            for a in range(nc):
                if Ja[a] != 0.0:
                    for b in range(nc):
                        M[a, b] += jf * Ja[a] * Ja[b]
        for p in range(npts[i] + 1):
            tip = p == npts[i]
            if tip:
                m = 0.0
                apos = Lr[i]
            else:
                m = sm[i, p]
                apos = sa[i, p]
                if m == 0.0:
                    continue
            # r, rdot in F
            rx = apos
            ry = 0.0
            rdx = 0.0
            rdy = 0.0
            sdd = 0.0
            for k in range(n):
                acc = 0.0
                accd = 0.0
                for l in range(n):
                    skl = SL[i, k, l] if tip else S[i, p, k, l]
                    acc += skl * nu[off + l]
                    accd += skl * nud[off + l]
                Se[k] = acc
                ph = phiL[i, k] if tip else phi[i, p, k]
                rx -= 0.5 * acc * nu[off + k]
                ry += ph * nu[off + k]
                rdx -= acc * nud[off + k]
                rdy += ph * nud[off + k]
                sdd += accd * nud[off + k]
            # F-axes Jacobian: (E r) J_alpha + deformation columns
            for a in range(nc):
                JF[0, a] = -ry * Ja[a]
                JF[1, a] = rx * Ja[a]
            for k in range(n):
                JF[0, off + k] -= Se[k]
                JF[1, off + k] += phiL[i, k] if tip else phi[i, p, k]
            for a in range(nc):
                Jp[0, a] = Jo[0, a] + c * JF[0, a] - s * JF[1, a]
                Jp[1, a] = Jo[1, a] + s * JF[0, a] + c * JF[1, a]
            bx = -ad * ad * rx - 2.0 * ad * rdy - sdd
            by = -ad * ad * ry + 2.0 * ad * rdx
            apx = ao[0] + c * bx - s * by
            apy = ao[1] + s * bx + c * by
            if tip:
                o[0] += c * rx - s * ry
                o[1] += s * rx + c * ry
                for a in range(nc):
                    Jo[0, a] = Jp[0, a]
                    Jo[1, a] = Jp[1, a]
                ao[0] = apx
                ao[1] = apy
            else:
                px = o[0] + c * rx - s * ry
                py = o[1] + s * rx + c * ry
                Vg -= m * (grav[0] * px + grav[1] * py)
                for a in range(nc):
                    ja0 = m * Jp[0, a]
                    ja1 = m * Jp[1, a]
                    if ja0 == 0.0 and ja1 == 0.0:
                        continue
                    for b in range(a, nc):
                        M[a, b] += ja0 * Jp[0, b] + ja1 * Jp[1, b]
                    if want_h:
                        h[a] += ja0 * (apx - grav[0]) + ja1 * (apy - grav[1])
        # tip body rotary inertia: angle alpha + phi'(L) eta; next frame angle row
        for k in range(n):
            alpha += slopeL[i, k] * nu[off + k]
            Ja[off + k] += slopeL[i, k]
        jt = Jtip[i]
        if jt != 0.0:
            for a in range(nc):
                if Ja[a] != 0.0:
                    for b in range(nc):
                        M[a, b] += jt * Ja[a] * Ja[b]
        if want_pts:
            tipP[i, 0] = o[0]
            tipP[i, 1] = o[1]
            tipP[i, 2] = alpha
            for a in range(nv):
                tipJ[i, 0, a] = Jo[0, a]
                tipJ[i, 1, a] = Jo[1, a]
                tipJ[i, 2, a] = Ja[a]
            tipA[i, 0] = ao[0]
            tipA[i, 1] = ao[1]
            tipA[i, 2] = 0.0
    # the point loop filled the upper triangle of the point part; symmetrise it (the rotary
    # parts were added as full outer products, Mconst is symmetric)
    for a in range(nv):
        for b in range(a + 1, nv):
            M[b, a] = M[a, b]
    return Vg


@njit
def _terms_points(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr,
                  Jframe, Jtip, Mconst, jidx, ncol, M, h, want_h, tipP, tipJ,
                  tipA):  # pragma: no cover - compiled
    """:func:`closed_form_terms` that also fills, when tipP has nl rows, each body's tip pose
    tipP (nl, 3) = (x, y, angle incl. the end slope) [m, rad], its Jacobian tipJ (nl, 3, nv)
    and velocity-product acceleration tipA (nl, 3) (angle row 0: the angle is linear in nu).

    Reduced form: in body i's frame F a point's Jacobian factors as R^T J_g = C_g U with
    C_g = [I_2 | E r_g | D_g] (2, 3 + n), D_g = (-S_g eta; phi_g^T) its deformation columns,
    and U = [R^T J_o; J_alpha; the body's modal selector] (3 + n, nc) common to all its points,
    so B_i = U^T (sum_g m_g C_g^T C_g) U and H_i = U^T sum_g m_g C_g^T (R^T (a_o - g) + b_g)
    with b_g the point's acceleration relative to the frame origin in F (module docstring).
    The point sums are (3 + n)^2 per point instead of nc^2 (nc: the body's Jacobian columns,
    which grow along the chain), the same sums as :func:`_terms_pointwise` regrouped (equal
    to round-off)."""
    nv = nu.size
    want_pts = tipP.shape[0] > 0
    nl = nmode.size
    for a in range(nv):
        h[a] = 0.0
        for b in range(nv):
            M[a, b] = Mconst[a, b]
    Ja = np.zeros(nv)
    Jo = np.zeros((2, nv))
    JF = np.zeros((2, nv))
    ao = np.zeros(2)
    o = np.zeros(2)
    o[0] = base[0]
    o[1] = base[1]
    alpha = base[2]
    Vg = 0.0
    Se = np.zeros(8)
    Q = np.zeros((11, 11))
    qv = np.zeros(11)
    C0 = np.zeros(11)
    C1 = np.zeros(11)
    U = np.zeros((3, nv))
    W = np.zeros((11, nv))
    for i in range(nl):
        j = jidx[i]
        if j >= 0:  # a joint; j < 0: a rigid clamp to the previous body's tip
            alpha += nu[j]
            Ja[j] += 1.0
        nc = ncol[i]  # columns 0..nc-1 hold every nonzero of this body's Jacobians
        ad = 0.0
        for a in range(nc):
            ad += Ja[a] * nud[a]
        c = np.cos(alpha)
        s = np.sin(alpha)
        n = nmode[i]
        off = doff[i]
        nq = 3 + n
        jf = Jframe[i]
        if jf != 0.0:
            for a in range(nc):
                if Ja[a] != 0.0:
                    for b in range(nc):
                        M[a, b] += jf * Ja[a] * Ja[b]
        for a in range(nq):
            qv[a] = 0.0
            for b in range(nq):
                Q[a, b] = 0.0
        # U's dense rows at the frame origin (before the tip point moves J_o to the next one)
        for a in range(nc):
            U[0, a] = c * Jo[0, a] + s * Jo[1, a]
            U[1, a] = -s * Jo[0, a] + c * Jo[1, a]
            U[2, a] = Ja[a]
        # R^T (a_o - g): the frame origin's acceleration less gravity, in F
        gx = c * (ao[0] - grav[0]) + s * (ao[1] - grav[1])
        gy = -s * (ao[0] - grav[0]) + c * (ao[1] - grav[1])
        C0[0] = 1.0
        C0[1] = 0.0
        C1[0] = 0.0
        C1[1] = 1.0
        for p in range(npts[i]):
            m = sm[i, p]
            if m == 0.0:
                continue
            rx = sa[i, p]
            ry = 0.0
            rdx = 0.0
            rdy = 0.0
            sdd = 0.0
            for k in range(n):
                acc = 0.0
                accd = 0.0
                for l in range(n):
                    skl = S[i, p, k, l]
                    acc += skl * nu[off + l]
                    accd += skl * nud[off + l]
                Se[k] = acc
                ph = phi[i, p, k]
                rx -= 0.5 * acc * nu[off + k]
                ry += ph * nu[off + k]
                rdx -= acc * nud[off + k]
                rdy += ph * nud[off + k]
                sdd += accd * nud[off + k]
            bx = -ad * ad * rx - 2.0 * ad * rdy - sdd
            by = -ad * ad * ry + 2.0 * ad * rdx
            px = o[0] + c * rx - s * ry
            py = o[1] + s * rx + c * ry
            Vg -= m * (grav[0] * px + grav[1] * py)
            C0[2] = -ry
            C1[2] = rx
            for k in range(n):
                C0[3 + k] = -Se[k]
                C1[3 + k] = phi[i, p, k]
            fx = gx + bx
            fy = gy + by
            for a in range(nq):
                ma0 = m * C0[a]
                ma1 = m * C1[a]
                for b in range(a, nq):
                    Q[a, b] += ma0 * C0[b] + ma1 * C1[b]
                qv[a] += ma0 * fx + ma1 * fy
        # the tip point: the next body's frame origin, its Jacobian and acceleration
        rx = Lr[i]
        ry = 0.0
        rdx = 0.0
        rdy = 0.0
        sdd = 0.0
        for k in range(n):
            acc = 0.0
            accd = 0.0
            for l in range(n):
                acc += SL[i, k, l] * nu[off + l]
                accd += SL[i, k, l] * nud[off + l]
            Se[k] = acc
            rx -= 0.5 * acc * nu[off + k]
            ry += phiL[i, k] * nu[off + k]
            rdx -= acc * nud[off + k]
            rdy += phiL[i, k] * nud[off + k]
            sdd += accd * nud[off + k]
        bx = -ad * ad * rx - 2.0 * ad * rdy - sdd
        by = -ad * ad * ry + 2.0 * ad * rdx
        for a in range(nc):
            JF[0, a] = -ry * Ja[a]
            JF[1, a] = rx * Ja[a]
        for k in range(n):
            JF[0, off + k] -= Se[k]
            JF[1, off + k] += phiL[i, k]
        o[0] += c * rx - s * ry
        o[1] += s * rx + c * ry
        for a in range(nc):
            Jo[0, a] += c * JF[0, a] - s * JF[1, a]
            Jo[1, a] += s * JF[0, a] + c * JF[1, a]
        ao[0] += c * bx - s * by
        ao[1] += s * bx + c * by
        # B_i = U^T Q U on columns 0..nc-1 (upper triangle), H_i = U^T qv. Rows 0..2 of U
        # are dense (R^T J_o, J_alpha at the frame), rows 3.. select the body's modes
        for a in range(nq):
            for b in range(a):
                Q[a, b] = Q[b, a]
        for r in range(nq):  # W = Q U
            for b in range(nc):
                W[r, b] = Q[r, 0] * U[0, b] + Q[r, 1] * U[1, b] + Q[r, 2] * U[2, b]
            for k in range(n):
                W[r, off + k] += Q[r, 3 + k]
        for a in range(nc):
            u0 = U[0, a]
            u1 = U[1, a]
            u2 = U[2, a]
            for b in range(a, nc):
                M[a, b] += u0 * W[0, b] + u1 * W[1, b] + u2 * W[2, b]
            if want_h:
                h[a] += u0 * qv[0] + u1 * qv[1] + u2 * qv[2]
        for k in range(n):
            a = off + k
            for b in range(a, nc):
                M[a, b] += W[3 + k, b]
            if want_h:
                h[a] += qv[3 + k]
        # tip body rotary inertia: angle alpha + phi'(L) eta; next frame angle row
        for k in range(n):
            alpha += slopeL[i, k] * nu[off + k]
            Ja[off + k] += slopeL[i, k]
        jt = Jtip[i]
        if jt != 0.0:
            for a in range(nc):
                if Ja[a] != 0.0:
                    for b in range(nc):
                        M[a, b] += jt * Ja[a] * Ja[b]
        if want_pts:
            tipP[i, 0] = o[0]
            tipP[i, 1] = o[1]
            tipP[i, 2] = alpha
            for a in range(nv):
                tipJ[i, 0, a] = Jo[0, a]
                tipJ[i, 1, a] = Jo[1, a]
                tipJ[i, 2, a] = Ja[a]
            tipA[i, 0] = ao[0]
            tipA[i, 1] = ao[1]
            tipA[i, 2] = 0.0
    for a in range(nv):
        for b in range(a + 1, nv):
            M[b, a] = M[a, b]
    return Vg


@njit
def _accel(nu, nud, tau, pars, Kt, Dt, E, M, h):  # pragma: no cover - compiled
    (base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr, Jframe, Jtip,
     Mconst, jidx, ncol) = pars
    closed_form_terms(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL,
                      Lr, Jframe, Jtip, Mconst, jidx, ncol, M, h, True)
    rhs = E @ tau - h - Kt @ nu - Dt @ nud
    return np.linalg.solve(M, rhs)


@njit
def _terms_invariants(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL,
                      slopeL, Lr, Jframe, Jtip, Mconst, jidx, ncol, M, h, invs, iphi, imat,
                      ifs, iff):  # pragma: no cover - compiled
    """B into M and H into h as :func:`_terms_points`, each body's frame sums Q, qv from its
    modal inertia invariants (:mod:`flexdyn.beam.invariants`: the point sums of m_g, a_g,
    phi_g, S_g as polynomials of degree <= 4 in eta, computed once) instead of a loop over its
    mass points; equal to the point sums to round-off. invs (nb, 3) = (mass, axial moment,
    axial inertia); iphi (nb, 2, nmx) = (modal moment, axial modal); imat (nb, 3, nmx, nmx) =
    (modal mass, fs mass, fs axial); ifs (nb, nmx, nmx, nmx) fs modal; iff (nb, nmx, nmx, nmx,
    nmx) fs fs. Returns the gravity potential [J]."""
    nv = nu.size
    want_pts = False
    want_h = True
    tipP = np.empty((0, 3))
    tipJ = np.empty((0, 3, 0))
    tipA = np.empty((0, 3))
    nl = nmode.size
    for a in range(nv):
        h[a] = 0.0
        for b in range(nv):
            M[a, b] = Mconst[a, b]
    Ja = np.zeros(nv)
    Jo = np.zeros((2, nv))
    JF = np.zeros((2, nv))
    ao = np.zeros(2)
    o = np.zeros(2)
    o[0] = base[0]
    o[1] = base[1]
    alpha = base[2]
    Vg = 0.0
    Se = np.zeros(8)
    Q = np.zeros((11, 11))
    qv = np.zeros(11)
    C0 = np.zeros(11)
    C1 = np.zeros(11)
    U = np.zeros((3, nv))
    W = np.zeros((11, nv))
    X = np.zeros((8, 8))
    Xd = np.zeros((8, 8))
    A2 = np.zeros((8, 8))
    Wm = np.zeros((8, 8))
    se = np.zeros(8)
    sd = np.zeros(8)
    sae = np.zeros(8)
    mpe = np.zeros(8)
    a2e = np.zeros(8)
    for i in range(nl):
        j = jidx[i]
        if j >= 0:  # a joint; j < 0: a rigid clamp to the previous body's tip
            alpha += nu[j]
            Ja[j] += 1.0
        nc = ncol[i]  # columns 0..nc-1 hold every nonzero of this body's Jacobians
        ad = 0.0
        for a in range(nc):
            ad += Ja[a] * nud[a]
        c = np.cos(alpha)
        s = np.sin(alpha)
        n = nmode[i]
        off = doff[i]
        nq = 3 + n
        jf = Jframe[i]
        if jf != 0.0:
            for a in range(nc):
                if Ja[a] != 0.0:
                    for b in range(nc):
                        M[a, b] += jf * Ja[a] * Ja[b]
        for a in range(nq):
            qv[a] = 0.0
            for b in range(nq):
                Q[a, b] = 0.0
        # U's dense rows at the frame origin (before the tip point moves J_o to the next one)
        for a in range(nc):
            U[0, a] = c * Jo[0, a] + s * Jo[1, a]
            U[1, a] = -s * Jo[0, a] + c * Jo[1, a]
            U[2, a] = Ja[a]
        # R^T (a_o - g): the frame origin's acceleration less gravity, in F
        gx = c * (ao[0] - grav[0]) + s * (ao[1] - grav[1])
        gy = -s * (ao[0] - grav[0]) + c * (ao[1] - grav[1])
        C0[0] = 1.0
        C0[1] = 0.0
        C1[0] = 0.0
        C1[1] = 1.0
        # frame sums from the invariants (flexdyn.beam.invariants.frame_sums, in place)
        mass = invs[i, 0]
        Gx = -gx  # R^T (g - a_o)
        Gy = -gy
        pe = 0.0
        pd = 0.0
        for k in range(n):
            pe += iphi[i, 0, k] * nu[off + k]
            pd += iphi[i, 0, k] * nud[off + k]
            v1 = 0.0
            v2 = 0.0
            v3 = 0.0
            v4 = 0.0
            for l in range(n):
                v1 += imat[i, 1, k, l] * nu[off + l]
                v2 += imat[i, 1, k, l] * nud[off + l]
                v3 += imat[i, 2, k, l] * nu[off + l]
                v4 += imat[i, 0, k, l] * nu[off + l]
            se[k] = v1
            sd[k] = v2
            sae[k] = v3
            mpe[k] = v4
            for j2 in range(n):
                x1 = 0.0
                x2 = 0.0
                y1 = 0.0
                y2 = 0.0
                for l in range(n):
                    x1 += ifs[i, k, j2, l] * nu[off + l]
                    x2 += ifs[i, k, j2, l] * nud[off + l]
                    for l2 in range(n):
                        y1 += iff[i, k, l, j2, l2] * nu[off + l] * nu[off + l2]
                        y2 += iff[i, k, j2, l, l2] * nud[off + l] * nud[off + l2]
                X[k, j2] = x1
                Xd[k, j2] = x2
                A2[k, j2] = y1
                Wm[k, j2] = y2
        eta_se = 0.0
        eta_sae = 0.0
        eta_mpe = 0.0
        etad_sd = 0.0
        eta_sd = 0.0
        etad_sae = 0.0
        etad_mpe = 0.0
        for k in range(n):
            v = 0.0
            for l in range(n):
                v += A2[k, l] * nu[off + l]
            a2e[k] = v
        eta_a2e = 0.0
        etad_a2e = 0.0
        eXde = 0.0
        for k in range(n):
            e = nu[off + k]
            ed = nud[off + k]
            eta_se += e * se[k]
            eta_sae += e * sae[k]
            eta_mpe += e * mpe[k]
            eta_a2e += e * a2e[k]
            etad_sd += ed * sd[k]
            eta_sd += e * sd[k]
            etad_sae += ed * sae[k]
            etad_mpe += ed * mpe[k]
            etad_a2e += ed * a2e[k]
            for l in range(n):
                eXde += e * Xd[k, l] * nud[off + l]
        m12 = invs[i, 1] - 0.5 * eta_se
        Q[0, 0] = mass
        Q[1, 1] = mass
        Q[0, 1] = 0.0
        Q[0, 2] = -pe
        Q[1, 2] = m12
        Q[2, 2] = invs[i, 2] - eta_sae + 0.25 * eta_a2e + eta_mpe
        for k in range(n):
            xte = 0.0
            xe = 0.0
            xted = 0.0
            xed = 0.0
            we = 0.0
            for l in range(n):
                xte += X[l, k] * nu[off + l]
                xe += X[k, l] * nu[off + l]
                xted += X[l, k] * nud[off + l]
                xed += X[k, l] * nud[off + l]
                we += Wm[k, l] * nu[off + l]
                Q[3 + k, 3 + l] = imat[i, 0, k, l] + A2[k, l]
            Q[0, 3 + k] = -se[k]
            Q[1, 3 + k] = iphi[i, 0, k]
            Q[2, 3 + k] = iphi[i, 1, k] + xte - 0.5 * xe
            qv[3 + k] = (-2.0 * ad * xed + 2.0 * ad * xted - ad * ad * mpe[k]
                         + ad * ad * (sae[k] - 0.5 * a2e[k]) + we + Gx * se[k]
                         - Gy * iphi[i, 0, k])
        qv[0] = -2.0 * ad * pd - ad * ad * m12 - etad_sd - mass * Gx
        qv[1] = -2.0 * ad * eta_sd - ad * ad * pe - mass * Gy
        qv[2] = (-2.0 * ad * (etad_sae - 0.5 * etad_a2e) + 2.0 * ad * etad_mpe + eXde
                 - Gy * m12 + Gx * pe)
        Vg -= (grav[0] * (mass * o[0] + c * m12 - s * pe)
               + grav[1] * (mass * o[1] + s * m12 + c * pe))
        # the tip point: the next body's frame origin, its Jacobian and acceleration
        rx = Lr[i]
        ry = 0.0
        rdx = 0.0
        rdy = 0.0
        sdd = 0.0
        for k in range(n):
            acc = 0.0
            accd = 0.0
            for l in range(n):
                acc += SL[i, k, l] * nu[off + l]
                accd += SL[i, k, l] * nud[off + l]
            Se[k] = acc
            rx -= 0.5 * acc * nu[off + k]
            ry += phiL[i, k] * nu[off + k]
            rdx -= acc * nud[off + k]
            rdy += phiL[i, k] * nud[off + k]
            sdd += accd * nud[off + k]
        bx = -ad * ad * rx - 2.0 * ad * rdy - sdd
        by = -ad * ad * ry + 2.0 * ad * rdx
        for a in range(nc):
            JF[0, a] = -ry * Ja[a]
            JF[1, a] = rx * Ja[a]
        for k in range(n):
            JF[0, off + k] -= Se[k]
            JF[1, off + k] += phiL[i, k]
        o[0] += c * rx - s * ry
        o[1] += s * rx + c * ry
        for a in range(nc):
            Jo[0, a] += c * JF[0, a] - s * JF[1, a]
            Jo[1, a] += s * JF[0, a] + c * JF[1, a]
        ao[0] += c * bx - s * by
        ao[1] += s * bx + c * by
        # B_i = U^T Q U on columns 0..nc-1 (upper triangle), H_i = U^T qv. Rows 0..2 of U
        # are dense (R^T J_o, J_alpha at the frame), rows 3.. select the body's modes
        for a in range(nq):
            for b in range(a):
                Q[a, b] = Q[b, a]
        for r in range(nq):  # W = Q U
            for b in range(nc):
                W[r, b] = Q[r, 0] * U[0, b] + Q[r, 1] * U[1, b] + Q[r, 2] * U[2, b]
            for k in range(n):
                W[r, off + k] += Q[r, 3 + k]
        for a in range(nc):
            u0 = U[0, a]
            u1 = U[1, a]
            u2 = U[2, a]
            for b in range(a, nc):
                M[a, b] += u0 * W[0, b] + u1 * W[1, b] + u2 * W[2, b]
            if want_h:
                h[a] += u0 * qv[0] + u1 * qv[1] + u2 * qv[2]
        for k in range(n):
            a = off + k
            for b in range(a, nc):
                M[a, b] += W[3 + k, b]
            if want_h:
                h[a] += qv[3 + k]
        # tip body rotary inertia: angle alpha + phi'(L) eta; next frame angle row
        for k in range(n):
            alpha += slopeL[i, k] * nu[off + k]
            Ja[off + k] += slopeL[i, k]
        jt = Jtip[i]
        if jt != 0.0:
            for a in range(nc):
                if Ja[a] != 0.0:
                    for b in range(nc):
                        M[a, b] += jt * Ja[a] * Ja[b]
        if want_pts:
            tipP[i, 0] = o[0]
            tipP[i, 1] = o[1]
            tipP[i, 2] = alpha
            for a in range(nv):
                tipJ[i, 0, a] = Jo[0, a]
                tipJ[i, 1, a] = Jo[1, a]
                tipJ[i, 2, a] = Ja[a]
            tipA[i, 0] = ao[0]
            tipA[i, 1] = ao[1]
            tipA[i, 2] = 0.0
    for a in range(nv):
        for b in range(a + 1, nv):
            M[b, a] = M[a, b]
    return Vg


@njit
def _accel(nu, nud, tau, pars, Kt, Dt, E, M, h):  # pragma: no cover - compiled
    (base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr, Jframe, Jtip,
     Mconst, jidx, ncol) = pars
    closed_form_terms(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL,
                      Lr, Jframe, Jtip, Mconst, jidx, ncol, M, h, True)
    rhs = E @ tau - h - Kt @ nu - Dt @ nud
    return np.linalg.solve(M, rhs)


@njit
def _cholesky_solve(M, b, Lw, out):  # pragma: no cover - compiled
    """out = M^-1 b for a symmetric positive definite M (nv, nv) by its Cholesky factor
    M = L L^T built in the work array Lw (M untouched). Returns False if M is not positive
    definite (a pivot <= 0 or not finite)."""
    nv = b.size
    for j in range(nv):
        d = M[j, j]
        for k in range(j):
            d -= Lw[j, k] * Lw[j, k]
        if not d > 0.0:
            return False
        d = np.sqrt(d)
        Lw[j, j] = d
        for i in range(j + 1, nv):
            v = M[i, j]
            for k in range(j):
                v -= Lw[i, k] * Lw[j, k]
            Lw[i, j] = v / d
    for i in range(nv):  # L y = b
        v = b[i]
        for k in range(i):
            v -= Lw[i, k] * out[k]
        out[i] = v / Lw[i, i]
    for i in range(nv - 1, -1, -1):  # L^T z = y
        v = out[i]
        for k in range(i + 1, nv):
            v -= Lw[k, i] * out[k]
        out[i] = v / Lw[i, i]
    return True


@njit
def _accel_work(nu, nud, Etau, pars, Kt, Dt, M, h, Lw, rhs, Dnud,
                out):  # pragma: no cover - compiled
    """nudd into out (nv,) of B nudd + H + K nu + D nud = E tau (E tau given), all work arrays
    preallocated: B, H into M, h (:func:`_terms_invariants`; ``pars`` the chain's tables
    followed by its invariants, ``ClosedFormArm._hot``), D nud into Dnud (for the dissipated
    power), the Cholesky factor into Lw. Returns False when B is not positive definite (out
    then NaN)."""
    (base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr, Jframe, Jtip,
     Mconst, jidx, ncol, invs, iphi, imat, ifs, iff) = pars
    _terms_invariants(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL,
                      Lr, Jframe, Jtip, Mconst, jidx, ncol, M, h, invs, iphi, imat, ifs, iff)
    nv = nu.size
    for a in range(nv):
        kv = 0.0
        dv = 0.0
        for b in range(nv):
            kv += Kt[a, b] * nu[b]
            dv += Dt[a, b] * nud[b]
        Dnud[a] = dv
        rhs[a] = Etau[a] - h[a] - kv - dv
    ok = _cholesky_solve(M, rhs, Lw, out)
    if not ok:
        for a in range(nv):
            out[a] = np.nan
    return ok


@njit
def _rk4_work(x, dt, Etau, n_steps, pars, Kt, Dt, M, h, k, xs, Lw, rhs,
              Dnud):  # pragma: no cover - compiled
    """n_steps RK4 steps of x = (nu, nud, W_in, W_diss) under the held input E tau; in place,
    every work array preallocated (k (4, x.size), xs (x.size,), Lw (nv, nv), rhs, Dnud (nv,)).
    Returns max |(nu, nud)| after the steps (NaN if non-finite), a cheap divergence monitor."""
    nv = (x.size - 2) // 2
    for _ in range(n_steps):
        for st in range(4):
            if st == 0:
                for a in range(x.size):
                    xs[a] = x[a]
            else:
                fac = 0.5 * dt if st < 3 else dt
                for a in range(x.size):
                    xs[a] = x[a] + fac * k[st - 1, a]
            nu = xs[:nv]
            nud = xs[nv:2 * nv]
            _accel_work(nu, nud, Etau, pars, Kt, Dt, M, h, Lw, rhs, Dnud, k[st, nv:2 * nv])
            pin = 0.0
            pd = 0.0
            for a in range(nv):
                k[st, a] = nud[a]
                pin += Etau[a] * nud[a]
                pd += nud[a] * Dnud[a]
            k[st, 2 * nv] = pin
            k[st, 2 * nv + 1] = pd
        for a in range(x.size):
            x[a] += dt / 6.0 * (k[0, a] + 2.0 * k[1, a] + 2.0 * k[2, a] + k[3, a])
    big = 0.0
    for a in range(2 * nv):
        v = abs(x[a])
        if not v <= big:  # also catches NaN
            big = v
    return big


@njit
def _rk4(x, dt, tau, n_steps, pars, Kt, Dt, E, M, h):  # pragma: no cover - compiled
    """n_steps RK4 steps of x = (nu, nud, W_in, W_diss) under the held tau; in place. Returns
    max |(nu, nud)| after the steps (NaN if non-finite), a cheap divergence monitor."""
    nv = (x.size - 2) // 2
    return _rk4_work(x, dt, E @ tau, n_steps, pars, Kt, Dt, M, h, np.zeros((4, x.size)),
                     np.empty(x.size), np.zeros((nv, nv)), np.empty(nv), np.empty(nv))


@njit
def _rk4_reference(x, dt, tau, n_steps, pars, Kt, Dt, E, M, h):  # pragma: no cover - compiled
    """:func:`_rk4` on the reference terms (:func:`_terms_pointwise`) and LAPACK's solve, the
    plain form of the same step (tests: equal to round-off)."""
    (base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr, Jframe, Jtip,
     Mconst, jidx, ncol) = pars
    nv = (x.size - 2) // 2
    Etau = E @ tau
    k = np.zeros((4, x.size))
    xs = np.empty(x.size)
    for _ in range(n_steps):
        for st in range(4):
            xs[:] = x if st == 0 else x + (0.5 * dt if st < 3 else dt) * k[st - 1]
            nu = xs[:nv]
            nud = xs[nv:2 * nv]
            _terms_pointwise(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL,
                             slopeL, Lr, Jframe, Jtip, Mconst, jidx, ncol, M, h, True,
                             np.empty((0, 3)), np.empty((0, 3, 0)), np.empty((0, 3)))
            k[st, :nv] = nud
            k[st, nv:2 * nv] = np.linalg.solve(M, Etau - h - Kt @ nu - Dt @ nud)
            k[st, 2 * nv] = Etau @ nud
            k[st, 2 * nv + 1] = nud @ (Dt @ nud)
        x += dt / 6.0 * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3])
    return np.max(np.abs(x[:2 * nv]))


@njit
def _input(E, tau, out):  # pragma: no cover - compiled
    """out = E tau (nv,) without allocating."""
    for a in range(E.shape[0]):
        v = 0.0
        for b in range(E.shape[1]):
            v += E[a, b] * tau[b]
        out[a] = v


@njit
def _rk4_table(x, dt, taus, pars, Kt, Dt, E, M, h):  # pragma: no cover - compiled
    """taus.shape[0] RK4 steps of x = (nu, nud, W_in, W_diss), the torque held at row k of
    taus (nsteps, nj) over step k (zero-order hold at the step); in place. Returns max
    |(nu, nud)| after the steps (NaN if non-finite)."""
    nv = (x.size - 2) // 2
    kw, xs, Lw = np.zeros((4, x.size)), np.empty(x.size), np.zeros((nv, nv))
    rhs, Dnud, Etau = np.empty(nv), np.empty(nv), np.empty(nv)
    big = 0.0
    for k in range(taus.shape[0]):
        _input(E, taus[k], Etau)
        big = _rk4_work(x, dt, Etau, 1, pars, Kt, Dt, M, h, kw, xs, Lw, rhs, Dnud)
        if not big <= 1e300:
            return big
    return big


@njit
def _rk4_record(x, dt, taus, rec, k0, X, row0, limit, pars, Kt, Dt, E, M,
                h):  # pragma: no cover - compiled
    """taus.shape[0] RK4 steps as :func:`_rk4_table` (global step numbers k0, k0 + 1, ...), x
    copied into X[row0 + j] (j = 0, 1, ...) after every step whose global number + 1 is a
    multiple of rec, and after a step that leaves max |(nu, nud)| >= limit or non-finite
    (then the loop stops). Returns (rows written, steps done)."""
    nrow = 0
    n = taus.shape[0]
    nv = (x.size - 2) // 2
    kw, xs, Lw = np.zeros((4, x.size)), np.empty(x.size), np.zeros((nv, nv))
    rhs, Dnud, Etau = np.empty(nv), np.empty(nv), np.empty(nv)
    for k in range(n):
        _input(E, taus[k], Etau)
        big = _rk4_work(x, dt, Etau, 1, pars, Kt, Dt, M, h, kw, xs, Lw, rhs, Dnud)
        bad = not big < limit
        if (k0 + k + 1) % rec == 0 or bad:
            X[row0 + nrow, :] = x
            nrow += 1
        if bad:
            return nrow, k + 1
    return nrow, n


@njit
def _outputs(X, pars, nv, T, V, tipP):  # pragma: no cover - compiled
    """Per row of X (N, 2 nv + 2): kinetic and potential energy T, V (N,) [J] (V without the
    elastic part K, added by the caller) and the tip poses tipP (N, nl, 3)."""
    (base, grav, nmode, doff, npts, sa, sm, phi, S, phiL, SL, slopeL, Lr, Jframe, Jtip,
     Mconst, jidx, ncol) = pars
    nl = nmode.size
    M = np.zeros((nv, nv))
    h = np.zeros(nv)
    tJ = np.zeros((nl, 3, nv))
    tA = np.zeros((nl, 3))
    tP = np.zeros((nl, 3))
    for r in range(X.shape[0]):
        nu = X[r, :nv].copy()
        nud = X[r, nv:2 * nv].copy()
        V[r] = _terms_points(nu, nud, base, grav, nmode, doff, npts, sa, sm, phi, S, phiL,
                             SL, slopeL, Lr, Jframe, Jtip, Mconst, jidx, ncol, M, h, False,
                             tP, tJ, tA)
        T[r] = 0.5 * (nud @ (M @ nud))
        tipP[r] = tP


class ClosedFormArm:
    """The closed-form model of a :class:`FlexArm` (module docstring).

    ``terms(nu, nud) -> (B (n_nu, n_nu), H (n_nu,))`` the S1-form inertia and velocity +
    gravity terms (owned work arrays: copy to keep); ``accelerations(nu, nud, tau)``;
    ``rk4_step(x, dt, tau, n=1)`` advances x = (nu, nud, W_in, W_diss) (2 n_nu + 2,) in place
    (W_in, W_diss the input work and the dissipated energy [J]); ``energies(nu, nud)`` ->
    (T, V) [J]; ``tip_deflections(nu)`` -> (nj,) v_i(L_i) [m] in link i's root frame (0 for
    rigid links). K, D, E: the arm's nu-space stiffness, damping and input map.
    """

    def __init__(self, arm: FlexArm, segments: int | Sequence[int] = 1) -> None:
        if not isinstance(arm, FlexArm):
            raise NonPhysicalError(f"ClosedFormArm: expected a FlexArm, got "
                                   f"{type(arm).__name__}", name="arm", expected="FlexArm",
                                   got=type(arm).__name__)
        if arm.coupling != "full":
            raise NonPhysicalError("ClosedFormArm: expected coupling='full' (the alternate model "
                                   f"is not a Lagrangian chain), got {arm.coupling!r}",
                                   name="coupling", expected="full", got=arm.coupling)
        if arm.nb or arm.orbital_terms:
            raise NonPhysicalError("ClosedFormArm: expected an arm on a fixed base (a moving "
                                   "base runs on the assembly model, FlexArmSystem), got a "
                                   "platform", name="platform", expected="fixed base",
                                   got="platform")
        self.arm = arm
        bodies = chain_bodies(arm, segments)
        self.bodies = tuple(bodies)
        self.segments = segment_counts(arm, segments)
        nj, nb = arm.nj, len(bodies)
        self.nj = nj
        # nu = (theta (nj), delta of every flexible body in chain order, q_m (nm))
        nmode = np.array([cb.n for cb in bodies], dtype=np.int64)
        self.nd = int(nmode.sum())
        nv = nj + self.nd + arm.nm
        self.n_nu = nv
        doff = np.zeros(nb, dtype=np.int64)
        jidx = np.array([cb.joint for cb in bodies], dtype=np.int64)
        ncol = np.zeros(nb, dtype=np.int64)
        o, top = nj, 0
        self.delta_slices: list[slice] = []  # per body, into delta
        for b, cb in enumerate(bodies):
            doff[b] = o if cb.n else 0
            self.delta_slices.append(slice(o - nj, o - nj + cb.n))
            o += cb.n
            top = max(top, cb.joint + 1, int(doff[b] + cb.n) if cb.n else 0)
            ncol[b] = top
        self.link_last = np.array([max(b for b, cb in enumerate(bodies) if cb.link == i)
                                   for i in range(nj)], dtype=np.int64)
        P = max(cb.s.size for cb in bodies)
        nmx = max(1, int(nmode.max()))
        sa, sm = np.zeros((nb, P)), np.zeros((nb, P))
        phi, S = np.zeros((nb, P, nmx)), np.zeros((nb, P, nmx, nmx))
        phiL, SL, slopeL = np.zeros((nb, nmx)), np.zeros((nb, nmx, nmx)), np.zeros((nb, nmx))
        npts = np.zeros(nb, dtype=np.int64)
        Jframe, Jtip, Lr = np.zeros(nb), np.zeros(nb), np.zeros(nb)
        for b, cb in enumerate(bodies):
            k, n = cb.s.size, cb.n
            npts[b] = k
            sa[b, :k], sm[b, :k] = cb.s, cb.m
            phi[b, :k, :n], S[b, :k, :n, :n] = cb.phi, cb.S
            if n:
                phiL[b, :n], SL[b, :n, :n] = cb.phi[-1], cb.S[-1]
            slopeL[b, :n] = cb.slope
            Jframe[b], Jtip[b], Lr[b] = cb.frame_inertia, cb.tip_inertia, cb.length
        # the arm's joint, motor and rotor terms, moved from its nu layout to this one
        keep = np.concatenate([np.arange(nj), arm.nj + arm.nd + np.arange(arm.nm)])
        to = np.concatenate([np.arange(nj), nj + self.nd + np.arange(arm.nm)])

        def moved(A: Array) -> Array:
            out = np.zeros((nv, nv))
            out[np.ix_(to, to)] = A[np.ix_(keep, keep)]
            return out

        Kb, Db = np.zeros((nv, nv)), np.zeros((nv, nv))
        for b, cb in enumerate(bodies):
            if cb.n:
                r = nj + np.arange(self.nd)[self.delta_slices[b]]
                Kb[np.ix_(r, r)] = cb.K
                if cb.D is not None:
                    Db[np.ix_(r, r)] = cb.D
        Mconst = moved(np.asarray(arm.B_rotor, float))  # hub rotors on the joint rates
        if arm.nm:
            r = nj + self.nd + np.arange(arm.nm)
            Mconst[r, r] = arm.asm.by_name["motors"].inertia
            Db[r, r] = arm.asm.by_name["motors"].damping
        self.K = np.ascontiguousarray(Kb + moved(np.asarray(arm.K_joint, float)))
        self.D = np.ascontiguousarray(Db + moved(np.asarray(arm.D_joint, float)))
        E = np.zeros((nv, nj))
        E[to] = np.asarray(arm.E, float)[keep]
        self.E = np.ascontiguousarray(E)
        base = np.asarray(arm.skeleton.base, float)
        self._pars = (base, np.asarray(arm.gravity, float).copy(), nmode, doff, npts, sa, sm,
                      phi, S, phiL, SL, slopeL, Lr, Jframe, Jtip, Mconst, jidx, ncol)
        self._phiL, self._doff, self._nmode = phiL, doff, nmode
        # each body's modal inertia invariants (flexdyn.beam.invariants) for the RK4 kernel
        invs, iphi = np.zeros((nb, 3)), np.zeros((nb, 2, nmx))
        imat, ifs = np.zeros((nb, 3, nmx, nmx)), np.zeros((nb, nmx, nmx, nmx))
        iff = np.zeros((nb, nmx, nmx, nmx, nmx))
        for b, cb in enumerate(bodies):
            n = cb.n
            iv = planar_invariants(cb.m, cb.s, cb.phi, cb.S)
            invs[b] = iv.mass, iv.axial_moment, iv.axial_inertia
            if n:
                iphi[b, 0, :n], iphi[b, 1, :n] = iv.modal_moment, iv.axial_modal
                imat[b, 0, :n, :n], imat[b, 1, :n, :n] = iv.modal_mass, iv.fs_mass
                imat[b, 2, :n, :n] = iv.fs_axial
                ifs[b, :n, :n, :n], iff[b, :n, :n, :n, :n] = iv.fs_modal, iv.fs_fs
        self._hot = self._pars + (invs, iphi, imat, ifs, iff)
        self.M = np.zeros((nv, nv))
        self.h = np.zeros(nv)
        self._pose = np.zeros((nb, 3))
        self._jac = np.zeros((nb, 3, nv))
        self._bias = np.zeros((nb, 3))
        self.tip_pose = self._pose[self.link_last] if nb != nj else self._pose
        self.tip_jacobian = self._jac[self.link_last] if nb != nj else self._jac
        self.tip_bias = self._bias[self.link_last] if nb != nj else self._bias
        self._link_damping()
        # compile (or load from numba's cache) outside any timed loop
        x = np.zeros(2 * nv + 2)
        _rk4(x, 1e-6, np.zeros(nj), 1, self._hot, self.K, self.D, self.E, self.M, self.h)
        closed_form_terms(x[:nv], x[:nv], *self._pars, self.M, self.h, True)
        _rk4_table(x, 1e-6, np.zeros((1, nj)), self._hot, self.K, self.D, self.E, self.M,
                   self.h)
        self.tip_kinematics(x[:nv], x[:nv])
        self.simulate(x, 1e-6, np.zeros((1, nj)), 1, np.zeros((2, x.size)))
        self.outputs(np.zeros((1, x.size)))

    def _link_damping(self) -> None:
        """Modal damping of every segmented link as a whole (:mod:`flexdyn.flexarm.segments`):
        D_ll = M_ll Phi diag(2 zeta omega) Phi^T M_ll on the link's segment coordinates, with
        M_ll the block of B at the straight chain (nu = 0: the link clamped at its root, the
        outboard arm locked straight), K_ll its stiffness and zeta the link's ratio
        (``FlexArm.modal_damping_ratio``)."""
        from flexdyn.beam.damping import modal_damping

        nv, nj = self.n_nu, self.nj
        D = self.D.copy()
        B0 = self.mass(np.zeros(nv)).copy()
        for i in range(nj):
            zeta = self.arm.modal_damping_ratio[i]
            if self.segments[i] == 1 or not zeta:
                continue
            r = nj + np.concatenate([np.arange(self.nd)[self.delta_slices[b]]
                                     for b, cb in enumerate(self.bodies) if cb.link == i])
            D[np.ix_(r, r)] = modal_damping(B0[np.ix_(r, r)], self.K[np.ix_(r, r)], zeta)
        self.D = np.ascontiguousarray(D)

    def _check(self, name: str, x: ArrayLike, n: int) -> Array:
        a = np.ascontiguousarray(x, dtype=float)
        if a.shape != (n,):
            raise ShapeError(f"{name}: expected shape ({n},), got {a.shape}", name=name,
                             expected=(n,), got=a.shape)
        return a

    def terms(self, nu: ArrayLike, nud: ArrayLike) -> tuple[Array, Array]:
        """(B (n_nu, n_nu), H (n_nu,)) at (nu, nud) [SI]; arrays owned by the model."""
        n = self.n_nu
        closed_form_terms(self._check("nu", nu, n), self._check("nud", nud, n), *self._pars,
                          self.M, self.h, True)
        return self.M, self.h

    def mass(self, nu: ArrayLike) -> Array:
        """B(nu) (n_nu, n_nu) (owned work array)."""
        n = self.n_nu
        closed_form_terms(self._check("nu", nu, n), np.zeros(n), *self._pars, self.M, self.h,
                          False)
        return self.M

    def accelerations(self, nu: ArrayLike, nud: ArrayLike, tau: ArrayLike) -> Array:
        """nudd (n_nu,) of B nudd + H + K nu + D nud = E tau."""
        n = self.n_nu
        return _accel(self._check("nu", nu, n), self._check("nud", nud, n),
                      self._check("tau", tau, self.nj), self._pars, self.K, self.D, self.E,
                      self.M, self.h)

    def tip_kinematics(self, nu: ArrayLike, nud: ArrayLike) -> tuple[Array, Array, Array]:
        """Every link's tip as an attachment point, from the same kernel as :meth:`terms`:
        pose (nj, 3) = (x, y, angle) [m, m, rad] in world axes (the angle includes the end
        slope: the frame angle of the next link before its joint angle), Jacobian
        (nj, 3, n_nu) with tip velocity = J nud, and the velocity-product acceleration
        (nj, 3) with tip acceleration = J nudd + bias (angle entry 0: the angle is linear in
        nu). Arrays owned by the model (also fills B, H: :meth:`terms`)."""
        n = self.n_nu
        _terms_points(self._check("nu", nu, n), self._check("nud", nud, n), *self._pars,
                      self.M, self.h, True, self._pose, self._jac, self._bias)
        if self._pose is not self.tip_pose:  # segmented links: each link's last segment
            self.tip_pose[:] = self._pose[self.link_last]
            self.tip_jacobian[:] = self._jac[self.link_last]
            self.tip_bias[:] = self._bias[self.link_last]
        return self.tip_pose, self.tip_jacobian, self.tip_bias

    def body_poses(self, nu: ArrayLike) -> Array:
        """Tip pose (x, y, angle incl. the end slope) [m, m, rad] of every chain body
        (n_bodies, 3) at nu, world axes (a copy)."""
        n = self.n_nu
        _terms_points(self._check("nu", nu, n), np.zeros(n), *self._pars, self.M, self.h,
                      False, self._pose, self._jac, self._bias)
        return self._pose.copy()

    def rk4_table(self, x: Array, dt: float, taus: Array) -> float:
        """Advance x = (nu, nud, W_in, W_diss) by taus.shape[0] RK4 steps of dt [s], the torque
        held at row k of taus (nsteps, nj) [N m] over step k (in place). Returns max
        |(nu, nud)| after the steps (NaN if not finite)."""
        if x.shape != (2 * self.n_nu + 2,) or x.dtype != np.float64:
            raise ShapeError(f"x: expected float shape ({2 * self.n_nu + 2},), got {x.shape}",
                             name="x", expected=(2 * self.n_nu + 2,), got=x.shape)
        taus = np.ascontiguousarray(taus, dtype=float)
        if taus.ndim != 2 or taus.shape[1] != self.nj:
            raise ShapeError(f"taus: expected shape (nsteps, {self.nj}), got {taus.shape}",
                             name="taus", expected=("nsteps", self.nj), got=taus.shape)
        return float(_rk4_table(x, float(dt), taus, self._hot, self.K, self.D, self.E, self.M,
                                self.h))

    def simulate(self, x: Array, dt: float, taus: Array, rec: int, X: Array, row0: int = 0,
                 k0: int = 0, limit: float = 1e8) -> tuple[int, int]:
        """RK4 steps as :meth:`rk4_table` (torque row k held over step k; global step numbers
        from k0), x copied into X[row0 + j] after every step whose global number + 1 is a
        multiple of rec; stops early (after recording) when max |(nu, nud)| >= limit or not
        finite. X needs row0 + taus.shape[0] // rec + 1 rows. Returns (rows written, steps
        done)."""
        if x.shape != (2 * self.n_nu + 2,) or x.dtype != np.float64:
            raise ShapeError(f"x: expected float shape ({2 * self.n_nu + 2},), got {x.shape}",
                             name="x", expected=(2 * self.n_nu + 2,), got=x.shape)
        taus = np.ascontiguousarray(taus, dtype=float)
        rec = max(1, int(rec))
        need = (row0 + taus.shape[0] // rec + 1, x.size)
        if X.ndim != 2 or X.shape[1] != x.size or X.shape[0] < need[0]:
            raise ShapeError(f"X: expected shape (>= {need[0]}, {x.size}), got {X.shape}",
                             name="X", expected=need, got=X.shape)
        r, k = _rk4_record(x, float(dt), taus, rec, int(k0), X, int(row0), float(limit),
                           self._hot, self.K, self.D, self.E, self.M, self.h)
        return int(r), int(k)

    def outputs(self, X: Array) -> tuple[Array, Array, Array]:
        """(T (N,), V (N,), tip poses (N, nj, 3)) [J, J, m/rad] of the states X (N, 2 n_nu + 2)
        (rows as in :meth:`rk4_step`), one compiled pass (:meth:`energies`,
        :meth:`tip_kinematics`)."""
        X = np.ascontiguousarray(X, dtype=float)
        N, n = X.shape[0], self.n_nu
        T, V = np.zeros(N), np.zeros(N)
        P = np.zeros((N, len(self.bodies), 3))
        _outputs(X, self._pars, n, T, V, P)
        P = P[:, self.link_last]
        nu = X[:, :n]
        V += 0.5 * np.einsum("ij,jk,ik->i", nu, self.K, nu)
        return T, V, P

    def rk4_step(self, x: Array, dt: float, tau: ArrayLike, n: int = 1) -> float:
        """Advance x = (nu, nud, W_in, W_diss) by n RK4 steps of dt [s] under the held tau
        (in place; x must be a contiguous float array of size 2 n_nu + 2). Returns
        max |(nu, nud)| after the steps (NaN if the state is not finite)."""
        if x.shape != (2 * self.n_nu + 2,) or x.dtype != np.float64:
            raise ShapeError(f"x: expected float shape ({2 * self.n_nu + 2},), got {x.shape}",
                             name="x", expected=(2 * self.n_nu + 2,), got=x.shape)
        return float(_rk4(x, float(dt), self._check("tau", tau, self.nj), int(n), self._hot,
                          self.K, self.D, self.E, self.M, self.h))

    def terms_reference(self, nu: ArrayLike, nud: ArrayLike) -> tuple[Array, Array]:
        """(B, H) as :meth:`terms` from the point-by-point reference kernel (every mass point's
        world Jacobian formed and summed, O(points n_nu^2) per body): the plain form that the
        reduced kernel of :meth:`terms` regroups (copies)."""
        n = self.n_nu
        M, h = np.zeros((n, n)), np.zeros(n)
        _terms_pointwise(self._check("nu", nu, n), self._check("nud", nud, n), *self._pars, M,
                         h, True, np.empty((0, 3)), np.empty((0, 3, 0)), np.empty((0, 3)))
        return M, h

    def rk4_step_reference(self, x: Array, dt: float, tau: ArrayLike, n: int = 1) -> float:
        """:meth:`rk4_step` on :meth:`terms_reference` and LAPACK's solve (array operations,
        no preallocated work arrays): the reference of the fused compiled step."""
        if x.shape != (2 * self.n_nu + 2,) or x.dtype != np.float64:
            raise ShapeError(f"x: expected float shape ({2 * self.n_nu + 2},), got {x.shape}",
                             name="x", expected=(2 * self.n_nu + 2,), got=x.shape)
        return float(_rk4_reference(x, float(dt), self._check("tau", tau, self.nj), int(n),
                                    self._pars, self.K, self.D, self.E, self.M, self.h))

    def energies(self, nu: ArrayLike, nud: ArrayLike) -> tuple[float, float]:
        """(T, V) [J]: kinetic, and elastic + joint-spring + gravity potential."""
        n = self.n_nu
        nu, nud = self._check("nu", nu, n), self._check("nud", nud, n)
        Vg = closed_form_terms(nu, nud, *self._pars, self.M, self.h, False)
        return 0.5 * float(nud @ self.M @ nud), 0.5 * float(nu @ self.K @ nu) + float(Vg)

    def tip_deflections(self, nu: ArrayLike) -> Array:
        """v_i(L_i) (nj,) [m] in link i's root frame (0 for rigid links); for a segmented
        link the tip's exact lateral offset from the root frame's x axis
        (:meth:`root_frame_deflections`)."""
        nu = self._check("nu", nu, self.n_nu)
        out = np.zeros(self.nj)
        if len(self.bodies) != self.nj:
            self.tip_kinematics(nu, np.zeros(self.n_nu))
            return self.root_frame_deflections(nu[None, :self.nj], self.tip_pose[None])[0]
        for i in range(self.nj):
            n, o = int(self._nmode[i]), int(self._doff[i])
            out[i] = float(self._phiL[i, :n] @ nu[o:o + n])
        return out

    def root_frame_deflections(self, theta: Array, tips: Array) -> Array:
        """Lateral offset (N, nj) [m] of every link's tip from its root frame's x axis,
        -sin(a) dx + cos(a) dy with (dx, dy) = tip_i - root_i and a = the root frame angle
        (previous tip angle + theta_i), from joint angles theta (N, nj) [rad] and link tip
        poses tips (N, nj, 3) (:meth:`outputs`); 0 for rigid links. Equals v_i(L_i) for an
        unsegmented link (its tip sits at (L - u_f, v(L)) in the root frame)."""
        theta = np.atleast_2d(theta)
        tips = np.asarray(tips, float).reshape(theta.shape[0], self.nj, 3)
        base = np.asarray(self.arm.skeleton.base, float)
        root = np.concatenate([np.broadcast_to(base, (theta.shape[0], 1, 3)), tips[:, :-1]],
                              axis=1)
        a = root[:, :, 2] + theta
        d = tips[:, :, :2] - root[:, :, :2]
        out = -np.sin(a) * d[:, :, 0] + np.cos(a) * d[:, :, 1]
        rigid = [i for i in range(self.nj) if i not in self.arm.flexible]
        out[:, rigid] = 0.0
        return out

    def segment_table(self) -> list[tuple[int, int, ModalBasis, slice]]:
        """(link, segment, basis, slice into delta) of every flexible chain body."""
        return [(cb.link, cb.segment, cb.basis, self.delta_slices[b])
                for b, cb in enumerate(self.bodies) if cb.n]

    def static_deflection(self, theta: ArrayLike, tol: float = 1e-11) -> tuple[Array, Array]:
        """Equilibrium nu0 (n_nu,) with the joint angles (and the motor angles of flexible
        joints, through their springs) at theta (nj,) [rad] under gravity, and the holding
        torques tau0 (nj,) [N m]: H(nu, 0) + K nu = E tau0 solved for (delta, q_m, tau0) by
        ``scipy.optimize.root`` (hybrid Powell) from the undeflected arm."""
        import scipy.optimize

        th = self._check("theta", theta, self.nj)
        nj, nd, n = self.nj, self.nd, self.n_nu
        nu0 = np.zeros(n)
        nu0[:nj] = th
        fj = list(self.arm.flex_joints)
        if fj:
            nu0[nj + nd:] = th[fj]

        def residual(zz: Array) -> Array:
            nu = nu0.copy()
            nu[nj:] = zz[:n - nj]
            _, H = self.terms(nu, np.zeros(n))
            return H + self.K @ nu - self.E @ zz[n - nj:]

        z = np.concatenate([nu0[nj:], np.zeros(nj)])
        sol = scipy.optimize.root(residual, z, method="hybr", tol=tol)
        r = residual(sol.x)
        scale = max(1.0, float(np.max(np.abs(self.K @ nu0 + self.terms(nu0, np.zeros(n))[1]))))
        if not np.max(np.abs(r)) <= 1e-8 * scale:
            raise SingularConfigurationError(
                f"static_deflection: expected a residual <= {1e-8 * scale:.3g}, got "
                f"{np.max(np.abs(r)):.3g} ({sol.message})", expected=1e-8 * scale,
                got=float(np.max(np.abs(r))))
        nu = nu0.copy()
        nu[nj:] = sol.x[:n - nj]
        return nu, sol.x[n - nj:].copy()
