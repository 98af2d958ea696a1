"""The project's one tolerance table. Each entry states why it is that size.

Append new entries at the end (one writer at a time); never loosen one to make a test pass.
"""

# --- rigid arms ---------------------------------------------------------------------
RIGID_CLOSED_FORM = 1e-10  # Pinocchio vs hand-written planar 3R terms: double precision, O(10) flops
MDOT_FD = 1e-6  # central difference of M with h = 1e-6 rad: truncation O(h^2) ~ 1e-12, round-off ~1e-10/h
JDOT_FD = 1e-6  # same central difference on J v
NLE_IDENTITY = 1e-10  # C v + G = nle: two Pinocchio algorithms, round-off only
IK_ROUNDTRIP = 1e-12  # closed-form 3R IK -> FK: a handful of trig calls
ENERGY_BALANCE_SWING = 1e-6  # acceptance: RK4 at 1 ms over 10 s
RK4_ORDER_RATIO = (10.0, 25.0)  # halving h divides the error by 2^4 = 16 (+- pre-asymptotic spread)

# --- beam layer ---------------------------------------------------------------------
BETA_L_TABLE = 1e-8  # acceptance: first five beta L vs standard tables
MODE_ORTHONORMAL = 1e-8  # acceptance: mass-normalised modes 1..20
FEM_8_ELEMENTS_REL = 1e-4  # 0.01 %: modes 1-2 with 8 elements
FEM_32_ELEMENTS_REL = 1e-4  # 0.01 %: modes 1-4 with 32 elements
FEM_STATIC_REL = 1e-10  # Hermite cubics are exact for point loads at nodes
AMM_VS_FEM_REL = 1e-3  # 0.1 %: first four frequencies, clamped-free with tip mass
FLOATING_ENERGY = 1e-8  # free-floating body energy balance, RK4, 1000 steps
STIFF_RIGID_LIMIT = 1e-6  # EI x 1e6 vs rigid body, adaptive rtol 1e-10
SPINNING_REL = 1e-2  # spinning beam frequencies vs FEM K + K_G - Omega^2 M_t
POINT_JACOBIAN_FD = 1e-6  # central differences, h = 1e-6

# --- analytic modes, damping (analytic.py / damping.py) -----------------------------
SHAPE_DERIV_FD = 1e-7  # central diff. h = 1e-5 L, modes 1..10: truncation (beta h)^2/6 <= 2e-8
BC_RESIDUAL = 1e-10  # BC residuals / (beta^m max|phi|), modes 1..25: SVD null vector, ~1e-14 beta L
DAMPING_RATIO = 1e-9  # zeta from eig of the 2n first-order matrix, omega spread <= 1e2: ~1e-12
TORSION_RAYLEIGH_NEXT = 0.02  # bound on the r^-3 coefficient after -r^-2/90 (z tan z series; ~0.0063)

# --- FEM beams and bases (fem.py / fem_basis.py) -------------------------------------
FEM_CONVERGENCE_ORDER = (3.7, 4.3)  # Hermite cubic + consistent mass: omega error O(h^4); 4..32 el.
FEM_ROUNDOFF = 1e-9  # identities between FEM results (same matrices, eigh): ~1e-13 x conditioning
FEM_QUADRATURE = 1e-10  # Gauss sums of EI phi'' phi'' vs Phi^T K Phi: exact rule, round-off only
FLOATING_MOMENTUM = 1e-8  # free-floating body, RK4 1000 steps: momentum drift / (sqrt(2 m T) x reach), same truncation budget as FLOATING_ENERGY

# --- object-space closed chain (object_space.py) ---------------------------------------------
# reduced model vs a 15x15 KKT solve / Pinocchio constraintDynamics, relative to max(1, |ref|):
# condition ~1e4 times round-off 1e-16 on O(100) terms -> ~1e-11 expected
OBJECT_SPACE_KKT = 1e-9
# S0 open loop, solve_ivp rtol = atol = 1e-9 over <= 1.5 s: drift of T + V - U.(X - X0)
# relative to the largest |T| + |V - V0|; local errors 1e-9 accumulate over ~1e3 steps
OBJECT_SPACE_ENERGY = 1e-7

# --- statics of a held flexible beam (statics.py) -----------------------------------
STATIC_ACCEL = 1e-9  # |a| of the KKT at the static solution (all coordinates); round-off ~1e-13
STATIC_WELD = 1e-12  # weld residual |phi| [m, rad]; IK polished to a residual norm of 1e-12
STATIC_BALANCE_REL = 1e-9  # sum of vertical end forces vs m g; exact (translational rows), Newton stops at 1e-12 m g
STATIC_EXACT_REL = 1e-10  # CB end moments/forces vs closed form where the model is exactly linear (theta = 0, tension 0); Newton floor 1e-11 m g / (w L^2/12) ~ 3e-11
STATIC_NONLINEAR_REL = 1e-4  # tilted chord / end slopes / tension: P-delta and foreshortening terms ~ |N| v_max / (w L^2/12) ~ 1e-5 (measured <= 1e-6)
CB_VS_MODAL_SERIES_REL = 1e-6  # sag: CB (16 Hermite elements) vs truncated analytic clamped-clamped modal series; FEM mode errors (measured 3e-8)
LOCKED_FREQ_REL = 1e-3  # S0 beam in the assembly, arms locked, vs analytic clamped-clamped beta L (modes 1-4); 16 Hermite elements give <= 4.2e-4 (12 elements: 1.3e-3)
LINEAR_SIM_REL = 1e-3  # linearisation vs RK4 nonlinear run, 2e-5 modal displacement, 5 periods: modal amplitude error O(eps) measured 1.1e-4; dropping gravity stiffness gives 7e-3
LINEAR_SIM_FULL_REL = 5e-3  # same run, all coordinates / max|dq0|: other modes excited at second order by projecting dq0 onto phi = 0; measured 9e-4
STATIC_HELD_MIDSPAN_M = 1e-15  # m: mid-span deflection of the beam held level at mid-span by the third arm: the weld fixes it, Newton residual ~1e-12 times the span flexibility (measured 2e-21)

# --- S0 open loop, kind "object-space" (object_space_runner.py) ----------------------------
EXIT_MARGIN_M = 1e-8  # workspace margin at the stop vs stop_margin: brentq 1e-12 s x ~3 m/s, plus exit-search dense output vs recorded run (rtol 1e-10 x 0.4 m)

# --- object-space regressor (regressor.py) -----------------------------------
REGRESSOR_IDENTITY = 1e-10  # acceptance: Y theta vs object_space terms, relative to the largest term; round-off ~1e-15 measured
REGRESSOR_NULL = 1e-12  # |Y N| / |Y| and relative singular values of exact null directions: pure round-off (~1e-16 measured)
REGRESSOR_RANK_COND = 1e3  # condition number of stacked regressors on their identifiable subspace (unit columns): measured 18.5 (closed chain), far from rank loss

