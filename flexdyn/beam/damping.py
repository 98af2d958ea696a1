"""Structural damping models for generalised (modal or FEM) coordinates.

Equation of motion: M q_dd + C q_d + K q = f, with M (n, n) symmetric positive definite and
K (n, n) symmetric positive (semi-)definite; C built by one of

- Rayleigh (proportional) damping C = alpha M + beta K: modal ratio
  zeta_k = alpha / (2 omega_k) + beta omega_k / 2 (Clough & Penzien, *Dynamics of Structures*,
  sec. 12-5);
- modal damping C = M Phi diag(2 zeta_k omega_k) Phi^T M with Phi^T M Phi = I (Clough & Penzien,
  sec. 12-6): exactly zeta_k in mode k;
- Kelvin-Voigt viscoelastic material sigma = E (eps + tau eps_dot): every stiffness term gets the
  rate term, C = tau K, zeta_k = tau omega_k / 2 (Christensen, *Theory of Viscoelasticity*; S4
  passive damping with viscoelastic layers).

Units: M [kg] (or kg m^2), K [N/m], C [N s/m], omega [rad/s], tau [s], alpha [1/s], beta [s].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import NonPhysicalError, ShapeError, check_nonnegative, check_positive

_EIG_TOL = 1e-12  # relative: eigenvalues below -tol * max|eig| make K indefinite


def _square(name: str, A: ArrayLike, n: int | None = None) -> NDArray[np.float64]:
    a = np.asarray(A, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or (n is not None and a.shape[0] != n):
        want = "(n, n)" if n is None else f"({n}, {n})"
        raise ShapeError(f"{name}: expected a square matrix of shape {want}, got {a.shape}",
                         name=name, expected=want, got=a.shape)
    if not np.all(np.isfinite(a)):
        raise NonPhysicalError(f"{name}: expected finite entries, got non-finite values",
                               name=name, expected="finite", got="non-finite")
    return a


def _modes(M: NDArray[np.float64], K: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Undamped omega (n,) ascending and mass-normalised Phi (n, n), Phi^T M Phi = I."""
    for name, A in (("M", M), ("K", K)):
        if not np.allclose(A, A.T, rtol=0.0, atol=1e-12 * max(np.abs(A).max(), 1e-300)):
            raise NonPhysicalError(f"{name}: expected a symmetric matrix, got max |A - A^T| = "
                                   f"{np.abs(A - A.T).max():.3e}", name=name,
                                   expected="symmetric", got="asymmetric")
    try:
        lam, phi = sla.eigh(K, M)
    except np.linalg.LinAlgError as exc:
        raise NonPhysicalError(f"M: expected a symmetric positive definite mass matrix ({exc})",
                               name="M", expected="SPD", got="not SPD") from exc
    scale = max(float(np.abs(lam).max()), np.finfo(float).tiny)
    if lam[0] < -_EIG_TOL * scale:
        raise NonPhysicalError(f"K: expected positive semi-definite stiffness, got eigenvalue "
                               f"{lam[0]:.3e}", name="K", expected=">= 0", got=float(lam[0]))
    return np.sqrt(np.clip(lam, 0.0, None)), phi


def rayleigh(M: ArrayLike, K: ArrayLike, alpha: float, beta: float) -> NDArray[np.float64]:
    """Rayleigh damping C = alpha M + beta K, shape (n, n); alpha [1/s], beta [s] >= 0."""
    Mm = _square("M", M)
    Km = _square("K", K, Mm.shape[0])
    a = check_nonnegative("alpha", alpha)
    b = check_nonnegative("beta", beta)
    return a * Mm + b * Km


def rayleigh_from_ratios(omega1: float, omega2: float, zeta1: float,
                         zeta2: float) -> tuple[float, float]:
    """(alpha, beta) such that zeta_i = alpha / (2 omega_i) + beta omega_i / 2 at two
    frequencies omega1 != omega2 [rad/s]:

        alpha = 2 omega1 omega2 (zeta1 omega2 - zeta2 omega1) / (omega2^2 - omega1^2),
        beta = 2 (zeta2 omega2 - zeta1 omega1) / (omega2^2 - omega1^2).

    Raises NonPhysicalError when the ratios need a negative alpha or beta.
    """
    w1, w2 = check_positive("omega1", omega1), check_positive("omega2", omega2)
    z1, z2 = check_nonnegative("zeta1", zeta1), check_nonnegative("zeta2", zeta2)
    if abs(w2 - w1) <= 1e-12 * max(w1, w2):
        raise NonPhysicalError(f"rayleigh_from_ratios: expected two distinct frequencies, got "
                               f"{w1} and {w2}", name="omega2", expected=f"!= {w1}", got=w2)
    den = w2**2 - w1**2
    alpha = 2.0 * w1 * w2 * (z1 * w2 - z2 * w1) / den
    beta = 2.0 * (z2 * w2 - z1 * w1) / den
    for name, v in (("alpha", alpha), ("beta", beta)):
        if v < 0.0:
            raise NonPhysicalError(f"rayleigh_from_ratios: zeta = ({z1}, {z2}) at omega = "
                                   f"({w1}, {w2}) needs {name} = {v:.3e} < 0; expected >= 0",
                                   name=name, expected=">= 0", got=v)
    return float(alpha), float(beta)


