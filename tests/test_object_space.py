"""Object-space model of two planar 3R arms holding a rigid object (flexdyn.assembly.object_space).

Independent references: a KKT system of the two arms + the object's Newton-Euler equations
built here from the rigid-arm API (Lagrange multipliers = grasp wrenches); Pinocchio's
``constraintDynamics`` on one model holding both arms and a planar-joint object; energies
(kinetic and potential) of the arms and the object; finite differences along consistent motions.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from flexdyn.assembly import object_space as osm
from flexdyn.errors import (
    NonPhysicalError,
    ShapeError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from flexdyn.rigid import arm as ra
from flexdyn.rigid.robots import load_arm
from flexdyn.studies.s0.model import s0_model
from helpers import renamed_model
from tolerances import (
    IK_ROUNDTRIP,
    MDOT_FD,
    NLE_IDENTITY,
    OBJECT_SPACE_ENERGY,
    OBJECT_SPACE_KKT,
)

L_BEAM = 0.45
M_BEAM = 0.68
G = 9.81


@pytest.fixture(scope="module")
def model() -> osm.ObjectSpaceModel:
    return s0_model()


@pytest.fixture(scope="module")
def data(model: osm.ObjectSpaceModel) -> osm.ObjectSpaceData:
    return model.create_data()


def close(a: np.ndarray, b: np.ndarray, tol: float) -> float:
    """max |a - b| relative to max(1, max |b|); asserts <= tol and returns it."""
    err = float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
    scale = max(1.0, float(np.max(np.abs(b))))
    assert err <= tol * scale, f"error {err:.3e} > {tol:g} x {scale:.3g}"
    return err / scale


# ------------------------------------------------------------------------------------------
# independent closed-chain reference, written here from the arm API and Newton-Euler
# ------------------------------------------------------------------------------------------
def grasp_kinematics(model: osm.ObjectSpaceModel, X: np.ndarray, Xd: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """R (6, 3) and Rd Xd (6,) from rigid-body kinematics: v_i = v_0 + w z x r_i,
    a_i = a_0 + wd z x r_i - w^2 r_i."""
    c, s = math.cos(X[2]), math.sin(X[2])
    R = np.zeros((6, 3))
    rdxd = np.zeros(6)
    for i, g in enumerate(model.grasps):
        r = np.array([c * g.offset[0] - s * g.offset[1], s * g.offset[0] + c * g.offset[1]])
        zxr = np.cross([0.0, 0.0, 1.0], [r[0], r[1], 0.0])[:2]
        R[3 * i:3 * i + 2, 0:2] = np.eye(2)
        R[3 * i:3 * i + 2, 2] = zxr
        R[3 * i + 2, 2] = 1.0
        rdxd[3 * i:3 * i + 2] = -Xd[2] ** 2 * r
    return R, rdxd


def arm_blocks(model: osm.ObjectSpaceModel, q: np.ndarray, qd: np.ndarray):
    Mm, n, J, b = np.zeros((6, 6)), np.zeros(6), np.zeros((6, 6)), np.zeros(6)
    for i, arm in enumerate(model.arms):
        ad = arm.create_data()
        s = slice(3 * i, 3 * i + 3)
        Mm[s, s] = ra.mass_matrix(arm, ad, q[s])
        n[s] = ra.nle(arm, ad, q[s], qd[s])
        J[s, s] = ra.planar_jacobian(arm, ad, q[s], arm.ee_frame)
        b[s] = ra.planar_bias(arm, ad, q[s], qd[s], arm.ee_frame)
    return Mm, n, J, b


def kkt(model: osm.ObjectSpaceModel, q, qd, X, Xd, tau) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray]:
    """Solve  M_m qdd + n = tau - J^T f_o,  M_o Xdd - m g = R^T f_o,  J qdd + b = R Xdd + Rd Xd
    for (qdd, Xdd, f_o) (f_o: wrenches ON the object)."""
    Mm, n, J, b = arm_blocks(model, q, qd)
    R, rdxd = grasp_kinematics(model, X, Xd)
    Mo = np.diag([model.mass, model.mass, model.inertia])
    wg = model.mass * np.array([model.gravity[0], model.gravity[1], 0.0])
    K = np.zeros((15, 15))
    K[:6, :6] = Mm
    K[6:9, 6:9] = Mo
    K[:6, 9:] = J.T
    K[6:9, 9:] = -R.T
    K[9:, :6] = J
    K[9:, 6:9] = -R
    sol = np.linalg.solve(K, np.r_[tau - n, wg, rdxd - b])
    return sol[:6], sol[6:9], sol[9:]


def sample_state(model, data, rng):
    X = np.array([rng.uniform(-0.1, 0.1), rng.uniform(0.0, 0.2), rng.uniform(-0.3, 0.3)])
    Xd = rng.normal(scale=0.5, size=3)
    q = osm.joint_configuration(model, data, X)
    _, _, J, _ = arm_blocks(model, q, np.zeros(6))
    R, _ = grasp_kinematics(model, X, Xd)
    qd = np.linalg.solve(J, R @ Xd)
    return X, Xd, q, qd


def energies(model, q, qd, X, Xd) -> tuple[float, float]:
    T = 0.5 * (model.mass * (Xd[0] ** 2 + Xd[1] ** 2) + model.inertia * Xd[2] ** 2)
    V = -model.mass * (model.gravity[0] * X[0] + model.gravity[1] * X[1])
    for i, arm in enumerate(model.arms):
        ad = arm.create_data()
        s = slice(3 * i, 3 * i + 3)
        T += ra.kinetic_energy(arm, ad, q[s], qd[s])
        V += ra.potential_energy(arm, ad, q[s])
    return T, V


# ------------------------------------------------------------------------------------------
# kinematics and layout
# ------------------------------------------------------------------------------------------
def test_s0_layout_claims(model, data):
    """Closure by the arms' own forward kinematics, and the S0_LAYOUT docstring numbers."""
    ts = np.linspace(0.0, 2.0 * np.pi, 721)
    path = np.c_[0.1 * np.sin(ts), 0.1 * np.cos(ts) + 0.1, np.zeros_like(ts)]
    dets, margins, qmax = [], [], 0.0
    for X in np.vstack([path, [[0.0, 0.0, 0.1]]]):
        q = osm.joint_configuration(model, data, X)
        for i, arm in enumerate(model.arms):
            pose = ra.planar_pose(arm, arm.create_data(), q[3 * i:3 * i + 3], "ee")
            g = model.grasps[i]
            c, s = math.cos(X[2]), math.sin(X[2])
            want = np.array([X[0] + c * g.offset[0] - s * g.offset[1],
                             X[1] + s * g.offset[0] + c * g.offset[1], X[2] + g.angle])
            err = pose - want
            err[2] = math.remainder(err[2], 2.0 * math.pi)
            assert np.abs(err).max() <= IK_ROUNDTRIP
        dets.append(np.abs(osm.jacobian_determinants(model, data, q)).min())
        margins.append(osm.workspace_margin(model, X))
        qmax = max(qmax, float(np.abs(q).max()))
    assert min(dets[:-1]) >= 0.0669 - 1e-4
    assert dets[-1] >= 0.0658 - 1e-4
    assert min(margins) >= 0.071
    assert math.pi - qmax >= 0.83
    # det J of a planar 3R arm is l1 l2 sin q2 (independent closed form)
    q = osm.joint_configuration(model, data, path[100])
    assert np.allclose(osm.jacobian_determinants(model, data, q),
                       0.29 * 0.27 * np.sin(q[[1, 4]]), rtol=0.0, atol=1e-14)