# --- visualisation (flexdyn/viz) ----------------------------------------------------
VIZ_GEOMETRY_M = 1e-12  # drawn beam stations / segment centres vs FloatingBeam(3D).point_pose: same kinematics, vectorised; round-off on ~1 m coordinates (measured <= 1e-15)
VIZ_MIN_PIXELS = 300  # browser test: a body counts as visible when its colour mask gains >= 300 px (1024x768) over the empty-scene render; the S0 beam covers ~1500 px, each arm colour >= 1800 px

# --- S0 study (control/s0.py, s0_runner.py) -----------------------------------------
S0_CTC_CLOSED_FORM = 1e-6  # slow_ctc error vs closed form of e'' + Kv e' + Kp e = 0, adaptive DOP853 rtol 1e-10 (measured ~1e-9)
S0_CTC_HEUN_LINEAR = 1e-9  # Heun 1 ms on the slow model vs Heun on the linear closed loop; differ by round-off of M^-1 (M a) only

# --- hub spin-up (hub_runner.py) ---------------------------------------------
HUB_GROWTH_RATE_REL = 1e-4  # fitted d ln|v(L)|/dt (t >= 2 s) vs sqrt(Omega^2 - omega_1^2): stable-mode ripple e^(-sigma t)/(sigma dt_fit) ~ 1e-5, RK4 (sigma h)^4/120 ~ 1e-9; measured 4e-6
HUB_LINEAR_EXACT = 1e-8  # no-stiffening model is exactly linear: central differences give its eigenvalues to round-off eps/h ~ 1e-9 (measured 1e-15)
HUB_ENERGY_REL = 1e-8  # |T + V - E0 - W_in| / max V_elastic, RK4 5 ms over 30 s, 5 modes: truncation of the excited low modes ~1e-11 (measured 1.0e-11)
HUB_JACOBI_REL = 1e-6  # Jacobi integral T2 - T0 + V after the ramp (exactly conserved, autonomous rotating frame) / its elastic part: RK4 truncation (measured 1.7e-8)
HUB_TRAPEZOID_REL = 1e-5  # trapezoid integral of the recorded hub power tau thetadot (10 ms samples) vs the integrated W_in state: error h^2/12 |P''| over 30 s (measured 4.4e-7)

# --- S1 reference generator, Lyapunov spectrum, S1 controllers (control/chaotic.py, lyapunov.py, s1.py) ---
JERK_RK4_SHADOW = 1e-8  # jerk reference (DOP853 rtol 1e-12) vs hand RK4 h = 1 ms over 20 s: h^4 x growth exp(0.1 t) ~ 1e-10 (measured 2.9e-11)
JERK_DENSE_FD = 1e-6  # central difference h = 1e-4 on the dense output: truncation h^2/6 |y^(4)| <= ~1e-8 (measured 3.8e-8)
LYAPUNOV_JERK = 0.02  # acceptance: jerk spectrum vs S1's (0.105, 0, -0.545)
LYAPUNOV_SUM = 1e-3  # sum of exponents vs mean divergence (constant for jerk/Lorenz/linear): exact up to RK4 truncation (measured 1.5e-9)
LYAPUNOV_LORENZ = 0.05  # Lorenz (0.906, 0, -14.57), 500 time units: statistical O(1/sqrt(T)) spread ~0.01 (measured max dev 3e-3)
LYAPUNOV_LINEAR = 1e-3  # linear x' = A x, T = 1000: finite-time bias ~ log cond(V) / T ~ 1e-3 (measured 2.1e-4)
LYAPUNOV_RUNNING_SPREAD = 0.01  # running estimates over the second half of a 4000-unit jerk run vs final (measured 2.3e-3)
DSC_SURFACE_ODE = 1e-6  # S1 = variation-of-constants of S1' = -k1 S1 + S2 + y by 1 ms trapezoid: h^2/12 |g''| (measured 7e-8)
DSC_FILTER_RK4 = 2e-6  # stateful DSC filter (first-order hold between call times) in RK4 at 1 ms vs augmented DOP853: O(h^2) (measured 5.5e-7; 2.2e-6 at 2 ms)
BACKSTEP_CLOSED_FORM = 1e-8  # backstepping error vs expm of the linear error dynamics, DOP853 rtol 1e-11, relative to |e(0)| (measured 1.3e-12)
TAU1_LINEAR_RATIO = (1.7, 2.3)  # DSC - CTC difference when tau1 halves: O(tau1) -> 2 (measured 2.05, 2.00)
SP_EIG_SQRT_EPS_RATIO = (6.0, 16.0)  # closed-loop vs slow/fast design eigenvalues when eps drops 100x: O(sqrt(eps)) -> 10 (measured 8.9..13.5)
JERK_HERMITE = 1e-11  # jerk reference: cubic Hermite on the 1 ms table (exact derivatives) vs DOP853 dense output: h^4/384 max|y^(4)| ~ 1e-13 (measured 1.3e-13)

# --- flexible-link / flexible-joint arms (flexdyn/flexarm) --------------------------
FLEXARM_AMM_FEM_REL = 5e-3  # acceptance: first four configuration-dependent frequencies, AMM (3 modes/link) vs FEM (8 el., 3 modes); measured 6.5e-5
FLEXARM_S1_IDENTITY = 1e-9  # B nuddot + H + K nu + D nudot = E tau vs the KKT accelerations, relative to max(1, |a|): two linear solves, round-off (measured ~1e-12)
FLEXARM_ENERGY = 1e-6  # acceptance: passive arm, RK4 1 ms, 10 s (undamped) / 2 s (damped); measured 1.3e-7 undamped and 1.7e-7 damped over 10 s
FLEXARM_FD_FREQ_REL = 1e-6  # frequencies from central-difference stiffness (h = 1e-6) vs exact fast model / assembly linearize: truncation ~1e-12, round-off ~1e-10 / h^2 relative to K ~1e-8