def modal_damping(M: ArrayLike, K: ArrayLike, zeta: float | ArrayLike) -> NDArray[np.float64]:
    """Modal damping C = M Phi diag(2 zeta omega) Phi^T M, shape (n, n).

    ``zeta`` is a scalar or (n,) per mode in ascending undamped frequency; rigid modes
    (omega = 0) receive no damping.
    """
    Mm = _square("M", M)
    Km = _square("K", K, Mm.shape[0])
    n = Mm.shape[0]
    z = np.asarray(zeta, dtype=float)
    if z.ndim == 0:
        z = np.full(n, float(z))
    if z.shape != (n,):
        raise ShapeError(f"zeta: expected a scalar or shape ({n},), got {z.shape}", name="zeta",
                         expected=(n,), got=z.shape)
    if not np.all(np.isfinite(z) & (z >= 0.0)):
        raise NonPhysicalError(f"zeta: expected finite ratios >= 0, got {z.tolist()}",
                               name="zeta", expected=">= 0", got=z.tolist())
    omega, phi = _modes(Mm, Km)
    mphi = Mm @ phi
    return (mphi * (2.0 * z * omega)) @ mphi.T


def kelvin_voigt(K: ArrayLike, retardation_time: float) -> NDArray[np.float64]:
    """Kelvin-Voigt material damping C = tau K (sigma = E (eps + tau eps_dot)); tau [s] >= 0.

    Parameters
    ----------
    K : array_like, shape (n, n)
        Stiffness matrix (FEM or modal).
    retardation_time : float
        tau [s] (>= 0).

    Returns
    -------
    ndarray, shape (n, n)
        The damping matrix C = tau K.
    """
    Km = _square("K", K)
    return check_nonnegative("retardation_time", retardation_time) * Km


def equivalent_damping_ratios(M: ArrayLike, K: ArrayLike, C: ArrayLike) -> NDArray[np.float64]:
    """Equivalent modal damping ratios (n,) from the damped eigenvalues s of

        d/dt [q; q_d] = [[0, I], [-M^-1 K, -M^-1 C]] [q; q_d].

    Each under-damped mode is a conjugate pair with zeta = -Re(s) / |s| (its frequency |s|); an
    over-damped mode is a pair of real roots s1, s2 (matched by parallel displacement parts of
    their eigenvectors) with omega = sqrt(s1 s2), zeta = -(s1 + s2) / (2 omega) >= 1 (both
    reduce to -Re(s)/|s| at critical damping). Ratios are sorted by that frequency, which is the
    undamped omega_k for proportional damping. K must be positive definite (no rigid modes).
    """
    Mm = _square("M", M)
    n = Mm.shape[0]
    Km = _square("K", K, n)
    Cm = _square("C", C, n)
    omega, _ = _modes(Mm, Km)
    if omega[0] <= 0.0:
        raise NonPhysicalError("equivalent_damping_ratios: expected positive definite K (no "
                               "rigid modes), got a zero frequency", name="K", expected="> 0",
                               got=0.0)
    minv = sla.cho_solve(sla.cho_factor(Mm), np.hstack([Km, Cm]))
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -minv[:, :n]
    A[n:, n:] = -minv[:, n:]
    s, vec = np.linalg.eig(A)
    mod = np.abs(s)
    is_real = np.abs(s.imag) <= 1e-9 * mod
    freq: list[float] = []
    zeta: list[float] = []
    upper = np.flatnonzero(~is_real & (s.imag > 0))
    freq.extend(mod[upper])
    zeta.extend(-s.real[upper] / mod[upper])
    real = list(np.flatnonzero(is_real))
    u = vec[:n, :]
    u = u / np.linalg.norm(u, axis=0, keepdims=True)
    while len(real) >= 2:
        i = real.pop(0)
        align = [abs(np.vdot(u[:, i], u[:, k])) for k in real]
        k = real.pop(int(np.argmax(align)))
        s1, s2 = s.real[i], s.real[k]
        w = np.sqrt(s1 * s2)
        freq.append(w)
        zeta.append(-(s1 + s2) / (2.0 * w))
    if len(freq) != n or real:
        raise NonPhysicalError(f"equivalent_damping_ratios: expected {n} modes from the 2n "
                               f"eigenvalues, got {len(freq)} (unpaired real roots)",
                               name="C", expected=n, got=len(freq))
    order = np.argsort(freq)
    return np.asarray(zeta, dtype=float)[order]


