"""The ``etd2`` integrator (flexdyn.sim.exponential, ETD2RK of Cox & Matthews 2002): exact on
linear systems with affine forcing whatever omega h, second order on a stiff nonlinear problem
when L carries the stiff part, and the fused S0 assembly step equal to the Python path."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from flexdyn.errors import NonPhysicalError, UsageError
from flexdyn.sim.integrators import IntegratorSettings, integrate
from tolerances import ETD_FUSED_REL, ETD_LINEAR_EXACT, ETD_ORDER_RATIO, KERNEL_EQUIV_REL


class ForcedOscillators:
    """Two coupled damped oscillators (omega up to 2 pi 3 kHz) under f(t) = b + c t:
    x' = A x + b + c t, whose linear part is A itself (etd2 must be exact)."""

    def __init__(self) -> None:
        w = 2 * np.pi * np.array([65.0, 2900.0])
        K = np.diag(w**2) + 1e5 * np.array([[1.0, -1.0], [-1.0, 1.0]])
        D = np.diag(2 * np.array([0.01, 0.1]) * w)
        self.A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -D]])
        self.b = np.array([0.0, 0.0, 3.0, -1.0])
        self.c = np.array([0.0, 0.0, -20.0, 50.0])
        self.units = {"x": "m|m/s"}

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.A @ x + self.b + self.c * t

    def linear_part(self, t: float, x: np.ndarray) -> np.ndarray:
        return self.A

    def outputs(self, t: float, x: np.ndarray) -> dict:
        return {"x": x.copy()}

    def exact(self, t: float, x0: np.ndarray) -> np.ndarray:
        """x(t) from the augmented exponential (state, 1, t)."""
        n = x0.size
        Z = np.zeros((n + 2, n + 2))
        Z[:n, :n] = self.A
        Z[:n, n] = self.b
        Z[:n, n + 1] = self.c
        Z[n + 1, n] = 1.0
        return (scipy.linalg.expm(Z * t) @ np.concatenate([x0, [1.0, 0.0]]))[:n]


def test_exact_on_linear_system_with_affine_forcing() -> None:
    """omega h = 18 for the 2.9 kHz mode at h = 1 ms: far beyond any explicit method's
    stability, yet etd2 reproduces the exact solution (the linear part is integrated exactly
    and phi_1, phi_2 make constant and linear forcing exact)."""
    sys_ = ForcedOscillators()
    x0 = np.array([1e-3, -2e-3, 0.5, 0.0])
    tr = integrate(sys_, x0, IntegratorSettings("etd2", 1e-3, 0.2))
    t, x, _ = tr.arrays()
    want = np.array([sys_.exact(tk, x0) for tk in t])
    assert np.abs(x - want).max() <= ETD_LINEAR_EXACT * np.abs(want).max()
    assert tr.stats["rhs_calls_per_step"] == 2.0


class StiffPendulum:
    """A stiff damped oscillator (2.9 kHz) driven by and driving a pendulum (nonlinear, slow):
    y'' = -w^2 y - 2 z w y' + a sin(p),  p'' = -(g/l) sin(p) + e y (a = 5e3, e = 0.5: the
    oscillator's quasi-static response feeds back on the pendulum), with L the oscillator's
    linear part plus the pendulum's stiffness at the linearisation state; the remainder N
    carries the rest of the pendulum and the coupling."""

    w = 2 * np.pi * 2900.0
    z = 0.02
    units = {"x": "-"}

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        y, p, yd, pd = x
        return np.array([yd, pd, -self.w**2 * y - 2 * self.z * self.w * yd + 5e3 * np.sin(p),
                         -9.81 * np.sin(p) + 0.5 * y])

    def linear_part(self, t: float, x: np.ndarray) -> np.ndarray:
        L = np.zeros((4, 4))
        L[0, 2] = L[1, 3] = 1.0
        L[2, 0] = -self.w**2
        L[2, 2] = -2 * self.z * self.w
        L[3, 1] = -9.81 * np.cos(x[1])  # the pendulum's local stiffness: L depends on x
        return L

    def outputs(self, t: float, x: np.ndarray) -> dict:
        return {"x": x.copy()}


