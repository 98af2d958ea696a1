"""Declared dependencies equal imported ones: the third-party packages that flexdyn/ and control/
import (an AST walk of every import statement, standard library and flexdyn itself left out),
mapped to their distributions, are exactly ``[project] dependencies``, plus the data-only
distributions the code locates through ``importlib.metadata.distribution("NAME")``. A package
imported only in an optional extra (``[project.optional-dependencies]``) may be declared there
instead. The bounds the project promises (``pin<5``, ``numpy<3``, numba capped at the installed,
tested minor) are checked too."""

from __future__ import annotations

import ast
import importlib.metadata as md
import re
import sys
import tomllib
from functools import cache

from packaging.requirements import Requirement
from packaging.version import Version

from helpers import REPO

SOURCES = ("flexdyn", "control")
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]


def _canon(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _walk_imports() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """(top-level module -> files importing it, distribution -> files locating it by name)."""
    modules: dict[str, set[str]] = {}
    located: dict[str, set[str]] = {}
    for root in SOURCES:
        for path in sorted((REPO / root).rglob("*.py")):
            rel = str(path.relative_to(REPO))
            for node in ast.walk(ast.parse(path.read_text(), rel)):
                names: list[str] = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                elif (isinstance(node, ast.Call) and node.args
                      and getattr(node.func, "attr", getattr(node.func, "id", None))
                      == "distribution" and isinstance(node.args[0], ast.Constant)
                      and isinstance(node.args[0].value, str)):
                    located.setdefault(_canon(node.args[0].value), set()).add(rel)
                for name in names:
                    top = name.split(".")[0]
                    if top in sys.stdlib_module_names or top in ("flexdyn", "__future__"):
                        continue
                    modules.setdefault(top, set()).add(rel)
    return modules, located


@cache
def _top_levels() -> dict[str, list[str]]:
    return md.packages_distributions()


def _provides(dist: md.Distribution, module: str) -> bool:
    for f in dist.files or ():
        parts = f.parts
        if len(parts) >= 3 and parts[-3] == "site-packages" and parts[-2] == module and \
                parts[-1] == "__init__.py":
            return True
    return False


@cache
def _distribution_of(module: str) -> str:
    """The installed distribution that provides top-level ``module`` (pin installs pinocchio
    below cmeel.prefix, which packages_distributions() does not see: the files of the declared
    distributions, then of all, are searched)."""
    found = _top_levels().get(module)
    if found:
        return _canon(found[0])
    declared = [md.distribution(r.name) for r in map(Requirement, PYPROJECT["dependencies"])]
    for dist in (*declared, *md.distributions()):
        if _provides(dist, module):
            return _canon(dist.metadata["Name"])
    raise AssertionError(f"no installed distribution provides the imported module {module!r}")


def _declared(reqs: list[str]) -> dict[str, Requirement]:
    return {_canon(r.name): r for r in map(Requirement, reqs)}


def test_declared_dependencies_equal_imported_ones() -> None:
    modules, located = _walk_imports()
    imported = {_distribution_of(m): files for m, files in modules.items()}
    declared = _declared(PYPROJECT["dependencies"])
    extras = {name for reqs in PYPROJECT.get("optional-dependencies", {}).values()
              for name in _declared([r for r in reqs if not r.startswith("flexdyn")])}
    undeclared = {d: sorted(f) for d, f in imported.items()
                  if d not in declared and d not in extras}
    assert not undeclared, f"imported but not declared in [project] dependencies: {undeclared}"
    needed = set(imported) | set(located)
    unused = sorted(set(declared) - needed)
    assert not unused, f"declared but never imported nor located by name: {unused}"
    # python-control is imported by the library itself, so it is a run-time dependency
    assert "control" in declared and "flexdyn/assembly/linear.py" in imported["control"]
    assert "example-robot-data" in located and "example-robot-data" in declared


def test_declared_bounds() -> None:
    declared = _declared(PYPROJECT["dependencies"])
    assert not declared["pin"].specifier.contains("5.0")
    assert not declared["numpy"].specifier.contains("3.0")
    numba = Version(md.version("numba"))
    spec = declared["numba"].specifier
    assert spec.contains(str(numba)), (spec, numba)
    assert not spec.contains(f"{numba.major}.{numba.minor + 1}.0"), \
        f"numba should be capped at the tested minor {numba.major}.{numba.minor}: {spec}"
    for name, req in declared.items():  # every installed version satisfies its declaration
        assert req.specifier.contains(md.version(name), prereleases=True), (name, req)
