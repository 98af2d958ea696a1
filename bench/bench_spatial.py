"""Real-time factor of ``dual-arm-3d-beam`` (two UR5 + a flexible tube in 3-D, RK4 at 0.25 ms,
5 s) on the compiled spatial path and on the numpy reference path.

    python bench/bench_spatial.py [--repeats 3] [--reference-duration 0.25] [--quick] [--out PATH]

Compiled ("after"): ``flexdyn run dual-arm-3d-beam`` as a user runs it (subprocess, default
environment, warm numba cache: one short warm-up run first), ``repeats`` times; the median of
metrics.json's ``realtime_factor`` (post-processing included, compilation excluded), the wall
and compile times, and the child's CPU time (``resource.getrusage``; on a shared machine wall
time at full load is CPU time divided by the CPU share). Reference ("before"): the same
scenario with ``analysis.path = "reference"`` (the numpy path: each body's ``terms`` from
Python, KKT and projection in numpy, the Python RK4 loop), in-process over
``reference_duration`` seconds only (the 5-s run takes minutes; its per-step cost is
stationary), once. The load average is recorded before and after; ``speedup_wall`` and
``speedup_cpu`` compare the two per simulated second.

Accuracy (``accuracy``): the shipped settings (RK4 at ``dt``, welds projected at the output
samples) against RK4 at dt / 4 with a projection after every step, in-process over the same
duration: per group of coordinates (each arm's joints, each beam's modal coordinates) max |diff|
/ max |reference| over the output samples, with the weld residuals and energy balances of both
(the rule of issue 13 for a changed step or integrator: 1e-4 relative, energy balance < 1e-5,
residual < 1e-9 m). ``blas_threads_in_loop``: the BLAS pools' thread counts inside the
integrator's single-thread limit (threadpoolctl), as a child process sees them.
``cpu_breakdown``: CPU microseconds per part (:func:`cpu_breakdown`: the integration kernel per
step, a projection, the compiled output sample, the loop's Python side per sample, the
post-processing).

``--quick``: one repeat of a 1-s copy of the scenario, accuracy over 0.5 s (checks that the
bench works; the acceptance figure is ``compiled.realtime_factor_median`` of a full run).
Writes ``bench/results/spatial.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "spatial.json"
SCENARIO = "dual-arm-3d-beam"


def _cli() -> list[str]:
    return [sys.executable, "-m", "flexdyn.cli"]


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _scenario_file(tmp: str, duration: float | None) -> str:
    """The shipped scenario's name, or a copy of its file with another duration."""
    if duration is None:
        return SCENARIO
    from flexdyn.scenario.loader import load_scenario

    text = Path(load_scenario(SCENARIO).path).read_text()
    text = text.replace("duration = 5.0", f"duration = {duration!r}")
    out = Path(tmp) / f"{SCENARIO}.toml"
    out.write_text(text)
    return str(out)


def compiled_runs(repeats: int, duration: float | None = None) -> dict:
    """``repeats`` CLI runs of the shipped scenario (after a short warm-up run); ``duration``
    (s) replaces its 5 s."""
    from flexdyn.runners.assembly import run_assembly
    from flexdyn.scenario.loader import load_scenario

    # warm numba's on-disk cache (shared with the CLI processes)
    run_assembly(load_scenario(SCENARIO).with_overrides({"simulation.duration": 0.01,
                                                         "outputs.plots": False}),
                 progress=False)
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        target = _scenario_file(tmp, duration)
        for k in range(repeats):
            out = Path(tmp) / f"run{k}"
            cpu0 = _child_cpu()
            t0 = time.perf_counter()
            proc = subprocess.run(_cli() + ["run", target, "--out", str(out),
                                            "--no-progress"], cwd=tmp, capture_output=True,
                                  text=True)
            wall = time.perf_counter() - t0
            if proc.returncode != 0:
                raise RuntimeError(proc.stderr)
            m = json.loads((out / "metrics.json").read_text())["cases"]["main"]
            runs.append({"realtime_factor": m["realtime_factor"],
                         "wall_time_s": m["wall_time_s"],
                         "compile_time_s": m["compile_time_s"],
                         "path": m.get("path"), "process_wall_s": wall,
                         "process_cpu_s": _child_cpu() - cpu0,
                         "max_constraint_residual_m": m["max_constraint_residual_m"],
                         "energy_balance_rel": m["energy_balance_rel"],
                         "load": os.getloadavg()})
    rtf = [r["realtime_factor"] for r in runs]
    return {"runs": runs, "realtime_factor_median": statistics.median(rtf),
            "simulated_s": 5.0 if duration is None else duration}


