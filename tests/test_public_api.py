"""The public Python API: ``import flexdyn`` stays light (lazy re-exports), every name in
``flexdyn.__all__`` is documented, the S0 passive system built in Python only reproduces
``flexdyn run s0-passive`` to round-off, ``flexdyn.simulate`` with a controller reproduces a
scenario's ``[[controllers]]``, and a shipped scenario run with overrides writes a
``scenario.toml`` that reruns alone to the same result."""

from __future__ import annotations

import inspect
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexdyn as fd
from flexdyn.cli import main
from flexdyn.sim.result import read_timeseries
from flexdyn.studies.s0.python_form import s0_passive_in_python
from tolerances import PYTHON_VS_SCENARIO_REL

HEAVY = ("numba", "scipy", "pinocchio", "matplotlib", "meshcat")
# metrics that measure the machine, not the physics
TIMING = {"wall_time_s", "realtime_factor", "compile_time_s"}
RECORD = {"status", "reason", "t_end_s", "path"}  # metrics.json's case record beside the metrics
SHORT = 0.05  # s of simulated time: 250 RK4 steps of s0-passive


def test_import_flexdyn_is_light(tmp_path: Path) -> None:
    code = ("import sys, flexdyn\n"
            f"heavy = [m for m in {HEAVY!r} if m in sys.modules]\n"
            "assert not heavy, heavy\n"
            "assert flexdyn.FlexdynError.__module__ == 'flexdyn.errors'\n"
            "flexdyn.load_scenario\n"      # first use imports the loader only
            "print(sorted(m for m in ('numba', 'pinocchio', 'meshcat') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-P", "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "meshcat" not in out.stdout


def test_every_public_name_resolves_and_is_documented() -> None:
    missing = []
    for name in fd.__all__:
        obj = getattr(fd, name)
        doc = inspect.getdoc(obj) or ""
        if not doc.strip() or doc.startswith(f"{name}("):  # dataclass placeholder docstring
            missing.append(name)
    assert not missing, f"public names without a docstring: {missing}"
    assert set(fd.__all__) <= set(dir(fd))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        fd.nope  # noqa: B018


def _documented_params(obj: object) -> list[str]:
    """Parameters of ``obj``'s signature missing from its numpydoc Parameters section."""
    doc = inspect.getdoc(obj) or ""
    sec = re.search(r"Parameters\n-+\n(.*?)(\n\n[A-Z][a-z]+\n-+\n|\Z)", doc, re.S)
    text = sec.group(1) if sec else ""
    listed = set()
    for line in text.splitlines():
        m = re.match(r"^(\*{0,2}[A-Za-z_][\w, *]*?)\s*(:|$)", line)
        if m and not line.startswith(" "):
            listed |= {p.strip().lstrip("*") for p in m.group(1).split(",")}
    sig = inspect.signature(obj)
    return [p for p in sig.parameters if p not in ("self", "cls") and p not in listed]


@pytest.mark.parametrize("obj", [fd.simulate, fd.load_scenario, fd.Scenario.with_overrides,
                                 fd.Scenario.run, fd.sim.simulate.initial_state,
                                 fd.sim.simulate.joint_torques, fd.load_arm],
                         ids=lambda o: o.__qualname__)
def test_parameters_documented(obj: object) -> None:
    assert _documented_params(obj) == []


# --- S0 passive in Python only ----------------------------------------------------------------

def _physics_metrics(res: fd.SimulationResult, asm: fd.Assembly, beam: fd.FloatingBeam
                     ) -> dict[str, float]:
    """The runner's metrics of a planar two-arm held beam, from the result's channels."""
    from flexdyn.assembly import object_space as osm

    m = {k: v for k, v in res.metrics.items() if k not in TIMING}
    m["max_joint_torque_nm"] = float(np.abs(res["tau"]).max())
    lam = res["lam"]
    m["max_boundary_force_n"] = float(max(np.linalg.norm(lam[:, r:r + 2], axis=1).max()
                                          for r in (0, 3)))
    eta = res["q"][:, asm.slices["beam"]][:, beam.nq - beam.n:]
    m["max_beam_deflection_m"] = float(np.abs(
        eta @ beam.basis.shapes(np.linspace(0.0, beam.length, 41), "v").T).max())
    L = beam.length
    model = osm.ObjectSpaceModel([asm.by_name[n].arm for n in ("left", "right")],
                                 (osm.Grasp((-L / 2, 0.0), 0.0), osm.Grasp((L / 2, 0.0), np.pi)),
                                 beam.mass_total, beam.mass_total * L**2 / 12.0)
    m["max_internal_force_n"] = osm.max_internal_force_n(
        model, res["q"][:, asm.slices["beam"]][:, :3], -lam)
    return m


def _close(a: float | None, b: float | None) -> bool:
    if a is None or b is None:
        return a is b
    return abs(a - b) <= PYTHON_VS_SCENARIO_REL * max(abs(a), abs(b), 1e-300)


def test_s0_passive_in_python_matches_flexdyn_run(tmp_path: Path) -> None:
    system, q0, beam = s0_passive_in_python()
    res = fd.simulate(system, SHORT, q0=q0, dt=2e-4, output_dt=1e-3, integrator="rk4")
    mine = _physics_metrics(res, system.asm, beam)

    f = tmp_path / "short.toml"
    f.write_text(f'extends = "s0-passive"\n[simulation]\nduration = {SHORT}\n'
                 '[outputs]\nplots = false\n')
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out), "--no-progress"]) == 0
    ref = json.loads((out / "metrics.json").read_text())["cases"]["main"]
    assert ref["status"] == "ok" and ref["t_end_s"] == pytest.approx(SHORT)
    ref = {k: v for k, v in ref.items() if k not in TIMING | RECORD}
    assert set(ref) <= set(mine), sorted(set(ref) - set(mine))
    bad = {k: (mine[k], ref[k]) for k in ref if not _close(mine[k], ref[k])}
    assert not bad, bad
    assert mine["simulated_time_s"] == pytest.approx(SHORT)
    # the trajectories themselves, not only their summaries
    ts = read_timeseries(out / "timeseries.npz")["main"]
    assert np.array_equal(ts.t, res.t)
    scale = np.abs(ts["q"]).max()
    assert np.abs(ts["q"] - res["q"]).max() <= PYTHON_VS_SCENARIO_REL * scale
    print(f"\nPython-only vs flexdyn run s0-passive ({SHORT} s): max |dq| = "
          f"{np.abs(ts['q'] - res['q']).max():.3g}, metrics {len(ref)} equal")


