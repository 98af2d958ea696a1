"""Running scenarios: build the systems a resolved scenario describes, integrate them, compute
metrics, and write the outputs of ``flexdyn run`` (metrics.json, timeseries.npz, plots,
scenario.toml).

Runners are registered per ``scenario.kind`` (:func:`register_runner`): the foundation ships
``"arm"``; later layers add assemblies and studies. A runner returns ``{case: SimulationResult}``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from flexdyn.errors import FlexdynError, OutputError, ScenarioError, SimulationDivergedError
from flexdyn.rigid.arm import ArmModel
from flexdyn.rigid.robots import load_arm
from flexdyn.scenario.format import build_signal
from flexdyn.scenario.loader import Scenario
from flexdyn.sim.arm_system import ArmSystem
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.sim.result import SimulationResult, write_metrics, write_timeseries

Runner = Callable[[Scenario, bool | None], dict[str, SimulationResult]]
RUNNERS: dict[str, Runner] = {}
PLOTTERS: dict[str, Callable] = {}


def register_runner(kind: str, runner: Runner, plotter: Callable | None = None) -> None:
    """Register the runner of ``scenario.kind`` (and optionally extra plots of its results,
    ``plotter(out_dir, scenario, results)``, written beside the generic ones)."""
    RUNNERS[kind] = runner
    if plotter is not None:
        PLOTTERS[kind] = plotter


def _rewrap(exc: FlexdynError, scenario: Scenario, key: str) -> ScenarioError:
    return ScenarioError(f"{scenario.path}: {key}: {exc}", file=str(scenario.path), key=key,
                         expected=getattr(exc, "expected", None), got=getattr(exc, "got", None))


def load_robot(scenario: Scenario, i: int) -> ArmModel:
    """The ArmModel of ``[[robots]]`` entry ``i`` (base pose and world gravity applied); errors
    name ``robots[i].urdf`` (or ``.ee_frame``) and the file."""
    d = scenario.data
    r = d["robots"][i]
    base = pin.SE3(pin.rpy.rpyToMatrix(np.array(r["base"]["rpy"])), np.array(r["base"]["xyz"]))
    try:
        return load_arm(r["urdf"], base=base, name=r["name"], ee_frame=r.get("ee_frame"),
                        gravity=tuple(d["world"]["gravity"]))
    except FlexdynError as exc:
        field = "ee_frame" if "frame" in type(exc).__name__.lower() else "urdf"
        raise _rewrap(exc, scenario, f"robots[{i}].{field}") from exc


def settings_from(sim: dict[str, Any]) -> IntegratorSettings:
    return IntegratorSettings(method=sim["integrator"], dt=sim["dt"], duration=sim["duration"],
                              output_dt=sim.get("output_dt"), rtol=sim["rtol"], atol=sim["atol"])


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
            raise _rewrap(exc, scenario, f"outputs.frames[{k}]") from exc
    q0 = np.asarray(r.get("q0", np.zeros(arm.nq)), float)
    v0 = np.asarray(r.get("v0", np.zeros(arm.nv)), float)
    for key, vec, n in (("q0", q0, arm.nq), ("v0", v0, arm.nv)):
        if vec.shape != (n,):
            raise ScenarioError(f"{file}: robots[0].{key}: expected {n} values, got {vec.size}",
                                file=file, key=f"robots[0].{key}", expected=n, got=vec.size)
    try:
        system = ArmSystem(arm, torques=torques, motions=motions, damping=r["damping"],
                           saturate=r["saturate_torques"], frames=frames)
    except FlexdynError as exc:
        raise _rewrap(exc, scenario, "robots[0].damping") from exc
    return system, system.initial_state(q0, v0)


def check_control_period(scenario: Scenario, table: str, control_dt: float,
                         settings: IntegratorSettings) -> None:
    """A sampled controller's period ``[table] control_dt`` must be a whole number (>= 1) of fixed
    integrator steps (zero-order hold latched at step starts): ScenarioError naming the key
    otherwise (also for the adaptive method, which has no fixed step)."""
    ratio = control_dt / settings.dt
    if settings.method == "adaptive" or abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(f"{scenario.path}: {table}.control_dt: expected a multiple of a fixed "
                            f"simulation.dt = {settings.dt:g} s, got {control_dt:g} s",
                            file=str(scenario.path), key=f"{table}.control_dt",
                            expected=f"k * {settings.dt:g}", got=control_dt)


def simulate_system(system: Any, x0: np.ndarray, settings: IntegratorSettings,
                    progress: bool | None = None, integrator: Any = None) -> SimulationResult:
    """Integrate and package a :class:`SimulationResult` with the common metrics
    (``energy_balance_rel``, ``wall_time_s``, ``realtime_factor``, and the system's own).
    On divergence the partial result is attached to the raised error as ``result``.
    ``integrator``: a replacement for :func:`flexdyn.sim.integrators.integrate` with its
    signature and contract (e.g. a compiled closed loop producing the same trajectory)."""
    try:
        traj = (integrate if integrator is None else integrator)(system, x0, settings,
                                                                 progress=progress)
        status, message, err = "ok", "", None
    except SimulationDivergedError as exc:
        traj, status, message, err = exc.trajectory, "diverged", str(exc), exc
    t, _, chans = traj.arrays()
    result = SimulationResult(t=t, channels=chans, units=dict(system.units), status=status,
                              message=message)
    simulated = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    result.metrics["energy_balance_rel"] = result.energy_balance_rel()
    if hasattr(system, "metrics"):
        result.metrics.update(system.metrics(chans))
    result.metrics["wall_time_s"] = traj.wall_time_s
    result.metrics["realtime_factor"] = (simulated / traj.wall_time_s
                                         if traj.wall_time_s > 0 else None)
    result.metrics["simulated_time_s"] = simulated
    for k in ("rhs_calls", "rhs_calls_per_step", "jacobian_evals", "newton_iterations_mean",
              "linearizations", "fused_steps"):
        if k in traj.stats:
            result.metrics[k] = traj.stats[k]
    if err is not None:
        err.result = result
        raise err
    return result


def run_arm(scenario: Scenario, progress: bool | None = None) -> dict[str, SimulationResult]:
    system, x0 = build_arm_system(scenario)
    res = simulate_system(system, x0, settings_from(scenario.data["simulation"]), progress)
    if "tau" in res.channels:
        res.metrics["max_joint_torque_nm"] = float(np.max(np.abs(res["tau"])))
    return {"main": res}


register_runner("arm", run_arm)


def run_scenario(scenario: Scenario, progress: bool | None = None) -> dict[str, SimulationResult]:
    """Run every case of a scenario. On divergence raises SimulationDivergedError whose
    ``results`` field holds all cases computed so far (the failing one partial)."""
    return RUNNERS[scenario.data["scenario"]["kind"]](scenario, progress)


def write_outputs(out_dir: Path, scenario: Scenario, results: dict[str, SimulationResult]) -> None:
    """metrics.json, timeseries.npz, scenario.toml and (if enabled) PNG plots in ``out_dir``."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out {out_dir}: expected a writable directory, got {exc}",
                          path=str(out_dir), expected="a directory", got=str(exc)) from exc
    write_metrics(out_dir / "metrics.json", scenario.name, results)
    write_timeseries(out_dir / "timeseries.npz", results)
    (out_dir / "scenario.toml").write_text(scenario.to_toml())
    if scenario.data.get("outputs", {}).get("plots", True):
        from flexdyn.scenario.plots import plot_results

        plot_results(out_dir, scenario, results)
        extra = PLOTTERS.get(scenario.data["scenario"]["kind"])
        if extra is not None:
            extra(out_dir, scenario, results)

