"""Modal inertia invariants of the spatial floating-frame beam and the mass-point sums of its
mass matrix and bias forces evaluated from them (numpy reference).

The point model of :class:`flexdyn.beam.floating.FloatingBeam3D` (module docstring there) puts
mass points m_g at the stations s_g with coordinates in the body frame F

    r_g(eta) = a_g e_x + Phi_g eta - e_x eta^T S_g eta / 2,      a_g = s_g - s_origin,

Phi_g (3, n) the transverse shapes (rows: 0, phi_v, phi_w) and S_g (n, n) the foreshortening
matrix at s_g; B_g = dr_g/deta = Phi_g - e_x (S_g eta)^T, rdot_g = B_g etad, and
Bdot_g etad = -e_x etad^T S_g etad. The F-axes point Jacobian is J_g = [I, -[r_g]x, B_g] on
(R^T pdot, omega, etad). Every point sum of the mass matrix and the bias forces,

    M_F = sum m_g J_g^T J_g,
    b_F = sum m_g J_g^T (omega x (omega x r_g) + 2 omega x rdot_g + Bdot_g etad - R^T g),

is a polynomial of degree <= 4 in eta and bilinear in the rates, so it factors into sums over
the points that depend only on the basis, computed once (Shabana, *Dynamics of Multibody
Systems*, 3rd ed. 2005, ch. 5, the inertia shape integrals; Wallrapp 1994, the SID
invariants, extended by the foreshortening terms as in :mod:`flexdyn.beam.invariants`):

    mass m = sum m_g,  axial_moment m_a = sum m_g a_g,  axial_inertia J_a = sum m_g a_g^2,
    modal_moment  Phi_m = sum m_g Phi_g (3, n),      axial_modal Phi_a = sum m_g a_g Phi_g,
    modal_mass    P_klij = sum m_g Phi_gki Phi_glj (3, 3, n, n),
    fs_mass S_m = sum m_g S_g,  fs_axial S_a = sum m_g a_g S_g (n, n),
    fs_modal      T_kijl = sum m_g Phi_gki S_gjl (3, n, n, n),
    fs_fs         Q_ijkl = sum m_g S_gij S_gkl (n, n, n, n).

With u_g = eta^T S_g eta, y_g = Phi_g eta and the contractions TS_kij = T_kijl eta_l,
A2_ij = Q_ikjl eta_k eta_l (= sum m (S eta)_i (S eta)_j), the sums needed are

    c = sum m r = m_a e_x + Phi_m eta - e_x eta^T S_m eta / 2,
    G = sum m r r^T = Y + (d e_x^T + e_x d^T) + e_x e_x^T (J_a - eta^T S_a eta
        + eta^T A2 eta / 4),   d = Phi_a eta - (TS eta) eta / 2,   Y_kl = eta^T P_kl eta,
    I = tr(G) 1 - G (the inertia tensor about the frame origin),
    Bs = sum m B = Phi_m - e_x (S_m eta)^T,
    N_qsj = sum m r_q B_sj (3, 3, n), H = sum m B^T B = P_11 + P_22 + A2,

and then (omega = w, e_x = (1, 0, 0), gF = R^T g)

    M_F = [[m 1, -[c]x, Bs], [[c]x, I, Nx], [Bs^T, Nx^T, H]],   (Nx)_pj = eps_pqs N_qsj,
    b_t = w x (w x c) + 2 w x (Bs etad) - e_x etad^T S_m etad - m gF,
    b_w = w x (I w) + 2 (w tr(Nd) - Nd^T w) - (sum m (etad^T S etad) y) x e_x - c x gF,
    b_e = sum_sq [w]x^2_sq N_qs + 2 sum_st [w]x_st sum m B_s^T rdot_t + W eta - Bs^T gF,

with Nd = N etad (= sum m r rdot^T) and W_ij = Q_ijkl etad_k etad_l. These are the point sums
reordered: equal to round-off for any eta (no small-deformation truncation), so the
centrifugal stiffening and the exact energy balance of the point model are kept. The body
adds its torsional rotors, its tip body and K eta + D etad, and rotates the translational rows
by R (:class:`flexdyn.beam.floating.FloatingBeam3D`). SI units; eta dimensionless.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ShapeError

Array = NDArray[np.float64]

__all__ = ["SpatialInvariants", "spatial_invariants", "frame_sums", "first_moment"]


class SpatialInvariants(NamedTuple):
    """Modal inertia invariants of a spatial floating-frame beam (module docstring); a
    namedtuple of read-only float64 arrays (the compiled kernels take it as it is).

    Attributes
    ----------
    scalars : (3,)
        (m [kg], m_a [kg m], J_a [kg m^2]).
    modal_moment, axial_modal : (3, n)
        sum m Phi [kg], sum m a Phi [kg m] (row 0 zero: the shapes are transverse).
    modal_mass : (3, 3, n, n)
        P_klij = sum m Phi_ki Phi_lj [kg].
    fs_mass, fs_axial : (n, n)
        sum m S [kg/m], sum m a S [kg].
    fs_modal : (3, n, n, n)
        T_kijl = sum m Phi_ki S_jl [kg/m].
    fs_fs : (n, n, n, n)
        Q_ijkl = sum m S_ij S_kl [kg/m^2].
    """

    scalars: Array
    modal_moment: Array
    axial_modal: Array
    modal_mass: Array
    fs_mass: Array
    fs_axial: Array
    fs_modal: Array
    fs_fs: Array


def spatial_invariants(m: Array, a: Array, phi_v: Array, phi_w: Array,
                       S: Array) -> SpatialInvariants:
    """The invariants of mass points m (P,) [kg] at axial offsets a (P,) [m] from the frame
    origin, transverse shapes phi_v, phi_w (P, n) and foreshortening matrices S (P, n, n)
    [1/m]."""
    m = np.asarray(m, dtype=float)
    a = np.asarray(a, dtype=float)
    P = m.size
    phi_v = np.asarray(phi_v, dtype=float)
    phi_w = np.asarray(phi_w, dtype=float)
    S = np.asarray(S, dtype=float)
    if phi_v.ndim != 2 or phi_v.shape[0] != P:
        raise ShapeError(f"phi_v: expected shape ({P}, n), got {phi_v.shape}", name="phi_v",
                         expected=(P, "n"), got=phi_v.shape)
    n = phi_v.shape[1]
    for name, x, shape in (("a", a, (P,)), ("phi_w", phi_w, (P, n)), ("S", S, (P, n, n))):
        if x.shape != shape:
            raise ShapeError(f"{name}: expected shape {shape}, got {x.shape}", name=name,
                             expected=shape, got=x.shape)
    Phi = np.zeros((P, 3, n))
    Phi[:, 1] = phi_v
    Phi[:, 2] = phi_w
    mS = m[:, None, None] * S
    Sf = S.reshape(P, n * n)
    arrays = dict(
        scalars=np.array([m.sum(), m @ a, m @ (a * a)]),
        modal_moment=np.einsum("g,gki->ki", m, Phi),
        axial_modal=np.einsum("g,gki->ki", m * a, Phi),
        modal_mass=np.einsum("g,gki,glj->klij", m, Phi, Phi),
        fs_mass=mS.sum(axis=0), fs_axial=np.tensordot(a, mS, axes=1),
        fs_modal=np.einsum("gki,gjl->kijl", Phi, mS),
        fs_fs=(Sf.T @ (m[:, None] * Sf)).reshape(n, n, n, n))
    for key, value in arrays.items():
        arrays[key] = np.ascontiguousarray(value)
        arrays[key].setflags(write=False)
    return SpatialInvariants(**arrays)


def _skew(x: Array) -> Array:
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def first_moment(inv: SpatialInvariants, eta: Array) -> Array:
    """c = sum m r (3,) [kg m] in F axes."""
    c = inv.modal_moment @ eta
    c[0] += inv.scalars[1] - 0.5 * float(eta @ inv.fs_mass @ eta)
    return c


def frame_sums(inv: SpatialInvariants, eta: Array, etad: Array, w: Array,
               g_frame: Array) -> tuple[Array, Array]:
    """The mass-point sums M_F (6 + n, 6 + n) and b_F (6 + n,) of the module docstring in F
    axes, on (R^T pdot, omega, etad); eta, etad (n,), w (3,) [rad/s] the frame's angular
    velocity in F axes, g_frame (3,) = R^T g [m/s^2]. Rotors, tip body, K and D excluded."""
    n = eta.size
    mass, m_a, J_a = inv.scalars
    P, T, Q = inv.modal_mass, inv.fs_modal, inv.fs_fs
    TS = T @ eta  # (3, n, n): T_kijl eta_l
    TSd = T @ etad
    A2 = eta @ (Q @ eta)  # A2_ij = Q_ikjl eta_k eta_l
    Wq = (Q.reshape(n * n, n * n) @ np.outer(etad, etad).ravel()).reshape(n, n)
    se = inv.fs_mass @ eta
    U = TS @ eta  # (3, n): sum m Phi_ki u
    X = np.einsum("i,kij->kj", eta, TS)  # (3, n): sum m y_k (S eta)_j
    c = first_moment(inv, eta)
    d = inv.axial_modal @ eta - 0.5 * (U @ eta)
    G = np.einsum("klij,i,j->kl", P, eta, eta)
    G[:, 0] += d
    G[0, :] += d
    G[0, 0] += J_a - float(eta @ inv.fs_axial @ eta) + 0.25 * float(eta @ A2 @ eta)
    inertia = np.trace(G) * np.eye(3) - G
    Bs = inv.modal_moment.copy()
    Bs[0] -= se
    N = np.einsum("qsij,i->qsj", P, eta)  # sum m y_q Phi_sj
    N[:, 0, :] -= X
    N[0, :, :] += inv.axial_modal - 0.5 * U
    N[0, 0, :] += -(inv.fs_axial @ eta) + 0.5 * (A2 @ eta)
    Nx = np.stack([N[1, 2] - N[2, 1], N[2, 0] - N[0, 2], N[0, 1] - N[1, 0]])
    H = P[1, 1] + P[2, 2] + A2
    M = np.zeros((6 + n, 6 + n))
    M[0:3, 0:3] = mass * np.eye(3)
    M[0:3, 3:6] = -_skew(c)
    M[3:6, 0:3] = _skew(c)
    M[0:3, 6:] = Bs
    M[6:, 0:3] = Bs.T
    M[3:6, 3:6] = inertia
    M[3:6, 6:] = Nx
    M[6:, 3:6] = Nx.T
    M[6:, 6:] = H
    # bias
    ex = np.array([1.0, 0.0, 0.0])
    cd = Bs @ etad
    Nd = N @ etad  # (3, 3): sum m r_q rdot_s
    sy = (TSd @ etad) @ eta  # (3,): sum m (etad^T S etad) y
    Wx = _skew(w)
    b = np.empty(6 + n)
    b[0:3] = (np.cross(w, np.cross(w, c) + 2.0 * cd) - ex * float(etad @ inv.fs_mass @ etad)
              - mass * g_frame)
    b[3:6] = (np.cross(w, inertia @ w) + 2.0 * (w * np.trace(Nd) - Nd.T @ w)
              - np.cross(sy, ex) - np.cross(c, g_frame))
    # sum m B_sj rdot_t (3, 3, n)
    Bd = np.einsum("stji,i->stj", P, etad)
    Bd[0, 1:] -= np.einsum("i,tij->tj", etad, TS[1:])
    Bd[1:, 0] -= TS[1:] @ etad
    Bd[0, 0] += A2 @ etad
    b[6:] = (np.einsum("sq,qsj->j", Wx @ Wx, N) + 2.0 * np.einsum("st,stj->j", Wx, Bd)
             + Wq @ eta - Bs.T @ g_frame)
    return M, b
