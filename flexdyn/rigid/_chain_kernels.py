"""Compiled rigid-body algorithms for any serial (tree) chain of 1-DOF joints.

The public kernel :func:`evaluate` takes the packed constants ``spec``
(:class:`flexdyn.rigid.chain.ChainSpec`), the work arrays ``work``
(:class:`flexdyn.rigid.chain.ChainWork`), the state (q, qd) and a bit mask of the outputs
wanted, and writes its results into ``work``. Both are namedtuples of arrays, so one compiled
version serves every chain (the array shapes are data, not types) and numba's on-disk cache
keeps working.

Formulation (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 2, 5 and 6), every
spatial quantity in WORLD coordinates, taken at the world origin, LINEAR part first:

* motion vector ``(v_O, omega)`` (v_O the velocity of the body point at the world origin),
  force vector ``(f, n_O)`` (n_O the moment about the world origin);
* joint motion subspace: revolute ``S = (p x u, u)`` (u the world axis through the joint
  origin p), prismatic ``S = (u, 0)``; S is fixed in the joint's body, so
  ``dS/dt = V x S`` (motion cross product ``(v, w) x (a, b) = (w x a + v x b, w x b)``);
* spatial inertia of a body, or of a composite of bodies, as ``(m, h, I_O)`` (mass, first
  moment ``h = m c`` with c the world centre of mass, rotational inertia about the world
  origin ``I_O = I_c + m (|c|^2 1 - c c^T)``): ``I (v, w) = (m v + w x h, h x v + I_O w)``;
  composite inertias are plain sums of these ten numbers;
* force cross product ``(v, w) x* (f, n) = (w x f, w x n + v x f)``.

Algorithms: forward kinematics (joint and frame placements), spatial velocities and the
velocity-product accelerations ``A_i = A_parent + (V_i x S_i) qd_i``; CRBA for M (Featherstone
sec. 6.2), gravity torque ``g_i = S_i . I^c_i (-g, 0)`` from the same composite inertias; RNEA
with zero joint acceleration for ``nle = C(q, qd) qd + g(q) + D qd`` (sec. 5.3, gravity as a
base acceleration -g); the LOCAL_WORLD_ALIGNED frame Jacobian (velocity of the frame origin
and angular velocity, world axes) and the classical frame acceleration at zero joint
acceleration ``Jdot qd = a_O + alpha x p + omega x v_p`` (sec. 2.11); kinetic energy
``T = 1/2 sum V_i . I_i V_i + 1/2 sum armature qd^2`` and potential energy
``U = -sum m_i g . c_i``.

Joint types (``spec.joints[:, 1]``): 0 revolute (angle ``q[iq]``), 1 prismatic (displacement
``q[iq]``), 2 continuous (``(cos, sin) = (q[iq], q[iq + 1])``, used as given, as Pinocchio
does). A joint's placement at q = 0 is ``spec.placement`` (parent joint frame -> joint
frame); the joint motion follows it: ``liMi(q) = placement * (R(u, angle), u * d)``.

Compiled with :func:`flexdyn.jit.njit` (its cache is invalidated by an edit of any kernel
file). The references they are tested against are Pinocchio's algorithms
(tests/test_chain_kernels.py).
"""

from __future__ import annotations

import math

import numpy as np

from flexdyn.jit import njit

# rows of work.body[i]: joint motion subspace, spatial velocity, bias acceleration, force
_S = 0
_V = 1
_A = 2
_F = 3


