"""Run status vocabulary, exit codes, settings refused before a run, BLAS threads, compile time
and the command line's checks."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from flexdyn.cli import build_parser, main
from flexdyn.errors import CorruptOutputError, NonPhysicalError, RunLimitError
from flexdyn.scenario.loader import load_scenario
from flexdyn.sim.integrators import IntegratorSettings, compile_seconds, integrate
from flexdyn.sim.result import EXIT_CODES, KEPT_WHEN_NOT_OK, SimulationResult, write_timeseries
from flexdyn.viz.export import load_saved_run, main_case

SWING = """
[scenario]
name = "swing"
[world]
gravity = [0.0, -9.81, 0.0]
[[robots]]
name = "arm"
urdf = "s0_arm"
[simulation]
dt = 0.001
duration = 0.2
{extra}
[outputs]
plots = {plots}
"""


def swing(tmp_path: Path, extra: str = "", plots: str = "false", name: str = "swing.toml"
          ) -> Path:
    path = tmp_path / name
    path.write_text(SWING.format(extra=extra, plots=plots))
    return path


class Decay:
    """x' = -x with an optional hook called in rhs (what happens inside the run loop)."""

    units = {"x": "1"}

    def __init__(self, hook=None) -> None:  # noqa: ANN001
        self.hook = hook

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        if self.hook is not None:
            self.hook()
        return -x

    def outputs(self, t: float, x: np.ndarray) -> dict:
        return {"x": x.copy()}


# -- status vocabulary -------------------------------------------------------------------------
def test_ok_run_writes_status_run_table_and_case_fields(tmp_path: Path) -> None:
    out = tmp_path / "o"
    assert main(["run", str(swing(tmp_path)), "--out", str(out), "--no-progress"]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] == "ok"
    assert set(doc["run"]) == {"wall_time_s", "compile_time_s", "path"}
    assert doc["run"]["compile_time_s"] >= 0.0 and doc["run"]["path"] in ("compiled",
                                                                          "reference")
    case = doc["cases"]["main"]
    assert case["status"] == "ok" and case["reason"] == ""
    assert case["t_end_s"] == pytest.approx(0.2, abs=1e-12)
    assert case["wall_time_s"] > 0.0 and case["realtime_factor"] > 0.0
    assert not list(tmp_path.glob("o.partial-*"))  # renamed over DIR


def test_exit_codes_of_the_vocabulary() -> None:
    assert EXIT_CODES == {"ok": 0, "invalid": 2, "diverged": 1, "failed": 1, "interrupted": 130}


@pytest.fixture(scope="module")
def weighted_run(tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    """The s0 study with S0's weighted load distribution on the coupled model (diverges at
    about 0.74 s: the elastic modes get negative damping), 0.8 s, one coupled case; run
    in-process through the CLI's main (returns exit status, stderr, metrics.json)."""
    import contextlib
    import io

    tmp = tmp_path_factory.mktemp("weighted")
    d = load_scenario("s0").data
    d["s0_study"].update(cases=["coupled_ctc"], distribution="weighted", duration=0.8)
    d["outputs"]["plots"] = False
    (tmp / "w.toml").write_text(tomli_w.dumps(d))
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["run", str(tmp / "w.toml"), "--out", str(tmp / "out"), "--no-progress"])
    return rc, err.getvalue(), json.loads((tmp / "out" / "metrics.json").read_text())


def test_failed_study_case_exits_1_and_names_the_case(weighted_run) -> None:  # noqa: ANN001
    rc, err, doc = weighted_run
    assert rc == 1, err
    assert doc["status"] == "diverged"
    case = doc["cases"]["coupled_ctc"]
    assert case["status"] == "diverged" and "diverged at t =" in case["reason"]
    assert "coupled_ctc" in err and "t = 0.7" in err
    assert "Traceback" not in err


def test_metrics_of_a_failed_case_are_null(weighted_run) -> None:  # noqa: ANN001
    """No settle_time_s = 0 or a 1.2e6 N m torque as a normal metric: physics metrics null,
    only where and how far it got (and its own timing) kept."""
    _, _, doc = weighted_run
    case = doc["cases"]["coupled_ctc"]
    assert 0.5 < case["diverged_at_s"] < 0.8 and case["simulated_time_s"] > 0.5
    physics = {k: v for k, v in case.items()
               if k not in (*KEPT_WHEN_NOT_OK, "status", "reason", "t_end_s")}
    assert {"settle_time_s", "rmse_x_m", "max_joint_torque_nm"} <= set(physics)
    assert all(v is None for v in physics.values()), physics


