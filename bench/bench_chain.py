"""Per-call cost of the compiled serial-chain arm terms against the same terms from Pinocchio.

    python bench/bench_chain.py [--quick] [--out FILE]

For UR5 (frame ``tool0``) and Panda (nq 9, frames ``panda_hand_tcp`` and the two fingers), at a
random state, warm (compiled code loaded, warm-up calls), BLAS/LAPACK limited to one thread
(threadpoolctl); median wall and CPU microseconds per call over blocks of calls, the cases
interleaved so that load changes affect all alike:

* ``arm_terms``: :func:`flexdyn.rigid.chain.arm_terms` from Python (argument checks, the
  compiled entry point): M, nle, oMf, LWA frame Jacobians, Jdot v (and g, T, U);
* ``dispatcher``: the numba dispatcher of the same kernel called directly (numba re-types the
  two namedtuples on every call);
* ``in_kernel``: the kernel called from a compiled loop (the cost inside compiled code; the loop
  is compiled without cache by this script);
* ``pinocchio``: the equivalent sequence of Pinocchio Python calls (crba, nonLinearEffects,
  computeJointJacobians, forwardKinematics(q, v, 0), then per frame updateFramePlacement,
  getFrameJacobian, getFrameClassicalAcceleration);
* ``spatial_terms``: :func:`flexdyn.rigid.arm.spatial_terms`, the Pinocchio path of the spatial
  assembly today (the same sequence plus SE3 copies).

Results go to ``bench/results/chain.json`` with machine information and the load average.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
import pinocchio as pin
import threadpoolctl

from flexdyn.rigid import arm as A
from flexdyn.rigid import chain as C
from flexdyn.rigid.robots import load_arm

RESULTS = Path(__file__).resolve().parent / "results" / "chain.json"
ARMS = {"ur5": ["tool0"], "panda": ["panda_hand_tcp", "panda_leftfinger", "panda_rightfinger"]}
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def interleaved_medians(cases: dict[str, tuple[Callable[[], object], int]], repeats: int
                        ) -> dict[str, dict[str, float]]:
    """Per case (fn, calls per block): median over ``repeats`` blocks of the wall and the CPU
    (process) time per call, in microseconds. The cases run in turn within every repeat, so a
    change of machine load affects all of them alike."""
    for fn, n in cases.values():  # warm-up
        for _ in range(max(1, n // 4)):
            fn()
    wall: dict[str, list[float]] = {k: [] for k in cases}
    cpu: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(repeats):
        for key, (fn, n) in cases.items():
            t0 = time.perf_counter()
            c0 = time.process_time()
            for _ in range(n):
                fn()
            cpu[key].append((time.process_time() - c0) / n * 1e6)
            wall[key].append((time.perf_counter() - t0) / n * 1e6)
    return {k: {"wall_us": statistics.median(wall[k]), "cpu_us": statistics.median(cpu[k])}
            for k in cases}


def _in_kernel_loop() -> Callable:
    kernel = C.KERNELS["evaluate"]

    @numba.njit(cache=False)
    def loop(spec, work, q, v, what, n):  # pragma: no cover - compiled
        for _ in range(n):
            kernel(spec, work, q, v, what)

    return loop


def bench_arm(name: str, frames: list[str], repeats: int, inner: int, loop: Callable) -> dict:
    arm = load_arm(name)
    model = arm.model
    d = model.createData()
    data = arm.create_data()
    rng = np.random.default_rng(0)
    q = arm.random_configuration(rng)
    v = rng.uniform(-1.0, 1.0, arm.nv)
    a0 = np.zeros(arm.nv)
    spec = C.chain_spec(arm, frames)
    work = C.chain_work(spec)
    fids = [int(f) for f in spec.frame_ids]
    kernel = C.KERNELS["evaluate"]
    what = C.WHAT["all"]

    def pinocchio_sequence() -> object:
        M = pin.crba(model, d, q)
        h = pin.nonLinearEffects(model, d, q, v)
        pin.computeJointJacobians(model, d, q)
        pin.forwardKinematics(model, d, q, v, a0)
        out = []
        for f in fids:
            X = pin.updateFramePlacement(model, d, f)
            J = pin.getFrameJacobian(model, d, f, LWA)
            acc = pin.getFrameClassicalAcceleration(model, d, f, LWA).vector
            out.append((X, J, acc))
        return M, h, out

    C.arm_terms(spec, work, q, v)
    loop(spec, work, q, v, what, 1)  # compile the loop
    n_loop = 20 * inner

    def in_kernel() -> None:
        loop(spec, work, q, v, what, n_loop)

    times = interleaved_medians({
        "arm_terms": (lambda: C.arm_terms(spec, work, q, v), inner),
        "dispatcher": (lambda: kernel(spec, work, q, v, what), inner),
        "in_kernel": (in_kernel, 1),
        "pinocchio": (pinocchio_sequence, inner),
        "spatial_terms": (lambda: A.spatial_terms(arm, data, q, v, fids), inner),
    }, repeats)
    for key in ("wall_us", "cpu_us"):
        times["in_kernel"][key] /= n_loop
    row: dict = {"nq": arm.nq, "nv": arm.nv, "frames": frames}
    for case, t in times.items():
        row[case] = {k: round(x, 3) for k, x in t.items()}
    for case in ("arm_terms", "in_kernel"):
        row[f"pinocchio_over_{case}"] = {
            k: round(times["pinocchio"][k] / times[case][k], 2) for k in ("wall_us", "cpu_us")}
    return row


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (smoke run)")
    parser.add_argument("--out", type=Path, default=RESULTS, help="JSON output file")
    args = parser.parse_args(argv)
    repeats, inner = (5, 200) if args.quick else (21, 2000)
    load_before = os.getloadavg()
    with threadpoolctl.threadpool_limits(1):
        t0 = time.perf_counter()
        loop = _in_kernel_loop()
        arms = {name: bench_arm(name, frames, repeats, inner, loop)
                for name, frames in ARMS.items()}
        elapsed = time.perf_counter() - t0
    results = {
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "processor": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(),
            "pinocchio": pin.__version__,
            "numpy": np.__version__,
            "numba": numba.__version__,
            "blas_threads": 1,
            "loadavg_1_5_15_before": [round(x, 2) for x in load_before],
            "loadavg_1_5_15_after": [round(x, 2) for x in os.getloadavg()],
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        },
        "method": f"median over {repeats} blocks of the mean of {inner} calls (wall: "
                  "perf_counter, cpu: process_time), the cases interleaved within each repeat, "
                  "after warm-up, threadpoolctl.threadpool_limits(1); in_kernel: blocks of "
                  "20 x inner calls inside one compiled loop",
        "quick": args.quick,
        "elapsed_s": round(elapsed, 2),
        "arms": arms,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    keys = ("arm_terms", "dispatcher", "in_kernel", "pinocchio", "spatial_terms")
    print("median us per call, wall (cpu)")
    print(f"{'arm':6s} " + " ".join(f"{k:>17s}" for k in keys))
    for name, row in arms.items():
        print(f"{name:6s} " + " ".join(
            f"{row[k]['wall_us']:8.2f} ({row[k]['cpu_us']:6.2f})" for k in keys))
    print(f"load average before/after: {load_before} / {os.getloadavg()}")
    print(f"written {args.out}")
    return results


if __name__ == "__main__":
    main()
