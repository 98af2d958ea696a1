"""Study S4's figures (flexdyn.studies.s4.plots) on hand-made results: the amplitude spectrum
of the torque figures against a sinusoid of known amplitude and frequency, and the figure
families of the trajectory, frozen-frequency and damping groups written from the channels
those groups return (no simulation here: the study's own runs are in tests/test_s4_study.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexdyn.sim.result import SimulationResult
from flexdyn.studies.s4.plots import amplitude_spectrum, write_figures


def test_amplitude_spectrum_reads_a_sinusoid() -> None:
    """a sin(2 pi f t) + c over a whole number of periods: amplitude a at f, c at 0 Hz, and
    nothing elsewhere (round-off)."""
    t = np.arange(2000) * 1e-3  # 2 s at 1 kHz: 10 periods of 5 Hz
    y = np.column_stack([0.3 * np.sin(2 * np.pi * 5.0 * t) + 0.1,
                         2.0 * np.cos(2 * np.pi * 40.0 * t)])
    f, A = amplitude_spectrum(t, y)
    assert f[1] == pytest.approx(0.5) and A.shape == (1001, 2)
    k5, k40 = int(np.argmax(A[1:, 0])) + 1, int(np.argmax(A[1:, 1])) + 1
    assert f[k5] == pytest.approx(5.0) and f[k40] == pytest.approx(40.0)
    assert A[k5, 0] == pytest.approx(0.3, rel=1e-12) and A[0, 0] == pytest.approx(0.1, rel=1e-12)
    assert A[k40, 1] == pytest.approx(2.0, rel=1e-12)
    rest = np.delete(A[:, 0], [0, k5])
    assert np.max(rest) < 1e-12


def _series(n: int, channels: dict[str, np.ndarray], **metrics: float) -> SimulationResult:
    t = np.arange(n) * 1e-3
    return SimulationResult(t=t, channels=channels, units=dict.fromkeys(channels, "-"),
                            metrics=dict(metrics))


def test_figures_of_the_trajectory_frozen_and_damping_groups(tmp_path: Path) -> None:
    """Cases of the groups trajectories, frozen_vs_varying and damping, with the channels those
    groups return (tau, tau_rigid, theta, tip_deflection; a damping case's tip and voltage,
    metrics zeta_mode1/2), give their figure families, the torques of one move with 1 and 2
    modes included; a case with a single sample is left out of the time plots."""
    t = np.arange(500) * 1e-3
    osc = np.column_stack([np.sin(2 * np.pi * 3 * t), 0.5 * np.cos(2 * np.pi * 7 * t)])
    results = {
        "trajectories/cubic_short_m1": _series(500, {"tau": osc, "tau_rigid": 0.9 * osc}),
        "trajectories/cubic_short_m2": _series(500, {"tau": osc, "tip_deflection": 1e-3 * osc}),
        "trajectories/single_cubic": _series(500, {"tau": 0.5 * osc[:, :1]}),
        "frozen_vs_varying/full": _series(500, {"theta": osc, "tip_deflection": osc}),
        "frozen_vs_varying/frozen": _series(500, {"theta": osc, "tip_deflection": osc}),
        "damping/free_layer_full": _series(500, {"tip": osc[:, 0], "voltage": osc[:, 1]},
                                        zeta_mode1=0.02, zeta_mode2=0.01),
        "damping/dvf_collocated": _series(1, {"tip": np.zeros(1)},
                                          zeta_mode1=0.05, zeta_mode2=None),
    }
    files = write_figures(tmp_path, results)
    assert sorted(p.name for p in files) == [
        "damping_ratios.png", "damping_response.png", "frozen_vs_varying.png",
        "trajectories_fft.png", "trajectories_modes.png", "trajectories_tips.png",
        "trajectories_torques.png"]
    assert all(p.stat().st_size > 0 for p in files)


def test_no_cases_no_figures(tmp_path: Path) -> None:
    assert write_figures(tmp_path, {}) == []
    assert not any(tmp_path.iterdir())
