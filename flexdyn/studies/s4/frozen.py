"""Group ``frozen_vs_varying`` of the S4 study: one prescribed manoeuvre through the full
configuration-dependent model of the two-link arm and through the model frozen at the initial
configuration (:mod:`flexdyn.studies.s4.prescribed`: "frozen" = the elastic equations' mass
blocks M_ee = B_ff, M_er = B_fa and the stiffness K taken at nu0 = (theta(0), 0), velocity
terms dropped, driven by the prescribed joint accelerations).

Joints prescribed, gravity off, no structural damping: both links flexible with
``s4.prescribed_modes`` assumed modes each; the joint angles go from ``s4.frozen_theta_start``
to ``s4.frozen_theta_goal`` along quintics of ``s4.frozen_move_time`` and are then held for
``s4.fit_periods`` periods of the lower of the two first locked frequencies (initial, final),
RK4 at ``s4.prescribed_dt`` or below (:func:`~flexdyn.studies.s4.prescribed.stable_step`).
After the move a sum of damped sinusoids is fitted to the last link's tip deflection
(:func:`~flexdyn.studies.s4.prescribed.fit_sinusoids`, at least ten periods of the lowest
fitted frequency): the full model vibrates at the locked-joint frequencies of the FINAL
configuration, the frozen one at those of the INITIAL configuration.

Variants: ``full``, ``frozen``. Metrics: ``f_post_hz`` (lowest fitted frequency),
``f_post2_hz`` (next, None if not fitted), ``f_locked_hz`` and ``f_locked2_hz`` (the first two
locked frequencies of the configuration the model vibrates about:
:func:`flexdyn.flexarm.frequencies`), ``f_post_rel_err``, ``fit_periods`` (record length in
periods of f_post_hz), ``residual_amplitude_m`` (fitted amplitude of the lowest component at
the end of the move), ``residual_peak_m``, ``tip_deflection_max_m``, ``joint_torque_peak_nm``,
``energy_balance_rel``, ``wall_time_s``, ``realtime_factor``, and after both ran
``tip_diff_rms_m`` / ``tip_diff_max_m`` (full against frozen, the last link's tip deflection,
the whole record). Channels: ``theta``, ``tau``, ``delta``, ``tip_deflection``, energies.
"""

from __future__ import annotations

import math
import time

import numpy as np

from flexdyn.scenario.loader import Scenario
from flexdyn.sim.result import SimulationResult

__all__ = ["VARIANTS", "at_least_ten", "case", "compare"]

VARIANTS: tuple[str, ...] = ("full", "frozen")
"""The variants of group ``frozen_vs_varying``."""


def at_least_ten(v: float) -> str | None:
    """Scenario check of ``s4.fit_periods``: None when v >= 10, else what is expected.

    Parameters
    ----------
    v : float
        The value [periods].
    """
    return None if v >= 10.0 else ">= 10 periods (the sinusoid fits need ten)"


def case(scenario: Scenario, variant: str) -> SimulationResult:
    """One case of group ``frozen_vs_varying`` (module docstring).

    Parameters
    ----------
    scenario : Scenario
        An ``s4-study`` scenario (keys ``s4.*``).
    variant : str
        ``"full"`` or ``"frozen"``.
    """
    from flexdyn.control.trajectories import PointToPoint
    from flexdyn.flexarm import FlexArm, frequencies, read_skeleton
    from flexdyn.flexarm.closed_form import ClosedFormArm
    from flexdyn.studies.s4.prescribed import (
        fit_sinusoids,
        prescribed_motion,
        prescribed_result,
        stable_step,
    )

    cfg = scenario.data["s4"]
    sk = read_skeleton(cfg["urdf"])
    arm = FlexArm(sk, list(range(len(sk.links))), method="amm",
                  n_modes=cfg["prescribed_modes"], gravity=None)
    cf = ClosedFormArm(arm)
    th0 = np.array(cfg["frozen_theta_start"], float)
    th1 = np.array(cfg["frozen_theta_goal"], float)
    T = cfg["frozen_move_time"]
    f_init = frequencies(arm, th0, n=2)
    f_final = frequencies(arm, th1, n=2)
    hold = cfg["fit_periods"] / min(f_init[0], f_final[0])
    sig = [PointToPoint(0.0, T, (float(a), 0.0, 0.0), (float(b), 0.0, 0.0), degree=5)
           for a, b in zip(th0, th1, strict=True)]
    dt, every = stable_step(cf, th0, cfg["prescribed_dt"])
    t0 = time.perf_counter()
    run = prescribed_motion(cf, sig, T + hold, dt, output_every=every,
                            frozen=variant == "frozen")
    wall = time.perf_counter() - t0
    res = prescribed_result(run, T)
    after = run.t >= T
    fit = fit_sinusoids(run.t[after], run.tip_deflection[after, -1], 2 * cfg["prescribed_modes"])
    ref = f_init if variant == "frozen" else f_final
    res.metrics.update({
        "f_post_hz": float(fit.frequencies_hz[0]),
        "f_post2_hz": float(fit.frequencies_hz[1]) if fit.frequencies_hz.size > 1 else None,
        "f_locked_hz": float(ref[0]), "f_locked2_hz": float(ref[1]),
        "f_post_rel_err": float(fit.frequencies_hz[0] / ref[0] - 1.0),
        "fit_periods": fit.periods,
        "residual_amplitude_m": float(fit.amplitudes[0]),
        "f_initial_locked_hz": float(f_init[0]), "f_final_locked_hz": float(f_final[0]),
        "modes_per_link": int(cfg["prescribed_modes"]), "dt_s": dt,
        "model": variant, "wall_time_s": wall,
        "realtime_factor": float(run.t[-1]) / wall if wall > 0 else None})
    return res


def compare(results: dict[str, SimulationResult]) -> None:
    """``tip_diff_rms_m`` and ``tip_diff_max_m`` of both ``frozen_vs_varying`` cases: the
    last link's tip deflection of the full model minus the frozen one's, over the common
    record (both sample the same times).

    Parameters
    ----------
    results : dict of str to SimulationResult
        The study's cases so far (updated in place).
    """
    full = results.get("frozen_vs_varying/full")
    frozen = results.get("frozen_vs_varying/frozen")
    if full is None or frozen is None:
        return
    n = min(full.t.size, frozen.t.size)
    if not np.allclose(full.t[:n], frozen.t[:n], rtol=0.0, atol=1e-9):
        return
    d = full.channels["tip_deflection"][:n, -1] - frozen.channels["tip_deflection"][:n, -1]
    for r in (full, frozen):
        r.metrics["tip_diff_rms_m"] = float(math.sqrt(float(np.mean(d * d))))
        r.metrics["tip_diff_max_m"] = float(np.max(np.abs(d)))
