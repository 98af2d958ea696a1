"""Running scenarios: build the systems a resolved scenario describes, integrate them, compute
metrics, and write the outputs of ``flexdyn run`` (metrics.json, timeseries.npz, plots,
scenario.toml).

Runners are registered per ``scenario.kind`` (:func:`register_runner`) by the modules that
:mod:`flexdyn.scenario.kinds` lists (the general kinds in :mod:`flexdyn.runners`, the studies in
:mod:`flexdyn.studies`); this module imports none of them.
A runner returns ``{case: SimulationResult}``
(each with its status: ``ok``, ``diverged``, ``failed``). :class:`RunFolder` is where
``flexdyn run`` writes: a partial folder streamed during the run and renamed over the output
folder at the end.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from flexdyn.errors import (
    FlexdynError,
    OutputError,
    ScenarioError,
    SimulationDivergedError,
    UsageError,
)
from flexdyn.rigid.arm import ArmModel
from flexdyn.rigid.robots import load_arm
from flexdyn.scenario.format import SIMULATION
from flexdyn.scenario.kinds import load_kinds
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.schema import Field
from flexdyn.sim.integrators import (
    DEFAULT_MAX_SAMPLES,
    DEFAULT_MAX_STEPS,
    IntegratorSettings,
    case_label,
)
from flexdyn.sim.result import (
    ChunkStore,
    SimulationResult,
    read_results,
    write_metrics,
    write_timeseries,
)
from flexdyn.sim.run import PLOT_SAMPLES, simulate_system  # noqa: F401  (re-exported)

Runner = Callable[[Scenario, bool | None], dict[str, SimulationResult]]
RUNNERS: dict[str, Runner] = {}
PLOTTERS: dict[str, Callable] = {}
CASE_NAMES: dict[str, tuple[tuple[str, ...], str]] = {}


# Re-exports of the arm kind's runner names for existing callers of this module, resolved on
# first access (importing them eagerly would make the file-format layer import a runner).
_MOVED = {"build_arm_system": "flexdyn.runners.arm", "run_arm": "flexdyn.runners.arm"}


def __getattr__(name: str) -> Any:
    """``build_arm_system`` and ``run_arm`` from :mod:`flexdyn.runners.arm`, on first access."""
    if name in _MOVED:
        from importlib import import_module

        return getattr(import_module(_MOVED[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def register_runner(kind: str, runner: Runner, plotter: Callable | None = None,
                    cases: tuple[tuple[str, ...], str] | None = None) -> None:
    """Register the runner of ``scenario.kind``.

    Parameters
    ----------
    kind : str
        The ``scenario.kind`` it runs.
    runner : callable
        ``runner(scenario, progress) -> {case: SimulationResult}``.
    plotter : callable, optional
        Extra plots of its results, ``plotter(out_dir, scenario, results)``, written beside
        the generic ones.
    cases : (tuple of str, str), optional
        The kind's case names (``GROUP/VARIANT`` where it groups them) and the key path of the
        list of cases it runs (e.g. ``"s4.cases"``): ``flexdyn run --case/--group`` select
        through it (:func:`select_cases`).
    """
    RUNNERS[kind] = runner
    if plotter is not None:
        PLOTTERS[kind] = plotter
    if cases is not None:
        CASE_NAMES[kind] = cases


def select_cases(scenario: Scenario, cases: list[str], groups: list[str]) -> Scenario:
    """The scenario restricted to the named cases and to every case of the named groups
    (``GROUP/...``), through the kind's case key (:func:`register_runner`).

    Raises
    ------
    UsageError
        The kind has no named cases, or a name is not one of its cases or groups (the message
        lists them).
    """
    load_kinds()
    kind = scenario.data["scenario"]["kind"]
    opt = "--case" if cases else "--group"
    if kind not in CASE_NAMES:
        raise UsageError(f"{opt}: expected a scenario kind with named cases "
                         f"({', '.join(sorted(CASE_NAMES))}), got {scenario.name!r} of kind "
                         f"{kind!r}", name=opt, expected=tuple(sorted(CASE_NAMES)), got=kind)
    names, key = CASE_NAMES[kind]
    known_groups = sorted({n.split("/")[0] for n in names if "/" in n})
    for c in cases:
        if c not in names:
            raise UsageError(f"--case {c}: expected one of {', '.join(names)}", name="--case",
                             expected=names, got=c)
    for g in groups:
        if g not in known_groups:
            raise UsageError(f"--group {g}: expected one of {', '.join(known_groups)}",
                             name="--group", expected=tuple(known_groups), got=g)
    chosen = [n for n in names if n in cases or n.split("/")[0] in groups]
    return scenario.with_overrides({key: chosen})


def rewrap_error(exc: FlexdynError, scenario: Scenario, key: str) -> ScenarioError:
    """A library error raised while building a scenario, as a :class:`ScenarioError` that
    names the scenario file and key.

    Parameters
    ----------
    exc : FlexdynError
        The error raised by the library call (its ``expected`` / ``got`` are carried over).
    scenario : Scenario
        The scenario being run (its ``path`` is named in the message).
    key : str
        The dotted key whose value caused the error, e.g. ``"robots[0].q0"``.

    Returns
    -------
    ScenarioError
        ``"<file>: <key>: <message>"``; raise it ``from exc``.
    """
    return ScenarioError(f"{scenario.path}: {key}: {exc}", file=str(scenario.path), key=key,
                         expected=getattr(exc, "expected", None), got=getattr(exc, "got", None))


def load_robot(scenario: Scenario, i: int) -> ArmModel:
    """The ArmModel of ``[[robots]]`` entry ``i`` (base pose and world gravity applied); errors
    name ``robots[i].urdf`` (or ``.ee_frame``) and the file."""
    d = scenario.data
    r = d["robots"][i]
    base = pin.SE3(pin.rpy.rpyToMatrix(np.array(r["base"]["rpy"])), np.array(r["base"]["xyz"]))
    try:
        return load_arm(r["urdf"], base=base, name=r["name"], ee_frame=r.get("ee_frame"),
                        gravity=tuple(d["world"]["gravity"]),
                        locked_joints=r.get("locked_joints"))
    except FlexdynError as exc:
        field = "ee_frame" if "frame" in type(exc).__name__.lower() else "urdf"
        raise rewrap_error(exc, scenario, f"robots[{i}].{field}") from exc


def _whole_at_least_one(v: Any) -> str | None:
    return None if v >= 1 and float(v) == int(v) else "a whole number >= 1"


# the run bounds of [simulation] (IntegratorSettings checks them before the run); absent keys
# take the defaults of flexdyn.sim.integrators
SIMULATION.setdefault("max_steps", Field("float", check=_whole_at_least_one,
                                         doc=f"at most this many steps (default "
                                             f"{DEFAULT_MAX_STEPS:g})"))
SIMULATION.setdefault("max_samples", Field("float", check=_whole_at_least_one,
                                           doc=f"at most this many recorded samples (default "
                                               f"{DEFAULT_MAX_SAMPLES:g})"))


def settings_from(sim: dict[str, Any], scenario: Scenario | None = None,
                  table: str = "simulation") -> IntegratorSettings:
    """The :class:`IntegratorSettings` of a ``[simulation]`` table (``max_steps`` and
    ``max_samples`` included). With ``scenario``, a refused setting is a ScenarioError naming
    the file and ``table.key``."""
    try:
        return IntegratorSettings(method=sim["integrator"], dt=sim["dt"],
                                  duration=sim["duration"], output_dt=sim.get("output_dt"),
                                  rtol=sim["rtol"], atol=sim["atol"],
                                  max_steps=int(sim.get("max_steps", DEFAULT_MAX_STEPS)),
                                  max_samples=int(sim.get("max_samples", DEFAULT_MAX_SAMPLES)))
    except FlexdynError as exc:
        if scenario is None:
            raise
        raise rewrap_error(exc, scenario, f"{table}.{getattr(exc, 'name', '')}") from exc


def check_control_period(scenario: Scenario, table: str, control_dt: float,
                         settings: IntegratorSettings) -> None:
    """A sampled controller's period ``[table] control_dt`` must be a whole number (>= 1) of fixed
    integrator steps (zero-order hold latched at step starts): ScenarioError naming the key
    otherwise (also for the adaptive method, which has no fixed step)."""
    ratio = control_dt / settings.dt
    if settings.method == "adaptive" or abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(f"{scenario.path}: {table}.control_dt: expected a multiple of a fixed "
                            f"simulation.dt = {settings.dt:g} s, got {control_dt:g} s",
                            file=str(scenario.path), key=f"{table}.control_dt",
                            expected=f"k * {settings.dt:g}", got=control_dt)


def run_cases(cases: list[str], run_one: Callable[[str], SimulationResult]
              ) -> dict[str, SimulationResult]:
    """``{case: run_one(case)}`` in order, each case's trajectories labelled with its name (its
    stream folder under a partial run); when a case diverges the error carries every case so
    far as ``results`` (the finished ones whole, the diverged one partial), so nothing computed
    is lost or mislabelled."""
    out: dict[str, SimulationResult] = {}
    for case in cases:
        with case_label(case):
            try:
                out[case] = run_one(case)
            except SimulationDivergedError as exc:
                if getattr(exc, "result", None) is not None:
                    out[case] = exc.result
                exc.results = dict(out)
                raise
    return out


def run_scenario(scenario: Scenario, progress: bool | None = None) -> dict[str, SimulationResult]:
    """Run every case of a scenario. On divergence raises SimulationDivergedError whose
    ``results`` field holds all cases computed so far (the failing one partial)."""
    load_kinds()
    kind = scenario.data["scenario"]["kind"]
    readers = {"piezo": ("smart-beam", "flexarm"), "layers": ("smart-beam",)}
    for table, kinds in readers.items():  # read by these kinds only: never ignored
        if scenario.data.get(table) and kind not in kinds:
            raise ScenarioError(f"{scenario.path}: {table}: expected none for kind {kind!r} "
                                f"(modelled by kind {' or '.join(repr(k) for k in kinds)}), "
                                f"got {len(scenario.data[table])}", file=str(scenario.path),
                                key=table, expected=0, got=len(scenario.data[table]))
    return RUNNERS[kind](scenario, progress)


def write_outputs(out_dir: Path, scenario: Scenario, results: dict[str, SimulationResult],
                  status: str | None = None, run: dict[str, Any] | None = None,
                  plots: bool = True) -> None:
    """metrics.json (``status``, ``run`` table, cases), timeseries.npz, scenario.toml and (if
    enabled in the scenario and by ``plots``) PNG plots in ``out_dir``."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out {out_dir}: expected a writable directory, got {exc}",
                          path=str(out_dir), expected="a directory", got=str(exc)) from exc
    write_metrics(out_dir / "metrics.json", scenario.name, results, status=status, run=run)
    write_timeseries(out_dir / "timeseries.npz", results)
    (out_dir / "scenario.toml").write_text(scenario.to_toml())
    if plots and scenario.data.get("outputs", {}).get("plots", True):
        from flexdyn.scenario.plots import plot_results

        # the results are written by now: a plot that fails is reported, it loses nothing
        try:
            plot_results(out_dir, scenario, results)
            extra = PLOTTERS.get(scenario.data["scenario"]["kind"])
            if extra is not None:
                extra(out_dir, scenario, results)
        except Exception as exc:  # noqa: BLE001 - any plotting failure, named on stderr
            sys.stderr.write(f"flexdyn: warning: plots of {scenario.name} not all written: "
                             f"{type(exc).__name__}: {exc}\n")


