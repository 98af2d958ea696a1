"""Robot sources, and :func:`load_arm` that turns one into an :class:`~flexdyn.rigid.arm.ArmModel`.

A *source* is one of

* a path (``str`` or :class:`pathlib.Path`) to an existing ``.urdf`` file;
* the name of a file in the repository's ``urdf/`` folder (:data:`flexdyn.urdf.URDF_DIR`), with
  or without the ``.urdf`` suffix, for example ``"s0_arm"``;
* the name of a fixed-base robot of ``example-robot-data`` (``"ur3"``, ``"ur5"``, ``"ur10"``,
  ``"panda"``, ``"double_pendulum"``, ... see :func:`available_robots`).

example-robot-data 6.0.0 on PyPI ships the data only (its Python loaders live in another
package); its share directory is found through :mod:`importlib.metadata` (no environment
variables), and it is passed as a package directory so that ``package://example-robot-data/...``
mesh URIs resolve (PLATFORM-FACTS.md, "example-robot-data").
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from flexdyn.errors import (
    ShapeError,
    UnknownJointError,
    UnknownRobotError,
    URDFError,
    UsageError,
)
from flexdyn.rigid.arm import ArmModel, BaseLike
from flexdyn.rigid.urdf_check import check_model, check_urdf
from flexdyn.urdf import URDF_DIR

__all__ = ["DEFAULT_LOCKED", "ERD_ROBOTS", "available_robots", "erd_share_dir", "load_arm",
           "resolve_urdf"]

# name -> (path below <share>/example-robot-data/robots, default end-effector frame or None).
# ``None`` means "the last BODY frame of the model" (see ``ArmModel``); explicit entries are for
# robots whose last body frame is a gripper finger rather than the flange / tool point.
ERD_ROBOTS: dict[str, tuple[str, str | None]] = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "ur3_limited": ("ur_description/urdf/ur3_joint_limited_robot.urdf", "tool0"),
    "ur5_limited": ("ur_description/urdf/ur5_joint_limited_robot.urdf", "tool0"),
    "ur10_limited": ("ur_description/urdf/ur10_joint_limited_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", None),  # -> "panda_hand_tcp"
    "double_pendulum": ("double_pendulum_description/urdf/double_pendulum.urdf", None),
    "double_pendulum_continuous": (
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf", None),
    "double_pendulum_simple": (
        "double_pendulum_description/urdf/double_pendulum_simple.urdf", None),
    "asr_twodof": ("asr_twodof_description/urdf/TwoDofs.urdf", None),  # -> "Tip"
    "finger_edu": ("finger_edu_description/robots/finger_edu.urdf", None),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", None),  # -> "link_eef"
    "z1": ("z1_description/urdf/z1.urdf", "gripperStator"),
    "so100": ("so_arm_description/urdf/so100.urdf", "gripper"),
    "so101": ("so_arm_description/urdf/so101.urdf", None),  # -> "gripper_frame_link"
}


# Joints locked by default (``load_arm(locked_joints=None)``): the ones a user does not drive,
# such as a gripper's fingers.
DEFAULT_LOCKED: dict[str, tuple[str, ...]] = {
    "panda": ("panda_finger_joint1", "panda_finger_joint2"),
}


@lru_cache(maxsize=1)
def erd_share_dir() -> Path | None:
    """The ``share`` directory of the installed example-robot-data, or ``None`` if absent.

    Robots live under ``<share>/example-robot-data/robots``; ``str(<share>)`` is the package
    directory that resolves ``package://example-robot-data/...`` URIs.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    share = Path(str(dist.locate_file("cmeel.prefix/share")))
    return share if (share / "example-robot-data" / "robots").is_dir() else None


def _local_names() -> list[str]:
    return sorted(p.stem for p in Path(URDF_DIR).glob("*.urdf"))


def _erd_names() -> list[str]:
    share = erd_share_dir()
    if share is None:
        return []
    root = share / "example-robot-data" / "robots"
    return sorted(n for n, (rel, _) in ERD_ROBOTS.items() if (root / rel).is_file())


def available_robots() -> list[str]:
    """Names accepted by :func:`resolve_urdf` besides file paths: the repository's ``urdf/``
    files (stems) followed by the example-robot-data robots that are installed."""
    local = _local_names()
    return local + [n for n in _erd_names() if n not in local]


