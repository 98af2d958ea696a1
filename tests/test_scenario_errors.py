"""Bad scenario files: each gives exit status 2 and a one-line error that names the key or the
file (at least 15 cases, one test each)."""

from __future__ import annotations

from pathlib import Path

import pytest

from flexdyn.cli import main

GOOD = """
[scenario]
name = "tiny"
kind = "arm"

[world]
gravity = [0.0, -9.81, 0.0]

[[robots]]
name = "arm"
urdf = "s0_arm"
ee_frame = "ee"
q0 = [0.0, 0.0, 0.0]

[[inputs]]
robot = "arm"
joint = 0
kind = "torque"
profile = "constant"
value = 1.0

[simulation]
integrator = "rk4"
dt = 0.01
duration = 0.05

[outputs]
frames = ["ee"]
plots = false
"""

# (case id, text to replace in GOOD, replacement, expected substring of the error: the key)
CASES = [
    ("unknown_top_key", "[world]", "[wrold]", "wrold"),
    ("unknown_robot_key", 'ee_frame = "ee"', 'ee_frmae = "ee"', "robots[0].ee_frmae"),
    ("unknown_sim_key", "dt = 0.01", "step = 0.01", "simulation.step"),
    ("wrong_type_duration", "duration = 0.05", 'duration = "ten"', "simulation.duration"),
    ("wrong_type_q0", "q0 = [0.0, 0.0, 0.0]", 'q0 = "zero"', "robots[0].q0"),
    ("missing_urdf_file", 'urdf = "s0_arm"', 'urdf = "/nonexistent/arm.urdf"', "robots[0].urdf"),
    ("unknown_robot_name", 'urdf = "s0_arm"', 'urdf = "no_such_robot"', "robots[0].urdf"),
    ("unknown_ee_frame", 'ee_frame = "ee"', 'ee_frame = "hand"', "robots[0].ee_frame"),
    ("unknown_output_frame", 'frames = ["ee"]', 'frames = ["tool"]', "outputs.frames[0]"),
    ("negative_step", "dt = 0.01", "dt = -0.01", "simulation.dt"),
    ("negative_duration", "duration = 0.05", "duration = -1.0", "simulation.duration"),
    ("nan_initial_state", "q0 = [0.0, 0.0, 0.0]", "q0 = [nan, 0.0, 0.0]", "robots[0].q0[0]"),
    ("wrong_length_q0", "q0 = [0.0, 0.0, 0.0]", "q0 = [0.0, 0.0]", "robots[0].q0"),
    ("unknown_integrator", 'integrator = "rk4"', 'integrator = "rk45"', "simulation.integrator"),
    ("missing_simulation", "[simulation]", "[sim]", "sim"),
    ("missing_required_duration", "duration = 0.05", "", "simulation.duration"),
    ("input_unknown_robot", 'robot = "arm"', 'robot = "left"', "inputs[0].robot"),
    ("input_joint_out_of_range", "joint = 0", "joint = 7", "inputs[0].joint"),
    ("input_unknown_joint_name", "joint = 0", 'joint = "elbow"', "inputs[0].joint"),
    ("input_key_of_other_profile", "value = 1.0", "value = 1.0\namplitude = 2.0",
     "inputs[0].amplitude"),
    ("input_motion_profile_for_torque", 'profile = "constant"', 'profile = "cycloidal"',
     "inputs[0].profile"),
    ("input_missing_profile_key", "value = 1.0", "", "inputs[0].value"),
    ("negative_damping", 'ee_frame = "ee"', 'ee_frame = "ee"\ndamping = -0.5',
     "robots[0].damping"),
    ("damping_wrong_length", 'ee_frame = "ee"', 'ee_frame = "ee"\ndamping = [0.1, 0.1]',
     "robots[0].damping"),
    ("unsafe_scenario_name", 'name = "tiny"', 'name = "../../elsewhere"', "scenario.name"),
    ("gravity_wrong_length", "gravity = [0.0, -9.81, 0.0]", "gravity = [0.0, -9.81]",
     "world.gravity"),
    ("invalid_toml", "[world]", "[world", "not valid TOML"),
    ("unknown_kind", 'kind = "arm"', 'kind = "boat"', "scenario.kind"),
]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


