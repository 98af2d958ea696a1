"""Simulation results that carry their time series, units, metrics and checks.

Energy bookkeeping (every dynamic scenario):

    energy_balance_rel = max_t |E(t) - E(0) - W_in(t) + W_diss(t)| / E_scale,

E = kinetic + potential energy, W_in the work of the inputs (joint torques, prescribed motions,
external wrenches) and W_diss the energy dissipated by damping, both integrated as states of their
own (independently of E); E_scale = max(peak kinetic energy, peak |W_in|, peak W_diss). The
metric is ``None`` (JSON null) when E_scale is 0 (a static case), or so small that it is round-off
of E itself (E_scale <= 1e3 eps max|E|: a system held at rest whose velocities are ~1e-16). E_scale
does not depend on where the potential energy is zero.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexdyn.errors import CorruptOutputError
from flexdyn.sim.metrics import energy_balance_rel

ENERGY_CHANNELS = ("kinetic_energy", "potential_energy", "work_in", "work_diss")


def json_number(value: Any) -> Any:
    """Convert numpy scalars to Python and NaN/inf to None (JSON has no NaN); lists, tuples and
    arrays element by element (as lists)."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, list | tuple | np.ndarray):
        return [json_number(v) for v in value]
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    v = float(value)
    return v if math.isfinite(v) else None


@dataclass
class SimulationResult:
    """One simulated case.

    Attributes
    ----------
    t : ndarray, shape (N,)
        (N,) sample times [s].
    channels : dict of str to ndarray
        Name -> (N, ...) arrays (``q``, ``v``, ``tau``, energies, ...).
    units : dict of str to str
        Name -> unit string for each channel.
    metrics : dict of str to object
        Name -> float, None, bool, str or a list of floats; names carry their unit suffix
        (``_m``, ``_rad``, ``_s``...).
    status : str
        One of :data:`STATUSES` (``"ok"``, ``"diverged"``, ``"failed"``, ``"interrupted"``).
    message : str
        Why the status is not ``"ok"`` (empty otherwise).
    stream : ChunkStore, optional
        The :class:`ChunkStore` holding every sample when they were streamed to disk without
        being kept in memory (then ``t`` and ``channels`` are an evenly thinned copy for
        plotting, and the metrics were reduced over the chunks); None otherwise.
    """

    t: np.ndarray
    channels: dict[str, np.ndarray]
    units: dict[str, str]
    metrics: dict[str, Any] = field(default_factory=dict)
    status: str = "ok"
    message: str = ""
    stream: Any = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]

    def energy_balance_rel(self) -> float | None:
        """See the module docstring; None when the energy channels are missing or E_scale = 0."""
        if not all(c in self.channels for c in ENERGY_CHANNELS):
            return None
        return energy_balance_rel(*(self.channels[c] for c in ENERGY_CHANNELS))

    def check(self, energy_tol: float | None = None,
              residual_tol: float | None = None) -> list[str]:
        """Problems found in this result (empty when sound): divergence, non-finite samples,
        energy balance above ``energy_tol``, constraint residual above ``residual_tol``.

        Parameters
        ----------
        energy_tol : float, optional
            Largest accepted relative energy-balance error (metric ``energy_balance_rel``);
            None: not checked.
        residual_tol : float, optional
            Largest accepted constraint residual [m, rad]; None: not checked.
        """
        problems = []
        if self.status != "ok":
            problems.append(f"status {self.status}: {self.message}")
        for name, arr in self.channels.items():
            if not np.isfinite(arr).all():
                problems.append(f"channel {name} has non-finite samples")
        eb = self.energy_balance_rel()
        if energy_tol is not None and eb is not None and eb > energy_tol:
            problems.append(f"energy_balance_rel {eb:.3g} > {energy_tol:.3g}")
        for key in ("max_constraint_residual_m", "max_constraint_residual_rad"):
            r = self.metrics.get(key)
            if residual_tol is not None and r is not None and r > residual_tol:
                problems.append(f"{key} {r:.3g} > {residual_tol:.3g}")
        return problems


# -- run status -----------------------------------------------------------------------------
#: the status of a run (metrics.json "status") and of each case; "running" only while a run
#: writes into its partial folder
STATUSES = ("running", "ok", "invalid", "diverged", "failed", "interrupted")
#: exit status of ``flexdyn run`` for each final status
EXIT_CODES = {"ok": 0, "invalid": 2, "diverged": 1, "failed": 1, "interrupted": 130}
#: metrics a case keeps when it is not ok (the physics metrics become null): where and how
#: far it got, and its own timing
KEPT_WHEN_NOT_OK = ("diverged_at_s", "simulated_time_s", "wall_time_s", "realtime_factor")
# severity order used to combine case statuses into the run's status
_SEVERITY = ("ok", "diverged", "failed", "interrupted", "invalid")


