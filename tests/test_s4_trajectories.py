"""Study S4, group ``trajectories``: joint torques of prescribed cubic and quintic moves through
the flexible dynamics. A single hub-driven link's residual vibration against the linear modal
closed form; the torque after the move at the locked frequency; 2 against 3 modes per link; a
long quintic against the rigid arm's inverse dynamics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from flexdyn.control.trajectories import PointToPoint
from flexdyn.flexarm import FlexArm, frequencies, read_skeleton
from flexdyn.scenario.loader import load_scenario
from flexdyn.scenario.runner import run_scenario
from flexdyn.studies.s4.prescribed import rate_spectrum, spectrum_nulls
from tolerances import (
    RATE_SPECTRUM_QUADRATURE,
    S4_MODES_TORQUE_CHANGE_REL,
    S4_POST_FREQUENCY_REL,
    S4_PRESCRIBED_ENERGY,
    S4_RESIDUAL_CLOSED_FORM_REL,
    S4_RIGID_TORQUE_REL,
    S4_SINGLE_LINK_ENERGY,
)

CASES = ["trajectories/single_cubic", "trajectories/single_quintic",
         "trajectories/single_quintic_long", "trajectories/quintic_short_m2",
         "trajectories/quintic_short_m3"]
BETA1_L = 1.8751040687119611  # first clamped-free root of 1 + cos x cosh x = 0 (tables)


@pytest.fixture(scope="module")
def runs() -> dict:
    """The cases above, shortened to 10.5 periods after each move (the fits need ten)."""
    return run_scenario(load_scenario("s4").with_overrides({"s4.cases": CASES,
                                                            "s4.fit_periods": 10.5}))


@pytest.mark.parametrize("degree", [3, 5])
def test_rate_spectrum_equals_quadrature(degree) -> None:
    p = PointToPoint(0.0, 0.1, (0.0, 0.0, 0.0), (0.05, 0.0, 0.0), degree=degree)
    for omega in (5.0, 62.5, 300.0):
        re = quad(lambda t: p(t)[1], 0.0, 0.1, weight="cos", wvar=omega, epsabs=1e-13)[0]
        im = quad(lambda t: p(t)[1], 0.0, 0.1, weight="sin", wvar=omega, epsabs=1e-13)[0]
        assert abs(rate_spectrum(degree, 0.05, 0.1, omega) - math.hypot(re, im)) \
            < RATE_SPECTRUM_QUADRATURE * 0.05
    for x in spectrum_nulls(degree, 3):  # the nulls null it
        assert rate_spectrum(degree, 1.0, 1.0, 2 * x) < 1e-12


@pytest.mark.parametrize("profile", ["cubic", "quintic"])
def test_single_link_residual_vibration_matches_the_modal_closed_form(runs, profile) -> None:
    m = runs[f"trajectories/single_{profile}"].metrics
    cfg = load_scenario("s4").data["s4"]
    beam = read_skeleton(cfg["single_link_urdf"]).links[0].beam
    w1 = BETA1_L ** 2 * math.sqrt(beam.EIz / (beam.rhoA * beam.length ** 4))
    T, delta = cfg["single_link_move_time"], cfg["single_link_move"]
    x = 0.5 * w1 * T
    assert np.min(np.abs(x / spectrum_nulls(3 if profile == "cubic" else 5) - 1.0)) >= 0.1
    a1 = 4.0 * beam.length * rate_spectrum(3 if profile == "cubic" else 5, delta, T, w1) \
        / BETA1_L ** 2
    assert m["residual_amplitude_closed_form_m"] == pytest.approx(a1, rel=1e-10)
    assert abs(m["residual_amplitude_m"] / a1 - 1.0) < S4_RESIDUAL_CLOSED_FORM_REL
    assert m["fit_periods"] >= 10.0
    assert abs(m["f_post_hz"] * 2 * math.pi / w1 - 1.0) < S4_POST_FREQUENCY_REL
    assert m["energy_balance_rel"] < S4_SINGLE_LINK_ENERGY


@pytest.mark.parametrize("case", ["trajectories/single_cubic", "trajectories/quintic_short_m2"])
def test_torque_after_the_move_oscillates_at_the_locked_frequency(runs, case) -> None:
    m = runs[case].metrics
    cfg = load_scenario("s4").data["s4"]
    single = "single" in case
    sk = read_skeleton(cfg["single_link_urdf"] if single else cfg["urdf"])
    arm = FlexArm(sk, list(range(len(sk.links))), method="amm", n_modes=m["modes_per_link"],
                  gravity=None)
    goal = [cfg["single_link_move"]] if single else cfg["trajectory_goal"]
    f1 = frequencies(arm, goal, n=1)[0]
    assert abs(m["f_torque_post_hz"] / f1 - 1.0) < S4_POST_FREQUENCY_REL
    r = runs[case]
    after = r.t >= m["move_time_s"]
    assert (r.t[-1] - m["move_time_s"]) * m["f_torque_post_hz"] >= 10.0
    assert np.ptp(r.channels["tau"][after, 0]) > 1e-3 * m["joint_torque_peak_nm"]


def test_two_to_three_modes_changes_the_torque_by_under_one_percent(runs) -> None:
    m = runs["trajectories/quintic_short_m2"].metrics
    assert 0.0 < m["torque_change_3_modes_rel"] < S4_MODES_TORQUE_CHANGE_REL


def test_long_quintic_torque_equals_the_rigid_arm(runs) -> None:
    """The single link over 10 s (omega_1 T / 2 = 312); the same link over 0.1 s is far from
    rigid (the check can fail)."""
    long_, short = (runs[f"trajectories/single_quintic{s}"].metrics for s in ("_long", ""))
    assert long_["rigid_torque_diff_rel"] < S4_RIGID_TORQUE_REL
    assert short["rigid_torque_diff_rel"] > 10 * S4_RIGID_TORQUE_REL


def test_metrics_and_channels(runs) -> None:
    r = runs["trajectories/quintic_short_m3"]
    for key in ("channels",):
        assert getattr(r, key)["tau"].shape == (r.t.size, 2)
    assert r.channels["tau_rigid"].shape == (r.t.size, 2)
    assert r.channels["delta"].shape == (r.t.size, 6)
    m = r.metrics
    assert m["torque_fft_peak_hz"] == m["joint1_torque_fft_peak_hz"] > 0.0
    assert m["joint2_torque_fft_peak_hz"] > 0.0
    assert m["torque_rms_nm"] == max(m["joint1_torque_rms_nm"], m["joint2_torque_rms_nm"])
    assert all(isinstance(v, float | int | str | bool) or v is None for v in m.values())
    assert m["joint_torque_peak_nm"] >= m["torque_rms_nm"] > 0.0
    assert m["residual_amplitude_m"] > 0.0 and m["energy_balance_rel"] < S4_PRESCRIBED_ENERGY