@njit(nogil=True)
def _fk(jt, axis, P, fp, FP, q, oMi, oMf, body):
    """Joint placements oMi, frame placements oMf and the world motion subspaces S (P, FP:
    the joint and frame placements of the spec)."""
    nj = jt.shape[0]
    for i in range(nj):
        par = jt[i, 0]
        typ = jt[i, 1]
        iq = jt[i, 2]
        ux = axis[i, 0]
        uy = axis[i, 1]
        uz = axis[i, 2]
        # joint motion (rotation RJ about u, translation tJ along u)
        if typ == 1:
            d = q[iq]
            t0 = ux * d
            t1 = uy * d
            t2 = uz * d
            # liMi = P * (1, t): rotation of P, translation P.p + P.R t
            l00, l01, l02 = P[i, 0, 0], P[i, 0, 1], P[i, 0, 2]
            l10, l11, l12 = P[i, 1, 0], P[i, 1, 1], P[i, 1, 2]
            l20, l21, l22 = P[i, 2, 0], P[i, 2, 1], P[i, 2, 2]
            lp0 = P[i, 0, 3] + P[i, 0, 0] * t0 + P[i, 0, 1] * t1 + P[i, 0, 2] * t2
            lp1 = P[i, 1, 3] + P[i, 1, 0] * t0 + P[i, 1, 1] * t1 + P[i, 1, 2] * t2
            lp2 = P[i, 2, 3] + P[i, 2, 0] * t0 + P[i, 2, 1] * t1 + P[i, 2, 2] * t2
        else:
            if typ == 0:
                c = math.cos(q[iq])
                s = math.sin(q[iq])
            else:
                c = q[iq]
                s = q[iq + 1]
            k = 1.0 - c
            r00 = c + k * ux * ux
            r01 = k * ux * uy - s * uz
            r02 = k * ux * uz + s * uy
            r10 = k * uy * ux + s * uz
            r11 = c + k * uy * uy
            r12 = k * uy * uz - s * ux
            r20 = k * uz * ux - s * uy
            r21 = k * uz * uy + s * ux
            r22 = c + k * uz * uz
            l00 = P[i, 0, 0] * r00 + P[i, 0, 1] * r10 + P[i, 0, 2] * r20
            l01 = P[i, 0, 0] * r01 + P[i, 0, 1] * r11 + P[i, 0, 2] * r21
            l02 = P[i, 0, 0] * r02 + P[i, 0, 1] * r12 + P[i, 0, 2] * r22
            l10 = P[i, 1, 0] * r00 + P[i, 1, 1] * r10 + P[i, 1, 2] * r20
            l11 = P[i, 1, 0] * r01 + P[i, 1, 1] * r11 + P[i, 1, 2] * r21
            l12 = P[i, 1, 0] * r02 + P[i, 1, 1] * r12 + P[i, 1, 2] * r22
            l20 = P[i, 2, 0] * r00 + P[i, 2, 1] * r10 + P[i, 2, 2] * r20
            l21 = P[i, 2, 0] * r01 + P[i, 2, 1] * r11 + P[i, 2, 2] * r21
            l22 = P[i, 2, 0] * r02 + P[i, 2, 1] * r12 + P[i, 2, 2] * r22
            lp0 = P[i, 0, 3]
            lp1 = P[i, 1, 3]
            lp2 = P[i, 2, 3]
        if par < 0:
            oMi[i, 0, 0], oMi[i, 0, 1], oMi[i, 0, 2], oMi[i, 0, 3] = l00, l01, l02, lp0
            oMi[i, 1, 0], oMi[i, 1, 1], oMi[i, 1, 2], oMi[i, 1, 3] = l10, l11, l12, lp1
            oMi[i, 2, 0], oMi[i, 2, 1], oMi[i, 2, 2], oMi[i, 2, 3] = l20, l21, l22, lp2
        else:
            for r in range(3):
                a0 = oMi[par, r, 0]
                a1 = oMi[par, r, 1]
                a2 = oMi[par, r, 2]
                oMi[i, r, 0] = a0 * l00 + a1 * l10 + a2 * l20
                oMi[i, r, 1] = a0 * l01 + a1 * l11 + a2 * l21
                oMi[i, r, 2] = a0 * l02 + a1 * l12 + a2 * l22
                oMi[i, r, 3] = oMi[par, r, 3] + a0 * lp0 + a1 * lp1 + a2 * lp2
        oMi[i, 3, 0] = 0.0
        oMi[i, 3, 1] = 0.0
        oMi[i, 3, 2] = 0.0
        oMi[i, 3, 3] = 1.0
        # world axis (invariant under the joint's own motion) and motion subspace
        wx = oMi[i, 0, 0] * ux + oMi[i, 0, 1] * uy + oMi[i, 0, 2] * uz
        wy = oMi[i, 1, 0] * ux + oMi[i, 1, 1] * uy + oMi[i, 1, 2] * uz
        wz = oMi[i, 2, 0] * ux + oMi[i, 2, 1] * uy + oMi[i, 2, 2] * uz
        if typ == 1:
            body[i, _S, 0], body[i, _S, 1], body[i, _S, 2] = wx, wy, wz
            body[i, _S, 3], body[i, _S, 4], body[i, _S, 5] = 0.0, 0.0, 0.0
        else:
            px, py, pz = oMi[i, 0, 3], oMi[i, 1, 3], oMi[i, 2, 3]
            body[i, _S, 0] = py * wz - pz * wy
            body[i, _S, 1] = pz * wx - px * wz
            body[i, _S, 2] = px * wy - py * wx
            body[i, _S, 3], body[i, _S, 4], body[i, _S, 5] = wx, wy, wz
    for k in range(fp.shape[0]):
        b = fp[k]
        if b < 0:
            for r in range(4):
                for c in range(4):
                    oMf[k, r, c] = FP[k, r, c]
            continue
        for r in range(3):
            a0 = oMi[b, r, 0]
            a1 = oMi[b, r, 1]
            a2 = oMi[b, r, 2]
            oMf[k, r, 0] = a0 * FP[k, 0, 0] + a1 * FP[k, 1, 0] + a2 * FP[k, 2, 0]
            oMf[k, r, 1] = a0 * FP[k, 0, 1] + a1 * FP[k, 1, 1] + a2 * FP[k, 2, 1]
            oMf[k, r, 2] = a0 * FP[k, 0, 2] + a1 * FP[k, 1, 2] + a2 * FP[k, 2, 2]
            oMf[k, r, 3] = oMi[b, r, 3] + a0 * FP[k, 0, 3] + a1 * FP[k, 1, 3] + a2 * FP[k, 2, 3]
        oMf[k, 3, 0] = 0.0
        oMf[k, 3, 1] = 0.0
        oMf[k, 3, 2] = 0.0
        oMf[k, 3, 3] = 1.0


