"""Scenario kind ``flexarm`` and the closed-form arm as a body:
shipped files through ``flexdyn run``, named errors, the cantilever sag
closed form, the frequency map against FEM and against the exact clamped-free beam with a tip
body, step-size safety, the compiled path against the Python integrator and the assembly."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

from exact_beams import carried_tip_body, tip_body_frequencies
from flexdyn.cli import main as cli_main
from flexdyn.cli.modes import run_arm_modes
from flexdyn.errors import (
    NonPhysicalError,
    ScenarioError,
    SimulationDivergedError,
    StepSizeError,
    UsageError,
)
from flexdyn.flexarm import FlexArm, FlexibleJoint, frequencies, read_skeleton
from flexdyn.flexarm.body import ClosedFormBody
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.flexarm.minimal_form import s1_terms, velocity_map
from flexdyn.runners.flexarm import ClosedFormSystem, stable_step
from flexdyn.scenario.loader import load_scenario, loads_scenario, shipped_dir
from flexdyn.scenario.runner import run_scenario
from flexdyn.sim.integrators import IntegratorSettings, integrate
from tolerances import (
    CLOSED_FORM_ARM_TERMS,
    FLEXARM_CF_ASSEMBLY_TRAJ,
    FLEXARM_COMPILED_PY,
    FLEXARM_EXACT_TIP_BODY_REL,
    FLEXARM_MAP_AMM_FEM_REL,
    FLEXARM_POINT_FD,
    FLEXARM_SAG_REL,
    FLEXARM_SCENARIO_ENERGY,
    FLEXARM_STATIC_REST,
)

HEAD = """
[scenario]
name = "t"
kind = "flexarm"
[world]
gravity = {g}
[flexarm]
urdf = "two_link_flexible"
{flex}
[simulation]
{sim}
"""


def scen(flex: str = "modes = 2", sim: str = "duration = 0.05\ndt = 5e-4",
         g: str = "[0.0, 0.0, -9.81]", extra: str = "", file: str = "t.toml"):
    return loads_scenario(HEAD.format(g=g, flex=flex, sim=sim) + extra, file=file)


# ---- closed-form arm as a body -------------------------------------------------------------

@pytest.mark.parametrize("joints", [None, [None, FlexibleJoint(5.0, 0.01)]])
def test_tip_kinematics_equal_the_assembly(joints) -> None:
    """Tip pose, Jacobian and Jdot v of every link from the closed-form kernel equal the
    assembly's point terms mapped to nu (J_q T, J_q a0 + Jdot_q v) at random states."""
    arm = FlexArm("two_link_flexible", n_modes=3, joints=joints)
    cf = ClosedFormArm(arm)
    rng = np.random.default_rng(7)
    for _ in range(3):
        nu = rng.normal(size=arm.n_nu) * 0.3
        nud = rng.normal(size=arm.n_nu)
        q, v = arm.configure(nu, nud)
        T = velocity_map(arm, q)
        a0 = s1_terms(arm, q, v).a0
        P, J, A = cf.tip_kinematics(nu, nud)
        for i in range(arm.nj):
            b = arm.body(i)
            s = arm.asm.slices[b.name]
            Jq = np.zeros((3, arm.nv))
            Jq[:, s] = b.point_jacobian(q[s], "tip")
            pose = b.point_pose(q[s], "tip")
            bias = b.point_bias(q[s], v[s], "tip") + Jq @ a0
            assert np.abs(P[i] - pose).max() <= CLOSED_FORM_ARM_TERMS * np.abs(pose).max()
            assert np.abs(J[i] - Jq @ T).max() <= CLOSED_FORM_ARM_TERMS * np.abs(J[i]).max()
            assert np.abs(A[i] - bias).max() <= CLOSED_FORM_ARM_TERMS * np.abs(bias).max()


