"""Benchmark: cost per simulated second of a beam with a Zener constrained layer against the bare
beam with the same bending modes .

Beam: aluminium cantilever 500 x 20 x 3 mm, 16 planar elements; layer: 0.25 mm polymer core
(Zener fitted to G' = 1 MPa, loss factor 0.3 at 11 Hz, peak there) under a 0.5 mm aluminium
constraining layer over the root half. Both models are reduced to the same n bending modes;
the layered one also carries the Ritz vectors of the core forces (n more coordinates) and one
internal displacement field (the Zener's), so its state is 3 x 2n + 2 against 2n + 2.

Timed (median of repeats, ``time.perf_counter``):
- ``simulate`` (exact stepping, energy books exact), free decay, output every step, at
  dt = T1 / 100 (exact for any dt: the step only samples the output), compiled loop: the
  marginal cost per simulated second (runs of S and 10 S simulated seconds) and the set-up
  (matrix exponentials, Van Loan books);
- ``integrate(method="rk4")`` at the largest stable step of each model (2.5 / spectral radius,
  capped at T1 / 100), the project's generic path;
- the one-off set-up (reduction, matrix exponentials).
Writes bench/results/layers.json. Run: ``python bench/bench_layers.py [--quick]``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from flexdyn.beam.fem import FEMBeam
from flexdyn.beam.layers import ConstrainedLayer, LayeredBeam
from flexdyn.beam.section import BeamProperties, Material, Section
from flexdyn.beam.viscoelastic import Zener
from flexdyn.sim.integrators import IntegratorSettings, integrate

AL = Material(E=70e9, rho=2700.0)


def median_time(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up (compilation, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def models(n_modes: int):  # noqa: ANN201 - (bare reduced, layered reduced, T1)
    p = BeamProperties.from_material(0.5, AL, Section.rect(0.02, 0.003))
    props = BeamProperties.planar(0.5, p.EIz, p.rhoA, EA=p.EA)
    core = Zener.fit(1e6, 0.3, 2 * math.pi * 11.0)
    layer = ConstrainedLayer(0.0, 0.25, 0.02, 2.5e-4, core, 1100.0, 5e-4, AL)
    bare = LayeredBeam(FEMBeam(props, 16, bc="clamped-free"), []).reduce(n_modes)
    layered = LayeredBeam(FEMBeam(props, 16, bc="clamped-free"), [layer])
    T1 = 1.0 / layered.loss_factors(1).frequencies_hz[0]
    return bare, layered.reduce(n_modes), T1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short smoke run")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parent / "results" / "layers.json")
    args = parser.parse_args()
    repeats = 3 if args.quick else 9
    sim_s = 1.0 if args.quick else 10.0
    rows = {}
    for n_modes in ((3,) if args.quick else (2, 3, 4, 6)):
        t0 = time.perf_counter()
        bare, layered, T1 = models(n_modes)
        setup = time.perf_counter() - t0
        entry: dict[str, object] = {"setup_s": setup}
        for name, red in (("bare", bare), ("zener_layer", layered)):
            sysm = red.time_domain()
            x0 = sysm.initial_state(q0=1e-3 * np.eye(red.n)[0])
            short = median_time(lambda s=sysm, x=x0, T=T1: s.simulate(x, T / 100, sim_s),
                                repeats)
            long = median_time(lambda s=sysm, x=x0, T=T1: s.simulate(x, T / 100, 10 * sim_s),
                               repeats)
            exact = (long - short) / 9.0  # marginal cost of sim_s simulated seconds
            rho = float(np.abs(np.linalg.eigvals(sysm.state_matrix())).max())
            dt = min(2.5 / rho, T1 / 100)
            rk = median_time(lambda s=sysm, x=x0, h=dt, T=T1: integrate(
                s, x, IntegratorSettings(method="rk4", dt=h, duration=sim_s / 10,
                                         output_dt=T / 100)), max(1, repeats // 3)) * 10
            entry[name] = {"coordinates": red.n, "states": sysm.state_size,
                           "exact_s_per_simulated_s": exact / sim_s,
                           "exact_setup_s": short - exact,
                           "rk4_dt_s": dt, "rk4_s_per_simulated_s": rk / sim_s}
        entry["exact_ratio"] = (entry["zener_layer"]["exact_s_per_simulated_s"]
                                / entry["bare"]["exact_s_per_simulated_s"])
        entry["rk4_ratio"] = (entry["zener_layer"]["rk4_s_per_simulated_s"]
                              / entry["bare"]["rk4_s_per_simulated_s"])
        rows[str(n_modes)] = entry
        print(n_modes, json.dumps(entry))
    doc = {
        "benchmark": "viscoelastic layer time domain vs bare beam",
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "processor": platform.processor(), "cpu_count": os.cpu_count(),
                    "load_avg": os.getloadavg()},
        "output_dt": "T1 / 100", "simulated_s": sim_s,
        "by_modes": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
