"""Study S2 (a flexible two-link arm on an orbiting platform): the libration period against the
elliptic-integral closed form, the free-floating platform's momentum, feedback linearisation on
the study's flexible plant against the closed-form error response, the source's qualitative
outcome on every scene, the energy books (Jacobi integral), the rejected source reading, the
plots. The pinned-link pitch change, the pitch instability and the zero dynamics are checked on
their own in tests/test_moving_base.py and tests/test_flexarm_inversion.py."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
import tomli_w
from scipy.special import ellipk

from flexdyn.cli.view import write_run_html
from flexdyn.control.feedback_linearisation import FeedbackLinearisingLaw, error_response
from flexdyn.errors import DeflectionRangeError, ScenarioError
from flexdyn.flexarm import FlexArmSystem
from flexdyn.flexarm.inversion import actuated_coordinates
from flexdyn.scenario.loader import load_scenario
from flexdyn.scenario.runner import run_scenario, select_cases
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.studies.s2 import model
from flexdyn.studies.s2.laws import PlatformHeldLQG, saturation_gain
from flexdyn.studies.s2.runner import CASES, SCENES, plot_s2
from tolerances import (
    FL_ERROR_RESPONSE_ABS,
    FREE_BASE_MOMENTUM_REL,
    JACOBI_INTEGRAL_REL,
    LIBRATION_PERIOD_REL,
    LQG_SEPARATION_REL,
    LQG_TARGET_ZETA_REL,
    S2_BENDING_HZ_REL,
    ZERO_DYNAMICS_LOCKED_REL,
)

PD_CASES = ("rigid_pd", "flex_pd", "flex_pd_1pct")


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("s2")


@pytest.fixture(scope="module")
def results(scenario):
    cases = [f"{s}/{c}" for s in SCENES for c in PD_CASES] + ["platform_free", "libration"]
    return run_scenario(scenario.with_overrides({"s2.cases": cases}), progress=False)


def test_every_case_is_selectable(scenario):
    assert set(CASES) >= {f"{s}/{c}" for s in SCENES for c in PD_CASES}
    sel = select_cases(scenario, ["near_target/flt_4hz"], [])
    assert sel.data["s2"]["cases"] == ["near_target/flt_4hz"]


def test_missing_scene_is_a_named_error(scenario, tmp_path):
    """Every scenario carries the [s2] table (empty outside the study); an s2-study scenario
    with some but not all three scenes is refused, naming the key."""
    assert load_scenario("s0-passive").data["s2"]["scenes"] == []
    data = tomllib.loads(scenario.path.read_text(encoding="utf-8"))
    data["s2"]["scenes"] = [s for s in data["s2"]["scenes"] if s["name"] != "near_target"]
    data["s2"]["cases"] = ["libration"]
    path = tmp_path / "s2_two_scenes.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    with pytest.raises(ScenarioError) as err:
        run_scenario(load_scenario(path), progress=False)
    assert err.value.key == "s2.scenes"
    got = [g["name"] if isinstance(g, dict) else g for g in err.value.got]
    assert sorted(got) == ["three_obstacles", "two_obstacles"]


def test_stiffness_reading_from_the_clamped_mass_frequency(scenario):
    """EI puts link 1's clamped-mass first frequency at the source's 0.16 Hz; the study runs
    EI x ei_scale, whose frequency is 0.16 sqrt(ei_scale) Hz."""
    cfg = scenario.data["s2"]
    one = dict(cfg, ei_scale=1.0)
    arm = model.build_arm(one, elastic_joints=False, orbit=False)
    assert abs(model.first_frequency_hz(arm) / cfg["bending_hz"] - 1.0) < S2_BENDING_HZ_REL
    run = model.build_arm(cfg, elastic_joints=False, orbit=False)
    f = cfg["bending_hz"] * math.sqrt(cfg["ei_scale"])
    assert abs(model.first_frequency_hz(run) / f - 1.0) < S2_BENDING_HZ_REL
    # the links are the source's: 7.5 m, 1800 kg, I about the joint 33 750 kg m^2
    lk = arm.skeleton.links[0]
    assert lk.length == 7.5 and lk.m == 1800.0
    assert abs(lk.izz + lk.m * lk.com_x ** 2 - 33750.0) < 1e-9 * 33750.0


def test_source_reading_leaves_the_small_deflection_model(scenario):
    """At the source's 0.16 Hz (ei_scale 1) the flexible PD run deflects link 1 beyond
    |w|/L = 0.05 within 1.5 s: the named error."""
    sc = scenario.with_overrides({"s2.ei_scale": 1.0, "s2.duration": 1.5,
                                  "s2.cases": ["two_obstacles/flex_pd"]})
    with pytest.raises(DeflectionRangeError) as info:
        run_scenario(sc, progress=False)
    assert info.value.got > 0.05 and info.value.expected == 0.05


def test_libration_period_against_elliptic_integral(results, scenario):
    cfg = scenario.data["s2"]
    r = results["libration"]
    n = 2 * math.pi / cfg["orbit_period"]
    Ip = cfg["platform_inertia"]
    It, Ia = Ip, cfg["platform_axial_ratio"] * Ip
    phi0 = math.radians(cfg["libration_pitch_deg"])
    T = 2 * math.pi / (n * math.sqrt(3 * (It - Ia) / Ip)) * (2 / math.pi) * ellipk(
        math.sin(phi0) ** 2)
    assert abs(r.metrics["libration_period_s"] / T - 1.0) < LIBRATION_PERIOD_REL
    assert r.metrics["energy_balance_rel"] is None or r.metrics["energy_balance_rel"] < 1e-6
    assert r.metrics["realtime_factor"] > 0


def test_platform_free_conserves_momentum_and_reports_pitch(results):
    r = results["platform_free"]
    assert r.metrics["momentum_rel"] < FREE_BASE_MOMENTUM_REL
    assert r.metrics["arm_momentum_peak"] > 1e4  # kg m^2/s: the slew did move the arm
    assert abs(r.metrics["pitch_change_rad"]) > 1e-6  # the reaction turned the platform
    assert r.metrics["pitch_final_rad"] == pytest.approx(r.metrics["pitch_change_rad"])


@pytest.mark.parametrize("scene", SCENES)
def test_qualitative_outcome_per_scene(results, scene):
    """The source's outcome: rigid links + PD clear every obstacle (by >= 0.5 m) and reach the
    target without striking it; flexible links + PD strike an obstacle and the target, with
    and without the 1 % passive damping."""
    rigid = results[f"{scene}/rigid_pd"].metrics
    assert rigid["min_clearance_m"] >= 0.5
    assert rigid["min_clearance_target_m"] > 0.0 and not rigid["collided"]
    assert rigid["first_contact_time_s"] is None
    for case in ("flex_pd", "flex_pd_1pct"):
        m = results[f"{scene}/{case}"].metrics
        assert m["collided"] and m["min_clearance_m"] < 0.0
        assert m["min_clearance_target_m"] < 0.0
        assert 0.0 < m["first_contact_time_s"] <= 3.0
        assert m["max_deflection_ratio"] <= 0.05
        assert m["link1_tip_deflection_max_m"] > 0.1
        assert m["zeta_star"] is None and m["active_zeta_achieved"] is None


def test_metric_names_and_energy_books(results):
    names = ("min_clearance_m", "min_clearance_o1_m", "min_clearance_o2_m", "min_clearance_o3_m",
             "min_clearance_target_m", "target_overshoot_m", "collided", "first_contact_time_s",
             "tip_error_final_m", "link1_tip_deflection_max_m", "joint_error_max_rad",
             "pitch_max_rad", "pitch_final_rad", "pitch_moment_max_nm", "joint_torque_peak_nm",
             "active_zeta_achieved", "piezo_voltage_peak_v", "libration_period_s",
             "energy_balance_rel", "wall_time_s", "realtime_factor", "zeta_star")
    for case, r in results.items():
        assert r.status == "ok", case
        assert set(names) <= set(r.metrics), case
        eb = r.metrics["energy_balance_rel"]
        assert eb is None or eb <= JACOBI_INTEGRAL_REL, (case, eb)
    assert results["two_obstacles/rigid_pd"].metrics["min_clearance_o3_m"] is None
    assert results["three_obstacles/rigid_pd"].metrics["min_clearance_o3_m"] is not None


def test_feedback_linearisation_on_the_study_plant(scenario):
    """The study's flexible plant (orbiting platform, elastic joints, 1 % damping) from a 1 deg
    error on both motor angles: with the law at every RK4 stage the error follows
    e'' + 2 zeta omega e' + omega^2 e = 0 (5 Hz, zeta 0.5) in closed form."""
    cfg = scenario.data["s2"]
    arm = model.build_arm(cfg, zeta=cfg["passive_damping"])
    act = actuated_coordinates(arm)
    target = np.radians(cfg["theta_start_deg"])
    w, z, e0 = 2 * math.pi * 5.0, 0.5, math.radians(1.0)
    nu0 = np.zeros(arm.n_nu)
    nu0[:arm.nj] = target + e0
    nu0[act] = target + e0
    sysm = FlexArmSystem(arm, torque=FeedbackLinearisingLaw(arm, target, omega=w, zeta=z))
    tr = integrate(sysm, sysm.initial_state(nu0), IntegratorSettings(
        method="rk4", dt=cfg["dt"], duration=0.4, output_dt=0.02), progress=False)
    t, x, ch = tr.arrays()
    y = np.array([arm.nu_of(xi[:arm.nv])[act] for xi in x])
    err = np.abs(y - target - error_response(e0, 0.0, w, z, t)[:, None]).max()
    assert err < FL_ERROR_RESPONSE_ABS
    assert np.abs(ch["delta"]).max() > 1e-4  # the internal (elastic) dynamics moved


