"""Runner of ``kind = "object-space"`` scenarios: the slow (rigid-object) model of S0 driven
directly by an object-space force.

Model (S0 eq. 12-13, :mod:`flexdyn.assembly.object_space`): two planar 3R arms welded to a rigid
object, in object coordinates X = (x0, y0, theta) (m, m, rad, centre of mass, world frame)::

    M_cr(X) Xdd + c_cr(X, Xd) + G_cr(X) = U_applied(X),

integrated as the first-order state x = (X, Xd, W_in) (7,), W_in' = U_applied . Xd (J, the work
of the input, integrated on its own so that the energy balance E - E0 - W_in = 0 is an
independent check). The arms follow the object through the closed-form IK of
:func:`~flexdyn.assembly.object_space.joint_configuration` on a fixed elbow branch, so the chain
is closed exactly at every evaluation (no constraint drift). Energies:
T = 1/2 Xd^T M_cr Xd (= arms' 1/2 qd^T M_m qd + object's 1/2 Xd^T M_o Xd), V = sum of the
arms' Pinocchio potential energies + m (-g) . (x0, y0).

The input (``[object_input]``): U = (Fx, Fy, Mz) (N, N, N m) constant; ``frame = "body"`` turns
(Fx, Fy) with the object (U_world = (Rot(theta) (Fx, Fy), Mz)); ``add_gravity = true`` adds
G_cr(X), i.e. U is the force beyond gravity compensation. These options exist to test sign
and frame hypotheses about S0's open-loop input (docs/s0_open_loop.md).

Leaving the workspace: with a fixed elbow branch the closed chain exists only while each wrist
point is inside its reach annulus |l1 - l2| < r < l1 + l2; on the annulus boundary det J_i = 0
(for a 3R arm det J_i = l1 l2 sin q2). The run stops where the first of
``workspace_margin(X) = stop_margin`` or ``min_i |det J_i| = stop_det`` is reached: a first pass
(scipy's adaptive Runge-Kutta stepped by hand, the crossing located by ``brentq`` on the dense
output) finds that time, and the recorded run integrates up to it. The result has status "ok",
metric ``left_workspace_at_s`` (None when the object stayed inside for the whole duration) and
every other metric covers the run up to there.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.integrate import DOP853, RK23, RK45
from scipy.optimize import brentq

from flexdyn.assembly import object_space as osm
from flexdyn.errors import (
    FlexdynError,
    ScenarioError,
    SimulationDivergedError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from flexdyn.rigid.arm import potential_energy
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import (
    load_robot,
    register_runner,
    rewrap_error,
    settings_from,
    simulate_system,
)
from flexdyn.scenario.schema import Field, nonnegative, positive, register_table
from flexdyn.sim.integrators import (
    IntegratorSettings,
    Trajectory,
    compile_seconds,
    integrate,
    new_trajectory,
)
from flexdyn.sim.result import SimulationResult

__all__ = ["ObjectSpaceSystem", "build_object_space", "compiled_ctc_integrator", "find_exit_time",
           "plot_object_pose", "pose_ranges", "run_object_space", "simulate_object_space"]

_SOLVERS = {"DOP853": DOP853, "RK45": RK45, "RK23": RK23}


def _elbows(v: Any) -> str | None:
    ok = len(v) == 2 and all(e in ("up", "down") for e in v)
    return None if ok else 'two of "up" / "down"'


def _range(v: Any) -> str | None:
    return None if v[0] <= v[1] else "[min, max] with min <= max"


OBJECT = {
    "mass": Field("float", required=True, check=positive, doc="kg"),
    "length": Field("float", required=True, check=positive, doc="grasp span (beam length), m"),
    "inertia": Field("float", check=positive, doc="centroidal, kg m^2 (default m L^2 / 12)"),
    "grasp1": Field("vector", length=3, doc="[px, py, angle] of arm 1's grasp (default "
                    "[-L/2, 0, 0]), object frame, m, rad"),
    "grasp2": Field("vector", length=3, doc="[px, py, angle] (default [L/2, 0, pi])"),
}
OBJECT_INPUT = {
    "force": Field("vector", length=3, required=True, doc="U = [Fx, Fy, Mz] (N, N, N m)"),
    "frame": Field("str", default="world", choices=("world", "body"),
                   doc="axes of (Fx, Fy): world, or turning with the object"),
    "add_gravity": Field("bool", default=False, doc="apply U + G_cr(X) (U beyond gravity)"),
}
OBJECT_INITIAL = {
    "pose": Field("vector", length=3, required=True, doc="X0 = [x0, y0, theta] (m, m, rad)"),
    "rate": Field("vector", length=3, default=[0.0, 0.0, 0.0], doc="Xd0 (m/s, m/s, rad/s)"),
}
OBJECT_SPACE = {
    "elbows": Field("list_str", default=["up", "down"], check=_elbows,
                    doc="elbow branch of each arm (fixed during the run)"),
    "stop_margin": Field("float", default=1e-3, check=nonnegative,
                         doc="stop when a wrist is this close to its reach boundary, m"),
    "stop_det": Field("float", default=1e-4, check=nonnegative,
                      doc="stop when min |det J_i| falls to this, m^2"),
    "range_window": Field("float", default=1.5, check=positive,
                          doc="the pose ranges are taken over [0, range_window], s"),
}
OBJECT_REFERENCE = {
    "label": Field("str", default="reference"),
    "x0": Field("vector", length=2, check=_range, doc="[min, max] m"),
    "y0": Field("vector", length=2, check=_range, doc="[min, max] m"),
    "theta": Field("vector", length=2, check=_range, doc="[min, max] rad"),
}

register_table("object", Field("table", table=OBJECT))
register_table("object_input", Field("table", table=OBJECT_INPUT))
register_table("object_initial", Field("table", table=OBJECT_INITIAL))
register_table("object_space", Field("table", default={}, table=OBJECT_SPACE))
register_table("object_reference", Field("table", table=OBJECT_REFERENCE))


class _Outside(Exception):
    """A stage of the exit search was evaluated where the chain cannot close."""


class ObjectSpaceSystem:
    """First-order system x = (X, Xd, W_in) (7,) of the slow model driven by a constant
    object-space force (module docstring), for :func:`flexdyn.sim.integrators.integrate`.

    Parameters: ``model`` (:class:`~flexdyn.assembly.object_space.ObjectSpaceModel`), ``force``
    (3,) N, N, N m; ``frame`` "world" | "body"; ``add_gravity``; ``stop_margin`` (m) and
    ``stop_det`` (m^2) of :meth:`exit_function`; ``range_window`` (s) of the pose-range metrics.
    """

    def __init__(self, model: osm.ObjectSpaceModel, force: Any, *, frame: str = "world",
                 add_gravity: bool = False, stop_margin: float = 1e-3, stop_det: float = 1e-4,
                 range_window: float = 1.5) -> None:
        self.model = model
        self.data = model.create_data()
        self.force = np.array(force, dtype=float).reshape(3)
        self.frame = frame
        self.add_gravity = bool(add_gravity)
        self.stop_margin = float(stop_margin)
        self.stop_det = float(stop_det)
        self.range_window = float(range_window)
        self._closed_form = all(cf is not None for cf in model.ik)
        self._dx = np.zeros(7)
        self.units = {"X": "m, m, rad", "Xd": "m/s, m/s, rad/s", "U": "N, N, N m",
                      "q": "rad", "v": "rad/s", "kinetic_energy": "J", "potential_energy": "J",
                      "work_in": "J", "work_diss": "J", "workspace_margin": "m",
                      "det_J": "m^2"}

    def initial_state(self, X0: Any, Xd0: Any) -> np.ndarray:
        """x0 = (X0, Xd0, 0) (7,); raises UnreachablePoseError if the arms cannot hold X0."""
        X0 = np.asarray(X0, dtype=float)
        osm.joint_configuration(self.model, self.data, X0)
        return np.concatenate([X0, np.asarray(Xd0, dtype=float), [0.0]])

    def applied(self, X: np.ndarray, G_cr: np.ndarray | None = None) -> np.ndarray:
        """U_applied(X) (3,): the force in world axes, plus G_cr when ``add_gravity``."""
        U = self.force
        if self.frame == "body":
            c, s = math.cos(X[2]), math.sin(X[2])
            U = np.array((c * U[0] - s * U[1], s * U[0] + c * U[1], U[2]))
        if self.add_gravity:
            U = U + G_cr
        return U

    def _terms(self, X: np.ndarray, Xd: np.ndarray) -> tuple[np.ndarray, ...]:
        q = osm.joint_configuration(self.model, self.data, X)
        M, c, G = osm.terms(self.model, self.data, X, Xd, q)
        return q, M, c, G

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """(Xd, Xdd, U . Xd) with Xdd = M_cr^-1 (U - c_cr - G_cr)."""
        X, Xd = x[0:3], x[3:6]
        _, M, c, G = self._terms(X, Xd)
        U = self.applied(X, G)
        dx = self._dx
        dx[0:3] = Xd
        dx[3:6] = np.linalg.solve(M, U - c - G)
        dx[6] = U.dot(Xd)
        return dx.copy()

    def outputs(self, t: float, x: np.ndarray) -> dict[str, Any]:
        X, Xd = x[0:3], x[3:6]
        q, M, _, G = self._terms(X, Xd)
        d = self.data
        V = sum(potential_energy(a, d.arm_data[i], q[3 * i:3 * i + 3])
                for i, a in enumerate(self.model.arms))
        V += float(self.model.G_o[0:2].dot(X[0:2]))  # -m g . (x0, y0)
        return {"X": X.copy(), "Xd": Xd.copy(), "U": self.applied(X, G), "q": q,
                "v": d.qd.copy(), "kinetic_energy": 0.5 * float(Xd.dot(M.dot(Xd))),
                "potential_energy": V, "work_in": x[6], "work_diss": 0.0,
                "workspace_margin": self._margin(X), "det_J": d.dets.copy()}

    def _margin(self, X: np.ndarray) -> float:
        return osm.workspace_margin(self.model, X) if self._closed_form else math.inf

    def exit_function(self, x: np.ndarray) -> float:
        """> 0 inside the allowed workspace, <= 0 outside: the smaller of
        workspace_margin(X) - stop_margin (m; closed-form 3R arms only) and
        (min_i |det J_i| - stop_det) (m^2), continuous in X."""
        X = x[0:3]
        g1 = self._margin(X) - self.stop_margin
        if g1 <= 0.0:
            return g1
        try:
            q = osm.joint_configuration(self.model, self.data, X)
        except FlexdynError:
            return -1.0
        dets = osm.jacobian_determinants(self.model, self.data, q)
        return min(g1, float(np.min(np.abs(dets))) - self.stop_det)

    def metrics(self, chans: dict[str, np.ndarray]) -> dict[str, Any]:
        return {}


def pose_ranges(t: np.ndarray, X: np.ndarray, window: float) -> dict[str, float]:
    """min / max of x0, y0, theta over the samples with t <= window (+1e-9 s)."""
    sel = t <= window + 1e-9
    out = {}
    for k, name, unit in ((0, "x0", "m"), (1, "y0", "m"), (2, "theta", "rad")):
        out[f"{name}_min_{unit}"] = float(np.min(X[sel, k]))
        out[f"{name}_max_{unit}"] = float(np.max(X[sel, k]))
    return out


def find_exit_time(system: ObjectSpaceSystem, x0: np.ndarray, duration: float, rtol: float,
                   atol: float, solver: str = "DOP853") -> float | None:
    """First time in (0, duration] at which ``system.exit_function`` reaches 0, or None.

    Steps scipy's ``solver`` by hand; after every accepted step the exit function is checked
    and a sign change is located by ``brentq`` on the step's dense output (to 1e-12 s). A stage
    evaluated beyond the reach of the arms restarts the search from the last accepted state
    with a quarter of the step (down to 1e-12 s, where that state is declared the exit).
    """
    if system.exit_function(x0) <= 0.0:
        return 0.0

    def f(t: float, x: np.ndarray) -> np.ndarray:
        try:
            return system.rhs(t, x)
        except FlexdynError as exc:
            raise _Outside(str(exc)) from exc

    cls = _SOLVERS.get(solver, DOP853)
    t, x, max_step = 0.0, np.array(x0, dtype=float), math.inf
    h = duration
    while True:
        s = cls(f, t, x, duration, rtol=rtol, atol=atol, max_step=max_step)
        try:
            while s.status == "running":
                h = s.step_size if s.step_size is not None else h
                s.step()
                if s.status == "failed":
                    return s.t
                if system.exit_function(s.y) <= 0.0:
                    dense = s.dense_output()

                    def g(tt: float, dense: Any = dense) -> float:
                        return system.exit_function(dense(tt))

                    return float(brentq(g, s.t_old, s.t, xtol=1e-12))
                t, x = s.t, s.y.copy()
            return None
        except _Outside:
            max_step = 0.25 * min(max_step, h)
            if max_step < 1e-12:
                return t


def simulate_object_space(system: ObjectSpaceSystem, x0: np.ndarray,
                          settings: IntegratorSettings, progress: bool | None = None
                          ) -> SimulationResult:
    """Integrate ``system`` from ``x0`` up to ``settings.duration`` or the time it leaves the
    workspace (:func:`find_exit_time`), and add the object-space metrics: ``x0_min_m`` ...
    ``theta_max_rad`` (:func:`pose_ranges` over ``system.range_window``) and
    ``left_workspace_at_s``; ``wall_time_s`` includes the exit search."""
    start = time.perf_counter()
    t_exit = find_exit_time(system, x0, settings.duration, settings.rtol, settings.atol,
                            settings.solver)
    search = time.perf_counter() - start
    run = settings if t_exit is None else replace(settings, duration=t_exit)
    if t_exit is not None and t_exit <= 0.0:
        raise FlexdynError("object-space run: the initial pose is already outside the allowed "
                           "workspace (workspace margin or |det J| below the stop thresholds)",
                           expected="inside", got=x0[:3].tolist())
    res = simulate_system(system, x0, run, progress)
    res.metrics.update(pose_ranges(res.t, res["X"], system.range_window))
    res.metrics["left_workspace_at_s"] = t_exit
    res.metrics["wall_time_s"] += search
    wall = res.metrics["wall_time_s"]
    res.metrics["realtime_factor"] = res.metrics["simulated_time_s"] / wall if wall else None
    if t_exit is not None:
        res.message = (f"left the workspace at t = {t_exit:.6g} s (stop_margin "
                       f"{system.stop_margin:g} m, stop_det {system.stop_det:g} m^2)")
    return res


def build_object_space(scenario: Scenario) -> tuple[ObjectSpaceSystem, np.ndarray]:
    """The :class:`ObjectSpaceSystem` and initial state of an ``object-space`` scenario:
    two ``[[robots]]`` (planar 3R), ``[object]``, ``[object_input]``, ``[object_initial]``,
    optional ``[object_space]`` and ``[object_reference]``."""
    d = scenario.data
    file = str(scenario.path)
    for key in ("object", "object_input", "object_initial"):
        if key not in d:
            raise ScenarioError(f"{file}: {key}: expected a [{key}] table for kind "
                                f"'object-space', got nothing", file=file, key=key,
                                expected=f"[{key}]", got=None)
    if len(d["robots"]) != 2:
        raise ScenarioError(f"{file}: robots: expected exactly two robots for kind "
                            f"'object-space', got {len(d['robots'])}", file=file, key="robots",
                            expected=2, got=len(d["robots"]))
    arms = [load_robot(scenario, i) for i in range(len(d["robots"]))]
    ob = d["object"]
    L = ob["length"]
    grasps = (ob.get("grasp1", [-0.5 * L, 0.0, 0.0]), ob.get("grasp2", [0.5 * L, 0.0, math.pi]))
    inertia = ob.get("inertia", ob["mass"] * L * L / 12.0)
    ws = d["object_space"]
    try:
        model = osm.ObjectSpaceModel(arms, grasps, ob["mass"], inertia,
                                     elbows=tuple(ws["elbows"]))
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, "robots") from exc
    inp = d["object_input"]
    system = ObjectSpaceSystem(model, inp["force"], frame=inp["frame"],
                               add_gravity=inp["add_gravity"], stop_margin=ws["stop_margin"],
                               stop_det=ws["stop_det"], range_window=ws["range_window"])
    init = d["object_initial"]
    try:
        x0 = system.initial_state(init["pose"], init["rate"])
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, "object_initial.pose") from exc
    if system.exit_function(x0) <= 0.0:
        raise ScenarioError(f"{file}: object_initial.pose: expected a pose inside the allowed "
                            f"workspace (margin > stop_margin, |det J| > stop_det), got "
                            f"{init['pose']}", file=file, key="object_initial.pose",
                            expected="inside the workspace", got=init["pose"])
    return system, x0


def run_object_space(scenario: Scenario, progress: bool | None = None
                     ) -> dict[str, SimulationResult]:
    system, x0 = build_object_space(scenario)
    res = simulate_object_space(system, x0, settings_from(scenario.data["simulation"]), progress)
    return {"main": res}




_FIXED_STEP = {"euler": 0, "heun": 1, "rk4": 2}
_CHUNK_STEPS = 2000  # steps per compiled call: the recorder flushes and the clock runs between


def compiled_ctc_integrator(model: osm.ObjectSpaceModel, amplitude: float, omega: float,
                            center: tuple[float, float], theta: float, Kp: Any, Kv: Any
                            ) -> Any:
    """A replacement for :func:`flexdyn.sim.integrators.integrate` (same signature and
    contract) for the object-space model x = (X, Xd, W_in) (7,) under the computed-torque law
    following a circle, U = M_cr (Xdd_d + K_v (Xd_d - Xd) + K_p (X_d - X)) + c_cr + G_cr with
    X_d = (a sin(w t) + x_c, a cos(w t) + y_c, theta_d) (S0 eq. 26 and 33; Siciliano et al.,
    *Robotics: Modelling, Planning and Control*, 2009, sec. 8.5.2): every step, the law at
    every stage and every recorded row in compiled code
    (:func:`flexdyn.assembly.object_space_kernels.ctc_loop`).

    The system integrated must be that closed loop (e.g. the S0 study's ``SlowCTCSystem``);
    its channels are X, Xd, U, q, v, kinetic_energy, potential_energy, work_in, work_diss,
    workspace_margin, det_J, X_ref, tau (load distribution with zero internal wrench), f_o
    (grasp wrenches on the object), closure (|closure residual|, m and rad). Fixed-step
    methods (euler, heun, rk4) only: other settings fall through to ``integrate``.

    Parameters
    ----------
    model : ObjectSpaceModel
        Two standard planar 3R arms and the rigid object.
    amplitude, omega : float
        Circle radius a [m] and angular rate w [rad/s].
    center : (float, float)
        Circle centre (x_c, y_c) [m].
    theta : float
        Desired object angle theta_d [rad].
    Kp, Kv : array_like, shape (3,)
        Diagonal gains [1/s^2], [1/s].

    Returns
    -------
    callable or None
        ``integrator(system, x0, settings, progress=None) -> Trajectory``; None when an arm is
        not a standard planar 3R chain (no closed-form inverse kinematics).
    """
    packed = osm.compiled_model(model)
    if packed is None:
        return None
    spec, work = packed
    law = np.concatenate([[amplitude, omega, center[0], center[1], theta],
                          np.broadcast_to(np.asarray(Kp, dtype=float), 3),
                          np.broadcast_to(np.asarray(Kv, dtype=float), 3)])
    from flexdyn.assembly import object_space_kernels as osk

    row = osk.ROW

    def run(system: Any, x0: np.ndarray, settings: IntegratorSettings,
            progress: bool | None = None) -> Trajectory:
        method = _FIXED_STEP.get(settings.method)
        if method is None:
            return integrate(system, x0, settings, progress=progress)
        traj = new_trajectory()
        if traj.store is not None:
            traj.store.set_units(dict(system.units))
        x = np.array(x0, dtype=float)
        h, N, every = settings.dt, settings.n_steps, settings.record_every
        clock = np.array([0.0, h, settings.duration, settings.max_state])
        chunk = max(1, _CHUNK_STEPS // every) * every  # chunks end on recorded steps
        compiled0 = compile_seconds()
        start = time.perf_counter()
        k = 0
        status = osk.OK
        try:
            while True:
                nk = min(chunk, N - k)
                rows = np.empty((nk // every + 2, osk.ROW_WIDTH))
                done, nrow, status = osk.ctc_loop(spec, work, law, x, clock,
                                                  np.array([k, nk, N]), every, method, rows)
                ends = np.arange(k + 1, k + done + 1)
                ends = ends[(ends % every == 0) | (ends == N)]
                times = ([0.0] if k == 0 else []) + [j * h if j < N else settings.duration
                                                     for j in ends]
                r = rows[:nrow]
                chans = {name: (r[:, a:b] if b - a > 1 else r[:, a]).copy()
                         for name, (a, b) in row.items()}
                chans["work_diss"] = np.zeros(nrow)
                traj.record_rows(times[:nrow], np.concatenate([r[:, 0:6], r[:, 23:24]], axis=1),
                                 chans)
                k += done
                if status != osk.OK or k >= N:
                    break
            if status == osk.DIVERGED:
                tf = (k + 1) * h if k + 1 < N else settings.duration
                raise SimulationDivergedError(
                    f"simulation diverged at t = {tf:.6g} s: state non-finite or |x|_inf above "
                    f"the divergence limit {settings.max_state:.3g}", t=tf, trajectory=traj)
            if status == osk.SINGULAR:
                raise SingularConfigurationError(
                    f"object-space model: expected |det J_i| >= {model.det_tol:g} for both "
                    f"arms, got |det J| = {np.abs(work.dets).tolist()} at t = {k * h:.6g} s",
                    expected=model.det_tol, got=np.abs(work.dets).tolist())
            if status == osk.UNREACHABLE:
                raise UnreachablePoseError(
                    f"object-space model: a grasp left its arm's reach at t = {k * h:.6g} s "
                    f"(workspace margin {float(work.margin[0]):.3g} m)",
                    expected="inside the workspace", got=float(work.margin[0]))
        except FlexdynError as exc:
            if isinstance(exc, SimulationDivergedError) or traj.n_total == 0:
                raise
            raise SimulationDivergedError(f"simulation stopped at t = {k * h:.6g} s: "
                                          f"{type(exc).__name__}: {exc}", t=k * h,
                                          trajectory=traj, status="failed") from exc
        finally:
            traj.compile_time_s = compile_seconds(install=False) - compiled0
            traj.wall_time_s = time.perf_counter() - start - traj.compile_time_s
            traj.flush()
            n_rhs = {0: 1, 1: 2, 2: 4}[method] * k
            traj.n_rhs = n_rhs
            traj.stats = {"steps": k, "rhs_calls": n_rhs,
                          "rhs_calls_per_step": n_rhs / max(k, 1), "compiled_loop": 1}
        return traj

    return run


def plot_object_pose(out_dir: Path, scenario: Scenario, results: dict[str, SimulationResult],
                     file: str | Path | None = None) -> list[Path]:
    """One PNG per case: x0, y0, theta vs time, with the ``[object_reference]`` ranges drawn as
    bands over [0, range_window] and the exit time marked. ``file`` overrides the name of the
    (single-case) figure. Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexdyn.scenario.plots import save_figure

    ref = scenario.data.get("object_reference", {})
    window = scenario.data.get("object_space", {}).get("range_window", 1.5)
    files = []
    for case, r in results.items():
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7.5, 6.5))
        X = r["X"]
        t_exit = r.metrics.get("left_workspace_at_s")
        for k, (name, unit) in enumerate((("x0", "m"), ("y0", "m"), ("theta", "rad"))):
            ax = axes[k]
            ax.plot(r.t, X[:, k], color="C0", label="flexdyn (slow model)")
            if name in ref:
                lo, hi = ref[name]
                ax.fill_between([0.0, window], [lo, lo], [hi, hi], color="C1", alpha=0.25,
                                label=f"{ref.get('label', 'reference')} range")
            if t_exit is not None:
                ax.axvline(t_exit, color="C3", ls="--", lw=1.0, label="leaves workspace")
            ax.set_ylabel(f"{name} [{unit}]")
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=7, loc="best")
        axes[-1].set_xlabel("t [s]")
        axes[-1].set_xlim(0.0, max(window, float(r.t[-1])))
        fig.suptitle(f"{scenario.name} / {case}: object pose (U = "
                     f"{', '.join(f'{u:g}' for u in scenario.data['object_input']['force'])})",
                     fontsize=10)
        save_figure(fig, Path(file) if (file is not None and len(results) == 1) else (
            Path(out_dir) / f"{case}_object_pose.png"), files)
    return files


register_runner("object-space", run_object_space, plotter=plot_object_pose)
