"""LQG vibration control of a patched cantilever: Riccati residuals, separation,
target damping on the design model, spillover of a 3-mode design on the full FEM model."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize

from flexdyn.beam.electromechanical import PiezoBeamModel, match_modes
from flexdyn.beam.fem_basis import FEMBasis
from flexdyn.beam.piezo import PZT_5H, PatchedBeam, collocated_pair
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.control.lqg import ModalLQG, care_residual
from flexdyn.control.vibration_feedback import PatchMeasurement
from flexdyn.errors import NonPhysicalError
from tolerances import LQG_RICCATI_RESIDUAL, LQG_SEPARATION_REL, LQG_TARGET_ZETA_REL

L, B, H, TP = 0.5, 0.03, 2e-3, 0.5e-3
ZETA_S = 0.005
TARGET = 0.05


@pytest.fixture(scope="module")
def setup():
    props = BeamProperties.from_material(L, ALUMINIUM, Section.rect(B, H))
    act, sen = collocated_pair(PZT_5H, 0.02, 0.12, TP, B)
    pb = PatchedBeam(props, [act, sen], depth_y=H)
    model = PiezoBeamModel(FEMBasis(pb.fem_beam(50), 10), pb, damping=ZETA_S)
    return model, ModalLQG(model, 3, TARGET)


def test_riccati_residuals(setup):
    _, lqg = setup
    assert max(lqg.riccati_residuals) <= LQG_RICCATI_RESIDUAL
    A, B_, C = lqg.design
    # the residual function itself flags a wrong solution
    assert care_residual(A, B_, lqg.Q, lqg.R, 1.01 * lqg.P) > 1e-3


def test_target_damping_on_design_model(setup):
    _, lqg = setup
    assert lqg.controllable.all()
    A, B_, _ = lqg.design
    _, zeta, _ = match_modes(lqg._red, A - B_ @ lqg.K)
    np.testing.assert_allclose(zeta, TARGET, rtol=LQG_TARGET_ZETA_REL)
    _, zo, _ = match_modes(lqg._red, (A - lqg.L @ lqg.design[2]))
    np.testing.assert_allclose(zo, lqg.observer_zeta, rtol=LQG_TARGET_ZETA_REL)


def test_separation_principle(setup):
    _, lqg = setup
    lam = np.linalg.eigvals(lqg.design_closed_loop())
    ref = np.concatenate([lqg.regulator_poles(), lqg.observer_poles()])
    cost = np.abs(lam[:, None] - ref[None, :]) / np.abs(ref)[None, :]
    i, j = scipy.optimize.linear_sum_assignment(cost)
    assert cost[i, j].max() <= LQG_SEPARATION_REL


@pytest.mark.parametrize("target", [0.02, TARGET])
def test_three_mode_design_on_full_model_spillover(setup, target):
    model, lqg = setup
    if target != TARGET:
        lqg = ModalLQG(model, 3, target)
    res = lqg.spillover(model)
    lam = np.linalg.eigvals(lqg.closed_loop(model))
    assert res["max_real"] == pytest.approx(lam.real.max())
    assert res["stable"] == (lam.real.max() < 0)
    zeta = res["zeta"]
    if target == 0.02:  # a gentle design: stable on all ten FEM modes, modes 1-2 damped
        assert res["stable"]
        assert np.all(zeta[:2] > 2 * ZETA_S)
    else:  # 5 %: spillover destabilises residual (unmodelled) modes, and it is reported
        assert not res["stable"]
        unstable = np.flatnonzero(zeta < 0)
        assert unstable.size and unstable.min() >= 3


def test_lqg_controller_protocol_and_errors(setup):
    model, lqg = setup
    lqg.reset()
    u0 = lqg(0.0, PatchMeasurement(np.array([1e-8]), np.array([0.0])))
    assert u0.shape == (1,) and u0[0] == 0.0  # zero observer state: no command yet
    u1 = lqg(1e-4, PatchMeasurement(np.array([1e-8]), np.array([0.0])))
    assert u1[0] != 0.0
    with pytest.raises(NonPhysicalError) as exc:
        ModalLQG(model, 3, 0.001)  # below the structural damping
    assert exc.value.name == "target_zeta"