def test_plots_are_written(results, scenario, tmp_path):
    plot_s2(tmp_path, scenario, results)
    for name in [f"s2_paths_{s}.png" for s in SCENES] + ["s2_joint_errors.png", "s2_modes.png",
                                                           "s2_pitch.png"]:
        assert (tmp_path / name).stat().st_size > 1000, name
    case = scenario.data["s2"]["html_case"]  # the meshcat scene (flexdyn run s2 --html FILE)
    write_run_html(scenario, results, tmp_path / "s2_scene.html")
    html = (tmp_path / "s2_scene.html").read_text()
    assert case in results and "<html>" in html and "MeshCat" in html and len(html) > 100_000


def test_piezo_lqg_design_on_the_study_arm(scenario):
    """The patched study arm's LQG (five collocated PZT pairs per link, designed at the final
    configuration on the fixed-base twin): separation principle, and the regulated modes at
    the target active damping."""
    cfg = scenario.data["s2"]
    arm = model.build_arm(cfg, zeta=cfg["passive_damping"], piezo="ideal")
    assert arm.n_patches == 4 * cfg["piezo_pairs"]
    twin = model.fixed_base_twin(cfg, cfg["passive_damping"], "ideal")
    law = PlatformHeldLQG(arm, twin, np.radians(cfg["theta_end_deg"]), cfg["lqg_modes"], 0.05,
                          cfg["lqg_period"], tuple(range(0, 20, 2)), tuple(range(1, 20, 2)),
                          damped_modes="skip")
    assert law.separation_error() <= LQG_SEPARATION_REL
    lam = np.linalg.eigvals(law.lqg.closed_loop(law.model))
    assert np.min(-lam.real / np.abs(lam)) == pytest.approx(0.05, rel=LQG_TARGET_ZETA_REL)
    # the plant and its twin share the modal coordinates the charges are read from
    q, _ = arm.configure(np.r_[np.radians(cfg["theta_end_deg"]), 0.01, 0.0, -0.02, 0.0,
                               np.radians(cfg["theta_end_deg"]), np.zeros(arm.nb)])
    qt, _ = twin.configure(np.r_[np.radians(cfg["theta_end_deg"]), 0.01, 0.0, -0.02, 0.0,
                                 np.radians(cfg["theta_end_deg"])])
    np.testing.assert_allclose(arm.patch_charges(q), twin.patch_charges(qt), rtol=1e-12)


