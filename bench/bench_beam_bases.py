"""Benchmark: building analytic (assumed-modes) and FEM modal bases.

Times, with ``time.perf_counter`` and the median of repeats,
- ``AnalyticBasis(props, "clamped-free", n)`` for n = 1..20 modes,
- ``fem_basis(props, "clamped-free", ne, 4)`` (assembly + eigen-solution, 4 modes) for
  ne = 4, 8, ..., 256 elements,
and records the FEM first-frequency relative error against the exact beta L = 1.8751...
(brentq on 1 + cos z cosh z = 0). Beam: aluminium 0.45 m, rect 0.05 x 0.01 m (S0), weak axis.
Writes bench/results/beam_bases.json. Run: ``python bench/bench_beam_bases.py [--quick]``.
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

from scipy.optimize import brentq

from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.fem_basis import fem_basis
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section

PROPS = BeamProperties.from_material(0.45, ALUMINIUM, Section.rect(0.05, 0.01))


def median_time(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up (imports, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short smoke run")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parent / "results" / "beam_bases.json")
    args = parser.parse_args()
    repeats = 3 if args.quick else 15
    n_modes = range(1, 6) if args.quick else range(1, 21)
    elements = (4, 8, 16, 32) if args.quick else (4, 8, 16, 32, 64, 128, 256)

    z1 = brentq(lambda z: math.cos(z) + 1.0 / math.cosh(z), 1.0, 3.0, xtol=1e-15)
    f1 = z1**2 / PROPS.length**2 * math.sqrt(PROPS.EIz / PROPS.rhoA) / (2 * math.pi)

    amm = {n: median_time(lambda n=n: AnalyticBasis(PROPS, "clamped-free", n), repeats)
           for n in n_modes}
    fem_t, fem_err = {}, {}
    for ne in elements:
        fem_t[ne] = median_time(lambda ne=ne: fem_basis(PROPS, "clamped-free", ne, 4),
                                max(3, repeats // (1 + ne // 64)))
        fem_err[ne] = float(fem_basis(PROPS, "clamped-free", ne, 4).frequencies_hz[0] / f1 - 1)

    result = {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "processor": platform.processor(), "cpu_count": os.cpu_count()},
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "quick": args.quick,
        "beam": "aluminium L = 0.45 m, rect 0.05 x 0.01 m, clamped-free, plane v",
        "exact_first_freq_hz": f1,
        "amm_build_s": {str(n): t for n, t in amm.items()},
        "fem_build_s": {str(ne): t for ne, t in fem_t.items()},
        "fem_first_freq_rel_error": {str(ne): e for ne, e in fem_err.items()},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
