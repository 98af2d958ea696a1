"""Closed-form minimal-coordinate model of the planar flexible arm (flexdyn/flexarm/closed_form.py)
against the assembly model of the SAME FlexArm (independent route: bodies + pin constraints +
null-space projection, flexdyn/flexarm/minimal_form.py), and the joint-rate hub rotors
(FlexArm(hub_rotors="joint"))."""

from __future__ import annotations

import numpy as np
import pytest

import flexdyn.studies.s1.runner as s1r
from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.flexarm import FlexArm, FlexArmSystem, flexible_arm_terms
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.scenario.schema import Validator
from flexdyn.sim.integrators import IntegratorSettings, integrate
from tolerances import CLOSED_FORM_ARM_TERMS, CLOSED_FORM_ARM_TRAJ, ENERGY_RK4_CLOSED_FORM


def _cfg(**kw):
    cfg = Validator("test").table({}, s1r.S1, "")
    cfg.update(kw)
    return cfg


def _random_state(arm, rng):
    nu = 0.7 * rng.normal(size=arm.n_nu)
    nu[arm.nj:arm.nj + arm.nd] *= 0.05  # modal amplitudes of a few mm at the tips
    return nu, rng.normal(size=arm.n_nu)


ARMS = {
    "link_nominal": lambda: s1r.build_arm(_cfg(hub_rotors="link"), "link_nominal"),
    "link_heavy_rotors": lambda: s1r.build_arm(_cfg(hub_rotors="joint"), "link_heavy"),
    "joint_heavy": lambda: s1r.build_arm(_cfg(), "joint_heavy"),
    "two_link_gravity_3modes": lambda: FlexArm("two_link_flexible", n_modes=3),
}


