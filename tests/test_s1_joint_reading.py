"""S1's flexible-joint reading (Table 4's joint stiffnesses, eps = 1 / Ks2 = 0.4): no time-scale
separation, so the singular-perturbation composite (S1's slow DSC + fast backstepping) is
unstable about a rest pose on both joint readings: its sampled closed loop has an eigenvalue
with positive real part. That is why the study ships the full-order dynamic surface law through
the joint deflection (FlexJointDSC) for the ``joint_*`` cases (docstring of
flexdyn/studies/s1/runner.py)."""

from __future__ import annotations

import numpy as np
import pytest

import flexdyn.studies.s1.runner as s1r
from flexdyn.scenario.schema import Validator


@pytest.mark.parametrize("case", ["joint_nominal", "joint_heavy"])
def test_singular_perturbation_composite_is_unstable_on_the_joint_reading(case: str) -> None:
    cfg = Validator("test").table({}, s1r.S1, "")
    cfg.update(fast_modes="all", fast_law="backstepping")
    z, s, _ = s1r.closed_loop_eigenvalues(cfg, case, [0.1, 0.1])
    assert np.max(np.abs(z)) > 1.0  # outside the unit circle: the sampled loop diverges
    k = int(np.argmax(s.real))
    assert s[k].real > 0.1  # a growth rate well above the finite-difference noise (~1e-6 1/s)
