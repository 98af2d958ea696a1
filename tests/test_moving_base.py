"""Moving bases: pitch libration of an orbiting platform, a free-floating platform's momentum,
the closed-form pitch change of a pinned link, the generalised Jacobian, the Jacobi integral."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flexdyn.assembly import planar
from flexdyn.assembly.platform import Platform2D, libration_period, orbit_rate, pitch_stiffness
from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm import FlexArm, FlexArmSystem, FlexibleJoint, read_skeleton
from flexdyn.flexarm.minimal_form import velocity_map
from flexdyn.flexarm.moving_base import generalized_jacobian, momentum, zero_momentum_rates
from flexdyn.flexarm.skeleton import RigidPart
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.sim.metrics import energy_balance_rel
from helpers import REPO
from tolerances import (
    CLOHESSY_WILTSHIRE_REL,
    FREE_BASE_MOMENTUM_REL,
    GENERALIZED_JACOBIAN_FD_REL,
    JACOBI_INTEGRAL_REL,
    LIBRATION_PERIOD_REL,
    PINNED_LINK_PITCH_REL,
)

TWO = REPO / "urdf" / "two_link_flexible.urdf"
# an S2-like platform (SEEDS.md S2: 240,120 kg, I = 2.67e8 kg m^2 about the orbit normal, a long
# slender body: I_t = I_p, I_a two orders smaller; orbit period 6000 s)
S2_MASS, S2_IP, S2_IA = 240120.0, 2.67e8, 2.67e6
N_S2 = orbit_rate(6000.0)


def _platform_alone(theta0: float, duration: float, dt: float):
    pl = Platform2D(S2_MASS, S2_IA, S2_IP, S2_IP, orbit_rate=N_S2)
    system = planar.AssemblySystem(planar.Assembly([pl], []))
    tr = integrate(system, np.array([theta0, 0.0, 0.0, 0.0]),
                   IntegratorSettings(method="rk4", dt=dt, duration=duration))
    return np.asarray(tr.t), np.asarray(tr.channels["q"])[:, 0]


def _zero_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    k = np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)
    # cubic through four samples around each sign change, root by Newton from the linear guess
    out = []
    for i in k:
        j = slice(max(i - 1, 0), i + 3)
        c = np.polyfit(t[j] - t[i], y[j], 3)
        s = -y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
        for _ in range(20):
            s -= np.polyval(c, s) / np.polyval(np.polyder(c), s)
        out.append(t[i] + s)
    return np.asarray(out)


@pytest.mark.parametrize("theta0_deg", [5.0, 30.0])
def test_libration_period_elliptic(theta0_deg):
    th0 = math.radians(theta0_deg)
    T_exact = libration_period(N_S2, S2_IA, S2_IP, S2_IP, th0)
    t, th = _platform_alone(th0, 2 * 6000.0, 12.0)  # the platform alone over two orbits
    zc = _zero_crossings(t, th)
    assert zc.size >= 5
    T_sim = 2.0 * (zc[-1] - zc[0]) / (zc.size - 1)
    assert abs(T_sim / T_exact - 1.0) <= LIBRATION_PERIOD_REL
    # the amplitude correction is resolved: the small-angle period is off by more at 30 deg
    T_small = 2.0 * math.pi / math.sqrt(pitch_stiffness(N_S2, S2_IA, S2_IP, S2_IP))
    if theta0_deg == 30.0:
        assert abs(T_small / T_sim - 1.0) > 20 * LIBRATION_PERIOD_REL


def test_long_axis_along_velocity_is_unstable():
    pl = Platform2D(S2_MASS, S2_IA, S2_IP, S2_IP, orbit_rate=N_S2)
    system = planar.AssemblySystem(planar.Assembly([pl], []))
    x_eq = np.array([0.5 * math.pi, 0.0, 0.0, 0.0])
    assert np.max(np.abs(system.rhs(0.0, x_eq)[:2])) < 1e-18  # an equilibrium
    h = 1e-6
    A = np.empty((2, 2))
    for c in range(2):
        dx = np.zeros(4)
        dx[c] = h
        A[:, c] = (system.rhs(0.0, x_eq + dx) - system.rhs(0.0, x_eq - dx))[:2] / (2 * h)
    lam = np.linalg.eigvals(A)
    sigma = N_S2 * math.sqrt(3 * (S2_IP - S2_IA) / S2_IP)
    assert np.max(np.abs(lam.imag)) == 0.0
    assert lam.real.max() == pytest.approx(sigma, rel=1e-6)
    # the radial attitude is stable: purely imaginary pair
    A0 = np.empty((2, 2))
    x0 = np.zeros(4)
    for c in range(2):
        dx = np.zeros(4)
        dx[c] = h
        A0[:, c] = (system.rhs(0.0, x0 + dx) - system.rhs(0.0, x0 - dx))[:2] / (2 * h)
    assert np.max(np.linalg.eigvals(A0).real) < 1e-12 * sigma
    # and a small perturbation of the along-velocity attitude grows
    t, th = _platform_alone(0.5 * math.pi + 1e-4, 3000.0, 10.0)
    dev = np.abs(th - 0.5 * math.pi)
    assert dev[-1] > 50 * dev[0]
    assert dev[-1] == pytest.approx(1e-4 * math.cosh(sigma * 3000.0), rel=1e-3)


def test_translating_platform_follows_clohessy_wiltshire():
    """The centre of mass of a translating platform in orbit against the closed-form solution of
    Hill's equations (Clohessy & Wiltshire 1960) over one orbit; the pitch keeps librating."""
    n = N_S2
    pl = Platform2D(S2_MASS, S2_IA, S2_IP, S2_IP, orbit_rate=n, translation=True)
    system = planar.AssemblySystem(planar.Assembly([pl], []))
    x0, y0, xd0, yd0 = 10.0, -5.0, 0.02, -0.03
    tr = integrate(system, np.array([x0, y0, 0.1, xd0, yd0, 0.0, 0.0, 0.0]),
                   IntegratorSettings(method="rk4", dt=10.0, duration=6000.0, output_dt=100.0))
    t = np.asarray(tr.t)
    q = np.asarray(tr.channels["q"])
    c, s_ = np.cos(n * t), np.sin(n * t)
    x = (4 - 3 * c) * x0 + s_ / n * xd0 + 2 / n * (1 - c) * yd0
    y = 6 * (s_ - n * t) * x0 + y0 - 2 / n * (1 - c) * xd0 + (4 * s_ - 3 * n * t) / n * yd0
    assert np.max(np.abs(q[:, 0] - x)) <= CLOHESSY_WILTSHIRE_REL * np.max(np.abs(x))
    assert np.max(np.abs(q[:, 1] - y)) <= CLOHESSY_WILTSHIRE_REL * np.max(np.abs(y))
    ch = {k: np.asarray(tr.channels[k]) for k in ("kinetic_energy", "potential_energy",
                                                   "work_in", "work_diss")}
    assert energy_balance_rel(*ch.values()) <= JACOBI_INTEGRAL_REL


