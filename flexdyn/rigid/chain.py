"""Packed constants of a serial arm for the compiled rigid-body kernels, and the calls.

A Pinocchio model (or an :class:`~flexdyn.rigid.arm.ArmModel`, whose model already carries the
base placement and the world gravity) becomes a :class:`ChainSpec`: a namedtuple of read-only
arrays read at q = 0 (parent indices, joint types and axes, joint placements, link inertias,
frames, gravity, damping, armature). A :class:`ChainWork` holds every output and scratch array,
allocated once. The compiled kernel ``evaluate(spec, work, q, v, what)`` of
:mod:`flexdyn.rigid._chain_kernels` (:data:`KERNELS`; ``what`` a bit mask of :data:`WHAT`)
writes into ``work``; since the chain is data (array contents and shapes), one compiled
version serves every robot and parameter set, and numba's on-disk cache is reused across
processes::

    spec = chain_spec(arm, frames=["tool0"])   # constants, read-only
    work = chain_work(spec)                    # outputs, overwritten by every call
    arm_terms(spec, work, q, v)                # work.M, work.nle, work.oMf, work.J, work.Jdv

Model (Featherstone, *Rigid Body Dynamics Algorithms*, 2008)::

    M(q) qdd + C(q, qd) qd + g(q) + D qd = tau

with M by the composite-rigid-body algorithm (ch. 6, armature on the diagonal), the bias forces
nle = C qd + g + D qd by recursive Newton-Euler at zero joint acceleration (ch. 5), D the
diagonal viscous damping of the spec (N m s/rad or N s/m). Everything is in WORLD coordinates
(the frame of the model's universe): placements are homogeneous 4 x 4 matrices (m), frame
Jacobians are LOCAL_WORLD_ALIGNED (velocity of the frame origin and angular velocity in world
axes, LINEAR rows first, as :func:`flexdyn.rigid.arm.frame_jacobian`), ``Jdv`` the classical
frame acceleration at zero joint acceleration (:func:`flexdyn.rigid.arm.
frame_bias_acceleration`). Equal to Pinocchio's ``crba``, ``nonLinearEffects``,
``computeGeneralizedGravity``, ``getFrameJacobian``, ``getFrameClassicalAcceleration``,
``computeKineticEnergy`` and ``computePotentialEnergy`` to round-off
(tests/test_chain_kernels.py).

Joints: revolute (``RX``, ``RY``, ``RZ``, unaligned), prismatic (``PX``, ``PY``, ``PZ``,
unaligned) and continuous (``RUBX``, ``RUBY``, ``RUBZ``, unaligned; two configuration entries
(cos, sin)); fixed URDF joints are folded into their parent body by Pinocchio. Other joint
types raise :class:`~flexdyn.errors.UnsupportedJointError`.

The Python functions check ``q``/``v`` (shape, dtype) on every call and the spec/work pair once
(shapes, dtypes, index ranges), then call the compiled code through its entry point: the
generic numba dispatch would re-type the two namedtuples on every call (about 10 us).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numba
import numpy as np
import pinocchio as pin

from flexdyn.errors import NonPhysicalError, ShapeError, UnknownFrameError, UnsupportedJointError
from flexdyn.rigid import _chain_kernels as _K
from flexdyn.rigid.arm import ArmModel

__all__ = [
    "CONTINUOUS",
    "KERNELS",
    "PRISMATIC",
    "REVOLUTE",
    "WHAT",
    "ChainSpec",
    "ChainWork",
    "arm_terms",
    "bias_forces",
    "chain_spec",
    "chain_work",
    "energies",
    "forward_kinematics",
    "frame_bias_accelerations",
    "frame_jacobians",
    "gravity_torque",
    "mass_matrix",
]

REVOLUTE = 0
PRISMATIC = 1
CONTINUOUS = 2

_JOINT_TYPES: dict[str, int] = {
    **{f"JointModelR{a}": REVOLUTE for a in "XYZ"},
    "JointModelRevoluteUnaligned": REVOLUTE,
    **{f"JointModelP{a}": PRISMATIC for a in "XYZ"},
    "JointModelPrismaticUnaligned": PRISMATIC,
    **{f"JointModelRUB{a}": CONTINUOUS for a in "XYZ"},
    "JointModelRevoluteUnboundedUnaligned": CONTINUOUS,
}
_AXIS_TOL = 1e-12  # the motion subspace read from Pinocchio must be a pure rotation/translation
_F64 = np.dtype(np.float64)
_I64 = np.dtype(np.int64)


class ChainSpec(NamedTuple):
    """Constants of a serial (tree) chain of nj 1-DOF joints at q = 0, read-only arrays.

    Joint i of the spec is Pinocchio joint i + 1 (Pinocchio orders parents before children).

    Attributes
    ----------
    joints : int64 (nj, 4)
        Per joint: parent joint (-1: the universe), type (:data:`REVOLUTE`,
        :data:`PRISMATIC`, :data:`CONTINUOUS`), first configuration index ``idx_q``, velocity
        index ``idx_v``.
    axis : float64 (nj, 3)
        Unit joint axis in the joint frame.
    placement : float64 (nj, 4, 4)
        Joint frame in the parent joint frame at q = 0 (homogeneous; the base placement is
        part of the joints attached to the universe), m.
    mass : float64 (nj,)
        Mass of each joint's body (fixed children folded in), kg.
    lever : float64 (nj, 3)
        Centre of mass in the joint frame, m.
    inertia : float64 (nj, 3, 3)
        Rotational inertia about the centre of mass, joint axes, kg m^2.
    frame_parent : int64 (nf,)
        Parent joint of each requested frame (-1: fixed in the world).
    frame_placement : float64 (nf, 4, 4)
        Frame in its parent joint frame (in the world when the parent is -1), m.
    frame_ids : int64 (nf,)
        Index of each frame in ``model.frames`` (for reference; not used by the kernels).
    gravity : float64 (3,)
        World gravity, m/s^2.
    damping : float64 (nv,)
        Joint viscous damping D (N m s/rad, N s/m), added to nle as D qd.
    armature : float64 (nv,)
        Rotor inertia on the diagonal of M (``model.armature``), kg m^2 or kg.
    """

    joints: np.ndarray
    axis: np.ndarray
    placement: np.ndarray
    mass: np.ndarray
    lever: np.ndarray
    inertia: np.ndarray
    frame_parent: np.ndarray
    frame_placement: np.ndarray
    frame_ids: np.ndarray
    gravity: np.ndarray
    damping: np.ndarray
    armature: np.ndarray


class ChainWork(NamedTuple):
    """Outputs and scratch of the kernels for one :class:`ChainSpec`; every call overwrites
    what it computes (copy to keep).

    Attributes
    ----------
    oMi : (nj, 4, 4)
        World placement of each joint frame.
    oMf : (nf, 4, 4)
        World placement of each spec frame.
    M : (nv, nv)
        Joint-space inertia matrix, full symmetric.
    nle : (nv,)
        C(q, qd) qd + g(q) + D qd.
    g : (nv,)
        Gravity torque g(q) = dU/dq.
    J : (nf, 6, nv)
        LOCAL_WORLD_ALIGNED frame Jacobians, linear rows first.
    Jdv : (nf, 6)
        Classical frame accelerations at zero joint acceleration (Jdot qd), linear first.
    energy : (2,)
        Kinetic and potential energy (T, U), J.
    body : (nj, 4, 6)
        Scratch: world motion subspace, spatial velocity, velocity-product acceleration and
        force of each body (spatial vectors at the world origin, linear first).
    composite : (nj, 10)
        Scratch: body / composite spatial inertias (m, m c, I_O upper triangle).
    """

    oMi: np.ndarray
    oMf: np.ndarray
    M: np.ndarray
    nle: np.ndarray
    g: np.ndarray
    J: np.ndarray
    Jdv: np.ndarray
    energy: np.ndarray
    body: np.ndarray
    composite: np.ndarray


KERNELS: dict[str, Any] = {"evaluate": _K.evaluate}
"""The compiled kernels (numba dispatchers) by name: ``evaluate(spec, work, q, v, what)``, the
outputs selected by a bit mask (:data:`WHAT`)."""

WHAT: dict[str, int] = {"mass_matrix": _K.MASS, "gravity": _K.GRAVITY, "nle": _K.BIAS,
                        "jacobian": _K.JACOBIAN, "frame_bias": _K.FRAME_BIAS,
                        "energy": _K.ENERGY, "all": _K.ALL}
"""Bits of the ``what`` argument of the ``evaluate`` kernel (forward kinematics is always
computed)."""


# --------------------------------------------------------------------------------------------
# building the constants
# --------------------------------------------------------------------------------------------
def _frozen(a: Any, dtype: np.dtype) -> np.ndarray:
    out = np.ascontiguousarray(np.array(a, dtype=dtype))
    out.setflags(write=False)
    return out


def _homogeneous(X: pin.SE3) -> np.ndarray:
    return np.array(X.homogeneous, dtype=np.float64)


def _frame_index(model: pin.Model, arm: ArmModel | None, frame: str | int) -> int:
    if arm is not None:
        if isinstance(frame, int | np.integer) and not isinstance(frame, bool):
            if 0 <= frame < model.nframes:
                return int(frame)
        return arm.frame_id(frame)  # type: ignore[arg-type]  # raises UnknownFrameError
    if isinstance(frame, int | np.integer) and not isinstance(frame, bool):
        if 0 <= frame < model.nframes:
            return int(frame)
    elif isinstance(frame, str) and model.existFrame(frame):
        return int(model.getFrameId(frame))
    valid = [f.name for f in model.frames]
    raise UnknownFrameError(f"frame: expected one of the frames of {model.name!r} {valid} or an "
                            f"index in [0, {model.nframes}), got {frame!r}", frame=frame,
                            valid=valid, expected=valid, got=frame)


def _per_joint(x: Any, nv: int, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name}: expected a real scalar or shape ({nv},), got {x!r}",
                         name=name, expected=(nv,), got=type(x).__name__) from exc
    if a.ndim == 0:
        a = np.full(nv, float(a))
    if a.shape != (nv,):
        raise ShapeError(f"{name}: expected a scalar or shape ({nv},), got {a.shape}",
                         name=name, expected=(nv,), got=a.shape)
    if not np.all(np.isfinite(a)):
        raise NonPhysicalError(f"{name}: expected finite values, got {a.tolist()}", name=name,
                               expected="finite", got=a.tolist())
    return a


def chain_spec(arm: ArmModel | pin.Model, frames: Sequence[str | int] = (), *,
               damping: float | Sequence[float] | np.ndarray | None = None) -> ChainSpec:
    """The packed constants of ``arm`` for the compiled kernels.

    Parameters
    ----------
    arm:
        An :class:`~flexdyn.rigid.arm.ArmModel` (its placed model: base pose and gravity
        included) or a ``pin.Model`` (used as it is: its universe is the world, its
        ``gravity.linear`` the gravity).
    frames:
        Frames (names or ``model.frames`` indices) whose placement, Jacobian and Jdot qd the
        kernels compute, in this order.
    damping:
        Joint viscous damping D, a scalar or (nv,) (N m s/rad, N s/m); default zero (as
        Pinocchio's ``nonLinearEffects``). The model's own ``damping`` field is not used.

    Raises
    ------
    UnsupportedJointError
        A joint is not a 1-DOF revolute, prismatic or continuous joint.
    UnknownFrameError, ShapeError, NonPhysicalError
        A frame is unknown; damping has the wrong shape or is not finite.
    """
    owner = arm if isinstance(arm, ArmModel) else None
    model: pin.Model = arm.model if owner is not None else arm
    nj = model.njoints - 1
    nv = model.nv
    data = model.createData()
    q0 = pin.neutral(model)
    joints = np.zeros((nj, 4), dtype=np.int64)
    axis = np.zeros((nj, 3))
    placement = np.zeros((nj, 4, 4))
    mass = np.zeros(nj)
    lever = np.zeros((nj, 3))
    inertia = np.zeros((nj, 3, 3))
    for j in range(1, model.njoints):
        name = model.joints[j].shortname()
        typ = _JOINT_TYPES.get(name)
        if typ is None or model.nvs[j] != 1:
            raise UnsupportedJointError(
                f"joint {model.names[j]!r}: expected a 1-DOF revolute, prismatic or continuous "
                f"joint ({sorted(_JOINT_TYPES)}), got {name}", joint=model.names[j],
                expected=sorted(_JOINT_TYPES), got=name)
        # motion subspace in the joint's own frame: (0, axis) revolute, (axis, 0) prismatic
        S = pin.computeJointJacobian(model, data, q0, j)[:, model.idx_vs[j]]
        lin, ang = (S[3:], S[:3]) if typ == PRISMATIC else (S[:3], S[3:])
        if np.abs(lin).max() > _AXIS_TOL or abs(np.linalg.norm(ang) - 1.0) > _AXIS_TOL:
            kind = "translation" if typ == PRISMATIC else "rotation"
            raise UnsupportedJointError(
                f"joint {model.names[j]!r}: expected a unit {kind} axis, got the motion "
                f"subspace {S.tolist()}",
                joint=model.names[j], expected="unit axis", got=S.tolist())
        i = j - 1
        p = model.parents[j]
        joints[i] = (p - 1, typ, model.idx_qs[j], model.idx_vs[j])
        axis[i] = ang
        placement[i] = _homogeneous(model.jointPlacements[j])
        Y = model.inertias[j]
        mass[i] = Y.mass
        lever[i] = Y.lever
        inertia[i] = Y.inertia
    fids = [_frame_index(model, owner, f) for f in frames]
    fparent = np.array([model.frames[f].parentJoint - 1 for f in fids], dtype=np.int64)
    fplace = np.array([_homogeneous(model.frames[f].placement) for f in fids],
                      dtype=np.float64).reshape(-1, 4, 4)
    damp = np.zeros(nv) if damping is None else _per_joint(damping, nv, "damping")
    return ChainSpec(
        joints=_frozen(joints, _I64), axis=_frozen(axis, _F64),
        placement=_frozen(placement, _F64), mass=_frozen(mass, _F64),
        lever=_frozen(lever, _F64), inertia=_frozen(inertia, _F64),
        frame_parent=_frozen(fparent, _I64), frame_placement=_frozen(fplace, _F64),
        frame_ids=_frozen(np.array(fids, dtype=np.int64), _I64),
        gravity=_frozen(model.gravity.linear, _F64), damping=_frozen(damp, _F64),
        armature=_frozen(model.armature, _F64))


def chain_work(spec: ChainSpec) -> ChainWork:
    """Zeroed output and scratch arrays for ``spec`` (one per simulation / thread)."""
    nq, nv = _dims(spec)
    nj = spec.joints.shape[0]
    nf = spec.frame_parent.shape[0]
    return ChainWork(oMi=np.zeros((nj, 4, 4)), oMf=np.zeros((nf, 4, 4)), M=np.zeros((nv, nv)),
                     nle=np.zeros(nv), g=np.zeros(nv), J=np.zeros((nf, 6, nv)),
                     Jdv=np.zeros((nf, 6)), energy=np.zeros(2), body=np.zeros((nj, 4, 6)),
                     composite=np.zeros((nj, 10)))


# --------------------------------------------------------------------------------------------
# checks
# --------------------------------------------------------------------------------------------
def _field(obj: Any, name: str, dtype: np.dtype, shape: tuple[int, ...], writeable: bool
           ) -> np.ndarray:
    a = getattr(obj, name)
    ok = (a.__class__ is np.ndarray and a.dtype == dtype and a.shape == shape
          and a.flags.c_contiguous and a.flags.writeable == writeable)
    if not ok:
        mode = "writeable" if writeable else "read-only"
        got = ((a.shape, str(a.dtype), "writeable" if a.flags.writeable else "read-only",
                "C" if a.flags.c_contiguous else "non-C") if isinstance(a, np.ndarray)
               else type(a).__name__)
        raise ShapeError(f"{name}: expected a {mode} C-contiguous {dtype} array of shape "
                         f"{shape}, got {got}", name=name, expected=shape, got=got)
    return a


def _dims(spec: ChainSpec) -> tuple[int, int]:
    """(nq, nv) of a spec, after checking every field and index range (the kernels do not
    bounds-check)."""
    if spec.__class__ is not ChainSpec:
        raise ShapeError(f"spec: expected a ChainSpec, got {type(spec).__name__}", name="spec",
                         expected="ChainSpec", got=type(spec).__name__)
    jt = spec.joints
    if not isinstance(jt, np.ndarray) or jt.ndim != 2:
        raise ShapeError("joints: expected an int64 array of shape (nj, 4)", name="joints",
                         expected="(nj, 4)", got=getattr(jt, "shape", type(jt).__name__))
    nj = jt.shape[0]
    nf = np.shape(spec.frame_parent)[0] if np.ndim(spec.frame_parent) == 1 else -1
    nv = np.shape(spec.damping)[0] if np.ndim(spec.damping) == 1 else -1
    for name, dtype, shape in (
            ("joints", _I64, (nj, 4)), ("axis", _F64, (nj, 3)), ("placement", _F64, (nj, 4, 4)),
            ("mass", _F64, (nj,)), ("lever", _F64, (nj, 3)), ("inertia", _F64, (nj, 3, 3)),
            ("frame_parent", _I64, (nf,)), ("frame_placement", _F64, (nf, 4, 4)),
            ("frame_ids", _I64, (nf,)), ("gravity", _F64, (3,)), ("damping", _F64, (nv,)),
            ("armature", _F64, (nv,))):
        _field(spec, name, dtype, shape, False)
    idx = np.arange(nj)
    par, typ, iq, iv = jt.T
    width = np.where(typ == CONTINUOUS, 2, 1)
    nq = int((iq + width).max()) if nj else 0
    bad = []
    if np.any((par < -1) | (par >= idx)):
        bad.append("parents (expected -1 <= parent < joint index)")
    if np.any((typ < 0) | (typ > CONTINUOUS)):
        bad.append(f"types (expected {REVOLUTE}, {PRISMATIC} or {CONTINUOUS})")
    if np.any(iq < 0):
        bad.append("idx_q (expected >= 0)")
    if np.any((iv < 0) | (iv >= nv)) or np.unique(iv).size != nj or nj != nv:
        bad.append(f"idx_v (expected a permutation of 0..{nv - 1})")
    if np.any((spec.frame_parent < -1) | (spec.frame_parent >= nj)):
        bad.append(f"frame_parent (expected -1 <= parent < {nj})")
    if bad:
        raise ShapeError(f"spec: inconsistent {', '.join(bad)}", name="spec", expected=bad,
                         got=jt.tolist())
    return nq, nv


def _check_work(work: ChainWork, spec: ChainSpec, nv: int) -> None:
    if work.__class__ is not ChainWork:
        raise ShapeError(f"work: expected a ChainWork, got {type(work).__name__}", name="work",
                         expected="ChainWork", got=type(work).__name__)
    nj = spec.joints.shape[0]
    nf = spec.frame_parent.shape[0]
    for name, shape in (("oMi", (nj, 4, 4)), ("oMf", (nf, 4, 4)), ("M", (nv, nv)),
                        ("nle", (nv,)), ("g", (nv,)), ("J", (nf, 6, nv)), ("Jdv", (nf, 6)),
                        ("energy", (2,)), ("body", (nj, 4, 6)), ("composite", (nj, 10))):
        _field(work, name, _F64, shape, True)


# (id(spec), id(work)) -> (spec, work, nq, nv); holding the objects keeps the ids unique
_CHECKED: dict[tuple[int, int], tuple[ChainSpec, ChainWork, int, int]] = {}
_CHECKED_MAX = 256


def _pair(spec: ChainSpec, work: ChainWork) -> tuple[int, int]:
    hit = _CHECKED.get((id(spec), id(work)))
    if hit is not None:
        return hit[2], hit[3]
    nq, nv = _dims(spec)
    _check_work(work, spec, nv)
    if len(_CHECKED) >= _CHECKED_MAX:
        _CHECKED.clear()
    _CHECKED[(id(spec), id(work))] = (spec, work, nq, nv)
    return nq, nv


def _vector(x: Any, n: int, name: str) -> np.ndarray:
    if (x.__class__ is np.ndarray and x.dtype is _F64 and x.shape == (n,)
            and x.flags.c_contiguous):
        return x
    try:
        a = np.ascontiguousarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name}: expected a real array of shape ({n},), got {x!r}",
                         name=name, expected=(n,), got=type(x).__name__) from exc
    if a.shape != (n,):
        raise ShapeError(f"{name}: expected shape ({n},), got {a.shape}", name=name,
                         expected=(n,), got=a.shape)
    return a


class _Compiled:
    """A kernel called through the entry point of its one compiled version (spec and work are
    always typed alike: C-contiguous arrays of fixed dtype and rank, checked by :func:`_pair`)."""

    __slots__ = ("dispatcher", "entry")

    def __init__(self, dispatcher: Any) -> None:
        self.dispatcher = dispatcher
        self.entry: Callable[..., Any] | None = None

    def __call__(self, *args: Any) -> None:
        entry = self.entry
        if entry is None:
            self.dispatcher(*args)  # compiles or loads from the cache
            sig = tuple(numba.typeof(a) for a in args)
            try:
                self.entry = self.dispatcher.overloads[sig].entry_point
            except (AttributeError, KeyError):  # another numba layout: keep the dispatcher
                self.entry = self.dispatcher
            return
        entry(*args)


_EVALUATE = _Compiled(_K.evaluate)
_NO_V = np.zeros(0)  # v for the calls that do not read it (never indexed)


# --------------------------------------------------------------------------------------------
# calls
# --------------------------------------------------------------------------------------------
def forward_kinematics(spec: ChainSpec, work: ChainWork, q: np.ndarray) -> None:
    """Fill work.oMi (nj, 4, 4) and work.oMf (nf, 4, 4): world placements of the joint frames
    and of the spec's frames at configuration q (nq,)."""
    nq, _ = _pair(spec, work)
    _EVALUATE(spec, work, _vector(q, nq, "q"), _NO_V, 0)


def mass_matrix(spec: ChainSpec, work: ChainWork, q: np.ndarray) -> None:
    """Fill work.M (nv, nv): M(q) by CRBA, full symmetric, kg m^2 (Featherstone 2008 sec. 6.2);
    also work.g, work.oMi, work.oMf."""
    nq, _ = _pair(spec, work)
    _EVALUATE(spec, work, _vector(q, nq, "q"), _NO_V, _K.MASS)


def gravity_torque(spec: ChainSpec, work: ChainWork, q: np.ndarray) -> None:
    """Fill work.g (nv,): g(q) = dU/dq (N m, N) from the composite inertias; also work.oMi,
    work.oMf."""
    nq, _ = _pair(spec, work)
    _EVALUATE(spec, work, _vector(q, nq, "q"), _NO_V, _K.GRAVITY)


def bias_forces(spec: ChainSpec, work: ChainWork, q: np.ndarray, v: np.ndarray) -> None:
    """Fill work.nle (nv,): C(q, v) v + g(q) + D v by RNEA at zero joint acceleration (N m, N;
    Featherstone 2008 sec. 5.3); also work.oMi, work.oMf."""
    nq, nv = _pair(spec, work)
    _EVALUATE(spec, work, _vector(q, nq, "q"), _vector(v, nv, "v"), _K.BIAS)


def frame_jacobians(spec: ChainSpec, work: ChainWork, q: np.ndarray) -> None:
    """Fill work.J (nf, 6, nv): LOCAL_WORLD_ALIGNED Jacobians of the spec's frames, linear rows
    first; also work.oMi, work.oMf."""
    nq, _ = _pair(spec, work)
    _EVALUATE(spec, work, _vector(q, nq, "q"), _NO_V, _K.JACOBIAN)


def frame_bias_accelerations(spec: ChainSpec, work: ChainWork, q: np.ndarray,
                             v: np.ndarray) -> None:
    """Fill work.Jdv (nf, 6): classical accelerations of the spec's frames at zero joint
    acceleration (Jdot v; m/s^2, rad/s^2, world axes, linear first); also work.oMi, oMf."""
    nq, nv = _pair(spec, work)
    _EVALUATE(spec, work, _vector(q, nq, "q"), _vector(v, nv, "v"), _K.FRAME_BIAS)


def energies(spec: ChainSpec, work: ChainWork, q: np.ndarray, v: np.ndarray
             ) -> tuple[float, float]:
    """(T, U) in J: T = 1/2 v^T M(q) v, U = -sum_k m_k g . c_k (bodies of the joints; zero at
    the world origin, as ``pin.computePotentialEnergy``); also fills work.energy."""
    nq, nv = _pair(spec, work)
    _EVALUATE(spec, work, _vector(q, nq, "q"), _vector(v, nv, "v"), _K.ENERGY)
    return float(work.energy[0]), float(work.energy[1])


def arm_terms(spec: ChainSpec, work: ChainWork, q: np.ndarray, v: np.ndarray) -> None:
    """One pass for everything an arm contributes to a constrained-dynamics stage: work.M,
    work.nle (with damping), work.g, work.oMi, work.oMf, work.J, work.Jdv and work.energy."""
    nq, nv = _pair(spec, work)
    _EVALUATE(spec, work, _vector(q, nq, "q"), _vector(v, nv, "v"), _K.ALL)
