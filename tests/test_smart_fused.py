"""The fused sampled loop of a smart beam (flexdyn.control.smart_beam.simulate_loop, default
path): the law folded into one block-diagonal map per control period in the real modal form
of the loop's own transition matrix. Checked against the numpy reference loop (plant and law
stepped separately, books summed step by step) to round-off for the open loop, saturated DVF,
PPF, voltage PD and LQG on the bare patched and the Zener-layered beam; its fall-back where
the form does not apply (an unstable sampled loop); the command bound that ends the per-step
saturation check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.beam.layers import ConstrainedLayer
from flexdyn.beam.piezo import PZT_5H, collocated_pair
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.beam.viscoelastic import Zener
from flexdyn.control.lqg import ModalLQG
from flexdyn.control.smart_beam import build_smart_plant, sampled_loop_matrix, simulate_loop
from flexdyn.control.vibration_feedback import (
    DirectVelocityFeedback,
    PositivePositionFeedback,
    VoltagePD,
    spectral_radius,
)
from flexdyn.sim.integrators import single_threaded_blas
from tolerances import LAYER_ENERGY_EXACT, SMART_FUSED_EQUAL_REL

L, B, H, TP = 0.3, 0.03, 2e-3, 0.25e-3
PROPS = BeamProperties.from_material(L, ALUMINIUM, Section.rect(B, H))
PAIR = collocated_pair(PZT_5H, 0.01, 0.06, TP, B)
DT = 1e-4
CHANNELS = ("tip", "x", "voltage", "kinetic", "potential", "work_in", "work_diss")


@pytest.fixture(scope="module")
def plants():
    with single_threaded_blas():
        bare = build_smart_plant(PROPS, H, PAIR, [0], [1], n_modes=4, elements=30,
                                 zeta_s=0.01)
        f1 = float(bare.omega[0]) / (2 * math.pi)
        layer = ConstrainedLayer(0.08, L, B, 0.25e-3, Zener.fit(1.0e6, 1.0, 2 * math.pi * f1),
                                 1000.0, 0.5e-3, ALUMINIUM)
        layered = build_smart_plant(PROPS, H, PAIR, [0], [1], layers=[layer], n_modes=4,
                                    elements=30, zeta_s=0.01)
    return {"bare": bare, "layered": layered}


def _laws(plant, limit: float) -> dict:
    model = plant.patched_model
    sgn = plant.residue_sign()
    cap = float(plant.capacitance[0])
    return {
        "open_loop": None,
        "dvf": DirectVelocityFeedback(plant.dvf_gain(0.02), sgn, m=1, voltage_limit=limit),
        "ppf": PositivePositionFeedback(0.5 / abs(model.dc_gain()), float(plant.omega[0]), 0.3,
                                        sgn, m=1, voltage_limit=limit),
        "voltage_pd": VoltagePD(0.02, plant.dvf_gain(0.02) * cap, cap, sgn, m=1,
                                voltage_limit=limit),
        "lqg": ModalLQG(model, 3, 0.03, voltage_limit=limit),
    }


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    scale = float(np.max(np.abs(b)))
    return float(np.max(np.abs(a - b))) / scale if scale > 0 else float(np.max(np.abs(a)))


@pytest.mark.parametrize("which", ["bare", "layered"])
def test_fused_loop_equals_the_numpy_reference(plants, which) -> None:
    plant = plants[which]
    x0 = plant.static_state(2e-3)
    with single_threaded_blas():
        for name, law in _laws(plant, 10.0).items():
            fused = simulate_loop(plant, law, x0, DT, 0.06, 3)
            ref = simulate_loop(plant, law, x0, DT, 0.06, 3, backend="numpy")
            assert fused.stepping == "fused" and ref.stepping == "numpy", name
            for key in CHANNELS:
                assert _rel(getattr(fused, key), getattr(ref, key)) <= SMART_FUSED_EQUAL_REL, (
                    name, key, _rel(getattr(fused, key), getattr(ref, key)))
            assert fused.voltage_peak == pytest.approx(ref.voltage_peak,
                                                       rel=SMART_FUSED_EQUAL_REL), name
            assert fused.energy_balance_rel is None or (
                fused.energy_balance_rel < LAYER_ENERGY_EXACT), name
            if law is None:
                assert fused.checked_steps == 0 and fused.voltage_peak == 0.0
            else:
                # 10 V saturates every law at the start; the bound ends the per-step check
                assert fused.saturated_steps > 0, name
                assert fused.voltage_peak == pytest.approx(10.0), name


def test_command_bound_ends_the_per_step_check_and_keeps_the_peak(plants) -> None:
    plant = plants["layered"]
    x0 = plant.static_state(2e-3)
    law = DirectVelocityFeedback(plant.dvf_gain(0.02), plant.residue_sign(), m=1,
                                 voltage_limit=150.0)
    with single_threaded_blas():
        fused = simulate_loop(plant, law, x0, DT, 0.3, 10)
        stepped = simulate_loop(plant, law, x0, DT, 0.3, 10, fused=False)
    steps = len(fused.t) * 10 - 10
    assert stepped.stepping == "stepped"
    assert 0 < fused.checked_steps < steps // 4  # the check ends early in the decay
    assert fused.saturated_steps == 0
    # the peak of every step, kept by the bound: equal to the stepped loop's
    assert fused.voltage_peak == pytest.approx(stepped.voltage_peak, rel=SMART_FUSED_EQUAL_REL)
    for key in CHANNELS:
        assert _rel(getattr(fused, key), getattr(stepped, key)) <= SMART_FUSED_EQUAL_REL, key


def test_unstable_sampled_loop_is_stepped(plants) -> None:
    plant = plants["bare"]
    sgn = plant.residue_sign()
    law = DirectVelocityFeedback(1e3 * plant.dvf_gain(0.02), sgn, m=1)
    with single_threaded_blas():
        assert spectral_radius(sampled_loop_matrix(plant, law, DT)) > 1.0
        x0 = plant.static_state(1e-3)
        run = simulate_loop(plant, law, x0, DT, 0.005, 5)
        ref = simulate_loop(plant, law, x0, DT, 0.005, 5, fused=False)
    assert run.stepping == "stepped"
    np.testing.assert_array_equal(run.tip, ref.tip)


def test_undamped_open_loop_is_fused_with_closed_books() -> None:
    with single_threaded_blas():
        plant = build_smart_plant(PROPS, H, PAIR, [0], [1], n_modes=3, elements=20)
        x0 = plant.static_state(1e-3)
        run = simulate_loop(plant, None, x0, DT, 0.05, 5)
        ref = simulate_loop(plant, None, x0, DT, 0.05, 5, backend="numpy")
    assert run.stepping == "fused"  # every pole on the unit circle, but no book to telescope
    assert np.all(run.work_diss == 0.0) and np.all(run.work_in == 0.0)
    assert _rel(run.tip, ref.tip) <= SMART_FUSED_EQUAL_REL
    total = run.kinetic + run.potential
    assert np.max(np.abs(total - total[0])) <= SMART_FUSED_EQUAL_REL * total[0]
