"""The shipped scenario files (``*.toml``) and their names. Light on purpose (standard library
only): ``flexdyn list`` needs nothing else."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["BASE_PREFIX", "list_scenarios", "shipped_dir"]

BASE_PREFIX = "_"
"""Shipped files named ``_*.toml`` are bases (extended, not listed, not runnable)."""


def shipped_dir() -> Path:
    """Folder of the shipped scenario files (this package)."""
    return Path(str(resources.files(__name__)))


def list_scenarios() -> list[str]:
    """Names of the shipped runnable scenarios, sorted (bases ``_*.toml`` left out)."""
    return sorted(p.stem for p in shipped_dir().glob("*.toml")
                  if not p.stem.startswith(BASE_PREFIX))
