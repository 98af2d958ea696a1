"""Inversion of flexible arms: the inversion identity, relative degree and
decoupling matrix, feedback linearisation against the closed-form error response, zero
dynamics against the locked-joint / locked-motor frequencies, the tip-output zeros of one link
against the continuous beam's zero problem, prescribed joint motions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from flexdyn.control.feedback_linearisation import (
    FeedbackLinearisingLaw,
    error_response,
    prescribed_joint_motion,
)
from flexdyn.control.trajectories import PointToPoint
from flexdyn.flexarm import FlexArm, FlexArmSystem, FlexibleJoint, flexible_arm_terms, frequencies
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.flexarm.inversion import (
    actuated_coordinates,
    closed_form_inversion,
    inversion,
    linear_model,
    output_matrix,
    relative_degree,
    transmission_zeros,
    zero_dynamics,
)
from flexdyn.sim.integrators import IntegratorSettings, integrate
from helpers import REPO
from tolerances import (
    FL_ERROR_RESPONSE_ABS,
    INVERSION_DECOUPLING_REL,
    INVERSION_IDENTITY,
    PRESCRIBED_CUBIC_ENERGY,
    PRESCRIBED_CUBIC_TRACK_ABS,
    PRESCRIBED_ENERGY,
    PRESCRIBED_TRACK_ABS,
    TIP_ZERO_CONTINUOUS_REL,
    ZERO_DYNAMICS_LOCKED_REL,
    ZEROS_LOCKED_REL,
)

TWO = REPO / "urdf" / "two_link_flexible.urdf"
THETA = np.array([0.3, 0.7])

# one flexible link (the first link of two_link_flexible.urdf: aluminium 20 x 3 mm, 0.5 m) on a
# hub, no tip body: the tip is free
ONE_LINK = """<?xml version="1.0"?>
<robot name="one_link_flexible">
  <link name="base_link"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="50" velocity="20"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.25 0 0" rpy="0 0 0"/><mass value="0.081"/>
      <inertia ixx="1.6875e-5" ixy="0" ixz="0" iyy="1.6875e-3" iyz="0" izz="1.6875e-3"/>
    </inertial>
  </link>
  <joint name="hub1_joint" type="fixed">
    <parent link="link1"/><child link="hub1"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="hub1">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="1.0e-4" ixy="0" ixz="0" iyy="1.0e-2" iyz="0" izz="1.0e-2"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link1"/><child link="tip"/><origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
  <flexdyn_beam link="link1" E="71e9" rho="2700" section="rect:0.02x0.003"/>
