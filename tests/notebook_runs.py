"""Executes each notebook of ``notebooks/`` at most once per test process and keeps the executed
copy (outputs included), so that the documentation build renders those outputs instead of
running the notebooks a second time.

The notebook tests and the documentation test share this module's cache (one import per
process); under pytest-xdist both files carry the ``docs`` group so they run in one worker.
"""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
from nbclient import NotebookClient

from helpers import REPO

NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))
#: environment of the kernel: the notebooks' short form (fewer cases, shorter runs)
KERNEL_ENV = {"FLEXDYN_FAST": "1"}

_EXECUTED: dict[Path, Path] = {}


def executed_copy(path: Path, out_dir: Path) -> Path:
    """The executed copy of notebook ``path`` in ``out_dir`` (executed now unless already done).

    Parameters
    ----------
    path : Path
        A notebook of ``notebooks/``; it runs with ``notebooks/`` as working directory, kernel
        ``python3`` and ``FLEXDYN_FAST=1`` in its environment.
    out_dir : Path
        Folder for the executed copy (``out_dir / path.name``); created if missing.

    Returns
    -------
    Path
        The executed copy. A failing cell raises ``nbclient.exceptions.CellExecutionError``
        (nothing is cached then).
    """
    if path in _EXECUTED:
        return _EXECUTED[path]
    nb = nbformat.read(path, as_version=4)
    saved = {k: os.environ.get(k) for k in KERNEL_ENV}
    os.environ.update(KERNEL_ENV)  # the kernel inherits this environment
    try:
        NotebookClient(nb, kernel_name="python3", timeout=600,
                       resources={"metadata": {"path": str(path.parent)}}).execute()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / path.name
    nbformat.write(nb, out)
    _EXECUTED[path] = out
    return out
