"""The sampled-data actuator (zero-order hold from an integer sample counter, computation
delay): exact sample instants over 1e6 ticks, no skipped sample, a delay d that shifts the
command by exactly d, and a closed loop whose discrete recurrence is solved independently."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.control.sampled import SampleClock, ZeroOrderHold
from flexdyn.errors import NonPhysicalError
from flexdyn.sim.integrators import IntegratorSettings, integrate


def test_million_ticks_at_exact_instants() -> None:
    """1e6 samples at T = 1 ms, latched at the step starts t = n h of an integrator with
    h = T / 2 (t computed from the step counter, as :func:`integrate` does, so t and k T differ
    in their last bits): the law is handed t_k = k T exactly and none is skipped."""
    T, n = 1e-3, 1_000_000
    h = T / 2
    seen = np.empty(n)
    count = [0]

    def law(tk: float) -> float:
        seen[count[0]] = tk
        count[0] += 1
        return tk

    zoh = ZeroOrderHold(law, T)
    latch = zoh.latch
    for step in range(2 * n):
        latch(step * h)
    assert count[0] == n and zoh.ticks == n and zoh.clock.skipped == 0
    assert np.array_equal(seen, np.arange(n) * T)


def test_delay_shifts_the_command_by_exactly_d() -> None:
    """Latching every h = T/4 with d = 3 h: the delayed command at t equals the undelayed one
    at t - d, and the initial command holds before the first release."""
    T, h = 4e-3, 1e-3
    law = lambda tk, y: np.array([y, tk])  # noqa: E731 - a sampled identity with its instant
    plain, late = ZeroOrderHold(law, T), ZeroOrderHold(law, T, delay=3 * h)
    steps = 400
    out_plain, out_late = [], []
    for n in range(steps):
        t = n * h
        y = np.sin(7.0 * t)
        plain.latch(t, y)
        late.latch(t, y)
        out_plain.append(plain(t).copy())
        out_late.append(late(t).copy())
    out_plain, out_late = np.array(out_plain), np.array(out_late)
    assert np.array_equal(out_late[3:], out_plain[:-3])
    assert np.array_equal(out_late[:3], np.zeros((3, 2)))


def test_closed_loop_with_delay_matches_its_recurrence() -> None:
    """x' = u, u = -K x(t_k) held from t_k + d: with the step equal to T the integrator is exact
    (u constant over each step) and x follows x_{n+1} = x_n - h K x_{n-D}, D = d / h."""
    T, K, D = 1e-2, 20.0, 2

    class Plant:
        units = {"x": "m"}

        def __init__(self) -> None:
            self.u = ZeroOrderHold(lambda tk, x: -K * x, T, delay=D * T, initial=np.zeros(1))

        def begin_step(self, t: float, x: np.ndarray) -> None:
            self.u.latch(t, x.copy())

        def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
            return self.u(t)

        def outputs(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]:
            return {"x": x.copy()}

    traj = integrate(Plant(), np.array([1.0]), IntegratorSettings(method="rk4", dt=T,
                                                                  duration=1.0))
    _, _, ch = traj.arrays()
    n = len(ch["x"])
    x = np.zeros(n)
    x[0] = 1.0
    for k in range(n - 1):
        u = -K * x[k - D] if k >= D else 0.0
        x[k + 1] = x[k] + T * u
    assert np.allclose(ch["x"][:, 0], x, rtol=0.0, atol=1e-12)


def test_clock_counts_skipped_samples_and_rejects_bad_input() -> None:
    clk = SampleClock(1e-3)
    assert clk.due(0.0) and clk.take(0.0) == 0.0
    assert not clk.due(0.5e-3)
    assert clk.take(3.2e-3) == pytest.approx(3e-3, abs=0.0) and clk.skipped == 2
    with pytest.raises(NonPhysicalError, match="period"):
        SampleClock(0.0)
    with pytest.raises(NonPhysicalError, match="delay"):
        ZeroOrderHold(lambda t: 0.0, 1e-3, delay=-1e-3)
    with pytest.raises(NonPhysicalError, match="latch"):
        ZeroOrderHold(lambda t: 0.0, 1e-3)(0.0)


def test_stage_laws_and_sampled_laws_in_one_schedule() -> None:
    """An assembly scenario's torque schedule (:class:`flexdyn.runners.assembly.TorqueSchedule`)
    mixes a law evaluated at every integrator stage (no ``rate_hz``, as S0's fast law) with a
    law sampled through :class:`ZeroOrderHold`: under RK4 at h = T / 4 the stage law sees the
    four stage times of every step (t, t + h/2 twice, t + h), the sampled one exactly
    t_k = k T once each, and the torque is their sum."""
    from flexdyn.runners.assembly import TorqueSchedule

    T, h, duration = 4e-3, 1e-3, 0.2
    stage_t: list[float] = []
    sample_t: list[float] = []

    def stage_law(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        stage_t.append(t)
        return -2.0 * v

    def sampled_law(tk: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        sample_t.append(tk)
        return -50.0 * q

    one = slice(0, 1)
    sched = TorqueSchedule(None, [(one, one, stage_law), (one, one, sampled_law)],
                           [None, 1.0 / T], 1)

    class Plant:
        units = {"q": "m"}

        def begin_step(self, t: float, x: np.ndarray) -> None:
            sched.latch(t, x[:1], x[1:])

        def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
            return np.concatenate([x[1:], sched(t, x[:1], x[1:])])

        def outputs(self, t: float, x: np.ndarray) -> dict[str, np.ndarray]:
            return {"q": x[:1].copy()}

    integrate(Plant(), np.array([0.1, 0.0]), IntegratorSettings(method="rk4", dt=h,
                                                                duration=duration))
    n_steps = round(duration / h)
    n_samples = round(duration / T)
    assert np.array_equal(sample_t, np.arange(n_samples) * T)
    starts = np.arange(n_steps) * h
    expected = np.stack([starts, starts + h / 2, starts + h / 2, starts + h], axis=1).ravel()
    assert len(stage_t) == 4 * n_steps
    assert np.allclose(stage_t, expected, rtol=0.0, atol=1e-15)
    assert sched.held[0] is None and sched.held[1] is not None
