"""Study S1 (kind ``"s1-study"``): the two-link laboratory arm of S1 (Table 4, urdf/s1_arm.urdf)
tracking the jerk chaotic reference under the composite dynamic-surface + backstepping law
(SEEDS.md S1).

Plant
-----
``plant = "closed_form"`` (default): the closed-form minimal-coordinate model of the SAME
:class:`~flexdyn.flexarm.FlexArm` (:mod:`flexdyn.flexarm.closed_form`, De Luca & Siciliano 1991;
B, H equal to the assembly's null-space terms to round-off, closed-loop trajectories to 1e-8 rad:
tests/test_flexarm_closed_form.py), RK4 with step ``simulation.dt`` under the held torque,
the controller compiled (:class:`CompiledCompositeTick`, the same equations as
:meth:`CompositeActuation.update`, equal torques to round-off: tests). ``full_model_duration`` > 0
re-runs the same closed loop on the full assembly model (:class:`~flexdyn.flexarm.FlexArmSystem`,
RK4 with projection; controller model terms from the closed-form model) and reports
``full_model_*`` metrics beside the closed-form ones (shipped scenario: the whole 20 s; measured
max |theta_full - theta_cf| = 5.2e-7 rad (link_nominal), 2.0e-6 rad (link_heavy) over 20 s
at ei_scale = 5; 4.4e-8, 1.9e-7 rad at ei_scale = 1).
``plant = "assembly"``: the assembly model only. Horizontal plane (no gravity), two readings of
Table 4 documented in urdf/s1_arm.urdf:

* ``link_*`` (flexible LINKS, rigid joints): both links Euler-Bernoulli beams, assumed modes
  with the clamped-mass boundary conditions of what each link carries, ``n_modes`` per link
  (S1: 2, so delta in R^4), optional modal damping ``modal_damping_ratio`` (S1's D; Table 4
  gives none). ``hub_rotors = "joint"`` (shipped): Jeq_i is a gear-reflected rotor on the
  joint rate (FlexArm docstring; 1/2 Jeq_i thetadot_i^2, Spong's simplification, the same as the
  motors of the joint reading); ``"link"``: the URDF hub turning with link i's frame, which
  makes the joint-2 torque react on link 1's tip slope: joint 2's high-frequency inertia
  1 / (B^-1)_22 is then 2.3e-5 kg m^2 instead of ~Jeq2 = 6.4e-3, and even the DSC alone is
  unstable under the 1 kHz zero-order hold (largest |z| = 3.6 of the sampled loop at
  theta = (0.1, 0.1), a Nyquist-frequency mode; 0.99998 with ``"joint"``:
  :func:`closed_loop_eigenvalues`). Beq as rigid-joint viscous damping (S1's Dr) only with
  ``link_joint_damping = true``: the joint-2 damper then acts between link 1's elastic tip
  slope and link 2, a real mode at -6.4e4 1/s that RK4 resolves only below dt = 43 us; off by
  default (the slow law cancels Dr thetad anyway).
* ``joint_*`` (flexible JOINTS, rigid links): FlexibleJoint(stiffness = Ks_i, gear_ratio = N_i,
  motor_damping = Beq_i), the hub inertia Jeq_i moved to the motor side (Spong's model).

``*_nominal`` carry the 0.145 kg payload, ``*_heavy`` 0.3 kg (``payload_heavy``).

Controller (:mod:`flexdyn.control.dynamic_surface`; joint reading with ``joint_law = "dsc4"``:
:class:`FlexJointDSC`, below), sampled every ``control_dt`` with a zero-order hold:
tau = tau_s + tau_f, tau_s the dynamic surface control of the slow model (gains k1, k2, filter
tau1). Link reading with ``fast_law = "lqr"`` (shipped): tau_f the sampled fast LQR
(:class:`~flexdyn.control.dynamic_surface.FastLQR`, weights ``lqr_q``, ``lqr_r``, gain schedule
``lqr_grid``; "Link fast law" below). ``fast_law = "backstepping"`` (the schema default, and
always in the joint reading with ``joint_law = "s1"``): tau_f S1's backstepping on the fast
model (k1b, k2b in stretched time s = t / sqrt(eps):
physical rates k / sqrt(eps); ``fast_modes = "lowest"`` (shipped): the law on the n lowest
fast modes (modal truncation, square input matrix W B21, W the left modal vectors of B22 Ks);
``"all"``: S1's B21^+ least-squares law on all m modes; ``"none"``: DSC alone). The controller
sees the model through a small adapter to the
:class:`~flexdyn.control.dynamic_surface.SingularPerturbationModel` protocol:

* :class:`FlexibleLinkModel` (link reading): S1's coordinates are the arm's own nu = (theta, delta)
  (joint angles, modal amplitudes); B, H from the closed-form model (or
  :func:`~flexdyn.flexarm.flexible_arm_terms` without one), evaluated once per sample on the
  manifold delta = 0 and cached, K, D the modal blocks, Dr = diag(Beq) (0 unless
  link_joint_damping).
* :class:`FlexibleJointModel` (joint reading; Spong, "Modeling and control of elastic joint robots",
  J. Dyn. Sys. Meas. Control 109, 1987, and the singular-perturbation composite of Spong,
  Khorasani & Kokotovic, IEEE J. Robot. Autom. 3(4), 1987): S1's "theta" is the actuated MOTOR
  angle q_m (link side), S1's "delta" the joint deflection delta = theta_link - q_m. With
  nu_arm = (theta_link, q_m) = P (q_m, delta), P = [[I, I], [I, 0]], the S1-form terms are
  B = P^T B_arm P, H = P^T H_arm, K = diag(Ks), D = diag(c) (transmission damping, 0 here),
  Dr = diag(Beq) (motor damping), and the input P^T E tau = (tau, 0) acts on the theta rows as
  S1's form requires. The fast law acts on (delta - delta_bar) / eps with B21 square (2 x 2).
  The slow law tracks the reference with the motor angles; the reported joint error is that of
  the LINK angles theta_link = q_m + delta (what the arm does).

Gains (S1's print is garbled; SEEDS.md): slow k1 = 10 I2, k2 = 7 I2 (the reading whose ideal
error dynamics e'' + 17 e' + 70 e = 0 settle fastest, 0.72 s to 2 % from rest), fast
k1b = 10 I, k2b = 5 I, kept as S1 gives them. Filter: ``tau1`` (S1 gives none) = 2 ms: pole
500 1/s (6x below the 1 kHz Nyquist rate 3142 rad/s), DSC residual tau1 sup|x2_bar'| / k1 ~
0.4 mrad, under the 2 % band (2.8 mrad) of the 0.141 rad initial error; with 5 ms the DSC-alone
run keeps 3.1 mrad peaks after 5 s and settles only at 13.5 s (2 ms: 0.93 s).

Diagnosis of the settling acceptance, first pass (URDF EI, ``ei_scale = 1``, otherwise the
shipped settings;
:func:`closed_loop_eigenvalues` at theta = (0.1, 0.1), s = log(z) / control_dt):

* Link reading, eps = 5.2e-3 but NO time-scale separation: the fast model's (joints free)
  frequencies are 17.7, 98.9, 330, 891 rad/s and the joints-locked first mode 12.0 rad/s (heavy:
  15.7 and 8.7 rad/s), against slow-loop poles at 7 and 10 1/s. The closed loop keeps a
  lightly damped pole pair (the first link mode under the joint loops) at -2.6 +- 9.3j 1/s
  with either fast law (all, lowest) and at -2.7 +- 11.6j 1/s without one: no fast law
  moves it.
* The fast subsystem is nearly uncontrollable from joint 1 (hub Jeq1 = 0.17 kg m^2): singular
  values of W B21 for the two lowest modes 8.5 and 0.30 (condition 28). Backstepping inverts
  it, with z1 = (delta - delta_bar) / eps: manifold errors of 1e-5 become torques of ~0.5 N m.
  Measured over 20 s: S1's B21^+ law ("all") DIVERGES at 0.33 s (the 891 rad/s mode, 0.89 rad
  per sample, is cancelled through B21^+: sampled-loop |z| = 1.019); the lowest-mode law
  ("lowest", shipped) is stable (|z| = 0.99999) but its fast torque (55 N m at the start, ~0.6
  N m later) disturbs joint 2 (Br22 = 0.013 kg m^2): settle_time_s 19.7 s; the DSC alone
  (metric ``slow_only_settle_time_s``) settles at 0.93 s (nominal) / 13.6 s (heavy). A
  damped-least-squares inverse of W B21 (rho = 0.1) still leaves 4.6 mrad late peaks.
  S1's fast law with S1's gains does not work on this plant; the fast law is the culprit.
* Joint reading, eps = 1 / Ks2 = 0.4: the "fast" law's physical rates k1b / sqrt(eps) = 15.8,
  k2b / sqrt(eps) = 7.9 1/s are SLOWER than the slow loop (7, 10 1/s); the sampled composite
  has an unstable pair at +0.52 +- 8.2j 1/s and diverges at 3.2 s (nominal) / 3.5 s (heavy).
  The DSC alone is stable (|z| = 0.99983) but the motor angle tracks the reference, and the
  link lags it by the quasi-static deflection K^-1 tau (~20 mrad on joint 2): never within
  2.8 mrad. S1's composite with S1's gains cannot work with Table 4's Ks2 = 2.5 N m/rad
  (the shipped joint law is FlexJointDSC: second pass below).

Settling study of the link EI and of the fast law (second pass; closed-form plant, 20 s runs,
link_nominal unless said; eigenvalues of :func:`closed_loop_eigenvalues` at theta = (0.1, 0.1),
"continuous" = control_dt = sim_dt = 1e-5 s, the fast law then effectively evaluated at every
instant as S1's continuous-time law is):

* EI scaling (``ei_scale``; the masses stay Table 4's, so every elastic frequency scales EXACTLY
  as sqrt(ei_scale) and eps as 1 / ei_scale). Shipped ``ei_scale = 5`` (EI 3.0 / 1.5 N m^2):
  locked first mode 26.8 rad/s (heavy 19.5), fast model (joints free) 39.6, 221, 738, 1993
  rad/s, eps = 1.04e-3 (heavy 1.57e-3); slow closed-loop poles -6.3 .. -6.8 1/s: a real
  separation (x1: the slow pair stays at -2.6 +- 9.3j). x10 puts the highest mode (2818 rad/s)
  at RK4's 1 ms stability limit (2.83 / dt): the DSC alone then settles at 1.31 s at dt = 1 ms
  but 0.722 s at dt = 0.5 ms; x30 / x100 need dt <= 0.2 / 0.1 ms (realtime factor 5 / 3).
* DSC alone (``slow_only_settle_time_s``, the same code path, tau_f = 0): 0.723 s (heavy 0.726 s)
  against settle_time_ideal_s = 0.719 s at x5, 1 ms; 0.722 (x10, 0.5 ms), 0.721 (x30, 0.2 ms),
  0.721 s (x100, 0.1 ms): within 1.0 s and 1 % of ideal for every EI with a separation.
* S1's fast law with S1's gains does NOT settle at any EI: ``fast_modes = "lowest"``
  settle_time_s 15.8 s (x5), 15.6 (x10), 13.4 (x30, 5 kHz), 13.4 s (x100, 10 kHz); heavy 15.9 s
  (x5). Reason, exact: in stretched time s = t / sqrt(eps) the fast subsystem (A_f = B22 eps K,
  B_f = B21) and the law are EI-INVARIANT (eps K and B do not depend on EI), so the fast torque
  is the same function of s at every EI: peak 55.2 N m (heavy 68.4) at x1, x5, x10, x30, x100
  alike, 37x the slow torque (1.5 N m), through (W B21)^-1 whose weak direction (singular value
  0.30 vs 8.5: joint 1 barely moves the link modes behind the 0.17 kg m^2 hub) is joint 2's
  (Br22 = 0.013 kg m^2): joint 2 is thrown 0.16 rad off between 0.5 and 1.0 s (x10), and
  manifold errors keep 2-3 mrad joint peaks up to 13-15 s. Modal damping 1 % changes nothing
  (15.7 s, x10). Continuous-time eigenvalues: "lowest" +0.011 (x5, 739 rad/s) .. +0.017 1/s
  (x30) on the uncontrolled third mode (spillover), "all" (S1's B21^+ on 4 modes with 2 inputs)
  +16.7 (x1), +16.1 (x5), +15 (x10), +7.5 1/s (x100) on the fourth mode: unstable in continuous
  time, not a sampling effect (tests/test_s1_study.py).
* Joint reading, shipped ``joint_law = "dsc4"`` (:class:`FlexJointDSC`; S1's composite stays
  available as ``"s1"`` and is re-run for the record: metrics ``s1_composite_*``). Why S1's
  structure cannot work here: the joint modes w_i = sqrt(Ks_i (1/Jm_i + 1/Ml_i)) = 29.2, 27.7
  rad/s at theta = (0.1, 0.1) are only ~3x the 7-10 1/s slow loop, and eps = 0.4 is not small.
  Corrective laws of the flexible-joint literature tried first (scratch study, 1 kHz, 20 s,
  joint_nominal): (a) DSC on the LINK angle with the rigid slow model and deflection-rate
  damping Kd_i = 2 zeta w_i Jm_i (6.96, 0.250 N m s/rad at zeta = 0.7): 12.7 mrad late link
  error (band 2.8 mrad), never settles; with a deflection servo kp K (delta - delta_bar), kp = 1
  .. 24: 15.4 .. 19.9 s. (b) DSC on the MOTOR angle with the quasi-static deflection
  compensated (theta_m,d = theta_d + K^-1 tau_l, tau_l the link torque along the reference):
  deflection error 1e-5 rad, but 12.5 mrad link error = the motor's own DSC error. Its cause,
  found by (c) the same with the spring torque fed forward (motor torque Jm a - K delta_d +
  B q_m'): 5.8 mrad slow errors that damping of (delta' - delta_d') does not change (zeta 0 ..
  0.7: 5.84 mrad) and that vanish at 10 kHz (settles 1.70 s): the zero-order hold of the
  motor-damping cancellation B q_m' (motor 2: B/Jm = 233 1/s, 0.23 per sample). With the exact
  ZOH inverse (FlexJointDSC docstring, g_2 = 1.12) (c) settles at 1.08 s (heavy 1.81 s): the
  residual is the link transient, which a feedforward along the REFERENCE cannot shape.
  Shipped: the DSC continued through the deflection chain (the link torque of the slow law's
  own acceleration delivered through the deflection x3_bar = -K^-1 tau_l, its derivatives by
  DSC filters as S1 does for the slow level), k1 = 10, k2 = 7, tau1 = 2 ms (S1's slow level),
  k3 = k4 = 50 1/s (5x the slow rates, ~1.8x the joint modes, 0.05 per sample), tau3 = 0.25 ms.
  Measured (20 s, closed-form plant): settle_time_s 0.7637 s (nominal), 0.7642 s (heavy) vs
  settle_time_ideal_s 0.7188 s (ratio 1.062, 1.063), late peaks 1.1 / 1.8 mrad, max torque
  9.6 N m (slow part), joint deflection <= 27.5 / 53.2 mrad. Sensitivity (nominal): k3 = k4 = 30
  / 100: 0.796 / 0.741 s (100: 24 N m peak torque); k3 = 50, k4 = 25: 0.789 s; tau3 = 2 / 1 /
  0.5 ms: 13.3 / 13.2 / 0.764 s (heavy at 0.5 ms: 13.2 s; the filter lag leaves ~3.8 mrad per ms
  of tau3: 7.5, 4.0, 2.1 mrad late peaks), tau3 = 0.25 ms is below control_dt, so the deflection
  filters act as one-sample differentiators of smooth virtual controls; without the ZOH damping
  inverse: 10.4 s (3.0 mrad late peaks).
* Joint reading with S1's composite structure and the link reading's fast LQR in place of the
  backstepping (third pass, scratch study; the shipped runner builds FastLQR for the link
  reading only): stable for r/q >= 0.01 (nominal) / 0.03 (heavy) but never settles, late link
  errors 20-22 mrad (nominal) / 38-39 mrad (heavy) for r = 0.01 .. 3: the motor angle settles
  (0.728 s), the link lags it by the quasi-static deflection delta_bar = K^-1 tau_l (O(eps),
  eps = 0.4), which a fast law driving delta - delta_bar to zero leaves in place. With the
  slow law fed the deflection-corrected motor reference and the ZOH damping inverse:
  nominal 0.68-0.84 s depending on r, heavy 1.50-1.72 s, limited by a slow pair (-2.5 +- 8.5j
  1/s heavy, mostly joint 2, the held-motor arm mode at 11.5 rad/s) whose real part stays in
  -2.2 .. -2.9 1/s for every stable LQR weighting and without a fast law: no time-scale
  separation, so no slow/fast composite reaches 0.83 s here; the full-order DSC does.

Link fast law (third pass; shipped ``fast_law = "lqr"``, ``lqr_r = 0.03``, ``lqr_q = 1``; the
DSC slow law unchanged; 20 s on the closed-form plant unless said):

* The mechanism that defeats S1's fast law is not its torque level alone. Scratch study (1 kHz):
  a purely dissipative fast law tau_f = -C y, y = B21^T B22^-1 deltad = -B_rr^-1 B_rf deltad
  (the joint rate the elastic motion induces, the collocated output of the fast model; V =
  elastic energy, V' = -y^T C y) with C = 0.3 I N m s/rad and fast torques of only 0.07 N m
  already leaves 4.7 mrad joint-2 peaks at ~13 s (settles 13.4 s). The reason: deltad
  is not a fast variable; it contains the RATE of the quasi-static deflection that the chaotic
  reference keeps changing, so any law on deltad feeds a slow torque into joint 2
  (Br22 = 0.013 kg m^2) that the slow law does not expect. Kokotovic et al.'s fast variable is
  z2 = sqrt(eps) (q' - q_bar'); S1 drops q_bar'. With the manifold rate removed (backward
  difference of the DSC's quasi-static deflection, FastLQR docstring) the damper on joint 2
  alone settles at 0.681 / 0.690 s (nominal / heavy, C = diag(0, 0.3)), 0.776 / 0.806 s
  (diag(0, 1)); joint 1 contributes nothing (diag(3, 0): 0.723 s, the DSC alone). A backward
  difference of S1's delta_bar itself (with the slow acceleration x2d' - k2 S2) settles at
  0.749 s but diverges at diag(0, 0.6) (heavy): one-sample-delayed joint acceleration
  feedback. The damper adds little damping (second mode -0.32 -> -0.80 1/s at diag(0, 0.3)).
* Why backstepping through B21^+ fails and a transpose-type law does not: B21 (4 x 2) has
  singular values 10.0 and 0.57 (nominal; heavy 13.8, 0.73), the weak direction almost exactly
  joint 1 (right singular vector (0.999, 0.041)): the 0.17 kg m^2 hub barely moves the link
  modes. B21^+ amplifies that direction by 1/0.57 and the law cancels the elastic stiffness to
  impose stretched-time rates k1b = 10, k2b = 5 on modes whose own stretched frequency is 1.3
  (first fast mode): 55 N m. The dissipative and LQR laws act through B21^T (a direction is
  used in proportion to how well it reaches the modes); LQR spends torque only where it buys
  damping. The collocated damper cannot do more than the free-to-locked frequency gap allows
  (39.6 vs 26.9 rad/s for the first mode, 221.05 vs 218.23 for the second, 738.99 vs 738.57 for
  the third: modes 2-4 are nearly invisible at the joint rates), the LQR uses the full fast
  state and damps the second and third modes too.
* Shipped law (FastLQR): discrete LQR of the fast model sampled with the 1 kHz hold, scheduled
  on theta_2 (2-degree grid; B(theta, 0) depends on theta_2 only: measured invariant under
  theta_1 to round-off). settle_time_s 0.6918 s (nominal), 0.7047 s (heavy) vs
  settle_time_ideal_s 0.7188 s (ratio 0.962, 0.980), the full assembly model 0.6918 / 0.7047 s
  (max |theta_full - theta_cf| 3e-10 / 2e-9 rad); max fast torque 0.156 / 0.397 N m (S1's law
  55.2 / 68.4), max slow torque 1.50 / 1.76 N m, tip deflections 1.00 / 0.74 mm (nominal,
  links 1 / 2), 1.57 / 1.24 mm (heavy) against 1.51 / 1.11 and 2.11 / 1.66 mm under the DSC
  alone. Damping (:func:`closed_loop_eigenvalues` at theta = (0.1, 0.1), DSC alone -> DSC +
  LQR): second elastic mode -0.32 -> -4.20 1/s (heavy -0.46 -> -2.82), third -1.06 -> -2.34
  (-1.03 -> -1.84); the first mode (DSC alone: -9.3 +- 35.2j, heavy -12.2 +- 19.0j) becomes
  -17.2 +- 15.9j and a real pole at -20.7 1/s (heavy -7.9 +- 12.0j and -34.5 1/s). Free vibration
  (:func:`tip_decay_time`, metrics ``tip_decay_time_s``, ``tip_decay_time_slow_only_s``): the
  tip deflection decays to 2 % in 0.43 s against 1.76 s (heavy 0.55 vs 0.70 s). Sensitivity
  (settle_time_s nominal / heavy): r = 0.1: 0.677 / 0.691 s, 0.01: 0.704 / 0.711 s; r <= 0.003
  (heavy) and 0.001 (both) destabilise the sampled loop (a pair near 1900 rad/s, the fourth
  mode at 0.63 x Nyquist; |z| = 1.02 at r = 0.003; r = 0.001 diverges in both runs). Not
  robust to the EI reading: at
  ei_scale = 1 (r = 0.03) and 2 (heavy) the run diverges at 12.6 s / 8.1 s with joint rates
  ~2 rad/s while the loop linearised at rest stays stable (|z| <= 0.9997): the velocity terms
  left out of the frozen fast model (S1's too) matter without a time-scale separation; r = 0.3
  is stable there but settles late (13.4 s, as the DSC alone at ei_scale = 1).

Metrics per case (exact names): ``settle_time_s`` (the time after which the joint-error norm
|theta_link - theta_d| stays within ``settle_fraction`` (2 %) of its largest value, linearly
interpolated between samples; None if it never does), ``settle_time_ideal_s`` (the same for the
ideal slow model, the rigid manifold model of the same reading, under the same gains with the
filter neglected, i.e. DSC with x2d = x2_bar: computed torque with Kp = k1 k2, Kv = k1 + k2,
simulated by RK4 at ``ideal_dt``), ``settle_time_ratio`` (settle_time_s / settle_time_ideal_s),
``energy_balance_rel`` (T + V - E0 - W_in + W_diss, W integrated as states), ``rmse_theta1_rad``,
``rmse_theta2_rad`` (link-angle tracking over the whole run), ``max_tip_deflection_link1_m``,
``max_tip_deflection_link2_m`` (|v_i(L_i)| in link i's root frame; None in the joint reading:
rigid links), ``max_joint_deflection_rad`` (joint reading only), ``max_torque_slow_nm``,
``max_torque_fast_nm`` (max over both joints of the held tau_s, tau_f), ``eps``,
``law`` ("s1_composite", "dsc_lqr_composite" or "flexible_joint_dsc"),
``s1_composite_settle_time_s``, ``s1_composite_diverged_at_s``,
``s1_composite_max_torque_fast_nm`` (joint reading with ``joint_law = "dsc4"`` and link reading
with ``fast_law = "lqr"``: S1's composite re-run), ``tip_decay_time_s``,
``tip_decay_time_slow_only_s`` (link reading: :func:`tip_decay_time` under the case's law and
under the DSC alone), ``wall_time_s``, ``realtime_factor`` (simulated / wall time of the closed
loop on ``plant``), ``slow_only_settle_time_s``, ``slow_only_diverged_at_s``
(``slow_only_check``: the same run with tau_f = 0), ``full_model_*`` (see Plant).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.beam.analytic import amm_max_modes
from flexdyn.control.chaotic import JerkReference
from flexdyn.control.dynamic_surface import (
    BacksteppingFast,
    DynamicSurfaceControl,
    FastLQR,
    JointComputedTorque,
    JointMeasurement,
    SingularPerturbationComposite,
)
from flexdyn.control.flexible_arm_models import FlexibleJointModel, FlexibleLinkModel
from flexdyn.errors import FlexdynError, NonPhysicalError, ScenarioError, SimulationDivergedError
from flexdyn.flexarm import FlexArm
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import (
    check_control_period,
    register_runner,
    rewrap_error,
    run_cases,
    settings_from,
    simulate_system,
)
from flexdyn.scenario.schema import Field, int_range, nonnegative, positive, register_table
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.sim.metrics import settle_time
from flexdyn.sim.result import SimulationResult
from flexdyn.studies.s1.actuation import (
    CompiledCompositeTick,
    CompositeActuation,
    FlexJointDSC,
    S1StudySystem,
)
from flexdyn.studies.s1.plant import build_arm, with_payload

Array = NDArray[np.float64]

__all__ = ["CASES", "CompositeActuation", "FlexJointDSC", "FlexibleJointModel",
           "FlexibleLinkModel", "S1StudySystem", "build_arm", "closed_loop_eigenvalues",
           "ideal_settle_time", "run_case", "run_s1",
           "simulate_closed_form", "settle_time", "tip_decay_time", "with_payload"]

CASES = ("link_nominal", "link_heavy", "joint_nominal", "joint_heavy")


def _cases(v: Any) -> str | None:
    bad = [c for c in v if c not in CASES]
    return None if v and not bad else f"a non-empty list of case names from {', '.join(CASES)}"


def _pair(v: Any) -> str | None:
    return None if all(x > 0 for x in v) else "two values > 0"


S1 = {
    "urdf": Field("str", default="s1_arm", doc="the S1 arm (Table 4 mapping in the file)"),
    "payload_nominal": Field("float", default=0.145, check=positive, doc="kg"),
    "payload_heavy": Field("float", default=0.3, check=positive, doc="kg"),
    "theta0": Field("vector", length=2, default=[0.1, 0.1], doc="initial joint angles, rad"),
    "n_modes": Field("int", default=2,
                     check=int_range(1, amm_max_modes("clamped-free"),
                                     "assumed-mode roots overflow double precision beyond"),
                     doc="assumed modes per flexible link"),
    "ei_scale": Field("float", default=1.0, check=positive,
                      doc="link reading: factor on the URDF's link EI (module docstring)"),
    "modal_damping_ratio": Field("float", default=0.0, check=nonnegative,
                                 doc="zeta of the link modes (S1's D; Table 4 gives none)"),
    "beq": Field("vector", length=2, default=[4.0, 1.5], check=nonnegative,
                 doc="Beq_i, N m s/rad: joint (link reading) or motor (joint reading) damping"),
    "hub_rotors": Field("str", default="joint", choices=("link", "joint"),
                        doc="link reading: Jeq_i on the joint rate (gear-reflected rotor) or on "
                            "link i's frame (module docstring)"),
    "link_joint_damping": Field("bool", default=False,
                                doc="Beq as joint damping in the link reading (stiff: see "
                                    "module docstring)"),
    "ks": Field("vector", length=2, default=[22.0, 2.5], check=_pair,
                doc="Ks_i, N m/rad (joint reading)"),
    "gear_ratio": Field("vector", length=2, default=[100.0, 50.0], check=_pair),
    "k1": Field("vector", length=2, default=[10.0, 10.0], check=_pair, doc="DSC k1, 1/s"),
    "k2": Field("vector", length=2, default=[7.0, 7.0], check=_pair, doc="DSC k2, 1/s"),
    "tau1": Field("float", default=5e-3, check=positive, doc="DSC filter constant, s"),
    "k1b": Field("float", default=10.0, check=positive, doc="backstepping, stretched time"),
    "k2b": Field("float", default=5.0, check=positive, doc="backstepping, stretched time"),
    "fast_modes": Field("str", default="all", choices=("lowest", "all", "none"),
                        doc="backstepping on the n lowest fast modes, S1's B21^+ on all, or "
                            "no fast law (DSC alone)"),
    "fast_law": Field("str", default="backstepping", choices=("backstepping", "lqr"),
                      doc="link reading: S1's backstepping (fast_modes) or the sampled LQR of "
                          "the fast model (FastLQR, module docstring)"),
    "lqr_r": Field("float", default=0.03, check=positive,
                   doc="FastLQR torque weight, J/(N m)^2"),
    "lqr_q": Field("float", default=1.0, check=positive,
                   doc="FastLQR weight on twice the elastic energy"),
    "lqr_grid": Field("int", default=180,
                      check=int_range(0, 100000, "one discrete LQR design per interval"),
                      doc="FastLQR gain schedule: intervals of theta_2 over [-pi, pi] "
                          "(0: designed at every sample)"),
    "control_dt": Field("float", default=1e-3, check=positive, doc="sample period, s"),
    "settle_fraction": Field("float", default=0.02, check=positive),
    "ideal_dt": Field("float", default=5e-3, check=positive,
                      doc="RK4 step of the ideal slow-model run, s"),
    "cases": Field("list_str", default=list(CASES), check=_cases),
    "plant": Field("str", default="closed_form", choices=("closed_form", "assembly"),
                   doc="the simulated arm: the verified closed-form model or the assembly"),
    "full_model_duration": Field("float", default=0.0, check=nonnegative,
                                 doc="s of the same closed loop on the assembly model "
                                     "(closed-form plant only; 0: none)"),
    "joint_law": Field("str", default="s1", choices=("s1", "dsc4"),
                       doc="joint reading: S1's composite or the deflection-compensated DSC "
                           "(FlexJointDSC, module docstring)"),
    "k3": Field("float", default=50.0, check=positive,
                doc="FlexJointDSC deflection-surface gain, 1/s (physical time)"),
    "k4": Field("float", default=50.0, check=positive,
                doc="FlexJointDSC deflection-rate-surface gain, 1/s (physical time)"),
    "tau3": Field("float", default=2.5e-4, check=positive,
                  doc="FlexJointDSC filter constant of the deflection levels, s"),
    "zoh_damping_compensation": Field("bool", default=True,
                                      doc="FlexJointDSC: motor damping cancelled exactly over "
                                          "the zero-order hold (module docstring)"),
    "slow_only_check": Field("bool", default=False,
                             doc="also run tau_f = 0 (diagnostic metric slow_only_*)"),
}
register_table("s1", Field("table", default={}, table=S1))




def simulate_closed_form(arm: FlexArm, cf: ClosedFormArm, act: CompositeActuation,
                         reference: JerkReference, nu0: Array, settings: IntegratorSettings,
                         div_limit: float = 1e3, compiled: bool = True) -> SimulationResult:
    """The sampled closed loop on the closed-form plant (:mod:`flexdyn.flexarm.closed_form`):
    RK4 with step ``settings.dt`` under the held torque, the controller sampled every
    ``act.dt`` (a multiple of dt), channels every ``settings.output_dt`` (rounded to a multiple
    of dt), the same channels as :class:`S1StudySystem` minus the assembly ones (q, v,
    residual_m). ``compiled``: the controller samples through :class:`CompiledCompositeTick` (the
    same law, compiled), else ``act.update``. A state beyond ``div_limit`` (or non-finite) stops
    the run: status
    "diverged", the partial result kept. Metrics: wall_time_s, realtime_factor,
    simulated_time_s, energy_balance_rel."""
    dt, T = float(settings.dt), float(settings.duration)
    n_steps = max(1, round(T / dt))
    dt = T / n_steps
    sub = max(1, round(act.dt / dt))
    out_dt = settings.output_dt if settings.output_dt else dt
    every = max(1, round(out_dt / dt))
    nv, nj = arm.n_nu, arm.nj
    x = np.zeros(2 * nv + 2)
    x[:nv] = nu0
    rows: dict[str, list] = {k: [] for k in (
        "theta", "thetadot", "delta", "tau", "theta_ref", "tau_slow", "tau_fast",
        "joint_deflection", "tip_deflection", "kinetic_energy", "potential_energy", "work_in",
        "work_diss")}
    ts: list[float] = []
    fj = arm.nm > 0

    def record(t: float) -> None:
        nu, nud = x[:nv], x[nv:2 * nv]
        T_, V_ = cf.energies(nu, nud)
        ts.append(t)
        rows["theta"].append(nu[:nj].copy())
        rows["thetadot"].append(nud[:nj].copy())
        rows["delta"].append(nu[nj:nj + arm.nd].copy())
        rows["tau"].append(act.tau.copy())
        rows["theta_ref"].append(reference.joints(t)[0])
        rows["tau_slow"].append(act.tau_s.copy())
        rows["tau_fast"].append(act.tau_f.copy())
        rows["joint_deflection"].append(nu[:nj] - nu[nj + arm.nd:] if fj else np.zeros(nj))
        rows["tip_deflection"].append(cf.tip_deflections(nu))
        rows["kinetic_energy"].append(T_)
        rows["potential_energy"].append(V_)
        rows["work_in"].append(x[2 * nv])
        rows["work_diss"].append(x[2 * nv + 1])

    status, message = "ok", ""
    tick = CompiledCompositeTick(act, cf) if compiled and act._compilable else None
    t0 = time.perf_counter()
    for k in range(n_steps):
        t = k * dt
        if k % sub == 0:
            if tick is not None:
                tick.update(t, x[:nv], x[nv:2 * nv])
            else:
                act.update(t, act.measure_nu(x[:nv], x[nv:2 * nv]))
        if k % every == 0:
            record(t)
        if not cf.rk4_step(x, dt, act.tau) < div_limit:  # NaN compares False
            status = "diverged"
            message = f"state beyond {div_limit:g} at t = {(k + 1) * dt:.4g} s"
            break
    else:
        record(n_steps * dt)
    wall = time.perf_counter() - t0
    chans = {k: np.asarray(v, float) for k, v in rows.items()}
    units = {"theta": "rad", "thetadot": "rad/s", "delta": "modal", "tau": "N m",
             "theta_ref": "rad", "tau_slow": "N m", "tau_fast": "N m", "joint_deflection": "rad",
             "tip_deflection": "m", "kinetic_energy": "J", "potential_energy": "J",
             "work_in": "J", "work_diss": "J"}
    res = SimulationResult(t=np.asarray(ts), channels=chans, units=units, status=status,
                           message=message)
    simulated = float(ts[-1] - ts[0]) if len(ts) > 1 else 0.0
    res.metrics["energy_balance_rel"] = res.energy_balance_rel()
    res.metrics["wall_time_s"] = wall
    res.metrics["realtime_factor"] = simulated / wall if wall > 0 else None
    res.metrics["simulated_time_s"] = simulated
    return res


# --------------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------------
class _IdealSlow:
    """The ideal slow closed loop: the manifold model B_r thetadd + h_r = tau under
    JointComputedTorque(Kp = k1 k2, Kv = k1 + k2) (= DSC with the filter neglected); state
    (theta, thetad), output theta (for the joint reading theta = motor = link angle on the
    manifold)."""

    def __init__(self, model: FlexibleLinkModel | FlexibleJointModel, ctc: JointComputedTorque
                 ) -> None:
        self.model, self.ctc = model, ctc
        self.n = model.n
        self.units = {"theta": "rad", "theta_ref": "rad"}

    def rhs(self, t: float, x: Array) -> Array:
        n = self.n
        th, thd = x[:n], x[n:]
        self.model.prime(th, thd)
        tau = self.ctc(t, JointMeasurement(th, thd))
        B0 = self.model.B(th, np.zeros(self.model.m))
        H0 = self.model.H(th, thd, np.zeros(self.model.m), np.zeros(self.model.m))
        acc = np.linalg.solve(B0[:n, :n], tau - H0[:n] - self.model.Dr @ thd)
        return np.concatenate((thd, acc))

    def outputs(self, t: float, x: Array) -> dict[str, Array]:
        return {"theta": x[:self.n].copy(), "theta_ref": self.ctc.reference.joints(t)[0]}


def ideal_settle_time(model: FlexibleLinkModel | FlexibleJointModel, reference: JerkReference,
                      cfg: dict[str, Any], duration: float) -> tuple[float | None, Any]:
    """settle_time_ideal_s (module docstring) and the ideal run's trajectory arrays."""
    k1, k2 = np.asarray(cfg["k1"]), np.asarray(cfg["k2"])
    ctc = JointComputedTorque(model, reference, Kp=k1 * k2, Kv=k1 + k2)
    sysm = _IdealSlow(model, ctc)
    x0 = np.concatenate((np.asarray(cfg["theta0"], float), np.zeros(model.n)))
    dt = cfg["ideal_dt"]
    n_steps = max(1, round(duration / dt))
    traj = integrate(sysm, x0, IntegratorSettings(method="rk4", dt=duration / n_steps,
                                                  duration=duration))
    t, _, ch = traj.arrays()
    e = np.linalg.norm(ch["theta"] - ch["theta_ref"], axis=1)
    return settle_time(t, e, cfg["settle_fraction"]), (t, e)


