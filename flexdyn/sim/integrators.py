"""Time integration of first-order systems x' = f(t, x).

Fixed-step explicit Euler, Heun (explicit trapezoid, MATLAB/Simulink ``ode2``, used by S0), the
classical fourth-order Runge-Kutta (RK4), the implicit trapezoidal rule (for stiff structural
dynamics, see :class:`TrapezoidalStepper`), exponential time differencing ``etd2`` (stiff
oscillatory structures with a known linear part, :mod:`flexdyn.sim.exponential`), and adaptive
integration through ``scipy.integrate.solve_ivp`` (DOP853 by default). References: Hairer,
Norsett & Wanner, *Solving Ordinary Differential Equations I*, sec. II.1 (Euler, Heun, RK4) and
II.5 (DOP853); Hairer & Wanner, *Solving Ordinary Differential Equations II*, sec. IV.3 and
IV.6 (A-stability of the trapezoidal rule) and IV.8 (simplified Newton iterations).

A system handed to :func:`simulate` provides

- ``rhs(t, x) -> ndarray`` the derivative (same shape as x); it may evaluate a controller: with a
  fixed-step method it is called at every stage (Simulink semantics);
- optionally ``retract(x, dx) -> x`` to move on a manifold (default x + dx);
- optionally ``begin_step(t, x)``, called before every step (fixed step) or segment
  (adaptive), where sampled controllers latch their zero-order-hold command;
- optionally ``project(t, x) -> x``, applied after every step or segment (constraint
  stabilisation by projection onto the constraint manifold); with the attribute
  ``project_at_output`` True, a fixed-step run applies it only before recording an output
  sample (and at the end), so the recorded states are projected and the steps between are not;
- optionally ``jacobian(t, x) -> (n, n)`` the Jacobian df/dx, used by ``"trapezoidal"`` instead
  of forward differences of ``rhs``;
- ``linear_part(t, x) -> (n, n)`` (required by ``"etd2"``): the linear operator L of the split
  f = L x + N integrated exactly (:mod:`flexdyn.sim.exponential`);
- ``outputs(t, x) -> dict[str, ndarray]`` the channels recorded at output times, and ``units``, a
  dict channel -> unit string;
- optionally ``fused_steps(method) -> None | run``: a compiled loop of the system's own for a
  fixed-step method, ``run(t0, k, x, h, m, t_end) -> (x, n_rhs)`` doing m whole steps from step
  index k (step j from t0 + j h, of length min(h, t_end - t)), each with its ``begin_step``,
  the method's stages and ``project`` (every step, or with ``project_at_output`` after the
  m-th step only: m never crosses an output sample), exactly as the generic loop would;
  None: not supported for this method (the generic loop runs).

Units: t in s, everything else as the system defines it.
"""

from __future__ import annotations

import contextlib
import math
import numbers
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import LinAlgError, inv, lu_factor, lu_solve

from flexdyn.errors import (
    FlexdynError,
    NonPhysicalError,
    RunLimitError,
    SimulationDivergedError,
    UsageError,
    check_positive,
    check_shape,
)
from flexdyn.sim.exponential import ExponentialStepper

METHODS = ("euler", "heun", "rk4", "trapezoidal", "etd2", "adaptive")
#: default bounds of a run, checked before it starts (``IntegratorSettings``)
DEFAULT_MAX_STEPS = 100_000_000
DEFAULT_MAX_SAMPLES = 100_000_000


class System(Protocol):
    units: dict[str, str]

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray: ...

    def outputs(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]: ...


