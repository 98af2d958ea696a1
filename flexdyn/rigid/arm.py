"""Rigid serial arms on Pinocchio: an immutable :class:`ArmModel`, its :class:`ArmData`, and the
rigid-body algorithms as plain functions ``f(arm, data, state...)``.

Model (Featherstone, *Rigid Body Dynamics Algorithms*, 2008; Siciliano et al., *Robotics:
Modelling, Planning and Control*, 2009, ch. 7; S0 eq. "arm model")::

    M(q) qdd + C(q, qd) qd + G(q) = tau        (+ J^T f when a wrench f acts at a frame)

All quantities are SI (m, kg, s, rad, N, N m) and every pose, Jacobian and acceleration is in the
WORLD frame of the arm's :attr:`ArmModel.base` placement (the base is folded into the Pinocchio
model when the arm is built).

Every algorithm is one Pinocchio call (``crba``, ``computeCoriolisMatrix``,
``computeGeneralizedGravity``, ``nonLinearEffects``, ``aba``, ``rnea``, ``computeFrameJacobian``,
frame accelerations, energies) plus argument checks. Returned arrays are NEW arrays owned by the
caller (the Pinocchio 4.1 Python bindings copy out of ``pin.Data``): they may be kept and are not
overwritten by later calls. ``pin.SE3`` results are copies too.

Checks on every call (about 0.4 us per vector, against 1 to 3 us for the Pinocchio call): the
shape of ``q`` (nq,), ``v`` (nv,), ``tau``/``a`` (nv,) -> :class:`~flexdyn.errors.ShapeError`
naming the argument, expected vs got; non-finite values ->
:class:`~flexdyn.errors.NonPhysicalError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
import pinocchio as pin

from flexdyn.errors import NonPhysicalError, NotPlanarError, ShapeError, UnknownFrameError
from flexdyn.rigid.urdf_check import check_model

__all__ = [
    "ArmData",
    "ArmModel",
    "BaseLike",
    "as_se3",
    "coriolis_matrix",
    "forward_dynamics",
    "frame_bias_acceleration",
    "frame_jacobian",
    "frame_placement",
    "gravity",
    "inverse_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "nle",
    "planar_bias",
    "planar_jacobian",
    "planar_pose",
    "planar_terms",
    "spatial_terms",
    "potential_energy",
    "reduce_configuration",
    "saturate",
    "torque_ratio",
]

BaseLike: TypeAlias = pin.SE3 | tuple[Sequence[float], Sequence[float]]

_F64 = np.dtype(np.float64)
_PLANAR_ROWS = np.array([0, 1, 5])  # (x, y, theta_z) rows of a [linear; angular] 6-vector
_REFERENCES: dict[str, pin.ReferenceFrame] = {
    "world": pin.ReferenceFrame.WORLD,
    "local": pin.ReferenceFrame.LOCAL,
    "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
}
_REF_LOOKUP: dict[Any, pin.ReferenceFrame] = {**_REFERENCES, **{r: r for r in _REFERENCES.values()}}
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_PLANAR_TOL = 1e-12  # a joint axis counts as world z when |axis - (0, 0, +-1)| < this

# Bound once: saves the module attribute lookup on every call.
_crba = pin.crba
_coriolis = pin.computeCoriolisMatrix
_gravity = pin.computeGeneralizedGravity
_nle = pin.nonLinearEffects
_aba = pin.aba
_rnea = pin.rnea
_fk = pin.forwardKinematics
_update_frame = pin.updateFramePlacement
_frame_jacobian = pin.computeFrameJacobian
_frame_acc = pin.getFrameAcceleration
_frame_classical_acc = pin.getFrameClassicalAcceleration
_joint_jacobians = pin.computeJointJacobians
_get_frame_jacobian = pin.getFrameJacobian


# --------------------------------------------------------------------------------------------
# argument checks
# --------------------------------------------------------------------------------------------
def _as_vector(x: Any, n: int, name: str) -> np.ndarray:
    """Return ``x`` as a float64 (n,) array (no copy when it already is one) or raise."""
    if x.__class__ is not np.ndarray or x.dtype is not _F64:
        if np.iscomplexobj(x):  # float64 conversion would drop the imaginary part silently
            raise ShapeError(f"{name}: expected a real array of shape ({n},), got a complex "
                             f"one", name=name, expected="real", got="complex")
        try:
            x = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"{name}: expected a real array of shape ({n},), got {x!r}",
                             name=name, expected=(n,), got=type(x).__name__) from exc
    if x.shape != (n,):
        raise ShapeError(f"{name}: expected shape ({n},), got {x.shape}", name=name,
                         expected=(n,), got=x.shape)
    # The sum of the Python floats is finite unless a NaN/inf is present (or the sum overflows
    # near 1.8e308: then the exact check below passes the array). 0.2 us vs 1.3 us for
    # np.isfinite(x).all() on 6 entries.
    if not math.isfinite(sum(x.tolist())):
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise NonPhysicalError(
                f"{name}: expected finite values, got {x[bad].tolist()} at indices "
                f"{bad.tolist()}", name=name, expected="finite", got=x[bad].tolist())
    return x


def _check_data(arm: ArmModel, data: ArmData) -> Any:
    if data.nv != arm.nv or data.nq != arm.nq:
        raise ShapeError(f"data: expected ArmData of an arm with (nq, nv) = ({arm.nq}, {arm.nv}),"
                         f" got ({data.nq}, {data.nv})", name="data",
                         expected=(arm.nq, arm.nv), got=(data.nq, data.nv))
    return data.data


def _reference(reference: str | pin.ReferenceFrame) -> pin.ReferenceFrame:
    try:
        return _REF_LOOKUP[reference]
    except (KeyError, TypeError):
        valid = list(_REFERENCES)
        raise UnknownFrameError(f"reference: expected one of {valid}, got {reference!r}",
                                frame=reference, valid=valid, expected=valid,
                                got=reference) from None


def as_se3(base: BaseLike | None) -> pin.SE3:
    """``None`` -> identity; ``pin.SE3`` -> a copy; ``(xyz, rpy)`` -> SE3 with
    R = Rz(yaw) Ry(pitch) Rx(roll) (``pin.rpy.rpyToMatrix``) and translation xyz (m).

    Parameters
    ----------
    base : pinocchio.SE3 or tuple or None
        A placement, an ``(xyz [m] (3,), rpy [rad] (3,))`` pair, or None.
    """
    if base is None:
        return pin.SE3.Identity()
    if isinstance(base, pin.SE3):
        return pin.SE3(base)
    try:
        xyz, rpy = base
        xyz = np.asarray(xyz, dtype=np.float64)
        rpy = np.asarray(rpy, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"base: expected a pin.SE3 or an (xyz, rpy) pair, got {base!r}",
                         name="base", expected="SE3 or (xyz (3,), rpy (3,))",
                         got=repr(base)) from exc
    _as_vector(xyz, 3, "base xyz")
    _as_vector(rpy, 3, "base rpy")
    return pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------------------------
# model and data
# --------------------------------------------------------------------------------------------
class ArmModel:
    """Immutable description of a fixed-base arm: a placed ``pin.Model`` plus derived facts.

    Parameters
    ----------
    model : pinocchio.Model
        A Pinocchio model of the arm in its own root coordinates (as parsed from a URDF). It is
        COPIED; the copy gets the base placement and the gravity. Do not mutate :attr:`model`.
    name : str
        Label of the arm.
    ee_frame : str, optional
        End-effector frame name; default: the last BODY frame of the model (URDF order).
    base : pinocchio.SE3 or tuple, optional
        Root placement in the world (see :func:`as_se3`): premultiplies the placements of the
        joints whose parent is the universe and of the frames (and visual geometries) attached
        to the universe, so all Pinocchio results are in WORLD coordinates.
    gravity : array_like, shape (3,)
        World gravity (3,), m/s^2.
    visual_model : pinocchio.GeometryModel, optional
        Optional ``pin.GeometryModel`` of the visuals (copied, placed with the same base).
    locked_joints : sequence of str
        Names of the joints of the original (URDF) model that ``model`` has frozen
        (``pin.buildReducedModel``, see :func:`flexdyn.rigid.robots.load_arm`); informative.
    full_nq, kept_q, q_lock : int, sequence of int, ndarray, optional
        Size of the original configuration vector, the indices (into it) of the coordinates
        ``model`` keeps, and the original configuration (full_nq,) the locked joints are frozen
        at. Defaults: nothing locked. :func:`reduce_configuration` uses them.
    urdf_path : Path, optional
        The URDF file the model was parsed from (for viewers and messages).
    package_dirs : tuple of str
        Folders that resolve ``package://`` mesh paths of ``urdf_path``.

    Notes
    -----
    The model is checked on construction (:func:`flexdyn.rigid.urdf_check.check_model`):
    body inertias finite, symmetric and positive semi-definite, some moving mass, and M(q)
    positive definite at the neutral configuration.

    Attributes
    ----------
    model, name, nq, nv, base (copy of the SE3), ee_frame, ee_frame_id, frame_names,
    joint_names, locked_joints, full_nq, kept_q, q_lock, effort_limit (nv,) N m or N (URDF
    ``effort``; a zero means "not given" and becomes +inf), lower / upper (nq,) position
    limits (a joint whose URDF limits have lower >= upper, e.g. ``0, 0``, is unlimited:
    -inf / +inf), gravity (3,), is_planar (every joint is a 1-DOF revolute joint whose axis
    is +-world z, checked on the placed model at the neutral configuration), visual_model,
    urdf_path, package_dirs, q_neutral (nq,).
    Arrays are read-only.
    """

    __slots__ = (
        "model", "name", "nq", "nv", "_base", "ee_frame", "ee_frame_id", "frame_names",
        "joint_names", "effort_limit", "lower", "upper", "gravity", "is_planar", "visual_model",
        "urdf_path", "package_dirs", "q_neutral", "_fids", "_theta0", "_planar_w", "_frozen",
        "locked_joints", "full_nq", "kept_q", "q_lock",
    )

    def __init__(self, model: pin.Model, *, name: str, ee_frame: str | None = None,
                 base: BaseLike | None = None,
                 gravity: Sequence[float] | np.ndarray = (0.0, 0.0, -9.81),
                 visual_model: pin.GeometryModel | None = None, urdf_path: Path | None = None,
                 package_dirs: tuple[str, ...] = (), locked_joints: Sequence[str] = (),
                 full_nq: int | None = None, kept_q: Sequence[int] | None = None,
                 q_lock: np.ndarray | None = None) -> None:
        s = object.__setattr__
        base_se3 = as_se3(base)
        g = _as_vector(gravity, 3, "gravity").copy()
        check_model(model, pin.neutral(model), str(urdf_path or name), "q_neutral")
        model = model.copy()
        model.name = str(name)
        for j in range(1, model.njoints):
            if model.parents[j] == 0:
                model.jointPlacements[j] = base_se3 * model.jointPlacements[j]
        for f in range(1, model.nframes):
            if model.frames[f].parentJoint == 0:
                model.frames[f].placement = base_se3 * model.frames[f].placement
        model.gravity = pin.Motion(g, np.zeros(3))
        if visual_model is not None:
            visual_model = visual_model.copy()
            for k in range(visual_model.ngeoms):
                if visual_model.geometryObjects[k].parentJoint == 0:
                    visual_model.geometryObjects[k].placement = (
                        base_se3 * visual_model.geometryObjects[k].placement)

        frame_names = tuple(f.name for f in model.frames)
        fids: dict[str, int] = {}
        for i, n in enumerate(frame_names):  # first occurrence wins, as in model.getFrameId
            fids.setdefault(n, i)
        if ee_frame is None:
            bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
            ee_frame = bodies[-1] if bodies else frame_names[-1]
        if ee_frame not in fids:
            raise UnknownFrameError(
                f"ee_frame: expected one of the frames of {name!r} {list(frame_names)}, got "
                f"{ee_frame!r}", frame=ee_frame, valid=list(frame_names),
                expected=list(frame_names), got=ee_frame)

        effort = np.array(model.effortLimit, dtype=np.float64)
        effort[effort <= 0.0] = np.inf
        lower = np.array(model.lowerPositionLimit, dtype=np.float64)
        upper = np.array(model.upperPositionLimit, dtype=np.float64)
        unlimited = lower >= upper
        lower[unlimited] = -np.inf
        upper[unlimited] = np.inf

        q0 = pin.neutral(model)
        data = model.createData()
        pin.computeJointJacobians(model, data, q0)
        pin.updateFramePlacements(model, data)
        signs = np.zeros(model.nv)
        planar = model.nq == model.nv
        for j in range(1, model.njoints):
            if model.nqs[j] != 1 or model.nvs[j] != 1:
                planar = False
                continue
            # a one-dof model comes back as a (6,) vector
            col = np.asarray(pin.getJointJacobian(model, data, j, _LWA)).reshape(6, -1)[
                :, model.idx_vs[j]]
            lin, ang = col[:3], col[3:]
            if (np.abs(lin).max() < _PLANAR_TOL and abs(ang[0]) < _PLANAR_TOL
                    and abs(ang[1]) < _PLANAR_TOL and abs(abs(ang[2]) - 1.0) < _PLANAR_TOL):
                signs[model.idx_vs[j]] = np.sign(ang[2])
            else:
                planar = False
        theta0 = np.array([math.atan2(data.oMf[f].rotation[1, 0], data.oMf[f].rotation[0, 0])
                           for f in range(model.nframes)])
        w = np.zeros((model.nframes, model.nv))
        if planar:
            for f in range(model.nframes):
                for j in model.supports[model.frames[f].parentJoint]:
                    if j > 0:
                        w[f, model.idx_vs[j]] = signs[model.idx_vs[j]]

        s(self, "model", model)
        s(self, "name", str(name))
        s(self, "nq", int(model.nq))
        s(self, "nv", int(model.nv))
        s(self, "_base", base_se3)
        s(self, "ee_frame", ee_frame)
        s(self, "ee_frame_id", fids[ee_frame])
        s(self, "frame_names", frame_names)
        s(self, "joint_names", tuple(model.names[1:]))
        s(self, "effort_limit", _readonly(effort))
        s(self, "lower", _readonly(lower))
        s(self, "upper", _readonly(upper))
        s(self, "gravity", _readonly(g))
        s(self, "is_planar", bool(planar))
        s(self, "visual_model", visual_model)
        s(self, "urdf_path", urdf_path)
        s(self, "package_dirs", tuple(package_dirs))
        s(self, "q_neutral", _readonly(q0))
        s(self, "_fids", fids)
        s(self, "_theta0", _readonly(theta0))
        s(self, "_planar_w", _readonly(w))
        full = int(model.nq if full_nq is None else full_nq)
        kept = np.arange(model.nq) if kept_q is None else np.asarray(kept_q, dtype=np.int64)
        if kept.shape != (model.nq,):
            raise ShapeError(f"kept_q: expected {model.nq} indices, got {kept.shape}",
                             name="kept_q", expected=(model.nq,), got=kept.shape)
        lock = np.zeros(full) if q_lock is None else np.asarray(q_lock, dtype=np.float64)
        s(self, "locked_joints", tuple(str(n) for n in locked_joints))
        s(self, "full_nq", full)
        kept = kept.copy()
        kept.setflags(write=False)
        s(self, "kept_q", kept)
        s(self, "q_lock", _readonly(lock))
        s(self, "_frozen", True)

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"ArmModel is immutable: cannot set {key!r}")

    def __getstate__(self) -> dict[str, Any]:
        """Pickling: the slots (``pin.Model`` and ``pin.GeometryModel`` pickle themselves)."""
        return {k: getattr(self, k) for k in self.__slots__}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickling: the slots set past the immutability guard, arrays read-only again."""
        for k, v in state.items():
            if isinstance(v, np.ndarray):
                v.setflags(write=False)
            object.__setattr__(self, k, v)

    def __delattr__(self, key: str) -> None:
        raise AttributeError(f"ArmModel is immutable: cannot delete {key!r}")

    def __repr__(self) -> str:
        return (f"ArmModel(name={self.name!r}, nq={self.nq}, nv={self.nv}, "
                f"ee_frame={self.ee_frame!r}, is_planar={self.is_planar})")

    @property
    def base(self) -> pin.SE3:
        """Root placement in the world (a copy)."""
        return pin.SE3(self._base)

    def frame_id(self, name: str) -> int:
        """Index of frame ``name`` in ``model.frames``; :class:`UnknownFrameError` if absent.

        Parameters
        ----------
        name : str
            Frame name.
        """
        try:
            return self._fids[name]
        except (KeyError, TypeError):
            valid = list(self.frame_names)
            raise UnknownFrameError(
                f"frame: expected one of the frames of {self.name!r} {valid}, got {name!r}",
                frame=name, valid=valid, expected=valid, got=name) from None

    def create_data(self) -> ArmData:
        """A new :class:`ArmData` (one per thread / per simulation)."""
        return ArmData(self)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """Uniform sample inside the position limits (unlimited coordinates in [-pi, pi]),
        normalised on the configuration manifold (continuous joints). Shape (nq,).

        Parameters
        ----------
        rng : numpy.random.Generator
            Source of random numbers (seeded by the caller).
        """
        lo = np.where(np.isfinite(self.lower), self.lower, -np.pi)
        hi = np.where(np.isfinite(self.upper), self.upper, np.pi)
        return pin.normalize(self.model, rng.uniform(lo, hi))