# --- S1 study (flexdyn/scenario/s1_runner.py) ---------------------------------
S1_IDEAL_SETTLE_ABS = 2e-3  # s: ideal slow-loop settle time (RK4 5 ms on the manifold model, linear interpolation of 5 ms samples) vs the closed-form root of e0 (k1 e^-k2 t - k2 e^-k1 t)/(k1 - k2) = 2 % e0; interpolation error ~ h^2 |e''| / 8 / |e'| ~ 1e-4 s
S1_ADAPTER_IDENTITY = 1e-9  # flexible-joint S1-form accelerations (P^T B P, P^T H) vs the arm's own nu accelerations: a change of variables, round-off of two solves
S0_CHORD_EXACT = 1e-10  # R^T J^-T J_X^T U = U on the rigid chain: 6x6 solves at cond(J) <= ~1e2, round-off ~1e-13 (measured)
S0_KV_GROWTH_RATIO = 0.05  # weighted CTC: elastic growth rates at Kv 60 vs 20 scale 3:1 (measured 2.94-3.0): first-order in Kv, the Kp-dependent part is ~1 %
S0_SAMPLED_MU = 1e-6  # |mu| of the 1 kHz sampled coupled loop above 1 counts as unstable beyond FD round-off (drift multipliers measured 1 + 2e-9)
KERNEL_EQUIV_REL = 1e-12  # compiled (numba) vs numpy reference paths, max |diff| / max |ref| per array: same equations, other summation order; round-off ~1e-15 x KKT conditioning (measured in tests/test_kernels.py)
S0_GROWTH_FLOOR = 1e-2  # 1/s: a continuous closed-loop growth rate above this is an instability, not FD noise (drift directions measured <= 3e-5)
CLOSED_FORM_ARM_TERMS = 1e-10  # closed-form (De Luca-Siciliano) B, H, T, V vs the assembly null-space route, relative: the same Lagrangian and quadrature, round-off of O(100) flops (measured 4.6e-14)
CLOSED_FORM_ARM_TRAJ = 1e-8  # rad: closed-form vs assembly RK4 1 ms over 2 s under the same torques: the same ODE in two coordinate sets, RK4 truncation differs (measured 1.6e-11)
ENERGY_RK4_CLOSED_FORM = 1e-9  # closed-form held-torque RK4 (0.25 ms, 2 s, zeta 2 %): |T + V - E0 - W_in + W_diss| / energy scale, RK4 truncation (measured 7e-14)

# --- implicit trapezoidal integrator (flexdyn/sim/integrators.py, method "trapezoidal") ----------
TRAPEZOID_ENERGY_ROUNDOFF = 1e-11  # undamped oscillator w h = 6.3, 1e4 steps: the Cayley map conserves E exactly; the kept W^-1 perturbs it by ~eps per step, N eps ~ 2e-12 (measured 9.4e-13 exact J, 2.5e-13 FD J with newton_tol 1e-14)
TRAPEZOID_WARP_REL = 1e-9  # numerical frequency vs (2/h) atan(w h / 2) (brief); a phase fit over 1e4 steps, round-off only (measured 7.4e-14)
TRAPEZOID_ORDER_RATIO = (3.95, 4.05)  # symmetric method: e = h^2 E(T) + O(h^4), so halving h gives 4 (1 + O(h^2)); pendulum h = 0.04..0.01 measured 3.9992, 3.9998
TRAPEZOID_PRINCIPAL_ERROR_REL = 2e-3  # e(T)/h^2 vs the principal error function E(T) (E' = J E + x'''/12), / max|E|: next term O(h^2) (measured 2.3e-4 at h = 0.04, 1.3e-5 at 0.01; stiff pendulum + 1 kHz spring at 1 ms 9.6e-5)
TRAPEZOID_FAST_AMPLITUDE_REL = 1e-3  # free amplitude of the undamped 1 kHz mode of the stiff test after 1000 steps at w h = 6.3: |R(iy)| = 1, only the slow modulation of the spring by sin(theta) (measured 1.6e-5)
TRAPEZOID_S0_ORDER_RATIO = (2.5, 4.5)  # S0 assembly / passive beam: trapezoid - RK4 differences, h = 1 ms vs 0.5 ms; modes at w h = 0.4..18 are pre-asymptotic for the modal part (measured 2.94 modal, 3.33 joints, 4.07 passive energy balance)
S0_SLOPE_ENCODER = 1e-10  # boundary law from end-slope rates vs from encoders at projected states: equal on A v = 0; the projection leaves A v ~ 1e-15 |v| (measured 7e-12 relative)
FAST_LQR_DLQR_REL = 1e-10  # FastLQR gain (Van Loan ZOH + scipy DARE) vs python-control c2d + dlqr on the same fast model: two Riccati solvers, round-off x cond (measured 5.2e-14)
FAST_LQR_SCHEDULE_REL = 1e-3  # FastLQR theta_2 table (2-degree grid, linear interpolation) vs the exact design at mid-interval, max |dG| / max |G|: h^2 / 8 max|G''| / max|G| (measured 2.5e-4; 9.7e-4 at 4 deg, 6.2e-5 at 1 deg)
FAST_LQR_SCHEDULE_RATIO = (3.5, 4.5)  # the same error when the grid interval halves: O(h^2) -> 4 (measured 3.93, 3.98)
# -- etd2 (flexdyn.sim.exponential), S0 coupled integration --
ETD_LINEAR_EXACT = 1e-11  # etd2 on x' = A x + b + c t (exact in exact arithmetic), 200 steps at omega h = 18: expm round-off of a balanced 12 x 12, measured 2.9e-14
ETD_ORDER_RATIO = (3.9, 4.1)  # error ratio when h halves, stiff mode at omega h = 18 / 9 / 4.6, weak slow coupling: second order, measured 3.97-4.03 (h = 1 ms .. 62.5 us)
ETD_FUSED_REL = 1e-8  # fused S0 kernel vs the stepper's Python path, 0.3 s: the kernel's velocity projection uses the second stage's mass metric (O(h |v|) away) and full-rank solves instead of lstsq; measured 8.9e-10 (state), 1.2e-9 (multipliers)
ETD_S0_POSE = 1e-5  # m, rad: S0 coupled_composite chord pose, etd2 1 ms (L refreshed every 0.1 s) vs RK4 62.5 us, 0.3 s: second-order slow error, measured 6.1e-6 (2.4e-6 refreshing every step)
S0_ETD_ENERGY_REL = 2e-3  # S0 coupled cases under etd2 at 1 ms: held-command work exact (tau_0 . dq), damping and fast-law powers by the 1 ms trapezoid, which cannot resolve the kHz modes' share; measured 8.3e-4 (composite) / 2.7e-4 (ctc), same at 1 s and 10 s (set by the start transient); RK4 at 0.125 ms: 3e-5
# spatial constrained dynamics vs Pinocchio's constraintDynamics (two UR5, one weld, 6 non-redundant rows): the same KKT system solved two ways, proximal iterations converged to 1e-14; round-off x KKT conditioning, measured 3e-16
CONSTRAINT_DYNAMICS_3D_REL = 1e-9