def test_closed_form_body_interface() -> None:
    """ClosedFormBody: Jacobian = d pose / d q and Jdot v = d(J v)/dq v by central differences;
    mass and bias are the closed-form B and H + K nu + D nud."""
    arm = FlexArm("two_link_flexible", n_modes=2, modal_damping_ratio=0.02)
    body = ClosedFormBody("arm", arm)
    rng = np.random.default_rng(3)
    q, v = rng.normal(size=body.nv) * 0.2, rng.normal(size=body.nv)
    h = 1e-6
    for point in ("tip", "link1"):
        J = body.point_jacobian(q, point)
        Jfd = np.column_stack([(body.point_pose(q + h * e, point)
                                - body.point_pose(q - h * e, point)) / (2 * h)
                               for e in np.eye(body.nv)])
        assert np.abs(J - Jfd).max() <= FLEXARM_POINT_FD * np.abs(J).max()
        dJv = (body.point_jacobian(q + h * v, point) @ v
               - body.point_jacobian(q - h * v, point) @ v) / (2 * h)
        bias = body.point_bias(q, v, point)
        assert np.abs(bias - dJv).max() <= FLEXARM_POINT_FD * np.abs(dJv).max()
    M, b, pts = body.terms(q, v, ["tip"])
    B, H = body.cf.terms(q, v)
    assert np.array_equal(M, B)
    assert np.allclose(b, H + body.cf.K @ q + body.cf.D @ v, rtol=0, atol=1e-12)
    assert np.array_equal(pts[0][1], body.point_jacobian(q, "tip"))
    with pytest.raises(NonPhysicalError):
        body.point_pose(q, "elbow")


# ---- shipped scenarios through the CLI -------------------------------------------------------

@pytest.fixture(scope="module")
def shipped_runs(tmp_path_factory) -> dict[str, Path]:
    out = {}
    for name in ("two-link-bang-bang", "two-link-frequencies", "two-link-sag"):
        d = tmp_path_factory.mktemp(name)
        path = shipped_dir() / f"{name}.toml"
        assert cli_main(["run", str(path), "--out", str(d / "o"), "--no-progress"]) == 0
        out[name] = d / "o"
    return out


def _metrics(d: Path) -> dict:
    return json.loads((d / "metrics.json").read_text())["cases"]["main"]


def test_bang_bang_runs_and_balances_energy(shipped_runs) -> None:
    d = shipped_runs["two-link-bang-bang"]
    m = _metrics(d)
    assert m["energy_balance_rel"] <= FLEXARM_SCENARIO_ENERGY
    assert m["validity_ok"] is True  # the shipped torques stay in range
    ts = np.load(d / "timeseries.npz")
    for ch in ("theta", "thetadot", "delta", "tip_deflection", "tip_x", "tip_y", "tau",
               "kinetic_energy", "work_in"):
        assert f"main/{ch}" in ts.files
    assert ts["main/delta"].shape[1] == 8 and ts["main/t"].size == 1501
    assert (d / "tip_path.png").is_file()


def test_sag_equals_the_cantilever_closed_form(shipped_runs) -> None:
    """Horizontal flexible link 2 (link 1 rigid) under its weight and the 0.1 kg payload:
    w(L) = q L^4 / (8 EI) + P L^3 / (3 EI)."""
    sk = read_skeleton("two_link_flexible")
    lk = sk.links[1]
    g = 9.81
    q, P, L, EI = lk.beam.rhoA * g, lk.tip.m * g, lk.length, lk.beam.EIz
    w = q * L ** 4 / (8 * EI) + P * L ** 3 / (3 * EI)
    m = _metrics(shipped_runs["two-link-sag"])
    assert abs(-m["link2_tip_deflection_m"] / w - 1) <= FLEXARM_SAG_REL
    # holding torque of joint 2: the weight's moment about joint 2 (shortened by the sag)
    assert abs(m["holding_torque2_nm"] / (q * L * L / 2 + P * L) - 1) <= 1e-3


def test_frequency_map_table_and_amm_vs_fem(shipped_runs) -> None:
    d = shipped_runs["two-link-frequencies"]
    tab = np.loadtxt(d / "frequencies.csv", delimiter=",", skiprows=1)
    assert tab.shape == (13, 6) and (d / "frequencies.png").is_file()
    arm = FlexArm("two_link_flexible", method="fem", n_modes=4, n_elements=16, gravity=None)
    for row in tab[::4]:
        f_fem = frequencies(arm, row[:2], n=4)
        assert np.max(np.abs(row[2:] / f_fem - 1)) <= FLEXARM_MAP_AMM_FEM_REL


