"""Study S4, group ``damping``: link 2 of the two-link arm clamped at joint 2 with its payload
as a tip body. The tip body in the smart-beam plant against the exact clamped-free beam with a
tip body; Oberst's formula for the full free layer (recomputed here from the scenario's
numbers), modal strain energy against the complex eigenvalue for the partial layer, the
collocated DVF's residue sign, interlacing, unconditional stability and small-gain formula,
the non-collocated critical gain, and the settling and energy books of every loop."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from exact_beams import tip_body_frequencies
from flexdyn.beam.layers import oberst_free_layer
from flexdyn.beam.viscoelastic import Zener
from flexdyn.cli import main as cli_main
from flexdyn.control.smart_beam import build_smart_plant
from flexdyn.errors import NonPhysicalError, ScenarioError
from flexdyn.flexarm import read_skeleton
from flexdyn.scenario.loader import load_scenario
from flexdyn.scenario.runner import run_scenario
from flexdyn.studies.s4.damping import VARIANTS, strip_of, tip_body_of
from tolerances import (
    DVF_CRITICAL_GAIN_REL,
    DVF_FIRST_ORDER_REL,
    HYBRID_ADDITIVITY_REL,
    LAYER_ENERGY_EXACT,
    LAYER_MSE_REL,
    OBERST_LOSS_REL,
    SMART_TIP_BODY_EXACT_REL,
)

ACTIVE = ("dvf_collocated", "voltage_pd", "hybrid")


@pytest.fixture(scope="module")
def runs() -> dict:
    sc = load_scenario("s4").with_overrides({"s4.groups": ["damping"]})
    return run_scenario(sc)


@pytest.mark.parametrize("c", [0.0, 0.02])
def test_tip_body_plant_equals_the_exact_beam_with_a_tip_body(c: float) -> None:
    """The URDF payload (c = 0) and the same body with its centre 20 mm beyond the end
    (static moment m c): the plant's first four frequencies against the exact frequency
    equation."""
    sk = read_skeleton("two_link_flexible")
    b, depth, _ = strip_of(sk)
    m, _, J = tip_body_of(sk)
    body = (m, m * c, J + m * c * c)
    plant = build_smart_plant(b, depth, [], [], [], n_modes=4, elements=64, tip_body=body)
    assert plant.patched_model is None and plant.b.shape == (4, 0)
    exact = tip_body_frequencies(b.EIz, b.rhoA, b.length, *body, 4)
    f = plant.omega / (2 * math.pi)
    assert np.max(np.abs(f / exact - 1)) <= SMART_TIP_BODY_EXACT_REL
    with pytest.raises(NonPhysicalError, match="tip_body"):
        build_smart_plant(b, depth, [], [], [], n_modes=2, elements=8, tip_body=(m, 1.0, J))


def test_every_case_runs_and_the_books_close(runs) -> None:
    assert list(runs) == [f"damping/{v}" for v in VARIANTS]
    for name, r in runs.items():
        m = r.metrics
        assert r.status == "ok", name
        for key in ("zeta_mode1", "zeta_mode2", "piezo_voltage_peak_v", "tip_settle_time_s",
                    "wall_time_s", "realtime_factor"):
            assert m[key] is not None, (name, key)
        if name == "damping/torsion_dvf":  # its modal loop keeps no energy books
            assert m["energy_balance_rel"] is None and m["closed_loop_stable"]
            continue
        assert m["energy_balance_rel"] < LAYER_ENERGY_EXACT, name
        assert m["closed_loop_stable"] and m["sampled_spectral_radius"] < 1.0, name
        assert ("loss_factor_mode1" in m) == ("layer" in name or "hybrid" in name), name
    assert runs["damping/open_loop"].metrics["piezo_voltage_peak_v"] == 0.0
    lim = load_scenario("s4").data["s4"]["damping_voltage_limit"]
    for v in ACTIVE:
        assert 0.0 < runs[f"damping/{v}"].metrics["piezo_voltage_peak_v"] <= lim


def test_open_loop_settles_as_its_structural_damping_predicts(runs) -> None:
    m = runs["damping/open_loop"].metrics
    z = load_scenario("s4").data["s4"]["damping_zeta_s"]
    assert m["zeta_mode1"] == pytest.approx(z, rel=1e-9)
    # a 2 % band of exp(-zeta omega t) on the first mode (the others start far smaller)
    t_ref = math.log(50.0) / (z * 2 * math.pi * m["frequency_mode1_hz"])
    assert m["tip_settle_time_s"] == pytest.approx(t_ref, rel=0.02)
    for v in VARIANTS[1:]:
        if v not in ("dvf_noncollocated", "torsion_dvf"):
            assert runs[f"damping/{v}"].metrics["tip_settle_time_s"] < m["tip_settle_time_s"], v


def test_full_free_layer_follows_oberst(runs) -> None:
    """Oberst's full formula at the Zener core's modulus at mode 1's frequency, rebuilt here
    from the scenario's numbers."""
    cfg = load_scenario("s4").data["s4"]
    m = runs["damping/free_layer_full"].metrics
    b, depth, width = strip_of(read_skeleton("two_link_flexible"))
    core = Zener.fit(cfg["damping_layer_modulus"], cfg["damping_layer_loss"],
                     2 * math.pi * m["bare_frequency_mode1_hz"])
    mu = complex(core.modulus(2 * math.pi * m["layer_frequency_mode1_hz"]))
    E1 = 12 * b.EIz / (width * depth ** 3)
    _, eta = oberst_free_layer(E1, depth, mu.real, cfg["damping_layer_thickness"],
                               mu.imag / mu.real)
    assert abs(m["loss_factor_mode1"] / eta - 1) <= OBERST_LOSS_REL
    assert m["zeta_mode1"] > 5 * runs["damping/open_loop"].metrics["zeta_mode1"]


