"""Smart-beam plant and scenario: the shipped smart-cantilever through the CLI (its
metrics, plots and the settle-time ordering), the hybrid check (a constrained layer plus DVF on
spans that do not overlap: the damping added by DVF equals its first-order increment on the
layered beam), the exact sampled loop against the law called as a controller, and its energy
books with a Zener layer under PPF."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from flexdyn.beam.electromechanical import PiezoBeamModel
from flexdyn.beam.fem_basis import FEMBasis
from flexdyn.beam.layers import ConstrainedLayer
from flexdyn.beam.piezo import PZT_5H, collocated_pair
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.beam.viscoelastic import Zener
from flexdyn.cli import main
from flexdyn.control.smart_beam import (
    build_smart_plant,
    modal_form,
    sampled_loop_matrix,
    simulate_loop,
)
from flexdyn.control.vibration_feedback import (
    DirectVelocityFeedback,
    PositivePositionFeedback,
    simulate_sampled,
    spectral_radius,
)
from flexdyn.errors import NonPhysicalError
from flexdyn.sim.integrators import single_threaded_blas
from tolerances import (
    FEM_BASIS_NODAL_ABS,
    FEM_BASIS_SLOPE_ABS,
    HYBRID_ADDITIVITY_REL,
    KERNEL_EQUIV_REL,
    LAYER_ENERGY_EXACT,
    LAYER_LOGDEC_REL,
    PD_DVF_EQUAL,
    SMART_LOOP_EQUAL_REL,
    SMART_MODAL_BOOKS_REL,
    SMART_MODAL_FULL_REL,
    SMART_MODAL_INVARIANCE,
    SMART_MODAL_TRUNCATED_TIP_REL,
    SMART_SETTLE_CLOSED_FORM_REL,
    SMART_VOLTAGE_LIMIT_SLACK,
)

L, B, H, TP = 0.3, 0.03, 2e-3, 0.25e-3
PROPS = BeamProperties.from_material(L, ALUMINIUM, Section.rect(B, H))
PAIR = collocated_pair(PZT_5H, 0.01, 0.06, TP, B)
ACTIVE = ("dvf", "ppf", "lqg", "hybrid")
CASES = ("open_loop", "dvf", "ppf", "lqg", "free_layer", "constrained_layer", "hybrid")
METRICS = ("zeta_mode1", "zeta_mode2", "zeta_mode3", "settle_time_s", "piezo_voltage_peak_v",
           "energy_balance_rel")


def _core(f_hz: float, eta: float = 1.0) -> Zener:
    return Zener.fit(1.0e6, eta, 2 * math.pi * f_hz)


@pytest.fixture(scope="module")
def cantilever_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("smart") / "run"
    code = main(["run", "smart-cantilever", "--out", str(out), "--no-progress"])
    assert code == 0
    return out, json.loads((out / "metrics.json").read_text())


def test_smart_cantilever_writes_every_metric_and_plot(cantilever_run) -> None:
    out, metrics = cantilever_run
    cases = metrics["cases"]
    assert tuple(cases) == CASES
    for name, m in cases.items():
        assert m["status"] == "ok", (name, m)
        for key in METRICS:
            assert m[key] is not None, (name, key)
        assert m["closed_loop_stable"] and m["sampled_spectral_radius"] < 1.0, name
        assert m["energy_balance_rel"] < LAYER_ENERGY_EXACT, name
        assert ("loss_factor_mode1" in m) == (name in ("free_layer", "constrained_layer",
                                                       "hybrid")), name
    for name in ("free_layer", "constrained_layer"):
        assert cases[name]["loss_factor_mode1"] > 0.0
        # a layer damps mode 1 by about half its loss factor beyond the structural damping
        assert cases[name]["zeta_mode1"] > cases["open_loop"]["zeta_mode1"]
    assert cases["open_loop"]["piezo_voltage_peak_v"] == 0.0
    for name in ACTIVE:
        peak = cases[name]["piezo_voltage_peak_v"]
        assert 0.0 < peak <= 150.0 * (1 + SMART_VOLTAGE_LIMIT_SLACK), name
    assert cases["dvf"]["largest_stable_sampled_gain"] > cases["dvf"]["gain"]
    for png in ("bode_collocated.png", "dvf_root_locus.png", "tip_response.png"):
        assert (out / png).stat().st_size > 1000, png


def test_every_active_case_settles_before_the_open_loop(cantilever_run) -> None:
    cases = cantilever_run[1]["cases"]
    t_open = cases["open_loop"]["settle_time_s"]
    assert t_open is not None
    # the open loop decays as exp(-zeta_s omega_1 t): 2 % after ln(50) / (zeta_s omega_1)
    z, f1 = cases["open_loop"]["zeta_mode1"], cases["open_loop"]["frequency_mode1_hz"]
    assert t_open == pytest.approx(math.log(50.0) / (z * 2 * math.pi * f1),
                                   rel=SMART_SETTLE_CLOSED_FORM_REL)
    for name in ACTIVE:
        assert cases[name]["settle_time_s"] < t_open, name
    # the hybrid adds DVF's damping to the layer's
    assert cases["hybrid"]["settle_time_s"] < cases["constrained_layer"]["settle_time_s"]


@pytest.fixture(scope="module")
def layered():
    with single_threaded_blas():
        bare = build_smart_plant(PROPS, H, PAIR, [0], [1], n_modes=4, elements=30)
        f1 = float(bare.omega[0]) / (2 * math.pi)
        layer = ConstrainedLayer(0.08, L, B, 0.25e-3, _core(f1), 1000.0, 0.5e-3, ALUMINIUM)
        plant = build_smart_plant(PROPS, H, PAIR, [0], [1], layers=[layer], n_modes=4,
                                  elements=30)
    return bare, plant


def test_hybrid_damping_adds_the_dvf_increment_of_the_layered_beam(layered) -> None:
    _, plant = layered
    with single_threaded_blas():
        _, zeta_layer, _ = plant.modal_damping(plant.closed_loop(None), 1)
        # the gain whose first-order increment on the layered beam is half zeta_layer
        g = plant.dvf_gain(0.5 * float(zeta_layer[0]))
        law = DirectVelocityFeedback(g, plant.residue_sign(), m=1)
        _, zeta_hybrid, mac = plant.modal_damping(plant.closed_loop(law), 1)
    r = abs(float(plant.residues()[0]))
    increment = g * r / (2.0 * float(plant.omega[0]))
    assert increment >= 0.25 * zeta_layer[0]
    assert mac[0] > 0.99
    added = zeta_hybrid[0] - zeta_layer[0]
    assert added == pytest.approx(increment, rel=HYBRID_ADDITIVITY_REL)
    assert zeta_layer[0] > 0.01  # the layer itself damps (no structural damping here)


def test_sampled_loop_equals_the_law_called_as_a_controller(layered) -> None:
    bare, _ = layered
    pb = bare.patched
    model = PiezoBeamModel(FEMBasis(bare.beam, 4), pb, damping=0.0)
    g = bare.dvf_gain(0.02)
    x0 = bare.static_state(1e-3)
    dt, T = 1e-4, 0.05
    with single_threaded_blas():
        law = DirectVelocityFeedback(g, bare.residue_sign(), m=1, voltage_limit=10.0)
        ours = simulate_loop(bare, law, x0, dt, T)
        # the plant's coordinates q are the FEM basis' (M = I): z = Phi^T q
        z0 = np.concatenate([model.Phi.T @ x0[:4], model.Phi.T @ x0[4:]])
        ref = simulate_sampled(model, DirectVelocityFeedback(g, bare.residue_sign(), m=1,
                                                             voltage_limit=10.0), z0, dt, T)
    scale = np.max(np.abs(ref.tip))
    assert np.max(np.abs(ours.tip - ref.tip)) / scale < SMART_LOOP_EQUAL_REL
    assert ours.voltage_peak == pytest.approx(float(np.max(np.abs(ref.u))),
                                              rel=SMART_LOOP_EQUAL_REL)
    assert ours.voltage_peak == pytest.approx(10.0)  # saturated


def test_zener_layer_under_ppf_closes_the_energy_books(layered) -> None:
    _, plant = layered
    model = plant.patched_model
    with single_threaded_blas():
        law = PositivePositionFeedback(0.5 / abs(model.dc_gain()), float(plant.omega[0]), 0.3,
                                       plant.residue_sign(), m=1)
        assert spectral_radius(sampled_loop_matrix(plant, law, 1e-4)) < 1.0
        run = simulate_loop(plant, law, plant.static_state(1e-3), 1e-4, 0.2, 5)
    assert run.energy_balance_rel < LAYER_ENERGY_EXACT
    assert run.work_diss[-1] > 0.0 and abs(run.work_in[-1]) > 0.0


def test_static_state_refuses_a_supported_tip() -> None:
    plant = build_smart_plant(PROPS, H, PAIR, [0], [1], n_modes=2, elements=8,
                              bc="clamped-clamped")
    with pytest.raises(NonPhysicalError, match="tip flexibility"):
        plant.static_state(1e-3)


def test_compiled_loop_matches_numpy_reference(layered) -> None:
    _, plant = layered
    model = plant.patched_model
    with single_threaded_blas():
        for law in (None, DirectVelocityFeedback(plant.dvf_gain(0.02), plant.residue_sign(), m=1,
                                                 voltage_limit=10.0),
                    PositivePositionFeedback(0.5 / abs(model.dc_gain()), float(plant.omega[0]),
                                             0.3, plant.residue_sign(), m=1,
                                             voltage_limit=10.0)):
            x0 = plant.static_state(1e-3)
            a = simulate_loop(plant, law, x0, 1e-4, 0.02, 3, backend="numba")
            b = simulate_loop(plant, law, x0, 1e-4, 0.02, 3, backend="numpy")
            assert np.max(np.abs(a.x - b.x)) <= KERNEL_EQUIV_REL * np.max(np.abs(b.x))
            assert np.max(np.abs(a.work_diss - b.work_diss)) <= (
                KERNEL_EQUIV_REL * np.max(np.abs(b.work_diss)))
            work = max(np.max(np.abs(b.work_in)), np.max(np.abs(b.work_diss)))
            assert np.max(np.abs(a.work_in - b.work_in)) <= KERNEL_EQUIV_REL * work
            np.testing.assert_array_equal(a.voltage.shape, b.voltage.shape)
            assert a.voltage_peak == pytest.approx(b.voltage_peak, rel=KERNEL_EQUIV_REL)


SMALL = """
[scenario]
name = "small-smart"
kind = "smart-beam"