def _manoeuvre(amplitude: tuple[float, float], duration: float = 1.0):
    a = np.asarray(amplitude, float)

    def torque(t, q, v):
        return a * math.sin(2 * math.pi * min(t, duration) / duration)
    return torque


def _relative_angular_momentum(arm: FlexArm, q: np.ndarray, v: np.ndarray) -> float:
    """Angular momentum about the centre of mass with the platform held still (base rates 0)."""
    nud = arm.S @ v
    nud[arm.n_nu - arm.nb:] = 0.0
    return momentum(arm, q, velocity_map(arm, q) @ nud).angular_com


@pytest.mark.parametrize("flexible, elastic_joint", [([], False), (None, False), ([1], True)],
                         ids=["rigid", "flexible", "elastic-joint"])
def test_free_floating_momentum_conserved(flexible, elastic_joint):
    pl = Platform2D(5.0, 0.1, 0.4, 0.5, translation=True)
    sk = dataclasses.replace(read_skeleton(TWO), base=(0.3, 0.1, 0.2))
    joints = [FlexibleJoint(50.0, motor_inertia=1e-4, gear_ratio=10.0), None] \
        if elastic_joint else None
    arm = FlexArm(sk, flexible=flexible, n_modes=2, gravity=None, platform=pl, joints=joints)
    system = FlexArmSystem(arm, torque=_manoeuvre((0.6, -0.2), 0.5))
    nu0 = np.r_[0.3, 0.5, np.zeros(arm.n_nu - 2)]
    if arm.nm:
        nu0[arm.nj + arm.nd] = 0.3  # the motor at the link angle: the spring relaxed
    x0 = system.initial_state(nu0)
    tr = integrate(system, x0, IntegratorSettings(method="rk4", dt=1e-3, duration=0.6,
                                                  output_dt=0.01))
    mo = np.asarray(tr.channels["momentum"])
    q, v = np.asarray(tr.channels["q"]), np.asarray(tr.channels["v"])
    L_rel = max(abs(_relative_angular_momentum(arm, qk, vk)) for qk, vk in zip(q, v, strict=True))
    assert L_rel > 0.05  # the arm really moves relative to the platform
    assert np.max(np.abs(mo[:, 2])) <= FREE_BASE_MOMENTUM_REL * L_rel
    # linear momentum, against the arm's linear momentum relative to the platform
    p_rel = 0.0
    for qk, vk in zip(q, v, strict=True):
        nud = arm.S @ vk
        nud[arm.n_nu - arm.nb:] = 0.0
        p_rel = max(p_rel, float(np.linalg.norm(momentum(arm, qk, velocity_map(arm, qk) @ nud)
                                                .linear)))
    assert np.max(np.abs(mo[:, :2])) <= FREE_BASE_MOMENTUM_REL * p_rel
    # the platform did react (the base is not accidentally fixed)
    assert np.ptp(np.asarray(tr.channels["pitch"])) > 1e-2