@njit(nogil=True)
def _inertias(mass, lever, inertia, g, oMi, Ic):
    """Each body's world spatial inertia (m, h, I_O) into Ic[i] (10 numbers: m, h (3), I_O
    upper triangle xx, xy, xz, yy, yz, zz); returns U = -sum m g . c."""
    U = 0.0
    for i in range(oMi.shape[0]):
        X = oMi[i]
        m = mass[i]
        lx, ly, lz = lever[i, 0], lever[i, 1], lever[i, 2]
        cx = X[0, 3] + X[0, 0] * lx + X[0, 1] * ly + X[0, 2] * lz
        cy = X[1, 3] + X[1, 0] * lx + X[1, 1] * ly + X[1, 2] * lz
        cz = X[2, 3] + X[2, 0] * lx + X[2, 1] * ly + X[2, 2] * lz
        # I_c in world axes: W = R I R^T (symmetric; upper triangle), B = R I
        In = inertia[i]
        b00 = X[0, 0] * In[0, 0] + X[0, 1] * In[1, 0] + X[0, 2] * In[2, 0]
        b01 = X[0, 0] * In[0, 1] + X[0, 1] * In[1, 1] + X[0, 2] * In[2, 1]
        b02 = X[0, 0] * In[0, 2] + X[0, 1] * In[1, 2] + X[0, 2] * In[2, 2]
        b10 = X[1, 0] * In[0, 0] + X[1, 1] * In[1, 0] + X[1, 2] * In[2, 0]
        b11 = X[1, 0] * In[0, 1] + X[1, 1] * In[1, 1] + X[1, 2] * In[2, 1]
        b12 = X[1, 0] * In[0, 2] + X[1, 1] * In[1, 2] + X[1, 2] * In[2, 2]
        b20 = X[2, 0] * In[0, 0] + X[2, 1] * In[1, 0] + X[2, 2] * In[2, 0]
        b21 = X[2, 0] * In[0, 1] + X[2, 1] * In[1, 1] + X[2, 2] * In[2, 1]
        b22 = X[2, 0] * In[0, 2] + X[2, 1] * In[1, 2] + X[2, 2] * In[2, 2]
        W00 = b00 * X[0, 0] + b01 * X[0, 1] + b02 * X[0, 2]
        W01 = b00 * X[1, 0] + b01 * X[1, 1] + b02 * X[1, 2]
        W02 = b00 * X[2, 0] + b01 * X[2, 1] + b02 * X[2, 2]
        W11 = b10 * X[1, 0] + b11 * X[1, 1] + b12 * X[1, 2]
        W12 = b10 * X[2, 0] + b11 * X[2, 1] + b12 * X[2, 2]
        W22 = b20 * X[2, 0] + b21 * X[2, 1] + b22 * X[2, 2]
        cc = cx * cx + cy * cy + cz * cz
        C = Ic[i]
        C[0] = m
        C[1] = m * cx
        C[2] = m * cy
        C[3] = m * cz
        C[4] = W00 + m * (cc - cx * cx)
        C[5] = W01 - m * cx * cy
        C[6] = W02 - m * cx * cz
        C[7] = W11 + m * (cc - cy * cy)
        C[8] = W12 - m * cy * cz
        C[9] = W22 + m * (cc - cz * cz)
        U -= m * (g[0] * cx + g[1] * cy + g[2] * cz)
    return U


