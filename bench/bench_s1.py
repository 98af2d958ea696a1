"""Speed of the S1 composite closed loop (target >= 100x real time, must be >= 10x): every case
of the ``s1`` study, 20 s simulated (``--quick``: 2 s), RK4 1 ms,
the study's composite sampled at 1 kHz (link reading: S1's DSC + the fast LQR, ``fast_law``;
joint reading: FlexJointDSC), on

* ``closed_form``: the closed-form model of the arm (flexdyn/flexarm/closed_form.py, verified
  against the assembly) with the compiled controller tick (CompiledCompositeTick) -- the
  study's plant;
* ``closed_form_python_tick``: the same plant, the controller through the Python classes of
  control/dynamic_surface.py (CompositeActuation.update);
  in the joint reading with ``joint_law = "dsc4"`` the law
  (FlexJointDSC) has a single, compiled, update, so both rows run the same code;
* ``assembly``: the full assembly model (FlexArmSystem, RK4 with projection), the controller's
  model terms from the closed-form model (``--no-assembly`` skips it).

Numba compilation is excluded (a warm-up run of 0.05 s per configuration first). The time
of the ideal slow-model run and of the plots is not included. Writes bench/results/s1.json.

Run: /tmp/venv/bin/python bench/bench_s1.py [--quick] [--no-assembly] [--out PATH]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
from pathlib import Path

import numpy as np

import flexdyn.studies.s1.runner as s1r
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.scenario.loader import load_scenario
from flexdyn.scenario.runner import settings_from

ROOT = Path(__file__).resolve().parents[1]


def _run(cfg: dict, case: str, settings, plant: str) -> dict:
    arm = s1r.build_arm(cfg, case)
    cf = ClosedFormArm(arm)
    out = {}
    for duration in (0.05, settings.duration):  # warm-up (compilation), then the timed run
        s = dataclasses.replace(settings, duration=duration)
        if plant == "assembly":
            r, *_ = s1r._run_plant(cfg, arm, cf, "assembly", s)
        else:
            _, ref, _, act = s1r._closed_loop(cfg, arm, cf, duration)
            r = s1r.simulate_closed_form(arm, cf, act, ref, s1r._initial_nu(cfg, arm), s,
                                         compiled=(plant == "closed_form"))
        out = {k: r.metrics.get(k) for k in ("wall_time_s", "realtime_factor",
                                              "simulated_time_s")}
        out["diverged"] = r.status != "ok"
        e = np.linalg.norm(r["theta"] - r["theta_ref"], axis=1)
        out["settle_time_s"] = s1r.settle_time(r.t, e, cfg["settle_fraction"])
    return out


def main() -> dict:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-assembly", action="store_true")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "s1.json")
    a = ap.parse_args()
    sc = load_scenario("s1")
    cfg = sc.data["s1"]
    sim = dict(sc.data["simulation"])
    sim["duration"] = 2.0 if a.quick else 20.0
    settings = settings_from(sim)
    plants = ["closed_form", "closed_form_python_tick"] + ([] if a.no_assembly
                                                           else ["assembly"])
    doc: dict = {"machine": {"cpu": platform.processor() or platform.machine(),
                             "python": platform.python_version(), "cores": os.cpu_count(),
                             "load_avg_1min": os.getloadavg()[0]},
                 "duration_s": settings.duration, "dt_s": settings.dt,
                 "control_dt_s": cfg["control_dt"], "fast_law": cfg["fast_law"],
                 "lqr_r": cfg["lqr_r"], "fast_modes": cfg["fast_modes"],
                 "joint_law": cfg["joint_law"], "ei_scale": cfg["ei_scale"],
                 "target_realtime_factor": 100.0, "required_realtime_factor": 10.0,
                 "cases": {}}
    for case in cfg["cases"]:
        doc["cases"][case] = {p: _run(cfg, case, settings, p) for p in plants}
        print(case, json.dumps(doc["cases"][case]), flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(doc, indent=1) + "\n")
    return doc


if __name__ == "__main__":
    main()