@pytest.mark.parametrize("method", ["fem", "amm"])
def test_flexible_link_carrying_a_rigid_link_is_the_exact_tip_body_beam(method) -> None:
    """Link 1 flexible, link 2 rigid, joints locked at theta2: link 1 is a clamped-free beam
    whose tip body (link 2 + hub 2 + payload) has mass m, static moment m c cos(theta2) and
    inertia J about link 1's tip."""
    sk = read_skeleton("two_link_flexible")
    l1 = sk.links[0]
    m, c, J = carried_tip_body(sk)
    kw = {"n_elements": 24} if method == "fem" else {}
    arm = FlexArm(sk, [0], method=method, n_modes=4, gravity=None, **kw)
    for th2 in (0.0, 1.0, 2.5):
        exact = tip_body_frequencies(l1.beam.EIz, l1.beam.rhoA, l1.length, m,
                                      m * c * math.cos(th2), J, 3)
        f = frequencies(arm, [0.3, th2], n=3)
        assert np.max(np.abs(f / exact - 1)) <= FLEXARM_EXACT_TIP_BODY_REL


# ---- named errors ---------------------------------------------------------------------------

@pytest.mark.parametrize("flex, key", [
    ("modes = 2\nbogus = 1", "flexarm.bogus"),
    ("modes = 9", "flexarm.modes"),
    ("modes = [2, 2, 2]", "flexarm.modes"),
    ("flexible = [3]", "flexarm.flexible"),
    ("theta0 = [0.0]", "flexarm.theta0"),
    ("analysis = \"frequencies\"", "flexarm.frequencies"),
    ("[[flexarm.torques]]\njoint = 3\nprofile = \"constant\"\nvalue = 1.0",
     "flexarm.torques[0].joint"),
    ("[[flexarm.torques]]\njoint = 1\nprofile = \"bang-bang\"\namplitude = 1.0",
     "flexarm.torques[0].width"),
    ("[[flexarm.torques]]\njoint = 1\nprofile = \"constant\"\nvalue = 1.0\nwidth = 0.1",
     "flexarm.torques[0].width"),
    ("[[flexarm.torques]]\njoint = \"elbow\"\nprofile = \"constant\"\nvalue = 1.0",
     "flexarm.torques[0].joint"),
    ("[[flexarm.torques]]\njoint = 1\nprofile = \"samples\"\nfile = \"missing.txt\"",
     "flexarm.torques[0].file"),
    ("[[flexarm.joints]]\njoint = 1\nstiffness = -1.0", "flexarm.joints[0].stiffness"),
    ("analysis = \"static\"", "world.gravity"),
    ("analysis = \"static\"\n[[flexarm.torques]]\njoint = 1\nprofile = \"constant\"\n"
     "value = 1.0", "flexarm.torques"),
    ("[flexarm.frequencies]\nconfigurations = [{theta = [0.0, 0.0]}]", "flexarm.frequencies"),
    ("analysis = \"frequencies\"\n[flexarm.frequencies]\nconfigurations = [{theta = [0.0]}]",
     "flexarm.frequencies.configurations[0].theta"),
])
def test_bad_keys_are_named(flex, key) -> None:
    with pytest.raises(ScenarioError) as e:
        run_scenario(scen(flex, file="bad.toml"))
    assert e.value.key == key and e.value.file == "bad.toml"


def test_bad_controller_and_cli_exit_2(tmp_path) -> None:
    s = scen(extra="[[controllers]]\nrobot = \"other\"\nkp = 1.0\nkd = 0.1\n")
    with pytest.raises(ScenarioError) as e:
        run_scenario(s)
    assert e.value.key == "controllers[0].robot"
    f = tmp_path / "bad.toml"
    f.write_text(HEAD.format(g="[0.0, 0.0, -9.81]", flex="method = \"xfem\"",
                             sim="duration = 0.1"))
    assert cli_main(["run", str(f), "--out", str(tmp_path / "o")]) == 2


# ---- step-size safety -------------------------------------------------------------------------