@njit(nogil=True)
def _apply(C, a, out):
    """out = I a for the spatial inertia C = (m, h, I_O) and the motion vector a (6,)."""
    m = C[0]
    hx, hy, hz = C[1], C[2], C[3]
    vx, vy, vz = a[0], a[1], a[2]
    wx, wy, wz = a[3], a[4], a[5]
    out[0] = m * vx + wy * hz - wz * hy
    out[1] = m * vy + wz * hx - wx * hz
    out[2] = m * vz + wx * hy - wy * hx
    out[3] = hy * vz - hz * vy + C[4] * wx + C[5] * wy + C[6] * wz
    out[4] = hz * vx - hx * vz + C[5] * wx + C[7] * wy + C[8] * wz
    out[5] = hx * vy - hy * vx + C[6] * wx + C[8] * wy + C[9] * wz


@njit(nogil=True)
def _dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@njit(nogil=True)
def _velocities(jt, body, v):
    """Spatial velocities V_i and velocity-product accelerations A_i (needs _fk)."""
    for i in range(jt.shape[0]):
        par = jt[i, 0]
        qd = v[jt[i, 3]]
        S = body[i, _S]
        V = body[i, _V]
        A = body[i, _A]
        if par < 0:
            for r in range(6):
                V[r] = S[r] * qd
                A[r] = 0.0
        else:
            Vp = body[par, _V]
            Ap = body[par, _A]
            for r in range(6):
                V[r] = Vp[r] + S[r] * qd
                A[r] = Ap[r]
        # A += (V x S) qd
        vx, vy, vz, wx, wy, wz = V[0], V[1], V[2], V[3], V[4], V[5]
        ax, ay, az, bx, by, bz = S[0], S[1], S[2], S[3], S[4], S[5]
        A[0] += (wy * az - wz * ay + vy * bz - vz * by) * qd
        A[1] += (wz * ax - wx * az + vz * bx - vx * bz) * qd
        A[2] += (wx * ay - wy * ax + vx * by - vy * bx) * qd
        A[3] += (wy * bz - wz * by) * qd
        A[4] += (wz * bx - wx * bz) * qd
        A[5] += (wx * by - wy * bx) * qd


@njit(nogil=True)
def _kinetic(jt, armature, body, Ic, v):
    """T = 1/2 sum V_i . I_i V_i + 1/2 sum armature qd^2 (needs _velocities, _inertias)."""
    tmp = np.empty(6)
    T = 0.0
    for i in range(jt.shape[0]):
        _apply(Ic[i], body[i, _V], tmp)
        T += _dot6(body[i, _V], tmp)
    for k in range(v.shape[0]):
        T += armature[k] * v[k] * v[k]
    return 0.5 * T


