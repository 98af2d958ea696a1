"""flexdyn against MuJoCo on S0's system: the coupled case's realtime factor beside a MuJoCo model
of the same two arms and beam, in the same run.

    python bench/bench_mujoco.py [--quick] [--repeats N] [--out PATH]

Skipped cleanly (a JSON with ``"skipped"``, exit 0) when ``mujoco`` is not importable (it is in
the ``peers`` extra: ``pip install ".[peers]"``).

flexdyn: ``flexdyn run`` of the shipped ``s0`` study reduced to ``coupled_composite`` (plots
off), each run a fresh process after one warm-up run, warm numba cache; the figure is the
case's ``realtime_factor`` from metrics.json (post-processing included, compilation excluded).

MuJoCo: the same system built from the same data (urdf/s0_arm.urdf for both arms, the bases and
the beam of flexdyn/scenarios/_s0-system.toml): two planar 3R arms in the vertical plane
(gravity along -y), the beam a chain of ``SEGMENTS`` = 8 rigid segments (mass and rotary
inertia of each segment, rho A l and rho A l^3 / 12) joined by 7 hinges whose springs carry
the beam's bending stiffness, k = E I / l per hinge (l = L / 8: the Hencky bar-chain
discretisation of the Euler-Bernoulli beam), the first segment fixed to the left arm's tip
frame and the last welded to the right arm's (an equality weld between two sites), hinge
damping c = k tau (the study's Kelvin-Voigt retardation time tau), MuJoCo's ``implicitfast``
integrator at ``MJ_DT`` = 62.5 us, 16 steps per tick (joint springs are explicit in MuJoCo:
the chain's highest mode diverges at 0.1 ms). The law is Python at 1 kHz, zero-order hold
between ticks: joint-space PD through the arms' block of MuJoCo's mass matrix, tau = M_aa (Kp
(q_d - q) - Kv qd) + bias (gravity, Coriolis), Kp = 900 1/s^2, Kv = 60 1/s (S0's gains),
q_d(t) the arms' joint positions on S0's reference X_d(t) (S0 eq. 33, closed-form inverse
kinematics of the chord pose, precomputed per tick, not timed), from the flexdyn case's
initial pose (``[s0_study] pose0``) with the beam straight. Timed: the loop of ticks (law +
``mj_step`` calls), wall time, median of ``--repeats`` runs of ``duration`` simulated seconds
(shipped 10 s, ``--quick`` 1 s), interleaved with the flexdyn runs; also recorded: the largest
weld residual and the final tracking error, so a fast but wrong model shows. This is a peer
in cost per simulated second, not a model check: a hinge chain has no foreshortening and a
stiffness only at 8 stations.

Target (quiet machine): ``ratio_flexdyn_over_mujoco`` (flexdyn realtime factor /
MuJoCo realtime factor) >= 0.5 (floor), target 1. Writes ``bench/results/mujoco.json``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import platform
import statistics
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results" / "mujoco.json"
SEGMENTS = 8
MJ_DT = 6.25e-5  # s: 16 MuJoCo steps per 1 ms tick (the chain diverges at 1e-4 s)
CONTROL_HZ = 1000.0
KP, KV = 900.0, 60.0  # S0's gains [1/s^2], [1/s]
FLOOR, TARGET = 0.5, 1.0


def arm_links(urdf: Path) -> list[dict]:
    """The revolute chain of a planar URDF: per joint the origin offset (xyz) and the child
    link's mass, centre of mass and diagonal inertia; the fixed ``ee`` frame's offset."""
    root = ET.parse(urdf).getroot()
    links = {ln.get("name"): ln for ln in root.findall("link")}
    chain, ee = [], None
    for j in root.findall("joint"):
        xyz = [float(v) for v in j.find("origin").get("xyz").split()]
        if j.get("type") == "fixed":
            ee = xyz
            continue
        inertial = links[j.find("child").get("link")].find("inertial")
        ine = inertial.find("inertia")
        chain.append({"offset": xyz, "mass": float(inertial.find("mass").get("value")),
                      "com": [float(v) for v in inertial.find("origin").get("xyz").split()],
                      "inertia": [float(ine.get(k)) for k in ("ixx", "iyy", "izz")]})
    return chain + [{"ee": ee}]


def mjcf(side: str, base: tuple[float, float, float], chain: list[dict], beam: dict | None
         ) -> str:
    """One arm's body tree (and the beam chain on the left arm's tip) as MJCF."""
    x, y, yaw = base
    out = [f'<body name="{side}_base" pos="{x} {y} 0" euler="0 0 {yaw}">']
    depth = 1
    for k, link in enumerate(chain[:-1], start=1):
        ox, oy, oz = link["offset"]
        cx, cy, cz = link["com"]
        ixx, iyy, izz = link["inertia"]
        out.append(f'<body name="{side}{k}" pos="{ox} {oy} {oz}">'
                   f'<joint name="{side}_j{k}" type="hinge" axis="0 0 1"/>'
                   f'<inertial pos="{cx} {cy} {cz}" mass="{link["mass"]}" '
                   f'diaginertia="{ixx} {iyy} {izz}"/>')
        depth += 1
    ex, ey, ez = chain[-1]["ee"]
    if beam is None:  # the right arm: its tip frame turned by pi (the grip's angle offset)
        out.append(f'<site name="{side}_ee" pos="{ex} {ey} {ez}" euler="0 0 180"/>')
    else:
        out.append(f'<body name="beam0" pos="{ex} {ey} {ez}">')
        seg = beam["length"] / SEGMENTS
        m = beam["rhoA"] * seg
        izz = m * seg * seg / 12.0
        for i in range(SEGMENTS):
            if i:
                out.append(f'<body name="beam{i}" pos="{seg} 0 0">'
                           f'<joint name="beam_h{i}" type="hinge" axis="0 0 1" '
                           f'stiffness="{beam["EI"] / seg}" '
                           f'damping="{beam["EI"] / seg * beam["retardation_s"]}"/>')
            out.append(f'<inertial pos="{seg / 2} 0 0" mass="{m}" '
                       f'diaginertia="{izz / 100} {izz} {izz}"/>')
        out.append(f'<site name="beam_end" pos="{seg} 0 0"/>')
        out.append("</body>" * SEGMENTS)
    out.append("</body>" * depth)
    return "".join(out)


def s0_model_xml() -> tuple[str, dict]:
    """The MJCF text of S0's two arms + 8-segment hinge beam, and the data it was built from."""
    from flexdyn.beam.section import BeamProperties, Material, Section
    from flexdyn.scenario.loader import load_scenario

    system = load_scenario("s0").data  # resolved: _s0-system's arms and beam, s0's damping
    bm = system["beams"][0]
    props = BeamProperties.from_material(bm["length"], Material(E=bm["E"], rho=bm["rho"]),
                                         Section.parse(bm["section"]))
    # in-plane bending (x-y, displacement v): EIz; Kelvin-Voigt: hinge damping k * tau
    beam = {"length": bm["length"], "rhoA": props.rhoA, "EI": props.EIz,
            "retardation_s": bm["retardation_time"]}
    repo = HERE.parent
    chain = arm_links(repo / "urdf" / "s0_arm.urdf")
    left, right = system["robots"]
    bases = [(r["base"]["xyz"][0], r["base"]["xyz"][1], r["base"]["rpy"][2]) for r in (left,
                                                                                        right)]
    g = system["world"]["gravity"]
    xml = (f'<mujoco model="s0-hinge-beam"><compiler angle="radian"/>'
           f'<option timestep="{MJ_DT}" gravity="{g[0]} {g[1]} {g[2]}" '
           f'integrator="implicitfast"/><worldbody>'
           + mjcf("l", bases[0], chain, beam) + mjcf("r", bases[1], chain, None)
           + '</worldbody><equality><weld site1="beam_end" site2="r_ee" '
             'solref="0.0005 1"/></equality></mujoco>')
    # the site euler above is in degrees in the right arm's tip: MJCF angle="radian" here
    xml = xml.replace('euler="0 0 180"', f'euler="0 0 {math.pi}"')
    return xml, {"beam": beam, "bases": bases, "segments": SEGMENTS, "mj_dt_s": MJ_DT}