def test_stability_limits_of_the_methods() -> None:
    """RK4 on the imaginary axis: |lambda| h <= 2.828 (sqrt 8); on the negative real axis 2.785;
    Euler on the real axis 2; Euler and Heun: no stable step of practical size for an undamped
    mode (|R(i y)| <= 1 + 1e-12 only for y < 1.4e-6 / 1.7e-3)."""
    w = 1000.0
    assert abs(stable_step("rk4", [1j * w, -1j * w]) * w - math.sqrt(8)) < 1e-6
    assert abs(stable_step("rk4", [-w]) * w - 2.785293563) < 1e-6
    assert abs(stable_step("euler", [-w]) * w - 2.0) < 1e-9
    assert stable_step("euler", [1j * w]) * w < 1e-5 and stable_step("heun", [1j * w]) * w < 2e-3
    assert stable_step("rk4", [0.0]) == math.inf


def test_step_beyond_the_limit_raises_before_the_run(tmp_path) -> None:
    with pytest.raises(StepSizeError) as e:
        run_scenario(scen("modes = 4", sim="duration = 0.05\ndt = 2e-3"))
    err = e.value
    assert err.key == "simulation.dt" and err.method == "rk4" and 0 < err.limit < 2e-3
    assert "stability limit" in str(err) and f"{err.limit:.4g}" in str(err)
    # at the limit's 0.9 the same file runs
    ok = run_scenario(scen("modes = 4", sim=f"duration = 0.02\ndt = {0.9 * err.limit}"))
    assert ok["main"].status == "ok"
    assert cli_main(["run", str(_write(tmp_path, "modes = 4", "duration = 0.05\ndt = 2e-3")),
                     "--out", str(tmp_path / "o")]) == 2


def _write(tmp_path: Path, flex: str, sim: str, g: str = "[0.0, 0.0, -9.81]") -> Path:
    f = tmp_path / "s.toml"
    f.write_text(HEAD.format(g=g, flex=flex, sim=sim))
    return f


def test_divergence_after_a_static_solve_keeps_the_static_results(tmp_path) -> None:
    flex = "modes = 4\ninitial = \"static\"\nflexible = [1]\n" \
           "[[flexarm.torques]]\njoint = 1\nprofile = \"constant\"\nvalue = 0.5"
    sim = "duration = 0.5\ndt = 3e-3\nallow_unstable_step = true"
    f = _write(tmp_path, flex, sim, g="[0.0, -9.81, 0.0]")
    with pytest.raises(SimulationDivergedError) as e:
        run_scenario(load_scenario(f))
    assert set(e.value.results) == {"static", "main"}
    assert cli_main(["run", str(f), "--out", str(tmp_path / "o")]) == 1
    doc = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert doc["cases"]["static"]["link2_tip_deflection_m"] < 0


# ---- the dynamic analysis ---------------------------------------------------------------------

def test_static_start_stays_at_rest() -> None:
    """initial = "static": the sagged equilibrium with its holding torques does not move."""
    r = run_scenario(scen("modes = 3\ninitial = \"static\"\ntheta0 = [0.4, -0.6]\n"
                          "flexible = [1]", sim="duration = 0.2\ndt = 5e-4",
                          g="[0.0, -9.81, 0.0]"))
    assert np.max(np.abs(r["main"]["thetadot"])) <= FLEXARM_STATIC_REST
    assert np.max(np.abs(r["main"]["theta"] - [0.4, -0.6])) <= FLEXARM_STATIC_REST


TORQUES = """
[[flexarm.torques]]
joint = 1
profile = "sinusoid"
amplitude = 0.3
frequency = 2.0
[[flexarm.torques]]
joint = 2
profile = "pulses"
times = [0.0, 0.05]
values = [0.05, -0.05]
"""


