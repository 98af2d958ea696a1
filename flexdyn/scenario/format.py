"""The scenario format (TOML) of the foundation layer: robots, initial state, inputs, simulation
settings and outputs. See docs/scenarios.md for a worked example.

```toml
[scenario]                    # name, description, kind ("arm")
[world]                       # gravity = [gx, gy, gz] m/s^2
[[robots]]                    # name, urdf, base = {xyz, rpy}, ee_frame, q0, v0, damping,
                              # saturate_torques, locked_joints
[[inputs]]                    # robot, joint (index or name), kind = "torque" | "motion",
                              # profile = constant | pulses | polynomial | sinusoid
                              #         | cubic | quintic | cycloidal, and the profile's keys
[simulation]                  # integrator, dt, duration, output_dt, rtol, atol
[outputs]                     # frames, plots
```
"""

from __future__ import annotations

from flexdyn.control import trajectories as tr
from flexdyn.errors import ScenarioError
from flexdyn.scenario.schema import Field, nonnegative, positive, register_table
from flexdyn.sim.integrators import METHODS

PROFILES: dict[str, tuple[str, ...]] = {
    # profile -> keys it takes (beyond robot, joint, kind, profile)
    "constant": ("value",),
    "pulses": ("times", "values", "before"),
    "polynomial": ("coeffs", "t0"),
    "sinusoid": ("amplitude", "frequency", "phase", "offset"),
    "cubic": ("t0", "tf", "start", "end"),
    "quintic": ("t0", "tf", "start", "end"),
    "cycloidal": ("rate", "ramp_time", "theta0", "t0"),
}
REQUIRED: dict[str, tuple[str, ...]] = {
    "constant": ("value",), "pulses": ("times", "values"), "polynomial": ("coeffs",),
    "sinusoid": ("amplitude", "frequency"), "cubic": ("tf", "start", "end"),
    "quintic": ("tf", "start", "end"), "cycloidal": ("rate", "ramp_time"),
}
TORQUE_PROFILES = ("constant", "pulses", "polynomial", "sinusoid")
MOTION_PROFILES = ("polynomial", "sinusoid", "cubic", "quintic", "cycloidal")

_BASE = {"xyz": Field("vector", length=3, default=[0.0, 0.0, 0.0], doc="base position [m]"),
         "rpy": Field("vector", length=3, default=[0.0, 0.0, 0.0], doc="roll-pitch-yaw [rad]")}

ROBOT = {
    "name": Field("str", required=True, doc="robot name used by inputs"),
    "urdf": Field("str", required=True,
                  doc="URDF path, a file of urdf/ (e.g. s0_arm) or an example-robot-data name"),
    "base": Field("table", table=_BASE, default={}, doc="base placement in the world"),
    "ee_frame": Field("str", doc="end-effector frame (default: last frame of the chain)"),
    "q0": Field("vector", doc="initial joint positions [rad] (default: zeros)"),
    "v0": Field("vector", doc="initial joint velocities [rad/s] (default: zeros)"),
    "damping": Field("number_or_vector", default=0.0, check=nonnegative,
                     doc="joint viscous damping [N m s/rad]"),
    "saturate_torques": Field("bool", default=False, doc="clip torques at URDF effort limits"),
    "locked_joints": Field("list_str", doc="joints frozen out of the model (default: the "
                           "robot's own, e.g. the panda's fingers; [] for none)"),
}

INPUT = {
    "robot": Field("str", required=True),
    "joint": Field("int_or_str", required=True, doc="0-based velocity index or joint name"),
    "kind": Field("str", required=True, choices=("torque", "motion")),
    "profile": Field("str", required=True, choices=tuple(PROFILES)),
    "value": Field("float"), "times": Field("vector"), "values": Field("vector"),
    "before": Field("float"), "coeffs": Field("vector"), "t0": Field("float"),
    "tf": Field("float"), "start": Field("vector", length=3, doc="(q, v, a) at t0"),
    "end": Field("vector", length=3, doc="(q, v, a) at tf"), "amplitude": Field("float"),
    "frequency": Field("float", check=nonnegative), "phase": Field("float"),
    "offset": Field("float"), "rate": Field("float"),
    "ramp_time": Field("float", check=positive), "theta0": Field("float"),
}

