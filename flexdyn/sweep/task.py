"""One sweep point run inside a Dask task (or in-process): resolved scenario text + overrides in,
one row (a dict of plain JSON values) out.

A task never receives model objects: it rebuilds the scenario from its resolved TOML text
(:func:`flexdyn.scenario.loader.loads_scenario`), applies the point's overrides
(:meth:`~flexdyn.scenario.loader.Scenario.with_overrides`) and runs it as ``flexdyn run`` does
(BLAS on one thread, samples streamed to chunk files), so its physics metrics are those of
``flexdyn run`` on the same resolved file, bit for bit.

Every outcome is a row, never an exception (a failed or diverged run is not retried by Dask):
``ok``; ``invalid`` (a named error before anything was integrated: the overrides or the scenario
were refused); ``diverged``; ``failed`` (a named error after the run started, or any other
exception, named in ``reason``); ``timeout`` (the wall-time budget, checked between integration
chunks: :class:`DeadlineStore`).
"""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
import time
from pathlib import Path
from typing import Any

from flexdyn.errors import FlexdynError, RunTimeoutError, SimulationDivergedError
from flexdyn.sim.result import ChunkStore

__all__ = ["DeadlineStore", "run_point", "collect_metrics", "FLUSH_S"]

#: wall-time interval [s] at which a task's recorder hands rows over (and the deadline is
#: checked)
FLUSH_S = 0.25


class DeadlineStore(ChunkStore):
    """A :class:`~flexdyn.sim.result.ChunkStore` that raises
    :class:`~flexdyn.errors.RunTimeoutError` when a chunk arrives after ``deadline``
    (``time.monotonic()`` seconds): the timeout is checked between integration chunks, at most
    ``flush_s`` of wall time apart while the integrator is recording."""

    def __init__(self, root: Path, case: str, flush_s: float, keep: bool, deadline: float,
                 timeout_s: float) -> None:
        super().__init__(root, case, flush_s=flush_s, keep=keep)
        self.deadline = deadline
        self.timeout_s = timeout_s
        self.expired = False

    def write(self, arrays: dict[str, Any]) -> None:
        super().write(arrays)
        now = time.monotonic()
        if now > self.deadline and not self.expired:
            self.expired = True  # raised once: the recorder's final flush then just writes
            t = float(arrays["t"][-1]) if len(arrays["t"]) else 0.0
            elapsed = self.timeout_s + now - self.deadline
            raise RunTimeoutError(f"case {self.case}: expected a run within --timeout "
                                  f"{self.timeout_s:g} s, got {elapsed:.3g} s of wall time at "
                                  f"t = {t:.6g} s", timeout_s=self.timeout_s,
                                  elapsed_s=elapsed, t_s=t)


def collect_metrics(results: dict[str, Any], wanted: tuple[str, ...] | list[str]
                    ) -> dict[str, Any]:
    """The requested metrics (``CASE.METRIC``, or ``METRIC`` of the only case) from the case
    records of metrics.json (:func:`flexdyn.sim.result.case_record`: physics null when a case
    is not ok; a metric a case does not have is null). Empty ``wanted``: every metric of every
    case as ``CASE.METRIC``."""
    from flexdyn.sim.result import case_record

    records = {case: case_record(r) for case, r in results.items()}
    skip = ("status", "reason")
    if not wanted:
        return {f"{case}.{k}": v for case, rec in records.items() for k, v in rec.items()
                if k not in skip}
    out: dict[str, Any] = {}
    for name in wanted:
        if "." in name:
            case, metric = name.split(".", 1)
        else:
            case, metric = (next(iter(records)) if len(records) == 1 else "main"), name
        out[name] = records.get(case, {}).get(metric)
    return out


