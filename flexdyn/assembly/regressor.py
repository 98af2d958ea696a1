"""Linear-in-parameters regressor of the cooperative object-space model (two planar 3R arms
rigidly holding one rigid object), reduced to the 20 base (identifiable) parameters.

Source: S3 (adaptive control of two 3R arms carrying a rigid object: twenty parameters, nine
per arm plus two for the object), on the object-space model of
:mod:`flexdyn.assembly.object_space` (S0 eq. 12-13). Regressor construction after Slotine and
Li, *Applied Nonlinear Control*, 1991, sec. 9.2 (Y(q, qd, qd_r, qdd_r) a = M qdd_r + C qd_r + G
with C the Christoffel matrix); base parameters by the grouping rules of Khalil and Dombre,
*Modeling, Identification and Control of Robots*, 2002, sec. 12.5 (planar chains: masses of
distal links grouped onto the parent's z-inertia and first moments); joint-torque regressor of
Pinocchio (``computeJointTorqueRegressor``; Atkeson, An and Hollerbach, IJRR 5(3), 1986).

Identity (exact, every argument in world coordinates, SI)
---------------------------------------------------------
For the object pose X = (x0, y0, theta), its velocity Xd, a REFERENCE velocity Xd_r and a
reference acceleration Xdd_r (all (3,), m, m, rad per s^k)::

    Y(X, Xd, Xd_r, Xdd_r) theta_base = M_cr(X) Xdd_r + C_cr(X, Xd) Xd_r + G_cr(X)   (3,)

with M_cr, C_cr, G_cr those of :mod:`flexdyn.assembly.object_space` (C_cr =
:func:`~flexdyn.assembly.object_space.coriolis_matrix`, for which d/dt M_cr - 2 C_cr is
skew-symmetric, so the Slotine-Li Lyapunov argument holds). With Xd_r = Xd it is the forward
model M_cr Xdd + c_cr + G_cr.

Construction. With A_i = J_i^-1 R_i (joint rates of arm i per object velocity), the actual joint
rate qd_i = A_i Xd and the reference rates::

    qd_r,i  = A_i Xd_r
    qdd_r,i = J_i^-1 (R_i Xdd_r + Rd_i(X, Xd) Xd_r - Jd_i(q_i, qd_i) qd_r,i)

(the exact expansion of C_cr = A^T (M_m J^-1 (Rd - Jd A) + C_m A) and M_cr = A^T M_m A + M_o),
the object-space model is::

    sum_i A_i^T tau_r,i + M_o Xdd_r + G_o,
    tau_r,i = M_i qdd_r,i + C_i(q_i, qd_i) qd_r,i + G_i(q_i)       (linear in arm i's inertias)

The Christoffel product C(q, v) w is SYMMETRIC BILINEAR in (v, w) and C(q, u) u = c(u) is the
velocity part of RNEA, so with u1 = (v + w) / (2 sqrt 2), u2 = (v - w) / 2 and RNEA's
tau(q, u, a) = M a + c(u) + G::

    2 tau(q, u1, qdd_r / 2) - tau(q, u2, 0) = M qdd_r + C(q, v) w + G

(polarisation: 2 c(u1) - c(u2) = [c(v + w) - c(v - w)] / 4 = C(q, v) w). Hence the arm
regressor Y_tau,i = 2 Y_P(q_i, u1, qdd_r,i / 2) - Y_P(q_i, u2, 0), Y_P =
``pin.computeJointTorqueRegressor`` (3 x 30, Y_P pi = rnea). Pinocchio's
``computeCoriolisMatrix`` equals this Christoffel matrix for these arms (tested). The object
part is M_o Xdd_r + G_o = m (Xdd_r,x - g_x, Xdd_r,y - g_y, 0) + I (0, 0, Xdd_r,theta): a
planar rigid body about its centre of mass has no velocity terms.

Parameters
----------
FULL parameters (p_full = 62): per arm i = 1, 2 and link j = 1, 2, 3 Pinocchio's
``model.inertias[j].toDynamicParameters()`` = (m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz,
I_yz, I_zz) in joint frame j, the inertia ABOUT THE JOINT FRAME ORIGIN (kg, kg m, kg m^2); then
the object (m, I) with I the object's moment of inertia about its centre of mass (S3 and
:func:`~flexdyn.studies.s0.model.s0_model`: I = m L^2 / 12 for a uniform beam).

BASE parameters (n_params = 20), order (this is the vector the regressor multiplies)::

    index  9 (i - 1) + 3 (j - 1) + (0, 1, 2) = arm i, link j: (ZZR_j, MXR_j, MYR_j)
    18 = object mass m [kg],  19 = object inertia I [kg m^2] (about its centre of mass)

with p_{j+1} = (p_x, p_y) the origin of joint j + 1 in joint frame j (for s0_arm (l_j, 0)) and
Mbar_{j+1} = m_{j+1} + ... + m_3 the mass of the links beyond j (Mbar_4 = 0)::

    ZZR_j = I_zz,j + |p_{j+1}|^2 Mbar_{j+1}      [kg m^2]  (z inertia about joint j, lumped)
    MXR_j = m c_x,j + p_{j+1,x} Mbar_{j+1}       [kg m]
    MYR_j = m c_y,j + p_{j+1,y} Mbar_{j+1}       [kg m]

The link masses themselves are not identifiable (a point mass on joint axis j + 1 moves with link
j: it is absorbed into link j's parameters) and the out-of-plane parameters (m c_z, I_xx, I_xy,
I_yy, I_xz, I_yz) never enter a chain of z-axis joints. For each arm ALONE the 9 are
identifiable when the gravity has a component in the plane of motion (vertical plane: MXR_1,
MYR_1 act through gravity only); checked at construction (but see the closed chain below).
Reduction: theta_base = ``base_map.T`` theta_full and
Y_base = Y_full[:, ``base_columns``] (Y_full = Y_base ``base_map.T`` exactly).

For S0's arms (mid-link centres of mass) MYR_j = 0.

Identifiability in the closed chain
-----------------------------------
The 9 per arm are the base parameters of each arm ALONE (open chain: rank 9, tested). In the
closed chain, with the two arms welded to the object, the stacked object-space regressor has
rank 14, not 20 (measured; the six null directions are derived here and tested, Khalil and
Dombre 2002 sec. 12.6 on closed loops). With frame 3_i at angle phi3_i and origin o_i in the
object frame:

* link 3 of each arm moves rigidly with the object: the object (m, I) and the two links 3
  (ZZR3, MXR3, MYR3) form ONE planar rigid body, whose dynamics depend only on its total mass,
  first moment and inertia; 8 parameters -> 4 combinations (4 null directions: ZZR3_i traded for
  I; first moments of the links 3 that cancel in the object frame, with the matching change of
  I = 2 (o_1 - o_2) . u);
* a point mass on joint axis 3 of arm i belongs to link 2_i (grouped to ZZR/MXR/MYR of links 2 and
  1) or, equally, to the distal rigid body (mass m, first moment at o_i, inertia |o_i|^2):
  2 more null directions.

The regressor is exact and linear in all 20 parameters (what Slotine-Li / S3 need), but an
adaptive law can only make the projection of the error off :attr:`ObjectRegressor.null_basis`
converge: :func:`identifiable_error_rel`. :func:`param_error_rel` (S3's metric) keeps a floor
from the null-space component of theta_hat(0) - theta_true.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from flexdyn.assembly.object_space import (
    ObjectSpaceModel,
    joint_configuration,
)
from flexdyn.errors import NonPhysicalError, ShapeError, SingularConfigurationError
from flexdyn.rigid.arm import _readonly

__all__ = [
    "ObjectRegressor",
    "RegressorData",
    "full_regressor",
    "identifiable_error_rel",
    "param_error_rel",
    "regressor",
]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_ROWS = np.array([0, 1, 5])
_N_FULL_ARM = 30
_N_FULL = 2 * _N_FULL_ARM + 2
_N_BASE = 20
_GEOM_TOL = 1e-12
_F64 = np.dtype(np.float64)
_INV_2SQRT2 = 1.0 / (2.0 * math.sqrt(2.0))
# indices of Pinocchio's dynamic parameters (toDynamicParameters)
_M, _MX, _MY, _IZZ = 0, 1, 2, 9
_ARM_COLS = np.array([10 * j + k for j in range(3) for k in (_IZZ, _MX, _MY)])

_jac = pin.computeFrameJacobian
_jtv = pin.computeJointJacobiansTimeVariation
_get_jd = pin.getFrameJacobianTimeVariation
_treg = pin.computeJointTorqueRegressor
_dgesv = lapack.dgesv
_dgetrs = lapack.dgetrs


def _vec3(x: Any, name: str) -> np.ndarray:
    if x.__class__ is not np.ndarray or x.dtype is not _F64:
        try:
            x = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"{name}: expected a real array of shape (3,), got {x!r}",
                             name=name, expected=(3,), got=type(x).__name__) from exc
    if x.shape != (3,):
        raise ShapeError(f"{name}: expected shape (3,), got {x.shape}", name=name,
                         expected=(3,), got=x.shape)
    if not math.isfinite(sum(x.tolist())):
        raise NonPhysicalError(f"{name}: expected finite values, got {x.tolist()}", name=name,
                               expected="finite", got=x.tolist())
    return x


def _rot(a: float, v: np.ndarray) -> np.ndarray:
    c, sn = math.cos(a), math.sin(a)
    return np.array((c * v[0] - sn * v[1], sn * v[0] + c * v[1]))


def _closed_chain_null_basis(model: ObjectSpaceModel) -> np.ndarray:
    """(20, 6) directions dtheta with Y dtheta = 0 identically (module docstring,
    "Identifiability in the closed chain")."""
    N = np.zeros((_N_BASE, 6))
    o, phi3 = [], []
    for i, arm in enumerate(model.arms):
        pl = arm.model.frames[arm.ee_frame_id].placement  # ee in joint-3 frame
        if arm.model.frames[arm.ee_frame_id].parentJoint != 3 or abs(
                pl.rotation[2, 2] - 1.0) > _GEOM_TOL:
            raise NonPhysicalError(
                f"arms[{i}] ({arm.name}): expected the end-effector frame on link 3, rotated "
                f"about z only", name=f"arms[{i}]", expected="ee on link 3", got=arm.ee_frame)
        alpha = math.atan2(pl.rotation[1, 0], pl.rotation[0, 0])
        phi3.append(model._phi[i] - alpha)  # angle of joint frame 3 in the object frame
        o.append(model._p[i] - _rot(phi3[i], pl.translation[:2]))  # its origin O3_i
    for i in (0, 1):  # inertia of link 3_i traded for the object's
        N[9 * i + 6, i] = 1.0
        N[19, i] = -1.0
    for k, u in enumerate((np.array((1.0, 0.0)), np.array((0.0, 1.0)))):  # first moments
        h1, h2 = _rot(-phi3[0], u), _rot(-phi3[1], -u)
        N[7:9, 2 + k] = h1
        N[16:18, 2 + k] = h2
        N[19, 2 + k] = -2.0 * float(np.dot(o[0] - o[1], u))
    for i, arm in enumerate(model.arms):  # a point mass on joint axis 3_i: link 2_i or object
        c = 4 + i
        b = 9 * i
        for j in (1, 2):  # on link 2 at O3, then (as link 2's mass) on link 1 at O2
            px, py = arm.model.jointPlacements[j + 1].translation[:2]
            N[b + 3 * (j - 1):b + 3 * j, c] = (px * px + py * py, px, py)
        N[18, c] = -1.0
        N[b + 7:b + 9, c] = -_rot(-phi3[i], o[i])
        N[19, c] = float(o[i] @ o[i])
    return N


class ObjectRegressor:
    """Immutable description of the base-parameter regressor of an
    :class:`~flexdyn.assembly.object_space.ObjectSpaceModel` (module docstring: parameters,
    order, identity).

    Attributes
    ----------
    model: the ObjectSpaceModel.
    n_params: 20.
    n_full: 62 (30 Pinocchio parameters per arm + object (m, I)).
    names: tuple of 20 names with units, e.g. ``"arm1.ZZR1 [kg m^2]"``, ``"object.m [kg]"``.
    full_names: tuple of 62 names of the full parameters.
    theta_full: (62,) full parameters from the arms' Pinocchio inertias and the object's
        (``model.mass``, ``model.inertia``).
    theta_true: (20,) true base parameters = ``base_map.T @ theta_full``.
    base_map: (62, 20) grouping matrix K^T: theta_base = base_map.T theta_full.
    base_columns: (20,) int, the full-parameter columns that form the base regressor
        (Y_base = Y_full[:, base_columns]; base_map[base_columns] = identity).
    null_basis: (20, 6) analytic directions with Y null_basis = 0 at every state of the CLOSED
        chain (module docstring, "Identifiability in the closed chain").
    n_identifiable: 14 = 20 - 6, the rank of the stacked object-space regressor.
    identifiable_projector: (20, 20) orthogonal projector onto the complement of null_basis
        (Euclidean metric of the parameter vector as it is).

    Raises :class:`NonPhysicalError` if an arm is not a chain of three revolute-z joints
    (Pinocchio ``JointModelRZ``, parents 0, 1, 2) whose frames differ by rotations about z,
    or if the gravity has no component in the plane of motion (then MXR_1, MYR_1 would not be
    identifiable and the base set would have 18 parameters, not S3's 20).
    """

    __slots__ = ("model", "n_params", "n_full", "names", "full_names", "theta_full",
                 "theta_true", "base_map", "base_columns", "null_basis", "n_identifiable",
                 "identifiable_projector", "_gxy", "_frozen")

    def __init__(self, model: ObjectSpaceModel) -> None:
        if not isinstance(model, ObjectSpaceModel):
            raise ShapeError(f"model: expected an ObjectSpaceModel, got {type(model).__name__}",
                             name="model", expected="ObjectSpaceModel",
                             got=type(model).__name__)
        g = np.asarray(model.gravity, dtype=np.float64)
        if not math.hypot(g[0], g[1]) > 0.0:
            raise NonPhysicalError(
                f"gravity: expected a component in the plane of motion (x-y) so that the first "
                f"moments of link 1 are identifiable (20 base parameters), got {g.tolist()}",
                name="gravity", expected="g_xy != 0", got=g.tolist())
        K = np.zeros((_N_BASE, _N_FULL))
        theta_full = np.zeros(_N_FULL)
        names: list[str] = []
        full_names: list[str] = []
        cols: list[int] = []
        dyn = ("m [kg]", "mcx [kg m]", "mcy [kg m]", "mcz [kg m]", "Ixx [kg m^2]",
               "Ixy [kg m^2]", "Iyy [kg m^2]", "Ixz [kg m^2]", "Iyz [kg m^2]", "Izz [kg m^2]")
        for i, arm in enumerate(model.arms):
            pm = arm.model
            if pm.njoints != 4 or list(pm.parents) != [0, 0, 1, 2]:
                raise NonPhysicalError(
                    f"arms[{i}] ({arm.name}): expected a serial chain of 3 joints (parents "
                    f"[0, 0, 1, 2]), got parents {list(pm.parents)}", name=f"arms[{i}]",
                    expected=[0, 0, 1, 2], got=list(pm.parents))
            for j in (1, 2, 3):
                if pm.joints[j].shortname() != "JointModelRZ":
                    raise NonPhysicalError(
                        f"arms[{i}] ({arm.name}) joint {j}: expected a revolute joint about its "
                        f"local z axis (JointModelRZ), got {pm.joints[j].shortname()}",
                        name=f"arms[{i}]", expected="JointModelRZ",
                        got=pm.joints[j].shortname())
                if abs(pm.jointPlacements[j].rotation[2, 2] - 1.0) > _GEOM_TOL:
                    raise NonPhysicalError(
                        f"arms[{i}] ({arm.name}) joint {j}: expected a placement rotated about "
                        f"z only, got R_zz = {pm.jointPlacements[j].rotation[2, 2]!r}",
                        name=f"arms[{i}]", expected=1.0,
                        got=float(pm.jointPlacements[j].rotation[2, 2]))
            off = _N_FULL_ARM * i
            for j in (1, 2, 3):
                theta_full[off + 10 * (j - 1):off + 10 * j] = pm.inertias[j].toDynamicParameters()
                full_names.extend(f"arm{i + 1}.link{j}.{d}" for d in dyn)
            for j in (1, 2, 3):
                b = 9 * i + 3 * (j - 1)
                f = off + 10 * (j - 1)
                K[b, f + _IZZ] = K[b + 1, f + _MX] = K[b + 2, f + _MY] = 1.0
                if j < 3:
                    px, py = pm.jointPlacements[j + 1].translation[:2]
                    for k in range(j + 1, 4):  # masses beyond link j, located at joint j + 1
                        fk = off + 10 * (k - 1) + _M
                        K[b, fk] = px * px + py * py
                        K[b + 1, fk] = px
                        K[b + 2, fk] = py
                cols.extend((f + _IZZ, f + _MX, f + _MY))
                names.extend((f"arm{i + 1}.ZZR{j} [kg m^2]", f"arm{i + 1}.MXR{j} [kg m]",
                              f"arm{i + 1}.MYR{j} [kg m]"))
        null = _closed_chain_null_basis(model)
        theta_full[60], theta_full[61] = model.mass, model.inertia
        K[18, 60] = K[19, 61] = 1.0
        cols.extend((60, 61))
        names.extend(("object.m [kg]", "object.I [kg m^2]"))
        full_names.extend(("object.m [kg]", "object.I [kg m^2]"))
        s = object.__setattr__
        s(self, "model", model)
        s(self, "n_params", _N_BASE)
        s(self, "n_full", _N_FULL)
        s(self, "names", tuple(names))
        s(self, "full_names", tuple(full_names))
        s(self, "theta_full", _readonly(theta_full))
        s(self, "theta_true", _readonly(K @ theta_full))
        s(self, "base_map", _readonly(K.T))
        bc = np.array(cols, dtype=np.intp)
        bc.setflags(write=False)
        s(self, "base_columns", bc)
        s(self, "null_basis", _readonly(null))
        s(self, "n_identifiable", _N_BASE - null.shape[1])
        Qn, _ = np.linalg.qr(null)
        s(self, "identifiable_projector", _readonly(np.eye(_N_BASE) - Qn @ Qn.T))
        s(self, "_gxy", _readonly(g[:2]))
        s(self, "_frozen", True)

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"ObjectRegressor is immutable: cannot set {key!r}")

    def __delattr__(self, key: str) -> None:
        raise AttributeError(f"ObjectRegressor is immutable: cannot delete {key!r}")

    def __repr__(self) -> str:
        return f"ObjectRegressor({self.model!r}, n_params={self.n_params})"

    def create_data(self) -> RegressorData:
        """New work data (one per thread / controller)."""
        return RegressorData(self)


class RegressorData:
    """Work data of an :class:`ObjectRegressor`: the Pinocchio data of both arms, an
    :class:`~flexdyn.assembly.object_space.ObjectSpaceData` (for the inverse kinematics when
    ``q`` is not given) and work arrays allocated once. After a call it holds ``q``, ``qd``
    (6,), ``qd_r``, ``qdd_r`` (6,) (the reference joint rates of the construction), ``A``
    (6, 3) = J^-1 R and ``dets`` (2,) det J_i. Treat them as read-only."""

    __slots__ = ("pdata", "os_data", "J", "R", "Jd", "XX", "rdx", "Ys", "z", "q", "qd", "qd_r",
                 "qdd_r", "A", "dets")

    def __init__(self, reg: ObjectRegressor) -> None:
        arms = reg.model.arms
        self.pdata = (arms[0].model.createData(), arms[1].model.createData())
        self.os_data = reg.model.create_data()
        self.J = np.zeros((6, 6), order="F")  # blkdiag(J_1, J_2), planar rows (x, y, theta)
        self.R = np.zeros((6, 3), order="F")  # grasp map R(X)
        self.R[0, 0] = self.R[1, 1] = self.R[2, 2] = 1.0
        self.R[3, 0] = self.R[4, 1] = self.R[5, 2] = 1.0
        self.Jd = np.zeros((6, 6))  # blkdiag(Jd_1, Jd_2)
        self.XX = np.zeros((3, 2))  # columns Xd, Xd_r
        self.rdx = np.zeros(6)  # Rd(X, Xd) Xd_r
        self.Ys = np.zeros((6, _N_FULL_ARM))  # rows: Y_tau,1 (3 x 30); Y_tau,2
        self.z = np.zeros(3)
        self.q = np.zeros(6)
        self.qd = np.zeros(6)
        self.qd_r = np.zeros(6)
        self.qdd_r = np.zeros(6)
        self.A = np.zeros((6, 3))
        self.dets = np.zeros(2)


def _evaluate(reg: ObjectRegressor, data: RegressorData, X: Any, Xd: Any, Xd_r: Any,
              Xdd_r: Any, q: Any) -> tuple[np.ndarray, np.ndarray]:
    """Fill ``data`` (data.Ys = the arms' joint-torque regressors Y_tau,i stacked, 6 x 30) and
    return (A = J^-1 R (6, 3), Xdd_r (3,) validated)."""
    model = reg.model
    X = _vec3(X, "X")
    Xd = _vec3(Xd, "Xd")
    Xd_r = _vec3(Xd_r, "Xd_r")
    Xdd_r = _vec3(Xdd_r, "Xdd_r")
    if q is None:
        q = joint_configuration(model, data.os_data, X)
    elif q.__class__ is not np.ndarray or q.dtype is not _F64 or q.shape != (6,):
        try:
            q = np.asarray(q, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"q: expected a real array of shape (6,), got {q!r}", name="q",
                             expected=(6,), got=type(q).__name__) from exc
        if q.shape != (6,):
            raise ShapeError(f"q: expected shape (6,), got {q.shape}", name="q",
                             expected=(6,), got=q.shape)
    J, R, Jd, rdx = data.J, data.R, data.Jd, data.rdx
    arms = model.arms
    pd = data.pdata
    fids = model._fids
    q1, q2 = q[0:3], q[3:6]
    for i, qi in ((0, q1), (1, q2)):
        j6 = _jac(arms[i].model, pd[i], qi, fids[i], _LWA)
        k = 3 * i
        J[k:k + 2, k:k + 3] = j6[0:2]
        J[k + 2, k:k + 3] = j6[5]
    c, sn = math.cos(X[2]), math.sin(X[2])
    p = model._p
    r1x, r1y = c * p[0, 0] - sn * p[0, 1], sn * p[0, 0] + c * p[0, 1]
    r2x, r2y = c * p[1, 0] - sn * p[1, 1], sn * p[1, 0] + c * p[1, 1]
    R[0, 2], R[1, 2], R[3, 2], R[4, 2] = -r1y, r1x, -r2y, r2x
    ww = -float(Xd[2]) * float(Xd_r[2])  # Rd_i Xd_r = -thetad thetad_r (r_ix, r_iy, 0)
    rdx[0], rdx[1], rdx[3], rdx[4] = ww * r1x, ww * r1y, ww * r2x, ww * r2y
    lu, piv, A, info = _dgesv(J, R)
    dg = lu.diagonal()
    d1 = dg[0] * dg[1] * dg[2]
    d2 = dg[3] * dg[4] * dg[5]
    tol = model.det_tol
    if info != 0 or not (abs(d1) >= tol and abs(d2) >= tol):
        raise SingularConfigurationError(
            f"object regressor: expected |det J_i| >= {tol:g} for both arms, got |det J_1| = "
            f"{abs(d1):.3e}, |det J_2| = {abs(d2):.3e} at q = {q.tolist()}",
            expected=tol, got=(abs(d1), abs(d2)), q=np.array(q))
    XX = data.XX
    XX[:, 0] = Xd
    XX[:, 1] = Xd_r
    V = A.dot(XX)
    qd, qdr = V[:, 0], V[:, 1]
    for i, qi in ((0, q1), (1, q2)):
        m, d = arms[i].model, pd[i]
        k = 3 * i
        _jtv(m, d, qi, qd[k:k + 3])
        jd = _get_jd(m, d, fids[i], _LWA)
        Jd[k:k + 2, k:k + 3] = jd[0:2]
        Jd[k + 2, k:k + 3] = jd[5]
    rhs = R.dot(Xdd_r)
    rhs += rdx
    rhs -= Jd.dot(qdr)
    qddr, _ = _dgetrs(lu, piv, rhs)
    u1 = (qd + qdr) * _INV_2SQRT2
    u2 = (qd - qdr) * 0.5
    a1 = qddr * 0.5
    z = data.z
    Ys = data.Ys
    for i, qi in ((0, q1), (1, q2)):
        m, d = arms[i].model, pd[i]
        k = 3 * i
        blk = Ys[k:k + 3]
        np.multiply(_treg(m, d, qi, u1[k:k + 3], a1[k:k + 3]), 2.0, out=blk)
        blk -= _treg(m, d, qi, u2[k:k + 3], z)
    data.q, data.qd, data.qd_r, data.qdd_r, data.A = q, qd, qdr, qddr, A
    data.dets[0], data.dets[1] = d1, d2
    return A, Xdd_r


def regressor(reg: ObjectRegressor, data: RegressorData, X: np.ndarray, Xd: np.ndarray,
              Xd_r: np.ndarray, Xdd_r: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
    """Base-parameter regressor Y (3, 20) (a new array) with

        Y theta_true = M_cr(X) Xdd_r + C_cr(X, Xd) Xd_r + G_cr(X)   (N, N, N m)

    (module docstring; parameter order :attr:`ObjectRegressor.names`). X = (x0, y0, theta)
    object pose (m, m, rad), Xd its actual velocity (enters C_cr, i.e. qd = J^-1 R Xd), Xd_r,
    Xdd_r the reference velocity and acceleration (3,) (Slotine-Li: Xd_r = Xd_d - Lambda e).
    ``q`` (6,): the joint configuration closing the chain at X (not checked); ``None`` solves
    :func:`~flexdyn.assembly.object_space.joint_configuration` (default elbows).

    Cost: two Jacobian passes and two ``computeJointTorqueRegressor`` per arm (timing in
    tests/test_regressor.py). Raises :class:`ShapeError`, :class:`NonPhysicalError`
    (non-finite input) and :class:`SingularConfigurationError` (|det J_i| < model.det_tol).
    """
    A, Xdd_r = _evaluate(reg, data, X, Xd, Xd_r, Xdd_r, q)
    Y = np.empty((3, _N_BASE))
    # columns (ZZ, MX, MY) of links 1..3 of each arm: Pinocchio indices 9, 1, 2 (+ 10 (j - 1))
    Z = data.Ys[:, _ARM_COLS]
    Y[:, 0:9] = A[0:3].T.dot(Z[0:3])
    Y[:, 9:18] = A[3:6].T.dot(Z[3:6])
    g = reg._gxy
    Y[0, 18] = Xdd_r[0] - g[0]
    Y[1, 18] = Xdd_r[1] - g[1]
    Y[2, 18] = 0.0
    Y[0:2, 19] = 0.0
    Y[2, 19] = Xdd_r[2]
    return Y


def full_regressor(reg: ObjectRegressor, data: RegressorData, X: np.ndarray, Xd: np.ndarray,
                   Xd_r: np.ndarray, Xdd_r: np.ndarray, q: np.ndarray | None = None
                   ) -> np.ndarray:
    """Full-parameter regressor (3, 62): Y_full theta_full = Y theta_true (same identity as
    :func:`regressor`), columns in the order of :attr:`ObjectRegressor.full_names`
    (A_1^T Y_tau,1 | A_2^T Y_tau,2 | object (m, I))."""
    A, Xdd_r = _evaluate(reg, data, X, Xd, Xd_r, Xdd_r, q)
    Y = np.zeros((3, _N_FULL))
    Y[:, 0:30] = A[0:3].T.dot(data.Ys[0:3])
    Y[:, 30:60] = A[3:6].T.dot(data.Ys[3:6])
    g = reg._gxy
    Y[0, 60] = Xdd_r[0] - g[0]
    Y[1, 60] = Xdd_r[1] - g[1]
    Y[2, 61] = Xdd_r[2]
    return Y


def param_error_rel(reg: ObjectRegressor, theta_hat: np.ndarray) -> float:
    """|theta_hat - theta_true| / |theta_true| (Euclidean norms over the 20 base parameters;
    dimensionless, mixes kg, kg m and kg m^2 as S3's parameter vector does)."""
    th = np.asarray(theta_hat, dtype=np.float64)
    if th.shape != (_N_BASE,):
        raise ShapeError(f"theta_hat: expected shape ({_N_BASE},), got {th.shape}",
                         name="theta_hat", expected=(_N_BASE,), got=th.shape)
    t = reg.theta_true
    return float(np.linalg.norm(th - t) / np.linalg.norm(t))


def identifiable_error_rel(reg: ObjectRegressor, theta_hat: np.ndarray) -> float:
    """|P (theta_hat - theta_true)| / |P theta_true|, P = :attr:`ObjectRegressor.
    identifiable_projector`: the part of the parameter error that the closed-chain regressor
    can see (zero when theta_hat differs from theta_true by a null direction only)."""
    th = np.asarray(theta_hat, dtype=np.float64)
    if th.shape != (_N_BASE,):
        raise ShapeError(f"theta_hat: expected shape ({_N_BASE},), got {th.shape}",
                         name="theta_hat", expected=(_N_BASE,), got=th.shape)
    P = reg.identifiable_projector
    return float(np.linalg.norm(P @ (th - reg.theta_true)) / np.linalg.norm(P @ reg.theta_true))
