"""The alternate model in study S4's group ``combinations`` (variants ``*_alternate``).

S4 compares its full model with an "alternate model" that drops the rigid-flexible coupling;
here that model is :mod:`flexdyn.flexarm.minimal_form`'s (the inertia blocks between joint
angles and modal coordinates set to zero, every velocity, stiffness and damping term kept),
run through the general ``flexarm`` kind with ``flexarm.coupling = "alternate"``. Each
``<combination>_alternate`` case runs the same derived scenario as ``<combination>`` twice, with
the full and with the alternate model, and reports beside the alternate run's own metrics:

* ``coupling_effect_m``: max over the run of |p_full(t) - p_alt(t)| [m], the distance between
  the two models' tip positions at the same output times (``coupling_effect_rms_m`` its rms);
* ``tip_position_error_max_m`` (the alternate run's max distance from the rigid chain's tip at
  its own joint angles), ``full_tip_position_error_max_m`` (the full run's) and
  ``accuracy_change_m`` = the alternate minus the full value: how the alternate model changes
  the positional accuracy lost to deflection;
* ``joint_angle_effect_rad``: max |theta_full - theta_alt|.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import run_scenario
from flexdyn.sim.metrics import rms
from flexdyn.sim.result import SimulationResult

__all__ = ["SUFFIX", "compare"]

SUFFIX = "_alternate"
"""Variant suffix of the alternate-model cases."""


def _tip(res: SimulationResult) -> np.ndarray:
    return np.column_stack([res.channels["tip_x"], res.channels["tip_y"]])


def compare(derived: Scenario, full: SimulationResult,
            rigid_tip: Callable[[np.ndarray], np.ndarray]) -> SimulationResult:
    """Run ``derived`` (a flexarm scenario, the full run's) with the alternate model and
    compare its tip with the full run ``full`` (module docstring).

    Parameters
    ----------
    derived : Scenario
        The ``flexarm`` scenario of the full run.
    full : SimulationResult
        The full model's result of ``derived`` (channels ``tip_x``, ``tip_y``, ``theta``).
    rigid_tip : callable
        Joint angles (k, nj) [rad] -> the undeformed chain's tip positions (k, 2) [m].

    Returns
    -------
    SimulationResult
        The alternate run, its metrics extended; channel ``coupling_effect`` (k,) [m].
    """
    alt = run_scenario(derived.with_overrides({"flexarm.coupling": "alternate"}))["main"]
    if alt.t.shape != full.t.shape or np.max(np.abs(alt.t - full.t)) > 1e-9:
        raise AssertionError("alternate and full runs sampled at different times")
    d = np.linalg.norm(_tip(full) - _tip(alt), axis=1)
    err_alt = np.linalg.norm(_tip(alt) - rigid_tip(alt.channels["theta"]), axis=1)
    err_full = np.linalg.norm(_tip(full) - rigid_tip(full.channels["theta"]), axis=1)
    m: dict[str, Any] = {
        "coupling": "alternate", "coupling_effect_m": float(np.max(d)),
        "coupling_effect_rms_m": float(rms(d)),
        "joint_angle_effect_rad": float(np.max(np.abs(full.channels["theta"]
                                                      - alt.channels["theta"]))),
        "tip_position_error_max_m": float(np.max(err_alt)),
        "full_tip_position_error_max_m": float(np.max(err_full)),
        "accuracy_change_m": float(np.max(err_alt) - np.max(err_full)),
        "tip_deflection_max_m": float(np.max(np.abs(alt.channels["tip_deflection"]))),
        "full_energy_balance_rel": full.metrics.get("energy_balance_rel"),
        "full_wall_time_s": full.metrics.get("wall_time_s"),
    }
    alt.channels["coupling_effect"] = d
    alt.units["coupling_effect"] = "m"
    alt.metrics.update(m)
    return alt
