"""Implicit trapezoidal rule (flexdyn.sim.integrators, method "trapezoidal"; Hairer & Wanner,
Solving ODEs II, sec. IV.3/IV.6/IV.8): no numerical damping and the exact frequency warping on an
undamped oscillator far beyond RK4's stability limit, order 2 against the principal error
function, a stiff fast/slow system, the planar S0 assembly against RK4, the ZOH hook, the
counters, and the failure paths."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flexdyn.errors import NonPhysicalError, SimulationDivergedError, UsageError
from flexdyn.sim.integrators import METHODS, IntegratorSettings, integrate
from helpers import s0_flexible
from tolerances import (
    TRAPEZOID_ENERGY_ROUNDOFF,
    TRAPEZOID_FAST_AMPLITUDE_REL,
    TRAPEZOID_ORDER_RATIO,
    TRAPEZOID_PRINCIPAL_ERROR_REL,
    TRAPEZOID_S0_ORDER_RATIO,
    TRAPEZOID_WARP_REL,
)


class Oscillator:
    """q'' = -w^2 q, state (q, q'); optional exact Jacobian; counts rhs calls."""

    units: dict[str, str] = {}

    def __init__(self, w: float, exact_jacobian: bool = False) -> None:
        self.w = w
        self.calls = 0
        if exact_jacobian:
            self.jacobian = lambda t, x: np.array([[0.0, 1.0], [-w * w, 0.0]])

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        self.calls += 1
        return np.array([x[1], -self.w**2 * x[0]])

    def outputs(self, t: float, x: np.ndarray) -> dict:
        return {}


def trap(dt: float, duration: float, **kw) -> IntegratorSettings:
    return IntegratorSettings(method="trapezoidal", dt=dt, duration=duration, **kw)


def test_method_registered() -> None:
    # flexdyn/scenario/format.py validates [simulation].integrator against METHODS
    assert "trapezoidal" in METHODS
    for bad in ({"jacobian_every": 0}, {"newton_max_iter": 0}, {"jacobian_theta": 1.0},
                {"newton_tol": -1.0}):
        with pytest.raises(NonPhysicalError):
            trap(1e-3, 1.0, **bad)


@pytest.mark.parametrize("exact_jacobian", [True, False])
def test_undamped_oscillator_no_numerical_damping(exact_jacobian: bool) -> None:
    """w = 2 pi 1 kHz at h = 1 ms (w h = 6.28, RK4 needs < 2.83): the trapezoidal map is the
    Cayley transform of a skew matrix in (w q, q'), a rotation by 2 atan(w h / 2) per step, so
    the energy is conserved to round-off over 1e4 steps and the numerical frequency is the
    warped (2/h) atan(w h / 2)."""
    w, h, n = 2.0 * np.pi * 1000.0, 1e-3, 10_000
    sysm = Oscillator(w, exact_jacobian)
    # forward-difference Jacobians are exact to ~1e-8 only: the Newton iteration must close the
    # rest, so ask for convergence to round-off (the default rtol would leave 1e-9 per step)
    traj = integrate(sysm, np.array([1.0, 0.0]), trap(h, n * h, newton_tol=1e-14),
                     progress=False)
    X = np.asarray(traj.x)
    assert len(X) == n + 1
    E = 0.5 * (X[:, 1] ** 2 + w**2 * X[:, 0] ** 2)
    drift = np.max(np.abs(E / E[0] - 1.0))
    assert drift < TRAPEZOID_ENERGY_ROUNDOFF, drift
    z = w * X[:, 0] - 1j * X[:, 1]  # = w e^{i w_num t} for q = cos(w_num t)
    phase = np.unwrap(np.angle(z))
    w_num = np.polyfit(np.arange(n + 1) * h, phase, 1)[0]
    w_warp = (2.0 / h) * np.arctan(w * h / 2.0)
    assert abs(w_num / w_warp - 1.0) < TRAPEZOID_WARP_REL, w_num / w_warp - 1.0
    # ... which is far from w: the warping is real, not a coincidence with the exact solution
    assert w_warp / w < 0.45
    # counters: exactly the calls the system saw
    assert traj.stats["rhs_calls"] == sysm.calls == traj.n_rhs
    assert traj.stats["steps"] == n
    assert traj.stats["jacobian_evals"] == int(np.ceil(n / IntegratorSettings().jacobian_every))
    if exact_jacobian:
        # linear problem, exact J: the predictor x0 + h W^-1 f0 is the solution, one call/step
        assert traj.stats["newton_iterations_mean"] == 1.0
        assert traj.stats["rhs_calls"] == n + 1
    with pytest.raises(SimulationDivergedError):
        integrate(Oscillator(w), np.array([1.0, 0.0]),
                  IntegratorSettings(method="rk4", dt=h, duration=0.1), progress=False)


class Pendulum:
    units: dict[str, str] = {}

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        return np.array([x[1], -np.sin(x[0])])

    def outputs(self, t: float, x: np.ndarray) -> dict:
        return {}


def pendulum_error_function(theta0: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact state x(T) and principal error function E(T) of the trapezoidal rule on
    theta'' = -sin theta: x_h(T) - x(T) = h^2 E(T) + O(h^4) (symmetric method),
    E' = J(x) E + x'''/12, E(0) = 0 (local error -h^3 x'''/12, Hairer-Norsett-Wanner I, II.8)."""

    def aug(t: float, y: np.ndarray) -> np.ndarray:
        th, om = y[:2]
        J = np.array([[0.0, 1.0], [-np.cos(th), 0.0]])
        x3 = np.array([-np.cos(th) * om, np.sin(th) * om**2 + np.sin(th) * np.cos(th)])
        return np.concatenate([[om, -np.sin(th)], J @ y[2:] + x3 / 12.0])

    sol = solve_ivp(aug, (0.0, T), [theta0, 0.0, 0.0, 0.0], method="DOP853", rtol=1e-13,
                    atol=1e-14)
    return sol.y[:2, -1], sol.y[2:, -1]


def test_order_two_on_the_pendulum() -> None:
    T = 2.0
    x_ref, E = pendulum_error_function(1.0, T)
    errs = []
    for h in (0.04, 0.02, 0.01):
        traj = integrate(Pendulum(), np.array([1.0, 0.0]), trap(h, T, newton_tol=1e-13),
                         progress=False)
        e = traj.x[-1] - x_ref
        errs.append(np.linalg.norm(e))
        dev = np.max(np.abs(e / h**2 - E)) / np.max(np.abs(E))
        assert dev < TRAPEZOID_PRINCIPAL_ERROR_REL, (h, dev)
    lo, hi = TRAPEZOID_ORDER_RATIO
    for a, b in zip(errs, errs[1:], strict=False):
        assert lo < a / b < hi, a / b


# stiff fast/slow system: a pendulum carrying a stiff spring-mass, 1 kHz, undamped
W_FAST, EPS, KAPPA, A_FREE = 2.0 * np.pi * 1000.0, 1.0, 0.5, 1e-3


class Mixed:
    """theta' = om, om' = -sin theta - EPS (y - KAPPA sin theta), y' = u,
    u' = -W^2 (y - KAPPA sin theta). The slow momentum p = om - EPS u / W^2 obeys p' = -sin theta
    exactly, and theta' = p + EPS u / W^2: the free fast oscillation (amplitude A_FREE) reaches
    theta only through a ripple EPS A_FREE / W^2 ~ 2.5e-11 rad (om carries EPS A_FREE / W ~ 1.6e-7,
    unresolvable at h = 1 ms, which is why p rather than om is compared)."""

    units: dict[str, str] = {}

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        th, om, y, u = x
        s = y - KAPPA * np.sin(th)
        return np.array([om, -np.sin(th) - EPS * s, u, -W_FAST**2 * s])

    def outputs(self, t: float, x: np.ndarray) -> dict:
        return {}


def slow(x: np.ndarray) -> np.ndarray:
    return np.array([x[0], x[1] - EPS * x[3] / W_FAST**2])


def test_stiff_mixed_system_slow_states() -> None:
    """At h = 1 ms (W h = 6.3: RK4 diverges) the slow states follow the DOP853 reference with
    the pendulum's order-2 error h^2 E(T): the stiff undamped mode neither destabilises nor
    pollutes them (its own effect on (theta, p) is O(EPS/W^2) ~ 1e-8 relative)."""
    T, h = 1.0, 1e-3
    x0 = np.array([1.0, 0.0, KAPPA * np.sin(1.0) + A_FREE, 0.0])
    with pytest.raises(SimulationDivergedError):
        integrate(Mixed(), x0, IntegratorSettings(method="rk4", dt=h, duration=T),
                  progress=False)
    ref = solve_ivp(lambda t, x: Mixed().rhs(t, x), (0.0, T), x0, method="DOP853", rtol=1e-11,
                    atol=1e-14)
    _, E = pendulum_error_function(1.0, T)
    traj = integrate(Mixed(), x0, trap(h, T, newton_tol=1e-12), progress=False)
    e = slow(traj.x[-1]) - slow(ref.y[:, -1])
    dev = np.max(np.abs(e / h**2 - E)) / np.max(np.abs(E))
    assert dev < TRAPEZOID_PRINCIPAL_ERROR_REL, (e, h**2 * E, dev)
    # the fast oscillation keeps its amplitude (no numerical damping)
    X = np.asarray(traj.x)
    s = X[:, 2] - KAPPA * np.sin(X[:, 0])  # spring stretch and its rate
    sd = X[:, 3] - KAPPA * np.cos(X[:, 0]) * X[:, 1]
    amp = np.sqrt(s**2 + (sd / W_FAST) ** 2)
    assert np.max(np.abs(amp / A_FREE - 1.0)) < TRAPEZOID_FAST_AMPLITUDE_REL


# ---------------------------------------------------------------------------------------------
# planar assemblies
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def s0_parts():
    import flexdyn.studies.s0.runner as s0_runner
    from flexdyn.scenario.loader import load_scenario
    from helpers import REPO

    sc = load_scenario(REPO / "flexdyn" / "scenarios" / "s0.toml")
    sc.data["beams"][0]["modes"] = 4  # highest coupled mode 2.9 kHz (s0.toml's note)
    return s0_runner.build_s0(sc)


def test_s0_coupled_assembly_against_rk4(s0_parts) -> None:
    """The S0 coupled assembly (two arms welded to the 4-mode flexible beam) under constant
    torques (static hold + 2 N m at both shoulders) over 0.05 s: trapezoidal at 1 and 0.5 ms
    against RK4 at 0.05 ms (itself checked against RK4 at 0.1 ms): the differences fall at
    second order, the welds hold to round-off after projection, and the counters add up."""
    from flexdyn.assembly.planar import AssemblySystem

    asm, hold = s0_parts["asm"], s0_parts["hold"]
    n = asm.nv
    bs = asm.slices[s0_parts["beam"]]
    tau = hold.tau.copy()
    tau[0] += 2.0
    tau[3] += 2.0
    sysm = AssemblySystem(asm, torque=lambda t, q, v: tau.copy())
    x0 = np.concatenate([hold.q, np.zeros(n), [0.0, 0.0]])
    T = 0.05

    def run(method: str, h: float) -> tuple[np.ndarray, dict]:
        traj = integrate(sysm, x0, IntegratorSettings(method=method, dt=h, duration=T,
                                                      output_dt=1e-3), progress=False)
        _, X, ch = traj.arrays()
        return X, {**traj.stats, "res_m": float(ch["residual_m"].max()),
                   "res_rad": float(ch["residual_rad"].max())}

    Xr, _ = run("rk4", 5e-5)
    Xr2, _ = run("rk4", 1e-4)
    diffs = {}
    for h in (1e-3, 5e-4):
        X, st = run("trapezoidal", h)
        assert st["res_m"] < 1e-12 and st["res_rad"] < 1e-12
        assert st["steps"] == round(T / h)
        assert st["rhs_calls"] == pytest.approx(st["rhs_calls_per_step"] * st["steps"])
        assert st["newton_retries"] == 0
        diffs[h] = (np.max(np.abs(X[:, :6] - Xr[:, :6])),
                    np.max(np.abs(X[:, bs][:, 3:] - Xr[:, bs][:, 3:])))
    ref_err = (np.max(np.abs(Xr2[:, :6] - Xr[:, :6])),
               np.max(np.abs(Xr2[:, bs][:, 3:] - Xr[:, bs][:, 3:])))
    lo, hi = TRAPEZOID_S0_ORDER_RATIO
    for i in range(2):  # joint angles [rad], beam modal coordinates
        assert ref_err[i] < 1e-3 * diffs[5e-4][i]  # the reference is exact at this scale
        ratio = diffs[1e-3][i] / diffs[5e-4][i]
        assert lo < ratio < hi, (i, diffs, ratio)
    assert np.ptp(Xr[:, :6], axis=0).max() > 1e-2  # the arms really move


def passive_flexible():
    """Two S0 arms holding a Craig-Bampton beam (2 modes, undamped), released from a
    horizontal undeformed beam under gravity (``helpers.s0_flexible``)."""
    from flexdyn.assembly.planar import AssemblySystem

    asm, qa, _ = s0_flexible()
    return AssemblySystem(asm), np.concatenate([qa, np.zeros(asm.nv), [0.0, 0.0]])


def test_passive_flexible_energy_balance() -> None:
    """energy_balance_rel under trapezoidal falls at second order with h (the integrator adds
    no energy error of its own beyond its truncation; at HEAD's kernels: 1.9e-6 at 1 ms,
    1.2e-7 at 0.25 ms over 0.03 s)."""
    from flexdyn.scenario.runner import simulate_system

    sysm, x0 = passive_flexible()
    eb = {}
    for h in (1e-3, 5e-4):
        res = simulate_system(sysm, x0, trap(h, 0.03, output_dt=1e-3), False)
        assert res.metrics["max_constraint_residual_m"] < 1e-12
        eb[h] = res.metrics["energy_balance_rel"]
    lo, hi = TRAPEZOID_S0_ORDER_RATIO
    assert lo < eb[1e-3] / eb[5e-4] < hi, eb
    assert eb[1e-3] < 1e-4, eb  # h^2-size: (w1 h)^2 / 12 x (elastic share) at 260 Hz, 1 ms


# ---------------------------------------------------------------------------------------------
# hooks and failure paths
# ---------------------------------------------------------------------------------------------
def test_zero_order_hold_latched_once_per_step() -> None:
    """begin_step latches u = t_k once per step; every rhs call inside the step (the Newton
    iterations, the Jacobian columns) sees that held value."""

    class Held:
        units: dict[str, str] = {}

        def __init__(self) -> None:
            self.u = 0.0
            self.latched: list[float] = []
            self.seen: list[tuple[float, float]] = []

        def begin_step(self, t: float, x: np.ndarray) -> None:
            self.u = t
            self.latched.append(t)

        def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
            self.seen.append((t, self.u))
            return np.array([self.u, -x[1]])  # x1 decays: a Newton iteration that matters

        def outputs(self, t: float, x: np.ndarray) -> dict:
            return {}

    h = Held()
    traj = integrate(h, np.array([0.0, 1.0]), trap(0.1, 1.0), progress=False)
    assert len(h.latched) == 10
    assert np.allclose(h.latched, np.arange(10) * 0.1, atol=1e-15)
    # trapezoid of the held constant is exact: x0(1) = 0.1 * (0 + 0.1 + ... + 0.9) = 0.45
    assert traj.x[-1][0] == pytest.approx(0.45, abs=1e-14)
    # x1' = -x1 with R(-h) = (1 - h/2) / (1 + h/2)
    assert traj.x[-1][1] == pytest.approx((0.95 / 1.05) ** 10, rel=1e-10)
    # step k evaluates the rhs only at t_k (f0, Jacobian columns) and t_k + h (Newton), always
    # with the command latched at t_k
    for t, u in h.seen:
        assert min(abs(t - u), abs(t - u - 0.1)) < 1e-12, (t, u)
    assert any(abs(t - u - 0.1) < 1e-12 for t, u in h.seen)


def test_nan_rhs_raises_with_partial_trajectory() -> None:
    class Breaks(Oscillator):
        def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
            if t > 0.5:
                return np.full(2, np.nan)
            return super().rhs(t, x)

    with pytest.raises(SimulationDivergedError) as info:
        integrate(Breaks(2.0), np.array([1.0, 0.0]), trap(1e-2, 1.0), progress=False)
    err = info.value
    assert "trapezoidal" in str(err)
    assert err.t == pytest.approx(0.51, abs=1e-9)
    partial = err.trajectory
    assert len(partial.t) == 51 and np.isfinite(np.asarray(partial.x)).all()
    assert partial.stats["jacobian_evals"] >= 1


def test_retract_system_is_refused() -> None:
    class OnManifold(Oscillator):
        def retract(self, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
            return x + dx

    with pytest.raises(UsageError, match="trapezoidal"):
        integrate(OnManifold(2.0), np.array([1.0, 0.0]), trap(1e-2, 1.0), progress=False)
