"""The rigid skeleton of a planar serial arm, read from a URDF through Pinocchio.

Conventions the URDF must follow (both files in ``urdf/`` do; :class:`NonPhysicalError` says
which rule a file breaks):

* a serial chain of revolute joints about z (the arm moves in the world x-y plane);
* link i lies along the +x axis of joint i's frame; joint i+1 sits at (L_i, 0, 0) with no
  rotation, so L_i is read from joint i+1's placement; the last link's length is the x offset
  of a frame named ``tip`` (a fixed joint) on the last link;
* each link's own inertial is a uniform slender rod (centre of mass at (L_i / 2, 0, 0),
  izz = m_i L_i^2 / 12 about it) when the link is to be replaced by a beam;
* rigid bodies carried by link i are links attached by FIXED joints: at the joint origin (a hub:
  motor/gearbox, rotating with link i) or at the tip (x = L_i: a payload or sensor). Pinocchio
  merges them into the joint's body inertia (``model.inertias``) and keeps each one's inertia
  on its FIXED_JOINT frame (``frame.inertia``), which is how they are separated again here;
* optional beam data per link, an element of the robot that the URDF parser ignores:
  ``<flexdyn_beam link="link1" EI="..."/>`` or ``<flexdyn_beam link="link1" E="..."
  rho="..." section="rect:BxH"/>`` (Section.parse syntax; H along y, the bending direction).
  The beam's rho A must equal the URDF link mass / L_i (relative 1e-6): the URDF is the one
  source of masses.

Units SI: m, kg, kg m^2, N m^2.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from flexdyn.beam.section import BeamProperties, Material, Section
from flexdyn.errors import NonPhysicalError, UnknownFrameError
from flexdyn.rigid.robots import resolve_urdf

__all__ = ["RigidPart", "LinkSpec", "Skeleton", "read_skeleton"]

_POS_TOL = 1e-9  # m: placements are typed in the URDF, round-off only
_ROD_TOL = 1e-6  # relative: uniform-rod check of a link's own inertial


@dataclass(frozen=True)
class RigidPart:
    """A rigid body carried by a link: mass m [kg], izz [kg m^2] about its own centre of mass
    (at the hub = joint origin, or at the tip).

    Parameters
    ----------
    name : str
        Link name in the URDF.
    m : float
        Mass [kg].
    izz : float
        Moment of inertia about z through its centre of mass [kg m^2].
    """

    name: str
    m: float
    izz: float


@dataclass(frozen=True)
class LinkSpec:
    """Link i of the skeleton: length L [m], own mass m [kg] and izz [kg m^2] about its centre
    of mass com_x [m] (along the link axis), the hub at the root and the tip body (None if
    absent), the beam properties (None if the URDF gives no beam data).

    Parameters
    ----------
    name : str
        Link name.
    joint : str
        Name of the joint at its root.
    length : float
        L [m], joint to next joint (or tip).
    m : float
        Own mass [kg].
    izz : float
        Own izz [kg m^2] about its centre of mass.
    com_x : float
        Centre of mass along the link axis [m].
    hub : RigidPart or None
        Rigid hub at the root.
    tip : RigidPart or None
        Rigid tip body.
    beam : BeamProperties or None
        Beam properties (``<flexdyn_beam>`` data), None for a rigid link.
    """

    name: str
    joint: str
    length: float
    m: float
    izz: float
    com_x: float
    hub: RigidPart | None
    tip: RigidPart | None
    beam: BeamProperties | None

    @property
    def is_uniform_rod(self) -> bool:
        """COM at mid-length and izz = m L^2 / 12 (relative 1e-6)."""
        L = self.length
        return (abs(self.com_x - 0.5 * L) <= _ROD_TOL * L
                and abs(self.izz - self.m * L * L / 12.0) <= _ROD_TOL * self.m * L * L / 12.0)


@dataclass(frozen=True)
class Skeleton:
    """The planar chain: base pose (x0, y0, yaw0) of joint 1 [m, m, rad], links in order, the
    URDF path.

    Parameters
    ----------
    name : str
        Robot name.
    base : tuple of float
        (x0 [m], y0 [m], yaw0 [rad]) of joint 1.
    links : tuple of LinkSpec
        The links, root to tip.
    urdf_path : Path
        The URDF file.
    """

    name: str
    base: tuple[float, float, float]
    links: tuple[LinkSpec, ...]
    urdf_path: Path

    @property
    def n(self) -> int:
        """Number of links (and joints)."""
        return len(self.links)


def _planar_yaw(R: np.ndarray) -> float:
    return math.atan2(R[1, 0], R[0, 0])


def _beam_data(root: ET.Element, link: str, length: float, mass: float) -> BeamProperties | None:
    for el in root.iter("flexdyn_beam"):
        if el.get("link") != link:
            continue
        rhoA = mass / length
        if el.get("EI") is not None:
            return BeamProperties.planar(length, float(el.get("EI")), rhoA)
        try:
            mat = Material(E=float(el.get("E")), rho=float(el.get("rho")))
            sec = Section.parse(el.get("section"))
        except TypeError:
            raise NonPhysicalError(f"flexdyn_beam {link}: expected EI or E, rho and section "
                                   f"attributes, got {el.attrib}", name="flexdyn_beam",
                                   expected="EI | E, rho, section", got=el.attrib) from None
        props = BeamProperties.from_material(length, mat, sec)
        if abs(props.rhoA - rhoA) > _ROD_TOL * rhoA:
            raise NonPhysicalError(f"flexdyn_beam {link}: rho A = {props.rhoA:.9g} kg/m, "
                                   f"expected the URDF mass / L = {rhoA:.9g}", name="rho",
                                   expected=rhoA, got=props.rhoA)
        return props
    return None


def read_skeleton(source: str | Path, tip_frame: str = "tip") -> Skeleton:
    """Read the skeleton of a planar serial arm (module docstring) from a URDF source
    (:func:`flexdyn.rigid.robots.resolve_urdf`: a path or a name in ``urdf/``).

    Parameters
    ----------
    source : str or Path
        URDF path or name.
    tip_frame : str
        Name of the frame (link) at the end of the last link.
    """
    path, _ = resolve_urdf(source)
    model = pin.buildModelFromUrdf(str(path))
    nj = model.njoints - 1
    if nj < 1:
        raise NonPhysicalError(f"{path.name}: expected at least one joint, got none",
                               name="joints", expected=">= 1", got=0)
    names = [f.name for f in model.frames]
    if tip_frame not in names:
        raise UnknownFrameError(f"{path.name}: expected a frame {tip_frame!r} at the end of the "
                                f"last link, got frames {names}", frame=tip_frame, valid=names)
    tip_f = model.frames[names.index(tip_frame)]
    if tip_f.parentJoint != nj:
        raise NonPhysicalError(f"{path.name}: frame {tip_frame!r} must sit on the last joint "
                               f"{nj}, got joint {tip_f.parentJoint}", name="tip",
                               expected=nj, got=tip_f.parentJoint)
    root = ET.parse(path).getroot()
    for j in range(1, nj + 1):
        if model.nvs[j] != 1 or model.parents[j] != j - 1:
            raise NonPhysicalError(f"{path.name}: expected a serial chain of 1-DOF joints, got "
                                   f"joint {model.names[j]} with parent {model.parents[j]}",
                                   name="chain", expected="serial", got=model.names[j])
        ax = model.joints[j].shortname()
        if ax != "JointModelRZ":
            raise NonPhysicalError(f"{path.name}: joint {model.names[j]}: expected revolute "
                                   f"about z, got {ax}", name="axis", expected="RZ", got=ax)
    M0 = model.jointPlacements[1]
    if abs(M0.translation[2]) > _POS_TOL or np.abs(M0.rotation[:2, 2]).max() > _POS_TOL:
        raise NonPhysicalError(f"{path.name}: joint 1 must lie in the x-y plane with its axis "
                               f"along world z", name="base", expected="planar",
                               got=M0.translation.tolist())
    base = (float(M0.translation[0]), float(M0.translation[1]), _planar_yaw(M0.rotation))
    links = []
    for j in range(1, nj + 1):
        if j < nj:
            P = model.jointPlacements[j + 1]
            off = P.translation
            rot = P.rotation
        else:
            off = tip_f.placement.translation
            rot = tip_f.placement.rotation
        L = float(off[0])
        if (L <= 0 or abs(off[1]) > _POS_TOL or abs(off[2]) > _POS_TOL
                or np.abs(rot - np.eye(3)).max() > _POS_TOL):
            raise NonPhysicalError(f"{path.name}: link {j}: the next joint (or tip) must sit at "
                                   f"(L, 0, 0) with L > 0 and no rotation, got {off.tolist()}",
                                   name="placement", expected="(L, 0, 0)", got=off.tolist())
        # separate the fixed children (hub at x = 0, tip body at x = L) from the link's inertia
        total = model.inertias[j]
        m_t, c_t = total.mass, total.lever.copy()
        Io_t = total.inertia[2, 2] + m_t * (c_t[0] ** 2 + c_t[1] ** 2)  # about the joint axis
        hub = tip = None
        fm, fmc, fIo = 0.0, np.zeros(3), 0.0
        for f in model.frames:
            if (f.parentJoint != j or f.type != pin.FrameType.FIXED_JOINT
                    or (f.inertia.mass == 0.0 and not np.any(f.inertia.inertia))):
                continue
            I_f = f.placement.act(f.inertia)
            c = I_f.lever
            part = RigidPart(f.name, float(I_f.mass), float(I_f.inertia[2, 2]))
            if abs(c[0]) <= _POS_TOL and abs(c[1]) <= _POS_TOL:
                hub = _merge(hub, part)
            elif abs(c[0] - L) <= _POS_TOL and abs(c[1]) <= _POS_TOL:
                tip = _merge(tip, part)
            else:
                raise NonPhysicalError(f"{path.name}: body {f.name} on link {j} must sit at the "
                                       f"joint or at the tip (x = {L}), got {c.tolist()}",
                                       name="fixed body", expected="x = 0 or L", got=c.tolist())
            fm += I_f.mass
            fmc += I_f.mass * c
            fIo += I_f.inertia[2, 2] + I_f.mass * (c[0] ** 2 + c[1] ** 2)
        m = m_t - fm
        if m <= 0:
            raise NonPhysicalError(f"{path.name}: link {j}: expected a positive own mass, got "
                                   f"{m}", name="mass", expected="> 0", got=m)
        com = (m_t * c_t - fmc) / m
        if abs(com[1]) > _POS_TOL:
            raise NonPhysicalError(f"{path.name}: link {j}: centre of mass off the link axis "
                                   f"(y = {com[1]})", name="com", expected=0.0, got=com[1])
        izz = Io_t - fIo - m * (com[0] ** 2 + com[1] ** 2)
        lname = model.frames[[k for k, f in enumerate(model.frames)
                              if f.type == pin.FrameType.BODY and f.parentJoint == j][0]].name
        links.append(LinkSpec(name=lname, joint=model.names[j], length=L, m=float(m),
                              izz=float(izz), com_x=float(com[0]), hub=hub, tip=tip,
                              beam=_beam_data(root, lname, L, float(m))))
    return Skeleton(name=model.name, base=base, links=tuple(links), urdf_path=path)


def _merge(a: RigidPart | None, b: RigidPart) -> RigidPart:
    """Two co-located parts as one (same point: masses and inertias add)."""
    if a is None:
        return b
    return RigidPart(f"{a.name}+{b.name}", a.m + b.m, a.izz + b.izz)
