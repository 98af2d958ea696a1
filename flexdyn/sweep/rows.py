"""The rows of a sweep on disk: ``DIR/rows.jsonl`` (one JSON object per finished point, appended
and fsynced as each arrives, so nothing finished is lost), ``DIR/results.parquet`` (the table
rebuilt from it), ``DIR/sweep.json`` (the manifest: the sweep file's digest, the point ids, the
columns) and ``DIR/sweep.toml`` (a copy of the sweep file).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flexdyn.errors import OutputError, SweepFileError

if TYPE_CHECKING:
    import pandas as pd

    from flexdyn.sweep.spec import SweepSpec

__all__ = ["RowStore", "read_rows", "rows_frame", "MANIFEST", "ROWS", "TABLE"]

ROWS = "rows.jsonl"
TABLE = "results.parquet"
MANIFEST = "sweep.json"


def _json_value(v: Any) -> Any:
    if isinstance(v, float) and v != v:  # NaN: JSON has none
        return None
    if hasattr(v, "item") and not isinstance(v, str):
        return v.item()
    if isinstance(v, list | tuple):
        return [_json_value(x) for x in v]
    return v


def read_rows(folder: Path) -> list[dict[str, Any]]:
    """Every complete row of ``folder/rows.jsonl`` (a last line cut short by a kill is
    skipped; a point with several rows keeps its last)."""
    path = Path(folder) / ROWS
    if not path.is_file():
        return []
    rows: dict[str, dict[str, Any]] = {}
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and "point_id" in row:
                rows[row["point_id"]] = row
    return list(rows.values())


def rows_frame(rows: list[dict[str, Any]], order: list[str] | None = None) -> pd.DataFrame:
    """The rows as a pandas DataFrame, in the sweep's point order when ``order`` (point ids)
    is given."""
    import pandas as pd

    df = pd.DataFrame(rows)
    if order is not None and len(df):
        rank = {pid: i for i, pid in enumerate(order)}
        df = df.assign(_rank=df["point_id"].map(rank)).sort_values("_rank", kind="stable")
        df = df.drop(columns="_rank").reset_index(drop=True)
    return df


class RowStore:
    """Where a sweep writes: ``open`` checks or writes the manifest, ``append`` adds one row
    (flushed and fsynced before it returns), ``rebuild`` writes results.parquet."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self._fh: Any = None

    def open(self, spec: SweepSpec, resume: bool) -> RowStore:
        """Start (or, with ``resume``, continue) the sweep in the folder.

        Raises
        ------
        SweepFileError
            ``resume`` and the folder was started with another sweep file (or holds none).
        OutputError
            Not resuming and the folder already holds rows; or the folder is not writable.
        """
        manifest = self.folder / MANIFEST
        doc = {"name": spec.name, "digest": spec.digest, "scenario": spec.scenario,
               "columns": list(spec.columns), "metrics": list(spec.metrics),
               "space": spec.space, "points": [p.point_id for p in spec.points]}
        if resume:
            if not manifest.is_file():
                raise SweepFileError(f"--resume {self.folder}: expected a sweep output folder "
                                     f"(with {MANIFEST}), got none", file=str(spec.path),
                                     key="--resume", expected=MANIFEST, got=str(self.folder))
            old = json.loads(manifest.read_text())
            if old.get("digest") != spec.digest:
                raise SweepFileError(f"{spec.path}: --resume: expected the sweep file "
                                     f"{self.folder} was started with (sha256 "
                                     f"{str(old.get('digest'))[:12]}), got a changed file "
                                     f"(sha256 {spec.digest[:12]})", file=str(spec.path),
                                     key="--resume", expected=old.get("digest"),
                                     got=spec.digest)
        elif (self.folder / ROWS).is_file() and read_rows(self.folder):
            raise OutputError(f"--out {self.folder}: expected a new or empty folder, got one "
                              f"holding rows of a sweep (use --resume to continue it, or "
                              f"another --out)", path=str(self.folder),
                              expected="no rows.jsonl", got=str(self.folder / ROWS))
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            if not resume:
                for f in (ROWS, TABLE):
                    (self.folder / f).unlink(missing_ok=True)
                manifest.write_text(json.dumps(doc, indent=2) + "\n")
                (self.folder / "sweep.toml").write_text(spec.text)
            self._fh = open(self.folder / ROWS, "a", encoding="utf-8")  # noqa: SIM115
        except OSError as exc:
            raise OutputError(f"--out {self.folder}: expected a writable directory, got {exc}",
                              path=str(self.folder), expected="a writable directory",
                              got=str(exc)) from exc
        return self

    def done_ids(self) -> set[str]:
        return {r["point_id"] for r in read_rows(self.folder)}

    def append(self, row: dict[str, Any]) -> None:
        line = json.dumps({k: _json_value(v) for k, v in row.items()}, allow_nan=False)
        self._fh.write(line + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def rebuild(self) -> pd.DataFrame:
        """results.parquet from rows.jsonl (written to a temporary name and renamed)."""
        manifest = self.folder / MANIFEST
        order = json.loads(manifest.read_text())["points"] if manifest.is_file() else None
        df = rows_frame(read_rows(self.folder), order)
        tmp = self.folder / f".{TABLE}.tmp"
        df.to_parquet(tmp, index=False)
        os.replace(tmp, self.folder / TABLE)
        return df

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None
