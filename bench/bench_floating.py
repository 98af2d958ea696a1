"""Benchmark of the floating-frame flexible bodies (flexdyn.beam.floating).

Median time per call [us] of mass_matrix, bias, forward_dynamics and point_jacobian (a
registered point at the tip) for n = 1, 2, 4, 8, 12, 16, 20 modes, planar (clamped-free v
modes) and spatial (v and w bending modes, plus n // 4 torsion modes); the planar body for both
backends ("numpy" reference, "numba" compiled kernels; ``backend`` in each row) and both ways
of evaluating its terms (``terms``: "invariants", the modal inertia invariants, the default;
"points", the sums over the mass points) plus planar_terms (M, bias and the tip point's terms,
the assembly's call). Numba rows also give ``kernel_us``: one compiled evaluation (M, bias,
the tip point) timed inside a compiled loop, without the Python call overhead (best of the
repeats). Times are this process's CPU time (``time.process_time``: other processes on a
shared machine do not inflate it); BLAS / LAPACK on one thread (threadpoolctl when installed:
``blas_threads``); the load average is recorded. Writes bench/results/floating.json with the
machine information.

Usage: python bench/bench_floating.py [--quick]   (--quick: fewer repetitions, n = 1, 4, 12)
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import statistics
import sys
import time
from functools import partial
from pathlib import Path

import numba
import numpy as np

from flexdyn.beam import floating as fl
from flexdyn.beam import floating_kernels as fk
from flexdyn.beam.analytic import AnalyticBasis, AnalyticTorsionBasis
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.beam.stacked import StackedBasis

MODES = (1, 2, 4, 8, 12, 16, 20)
QUICK_MODES = (1, 4, 12)
PROPS = BeamProperties.from_material(0.8, ALUMINIUM, Section.rect(0.02, 0.006))


@contextlib.contextmanager
def _one_blas_thread():  # noqa: ANN202
    """BLAS / LAPACK limited to one thread (threadpoolctl when installed); yields 1 or
    "default"."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield "default"
        return
    with threadpool_limits(1):
        yield 1


def _median_us(fn, number: int, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        for _ in range(number):
            fn()
        times.append((time.process_time() - t0) / number)
    return statistics.median(times) * 1e6


_terms = fk._terms


@numba.njit(cache=False)  # calls the library's kernel: not cached (its cache key is this file)
def _kernel_loop(q, v, kc, pt, M, b, pose, PJ, pb, reps):  # noqa: ANN001, ANN202
    V = 0.0
    for _ in range(reps):
        V += _terms(q, v, kc, pt, 0, 0, M, b, pose, PJ, pb)
    return V


def _kernel_us(body: fl.FloatingBeam, q: np.ndarray, v: np.ndarray, reps: int,
               repeat: int) -> float:
    pt = body.point_tables(("tip",))
    M, b = np.zeros((body.nv, body.nv)), np.zeros(body.nv)
    pose, PJ, pb = np.zeros((1, 3)), np.zeros((1, 3, body.nv)), np.zeros((1, 3))
    args = (q, v, body._kc, pt, M, b, pose, PJ, pb)
    _kernel_loop(*args, 1)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        _kernel_loop(*args, reps)
        best = min(best, (time.process_time() - t0) / reps)
    return best * 1e6


def _planar(n: int, backend: str, terms: str = "invariants") -> fl.FloatingBeam:
    basis = AnalyticBasis(PROPS, "clamped-free", n, tip_mass=0.1, tip_inertia=1e-4)
    return fl.FloatingBeam(basis, tip_mass=0.1, tip_inertia=1e-4, points={"tip": PROPS.length},
                           backend=backend, terms=terms)


def _spatial(n: int, backend: str, terms: str = "points") -> fl.FloatingBeam3D:
    nt = n // 4
    nv = (n - nt + 1) // 2
    nw = n - nt - nv
    parts = [AnalyticBasis(PROPS, "clamped-free", nv, plane="v")]
    if nw:
        parts.append(AnalyticBasis(PROPS, "clamped-free", nw, plane="w"))
    if nt:
        parts.append(AnalyticTorsionBasis(PROPS, "clamped-free", nt))
    return fl.FloatingBeam3D(StackedBasis(*parts), tip_mass=0.1, tip_inertia=[1e-5, 1e-4, 1e-4],
                             points={"tip": PROPS.length})


def bench(quick: bool) -> dict:
    number, repeat = (200, 5) if quick else (2000, 7)
    load_before = os.getloadavg()
    rng = np.random.default_rng(1)
    rows = []
    cases = (("planar", _planar, "numpy", "points"), ("planar", _planar, "numpy", "invariants"),
             ("planar", _planar, "numba", "points"), ("planar", _planar, "numba", "invariants"),
             ("spatial", _spatial, "numpy", "points"))
    for kind, make, backend, terms in cases:
        for n in QUICK_MODES if quick else MODES:
            body = make(n, backend, terms)
            data = body.create_data()
            dq = np.r_[rng.normal(size=body.nv - n) * 0.3, rng.normal(size=n) * 1e-3]
            q = body.integrate(body.neutral(), dq)
            v = rng.normal(size=body.nv) * 0.1
            Q = rng.normal(size=body.nv)
            row = {"kind": kind, "backend": backend, "terms": terms, "n": n, "nv": body.nv,
                   "mass_points": int(body.m.size)}
            fns = [("mass_matrix", partial(fl.mass_matrix, body, data, q)),
                   ("bias", partial(fl.bias, body, data, q, v)),
                   ("forward_dynamics", partial(fl.forward_dynamics, body, data, q, v, Q)),
                   ("point_jacobian", partial(fl.point_jacobian, body, data, q, "tip"))]
            if kind == "planar":
                fns.append(("planar_terms", partial(body.planar_terms, data, q, v, ("tip",))))
            for name, fn in fns:
                row[f"{name}_us"] = round(_median_us(fn, number, repeat), 2)
            if kind == "planar" and backend == "numba":
                row["kernel_us"] = round(_kernel_us(body, q, v, 10 * number, repeat), 3)
            rows.append(row)
            print(f"{kind:8s} {backend:5s} {terms:10s} n={n:2d} nv={body.nv:2d} "
                  + " ".join(f"{k[:-3]}={row[k]:7.1f}us" for k in row if k.endswith("_us")))
    return {
        "benchmark": "floating-frame bodies, median us per call (CPU time), kernel_us best",
        "quick": quick, "number": number, "repeat": repeat,
        "load_average_before_after": [list(load_before), list(os.getloadavg())],
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "python": sys.version.split()[0], "numpy": np.__version__,
                    "cpu_count": os.cpu_count()},
        "results": rows,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parent / "results" / "floating.json",
                        help="JSON output file")
    args = parser.parse_args()
    with _one_blas_thread() as threads:
        out = bench(args.quick)
    out["blas_threads"] = threads
    path = args.out
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