def test_grasp_map_and_object_pose(model, data, rng):
    for _ in range(5):
        X, Xd, q, qd = sample_state(model, data, rng)
        R, rdxd = grasp_kinematics(model, X, Xd)
        assert np.allclose(osm.grasp_map(model, X), R, rtol=0.0, atol=1e-15)
        assert np.allclose(osm.grasp_map_rate(model, X, Xd) @ Xd, rdxd, rtol=0.0, atol=1e-14)
        assert np.allclose(osm.object_pose(model, data, q), X, rtol=0.0, atol=1e-12)
        assert np.allclose(osm.object_velocity(model, data, q, qd), Xd, rtol=0.0, atol=1e-12)
        assert np.abs(osm.closure_residual(model, data, q, X)).max() <= IK_ROUNDTRIP
        assert np.allclose(osm.joint_velocity(model, data, q, X, Xd), qd, rtol=0.0,
                           atol=1e-12)


# ------------------------------------------------------------------------------------------
# dynamics against independent references
# ------------------------------------------------------------------------------------------
def test_accelerations_match_kkt(model, data, rng):
    worst = 0.0
    for _ in range(8):
        X, Xd, q, qd = sample_state(model, data, rng)
        tau = rng.normal(scale=5.0, size=6)
        qdd_ref, Xdd_ref, f_ref = kkt(model, q, qd, X, Xd, tau)
        worst = max(worst, close(osm.accelerations(model, data, q, qd, tau), Xdd_ref,
                                 OBJECT_SPACE_KKT))
        close(osm.grasp_wrenches(model, data, q, qd, tau), f_ref, OBJECT_SPACE_KKT)
        Xdd = osm.accelerations(model, data, q, qd, tau)
        close(osm.joint_accelerations(model, data, q, qd, Xdd), qdd_ref, OBJECT_SPACE_KKT)
    assert worst < OBJECT_SPACE_KKT


