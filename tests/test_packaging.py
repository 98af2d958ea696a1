"""Packaging: flexdyn's controllers live in ``flexdyn.control`` and python-control keeps the
top-level name ``control`` (python-control is a test dependency)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from helpers import REPO


def test_python_control_and_flexdyn_control_coexist(tmp_path: Path) -> None:
    code = (
        "import control, flexdyn.control, flexdyn.control.trajectories as tr\n"
        "assert hasattr(control, 'StateSpace') and hasattr(control, 'lqr'), control.__file__\n"
        "assert 'flexdyn' not in control.__file__\n"
        "assert flexdyn.control.__name__ == 'flexdyn.control'\n"
        "print(control.__version__, tr.CycloidalRamp(1.0, 1.0)(2.0)[1])\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split()[1] == "1.0"


def test_shipped_data_installed() -> None:
    from flexdyn.scenario.loader import list_scenarios
    from flexdyn.urdf import URDF_DIR

    assert (URDF_DIR / "s0_arm.urdf").is_file()
    assert "s0-arm-swing" in list_scenarios()


def test_ci_runs_the_readme_test_command() -> None:
    """.ci/run extracts and runs the README's test command verbatim."""
    readme = (REPO / "README.md").read_text()
    marker = readme.index("<!-- test-command -->")
    block = readme[marker:].split("```")[1]
    command = block.split("\n", 1)[1].strip().splitlines()[0]
    script = (REPO / ".ci/run").read_text()
    assert "test-command" in script
    proc = subprocess.run(["awk", script.split("awk '")[1].split("' README.md")[0],
                           str(REPO / "README.md")], capture_output=True, text=True)
    assert proc.stdout.strip() == command


def test_every_source_package_is_installed() -> None:
    """pyproject lists packages explicitly (control/ and urdf/ are remapped): a new subpackage
    missing from the list would work in an editable checkout and fail on a real install."""
    import importlib

    root = REPO / "flexdyn"
    subpackages = [".".join(p.parent.relative_to(root).parts)
                   for p in root.rglob("__init__.py") if p.parent != root]
    assert "beam" in subpackages and "studies.s0" in subpackages  # nested ones too
    for name in subpackages:
        importlib.import_module(f"flexdyn.{name}")
    importlib.import_module("flexdyn.control")
    importlib.import_module("flexdyn.urdf")
