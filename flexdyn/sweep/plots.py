"""Plots of a finished (or interrupted) sweep, read from its folder, never rerun.

One parameter column: the metric against it (a line through the points in parameter order,
log axis when the values are positive and span more than two decades; with repetitions, every
seed's points and their mean). Two: a heat map on the grid (``pcolormesh`` over the distinct
values) or, for scattered samples, a scatter coloured by the metric. More: a scatter matrix of
the parameters coloured by the metric (``pandas.plotting.scatter_matrix`` layout). Rows that are
not ``ok`` have a null metric and are drawn as crosses.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from flexdyn.errors import SweepFileError, UsageError
from flexdyn.sweep.rows import MANIFEST, TABLE, read_rows, rows_frame

__all__ = ["plot_metric", "read_sweep"]


def read_sweep(folder: str | Path) -> tuple[Any, dict[str, Any]]:
    """(rows as a DataFrame, manifest) of a sweep folder: results.parquet when it is at least
    as new as rows.jsonl, else rows.jsonl."""
    folder = Path(folder)
    manifest = folder / MANIFEST
    if not manifest.is_file():
        raise SweepFileError(f"{folder}: expected a sweep output folder (with {MANIFEST}), got "
                             f"none", file=str(folder), key=MANIFEST, expected=MANIFEST,
                             got=sorted(p.name for p in folder.glob("*"))[:5])
    doc = json.loads(manifest.read_text())
    table, rows = folder / TABLE, folder / "rows.jsonl"
    if table.is_file() and (not rows.is_file() or table.stat().st_mtime >= rows.stat().st_mtime):
        import pandas as pd

        return pd.read_parquet(table), doc
    return rows_frame(read_rows(folder), doc.get("points")), doc


def _scalar(column: Any) -> bool:
    """Whether every non-null value of ``column`` is a real number (bool excluded; a list or
    array value, as parquet gives back a list-valued key path, is not)."""
    import numpy as np

    values = [v for v in column if v is not None]
    if not values or not all(isinstance(v, int | float | np.integer | np.floating)
                             and not isinstance(v, bool | np.bool_) for v in values):
        return False
    return bool(np.isfinite(np.asarray(values, dtype=float)).any())


def _log_axis(values: Any) -> bool:
    import numpy as np

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return bool(v.size and (v > 0).all() and v.max() / v.min() > 100.0)


def plot_metric(folder: str | Path, metric: str, out: str | Path | None = None) -> Path:
    """Plot ``metric`` of the sweep in ``folder`` against its parameters.

    Parameters
    ----------
    folder : str or pathlib.Path
        A sweep output folder (sweep.json, rows.jsonl / results.parquet).
    metric : str
        A metric column (``CASE.METRIC`` or ``METRIC`` as in the sweep file), or
        ``wall_time_s`` / ``compile_time_s``.
    out : str or pathlib.Path, optional
        PNG file (default ``folder/plots/METRIC.png``).

    Returns
    -------
    pathlib.Path
        The PNG written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    df, doc = read_sweep(folder)
    # parameters drawn on an axis: the scalar numeric ones (a list-valued key path, e.g. an
    # initial state, is a parameter of the rows but has no axis)
    columns = [c for c in doc["columns"] if c in df and _scalar(df[c])]
    if metric not in df:
        known = [c for c in df.columns if c not in (*columns, "point_id", "status", "reason",
                                                    "error", "worker", "pid", "started_at",
                                                    "finished_at", "session", "seed")]
        raise UsageError(f"--plot: expected one of the sweep's metrics ({', '.join(known)}), got "
                         f"{metric!r}", name="--plot", expected=known, got=metric)
    if not columns:
        raise UsageError(f"--plot {metric}: the sweep in {folder} has no numeric parameter "
                         f"columns",
                         name="--plot", expected="a parameter", got=None)
    y = np.array([np.nan if v is None else float(v) for v in df[metric]], dtype=float)
    bad = ~np.isfinite(y)
    path = Path(out) if out is not None else Path(folder) / "plots" / f"{metric}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    if len(columns) == 1:
        fig, ax = plt.subplots(figsize=(6, 4))
        x = np.asarray(df[columns[0]], dtype=float)
        order = np.argsort(x, kind="stable")
        ax.plot(x[order][~bad[order]], y[order][~bad[order]], "o-", ms=4)
        if bad.any():
            ax.plot(x[bad], np.full(bad.sum(), np.nanmin(y) if (~bad).any() else 0.0), "rx",
                    label="not ok")
            ax.legend()
        if _log_axis(x):
            ax.set_xscale("log")
        ax.set_xlabel(columns[0])
        ax.set_ylabel(metric)
    elif len(columns) == 2:
        fig, ax = plt.subplots(figsize=(6.5, 5))
        x1 = np.asarray(df[columns[0]], dtype=float)
        x2 = np.asarray(df[columns[1]], dtype=float)
        u1, u2 = np.unique(x1), np.unique(x2)
        if doc.get("space") == "grid" and u1.size * u2.size == len(df) and len(df) > 1:
            Z = np.full((u2.size, u1.size), np.nan)
            Z[np.searchsorted(u2, x2), np.searchsorted(u1, x1)] = y
            mesh = ax.pcolormesh(u1, u2, np.ma.masked_invalid(Z), shading="nearest")
        else:
            mesh = ax.scatter(x1[~bad], x2[~bad], c=y[~bad], s=30)
        if bad.any():
            ax.plot(x1[bad], x2[bad], "kx", label="not ok")
            ax.legend(loc="upper right")
        fig.colorbar(mesh, ax=ax, label=metric)
        if _log_axis(x1):
            ax.set_xscale("log")
        if _log_axis(x2):
            ax.set_yscale("log")
        ax.set_xlabel(columns[0])
        ax.set_ylabel(columns[1])
    else:
        n = len(columns)
        fig, axes = plt.subplots(n, n, figsize=(2.2 * n + 1, 2.2 * n), squeeze=False)
        data = [np.asarray(df[c], dtype=float) for c in columns]
        for i in range(n):
            for j in range(n):
                ax = axes[i, j]
                if i == j:
                    ax.hist(data[i], bins=min(20, max(3, len(df) // 3)))
                else:
                    sc = ax.scatter(data[j][~bad], data[i][~bad], c=y[~bad], s=12)
                    ax.plot(data[j][bad], data[i][bad], "kx", ms=4)
                if i == n - 1:
                    ax.set_xlabel(columns[j])
                if j == 0:
                    ax.set_ylabel(columns[i])
        if n > 1 and (~bad).any():
            fig.colorbar(sc, ax=axes, label=metric)
    fig.suptitle(f"{doc.get('name', '')}: {metric}")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