def _package_dirs(urdf_dir: Path) -> list[str]:
    dirs = [str(urdf_dir)]
    share = erd_share_dir()
    if share is not None:
        dirs.append(str(share))
    return dirs


def resolve_urdf(source: str | Path) -> tuple[Path, list[str]]:
    """Resolve a robot *source* (module docstring) to ``(urdf_path, package_dirs)``.

    ``package_dirs`` lists the URDF's own folder and, when installed, the example-robot-data share
    directory; it is what ``pin.buildModelsFromUrdf`` needs to find meshes.

    Parameters
    ----------
    source : str or Path
        A path to a ``.urdf`` file, or the name of a known robot (project URDFs such as
        ``"s0_arm"``, example-robot-data robots such as ``"ur5"``, ``"panda"``).

    Raises
    ------
    UnknownRobotError
        The source is neither an existing ``.urdf`` file nor a known name (fields ``source``,
        ``valid``: the list of names).
    """
    text = str(source)
    path = Path(text).expanduser()
    if path.suffix.lower() == ".urdf" and path.is_file():
        path = path.resolve()
        return path, _package_dirs(path.parent)
    stem = text[:-5] if text.lower().endswith(".urdf") else text
    local = Path(URDF_DIR) / f"{stem}.urdf"
    if "/" not in stem and local.is_file():
        return local, _package_dirs(local.parent)
    share = erd_share_dir()
    if share is not None and stem in ERD_ROBOTS:
        erd = share / "example-robot-data" / "robots" / ERD_ROBOTS[stem][0]
        if erd.is_file():
            return erd, _package_dirs(erd.parent)
    valid = available_robots()
    raise UnknownRobotError(
        f"unknown robot source {text!r}: expected an existing .urdf file or one of {valid}",
        source=text, valid=valid, expected=valid, got=text)


def _default_ee(source: str | Path) -> str | None:
    text = str(source)
    stem = text[:-5] if text.lower().endswith(".urdf") else text
    entry = ERD_ROBOTS.get(stem)
    return None if entry is None else entry[1]


def _stem(source: str | Path) -> str:
    text = str(source)
    return text[:-5] if text.lower().endswith(".urdf") else text


def _registry_name(source: str | Path, urdf_path: Path) -> str:
    """The registry name of ``source``, also when it is given as the path of that robot's
    example-robot-data URDF (so a reload from ``arm.urdf_path`` locks the same joints)."""
    stem = _stem(source)
    if stem in ERD_ROBOTS:
        return stem
    share = erd_share_dir()
    if share is not None:
        root = share / "example-robot-data" / "robots"
        for n, (rel, _) in ERD_ROBOTS.items():
            if (root / rel).resolve() == urdf_path.resolve():
                return n
    return stem


