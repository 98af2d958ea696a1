"""Momentum and the generalised Jacobian of a flexible arm on a moving base.

Momentum (Noether). Let U(q) (nv, 3) hold the generalised velocities of a rigid motion of the
whole plane: unit translation along x, along y, unit rotation about the frame origin (for a
body with frame coordinates (x, y, theta, ...): columns (1, 0, 0, 0..), (0, 1, 0, 0..),
(-y, x, 1, 0..); modal coordinates, joint angles and motor angles do not change). With M the
assembly's mass matrix (plus the joint-rate rotor inertia G^T J_r G) the momenta are

    (p_x, p_y, L_O) = U^T M v,

L_O about the origin. The kinetic energy of a rigid motion U c is c^T (U^T M U) c / 2, so
U^T M U = [[m, 0, -m y_c], [0, m, m x_c], [-m y_c, m x_c, I_O]] gives the total mass m and
the centre of mass (x_c, y_c), and the angular momentum about the centre of mass is
L_c = L_O - (x_c p_y - y_c p_x). No body's mass distribution is integrated twice: everything
comes from the mass matrix the dynamics use. With no external force or moment (free-floating
platform, no gravity, no orbit) the Lagrangian is invariant under these rigid motions and
(p, L_c) are conserved (Spong's rotor model, which ignores the carrier's rotation, keeps the
invariance).

Generalised Jacobian (Umetani & Yoshida, "Resolved motion rate control of space manipulators
with generalized Jacobian matrix", IEEE Trans. Robot. Autom. 5(3), 1989). In the minimal
coordinates nu = (r, b) (r = theta, delta, q_m; b the base coordinates), v = T nudot
(:func:`flexdyn.flexarm.minimal_form.velocity_map`). The conserved momentum components
(all three for a translating platform; the angular one when the platform's centre of mass
is pinned at the origin) are H nudot = H_b bdot + H_r rdot with H = U_c^T M T; from zero
momentum bdot = -H_b^-1 H_r rdot, and the tip velocity is

    xdot_tip = J_tip T [I; -H_b^-1 H_r] rdot = ``J*`` rdot,

``J*`` (3, n_nu - nb) the generalised Jacobian (rows x, y, angle in world axes); its first nj
columns are the rigid-arm generalised Jacobian when the links are rigid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.assembly import planar
from flexdyn.assembly.planar import FlexBody, RigidBody2D
from flexdyn.assembly.platform import Platform2D
from flexdyn.errors import NonPhysicalError, SingularConfigurationError
from flexdyn.flexarm.minimal_form import velocity_map
from flexdyn.flexarm.model import FlexArm

Array = NDArray[np.float64]

__all__ = ["Momentum", "rigid_motion_basis", "system_mass_matrix", "momentum",
           "zero_momentum_rates", "generalized_jacobian"]


@dataclass(frozen=True)
class Momentum:
    """Momenta of the whole arm + platform in the frame's axes.

    Parameters
    ----------
    linear : ndarray
        Linear momentum (p_x, p_y) (2,) [kg m/s].
    angular_origin : float
        Angular momentum about the frame origin (z) [kg m^2/s].
    angular_com : float
        Angular momentum about the system's centre of mass (z) [kg m^2/s].
    com : ndarray
        Centre of mass (x_c, y_c) (2,) [m].
    mass : float
        Total mass [kg].
    """

    linear: Array
    angular_origin: float
    angular_com: float
    com: Array
    mass: float


def rigid_motion_basis(arm: FlexArm, q: ArrayLike) -> Array:
    """U(q) (nv, 3): generalised velocities of unit x and y translations and of a unit rotation
    about the origin of everything (module docstring).

    Parameters
    ----------
    arm : FlexArm
        The arm (fixed or moving base).
    q : array_like, shape (nv,)
        Assembly coordinates.
    """
    q = np.asarray(q, float)
    U = np.zeros((arm.nv, 3))
    for b in arm.asm.bodies:
        s = arm.asm.slices[b.name]
        if not b.nv:
            continue
        if isinstance(b, Platform2D):
            U[s] = b.rigid_motion(q[s])
        elif isinstance(b, (FlexBody, RigidBody2D)):
            x, y = q[s][0], q[s][1]
            U[s.start:s.start + 3] = [[1.0, 0.0, -y], [0.0, 1.0, x], [0.0, 0.0, 1.0]]
        # the motors body: link-side motor angles are relative angles (zero rows)
    return U


def system_mass_matrix(arm: FlexArm, q: ArrayLike) -> Array:
    """M (nv, nv) of the assembly plus the joint-rate rotor inertia G^T diag(J_r) G.

    Parameters
    ----------
    arm : FlexArm
        The arm.
    q : array_like, shape (nv,)
        Assembly coordinates.
    """
    M = planar.mass_matrix(arm.asm, np.asarray(q, float))
    if arm.has_rotors:
        M = M + arm.G.T @ (arm.rotor_J[:, None] * arm.G)
    return M


def momentum(arm: FlexArm, q: ArrayLike, v: ArrayLike) -> Momentum:
    """Linear momentum, angular momentum about the origin and about the centre of mass
    (module docstring) at the assembly state (q, v). With a pitch-only platform (its centre of
    mass held at the origin) the platform contributes its spin I_p pitchdot to the angular
    momentum but no mass to the linear momentum, the total mass or the centre of mass (its
    translation is not a coordinate); on a fixed base the sums are the arm's.

    Parameters
    ----------
    arm : FlexArm
        The arm.
    q : array_like, shape (nv,)
        Assembly coordinates.
    v : array_like, shape (nv,)
        Assembly velocities.
    """
    q = np.asarray(q, float)
    U = rigid_motion_basis(arm, q)
    M = system_mass_matrix(arm, q)
    MU = M @ U
    h = MU.T @ np.asarray(v, float)
    L = U.T @ MU
    m = float(L[0, 0])
    com = np.array([L[1, 2], -L[0, 2]]) / m
    Lc = float(h[2] - (com[0] * h[1] - com[1] * h[0]))
    return Momentum(linear=h[:2].copy(), angular_origin=float(h[2]), angular_com=Lc, com=com,
                    mass=m)


def _free_base(arm: FlexArm, what: str) -> None:
    if not arm.nb or arm.platform.orbit_rate is not None:
        raise NonPhysicalError(f"{what}: expected a free-floating platform (no orbit), got "
                               + ("a fixed base" if not arm.nb else "an orbit"),
                               name="platform", expected="Platform2D(orbit_rate=None)",
                               got="fixed" if not arm.nb else "orbit")


def _base_map(arm: FlexArm, q: Array, T: Array) -> Array:
    """-H_b^-1 H_r (nb, n_nu - nb): base rates per unit rdot at zero momentum."""
    U = rigid_motion_basis(arm, q)
    conserved = [0, 1, 2] if arm.platform.translation else [2]
    H = U[:, conserved].T @ system_mass_matrix(arm, q) @ T
    nr = arm.n_nu - arm.nb
    try:
        return -np.linalg.solve(H[:, nr:], H[:, :nr])
    except np.linalg.LinAlgError:
        raise SingularConfigurationError("the base block of the momentum map is singular",
                                         expected="regular", got="singular") from None


def zero_momentum_rates(arm: FlexArm, q: ArrayLike, rdot: ArrayLike) -> Array:
    """Full minimal-coordinate rates nudot (n_nu,) with the given arm rates rdot (theta, delta,
    q_m) and the base rates that make the conserved momentum zero (module docstring): the
    initial condition of a free-floating system "at rest" in the inertial sense.

    Parameters
    ----------
    arm : FlexArm
        An arm on a :class:`~flexdyn.assembly.platform.Platform2D` without orbit.
    q : array_like, shape (nv,)
        Assembly coordinates.
    rdot : array_like, shape (n_nu - nb,)
        Rates of theta [rad/s], delta and q_m [rad/s].
    """
    _free_base(arm, "zero_momentum_rates")
    q = np.asarray(q, float)
    r = np.asarray(rdot, float)
    return np.concatenate([r, _base_map(arm, q, velocity_map(arm, q)) @ r])


def generalized_jacobian(arm: FlexArm, q: ArrayLike, link: int | None = None,
                         point: object = "tip") -> Array:
    """Generalised Jacobian ``J*`` (3, n_nu - nb) of a point of the arm on a free base (module
    docstring): xdot = ``J*`` rdot, r = (theta, delta, q_m), the base motion eliminated by zero
    momentum.

    Parameters
    ----------
    arm : FlexArm
        An arm on a :class:`~flexdyn.assembly.platform.Platform2D` without orbit.
    q : array_like, shape (nv,)
        Assembly coordinates.
    link : int, optional
        Link index (0-based) that carries the point; default the last link.
    point : object
        The point on that link ("tip", "root", or the body's own point form).

    Returns
    -------
    ndarray, shape (3, n_nu - nb)
        Rows (x [m], y [m], angle [rad]) per unit rate of theta, delta, q_m, world axes.
    """
    _free_base(arm, "generalized_jacobian")
    q = np.asarray(q, float)
    T = velocity_map(arm, q)
    nr = arm.n_nu - arm.nb
    k = arm.nj - 1 if link is None else int(link)
    b = arm.body(k)
    s = arm.asm.slices[b.name]
    J = np.zeros((3, arm.nv))
    J[:, s] = b.point_jacobian(q[s], point)
    return J @ T @ np.vstack([np.eye(nr), _base_map(arm, q, T)])
