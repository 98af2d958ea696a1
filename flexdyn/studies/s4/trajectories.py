"""Group ``trajectories`` of the S4 study: the joint torques a flexible arm needs to follow
cubic and quintic point-to-point moves, through its flexible dynamics (the inversion of
:mod:`flexdyn.flexarm.inversion` with the joint accelerations prescribed:
:func:`~flexdyn.studies.s4.prescribed.prescribed_motion`, full configuration-dependent model),
with their spectra and the residual vibration after the move.

Joints prescribed, gravity off, no structural damping, assumed modes; every case starts at rest
undeflected, moves for T and is then held for ``s4.fit_periods`` periods of the first
locked-joint frequency of the final configuration (RK4 at ``s4.prescribed_dt`` or below,
:func:`~flexdyn.studies.s4.prescribed.stable_step`).

Variants:

* ``{cubic,quintic}_{short,long}_m{1,2,3}``: the two-link arm of ``s4.urdf`` (both links
  flexible, 1, 2 or 3 modes per link) from ``s4.trajectory_start`` to ``s4.trajectory_goal``
  [rad] in ``s4.trajectory_short_time`` or ``s4.trajectory_long_time`` [s];
* ``single_cubic``, ``single_quintic``, ``single_quintic_long``: one flexible link on a hub
  whose angle is prescribed (the one-link URDF ``s4.single_link_urdf``, by default
  ``urdf/one_link_flexible.urdf``: link 1 of the two-link arm alone, free tip),
  ``s4.single_link_modes`` modes, a move of
  ``s4.single_link_move`` [rad] in ``s4.single_link_move_time`` [s] (``_long``:
  ``s4.single_link_long_time``, the rigid-limit check); the link is then a
  clamped-free beam and its residual tip vibration has the linear modal closed form
  a_1 = 4 L |Theta'(omega_1)| / (beta_1 L)^2
  (:func:`~flexdyn.studies.s4.prescribed.single_link_residual_amplitude`). The default
  0.1 s puts x = omega_1 T / 2 = 3.12 at 31 % below the cubic's first spectral null (4.49) and
  46 % below the quintic's (5.76): ``spectrum_null_distance_rel`` reports it.

The flexible torque approaches the rigid one only as 1 / (omega_1 T): a quintic's jerk jumps
to 60 Delta / T^3 at its ends and leaves a modal transient whose torque, relative to the rigid
peak, is about (Gamma_1^2 / J) 5.2 / x, x = omega_1 T / 2 (measured on the single link: 3.4 %
at T = 2 s, 1.7 % at 4 s). The two-link arm's first locked mode (1.35 to 1.5 Hz) would need
moves of minutes for 1 %; its ``_long`` cases report ``rigid_torque_diff_rel`` as found, and
the 1 % check runs on ``single_quintic_long`` (omega_1 = 62.5 rad/s).

Metrics: ``joint_torque_peak_nm`` (max |tau|), ``torque_rms_nm`` (the largest joint's rms
over the move) and per joint ``jointK_torque_rms_nm``, ``torque_fft_peak_hz`` (joint 1: the
highest non-zero bin of the numpy FFT of the whole record,
:func:`~flexdyn.studies.s4.prescribed.torque_spectrum`) and per joint
``jointK_torque_fft_peak_hz``, ``residual_amplitude_m`` (amplitude
at the end of the move of the lowest damped sinusoid fitted to the last link's tip
deflection), ``residual_peak_m``, ``tip_deflection_max_m``, ``f_post_hz`` (its frequency),
``f_torque_post_hz`` (the lowest frequency fitted to joint 1's torque after the move),
``f_locked_hz`` (first locked frequency of the final configuration,
:func:`flexdyn.flexarm.frequencies`), ``fit_periods``, ``rigid_torque_diff_rel`` (max |tau -
tau_rigid| over the move / max |tau_rigid|, tau_rigid the rigid arm's inverse dynamics from
the URDF through Pinocchio; one link: the rigid inertia about the joint) and
``rigid_torque_diff_rms_rel`` (rms ratio over the move),
``energy_balance_rel``, ``wall_time_s``, ``realtime_factor``; the ``_m2`` cases, when the
matching ``_m3`` ran, ``torque_change_3_modes_rel`` (rms over the move of tau_m3 - tau_m2 /
rms of tau_m3); single-link cases ``residual_amplitude_closed_form_m``,
``residual_amplitude_rel_err``, ``f_closed_form_hz``, ``spectrum_null_distance_rel``.
Channels: ``theta``, ``tau``, ``tau_rigid`` [N m], ``delta``, ``tip_deflection``, energies.
"""