</robot>
"""


def _elastic(c: float = 0.0) -> list[FlexibleJoint]:
    return [FlexibleJoint(22.0, c, None, 100.0, 0.0), FlexibleJoint(2.5, c, None, 50.0, 0.0)]


@pytest.mark.parametrize("joints", ["rigid", "elastic"])
def test_inversion_identity_and_decoupling(rng, joints):
    """The inversion torque, fed to the KKT dynamics of the assembly, produces the commanded
    accelerations of the actuated coordinates; S_a^-1 = [B^-1]_aa; the linearised decoupling
    matrix equals S_a^-1 at rest."""
    arm = FlexArm(TWO, n_modes=2, gravity=(0.0, -9.81), modal_damping_ratio=0.01,
                  joint_damping=0.1, joints=None if joints == "rigid" else _elastic(0.2))
    act = actuated_coordinates(arm)
    for _ in range(3):
        nu = np.concatenate([rng.uniform(-np.pi, np.pi, arm.nj), 0.02 * rng.normal(size=arm.nd),
                             rng.uniform(-1, 1, arm.nm)])
        q, v = arm.configure(nu, rng.normal(size=arm.n_nu))
        w = rng.normal(size=arm.nj) * 5.0
        inv = inversion(arm, q, v)
        a, _ = arm.accelerations(q, v, inv.torque(w))
        nudd = arm.S @ a
        scale = max(1.0, float(np.abs(nudd).max()))
        assert np.abs(nudd[act] - w).max() < INVERSION_IDENTITY * scale
        assert np.abs(nudd - inv.accelerations(w)).max() < INVERSION_IDENTITY * scale
        Bi = np.linalg.inv(flexible_arm_terms(arm, q, v).B)
        assert np.allclose(inv.decoupling, Bi[np.ix_(act, act)], rtol=INVERSION_DECOUPLING_REL,
                           atol=0)
        # the compiled closed-form model gives the same inversion (B, H equal to round-off)
        cfi = closed_form_inversion(ClosedFormArm(arm), arm.nu_of(q), arm.S @ v)
        assert np.abs(cfi.torque(w) - inv.torque(w)).max() < INVERSION_IDENTITY * max(
            1.0, float(np.abs(inv.torque(w)).max()))
    lm = linear_model(arm, THETA)
    r, dec = relative_degree(lm, output_matrix(arm, "actuated"))
    assert list(r) == [2, 2]
    q0, v0 = arm.configure(lm.nu0)
    assert np.allclose(dec, inversion(arm, q0, v0).decoupling, rtol=INVERSION_DECOUPLING_REL,
                       atol=0)


def test_relative_degree_of_link_angles_behind_elastic_joints():
    """Link-angle outputs behind elastic joints (Spong's model): relative degree 4, or 3 when
    the transmission is damped; collocated motor angles: 2."""
    for c, expected in ((0.0, 4), (0.3, 3)):
        arm = FlexArm(TWO, n_modes=2, joints=_elastic(c))
        lm = linear_model(arm, THETA)
        assert list(relative_degree(lm, output_matrix(arm, "joint"))[0]) == [expected] * 2
        assert list(relative_degree(lm, output_matrix(arm, "actuated"))[0]) == [2, 2]


@pytest.mark.parametrize("case", ["rigid_4hz_critical", "elastic_5hz_z05"])
def test_feedback_linearisation_error_follows_closed_form(case):
    """From a 1 deg error on every actuated coordinate (elastic modes at rest, gravity on) the
    law evaluated at every RK4 stage gives the closed-form error response on the assembly
    plant (rigid joints: the law evaluated on the compiled closed-form model)."""
    cf = None
    if case == "rigid_4hz_critical":
        arm, w, z = FlexArm(TWO, n_modes=2), 2 * np.pi * 4.0, 1.0
        cf = ClosedFormArm(arm)
    else:
        arm, w, z = FlexArm(TWO, n_modes=2, joints=_elastic()), 2 * np.pi * 5.0, 0.5
    act = actuated_coordinates(arm)
    e0 = np.deg2rad(1.0)
    nu0 = np.zeros(arm.n_nu)
    nu0[act] = THETA + e0
    nu0[:arm.nj] = THETA + e0  # elastic joints: link angles at the motor angles
    law = FeedbackLinearisingLaw(arm, THETA, omega=w, zeta=z, closed_form=cf)
    sysm = FlexArmSystem(arm, torque=law)
    tr = integrate(sysm, sysm.initial_state(nu0), IntegratorSettings(
        method="rk4", dt=1e-3, duration=0.3, output_dt=0.01), progress=False)
    t, x, ch = tr.arrays()
    y = np.array([arm.nu_of(xi[:arm.nv])[act] for xi in x])
    err = np.abs(y - THETA - error_response(e0, 0.0, w, z, t)[:, None]).max()
    assert err < FL_ERROR_RESPONSE_ABS
    assert np.abs(ch["delta"]).max() > 1e-3  # the elastic coordinates moved (internal dynamics)
    assert abs(y[-1, 0] - THETA[0]) < 0.2 * e0  # and the error did decay


@pytest.mark.parametrize("joints", ["rigid", "elastic"])
def test_zero_dynamics_equal_locked_frequencies(joints):
    """Collocated outputs held: the zero dynamics' frequencies equal the locked-joint
    (rigid joints) / locked-motor (elastic joints) frequencies (gravity on, static deflection);
    the transmission zeros of the linear model (Rosenbrock pencil) are +-i omega of the same."""
    arm = FlexArm(TWO, n_modes=2, joints=None if joints == "rigid" else _elastic())
    zd = zero_dynamics(arm, THETA)
    locked = frequencies(arm, THETA, joints="locked", n=None)
    assert zd.frequencies_hz.shape == locked.shape
    assert np.abs(zd.frequencies_hz / locked - 1.0).max() < ZERO_DYNAMICS_LOCKED_REL
    assert np.abs(zd.eigenvalues.real).max() < ZEROS_LOCKED_REL * np.abs(zd.eigenvalues).max()
    z = transmission_zeros(arm, THETA, "actuated")
    assert z.size == 2 * locked.size
    assert np.abs(np.sort(np.abs(z))[::2] / (2 * np.pi) / locked - 1.0).max() < ZEROS_LOCKED_REL
    assert np.abs(z.real).max() < ZEROS_LOCKED_REL * np.abs(z).max()


def _continuous_tip_zero() -> float:
    """First root 2 (lambda L)^2 of the beam's zero problem: EI u'''' + rhoA u_tt = 0 with
    u = e^(sigma t) X(x), X'''' = -4 lambda^4 X (4 lambda^4 = sigma^2 rhoA / EI), hub end
    pinned (u(0) = 0, the hub torque free so no moment condition), tip free
    (u''(L) = u'''(L) = 0) and the output held (u(L) = 0)."""

    def derivs(lam: float, x: float) -> np.ndarray:
        rows = []
        for r in (lam * (1 + 1j), lam * (-1 + 1j)):
            vals = np.array([r ** d * np.exp(r * x) for d in range(4)])
            rows += [vals.real, vals.imag]
        return np.array(rows).T  # (derivative order, basis function)

    def det(lam: float) -> float:
        a0, a1 = derivs(lam, 0.0), derivs(lam, 1.0)
        return float(np.linalg.det(np.vstack([a0[0], a1[0], a1[2], a1[3]]))) / np.exp(2 * lam)

    grid = np.linspace(0.5, 4.0, 351)
    vals = [det(g) for g in grid]
    k = next(i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0)
    lam = brentq(det, grid[k], grid[k + 1], xtol=1e-14)
    return 2.0 * lam ** 2


def test_single_link_tip_zeros_match_continuous_beam(tmp_path):
    """Hub torque to tip position: real zero pairs +-sigma_k (non-minimum phase);
    sigma_1 sqrt(rhoA L^4 / EI) equals the continuous root with 10 assumed modes."""
    path = tmp_path / "one_link.urdf"
    path.write_text(ONE_LINK)
    arm = FlexArm(path, n_modes=10, gravity=None)
    z = transmission_zeros(arm, [0.0], "tip")
    real = np.sort(z[np.abs(z.imag) < 1e-9 * np.abs(z)].real)
    pos, neg = real[real > 0], real[real < 0]
    assert pos.size >= 2 and np.allclose(np.sort(-neg)[:2], pos[:2], rtol=1e-9)
    L, EI, rhoA = 0.5, 71e9 * 0.02 * 0.003 ** 3 / 12, 2700 * 0.02 * 0.003
    s1 = pos[0] * np.sqrt(rhoA * L ** 4 / EI)
    assert abs(s1 / _continuous_tip_zero() - 1.0) < TIP_ZERO_CONTINUOUS_REL
    # the collocated output of the same link: zeros on the imaginary axis only
    zc = transmission_zeros(arm, [0.0], "actuated")
    assert np.abs(zc.real).max() < ZEROS_LOCKED_REL * np.abs(zc).max()


@pytest.mark.parametrize("degree", [3, 5])
def test_prescribed_joint_motion_follows_polynomial(degree):
    """The inversion torque drives the flexible arm exactly along cubic / quintic profiles
    (law at every RK4 stage), the modes respond, and the torques' work closes the energy
    balance of the plant."""
    arm = FlexArm(TWO, n_modes=2, gravity=(0.0, -9.81), modal_damping_ratio=0.01)
    sig = [PointToPoint(0.0, 0.25, (0.3, 0.0, 0.0), (0.4, 0.0, 0.0), degree=degree),
           PointToPoint(0.0, 0.25, (0.7, 0.0, 0.0), (0.6, 0.0, 0.0), degree=degree)]
    if degree == 5:  # continuous acceleration: pure inversion
        res = prescribed_joint_motion(arm, sig, duration=0.3, dt=1e-3, output_dt=0.01)
        assert np.abs(res.y - res.y_ref).max() < PRESCRIBED_TRACK_ABS
    else:  # the cubic's acceleration jumps at its ends: the law's 10 Hz error dynamics on
        res = prescribed_joint_motion(arm, sig, duration=0.3, dt=1e-3, output_dt=0.01,
                                      omega=2 * np.pi * 10.0, zeta=1.0)
        assert np.abs(res.y - res.y_ref).max() < PRESCRIBED_CUBIC_TRACK_ABS
    assert np.ptp(res.tip_deflection[:, 1]) > 1e-3  # the modes respond to the motion
    assert np.abs(res.tau).max() > 1.0
    assert res.energy_balance_rel < (PRESCRIBED_ENERGY if degree == 5 else PRESCRIBED_CUBIC_ENERGY)


def test_two_link_end_effector_output_is_non_minimum_phase():
    """Joint torques to the end-effector position of the two-link arm (no gravity): the
    transmission zeros include real pairs +-sigma (a zero in the right half-plane), the
    collocated ones do not."""
    arm = FlexArm(TWO, n_modes=2, gravity=None)
    z = transmission_zeros(arm, THETA, "end_effector")
    real = z[np.abs(z.imag) < 1e-9 * np.abs(z)].real
    assert (real > 0).sum() >= 1 and np.allclose(np.sort(real[real > 0]),
                                                  np.sort(-real[real < 0]), rtol=ZEROS_LOCKED_REL)
    zc = transmission_zeros(arm, THETA, "actuated")
    assert np.abs(zc.real).max() < ZEROS_LOCKED_REL * np.abs(zc).max()