@dataclass(frozen=True)
class IntegratorSettings:
    """How to integrate.

    Attributes
    ----------
    method : str
        One of ``METHODS``: ``"euler"``, ``"heun"``, ``"rk4"``, ``"trapezoidal"``,
        ``"etd2"``, ``"adaptive"``.
    dt : float
        Fixed step [s] (for ``adaptive`` the output interval when ``output_dt`` is not given).
    duration : float
        Final time [s] from the start time.
    output_dt : float, optional
        Recording interval [s] (a whole number of steps for fixed steps; default dt).
    rtol, atol : float
        Relative and absolute tolerances (``adaptive``; ``atol`` also in the ``trapezoidal``
        Newton test).
    solver : str
        ``scipy.integrate.solve_ivp`` method for ``adaptive``.
    max_state : float
        Divergence threshold on the largest absolute state component.
    newton_tol : float, optional
        ``trapezoidal``: relative tolerance of the Newton test (None: ``rtol``).
    newton_max_iter : int
        ``trapezoidal``: Newton iterations per attempt.
    jacobian_every : int
        ``trapezoidal``: steps between Jacobian refreshes.
    jacobian_theta : float
        ``trapezoidal``: a step whose contraction factor exceeds this refreshes the Jacobian.
    linearize_every : int
        ``etd2``: steps between evaluations of the system's ``linear_part``.
    max_steps : int
        Largest number of steps ceil(duration / dt).
    max_samples : int
        Largest number of recorded samples.

    Notes
    -----
    ``trapezoidal``: the simplified Newton iteration stops when the increment satisfies
    ``max_i abs(dx_i) / (atol + newton_tol max(abs(x0_i), abs(x_i))) <= 1``.

    Bounds checked here, before anything runs (:class:`flexdyn.errors.RunLimitError`): the
    number of steps at most ``max_steps``, the number of recorded samples at most
    ``max_samples``; for the fixed-step methods ``output_dt`` must be a whole number of
    steps (relative tolerance 1e-9), it is never rounded. dt, duration and output_dt must be
    real numbers (a string such as ``"1e-3"`` is refused) and are stored as floats.
    """

    method: str = "rk4"
    dt: float = 1e-3
    duration: float = 1.0
    output_dt: float | None = None
    rtol: float = 1e-9
    atol: float = 1e-12
    solver: str = "DOP853"
    max_state: float = 1e8
    newton_tol: float | None = None
    newton_max_iter: int = 8
    jacobian_every: int = 20
    jacobian_theta: float = 0.1
    linearize_every: int = 10
    max_steps: int = DEFAULT_MAX_STEPS
    max_samples: int = DEFAULT_MAX_SAMPLES

    def __post_init__(self) -> None:
        for name in ("dt", "duration", "output_dt", "rtol", "atol", "max_state", "newton_tol",
                     "jacobian_theta", "max_steps", "max_samples"):
            value = getattr(self, name)
            if value is None and name in ("output_dt", "newton_tol"):
                continue
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise NonPhysicalError(f"{name}: expected a real number, got {value!r} "
                                       f"({type(value).__name__})", name=name,
                                       expected="a real number", got=value)
            if name not in ("max_steps", "max_samples"):
                object.__setattr__(self, name, float(value))
        if self.method not in METHODS:
            raise NonPhysicalError(f"integrator: expected one of {', '.join(METHODS)}, got "
                                   f"{self.method!r}", name="method", expected=METHODS,
                                   got=self.method)
        check_positive("dt", self.dt)
        check_positive("duration", self.duration)
        if self.output_dt is not None:
            check_positive("output_dt", self.output_dt)
        check_positive("rtol", self.rtol)
        check_positive("atol", self.atol)
        if self.newton_tol is not None:
            check_positive("newton_tol", self.newton_tol)
        for name in ("newton_max_iter", "jacobian_every", "linearize_every"):
            value = getattr(self, name)
            if not isinstance(value, int | np.integer) or value < 1:
                raise NonPhysicalError(f"{name}: expected an integer >= 1, got {value!r}",
                                       name=name, expected="integer >= 1", got=value)
        if not 0.0 < self.jacobian_theta < 1.0:
            raise NonPhysicalError(f"jacobian_theta: expected a value in (0, 1), got "
                                   f"{self.jacobian_theta!r}", name="jacobian_theta",
                                   expected="(0, 1)", got=self.jacobian_theta)
        for name in ("max_steps", "max_samples"):
            value = getattr(self, name)
            if not value >= 1 or value != math.floor(value):
                raise NonPhysicalError(f"{name}: expected a whole number >= 1, got {value!r}",
                                       name=name, expected="integer >= 1", got=value)
        steps = self.duration / self.dt
        if not steps <= self.max_steps:
            raise RunLimitError(f"max_steps: expected duration / dt = {self.duration:g} / "
                                f"{self.dt:g} s to need at most {self.max_steps:g} steps, got "
                                f"{steps:.6g}", name="max_steps", expected=self.max_steps,
                                got=steps)
        if self.output_dt is not None and self.method != "adaptive":
            ratio = self.output_dt / self.dt
            if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
                raise RunLimitError(f"output_dt: expected a whole number of steps dt = "
                                    f"{self.dt:g} s, got {self.output_dt:g} s "
                                    f"({ratio:.6g} steps)", name="output_dt",
                                    expected=f"k * {self.dt:g}", got=self.output_dt)
        samples = self.n_samples
        if samples > self.max_samples:
            raise RunLimitError(f"max_samples: expected at most {self.max_samples:g} recorded "
                                f"samples, got {samples} (duration {self.duration:g} s, output "
                                f"interval {self.output_dt or self.dt:g} s)",
                                name="max_samples", expected=self.max_samples, got=samples)

    @property
    def record_every(self) -> int:
        """Number of fixed steps between recordings (>= 1)."""
        if self.output_dt is None:
            return 1
        return max(1, int(round(self.output_dt / self.dt)))

    @property
    def n_steps(self) -> int:
        """Number of fixed steps, ceil(duration / dt)."""
        return int(math.ceil(self.duration / self.dt - 1e-9))

    @property
    def n_samples(self) -> int:
        """Number of samples a run records (the initial one included)."""
        if self.method == "adaptive":
            return int(math.ceil(self.duration / (self.output_dt or self.dt) - 1e-9)) + 1
        n = self.n_steps
        return n // self.record_every + (1 if n % self.record_every else 0) + 1


def euler_step(f: Callable, t: float, x: np.ndarray, h: float, retract: Callable) -> np.ndarray:
    """x_{k+1} = x_k + h f(t_k, x_k)."""
    return retract(x, h * f(t, x))


