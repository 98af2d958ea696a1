"""S1 study: the runner's adapters, metrics and a shortened CLI run.

The full 20 s study (``flexdyn run s1``, ~80 s: it re-runs every case on the assembly model,
~1x real time) is too long for the suite; the CLI test runs a 0.3 s copy of the shipped
scenario."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import tomli_w
from scipy.optimize import brentq

import flexdyn.studies.s1.runner as s1r  # noqa: F401  (registers kind "s1-study")
from flexdyn.control.chaotic import JerkReference
from flexdyn.flexarm import nu_accelerations
from flexdyn.scenario.loader import load_scenario
from flexdyn.scenario.schema import Validator
from helpers import REPO
from tolerances import (
    FAST_LQR_SCHEDULE_RATIO,
    FAST_LQR_SCHEDULE_REL,
    KERNEL_EQUIV_REL,
    S1_ADAPTER_IDENTITY,
    S1_IDEAL_SETTLE_ABS,
    S1_MODE_MAC_MIN,
    S1_MODE_MAC_OTHER_MAX,
)

METRICS = ("settle_time_s", "settle_time_ideal_s", "energy_balance_rel", "rmse_theta1_rad",
           "rmse_theta2_rad", "max_tip_deflection_link1_m", "max_tip_deflection_link2_m",
           "max_torque_slow_nm", "max_torque_fast_nm", "wall_time_s", "realtime_factor")


def _cfg(**kw):
    cfg = Validator("test").table({}, s1r.S1, "")
    cfg.update(kw)
    return cfg


def test_settle_time_of_a_known_decay():
    t = np.linspace(0.0, 2.0, 2001)
    e = np.exp(-3.0 * t)
    # exp(-3 t) = 0.02 at t = ln(50) / 3; linear interpolation between 1 ms samples
    assert s1r.settle_time(t, e, 0.02) == pytest.approx(math.log(50.0) / 3.0, abs=1e-6)
    e2 = e.copy()
    e2[-1] = 1.0  # leaves the band at the end: never settles
    assert s1r.settle_time(t, e2, 0.02) is None


@pytest.mark.parametrize("case", ["link_nominal", "joint_heavy"])
def test_ideal_settle_time_matches_closed_form(case):
    """Filter neglected, the slow law is computed torque: e'' + (k1 + k2) e' + k1 k2 e = 0 from
    rest, e(0) = theta0 (reference at 0 with zero rate at t = 0), for either reading."""
    cfg = _cfg()
    arm = s1r.build_arm(cfg, case)
    ad = s1r.FlexibleLinkModel(arm) if case.startswith("link") else s1r.FlexibleJointModel(arm)
    ref = JerkReference(t_end=3.0)
    ts, _ = s1r.ideal_settle_time(ad, ref, cfg, 3.0)
    a, b = 10.0, 7.0  # k1, k2

    def g(t):  # |e(t)| / |e(0)| - 2 %, valid while the reference is small against e
        return (a * math.exp(-b * t) - b * math.exp(-a * t)) / (a - b) - 0.02

    # the reference moves (y1 ~ -t^3/6 at first): its share at t ~ 0.7 s is ~1e-5 rad of a
    # closed loop that tracks it exactly, so the error is the homogeneous solution
    assert ts == pytest.approx(brentq(g, 0.3, 1.5), abs=S1_IDEAL_SETTLE_ABS)


def test_flexible_joint_adapter_is_a_change_of_variables():
    """S1-form accelerations of FlexibleJointModel (motor angles, joint deflections) equal the arm's
    own (link angle, motor angle) accelerations mapped through P."""
    arm = s1r.build_arm(_cfg(), "joint_nominal")
    ad = s1r.FlexibleJointModel(arm)
    rng = np.random.default_rng(7)
    for _ in range(3):
        qm, dl = rng.normal(size=2), 0.1 * rng.normal(size=2)
        qmd, dld = rng.normal(size=2), rng.normal(size=2)
        tau = rng.normal(size=2)
        B, H = ad.B(qm, dl), ad.H(qm, qmd, dl, dld)
        rhs = np.concatenate((tau - ad.Dr @ qmd, -ad.K @ dl - ad.D @ dld)) - H
        acc_s1 = np.linalg.solve(B, rhs)
        q, v = arm.configure(ad.P @ np.r_[qm, dl], ad.P @ np.r_[qmd, dld])
        acc_arm = nu_accelerations(arm, q, v, tau)
        assert np.max(np.abs(ad.P @ acc_s1 - acc_arm)) <= S1_ADAPTER_IDENTITY * max(
            1.0, np.max(np.abs(acc_arm)))


def test_payload_replaced():
    cfg = _cfg()
    assert s1r.build_arm(cfg, "link_heavy").skeleton.links[-1].tip.m == 0.3
    assert s1r.build_arm(cfg, "joint_nominal").skeleton.links[-1].tip.m == 0.145


def test_cli_short_run(tmp_path: Path):
    """A 0.3 s copy of the shipped scenario through ``flexdyn run``: every case and metric
    name, JSON written, plots written, no divergence, the link cases report deflections and
    the joint cases none."""
    data = tomllib.loads((REPO / "flexdyn" / "scenarios" / "s1.toml").read_text())
    assert data["simulation"]["duration"] == 20.0  # the shipped study keeps 20 s
    data["simulation"]["duration"] = 0.3
    src = tmp_path / "s1_short.toml"
    src.write_text(tomli_w.dumps(data))
    out = tmp_path / "out"
    code = ("import sys, flexdyn.studies.s1.runner; from flexdyn.cli import main; "
            f"sys.exit(main(['run', {str(src)!r}, '--out', {str(out)!r}]))")
    proc = subprocess.run([sys.executable, "-P", "-c", code], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert set(doc["cases"]) == set(s1r.CASES)
    for case, m in doc["cases"].items():
        for key in METRICS:
            assert key in m, (case, key)
        assert m["diverged_at_s"] is None, case
        assert m["settle_time_ideal_s"] is None  # 0.3 s: not yet within 2 %
        if case.startswith("link"):
            assert 0.0 < m["max_tip_deflection_link1_m"] < 0.05
        else:
            assert m["max_tip_deflection_link1_m"] is None
    assert (out / "s1_link_nominal.png").is_file() and (out / "s1_errors.png").is_file()


def test_shipped_scenario_resolves():
    sc = load_scenario("s1")
    assert sc.data["scenario"]["kind"] == "s1-study"
    assert sc.data["s1"]["cases"] == list(s1r.CASES)


@pytest.mark.parametrize("case,fast_modes,fast_law", [("link_nominal", "lowest", "backstepping"),
                                                      ("joint_heavy", "all", "backstepping"),
                                                      ("link_heavy", "lowest", "lqr")])
def test_compiled_tick_equals_the_controller_classes(case, fast_modes, fast_law):
    """CompiledCompositeTick vs CompositeActuation.update (control/dynamic_surface.py) in the
    same 0.3 s closed loop on the closed-form plant: the same torques to round-off (1e-9 relative
    for the backstepping laws, KERNEL_EQUIV_REL for the fast LQR: the same equations, measured
    bit-identical)."""
    from flexdyn.flexarm.closed_form import ClosedFormArm
    from flexdyn.sim.integrators import IntegratorSettings

    # the fast LQR on the shipped link reading (EI x5, tau1 = 2 ms, r = 0.03)
    cfg = _shipped()[0] if fast_law == "lqr" else _cfg(fast_modes=fast_modes)
    st = IntegratorSettings(method="rk4", dt=1e-3, duration=0.3, output_dt=1e-3)
    runs = []
    for compiled in (False, True):
        arm = s1r.build_arm(cfg, case)
        cf = ClosedFormArm(arm)
        _, ref, _, act = s1r._closed_loop(cfg, arm, cf, 0.3)
        runs.append(s1r.simulate_closed_form(arm, cf, act, ref, s1r._initial_nu(cfg, arm), st,
                                             compiled=compiled))
    a, b = runs
    assert a.status == b.status == "ok"
    scale = np.max(np.abs(a["tau"]))
    assert scale > 1.0
    tol = KERNEL_EQUIV_REL if fast_law == "lqr" else 1e-9
    assert np.max(np.abs(a["tau"] - b["tau"])) <= tol * scale
    if fast_law == "lqr":
        assert np.max(np.abs(a["tau_fast"])) > 1e-3  # the fast law is exercised
        assert np.max(np.abs(a["tau_fast"] - b["tau_fast"])) <= tol * scale


def test_sampled_loop_eigenvalues_back_the_documented_diagnosis():
    """s1_runner docstring: with the URDF hub on link 2's frame the DSC alone is unstable under
    the 1 kHz hold (joint 2 reacts on link 1's tip slope), with the joint-rate rotor it is
    stable; the joint-reading composite (eps = 0.4) has an unstable slow pair."""
    th = [0.1, 0.1]
    z, s, _ = s1r.closed_loop_eigenvalues(_cfg(hub_rotors="link", fast_modes="none"),
                                          "link_nominal", th)
    assert np.max(np.abs(z)) > 2.0
    assert abs(s[np.argmax(np.abs(z))].imag) == pytest.approx(math.pi / 1e-3, rel=1e-6)
    z, s, _ = s1r.closed_loop_eigenvalues(_cfg(hub_rotors="joint", fast_modes="none"),
                                          "link_nominal", th)
    assert np.max(np.abs(z)) < 1.0
    z, s, _ = s1r.closed_loop_eigenvalues(_cfg(fast_modes="all"), "joint_nominal", th)
    k = np.argmax(s.real)
    assert s[k].real > 0.1 and 5.0 < abs(s[k].imag) < 12.0  # slow-band instability


def _shipped():
    sc = load_scenario("s1")
    from flexdyn.scenario.runner import settings_from

    return dict(sc.data["s1"]), settings_from(sc.data["simulation"])


@pytest.fixture(scope="module")
def link_study():
    """The two link cases of the shipped study on its real run path (run_case: compiled tick,
    closed-form plant, 20 s; the full-model re-run skipped): the composite with the fast LQR,
    plus the runs run_case adds for the record (DSC alone, S1's composite, the free-vibration
    decays). ~7 s per case."""
    cfg, st = _shipped()
    assert cfg["ei_scale"] == 5.0 and st.duration == 20.0 and cfg["fast_law"] == "lqr"
    assert cfg["slow_only_check"]
    cfg["full_model_duration"] = 0.0
    return {case: s1r.run_case(cfg, case, st).metrics for case in ("link_nominal", "link_heavy")}


@pytest.mark.parametrize("case", ["link_nominal", "link_heavy"])
def test_link_composite_meets_the_settling_acceptance(link_study, case):
    """Link reading (ei_scale = 5, s1_runner docstring "Link fast law"):
    S1's DSC + the sampled fast LQR settles within 1.0 s and within 15 % of
    settle_time_ideal_s (measured 0.692 / 0.705 s vs 0.719 s), with a fast torque below 0.5 N m
    (0.16 / 0.40). The DSC alone (slow_only_*) also meets it (0.723 / 0.726 s); S1's composite
    (DSC + backstepping) does not (15.8 / 15.9 s) and its fast torque peaks above 50 N m
    (55.2 / 68.4)."""
    m = link_study[case]
    assert m["law"] == "dsc_lqr_composite" and m["diverged_at_s"] is None
    ts, ideal = m["settle_time_s"], m["settle_time_ideal_s"]
    assert ts is not None and ideal is not None
    assert ts <= 1.0 and ts <= 1.15 * ideal, (ts, ideal)
    assert m["max_torque_fast_nm"] < 0.5
    so = m["slow_only_settle_time_s"]
    assert so is not None and so <= 1.0 and so <= 1.15 * ideal, (so, ideal)
    assert m["s1_composite_diverged_at_s"] is None
    assert m["s1_composite_settle_time_s"] is None or m["s1_composite_settle_time_s"] > 10.0
    assert m["s1_composite_max_torque_fast_nm"] > 50.0


@pytest.mark.parametrize("case", ["link_nominal", "link_heavy"])
def test_link_fast_lqr_damps_the_link_vibration(link_study, case):
    """The fast law actively damps: the free tip vibration (arm held at theta = (0.1, 0.1),
    released from the quasi-static deflection of a 10 rad/s^2 joint-2 acceleration) decays to
    2 % faster than under the DSC alone (measured 0.43 vs 1.76 s nominal, 0.55 vs 0.70 s
    heavy); sampled closed loop at theta = (0.1, 0.1): the second and third elastic modes (the
    locked-joint modes, identified by MAC, S1_MODE_MAC_MIN) decay
    >= 5x and >= 1.5x faster than under the DSC alone (measured 4.20 vs 0.32 1/s and 2.34 vs
    1.06 1/s nominal, 2.82 vs 0.46 and 1.84 vs 1.03 heavy), and the loop is stable (|z| < 1)
    across the reference's theta_2 range (-1.93 .. 1.32 rad over 20 s)."""
    m = link_study[case]
    assert m["tip_decay_time_s"] < 0.9 * m["tip_decay_time_slow_only_s"], m
    cfg, _ = _shipped()

    def mode_decay(c, j):
        # the closed-loop eigenvalue of elastic mode j (0-based) of the arm locked at theta:
        # largest MAC between the mode shape and the eigenvector's elastic coordinates among
        # the eigenvalues with Im s > 0 (a band of frequencies can catch a real eigenvalue
        # whose imaginary part is round-off); sampled poles with |z| < 1e-8 are left out: they
        # decay to round-off within one period (s = log(z) / T, e.g. -3.7e4 + i pi / T), so
        # their eigenvectors are round-off too and can resemble any mode
        z, s, V = s1r.closed_loop_eigenvalues(c, case, theta)
        cand = np.nonzero((s.imag > 0.0) & (np.abs(z) > 1e-8))[0]
        v = V[elastic, :][:, cand]
        psi = shapes[:, j]
        # mass-weighted MAC (the locked-arm modes are B_dd-orthogonal)
        mac = np.abs(psi @ Bd @ v) ** 2 / (
            (psi @ Bd @ psi) * np.real(np.einsum("ik,ij,jk->k", v.conj(), Bd, v)))
        order = np.argsort(mac)[::-1]
        assert mac[order[0]] >= S1_MODE_MAC_MIN, (j, mac[order[:2]])
        assert mac[order[1]] <= S1_MODE_MAC_OTHER_MAX, (j, mac[order[:2]])
        return -s[cand[order[0]]].real

    from flexdyn.flexarm.closed_form import ClosedFormArm

    theta = np.array([0.1, 0.1])
    arm = s1r.build_arm(cfg, case)
    nj, nd = arm.nj, arm.nd
    elastic = slice(nj, nj + nd)
    nu = np.concatenate((theta, np.zeros(nd), theta if arm.nm else np.zeros(0)))
    cf = ClosedFormArm(arm)
    Bd = cf.mass(nu)[elastic, elastic].copy()
    _, shapes = scipy.linalg.eigh(cf.K[elastic, elastic], Bd)
    rates = {name: [mode_decay(c, j) for j in (1, 2)]
             for name, c in (("lqr", cfg), ("dsc", dict(cfg, fast_modes="none")))}
    assert rates["lqr"][0] >= 5.0 * rates["dsc"][0] > 0.0, rates
    assert rates["lqr"][1] >= 1.5 * rates["dsc"][1] > 0.0, rates
    for th2 in (-1.9, -0.9, 0.6, 1.3):
        z, _, _ = s1r.closed_loop_eigenvalues(cfg, case, [0.0, th2])
        assert np.max(np.abs(z)) < 1.0, (th2, np.max(np.abs(z)))


def test_fast_lqr_gain_schedule_converges():
    """The theta_2 gain table of the study's link arm (2-degree grid, linear interpolation) vs
    the exact design at mid-interval points: relative error <= FAST_LQR_SCHEDULE_REL, and
    O(h^2) (the error is ~4x larger on a grid twice as coarse)."""
    from flexdyn.control.dynamic_surface import FastLQR, fast_lqr_gain
    from flexdyn.flexarm.closed_form import ClosedFormArm

    cfg, _ = _shipped()
    arm = s1r.build_arm(cfg, "link_nominal")
    cf = ClosedFormArm(arm)
    ad = s1r.FlexibleLinkModel(arm, cf)
    errs = []
    for n_grid in (cfg["lqr_grid"] // 2, cfg["lqr_grid"]):  # the shipped table is cached
        f = FastLQR(ad, cfg["control_dt"], cfg["lqr_r"], cfg["lqr_q"], n_grid=n_grid)
        h = 2.0 * math.pi / n_grid
        e = 0.0
        for th2 in np.linspace(-2.0, 1.5, 8):
            mid = (math.floor((th2 + math.pi) / h) + 0.5) * h - math.pi
            B0 = cf.terms(np.r_[0.0, mid, np.zeros(arm.nd)], np.zeros(arm.n_nu))[0]
            Ge = fast_lqr_gain(ad, B0, cfg["control_dt"], cfg["lqr_r"], cfg["lqr_q"])
            e = max(e, np.max(np.abs(Ge - f.gain(np.array([0.7, mid])))) / np.max(np.abs(Ge)))
        errs.append(e)
    assert errs[1] <= FAST_LQR_SCHEDULE_REL, errs
    lo, hi = FAST_LQR_SCHEDULE_RATIO
    assert lo < errs[0] / errs[1] < hi, errs


def test_fast_torque_is_ei_invariant():
    """s1_runner docstring: in stretched time the fast subsystem (B22 eps K, B21) and S1's
    fast law do not depend on EI (eps ~ 1/EI, delta_bar ~ 1/EI), so the first fast torque
    (55.2 N m on link_nominal) is the same at EI x1, x5 and x25: no EI reading removes it."""
    from flexdyn.flexarm.closed_form import ClosedFormArm

    taus = []
    for scale in (1.0, 5.0, 25.0):
        cfg = _cfg(ei_scale=scale, fast_modes="lowest", tau1=2e-3)
        arm = s1r.build_arm(cfg, "link_nominal")
        cf = ClosedFormArm(arm)
        _, _, fast, act = s1r._closed_loop(cfg, arm, cf, 1.0)
        nu = s1r._initial_nu(cfg, arm)
        act.update(0.0, act.measure_nu(nu, np.zeros_like(nu)))
        taus.append((act.tau_f.copy(), fast.eps))
    (t1, e1), (t5, e5), (t25, e25) = taus
    assert e5 == pytest.approx(e1 / 5.0, rel=1e-9) and e25 == pytest.approx(e1 / 25.0, rel=1e-9)
    assert np.max(np.abs(t1)) > 50.0
    for t in (t5, t25):
        assert np.max(np.abs(t - t1)) <= 1e-6 * np.max(np.abs(t1))


def test_s1_all_mode_law_is_not_stable_even_continuously():
    """Shipped link reading with S1's backstepping (fast_law = "backstepping"): the law on the
    two lowest modes is stable in the sampled loop (its 20 s run, s1_composite_* of the study
    fixture, does not diverge); S1's B21^+ law on all four modes is unstable with the controller
    sampled at 100 kHz (continuous-time limit: growth rate > 1 1/s)."""
    cfg, _ = _shipped()
    cfg["fast_law"] = "backstepping"
    assert cfg["fast_modes"] == "lowest"
    z, _, _ = s1r.closed_loop_eigenvalues(cfg, "link_nominal", [0.1, 0.1])
    assert np.max(np.abs(z)) < 1.0
    z, s, _ = s1r.closed_loop_eigenvalues(dict(cfg, fast_modes="all", control_dt=1e-5),
                                          "link_nominal", [0.1, 0.1], sim_dt=1e-5)
    assert np.max(s.real) > 1.0


@pytest.mark.parametrize("case", ["joint_nominal", "joint_heavy"])
def test_joint_reading_dsc_meets_the_settling_acceptance(case):
    """Shipped joint reading (joint_law = "dsc4", FlexJointDSC): the LINK angle of the 20 s
    closed loop on the closed-form plant settles within 1.0 s and within 15 % of
    settle_time_ideal_s (measured 0.7637 / 0.7642 s vs 0.7188 s), the joint deflection stays
    below 0.1 rad (measured 27.5 / 53.2 mrad) and the torque below 15 N m (9.6)."""
    from flexdyn.flexarm.closed_form import ClosedFormArm

    cfg, st = _shipped()
    assert cfg["joint_law"] == "dsc4" and st.duration == 20.0
    arm = s1r.build_arm(cfg, case)
    cf = ClosedFormArm(arm)
    ad, ref, _, act = s1r._closed_loop(cfg, arm, cf, st.duration)
    assert isinstance(act, s1r.FlexJointDSC)
    r = s1r.simulate_closed_form(arm, cf, act, ref, s1r._initial_nu(cfg, arm), st)
    assert r.status == "ok"
    m = s1r.case_metrics(r, arm, cfg["settle_fraction"])
    ideal, _ = s1r.ideal_settle_time(ad, ref, cfg, 3.0)
    ts = m["settle_time_s"]
    assert ts is not None and ideal is not None
    assert ts <= 1.0 and ts <= 1.15 * ideal, (ts, ideal)
    assert m["max_joint_deflection_rad"] < 0.1
    assert max(m["max_torque_slow_nm"], np.max(np.abs(r["tau"]))) < 15.0


def test_zoh_damping_inverse_is_exact_for_the_motor():
    """FlexJointDSC's factor g = alpha dt / (1 - exp(-alpha dt)): for J q'' + B q' = u held over
    dt, u = B q'(0) + g J a gives q'(dt) = q'(0) + a dt exactly (alpha = B / J: Table 4's motor
    2, 233 1/s); without g the velocity step falls short by ~11 %."""
    from scipy.integrate import solve_ivp

    J, B, dt, v0, a = 0.0064387, 1.5, 1e-3, 0.7, -3.0
    ad = B / J * dt
    g = ad / -np.expm1(-ad)
    for gain, exact in ((g, True), (1.0, False)):
        u = B * v0 + gain * J * a
        sol = solve_ivp(lambda _t, v, u=u: (u - B * v) / J, (0.0, dt), [v0], rtol=1e-12,
                        atol=1e-14)
        dv = sol.y[0, -1] - v0
        if exact:
            assert dv == pytest.approx(a * dt, rel=1e-9)
        else:
            assert abs(dv - a * dt) > 0.1 * abs(a * dt)


def test_flexjoint_dsc_compiled_tick_equals_its_numpy_reference(rng):
    """FlexJointDSC samples through the compiled tick and through dsc4_tick_reference (numpy)
    give the same torques, slow split and filter states at 300 samples of a perturbed state
    (joint_nominal, shipped gains)."""
    import copy

    from flexdyn.flexarm.closed_form import ClosedFormArm
    from flexdyn.studies.s1.actuation import dsc4_tick_reference
    from tolerances import FLEXJOINT_DSC_TICK_REL

    cfg, _ = _shipped()
    arm = s1r.build_arm(cfg, "joint_nominal")
    cf = ClosedFormArm(arm)
    _, _, _, act = s1r._closed_loop(cfg, arm, cf, 1.0)
    assert isinstance(act, s1r.FlexJointDSC)
    ref = copy.deepcopy(act)
    ref._tick = dsc4_tick_reference
    nu0 = s1r._initial_nu(cfg, arm)
    worst = 0.0
    for k in range(300):
        nu = nu0 + 0.05 * np.sin(0.02 * k + np.arange(nu0.size)) + 1e-3 * rng.standard_normal(
            nu0.size)
        nud = 0.5 * np.cos(0.03 * k + np.arange(nu0.size))
        t = k * act.dt
        act.update(t, act.measure_nu(nu, nud))
        ref.update(t, ref.measure_nu(nu, nud))
        scale = max(1.0, float(np.max(np.abs(ref.tau))))
        worst = max(worst, float(np.max(np.abs(act.tau - ref.tau))) / scale,
                    float(np.max(np.abs(act.tau_s - ref.tau_s))) / scale,
                    float(np.max(np.abs(act._fstate - ref._fstate))) / max(
                        1.0, float(np.max(np.abs(ref._fstate)))))
    assert worst < FLEXJOINT_DSC_TICK_REL, worst