def run_status(cases: dict[str, SimulationResult], interrupted: bool = False) -> str:
    """The run's status from its cases: ``interrupted`` when stopped by the user, else the
    most severe case status (ok < diverged < failed)."""
    if interrupted:
        return "interrupted"
    worst = "ok"
    for r in cases.values():
        s = r.status if r.status in _SEVERITY else "failed"
        if _SEVERITY.index(s) > _SEVERITY.index(worst):
            worst = s
    return worst


def case_record(result: SimulationResult) -> dict[str, Any]:
    """The metrics.json entry of one case: ``status``, ``reason`` (empty when ok), ``t_end_s``
    (time of the last sample [s], null without samples), then the case's metrics; when the
    case is not ok every metric but :data:`KEPT_WHEN_NOT_OK` is null."""
    t = np.asarray(result.t)
    t_end = float(t[-1]) if t.size else None
    ok = result.status == "ok"
    rec: dict[str, Any] = {"status": result.status, "reason": "" if ok else result.message,
                           "t_end_s": json_number(t_end)}
    for k, v in result.metrics.items():
        rec[k] = json_number(v) if ok or k in KEPT_WHEN_NOT_OK else None
    return rec


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_metrics(path: Path, scenario: str, cases: dict[str, SimulationResult],
                  status: str | None = None, run: dict[str, Any] | None = None) -> dict:
    """Write ``{"scenario", "status", "run", "cases": {CASE: case_record}}`` (NaN -> null).

    ``status``: one of :data:`STATUSES` (default: :func:`run_status` of the cases); ``run``:
    the run table (``wall_time_s``, ``compile_time_s``, ``path``), omitted when None. The file
    is replaced atomically (a reader never sees half of it)."""
    doc: dict[str, Any] = {"scenario": scenario,
                           "status": run_status(cases) if status is None else status}
    if run is not None:
        doc["run"] = {k: json_number(v) for k, v in run.items()}
    doc["cases"] = {name: case_record(r) for name, r in cases.items()}
    _write_atomic(Path(path), json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return doc


# -- streamed samples -------------------------------------------------------------------------
class ChunkStore:
    """The samples of one case streamed to disk as numbered chunks.

    Folder ``root/CASE/``: ``NNNNNN.npz`` (each written to a temporary name and renamed, so a
    chunk on disk is always complete) holding ``t`` (k,), ``_state`` (k, nx) and every recorded
    channel (k, ...), plus ``_units.json`` (channel -> unit). ``flush_s``: the wall-time
    interval [s] at which the recorder hands its rows over; ``keep``: whether the recorder also
    keeps the rows in memory (False: memory stays bounded, the case is read back from here).
    """

    def __init__(self, root: Path, case: str, flush_s: float = 2.0, keep: bool = True) -> None:
        base = Path(root) / case
        n = 1
        while base.exists():  # a second integration under the same case label
            n += 1
            base = Path(root) / f"{case}~{n}"
        base.mkdir(parents=True)
        self.folder = base
        self.case = base.name
        self.flush_s = float(flush_s)
        self.keep = bool(keep)
        self.n_chunks = 0
        self.n_rows = 0

    @classmethod
    def existing(cls, folder: Path) -> ChunkStore:
        """A store over a case folder already on disk (to read it, or copy it block by
        block)."""
        store = cls.__new__(cls)
        store.folder = Path(folder)
        store.case = store.folder.name
        store.flush_s, store.keep = 2.0, False
        files = chunk_files(store.folder)
        store.n_chunks = len(files)
        store.n_rows = 0
        for f in files:
            with np.load(f, allow_pickle=False) as data:
                store.n_rows += int(data["t"].shape[0])
        return store

    def units(self) -> dict[str, str]:
        f = self.folder / "_units.json"
        units = json.loads(f.read_text()) if f.is_file() else {}
        units.pop("t", None)
        return units

    def set_units(self, units: dict[str, str]) -> None:
        _write_atomic(self.folder / "_units.json", json.dumps({"t": "s", **units}))

    def write(self, arrays: dict[str, np.ndarray]) -> None:
        """Append one chunk (every array has the same number of rows)."""
        rows = len(arrays["t"])
        if rows == 0:
            return
        self.n_chunks += 1
        final = self.folder / f"{self.n_chunks:06d}.npz"
        tmp = self.folder / f".{self.n_chunks:06d}.npz.tmp"
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, final)
        self.n_rows += rows

    def files(self) -> list[Path]:
        return chunk_files(self.folder)

    def chunks(self, keys: tuple[str, ...] | None = None):  # noqa: ANN201 - generator
        """Yield each chunk as a dict of arrays (only ``keys`` when given), in order."""
        for f in self.files():
            with np.load(f, allow_pickle=False) as data:
                yield {k: data[k] for k in (data.files if keys is None else keys)}


def chunk_files(folder: Path) -> list[Path]:
    return sorted(p for p in Path(folder).glob("[0-9]*.npz"))