def case_metrics(res: SimulationResult, arm: FlexArm, fraction: float) -> dict[str, Any]:
    """The tracking, deflection and torque metrics of one case (module docstring)."""
    e = res["theta"] - res["theta_ref"]
    link = bool(arm.nd)
    tip = np.abs(res["tip_deflection"]) if link else None
    return {
        "settle_time_s": settle_time(res.t, np.linalg.norm(e, axis=1), fraction),
        "rmse_theta1_rad": float(np.sqrt(np.mean(e[:, 0] ** 2))),
        "rmse_theta2_rad": float(np.sqrt(np.mean(e[:, 1] ** 2))),
        "max_tip_deflection_link1_m": float(np.max(tip[:, 0])) if link else None,
        "max_tip_deflection_link2_m": float(np.max(tip[:, 1])) if link else None,
        "max_joint_deflection_rad": (None if link else
                                     float(np.max(np.abs(res["joint_deflection"])))),
        "max_torque_slow_nm": float(np.max(np.abs(res["tau_slow"]))),
        "max_torque_fast_nm": float(np.max(np.abs(res["tau_fast"]))),
        "final_error_norm_rad": float(np.linalg.norm(e[-1])),
    }


def _closed_loop(cfg: dict[str, Any], arm: FlexArm, cf: ClosedFormArm, duration: float
                 ) -> tuple[FlexibleLinkModel | FlexibleJointModel, JerkReference,
                            BacksteppingFast | FastLQR, CompositeActuation]:
    """Adapter (controller model terms from the closed-form model ``cf``), reference, fast law
    and sampled actuation of one case."""
    link = not arm.nm
    adapter: FlexibleLinkModel | FlexibleJointModel = (
        FlexibleLinkModel(arm, cf) if link else FlexibleJointModel(arm, cf))
    ref = JerkReference(t_end=duration + 1e-9, n_joints=arm.nj)
    dsc = DynamicSurfaceControl(adapter, ref, k1=cfg["k1"], k2=cfg["k2"], tau1=cfg["tau1"])
    fast: BacksteppingFast | FastLQR = BacksteppingFast(adapter, k1b=cfg["k1b"], k2b=cfg["k2b"])
    if link and cfg.get("fast_law", "backstepping") == "lqr":
        fast = FastLQR(adapter, cfg["control_dt"], r=cfg["lqr_r"], q=cfg["lqr_q"],
                       n_grid=cfg["lqr_grid"])
    if not link and cfg.get("joint_law", "s1") == "dsc4":
        act: CompositeActuation = FlexJointDSC(
            arm, adapter, SingularPerturbationComposite(dsc, fast), cf,  # type: ignore[arg-type]
            cfg["control_dt"], cfg["k3"], cfg["k4"], cfg["tau3"], cfg["zoh_damping_compensation"])
    else:
        act = CompositeActuation(arm, adapter, SingularPerturbationComposite(dsc, fast),
                                 cfg["control_dt"], cfg["fast_modes"])
    return adapter, ref, fast, act