@njit(nogil=True)
def _rnea(jt, g, damping, body, Ic, v, nle):
    """nle = C(q, qd) qd + g(q) + D qd (needs _fk, _inertias, _velocities)."""
    nj = jt.shape[0]
    a = np.empty(6)
    tmp = np.empty(6)
    for i in range(nj):
        A = body[i, _A]
        V = body[i, _V]
        F = body[i, _F]
        C = Ic[i]
        a[0] = A[0] - g[0]
        a[1] = A[1] - g[1]
        a[2] = A[2] - g[2]
        a[3] = A[3]
        a[4] = A[4]
        a[5] = A[5]
        _apply(C, a, F)
        _apply(C, V, tmp)
        vx, vy, vz, wx, wy, wz = V[0], V[1], V[2], V[3], V[4], V[5]
        fx, fy, fz, nx, ny, nz = tmp[0], tmp[1], tmp[2], tmp[3], tmp[4], tmp[5]
        F[0] += wy * fz - wz * fy
        F[1] += wz * fx - wx * fz
        F[2] += wx * fy - wy * fx
        F[3] += wy * nz - wz * ny + vy * fz - vz * fy
        F[4] += wz * nx - wx * nz + vz * fx - vx * fz
        F[5] += wx * ny - wy * nx + vx * fy - vy * fx
    for i in range(nj - 1, -1, -1):
        F = body[i, _F]
        iv = jt[i, 3]
        nle[iv] = _dot6(body[i, _S], F) + damping[iv] * v[iv]
        par = jt[i, 0]
        if par >= 0:
            Fp = body[par, _F]
            for r in range(6):
                Fp[r] += F[r]


@njit(nogil=True)
def _crba(jt, g, armature, body, Ic, M, gt, with_mass):
    """Composite inertias (in place over the body inertias of _inertias), the gravity torque
    gt and, when ``with_mass``, the mass matrix M (needs _fk, _inertias)."""
    nj = jt.shape[0]
    for i in range(nj - 1, -1, -1):
        par = jt[i, 0]
        if par >= 0:
            for r in range(10):
                Ic[par, r] += Ic[i, r]
    if with_mass:
        for r in range(M.shape[0]):
            for c in range(M.shape[1]):
                M[r, c] = 0.0
    a = np.empty(6)
    a[0] = -g[0]
    a[1] = -g[1]
    a[2] = -g[2]
    a[3] = 0.0
    a[4] = 0.0
    a[5] = 0.0
    F = np.empty(6)
    for i in range(nj):
        S = body[i, _S]
        iv = jt[i, 3]
        _apply(Ic[i], a, F)
        gt[iv] = _dot6(S, F)
        if not with_mass:
            continue
        _apply(Ic[i], S, F)
        M[iv, iv] = _dot6(S, F) + armature[iv]
        j = jt[i, 0]
        while j >= 0:
            jv = jt[j, 3]
            x = _dot6(body[j, _S], F)
            M[jv, iv] = x
            M[iv, jv] = x
            j = jt[j, 0]


@njit(nogil=True)
def _jacobians(jt, fp, body, oMf, J):
    """J[k]: LOCAL_WORLD_ALIGNED Jacobian of frame k, (6, nv) linear rows first (needs
    _fk)."""
    for k in range(fp.shape[0]):
        Jk = J[k]
        for r in range(6):
            for c in range(Jk.shape[1]):
                Jk[r, c] = 0.0
        Z = oMf[k]
        px, py, pz = Z[0, 3], Z[1, 3], Z[2, 3]
        j = fp[k]
        while j >= 0:
            S = body[j, _S]
            c = jt[j, 3]
            Jk[0, c] = S[0] + S[4] * pz - S[5] * py
            Jk[1, c] = S[1] + S[5] * px - S[3] * pz
            Jk[2, c] = S[2] + S[3] * py - S[4] * px
            Jk[3, c] = S[3]
            Jk[4, c] = S[4]
            Jk[5, c] = S[5]
            j = jt[j, 0]


