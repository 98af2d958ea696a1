"""``dual-arm-3d-beam``: two UR5 holding a flexible aluminium tube in 3-D
under joint-space PD: weld residuals < 1e-9 and energy balance < 1e-5 over the 5 s run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from helpers import run_cli


@pytest.fixture(scope="module")
def out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dual") / "out"
    proc = run_cli(["run", "dual-arm-3d-beam", "--out", str(out)], cwd=out.parent, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return out


def test_residuals_and_energy(out: Path) -> None:
    m = json.loads((out / "metrics.json").read_text())["cases"]["main"]
    assert m["simulated_time_s"] == pytest.approx(5.0)
    assert m["max_constraint_residual_m"] < 1e-9
    assert m["max_constraint_residual_rad"] < 1e-9
    assert m["energy_balance_rel"] < 1e-5
    assert m["max_beam_deflection_m"] > 1e-6  # the tube bends


def test_tube_moves_and_quaternion_stays_unit(out: Path) -> None:
    with np.load(out / "timeseries.npz") as ts:
        q = ts["main/q"]
    centre = q[:, 12:15]
    assert np.ptp(centre[:, 1]) > 0.01  # slow sideways motion of about 2.5 cm
    assert np.allclose(np.linalg.norm(q[:, 15:19], axis=1), 1.0, atol=1e-12)