def _initial_nu(cfg: dict[str, Any], arm: FlexArm) -> Array:
    th0 = np.asarray(cfg["theta0"], float)
    return np.concatenate((th0, np.zeros(arm.nd), th0 if arm.nm else np.zeros(0)))


def _run_plant(cfg: dict[str, Any], arm: FlexArm, cf: ClosedFormArm, plant: str,
               settings: IntegratorSettings, progress: bool | None = None
               ) -> tuple[SimulationResult, Any, Any, Any]:
    """One closed-loop run on the ``plant`` ("closed_form" or "assembly"); returns (result,
    adapter, reference, fast law). result.metrics["diverged_at_s"] set."""
    adapter, ref, fast, act = _closed_loop(cfg, arm, cf, settings.duration)
    nu0 = _initial_nu(cfg, arm)
    if plant == "closed_form":
        res = simulate_closed_form(arm, cf, act, ref, nu0, settings)
        res.metrics["diverged_at_s"] = float(res.t[-1]) if res.status == "diverged" else None
        return res, adapter, ref, fast
    system = S1StudySystem(arm, act, ref)
    try:
        res = simulate_system(system, system.initial_state(nu0), settings, progress)
        res.metrics["diverged_at_s"] = None
    except SimulationDivergedError as exc:
        res = exc.result
        res.metrics["diverged_at_s"] = float(res.t[-1])
    return res, adapter, ref, fast


