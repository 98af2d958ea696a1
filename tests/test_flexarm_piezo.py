"""Piezoelectric patches on flexible-arm links: the locked arm's voltage -> charge transfer
function against the smart-beam plant and the PatchedBeam model of the same clamped beam,
collocated residues and interlacing, static tip deflection per volt against the closed form,
the patches' mass and stiffness (FEM sections, Rayleigh-Ritz on assumed modes), the electrical
work in the energy balance, unconditionally stable collocated DVF, and the named errors."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from flexdyn.beam.electromechanical import PiezoBeamModel
from flexdyn.beam.fem_basis import FEMBasis
from flexdyn.beam.piezo import (
    PZT_5H,
    Patch,
    PatchedBeam,
    cantilever_tip_deflection_per_volt,
    collocated_pair,
)
from flexdyn.control.smart_beam import build_smart_plant
from flexdyn.errors import NonPhysicalError
from flexdyn.flexarm import FlexArm, FlexArmSystem
from flexdyn.flexarm.inversion import linear_model
from flexdyn.sim.integrators import IntegratorSettings, integrate
from flexdyn.sim.result import energy_balance_rel
from helpers import REPO
from tolerances import (
    FLEXARM_ENERGY,
    FLEXARM_PIEZO_STATIC_AMM_REL,
    FLEXARM_PIEZO_STATIC_REL,
    FLEXARM_PIEZO_TF_REL,
)

TWO = REPO / "urdf" / "two_link_flexible.urdf"
DEPTH = 0.003  # m: the links' 20 x 3 mm section, 3 mm along y

# one flexible link (aluminium 20 x 3 mm, 0.5 m) on a hub; TIP_BODY adds a payload at the tip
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
  <link name="tip">TIP_BODY</link>
  <flexdyn_beam link="link1" E="71e9" rho="2700" section="rect:0.02x0.003"/>
</robot>
"""
PAYLOAD = ('<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.05"/>'
           '<inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>')
PAIR = collocated_pair(PZT_5H, 0.05, 0.15, thickness=0.5e-3, width=0.02)


def _one_link(tmp_path, payload: bool) -> str:
    path = tmp_path / ("one_link_payload.urdf" if payload else "one_link.urdf")
    path.write_text(ONE_LINK.replace("TIP_BODY", PAYLOAD if payload else ""))
    return path


def _locked(arm: FlexArm, theta) -> tuple[np.ndarray, ...]:
    """The joints locked at theta: (omega (n,), Phi (nd, n) mass-normalised, B_v (nd, np),
    C_q (np, nd)) of the modal block of the arm's linear model."""
    lm = linear_model(arm, theta)
    d = np.arange(arm.nj, arm.nj + arm.nd)
    lam, Phi = scipy.linalg.eigh(lm.K[np.ix_(d, d)], lm.B[np.ix_(d, d)])
    if lm.B_v is None:
        return np.sqrt(lam), Phi, None, None
    return np.sqrt(lam), Phi, lm.B_v[d], lm.C_q[:, d]


@pytest.mark.parametrize("payload", [False, True])
def test_locked_link_transfer_function_equals_smart_beam(tmp_path, payload):
    """Joints locked, FEM link with the patched sections: the arm's voltage -> charge poles
    and residues equal the smart-beam plant's (no tip body: nodal moment loads on the FEM
    beam) or the PatchedBeam model of the same clamped beam with the payload."""
    n = 6
    arm = FlexArm(_one_link(tmp_path, payload), method="fem", n_modes=n, n_elements=20,
                  gravity=None, patches={0: list(PAIR)})
    om, Phi, Bv, Cq = _locked(arm, [0.0])
    r = (Cq[1] @ Phi) * (Phi.T @ Bv[:, 0])
    host = arm.skeleton.links[0].beam
    if not payload:
        plant = build_smart_plant(host, DEPTH, list(PAIR), [0], [1], n_modes=n, elements=20)
        om_ref, r_ref = plant.patched_model.omega, plant.residues(0, 0)
    else:
        tip = arm.skeleton.links[0].tip
        pb = PatchedBeam(host, list(PAIR), depth_y=DEPTH)
        beam = pb.fem_beam(20, bc="clamped-free")
        beam.add_point_mass(-1, tip.m, tip.izz)
        model = PiezoBeamModel(FEMBasis(beam, n), pb, actuators=(0,), sensors=(1,))
        om_ref, r_ref = model.omega, model.residues(0, 0)
    assert np.abs(om / om_ref - 1.0).max() < FLEXARM_PIEZO_TF_REL
    assert np.abs(r / r_ref - 1.0).max() < FLEXARM_PIEZO_TF_REL
    # collocated pair: every residue positive (the documented sign), zeros interlace the poles
    assert np.all(r > 0)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(om ** 2), np.zeros((n, n))]])
    import control

    sys = control.ss(A, np.r_[np.zeros(n), Phi.T @ Bv[:, 0]][:, None],
                     np.r_[Cq[1] @ Phi, np.zeros(n)][None, :], [[0.0]])
    z = np.sort(np.abs(np.asarray(control.zeros(sys)).imag))[::2]
    assert z.size == n - 1
    assert np.all(om[:-1] <= z) and np.all(z <= om[1:])


