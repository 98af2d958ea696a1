"""Runner of ``kind = "assembly"`` scenarios: planar arms, held flexible beams and rigid bodies
joined by attachments (:mod:`flexdyn.assembly.planar`), integrated with the foundation's
integrators, or solved for static equilibrium (:mod:`flexdyn.assembly.statics`).

Initial configuration: the held body's pose comes from ``[initial]``; each arm welded to it is
placed by planar damped-least-squares IK on its attachment point (seeded from the robot's ``q0``,
which picks the elbow branch), so the chain closes to round-off before the first step.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from flexdyn.assembly.planar import (
    ArmBody,
    Assembly,
    AssemblySystem,
    Attachment,
    FlexBody,
    RigidBody2D,
    constraints,
)
from flexdyn.assembly.spatial import (
    ArmBody3D,
    Assembly3D,
    AssemblySystem3D,
    FlexBody3D,
    JointPDLaw,
    Weld3D,
)
from flexdyn.assembly.spatial import evaluate as evaluate3d
from flexdyn.beam.damping import kelvin_voigt
from flexdyn.beam.fem_basis import CraigBamptonBasis
from flexdyn.beam.floating import FloatingBeam, FloatingBeam3D
from flexdyn.beam.section import BeamProperties, Material, Section
from flexdyn.control.joint_pd import JointPD
from flexdyn.control.sampled import ZeroOrderHold
from flexdyn.errors import FlexdynError, ScenarioError
from flexdyn.rigid import arm as A
from flexdyn.rigid.arm import reduce_configuration
from flexdyn.rigid.ik import solve_ik
from flexdyn.rigid.robots import load_arm
from flexdyn.rigid.urdf_check import check_model
from flexdyn.scenario.format import build_signal
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import (
    register_runner,
    rewrap_error,
    settings_from,
    simulate_system,
)
from flexdyn.sim.result import SimulationResult

BEAM_POINTS = ("left", "mid", "right")


def _fail(scenario: Scenario, key: str, expected: str, got: Any) -> ScenarioError:
    f = str(scenario.path)
    return ScenarioError(f"{f}: {key}: expected {expected}, got {got!r}", file=f, key=key,
                         expected=expected, got=got)


def _check_attachment(scenario: Scenario, i: int, a: dict[str, Any], bodies: list,
                      arms: dict[str, Any]) -> None:
    """``[[attachments]]`` entry i joins known bodies at points they have, and body1 is a
    robot; errors name ``attachments[i].KEY``."""
    by_name = {b.name: b for b in bodies}
    names = list(by_name)
    for k in ("body1", "body2"):
        if a[k] not in by_name:
            raise _fail(scenario, f"attachments[{i}].{k}", f"one of {', '.join(names)}", a[k])
    if a["body1"] not in arms:
        raise _fail(scenario, f"attachments[{i}].body1", "a robot", a["body1"])
    for k in ("1", "2"):
        body = by_name[a["body" + k]]
        check = getattr(body, "check_point", None) or body.resolve_point
        try:
            check(a["point" + k])
        except FlexdynError as exc:
            raise rewrap_error(exc, scenario, f"attachments[{i}].point{k}") from exc


def beam_properties(spec: dict[str, Any], scenario: Scenario, key: str) -> BeamProperties:
    """BeamProperties of a ``[[beams]]`` table (material + section, or EI + rhoA)."""
    material = all(k in spec for k in ("E", "rho", "section"))
    direct = all(k in spec for k in ("EI", "rhoA"))
    if material == direct:
        raise _fail(scenario, key, "either E, rho and section, or EI and rhoA",
                    sorted(k for k in ("E", "rho", "section", "EI", "rhoA") if k in spec))
    try:
        if material:
            props = BeamProperties.from_material(
                spec["length"], Material(E=spec["E"], rho=spec["rho"], G=spec.get("G")),
                Section.parse(spec["section"]))
        else:
            props = BeamProperties.planar(spec["length"], spec["EI"], spec["rhoA"])
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, key) from exc
    return props.scaled(spec["stiffness_scale"])


def held_beam(props: BeamProperties, spec: dict[str, Any], gravity: tuple[float, float]
              ) -> FloatingBeam:
    """A beam held at both ends: Craig-Bampton basis with v(0) = v(L) = 0 (chord frame) and the
    end slopes as interface coordinates, plus ``modes`` fixed-interface (clamped-clamped)
    modes on ``elements`` FEM elements; frame at mid-span along the chord (S0's X).
    ``retardation_time`` tau > 0 adds Kelvin-Voigt material damping C = tau K (modal ratios
    zeta_i = tau omega_i / 2, :func:`flexdyn.beam.damping.kelvin_voigt`)."""
    L = props.length
    cb = CraigBamptonBasis(props, spec["elements"], fixed=[(0.0, "v"), (L, "v")],
                           interface=[(0.0, "theta"), (L, "theta")], n_modes=spec["modes"])
    tau = spec.get("retardation_time", 0.0)
    D = kelvin_voigt(cb.stiffness, tau) if tau > 0.0 else None
    return FloatingBeam(cb, s_ref=L / 2, s_origin=L / 2, gravity=gravity, damping=D,
                        points={"left": 0.0, "mid": L / 2, "right": L})


def _load_robot(scenario: Scenario, i: int) -> tuple[Any, dict[str, Any]]:
    """(ArmModel, robot table with ``q0`` of the arm's own size) of ``[[robots]]`` entry i.

    ``locked_joints`` (default: the robot's own, :data:`flexdyn.rigid.robots.DEFAULT_LOCKED`)
    are frozen through ``pin.buildReducedModel``; ``q0`` lists either the unlocked joints or
    every joint of the URDF, and then the locked joints are frozen at its values. The arm is
    checked at q0 (M(q0) positive definite). Errors name the file and ``robots[i].KEY``."""
    d = scenario.data
    r = dict(d["robots"][i])
    base = pin.SE3(pin.rpy.rpyToMatrix(np.array(r["base"]["rpy"])), np.array(r["base"]["xyz"]))
    locked = r.get("locked_joints")

    def load(q_lock: np.ndarray | None = None) -> Any:
        try:
            return load_arm(r["urdf"], base=base, name=r["name"], ee_frame=r.get("ee_frame"),
                            gravity=tuple(d["world"]["gravity"]), locked_joints=locked,
                            q_lock=q_lock)
        except FlexdynError as exc:
            name = type(exc).__name__.lower()
            key = ("ee_frame" if "frame" in name else "locked_joints" if "joint" in name
                   else "urdf")
            raise rewrap_error(exc, scenario, f"robots[{i}].{key}") from exc

    arm = load()
    if "q0" in r:
        q0 = np.asarray(r["q0"], dtype=float)
        if arm.locked_joints and q0.size == arm.full_nq and q0.size != arm.nq:
            arm = load(q0)  # lock at the given positions
        try:
            r["q0"] = reduce_configuration(arm, q0, "q0").tolist()
        except FlexdynError as exc:
            raise rewrap_error(exc, scenario, f"robots[{i}].q0") from exc
    try:
        check_model(arm.model, np.asarray(r.get("q0", arm.q_neutral), dtype=float),
                    str(arm.urdf_path), "q0")
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, f"robots[{i}].q0") from exc
    return arm, r


def _check_names(scenario: Scenario) -> None:
    """Robots, beams and rigid bodies share one name space: a repeated name is an error naming
    the second occurrence."""
    seen: dict[str, str] = {}
    for table in ("robots", "beams", "rigid_bodies"):
        for i, entry in enumerate(scenario.data.get(table, [])):
            key = f"{table}[{i}].name"
            if entry["name"] in seen:
                raise _fail(scenario, key, f"a name not used before (already {seen[entry['name']]}"
                            ")", entry["name"])
            seen[entry["name"]] = f"the name of {key[:-5]}"


def _held(build: Any, props: BeamProperties, spec: dict[str, Any], gravity: tuple,
          scenario: Scenario, i: int) -> Any:
    """``build(props, spec, gravity)`` with basis errors named ``beams[i].modes`` (too many
    fixed-interface modes for the mesh) or ``beams[i]``."""
    try:
        return build(props, spec, gravity)
    except FlexdynError as exc:
        if getattr(exc, "name", None) == "n_modes":
            most = str(getattr(exc, "expected", "")).lstrip("<= ")
            raise _fail(scenario, f"beams[{i}].modes",
                        f"at most {most} fixed-interface modes (the interior bending dofs "
                        f"{spec['elements']} elements leave once both ends are held; raise "
                        f"beams[{i}].elements for more)", spec["modes"]) from exc
        raise rewrap_error(exc, scenario, f"beams[{i}]") from exc


def _arm_bodies(scenario: Scenario, body_cls: type) -> tuple[list, dict[str, Any]]:
    """The ``[[robots]]`` as assembly bodies of ``body_cls`` (ArmBody or ArmBody3D) and the map
    name -> (ArmModel, robot table); body errors are re-raised naming ``robots[i].urdf``."""
    _check_names(scenario)
    bodies: list = []
    arms: dict[str, Any] = {}
    for i, _ in enumerate(scenario.data["robots"]):
        arm, r = _load_robot(scenario, i)
        try:
            bodies.append(body_cls(arm, damping=r["damping"]))
        except FlexdynError as exc:
            raise rewrap_error(exc, scenario, f"robots[{i}].urdf") from exc
        arms[r["name"]] = (arm, r)
    return bodies, arms


def build_assembly(scenario: Scenario) -> tuple[Assembly, np.ndarray, dict[str, Any]]:
    """(assembly, initial coordinates q0 (nv,), info) of an assembly scenario."""
    d = scenario.data
    g = tuple(d["world"]["gravity"])
    g2 = (g[0], g[1])
    bodies, arms = _arm_bodies(scenario, ArmBody)
    beams: dict[str, FloatingBeam] = {}
    for i, b in enumerate(d["beams"]):
        props = beam_properties(b, scenario, f"beams[{i}]")
        fb = _held(held_beam, props, b, g2, scenario, i)
        beams[b["name"]] = fb
        bodies.append(FlexBody(b["name"], fb))
    for rb in d["rigid_bodies"]:
        bodies.append(RigidBody2D(rb["name"], rb["mass"], rb["inertia"], gravity=g2))
    atts = []
    for i, a in enumerate(d["attachments"]):
        _check_attachment(scenario, i, a, bodies, arms)
        atts.append(Attachment(a["name"], a["kind"], a["body1"], a["point1"], a["body2"],
                               a["point2"], a["angle_offset"]))
    try:
        asm = Assembly(bodies, atts)
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, "attachments") from exc
    q0 = initial_configuration(scenario, asm, arms, beams)
    return asm, q0, {"arms": arms, "beams": beams}


def held_beam_3d(props: BeamProperties, spec: dict[str, Any], gravity: tuple[float, ...]
                 ) -> FloatingBeam3D:
    """The spatial held beam: Craig-Bampton space-frame basis with v = w = 0 at both ends and the
    twist held at the left end (chord frame: the frame's own rotation carries the rigid twist),
    interface coordinates the four end slopes and the right-end twist, plus ``modes``
    fixed-interface modes; frame at mid-span along the chord."""
    L = props.length
    cb = CraigBamptonBasis(
        props, spec["elements"],
        fixed=[(0.0, "v"), (L, "v"), (0.0, "w"), (L, "w"), (0.0, "theta_x")],
        interface=[(0.0, "theta_z"), (L, "theta_z"), (0.0, "theta_y"), (L, "theta_y"),
                   (L, "theta_x")],
        n_modes=spec["modes"], kind="frame")
    return FloatingBeam3D(cb, s_ref=L / 2, s_origin=L / 2, gravity=gravity,
                          points={"left": 0.0, "mid": L / 2, "right": L})


def build_assembly3d(scenario: Scenario) -> tuple[Assembly3D, np.ndarray, dict[str, Any]]:
    """(spatial assembly, initial configuration q0 (nq,), info) of a spatial scenario."""
    d = scenario.data
    g = tuple(d["world"]["gravity"])
    bodies, arms = _arm_bodies(scenario, ArmBody3D)
    beams = {}
    for i, b in enumerate(d["beams"]):
        props = beam_properties(b, scenario, f"beams[{i}]")
        if props.EIy is None or props.GJ is None or props.rhoIp is None:
            raise _fail(scenario, f"beams[{i}]", "E, rho, G and section (a spatial beam "
                        "needs both bending planes and torsion)", "EI/rhoA")
        beams[b["name"]] = _held(held_beam_3d, props, b, g, scenario, i)
        bodies.append(FlexBody3D(b["name"], beams[b["name"]]))
    if d["rigid_bodies"]:
        raise _fail(scenario, "rigid_bodies", "none in a spatial assembly (not supported yet)",
                    len(d["rigid_bodies"]))
    welds = []
    for i, a in enumerate(d["attachments"]):
        _check_attachment(scenario, i, a, bodies, arms)
        welds.append(Weld3D(a["name"], a["kind"], a["body1"], a["point1"], a["body2"],
                            a["point2"], pin.rpy.rpyToMatrix(np.array(a["rpy_offset"]))))
    try:
        asm = Assembly3D(bodies, welds)
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, "attachments") from exc
    init = d.get("initial")
    if init is None or init["body"] not in beams or len(init["pose"]) != 6:
        raise _fail(scenario, "initial", "body = a beam and pose = [x, y, z, roll, pitch, yaw]",
                    init)
    q = np.zeros(asm.nq)
    for name, (arm, r) in arms.items():
        q[asm.qslices[name]] = r.get("q0", np.zeros(arm.nq))
    pose = np.asarray(init["pose"], dtype=float)
    fb = beams[init["body"]]
    qb = fb.neutral()
    qb[:3] = pose[:3]
    qb[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(pose[3:])).coeffs()
    q[asm.qslices[init["body"]]] = qb
    fdata = fb.create_data()
    for i, w in enumerate(asm.welds):
        arm, _ = arms[w.body1]
        M2 = fb.point_pose(fdata, qb, w.point2)
        target = pin.SE3(M2.rotation @ w.rotation, M2.translation)
        sl = asm.qslices[w.body1]
        try:
            res = solve_ik(arm, asm.by_name[w.body1].data, w.point1, target, q[sl],
                           tol=1e-13, max_iter=500)
        except FlexdynError as exc:
            raise rewrap_error(exc, scenario, f"attachments[{i}] (initial pose)") from exc
        q[sl] = res.q
    phi = evaluate3d(asm, q, np.zeros(asm.nv))[2]
    if phi.size and np.max(np.abs(phi)) > 1e-9:
        raise _fail(scenario, "initial", "a closed chain (|constraint residual| < 1e-9)",
                    float(np.max(np.abs(phi))))
    check_initial_singularity(scenario, asm, q, arms)
    return asm, q, {"arms": arms, "beams": beams}


def check_controllers(scenario: Scenario) -> None:
    """``[[controllers]]``: at most one per robot unless every law on that robot says
    ``combine = "sum"``; a ``rate_hz`` whose period 1/rate_hz is a whole number (>= 1) of
    fixed steps ``simulation.dt`` (the zero-order hold is latched at step starts: another period
    would be rounded to whole steps). Errors name ``controllers[i].KEY`` and the file."""
    d = scenario.data
    ctrls = d["controllers"]
    for i, c in enumerate(ctrls):
        if c.get("kind", "joint-pd") != "joint-pd":
            raise _fail(scenario, f"controllers[{i}].kind", "joint-pd (the active-damping "
                        "laws drive the patches of a smart-beam scenario)", c["kind"])
    for i, c in enumerate(ctrls):
        others = [j for j, o in enumerate(ctrls) if o["robot"] == c["robot"] and j != i]
        if others and not all(ctrls[j].get("combine") == "sum" for j in [i, *others]):
            j = max(i, others[-1])
            raise _fail(scenario, f"controllers[{j}].robot",
                        f"one controller per robot (controllers[{min(i, others[0])}] also drives "
                        f"{c['robot']!r}; set combine = \"sum\" on each to add their torques)",
                        c["robot"])
        rate = c.get("rate_hz")
        if rate is None:
            continue
        sim = d["simulation"]
        dt = sim["dt"]
        ratio = 1.0 / (rate * dt)
        k = round(ratio)
        if sim["integrator"] == "adaptive" or k < 1 or abs(ratio - k) > 1e-9 * max(k, 1):
            raise _fail(scenario, f"controllers[{i}].rate_hz",
                        f"a rate whose period is a whole number of fixed steps simulation.dt = "
                        f"{dt:g} s (1/rate_hz = {1.0 / rate:g} s is {ratio:.6g} steps"
                        + (", and the adaptive integrator has no fixed step" if
                           sim["integrator"] == "adaptive" else "") + ")", rate)


def _controllers(scenario: Scenario, vslices: dict, arms: dict, q0: np.ndarray,
                 qslices: dict) -> list:
    check_controllers(scenario)
    out = []
    for i, c in enumerate(scenario.data["controllers"]):
        if c["robot"] not in arms:
            raise _fail(scenario, f"controllers[{i}].robot", f"one of {', '.join(arms)}",
                        c["robot"])
        arm, _ = arms[c["robot"]]
        try:
            law = JointPD(arm, q0[qslices[c["robot"]]], c["kp"], c["kd"],
                          gravity_compensation=c["gravity_compensation"],
                          amplitude=c["amplitude"], frequency=c["frequency"])
        except FlexdynError as exc:
            raise rewrap_error(exc, scenario, f"controllers[{i}]") from exc
        out.append((qslices[c["robot"]], vslices[c["robot"]], law))
    return out


class TorqueSchedule:
    """Actuator torques of an assembly scenario: the ``[[inputs]]`` torque profiles plus the
    controllers, each evaluated at every integrator stage or, with ``rate_hz``, sampled at its
    own rate through the sampled-data actuator :class:`~flexdyn.control.sampled.ZeroOrderHold`
    (the assembly system calls :meth:`latch` before every step; sample k of a controller is
    taken at t_k = k / rate_hz from an integer counter and the law is handed t_k)."""

    def __init__(self, signal_torque, laws: list, rates: list, nv: int) -> None:  # noqa: ANN001
        self.signal_torque = signal_torque
        self.laws = laws
        self.period = [None if r is None else 1.0 / r for r in rates]
        self.holds = [None if T is None else ZeroOrderHold(_sliced(law, qs, vs), T)
                      for (qs, vs, law), T in zip(laws, self.period, strict=True)]
        self.nv = nv

    @property
    def held(self) -> list:
        """The held command of each controller (None: evaluated at every stage, or no sample
        yet)."""
        return [None if z is None else z.held for z in self.holds]

    def latch(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        for z in self.holds:
            if z is not None:
                z.latch(t, q, v)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau = np.zeros(self.nv) if self.signal_torque is None else self.signal_torque(t, q, v)
        for (qs, vs, law), z in zip(self.laws, self.holds, strict=True):
            if z is None:
                tau[vs] += law(t, q[qs], v[vs])
            else:
                if z.held is None:
                    z.latch(t, q, v)
                tau[vs] += z.held
        return tau


def _joint_law_data(scenario: Scenario, laws: list) -> list[JointPDLaw] | None:
    """The controllers as data for the compiled spatial loop, when every one is evaluated at
    every stage and no robot has two; None otherwise (the Python torque function runs)."""
    ctrl = scenario.data["controllers"]
    robots = [c["robot"] for c in ctrl]
    if any(c.get("rate_hz") is not None for c in ctrl) or len(set(robots)) != len(robots):
        return None
    return [JointPDLaw(c["robot"], law.kp, law.kd, law.q_center, law.amplitude,
                       law.frequency, law.gravity_compensation)
            for c, (_, _, law) in zip(ctrl, laws, strict=True)]


def _sliced(law, qs: slice, vs: slice):  # noqa: ANN001, ANN202
    """``law(t, q[qs], v[vs])`` as a function of the whole assembly state."""
    return lambda tk, q, v: law(tk, q[qs], v[vs])


def _combined_torque(scenario: Scenario, signal_torque, laws: list, nv: int):  # noqa: ANN001, ANN202
    if signal_torque is None and not laws:
        return None
    rates = [c.get("rate_hz") for c in scenario.data["controllers"]]
    return TorqueSchedule(signal_torque, laws, rates, nv)


def _loads(scenario: Scenario, names: list[str], spatial: bool) -> list:
    out = []
    n = 3 if spatial else 2
    for i, w in enumerate(scenario.data["wrenches"]):
        if w["body"] not in names:
            raise _fail(scenario, f"wrenches[{i}].body", f"one of {', '.join(names)}",
                        w["body"])
        force = np.asarray(w["force"], float)
        moment = np.atleast_1d(np.asarray(w["moment"], float))
        if force.shape != (n,):
            raise _fail(scenario, f"wrenches[{i}].force", f"{n} components", w["force"])
        if moment.size == 1 and spatial and np.any(moment):
            raise _fail(scenario, f"wrenches[{i}].moment", "3 components", w["moment"])
        moment = np.zeros(3) if (spatial and moment.size == 1) else moment
        if moment.shape != ((3,) if spatial else (1,)):
            raise _fail(scenario, f"wrenches[{i}].moment", "3 components" if spatial else
                        "one number (mz)", w["moment"])
        value = np.concatenate([force, moment])
        t0, t1 = w["t_start"], w.get("t_end", np.inf)
        if not t1 > t0:
            raise _fail(scenario, f"wrenches[{i}].t_end", f"a time after t_start = {t0:g} s",
                        t1)

        def wrench(t: float, value=value, t0=t0, t1=t1) -> np.ndarray:
            return value if t0 <= t < t1 else 0.0 * value

        out.append((w["body"], w["point"], wrench))
    return out


def initial_configuration(scenario: Scenario, asm: Assembly, arms: dict, beams: dict
                          ) -> np.ndarray:
    d = scenario.data
    q = np.zeros(asm.nv)
    for name, (arm, r) in arms.items():
        q[asm.slices[name]] = r.get("q0", np.zeros(arm.nq))
    init = d.get("initial")
    if init is None:
        raise _fail(scenario, "initial", "a table with body and pose", None)
    obj = init["body"]
    if obj not in asm.by_name:
        raise _fail(scenario, "initial.body", f"one of {', '.join(asm.by_name)}", obj)
    if len(init["pose"]) != 3:
        raise _fail(scenario, "initial.pose", "[x, y, theta] for a planar assembly",
                    init["pose"])
    q[asm.slices[obj]][:3] = init["pose"]
    body = asm.by_name[obj]
    for i, att in enumerate(asm.attachments):
        if att.body2 != obj:
            continue
        arm, _ = arms[att.body1]
        target = body.point_pose(q[asm.slices[obj]], att.point2).copy()
        target[2] += att.angle_offset
        sl = asm.slices[att.body1]
        try:
            res = solve_ik(arm, asm.by_name[att.body1].data, att.point1, target, q[sl],
                           planar=True, tol=1e-13, max_iter=500)
        except FlexdynError as exc:
            raise rewrap_error(exc, scenario, f"attachments[{i}] (initial pose)") from exc
        q[sl] = res.q
    phi = constraints(asm, q)[0]
    if phi.size and np.max(np.abs(phi)) > 1e-9:
        raise _fail(scenario, "initial", "a closed chain (|constraint residual| < 1e-9)",
                    float(np.max(np.abs(phi))))
    check_initial_singularity(scenario, asm, q, arms)
    return q


# An attached arm counts as singular at the start when the smallest singular value of the rows
# of its attachment-point Jacobian that the attachment constrains is below this fraction of the
# largest: a stretched-out or folded arm gives round-off (1e-16); an elbow 1e-6 rad from
# straight gives about 1e-6.
SINGULAR_RCOND = 1e-6


def check_initial_singularity(scenario: Scenario, asm: Any, q: np.ndarray, arms: dict
                              ) -> None:
    """Raise a ScenarioError naming ``attachments[i]`` when an arm starts at a kinematic
    singularity of the point it holds (it cannot move that point along some constrained
    direction: the closed chain then has no joint torque for that load and the run fails)."""
    spatial = hasattr(asm, "welds")
    for i, att in enumerate(asm.welds if spatial else asm.attachments):
        arm, _ = arms[att.body1]
        sl = asm.qslices[att.body1] if spatial else asm.slices[att.body1]
        data = asm.by_name[att.body1].data
        qa = np.asarray(q[sl], dtype=float)
        if spatial:
            J = A.frame_jacobian(arm, data, qa, att.point1)[:att.rows]
        else:
            J = A.planar_jacobian(arm, data, qa, att.point1)[:att.rows]
        sv = np.linalg.svd(J, compute_uv=False)
        if sv.size == 0 or not sv[-1] > SINGULAR_RCOND * sv[0]:
            raise _fail(scenario, f"attachments[{i}] (initial pose)",
                        f"a non-singular configuration of robot {att.body1!r} at "
                        f"{att.point1!r} (singular values of its {att.rows}-row Jacobian above "
                        f"{SINGULAR_RCOND:g} x the largest; the arm is stretched out or folded: "
                        f"move initial.pose or the robot's base)",
                        f"singular values {np.array2string(sv, precision=3)} at q = "
                        f"{np.array2string(qa, precision=4)}")


def _torque_function(scenario: Scenario, asm: Assembly, arms: dict):  # noqa: ANN202
    d = scenario.data
    sigs = []
    for i, spec in enumerate(d["inputs"]):
        path = f"inputs[{i}]"
        if spec["robot"] not in arms:
            raise _fail(scenario, f"{path}.robot", f"one of {', '.join(arms)}", spec["robot"])
        if spec["kind"] != "torque":
            raise _fail(scenario, f"{path}.kind", "torque (assemblies take joint torques)",
                        spec["kind"])
        arm, _ = arms[spec["robot"]]
        j = spec["joint"]
        if isinstance(j, str):
            j = arm.model.joints[arm.model.getJointId(j)].idx_v if j in arm.joint_names else -1
        if not 0 <= j < arm.nv:
            raise _fail(scenario, f"{path}.joint", f"a joint of {spec['robot']}", spec["joint"])
        sigs.append((asm.slices[spec["robot"]].start + j, build_signal(spec, path,
                                                                        str(scenario.path))))
    if not sigs:
        return None, []
    idx = np.array([k for k, _ in sigs])
    fns = [s for _, s in sigs]
    tau = np.zeros(asm.nv)

    def torque(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau[idx] = [f(t)[0] for f in fns]
        return tau.copy()

    return torque, sigs


def max_internal_force(res: SimulationResult, asm: Any, beams: dict) -> float | None:
    """Largest internal (squeeze/shear) force of a planar beam held by two 3R arms.

    By the object-space model's definition (:func:`flexdyn.assembly.object_space.internal_wrench`:
    the null-space part of the end wrenches, moments weighted by 1/L^2).

    Parameters
    ----------
    res : SimulationResult
        The run; its recorded attachment multipliers give the end wrenches.
    asm : Assembly
        The planar assembly that was simulated.
    beams : dict
        Beam name -> its floating beam; exactly one beam welded to two arm tips qualifies.

    Returns
    -------
    float or None
        max over the samples of the internal force [N]; None for any other layout.
    """
    from flexdyn.assembly import object_space as osm

    if hasattr(asm, "welds") or len(beams) != 1 or len(asm.attachments) != 2:
        return None
    (name, fb), = beams.items()
    if any(a.body2 != name or a.kind != "weld" for a in asm.attachments):
        return None
    arms = [asm.by_name[a.body1].arm for a in asm.attachments]
    L = fb.length
    try:
        model = osm.ObjectSpaceModel(
            arms, (osm.Grasp((-L / 2, 0.0), asm.attachments[0].angle_offset),
                   osm.Grasp((L / 2, 0.0), asm.attachments[1].angle_offset)),
            fb.mass_total, fb.mass_total * L**2 / 12.0)
    except FlexdynError:
        return None
    f_on_beam = -res["lam"]  # wrenches of the arms on the beam (both welds: 6 columns)
    X = res["q"][:, asm.slices[name]][:, :3]
    return osm.max_internal_force_n(model, X, f_on_beam)


def _assembly_metrics(res: SimulationResult, asm: Any, beams: dict) -> None:
    lam = res["lam"]
    if lam.size:
        res.channels["boundary_wrench"] = -lam
        res.units["boundary_wrench"] = "N|N m (wrench of body1 on body2, world axes)"
        f = []
        r = 0
        spatial = hasattr(asm, "welds")
        for att in (asm.welds if spatial else asm.attachments):
            f.append(np.linalg.norm(lam[:, r:r + (3 if spatial else 2)], axis=1))
            r += att.rows
        res.metrics["max_boundary_force_n"] = float(np.max(f))
    if "tau" in res.channels:
        res.metrics["max_joint_torque_nm"] = float(np.max(np.abs(res["tau"])))
    res.metrics["max_internal_force_n"] = max_internal_force(res, asm, beams)
    defl = []
    for name, fb in beams.items():
        qs = asm.qslices[name] if hasattr(asm, "qslices") else asm.slices[name]
        eta = res["q"][:, qs][:, fb.nq - fb.n:]
        s = np.linspace(0.0, fb.length, 41)
        v = eta @ fb.basis.shapes(s, "v").T  # (N, 41), chord frame
        res.channels[f"{name}/deflection"] = v
        res.units[f"{name}/deflection"] = "m (chord frame, 41 stations, along local y)"
        amp = np.abs(v)
        if "w" in fb.basis.components:
            w = eta @ fb.basis.shapes(s, "w").T
            res.channels[f"{name}/deflection_w"] = w
            res.units[f"{name}/deflection_w"] = "m (chord frame, 41 stations, along local z)"
            amp = np.hypot(v, w)
        defl.append(float(np.max(amp)))
    res.metrics["max_beam_deflection_m"] = max(defl) if defl else None


def _include_postprocessing(res: SimulationResult, seconds: float) -> None:
    """Count the run's post-processing (``seconds`` [s]: the loop's set-up and the recorded
    channels reduced to the case's metrics) in ``wall_time_s`` and ``realtime_factor``;
    ``postprocess_time_s`` records it alone."""
    m = res.metrics
    m["postprocess_time_s"] = seconds
    if m.get("wall_time_s") is not None:
        m["wall_time_s"] += seconds
        sim = m.get("simulated_time_s")
        m["realtime_factor"] = sim / m["wall_time_s"] if sim and m["wall_time_s"] > 0 else None


def run_assembly(scenario: Scenario, progress: bool | None = None) -> dict[str, SimulationResult]:
    d = scenario.data
    analysis = d["analysis"]
    if analysis["space"] == "spatial":
        if analysis["kind"] != "dynamic":
            raise _fail(scenario, "analysis.kind", "dynamic for a spatial assembly",
                        analysis["kind"])
        asm3, q0, info = build_assembly3d(scenario)
        if d["inputs"]:
            raise _fail(scenario, "inputs", "controllers (joint-pd) for a spatial assembly",
                        len(d["inputs"]))
        laws = _controllers(scenario, asm3.vslices, info["arms"], q0, asm3.qslices)
        system3 = AssemblySystem3D(asm3, torque=_combined_torque(scenario, None, laws, asm3.nv),
                                   projection=analysis["projection"],
                                   loads=_loads(scenario, [b.name for b in asm3.bodies], True),
                                   path=analysis["path"],
                                   joint_laws=_joint_law_data(scenario, laws),
                                   project_at=analysis["project_at"])
        x0 = np.concatenate([q0, np.zeros(asm3.nv), [0.0, 0.0]])
        w0 = time.perf_counter()
        res = simulate_system(system3, x0, settings_from(d["simulation"]), progress)
        _assembly_metrics(res, asm3, info["beams"])
        # everything of the two calls but the loop itself and compilation
        _include_postprocessing(res, time.perf_counter() - w0 - res.metrics["wall_time_s"]
                                - res.metrics["compile_time_s"])
        res.metrics["path"] = system3.path
        return {"main": res}
    asm, q0, info = build_assembly(scenario)
    torque, _ = _torque_function(scenario, asm, info["arms"])
    static_metrics: dict[str, Any] = {}
    if analysis["kind"] == "static":
        from flexdyn.assembly.statics import static_hold

        if len(info["beams"]) != 1 or torque is not None or d["controllers"] or d["wrenches"]:
            raise _fail(scenario, "analysis.kind", "static: one held beam and no inputs",
                        analysis["kind"])
        beam = next(iter(info["beams"]))
        try:
            sol = static_hold(asm, beam, d["initial"]["pose"], q_seed=q0)
        except FlexdynError as exc:
            raise rewrap_error(exc, scenario, "analysis (static solve)") from exc
        q0 = sol.q
        hold = sol.tau.copy()
        static_metrics = dict(sol.metrics)
        static_metrics["static_residual_rel"] = sol.residual

        def torque(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:  # noqa: F811
            return hold.copy()

    laws = _controllers(scenario, asm.slices, info["arms"], q0, asm.slices)
    system = AssemblySystem(asm, torque=_combined_torque(scenario, torque, laws, asm.nv),
                            projection=analysis["projection"],
                            loads=_loads(scenario, [b.name for b in asm.bodies], False))
    x0 = np.concatenate([q0, np.zeros(asm.nv), [0.0, 0.0]])
    res = simulate_system(system, x0, settings_from(d["simulation"]), progress)
    _assembly_metrics(res, asm, info["beams"])
    res.metrics["path"] = "compiled" if asm.backend == "numba" else "reference"
    res.metrics.update(static_metrics)
    if static_metrics:
        res.metrics["max_drift_m"] = float(np.max(np.abs(res["q"] - q0)))
    return {"main": res}


register_runner("assembly", run_assembly)