@pytest.mark.parametrize("ratio", [0.5, 1.5, 4.0, 16.0])
def test_saturation_describing_function(ratio):
    """Fundamental of a sinusoid of amplitude r L clipped at L, by quadrature, against the
    closed form of saturation_gain."""
    th = np.linspace(0.0, 2 * np.pi, 200001)
    y = np.clip(ratio * np.sin(th), -1.0, 1.0)
    b1 = np.trapezoid(y * np.sin(th), th) / np.pi
    assert saturation_gain(ratio) == pytest.approx(b1 / ratio, rel=1e-8)


def test_zero_dynamics_of_the_study_arm_are_the_locked_motor_frequencies(scenario):
    """The study's links and elastic joints on a fixed base at the final pose: the zero
    dynamics of the motor-angle outputs have the locked-motor frequencies."""
    import dataclasses

    from flexdyn.flexarm import FlexArm, FlexibleJoint
    from flexdyn.flexarm.inversion import zero_dynamics
    from flexdyn.flexarm.minimal_form import frequencies

    cfg = scenario.data["s2"]
    sk = dataclasses.replace(model.skeleton(cfg), base=(0.0, 0.0, 0.0))
    jt = FlexibleJoint(stiffness=cfg["joint_stiffness"], damping=0.0)
    arm = FlexArm(sk, [0, 1], n_modes=cfg["n_modes"], gravity=None, joints=[jt, jt])
    theta = np.radians(cfg["theta_end_deg"])
    zd = zero_dynamics(arm, theta)
    locked = frequencies(arm, theta, joints="locked", n=None)
    assert zd.frequencies_hz.shape == locked.shape
    assert np.abs(zd.frequencies_hz / locked - 1.0).max() < ZERO_DYNAMICS_LOCKED_REL


