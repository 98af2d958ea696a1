"""Sampled-data actuation: a control law sampled at t_k = t0 + k T and held (zero-order hold),
with an optional computation delay d.

A digital controller samples its measurement at the instants t_k = t0 + k T (k = 0, 1, 2, ...)
and applies the command it computes from sample k over [t_k + d, t_{k+1} + d): a zero-order hold
shifted by the computation delay d, 0 <= d (Astrom & Wittenmark, *Computer-Controlled Systems*,
3rd ed., 1997, sec. 2.3, "computational delay"). The sample instants come from an integer counter
(t_k is computed as t0 + k T, never as a running sum of periods, which drifts and skips samples
over long runs), and the law is handed the exact t_k.

The plant's integrator calls :meth:`ZeroOrderHold.latch` at the start of every step (the
``begin_step`` / ``latch`` hook of the systems in :mod:`flexdyn.sim` and
:mod:`flexdyn.assembly`), so T and d must be whole multiples of the integrator step for the
hold to switch exactly on time (checked where the run is configured). Laws that must be
evaluated at every integrator stage (a continuous law inside the plant, e.g. a boundary rate
feedback) are called directly and do not go through this module.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import NonPhysicalError, check_positive

__all__ = ["SampleClock", "ZeroOrderHold"]

Array = NDArray[np.float64]

# A sample is due when t >= t_k - _TIME_TOL * T: the integrator's step times t0 + n h carry
# round-off of a few ulps of t, far below this (1e-9 T is 1 ps at 1 kHz).
_TIME_TOL = 1e-9


class SampleClock:
    """Sample instants t_k = t0 + k T from an integer counter.

    Parameters
    ----------
    period: sample period T [s] (> 0).
    t0: time of sample 0 [s].

    :meth:`due` tells whether sample k is due at time t (t >= t_k, within 1e-9 T);
    :meth:`take` returns t_k and advances k. ``k`` is the index of the next sample; ``taken``
    counts the samples taken, ``skipped`` the samples that fell inside one call interval and
    were passed over (non-zero only if the caller's step exceeds T).
    """

    def __init__(self, period: float, t0: float = 0.0) -> None:
        self.period = check_positive("period", period)
        self.t0 = float(t0)
        if not math.isfinite(self.t0):
            raise NonPhysicalError(f"t0: expected a finite time, got {t0!r}", name="t0",
                                   expected="finite", got=t0)
        self.reset()

    def reset(self) -> None:
        """Back to sample 0."""
        self.k = 0
        self.taken = 0
        self.skipped = 0

    def time(self, k: int) -> float:
        """t_k = t0 + k T [s]."""
        return self.t0 + k * self.period

    def due(self, t: float) -> bool:
        """True when sample ``k`` is due at time t [s]."""
        return t >= self.time(self.k) - _TIME_TOL * self.period

    def take(self, t: float) -> float:
        """The instant t_k of the latest sample due at time t [s] (call only when :meth:`due`);
        the counter moves past it."""
        latest = math.floor((t - self.t0) / self.period + _TIME_TOL)
        if latest > self.k:
            self.skipped += latest - self.k
            self.k = latest
        tk = self.time(self.k)
        self.k += 1
        self.taken += 1
        return tk


class ZeroOrderHold:
    """A law sampled every ``period`` and held, switched ``delay`` after each sample.

    Parameters
    ----------
    law: ``law(t_k, *measurement) -> command`` (any array shape), evaluated at the sample
        instants t_k = t0 + k T with the measurement passed to :meth:`latch` at t_k.
    period: T [s] (> 0).
    delay: computation delay d [s] (>= 0): the command of sample k acts on
        [t_k + d, t_{k+1} + d).
    initial: the command held before the first one takes effect (default: zeros shaped like
        the first command; with d = 0 the first command acts from t0).
    t0: time of sample 0 [s].

    Use: call :meth:`latch` (t, *measurement) at the start of every integrator step; call the
    object (t, ...) for the held command. ``ticks`` counts the law evaluations.
    """

    def __init__(self, law: Callable[..., Any], period: float, delay: float = 0.0,
                 initial: Any = None, t0: float = 0.0) -> None:
        if not callable(law):
            raise NonPhysicalError(f"law: expected a callable, got {type(law).__name__}",
                                   name="law", expected="callable", got=type(law).__name__)
        self.law = law
        self.clock = SampleClock(period, t0)
        d = float(delay)
        if not (math.isfinite(d) and d >= 0.0):
            raise NonPhysicalError(f"delay: expected a finite delay >= 0 s, got {delay!r}",
                                   name="delay", expected=">= 0", got=delay)
        self.delay = d
        self._initial = None if initial is None else np.array(initial, dtype=float)
        self.reset()

    @property
    def period(self) -> float:
        return self.clock.period

    @property
    def ticks(self) -> int:
        """Number of law evaluations so far."""
        return self.clock.taken

    def reset(self) -> None:
        """Forget the held and queued commands (a new run from t0)."""
        self.clock.reset()
        self._queue: deque[tuple[float, Any]] = deque()
        self.held = None if self._initial is None else self._initial.copy()
        self.last_sample_time: float | None = None

    def latch(self, t: float, *measurement: Any) -> None:
        """Sample the law if a sample is due at t [s], then switch to every queued command whose
        application time t_k + d has come."""
        if self.clock.due(t):
            tk = self.clock.take(t)
            cmd = self.law(tk, *measurement)
            self.last_sample_time = tk
            if self.held is None and self.delay > 0.0:
                self.held = np.zeros_like(np.asarray(cmd, dtype=float))
            self._queue.append((tk + self.delay, cmd))
        tol = _TIME_TOL * self.clock.period
        while self._queue and t >= self._queue[0][0] - tol:
            self.held = self._queue.popleft()[1]

    def __call__(self, t: float, *args: Any) -> Any:
        """The held command (the arguments are ignored: the command changes only in
        :meth:`latch`)."""
        if self.held is None:
            raise NonPhysicalError("ZeroOrderHold: no command yet: call latch(t, ...) at the "
                                   "start of the first step", name="held",
                                   expected="latch before use", got=None)
        return self.held
