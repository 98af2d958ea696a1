"""Flexible-link and flexible-joint planar serial arms on the planar assembly.

Model (S1, S4; De Luca & Siciliano, "Closed-form dynamic model of planar
multilink lightweight robots", IEEE SMC 21(4), 1991, for the assumed-modes chain with
clamped-mass links; Spong, "Modeling and control of elastic joint robots", J. Dyn. Sys. Meas.
Control 109, 1987, for the elastic joints):

* Bodies, in order: a fixed ``ground`` (nv = 0, its point "base" at the skeleton's base pose),
  one body per link, and (if any joint is flexible) one ``motors`` body.
  A flexible link i is a :class:`~flexdyn.beam.floating.FloatingBeam` in its ROOT frame
  (s_ref = s_origin = 0, clamped-free basis: q_i = (x_root, y_root, angle_root, eta_i)), built on
  assumed modes (:class:`~flexdyn.beam.analytic.AnalyticBasis`) or FEM modes
  (:func:`~flexdyn.beam.fem_basis.fem_basis`) whose clamped-mass boundary condition is what the
  link carries: tip mass = every body outboard of joint i+1 (hubs, links, payload), tip
  inertia = their moment of inertia about joint i+1 with the outboard chain stretched straight
  (``carried="mass+inertia"``; ``"mass"`` drops the inertia, ``"none"`` gives clamped-free).
  The basis only chooses the shapes; the inertia in the equations is always the exact one of
  the assembled bodies. The link's own tip body (the payload on the last link) is the floating
  beam's tip mass / inertia; the hub of link i (the URDF fixed body at joint i) is a rigid body
  centred at the root and rotating with the root frame, added exactly to the beam's terms
  (mass m_h on the root translation, J_h on the frame angle, its weight).
  A rigid link is a :class:`~flexdyn.assembly.planar.RigidBody2D` of the rod + hub + tip body.
* Joint i is a pin attachment (x, y rows) between the previous body's tip (ground "base" for
  i = 1) and link i's root, plus the joint angle

      theta_i = angle(root_i) - angle(tip_{i-1})      (tip angle includes the end slope),

  which is LINEAR in the coordinates: theta = G q - theta_off with constant rows
  G_i = J_ang(root_i) - J_ang(tip_{i-1}) (the planar angle row of a floating beam's point
  Jacobian is (0, 0, 1, phi_v'(s)), of a rigid body (0, 0, 1)); theta_off,1 = base yaw.
* Actuation: a torque tau_i acts equal and opposite on the two bodies of joint i: generalised
  force G_i^T tau_i. Joint viscous damping d_i (rigid joints): -G_i^T d_i thetadot_i.
* Flexible joint i (:class:`FlexibleJoint`): a motor coordinate q_m,i (the motor angle on the
  LINK side, motor-shaft angle / N, same zero as theta_i) with inertia B_m = N^2 J_m
  (``motor_inertia`` J_m at the motor shaft) and viscous motor damping b_m; the transmission
  torque tau_t = k (q_m - theta) + c (qdot_m - thetadot) acts on the link as G_i^T tau_t and
  on the motor as -tau_t; the input tau_i (link-side torque, = N x motor-shaft torque) acts on
  q_m. Spong's simplification: the rotor's kinetic energy is B_m qdot_m^2 / 2 (its coupling with
  the carrying link's rotation is neglected). Potential k (q_m - theta)^2 / 2, dissipation
  c (qdot_m - thetadot)^2 + b_m qdot_m^2.

Equations (all bodies stacked; :mod:`flexdyn.assembly.planar`): M a + h = Q(q, v, tau) + A^T lam
with Q the joint forces above; the floating beams carry the full nonlinear coupling (large
rigid motion, centrifugal stiffening through the foreshortening). Gravity on or off.

Moving base (``platform=``, a :class:`~flexdyn.assembly.platform.Platform2D`): the ``ground``
body is replaced by the platform (first body, name "platform"), the skeleton's base pose becomes
the mount point "base" in the platform's body axes, joint 1 is pinned there and theta_1 is
measured from the platform's mount axis (G_1 gets -1 on the pitch column). The platform's
coordinates (pitch, or x, y, pitch) are extra minimal coordinates at the END of nu; they are
not actuated by the joint torques (E has zero rows there), a pitch control moment acts on the
pitch (:class:`FlexArmSystem` ``base_moment``). The platform's inertia is coupled with the arm's
through the pin like any other body of the assembly.

Orbital terms on the arm (``orbital_terms=True``, a platform in orbit): every link feels Hill's
field in the orbiting frame, per unit mass f = (3 n^2 x + 2 n ydot, -2 n xdot) with potential
-3/2 n^2 x^2 (:mod:`flexdyn.assembly.platform`): a flexible link over its mass points
(:meth:`flexdyn.beam.floating.FloatingBeam.orbital_terms`), a rigid link in closed form from its
mass, centre of mass and in-plane anisotropy (rod slender along the link, hub and tip bodies
isotropic in the plane). The potentials enter ``potential_energy``: kinetic energy relative to
the orbiting frame plus potential is the Jacobi integral.

Piezoelectric patches (``patches=``; :mod:`flexdyn.beam.piezo`, the thin-patch laminar model
of Crawley & de Luis 1987 and Preumont, *Vibration Control of Active Structures*, 2011, ch. 4):
the patches of link i are a :class:`~flexdyn.beam.piezo.PatchedBeam` on that link's beam, x from
the link's root. A voltage V_k gives the generalised force B_p V with column k = g_k [phi'(x2) -
phi'(x1)] on the link's modal rows (the moment pair is self-equilibrated: nothing on the frame
coordinates); the patch read as a sensor holds the charge Q_k = g_k [v'(x2) - v'(x1)], exactly
linear in the modal coordinates, C_p = B_p^T. With ``patch_structure`` (default) the patches'
mass and bending stiffness belong to the link: FEM links are meshed with a node at every patch
edge and composite sections per element (the modes are those of the patched beam); assumed-mode
links keep the host's shapes and add the patches' stiffness and mass by Rayleigh-Ritz integrals
over the patched segments (:class:`~flexdyn.beam.piezo.PatchedBasis`); in both the floating
body's mass points carry the composite rhoA(x), so the exact inertia includes the patches. The
carried-mass boundary condition of the inboard bases counts the URDF masses only (it chooses
shapes, not the inertia). The electromechanical back-coupling is neglected (O(k31^2)).

Coordinates of the user: nu = (theta (nj), delta (modal coordinates, link order), q_m
(flexible joints, joint order), base (nb: 0, 1 or 3)); :meth:`FlexArm.configure` maps
(nu, nudot) to (q, v);
:func:`flexdyn.flexarm.minimal_form.flexible_arm_terms` gives the S1-form terms.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.assembly import planar
from flexdyn.assembly.planar import Assembly, Attachment, Body, FlexBody, RigidBody2D
from flexdyn.assembly.platform import Platform2D
from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.damping import modal_damping
from flexdyn.beam.fem_basis import FEMBasis, fem_basis
from flexdyn.beam.floating import FloatingBeam
from flexdyn.beam.piezo import Patch, PatchedBeam
from flexdyn.errors import NonPhysicalError, ShapeError, check_nonnegative, check_positive
from flexdyn.flexarm.skeleton import LinkSpec, Skeleton, read_skeleton

Array = NDArray[np.float64]

__all__ = ["Ground", "HubBeamBody", "MotorBody", "FlexibleJoint", "FlexArm", "FlexArmSystem",
           "carried_parts"]


class Ground(Body):
    """Fixed body (nv = 0) with named fixed points {name: (x, y, angle)} [m, m, rad]."""

    def __init__(self, name: str, points: dict[str, tuple[float, float, float]]) -> None:
        self.name = name
        self.nv = 0
        self._pts = {k: np.asarray(p, float) for k, p in points.items()}
        self._M = np.zeros((0, 0))
        self._b = np.zeros(0)
        self._J = np.zeros((3, 0))

    def check_point(self, point: object) -> None:
        if point not in self._pts:
            raise NonPhysicalError(f"{self.name}: unknown point {point!r}, expected one of "
                                   f"{list(self._pts)}", name="point", expected=list(self._pts),
                                   got=point)

    def mass(self, q):
        return self._M

    def bias(self, q, v):
        return self._b

    def point_pose(self, q, point):
        return self._pts[point].copy()

    def point_jacobian(self, q, point):
        return self._J

    def point_bias(self, q, v, point):
        return np.zeros(3)

    def kinetic_energy(self, q, v):
        return 0.0

    def potential_energy(self, q):
        return 0.0


class HubBeamBody(FlexBody):
    """A root-frame floating beam with a rigid hub (mass m_h [kg], rotary inertia J_h [kg m^2])
    centred at its root (s = 0 = the frame origin): adds m_h to the root translation rows, J_h to
    the frame angle, and the hub's weight -m_h g to the bias (exact: the hub's velocity is
    (xdot, ydot) and its angular velocity thetadot)."""

    def __init__(self, name: str, body: FloatingBeam, hub_mass: float = 0.0,
                 hub_inertia: float = 0.0, orbit_rate: float | None = None) -> None:
        super().__init__(name, body)
        self.orbit_rate = orbit_rate
        self.hub_mass = check_nonnegative("hub_mass", hub_mass)
        self.hub_inertia = check_nonnegative("hub_inertia", hub_inertia)
        self._dM = np.zeros((self.nv, self.nv))
        self._dM[0, 0] = self._dM[1, 1] = self.hub_mass
        self._dM[2, 2] = self.hub_inertia
        self._g = np.asarray(body.gravity, float)
        self._db = np.zeros(self.nv)
        self._db[:2] = -self.hub_mass * self._g

    def mass(self, q):
        return super().mass(q) + self._dM

    def _orbital(self, q, v) -> tuple[Array, float]:
        """Hill's field on the beam's mass points and on the hub (a point mass at the root
        whose rotary inertia is isotropic in the plane): (Q (nv,), V)."""
        n = self.orbit_rate
        Q, V = self.body.orbital_terms(self.data, q, v, n)
        m = self.hub_mass
        Q[0] += m * (3.0 * n * n * q[0] + 2.0 * n * v[1])
        Q[1] -= m * 2.0 * n * v[0]
        return Q, V - 1.5 * n * n * m * q[0] ** 2

    def bias(self, q, v):
        b = super().bias(q, v) + self._db
        if self.orbit_rate is not None:
            b -= self._orbital(q, v)[0]
        return b

    def terms(self, q, v, points):
        M, b, pts = super().terms(q, v, points)
        M += self._dM
        b += self._db
        if self.orbit_rate is not None:
            b -= self._orbital(q, v)[0]
        return M, b, pts

    def kinetic_energy(self, q, v):
        return super().kinetic_energy(q, v) + 0.5 * (
            self.hub_mass * (v[0] ** 2 + v[1] ** 2) + self.hub_inertia * v[2] ** 2)

    def potential_energy(self, q):
        V = super().potential_energy(q) - self.hub_mass * float(self._g @ q[:2])
        if self.orbit_rate is not None:
            V += self._orbital(q, np.zeros(self.nv))[1]
        return V


class MotorBody(Body):
    """The rotors of the flexible joints: q = link-side motor angles (k,), M = diag(B_m)
    [kg m^2], bias = diag(b_m) qdot [N m] (viscous motor damping), no points."""

    def __init__(self, name: str, inertia: ArrayLike, damping: ArrayLike) -> None:
        self.name = name
        self.inertia = np.asarray(inertia, float).copy()
        self.damping = np.asarray(damping, float).copy()
        self.nv = self.inertia.size
        self._M = np.diag(self.inertia)

    def check_point(self, point: object) -> None:
        raise NonPhysicalError(f"{self.name}: motors have no attachment points, got {point!r}",
                               name="point", expected="none", got=point)

    def mass(self, q):
        return self._M

    def bias(self, q, v):
        return self.damping * v

    def terms(self, q, v, points):
        return self._M.copy(), self.damping * v, []

    def kinetic_energy(self, q, v):
        return 0.5 * float(v @ (self.inertia * v))

    def potential_energy(self, q):
        return 0.0

    def dissipation_power(self, q, v):
        return float(v @ (self.damping * v))


@dataclass(frozen=True)
class FlexibleJoint:
    """Elastic, dissipative transmission of one joint (module docstring).

    Attributes
    ----------
    stiffness : float
        k [N m/rad] between the link-side motor angle and the joint angle.
    damping : float
        c [N m s/rad] between the same two angles.
    motor_inertia : float, optional
        J_m [kg m^2] at the motor shaft (None: the URDF hub's izz moves to the motor side,
        read as the link-side equivalent inertia B_m, so J_m = izz / N^2).
    gear_ratio : float
        N (> 0; B_m = N^2 J_m, motor-shaft angle = N q_m, motor-shaft torque = tau / N).
    motor_damping : float
        b_m [N m s/rad] on the link side (S1's Beq).
    """

    stiffness: float
    damping: float = 0.0
    motor_inertia: float | None = None
    gear_ratio: float = 1.0
    motor_damping: float = 0.0

    def __post_init__(self) -> None:
        check_positive("stiffness", self.stiffness)
        check_nonnegative("damping", self.damping)
        check_positive("gear_ratio", self.gear_ratio)
        check_nonnegative("motor_damping", self.motor_damping)
        if self.motor_inertia is not None:
            check_positive("motor_inertia", self.motor_inertia)


def _per_link(name: str, value: Any, n: int) -> list:
    if isinstance(value, (list, tuple)):
        if len(value) != n:
            raise ShapeError(f"{name}: expected one value per link ({n}), got {len(value)}",
                             name=name, expected=n, got=len(value))
        return list(value)
    return [value] * n


def carried_parts(arm: FlexArm, i: int) -> list[tuple[float, float, float]]:
    """Rigid-body parts outboard of link i (0-based), the chain stretched straight.

    Parameters
    ----------
    arm : FlexArm
        The arm (only its skeleton's links are read).
    i : int
        Link index, 0-based.

    Returns
    -------
    list of (m, izz, d)
        Mass [kg], inertia about the part's own centre [kg m^2] and distance [m] of its centre
        from link i's tip along the chain, for the outboard links' rods, hubs and tip bodies.
    """
    parts = []
    x = 0.0  # distance of the current joint from link i's tip
    for lk in arm.skeleton.links[i + 1:]:
        parts.append((lk.m, lk.izz, x + lk.com_x))
        if lk.hub:
            parts.append((lk.hub.m, lk.hub.izz, x))
        if lk.tip:
            parts.append((lk.tip.m, lk.tip.izz, x + lk.length))
        x += lk.length
    return parts


class FlexArm:
    """A planar serial arm with flexible links and/or flexible joints (module docstring).

    Parameters
    ----------
    skeleton : Skeleton or str or Path
        A :class:`Skeleton` or a URDF source (:func:`read_skeleton`).
    flexible : sequence of int, optional
        Indices (0-based) of the links replaced by beams (default: every link with beam data
        in the URDF).
    method : str
        "amm" (assumed modes, AnalyticBasis) or "fem" (FEM modes, fem_basis) for the beams.
    n_modes : int or sequence of int
        Modes per flexible link (int or per link).
    n_elements : int
        FEM elements per link (method "fem").
    carried : str
        "mass+inertia" | "mass" | "none": the clamped-mass boundary condition of the bases.
    stiffness_scale : float
        Multiplies every beam's EI (rigid-limit studies).
    gravity : array_like, shape (2,), optional
        (2,) world gravity [m/s^2] in the plane, or None for a horizontal plane (no
        gravity), default (0, -9.81).
    modal_damping_ratio : float or sequence of float
        Zeta of each flexible link's modes (float or per link); D = 2 zeta omega in the
        basis's modal coordinates (flexdyn.beam.damping.modal_damping).
    joint_damping : float or sequence of float
        Viscous damping d_i [N m s/rad] of rigid joints (float or per joint).
    joints : sequence of FlexibleJoint or None, optional
        Per joint None (rigid transmission) or a :class:`FlexibleJoint`.
    coupling : str
        "full" or "alternate" (S4's alternate model, used by the S1-form functions and by
        :class:`FlexArmSystem`: see :mod:`flexdyn.flexarm.minimal_form`).
    hub_rotors : str
        ``"link"`` (default: a hub's rotary inertia izz turns with its link) or ``"joint"``
        (it turns with the joint rate, a constant inertia in the minimal coordinates).
    platform : Platform2D, optional
        A moving base (module docstring); None: the fixed ground. Pass ``gravity=None`` for
        an arm in orbit or free-floating.
    orbital_terms : bool
        With a platform in orbit: Hill's (Clohessy-Wiltshire) field, tidal + centrifugal and
        Coriolis, on every link's mass distribution (module docstring); off by default (the
        arm then moves as in an inertial frame, only the platform feels the orbit).
    patches : mapping of int to sequence of Patch, optional
        Bonded piezoelectric patches per flexible link (link index, 0-based -> patches on
        that link's beam, x1 and x2 measured from the link's root along the beam, faces
        "+y" / "-y": bending in the plane of motion; :mod:`flexdyn.beam.piezo` states the sign
        convention). Patches are numbered in link order, then in the order given
        (``n_patches`` in all; ``patch_links`` the link of each, ``patched`` {link:
        PatchedBeam}, ``patch_limits`` (n_patches,) [V] (inf: none), ``patch_capacitances``
        (n_patches,) [F]). See "Piezoelectric patches" in the module docstring.
    patch_depth : float or mapping of int to float, optional
        Host depth along y [m] of the patched links (the faces sit at +/- depth / 2); None:
        the depth of a solid rectangle with the link's EA and EI, sqrt(12 EI / EA).
    patch_structure : bool
        Add each patch's mass and bending stiffness to its link (default); False: the link
        keeps the host's section and the patch mid-plane sits at depth / 2 + t_p / 2 from the
        host axis (:class:`~flexdyn.beam.piezo.PatchedBeam` ``include_stiffness`` and
        ``include_mass``).
    """

    def __init__(self, skeleton: Skeleton | str | Path, flexible: Sequence[int] | None = None, *,
                 method: str = "amm", n_modes: int | Sequence[int] = 2, n_elements: int = 12,
                 carried: str = "mass+inertia", stiffness_scale: float = 1.0,
                 gravity: ArrayLike | None = (0.0, -9.81),
                 modal_damping_ratio: float | Sequence[float] = 0.0,
                 joint_damping: float | Sequence[float] = 0.0,
                 joints: Sequence[FlexibleJoint | None] | None = None,
                 coupling: str = "full", hub_rotors: str = "link",
                 platform: Platform2D | None = None, orbital_terms: bool = False,
                 patches: Mapping[int, Sequence[Patch]] | None = None,
                 patch_depth: float | Mapping[int, float] | None = None,
                 patch_structure: bool = True) -> None:
        sk = skeleton if isinstance(skeleton, Skeleton) else read_skeleton(skeleton)
        self.skeleton = sk
        nj = sk.n
        self.nj = nj
        if method not in ("amm", "fem"):
            raise NonPhysicalError(f"method: expected 'amm' or 'fem', got {method!r}",
                                   name="method", expected=("amm", "fem"), got=method)
        if carried not in ("mass+inertia", "mass", "none"):
            raise NonPhysicalError(f"carried: expected 'mass+inertia', 'mass' or 'none', got "
                                   f"{carried!r}", name="carried",
                                   expected=("mass+inertia", "mass", "none"), got=carried)
        if coupling not in ("full", "alternate"):
            raise NonPhysicalError(f"coupling: expected 'full' or 'alternate', got {coupling!r}",
                                   name="coupling", expected=("full", "alternate"), got=coupling)
        if hub_rotors not in ("link", "joint"):
            raise NonPhysicalError(f"hub_rotors: expected 'link' or 'joint', got {hub_rotors!r}",
                                   name="hub_rotors", expected=("link", "joint"), got=hub_rotors)
        self.hub_rotors = hub_rotors
        self.method, self.carried, self.coupling = method, carried, coupling
        check_positive("stiffness_scale", stiffness_scale)
        if flexible is None:
            flexible = [i for i, lk in enumerate(sk.links) if lk.beam is not None]
        self.flexible = tuple(sorted(set(int(i) for i in flexible)))
        for i in self.flexible:
            if not 0 <= i < nj:
                raise NonPhysicalError(f"flexible: expected link indices 0..{nj - 1}, got {i}",
                                       name="flexible", expected=f"0..{nj - 1}", got=i)
            if sk.links[i].beam is None:
                raise NonPhysicalError(f"flexible: link {sk.links[i].name} has no beam data in "
                                       f"{sk.urdf_path.name}", name="flexible",
                                       expected="<flexdyn_beam>", got=sk.links[i].name)
            if not sk.links[i].is_uniform_rod:
                raise NonPhysicalError(f"link {sk.links[i].name}: a beam needs a uniform-rod "
                                       "inertial (COM at L/2, izz = m L^2/12)", name="inertial",
                                       expected="uniform rod", got=sk.links[i].izz)
        g = np.zeros(2) if gravity is None else np.asarray(gravity, float)
        if g.shape != (2,):
            raise ShapeError(f"gravity: expected shape (2,), got {g.shape}", name="gravity",
                             expected=(2,), got=g.shape)
        self.gravity = g
        joints = [None] * nj if joints is None else list(joints)
        if len(joints) != nj:
            raise ShapeError(f"joints: expected {nj} entries, got {len(joints)}", name="joints",
                             expected=nj, got=len(joints))
        self.joints = tuple(joints)
        self.flex_joints = tuple(i for i, jt in enumerate(joints) if jt is not None)
        self.joint_damping = np.broadcast_to(np.asarray(joint_damping, float), (nj,)).copy()
        n_modes = _per_link("n_modes", n_modes, nj)
        zetas = _per_link("modal_damping_ratio", modal_damping_ratio, nj)
        self.n_modes = tuple(int(n) for n in n_modes)
        self.patch_structure = bool(patch_structure)
        self.patched: dict[int, PatchedBeam] = self._patched_beams(patches, patch_depth,
                                                                   stiffness_scale)
        self.modal_damping_ratio = tuple(float(z) for z in zetas)
        self.n_elements = int(n_elements)

        # ---- bodies -----------------------------------------------------------------------
        x0, y0, yaw0 = sk.base
        if platform is not None and not isinstance(platform, Platform2D):
            raise NonPhysicalError(f"platform: expected a Platform2D or None, got "
                                   f"{type(platform).__name__}", name="platform",
                                   expected="Platform2D", got=type(platform).__name__)
        self.platform = (None if platform is None
                         else platform.with_points({"base": (x0, y0, yaw0)}))
        self.nb = 0 if platform is None else self.platform.nv
        if orbital_terms and (platform is None or platform.orbit_rate is None):
            raise NonPhysicalError("orbital_terms: expected a platform in orbit, got "
                                   + ("a fixed base" if platform is None else "no orbit"),
                                   name="orbital_terms", expected="Platform2D(orbit_rate=n)",
                                   got=None if platform is None else platform.orbit_rate)
        self.orbital_terms = bool(orbital_terms)
        n_orb = self.platform.orbit_rate if orbital_terms else None
        base_name = "ground" if platform is None else self.platform.name
        bodies: list[Body] = [Ground("ground", {"base": (x0, y0, yaw0)})
                              if platform is None else self.platform]
        self.link_names = tuple(f"link{i + 1}" for i in range(nj))
        self.bases: list = [None] * nj
        motor_J, motor_b = [], []
        self.rotor_J = np.zeros(nj)
        for i, lk in enumerate(sk.links):
            hub_m = lk.hub.m if lk.hub else 0.0
            hub_J = lk.hub.izz if lk.hub else 0.0
            jt = joints[i]
            if jt is None and hub_rotors == "joint":  # the hub izz rides on the joint rate
                self.rotor_J[i], hub_J = hub_J, 0.0
            if jt is not None:  # the hub's rotary inertia becomes the motor's (if not given)
                Bm = hub_J if jt.motor_inertia is None else jt.gear_ratio ** 2 * jt.motor_inertia
                if Bm <= 0:
                    raise NonPhysicalError(f"joint {i + 1}: expected a motor inertia (hub izz or "
                                           "motor_inertia), got 0", name="motor_inertia",
                                           expected="> 0", got=Bm)
                if jt.motor_inertia is None:
                    hub_J = 0.0
                motor_J.append(Bm)
                motor_b.append(jt.motor_damping)
            tip_m = lk.tip.m if lk.tip else 0.0
            tip_J = lk.tip.izz if lk.tip else 0.0
            if i in self.flexible:
                props = lk.beam.scaled(stiffness_scale) if stiffness_scale != 1.0 else lk.beam
                cm, cJ = self._carried(i, joints)
                bm, bJ = tip_m + cm, tip_J + cJ
                if carried == "none":
                    bm = bJ = 0.0
                elif carried == "mass":
                    bJ = 0.0
                n = int(n_modes[i])
                pb = self.patched.get(i)
                density = None
                if method == "amm":
                    basis = AnalyticBasis(props, "clamped-free", n, tip_mass=bm, tip_inertia=bJ)
                    if pb is not None and patch_structure:
                        basis = pb.ritz_basis(basis)
                elif pb is not None and patch_structure:
                    beam = pb.fem_beam(int(n_elements), bc="clamped-free")
                    beam.add_point_mass(-1, bm, bJ)
                    basis = FEMBasis(beam, n)
                else:
                    basis = fem_basis(props, "clamped-free", int(n_elements), n, tip_mass=bm,
                                      tip_inertia=bJ)
                if pb is not None and patch_structure:
                    density = pb.line_density
                self.bases[i] = basis
                D = None
                if zetas[i]:
                    D = modal_damping(basis.mass, basis.stiffness, float(zetas[i]))
                fb = FloatingBeam(basis, s_ref=0.0, s_origin=0.0, tip_mass=tip_m,
                                  tip_inertia=tip_J, damping=D, gravity=g,
                                  points={"root": 0.0, "tip": lk.length}, line_density=density)
                bodies.append(HubBeamBody(self.link_names[i], fb, hub_m, hub_J, n_orb))
            else:
                m, cx, Ic = _rigid_link(lk, hub_m, hub_J, tip_m, tip_J)
                link = _RigidLink(self.link_names[i], m, Ic, tuple(g), cx, lk.length)
                if n_orb is not None:
                    # in-plane anisotropy J_aa - J_tt about the centre of mass: the rod is
                    # slender along the link axis, hub and tip bodies isotropic in the plane
                    dJ = (lk.izz + lk.m * (lk.com_x - cx) ** 2 + hub_m * cx ** 2
                          + tip_m * (lk.length - cx) ** 2)
                    link.set_orbit(n_orb, dJ)
                bodies.append(link)
        self.nm = len(motor_J)
        if self.nm:
            bodies.append(MotorBody("motors", motor_J, motor_b))
        atts = []
        prev, prev_pt = base_name, "base"
        for i in range(nj):
            atts.append(Attachment(f"joint{i + 1}", "pin", prev, prev_pt, self.link_names[i],
                                   "root"))
            prev, prev_pt = self.link_names[i], "tip"
        self.asm = Assembly(bodies, atts)
        self.nv = self.asm.nv

        # ---- constant selection rows: theta = G q - off, delta = E_d q, q_m = E_m q ---------
        asm = self.asm
        q0 = np.zeros(asm.nv)
        G = np.zeros((nj, asm.nv))
        for i in range(nj):
            b = asm.by_name[self.link_names[i]]
            s = asm.slices[b.name]
            G[i, s] += b.point_jacobian(q0[s], "root")[2]
            if i > 0:
                bp = asm.by_name[self.link_names[i - 1]]
                sp = asm.slices[bp.name]
                G[i, sp] -= bp.point_jacobian(q0[sp], "tip")[2]
            elif self.nb:
                sp = asm.slices[base_name]
                G[i, sp] -= self.platform.point_jacobian(q0[sp], "base")[2]
        self.G = G
        self.theta_off = np.zeros(nj)
        self.theta_off[0] = yaw0
        d_idx = []
        self.delta_slices: dict[int, slice] = {}
        for i in self.flexible:
            s = asm.slices[self.link_names[i]]
            self.delta_slices[i] = slice(len(d_idx), len(d_idx) + s.stop - s.start - 3)
            d_idx += list(range(s.start + 3, s.stop))
        self.delta_idx = np.asarray(d_idx, dtype=int)
        self.nd = self.delta_idx.size
        self.motor_idx = (np.arange(asm.slices["motors"].start, asm.slices["motors"].stop)
                          if self.nm else np.zeros(0, dtype=int))
        self.base_idx = (np.arange(asm.slices[base_name].start, asm.slices[base_name].stop)
                         if self.nb else np.zeros(0, dtype=int))
        self.n_nu = nj + self.nd + self.nm + self.nb
        S = np.zeros((self.n_nu, asm.nv))
        S[:nj] = G
        S[nj + self.nd + self.nm + np.arange(self.nb), self.base_idx] = 1.0
        S[nj + np.arange(self.nd), self.delta_idx] = 1.0
        S[nj + self.nd + np.arange(self.nm), self.motor_idx] = 1.0
        self.S = S
        # actuated coordinate of each joint in nu (theta_i or its motor), input map E (n_nu, nj)
        E = np.zeros((self.n_nu, nj))
        self.k_joint = np.zeros(nj)
        self.c_joint = np.zeros(nj)
        k = 0
        for i, jt in enumerate(joints):
            if jt is None:
                E[i, i] = 1.0
            else:
                E[nj + self.nd + k, i] = 1.0
                self.k_joint[i], self.c_joint[i] = jt.stiffness, jt.damping
                k += 1
        self.E = E
        # nu-space stiffness / damping of the joints and transmissions (constant)
        self.K_joint = np.zeros((self.n_nu, self.n_nu))
        self.D_joint = np.zeros((self.n_nu, self.n_nu))
        k = 0
        for i, jt in enumerate(joints):
            if jt is None:
                self.D_joint[i, i] = self.joint_damping[i]
                continue
            m = nj + self.nd + k
            for Mx, val in ((self.K_joint, jt.stiffness), (self.D_joint, jt.damping)):
                Mx[i, i] += val
                Mx[m, m] += val
                Mx[i, m] -= val
                Mx[m, i] -= val
            k += 1
        # body-internal elastic / damping blocks in nu (modal K, D; motor damping)
        self.K_body = np.zeros((self.n_nu, self.n_nu))
        self.D_body = np.zeros((self.n_nu, self.n_nu))
        for i in self.flexible:
            fb = asm.by_name[self.link_names[i]].body
            r = nj + np.arange(self.nd)[self.delta_slices[i]]
            self.K_body[np.ix_(r, r)] = fb.K
            if fb.D is not None:
                self.D_body[np.ix_(r, r)] = fb.D
        if self.nm:
            r = nj + self.nd + np.arange(self.nm)
            self.D_body[r, r] = np.asarray(motor_b)
        # hub rotors on the joint rates (hub_rotors = "joint"): constant nu-space inertia
        self.B_rotor = np.zeros((self.n_nu, self.n_nu))
        self.B_rotor[np.arange(nj), np.arange(nj)] = self.rotor_J
        self.has_rotors = bool(np.any(self.rotor_J))
        # patch voltages -> generalised force (constant: the moment pairs act on the modal rows)
        self.patch_links = tuple(i for i in sorted(self.patched)
                                 for _ in self.patched[i].patches)
        self.n_patches = len(self.patch_links)
        Bp = np.zeros((self.nv, self.n_patches))
        lim = np.full(self.n_patches, np.inf)
        k = 0
        for i in sorted(self.patched):
            pb = self.patched[i]
            s = asm.slices[self.link_names[i]]
            m = len(pb.patches)
            Bp[s.start + 3:s.stop, k:k + m] = pb.input_matrix(self.bases[i])
            lim[k:k + m] = [np.inf if p.voltage_limit is None else p.voltage_limit
                            for p in pb.patches]
            k += m
        self._B_patch = Bp
        self.patch_limits = lim
        self.patch_capacitances = np.concatenate(
            [self.patched[i].capacitances for i in sorted(self.patched)] or [np.zeros(0)])
        for a in (self.G, self.S, self.E, self.K_joint, self.D_joint, self.K_body, self.D_body,
                  self.B_rotor, self.rotor_J, self._B_patch, self.patch_limits,
                  self.patch_capacitances):
            a.setflags(write=False)

    # ------------------------------------------------------------------------------------------
    def _patched_beams(self, patches: Mapping[int, Sequence[Patch]] | None,
                       depth: float | Mapping[int, float] | None,
                       stiffness_scale: float) -> dict[int, PatchedBeam]:
        """The :class:`PatchedBeam` of every patched link (validated; module docstring)."""
        out: dict[int, PatchedBeam] = {}
        if not patches:
            return out
        if not isinstance(patches, Mapping):
            raise NonPhysicalError(f"patches: expected a mapping link index -> patches, got "
                                   f"{type(patches).__name__}", name="patches",
                                   expected="Mapping[int, Sequence[Patch]]",
                                   got=type(patches).__name__)
        sk = self.skeleton
        for key, plist in patches.items():
            i = int(key)
            if i != key or not 0 <= i < self.nj:
                raise NonPhysicalError(f"patches: expected link indices 0..{self.nj - 1}, got "
                                       f"{key!r}", name="patches", expected=f"0..{self.nj - 1}",
                                       got=key)
            lk = sk.links[i]
            if i not in self.flexible:
                raise NonPhysicalError(f"patches: link {i} ({lk.name}) is rigid; expected a "
                                       f"flexible link {list(self.flexible)}", name="patches",
                                       expected=list(self.flexible), got=i)
            plist = list(plist)
            if not plist:
                continue
            for k, p in enumerate(plist):
                if not isinstance(p, Patch) or p.plane != "v":
                    raise NonPhysicalError(f"patches[{i}][{k}]: expected a Patch on face '+y' "
                                           f"or '-y' (bending in the plane of motion), got "
                                           f"{p!r}", name="patches",
                                           expected="Patch on '+y' | '-y'", got=repr(p))
                if p.x2 > lk.length * (1.0 + 1e-12):
                    raise NonPhysicalError(f"patches[{i}][{k}]: expected the patch inside link "
                                           f"{lk.name} [0, {lk.length}] m, got [{p.x1}, {p.x2}]",
                                           name="x2", expected=f"<= {lk.length}", got=p.x2)
            props = lk.beam.scaled(stiffness_scale) if stiffness_scale != 1.0 else lk.beam
            d = depth.get(i) if isinstance(depth, Mapping) else depth
            if d is None:
                if props.EA is None:
                    raise NonPhysicalError(f"patch_depth: link {lk.name} gives EI only; "
                                           "expected its depth (patch_depth) or EA and EI "
                                           f"(E, rho, section) in {sk.urdf_path.name}",
                                           name="patch_depth", expected="> 0", got=None)
                d = math.sqrt(12.0 * props.EIz / props.EA)
            check_positive("patch_depth", d)
            out[i] = PatchedBeam(props, plist, depth_y=float(d),
                                 include_stiffness=self.patch_structure,
                                 include_mass=self.patch_structure)
        return out

    def patch_input_matrix(self) -> Array:
        """Generalised force per volt of the patches, B_p (nv, n_patches) [N m / V per unit
        eta]: column k = g_k [phi'(x2) - phi'(x1)] on the modal rows of its link, zero
        elsewhere (the moment pair is self-equilibrated; sign convention of
        :mod:`flexdyn.beam.piezo`). Q = B_p V.

        Returns
        -------
        ndarray, shape (nv, n_patches)
            B_p (read-only).
        """
        return self._B_patch

    def patch_output_matrix(self) -> Array:
        """Sensor charge per assembly coordinate, C_p = B_p^T (n_patches, nv) [C per unit
        eta]: Q_k = g_k [w'(x2) - w'(x1)] (reciprocal patches, :mod:`flexdyn.beam.piezo`).

        Returns
        -------
        ndarray, shape (n_patches, nv)
            C_p.
        """
        return self._B_patch.T

    def patch_charges(self, q: ArrayLike) -> Array:
        """Short-circuit charges Q = C_p q [C] of every patch read as a sensor.

        Parameters
        ----------
        q : array_like, shape (nv,)
            Assembly coordinates [m, rad, per unit eta].

        Returns
        -------
        ndarray, shape (n_patches,)
            Charges [C].
        """
        return self._B_patch.T @ np.asarray(q, float)

    def saturate_voltages(self, V: ArrayLike) -> Array:
        """Voltages (n_patches,) [V] clipped to each patch's ``voltage_limit``.

        Parameters
        ----------
        V : array_like, shape (n_patches,)
            Commanded voltages [V].

        Returns
        -------
        ndarray, shape (n_patches,)
            Applied voltages [V].
        """
        Va = np.asarray(V, float).reshape(-1)
        if Va.shape != (self.n_patches,):
            raise ShapeError(f"voltage: expected shape ({self.n_patches},), got {Va.shape}",
                             name="voltage", expected=(self.n_patches,), got=Va.shape)
        return np.minimum(np.maximum(Va, -self.patch_limits), self.patch_limits)

    def _carried(self, i: int, joints: Sequence) -> tuple[float, float]:
        """Mass [kg] and inertia about joint i+2 (link i's tip) [kg m^2] of everything outboard
        of link i (index 0-based), the chain stretched straight; the rotary inertia of a hub
        that moved to a flexible joint's motor still counts (the rotor sits there)."""
        parts = carried_parts(self, i)
        return (sum(m for m, _, _ in parts), sum(Ic + m * d * d for m, Ic, d in parts))

    def body(self, i: int) -> Body:
        """The assembly body of link i (0-based).

        Parameters
        ----------
        i : int
            Link index (0-based).
        """
        return self.asm.by_name[self.link_names[i]]

    def split_nu(self, nu: ArrayLike) -> tuple[Array, Array, Array]:
        """(theta (nj,), delta (nd,), q_m (nm,)) of nu (n_nu,) (the base coordinates, if
        any, by :meth:`base_of`).

        Parameters
        ----------
        nu : array_like, shape (n_nu,)
            Minimal coordinates (theta (nj,) [rad], delta (nd,), q_m (nm,) [rad], base (nb,)).
        """
        nu = np.asarray(nu, float)
        k = self.nj + self.nd
        return nu[:self.nj], nu[self.nj:k], nu[k:k + self.nm]

    def base_of(self, nu: ArrayLike) -> Array:
        """The platform's coordinates (nb,) in nu (n_nu,): (pitch,) or (x, y, pitch)
        [m, m, rad]; empty on a fixed base.

        Parameters
        ----------
        nu : array_like, shape (n_nu,)
            Minimal coordinates.
        """
        return np.asarray(nu, float)[self.n_nu - self.nb:]

    def nu_of(self, q: ArrayLike) -> Array:
        """Minimal coordinates nu = S q - (theta_off, 0, 0) of the assembly coordinates q.

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Assembly coordinates [m, rad, per unit eta].
        """
        nu = self.S @ np.asarray(q, float)
        nu[:self.nj] -= self.theta_off
        return nu

    def configure(self, nu: ArrayLike, nudot: ArrayLike | None = None
                  ) -> tuple[Array, Array]:
        """Assembly state (q, v) (nv,) with minimal coordinates nu (n_nu,) and rates nudot
        (default 0): the chain is placed root to tip (root_i = tip_{i-1}, angle_i = tip angle
        of the previous body + theta_i), v = T(q) nudot (:mod:`flexdyn.flexarm.minimal_form`).

        Parameters
        ----------
        nu : array_like, shape (n_nu,)
            Minimal coordinates (theta (nj,) [rad], delta (nd,), q_m (nm,) [rad]).
        nudot : array_like, shape (n_nu,), optional
            Rates of the minimal coordinates (default 0).
        """
        nu = np.asarray(nu, float)
        if nu.shape != (self.n_nu,):
            raise ShapeError(f"nu: expected shape ({self.n_nu},), got {nu.shape}", name="nu",
                             expected=(self.n_nu,), got=nu.shape)
        th, de, qm = self.split_nu(nu)
        q = np.zeros(self.nv)
        if self.nb:
            qb = self.base_of(nu)
            q[self.base_idx] = qb
            pose = self.platform.point_pose(qb, "base")
        else:
            pose = np.array(self.skeleton.base, float)
        for i in range(self.nj):
            b = self.body(i)
            s = self.asm.slices[b.name]
            ang = pose[2] + th[i]
            if i in self.flexible:
                qi = np.concatenate([[pose[0], pose[1], ang], de[self.delta_slices[i]]])
            else:
                cx = b.com_x
                qi = np.array([pose[0] + cx * math.cos(ang), pose[1] + cx * math.sin(ang), ang])
            q[s] = qi
            pose = b.point_pose(qi, "tip")
        if self.nm:
            q[self.motor_idx] = qm
        if nudot is None:
            return q, np.zeros(self.nv)
        from flexdyn.flexarm.minimal_form import velocity_map

        nd_ = np.asarray(nudot, float)
        if nd_.shape != (self.n_nu,):
            raise ShapeError(f"nudot: expected shape ({self.n_nu},), got {nd_.shape}",
                             name="nudot", expected=(self.n_nu,), got=nd_.shape)
        return q, velocity_map(self, q) @ nd_

    def joint_force(self, q: Array, v: Array, tau: Array) -> Array:
        """Generalised force Q (nv,) of the joint torques tau (nj,) [N m], the joint damping and
        the flexible transmissions (module docstring).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Assembly coordinates [m, rad, per unit eta].
        v : ndarray, shape (nv,)
            Assembly velocities.
        tau : ndarray, shape (nj,)
            Link-side joint torques [N m].
        """
        th = self.G @ q - self.theta_off
        thd = self.G @ v
        Q = np.zeros(self.nv)
        tj = tau - self.joint_damping * thd
        if self.nm:
            k = 0
            for i in self.flex_joints:
                mi = self.motor_idx[k]
                tt = self.k_joint[i] * (q[mi] - th[i]) + self.c_joint[i] * (v[mi] - thd[i])
                Q[mi] += tau[i] - tt
                tj[i] = tt
                k += 1
        Q += self.G.T @ tj
        return Q

    def spring_energy(self, q: Array) -> float:
        """Potential energy of the joint springs sum k (q_m - theta)^2 / 2 [J].

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Assembly coordinates [m, rad, per unit eta].
        """
        if not self.nm:
            return 0.0
        th = self.G @ q - self.theta_off
        d = q[self.motor_idx] - th[list(self.flex_joints)]
        return 0.5 * float(d @ (self.k_joint[list(self.flex_joints)] * d))

    def joint_dissipation(self, q: Array, v: Array) -> float:
        """Power dissipated in the joints [W]: rigid joints d thetadot^2, transmissions
        c (qdot_m - thetadot)^2 (motor damping is the motors body's).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Assembly coordinates [m, rad, per unit eta].
        v : ndarray, shape (nv,)
            Assembly velocities.
        """
        thd = self.G @ v
        p = 0.0
        k = 0
        for i, jt in enumerate(self.joints):
            if jt is None:
                p += self.joint_damping[i] * thd[i] ** 2
            else:
                p += jt.damping * (v[self.motor_idx[k]] - thd[i]) ** 2
                k += 1
        return float(p)

    def energies(self, q: Array, v: Array) -> tuple[float, float, float]:
        """(kinetic, potential incl. joint springs, dissipation power) [J, J, W].

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Assembly coordinates [m, rad, per unit eta].
        v : ndarray, shape (nv,)
            Assembly velocities.
        """
        T, V, P = planar.energies(self.asm, q, v)
        if self.has_rotors:
            thd = self.G @ np.asarray(v, float)
            T += 0.5 * float(thd @ (self.rotor_J * thd))
        return T, V + self.spring_energy(q), P + self.joint_dissipation(q, v)

    def accelerations(self, q: Array, v: Array, tau: ArrayLike) -> tuple[Array, Array]:
        """(a (nv,), lam (nc,)) of the assembly under joint torques tau (nj,) [N m]
        (coupling "full"; the alternate model lives in :mod:`flexdyn.flexarm.minimal_form`).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Assembly coordinates [m, rad, per unit eta].
        v : ndarray, shape (nv,)
            Assembly velocities.
        tau : array_like, shape (nj,)
            Link-side joint torques [N m].
        """
        tau = np.asarray(tau, float)
        return planar.constrained_dynamics(self.asm, q, v, self.joint_force(q, v, tau))

    def tip_deflections(self, q: Array) -> Array:
        """Tip deflection v_i(L_i) [m] of each link in its root frame (0 for rigid links).

        Parameters
        ----------
        q : ndarray, shape (nv,)
            Assembly coordinates [m, rad, per unit eta].
        """
        out = np.zeros(self.nj)
        for i in self.flexible:
            fb = self.body(i).body
            s = self.asm.slices[self.link_names[i]]
            out[i] = float(fb.station("tip").phi_v[0] @ q[s][3:])
        return out


class _RigidLink(RigidBody2D):
    """RigidBody2D of a rigid link whose points are "root" and "tip" (offsets from the COM)."""

    def __init__(self, name: str, m: float, inertia: float, gravity: tuple, com_x: float,
                 length: float) -> None:
        super().__init__(name, m, inertia, gravity)
        object.__setattr__(self, "com_x", com_x)
        object.__setattr__(self, "_named", {"root": (-com_x, 0.0), "tip": (length - com_x, 0.0)})
        object.__setattr__(self, "orbit_rate", None)
        object.__setattr__(self, "axial_excess", 0.0)

    def set_orbit(self, n: float, axial_excess: float) -> None:
        """Switch on Hill's field (orbit rate n [rad/s]) with the in-plane second-moment
        excess J_aa - J_tt [kg m^2] about the centre of mass (a along the link): force
        m (3 n^2 x + 2 n ydot, -2 n xdot), moment -3 n^2 (J_aa - J_tt) sin(theta) cos(theta),
        potential -3/2 n^2 (m x^2 + (J_aa - J_tt) cos^2(theta)).

        Parameters
        ----------
        n : float
            Orbit rate [rad/s].
        axial_excess : float
            J_aa - J_tt [kg m^2].
        """
        object.__setattr__(self, "orbit_rate", float(n))
        object.__setattr__(self, "axial_excess", float(axial_excess))

    def bias(self, q, v):
        b = super().bias(q, v)
        n = self.orbit_rate
        if n is not None:
            m = self.m
            b[0] -= m * (3.0 * n * n * q[0] + 2.0 * n * v[1])
            b[1] += m * 2.0 * n * v[0]
            b[2] += 3.0 * n * n * self.axial_excess * math.sin(q[2]) * math.cos(q[2])
        return b

    def potential_energy(self, q):
        V = super().potential_energy(q)
        n = self.orbit_rate
        if n is not None:
            V -= 1.5 * n * n * (self.m * q[0] ** 2 + self.axial_excess * math.cos(q[2]) ** 2)
        return V

    def resolve_point(self, point):
        return self._named.get(point, point) if isinstance(point, str) else point

    def check_point(self, point):
        if isinstance(point, str) and point not in self._named:
            raise NonPhysicalError(f"{self.name}: unknown point {point!r}", name="point",
                                   expected=list(self._named), got=point)

    def point_pose(self, q, point):
        return super().point_pose(q, self.resolve_point(point))

    def point_jacobian(self, q, point):
        return super().point_jacobian(q, self.resolve_point(point))

    def point_bias(self, q, v, point):
        return super().point_bias(q, v, self.resolve_point(point))


def _rigid_link(lk: LinkSpec, hub_m: float, hub_J: float, tip_m: float, tip_J: float
                ) -> tuple[float, float, float]:
    """Mass [kg], COM along the link [m] and centroidal izz [kg m^2] of rod + hub + tip body."""
    parts = [(lk.m, lk.izz, lk.com_x), (hub_m, hub_J, 0.0), (tip_m, tip_J, lk.length)]
    m = sum(p[0] for p in parts)
    cx = sum(p[0] * p[2] for p in parts) / m
    Ic = sum(p[1] + p[0] * (p[2] - cx) ** 2 for p in parts)
    return m, cx, Ic


class FlexArmSystem:
    """A :class:`FlexArm` under joint torques, for :func:`flexdyn.sim.integrators.integrate`.

    State x = (q, v, W_in, W_diss) (2 nv + 2); ``torque(t, q, v) -> (nj,)`` link-side joint
    torques [N m] (None: passive). W_in' = Q_tau . v with Q_tau = E-mapped torques (the power
    of the inputs alone), W_diss' = modal + motor + joint dissipation, integrated as states of
    their own. With ``coupling="alternate"`` the accelerations come from the alternate S1-form
    model (:func:`flexdyn.flexarm.minimal_form.alternate_accelerations`). ``project`` keeps the pin
    residuals at round-off (after every step). Channels: q, v, theta, thetadot, delta, tau,
    tip_deflection, kinetic_energy, potential_energy, work_in, work_diss, residual_m.

    On a moving base (``arm.platform``) ``base_moment(t, q, v) -> float`` is the pitch control
    moment u [N m] on the platform (its power u pitchdot enters W_in), and the channels add
    base (the platform's coordinates), pitch, pitch_rate, base_moment and momentum
    (p_x, p_y [kg m/s], angular momentum about the system's centre of mass [kg m^2/s], world
    axes; :func:`flexdyn.flexarm.moving_base.momentum`). In orbit the kinetic energy is relative
    to the orbiting frame and the potential includes the gravity-gradient and centrifugal
    terms: kinetic + potential is the Jacobi integral.

    Patch voltages (an arm with ``n_patches`` > 0): ``voltage(t, x) -> (n_patches,)`` [V] is
    saturated at each patch's limit (:meth:`FlexArm.saturate_voltages`) and acts as B_p V;
    its power V . (B_p^T v) = V . dQ/dt (the electrical work delivered to the structure)
    enters W_in, so the energy balance books it. A law with a ``latch(t, x)`` method (e.g.
    :class:`flexdyn.control.sampled.ZeroOrderHold`) is latched in :meth:`begin_step`. The
    channels add voltage (applied) and charge (n_patches,).

    Parameters
    ----------
    arm : FlexArm
        The arm.
    torque : callable, optional
        ``torque(t, q, v) -> (nj,)`` link-side joint torques [N m]; None: passive.
    projection : bool
        Project onto the pin constraints after every step.
    base_moment : callable, optional
        ``base_moment(t, q, v) -> float`` pitch control moment on the platform [N m]; None:
        none. Only with a platform.
    voltage : callable, optional
        ``voltage(t, x) -> (n_patches,)`` patch voltages [V] (x the state); None: every
        patch short-circuited (V = 0). Only on an arm with patches.
    """

    def __init__(self, arm: FlexArm, torque: Callable | None = None,
                 projection: bool = True, base_moment: Callable | None = None,
                 voltage: Callable | None = None) -> None:
        self.arm = arm
        self.torque = torque
        self.projection = projection
        if base_moment is not None and not arm.nb:
            raise NonPhysicalError("base_moment: expected an arm on a platform, got a fixed "
                                   "base", name="base_moment", expected="platform",
                                   got="fixed base")
        self.base_moment = base_moment
        if voltage is not None and not arm.n_patches:
            raise NonPhysicalError("voltage: expected an arm with piezoelectric patches, got "
                                   "none", name="voltage", expected="FlexArm(patches=...)",
                                   got=None)
        self.voltage = voltage
        self.units = {"q": "rad|m", "v": "rad/s|m/s", "theta": "rad", "thetadot": "rad/s",
                      "delta": "modal", "tau": "N m", "tip_deflection": "m",
                      "kinetic_energy": "J", "potential_energy": "J", "work_in": "J",
                      "work_diss": "J", "residual_m": "m"}
        if arm.nb:
            self._pitch = int(arm.base_idx[arm.platform.pitch_index])
            self.units.update({"base": "m|rad", "pitch": "rad", "pitch_rate": "rad/s",
                               "base_moment": "N m", "momentum": "kg m/s|kg m^2/s"})
        if arm.n_patches:
            self.units.update({"voltage": "V", "charge": "C"})
        self._zero = np.zeros(arm.nj)
        self._zero_v = np.zeros(arm.n_patches)

    def initial_state(self, nu: ArrayLike, nudot: ArrayLike | None = None) -> Array:
        """State x0 (2 nv + 2,) of the arm placed at the minimal coordinates nu with rates
        nudot (:meth:`FlexArm.configure`), zero work.

        Parameters
        ----------
        nu : array_like, shape (n_nu,)
            Minimal coordinates (theta (nj,) [rad], delta (nd,), q_m (nm,) [rad]).
        nudot : array_like, shape (n_nu,), optional
            Rates of the minimal coordinates (default 0).
        """
        q, v = self.arm.configure(nu, nudot)
        return np.concatenate([q, v, [0.0, 0.0]])

    def split(self, x: Array) -> tuple[Array, Array]:
        """Views (q (nv,), v (nv,)) of the state ``x``.

        Parameters
        ----------
        x : ndarray, shape (2 nv + 2,)
            State (q, v, W_in, W_diss).
        """
        n = self.arm.nv
        return x[:n], x[n:2 * n]

    def _tau(self, t: float, q: Array, v: Array) -> Array:
        return self._zero if self.torque is None else np.asarray(self.torque(t, q, v), float)

    def _volts(self, t: float, x: Array) -> Array:
        """Applied (saturated) patch voltages (n_patches,) [V]."""
        if self.voltage is None:
            return self._zero_v
        return self.arm.saturate_voltages(self.voltage(t, x))

    def _u(self, t: float, q: Array, v: Array) -> float:
        return 0.0 if self.base_moment is None else float(self.base_moment(t, q, v))

    def begin_step(self, t: float, x: Array) -> None:
        """Zero-order hold: a sampled controller inside ``torque`` latches its command here.

        Parameters
        ----------
        t : float
            Time at the start of the step [s].
        x : ndarray, shape (2 nv + 2,)
            State (q, v, W_in, W_diss).
        """
        latch = getattr(self.torque, "latch", None)
        if latch is not None:
            latch(t, *self.split(x))
        latch = getattr(self.voltage, "latch", None)
        if latch is not None:
            latch(t, x)

    def rhs(self, t: float, x: Array) -> Array:
        """State derivative dx/dt (coupling "full": constrained assembly dynamics;
        "alternate": the S1-form model).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (2 nv + 2,)
            State (q, v, W_in, W_diss).
        """
        arm = self.arm
        q, v = self.split(x)
        tau = self._tau(t, q, v)
        u = self._u(t, q, v) if arm.nb else 0.0
        Qv = None
        if self.voltage is not None:
            Qv = arm.patch_input_matrix() @ self._volts(t, x)
        if Qv is not None and arm.coupling != "full":
            raise NonPhysicalError("voltage: the alternate coupling takes joint torques only",
                                   name="voltage", expected="coupling 'full'",
                                   got=arm.coupling)
        if arm.coupling == "full" and not arm.has_rotors:
            Q = arm.joint_force(q, v, tau)
            if u:
                Q[self._pitch] += u
            if Qv is not None:
                Q += Qv
            a, _ = planar.constrained_dynamics(arm.asm, q, v, Q)
        elif u:
            raise NonPhysicalError("base_moment: the minimal-form paths (joint-rate rotors, "
                                   "alternate coupling) take joint torques only",
                                   name="base_moment", expected="coupling 'full', no rotors",
                                   got=(arm.coupling, arm.hub_rotors))
        elif arm.coupling == "full":  # joint-rate rotors: the null-space form (minimal_form)
            from flexdyn.flexarm.minimal_form import flexible_arm_terms

            st = flexible_arm_terms(arm, q, v)
            f = st.E @ tau + st.rhs
            if Qv is not None:
                f = f + st.T.T @ Qv
            a = st.T @ np.linalg.solve(st.B, f) + st.a0
        else:
            from flexdyn.flexarm.minimal_form import alternate_accelerations

            a = alternate_accelerations(arm, q, v, tau)
        p_in = float(tau @ (arm.E.T @ (arm.S @ v))) + (u * float(v[self._pitch]) if u else 0.0)
        if Qv is not None:
            p_in += float(Qv @ v)
        p_diss = planar.dissipation_power(arm.asm, q, v) + arm.joint_dissipation(q, v)
        return np.concatenate([v, a, [p_in, p_diss]])

    def project(self, t: float, x: Array) -> Array:
        """The state projected onto the pins (when ``projection`` is on; else ``x``).

        Parameters
        ----------
        t : float
            Time at the end of the step [s].
        x : ndarray, shape (2 nv + 2,)
            State (q, v, W_in, W_diss).
        """
        if not self.projection:
            return x
        q, v = self.split(x)
        q2, v2 = planar.project(self.arm.asm, q, v)
        if q2 is q and v2 is v:
            return x
        return np.concatenate([q2, v2, x[2 * self.arm.nv:]])

    def outputs(self, t: float, x: Array) -> dict[str, Array]:
        """Recorded channels at one state (see the class docstring).

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (2 nv + 2,)
            State (q, v, W_in, W_diss).
        """
        arm = self.arm
        q, v = self.split(x)
        T, V, _ = arm.energies(q, v)
        phi, _, _ = planar.constraints(arm.asm, q)
        nu, nud = arm.nu_of(q), arm.S @ v
        n = 2 * arm.nv
        out = {"q": q.copy(), "v": v.copy(), "theta": nu[:arm.nj], "thetadot": nud[:arm.nj],
               "delta": nu[arm.nj:arm.nj + arm.nd], "tau": self._tau(t, q, v).copy(),
               "tip_deflection": arm.tip_deflections(q),
               "kinetic_energy": np.array(T), "potential_energy": np.array(V),
               "work_in": np.array(x[n]), "work_diss": np.array(x[n + 1]),
               "residual_m": np.array(np.max(np.abs(phi), initial=0.0))}
        if arm.n_patches:
            out["voltage"] = self._volts(t, x).copy()
            out["charge"] = arm.patch_charges(q)
        if arm.nb:
            from flexdyn.flexarm.moving_base import momentum

            mo = momentum(arm, q, v)
            out.update({"base": q[arm.base_idx].copy(), "pitch": np.array(q[self._pitch]),
                        "pitch_rate": np.array(v[self._pitch]),
                        "base_moment": np.array(self._u(t, q, v)),
                        "momentum": np.array([mo.linear[0], mo.linear[1], mo.angular_com])})
        return out