def test_pinned_link_pitch_change_closed_form():
    """One rigid link pinned at the platform's centre of mass: zero angular momentum about the
    system's centre of mass gives (I_p + I_c + mu d^2) phi' = -(I_c + mu d^2) theta' (mu the
    reduced mass m_p m_l / (m_p + m_l), d the link's centre-of-mass distance from the pin,
    I_c its centroidal inertia), so dphi = -(I_c + mu d^2) dtheta / (I_p + I_c + mu d^2)."""
    two = read_skeleton(TWO)
    link = dataclasses.replace(two.links[0], hub=None, tip=RigidPart("tool", 0.5, 2e-3))
    sk = dataclasses.replace(two, base=(0.0, 0.0, 0.0), links=(link,))
    mp, Ip = 3.0, 0.2
    arm = FlexArm(sk, flexible=[], gravity=None,
                  platform=Platform2D(mp, 0.05, 0.15, Ip, translation=True))
    system = FlexArmSystem(arm, torque=lambda t, q, v: np.array(
        [0.3 * math.sin(2 * math.pi * min(t, 0.8) / 0.8)]))
    x0 = system.initial_state(np.zeros(arm.n_nu))
    tr = integrate(system, x0, IntegratorSettings(method="rk4", dt=5e-3, duration=1.0,
                                                  output_dt=0.05))
    th = np.asarray(tr.channels["theta"])[:, 0]
    phi = np.asarray(tr.channels["pitch"])
    ml = link.m + 0.5
    d = (link.m * link.com_x + 0.5 * link.length) / ml
    Ic = link.izz + link.m * (link.com_x - d) ** 2 + 2e-3 + 0.5 * (link.length - d) ** 2
    mu = mp * ml / (mp + ml)
    ratio = -(Ic + mu * d * d) / (Ip + Ic + mu * d * d)
    assert abs(th[-1] - th[0]) > 0.3
    expected = ratio * (th - th[0])
    assert np.max(np.abs(phi - phi[0] - expected)) <= PINNED_LINK_PITCH_REL * abs(expected[-1])
    # a platform whose centre of mass is held (pitch only) turns by -(I_c + m_l d^2)/(...)
    arm_p = FlexArm(sk, flexible=[], gravity=None, platform=Platform2D(mp, 0.05, 0.15, Ip))
    sys_p = FlexArmSystem(arm_p, torque=system.torque)
    tr_p = integrate(sys_p, sys_p.initial_state(np.zeros(arm_p.n_nu)),
                     IntegratorSettings(method="rk4", dt=5e-3, duration=1.0, output_dt=0.05))
    th_p = np.asarray(tr_p.channels["theta"])[:, 0]
    ratio_p = -(Ic + ml * d * d) / (Ip + Ic + ml * d * d)
    assert np.max(np.abs(np.asarray(tr_p.channels["pitch"]) - ratio_p * th_p)) <= (
        PINNED_LINK_PITCH_REL * abs(ratio_p * th_p[-1]))