def test_accelerations_match_pinocchio_constraint_dynamics(model, data, rng):
    """Both arms and a planar-joint object in one Pinocchio model, ends welded by CONTACT_6D
    (the z / roll / pitch rows are redundant: proximal solver with mu > 0)."""
    full = pin.appendModel(renamed_model(model.arms[0].model, "a1_"),
                           renamed_model(model.arms[1].model, "a2_"), 0, pin.SE3.Identity())
    jo = full.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "object")
    inertia = model.inertia
    full.appendBodyToJoint(jo, pin.Inertia(model.mass, np.zeros(3),
                                           np.diag([inertia] * 3)), pin.SE3.Identity())
    full.gravity = pin.Motion(np.array(model.gravity), np.zeros(3))
    cms = []
    for i, g in enumerate(model.grasps):
        f = full.frames[full.getFrameId(f"a{i + 1}_ee")]
        grasp = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, g.angle),
                        np.array([g.offset[0], g.offset[1], 0.0]))
        cms.append(pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, full, f.parentJoint,
                                            f.placement, jo, grasp, pin.LOCAL))
    cds = [c.createData() for c in cms]
    pdata = full.createData()
    pin.initConstraintDynamics(full, pdata, cms, cds)
    prox = pin.ProximalSettings(1e-13, 1e-8, 100)
    for _ in range(5):
        X, Xd, q, qd = sample_state(model, data, rng)
        tau = rng.normal(scale=5.0, size=6)
        c, s = math.cos(X[2]), math.sin(X[2])
        rot = np.array([[c, -s], [s, c]])
        qf = np.r_[q, X[0], X[1], c, s]
        vf = np.r_[qd, rot.T @ Xd[:2], Xd[2]]  # the planar joint's velocity is body-frame
        ddq = pin.constraintDynamics(full, pdata, qf, vf, np.r_[tau, 0.0, 0.0, 0.0], cms, cds,
                                     prox)
        a = ddq[6:9]
        Xdd_pin = np.r_[rot @ a[:2] + Xd[2] * np.array([-Xd[1], Xd[0]]), a[2]]
        close(osm.accelerations(model, data, q, qd, tau), Xdd_pin, OBJECT_SPACE_KKT)
        # multipliers: wrench on the arm (= -f_o) in the local frame of the arm's ee
        f_o = osm.grasp_wrenches(model, data, q, qd, tau)
        for i, g in enumerate(model.grasps):
            th = X[2] + g.angle
            ce, se = math.cos(th), math.sin(th)
            lam = pdata.lambda_c[6 * i:6 * i + 6]
            F = f_o[3 * i:3 * i + 2]
            want = -np.array([ce * F[0] + se * F[1], -se * F[0] + ce * F[1], f_o[3 * i + 2]])
            close(lam[[0, 1, 5]], want, OBJECT_SPACE_KKT)


def test_terms_energy_identities(model, data, rng):
    """Xd^T M_cr Xd = 2 T (arms + object), G_cr = dV/dX (central differences), M_cr SPD."""
    for _ in range(5):
        X, Xd, q, qd = sample_state(model, data, rng)
        Mcr, c, Gcr = osm.terms(model, data, X, Xd, q)
        assert np.abs(Mcr - Mcr.T).max() <= 1e-14 * np.abs(Mcr).max()
        assert np.linalg.eigvalsh(Mcr).min() > 0.0
        T, _ = energies(model, q, qd, X, Xd)
        close(0.5 * Xd @ Mcr @ Xd, T, NLE_IDENTITY)
        h = 1e-6
        grad = np.zeros(3)
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            Vp = energies(model, osm.joint_configuration(model, data, X + e), qd, X + e, Xd)[1]
            Vm = energies(model, osm.joint_configuration(model, data, X - e), qd, X - e, Xd)[1]
            grad[k] = (Vp - Vm) / (2.0 * h)
        close(Gcr, grad, MDOT_FD)
        # q=None recomputes the same configuration
        for a, b in zip(osm.terms(model, data, X, Xd), (Mcr, c, Gcr), strict=True):
            assert np.allclose(a, b, rtol=0.0, atol=1e-12)