def run_case(cfg: dict[str, Any], case: str, settings: IntegratorSettings,
             progress: bool | None = None) -> SimulationResult:
    """Simulate one case (names in :data:`CASES`) with the resolved [s1] table ``cfg`` on the
    plant ``cfg["plant"]``; with the closed-form plant and ``full_model_duration`` > 0 the same
    closed loop is also run on the full assembly model over that duration (metrics
    ``full_model_*``, module docstring)."""
    arm = build_arm(cfg, case)
    cf = ClosedFormArm(arm)
    res, adapter, ref, fast = _run_plant(cfg, arm, cf, cfg["plant"], settings, progress)
    res.metrics["plant"] = cfg["plant"]
    res.metrics.update(case_metrics(res, arm, cfg["settle_fraction"]))
    if res.metrics["diverged_at_s"] is not None:
        res.metrics["settle_time_s"] = None  # the band of a diverging error means nothing
    t0 = time.perf_counter()
    ideal, _ = ideal_settle_time(adapter, ref, cfg, settings.duration)
    res.metrics["settle_time_ideal_s"] = ideal
    res.metrics["ideal_wall_time_s"] = time.perf_counter() - t0
    st = res.metrics["settle_time_s"]
    res.metrics["settle_time_ratio"] = (st / ideal if st is not None and ideal else None)
    res.metrics["eps"] = fast.eps
    res.metrics["payload_kg"] = float(arm.skeleton.links[-1].tip.m)  # type: ignore[union-attr]
    lqr = not arm.nm and cfg.get("fast_law", "backstepping") == "lqr"
    if (arm.nm and cfg.get("joint_law", "s1") == "dsc4") or lqr:
        # S1's own composite (DSC + backstepping), for the record
        r3, *_ = _run_plant(dict(cfg, joint_law="s1", fast_law="backstepping"), arm, cf,
                            "closed_form", settings)
        res.metrics["s1_composite_diverged_at_s"] = r3.metrics["diverged_at_s"]
        res.metrics["s1_composite_settle_time_s"] = (
            None if r3.metrics["diverged_at_s"] is not None else
            settle_time(r3.t, np.linalg.norm(r3["theta"] - r3["theta_ref"], axis=1),
                        cfg["settle_fraction"]))
        res.metrics["s1_composite_max_torque_fast_nm"] = float(np.max(np.abs(r3["tau_fast"])))
    res.metrics["law"] = ("dsc_lqr_composite" if lqr else "flexible_joint_dsc"
                          if arm.nm and cfg.get("joint_law", "s1") == "dsc4" else "s1_composite")
    if not arm.nm:  # free vibration under the closed loop (module docstring)
        res.metrics["tip_decay_time_s"] = tip_decay_time(cfg, case)
        res.metrics["tip_decay_time_slow_only_s"] = tip_decay_time(dict(cfg, fast_modes="none"),
                                                                   case)
    if cfg["slow_only_check"]:  # the same run with tau_f = 0 (diagnostic, module docstring)
        c2 = dict(cfg, fast_modes="none", joint_law="s1")
        r2, *_ = _run_plant(c2, arm, cf, "closed_form", settings)
        st2 = (None if r2.metrics["diverged_at_s"] is not None else
               settle_time(r2.t, np.linalg.norm(r2["theta"] - r2["theta_ref"], axis=1),
                           cfg["settle_fraction"]))
        res.metrics["slow_only_settle_time_s"] = st2
        res.metrics["slow_only_diverged_at_s"] = r2.metrics["diverged_at_s"]
    T_full = min(float(cfg["full_model_duration"]), settings.duration)
    if cfg["plant"] == "closed_form" and T_full > 0:
        s_full = dataclasses.replace(settings, duration=T_full)
        rf, *_ = _run_plant(cfg, arm, cf, "assembly", s_full, progress)
        n = min(len(rf.t), len(res.t))
        if not np.allclose(rf.t[:n], res.t[:n], rtol=0.0, atol=1e-9):
            raise FlexdynError("s1: the full-model and closed-form runs sample different times")
        d = np.abs(rf["theta"][:n] - res["theta"][:n])
        m = res.metrics
        m["full_model_duration_s"] = T_full
        m["full_model_max_dtheta_rad"] = float(np.max(d)) if n else None
        m["full_model_diverged_at_s"] = rf.metrics["diverged_at_s"]
        m["full_model_wall_time_s"] = rf.metrics["wall_time_s"]
        m["full_model_realtime_factor"] = rf.metrics["realtime_factor"]
        fm = case_metrics(rf, arm, cfg["settle_fraction"])
        for k in ("settle_time_s", "rmse_theta1_rad", "rmse_theta2_rad",
                  "max_tip_deflection_link1_m", "max_tip_deflection_link2_m",
                  "max_torque_slow_nm", "max_torque_fast_nm"):
            m[f"full_model_{k}"] = fm[k] if rf.metrics["diverged_at_s"] is None else None
        m["full_model_energy_balance_rel"] = rf.metrics.get("energy_balance_rel")
    return res