@pytest.mark.parametrize("pd", [False, True])
def test_compiled_path_equals_the_python_integrator(pd) -> None:
    """The compiled RK4 loop and ClosedFormSystem through integrate (rk4) take the same steps
    under the same held torques (open loop, and with a joint PD sampled at 1 kHz)."""
    import flexdyn.runners.flexarm as fr

    ctrl = "[[controllers]]\nrobot = \"arm\"\nkp = 1.0\nkd = 0.01\nrate_hz = 1000.0\n"
    s = scen("modes = 3\nmodal_damping_ratio = 0.01\ntheta0 = [0.1, 0.2]" + TORQUES,
             sim="duration = 0.1\ndt = 5e-4", extra=ctrl if pd else "")
    r = run_scenario(s)["main"]
    arm = fr.build_flexarm(s)
    cf = ClosedFormArm(arm)
    law, period = fr._controller(s, arm, np.array([0.1, 0.2]))
    held = fr._HeldTorque(fr.torque_table(s, 2, ["joint1", "joint2"]), 2, np.zeros(2), law,
                          period)
    x0 = np.zeros(2 * cf.n_nu + 2)
    x0[:2] = [0.1, 0.2]
    tr = integrate(ClosedFormSystem(cf, held), x0,
                   IntegratorSettings(method="rk4", dt=5e-4, duration=0.1))
    _, _, ch = tr.arrays()
    assert np.abs(ch["theta"][-1] - r["theta"][-1]).max() <= FLEXARM_COMPILED_PY
    assert np.abs(ch["delta"][-1] - r["delta"][-1]).max() <= FLEXARM_COMPILED_PY
    assert abs(ch["work_in"][-1] - r["work_in"][-1]) <= FLEXARM_COMPILED_PY
    assert r.metrics["validity_ok"] is True


def test_closed_form_equals_the_assembly_model() -> None:
    flex = "modes = 2\njoint_damping = 0.01" + TORQUES
    a = run_scenario(scen(flex.replace("modes = 2", "modes = 2\nmodel = \"assembly\""),
                          sim="duration = 0.1\ndt = 5e-4"))["main"]
    c = run_scenario(scen(flex, sim="duration = 0.1\ndt = 5e-4"))["main"]
    assert np.abs(a["theta"] - c["theta"]).max() <= FLEXARM_CF_ASSEMBLY_TRAJ
    assert np.abs(a["tip_x"] - c["tip_x"]).max() <= FLEXARM_CF_ASSEMBLY_TRAJ
    assert a.metrics["energy_balance_rel"] <= FLEXARM_SCENARIO_ENERGY


def test_controller_and_flexible_joint() -> None:
    """A joint PD (sampled at 1 kHz) holding a flexible-joint arm against gravity: the joint
    angles settle near the reference, the energy balance closes."""
    flex = ("modes = 2\nflexible = [1]\ntheta0 = [0.2, 0.3]\nmodal_damping_ratio = 0.05\n"
            "[[flexarm.joints]]\njoint = 1\nstiffness = 50.0\ndamping = 0.05")
    ctrl = "[[controllers]]\nrobot = \"arm\"\nkp = 20.0\nkd = 1.0\nrate_hz = 1000.0\n"
    r = run_scenario(scen(flex, sim="duration = 0.3\ndt = 5e-4", g="[0.0, -9.81, 0.0]",
                          extra=ctrl))["main"]
    assert r["motor_angle"].shape[1] == 1
    assert r.metrics["energy_balance_rel"] <= FLEXARM_SCENARIO_ENERGY
    assert np.abs(r["theta"][-1] - [0.2, 0.3]).max() < 0.1


def test_modes_cli_urdf(tmp_path) -> None:
    j = tmp_path / "m.json"
    assert cli_main(["modes", "--urdf", "two_link_flexible", "--q", "0,1.0", "--locked",
                     "--n", "4", "--json", str(j)]) == 0
    doc = json.loads(j.read_text())
    f = doc["frequencies_hz"]
    assert f == sorted(f) and len(f) == 8
    ref = frequencies(FlexArm("two_link_flexible", n_modes=4, gravity=None), [0, 1.0], n=None)
    assert np.allclose(f, np.sort(ref), rtol=1e-12)
    assert cli_main(["modes", "--urdf", "two_link_flexible", "--q", "0,1.0", "--json",
                     str(j)]) == 0
    assert len(json.loads(j.read_text())["frequencies_hz"]) == 8  # free: 10 minus 2 rigid
    assert cli_main(["modes", "--urdf", "two_link_flexible", "--q", "0,1", "--EI", "3"]) == 2
    assert cli_main(["modes", "--urdf", "two_link_flexible", "--q", "0"]) == 2
    with pytest.raises(UsageError):
        run_arm_modes(argparse.Namespace(urdf="two_link_flexible", q="a,b", length=None,
                                         E=None, rho=None, section=None, EI=None, rhoA=None,
                                         G=None, tip_mass=0.0, tip_inertia=0.0,
                                         tip_polar_inertia=0.0, bc="clamped-free", n=2,
                                         method="amm", elements=4, json=None))


