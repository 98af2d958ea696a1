"""Parameter sweeps on Dask: sweep files (:mod:`flexdyn.sweep.spec`), one task per point
(:mod:`flexdyn.sweep.task`), the rows on disk (:mod:`flexdyn.sweep.rows`), the engine
(:mod:`flexdyn.sweep.runner`) and the plots of a finished sweep (:mod:`flexdyn.sweep.plots`).

``flexdyn.sweep(FILE, out=..., client=...)`` runs a sweep and returns a pandas DataFrame: this
package is callable (it forwards to :func:`flexdyn.sweep.runner.sweep`), so the name works
whether or not the package was imported first. Needs the ``sweep`` extra (dask[distributed],
pandas, pyarrow).
"""

from __future__ import annotations

import sys
import types
from typing import Any

from flexdyn.sweep.runner import SweepRun, run_sweep, sweep, to_dataset
from flexdyn.sweep.spec import SweepSpec, load_sweep, loads_sweep, shipped_sweeps

__all__ = ["sweep", "run_sweep", "SweepRun", "to_dataset", "SweepSpec", "load_sweep",
           "loads_sweep", "shipped_sweeps"]


class _CallableModule(types.ModuleType):
    """``flexdyn.sweep`` is both this package and :func:`flexdyn.sweep.runner.sweep`."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
