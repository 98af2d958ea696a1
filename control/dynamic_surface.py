"""S1's controllers for flexible manipulators in singularly perturbed form: dynamic surface control
(slow), backstepping (fast), their composite, and joint-space computed torque / PD for comparison
(SEEDS.md S1 "Model", "Two time scales", "Control").

Every controller has ONE call signature ``controller(t, measurement) -> command`` (t [s]; the
measurements are the small dataclasses below; commands are joint torques [N m], shape (n,)).

S1-form model (:class:`SingularPerturbationModel`)
--------------------------------
n joint angles theta, m elastic coordinates delta; inertia B(theta, delta) (n+m, n+m) SPD,
velocity terms H = (Hr, Hf), stiffness K and damping D (m, m), joint damping Dr (n, n)::

    B [thetadd; deltadd] + [Hr; Hf] + [Dr thetad; K delta + D deltad] = [tau; 0].

With B^-1 = [[B11, B12], [B21, B22]] (blocks of the INVERSE inertia, S1's notation: B11 (n, n),
B12 (n, m), B21 (m, n), B22 (m, m)), eps = 1 / Km (Km the smallest stiffness = smallest
eigenvalue of K), delta = eps q, Ks = eps K (S1 sec. 3):

* slow model (eps = 0, hence delta = 0, evaluated on the quasi-static manifold)::

      thetadd = Br^-1 (tau_s - Hr - Dr thetad),   Br = (B11 - B12 B22^-1 B21)^-1,

  and by the block-inverse (Schur complement) identity Br is exactly the rigid block
  B[:n, :n](theta, 0) of the inertia itself (:func:`slow_inertia` returns it; a test checks the
  identity). The quasi-static deflection is K delta_bar = B22^-1 B21 (tau_s - Hr - Dr thetad) - Hf
  (:func:`quasi_static_deflection`).
* fast model in the stretched time s = t / sqrt(eps), z1 = q - q_bar = (delta - delta_bar) / eps,
  z2 = dq/ds = deltad / sqrt(eps), at a frozen slow state::

      dz1/ds = z2,   dz2/ds = -B22 Ks z1 + B21 tau_f,      i.e. z' = A_f z + B_f tau_f,

  linear, parameterised by theta (:func:`fast_model`). Real-time rates are the stretched ones
  divided by sqrt(eps).

Dynamic surface control (:class:`DynamicSurfaceControl`; S1 sec. 4.1, after Swaroop, Hedrick,
Yip & Gerdes, IEEE TAC 45(10), 2000)
-----------------------------------------------------------------------------------------------
x1 = theta, x2 = thetad, reference x1d(t) with rate x1d'::

    S1 = x1 - x1d,                  x2_bar = x1d' - k1 S1            (virtual control)
    tau1 x2d' + x2d = x2_bar,       x2d(0) = x2_bar(0)              (first-order filter)
    S2 = x2 - x2d,                  tau_s = Br (x2d' - k2 S2) + Hr + Dr x2.

On the slow model x2' = x2d' - k2 S2, so S2' = -k2 S2 exactly and, with the filter error
y = x2d - x2_bar, S1' = -k1 S1 + S2 + y, y' = -y / tau1 - x2_bar', y(0) = 0. Hence
|y| <= tau1 sup|x2_bar'| and the tracking error is ultimately bounded by
|S1| <~ tau1 sup|x2_bar'| / k1: DSC trades the differentiation of the virtual control (which
backstepping needs, and which would need x1d''' for x1d(t) = chaos) for an O(tau1) residual. As
tau1 -> 0, x2d -> x2_bar and the law tends to ideal backstepping = computed torque with
Kp = k1 k2, Kv = k1 + k2 (e'' + (k1 + k2) e' + k1 k2 e = 0).

Filter constant. S1 does not give tau1. Default tau1 = 0.02 s: the filter pole 1/tau1 = 50 1/s
is 5x faster than the fastest slow-loop pole (k1 = 10 1/s), which Swaroop et al.'s bound needs
(tau1 small against 1/k), and the residual tracking error tau1 sup|x2_bar'| / k1 stays at a few
mrad for the chaotic reference (|x2_bar'| <~ 3 rad/s^2; 4.9e-3 rad measured on the rigid test
arm). Smaller tau1 brings the law closer to computed torque but widens its bandwidth towards the
elastic dynamics. Caveat: with S1's Table 4 joint stiffnesses (Ks2 = 2.5 N m/rad against a
link-2 inertia of ~7e-3 kg m^2, ~19 rad/s) the elastic dynamics are NOT faster than this filter,
so the time-scale separation the design assumes is weak for that reading of the data.

Filter integration. The filter state lives in the controller. Two ways to use it:

* ``dsc(t, m)`` (stateful): between two DISTINCT successive call times t_c < t the filter is
  advanced exactly, for x2_bar varying linearly between its values at t_c and t (first-order
  hold): with r = (t - t_c)/tau1, e = exp(-r),
  x2d(t) = e x2d(t_c) + (1 - e) x2_bar(t_c) + (1 - (1 - e)/r) (x2_bar(t) - x2_bar(t_c)).
  A call at the latest call time, or at any time between the last committed time and it,
  recomputes from the last committed state (RK stages at equal times, rejected trial steps);
  the state at the latest call time is committed when a later time arrives. Times before the
  committed one raise :class:`NonPhysicalError`; :meth:`DynamicSurfaceControl.reset` restarts.
  Meant for fixed-step integrators (RK4 stage times are non-decreasing).
* :meth:`DynamicSurfaceControl.law` ``(t, theta, thetad, x2d) -> (tau_s, x2d')`` (pure): the
  caller integrates x2d with the plant (adaptive integrators), starting from
  :meth:`DynamicSurfaceControl.filter_initial`.

Backstepping (:class:`BacksteppingFast`; S1 sec. 4.2, after Krstic, Kanellakopoulos & Kokotovic,
*Nonlinear and Adaptive Control Design*, Wiley 1995, ch. 2)
-----------------------------------------------------------------------------------------------
On dz1/ds = z2, dz2/ds = -A3 z1 + B2 tau_f (A3 = B22 Ks, B2 = B21), desired z_d(s) (0 for
deflection suppression)::

    e1 = z_d - z1,    v_d = z_d' + k1b e1,    e2 = v_d - z2,
    tau_f = B2^+ (v_d' + A3 z1 + k2b e2 [+ e1]),      v_d' = z_d'' + k1b (z_d' - z2).

With B2 square and invertible the error dynamics are exactly linear::

    de1/ds = -k1b e1 + e2,     de2/ds = -k2b e2 [- e1],

a cascade (S1's law, default) or, with ``cross_term=True``, Krstic's form whose Lyapunov function
V = (|e1|^2 + |e2|^2)/2 has V' = -k1b |e1|^2 - k2b |e2|^2. With m > n (S1: m = 4 modes, n = 2
torques) B2^+ is the least-squares inverse: only the projection P e2 (P = B2 B2^+, the orthogonal
projector on range B2) is assigned, d(P e2)/ds = -k2b P e2 exactly for a scalar k2b (P commutes
with k2b I); the rest of the deflection is governed by the plant. In real time the designed
rates are k1b / sqrt(eps), k2b / sqrt(eps).

Composite (:class:`SingularPerturbationComposite`; S1 sec. 3-4, Kokotovic, Khalil & O'Reilly,
*Singular Perturbation Methods in Control*, 1986, ch. 7): tau = tau_s + tau_f with tau_s from
the DSC on the measured (theta, thetad) and tau_f from the backstepping on
z1 = (delta - delta_bar(theta, thetad, tau_s)) / eps, z2 = deltad / sqrt(eps), B evaluated ONCE
per call at (theta, 0).

Fast LQR (:class:`FastLQR`; Siciliano & Book, Int. J. Robot. Res. 7(4), 1988, composite
control): tau_f = -G(theta) (zeta1, zeta2), a state feedback of the fast variables measured from
the slow manifold in position AND rate (zeta2 = deltad - delta_bar_s'), G the discrete LQR gain of
the fast model sampled with the controller's zero-order hold (:func:`fast_lqr_gain`), scheduled on
theta_2. The alternative to S1's backstepping where B21 is badly conditioned (class docstring).

Comparison laws: :class:`JointComputedTorque` tau = Br (x1d'' + Kv e' + Kp e) + Hr + Dr x2
(e = x1d - x1; Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, 2006, sec. 8.3) on
the slow model, and :class:`JointPD` tau = Kp e + Kd e' (model-free tracking PD; the regulation
PD with gravity compensation of :mod:`flexdyn.control.joint_pd` has a different interface and
reference, so it is not reused here).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import scipy.linalg
from numpy.typing import NDArray
from scipy.linalg.lapack import dpotrf as _dpotrf

from flexdyn.errors import NonPhysicalError, ShapeError, SingularConfigurationError, check_positive

Array = NDArray[np.float64]
Reference = Callable[[float], Any]

__all__ = ["BacksteppingFast", "SingularPerturbationComposite", "DynamicSurfaceControl", "FastLQR",
           "FastModel",
           "FlexibleMeasurement", "InverseBlocks", "JointComputedTorque", "JointMeasurement",
           "JointPD", "ManifoldTerms", "SingularPerturbationModel", "fast_lqr_gain", "fast_model",
           "inverse_blocks", "manifold_terms", "perturbation_parameter",
           "quasi_static_deflection", "slow_inertia", "slow_terms"]


# --------------------------------------------------------------------------------------------
# model interface and derived terms
# --------------------------------------------------------------------------------------------
@runtime_checkable
class SingularPerturbationModel(Protocol):
    """A manipulator in S1 form (module docstring). ``n`` joints, ``m`` elastic coordinates;
    ``K``, ``D`` (m, m) [N m/rad-like modal units], ``Dr`` (n, n) [N m s/rad];
    ``B(theta, delta)`` (n+m, n+m) SPD [kg m^2]; ``H(theta, thetad, delta, deltad)`` (n+m,)
    velocity (Coriolis/centrifugal) terms [N m], no damping or stiffness inside."""

    n: int
    m: int
    K: Array
    D: Array
    Dr: Array

    def B(self, theta: Array, delta: Array) -> Array: ...

    def H(self, theta: Array, thetad: Array, delta: Array, deltad: Array) -> Array: ...


@dataclass(frozen=True, slots=True)
class InverseBlocks:
    """Blocks of B^-1: B11 (n, n), B12 (n, m), B21 (m, n), B22 (m, m)."""

    B11: Array
    B12: Array
    B21: Array
    B22: Array


@dataclass(frozen=True, slots=True)
class FastModel:
    """Fast subsystem at a frozen slow state: eps = 1/Km; A3 = B22 Ks (m, m); B2 = B21 (m, n);
    A_f = [[0, I], [-A3, 0]] (2m, 2m) and B_f = [[0], [B2]] (2m, n), in stretched time."""

    eps: float
    A3: Array
    B2: Array

    @property
    def A_f(self) -> Array:
        m = self.A3.shape[0]
        return np.block([[np.zeros((m, m)), np.eye(m)], [-self.A3, np.zeros((m, m))]])

    @property
    def B_f(self) -> Array:
        return np.vstack((np.zeros_like(self.B2), self.B2))


def _inv_spd(M: Array) -> Array:
    """M^-1 of an SPD M; LAPACK dpotrf (Cholesky, ~1 us at n + m <= ~10, against ~4 us for
    np.linalg.cholesky on the 1 kHz hot path) is the positive-definiteness check."""
    if _dpotrf(M, lower=0, clean=0, overwrite_a=0)[1] != 0:
        raise SingularConfigurationError(
            f"S1 model: expected a positive definite inertia B, got eigenvalues "
            f"{np.linalg.eigvalsh(0.5 * (M + M.T))}")
    return np.linalg.inv(M)


def inverse_blocks(model: SingularPerturbationModel, theta: Array, delta: Array | None = None, *,
                   B: Array | None = None) -> InverseBlocks:
    """Blocks of B(theta, delta)^-1 (delta = 0 by default: the quasi-static manifold); ``B``
    an already evaluated inertia (then theta, delta are not used)."""
    n, m = model.n, model.m
    if B is None:
        B = model.B(theta, np.zeros(m) if delta is None else delta)
    Bi = _inv_spd(B)
    return InverseBlocks(Bi[:n, :n], Bi[:n, n:], Bi[n:, :n], Bi[n:, n:])


@dataclass(frozen=True, slots=True)
class ManifoldTerms:
    """B0 = B(theta, 0) (n+m, n+m) and H0 = H(theta, thetad, 0, 0) (n+m,): the model evaluated
    ONCE per control call on the quasi-static manifold and shared by the slow and fast laws."""

    B0: Array
    H0: Array


def manifold_terms(model: SingularPerturbationModel, theta: Array, thetad: Array) -> ManifoldTerms:
    """:class:`ManifoldTerms` at (theta, thetad)."""
    z = np.zeros(model.m)
    return ManifoldTerms(model.B(theta, z), model.H(theta, thetad, z, z))


def perturbation_parameter(model: SingularPerturbationModel) -> float:
    """eps = 1 / Km, Km the smallest eigenvalue of the (symmetric) stiffness K (S1 sec. 3)."""
    if model.m == 0:
        raise NonPhysicalError("perturbation parameter: expected m >= 1 elastic coordinates, "
                               "got 0", name="m", expected=">= 1", got=0)
    km = float(np.linalg.eigvalsh(0.5 * (model.K + model.K.T))[0])
    return 1.0 / check_positive("smallest stiffness Km", km)


def slow_inertia(model: SingularPerturbationModel, theta: Array) -> Array:
    """Br(theta) = (B11 - B12 B22^-1 B21)^-1 on the manifold delta = 0, computed as the equal
    rigid block B[:n, :n](theta, 0) (block-inverse identity; module docstring). (n, n)."""
    n = model.n
    return model.B(theta, np.zeros(model.m))[:n, :n]


def slow_terms(model: SingularPerturbationModel, theta: Array, thetad: Array,
               terms: ManifoldTerms | None = None) -> tuple[Array, Array]:
    """(Br (n, n), h_r (n,)) with h_r = Hr(theta, thetad, 0, 0) + Dr thetad, so that the slow
    model reads Br thetadd + h_r = tau_s."""
    n = model.n
    mt = manifold_terms(model, theta, thetad) if terms is None else terms
    return mt.B0[:n, :n], mt.H0[:n] + model.Dr @ thetad


def quasi_static_deflection(model: SingularPerturbationModel, theta: Array, thetad: Array,
                            tau_s: Array,
                            terms: ManifoldTerms | None = None,
                            K_inv: Array | None = None) -> Array:
    """delta_bar (m,) solving K delta_bar = B22^-1 B21 (tau_s - Hr - Dr thetad) - Hf, terms at
    (theta, thetad, 0, 0) (the eps = 0 limit of the elastic rows).

    Computed without the inverse blocks through B22^-1 B21 = -B_fr B_rr^-1 (from B^-1 B = I,
    B_rr, B_fr the blocks of B itself): K delta_bar = -Hf - B_fr thetadd_slow with
    thetadd_slow = B_rr^-1 (tau_s - Hr - Dr thetad) the slow model's acceleration. ``terms``,
    ``K_inv`` (m, m): precomputed manifold terms and K^-1 (hot paths)."""
    mt = manifold_terms(model, theta, thetad) if terms is None else terms
    H, B0, n = mt.H0, mt.B0, model.n
    acc = np.linalg.solve(B0[:n, :n], tau_s - H[:n] - model.Dr @ thetad)
    rhs = -H[n:] - B0[n:, :n] @ acc
    return K_inv @ rhs if K_inv is not None else np.linalg.solve(model.K, rhs)


def fast_model(model: SingularPerturbationModel, theta: Array,
               blocks: InverseBlocks | None = None) -> FastModel:
    """The fast subsystem (A3 = B22 Ks, B2 = B21) at theta (module docstring)."""
    eps = perturbation_parameter(model)
    bl = inverse_blocks(model, theta) if blocks is None else blocks
    return FastModel(eps=eps, A3=bl.B22 @ (eps * model.K), B2=bl.B21)


# --------------------------------------------------------------------------------------------
# measurements
# --------------------------------------------------------------------------------------------
@dataclass(slots=True)
class JointMeasurement:
    """Joint encoders: theta (n,) [rad], thetad (n,) [rad/s]."""

    theta: Array
    thetad: Array


@dataclass(slots=True)
class FlexibleMeasurement:
    """Joint encoders and elastic coordinates: theta, thetad (n,); delta (m,), deltad (m,)
    (modal amplitudes and rates, or joint deflections for flexible joints)."""

    theta: Array
    thetad: Array
    delta: Array
    deltad: Array


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _gain(name: str, value: Any, n: int, *, allow_zero: bool = False) -> Array:
    """Scalar, (n,) or diagonal (n, n) gain -> (n,) positive (or >= 0) vector."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    elif a.shape == (n, n):
        if np.any(a - np.diag(np.diag(a))):
            raise ShapeError(f"{name}: expected a diagonal gain, got off-diagonal entries",
                             name=name, expected="diagonal", got=a.tolist())
        a = np.diag(a).copy()
    if a.shape != (n,):
        raise ShapeError(f"{name}: expected a scalar, ({n},) or diagonal ({n}, {n}), got "
                         f"{a.shape}", name=name, expected=(n,), got=a.shape)
    bad = (a < 0.0) if allow_zero else (a <= 0.0)
    if not np.all(np.isfinite(a)) or np.any(bad):
        raise NonPhysicalError(f"{name}: expected {'non-negative' if allow_zero else 'positive'}"
                               f" finite gains, got {a.tolist()}", name=name,
                               expected=">= 0" if allow_zero else "> 0", got=a.tolist())
    return a