def tip_decay_time(cfg: dict[str, Any], case: str, duration: float = 3.0,
                   theta: ArrayLike = (0.1, 0.1), accel: ArrayLike = (0.0, 10.0),
                   fraction: float = 0.02) -> float | None:
    """Free-vibration decay of a link case under its sampled closed loop: the time [s] after
    which the tip-deflection norm |(v_1(L_1), v_2(L_2))| stays within ``fraction`` of its
    largest value (:func:`settle_time`), the arm held at rest at ``theta`` (nj,) [rad] by a
    constant reference and released at t = 0 from the quasi-static deflection of the joint
    acceleration ``accel`` [rad/s^2] (K delta0 = -B_fr(theta) accel: the deflection the arm
    carries while accelerating; 0.95 mm tip deflection of link 2 on link_nominal). RK4 at
    ``simulation``'s 1 ms (the study's), ``duration`` s, closed-form plant, compiled tick."""
    arm = build_arm(cfg, case)
    if arm.nm or not arm.nd:
        raise NonPhysicalError(f"tip_decay_time: expected a flexible-link case, got {case!r}",
                               name="case", expected="link_*", got=case)
    cf = ClosedFormArm(arm)
    adapter, _, _, act = _closed_loop(cfg, arm, cf, duration)
    th = np.asarray(theta, float)
    ref = _ConstantReference(th)
    act.composite.slow.reference = ref
    B, _ = cf.terms(np.concatenate((th, np.zeros(arm.nd))), np.zeros(arm.n_nu))
    d0 = -np.linalg.solve(adapter.K, B[arm.nj:, :arm.nj] @ np.asarray(accel, float))
    st = IntegratorSettings(method="rk4", dt=1e-3, duration=duration, output_dt=1e-3)
    r = simulate_closed_form(arm, cf, act, ref, np.concatenate((th, d0)), st)
    if r.status != "ok":
        return None
    return settle_time(r.t, np.linalg.norm(r["tip_deflection"], axis=1), fraction)