def heun_step(f: Callable, t: float, x: np.ndarray, h: float, retract: Callable) -> np.ndarray:
    """Heun / ode2: k1 = f(t, x), k2 = f(t + h, x + h k1), x + h (k1 + k2) / 2."""
    k1 = f(t, x)
    k2 = f(t + h, retract(x, h * k1))
    return retract(x, 0.5 * h * (k1 + k2))


def rk4_step(f: Callable, t: float, x: np.ndarray, h: float, retract: Callable) -> np.ndarray:
    """Classical fourth-order Runge-Kutta step."""
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, retract(x, 0.5 * h * k1))
    k3 = f(t + 0.5 * h, retract(x, 0.5 * h * k2))
    k4 = f(t + h, retract(x, h * k3))
    return retract(x, (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4))


STEPPERS = {"euler": euler_step, "heun": heun_step, "rk4": rk4_step}


def _plus(x: np.ndarray, dx: np.ndarray) -> np.ndarray:
    return x + dx


class _NewtonFailure(Exception):
    """Internal: the trapezoidal step could not be solved (message says why)."""


# the explicit inverse of W beats lu_solve per solve up to this size (measured, n = 32: a
# matrix-vector product 1.1-1.8 us against 15 us for scipy's lu_solve; scipy.linalg.inv costs
# 25 us against 8.5 us for lu_factor, once per refresh; lu_solve(lu, I) would cost 190 us):
# larger systems keep the LU factors
_INVERSE_MAX_N = 128
# floor of the contraction-based error factor used for the first Newton increment (the
# previous step's eta = theta / (1 - theta)); Hairer & Wanner II sec. IV.8 use eta_old^0.8
_ETA_FLOOR = 1e-2
_EPS = float(np.finfo(float).eps)