class RunFolder:
    """Where ``flexdyn run`` writes without losing anything.

    :meth:`open` creates ``DIR.partial-<pid>/`` beside ``DIR`` (which checks, before any
    simulation, that the location is writable) with ``scenario.toml`` and a metrics.json of
    status ``running``; the run streams each case to ``chunks/CASE/`` (:meth:`store`, flushed
    at least every ``flush_s`` s of wall time); :meth:`finish` writes the final outputs there,
    drops the chunks and renames the folder over ``DIR`` (an earlier ``DIR`` is moved aside
    and deleted only then, so it stays whole until the new run is complete, and none of its
    files survive). A run killed outright leaves the partial folder, readable by numpy and
    ``flexdyn view``.
    """

    def __init__(self, out_dir: Path, flush_s: float = 2.0) -> None:
        self.final = Path(out_dir)
        self.partial = self.final.with_name(f"{self.final.name}.partial-{os.getpid()}")
        self.flush_s = flush_s

    def _free_partial(self) -> Path:
        """``DIR.partial-<pid>``, or ``DIR.partial-<pid>-<k>`` when a killed run with the same
        process id left its folder there (never deleted: it is that run's result)."""
        base, k = self.partial, 1
        while self.partial.exists():
            self.partial = base.with_name(f"{base.name}-{k}")
            k += 1
        return self.partial

    def open(self, scenario: Scenario) -> RunFolder:
        if self.final.exists() and not self.final.is_dir():
            raise OutputError(f"--out {self.final}: expected a directory, got a file",
                              path=str(self.final), expected="a directory", got="a file")
        try:
            self.final.parent.mkdir(parents=True, exist_ok=True)
            self._free_partial()
            (self.partial / "chunks").mkdir(parents=True)
            (self.partial / "scenario.toml").write_text(scenario.to_toml())
            write_metrics(self.partial / "metrics.json", scenario.name, {}, status="running")
        except OSError as exc:
            raise OutputError(f"--out {self.final}: expected a writable location, got {exc}",
                              path=str(self.final), expected="a writable directory",
                              got=str(exc)) from exc
        return self

    def store(self, case: str, keep: bool) -> ChunkStore:
        return ChunkStore(self.partial / "chunks", case, flush_s=self.flush_s, keep=keep)

    def streamed(self) -> dict[str, SimulationResult]:
        """The cases streamed so far, left on disk (``stream`` set: copied into
        timeseries.npz block by block)."""
        return read_results(self.partial, lazy=True)

    def finish(self, scenario: Scenario, results: dict[str, SimulationResult], status: str,
               run: dict[str, Any], plots: bool = True) -> Path:
        write_outputs(self.partial, scenario, results, status=status, run=run, plots=plots)
        shutil.rmtree(self.partial / "chunks", ignore_errors=True)
        old = None
        try:
            if self.final.exists():
                # a fresh empty folder to rename the earlier DIR onto (POSIX rename replaces
                # an empty directory): a unique name, so no other run's leftovers collide
                old = Path(tempfile.mkdtemp(prefix=f"{self.final.name}.old-",
                                            dir=self.final.parent))
                os.replace(self.final, old)
            os.replace(self.partial, self.final)
        except OSError as exc:
            if old is not None and not self.final.exists():
                os.replace(old, self.final)  # the earlier DIR back where it was
                old = None
            raise OutputError(f"--out {self.final}: could not move the finished run there "
                              f"({exc}); it is in {self.partial}", path=str(self.final),
                              expected="a replaceable directory", got=str(exc)) from exc
        finally:
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        return self.final

    def discard(self) -> None:
        shutil.rmtree(self.partial, ignore_errors=True)
