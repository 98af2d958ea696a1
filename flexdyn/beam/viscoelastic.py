"""Linear viscoelastic material models for damping layers: complex modulus, Kelvin-Voigt and the
standard linear solid (Zener).

Every model gives the complex modulus at a circular frequency omega [rad/s],

    E*(omega) = E'(omega) (1 + i eta(omega)),

E' the storage modulus [Pa] and eta the loss factor (the same form serves a Young's modulus of
a free layer or the shear modulus of a constrained core). Harmonic convention: strain
eps(t) = Re(eps_hat e^{i omega t}), stress sigma_hat = E*(omega) eps_hat.

- :class:`ComplexModulus`: E' and eta given (constant, or tabulated against frequency). A
  constant loss factor at all frequencies is not the transform of any causal relaxation
  function, so it has no time-domain form (:class:`~flexdyn.errors.NonCausalModelError`).
- :class:`KelvinVoigt`: sigma = E (eps + tau eps_dot), E* = E (1 + i omega tau).
- :class:`Zener`: a spring E_0 in parallel with a Maxwell arm (spring E_1 = E_inf - E_0 in
  series with a dashpot of viscosity E_1 tau). With the dashpot strain eps_d as internal
  variable,

      eps_d' = (eps - eps_d) / tau,   sigma = E_0 eps + E_1 (eps - eps_d),

  E*(omega) = E_0 + E_1 i omega tau / (1 + i omega tau). Stored energy density
  E_0 eps^2 / 2 + E_1 (eps - eps_d)^2 / 2, dissipation rate E_1 tau eps_d'^2 >= 0. The loss
  factor peaks at omega tau = sqrt(E_0 / E_inf) with eta_max = (E_inf - E_0) / (2 sqrt(E_0
  E_inf)).

Sources: Christensen, *Theory of Viscoelasticity*, 2nd ed., 1982, ch. 1 (relaxation
functions, complex modulus, the standard linear solid); Nashif, Jones & Henderson, *Vibration
Damping*, 1985, ch. 2-3 (complex modulus, loss factor of damping materials); Lesieutre &
Bianchini, "Time domain modeling of linear viscoelasticity using anelastic displacement
fields", J. Vib. Acoust. 117, 1995 (internal variables for structures). SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexdyn.errors import (
    NonCausalModelError,
    NonPhysicalError,
    ShapeError,
    check_nonnegative,
    check_positive,
)

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def _omega(omega: ArrayLike) -> FloatArray:
    w = np.asarray(omega, dtype=float)
    if not np.all(np.isfinite(w)) or np.any(w < 0.0):
        raise NonPhysicalError(f"omega: expected finite frequencies >= 0 [rad/s], got "
                               f"{np.atleast_1d(w).tolist()[:5]}", name="omega",
                               expected=">= 0", got=np.atleast_1d(w).tolist()[:5])
    return w


@dataclass(frozen=True)
class TimeDomainForm:
    """Internal-variable form of a causal model: sigma = elastic eps + arm (eps - eps_d)
    + viscosity eps_dot, eps_d' = (eps - eps_d) / relaxation_time.

    ``kind`` "zener" (arm > 0, viscosity 0) or "kelvin-voigt" (arm 0, viscosity > 0); moduli
    [Pa], viscosity [Pa s], relaxation_time [s] (None for Kelvin-Voigt).
    """

    kind: str
    elastic: float
    arm: float = 0.0
    relaxation_time: float | None = None
    viscosity: float = 0.0


class ComplexModulus:
    """Complex modulus E* = E' (1 + i eta), optionally tabulated against frequency.

    Parameters
    ----------
    storage: E' [Pa] > 0, a scalar or (m,) values at ``frequencies_hz``.
    loss_factor: eta >= 0, a scalar or (m,) values at ``frequencies_hz``.
    frequencies_hz: None (constant E', eta) or (m,) strictly increasing positive frequencies
        [Hz]; between them log E' and eta are interpolated linearly in log f, outside they are
        held at the end values (the usual reading of a manufacturer's nomogram at one
        temperature; Nashif, Jones & Henderson 1985, ch. 3).
    """

    def __init__(self, storage: float | ArrayLike, loss_factor: float | ArrayLike,
                 frequencies_hz: ArrayLike | None = None) -> None:
        E = np.atleast_1d(np.asarray(storage, dtype=float))
        eta = np.atleast_1d(np.asarray(loss_factor, dtype=float))
        for v in E:
            check_positive("storage", v)
        for v in eta:
            check_nonnegative("loss_factor", v)
        if frequencies_hz is None:
            if E.size != 1 or eta.size != 1:
                raise ShapeError("storage, loss_factor: expected scalars without "
                                 f"frequencies_hz, got sizes {E.size}, {eta.size}",
                                 name="storage", expected="scalars", got=(E.size, eta.size))
            self.frequencies_hz: FloatArray | None = None
        else:
            f = np.asarray(frequencies_hz, dtype=float)
            if f.ndim != 1 or f.size < 2 or E.shape != f.shape or eta.shape != f.shape:
                raise ShapeError(f"frequencies_hz, storage, loss_factor: expected equal 1-D "
                                 f"tables of >= 2 entries, got shapes {f.shape}, {E.shape}, "
                                 f"{eta.shape}", name="frequencies_hz",
                                 expected="(m,) x 3, m >= 2", got=(f.shape, E.shape, eta.shape))
            if not (np.all(f > 0.0) and np.all(np.diff(f) > 0.0) and np.all(np.isfinite(f))):
                raise NonPhysicalError("frequencies_hz: expected strictly increasing positive "
                                       f"values, got {f.tolist()}", name="frequencies_hz",
                                       expected="0 < f_1 < f_2 < ...", got=f.tolist())
            self.frequencies_hz = f
        self.storage = E
        self.loss = eta

    def modulus(self, omega: ArrayLike) -> ComplexArray:
        """E*(omega) [Pa], complex, the shape of ``omega`` [rad/s]."""
        w = _omega(omega)
        if self.frequencies_hz is None:
            return np.full(w.shape, self.storage[0] * (1.0 + 1j * self.loss[0]))
        lf = np.log(np.maximum(w, 1e-300) / (2.0 * math.pi))
        lt = np.log(self.frequencies_hz)
        E = np.exp(np.interp(lf, lt, np.log(self.storage)))
        eta = np.interp(lf, lt, self.loss)
        return E * (1.0 + 1j * eta)

    def time_domain(self) -> TimeDomainForm:
        """Always raises :class:`NonCausalModelError`: a constant (or tabulated) loss factor
        has no causal internal-variable form; fit a :class:`Zener` (:meth:`Zener.fit`) or a
        :class:`KelvinVoigt` model instead."""
        raise NonCausalModelError(
            "ComplexModulus: a loss factor given at frequencies has no causal time-domain form; "
            "expected a Zener or Kelvin-Voigt model (Zener.fit(storage, loss_factor, omega))",
            model="ComplexModulus", expected="Zener | KelvinVoigt")

    def __repr__(self) -> str:
        if self.frequencies_hz is None:
            return f"ComplexModulus(storage={self.storage[0]!r}, loss_factor={self.loss[0]!r})"
        return f"ComplexModulus(table of {self.frequencies_hz.size} frequencies)"


@dataclass(frozen=True)
class KelvinVoigt:
    """Kelvin-Voigt solid sigma = E (eps + tau eps_dot): E* = E (1 + i omega tau).

    ``modulus_pa`` E [Pa] > 0, ``retardation_time`` tau [s] >= 0; loss factor omega tau
    (Christensen 1982, sec. 1.5).
    """

    modulus_pa: float
    retardation_time: float

    def __post_init__(self) -> None:
        check_positive("modulus_pa", self.modulus_pa)
        check_nonnegative("retardation_time", self.retardation_time)

    def modulus(self, omega: ArrayLike) -> ComplexArray:
        """E*(omega) [Pa], the shape of ``omega`` [rad/s]."""
        w = _omega(omega)
        return self.modulus_pa * (1.0 + 1j * w * self.retardation_time)

    def time_domain(self) -> TimeDomainForm:
        return TimeDomainForm("kelvin-voigt", elastic=self.modulus_pa,
                              viscosity=self.modulus_pa * self.retardation_time)


@dataclass(frozen=True)
class Zener:
    """Standard linear solid: E*(omega) = E_0 + (E_inf - E_0) i omega tau / (1 + i omega tau).

    Parameters: ``relaxed`` E_0 [Pa] > 0 (omega -> 0), ``unrelaxed`` E_inf [Pa] > E_0
    (omega -> inf), ``relaxation_time`` tau [s] > 0 of the Maxwell arm (Christensen 1982,
    sec. 1.5; Zener, *Elasticity and Anelasticity of Metals*, 1948). See the module docstring
    for the internal variable.
    """

    relaxed: float
    unrelaxed: float
    relaxation_time: float

    def __post_init__(self) -> None:
        check_positive("relaxed", self.relaxed)
        check_positive("unrelaxed", self.unrelaxed)
        check_positive("relaxation_time", self.relaxation_time)
        if not self.unrelaxed > self.relaxed:
            raise NonPhysicalError(f"unrelaxed: expected E_inf > E_0 = {self.relaxed}, got "
                                   f"{self.unrelaxed}", name="unrelaxed",
                                   expected=f"> {self.relaxed}", got=self.unrelaxed)

    @property
    def arm(self) -> float:
        """E_1 = E_inf - E_0 [Pa], the Maxwell arm's spring."""
        return self.unrelaxed - self.relaxed

    @property
    def peak_omega(self) -> float:
        """Frequency of the loss-factor peak, sqrt(E_0 / E_inf) / tau [rad/s]."""
        return math.sqrt(self.relaxed / self.unrelaxed) / self.relaxation_time

    @property
    def peak_loss_factor(self) -> float:
        """eta_max = (E_inf - E_0) / (2 sqrt(E_0 E_inf))."""
        return self.arm / (2.0 * math.sqrt(self.relaxed * self.unrelaxed))

    def modulus(self, omega: ArrayLike) -> ComplexArray:
        """E*(omega) [Pa], the shape of ``omega`` [rad/s]."""
        w = _omega(omega)
        iwt = 1j * w * self.relaxation_time
        return self.relaxed + self.arm * iwt / (1.0 + iwt)

    def internal_rate(self, strain: ArrayLike, internal: ArrayLike) -> FloatArray:
        """d eps_d / dt = (eps - eps_d) / tau [1/s]."""
        return (np.asarray(strain, float) - np.asarray(internal, float)) / self.relaxation_time

    def stress(self, strain: ArrayLike, internal: ArrayLike) -> FloatArray:
        """sigma = E_inf eps - E_1 eps_d [Pa]."""
        return self.unrelaxed * np.asarray(strain, float) - self.arm * np.asarray(internal, float)

    def time_domain(self) -> TimeDomainForm:
        return TimeDomainForm("zener", elastic=self.relaxed, arm=self.arm,
                              relaxation_time=self.relaxation_time)

    @classmethod
    def fit(cls, storage: float, loss_factor: float, omega: float) -> Zener:
        """The Zener solid whose complex modulus equals E' (1 + i eta) at ``omega`` [rad/s],
        with its loss-factor peak there (the two data fix two of the three constants; the
        peak condition fixes the third).

        With r = E_inf / E_0: the peak value (r - 1) / (2 sqrt r) = eta gives
        sqrt r = eta + sqrt(1 + eta^2); at the peak omega tau = r^-1/2 and
        E' = 2 r E_0 / (r + 1), so E_0 = E' (r + 1) / (2 r), tau = 1 / (omega sqrt r).
        """
        Ep = check_positive("storage", storage)
        eta = check_positive("loss_factor", loss_factor)
        w = check_positive("omega", omega)
        sr = eta + math.sqrt(1.0 + eta * eta)
        r = sr * sr
        E0 = Ep * (r + 1.0) / (2.0 * r)
        return cls(relaxed=E0, unrelaxed=r * E0, relaxation_time=1.0 / (w * sr))


ViscoelasticModel = ComplexModulus | KelvinVoigt | Zener