def accuracy(duration: float) -> dict:
    """The shipped settings against RK4 at a quarter of the step, projected every step."""
    from flexdyn.runners.assembly import build_assembly3d, run_assembly
    from flexdyn.scenario.loader import load_scenario

    sc = load_scenario(SCENARIO)
    dt = float(sc.data["simulation"]["dt"])
    base = {"simulation.duration": duration, "outputs.plots": False}
    runs = {}
    for key, over in (("shipped", {}), ("quarter_step", {"simulation.dt": dt / 4,
                                                         "analysis.project_at": "step"})):
        c0 = time.process_time()
        res = run_assembly(sc.with_overrides(base | over), progress=False)["main"]
        m = res.metrics
        runs[key] = {"q": res["q"], "cpu_s": time.process_time() - c0,
                     "realtime_factor": m["realtime_factor"],
                     "max_constraint_residual_m": m["max_constraint_residual_m"],
                     "max_constraint_residual_rad": m["max_constraint_residual_rad"],
                     "energy_balance_rel": m["energy_balance_rel"]}
    asm, _, _ = build_assembly3d(sc)
    ref, got = runs["quarter_step"].pop("q"), runs["shipped"].pop("q")
    rel = {}
    for b in asm.bodies:
        qs = asm.qslices[b.name]
        cols = slice(qs.start + 7, qs.stop) if b.nq > b.nv else qs  # beams: modal part
        scale = float(np.max(np.abs(ref[:, cols])))
        rel[b.name] = float(np.max(np.abs(got[:, cols] - ref[:, cols]))) / scale
    sh = runs["shipped"]
    holds = (max(rel.values()) < 1e-4 and sh["energy_balance_rel"] < 1e-5
             and sh["max_constraint_residual_m"] < 1e-9
             and sh["max_constraint_residual_rad"] < 1e-9)
    return {"duration_s": duration, "dt_s": dt, "reference_dt_s": dt / 4,
            "max_rel_diff": rel, "rule_holds": holds} | runs


