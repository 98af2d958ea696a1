"""``flexdyn list`` / ``flexdyn run`` contract on the shipped ``s0-arm-swing`` scenario, and the
energy balance falling at RK4's order as the step is halved."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from flexdyn.cli import main
from flexdyn.scenario.loader import list_scenarios, loads_scenario
from flexdyn.scenario.runner import run_scenario
from helpers import run_cli
from tolerances import ENERGY_BALANCE_SWING, RK4_ORDER_RATIO


def test_list_prints_shipped_names(tmp_path: Path) -> None:
    proc = run_cli(["list"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    names = proc.stdout.split()
    assert "s0-arm-swing" in names and names == list_scenarios()


@pytest.fixture(scope="module")
def swing_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("swing") / "out"
    proc = run_cli(["run", "s0-arm-swing", "--out", str(out)], cwd=out.parent)
    assert proc.returncode == 0, proc.stderr
    return out


def test_swing_outputs(swing_out: Path) -> None:
    doc = json.loads((swing_out / "metrics.json").read_text())
    assert doc["scenario"] == "s0-arm-swing" and list(doc["cases"]) == ["main"]
    m = doc["cases"]["main"]
    assert m["energy_balance_rel"] < ENERGY_BALANCE_SWING
    assert m["simulated_time_s"] == pytest.approx(10.0)
    assert m["max_torque_ratio"] == 0.0  # no input torque at all
    with np.load(swing_out / "timeseries.npz") as ts:
        assert {"main/t", "main/q", "main/v", "main/tau", "main/kinetic_energy",
                "main/ee/position", "main/_units"} <= set(ts.files)
        assert ts["main/t"].shape == (10001,) and ts["main/q"].shape == (10001, 3)
        units = json.loads(str(ts["main/_units"]))
        assert units["q"] == "rad" and units["t"] == "s"
        # released at rest, stretched along +x: starts falling (y of the tip decreases)
        y = ts["main/ee/position"][:, 1]
        assert y[0] == pytest.approx(0.0, abs=1e-12) and y[100] < -1e-3
    for png in ("main_joints.png", "main_energy.png"):
        assert (swing_out / png).stat().st_size > 5000
    resolved = tomllib.loads((swing_out / "scenario.toml").read_text())
    assert resolved["simulation"]["integrator"] == "rk4" and resolved["simulation"]["dt"] == 1e-3


def test_resolved_scenario_reruns_identically(swing_out: Path, tmp_path: Path) -> None:
    text = (swing_out / "scenario.toml").read_text().replace("duration = 10.0", "duration = 0.2")
    (tmp_path / "again.toml").write_text(text)
    assert main(["run", str(tmp_path / "again.toml"), "--out", str(tmp_path / "o"),
                 "--no-progress"]) == 0
    with np.load(swing_out / "timeseries.npz") as a, np.load(tmp_path / "o/timeseries.npz") as b:
        n = len(b["main/t"])
        assert np.array_equal(a["main/q"][:n], b["main/q"])


def energy_error(dt: float) -> float:
    text = f"""
[scenario]
name = "order"
[world]
gravity = [0.0, -9.81, 0.0]
[[robots]]
name = "arm"
urdf = "s0_arm"
[simulation]
integrator = "rk4"
dt = {dt}
duration = 1.0
"""
    res = run_scenario(loads_scenario(text), progress=False)["main"]
    return res.metrics["energy_balance_rel"]


def test_energy_balance_falls_at_rk4_order() -> None:
    e = [energy_error(dt) for dt in (4e-3, 2e-3, 1e-3)]
    ratios = [e[0] / e[1], e[1] / e[2]]
    lo, hi = RK4_ORDER_RATIO
    assert all(lo < r < hi for r in ratios), (e, ratios)


def test_divergence_exit_1_keeps_partial(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A constant torque on the light last link with a coarse explicit Euler step blows up
    (about t = 0.38 s): status 1, the samples computed so far are written."""
    text = """
[scenario]
name = "blowup"
[[robots]]
name = "arm"
urdf = "s0_arm"
[[inputs]]
robot = "arm"
joint = 2
kind = "torque"
profile = "constant"
value = 1.0
[simulation]
integrator = "euler"
dt = 0.01
duration = 50.0
[outputs]
plots = false
"""
    path = tmp_path / "blowup.toml"
    path.write_text(text)
    status = main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"])
    assert status == 1
    assert "diverged" in capsys.readouterr().err
    doc = json.loads((tmp_path / "o/metrics.json").read_text())
    assert doc["cases"]["main"]["simulated_time_s"] < 50.0
    with np.load(tmp_path / "o/timeseries.npz") as ts:
        assert len(ts["main/t"]) > 20


