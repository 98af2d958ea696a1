"""Runner of ``kind = "s0-study"``: S0's composite computed-torque + velocity-feedback control of
two 3R arms carrying a flexible beam (SEEDS.md S0; controllers in :mod:`flexdyn.studies.s0.laws`).

Cases (``[s0_study] cases``, default all four):

* ``slow_ctc`` -- slow (rigid-beam) model :func:`flexdyn.studies.s0.model.s0_model`,
  state x = (X, Xd, W_in), CTC (S0 eq. 26) evaluated at EVERY integrator stage (Simulink), Heun
  at ``slow_dt`` (1 ms); the arms follow by closed-form IK; joint torques by the load
  distribution (recorded, not integrated).
* ``fast_vfc`` -- fast model :func:`flexdyn.assembly.linear.fast_model` of the coupled assembly at
  the static hold at X(0), initial deflection = first mode scaled to ``fast_peak_m`` (5 mm)
  peak, zero rate; the VFC law is continuous, so the closed loop is LINEAR and is stepped
  exactly with the matrix exponential at ``fast_dt`` (Heun at 1 ms would be unstable for the
  1.4-2.3 kHz modes: omega h up to 14.6).
* ``coupled_ctc`` -- the full coupled model (:mod:`flexdyn.assembly.planar`, the arms welded to the
  Craig-Bampton beam of ``[[beams]]``), from rest in static equilibrium at X(0)
  (:func:`flexdyn.assembly.statics.static_hold`, whose holding torques are the t < 0 input), CTC
  sampled at ``control_rate_hz`` (1 kHz) with zero-order hold, on the chord through the two
  end-effectors (joint encoders only) and applied as tau_s = J_X^T U_s (``distribution = "chord"``,
  :class:`flexdyn.studies.s0.laws.CooperativeComposite`); integrated by ``coupled_integrator`` at
  ``coupled_dt`` (shipped: ``etd2`` at 1 ms, :mod:`flexdyn.sim.exponential`: the beam's elastic and
  damping forces through the constrained inverse mass, plus the fast law, form the exactly
  integrated linear part, re-linearised every ``coupled_linearize_every`` steps; checked against RK4
  at 62.5 us, and more accurate in the elastic coordinates than RK4 at 0.125 ms,
  tests/test_s0_study.py).
* ``coupled_composite`` -- the same plus the fast law evaluated CONTINUOUSLY (every stage):
  ``coupled_fast_law = "boundary"`` (default) the end-moment feedback of the beam's end-slope
  rates (:class:`flexdyn.studies.s0.laws.BoundaryRateFeedback`, fed the held beam's interface rates,
  equal to the encoder form w_i - theta' on the welds), or ``"uniform"`` S0's F_ff channel on
  the fixed-interface modal rates (unstable on the coupled model: tests/test_s0_study.py).

Metrics: ``rmse_x_m``, ``rmse_y_m``, ``rmse_theta_rad`` (RMS of X_d - X over every
recorded sample), ``settle_time_s`` (the later of the times after which |(e_x, e_y)| and |e_theta|
stay within 2 % of their largest values; None if either never does within the run),
``vibration_peak_m`` and ``vibration_suppressed_time_s`` (time after which max_s |v_f(s)| stays
below 2 % of its peak; None if it never does), both as defined in :mod:`flexdyn.sim.metrics`;
``max_joint_torque_nm``, ``max_internal_force_n``,
``max_constraint_residual_m`` / ``_rad``, ``energy_balance_rel``, ``wall_time_s``,
``realtime_factor`` (simulated / wall time of the case's simulation).

Vibratory part v_f (coupled cases): the beam's modal equations (rows of M a + h = Q for the
fixed-interface modes eta_m, on which the end loads do no work) read
K_mm eta_m = Q_m(t) - M_mm eta_m'' with Q_m everything but the elastic force and the modal
inertia (frame and interface accelerations, gravity, velocity terms: "the current loads"). The
quasi-static deflection is eta_qs = K_mm^-1 Q_m, so v_f(s) = Phi_m(s) (eta_m - eta_qs) =
-Phi_m(s) K_mm^-1 M_mm eta_m'' (eta_m'' from the constrained dynamics at each recorded sample).
The constraint-mode part (end slopes, driven by the arms) is quasi-static by this definition.
In ``fast_vfc`` the state IS S0's fast variable: v_f = Phi_m eta_m. Stations: 41, s in [0, L].
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg

from flexdyn.assembly import linear
from flexdyn.assembly import object_space as osm
from flexdyn.assembly.planar import (
    _PROJECT_ITER,
    _PROJECT_TOL,
    AssemblySystem,
    constrained_dynamics,
    modal_inertia_forces,
)
from flexdyn.assembly.statics import static_hold
from flexdyn.control.sampled import ZeroOrderHold
from flexdyn.errors import (
    FlexdynError,
    ScenarioError,
    SimulationDivergedError,
    SingularConfigurationError,
)
from flexdyn.runners.assembly import build_assembly, max_internal_force
from flexdyn.runners.object_space import ObjectSpaceSystem, compiled_ctc_integrator
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import register_runner, rewrap_error, run_cases, simulate_system
from flexdyn.scenario.schema import Field, positive, register_table
from flexdyn.sim.exponential import ExponentialStepper
from flexdyn.sim.integrators import (
    METHODS,
    IntegratorSettings,
    Trajectory,
    compile_seconds,
    integrate,
    new_trajectory,
    single_threaded_blas,
)
from flexdyn.sim.metrics import settle_time, suppressed_time
from flexdyn.sim.result import SimulationResult
from flexdyn.studies.s0.kernels import s0_closed_loop
from flexdyn.studies.s0.laws import (
    BoundaryRateFeedback,
    CompositeMeasurement,
    CooperativeComposite,
    ModalVelocityFeedback,
    ObjectComputedTorque,
    ObjectMeasurement,
    S0Reference,
)
from flexdyn.studies.s0.model import S0_LAYOUT, s0_model

__all__ = ["CASES", "CoupledTorque", "coupled_closed_loop", "elastic_modes", "SlowCTCSystem",
           "run_s0", "plot_s0", "settle_time",
           "suppressed_time", "tracking_metrics", "simulate_slow", "simulate_fast",
           "simulate_coupled", "build_s0", "coupled_loop_matrices", "sampled_loop"]

CASES = ("slow_ctc", "fast_vfc", "coupled_ctc", "coupled_composite")
STATIONS = 41


def _cases(v: Any) -> str | None:
    bad = [c for c in v if c not in CASES]
    return None if not bad and v else f"a non-empty list of {', '.join(CASES)}"


S0_STUDY = {
    "cases": Field("list_str", default=list(CASES), check=_cases),
    "duration": Field("float", default=10.0, check=positive, doc="s (every case)"),
    "fast_duration": Field("float", default=1.0, check=positive,
                           doc="s, used instead of duration when FLEXDYN_FAST=1"),
    "pose0": Field("vector", length=3, default=[0.0, 0.0, 0.1], doc="X(0) [m, m, rad]"),
    "amplitude": Field("float", default=0.1, doc="reference X_d = (a sin t, a cos t + c, th), m"),
    "offset_y": Field("float", default=0.1, doc="c, m"),
    "Kp": Field("vector", length=3, default=[900.0, 900.0, 900.0], check=positive,
                doc="1/s^2"),
    "Kv": Field("vector", length=3, default=[60.0, 60.0, 60.0], check=positive, doc="1/s"),
    "slow_dt": Field("float", default=1e-3, check=positive, doc="Heun step of slow_ctc, s"),
    "fast_dt": Field("float", default=1e-4, check=positive, doc="exact step of fast_vfc, s"),
    "fast_peak_m": Field("float", default=5e-3, check=positive, doc="initial first-mode peak"),
    "vfc_k": Field("float", default=1.0, check=positive),
    "vfc_lambda": Field("float", default=2.0, check=positive,
                        doc="S0: 80 (see flexdyn/studies/s0/laws.py)"),
    "vfc_beta": Field("float", default=-0.5),
    "control_rate_hz": Field("float", default=1000.0, check=positive, doc="CTC sampling"),
    "distribution": Field("str", default="chord", choices=("chord", "weighted"),
                          doc="coupled cases: tau_s = J_X^T U_s or the weighted distribution"),
    "coupled_fast_law": Field("str", default="boundary", choices=("boundary", "uniform"),
                              doc="coupled_composite: end-slope rate feedback or S0's F_ff"),
    "boundary_gain": Field("float", default=2.0, check=positive,
                           doc="c of the boundary fast law [N m s/rad]"),
    "coupled_integrator": Field("str", default="rk4", choices=METHODS,
                                doc="integrator of the coupled cases"),
    "coupled_dt": Field("float", default=2e-4, check=positive, doc="integrator step, s"),
    "coupled_linearize_every": Field("int", default=100, check=positive,
                                     doc="etd2: steps between re-linearisations"),
    "output_dt": Field("float", default=1e-3, check=positive, doc="recording interval, s"),
}
register_table("s0_study", Field("table", default={}, table=S0_STUDY))


# --------------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------------
def tracking_metrics(t: np.ndarray, X: np.ndarray, Xd_ref: np.ndarray) -> dict[str, float]:
    """rmse_x_m, rmse_y_m, rmse_theta_rad and settle_time_s of e = X_d - X (N, 3)."""
    e = Xd_ref - X
    rms = np.sqrt(np.mean(e ** 2, axis=0))
    parts = (settle_time(t, np.hypot(e[:, 0], e[:, 1])), settle_time(t, e[:, 2]))
    ts = None if None in parts else max(parts)  # None: not settled within the run
    return {"rmse_x_m": float(rms[0]), "rmse_y_m": float(rms[1]),
            "rmse_theta_rad": float(rms[2]), "settle_time_s": ts}


# --------------------------------------------------------------------------------------------
# slow model
# --------------------------------------------------------------------------------------------
class SlowCTCSystem(ObjectSpaceSystem):
    """The slow model x = (X, Xd, W_in) (7,) under the CTC evaluated at every stage:
    Xdd = M_cr^-1 (U_s - c_cr - G_cr), W_in' = U_s . Xd. Outputs as
    :class:`~flexdyn.runners.object_space.ObjectSpaceSystem` plus ``X_ref``, ``tau``
    (load distribution) and ``f_o`` (grasp wrenches on the beam)."""

    def __init__(self, model: osm.ObjectSpaceModel, ctc: ObjectComputedTorque) -> None:
        super().__init__(model, np.zeros(3), stop_margin=0.0, stop_det=0.0)
        self.ctc = ctc
        self._m = ObjectMeasurement(np.zeros(3), np.zeros(3), None)
        self.units.update({"X_ref": "m, m, rad", "tau": "N m", "f_o": "N, N, N m"})

    def _u(self, t: float, X: np.ndarray, Xd: np.ndarray, q: np.ndarray) -> np.ndarray:
        m = self._m
        m.X, m.Xd, m.q = X, Xd, q
        return self.ctc(t, m)

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        X, Xd = x[0:3], x[3:6]
        q, M, c, G = self._terms(X, Xd)
        U = self._u(t, X, Xd, q)
        dx = np.empty(7)
        dx[0:3] = Xd
        dx[3:6] = np.linalg.solve(M, U - c - G)
        dx[6] = U.dot(Xd)
        return dx

    def outputs(self, t: float, x: np.ndarray) -> dict[str, Any]:
        out = super().outputs(t, x)
        X, Xd, q = out["X"], out["Xd"], out["q"]
        U = self._u(t, X, Xd, q)
        qd = osm.joint_velocity(self.model, self.data, q, X, Xd)
        tau = osm.distribute(self.model, self.data, q, qd, U)
        out.update(U=U, tau=tau, X_ref=self.ctc.reference(t)[0],
                   f_o=osm.grasp_wrenches(self.model, self.data, q, qd, tau),
                   closure=np.abs(osm.closure_residual(self.model, self.data, q, X)))
        return out


def simulate_slow(model: osm.ObjectSpaceModel, ctc: ObjectComputedTorque, X0: Any,
                  settings: IntegratorSettings, progress: bool | None = None,
                  compiled: bool = True) -> SimulationResult:
    """Run ``slow_ctc`` (any integrator settings: the tests use Heun and adaptive). With
    ``compiled`` (default) and the law following :class:`S0Reference`, fixed-step runs take
    the compiled loop (:func:`~flexdyn.runners.object_space.compiled_ctc_integrator`: the same
    trajectory and channels to round-off); else, or with ``compiled=False``, the Python
    system :class:`SlowCTCSystem` through :func:`flexdyn.sim.integrators.integrate`."""
    system = SlowCTCSystem(model, ctc)
    x0 = system.initial_state(X0, np.zeros(3))
    integrator = None
    ref = ctc.reference
    if compiled and type(ref) is S0Reference:
        integrator = compiled_ctc_integrator(model, ref.amplitude, ref.omega,
                                             (0.0, ref.offset_y), ref.theta, ctc.Kp, ctc.Kv)
    res = simulate_system(system, x0, settings, progress, integrator=integrator)
    res.metrics.update(tracking_metrics(res.t, res["X"], res["X_ref"]))
    res.metrics["max_joint_torque_nm"] = float(np.max(np.abs(res["tau"])))
    res.metrics["max_internal_force_n"] = osm.max_internal_force_n(model, res["X"], res["f_o"])
    cl = res["closure"]
    res.metrics["max_constraint_residual_m"] = float(np.max(cl[:, [0, 1, 3, 4]]))
    res.metrics["max_constraint_residual_rad"] = float(np.max(cl[:, [2, 5]]))
    return res


# --------------------------------------------------------------------------------------------
# fast model
# --------------------------------------------------------------------------------------------
def simulate_fast(fast: linear.FastModel, vfc: ModalVelocityFeedback, basis: Any,
                  theta: float, peak: float, duration: float, dt: float, output_dt: float
                  ) -> SimulationResult:
    """Run ``fast_vfc``: z' = (A_f + B_load K) z, the continuous VFC (f_f = -F_ff^+ g . eta')
    folded into the linear closed loop and stepped exactly, z_{k+1} = expm(A_cl dt) z_k.
    ``basis``: the beam's basis (shapes of the modal columns after the interface ones)."""
    n, nb = fast.n, fast.n_interface
    s = np.linspace(0.0, basis.props.length, STATIONS)
    Phi_s = basis.shapes(s, "v", 0)[:, nb:]  # (41, n)
    w2, V = scipy.linalg.eigh(fast.K_mm, fast.M_mm)
    shape = V[:, 0]
    eta0 = shape * (peak / float(np.max(np.abs(Phi_s @ shape))))
    f_dir = vfc.end_forces(theta, 1.0)  # f_f per unit u
    K = np.zeros((6, 2 * n))
    K[:, n:] = -np.outer(f_dir, vfc.gain)
    A_cl = np.asarray(fast.A_f) + np.asarray(fast.B_load) @ K
    start = time.perf_counter()
    every = int(round(output_dt / dt))  # a whole number: check_s0_settings
    nsteps = int(math.ceil(duration / dt - 1e-9))
    step = scipy.linalg.expm(A_cl * dt)
    z = np.concatenate([eta0, np.zeros(n)])
    rec = [z.copy()]
    for k in range(nsteps):
        z = step @ z
        if (k + 1) % every == 0:
            rec.append(z.copy())
    wall = time.perf_counter() - start
    Z = np.asarray(rec)
    t = np.arange(len(Z)) * dt * every
    eta, etad = Z[:, :n], Z[:, n:]
    u = -etad @ vfc.gain
    vf = eta @ Phi_s.T
    T = 0.5 * np.einsum("ki,ij,kj->k", etad, fast.M_mm, etad)
    Vp = 0.5 * np.einsum("ki,ij,kj->k", eta, fast.K_mm, eta)
    res = SimulationResult(t=t, channels={"eta": eta, "eta_dot": etad, "v_f": vf,
                                          "u": u, "f_f": np.outer(u, f_dir),
                                          "modal_energy": T + Vp},
                           units={"eta": "modal", "eta_dot": "modal/s", "v_f": "m (41 stations)",
                                  "u": "m/s^2", "f_f": "N, N, N m", "modal_energy": "J"})
    amp = np.max(np.abs(vf), axis=1)
    res.metrics.update(vibration_peak_m=float(amp.max()),
                       vibration_suppressed_time_s=suppressed_time(t, amp),
                       max_end_force_n=float(np.max(np.abs(res["f_f"]))),
                       energy_balance_rel=None, wall_time_s=wall,
                       realtime_factor=duration / wall if wall > 0 else None,
                       simulated_time_s=float(t[-1]))
    cl = vfc.closed_loop()
    for i in range(n):
        res.metrics[f"mode{i + 1}_freq_hz"] = float(cl.omega[i] / (2 * math.pi))
        res.metrics[f"mode{i + 1}_zeta"] = float(cl.zeta[i]) if cl.reachable[i] else 0.0
        res.metrics[f"mode{i + 1}_reachable"] = bool(cl.reachable[i])
    return res


