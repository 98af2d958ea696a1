"""Shipped assembly scenarios: ``s0-passive`` (residuals, energy balance and its order)
and ``s0-static`` (boundary forces and the clamped-clamped fixed-end moments)."""

from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path

import pytest

from flexdyn.cli import main
from flexdyn.scenario.loader import load_scenario
from flexdyn.scenario.runner import run_scenario
from helpers import run_cli
from tolerances import RK4_ORDER_RATIO

G = 9.81
MASS = 2700.0 * 0.056 * 0.01 * 0.45  # rho A L of the scenario's beam [kg]
L = 0.45


@pytest.fixture(scope="module")
def passive(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("passive") / "out"
    proc = run_cli(["run", "s0-passive", "--out", str(out)], cwd=out.parent, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "metrics.json").read_text())["cases"]["main"]


def test_s0_passive_holds_welds_and_energy(passive: dict) -> None:
    assert passive["simulated_time_s"] == pytest.approx(10.0)
    assert passive["max_constraint_residual_m"] < 1e-9
    assert passive["max_constraint_residual_rad"] < 1e-9
    assert passive["energy_balance_rel"] < 1e-6
    assert passive["max_beam_deflection_m"] > 1e-6  # the beam really vibrates


def with_settings(name: str, **sim: float):
    sc = load_scenario(name)
    data = copy.deepcopy(sc.data)
    data["simulation"].update(sim)
    data["outputs"]["plots"] = False
    return dataclasses.replace(sc, data=data)


def test_s0_passive_energy_error_falls_at_rk4_order() -> None:
    e = [run_scenario(with_settings("s0-passive", dt=dt, duration=0.1, output_dt=1e-3),
                      progress=False)["main"].metrics["energy_balance_rel"]
         for dt in (2e-4, 1e-4)]
    lo, hi = RK4_ORDER_RATIO
    assert lo < e[0] / e[1] < hi, e


def test_s0_static_boundary_forces_and_fixed_end_moments(tmp_path: Path) -> None:
    assert main(["run", "s0-static", "--out", str(tmp_path), "--no-progress"]) == 0
    m = json.loads((tmp_path / "metrics.json").read_text())["cases"]["main"]
    weight = MASS * G
    assert m["beam_weight_n"] == pytest.approx(weight, rel=1e-12)
    assert m["vertical_force_sum_n"] == pytest.approx(weight, rel=1e-9)
    w = weight / L
    assert m["end_moment_left_nm"] == pytest.approx(+w * L**2 / 12, rel=1e-2)
    assert m["end_moment_right_nm"] == pytest.approx(-w * L**2 / 12, rel=1e-2)
    assert m["max_drift_m"] < 1e-12  # held at the static torques it stays put
    assert m["max_constraint_residual_m"] < 1e-9 and m["max_constraint_residual_rad"] < 1e-9
    assert m["energy_balance_rel"] is None  # static: nothing to balance


BAD = [
    ("beams", "E", {"EI": 300.0, "rhoA": 1.5}, "beams[0]"),
    ("attachments", "body2", "plank", "attachments[0].body2"),
    ("attachments", "body1", "beam", "attachments[0].body1"),
    ("initial", "body", "plank", "initial.body"),
    ("attachments", "point2", "middle", "attachments"),
    ("beams", "retardation_time", -1e-5, "beams[0].retardation_time"),
]


@pytest.mark.parametrize(("table", "key", "value", "named"), BAD,
                         ids=[f"{b[0]}.{b[1]}" for b in BAD])
def test_bad_assembly_scenarios(tmp_path: Path, capsys: pytest.CaptureFixture, table: str,
                                key: str, value: object, named: str) -> None:
    import tomli_w

    sc = load_scenario("s0-passive")
    data = copy.deepcopy(sc.data)
    entry = data[table][0] if isinstance(data[table], list) else data[table]
    if isinstance(value, dict):
        entry.update(value)  # both E/rho/section and EI/rhoA: ambiguous
    else:
        entry[key] = value
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and named in err and str(path) in err, err


def test_retardation_time_gives_kelvin_voigt_damping() -> None:
    """[[beams]] retardation_time tau: the held beam's modal damping is D = tau K exactly
    (flexdyn.beam.damping.kelvin_voigt); tau = 0 leaves the beam undamped."""
    import numpy as np

    from flexdyn.runners.assembly import build_assembly

    sc = load_scenario("s0-passive")
    sc.data["beams"][0]["retardation_time"] = 2e-5
    _, _, info = build_assembly(sc)
    fb = next(iter(info["beams"].values()))
    assert np.allclose(fb.D, 2e-5 * np.asarray(fb.basis.stiffness), rtol=0, atol=0)
    sc.data["beams"][0]["retardation_time"] = 0.0
    _, _, info = build_assembly(sc)
    assert next(iter(info["beams"].values())).D is None