class TrapezoidalStepper:
    """Implicit trapezoidal rule with a simplified Newton iteration (fixed step).

    Step (Hairer & Wanner II, sec. IV.3, IV.6, IV.8):

        x1 = x0 + (h/2) (f(t0, x0) + f(t1, x1)),   t1 = t0 + h,

    stability function R(z) = (1 + z/2) / (1 - z/2): |R(i y)| = 1, |R(z)| < 1 for Re z < 0
    (A-stable, no numerical damping of undamped oscillators; the frequency of x'' = -w^2 x is
    warped to (2/h) atan(w h / 2)); second order, symmetric; for linear systems it equals the
    implicit midpoint rule and conserves their quadratic invariants exactly. R(-inf) = -1: very
    stiff *damped* components are not damped out (they alternate in sign).

    Nonlinear equations: g(x) = x - x0 - (h/2)(f0 + f(t1, x)) = 0 solved by simplified Newton,
    W dx = -g(x), W = I - (h/2) J, J ~ df/dx evaluated at the start of a step (the system's
    ``jacobian(t, x)`` or forward differences of ``rhs``, increment sqrt(eps max(1e-5, |x_j|)),
    Hairer's RADAU5 choice). W^-1 (n <= 128) or its LU factors are kept across steps; J is
    refreshed every ``jacobian_every`` steps, after a step whose contraction
    theta = |dx_k| / |dx_{k-1}| exceeded ``jacobian_theta``, and when the iteration fails (no
    convergence within ``newton_max_iter`` iterations, theta >= 1, non-finite values): the step
    is then retried once with the fresh J; a second failure raises.

    Predictor: x^(0) = x0 + h W^-1 f0 (the linearised trapezoidal step; exact for linear
    autonomous systems when J is exact), no rhs call.

    Derivative reuse: for systems without ``begin_step`` and ``project``, the accepted x1 is
    the last iterate at which f was evaluated (accepted when its Newton correction passes the
    stop test), so f(t1, x1) is the next step's f0: one rhs call per Newton iteration and none
    else. When the system latches a command in ``begin_step`` (zero-order hold: the derivative
    at t1 changes with the new command) or ``project`` moves x1, f0 is evaluated afresh (one
    call per step) and the accepted value is x^(k) + dx_k with Hairer's stop test
    eta_k |dx_k| <= 1, eta_k = theta_k / (1 - theta_k) (for k = 0 the previous step's eta,
    at least 1e-2).

    Counters (``stats()``): steps, rhs_calls (all, Jacobian columns included),
    jacobian_evals, factorizations, newton_iterations (total and mean per step),
    newton_retries.
    """

    def __init__(self, settings: IntegratorSettings, system: Any, reuse: bool) -> None:
        self.settings = settings
        self.reuse = reuse
        self.jac = getattr(system, "jacobian", None)
        self.rtol = settings.rtol if settings.newton_tol is None else settings.newton_tol
        self.atol = settings.atol
        self.J: np.ndarray | None = None
        self.J_age = 0
        self.stale = True
        self.h_W: float | None = None
        self.W_inv: np.ndarray | None = None
        self.W_lu: tuple | None = None
        self.eta = _ETA_FLOOR
        self.cache: tuple[float, np.ndarray, np.ndarray] | None = None
        self.n_steps = 0
        self.n_jac = 0
        self.n_factor = 0
        self.n_iter = 0
        self.n_retry = 0

    def stats(self, rhs_calls: int) -> dict[str, float]:
        steps = max(self.n_steps, 1)
        return {"steps": self.n_steps, "rhs_calls": rhs_calls,
                "rhs_calls_per_step": rhs_calls / steps, "jacobian_evals": self.n_jac,
                "factorizations": self.n_factor, "newton_iterations": self.n_iter,
                "newton_iterations_mean": self.n_iter / steps, "newton_retries": self.n_retry}

    # -- linear algebra ------------------------------------------------------------------------
    def _jacobian(self, f: Callable, t: float, x: np.ndarray, f0: np.ndarray) -> None:
        n = x.size
        if self.jac is not None:
            J = np.array(self.jac(t, x), dtype=float)
            check_shape("jacobian(t, x)", J, (n, n))
        else:
            J = np.empty((n, n))
            delta = np.sqrt(_EPS * np.maximum(1e-5, np.abs(x)))
            xp = x.copy()
            for j in range(n):
                xp[j] = x[j] + delta[j]
                dj = xp[j] - x[j]  # the increment actually represented
                J[:, j] = (f(t, xp) - f0) / dj
                xp[j] = x[j]
        if not np.isfinite(J).all():
            raise _NewtonFailure("non-finite Jacobian")
        self.J = J
        self.J_age = 0
        self.stale = False
        self.h_W = None
        self.n_jac += 1

    def _factor(self, h: float) -> None:
        assert self.J is not None
        n = self.J.shape[0]
        W = np.eye(n) - (0.5 * h) * self.J
        if n <= _INVERSE_MAX_N:
            try:
                W_inv = inv(W, check_finite=False)
            except LinAlgError as exc:
                raise _NewtonFailure("singular iteration matrix I - (h/2) J") from exc
            if not np.isfinite(W_inv).all():
                raise _NewtonFailure("singular iteration matrix I - (h/2) J")
            self.W_inv, self.W_lu = W_inv, None
        else:
            lu = lu_factor(W, check_finite=False)
            if not np.isfinite(lu[0]).all() or np.any(np.diag(lu[0]) == 0.0):
                raise _NewtonFailure("singular iteration matrix I - (h/2) J")
            self.W_lu, self.W_inv = lu, None
        self.h_W = h
        self.n_factor += 1

    def _solve(self, r: np.ndarray) -> np.ndarray:
        if self.W_inv is not None:
            return self.W_inv @ r
        return lu_solve(self.W_lu, r, check_finite=False)

    # -- one step ------------------------------------------------------------------------------
    def __call__(self, f: Callable, t: float, x: np.ndarray, h: float,
                 retract: Callable | None = None) -> np.ndarray:
        c = self.cache
        # the loop's t0 + (k + 1) h and this step's t0 + h may differ in the last bits
        if (c is not None and abs(c[0] - t) <= 8.0 * _EPS * max(abs(t), h)
                and np.array_equal(c[1], x)):
            f0 = c[2]
        else:
            f0 = f(t, x)
            if not np.isfinite(f0).all():
                raise _NewtonFailure("non-finite derivative f(t0, x0)")
        self.cache = None
        fresh = False
        if self.J is None or self.stale or self.J_age >= self.settings.jacobian_every:
            self._jacobian(f, t, x, f0)
            fresh = True
        if self.h_W != h:
            self._factor(h)
        why = self._newton(f, t, x, f0, h)
        if isinstance(why, str):
            if fresh:
                raise _NewtonFailure(why)
            self.n_retry += 1
            self._jacobian(f, t, x, f0)
            self._factor(h)
            why2 = self._newton(f, t, x, f0, h)
            if isinstance(why2, str):
                raise _NewtonFailure(f"{why}; again with a fresh Jacobian: {why2}")
            why = why2
        self.J_age += 1
        self.n_steps += 1
        return why

    def _newton(self, f: Callable, t0: float, x0: np.ndarray, f0: np.ndarray,
                h: float) -> np.ndarray | str:
        """The accepted x1, or a string saying why the iteration failed."""
        half = 0.5 * h
        t1 = t0 + h
        base = x0 + half * f0
        x = x0 + h * self._solve(f0)
        abs_x0 = np.abs(x0)
        eta = max(self.eta, _ETA_FLOOR)
        prev = 0.0
        theta_max = 0.0
        max_iter = self.settings.newton_max_iter
        for k in range(max_iter):
            F = f(t1, x)
            self.n_iter += 1
            dx = self._solve(base + half * F - x)
            scale = self.atol + self.rtol * np.maximum(abs_x0, np.abs(x))
            nrm = float(np.max(np.abs(dx) / scale))
            if not math.isfinite(nrm):
                return f"non-finite Newton increment at iteration {k + 1}"
            theta = 0.0
            if k > 0:
                theta = nrm / prev if prev > 0.0 else 0.0
                theta_max = max(theta_max, theta)
            if self.reuse:
                if nrm <= 1.0:
                    self.cache = (t1, x, F)
                    break
            else:
                if k > 0:
                    eta = theta / (1.0 - theta) if theta < 1.0 else math.inf
                if eta * nrm <= 1.0 or nrm <= 1e-3:
                    x = x + dx
                    if k > 0:
                        self.eta = eta
                    break
            if k > 0 and theta >= 1.0:
                return (f"Newton iteration diverges at iteration {k + 1} (contraction "
                        f"{theta:.3g})")
            x = x + dx
            prev = nrm
        else:
            return (f"no Newton convergence in {max_iter} iterations (last scaled increment "
                    f"{nrm:.3g}, contraction {theta:.3g})")
        if theta_max > self.settings.jacobian_theta:
            self.stale = True
        return x


