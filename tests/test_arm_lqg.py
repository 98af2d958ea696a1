"""LQG vibration control of a patched two-link flexible arm: Riccati residuals, separation
and target damping at a design configuration, and the re-linearising variant, which re-designs
about the current pose during a slew and reaches the target damping at the far pose where the
fixed design misses it (eigenvalues of the continuous loops)."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.beam.electromechanical import match_modes
from flexdyn.beam.piezo import PZT_5H, collocated_pair
from flexdyn.control.arm_lqg import ArmLQG, ArmPatchModel, ReLinearisingLQG
from flexdyn.control.trajectories import PointToPoint
from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm import FlexArm, FlexArmSystem
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.sim.result import energy_balance_rel
from helpers import REPO
from tolerances import (
    ARM_LQG_FIXED_MISS,
    ARM_LQG_SAMPLED_REL,
    FLEXARM_ENERGY,
    LQG_RICCATI_RESIDUAL,
    LQG_SEPARATION_REL,
    LQG_TARGET_ZETA_REL,
)

TWO = REPO / "urdf" / "two_link_flexible.urdf"
ZETA = 0.05
NEAR, FAR = np.array([0.0, 0.0]), np.array([0.0, 2.4])
PORTS = {"actuators": (0, 2), "sensors": (1, 3)}


@pytest.fixture(scope="module")
def arm() -> FlexArm:
    """Two flexible links (FEM, 2 modes each, 0.5 % modal damping), a collocated PZT-5H pair
    near each root; horizontal plane."""
    pair = collocated_pair(PZT_5H, 0.02, 0.12, 0.5e-3, 0.02, voltage_limit=200.0)
    return FlexArm(TWO, method="fem", n_modes=2, n_elements=6, gravity=None,
                   modal_damping_ratio=0.005, patches={0: list(pair), 1: list(pair)})


def _least_damped(model: ArmPatchModel, law: ArmLQG) -> float:
    lam = np.linalg.eigvals(law.lqg.closed_loop(model))
    return float(np.min(-lam.real / np.abs(lam)))


def test_design_riccati_separation_and_target(arm):
    law = ArmLQG(arm, NEAR, 4, ZETA, 1e-3, **PORTS)
    lqg = law.lqg
    assert max(lqg.riccati_residuals) <= LQG_RICCATI_RESIDUAL
    assert law.separation_error() <= LQG_SEPARATION_REL
    assert lqg.controllable.all()
    A, B, _ = lqg.design
    _, zeta, _ = match_modes(law.model, A - B @ lqg.K)
    np.testing.assert_allclose(zeta, ZETA, rtol=LQG_TARGET_ZETA_REL)
    # every mode of the plant is in the design: the loop's least damped pole is a regulator's
    assert _least_damped(law.model, law) == pytest.approx(ZETA, rel=LQG_TARGET_ZETA_REL)


def test_relinearised_loop_reaches_target_where_fixed_design_misses(arm):
    """Joint 2 slews 0 -> 2.4 rad in 0.3 s under a joint PD law; the re-linearising LQG
    re-designs every 100 periods of 1 ms about the measured joint angles. At the far pose the
    locked first mode has moved from 1.5 to 2.4 Hz: the design made at the start leaves a
    pole at about 0.11 of the target damping, the re-linearised design has every pole at or
    above the target, and each design point satisfied the separation principle."""
    kp, kd = np.array([400.0, 40.0]), np.array([4.0, 0.3])
    ref = PointToPoint(0.0, 0.3, (0.0, 0.0, 0.0), (FAR[1], 0.0, 0.0))

    def torque(t, q, v):
        r = ref(t)
        th, thd = arm.nu_of(q)[:2], (arm.S @ v)[:2]
        return -kp * (th - np.array([0.0, r[0]])) - kd * (thd - np.array([0.0, r[1]]))

    law = ReLinearisingLQG(arm, NEAR, 4, ZETA, 1e-3, every=100, **PORTS)
    s = FlexArmSystem(arm, torque=torque, voltage=law)
    tr = integrate(s, s.initial_state(np.zeros(arm.n_nu)),
                   IntegratorSettings(method="rk4", dt=5e-4, duration=0.5, output_dt=5e-3))
    t, _, ch = tr.arrays()
    assert law.designs == 5
    np.testing.assert_allclose(law.design_times, 0.1 * np.arange(5), atol=1e-12)
    for tk, th in zip(law.design_times[1:], law.design_points[1:], strict=True):
        k = int(np.argmin(np.abs(t - tk)))
        assert np.abs(th - ch["theta"][k]).max() < 0.05  # the pose of that instant
    assert max(law.separation_errors) <= LQG_SEPARATION_REL
    assert energy_balance_rel(ch["kinetic_energy"], ch["potential_energy"], ch["work_in"],
                              ch["work_diss"]) <= FLEXARM_ENERGY
    assert np.abs(ch["voltage"]).max() > 0.0
    final = law.model  # designed about the last measured pose, near FAR
    assert np.abs(final.theta - FAR).max() < 0.05
    fixed = ArmLQG(arm, NEAR, 4, ZETA, 1e-3, **PORTS)
    miss = _least_damped(final, fixed)
    hit = _least_damped(final, law)
    assert miss < ARM_LQG_FIXED_MISS * ZETA
    assert hit >= ZETA * (1.0 - LQG_TARGET_ZETA_REL)


def test_design_model_errors(arm):
    with pytest.raises(NonPhysicalError, match="joint_pd"):
        ArmPatchModel(arm, NEAR, **PORTS, locked=False)
    with pytest.raises(NonPhysicalError, match="every"):
        ReLinearisingLQG(arm, NEAR, 2, ZETA, 1e-3, every=0, **PORTS)
    with pytest.raises(NonPhysicalError, match="patches"):
        ArmPatchModel(FlexArm(TWO, n_modes=1, gravity=None), NEAR)


def test_sampled_loop(arm):
    """The law as run (compensator advanced by zero-order hold over T, the voltage held):
    stable at 1 kHz; at 5 kHz every pole within 5 % of the target damping (the hold's delay
    takes damping from the fastest design mode)."""
    for T, check in ((1e-3, False), (2e-4, True)):
        law = ArmLQG(arm, NEAR, 4, ZETA, T, **PORTS)
        z = np.linalg.eigvals(law.sampled_loop_matrix())
        assert np.abs(z).max() < 1.0
        if check:
            lam = np.log(z.astype(complex)) / T
            assert np.min(-lam.real / np.abs(lam)) >= ZETA * (1.0 - ARM_LQG_SAMPLED_REL)


def test_design_on_the_servoed_arm_skips_modes_already_damped(arm):
    """Design model with a joint PD law (locked=False): the servo damps two modes beyond the
    target; damped_modes='skip' leaves them out of the tuning, the other four reach the
    target, separation holds; without it the design is refused."""
    kp, kd = [20.0, 4.0], [0.1, 0.01]
    model = ArmPatchModel(arm, [0.0, 0.6], **PORTS, locked=False, joint_pd=(kp, kd))
    damped = model.zeta >= ZETA
    assert damped.sum() == 2
    law = ArmLQG(arm, [0.0, 0.6], model.n, ZETA, 1e-3, **PORTS, locked=False,
                 joint_pd=(kp, kd), damped_modes="skip")
    lqg = law.lqg
    np.testing.assert_array_equal(lqg.controllable, ~damped)
    np.testing.assert_allclose(lqg.design_zeta[~damped], ZETA, rtol=LQG_TARGET_ZETA_REL)
    assert np.all(lqg.design_zeta[damped] > ZETA)
    assert law.separation_error() <= LQG_SEPARATION_REL
    with pytest.raises(NonPhysicalError, match="structural damping"):
        ArmLQG(arm, [0.0, 0.6], model.n, ZETA, 1e-3, **PORTS, locked=False, joint_pd=(kp, kd))


def test_set_estimate_projects_the_state_on_the_design_modes(arm):
    law = ArmLQG(arm, NEAR, 2, ZETA, 1e-3, **PORTS)
    m = law.model
    d = m.Phi[:, 1] * 1e-3 + m.Phi[:, 3] * 2e-4
    nu = m.nu0.copy()
    nu[m.coords] += d
    nud = np.zeros(arm.n_nu)
    nud[m.coords] = 0.5 * m.Phi[:, 0]
    s = FlexArmSystem(arm, voltage=law)
    law.set_estimate(s.initial_state(nu, nud))
    np.testing.assert_allclose(law.x_hat, [0.0, 1e-3, 0.5, 0.0], atol=1e-12)
