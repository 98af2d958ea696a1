"""The position-only adaptive law on S0's flexible-beam assembly instead of the
rigid object (same controller, same 1 kHz zero-order hold; the plant integrated at 0.2 ms). Short
runs: the closed loop stays bounded, the welds hold, the tracking error falls from its initial
offset, and the tracking result is converged in the integration step (the torque steps of the
zero-order hold excite the beam's highest modes, whose energy needs finer steps than the
tracking does: measured energy_balance_rel 6.5e-4 at 0.2 ms, 4.2e-5 at 0.05 ms, while the final
error changes by 2e-7 m over 0.5 s). The shipped study runs the full 20 s case and reports
what happens."""

from __future__ import annotations

import numpy as np
import pytest

import flexdyn.studies.s3.runner as S
from flexdyn.scenario.loader import load_scenario
from flexdyn.sim.integrators import IntegratorSettings


def run(dt: float, duration: float):  # noqa: ANN201
    model, reg, cfg = S.build_s3(load_scenario("s3"))
    old = S.FLEX_DT
    S.FLEX_DT = dt
    try:
        return S.run_case(model, reg, cfg, "adaptive_position_only_flexible",
                          IntegratorSettings("rk4", 1e-3, duration, 1e-2), progress=False), cfg
    finally:
        S.FLEX_DT = old


def test_position_only_law_on_the_flexible_beam() -> None:
    res, cfg = run(S.FLEX_DT, 1.0)
    m = res.metrics
    assert res.status == "ok" and m["diverged_at_s"] is None
    assert m["max_constraint_residual_m"] < 1e-9 and m["max_constraint_residual_rad"] < 1e-9
    e0 = np.linalg.norm(np.asarray(cfg["initial_offset"])[:2])
    assert m["final_position_error_m"] < 0.5 * e0
    assert res["q"].shape[1] > 9  # the plant really carries the beam's modal coordinates
    fine, _ = run(S.FLEX_DT / 2, 1.0)
    # converged to a few percent (measured 2.2 % between 0.2 and 0.1 ms at 1 s, 2e-4 relative
    # at 0.5 s): the flexible closed loop is lightly damped and sensitive, so the 0.2 ms study
    # step gives its tracking numbers to that precision, not better
    assert fine.metrics["final_position_error_m"] == pytest.approx(
        m["final_position_error_m"], rel=5e-2)
