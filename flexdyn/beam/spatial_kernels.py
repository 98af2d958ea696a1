"""Compiled (numba) kernel of the spatial floating-frame beam
(:class:`flexdyn.beam.floating.FloatingBeam3D`): mass matrix, bias forces and the pose,
Jacobian and Jdot v of attachment points, from the modal inertia invariants.

The equations are those of :mod:`flexdyn.beam.spatial_invariants` (mass-point sums in F axes
from the invariants; Shabana 2005 ch. 5) and of :mod:`flexdyn.beam.floating` (torsional
rotors, the tip body through the rpy map of the tip section, rotation of the translational
rows by R, K eta + D etad; point kinematics with the section rotation R_local = rpy(phi, -w',
v')). The numpy code there is the REFERENCE; this kernel is tested against it to
``KERNEL_EQUIV_REL`` (tests/test_spatial_invariants.py).

Constants are a :class:`Beam3DSpec` (a namedtuple of read-only arrays, the invariants nested as
a :class:`~flexdyn.beam.spatial_invariants.SpatialInvariants`), outputs a :class:`Beam3DWork`;
``evaluate(spec, work, q, v, what)`` with the bits :data:`MASS`, :data:`BIAS`, :data:`POINTS`
(pose and Jacobian), :data:`POINT_BIAS`. A new beam or basis compiles nothing (data, not
code). Quaternions are (x, y, z, w); rotations as Eigen's ``toRotationMatrix``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from flexdyn.beam.spatial_invariants import SpatialInvariants
from flexdyn.jit import njit

__all__ = ["Beam3DSpec", "Beam3DWork", "MASS", "BIAS", "POINTS", "POINT_BIAS", "ALL",
           "evaluate", "quaternion_rotation", "rpy_matrix", "rpy_jacobian",
           "rpy_jacobian_dot", "beam3d_work", "Beam3DScratch",
           "beam3d_scratch"]

MASS = 1
BIAS = 2
POINTS = 4
POINT_BIAS = 8
ALL = MASS | BIAS | POINTS | POINT_BIAS


class Beam3DSpec(NamedTuple):
    """Constants of one spatial beam and its attachment points (read-only float64 arrays).

    Attributes
    ----------
    inv : SpatialInvariants
        The mass points' invariants.
    C : (nv, nv)
        Constant mass-matrix part (the torsional rotors), F axes.
    K, D : (n, n)
        Modal stiffness and damping (D zero when the body has none).
    gravity : (3,)
        World gravity, m/s^2.
    rotor : (1 + n,)
        (sum rhoIp w_g [kg m], sum rhoIp w_g phi_t (n,)): the rotors' axial momentum row.
    tip_inertia : (3, 3)
        Rotary inertia of the tip body in its section axes, kg m^2 (zero: none).
    tip_psi : (3, n)
        Rows (phi_t, -w', v') at s = L.
    pa : (P,)
        Points' axial offsets s - s_origin, m.
    pS : (P, n, n)
        Points' foreshortening matrices, 1/m.
    pphi : (P, 2, n)
        Points' transverse shapes (phi_v, phi_w).
    ppsi : (P, 3, n)
        Points' section-rotation rows (phi_t, -w', v').
    """

    inv: SpatialInvariants
    C: np.ndarray
    K: np.ndarray
    D: np.ndarray
    gravity: np.ndarray
    rotor: np.ndarray
    tip_inertia: np.ndarray
    tip_psi: np.ndarray
    pa: np.ndarray
    pS: np.ndarray
    pphi: np.ndarray
    ppsi: np.ndarray


class Beam3DScratch(NamedTuple):
    """Work arrays of :func:`evaluate` (no allocation in the kernel; n modal coordinates).

    Attributes
    ----------
    t3nn : (2, 3, n, n)
    tnn : (4, n, n)
    tn : (4, n)
    t3n : (5, 3, n)
    t33n : (2, 3, 3, n)
    t3 : (16, 3)
    t33 : (10, 3, 3)
    """

    t3nn: np.ndarray
    tnn: np.ndarray
    tn: np.ndarray
    t3n: np.ndarray
    t33n: np.ndarray
    t3: np.ndarray
    t33: np.ndarray


def beam3d_scratch(n: int) -> Beam3DScratch:
    """Work arrays of :func:`evaluate` for a body of n modal coordinates."""
    return Beam3DScratch(t3nn=np.zeros((2, 3, n, n)), tnn=np.zeros((4, n, n)),
                         tn=np.zeros((4, n)), t3n=np.zeros((5, 3, n)),
                         t33n=np.zeros((2, 3, 3, n)), t3=np.zeros((16, 3)),
                         t33=np.zeros((10, 3, 3)))


class Beam3DWork(NamedTuple):
    """Outputs of :func:`evaluate` (overwritten by every call).

    Attributes
    ----------
    M : (nv, nv)
        Mass matrix (translational rows in world axes).
    b : (nv,)
        Bias: M a + b = Q.
    oMp : (P, 4, 4)
        World placements of the points (section rotation, position), m.
    J : (P, 6, nv)
        Point Jacobians, LOCAL_WORLD_ALIGNED, linear rows first.
    Jdv : (P, 6)
        Classical point accelerations at zero generalised acceleration.
    R : (3, 3)
        Frame rotation.
    scratch : Beam3DScratch
        Work arrays (:func:`beam3d_scratch`).
    """

    M: np.ndarray
    b: np.ndarray
    oMp: np.ndarray
    J: np.ndarray
    Jdv: np.ndarray
    R: np.ndarray
    scratch: Beam3DScratch


def beam3d_work(spec: Beam3DSpec) -> Beam3DWork:
    """Zeroed outputs for ``spec``."""
    n = spec.K.shape[0]
    nv = 6 + n
    P = spec.pa.shape[0]
    return Beam3DWork(M=np.zeros((nv, nv)), b=np.zeros(nv), oMp=np.zeros((P, 4, 4)),
                      J=np.zeros((P, 6, nv)), Jdv=np.zeros((P, 6)), R=np.zeros((3, 3)),
                      scratch=beam3d_scratch(n))


@njit(nogil=True)
def quaternion_rotation(x, y, z, w, R):
    """R (3, 3) of the quaternion (x, y, z, w) normalised (Eigen's toRotationMatrix)."""
    nrm = math.sqrt(x * x + y * y + z * z + w * w)
    x /= nrm
    y /= nrm
    z /= nrm
    w /= nrm
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    R[0, 0] = 1.0 - (tyy + tzz)
    R[0, 1] = txy - twz
    R[0, 2] = txz + twy
    R[1, 0] = txy + twz
    R[1, 1] = 1.0 - (txx + tzz)
    R[1, 2] = tyz - twx
    R[2, 0] = txz - twy
    R[2, 1] = tyz + twx
    R[2, 2] = 1.0 - (txx + tyy)


@njit(nogil=True)
def rpy_matrix(r, p, y, out):
    """Rz(y) Ry(p) Rx(r) into out (3, 3) (``pin.rpy.rpyToMatrix``)."""
    cr, sr = math.cos(r), math.sin(r)
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    out[0, 0] = cy * cp
    out[0, 1] = cy * sp * sr - sy * cr
    out[0, 2] = cy * sp * cr + sy * sr
    out[1, 0] = sy * cp
    out[1, 1] = sy * sp * sr + cy * cr
    out[1, 2] = sy * sp * cr - cy * sr
    out[2, 0] = -sp
    out[2, 1] = cp * sr
    out[2, 2] = cp * cr


@njit(nogil=True)
def rpy_jacobian(p, y, out):
    """World-frame rpy Jacobian (``computeRpyJacobian(rpy, WORLD)``): omega = E rpydot."""
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    out[0, 0] = cp * cy
    out[0, 1] = -sy
    out[0, 2] = 0.0
    out[1, 0] = cp * sy
    out[1, 1] = cy
    out[1, 2] = 0.0
    out[2, 0] = -sp
    out[2, 1] = 0.0
    out[2, 2] = 1.0


@njit(nogil=True)
def rpy_jacobian_dot(p, y, pd, yd, out):
    """Time derivative of :func:`rpy_jacobian` (``computeRpyJacobianTimeDerivative``)."""
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    out[0, 0] = -sp * cy * pd - cp * sy * yd
    out[0, 1] = -cy * yd
    out[0, 2] = 0.0
    out[1, 0] = -sp * sy * pd + cp * cy * yd
    out[1, 1] = -sy * yd
    out[1, 2] = 0.0
    out[2, 0] = -cp * pd
    out[2, 1] = 0.0
    out[2, 2] = 0.0


@njit(nogil=True)
def _cross(a, b, out):
    x = a[1] * b[2] - a[2] * b[1]
    y = a[2] * b[0] - a[0] * b[2]
    z = a[0] * b[1] - a[1] * b[0]
    out[0] = x
    out[1] = y
    out[2] = z


@njit(nogil=True)
def _mm(A, B):
    """A @ B by loops (small matrices: no BLAS call)."""
    out = np.zeros((A.shape[0], B.shape[1]))
    for i in range(A.shape[0]):
        for k in range(A.shape[1]):
            a = A[i, k]
            for j in range(B.shape[1]):
                out[i, j] += a * B[k, j]
    return out


@njit(nogil=True)
def _mtm(A, B):
    """A^T @ B by loops."""
    out = np.zeros((A.shape[1], B.shape[1]))
    for k in range(A.shape[0]):
        for i in range(A.shape[1]):
            a = A[k, i]
            for j in range(B.shape[1]):
                out[i, j] += a * B[k, j]
    return out


@njit(nogil=True)
def _mv(A, x):
    """A @ x by loops."""
    out = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * x[j]
        out[i] = acc
    return out


@njit(nogil=True)
def _mtv(A, x):
    """A^T @ x by loops."""
    out = np.zeros(A.shape[1])
    for j in range(A.shape[0]):
        xj = x[j]
        for i in range(A.shape[1]):
            out[i] += A[j, i] * xj
    return out


@njit(nogil=True)
def _frame_sums(iv, eta, etad, w, gF, M, b, with_bias, sc):
    """The invariant sums of :func:`flexdyn.beam.spatial_invariants.frame_sums` into M (and b
    when ``with_bias``), F axes; ``sc`` the :class:`Beam3DScratch` work arrays."""
    n = eta.shape[0]
    mass = iv.scalars[0]
    m_a = iv.scalars[1]
    J_a = iv.scalars[2]
    P = iv.modal_mass
    T = iv.fs_modal
    Q = iv.fs_fs
    Sm = iv.fs_mass
    Sa = iv.fs_axial
    sc.t3nn.fill(0.0)
    sc.tnn.fill(0.0)
    sc.tn.fill(0.0)
    sc.t3n.fill(0.0)
    sc.t33n.fill(0.0)
    TS = sc.t3nn[0]
    TSd = sc.t3nn[1]
    for k in range(1, 3):
        for i in range(n):
            for j in range(n):
                s = 0.0
                sd = 0.0
                for ll in range(n):
                    t = T[k, i, j, ll]
                    s += t * eta[ll]
                    sd += t * etad[ll]
                TS[k, i, j] = s
                TSd[k, i, j] = sd
    # A2_ij = Q_ikjl eta_k eta_l = sum m (S eta)_i (S eta)_j: symmetric, upper triangle from
    # the outer product E2 = eta eta^T
    A2 = sc.tnn[0]
    E2 = sc.tnn[2]
    for k in range(n):
        for ll in range(n):
            E2[k, ll] = eta[k] * eta[ll]
    for i in range(n):
        for j in range(i, n):
            a2 = 0.0
            for k in range(n):
                for ll in range(n):
                    a2 += Q[i, k, j, ll] * E2[k, ll]
            A2[i, j] = a2
            A2[j, i] = a2
    se = sc.tn[0]
    sae = sc.tn[1]
    a2e = sc.tn[2]
    for i in range(n):
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        for j in range(n):
            s1 += Sm[i, j] * eta[j]
            s2 += Sa[i, j] * eta[j]
            s3 += A2[i, j] * eta[j]
        se[i] = s1
        sae[i] = s2
        a2e[i] = s3
    U = sc.t3n[0]
    X = sc.t3n[1]
    for k in range(1, 3):
        for i in range(n):
            su = 0.0
            sx = 0.0
            for j in range(n):
                su += TS[k, i, j] * eta[j]
                sx += eta[j] * TS[k, j, i]
            U[k, i] = su
            X[k, i] = sx
    c = sc.t3[0]
    d = sc.t3[1]
    ese = 0.0
    esae = 0.0
    ea2e = 0.0
    for i in range(n):
        ese += eta[i] * se[i]
        esae += eta[i] * sae[i]
        ea2e += eta[i] * a2e[i]
    for k in range(3):
        s1 = 0.0
        s2 = 0.0
        for i in range(n):
            s1 += iv.modal_moment[k, i] * eta[i]
            s2 += iv.axial_modal[k, i] * eta[i] - 0.5 * U[k, i] * eta[i]
        c[k] = s1
        d[k] = s2
    c[0] += m_a - 0.5 * ese
    G = sc.t33[0]
    for k in range(3):
        for ll in range(3):
            s = 0.0
            for i in range(n):
                ei = eta[i]
                for j in range(n):
                    s += P[k, ll, i, j] * ei * eta[j]
            G[k, ll] = s
    for k in range(3):
        G[k, 0] += d[k]
        G[0, k] += d[k]
    G[0, 0] += J_a - esae + 0.25 * ea2e
    tr = G[0, 0] + G[1, 1] + G[2, 2]
    In = sc.t33[1]
    for k in range(3):
        for ll in range(3):
            In[k, ll] = -G[k, ll]
        In[k, k] += tr
    Bs = sc.t3n[2]
    for k in range(3):
        for j in range(n):
            Bs[k, j] = iv.modal_moment[k, j]
    for j in range(n):
        Bs[0, j] -= se[j]
    N = sc.t33n[0]
    for q in range(3):
        for s in range(3):
            for j in range(n):
                acc = 0.0
                for i in range(n):
                    acc += P[q, s, i, j] * eta[i]
                N[q, s, j] = acc
    for q in range(3):
        for j in range(n):
            N[q, 0, j] -= X[q, j]
    for s in range(3):
        for j in range(n):
            N[0, s, j] += iv.axial_modal[s, j] - 0.5 * U[s, j]
    for j in range(n):
        N[0, 0, j] += -sae[j] + 0.5 * a2e[j]
    # M in F axes
    for k in range(3):
        M[k, k] = mass
    M[0, 4] = c[2]
    M[0, 5] = -c[1]
    M[1, 3] = -c[2]
    M[1, 5] = c[0]
    M[2, 3] = c[1]
    M[2, 4] = -c[0]
    for k in range(3):
        for ll in range(3):
            M[3 + ll, k] = M[k, 3 + ll]
            M[3 + k, 3 + ll] = In[k, ll]
    for j in range(n):
        nx0 = N[1, 2, j] - N[2, 1, j]
        nx1 = N[2, 0, j] - N[0, 2, j]
        nx2 = N[0, 1, j] - N[1, 0, j]
        for k in range(3):
            M[k, 6 + j] = Bs[k, j]
            M[6 + j, k] = Bs[k, j]
        M[3, 6 + j] = nx0
        M[4, 6 + j] = nx1
        M[5, 6 + j] = nx2
        M[6 + j, 3] = nx0
        M[6 + j, 4] = nx1
        M[6 + j, 5] = nx2
        for i in range(n):
            M[6 + i, 6 + j] = P[1, 1, i, j] + P[2, 2, i, j] + A2[i, j]
    if not with_bias:
        return
    # W_ij = Q_ijkl etad_k etad_l (symmetric in i, j: the S_g are), from D2 = etad etad^T
    Wq = sc.tnn[1]
    D2 = sc.tnn[3]
    for k in range(n):
        for ll in range(n):
            D2[k, ll] = etad[k] * etad[ll]
    for i in range(n):
        for j in range(i, n):
            wq = 0.0
            for k in range(n):
                for ll in range(n):
                    wq += Q[i, j, k, ll] * D2[k, ll]
            Wq[i, j] = wq
            Wq[j, i] = wq
    cd = sc.t3[2]
    for k in range(3):
        s = 0.0
        for j in range(n):
            s += Bs[k, j] * etad[j]
        cd[k] = s
    sdm = 0.0
    for i in range(n):
        for j in range(n):
            sdm += etad[i] * Sm[i, j] * etad[j]
    tmp = sc.t3[3]
    tmp2 = sc.t3[4]
    _cross(w, c, tmp)
    for k in range(3):
        tmp[k] += 2.0 * cd[k]
    _cross(w, tmp, tmp2)
    for k in range(3):
        b[k] = tmp2[k] - mass * gF[k]
    b[0] -= sdm
    Nd = sc.t33[2]
    for q in range(3):
        for s in range(3):
            acc = 0.0
            for j in range(n):
                acc += N[q, s, j] * etad[j]
            Nd[q, s] = acc
    sy = sc.t3[5]
    sy[0] = 0.0
    for k in range(1, 3):
        acc = 0.0
        for i in range(n):
            inner = 0.0
            for j in range(n):
                inner += TSd[k, i, j] * etad[j]
            acc += eta[i] * inner
        sy[k] = acc
    Iw = sc.t3[6]
    for k in range(3):
        Iw[k] = In[k, 0] * w[0] + In[k, 1] * w[1] + In[k, 2] * w[2]
    _cross(w, Iw, tmp)
    trNd = Nd[0, 0] + Nd[1, 1] + Nd[2, 2]
    _cross(c, gF, tmp2)
    for k in range(3):
        b[3 + k] = (tmp[k] + 2.0 * (w[k] * trNd - (Nd[0, k] * w[0] + Nd[1, k] * w[1]
                                                    + Nd[2, k] * w[2])) - tmp2[k])
    b[4] -= sy[2]  # - sy x e_x = -(0, sy_z, -sy_y)
    b[5] += sy[1]
    Wx = sc.t33[3]
    Wx[:, :] = 0.0
    Wx[0, 1] = -w[2]
    Wx[0, 2] = w[1]
    Wx[1, 0] = w[2]
    Wx[1, 2] = -w[0]
    Wx[2, 0] = -w[1]
    Wx[2, 1] = w[0]
    W2 = sc.t33[4]
    for i in range(3):
        for j in range(3):
            W2[i, j] = Wx[i, 0] * Wx[0, j] + Wx[i, 1] * Wx[1, j] + Wx[i, 2] * Wx[2, j]
    Bd = sc.t33n[1]
    for s in range(3):
        for t in range(3):
            for j in range(n):
                acc = 0.0
                for i in range(n):
                    acc += P[s, t, j, i] * etad[i]
                Bd[s, t, j] = acc
    for t in range(1, 3):
        for j in range(n):
            a1 = 0.0
            a2 = 0.0
            for i in range(n):
                a1 += etad[i] * TS[t, i, j]
                a2 += TS[t, j, i] * etad[i]
            Bd[0, t, j] -= a1
            Bd[t, 0, j] -= a2
    for j in range(n):
        acc = 0.0
        for i in range(n):
            acc += A2[j, i] * etad[i]
        Bd[0, 0, j] += acc
    for j in range(n):
        acc = 0.0
        for s in range(3):
            for q in range(3):
                acc += W2[s, q] * N[q, s, j] + 2.0 * Wx[s, q] * Bd[s, q, j]
        wq = 0.0
        for i in range(n):
            wq += Wq[j, i] * eta[i]
        b[6 + j] = acc + wq - (Bs[0, j] * gF[0] + Bs[1, j] * gF[1] + Bs[2, j] * gF[2])


@njit(nogil=True)
def _tip_terms(spec, eta, etad, w, M, b, with_mass, with_bias):
    """The tip body's rotary terms (F axes) added to M and b."""
    n = eta.shape[0]
    psi = spec.tip_psi
    th = _mv(psi, eta)
    thd = _mv(psi, etad)
    Rl = np.zeros((3, 3))
    rpy_matrix(th[0], th[1], th[2], Rl)
    E = np.zeros((3, 3))
    rpy_jacobian(th[1], th[2], E)
    IF = _mm(_mm(Rl, spec.tip_inertia), Rl.T)
    EP = _mm(E, psi)
    IEP = _mm(IF, EP)
    if with_mass:
        for k in range(3):
            for ll in range(3):
                M[3 + k, 3 + ll] += IF[k, ll]
            for j in range(n):
                M[3 + k, 6 + j] += IEP[k, j]
                M[6 + j, 3 + k] += IEP[k, j]
        EPtIEP = _mtm(EP, IEP)
        for i in range(n):
            for j in range(n):
                M[6 + i, 6 + j] += EPtIEP[i, j]
    if with_bias:
        Ed = np.zeros((3, 3))
        rpy_jacobian_dot(th[1], th[2], thd[1], thd[2], Ed)
        Wrel = _mv(E, thd)
        Wf = w + Wrel
        cang = np.zeros(3)
        _cross(w, Wrel, cang)
        cang += _mv(Ed, thd)
        IW = _mv(IF, Wf)
        gyro = np.zeros(3)
        _cross(Wf, IW, gyro)
        f = _mv(IF, cang) + gyro
        for k in range(3):
            b[3 + k] += f[k]
        ef = _mtv(EP, f)
        for j in range(n):
            b[6 + j] += ef[j]


@njit(nogil=True)
def _points(spec, work, q, v, R, with_bias):
    """Pose, Jacobian (and Jdot v) of every point of the spec."""
    n = spec.K.shape[0]
    eta = q[7:]
    etad = v[6:]
    w = v[3:6]
    sc = work.scratch
    Rl = sc.t33[5]
    E = sc.t33[6]
    Ed = sc.t33[7]
    Rw = sc.t33[8]
    Se = sc.tn[3]
    r = sc.t3[7]
    rd = sc.t3[8]
    tmp = sc.t3[9]
    tmp2 = sc.t3[10]
    th = sc.t3[11]
    thd = sc.t3[12]
    pr = sc.t3[13]
    Wrel = sc.t3[14]
    EP = sc.t3n[3]
    REP = sc.t3n[4]
    for k in range(spec.pa.shape[0]):
        S = spec.pS[k]
        ese = 0.0
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += S[i, j] * eta[j]
            Se[i] = acc
            ese += acc * eta[i]
        r[0] = spec.pa[k] - 0.5 * ese
        r[1] = 0.0
        r[2] = 0.0
        th[0] = 0.0
        th[1] = 0.0
        th[2] = 0.0
        for i in range(n):
            r[1] += spec.pphi[k, 0, i] * eta[i]
            r[2] += spec.pphi[k, 1, i] * eta[i]
            for a in range(3):
                th[a] += spec.ppsi[k, a, i] * eta[i]
        rpy_matrix(th[0], th[1], th[2], Rl)
        rpy_jacobian(th[1], th[2], E)
        oM = work.oMp[k]
        for a in range(3):
            pr[a] = R[a, 0] * r[0] + R[a, 1] * r[1] + R[a, 2] * r[2]
            for c in range(3):
                Rw[a, c] = R[a, 0] * Rl[0, c] + R[a, 1] * Rl[1, c] + R[a, 2] * Rl[2, c]
        for a in range(3):
            for c in range(3):
                oM[a, c] = Rw[a, c]
            oM[a, 3] = q[a] + pr[a]
            oM[3, a] = 0.0
        oM[3, 3] = 1.0
        J = work.J[k]
        J[:, :] = 0.0
        # linear rows: [I, -R [r]x, R (-(S eta), phi_v, phi_w)]
        for a in range(3):
            J[a, a] = 1.0
            # columns of [r]x: (0, r2, -r1), (-r2, 0, r0), (r1, -r0, 0)
            J[a, 3] = -(R[a, 1] * r[2] - R[a, 2] * r[1])
            J[a, 4] = -(R[a, 2] * r[0] - R[a, 0] * r[2])
            J[a, 5] = -(R[a, 0] * r[1] - R[a, 1] * r[0])
            for j in range(n):
                J[a, 6 + j] = (-R[a, 0] * Se[j] + R[a, 1] * spec.pphi[k, 0, j]
                               + R[a, 2] * spec.pphi[k, 1, j])
            for c in range(3):
                J[3 + a, 3 + c] = R[a, c]
        ps = spec.ppsi[k]
        for a in range(3):
            for j in range(n):
                EP[a, j] = E[a, 0] * ps[0, j] + E[a, 1] * ps[1, j] + E[a, 2] * ps[2, j]
        for a in range(3):
            for j in range(n):
                REP[a, j] = R[a, 0] * EP[0, j] + R[a, 1] * EP[1, j] + R[a, 2] * EP[2, j]
                J[3 + a, 6 + j] = REP[a, j]
        if with_bias:
            sds = 0.0
            rd[0] = 0.0
            rd[1] = 0.0
            rd[2] = 0.0
            thd[0] = 0.0
            thd[1] = 0.0
            thd[2] = 0.0
            for i in range(n):
                rd[0] -= Se[i] * etad[i]
                rd[1] += spec.pphi[k, 0, i] * etad[i]
                rd[2] += spec.pphi[k, 1, i] * etad[i]
                for a in range(3):
                    thd[a] += spec.ppsi[k, a, i] * etad[i]
                acc = 0.0
                for j in range(n):
                    acc += S[i, j] * etad[j]
                sds += etad[i] * acc
            _cross(w, r, tmp)
            for a in range(3):
                tmp[a] += 2.0 * rd[a]
            _cross(w, tmp, tmp2)
            tmp2[0] -= sds
            for a in range(3):
                work.Jdv[k, a] = R[a, 0] * tmp2[0] + R[a, 1] * tmp2[1] + R[a, 2] * tmp2[2]
            rpy_jacobian_dot(th[1], th[2], thd[1], thd[2], Ed)
            for a in range(3):
                Wrel[a] = E[a, 0] * thd[0] + E[a, 1] * thd[1] + E[a, 2] * thd[2]
            _cross(w, Wrel, tmp)
            for a in range(3):
                tmp[a] += Ed[a, 0] * thd[0] + Ed[a, 1] * thd[1] + Ed[a, 2] * thd[2]
            for a in range(3):
                work.Jdv[k, 3 + a] = R[a, 0] * tmp[0] + R[a, 1] * tmp[1] + R[a, 2] * tmp[2]


@njit(nogil=True)
def evaluate(spec, work, q, v, what):
    """Fill ``work`` for the configuration q (7 + n,) (p world, quaternion xyzw, eta) and the
    velocity v (6 + n,) (pdot world, omega local, etad): M and b (bits MASS, BIAS), the points'
    poses and Jacobians (POINTS) and their Jdot v (POINT_BIAS). The frame rotation always."""
    n = spec.K.shape[0]
    R = work.R
    quaternion_rotation(q[3], q[4], q[5], q[6], R)
    eta = q[7:]
    etad = v[6:]
    w = v[3:6]
    with_mass = (what & MASS) != 0
    with_bias = (what & BIAS) != 0
    if with_mass or with_bias:
        M = work.M
        b = work.b
        M[:, :] = 0.0
        gF = work.scratch.t3[15]
        for a in range(3):
            gF[a] = (R[0, a] * spec.gravity[0] + R[1, a] * spec.gravity[1]
                     + R[2, a] * spec.gravity[2])
        _frame_sums(spec.inv, eta, etad, w, gF, M, b, with_bias, work.scratch)
        nv = 6 + n
        for i in range(nv):
            for j in range(nv):
                M[i, j] += spec.C[i, j]
        if with_bias:
            hx = spec.rotor[0] * w[0]
            for j in range(n):
                hx += spec.rotor[1 + j] * etad[j]
            b[4] += w[2] * hx
            b[5] -= w[1] * hx
        has_tip = False
        for a in range(3):
            for c in range(3):
                if spec.tip_inertia[a, c] != 0.0:
                    has_tip = True
        if has_tip:
            _tip_terms(spec, eta, etad, w, M, b, True, with_bias)
        # translational rows to world axes: M[0:3, 3:] = R M[0:3, 3:], b[0:3] = R b[0:3]
        col = work.scratch.t33[9][0]
        for j in range(3, nv):
            for a in range(3):
                col[a] = R[a, 0] * M[0, j] + R[a, 1] * M[1, j] + R[a, 2] * M[2, j]
            for a in range(3):
                M[a, j] = col[a]
                M[j, a] = col[a]
        # exactly symmetric (the tip body's R I R^T and E^T I E products are so to round-off)
        for i in range(3, nv):
            for j in range(i + 1, nv):
                m = 0.5 * (M[i, j] + M[j, i])
                M[i, j] = m
                M[j, i] = m
        if with_bias:
            for a in range(3):
                col[a] = R[a, 0] * b[0] + R[a, 1] * b[1] + R[a, 2] * b[2]
            for a in range(3):
                b[a] = col[a]
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += spec.K[i, j] * eta[j] + spec.D[i, j] * etad[j]
                b[6 + i] += acc
    if (what & (POINTS | POINT_BIAS)) != 0:
        _points(spec, work, q, v, R, (what & POINT_BIAS) != 0)