class ArmData:
    """Work data of one :class:`ArmModel`: a ``pin.Data`` plus arrays allocated once.

    Attributes: ``data`` (pin.Data), ``nq``, ``nv``, ``a_zero`` (nv,) zeros (read-only) used
    for bias accelerations.

    Parameters
    ----------
    arm : ArmModel
        The arm whose work data this is (sizes nq, nv).
    """

    __slots__ = ("data", "nq", "nv", "a_zero")

    def __init__(self, arm: ArmModel) -> None:
        self.data = arm.model.createData()
        self.nq = arm.nq
        self.nv = arm.nv
        self.a_zero = np.zeros(arm.nv)
        self.a_zero.setflags(write=False)


def _fid(arm: ArmModel, frame: str | int) -> int:
    if frame.__class__ is str:
        fid = arm._fids.get(frame)
        if fid is not None:
            return fid
        return arm.frame_id(frame)  # raises UnknownFrameError
    if isinstance(frame, int | np.integer) and 0 <= frame < len(arm.frame_names):
        return int(frame)
    return arm.frame_id(frame)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# joint-space dynamics
# --------------------------------------------------------------------------------------------
def mass_matrix(arm: ArmModel, data: ArmData, q: np.ndarray) -> np.ndarray:
    """Joint-space inertia matrix M(q), (nv, nv), FULL symmetric, kg m^2 (CRBA, Featherstone
    2008 sec. 6.2; ``pin.crba``, whose Python binding already mirrors the upper triangle).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    """
    q = _as_vector(q, arm.nq, "q")
    return _crba(arm.model, _check_data(arm, data), q)


