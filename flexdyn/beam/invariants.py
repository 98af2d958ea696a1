"""Modal inertia invariants of the planar floating-frame beam and its terms evaluated from them.

The point-sum model of :class:`flexdyn.beam.floating.FloatingBeam` (module docstring there) puts
mass points m_g at the stations s_g (Gauss points of the basis, plus the tip mass at s = L) with
coordinates in the body frame F

    r_g(eta) = (a_g - eta^T S_g eta / 2,  phi_g . eta),     a_g = s_g - s_origin,

phi_g (n,) the transverse shapes and S_g (n, n) the foreshortening matrices at s_g. Every sum
over the points that enters the mass matrix, the bias forces and the potential energy is a
polynomial of degree <= 4 in eta (and bilinear in the rates), so it factors into sums that
depend only on the basis, computed once (Shabana, "Dynamics of Multibody Systems", 3rd ed.
2005, ch. 5, the inertia shape integrals; Wallrapp, "Standardization of flexible body modeling
in multibody system codes", Mech. Struct. Mach. 22(3), 1994, the SID invariants extended by
the foreshortening terms):

    mass        m     = sum m_g                       axial_moment   m_a  = sum m_g a_g
    axial_inertia J_a = sum m_g a_g^2                 modal_moment   S_phi = sum m_g phi_g (n,)
    axial_modal   A_phi = sum m_g a_g phi_g (n,)      modal_mass     M_pp = sum m_g phi_g phi_g^T
    fs_mass       S_m = sum m_g S_g (n, n)            fs_axial       S_a = sum m_g a_g S_g
    fs_modal      T_ijk = sum m_g phi_gi S_gjk        fs_fs          Q_ijkl = sum m_g S_gij S_gkl

These are exactly the point sums reordered: the terms below equal the point-sum terms to
round-off for any eta (no small-deformation truncation), so the centrifugal stiffening (the
Omega^2 m_a-weighted foreshortening in m_12 and its derivatives) and the energy balance of the
point-sum model are kept as they are.

With X_ij = sum_k T_ijk eta_k, Xd_ij = sum_k T_ijk etad_k, A2_ij = sum_kl Q_ikjl eta_k eta_l
(= sum m_g (S_g eta)_i (S_g eta)_j) and W_ij = sum_kl Q_ijkl etad_k etad_l, the F-axes sums of
the planar body (translational rows x, y; angle theta; modal rows) are

    m_02 = -S_phi.eta,  m_12 = m_a - eta^T S_m eta / 2,
    m_22 = J_a - eta^T S_a eta + eta^T A2 eta / 4 + eta^T M_pp eta,
    m_0e = -S_m eta,    m_1e = S_phi,   m_2e = A_phi + X^T eta - X eta / 2,
    m_ee = M_pp + A2,

and with thd the frame rate and (g_x, g_y) = R^T g the gravity in F axes (Kane's method, the
point accelerations' velocity terms -2 thd E rdot - thd^2 r + (-etad^T S etad, 0))

    b_0 = -2 thd S_phi.etad - thd^2 m_12 - etad^T S_m etad - m g_x,
    b_1 = -2 thd eta^T S_m etad - thd^2 S_phi.eta - m g_y,
    b_2 = -2 thd (eta^T S_a etad - eta^T A2 etad / 2) + 2 thd eta^T M_pp etad + eta^T Xd etad
          - g_y m_12 + g_x S_phi.eta,
    b_e = -2 thd X etad + 2 thd X^T etad - thd^2 M_pp eta + thd^2 (S_a eta - A2 eta / 2)
          + W eta + g_x S_m eta - g_y S_phi,

then M = T (m + C_rot) T^T, b = T b_F + K eta + D etad with T = diag(R(theta), I) and C_rot the
tip's rotary inertia (constant in F axes), and the potential energy
V = -g . (m p + R (m_12, -m_02)) + eta^T K eta / 2. Shapes: q = (x, y, theta, eta) (3 + n,),
v likewise; SI units.

The spatial body (``FloatingBeam3D``) has the same polynomial structure for its mass points:
its invariants are in :mod:`flexdyn.beam.spatial_invariants`; its tip body's rotary term goes
through the trigonometric rpy map of the slopes and is a single rigid body (no quadrature).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ShapeError

Array = NDArray[np.float64]

__all__ = ["PlanarInvariants", "planar_invariants", "frame_sums", "mass_matrix", "bias",
           "potential_energy"]


@dataclass(frozen=True)
class PlanarInvariants:
    """Modal inertia invariants of a planar floating-frame beam (module docstring; read-only
    arrays). ``rotary`` (3 + n, 3 + n) is the constant F-axes mass-matrix part of the rotary
    inertia (the tip body's) [kg m^2]; lengths in m, masses in kg, eta dimensionless."""

    n: int
    mass: float
    axial_moment: float
    axial_inertia: float
    modal_moment: Array  # (n,)
    axial_modal: Array  # (n,)
    modal_mass: Array  # (n, n)
    fs_mass: Array  # (n, n)
    fs_axial: Array  # (n, n)
    fs_modal: Array  # (n, n, n)
    fs_fs: Array  # (n, n, n, n)
    rotary: Array  # (3 + n, 3 + n)


def planar_invariants(m: Array, a: Array, phi: Array, S: Array,
                      rotary: Array | None = None) -> PlanarInvariants:
    """The invariants of the mass points m (P,) [kg] at axial offsets a (P,) [m] from the frame
    origin with transverse shapes phi (P, n) and foreshortening matrices S (P, n, n) [1/m];
    ``rotary`` (3 + n, 3 + n) constant rotary part (None: zero)."""
    m = np.asarray(m, dtype=float)
    a = np.asarray(a, dtype=float)
    phi = np.asarray(phi, dtype=float)
    S = np.asarray(S, dtype=float)
    P = m.size
    if phi.ndim != 2 or phi.shape[0] != P:
        raise ShapeError(f"phi: expected shape ({P}, n), got {phi.shape}", name="phi",
                         expected=(P, "n"), got=phi.shape)
    n = phi.shape[1]
    if a.shape != (P,) or S.shape != (P, n, n):
        raise ShapeError(f"a, S: expected shapes ({P},), ({P}, {n}, {n}), got {a.shape}, "
                         f"{S.shape}", name="S", expected=(P, n, n), got=S.shape)
    if rotary is None:
        rotary = np.zeros((3 + n, 3 + n))
    rotary = np.array(rotary, dtype=float)
    if rotary.shape != (3 + n, 3 + n):
        raise ShapeError(f"rotary: expected shape ({3 + n}, {3 + n}), got {rotary.shape}",
                         name="rotary", expected=(3 + n, 3 + n), got=rotary.shape)
    mS = m[:, None, None] * S
    Sf = S.reshape(P, n * n)
    arrays = dict(
        modal_moment=m @ phi, axial_modal=(m * a) @ phi, modal_mass=phi.T @ (m[:, None] * phi),
        fs_mass=mS.sum(axis=0), fs_axial=np.tensordot(a, mS, axes=1),
        fs_modal=np.einsum("gi,gjk->ijk", phi, mS),
        fs_fs=(Sf.T @ (m[:, None] * Sf)).reshape(n, n, n, n), rotary=rotary)
    for value in arrays.values():
        value.setflags(write=False)
    return PlanarInvariants(n=n, mass=float(m.sum()), axial_moment=float(m @ a),
                            axial_inertia=float(m @ (a * a)), **arrays)


def frame_sums(inv: PlanarInvariants, eta: Array, etad: Array, thd: float,
               g_frame: Array) -> tuple[Array, Array]:
    """The F-axes mass matrix (3 + n, 3 + n) (point sums + ``rotary``) and the F-axes velocity
    and gravity forces b_F (3 + n,) (without K eta + D etad) of the module docstring; g_frame
    (2,) = R(theta)^T g [m/s^2]."""
    n = inv.n
    Sm, Sa, Mpp, sphi = inv.fs_mass, inv.fs_axial, inv.modal_mass, inv.modal_moment
    X = inv.fs_modal @ eta
    Xd = inv.fs_modal @ etad
    Y = inv.fs_fs @ eta  # Y_ikj = sum_l Q_ikjl eta_l
    A2 = eta @ Y  # A2_ij = sum_k eta_k Y_ikj
    W = (inv.fs_fs.reshape(n * n, n * n) @ np.outer(etad, etad).ravel()).reshape(n, n)
    se, sd = Sm @ eta, Sm @ etad
    sae, mpe, a2e = Sa @ eta, Mpp @ eta, A2 @ eta
    pe, pd = float(sphi @ eta), float(sphi @ etad)
    m12 = inv.axial_moment - 0.5 * float(eta @ se)
    M = np.zeros((3 + n, 3 + n))
    M[0, 0] = M[1, 1] = inv.mass
    M[0, 2] = M[2, 0] = -pe
    M[1, 2] = M[2, 1] = m12
    M[2, 2] = (inv.axial_inertia - float(eta @ sae) + 0.25 * float(eta @ a2e)
               + float(eta @ mpe))
    M[0, 3:] = M[3:, 0] = -se
    M[1, 3:] = M[3:, 1] = sphi
    M[2, 3:] = M[3:, 2] = inv.axial_modal + X.T @ eta - 0.5 * (X @ eta)
    M[3:, 3:] = Mpp + A2
    M += inv.rotary
    gx, gy = float(g_frame[0]), float(g_frame[1])
    thd2 = thd * thd
    b = np.empty(3 + n)
    b[0] = -2.0 * thd * pd - thd2 * m12 - float(etad @ sd) - inv.mass * gx
    b[1] = -2.0 * thd * float(eta @ sd) - thd2 * pe - inv.mass * gy
    b[2] = (-2.0 * thd * (float(etad @ sae) - 0.5 * float(etad @ a2e))
            + 2.0 * thd * float(etad @ mpe) + float(eta @ Xd @ etad) - gy * m12 + gx * pe)
    b[3:] = (-2.0 * thd * (X @ etad) + 2.0 * thd * (X.T @ etad) - thd2 * mpe
             + thd2 * (sae - 0.5 * a2e) + W @ eta + gx * se - gy * sphi)
    return M, b


def _check(inv: PlanarInvariants, name: str, x: Array) -> Array:
    x = np.asarray(x, dtype=float)
    if x.shape != (3 + inv.n,):
        raise ShapeError(f"{name}: expected shape ({3 + inv.n},), got {x.shape}", name=name,
                         expected=(3 + inv.n,), got=x.shape)
    return x


def mass_matrix(inv: PlanarInvariants, q: Array) -> Array:
    """M(q) (3 + n, 3 + n) in world translational axes: T (point sums + rotary) T^T."""
    q = _check(inv, "q", q)
    M, _ = frame_sums(inv, q[3:], np.zeros(inv.n), 0.0, np.zeros(2))
    c, s = math.cos(q[2]), math.sin(q[2])
    R = np.array([[c, -s], [s, c]])
    M[0:2, 2:] = R @ M[0:2, 2:]
    M[2:, 0:2] = M[0:2, 2:].T
    return M


def bias(inv: PlanarInvariants, q: Array, v: Array, gravity: Array, K: Array,
         D: Array | None = None) -> Array:
    """b(q, v) (3 + n,) with M a + b = Q: velocity terms - gravity force + K eta + D etad;
    gravity (2,) world [m/s^2], K, D (n, n) modal stiffness and damping."""
    q = _check(inv, "q", q)
    v = _check(inv, "v", v)
    c, s = math.cos(q[2]), math.sin(q[2])
    g = np.asarray(gravity, dtype=float)
    gF = np.array([c * g[0] + s * g[1], -s * g[0] + c * g[1]])
    _, b = frame_sums(inv, q[3:], v[3:], float(v[2]), gF)
    b0 = b[0]
    b[0] = c * b0 - s * b[1]
    b[1] = s * b0 + c * b[1]
    b[3:] += K @ q[3:]
    if D is not None:
        b[3:] += D @ v[3:]
    return b


def potential_energy(inv: PlanarInvariants, q: Array, gravity: Array, K: Array) -> float:
    """V = -g . (m p + R (m_12, -m_02)) + eta^T K eta / 2 [J] (gravity zero at the world
    origin): the points' weight potential summed through the invariants."""
    q = _check(inv, "q", q)
    eta = q[3:]
    c, s = math.cos(q[2]), math.sin(q[2])
    cx = inv.axial_moment - 0.5 * float(eta @ inv.fs_mass @ eta)  # sum m r_x
    cy = float(inv.modal_moment @ eta)  # sum m r_y
    px = c * cx - s * cy + inv.mass * q[0]
    py = s * cx + c * cy + inv.mass * q[1]
    g = np.asarray(gravity, dtype=float)
    return float(-(g[0] * px + g[1] * py) + 0.5 * eta @ K @ eta)
