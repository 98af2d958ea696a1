"""Study S4 (kind ``"s4-study"``): the two-link flexible arm of ``urdf/two_link_flexible.urdf``
studied as the S4 thesis lists (SEEDS.md S4; the thesis's parameter tables are not in the
seed, so the project's documented arm stands in for its rig).

Cases are named ``GROUP/VARIANT`` and run by group (``s4.groups``) or one by one
(``s4.cases``; ``flexdyn run s4 --group NAME`` / ``--case NAME`` select them).

Group ``frequency_map`` (:mod:`flexdyn.studies.s4.frequency_map`), gravity off, theta1 = 0,
theta2 on [0, 360) deg every ``s4.theta2_step_deg``; assumed modes (``s4.amm_modes`` per link,
clamped-free bases carrying what each link holds) against FEM (``s4.fem_elements`` elements per
link, the same number of modes):

* ``frequency_map/locked``: both links flexible, joints locked (actuated coordinates held);
* ``frequency_map/free``: both links flexible, joints free (zero joint torque, rigid-body roots
  dropped);
* ``frequency_map/flexible_rigid``: link 1 flexible, link 2 rigid, joints locked (link 1 is then
  a clamped-free beam carrying link 2, hub 2 and the payload as a tip body whose static moment
  changes with theta2);
* ``frequency_map/payload``: link 2 clamped at joint 2 (link 1 rigid, joints locked) carrying
  each payload mass of ``s4.payloads`` [kg] at the URDF payload's radius of gyration.

Time series (one row per configuration or payload; ``t`` is theta2 [rad], or the payload mass
[kg] for ``payload``): ``f1_hz`` .. ``f4_hz`` (assumed modes; ``payload``: ``f1_hz``,
``f2_hz``) and ``f1_fem_hz`` .. (FEM). Metrics: ``amm_fem_max_rel`` (max |f_amm / f_fem - 1|),
``f1_min_hz``, ``f1_max_hz``, ``configurations``, ``wall_time_s``. Tables
``frequency_map_<variant>.csv`` and a plot ``frequency_map.png``.

Group ``amm_vs_fem``: the torque-driven manoeuvre ``s4.manoeuvre`` (default the shipped
``two-link-bang-bang``: bang-bang joint torques, horizontal plane, 1 % modal damping, RK4 at
0.5 ms) with both links flexible and ``s4.amm_modes`` modes per link, from assumed modes
(``amm_vs_fem/amm``) and from FEM with 2, 4, 8, 16, 32 elements per link (``amm_vs_fem/femN``),
each through the general ``flexarm`` kind. Metrics beside the flexarm ones:
``tip_deflection_max_m`` (both links' tips, root frames), ``tip_diff_rms_m`` and
``tip_diff_max_m`` against the finest mesh run, ``amm_fem_tip_diff_rel`` (FEM cases: max |w_fem
- w_amm| / max |w_amm|), ``retained_modes_per_link``; ``wall_time_s`` and ``realtime_factor``
per case give the run times.

Group ``combinations``: the manoeuvre with the links rigid-flexible, flexible-flexible and
flexible-rigid (``s4.amm_modes`` assumed modes per flexible link), in the horizontal plane and
(``*_gravity``) in a vertical plane starting from the static sag at the manoeuvre's theta0 with
the holding torques added. In a vertical plane the project's arm (a horizontal-plane design)
sags beyond the small-deflection range (link 1: |w|/L = 0.17 static, 0.20 during the
manoeuvre, against the validity bound 0.05), so those cases stiffen every link by
``s4.gravity_ei_scale`` (default 10: |w|/L = 0.017 static, 0.020 moving) and step at
``s4.gravity_dt`` (the stiffened modes need RK4 below 0.32 ms). Metrics beside the flexarm
ones: ``tip_deflection_max_m`` and ``tip_position_error_max_m`` (max distance between the
deformed arm's tip and the rigid chain's tip at the same joint angles: the positional accuracy
lost to deflection).

``static_sag``: the scenario ``s4.sag`` (default ``two-link-sag``: link 2 flexible, horizontal,
with the payload), ``static_sag_m`` its tip deflection (positive down). ``greenhill_standing``
and ``greenhill_hanging``: link 1 alone (no hub, no tip body), clamped, vertical, its EI scaled
so that q L^3 / EI = ``s4.self_weight_parameter``
(:func:`~flexdyn.studies.s4.frequency_map.self_weight_frequency`): ``f1_hz`` with gravity,
``f1_no_gravity_hz``, ``frequency_ratio``.

``<combination>_alternate`` (the six manoeuvre cases above): the same case run with the full
and with the alternate model without inertial rigid-flexible coupling
(:mod:`flexdyn.studies.s4.alternate`); metrics ``coupling_effect_m`` (max tip distance between
the two runs), ``coupling_effect_rms_m``, ``accuracy_change_m``.

Group ``damping`` (:mod:`flexdyn.studies.s4.damping`): link 2 clamped at joint 2 with the
payload as its tip body (joints locked, link 1 rigid, gravity off), PZT-5H patches and a free
viscoelastic layer; variants ``open_loop``, ``free_layer_full``, ``free_layer_partial``,
``dvf_collocated``, ``dvf_noncollocated``, ``voltage_pd``, ``hybrid``, ``torsion_dvf``.

Group ``spatial`` (:mod:`flexdyn.studies.s4.spatial`): the arm as a space frame of bare strips
(no hubs or payload), clamped at joint 1, joint 2 locked, ``s4.frame_elements`` elements per
link; ``spatial/straight`` at theta2 = 0 and ``spatial/map`` over the theta2 grid. Time series
``f1_hz`` .. ``f6_hz`` (the six lowest) and the lowest mode of each kind, ``f_in_plane_hz``,
``f_out_of_plane_hz``, ``f_torsion_hz`` (NaN when none of the twelve lowest is of that kind);
metrics ``f_<kind>_min_hz``.

Group ``control`` (:mod:`flexdyn.studies.s4.tracking`, laws from
:mod:`flexdyn.control.inverse_dynamics` designed on the arm's rigid model, Pinocchio): computed
torque with the thesis's four critically damped gain sets (``s4.gain_sets``) along a quintic
move from ``s4.q_start`` to ``s4.q_goal`` in ``s4.move_time``, the plant started
``s4.initial_error`` off, on the rigid model with the law at every RK4 stage (``ct_gainsK``)
and on the flexible arm (``ct_gainsK_flexible``: the law sampled at 1 kHz and held, RK4 at
0.5 ms; ``ct_gains1_flexible_continuous``: at every stage, RK4 at ``s4.continuous_dt``);
decentralised PD on the flexible arm (``pd_flexible``); a circle of the tip (``circle``,
``circle_flexible``); in a vertical plane with a design model ``s4.payload_error`` off the
payload, holding ``s4.q_goal``: computed torque (``mismatch_ct``), with integral action sampled
at 1 kHz (``mismatch_pid``, ``s4.ki``) and the robust law (``mismatch_robust``, ``s4.robust_rho``,
``s4.robust_eps``). The thesis's "coupled-error dynamics" law is not in the seed and is not
built. Metrics: ``joint_error_max_rad``, ``joint_error_rms_rad``, ``joint_error_final_rad``,
``track_settle_time_s``, ``joint_torque_peak_nm``, ``stable``; flexible plants
``tip_deflection_max_m``, ``tip_settle_time_s``, ``sampled_loop_spectral_radius`` (1 kHz) and
``..._10khz``, ``continuous_max_real_part``, ``fastest_pole_1_per_s`` (the loop linearised at
the start); circles ``path_error_rms_m``, ``path_error_max_m``; ``robust_z_final``. A
diverging flexible run is kept as a result (status ``diverged``, ``diverged_at_s``): every law
designed on the rigid model is stable on the flexible arm in continuous time but its sampled
loop is not, because the derivative loop closes through a real pole near -3.1e4 1/s (the
small rotary inertia at link 1's tip that the elbow torque acts on) and a hold needs
|lambda| T < 2.

Groups ``frozen_vs_varying`` (:mod:`flexdyn.studies.s4.frozen`: one prescribed manoeuvre
through the full and the frozen-configuration model, ``full`` and ``frozen``) and
``trajectories`` (:mod:`flexdyn.studies.s4.trajectories`: joint torques of cubic and quintic
moves, 1 to 3 modes per link, and a single hub-driven link against its modal closed form),
both on :mod:`flexdyn.studies.s4.prescribed` (joints prescribed, gravity off); variants and
metrics in those modules' docstrings.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.errors import FlexdynError, ScenarioError, SimulationDivergedError
from flexdyn.flexarm import FlexArm, read_skeleton
from flexdyn.scenario.loader import Scenario, load_scenario
from flexdyn.scenario.runner import register_runner, rewrap_error, run_cases, run_scenario
from flexdyn.scenario.schema import Field, positive, register_table
from flexdyn.sim.result import SimulationResult
from flexdyn.studies.s4 import alternate, damping, frozen, tracking
from flexdyn.studies.s4 import trajectories as trajectory_cases
from flexdyn.studies.s4.frequency_map import frequency_map, payload_table, self_weight_frequency
from flexdyn.studies.s4.spatial import classify_modes, two_link_frame

__all__ = ["CASES", "GROUPS", "rigid_tip", "run_s4", "selected_cases"]

GROUPS: dict[str, tuple[str, ...]] = {
    "frequency_map": ("locked", "free", "flexible_rigid", "payload"),
    "amm_vs_fem": ("amm", "fem2", "fem4", "fem8", "fem16", "fem32"),
    "combinations": ("rigid_flexible", "flexible_flexible", "flexible_rigid",
                     "rigid_flexible_gravity", "flexible_flexible_gravity",
                     "flexible_rigid_gravity", "static_sag", "greenhill_standing",
                     "greenhill_hanging", "rigid_flexible_alternate",
                     "flexible_flexible_alternate", "flexible_rigid_alternate",
                     "rigid_flexible_gravity_alternate", "flexible_flexible_gravity_alternate",
                     "flexible_rigid_gravity_alternate"),
    "spatial": ("straight", "map"),
    "control": ("ct_gains1", "ct_gains2", "ct_gains3", "ct_gains4", "ct_gains1_flexible",
                "ct_gains2_flexible", "ct_gains3_flexible", "ct_gains4_flexible",
                "ct_gains1_flexible_continuous", "circle",
                "circle_flexible", "pd_flexible", "mismatch_ct", "mismatch_pid",
                "mismatch_robust"),
    "frozen_vs_varying": frozen.VARIANTS,
    "trajectories": trajectory_cases.VARIANTS,
    "damping": damping.VARIANTS,
}
"""The groups and their variants; a case is ``GROUP/VARIANT``."""

CASES: tuple[str, ...] = tuple(f"{g}/{v}" for g, vs in GROUPS.items() for v in vs)


def _groups(v: Any) -> str | None:
    bad = [g for g in v if g not in GROUPS]
    return f"groups among {', '.join(GROUPS)}" if bad or not v else None


def _cases(v: Any) -> str | None:
    bad = [c for c in v if c not in CASES]
    return f"cases among {', '.join(CASES)}" if bad else None


def _whole_degrees(v: Any) -> str | None:
    return None if v > 0 and abs(360.0 / v - round(360.0 / v)) < 1e-9 else \
        "a step > 0 that divides 360 deg"


S4 = {
    "urdf": Field("str", default="two_link_flexible", doc="the arm (a URDF name or path)"),
    "groups": Field("list_str", default=list(GROUPS), check=_groups,
                    doc="groups to run (every case of each)"),
    "cases": Field("list_str", default=[], check=_cases,
                   doc="cases to run (GROUP/VARIANT); when given, instead of groups"),
    "amm_modes": Field("int", default=4, check=positive, doc="assumed modes per link"),
    "fem_elements": Field("int", default=16, check=positive, doc="FEM elements per link"),
    "theta2_step_deg": Field("float", default=15.0, check=_whole_degrees,
                             doc="step of the theta2 grid on [0, 360) deg"),
    "frequencies": Field("int", default=4, check=positive, doc="frequencies per configuration"),
    "payloads": Field("vector", default=[0.05, 0.1, 0.2, 0.5, 1.0], check=positive,
                      doc="payload masses of the payload table, kg"),
    "manoeuvre": Field("str", default="two-link-bang-bang",
                       doc="the torque-driven manoeuvre (a flexarm scenario name or path)"),
    "sag": Field("str", default="two-link-sag",
                 doc="the static sag case (a flexarm scenario with analysis 'static')"),
    "self_weight_parameter": Field("float", default=2.0, check=positive,
                                   doc="|q L^3 / EI| of the Greenhill cases"),
    "gravity_ei_scale": Field("float", default=10.0, check=positive,
                              doc="EI factor of the vertical-plane combinations"),
    "gravity_dt": Field("float", default=2.5e-4, check=positive,
                        doc="RK4 step of the vertical-plane combinations, s"),
    "frame_elements": Field("int", default=8, check=positive,
                            doc="space-frame elements per link (group spatial)"),
    "gain_sets": Field("tables", default=[], table={
        "kp": Field("vector", length=2, required=True, check=positive, doc="1/s^2"),
        "kv": Field("vector", length=2, required=True, check=positive, doc="1/s"),
    }, doc="computed-torque gain sets (group control)"),
    "ki": Field("vector", length=2, default=[256.0, 75.0], check=positive,
                doc="integral gains of mismatch_pid, 1/s^3"),
    "q_start": Field("vector", length=2, default=[0.0, 0.0], doc="rad"),
    "q_goal": Field("vector", length=2, default=[1.5707963267948966, 1.0471975511965976],
                    doc="rad"),
    "move_time": Field("float", default=2.0, check=positive, doc="quintic move, s"),
    "initial_error": Field("vector", length=2, default=[0.05, -0.05], doc="rad"),
    "control_duration": Field("float", default=3.0, check=positive, doc="s"),
    "pid_duration": Field("float", default=6.0, check=positive,
                          doc="mismatch_pid: the integral needs longer, s"),
    "continuous_dt": Field("float", default=5e-5, check=positive,
                           doc="RK4 step of the *_continuous case (law at every stage), s"),
    "continuous_duration": Field("float", default=1.0, check=positive,
                                 doc="*_continuous: simulated span (20 000 steps per s), s"),
    "mismatch_duration": Field("float", default=4.0, check=positive,
                               doc="mismatch_ct, mismatch_robust: until at rest, s"),
    "circle_center": Field("vector", length=2, default=[0.55, 0.3], doc="m"),
    "circle_radius": Field("float", default=0.15, check=positive, doc="m"),
    "circle_period": Field("float", default=4.0, check=positive, doc="s"),
    "payload_error": Field("float", default=-0.02,
                           doc="payload mass of the design model minus the plant's, kg"),
    "robust_rho": Field("float", default=10.0, check=positive, doc="rad/s^2"),
    "robust_eps": Field("float", default=1e-3, check=positive, doc="boundary layer"),
    "prescribed_modes": Field("int", default=2, check=positive,
                              doc="frozen_vs_varying: assumed modes per link"),
    "prescribed_dt": Field("float", default=2e-3, check=positive,
                           doc="largest RK4 step of the prescribed-motion cases, s"),
    "fit_periods": Field("float", default=12.0, check=frozen.at_least_ten,
                         doc="hold after a prescribed move, periods of the first locked mode"),
    "frozen_theta_start": Field("vector", length=2, default=[0.0, 0.0], doc="rad"),
    "frozen_theta_goal": Field("vector", length=2, default=[0.0, 1.2], doc="rad"),
    "frozen_move_time": Field("float", default=1.5, check=positive, doc="quintic, s"),
    "trajectory_start": Field("vector", length=2, default=[0.0, 0.0], doc="rad"),
    "trajectory_goal": Field("vector", length=2,
                             default=[0.5235987755982988, 0.3490658503988659], doc="rad"),
    "trajectory_short_time": Field("float", default=2.0, check=positive, doc="s"),
    "trajectory_long_time": Field("float", default=8.0, check=positive, doc="s"),
    "single_link_urdf": Field("str", default="one_link_flexible",
                              doc="trajectories/single_*: a one-link URDF with beam data"),
    "single_link_modes": Field("int", default=3, check=positive, doc="assumed modes"),
    "single_link_move": Field("float", default=0.05, doc="hub rotation, rad"),
    "single_link_move_time": Field("float", default=0.1, check=positive, doc="s"),
    "single_link_long_time": Field("float", default=10.0, check=positive,
                                   doc="trajectories/single_quintic_long, s"),
    # group damping (flexdyn.studies.s4.damping): link 2 clamped at joint 2 with its payload
    "damping_pair": Field("vector", length=2, default=[0.01, 0.06],
                          doc="collocated PZT pair on link 2, from joint 2, m"),
    "damping_sensor": Field("vector", length=2, default=[0.25, 0.30],
                            doc="non-collocated sensor patch on link 2, m"),
    "damping_patch_thickness": Field("float", default=0.5e-3, check=positive,
                                     doc="PZT-5H plate thickness, m"),
    "damping_voltage_limit": Field("float", default=200.0, check=positive,
                                   doc="actuator voltage limit, V"),
    "damping_layer_span": Field("vector", length=2, default=[0.08, 0.4],
                                doc="partial free layer on link 2, m"),
    "damping_layer_thickness": Field("float", default=3e-3, check=positive, doc="m"),
    "damping_layer_modulus": Field("float", default=2.0e9, check=positive,
                                   doc="free layer storage modulus E', Pa"),
    "damping_layer_loss": Field("float", default=0.3, check=positive,
                                doc="free layer loss factor at the fit frequency"),
    "damping_layer_density": Field("float", default=1100.0, check=positive, doc="kg/m^3"),
    "damping_modes": Field("int", default=4, check=positive, doc="bending modes kept"),
    "damping_elements": Field("int", default=32, check=positive,
                              doc="FEM elements (plus nodes at patch and layer edges)"),
    "damping_zeta_s": Field("float", default=0.005, check=positive,
                            doc="structural damping ratio of every mode"),
    "damping_added_zeta": Field("float", default=0.02, check=positive,
                                doc="DVF design: first-order damping added to mode 1"),
    "damping_noncollocated_fraction": Field("float", default=0.5, check=positive,
                                            doc="non-collocated DVF gain / critical gain"),
    "damping_pd_kp": Field("float", default=1.0, check=positive,
                           doc="voltage_pd: proportional gain on the sensor voltage, V/V"),
    "damping_tip_deflection": Field("float", default=5e-3, check=positive,
                                    doc="static tip deflection released at t = 0, m"),
    "damping_dt": Field("float", default=1e-4, check=positive,
                        doc="control period = exact step of the sampled loop, s"),
    "damping_output_dt": Field("float", default=1e-3, check=positive, doc="s"),
    "damping_duration": Field("float", default=25.0, check=positive, doc="s"),
    "damping_twist_d36_over_d31": Field("float", default=2.0,
                                        doc="torsion_dvf: the twist plates' d36 / d31"),
    "damping_tip_twist": Field("float", default=1e-3, check=positive,
                               doc="torsion_dvf: initial tip twist (torsion mode 1), rad"),
    "damping_torsion_duration": Field("float", default=0.5, check=positive,
                                      doc="torsion_dvf: simulated span, s"),
}
register_table("s4", Field("table", default={}, table=S4))


def selected_cases(scenario: Scenario) -> list[str]:
    """The cases to run, in :data:`CASES` order: ``s4.cases`` when given, else every case of
    ``s4.groups``."""
    cfg = scenario.data["s4"]
    if cfg["cases"]:
        return [c for c in CASES if c in cfg["cases"]]
    return [c for c in CASES if c.split("/")[0] in cfg["groups"]]


def _map_result(th: np.ndarray, fa: np.ndarray, ff: np.ndarray, t_unit: str
                ) -> SimulationResult:
    ch: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for k in range(fa.shape[1]):
        ch[f"f{k + 1}_hz"], ch[f"f{k + 1}_fem_hz"] = fa[:, k], ff[:, k]
        units[f"f{k + 1}_hz"] = units[f"f{k + 1}_fem_hz"] = "Hz"
    res = SimulationResult(t=np.asarray(th, float), channels=ch, units=units)
    res.metrics["amm_fem_max_rel"] = float(np.max(np.abs(fa / ff - 1.0)))
    res.metrics["f1_min_hz"] = float(np.min(fa[:, 0]))
    res.metrics["f1_max_hz"] = float(np.max(fa[:, 0]))
    res.metrics["configurations"] = int(len(th))
    res.metrics["time_unit"] = t_unit
    return res


def _frequency_case(scenario: Scenario, variant: str) -> SimulationResult:
    cfg = scenario.data["s4"]
    try:
        sk = read_skeleton(cfg["urdf"])
    except Exception as exc:  # noqa: BLE001 - any load failure, named with the key
        raise ScenarioError(f"{scenario.path}: s4.urdf: expected a planar two-link URDF with "
                            f"beam data, got {cfg['urdf']!r} ({exc})", file=str(scenario.path),
                            key="s4.urdf", expected="a URDF", got=cfg["urdf"]) from exc
    n, modes, ne = cfg["frequencies"], cfg["amm_modes"], cfg["fem_elements"]
    t0 = time.perf_counter()
    if variant == "payload":
        masses = np.asarray(cfg["payloads"], float)
        fa = payload_table(sk, masses, n_modes=modes, n=2)
        ff = payload_table(sk, masses, n_modes=modes, n=2, method="fem", n_elements=ne)
        res = _map_result(masses, fa, ff, "kg")
    else:
        flexible = [0] if variant == "flexible_rigid" else [0, 1]
        joints = "free" if variant == "free" else "locked"
        kw = {"n_modes": modes, "gravity": None}
        amm = FlexArm(sk, flexible, method="amm", **kw)
        fem = FlexArm(sk, flexible, method="fem", n_elements=ne, **kw)
        step = math.radians(cfg["theta2_step_deg"])
        th = np.arange(int(round(2 * math.pi / step))) * step
        m = frequency_map(amm, fem, th, joints=joints, n=n)
        res = _map_result(m.theta2, m.f_amm_hz, m.f_fem_hz, "rad")
    res.metrics["wall_time_s"] = time.perf_counter() - t0
    return res


def _manoeuvre(scenario: Scenario, key: str = "manoeuvre", analysis: str = "dynamic"
               ) -> Scenario:
    """The flexarm scenario named by ``s4.<key>``, checked to be of ``analysis``."""
    cfg = scenario.data["s4"]
    try:
        base = load_scenario(cfg[key])
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, f"s4.{key}") from exc
    kind = base.data["scenario"]["kind"]
    if kind != "flexarm" or base.data["flexarm"]["analysis"] != analysis:
        raise ScenarioError(f"{scenario.path}: s4.{key}: expected a flexarm scenario with "
                            f"analysis {analysis!r}, got {cfg[key]!r} (kind {kind!r})",
                            file=str(scenario.path), key=f"s4.{key}",
                            expected=f"a flexarm scenario, analysis {analysis!r}", got=cfg[key])
    return base


def rigid_tip(sk: Any, theta: np.ndarray) -> np.ndarray:
    """Tip positions [m] of the undeformed chain at joint angles theta (k, nj): (k, 2)."""
    x0, y0, yaw = sk.base
    phi = yaw + np.cumsum(theta, axis=1)
    L = np.array([lk.length for lk in sk.links])
    return np.column_stack([x0 + np.cos(phi) @ L, y0 + np.sin(phi) @ L])


def _combination_case(scenario: Scenario, variant: str) -> SimulationResult:
    """One case of group ``combinations`` (module docstring)."""
    cfg = scenario.data["s4"]
    if variant.startswith("greenhill_"):
        sk = read_skeleton(cfg["urdf"])
        p = cfg["self_weight_parameter"] * (1.0 if variant.endswith("standing") else -1.0)
        t0 = time.perf_counter()
        f_g, f_0, scale = self_weight_frequency(sk, 0, p, cfg["amm_modes"])
        res = SimulationResult(t=np.zeros(1), channels={}, units={})
        res.metrics.update({"f1_hz": f_g, "f1_no_gravity_hz": f_0, "self_weight_parameter": p,
                            "stiffness_scale": scale, "frequency_ratio": f_g / f_0,
                            "wall_time_s": time.perf_counter() - t0})
        return res
    if variant == "static_sag":
        base = _manoeuvre(scenario, "sag", "static")
        res = run_scenario(base)["main"]
        flex = base.data["flexarm"].get("flexible") or [1]
        res.metrics["static_sag_m"] = float(-res.metrics[f"link{int(flex[-1]) + 1}"
                                                          "_tip_deflection_m"])
        return res
    base = _manoeuvre(scenario)
    full_variant = variant.removesuffix(alternate.SUFFIX)
    name = full_variant.removesuffix("_gravity")
    flexible = {"rigid_flexible": [1], "flexible_flexible": [0, 1], "flexible_rigid": [0]}[name]
    over: dict[str, Any] = {"flexarm.flexible": flexible, "flexarm.modes": cfg["amm_modes"],
                            "flexarm.method": "amm", "flexarm.segments": 1}
    if full_variant.endswith("_gravity"):  # the arm in a vertical plane, from its static sag
        over.update({"world.gravity": [0.0, -9.81, 0.0], "flexarm.initial": "static",
                     "flexarm.ei_scale": cfg["gravity_ei_scale"],
                     "simulation.dt": cfg["gravity_dt"]})
    else:
        over["world.gravity"] = [0.0, 0.0, -9.81]
    res = run_scenario(base.with_overrides(over))["main"]
    sk = read_skeleton(base.data["flexarm"]["urdf"])
    tip = np.column_stack([res.channels["tip_x"], res.channels["tip_y"]])
    err = np.linalg.norm(tip - rigid_tip(sk, res.channels["theta"]), axis=1)
    res.metrics["tip_position_error_max_m"] = float(np.max(err))
    res.metrics["tip_deflection_max_m"] = float(np.max(np.abs(res.channels["tip_deflection"])))
    if variant.endswith(alternate.SUFFIX):
        return alternate.compare(base.with_overrides(over), res, lambda th: rigid_tip(sk, th))
    return res


def _amm_vs_fem_case(scenario: Scenario, variant: str) -> SimulationResult:
    """The manoeuvre with both links flexible, ``s4.amm_modes`` modes per link from assumed
    modes (``amm``) or from FEM with 2 .. 32 elements per link (``femN``)."""
    base = _manoeuvre(scenario)
    modes = scenario.data["s4"]["amm_modes"]
    over: dict[str, Any] = {"flexarm.modes": modes, "flexarm.flexible": [0, 1],
                            "flexarm.segments": 1}
    if variant == "amm":
        over["flexarm.method"] = "amm"
    else:
        ne = int(variant[3:])
        if 2 * ne < modes:  # a clamped-free mesh of ne elements has 2 ne degrees of freedom
            raise ScenarioError(f"{scenario.path}: s4.amm_modes: expected at most {2 * ne} "
                                f"modes for {ne} elements per link, got {modes}",
                                file=str(scenario.path), key="s4.amm_modes",
                                expected=f"<= {2 * ne}", got=modes)
        over.update({"flexarm.method": "fem", "flexarm.elements": ne})
    res = run_scenario(base.with_overrides(over))["main"]
    res.metrics["tip_deflection_max_m"] = float(np.max(np.abs(res.channels["tip_deflection"])))
    res.metrics["retained_modes_per_link"] = int(modes)
    return res


def _compare_meshes(results: dict[str, SimulationResult]) -> None:
    """Tip-deflection differences of the ``amm_vs_fem`` cases: against the finest FEM mesh run
    (``tip_diff_rms_m``, ``tip_diff_max_m``) and, for the FEM cases, against the assumed modes
    as a fraction of the peak (``amm_fem_tip_diff_rel``: max |w_fem - w_amm| / max |w_amm|)."""
    runs = {c.split("/")[1]: r for c, r in results.items() if c.startswith("amm_vs_fem/")}
    fem = sorted((int(v[3:]), v) for v in runs if v.startswith("fem"))
    finest = runs[fem[-1][1]] if fem else None
    amm = runs.get("amm")
    for v, r in runs.items():
        w = r.channels["tip_deflection"]
        if finest is not None and r is not finest:
            d = w - finest.channels["tip_deflection"]
            r.metrics["tip_diff_rms_m"] = float(np.sqrt(np.mean(d * d)))
            r.metrics["tip_diff_max_m"] = float(np.max(np.abs(d)))
            r.metrics["reference_elements"] = fem[-1][0]
        if amm is not None and v != "amm":
            wa = amm.channels["tip_deflection"]
            r.metrics["amm_fem_tip_diff_rel"] = float(np.max(np.abs(w - wa)) / np.max(np.abs(wa)))


def _spatial_case(scenario: Scenario, variant: str) -> SimulationResult:
    """One case of group ``spatial`` (module docstring)."""
    cfg = scenario.data["s4"]
    sk = read_skeleton(cfg["urdf"])
    t0 = time.perf_counter()
    if variant == "straight":
        th = np.zeros(1)
    else:
        step = math.radians(cfg["theta2_step_deg"])
        th = np.arange(int(round(2 * math.pi / step))) * step
    n = 12
    first = {k: np.full(len(th), np.nan) for k in ("in_plane", "out_of_plane", "torsion")}
    F = np.zeros((len(th), n))
    for i, t in enumerate(th):
        fr = two_link_frame(sk, float(t), cfg["frame_elements"])
        w2, V = fr.modes(n)
        F[i] = np.sqrt(w2) / (2 * math.pi)
        for f, label in zip(F[i], classify_modes(fr, V), strict=True):
            if np.isnan(first[label][i]):
                first[label][i] = f
    ch = {f"f{k + 1}_hz": F[:, k] for k in range(6)}
    ch.update({f"f_{k}_hz": v for k, v in first.items()})
    res = SimulationResult(t=th, channels=ch, units=dict.fromkeys(ch, "Hz"))
    for k, v in first.items():
        res.metrics[f"f_{k}_min_hz"] = float(np.nanmin(v)) if np.any(np.isfinite(v)) else None
    res.metrics["configurations"] = int(len(th))
    res.metrics["wall_time_s"] = time.perf_counter() - t0
    return res


def _gain_sets(scenario: Scenario) -> list[tuple[np.ndarray, np.ndarray]]:
    sets = scenario.data["s4"]["gain_sets"]
    if len(sets) != 4:
        raise ScenarioError(f"{scenario.path}: s4.gain_sets: expected 4 gain sets "
                            f"(cases ct_gains1..4), got {len(sets)}", file=str(scenario.path),
                            key="s4.gain_sets", expected=4, got=len(sets))
    return [(np.array(g["kp"], float), np.array(g["kv"], float)) for g in sets]


def _central_jacobian(f: Any, x0: np.ndarray, n: int, h: float = 1e-7) -> np.ndarray:
    """(n, n) Jacobian of ``f`` (the first n entries of its value) with respect to the first n
    entries of x0, by central differences of step h."""
    J = np.empty((n, n))
    for j in range(n):
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (f(xp)[:n] - f(xm)[:n]) / (2 * h)
    return J


def sampled_spectral_radius(cf: Any, law: Any, theta: np.ndarray, period: float, dt: float
                            ) -> float:
    """Spectral radius of the flexible arm's sampled closed loop linearised at rest at joint
    angles theta (gravity off): the one-period map x_k -> x_{k+1} of (nu, nud) under the law
    sampled at t_k and held (RK4 steps of dt inside the period), by central differences of
    size 1e-7 on every state. Above 1: the sampled loop is unstable at that pose.
    """
    n = cf.n_nu
    x0 = np.zeros(2 * n + 2)
    x0[:cf.nj] = theta
    steps = int(round(period / dt))

    def step(x: np.ndarray) -> np.ndarray:
        xx = x.copy()
        tau = np.asarray(law(0.0, xx[:cf.nj].copy(), xx[n:n + cf.nj].copy()), float)
        cf.rk4_step(xx, dt, tau, steps)
        return xx

    Phi = _central_jacobian(step, x0, 2 * n)
    return float(np.max(np.abs(np.linalg.eigvals(Phi))))


def continuous_poles(loop: Any, theta: np.ndarray) -> np.ndarray:
    """Eigenvalues [1/s] of the flexible arm's closed loop with the law evaluated continuously,
    linearised at rest at joint angles theta (gravity off), by central differences (1e-7) of
    ``loop.rhs``."""
    A = _central_jacobian(lambda x: loop.rhs(0.0, x), loop.initial_state(theta), 2 * loop.n)
    return np.linalg.eigvals(A)


def _control_case(scenario: Scenario, variant: str) -> SimulationResult:
    """One case of group ``control`` (module docstring)."""
    from flexdyn.control import inverse_dynamics as invd
    from flexdyn.control.sampled import ZeroOrderHold
    from flexdyn.flexarm.closed_form import ClosedFormArm
    from flexdyn.flexarm.closed_loop import ClosedFormLoop
    from flexdyn.rigid.robots import load_arm
    from flexdyn.sim.arm_system import ArmSystem
    from flexdyn.sim.integrators import IntegratorSettings
    from flexdyn.sim.metrics import rms, settle_time
    from flexdyn.sim.run import simulate_system

    cfg = scenario.data["s4"]
    sk = read_skeleton(cfg["urdf"])
    l1, l2 = (lk.length for lk in sk.links)
    continuous = variant.endswith("_continuous")
    flexible = variant.endswith("_flexible") or continuous
    name = variant.removesuffix("_continuous").removesuffix("_flexible")
    mismatch = name.startswith("mismatch_")
    g = (0.0, -9.81, 0.0) if mismatch else (0.0, 0.0, -9.81)
    plant_rigid = load_arm(cfg["urdf"], gravity=g)
    q0 = np.array(cfg["q_start"], float)
    T = cfg["control_duration"]
    if name.startswith("ct_gains"):
        kp, kv = _gain_sets(scenario)[int(name[-1]) - 1]
        ref = tracking.joint_reference(q0, np.array(cfg["q_goal"]), 0.0, cfg["move_time"])
        law = invd.ComputedTorque(plant_rigid, ref, kp, kv)
        start = q0 + np.array(cfg["initial_error"], float)
    elif name == "pd":  # decentralised PD on the hub angles, no model (collocated)
        kp, kv = _gain_sets(scenario)[0]
        ref = tracking.joint_reference(q0, np.array(cfg["q_goal"]), 0.0, cfg["move_time"])
        law = tracking.DecentralisedPD(plant_rigid, ref, kp, kv, q0)
        start = q0 + np.array(cfg["initial_error"], float)
    elif name == "circle":
        kp, kv = _gain_sets(scenario)[0]
        ref = tracking.circle_reference(l1, l2, np.array(cfg["circle_center"]),
                                        cfg["circle_radius"], cfg["circle_period"])
        law = invd.ComputedTorque(plant_rigid, ref, kp, kv)
        start = ref(0.0)[0]
        T = cfg["circle_period"]
    else:
        kp, kv = _gain_sets(scenario)[0]
        qd = np.array(cfg["q_goal"], float)
        ref = invd.hold_reference(qd)
        design = tracking.with_payload_error(plant_rigid, cfg["payload_error"], l2)
        if name == "mismatch_ct":
            law = invd.ComputedTorque(design, ref, kp, kv)
        elif name == "mismatch_pid":
            law = ZeroOrderHold(invd.IntegralComputedTorque(design, ref, kp, kv, cfg["ki"],
                                                            1e-3), 1e-3)
            T = cfg["pid_duration"]
        else:
            law = invd.RobustInverseDynamics(design, ref, kp, kv, cfg["robust_rho"],
                                             cfg["robust_eps"])
        start = qd.copy()
        if name != "mismatch_pid":
            T = cfg["mismatch_duration"]
    # the flexible loop with the law at every stage has a real pole near -3.1e4 1/s: RK4 needs
    # dt < 2.79 / 3.1e4 = 90 us there
    dt = cfg["continuous_dt"] if continuous else 5e-4 if flexible else 1e-3
    if continuous:
        T = min(T, cfg["continuous_duration"])
    st = IntegratorSettings(method="rk4", dt=dt, duration=T, output_dt=1e-3)
    if flexible:
        arm = FlexArm(sk, [0, 1], method="amm", n_modes=cfg["amm_modes"], gravity=None,
                      modal_damping_ratio=0.01)
        held = law if continuous or isinstance(law, ZeroOrderHold) else ZeroOrderHold(law, 1e-3)
        cf = ClosedFormArm(arm)
        sysm = ClosedFormLoop(cf, held)
        hold_law = (tracking.DecentralisedPD(plant_rigid, invd.hold_reference(start), kp, kv, q0)
                    if name == "pd" else
                    invd.ComputedTorque(plant_rigid, invd.hold_reference(start), kp, kv))
        res_rho = sampled_spectral_radius(cf, hold_law, start, 1e-3, dt)
        res_rho_fast = sampled_spectral_radius(cf, hold_law, start, 1e-4, 1e-4)
        poles = continuous_poles(ClosedFormLoop(cf, hold_law), start)
        try:
            res = simulate_system(sysm, sysm.initial_state(start), st)
        except SimulationDivergedError as exc:  # a finding of the study, kept as a result
            res = exc.result
            res.metrics["diverged_at_s"] = float(exc.t)
        q = res.channels["theta"]
        tip = np.column_stack([res.channels["tip_x"], res.channels["tip_y"]])
        w = np.abs(res.channels["tip_deflection"]).max(axis=1)
        res.metrics["sampled_loop_spectral_radius"] = res_rho
        res.metrics["sampled_loop_spectral_radius_10khz"] = res_rho_fast
        res.metrics["continuous_max_real_part"] = float(np.max(poles.real))
        res.metrics["fastest_pole_1_per_s"] = float(np.max(np.abs(poles)))
        res.metrics["tip_deflection_max_m"] = float(np.max(w))
        res.metrics["tip_settle_time_s"] = settle_time(res.t, w)
    else:
        sysm = ArmSystem(plant_rigid, law=law)
        res = simulate_system(sysm, sysm.initial_state(start, np.zeros(2)), st)
        q = res.channels["q"]
        tip = np.array([tracking.two_link_fk(l1, l2, qi) for qi in q])
    ed = np.array([ref(float(t))[0] for t in res.t]) - q
    en = np.linalg.norm(ed, axis=1)
    res.channels["joint_error"] = ed
    res.units["joint_error"] = "rad"
    res.metrics.update({
        "joint_error_max_rad": float(np.max(en)), "joint_error_rms_rad": float(rms(en)),
        "joint_error_final_rad": float(en[-1]), "track_settle_time_s": settle_time(res.t, en),
        "joint_torque_peak_nm": float(np.max(np.abs(res.channels["tau"]))),
        "kp": kp.tolist(), "kv": kv.tolist(), "plant": "flexible" if flexible else "rigid",
        "stable": bool(res.status == "ok" and np.isfinite(en[-1]) and en[-1] < 0.1)})
    if name == "circle":
        xd = np.array([tracking.two_link_fk(l1, l2, ref(float(t))[0]) for t in res.t])
        d = np.linalg.norm(tip - xd, axis=1)
        res.channels["path_error"] = d
        res.units["path_error"] = "m"
        res.metrics["path_error_rms_m"] = float(rms(d))
        res.metrics["path_error_max_m"] = float(np.max(d))
    if name == "mismatch_robust":
        zz = np.linalg.norm([law.BtP @ np.concatenate([e, -v]) for e, v in
                             zip(ed, res.channels["v"], strict=True)], axis=1)
        res.channels["robust_z"] = zz
        res.metrics["robust_z_final"] = float(zz[-1])
    return res


def run_s4(scenario: Scenario, progress: bool | None = None) -> dict[str, SimulationResult]:
    """Run the selected cases of a ``kind = "s4-study"`` scenario (module docstring)."""
    def one(case: str) -> SimulationResult:
        group, variant = case.split("/")
        if group == "frequency_map":
            return _frequency_case(scenario, variant)
        if group == "amm_vs_fem":
            return _amm_vs_fem_case(scenario, variant)
        if group == "combinations":
            return _combination_case(scenario, variant)
        if group == "spatial":
            return _spatial_case(scenario, variant)
        if group == "control":
            return _control_case(scenario, variant)
        if group == "frozen_vs_varying":
            return frozen.case(scenario, variant)
        if group == "trajectories":
            return trajectory_cases.case(scenario, variant)
        if group == "damping":
            return damping.case(scenario, variant)
        raise AssertionError(case)  # CASES lists only implemented groups

    results = run_cases(selected_cases(scenario), one)
    _compare_meshes(results)
    frozen.compare(results)
    trajectory_cases.compare(results)
    return results


def plot_s4(out_dir: Path, scenario: Scenario, results: dict[str, SimulationResult]) -> None:
    """The study's tables and figures (:func:`flexdyn.studies.s4.plots.write_figures`: one PNG
    per figure family of the thesis, each written when its cases ran)."""
    from flexdyn.studies.s4.plots import write_figures

    try:
        lengths = tuple(lk.length for lk in read_skeleton(scenario.data["s4"]["urdf"]).links)
    except Exception:  # noqa: BLE001 - the arm is only needed for the rigid tip path
        lengths = None
    write_figures(out_dir, results, lengths if lengths and len(lengths) == 2 else None)


register_runner("s4-study", run_s4, plotter=plot_s4, cases=(CASES, "s4.cases"))