@pytest.mark.parametrize("flexible", [[], None], ids=["rigid", "flexible"])
def test_generalized_jacobian_against_simulated_tip(flexible):
    pl = Platform2D(5.0, 0.1, 0.4, 0.5, translation=True)
    sk = dataclasses.replace(read_skeleton(TWO), base=(0.3, 0.1, 0.2))
    arm = FlexArm(sk, flexible=flexible, n_modes=2, gravity=None, platform=pl)
    system = FlexArmSystem(arm, torque=_manoeuvre((0.2, -0.05), 0.4))
    nu0 = np.r_[0.4, 0.7, np.zeros(arm.n_nu - 2)]
    q0, _ = arm.configure(nu0)
    nr = arm.n_nu - arm.nb
    rdot = np.zeros(nr)
    rdot[:2] = (1.0, -1.5)
    x0 = system.initial_state(nu0, zero_momentum_rates(arm, q0, rdot))
    assert np.max(np.abs(np.asarray(system.outputs(0.0, x0)["momentum"]))) < 1e-14
    dt = 1e-4
    tr = integrate(system, x0, IntegratorSettings(method="rk4", dt=dt, duration=0.04))
    q, v = np.asarray(tr.channels["q"]), np.asarray(tr.channels["v"])
    b = arm.body(arm.nj - 1)
    s = arm.asm.slices[b.name]
    tip = np.array([b.point_pose(qk[s], "tip") for qk in q])
    fd = (tip[2:] - tip[:-2]) / (2 * dt)  # central differences of the simulated tip pose
    pred = np.array([generalized_jacobian(arm, q[k]) @ (arm.S @ v[k])[:nr]
                     for k in range(1, len(q) - 1)])
    scale = np.max(np.abs(pred), axis=0)
    assert np.all(scale > 1e-2)
    err = np.max(np.abs(fd - pred), axis=0) / scale
    assert np.all(err <= GENERALIZED_JACOBIAN_FD_REL)
    # the fixed-base Jacobian (platform held) is measurably different
    J_fixed = np.zeros((3, arm.nv))
    k = len(q) // 2
    J_fixed[:, s] = b.point_jacobian(q[k][s], "tip")
    nud = arm.S @ v[k]
    nud[nr:] = 0.0
    fixed = J_fixed @ velocity_map(arm, q[k]) @ nud
    assert np.max(np.abs(fixed - pred[k - 1]) / scale) > 100 * GENERALIZED_JACOBIAN_FD_REL


def test_generalized_jacobian_refuses_orbit_and_fixed_base():
    with pytest.raises(NonPhysicalError):
        arm = FlexArm(TWO, flexible=[], gravity=None,
                      platform=Platform2D(5.0, 0.1, 0.4, 0.5, orbit_rate=1e-3))
        generalized_jacobian(arm, arm.configure(np.zeros(arm.n_nu))[0])
    arm = FlexArm(TWO, flexible=[], gravity=None)
    with pytest.raises(NonPhysicalError):
        generalized_jacobian(arm, arm.configure(np.zeros(arm.n_nu))[0])


def _orbiting_arm(base_moment=None, flexible=None, orbital_terms=True):
    # orbit rate chosen fast (1 rad/s) so that the gravity-gradient potential is a large share
    # of the energy over the 2 s run of this small arm; the bookkeeping does not depend on n
    pl = Platform2D(20.0, 0.1, 0.4, 0.5, orbit_rate=1.0, points={})
    sk = dataclasses.replace(read_skeleton(TWO), base=(0.3, 0.0, 0.0))
    arm = FlexArm(sk, flexible=flexible, n_modes=2, gravity=None, platform=pl,
                  orbital_terms=orbital_terms)
    system = FlexArmSystem(arm, base_moment=base_moment)
    nu = np.zeros(arm.n_nu)
    nu[:2] = (0.4, -0.6)
    if arm.nd:
        nu[arm.nj] = 0.003  # a first-mode deflection of link 1
    nu[-1] = 0.3  # pitch
    nud = np.zeros(arm.n_nu)
    nud[:2] = (1.0, -1.5)
    return arm, system, system.initial_state(nu, nud)