def test_coriolis_matrix_skew_and_bias(model, data, rng):
    h = 1e-6
    for _ in range(4):
        X, Xd, q, _ = sample_state(model, data, rng)
        C = osm.coriolis_matrix(model, data, X, Xd, q)
        _, c, _ = osm.terms(model, data, X, Xd, q)
        close(C @ Xd, c, NLE_IDENTITY)
        Mp = osm.terms(model, data, X + h * Xd, Xd)[0]
        Mm = osm.terms(model, data, X - h * Xd, Xd)[0]
        S = (Mp - Mm) / (2.0 * h) - 2.0 * C
        assert np.abs(S + S.T).max() <= MDOT_FD * max(1.0, np.abs(C).max())
        # and the matrix is NOT trivially skew itself (the test can fail)
        assert np.abs(C).max() > 1e-3


def test_generalized_force_power_and_forward_dynamics(model, data, rng):
    for _ in range(5):
        X, Xd, q, qd = sample_state(model, data, rng)
        tau = rng.normal(scale=5.0, size=6)
        U = osm.generalized_force(model, data, q, tau)
        close(U @ Xd, tau @ qd, NLE_IDENTITY)  # virtual power: U . Xd = tau . qd
        Mcr, c, Gcr = osm.terms(model, data, X, Xd, q)
        close(osm.accelerations(model, data, q, qd, tau), np.linalg.solve(Mcr, U - c - Gcr),
              NLE_IDENTITY)
        close(osm.object_accelerations(model, data, X, Xd, U, q),
              np.linalg.solve(Mcr, U - c - Gcr), NLE_IDENTITY)


# ------------------------------------------------------------------------------------------
# load distribution and internal wrench
# ------------------------------------------------------------------------------------------
def test_grasp_matrix_pinv_and_null_space(model, rng):
    X = np.array([0.02, 0.1, 0.4])
    W = osm.grasp_matrix(model, X)
    Wp = osm.weighted_pinv(model, X)
    N = osm.internal_basis(model, X)
    assert np.allclose(W @ Wp, np.eye(3), rtol=0.0, atol=1e-14)
    assert np.abs(W @ N).max() <= 1e-15
    assert np.linalg.matrix_rank(np.c_[Wp, N]) == 6
    Q = np.diag(1.0 / model._q_weight)
    assert np.abs(N.T @ Q @ Wp).max() <= 1e-14  # Q-orthogonal decomposition
    f = rng.normal(size=6)
    t = osm.internal_wrench(model, X, f)
    close(Wp @ (W @ f) + N @ t, f, 1e-14)
    # tension: grasp 2 pulled along +e (from grasp 1 to 2), grasp 1 along -e
    e = np.array([math.cos(X[2]), math.sin(X[2])])
    tt = osm.internal_wrench(model, X, np.r_[-3.0 * e, 0.0, 3.0 * e, 0.0])
    assert np.allclose(tt, [3.0, 0.0, 0.0], rtol=0.0, atol=1e-14)
    assert math.isclose(osm.max_internal_force_n(model, X, N @ [3.0, 4.0, 7.0]), 5.0,
                        rel_tol=1e-14)
    # the weighted solution is invariant to the unit of length (mm instead of m)
    mm_model = osm.ObjectSpaceModel(model.arms, [(1e3 * g.offset[0], 1e3 * g.offset[1],
                                                  g.angle) for g in model.grasps],
                                    model.mass, model.inertia)
    Wp_mm = osm.weighted_pinv(mm_model, np.array([20.0, 100.0, 0.4]))
    S = np.array([1.0, 1.0, 1e3])  # U in (N, N, N mm) = S U
    D = np.tile(S, 2)  # f in (N, N, N mm, ...) = D f
    assert np.allclose(Wp_mm, D[:, None] * Wp / S[None, :], rtol=1e-12, atol=1e-15)