@pytest.mark.parametrize("every", [1, 7])
def test_second_order_on_stiff_nonlinear_problem(every: int) -> None:
    """Halving h divides the error by ~4 (second order, Hochbruck & Ostermann 2010) with
    omega h = 18, 9 and 4.6 for the stiff mode, whether L is refreshed every step or held for
    7 steps (a stale L only moves terms between L and the remainder: the order must hold)."""
    sys_ = StiffPendulum()
    x0 = np.array([0.0, 1.0, 0.0, 0.0])
    T = 0.4
    ref = solve_ivp(sys_.rhs, (0.0, T), x0, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    errs = []
    for h in (1e-3, 5e-4, 2.5e-4):
        tr = integrate(sys_, x0, IntegratorSettings("etd2", h, T, linearize_every=every))
        errs.append(np.abs(tr.arrays()[1][-1] - ref).max())
    lo, hi = ETD_ORDER_RATIO
    assert lo <= errs[0] / errs[1] <= hi and lo <= errs[1] / errs[2] <= hi


def test_etd2_needs_a_linear_part_and_positive_refresh() -> None:
    class NoLinear:
        units = {"x": "-"}

        def rhs(self, t, x):
            return -x

        def outputs(self, t, x):
            return {"x": x}

    with pytest.raises(UsageError, match="linear_part"):
        integrate(NoLinear(), np.ones(2), IntegratorSettings("etd2", 1e-3, 0.01))
    with pytest.raises(NonPhysicalError, match="linearize_every"):
        IntegratorSettings("etd2", 1e-3, 0.01, linearize_every=0)


def test_fused_s0_step_equals_python_path() -> None:
    """The compiled ETD2 + projection + outputs kernel (AssemblySystem.etd2_step) against the
    stepper's Python path on the S0 coupled composite case, 0.3 s from the static hold."""
    import flexdyn.studies.s0.runner as s0r
    from flexdyn.assembly import planar as P
    from flexdyn.scenario.loader import load_scenario
    from flexdyn.studies.s0.laws import CooperativeComposite

    parts = s0r.build_s0(load_scenario("s0"))
    asm = parts["asm"]
    law = CooperativeComposite(parts["ctc"], parts["coupled_fast"], distribution="chord")
    x0 = np.concatenate([parts["hold"].q, np.zeros(asm.nv), [0.0, 0.0]])
    runs = []
    for mode in ("fused", "python", "opaque"):
        torque = s0r.CoupledTorque(asm, "beam", law, 1e-3, 2, True)
        if mode == "opaque":  # a callback without affine_gains: the kernel must not be used

            class Opaque:
                __call__, latch = torque.__call__, torque.latch
                feedback_gains = torque.feedback_gains

            system = P.AssemblySystem(asm, torque=Opaque())
        else:
            system = P.AssemblySystem(asm, torque=torque)
        if mode == "python":
            system.etd2_step = lambda *args: None  # the stepper falls back to rhs
        tr = integrate(system, x0, IntegratorSettings("etd2", 1e-3, 0.3, linearize_every=100))
        assert tr.stats["fused_steps"] == (300 if mode == "fused" else 0)
        runs.append(tr.arrays())
    (_, xf, cf), (_, xp, cp), (_, xo, _) = runs
    # the same path for (q, v); W_in differs: without affine_gains the held command's work is
    # the trapezoid of tau . v, with it tau_0 . dq exactly (AssemblySystem.begin_step)
    qv = slice(0, 2 * asm.nv)
    assert np.abs(xo[:, qv] - xp[:, qv]).max() <= KERNEL_EQUIV_REL * np.abs(xp).max()
    assert np.abs(xf - xp).max() <= ETD_FUSED_REL * np.abs(xp).max()
    for key in ("tau", "lam", "kinetic_energy", "potential_energy"):
        assert np.abs(cf[key] - cp[key]).max() <= ETD_FUSED_REL * np.abs(cp[key]).max()
    assert cf["residual_m"].max() < P._PROJECT_TOL and cp["residual_m"].max() < P._PROJECT_TOL


def test_fused_outputs_with_out_of_plane_gravity() -> None:
    """With a gravity component along z the arms' Pinocchio potential has a constant
    -sum m g_z z that the planar-chain kernel leaves out; the fused step's recorded
    potential_energy adds it back (the same channel as the Python outputs at that state)."""
    import flexdyn.studies.s0.runner as s0r
    from flexdyn.assembly import planar as P
    from flexdyn.scenario.loader import load_scenario
    from flexdyn.studies.s0.laws import CooperativeComposite

    sc = load_scenario("s0")
    sc.data["world"]["gravity"] = [0.0, -9.81, -2.0]
    for r in sc.data["robots"]:  # bases 0.3 m off the motion plane: COM heights z = 0.3 m
        r["base"]["xyz"][2] = 0.3
    parts = s0r.build_s0(sc)
    asm = parts["asm"]
    law = CooperativeComposite(parts["ctc"], parts["coupled_fast"], distribution="chord")
    system = P.AssemblySystem(asm, torque=s0r.CoupledTorque(asm, "beam", law, 1e-3, 2, True))
    x0 = np.concatenate([parts["hold"].q, np.zeros(asm.nv), [0.0, 0.0]])
    tr = integrate(system, x0, IntegratorSettings("etd2", 1e-3, 0.005))
    assert tr.stats["fused_steps"] == 5
    _, x, ch = tr.arrays()
    plain = P.AssemblySystem(asm)  # no torque: the same potential
    want = np.array([plain.outputs(0.0, xk)["potential_energy"] for xk in x])
    assert abs(asm._chain_V0) > 0.1  # the constant is there (2 m/s^2 x arm masses x 0.3 m)
    assert np.abs(ch["potential_energy"] - want).max() <= KERNEL_EQUIV_REL * np.abs(want).max()
