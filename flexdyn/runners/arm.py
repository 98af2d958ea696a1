"""Runner of ``kind = "arm"``: one arm from a URDF driven by prescribed joint torques or motions
(``[[inputs]]``), integrated as an :class:`~flexdyn.sim.arm_system.ArmSystem`."""

from __future__ import annotations

import numpy as np

from flexdyn.errors import FlexdynError, ScenarioError
from flexdyn.rigid.arm import reduce_configuration
from flexdyn.scenario.format import build_signal
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import (
    load_robot,
    register_runner,
    rewrap_error,
    settings_from,
    simulate_system,
)
from flexdyn.sim.arm_system import ArmSystem
from flexdyn.sim.integrators import bounded_memory
from flexdyn.sim.result import SimulationResult

__all__ = ["build_arm_system", "run_arm"]


def build_arm_system(scenario: Scenario) -> tuple[ArmSystem, np.ndarray]:
    """The :class:`ArmSystem` and initial state x0 of an ``kind = "arm"`` scenario."""
    d = scenario.data
    file = str(scenario.path)
    if len(d["robots"]) != 1:
        raise ScenarioError(f"{file}: robots: expected exactly one robot for kind 'arm', got "
                            f"{len(d['robots'])}", file=file, key="robots", expected=1,
                            got=len(d["robots"]))
    r = d["robots"][0]
    arm = load_robot(scenario, 0)
    torques, motions = {}, {}
    joint_names = list(arm.model.names)[1:]
    for i, spec in enumerate(d["inputs"]):
        path = f"inputs[{i}]"
        if spec["robot"] != r["name"]:
            raise ScenarioError(f"{file}: {path}.robot: expected one of {r['name']!r}, got "
                                f"{spec['robot']!r}", file=file, key=f"{path}.robot",
                                expected=[r["name"]], got=spec["robot"])
        j = spec["joint"]
        if isinstance(j, str):
            if j not in joint_names:
                raise ScenarioError(f"{file}: {path}.joint: expected one of "
                                    f"{', '.join(joint_names)}, got {j!r}", file=file,
                                    key=f"{path}.joint", expected=joint_names, got=j)
            j = arm.model.joints[arm.model.getJointId(j)].idx_v
        if not 0 <= j < arm.nv:
            raise ScenarioError(f"{file}: {path}.joint: expected an index in 0..{arm.nv - 1}, "
                                f"got {j}", file=file, key=f"{path}.joint",
                                expected=f"0..{arm.nv - 1}", got=j)
        target = torques if spec["kind"] == "torque" else motions
        if j in torques or j in motions:
            raise ScenarioError(f"{file}: {path}.joint: joint {j} already has an input",
                                file=file, key=f"{path}.joint", expected="one input per joint",
                                got=j)
        target[j] = build_signal(spec, path, file)
    frames = tuple(d["outputs"]["frames"])
    for k, f in enumerate(frames):
        try:
            arm.frame_id(f)
        except FlexdynError as exc:
            raise rewrap_error(exc, scenario, f"outputs.frames[{k}]") from exc
    try:  # q0 of the unlocked joints or of every joint (locked ones where they are locked)
        q0 = reduce_configuration(arm, r["q0"], "q0") if "q0" in r else np.zeros(arm.nq)
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, "robots[0].q0") from exc
    v0 = np.asarray(r.get("v0", np.zeros(arm.nv)), float)
    for key, vec, n in (("q0", q0, arm.nq), ("v0", v0, arm.nv)):
        if vec.shape != (n,):
            raise ScenarioError(f"{file}: robots[0].{key}: expected {n} values, got {vec.size}",
                                file=file, key=f"robots[0].{key}", expected=n, got=vec.size)
    try:
        system = ArmSystem(arm, torques=torques, motions=motions, damping=r["damping"],
                           saturate=r["saturate_torques"], frames=frames)
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, "robots[0].damping") from exc
    return system, system.initial_state(q0, v0)



def run_arm(scenario: Scenario, progress: bool | None = None) -> dict[str, SimulationResult]:
    """``kind = "arm"``: one case ``main``. Its metrics are peaks and the energy balance, so
    under ``flexdyn run`` the samples stream to disk without staying in memory
    (:func:`flexdyn.sim.integrators.bounded_memory`)."""
    system, x0 = build_arm_system(scenario)
    settings = settings_from(scenario.data["simulation"], scenario)
    with bounded_memory():
        res = simulate_system(system, x0, settings, progress, peaks=("tau",))
    if "tau" in res.channels:
        res.metrics["max_joint_torque_nm"] = res.peaks["tau"]
    return {"main": res}


register_runner("arm", run_arm)
