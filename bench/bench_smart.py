"""Benchmark of beams with piezoelectric patches (flexdyn.beam.piezo, electromechanical,
flexdyn.control.vibration_feedback).

Cost per simulated second [s] of an aluminium cantilever (10 FEM modes) stepped exactly at a
control period of 0.1 ms (10 kHz), for
- the bare beam (FEM basis of the uniform beam, no input),
- the patched beam under sampled DVF (a collocated PZT-5H pair; the law called every period),
- the patched beam under sampled PPF (a filter state advanced by the law),
and the cost per call of the floating-frame body's terms (mass_matrix + bias) with and without
the patch's generalised force (body_force) added. Writes bench/results/smart.json with the
machine information.

Usage: python bench/bench_smart.py [--quick]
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
from flexdyn.beam.piezo import PZT_5H, PatchedBeam, collocated_pair
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.control.vibration_feedback import (
    DirectVelocityFeedback,
    PositivePositionFeedback,
    simulate_sampled,
)

L, B, H, TP = 0.5, 0.03, 2e-3, 0.5e-3
PROPS = BeamProperties.from_material(L, ALUMINIUM, Section.rect(B, H))


def _median(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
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
    out = {
        "machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                    "cpus": os.cpu_count()},
        "setup": {"modes": n, "control_period_s": dt, "simulated_s": T,
                  "patch": "collocated PZT-5H pair over [0.02, 0.12] m, t = 0.5 mm"},
        "results": rows,
    }
    path = Path(__file__).parent / "results" / "smart.json"
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