def read_chunks(folder: Path) -> SimulationResult:
    """A case streamed by :class:`ChunkStore` read back whole (the state is not a channel)."""
    folder = Path(folder)
    parts: dict[str, list[np.ndarray]] = {}
    for f in chunk_files(folder):
        try:
            with np.load(f, allow_pickle=False) as data:
                for k in data.files:
                    parts.setdefault(k, []).append(data[k])
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise CorruptOutputError(f"{f}: expected a readable numpy chunk, got "
                                     f"{type(exc).__name__}: {exc}", path=str(f),
                                     expected="npz", got=str(exc)) from exc
    units_file = folder / "_units.json"
    units = json.loads(units_file.read_text()) if units_file.is_file() else {}
    units.pop("t", None)
    arrays = {k: np.concatenate(v) for k, v in parts.items()}
    t = arrays.pop("t", np.zeros(0))
    arrays.pop("_state", None)
    return SimulationResult(t=t, channels=arrays, units=units)


# -- time series files ------------------------------------------------------------------------
def _npy_member(zf: zipfile.ZipFile, name: str, blocks: Any, shape: tuple[int, ...]) -> None:
    """Write one .npy member of an npz archive from a sequence of row blocks (never the whole
    array in memory)."""
    with zf.open(name + ".npy", "w", force_zip64=True) as fh:
        np.lib.format.write_array_header_2_0(fh, {"descr": np.dtype(float).str,
                                                  "fortran_order": False, "shape": shape})
        for b in blocks:
            fh.write(np.ascontiguousarray(b, dtype=float).tobytes())


def write_timeseries(path: Path, cases: dict[str, SimulationResult]) -> None:
    """Write ``CASE/t`` and ``CASE/CHANNEL`` arrays, plus ``CASE/_units`` (JSON string).

    A case whose samples were streamed (``result.stream``, a :class:`ChunkStore` that did not
    keep them in memory) is copied from its chunks block by block; the archive is written to
    a temporary name and renamed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
        for name, r in cases.items():
            store = getattr(r, "stream", None)
            if store is not None:
                first = next(store.chunks(), None)
                keys = [k for k in (first or {}) if k != "_state"]
                for k in keys:
                    tail = first[k].shape[1:]
                    _npy_member(zf, f"{name}/{k}",
                                (c[k] for c in store.chunks((k,))), (store.n_rows, *tail))
            else:
                arrays = {"t": np.asarray(r.t), **{ch: np.asarray(a)
                                                    for ch, a in r.channels.items()}}
                for k, a in arrays.items():
                    a = np.asarray(a, dtype=float)
                    _npy_member(zf, f"{name}/{k}", (a,), a.shape)
            units = np.array(json.dumps({"t": "s", **r.units}))
            with zf.open(f"{name}/_units.npy", "w") as fh:
                np.lib.format.write_array(fh, units, allow_pickle=False)
    os.replace(tmp, path)


def read_timeseries(path: Path) -> dict[str, SimulationResult]:
    """Inverse of :func:`write_timeseries` (metrics are not stored there). A file that is not a
    readable archive of that layout raises :class:`CorruptOutputError` naming it."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            # case and channel names may both hold "/" (GROUP/VARIANT, beam/...): the cases
            # are the prefixes of the "_units" members, each member goes to the longest one
            names = sorted(k[:-len("/_units")] for k in data.files if k.endswith("/_units"))
            owner = {k: max((n for n in names if k.startswith(n + "/")), key=len)
                     for k in data.files}
            out = {}
            for name in names:
                units = json.loads(str(data[f"{name}/_units"]))
                units.pop("t", None)
                chans = {k[len(name) + 1:]: data[k] for k in data.files
                         if owner[k] == name and k[len(name) + 1:] not in ("t", "_units")}
                out[name] = SimulationResult(t=data[f"{name}/t"], channels=chans, units=units)
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise CorruptOutputError(f"{path}: expected a readable timeseries.npz written by "
                                 f"flexdyn run, got {type(exc).__name__}: {exc}",
                                 path=str(path), expected="timeseries.npz",
                                 got=str(exc)) from exc
    return out


def read_results(folder: Path, lazy: bool = False) -> dict[str, SimulationResult]:
    """The cases of a run folder: from ``timeseries.npz``, or, in a partial folder that has
    none yet (a run still going or killed), from its streamed chunks (``chunks/CASE/``).

    ``lazy`` (chunks only): each case keeps its samples on disk (``stream`` set, ``t`` the
    sample times, no channels), for copying into a timeseries.npz block by block."""
    folder = Path(folder)
    if (folder / "timeseries.npz").is_file():
        return read_timeseries(folder / "timeseries.npz")
    chunks = folder / "chunks"
    out = {}
    if chunks.is_dir():
        for sub in sorted(p for p in chunks.iterdir() if p.is_dir()):
            if not chunk_files(sub):
                continue
            if lazy:
                store = ChunkStore.existing(sub)
                t = np.concatenate([c["t"] for c in store.chunks(("t",))])
                out[sub.name] = SimulationResult(t=t, channels={}, units=store.units(),
                                                 stream=store)
            else:
                out[sub.name] = read_chunks(sub)
    return out
