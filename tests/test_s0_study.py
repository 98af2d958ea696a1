"""S0 study: CTC exactness on the slow model, VFC damping from the closed loop, the
fused CTC torque path, and ``flexdyn run s0`` writing the four cases."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexdyn.studies.s0.runner as s0r  # registers kind "s0-study"
from flexdyn.assembly import object_space as osm
from flexdyn.assembly.planar import _PROJECT_TOL
from flexdyn.scenario.loader import load_scenario
from flexdyn.sim.integrators import IntegratorSettings, heun_step
from flexdyn.studies.s0.laws import (
    CooperativeComposite,
    ModalVelocityFeedback,
    ObjectComputedTorque,
    ObjectMeasurement,
    S0Reference,
    chord_jacobian,
)
from flexdyn.studies.s0.model import s0_model
from tolerances import (
    DAMPING_RATIO,
    ETD_S0_POSE,
    KERNEL_EQUIV_REL,
    OBJECT_SPACE_KKT,
    POINT_JACOBIAN_FD,
    S0_CHORD_EXACT,
    S0_CTC_CLOSED_FORM,
    S0_CTC_HEUN_LINEAR,
    S0_ETD_ENERGY_REL,
    S0_GROWTH_FLOOR,
    S0_KV_GROWTH_RATIO,
    S0_SAMPLED_MU,
    S0_SLOPE_ENCODER,
)

KP, KV = 900.0, 60.0
X0 = np.array([0.0, 0.0, 0.1])


def _error_closed_form(t: np.ndarray) -> np.ndarray:
    """e(t) of e'' + 60 e' + 900 e = 0 (critically damped, wn = 30) from e(0) = X_d(0) - X0,
    e'(0) = X_d'(0) (rest start)."""
    ref = S0Reference()
    Xr, Xdr, _ = ref(0.0)
    e0, ed0 = Xr - X0, Xdr
    wn = math.sqrt(KP)
    assert KV == pytest.approx(2 * wn)
    return (e0[None] + (ed0 + wn * e0)[None] * t[:, None]) * np.exp(-wn * t)[:, None]


@pytest.fixture(scope="module")
def model() -> osm.ObjectSpaceModel:
    return s0_model()


def test_slow_ctc_follows_closed_form_adaptive(model: osm.ObjectSpaceModel) -> None:
    ctc = ObjectComputedTorque(model, Kp=KP, Kv=KV)
    res = s0r.simulate_slow(model, ctc, X0, IntegratorSettings("adaptive", 1e-2, 1.0, 1e-2,
                                                               rtol=1e-10, atol=1e-12), False)
    e = res["X_ref"] - res["X"]
    err = np.max(np.abs(e - _error_closed_form(res.t)))
    assert err < S0_CTC_CLOSED_FORM, err
    assert res.metrics["settle_time_s"] < 0.5


def test_slow_ctc_heun_equals_heun_on_linear_loop(model: osm.ObjectSpaceModel) -> None:
    ref = S0Reference()
    ctc = ObjectComputedTorque(model, ref, Kp=KP, Kv=KV)
    T, h = 2.0, 1e-3
    res = s0r.simulate_slow(model, ctc, X0, IntegratorSettings("heun", h, T, h), False)

    def lin(t: float, x: np.ndarray) -> np.ndarray:
        Xr, Xdr, Xddr = ref(t)
        return np.concatenate([x[3:], Xddr + KV * (Xdr - x[3:]) + KP * (Xr - x[:3])])

    x = np.concatenate([X0, np.zeros(3)])
    ref_traj = [x]
    for k in range(int(round(T / h))):
        x = heun_step(lin, k * h, x, h, lambda a, b: a + b)
        ref_traj.append(x)
    ref_traj = np.asarray(ref_traj)
    err = np.max(np.abs(res["X"] - ref_traj[:, :3]))
    assert err < S0_CTC_HEUN_LINEAR, err
    # the law was evaluated at every stage: 2 per step
    assert res.metrics["settle_time_s"] < 0.5


def test_fused_ctc_torques_equal_distribute(model: osm.ObjectSpaceModel,
                                            rng: np.random.Generator) -> None:
    ctc = ObjectComputedTorque(model, Kp=KP, Kv=KV)
    d = model.create_data()
    for _ in range(5):
        X = np.array([0.05, 0.1, 0.05]) + 0.03 * rng.standard_normal(3)
        Xd = 0.3 * rng.standard_normal(3)
        q = osm.joint_configuration(model, d, X)
        qd = osm.joint_velocity(model, d, q, X, Xd)
        t = float(rng.uniform(0, 5))
        U = ctc(t, ObjectMeasurement(X, Xd, q))
        tau_ref = osm.distribute(model, d, q, qd, U)
        tau = ctc.joint_torques(t, q, qd)
        scale = max(1.0, float(np.max(np.abs(tau_ref))))
        assert np.max(np.abs(tau - tau_ref)) < OBJECT_SPACE_KKT * scale


def test_vfc_damping_single_reachable_mode_closed_form(rng: np.random.Generator) -> None:
    """Two modes, only the first reachable: the loop is s^2 + (k lam / m) b1^2 w1 s + w1^2, so
    zeta_1 = k lam b1^2 / (2 m) and mode 2 keeps zero damping."""
    m, w = 0.68, np.array([1634.0, 4508.0])
    b = np.array([0.6851, 0.0])
    for lam in (0.5, 1.0, 2.0):
        vfc = ModalVelocityFeedback(np.eye(2), np.diag(w ** 2), b, m, lam=lam)
        cl = vfc.closed_loop()
        assert cl.reachable.tolist() == [True, False]
        assert abs(cl.zeta[0] - lam * b[0] ** 2 / (2 * m)) < DAMPING_RATIO
        assert abs(cl.decay_rate[1]) < DAMPING_RATIO * w[1]
        assert cl.ideal_zeta == pytest.approx(lam / 2)


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("s0")
    code = ("import sys, flexdyn.studies.s0.runner; from flexdyn.cli import main; "
            f"sys.exit(main(['run', 's0', '--out', {str(out)!r}, '--no-progress']))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=out, capture_output=True,
                          text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return out


def test_cli_writes_four_cases(cli_run: Path) -> None:
    doc = json.loads((cli_run / "metrics.json").read_text())
    assert set(doc["cases"]) == set(s0r.CASES)
    for name in ("fig9_x0_tracking.png", "fig12_tracking_errors.png", "fig14_vibration.png",
                 "joint_torques.png", "boundary_forces.png", "reduced_vs_coupled.png",
                 "coupled_vibration.png"):
        assert (cli_run / name).is_file(), name
    slow = doc["cases"]["slow_ctc"]
    assert slow["settle_time_s"] < 0.5
    fast = doc["cases"]["fast_vfc"]
    assert fast["vibration_suppressed_time_s"] is not None
    assert fast["vibration_suppressed_time_s"] < 0.8
    assert fast["mode1_reachable"] and not fast["mode2_reachable"]


def test_coupled_cases_settle_and_suppress(cli_run: Path) -> None:
    """Every CTC case settles within 0.5 s, coupled_composite suppresses the
    vibration within 0.8 s, and the fast law buys a faster suppression than coupled_ctc."""
    doc = json.loads((cli_run / "metrics.json").read_text())["cases"]
    for c in ("coupled_ctc", "coupled_composite"):
        assert doc[c].get("diverged_at_s") is None
        assert doc[c]["settle_time_s"] < 0.5
        assert doc[c]["energy_balance_rel"] < S0_ETD_ENERGY_REL
    sup = doc["coupled_composite"]["vibration_suppressed_time_s"]
    assert sup is not None and sup < 0.8
    assert sup < doc["coupled_ctc"]["vibration_suppressed_time_s"]


def test_coupled_integrator_against_fine_rk4() -> None:
    """The study's coupled integrator (etd2 at the 1 ms control period, s0.toml) against RK4
    at 62.5 us on coupled_composite, 0.3 s from the static hold (the transient where the beam
    is excited most): the chord pose to ETD_S0_POSE, and the beam's elastic coordinates and
    rates closer to the reference than RK4 at 0.125 ms (the previous study integrator, at the
    stability limit of the 2.9 kHz mode) gets."""
    from flexdyn.assembly.planar import AssemblySystem
    from flexdyn.sim.integrators import integrate

    sc = load_scenario("s0")
    st = sc.data["s0_study"]
    assert st["coupled_integrator"] == "etd2" and st["coupled_dt"] == 1e-3
    parts = s0r.build_s0(sc)
    asm = parts["asm"]
    n = asm.nv
    law = CooperativeComposite(parts["ctc"], parts["coupled_fast"], distribution=st["distribution"])
    x0 = np.concatenate([parts["hold"].q, np.zeros(n), [0.0, 0.0]])

    def run(settings: IntegratorSettings) -> np.ndarray:
        torque = s0r.CoupledTorque(asm, "beam", law, 1e-3, 2, True)
        return integrate(AssemblySystem(asm, torque=torque), x0, settings).arrays()[1]

    x = run(s0r.coupled_settings(st, 0.3))
    ref = run(IntegratorSettings("rk4", 6.25e-5, 0.3, 1e-3))
    rk4 = run(IntegratorSettings("rk4", 1.25e-4, 0.3, 1e-3))
    bs = asm.slices["beam"]
    pose = slice(bs.start, bs.start + 3)
    elastic = np.r_[bs.start + 3:bs.stop, n + bs.start + 3:n + bs.stop]
    assert np.abs(x[:, pose] - ref[:, pose]).max() <= ETD_S0_POSE
    err = np.abs(x[:, elastic] - ref[:, elastic]).max(axis=0)
    err_rk4 = np.abs(rk4[:, elastic] - ref[:, elastic]).max(axis=0)
    assert err.max() < err_rk4.max()
    assert np.abs(ref[:, elastic]).max() > 1e2 * err.max()  # the beam did move


def test_compiled_closed_loop_equals_python_loop() -> None:
    """s0_runner.integrate_compiled (the tick and the etd2 steps in one kernel call per
    re-linearisation interval) against integrate() with the Python tick (CoupledTorque.latch)
    and the fused per-step kernel: the same operations, so the same trajectory to round-off,
    the same ticks and counters; both paths are what the study and the bench run."""
    from flexdyn.assembly.planar import AssemblySystem
    from flexdyn.sim.integrators import integrate

    parts = s0r.build_s0(load_scenario("s0"))
    asm = parts["asm"]
    law = CooperativeComposite(parts["ctc"], parts["coupled_fast"], distribution="chord")
    x0 = np.concatenate([parts["hold"].q, np.zeros(asm.nv), [0.0, 0.0]])
    settings = IntegratorSettings("etd2", 1e-3, 0.25, 1e-3, linearize_every=100)
    out = []
    for run in (s0r.integrate_compiled, integrate):
        torque = s0r.CoupledTorque(asm, "beam", law, 1e-3, 2, True)
        tr = run(AssemblySystem(asm, torque=torque), x0, settings)
        out.append((tr.arrays(), torque.ticks, tr.stats))
    ((tc, xc, cc), kc, sc), ((tp, xp, cp), kp, sp) = out
    assert sc.pop("compiled_loop") == 1 and "compiled_loop" not in sp  # the kernel ran
    assert np.array_equal(tc, tp) and kc == kp == 250 and sc == sp
    assert np.abs(xc - xp).max() <= KERNEL_EQUIV_REL * np.abs(xp).max()
    for key, val in cp.items():
        if key.startswith("residual"):  # round-off values: both below the projection's tol
            assert cc[key].max() < _PROJECT_TOL and val.max() < _PROJECT_TOL
        else:
            assert np.abs(cc[key] - val).max() <= KERNEL_EQUIV_REL * np.abs(val).max()


def test_control_samples_do_not_drift() -> None:
    """CoupledTorque samples at k * period from an integer counter: over 100 s at 1 kHz with the
    integrator's step times t_k = k h, every step start gets its sample (a running sum of
    periods drifted past a 1e-9 tolerance after ~8000 samples)."""
    parts = s0r.build_s0(load_scenario("s0"))
    law = CooperativeComposite(parts["ctc"], parts["coupled_fast"], distribution="chord")
    torque = s0r.CoupledTorque(parts["asm"], "beam", law, 1e-3, 2, True)
    law_slow = law.slow
    law.slow = lambda t, m: np.zeros(6)  # the arithmetic only
    q = np.zeros(parts["asm"].nv)
    try:
        for k in range(100_000):
            torque.latch(0.0 + k * 1e-3, q, q)
    finally:
        law.slow = law_slow
    assert torque.ticks == 100_000 and torque.k_next == 100_000


def test_compiled_closed_loop_singular_start_and_shared_assembly() -> None:
    """A singular arm at t = 0 raises SingularConfigurationError (nothing computed yet, as
    integrate does); two systems stepping one assembly alternately each reproduce their solo
    run (the fused kernels overwrite the shared work arrays: the next step must
    re-evaluate)."""
    from flexdyn.assembly.planar import AssemblySystem
    from flexdyn.errors import SingularConfigurationError
    from flexdyn.sim.exponential import ExponentialStepper

    parts = s0r.build_s0(load_scenario("s0"))
    asm = parts["asm"]
    n = asm.nv
    law = CooperativeComposite(parts["ctc"], parts["coupled_fast"], distribution="chord")
    x0 = np.concatenate([parts["hold"].q, np.zeros(n), [0.0, 0.0]])
    xs = x0.copy()
    xs[1] = xs[4] = 0.0  # straight elbows: det J = 0
    settings = IntegratorSettings("etd2", 1e-3, 0.05, 1e-3)
    torque = s0r.CoupledTorque(asm, "beam", law, 1e-3, 2, True)
    with pytest.raises(SingularConfigurationError, match="det"):
        s0r.integrate_compiled(AssemblySystem(asm, torque=torque), xs, settings)

    def make(x: np.ndarray) -> tuple:
        system = AssemblySystem(asm, torque=s0r.CoupledTorque(asm, "beam", law, 1e-3, 2, True))
        return system, ExponentialStepper(system, 100), x.copy()

    x0b = x0.copy()
    x0b[n + 9] = 1e-2  # a different start: the first fixed-interface mode's rate
    solo = []
    for start in (x0, x0b):
        system, stepper, x = make(start)
        for k in range(5):
            system.begin_step(k * 1e-3, x)
            x = system.project((k + 1) * 1e-3, stepper(system.rhs, k * 1e-3, x, 1e-3))
        solo.append(x)
    pair = [make(x0), make(x0b)]
    for k in range(5):
        for i, (system, stepper, x) in enumerate(pair):
            system.begin_step(k * 1e-3, x)
            x = system.project((k + 1) * 1e-3, stepper(system.rhs, k * 1e-3, x, 1e-3))
            pair[i] = (system, stepper, x)
    for (_, stepper, x), ref in zip(pair, solo, strict=True):
        assert stepper.n_fused == 5
        assert np.abs(x - ref).max() <= KERNEL_EQUIV_REL * np.abs(ref).max()


def test_compiled_closed_loop_divergence_keeps_the_partial_run() -> None:
    """A state beyond max_state stops the compiled loop with SimulationDivergedError carrying
    every step done before (max_state = 3 is passed by the joint rates of the start transient,
    up to 10 rad/s, within a few steps)."""
    from flexdyn.assembly.planar import AssemblySystem
    from flexdyn.errors import SimulationDivergedError

    parts = s0r.build_s0(load_scenario("s0"))
    asm = parts["asm"]
    law = CooperativeComposite(parts["ctc"], parts["coupled_fast"], distribution="chord")
    x0 = np.concatenate([parts["hold"].q, np.zeros(asm.nv), [0.0, 0.0]])
    torque = s0r.CoupledTorque(asm, "beam", law, 1e-3, 2, True)
    settings = IntegratorSettings("etd2", 1e-3, 1.0, 1e-3, max_state=3.0)
    with pytest.raises(SimulationDivergedError, match="divergence limit") as info:
        s0r.integrate_compiled(AssemblySystem(asm, torque=torque), x0, settings)
    t, x, chans = info.value.trajectory.arrays()
    assert 1 < len(t) < 1000 and np.abs(x).max() <= 3.0
    assert np.allclose(np.diff(t), 1e-3) and chans["q"].shape == (len(t), asm.nv)


# --------------------------------------------------------------------------------------------
# the coupled model's closed loop (why the coupled laws are what they are)
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def parts_free() -> dict:
    """The study's assembly without gravity (the static hold is then an equilibrium of the CTC
    with a constant reference), undamped beam unless a test asks otherwise."""
    sc = load_scenario("s0")
    sc.data["world"]["gravity"] = [0.0, 0.0, 0.0]
    sc.data["beams"][0]["retardation_time"] = 0.0
    return s0r.build_s0(sc)


def _regulation_ctc(parts: dict, kv: float) -> ObjectComputedTorque:
    return ObjectComputedTorque(parts["model"], S0Reference(amplitude=0.0, offset_y=0.0,
                                                            theta=0.1), Kp=KP, Kv=kv)


def test_chord_distribution_is_exact_on_rigid_chain(model: osm.ObjectSpaceModel,
                                                    rng: np.random.Generator) -> None:
    """tau = J_X^T U gives U_cr = R^T J^-T tau = U (the slow model's input) at any pose."""
    data = model.create_data()
    for _ in range(5):
        X = X0 + rng.uniform(-0.05, 0.05, 3)
        q = osm.joint_configuration(model, data, X)
        osm.evaluate_state(model, data, q, None, None, np.zeros(6), chord=True)
        assert np.allclose(data.X, X, atol=1e-12)
        U = rng.standard_normal(3) * (100.0, 100.0, 10.0)
        U_cr = osm.generalized_force(model, data, q, data.JX.T @ U)
        assert np.max(np.abs(U_cr - U)) < S0_CHORD_EXACT * np.max(np.abs(U))


def test_chord_jacobian_matches_finite_differences(model: osm.ObjectSpaceModel,
                                                   rng: np.random.Generator) -> None:
    data = model.create_data()
    q = osm.joint_configuration(model, data, X0) + 0.02 * rng.standard_normal(6)
    osm.evaluate_state(model, data, q, None, None, np.zeros(6), chord=True)
    JX = data.JX.copy()
    X, _, _ = chord_jacobian(model, data, q)
    assert np.allclose(X, data.X, atol=1e-14)
    h = 1e-6
    fd = np.empty((3, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = h
        fd[:, i] = (chord_jacobian(model, data, q + e)[0] - chord_jacobian(model, data, q - e)[0])
    assert np.max(np.abs(fd / (2 * h) - JX)) < POINT_JACOBIAN_FD


def test_weighted_ctc_pumps_elastic_modes_chord_ctc_damps_them(parts_free: dict) -> None:
    """Continuous CTC on the undamped coupled chain: with S0's weighted distribution the
    elastic modes grow at rates proportional to Kv; with tau = J_X^T U_s every one decays."""
    growth = {}
    for kv in (20.0, 60.0):
        for dist in ("weighted", "chord"):
            law = CooperativeComposite(_regulation_ctc(parts_free, kv), None, distribution=dist)
            eig = s0r.coupled_closed_loop(parts_free["asm"], parts_free["beam"],
                                          parts_free["hold"].q, law)
            f, _, g = s0r.elastic_modes(eig)
            assert f.size >= 4
            growth[dist, kv] = g
    assert np.all(growth["chord", 20.0] < 0) and np.all(growth["chord", 60.0] < 0)
    unstable = growth["weighted", 20.0] > 0
    assert unstable.sum() >= 2
    ratio = growth["weighted", 60.0][unstable] / growth["weighted", 20.0][unstable]
    assert np.all(np.abs(ratio - 3.0) < S0_KV_GROWTH_RATIO * 3.0)


class _NegatedUniform(ModalVelocityFeedback):
    """S0's F_ff channel with the opposite sign of the modal-rate gain."""

    def channel(self, eta_dot: np.ndarray) -> float:
        return -super().channel(eta_dot)


def test_s0_uniform_channel_destabilises_coupled_model(parts_free: dict) -> None:
    """S0's fast law through F_ff (equal transverse end forces) on the coupled chain, on top of
    the stable chord CTC (undamped beam): unstable for either sign of the gain (not collocated
    through the arms);
    the boundary law at the scenario's gain damps every elastic mode more than the CTC alone."""
    ctc = _regulation_ctc(parts_free, KV)
    vfc = parts_free["vfc"]
    neg = _NegatedUniform(parts_free["fast"].M_mm, parts_free["fast"].K_mm,
                          vfc.b_modal @ np.linalg.inv(vfc.Phi), vfc.mass, lam=vfc.lam, k=vfc.k)
    growth = []
    for fast in (vfc, neg):
        eig = s0r.coupled_closed_loop(parts_free["asm"], parts_free["beam"],
                                      parts_free["hold"].q, CooperativeComposite(ctc, fast))
        growth.append(np.max(eig.real))
    assert growth[0] > 1e3  # S0's sign: measured 1.8e3 1/s (a 340 Hz pair)
    assert growth[1] > S0_GROWTH_FLOOR  # opposite sign: measured 0.43 1/s (54 Hz)
    z = {}
    for fast in (None, parts_free["coupled_fast"]):
        eig = s0r.coupled_closed_loop(parts_free["asm"], parts_free["beam"],
                                      parts_free["hold"].q, CooperativeComposite(ctc, fast))
        f, z[fast is None], _ = s0r.elastic_modes(eig)
    assert np.all(z[False] > z[True])


def test_sampled_ctc_needs_the_beams_material_damping(parts_free: dict) -> None:
    """CTC held over 1 ms: the undamped beam's 594 Hz mode (beyond the 500 Hz Nyquist frequency)
    is destabilised; the scenario's Kelvin-Voigt damping (1 % at 260 Hz) restores stability."""
    law = CooperativeComposite(_regulation_ctc(parts_free, KV), None)
    mu = s0r.coupled_closed_loop(parts_free["asm"], parts_free["beam"], parts_free["hold"].q,
                                 law, rate_hz=1000.0)
    assert np.max(np.abs(mu)) > 1.01
    sc = load_scenario("s0")
    tau = sc.data["beams"][0]["retardation_time"]
    assert tau > 0
    sc.data["world"]["gravity"] = [0.0, 0.0, 0.0]
    damped = s0r.build_s0(sc)
    law = CooperativeComposite(_regulation_ctc(damped, KV), None)
    mu = s0r.coupled_closed_loop(damped["asm"], damped["beam"], damped["hold"].q, law,
                                 rate_hz=1000.0)
    assert np.max(np.abs(mu)) < 1.0 + S0_SAMPLED_MU


def test_shipped_scenario_resolves() -> None:
    sc = load_scenario("s0")
    assert sc.data["scenario"]["kind"] == "s0-study"
    assert sc.data["s0_study"]["Kp"] == [900.0, 900.0, 900.0]


def test_composite_call_reuses_slow_evaluation(rng: np.random.Generator) -> None:
    """CooperativeComposite.__call__ (fast part from the slow part's Jacobians) == slow + fast."""
    parts = s0r.build_s0(load_scenario("s0"))
    law = CooperativeComposite(parts["ctc"], parts["coupled_fast"])
    from flexdyn.studies.s0.laws import CompositeMeasurement

    for _ in range(3):
        q = parts["hold"].q[:6] + 0.01 * rng.standard_normal(6)
        m = CompositeMeasurement(q, rng.standard_normal(6), 0.1, np.zeros(2))
        both = law.slow(0.3, m) + law.fast(0.3, m)
        assert np.max(np.abs(law(0.3, m) - both)) < S0_CHORD_EXACT * np.max(np.abs(both))


def test_compiled_chord_law_equals_numpy_path(rng: np.random.Generator) -> None:
    """The compiled tick (chord_ctc in flexdyn/studies/s0/kernels.py) vs the numpy
    reference path, slow part alone and slow + boundary fast law, at random joint states."""
    parts = s0r.build_s0(load_scenario("s0"))
    from flexdyn.studies.s0.laws import CompositeMeasurement

    for fast in (None, parts["coupled_fast"]):
        fused = CooperativeComposite(parts["ctc"], fast)
        ref = CooperativeComposite(parts["ctc"], fast, compiled=False)
        for k in range(4):
            q = parts["hold"].q[:6] + 0.02 * rng.standard_normal(6)
            m = CompositeMeasurement(q, rng.standard_normal(6), 0.1, np.zeros(2))
            for a, b in ((fused(0.2 * k, m), ref(0.2 * k, m)),
                         (fused.slow(0.2 * k, m), ref.slow(0.2 * k, m))):
                assert np.max(np.abs(a - b)) < S0_CHORD_EXACT * np.max(np.abs(b))


def test_boundary_law_from_slopes_equals_encoders(rng: np.random.Generator) -> None:
    """On the weld constraints the end-slope rates of the held beam equal w_i - theta' from the
    encoders: the two realisations of the boundary law agree at consistent states."""
    from flexdyn.assembly.planar import project

    parts = s0r.build_s0(load_scenario("s0"))
    asm, fast = parts["asm"], parts["coupled_fast"]
    bs = asm.slices[parts["beam"]]
    for _ in range(3):
        q, v = project(asm, parts["hold"].q.copy(), rng.standard_normal(asm.nv))
        a = fast.torques(q[:6], v[:6])
        b = fast.torques_from_slopes(v[bs.start + 3:bs.start + 5])
        assert np.max(np.abs(a - b)) < S0_SLOPE_ENCODER * np.max(np.abs(a))


def test_bad_law_parameters_are_named(model: osm.ObjectSpaceModel) -> None:
    from flexdyn.errors import NonPhysicalError
    from flexdyn.studies.s0.laws import BoundaryRateFeedback

    ctc = ObjectComputedTorque(model)
    with pytest.raises(NonPhysicalError, match="distribution"):
        CooperativeComposite(ctc, None, distribution="moments")
    for c in (0.0, -1.0, float("nan")):
        with pytest.raises(NonPhysicalError, match="c"):
            BoundaryRateFeedback(model, c)
