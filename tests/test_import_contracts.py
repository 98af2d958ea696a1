"""The layering contract (pyproject.toml [tool.importlinter]) holds: errors | jit < rigid | beam <
assembly < flexarm < sim < control < scenario < runners < studies < viz < cli, no package
importing one above it.
Checked with import-linter on the INSTALLED package (the test command installs it
non-editable, so flexdyn.control sits inside flexdyn/ as in a wheel); under an editable install,
which keeps control/ elsewhere, on a wheel-like copy installed into a temporary folder."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import flexdyn
from helpers import REPO


def test_layers_contract_holds(tmp_path: Path) -> None:
    pkg = Path(flexdyn.__file__).resolve().parent
    ctrl = Path(importlib.util.find_spec("flexdyn.control").submodule_search_locations[0])
    env = None
    if ctrl.resolve().parent != pkg:  # editable: lay the package out as a wheel would
        target = tmp_path / "site"
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                        "--target", str(target), str(REPO)],
                       check=True, capture_output=True, timeout=600)
        env = {**os.environ, "PYTHONPATH": str(target)}
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    assert lint is not None, "import-linter is part of the test extra"
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]
    assert cfg["contracts"][0]["type"] == "layers"
    assert cfg["contracts"][0]["layers"] == [
        "flexdyn.cli", "flexdyn.sweep", "flexdyn.viz", "flexdyn.studies", "flexdyn.runners",
        "flexdyn.scenario",
        "flexdyn.control", "flexdyn.sim", "flexdyn.flexarm", "flexdyn.assembly",
        "flexdyn.rigid | flexdyn.beam", "flexdyn.jit | flexdyn.errors"]
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    out = subprocess.run([lint, str(tmp_path / "pyproject.toml")], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert "BROKEN" not in out.stdout