class _ConstantReference:
    """theta_d(t) = theta_star, zero rate and acceleration (linearisation about a pose)."""

    def __init__(self, theta: Array) -> None:
        self.theta = np.asarray(theta, float).copy()
        self._z = np.zeros_like(self.theta)

    def __call__(self, t: float) -> tuple[Array, Array, Array]:
        return self.theta, self._z, self._z

    def joints(self, t: float) -> tuple[Array, Array, Array]:
        return self(t)


def closed_loop_eigenvalues(cfg: dict[str, Any], case: str, theta: ArrayLike,
                            sim_dt: float | None = None, h: float = 1e-7
                            ) -> tuple[Array, Array, Array]:
    """Eigenvalues of the SAMPLED closed loop of one case linearised about the rest pose
    theta (nj,) [rad] held by a constant reference (the slow law's equilibrium: delta = 0,
    x2d = x2_bar = 0).

    The map of one control period, state X = (nu, nud, x2d, x2_bar[, delta_bar_s])
    (2 n_nu + 2 nj [+ m],) at a sample (delta_bar_s: the :class:`FastLQR` manifold-rate state of
    its model's m elastic coordinates,
    link reading with ``fast_law = "lqr"``): controller sample (tau held), then
    ``control_dt / sim_dt`` RK4 steps of the
    closed-form plant; its Jacobian Phi by central differences (step h). Returns (z, s, V):
    z the eigenvalues of Phi (stable iff |z| < 1), s = log(z) / control_dt [1/s] their
    continuous-time equivalents, V (len X, len X) the eigenvectors. ``sim_dt`` defaults to
    min(1 ms, control_dt)."""
    arm = build_arm(cfg, case)
    cf = ClosedFormArm(arm)
    th = np.asarray(theta, float)
    if th.shape != (arm.nj,):
        raise NonPhysicalError(f"theta: expected shape ({arm.nj},), got {th.shape}",
                               name="theta", expected=(arm.nj,), got=th.shape)
    adapter, _, fast, act = _closed_loop(cfg, arm, cf, 1.0)
    dsc = act.composite.slow
    ref = _ConstantReference(th)
    dsc.reference = ref
    cdt = float(cfg["control_dt"])
    sdt = min(1e-3, cdt) if sim_dt is None else float(sim_dt)
    sub = max(1, round(cdt / sdt))
    nv, nj = arm.n_nu, arm.nj
    lqr = isinstance(fast, FastLQR) and act.fast_modes != "none"
    nu0 = np.concatenate((th, np.zeros(arm.nd), th if arm.nm else np.zeros(0)))
    X0 = np.concatenate((nu0, np.zeros(nv), np.zeros(nj), np.zeros(nj),
                         np.zeros(fast.model.m if lqr else 0)))  # type: ignore[union-attr]
    x = np.zeros(2 * nv + 2)

    def step(X: Array) -> Array:
        dsc.set_filter_state(0.0, X[2 * nv:2 * nv + nj], X[2 * nv + nj:2 * nv + 2 * nj])
        if lqr:
            fast.set_state(0.0, X[2 * nv + 2 * nj:])  # type: ignore[union-attr]
        act.n_samples = 0
        act.update(cdt, act.measure_nu(X[:nv], X[nv:2 * nv]))
        _, x2d, xbar = dsc.filter_state()  # type: ignore[misc]
        x[:2 * nv] = X[:2 * nv]
        cf.rk4_step(x, cdt / sub, act.tau, sub)
        extra = fast.state()[1] if lqr else np.zeros(0)  # type: ignore[union-attr,index]
        return np.concatenate((x[:2 * nv], x2d, xbar, extra))

    n = X0.size
    Phi = np.zeros((n, n))
    for k in range(n):
        d = np.zeros(n)
        d[k] = h
        Phi[:, k] = (step(X0 + d) - step(X0 - d)) / (2.0 * h)
    z, V = np.linalg.eig(Phi)
    return z, np.log(z.astype(complex)) / cdt, V