def test_partial_layer_modal_strain_energy_against_complex_eigenvalue(runs) -> None:
    m = runs["damping/free_layer_partial"].metrics
    assert load_scenario("s4").data["s4"]["damping_layer_loss"] <= 0.3
    assert abs(m["mse_loss_factor_mode1"] / m["loss_factor_mode1"] - 1) <= LAYER_MSE_REL
    assert 0 < m["loss_factor_mode1"] < runs["damping/free_layer_full"].metrics[
        "loss_factor_mode1"]


def test_collocated_dvf_sign_interlacing_stability_and_small_gain(runs) -> None:
    m = runs["damping/dvf_collocated"].metrics
    assert m["residue_sign"] == 1.0 and m["residues_one_sign"] and m["sensor_equals_actuator"]
    assert m["zeros_interlace"]
    assert m["stable_every_gain"] and m["max_real_part_over_gains_1_s"] < 0
    zeta = np.array([m[f"small_gain_zeta_mode{k}"] for k in (1, 2, 3)])
    formula = np.array([m[f"small_gain_formula_mode{k}"] for k in (1, 2, 3)])
    assert formula[0] == pytest.approx(1e-3, rel=1e-12)
    assert np.all(np.abs(zeta / formula - 1) <= DVF_FIRST_ORDER_REL)
    # at the design gain: about the structural damping plus the added 0.02 on mode 1
    assert m["zeta_mode1"] == pytest.approx(0.025, rel=0.05)


def test_noncollocated_critical_gain(runs) -> None:
    m = runs["damping/dvf_noncollocated"].metrics
    signs = m["residue_signs"].split()
    assert signs[0] == "+" and "-" in signs[:5]
    assert m["critical_mode"] == 1 + signs.index("-")  # mode 2 is the first to go
    assert abs(m["critical_gain_v_per_a"] / m["critical_gain_predicted_v_per_a"] - 1) <= (
        DVF_CRITICAL_GAIN_REL)
    # at half the critical gain the wrong-sign mode has lost about half its damping
    assert m["zeta_mode2"] == pytest.approx(0.5 * load_scenario("s4").data["s4"][
        "damping_zeta_s"], rel=0.05)


def test_voltage_pd_and_hybrid(runs) -> None:
    pd = runs["damping/voltage_pd"].metrics
    dvf = runs["damping/dvf_collocated"].metrics
    cp = pd["kv_s"] / pd["gain"]  # K_v = g C_p: the derivative part is the DVF case
    assert cp > 0 and pd["zeta_mode1"] == pytest.approx(dvf["zeta_mode1"], rel=0.05)
    hy = runs["damping/hybrid"].metrics
    part = runs["damping/free_layer_partial"].metrics
    assert hy["zeta_layer_mode1"] == pytest.approx(part["zeta_mode1"], rel=1e-9)
    assert hy["dvf_increment_mode1"] >= 0.25 * hy["zeta_layer_mode1"]
    assert hy["hybrid_additivity_rel"] <= HYBRID_ADDITIVITY_REL
    assert hy["zeta_mode1"] > max(part["zeta_mode1"], dvf["zeta_mode1"])


def test_layer_over_the_pair_is_a_named_error() -> None:
    sc = load_scenario("s4").with_overrides({"s4.cases": ["damping/hybrid"],
                                             "s4.damping_layer_span": [0.0, 0.4]})
    with pytest.raises(ScenarioError, match="damping_layer_span"):
        run_scenario(sc)


def test_torsion_twist_pair_small_gain(runs) -> None:
    """The twist pair on the frame model of the strip: no bending residue, and the small-gain
    formula on the first two torsion modes; at the design gain torsion mode 1 gets about
    the structural damping plus the added 0.02."""
    m = runs["damping/torsion_dvf"].metrics
    assert m["bending_residue_max_rel"] < 1e-12
    zeta = np.array([m[f"small_gain_zeta_mode{k}"] for k in (1, 2)])
    formula = np.array([m[f"small_gain_formula_mode{k}"] for k in (1, 2)])
    assert formula[0] == pytest.approx(1e-3, rel=1e-12)
    assert np.all(np.abs(zeta / formula - 1) <= DVF_FIRST_ORDER_REL)
    assert m["zeta_mode1"] == pytest.approx(0.025, rel=0.05)
    f1, f2 = m["torsion_f1_hz"], m["torsion_f2_hz"]
    assert 50.0 < f1 < f2  # a torsion pair above the first two bending modes (6.3, 73 Hz)


def test_cli_writes_the_group(tmp_path: Path) -> None:
    """``flexdyn run s4 --case`` writes the damping metrics (every metric a JSON scalar)."""
    out = tmp_path / "o"
    assert cli_main(["run", "s4", "--case", "damping/dvf_noncollocated", "--out", str(out),
                     "--no-progress"]) == 0
    case = json.loads((out / "metrics.json").read_text())["cases"]["damping/dvf_noncollocated"]
    assert case["status"] == "ok" and case["critical_mode"] == 2