def test_simulate_controller_matches_scenario_controllers() -> None:
    """simulate(controller={robot: JointPD}) = the scenario's [[controllers]] (joint-pd
    evaluated at every stage), and the system's own input is restored afterwards."""
    kp, kd = [40.0, 30.0, 20.0], [2.0, 1.5, 1.0]
    sc = fd.load_scenario("s0-passive").with_overrides({
        "simulation.duration": 0.02, "outputs.plots": False,
        "controllers": [{"robot": "left", "kp": kp, "kd": kd, "amplitude": 0.05,
                         "frequency": 2.0}]})
    ref = sc.run().cases["main"]
    system, q0, _ = s0_passive_in_python()
    sl = system.asm.slices["left"]
    law = fd.JointPD(system.asm.by_name["left"].arm, q0[sl], kp, kd, gravity_compensation=True,
                     amplitude=0.05, frequency=2.0)
    res = fd.simulate(system, 0.02, q0=q0, dt=2e-4, output_dt=1e-3, controller={"left": law})
    assert system.torque is None
    assert np.abs(ref["tau"]).max() > 0.0
    for ch in ("q", "tau", "lam"):
        scale = np.abs(ref[ch]).max()
        assert np.abs(res[ch] - ref[ch]).max() <= PYTHON_VS_SCENARIO_REL * scale, ch


def test_simulate_errors() -> None:
    system, q0, _ = s0_passive_in_python()
    with pytest.raises(fd.FlexdynError, match="expected x0 or q0"):
        fd.simulate(system, 0.01)
    with pytest.raises(fd.FlexdynError, match="expected shapes"):
        fd.simulate(system, 0.01, q0=q0[:-1])
    with pytest.raises(fd.FlexdynError, match="expected robot names among left, right, beam"):
        fd.simulate(system, 0.01, q0=q0, controller={"middle": lambda t, q, v: 0 * v})
    with pytest.raises(fd.FlexdynError, match="integrator"):
        fd.simulate(system, 0.01, q0=q0, integrator="leapfrog")


# --- overrides and the written scenario.toml --------------------------------------------------

def test_override_run_writes_a_scenario_that_reruns_alone(tmp_path: Path) -> None:
    """s0-static (extends s0-passive extends _s0-system) with overrides: Scenario.run(out)
    writes a complete scenario.toml; `flexdyn run` of that file alone, from another folder,
    gives the same physics metrics and trajectories."""
    base = fd.load_scenario("s0-static")
    sc = base.with_overrides({"simulation.duration": 0.02, "robots[*].damping": 0.05,
                              "beams[name=beam].modes": 3, "outputs.plots": False})
    assert base.data["simulation"]["duration"] == 0.5
    first = sc.run(out=tmp_path / "first")
    assert first.out == tmp_path / "first"
    written = tmp_path / "first" / "scenario.toml"
    text = written.read_text()
    assert "extends" not in text and "modes = 3" in text
    moved = tmp_path / "elsewhere" / "again.toml"
    moved.parent.mkdir()
    moved.write_text(text)
    assert main(["run", str(moved), "--out", str(tmp_path / "second"), "--no-progress"]) == 0
    m1 = json.loads((tmp_path / "first" / "metrics.json").read_text())["cases"]
    m2 = json.loads((tmp_path / "second" / "metrics.json").read_text())["cases"]
    strip = {c: {k: v for k, v in m.items() if k not in TIMING} for c, m in m1.items()}
    assert strip == {c: {k: v for k, v in m.items() if k not in TIMING} for c, m in m2.items()}
    assert m1["main"]["status"] == "ok"
    assert ({k: v for k, v in strip["main"].items() if k not in RECORD}
            == {k: v for k, v in first.metrics["main"].items() if k not in TIMING | RECORD})
    a = read_timeseries(tmp_path / "first" / "timeseries.npz")["main"]
    b = read_timeseries(tmp_path / "second" / "timeseries.npz")["main"]
    assert set(a.channels) == set(b.channels)
    for ch in a.channels:
        assert np.array_equal(a[ch], b[ch]), ch
    assert fd.load_scenario(moved).data == sc.data
