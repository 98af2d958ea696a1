"""Projection at the output samples (``project_at_output`` of the integrator protocol,
``[analysis] project_at = "output"``): the generic fixed-step loop projects only before it
records a sample, and on the shipped two-UR5 tube the recorded trajectory equals the one
projected after every step to the drift RK4 leaves between samples."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.assembly.spatial import AssemblySystem3D
from flexdyn.errors import NonPhysicalError
from flexdyn.runners.assembly import run_assembly
from flexdyn.scenario.loader import load_scenario
from flexdyn.sim.integrators import IntegratorSettings, integrate
from tolerances import PROJECT_AT_OUTPUT_Q_REL, PROJECT_AT_OUTPUT_V_REL


class _Decay:
    """x' = -x with a counting projection (the identity)."""

    units: dict = {}

    def __init__(self, at_output: bool) -> None:
        self.project_at_output = at_output
        self.times: list[float] = []

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        return -x

    def project(self, t: float, x: np.ndarray) -> np.ndarray:
        self.times.append(t)
        return x

    def outputs(self, t: float, x: np.ndarray) -> dict:
        return {"x": x.copy()}


@pytest.mark.parametrize("at_output, calls", [(False, 10), (True, 3)])
def test_generic_loop_projects_at_output_samples_only(at_output: bool, calls: int) -> None:
    sys_ = _Decay(at_output)
    settings = IntegratorSettings(method="rk4", dt=0.1, duration=1.0, output_dt=0.4)
    integrate(sys_, np.ones(1), settings, progress=False)
    assert len(sys_.times) == calls
    if at_output:  # the samples at 0.4 and 0.8 s and the end
        np.testing.assert_allclose(sys_.times, [0.4, 0.8, 1.0], rtol=0.0, atol=1e-12)


def test_bad_project_at_is_a_named_error() -> None:
    with pytest.raises(NonPhysicalError, match="project_at") as info:
        AssemblySystem3D(None, project_at="sample")  # checked before the assembly is read
    assert "'sample'" in str(info.value) and isinstance(info.value, ValueError)


def test_output_projection_matches_every_step_projection() -> None:
    short = load_scenario("dual-arm-3d-beam").with_overrides(
        {"simulation.duration": 0.02, "simulation.output_dt": 0.005, "outputs.plots": False})
    runs = {a: run_assembly(short.with_overrides({"analysis.project_at": a}),
                            progress=False)["main"] for a in ("step", "output")}
    s, o = runs["step"], runs["output"]
    assert o.metrics["max_constraint_residual_m"] < 1e-12
    assert o.metrics["max_constraint_residual_rad"] < 1e-12
    for ch, tol in (("q", PROJECT_AT_OUTPUT_Q_REL), ("v", PROJECT_AT_OUTPUT_V_REL)):
        rel = np.max(np.abs(o[ch] - s[ch])) / np.max(np.abs(s[ch]))
        assert rel <= tol, (ch, rel)