def load_arm(source: str | Path, base: BaseLike | None = None, name: str | None = None,
             ee_frame: str | None = None,
             gravity: tuple[float, float, float] | np.ndarray = (0.0, 0.0, -9.81),
             with_visuals: bool | str = False, locked_joints: Sequence[str] | None = None,
             q_lock: Sequence[float] | np.ndarray | None = None) -> ArmModel:
    """Load a fixed-base arm from a URDF *source* and place it in the world.

    The URDF is checked first (:func:`flexdyn.rigid.urdf_check.check_urdf`: XML, masses,
    inertias, axes, limits), then the built model (:func:`flexdyn.rigid.urdf_check.
    check_model`: M(q) positive definite at the neutral configuration, some moving mass).

    Parameters
    ----------
    source : str or Path
        See :func:`resolve_urdf`.
    base : pinocchio.SE3 or tuple, optional
        Pose of the arm's root in the world: a ``pin.SE3`` or a pair ``(xyz, rpy)`` (metres,
        radians; R = Rz(yaw) Ry(pitch) Rx(roll)). ``None`` is the identity. It is applied to
        the placements of the joints and frames whose parent is the universe, so every
        result of the algorithms of :mod:`flexdyn.rigid.arm` is in WORLD coordinates.
    name : str, optional
        Label of the arm (default: the registry name or the URDF file stem).
    ee_frame : str, optional
        End-effector frame. Default: the registry entry for example-robot-data robots whose
        last body is a gripper finger, otherwise the LAST BODY frame of the model (the link
        at the end of the chain in URDF order): ``"ee"`` for ``s0_arm``, ``"tool0"`` for the
        URs, ``"panda_hand_tcp"`` for ``panda``.
    gravity : array_like, shape (3,)
        Gravity vector in world coordinates, m/s^2 (S0 passes ``(0, -9.81, 0)``).
    with_visuals : bool or str
        Also build the visual ``pin.GeometryModel`` (meshes resolved through the package
        directories), placed with the same base. ``"collision"``: the URDF's collision
        geometry stands in for it (coarser meshes: a standalone HTML animation of two Pandas
        is about 1 MB instead of 30 MB).
    locked_joints : sequence of str, optional
        Names of joints frozen out of the model (``pin.buildReducedModel``): their links
        move rigidly with their parents and the arm's q, v, tau no longer contain them.
        ``None``: the robot's default (:data:`DEFAULT_LOCKED`: the panda's two fingers),
        ``[]``: none.
    q_lock : array_like, optional
        Configuration of the FULL model (every URDF joint, ``pin.neutral`` order) the locked
        joints are frozen at; default the neutral configuration (fingers closed).

    Raises
    ------
    UnknownRobotError, UnknownFrameError, UnknownJointError, ShapeError, NonPhysicalError,
    URDFError, SingularConfigurationError
    """
    if with_visuals not in (False, True, "collision"):
        raise UsageError(f"with_visuals: expected True, False or 'collision', got "
                         f"{with_visuals!r}", expected=(True, False, "collision"),
                         got=with_visuals)
    urdf_path, package_dirs = resolve_urdf(source)
    check_urdf(urdf_path)
    try:
        if with_visuals:
            kind = (pin.GeometryType.COLLISION if with_visuals == "collision"
                    else pin.GeometryType.VISUAL)
            model, visual = pin.buildModelsFromUrdf(str(urdf_path), package_dirs=package_dirs,
                                                    geometry_types=kind)
        else:
            model, visual = pin.buildModelFromUrdf(str(urdf_path)), None
    except (RuntimeError, ValueError, IndexError) as exc:
        raise URDFError(f"{urdf_path}: expected a URDF Pinocchio can build, got: "
                        f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}",
                        file=str(urdf_path), element="", name="", field="file",
                        expected="a buildable URDF", got=str(exc)) from exc
    check_model(model, pin.neutral(model), str(urdf_path), "q_neutral")
    if ee_frame is None:
        ee_frame = _default_ee(source)
    if name is None:
        text = str(source)
        name = text if text in ERD_ROBOTS else urdf_path.stem
    locked = (DEFAULT_LOCKED.get(_registry_name(source, urdf_path), ())
              if locked_joints is None else locked_joints)
    if isinstance(locked, str):
        locked = (locked,)
    full_nq = int(model.nq)
    lock_at = pin.neutral(model) if q_lock is None else np.asarray(q_lock, dtype=np.float64)
    if lock_at.shape != (full_nq,) or not np.all(np.isfinite(lock_at)):
        raise ShapeError(f"q_lock: expected {full_nq} finite values (every joint of "
                         f"{urdf_path.name}), got {np.asarray(q_lock).tolist()}", name="q_lock",
                         expected=(full_nq,), got=np.asarray(q_lock).shape)
    kept = np.arange(full_nq)
    if locked:
        movable = list(model.names)[1:]
        unknown = [j for j in locked if j not in movable]
        if unknown:
            raise UnknownJointError(
                f"locked_joints: expected joints of {name!r} ({', '.join(movable)}), got "
                f"{unknown[0]!r}", joint=unknown[0], valid=movable, expected=movable,
                got=unknown[0])
        if len(set(locked)) == len(movable):
            raise ShapeError(f"locked_joints: expected at least one joint of {name!r} left "
                             f"free, got all of {list(locked)}", name="locked_joints",
                             expected="< all joints", got=list(locked))
        ids = sorted({model.getJointId(j) for j in locked})
        lost = np.concatenate([np.arange(model.idx_qs[j], model.idx_qs[j] + model.nqs[j])
                               for j in ids])
        kept = np.setdiff1d(kept, lost)
        if visual is not None:
            model, visual = pin.buildReducedModel(model, visual, ids, lock_at)
        else:
            model = pin.buildReducedModel(model, ids, lock_at)
    return ArmModel(model, name=name, ee_frame=ee_frame, base=base, gravity=gravity,
                    visual_model=visual, urdf_path=urdf_path, package_dirs=tuple(package_dirs),
                    locked_joints=tuple(locked), full_nq=full_nq, kept_q=kept, q_lock=lock_at)
