"""Prescribed joint motion through a flexible arm's dynamics, its frozen-configuration
counterpart, residual-vibration closed forms and sinusoid fits (groups ``frozen_vs_varying``
and ``trajectories`` of the S4 study).

Full model (configuration dependent). With the joint angles theta(t) prescribed (rigid
joints: the actuated coordinates are theta) the minimal-coordinate equations of the arm,
B(nu) nuddot + H(nu, nudot) + K nu + D nudot = E tau with nu = (theta, delta), split into the
elastic rows (free coordinates f = delta) and the joint rows (actuated a = theta):

    B_ff fddot = r_f - B_fa theta'',              r = -H - K nu - D nudot,
    tau        = B_aa theta'' + B_af fddot - r_a,

the inversion of :mod:`flexdyn.flexarm.inversion` (De Luca & Siciliano, "Inversion-based
nonlinear control of robot arms with flexible links", J. Guidance, Control, and Dynamics
16(6), 1993) with the actuated accelerations w = theta''(t) given. B and H come from the
compiled closed-form chain (:class:`~flexdyn.flexarm.closed_form.ClosedFormArm`, De Luca &
Siciliano 1991); only (f, fdot) are integrated, theta is evaluated from the profile.

Frozen model: the same elastic rows with the mass matrix frozen at the initial configuration
nu0 = (theta(0), 0) and the velocity terms dropped,

    B_ff(nu0) fddot + D_ff fdot + K_ff f = -B_fa(nu0) theta'',
    tau = B_aa(nu0) theta'' + B_af(nu0) fddot,

i.e. the elastic equations' M_ee = B_ff, M_er = B_fa and K frozen at q0 and driven by the
prescribed joint accelerations: a linear time-invariant model whose free vibration is at the
locked-joint frequencies of the INITIAL configuration, sqrt(eig(B_ff(nu0)^-1 K_ff)) / 2 pi,
whereas the full model after the move vibrates at those of the FINAL configuration. Its
energy T = xdot^T B(nu0) xdot / 2, V = f^T K f / 2 (x = (theta, f)) obeys dE/dt = tau theta' -
fdot^T D fdot exactly, so both models report an energy balance.

Residual vibration of one flexible link (linear modal closed form). A uniform clamped-free
Euler-Bernoulli link (length L, bending stiffness EI, mass per length rhoA, no tip body) on a
hub whose angle theta(t) is prescribed, gravity off, small motion: with the cantilever modes
phi_k mass-normalised (int rhoA phi_k^2 = 1), beta_k L the roots of 1 + cos(bL) cosh(bL) = 0
and omega_k = (beta_k L)^2 sqrt(EI / (rhoA L^4)), the modal coordinates obey

    q_k'' + omega_k^2 q_k = -Gamma_k theta''(t),   Gamma_k = int_0^L rhoA x phi_k dx
                                                           = EI phi_k''(0) / omega_k^2,

(the second form from EI phi'''' = omega^2 rhoA phi and the free-end conditions). From rest at
t0, after the move (theta'' = 0 for t > tf) q_k = A_k sin(omega_k t + psi) with
A_k = (|Gamma_k| / omega_k) |int theta'' e^{-i omega_k t} dt| = |Gamma_k| |Theta'(omega_k)|
(one integration by parts: theta' vanishes at both ends), Theta'(omega) = int theta'(t)
e^{-i omega t} dt. With |phi_k(L)| = 2 / sqrt(rhoA L) and phi_k''(0) = 2 beta_k^2 / sqrt(rhoA L)
the tip deflection's residual amplitude in the link's root frame is

    a_k = |phi_k(L)| A_k = 4 L |Theta'(omega_k)| / (beta_k L)^2.

For a rest-to-rest move of amplitude Delta over T = tf - t0 and x = omega T / 2
(:func:`rate_spectrum`):

    cubic   theta' = 6 Delta s (1 - s) / T:        |Theta'| = 3 Delta |sin x - x cos x| / x^3,
    quintic theta' = 30 Delta s^2 (1 - s)^2 / T:   |Theta'| = 15 Delta |(3 - x^2) sin x
                                                               - 3 x cos x| / x^5,

s = (t - t0) / T (both are Delta times the spherical Bessel forms 3 j1(x)/x and 15 j2(x)/x^2);
their nulls (:func:`spectrum_nulls`) are tan x = x (cubic: x = 4.493, 7.725, ...) and
tan x = 3 x / (3 - x^2) (quintic: 5.763, 9.095, ...). Sources: the modal forcing of a
hub-driven beam as in Cannon & Schmitz, "Initial experiments on the end-point control of a
flexible one-link robot", IJRR 3(3), 1984; cubic and quintic profiles after Spong, Hutchinson &
Vidyasagar, *Robot Modeling and Control*, 2006, ch. 5 (S4's trajectory planning).

Sinusoid fit (:func:`fit_sinusoids`): y(t) = c + sum_k exp(-s_k tau) (a_k cos 2 pi f_k tau +
b_k sin 2 pi f_k tau), tau = t - t[0], by ``scipy.optimize.least_squares`` from the peaks of a
Hann-windowed, zero-padded numpy FFT of the record (initial frequencies from the data only).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.control.trajectories import Signal, stack
from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.flexarm.inversion import actuated_coordinates, free_coordinates
from flexdyn.sim.result import SimulationResult

Array = NDArray[np.float64]

__all__ = ["PrescribedRun", "SinusoidFit", "cantilever_beta_l", "fit_sinusoids",
           "prescribed_motion", "prescribed_result", "rate_spectrum",
           "single_link_residual_amplitude", "spectrum_nulls", "stable_step", "torque_spectrum"]


@dataclass(frozen=True)
class PrescribedRun:
    """A prescribed joint motion through the full or the frozen model (module docstring).

    Parameters
    ----------
    t : ndarray
        Sample times (N,) [s].
    theta : ndarray
        Joint angles (N, nj) [rad] (the prescribed ones).
    tau : ndarray
        Joint torques (N, nj) [N m] that impose them.
    delta : ndarray
        Modal coordinates (N, nd).
    tip_deflection : ndarray
        v_i(L_i) (N, nj) [m], link i's tip in its root frame (0 for rigid links).
    kinetic, potential, work_in, work_diss : ndarray
        Energies (N,) [J]: kinetic, elastic (+ gravity, full model), the joint torques'
        work and the dissipated energy.
    """

    t: Array
    theta: Array
    tau: Array
    delta: Array
    tip_deflection: Array
    kinetic: Array
    potential: Array
    work_in: Array
    work_diss: Array


def prescribed_motion(cf: ClosedFormArm, signals: Sequence[Signal], duration: float,
                      dt: float, output_every: int = 1, frozen: bool = False) -> PrescribedRun:
    """The arm's elastic coordinates and joint torques under the prescribed joint angles
    ``signals`` (module docstring: full model, or ``frozen`` at the initial configuration),
    from rest with zero deflection (gravity off: the static deflection is zero), by RK4 at a
    fixed step dt. Within a step the profile is sampled one-sided (the first and last stages
    1e-9 dt inside the step), so an acceleration that jumps at a step boundary (a cubic's
    ends, when t0 and tf are multiples of dt) enters on the correct side.

    Parameters
    ----------
    cf : ClosedFormArm
        The compiled model of an arm with rigid joints and unsegmented links.
    signals : sequence of Signal
        One per joint (value [rad], rate [rad/s], acceleration [rad/s^2]).
    duration : float
        Simulated time from t = 0 [s].
    dt : float
        RK4 step [s].
    output_every : int
        Record every this many steps.
    frozen : bool
        The frozen-configuration model instead of the full one.

    Returns
    -------
    PrescribedRun
        The recorded samples (t = 0 included).
    """
    arm = cf.arm
    if arm.nm or cf.n_nu != arm.n_nu:
        raise NonPhysicalError("prescribed motion: expected rigid joints and unsegmented links "
                               f"({arm.n_nu} coordinates), got {arm.nm} motors and "
                               f"{cf.n_nu} coordinates", name="arm",
                               expected="rigid joints, unsegmented", got=cf.n_nu)
    sig = list(signals)
    nj = arm.nj
    if not (np.array_equal(actuated_coordinates(arm), np.arange(nj))
            and np.array_equal(free_coordinates(arm), np.arange(nj, cf.n_nu))):
        raise NonPhysicalError("prescribed motion: expected nu = (theta, delta)", name="arm",
                               expected="(theta, delta)", got="another coordinate order")
    a, f = slice(0, nj), slice(nj, cf.n_nu)
    n, nf = cf.n_nu, cf.n_nu - nj
    K, D = cf.K, cf.D
    Kff, Dff = K[f, f].copy(), D[f, f].copy()
    has_d = bool(np.any(D))
    th0 = stack(sig, 0.0)[0]
    nu0 = np.zeros(n)
    nu0[a] = th0
    B0 = cf.mass(nu0).copy()
    B0ff_inv = np.linalg.inv(B0[f, f])
    B0fa, B0af, B0aa = B0[f, a].copy(), B0[a, f].copy(), B0[a, a].copy()
    nu, nud = np.zeros(n), np.zeros(n)
    out = np.zeros(2 * nf + 2)

    def profile(t: float) -> tuple[Array, Array, Array]:
        v = np.array([s(t) for s in sig])
        return v[:, 0], v[:, 1], v[:, 2]

    def evaluate(t: float, z: Array) -> tuple[Array, Array]:
        """(zdot, tau) at time t, state z = (f, fdot, W_in, W_diss)."""
        th, thd, thdd = profile(t)
        fv, fd = z[:nf], z[nf:2 * nf]
        if frozen:
            fdd = B0ff_inv @ (-(Kff @ fv) - B0fa @ thdd - (Dff @ fd if has_d else 0.0))
            tau = B0aa @ thdd + B0af @ fdd
            pdiss = float(fd @ Dff @ fd) if has_d else 0.0
        else:
            nu[a], nu[f], nud[a], nud[f] = th, fv, thd, fd
            B, H = cf.terms(nu, nud)
            r = -H - K @ nu
            if has_d:
                r -= D @ nud
            fdd = np.linalg.solve(B[f, f], r[f] - B[f, a] @ thdd)
            tau = B[a, a] @ thdd + B[a, f] @ fdd - r[a]
            pdiss = float(nud @ D @ nud) if has_d else 0.0
        out[:nf], out[nf:2 * nf] = fd, fdd
        out[2 * nf], out[2 * nf + 1] = float(tau @ thd), pdiss
        return out.copy(), tau

    steps = int(round(duration / dt))
    every = max(1, int(output_every))
    rows = steps // every + 1
    T = np.zeros(rows)
    Z = np.zeros((rows, 2 * nf + 2))
    TAU = np.zeros((rows, arm.nj))
    z = np.zeros(2 * nf + 2)
    TAU[0] = evaluate(0.0, z)[1]
    inside = 1e-9 * dt
    row = 1
    for k in range(steps):
        t = k * dt
        k1, _ = evaluate(t + inside, z)
        k2, _ = evaluate(t + 0.5 * dt, z + 0.5 * dt * k1)
        k3, _ = evaluate(t + 0.5 * dt, z + 0.5 * dt * k2)
        k4, _ = evaluate(t + dt - inside, z + dt * k3)
        z = z + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if (k + 1) % every == 0:
            T[row] = (k + 1) * dt
            Z[row] = z
            TAU[row] = evaluate(T[row], z)[1]
            row += 1
    theta = np.array([stack(sig, float(ti))[0] for ti in T])
    rate = np.array([stack(sig, float(ti))[1] for ti in T])
    kin, pot, tip = np.zeros(rows), np.zeros(rows), np.zeros((rows, arm.nj))
    for i in range(rows):
        nu[a], nu[f], nud[a], nud[f] = theta[i], Z[i, :nf], rate[i], Z[i, nf:2 * nf]
        if frozen:
            kin[i] = 0.5 * float(nud @ B0 @ nud)
            pot[i] = 0.5 * float(Z[i, :nf] @ Kff @ Z[i, :nf])
        else:
            kin[i], pot[i] = cf.energies(nu, nud)
        tip[i] = cf.tip_deflections(nu)
    return PrescribedRun(t=T, theta=theta, tau=TAU, delta=Z[:, :nf].copy(),
                         tip_deflection=tip, kinetic=kin, potential=pot,
                         work_in=Z[:, 2 * nf].copy(), work_diss=Z[:, 2 * nf + 1].copy())


@dataclass(frozen=True)
class SinusoidFit:
    """Damped sinusoids fitted to a record (module docstring), ascending frequency.

    Parameters
    ----------
    frequencies_hz : ndarray
        f_k (n,) [Hz] of the reported components.
    amplitudes : ndarray
        sqrt(a_k^2 + b_k^2) (n,) at the record's first sample (unit of the record).
    decay_rates : ndarray
        s_k (n,) [1/s].
    offset : float
        c.
    residual_rms : float
        rms of the fit's residual (unit of the record).
    periods : float
        Length of the record in periods of the lowest fitted frequency.
    """

    frequencies_hz: Array
    amplitudes: Array
    decay_rates: Array
    offset: float
    residual_rms: float
    periods: float


def _spectrum_peaks(t: Array, y: Array, n: int, rel_height: float) -> Array:
    from scipy.signal import find_peaks

    dt = float(t[1] - t[0])
    yy = (y - np.mean(y)) * np.hanning(y.size)
    nfft = 8 * int(2 ** math.ceil(math.log2(y.size)))
    F = np.abs(np.fft.rfft(yy, nfft))
    fr = np.fft.rfftfreq(nfft, dt)
    idx, _ = find_peaks(F, height=rel_height * float(F.max()))
    idx = idx[np.argsort(F[idx])[::-1][:n]]
    out = []
    for i in idx:  # parabolic refinement of the peak on the log magnitude
        if 0 < i < F.size - 1:
            lm, l0, lp = np.log(F[i - 1:i + 2])
            den = lm - 2 * l0 + lp
            out.append(fr[i] + (0.5 * (lm - lp) / den if den else 0.0) * (fr[1] - fr[0]))
        else:
            out.append(fr[i])
    return np.sort(np.array(out, float))


def fit_sinusoids(t: ArrayLike, y: ArrayLike, n: int, rel_height: float = 1e-3,
                  rel_amplitude: float = 1e-2) -> SinusoidFit:
    """Fit up to n damped sinusoids plus an offset to the record y(t) (module docstring): the
    initial frequencies are the n highest peaks (above ``rel_height`` of the highest) of its
    windowed FFT, then every frequency, decay rate, amplitude and the offset are refined by
    nonlinear least squares (analytic Jacobian); components whose linear-fit amplitude at the
    FFT frequencies is below ``rel_amplitude`` of the largest (leakage, harmonics) are dropped
    before that, and any below it after the fit are not reported.

    Parameters
    ----------
    t : array_like, shape (N,)
        Evenly spaced sample times [s].
    y : array_like, shape (N,)
        The record.
    n : int
        Most sinusoids to fit.
    rel_height : float
        Smallest spectral peak considered, relative to the highest.
    rel_amplitude : float
        Smallest fitted amplitude reported, relative to the largest.
    """
    from scipy.optimize import least_squares

    t = np.asarray(t, float)
    y = np.asarray(y, float)
    f0 = _spectrum_peaks(t, y, n, rel_height)
    tau = t - t[0]
    m = f0.size
    scale = float(np.max(np.abs(y - np.mean(y)))) or 1.0

    def model(p: Array) -> Array:
        out = np.full_like(tau, p[0])
        for k in range(m):
            fk, sk, ak, bk = p[1 + 4 * k:5 + 4 * k]
            w = 2.0 * math.pi * fk * tau
            out += np.exp(np.clip(-sk * tau, -700.0, 700.0)) * (ak * np.cos(w) + bk * np.sin(w))
        return out

    # linear least squares for the amplitudes at the FFT frequencies; the components above
    # rel_amplitude of the largest go on to the full nonlinear problem
    def linear(freqs: Array) -> Array:
        cols = [np.ones_like(tau)] + [g(2 * math.pi * fk * tau) for fk in freqs
                                      for g in (np.cos, np.sin)]
        return np.linalg.lstsq(np.column_stack(cols), y, rcond=None)[0]

    ab = linear(f0)
    amp0 = np.hypot(ab[1::2], ab[2::2])
    f0 = f0[amp0 >= rel_amplitude * amp0.max()]
    m = f0.size
    ab = linear(f0)
    p0 = [ab[0]]
    for k in range(m):
        p0 += [f0[k], 0.0, ab[1 + 2 * k], ab[2 + 2 * k]]

    def jac(p: Array) -> Array:
        J = np.empty((tau.size, 1 + 4 * m))
        J[:, 0] = 1.0
        for k in range(m):
            fk, sk, ak, bk = p[1 + 4 * k:5 + 4 * k]
            w = 2.0 * math.pi * fk * tau
            e = np.exp(np.clip(-sk * tau, -700.0, 700.0))
            c, s_ = e * np.cos(w), e * np.sin(w)
            J[:, 1 + 4 * k] = 2.0 * math.pi * tau * (bk * c - ak * s_)
            J[:, 2 + 4 * k] = -tau * (ak * c + bk * s_)
            J[:, 3 + 4 * k], J[:, 4 + 4 * k] = c, s_
        return J / scale

    sol = least_squares(lambda p: (model(p) - y) / scale, np.array(p0), jac=jac, method="lm",
                        xtol=1e-13, ftol=1e-13, gtol=1e-13, max_nfev=100 * (4 * m + 1))
    p = sol.x
    fr = np.abs(p[1::4][:m])
    amp = np.hypot(p[3::4][:m], p[4::4][:m])
    keep = np.flatnonzero(amp >= rel_amplitude * amp.max())
    keep = keep[np.argsort(fr[keep])]
    res = model(p) - y
    return SinusoidFit(frequencies_hz=fr[keep], amplitudes=amp[keep],
                       decay_rates=p[2::4][:m][keep], offset=float(p[0]),
                       residual_rms=float(np.sqrt(np.mean(res * res))),
                       periods=float(fr[keep][0] * (t[-1] - t[0])))


def torque_spectrum(t: ArrayLike, tau: ArrayLike) -> tuple[Array, Array]:
    """One-sided amplitude spectrum of joint torques (numpy FFT, mean removed, no window).

    Parameters
    ----------
    t : array_like, shape (N,)
        Evenly spaced sample times [s].
    tau : array_like, shape (N, nj)
        Joint torques [N m].

    Returns
    -------
    f : ndarray, shape (N // 2 + 1,)
        Frequencies [Hz].
    amplitude : ndarray, shape (N // 2 + 1, nj)
        2 |FFT| / N [N m].
    """
    t = np.asarray(t, float)
    x = np.asarray(tau, float).reshape(t.size, -1)
    F = np.fft.rfft(x - x.mean(axis=0), axis=0)
    return np.fft.rfftfreq(t.size, float(t[1] - t[0])), 2.0 * np.abs(F) / t.size


def rate_spectrum(degree: int, delta: float, move_time: float, omega: ArrayLike) -> Array:
    """|Theta'(omega)| = |int theta'(t) e^{-i omega t} dt| [rad] of a rest-to-rest cubic
    (degree 3) or quintic (5) move of amplitude delta [rad] over move_time [s] (module
    docstring), at omega (any shape) [rad/s].

    Parameters
    ----------
    degree : int
        3 or 5.
    delta : float
        Move amplitude [rad].
    move_time : float
        Duration T [s].
    omega : array_like
        Angular frequencies [rad/s].
    """
    x = 0.5 * np.asarray(omega, float) * move_time
    if degree == 3:
        return 3.0 * abs(delta) * np.abs(np.sin(x) - x * np.cos(x)) / x ** 3
    if degree == 5:
        return 15.0 * abs(delta) * np.abs((3.0 - x * x) * np.sin(x) - 3.0 * x * np.cos(x)) / x ** 5
    raise NonPhysicalError(f"rate spectrum: expected degree 3 or 5, got {degree}",
                           name="degree", expected="3 | 5", got=degree)


def spectrum_nulls(degree: int, count: int = 6) -> Array:
    """The first ``count`` positive nulls x = omega T / 2 of :func:`rate_spectrum`
    (cubic: tan x = x; quintic: tan x = 3 x / (3 - x^2)), by bracketing one root per
    interval (k pi, (k + 1) pi) of sin x - x cos x, resp. (3 - x^2) sin x - 3 x cos x.

    Parameters
    ----------
    degree : int
        3 or 5.
    count : int
        Number of nulls.
    """
    from scipy.optimize import brentq

    if degree == 3:
        def g(x: float) -> float:
            return math.sin(x) - x * math.cos(x)
    elif degree == 5:
        def g(x: float) -> float:
            return (3.0 - x * x) * math.sin(x) - 3.0 * x * math.cos(x)
    else:
        raise NonPhysicalError(f"spectrum nulls: expected degree 3 or 5, got {degree}",
                               name="degree", expected="3 | 5", got=degree)
    out: list[float] = []
    k = 1
    while len(out) < count:
        lo, hi = k * math.pi + 1e-9, (k + 1) * math.pi - 1e-9
        if g(lo) * g(hi) < 0:
            out.append(brentq(g, lo, hi, xtol=1e-14))
        k += 1
    return np.array(out)


def cantilever_beta_l(count: int) -> Array:
    """The first ``count`` roots beta_k L of 1 + cos(bL) cosh(bL) = 0 (clamped-free
    Euler-Bernoulli beam), written cos(bL) + 1 / cosh(bL) = 0 to stay well scaled.

    Parameters
    ----------
    count : int
        Number of roots.
    """
    from scipy.optimize import brentq

    def g(x: float) -> float:
        return math.cos(x) + 1.0 / math.cosh(x)

    return np.array([brentq(g, (k + 0.5) * math.pi - 1.0, (k + 0.5) * math.pi + 1.0,
                            xtol=1e-14) for k in range(count)])


def single_link_residual_amplitude(degree: int, delta: float, move_time: float, length: float,
                                   ei: float, rho_a: float, mode: int = 1
                                   ) -> tuple[float, float]:
    """Tip residual amplitude a_k = 4 L |Theta'(omega_k)| / (beta_k L)^2 [m] of mode k of a
    uniform clamped-free link on a prescribed hub after a rest-to-rest cubic or quintic move
    (module docstring), and omega_k [rad/s].

    Parameters
    ----------
    degree : int
        3 (cubic) or 5 (quintic).
    delta : float
        Move amplitude [rad].
    move_time : float
        Duration [s].
    length : float
        L [m].
    ei : float
        EI [N m^2].
    rho_a : float
        Mass per length [kg/m].
    mode : int
        k (1: the first).
    """
    bl = float(cantilever_beta_l(mode)[-1])
    omega = bl * bl * math.sqrt(ei / (rho_a * length ** 4))
    return 4.0 * length * float(rate_spectrum(degree, delta, move_time, omega)) / bl ** 2, omega


def stable_step(cf: ClosedFormArm, theta: ArrayLike, dt_max: float, limit: float = 1.25
                ) -> tuple[float, int]:
    """An RK4 step for :func:`prescribed_motion`: dt_max divided by the smallest integer m
    with omega_max dt_max / m <= limit, omega_max the highest locked-joint frequency
    sqrt(max eig(B_ff^-1 K_ff)) [rad/s] at joint angles theta (RK4 is stable below 2.83 and
    keeps the lowest modes' phase error ~ (omega dt)^4 / 120). Returns (dt, m).

    Parameters
    ----------
    cf : ClosedFormArm
        The model (rigid joints, nu = (theta, delta)).
    theta : array_like, shape (nj,)
        Joint angles [rad].
    dt_max : float
        Largest step [s].
    limit : float
        Bound on omega_max dt.
    """
    nj = cf.nj
    nu = np.zeros(cf.n_nu)
    nu[:nj] = np.asarray(theta, float)
    B = cf.mass(nu)
    w2 = np.linalg.eigvals(np.linalg.solve(B[nj:, nj:], cf.K[nj:, nj:])).real
    m = max(1, math.ceil(math.sqrt(max(float(w2.max()), 0.0)) * dt_max / limit))
    return dt_max / m, m


def prescribed_result(run: PrescribedRun, t_move: float) -> SimulationResult:
    """The run as a :class:`~flexdyn.sim.result.SimulationResult`: channels ``theta`` [rad],
    ``tau`` [N m], ``delta`` (modal coordinates), ``tip_deflection`` [m] and the energy
    channels; metrics ``joint_torque_peak_nm`` (max |tau|), ``tip_deflection_max_m``,
    ``residual_peak_m`` (max |tip deflection| after t_move), ``energy_balance_rel``.

    Parameters
    ----------
    run : PrescribedRun
        The prescribed motion.
    t_move : float
        End of the move [s].
    """
    from flexdyn.sim.metrics import energy_balance_rel

    ch = {"theta": run.theta, "tau": run.tau, "delta": run.delta,
          "tip_deflection": run.tip_deflection, "kinetic_energy": run.kinetic,
          "potential_energy": run.potential, "work_in": run.work_in, "work_diss": run.work_diss}
    units = {"theta": "rad", "tau": "N m", "delta": "1", "tip_deflection": "m",
             "kinetic_energy": "J", "potential_energy": "J", "work_in": "J", "work_diss": "J"}
    res = SimulationResult(t=run.t, channels=ch, units=units)
    after = run.t > t_move
    res.metrics.update({
        "joint_torque_peak_nm": float(np.max(np.abs(run.tau))),
        "tip_deflection_max_m": float(np.max(np.abs(run.tip_deflection))),
        "residual_peak_m": float(np.max(np.abs(run.tip_deflection[after]))) if after.any()
        else None,
        "energy_balance_rel": energy_balance_rel(run.kinetic, run.potential, run.work_in,
                                                 run.work_diss),
        "simulated_time_s": float(run.t[-1])})
    return res
