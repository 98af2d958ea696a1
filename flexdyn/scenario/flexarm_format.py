"""Scenario tables of ``kind = "flexarm"``: a planar serial arm from URDF with flexible links.

```toml
[scenario]     kind = "flexarm"
[world]        gravity = [gx, gy, gz]   (the arm moves in the world x-y plane: (gx, gy) act)
[flexarm]      urdf, name, flexible, method, modes, elements, carried, ei_scale,
               modal_damping_ratio, joint_damping, hub_rotors, payload_mass, payload_inertia,
               theta0, thetadot0, initial, analysis ("dynamic" | "static" | "frequencies"),
               model ("closed_form" | "assembly"), segments (per flexible link),
               coupling ("full" | "alternate")
[[flexarm.joints]]       joint (1-based index or name), stiffness, damping, motor_inertia,
                         gear_ratio, motor_damping             (flexible joints, Spong's model)
[[flexarm.torques]]      joint, profile = constant | pulses | bang-bang | sinusoid | samples,
                         and the profile's keys (below)
[flexarm.frequencies]    configurations = [{theta = [theta_1, ...]}, ...], joints, n
[[controllers]]          robot = [flexarm].name, kind = "joint-pd", kp, kd, ... (rate_hz)
[validity]               max_deflection_ratio (0.05), max_slope_rad (0.1)
[base]                   kind = "fixed" | "orbit" | "free", mass, inertia_axial,
                         inertia_transverse, inertia_pitch, orbit_period | orbit_rate,
                         translation, orbital_terms, pitch0, pitch_rate0 (a moving base:
                         flexdyn.assembly.platform; the URDF's base pose is the mount point)
[simulation]             integrator, dt, duration, output_dt; allow_unstable_step (false)
```

Torque profiles (joint torque [N m] against time [s]; zero-order hold over each integrator
step, sampled at the step's start):

* ``constant``: ``value``;
* ``pulses``: piecewise constant, ``values[k]`` on ``[times[k], times[k+1])``, ``before``
  (default 0) before ``times[0]`` (steps are pulses with one or two entries);
* ``bang-bang``: ``amplitude`` on ``[t0, t0 + width)``, ``-amplitude`` on
  ``[t0 + width, t0 + 2 width)``, 0 otherwise (keys ``amplitude``, ``width``, ``t0`` = 0);
* ``sinusoid``: ``offset + amplitude sin(2 pi frequency t + phase)``;
* ``samples``: a text file (``file``, relative to the scenario file) of rows ``t tau`` (or
  columns picked by ``column``, 1-based, default 1), linearly interpolated, held at the end
  values outside.

``allow_unstable_step`` and the kind name are added to the foundation's tables here, since the
foundation layer lists neither.
"""

from __future__ import annotations

import math
from typing import Any

from flexdyn.scenario import format as foundation
from flexdyn.scenario.schema import (
    TOP_LEVEL,
    Field,
    finite_range,
    nonnegative,
    positive,
    register_table,
)

__all__ = ["TORQUE_PROFILES", "TORQUE_KEYS", "TORQUE_REQUIRED", "FLEXARM", "VALIDITY", "BASE"]

TORQUE_KEYS: dict[str, tuple[str, ...]] = {
    "constant": ("value",),
    "pulses": ("times", "values", "before"),
    "bang-bang": ("amplitude", "width", "t0"),
    "sinusoid": ("amplitude", "frequency", "phase", "offset"),
    "samples": ("file", "column"),
}
TORQUE_REQUIRED: dict[str, tuple[str, ...]] = {
    "constant": ("value",), "pulses": ("times", "values"), "bang-bang": ("amplitude", "width"),
    "sinusoid": ("amplitude", "frequency"), "samples": ("file",),
}
TORQUE_PROFILES = tuple(TORQUE_KEYS)


def _modes(v: Any) -> str | None:
    vals = v if isinstance(v, list) else [v]
    ok = all(float(x).is_integer() and 1 <= x <= 8 for x in vals)
    return None if ok else "an integer in 1..8 or one per link"


