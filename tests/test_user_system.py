"""A user-built system that no study ships: ``dual-panda-tube`` (two Franka Panda arms from
example-robot-data holding an aluminium tube in 3-D). A short run writes metrics.json with the
run's ``path`` (``compiled`` or ``reference``) and keeps the welds closed below 1e-9 m / rad;
``q0`` may list the seven arm joints or all nine configuration variables (the fingers are
locked either way, and the closed initial configuration is the same); any other length is a
named error with the key and the file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexdyn.cli import main
from flexdyn.errors import ScenarioError
from flexdyn.runners.assembly import build_assembly3d
from flexdyn.scenario.loader import load_scenario
from tolerances import SPATIAL_COMPILED_RUN_REL, USER_SYSTEM_TUBE_F1_REL, USER_SYSTEM_WELD

NAME = "dual-panda-tube"
DURATION_S = 0.02  # 80 RK4 steps of 0.25 ms
SHORT = f"""
extends = "{NAME}"
[simulation]
duration = {DURATION_S}
output_dt = 0.0025
[outputs]
plots = false
"""
READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("panda")
    (root / "short.toml").write_text(SHORT)
    out = root / "out"
    assert main(["run", str(root / "short.toml"), "--out", str(out), "--no-progress"]) == 0
    return out


def test_short_run_records_path_and_keeps_welds(out: Path) -> None:
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] == "ok"
    assert doc["run"]["path"] == "compiled"  # the fused compiled loop, not the numpy path
    m = doc["cases"]["main"]
    assert m["path"] == "compiled"
    assert m["simulated_time_s"] == pytest.approx(DURATION_S)
    assert m["max_constraint_residual_m"] < USER_SYSTEM_WELD
    assert m["max_constraint_residual_rad"] < USER_SYSTEM_WELD
    assert m["max_boundary_force_n"] > 0.0  # the arms carry the tube


def test_resolved_scenario_lists_seven_arm_joints(out: Path) -> None:
    sc = load_scenario(out / "scenario.toml")
    assert [len(r["q0"]) for r in sc.data["robots"]] == [7, 7]
    with np.load(out / "timeseries.npz") as ts:
        q = ts["main/q"]
    # two arms, the tube's frame (position + quaternion), its 5 interface + 2 fixed-interface modes
    assert q.shape[1] == 7 + 7 + (3 + 4) + (5 + 2)


def _closed(q0_left: list[float]) -> np.ndarray:
    sc = load_scenario(NAME).with_overrides({"robots[name=left].q0": q0_left})
    asm, q, info = build_assembly3d(sc)
    assert info["arms"]["left"][0].nq == 7
    return q


def test_q0_with_all_nine_values_is_accepted() -> None:
    q7 = _closed(READY)
    q9 = _closed([*READY, 0.03, 0.03])  # fingers open: locked there, same hand frame
    np.testing.assert_allclose(q9, q7, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("n", [6, 8, 10])
def test_q0_of_another_length_is_a_named_error(n: int) -> None:
    q0 = (READY + [0.0, 0.0, 0.0])[:n]
    sc = load_scenario(NAME).with_overrides({"robots[name=left].q0": q0})
    with pytest.raises(ScenarioError) as info:
        build_assembly3d(sc)
    msg = str(info.value)
    assert "robots[0].q0" in msg and f"{NAME}.toml" in msg and str(n) in msg


def test_wrong_q0_from_the_command_line_exits_2(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    path = tmp_path / "eight.toml"
    path.write_text(SHORT + f"\n[[robots]]\nname = \"left\"\nq0 = {READY + [0.0]}\n")
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "robots[0].q0" in err[0] and "eight.toml" in err[0]


def test_scene_of_a_python_assembly_equals_the_scenario_scene() -> None:
    """AssemblyScene.from_assembly (a system built in Python) draws the same nodes at the same
    places as the scene of the scenario file describing it."""
    from flexdyn.assembly.spatial import ArmBody3D, Assembly3D, FlexBody3D
    from flexdyn.viz.scene import AssemblyScene

    ref = AssemblyScene(load_scenario(NAME))
    bodies = [ArmBody3D(rb.arm) for rb in ref.robots]
    bodies += [FlexBody3D(name, bd.body) for name, bd in ref.beams.items()]
    scene = AssemblyScene.from_assembly(Assembly3D(bodies, ref.asm.welds), ref.q0,
                                        sections={"tube": "tube:0.016x0.013"})
    want, got = ref.transforms(ref.q0), scene.transforms(ref.q0)
    assert sorted(got) == sorted(want) and len(got) > 20
    for key, T in want.items():
        np.testing.assert_allclose(got[key], T, rtol=0.0, atol=1e-14, err_msg=key)
    assert scene.beams["tube"].round and scene.scenario is None


def test_collision_meshes_can_stand_in_for_the_visuals() -> None:
    """``with_visuals="collision"`` draws the URDF's collision geometry (the notebook's light
    animation): the same reduced model, geometry on the same links; a bad value is named."""
    from flexdyn.errors import UsageError
    from flexdyn.rigid.robots import load_arm

    vis = load_arm("panda", with_visuals=True)
    col = load_arm("panda", with_visuals="collision")
    assert col.nq == vis.nq == 7
    links = {g.parentJoint for g in col.visual_model.geometryObjects}
    assert links == {g.parentJoint for g in vis.visual_model.geometryObjects}
    meshes = [g.meshPath for g in col.visual_model.geometryObjects
              if g.meshPath.endswith((".stl", ".dae"))]
    assert meshes and all(Path(m).parent.name == "collision" for m in meshes)
    with pytest.raises(UsageError, match="with_visuals"):
        load_arm("panda", with_visuals="meshes")


def test_tube_modes_are_the_clamped_clamped_closed_form() -> None:
    """The held tube's fixed-interface modes (both bending planes) are the clamped-clamped
    Euler-Bernoulli frequency f1 = (beta1 L)^2 / (2 pi L^2) sqrt(E I / (rho A)), beta1 L =
    4.730041 (Blevins, *Formulas for Natural Frequency and Mode Shape*, table 8-1), of the
    16 x 13 mm aluminium tube: 376.4 Hz."""
    sc = load_scenario(NAME)
    _, _, info = build_assembly3d(sc)
    b = sc.data["beams"][0]
    D, d = 0.016, 0.013
    assert b["section"] == f"tube:{D}x{d}"
    inertia, area = np.pi / 64 * (D**4 - d**4), np.pi / 4 * (D**2 - d**2)
    f1 = 4.730040744862704**2 / (2 * np.pi * b["length"]**2) * np.sqrt(
        b["E"] * inertia / (b["rho"] * area))
    f = info["beams"]["tube"].basis.fixed_interface_frequencies_hz
    np.testing.assert_allclose(f, [f1, f1], rtol=USER_SYSTEM_TUBE_F1_REL)


def test_short_run_compiled_equals_reference() -> None:
    """20 RK4 steps of the two-Panda tube (7-joint chains from the reduced model, the fingers
    locked) through the fused compiled loop and through the Python loop on the numpy reference
    path (Pinocchio arms, numpy beam): the same arithmetic up to round-off."""
    from flexdyn.runners.assembly import run_assembly

    short = load_scenario(NAME).with_overrides({"simulation.duration": 0.005,
                                                "simulation.output_dt": 0.0025,
                                                "outputs.plots": False})
    runs = {p: run_assembly(short.with_overrides({"analysis.path": p}), progress=False)["main"]
            for p in ("compiled", "reference")}
    c, r = runs["compiled"], runs["reference"]
    assert c.metrics["path"] == "compiled" and r.metrics["path"] == "reference"
    assert c.metrics["fused_steps"] == 20 and "fused_steps" not in r.metrics
    for ch in ("q", "v", "lam", "tau", "kinetic_energy", "work_in"):
        rel = np.max(np.abs(c[ch] - r[ch])) / max(np.max(np.abs(r[ch])), 1e-300)
        assert rel <= SPATIAL_COMPILED_RUN_REL, (ch, rel)
    assert c.metrics["max_constraint_residual_m"] < USER_SYSTEM_WELD