# rows per in-memory block of a Trajectory (a block is one array per key, not one per sample)
_BLOCK_ROWS = 1024
# keys of the time and the state among the channels (no channel can be named so), and their
# names in a stored chunk
_T, _X = "\0t", "\0x"
_STORE_KEYS = {_T: "t", _X: "_state"}


class Trajectory:
    """Recorded samples: times (N,), states (N, nx) and output channels (N, ...).

    Samples are stored in blocks of rows (one array per key and block). ``t``, ``x`` (arrays)
    and ``channels`` (dict of arrays) are the samples recorded so far. ``store``: a
    :class:`flexdyn.sim.result.ChunkStore` the rows are handed to at least every
    ``store.flush_s`` seconds of wall time (and when the recorder is closed); with
    ``store.keep`` False the handed-over rows leave memory (``streamed`` is then True and
    ``t``/``x``/``channels`` hold only the rows not yet handed over).

    ``n_rhs``: rhs calls; ``wall_time_s``: wall time of the integration, compilation of
    numba kernels excluded; ``compile_time_s``: the compilation inside it; ``stats``:
    integrator counters (every method: ``steps``, ``rhs_calls``, ``rhs_calls_per_step``;
    ``trapezoidal`` adds ``jacobian_evals``, ``factorizations``, ``newton_iterations``,
    ``newton_iterations_mean``, ``newton_retries``), set also when the run stops early.

    Parameters
    ----------
    store : ChunkStore, optional
        Where rows stream to (see above); None: memory only.
    """

    def __init__(self, store: Any = None) -> None:
        self.store = store
        self.n_rhs = 0
        self.wall_time_s = 0.0
        self.compile_time_s = 0.0
        self.stats: dict[str, float] = {}
        self.n_total = 0  # every sample recorded, handed over or not
        self.t_last: float | None = None
        self._done: dict[str, list[np.ndarray]] = {}
        self._buf: dict[str, np.ndarray] | None = None
        self._n = 0
        self._cache: dict[str, np.ndarray] | None = None
        self._last_flush = time.monotonic()
        self._pending: dict[str, list[np.ndarray]] = {}

    @property
    def streamed(self) -> bool:
        """True when rows have been handed to the store and left memory."""
        return self.store is not None and not self.store.keep and self.store.n_rows > 0

    def __len__(self) -> int:
        return self.n_total

    # -- recording ---------------------------------------------------------------------------
    def _row_arrays(self, t: float, x: np.ndarray, out: dict[str, Any]) -> dict[str, Any]:
        return {_T: t, _X: x, **out}

    def record(self, t: float, x: np.ndarray, out: dict[str, Any]) -> None:
        """Append one sample.

        Parameters
        ----------
        t : float
            Time [s].
        x : ndarray, shape (nx,)
            State.
        out : dict of str to array_like
            Output channels of the sample (the same keys and shapes at every sample).
        """
        row = self._row_arrays(t, x, out)
        if self._buf is None or self._n == _BLOCK_ROWS:
            self._seal()
            self._buf = {k: np.empty((_BLOCK_ROWS, *np.shape(v))) for k, v in row.items()}
            self._n = 0
        buf = self._buf
        n = self._n
        for k, v in row.items():
            buf[k][n] = v
        self._n = n + 1
        self._added(1, t)

    def record_rows(self, t: Any, x: np.ndarray, rows: dict[str, np.ndarray]) -> None:
        """Several samples at once: times t (k,), states x (k, nx), row j of every rows[key]
        is sample j (as :meth:`record` would append them; the keys must be recorded ones).

        Parameters
        ----------
        t : array_like, shape (k,)
            Times [s].
        x : ndarray, shape (k, nx)
            States.
        rows : dict of str to ndarray
            Channel rows, row j of each is sample j.
        """
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return
        self._seal()
        block = {_T: t, _X: np.array(x, dtype=float),
                 **{k: np.array(v, dtype=float) for k, v in rows.items()}}
        for k, v in block.items():
            self._done.setdefault(k, []).append(v)
            self._pending.setdefault(k, []).append(v)
        self._added(len(t), float(t[-1]))

    def _added(self, k: int, t_last: float) -> None:
        self.n_total += k
        self.t_last = float(t_last)
        self._cache = None
        if self.store is not None and time.monotonic() - self._last_flush >= self.store.flush_s:
            self.flush()

    def _seal(self) -> None:
        """Move the filled rows of the current block to the finished blocks."""
        if self._buf is None or self._n == 0:
            self._buf = None if self._buf is None or self._n == _BLOCK_ROWS else self._buf
            return
        for k, v in self._buf.items():
            part = v[:self._n].copy() if self._n < _BLOCK_ROWS else v
            self._done.setdefault(k, []).append(part)
            self._pending.setdefault(k, []).append(part)
        self._buf = None
        self._n = 0

    def flush(self) -> None:
        """Hand every row not yet handed over to the store (no-op without one)."""
        if self.store is None:
            return
        self._seal()
        self._last_flush = time.monotonic()
        if not self._pending:
            return
        self.store.write({_STORE_KEYS.get(k, k): np.concatenate(v)
                          for k, v in self._pending.items()})
        self._pending = {}
        if not self.store.keep:
            self._done = {}
            self._cache = None

    # -- reading -----------------------------------------------------------------------------
    def _arrays(self) -> dict[str, np.ndarray]:
        if self._cache is None:
            keys = list(self._done) or (list(self._buf) if self._buf is not None else [])
            out = {}
            for k in keys:
                parts = list(self._done.get(k, []))
                if self._buf is not None and self._n:
                    parts.append(self._buf[k][:self._n])
                out[k] = np.concatenate(parts) if parts else np.zeros(0)
            self._cache = out
        return self._cache

    @property
    def t(self) -> np.ndarray:
        """Sample times (N,) [s] held in memory."""
        return self._arrays().get(_T, np.zeros(0))

    @property
    def x(self) -> np.ndarray:
        """States (N, nx) held in memory."""
        return self._arrays().get(_X, np.zeros((0, 0)))

    @property
    def channels(self) -> dict[str, np.ndarray]:
        """Output channels {name: (N, ...)} held in memory."""
        return {k: v for k, v in self._arrays().items() if k not in (_T, _X)}

    def arrays(self) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """(t, x, channels) of the samples held in memory (all of them unless ``streamed``)."""
        return self.t, self.x, self.channels


