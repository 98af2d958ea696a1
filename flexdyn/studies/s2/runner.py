"""Study S2 (kind ``"s2-study"``): a two-link flexible arm on an orbiting platform slewing
among obstacles, under joint PD and under feedback linearisation (SEEDS.md S2; Karray, Modi &
Chan, "Path planning with obstacle avoidance as applied to a class of space based flexible
manipulators", Acta Astronautica 37, 1995).

The plant is :mod:`flexdyn.studies.s2.model` (the source's platform, orbit and links; the EI
reading, joints, hubs and payload chosen there). The manoeuvre: link 1 from ``theta_start_deg``
= 90 deg to ``theta_end_deg`` = 60 deg (from the platform's long axis), link 2 (relative to
link 1) from -90 deg to -30 deg, i.e. through 60 deg, in ``move_time`` = 2 s, ``duration`` = 3 s
simulated, along a cubic (``profile = "cubic"``, zero end rates: the source's) or quintic
(``"quintic"``, zero end rates and accelerations) joint profile. RK4 at ``dt`` (2 ms), every
law evaluated at every integrator stage (inside ``rhs``) and switched on at t = 0.

Planned path: the planner (:mod:`flexdyn.studies.s2.planner`) runs task priority with the
scalar progress task and the clearance tasks of the obstacles (a 2-joint arm has no redundancy
for a 2-D tip task, :func:`flexdyn.control.task_priority.progress_task`); where the straight
joint-space path already clears every obstacle by the rigid influence distance ``d0`` the plan
IS that path, which is the case for every scene below (their layouts were fixed from the
``rigid_pd`` and ``flex_pd`` runs so that the rigid arm clears by more than ``d0``). The
spheres of influence (``d0 + 2 |w_pred|``, the deflection predicted from the model) are
reported per obstacle (``influence_o1_m`` ..) and drawn in the plot.

Scenes (``[[s2.scenes]]``, obstacle centres in the platform's axes relative to joint 1,
radii; the target is a body the gripper must reach without striking): ``two_obstacles``,
``three_obstacles``, ``near_target``. Cases ``SCENE/CASE`` with CASE one of

* ``rigid_pd``: rigid links, elastic joints, joint PD on the motor angles (``pd_kp``,
  ``pd_kd``; no feedforward);
* ``flex_pd``: the same law on the flexible links, no structural damping; ``flex_pd_1pct``:
  1 % modal damping (``passive_damping``);
* ``flt_4hz``: feedback linearisation of the motor angles on the flexible model
  (:class:`flexdyn.control.feedback_linearisation.FeedbackLinearisingLaw`), error dynamics
  critically damped at 4 Hz; ``flt_5hz_z05``: 5 Hz, damping ratio 0.5 (both with the 1 %
  passive damping);

and, without a scene, ``platform_free`` (the free-floating platform in an inertial frame, no
orbit, rigid links, the rigid PD law: momentum about the centre of mass and the platform's
pitch change) and ``libration`` (the platform alone over ``libration_orbits`` orbits from
``libration_pitch_deg``, against the elliptic-integral period); and the piezoelectric cases
(patches and LQG of :mod:`flexdyn.flexarm` /
:mod:`flexdyn.control.arm_lqg`; five collocated PZT-5H pairs per link,
:func:`flexdyn.studies.s2.model.patches`; the LQG designed at the final configuration on the
fixed-base twin of the arm, :class:`flexdyn.studies.s2.laws.PlatformHeldLQG`, sampled every
``lqg_period``, on top of the 4 Hz feedback linearisation): ``flt_piezo_2pct``,
``flt_piezo_5pct`` (target active damping 2 % / 5 %, ideal patches without a voltage limit,
switched on at ``piezo_on_s`` = 1.5 s), ``flt_piezo_5pct_soi`` (the same on the path planned
with the spheres of influence: ``plan_soi_active`` false means no clearance task activates,
the plan is the reference path and the run is that of ``flt_piezo_5pct``),
``flt_piezo_sweep`` (``sweep_zetas`` switched on at t = 0; the 1.0 runs at 0.99, the top of
the LQG's tuning range; ``sweep_min_clearance_m`` .. per ratio; the stored run is the largest
ratio's; per ratio k = 1.. ``sweepK_zeta``, ``sweepK_min_clearance_m``,
``sweepK_min_clearance_target_m``, ``sweepK_active_zeta_achieved``,
``sweepK_piezo_voltage_peak_v``) and ``piezo_physical`` (the 5 % regulator and observer
with the patches' 500 V limit:
``ideal_voltage_peak_v`` the voltage the ideal law needed after switch-on, ``equivalent_zeta``
= 0.05 x the describing-function gain of the saturation at that amplitude,
:func:`flexdyn.studies.s2.laws.saturation_gain`). ``zeta_star`` (every case of a scene, when
its sweep ran): the smallest swept ratio at which the arm clears every obstacle and the
target, null when none does.

Metrics per case (null where they do not apply): ``min_clearance_m`` (over the obstacles),
``min_clearance_o1_m`` .. ``_o3_m``, ``min_clearance_target_m`` (signed distances of the
thickened deformed arm, :mod:`flexdyn.flexarm.collision`, link radius ``link_radius``),
``target_overshoot_m`` (the largest advance of the tip beyond its planned final position along
the final approach direction, >= 0), ``collided`` (any clearance < 0, the target included),
``first_contact_time_s``, ``tip_error_final_m`` (deformed tip to planned tip at the end),
``link1_tip_deflection_max_m``, ``joint_error_max_rad`` (link angles against the reference),
``pitch_max_rad``, ``pitch_final_rad``, ``pitch_moment_max_nm`` (0: no pitch moment is
applied), ``joint_torque_peak_nm``, ``active_zeta_achieved`` (the least damping ratio of
the LQG design loop's regulated modes; ``piezo_physical``: the equivalent damping) and
``piezo_voltage_peak_v`` (null without patches), ``libration_period_s``,
``energy_balance_rel`` (the Jacobi integral in orbit: kinetic energy relative to the orbiting
frame plus the gravity-gradient and centrifugal potentials,
the torques' work and the dissipation booked), ``wall_time_s``, ``realtime_factor``,
``zeta_star``; also ``max_deflection_ratio`` (the validity monitor), ``switch_on_time_s``.
``platform_free`` adds ``momentum_rel`` (max |L_c| and |p| over time against the peak angular
momentum of the arm relative to the platform) and ``pitch_change_rad``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.assembly import planar
from flexdyn.assembly.platform import libration_period, orbit_rate
from flexdyn.control.feedback_linearisation import FeedbackLinearisingLaw
from flexdyn.control.trajectories import PointToPoint
from flexdyn.errors import ScenarioError
from flexdyn.flexarm import FlexArm, FlexArmSystem
from flexdyn.flexarm.collision import (
    Obstacle,
    centre_line,
    contact_time,
    polyline_distance,
    signed_distance,
)
from flexdyn.flexarm.minimal_form import velocity_map
from flexdyn.flexarm.moving_base import momentum
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import register_runner, run_cases
from flexdyn.scenario.schema import Field, nonnegative, positive, register_table
from flexdyn.sim.integrators import IntegratorSettings
from flexdyn.sim.result import SimulationResult
from flexdyn.sim.run import simulate_system
from flexdyn.studies.s2 import laws, model, planner

__all__ = ["SCENES", "SCENE_CASES", "CASES", "selected_cases", "run_s2", "plot_s2",
           "manoeuvre", "scene_obstacles", "base_frame_points"]

SCENES: tuple[str, ...] = ("two_obstacles", "three_obstacles", "near_target")
"""The scenes (exact names of the issue)."""

SCENE_CASES: tuple[str, ...] = ("rigid_pd", "flex_pd", "flex_pd_1pct", "flt_4hz", "flt_5hz_z05",
                                 "flt_piezo_2pct", "flt_piezo_5pct", "flt_piezo_5pct_soi",
                                 "flt_piezo_sweep", "piezo_physical")
"""The cases run on every scene."""

CASES: tuple[str, ...] = tuple(f"{s}/{c}" for s in SCENES for c in SCENE_CASES) + (
    "platform_free", "libration")
"""Every case: ``SCENE/CASE`` and the two platform cases."""


def _cases(v: Any) -> str | None:
    bad = [c for c in v if c not in CASES]
    return f"cases among {', '.join(CASES)}" if bad else None


def _profile(v: Any) -> str | None:
    return None if v in ("cubic", "quintic") else "'cubic' or 'quintic'"


def _scenes(v: Any) -> str | None:
    # [s2] is registered for every scenario: an absent table (no scenes) is valid there, and
    # run_s2 requires the three scenes of an s2-study scenario
    names = [s.get("name") for s in v]
    return None if not v or sorted(names) == sorted(SCENES) else \
        f"the scenes {', '.join(SCENES)}"


_POINT = Field("vector", length=2, required=True, doc="m, platform axes from joint 1")
_CIRCLE = {"centre": _POINT, "radius": Field("float", required=True, check=positive, doc="m")}

S2 = {
    "urdf": Field("str", default="s2_space_arm", doc="the arm (a URDF name or path)"),
    "cases": Field("list_str", default=[], check=_cases, doc="cases to run (default: all)"),
    "bending_hz": Field("float", default=0.16, check=positive,
                        doc="first frequency of link 1's clamped-mass basis at ei_scale 1, Hz"),
    "ei_scale": Field("float", default=12.0, check=positive,
                      doc="EI factor of the reading the study runs"),
    "n_modes": Field("int", default=2, check=positive, doc="assumed modes per link"),
    "joint_stiffness": Field("float", default=1e7, check=positive, doc="N m/rad"),
    "joint_damping": Field("float", default=1e5, check=nonnegative, doc="N m s/rad"),
    "platform_mass": Field("float", default=240120.0, check=positive, doc="kg"),
    "platform_inertia": Field("float", default=2.67e8, check=positive,
                              doc="I_p = I_t, kg m^2"),
    "platform_axial_ratio": Field("float", default=0.0027, check=positive, doc="I_a / I_p"),
    "platform_length": Field("float", default=115.35, check=positive, doc="m (drawing)"),
    "orbit_period": Field("float", default=6000.0, check=positive, doc="s"),
    "orbital_terms": Field("bool", default=False, doc="Hill's field on the links too"),
    "base_offset": Field("float", default=50.0, doc="joint 1 from the platform CM, m"),
    "theta_start_deg": Field("vector", length=2, default=[90.0, -90.0], doc="deg"),
    "theta_end_deg": Field("vector", length=2, default=[60.0, -30.0], doc="deg"),
    "move_time": Field("float", default=2.0, check=positive, doc="s"),
    "duration": Field("float", default=3.0, check=positive, doc="s"),
    "profile": Field("str", default="cubic", check=_profile, doc="joint profile"),
    "dt": Field("float", default=2e-3, check=positive, doc="RK4 step, s"),
    "output_dt": Field("float", default=2e-2, check=positive, doc="s"),
    "pd_kp": Field("vector", length=2, default=[8.0e6, 2.0e6], check=positive, doc="N m/rad"),
    "pd_kd": Field("vector", length=2, default=[2.5e6, 6.3e5], check=positive,
                   doc="N m s/rad"),
    "passive_damping": Field("float", default=0.01, check=nonnegative, doc="modal damping ratio"),
    "link_radius": Field("float", default=0.25, check=nonnegative, doc="m"),
    "max_deflection_ratio": Field("float", default=0.05, check=positive,
                                  doc="validity bound on |w|/L"),
    "d0": Field("float", default=0.5, check=nonnegative,
                doc="influence distance of a rigid arm, m"),
    "piezo_pairs": Field("int", default=5, check=positive, doc="collocated pairs per link"),
    "piezo_start": Field("float", default=0.2, check=nonnegative, doc="first pair's start, m"),
    "piezo_pitch": Field("float", default=0.6, check=positive, doc="pair spacing, m"),
    "piezo_length": Field("float", default=0.5, check=positive, doc="m"),
    "piezo_thickness": Field("float", default=1e-3, check=positive, doc="m"),
    "piezo_width": Field("float", default=0.4, check=positive, doc="m"),
    "patch_depth": Field("float", default=0.25, check=positive,
                         doc="patch face from the neutral axis, m"),
    "piezo_voltage_limit": Field("float", default=500.0, check=positive,
                                 doc="actuator limit of piezo_physical, V"),
    "piezo_on_s": Field("float", default=1.5, check=nonnegative,
                        doc="switch-on of the active damping near the move's end, s"),
    "lqg_period": Field("float", default=1e-2, check=positive, doc="s"),
    "lqg_modes": Field("int", default=4, check=positive, doc="design modes"),
    "sweep_zetas": Field("vector", default=[0.02, 0.05, 0.1, 0.2, 0.5, 1.0], check=positive,
                         doc="active damping ratios of flt_piezo_sweep"),
    "html_case": Field("str", default="two_obstacles/flex_pd",
                       doc="case drawn as the meshcat scene by flexdyn run s2 --html FILE"),
    "libration_pitch_deg": Field("float", default=5.0, doc="deg"),
    "libration_orbits": Field("float", default=2.0, check=positive, doc="orbits"),
    "libration_dt": Field("float", default=10.0, check=positive, doc="s"),
    "scenes": Field("tables", default=[], check=_scenes, table={
        "name": Field("str", required=True, doc="scene name"),
        "obstacles": Field("tables", default=[], table=_CIRCLE, doc="obstacles o1, o2, .."),
        "target": Field("table", default={}, table=_CIRCLE, doc="the target body"),
    }, doc="the scenes"),
}
register_table("s2", Field("table", default={}, table=S2))


def selected_cases(scenario: Scenario) -> list[str]:
    """``s2.cases`` when given (in :data:`CASES` order), else every case."""
    chosen = scenario.data["s2"]["cases"]
    return [c for c in CASES if c in chosen] if chosen else list(CASES)


def manoeuvre(cfg: dict[str, Any]) -> list[PointToPoint]:
    """The planned joint profiles (one per joint, rad) of the ``[s2]`` table.

    Parameters
    ----------
    cfg : dict
        The ``[s2]`` table.
    """
    deg = 3 if cfg["profile"] == "cubic" else 5
    a, b = np.radians(cfg["theta_start_deg"]), np.radians(cfg["theta_end_deg"])
    return [PointToPoint(0.0, cfg["move_time"], (float(a[i]), 0.0, 0.0),
                         (float(b[i]), 0.0, 0.0), deg) for i in range(2)]


def scene_obstacles(cfg: dict[str, Any], scene: str) -> tuple[list[Obstacle], Obstacle]:
    """(obstacles, target) of a scene, centres in the platform's axes relative to joint 1.

    Parameters
    ----------
    cfg : dict
        The ``[s2]`` table.
    scene : str
        A scene name.
    """
    for s in cfg["scenes"]:
        if s["name"] == scene:
            obs = [Obstacle(tuple(o["centre"]), o["radius"], f"o{k + 1}")
                   for k, o in enumerate(s["obstacles"])]
            t = s["target"]
            return obs, Obstacle(tuple(t["centre"]), t["radius"], "target")
    raise ScenarioError(f"s2.scenes: expected a scene named {scene!r}", key="s2.scenes",
                        expected=scene, got=[s["name"] for s in cfg["scenes"]])


def _platform_pose(arm: FlexArm, q: np.ndarray) -> tuple[np.ndarray, float]:
    qb = q[arm.base_idx]
    base = arm.platform.point_pose(qb, "base")
    return base[:2], float(base[2])


def base_frame_points(arm: FlexArm, q: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """World points (k, 2) in the platform's axes relative to joint 1 [m].

    Parameters
    ----------
    arm : FlexArm
        The arm on its platform.
    q : ndarray, shape (nv,)
        Assembly coordinates.
    pts : ndarray, shape (k, 2)
        Points in the orbiting (or inertial) frame [m].
    """
    o, ang = _platform_pose(arm, q)
    c, s = math.cos(ang), math.sin(ang)
    d = np.asarray(pts, float) - o
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def _world_obstacle(arm: FlexArm, q: np.ndarray, ob: Obstacle) -> Obstacle:
    o, ang = _platform_pose(arm, q)
    c, s = math.cos(ang), math.sin(ang)
    x, y = ob.centre
    return Obstacle((o[0] + c * x - s * y, o[1] + s * x + c * y), ob.radius, ob.name)


def _tip_world(arm: FlexArm, q: np.ndarray) -> np.ndarray:
    b = arm.body(arm.nj - 1)
    sl = arm.asm.slices[b.name]
    return b.point_pose(q[sl], "tip")[:2]


def _planned_tip(arm: FlexArm, theta: np.ndarray) -> np.ndarray:
    """Tip of the undeformed chain at joint angles theta (nj,), base frame [m]."""
    phi = np.cumsum(theta)
    L = np.array([lk.length for lk in arm.skeleton.links])
    return np.array([float(np.cos(phi) @ L), float(np.sin(phi) @ L)])


class _PDLaw:
    """Joint PD on the actuated coordinates (motor angles of elastic joints):
    tau = Kp (y_d - y) + Kd (y_d' - ydot)."""

    def __init__(self, arm: FlexArm, refs: list[PointToPoint], kp: np.ndarray,
                 kd: np.ndarray) -> None:
        from flexdyn.flexarm.inversion import actuated_coordinates

        self.arm, self.refs = arm, refs
        self.kp, self.kd = np.asarray(kp, float), np.asarray(kd, float)
        self.act = actuated_coordinates(arm)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        nu, nud = self.arm.nu_of(q), self.arm.S @ v
        r = [s(t) for s in self.refs]
        yd = np.array([x[0] for x in r])
        yd1 = np.array([x[1] for x in r])
        return self.kp * (yd - nu[self.act]) + self.kd * (yd1 - nud[self.act])


def _initial_state(system: FlexArmSystem, cfg: dict[str, Any]) -> np.ndarray:
    arm = system.arm
    nu = np.zeros(arm.n_nu)
    th0 = np.radians(cfg["theta_start_deg"])
    nu[:arm.nj] = th0
    nu[arm.nj + arm.nd:arm.nj + arm.nd + arm.nm] = th0
    return system.initial_state(nu)


def _null_metrics() -> dict[str, Any]:
    keys = ("min_clearance_m", "min_clearance_o1_m", "min_clearance_o2_m", "min_clearance_o3_m",
            "min_clearance_target_m", "target_overshoot_m", "collided", "first_contact_time_s",
            "tip_error_final_m", "link1_tip_deflection_max_m", "joint_error_max_rad",
            "pitch_max_rad", "pitch_final_rad", "pitch_moment_max_nm", "joint_torque_peak_nm",
            "active_zeta_achieved", "piezo_voltage_peak_v", "libration_period_s", "zeta_star")
    return dict.fromkeys(keys)


def _clearances(arm: FlexArm, q: np.ndarray, objects: list[Obstacle], link_radius: float,
                tol: float = 1e-3, n: int = 16) -> list[float]:
    """Signed distances [m] of the objects to the thickened deformed arm at q: the centre
    line sampled once at n and 2 n chords per link for all objects (the convergence test of
    :func:`flexdyn.flexarm.collision.signed_distance`, |d_2n - d_n| < tol); an object whose
    distance has not converged there goes through ``signed_distance`` itself."""
    lines = [centre_line(arm, q, k) for k in (n, 2 * n)]
    out = []
    for ob in objects:
        w = _world_obstacle(arm, q, ob)
        c = np.asarray(w.centre, float)
        d = [min(polyline_distance(p, c)[0] for p in ln) for ln in lines]
        if abs(d[1] - d[0]) < tol:
            out.append(d[1] - ob.radius - link_radius)
        else:
            out.append(signed_distance(arm, q, w, link_radius, tol).distance)
    return out


def _collision_metrics(arm: FlexArm, res: SimulationResult, cfg: dict[str, Any],
                       scene: str) -> dict[str, Any]:
    obs, target = scene_obstacles(cfg, scene)
    r = cfg["link_radius"]
    Q = res.channels["q"]
    t = res.t
    objects = obs + [target]
    clear = np.array([_clearances(arm, qk, objects, r) for qk in Q])
    res.channels["clearance"] = clear
    res.units["clearance"] = "m"
    out: dict[str, Any] = {}
    for k in range(3):
        out[f"min_clearance_o{k + 1}_m"] = (float(np.min(clear[:, k])) if k < len(obs)
                                           else None)
    out["min_clearance_m"] = float(np.min(clear[:, :len(obs)])) if obs else None
    out["min_clearance_target_m"] = float(np.min(clear[:, -1]))
    times = [contact_time(t, clear[:, k]) for k in range(len(objects))]
    hits = [x for x in times if x is not None]
    out["collided"] = bool(hits)
    out["first_contact_time_s"] = min(hits) if hits else None
    tip = np.array([base_frame_points(arm, qk, _tip_world(arm, qk)[None])[0] for qk in Q])
    res.channels["tip_base"] = tip
    res.units["tip_base"] = "m"
    th_end = np.radians(cfg["theta_end_deg"])
    goal = _planned_tip(arm, th_end)
    pre = _planned_tip(arm, np.array([s(0.95 * cfg["move_time"])[0] for s in manoeuvre(cfg)]))
    u = (goal - pre) / np.linalg.norm(goal - pre)
    out["target_overshoot_m"] = float(max(0.0, np.max((tip - goal) @ u)))
    out["tip_error_final_m"] = float(np.linalg.norm(tip[-1] - goal))
    # spheres of influence of the planned motion (reported; the plan is the straight path)
    soi = planner.influence_distances(arm, cfg, obs)
    for k in range(3):
        out[f"influence_o{k + 1}_m"] = float(soi[k]) if k < len(obs) else None
    return out


_PIEZO = {"flt_piezo_2pct": ("ideal", 0.02), "flt_piezo_5pct": ("ideal", 0.05),
          "flt_piezo_5pct_soi": ("ideal", 0.05), "piezo_physical": ("physical", 0.05)}
"""Piezoelectric cases: (patches, target active damping ratio)."""

#: ModalLQG tunes damping ratios in (0, 1): the sweep's 1.0 runs as this
_ZETA_MAX = 0.99


def _voltage_law(cfg: dict[str, Any], arm: FlexArm, piezo: str, zeta: float,
                 t_on: float) -> tuple[laws.SwitchedVoltage, laws.PlatformHeldLQG]:
    """The LQG of the patches (designed at the final configuration on the fixed-base twin,
    target active damping ``zeta``), switched on at ``t_on``."""
    twin = model.fixed_base_twin(cfg, cfg["passive_damping"], piezo)
    n = arm.n_patches
    lqg = laws.PlatformHeldLQG(arm, twin, np.radians(cfg["theta_end_deg"]), cfg["lqg_modes"],
                               min(zeta, _ZETA_MAX), cfg["lqg_period"], tuple(range(0, n, 2)),
                               tuple(range(1, n, 2)), damped_modes="skip")
    return laws.SwitchedVoltage(lqg, t_on, n), lqg


def _achieved_zeta(lqg: laws.PlatformHeldLQG) -> float:
    """Least damping ratio of the design loop's regulated modes (those the LQG tuned)."""
    lam = np.linalg.eigvals(lqg.lqg.closed_loop(lqg.model))
    z = -lam.real / np.abs(lam)
    return float(np.min(z[np.abs(lam) > 1e-9]))


def _simulate_case(cfg: dict[str, Any], name: str, zeta_a: float | None = None,
                   t_on: float | None = None) -> tuple[FlexArm, SimulationResult]:
    """The arm and the closed-loop run of case ``name`` (independent of the scene: the plan is
    the same straight joint path on every scene, module docstring); the piezoelectric cases
    with active damping ``zeta_a`` switched on at ``t_on``."""
    flexible = name != "rigid_pd"
    zeta = 0.0 if name in ("rigid_pd", "flex_pd") else cfg["passive_damping"]
    piezo = None
    if name in _PIEZO or name == "flt_piezo_sweep":
        piezo, z_default = _PIEZO.get(name, ("ideal", 0.05))
        zeta_a = z_default if zeta_a is None else zeta_a
        t_on = cfg["piezo_on_s"] if t_on is None else t_on
    arm = model.build_arm(cfg, flexible=flexible, zeta=zeta, piezo=piezo)
    refs = manoeuvre(cfg)
    if name.startswith("flt_") or name == "piezo_physical":
        omega, z = (5.0, 0.5) if name == "flt_5hz_z05" else (4.0, 1.0)
        law = FeedbackLinearisingLaw(arm, refs, 2.0 * math.pi * omega, z)
    else:
        law = _PDLaw(arm, refs, cfg["pd_kp"], cfg["pd_kd"])
    volts, lqg = (None, None) if piezo is None else _voltage_law(cfg, arm, piezo, zeta_a, t_on)
    system = FlexArmSystem(arm, torque=law, voltage=volts)
    st = IntegratorSettings(method="rk4", dt=cfg["dt"], duration=cfg["duration"],
                            output_dt=cfg["output_dt"])
    res = simulate_system(system, _initial_state(system, cfg), st)
    if flexible:
        model.check_deflections(arm, res.channels["delta"], cfg["max_deflection_ratio"], name)
    if lqg is not None:
        res.metrics["piezo_voltage_peak_v"] = float(np.max(np.abs(res.channels["voltage"])))
        res.metrics["active_zeta_target"] = float(zeta_a)
        res.metrics["active_zeta_achieved"] = _achieved_zeta(lqg)
        res.metrics["switch_on_time_s"] = float(t_on)
        res.metrics["separation_error_rel"] = float(max(lqg.separation_errors))
    return arm, res


def _scene_result(arm: FlexArm, run: SimulationResult, cfg: dict[str, Any], scene: str,
                  name: str) -> SimulationResult:
    """The case's result on one scene: a copy of the run with the scene's metrics."""
    res = SimulationResult(t=run.t, channels=dict(run.channels), units=dict(run.units),
                           status=run.status, message=run.message)
    res.metrics.update(run.metrics)
    m = {k: v for k, v in _null_metrics().items() if k not in run.metrics}
    m.setdefault("switch_on_time_s", run.metrics.get("switch_on_time_s", 0.0))
    m["max_deflection_ratio"] = float(np.max(model.deflection_ratios(arm, run.channels["delta"])))
    m.update(_collision_metrics(arm, res, cfg, scene))
    m.update(_arm_metrics(arm, res, cfg, manoeuvre(cfg)))
    res.metrics.update(m)
    res.metrics["first_frequency_hz"] = model.first_frequency_hz(arm) if arm.flexible else None
    res.metrics["switch_on_time_s"] = run.metrics.get("switch_on_time_s", 0.0)
    return res


def _arm_metrics(arm: FlexArm, res: SimulationResult, cfg: dict[str, Any],
                 refs: list[PointToPoint]) -> dict[str, Any]:
    th = res.channels["theta"]
    thd = np.array([[s(float(t))[0] for s in refs] for t in res.t])
    err = th - thd
    res.channels["joint_error"] = err
    res.units["joint_error"] = "rad"
    pitch = res.channels["pitch"]
    return {"link1_tip_deflection_max_m": float(np.max(np.abs(res.channels["tip_deflection"]
                                                              [:, 0]))),
            "joint_error_max_rad": float(np.max(np.abs(err))),
            "pitch_max_rad": float(np.max(np.abs(pitch))), "pitch_final_rad": float(pitch[-1]),
            "pitch_moment_max_nm": float(np.max(np.abs(res.channels["base_moment"]))),
            "joint_torque_peak_nm": float(np.max(np.abs(res.channels["tau"])))}


def _platform_free(cfg: dict[str, Any]) -> SimulationResult:
    arm = model.build_arm(cfg, flexible=False, orbit=False)
    refs = manoeuvre(cfg)
    system = FlexArmSystem(arm, torque=_PDLaw(arm, refs, cfg["pd_kp"], cfg["pd_kd"]))
    st = IntegratorSettings(method="rk4", dt=cfg["dt"], duration=cfg["duration"],
                            output_dt=cfg["output_dt"])
    res = simulate_system(system, _initial_state(system, cfg), st)
    Q, V = res.channels["q"], res.channels["v"]
    mom = res.channels["momentum"]
    rel = []
    for q, v in zip(Q, V, strict=True):  # the arm's angular momentum relative to the platform
        nud = arm.S @ v
        nud[arm.n_nu - arm.nb:] = 0.0
        rel.append(momentum(arm, q, velocity_map(arm, q) @ nud).angular_com)
    peak = float(np.max(np.abs(rel)))
    m = _null_metrics()
    m.update(_arm_metrics(arm, res, cfg, refs))
    m.update({"momentum_rel": float(np.max(np.abs(mom))) / peak, "arm_momentum_peak": peak,
              "pitch_change_rad": float(res.channels["pitch"][-1] - res.channels["pitch"][0]),
              "switch_on_time_s": 0.0, "max_deflection_ratio": 0.0})
    res.metrics.update(m)
    return res


def _libration(cfg: dict[str, Any]) -> SimulationResult:
    pl = model.platform(cfg, translation=False)
    system = planar.AssemblySystem(planar.Assembly([pl], []))
    th0 = math.radians(cfg["libration_pitch_deg"])
    T_end = cfg["libration_orbits"] * cfg["orbit_period"]
    x0 = np.zeros(2 * pl.nv + 2)
    x0[0] = th0
    st = IntegratorSettings(method="rk4", dt=cfg["libration_dt"], duration=T_end,
                            output_dt=cfg["libration_dt"])
    res = simulate_system(system, x0, st)
    pitch = np.asarray(res.channels["q"])[:, 0]
    res.channels["pitch"] = pitch
    res.units["pitch"] = "rad"
    m = _null_metrics()
    zc = _zero_crossings(res.t, pitch)
    period = 2.0 * (zc[-1] - zc[0]) / (zc.size - 1) if zc.size >= 2 else None
    exact = libration_period(orbit_rate(cfg["orbit_period"]), pl.inertia_axial,
                             pl.inertia_transverse, pl.inertia_pitch, th0)
    m.update({"libration_period_s": None if period is None else float(period),
              "libration_period_exact_s": exact,
              "pitch_max_rad": float(np.max(np.abs(pitch))), "pitch_final_rad": float(pitch[-1]),
              "pitch_moment_max_nm": 0.0})
    res.metrics.update(m)
    return res


def _zero_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Zero crossings of a sampled signal, each refined on the cubic through four samples."""
    k = np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)
    out = []
    for i in k:
        j = slice(max(i - 1, 0), min(i + 3, len(t)))
        c = np.polyfit(t[j] - t[i], y[j], min(3, len(t[j]) - 1))
        s = -y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
        for _ in range(20):
            s -= np.polyval(c, s) / np.polyval(np.polyder(c), s)
        out.append(t[i] + s)
    return np.asarray(out)


def _sweep_case(cfg: dict[str, Any], runs: dict, scene: str) -> SimulationResult:
    """``flt_piezo_sweep`` on one scene: one run per active damping ratio of ``sweep_zetas``,
    switched on at t = 0 (shared by the scenes); the result holds the largest ratio's run and
    the sweep's clearances; ``zeta_star`` the smallest ratio that clears everything."""
    rows = []
    for z in cfg["sweep_zetas"]:
        key = f"flt_piezo_sweep@{z:g}"
        if key not in runs:
            runs[key] = _simulate_case(cfg, "flt_piezo_sweep", zeta_a=z, t_on=0.0)
        rows.append((z, _scene_result(*runs[key], cfg, scene, "flt_piezo_sweep")))
    res = rows[-1][1]
    clear = [r.metrics["min_clearance_m"] for _, r in rows]
    target = [r.metrics["min_clearance_target_m"] for _, r in rows]
    ok = [z for z, r in rows if r.metrics["min_clearance_m"] > 0.0
          and r.metrics["min_clearance_target_m"] > 0.0]
    for k, (z, r) in enumerate(rows, start=1):  # scalar metrics (metrics.json holds numbers)
        res.metrics.update({f"sweep{k}_zeta": float(z), f"sweep{k}_min_clearance_m": clear[k - 1],
                            f"sweep{k}_min_clearance_target_m": target[k - 1],
                            f"sweep{k}_active_zeta_achieved": r.metrics["active_zeta_achieved"],
                            f"sweep{k}_piezo_voltage_peak_v": r.metrics["piezo_voltage_peak_v"]})
    res.metrics["sweep_points"] = len(rows)
    res.metrics["zeta_star"] = float(min(ok)) if ok else None
    return res


def run_s2(scenario: Scenario, progress: bool | None = None) -> dict[str, SimulationResult]:
    """Run the selected cases of a ``kind = "s2-study"`` scenario (module docstring)."""
    cfg = scenario.data["s2"]
    if sorted(s["name"] for s in cfg["scenes"]) != sorted(SCENES):
        raise ScenarioError(f"{scenario.path}: s2.scenes: expected the scenes "
                            f"{', '.join(SCENES)}, got {[s['name'] for s in cfg['scenes']]}",
                            file=str(scenario.path), key="s2.scenes", expected=list(SCENES),
                            got=[s["name"] for s in cfg["scenes"]])
    runs: dict[str, tuple[FlexArm, SimulationResult]] = {}

    def one(case: str) -> SimulationResult:
        t0 = time.perf_counter()
        if case == "libration":
            res = _libration(cfg)
        elif case == "platform_free":
            res = _platform_free(cfg)
        else:
            scene, name = case.split("/")
            if name == "flt_piezo_sweep":
                res = _sweep_case(cfg, runs, scene)
            else:
                key = "flt_piezo_5pct" if name == "flt_piezo_5pct_soi" else name
                if key not in runs:  # one run per case, shared by the scenes
                    runs[key] = _simulate_case(cfg, name)
                res = _scene_result(*runs[key], cfg, scene, name)
                if name == "flt_piezo_5pct_soi":
                    res.metrics.update(planner.plan_report(runs[key][0], cfg,
                                                           scene_obstacles(cfg, scene)[0]))
                if name == "piezo_physical":
                    res.metrics.update(_physical_report(cfg, runs))
        res.metrics["case_wall_time_s"] = time.perf_counter() - t0
        return res

    results = run_cases(selected_cases(scenario), one)
    for scene in SCENES:  # zeta_star of the scene on each of its cases
        sweep = results.get(f"{scene}/flt_piezo_sweep")
        if sweep is not None:
            for c, r in results.items():
                if c.startswith(scene + "/"):
                    r.metrics["zeta_star"] = sweep.metrics["zeta_star"]
    return results


def _physical_report(cfg: dict[str, Any], runs: dict) -> dict[str, Any]:
    """piezo_physical against the ideal law (flt_piezo_5pct, run here if needed): the voltage
    the ideal law needs after switch-on and the equivalent damping of the saturated law at
    that amplitude (the describing-function gain of the saturation times the target)."""
    if "flt_piezo_5pct" not in runs:
        runs["flt_piezo_5pct"] = _simulate_case(cfg, "flt_piezo_5pct")
    ideal = runs["flt_piezo_5pct"][1]
    t_on = cfg["piezo_on_s"]
    k = ideal.t >= t_on - 1e-12
    v_ideal = float(np.max(np.abs(ideal.channels["voltage"][k])))
    lim = cfg["piezo_voltage_limit"]
    g = laws.saturation_gain(v_ideal / lim)
    return {"ideal_voltage_peak_v": v_ideal, "voltage_limit_v": lim,
            "equivalent_zeta": 0.05 * g, "active_zeta_achieved": 0.05 * g,
            "design_zeta_achieved": runs["piezo_physical"][1].metrics["active_zeta_achieved"]}


def plot_s2(out_dir: Path, scenario: Scenario, results: dict[str, SimulationResult]) -> None:
    """Plots mirroring the source's figures: per scene the paths among the obstacles with the
    deformed arm at t = 0, 2/3, 4/3, 2 s (``s2_paths_SCENE.png``); joint errors, modal
    coordinates and platform pitch of the cases (``s2_joint_errors.png``, ``s2_modes.png``,
    ``s2_pitch.png``). The meshcat scene of ``s2.html_case`` is written by ``flexdyn run s2
    --html FILE`` (:mod:`flexdyn.viz.space_arm`: the visualisation layer sits above the
    studies)."""
    from flexdyn.studies.s2.plots import plot_all

    plot_all(out_dir, scenario, results)


register_runner("s2-study", run_s2, plotter=plot_s2, cases=(CASES, "s2.cases"))
