"""The shared run metrics, each defined once: every scenario kind and study computes
``settle_time_s``, ``vibration_suppressed_time_s``, ``energy_balance_rel``, ``rms`` and peak
values through these functions, so a metric name means the same thing wherever it appears.

Definitions
-----------
settle time (``settle_time_s``): for a non-negative error signal e(t_i) (a norm, or an absolute
value) the time after which e stays within ``fraction`` (default 2 %) of its largest value: the
last downward crossing of the band, linearly interpolated between the two samples around it;
t[0] when e never leaves the band; None when the last sample is still outside (the run ended
before the signal settled). The 2 % band is the classical settling criterion of a step response
(Ogata, *Modern Control Engineering*, 5th ed., 2010, sec. 5-3).

vibration suppression time (``vibration_suppressed_time_s``): the settle time of a vibration
amplitude (the same definition, applied to |amplitude|).

energy balance (``energy_balance_rel``): max_t |E(t) - E(0) - W_in(t) + W_diss(t)| / E_scale with
E = T + V the stored energy, W_in the work of the inputs, W_diss the dissipated energy (all
integrated as states of their own) and E_scale = max(max |T|, max |W_in|, max |W_diss|); None
when E_scale vanishes (nothing moves) or sits at round-off of E.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from flexdyn.errors import ShapeError

__all__ = ["energy_balance_rel", "rms", "settle_time", "suppressed_time"]


def settle_time(t: ArrayLike, err: ArrayLike, fraction: float = 0.02) -> float | None:
    """Settle time [s] of the error ``err`` (N,) sampled at ``t`` (N,) [s] (module docstring):
    interpolated last crossing of the band fraction * max|err|; t[0] if always inside; None if
    the last sample is outside."""
    tt = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(err, dtype=float))
    if tt.shape != e.shape or tt.ndim != 1 or tt.size == 0:
        raise ShapeError(f"settle_time: expected t and err of one shape (N,), got {tt.shape} "
                         f"and {e.shape}", name="err", expected=tt.shape, got=e.shape)
    thr = fraction * float(np.max(e))
    above = np.flatnonzero(e > thr)
    if above.size == 0:
        return float(tt[0])
    k = int(above[-1])
    if k == e.size - 1:
        return None
    return float(tt[k] + (e[k] - thr) / (e[k] - e[k + 1]) * (tt[k + 1] - tt[k]))


def suppressed_time(t: ArrayLike, amplitude: ArrayLike, fraction: float = 0.02) -> float | None:
    """Vibration suppression time [s]: :func:`settle_time` of |amplitude| (N,)."""
    return settle_time(t, amplitude, fraction)


def rms(x: ArrayLike, axis: int | None = 0) -> np.ndarray | float:
    """Root mean square over samples (axis 0 by default)."""
    a = np.asarray(x, dtype=float)
    out = np.sqrt(np.mean(a * a, axis=axis))
    return float(out) if np.ndim(out) == 0 else out


def energy_balance_rel(kinetic: ArrayLike, potential: ArrayLike, work_in: ArrayLike,
                       work_diss: ArrayLike) -> float | None:
    """Relative energy-balance error (module docstring); arrays of shape (N,) [J]."""
    T = np.asarray(kinetic, dtype=float)
    E = T + np.asarray(potential, dtype=float)
    win = np.asarray(work_in, dtype=float)
    wd = np.asarray(work_diss, dtype=float)
    scale = max(float(np.max(np.abs(T))), float(np.max(np.abs(win))),
                float(np.max(np.abs(wd))))
    if scale == 0.0 or scale <= 1e3 * np.finfo(float).eps * float(np.max(np.abs(E))):
        return None
    err = E - E[0] - win + wd
    return float(np.max(np.abs(err)) / scale)