def coriolis_matrix(arm: ArmModel, data: ArmData, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Coriolis/centrifugal matrix C(q, v), (nv, nv), with Mdot - 2 C skew-symmetric (the
    Christoffel-symbol factorisation; Siciliano et al. 2009 eq. 7.49;
    ``pin.computeCoriolisMatrix``). C(q, v) v is the velocity-product part of the torques.

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    v : ndarray, shape (nv,)
        Joint velocities [rad/s, m/s].
    """
    q = _as_vector(q, arm.nq, "q")
    v = _as_vector(v, arm.nv, "v")
    return _coriolis(arm.model, _check_data(arm, data), q, v)


def gravity(arm: ArmModel, data: ArmData, q: np.ndarray) -> np.ndarray:
    """Generalised gravity G(q) = dU/dq, (nv,), N m (``pin.computeGeneralizedGravity``, with the
    arm's world gravity vector).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    """
    q = _as_vector(q, arm.nq, "q")
    return _gravity(arm.model, _check_data(arm, data), q)


def nle(arm: ArmModel, data: ArmData, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Non-linear effects C(q, v) v + G(q), (nv,), N m (RNEA with zero acceleration;
    ``pin.nonLinearEffects``).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    v : ndarray, shape (nv,)
        Joint velocities [rad/s, m/s].
    """
    q = _as_vector(q, arm.nq, "q")
    v = _as_vector(v, arm.nv, "v")
    return _nle(arm.model, _check_data(arm, data), q, v)


def forward_dynamics(arm: ArmModel, data: ArmData, q: np.ndarray, v: np.ndarray,
                     tau: np.ndarray) -> np.ndarray:
    """Joint accelerations qdd = M^-1 (tau - C v - G), (nv,), rad/s^2 (ABA, Featherstone 2008
    sec. 7.3; ``pin.aba``).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    v : ndarray, shape (nv,)
        Joint velocities [rad/s, m/s].
    tau : ndarray, shape (nv,)
        Joint torques [N m] (forces [N] on prismatic joints).
    """
    q = _as_vector(q, arm.nq, "q")
    v = _as_vector(v, arm.nv, "v")
    tau = _as_vector(tau, arm.nv, "tau")
    return _aba(arm.model, _check_data(arm, data), q, v, tau)


def inverse_dynamics(arm: ArmModel, data: ArmData, q: np.ndarray, v: np.ndarray,
                     a: np.ndarray) -> np.ndarray:
    """Torques tau = M a + C v + G, (nv,), N m (RNEA, Featherstone 2008 sec. 5.3;
    ``pin.rnea``).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    v : ndarray, shape (nv,)
        Joint velocities [rad/s, m/s].
    a : ndarray, shape (nv,)
        Joint accelerations [rad/s^2, m/s^2].
    """
    q = _as_vector(q, arm.nq, "q")
    v = _as_vector(v, arm.nv, "v")
    a = _as_vector(a, arm.nv, "a")
    return _rnea(arm.model, _check_data(arm, data), q, v, a)


def kinetic_energy(arm: ArmModel, data: ArmData, q: np.ndarray, v: np.ndarray) -> float:
    """T = 1/2 v^T M(q) v, J (``pin.computeKineticEnergy``).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    v : ndarray, shape (nv,)
        Joint velocities [rad/s, m/s].
    """
    q = _as_vector(q, arm.nq, "q")
    v = _as_vector(v, arm.nv, "v")
    return float(pin.computeKineticEnergy(arm.model, _check_data(arm, data), q, v))


def potential_energy(arm: ArmModel, data: ArmData, q: np.ndarray) -> float:
    """U = -sum_k m_k g . c_k (c_k the world centre of mass of body k), J, with the arm's
    gravity; zero at the world origin (``pin.computePotentialEnergy``). Bodies welded to the
    universe do not move and are not counted. G(q) = dU/dq.

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    """
    q = _as_vector(q, arm.nq, "q")
    return float(pin.computePotentialEnergy(arm.model, _check_data(arm, data), q))


# --------------------------------------------------------------------------------------------
# frames
# --------------------------------------------------------------------------------------------
def frame_placement(arm: ArmModel, data: ArmData, q: np.ndarray, frame: str | int) -> pin.SE3:
    """World placement oMf of ``frame`` (a name or an index), a new ``pin.SE3`` (m, rad).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    frame : str or int
        Frame name or index in ``arm.model.frames``.
    """
    q = _as_vector(q, arm.nq, "q")
    fid = _fid(arm, frame)
    d = _check_data(arm, data)
    _fk(arm.model, d, q)
    return _update_frame(arm.model, d, fid)


def frame_jacobian(arm: ArmModel, data: ArmData, q: np.ndarray, frame: str | int,
                   reference: str | pin.ReferenceFrame = "local_world_aligned") -> np.ndarray:
    """Frame Jacobian J(q), (6, nv): rows 0-2 LINEAR velocity, rows 3-5 ANGULAR velocity.

    ``reference``:

    * ``"local_world_aligned"`` (default): velocity of the frame ORIGIN and angular velocity,
      both in world axes (d/dt of the world position of the origin = J[:3] v);
    * ``"world"``: spatial velocity in world coordinates (linear part = velocity of the body
      point passing through the world origin);
    * ``"local"``: body velocity in the frame's own axes.

    (Featherstone 2008 sec. 2.9; ``pin.computeFrameJacobian``.)

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    frame : str or int
        Frame name or index in ``arm.model.frames``.
    reference : str or pinocchio.ReferenceFrame
        ``"local_world_aligned"`` (default), ``"world"`` or ``"local"`` (or the Pinocchio
        enum).
    """
    q = _as_vector(q, arm.nq, "q")
    return _frame_jacobian(arm.model, _check_data(arm, data), q, _fid(arm, frame),
                           _reference(reference))


def frame_bias_acceleration(arm: ArmModel, data: ArmData, q: np.ndarray, v: np.ndarray,
                            frame: str | int,
                            reference: str | pin.ReferenceFrame = "local_world_aligned"
                            ) -> np.ndarray:
    """Jdot(q, v) v, (6,) [linear; angular], for the Jacobian of :func:`frame_jacobian` in the
    same ``reference``: the frame acceleration at zero joint acceleration, so that
    d/dt (J v) = J qdd + Jdot v in every reference.

    * ``"local_world_aligned"``: the CLASSICAL acceleration (second time derivative of the
      world position of the frame origin; angular acceleration in world axes),
      ``pin.getFrameClassicalAcceleration``;
    * ``"world"`` / ``"local"``: the spatial acceleration in that frame,
      ``pin.getFrameAcceleration``.

    (Featherstone 2008 sec. 2.11 on spatial vs classical acceleration.)

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    v : ndarray, shape (nv,)
        Joint velocities [rad/s, m/s].
    frame : str or int
        Frame name or index in ``arm.model.frames``.
    reference : str or pinocchio.ReferenceFrame
        ``"local_world_aligned"`` (default), ``"world"`` or ``"local"`` (or the Pinocchio
        enum).
    """
    q = _as_vector(q, arm.nq, "q")
    v = _as_vector(v, arm.nv, "v")
    ref = _reference(reference)
    fid = _fid(arm, frame)
    d = _check_data(arm, data)
    _fk(arm.model, d, q, v, data.a_zero)
    if ref == _LWA:
        return _frame_classical_acc(arm.model, d, fid, ref).vector
    return _frame_acc(arm.model, d, fid, ref).vector


# --------------------------------------------------------------------------------------------
# planar view (S0: rows x, y, orientation)
# --------------------------------------------------------------------------------------------
def planar_pose(arm: ArmModel, data: ArmData, q: np.ndarray, frame: str | int) -> np.ndarray:
    """(x, y, theta_z) of ``frame`` in the world, (3,) (m, m, rad): S0 eq. (1),
    x_e = x_b + sum_k l_k cos(q_1 + ... + q_k), y likewise with sin, theta = q_1 + q_2 + q_3.

    theta_z is the angle of the frame's x axis in the world x-y plane. For a planar arm
    (:attr:`ArmModel.is_planar`) it is UNWRAPPED: theta0 + sum_k s_k q_k over the joints
    supporting the frame (s_k = +-1 the world-z sign of joint k's axis, theta0 the angle at
    the neutral configuration), so it is continuous along trajectories.

    Raises :class:`~flexdyn.errors.NotPlanarError` for an arm that is not planar (a pose in
    the x-y plane does not describe it; use :func:`frame_placement`).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    frame : str or int
        Frame name or index in ``arm.model.frames``.
    """
    if not arm.is_planar:
        raise NotPlanarError(f"planar_pose: expected a planar arm (every joint about world z), "
                             f"got {arm.name!r} with joints off that axis", arm=arm.name,
                             expected="planar arm", got=arm.name)
    q = _as_vector(q, arm.nq, "q")
    fid = _fid(arm, frame)
    d = _check_data(arm, data)
    _fk(arm.model, d, q)
    p = _update_frame(arm.model, d, fid).translation
    theta = arm._theta0[fid] + arm._planar_w[fid].dot(q)
    return np.array((p[0], p[1], theta))


def planar_jacobian(arm: ArmModel, data: ArmData, q: np.ndarray, frame: str | int
                    ) -> np.ndarray:
    """Planar Jacobian (3, nv), rows (x, y, theta_z): rows (0, 1, 5) of the
    ``local_world_aligned`` frame Jacobian (S0 "arm model": the orientation row of a planar
    arm is all ones when every axis is +z).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    frame : str or int
        Frame name or index in ``arm.model.frames``.
    """
    q = _as_vector(q, arm.nq, "q")
    J = _frame_jacobian(arm.model, _check_data(arm, data), q, _fid(arm, frame), _LWA)
    return J[_PLANAR_ROWS]


def planar_bias(arm: ArmModel, data: ArmData, q: np.ndarray, v: np.ndarray,
                frame: str | int) -> np.ndarray:
    """Planar bias acceleration Jdot v, (3,) rows (x, y, theta_z) (m/s^2, m/s^2, rad/s^2):
    rows (0, 1, 5) of the classical frame acceleration at zero joint acceleration.

    Parameters
    ----------
    arm : ArmModel
        The arm.
    data : ArmData
        Work data of ``arm`` (:meth:`ArmModel.create_data`); overwritten.
    q : ndarray, shape (nq,)
        Joint configuration [rad, m].
    v : ndarray, shape (nv,)
        Joint velocities [rad/s, m/s].
    frame : str or int
        Frame name or index in ``arm.model.frames``.
    """
    q = _as_vector(q, arm.nq, "q")
    v = _as_vector(v, arm.nv, "v")
    fid = _fid(arm, frame)
    d = _check_data(arm, data)
    _fk(arm.model, d, q, v, data.a_zero)
    return _frame_classical_acc(arm.model, d, fid, _LWA).vector[_PLANAR_ROWS]


def planar_terms(arm: ArmModel, data: ArmData, q: np.ndarray, v: np.ndarray,
                 frames: Sequence[int]) -> tuple[np.ndarray, np.ndarray, list[tuple]]:
    """Everything a planar closed-chain step needs from one arm, in one Pinocchio pass:
    M (nv, nv), nle (nv,), and for each frame index in ``frames`` the triple
    (planar_pose (3,), planar_jacobian (3, nv), planar_bias (3,)) -- the same values as the
    separate functions above (tested), without repeating the kinematics per call.

    The hot path of :mod:`flexdyn.assembly.planar`: no argument checks beyond the arm's own
    (q, v of shape (nv,)); frames are indices (:meth:`ArmModel.frame_id`).
    """
    model, d = arm.model, data.data
    M = _crba(model, d, q)
    h = _nle(model, d, q, v)
    _joint_jacobians(model, d, q)
    _fk(model, d, q, v, data.a_zero)
    out = []
    planar = arm.is_planar
    for fid in frames:
        X = _update_frame(model, d, fid)
        J = _get_frame_jacobian(model, d, fid, _LWA)[_PLANAR_ROWS]
        acc = _frame_classical_acc(model, d, fid, _LWA).vector[_PLANAR_ROWS]
        p = X.translation
        if planar:
            theta = arm._theta0[fid] + arm._planar_w[fid].dot(q)
        else:
            R = X.rotation
            theta = math.atan2(R[1, 0], R[0, 0])
        out.append((np.array((p[0], p[1], theta)), J, acc))
    return M, h, out


def planar_chain_spec(arm: ArmModel, frames: Sequence[int]) -> tuple | None:
    """Constants of the compiled planar-arm kernel :func:`flexdyn.beam.floating_kernels.
    chain_terms` for ``frames`` (indices), from the Pinocchio model at q = 0: (par, sgn, o0,
    c0, m, izz, fb, f0, grav) (the kernel's argument order without q, v, damp and the output
    arrays). None when the arm is not planar (:attr:`ArmModel.is_planar`). The kernel is tested
    against :func:`planar_terms` (tests/test_kernels.py)."""
    if not arm.is_planar:
        return None
    model = arm.model
    d = model.createData()
    q0 = np.zeros(model.nq)
    pin.computeJointJacobians(model, d, q0)
    pin.updateFramePlacements(model, d)
    nv = model.nv
    par = np.full(nv, -1, dtype=np.int64)
    sgn = np.zeros(nv)
    o0 = np.zeros((nv, 2))
    c0 = np.zeros((nv, 2))
    m = np.zeros(nv)
    izz = np.zeros(nv)
    for j in range(1, model.njoints):
        i = model.idx_vs[j]
        p = model.parents[j]
        par[i] = model.idx_vs[p] if p > 0 else -1
        Jj = np.asarray(pin.getJointJacobian(model, d, j, _LWA)).reshape(6, -1)
        sgn[i] = math.copysign(1.0, Jj[5, i])
        X = d.oMi[j]
        Y = model.inertias[j]
        o0[i] = X.translation[:2]
        c0[i] = X.act(Y.lever)[:2]
        m[i] = Y.mass
        izz[i] = (X.rotation @ Y.inertia @ X.rotation.T)[2, 2]
    if np.any(par >= np.arange(nv)):
        return None  # the kernel needs parents before children
    fb = np.array([model.idx_vs[model.frames[f].parentJoint] if model.frames[f].parentJoint > 0
                   else -1 for f in frames], dtype=np.int64)
    f0 = np.array([[*d.oMf[f].translation[:2], arm._theta0[f]] for f in frames],
                  dtype=np.float64).reshape(-1, 3)
    return par, sgn, o0, c0, m, izz, fb, f0, np.array(arm.gravity[:2], dtype=np.float64)


def spatial_terms(arm: ArmModel, data: ArmData, q: np.ndarray, v: np.ndarray,
                  frames: Sequence[int]) -> tuple[np.ndarray, np.ndarray, list[tuple]]:
    """The spatial counterpart of :func:`planar_terms`: M (nv, nv), nle (nv,) and per frame
    (oMf ``pin.SE3``, J (6, nv) LOCAL_WORLD_ALIGNED, classical Jdot v (6,)), linear rows first,
    in one Pinocchio pass (no argument checks: hot path)."""
    model, d = arm.model, data.data
    M = _crba(model, d, q)
    h = _nle(model, d, q, v)
    pin.computeJointJacobians(model, d, q)
    _fk(model, d, q, v, data.a_zero)
    out = []
    for fid in frames:
        X = _update_frame(model, d, fid)
        J = pin.getFrameJacobian(model, d, fid, _LWA)
        acc = _frame_classical_acc(model, d, fid, _LWA).vector
        out.append((pin.SE3(X), J, acc))
    return M, h, out


# --------------------------------------------------------------------------------------------
# actuator limits
# --------------------------------------------------------------------------------------------
def saturate(arm: ArmModel, tau: np.ndarray) -> np.ndarray:
    """tau clipped to [-effort_limit, effort_limit] (a new (nv,) array; N m or N).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    tau : ndarray, shape (nv,)
        Joint torques [N m] (forces [N] on prismatic joints).
    """
    tau = _as_vector(tau, arm.nv, "tau")
    return np.clip(tau, -arm.effort_limit, arm.effort_limit)


def torque_ratio(arm: ArmModel, tau: np.ndarray) -> float:
    """max_k |tau_k| / effort_limit_k (> 1 means a limit is exceeded; joints without a limit
    contribute 0).

    Parameters
    ----------
    arm : ArmModel
        The arm.
    tau : ndarray, shape (nv,)
        Joint torques [N m] (forces [N] on prismatic joints).
    """
    tau = _as_vector(tau, arm.nv, "tau")
    return float(np.max(np.abs(tau) / arm.effort_limit)) if arm.nv else 0.0


# --------------------------------------------------------------------------------------------
# locked joints
# --------------------------------------------------------------------------------------------
def reduce_configuration(arm: ArmModel, q: Sequence[float] | np.ndarray, name: str = "q0"
                         ) -> np.ndarray:
    """The arm's configuration (nq,) from ``q`` given either with ``arm.nq`` values (the
    unlocked joints) or with ``arm.full_nq`` values (every joint of the URDF, the locked ones
    at the positions they are locked at, :attr:`ArmModel.q_lock`, rad or m).

    Raises
    ------
    ShapeError
        ``q`` has another length, is complex, or not finite (names ``name``, expected vs got).
    NonPhysicalError
        The full-length ``q`` puts a locked joint elsewhere than where it is locked.
    """
    if np.iscomplexobj(q):
        raise ShapeError(f"{name}: expected real values, got complex ones", name=name,
                         expected="real", got="complex")
    try:
        x = np.asarray(q, dtype=np.float64).ravel()
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name}: expected {arm.nq} numbers, got {q!r}", name=name,
                         expected=arm.nq, got=repr(q)) from exc
    if x.size == arm.nq:
        return _as_vector(x, arm.nq, name).copy()
    if x.size == arm.full_nq and arm.locked_joints:
        _as_vector(x, arm.full_nq, name)
        locked = np.setdiff1d(np.arange(arm.full_nq), arm.kept_q)
        off = locked[np.abs(x[locked] - arm.q_lock[locked]) > 1e-12]
        if off.size:
            k = int(off[0])
            raise NonPhysicalError(
                f"{name}[{k}]: expected {arm.q_lock[k]:g} (a locked joint of "
                f"{arm.name!r}: {', '.join(arm.locked_joints)}), got {x[k]:g}", name=name,
                expected=float(arm.q_lock[k]), got=float(x[k]))
        return x[arm.kept_q].copy()
    if arm.locked_joints:
        expected = f"{arm.nq} values (the unlocked joints) or {arm.full_nq} (every joint)"
    else:
        expected = f"{arm.nq} values"
    raise ShapeError(f"{name}: expected {expected} for {arm.name!r}, got {x.size}", name=name,
                     expected=expected, got=int(x.size))