def cpu_breakdown(name: str = SCENARIO, duration: float = 0.5, calls: int = 200) -> dict:
    """CPU time per part of a run of scenario ``name`` (in-process, ``duration`` s): the
    integration kernel per RK4 step (4 model evaluations and KKT solves, no projection), one
    projection onto the welds (from a state off them by 1e-6 m and from a state on them), the
    compiled output sample, the Python side of the loop per output sample (the run's loop CPU
    less its steps and projections), and the run's post-processing (``postprocess_time_s``:
    metrics from the recorded channels). Microseconds of CPU time (``time.process_time``),
    median of 3 batches of ``calls`` calls; the run's CPU time split into the kernels and the
    rest (set-up and Python)."""
    from flexdyn.assembly.spatial import AssemblySystem3D, pack_joint_laws
    from flexdyn.runners.assembly import run_assembly
    from flexdyn.scenario.loader import load_scenario

    seen: list = []
    original = AssemblySystem3D.fused_steps

    def spy(self, method):  # noqa: ANN001, ANN202
        seen.append(self)
        return original(self, method)

    sc = load_scenario(name).with_overrides({"simulation.duration": duration,
                                             "outputs.plots": False})
    AssemblySystem3D.fused_steps = spy
    try:
        c0 = time.process_time()
        res = run_assembly(sc, progress=False)["main"]
        run_cpu = time.process_time() - c0
    finally:
        AssemblySystem3D.fused_steps = original
    system = seen[-1]
    asm = system.asm
    k = asm.compiled()
    laws = pack_joint_laws(asm, system.joint_laws)
    nq, nv = asm.nq, asm.nv
    dt = float(sc.data["simulation"]["dt"])
    every = max(1, round(float(sc.data["simulation"]["output_dt"]) / dt))
    x = np.concatenate([res["q"][-1], res["v"][-1], [0.0, 0.0]])

    def per_call(f, n: int) -> float:
        f()
        out = []
        for _ in range(3):
            c = time.process_time()
            for _ in range(n):
                f()
            out.append((time.process_time() - c) / n * 1e6)
        return statistics.median(out)

    clock = np.array([0.0, dt, 1e9, nq, nv, 1e-13, 8.0, 0.0, 0.0, 0.0])
    m = every
    step = per_call(lambda: k.rk4(x, clock, 0, m, k.arms, k.beams, k.layout, laws, k.work,
                                  False), max(1, calls // m)) / m
    off = x.copy()
    off[0] += 1e-6
    proj_off = per_call(lambda: k.project(off[:nq], off[nq:nq + nv], 1e-13, 8), calls)
    proj_on = per_call(lambda: k.project(x[:nq], x[nq:nq + nv], 1e-13, 8), calls)
    rec = per_call(lambda: k.record(0.0, x, laws), calls)
    n_steps = int(res.metrics.get("fused_steps") or 0)
    n_samples = len(res.t)
    return {"scenario": name, "duration_s": duration, "steps": n_steps,
            "output_samples": n_samples, "step_kernel_us": step,
            "projection_off_manifold_us": proj_off, "projection_on_manifold_us": proj_on,
            "output_sample_kernel_us": rec,
            "kernels_cpu_s": (n_steps * step + n_samples * (proj_off + rec)) * 1e-6,
            "setup_and_python_cpu_s": max(0.0, run_cpu - (n_steps * step + n_samples
                                                          * (proj_off + rec)) * 1e-6),
            "postprocess_s": res.metrics.get("postprocess_time_s"),
            "run_cpu_s": run_cpu, "loop_and_postprocess_wall_s": res.metrics["wall_time_s"],
            "realtime_factor": res.metrics["realtime_factor"], "load": os.getloadavg(),
            "note": "CPU microseconds per call; kernels_cpu_s: steps x step_kernel_us + "
                    "samples x (projection_off_manifold_us + output_sample_kernel_us); "
                    "setup_and_python_cpu_s: the rest of run_cpu_s (scenario set-up, IK, the "
                    "loop's Python side, post-processing)"}


def blas_threads_in_loop() -> list:
    """(library API, threads) of the BLAS pools inside the integrator's limit."""
    from threadpoolctl import threadpool_info

    from flexdyn.sim.integrators import single_threaded_blas

    with single_threaded_blas():
        return [(i.get("internal_api"), i.get("user_api"), i.get("num_threads"))
                for i in threadpool_info()]


def reference_run(duration: float) -> dict:
    from flexdyn.runners.assembly import run_assembly
    from flexdyn.scenario.loader import load_scenario

    sc = load_scenario(SCENARIO).with_overrides({"simulation.duration": duration,
                                                 "outputs.plots": False,
                                                 "analysis.path": "reference"})
    cpu0 = time.process_time()
    res = run_assembly(sc, progress=False)["main"]
    cpu = time.process_time() - cpu0
    m = res.metrics
    return {"duration_s": duration, "realtime_factor": m["realtime_factor"],
            "wall_time_s": m["wall_time_s"], "process_cpu_s": cpu, "path": m["path"],
            "load": os.getloadavg()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--reference-duration", type=float, default=0.25)
    ap.add_argument("--quick", action="store_true",
                    help="one repeat of a 1-s run, accuracy over 0.5 s")
    ap.add_argument("--accuracy-duration", type=float, default=5.0)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    if args.quick:
        args.repeats, args.accuracy_duration = 1, 0.5
    load0 = os.getloadavg()
    after = compiled_runs(args.repeats, 1.0 if args.quick else None)
    before = reference_run(args.reference_duration)
    acc = accuracy(args.accuracy_duration)
    parts = cpu_breakdown(SCENARIO, 0.5 if args.quick else 1.0)
    sim = after["simulated_s"]
    wall_after = statistics.median(r["wall_time_s"] for r in after["runs"]) / sim
    cpu_after = statistics.median(r["process_cpu_s"] for r in after["runs"]) / sim
    out = {"scenario": SCENARIO, "python": sys.version.split()[0],
           "machine": platform.machine(), "cpus": os.cpu_count(),
           "load_before": load0, "load_after": os.getloadavg(),
           "quick": bool(args.quick), "compiled": after, "reference": before,
           "accuracy": acc, "cpu_breakdown": parts,
           "blas_threads_in_loop": blas_threads_in_loop(),
           "speedup_wall": (before["wall_time_s"] / before["duration_s"]) / wall_after,
           "speedup_cpu": (before["process_cpu_s"] / before["duration_s"]) / cpu_after,
           "note": "compiled: CLI runs, median of repeats; reference: in-process, short run; "
                   "speedup_cpu compares CPU seconds per simulated second (the compiled "
                   "process's CPU includes start-up and scenario set-up)"}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps({k: out[k] for k in ("speedup_wall", "speedup_cpu")}
                     | {"rtf_compiled": after["realtime_factor_median"],
                        "rtf_reference": before["realtime_factor"],
                        "accuracy_rule_holds": acc["rule_holds"],
                        "max_rel_diff": acc["max_rel_diff"],
                        "load": out["load_after"]}))


if __name__ == "__main__":
    main()
