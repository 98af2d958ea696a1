"""Running a sweep on Dask (``dask.distributed``): one task per point, rows as they finish.

Default engine: a ``LocalCluster`` of worker processes with one thread each (as many as the
machine has cores), scheduler and dashboard listening on 127.0.0.1; ``scheduler="tcp://..."``
connects to an existing cluster instead, and ``client=`` uses a client the caller already has
(a notebook's). Tasks carry the resolved scenario text, the overrides and the point id
(:func:`flexdyn.sweep.task.run_point`), never model objects.

Nothing finished is lost: each row is appended and fsynced to ``rows.jsonl`` as it arrives
(:class:`flexdyn.sweep.rows.RowStore`); ``results.parquet`` is rebuilt at the end, on Ctrl-C and
on resume. A run that fails or diverges is a row (the task returns it; Dask never sees an
error, so nothing is retried); a task whose worker dies (killed for memory by its nanny, or by
anyone) is rescheduled once (``distributed.scheduler.allowed-failures = 1`` on a cluster
started here) and then becomes a ``lost`` row. ``resume`` runs exactly the points without a row.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import logging
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flexdyn.errors import MissingExtraError, UsageError
from flexdyn.extras import require
from flexdyn.sweep.rows import MANIFEST, RowStore
from flexdyn.sweep.spec import SweepSpec, load_sweep
from flexdyn.sweep.task import run_point

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["SweepRun", "run_sweep", "sweep", "tasks_of", "engine", "DEFAULT_TIMEOUT_S",
           "WARM_TIMEOUT_S", "to_dataset"]

DEFAULT_TIMEOUT_S = 600.0
#: wall-time budget [s] of the client's warm-up run of the first point: numba compiles (or
#: loads from its cache) the kernels on the first integration step, before the first chunk
#: is handed over and the budget checked, so a warm-up cut short by it has still filled the
#: cache the workers then load from; the budget only bounds the physics run after that
WARM_TIMEOUT_S = 2.0
#: how long a LocalCluster started here waits for a killed worker's replacement to register
#: (Dask's ``distributed.deploy.lost-worker-timeout``) before it gives that worker slot up
LOST_WORKER_TIMEOUT = "300s"
#: statuses of a row that are not failures of the physics
NOT_OK = ("invalid", "diverged", "failed", "timeout", "lost")


@dataclass
class SweepRun:
    """What :func:`run_sweep` returns: the table, where it is, how it went.

    Attributes
    ----------
    frame : pandas.DataFrame
        Every row of the output folder (this call's and earlier sessions'), in sweep order.
    out : pathlib.Path
        The output folder (rows.jsonl, results.parquet, manifest).
    spec : SweepSpec
        The sweep that ran.
    ran : list of str
        Point ids this call ran (its rows; resumed points not included).
    interrupted : bool
        True when the run was stopped by KeyboardInterrupt (the rows so far are kept).
    dashboard : str or None
        Address of the Dask dashboard; None when disabled or nothing was submitted.
    scheduler : str or None
        Address of the Dask scheduler used; None when nothing was submitted.
    warm_s : float
        Wall time [s] of the client's warm-up run of the first point (0: none).
    """

    frame: pd.DataFrame
    out: Path
    spec: SweepSpec
    ran: list[str] = field(default_factory=list)
    interrupted: bool = False
    dashboard: str | None = None
    scheduler: str | None = None
    warm_s: float = 0.0

    @property
    def all_ok(self) -> bool:
        """True when the run was not interrupted and every point of the sweep has a row with
        status ``"ok"``."""
        return (not self.interrupted and len(self.frame) == len(self.spec.points)
                and bool((self.frame["status"] == "ok").all()))


def tasks_of(spec: SweepSpec, points: list[Any], timeout_s: float | None,
             keep_outputs: Path | None = None) -> list[dict[str, Any]]:
    """The task payloads of ``points``: plain dicts (the resolved base scenario as TOML text,
    the overrides, the point id), nothing that holds a model."""
    base = spec.load_base()
    text = base.to_toml()
    return [{"point_id": p.point_id, "params": dict(p.params), "seed": p.seed,
             "overrides": dict(p.overrides), "scenario_text": text,
             "scenario_file": str(base.path), "metrics": list(spec.metrics),
             "timeout_s": timeout_s,
             "keep_dir": None if keep_outputs is None else str(keep_outputs / p.point_id)}
            for p in points]


def _session(out: Path) -> int:
    """1 for a new sweep, then one more for each resume (recorded in the manifest)."""
    manifest = out / MANIFEST
    doc = json.loads(manifest.read_text())
    doc["sessions"] = int(doc.get("sessions", 0)) + 1
    manifest.write_text(json.dumps(doc, indent=2) + "\n")
    return doc["sessions"]


@contextlib.contextmanager
def engine(client: Any, scheduler: str | None, workers: int | None,
            memory_limit: str | int | None, dashboard: bool) -> Iterator[Any]:
    """The Dask client to submit to (a context manager).

    Parameters
    ----------
    client : distributed.Client or None
        Used as it is (not closed on exit).
    scheduler : str or None
        Address of an existing scheduler to connect to (``tcp://host:port``).
    workers : int or None
        Worker processes of a new LocalCluster (default: one per core), one thread each,
        scheduler, workers and dashboard on 127.0.0.1 (closed on exit).
    memory_limit : str, int or None
        Memory limit of each new worker (Dask's syntax; default ``"auto"``).
    dashboard : bool
        Serve the Dask dashboard of a new cluster (on 127.0.0.1, a free port; needs bokeh).

    Yields
    ------
    distributed.Client
    """
    import dask
    from distributed import Client, LocalCluster

    if client is not None:
        yield client
        return
    if scheduler is not None:
        with Client(scheduler) as c:
            yield c
        return
    n = workers if workers is not None else (os.cpu_count() or 1)
    has_bokeh = importlib.util.find_spec("bokeh") is not None
    # lost-worker-timeout: how long the cluster waits for a dead worker's nanny to bring a new
    # worker process up under the same name before it closes that nanny for good (Dask's
    # default, 15 s, is shorter than a worker's start-up with numba and Pinocchio on a busy
    # machine: each killed worker then shrank the cluster for the rest of the sweep)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.worker.daemon": False,
                          "distributed.deploy.lost-worker-timeout": LOST_WORKER_TIMEOUT}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", scheduler_port=0,
                               dashboard_address="127.0.0.1:0" if dashboard and has_bokeh
                               else None,
                               memory_limit=memory_limit if memory_limit is not None else "auto",
                               silence_logs=logging.ERROR)
        try:
            with Client(cluster) as c:
                yield c
        finally:
            cluster.close()


def _lost_row(task: dict[str, Any], exc: BaseException) -> dict[str, Any]:
    row = {"point_id": task["point_id"], **task["params"], "seed": task["seed"]}
    row.update({m: None for m in task["metrics"]})
    row.update({"status": "lost", "reason": f"{type(exc).__name__}: {exc} (its worker died "
                "twice: killed for memory or by a signal; rescheduled once)",
                "error": type(exc).__name__, "wall_time_s": None, "compile_time_s": None,
                "worker": "", "pid": None, "started_at": None, "finished_at": time.time()})
    return row


def _progress_bar(total: int, enabled: bool | None) -> Any:
    from tqdm import tqdm

    disable = (not sys.stderr.isatty()) if enabled is None else (not enabled)
    return tqdm(total=total, unit="pt", disable=disable, dynamic_ncols=True,
                bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}]{postfix}")


def run_sweep(sweep_file: str | Path | SweepSpec, out: str | Path | None = None, *,
              client: Any = None, scheduler: str | None = None, workers: int | None = None,
              resume: bool = False, keep_outputs: bool = False,
              timeout_s: float | None = DEFAULT_TIMEOUT_S, memory_limit: str | int | None = None,
              progress: bool | None = None, warm: bool = True, dashboard: bool = True,
              announce: Any = None) -> SweepRun:
    """Run (or resume) a sweep and return its rows.

    Parameters
    ----------
    sweep_file : str, pathlib.Path or SweepSpec
        A sweep file, a shipped sweep's name, or a loaded spec.
    out : str or pathlib.Path, optional
        Output folder (default ``./flexdyn-out/sweeps/NAME``): rows.jsonl, results.parquet,
        sweep.json, sweep.toml, ``points/POINT_ID/`` with ``keep_outputs``.
    client : distributed.Client, optional
        Use this client (an existing cluster); ``scheduler`` and ``workers`` must be None.
    scheduler : str, optional
        Address of an existing scheduler (``tcp://host:port``).
    workers : int, optional
        Worker processes of the LocalCluster (default: one per core).
    resume : bool
        Continue the sweep in ``out``: run exactly the points without a row; refused (a
        :class:`~flexdyn.errors.SweepFileError`) if the sweep file changed.
    keep_outputs : bool
        Also write every point's metrics.json, timeseries.npz and scenario.toml.
    timeout_s : float or None
        Wall-time budget of one point [s], checked between integration chunks (a ``timeout``
        row); None: none.
    memory_limit : str or int, optional
        Memory limit of each LocalCluster worker (Dask's syntax, e.g. ``"2GB"``); a worker
        above it is restarted by its nanny and its task rescheduled once, then ``lost``.
    progress : bool or None
        Progress bar on stderr (None: when stderr is a terminal).
    warm : bool
        Run the first point once in this process first (at most :data:`WARM_TIMEOUT_S`), so
        that numba's cache holds the kernels before the workers load them.
    dashboard : bool
        Start the Dask dashboard (needs bokeh; without it the dashboard is disabled).
    announce : callable, optional
        ``announce(text)`` for the addresses (scheduler, dashboard) once known.

    Returns
    -------
    SweepRun
        ``frame`` (every row of the folder, in sweep order), ``ran`` (the point ids this call
        ran), ``interrupted``, ``dashboard`` and ``scheduler`` addresses.

    Raises
    ------
    MissingExtraError
        The ``sweep`` extra (dask, distributed, pandas, pyarrow) is not installed.
    SweepFileError, UsageError, OutputError
        Bad sweep file, conflicting options, unusable output folder.
    """
    require("sweep", "flexdyn sweep")
    if client is not None and (scheduler is not None or workers is not None):
        raise UsageError("client: expected no scheduler and no workers with an existing client,"
                         f" got scheduler={scheduler!r}, workers={workers!r}", name="client",
                         expected=None, got=(scheduler, workers))
    if scheduler is not None and workers is not None:
        raise UsageError(f"--workers: expected none with --scheduler (an existing cluster has "
                         f"its workers), got --workers {workers}", name="--workers",
                         expected=None, got=workers)
    if scheduler is not None and memory_limit is not None:
        raise UsageError(f"--memory-limit: expected none with --scheduler (an existing "
                         f"cluster's workers have theirs), got {memory_limit}",
                         name="--memory-limit", expected=None, got=memory_limit)
    if workers is not None and workers < 1:
        raise UsageError(f"--workers: expected an integer >= 1, got {workers}", name="--workers",
                         expected=">= 1", got=workers)
    if timeout_s is not None and not timeout_s > 0:
        raise UsageError(f"--timeout: expected a positive number of seconds, got {timeout_s}",
                         name="--timeout", expected="> 0", got=timeout_s)
    spec = sweep_file if isinstance(sweep_file, SweepSpec) else load_sweep(sweep_file)
    folder = Path(out) if out is not None else Path("flexdyn-out") / "sweeps" / spec.name
    store = RowStore(folder).open(spec, resume)
    run = SweepRun(frame=None, out=folder, spec=spec)  # type: ignore[arg-type]
    try:
        session = _session(folder)
        done = store.done_ids()
        todo = [p for p in spec.points if p.point_id not in done]
        keep = folder / "points" if keep_outputs else None
        tasks = tasks_of(spec, todo, timeout_s, keep)
        if warm and tasks:
            t0 = time.perf_counter()
            run_point({**tasks[0], "timeout_s": WARM_TIMEOUT_S, "keep_dir": None})
            run.warm_s = time.perf_counter() - t0
        if tasks:
            _submit_all(run, store, tasks, session, client, scheduler, workers, memory_limit,
                        progress, dashboard, announce)
    except KeyboardInterrupt:
        run.interrupted = True
    finally:
        store.close()
        run.frame = store.rebuild()
    return run


def _submit_all(run: SweepRun, store: RowStore, tasks: list[dict[str, Any]], session: int,
                client: Any, scheduler: str | None, workers: int | None,
                memory_limit: str | int | None, progress: bool | None, dashboard: bool,
                announce: Any) -> None:
    from distributed import as_completed

    by_key = {}
    with engine(client, scheduler, workers, memory_limit, dashboard) as c:
        run.scheduler = c.scheduler.address
        run.dashboard = c.dashboard_link if _has_dashboard(c) else None
        if announce is not None:
            announce(f"scheduler {run.scheduler}; dashboard "
                     + (run.dashboard or "disabled (bokeh is not installed)"))
        n_workers = max(1, len(c.scheduler_info().get("workers", {})))
        futures = {}
        for task in tasks:
            f = c.submit(run_point, task, key=f"flexdyn-point-{task['point_id']}-s{session}",
                         pure=False)
            by_key[f.key] = task
            futures[f.key] = f
        total = len(futures)
        bar = _progress_bar(total, progress)
        failed = 0
        try:
            for f in as_completed(list(futures.values())):
                task = by_key[f.key]
                try:
                    row = f.result()
                except Exception as exc:  # noqa: BLE001 - KilledWorker and the like
                    row = _lost_row(task, exc)
                # the row is on its way to disk: the cluster need not keep (or recompute) it
                futures.pop(f.key).release()
                row["session"] = session
                store.append(row)
                run.ran.append(task["point_id"])
                failed += row["status"] != "ok"
                left = total - len(run.ran)
                bar.set_postfix_str(f"done {len(run.ran) - failed}, failed {failed}, "
                                    f"running {min(n_workers, left)}", refresh=False)
                bar.update(1)
        except KeyboardInterrupt:
            for f in futures.values():
                if not f.done():
                    f.cancel()
            raise
        finally:
            bar.close()


def _has_dashboard(c: Any) -> bool:
    try:
        return bool(c.scheduler_info().get("services", {}).get("dashboard"))
    except Exception:  # noqa: BLE001 - an old scheduler without services
        return False


def to_dataset(frame: pd.DataFrame, spec: SweepSpec) -> Any:
    """The rows of a grid sweep as an xarray Dataset over the parameter columns (and ``seed``
    with repetitions). Needs xarray (not part of the ``sweep`` extra).

    Parameters
    ----------
    frame : pandas.DataFrame
        Rows of the sweep (:attr:`SweepRun.frame`), one per point.
    spec : SweepSpec
        The grid sweep the rows belong to (its columns become the dimensions).

    Returns
    -------
    xarray.Dataset
        One variable per remaining column (status, metrics, ...), indexed by the parameter
        columns (and ``seed``).

    Raises
    ------
    UsageError
        ``spec`` is not a grid sweep.
    MissingExtraError
        xarray is not installed.
    """
    if spec.space != "grid":
        raise UsageError(f"to_dataset: expected a grid sweep, got space.kind {spec.space!r}",
                         name="space.kind", expected="grid", got=spec.space)
    if importlib.util.find_spec("xarray") is None:
        raise MissingExtraError("an xarray Dataset of a grid sweep needs xarray (module "
                                "'xarray' is not installed): pip install xarray",
                                extra="xarray", module="xarray")
    index = list(spec.columns) + (["seed"] if spec.repetitions > 1 else [])
    table = frame.drop(columns=[c for c in ("point_id",) if c in frame])
    return table.set_index(index).to_xarray()


def sweep(sweep_file: str | Path | SweepSpec, out: str | Path | None = None, *,
          client: Any = None, dataset: bool = False, **options: Any) -> Any:
    """Run a sweep from Python and return its table.

    Parameters
    ----------
    sweep_file, out :
        As :func:`run_sweep`.
    client : distributed.Client, optional
        An existing client (a notebook's); otherwise a LocalCluster is started and closed.
    dataset : bool
        Return an xarray Dataset over the grid's parameters (:func:`to_dataset`).
    **options :
        The other keywords of :func:`run_sweep` (``workers``, ``resume``, ``timeout_s``, ...).

    Returns
    -------
    pandas.DataFrame or xarray.Dataset
        One row per point: the parameter columns, the metrics, ``status``, ``reason``,
        ``error``, ``wall_time_s``, ``compile_time_s``, ``worker``, ``point_id``, ``seed``.
    """
    run = run_sweep(sweep_file, out, client=client, progress=options.pop("progress", False),
                    **options)
    if run.interrupted:
        raise KeyboardInterrupt
    return to_dataset(run.frame, run.spec) if dataset else run.frame