# --------------------------------------------------------------------------------------------
# coupled model
# --------------------------------------------------------------------------------------------
class CoupledTorque:
    """Actuator input of the coupled assembly: the composite law's slow part sampled every
    ``period`` s with zero-order hold (latched in :meth:`latch`, called by the integrator
    before each step), the fast part (if any) evaluated at every stage. Measurement: joint
    encoders (q, qd of both arms), the beam's chord angle, its fixed-interface modal rates and
    its end-slope rates (the Craig-Bampton interface coordinates). The slow part goes through
    the library's sampled-data actuator (:class:`~flexdyn.control.sampled.ZeroOrderHold`:
    sample k at t_k = k period from an integer counter, the law handed t_k); one object per
    run, :meth:`reset` to reuse it."""

    def __init__(self, asm: Any, beam: str, law: CooperativeComposite, period: float,
                 n_interface: int, fast: bool) -> None:
        self.law = law
        self.period = float(period)
        self.fast = fast
        self.nv = asm.nv
        bs = asm.slices[beam]
        self._th = bs.start + 2
        self._eta = slice(bs.start + 3 + n_interface, bs.stop)
        # the held beam's interface coordinates are its end slopes (left, right)
        self._slopes = slice(bs.start + 3, bs.start + 5) if n_interface == 2 else None
        self._G: np.ndarray | None = None
        self.reset()
        n = bs.stop - self._eta.start
        self.m = CompositeMeasurement(np.zeros(6), np.zeros(6), 0.0, np.zeros(n))

    def _meas(self, q: np.ndarray, v: np.ndarray) -> CompositeMeasurement:
        m = self.m
        m.q, m.qd, m.theta, m.eta_dot = q[:6], v[:6], float(q[self._th]), v[self._eta]
        m.slope_rate = v[self._slopes] if self._slopes is not None else None
        return m

    def _sample(self, tk: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.law.slow(tk, self._meas(q, v))

    def reset(self) -> None:
        """Forget the held command and the sample count (a new run from t = 0)."""
        self.hold = ZeroOrderHold(self._sample, self.period)

    @property
    def held(self) -> np.ndarray | None:
        """The held slow command (6,) [N m] (None before the first sample)."""
        return self.hold.held

    @held.setter
    def held(self, value: np.ndarray | None) -> None:
        self.hold.held = value

    @property
    def ticks(self) -> int:
        """Samples taken so far."""
        return self.hold.clock.taken

    @ticks.setter
    def ticks(self, value: int) -> None:
        self.hold.clock.taken = int(value)

    @property
    def k_next(self) -> int:
        """Index of the next sample, due at t = k_next period."""
        return self.hold.clock.k

    @k_next.setter
    def k_next(self, value: int) -> None:
        self.hold.clock.k = int(value)

    def latch(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """Sample the slow law if sample k_next is due at the step start t [s]."""
        self.hold.latch(t, q, v)

    def _linear_fast_gain(self) -> np.ndarray | None:
        """G_v (nv, nv) with tau_f = G_v v when the fast law is linear in v (the boundary law
        read from the end-slope rates: tau_f = Jw^T (-c w_slope)); None otherwise."""
        if not self.fast:
            return np.zeros((self.nv, self.nv))
        fast = self.law.vfc
        if (self._slopes is None or not isinstance(fast, BoundaryRateFeedback)
                or fast._Jw is None):
            return None
        if self._G is None:
            G = np.zeros((self.nv, self.nv))
            for k, j in enumerate(range(self._slopes.start, self._slopes.stop)):
                e = np.zeros(2)
                e[k] = 1.0
                G[:6, j] = fast.torques_from_slopes(e)
            self._G = G
        return self._G

    def affine_gains(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(tau_0, G_v): over the current hold the input is tau = tau_0 + G_v v exactly
        (held slow command + linear fast law), or None (fast law not linear in v): the
        fused ``etd2`` step of :meth:`AssemblySystem.etd2_step` needs it."""
        G = self._linear_fast_gain()
        if G is None or self.held is None:
            return None
        tau0 = np.zeros(self.nv)
        tau0[:6] = self.held
        return tau0, G

    def feedback_gains(self, t: float, q: np.ndarray, v: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """(G_q, G_v) (nv, nv): the fast law's derivative in v (central differences, step
        1e-6 m/s or rad/s; exact for the linear boundary law) and G_q = 0 (its position
        dependence, if any, stays in the remainder): the linear feedback the ``etd2``
        integrator folds into its exact linear part (:meth:`AssemblySystem.linear_part`)."""
        n = self.nv
        G = self._linear_fast_gain()
        if G is not None:
            return np.zeros((n, n)), G
        Gv = np.zeros((n, n))
        if self.fast:
            h = 1e-6
            for j in range(n):
                vp = np.array(v, dtype=float)
                vp[j] += h
                fp = np.array(self.law.fast(t, self._meas(q, vp)))
                vp[j] -= 2.0 * h
                Gv[:6, j] = (fp - self.law.fast(t, self._meas(q, vp))) / (2.0 * h)
        return np.zeros((n, n)), Gv

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if self.held is None:
            self.latch(t, q, v)
        tau = np.zeros(self.nv)
        tau[:6] = self.held
        if self.fast:
            tau[:6] += self.law.fast(t, self._meas(q, v))
        return tau


def coupled_loop_matrices(asm: Any, beam: str, q0: np.ndarray, law: CooperativeComposite,
                          sampled: bool = True, h: float = 1e-7
                          ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The linearised coupled loop of :func:`coupled_closed_loop` as matrices.

    Parameters
    ----------
    asm, beam, q0, law, h :
        As :func:`coupled_closed_loop`.
    sampled : bool
        True: the plant with the fast law only, and the slow law's input and gain apart;
        False: the whole law continuous inside the plant.

    Returns
    -------
    A : ndarray, shape (2 nv, 2 nv)
        Jacobian of the vector field in x = (q, v) [1/s, mixed units].
    B : ndarray, shape (2 nv, 6) or None
        Jacobian with respect to the held actuator torques [N m] (None unless ``sampled``).
    K : ndarray, shape (6, 2 nv) or None
        Jacobian of the slow law's torques with respect to x (None unless ``sampled``); the
        CTC is affine in its gains, so K is affine in (Kp, Kv).
    """
    nb = len(getattr(asm.by_name[beam].body.basis, "interface_dofs", ()))
    n = asm.nv
    N = 2 * n
    torque = CoupledTorque(asm, beam, law, 1.0, nb, True)
    slow = not sampled
    held = np.zeros(n)

    def tau_fn(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        m = torque._meas(q, v)
        tau = held.copy()
        tau[:6] += law.fast(t, m)
        if slow:
            tau[:6] += law.slow(t, m)
        return tau

    system = AssemblySystem(asm, torque=tau_fn)
    x0 = np.concatenate([q0, np.zeros(n), [0.0, 0.0]])
    A = np.empty((N, N))
    K = np.empty((6, N))
    for i in range(N):
        xp, xm = x0.copy(), x0.copy()
        xp[i] += h
        xm[i] -= h
        A[:, i] = (system.rhs(0.0, xp)[:N] - system.rhs(0.0, xm)[:N]) / (2 * h)
        if not slow:
            K[:, i] = (law.slow(0.0, torque._meas(xp[:n], xp[n:N]))
                       - law.slow(0.0, torque._meas(xm[:n], xm[n:N]))) / (2 * h)
    if slow:
        return A, None, None
    B = np.empty((N, 6))
    for j in range(6):
        held[:] = 0.0
        held[j] = h
        fp = system.rhs(0.0, x0)[:N]
        held[j] = -h
        fm = system.rhs(0.0, x0)[:N]
        B[:, j] = (fp - fm) / (2 * h)
    return A, B, K


def sampled_loop(A: np.ndarray, B: np.ndarray, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of the plant (A, B) under a zero-order hold of period T = 1/rate_hz:
    Phi = e^{A T}, Gamma = int_0^T e^{A s} ds B, from one matrix exponential of the augmented
    matrix [[A, B], [0, 0]] T (Franklin, Powell & Workman, *Digital Control of Dynamic
    Systems*, 3rd ed., sec. 4.3)."""
    N, m = B.shape
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((m, N + m))]]) / rate_hz)
    return E[:N, :N], E[:N, N:]


def coupled_closed_loop(asm: Any, beam: str, q0: np.ndarray, law: CooperativeComposite,
                        rate_hz: float | None = None, h: float = 1e-7) -> np.ndarray:
    """Eigenvalues of the coupled closed loop linearised at the configuration q0 at rest.

    Finite differences (central, step ``h``) of the :class:`AssemblySystem` vector field in the
    redundant coordinates x = (q, v) (2 nv). ``rate_hz`` None: the whole law continuous
    (eigenvalues s, 1/s). Else the sampled-data loop of the study: the slow part held over
    T = 1/rate_hz (zero-order hold), the fast part continuous inside the plant; returns the
    multipliers mu of x_{k+1} = (Phi + Gamma K) x_k, Phi = e^{A T}, Gamma = int_0^T e^{A s} ds B
    (Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, 3rd ed., sec. 4.3).
    Constraint-drift directions of the redundant coordinates give s = 0 / mu = 1 (marginal, not
    physical); elastic modes are the pairs with |Im s| > 0 (or |arg mu| > 0).
    Linearised at q0 whether or not it is an equilibrium of the law (the Jacobian of the vector
    field); use a gravity-free assembly for a true equilibrium."""
    A, B, K = coupled_loop_matrices(asm, beam, q0, law, sampled=rate_hz is not None, h=h)
    if rate_hz is None:
        return np.linalg.eigvals(A)
    Phi, Gamma = sampled_loop(A, B, rate_hz)
    return np.linalg.eigvals(Phi + Gamma @ K)


def elastic_modes(eig: np.ndarray, rate_hz: float | None = None, min_hz: float = 10.0
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frequency [Hz], damping ratio, growth rate [1/s]) of the oscillatory closed-loop
    eigenvalues above ``min_hz`` (one per conjugate pair, ascending frequency) from
    :func:`coupled_closed_loop`; for multipliers (``rate_hz`` given) s = ln(mu) rate_hz, the
    frequency then aliased into [0, rate_hz/2]."""
    s = eig if rate_hz is None else np.log(eig.astype(complex)) * rate_hz
    s = s[s.imag > 2 * math.pi * min_hz]
    s = s[np.argsort(s.imag)]
    return s.imag / (2 * math.pi), -s.real / np.abs(s), s.real


def _vibration_coupled(res: SimulationResult, asm: Any, beam: str, fb: Any) -> np.ndarray:
    """max_s |v_f(s, t)| (N,) with v_f = -Phi_m K_mm^-1 M_mm eta_m'' (module docstring).

    M_mm eta_m'' at every recorded sample in one compiled loop
    (``planar.modal_inertia_forces``; else one compiled constrained-dynamics call per sample,
    M read from the assembly's work array: the beam's block is the beam's own mass matrix,
    ``FloatingBeam.mass_matrix``); the map -Phi_m K_mm^-1 is formed once and applied to all
    samples in one product."""
    nb = len(getattr(fb.basis, "interface_dofs", ()))
    bs = asm.slices[beam]
    e0 = bs.start + 3 + nb  # first fixed-interface modal coordinate
    s = np.linspace(0.0, fb.length, STATIONS)
    Phi = fb.basis.shapes(s, "v", 0)[:, nb:]
    Kmm = np.asarray(fb.K)[nb:, nb:]
    G = -np.linalg.solve(Kmm, Phi.T).T  # (STATIONS, m): -Phi_m K_mm^-1 (K_mm symmetric)
    Q, V, TAU = (np.ascontiguousarray(res[key], dtype=float) for key in ("q", "v", "tau"))
    w = np.empty((len(res.t), bs.stop - e0))
    if not modal_inertia_forces(asm, Q, V, TAU, e0, bs.stop, w):
        for k in range(len(res.t)):
            a, _ = constrained_dynamics(asm, Q[k], V[k], TAU[k])
            # the call left M at this sample in the assembly's work array
            w[k] = asm._M[e0:bs.stop, e0:bs.stop] @ a[e0:bs.stop]
    vf = w @ G.T
    res.channels["v_f"] = vf
    res.units["v_f"] = "m (41 stations, chord frame)"
    return np.max(np.abs(vf), axis=1)


def _compiled_loop_tables(law: CooperativeComposite, torque: CoupledTorque, system: AssemblySystem,
                          settings: IntegratorSettings) -> tuple | None:
    """The controller's constants for :func:`flexdyn.studies.s0.kernels.s0_closed_loop`
    when the coupled run can go through it: etd2, one step per control period, the chord CTC
    with the compiled tick (planar-chain arm terms) on S0's reference, a linear fast law (or
    none), an assembly of planar arms and compiled beams. None otherwise (Python loop)."""
    G = torque._linear_fast_gain()
    ctc, model = law.ctc, law.ctc.model
    if (settings.method != "etd2" or abs(torque.period - settings.dt) > 1e-12 * settings.dt
            or G is None or law.distribution != "chord" or not law.compiled
            or law._tick_tables is None or type(ctc.reference) is not S0Reference
            or system.asm._chains is None or system.loads or any(system.baumgarte)
            or not system.projection
            or abs(settings.n_steps * settings.dt - settings.duration) > 1e-9 * settings.dt):
        return None
    r = ctc.reference
    return (*law._tick_tables, np.ascontiguousarray(model._p, dtype=float), model.M_o,
            model.G_o, ctc.Kp, ctc.Kv, np.array([r.amplitude, r.omega, r.offset_y, r.theta]),
            float(model.det_tol)), G


def integrate_compiled(system: AssemblySystem, x0: np.ndarray, settings: IntegratorSettings,
                       progress: bool | None = None) -> Trajectory:
    """:func:`flexdyn.sim.integrators.integrate` for the coupled S0 closed loop, with the
    control tick and the etd2 steps in ONE compiled call per re-linearisation interval
    (:func:`flexdyn.studies.s0.kernels.s0_closed_loop`): the same trajectory (to
    round-off: tests/test_s0_study.py), recorded at every step, the same divergence contract
    (SimulationDivergedError carrying the partial trajectory; a singular arm Jacobian at the
    tick stops it as the Python tick's SingularConfigurationError would). Falls back to
    ``integrate`` when the loop is not eligible (:func:`_compiled_loop_tables`) or when the
    recording interval is not the step. ``progress`` is not shown on the compiled path. The
    torque callback is reset (:meth:`CoupledTorque.reset`) and left as the Python loop would
    leave it (last command, sample count). ``stats["compiled_loop"] = 1`` marks the path."""
    torque = system.torque
    if not isinstance(torque, CoupledTorque) or not isinstance(torque.law, CooperativeComposite):
        return integrate(system, x0, settings, progress=progress)
    law = torque.law
    got = _compiled_loop_tables(law, torque, system, settings)
    if got is None or settings.record_every != 1:
        return integrate(system, x0, settings, progress=progress)
    ctl, G = got
    asm = system.asm
    n, nc = asm.nv, asm.nc
    h, N = settings.dt, settings.n_steps
    traj = new_trajectory()
    if traj.store is not None:
        traj.store.set_units(dict(system.units))
    stepper = ExponentialStepper(system, settings.linearize_every)
    x = np.array(x0, dtype=float)
    held = np.zeros(6)
    torque.reset()  # the kernel samples every step from t = 0
    limits = single_threaded_blas()
    limits.__enter__()
    compiled0 = compile_seconds(install=False)
    start = time.perf_counter()
    try:
        system.begin_step(0.0, x)
        traj.record(0.0, x, system.outputs(0.0, x))
        k = 0
        while k < N:
            t = k * h
            stepper.linearize(t, x)
            stepper.functions(h)
            nk = min(stepper.every, N - k)
            ox, ot, ol, oe = (np.empty((nk, x.size)), np.empty((nk, n)), np.empty((nk, nc)),
                              np.empty((nk, 4)))
            try:
                done, status = s0_closed_loop(
                    x, t, h, nk, G, asm._Dq_full, stepper.L, stepper.E, stepper.P1,
                    stepper.P2, stepper.idx, _PROJECT_TOL, _PROJECT_ITER, settings.max_state,
                    *ctl, *asm._chains, asm._kc, asm._kpt, asm._ftab, asm._M, asm._h,
                    asm._pose, asm._PJ, asm._pbias, asm._att, asm._att_off, asm._phi, asm._A,
                    asm._ad, asm._K, asm._rhs, ox, ot, ol, oe, held)
            except np.linalg.LinAlgError:
                # singular KKT inside the chunk: redo it step by step in Python (same steps)
                # so that every row up to the failing step is kept, then raise from there
                asm._stamp += 1
                torque.k_next = k  # the sample at t is due again
                x = _python_steps(system, stepper, traj, x, k, nk, h, N, settings)
                k += nk
                continue
            asm._stamp += 1  # the kernel overwrote the assembly's work arrays
            oe[:done, 1] += asm._chain_V0
            traj.record_rows(
                [(k + j + 1) * h if k + j + 1 < N else settings.duration for j in range(done)],
                ox[:done],
                {"q": ox[:done, :n], "v": ox[:done, n:2 * n], "tau": ot[:done],
                 "lam": ol[:done], "kinetic_energy": oe[:done, 0],
                 "potential_energy": oe[:done, 1], "work_in": ox[:done, 2 * n],
                 "work_diss": ox[:done, 2 * n + 1], "residual_m": oe[:done, 2],
                 "residual_rad": oe[:done, 3]})
            stepper.n_steps += done
            stepper.n_fused += done
            # the controller's state as the Python loop leaves it: the sample at t = 0 was
            # latched above, the kernel sampled at every step start
            torque.ticks += done - (1 if k == 0 else 0)
            torque.k_next = k + done
            if done:
                x = ox[done - 1].copy()
                torque.held = held.copy()
            if status == 1:
                raise SingularConfigurationError(
                    f"chord CTC: expected |det J_i| >= {law.ctc.model.det_tol:g} for both arms, "
                    f"got a singular arm at t = {(k + done) * h:.6g} s",
                    expected=law.ctc.model.det_tol, got="singular")
            if status == 2:  # the step was taken (as integrate counts it), its state rejected
                stepper.n_steps += 1
                torque.ticks += 1
                tf = (k + done + 1) * h
                raise SimulationDivergedError(
                    f"simulation diverged at t = {tf:.6g} s: state non-finite or |x|_inf above "
                    f"the divergence limit {settings.max_state:.3g}", t=tf, trajectory=traj)
            k += done
    except SingularConfigurationError as exc:
        if traj.n_total == 0:
            raise  # nothing computed yet: the error as it is (as integrate does)
        raise SimulationDivergedError(f"simulation stopped at t = {traj.t_last:.6g} s: "
                                      f"{type(exc).__name__}: {exc}", t=traj.t_last,
                                      trajectory=traj, status="failed") from exc
    finally:
        traj.compile_time_s = compile_seconds(install=False) - compiled0
        traj.wall_time_s = time.perf_counter() - start - traj.compile_time_s
        limits.__exit__(None, None, None)
        traj.flush()
        traj.n_rhs = 2 * stepper.n_fused
        traj.stats = dict(stepper.stats(0), compiled_loop=1)
    return traj


def _python_steps(system: AssemblySystem, stepper: ExponentialStepper, traj: Trajectory,
                  x: np.ndarray, k: int, nk: int, h: float, N: int,
                  settings: IntegratorSettings) -> np.ndarray:
    """Steps k .. k + nk - 1 through the Python tick and the per-step fused kernel (the
    compiled loop's operations), recording each; used to recover the rows of a chunk in
    which the compiled loop met a singular system. Raises where that step fails (a
    SingularConfigurationError, as the per-step path does); returns the last state."""
    for j in range(k, k + nk):
        t = j * h
        system.begin_step(t, x)
        x = stepper(system.rhs, t, x, h)
        t1 = (j + 1) * h if j + 1 < N else settings.duration
        x = system.project(t1, x)
        traj.record(t1, x, system.outputs(t1, x))
    return x


def simulate_coupled(asm: Any, beam: str, fb: Any, q0: np.ndarray, law: CooperativeComposite,
                     settings: IntegratorSettings, rate_hz: float, fast: bool,
                     hold: np.ndarray, model: osm.ObjectSpaceModel,
                     progress: bool | None = None) -> SimulationResult:
    """Run a coupled case from the static hold q0 (hold: its torques, for the record)."""
    nb = len(getattr(fb.basis, "interface_dofs", ()))
    torque = CoupledTorque(asm, beam, law, 1.0 / rate_hz, nb, fast)
    system = AssemblySystem(asm, torque=torque)
    x0 = np.concatenate([q0, np.zeros(asm.nv), [0.0, 0.0]])
    try:
        res = simulate_system(system, x0, settings, progress, integrator=integrate_compiled)
    except SimulationDivergedError as exc:
        res = exc.result
    bs = asm.slices[beam]
    X = res["q"][:, bs][:, :3]
    ref = law.ctc.reference
    Xr = np.array([ref(t)[0] for t in res.t])
    res.channels["X"] = X
    res.channels["X_ref"] = Xr
    res.units.update(X="m, m, rad (beam chord frame)", X_ref="m, m, rad")
    res.metrics.update(tracking_metrics(res.t, X, Xr))
    res.channels["boundary_wrench"] = -res["lam"]
    res.units["boundary_wrench"] = "N|N m (wrench of arm on beam, world axes)"
    res.metrics["max_joint_torque_nm"] = float(np.max(np.abs(res["tau"][:, :6])))
    res.metrics["max_internal_force_n"] = max_internal_force(res, asm, {beam: fb})
    amp = _vibration_coupled(res, asm, beam, fb)
    res.metrics["vibration_peak_m"] = float(amp.max())
    res.metrics["vibration_suppressed_time_s"] = suppressed_time(res.t, amp)
    res.metrics["control_ticks"] = torque.ticks
    res.metrics["beam_modes"] = fb.n - nb
    if res.status != "ok":
        res.metrics["diverged_at_s"] = float(res.t[-1])
    return res


# --------------------------------------------------------------------------------------------
# study
# --------------------------------------------------------------------------------------------
def coupled_settings(st: dict, duration: float) -> IntegratorSettings:
    """The coupled cases' integrator settings from ``[s0_study]`` (also used by the bench)."""
    return IntegratorSettings(st["coupled_integrator"], st["coupled_dt"], duration,
                              st["output_dt"], linearize_every=st["coupled_linearize_every"])


def build_s0(scenario: Scenario) -> dict[str, Any]:
    """Everything the study needs: slow model, CTC, coupled assembly and its static hold at
    X(0), the fast model there and the VFC (keys: model, ctc, asm, beam, fb, hold, fast, vfc)."""
    d = scenario.data
    st = d["s0_study"]
    if len(d.get("beams", [])) != 1:
        raise ScenarioError(f"{scenario.path}: beams: expected one [[beams]] table, got "
                            f"{len(d.get('beams', []))}", file=str(scenario.path), key="beams",
                            expected=1, got=len(d.get("beams", [])))
    ref = S0Reference(amplitude=st["amplitude"], offset_y=st["offset_y"])
    bspec = d["beams"][0]
    asm, q_ik, info = build_assembly(scenario)
    beam = bspec["name"]
    fb = info["beams"][beam]
    L = fb.length
    layout = osm.DualArmLayout(
        bases=tuple((r["base"]["xyz"][0], r["base"]["xyz"][1], r["base"]["rpy"][2])
                    for r in d["robots"]), elbows=S0_LAYOUT.elbows)
    model = s0_model(layout, mass=fb.mass_total, length=L,
                         gravity=tuple(d["world"]["gravity"]))
    ctc = ObjectComputedTorque(model, ref, Kp=st["Kp"], Kv=st["Kv"])
    try:
        hold = static_hold(asm, beam, st["pose0"], q_seed=q_ik)
    except FlexdynError as exc:
        raise rewrap_error(exc, scenario, "s0_study.pose0 (static hold)") from exc
    fast = linear.fast_model(asm, beam, hold.q)
    vfc = ModalVelocityFeedback.from_fast_model(fast, fb.mass_total, theta=st["pose0"][2],
                                                lam=st["vfc_lambda"], k=st["vfc_k"],
                                                beta=st["vfc_beta"])
    coupled_fast = (BoundaryRateFeedback(model, st["boundary_gain"])
                    if st["coupled_fast_law"] == "boundary" else vfc)
    return {"model": model, "ctc": ctc, "asm": asm, "beam": beam, "fb": fb, "hold": hold,
            "fast": fast, "vfc": vfc, "coupled_fast": coupled_fast}


def run_s0(scenario: Scenario, progress: bool | None = None) -> dict[str, SimulationResult]:
    """Run the cases of ``[s0_study]`` (FLEXDYN_FAST=1: ``fast_duration`` instead of
    ``duration``)."""
    st = scenario.data["s0_study"]
    T = st["fast_duration"] if os.environ.get("FLEXDYN_FAST") == "1" else st["duration"]
    check_s0_settings(scenario, T)
    parts = build_s0(scenario)
    return run_cases(st["cases"], lambda case: _run_case(case, st, parts, T, progress))


def _whole_steps(scenario: Scenario, key: str, interval: float, step_key: str,
                 step: float) -> None:
    ratio = interval / step
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ScenarioError(f"{scenario.path}: s0_study.{key}: expected a whole number of "
                            f"s0_study.{step_key} = {step:g} s, got {interval:g} s "
                            f"({ratio:.6g} steps)", file=str(scenario.path),
                            key=f"s0_study.{key}", expected=f"k * {step:g}", got=interval)


def check_s0_settings(scenario: Scenario, duration: float) -> None:
    """Every case's integrator settings checked before anything runs: output interval and
    control period whole numbers of their steps (never rounded), the run bounds; errors name
    the file and the ``[s0_study]`` key."""
    st = scenario.data["s0_study"]
    cases = st["cases"]
    if "fast_vfc" in cases:
        _whole_steps(scenario, "output_dt", st["output_dt"], "fast_dt", st["fast_dt"])
    coupled = [c for c in cases if c.startswith("coupled_")]
    if coupled:
        _whole_steps(scenario, "control_rate_hz", 1.0 / st["control_rate_hz"], "coupled_dt",
                     st["coupled_dt"])
    made = []
    if "slow_ctc" in cases:
        made.append(("slow_dt", lambda: IntegratorSettings("heun", st["slow_dt"], duration,
                                                           st["output_dt"])))
    if coupled:
        made.append(("coupled_dt", lambda: coupled_settings(st, duration)))
    for dt_key, make in made:
        try:
            make()
        except FlexdynError as exc:
            name = getattr(exc, "name", "")
            key = dt_key if name == "dt" else name
            raise rewrap_error(exc, scenario, f"s0_study.{key}") from exc


def _run_case(case: str, st: dict, parts: dict, T: float, progress: bool | None
              ) -> SimulationResult:
    """One case of the study (a diverged coupled case comes back with its status)."""
    if case == "slow_ctc":
        return simulate_slow(parts["model"], parts["ctc"], st["pose0"],
                             IntegratorSettings("heun", st["slow_dt"], T, st["output_dt"]),
                             progress)
    if case == "fast_vfc":
        return simulate_fast(parts["fast"], parts["vfc"], parts["fb"].basis, st["pose0"][2],
                             st["fast_peak_m"], T, st["fast_dt"], st["output_dt"])
    law = CooperativeComposite(parts["ctc"], parts["coupled_fast"] if case == "coupled_composite"
                      else None, distribution=st["distribution"])
    return simulate_coupled(parts["asm"], parts["beam"], parts["fb"], parts["hold"].q, law,
                            coupled_settings(st, T), st["control_rate_hz"],
                            case == "coupled_composite", parts["hold"].tau, parts["model"],
                            progress)


# --------------------------------------------------------------------------------------------
# plots
# --------------------------------------------------------------------------------------------
def plot_s0(out_dir: Path, scenario: Scenario, results: dict[str, SimulationResult]
            ) -> list[Path]:
    """S0 figs. 9-11 (x0, y0, theta tracking), 12 (errors), 14 (vibration v_f), plus joint
    torques, boundary forces and reduced (slow_ctc) vs coupled. Returns the files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexdyn.scenario.plots import save_figure

    out_dir = Path(out_dir)
    files: list[Path] = []

    def save(fig: Any, name: str) -> None:
        save_figure(fig, out_dir / name, files)

    track = [c for c in ("slow_ctc", "coupled_ctc", "coupled_composite") if c in results]
    labels = ("x0 [m]", "y0 [m]", "theta [rad]")
    for k, fig_no in enumerate((9, 10, 11)):
        fig, ax = plt.subplots(figsize=(7, 3.2))
        for j, c in enumerate(track):
            r = results[c]
            ax.plot(r.t, r["X"][:, k], color=f"C{j}", label=c)
        if track:
            r = results[track[0]]
            ax.plot(r.t, r["X_ref"][:, k], "k--", lw=1, label="desired")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(labels[k])
        ax.set_title(f"S0 fig. {fig_no}: {labels[k].split()[0]} tracking")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        save(fig, f"fig{fig_no}_{labels[k].split()[0]}_tracking.png")
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
    for j, c in enumerate(track):
        r = results[c]
        e = r["X_ref"] - r["X"]
        for k in range(3):
            axes[k].plot(r.t, e[:, k], color=f"C{j}", label=c)
    for k in range(3):
        axes[k].set_ylabel("e_" + labels[k])
        axes[k].grid(True, alpha=0.3)
        axes[k].set_xlim(0, 1.0)
    axes[0].legend(fontsize=7)
    axes[0].set_title("S0 fig. 12: tracking errors (first second)")
    axes[-1].set_xlabel("t [s]")
    save(fig, "fig12_tracking_errors.png")
    vib = [c for c in ("fast_vfc", "coupled_ctc", "coupled_composite") if c in results]
    if vib:
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for j, c in enumerate(vib):
            r = results[c]
            v = r["v_f"]
            ax.plot(r.t, v[:, v.shape[1] // 2], color=f"C{j}", label=f"{c}: v_f(L/2)")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("v_f [m]")
        ax.set_xlim(0, 1.0)
        ax.set_title("S0 fig. 14: vibratory deflection at mid-span")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        save(fig, "fig14_vibration.png")
    cv = [c for c in ("coupled_ctc", "coupled_composite") if c in results]
    if cv:  # what the fast law buys: the vibration envelope of the coupled cases, log scale
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for j, c in enumerate(cv):
            r = results[c]
            amp = np.max(np.abs(r["v_f"]), axis=1)
            ax.semilogy(r.t, np.maximum(amp, 1e-12), color=f"C{j + 1}", label=c)
        ax.set_xlim(0, 0.3)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("max_s |v_f| [m]")
        ax.set_title("coupled model: vibratory deflection envelope (fast law on / off)")
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=7)
        save(fig, "coupled_vibration.png")
    tq = [c for c in ("slow_ctc", "coupled_ctc", "coupled_composite") if c in results]
    if tq:
        fig, axes = plt.subplots(len(tq), 1, sharex=True, figsize=(7, 2.6 * len(tq)),
                                 squeeze=False)
        for ax, c in zip(axes[:, 0], tq, strict=True):
            r = results[c]
            ax.plot(r.t, r["tau"][:, :6])
            ax.set_ylabel(f"{c}\ntau [N m]")
            ax.grid(True, alpha=0.3)
        axes[-1, 0].set_xlabel("t [s]")
        save(fig, "joint_torques.png")
    bw = [c for c in ("coupled_ctc", "coupled_composite") if c in results]
    if bw or "slow_ctc" in results:
        fig, ax = plt.subplots(figsize=(7, 3.5))
        if "slow_ctc" in results:
            r = results["slow_ctc"]
            ax.plot(r.t, np.hypot(r["f_o"][:, 0], r["f_o"][:, 1]), "k", lw=1,
                    label="slow_ctc |F1| (rigid)")
        for j, c in enumerate(bw):
            r = results[c]
            w = r["boundary_wrench"]
            ax.plot(r.t, np.hypot(w[:, 0], w[:, 1]), color=f"C{j}", label=f"{c} |F1|")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("left boundary force [N]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        save(fig, "boundary_forces.png")
    if "slow_ctc" in results and bw:
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(7, 6))
        rs = results["slow_ctc"]
        for j, c in enumerate(bw):
            r = results[c]
            n = min(len(r.t), len(rs.t))
            for k in range(3):
                axes[k].plot(r.t[:n], r["X"][:n, k] - rs["X"][:n, k], color=f"C{j}",
                             label=f"{c} - slow_ctc")
        for k in range(3):
            axes[k].set_ylabel("d" + labels[k])
            axes[k].grid(True, alpha=0.3)
        axes[0].legend(fontsize=7)
        axes[0].set_title("reduced (slow model) vs coupled model")
        axes[-1].set_xlabel("t [s]")
        save(fig, "reduced_vs_coupled.png")
    return files


register_runner("s0-study", run_s0, plotter=plot_s0)