# --- compiled serial-chain arm terms (flexdyn/rigid/chain.py, flexdyn/rigid/_chain_kernels.py) --
CHAIN_PINOCCHIO_REL = 1e-12  # kernels vs Pinocchio (crba, nonLinearEffects, gravity, oMi/oMf, LWA frame Jacobians, classical Jdot v, energies), max |diff| / max |ref| per array (energies / their term scale): the same recursions in world-origin instead of local coordinates, round-off of O(100) flops ~1e-15 (measured <= 9.4e-15, on Panda with a placed base and oblique gravity; 7e-16 on UR5)

# --- public API, scenario grammar (flexdyn/__init__.py, flexdyn/sim/simulate.py) ---------------
PYTHON_VS_SCENARIO_REL = 1e-12  # the same assembly built in Python vs by the scenario runner: the same objects and operations; only the base rotation may be built by another route (rpy pair vs pin.rpy.rpyToMatrix), round-off ~1e-16 carried through 250 RK4 steps

# --- run status, streaming, robust tests ----------------------------------------------------
S1_MODE_MAC_MIN = 0.8  # mass-weighted MAC between a locked-arm elastic mode shape and the elastic part of the closed-loop eigenvector selected for it; the joint and filter states carry the rest (measured 0.939-0.9995 for the 2nd and 3rd modes, both readings, LQR and DSC)
S1_MODE_MAC_OTHER_MAX = 0.5  # the runner-up candidate's MAC must stay below this, so the selection is unambiguous (measured <= 0.24, the spurious eigenvalue near -3.6e4 + 245j 1/s)
MEMORY_GROWTH_MB = 50.0  # acceptance: peak RSS of a 100 s s0-arm-swing run at most 50 MB above a 10 s one (samples streamed to disk, thinned copy for the plots)

# --- piezoelectric patches and active damping (flexdyn/beam/piezo.py, electromechanical.py, control/vibration_feedback.py, control/lqg.py) ---
PIEZO_STATIC_REL = 1e-6  # FEM tip deflection per volt vs g_a l_p (L - x_c) / EI, PVDF bimorph w(x) vs 3 d31 V x^2 / (2 t^2), single patch vs Timoshenko's bimetal curvature: Hermite elements are nodally exact for end moments; round-off of the static solve, which grows like n_elements^4 eps (measured 1.4e-11 at 21 elements, 2e-10 bimetal at 51, 7e-13 bimorph)
PIEZO_CURVATURE_OUTSIDE = 1e-10  # |w''| outside the patch / |w''| inside on the FEM static solution (exactly zero in exact arithmetic; solve round-off ~ n^4 eps: measured 8e-12 at 21 elements, 2e-10 at 51, hence the tests use 21)
PIEZO_AMM_STATIC_REL = 1e-3  # assumed-modes tip deflection per volt at 10 clamped-free modes vs the closed form (modal truncation, patch [0.02, 0.12] m; measured 6.2e-5, 7.9e-4 for [0.02, 0.07] m)
PIEZO_NODAL_EXACT = 1e-12  # modal input vectors from the shapes vs Phi^T (nodal moment pair) on FEM / Craig-Bampton bases: the same Hermite slopes, round-off (measured 2e-16)
PIEZO_CANCELLATION = 1e-6  # |r_k| < 1e-6 max |r| counts as a pole-zero cancellation in the interlacing check
PIEZO_RECIPROCITY_REL = 1e-12  # G_jk(j w) vs G_kj(j w): the model is symmetric by construction (sensor constant = actuator constant), round-off of the resolvent (measured 8e-17)
DVF_CRITICAL_GAIN_REL = 0.10  # non-collocated DVF critical gain vs 2 zeta_s omega_k / |r_k| (first-order perturbation; measured 6e-4 with 5 modes, 9e-4 with 10)
DVF_FIRST_ORDER_REL = 0.01  # DVF damping of modes 1-3 vs g r_i / (2 omega_i) at zeta_1 = 1e-3 (second-order coupling through heavily damped high modes; measured 3.1e-3 on mode 3 with 10 modes, patch [0.02, 0.12] m)
PPF_LIMIT_REL = 0.01  # PPF stability limit found by the gain sweep vs 1 / G(0) (bisection to 1e-4, measured 4e-5)
PD_DVF_EQUAL = 1e-10  # PD's derivative part vs DVF with g = K_v / C_p: the same closed-loop matrix, eigenvalue round-off relative to |lambda|
LQG_RICCATI_RESIDUAL = 1e-10  # relative CARE residual of the regulator and observer (scipy, measured 7e-14 / 3e-14)
LQG_SEPARATION_REL = 1e-8  # closed-loop eigenvalues vs eig(A - B K) and eig(A - L C) after matching, relative to |lambda| (eigenvalue round-off of a 12 x 12 non-normal matrix, measured 3e-14)
LQG_TARGET_ZETA_REL = 0.03  # regulator damping of the controllable design modes vs the target (tuning converges to 1e-4)
SAMPLED_LIMIT_REL = 1e-2  # bracket of the sampled-loop largest stable gain: spectral radius < 1 at (1 - 1e-2) g, > 1 at (1 + 1e-2) g (bisection to 1e-3)

# --- viscoelastic layers (flexdyn/beam/viscoelastic.py, layers.py) -----------
ZENER_HARMONIC_REL = 1e-3  # acceptance: RK4 (200 steps/period) steady state of the Zener internal variable vs E*(omega); RK4 phase error (w h)^4 / 120 ~ 1e-7, transient after 40 tau e^-40
ZENER_FIT_ROUNDOFF = 1e-12  # Zener.fit closed form: the fitted modulus, peak frequency and peak loss factor at the data point, a few flops of round-off
OBERST_LOSS_REL = 1e-2  # acceptance: free layer, full coverage, FEM complex eigenvalue vs Oberst's full formula (first order in eta2); measured 1.6e-4 (eta2 0.1), 3.5e-3 (eta2 0.5: the O(eta2^2) Oberst drops)
OBERST_FREQ_RATIO_REL = 5e-3  # acceptance: layered / bare frequency vs sqrt((EI_c/EI_b)/(rhoA_c/rhoA_b)); measured 6e-5 (eta2 0.1), 1.6e-3 (eta2 0.5)
FREE_LAYER_COMPLEX_REL = 2e-4  # free layer vs the exact composite section with complex E2: the FEM adds only axial inertia, (omega / omega_axial)^2 ~ 1e-5 (measured 2.5e-5)
RKU_LOSS_REL = 2e-2  # acceptance: constrained layer, simply supported, modes 1-3 vs Ross-Kerwin-Ungar; measured 3e-4 (20 elements; axial inertia, which RKU neglects)
RKU_FREQ_REL = 1e-3  # the same frequencies vs RKU's: measured 1.2e-5
LAYER_MSE_REL = 5e-2  # acceptance: modal strain energy vs complex eigenvalue, partial coverage, core eta <= 0.3; measured 2.6e-3 / 1.1e-2 / 2.4e-2 (eta 0.1 / 0.2 / 0.3; 6.5e-2 at 0.5, 0.25 at 1.0)
LAYER_REDUCED_REL = 1e-2  # reduced (3 modes + Ritz vectors of the core forces) vs full FEM loss factors and frequencies, modes 1-3, Zener core eta 0.6; measured 1.5e-3 (loss, mode 3), 1.2e-5 (frequency); without the Ritz vectors 9 % .. 83 %
LAYER_LOGDEC_REL = 3e-2  # acceptance: free-decay log decrement (exact stepping) vs the complex-eigenvalue loss factor, mode 1, Zener core eta 0.3; the two differ by the modulus at s = -sigma + i w_d vs at i w (measured 1.5e-2)
LAYER_ENERGY_EXACT = 1e-8  # exact stepping (expm + Van Loan books, scaled and squared): |E - E0 - W_in + W_diss| / scale, round-off of 3e3 steps and the squarings (measured 5.7e-10)
LAYER_ENERGY_REL = 1e-4  # acceptance: the same system under RK4 (T1/2000, stable for the core's Ritz modes) over 2 periods; RK4 truncation (measured 2e-13)
LAYER_STATIC_EXACT = 1e-9  # free layer, elastic, tip load: FEM tip deflection vs P L^3 / (3 EI_c); the element is exact for it, round-off of one solve (measured 9e-13)
LAYER_SOLVER_REL = 1e-7  # one model assembled twice (frame beam plane vs planar beam): the complex eigenvalues come from ARPACK shift-invert on models of other sizes (frequency error ~1e-9, divided by eta ~ 0.06 in Im/Re); measured 3.2e-8 (loss), 1.5e-9 (frequency)

