"""Integrate a system and package the run as a :class:`~flexdyn.sim.result.SimulationResult`
with the common metrics (``energy_balance_rel``, ``wall_time_s``, ``realtime_factor``,
``simulated_time_s``, ``compile_time_s``, the integrator's counters and the system's own
metrics); streamed runs are reduced chunk by chunk. Used by every scenario kind and by
:func:`flexdyn.simulate`."""

from __future__ import annotations

from typing import Any

import numpy as np

from flexdyn.errors import SimulationDivergedError
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.sim.result import ENERGY_CHANNELS, SimulationResult

__all__ = ["PLOT_SAMPLES", "simulate_system"]

# samples kept for the plots of a case streamed without keeping its rows in memory
PLOT_SAMPLES = 20_000


def simulate_system(system: Any, x0: np.ndarray, settings: IntegratorSettings,
                    progress: bool | None = None, integrator: Any = None,
                    peaks: tuple[str, ...] = ()) -> SimulationResult:
    """Integrate and package a :class:`SimulationResult` with the common metrics
    (``energy_balance_rel``, ``wall_time_s`` and ``realtime_factor`` without numba
    compilation, ``simulated_time_s``, and the system's own). On divergence (or a failure
    after samples were recorded) the partial result (status ``diverged`` / ``failed``,
    ``diverged_at_s``) is attached to the raised error as ``result``. ``integrator``: a
    replacement for :func:`flexdyn.sim.integrators.integrate` with its signature and contract
    (e.g. a compiled closed loop producing the same trajectory).

    When the trajectory was streamed without keeping its rows (inside
    :func:`flexdyn.sim.integrators.bounded_memory`), the metrics are reduced chunk by chunk:
    the energy balance exactly, the system's ``metrics`` as the maximum of its value on each
    chunk (valid for peak metrics only, which the caller vouches for), and ``peaks`` adds
    ``max_abs[CHANNEL]`` for each named channel; ``t``/``channels`` are then a thinned copy
    (at most :data:`PLOT_SAMPLES` rows, last sample included) and ``result.stream`` the store.
    """
    try:
        traj = (integrate if integrator is None else integrator)(system, x0, settings,
                                                                 progress=progress)
        status, message, err = "ok", "", None
    except SimulationDivergedError as exc:
        traj, message, err = exc.trajectory, str(exc), exc
        status = getattr(exc, "status", "diverged")
    peak: dict[str, float] = {}
    if traj.streamed:
        t, chans, reduced, peak = _reduce_stream(system, traj.store, peaks)
        result = SimulationResult(t=t, channels=chans, units=dict(system.units),
                                  status=status, message=message, stream=traj.store)
        result.metrics["energy_balance_rel"] = reduced.pop("energy_balance_rel")
        result.metrics.update(reduced)
        t_first, t_last = float(t[0]), float(t[-1])
    else:
        t, _, chans = traj.arrays()
        result = SimulationResult(t=t, channels=chans, units=dict(system.units),
                                  status=status, message=message)
        result.metrics["energy_balance_rel"] = result.energy_balance_rel()
        if hasattr(system, "metrics"):
            result.metrics.update(system.metrics(chans))
        for k in peaks:
            if k in chans:
                peak[k] = float(np.max(np.abs(chans[k]))) if len(t) else None
        t_first, t_last = (float(t[0]), float(t[-1])) if len(t) else (0.0, 0.0)
    result.peaks = peak  # type: ignore[attr-defined]
    simulated = t_last - t_first
    result.metrics["wall_time_s"] = traj.wall_time_s
    result.metrics["realtime_factor"] = (simulated / traj.wall_time_s
                                         if traj.wall_time_s > 0 else None)
    result.metrics["simulated_time_s"] = simulated
    result.metrics["compile_time_s"] = getattr(traj, "compile_time_s", 0.0)
    for k in ("rhs_calls", "rhs_calls_per_step", "jacobian_evals", "newton_iterations_mean",
              "linearizations", "fused_steps"):
        if k in traj.stats:
            result.metrics[k] = traj.stats[k]
    result.path = ("compiled" if traj.stats.get("compiled_loop") or traj.stats.get("fused_steps")
                   else "reference")  # type: ignore[attr-defined]
    if err is not None:
        result.metrics["diverged_at_s"] = float(getattr(err, "t", t_last))
        err.result = result
        raise err
    return result


def _reduce_stream(system: Any, store: Any, peaks: tuple[str, ...]
                   ) -> tuple[np.ndarray, dict, dict, dict]:
    """(thinned t, thinned channels, metrics, peaks) of a streamed case, chunk by chunk."""
    stride = max(1, -(-store.n_rows // PLOT_SAMPLES))
    ts, parts = [], {}
    e0 = None
    k_max = w_max = d_max = e_max = err_max = 0.0
    has_energy = True
    metric_max: dict[str, Any] = {}
    peak: dict[str, float] = {}
    offset = 0
    last: dict[str, np.ndarray] = {}
    for c in store.chunks():
        n = len(c["t"])
        sel = np.arange((-offset) % stride, n, stride)
        ts.append(c["t"][sel])
        for k, v in c.items():
            if k not in ("t", "_state"):
                parts.setdefault(k, []).append(v[sel])
                last[k] = v[-1:]
        last["t"] = c["t"][-1:]
        offset += n
        if has_energy and all(k in c for k in ENERGY_CHANNELS):
            E = c["kinetic_energy"] + c["potential_energy"]
            if e0 is None:
                e0 = float(E[0])
            k_max = max(k_max, float(np.max(np.abs(c["kinetic_energy"]))))
            w_max = max(w_max, float(np.max(np.abs(c["work_in"]))))
            d_max = max(d_max, float(np.max(np.abs(c["work_diss"]))))
            e_max = max(e_max, float(np.max(np.abs(E))))
            err_max = max(err_max, float(np.max(np.abs(E - e0 - c["work_in"]
                                                       + c["work_diss"]))))
        else:
            has_energy = False
        if hasattr(system, "metrics"):
            for k, v in system.metrics({k: v for k, v in c.items()}).items():
                if v is not None and (metric_max.get(k) is None or v > metric_max[k]):
                    metric_max[k] = v
                else:
                    metric_max.setdefault(k, None)
        for k in peaks:
            if k in c:
                peak[k] = max(peak.get(k, 0.0), float(np.max(np.abs(c[k]))))
    t = np.concatenate(ts)
    chans = {k: np.concatenate(v) for k, v in parts.items()}
    if t[-1] != last["t"][0]:  # the last sample is always shown
        t = np.concatenate([t, last["t"]])
        chans = {k: np.concatenate([v, last[k]]) for k, v in chans.items()}
    scale = max(k_max, w_max, d_max)
    eb = (None if not has_energy or scale == 0.0
          or scale <= 1e3 * np.finfo(float).eps * e_max else err_max / scale)
    return t, chans, {"energy_balance_rel": eb, **metric_max}, peak