def test_free_two_link_arm_collocated_residues_one_sign():
    """Joints free (no joint torque), two flexible links at a bent pose: the collocated
    pair's residues are >= 0 on every mode, zero (to round-off) on the two rigid-body
    modes, which a self-equilibrated moment pair cannot excite."""
    arm = FlexArm(TWO, method="fem", n_modes=3, n_elements=10, gravity=None,
                  patches={0: list(PAIR)})
    lm = linear_model(arm, [0.4, 0.9])
    lam, Phi = scipy.linalg.eigh(lm.K, lm.B)
    r = (lm.C_q[1] @ Phi) * (Phi.T @ lm.B_v[:, 0])
    rigid = lam < 1e-6 * lam.max()
    assert rigid.sum() == 2
    assert np.abs(r[rigid]).max() < 1e-12 * r.max()
    assert np.all(r[~rigid] > 0)


@pytest.mark.parametrize("method, n, structure, tol", [
    ("fem", 20, False, FLEXARM_PIEZO_STATIC_REL),
    ("fem", 20, True, FLEXARM_PIEZO_STATIC_REL),
    ("amm", 10, False, FLEXARM_PIEZO_STATIC_AMM_REL),
])
def test_static_tip_deflection_per_volt(tmp_path, method, n, structure, tol):
    """Locked one-link arm, the actuator at 1 V: tip deflection equals g l_p (L - x_c) / EI of
    the patched segment (host EI with the patch stiffness neglected; the symmetric pair's
    composite EI with it), FEM (10 elements, nodes at the patch edges) with all 20 modes,
    assumed modes with 10."""
    arm = FlexArm(_one_link(tmp_path, False), method=method, n_modes=n, n_elements=10,
                  gravity=None, patches={0: list(PAIR)}, patch_structure=structure)
    lm = linear_model(arm, [0.0])
    d = np.arange(1, arm.n_nu)
    eta = np.linalg.solve(lm.K[np.ix_(d, d)], lm.B_v[d, 0])
    w = arm.body(0).body.station("tip").phi_v[0] @ eta
    pb = arm.patched[0]
    act = PAIR[0]
    ref = cantilever_tip_deflection_per_volt(pb.gains[0], act.x1, act.x2, 0.5,
                                             pb.section_at(act.centre).EIz)
    assert w > 0  # V > 0 on the +y actuator curves the link towards +y
    assert abs(w / ref - 1.0) < tol


def test_patch_mass_and_stiffness_size_and_ritz_convergence(tmp_path):
    """The pair's mass and stiffness matter (FEM, 40 elements: the first locked frequency
    rises by more than 10 %); on assumed modes the Rayleigh-Ritz integrals approach the FEM
    frequency as modes are added (the host's smooth modes resolve the stiffness step slowly:
    1.3 % at 10 modes, so patched FEM links are the accurate choice)."""
    path = _one_link(tmp_path, False)
    kw = {"gravity": None, "patches": {0: list(PAIR)}}
    ref = _locked(FlexArm(path, method="fem", n_modes=4, n_elements=40, **kw), [0.0])[0]
    bare = _locked(FlexArm(path, method="fem", n_modes=4, n_elements=40, gravity=None), [0.0])[0]
    neglected = _locked(FlexArm(path, method="fem", n_modes=4, n_elements=40,
                                patch_structure=False, **kw), [0.0])[0]
    assert np.allclose(neglected, bare, rtol=1e-12)
    assert ref[0] / bare[0] - 1.0 > 0.10
    err = [abs(_locked(FlexArm(path, method="amm", n_modes=k, **kw), [0.0])[0][0] / ref[0] - 1)
           for k in (2, 4, 6)]
    assert err[0] > err[1] > err[2]
    assert err[2] < 0.02


