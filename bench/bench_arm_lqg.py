"""Benchmark of piezoelectric patches on flexible-arm links and of the arm's LQG designs
(flexdyn.flexarm FlexArm(patches=...), flexdyn.control.arm_lqg).

Figures (CPU time, medians of 3; the machine is shared, so the load average is recorded):
- ``redesign_cpu_s``: one design of :class:`~flexdyn.control.arm_lqg.ArmLQG` on the two-link
  test arm (FEM, 2 modes per link, a collocated PZT-5H pair near each root, 4 design modes):
  the central-difference linear model, the modal model and the two tuned Riccati designs,
  i.e. the cost that :class:`~flexdyn.control.arm_lqg.ReLinearisingLQG` pays every N periods;
  ``redesign_share_at_N100_1kHz`` that cost over the CPU time of 0.1 s of simulation (N = 100
  periods of 1 ms);
- ``bare_s_per_s``, ``patched_open_s_per_s``, ``patched_lqg_s_per_s``, ``patched_relin_s_per_s``:
  CPU time per simulated second of :class:`~flexdyn.flexarm.FlexArmSystem` (RK4 at 0.5 ms)
  without patches, with the patches short-circuited, under the fixed LQG and under the
  re-linearising LQG (N = 100); ``patched_lqg_over_bare`` the ratio of the LQG loop to the
  bare arm (issue 14's speed item asks <= 1.5 for patched structures at the same modes).
- ``fixed_vs_relinearised``: the least damped closed-loop pole at theta = (0, 2.4) of the
  design made at (0, 0) and of the design made there (target 0.05).
- ``hold_run``: the arm held at theta = (0, 0.6) by joint springs (k_p = 20, 4 N m/rad, a PD
  law without rate gain, in the design model too: every mode is designed to zeta = 0.05),
  started on the first mode, the LQG sampled at 1 kHz, over ten periods of that mode (two in
  ``--quick``): the decay rate of the first modal coordinate's peaks after the first two
  periods (``zeta_envelope`` = sigma / omega of the peaks) against the sampled loop's pole
  of that mode (``zeta_pole``). The estimate starts at the true state, so only the
  regulator's poles are excited (separation); started at zero, the observer's poles (at
  nearly the same frequencies, twice the damping) beat with them and bias a ten-period
  envelope fit low (``zeta_envelope_estimate_zero``).

Writes bench/results/arm_lqg.json. Usage: python bench/bench_arm_lqg.py [--quick] [--out PATH]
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

from flexdyn.beam.piezo import PZT_5H, collocated_pair
from flexdyn.control.arm_lqg import ArmLQG, ArmPatchModel, ReLinearisingLQG
from flexdyn.flexarm import FlexArm, FlexArmSystem
from flexdyn.sim.integrators import IntegratorSettings, integrate

ROOT = Path(__file__).resolve().parents[1]
TWO = ROOT / "urdf" / "two_link_flexible.urdf"
PORTS = {"actuators": (0, 2), "sensors": (1, 3)}


def _cpu(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def _hold_run(arm: FlexArm, periods: int) -> dict:
    from scipy.signal import find_peaks

    kp, th, T = np.array([20.0, 4.0]), np.array([0.0, 0.6]), 1e-3
    law = ArmLQG(arm, th, arm.n_nu, 0.05, T, locked=False, joint_pd=(kp, np.zeros(2)),
                 **PORTS)
    m = law.model
    s = FlexArmSystem(arm, torque=lambda t, q, v: -kp * (arm.nu_of(q)[:2] - th), voltage=law)
    nu = m.nu0.copy()
    nu[m.coords] += 1e-3 * m.Phi[:, 0] / np.abs(m.Phi[:, 0]).max()
    per = 2.0 * np.pi / m.omega[0]
    dur = round(periods * per / T) * T
    x0 = s.initial_state(nu)

    def envelope(estimate: bool) -> tuple[float, float]:
        law.reset()
        if estimate:
            law.set_estimate(x0)
        t0 = time.process_time()
        tr = integrate(s, x0, IntegratorSettings(method="rk4", dt=5e-4, duration=dur,
                                                 output_dt=2e-3))
        cpu = time.process_time() - t0
        t, X, _ = tr.arrays()
        z = np.array([m.modal_state(x[:arm.nv], x[arm.nv:2 * arm.nv])[0] for x in X])
        pk, _ = find_peaks(np.abs(z))
        sel = t[pk] > 2.0 * per if periods > 2 else t[pk] > 0.5 * per
        c = np.polyfit(t[pk][sel], np.log(np.abs(z[pk][sel])), 1)
        w = np.pi / np.mean(np.diff(t[pk][sel]))
        return float(-c[0] / np.hypot(w, c[0])), cpu

    zeta_env, cpu = envelope(True)
    zeta_zero, _ = envelope(False)
    zz = np.linalg.eigvals(law.sampled_loop_matrix()).astype(complex)
    lam = np.log(zz) / T
    lam = lam[lam.imag > 0]
    near = lam[np.argsort(np.abs(np.abs(lam) - m.omega[0]))[:2]]
    pole = near[np.argmax(near.real)]  # the slower of the regulator / observer pair
    return {"target_zeta": 0.05, "periods": periods, "f1_hz": float(m.omega[0] / (2 * np.pi)),
            "zeta_envelope": zeta_env, "zeta_envelope_estimate_zero": zeta_zero,
            "zeta_pole": float(-pole.real / abs(pole)), "cpu_s_per_run": cpu}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.2 s runs, one repetition")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "arm_lqg.json"))
    args = ap.parse_args()
    repeat = 1 if args.quick else 3
    T = 0.2 if args.quick else 1.0
    out: dict = {"load_average_before": os.getloadavg(), "quick": args.quick}
    pair = collocated_pair(PZT_5H, 0.02, 0.12, 0.5e-3, 0.02, voltage_limit=200.0)
    kw = {"method": "fem", "n_modes": 2, "n_elements": 6, "gravity": None,
          "modal_damping_ratio": 0.005}
    arm = FlexArm(TWO, patches={0: list(pair), 1: list(pair)}, **kw)
    bare = FlexArm(TWO, **kw)
    out["redesign_cpu_s"] = _cpu(lambda: ArmLQG(arm, [0.0, 0.0], 4, 0.05, 1e-3, **PORTS),
                                 repeat)

    def run(a, law_factory):
        def go():
            s = FlexArmSystem(a, voltage=None if law_factory is None else law_factory())
            x0 = s.initial_state(np.r_[0.0, 0.6, 0.01, np.zeros(a.nd - 1)])
            integrate(s, x0, IntegratorSettings(method="rk4", dt=5e-4, duration=T,
                                                output_dt=5e-3))
        return _cpu(go, repeat) / T

    out["bare_s_per_s"] = run(bare, None)
    out["patched_open_s_per_s"] = run(arm, None)
    fixed = ArmLQG(arm, [0.0, 0.6], 4, 0.05, 1e-3, **PORTS)

    def fresh_fixed():
        fixed.reset()
        return fixed

    out["patched_lqg_s_per_s"] = run(arm, fresh_fixed)
    out["patched_relin_s_per_s"] = run(
        arm, lambda: ReLinearisingLQG(arm, [0.0, 0.6], 4, 0.05, 1e-3, every=100, **PORTS))
    out["patched_lqg_over_bare"] = out["patched_lqg_s_per_s"] / out["bare_s_per_s"]
    out["redesign_share_at_N100_1kHz"] = out["redesign_cpu_s"] / (0.1 * out["bare_s_per_s"])
    far = np.array([0.0, 2.4])
    model = ArmPatchModel(arm, far, **PORTS)
    near_law = ArmLQG(arm, [0.0, 0.0], 4, 0.05, 1e-3, **PORTS)
    far_law = ArmLQG(arm, far, 4, 0.05, 1e-3, **PORTS)

    def least(law):
        lam = np.linalg.eigvals(law.lqg.closed_loop(model))
        return float(np.min(-lam.real / np.abs(lam)))

    out["fixed_vs_relinearised"] = {"target_zeta": 0.05, "fixed_design_at_0_0": least(near_law),
                                    "redesigned_at_0_2.4": least(far_law),
                                    "locked_f1_hz_at_0_0": float(ArmPatchModel(
                                        arm, [0.0, 0.0], **PORTS).omega[0] / (2 * np.pi)),
                                    "locked_f1_hz_at_0_2.4": float(model.omega[0] / (2 * np.pi))}
    out["hold_run"] = _hold_run(arm, 2 if args.quick else 10)
    out["load_average_after"] = os.getloadavg()
    out["machine"] = {"python": sys.version.split()[0], "platform": platform.platform(),
                      "cpus": os.cpu_count()}
    p = Path(args.out)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(out, indent=2))
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
