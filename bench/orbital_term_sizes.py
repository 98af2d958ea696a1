"""Size of the orbital terms relative to the arm's own dynamics for S2's numbers.

S2 (SEEDS.md): platform 240,120 kg, I = 2.67e8 kg m^2 about the orbit normal, 115.35 m long
(I_a taken as 1 % of I_p: a slender body; a choice, S2 gives one inertia); arm base 50 m from the
platform's centre of mass along its long axis; two links of 7.5 m and 1800 kg (uniform rods:
I about the joint m L^2 / 3 = 33,750 kg m^2, S2's number); orbit period 6000 s; link 1 slews
90 -> 60 deg, link 2 through 60 deg in 2 s on a cubic with zero end rates; bending 0.16 Hz.

Along the manoeuvre (41 instants) the generalised forces in the minimal coordinates
(joint 1, joint 2, pitch) are evaluated with T^T (the null-space projection of
:mod:`flexdyn.flexarm.minimal_form`): the arm's inertial and velocity forces
T^T (M a + h) with the orbital field off, the Coriolis part and the tidal + centrifugal part of
Hill's field on the links (differences of the links' biases with the field on and off), and the
platform's gravity-gradient moment at a 5 deg pitch. Output: the largest of each per row and the
ratios, in bench/results/orbital_term_sizes.json (key ``ratios``). Also the manoeuvre's pitch
change on a free-floating platform (no orbit, translating, started at zero momentum; key
``free_floating_pitch_change_rad``): the base coordinates integrated (RK4, 10 ms) from
bdot = -H_b^-1 H_r thetadot along the prescribed joint motion
(:func:`flexdyn.flexarm.zero_momentum_rates`). Rigid links: the orbital
terms on a flexible link differ from these by the elastic deflection (small-deflection model).

Run: ``.venv/bin/python bench/orbital_term_sizes.py`` (a few seconds; ``--quick`` uses 11
instants).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform as _platform
import time
from pathlib import Path

import numpy as np

from flexdyn.assembly.platform import Platform2D, orbit_rate, pitch_stiffness
from flexdyn.flexarm import FlexArm, read_skeleton, zero_momentum_rates
from flexdyn.flexarm.minimal_form import flexible_arm_terms

ROOT = Path(__file__).resolve().parents[1]


def s2_arm(orbital_terms: bool, free: bool = False) -> FlexArm:
    sk = read_skeleton(ROOT / "urdf" / "two_link_flexible.urdf")
    links = tuple(dataclasses.replace(lk, length=7.5, m=1800.0, izz=1800.0 * 7.5 ** 2 / 12,
                                      com_x=3.75, hub=None, tip=None, beam=None)
                  for lk in sk.links)
    sk = dataclasses.replace(sk, base=(50.0, 0.0, 0.0), links=links)
    ip = 2.67e8
    pl = (Platform2D(240120.0, 0.01 * ip, ip, ip, translation=True) if free
          else Platform2D(240120.0, 0.01 * ip, ip, ip, orbit_rate=orbit_rate(6000.0)))
    return FlexArm(sk, flexible=[], gravity=None, platform=pl, orbital_terms=orbital_terms)


def cubic(t: float, a: float, b: float, T: float = 2.0) -> tuple[float, float, float]:
    s = min(max(t / T, 0.0), 1.0)
    d = b - a
    return (a + d * (3 * s * s - 2 * s ** 3), d * (6 * s - 6 * s * s) / T,
            d * (6 - 12 * s) / T ** 2)


def joints(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    th1, w1, a1 = cubic(t, math.radians(90), math.radians(60))
    th2, w2, a2 = cubic(t, 0.0, math.radians(60))
    return np.array([th1, th2]), np.array([w1, w2]), np.array([a1, a2])


def free_floating_pitch_change(h: float = 0.01) -> float:
    arm = s2_arm(False, free=True)

    def f(t: float, b: np.ndarray) -> np.ndarray:
        th, w, _ = joints(t)
        q, _ = arm.configure(np.concatenate([th, b]))
        return zero_momentum_rates(arm, q, w)[arm.nj:]

    b = np.zeros(3)
    t = 0.0
    for _ in range(int(round(2.0 / h))):
        k1 = f(t, b)
        k2 = f(t + h / 2, b + h / 2 * k1)
        k3 = f(t + h / 2, b + h / 2 * k2)
        k4 = f(t + h, b + h * k3)
        b = b + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return float(b[2])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" /
                    "orbital_term_sizes.json")
    args = ap.parse_args()
    t0 = time.process_time()
    on, off = s2_arm(True), s2_arm(False)
    n = on.platform.orbit_rate
    rows = ["joint1", "joint2", "pitch"]
    peak = {k: np.zeros(3) for k in ("arm", "coriolis", "tidal")}
    for t in np.linspace(0.0, 2.0, 11 if args.quick else 41):
        th, w, a = joints(t)
        nu, nud, nudd = np.r_[th, 0.0], np.r_[w, 0.0], np.r_[a, 0.0]
        q, v = off.configure(nu, nud)
        st = flexible_arm_terms(off, q, v)
        f_arm = st.B @ nudd + st.H  # T^T (M a + h), the platform held at this instant
        Qc, Qt = np.zeros(off.nv), np.zeros(off.nv)
        z = np.zeros(off.nv)
        for i in range(off.nj):
            s = off.asm.slices[off.link_names[i]]
            b_on, b_off = on.body(i), off.body(i)
            tid = b_off.bias(q[s], z[s]) - b_on.bias(q[s], z[s])
            Qt[s] = tid
            Qc[s] = b_off.bias(q[s], v[s]) - b_on.bias(q[s], v[s]) - tid
        for key, f in (("arm", f_arm), ("coriolis", st.T.T @ Qc), ("tidal", st.T.T @ Qt)):
            peak[key] = np.maximum(peak[key], np.abs(f))
    pl = on.platform
    gg = 3 * n * n * (pl.inertia_transverse - pl.inertia_axial) * math.sin(
        math.radians(5)) * math.cos(math.radians(5))
    wb2 = (2 * math.pi * 0.16) ** 2
    doc = {
        "orbit_rate_rad_s": n,
        "peak_generalised_force_nm": {k: dict(zip(rows, map(float, v), strict=True))
                                      for k, v in peak.items()},
        "platform_gravity_gradient_moment_nm_at_5deg": gg,
        "free_floating_pitch_change_rad": free_floating_pitch_change(0.05 if args.quick
                                                                     else 0.01),
        "ratios": {
            "coriolis_over_arm": dict(zip(rows, map(float, peak["coriolis"] / peak["arm"]),
                                          strict=True)),
            "tidal_over_arm": dict(zip(rows, map(float, peak["tidal"] / peak["arm"]),
                                       strict=True)),
            "platform_gravity_gradient_over_arm_pitch_moment": gg / float(peak["arm"][2]),
            "tidal_stiffness_over_bending_stiffness": 3 * n * n / wb2,
            "manoeuvre_over_libration_period": 3.0 / (2 * math.pi / math.sqrt(pitch_stiffness(
                n, pl.inertia_axial, pl.inertia_transverse, pl.inertia_pitch))),
        },
        "machine": {"cpu": _platform.processor() or _platform.machine(),
                    "loadavg": os.getloadavg(), "cpu_time_s": time.process_time() - t0},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps(doc["ratios"], indent=2))


if __name__ == "__main__":
    main()