def test_scenario_with_motion_and_torque_inputs(tmp_path: Path) -> None:
    """The full user path for inputs: a prescribed cycloidal hub motion and a sinusoidal torque,
    integrated adaptively; the balance counts the work of both."""
    text = """
[scenario]
name = "inputs"
[world]
gravity = [0.0, -9.81, 0.0]
[[robots]]
name = "arm"
urdf = "s0_arm"
[[inputs]]
robot = "arm"
joint = "joint1"
kind = "motion"
profile = "cycloidal"
rate = 1.5
ramp_time = 0.5
[[inputs]]
robot = "arm"
joint = 2
kind = "torque"
profile = "sinusoid"
amplitude = 0.2
frequency = 2.0
[simulation]
integrator = "adaptive"
dt = 0.01
duration = 1.0
rtol = 1e-10
atol = 1e-12
[outputs]
plots = false
"""
    res = run_scenario(loads_scenario(text), progress=False)["main"]
    assert res.metrics["energy_balance_rel"] < 1e-7
    assert res["q"][-1, 0] == pytest.approx(1.5 * (1.0 - 0.25), abs=1e-12)
    assert abs(res["work_in"][-1]) > 0.1


def test_static_case_metrics_are_null_and_suffixed(tmp_path: Path) -> None:
    """The S0 arm moves in x-y: with gravity along -z nothing moves, E_scale = 0 and the energy
    balance is JSON null (never NaN); every metric name carries a unit suffix or is known
    dimensionless."""
    text = """
[scenario]
name = "static"
[[robots]]
name = "arm"
urdf = "s0_arm"
[simulation]
duration = 0.1
[outputs]
plots = false
"""
    path = tmp_path / "static.toml"
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    raw = (tmp_path / "o/metrics.json").read_text()
    assert "NaN" not in raw
    m = json.loads(raw)["cases"]["main"]
    assert m["energy_balance_rel"] is None
    assert m.pop("status") == "ok" and m.pop("reason") in ("", None)  # the case record
    dimensionless = {"max_torque_ratio", "realtime_factor", "rhs_calls", "rhs_calls_per_step",
                     "jacobian_evals", "newton_iterations_mean"}  # counts
    suffixes = ("_m", "_rad", "_s", "_nm", "_n", "_hz", "_rel")
    assert all(k.endswith(suffixes) or k in dimensionless for k in m), sorted(m)


def test_run_writes_html_animation(tmp_path: Path) -> None:
    """``flexdyn run NAME --out DIR --html DIR/animation.html``."""
    import tomli_w

    from flexdyn.scenario.loader import load_scenario

    data = load_scenario("s0-passive").data
    data["simulation"]["duration"] = 0.01
    data["outputs"]["plots"] = False
    path = tmp_path / "short.toml"
    path.write_text(tomli_w.dumps(data))
    out = tmp_path / "out"
    proc = run_cli(["run", str(path), "--out", str(out), "--html", str(out / "animation.html")],
                   cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    html = (out / "animation.html").read_text()
    assert len(html) > 100_000 and "meshcat" in html.lower()