def _segments(v: Any) -> str | None:
    vals = v if isinstance(v, list) else [v]
    ok = all(float(x).is_integer() and 1 <= x <= 64 for x in vals)
    return None if ok else "an integer in 1..64 or one per link"


def _int_list(v: Any) -> str | None:
    ok = all(float(x).is_integer() and x >= 0 for x in v)
    return None if ok else "a list of 0-based link indices"


def _column(v: Any) -> str | None:
    return None if v >= 1 else "a 1-based column index >= 1"


JOINT = {
    "joint": Field("int_or_str", required=True, doc="1-based joint index or joint name"),
    "stiffness": Field("float", required=True, check=positive, doc="k, N m/rad"),
    "damping": Field("float", default=0.0, check=nonnegative, doc="c, N m s/rad"),
    "motor_inertia": Field("float", check=positive,
                           doc="J_m at the motor shaft, kg m^2 (default: the hub's izz)"),
    "gear_ratio": Field("float", default=1.0, check=positive, doc="N"),
    "motor_damping": Field("float", default=0.0, check=nonnegative,
                           doc="b_m on the link side, N m s/rad"),
}
TORQUE = {
    "joint": Field("int_or_str", required=True, doc="1-based joint index or joint name"),
    "profile": Field("str", required=True, choices=TORQUE_PROFILES),
    "value": Field("float", doc="N m"), "times": Field("vector", doc="s"),
    "values": Field("vector", doc="N m"), "before": Field("float", doc="N m"),
    "amplitude": Field("float", doc="N m"), "width": Field("float", check=positive, doc="s"),
    "t0": Field("float", doc="s"), "frequency": Field("float", check=nonnegative, doc="Hz"),
    "phase": Field("float", doc="rad"), "offset": Field("float", doc="N m"),
    "file": Field("str", doc="text file of rows t tau (relative to the scenario file)"),
    "column": Field("int", check=_column, doc="1-based torque column (default 1)"),
}
CONFIGURATION = {"theta": Field("vector", required=True, doc="joint angles, rad")}
FREQUENCIES = {
    "configurations": Field("tables", required=True, table=CONFIGURATION,
                            doc="linearisation points: [{theta = [...]}, ...]"),
    "joints": Field("str", default="locked", choices=("locked", "free")),
    "n": Field("int", default=4, check=positive, doc="frequencies reported per configuration"),
}
FLEXARM = {
    "urdf": Field("str", required=True, doc="URDF path or a name in urdf/"),
    "name": Field("str", default="arm", doc="the arm's name ([[controllers]] robot)"),
    "flexible": Field("vector", check=_int_list,
                      doc="0-based indices of flexible links (default: all with beam data)"),
    "method": Field("str", default="amm", choices=("amm", "fem")),
    "modes": Field("number_or_vector", default=2, check=_modes, doc="modes per flexible link"),
    "elements": Field("int", default=12, check=positive, doc="FEM elements per link"),
    "carried": Field("str", default="mass+inertia", choices=("mass+inertia", "mass", "none"),
                     doc="clamped-mass boundary condition of the bases"),
    "ei_scale": Field("float", default=1.0, check=positive, doc="multiplies every beam's EI"),
    "modal_damping_ratio": Field("number_or_vector", default=0.0, check=nonnegative),
    "joint_damping": Field("number_or_vector", default=0.0, check=nonnegative,
                           doc="N m s/rad, rigid joints"),
    "hub_rotors": Field("str", default="link", choices=("link", "joint")),
    "payload_mass": Field("float", check=nonnegative,
                          doc="kg at the last link's tip (replaces the URDF's tip body)"),
    "payload_inertia": Field("float", default=0.0, check=nonnegative,
                             doc="kg m^2 about the payload's centre (with payload_mass)"),
    "theta0": Field("vector", doc="initial / static joint angles, rad (default 0)"),
    "thetadot0": Field("vector", doc="initial joint rates, rad/s (default 0)"),
    "initial": Field("str", default="rest", choices=("rest", "static"),
                     doc="dynamic start: at rest undeflected, or the static sag + holding "
                         "torques as feed-forward"),
    "analysis": Field("str", default="dynamic", choices=("dynamic", "static", "frequencies")),
    "model": Field("str", default="closed_form", choices=("closed_form", "assembly"),
                   doc="dynamic analysis: compiled minimal-coordinate model or the assembly"),
    "segments": Field("number_or_vector", default=1, check=_segments,
                      doc="segments per flexible link (large deflections: floating-frame "
                          "segments clamped tip to root, each with `modes` modes)"),
    "joints": Field("tables", default=[], table=JOINT),
    "torques": Field("tables", default=[], table=TORQUE),
    "frequencies": Field("table", table=FREQUENCIES),
    "coupling": Field("str", default="full", choices=("full", "alternate"),
                      doc="dynamic analysis: the full model, or the alternate model without "
                          "the inertial rigid-flexible coupling (flexdyn.flexarm.minimal_form)"),
}
VALIDITY = {
    "max_deflection_ratio": Field("float", default=0.05, check=positive,
                                  doc="bound on max |w| / L of every flexible link"),
    "max_slope_rad": Field("float", default=0.1, check=positive,
                           doc="bound on max |w'| of every flexible link, rad"),
}

