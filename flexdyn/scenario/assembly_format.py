"""Scenario tables of planar assemblies (``kind = "assembly"``): beams, rigid bodies,
attachments, the initial pose and the analysis (dynamic or static).

```toml
[[beams]]           # name, length, E, rho (and G) with section = "rect:BxH" | "circle:D" |
                    # "tube:DOxDI", or EI and rhoA; basis = "held" (Craig-Bampton, chord frame:
                    # v = 0 at both ends, end slopes as interface coordinates), modes (fixed-
                    # interface modes), elements (FEM elements); points "left" (s = 0), "right"
                    # (s = L), "mid"
[[rigid_bodies]]    # name, mass, inertia (centroidal); points are [px, py] or [px, py, angle]
[[attachments]]     # name, kind = "weld" | "pin", body1 (a robot), point1 (its frame),
                    # body2 (a beam or rigid body), point2, angle_offset (weld: angle1 - angle2)
[initial]           # body = the held object, pose = [x, y, theta]: the arms are placed by IK
[analysis]          # kind = "dynamic" | "static"; projection (constraint stabilisation);
                    # space = "planar" | "spatial"; path = "compiled" | "reference" (spatial);
                    # project_at = "step" | "output" (when to project)
[[controllers]]     # robot, kind = "joint-pd", kp, kd, gravity_compensation, amplitude,
                    # frequency (flexdyn.control.joint_pd.JointPD about the initial posture),
                    # rate_hz (sampled with zero-order hold, 1/rate_hz a whole number of
                    # simulation.dt; absent: every integrator stage), combine = "sum" (needed
                    # on every controller of a robot that has more than one)
[[wrenches]]        # body, point, force, moment (world axes), t_start, t_end: external loads
```

Robots, beams and rigid bodies share one name space (a repeated name is an error). A robot's
``locked_joints`` (``[[robots]]``, default: the robot's own, e.g. the panda's fingers) are frozen
out of its model; its ``q0`` then lists the unlocked joints, or every joint of the URDF (the
locked ones are frozen at those values).
"""

from __future__ import annotations

from flexdyn.beam.fem import MAX_FEM_ELEMENTS
from flexdyn.scenario.schema import (
    ControllerKind,
    Field,
    int_range,
    nonnegative,
    positive,
    register_table,
)

BEAM = {
    "name": Field("str", required=True),
    "length": Field("float", required=True, check=positive, doc="m"),
    "E": Field("float", check=positive, doc="Young's modulus [Pa]"),
    "rho": Field("float", check=positive, doc="density [kg/m^3]"),
    "G": Field("float", check=positive, doc="shear modulus [Pa]"),
    "section": Field("str", doc="rect:BxH | circle:D | tube:DOxDI (m)"),
    "EI": Field("float", check=positive, doc="bending stiffness [N m^2]"),
    "rhoA": Field("float", check=positive, doc="mass per length [kg/m]"),
    "basis": Field("str", default="held", choices=("held",)),
    "modes": Field("int", default=2, check=int_range(1, MAX_FEM_ELEMENTS),
                   doc="fixed-interface modes (at most the interior dofs of the mesh)"),
    "elements": Field("int", default=16,
                      check=int_range(1, MAX_FEM_ELEMENTS, "dense FEM matrices: memory"),
                      doc="FEM elements"),
    "retardation_time": Field("float", default=0.0, check=nonnegative,
                              doc="Kelvin-Voigt material damping C = tau K [s] (0: undamped)"),
    "stiffness_scale": Field("float", default=1.0, check=positive,
                             doc="multiplies EI (rigid-limit studies)"),
}
RIGID = {
    "name": Field("str", required=True),
    "mass": Field("float", required=True, check=positive, doc="kg"),
    "inertia": Field("float", required=True, check=positive, doc="centroidal, kg m^2"),
}
ATTACHMENT = {
    "name": Field("str", required=True),
    "kind": Field("str", default="weld", choices=("weld", "pin")),
    "body1": Field("str", required=True, doc="robot name"),
    "point1": Field("str", required=True, doc="frame of body1"),
    "body2": Field("str", required=True, doc="beam or rigid body name"),
    "point2": Field("point", required=True, doc="point name of a beam, offset of a rigid body"),
    "angle_offset": Field("float", default=0.0, doc="planar weld: angle1 - angle2 [rad]"),
    "rpy_offset": Field("vector", length=3, default=[0.0, 0.0, 0.0],
                        doc="spatial weld: R1 = R2 rpy(offset) [rad]"),
}
INITIAL = {
    "body": Field("str", required=True, doc="the held body whose pose is given"),
    "pose": Field("vector", required=True,
                  doc="planar: x, y [m], theta [rad]; spatial: x, y, z [m], roll, pitch, yaw"),
}
ANALYSIS = {
    "kind": Field("str", default="dynamic", choices=("dynamic", "static")),
    "projection": Field("bool", default=True, doc="project onto the constraints each step"),
    "space": Field("str", default="planar", choices=("planar", "spatial")),
    "path": Field("str", default="compiled", choices=("compiled", "reference"),
                  doc="spatial: compiled kernels (RK4 under joint-pd laws in one compiled "
                      "loop) or the numpy reference; recorded in metrics.json as path"),
    "project_at": Field("str", default="step", choices=("step", "output"),
                        doc="with projection: after every step, or only at the output samples "
                            "(the recorded states are projected either way)"),
}
JOINT_PD = {
    "robot": Field("str"),
    "kp": Field("number_or_vector", check=nonnegative, doc="N m/rad"),
    "kd": Field("number_or_vector", check=nonnegative, doc="N m s/rad"),
    "gravity_compensation": Field("bool"),
    "amplitude": Field("number_or_vector", doc="reference excursion [rad]"),
    "frequency": Field("float", check=nonnegative, doc="reference frequency [Hz]"),
    "rate_hz": Field("float", check=positive,
                     doc="sample rate (zero-order hold; 1/rate_hz a multiple of simulation.dt);"
                         " absent: evaluated at every stage"),
    "combine": Field("str", choices=("sum",),
                     doc='"sum": this law adds to the other controllers of the same robot '
                         "(without it, two controllers on one robot are an error)"),
}
"""Keys of ``kind = "joint-pd"`` in ``[[controllers]]`` (required and defaulted per kind by
:func:`controller_kinds`; the table is built by :mod:`flexdyn.scenario.controller_kinds`)."""


def controller_kinds() -> list[ControllerKind]:
    """The ``[[controllers]]`` kinds of this format: ``joint-pd``."""
    return [ControllerKind("joint-pd", JOINT_PD, required=("robot", "kp", "kd"),
                           defaults={"gravity_compensation": True, "amplitude": 0.0,
                                     "frequency": 0.0})]


WRENCH = {
    "body": Field("str", required=True),
    "point": Field("point", required=True, doc="frame, beam point or rigid-body offset"),
    "force": Field("vector", required=True, doc="world axes [N]: (fx, fy) planar, 3 spatial"),
    "moment": Field("number_or_vector", default=0.0, doc="world axes [N m]: mz planar, 3 spatial"),
    "t_start": Field("float", default=0.0, check=nonnegative, doc="s"),
    "t_end": Field("float", doc="s (default: the whole run)"),
}

register_table("beams", Field("tables", default=[], table=BEAM))
register_table("rigid_bodies", Field("tables", default=[], table=RIGID))
register_table("attachments", Field("tables", default=[], table=ATTACHMENT))
register_table("initial", Field("table", table=INITIAL))
register_table("analysis", Field("table", default={}, table=ANALYSIS))
register_table("wrenches", Field("tables", default=[], table=WRENCH))
