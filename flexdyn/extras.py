"""Optional dependency groups (the ``[project.optional-dependencies]`` of pyproject.toml).

A feature that needs an extra calls :func:`require` before importing it, so that a user without
the extra gets one named error (exit 2 from the command line) instead of an ``ImportError``
traceback from deep inside the library.
"""

from __future__ import annotations

import importlib.util

from flexdyn.errors import MissingExtraError

#: Importable modules that each extra provides (the first missing one is named in the error).
EXTRAS: dict[str, tuple[str, ...]] = {
    "sweep": ("dask", "distributed", "pandas", "pyarrow"),
    "docs": ("sphinx", "myst_nb", "numpydoc", "myst_parser", "pydata_sphinx_theme"),
    "browser": ("PIL",),
    "peers": ("mujoco", "exudyn"),
}


def missing(extra: str) -> list[str]:
    """Modules of ``extra`` that cannot be imported (empty when the extra is installed)."""
    if extra not in EXTRAS:
        raise KeyError(f"unknown extra {extra!r}; known: {sorted(EXTRAS)}")
    return [m for m in EXTRAS[extra] if importlib.util.find_spec(m) is None]


def require(extra: str, feature: str) -> None:
    """Raise :class:`~flexdyn.errors.MissingExtraError` unless every module of ``extra`` imports.

    Parameters
    ----------
    extra : str
        Name of the optional dependency group (a key of :data:`EXTRAS`).
    feature : str
        What the user asked for, for the message (for example ``"flexdyn sweep"``).
    """
    absent = missing(extra)
    if absent:
        raise MissingExtraError(
            f"{feature} needs the '{extra}' extra (module {absent[0]!r} is not installed): "
            f"pip install \"flexdyn[{extra}]\"",
            extra=extra, module=absent[0])