def test_jacobi_integral_orbiting_flexible_arm():
    arm, system, x0 = _orbiting_arm()
    tr = integrate(system, x0, IntegratorSettings(method="rk4", dt=1e-3, duration=0.4,
                                                  output_dt=0.02))
    ch = {k: np.asarray(tr.channels[k]) for k in ("kinetic_energy", "potential_energy",
                                                   "work_in", "work_diss", "pitch", "q")}
    rel = energy_balance_rel(ch["kinetic_energy"], ch["potential_energy"], ch["work_in"],
                             ch["work_diss"])
    assert rel <= JACOBI_INTEGRAL_REL
    # each potential is needed: without the platform's gravity gradient, or without the arm's
    # tidal + centrifugal potential, the balance fails by far
    gg = np.array([arm.platform.potential_energy(qk[arm.base_idx]) for qk in ch["q"]])
    plain = [_plain(arm, i) for i in range(arm.nj)]
    sl = [arm.asm.slices[name] for name in arm.link_names]
    tidal = np.array([sum(plain[i].potential_energy(qk[sl[i]])
                          - arm.body(i).potential_energy(qk[sl[i]]) for i in range(arm.nj))
                      for qk in ch["q"]])
    assert np.ptp(tidal) > 0.0
    for V in (ch["potential_energy"] - gg, ch["potential_energy"] + tidal):
        bad = energy_balance_rel(ch["kinetic_energy"], V, ch["work_in"], ch["work_diss"])
        assert bad > 100 * JACOBI_INTEGRAL_REL
    assert np.ptp(ch["pitch"]) > 0.02


def _plain(body_arm, i):
    """Link i of the same arm without the orbital field on it."""
    arm0, _, _ = _orbiting_arm(flexible=list(body_arm.flexible), orbital_terms=False)
    return arm0.body(i)


def test_orbital_field_on_links():
    """Hill's field on the links: the force is minus the gradient of the potential plus a
    Coriolis part that does no work; a flexible link at zero deflection feels what the rigid
    link of the same rod, hub and tip feels (closed form from its mass and anisotropy)."""
    arm, _, _ = _orbiting_arm()
    rigid, _, _ = _orbiting_arm(flexible=[])
    rng = np.random.default_rng(7)
    h = 1e-6
    for body_arm in (arm, rigid):
        for i in range(2):
            b, b0 = body_arm.body(i), _plain(body_arm, i)
            q = rng.normal(size=b.nv) * np.r_[0.5, 0.5, 1.0, 0.01 * np.ones(b.nv - 3)]
            v = rng.normal(size=b.nv)
            z = np.zeros(b.nv)

            def V_orb(qq, b=b, b0=b0):
                return b.potential_energy(qq) - b0.potential_energy(qq)
            grad = np.array([(V_orb(q + h * e) - V_orb(q - h * e)) / (2 * h)
                             for e in np.eye(b.nv)])
            Q0 = b0.bias(q, z) - b.bias(q, z)  # the orbital generalised force at rest
            Qv = b0.bias(q, v) - b.bias(q, v)
            assert np.max(np.abs(Q0 + grad)) <= 1e-6 * np.max(np.abs(Q0))
            cor = Qv - Q0
            assert np.max(np.abs(cor)) > 0.0
            assert abs(v @ cor) <= 1e-12 * np.linalg.norm(v) * np.linalg.norm(cor)
    # zero deflection: the flexible and the rigid arm feel the same orbital potential
    nu = np.zeros(arm.n_nu)
    nu[:2] = (0.7, -1.1)
    nu[-1] = 0.4
    qf, _ = arm.configure(nu)
    qr, _ = rigid.configure(np.r_[nu[:2], nu[-1]])
    Vf, Vr = (sum(a.body(i).potential_energy(qq[a.asm.slices[a.link_names[i]]])
                  - _plain(a, i).potential_energy(qq[a.asm.slices[a.link_names[i]]])
                  for i in range(2)) for a, qq in ((arm, qf), (rigid, qr)))
    assert abs(Vf) > 1e-3
    assert Vf == pytest.approx(Vr, rel=1e-12)


def test_pitch_moment_input_books_its_work():
    arm, system, x0 = _orbiting_arm(base_moment=lambda t, q, v: 0.2 * math.sin(3 * t),
                                    flexible=[], orbital_terms=False)
    tr = integrate(system, x0, IntegratorSettings(method="rk4", dt=2e-3, duration=1.0,
                                                  output_dt=0.01))
    ch = {k: np.asarray(tr.channels[k]) for k in ("kinetic_energy", "potential_energy",
                                                   "work_in", "work_diss", "base_moment")}
    assert np.max(np.abs(ch["work_in"])) > 1e-3
    assert np.max(np.abs(ch["base_moment"])) == pytest.approx(0.2, rel=1e-2)
    assert energy_balance_rel(*(ch[k] for k in ("kinetic_energy", "potential_energy",
                                                "work_in", "work_diss"))) <= JACOBI_INTEGRAL_REL
    with pytest.raises(NonPhysicalError):
        FlexArmSystem(FlexArm(TWO, gravity=None), base_moment=lambda t, q, v: 0.0)