def _timed_out(exc: BaseException) -> RunTimeoutError | None:
    """The :class:`~flexdyn.errors.RunTimeoutError` behind ``exc`` (an integrator reports an
    error raised after samples were recorded as a ``failed`` SimulationDivergedError whose
    cause is that error), or None."""
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, RunTimeoutError):
            return seen
        seen = seen.__cause__ or seen.__context__
    return None


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def run_point(task: dict[str, Any]) -> dict[str, Any]:
    """Run one sweep point and return its row.

    Parameters
    ----------
    task : dict
        ``point_id``, ``params`` (column -> value), ``seed``, ``overrides`` (key path ->
        value), ``scenario_text`` (the resolved base scenario as TOML), ``scenario_file``
        (its label in messages), ``metrics`` (names to collect), ``timeout_s`` (wall-time
        budget [s] or None), ``keep_dir`` (a folder to write the run's outputs into, or None).

    Returns
    -------
    dict
        ``point_id``, the params, ``seed``, the metrics, ``status``, ``reason``,
        ``error`` (the named error's class, "" when ok), ``wall_time_s`` (without numba
        compilation), ``compile_time_s``, ``worker``, ``pid``, ``started_at`` /
        ``finished_at`` (Unix time [s]).
    """
    from flexdyn.scenario.loader import loads_scenario
    from flexdyn.scenario.runner import run_scenario, write_outputs
    from flexdyn.sim.integrators import compile_seconds, single_threaded_blas, streaming

    started = time.time()
    t0 = time.perf_counter()
    c0 = compile_seconds()
    row: dict[str, Any] = {"point_id": task["point_id"], **task["params"], "seed": task["seed"]}
    status, reason, error = "ok", "", ""
    results: dict[str, Any] = {}
    scenario = None
    tmp = Path(tempfile.mkdtemp(prefix=f"flexdyn-point-{task['point_id']}-"))
    timeout = task.get("timeout_s")
    deadline = time.monotonic() + (timeout if timeout is not None else float("inf"))

    def factory(case: str, keep: bool) -> DeadlineStore:
        return DeadlineStore(tmp / "chunks", case, FLUSH_S, keep, deadline,
                             timeout if timeout is not None else float("inf"))

    started_run = False
    try:
        scenario = loads_scenario(task["scenario_text"], task["scenario_file"]).with_overrides(
            task["overrides"])
        started_run = True
        with single_threaded_blas(), streaming(factory):
            results = run_scenario(scenario, progress=False)
        bad = [r for r in results.values() if r.status != "ok"]
        if bad:
            status, reason = bad[0].status, bad[0].message
            error = "SimulationDivergedError" if status == "diverged" else ""
    except SimulationDivergedError as exc:
        partial = dict(getattr(exc, "results", None) or {})
        if getattr(exc, "result", None) is not None and not partial:
            partial = {"main": exc.result}
        results = partial
        late = _timed_out(exc)
        if late is not None:
            status, reason, error = "timeout", str(late), type(late).__name__
        else:
            status, reason = getattr(exc, "status", "diverged"), str(exc)
            error = type(exc).__name__
    except RunTimeoutError as exc:
        status, reason, error = "timeout", str(exc), type(exc).__name__
    except FlexdynError as exc:
        status = "failed" if started_run and any((tmp / "chunks").glob("*")) else "invalid"
        reason, error = f"{type(exc).__name__}: {exc}", type(exc).__name__
    except Exception as exc:  # noqa: BLE001 - any failure of a run is a row, never a retry
        status, reason, error = "failed", f"{type(exc).__name__}: {exc}", type(exc).__name__
    compile_s = compile_seconds() - c0
    try:
        if results:
            for r in results.values():
                if status != "ok" and r.status == "ok":
                    r.status, r.message = status, reason
            row.update(collect_metrics(results, task["metrics"]))
            if task.get("keep_dir") and scenario is not None:
                write_outputs(Path(task["keep_dir"]), scenario, results, plots=False)
        else:
            row.update({m: None for m in task["metrics"]})
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    row.update({"status": status, "reason": reason, "error": error,
                "wall_time_s": time.perf_counter() - t0 - compile_s,
                "compile_time_s": compile_s, "worker": _worker_name(), "pid": os.getpid(),
                "started_at": started, "finished_at": time.time()})
    return row
