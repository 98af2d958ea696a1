"""Validity monitor of the flexible links: every flexible body reports its
largest |w|/L and slope over the run; beyond ``[validity]`` bounds a warning names the link and
suggests segments. Fires on a hard-driven two-link arm, stays silent on the S1 study's cases
(shipped parameters, short duration)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import flexdyn.studies.s1.runner as s1r
from flexdyn.flexarm import FlexArm
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.runners.flexarm import validity_metrics
from flexdyn.scenario.loader import load_scenario, loads_scenario
from flexdyn.scenario.runner import run_scenario, settings_from
from flexdyn.studies.s1.plant import build_arm
from helpers import two_joint_torques

HARD = """
[scenario]
name = "hard"
kind = "flexarm"
[world]
gravity = [0.0, 0.0, -9.81]
[flexarm]
urdf = "two_link_flexible"
modes = 3
{torques}{validity}
[simulation]
dt = 5e-4
duration = 0.5
output_dt = 1e-3
"""
HARD = HARD.replace("{torques}", two_joint_torques("{a}", 0.1, shape="width = 0.2"))


def test_monitor_fires_on_a_hard_driven_two_link_arm() -> None:
    with pytest.warns(RuntimeWarning, match=r"link1.*segments"):
        r = run_scenario(loads_scenario(HARD.format(a=1.5, validity="")))["main"]
    m = r.metrics
    assert m["link1_max_deflection_ratio"] > 0.05 and m["validity_ok"] is False
    # the metric is max over stations and samples of |Phi(s) delta| / L: the tip sample bounds
    # it from below
    assert m["link1_max_deflection_ratio"] >= np.max(np.abs(r["tip_deflection"][:, 0])) / 0.5
    assert {"link2_max_deflection_ratio", "link2_max_slope_rad", "link1_max_slope_rad"} <= set(m)


def test_monitor_bounds_come_from_the_scenario() -> None:
    """The same run with the bounds raised is silent; a lightly driven run is silent by default."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        r = run_scenario(loads_scenario(HARD.format(
            a=1.5, validity="[validity]\nmax_deflection_ratio = 0.5\nmax_slope_rad = 1.0")))
        assert r["main"].metrics["validity_ok"] is True
        r = run_scenario(loads_scenario(HARD.format(a=0.1, validity="")))
        assert r["main"].metrics["link1_max_deflection_ratio"] < 0.05


def test_single_flexible_link_names() -> None:
    arm = FlexArm("two_link_flexible", [1], n_modes=2, gravity=None)
    m, msgs = validity_metrics(arm, np.array([[1e-3, 0.0], [-2e-3, 1e-4]]),
                               {"max_deflection_ratio": 0.05, "max_slope_rad": 0.1})
    assert set(m) == {"max_deflection_ratio", "max_slope_rad", "validity_ok"} and not msgs
    # linear in delta, evaluated at the tip among the stations: equals |Phi(L) delta| / L for
    # a single first mode (its largest deflection is at the tip)
    phiL = arm.bases[1].shapes(np.array([0.4]), "v", 0)[0]
    m1, _ = validity_metrics(arm, np.array([[1e-3, 0.0]]),
                             {"max_deflection_ratio": 0.05, "max_slope_rad": 0.1})
    assert abs(m1["max_deflection_ratio"] - abs(phiL[0]) * 1e-3 / 0.4) < 1e-15


@pytest.mark.parametrize("case", ["link_nominal", "link_heavy"])
def test_monitor_silent_on_the_s1_study(case) -> None:
    """S1's flexible-link cases with the shipped s1.toml parameters under the shipped closed
    loop, first 1.5 s: the start transient holds the largest deflections (measured with the
    shipped 180-point gain schedule: max |w|/L 0.0050 / 0.0078 (nominal / heavy) over 1.5 s
    and the same over the full 20 s; slopes 0.0088 / 0.0140 rad). The fast LQR's theta_2
    schedule is taken on 36 points here (181 Riccati solves dominate the test's time
    otherwise); the monitored maxima move by 3e-4 relative."""
    sc = load_scenario("s1")
    cfg = sc.data["s1"]
    settings = dataclasses.replace(settings_from(sc.data["simulation"]), duration=1.5)
    arm = build_arm(cfg, case)
    cf = ClosedFormArm(arm)
    res, *_ = s1r._run_plant(dict(cfg, lqr_grid=36), arm, cf, "closed_form", settings)
    assert res.status == "ok"
    m, msgs = validity_metrics(arm, res["delta"], {"max_deflection_ratio": 0.05,
                                                  "max_slope_rad": 0.1})
    assert not msgs and m["validity_ok"] is True
    assert 0 < m["link1_max_deflection_ratio"] < 0.05