def run_s1(scenario: Scenario, progress: bool | None = None) -> dict[str, SimulationResult]:
    cfg = scenario.data["s1"]
    settings = settings_from(scenario.data["simulation"])
    check_control_period(scenario, "s1", cfg["control_dt"], settings)
    if cfg["n_modes"] < 1:
        raise ScenarioError(f"{scenario.path}: s1.n_modes: expected >= 1, got {cfg['n_modes']}",
                            file=str(scenario.path), key="s1.n_modes", expected=">= 1",
                            got=cfg["n_modes"])
    def one(case: str) -> SimulationResult:
        try:
            return run_case(cfg, case, settings, progress)
        except FlexdynError as exc:
            if isinstance(exc, SimulationDivergedError):
                raise
            raise rewrap_error(exc, scenario, "s1") from exc

    return run_cases(cfg["cases"], one)


# --------------------------------------------------------------------------------------------
# plots (mirroring S1's figures 5-18)
# --------------------------------------------------------------------------------------------
def plot_s1(out_dir: Path, scenario: Scenario, results: dict[str, SimulationResult]
            ) -> list[Path]:
    """Per case ``s1_<case>.png``: joint tracking (S1 figs. 5-6, 12-13), elastic coordinates
    (modes, figs. 7-10 / joint deflections), tip deflections (figs. 11, 14-15) and slow / fast
    torques (figs. 16-18). Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexdyn.scenario.plots import save_figure

    files = []
    for case, r in results.items():
        fig, ax = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
        for j in range(2):
            ax[0, j].plot(r.t, r["theta_ref"][:, j], "k--", lw=1, label="reference")
            ax[0, j].plot(r.t, r["theta"][:, j], lw=1, label="theta")
            ax[0, j].set_ylabel(f"theta{j + 1} [rad]")
            ax[0, j].legend(fontsize=7)
        d = r["delta"]
        if d.shape[1]:
            for k in range(d.shape[1]):
                ax[1, 0].plot(r.t, d[:, k], lw=0.8, label=f"delta{k + 1}")
            ax[1, 0].set_ylabel("modal amplitudes [-]")
            for j in range(2):
                ax[1, 1].plot(r.t, r["tip_deflection"][:, j], lw=0.8, label=f"link {j + 1}")
            ax[1, 1].set_ylabel("tip deflection [m]")
        else:
            for j in range(2):
                ax[1, 0].plot(r.t, r["joint_deflection"][:, j], lw=0.8, label=f"joint {j + 1}")
            ax[1, 0].set_ylabel("joint deflection [rad]")
            e = r["theta"] - r["theta_ref"]
            ax[1, 1].semilogy(r.t, np.maximum(np.linalg.norm(e, axis=1), 1e-12), lw=0.8)
            ax[1, 1].set_ylabel("|theta - theta_d| [rad]")
        ax[1, 0].legend(fontsize=7, ncol=2)
        if d.shape[1]:
            ax[1, 1].legend(fontsize=7)
        for j in range(2):
            ax[2, 0].plot(r.t, r["tau_slow"][:, j], lw=0.8, label=f"joint {j + 1}")
            ax[2, 1].plot(r.t, r["tau_fast"][:, j], lw=0.8, label=f"joint {j + 1}")
        ax[2, 0].set_ylabel("tau_s [N m]")
        ax[2, 1].set_ylabel("tau_f [N m]")
        for a in ax.ravel():
            a.grid(True, alpha=0.3)
        ax[2, 0].legend(fontsize=7)
        ax[2, 1].legend(fontsize=7)
        ax[2, 0].set_xlabel("t [s]")
        ax[2, 1].set_xlabel("t [s]")
        fig.suptitle(f"{scenario.name} / {case}", fontsize=10)
        save_figure(fig, Path(out_dir) / f"s1_{case}.png", files)
    # error norms of all cases on one log plot (settling)
    fig, a = plt.subplots(figsize=(8, 3.5))
    for k, (case, r) in enumerate(results.items()):
        e = np.linalg.norm(r["theta"] - r["theta_ref"], axis=1)
        a.semilogy(r.t, np.maximum(e, 1e-12), color=f"C{k}", lw=0.9, label=case)
    a.set_xlabel("t [s]")
    a.set_ylabel("|theta - theta_d| [rad]")
    a.grid(True, which="both", alpha=0.3)
    a.legend(fontsize=7)
    save_figure(fig, Path(out_dir) / "s1_errors.png", files)
    return files


register_runner("s1-study", run_s1, plotter=plot_s1)
