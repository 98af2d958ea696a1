"""Checks of a URDF file before Pinocchio builds a model from it, and of the built model.

:func:`check_urdf` reads the file with the standard XML parser and raises
:class:`~flexdyn.errors.URDFError` (naming the file, the link or joint and the field) for

* a file that is empty, not XML (or truncated), or whose root element is not ``<robot>``;
* a link mass that is not a finite number >= 0;
* an inertia tensor with a non-finite entry or that is not positive semi-definite
  (the six URDF entries ``ixx ixy ixz iyy iyz izz`` define a symmetric matrix
  ``[[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]``, kg m^2, in the inertial frame);
* a non-finite ``origin`` (``xyz`` m, ``rpy`` rad) of a link's inertial or of a joint;
* a revolute, continuous or prismatic joint axis whose length differs from 1 by more than
  :data:`AXIS_TOL`;
* a joint ``<limit>`` whose ``lower`` exceeds ``upper``;
* a joint whose parent or child is not a link of the file.

It warns (:class:`~flexdyn.errors.URDFWarning`) for a zero mass carrying a non-zero inertia
(rotor-like entries whose rotational inertia acts without mass) and for principal moments that
violate the triangle inequalities I_a <= I_b + I_c (not realisable by a rigid body; Featherstone,
*Rigid Body Dynamics Algorithms*, 2008, sec. 2.15; Traversaro, Brossette, Escande, Nori, 2016,
"Identification of fully physical consistent inertial parameters using optimization on
manifolds").

:func:`check_model` checks a built ``pin.Model``: every body inertia finite, symmetric and
positive semi-definite, a total moving mass > 0, and the joint-space inertia M(q) positive
definite at a given configuration (a joint that moves no mass or inertia makes M singular).
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from flexdyn.errors import SingularConfigurationError, URDFError, URDFWarning

__all__ = ["AXIS_TOL", "check_inertia_matrix", "check_model", "check_urdf"]

AXIS_TOL = 1e-9  # | |axis| - 1 | allowed: URDF axes are unit vectors written to round-off
# A symmetric inertia counts as positive semi-definite when its smallest eigenvalue is above
# -PSD_RTOL * (largest |eigenvalue|): eigvalsh's round-off is a few eps of the largest one.
PSD_RTOL = 1e-12
# Triangle inequalities of the principal moments: violations smaller than this fraction of the
# trace are round-off of tensors written with a few significant digits (thin rods: I_x ~ 0).
TRIANGLE_RTOL = 1e-6
# M(q) counts as positive definite when its smallest eigenvalue exceeds this fraction of its
# largest: below it, a joint moves (numerically) no inertia and M^-1 does not exist.
MASS_MATRIX_RCOND = 1e-12

_AXIS_JOINTS = ("revolute", "continuous", "prismatic")


def _fail(file: str, element: str, name: str, fld: str, expected: str, got: object) -> URDFError:
    where = f"{element} {name!r}: " if element else ""
    return URDFError(f"{file}: {where}{fld}: expected {expected}, got {got!r}", file=file,
                     element=element, name=name, field=fld, expected=expected, got=got)


def _floats(text: str | None, n: int, file: str, element: str, name: str, fld: str,
            default: tuple[float, ...]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    parts = text.split()
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise _fail(file, element, name, fld, f"{n} numbers", text) from None
    if len(vals) != n:
        raise _fail(file, element, name, fld, f"{n} numbers", text)
    if not all(math.isfinite(v) for v in vals):
        raise _fail(file, element, name, fld, f"{n} finite numbers", text)
    return np.array(vals, dtype=float)


def check_inertia_matrix(inertia: np.ndarray, where: str, file: str = "", name: str = "",
                         element: str = "link") -> np.ndarray:
    """Check a 3x3 rotational inertia (kg m^2): finite, symmetric, positive semi-definite.

    Returns its eigenvalues (ascending). Raises :class:`~flexdyn.errors.URDFError` naming
    ``where`` (e.g. ``"inertial/inertia"``)."""
    inertia = np.asarray(inertia, dtype=float)
    if not np.all(np.isfinite(inertia)):
        raise _fail(file, element, name, where, "finite entries", inertia.tolist())
    scale = float(np.max(np.abs(inertia))) if inertia.size else 0.0
    if np.max(np.abs(inertia - inertia.T), initial=0.0) > PSD_RTOL * max(scale, 1e-300):
        raise _fail(file, element, name, where, "a symmetric matrix", inertia.tolist())
    eig = np.linalg.eigvalsh(inertia)
    if eig[0] < -PSD_RTOL * max(abs(eig[-1]), 1e-300):
        raise _fail(file, element, name, where,
                    "a positive semi-definite tensor (principal moments >= 0)",
                    f"principal moments {eig.tolist()}")
    return eig


def _check_link(link: ET.Element, file: str) -> None:
    name = link.get("name", "?")
    inertial = link.find("inertial")
    if inertial is None:
        return
    origin = inertial.find("origin")
    if origin is not None:
        _floats(origin.get("xyz"), 3, file, "link", name, "inertial/origin xyz", (0, 0, 0))
        _floats(origin.get("rpy"), 3, file, "link", name, "inertial/origin rpy", (0, 0, 0))
    mass_el = inertial.find("mass")
    mass = 0.0
    if mass_el is not None:
        text = mass_el.get("value")
        try:
            mass = float(text) if text is not None else 0.0
        except ValueError:
            raise _fail(file, "link", name, "inertial/mass", "a finite number >= 0 [kg]",
                        text) from None
        if not (math.isfinite(mass) and mass >= 0.0):
            raise _fail(file, "link", name, "inertial/mass", "a finite number >= 0 [kg]", text)
    in_el = inertial.find("inertia")
    if in_el is None:
        return
    vals = {}
    for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        text = in_el.get(k, "0")
        try:
            vals[k] = float(text)
        except ValueError:
            raise _fail(file, "link", name, f"inertial/inertia {k}", "a number [kg m^2]",
                        text) from None
    inertia = np.array([[vals["ixx"], vals["ixy"], vals["ixz"]],
                        [vals["ixy"], vals["iyy"], vals["iyz"]],
                        [vals["ixz"], vals["iyz"], vals["izz"]]])
    eig = check_inertia_matrix(inertia, "inertial/inertia", file, name)
    if mass == 0.0 and np.any(inertia != 0.0):
        warnings.warn(f"{file}: link {name!r}: inertial: zero mass with a non-zero inertia "
                      f"(principal moments {eig.tolist()} kg m^2): treated as a massless rotor",
                      URDFWarning, stacklevel=3)
        return  # a rotor's moments need not be those of a rigid body
    a, b, c = eig
    if c > a + b + TRIANGLE_RTOL * (a + b + c):
        warnings.warn(f"{file}: link {name!r}: inertial/inertia: principal moments "
                      f"{eig.tolist()} kg m^2 violate the triangle inequality "
                      f"{c:.6g} <= {a:.6g} + {b:.6g} (no rigid body has them)",
                      URDFWarning, stacklevel=3)


def _check_joint(joint: ET.Element, file: str) -> None:
    name = joint.get("name", "?")
    jtype = joint.get("type", "")
    origin = joint.find("origin")
    if origin is not None:
        _floats(origin.get("xyz"), 3, file, "joint", name, "origin xyz", (0, 0, 0))
        _floats(origin.get("rpy"), 3, file, "joint", name, "origin rpy", (0, 0, 0))
    if jtype in _AXIS_JOINTS:
        axis_el = joint.find("axis")
        if axis_el is not None:
            axis = _floats(axis_el.get("xyz"), 3, file, "joint", name, "axis xyz", (1, 0, 0))
            norm = float(np.linalg.norm(axis))
            if abs(norm - 1.0) > AXIS_TOL:
                raise _fail(file, "joint", name, "axis xyz",
                            f"a unit vector (| |axis| - 1 | <= {AXIS_TOL:g})",
                            f"{axis_el.get('xyz')} (length {norm:.12g})")
    limit = joint.find("limit")
    if limit is not None and jtype in ("revolute", "prismatic"):
        lo_t, hi_t = limit.get("lower", "0"), limit.get("upper", "0")
        try:
            lo, hi = float(lo_t), float(hi_t)
        except ValueError:
            raise _fail(file, "joint", name, "limit", "numeric lower and upper",
                        f"lower={lo_t}, upper={hi_t}") from None
        if math.isnan(lo) or math.isnan(hi):
            raise _fail(file, "joint", name, "limit", "numeric lower and upper",
                        f"lower={lo_t}, upper={hi_t}")
        if lo > hi:
            raise _fail(file, "joint", name, "limit", "lower <= upper",
                        f"lower={lo_t} > upper={hi_t}")


def check_urdf(path: str | Path) -> ET.Element:
    """Parse and check the URDF at ``path`` (module docstring); return its ``<robot>`` element.

    Raises
    ------
    URDFError
        Fields ``file``, ``element`` (``"link"``, ``"joint"`` or ``""`` for the file),
        ``name``, ``field``, ``expected``, ``got``.
    """
    file = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise _fail(file, "", "", "file", "a readable URDF file", str(exc)) from None
    if not raw.strip():
        raise _fail(file, "", "", "file", "a URDF document", "an empty file")
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        raise _fail(file, "", "", "file", "well-formed XML (a URDF document)",
                    f"not XML or truncated: {exc}") from None
    if root.tag != "robot":
        raise _fail(file, "", "", "root element", "<robot>", f"<{root.tag}>")
    links = set()
    for link in root.findall("link"):
        _check_link(link, file)
        links.add(link.get("name"))
    for joint in root.findall("joint"):
        _check_joint(joint, file)
        for end in ("parent", "child"):
            el = joint.find(end)
            ref = None if el is None else el.get("link")
            if ref not in links:
                raise _fail(file, "joint", joint.get("name", "?"), f"{end} link",
                            f"one of the links {sorted(str(n) for n in links)}", ref)
    return root


def check_model(model: pin.Model, q: np.ndarray, file: str = "", what: str = "q") -> None:
    """Check a built model: body inertias finite, symmetric and PSD, some moving mass, and
    M(q) (``pin.crba``, (nv, nv), kg m^2) positive definite at configuration ``q`` (nq,).

    Raises
    ------
    URDFError
        A body inertia is invalid or every moving body is massless.
    SingularConfigurationError
        M(q) is not positive definite (fields ``file``, ``q``, ``min_eigenvalue``).
    """
    label = file or model.name
    total = 0.0
    for j in range(1, model.njoints):
        Y = model.inertias[j]
        name = model.names[j]
        if not math.isfinite(Y.mass) or Y.mass < 0.0:
            raise _fail(label, "joint", name, "body mass", "a finite number >= 0 [kg]", Y.mass)
        if not np.all(np.isfinite(Y.lever)):
            raise _fail(label, "joint", name, "body centre of mass", "finite",
                        Y.lever.tolist())
        check_inertia_matrix(Y.inertia, "body inertia", label, name, element="joint")
        total += Y.mass
    if model.nv and total == 0.0:
        raise _fail(label, "", "", "masses", "at least one moving link with a mass > 0",
                    "every moving link massless")
    if model.nv == 0:
        return
    M = pin.crba(model, model.createData(), np.asarray(q, dtype=float))
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    if not (np.all(np.isfinite(eig)) and eig[0] > MASS_MATRIX_RCOND * abs(eig[-1])):
        raise SingularConfigurationError(
            f"{label}: M({what}): expected a positive definite joint-space inertia (every "
            f"joint moves some mass), got eigenvalues {np.round(eig, 12).tolist()}",
            file=label, q=np.asarray(q).tolist(), expected="positive definite",
            got=eig.tolist(), min_eigenvalue=float(eig[0]))
