"""Study S3 (kind ``"s3-study"``): two S0 arms carrying a rigid beam along a circle, adaptive
control without velocity feedback against two velocity-feedback baselines.

Plant: the rigid-object cooperative system THROUGH THE PLANAR ASSEMBLY
(:mod:`flexdyn.assembly.planar`: two :class:`ArmBody` welded to a :class:`RigidBody2D` beam,
constrained Lagrangian dynamics, RK4 with projection), not the reduced object-space model the
controllers are designed on. Controllers (:mod:`flexdyn.control.adaptive`) are sampled every
``control_dt`` (1 kHz) with a zero-order hold (:meth:`AssemblySystem.begin_step`): at each
sample the object pose X (the beam body's coordinates, plus optional Gaussian noise of standard
deviation ``noise_std`` from a fixed seed) is measured, the joint angles used for the torque
mapping are those of X by inverse kinematics (so every feedback signal comes from the one
measured pose), the law returns U (3,) and :func:`flexdyn.assembly.object_space.distribute`
(zero internal wrench) turns it into the six joint torques. ``distribute`` needs a closure
velocity; R^T J^-T tau = U holds for ANY closure-consistent velocity (the velocity terms of
M_m qdd + n_m and of c_cr are the same), so the position-only law passes the velocity of the
DESIRED motion at the measured pose (the object force is exact; only the "zero internal wrench"
refers to the desired rather than the actual motion), the velocity laws their measured one.

Trajectory scaling: S3 prints X_d = (sin t, cos t, 0) (metres would be far outside the S0 arms'
reach, l1 + l2 = 0.56 m); we use S0's X_d = (0.1 sin t, 0.1 cos t + 0.1, 0) m (radius 0.1 m,
centre (0, 0.1) m, 1 rad/s), for which :data:`~flexdyn.studies.s0.model.S0_LAYOUT` was
placed. Initial estimates: S3's twenty values via
:func:`flexdyn.studies.s3.model.s3_initial_estimate`; Gamma = 0.1 I; 20 s.

Cases (exact names): ``adaptive_position_only``, ``adaptive_with_velocity`` (Slotine-Li, true
velocities), ``ctc_wrong_params`` (computed torque with the initial estimates, true
velocities); with noise: ``adaptive_position_only_noisy`` and ``adaptive_with_velocity_noisy``
(velocities by backward differences of the noisy poses at the control rate, zero at the first
sample; both cases see the same noise sequence).

Metrics per case: ``rmse_x_m``, ``rmse_y_m``, ``rmse_theta_rad`` (over all recorded samples),
``rmse_position_m`` (sqrt of mean ex^2 + ey^2), ``final_position_error_m`` (|(ex, ey)| at the
end), ``final_orientation_error_rad``, ``param_error_initial_rel``, ``param_error_final_rel``
(:func:`~flexdyn.assembly.regressor.param_error_rel`), ``max_param_estimate`` (max |theta_hat|
over the run), ``velocity_used`` (bool), ``noise_std_x_m``, ``noise_std_y_m``,
``noise_std_theta_rad``, ``max_joint_torque_nm``, and
from :func:`simulate_system` ``energy_balance_rel``, ``wall_time_s``, ...; the noisy cases add
``rmse_position_increase_m`` (their ``rmse_position_m`` minus that of the noise-free case of the
same law, when run). Errors use the TRUE pose of the beam body.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.assembly import object_space as osm
from flexdyn.assembly import regressor as rg
from flexdyn.assembly.planar import ArmBody, Assembly, AssemblySystem, Attachment, RigidBody2D
from flexdyn.control import adaptive as ad
from flexdyn.control.sampled import SampleClock
from flexdyn.errors import FlexdynError, ScenarioError, SimulationDivergedError
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import (
    check_control_period,
    load_robot,
    register_runner,
    rewrap_error,
    run_cases,
    settings_from,
    simulate_system,
)
from flexdyn.scenario.schema import Field, nonnegative, positive, register_table
from flexdyn.sim.integrators import IntegratorSettings
from flexdyn.sim.result import SimulationResult
from flexdyn.studies.s3.model import s3_initial_estimate

__all__ = ["CASES", "S3Actuation", "S3System", "build_s3", "make_controller", "run_s3",
           "case_metrics"]

CASES = ("adaptive_position_only", "adaptive_with_velocity", "ctc_wrong_params",
         "adaptive_position_only_noisy", "adaptive_with_velocity_noisy",
         "adaptive_position_only_flexible")
_LAW = {"adaptive_position_only": "position_only", "adaptive_position_only_noisy": "position_only",
        "adaptive_with_velocity": "slotine_li", "adaptive_with_velocity_noisy": "slotine_li",
        "ctc_wrong_params": "ctc", "adaptive_position_only_flexible": "position_only"}
# the flexible-beam plant: the scenario's [[beams]] entry (the S0 beam of the base file
# _s0-system.toml: Craig-Bampton held basis) in place of the rigid object, integrated at FLEX_DT
# (its modes need it) under the same 1 kHz zero-order-hold controller
FLEX_DT = 2e-4


def _cases(v: Any) -> str | None:
    bad = [c for c in v if c not in CASES]
    return None if v and not bad else f"a non-empty list of case names from {', '.join(CASES)}"


S3 = {
    "radius": Field("float", default=0.1, check=positive, doc="circle radius a, m"),
    "center": Field("vector", length=2, default=[0.0, 0.1], doc="circle centre, m"),
    "omega": Field("float", default=1.0, check=positive, doc="rad/s"),
    "theta0": Field("float", default=0.0, doc="desired orientation, rad"),
    "initial_offset": Field("vector", length=3, default=[0.0, 0.0, 0.0],
                            doc="X(0) - X_d(0) (m, m, rad); the plant starts at rest"),
    "control_dt": Field("float", default=1e-3, check=positive, doc="sample period, s"),
    "Gamma": Field("float", default=0.1, check=positive, doc="adaptation gain, Gamma = g I"),
    "lam": Field("float", default=20.0, check=positive, doc="Lambda, 1/s"),
    "gamma": Field("float", default=150.0, check=positive, doc="lead-filter gain, 1/s"),
    "beta": Field("float", default=150.0, check=positive, doc="filter pole offset, 1/s"),
    "k_f": Field("vector", length=3, default=[3.5, 2.8, 1.0], check=positive,
                 doc="K_f diagonal (kg, kg, kg m^2); K_D = gamma K_f"),
    "k_p": Field("vector", length=3, check=positive,
                 doc="K_p diagonal (default K_f lam beta)"),
    "noise_std": Field("vector", length=3, default=[0.0, 0.0, 0.0], check=nonnegative,
                       doc="pose noise of the *_noisy cases (m, m, rad)"),
    "noise_seed": Field("int", default=3, check=nonnegative),
    "cases": Field("list_str", default=list(CASES[:3]), check=_cases),
}
register_table("s3", Field("table", default={}, table=S3))


class S3Actuation:
    """Sampled controller + measurement + torque mapping, as the ``torque`` of an
    :class:`AssemblySystem` with assembly coordinates q = (q_1, q_2, X_beam) (9,).

    ``latch(t, q, v)`` samples at t_k = k dt from the integer counter of a
    :class:`~flexdyn.control.sampled.SampleClock` (zero-order hold in between) and
    ``__call__(t, q, v)`` returns the held torques (9,) (zeros on the beam). ``velocity``:
    "none" (a :class:`PositionMeasurement` is built), "true" (the plant's velocities) or
    "difference" (backward differences of the measured poses).
    """

    def __init__(self, model: osm.ObjectSpaceModel, controller: Any, dt: float,
                 noise_std: Any = (0.0, 0.0, 0.0), seed: int = 3, velocity: str = "none"
                 ) -> None:
        self.model = model
        self.data = model.create_data()
        self.controller = controller
        self.dt = float(dt)
        self.noise_std = np.asarray(noise_std, dtype=float).reshape(3)
        self.rng = np.random.default_rng(seed)
        if velocity not in ("none", "true", "difference"):
            raise ScenarioError(f"velocity: expected none, true or difference, got {velocity!r}",
                                expected=("none", "true", "difference"), got=velocity)
        if velocity == "none" and controller.uses_velocity:
            raise ScenarioError("velocity: a velocity-feedback controller needs 'true' or "
                                "'difference'", expected="true|difference", got=velocity)
        self.velocity = velocity
        self.tau = np.zeros(9)
        self.U = np.zeros(3)
        self.clock = SampleClock(self.dt)
        self.X_prev: np.ndarray | None = None

    @property
    def n_samples(self) -> int:
        """Samples taken so far."""
        return self.clock.taken

    def latch(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        if not self.clock.due(t):
            return
        t = self.clock.take(t)  # the sample instant t_k = k dt
        X = q[6:9] + (self.rng.normal(size=3) * self.noise_std if self.noise_std.any()
                      else 0.0)
        m, d = self.model, self.data
        qm = osm.joint_configuration(m, d, X)
        if self.velocity == "none":
            meas = ad.PositionMeasurement(X=X, q=qm)
            Xd_map = self.controller.trajectory(t)[1]
        else:
            if self.velocity == "true":
                Xd = v[6:9].copy()
            else:
                Xd = (np.zeros(3) if self.X_prev is None else (X - self.X_prev) / self.dt)
            qd = osm.joint_velocity(m, d, qm, X, Xd)
            meas = ad.StateMeasurement(X=X, q=qm, Xd=Xd, qd=qd)
            Xd_map = Xd
        self.X_prev = X
        self.U = self.controller(t, meas)
        qd_map = osm.joint_velocity(m, d, qm, X, Xd_map)
        self.tau[0:6] = osm.distribute(m, d, qm, qd_map, self.U)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if q.size == self.tau.size:
            return self.tau
        out = np.zeros(q.size)  # a plant with more coordinates (flexible beam): arms first
        out[:6] = self.tau[:6]
        return out


class S3System(AssemblySystem):
    """The rigid-beam assembly under :class:`S3Actuation`; records, besides the assembly
    channels, X (true beam pose), X_des, U (held object force), theta_hat (20,)."""

    def __init__(self, asm: Assembly, actuation: S3Actuation, trajectory: Any) -> None:
        super().__init__(asm, torque=actuation)
        self.actuation = actuation
        self.trajectory = trajectory
        self.units.update({"X": "m, m, rad", "X_des": "m, m, rad", "U": "N, N, N m",
                           "theta_hat": "SI (see regressor names)"})

    def outputs(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]:
        out = super().outputs(t, x)
        out["X"] = x[6:9].copy()
        out["X_des"] = self.trajectory(t)[0]
        out["U"] = self.actuation.U.copy()
        out["theta_hat"] = self.actuation.controller.theta_hat.copy()
        return out


def rigid_assembly(model: osm.ObjectSpaceModel) -> Assembly:
    """The cooperative system as a closed chain: arm 1 and arm 2 (their ``ee`` frames) welded
    to a rigid beam of the model's mass and inertia at the model's grasps."""
    a1, a2 = model.arms
    g = model.arms[0].gravity
    beam = RigidBody2D("beam", model.mass, model.inertia, gravity=(float(g[0]), float(g[1])))
    (p1, p2) = model.grasps
    return Assembly([ArmBody(a1), ArmBody(a2), beam],
                    [Attachment("left", "weld", a1.name, a1.ee_frame, "beam",
                                (p1.offset[0], p1.offset[1], p1.angle)),
                     Attachment("right", "weld", a2.name, a2.ee_frame, "beam",
                                (p2.offset[0], p2.offset[1], p2.angle))])


def flexible_assembly(model: osm.ObjectSpaceModel, beam: dict[str, Any]) -> Assembly:
    """The same two arms welded to the flexible beam ``beam`` (a resolved ``[[beams]]`` entry:
    length, E, rho, section, modes, elements) at the model's grasps (the beam's end points,
    chord frame at mid-span: its pose is the object pose X)."""
    from flexdyn.assembly.planar import FlexBody
    from flexdyn.beam.section import BeamProperties, Material, Section
    from flexdyn.runners.assembly import held_beam

    a1, a2 = model.arms
    g = model.arms[0].gravity
    props = BeamProperties.from_material(beam["length"], Material(
        E=beam["E"], rho=beam["rho"]), Section.parse(beam["section"]))
    fb = held_beam(props, beam, (float(g[0]), float(g[1])))
    (p1, p2) = model.grasps
    return Assembly([ArmBody(a1), ArmBody(a2), FlexBody("beam", fb)],
                    [Attachment("left", "weld", a1.name, a1.ee_frame, "beam", "left",
                                p1.angle),
                     Attachment("right", "weld", a2.name, a2.ee_frame, "beam", "right",
                                p2.angle)])


def make_controller(law: str, reg: rg.ObjectRegressor, trajectory: Any, gains: ad.Gains,
                    theta0: np.ndarray, Gamma: float, dt: float) -> Any:
    """``law``: "position_only" | "slotine_li" | "ctc"."""
    if law == "position_only":
        return ad.PositionOnlyAdaptive(reg, trajectory, gains, theta0, Gamma, dt)
    if law == "slotine_li":
        return ad.SlotineLiAdaptive(reg, trajectory, gains, theta0, Gamma, dt)
    if law == "ctc":
        return ad.ComputedTorque(reg, trajectory, gains, theta0, dt)
    raise ScenarioError(f"law: expected position_only, slotine_li or ctc, got {law!r}",
                        expected=("position_only", "slotine_li", "ctc"), got=law)


def build_s3(scenario: Scenario) -> tuple[osm.ObjectSpaceModel, rg.ObjectRegressor,
                                          dict[str, Any]]:
    """Model, regressor and the resolved [s3] settings of an ``s3-study`` scenario (two planar
    3R ``[[robots]]``, the rigid beam ``[object]`` (mass, length, optional inertia: default
    m L^2 / 12), optional ``[s3]``; the flexible case's beam is the first ``[[beams]]`` entry,
    carried in the returned settings as ``flexible_beam``)."""
    d = scenario.data
    file = str(scenario.path)
    if len(d["robots"]) != 2:
        raise ScenarioError(f"{file}: robots: expected exactly two robots for kind 's3-study', "
                            f"got {len(d['robots'])}", file=file, key="robots", expected=2,
                            got=len(d["robots"]))
    arms = [load_robot(scenario, i) for i in range(len(d["robots"]))]
    if "object" not in d:
        raise ScenarioError(f"{file}: object: expected the carried beam's [object] table (mass, "
                            "length), got none", file=file, key="object",
                            expected="[object]", got=None)
    ob = d["object"]
    L, mass = ob["length"], ob["mass"]
    inertia = ob.get("inertia", mass * L * L / 12.0)
    try:
        model = osm.ObjectSpaceModel(arms, ((-0.5 * L, 0.0, 0.0), (0.5 * L, 0.0, math.pi)),
                                     mass, inertia)
        reg = rg.ObjectRegressor(model)
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, "robots") from exc
    cfg = dict(d["s3"])
    cfg["flexible_beam"] = d["beams"][0] if d.get("beams") else None
    if "adaptive_position_only_flexible" in cfg["cases"] and cfg["flexible_beam"] is None:
        raise ScenarioError(f"{file}: beams: expected a [[beams]] entry for the case "
                            "adaptive_position_only_flexible, got none", file=file,
                            key="beams", expected="[[beams]]", got=None)
    return model, reg, cfg


def case_metrics(res: SimulationResult, reg: rg.ObjectRegressor, velocity_used: bool,
                 noise_std: Any) -> dict[str, Any]:
    """The study metrics of one case from its recorded channels (module docstring)."""
    X, Xr, th = res["X"], res["X_des"], res["theta_hat"]
    e = Xr - X
    e[:, 2] = np.remainder(e[:, 2] + math.pi, 2.0 * math.pi) - math.pi
    return {
        "rmse_x_m": float(np.sqrt(np.mean(e[:, 0] ** 2))),
        "rmse_y_m": float(np.sqrt(np.mean(e[:, 1] ** 2))),
        "rmse_theta_rad": float(np.sqrt(np.mean(e[:, 2] ** 2))),
        "rmse_position_m": float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2))),
        "final_position_error_m": float(np.hypot(e[-1, 0], e[-1, 1])),
        "final_orientation_error_rad": float(abs(e[-1, 2])),
        "param_error_initial_rel": float(rg.param_error_rel(reg, th[0])),
        "param_error_final_rel": float(rg.param_error_rel(reg, th[-1])),
        "max_param_estimate": float(np.max(np.abs(th))),
        "velocity_used": bool(velocity_used),
        "noise_std_x_m": float(noise_std[0]),
        "noise_std_y_m": float(noise_std[1]),
        "noise_std_theta_rad": float(noise_std[2]),
        "max_joint_torque_nm": float(np.max(np.abs(res["tau"][:, 0:6]))),
    }


def run_case(model: osm.ObjectSpaceModel, reg: rg.ObjectRegressor, cfg: dict[str, Any],
             case: str, settings: IntegratorSettings, progress: bool | None = None
             ) -> SimulationResult:
    """Simulate one case of the study (names in :data:`CASES`) with the [s3] settings ``cfg``."""
    traj = ad.CircleTrajectory(cfg["radius"], tuple(cfg["center"]), cfg["omega"],
                               cfg["theta0"])
    gains = ad.lead_filter_gains(lam=cfg["lam"], gamma=cfg["gamma"], beta=cfg["beta"],
                                 k_f=cfg["k_f"], k_p=cfg.get("k_p"))
    law = _LAW[case]
    noisy = case.endswith("_noisy")
    ctrl = make_controller(law, reg, traj, gains, s3_initial_estimate(reg), cfg["Gamma"],
                           cfg["control_dt"])
    velocity = "none" if law == "position_only" else ("difference" if noisy else "true")
    noise = cfg["noise_std"] if noisy else [0.0, 0.0, 0.0]
    act = S3Actuation(model, ctrl, cfg["control_dt"], noise, cfg["noise_seed"], velocity)
    flexible = case.endswith("_flexible")
    asm = flexible_assembly(model, cfg["flexible_beam"]) if flexible else rigid_assembly(model)
    system = S3System(asm, act, traj)
    X0 = traj(0.0)[0] + np.asarray(cfg["initial_offset"], dtype=float)
    q0 = osm.joint_configuration(model, model.create_data(), X0)
    qa = np.concatenate([q0, X0, np.zeros(asm.nv - 9)])
    x0 = np.concatenate([qa, np.zeros(asm.nv), [0.0, 0.0]])
    if flexible and settings.dt > FLEX_DT:
        settings = dataclasses.replace(settings, dt=FLEX_DT)
    try:
        res = simulate_system(system, x0, settings, progress)
    except SimulationDivergedError as exc:
        # a baseline that diverges is a result of the study (e.g. velocity feedback from
        # backward differences of noisy positions): keep the partial run and say when
        res = exc.result
        res.metrics["diverged_at_s"] = float(res.t[-1])
    res.metrics.update(case_metrics(res, reg, ctrl.uses_velocity, noise))
    res.metrics.setdefault("diverged_at_s", None)
    return res


def run_s3(scenario: Scenario, progress: bool | None = None) -> dict[str, SimulationResult]:
    model, reg, cfg = build_s3(scenario)
    settings = settings_from(scenario.data["simulation"])
    check_control_period(scenario, "s3", cfg["control_dt"], settings)
    out = run_cases(cfg["cases"],
                    lambda case: run_case(model, reg, cfg, case, settings, progress))
    for case, r in out.items():
        clean = case.removesuffix("_noisy")
        if case.endswith("_noisy") and clean in out:
            r.metrics["rmse_position_increase_m"] = (r.metrics["rmse_position_m"]
                                                     - out[clean].metrics["rmse_position_m"])
    return out


def plot_s3(out_dir: Path, scenario: Scenario, results: dict[str, SimulationResult]
            ) -> list[Path]:
    """s3_tracking.png (errors ex, ey, etheta vs time per case, log scale) and s3_params.png
    (relative parameter error vs time). Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexdyn.scenario.plots import save_figure

    reg = None
    files = []
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for k, (case, r) in enumerate(results.items()):
        e = np.abs(r["X_des"] - r["X"])
        for j, lab in enumerate(("|e_x| [m]", "|e_y| [m]", "|e_theta| [rad]")):
            axes[j].semilogy(r.t, np.maximum(e[:, j], 1e-12), color=f"C{k}", lw=0.9,
                             label=case)
            axes[j].set_ylabel(lab)
            axes[j].grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{scenario.name}: object tracking errors", fontsize=10)
    save_figure(fig, Path(out_dir) / "s3_tracking.png", files)
    model, reg, _ = build_s3(scenario)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for k, (case, r) in enumerate(results.items()):
        err = [rg.param_error_rel(reg, th) for th in r["theta_hat"]]
        ax.plot(r.t, err, color=f"C{k}", label=case)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|theta_hat - theta| / |theta|")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    save_figure(fig, Path(out_dir) / "s3_params.png", files)
    return files


register_runner("s3-study", run_s3, plotter=plot_s3)