@njit(nogil=True)
def _frame_bias(fp, body, oMf, Jdv):
    """Jdv[k]: classical acceleration of frame k's origin and angular acceleration (world
    axes) at zero joint acceleration (needs _fk, _velocities)."""
    for k in range(fp.shape[0]):
        out = Jdv[k]
        b = fp[k]
        if b < 0:
            for r in range(6):
                out[r] = 0.0
            continue
        Z = oMf[k]
        px, py, pz = Z[0, 3], Z[1, 3], Z[2, 3]
        V = body[b, _V]
        A = body[b, _A]
        vx, vy, vz, wx, wy, wz = V[0], V[1], V[2], V[3], V[4], V[5]
        # velocity of the frame origin: v_p = v_O + w x p
        ux = vx + wy * pz - wz * py
        uy = vy + wz * px - wx * pz
        uz = vz + wx * py - wy * px
        out[0] = A[0] + A[4] * pz - A[5] * py + wy * uz - wz * uy
        out[1] = A[1] + A[5] * px - A[3] * pz + wz * ux - wx * uz
        out[2] = A[2] + A[3] * py - A[4] * px + wx * uy - wy * ux
        out[3] = A[3]
        out[4] = A[4]
        out[5] = A[5]


# --------------------------------------------------------------------------------------------
# the public kernel: one compiled function, the outputs chosen by a bit mask (one compilation
# and one cache entry serve every call; the unused branches cost nothing)
# --------------------------------------------------------------------------------------------
MASS = 1  # work.M (and work.g)
GRAVITY = 2  # work.g
BIAS = 4  # work.nle
JACOBIAN = 8  # work.J
FRAME_BIAS = 16  # work.Jdv
ENERGY = 32  # work.energy
ALL = MASS | GRAVITY | BIAS | JACOBIAN | FRAME_BIAS | ENERGY


@njit(nogil=True)
def evaluate(spec, work, q, v, what):
    """Forward kinematics (work.oMi, work.oMf: world placements of the joint frames and of the
    spec's frames, homogeneous, m) and the outputs selected by the bit mask ``what``:
    :data:`MASS` work.M (nv, nv) by CRBA, full symmetric, armature on the diagonal, and
    work.g; :data:`GRAVITY` work.g (nv,) = dU/dq; :data:`BIAS` work.nle (nv,) =
    C(q, qd) qd + g(q) + D qd by RNEA at zero joint acceleration; :data:`JACOBIAN` work.J
    (nf, 6, nv) LOCAL_WORLD_ALIGNED; :data:`FRAME_BIAS` work.Jdv (nf, 6) classical Jdot qd;
    :data:`ENERGY` work.energy = (T, U), J. ``v`` (nv,) is read only for BIAS, FRAME_BIAS and
    ENERGY."""
    jt = spec.joints
    body = work.body
    Ic = work.composite
    _fk(jt, spec.axis, spec.placement, spec.frame_parent, spec.frame_placement, q, work.oMi,
        work.oMf, body)
    if what & (MASS | GRAVITY | BIAS | ENERGY):
        U = _inertias(spec.mass, spec.lever, spec.inertia, spec.gravity, work.oMi, Ic)
        if what & (BIAS | FRAME_BIAS | ENERGY):
            _velocities(jt, body, v)
        if what & ENERGY:
            work.energy[0] = _kinetic(jt, spec.armature, body, Ic, v)
            work.energy[1] = U
        if what & BIAS:
            # before _crba, which sums the body inertias into composites in place
            _rnea(jt, spec.gravity, spec.damping, body, Ic, v, work.nle)
        if what & (MASS | GRAVITY):
            _crba(jt, spec.gravity, spec.armature, body, Ic, work.M, work.g, (what & MASS) != 0)
    elif what & FRAME_BIAS:
        _velocities(jt, body, v)
    if what & JACOBIAN:
        _jacobians(jt, spec.frame_parent, body, work.oMf, work.J)
    if what & FRAME_BIAS:
        _frame_bias(spec.frame_parent, body, work.oMf, work.Jdv)