def test_good_scenario_runs(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = write(tmp_path, GOOD)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    assert (tmp_path / "out" / "metrics.json").is_file()


@pytest.mark.parametrize(("old", "new", "key"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_scenario_exit_2_names_key(tmp_path: Path, capsys: pytest.CaptureFixture, old: str,
                                       new: str, key: str) -> None:
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    status = main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert key in lines[0], lines[0]
    assert str(path) in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_missing_scenario_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    missing = tmp_path / "nowhere.toml"
    assert main(["run", str(missing)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(missing) in err


def test_unknown_key_lists_valid_keys(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = write(tmp_path, GOOD.replace("dt = 0.01", "step = 0.01"))
    main(["run", str(path)])
    err = capsys.readouterr().err
    for valid in ("dt", "duration", "integrator", "output_dt", "rtol", "atol"):
        assert valid in err


def test_unknown_shipped_name_lists_scenarios(capsys: pytest.CaptureFixture) -> None:
    assert main(["run", "no-such-scenario"]) == 2
    assert "s0-arm-swing" in capsys.readouterr().err


def test_errors_are_builtin_subclasses() -> None:
    from flexdyn import errors as E

    leaves = {E.ShapeError: ValueError, E.NonPhysicalError: ValueError,
              E.UnknownFrameError: KeyError, E.UnknownRobotError: KeyError,
              E.UnreachablePoseError: ValueError, E.SingularConfigurationError: ArithmeticError,
              E.ScenarioError: ValueError, E.UnknownKeyError: KeyError,
              E.SimulationDivergedError: FloatingPointError}
    for cls, builtin in leaves.items():
        assert issubclass(cls, E.FlexdynError) and issubclass(cls, builtin)
        err = cls("thing: expected 3, got 4", expected=3, got=4)
        assert str(err) == "thing: expected 3, got 4" and err.expected == 3 and err.got == 4


def test_out_is_a_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = write(tmp_path, GOOD)
    (tmp_path / "taken").write_text("not a directory")
    assert main(["run", str(path), "--out", str(tmp_path / "taken"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "OutputError" in err and "taken" in err


def test_own_urdf_relative_to_scenario_and_rerun(tmp_path: Path) -> None:
    """A scenario next to its own URDF runs from any directory, and its resolved scenario.toml
    reruns from anywhere (the path is stored absolute)."""
    import os
    import shutil

    from flexdyn.urdf import URDF_DIR

    folder = tmp_path / "proj"
    folder.mkdir()
    shutil.copy(URDF_DIR / "s0_arm.urdf", folder / "myarm.urdf")
    (folder / "sc.toml").write_text(GOOD.replace('urdf = "s0_arm"', 'urdf = "myarm.urdf"'))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    cwd = os.getcwd()
    try:
        os.chdir(elsewhere)
        assert main(["run", str(folder / "sc.toml"), "--out", "o1", "--no-progress"]) == 0
        assert main(["run", "o1/scenario.toml", "--out", "o2", "--no-progress"]) == 0
    finally:
        os.chdir(cwd)
    assert str(folder / "myarm.urdf") in (elsewhere / "o1/scenario.toml").read_text()


@pytest.mark.parametrize("name", ["s1", "s3"])
def test_control_period_not_a_multiple_of_the_step(name: str) -> None:
    """Sampled studies: [name] control_dt must be k * simulation.dt (shared check)."""
    from flexdyn.errors import ScenarioError
    from flexdyn.scenario.loader import load_scenario
    from flexdyn.scenario.runner import RUNNERS

    sc = load_scenario(name)
    sc.data[name]["control_dt"] = 1.5 * sc.data["simulation"]["dt"]
    with pytest.raises(ScenarioError, match=rf"{name}\.control_dt: expected a multiple"):
        RUNNERS[sc.data["scenario"]["kind"]](sc, progress=False)
