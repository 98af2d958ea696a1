"""Benchmark of beams with piezoelectric patches (flexdyn.beam.piezo, electromechanical,
flexdyn.control.vibration_feedback).

Cost per simulated second [s] of an aluminium cantilever (10 FEM modes) stepped exactly at a
control period of 0.1 ms (10 kHz), for
- the bare beam (FEM basis of the uniform beam, no input),
- the patched beam under sampled DVF (a collocated PZT-5H pair; the law called every period),
- the patched beam under sampled PPF (a filter state advanced by the law),
and the cost per call of the floating-frame body's terms (mass_matrix + bias) with and without
the patch's generalised force (body_force) added.

Smart-beam loop (``smart_loop`` in the JSON; :func:`flexdyn.control.smart_beam.simulate_loop`,
the stepping of the ``smart-beam`` scenario kind): CPU time per simulated second at the 10 kHz
control period and 1 kHz output of the shipped smart-cantilever (L = 0.3 m, 4 bending modes,
4 s) for the bare uniform beam (the same FEM modes and structural damping, no patch, no
input: the reference), the patched beam open, under DVF, PPF, voltage PD and LQG, the
constrained-layer beam (Zener core) open, under DVF (the hybrid case) and PPF, and the
scenario's free Zener layer open, under DVF and PPF. Every case runs the same default path
(``stepping`` "fused": the law folded into one block-diagonal map per control period, a
layered beam keeping 4 complex pairs + 2 relaxation states of its 24 Ritz-reduction states,
a law with states adding them). ``ratio_to_bare`` (CPU time of the stepping and output parts
inside the call, the per-call set-up excluded alike; median of the repeats, the cases
interleaved) is the acceptance figure, ``worst_ratio`` its largest over the smart cases
(``worst_ratio_without_lqg`` beside it), target 1.5;
``ratio_to_bare_whole_call`` counts the set-up too, ``stepped_*`` are the figures of the
previous path (fused=False). Beside each cost: the run's energy balance, voltage peak, the
steps whose command was checked and saturated, its agreement with the stepped and the numpy
reference loops, and for a layered beam the tip error against the dense stepping of all 24
states. ``accuracy_*`` holds the accuracy of the modal stepping on the layered beams
(without structural damping): the kept eigenvalues' damping and frequency against the
full-mesh Zener model, the tip history against the dense stepping, the energy books, and the
loss factor read from a stepped free decay of mode 1 against the complex-eigenvalue loss
factor (target 3 %). The load average is recorded before and after.

Writes bench/results/smart.json with the machine information.

Usage: python bench/bench_smart.py [--quick] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.electromechanical import PiezoBeamModel
from flexdyn.beam.fem import FEMBeam
from flexdyn.beam.fem_basis import FEMBasis
from flexdyn.beam.floating import FloatingBeam
from flexdyn.beam.layers import ConstrainedLayer, FreeLayer, LayeredBeam, ViscoelasticSystem
from flexdyn.beam.piezo import PZT_5H, PatchedBeam, collocated_pair
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.beam.viscoelastic import Zener
from flexdyn.control.lqg import ModalLQG
from flexdyn.control.smart_beam import (
    SmartBeamPlant,
    build_smart_plant,
    modal_form,
    simulate_loop,
)
from flexdyn.control.vibration_feedback import (
    DirectVelocityFeedback,
    PositivePositionFeedback,
    VoltagePD,
    simulate_sampled,
)
from flexdyn.sim.integrators import single_threaded_blas

L, B, H, TP = 0.5, 0.03, 2e-3, 0.5e-3
PROPS = BeamProperties.from_material(L, ALUMINIUM, Section.rect(B, H))


def _median(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _cpu_median(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def _logdec_loss_factor(t: np.ndarray, y: np.ndarray, t_skip: float) -> float:
    """Loss factor 2 sigma w_d / (w_d^2 - sigma^2) of a decay read from the peaks of y after
    t_skip (parabolic peak refinement, straight-line fit of log peak against time)."""
    i = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    a, b, c = y[i - 1], y[i], y[i + 1]
    d = 0.5 * (a - c) / (a - 2 * b + c)
    tp = t[i] + d * (t[1] - t[0])
    yp = b - 0.25 * (a - c) * d
    sel = tp > t_skip
    sigma = -np.polyfit(tp[sel], np.log(yp[sel]), 1)[0]
    wd = 2 * np.pi * (sel.sum() - 1) / (tp[sel][-1] - tp[sel][0])
    return float(2 * sigma * wd / (wd**2 - sigma**2))


def _accuracy(plant: SmartBeamPlant, laws: dict, dt: float) -> dict:
    """Accuracy of the modal-form loop of a layered plant (the stepping the timing uses):
    the kept eigenvalues against the full-mesh Zener model's, the tip response against the
    dense stepping of every state of the Ritz reduction, the energy books, and the loss factor
    read from a free decay of mode 1 against the complex-eigenvalue one."""
    lb = LayeredBeam(plant.beam, plant.layers, base_thickness=plant.depth)
    full = ViscoelasticSystem(lb.M, lb.K0, lb.terms)
    lam_f = np.linalg.eigvals(full.A)
    lam_f = lam_f[lam_f.imag > 1e-9 * np.abs(lam_f).max()]
    lam_f = lam_f[np.argsort(np.abs(lam_f))][: plant.n_modes]
    form = modal_form(plant)
    lam_k = form.lam[form.lam.imag > 0]
    zeta = lambda lam: -lam.real / np.abs(lam)  # noqa: E731
    out = {"states": form.T.shape[1], "dense_states": plant.N,
           "relaxation_states": plant.relaxation_states,
           "zeta_rel_err_vs_full_mesh": (zeta(lam_k) / zeta(lam_f) - 1.0).tolist(),
           "frequency_rel_err_vs_full_mesh": (np.abs(lam_k) / np.abs(lam_f) - 1.0).tolist()}
    for name, law in laws.items():
        x0 = plant.static_state(2e-3)
        ref = simulate_loop(plant, law, x0, dt, 0.5, 10, form="dense")
        run = simulate_loop(plant, law, x0, dt, 0.5, 10)
        out[name] = {"tip_rel_err_vs_dense": float(np.abs(run.tip - ref.tip).max()
                                                   / np.abs(ref.tip).max()),
                     "energy_balance_rel": run.energy_balance_rel,
                     "energy_balance_rel_dense": ref.energy_balance_rel}
    # free decay of the first kept pair: the loss factor seen by the stepping
    xi0 = np.zeros(form.T.shape[1])
    xi0[0] = 1.0
    x0 = form.T @ xi0
    x0 *= 1e-3 / abs(float(x0[: plant.n] @ plant.tip_row))
    T1 = 2 * np.pi / abs(lam_k[0])
    run = simulate_loop(plant, None, x0, T1 / 200, 30 * T1)
    eta = _logdec_loss_factor(run.t, run.tip, 4 * T1)
    out["logdec_loss_factor_mode1"] = eta
    out["complex_eigenvalue_loss_factor_mode1"] = float(plant.loss.loss_factors[0])
    out["logdec_rel_err"] = eta / float(plant.loss.loss_factors[0]) - 1.0
    out["logdec_rel_target"] = 0.03
    return out


def _smart_cases() -> tuple[dict, dict]:
    """The plants and laws of the smart-loop benchmark (module docstring) and the undamped
    layered plants of its accuracy section."""
    Ls, Bs, Hs = 0.3, 0.03, 2e-3
    props = BeamProperties.from_material(Ls, ALUMINIUM, Section.rect(Bs, Hs))
    act, sen = collocated_pair(PZT_5H, 0.01, 0.06, 0.25e-3, Bs, voltage_limit=150.0)
    n = 4
    patched = build_smart_plant(props, Hs, [act, sen], [0], [1], n_modes=n, elements=30,
                                zeta_s=0.01)
    f1 = float(patched.omega[0]) / (2 * np.pi)
    core = Zener.fit(1.0e6, 1.0, 2 * np.pi * f1)
    layer = ConstrainedLayer(0.08, Ls, Bs, 0.25e-3, core, 1000.0, 0.5e-3, ALUMINIUM)
    # the shipped smart-cantilever's free layer: 3 mm of a stiff damping polymer
    free = FreeLayer(0.08, Ls, 3.0e-3, Bs, Zener.fit(2.0e9, 0.6, 2 * np.pi * f1), 1100.0)
    layered = build_smart_plant(props, Hs, [act, sen], [0], [1], layers=[layer], n_modes=n,
                                elements=30, zeta_s=0.01)
    layered_free = build_smart_plant(props, Hs, [act, sen], [0], [1], layers=[free],
                                     n_modes=n, elements=30, zeta_s=0.01)
    # accuracy on the same layered beams without structural damping (the layer's own)
    undamped = {key: build_smart_plant(props, Hs, [act, sen], [0], [1], layers=lays, n_modes=n,
                                       elements=30)
                for key, lays in (("constrained", [layer]), ("free", [free]))}
    for key, lays in (("constrained", [layer]), ("free", [free])):
        undamped[key].layers, undamped[key].depth = lays, Hs
    # the bare uniform beam: the same FEM modes and structural damping, no patch, no input
    beam = FEMBeam(props, 30, bc="clamped-free")
    basis = FEMBasis(beam, n)
    K = np.asarray(basis.stiffness, dtype=float)
    bare_sys = ViscoelasticSystem(np.eye(n), K, [],
                                  damping=np.diag(2 * 0.01 * np.sqrt(np.diag(K))))
    tip = basis.vectors[beam.dof_index(len(beam.nodes) - 1, "v")]
    bare = SmartBeamPlant(bare_sys, np.zeros((n, 1)), np.zeros((1, n)), tip, [1e-9])
    model = patched.patched_model
    g = patched.dvf_gain(0.01)
    sgn = patched.residue_sign()
    gp = 0.5 / abs(model.dc_gain())
    cap = float(patched.capacitance[0])

    def dvf():
        return DirectVelocityFeedback(g, sgn, m=1, voltage_limit=150.0)

    def ppf():
        return PositivePositionFeedback(gp, patched.omega[0], 0.3, sgn, m=1,
                                        voltage_limit=150.0)

    cases = {
        "bare_open_loop": (bare, None),
        "patched_open_loop": (patched, None),
        "patched_dvf": (patched, dvf()),
        "patched_ppf": (patched, ppf()),
        "patched_voltage_pd": (patched, VoltagePD(0.05, g * cap, cap, sgn, m=1,
                                                  voltage_limit=150.0)),
        "patched_lqg": (patched, ModalLQG(model, 3, 0.03, voltage_limit=150.0)),
        "layered_zener_open_loop": (layered, None),
        "layered_zener_dvf": (layered, dvf()),
        "layered_zener_ppf": (layered, ppf()),
        "free_layer_zener_open_loop": (layered_free, None),
        "free_layer_zener_dvf": (layered_free, dvf()),
        "free_layer_zener_ppf": (layered_free, ppf()),
    }
    laws = {"open_loop": None, "dvf": dvf(), "ppf": ppf()}
    return cases, {"undamped": undamped, "laws": laws}


def smart_loop(repeat: int, T: float) -> dict:
    """CPU seconds per simulated second of simulate_loop for the bare, patched and layered
    cantilever of the shipped smart-cantilever scenario (module docstring)."""
    dt, every = 1e-4, 10
    cases, extra = _smart_cases()
    # compile every kernel once outside the timing
    for plant, law in cases.values():
        simulate_loop(plant, law, plant.static_state(1e-3), dt, 20 * dt, every)
        simulate_loop(plant, law, plant.static_state(1e-3), dt, 20 * dt, every, fused=False)
    out: dict = {"control_period_s": dt, "simulated_s": T, "output_every_steps": every,
                 "modes": 4, "repeats": repeat,
                 "measure": "ratio_to_bare: CPU time (time.process_time) per simulated second "
                            "of simulate_loop's stepping and output parts (LoopRun.cpu_s "
                            "'stepping' + 'output': the step kernel with its in-kernel records, "
                            "then the recorded channels and the energy balance), the per-call "
                            "set-up (maps, modal and closed-loop forms) excluded the same way "
                            "for every case; ratio_to_bare_whole_call: the whole call, set-up "
                            "included. Median of the repeats, the cases interleaved within "
                            "each repeat. Every channel the runner reads is formed (tip, "
                            "voltage, energies, books, energy balance); the mechanical states "
                            "x only on access (not timed: the runner does not read them). "
                            "stepped_*: the same with fused=False (plant and law stepped "
                            "separately, the previous default)",
                 "load_average_before": os.getloadavg()}
    samples: dict = {name: {"per_s": [], "whole": [], "setup": [], "stepping": [],
                            "output": [], "stepped_per_s": []} for name in cases}
    runs = {}
    for _ in range(repeat):
        for name, (plant, law) in cases.items():
            x0 = plant.static_state(2e-3)
            t0 = time.process_time()
            run = simulate_loop(plant, law, x0, dt, T, every)
            t1 = time.process_time()
            ref = simulate_loop(plant, law, x0, dt, T, every, fused=False)
            smp = samples[name]
            smp["per_s"].append((run.cpu_s["stepping"] + run.cpu_s["output"]) / T)
            smp["whole"].append((t1 - t0) / T)
            smp["stepped_per_s"].append((ref.cpu_s["stepping"] + ref.cpu_s["output"]) / T)
            for key in ("setup", "stepping", "output"):
                smp[key].append(run.cpu_s[key])
            runs[name] = (run, ref)
    med = {name: {k: statistics.median(v) for k, v in smp.items()}
           for name, smp in samples.items()}
    base = med["bare_open_loop"]
    for name, (plant, law) in cases.items():
        run, ref = runs[name]
        m = med[name]
        x0 = plant.static_state(2e-3)
        short = simulate_loop(plant, law, x0, dt, 0.05, every)
        numpy_ref = simulate_loop(plant, law, x0, dt, 0.05, every, backend="numpy")
        agree = max(float(np.max(np.abs(getattr(short, k) - getattr(numpy_ref, k))))
                    / max(float(np.max(np.abs(getattr(numpy_ref, k)))), 1e-300)
                    for k in ("tip", "voltage", "kinetic", "potential", "work_diss"))
        row = {
            "ratio_to_bare": m["per_s"] / base["per_s"],
            "cpu_s_per_simulated_s": m["per_s"],
            "ratio_to_bare_whole_call": m["whole"] / base["whole"],
            "cpu_s_per_simulated_s_whole_call": m["whole"],
            "cpu_s_in_call": {"setup": m["setup"], "stepping": m["stepping"],
                              "output": m["output"]},
            "stepped_cpu_s_per_simulated_s": m["stepped_per_s"],
            "stepped_ratio_to_bare": m["stepped_per_s"] / base["stepped_per_s"],
            "speedup_over_stepped": m["stepped_per_s"] / m["per_s"],
            "stepping": run.stepping,
            "stepped_states": int(run.coordinates.shape[1]),
            "mechanical_states": plant.N,
            "law_states": 0 if law is None else law.realisation()[0].shape[0],
            "checked_steps": run.checked_steps,
            "saturated_steps": run.saturated_steps,
            "steps": int(round(T / dt)),
            # accuracy of the timed run, beside its cost
            "energy_balance_rel": run.energy_balance_rel,
            "voltage_peak_v": run.voltage_peak,
            "voltage_peak_stepped_v": ref.voltage_peak,
            "tip_rel_diff_vs_stepped": float(np.max(np.abs(run.tip - ref.tip))
                                             / np.max(np.abs(ref.tip))),
            "fused_vs_numpy_reference_rel_0.05s": agree,
        }
        if plant.layered:
            dense = simulate_loop(plant, law, x0, dt, 0.5, every, form="dense")
            row["tip_rel_err_vs_dense_24_states_0.5s"] = float(
                np.max(np.abs(run.tip[: len(dense.tip)] - dense.tip)) / np.max(
                    np.abs(dense.tip)))
            row["loss_factor_mode1"] = float(plant.loss.loss_factors[0])
        out[name] = row
    smart = [k for k in cases if k != "bare_open_loop"]
    out["target_ratio"] = 1.5
    out["worst_ratio"] = max(out[k]["ratio_to_bare"] for k in smart)
    out["worst_case"] = max(smart, key=lambda k: out[k]["ratio_to_bare"])
    out["worst_ratio_without_lqg"] = max(out[k]["ratio_to_bare"] for k in smart
                                         if k != "patched_lqg")
    out["worst_ratio_whole_call"] = max(out[k]["ratio_to_bare_whole_call"] for k in smart)
    undamped, laws = extra["undamped"], extra["laws"]
    out["accuracy_constrained_layer"] = _accuracy(undamped["constrained"], laws, dt)
    out["accuracy_free_layer"] = _accuracy(undamped["free"], laws, dt)
    out["load_average_after"] = os.getloadavg()
    for name in cases:
        r = out[name]
        print(f"{name:28s} {r['cpu_s_per_simulated_s'] * 1e3:7.3f} ms/s  ratio "
              f"{r['ratio_to_bare']:5.2f}  whole-call {r['ratio_to_bare_whole_call']:5.2f}  "
              f"stepped "
              f"{r['stepped_ratio_to_bare']:5.2f}  states {r['stepped_states']}",
              file=sys.stderr)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "smart.json")
    args = ap.parse_args()
    repeat = 3 if args.quick else 7
    n, dt, T = 10, 1e-4, 1.0
    act, sen = collocated_pair(PZT_5H, 0.02, 0.12, TP, B)
    pb = PatchedBeam(PROPS, [act, sen], depth_y=H)
    model = PiezoBeamModel(FEMBasis(pb.fem_beam(50), n), pb, damping=0.01)
    bare_pb = PatchedBeam(PROPS, [act, sen], depth_y=H, include_stiffness=False,
                          include_mass=False)
    bare = PiezoBeamModel(FEMBasis(FEMBeam(PROPS, 50, bc="clamped-free"), n), bare_pb,
                          damping=0.01)
    x0 = np.zeros(2 * n)
    x0[0] = 1e-3
    g = 2 * 0.015 * model.omega[0] / model.residues()[0]
    gp = 0.5 / model.dc_gain()
    rows = {}
    rows["bare_open_loop_s_per_s"] = _median(lambda: simulate_sampled(bare, None, x0, dt, T),
                                             repeat) / T
    rows["bare_stepped_loop_s_per_s"] = _median(
        lambda: simulate_sampled(bare, lambda t, m: np.zeros(1), x0, dt, T), repeat) / T
    rows["dvf_s_per_s"] = _median(
        lambda: simulate_sampled(model, DirectVelocityFeedback(g, voltage_limit=200.0), x0, dt,
                                 T), repeat) / T
    rows["ppf_s_per_s"] = _median(
        lambda: simulate_sampled(model, PositivePositionFeedback(gp, model.omega[0], 0.3,
                                                                 voltage_limit=200.0),
                                 x0, dt, T), repeat) / T
    rows["dvf_over_bare_stepped"] = rows["dvf_s_per_s"] / rows["bare_stepped_loop_s_per_s"]
    # floating-frame body: terms per call with and without the patch force
    body = FloatingBeam(AnalyticBasis(PROPS, "clamped-free", 4), gravity=(0.0, 0.0))
    data = body.create_data()
    q = np.zeros(body.nq)
    v = np.zeros(body.nv)
    q[3] = 1e-3
    v[3] = 1e-2
    N = 2000

    def terms() -> None:
        for _ in range(N):
            body.mass_matrix(data, q)
            body.bias(data, q, v)

    def terms_patch() -> None:
        for _ in range(N):
            body.mass_matrix(data, q)
            body.bias(data, q, v) - pb.body_force(body, [10.0], patches=[0])

    t_bare = _median(terms, repeat) / N
    t_patch = _median(terms_patch, repeat) / N
    rows["floating_terms_us"] = t_bare * 1e6
    rows["floating_terms_with_patch_us"] = t_patch * 1e6
    rows["floating_patch_ratio"] = t_patch / t_bare
    with single_threaded_blas():
        loop = smart_loop(3 if args.quick else 5, 1.0 if args.quick else 4.0)
    out = {
        "machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                    "cpus": os.cpu_count(), "load_average": os.getloadavg()},
        "setup": {"modes": n, "control_period_s": dt, "simulated_s": T,
                  "patch": "collocated PZT-5H pair over [0.02, 0.12] m, t = 0.5 mm"},
        "results": rows,
        "smart_loop": loop,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps({"results": rows, "smart_loop": loop}, indent=2))


if __name__ == "__main__":
    main()
