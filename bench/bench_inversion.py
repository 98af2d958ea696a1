"""Cost of the feedback-linearising law on a flexible two-link arm (urdf/two_link_flexible.urdf,
2 assumed modes per link, gravity on): RK4 at 1 ms, the law at every stage, from a 1 deg joint
error (4 Hz, critically damped error dynamics).

Two routes:
``assembly``: the plant is :class:`flexdyn.flexarm.FlexArmSystem` (KKT on the assembly), the
law inverts through the assembly's null-space projection;
``closed_form``: plant and law on the compiled :class:`flexdyn.flexarm.closed_form.ClosedFormArm`
(minimal coordinates, the law through :func:`flexdyn.flexarm.inversion.closed_form_inversion`);
``closed_form_zoh_1khz``: the same with the law sampled and held at 1 kHz (its deviation from
the closed-form error response is the figure reported for the sampled law).

Records wall and CPU time per simulated second (median of 3 runs), their ratio, the real-time
factors, the largest joint-error deviation from the closed-form response and the load average.

Run: .venv/bin/python bench/bench_inversion.py [--quick]  ->  bench/results/inversion.json
(keys ``routes.<route>.cpu_s_per_sim_s``, ``routes.<route>.realtime_factor_cpu``,
``cpu_ratio_assembly_over_closed_form``).
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from flexdyn.control.feedback_linearisation import FeedbackLinearisingLaw, error_response
from flexdyn.control.sampled import ZeroOrderHold
from flexdyn.flexarm import FlexArm, FlexArmSystem
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.sim.integrators import IntegratorSettings, integrate

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf" / "two_link_flexible.urdf"
OUT = ROOT / "bench" / "results"
THETA = np.array([0.3, 0.7])
E0 = np.deg2rad(1.0)
OMEGA = 2 * np.pi * 4.0


class MinimalSystem:
    """The closed-form arm in minimal coordinates x = (nu, nudot) under ``torque(t, nu,
    nudot)`` (at every stage, or a ZeroOrderHold latched at the start of each step)."""

    def __init__(self, cf: ClosedFormArm, torque: Callable) -> None:
        self.cf, self.torque, self.n = cf, torque, cf.n_nu
        self.units = {"theta": "rad"}

    def begin_step(self, t: float, x: np.ndarray) -> None:
        latch = getattr(self.torque, "latch", None)
        if latch is not None:
            latch(t, x[:self.n], x[self.n:])

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        nu, nud = x[:self.n], x[self.n:]
        tau = self.torque(t, nu, nud)
        return np.concatenate([nud, self.cf.accelerations(nu, nud, tau)])

    def outputs(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]:
        return {"theta": x[:self.cf.nj].copy()}


def _run(route: str, duration: float) -> dict:
    arm = FlexArm(URDF, n_modes=2)
    nu0 = np.zeros(arm.n_nu)
    nu0[:2] = THETA + E0
    settings = IntegratorSettings(method="rk4", dt=1e-3, duration=duration, output_dt=1e-2)
    if route == "assembly":
        law = FeedbackLinearisingLaw(arm, THETA, omega=OMEGA, zeta=1.0)
        system = FlexArmSystem(arm, torque=law)
        x0 = system.initial_state(nu0)
    else:
        cf = ClosedFormArm(arm)
        law = FeedbackLinearisingLaw(arm, THETA, omega=OMEGA, zeta=1.0, closed_form=cf)
        torque = (law.torque_minimal if route == "closed_form"
                  else ZeroOrderHold(law.torque_minimal, 1e-3))
        system = MinimalSystem(cf, torque)
        x0 = np.concatenate([nu0, np.zeros(arm.n_nu)])
        integrate(MinimalSystem(cf, law.torque_minimal), x0, IntegratorSettings(
            method="rk4", dt=1e-3, duration=0.01), progress=False)  # warm-up: compilation
    w0, c0 = time.perf_counter(), time.process_time()
    tr = integrate(system, x0, settings, progress=False)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    t, _, ch = tr.arrays()
    dev = float(np.abs(ch["theta"] - THETA - error_response(E0, 0.0, OMEGA, 1.0, t)[:, None])
                .max())
    return {"wall_s": wall, "cpu_s": cpu, "max_error_deviation_rad": dev}


def main(quick: bool = False) -> dict:
    OUT.mkdir(parents=True, exist_ok=True)
    duration = 0.1 if quick else 1.0
    load0 = os.getloadavg()
    routes = {}
    for route in ("assembly", "closed_form", "closed_form_zoh_1khz"):
        runs = [_run(route, duration) for _ in range(3)]
        wall = float(np.median([r["wall_s"] for r in runs]))
        cpu = float(np.median([r["cpu_s"] for r in runs]))
        routes[route] = {"wall_s_per_sim_s": wall / duration, "cpu_s_per_sim_s": cpu / duration,
                         "realtime_factor_wall": duration / wall,
                         "realtime_factor_cpu": duration / cpu,
                         "max_error_deviation_rad": max(r["max_error_deviation_rad"]
                                                        for r in runs)}
    out = {"bench": "inversion", "quick": quick, "simulated_s": duration, "dt_s": 1e-3,
           "routes": routes,
           "cpu_ratio_assembly_over_closed_form": routes["assembly"]["cpu_s_per_sim_s"]
           / routes["closed_form"]["cpu_s_per_sim_s"],
           "loadavg_start": load0, "loadavg_end": os.getloadavg(),
           "machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                       "cpus": os.cpu_count()}}
    (OUT / "inversion.json").write_text(json.dumps(out, indent=2) + "\n")
    return out


if __name__ == "__main__":
    print(json.dumps(main(quick="--quick" in sys.argv[1:]), indent=2))