def test_closed_form_model_refuses_a_platform():
    from flexdyn.flexarm.closed_form import ClosedFormArm

    with pytest.raises(NonPhysicalError):
        ClosedFormArm(FlexArm(TWO, gravity=None, platform=Platform2D(5.0, 0.1, 0.4, 0.5)))


def test_fixed_base_unchanged_by_the_platform_option():
    """A platform that is infinitely heavy is the ground: with a huge mass and inertia the
    arm's accelerations approach the fixed-base ones."""
    fixed = FlexArm(TWO, n_modes=2, gravity=None)
    big = FlexArm(TWO, n_modes=2, gravity=None,
                  platform=Platform2D(1e12, 1e12, 1e12, 1e12, translation=True))
    rng = np.random.default_rng(3)
    nu = np.r_[rng.uniform(-1, 1, 2), 0.01 * rng.normal(size=fixed.nd)]
    nud = rng.normal(size=fixed.n_nu)
    tau = np.array([0.1, -0.05])
    from flexdyn.flexarm import nu_accelerations

    a_fixed = nu_accelerations(fixed, *fixed.configure(nu, nud), tau)
    qb, vb = big.configure(np.r_[nu, 0.0, 0.0, 0.0], np.r_[nud, 0.0, 0.0, 0.0])
    a_big = nu_accelerations(big, qb, vb, tau)
    assert np.allclose(a_big[:fixed.n_nu], a_fixed, rtol=1e-8, atol=1e-9)
    assert np.max(np.abs(a_big[fixed.n_nu:])) < 1e-9


_BASE_SCENARIO = """
[scenario]
name = "orbiting-arm"
kind = "flexarm"

[world]
gravity = [0.0, 0.0, 0.0]

[flexarm]
urdf = "two_link_flexible"
modes = 2
model = "assembly"
thetadot0 = [1.0, -1.5]

[base]
{base}

[simulation]
integrator = "rk4"
dt = 1e-3
duration = 0.1
output_dt = 0.01
"""


def test_base_table_runs_orbit_and_free():
    from flexdyn.scenario.loader import loads_scenario

    orbit = loads_scenario(_BASE_SCENARIO.format(base="""kind = "orbit"
mass = 20.0
inertia_axial = 0.1
inertia_transverse = 0.4
inertia_pitch = 0.5
orbit_rate = 1.0
orbital_terms = true
pitch0 = 0.3"""))
    res = orbit.run()["main"]
    assert res.metrics["energy_balance_rel"] <= JACOBI_INTEGRAL_REL
    assert res["pitch"][0] == pytest.approx(0.3)
    assert abs(res.metrics["pitch_final_rad"] - 0.3) > 1e-3
    free = loads_scenario(_BASE_SCENARIO.format(base="""kind = "free"
mass = 5.0
inertia_axial = 0.1
inertia_transverse = 0.4
inertia_pitch = 0.5"""))
    res = free.run()["main"]
    assert res.metrics["momentum_com_max"] <= 1e-12
    assert res.metrics["pitch_max_rad"] > 1e-3


@pytest.mark.parametrize("base, key", [
    ('kind = "orbit"\nmass = 1.0\ninertia_axial = 0.1\ninertia_transverse = 0.2\n'
     'inertia_pitch = 0.3', "base.orbit_period"),
    ('kind = "free"\nmass = 1.0\ninertia_axial = 0.1\ninertia_transverse = 0.2',
     "base.inertia_pitch"),
    ('kind = "free"\nmass = 1.0\ninertia_axial = 0.1\ninertia_transverse = 0.2\n'
     'inertia_pitch = 0.3\norbit_rate = 0.001', "base.orbit_rate"),
    ('kind = "fixed"\nmass = 1.0', "base.mass"),
    ('kind = "orbit"\nmass = -1.0', "base.mass"),
])
def test_base_table_errors_name_the_key(base, key):
    from flexdyn.errors import ScenarioError
    from flexdyn.scenario.loader import loads_scenario

    with pytest.raises(ScenarioError) as info:
        loads_scenario(_BASE_SCENARIO.format(base=base)).run()
    assert info.value.key == key