from __future__ import annotations

import math
import time

import numpy as np

from flexdyn.errors import ScenarioError
from flexdyn.scenario.loader import Scenario
from flexdyn.sim.result import SimulationResult

__all__ = ["VARIANTS", "case", "compare"]

VARIANTS: tuple[str, ...] = tuple(
    f"{p}_{d}_m{m}" for p in ("cubic", "quintic") for d in ("short", "long") for m in (1, 2, 3)
) + ("single_cubic", "single_quintic", "single_quintic_long")
"""The variants of group ``trajectories``."""


def _rigid_torque(urdf: str, sk: object, t: np.ndarray, sig: list) -> np.ndarray:
    """The rigid arm's joint torques (N, nj) [N m] along the prescribed profile at the times
    t: Pinocchio's RNEA on the URDF (gravity along the joint axes: none in the plane); one
    joint: tau = (I_hub + izz + m x_c^2) theta'' about the axis (the skeleton's data)."""
    prof = np.array([[s(float(ti)) for s in sig] for ti in t])  # (N, nj, 3)
    if len(sig) == 1:
        lk = sk.links[0]  # type: ignore[attr-defined]
        inertia = lk.izz + lk.m * lk.com_x ** 2 + (lk.hub.izz if lk.hub is not None else 0.0)
        return inertia * prof[:, :, 2]
    from flexdyn.rigid.arm import inverse_dynamics
    from flexdyn.rigid.robots import load_arm

    arm = load_arm(urdf, gravity=(0.0, 0.0, -9.81))
    data = arm.create_data()
    return np.array([inverse_dynamics(arm, data, p[:, 0], p[:, 1], p[:, 2]) for p in prof])