# -- the recording context of a run: where trajectories stream to ------------------------------
_STREAM: list[Callable[[], Any]] = []
_CASE: list[str] = []


@contextlib.contextmanager
def streaming(factory: Callable[[str, bool], Any]) -> Iterator[None]:
    """While active, every :func:`integrate` streams its samples to ``factory(case, keep)``
    (a :class:`flexdyn.sim.result.ChunkStore`); ``case`` is the innermost :func:`case_label`
    (default ``"main"``), ``keep`` False inside :func:`bounded_memory`."""
    _STREAM.append(factory)
    try:
        yield
    finally:
        _STREAM.pop()


_BOUNDED: list[bool] = []


@contextlib.contextmanager
def case_label(name: str) -> Iterator[None]:
    """Label the trajectories integrated inside (the case they belong to)."""
    _CASE.append(name)
    try:
        yield
    finally:
        _CASE.pop()


@contextlib.contextmanager
def bounded_memory() -> Iterator[bool]:
    """Inside, a streamed trajectory does not keep its rows in memory (the caller reads the
    case back from its store). Yields whether a stream is active."""
    _BOUNDED.append(True)
    try:
        yield bool(_STREAM)
    finally:
        _BOUNDED.pop()


def new_trajectory() -> Trajectory:
    """A :class:`Trajectory` attached to the active stream, if any."""
    if not _STREAM:
        return Trajectory()
    return Trajectory(_STREAM[-1](_CASE[-1] if _CASE else "main", not _BOUNDED))


# -- numba compilation time --------------------------------------------------------------------
_COMPILE = {"total": 0.0, "depth": 0, "t0": 0.0, "installed": False}


def _install_compile_clock() -> None:
    """Register a listener on numba's ``numba:compile`` events (numba.core.event) that sums
    the wall time of outermost compilations (a kernel compiled while compiling its caller is
    counted once); loading a kernel from numba's cache is not a compilation. Only once numba
    is imported (importing it here would slow every start)."""
    if _COMPILE["installed"] or "numba" not in sys.modules:
        return
    from numba.core import event

    class _Clock(event.Listener):
        def on_start(self, ev: Any) -> None:
            if _COMPILE["depth"] == 0:
                _COMPILE["t0"] = time.perf_counter()
            _COMPILE["depth"] += 1

        def on_end(self, ev: Any) -> None:
            _COMPILE["depth"] -= 1
            if _COMPILE["depth"] == 0:
                _COMPILE["total"] += time.perf_counter() - _COMPILE["t0"]

    event.register("numba:compile", _Clock())
    _COMPILE["installed"] = True


def compile_seconds(install: bool = True) -> float:
    """Wall time [s] this process has spent compiling numba kernels since the clock was
    installed (``install``: import numba and install it now if it is not yet)."""
    if install and not _COMPILE["installed"]:
        import numba  # noqa: F401

        _install_compile_clock()
    _install_compile_clock()
    total = float(_COMPILE["total"])
    if _COMPILE["depth"] > 0:
        total += time.perf_counter() - float(_COMPILE["t0"])
    return total


