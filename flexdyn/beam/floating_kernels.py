"""Compiled (numba) kernels of the planar floating-frame beam (:class:`flexdyn.beam.floating.
FloatingBeam`): mass matrix, bias and attached-point terms, either from the modal inertia
invariants (:func:`pack_invariants`, :func:`_invariant_sums`; equations in
:mod:`flexdyn.beam.invariants`) or in one pass over the mass points (:func:`pack_body`,
:func:`_point_sums`): the packed constants say which (their second entry); and of the planar
assembly that contains such beams (:mod:`flexdyn.assembly.planar`: attachment
residuals and Jacobians, the KKT solve, the projection's least-squares steps; second half).

The equations are those of :mod:`flexdyn.beam.floating` (module docstring, "Kinematics" and
"Dynamics"; Kane, Ryan & Banerjee 1987): with r_g = (a_g - eta^T S_g eta / 2, phi_g eta) in F,
the F-axes point Jacobian rows J_x = (1, 0, -r_y, -(S_g eta)^T), J_y = (0, 1, r_x, phi_g), and

    M = T (sum_g m_g J_g^T J_g + C_tip) T^T,   T = diag(R(theta), I),
    b = T sum_g m_g J_g^T (Jdot_g v - R^T g) + K eta + D etadot,

where Jdot_g v = (-2 thd rdot_y - thd^2 r_x - etad^T S_g etad, 2 thd rdot_x - thd^2 r_y) is the
classical acceleration bias of the point in F axes. The kernels accumulate the block sums of
J^T m J directly (translational, angle and modal blocks) instead of forming J; the invariant
kernel obtains the same block sums as polynomials in eta from sums precomputed over the points
(the same numbers up to round-off). Points use the same formulas
(``FloatingBeam.point_pose`` / ``point_jacobian`` / ``point_bias``).

The numpy implementation in :mod:`flexdyn.beam.floating` is the REFERENCE; these kernels are
tested against it to 1e-12 relative (tests/test_kernels.py). Everything here is plain float64
arrays and ints; outputs are written into preallocated arrays at row/column offsets so that an
assembly can have them write straight into its stacked arrays (one compiled signature serves
the standalone body and the assembly).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from flexdyn.jit import njit

__all__ = ["pack_body", "pack_invariants", "pack_points", "beam_terms", "beams_terms",
           "constraint_terms", "assembly_step", "least_norm", "velocity_projection", "chain_terms",
           "etd2_assembly_step", "ChainTables", "AssemblyTables", "PlanarWork",
           "rk4_assembly_steps", "modal_inertia_forces"]


def _constant_mass(Mc: np.ndarray, mass: float, mphi: np.ndarray,
                   mpp: np.ndarray) -> np.ndarray:
    """Mc plus the configuration-independent F-axes sums (sum m on the translational diagonal,
    sum m phi_v in row / column y, sum m phi_v phi_v^T in the modal block), exactly
    symmetric."""
    Mc = np.array(Mc, dtype=np.float64)
    Mc[0, 0] += mass
    Mc[1, 1] += mass
    Mc[1, 3:] += mphi
    Mc[3:, 1] += mphi
    Mc[3:, 3:] += mpp
    return 0.5 * (Mc + Mc.T)  # exactly symmetric (M is written symmetric)


def _tail(Mc: np.ndarray, K: np.ndarray, D: np.ndarray | None, g: np.ndarray,
          Madd: np.ndarray | None, badd: np.ndarray | None) -> list[np.ndarray]:
    n = K.shape[0]
    nv = 3 + n
    Dm = np.zeros((n, n)) if D is None else D
    used = Madd is not None or badd is not None
    Madd = np.zeros((nv, nv)) if Madd is None else Madd
    badd = np.zeros(nv) if badd is None else badd
    return [Mc.ravel(), K.ravel(), Dm.ravel(), np.asarray(g, float).ravel(), Madd.ravel(),
            badd.ravel(), np.array([1.0 if used else 0.0])]


def pack_body(S: np.ndarray, a: np.ndarray, m: np.ndarray, phi: np.ndarray, Mc: np.ndarray,
              K: np.ndarray, D: np.ndarray | None, g: np.ndarray,
              Madd: np.ndarray | None = None, badd: np.ndarray | None = None) -> np.ndarray:
    """The constants of one body evaluated by point sums, as one flat float64 array (one kernel
    argument): [n, 0 (kind: points), P, S (P, n, n), rows (a, m, phi_v) (P, 2 + n), then the
    tail shared with :func:`pack_invariants`: Mc (nv, nv) constant part of the F-axes mass
    matrix (the tip rotary term plus the configuration-independent sums sum m, sum m phi_v,
    sum m phi_v phi_v^T; rotated to world axes with the rest), K, D (n, n), gravity (2,),
    Madd (nv, nv), badd (nv,) (constant terms added after the rotation, e.g. a hub), flag (1 if
    Madd/badd are used)]."""
    P, n = phi.shape
    Mc = _constant_mass(Mc, m.sum(), m @ phi, phi.T @ (m[:, None] * phi))
    parts = [np.array([n, 0, P], float), S.ravel(), np.column_stack((a, m, phi)).ravel(),
             *_tail(Mc, K, D, g, Madd, badd)]
    return np.ascontiguousarray(np.concatenate(parts), dtype=np.float64)


def pack_invariants(inv: Any, K: np.ndarray, D: np.ndarray | None, g: np.ndarray,
                    Madd: np.ndarray | None = None,
                    badd: np.ndarray | None = None) -> np.ndarray:
    """The constants of one body evaluated from its modal inertia invariants
    (:class:`flexdyn.beam.invariants.PlanarInvariants` ``inv``), as one flat float64 array:
    [n, 1 (kind: invariants), m, m_a, J_a, S_phi (n), A_phi (n), M_pp, S_m, S_a (n, n each),
    T (n, n, n), G_A (np, np), G_W (np, np), then the tail of :func:`pack_body` (Mc built from
    ``inv.rotary``)]. np = n (n + 1) / 2 pairs (i <= j, row-major); the two quartic
    contractions are stored on the pairs with the weight w_kl = 2 - [k = l] folded in:
    G_A[(ij), (kl)] = w_kl (Q_ikjl + Q_iljk) / 2 so that A2_ij = sum G_A[(ij), p] eta_k eta_l,
    and G_W[(ij), (kl)] = w_kl Q_ijkl so that W_ij = sum G_W[(ij), p] etad_k etad_l."""
    n = int(inv.n)
    Q = np.asarray(inv.fs_fs, dtype=float)
    i, j = np.triu_indices(n)  # the pairs, row-major (the kernel's order)
    r, c = i[:, None], j[:, None]
    k, l_ = i[None, :], j[None, :]
    w = np.where(k == l_, 1.0, 2.0)
    GA = w * 0.5 * (Q[r, k, c, l_] + Q[r, l_, c, k])
    GW = w * Q[r, c, k, l_]
    Mc = _constant_mass(inv.rotary, inv.mass, inv.modal_moment, inv.modal_mass)
    parts = [np.array([n, 1, inv.mass, inv.axial_moment, inv.axial_inertia], float),
             inv.modal_moment, inv.axial_modal, inv.modal_mass.ravel(), inv.fs_mass.ravel(),
             inv.fs_axial.ravel(), inv.fs_modal.ravel(), GA.ravel(), GW.ravel(),
             *_tail(Mc, K, D, g, Madd, badd)]
    return np.ascontiguousarray(np.concatenate(parts), dtype=np.float64)


def pack_points(S: np.ndarray, a: np.ndarray, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
    """Tables of Pp points as one flat array: [Pp, S (Pp, n, n), rows (a, phi_v, phi_v')]."""
    Pp = a.size
    return np.ascontiguousarray(np.concatenate(
        (np.array([Pp], float), S.ravel(), np.column_stack((a, phi, dphi)).ravel())),
        dtype=np.float64)


@njit(nogil=True, fastmath={"reassoc", "contract"})
def _point_kinematics(S, phi, eta, etad, Se):
    """Foreshortening and transverse kinematics of one point: Se = S eta (written), and
    (eta^T S eta, eta^T S etad, etad^T S etad, phi . eta, phi . etad) with S (n, n) the point's
    foreshortening matrix and phi (n,) its transverse shape row."""
    n = eta.shape[0]
    see = 0.0
    sed = 0.0
    sdd = 0.0
    ry = 0.0
    rdy = 0.0
    for i in range(n):
        acc = 0.0
        accd = 0.0
        for j in range(n):
            acc += S[i, j] * eta[j]
            accd += S[i, j] * etad[j]
        Se[i] = acc
        see += acc * eta[i]
        sed += acc * etad[i]
        sdd += accd * etad[i]
        ry += phi[i] * eta[i]
        rdy += phi[i] * etad[i]
    return see, sed, sdd, ry, rdy


@njit(nogil=True, fastmath={"reassoc", "contract"})
def _point_sums(S, tab, eta, etad, thd, gx, gy):
    """The F-axes sums of the mass points (S (P, n, n), rows (a, m, phi_v) of ``tab``): returns
    (m, m_02, m_12, m_22, b_0, b_1, b_2, m_0e (n,), m_2e (n,), m_ee (n, n) lower triangle,
    b_e (n,)) without the constant parts packed in Mc (module docstring)."""
    P = tab.shape[0]
    n = eta.shape[0]
    Se = np.empty(n)
    m02 = 0.0
    m12 = 0.0
    m22 = 0.0
    mt = 0.0
    b0 = 0.0
    b1 = 0.0
    b2 = 0.0
    m0e = np.zeros(n)
    m2e = np.zeros(n)
    mee = np.zeros((n, n))
    be = np.zeros(n)
    thd2 = thd * thd
    for p in range(P):
        a = tab[p, 0]
        m = tab[p, 1]
        see, sed, sdd, ry, rdy = _point_kinematics(S[p], tab[p, 2:2 + n], eta, etad, Se)
        rx = a - 0.5 * see
        rdx = -sed
        cax = -2.0 * thd * rdy - thd2 * rx - sdd - gx
        cay = 2.0 * thd * rdx - thd2 * ry - gy
        mt += m
        m02 -= m * ry
        m12 += m * rx
        m22 += m * (rx * rx + ry * ry)
        b0 += m * cax
        b1 += m * cay
        b2 += m * (rx * cay - ry * cax)
        for i in range(n):
            ph = tab[p, 2 + i]
            m0e[i] -= m * Se[i]
            m2e[i] += m * (ry * Se[i] + rx * ph)
            be[i] += m * (ph * cay - Se[i] * cax)
            for j in range(i + 1):
                mee[i, j] += m * Se[i] * Se[j]
    return mt, m02, m12, m22, b0, b1, b2, m0e, m2e, mee, be


@njit(nogil=True, fastmath={"reassoc", "contract"})
def _invariant_sums(iv, eta, etad, thd, gx, gy):
    """The same sums as :func:`_point_sums` from the modal inertia invariants packed in ``iv``
    (:func:`pack_invariants` after the header; equations in flexdyn.beam.invariants):
    O(n^4) operations on the pairs instead of O(P n^2) over the mass points."""
    n = eta.shape[0]
    npair = n * (n + 1) // 2
    mt = iv[0]
    ma = iv[1]
    ja = iv[2]
    o = 3
    sphi = iv[o:o + n]
    o += n
    aphi = iv[o:o + n]
    o += n
    mpp = iv[o:o + n * n].reshape((n, n))
    o += n * n
    sm = iv[o:o + n * n].reshape((n, n))
    o += n * n
    sa = iv[o:o + n * n].reshape((n, n))
    o += n * n
    t3 = iv[o:o + n * n * n].reshape((n, n, n))
    o += n * n * n
    ga = iv[o:o + npair * npair].reshape((npair, npair))
    o += npair * npair
    gw = iv[o:o + npair * npair].reshape((npair, npair))
    # one scratch allocation, cut into the work vectors below
    wk = np.zeros(2 * npair + 2 * n * n + 13 * n)
    ee = wk[0:npair]
    dd = wk[npair:2 * npair]
    o = 2 * npair
    A2 = wk[o:o + n * n].reshape((n, n))
    o += n * n
    W = wk[o:o + n * n].reshape((n, n))
    o += n * n
    se = wk[o:o + n]
    sd = wk[o + n:o + 2 * n]
    sae = wk[o + 2 * n:o + 3 * n]
    mpe = wk[o + 3 * n:o + 4 * n]
    a2e = wk[o + 4 * n:o + 5 * n]
    we = wk[o + 5 * n:o + 6 * n]
    xe = wk[o + 6 * n:o + 7 * n]  # X eta
    xd = wk[o + 7 * n:o + 8 * n]  # X etad
    xte = wk[o + 8 * n:o + 9 * n]  # X^T eta
    xtd = wk[o + 9 * n:o + 10 * n]  # X^T etad
    m0e = wk[o + 10 * n:o + 11 * n]
    m2e = wk[o + 11 * n:o + 12 * n]
    be = wk[o + 12 * n:o + 13 * n]
    p = 0
    for i in range(n):
        for j in range(i, n):
            ee[p] = eta[i] * eta[j]
            dd[p] = etad[i] * etad[j]
            p += 1
    p = 0
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            accw = 0.0
            for r in range(npair):
                acc += ga[p, r] * ee[r]
                accw += gw[p, r] * dd[r]
            A2[i, j] = acc
            A2[j, i] = acc
            W[i, j] = accw
            W[j, i] = accw
            p += 1
    # X = T eta, Xd = T etad (last index); the vectors and scalars of the module docstring
    exdd = 0.0  # eta^T Xd etad
    for i in range(n):
        for j in range(n):
            x = 0.0
            y = 0.0
            for k in range(n):
                x += t3[i, j, k] * eta[k]
                y += t3[i, j, k] * etad[k]
            xe[i] += x * eta[j]
            xd[i] += x * etad[j]
            xte[j] += x * eta[i]
            xtd[j] += x * etad[i]
            exdd += eta[i] * y * etad[j]
            se[i] += sm[i, j] * eta[j]
            sd[i] += sm[i, j] * etad[j]
            sae[i] += sa[i, j] * eta[j]
            mpe[i] += mpp[i, j] * eta[j]
            a2e[i] += A2[i, j] * eta[j]
            we[i] += W[i, j] * eta[j]
    see = 0.0
    sed = 0.0
    sdd = 0.0
    pe = 0.0
    pd = 0.0
    esae = 0.0
    dsae = 0.0
    empe = 0.0
    dmpe = 0.0
    ea2e = 0.0
    da2e = 0.0
    for i in range(n):
        see += eta[i] * se[i]
        sed += eta[i] * sd[i]
        sdd += etad[i] * sd[i]
        pe += sphi[i] * eta[i]
        pd += sphi[i] * etad[i]
        esae += eta[i] * sae[i]
        dsae += etad[i] * sae[i]
        empe += eta[i] * mpe[i]
        dmpe += etad[i] * mpe[i]
        ea2e += eta[i] * a2e[i]
        da2e += etad[i] * a2e[i]
    thd2 = thd * thd
    m12 = ma - 0.5 * see
    m02 = -pe
    m22 = ja - esae + 0.25 * ea2e + empe
    b0 = -2.0 * thd * pd - thd2 * m12 - sdd - mt * gx
    b1 = -2.0 * thd * sed - thd2 * pe - mt * gy
    b2 = (-2.0 * thd * (dsae - 0.5 * da2e) + 2.0 * thd * dmpe + exdd - gy * m12 + gx * pe)
    for i in range(n):
        m0e[i] = -se[i]
        m2e[i] = aphi[i] + xte[i] - 0.5 * xe[i]
        be[i] = (2.0 * thd * (xtd[i] - xd[i]) - thd2 * mpe[i] + thd2 * (sae[i] - 0.5 * a2e[i])
                 + we[i] + gx * se[i] - gy * sphi[i])
    return mt, m02, m12, m22, b0, b1, b2, m0e, m2e, A2, be


@njit(nogil=True, fastmath={"reassoc", "contract"})
def _terms(q, v, kc, pt, off, kp, M, b, pose, PJ, pbias):
    """Fill the planar beam's M and bias and the terms of its attached points.

    q, v: the body's coordinates are q[off:off + nv], v[off:off + nv] (assembly stacking);
    kc: the body's constants (:func:`pack_body`: point sums, or :func:`pack_invariants`: modal
    inertia invariants), pt: its points' tables (:func:`pack_points`).
    Outputs (written, not accumulated): M[off:off + nv, off:off + nv], b[off:off + nv];
    for point k: pose[kp + k] (x, y, angle), PJ[kp + k, :, off:off + nv] (3 rows x, y,
    angle), pbias[kp + k] (Jdot v). Other entries of PJ are not touched. Returns the body's
    potential energy -g . (sum_g m_g p_g) + eta^T K eta / 2 [J] (``FloatingBeam.
    potential_energy``).
    """
    n = int(kc[0])
    kind = int(kc[1])
    nv = 3 + n
    if kind == 0:
        P = int(kc[2])
        o = 3 + P * n * n + P * (2 + n)
    else:
        npair = n * (n + 1) // 2
        o = 2 + 3 + 2 * n + 3 * n * n + n * n * n + 2 * npair * npair
    Mc = kc[o:o + nv * nv].reshape((nv, nv))
    o += nv * nv
    KD = kc[o:o + 2 * n * n].reshape((2, n, n))
    o += 2 * n * n
    g = kc[o:o + 2]
    o += 2
    Madd = kc[o:o + nv * nv].reshape((nv, nv))
    o += nv * nv
    badd = kc[o:o + nv]
    has_add = kc[o + nv] != 0.0
    Pp = int(pt[0])
    Sp = pt[1:1 + Pp * n * n].reshape((Pp, n, n))
    tabp = pt[1 + Pp * n * n:1 + Pp * n * n + Pp * (1 + 2 * n)].reshape((Pp, 1 + 2 * n))
    th = q[off + 2]
    thd = v[off + 2]
    c = math.cos(th)
    s = math.sin(th)
    eta = q[off + 3:off + nv]
    etad = v[off + 3:off + nv]
    gx = c * g[0] + s * g[1]  # R^T g
    gy = -s * g[0] + c * g[1]
    if kind == 0:
        P = int(kc[2])
        S = kc[3:3 + P * n * n].reshape((P, n, n))
        tab = kc[3 + P * n * n:3 + P * n * n + P * (2 + n)].reshape((P, 2 + n))
        mt, m02, m12, m22, b0, b1, b2, m0e, m2e, mee, be = _point_sums(S, tab, eta, etad, thd,
                                                                       gx, gy)
    else:
        mt, m02, m12, m22, b0, b1, b2, m0e, m2e, mee, be = _invariant_sums(kc[2:], eta, etad,
                                                                           thd, gx, gy)
    # rotate the translational rows to world axes and write M (symmetric), b
    o = off
    M[o, o] = Mc[0, 0]
    M[o + 1, o + 1] = Mc[1, 1]
    M[o, o + 1] = Mc[0, 1]
    M[o + 1, o] = Mc[1, 0]
    x0 = m02 + Mc[0, 2]
    y0 = m12 + Mc[1, 2]
    M[o, o + 2] = c * x0 - s * y0
    M[o + 1, o + 2] = s * x0 + c * y0
    M[o + 2, o] = M[o, o + 2]
    M[o + 2, o + 1] = M[o + 1, o + 2]
    M[o + 2, o + 2] = m22 + Mc[2, 2]
    for i in range(n):
        x0 = m0e[i] + Mc[0, 3 + i]
        y0 = Mc[1, 3 + i]
        M[o, o + 3 + i] = c * x0 - s * y0
        M[o + 1, o + 3 + i] = s * x0 + c * y0
        M[o + 3 + i, o] = M[o, o + 3 + i]
        M[o + 3 + i, o + 1] = M[o + 1, o + 3 + i]
        M[o + 2, o + 3 + i] = m2e[i] + Mc[2, 3 + i]
        M[o + 3 + i, o + 2] = m2e[i] + Mc[3 + i, 2]
        for j in range(i + 1):
            M[o + 3 + i, o + 3 + j] = mee[i, j] + Mc[3 + i, 3 + j]
            M[o + 3 + j, o + 3 + i] = mee[i, j] + Mc[3 + j, 3 + i]
    b[o] = c * b0 - s * b1
    b[o + 1] = s * b0 + c * b1
    b[o + 2] = b2
    for i in range(n):
        acc = be[i]
        for j in range(n):
            acc += KD[0, i, j] * eta[j] + KD[1, i, j] * etad[j]
        b[o + 3 + i] = acc
    V = -(g[0] * (mt * q[o] + c * m12 + s * m02) + g[1] * (mt * q[o + 1] + s * m12 - c * m02))
    for i in range(n):
        for j in range(n):
            V += 0.5 * eta[i] * KD[0, i, j] * eta[j]
    if has_add:
        for i in range(nv):
            b[o + i] += badd[i]
            for j in range(nv):
                M[o + i, o + j] += Madd[i, j]
    _points(q, v, o, n, c, s, Sp, tabp, kp, pose, PJ, pbias, np.empty(n))
    return V


@njit(nogil=True, fastmath={"reassoc", "contract"})
def _points(q, v, o, n, c, s, Sp, tabp, kp, pose, PJ, pbias, Se):
    """The attached points of one beam whose coordinates start at q[o] (n modes): pose,
    Jacobian rows and Jdot v of point k into row kp + k (see :func:`_terms`); c, s = cos, sin
    of the beam angle; Se (n,) scratch."""
    eta = q[o + 3:o + 3 + n]
    etad = v[o + 3:o + 3 + n]
    thd = v[o + 2]
    thd2 = thd * thd
    for k in range(Sp.shape[0]):
        a = tabp[k, 0]
        see, sed, sdd, ry, rdy = _point_kinematics(Sp[k], tabp[k, 1:1 + n], eta, etad, Se)
        ang = 0.0
        for i in range(n):
            ang += tabp[k, 1 + n + i] * eta[i]
        rx = a - 0.5 * see
        rdx = -sed
        r = kp + k
        pose[r, 0] = q[o] + c * rx - s * ry
        pose[r, 1] = q[o + 1] + s * rx + c * ry
        pose[r, 2] = q[o + 2] + ang
        PJ[r, 0, o] = 1.0
        PJ[r, 0, o + 1] = 0.0
        PJ[r, 0, o + 2] = -c * ry - s * rx
        PJ[r, 1, o] = 0.0
        PJ[r, 1, o + 1] = 1.0
        PJ[r, 1, o + 2] = -s * ry + c * rx
        PJ[r, 2, o] = 0.0
        PJ[r, 2, o + 1] = 0.0
        PJ[r, 2, o + 2] = 1.0
        for i in range(n):
            ph = tabp[k, 1 + i]
            PJ[r, 0, o + 3 + i] = -c * Se[i] - s * ph
            PJ[r, 1, o + 3 + i] = -s * Se[i] + c * ph
            PJ[r, 2, o + 3 + i] = tabp[k, 1 + n + i]
        bx = -2.0 * thd * rdy - thd2 * rx - sdd
        by = 2.0 * thd * rdx - thd2 * ry
        pbias[r, 0] = c * bx - s * by
        pbias[r, 1] = s * bx + c * by
        pbias[r, 2] = 0.0


@njit(nogil=True)
def _beam_points(q, v, kc, pt, off, kp, pose, PJ, pbias):
    """Only the attached-point terms of one beam (:func:`_terms`' last part, same layout of
    kc / pt): the constraint rows without the mass-point sums."""
    n = int(kc[0])
    Pp = int(pt[0])
    Sp = pt[1:1 + Pp * n * n].reshape((Pp, n, n))
    tabp = pt[1 + Pp * n * n:1 + Pp * n * n + Pp * (1 + 2 * n)].reshape((Pp, 1 + 2 * n))
    th = q[off + 2]
    _points(q, v, off, n, math.cos(th), math.sin(th), Sp, tabp, kp, pose, PJ, pbias,
            np.empty(n))

@njit(nogil=True)
def beam_terms(q, v, kc, pt, off, kp, M, b, pose, PJ, pbias):
    """One body: :func:`_terms` (the standalone ``FloatingBeam`` calls)."""
    _terms(q, v, kc, pt, off, kp, M, b, pose, PJ, pbias)


@njit(nogil=True)
def beams_terms(q, v, kc, pt, tab, M, b, pose, PJ, pbias):
    """Several bodies of an assembly in one call: body j's constants start at kc[tab[j, 0]],
    its points' tables at pt[tab[j, 1]], its coordinates at tab[j, 2], its first point row at
    tab[j, 3] (everything else as :func:`_terms`)."""
    for j in range(tab.shape[0]):
        _terms(q, v, kc[tab[j, 0]:], pt[tab[j, 1]:], tab[j, 2], tab[j, 3], M, b, pose, PJ,
               pbias)

# --------------------------------------------------------------------------------------------
# planar assembly (flexdyn.assembly.planar, backend "numba"), next to the beam kernel it calls.
# numba's on-disk cache is keyed on the defining file, but flexdyn.jit stamps every entry
# with one hash over all the package's kernel sources: an edit to any of them invalidates all.
#
# Equations (``planar`` module docstring; Featherstone 2008 ch. 8): for attachment j between
# the stacked points i1 and i2 with ``rows`` r (3 weld, 2 pin)
#
#     phi_j = (pose_i1 - pose_i2)[:r] (angle row wrapped to (-pi, pi] after the offset),
#     A_j = (J_i1 - J_i2)[:r],   (Adot v)_j = (Jdot v_i1 - Jdot v_i2)[:r],
#
# with the point Jacobians J already in the stacked columns, and the KKT system
#
#     [M  -A^T] [a  ]   [tau - h                          ]
#     [A   0  ] [lam] = [-Adot v - 2 zeta w A v - w^2 phi ]
#
# solved by LAPACK dgesv (numba's np.linalg.solve, as numpy's). The numpy code of
# flexdyn.assembly.planar (backend "numpy") is the reference.
# --------------------------------------------------------------------------------------------

_TWO_PI = 2.0 * math.pi


@njit(nogil=True)
def _wrap(a):
    """IEEE remainder of a by 2 pi (``math.remainder``; fmod is exact, the shift by 2 pi of a
    value in (pi, 2 pi) is exact by Sterbenz's lemma). Ties (|a| = pi exactly) keep fmod's."""
    r = np.fmod(a, _TWO_PI)
    if r > 0.5 * _TWO_PI:
        r -= _TWO_PI
    elif r < -0.5 * _TWO_PI:
        r += _TWO_PI
    return r


@njit(nogil=True)
def constraint_terms(pose, PJ, pbias, att, offset, phi, A, ad):
    """phi (nc,), A (nc, nv), Adot v (nc,) written from the stacked point terms pose (Np, 3),
    PJ (Np, 3, nv), pbias (Np, 3); att (na, 3) int rows (point 1, point 2, rows), offset (na,)
    the weld angle offsets [rad]."""
    nv = A.shape[1]
    r = 0
    for j in range(att.shape[0]):
        i1 = att[j, 0]
        i2 = att[j, 1]
        nr = att[j, 2]
        for k in range(nr):
            d = pose[i1, k] - pose[i2, k]
            if k == 2:
                d = _wrap(d - offset[j])
            phi[r + k] = d
            ad[r + k] = pbias[i1, k] - pbias[i2, k]
            for c in range(nv):
                A[r + k, c] = PJ[i1, k, c] - PJ[i2, k, c]
        r += nr


@njit(nogil=True)
def _kkt(phi, A, ad, M, h, tau, v, w, z, K, rhs):
    """The KKT matrix K (n + nc, n + nc) and right-hand side filled in place (K's lower-right
    block must be zero) and solved; returns (a; lam)."""
    n = M.shape[0]
    nc = A.shape[0]
    for i in range(n):
        for j in range(n):
            K[i, j] = M[i, j]
        rhs[i] = tau[i] - h[i]
    for r in range(nc):
        acc = 0.0
        for j in range(n):
            K[r + n, j] = A[r, j]
            K[j, r + n] = -A[r, j]
            acc += A[r, j] * v[j]
        rhs[n + r] = -ad[r]
        if w != 0.0:
            rhs[n + r] -= 2.0 * z * w * acc + w * w * phi[r]
    return np.linalg.solve(K, rhs)


@njit(nogil=True)
def assembly_step(q, v, kc, pt, ftab, M, h, pose, PJ, pbias, att, offset, phi, A, ad, tau, w,
                  z, K, rhs, solve):
    """One compiled pass of the planar assembly after the other bodies filled their parts:
    the floating beams (:func:`_terms`, as :func:`beams_terms`: body j's constants
    at kc[ftab[j, 0]], point tables at pt[ftab[j, 1]], coordinates at ftab[j, 2], first point
    row ftab[j, 3]), :func:`constraint_terms`, and when ``solve`` the KKT solve (returns
    (a; lam); an empty array otherwise)."""
    for j in range(ftab.shape[0]):
        _terms(q, v, kc[ftab[j, 0]:], pt[ftab[j, 1]:], ftab[j, 2], ftab[j, 3], M, h, pose, PJ,
               pbias)
    constraint_terms(pose, PJ, pbias, att, offset, phi, A, ad)
    if solve:
        return _kkt(phi, A, ad, M, h, tau, v, w, z, K, rhs)
    return np.empty(0)


@njit(nogil=True)
def least_norm(A, b):
    """Least-squares / least-norm solution of A x = b (LAPACK ``dgelsd`` as numpy's
    ``lstsq(A, b, rcond=None)``: singular values below eps max(A.shape) sigma_max dropped)."""
    rcond = np.finfo(np.float64).eps * max(A.shape[0], A.shape[1])
    return np.linalg.lstsq(A, b, rcond)[0]


@njit(nogil=True)
def velocity_projection(M, A, v):
    """v - M^-1 A^T x with x the least-squares solution of (A M^-1 A^T) x = A v: the velocity
    projected onto A v = 0, least-norm in the mass metric (``planar.project``)."""
    MiAt = np.linalg.solve(M, np.ascontiguousarray(A.T))
    return v - MiAt @ least_norm(A @ MiAt, A @ v)


# --------------------------------------------------------------------------------------------
# planar serial/tree arms whose joints all turn about world z (flexdyn.rigid.arm.
# planar_chain_spec builds the constants from the Pinocchio model; the Pinocchio path
# flexdyn.rigid.arm.planar_terms is the reference, tests/test_kernels.py). With the world data at
# q = 0 (joint origins o_j^0, centres of mass c_i^0, frames f^0 and their angles, all in the
# x-y plane) and s_j = +-1 the sign of joint j's axis along world z, the rotation of body i is
# alpha_i = sum_{j in anc(i)} s_j q_j and
#
#     o_i = o_p + R(alpha_p) (o_i^0 - o_p^0),   p = parent(i),
#     point on body i:  x = o_i + R(alpha_i) (x^0 - o_i^0),   angle theta^0 + alpha_i,
#     J column j in anc(i):  s_j (-(x_y - o_jy), x_x - o_jx, 1),
#     Jdot v = sum_{j in anc(i)} s_j v_j E (xdot - odot_j),   E = [[0, -1], [1, 0]],
#
# and Kane's equations over the bodies (m_i, c_i, Izz_i about the COM):
#
#     M = sum_i m_i Jc_i^T Jc_i + Izz_i Jw_i^T Jw_i,   h = sum_i m_i Jc_i^T (Jdot_c v - g) + D v.
# --------------------------------------------------------------------------------------------
@njit(nogil=True)
def _chain_point(i, x0x, x0y, par, sgn, o0, al, ald, o, od, v, J):
    """World point (x, y), its velocity and classical acceleration bias for the point that sits
    at (x0x, x0y) at q = 0 on body i; its Jacobian rows (2, nv) written into J (zeroed
    here). Returns (x, y, xd, yd, ax, ay)."""
    nv = J.shape[1]
    for c in range(nv):
        J[0, c] = 0.0
        J[1, c] = 0.0
    c = math.cos(al[i])
    s = math.sin(al[i])
    dx = x0x - o0[i, 0]
    dy = x0y - o0[i, 1]
    rx = c * dx - s * dy
    ry = s * dx + c * dy
    x = o[i, 0] + rx
    y = o[i, 1] + ry
    xd = od[i, 0] - ald[i] * ry
    yd = od[i, 1] + ald[i] * rx
    ax = 0.0
    ay = 0.0
    j = i
    while j >= 0:
        J[0, j] = -sgn[j] * (y - o[j, 1])
        J[1, j] = sgn[j] * (x - o[j, 0])
        w = sgn[j] * v[j]
        ax -= w * (yd - od[j, 1])
        ay += w * (xd - od[j, 0])
        j = par[j]
    return x, y, xd, yd, ax, ay


@njit(nogil=True)
def chain_terms(q, v, par, sgn, o0, c0, m, izz, damp, fb, f0, grav, off, M, h, kp, pose, PJ,
                pbias):
    """One planar arm (section comment above) written into the stacked arrays: M and h at
    [off:off + nv], and for frame k (body fb[k], -1 = fixed to the base; f0[k] = (x, y, angle)
    at q = 0) pose[kp + k], PJ[kp + k, :, off:off + nv], pbias[kp + k]. par (nv,) parent body
    (-1: the base), parents before children; sgn (nv,) axis signs; o0 (nv, 2) joint origins,
    c0 (nv, 2) centres of mass at q = 0 [m]; m (nv,) [kg]; izz (nv,) [kg m^2] about the COM;
    damp (nv,) joint viscous damping [N m s/rad]; grav (2,) [m/s^2]. Returns the gravity
    potential sum_i -m_i g . c_i [J]."""
    nv = q.shape[0]
    al = np.empty(nv)
    ald = np.empty(nv)
    o = np.empty((nv, 2))
    od = np.empty((nv, 2))
    for i in range(nv):
        p = par[i]
        if p < 0:
            o[i, 0] = o0[i, 0]
            o[i, 1] = o0[i, 1]
            od[i, 0] = 0.0
            od[i, 1] = 0.0
            al[i] = sgn[i] * q[i]
            ald[i] = sgn[i] * v[i]
        else:
            c = math.cos(al[p])
            s = math.sin(al[p])
            dx = o0[i, 0] - o0[p, 0]
            dy = o0[i, 1] - o0[p, 1]
            rx = c * dx - s * dy
            ry = s * dx + c * dy
            o[i, 0] = o[p, 0] + rx
            o[i, 1] = o[p, 1] + ry
            od[i, 0] = od[p, 0] - ald[p] * ry
            od[i, 1] = od[p, 1] + ald[p] * rx
            al[i] = al[p] + sgn[i] * q[i]
            ald[i] = ald[p] + sgn[i] * v[i]
    for a in range(nv):
        h[off + a] = damp[a] * v[a]
        for b in range(nv):
            M[off + a, off + b] = 0.0
    J = np.zeros((2, nv))
    V = 0.0
    for i in range(nv):
        x, y, _, _, ax, ay = _chain_point(i, c0[i, 0], c0[i, 1], par, sgn, o0, al, ald, o, od,
                                          v, J)
        V -= m[i] * (grav[0] * x + grav[1] * y)
        fx = m[i] * (ax - grav[0])
        fy = m[i] * (ay - grav[1])
        j = i
        while j >= 0:
            h[off + j] += J[0, j] * fx + J[1, j] * fy
            k = i
            while k >= 0:
                M[off + j, off + k] += (m[i] * (J[0, j] * J[0, k] + J[1, j] * J[1, k])
                                        + izz[i] * sgn[j] * sgn[k])
                k = par[k]
            j = par[j]
    for k in range(fb.shape[0]):
        r = kp + k
        for c in range(nv):
            PJ[r, 0, off + c] = 0.0
            PJ[r, 1, off + c] = 0.0
            PJ[r, 2, off + c] = 0.0
        b = fb[k]
        if b < 0:
            pose[r, 0] = f0[k, 0]
            pose[r, 1] = f0[k, 1]
            pose[r, 2] = f0[k, 2]
            pbias[r, 0] = 0.0
            pbias[r, 1] = 0.0
            pbias[r, 2] = 0.0
            continue
        x, y, _, _, ax, ay = _chain_point(b, f0[k, 0], f0[k, 1], par, sgn, o0, al, ald, o, od,
                                          v, J)
        pose[r, 0] = x
        pose[r, 1] = y
        pose[r, 2] = f0[k, 2] + al[b]
        pbias[r, 0] = ax
        pbias[r, 1] = ay
        pbias[r, 2] = 0.0
        j = b
        while j >= 0:
            PJ[r, 0, off + j] = J[0, j]
            PJ[r, 1, off + j] = J[1, j]
            PJ[r, 2, off + j] = sgn[j]
            j = par[j]
    return V


# --------------------------------------------------------------------------------------------
# fused assembly evaluation and ETD2RK step (flexdyn.assembly.planar.AssemblySystem.etd2_step;
# the method is flexdyn.sim.exponential's, the projection flexdyn.assembly.planar.project's).
# For assemblies made only of planar arms (chain tables) and compiled beams, under an AFFINE
# input tau = tau_0 + G_v v (a held sampled command plus linear velocity feedback): one call
# per step instead of one Python round trip per stage. The Python paths are the references
# (tests/test_integrators_exponential.py).
# --------------------------------------------------------------------------------------------
@njit(nogil=True)
def _eval(q, v, ctab, cpar, csgn, co0, cc0, cm, cizz, cdamp, cfb, cf0, grav, kc, pt, ftab, M,
          h, pose, PJ, pbias, att, offset, phi, A, ad):
    """Every body's terms and the attachment terms at (q, v) into the stacked arrays; returns
    the potential energy [J]. Arm a: coordinates at ctab[a, 0] (ctab[a, 1] of them), points from
    row ctab[a, 2] (ctab[a, 3] frames), its joint / frame rows of the chain tables start at
    ctab[a, 4] / ctab[a, 5]. Beams as :func:`assembly_step`."""
    V = 0.0
    for a in range(ctab.shape[0]):
        o, nv, kp, nf, ja, fa = (ctab[a, 0], ctab[a, 1], ctab[a, 2], ctab[a, 3], ctab[a, 4],
                                 ctab[a, 5])
        V += chain_terms(q[o:o + nv], v[o:o + nv], cpar[ja:ja + nv], csgn[ja:ja + nv],
                         co0[ja:ja + nv], cc0[ja:ja + nv], cm[ja:ja + nv], cizz[ja:ja + nv],
                         cdamp[ja:ja + nv], cfb[fa:fa + nf], cf0[fa:fa + nf], grav, o, M, h, kp,
                         pose, PJ, pbias)
    for j in range(ftab.shape[0]):
        V += _terms(q, v, kc[ftab[j, 0]:], pt[ftab[j, 1]:], ftab[j, 2], ftab[j, 3], M, h, pose,
                    PJ, pbias)
    constraint_terms(pose, PJ, pbias, att, offset, phi, A, ad)
    return V


@njit(nogil=True)
def _eval_points(q, v, ctab, cpar, csgn, co0, cc0, cm, cizz, cdamp, cfb, cf0, grav, kc, pt,
                 ftab, M, h, pose, PJ, pbias, att, offset, phi, A, ad):
    """The attachment terms phi, A, Adot v at (q, v) without the beams' mass-point sums (the
    arms' blocks of M and h are refreshed too: they come with the chain pass)."""
    for a in range(ctab.shape[0]):
        o, nv, kp, nf, ja, fa = (ctab[a, 0], ctab[a, 1], ctab[a, 2], ctab[a, 3], ctab[a, 4],
                                 ctab[a, 5])
        chain_terms(q[o:o + nv], v[o:o + nv], cpar[ja:ja + nv], csgn[ja:ja + nv],
                    co0[ja:ja + nv], cc0[ja:ja + nv], cm[ja:ja + nv], cizz[ja:ja + nv],
                    cdamp[ja:ja + nv], cfb[fa:fa + nf], cf0[fa:fa + nf], grav, o, M, h, kp, pose,
                    PJ, pbias)
    for j in range(ftab.shape[0]):
        _beam_points(q, v, kc[ftab[j, 0]:], pt[ftab[j, 1]:], ftab[j, 2], ftab[j, 3], pose, PJ,
                     pbias)
    constraint_terms(pose, PJ, pbias, att, offset, phi, A, ad)


@njit(nogil=True)
def _min_norm_full_rank(A, b):
    """A^T (A A^T)^-1 b: the least-norm solution of A x = b for A (r, n) of full row rank (the
    attachments' Jacobian away from singular grasps), by a Cholesky solve of the r x r normal
    matrix; equal to :func:`least_norm` there."""
    G = A @ A.T
    y = np.linalg.solve(G, b)
    return A.T @ y


@njit(nogil=True)
def _affine_rhs(x, tau0, Gv, Dq, M, h, phi, A, ad, K, rhs, f, tau):
    """f = (v, a, (Gv v) . v, v^T Dq v) with tau = tau0 + Gv v written into ``tau``, from
    the terms already in M, h, A, ad (KKT solve :func:`_kkt`); returns the multipliers. The
    held part's work tau0 . dq is booked exactly by :func:`etd2_assembly_step` (as
    ``AssemblySystem.begin_step`` / ``project`` do)."""
    n = M.shape[0]
    v = x[n:2 * n]
    for i in range(n):
        acc = tau0[i]
        for j in range(n):
            acc += Gv[i, j] * v[j]
        tau[i] = acc
    sol = _kkt(phi, A, ad, M, h, tau, v, 0.0, 0.0, K, rhs)
    pin_ = 0.0
    pd = 0.0
    for i in range(n):
        f[i] = v[i]
        f[n + i] = sol[i]
        pin_ += (tau[i] - tau0[i]) * v[i]
        acc = 0.0
        for j in range(n):
            acc += Dq[i, j] * v[j]
        pd += v[i] * acc
    f[2 * n] = pin_
    f[2 * n + 1] = pd
    return sol[n:]


@njit(nogil=True)
def etd2_assembly_step(x, hs, tau0, Gv, Dq, L, E, P1, P2, idx, fresh, tol, max_iter, ctab,
                       cpar, csgn, co0, cc0, cm, cizz, cdamp, cfb, cf0, grav, kc, pt, ftab, M,
                       h, pose, PJ, pbias, att, offset, phi, A, ad, K, rhs, out_tau, out_lam):
    """One ETD2RK step of length hs from x = (q, v, W_in, W_diss) (flexdyn.sim.exponential),
    then the projection of (q, v) onto phi = 0, A v = 0 (flexdyn.assembly.planar.project:
    Gauss-Newton least-norm steps, at most max_iter, then the mass-metric velocity projection,
    both skipped when the residuals are below tol), then the outputs at the new state: tau and
    the multipliers into out_tau / out_lam. ``fresh``: the work arrays already hold the terms
    at x (the previous call's last evaluation). Returns (x1, kinetic energy, potential energy,
    max |phi| over the position rows, max |phi| over the angle rows)."""
    n = M.shape[0]
    m = x.shape[0]
    f = np.empty(m)
    if not fresh:
        _eval(x[:n], x[n:2 * n], ctab, cpar, csgn, co0, cc0, cm, cizz, cdamp, cfb, cf0, grav,
              kc, pt, ftab, M, h, pose, PJ, pbias, att, offset, phi, A, ad)
    _affine_rhs(x, tau0, Gv, Dq, M, h, phi, A, ad, K, rhs, f, out_tau)
    N1 = f - L @ x
    xa = x + hs * N1
    ex = E @ x[idx] + hs * (P1 @ N1[idx])
    for k in range(idx.shape[0]):
        xa[idx[k]] = ex[k]
    _eval(xa[:n], xa[n:2 * n], ctab, cpar, csgn, co0, cc0, cm, cizz, cdamp, cfb, cf0, grav, kc,
          pt, ftab, M, h, pose, PJ, pbias, att, offset, phi, A, ad)
    _affine_rhs(xa, tau0, Gv, Dq, M, h, phi, A, ad, K, rhs, f, out_tau)
    dN = f - L @ xa - N1
    x1 = xa + (0.5 * hs) * dN
    ex = xa[idx] + hs * (P2 @ dN[idx])
    for k in range(idx.shape[0]):
        x1[idx[k]] = ex[k]
    # projection (planar.project with full-rank solves in place of its least-squares steps;
    # the velocity step's mass metric is the second stage's M,
    # O(h |v|) away from the projected configuration: it only picks which of the admissible
    # corrections is taken, A v = 0 holds exactly with A at the projected q)
    Ms = M.copy()
    q = x1[:n].copy()
    v = x1[n:2 * n].copy()
    _eval_points(q, v, ctab, cpar, csgn, co0, cc0, cm, cizz, cdamp, cfb, cf0, grav, kc, pt,
                 ftab, M, h, pose, PJ, pbias, att, offset, phi, A, ad)
    scale = max(1.0, np.max(np.abs(v)))
    if np.max(np.abs(phi)) >= tol or np.max(np.abs(A @ v)) >= tol * scale:
        for _ in range(max_iter):
            if np.max(np.abs(phi)) < tol:
                break
            q -= _min_norm_full_rank(A, phi)
            _eval_points(q, v, ctab, cpar, csgn, co0, cc0, cm, cizz, cdamp, cfb, cf0, grav, kc,
                         pt, ftab, M, h, pose, PJ, pbias, att, offset, phi, A, ad)
        MiAt = np.linalg.solve(Ms, np.ascontiguousarray(A.T))
        v = v - MiAt @ np.linalg.solve(A @ MiAt, A @ v)
        for i in range(n):
            x1[i] = q[i]
            x1[n + i] = v[i]
    V = _eval(q, v, ctab, cpar, csgn, co0, cc0, cm, cizz, cdamp, cfb, cf0, grav, kc, pt, ftab, M,
              h, pose, PJ, pbias, att, offset, phi, A, ad)
    # the held input's work over the step, exactly (AssemblySystem.begin_step)
    wh = 0.0
    for i in range(n):
        wh += tau0[i] * (x1[i] - x[i])
    x1[2 * n] += wh
    # outputs at the new state (these terms also start the next step: ``fresh``)
    lam = _affine_rhs(x1, tau0, Gv, Dq, M, h, phi, A, ad, K, rhs, f, out_tau)
    for i in range(lam.shape[0]):
        out_lam[i] = lam[i]
    T = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += M[i, j] * v[j]
        T += 0.5 * v[i] * acc
    rm = 0.0
    ra = 0.0
    r = 0
    for j in range(att.shape[0]):
        for k in range(att[j, 2]):
            if k == 2:
                ra = max(ra, abs(phi[r + k]))
            else:
                rm = max(rm, abs(phi[r + k]))
        r += att[j, 2]
    return x1, T, V, rm, ra


# --------------------------------------------------------------------------------------------
# fused RK4 loop of the planar assembly (flexdyn.assembly.planar.AssemblySystem.fused_steps):
# many classical RK4 steps, each followed by the projection of flexdyn.assembly.planar.project,
# in one call, for assemblies of planar arms and compiled beams under an input held over the
# call (tau = tau_0 + G_v v). Arguments are packed in namedtuples of arrays (numba's cache
# keeps them); the work arrays are preallocated once per assembly. The KKT system is solved by
# Cholesky factors of the block-diagonal M and of the Schur complement A M^-1 A^T (the same
# solution as the LU solve of the full KKT matrix up to round-off; the LU solve is the fallback
# when either factor does not exist). The Python RK4 path (flexdyn.sim.integrators.rk4_step
# with AssemblySystem.rhs / project) is the reference (tests/test_planar_fused.py).
# --------------------------------------------------------------------------------------------
class ChainTables(NamedTuple):
    """The planar arms' constants stacked (``Assembly._chain_tables``; rows of ctab (na, 6):
    coordinate offset, nv, first point row, frames, first joint row, first frame row)."""

    ctab: np.ndarray
    par: np.ndarray
    sgn: np.ndarray
    o0: np.ndarray
    c0: np.ndarray
    m: np.ndarray
    izz: np.ndarray
    damp: np.ndarray
    fb: np.ndarray
    f0: np.ndarray
    grav: np.ndarray


class AssemblyTables(NamedTuple):
    """Beams and attachments of a planar assembly: kc, pt, ftab the beams' constants, point
    tables and rows (:func:`assembly_step`), att (na, 3) / offset (na,) the attachments
    (:func:`constraint_terms`), Dq (nv, nv) the stacked damping matrix or (0, 0) when there
    is none, blk (nv,) int the first coordinate of the body each coordinate belongs to (the
    blocks of M)."""

    kc: np.ndarray
    pt: np.ndarray
    ftab: np.ndarray
    att: np.ndarray
    offset: np.ndarray
    Dq: np.ndarray
    blk: np.ndarray


class PlanarWork(NamedTuple):
    """Preallocated work arrays: the assembly's stacked terms (M, h, pose, PJ, pbias, phi, A,
    ad, K, rhs as in :func:`assembly_step`), the outputs at the last state (tau (nv,), lam
    (nc,), out (4,) = kinetic energy [J], potential energy [J], max |phi| of the position rows
    [m], of the angle rows [rad]) and the factor scratch (L (nv, nv), Y (nv, nc), S (nc, nc),
    z (nv,), dense (nc,) zeros: the block starts of the dense Schur complement)."""

    M: np.ndarray
    h: np.ndarray
    pose: np.ndarray
    PJ: np.ndarray
    pbias: np.ndarray
    phi: np.ndarray
    A: np.ndarray
    ad: np.ndarray
    K: np.ndarray
    rhs: np.ndarray
    tau: np.ndarray
    lam: np.ndarray
    out: np.ndarray
    L: np.ndarray
    Y: np.ndarray
    S: np.ndarray
    z: np.ndarray
    dense: np.ndarray


@njit(nogil=True)
def _terms_at(q, v, c, b, w):
    """:func:`_eval` on packed arguments: every term at (q, v) into w; returns V [J]."""
    return _eval(q, v, c.ctab, c.par, c.sgn, c.o0, c.c0, c.m, c.izz, c.damp, c.fb, c.f0, c.grav,
                 b.kc, b.pt, b.ftab, w.M, w.h, w.pose, w.PJ, w.pbias, b.att, b.offset, w.phi,
                 w.A, w.ad)


@njit(nogil=True)
def _points_at(q, v, c, b, w):
    """:func:`_eval_points` on packed arguments."""
    _eval_points(q, v, c.ctab, c.par, c.sgn, c.o0, c.c0, c.m, c.izz, c.damp, c.fb, c.f0,
                 c.grav, b.kc, b.pt, b.ftab, w.M, w.h, w.pose, w.PJ, w.pbias, b.att, b.offset,
                 w.phi, w.A, w.ad)


@njit(nogil=True, fastmath={"contract"})
def _cholesky(A, n, blk, L):
    """Lower Cholesky factor of the symmetric A[:n, :n] into L for A block-diagonal with the
    block of row i starting at blk[i] (entries outside the blocks are neither read nor
    written); False when A is not positive definite."""
    for j in range(n):
        b0 = blk[j]
        d = A[j, j]
        for k in range(b0, j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, n):
            if blk[i] != b0:
                break
            acc = A[i, j]
            for k in range(b0, j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / d
    return True


@njit(nogil=True, fastmath={"contract"})
def _schur_solve(w, blk):
    """(a; lam) into w.rhs from M a - A^T lam = tau - h, A a = -Adot v (the KKT system of
    :func:`_kkt` without Baumgarte terms): with M = L L^T, Y = L^-1 A^T, z = L^-1 (tau - h),
    the multipliers solve (Y^T Y) lam = -Adot v - Y^T z and a = L^-T (z + Y lam). False when
    M or the Schur complement Y^T Y is not positive definite (w.rhs is then undefined)."""
    M, A, L, Y, S, z = w.M, w.A, w.L, w.Y, w.S, w.z
    n = M.shape[0]
    nc = A.shape[0]
    if not _cholesky(M, n, blk, L):
        return False
    for i in range(n):
        acc = w.tau[i] - w.h[i]
        for k in range(blk[i], i):
            acc -= L[i, k] * z[k]
        z[i] = acc / L[i, i]
    for r in range(nc):
        for i in range(n):
            acc = A[r, i]
            for k in range(blk[i], i):
                acc -= L[i, k] * Y[k, r]
            Y[i, r] = acc / L[i, i]
    rhs = w.rhs
    for r in range(nc):
        acc = -w.ad[r]
        for i in range(n):
            acc -= Y[i, r] * z[i]
        rhs[n + r] = acc
        for s in range(r + 1):
            acc = 0.0
            for i in range(n):
                acc += Y[i, r] * Y[i, s]
            S[r, s] = acc
            S[s, r] = acc
    Ls = w.K  # scratch for the factor of S
    if not _cholesky(S, nc, w.dense, Ls):
        return False
    for r in range(nc):
        acc = rhs[n + r]
        for k in range(r):
            acc -= Ls[r, k] * rhs[n + k]
        rhs[n + r] = acc / Ls[r, r]
    for r in range(nc - 1, -1, -1):
        acc = rhs[n + r]
        for k in range(r + 1, nc):
            acc -= Ls[k, r] * rhs[n + k]
        rhs[n + r] = acc / Ls[r, r]
    for i in range(n):
        acc = z[i]
        for r in range(nc):
            acc += Y[i, r] * rhs[n + r]
        rhs[i] = acc
    for i in range(n - 1, -1, -1):
        acc = rhs[i]
        for k in range(i + 1, n):
            if blk[k] != blk[i]:
                break
            acc -= L[k, i] * rhs[k]
        rhs[i] = acc / L[i, i]
    return True


@njit(nogil=True)
def _derivative(x, tau0, Gv, b, w, f):
    """f = (v, a, (tau - tau_0) . v, v^T Dq v) at x from the terms in w, tau = tau_0 + G_v v
    (G_v of shape (0, 0): no feedback) into w.tau and the multipliers into w.lam."""
    n = w.M.shape[0]
    v = x[n:2 * n]
    feedback = Gv.shape[0] > 0
    for i in range(n):
        acc = tau0[i]
        if feedback:
            for j in range(n):
                acc += Gv[i, j] * v[j]
        w.tau[i] = acc
    if not _schur_solve(w, b.blk):
        sol = _kkt(w.phi, w.A, w.ad, w.M, w.h, w.tau, v, 0.0, 0.0, w.K, w.rhs)
        for i in range(sol.shape[0]):
            w.rhs[i] = sol[i]
    sol = w.rhs
    damped = b.Dq.shape[0] > 0
    pin_ = 0.0
    pd = 0.0
    for i in range(n):
        f[i] = v[i]
        f[n + i] = sol[i]
        pin_ += (w.tau[i] - tau0[i]) * v[i]
        if damped:
            acc = 0.0
            for j in range(n):
                acc += b.Dq[i, j] * v[j]
            pd += v[i] * acc
    f[2 * n] = pin_
    f[2 * n + 1] = pd
    for r in range(w.lam.shape[0]):
        w.lam[r] = sol[n + r]


@njit(nogil=True)
def _project_in_place(x, c, b, w, tol, max_iter):
    """(q, v) of x projected in place as ``flexdyn.assembly.planar.project`` does (skipped when
    both residuals are below tol; Gauss-Newton least-norm steps on phi, at most max_iter, then
    the velocity onto A v = 0, least-norm in the mass metric, by the Schur-complement solve);
    the work arrays hold the terms at the result. Returns the potential energy there [J]."""
    n = w.M.shape[0]
    q = x[:n]
    v = x[n:2 * n]
    V = _terms_at(q, v, c, b, w)
    scale = max(1.0, np.max(np.abs(v)))
    if np.max(np.abs(w.phi)) < tol and np.max(np.abs(w.A @ v)) < tol * scale:
        return V
    for _ in range(max_iter):
        if np.max(np.abs(w.phi)) < tol:
            break
        dq = _min_norm_full_rank(w.A, w.phi)
        for i in range(n):
            q[i] -= dq[i]
        _points_at(q, v, c, b, w)
    # velocity: dv = M^-1 A^T (A M^-1 A^T)^-1 A v, the KKT solution with tau = h and
    # Adot v = -A v; A at the projected q, M from the evaluation before the position steps
    # (O(|dq|) away: it only picks which admissible correction is taken, A v = 0 holds)
    for i in range(n):
        w.tau[i] = w.h[i]
    for r in range(w.A.shape[0]):
        acc = 0.0
        for i in range(n):
            acc += w.A[r, i] * v[i]
        w.ad[r] = -acc
    if _schur_solve(w, b.blk):
        for i in range(n):
            v[i] -= w.rhs[i]
    else:
        MiAt = np.linalg.solve(w.M, np.ascontiguousarray(w.A.T))
        dv = MiAt @ np.linalg.solve(w.A @ MiAt, w.A @ v)
        for i in range(n):
            v[i] -= dv[i]
    return _terms_at(q, v, c, b, w)


@njit(nogil=True)
def rk4_assembly_steps(x, clock, k0, m, tau0, Gv, c, b, w):
    """m classical RK4 steps of the planar assembly from x = (q, v, W_in, W_diss), each
    followed by the projection (:func:`_project_in_place`) and the held input's work
    tau_0 . dq of the step; then the outputs at the new state into w.tau, w.lam and w.out.

    clock = (t0, h, t_end, tol, max_iter, project (0/1), fresh (0/1)): step j runs from
    t0 + (k0 + j) h with length min(h, t_end - t) [s]; ``fresh``: the work arrays already hold
    the terms at x. tau0 (nv,) and Gv ((nv, nv), or (0, 0) for none) give the input
    tau = tau_0 + G_v v over the call [N m, N]; c, b, w the packed tables
    (:class:`ChainTables`, :class:`AssemblyTables`, :class:`PlanarWork`). Returns the new
    state (a new array)."""
    n = w.M.shape[0]
    t0 = clock[0]
    hs = clock[1]
    t_end = clock[2]
    tol = clock[3]
    max_iter = int(clock[4])
    proj = clock[5] != 0.0
    fresh = clock[6] != 0.0
    nx = x.shape[0]
    x = x.copy()
    k1 = np.empty(nx)
    k2 = np.empty(nx)
    k3 = np.empty(nx)
    k4 = np.empty(nx)
    xs = np.empty(nx)
    V = 0.0
    if not fresh:
        V = _terms_at(x[:n], x[n:2 * n], c, b, w)
    for j in range(m):
        t = t0 + (k0 + j) * hs
        h = min(hs, t_end - t)
        _derivative(x, tau0, Gv, b, w, k1)
        for i in range(nx):
            xs[i] = x[i] + 0.5 * h * k1[i]
        _terms_at(xs[:n], xs[n:2 * n], c, b, w)
        _derivative(xs, tau0, Gv, b, w, k2)
        for i in range(nx):
            xs[i] = x[i] + 0.5 * h * k2[i]
        _terms_at(xs[:n], xs[n:2 * n], c, b, w)
        _derivative(xs, tau0, Gv, b, w, k3)
        for i in range(nx):
            xs[i] = x[i] + h * k3[i]
        _terms_at(xs[:n], xs[n:2 * n], c, b, w)
        _derivative(xs, tau0, Gv, b, w, k4)
        for i in range(nx):
            xs[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if proj:
            V = _project_in_place(xs, c, b, w, tol, max_iter)
        else:
            V = _terms_at(xs[:n], xs[n:2 * n], c, b, w)
        wh = 0.0
        for i in range(n):
            wh += tau0[i] * (xs[i] - x[i])
        xs[2 * n] += wh
        for i in range(nx):
            x[i] = xs[i]
    if m == 0 and fresh:
        V = _terms_at(x[:n], x[n:2 * n], c, b, w)
    _derivative(x, tau0, Gv, b, w, k1)
    v = x[n:2 * n]
    T = 0.0
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += w.M[i, j] * v[j]
        T += 0.5 * v[i] * acc
    rm = 0.0
    ra = 0.0
    r = 0
    for a in range(b.att.shape[0]):
        for k in range(b.att[a, 2]):
            if k == 2:
                ra = max(ra, abs(w.phi[r + k]))
            else:
                rm = max(rm, abs(w.phi[r + k]))
        r += b.att[a, 2]
    w.out[0] = T
    w.out[1] = V
    w.out[2] = rm
    w.out[3] = ra
    return x


@njit(nogil=True)
def modal_inertia_forces(Q, V, TAU, e0, e1, c, b, w, out):
    """For every sample k: the constrained accelerations a at (Q[k], V[k]) under TAU[k] (the
    KKT solve of :func:`rk4_assembly_steps`) and out[k] = M[e0:e1, e0:e1] a[e0:e1], the
    inertia forces of the coordinates e0..e1 - 1 through their own block of M. Q, V, TAU
    (N, nv), out (N, e1 - e0)."""
    n = w.M.shape[0]
    x = np.zeros(2 * n + 2)
    f = np.empty(2 * n + 2)
    Gv = np.zeros((0, 0))
    tau0 = np.empty(n)
    for k in range(Q.shape[0]):
        for i in range(n):
            x[i] = Q[k, i]
            x[n + i] = V[k, i]
            tau0[i] = TAU[k, i]
        _terms_at(x[:n], x[n:2 * n], c, b, w)
        _derivative(x, tau0, Gv, b, w, f)
        for i in range(e0, e1):
            acc = 0.0
            for j in range(e0, e1):
                acc += w.M[i, j] * f[n + j]
            out[k, i - e0] = acc
