"""Viscoelastic material models: complex modulus, Kelvin-Voigt, Zener (flexdyn.beam.viscoelastic).

The Zener's internal-variable law is integrated in time under a harmonic strain and its steady
state compared with the closed-form complex modulus; the fit, the limits
and the bad values are checked against their definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.beam.viscoelastic import ComplexModulus, KelvinVoigt, Zener
from flexdyn.errors import NonCausalModelError, NonPhysicalError, ShapeError
from flexdyn.sim.integrators import IntegratorSettings, integrate
from tolerances import ZENER_FIT_ROUNDOFF, ZENER_HARMONIC_REL


class _StrainDriven:
    """Zener internal variable eps_d under eps(t) = eps0 sin(omega t); state (eps_d,)."""

    units = {"stress": "Pa", "strain": "1"}

    def __init__(self, model: Zener, omega: float, eps0: float) -> None:
        self.model, self.omega, self.eps0 = model, omega, eps0

    def strain(self, t: float) -> float:
        return self.eps0 * math.sin(self.omega * t)

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        return np.atleast_1d(self.model.internal_rate(self.strain(t), x[0]))

    def outputs(self, t: float, x: np.ndarray) -> dict[str, float]:
        e = self.strain(t)
        return {"stress": float(self.model.stress(e, x[0])), "strain": e}


@pytest.mark.parametrize("ratio", [0.2, 1.0, 5.0])
def test_zener_harmonic_steady_state_reproduces_complex_modulus(ratio: float) -> None:
    model = Zener.fit(2.0e6, 0.8, 2 * math.pi * 50.0)
    omega = ratio * model.peak_omega
    T = 2 * math.pi / omega
    n_per = 200
    # the transient decays as exp(-t / tau): 40 tau before the 4 recorded periods
    n_skip = math.ceil(40 * model.relaxation_time / T)
    settings = IntegratorSettings(method="rk4", dt=T / n_per, duration=(n_skip + 4) * T)
    traj = integrate(_StrainDriven(model, omega, 1e-4), np.zeros(1), settings)
    t, _, ch = traj.arrays()
    sel = slice(n_skip * n_per, (n_skip + 4) * n_per)  # 4 whole periods, periodic rectangle rule
    w = np.exp(-1j * omega * t[sel])
    E = np.sum(ch["stress"][sel] * w) / np.sum(ch["strain"][sel] * w)
    ref = complex(model.modulus(omega))
    assert abs(E - ref) / abs(ref) < ZENER_HARMONIC_REL


def test_zener_fit_matches_the_modulus_with_its_peak_there() -> None:
    omega = 2 * math.pi * 120.0
    for eta in (0.05, 0.5, 1.5):
        z = Zener.fit(3.0e6, eta, omega)
        E = complex(z.modulus(omega))
        assert abs(E.real / 3.0e6 - 1.0) < ZENER_FIT_ROUNDOFF
        assert abs(E.imag / E.real - eta) < ZENER_FIT_ROUNDOFF
        assert abs(z.peak_omega / omega - 1.0) < ZENER_FIT_ROUNDOFF
        assert abs(z.peak_loss_factor / eta - 1.0) < ZENER_FIT_ROUNDOFF
        # the peak is a maximum of eta(omega)
        w = omega * np.array([0.9, 1.1])
        Ew = z.modulus(w)
        assert np.all(Ew.imag / Ew.real < eta)
        # limits: relaxed at omega -> 0, unrelaxed at omega -> inf
        assert complex(z.modulus(0.0)) == z.relaxed
        assert abs(complex(z.modulus(1e9 * omega)) / z.unrelaxed - 1.0) < 1e-8


def test_kelvin_voigt_and_complex_modulus_definitions() -> None:
    kv = KelvinVoigt(1.0e6, 2e-3)
    w = np.array([0.0, 10.0, 1000.0])
    assert np.array_equal(kv.modulus(w), 1.0e6 * (1.0 + 1j * w * 2e-3))
    form = kv.time_domain()
    assert form.kind == "kelvin-voigt" and form.viscosity == 1.0e6 * 2e-3
    cm = ComplexModulus(1.0e6, 0.3)
    assert complex(cm.modulus(123.0)) == 1.0e6 * (1 + 0.3j)
    # tabulated: the table values at the table frequencies, held beyond the ends
    tab = ComplexModulus([1e6, 4e6, 9e6], [0.5, 1.0, 0.7], frequencies_hz=[10.0, 100.0, 1000.0])
    got = tab.modulus(2 * math.pi * np.array([10.0, 100.0, 1000.0, 1e5]))
    assert np.allclose(got.real, [1e6, 4e6, 9e6, 9e6], rtol=1e-12)
    assert np.allclose(got.imag / got.real, [0.5, 1.0, 0.7, 0.7], rtol=1e-12)
    # log-linear in between: geometric mean of the storage at the geometric mean frequency
    mid = complex(tab.modulus(2 * math.pi * math.sqrt(10.0 * 100.0)))
    assert abs(mid.real / 2e6 - 1.0) < 1e-12 and abs(mid.imag / mid.real - 0.75) < 1e-12


def test_constant_loss_modulus_has_no_time_domain_form() -> None:
    with pytest.raises(NonCausalModelError) as err:
        ComplexModulus(1e6, 0.3).time_domain()
    assert isinstance(err.value, TypeError) and "Zener" in str(err.value)


@pytest.mark.parametrize("make", [
    lambda: ComplexModulus(1e6, -0.1),          # loss factor < 0
    lambda: ComplexModulus(0.0, 0.1),           # zero modulus
    lambda: ComplexModulus([1e6, 2e6], [0.1, 0.2], frequencies_hz=[100.0, 10.0]),
    lambda: KelvinVoigt(0.0, 1e-3),
    lambda: KelvinVoigt(1e6, -1e-3),
    lambda: Zener(1e6, 1e6, 1e-3),              # unrelaxed must exceed relaxed
    lambda: Zener(1e6, 2e6, 0.0),
    lambda: Zener.fit(1e6, 0.0, 100.0),         # a Zener has a positive loss
])
def test_bad_values_raise_named_errors(make) -> None:  # noqa: ANN001 - a factory
    with pytest.raises(NonPhysicalError):
        make()


def test_table_shapes_are_checked() -> None:
    with pytest.raises(ShapeError):
        ComplexModulus([1e6, 2e6], 0.1)
    with pytest.raises(NonPhysicalError):
        ComplexModulus(1e6, 0.1).modulus(-1.0)
