"""URDF validation before anything runs (flexdyn.rigid.urdf_check, load_arm), locked joints
(pin.buildReducedModel through load_arm / [[robots]] locked_joints), and the two Panda arms
carrying a tube with a 7-joint q0."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexdyn.cli import main
from flexdyn.errors import (
    NonPhysicalError,
    NotPlanarError,
    ShapeError,
    SingularConfigurationError,
    UnknownJointError,
    URDFError,
    URDFWarning,
)
from flexdyn.rigid import arm as A
from flexdyn.rigid.robots import ERD_ROBOTS, available_robots, load_arm, resolve_urdf
from flexdyn.rigid.urdf_check import check_inertia_matrix, check_model
from flexdyn.urdf import URDF_DIR
from tolerances import LOCKED_MODEL_REL

# Two revolute links about z; every test mutates one attribute of this text.
GOOD = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="l2">
    <inertial>
      <origin xyz="0.1 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="5e-4" iyz="0" izz="5e-4"/>
    </inertial>
  </link>
</robot>
"""
L2_INERTIA = '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="5e-4" iyz="0" izz="5e-4"/>'

# (id, old text, new text, substrings the message must hold: file is always checked)
BAD_URDFS = [
    ("empty", GOOD, "", ["empty"]),
    ("whitespace_only", GOOD, "  \n\n ", ["empty"]),
    ("not_xml", GOOD, "this is not a robot", ["XML"]),
    ("truncated", GOOD, GOOD[: len(GOOD) // 2], ["truncated"]),
    ("no_robot_element", GOOD, GOOD.replace("<robot", "<model").replace("</robot>", "</model>"),
     ["<robot>", "<model>"]),
    ("nan_mass", '<mass value="0.5"/>', '<mass value="nan"/>', ["'l2'", "inertial/mass"]),
    ("negative_mass", '<mass value="0.5"/>', '<mass value="-0.5"/>', ["'l2'", "inertial/mass"]),
    ("text_mass", '<mass value="0.5"/>', '<mass value="heavy"/>', ["'l2'", "inertial/mass"]),
    ("inf_inertia", 'izz="5e-4"/>', 'izz="inf"/>', ["'l2'", "inertial/inertia"]),
    ("negative_inertia", L2_INERTIA,
     '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="5e-4" iyz="0" izz="-5e-4"/>',
     ["'l2'", "positive semi-definite"]),
    ("indefinite_inertia", L2_INERTIA,
     '<inertia ixx="1e-4" ixy="1e-3" ixz="0" iyy="5e-4" iyz="0" izz="5e-4"/>',
     ["'l2'", "positive semi-definite"]),
    ("axis_not_unit", '<axis xyz="0 0 1"/>', '<axis xyz="0 0 1.5"/>', ["'j1'", "axis"]),
    ("axis_slightly_off", '<axis xyz="0 0 1"/>', '<axis xyz="0 0 1.000001"/>',
     ["'j1'", "axis"]),
    ("axis_nan", '<axis xyz="0 0 1"/>', '<axis xyz="0 nan 1"/>', ["'j1'", "axis"]),
    ("lower_above_upper", '<limit lower="-3" upper="3"', '<limit lower="2" upper="1"',
     ["'j1'", "limit"]),
    ("origin_nan", '<origin xyz="0.2 0 0" rpy="0 0 0"/>', '<origin xyz="0.2 nan 0" rpy="0 0 0"/>',
     ["'j2'", "origin xyz"]),
    ("all_massless", '<mass value="1.0"/>', '<mass value="0.0"/>', ["massless"]),  # + l2 below
    ("mass_matrix_singular", '<mass value="0.5"/>\n      <inertia ixx="1e-4" ixy="0" ixz="0" '
     'iyy="5e-4" iyz="0" izz="5e-4"/>', '<mass value="0.0"/>\n      <inertia ixx="0" ixy="0" '
     'ixz="0" iyy="0" iyz="0" izz="0"/>', ["M(q_neutral)", "positive definite"]),
    ("unknown_parent_link", '<parent link="l1"/>', '<parent link="nowhere"/>',
     ["'j2'", "parent link", "nowhere"]),
]


def _write(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _mutate(case: tuple) -> str:
    cid, old, new, _ = case
    assert old in GOOD, cid
    text = GOOD.replace(old, new, 1)
    if cid == "all_massless":
        text = text.replace('<mass value="0.5"/>', '<mass value="0.0"/>').replace(
            'ixx="1e-4"', 'ixx="0"').replace('iyy="1e-3"', 'iyy="0"').replace(
            'izz="1e-3"', 'izz="0"').replace('iyy="5e-4"', 'iyy="0"').replace(
            'izz="5e-4"', 'izz="0"')
    return text


def test_good_urdf_loads_without_warnings(tmp_path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        arm = load_arm(_write(tmp_path, GOOD))
    assert arm.nq == 2 and arm.is_planar


@pytest.mark.parametrize("case", BAD_URDFS, ids=[c[0] for c in BAD_URDFS])
def test_bad_urdf_is_a_named_error(tmp_path: Path, case: tuple) -> None:
    path = _write(tmp_path, _mutate(case))
    with pytest.raises((URDFError, SingularConfigurationError)) as exc:
        load_arm(path)
    msg = str(exc.value)
    assert str(path) in msg and "\n" not in msg, msg
    for part in case[3]:
        assert part in msg, msg


def test_error_fields_name_link_and_field(tmp_path: Path) -> None:
    path = _write(tmp_path, GOOD.replace('<mass value="0.5"/>', '<mass value="nan"/>'))
    with pytest.raises(URDFError) as exc:
        load_arm(path)
    e = exc.value
    assert (e.file, e.element, e.name, e.field) == (str(path), "link", "l2", "inertial/mass")


def test_rotor_and_triangle_warnings_only(tmp_path: Path) -> None:
    rotor = GOOD.replace('<mass value="0.5"/>', '<mass value="0.0"/>')
    with pytest.warns(URDFWarning, match="zero mass"):
        arm = load_arm(_write(tmp_path, rotor, "rotor.urdf"))
    assert arm.nq == 2
    # principal moments (1e-4, 1e-4, 1e-3): 1e-3 > 1e-4 + 1e-4
    tri = GOOD.replace(L2_INERTIA, '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" '
                                   'izz="1e-3"/>')
    with pytest.warns(URDFWarning, match="triangle"):
        load_arm(_write(tmp_path, tri, "tri.urdf"))


def test_asymmetric_and_non_finite_matrices() -> None:
    with pytest.raises(URDFError, match="symmetric"):
        check_inertia_matrix(np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
                             "inertia", "f.urdf", "l")
    with pytest.raises(URDFError, match="finite"):
        check_inertia_matrix(np.diag([1.0, np.nan, 1.0]), "inertia", "f.urdf", "l")
    assert check_inertia_matrix(np.diag([1.0, 1.0, 0.0]), "inertia")[0] == 0.0  # PSD is fine


def test_model_level_checks_on_a_pin_model() -> None:
    """ArmModel built from a pin.Model (the Python API, no URDF) is checked too."""
    model = load_arm("s0_arm").model.copy()
    for j in range(1, model.njoints):
        model.inertias[j] = pin.Inertia.Zero()
    with pytest.raises(URDFError, match="massless"):
        A.ArmModel(model, name="hollow")
    model = load_arm("s0_arm").model.copy()
    model.inertias[3] = pin.Inertia.Zero()  # the last joint moves nothing
    with pytest.raises(SingularConfigurationError, match="positive definite"):
        check_model(model, pin.neutral(model))


def test_every_shipped_and_documented_robot_loads_cleanly() -> None:
    """Every robot of urdf/ and every example-robot-data robot of the registry loads with no
    error; the example-robot-data ones without any warning, the shipped ones with at most the
    rotor warning (s1_arm's hubs: zero mass, rotor inertia by design)."""
    names = available_robots()
    assert {"ur5", "panda", "ur3", "ur10", "s0_arm", "s1_arm"} <= set(names)
    assert all(n in names for n in ERD_ROBOTS), sorted(set(ERD_ROBOTS) - set(names))
    for name in names:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            arm = load_arm(name)
        assert arm.nv >= 1
        local = (Path(URDF_DIR) / f"{name}.urdf").is_file()
        for w in caught:
            assert local and issubclass(w.category, URDFWarning), (name, str(w.message))
            assert "zero mass" in str(w.message), (name, str(w.message))


# --------------------------------------------------------------------------------------------
# locked joints
# --------------------------------------------------------------------------------------------
def test_panda_fingers_locked_by_default_and_the_model_is_the_full_one_restricted() -> None:
    """Locking the fingers at q_f gives the full model's M, G restricted to the arm joints at
    (q, q_f): the locked links move rigidly with the hand (independent: Pinocchio's full model,
    no reduction)."""
    panda = load_arm("panda")
    full = load_arm("panda", locked_joints=[])
    assert (panda.nq, full.nq, panda.full_nq) == (7, 9, 9)
    assert panda.locked_joints == ("panda_finger_joint1", "panda_finger_joint2")
    assert panda.ee_frame == full.ee_frame == "panda_hand_tcp"
    q_lock = np.concatenate([np.zeros(7), [0.03, 0.02]])
    opened = load_arm("panda", q_lock=q_lock)
    dp, df = opened.create_data(), full.create_data()
    rng = np.random.default_rng(20)
    for _ in range(5):
        q = opened.random_configuration(rng)
        qf = np.concatenate([q, q_lock[7:]])
        Mf = A.mass_matrix(full, df, qf)[:7, :7]
        np.testing.assert_allclose(A.mass_matrix(opened, dp, q), Mf,
                                   atol=LOCKED_MODEL_REL * np.abs(Mf).max())
        Gf = A.gravity(full, df, qf)[:7]
        np.testing.assert_allclose(A.gravity(opened, dp, q), Gf,
                                   atol=LOCKED_MODEL_REL * np.abs(Gf).max())
        Xr = A.frame_placement(opened, dp, q, "panda_hand_tcp")
        Xf = A.frame_placement(full, df, qf, "panda_hand_tcp")
        np.testing.assert_allclose(Xr.homogeneous, Xf.homogeneous, atol=1e-12)


def test_locked_joints_configuration_forms() -> None:
    panda = load_arm("panda")
    q7 = np.linspace(-0.5, 0.5, 7)
    np.testing.assert_array_equal(A.reduce_configuration(panda, q7), q7)
    np.testing.assert_array_equal(A.reduce_configuration(panda, np.r_[q7, 0.0, 0.0]), q7)
    with pytest.raises(ShapeError, match="expected 7 values .* or 9"):
        A.reduce_configuration(panda, np.zeros(8))
    with pytest.raises(NonPhysicalError, match=r"q0\[7\]"):
        A.reduce_configuration(panda, np.r_[q7, 0.02, 0.0])
    with pytest.raises(UnknownJointError, match="finger"):
        load_arm("panda", locked_joints=["finger"])
    with pytest.raises(ShapeError, match="at least one joint"):
        load_arm("s0_arm", locked_joints=["joint1", "joint2", "joint3"])
    s0 = load_arm("s0_arm", locked_joints=["joint3"])
    assert s0.nq == 2 and s0.is_planar


def test_complex_q_and_planar_pose_on_a_spatial_arm() -> None:
    ur5 = load_arm("ur5")
    d = ur5.create_data()
    with pytest.raises(ShapeError, match="complex"):
        A.mass_matrix(ur5, d, np.zeros(6, dtype=complex))
    with pytest.raises(ShapeError, match="complex"):
        A.frame_jacobian(ur5, d, [0j] * 6, "tool0")
    with pytest.raises(NotPlanarError, match="ur5"):
        A.planar_pose(ur5, d, np.zeros(6), "tool0")


DUAL_PANDA = """
[scenario]
name = "dual-panda-tube"
kind = "assembly"

[world]
gravity = [0.0, 0.0, -9.81]

[[robots]]
name = "left"
urdf = "panda"
q0 = Q0

[[robots]]
name = "right"
urdf = "panda"
base = { xyz = [1.4, 0.0, 0.0], rpy = [0.0, 0.0, 3.141592653589793] }
q0 = Q0

[[beams]]
name = "tube"
length = 0.4
E = 71e9
G = 26.7e9
rho = 2700.0
section = "tube:0.012x0.009"
modes = 2
elements = 8

[[attachments]]
name = "left_grip"
body1 = "left"
point1 = "panda_hand_tcp"
body2 = "tube"
point2 = "left"
rpy_offset = [0.0, 1.5707963267948966, 0.0]

[[attachments]]
name = "right_grip"
body1 = "right"
point1 = "panda_hand_tcp"
body2 = "tube"
point2 = "right"
rpy_offset = [0.0, -1.5707963267948966, 0.0]

[initial]
body = "tube"
pose = [0.7, 0.0, 0.5, 0.0, 0.0, 0.0]

[analysis]
space = "spatial"

[[controllers]]
robot = "left"
kp = 100.0
kd = 10.0

[[controllers]]
robot = "right"
kp = 100.0
kd = 10.0

[simulation]
integrator = "rk4"
dt = 5e-4
duration = 0.005

[outputs]
plots = false
"""
Q7 = "[0.5029, -0.6414, -0.4912, -2.5064, -2.8935, 2.7496, 0.2681]"


@pytest.mark.parametrize("q0", [Q7, Q7[:-1] + ", 0.0, 0.0]"], ids=["q0_7", "q0_9"])
def test_two_pandas_carry_a_tube_with_arm_joint_q0(tmp_path: Path, q0: str) -> None:
    """Two example-robot-data Pandas welded to a tube: q0 lists the seven arm joints (the
    fingers are locked by default) or all nine; the run closes the welds."""
    path = tmp_path / "dual.toml"
    path.write_text(DUAL_PANDA.replace("Q0", q0))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 0
    m = json.loads((out / "metrics.json").read_text())["cases"]["main"]
    assert m["max_constraint_residual_m"] < 1e-9


def test_panda_q0_of_another_length_names_the_key(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "dual.toml"
    path.write_text(DUAL_PANDA.replace("Q0", Q7[:-1] + ", 0.0]"))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "robots[0].q0" in err and "7 values" in err and "9" in err, err
    assert not (tmp_path / "o").exists()


def test_resolve_urdf_of_the_panda_path_locks_the_same_joints() -> None:
    path, _ = resolve_urdf("panda")
    assert load_arm(path).nq == 7