# --- validation at the door: URDF checks, locked joints -----------------------------
LOCKED_MODEL_REL = 1e-12  # reduced model (fingers locked by pin.buildReducedModel) vs the full model's M, G restricted to the arm joints, / max |entry|: the same rigid bodies merged into the hand, round-off of the merged inertias
# --- planar floating-frame terms from modal inertia invariants (flexdyn/beam/invariants.py) ---
INVARIANT_EQUIV_REL = 1e-12  # invariant terms vs the point sums they reorder (M, bias, T, V, point terms), max |diff| / max |ref|, eta up to 0.3 L: same sums, other order; round-off ~1e-15 (measured 8.9e-14 worst, Craig-Bampton through the kernel; 4e-16 typical)
INVARIANT_ENERGY_RATE_REL = 1e-9  # fourth-order central difference of T + V along (q + t v, v + t a), h = 1e-5 s, vs v.Q - P_diss, / (|v.Q| + |v.b|): truncation O(h^4) (the second-order difference gives 3e-4 here: the stiff modes' rates), round-off eps E / (h scale) ~ 1e-12 (measured 1.2e-12 .. 5.0e-12)
INVARIANT_SHAPE_INTEGRAL_REL = 1e-12  # invariants (the body's Gauss rule, 2 n + 12 points) vs a 400-point rule on the analytic modes: both rules converged to round-off for these smooth integrands (measured 2.6e-15)
INVARIANT_ASSEMBLY_REL = 1e-10  # S0 fused etd2, 100 steps of 1 ms, invariant vs point-sum beam (state, tau, lam, energies), / max |ref|: round-off ~1e-15 per evaluation amplified by the KKT solves (cond ~1e4) and the stable closed loop (measured 9.3e-13 state, 1.1e-12 multipliers)
# -- flexarm scenario kind, closed-form arm as a body ---------------------
FLEXARM_POINT_FD = 1e-7  # ClosedFormBody point Jacobian / Jdot v vs central differences (h = 1e-6): truncation h^2 ~1e-12, round-off eps / h ~1e-10 relative; measured ~1e-9
FLEXARM_SAG_REL = 1e-3  # acceptance: static sag of a horizontal flexible link with payload vs the cantilever closed form; 4 clamped-mass modes, foreshortening second order in w/L = 0.02
FLEXARM_MAP_AMM_FEM_REL = 5e-3  # acceptance: frequency map AMM (4 modes/link) vs FEM (16 el., 4 modes), first four, joints locked
FLEXARM_EXACT_TIP_BODY_REL = 1e-4  # acceptance: flexible link carrying a rigid link vs the exact tip-body frequency equation (first three; measured 5e-6 AMM/FEM with 4 modes)
FLEXARM_SCENARIO_ENERGY = 1e-4  # energy_balance_rel of short flexarm runs, RK4 at 0.5 ms with held torques: the held torque's work is exact per step, RK4 truncation of the kHz modes remains (measured 2e-5..4e-5 on the shipped bang-bang run)
FLEXARM_STATIC_REST = 1e-8  # rad, rad/s: a run started in the static equilibrium with its holding torques stays there: Newton residual 1e-12 relative times the stiffness, RK4 round-off
FLEXARM_COMPILED_PY = 1e-11  # compiled RK4 loop vs ClosedFormSystem under integrate (rk4), same held torques, 200 steps: the same arithmetic in a different order (round-off)
FLEXARM_CF_ASSEMBLY_TRAJ = 1e-7  # rad, m: closed-form vs assembly model, RK4 0.5 ms over 0.1 s, the same ODE in two coordinate sets (the assembly projects onto its pins): RK4 truncation differs