BASE = {
    "kind": Field("str", default="fixed", choices=("fixed", "orbit", "free"),
                  doc="the ground, a platform in a circular orbit, or a free-floating platform"),
    "mass": Field("float", check=finite_range(1e-6, 1e12, "kg"), doc="platform mass, kg"),
    "inertia_axial": Field("float", check=finite_range(0.0, 1e15, "kg m^2"),
                           doc="I_a about the platform's long axis, kg m^2"),
    "inertia_transverse": Field("float", check=finite_range(0.0, 1e15, "kg m^2"),
                                doc="I_t about the in-plane transverse axis, kg m^2"),
    "inertia_pitch": Field("float", check=finite_range(1e-9, 1e15, "kg m^2"),
                           doc="I_p about the orbit normal, kg m^2"),
    "orbit_period": Field("float", check=finite_range(60.0, 1e8, "s"),
                          doc="circular orbit period, s (kind orbit; or orbit_rate)"),
    "orbit_rate": Field("float", check=finite_range(1e-8, 10.0, "rad/s"),
                        doc="mean motion n, rad/s (kind orbit; or orbit_period)"),
    "translation": Field("bool", doc="the platform's centre of mass moves in the plane "
                                     "(orbit: default false; free: always true)"),
    "orbital_terms": Field("bool", default=False,
                           doc="Hill's field on the links too (kind orbit)"),
    "pitch0": Field("float", default=0.0, check=finite_range(-math.pi, math.pi, "rad"),
                    doc="initial pitch, rad"),
    "pitch_rate0": Field("float", default=0.0, check=finite_range(-10.0, 10.0, "rad/s"),
                         doc="initial pitch rate relative to the orbiting frame, rad/s "
                             "(kind orbit; free: the base rates make the momentum zero)"),
}

register_table("flexarm", Field("table", table=FLEXARM))
register_table("base", Field("table", table=BASE))
register_table("validity", Field("table", default={}, table=VALIDITY))

# the foundation's tables: the kind name, and the step-size opt-out (left absent unless given,
# so the resolved files of other kinds do not change)
foundation.SIMULATION.setdefault(
    "allow_unstable_step",
    Field("bool", doc="run a fixed explicit step beyond the fastest mode's stability limit"))
_kind = TOP_LEVEL["scenario"].table["kind"]
if "flexarm" not in _kind.choices:
    TOP_LEVEL["scenario"].table["kind"] = Field(  # type: ignore[index]
        _kind.kind, default=_kind.default, choices=(*_kind.choices, "flexarm"), doc=_kind.doc)