def test_distribute_reproduces_motion_and_internal_wrench(model, data, rng):
    for k in range(6):
        X, Xd, q, qd = sample_state(model, data, rng)
        U = rng.normal(scale=[5.0, 5.0, 1.0])
        t = None if k % 2 == 0 else rng.normal(scale=[10.0, 5.0, 1.0])
        tau = osm.distribute(model, data, q, qd, U, internal=t)
        close(osm.generalized_force(model, data, q, tau), U, NLE_IDENTITY)
        _, Xdd_ref, f_ref = kkt(model, q, qd, X, Xd, tau)
        Mcr, c, Gcr = osm.terms(model, data, X, Xd, q)
        close(Xdd_ref, np.linalg.solve(Mcr, U - c - Gcr), OBJECT_SPACE_KKT)
        t_got = osm.internal_wrench(model, X, f_ref)
        close(t_got, np.zeros(3) if t is None else t, OBJECT_SPACE_KKT)
        if t is None:
            # no squeezing: the true grasp wrenches are the weighted minimum-norm solution
            Uo = np.diag([M_BEAM, M_BEAM, M_BEAM * L_BEAM ** 2 / 12.0]) @ Xdd_ref + np.array(
                [0.0, M_BEAM * G, 0.0])
            close(f_ref, osm.weighted_pinv(model, X) @ Uo, OBJECT_SPACE_KKT)
            assert osm.max_internal_force_n(model, X, f_ref) <= OBJECT_SPACE_KKT * max(
                1.0, np.abs(f_ref).max())


def test_statics_hold_at_rest(model, data):
    X = np.array([0.0, 0.1, 0.0])
    q = osm.joint_configuration(model, data, X)
    Mcr, c, Gcr = osm.terms(model, data, X, np.zeros(3), q)
    assert np.abs(c).max() == 0.0
    tau = osm.distribute(model, data, q, np.zeros(6), Gcr)
    _, Xdd, f = kkt(model, q, np.zeros(6), X, np.zeros(3), tau)
    assert np.abs(Xdd).max() <= OBJECT_SPACE_KKT
    w = M_BEAM * G
    close(f, [0.0, w / 2, 0.0, 0.0, w / 2, 0.0], OBJECT_SPACE_KKT)  # symmetric beam, level
    # tilted and squeezed: vertical forces still carry the weight, horizontal ones cancel
    X = np.array([0.05, 0.12, 0.3])
    q = osm.joint_configuration(model, data, X)
    Gcr = osm.terms(model, data, X, np.zeros(3), q)[2]
    tau = osm.distribute(model, data, q, np.zeros(6), Gcr, internal=[20.0, -3.0, 0.5])
    _, Xdd, f = kkt(model, q, np.zeros(6), X, np.zeros(3), tau)
    assert np.abs(Xdd).max() <= OBJECT_SPACE_KKT
    assert abs(f[1] + f[4] - w) <= OBJECT_SPACE_KKT * w
    assert abs(f[0] + f[3]) <= OBJECT_SPACE_KKT * w
    close(osm.internal_wrench(model, X, f), [20.0, -3.0, 0.5], OBJECT_SPACE_KKT)
    # G_cr = A^T G_m + G_o: the static torques are the arms' gravity plus J^T f
    Gm = np.concatenate([ra.gravity(a, a.create_data(), q[3 * i:3 * i + 3])
                         for i, a in enumerate(model.arms)])
    _, _, J, _ = arm_blocks(model, q, np.zeros(6))
    close(tau, Gm + J.T @ f, OBJECT_SPACE_KKT)


