"""Study S4, group ``frequency_map``: the two-link flexible arm's frequencies over theta2,
assumed modes against FEM, the flexible-rigid combination against the exact tip-body beam, the
payload table against an independent FEM beam; case selection from the command line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from exact_beams import carried_tip_body, exact_frame_frequency, tip_body_frequencies
from flexdyn.beam import fem
from flexdyn.cli import main as cli_main
from flexdyn.errors import ScenarioError, UsageError
from flexdyn.flexarm import read_skeleton
from flexdyn.scenario.loader import load_scenario
from flexdyn.scenario.runner import run_scenario, select_cases
from flexdyn.sim.result import read_results
from flexdyn.studies.s4.runner import CASES
from tolerances import (
    FLEXARM_EXACT_TIP_BODY_REL,
    FLEXARM_MAP_AMM_FEM_REL,
    FRAME_CLOSED_FORM_REL,
    FRAME_DYNAMIC_STIFFNESS_REL,
    S4_AMM_FEM_TIP_REL,
    S4_CT_EXACT_RAD,
    S4_ENERGY_BALANCE,
    S4_FIXED_POINT,
    S4_GREENHILL_REL,
    S4_MESH_RATE_MIN,
    S4_PAYLOAD_MODE1_REL,
    S4_PAYLOAD_MODE2_REL,
)

GROUPS_HERE = ["frequency_map", "amm_vs_fem", "combinations", "spatial", "control"]
# the cases run here: those groups, less the alternate-model variants of combinations (their
# checks are in tests/test_s4_alternate.py, which runs the one it needs; the whole study runs
# every case in bench/bench_s4.py)
CASES_HERE = [c for c in CASES if c.split("/")[0] in GROUPS_HERE
              and not c.endswith("_alternate")]


@pytest.fixture(scope="module")
def runs() -> dict:
    """Every case; the control runs shortened (the checks hold over any span that covers the
    transients: computed torque's error is checked sample by sample over the whole move; the
    mismatch cases keep their own durations). The groups with test files of their own
    (frozen_vs_varying, trajectories, damping) and the alternate model are left out."""
    return run_scenario(load_scenario("s4").with_overrides({"s4.cases": CASES_HERE,
                                                            "s4.control_duration": 1.0,
                                                            "s4.move_time": 1.0,
                                                            "s4.circle_period": 2.0,
                                                            "s4.continuous_duration": 0.3}))


def test_every_frequency_case_runs_on_the_full_grid(runs) -> None:
    assert list(runs) == CASES_HERE
    th = runs["frequency_map/locked"].t
    np.testing.assert_allclose(th, np.radians(np.arange(0.0, 360.0, 15.0)), atol=1e-15)
    for case in ("frequency_map/locked", "frequency_map/free", "frequency_map/flexible_rigid"):
        r = runs[case]
        F = np.column_stack([r.channels[f"f{k}_hz"] for k in range(1, 5)])
        assert F.shape == (24, 4) and np.all(F > 0) and np.all(np.diff(F, axis=1) > 0)


@pytest.mark.parametrize("case", ["frequency_map/locked", "frequency_map/free"])
def test_amm_against_fem(runs, case) -> None:
    """Four assumed modes per link against 16 FEM elements per link: first four frequencies
    within 0.5 % at every configuration, joints locked and free."""
    r = runs[case]
    worst = max(float(np.max(np.abs(r.channels[f"f{k}_hz"] / r.channels[f"f{k}_fem_hz"] - 1)))
                for k in range(1, 5))
    assert worst <= FLEXARM_MAP_AMM_FEM_REL
    assert r.metrics["amm_fem_max_rel"] == pytest.approx(worst, rel=1e-12)


def test_locked_map_is_symmetric_and_periodic(runs) -> None:
    """Joints locked in a horizontal plane: the arm at theta2 and at -theta2 are mirror images,
    so f(theta2) = f(360 deg - theta2) (a check of the grid and of the linearisation)."""
    r = runs["frequency_map/locked"]
    f1 = r.channels["f1_hz"]
    np.testing.assert_allclose(f1[1:], f1[1:][::-1], rtol=1e-9)


def test_flexible_rigid_map_is_the_exact_tip_body_beam(runs) -> None:
    """Link 1 flexible, link 2 rigid, joints locked: at each theta2 link 1 is a clamped-free
    beam carrying a tip body of mass m, static moment m c cos(theta2) and inertia J about its
    tip (the frequency equation solved in tests/exact_beams.py)."""
    sk = read_skeleton("two_link_flexible")
    l1 = sk.links[0]
    m, c, J = carried_tip_body(sk)
    r = runs["frequency_map/flexible_rigid"]
    for k in range(0, 24, 3):
        exact = tip_body_frequencies(l1.beam.EIz, l1.beam.rhoA, l1.length, m,
                                     m * c * math.cos(r.t[k]), J, 3)
        got = np.array([r.channels[f"f{i}_hz"][k] for i in (1, 2, 3)])
        assert np.max(np.abs(got / exact - 1)) <= FLEXARM_EXACT_TIP_BODY_REL


def test_payload_table_against_a_32_element_beam(runs) -> None:
    """Link 2 clamped at joint 2 with the payload (mass m_p, rotary inertia scaled with it at
    the URDF payload's radius of gyration) against flexdyn.beam.fem with 32 elements."""
    sk = read_skeleton("two_link_flexible")
    l2 = sk.links[1]
    r = runs["frequency_map/payload"]
    assert r.metrics["configurations"] == 5
    for k, mp in enumerate(r.t):
        ref = fem.beam_frequencies(l2.beam, "clamped-free", 32, 2, tip_mass=mp,
                                   tip_inertia=l2.tip.izz * mp / l2.tip.m)
        assert abs(r.channels["f1_hz"][k] / ref[0] - 1) <= S4_PAYLOAD_MODE1_REL
        assert abs(r.channels["f2_hz"][k] / ref[1] - 1) <= S4_PAYLOAD_MODE2_REL
    assert np.all(np.diff(r.channels["f1_hz"]) < 0)  # heavier payload, lower frequency


def test_amm_against_fem_on_a_manoeuvre(runs) -> None:
    """The bang-bang manoeuvre with 4 modes per link: AMM and FEM (16 elements) tip deflections
    differ by at most 1 % of the peak; the error against the 32-element run falls monotonically
    (at the order of cubic elements) as the mesh is refined."""
    r = {c.split("/")[1]: v for c, v in runs.items() if c.startswith("amm_vs_fem/")}
    assert r["fem16"].metrics["amm_fem_tip_diff_rel"] <= S4_AMM_FEM_TIP_REL
    w16, wa = r["fem16"].channels["tip_deflection"], r["amm"].channels["tip_deflection"]
    assert np.max(np.abs(w16 - wa)) <= S4_AMM_FEM_TIP_REL * np.max(np.abs(wa))
    err = [r[f"fem{n}"].metrics["tip_diff_rms_m"] for n in (2, 4, 8, 16)]
    assert all(a / b >= S4_MESH_RATE_MIN for a, b in zip(err[:-1], err[1:], strict=True))
    d = r["fem8"].channels["tip_deflection"] - r["fem32"].channels["tip_deflection"]
    assert r["fem8"].metrics["tip_diff_rms_m"] == pytest.approx(float(np.sqrt(np.mean(d * d))))
    for v in r.values():
        assert v.metrics["retained_modes_per_link"] == 4 and v.status == "ok"


def test_case_and_group_selection(tmp_path: Path) -> None:
    s = load_scenario("s4")
    assert select_cases(s, ["frequency_map/payload"], []).data["s4"]["cases"] == [
        "frequency_map/payload"]
    assert select_cases(s, [], ["frequency_map"]).data["s4"]["cases"] == [
        c for c in CASES if c.startswith("frequency_map/")]
    with pytest.raises(UsageError, match="frequency_map/locked"):
        select_cases(s, ["frequency_map/nothing"], [])
    with pytest.raises(UsageError, match="--group"):
        select_cases(s, [], ["nothing"])
    with pytest.raises(UsageError, match="named cases"):
        select_cases(load_scenario("two-link-sag"), ["main"], [])
    out = tmp_path / "o"
    assert cli_main(["run", "s4", "--case", "frequency_map/payload", "--out", str(out),
                     "--no-progress"]) == 0
    cases = json.loads((out / "metrics.json").read_text())["cases"]
    assert list(cases) == ["frequency_map/payload"]
    assert (out / "frequency_map_payload.csv").is_file()
    # the figures of the case run and no other; the time series read back under the case name
    assert sorted(p.name for p in out.glob("*.png")) == ["frequency_payload.png"]
    back = read_results(out)["frequency_map/payload"]
    np.testing.assert_array_equal(back.channels["f1_hz"], np.loadtxt(
        out / "frequency_map_payload.csv", delimiter=",", skiprows=1)[:, 1])
    assert cli_main(["run", "s4", "--group", "nothing", "--out", str(tmp_path / "p")]) == 2
    assert not (tmp_path / "p").exists()


@pytest.mark.parametrize("key, value", [("s4.groups", ["nothing"]),
                                        ("s4.theta2_step_deg", 7.0),
                                        ("s4.payloads", [0.1, -0.1]),
                                        ("s4.amm_modes", 0),
                                        ("s4.cases", ["amm_vs_fem/fem3"])])
def test_bad_values_are_named(key, value) -> None:
    with pytest.raises(ScenarioError) as e:
        load_scenario("s4").with_overrides({key: value})
    assert e.value.key == key


@pytest.mark.parametrize("over, key", [
    ({"s4.cases": ["amm_vs_fem/fem2"], "s4.amm_modes": 5}, "s4.amm_modes"),
    ({"s4.cases": ["amm_vs_fem/amm"], "s4.manoeuvre": "two-link-sag"}, "s4.manoeuvre"),
    ({"s4.cases": ["amm_vs_fem/amm"], "s4.manoeuvre": "no-such-scenario"}, "s4.manoeuvre"),
])
def test_bad_combinations_are_named_before_running(over, key) -> None:
    with pytest.raises(ScenarioError) as e:
        run_scenario(load_scenario("s4").with_overrides(over))
    assert e.value.key == key


def _heavy_column_frequency(EI: float, rhoA: float, L: float, q: float, standing: bool) -> float:
    """First frequency [Hz] of a clamped-free heavy column (Greenhill): EI w'''' - (N w')' +
    rhoA w_tt = 0 with axial force N(x) = -+ q (L - x) (standing: compression), w = w' = 0 at
    the clamp, w'' = 0 and EI w''' - N w' = 0 at the free end; shooting from the clamp with the
    two free initial values (w'', w''') and a root of the 2 x 2 end determinant in omega."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    sgn = -1.0 if standing else 1.0

    def det(w: float) -> float:
        def f(x, y):  # y = (w, w', w'', w''')
            N, dN = sgn * q * (L - x), -sgn * q
            return [y[1], y[2], y[3], (N * y[2] + dN * y[1] + rhoA * w * w * y[0]) / EI]
        ends = []
        for y0 in ([0, 0, 1, 0], [0, 0, 0, 1]):
            y = solve_ivp(f, (0, L), y0, rtol=1e-11, atol=1e-13).y[:, -1]
            ends.append([y[2], EI * y[3] - 0.0 * y[1]])  # N(L) = 0 at the free end
        return ends[0][0] * ends[1][1] - ends[0][1] * ends[1][0]

    w0 = 3.516 / L ** 2 * math.sqrt(EI / rhoA)
    grid = np.linspace(0.5 * w0, 1.5 * w0, 11)
    vals = [det(w) for w in grid]
    k = next(i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0)
    return brentq(det, grid[k], grid[k + 1], xtol=1e-12) / (2 * math.pi)


def test_combinations_energy_and_positional_accuracy(runs) -> None:
    """Every link combination, horizontal and vertical: the energy balance closes, the run
    stays in the small-deflection range, and a flexible link 1 costs more tip accuracy than a
    flexible link 2 alone."""
    c = {k.split("/")[1]: v for k, v in runs.items() if k.startswith("combinations/")}
    for v in ("rigid_flexible", "flexible_flexible", "flexible_rigid"):
        for name in (v, f"{v}_gravity"):
            m = c[name].metrics
            assert m["energy_balance_rel"] <= S4_ENERGY_BALANCE and m["validity_ok"]
    # link 1 rigid: the tip's distance from the rigid chain's is link 2's tip deflection (its
    # foreshortening, of order w^2 / L, is below 1 % of it here)
    for name in ("rigid_flexible", "rigid_flexible_gravity"):
        m = c[name].metrics
        assert m["tip_position_error_max_m"] == pytest.approx(m["tip_deflection_max_m"],
                                                              rel=1e-2)
    assert (c["flexible_rigid"].metrics["tip_position_error_max_m"]
            > 5 * c["rigid_flexible"].metrics["tip_position_error_max_m"])


def test_static_sag_is_the_cantilever_closed_form(runs) -> None:
    """Horizontal flexible link 2 under its weight and the payload: w(L) = q L^4 / (8 EI) +
    P L^3 / (3 EI)."""
    lk = read_skeleton("two_link_flexible").links[1]
    q, P, L, EI = lk.beam.rhoA * 9.81, lk.tip.m * 9.81, lk.length, lk.beam.EIz
    w = q * L ** 4 / (8 * EI) + P * L ** 3 / (3 * EI)
    assert abs(runs["combinations/static_sag"].metrics["static_sag_m"] / w - 1) <= 1e-3


@pytest.mark.parametrize("variant", ["greenhill_standing", "greenhill_hanging"])
def test_heavy_column_frequency_shift(runs, variant) -> None:
    """A standing / hanging bare link at q L^3 / EI = 2: its first frequency against the heavy
    column's boundary-value problem (standing lowers it, hanging raises it)."""
    m = runs[f"combinations/{variant}"].metrics
    lk = read_skeleton("two_link_flexible").links[0]
    EI = lk.beam.EIz * m["stiffness_scale"]
    q = lk.beam.rhoA * 9.81
    assert q * lk.length ** 3 / EI == pytest.approx(2.0, rel=1e-12)
    ref = _heavy_column_frequency(EI, lk.beam.rhoA, lk.length, q, variant.endswith("standing"))
    assert abs(m["f1_hz"] / ref - 1) <= S4_GREENHILL_REL
    f0 = 3.516015 / lk.length ** 2 * math.sqrt(EI / lk.beam.rhoA) / (2 * math.pi)
    assert m["f1_no_gravity_hz"] == pytest.approx(f0, rel=1e-5)
    assert (m["frequency_ratio"] < 1) == variant.endswith("standing")


def test_spatial_straight_against_closed_forms(runs) -> None:
    """Bare strips, joint 2 straight: one clamped-free strip of 0.9 m; its first in-plane and
    out-of-plane bending and torsion frequencies."""
    m = runs["spatial/straight"].metrics
    b = read_skeleton("two_link_flexible").links[0].beam
    L = 0.9
    c = 1.8751040687 ** 2 / (2 * math.pi * L * L)
    for key, ref in (("f_in_plane_min_hz", c * math.sqrt(b.EIz / b.rhoA)),
                     ("f_out_of_plane_min_hz", c * math.sqrt(b.EIy / b.rhoA)),
                     ("f_torsion_min_hz", math.sqrt(b.GJ / b.rhoIp) / (4 * L))):
        assert abs(m[key] / ref - 1) <= FRAME_CLOSED_FORM_REL


def test_spatial_map_against_exact_dynamic_stiffness(runs) -> None:
    """The map at theta2 = 45, 90, 135 deg: the six lowest frequencies against the exact
    dynamic-stiffness roots of the bent frame."""
    r = runs["spatial/map"]
    b = read_skeleton("two_link_flexible").links[0].beam
    for deg in (45, 90, 135):
        k = int(np.argmin(np.abs(np.degrees(r.t) - deg)))
        th = r.t[k]
        nodes = np.array([[0, 0, 0], [0.5, 0, 0],
                          [0.5 + 0.4 * math.cos(th), 0.4 * math.sin(th), 0]])
        for i in range(1, 7):
            f = r.channels[f"f{i}_hz"][k]
            exact = exact_frame_frequency(nodes, b, f, FRAME_DYNAMIC_STIFFNESS_REL)
            assert abs(f / exact - 1) <= FRAME_DYNAMIC_STIFFNESS_REL
    # out of the plane the arm softens as it folds (the bending lever shortens, torsion enters)
    assert r.metrics["f_out_of_plane_min_hz"] < runs["spatial/straight"].metrics[
        "f_out_of_plane_min_hz"]


@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_computed_torque_on_the_exact_model(runs, k) -> None:
    """The thesis's critically damped gain sets on the rigid model, law at every stage: each
    joint's error is e0 (1 + w t) exp(-w t) while the quintic move runs."""
    r = runs[f"control/ct_gains{k}"]
    w = np.sqrt(np.array(r.metrics["kp"]))
    assert np.allclose(np.array(r.metrics["kv"]), 2 * w)
    e0 = -np.array([0.05, -0.05])  # the plant starts at q_start + initial_error
    t = r.t[:, None]
    err = r.channels["joint_error"] - e0 * (1 + w * t) * np.exp(-w * t)
    assert np.max(np.abs(err)) <= S4_CT_EXACT_RAD


def test_payload_mismatch_rest_error_pid_and_robust(runs) -> None:
    """Vertical plane, the design model 0.02 kg short of the payload, holding q_goal: computed
    torque rests where K_p e = M_hat^-1 (g - g_hat) (models rebuilt here with Pinocchio); the
    integral action removes that error; the robust term stays in its boundary layer and
    shrinks the error."""
    import pinocchio as pin

    from flexdyn.rigid.robots import load_arm

    ct = runs["control/mismatch_ct"]
    plant = load_arm("two_link_flexible", gravity=(0.0, -9.81, 0.0)).model
    design = plant.copy()
    design.inertias[2] = design.inertias[2] + pin.Inertia(-0.02, np.array([0.4, 0.0, 0.0]),
                                                          np.zeros((3, 3)))
    qd = np.array([math.pi / 2, math.pi / 3])
    e = ct.channels["joint_error"][-1]
    q = qd - e
    g = pin.computeGeneralizedGravity(plant, plant.createData(), q)
    dd = design.createData()
    gh = pin.computeGeneralizedGravity(design, dd, q)
    Mh = pin.crba(design, dd, q)
    Mh = np.triu(Mh) + np.triu(Mh, 1).T
    kp = np.array(ct.metrics["kp"])
    assert np.max(np.abs(kp * e - np.linalg.solve(Mh, g - gh))) <= S4_FIXED_POINT
    assert np.linalg.norm(e) > 0.05  # the mismatch matters
    pid = runs["control/mismatch_pid"]
    assert pid.metrics["joint_error_final_rad"] <= 1e-3 * np.linalg.norm(e)
    rob = runs["control/mismatch_robust"]
    z = rob.channels["robust_z"]
    eps = load_scenario("s4").data["s4"]["robust_eps"]
    inside = np.argmax(z <= eps)
    assert np.all(z[inside:] <= eps)
    assert rob.metrics["joint_error_final_rad"] < 0.5 * np.linalg.norm(e)


def test_circle_tracking_on_the_rigid_model(runs) -> None:
    """The tip starts on the circle at rest while the reference already moves: the joint
    error is the critically damped response to that rate step, e'(0) t exp(-w t) (gain set 1:
    w = 10 and 7 1/s), below 1e-4 m of the path after 1.5 s (measured 1.3e-5 m)."""
    r = runs["control/circle"]
    assert r.status == "ok" and r.metrics["stable"]
    d = r.channels["path_error"]
    assert np.max(d[r.t >= 1.5]) < 1e-4 < r.metrics["path_error_max_m"]


def test_flexible_plant_findings(runs) -> None:
    """On the flexible arm every law is stable in continuous time (linearised, law at every
    instant) but not sampled at 1 kHz: the derivative loop closes through the elbow's fast
    pole (about 3e4 1/s, the small rotary inertia at link 1's tip), and the hold needs
    |lambda| T < 2; the runs diverge, as the study reports."""
    for v in ("ct_gains1", "ct_gains2", "ct_gains3", "ct_gains4", "circle", "pd"):
        m = runs[f"control/{v}_flexible"].metrics
        assert m["continuous_max_real_part"] < 0
        assert m["sampled_loop_spectral_radius"] > 1 and not m["stable"]
        assert m["fastest_pole_1_per_s"] * 1e-3 > 2
    # the same law evaluated at every stage (RK4 below the fast pole's limit) stays stable
    c = runs["control/ct_gains1_flexible_continuous"]
    assert c.status == "ok" and c.metrics["energy_balance_rel"] <= S4_ENERGY_BALANCE
    e = np.linalg.norm(c.channels["joint_error"], axis=1)
    assert e[-1] < 0.5 * e[0]


def test_figures_of_the_cases_run(runs, tmp_path: Path) -> None:
    """The control figures from a rigid and a diverged flexible run (the other families are
    written by the notebook's cases, which checks them, and by tests/test_s4_plots.py): each
    family whose cases are given is written (PNGs that open as images), the others skipped."""
    import matplotlib.image as mpimg

    from flexdyn.studies.s4.plots import write_figures

    keep = ["control/mismatch_ct", "control/ct_gains1_flexible"]
    assert runs["control/ct_gains1_flexible"].status == "diverged"
    files = write_figures(tmp_path, {c: runs[c] for c in keep})
    assert sorted(p.name for p in files) == sorted(p.name for p in tmp_path.iterdir()) == [
        "control_flexible.png", "control_mismatch.png", "control_torques.png"]
    assert all(mpimg.imread(p).ndim == 3 for p in files)
