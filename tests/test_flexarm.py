"""Flexible-link / flexible-joint serial arms: rigid limit vs Pinocchio,
AMM vs FEM frequencies, passive energy balance, S1-form identities, alternate model."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from flexdyn.assembly import linear, planar
from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm import (
    FlexArm,
    FlexArmSystem,
    FlexibleJoint,
    fast_model,
    frequencies,
    nu_accelerations,
    read_skeleton,
    s1_terms,
    slow_model,
)
from flexdyn.rigid import forward_dynamics, load_arm, mass_matrix
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.sim.result import energy_balance_rel
from helpers import REPO
from tolerances import (
    FLEXARM_AMM_FEM_REL,
    FLEXARM_ENERGY,
    FLEXARM_FD_FREQ_REL,
    FLEXARM_S1_IDENTITY,
    STIFF_RIGID_LIMIT,
)

TWO = REPO / "urdf" / "two_link_flexible.urdf"
S1 = REPO / "urdf" / "s1_arm.urdf"


def _random_state(arm: FlexArm, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    nu = np.concatenate([rng.uniform(-np.pi, np.pi, arm.nj), 0.02 * rng.normal(size=arm.nd),
                         rng.uniform(-1, 1, arm.nm)])
    return arm.configure(nu, rng.normal(size=arm.n_nu))


def test_skeleton_reads_urdf_data():
    sk = read_skeleton(S1)
    l1, l2 = sk.links
    assert (l1.length, l2.length) == (0.201, 0.201)
    assert l1.m == pytest.approx(0.15268, rel=1e-12) and l2.m == pytest.approx(0.0535, rel=1e-12)
    assert l1.hub.izz == pytest.approx(0.17043) and l2.hub.izz == pytest.approx(0.0064387)
    assert l2.tip.m == pytest.approx(0.145) and l1.tip is None
    assert l1.is_uniform_rod and l2.is_uniform_rod
    # Jarm of Table 4 ~ the rod about its joint (documented mapping): within 1 %
    assert l1.m * 0.201**2 / 3 == pytest.approx(0.002035, rel=0.011)
    assert l2.m * 0.201**2 / 3 == pytest.approx(0.0007204, rel=1e-3)
    with pytest.raises(NonPhysicalError):
        FlexArm(sk, method="bem")


@pytest.mark.parametrize("joints", ["rigid", "flexible"])
def test_s1_identities(rng, joints):
    """B SPD; B nuddot + H + K nu + D nudot = E tau reproduces the KKT accelerations."""
    jt = None if joints == "rigid" else [FlexibleJoint(22.0, 0.3, None, 100.0, 4.0),
                                         FlexibleJoint(2.5, 0.1, None, 50.0, 1.5)]
    arm = FlexArm(S1, n_modes=2, gravity=(0.0, -9.81), modal_damping_ratio=0.01,
                  joint_damping=0.2, joints=jt)
    for _ in range(5):
        q, v = _random_state(arm, rng)
        tau = rng.normal(size=arm.nj)
        t = s1_terms(arm, q, v)
        assert np.allclose(t.B, t.B.T, rtol=0, atol=1e-14 * np.abs(t.B).max())
        assert np.linalg.eigvalsh(t.B).min() > 0
        a, _ = arm.accelerations(q, v, tau)
        nudd = nu_accelerations(arm, q, v, tau)
        scale = max(1.0, float(np.abs(a).max()))
        assert np.abs(t.T @ nudd + t.a0 - a).max() < FLEXARM_S1_IDENTITY * scale
        assert np.abs(arm.S @ a - nudd).max() < FLEXARM_S1_IDENTITY * scale
        assert np.abs(planar.constraints(arm.asm, q)[1] @ t.T).max() < 1e-12  # A T = 0


def test_slow_fast_models_and_alternate(rng):
    arm = FlexArm(TWO, n_modes=3, gravity=None)
    th = np.array([0.3, 1.1])
    sm = slow_model(arm, th)
    q, v = arm.configure(np.concatenate([th, np.zeros(arm.nd)]))
    B = s1_terms(arm, q, v).B
    # block-inversion identity: (B11 - B12 B22^-1 B21)^-1 = B_theta,theta
    assert np.abs(sm.B_r - B[:2, :2]).max() < 1e-10 * np.abs(B[:2, :2]).max()
    # fast model frequencies = joints-free frequencies (FD linearisation of the S1 form) and
    # = the assembly's own linearisation (flexdyn.assembly.linear, all coordinates)
    ff = fast_model(arm, th).frequencies_hz
    fr = frequencies(arm, th, "free", n=None)
    assert np.abs(fr[:2]).max() < 1e-3  # two planar rigid-body modes
    assert np.allclose(fr[2:], ff, rtol=FLEXARM_FD_FREQ_REL)
    lm = linear.linearize(arm.asm, q, np.zeros(arm.nv), locked=())
    fl = lm.frequencies_hz
    assert np.allclose(fl[-arm.nd:], ff, rtol=FLEXARM_FD_FREQ_REL)
    # alternate model: B differs exactly in the theta-delta blocks, the rest is the same
    alt = FlexArm(TWO, n_modes=3, gravity=None, coupling="alternate")
    q, v = _random_state(arm, rng)
    tau = rng.normal(size=2)
    t = s1_terms(arm, q, v)
    Balt = t.B.copy()
    Balt[:2, 2:] = 0.0
    Balt[2:, :2] = 0.0
    nudd_alt = nu_accelerations(alt, q, v, tau)
    assert np.allclose(Balt @ nudd_alt, t.E @ tau + t.rhs, rtol=0, atol=1e-10 * np.abs(t.rhs).max())
    nudd = nu_accelerations(arm, q, v, tau)
    assert np.abs(nudd_alt - nudd).max() > 1e-3 * np.abs(nudd).max()  # coupling matters
    sys_alt = FlexArmSystem(alt, lambda t_, q_, v_: tau)
    x = np.concatenate([q, v, [0, 0]])
    a_alt = sys_alt.rhs(0.0, x)[arm.nv:2 * arm.nv]
    assert np.allclose(arm.S @ a_alt, nudd_alt, rtol=1e-10, atol=1e-10)


def test_amm_vs_fem_configuration_dependent_frequencies():
    amm = FlexArm(TWO, n_modes=3, gravity=None, method="amm")
    fem = FlexArm(TWO, n_modes=3, gravity=None, method="fem", n_elements=8)
    f_all = []
    for th in ([0.0, 0.0], [0.0, 1.0], [0.0, 2.0], [0.5, -2.5]):
        fa, ff = frequencies(amm, th), frequencies(fem, th)
        assert fa.shape == (4,)
        assert np.abs(fa / ff - 1).max() < FLEXARM_AMM_FEM_REL
        f_all.append(fa)
    f_all = np.array(f_all)
    # configuration dependence is far larger than the tolerance (mode 2: 6.9 -> 4.4 Hz)
    assert (f_all[:, 1].max() / f_all[:, 1].min() - 1) > 10 * FLEXARM_AMM_FEM_REL


def test_rigid_limit_matches_pinocchio():
    """EI x 1e6 (modal damping ratio 0.5 on the stiff modes so that Radau can step over
    their transients; it acts only on the ~1e-8 elastic motion), gravity on, 2 s of torques."""
    arm = FlexArm(TWO, n_modes=2, stiffness_scale=1e6, gravity=(0.0, -9.81),
                  modal_damping_ratio=0.5)

    def torque(t, q=None, v=None):
        return np.array([0.8 * np.sin(2 * t) + 1.0, 0.3 * np.cos(3 * t)])

    sysm = FlexArmSystem(arm, torque)
    x0 = sysm.initial_state(np.r_[0.2, -0.4, np.zeros(arm.nd)],
                            np.r_[0.5, -0.3, np.zeros(arm.nd)])
    tr = integrate(sysm, x0, IntegratorSettings(method="adaptive", solver="Radau", rtol=1e-10,
                                                atol=1e-12, duration=2.0, dt=0.5))
    t, _, ch = tr.arrays()
    rig = load_arm(TWO, gravity=(0.0, -9.81, 0.0))
    d = rig.create_data()
    sol = solve_ivp(lambda tt, y: np.r_[y[2:], forward_dynamics(rig, d, y[:2], y[2:],
                                                                  torque(tt))],
                    (0, 2), [0.2, -0.4, 0.5, -0.3], method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=t)
    err = np.abs(ch["theta"] - sol.y[:2].T).max()
    assert np.abs(sol.y[:2, -1] - sol.y[:2, 0]).max() > 0.1  # the arm really moved
    assert err < STIFF_RIGID_LIMIT


def _passive(zeta: float, jd: float, duration: float) -> tuple[float, float, float]:
    arm = FlexArm(TWO, n_modes=2, gravity=None, modal_damping_ratio=zeta, joint_damping=jd)
    s = FlexArmSystem(arm)
    x0 = s.initial_state(np.r_[0.0, 0.5, np.zeros(arm.nd)], np.r_[2.0, -3.0, np.zeros(arm.nd)])
    tr = integrate(s, x0, IntegratorSettings(method="rk4", dt=1e-3, duration=duration,
                                             output_dt=0.01))
    _, _, ch = tr.arrays()
    eb = energy_balance_rel(ch["kinetic_energy"], ch["potential_energy"], ch["work_in"],
                            ch["work_diss"])
    return eb, float(ch["work_diss"][-1]), float(ch["kinetic_energy"][0])


def test_passive_energy_undamped_10s():
    """Horizontal plane, initial joint rates (2, -3) rad/s, RK4 1 ms (highest kept mode 81 Hz:
    omega h = 0.51), 10 s."""
    eb, wd, _ = _passive(0.0, 0.0, 10.0)
    assert wd == 0.0
    assert eb < FLEXARM_ENERGY


def test_passive_energy_damped():
    """Modal zeta 0.02 and joint damping 0.02 N m s/rad: a sizeable share of the energy is
    dissipated (integrated as its own state) and the balance still closes."""
    eb, wd, T0 = _passive(0.02, 0.02, 2.0)
    assert wd > 0.05 * T0
    assert eb < FLEXARM_ENERGY


def test_flexible_joint_spring_and_energy():
    """Flexible-joint reading of S1 (rigid links): the motors-locked frequencies equal those of
    (diag(k), Pinocchio's rigid M without the hubs' rotary inertia), and the passive energy
    balance with the spring potential closes."""
    jt = [FlexibleJoint(22.0, 0.0, None, 100.0, 0.0), FlexibleJoint(2.5, 0.0, None, 50.0, 0.0)]
    arm = FlexArm(S1, flexible=[], gravity=None, joints=jt)
    assert arm.nd == 0 and arm.nm == 2
    f = frequencies(arm, [0.0, 0.0], "locked", n=None)
    # independent check: the 2-DOF link-side system with rigid links, motors clamped,
    # K = diag(k) and M = Pinocchio's rigid mass matrix with the hubs moved to the motors
    rig = load_arm(S1, gravity=(0.0, 0.0, 0.0))
    Mq = mass_matrix(rig, rig.create_data(), np.zeros(2)).copy()
    Mq[0, 0] -= 0.17043
    Mq[1, 1] -= 0.0064387
    Mq[0, 0] -= 0.0064387  # hub 2 rides at joint 2, it rotates with link 2 (counted in M[0,0])
    Mq[0, 1] -= 0.0064387
    Mq[1, 0] -= 0.0064387
    w2 = scipy.linalg.eigh(np.diag([22.0, 2.5]), Mq, eigvals_only=True)
    assert np.allclose(f, np.sqrt(w2) / (2 * np.pi), rtol=FLEXARM_FD_FREQ_REL)
    s = FlexArmSystem(arm)
    x0 = s.initial_state(np.zeros(4), np.array([0.0, 0.0, 1.0, -1.0]))
    tr = integrate(s, x0, IntegratorSettings(method="rk4", dt=1e-3, duration=1.0,
                                             output_dt=0.01))
    _, _, ch = tr.arrays()
    # the springs really work: spring energy swings by ~3 % of T0 (the 0.17 kg m^2 rotor
    # carries most of the kinetic energy)
    assert np.ptp(ch["potential_energy"]) > 0.01 * ch["kinetic_energy"][0]
    assert energy_balance_rel(ch["kinetic_energy"], ch["potential_energy"], ch["work_in"],
                              ch["work_diss"]) < FLEXARM_ENERGY