[smart_beam]
length = 0.3
E = 70.0e9
rho = 2700.0
width = 0.03
thickness = 0.002
elements = 20
modes = 3
damping_ratio = 0.01

[[piezo]]
name = "pair"
x1 = 0.01
x2 = 0.06
thickness = 0.25e-3
width = 0.03

[[controllers]]
name = "pd"
kind = "voltage-pd"
kp = 0.0
kd = {kd}

[[controllers]]
name = "dvf"
kind = "dvf"
gain = {gain}

[[cases]]
name = "pd"
controller = "pd"

[[cases]]
name = "dvf"
controller = "dvf"

[simulation]
dt = 1e-4
duration = 0.01
"""


def test_scenario_voltage_pd_is_dvf_with_g_equal_kv_over_cp() -> None:
    from flexdyn.runners.smart_beam import build_smart_setup
    from flexdyn.scenario.loader import loads_scenario

    kd = 1e-4  # s
    cap = collocated_pair(PZT_5H, 0.01, 0.06, TP, B)[1].capacitance
    sc = loads_scenario(SMALL.format(kd=kd, gain=kd / cap))
    with single_threaded_blas():
        su = build_smart_setup(sc)
        plant = su.plants[()]
        lam_pd = np.sort_complex(np.linalg.eigvals(plant.closed_loop(su.laws["pd"])))
        lam_dvf = np.sort_complex(np.linalg.eigvals(plant.closed_loop(su.laws["dvf"])))
        res = sc.run()
    np.testing.assert_allclose(lam_pd, lam_dvf, rtol=PD_DVF_EQUAL)
    assert res.metrics["pd"]["zeta_mode1"] == pytest.approx(res.metrics["dvf"]["zeta_mode1"],
                                                            rel=PD_DVF_EQUAL)
    assert res.metrics["dvf"]["zeta_mode1"] > 0.01  # above the structural damping


def test_fem_basis_shapes_on_an_unequal_mesh_interpolate_the_nodal_modes() -> None:
    from flexdyn.beam.fem import FEMBeam, mesh_with_nodes_at

    nodes = mesh_with_nodes_at(L, [0.01, 0.06], 20)  # 0.015 m grid plus the patch edges
    beam = FEMBeam(PROPS, None, bc="clamped-free", nodes=nodes)
    assert not beam.uniform_mesh
    basis = FEMBasis(beam, 3)
    iv = [beam.dof_index(k, "v") for k in range(len(nodes))]
    it = [beam.dof_index(k, "theta_z") for k in range(len(nodes))]
    full = np.zeros((beam.ndof, 3))
    full[:] = basis.vectors
    np.testing.assert_allclose(basis.shapes(nodes, "v", 0), full[iv], rtol=0,
                               atol=FEM_BASIS_NODAL_ABS)
    np.testing.assert_allclose(basis.shapes(nodes, "v", 1), full[it], rtol=0,
                               atol=FEM_BASIS_SLOPE_ABS)
    # inside an element: the Hermite cubic of its own length
    x = 0.5 * (nodes[1] + nodes[2])
    le = nodes[2] - nodes[1]
    mid = 0.5 * (full[iv[1]] + full[iv[2]]) + le / 8 * (full[it[1]] - full[it[2]])
    np.testing.assert_allclose(basis.shapes([x], "v", 0)[0], mid, rtol=0,
                               atol=FEM_BASIS_NODAL_ABS)


def _logdec_loss_factor(t: np.ndarray, y: np.ndarray, t_skip: float) -> float:
    """Loss factor 2 sigma w_d / (w_d^2 - sigma^2) of a decay from the peaks of y after
    t_skip (parabolic peak refinement, straight-line fit of log peak against time)."""
    i = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    a, b, c = y[i - 1], y[i], y[i + 1]
    d = 0.5 * (a - c) / (a - 2 * b + c)
    tp = t[i] + d * (t[1] - t[0])
    yp = b - 0.25 * (a - c) * d
    sel = tp > t_skip
    sigma = -np.polyfit(tp[sel], np.log(yp[sel]), 1)[0]
    wd = 2 * math.pi * (sel.sum() - 1) / (tp[sel][-1] - tp[sel][0])
    return 2 * sigma * wd / (wd**2 - sigma**2)


def test_modal_form_of_every_state_equals_the_dense_stepping(layered) -> None:
    _, plant = layered
    lam = np.linalg.eigvals(plant.A)
    pairs = int(np.sum(lam.imag > 1e-9 * np.abs(lam).max()))
    form = modal_form(plant, pairs, plant.N - 2 * pairs)
    # span T is A-invariant and Lam its block-diagonal action
    assert np.abs(plant.A @ form.T - form.T @ form.Lam).max() <= (
        SMART_MODAL_INVARIANCE * np.abs(plant.A).max() * np.abs(form.T).max())
    x0 = plant.static_state(1e-3)
    law = DirectVelocityFeedback(plant.dvf_gain(0.02), plant.residue_sign(), m=1,
                                 voltage_limit=10.0)
    with single_threaded_blas():
        dense = simulate_loop(plant, law, x0, 1e-4, 0.05, 5, form="dense")
        modal = simulate_loop(plant, law, x0, 1e-4, 0.05, 5, modal=form)
    assert np.max(np.abs(modal.tip - dense.tip)) <= SMART_MODAL_FULL_REL * np.max(
        np.abs(dense.tip))
    assert modal.voltage_peak == pytest.approx(dense.voltage_peak, rel=SMART_MODAL_FULL_REL)
    # the modal loop books the dissipation's state-state part as endpoint forms (Stein
    # equation), the dense loop step by step: the same energies
    for a, b in ((modal.work_diss, dense.work_diss), (modal.work_in, dense.work_in),
                 (modal.potential, dense.potential)):
        assert np.max(np.abs(a - b)) <= SMART_MODAL_BOOKS_REL * np.max(np.abs(b))


def test_truncated_modal_form_keeps_the_layer_damping_and_the_energy_books(layered) -> None:
    _, plant = layered
    form = modal_form(plant)  # n_modes pairs and the plant's relaxation states
    assert form.T.shape[1] == 2 * plant.n_modes + plant.relaxation_states < plant.N
    x0 = plant.static_state(1e-3)
    law = DirectVelocityFeedback(plant.dvf_gain(0.02), plant.residue_sign(), m=1,
                                 voltage_limit=10.0)
    with single_threaded_blas():
        dense = simulate_loop(plant, law, x0, 1e-4, 0.2, 5, form="dense")
        run = simulate_loop(plant, law, x0, 1e-4, 0.2, 5)
        assert np.max(np.abs(run.tip - dense.tip)) <= SMART_MODAL_TRUNCATED_TIP_REL * np.max(
            np.abs(dense.tip))
        assert run.energy_balance_rel < LAYER_ENERGY_EXACT
        assert run.work_diss[-1] > 0.0 and abs(run.work_in[-1]) > 0.0
        # free decay of the first kept pair, stepped: the layer's loss factor of mode 1
        xi0 = np.zeros(form.T.shape[1])
        xi0[0] = 1.0
        x1 = form.T @ xi0
        x1 *= 1e-3 / abs(float(x1[: plant.n] @ plant.tip_row))
        T1 = 2 * math.pi / abs(form.lam[0])
        decay = simulate_loop(plant, None, x1, T1 / 200, 30 * T1)
    eta = _logdec_loss_factor(decay.t, decay.tip, 4 * T1)
    assert abs(eta / plant.loss.loss_factors[0] - 1.0) < LAYER_LOGDEC_REL
    assert decay.energy_balance_rel < LAYER_ENERGY_EXACT
