"""The shared metric definitions (flexdyn.sim.metrics) against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.sim.metrics import energy_balance_rel, rms, settle_time, suppressed_time


def test_settle_time_of_an_exponential_decay() -> None:
    """e = exp(-3 t): within 2 % of the peak from t = ln(50) / 3; the interpolation error of the
    1 ms grid is O(h^2 e'') ~ 1e-7 s."""
    t = np.linspace(0.0, 3.0, 3001)
    assert settle_time(t, np.exp(-3.0 * t)) == pytest.approx(math.log(50.0) / 3.0, abs=1e-6)
    # a decaying oscillation settles where its envelope does, to within one half period
    e = np.exp(-3.0 * t) * np.cos(40.0 * t)
    assert abs(settle_time(t, e) - math.log(50.0) / 3.0) < math.pi / 40.0


def test_settle_time_edges() -> None:
    t = np.linspace(0.0, 1.0, 11)
    assert settle_time(t, np.zeros(11)) == 0.0  # never leaves the band
    assert settle_time(t, np.linspace(0.0, 1.0, 11)) is None  # still outside at the end
    assert suppressed_time(t, np.linspace(0.0, 1.0, 11)) is None
    with pytest.raises(ValueError, match="one shape"):
        settle_time(t, np.zeros(5))


def test_rms_and_energy_balance() -> None:
    t = np.linspace(0.0, 2 * math.pi, 100001)
    assert rms(np.sin(t)) == pytest.approx(1 / math.sqrt(2), rel=1e-4)
    T = np.array([0.0, 1.0, 2.0])
    V = np.array([0.0, -1.0, -1.5])
    win = np.array([0.0, 0.0, 0.6])
    wd = np.array([0.0, 0.0, 0.0])
    # E - E0 - W_in = (0, 0, -0.1): 0.1 J against the largest of |T|, |W_in|, |W_diss| = 2 J
    assert energy_balance_rel(T, V, win, wd) == pytest.approx(0.05, rel=1e-12)
    assert energy_balance_rel(np.zeros(3), np.ones(3), np.zeros(3), np.zeros(3)) is None
