"""Study S4, group ``frozen_vs_varying``: a prescribed manoeuvre through the full
configuration-dependent model and through the model frozen at the initial configuration; after
the move each vibrates at the locked-joint frequency of its own configuration (the full model:
final; the frozen one: initial), from sinusoid fits over at least ten periods."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.flexarm import FlexArm, frequencies, read_skeleton
from flexdyn.scenario.loader import load_scenario
from flexdyn.scenario.runner import run_scenario
from flexdyn.studies.s4.prescribed import fit_sinusoids
from tolerances import S4_POST_FREQUENCY_REL, S4_PRESCRIBED_ENERGY


@pytest.fixture(scope="module")
def runs() -> dict:
    """Both cases, 10.5 periods of the lower first locked frequency after the move."""
    return run_scenario(load_scenario("s4").with_overrides({"s4.groups": ["frozen_vs_varying"],
                                                            "s4.fit_periods": 10.5}))


@pytest.fixture(scope="module")
def locked() -> dict:
    """First two locked-joint frequencies [Hz] at the manoeuvre's ends, from the assembly
    model's linearisation (flexdyn.flexarm.frequencies), not from the simulated chain."""
    cfg = load_scenario("s4").data["s4"]
    arm = FlexArm(read_skeleton(cfg["urdf"]), [0, 1], method="amm",
                  n_modes=cfg["prescribed_modes"], gravity=None)
    return {"initial": frequencies(arm, cfg["frozen_theta_start"], n=2),
            "final": frequencies(arm, cfg["frozen_theta_goal"], n=2)}


def test_the_manoeuvre_changes_the_locked_frequencies(locked) -> None:
    assert abs(locked["final"][0] / locked["initial"][0] - 1.0) >= 0.05


@pytest.mark.parametrize("variant, pose", [("full", "final"), ("frozen", "initial")])
def test_vibration_after_the_move_is_at_the_locked_frequency(runs, locked, variant, pose):
    m = runs[f"frozen_vs_varying/{variant}"].metrics
    other = "initial" if pose == "final" else "final"
    assert m["fit_periods"] >= 10.0
    assert abs(m["f_post_hz"] / locked[pose][0] - 1.0) < S4_POST_FREQUENCY_REL
    # and clearly not at the other end's frequency (the check can fail)
    assert abs(m["f_post_hz"] / locked[other][0] - 1.0) > 10 * S4_POST_FREQUENCY_REL
    assert m["f_post2_hz"] is not None
    assert abs(m["f_post2_hz"] / locked[pose][1] - 1.0) < S4_POST_FREQUENCY_REL


def test_fit_on_the_recorded_channel_reproduces_the_metric(runs) -> None:
    r = runs["frozen_vs_varying/full"]
    after = r.t >= 1.5
    assert r.channels["tip_deflection"].shape == (r.t.size, 2)
    fit = fit_sinusoids(r.t[after], r.channels["tip_deflection"][after, 1], 4)
    assert fit.frequencies_hz[0] == pytest.approx(r.metrics["f_post_hz"], rel=1e-12)
    assert fit.residual_rms < 1e-2 * fit.amplitudes[0]


def test_energy_balance_and_the_two_models_differ(runs) -> None:
    full, frozen = runs["frozen_vs_varying/full"], runs["frozen_vs_varying/frozen"]
    for r in (full, frozen):
        assert r.metrics["energy_balance_rel"] < S4_PRESCRIBED_ENERGY
        np.testing.assert_allclose(r.channels["theta"][-1], [0.0, 1.2], atol=1e-12)
    assert full.metrics["tip_diff_rms_m"] == frozen.metrics["tip_diff_rms_m"] > 0.0
    assert full.metrics["tip_diff_rms_m"] > 0.05 * full.metrics["residual_peak_m"]
    for key in ("tip_deflection_max_m", "residual_amplitude_m", "wall_time_s",
                "realtime_factor", "joint_torque_peak_nm"):
        assert full.metrics[key] > 0.0
