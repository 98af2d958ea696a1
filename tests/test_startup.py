"""Start-up stays light: ``import flexdyn``, ``flexdyn --help``, ``flexdyn list`` and
``flexdyn CMD --help`` import none of the heavy libraries (numba, scipy, pinocchio, matplotlib,
meshcat, dask); each command loads them only when it runs. Checked in fresh interpreters
(sys.modules after the command), outside the repository so the installed package is used."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("numba", "scipy", "pinocchio", "matplotlib", "meshcat", "dask", "distributed", "pandas",
         "pyarrow")

PROBE = """
import json, sys
argv = json.loads(sys.argv[1])
if argv is None:
    import flexdyn  # noqa: F401
else:
    from flexdyn.cli import main
    try:
        main(argv)
    except SystemExit:
        pass
heavy = sorted({m.split('.')[0] for m in sys.modules} & set(json.loads(sys.argv[2])))
print(json.dumps(heavy))
"""


@pytest.mark.parametrize("argv", [None, ["--help"], ["list"], ["run", "--help"],
                                  ["modes", "--help"], ["view", "--help"]],
                         ids=["import", "help", "list", "run-help", "modes-help", "view-help"])
def test_no_heavy_import(argv: list[str] | None, tmp_path) -> None:  # noqa: ANN001
    out = subprocess.run([sys.executable, "-c", PROBE, json.dumps(argv), json.dumps(HEAVY)],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    loaded = json.loads(out.stdout.strip().splitlines()[-1])
    assert loaded == [], f"{argv}: imported {loaded}"