def mujoco_run(duration: float) -> dict:
    """One MuJoCo run of ``duration`` seconds under the 1 kHz Python PD law (module docstring)."""
    import mujoco

    from flexdyn.assembly import object_space as osm
    from flexdyn.scenario.loader import load_scenario
    from flexdyn.studies.s0.laws import S0Reference
    from flexdyn.studies.s0.model import s0_model

    xml, info = s0_model_xml()
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    st = load_scenario("s0").data["s0_study"]
    osm_model = s0_model()
    osm_data = osm_model.create_data()
    ref = S0Reference(amplitude=st["amplitude"], offset_y=st["offset_y"])
    arm_q = [model.jnt_qposadr[model.joint(f"{s}_j{k}").id] for s in "lr" for k in (1, 2, 3)]
    arm_v = [model.jnt_dofadr[model.joint(f"{s}_j{k}").id] for s in "lr" for k in (1, 2, 3)]
    q0 = osm.joint_configuration(osm_model, osm_data, np.asarray(st["pose0"], dtype=float))
    data.qpos[arm_q] = q0
    mujoco.mj_forward(model, data)
    n_ticks = int(round(duration * CONTROL_HZ))
    per_tick = int(round(1.0 / (CONTROL_HZ * MJ_DT)))
    q_ref = np.empty((n_ticks, 6))
    seed = q0
    for k in range(n_ticks):  # the reference's joint positions (not timed)
        seed = osm.joint_configuration(osm_model, osm_data, ref(k / CONTROL_HZ)[0], q0=seed)
        q_ref[k] = seed
    site_a, site_b = model.site("beam_end").id, model.site("r_ee").id
    residual = 0.0
    full = np.zeros((model.nv, model.nv))
    if hasattr(data, "qM"):  # MuJoCo 3: mj_fullM(m, dst, qM)
        def fill_inertia(dst: np.ndarray) -> None:
            mujoco.mj_fullM(model, dst, data.qM)
    else:  # MuJoCo 4: mj_fullM(m, d, dst)
        def fill_inertia(dst: np.ndarray) -> None:
            mujoco.mj_fullM(model, data, dst)
    t0 = time.perf_counter()
    for k in range(n_ticks):
        q, v = data.qpos[arm_q], data.qvel[arm_v]
        fill_inertia(full)
        data.qfrc_applied[arm_v] = (full[np.ix_(arm_v, arm_v)] @ (KP * (q_ref[k] - q) - KV * v)
                                    + data.qfrc_bias[arm_v])
        for _ in range(per_tick):
            mujoco.mj_step(model, data)
        residual = max(residual, float(np.linalg.norm(data.site_xpos[site_a]
                                                      - data.site_xpos[site_b])))
    wall = time.perf_counter() - t0
    ok = bool(np.all(np.isfinite(data.qpos)))
    return {"realtime_factor": duration / wall, "wall_s": wall, "finite": ok,
            "max_weld_residual_m": residual,
            "final_joint_error_rad": float(np.max(np.abs(q_ref[-1] - data.qpos[arm_q]))),
            "mj_steps": n_ticks * per_tick, **info}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 s of simulated time")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each (median)")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    doc: dict = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                             "cpu_count": os.cpu_count()},
                 "date": time.strftime("%Y-%m-%d %H:%M:%S"), "quick": args.quick,
                 "repeats": args.repeats, "load_avg_start": os.getloadavg(),
                 "floor": FLOOR, "target": TARGET}
    if importlib.util.find_spec("mujoco") is None:
        doc["skipped"] = "mujoco is not importable (pip install '.[peers]')"
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(doc, indent=2) + "\n")
        print(doc["skipped"])
        return doc
    import sys

    import mujoco

    sys.path.insert(0, str(HERE))
    from bench_busy import run_once, scenario_text

    duration = 1.0 if args.quick else 10.0
    doc["mujoco_version"] = mujoco.__version__
    doc["duration_s"] = duration
    with tempfile.TemporaryDirectory(prefix="flexdyn-bench-mujoco-") as name:
        tmp = Path(name)
        scenario = tmp / "s0-coupled-composite.toml"
        scenario.write_text(scenario_text(duration if args.quick else None))
        run_once(scenario, tmp / "warm")  # numba's cache filled if cold (not timed)
        mujoco_run(0.01)  # MuJoCo warm-up
        flex, mj = [], []
        for i in range(args.repeats):  # interleaved: the same load on both
            flex.append(run_once(scenario, tmp / f"flexdyn{i}"))
            mj.append(mujoco_run(duration))
    doc["flexdyn"] = {"runs": flex, "realtime_factor_median":
                      statistics.median(r["realtime_factor"] for r in flex)}
    doc["mujoco"] = {"runs": mj, "realtime_factor_median":
                     statistics.median(r["realtime_factor"] for r in mj)}
    doc["ratio_flexdyn_over_mujoco"] = (doc["flexdyn"]["realtime_factor_median"]
                                        / doc["mujoco"]["realtime_factor_median"])
    doc["acceptance"] = {"floor_holds": doc["ratio_flexdyn_over_mujoco"] >= FLOOR,
                         "target_holds": doc["ratio_flexdyn_over_mujoco"] >= TARGET}
    doc["load_avg_end"] = os.getloadavg()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"flexdyn {doc['flexdyn']['realtime_factor_median']:.3g}x, MuJoCo "
          f"{doc['mujoco']['realtime_factor_median']:.3g}x real time: ratio "
          f"{doc['ratio_flexdyn_over_mujoco']:.3g} (floor {FLOOR}); written to {args.out}")
    return doc


if __name__ == "__main__":
    main()
