"""Object-space (cooperative closed-chain) model of two non-redundant planar arms rigidly holding
one rigid object, and the load distribution with a specified internal wrench.

Source: S0 eq. (12)-(13) (slow, rigid-object subsystem) and S3 (rigid beam); the derivation
below follows the standard closed-chain reduction (Siciliano et al., *Robotics: Modelling,
Planning and Control*, 2009, sec. 7.8 and 7.11 on operational-space dynamics; Siciliano and
Khatib (eds.), *Springer Handbook of Robotics*, 2016, ch. 39 "Cooperative manipulation":
grasp matrix, internal forces). All quantities SI, world frame, motion in the world x-y plane.

Coordinates and kinematics
--------------------------
Object pose X = (x0, y0, theta) (m, m, rad) of a frame at the object's CENTRE OF MASS (S0: the
beam midpoint). Grasp i (i = 1, 2) sits at offset p_i (object frame, m) with angle offset phi_i:
its world pose is g_i(X) = (x0, y0) + Rot(theta) p_i, theta + phi_i. The end-effector frame of
arm i (:attr:`ArmModel.ee_frame`, "ee" for ``s0_arm``) is welded there: its planar pose
(:func:`flexdyn.rigid.arm.planar_pose`) equals g_i(X). With r_i = Rot(theta) p_i (world)::

    e_i_dot = R_i(X) Xd,   R_i = [[1, 0, -r_iy], [0, 1, r_ix], [0, 0, 1]],   R = [R_1; R_2] (6x3)
    Rd_i Xd = (-thetad^2 r_ix, -thetad^2 r_iy, 0)            (centripetal; Rd = dR/dt)

Each arm is planar 3R (3x3 planar Jacobian J_i, rows x, y, theta_z, invertible away from
singularities), so qd_i = J_i^-1 R_i Xd. Stacked: q = (q_1, q_2) (6,), J = blkdiag(J_1, J_2),
M_m = blkdiag(M_1, M_2), n_m = (nle_1, nle_2) = C_m qd + G_m, b = (Jd_1 qd_1, Jd_2 qd_2).

Wrenches (sign convention)
--------------------------
f_o = (F_1x, F_1y, M_1, F_2x, F_2y, M_2) (6,) (N, N, N m) is the wrench that the arms apply ON THE
OBJECT at the grasp points (forces in world axes, moments about z). The wrench of the object on
arm i (S0's f_i) is f_i = -f_io (Newton's third law). Arm i (S0 eq. 3):
M_i qdd_i + C_i qd_i + G_i = tau_i + J_i^T f_i = tau_i - J_i^T f_io.
Object (Newton-Euler about its centre of mass; no velocity terms for a planar rigid body there):
M_o Xdd + G_o = W f_o, with M_o = diag(m, m, I), G_o = -m (g_x, g_y, 0) (= (0, m g, 0) for
gravity (0, -g, 0), S3's G_rd), and the GRASP MATRIX W = R^T (3x6): the net force is
F_1 + F_2 and the net moment about the centre of mass is M_1 + M_2 + r_1 x F_1 + r_2 x F_2.

Object-space model (S0 eq. 12-13)
---------------------------------
Eliminating f_o with qdd = J^-1 (R Xdd + Rd Xd - b) and A = J^-1 R (so A^T = R^T J^-T)::

    M_cr Xdd + c_cr + G_cr = U_cr
    M_cr = A^T M_m A + M_o,                      G_cr = A^T G_m + G_o,
    c_cr = A^T (M_m J^-1 (Rd Xd - b) + C_m qd) = C_cr Xd,
    C_cr = A^T (M_m d/dt(J^-1) R + M_m J^-1 Rd + C_m A),  d/dt(J^-1) = -J^-1 Jd J^-1,
    U_cr = A^T tau = R^T J^-T tau.

:func:`terms` returns the BIAS VECTOR c_cr = C_cr Xd (what the computed-torque law needs);
:func:`coriolis_matrix` returns the matrix C_cr (with Jd from Pinocchio's Jacobian time
variation); with the Christoffel C_m of Pinocchio, d/dt M_cr - 2 C_cr is skew-symmetric.

Load distribution and internal wrench
-------------------------------------
For the motion Xdd produced by U (``M_cr Xdd = U - c_cr - G_cr``) the object needs the net wrench
U_o = M_o Xdd + G_o = W f_o. Every solution is f_o = W^+ U_o + N t with

* W^+ = Q^-1 W^T (W Q^-1 W^T)^-1, the pseudo-inverse weighted by Q = diag(1, 1, 1/L_c^2, 1, 1,
  1/L_c^2): the norm minimised is sum_i |F_i|^2 + (M_i / L_c)^2, all terms in N^2. Moments are
  divided by a characteristic length (default: the grasp distance |p_2 - p_1|) so that the
  norm is independent of the unit system and a moment counts like the force couple M / L_c
  across the grasp span that gives the same net moment; without it the choice of metres
  versus millimetres would change the "minimum-norm" solution;
* N (6x3) a basis of null(W): the INTERNAL wrench t = (t_tension [N], t_shear [N],
  t_bending [N m]). With e the unit vector from grasp 1 to grasp 2 (world), n = Rot(90 deg) e
  and l = |p_2 - p_1|: tension puts -t0 e at grasp 1 and +t0 e at grasp 2 (t0 > 0 stretches
  the object); shear puts -t1 n / +t1 n with moments -t1 l / 2 at both grasps; bending puts
  moments -t2 / +t2. The columns are Q-orthogonal to each other and to range(W^+), so
  t = (N^T Q N)^-1 N^T Q f_o (:func:`internal_wrench`) and internal = 0 means the grasp
  wrenches have no squeezing component.

Joint torques (:func:`distribute`), exact for the closed chain (consistent with
:func:`accelerations`, which then returns the Xdd above and whose grasp wrenches
(:func:`grasp_wrenches`) are exactly f_o)::

    tau = M_m qdd + n_m + J^T f_o,   qdd = A Xdd + J^-1 (Rd Xd - b)

(arm by arm: tau_i = M_i qdd_i + C_i qd_i + G_i - J_i^T f_i with f_i = -f_io). Indeed
A^T tau = A^T (M_m qdd + n_m) + W f_o = M_cr Xdd + c_cr + G_cr = U.

Implementation: every arm quantity comes from the given :class:`~flexdyn.rigid.arm.ArmModel`
through Pinocchio (``computeFrameJacobian``, ``crba``, ``computeGeneralizedGravity``,
``nonLinearEffects``, classical frame acceleration), the two 3x3 systems are solved as one
block-diagonal LU (LAPACK ``dgesv`` / ``dgetrs``), whose diagonal gives det J_i for the
singularity check (:class:`~flexdyn.errors.SingularConfigurationError` when
|det J_i| < ``det_tol``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from flexdyn.errors import (
    FlexdynError,
    NonPhysicalError,
    ShapeError,
    SingularConfigurationError,
    UnreachablePoseError,
    check_positive,
)
from flexdyn.rigid.arm import ArmData, ArmModel, _as_vector, _readonly
from flexdyn.rigid.ik import ik_planar_3r, solve_ik

__all__ = [
    "DualArmLayout",
    "Grasp",
    "ObjectSpaceData",
    "ObjectSpaceModel",
    "accelerations",
    "closure_residual",
    "coriolis_matrix",
    "distribute",
    "generalized_force",
    "grasp_map",
    "grasp_map_rate",
    "grasp_matrix",
    "grasp_poses",
    "grasp_wrenches",
    "internal_basis",
    "internal_wrench",
    "jacobian_determinants",
    "joint_accelerations",
    "joint_configuration",
    "joint_velocity",
    "max_internal_force_n",
    "object_accelerations",
    "object_pose",
    "object_velocity",
    "terms",
    "weighted_pinv",
    "workspace_margin",
]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_ROWS = np.array([0, 1, 5])
_BLOCKS = (slice(0, 3), slice(3, 6))
_GEOM_TOL = 1e-12  # structure test of the closed-form 3R kinematics (placements, axes)

_jac = pin.computeFrameJacobian
_crba = pin.crba
_grav = pin.computeGeneralizedGravity
_nle = pin.nonLinearEffects
_fk = pin.forwardKinematics
_cacc = pin.getFrameClassicalAcceleration
_dgesv = lapack.dgesv
_dgetrs = lapack.dgetrs
_dposv = lapack.dposv


# --------------------------------------------------------------------------------------------
# descriptions
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Grasp:
    """Where an arm holds the object: ``offset`` p_i = (px, py) (m) in the OBJECT frame and
    ``angle`` phi_i (rad) = end-effector angle minus object angle."""

    offset: tuple[float, float]
    angle: float = 0.0


@dataclass(frozen=True, slots=True)
class DualArmLayout:
    """Placement of two planar arms in the world: ``bases`` ((x, y, yaw), (x, y, yaw)) (m, m,
    rad; yaw about world z) and the elbow branch of each arm for :func:`ik_planar_3r`
    (``"up"``: elbow on the counter-clockwise side of the shoulder-to-wrist line)."""

    bases: tuple[tuple[float, float, float], tuple[float, float, float]]
    elbows: tuple[str, str]

    def base_se3(self, i: int) -> pin.SE3:
        """Base placement of arm ``i`` (0 or 1) as a ``pin.SE3``."""
        x, y, yaw = self.bases[i]
        return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw), np.array([x, y, 0.0]))


def _grasp(g: Any, k: int) -> Grasp:
    if isinstance(g, Grasp):
        off, ang = g.offset, g.angle
    else:
        try:
            vals = [float(v) for v in g]
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"grasps[{k}]: expected a Grasp or (px, py[, angle]), got {g!r}",
                             name=f"grasps[{k}]", expected="Grasp", got=repr(g)) from exc
        if len(vals) not in (2, 3):
            raise ShapeError(f"grasps[{k}]: expected (px, py) or (px, py, angle), got {g!r}",
                             name=f"grasps[{k}]", expected="2 or 3 numbers", got=len(vals))
        off, ang = (vals[0], vals[1]), (vals[2] if len(vals) == 3 else 0.0)
    o = _as_vector(off, 2, f"grasps[{k}].offset")
    a = float(_as_vector([ang], 1, f"grasps[{k}].angle")[0])
    return Grasp((float(o[0]), float(o[1])), a)


def closed_form_3r(arm: ArmModel) -> tuple[tuple[float, float, float], float, float, float
                                             ] | None:
    """((l1, l2, l3), x_b, y_b, yaw) if ``arm`` is a standard planar 3R chain (joint axes +z,
    links along the joint frames' x axes, ee on link 3's x axis), else None."""
    m = arm.model
    if m.njoints != 4 or list(m.parents) != [0, 0, 1, 2]:
        return None
    if m.frames[arm.ee_frame_id].parentJoint != 3:
        return None
    if not np.allclose(arm._planar_w[arm.ee_frame_id], 1.0, rtol=0.0, atol=_GEOM_TOL):
        return None
    base = m.jointPlacements[1]
    Rb = base.rotation
    if abs(Rb[2, 2] - 1.0) > _GEOM_TOL:
        return None
    lengths = []
    for pl in (m.jointPlacements[2], m.jointPlacements[3], m.frames[arm.ee_frame_id].placement):
        t = pl.translation
        if (np.abs(pl.rotation - np.eye(3)).max() > _GEOM_TOL or abs(t[1]) > _GEOM_TOL
                or abs(t[2]) > _GEOM_TOL or t[0] <= 0.0):
            return None
        lengths.append(float(t[0]))
    yaw = math.atan2(Rb[1, 0], Rb[0, 0])
    return (lengths[0], lengths[1], lengths[2]), float(base.translation[0]), float(
        base.translation[1]), yaw


class ObjectSpaceModel:
    """Immutable description of two planar 3-DOF arms rigidly holding one rigid object.

    Parameters
    ----------
    arms:
        Two :class:`~flexdyn.rigid.arm.ArmModel` (planar, nq = nv = 3, the same world gravity);
        their end-effector frames (:attr:`ArmModel.ee_frame`) are welded to the grasps.
    grasps:
        Two :class:`Grasp` (or (px, py[, angle]) tuples), object frame, m and rad.
    object_mass, object_inertia:
        m (kg) and the centroidal moment of inertia about z, I (kg m^2); the object frame is at
        the centre of mass. S3: I = m L^2 / 12 for a slender beam.
    elbows:
        Default elbow branch of each arm for :func:`joint_configuration`.
    characteristic_length:
        L_c (m) of the wrench weighting (module docstring); default |p_2 - p_1|.
    det_tol:
        |det J_i| (m^2 for 3R arms) below which a configuration counts as singular.

    Attributes: arms, grasps, mass, inertia, elbows, characteristic_length, det_tol, gravity
    (3,), M_o (3, 3), G_o (3,), grasp_distance (m), ik (per arm: closed-form 3R data or None).
    """

    __slots__ = ("arms", "grasps", "mass", "inertia", "elbows", "characteristic_length",
                 "det_tol", "gravity", "M_o", "G_o", "grasp_distance", "ik", "_p", "_phi",
                 "_fids", "_q_weight", "_dp", "_frozen")

    def __init__(self, arms: Sequence[ArmModel], grasps: Sequence[Grasp | Sequence[float]],
                 object_mass: float, object_inertia: float, *,
                 elbows: tuple[str, str] = ("up", "down"),
                 characteristic_length: float | None = None, det_tol: float = 1e-6) -> None:
        s = object.__setattr__
        arms = tuple(arms)
        if len(arms) != 2:
            raise ShapeError(f"arms: expected 2 ArmModel, got {len(arms)}", name="arms",
                             expected=2, got=len(arms))
        for k, a in enumerate(arms):
            if not isinstance(a, ArmModel):
                raise ShapeError(f"arms[{k}]: expected an ArmModel, got {type(a).__name__}",
                                 name=f"arms[{k}]", expected="ArmModel", got=type(a).__name__)
            if a.nq != 3 or a.nv != 3:
                raise ShapeError(f"arms[{k}] ({a.name}): expected a non-redundant planar arm with "
                                 f"nq = nv = 3, got nq = {a.nq}, nv = {a.nv}", name=f"arms[{k}]",
                                 expected=(3, 3), got=(a.nq, a.nv))
            if not a.is_planar:
                raise NonPhysicalError(f"arms[{k}] ({a.name}): expected every joint revolute about"
                                       f" world z (is_planar), got a non-planar arm",
                                       name=f"arms[{k}]", expected="planar", got="non-planar")
        if not np.allclose(arms[0].gravity, arms[1].gravity, rtol=0.0, atol=1e-12):
            raise NonPhysicalError(f"arms: expected the same world gravity, got "
                                   f"{arms[0].gravity.tolist()} and {arms[1].gravity.tolist()}",
                                   name="gravity", expected=arms[0].gravity.tolist(),
                                   got=arms[1].gravity.tolist())
        grasps = tuple(grasps)
        if len(grasps) != 2:
            raise ShapeError(f"grasps: expected 2, got {len(grasps)}", name="grasps",
                             expected=2, got=len(grasps))
        gr = tuple(_grasp(g, k) for k, g in enumerate(grasps))
        m = check_positive("object_mass", object_mass)
        inertia = check_positive("object_inertia", object_inertia)
        elbows = tuple(elbows)
        if len(elbows) != 2 or any(e not in ("up", "down") for e in elbows):
            raise FlexdynError(f"elbows: expected two of 'up'/'down', got {elbows!r}",
                               name="elbows", expected=("up", "down"), got=elbows)
        p = np.array([g.offset for g in gr], dtype=np.float64)
        dp = p[1] - p[0]
        dist = float(math.hypot(dp[0], dp[1]))
        if not dist > 0.0:
            raise NonPhysicalError(f"grasps: expected two distinct grasp points, got both at "
                                   f"{p[0].tolist()}", name="grasps", expected="distinct",
                                   got=p[0].tolist())
        lc = dist if characteristic_length is None else check_positive(
            "characteristic_length", characteristic_length)
        det_tol = check_positive("det_tol", det_tol)
        g = np.array(arms[0].gravity, dtype=np.float64)

        s(self, "arms", arms)
        s(self, "grasps", gr)
        s(self, "mass", m)
        s(self, "inertia", inertia)
        s(self, "elbows", elbows)
        s(self, "characteristic_length", lc)
        s(self, "det_tol", det_tol)
        s(self, "gravity", _readonly(g))
        s(self, "M_o", _readonly(np.diag([m, m, inertia])))
        s(self, "G_o", _readonly([-m * g[0], -m * g[1], 0.0]))
        s(self, "grasp_distance", dist)
        s(self, "ik", tuple(closed_form_3r(a) for a in arms))
        s(self, "_p", _readonly(p))
        s(self, "_phi", _readonly([gr[0].angle, gr[1].angle]))
        s(self, "_fids", (arms[0].ee_frame_id, arms[1].ee_frame_id))
        s(self, "_q_weight", _readonly([1.0, 1.0, lc * lc, 1.0, 1.0, lc * lc]))  # Q^-1
        s(self, "_dp", _readonly(dp / dist))
        s(self, "_frozen", True)

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"ObjectSpaceModel is immutable: cannot set {key!r}")

    def __delattr__(self, key: str) -> None:
        raise AttributeError(f"ObjectSpaceModel is immutable: cannot delete {key!r}")

    def __repr__(self) -> str:
        return (f"ObjectSpaceModel(arms=({self.arms[0].name!r}, {self.arms[1].name!r}), "
                f"mass={self.mass:g}, inertia={self.inertia:g}, grasp_distance="
                f"{self.grasp_distance:g})")

    def create_data(self) -> ObjectSpaceData:
        """New work data (one per thread / simulation)."""
        return ObjectSpaceData(self)


class ObjectSpaceData:
    """Work arrays of an :class:`ObjectSpaceModel`, allocated once.

    After any evaluation (:func:`terms`, :func:`accelerations`, :func:`distribute`, ...) it holds
    the last state's intermediate results: ``X``, ``Xd`` (3,), ``q``, ``qd`` (6,), ``J``
    (6, 6) block-diagonal planar Jacobian, ``A`` = J^-1 R (6, 3), ``a0`` = J^-1 (Rd Xd - b) (6,),
    ``Mx`` (6, 8) = [M_m | n_m | G_m], ``Mcr`` (3, 3), ``cg`` = c_cr + G_cr - G_o (3,),
    ``Garm`` = A^T G_m (3,), ``dets`` (2,) det J_i, ``JX`` (3, 6) the chord Jacobian (chord
    evaluations only). Treat them as read-only.
    """

    __slots__ = ("arm_data", "pdata", "J", "Mx", "H", "R", "rhs", "A", "a0", "lu", "piv", "X",
                 "Xd", "q", "qd", "Mcr", "cg", "Garm", "dets", "a_zero", "JX")

    def __init__(self, model: ObjectSpaceModel) -> None:
        self.arm_data: tuple[ArmData, ArmData] = (model.arms[0].create_data(),
                                                  model.arms[1].create_data())
        self.pdata = (self.arm_data[0].data, self.arm_data[1].data)
        self.J = np.zeros((6, 6), order="F")
        self.Mx = np.zeros((6, 8))
        self.H = np.zeros((8, 5))
        self.H[6, 3] = 1.0
        self.H[7, 4] = 1.0
        self.R = np.zeros((6, 3), order="F")
        self.R[0, 0] = self.R[1, 1] = self.R[2, 2] = 1.0
        self.R[3, 0] = self.R[4, 1] = self.R[5, 2] = 1.0
        self.rhs = np.zeros(6)
        self.A = np.zeros((6, 3))
        self.a0 = np.zeros(6)
        self.lu = np.eye(6, order="F")
        self.piv = np.arange(6, dtype=np.int32)
        self.X = np.zeros(3)
        self.Xd = np.zeros(3)
        self.q = np.zeros(6)
        self.qd = np.zeros(6)
        self.Mcr = np.zeros((3, 3))
        self.cg = np.zeros(3)
        self.Garm = np.zeros(3)
        self.dets = np.zeros(2)
        self.a_zero = np.zeros(3)
        self.JX = np.zeros((3, 6))


# --------------------------------------------------------------------------------------------
# kinematics of the grasps (X only)
# --------------------------------------------------------------------------------------------
def _offsets(model: ObjectSpaceModel, theta: float) -> tuple[float, float, float, float]:
    c, s = math.cos(theta), math.sin(theta)
    p = model._p
    return (c * p[0, 0] - s * p[0, 1], s * p[0, 0] + c * p[0, 1],
            c * p[1, 0] - s * p[1, 1], s * p[1, 0] + c * p[1, 1])


def grasp_poses(model: ObjectSpaceModel, X: np.ndarray) -> np.ndarray:
    """World planar poses of the two grasps, (2, 3) rows (x, y, theta + phi_i) (m, m, rad)."""
    X = _as_vector(X, 3, "X")
    r1x, r1y, r2x, r2y = _offsets(model, X[2])
    return np.array([[X[0] + r1x, X[1] + r1y, X[2] + model._phi[0]],
                     [X[0] + r2x, X[1] + r2y, X[2] + model._phi[1]]])


def grasp_map(model: ObjectSpaceModel, X: np.ndarray) -> np.ndarray:
    """R(X) (6, 3): stacked grasp velocities (x, y, theta rows per grasp) = R Xd."""
    X = _as_vector(X, 3, "X")
    r1x, r1y, r2x, r2y = _offsets(model, X[2])
    R = np.zeros((6, 3))
    R[0, 0] = R[1, 1] = R[2, 2] = R[3, 0] = R[4, 1] = R[5, 2] = 1.0
    R[0, 2], R[1, 2], R[3, 2], R[4, 2] = -r1y, r1x, -r2y, r2x
    return R


def grasp_map_rate(model: ObjectSpaceModel, X: np.ndarray, Xd: np.ndarray) -> np.ndarray:
    """Rd = dR/dt (6, 3) along Xd: column 3 of block i is -thetad (r_ix, r_iy, 0)."""
    X = _as_vector(X, 3, "X")
    Xd = _as_vector(Xd, 3, "Xd")
    r1x, r1y, r2x, r2y = _offsets(model, X[2])
    w = Xd[2]
    Rd = np.zeros((6, 3))
    Rd[0, 2], Rd[1, 2], Rd[3, 2], Rd[4, 2] = -w * r1x, -w * r1y, -w * r2x, -w * r2y
    return Rd


def grasp_matrix(model: ObjectSpaceModel, X: np.ndarray) -> np.ndarray:
    """Grasp matrix W = R^T (3, 6): net wrench on the object (about its centre of mass) = W f_o,
    f_o the wrenches applied ON the object at the grasps (module docstring)."""
    return grasp_map(model, X).T.copy()


def weighted_pinv(model: ObjectSpaceModel, X: np.ndarray) -> np.ndarray:
    """W^+ = Q^-1 W^T (W Q^-1 W^T)^-1 (6, 3), Q = diag(1, 1, 1/L_c^2, 1, 1, 1/L_c^2)."""
    R = grasp_map(model, X)
    QiR = model._q_weight[:, None] * R
    return np.linalg.solve(R.T @ QiR, QiR.T).T


def internal_basis(model: ObjectSpaceModel, X: np.ndarray) -> np.ndarray:
    """N (6, 3), columns: unit tension [N], shear [N], bending [N m] internal wrenches
    (module docstring); W N = 0."""
    X = _as_vector(X, 3, "X")
    c, s = math.cos(X[2]), math.sin(X[2])
    ex = c * model._dp[0] - s * model._dp[1]
    ey = s * model._dp[0] + c * model._dp[1]
    h = 0.5 * model.grasp_distance
    return np.array([[-ex, ey, 0.0], [-ey, -ex, 0.0], [0.0, -h, -1.0],
                     [ex, -ey, 0.0], [ey, ex, 0.0], [0.0, -h, 1.0]])


def _internal_gram(model: ObjectSpaceModel) -> np.ndarray:
    lc2 = model.characteristic_length ** 2
    return np.array([2.0, 2.0 + 0.5 * model.grasp_distance ** 2 / lc2, 2.0 / lc2])


def internal_wrench(model: ObjectSpaceModel, X: np.ndarray, f_o: np.ndarray) -> np.ndarray:
    """Internal wrench t = (N^T Q N)^-1 N^T Q f_o (3,) (N, N, N m) of the grasp wrenches f_o
    (6,) applied ON the object at pose X: f_o = W^+ W f_o + N t exactly."""
    f_o = _as_vector(f_o, 6, "f_o")
    N = internal_basis(model, X)
    Q = 1.0 / model._q_weight
    return (N.T @ (Q * f_o)) / _internal_gram(model)


def max_internal_force_n(model: ObjectSpaceModel, X: np.ndarray, f_o: np.ndarray) -> float:
    """Largest internal force magnitude hypot(t_tension, t_shear) (N) over samples: ``X`` (3,)
    or (k, 3), ``f_o`` (6,) or (k, 6) (the same number of rows)."""
    Xs = np.atleast_2d(np.asarray(X, dtype=np.float64))
    Fs = np.atleast_2d(np.asarray(f_o, dtype=np.float64))
    if Xs.ndim != 2 or Xs.shape[1] != 3 or Fs.ndim != 2 or Fs.shape[1] != 6 or (
            Xs.shape[0] != Fs.shape[0]):
        raise ShapeError(f"X, f_o: expected (k, 3) and (k, 6), got {Xs.shape} and {Fs.shape}",
                         name="f_o", expected="(k, 3), (k, 6)", got=(Xs.shape, Fs.shape))
    th = Xs[:, 2]
    c, s = np.cos(th), np.sin(th)
    ex = c * model._dp[0] - s * model._dp[1]
    ey = s * model._dp[0] + c * model._dp[1]
    gram = _internal_gram(model)
    # N^T Q f for the two force columns (Q = 1 on force rows)
    t0 = (ex * (Fs[:, 3] - Fs[:, 0]) + ey * (Fs[:, 4] - Fs[:, 1])) / gram[0]
    q3 = 1.0 / model._q_weight[2]
    h = 0.5 * model.grasp_distance
    t1 = (ey * (Fs[:, 0] - Fs[:, 3]) + ex * (Fs[:, 4] - Fs[:, 1])
          - h * q3 * (Fs[:, 2] + Fs[:, 5])) / gram[1]
    return float(np.max(np.hypot(t0, t1)))


# --------------------------------------------------------------------------------------------
# joint configuration
# --------------------------------------------------------------------------------------------
def _elbows(model: ObjectSpaceModel, elbow: str | Sequence[str] | None) -> tuple[str, str]:
    if elbow is None:
        return model.elbows
    if isinstance(elbow, str):
        return elbow, elbow
    e = tuple(elbow)
    if len(e) != 2:
        raise FlexdynError(f"elbow: expected 'up'/'down' or a pair of them, got {elbow!r}",
                           name="elbow", expected=("up", "down"), got=elbow)
    return e  # type: ignore[return-value]


def joint_configuration(model: ObjectSpaceModel, data: ObjectSpaceData, X: np.ndarray,
                        elbow: str | Sequence[str] | None = None,
                        q0: np.ndarray | None = None) -> np.ndarray:
    """Both arms' joint angles q = (q_1, q_2) (6,) that put each end-effector on its grasp at
    object pose X.

    Standard planar 3R arms (detected from the Pinocchio model: :attr:`ObjectSpaceModel.ik`)
    use the closed form :func:`flexdyn.rigid.ik.ik_planar_3r` in the arm's base frame with the
    ``elbow`` branch (default :attr:`ObjectSpaceModel.elbows`); q_1, q_3 are wrapped to
    [-pi, pi). Other arms use damped least squares :func:`flexdyn.rigid.ik.solve_ik` (planar
    target) from ``q0`` (6,) (default: each arm's neutral configuration).

    Raises :class:`UnreachablePoseError` (grasp outside an arm's workspace, field ``arm``).
    """
    X = _as_vector(X, 3, "X")
    poses = grasp_poses(model, X)
    elbows = _elbows(model, elbow)
    q = np.empty(6)
    if q0 is not None:
        q0 = _as_vector(q0, 6, "q0")
    for i, arm in enumerate(model.arms):
        cf = model.ik[i]
        x, y, phi = poses[i]
        try:
            if cf is not None:
                lengths, bx, by, yaw = cf
                c, s = math.cos(yaw), math.sin(yaw)
                dx, dy = x - bx, y - by
                q[3 * i:3 * i + 3] = ik_planar_3r(lengths, (c * dx + s * dy, -s * dx + c * dy,
                                                            phi - yaw), elbow=elbows[i])
            else:
                start = arm.q_neutral if q0 is None else q0[3 * i:3 * i + 3]
                q[3 * i:3 * i + 3] = solve_ik(arm, data.arm_data[i], model._fids[i],
                                              poses[i], start, planar=True).q
        except UnreachablePoseError as exc:
            raise UnreachablePoseError(f"arm {i + 1} ({arm.name}) cannot reach grasp {i + 1} at "
                                       f"object pose {X.tolist()}: {exc.message}", arm=i,
                                       **exc.fields) from exc
    return q


def workspace_margin(model: ObjectSpaceModel, X: np.ndarray) -> float:
    """min over the arms of the distance (m) of the wrist point (grasp minus l_3 along the
    end-effector axis) inside the reach annulus |l1 - l2| <= r <= l1 + l2 of its shoulder;
    negative outside. Only for closed-form 3R arms (:attr:`ObjectSpaceModel.ik`)."""
    poses = grasp_poses(model, X)
    margin = math.inf
    for i in range(2):
        cf = model.ik[i]
        if cf is None:
            raise FlexdynError(f"workspace_margin: arm {i + 1} is not a standard planar 3R "
                               "chain", name="arm", expected="planar 3R", got=i)
        (l1, l2, l3), bx, by, _ = cf
        x, y, phi = poses[i]
        r = math.hypot(x - l3 * math.cos(phi) - bx, y - l3 * math.sin(phi) - by)
        margin = min(margin, r - abs(l1 - l2), l1 + l2 - r)
    return margin


def object_pose(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray) -> np.ndarray:
    """X (3,) from arm 1's end-effector pose: theta = theta_e1 - phi_1 wrapped to (-pi, pi],
    (x0, y0) = p_e1 - Rot(theta) p_1."""
    q = _as_vector(q, 6, "q")
    arm = model.arms[0]
    d = data.pdata[0]
    fid = model._fids[0]
    _fk(arm.model, d, q[:3])
    pin.updateFramePlacement(arm.model, d, fid)
    return _pose_from_arm1(model, d, q)


def _pose_from_arm1(model: ObjectSpaceModel, d: Any, q: np.ndarray) -> np.ndarray:
    arm = model.arms[0]
    fid = model._fids[0]
    t = d.oMf[fid].translation
    theta = math.remainder(arm._theta0[fid] + arm._planar_w[fid].dot(q[:3]) - model._phi[0],
                           2.0 * math.pi)
    c, s = math.cos(theta), math.sin(theta)
    p = model._p[0]
    return np.array((t[0] - (c * p[0] - s * p[1]), t[1] - (s * p[0] + c * p[1]), theta))


def closure_residual(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray,
                     X: np.ndarray) -> np.ndarray:
    """(6,) planar pose of each end-effector minus its grasp pose at X (angles wrapped to
    (-pi, pi]); zero when (q, X) is a consistent closed-chain configuration."""
    q = _as_vector(q, 6, "q")
    g = grasp_poses(model, X)
    out = np.empty(6)
    for i, arm in enumerate(model.arms):
        d = data.pdata[i]
        fid = model._fids[i]
        qi = q[3 * i:3 * i + 3]
        _fk(arm.model, d, qi)
        t = pin.updateFramePlacement(arm.model, d, fid).translation
        th = arm._theta0[fid] + arm._planar_w[fid].dot(qi)
        out[3 * i] = t[0] - g[i, 0]
        out[3 * i + 1] = t[1] - g[i, 1]
        out[3 * i + 2] = math.remainder(th - g[i, 2], 2.0 * math.pi)
    return out


# --------------------------------------------------------------------------------------------
# dynamics (hot path)
# --------------------------------------------------------------------------------------------
def _chord(model: ObjectSpaceModel, data: ObjectSpaceData) -> np.ndarray:
    """Chord pose X (3,) through the two grasp points and its Jacobian ``data.JX`` (3, 6), from
    the end-effector placements and planar Jacobians already in ``data`` (the first loop of
    :func:`evaluate_state`). With g_i the world grasp points, d = g_2 - g_1, the object-frame
    offsets p_i, dp = p_2 - p_1 and p_m = (p_1 + p_2)/2: theta = atan2(d) - atan2(dp),
    (x0, y0) = (g_1 + g_2)/2 - Rot(theta) p_m (for S0, p_m = 0: the chord midpoint; the chord
    length may differ from |dp| by the beam's foreshortening, which this splits evenly);
    dtheta = n . (dg_2 - dg_1) / |d| with n = (-d_y, d_x) / |d|."""
    fids = model._fids
    g1 = data.pdata[0].oMf[fids[0]].translation
    g2 = data.pdata[1].oMf[fids[1]].translation
    p = model._p
    d = g2[0:2] - g1[0:2]
    th = math.atan2(d[1], d[0]) - math.atan2(p[1, 1] - p[0, 1], p[1, 0] - p[0, 0])
    n = np.array((-d[1], d[0])) / d.dot(d)
    J = data.J
    JX = data.JX
    J1, J2 = J[0:2, 0:3], J[3:5, 3:6]
    JX[2, 0:3] = -n.dot(J1)
    JX[2, 3:6] = n.dot(J2)
    JX[0:2, 0:3] = 0.5 * J1
    JX[0:2, 3:6] = 0.5 * J2
    X = np.array((0.5 * (g1[0] + g2[0]), 0.5 * (g1[1] + g2[1]), th))
    pm = 0.5 * (p[0] + p[1])
    if pm[0] != 0.0 or pm[1] != 0.0:
        c, sn = math.cos(th), math.sin(th)
        rx, ry = c * pm[0] - sn * pm[1], sn * pm[0] + c * pm[1]
        JX[0] += ry * JX[2]
        JX[1] -= rx * JX[2]
        X[0] -= rx
        X[1] -= ry
    return X


def evaluate_state(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray,
              X: np.ndarray | None, Xd: np.ndarray | None, qd: np.ndarray | None,
              chord: bool = False) -> None:
    """Fill ``data`` at the state (q, X, Xd) [Xd given, qd = A Xd] or (q, qd) [X, Xd from arm 1,
    or with ``chord`` from the CHORD through the two grasp points: the object pose that puts
    both grasp points (object-frame offsets p_1, p_2) where the end-effectors are, whatever the
    end-effector angles; Xd = J_X qd, ``data.JX`` = dX/dq (3, 6)].

    Parameters
    ----------
    model : ObjectSpaceModel
        The two-arm closed chain.
    data : ObjectSpaceData
        Work space, filled in place (J, Mx, R, Mcr, cg, A, ... at the state).
    q : ndarray, shape (6,)
        Joint angles of both arms [rad], validated float64.
    X, Xd : ndarray, shape (3,), or None
        Object pose (x [m], y [m], angle [rad]) and its rate; given together, or both None.
    qd : ndarray, shape (6,), or None
        Joint rates [rad/s] when X, Xd are None.
    chord : bool
        Take X from the chord through the two grasp points instead of arm 1.

    Returns
    -------
    None
    """
    J, Mx, R = data.J, data.Mx, data.R
    arms = model.arms
    pd = data.pdata
    fids = model._fids
    for i in (0, 1):
        m = arms[i].model
        d = pd[i]
        s = _BLOCKS[i]
        qi = q[s]
        j6 = _jac(m, d, qi, fids[i], _LWA)  # rows (x, y, theta_z) = (0, 1, 5)
        J[3 * i:3 * i + 2, s] = j6[0:2]
        J[3 * i + 2, s] = j6[5]
        if i == 0 and X is None and not chord:
            X = _pose_from_arm1(model, d, q)
        Mx[s, s] = _crba(m, d, qi)
        Mx[s, 7] = _grav(m, d, qi)
    if X is None:  # chord
        X = _chord(model, data)
    th = X[2]
    c, sn = math.cos(th), math.sin(th)
    p = model._p
    r1x, r1y = c * p[0, 0] - sn * p[0, 1], sn * p[0, 0] + c * p[0, 1]
    r2x, r2y = c * p[1, 0] - sn * p[1, 1], sn * p[1, 0] + c * p[1, 1]
    R[0, 2], R[1, 2], R[3, 2], R[4, 2] = -r1y, r1x, -r2y, r2x
    lu, piv, A, info = _dgesv(J, R)
    dg = lu.diagonal()
    d1 = dg[0] * dg[1] * dg[2]
    d2 = dg[3] * dg[4] * dg[5]
    if info != 0 or abs(d1) < model.det_tol or abs(d2) < model.det_tol:
        raise SingularConfigurationError(
            f"object-space model: expected |det J_i| >= {model.det_tol:g} for both arms, got "
            f"|det J_1| = {abs(d1):.3e}, |det J_2| = {abs(d2):.3e} at q = {q.tolist()}",
            expected=model.det_tol, got=(abs(d1), abs(d2)), q=q.copy())
    if qd is None:
        qd = A.dot(Xd)
    elif chord:
        Xd = data.JX.dot(qd)
    else:  # Xd from arm 1: R_1 Xd = J_1 qd_1 with R_1 unit upper triangular
        e = J[0:3, 0:3].dot(qd[0:3])
        Xd = np.array((e[0] + r1y * e[2], e[1] - r1x * e[2], e[2]))
    w2 = Xd[2] * Xd[2]
    rhs = data.rhs
    for i in (0, 1):
        m = arms[i].model
        d = pd[i]
        s = _BLOCKS[i]
        qi, qdi = q[s], qd[s]
        _fk(m, d, qi, qdi, data.a_zero)
        b = _cacc(m, d, fids[i], _LWA).vector
        rx, ry = (r1x, r1y) if i == 0 else (r2x, r2y)
        k = 3 * i
        rhs[k] = -w2 * rx - b[0]
        rhs[k + 1] = -w2 * ry - b[1]
        rhs[k + 2] = -b[5]
        Mx[s, 6] = _nle(m, d, qi, qdi)
    a0, _ = _dgetrs(lu, piv, rhs)
    H = data.H
    H[0:6, 0:3] = A
    H[0:6, 3] = a0
    out = A.T.dot(Mx.dot(H))
    data.lu, data.piv, data.A, data.a0 = lu, piv, A, a0
    data.X, data.Xd, data.q, data.qd = X, Xd, q, qd
    data.Mcr = out[:, 0:3] + model.M_o
    data.cg = out[:, 3]
    data.Garm = out[:, 4]
    data.dets[0], data.dets[1] = d1, d2


def _state_X(model: ObjectSpaceModel, data: ObjectSpaceData, X: Any, Xd: Any,
             q: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    X = _as_vector(X, 3, "X")
    Xd = _as_vector(Xd, 3, "Xd")
    q = joint_configuration(model, data, X) if q is None else _as_vector(q, 6, "q")
    return X, Xd, q


def terms(model: ObjectSpaceModel, data: ObjectSpaceData, X: np.ndarray, Xd: np.ndarray,
          q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Object-space terms at (X, Xd): ``(M_cr (3, 3), c_cr (3,), G_cr (3,))`` with
    M_cr Xdd + c_cr + G_cr = U_cr (S0 eq. 12-13; c_cr = C_cr Xd is the velocity-product
    VECTOR, units N, N, N m).

    ``q`` (6,) is the current joint configuration, which must close the chain at X (not checked
    here: :func:`closure_residual`); ``None`` computes it by :func:`joint_configuration` with
    the default elbows. The joint velocities are qd = J^-1 R Xd.

    Raises :class:`SingularConfigurationError` when |det J_i| < ``model.det_tol``.
    """
    X, Xd, q = _state_X(model, data, X, Xd, q)
    evaluate_state(model, data, q, X, Xd, None)
    # data.Mcr is a fresh array per evaluation (never written in place): safe to hand out
    return data.Mcr, data.cg - data.Garm, data.Garm + model.G_o


def coriolis_matrix(model: ObjectSpaceModel, data: ObjectSpaceData, X: np.ndarray,
                    Xd: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
    """C_cr (3, 3) = A^T (M_m d/dt(J^-1) R + M_m J^-1 Rd + C_m A) = A^T (M_m J^-1 (Rd - Jd A)
    + C_m A) (S0 eq. 13), with C_m Pinocchio's Christoffel Coriolis matrix and Jd from
    ``computeJointJacobiansTimeVariation``; C_cr Xd = c_cr and d/dt M_cr - 2 C_cr is skew."""
    X, Xd, q = _state_X(model, data, X, Xd, q)
    evaluate_state(model, data, q, X, Xd, None)
    A, qd = data.A, data.qd
    Jd = np.zeros((6, 6))
    Cm = np.zeros((6, 6))
    for i in (0, 1):
        m = model.arms[i].model
        d = data.pdata[i]
        s = slice(3 * i, 3 * i + 3)
        pin.computeJointJacobiansTimeVariation(m, d, q[s], qd[s])
        Jd[s, s] = pin.getFrameJacobianTimeVariation(m, d, model._fids[i], _LWA)[_ROWS]
        Cm[s, s] = pin.computeCoriolisMatrix(m, d, q[s], qd[s])
    Rd = grasp_map_rate(model, X, Xd)
    Ad, _ = _dgetrs(data.lu, data.piv, np.asfortranarray(Rd - Jd @ A))
    Mm = data.Mx[:, 0:6]
    return A.T @ (Mm @ Ad + Cm @ A)


def generalized_force(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray,
                      tau: np.ndarray) -> np.ndarray:
    """U_cr = R^T J^-T tau (3,) (N, N, N m): the object-space force of the joint torques tau
    (6,), with X from arm 1 (:func:`object_pose`)."""
    q = _as_vector(q, 6, "q")
    tau = _as_vector(tau, 6, "tau")
    X = object_pose(model, data, q)
    J = np.zeros((6, 6))
    for i in (0, 1):
        s = slice(3 * i, 3 * i + 3)
        J[s, s] = _jac(model.arms[i].model, data.pdata[i], q[s], model._fids[i], _LWA)[_ROWS]
    return grasp_map(model, X).T @ np.linalg.solve(J.T, tau)


def solve_spd(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x = M^-1 b by Cholesky (LAPACK dposv) for a symmetric positive definite M.

    Parameters
    ----------
    M : ndarray, shape (n, n)
        Symmetric positive definite matrix (the object-space mass matrix M_cr).
    b : ndarray, shape (n,) or (n, k)
        Right-hand side(s).

    Returns
    -------
    ndarray, shape of b
        The solution; raises SingularConfigurationError when M is not positive definite.
    """
    _, x, info = _dposv(M, b)
    if info != 0:
        raise SingularConfigurationError(f"M_cr: expected a positive definite matrix, got LAPACK"
                                         f" dposv info = {info}", expected="SPD", got=info)
    return x


def accelerations(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray,
                  qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Forward dynamics of the closed chain in object space: Xdd (3,) =
    M_cr^-1 (R^T J^-T tau - c_cr - G_cr) at the joint state (q, qd) (6,), torques tau (6,) N m.
    X and Xd are taken from arm 1 (the state must close the chain: :func:`closure_residual`)."""
    q = _as_vector(q, 6, "q")
    qd = _as_vector(qd, 6, "qd")
    tau = _as_vector(tau, 6, "tau")
    evaluate_state(model, data, q, None, None, qd)
    return solve_spd(data.Mcr, data.A.T.dot(tau) - data.cg - model.G_o)


def object_accelerations(model: ObjectSpaceModel, data: ObjectSpaceData, X: np.ndarray,
                         Xd: np.ndarray, U: np.ndarray, q: np.ndarray | None = None
                         ) -> np.ndarray:
    """Xdd (3,) = M_cr^-1 (U - c_cr - G_cr) for an object-space force U (3,) (the slow model of
    S0 driven directly by U_cr); ``q`` as in :func:`terms`."""
    X, Xd, q = _state_X(model, data, X, Xd, q)
    U = _as_vector(U, 3, "U")
    evaluate_state(model, data, q, X, Xd, None)
    return solve_spd(data.Mcr, U - data.cg - model.G_o)


def joint_velocity(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray,
                   X: np.ndarray, Xd: np.ndarray) -> np.ndarray:
    """qd = J^-1 R(X) Xd (6,) rad/s."""
    X, Xd, q = _state_X(model, data, X, Xd, q)
    evaluate_state(model, data, q, X, Xd, None)
    return data.qd.copy()


def object_velocity(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray,
                    qd: np.ndarray) -> np.ndarray:
    """Xd (3,) from arm 1: R_1(X)^-1 J_1 qd_1."""
    q = _as_vector(q, 6, "q")
    qd = _as_vector(qd, 6, "qd")
    X = object_pose(model, data, q)
    r1x, r1y, _, _ = _offsets(model, X[2])
    arm = model.arms[0]
    e = _jac(arm.model, data.pdata[0], q[:3], model._fids[0], _LWA)[_ROWS].dot(qd[:3])
    return np.array((e[0] + r1y * e[2], e[1] - r1x * e[2], e[2]))


def joint_accelerations(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray,
                        qd: np.ndarray, Xdd: np.ndarray) -> np.ndarray:
    """qdd = J^-1 (R Xdd + Rd Xd - Jd qd) (6,) rad/s^2 for the object acceleration Xdd (3,)."""
    q = _as_vector(q, 6, "q")
    qd = _as_vector(qd, 6, "qd")
    Xdd = _as_vector(Xdd, 3, "Xdd")
    evaluate_state(model, data, q, None, None, qd)
    return data.A.dot(Xdd) + data.a0


def grasp_wrenches(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray,
                   qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Wrenches applied ON the object at the grasps, f_o (6,) = J^-T (tau - M_m qdd - n_m), at
    the closed-chain motion produced by tau (6,) (:func:`accelerations`)."""
    Xdd = accelerations(model, data, q, qd, tau)
    qdd = data.A.dot(Xdd) + data.a0
    rhs = tau - data.Mx[:, 0:6].dot(qdd) - data.Mx[:, 6]
    f, _ = _dgetrs(data.lu, data.piv, rhs, trans=1)
    return f


def distribute(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray, qd: np.ndarray,
               U: np.ndarray, internal: np.ndarray | None = None) -> np.ndarray:
    """Joint torques tau (6,) that realise the object-space force U (3,) (R^T J^-T tau = U
    exactly) with the grasp wrenches f_o = W^+ U_o + N t, U_o = M_o Xdd + G_o, t = ``internal``
    (3,) (tension N, shear N, bending N m; default 0: no squeezing):

        Xdd = M_cr^-1 (U - c_cr - G_cr),  qdd = A Xdd + J^-1 (Rd Xd - b),
        tau = M_m qdd + n_m + J^T f_o.

    State (q, qd) (6,) as in :func:`accelerations`.
    """
    q = _as_vector(q, 6, "q")
    qd = _as_vector(qd, 6, "qd")
    U = _as_vector(U, 3, "U")
    evaluate_state(model, data, q, None, None, qd)
    Xdd = solve_spd(data.Mcr, U - data.cg - model.G_o)
    qdd = data.A.dot(Xdd) + data.a0
    Uo = model.M_o.dot(Xdd) + model.G_o
    R = data.R
    qw = model._q_weight
    QiR = qw[:, None] * R
    f_o = QiR.dot(solve_spd(R.T.dot(QiR), Uo))
    if internal is not None:
        t = _as_vector(internal, 3, "internal")
        f_o += internal_basis(model, data.X).dot(t)
    return data.Mx[:, 0:6].dot(qdd) + data.Mx[:, 6] + data.J.T.dot(f_o)


def jacobian_determinants(model: ObjectSpaceModel, data: ObjectSpaceData, q: np.ndarray
                          ) -> np.ndarray:
    """(det J_1, det J_2) (2,) of the planar 3x3 Jacobians (m^2 for 3R arms)."""
    q = _as_vector(q, 6, "q")
    out = np.empty(2)
    for i in (0, 1):
        s = slice(3 * i, 3 * i + 3)
        out[i] = np.linalg.det(_jac(model.arms[i].model, data.pdata[i], q[s], model._fids[i],
                                    _LWA)[_ROWS])
    return out


# --------------------------------------------------------------------------------------------
# compiled model
# --------------------------------------------------------------------------------------------
def compiled_model(model: ObjectSpaceModel) -> tuple[Any, Any] | None:
    """The packed constants and work arrays of ``model`` for the compiled kernels of
    :mod:`flexdyn.assembly.object_space_kernels` (``(ObjectSpaceSpec, ObjectSpaceWork)``), or
    None when an arm is not a standard planar 3R chain (:attr:`ObjectSpaceModel.ik`: the
    kernels use the closed-form inverse kinematics). Arm terms come from the compiled chain
    kernels (:func:`flexdyn.rigid.chain.chain_spec` with the end-effector frame).

    Parameters
    ----------
    model : ObjectSpaceModel
        The two-arm closed chain.

    Returns
    -------
    tuple or None
        ``(spec, work)``; ``work`` is overwritten by every kernel call (one per simulation).
    """
    if any(cf is None for cf in model.ik):
        return None
    from flexdyn.assembly import object_space_kernels as osk
    from flexdyn.rigid.chain import chain_spec, chain_work

    chains = [chain_spec(a, frames=[a.ee_frame]) for a in model.arms]
    ik = np.array([[*cf[0], cf[1], cf[2], cf[3], -1.0 if e == "up" else 1.0]
                   for cf, e in zip(model.ik, model.elbows, strict=True)])
    grasp = np.array([[g.offset[0], g.offset[1], g.angle] for g in model.grasps])
    body = np.array([model.mass, model.inertia, model.G_o[0], model.G_o[1], model.det_tol])
    spec = osk.ObjectSpaceSpec(chains[0], chains[1], _readonly(grasp), _readonly(ik),
                               _readonly(body), _readonly(model._q_weight))
    work = osk.ObjectSpaceWork(
        chain_work(chains[0]), chain_work(chains[1]), q=np.zeros(6), qd=np.zeros(6),
        J=np.zeros((6, 3)), lu=np.zeros((6, 3)), piv=np.zeros(6, dtype=np.int64),
        A=np.zeros((6, 3)), a0=np.zeros(6), Mcr=np.zeros((3, 3)), cg=np.zeros(3), Garm=np.zeros(3),
        dets=np.zeros(2), r=np.zeros(4), margin=np.zeros(1))
    return spec, work