DAMPING_KINDS = ("none", "rayleigh", "modal", "kelvin-voigt")


@dataclass(frozen=True)
class DampingModel:
    """Immutable description of a damping law a body can hold.

    kind: one of :data:`DAMPING_KINDS`; parameters by kind:
    ``"none"`` (), ``"rayleigh"`` (alpha [1/s], beta [s]), ``"modal"`` (zeta,) or one zeta per
    mode, ``"kelvin-voigt"`` (tau [s],). Use the constructors :meth:`rayleigh` etc.
    """

    kind: str = "none"
    parameters: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in DAMPING_KINDS:
            raise NonPhysicalError(f"damping kind: expected one of {', '.join(DAMPING_KINDS)}; "
                                   f"got {self.kind!r}", name="kind", expected=DAMPING_KINDS,
                                   got=self.kind)
        params = tuple(float(p) for p in self.parameters)
        object.__setattr__(self, "parameters", params)
        want: dict[str, Any] = {"none": 0, "rayleigh": 2, "kelvin-voigt": 1}
        count = want.get(self.kind)
        if (count is not None and len(params) != count) or (self.kind == "modal" and not params):
            raise ShapeError(f"damping {self.kind}: expected {count or '>= 1'} parameters, got "
                             f"{len(params)}", name="parameters", expected=count or ">= 1",
                             got=len(params))
        for p in params:
            check_nonnegative(f"damping {self.kind} parameter", p)

    @classmethod
    def none(cls) -> DampingModel:
        """No damping (C = 0)."""
        return cls("none", ())

    @classmethod
    def rayleigh(cls, alpha: float, beta: float) -> DampingModel:
        """C = alpha M + beta K."""
        return cls("rayleigh", (alpha, beta))

    @classmethod
    def modal(cls, zeta: float | ArrayLike) -> DampingModel:
        """C = M Phi diag(2 zeta omega) Phi^T M; zeta scalar or per mode."""
        return cls("modal", tuple(np.atleast_1d(np.asarray(zeta, dtype=float)).tolist()))

    @classmethod
    def kelvin_voigt(cls, retardation_time: float) -> DampingModel:
        """C = tau K."""
        return cls("kelvin-voigt", (retardation_time,))

    def matrix(self, M: ArrayLike, K: ArrayLike) -> NDArray[np.float64]:
        """The damping matrix C (n, n) for mass M and stiffness K (n, n)."""
        Mm = _square("M", M)
        Km = _square("K", K, Mm.shape[0])
        if self.kind == "none":
            return np.zeros_like(Mm)
        if self.kind == "rayleigh":
            return rayleigh(Mm, Km, *self.parameters)
        if self.kind == "kelvin-voigt":
            return kelvin_voigt(Km, self.parameters[0])
        zeta = self.parameters[0] if len(self.parameters) == 1 else np.array(self.parameters)
        return modal_damping(Mm, Km, zeta)

    def ratios(self, omega: ArrayLike) -> NDArray[np.float64]:
        """Closed-form modal ratios at undamped frequencies ``omega`` [rad/s] (shape kept)."""
        w = np.asarray(omega, dtype=float)
        if self.kind == "none":
            return np.zeros_like(w)
        if self.kind == "rayleigh":
            a, b = self.parameters
            return a / (2.0 * w) + b * w / 2.0
        if self.kind == "kelvin-voigt":
            return self.parameters[0] * w / 2.0
        z = np.array(self.parameters)
        if z.size == 1:
            return np.full_like(w, z[0])
        if w.shape != z.shape:
            raise ShapeError(f"omega: expected shape {z.shape} for per-mode zeta, got {w.shape}",
                             name="omega", expected=z.shape, got=w.shape)
        return z.copy()