# ------------------------------------------------------------------------------------------
# S0 open-loop check (slow, rigid-object model)
# ------------------------------------------------------------------------------------------
def test_s0_open_loop_constant_force(model, data):
    U = np.array([184.7, 41.7, 23.8])
    X0 = np.array([0.0, 0.0, 0.1])
    q0 = osm.joint_configuration(model, data, X0)
    # initial acceleration: M_cr^-1 (U - G_cr), and the KKT plant driven by distribute(U)
    Mcr, c, Gcr = osm.terms(model, data, X0, np.zeros(3), q0)
    a0 = osm.object_accelerations(model, data, X0, np.zeros(3), U)
    close(a0, np.linalg.solve(Mcr, U - Gcr), NLE_IDENTITY)
    tau = osm.distribute(model, data, q0, np.zeros(6), U)
    close(kkt(model, q0, np.zeros(6), X0, np.zeros(3), tau)[1], a0, OBJECT_SPACE_KKT)

    def rhs(t, y):
        return np.r_[y[3:], osm.object_accelerations(model, data, y[:3], y[3:], U)]

    def leave(t, y):
        return osm.workspace_margin(model, y[:3]) - 0.01  # 1 cm from a reach boundary

    leave.terminal = True
    sol = solve_ivp(rhs, (0.0, 1.5), np.r_[X0, 0.0, 0.0, 0.0], method="RK45", rtol=1e-9,
                    atol=1e-9, events=leave, dense_output=False, max_step=0.01)
    assert sol.status in (0, 1)
    Xs, Xds = sol.y[:3].T, sol.y[3:].T
    # energy balance of the conservative closed chain driven by a constant object-space force
    E = []
    for X, Xd in zip(Xs, Xds, strict=True):
        q = osm.joint_configuration(model, data, X)
        T, V = energies(model, q, osm.joint_velocity(model, data, q, X, Xd), X, Xd)
        E.append((T, V, U @ (X - X0)))
    E = np.array(E)
    scale = np.max(np.abs(E[:, 0]) + np.abs(E[:, 1] - E[0, 1]))
    drift = np.abs(E[:, 0] + E[:, 1] - E[:, 2] - (E[0, 0] + E[0, 1]))
    assert drift.max() <= OBJECT_SPACE_ENERGY * scale
    print(f"\nS0 open loop: t_end = {sol.t[-1]:.4f} s (status {sol.status}), "
          f"x0 in [{Xs[:, 0].min():.4g}, {Xs[:, 0].max():.4g}] m, "
          f"y0 in [{Xs[:, 1].min():.4g}, {Xs[:, 1].max():.4g}] m, "
          f"theta in [{Xs[:, 2].min():.4g}, {Xs[:, 2].max():.4g}] rad, "
          f"energy drift {drift.max() / scale:.2e}")


# ------------------------------------------------------------------------------------------
# errors
# ------------------------------------------------------------------------------------------
def test_singular_and_unreachable(model, data):
    X = np.array([0.0, 0.1, 0.0])
    q = osm.joint_configuration(model, data, X)
    q[1] = 0.0  # arm 1 stretched: det J_1 = l1 l2 sin q2 = 0
    with pytest.raises(SingularConfigurationError, match="det J"):
        osm.terms(model, data, X, np.zeros(3), q)
    with pytest.raises(UnreachablePoseError, match="arm 1") as info:
        osm.joint_configuration(model, data, np.array([-1.5, 0.0, 0.0]))
    assert info.value.arm == 0
    with pytest.raises(UnreachablePoseError):
        osm.object_accelerations(model, data, np.array([0.0, 2.0, 0.0]), np.zeros(3),
                                 np.zeros(3))


def test_bad_input(model, data):
    with pytest.raises(ShapeError, match=r"expected shape \(3,\)"):
        osm.terms(model, data, np.zeros(4), np.zeros(3))
    with pytest.raises(ShapeError, match=r"expected shape \(6,\)"):
        osm.accelerations(model, data, np.zeros(5), np.zeros(6), np.zeros(6))
    with pytest.raises(NonPhysicalError):
        osm.terms(model, data, np.array([0.0, np.nan, 0.0]), np.zeros(3))
    with pytest.raises(AttributeError):
        model.mass = 1.0  # type: ignore[misc]
    arms = model.arms
    with pytest.raises(NonPhysicalError, match="object_mass"):
        osm.ObjectSpaceModel(arms, model.grasps, 0.0, 1.0)
    with pytest.raises(ShapeError, match="expected 2"):
        osm.ObjectSpaceModel(arms[:1], model.grasps, 1.0, 1.0)
    with pytest.raises(NonPhysicalError, match="distinct"):
        osm.ObjectSpaceModel(arms, [(0.1, 0.0), (0.1, 0.0)], 1.0, 1.0)
    other_g = load_arm("s0_arm", gravity=(0.0, 0.0, -9.81))
    with pytest.raises(NonPhysicalError, match="gravity"):
        osm.ObjectSpaceModel((arms[0], other_g), model.grasps, 1.0, 1.0)
    tilted = load_arm("s0_arm", base=((0.0, 0.0, 0.0), (0.3, 0.0, 0.0)), gravity=(0, -9.81, 0))
    with pytest.raises(NonPhysicalError, match="planar"):
        osm.ObjectSpaceModel((arms[0], tilted), model.grasps, 1.0, 1.0)
