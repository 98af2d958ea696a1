"""Analytic (assumed-modes) Euler-Bernoulli bending and torsion modes of a uniform beam.

Bending (plane ``"v"``: displacement along local y, stiffness EIz; plane ``"w"``: along local z,
stiffness EIy), x in [0, L] along the beam axis (docs/architecture.md):

    EI w'''' + rhoA w_tt = 0,     w = phi(x) e^{i omega t},   beta^4 = omega^2 rhoA / EI.

With lambda = beta L the frequency equations are (Meirovitch, *Fundamentals of Vibrations*,
ch. 8; Blevins, *Formulas for Natural Frequency and Mode Shape*, table 8-1), written here
divided by cosh(lambda) so that they stay O(1) for large lambda:

====================  ===========================================  ================
bc                    equation                                     root k near
====================  ===========================================  ================
clamped-free          cos(l) + sech(l) = 0                         (k - 1/2) pi
free-free             sech(l) - cos(l) = 0 (rigid l = 0 excluded)  (k + 1/2) pi
clamped-clamped       same as free-free                            (k + 1/2) pi
pinned-pinned         sin(l) = 0                                   k pi
clamped-pinned        sin(l) - cos(l) tanh(l) = 0                  (k + 1/4) pi
====================  ===========================================  ================

Clamped-free with a tip body at x = L (mass M_t, rotary inertia J_t about the beam's end point,
about the axis normal to the bending plane). Hamilton's principle gives the tip conditions
EI phi''(L) = omega^2 J_t phi'(L) and EI phi'''(L) = -omega^2 M_t phi(L). With mu = M_t/(rhoA L),
j = J_t/(rhoA L^3) the 2x2 determinant of phi = A (cosh - cos) + B (sinh - sin) gives (derived
for this module; tests/test_beam_analytic.py checks it against a separately built 4x4
determinant of the general solution)

    1 + c C + l mu (c S - s C) - l^3 j (S c + s C) + l^4 mu j (1 - c C) = 0,

c = cos l, s = sin l, C = cosh l, S = sinh l; it is solved divided by
C (1 + l mu + l^3 j + l^4 mu j) > 0.

Stable shapes. The textbook form A (cosh bx - cos bx) + B (sinh bx - sin bx) has A + B = O(e^-l)
and loses all digits near mode 12. Here every mode is written in the bounded basis

    phi(x) = a1 cos(bx) + a2 sin(bx) + a3 e^{-bx} + a4 e^{-b (L - x)},

whose four functions are O(1) on [0, L]; (a1..a4) is the null vector (SVD) of the well-scaled
4x4 boundary-condition matrix at the root, so mode 25 keeps ~14 digits.

Normalisation: int_0^L rhoA phi_i phi_j dx + M_t phi_i(L) phi_j(L) + J_t phi_i'(L) phi_j'(L)
= delta_ij, hence the generalised mass is I and the stiffness int EI phi_i'' phi_j'' dx =
diag(omega^2). Sign: the first of phi(L), phi'(L) L, phi''(L) L^2 that is not ~0 is positive.

Torsion: GJ theta'' = rhoIp theta_tt, gamma^2 = omega^2 rhoIp / GJ (Meirovitch, ch. 8), see
:func:`torsion_gamma_l_roots`. Source reference for the capability: S4 (assumed modes, bending
and torsional vibration of the links). SI units throughout.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from flexdyn.beam.basis import COMPONENTS, ModalBasis
from flexdyn.beam.section import (
    BOUNDARY_CONDITIONS,
    TORSION_BOUNDARY_CONDITIONS,
    BeamProperties,
)
from flexdyn.errors import NonPhysicalError, ShapeError, check_nonnegative

# Conditions at each end (x = 0, x = L) as names of the dimensionless rows d_m = phi^(m)/beta^m.
_END_CONDITIONS = {
    "clamped-free": ("clamped", "free"),
    "free-free": ("free", "free"),
    "clamped-clamped": ("clamped", "clamped"),
    "pinned-pinned": ("pinned", "pinned"),
    "clamped-pinned": ("clamped", "pinned"),
}
_END_ROWS = {"clamped": (0, 1), "pinned": (0, 2), "free": (2, 3)}

_RTOL = 4.0 * np.finfo(float).eps  # brentq's smallest admissible relative tolerance
_XTOL = 1e-300
_X_ROUNDOFF = 1e-12  # relative slack on x outside [0, L] accepted as round-off


def check_boundary_condition(bc: str, valid: tuple[str, ...] = BOUNDARY_CONDITIONS) -> str:
    """Return ``bc`` or raise :class:`NonPhysicalError` listing the valid names."""
    if bc not in valid:
        raise NonPhysicalError(f"boundary condition: expected one of {', '.join(valid)}; "
                               f"got {bc!r}", name="bc", expected=valid, got=bc)
    return bc


def _check_n(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ShapeError(f"n: expected an integer number of modes >= 1, got {n!r}", name="n",
                         expected=">= 1", got=n)
    return int(n)


def _brent(f: Callable[[float], float], a: float, b: float) -> float:
    return float(brentq(f, a, b, xtol=_XTOL, rtol=_RTOL, maxiter=200))


def _freq_eq(bc: str) -> Callable[[float], float]:
    """The no-tip frequency equation of ``bc`` divided by cosh (bounded, same roots l > 0)."""
    if bc == "clamped-free":
        return lambda z: math.cos(z) + 1.0 / math.cosh(z)
    if bc in ("free-free", "clamped-clamped"):
        return lambda z: 1.0 / math.cosh(z) - math.cos(z)
    if bc == "pinned-pinned":
        return math.sin
    return lambda z: math.sin(z) - math.cos(z) * math.tanh(z)  # clamped-pinned


def _bracket(bc: str, k: int) -> tuple[float, float]:
    """An interval holding exactly the k-th (k >= 1) elastic root (no tip body).

    cos(l) = -sech(l) has one root in each [(k-1) pi, k pi]; sech(l) = cos(l) one in
    [k pi, (k+1) pi] (besides l = 0); sin(l) in [(k-1/2) pi, (k+1/2) pi]; tan(l) = tanh(l) one in
    [k pi, (k+1/2) pi] (the end values have opposite signs and each function is monotone there
    up to the small sech/tanh corrections).
    """
    pi = math.pi
    if bc == "clamped-free":
        return (k - 1) * pi, k * pi
    if bc in ("free-free", "clamped-clamped"):
        return k * pi, (k + 1) * pi
    if bc == "pinned-pinned":
        return (k - 0.5) * pi, (k + 0.5) * pi
    return k * pi, (k + 0.5) * pi  # clamped-pinned


def _standard_roots(bc: str, n: int) -> NDArray[np.float64]:
    f = _freq_eq(bc)
    return np.array([_brent(f, *_bracket(bc, k)) for k in range(1, n + 1)])


def _tip_equation(mu: float, j: float) -> Callable[[ArrayLike], NDArray[np.float64]]:
    """Clamped-free with tip body, divided by cosh(l) (1 + l mu + l^3 j + l^4 mu j) > 0."""

    def f(z: ArrayLike) -> NDArray[np.float64]:
        z = np.asarray(z, dtype=float)
        c, s, t, sech = np.cos(z), np.sin(z), np.tanh(z), 1.0 / np.cosh(z)
        num = (sech + c + z * mu * (c * t - s) - z**3 * j * (t * c + s)
               + z**4 * mu * j * (sech - c))
        return num / (1.0 + z * mu + z**3 * j + z**4 * mu * j)

    return f


def _tip_roots(n: int, mu: float, j: float) -> NDArray[np.float64]:
    """First n roots of the tip-body equation: sign changes on a grid, refined by brentq.

    Mass only lowers eigenvalues, so l_k(mu, j) < l_k(0, 0) (clamped-free); the limit mu, j ->
    inf (tip held, two tip-body roots at 0) gives l_k > l_{k-2}(clamped-clamped). A pair of roots
    missed inside one grid cell would shift every later index by two and violate the upper bound
    (l_{k+2} > l_k(clamped-clamped) > l_k(clamped-free)), so the bounds are checked and the grid
    is refined until they hold.
    """
    f = _tip_equation(mu, j)
    upper = _standard_roots("clamped-free", n)
    lower = np.zeros(n)
    if n > 2:
        lower[2:] = _standard_roots("clamped-clamped", n - 2)
    hi = upper[-1] + 1e-9
    step = 0.01
    for _ in range(6):
        grid = np.concatenate([np.geomspace(1e-6, 0.5, 200, endpoint=False),
                               np.arange(0.5, hi + step, step)])
        values = f(grid)
        idx = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) <= 0)
        roots: list[float] = []
        for i in idx:
            r = _brent(lambda z: float(f(z)), grid[i], grid[i + 1])
            if not roots or r - roots[-1] > 1e-12 * r:
                roots.append(r)
        if len(roots) >= n:
            out = np.array(roots[:n])
            if np.all(out <= upper * (1 + 1e-12)) and np.all(out >= lower * (1 - 1e-12)):
                return out
        step /= 8.0
    raise NonPhysicalError(  # pragma: no cover - defensive, bounds hold for mu, j >= 0
        f"tip-body frequency equation: could not isolate {n} roots (mu={mu}, j={j})",
        name="beta_l", expected=f"{n} roots", got=None)


def beta_l_roots(bc: str, n: int, tip_mass_ratio: float = 0.0,
                 tip_inertia_ratio: float = 0.0) -> NDArray[np.float64]:
    """The first ``n`` elastic roots beta_k L of the bending frequency equation, shape (n,).

    Parameters
    ----------
    bc: one of :data:`BOUNDARY_CONDITIONS` (end x = 0 first). Free-free excludes the two rigid
        roots beta L = 0.
    n: number of roots (tested to k = 25 and beyond).
    tip_mass_ratio: mu = M_t / (rhoA L), clamped-free only.
    tip_inertia_ratio: j = J_t / (rhoA L^3), J_t about the beam's end point, clamped-free only.

    Roots are bracketed by known intervals (no tip) or by grid sign changes with bound checks
    (tip body) and refined with ``scipy.optimize.brentq`` to relative tolerance 4 eps.
    Equations: see the module docstring.
    """
    check_boundary_condition(bc)
    n = _check_n(n)
    mu = check_nonnegative("tip_mass_ratio", tip_mass_ratio)
    j = check_nonnegative("tip_inertia_ratio", tip_inertia_ratio)
    if mu == 0.0 and j == 0.0:
        return _standard_roots(bc, n)
    if bc != "clamped-free":
        raise NonPhysicalError(f"tip body: expected boundary condition 'clamped-free' with a tip "
                               f"mass or inertia, got {bc!r}", name="bc",
                               expected="clamped-free", got=bc)
    return _tip_roots(n, mu, j)


def _check_x(x: ArrayLike, length: float) -> NDArray[np.float64]:
    """x as a 1-D float array inside [0, L] (round-off outside is clipped)."""
    xa = np.asarray(x, dtype=float)
    if xa.ndim == 0:
        xa = xa.reshape(1)
    if xa.ndim != 1:
        raise ShapeError(f"x: expected a 1-D array of positions, got shape {xa.shape}",
                         name="x", expected="(m,)", got=xa.shape)
    slack = _X_ROUNDOFF * length
    if xa.size and not (np.all(np.isfinite(xa)) and xa.min() >= -slack
                        and xa.max() <= length + slack):
        bad = xa[~(np.isfinite(xa) & (xa >= -slack) & (xa <= length + slack))][0]
        raise NonPhysicalError(f"x: expected positions in [0, {length}] m, got {bad!r}",
                               name="x", expected=f"[0, {length}]", got=float(bad))
    return np.clip(xa, 0.0, length)


def check_component_deriv(component: str, deriv: int) -> None:
    """Raise :class:`NonPhysicalError` unless component is in COMPONENTS and deriv in 0..3."""
    if component not in COMPONENTS:
        raise NonPhysicalError(f"component: expected one of {COMPONENTS}, got {component!r}",
                               name="component", expected=COMPONENTS, got=component)
    if isinstance(deriv, bool) or not isinstance(deriv, int | np.integer) or not 0 <= deriv <= 3:
        raise NonPhysicalError(f"deriv: expected an integer in 0..3, got {deriv!r}",
                               name="deriv", expected="0..3", got=deriv)


def _rotate(a_cos: NDArray, a_sin: NDArray, m: int) -> tuple[NDArray, NDArray]:
    """(cos, sin) coefficients of the m-th derivative (per beta^m) of a_cos cos + a_sin sin."""
    return [(a_cos, a_sin), (a_sin, -a_cos), (-a_cos, -a_sin), (-a_sin, a_cos)][m % 4]


def _rows_at(lam: float, xi: float) -> NDArray[np.float64]:
    """d_m of [cos, sin, e^{-l xi}, e^{-l (1 - xi)}] at xi = x / L, shape (4 derivs, 4 funcs)."""
    c, s = math.cos(lam * xi), math.sin(lam * xi)
    em, ep = math.exp(-lam * xi), math.exp(-lam * (1.0 - xi))
    return np.array([[c, s, em, ep],  # d^m/d(l xi)^m of cos: c, -s, -c, s; of sin: s, c, -s, -c
                     [-s, c, -em, ep],
                     [-c, -s, em, ep],
                     [s, -c, -em, ep]])


def _bc_matrix(bc: str, lam: float, mu: float, j: float) -> NDArray[np.float64]:
    """4x4 boundary-condition matrix of the bounded basis (rows scaled to unit max)."""
    left, right = _END_CONDITIONS[bc]
    d0, d1 = _rows_at(lam, 0.0), _rows_at(lam, 1.0)
    rows = [d0[m] for m in _END_ROWS[left]]
    if right == "free" and (mu > 0.0 or j > 0.0):
        rows.append(d1[2] - lam**3 * j * d1[1])  # EI phi'' = omega^2 J_t phi'
        rows.append(d1[3] + lam * mu * d1[0])  # EI phi''' = -omega^2 M_t phi
    else:
        rows.extend(d1[m] for m in _END_ROWS[right])
    mat = np.array(rows)
    return mat / np.abs(mat).max(axis=1, keepdims=True)


class AnalyticBasis(ModalBasis):
    """Mass-normalised Euler-Bernoulli bending modes of a uniform beam (one plane).

    Parameters
    ----------
    props : BeamProperties
        Beam properties; EI = ``props.bending(plane)`` [N m^2], rhoA [kg/m], L [m].
    bc : str
        One of :data:`BOUNDARY_CONDITIONS`.
    n : int
        Number of elastic modes (free-free: rigid modes excluded).
    plane : str
        ``"v"`` (x-y bending, EIz) or ``"w"`` (x-z bending, EIy); the other components
        evaluate to zeros.
    tip_mass : float
        M_t [kg] at x = L (clamped-free only).
    tip_inertia : float
        J_t [kg m^2] of the tip body about the beam's end point, about the axis normal to
        the bending plane (clamped-free only).

    Notes
    -----
    Attributes: ``beta_l`` (n,), ``omega`` (n,) [rad/s], ``frequencies_hz`` (n,),
    ``stiffness = diag(omega^2)``, ``mass = I``, ``breakpoints = [0, L]``.
    Equations and normalisation: module docstring (Meirovitch, Fundamentals of Vibrations, ch. 8).
    """

    def __init__(self, props: BeamProperties, bc: str, n: int, plane: str = "v",
                 tip_mass: float = 0.0, tip_inertia: float = 0.0) -> None:
        check_boundary_condition(bc)
        self.props = props
        self.bc = bc
        self.n = _check_n(n)
        EI = props.bending(plane)
        self.plane = plane
        self.components = (plane,)
        L, rhoA = props.length, props.rhoA
        self.tip_mass = check_nonnegative("tip_mass", tip_mass)
        self.tip_inertia = check_nonnegative("tip_inertia", tip_inertia)
        mu, j = self.tip_mass / (rhoA * L), self.tip_inertia / (rhoA * L**3)
        self.beta_l = beta_l_roots(bc, self.n, mu, j)
        self.beta = self.beta_l / L
        self.omega = self.beta**2 * math.sqrt(EI / rhoA)
        self.frequencies_hz = self.omega / (2.0 * math.pi)
        self.breakpoints = np.array([0.0, L])
        self.stiffness = np.diag(self.omega**2)
        self.mass = np.eye(self.n)

        a = np.empty((4, self.n))
        for k, lam in enumerate(self.beta_l):
            _, sv, vh = np.linalg.svd(_bc_matrix(bc, lam, mu, j))
            a[:, k] = vh[-1]
            ends = _rows_at(lam, 1.0)[:3] @ vh[-1]  # d0, d1, d2 at x = L
            pick = ends[np.flatnonzero(np.abs(ends) > 1e-6 * np.abs(ends).max())[0]]
            a[:, k] *= np.sign(pick)
        # m-th derivative: beta^m (c_cos cos + c_sin sin + (-1)^m a3 e^{-bx} + a4 e^{-b(L-x)}).
        self._coef = np.empty((4, 4, self.n))
        for m in range(4):
            c_cos, c_sin = _rotate(a[0], a[1], m)
            self._coef[m] = self.beta**m * np.array([c_cos, c_sin, (-1.0) ** m * a[2], a[3]])
        # Mass normalisation by Gauss-Legendre (exact to round-off: entire integrand, the rule
        # has > 1.5 points per half wave of the highest mode plus 48).
        order = int(48 + 1.5 * self.beta_l[-1])
        xi, wi = np.polynomial.legendre.leggauss(order)
        xq, wq = 0.5 * L * (xi + 1.0), 0.5 * L * wi
        phi = self._eval(xq, 0)
        norm2 = rhoA * (wq @ phi**2)
        tip = self._eval(np.array([L]), 0)[0], self._eval(np.array([L]), 1)[0]
        norm2 += self.tip_mass * tip[0] ** 2 + self.tip_inertia * tip[1] ** 2
        self._coef /= np.sqrt(norm2)

    def _eval(self, x: NDArray[np.float64], deriv: int) -> NDArray[np.float64]:
        bx = x[:, None] * self.beta[None, :]
        c = self._coef[deriv]
        return (c[0] * np.cos(bx) + c[1] * np.sin(bx) + c[2] * np.exp(-bx)
                + c[3] * np.exp(bx - self.beta_l[None, :]))

    def shapes(self, x: ArrayLike, component: str = "v", deriv: int = 0) -> NDArray[np.float64]:
        """phi^(deriv)(x) for the plane's component, shape (len(x), n) [m^-deriv per unit eta];
        zeros for the other components. x in [0, L] [m].

        Parameters
        ----------
        x : array_like, shape (m,)
            Stations along the beam [m], in [0, L].
        component : str
            ``"v"``, ``"w"`` or ``"phi"``.
        deriv : int
            Order of the x-derivative, 0 to 3.
        """
        check_component_deriv(component, deriv)
        xa = _check_x(x, self.props.length)
        if component != self.plane:
            return np.zeros((xa.size, self.n))
        return self._eval(xa, int(deriv))


def torsion_gamma_l_roots(bc: str, n: int, tip_inertia_ratio: float = 0.0) -> NDArray[np.float64]:
    """First n roots gamma_k L of the torsion problem GJ theta'' = rhoIp theta_tt, shape (n,).

    gamma^2 = omega^2 rhoIp / GJ. clamped-free: cos(gL) = 0 -> (k - 1/2) pi; free-free (rigid
    twist excluded) and clamped-clamped: sin(gL) = 0 -> k pi. Clamped-free with a tip disc of
    polar inertia J_tip: the tip condition GJ theta'(L) = omega^2 J_tip theta(L) on theta = sin(gx)
    gives (derived here; Meirovitch, Fundamentals of Vibrations, sec. 8.3)

        gL tan(gL) = rhoIp L / J_tip,    i.e.  cos(z) - r z sin(z) = 0,  r = J_tip/(rhoIp L),

    one root in each [(k-1) pi, (k-1/2) pi] (end values (-1)^(k-1) and -r z (-1)^(k-1)).
    """
    check_boundary_condition(bc, TORSION_BOUNDARY_CONDITIONS)
    n = _check_n(n)
    r = check_nonnegative("tip_inertia_ratio", tip_inertia_ratio)
    k = np.arange(1, n + 1, dtype=float)
    if r > 0.0:
        if bc != "clamped-free":
            raise NonPhysicalError(f"tip disc: expected boundary condition 'clamped-free' with a "
                                   f"tip polar inertia, got {bc!r}", name="bc",
                                   expected="clamped-free", got=bc)

        def f(z: float) -> float:
            return math.cos(z) - r * z * math.sin(z)

        return np.array([_brent(f, (kk - 1.0) * math.pi, (kk - 0.5) * math.pi) for kk in k])
    if bc == "clamped-free":
        return (k - 0.5) * math.pi
    return k * math.pi


def _torsion_props(props: BeamProperties) -> tuple[float, float]:
    if props.GJ is None or props.rhoIp is None:
        raise NonPhysicalError("torsion: expected props.GJ and props.rhoIp (a beam built from a "
                               f"material and a section), got GJ={props.GJ}, "
                               f"rhoIp={props.rhoIp}", name="GJ", expected="values",
                               got=(props.GJ, props.rhoIp))
    return props.GJ, props.rhoIp


def torsion_frequencies_hz(props: BeamProperties, bc: str, n: int,
                           tip_polar_inertia: float = 0.0) -> NDArray[np.float64]:
    """First n torsional natural frequencies [Hz], f_k = gamma_k sqrt(GJ / rhoIp) / (2 pi).

    ``tip_polar_inertia`` J_tip [kg m^2] of a disc at x = L about the beam axis (clamped-free).
    See :func:`torsion_gamma_l_roots`.
    """
    GJ, rhoIp = _torsion_props(props)
    J = check_nonnegative("tip_polar_inertia", tip_polar_inertia)
    gl = torsion_gamma_l_roots(bc, n, J / (rhoIp * props.length))
    return gl / props.length * math.sqrt(GJ / rhoIp) / (2.0 * math.pi)


class AnalyticTorsionBasis(ModalBasis):
    """Mass-normalised torsion modes (component ``"phi"``, twist about local x [rad]).

    theta_k(x) = A_k sin(gamma_k x) (clamped-free, clamped-clamped) or A_k cos(gamma_k x)
    (free-free), A_k > 0 from int_0^L rhoIp theta_i theta_j dx + J_tip theta_i(L) theta_j(L) =
    delta_ij (closed form), so ``mass = I``, ``stiffness = diag(omega^2)`` with
    int GJ theta_i' theta_j' dx = omega_i^2 delta_ij. Requires props.GJ and props.rhoIp.
    Attributes ``gamma_l`` (n,), ``omega`` [rad/s], ``frequencies_hz``.
    Source: Meirovitch, Fundamentals of Vibrations, sec. 8.3; S4 (torsional vibration).

    Parameters
    ----------
    props : BeamProperties
        Beam properties with GJ [N m^2] and rhoIp [kg m]; L [m].
    bc : str
        One of :data:`flexdyn.beam.section.TORSION_BOUNDARY_CONDITIONS`.
    n : int
        Number of elastic modes (free-free: the rigid twist excluded).
    tip_polar_inertia : float
        J_tip [kg m^2] of a tip body about the beam axis at x = L (clamped-free only).
    """

    def __init__(self, props: BeamProperties, bc: str, n: int,
                 tip_polar_inertia: float = 0.0) -> None:
        GJ, rhoIp = _torsion_props(props)
        L = props.length
        self.props = props
        self.bc = check_boundary_condition(bc, TORSION_BOUNDARY_CONDITIONS)
        self.n = _check_n(n)
        self.tip_polar_inertia = check_nonnegative("tip_polar_inertia", tip_polar_inertia)
        self.components = ("phi",)
        self.gamma_l = torsion_gamma_l_roots(bc, self.n, self.tip_polar_inertia / (rhoIp * L))
        self.gamma = self.gamma_l / L
        self.omega = self.gamma * math.sqrt(GJ / rhoIp)
        self.frequencies_hz = self.omega / (2.0 * math.pi)
        self.breakpoints = np.array([0.0, L])
        self.stiffness = np.diag(self.omega**2)
        self.mass = np.eye(self.n)
        g, z = self.gamma, self.gamma_l
        if bc == "free-free":
            a_cos, a_sin = np.ones(self.n), np.zeros(self.n)
            norm2 = rhoIp * (L / 2.0 + np.sin(2.0 * z) / (4.0 * g))
        else:
            a_cos, a_sin = np.zeros(self.n), np.ones(self.n)
            norm2 = (rhoIp * (L / 2.0 - np.sin(2.0 * z) / (4.0 * g))
                     + self.tip_polar_inertia * np.sin(z) ** 2)
        scale = 1.0 / np.sqrt(norm2)
        self._coef = np.empty((4, 2, self.n))
        for m in range(4):
            c_cos, c_sin = _rotate(a_cos * scale, a_sin * scale, m)
            self._coef[m] = g**m * np.array([c_cos, c_sin])

    def shapes(self, x: ArrayLike, component: str = "phi", deriv: int = 0) -> NDArray[np.float64]:
        """theta^(deriv)(x), shape (len(x), n) [rad m^-deriv per unit eta]; zeros for v, w.

        Parameters
        ----------
        x : array_like, shape (m,)
            Stations along the beam [m], in [0, L].
        component : str
            ``"v"``, ``"w"`` or ``"phi"``.
        deriv : int
            Order of the x-derivative, 0 to 3.
        """
        check_component_deriv(component, deriv)
        xa = _check_x(x, self.props.length)
        if component != "phi":
            return np.zeros((xa.size, self.n))
        gx = xa[:, None] * self.gamma[None, :]
        c = self._coef[int(deriv)]
        return c[0] * np.cos(gx) + c[1] * np.sin(gx)


# The assumed-mode characteristic equations hold cosh(beta L): it overflows double precision
# beyond beta L = 710, so mode n is computable while its root, asymptotically
# beta_n L = (a n + b) pi (Meirovitch, Fundamentals of Vibrations, 2001, sec. 8.12), stays below
# 709. (a, b) per boundary condition; a tip body only lowers the roots.
_AMM_ROOT_ASYMPTOTE: dict[str, tuple[float, float]] = {
    "clamped-free": (1.0, -0.5), "free-free": (1.0, 0.5), "clamped-clamped": (1.0, 0.5),
    "pinned-pinned": (1.0, 0.0), "clamped-pinned": (1.0, 0.25),
}
AMM_MAX_BETA_L = 709.0


def amm_max_modes(bc: str) -> int:
    """Largest number of assumed modes whose characteristic roots stay below
    :data:`AMM_MAX_BETA_L` for boundary condition ``bc``."""
    a, b = _AMM_ROOT_ASYMPTOTE[bc]
    return int(math.floor((AMM_MAX_BETA_L / math.pi - b) / a))