@pytest.mark.parametrize("name", list(ARMS))
def test_terms_equal_the_assembly_route(name):
    """B, H, energies at random states: the same Lagrangian, so round-off agreement."""
    arm = ARMS[name]()
    cf = ClosedFormArm(arm)
    rng = np.random.default_rng(11)
    for _ in range(4):
        nu, nud = _random_state(arm, rng)
        q, v = arm.configure(nu, nud)
        t = flexible_arm_terms(arm, q, v)
        B, H = (a.copy() for a in cf.terms(nu, nud))
        assert np.max(np.abs(B - t.B)) <= CLOSED_FORM_ARM_TERMS * np.max(np.abs(t.B))
        assert np.max(np.abs(H - t.H)) <= CLOSED_FORM_ARM_TERMS * max(1.0, np.max(np.abs(t.H)))
        T1, V1, _ = arm.energies(q, v)
        T2, V2 = cf.energies(nu, nud)
        assert abs(T2 - T1) <= CLOSED_FORM_ARM_TERMS * T1
        assert abs(V2 - V1) <= CLOSED_FORM_ARM_TERMS * max(1.0, abs(V1))
        np.testing.assert_allclose(cf.tip_deflections(nu), arm.tip_deflections(q),
                                   rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", ["link_heavy_rotors", "joint_heavy"])
def test_trajectory_equals_the_assembly_model(name):
    """2 s under the same smooth torques, RK4 1 ms on both: joint angles agree to 1e-8 rad
    (the two integrate the same ODE in different coordinates; the difference is RK4's
    coordinate-dependent truncation error)."""
    arm = ARMS[name]()
    cf = ClosedFormArm(arm)

    def tau(t):
        return np.array([0.3 * np.sin(2.0 * t), 0.02 * np.cos(3.0 * t)])

    nu0 = np.zeros(arm.n_nu)
    nu0[:arm.nj] = (0.1, 0.1)
    if arm.nm:
        nu0[arm.nj + arm.nd:] = (0.1, 0.1)
    sysm = FlexArmSystem(arm, torque=lambda t, q, v: tau(t))
    T, dt = 2.0, 1e-3
    traj = integrate(sysm, sysm.initial_state(nu0),
                     IntegratorSettings(method="rk4", dt=dt, duration=T, output_dt=0.1))
    t_out, _, ch = traj.arrays()
    # the closed-form RK4 with the torque evaluated at the stage times (as the assembly run)
    x = np.concatenate((nu0, np.zeros(arm.n_nu), [0.0, 0.0]))
    nv = arm.n_nu
    th = [x[:arm.nj].copy()]
    for k in range(round(T / dt)):
        t0 = k * dt
        k1 = np.r_[x[nv:2 * nv], cf.accelerations(x[:nv], x[nv:2 * nv], tau(t0))]
        x2 = x[:2 * nv] + 0.5 * dt * k1
        k2 = np.r_[x2[nv:], cf.accelerations(x2[:nv], x2[nv:], tau(t0 + 0.5 * dt))]
        x3 = x[:2 * nv] + 0.5 * dt * k2
        k3 = np.r_[x3[nv:], cf.accelerations(x3[:nv], x3[nv:], tau(t0 + 0.5 * dt))]
        x4 = x[:2 * nv] + dt * k3
        k4 = np.r_[x4[nv:], cf.accelerations(x4[:nv], x4[nv:], tau(t0 + dt))]
        x[:2 * nv] += dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if (k + 1) % 100 == 0:
            th.append(x[:arm.nj].copy())
    th = np.asarray(th)
    assert th.shape == ch["theta"].shape
    assert np.max(np.abs(ch["theta"])) > 0.1  # the arm moved
    assert np.max(np.abs(th - ch["theta"])) <= CLOSED_FORM_ARM_TRAJ


def test_held_torque_rk4_conserves_energy_and_counts_work():
    """rk4_step under a held torque: T + V - E0 = W_in - W_diss (with modal damping)."""
    arm = s1r.build_arm(_cfg(modal_damping_ratio=0.02), "link_nominal")
    cf = ClosedFormArm(arm)
    nv = arm.n_nu
    x = np.zeros(2 * nv + 2)
    x[:2] = 0.1
    x[nv:nv + 2] = (1.0, -2.0)
    E0 = sum(cf.energies(x[:nv], x[nv:2 * nv]))
    scale = E0
    worst = 0.0
    for k in range(2000):  # 2 s, torque changes every 1 ms (zero-order hold)
        tau = np.array([0.2 * np.sin(1e-3 * k), 0.01])
        big = cf.rk4_step(x, 2.5e-4, tau, 4)
        assert np.isfinite(big)
        E = sum(cf.energies(x[:nv], x[nv:2 * nv]))
        worst = max(worst, abs(E - E0 - x[2 * nv] + x[2 * nv + 1]))
        scale = max(scale, abs(x[2 * nv]), abs(x[2 * nv + 1]))
    assert x[2 * nv + 1] > 0.0  # damping dissipated something
    assert worst <= ENERGY_RK4_CLOSED_FORM * scale


def test_joint_rate_rotor_is_a_change_of_the_hub_inertia_only():
    """hub_rotors="joint" moves Jeq2 from link 2's frame angle alpha2 = theta1 + phi1'(L)
    delta1 + theta2 onto theta2 alone: B_joint - B_link = J (e2 e2^T - g g^T), g the constant
    angle row of alpha2; H unchanged (constant angle rows carry no velocity terms)."""
    cl = ClosedFormArm(s1r.build_arm(_cfg(hub_rotors="link"), "link_nominal"))
    aj = s1r.build_arm(_cfg(hub_rotors="joint"), "link_nominal")
    cj = ClosedFormArm(aj)
    J = aj.skeleton.links[1].hub.izz
    assert aj.rotor_J[1] == J and aj.rotor_J[0] == aj.skeleton.links[0].hub.izz
    g = np.zeros(aj.n_nu)
    g[0] = g[1] = 1.0
    g[2:4] = aj.bases[0].shapes(np.array([aj.skeleton.links[0].length]), "v", 1)[0]
    e2 = np.zeros(aj.n_nu)
    e2[1] = 1.0
    rng = np.random.default_rng(3)
    nu, nud = _random_state(aj, rng)
    Bl, Hl = (a.copy() for a in cl.terms(nu, nud))
    Bj, Hj = (a.copy() for a in cj.terms(nu, nud))
    np.testing.assert_allclose(Bj - Bl, J * (np.outer(e2, e2) - np.outer(g, g)), rtol=0,
                               atol=CLOSED_FORM_ARM_TERMS * np.max(np.abs(Bl)))
    np.testing.assert_allclose(Hj, Hl, rtol=0, atol=CLOSED_FORM_ARM_TERMS * np.max(np.abs(Hl)))
    # joint-2 high-frequency inertia 1 / (B^-1)_22: the reason for the option (module doc)
    z = np.zeros(aj.n_nu)
    Bl0 = cl.mass(np.r_[0.1, 0.1, 0, 0, 0, 0] + z).copy()
    Bj0 = cj.mass(np.r_[0.1, 0.1, 0, 0, 0, 0] + z).copy()
    assert 1.0 / np.linalg.inv(Bl0)[1, 1] < 1e-4 < J / 2 < 1.0 / np.linalg.inv(Bj0)[1, 1]


def test_bad_input():
    arm = ARMS["link_nominal"]()
    cf = ClosedFormArm(arm)
    with pytest.raises(ShapeError):
        cf.terms(np.zeros(3), np.zeros(6))
    with pytest.raises(ShapeError):
        cf.rk4_step(np.zeros(5), 1e-3, np.zeros(2))
    with pytest.raises(NonPhysicalError):
        ClosedFormArm("not an arm")  # type: ignore[arg-type]
    with pytest.raises(NonPhysicalError):
        FlexArm("s1_arm", hub_rotors="motor")
