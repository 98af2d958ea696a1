"""The scenario-kind registry: the modules whose import registers a runner for a
``scenario.kind`` (and its scenario tables), listed by NAME.

The file-format layer imports no runner: the runners sit above it (the general kinds in
:mod:`flexdyn.runners`, the studies in :mod:`flexdyn.studies`) and register themselves with
:func:`flexdyn.scenario.runner.register_runner` when imported. :func:`load_kinds` imports the
listed modules by name (:func:`importlib.import_module`) the first time a scenario is loaded or
run, so the registry is complete for the Python API as well as for the CLI (which imports
``flexdyn.runners`` and ``flexdyn.studies`` itself).

Adding a kind is one line: the module that registers it, appended to :data:`KIND_MODULES`
(or passed to :func:`add_kind_module` by code outside the package).
"""

from __future__ import annotations

from importlib import import_module

__all__ = ["KIND_MODULES", "add_kind_module", "load_kinds"]

KIND_MODULES: list[str] = [
    "flexdyn.runners",  # kinds "arm", "assembly", "flexarm", "hub-spinup", "object-space"
    "flexdyn.studies",  # kinds "s0-study", "s1-study", "s3-study", "s4-study", "s2-study"
]
"""Modules imported by :func:`load_kinds`; each registers its kinds when imported."""

_loaded: set[str] = set()


def add_kind_module(module: str) -> None:
    """Register ``module`` (a dotted module name) as a provider of scenario kinds; it is
    imported by the next :func:`load_kinds`."""
    if module not in KIND_MODULES:
        KIND_MODULES.append(module)


def load_kinds() -> None:
    """Import every module of :data:`KIND_MODULES` not imported yet (idempotent)."""
    for module in list(KIND_MODULES):
        if module not in _loaded:
            import_module(module)
            _loaded.add(module)
