"""Per-call cost of the object-space regressor, the adaptive laws' hot path at 1 kHz control.

    python bench/bench_regressor.py [--quick] [--out PATH]

Best of ``repeats`` blocks of ``inner`` calls of :func:`flexdyn.assembly.regressor.regressor`
on the S0 two-arm object-space model, at one consistent state near the S0 path (pose X (3,)
[m, m, rad], closed-chain joint angles q from the closure, rates O(1) m/s). The figure is
compared with the 1 ms control period: the regressor should take a small fraction of it (the
target is 25 %, 250 us). Wall and CPU time are both recorded with the load average, since a
busy machine inflates the wall figure. Results go to ``bench/results/regressor.json``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from flexdyn.assembly import object_space as osm
from flexdyn.assembly import regressor as rg
from flexdyn.studies.s0.model import s0_model

RESULTS = Path(__file__).resolve().parent / "results" / "regressor.json"
CONTROL_PERIOD_S = 1e-3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few calls (smoke run)")
    parser.add_argument("--out", type=Path, default=RESULTS, help="JSON output path")
    args = parser.parse_args()
    inner, repeats = (50, 2) if args.quick else (2000, 5)

    model = s0_model()
    reg = rg.ObjectRegressor(model)
    d_model, d_reg = model.create_data(), reg.create_data()
    X = np.array([0.0, 0.2, 0.1])
    q = osm.joint_configuration(model, d_model, X)
    Xd, Xd_r, Xdd_r = np.array([0.3, -0.2, 0.5]), np.array([0.25, -0.1, 0.4]), np.array(
        [1.0, 2.0, -3.0])
    for _ in range(max(20, inner // 10)):  # warm-up
        rg.regressor(reg, d_reg, X, Xd, Xd_r, Xdd_r, q)
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(inner):
            rg.regressor(reg, d_reg, X, Xd, Xd_r, Xdd_r, q)
        wall.append((time.perf_counter() - t0) / inner)
        cpu.append((time.process_time() - c0) / inner)
    doc = {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpu_count": os.cpu_count(), "load_avg_1min": os.getloadavg()[0]},
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "quick": args.quick,
        "regressor_us_best_wall": min(wall) * 1e6,
        "regressor_us_best_cpu": min(cpu) * 1e6,
        "fraction_of_control_period": min(cpu) / CONTROL_PERIOD_S,
        "target_fraction": 0.25,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