def case(scenario: Scenario, variant: str) -> SimulationResult:
    """One case of group ``trajectories`` (module docstring).

    Parameters
    ----------
    scenario : Scenario
        An ``s4-study`` scenario (keys ``s4.*``).
    variant : str
        One of :data:`VARIANTS`.
    """
    from flexdyn.control.trajectories import PointToPoint
    from flexdyn.flexarm import FlexArm, frequencies, read_skeleton
    from flexdyn.flexarm.closed_form import ClosedFormArm
    from flexdyn.studies.s4.prescribed import (
        fit_sinusoids,
        prescribed_motion,
        prescribed_result,
        single_link_residual_amplitude,
        spectrum_nulls,
        stable_step,
        torque_spectrum,
    )

    cfg = scenario.data["s4"]
    single = variant.startswith("single_")
    if single:
        profile = variant.split("_")[1]
        urdf, modes = cfg["single_link_urdf"], cfg["single_link_modes"]
        T = cfg["single_link_long_time" if variant.endswith("_long") else
                "single_link_move_time"]
        th0 = np.zeros(1)
        th1 = np.array([cfg["single_link_move"]], float)
    else:
        profile, duration, m = variant.split("_")
        urdf, modes = cfg["urdf"], int(m[1:])
        T = cfg[f"trajectory_{duration}_time"]
        th0 = np.array(cfg["trajectory_start"], float)
        th1 = np.array(cfg["trajectory_goal"], float)
    degree = 3 if profile == "cubic" else 5
    sk = read_skeleton(urdf)
    if len(th0) != len(sk.links):
        raise ScenarioError(f"{scenario.path}: s4.trajectory_start: expected {len(sk.links)} "
                            f"joint angles for {urdf!r}, got {len(th0)}",
                            file=str(scenario.path), key="s4.trajectory_start",
                            expected=len(sk.links), got=len(th0))
    arm = FlexArm(sk, list(range(len(sk.links))), method="amm", n_modes=modes, gravity=None)
    cf = ClosedFormArm(arm)
    f_final = frequencies(arm, th1, n=1)
    hold = cfg["fit_periods"] / f_final[0]
    sig = [PointToPoint(0.0, T, (float(a), 0.0, 0.0), (float(b), 0.0, 0.0), degree=degree)
           for a, b in zip(th0, th1, strict=True)]
    dt, every = stable_step(cf, th0, cfg["prescribed_dt"])
    if abs(T / dt - round(T / dt)) > 1e-9 * T / dt:  # a cubic's jumps on step boundaries
        dt = T / math.ceil(T / dt)
    t0 = time.perf_counter()
    run = prescribed_motion(cf, sig, T + hold, dt, output_every=every)
    wall = time.perf_counter() - t0
    res = prescribed_result(run, T)
    tau_r = _rigid_torque(urdf, sk, run.t, sig)
    res.channels["tau_rigid"] = tau_r
    res.units["tau_rigid"] = "N m"
    move = run.t <= T
    after = run.t >= T
    rms_j = np.sqrt(np.mean(run.tau[move] ** 2, axis=0))
    f_sp, amp = torque_spectrum(run.t, run.tau)
    tip = fit_sinusoids(run.t[after], run.tip_deflection[after, -1], len(sk.links) * modes)
    trq = fit_sinusoids(run.t[after], run.tau[after, 0], len(sk.links) * modes)
    dr = run.tau[move] - tau_r[move]
    res.metrics.update({
        "torque_rms_nm": float(np.max(rms_j)),
        "torque_fft_peak_hz": float(f_sp[1:][np.argmax(amp[1:, 0])]),
        "residual_amplitude_m": float(tip.amplitudes[0]),
        "f_post_hz": float(tip.frequencies_hz[0]),
        "f_torque_post_hz": float(trq.frequencies_hz[0]),
        "f_locked_hz": float(f_final[0]), "fit_periods": tip.periods,
        "rigid_torque_diff_rel": float(np.max(np.abs(dr)) / np.max(np.abs(tau_r[move]))),
        "rigid_torque_diff_rms_rel": float(np.sqrt(np.mean(dr * dr))
                                           / np.sqrt(np.mean(tau_r[move] ** 2))),
        "move_time_s": float(T), "profile": profile, "modes_per_link": int(modes),
        "dt_s": dt, "wall_time_s": wall,
        "realtime_factor": float(run.t[-1]) / wall if wall > 0 else None})
    for j in range(amp.shape[1]):
        res.metrics[f"joint{j + 1}_torque_rms_nm"] = float(rms_j[j])
        res.metrics[f"joint{j + 1}_torque_fft_peak_hz"] = float(f_sp[1:][np.argmax(amp[1:, j])])
    if single:
        beam = sk.links[0].beam
        a1, w1 = single_link_residual_amplitude(degree, float(th1[0] - th0[0]), T,
                                                beam.length, beam.EIz, beam.rhoA)
        x = 0.5 * w1 * T
        res.metrics.update({
            "residual_amplitude_closed_form_m": a1, "f_closed_form_hz": w1 / (2 * math.pi),
            "residual_amplitude_rel_err": float(tip.amplitudes[0]) / a1 - 1.0,
            "spectrum_null_distance_rel": float(np.min(np.abs(x / spectrum_nulls(degree, 8)
                                                              - 1.0)))})
    return res


def compare(results: dict[str, SimulationResult]) -> None:
    """``torque_change_3_modes_rel`` of every ``trajectories/*_m2`` case whose ``_m3`` ran:
    rms over the move of the torque difference / rms of the 3-mode torque (both joints;
    the records are compared at the 3-mode run's samples, the 2-mode torque interpolated).

    Parameters
    ----------
    results : dict of str to SimulationResult
        The study's cases so far (updated in place).
    """
    for c, r2 in results.items():
        if not (c.startswith("trajectories/") and c.endswith("_m2")):
            continue
        r3 = results.get(c[:-1] + "3")
        if r3 is None:
            continue
        T = r3.metrics["move_time_s"]
        move = r3.t <= T
        t3 = r3.t[move]
        tau3 = r3.channels["tau"][move]
        tau2 = np.column_stack([np.interp(t3, r2.t, r2.channels["tau"][:, j])
                                for j in range(tau3.shape[1])])
        d = tau3 - tau2
        r2.metrics["torque_change_3_modes_rel"] = float(np.sqrt(np.mean(d * d))
                                                        / np.sqrt(np.mean(tau3 * tau3)))
