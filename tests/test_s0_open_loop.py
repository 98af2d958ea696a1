"""S0 open-loop check on the slow (rigid-object) model: the shipped ``s0-open-loop`` scenario,
its runner ``kind = "object-space"`` and the stop on leaving the workspace."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import flexdyn.runners.object_space as osr  # registers kind "object-space" + tables
from flexdyn.assembly import object_space as osm
from flexdyn.scenario.loader import load_scenario, loads_scenario, shipped_dir
from flexdyn.scenario.runner import run_scenario
from flexdyn.sim.result import read_timeseries
from flexdyn.studies.s0.model import s0_model
from helpers import run_cli
from tolerances import EXIT_MARGIN_M, OBJECT_SPACE_ENERGY, POINT_JACOBIAN_FD

U_S0 = np.array([184.7, 41.7, 23.8])
X0 = np.array([0.0, 0.0, 0.1])
RANGE_KEYS = ("x0_min_m", "x0_max_m", "y0_min_m", "y0_max_m", "theta_min_rad", "theta_max_rad")
METRIC_KEYS = (*RANGE_KEYS, "left_workspace_at_s", "energy_balance_rel", "wall_time_s",
               "realtime_factor")


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("s0ol") / "out"
    proc = run_cli(["run", "s0-open-loop", "--out", str(out), "--no-progress"], cwd=out.parent)
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "metrics.json").read_text())["cases"]["main"], out


def test_cli_writes_the_named_metrics(cli_run: tuple[dict, Path]) -> None:
    m, out = cli_run
    for k in METRIC_KEYS:
        assert k in m, k
    res = read_timeseries(out / "timeseries.npz")["main"]
    X, t = res["X"], res.t
    # the ranges are those of the recorded pose (all samples: the run ends before 1.5 s)
    assert t[-1] < 1.5
    got = [m[k] for k in RANGE_KEYS]
    want = [X[:, 0].min(), X[:, 0].max(), X[:, 1].min(), X[:, 1].max(), X[:, 2].min(),
            X[:, 2].max()]
    assert got == pytest.approx(want, rel=0, abs=1e-15)
    # released at rest under U_crd: x0, y0, theta only grow (initial acceleration > 0 in each)
    assert m["x0_min_m"] == 0.0 and m["y0_min_m"] == 0.0 and m["theta_min_rad"] == 0.1
    assert m["x0_max_m"] > 0.1 and m["theta_max_rad"] > 0.3
    assert m["energy_balance_rel"] < OBJECT_SPACE_ENERGY
    assert m["wall_time_s"] > 0 and m["realtime_factor"] > 0
    assert (out / "scenario.toml").is_file()


def test_run_stops_cleanly_at_the_workspace_boundary(cli_run: tuple[dict, Path]) -> None:
    m, out = cli_run
    res = read_timeseries(out / "timeseries.npz")["main"]
    t_exit = m["left_workspace_at_s"]
    assert t_exit is not None and 0.05 < t_exit < 1.5
    assert res.t[-1] == pytest.approx(t_exit, rel=0, abs=1e-12)
    assert m["simulated_time_s"] == pytest.approx(t_exit, rel=0, abs=1e-12)
    margin = res["workspace_margin"]
    assert np.all(margin[:-1] > 1e-3)  # stop_margin of the scenario
    assert abs(margin[-1] - 1e-3) <= EXIT_MARGIN_M
    # the arms really close the chain along the run: FK of each arm = grasp pose
    model = s0_model()
    data = model.create_data()
    for k in range(0, len(res.t), 10):
        r = osm.closure_residual(model, data, res["q"][k], res["X"][k])
        assert np.abs(r).max() < 1e-12


def test_work_in_is_the_work_of_the_constant_force(cli_run: tuple[dict, Path]) -> None:
    _, out = cli_run
    res = read_timeseries(out / "timeseries.npz")["main"]
    # W_in is integrated as a state (U . Xd); for a constant world-frame U it equals U . (X - X0)
    w = res["work_in"]
    assert np.abs(w - (res["X"] - X0) @ U_S0).max() <= OBJECT_SPACE_ENERGY * np.abs(w).max()
    E = res["kinetic_energy"] + res["potential_energy"]
    assert np.abs(E - E[0] - w).max() <= OBJECT_SPACE_ENERGY * res["kinetic_energy"].max()


def _energies(model: osm.ObjectSpaceModel, X: np.ndarray, Xd: np.ndarray) -> tuple[float, float]:
    """T, V of the closed chain from Pinocchio's arm energies (independent of the M_cr / G_cr
    assembly): qd_i from the planar frame Jacobian J_i qd_i = R_i Xd."""
    data = model.create_data()
    q = osm.joint_configuration(model, data, X)
    c, s = math.cos(X[2]), math.sin(X[2])
    T = 0.5 * (model.mass * (Xd[0] ** 2 + Xd[1] ** 2) + model.inertia * Xd[2] ** 2)
    V = -model.mass * model.gravity[:2] @ X[:2]
    for i, arm in enumerate(model.arms):
        px, py = model.grasps[i].offset
        rx, ry = c * px - s * py, s * px + c * py
        e = np.array([Xd[0] - ry * Xd[2], Xd[1] + rx * Xd[2], Xd[2]])
        qi = q[3 * i:3 * i + 3]
        d = arm.model.createData()
        J = pin.computeFrameJacobian(arm.model, d, qi, arm.ee_frame_id,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 1, 5]]
        qd = np.linalg.solve(J, e)
        T += pin.computeKineticEnergy(arm.model, d, qi, qd)
        V += pin.computePotentialEnergy(arm.model, d, qi)
    return T, V


def test_initial_acceleration_independent_path() -> None:
    system, x0 = osr.build_object_space(load_scenario("s0-open-loop"))
    model = system.model
    a = system.rhs(0.0, x0)[3:6]
    # M_cr by polarisation of T(Xd) (T quadratic in Xd), G_cr = dV/dX by central differences
    E = np.eye(3)
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = (_energies(model, X0, E[i] + E[j])[0] - _energies(model, X0, E[i])[0]
                             - _energies(model, X0, E[j])[0])
    h = 1e-6
    G = np.array([(_energies(model, X0 + h * E[k], 0 * X0)[1]
                   - _energies(model, X0 - h * E[k], 0 * X0)[1]) / (2 * h) for k in range(3)])
    want = np.linalg.solve(M, U_S0 - G)  # c_cr = 0 at rest
    assert np.abs(a - want).max() <= POINT_JACOBIAN_FD * np.abs(want).max()
    # and the library's own M_cr^-1 (U - c - G) (same model, other entry point)
    lib = osm.object_accelerations(model, model.create_data(), X0, np.zeros(3), U_S0)
    assert np.abs(a - lib).max() <= 1e-12 * np.abs(lib).max()
    print(f"\nXdd(0) = {a} (m/s^2, m/s^2, rad/s^2); eig M_cr = {np.linalg.eigvalsh(M)}")


def _scenario_text(**repl: str) -> str:
    text = (shipped_dir() / "s0-open-loop.toml").read_text()
    for old, new in repl.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


def test_static_hold_never_leaves_and_window() -> None:
    """U = G_cr(X0): the object stays at rest, left_workspace_at_s is None, the ranges are the
    initial pose (and they only use t <= range_window)."""
    model = s0_model()
    data = model.create_data()
    G = [float(g) for g in osm.terms(model, data, X0, np.zeros(3))[2]]
    text = _scenario_text(**{"force = [184.7, 41.7, 23.8]": f"force = {G!r}",
                             "duration = 1.5": "duration = 0.2",
                             "range_window = 1.5": "range_window = 0.1"})
    res = run_scenario(loads_scenario(text, "hold.toml"), progress=False)["main"]
    m = res.metrics
    assert res.status == "ok" and m["left_workspace_at_s"] is None
    assert m["simulated_time_s"] == pytest.approx(0.2)
    assert np.abs(res["X"] - X0).max() < 1e-12
    assert [m[k] for k in RANGE_KEYS] == pytest.approx([0, 0, 0, 0, 0.1, 0.1], abs=1e-12)


def test_pose_ranges_window() -> None:
    t = np.linspace(0.0, 2.0, 201)
    X = np.stack([t, -t, 2 * t], axis=1)
    r = osr.pose_ranges(t, X, 1.5)
    assert r == pytest.approx({"x0_min_m": 0, "x0_max_m": 1.5, "y0_min_m": -1.5, "y0_max_m": 0,
                               "theta_min_rad": 0, "theta_max_rad": 3.0})


def test_pose_plot(tmp_path: Path) -> None:
    sc = load_scenario("s0-open-loop")
    results = run_scenario(sc, progress=False)
    files = osr.plot_object_pose(tmp_path, sc, results)
    assert files == [tmp_path / "main_object_pose.png"]
    assert files[0].stat().st_size > 10_000


@pytest.mark.parametrize(("old", "new", "key"), [
    ("force = [184.7, 41.7, 23.8]", "force = [184.7, 41.7]", "object_input.force"),
    ("[object_input]", "[object]\nmass = -0.68\n\n[object_input]", "object.mass"),
    ('elbows = ["up", "down"]', 'elbows = ["up", "sideways"]', "object_space.elbows"),
    ("pose = [0.0, 0.0, 0.1]", "pose = [2.0, 0.0, 0.1]", "object_initial.pose"),
])
def test_bad_input_exit_2(tmp_path: Path, old: str, new: str, key: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(_scenario_text(**{old: new}))
    proc = run_cli(["run", str(f), "--out", str(tmp_path / "out")], cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "ScenarioError" in lines[0] and key in lines[0] and "bad.toml" in lines[0]
