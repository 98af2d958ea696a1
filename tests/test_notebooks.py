"""Every notebook in notebooks/ executes without error (nbclient, kernel python3, working
directory notebooks/, FLEXDYN_FAST=1), and is stored with its outputs stripped. The executed
copies are kept (``notebook_runs``) for the documentation build of tests/test_site.py."""

from __future__ import annotations

import nbformat
import pytest

from notebook_runs import NOTEBOOKS, executed_copy

# same worker as tests/test_site.py, which renders the executed copies made here
pytestmark = pytest.mark.xdist_group("docs")


def test_there_are_notebooks():
    assert any(p.name == "getting_started.ipynb" for p in NOTEBOOKS)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_outputs_stripped(path):
    nb = nbformat.read(path, as_version=4)
    for k, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, f"{path.name} cell {k}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path_factory):
    # raises CellExecutionError with the failing cell and its traceback
    out = executed_copy(path, tmp_path_factory.getbasetemp() / "executed-notebooks")
    nb = nbformat.read(out, as_version=4)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
              if o.output_type == "error"]
    assert not errors
