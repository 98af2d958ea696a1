"""Scenario support for patches on flexible-arm links: ``[[piezo]]`` entries with ``link`` on
the flexarm kind, active-damping ``[[controllers]]`` (dvf, ppf, voltage-pd, lqg) on the
assembly model, and the named errors of bad values."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.errors import ScenarioError
from flexdyn.scenario.loader import loads_scenario
from flexdyn.scenario.runner import run_scenario
from tolerances import FLEXARM_SCENARIO_ENERGY

HEAD = """
[scenario]
name = "patched-arm"
kind = "flexarm"
[world]
gravity = [0.0, 0.0, -9.81]
[flexarm]
urdf = "two_link_flexible"
method = "fem"
modes = 2
elements = 6
model = "assembly"
modal_damping_ratio = 0.005
theta0 = [0.0, 0.6]
{flex}
[[piezo]]
name = "root1"
link = 0
x1 = 0.02
x2 = 0.12
thickness = 5e-4
width = 0.02
voltage_limit = 150.0
[[piezo]]
name = "mass2"
link = "link2"
kind = "actuator"
x1 = 0.1
x2 = 0.2
thickness = 3e-4
width = 0.02
{piezo}
[[flexarm.torques]]
joint = 1
profile = "bang-bang"
amplitude = 0.05
width = 0.1
{ctrl}
[simulation]
integrator = "rk4"
dt = 5e-4
duration = 0.1
output_dt = 5e-3
"""


def scen(flex: str = "", piezo: str = "", ctrl: str = "", file: str = "patched.toml"):
    return loads_scenario(HEAD.format(flex=flex, piezo=piezo, ctrl=ctrl), file=file)


@pytest.mark.parametrize("ctrl", [
    "",
    '[[controllers]]\nname = "d"\nkind = "dvf"\nadded_zeta = 0.05',
    '[[controllers]]\nname = "p"\nkind = "ppf"\ngain_ratio = 0.5',
    '[[controllers]]\nname = "v"\nkind = "voltage-pd"\nkp = 0.0\nkd = 0.01',
    '[[controllers]]\nname = "l"\nkind = "lqg"\nn_design = 2\ntarget_zeta = 0.05',
])
def test_patched_arm_runs_with_each_active_law(ctrl):
    res = run_scenario(scen(ctrl=ctrl))["main"]
    assert res.metrics["energy_balance_rel"] < FLEXARM_SCENARIO_ENERGY
    v = res["voltage"]
    assert v.shape[1] == 3  # the pair (actuator, sensor) on link 1, the single patch on link 2
    assert np.all(v[:, 1:] == 0.0)  # only the pair's actuator is driven
    if ctrl:
        assert 0.0 < res.metrics["piezo_voltage_peak_v"] <= 150.0
    else:
        assert res.metrics["piezo_voltage_peak_v"] == 0.0
    assert np.abs(res["charge"][:, 1]).max() > 0.0


@pytest.mark.parametrize("piezo, flex, ctrl, key", [
    ("", 'flexible = [1]', "", "piezo[0].link"),
    ('[[piezo]]\nname = "x"\nlink = 3\nx1 = 0.0\nx2 = 0.1\nthickness = 5e-4\nwidth = 0.02', "",
     "", "piezo[2].link"),
    ('[[piezo]]\nname = "x"\nlink = 1\nx1 = 0.3\nx2 = 0.45\nthickness = 5e-4\nwidth = 0.02',
     "", "", "piezo[2].x2"),
    ('[[piezo]]\nname = "x"\nlink = 1\nx1 = 0.1\nx2 = 0.2\nthickness = -5e-4\nwidth = 0.02',
     "", "", "piezo[2].thickness"),
    ('[[piezo]]\nname = "x"\nlink = 1\nx1 = 0.1\nx2 = 0.2\nthickness = 5e-4\nwidth = 0.02\n'
     'voltage_limit = 0.0', "", "", "piezo[2].voltage_limit"),
    ('[[piezo]]\nname = "x"\nbeam = "b"\nx1 = 0.1\nx2 = 0.2\nthickness = 5e-4\nwidth = 0.02',
     "", "", "piezo[2].beam"),
    ("", 'model = "closed_form"', '[[controllers]]\nname = "d"\nkind = "dvf"\ngain = 1.0',
     "flexarm.model"),
    ("", "", '[[controllers]]\nname = "d"\nkind = "dvf"\ngain = 1.0\npatch = "mass2"',
     "controllers[0].patch"),
])
def test_bad_values_are_named(piezo, flex, ctrl, key):
    with pytest.raises(ScenarioError) as e:
        run_scenario(scen(flex=flex.replace('model = "closed_form"', ""), piezo=piezo,
                          ctrl=ctrl, file="bad.toml") if "closed_form" not in flex else
                     loads_scenario(HEAD.format(flex="", piezo=piezo, ctrl=ctrl)
                                    .replace('model = "assembly"', 'model = "closed_form"'),
                                    file="bad.toml"))
    assert e.value.key == key and e.value.file == "bad.toml"
