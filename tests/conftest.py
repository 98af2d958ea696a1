"""Shared fixtures. Tests run against the installed package (pytest --import-mode=importlib,
pythonpath = tests); shared constants are in tolerances.py, helpers in helpers.py."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    """Fixed-seed generator: every random test is reproducible."""
    return np.random.default_rng(20261212)


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under pytest-xdist's ``--dist loadgroup`` (the README's test command), keep the tests of one
    file on one worker, so that a module-scoped fixture (a study run, a compiled model) is built
    once; a test that names its own ``xdist_group`` joins that group instead."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::", 1)[0]))