# --- compiled spatial assembly (flexdyn/assembly/spatial_kernels.py, flexdyn/beam/spatial_kernels.py) --
SPATIAL_COMPILED_RUN_REL = 1e-10  # dual-arm-3d-beam: fused compiled RK4 loop vs the Python loop on the numpy reference path (q, v, lam, tau, energies), and projected velocities, max |diff| / max |ref|: the same equations in another order; round-off ~1e-15 amplified by the KKT solves (cond ~1e4) and the Gauss-Newton projection (measured 1.6e-13 v, 9.9e-13 lam over 0.1 s; single KKT solves, Schur complement vs the reference's dense LU: 9.6e-12 accelerations)
SEGMENTS_UNSPLIT_ABS = 1e-12  # SI: ClosedFormArm with segments = 1 against the default, B and H at a random state: the same kernel on the same tables (round-off of the O(1..10) entries)
ELASTICA_SEGMENTED_REL = 1e-2  # acceptance: tip displacement of a segmented cantilever (<= 8 segments, tip rotation ~0.5 rad) vs the elastica, relative to the elastica's tip displacement
SEGMENTS_SMALL_DEFLECTION_REL = 1e-3  # acceptance: max |dq| / max |q| of the joint angles over 1 s, segmented vs single-segment arm at |w|/L < 1 %
SEGMENTS_TIP_JACOBIAN_FD = 1e-7  # tip velocity J nud vs a central difference (h = 1e-6) of the tip position, 3 segments per link: truncation h^2 ~1e-12, round-off eps / h ~1e-10 (measured 5.7e-11)
SEGMENTS_TIP_DEFLECTION_REL = 0.02  # tip deflections in the link root frames, segmented vs single-segment arm, same run as SEGMENTS_SMALL_DEFLECTION_REL, relative to the largest: modal truncation and the damping model (measured 1.1e-2)
SEGMENTS_UNSPLIT_DAMPING = 1e-9  # modal_damping on an unsegmented link (clamped at nu = 0) vs the arm's modal damping of link 2: the same matrices by two routes, round-off (measured 6.2e-16)
# -- smart-beam plant and scenario (control/smart_beam.py, kind smart-beam) ----------
HYBRID_ADDITIVITY_REL = 1e-1  # acceptance: layer + DVF, zeta_hybrid - zeta_layer vs the first-order DVF increment g |r_1| / (2 omega_1) on the layered beam, increment = zeta_layer / 2
SMART_LOOP_EQUAL_REL = 1e-9  # smart_beam.simulate_loop vs vibration_feedback.simulate_sampled with the law called, same FEM modes, 500 saturated DVF steps: two exact ZOH maps (expm of different block matrices), round-off
SMART_SETTLE_CLOSED_FORM_REL = 0.05  # open-loop 2 % settle time vs ln(50) / (zeta_1 omega_1): the detector sees the envelope of a sampled multi-mode decay (higher modes, half-period quantisation of the peaks, ~1/(2 f_1 t_s) relative; measured 1.2e-2)
SMART_VOLTAGE_LIMIT_SLACK = 1e-12  # relative slack on |V| <= voltage_limit: saturated samples equal the limit up to the round-off of the clip and the output product (ppf, lqg saturate: measured peak 150.0 exactly)
FEM_BASIS_NODAL_ABS = 1e-12  # FEMBasis.shapes at nodes / mid-element vs the nodal vector and the Hermite cubic, |v| <= 9: the same Hermite evaluation, round-off (measured 0 at nodes, 1.1e-16 mid-element)
FEM_BASIS_SLOPE_ABS = 1e-9  # 1/m: FEMBasis slopes at nodes vs the nodal rotations, |theta| <= 240 on mass-normalised modes: Hermite derivative, round-off (measured 7.1e-15)
USER_SYSTEM_WELD = 1e-9  # m, rad: weld residual of the two-Panda tube run (acceptance bound; projection at the output samples, RK4 alone between them, measured 4.0e-14 m / 4.7e-15 rad over 0.25 s)
USER_SYSTEM_TUBE_F1_REL = 1e-4  # the dual-panda-tube fixed-interface (clamped-clamped) frequencies vs the Euler-Bernoulli closed form (beta1 L = 4.7300): 12 Hermite elements, measured 1.7e-5
SMART_MODAL_INVARIANCE = 1e-12  # |A T - T Lam| / (|A| |T|) of the real modal form (eigenvectors of a 24-state non-normal layered plant by LAPACK): round-off (measured 5.5e-18)
SMART_MODAL_FULL_REL = 1e-8  # simulate_loop on the modal form keeping every state vs the dense stepping, layered plant under saturated DVF, 500 steps: the same exact dynamics in two bases (E-orthogonal projection, eigenvector conditioning), round-off (measured 7.7e-10)
SMART_MODAL_TRUNCATED_TIP_REL = 1e-2  # tip history of the default modal form (4 complex pairs + 2 relaxation states of 24) vs the dense stepping, constrained Zener layer under DVF from a static deflection, relative to its peak: the dropped Ritz pairs and relaxation poles (measured 3.2e-3; 0.2 s at 10 kHz)
SMART_MODAL_BOOKS_REL = 1e-7  # the same two runs' work_diss / work_in / stored energy, relative to their largest: dissipation by endpoint Stein forms (conditioning 1 / (1 - |e^{lambda h}|^2) ~ 1e4 for the least damped of 24 poles) vs summed per step (measured 1.4e-8 / 1.5e-10 / 8.4e-10)
# -- flexible-arm inversion, feedback linearisation (flexdyn/flexarm/inversion.py, control/feedback_linearisation.py) --
FL_ERROR_RESPONSE_ABS = 1e-6  # rad, acceptance: joint error of the feedback-linearised flexible arm (law at every RK4 stage, 1 ms) vs the closed-form second-order response from 1 deg; RK4 truncation of the linear error ODE (measured 4.4e-12 at 0.5 ms)
ZERO_DYNAMICS_LOCKED_REL = 1e-6  # acceptance: zero-dynamics frequencies (central differences of the nonlinear internal dynamics, h = 1e-6) vs the locked-joint / locked-motor frequencies (eigh of the central-difference stiffness): truncation h^2, round-off eps / h^2 relative to K (measured 8e-9)
TIP_ZERO_CONTINUOUS_REL = 1e-3  # acceptance: first tip-output zero sigma_1 sqrt(rhoA L^4 / EI) of one link with 10 clamped-mass assumed modes vs the continuous zero problem's root (measured 1.9e-6)
INVERSION_IDENTITY = 1e-9  # the inversion torque fed to the KKT accelerations gives back the commanded joint accelerations, relative to max(1, |a|): a few linear solves, round-off (measured ~1e-12)
PRESCRIBED_TRACK_ABS = 1e-8  # rad: joint angles of the flexible arm under the inversion torque (RK4 1 ms, law at every stage) vs the quintic profiles; RK4 truncation of exactly linearised outputs (measured 6.3e-12)
PRESCRIBED_ENERGY = 1e-8  # energy_balance_rel of the same run (torque work integrated as a state, RK4 at 1 ms, modes up to 80 Hz; measured 2.5e-11)
# -- task-priority redundancy resolution (control/task_priority.py) --
TASK_PRIMARY_ABS = 1e-12  # acceptance: primary task J1 qdot - x1dot on the 3R arm away from singularities, damping off (unit-order rates; pseudo-inverses of well-conditioned 2x3 Jacobians, round-off)
TASK_SECONDARY_REL = 1e-10  # Nakamura's secondary: exact (full-rank J2 P1) or the lstsq solution, relative to the rates: SVD pseudo-inverse vs lstsq, round-off times cond(J2 P1) (measured ~1e-14)
# -- collision geometry of the deformed arm (flexdyn/flexarm/collision.py) --
COLLISION_CLOSED_FORM_ABS = 1e-12  # m: signed distance of an undeformed arm to a circle vs the point-segment closed form (exact chords of straight links, round-off)
COLLISION_CONVERGED_ABS = 1e-3  # m, acceptance: distance sampled until successive doublings differ by < 1 mm vs a 256-chord reference (chord error k h^2 / 8 < 1e-6 m for k < 2 1/m)
INVERSION_DECOUPLING_REL = 1e-9  # S_a^-1 vs [B^-1]_aa (block inversion) and vs the linear model's Markov parameter C A B at rest: two solves of an SPD matrix of condition ~1e6 (measured ~1e-12)
ZEROS_LOCKED_REL = 1e-6  # |transmission zeros| of the collocated outputs (Rosenbrock pencil, QZ) vs the locked frequencies, and |Re z| / |z| of zeros that must be imaginary: QZ on a 2 n_nu + nj pencil with entries from 1 to 1e6 (measured 1e-9 relative, |Re z| / |z| ~1e-13)
TASK_CLOSED_FORM_REL = 1e-12  # Chiaverini's rates vs the explicit J^T (J J^T)^-1 closed form on well-conditioned 3R Jacobians: SVD vs normal equations, round-off
TASK_POINT_JACOBIAN_FD = 1e-8  # point Jacobian J_o - [r]_x J_w vs central differences of the point position (h = 1e-6): truncation h^2, round-off eps / h ~1e-10
CONTACT_TIME_ABS = 1e-4  # s: interpolated first contact of a link sweeping at 1 rad/s sampled every 10 ms vs the closed-form instant: linear interpolation of a smooth distance, error ~ d'' dt^2 / 8 (measured 3e-6)
PRESCRIBED_CUBIC_TRACK_ABS = 1e-4  # rad: the same along cubic profiles (acceleration jump a = 9.6 rad/s^2 at both ends; the first RK4 stage takes the left limit, a rate error a dt / 6 = 1.6e-3 rad/s removed by the law's 10 Hz critically damped error dynamics: peak ~ a dt / (6 e omega) = 1e-5 rad)
PRESCRIBED_CUBIC_ENERGY = 1e-6  # energy_balance_rel along the cubic profiles: the torque jumps with the acceleration at both ends, inside an RK4 step the power is integrated across the jump with an O(dt) error (measured 1.2e-7)
S4_PAYLOAD_MODE1_REL = 1e-6  # acceptance: S4 payload table (4 assumed modes of link 2, clamped, with the payload's mass and inertia) vs a 32-element FEM beam, mode 1 (measured 4.9e-10: the basis functions are the exact clamped-with-tip-body eigenfunctions, the residue is the FEM's)
S4_PAYLOAD_MODE2_REL = 1e-5  # acceptance: the same, mode 2 (measured 1.5e-7, the 32-element FEM's discretisation error of mode 2)
S4_AMM_FEM_TIP_REL = 1e-2  # acceptance: S4 amm_vs_fem, AMM (4 modes) vs FEM (16 elements) tip deflections, fraction of the peak (measured 4.2e-7)
S4_MESH_RATE_MIN = 8.0  # S4 amm_vs_fem: rms tip-deflection error against 32 elements falls at least 8x per halving of h (Hermite cubics: frequencies converge as h^4, i.e. 16x; measured 14.7x, 15.6x, 16.9x over 2-4-8-16)
S4_ENERGY_BALANCE = 1e-4  # acceptance: S4 combinations, full-model energy_balance_rel (measured 7e-6..4e-5 horizontal, 1e-5 vertical: RK4 truncation of the kHz modes)
S4_GREENHILL_REL = 1e-2  # acceptance: first frequency of a standing / hanging heavy link at q L^3 / EI = 2 vs the self-weight column boundary-value problem solved by shooting (measured 4.9e-6 standing, 3.0e-6 hanging, 4 assumed modes)
FRAME_CLOSED_FORM_REL = 5e-3  # acceptance (S4 spatial): 8-element frame strip vs the clamped-free closed forms, bending in both planes and torsion (measured 2.1e-6 bending, 1.6e-3 torsion: linear twist elements converge as h^2)
FRAME_DYNAMIC_STIFFNESS_REL = 5e-3  # acceptance (S4 spatial): bent two-member frame, 8 elements per member, first six frequencies vs the exact dynamic-stiffness roots (measured 1.0e-4 at 45 deg, 8e-5 at 90, 7e-5 at 135)
S4_CT_EXACT_RAD = 1e-8  # acceptance: computed torque on the exact rigid model, law at every RK4 stage (1 ms), joint error vs e0 (1 + w t) exp(-w t) (measured 7e-12 at w = 10, 5.5e-11 at w = 18: RK4 truncation)
S4_FIXED_POINT = 1e-6  # acceptance: payload mismatch, rest error vs K_p e = M_hat(q)^-1 (g(q) - g_hat(q)) (rad/s^2 residual; measured 6.3e-10 after 4 s: the transient decays as exp(-5.7 t))
CLOSED_FORM_REDUCED_KERNEL = 1e-13  # closed-form chain B, H: reduced kernel (U^T Q U per body) vs the point-by-point kernel, relative: the same sums regrouped, round-off (measured 6.0e-16)
CLOSED_FORM_FUSED_RK4 = 1e-11  # closed-form chain: fused RK4 (work arrays, Cholesky) vs the reference RK4 (point kernel, LAPACK solve), 200 steps of 0.1 ms under 2 N m, relative: round-off grown over the steps (measured 2.7e-13 with 4 segments, 3.6e-14 with 1)
# -- moving bases (flexdyn/assembly/platform.py, flexdyn/flexarm/moving_base.py) ----------------
LIBRATION_PERIOD_REL = 1e-3  # acceptance: simulated libration period (zero crossings, RK4 at 12 s over two orbits) vs the elliptic closed form (measured 1.8e-9 at 5 deg, 1.2e-9 at 30 deg)
FREE_BASE_MOMENTUM_REL = 1e-9  # acceptance: momentum about the system's centre of mass over a manoeuvre from rest / peak momentum of the arm relative to the platform (RK4 at 1 ms; measured 1.6e-12 rigid, 3.9e-11 flexible links)
PINNED_LINK_PITCH_REL = 1e-6  # acceptance: pitch change of a platform carrying one rigid link pinned at its centre of mass vs the closed form, relative to the final pitch change (RK4 at 5 ms; measured 7.7e-12: truncation of a smooth 0.8 s manoeuvre)
GENERALIZED_JACOBIAN_FD_REL = 1e-5  # central differences (h = 0.1 ms) of the simulated tip pose vs J* rdot, / max |J* rdot| per row: truncation h^2 x''' / 6 (measured 4.2e-7 rigid, 4.4e-6 flexible: the modes' x''' is large)
JACOBI_INTEGRAL_REL = 1e-3  # acceptance: Jacobi-integral balance on an orbiting platform + flexible two-link arm with the orbital field on the links, passive, RK4 at 1 ms over 0.4 s (measured 3.1e-6: RK4 truncation of the elastic modes)
CLOHESSY_WILTSHIRE_REL = 1e-6  # translating platform in orbit vs the closed-form Hill / Clohessy-Wiltshire solution over one orbit, RK4 at 10 s (n h = 0.01), / max |x|, max |y| (measured 3.6e-10, 2.1e-10)
PROJECT_AT_OUTPUT_Q_REL = 1e-11  # dual-arm-3d-beam, 0.02 s: welds projected at the 5-ms samples vs after every 0.25-ms step, max |diff| / max |ref| of q: the weld drift RK4 leaves between projections (2e-12 m over 0.5 s unprojected) moved onto the manifold (measured 4.0e-13)
PROJECT_AT_OUTPUT_V_REL = 1e-6  # the same for v, relative to the slow motion's max |v| ~0.06 rad/s: the velocity projection removes the drift of A v once per sample instead of every step (measured 2.8e-8)
OBJECT_SPACE_COMPILED_REL = 1e-12  # compiled object-space kernels vs the Pinocchio/LAPACK path (terms, torques, wrenches, a slow_ctc run's channels), relative to each channel's largest value: the same equations in another summation order, round-off only (measured <= 3e-15; closure residuals are compared in absolute terms, both ~4e-16)
FLEXJOINT_DSC_TICK_REL = 1e-12  # FlexJointDSC: compiled tick vs its numpy reference over 300 samples, relative to max |tau|: the same arithmetic (a 2x2 solve, filters), round-off only
S4_POST_FREQUENCY_REL = 5e-3  # acceptance (S4 frozen_vs_varying, trajectories): frequency of a damped-sinusoid fit over >= 10 periods after a prescribed move vs the locked-joint frequency of the configuration (measured 2.5e-5 full model at the final pose, 7e-10 frozen at the initial one, 9e-5 single-link tip and torque: amplitude nonlinearity)
S4_PRESCRIBED_ENERGY = 1e-7  # S4 prescribed motions (joints prescribed, RK4 at 2 ms, 10 s): E - E0 - W_in relative to the largest kinetic energy / work (measured 9e-10 full, 1.5e-9 frozen)
S4_RESIDUAL_CLOSED_FORM_REL = 2e-2  # acceptance (S4 trajectories): single hub-driven link, fitted residual tip amplitude of mode 1 vs 4 L |Theta'(omega_1)| / (beta_1 L)^2 (measured 7.9e-5 cubic, 7.7e-5 quintic, 0.05 rad in 0.1 s: the nonlinear terms)
RATE_SPECTRUM_QUADRATURE = 1e-9  # cubic / quintic |Theta'(omega)| closed forms vs adaptive quadrature of the profile's rate (scipy quad, epsabs 1e-13): both exact to round-off
S4_SINGLE_LINK_ENERGY = 1e-4  # S4 trajectories/single_*: energy balance of the hub-driven link, RK4 at 1 ms with the 174 Hz mode at omega dt = 1.1 (measured 9.5e-6 cubic, 1.1e-6 quintic)
SMART_TIP_BODY_EXACT_REL = 1e-6  # smart-beam plant with a tip body (m, S, J) vs the exact clamped-free beam with a tip body, first four modes at 64 elements (FEM discretisation; measured 2.8e-7)
S4_ALTERNATE_ROUTES_REL = 1e-12  # alternate model over 0.04 s: compiled closed-form terms + numpy solve vs the assembly route (FlexArm coupling="alternate", minimal_form), theta and delta / max: the same equations in two codes, round-off (measured 1.8e-15)
S4_MODES_TORQUE_CHANGE_REL = 1e-2  # acceptance (S4 trajectories): rms over the move of tau(3 modes per link) - tau(2 modes) / rms tau(3 modes), short quintic, (30, 20) deg in 2 s (measured 1.4e-5; the short cubic 9.2e-4)
S4_RIGID_TORQUE_REL = 1e-2  # acceptance (S4 trajectories): long quintic on the single link (10 s, omega_1 T / 2 = 312), max |tau_flexible - tau_rigid| over the move / max |tau_rigid| (measured 6.6e-3: the modal transient of the jerk steps falls as 1 / (omega_1 T); the two-link arm over 8 s: 0.16)
SMART_FUSED_EQUAL_REL = 1e-9  # smart_beam.simulate_loop fused path (the loop's own real modal form, W conditioned up to ~2e4 for PPF) vs the numpy reference loop, bare and Zener-layered beam, open loop / saturated DVF, PPF, voltage PD, LQG, 600 steps at 10 V: round-off times cond(W) (measured 7.8e-12, PPF)
S2_BENDING_HZ_REL = 1e-9  # S2 study: first frequency of the clamped-mass basis after EI = EI_ref (f / f_ref)^2 vs the target: the frequency of a fixed-mass basis scales exactly as sqrt(EI), round-off of the generalised eigenproblem only
# -- piezo patches on flexible-arm links (flexdyn/flexarm/model.py, control/arm_lqg.py) ----------
FLEXARM_PIEZO_TF_REL = 1e-6  # acceptance: locked one-link arm (FEM, patched sections) vs the smart-beam plant / PatchedBeam model of the same clamped beam and tip body, poles and residues at matched modes (measured 9e-13 poles, 6e-13 residues: point quadrature of the floating body vs the consistent FEM mass, central-difference stiffness)
FLEXARM_PIEZO_STATIC_REL = 1e-6  # acceptance: static tip deflection per volt of the locked arm vs g l_p (L - x_c) / EI, FEM with nodes at the patch edges and every mode kept (Hermite cubics exact; measured 1.3e-12 host EI, 1.2e-11 symmetric pair with its stiffness)
FLEXARM_PIEZO_STATIC_AMM_REL = 1e-3  # acceptance: the same with 10 assumed modes, patch stiffness neglected (measured 2.4e-5)
ARM_LQG_FIXED_MISS = 0.5  # the fixed design's least damped controlled pole at the far pose, as a fraction of the target, below which it "misses" (measured 0.11: the locked first mode moves from 1.5 to 2.4 Hz)
FLEXARM_PIEZO_CLOSED_FORM = 1e-12  # compiled closed-form accelerations of a patched arm (patch mass in the point masses, Ritz / FEM stiffness) vs the assembly's minimal form, relative to max |a|: the same model in another summation order (measured 9e-15 FEM, 5.7e-14 AMM)
ARM_LQG_SAMPLED_REL = 0.05  # least damped pole of the sampled LQG loop (ZOH of the continuous compensator, 5 kHz) vs the target damping: the hold's delay omega T / 2 on the fastest design mode (90 Hz, measured 2.4 % low; at 1 kHz 32 % low, still stable)