def test_energy_balance_with_voltages_and_saturation():
    """Two flexible links, a collocated pair on link 1 and a single patch on link 2 driven
    beyond its limit, no joint torque: the patches' electrical work is the only input, and
    kinetic + potential - W_in + W_diss stays constant; the applied voltage is saturated and
    the charge channel is C_p q."""
    single = Patch(PZT_5H, 0.1, 0.2, 0.3e-3, 0.02, face="-y", voltage_limit=40.0)
    act, sen = collocated_pair(PZT_5H, 0.02, 0.12, 0.5e-3, 0.02, voltage_limit=150.0)
    arm = FlexArm(TWO, method="fem", n_modes=2, n_elements=8, gravity=None,
                  modal_damping_ratio=0.01, patches={0: [act, sen], 1: [single]})
    assert arm.n_patches == 3 and arm.patch_links == (0, 0, 1)

    def volts(t, x):
        return np.array([200.0 * np.sin(40.0 * t), 0.0, 100.0 * np.cos(25.0 * t)])

    s = FlexArmSystem(arm, voltage=volts)
    x0 = s.initial_state(np.r_[0.2, 0.6, np.zeros(arm.nd)])
    tr = integrate(s, x0, IntegratorSettings(method="rk4", dt=5e-4, duration=0.2,
                                             output_dt=5e-3))
    _, x, ch = tr.arrays()
    eb = energy_balance_rel(ch["kinetic_energy"], ch["potential_energy"], ch["work_in"],
                            ch["work_diss"])
    assert eb < FLEXARM_ENERGY
    assert np.abs(ch["work_in"]).max() > 0.1 * np.ptp(ch["kinetic_energy"])
    assert np.abs(ch["voltage"][:, 0]).max() == pytest.approx(150.0)
    assert np.abs(ch["voltage"][:, 2]).max() == pytest.approx(40.0)
    assert np.allclose(ch["charge"], ch["q"] @ arm.patch_output_matrix().T, rtol=0,
                       atol=1e-15)


def test_collocated_dvf_stable_at_every_gain():
    """V = -g i (i = dQ/dt of the sensor) on the continuous linear model of the two-link arm,
    joints locked, no structural damping: every closed-loop eigenvalue has Re < 0 for gains
    over eight decades (the loop adds g b b^T >= 0 to the damping)."""
    arm = FlexArm(TWO, method="fem", n_modes=3, n_elements=10, gravity=None,
                  patches={0: list(PAIR)})
    om, Phi, Bv, Cq = _locked(arm, [0.3, 0.8])
    n = om.size
    b, c = Phi.T @ Bv[:, 0], Cq[1] @ Phi
    g1 = 2.0 * 0.01 * om[0] / (b[0] * c[0])  # adds 1 % to mode 1 to first order
    for g in g1 * np.logspace(-3, 5, 9):
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.diag(om ** 2), -g * np.outer(b, c)]])
        assert np.linalg.eigvals(A).real.max() < 0.0


def test_named_errors(tmp_path):
    act, sen = PAIR
    with pytest.raises(NonPhysicalError, match="link indices"):
        FlexArm(TWO, patches={2: [act]})
    with pytest.raises(NonPhysicalError, match="rigid"):
        FlexArm(TWO, flexible=[1], patches={0: [act]})
    with pytest.raises(NonPhysicalError, match="inside link"):
        FlexArm(TWO, patches={1: [Patch(PZT_5H, 0.3, 0.45, 5e-4, 0.02)]})
    with pytest.raises(NonPhysicalError, match="face"):
        FlexArm(TWO, patches={0: [Patch(PZT_5H, 0.1, 0.2, 5e-4, 0.02, face="+z")]})
    with pytest.raises(NonPhysicalError, match="patches"):
        FlexArmSystem(FlexArm(TWO), voltage=lambda t, x: np.zeros(1))
    arm = FlexArm(TWO, patches={0: [act]})
    with pytest.raises(Exception, match="shape"):
        arm.saturate_voltages(np.zeros(2))


@pytest.mark.parametrize("method", ["fem", "amm"])
def test_closed_form_model_carries_the_patches(method):
    """The compiled closed-form model of a patched arm (its point masses from the floating
    body's rhoA(x), its stiffness the patched basis's) gives the assembly's accelerations."""
    from flexdyn.flexarm.closed_form import ClosedFormArm
    from flexdyn.flexarm.minimal_form import flexible_arm_terms
    from tolerances import FLEXARM_PIEZO_CLOSED_FORM

    arm = FlexArm(TWO, method=method, n_modes=2, n_elements=6, gravity=(0.0, -9.81),
                  patches={0: list(PAIR)})
    nu = np.r_[0.3, 0.7, 0.01, -0.002, 0.003, 0.001]
    nud = np.r_[0.5, -0.3, 0.1, 0.2, -0.1, 0.3]
    tau = np.array([0.2, -0.1])
    q, v = arm.configure(nu, nud)
    t = flexible_arm_terms(arm, q, v)
    a = np.linalg.solve(t.B, t.E @ tau + t.rhs)
    a_cf = ClosedFormArm(arm).accelerations(nu, nud, tau)
    assert np.abs(a_cf - a).max() < FLEXARM_PIEZO_CLOSED_FORM * np.abs(a).max()