# -- BLAS threads ------------------------------------------------------------------------------
_BLAS: dict[str, Any] = {"controller": None, "depth": 0}


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """BLAS/LAPACK thread pools limited to one thread inside (threadpoolctl), restored after:
    the dense systems here are small (tens of unknowns), where threaded BLAS only spins (a
    factor 3-40 lost on a busy 2-core machine). Nested uses limit once (the outermost); the
    library scan is done once per process, after scipy.linalg is loaded (numpy and scipy wheels
    each bundle an OpenBLAS; threadpoolctl limits only the libraries already loaded)."""
    if _BLAS["depth"] > 0:
        _BLAS["depth"] += 1
        try:
            yield
        finally:
            _BLAS["depth"] -= 1
        return
    if _BLAS["controller"] is None:
        import scipy.linalg  # noqa: F401  (load scipy's own BLAS before the scan)
        from threadpoolctl import ThreadpoolController

        _BLAS["controller"] = ThreadpoolController()
    _BLAS["depth"] = 1
    try:
        with _BLAS["controller"].limit(limits=1, user_api="blas"):
            yield
    finally:
        _BLAS["depth"] = 0


def integrate(system: Any, x0: np.ndarray, settings: IntegratorSettings,
              progress: bool | None = None, t0: float = 0.0) -> Trajectory:
    """Integrate ``system`` from ``x0`` at t0 over ``settings.duration``.

    Returns the recorded :class:`Trajectory` (streamed to disk when a :func:`streaming`
    context is active). BLAS/LAPACK run single-threaded inside (:func:`single_threaded_blas`);
    ``wall_time_s`` excludes numba compilation (``compile_time_s``). On divergence
    (non-finite state, or |x|_inf above ``settings.max_state``) raises
    :class:`SimulationDivergedError` whose ``trajectory`` field holds everything recorded up
    to the last good sample, and ``t`` the time of failure (for ``trapezoidal`` also when the
    Newton iteration fails twice in a step). ``trapezoidal`` does not support systems with
    ``retract`` (manifold states): :class:`UsageError`.

    Parameters
    ----------
    system : object
        A system with ``rhs(t, x)`` and ``outputs(t, x)``, optionally ``begin_step``,
        ``project``, ``retract``, ``linear_part`` (see :mod:`flexdyn.sim.integrators`).
    x0 : ndarray, shape (nx,)
        Initial state.
    settings : IntegratorSettings
        Method, step, duration and limits.
    progress : bool, optional
        Show a progress bar (None: when the output is a terminal).
    t0 : float
        Start time [s].
    """
    if settings.method == "trapezoidal" and hasattr(system, "retract"):
        raise UsageError(f"integrator 'trapezoidal': systems with retract (states on a "
                         f"manifold, here {type(system).__name__}) are not supported; expected "
                         f"a vector-space state, use rk4 or adaptive", name="method",
                         expected="system without retract", got=type(system).__name__)
    if settings.method == "etd2" and (hasattr(system, "retract")
                                      or not hasattr(system, "linear_part")):
        raise UsageError(f"integrator 'etd2': expected a vector-space system with "
                         f"linear_part(t, x), got {type(system).__name__} (retract: "
                         f"{hasattr(system, 'retract')}, linear_part: "
                         f"{hasattr(system, 'linear_part')}); use rk4 or trapezoidal",
                         name="method", expected="system with linear_part, no retract",
                         got=type(system).__name__)
    retract = getattr(system, "retract", _plus)
    begin = getattr(system, "begin_step", None)
    # optional: system.fused_steps(method) -> None or run(t0, k, x, h, m, t_end) -> (x, n_rhs),
    # m whole fixed steps from step index k (each: begin_step, the method's step, project)
    fuse = getattr(system, "fused_steps", None)
    fused = fuse(settings.method) if fuse is not None and settings.method in STEPPERS else None
    project = getattr(system, "project", None)
    # optional: system.project_at_output True: project only before recording an output sample
    project_at_output = bool(getattr(system, "project_at_output", False))
    traj = new_trajectory()
    if traj.store is not None:
        traj.store.set_units(dict(getattr(system, "units", {})))
    x = np.array(x0, dtype=float, copy=True)
    t = t0
    t_end = t0 + settings.duration
    calls = [0]

    def f(tt: float, xx: np.ndarray) -> np.ndarray:
        calls[0] += 1
        return system.rhs(tt, xx)

    trap: Any = None
    if settings.method == "trapezoidal":
        trap = TrapezoidalStepper(settings, system, reuse=begin is None and project is None)
    elif settings.method == "etd2":
        trap = ExponentialStepper(system, settings.linearize_every)
    steps = [0]
    bar = _progress_bar(settings.duration, progress)
    limits = single_threaded_blas()
    limits.__enter__()
    compiled0 = compile_seconds(install=False)
    start = time.perf_counter()
    try:
        if begin is not None:
            begin(t, x)
        traj.record(t, x, system.outputs(t, x))
        if settings.method == "adaptive":
            h_out = settings.output_dt or settings.dt
            n_seg = int(math.ceil(settings.duration / h_out - 1e-9))
            for k in range(n_seg):
                t_next = min(t0 + (k + 1) * h_out, t_end)
                if begin is not None and k > 0:
                    begin(t, x)
                sol = solve_ivp(f, (t, t_next), x, method=settings.solver, rtol=settings.rtol,
                                atol=settings.atol)
                if not sol.success:
                    _diverged(traj, t, x, f"solver failed: {sol.message}")
                x = sol.y[:, -1].copy()
                t = t_next
                if project is not None:
                    x = project(t, x)
                _check_state(traj, t, x, settings.max_state)
                traj.record(t, x, system.outputs(t, x))
                if bar is not None:
                    bar.update(t_next - bar.n)
        elif fused is not None:
            # the system's own compiled loop: m whole steps (begin_step, step, project) at a time
            h = settings.dt
            every = settings.record_every
            k = 0
            while k < settings.n_steps:
                m = min(every - k % every, settings.n_steps - k)
                x, n_rhs = fused(t0, k, x, h, m, t_end)
                calls[0] += n_rhs
                steps[0] += m
                k += m
                t = t0 + k * h if k < settings.n_steps else t_end
                if not np.isfinite(x).all() or np.abs(x).max() > settings.max_state:
                    _check_state(traj, t, x, settings.max_state)
                if k % every == 0 or k == settings.n_steps:
                    traj.record(t, x, system.outputs(t, x))
                    if bar is not None:
                        bar.update(t - t0 - bar.n)
        else:
            step = trap if trap is not None else STEPPERS[settings.method]
            h = settings.dt
            every = settings.record_every
            for k in range(settings.n_steps):
                hk = min(h, t_end - t)
                if begin is not None and k > 0:
                    begin(t, x)
                try:
                    x = step(f, t, x, hk, retract)
                except _NewtonFailure as exc:
                    _diverged(traj, t + hk, x, f"trapezoidal step from t = {t:.6g} s: {exc}")
                steps[0] += 1
                t = t0 + (k + 1) * h if k + 1 < settings.n_steps else t_end
                record = (k + 1) % every == 0 or k + 1 == settings.n_steps
                if project is not None and (record or not project_at_output):
                    x = project(t, x)
                if not np.isfinite(x).all() or np.abs(x).max() > settings.max_state:
                    _check_state(traj, t, x, settings.max_state)
                if record:
                    traj.record(t, x, system.outputs(t, x))
                    if bar is not None:
                        bar.update(t - t0 - bar.n)
    except SimulationDivergedError:
        raise
    except FlexdynError as exc:
        if traj.n_total == 0:
            raise  # bad input before anything was computed: the error as it is
        # the system could not go on (e.g. the pose left the arms' reach): keep what was
        # computed, as for a divergence
        raise SimulationDivergedError(f"simulation stopped at t = {t:.6g} s: "
                                      f"{type(exc).__name__}: {exc}", t=t, trajectory=traj,
                                      status="failed") from exc
    finally:
        traj.compile_time_s = compile_seconds(install=False) - compiled0
        traj.wall_time_s = time.perf_counter() - start - traj.compile_time_s
        limits.__exit__(None, None, None)
        try:
            traj.flush()
        except OSError as exc:  # a full disk must not hide the error being raised
            import sys

            sys.stderr.write(f"flexdyn: warning: the last rows were not written to disk: "
                             f"{exc}\n")
        traj.n_rhs = calls[0]
        if trap is not None:
            traj.stats = trap.stats(calls[0])
        else:
            n_steps = steps[0] if settings.method != "adaptive" else traj.n_total - 1
            traj.stats = {"steps": n_steps, "rhs_calls": calls[0],
                          "rhs_calls_per_step": calls[0] / max(n_steps, 1)}
            if fused is not None:
                traj.stats["fused_steps"] = n_steps
        if bar is not None:
            bar.close()
    return traj


def _check_state(traj: Trajectory, t: float, x: np.ndarray, limit: float) -> None:
    if not np.isfinite(x).all():
        _diverged(traj, t, x, "non-finite state")
    big = float(np.abs(x).max())
    if big > limit:
        _diverged(traj, t, x, f"|x|_inf = {big:.3g} exceeds the divergence limit {limit:.3g}")


def _diverged(traj: Trajectory, t: float, x: np.ndarray, why: str) -> None:
    raise SimulationDivergedError(f"simulation diverged at t = {t:.6g} s: {why}", t=t,
                                  trajectory=traj)


def _progress_bar(total: float, progress: bool | None):  # noqa: ANN202 - tqdm type
    if progress is False:
        return None
    from tqdm import tqdm

    # disable=None turns the bar off when stderr is not a terminal.
    bar = tqdm(total=total, unit="s", disable=None if progress is None else not progress,
               mininterval=0.5, delay=1.0, leave=False,
               bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s sim [{elapsed}<{remaining}]")
    return bar
