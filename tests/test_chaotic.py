"""S1's chaotic reference generator (control/chaotic.py) and the Benettin/QR Lyapunov spectrum
(control/lyapunov.py): "(0.105, 0, -0.545) within 0.02 each"."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.control.chaotic import JerkReference, jerk_jacobian, jerk_rhs
from flexdyn.control.lyapunov import lorenz_jacobian, lorenz_rhs, lyapunov_spectrum
from flexdyn.errors import NonPhysicalError, ShapeError
from tolerances import (
    JERK_DENSE_FD,
    JERK_HERMITE,
    JERK_RK4_SHADOW,
    LYAPUNOV_JERK,
    LYAPUNOV_LINEAR,
    LYAPUNOV_LORENZ,
    LYAPUNOV_RUNNING_SPREAD,
    LYAPUNOV_SUM,
)


@pytest.fixture(scope="module")
def ref() -> JerkReference:
    return JerkReference(t_end=20.0)


def test_reference_matches_independent_rk4(ref):
    """Dense DOP853 output vs a hand-written fixed-step RK4 (h = 1 ms) over S1's 20 s."""
    h, n = 1e-3, 20000
    y = np.zeros(3)
    ys = np.empty((n + 1, 3))
    ys[0] = y
    for i in range(n):
        k1 = jerk_rhs(y)
        k2 = jerk_rhs(y + 0.5 * h * k1)
        k3 = jerk_rhs(y + 0.5 * h * k2)
        k4 = jerk_rhs(y + h * k3)
        y = y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        ys[i + 1] = y
    E = ref.evaluate(np.arange(n + 1) * h)
    assert np.max(np.abs(E[:3].T - ys)) < JERK_RK4_SHADOW
    # the signal is genuinely non-trivial over the window (bounded, O(1) excursions)
    assert 1.0 < np.max(np.abs(ys[:, 0])) < 5.0


def test_rate_acceleration_jerk_are_derivatives(ref):
    t = np.linspace(0.5, 19.5, 97)
    h = 1e-4
    Ep, Em, E = ref.evaluate(t + h), ref.evaluate(t - h), ref.evaluate(t)
    fd = (Ep - Em) / (2.0 * h)
    for row in range(3):  # d y1 = y2, d y2 = y3, d y3 = jerk
        assert np.max(np.abs(fd[row] - E[row + 1])) < JERK_DENSE_FD
    # the fast per-call path (cubic Hermite on the 1 ms table) vs the dense output itself
    ts = np.linspace(0.0, 20.0, 1999)
    fast = np.array([ref(x) for x in ts]).T
    assert np.max(np.abs(fast - ref.evaluate(ts)[:3])) < JERK_HERMITE
    assert ref.jerk(7.3) == pytest.approx(ref.evaluate([7.3])[3, 0], abs=JERK_HERMITE)
    assert ref(0.0) == (0.0, 0.0, 0.0)
    # without the table (grid too fine to store) the dense output answers directly
    plain = JerkReference(t_end=1.0, grid_dt=1e-7)
    assert plain(0.37) == pytest.approx(tuple(ref.evaluate([0.37])[:3, 0]), abs=1e-10)


def test_joints_broadcast_and_errors(ref):
    x, xd, xdd = ref.joints(3.0)
    assert x.shape == (2,) and np.all(x == ref(3.0)[0]) and np.all(xdd == ref(3.0)[2])
    with pytest.raises(NonPhysicalError, match="expected t in"):
        ref(20.5)
    with pytest.raises(NonPhysicalError, match="expected t in"):
        ref.evaluate([-1.0, 1.0])
    with pytest.raises(ShapeError, match=r"expected y0 of shape \(3,\)"):
        JerkReference(y0=(0.0, 0.0))
    with pytest.raises(NonPhysicalError, match="t_end > t0"):
        JerkReference(t_end=0.0)


def test_jerk_jacobian_matches_finite_differences(rng):
    y = rng.standard_normal(3)
    h = 1e-6
    J = np.column_stack([(jerk_rhs(y + h * e) - jerk_rhs(y - h * e)) / (2 * h) for e in np.eye(3)])
    assert np.max(np.abs(J - jerk_jacobian(y))) < 1e-8
    assert np.trace(jerk_jacobian(y)) == pytest.approx(-0.44, abs=1e-15)