# -- settings refused before the run -------------------------------------------------------------
def test_integrator_settings_refusals() -> None:
    with pytest.raises(NonPhysicalError, match="dt: expected a real number"):
        IntegratorSettings(dt="1e-3")
    with pytest.raises(RunLimitError, match="output_dt: expected a whole number of steps"):
        IntegratorSettings(dt=1e-3, output_dt=2.5e-3)
    with pytest.raises(RunLimitError, match="max_steps"):
        IntegratorSettings(dt=1e-300, duration=1.0)
    with pytest.raises(RunLimitError, match="max_samples"):
        IntegratorSettings(dt=1e-3, duration=1.0, max_samples=100)
    s = IntegratorSettings(dt=np.float64(1e-3), output_dt=2e-3, duration=1.0)
    assert type(s.dt) is float and s.record_every == 2 and s.n_samples == 501
    IntegratorSettings(method="adaptive", dt=1e-3, output_dt=2.5e-3)  # no fixed step


@pytest.mark.parametrize(("extra", "key"), [
    ("max_steps = 10.0", "simulation.max_steps"),
    ("max_samples = 50.0", "simulation.max_samples"),
    ("output_dt = 0.0025", "simulation.output_dt"),
    ("max_steps = 2.5", "simulation.max_steps"),
])
def test_run_bounds_are_named_errors_before_the_run(tmp_path: Path, capsys, extra: str,
                                                    key: str) -> None:  # noqa: ANN001
    good = tmp_path / "o"
    good.mkdir()
    (good / "metrics.json").write_text("earlier")
    path = swing(tmp_path, extra)
    assert main(["run", str(path), "--out", str(good), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err and key in err, err
    assert (good / "metrics.json").read_text() == "earlier"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o", "swing.toml"]


@pytest.mark.parametrize(("study", "key"), [
    ({"cases": ["fast_vfc"], "output_dt": 2.5e-4, "fast_dt": 1e-4}, "s0_study.output_dt"),
    ({"cases": ["coupled_ctc"], "control_rate_hz": 300.0}, "s0_study.control_rate_hz"),
    ({"cases": ["slow_ctc"], "output_dt": 1.5e-3}, "s0_study.output_dt"),
])
def test_s0_intervals_not_a_multiple_are_refused(tmp_path: Path, capsys, study: dict,
                                                 key: str) -> None:  # noqa: ANN001
    """An output interval or control period that is not a whole number of steps is a named
    error before the run (it was rounded: 1.1e4 N m torques, exit 0)."""
    d = load_scenario("s0").data
    d["s0_study"].update(study)
    (tmp_path / "s.toml").write_text(tomli_w.dumps(d))
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert key in err and str(tmp_path / "s.toml") in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


# -- threads and compile time ---------------------------------------------------------------------
def _blas_threads() -> list[int]:
    from threadpoolctl import threadpool_info

    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


def test_blas_single_threaded_inside_integrate_and_restored() -> None:
    from threadpoolctl import threadpool_limits

    seen: list[list[int]] = []
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        assert before and all(n == 2 for n in before)
        integrate(Decay(lambda: seen.append(_blas_threads())), np.ones(1),
                  IntegratorSettings(dt=0.1, duration=0.3), progress=False)
        assert _blas_threads() == before
    assert seen and all(n == [1] * len(before) for n in seen)


def test_blas_single_threaded_inside_a_cli_run(tmp_path: Path) -> None:
    """The run loop (model building included) runs with one BLAS thread; restored after."""
    from threadpoolctl import threadpool_limits

    import flexdyn.runners.arm as runner

    seen: list[list[int]] = []
    original = runner.build_arm_system

    def spy(scenario):  # noqa: ANN001, ANN202
        seen.append(_blas_threads())
        return original(scenario)

    with threadpool_limits(limits=2, user_api="blas"):
        runner.build_arm_system = spy
        try:
            assert main(["run", str(swing(tmp_path)), "--out", str(tmp_path / "o"),
                         "--no-progress"]) == 0
        finally:
            runner.build_arm_system = original
        assert all(n == 2 for n in _blas_threads())
    assert seen and all(n == 1 for n in seen[0])


def test_compile_time_measured_and_excluded_from_wall_time() -> None:
    """A kernel compiled inside the loop: its compilation is counted in compile_time_s (numba's
    numba:compile events), not in wall_time_s; a second run compiles nothing."""
    import numba

    @numba.njit(cache=False)
    def kernel(x):  # noqa: ANN001, ANN202 - a fresh dispatcher: compiles on first call
        return x * 0.5

    def hook() -> None:
        kernel(1.0)

    c0 = compile_seconds()
    t0 = time.perf_counter()
    first = integrate(Decay(hook), np.ones(1), IntegratorSettings(dt=0.1, duration=0.2),
                      progress=False)
    elapsed = time.perf_counter() - t0
    assert first.compile_time_s > 0.0
    assert compile_seconds() - c0 == pytest.approx(first.compile_time_s)
    assert first.wall_time_s + first.compile_time_s <= elapsed
    second = integrate(Decay(hook), np.ones(1), IntegratorSettings(dt=0.1, duration=0.2),
                       progress=False)
    assert second.compile_time_s == 0.0


# -- command line -------------------------------------------------------------------------------
def test_html_on_a_kind_without_scene_exits_2_before_the_run(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    rc = main(["run", "hub-spinup", "--out", str(tmp_path / "o"), "--html",
               str(tmp_path / "a.html")])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--html" in err and "hub-spinup" in err, err
    # refused up front: no run folder, partial or final, was ever created
    assert not (tmp_path / "o").exists() and not list(tmp_path.iterdir())


def test_view_on_a_corrupt_timeseries_is_a_named_error(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    run = tmp_path / "run"
    run.mkdir()
    (run / "scenario.toml").write_text(load_scenario("s0-passive").to_toml())
    (run / "timeseries.npz").write_bytes(b"PK\x03\x04 not really a zip archive")
    assert main(["view", str(run)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("flexdyn: CorruptOutputError:") and "timeseries.npz" in err
    assert len(err.splitlines()) == 1
    with pytest.raises(CorruptOutputError):
        load_saved_run(run)


@pytest.mark.parametrize("port", ["0", "65536", "99999", "-1", "http"])
def test_view_port_validated(tmp_path: Path, capsys, port: str) -> None:  # noqa: ANN001
    with pytest.raises(SystemExit) as exc:
        main(["view", str(tmp_path), "--port", port])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--port" in err and "1..65535" in err


def test_view_picks_the_main_case_of_a_study(tmp_path: Path) -> None:
    assert main_case({"main": 0}) == "main"
    assert main_case({"slow_ctc": 0, "coupled_ctc": 0, "coupled_composite": 0}) == \
        "coupled_composite"
    assert main_case({"slow_ctc": 0, "coupled_ctc": 0}) == "coupled_ctc"
    assert main_case({"a": 0, "b": 0}) is None
    run = tmp_path / "run"
    run.mkdir()
    (run / "scenario.toml").write_text(load_scenario("s0-passive").to_toml())
    t = np.linspace(0.0, 1.0, 3)
    cases = {c: SimulationResult(t=t, channels={"q": np.ones((3, 2)) * k}, units={"q": "rad"})
             for k, c in enumerate(("slow_ctc", "coupled_ctc"))}
    write_timeseries(run / "timeseries.npz", cases)
    _, result, name = load_saved_run(run)
    assert name == "coupled_ctc" and np.all(result["q"] == 1.0)


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


@pytest.mark.parametrize("command", ["list", "run", "view"])
def test_every_argument_has_help(command: str) -> None:
    sub = _subparsers(build_parser())[command]
    for action in sub._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        assert action.help, (command, action.dest)


def test_readme_table_lists_every_option() -> None:
    from helpers import REPO

    readme = (REPO / "README.md").read_text()
    table = readme[readme.index("## Command line"):readme.index("Shipped scenarios")]
    for command in ("list", "run", "view"):
        sub = _subparsers(build_parser())[command]
        for action in sub._actions:
            for opt in action.option_strings:
                if opt not in ("-h", "--help"):
                    assert f"{opt}" in table, (command, opt)


def test_unwritable_output_refused_before_the_run(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    """--out below a regular file: a named OutputError (exit 2) before anything is simulated
    (the spy on the model builder is never reached)."""
    import flexdyn.runners.arm as runner

    (tmp_path / "file").write_text("not a folder")
    calls = []
    original = runner.build_arm_system
    runner.build_arm_system = lambda scenario: calls.append(1) or original(scenario)
    try:
        rc = main(["run", str(swing(tmp_path)), "--out", str(tmp_path / "file" / "o")])
    finally:
        runner.build_arm_system = original
    assert rc == 2 and not calls
    err = capsys.readouterr().err.strip()
    assert err.startswith("flexdyn: OutputError: --out") and len(err.splitlines()) == 1