def test_closed_form_body_inside_an_assembly() -> None:
    """The arm without its payload as a ClosedFormBody, the payload as a rigid body welded to
    its tip (KKT constrained dynamics), equals the closed-form arm that carries the payload as
    its tip body (same clamped-free bases: carried = "none")."""
    import dataclasses

    from flexdyn.assembly import planar

    sk = read_skeleton("two_link_flexible")
    l2 = sk.links[1]
    bare = dataclasses.replace(sk, links=(sk.links[0], dataclasses.replace(l2, tip=None)))
    g = (0.0, -9.81)
    whole = ClosedFormArm(FlexArm(sk, n_modes=2, carried="none", gravity=g,
                                  modal_damping_ratio=0.02))
    body = ClosedFormBody("arm", FlexArm(bare, n_modes=2, carried="none", gravity=g,
                                         modal_damping_ratio=0.02))
    payload = planar.RigidBody2D("payload", l2.tip.m, l2.tip.izz, g)
    asm = planar.Assembly([body, payload], [planar.Attachment("w", "weld", "arm", "tip",
                                                              "payload", (0.0, 0.0))],
                          backend="numpy")
    rng = np.random.default_rng(11)
    n = body.nv
    for _ in range(3):
        nu, nud = rng.normal(size=n) * 0.3, rng.normal(size=n)
        tau = rng.normal(size=2)
        P, J, _ = body.cf.tip_kinematics(nu, nud)
        q = np.concatenate([nu, P[-1]])
        v = np.concatenate([nud, J[-1] @ nud])
        a, _ = planar.constrained_dynamics(asm, q, v, np.concatenate([body.input_map @ tau,
                                                                       np.zeros(3)]))
        ref = whole.accelerations(nu, nud, tau)
        assert np.abs(a[:n] - ref).max() <= CLOSED_FORM_ARM_TERMS * np.abs(ref).max()


def test_samples_profile_and_payload_override(tmp_path) -> None:
    """A torque given as samples from a file (linear interpolation) equals the same sinusoid
    sampled at the step instants; payload_mass replaces the URDF's tip body (static sag with
    0.25 kg = the cantilever closed form with P = 0.25 g)."""
    t = np.arange(0.0, 0.1 + 1e-12, 5e-4)
    np.savetxt(tmp_path / "tau.txt", np.column_stack([t, 0.2 * np.sin(2 * np.pi * 3.0 * t)]))
    sim = "duration = 0.1\ndt = 5e-4"
    common = "modes = 2\n[[flexarm.torques]]\njoint = 1\n"
    a = run_scenario(scen(common + "profile = \"samples\"\nfile = \"tau.txt\"", sim=sim,
                          file=str(tmp_path / "a.toml")))["main"]
    b = run_scenario(scen(common + "profile = \"sinusoid\"\namplitude = 0.2\nfrequency = 3.0",
                          sim=sim))["main"]
    assert np.abs(a["theta"] - b["theta"]).max() <= 1e-12
    lk = read_skeleton("two_link_flexible").links[1]
    r = run_scenario(scen("modes = 4\nflexible = [1]\nanalysis = \"static\"\n"
                          "payload_mass = 0.25", g="[0.0, -9.81, 0.0]"))["main"]
    q, P, L, EI = lk.beam.rhoA * 9.81, 0.25 * 9.81, lk.length, lk.beam.EIz
    w = q * L ** 4 / (8 * EI) + P * L ** 3 / (3 * EI)
    assert abs(-r.metrics["link2_tip_deflection_m"] / w - 1) <= FLEXARM_SAG_REL