def test_lyapunov_linear_system_recovers_eigenvalues(rng):
    """x' = A x with A = V diag(lam) V^-1 (non-normal): exponents = lam; the finite-time bias is
    O(log cond(V) / T) (T = 1000)."""
    lam = np.array([0.3, -0.1, -1.2])
    V = np.eye(3) + 0.5 * rng.standard_normal((3, 3))
    A = V @ np.diag(lam) @ np.linalg.inv(V)
    for method in ("rk4", "dop853"):
        res = lyapunov_spectrum(lambda x: A @ x, lambda x: A, np.ones(3), 0.0, 1000.0, 0.05,
                                method=method)
        assert np.max(np.abs(res.exponents - lam)) < LYAPUNOV_LINEAR
        assert res.sum == pytest.approx(float(lam.sum()), abs=LYAPUNOV_SUM)
    two = lyapunov_spectrum(lambda x: A @ x, lambda x: A, np.ones(3), 0.0, 1000.0, 0.05,
                            n_exponents=2)
    assert two.exponents.shape == (2,)
    assert np.max(np.abs(two.exponents - lam[:2])) < LYAPUNOV_LINEAR


def test_lyapunov_lorenz_independent_check():
    """Lorenz (10, 28, 8/3): (0.906, 0, -14.57) (Wolf et al. 1985; Sprott 2003), sum = -41/3."""
    res = lyapunov_spectrum(lorenz_rhs, lorenz_jacobian, np.ones(3), 10.0, 510.0, 0.01)
    assert np.max(np.abs(res.exponents - np.array([0.906, 0.0, -14.57]))) < LYAPUNOV_LORENZ
    assert res.sum == pytest.approx(-(10.0 + 1.0 + 8.0 / 3.0), abs=LYAPUNOV_SUM)


def test_lyapunov_jerk_spectrum_acceptance():
    """RK4 at dt = 0.02 on the augmented system, QR every 0.2 time units,
    transient 100 discarded, averaged over 4000 time units."""
    res = lyapunov_spectrum(jerk_rhs, jerk_jacobian, np.zeros(3), 100.0, 4100.0, 0.02,
                            renorm_every=10, record_every=10)
    target = np.array([0.105, 0.0, -0.545])
    assert np.max(np.abs(res.exponents - target)) < LYAPUNOV_JERK
    assert res.exponents[0] > 0.05  # chaotic: one clearly positive exponent
    # identity: constant divergence -a -> the sum is exact up to RK4 truncation
    assert res.sum == pytest.approx(-0.44, abs=LYAPUNOV_SUM)
    # converged: the running estimates over the second half stay near the final values
    half = res.times >= 0.5 * res.times[-1]
    assert np.max(np.abs(res.running[half] - res.exponents)) < LYAPUNOV_RUNNING_SPREAD
    # Kaplan-Yorke dimension 2 + 0.105/0.545 ~ 2.19 (a strange attractor, 2 < D < 3)
    assert 2.1 < res.kaplan_yorke_dimension() < 2.3


def test_lyapunov_errors():
    f, j = jerk_rhs, jerk_jacobian
    with pytest.raises(NonPhysicalError, match="t_total > t_transient"):
        lyapunov_spectrum(f, j, np.zeros(3), 10.0, 5.0, 0.01)
    with pytest.raises(NonPhysicalError, match="n_exponents"):
        lyapunov_spectrum(f, j, np.zeros(3), 0.0, 1.0, 0.01, n_exponents=4)
    with pytest.raises(NonPhysicalError, match="method"):
        lyapunov_spectrum(f, j, np.zeros(3), 0.0, 1.0, 0.01, method="euler")
    with pytest.raises(ShapeError, match="expected f"):
        lyapunov_spectrum(lambda x: x[:2], j, np.zeros(3), 0.0, 1.0, 0.01)
    with pytest.raises(NonPhysicalError, match="dt"):
        lyapunov_spectrum(f, j, np.zeros(3), 0.0, 1.0, 0.0)