_ONES: dict[int, Array] = {}


def _ref(reference: Reference, t: float, n: int) -> tuple[Array, Array, Array]:
    """Evaluate a reference t -> (x, xd, xdd) (scalars broadcast to all n joints)."""
    x, xd, xdd = reference(t)
    one = _ONES.get(n)
    if one is None:
        one = _ONES.setdefault(n, np.ones(n))
    try:
        return x * one, xd * one, xdd * one
    except ValueError as exc:
        raise ShapeError(f"reference: expected scalars or ({n},) arrays, got shapes "
                         f"{np.shape(x)}, {np.shape(xd)}, {np.shape(xdd)}", name="reference",
                         expected=(n,), got=np.shape(x)) from exc


def _vec(name: str, x: Any, n: int) -> Array:
    a = np.asarray(x, dtype=float)
    if a.shape != (n,):
        raise ShapeError(f"{name}: expected shape ({n},), got {a.shape}", name=name,
                         expected=(n,), got=a.shape)
    return a


# --------------------------------------------------------------------------------------------
# slow law: dynamic surface control
# --------------------------------------------------------------------------------------------
class DynamicSurfaceControl:
    """S1's dynamic surface control of the slow model (module docstring).

    S1 = x1 - x1d, x2_bar = x1d' - k1 S1, tau1 x2d' + x2d = x2_bar, S2 = x2 - x2d,
    tau_s = Br (x2d' - k2 S2) + Hr + Dr x2.
    ``dsc(t, JointMeasurement | FlexibleMeasurement) -> tau_s`` (n,) [N m] (stateful filter);
    :meth:`law` the pure form; :attr:`last` holds (S1, S2, x2d, x2d', x2_bar) of the last call.

    Parameters
    ----------
    model : SingularPerturbationModel
        Model in S1 form (:class:`SingularPerturbationModel`) with n joints; m may be 0 for a
        rigid arm.
    reference : callable
        ``t -> (x1d, x1d', x1d'')`` joint reference [rad, rad/s, rad/s^2], (n,) arrays or
        scalars for all joints (e.g. :class:`~flexdyn.control.chaotic.JerkReference`); only
        x1d and x1d' are used.
    k1 : float or array_like, optional
        Surface gain of S1 [1/s], positive: scalar, (n,) or diagonal (n, n) (S1: 10).
    k2 : float or array_like, optional
        Surface gain of S2 [1/s], positive: scalar, (n,) or diagonal (n, n) (S1: 7).
    tau1 : float, optional
        Time constant of the first-order filter [s], > 0 (module docstring).
    """

    def __init__(self, model: SingularPerturbationModel, reference: Reference, k1: Any = 10.0,
                 k2: Any = 7.0,
                 tau1: float = 0.02) -> None:
        self.model = model
        self.reference = reference
        n = model.n
        self.k1 = _gain("k1", k1, n)
        self.k2 = _gain("k2", k2, n)
        self.tau1 = check_positive("tau1", tau1)
        self.last: tuple[Array, ...] | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the filter state (the next call initialises x2d = x2_bar)."""
        self._committed: tuple[float, Array, Array] | None = None
        self._tentative: tuple[float, Array, Array] | None = None

    def set_filter_state(self, t: float, x2d: Array, x2_bar: Array) -> None:
        """Commit the filter state x2d (n,) and the virtual control x2_bar (n,) at time t [s]
        (the next call at a later time advances from it): linearisations of the sampled loop
        (:func:`flexdyn.studies.s1.runner.closed_loop_eigenvalues`).

        Parameters
        ----------
        t : float
            Time [s] of the committed state.
        x2d : (n,) array_like
            Filter output x2d [rad/s].
        x2_bar : (n,) array_like
            Virtual control x2_bar at ``t`` [rad/s].
        """
        n = self.model.n
        self._committed = (float(t), _vec("x2d", x2d, n).copy(), _vec("x2_bar", x2_bar, n).copy())
        self._tentative = None

    def filter_state(self) -> tuple[float, Array, Array] | None:
        """(t, x2d, x2_bar) at the latest call time (None before the first call)."""
        s = self._tentative if self._tentative is not None else self._committed
        return None if s is None else (s[0], s[1].copy(), s[2].copy())

    def virtual(self, t: float, theta: Array) -> Array:
        """x2_bar = x1d' - k1 (theta - x1d) (n,).

        Parameters
        ----------
        t : float
            Time [s] at which the reference is evaluated.
        theta : (n,) array_like
            Joint angles [rad].

        Returns
        -------
        (n,) ndarray
            Virtual control x2_bar [rad/s].
        """
        x1d, x1dd, _ = _ref(self.reference, t, self.model.n)
        return x1dd - self.k1 * (theta - x1d)

    def filter_initial(self, t0: float, theta0: Array) -> Array:
        """x2d(t0) = x2_bar(t0) (n,).

        Parameters
        ----------
        t0 : float
            Initial time [s].
        theta0 : (n,) array_like
            Joint angles at ``t0`` [rad].

        Returns
        -------
        (n,) ndarray
            Initial filter state x2d(t0) [rad/s].
        """
        return self.virtual(t0, np.asarray(theta0, float)).copy()

    def law(self, t: float, theta: Array, thetad: Array, x2d: Array,
            terms: ManifoldTerms | None = None) -> tuple[Array, Array]:
        """(tau_s (n,), x2d' (n,)) for a given filter state x2d (pure).

        Parameters
        ----------
        t : float
            Time [s].
        theta : (n,) array_like
            Joint angles x1 [rad].
        thetad : (n,) array_like
            Joint rates x2 [rad/s].
        x2d : (n,) array_like
            Filter state [rad/s], integrated by the caller from :meth:`filter_initial`.
        terms : ManifoldTerms or None, optional
            Model terms B(theta, 0), H(theta, thetad, 0, 0) already evaluated at
            (theta, thetad) (:func:`manifold_terms`); None: evaluated here.

        Returns
        -------
        tau_s : (n,) ndarray
            Slow joint torques [N m].
        x2dd : (n,) ndarray
            Filter rate x2d' = (x2_bar - x2d) / tau1 [rad/s^2].
        """
        xbar = self.virtual(t, theta)
        x2dd = (xbar - x2d) / self.tau1
        Br, hr = slow_terms(self.model, theta, thetad, terms)
        S2 = thetad - x2d
        return Br @ (x2dd - self.k2 * S2) + hr, x2dd

    def _advance(self, t: float, xbar: Array) -> Array:
        if self._committed is None:
            self._committed = (t, xbar.copy(), xbar.copy())
            self._tentative = None
            return self._committed[1]
        tent = self._tentative
        if tent is not None and t > tent[0]:
            self._committed = tent
            self._tentative = None
        tc, x2d_c, xbar_c = self._committed
        if t < tc:
            raise NonPhysicalError(f"dynamic surface control: expected call times >= {tc} s "
                                   f"(last committed), got {t} s; call reset() to restart",
                                   name="t", expected=f">= {tc}", got=t)
        if t == tc:
            return x2d_c
        r = (t - tc) / self.tau1
        e = math.exp(-r)
        lin = r / 2.0 - r * r / 6.0 if r < 1e-4 else 1.0 + math.expm1(-r) / r
        x2d = e * x2d_c + (1.0 - e) * xbar_c + lin * (xbar - xbar_c)
        self._tentative = (t, x2d, xbar.copy())
        return x2d

    def __call__(self, t: float, m: JointMeasurement | FlexibleMeasurement,
                 terms: ManifoldTerms | None = None) -> Array:
        n = self.model.n
        theta, thetad = _vec("theta", m.theta, n), _vec("thetad", m.thetad, n)
        x1d, x1dd, _ = _ref(self.reference, t, n)
        xbar = x1dd - self.k1 * (theta - x1d)
        x2d = self._advance(float(t), xbar)
        x2dd = (xbar - x2d) / self.tau1
        Br, hr = slow_terms(self.model, theta, thetad, terms)
        S2 = thetad - x2d
        self.last = (theta - x1d, S2, x2d, x2dd, xbar)
        return Br @ (x2dd - self.k2 * S2) + hr


# --------------------------------------------------------------------------------------------
# fast law: backstepping
# --------------------------------------------------------------------------------------------
class BacksteppingFast:
    """S1's backstepping law for the fast subsystem (module docstring).

    Parameters: ``model`` (:class:`SingularPerturbationModel`, m >= 1), ``k1b``, ``k2b`` (scalar,
    (m,) or diagonal (m, m); stretched-time rates, S1: 10 and 5), ``cross_term`` (add e1 to the
    bracket: Krstic's form).

    :meth:`law` ``(z1, z2, A3, B2, zd=None) -> tau_f`` the linear-plant law (zd = (z_d, z_d',
    z_d'') (m,) each in stretched time, default 0); ``bs(t, FlexibleMeasurement, tau_s=None) ->
    tau_f`` (n,) [N m] builds the fast model at (theta, 0) and z1, z2 about the quasi-static
    deflection of tau_s (default 0).
    """

    def __init__(self, model: SingularPerturbationModel, k1b: Any = 10.0, k2b: Any = 5.0, *,
                 cross_term: bool = False) -> None:
        self.model = model
        m = model.m
        if m < 1:
            raise NonPhysicalError("backstepping: expected a model with m >= 1 elastic "
                                   "coordinates, got 0", name="m", expected=">= 1", got=m)
        self.k1b = _gain("k1b", k1b, m)
        self.k2b = _gain("k2b", k2b, m)
        self.cross_term = bool(cross_term)
        self.eps = perturbation_parameter(model)
        self._sqeps = math.sqrt(self.eps)
        self._Ks = self.eps * np.asarray(model.K, float)
        self._K_inv = np.linalg.inv(np.asarray(model.K, float))

    def law(self, z1: Array, z2: Array, A3: Array, B2: Array,
            zd: tuple[Array, Array, Array] | None = None) -> Array:
        """tau_f = B2^+ (v_d' + A3 z1 + k2b e2 [+ e1]) (module docstring)."""
        if zd is None:
            e1 = -z1
            vd = self.k1b * e1
            vdd = -self.k1b * z2
        else:
            z_d, z_dd, z_ddd = zd
            e1 = z_d - z1
            vd = z_dd + self.k1b * e1
            vdd = z_ddd + self.k1b * (z_dd - z2)
        e2 = vd - z2
        rhs = vdd + A3 @ z1 + self.k2b * e2
        if self.cross_term:
            rhs = rhs + e1
        try:
            if B2.shape[0] == B2.shape[1]:
                return np.linalg.solve(B2, rhs)
            # B2^+ of a full-column-rank (m, n) B2, m > n: (B2^T B2)^-1 B2^T (normal equations;
            # cond(B2)^2 stays ~1e3-1e4 for S1-type models)
            return np.linalg.solve(B2.T @ B2, B2.T @ rhs)
        except np.linalg.LinAlgError as exc:
            raise SingularConfigurationError(
                f"backstepping: expected B21 of full column rank, got singular values "
                f"{np.linalg.svd(B2, compute_uv=False)}") from exc

    def fast_state(self, m: FlexibleMeasurement, tau_s: Array | None = None,
                   terms: ManifoldTerms | None = None) -> tuple[Array, Array]:
        """(z1, z2) = ((delta - delta_bar) / eps, deltad / sqrt(eps)) (m,) each."""
        model = self.model
        n = model.n
        tau = np.zeros(n) if tau_s is None else tau_s
        dbar = quasi_static_deflection(model, m.theta, m.thetad, tau, terms, self._K_inv)
        return ((np.asarray(m.delta, float) - dbar) / self.eps,
                np.asarray(m.deltad, float) / self._sqeps)

    def __call__(self, t: float, m: FlexibleMeasurement, tau_s: Array | None = None,
                 terms: ManifoldTerms | None = None) -> Array:
        model = self.model
        theta = _vec("theta", m.theta, model.n)
        thetad = _vec("thetad", m.thetad, model.n)
        _vec("delta", m.delta, model.m)
        _vec("deltad", m.deltad, model.m)
        mt = manifold_terms(model, theta, thetad) if terms is None else terms
        bl = inverse_blocks(model, theta, B=mt.B0)
        z1, z2 = self.fast_state(m, tau_s, mt)
        return self.law(z1, z2, bl.B22 @ self._Ks, bl.B21)


# --------------------------------------------------------------------------------------------
# fast law: discrete LQR on the sampled fast model (composite control of Siciliano & Book)
# --------------------------------------------------------------------------------------------
def fast_lqr_gain(model: SingularPerturbationModel, B0: Array, dt: float, r: float,
                  q: float = 1.0) -> Array:
    """G (n, 2m): the discrete LQR gain of the fast model at a frozen slow state, sampled with a
    zero-order hold of period ``dt`` [s] (:class:`FastLQR` docstring), from B0 = B(theta, 0)
    (n+m, n+m). State zeta = (delta - delta_bar, deltad - delta_bar') (2m,), tau_f = -G zeta."""
    n, m = model.n, model.m
    Bi = _inv_spd(np.asarray(B0, float))
    B21, B22 = Bi[n:, :n], Bi[n:, n:]
    K, D = np.asarray(model.K, float), np.asarray(model.D, float)
    A = np.zeros((2 * m + n, 2 * m + n))
    A[:m, m:2 * m] = np.eye(m)
    A[m:2 * m, :m] = -B22 @ K
    A[m:2 * m, m:2 * m] = -B22 @ D
    A[m:2 * m, 2 * m:] = B21
    E = scipy.linalg.expm(A * dt)  # ZOH: [[Ad, Bd], [0, I]] (Van Loan)
    Ad, Bd = E[:2 * m, :2 * m], E[:2 * m, 2 * m:]
    Mf = np.linalg.inv(B22)  # elastic inertia with the joints free (Schur complement)
    Q = q * dt * scipy.linalg.block_diag(K, 0.5 * (Mf + Mf.T))
    R = r * dt * np.eye(n)
    P = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    return np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)


# FastLQR gain tables by (B(theta_2) on the grid, K, D, dt, r, q): a study builds the same
# closed loop several times (metrics, re-runs, linearisations); the tables are read-only.
_GAIN_TABLES: dict[bytes, Array] = {}


class FastLQR:
    """Fast law of the composite control of Siciliano & Book ("A singular perturbation approach
    to control of lightweight flexible manipulators", Int. J. Robot. Res. 7(4), 1988; Kokotovic,
    Khalil & O'Reilly 1986, ch. 7): a stabilising state feedback of the FAST variables only, here
    the discrete-time LQR of the fast model sampled at the controller's rate.

    Fast variables (physical time; S1's stretched ones are z1 = zeta1 / eps,
    z2 = zeta2 / sqrt(eps))::

        zeta1 = delta - delta_bar,       delta_bar = quasi_static_deflection(theta, thetad, tau_s)
        zeta2 = deltad - delta_bar_s',   K delta_bar_s = -Hf(theta, thetad) - B_fr(theta) x2d'

    zeta1 is S1's z1 (up to eps); zeta2 removes the rate of the quasi-static deflection that the
    slow law's OWN acceleration x2d' (the DSC filter output, :class:`DynamicSurfaceControl`)
    produces, so the law vanishes on the slow manifold also in rate: Kokotovic et al.'s
    z2 = sqrt(eps) (q' - q_bar'), which S1 approximates by sqrt(eps) q'. delta_bar_s' is the
    backward difference of delta_bar_s between successive calls (0 at the first call; a call at
    the latest time recomputes from the state committed before it, as the DSC filter does). Why
    x2d' and not the slow acceleration x2d' - k2 S2 of delta_bar itself: the difference of
    -k2 S2 = -k2 (thetad - x2d) is a one-sample-delayed joint ACCELERATION feedback that
    destabilises the sampled loop at useful gains.

    Fast model at the frozen slow state (B^-1 blocks B21, B22 at (theta, 0))::

        zeta1' = zeta2,   zeta2' = -B22 (K zeta1 + D zeta2) + B21 tau_f,

    S1's (A_f, B_f) in physical time. Sampled exactly under the zero-order hold of period dt
    (Ad, Bd by the matrix exponential), cost sum_k dt (zeta_k^T Q zeta_k + tau_k^T R tau_k) with
    Q = q blockdiag(K, B22^-1) (twice the fast elastic energy: strain plus kinetic energy of the
    deflection rates with the joints free, B22^-1 = B_ff - B_fr B_rr^-1 B_rf), R = r I_n;
    G = (R + Bd^T P Bd)^-1 Bd^T P Ad with P the discrete Riccati solution
    (scipy.linalg.solve_discrete_are); tau_f = -G (zeta1, zeta2).

    Why it works where S1's backstepping does not: the LQR gain is G ~ R^-1 Bd^T P, i.e. it acts
    through B21^T (each input direction weighted by how well it reaches the modes: joint 1, behind
    its 0.17 kg m^2 hub, gets a small share), while S1's law goes through B21^+ (weak directions
    amplified by 1/sigma_min) and cancels the elastic stiffness (A3 z1) to impose stretched-time
    rates k1b, k2b far above the modes' own (the first fast mode is at 1.3 in stretched time
    against k1b = 10): 55 N m peaks. The LQR spends torque only where it buys damping, and the
    sampled design accounts for the 1 kHz hold (the 1993 rad/s mode is 0.63 x Nyquist).

    ``tau_f = lqr(t, FlexibleMeasurement, tau_s, x2dd, terms=None)`` (n,) [N m];
    :attr:`last` = (zeta1, zeta2, G) of the last call.

    Parameters
    ----------
    model : SingularPerturbationModel
        Model in S1 form (:class:`SingularPerturbationModel`) with m >= 1 elastic coordinates.
    dt : float
        Control period [s] of the zero-order hold, > 0.
    r : float, optional
        Torque weight [J / (N m)^2], > 0: a torque |tau| held costs as much as an elastic
        energy r |tau|^2 / 2 kept as long.
    q : float, optional
        Weight on twice the elastic energy [dimensionless], > 0.
    n_grid : int, optional
        The gain is scheduled on a uniform grid of ``n_grid`` intervals of theta_2 over
        [-pi, pi] (linear interpolation) when the inertia on the manifold depends on theta_2
        only (a planar 2-joint arm in a horizontal plane; checked at construction: B(theta, 0)
        invariant under theta_1); otherwise, or with ``n_grid = 0``, designed at every call.
        Tables are cached by their inputs and read-only.
    """

    def __init__(self, model: SingularPerturbationModel, dt: float, r: float = 0.03, q: float = 1.0,
                 n_grid: int = 180) -> None:
        self.model = model
        if model.m < 1:
            raise NonPhysicalError("fast LQR: expected a model with m >= 1 elastic "
                                   "coordinates, got 0", name="m", expected=">= 1", got=model.m)
        self.dt = check_positive("dt", dt)
        self.r = check_positive("r", r)
        self.q = check_positive("q", q)
        self.eps = perturbation_parameter(model)
        self._K_inv = np.linalg.inv(np.asarray(model.K, float))
        n, m = model.n, model.m
        self.table: Array | None = None
        if int(n_grid) < 0:
            raise NonPhysicalError(f"fast LQR: expected n_grid >= 0, got {n_grid}",
                                   name="n_grid", expected=">= 0", got=n_grid)
        self.n_grid = int(n_grid)
        if self.n_grid and n == 2:
            z = np.zeros(m)
            Ba = np.array(model.B(np.array([0.0, 0.3]), z), float)
            Bb = np.array(model.B(np.array([1.1, 0.3]), z), float)
            if np.max(np.abs(Ba - Bb)) <= 1e-12 * np.max(np.abs(Ba)):
                grid = np.linspace(-math.pi, math.pi, self.n_grid + 1)
                Bs = np.array([model.B(np.array([0.0, g]), z) for g in grid], float)
                key = hashlib.sha1(b"".join(np.ascontiguousarray(a, float).tobytes() for a in (
                    Bs, model.K, model.D, np.array([self.dt, self.r, self.q])))).digest()
                tab = _GAIN_TABLES.get(key)
                if tab is None:
                    tab = np.array([fast_lqr_gain(model, B0, self.dt, self.r, self.q)
                                    for B0 in Bs])
                    tab.flags.writeable = False
                    if len(_GAIN_TABLES) >= 64:
                        _GAIN_TABLES.pop(next(iter(_GAIN_TABLES)))
                    _GAIN_TABLES[key] = tab
                self.table = tab
        self.last: tuple[Array, Array, Array] | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the manifold-rate state (the next call takes delta_bar_s' = 0)."""
        self._committed: tuple[float, Array] | None = None
        self._tentative: tuple[float, Array] | None = None

    def set_state(self, t: float, dbar_s: Array) -> None:
        """Commit delta_bar_s (m,) at time t [s] (linearisations of the sampled loop).

        Parameters
        ----------
        t : float
            Time [s] of the committed state.
        dbar_s : (m,) array_like
            delta_bar_s, the quasi-static deflection of the slow law's own acceleration
            (elastic coordinates' units).
        """
        self._committed = (float(t), _vec("dbar_s", dbar_s, self.model.m).copy())
        self._tentative = None

    def state(self) -> tuple[float, Array] | None:
        """(t, delta_bar_s) at the latest call time (None before the first call)."""
        s = self._tentative if self._tentative is not None else self._committed
        return None if s is None else (s[0], s[1].copy())

    def gain(self, theta: Array, B0: Array | None = None) -> Array:
        """G(theta) (n, 2m): interpolated in the theta_2 table, or designed at B0 = B(theta, 0).

        Parameters
        ----------
        theta : (n,) array_like
            Joint angles [rad] (the table is read at theta[1]).
        B0 : (n+m, n+m) array_like or None, optional
            Inertia B(theta, 0) when already evaluated (used without a table); None: evaluated
            here.

        Returns
        -------
        (n, 2m) ndarray
            Gain G with tau_f = -G (zeta1, zeta2).
        """
        tab = self.table
        if tab is None:
            if B0 is None:
                B0 = self.model.B(np.asarray(theta, float), np.zeros(self.model.m))
            return fast_lqr_gain(self.model, B0, self.dt, self.r, self.q)
        u = (float(theta[1]) + math.pi) % (2.0 * math.pi) / (2.0 * math.pi) * self.n_grid
        j = min(int(u), self.n_grid - 1)
        w = u - j
        return (1.0 - w) * tab[j] + w * tab[j + 1]

    def manifold_rate(self, t: float, dbar_s: Array) -> Array:
        """delta_bar_s' (m,) by the backward difference to the committed state (class
        docstring); advances the state.

        Parameters
        ----------
        t : float
            Call time [s], not before the committed time.
        dbar_s : (m,) ndarray
            delta_bar_s at ``t``.

        Returns
        -------
        (m,) ndarray
            delta_bar_s' (per second); zeros at the first call or at the committed time.
        """
        t = float(t)
        if self._committed is None:
            self._committed = (t, dbar_s.copy())
            self._tentative = None
            return np.zeros_like(dbar_s)
        tent = self._tentative
        if tent is not None and t > tent[0]:
            self._committed, self._tentative = tent, None
        tc, dc = self._committed
        if t < tc:
            raise NonPhysicalError(f"fast LQR: expected call times >= {tc} s (last committed), "
                                   f"got {t} s; call reset() to restart", name="t",
                                   expected=f">= {tc}", got=t)
        if t == tc:
            return np.zeros_like(dbar_s)
        self._tentative = (t, dbar_s.copy())
        return (dbar_s - dc) / (t - tc)

    def __call__(self, t: float, m: FlexibleMeasurement, tau_s: Array, x2dd: Array,
                 terms: ManifoldTerms | None = None) -> Array:
        model = self.model
        n = model.n
        theta = _vec("theta", m.theta, n)
        thetad = _vec("thetad", m.thetad, n)
        delta = _vec("delta", m.delta, model.m)
        deltad = _vec("deltad", m.deltad, model.m)
        mt = manifold_terms(model, theta, thetad) if terms is None else terms
        dbar = quasi_static_deflection(model, theta, thetad, _vec("tau_s", tau_s, n), mt,
                                       self._K_inv)
        dbs = self._K_inv @ (-mt.H0[n:] - mt.B0[n:, :n] @ _vec("x2dd", x2dd, n))
        zeta1 = delta - dbar
        zeta2 = deltad - self.manifold_rate(t, dbs)
        G = self.gain(theta, mt.B0)
        self.last = (zeta1, zeta2, G)
        return -(G[:, :model.m] @ zeta1 + G[:, model.m:] @ zeta2)


# --------------------------------------------------------------------------------------------
# composite
# --------------------------------------------------------------------------------------------
class SingularPerturbationComposite:
    """tau = tau_s + tau_f (module docstring): ``slow`` a :class:`DynamicSurfaceControl` (or any
    slow law with the same call), ``fast`` a :class:`BacksteppingFast` (S1) or a
    :class:`FastLQR` (needs the DSC's x2d', read from ``slow.last``) on the same model.

    ``comp(t, FlexibleMeasurement) -> tau`` (n,) [N m]; :attr:`last` = (tau_s, tau_f).

    Parameters
    ----------
    slow : DynamicSurfaceControl or JointComputedTorque
        Slow law tau_s, called as ``slow(t, m, terms)``.
    fast : BacksteppingFast or FastLQR
        Fast law tau_f on the same model object as ``slow``.
    """

    def __init__(self, slow: DynamicSurfaceControl | JointComputedTorque,
                 fast: BacksteppingFast | FastLQR) -> None:
        if slow.model is not fast.model:
            raise NonPhysicalError("composite: expected the slow and fast laws on the same "
                                   "model", name="model", expected="same object",
                                   got=(slow.model, fast.model))
        self.slow = slow
        self.fast = fast
        self.model = fast.model
        self.last: tuple[Array, Array] | None = None

    def law(self, t: float, m: FlexibleMeasurement, x2d: Array) -> tuple[Array, Array]:
        """Pure form for a :class:`DynamicSurfaceControl` slow part: (tau (n,), x2d' (n,)) with
        the filter state x2d supplied by the caller (integrated with the plant).

        Parameters
        ----------
        t : float
            Time [s].
        m : FlexibleMeasurement
            Joint angles and rates theta, thetad (n,) [rad, rad/s] and elastic coordinates
            delta, deltad (m,).
        x2d : (n,) array_like
            DSC filter state [rad/s].

        Returns
        -------
        tau : (n,) ndarray
            tau_s + tau_f [N m].
        x2dd : (n,) ndarray
            Filter rate x2d' [rad/s^2].
        """
        if not isinstance(self.slow, DynamicSurfaceControl):
            raise NonPhysicalError("composite law(): expected a DynamicSurfaceControl slow part, "
                                   f"got {type(self.slow).__name__}", name="slow",
                                   expected="DynamicSurfaceControl",
                                   got=type(self.slow).__name__)
        if isinstance(self.fast, FastLQR):
            raise NonPhysicalError("composite law(): the FastLQR fast law is a sampled law with "
                                   "its own state; use the call form", name="fast",
                                   expected="BacksteppingFast", got="FastLQR")
        theta, thetad = np.asarray(m.theta, float), np.asarray(m.thetad, float)
        mt = manifold_terms(self.model, theta, thetad)
        tau_s, x2dd = self.slow.law(t, theta, thetad, x2d, mt)
        tau_f = self.fast(t, m, tau_s, mt)
        return tau_s + tau_f, x2dd

    def __call__(self, t: float, m: FlexibleMeasurement) -> Array:
        mt = manifold_terms(self.model, np.asarray(m.theta, float),
                            np.asarray(m.thetad, float))
        tau_s = self.slow(t, m, mt)
        if isinstance(self.fast, FastLQR):
            tau_f = self.fast(t, m, tau_s, self._slow_acc(), mt)
        else:
            tau_f = self.fast(t, m, tau_s, mt)
        self.last = (tau_s, tau_f)
        return tau_s + tau_f

    def _slow_acc(self) -> Array:
        """x2d' of the last DSC call (the slow acceleration FastLQR's manifold rate uses)."""
        last = getattr(self.slow, "last", None)
        if not isinstance(self.slow, DynamicSurfaceControl) or last is None:
            raise NonPhysicalError("composite: the FastLQR fast law needs a "
                                   "DynamicSurfaceControl slow part (its x2d')", name="slow",
                                   expected="DynamicSurfaceControl",
                                   got=type(self.slow).__name__)
        return last[3]


# --------------------------------------------------------------------------------------------
# comparison laws in joint space
# --------------------------------------------------------------------------------------------
class JointComputedTorque:
    """tau = Br (x1d'' + Kv e' + Kp e) + Hr + Dr x2, e = x1d - x1, on the slow model: the ideal
    closed loop e'' + Kv e' + Kp e = 0 (module docstring). ``Kp`` [1/s^2], ``Kv`` [1/s] (scalar,
    (n,) or diagonal). ``ctc(t, JointMeasurement | FlexibleMeasurement) -> tau`` (n,)."""

    def __init__(self, model: SingularPerturbationModel, reference: Reference, Kp: Any = 70.0,
                 Kv: Any = 17.0) -> None:
        self.model = model
        self.reference = reference
        self.Kp = _gain("Kp", Kp, model.n)
        self.Kv = _gain("Kv", Kv, model.n)

    def __call__(self, t: float, m: JointMeasurement | FlexibleMeasurement,
                 terms: ManifoldTerms | None = None) -> Array:
        n = self.model.n
        theta, thetad = _vec("theta", m.theta, n), _vec("thetad", m.thetad, n)
        x, xd, xdd = _ref(self.reference, t, n)
        Br, hr = slow_terms(self.model, theta, thetad, terms)
        return Br @ (xdd + self.Kv * (xd - thetad) + self.Kp * (x - theta)) + hr


class JointPD:
    """Model-free tracking PD tau = Kp (x1d - x1) + Kd (x1d' - x2): ``Kp`` [N m/rad], ``Kd``
    [N m s/rad] (scalar, (n,) or diagonal, >= 0), ``n`` joints, ``reference`` as for
    :class:`DynamicSurfaceControl`. ``pd(t, JointMeasurement | FlexibleMeasurement) -> tau``."""

    def __init__(self, n: int, reference: Reference, Kp: Any, Kd: Any) -> None:
        if int(n) < 1:
            raise NonPhysicalError(f"joint PD: expected n >= 1, got {n}", name="n",
                                   expected=">= 1", got=n)
        self.n = int(n)
        self.reference = reference
        self.Kp = _gain("Kp", Kp, self.n, allow_zero=True)
        self.Kd = _gain("Kd", Kd, self.n, allow_zero=True)

    def __call__(self, t: float, m: JointMeasurement | FlexibleMeasurement) -> Array:
        n = self.n
        theta, thetad = _vec("theta", m.theta, n), _vec("thetad", m.thetad, n)
        x, xd, _ = _ref(self.reference, t, n)
        return self.Kp * (x - theta) + self.Kd * (xd - thetad)
