"""The kernel cache (flexdyn.jit): a fresh process loads cached kernels without compiling, and
an edit of a callee in ANOTHER file recompiles its caller (numba's own cache=True keys a
function on its defining file only and would load the stale caller: checked here as well, so
the test shows what the package-wide stamp fixes). Runs on a copy of the installed package with
two probe kernel files added."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import flexdyn

CALLEE = '''import numba  # noqa: F401  (a kernel file)
from flexdyn.jit import njit


@njit
def callee(x):
    return x + {inc}
'''

CALLERS = '''import numba
from flexdyn._probe_callee import callee
from flexdyn.jit import njit


@njit
def caller(x):
    return 2.0 * callee(x)


@numba.njit(cache=True)
def plain_caller(x):
    return 2.0 * callee(x)
'''

PROBE = '''import flexdyn._probe_callers as p
s = p.caller.stats
print(p.caller(1.0), p.plain_caller(1.0), sum(s.cache_misses.values()),
      sum(s.cache_hits.values()))
'''


@pytest.fixture()
def package_copy(tmp_path: Path) -> Path:
    """tmp/pkg/flexdyn: the installed package (and flexdyn.control, wherever it lives) copied,
    caches excluded."""
    root = tmp_path / "pkg"
    dst = root / "flexdyn"
    ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc")
    shutil.copytree(Path(flexdyn.__file__).parent, dst, ignore=ignore)
    spec = importlib.util.find_spec("flexdyn.control")
    ctrl = Path(spec.submodule_search_locations[0])
    if not (dst / "control").exists():
        shutil.copytree(ctrl, dst / "control", ignore=ignore)
    return root


def _probe(root: Path) -> tuple[float, float, int, int]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE_DIR")}
    env["PYTHONPATH"] = str(root)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, cwd=root, text=True,
                         capture_output=True, timeout=300)
    assert out.returncode == 0, out.stderr
    a, b, misses, hits = out.stdout.split()
    return float(a), float(b), int(misses), int(hits)


def test_cached_kernels_reload_and_cross_file_edits_recompile(package_copy: Path) -> None:
    pkg = package_copy / "flexdyn"
    (pkg / "_probe_callee.py").write_text(CALLEE.format(inc="1.0"))
    (pkg / "_probe_callers.py").write_text(CALLERS)
    assert _probe(package_copy)[:3] == (4.0, 4.0, 1)  # first process: compiled
    again = _probe(package_copy)
    assert again == (4.0, 4.0, 0, 1)  # a fresh process: loaded from the cache, no compilation
    (pkg / "_probe_callee.py").write_text(CALLEE.format(inc="2.0"))
    caller, plain, misses, _ = _probe(package_copy)
    assert caller == 6.0 and misses == 1  # the caller recompiled against the edited callee
    assert plain == 4.0  # numba's file-keyed cache loaded the stale caller


RUN_PROBE = '''import json, sys
from flexdyn.scenario.loader import load_scenario
from flexdyn.scenario.runner import run_scenario
from flexdyn.sim.integrators import compile_seconds

compile_seconds()  # the compile clock, installed before any kernel runs
sc = load_scenario(sys.argv[1]).with_overrides({"simulation.duration": 0.01,
                                                "outputs.plots": False})
status = [r.status for r in run_scenario(sc, progress=False).values()]
kernels = {}
for name, mod in list(sys.modules.items()):
    if name.startswith("flexdyn"):
        for obj in list(vars(mod).values()):
            py = getattr(obj, "py_func", None)
            if py is not None and getattr(py, "_flexdyn_kernel", False) and obj.signatures:
                kernels[f"{py.__module__}.{py.__qualname__}"] = (
                    sum(obj.stats.cache_hits.values()), sum(obj.stats.cache_misses.values()))
print(json.dumps({"status": status, "kernels": kernels, "compile_s": compile_seconds()}))
'''


# in the xdist group of the file that runs two-link-bang-bang in-process (after its tests): the
# first process below then finds the closed-form arm's kernels cached instead of compiling them
@pytest.mark.xdist_group("tests/test_flexarm_scenarios.py")
def test_a_second_process_loads_every_kernel_of_a_run_from_the_cache(tmp_path: Path) -> None:
    """A short ``two-link-bang-bang`` run (the compiled closed-form arm: terms, RK4 loop,
    outputs) in a fresh process fills numba's cache where it is not yet filled; a second fresh
    process then loads every kernel the run uses from it: no cache miss, no compile time."""
    env = {k: v for k, v in os.environ.items() if k != "FLEXDYN_FAST"}

    def run() -> dict:
        out = subprocess.run([sys.executable, "-P", "-c", RUN_PROBE, "two-link-bang-bang"],
                             env=env, cwd=tmp_path, text=True, capture_output=True, timeout=900)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout.strip().splitlines()[-1])

    first = run()
    assert first["status"] == ["ok"] and len(first["kernels"]) >= 3, first
    second = run()
    assert second["status"] == ["ok"]
    assert set(second["kernels"]) == set(first["kernels"])
    assert all(hit >= 1 and miss == 0 for hit, miss in second["kernels"].values()), second
    assert second["compile_s"] == 0.0


def test_only_module_level_numba_imports_make_a_kernel_file() -> None:
    # sim/integrators.py imports numba lazily inside its compile clock: an edit there must not
    # recompile every kernel, so it is not a kernel file; the compiled chain kernels are one
    from flexdyn.jit import _kernel_files, kernel_roots

    root = Path(flexdyn.__file__).resolve().parent
    files = {p.relative_to(root).as_posix() for p in _kernel_files(kernel_roots())
             if p.is_relative_to(root)}
    assert "sim/integrators.py" not in files
    assert "rigid/_chain_kernels.py" in files