def test_piezo_sweep_clearance_rises_with_active_damping(scenario):
    """flt_piezo_sweep over two of its ratios (switched on at t = 0): the clearances of the
    obstacles and of the target do not decrease as the active damping rises (within 0.01 m),
    and zeta_star is the smallest ratio that clears everything, or null."""
    sc = scenario.with_overrides({"s2.cases": ["two_obstacles/flt_piezo_sweep"],
                                  "s2.sweep_zetas": [0.05, 0.5]})
    m = run_scenario(sc, progress=False)["two_obstacles/flt_piezo_sweep"].metrics
    assert m["sweep_points"] == 2 and [m["sweep1_zeta"], m["sweep2_zeta"]] == [0.05, 0.5]
    for key in ("min_clearance_m", "min_clearance_target_m"):
        assert m[f"sweep2_{key}"] >= m[f"sweep1_{key}"] - 0.01, key
    assert m["sweep2_min_clearance_m"] - m["sweep1_min_clearance_m"] > 0.1
    ok = [m[f"sweep{k}_zeta"] for k in (1, 2) if m[f"sweep{k}_min_clearance_m"] > 0
          and m[f"sweep{k}_min_clearance_target_m"] > 0]
    assert m["zeta_star"] == (min(ok) if ok else None)
    assert all(isinstance(v, (int, float, bool, str)) or v is None for v in m.values())
    assert m["energy_balance_rel"] <= JACOBI_INTEGRAL_REL