def _tolerance(v: float) -> str | None:
    return None if 0.0 < v < 1.0 else "a relative tolerance in (0, 1)"


SIMULATION = {
    "integrator": Field("str", default="rk4", choices=METHODS),
    "dt": Field("float", default=1e-3, check=positive, doc="step [s]"),
    "duration": Field("float", required=True, check=positive, doc="final time [s]"),
    "output_dt": Field("float", check=positive, doc="recording interval [s]"),
    "rtol": Field("float", default=1e-9, check=_tolerance, doc="adaptive: relative tolerance"),
    "atol": Field("float", default=1e-12, check=positive, doc="adaptive: absolute tolerance"),
}

OUTPUTS = {
    "frames": Field("list_str", default=[], doc="frames whose pose is recorded"),
    "plots": Field("bool", default=True),
}

def _safe_name(v: str) -> str | None:
    ok = bool(v) and all(c.isalnum() or c in "-_." for c in v) and not v.startswith(".")
    return None if ok else "a name of letters, digits, '-', '_' or '.' (used as a folder name)"


register_table("scenario", Field("table", required=True, table={
    "name": Field("str", required=True, check=_safe_name), "description": Field("str", default=""),
    "kind": Field("str", default="arm", choices=("arm", "assembly", "object-space", "s0-study",
                                                "s3-study", "hub-spinup", "s1-study", "s4-study",
                                                "s2-study")),
}))
register_table("world", Field("table", default={}, table={
    "gravity": Field("vector", length=3, default=[0.0, 0.0, -9.81], doc="m/s^2"),
}))
register_table("robots", Field("tables", default=[], table=ROBOT))
register_table("inputs", Field("tables", default=[], table=INPUT))
register_table("simulation", Field("table", required=True, table=SIMULATION))
register_table("outputs", Field("table", default={}, table=OUTPUTS))


def build_signal(spec: dict, path: str, file: str) -> tr.Signal:
    """The :class:`~flexdyn.control.trajectories.Signal` of one validated ``[[inputs]]`` table."""
    profile, kind = spec["profile"], spec["kind"]
    allowed = TORQUE_PROFILES if kind == "torque" else MOTION_PROFILES
    if profile not in allowed:
        raise ScenarioError(f"{file}: {path}.profile: expected one of {', '.join(allowed)} for "
                            f"kind = {kind!r}, got {profile!r}", file=file, key=f"{path}.profile",
                            expected=allowed, got=profile)
    extra = [k for k in spec if k not in ("robot", "joint", "kind", "profile", *PROFILES[profile])]
    if extra:
        raise ScenarioError(f"{file}: {path}.{extra[0]}: not a key of profile {profile!r}; its "
                            f"keys: {', '.join(PROFILES[profile])}", file=file,
                            key=f"{path}.{extra[0]}", expected=PROFILES[profile], got=extra[0])
    for k in REQUIRED[profile]:
        if k not in spec:
            raise ScenarioError(f"{file}: {path}.{k}: expected a value (required by profile "
                                f"{profile!r}), got nothing", file=file, key=f"{path}.{k}",
                                expected="a value", got=None)
    g = spec.get
    try:
        if profile == "constant":
            return tr.Constant(spec["value"])
        if profile == "pulses":
            return tr.Pulses(tuple(spec["times"]), tuple(spec["values"]), g("before", 0.0))
        if profile == "polynomial":
            return tr.Polynomial(tuple(spec["coeffs"]), g("t0", 0.0))
        if profile == "sinusoid":
            return tr.Sinusoid(spec["amplitude"], spec["frequency"], g("phase", 0.0),
                               g("offset", 0.0))
        if profile in ("cubic", "quintic"):
            return tr.PointToPoint(g("t0", 0.0), spec["tf"], tuple(spec["start"]),
                                   tuple(spec["end"]), 3 if profile == "cubic" else 5)
        return tr.CycloidalRamp(spec["rate"], spec["ramp_time"], g("theta0", 0.0), g("t0", 0.0))
    except (ValueError, KeyError) as exc:
        raise ScenarioError(f"{file}: {path}: {exc}", file=file, key=path,
                            expected="valid profile parameters", got=str(exc)) from exc
