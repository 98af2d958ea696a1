"""The bad-input catalogue: URDFs, scenario file values, command-line arguments of ``run`` and
``modes``, and the Python API. Every command-line case exits with status 2 and one line on stderr
naming the file and key (or the argument), without a traceback, and leaves an existing good
output folder untouched; every API case raises a named flexdyn error whose one-line message
names the argument."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexdyn.cli import main
from flexdyn.errors import FlexdynError
from flexdyn.rigid import arm as A
from flexdyn.rigid.robots import load_arm
from flexdyn.rigid.urdf_check import check_inertia_matrix
from flexdyn.scenario.loader import shipped_dir


def _shipped(name: str, duration: float) -> str:
    text = (shipped_dir() / f"{name}.toml").read_text()
    text = re.sub(r"(?m)^duration = .*$", f"duration = {duration}", text)
    return re.sub(r"(?m)^plots = true", "plots = false", text)


ARM = _shipped("s0-arm-swing", 0.02)
# s0-passive extends the base file holding S0's arms, layout, beam and grips: a bad value is
# written into a copy of whichever of the two files holds the text it replaces
ASM = (_shipped("s0-passive", 0.002), (shipped_dir() / "_s0-system.toml").read_text())
S1 = _shipped("s1", 0.01)
S0 = _shipped("s0", 0.01)
S3 = _shipped("s3", 0.01)
SMART = _shipped("smart-cantilever", 0.01)


def _good_folder(tmp_path: Path) -> tuple[Path, dict[str, bytes]]:
    """An output folder holding an earlier good run (what a bad run must leave alone)."""
    good = tmp_path / "good"
    good.mkdir()
    (good / "metrics.json").write_text('{"scenario": "earlier", "cases": {}}\n')
    (good / "q.png").write_bytes(b"\x89PNG earlier plot")
    return good, _snapshot(good)


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _run_bad(argv: list[str], capsys: pytest.CaptureFixture) -> tuple[int, str]:
    capsys.readouterr()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    captured = capsys.readouterr()
    return code, captured.err


def _assert_one_line(err: str, *parts: str) -> None:
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for part in parts:
        assert part in lines[0], (part, lines[0])


# --------------------------------------------------------------------------------------------
# URDF files given to a scenario
# --------------------------------------------------------------------------------------------
def _s0_text() -> str:
    from flexdyn.urdf import URDF_DIR

    return (Path(URDF_DIR) / "s0_arm.urdf").read_text()


URDF_CASES = [
    # (id, function of the s0_arm text -> bad text, parts of the message)
    ("empty", lambda s: "", ["empty"]),
    ("not_xml", lambda s: "robot: s0", ["XML"]),
    ("truncated", lambda s: s[: len(s) * 2 // 3], ["truncated"]),
    ("not_a_urdf", lambda s: "<sdf version='1.6'><model name='x'/></sdf>", ["<robot>", "sdf"]),
    ("nan_mass", lambda s: s.replace('<mass value="1.04"/>', '<mass value="NaN"/>'),
     ["link 'link2'", "inertial/mass"]),
    ("negative_mass", lambda s: s.replace('<mass value="0.13"/>', '<mass value="-0.13"/>'),
     ["link 'link3'", "inertial/mass"]),
    ("negative_inertia", lambda s: s.replace('izz="9.38e-3"', 'izz="-9.38e-3"'),
     ["link 'link2'", "positive semi-definite"]),
    ("axis_not_unit", lambda s: s.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 2"/>', 1),
     ["joint 'joint1'", "axis"]),
    ("lower_above_upper", lambda s: s.replace('lower="-3.141592653589793"', 'lower="4.0"', 1),
     ["joint 'joint1'", "limit"]),
    ("all_massless", lambda s: re.sub(r'<mass value="[^"]*"/>', '<mass value="0"/>',
                                      re.sub(r'i(xx|yy|zz)="[^"]*"', r'i\1="0"', s)),
     ["massless"]),
    ("joint_moves_nothing", lambda s: s.replace('<mass value="0.13"/>', '<mass value="0"/>')
     .replace('ixx="8.15e-7"', 'ixx="0"').replace('iyy="8.15e-5" iyz="0" izz="8.15e-5"',
                                                   'iyy="0" iyz="0" izz="0"'),
     ["M(q_neutral)", "positive definite"]),
    ("unknown_child_link", lambda s: s.replace('<child link="link3"/>', '<child link="link9"/>'),
     ["joint 'joint3'", "child link", "link9"]),
]


@pytest.mark.parametrize("case", URDF_CASES, ids=[c[0] for c in URDF_CASES])
def test_bad_urdf_in_a_scenario(tmp_path: Path, capsys: pytest.CaptureFixture,
                                case: tuple) -> None:
    cid, mutate, parts = case
    text = _s0_text()
    bad = mutate(text)
    assert bad != text, cid
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(bad)
    scenario = tmp_path / "swing.toml"
    scenario.write_text(ARM.replace('urdf = "s0_arm"', f'urdf = "{urdf}"'))
    good, before = _good_folder(tmp_path)
    code, err = _run_bad(["run", str(scenario), "--out", str(good), "--no-progress"], capsys)
    assert code == 2, err
    _assert_one_line(err, str(scenario), "robots[0].urdf", str(urdf), *parts)
    assert _snapshot(good) == before


# --------------------------------------------------------------------------------------------
# scenario file values
# --------------------------------------------------------------------------------------------
def _sub(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


_LEFT_Q0 = "q0 = [1.956, -1.612, -0.345]   # IK seed (elbow up)"
_PD = '\n[[controllers]]\nrobot = "left"\nkp = 20.0\nkd = 0.5\n'
_SINGULAR_Y = repr(float(np.sqrt(0.56**2 - 0.145**2) - 0.26))  # wrist at l1 + l2: elbow straight

SCENARIO_CASES = [
    # (id, template, old, new, key the message names, more parts)
    ("arm_gravity_nan", ARM, "gravity = [0.0, -9.81, 0.0]", "gravity = [0.0, nan, 0.0]",
     "world.gravity[1]", ["finite"]),
    ("arm_rtol_above_one", ARM, 'integrator = "rk4"', 'integrator = "adaptive"\nrtol = 2.0',
     "simulation.rtol", ["(0, 1)"]),
    ("arm_base_rpy_inf", ARM, "rpy = [0.0, 0.0, 0.0]", "rpy = [0.0, inf, 0.0]",
     "robots[0].base.rpy[1]", ["finite"]),
    ("asm_duplicate_robot_name", ASM, 'name = "right"', 'name = "left"', "robots[1].name",
     ["already", "robots[0]"]),
    ("asm_beam_named_like_a_robot", ASM, 'name = "beam"', 'name = "right"', "beams[0].name",
     ["already"]),
    ("asm_unknown_arm_frame", ASM, 'point1 = "ee"', 'point1 = "hand"', "attachments[0].point1",
     ["hand"]),
    ("asm_unknown_beam_point", ASM, 'point2 = "right"', 'point2 = "middle"',
     "attachments[1].point2", ["middle"]),
    ("asm_too_many_modes", ASM, "modes = 2\nelements = 16", "modes = 5\nelements = 2",
     "beams[0].modes", ["at most", "elements"]),
    ("asm_zero_modes", ASM, "modes = 2", "modes = 0", "beams[0].modes", ["1..1000"]),
    ("asm_huge_mesh", ASM, "elements = 16", "elements = 100000", "beams[0].elements",
     ["1..1000"]),
    ("asm_two_controllers_one_arm", ASM, "[simulation]", _PD + _PD + "\n[simulation]",
     "controllers[1].robot", ["combine"]),
    ("asm_rate_not_whole_steps", ASM, "[simulation]",
     _PD + "rate_hz = 3000.0\n\n[simulation]", "controllers[0].rate_hz", ["whole number"]),
    ("asm_rate_with_adaptive",
     (ASM[0].replace('integrator = "rk4"', 'integrator = "adaptive"'), ASM[1]),
     "[simulation]", _PD + "rate_hz = 1000.0\n\n[simulation]", "controllers[0].rate_hz",
     ["adaptive"]),
    ("asm_negative_gain", ASM, "[simulation]", _PD.replace("kp = 20.0", "kp = -20.0")
     + "\n[simulation]", "controllers[0].kp", [">= 0"]),
    ("asm_negative_reference_frequency", ASM, "[simulation]", _PD + "frequency = -1.0\n"
     "\n[simulation]", "controllers[0].frequency", [">= 0"]),
    ("asm_unknown_combine", ASM, "[simulation]", _PD + 'combine = "max"\n\n[simulation]',
     "controllers[0].combine", ["sum"]),
    ("asm_wrench_ends_before_it_starts", ASM, "[simulation]",
     '\n[[wrenches]]\nbody = "beam"\npoint = "mid"\nforce = [0.0, 1.0]\nt_start = 0.5\n'
     "t_end = 0.1\n\n[simulation]", "wrenches[0].t_end", ["after t_start"]),
    ("asm_wrench_before_time_zero", ASM, "[simulation]",
     '\n[[wrenches]]\nbody = "beam"\npoint = "mid"\nforce = [0.0, 1.0]\nt_start = -1.0\n'
     "\n[simulation]", "wrenches[0].t_start", [">= 0"]),
    ("asm_singular_start", ASM, "pose = [0.0, 0.1, 0.0]", f"pose = [0.0, {_SINGULAR_Y}, 0.0]",
     "attachments[0] (initial pose)", ["non-singular", "stretched"]),
    ("asm_q0_wrong_length", ASM, _LEFT_Q0, "q0 = [1.956, -1.612, -0.345, 0.0]",
     "robots[0].q0", ["3 values", "got 4"]),
    ("asm_locked_unknown_joint", ASM, _LEFT_Q0, _LEFT_Q0 + '\nlocked_joints = ["finger"]',
     "robots[0].locked_joints", ["finger"]),
    ("s1_negative_lqr_grid", S1, "lqr_grid = 180", "lqr_grid = -1", "s1.lqr_grid",
     ["0..100000"]),
    ("s1_zero_modes", S1, "n_modes = 2 ", "n_modes = 0 ", "s1.n_modes", ["1..226"]),
    ("s0_negative_kp", S0, "Kp = [900.0, 900.0, 900.0]", "Kp = [900.0, -900.0, 900.0]",
     "s0_study.Kp", ["> 0"]),
    ("s0_zero_kv", S0, "Kv = [60.0, 60.0, 60.0]", "Kv = [60.0, 0.0, 60.0]", "s0_study.Kv",
     ["> 0"]),
    ("s3_zero_kf", S3, "k_f = [3.5, 2.8, 1.0]", "k_f = [3.5, 0.0, 1.0]", "s3.k_f", ["> 0"]),
    ("s3_negative_seed", S3, "noise_seed = 3", "noise_seed = -3", "s3.noise_seed", [">= 0"]),
    ("smart_negative_patch_thickness", SMART, "thickness = 0.25e-3", "thickness = -0.25e-3",
     "piezo[0].thickness", ["> 0"]),
    ("smart_patch_outside_the_beam", SMART, "x2 = 0.06 ", "x2 = 0.35 ", "piezo[0].x2",
     ["inside the beam", "0.3"]),
    ("smart_zero_voltage_limit", SMART, "voltage_limit = 150.0", "voltage_limit = 0.0",
     "piezo[0].voltage_limit", ["> 0"]),
    ("smart_negative_loss_factor", SMART, "loss_factor = 0.6", "loss_factor = -0.6",
     "layers[0].loss_factor", ["> 0"]),
    ("smart_negative_layer_thickness", SMART, "thickness = 0.003 ", "thickness = -0.003 ",
     "layers[0].thickness", ["> 0"]),
    ("smart_layer_outside_the_beam", SMART, "x2 = 0.30", "x2 = 0.45", "layers[0].x2",
     ["inside the beam"]),
    ("smart_layer_under_the_patch", SMART, "x1 = 0.08              # m: clear of the pair",
     "x1 = 0.05", "layers[0].x1", ["not under piezo[0]"]),
    ("smart_constrained_layer_missing_core", SMART, "core_thickness = 0.25e-3", "",
     "layers[1].core_thickness", ["required by kind 'constrained'"]),
    ("smart_user_material_without_permittivity", SMART, 'material = "PZT-5H"',
     'material = "user"\nE = 6.0e10\nd31 = -1.9e-10\ndensity = 7700.0', "piezo[0].eps33",
     ["required by material 'user'"]),
    ("smart_dvf_gain_and_zeta", SMART, "added_zeta = 0.01", "added_zeta = 0.01\ngain = 1.0",
     "controllers[0].gain", ["exactly one of gain, added_zeta"]),
    ("smart_joint_pd_key_on_dvf", SMART, "added_zeta = 0.01", "added_zeta = 0.01\nkp = 1.0",
     "controllers[0].kp", ["no 'kp' for kind 'dvf'"]),
    ("smart_zero_voltage_limit_on_a_law", SMART, "added_zeta = 0.01",
     "added_zeta = 0.01\nvoltage_limit = 0.0", "controllers[0].voltage_limit", ["> 0"]),
    ("smart_case_unknown_controller", SMART, 'controller = "ppf"', 'controller = "pff"',
     "cases[2].controller", ["pff"]),
    ("smart_lqg_more_design_modes_than_modes", SMART, "n_design = 3", "n_design = 9",
     "controllers[2].n_design", ["at most smart_beam.modes"]),
    ("smart_supported_tip", SMART, 'bc = "clamped-free"', 'bc = "clamped-clamped"',
     "smart_beam.bc", ["clamped-free", "clamped-clamped"]),
    ("asm_active_damping_law", ASM, "[simulation]",
     '\n[[controllers]]\nname = "d"\nkind = "dvf"\ngain = 1.0\n\n[simulation]',
     "controllers[0].kind", ["joint-pd"]),
    ("asm_piezo_patch_on_an_assembly_beam", ASM, "[simulation]",
     '\n[[piezo]]\nname = "p"\nbeam = "beam"\nx1 = 0.1\nx2 = 0.2\nthickness = 1e-4\n'
     'width = 0.01\n\n[simulation]', "piezo", ["smart-beam"]),
    ("asm_joint_pd_without_kp", ASM, "[simulation]",
     '\n[[controllers]]\nrobot = "left"\nkd = 0.5\n\n[simulation]', "controllers[0].kp",
     ["required by kind 'joint-pd'"]),
]


@pytest.mark.parametrize("case", SCENARIO_CASES, ids=[c[0] for c in SCENARIO_CASES])
def test_bad_scenario_value(tmp_path: Path, capsys: pytest.CaptureFixture, case: tuple) -> None:
    cid, template, old, new, key, parts = case
    scenario = tmp_path / f"{cid}.toml"
    if isinstance(template, tuple):  # (file, its base): the base copied beside it
        child, base = template
        base_path = tmp_path / "_base.toml"
        if old in child:
            child = _sub(child, old, new)
        else:
            base = _sub(base, old, new)
        base_path.write_text(base)
        scenario.write_text(child.replace('extends = "_s0-system"', 'extends = "_base.toml"'))
    else:
        scenario.write_text(_sub(template, old, new))
    good, before = _good_folder(tmp_path)
    code, err = _run_bad(["run", str(scenario), "--out", str(good), "--no-progress"], capsys)
    assert code == 2, err
    _assert_one_line(err, str(scenario), key, *parts)
    assert _snapshot(good) == before


# --------------------------------------------------------------------------------------------
# command-line arguments
# --------------------------------------------------------------------------------------------
_BEAM = ["--length", "1", "--EI", "100", "--rhoA", "2"]

CLI_CASES = [
    # (id, argv after "flexdyn", the argument the message names, more parts)
    ("modes_n_beyond_overflow", ["modes", *_BEAM, "--n", "227"], "--n", ["at most 226"]),
    ("modes_n_zero", ["modes", *_BEAM, "--n", "0"], "--n", [">= 1"]),
    ("modes_n_negative", ["modes", *_BEAM, "--n", "-3"], "--n", ["got -3"]),
    ("modes_n_not_int", ["modes", *_BEAM, "--n", "four"], "--n", ["invalid int"]),
    ("modes_enormous_length", ["modes", "--length", "1e200", "--EI", "100", "--rhoA", "2"],
     "--length", ["1e+200"]),
    ("modes_tiny_length", ["modes", "--length", "1e-200", "--EI", "100", "--rhoA", "2"],
     "--length", ["1e-200"]),
    ("modes_negative_length", ["modes", "--length", "-1", "--EI", "100", "--rhoA", "2"],
     "--length", ["> 0"]),
    ("modes_nan_length", ["modes", "--length", "nan", "--EI", "100", "--rhoA", "2"],
     "--length", ["nan"]),
    ("modes_fem_zero_elements", ["modes", *_BEAM, "--method", "fem", "--elements", "0"],
     "--elements", ["1..1000"]),
    ("modes_fem_huge_mesh", ["modes", *_BEAM, "--method", "fem", "--elements", "100000"],
     "--elements", ["1..1000"]),
    ("modes_fem_more_modes_than_mesh", ["modes", *_BEAM, "--method", "fem", "--elements", "4",
                                        "--n", "20"], "--n", ["--elements"]),
    ("modes_fem_one_clamped_clamped_element", ["modes", *_BEAM, "--method", "fem",
                                               "--elements", "1", "--bc", "clamped-clamped",
                                               "--n", "1"], "--n", ["more --elements"]),
    ("modes_unknown_bc", ["modes", *_BEAM, "--bc", "sideways"], "sideways", ["clamped-free"]),
    ("modes_bad_section", ["modes", "--length", "1", "--E", "7e10", "--rho", "2700",
                           "--section", "rect:axb"], "rect:axb", []),
    ("modes_both_beam_forms", ["modes", *_BEAM, "--E", "7e10"], "--E", ["--EI"]),
    ("modes_negative_tip_mass", ["modes", *_BEAM, "--tip-mass", "-1"], "--tip-mass", [">= 0"]),
    ("run_missing_file", ["run", "nowhere/none.toml"], "nowhere/none.toml", ["not found"]),
    ("run_unknown_name", ["run", "no-such-scenario"], "no-such-scenario", ["s0-arm-swing"]),
    ("run_unknown_option", ["run", "s0-arm-swing", "--speed", "2"], "--speed", []),
]


@pytest.mark.parametrize("case", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_bad_command_line(tmp_path: Path, capsys: pytest.CaptureFixture, case: tuple,
                          monkeypatch: pytest.MonkeyPatch) -> None:
    cid, argv, arg, parts = case
    monkeypatch.chdir(tmp_path)
    good, before = _good_folder(tmp_path)
    json_path = good / "metrics.json"
    if argv[0] == "modes":
        argv = [*argv, "--json", str(json_path)]
    else:
        argv = [*argv, "--out", str(good)]
    code, err = _run_bad(argv, capsys)
    assert code == 2, (cid, err)
    _assert_one_line(err, arg, *parts)
    assert _snapshot(good) == before


# --------------------------------------------------------------------------------------------
# Python API
# --------------------------------------------------------------------------------------------
def _massless_model() -> pin.Model:
    model = load_arm("s0_arm").model.copy()
    for j in range(1, model.njoints):
        model.inertias[j] = pin.Inertia.Zero()
    return model


@pytest.fixture(scope="module")
def arms() -> dict:
    s0, ur5, panda = load_arm("s0_arm"), load_arm("ur5"), load_arm("panda")
    return {"s0": (s0, s0.create_data()), "ur5": (ur5, ur5.create_data()),
            "panda": (panda, panda.create_data())}


API_CASES = [
    # (id, call(arms, tmp_path), substring naming the argument)
    ("load_unknown_robot", lambda a, p: load_arm("no_such_arm"), "no_such_arm"),
    ("load_not_xml", lambda a, p: load_arm(_file(p, "x.urdf", "{ not xml")), "x.urdf"),
    ("load_unknown_locked_joint", lambda a, p: load_arm("panda", locked_joints=["thumb"]),
     "locked_joints"),
    ("load_q_lock_wrong_length", lambda a, p: load_arm("panda", q_lock=np.zeros(7)), "q_lock"),
    ("load_unknown_ee_frame", lambda a, p: load_arm("ur5", ee_frame="hand"), "ee_frame"),
    ("arm_model_massless", lambda a, p: A.ArmModel(_massless_model(), name="hollow"),
     "massless"),
    ("reduce_q_wrong_length", lambda a, p: A.reduce_configuration(a["panda"][0], np.zeros(8)),
     "q0"),
    ("reduce_q_complex", lambda a, p: A.reduce_configuration(a["panda"][0], np.zeros(7) + 1j),
     "q0"),
    ("mass_matrix_complex_q", lambda a, p: A.mass_matrix(*a["ur5"], np.ones(6) * (1 + 1j)),
     "q"),
    ("mass_matrix_nan_q", lambda a, p: A.mass_matrix(*a["ur5"], np.r_[np.nan, np.zeros(5)]),
     "q"),
    ("nle_wrong_shape_v", lambda a, p: A.nle(*a["s0"], np.zeros(3), np.zeros(4)), "v"),
    ("planar_pose_of_ur5", lambda a, p: A.planar_pose(*a["ur5"], np.zeros(6), "tool0"),
     "planar"),
    ("jacobian_unknown_frame", lambda a, p: A.frame_jacobian(*a["s0"], np.zeros(3), "hand"),
     "hand"),
    ("inertia_asymmetric", lambda a, p: check_inertia_matrix(
        np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), "inertia"), "symmetric"),
]


def _file(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("case", API_CASES, ids=[c[0] for c in API_CASES])
def test_bad_python_api_call(tmp_path: Path, arms: dict, case: tuple) -> None:
    cid, call, part = case
    with pytest.raises(FlexdynError) as exc:
        call(arms, tmp_path)
    msg = str(exc.value)
    assert "\n" not in msg and part in msg and "expected" in msg, (cid, msg)
