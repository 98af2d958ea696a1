"""Base-parameter regressor of the cooperative object-space model
(flexdyn.assembly.regressor).

Independent references: the object-space model of flexdyn.assembly.object_space (``terms``:
CRBA / nle / classical accelerations; ``coriolis_matrix``: Pinocchio's Coriolis matrix and
Jacobian time variation), the S0 Table 1 numbers of the URDF (analytic base parameters),
finite differences of M_cr along consistent motions (skewness), and a second planar arm with
off-axis joints and centres of mass (grouping rules with p_y != 0 and rotated frames).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from flexdyn.assembly import object_space as osm
from flexdyn.assembly import regressor as rg
from flexdyn.errors import (
    NonPhysicalError,
    ShapeError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from flexdyn.rigid.robots import load_arm
from flexdyn.studies.s0.model import s0_model
from flexdyn.studies.s3.model import s3_initial_estimate
from tolerances import (
    MDOT_FD,
    NLE_IDENTITY,
    REGRESSOR_IDENTITY,
    REGRESSOR_NULL,
    REGRESSOR_RANK_COND,
)

N_STATES = 25


@pytest.fixture(scope="module")
def model() -> osm.ObjectSpaceModel:
    return s0_model()


@pytest.fixture(scope="module")
def reg(model: osm.ObjectSpaceModel) -> rg.ObjectRegressor:
    return rg.ObjectRegressor(model)


def random_pose(model: osm.ObjectSpaceModel, rng: np.random.Generator) -> np.ndarray:
    """A pose near S0's path (radius 0.1 m circle about (0, 0.1)), at least 3 cm inside the
    workspace (rejection sampling on workspace_margin)."""
    while True:
        phi = rng.uniform(0.0, 2.0 * math.pi)
        X = np.array([0.1 * math.sin(phi) + rng.uniform(-0.03, 0.03),
                      0.1 * math.cos(phi) + 0.1 + rng.uniform(-0.03, 0.03),
                      rng.uniform(-0.3, 0.3)])
        if osm.workspace_margin(model, X) > 0.03:
            return X


def states(model: osm.ObjectSpaceModel, rng: np.random.Generator, n: int = N_STATES):
    """n consistent states (X, q, Xd, Xd_r, Xdd_r), velocities O(1) m/s, rad/s (Xd_r != Xd)."""
    d = model.create_data()
    out = []
    for _ in range(n):
        X = random_pose(model, rng)
        q = osm.joint_configuration(model, d, X)
        assert np.max(np.abs(osm.closure_residual(model, d, q, X))) < 1e-12
        Xd, Xd_r, Xdd_r = rng.normal(size=(3, 3)) * np.array([0.5, 0.5, 1.0])
        Xdd_r = Xdd_r * 5.0
        out.append((X, q, Xd, Xd_r, Xdd_r))
    return out


def reference(model, d, X, q, Xd, Xd_r, Xdd_r):
    """(M Xdd_r + C Xd_r + G, scale) from object_space; scale = sum of the term magnitudes."""
    M, c, G = osm.terms(model, d, X, Xd, q)
    C = osm.coriolis_matrix(model, d, X, Xd, q)
    assert np.allclose(C @ Xd, c, rtol=0.0, atol=NLE_IDENTITY * max(1.0, np.abs(c).max()))
    parts = (M @ Xdd_r, C @ Xd_r, G)
    return sum(parts), max(float(np.abs(t).max()) for t in parts)


# ------------------------------------------------------------------------------------------
# the identity
# ------------------------------------------------------------------------------------------
def test_identity_random_states(model, reg, rng):
    """Y theta_true = M_cr Xdd_r + C_cr Xd_r + G_cr with Xd_r != Xd (base and full
    regressors), against object_space.terms / coriolis_matrix."""
    d, od = reg.create_data(), model.create_data()
    worst = 0.0
    for X, q, Xd, Xd_r, Xdd_r in states(model, rng):
        ref, scale = reference(model, od, X, q, Xd, Xd_r, Xdd_r)
        Y = rg.regressor(reg, d, X, Xd, Xd_r, Xdd_r, q)
        assert Y.shape == (3, 20)
        Yf = rg.full_regressor(reg, d, X, Xd, Xd_r, Xdd_r, q)
        assert Yf.shape == (3, 62)
        for val in (Y @ reg.theta_true, Yf @ reg.theta_full):
            err = float(np.abs(val - ref).max()) / scale
            worst = max(worst, err)
            assert err <= REGRESSOR_IDENTITY, f"relative error {err:.2e}"
    print(f"regressor identity: worst relative error {worst:.2e} over {N_STATES} states")


def test_reduces_to_forward_model(model, reg, rng):
    """Xd_r = Xd, Xdd_r = Xdd: Y theta = M_cr Xdd + c_cr + G_cr (terms only, whose velocity
    terms come from nle and classical accelerations, not from a Coriolis matrix)."""
    d, od = reg.create_data(), model.create_data()
    for X, q, Xd, _, Xdd in states(model, rng, 10):
        M, c, G = osm.terms(model, od, X, Xd, q)
        scale = max(np.abs(M @ Xdd).max(), np.abs(c).max(), np.abs(G).max())
        err = np.abs(rg.regressor(reg, d, X, Xd, Xd, Xdd, q) @ reg.theta_true
                     - (M @ Xdd + c + G)).max() / scale
        assert err <= REGRESSOR_IDENTITY


def test_q_none_solves_ik(model, reg, rng):
    d = reg.create_data()
    X, q, Xd, Xd_r, Xdd_r = states(model, rng, 1)[0]
    Y0 = rg.regressor(reg, d, X, Xd, Xd_r, Xdd_r, q)
    Y1 = rg.regressor(reg, d, X, Xd, Xd_r, Xdd_r)
    assert np.allclose(Y0, Y1, rtol=0.0, atol=REGRESSOR_IDENTITY * np.abs(Y0).max())


def test_linear_in_reference(model, reg, rng):
    """Y - Y(Xd_r = 0, Xdd_r = 0) is linear in (Xd_r, Xdd_r); Y is affine in Xdd_r with the
    gravity part as offset (a + b = 1 combinations are exact without subtracting it)."""
    d = reg.create_data()
    X, q, Xd, _, _ = states(model, rng, 1)[0]
    z = np.zeros(3)
    Y0 = rg.regressor(reg, d, X, Xd, z, z, q)
    v1, v2, a1, a2 = rng.normal(size=(4, 3))
    a, b = 0.7, -2.3
    lhs = rg.regressor(reg, d, X, Xd, a * v1 + b * v2, a * a1 + b * a2, q) - Y0
    rhs = (a * (rg.regressor(reg, d, X, Xd, v1, a1, q) - Y0)
           + b * (rg.regressor(reg, d, X, Xd, v2, a2, q) - Y0))
    scale = np.abs(rhs).max()
    assert np.abs(lhs - rhs).max() <= REGRESSOR_IDENTITY * scale
    # Xdd only, a + b = 1: no offset to remove
    lhs = rg.regressor(reg, d, X, Xd, v1, 0.25 * a1 + 0.75 * a2, q)
    rhs = 0.25 * rg.regressor(reg, d, X, Xd, v1, a1, q) + 0.75 * rg.regressor(
        reg, d, X, Xd, v1, a2, q)
    assert np.abs(lhs - rhs).max() <= REGRESSOR_IDENTITY * np.abs(rhs).max()
    # and it is NOT linear in the actual velocity Xd (C_cr depends on it): the test can fail
    Yd = rg.regressor(reg, d, X, 2.0 * Xd, v1, a1, q) - Y0
    assert np.abs(Yd - 2.0 * (rg.regressor(reg, d, X, Xd, v1, a1, q) - Y0)).max() > 1e-3 * (
        np.abs(Yd).max())


def model_matrices(reg, d, X, q, Xd):
    """M_cr, C_cr(X, Xd), G_cr rebuilt from the regressor alone (columns by unit references)."""
    th = reg.theta_true
    z = np.zeros(3)
    G = rg.regressor(reg, d, X, Xd, z, z, q) @ th
    M = np.empty((3, 3))
    C = np.empty((3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        M[:, k] = rg.regressor(reg, d, X, Xd, z, e, q) @ th - G
        C[:, k] = rg.regressor(reg, d, X, Xd, e, z, q) @ th - G
    return M, C, G


def test_skew_symmetry_via_regressor(model, reg, rng):
    """d/dt M_cr - 2 C_cr skew-symmetric with M_cr and C_cr taken from the regressor: Mdot by
    central differences along the consistent motion X(t) = X + t Xd (q(t) by IK)."""
    d, od = reg.create_data(), model.create_data()
    h = 1e-6
    worst = 0.0
    for X, q, Xd, _, _ in states(model, rng, 8):
        M, C, _ = model_matrices(reg, d, X, q, Xd)
        Mp, _, _ = model_matrices(reg, d, X + h * Xd, osm.joint_configuration(
            model, od, X + h * Xd), Xd)
        Mm, _, _ = model_matrices(reg, d, X - h * Xd, osm.joint_configuration(
            model, od, X - h * Xd), Xd)
        Mdot = (Mp - Mm) / (2.0 * h)
        S = Mdot - 2.0 * C
        scale = max(1.0, np.abs(Mdot).max(), np.abs(C).max())
        sym = np.abs(S + S.T).max() / scale
        worst = max(worst, sym)
        assert sym <= MDOT_FD, f"|S + S^T| / scale = {sym:.2e}"
        assert abs(Xd @ S @ Xd) <= MDOT_FD * scale * (Xd @ Xd)
        # C_cr from the regressor is object_space.coriolis_matrix
        Cref = osm.coriolis_matrix(model, od, X, Xd, q)
        assert np.abs(C - Cref).max() <= REGRESSOR_IDENTITY * scale
        # and it is not symmetric-part-free by accident: Mdot itself is not skew
        assert np.abs(Mdot + Mdot.T).max() > 1e3 * MDOT_FD * scale
    print(f"skew symmetry of Mdot - 2C from the regressor: worst {worst:.2e}")


def test_pinocchio_coriolis_is_christoffel(model, rng):
    """The polarisation the regressor uses, C(q, v) w = [c(v + w) - c(v) - c(w)] / 2, equals
    Pinocchio's computeCoriolisMatrix for these arms (what object_space.coriolis_matrix uses)."""
    for arm in model.arms:
        pm = arm.model
        pd = pm.createData()
        z = np.zeros(3)
        for _ in range(10):
            q, v, w = rng.uniform(-math.pi, math.pi, 3), rng.normal(size=3), rng.normal(size=3)
            g = pin.computeGeneralizedGravity(pm, pd, q)

            c = [pin.rnea(pm, pd, q, u, z) - g for u in (v + w, v, w)]
            pol = 0.5 * (c[0] - c[1] - c[2])
            Cw = pin.computeCoriolisMatrix(pm, pd, q, v) @ w
            assert np.abs(pol - Cw).max() <= NLE_IDENTITY * max(1.0, np.abs(Cw).max())


# ------------------------------------------------------------------------------------------
# base parameters
# ------------------------------------------------------------------------------------------
def test_theta_true_from_s0_table(reg, model):
    """Base parameters from S0 Table 1 (lengths, masses, centroidal izz, centres of mass at the
    link mid-points as documented in urdf/s0_arm.urdf), independent of Pinocchio's parser."""
    ell = (0.29, 0.27, 0.13)
    mass = (1.50, 1.04, 0.13)
    izz = (1.06e-2, 9.38e-3, 8.15e-5)
    arm = []
    for j in range(3):
        distal = sum(mass[j + 1:])
        arm += [izz[j] + mass[j] * (ell[j] / 2) ** 2 + (ell[j] ** 2 * distal if j < 2 else 0.0),
                mass[j] * ell[j] / 2 + (ell[j] * distal if j < 2 else 0.0), 0.0]
    expected = np.array(arm + arm + [0.68, 0.68 * 0.45 ** 2 / 12.0])
    assert np.allclose(reg.theta_true, expected, rtol=1e-13, atol=1e-15)
    assert reg.n_params == 20 and len(reg.names) == 20 and reg.theta_true.shape == (20,)
    assert reg.names[0] == "arm1.ZZR1 [kg m^2]" and reg.names[18] == "object.m [kg]"
    assert all("[" in n for n in reg.names)


def stacked(reg, model, rng, n, full=False):
    d = reg.create_data()
    f = rg.full_regressor if full else rg.regressor
    return np.vstack([f(reg, d, X, Xd, Xd_r, Xdd_r, q)
                      for X, q, Xd, Xd_r, Xdd_r in states(model, rng, n)])


def test_open_arm_base_parameters_minimal(model, rng):
    """Each arm ALONE: its 9 base columns of Pinocchio's joint-torque regressor over random
    (q, v, a) have full rank 9 (unit columns, bounded condition number), and the full 30
    columns have rank 9 too: the grouping is the minimal set of the open chain."""
    pm = model.arms[0].model
    pd = pm.createData()
    Yf = np.vstack([pin.computeJointTorqueRegressor(pm, pd, *rng.normal(size=(3, 3)))
                    for _ in range(40)])
    Yb = Yf[:, rg._ARM_COLS]
    s = np.linalg.svd(Yb / np.linalg.norm(Yb, axis=0), compute_uv=False)
    print(f"open-chain arm base regressor 120 x 9: cond {s[0] / s[-1]:.3e} (unit columns)")
    assert s[0] / s[-1] <= REGRESSOR_RANK_COND
    sf = np.linalg.svd(Yf[:, np.linalg.norm(Yf, axis=0) > 0], compute_uv=False)
    assert sf[8] / sf[0] > 1.0 / REGRESSOR_RANK_COND ** 2 and sf[9] / sf[0] < REGRESSOR_NULL


def test_closed_chain_rank_14_and_null_basis(reg, model, rng):
    """In the closed chain the stacked object-space regressor (180 x 20, 60 random consistent
    states) has rank 14: Y null_basis = 0 for the six analytic null directions, the six smallest
    singular values (unit columns) are round-off, and restricted to the complement of the null
    space it is well conditioned. The full 62-column regressor has the same rank 14."""
    W = stacked(reg, model, rng, 60)
    N = reg.null_basis
    assert N.shape == (20, 6) and np.linalg.matrix_rank(N) == 6 and reg.n_identifiable == 14
    yn = np.abs(W @ N).max() / np.abs(W).max()
    assert yn <= REGRESSOR_NULL
    s = np.linalg.svd(W / np.linalg.norm(W, axis=0), compute_uv=False)
    assert s[13] / s[0] > 1.0 / REGRESSOR_RANK_COND and s[14] / s[0] < REGRESSOR_NULL
    Q = np.linalg.svd(reg.identifiable_projector)[0][:, :14]
    sq = np.linalg.svd(W @ Q, compute_uv=False)
    cond = sq[0] / sq[-1]
    print(f"closed chain: |Y N| / |Y| = {yn:.1e}; singular values 14, 15 (unit columns) "
          f"{s[13] / s[0]:.2e}, {s[14] / s[0]:.1e}; cond on the identifiable subspace {cond:.1f}")
    assert cond <= REGRESSOR_RANK_COND
    Wf = stacked(reg, model, np.random.default_rng(7), 60, full=True)
    sf = np.linalg.svd(Wf[:, np.linalg.norm(Wf, axis=0) > 0], compute_uv=False)
    assert sf[13] / sf[0] > 1.0 / REGRESSOR_RANK_COND ** 2 and sf[14] / sf[0] < REGRESSOR_NULL
    # identifiable error: blind to the null directions, not to the rest
    th = reg.theta_true + N @ rng.normal(size=6)
    assert rg.identifiable_error_rel(reg, th) < 1e-14
    assert rg.param_error_rel(reg, th) > 0.1


def test_reduction_exact(reg, model, rng):
    """Y_full theta_full = Y_base (base_map^T theta_full) for RANDOM full parameters (every
    out-of-plane and mass column included), and Y_full = Y_base base_map^T entry by entry."""
    d = reg.create_data()
    K = reg.base_map.T
    assert reg.base_map.shape == (62, 20)
    assert np.array_equal(reg.base_map[reg.base_columns], np.eye(20))
    for X, q, Xd, Xd_r, Xdd_r in states(model, rng, 10):
        Yf = rg.full_regressor(reg, d, X, Xd, Xd_r, Xdd_r, q)
        Y = rg.regressor(reg, d, X, Xd, Xd_r, Xdd_r, q)
        scale = np.abs(Yf).max()
        assert np.abs(Yf - Y @ K).max() <= REGRESSOR_IDENTITY * scale
        th = rng.normal(size=62)
        assert abs(Yf @ th - Y @ (K @ th)).max() <= REGRESSOR_IDENTITY * scale * 62


OFFSET_URDF = """<?xml version="1.0"?>
<robot name="offset3r">
  <link name="base_link"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="100" velocity="10"/></joint>
  <link name="l1"><inertial><origin xyz="0.12 0.03 0.01" rpy="0 0 0"/><mass value="1.3"/>
    <inertia ixx="1e-3" ixy="1e-4" ixz="2e-4" iyy="8e-3" iyz="-1e-4" izz="9e-3"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.25 0.05 0.02" rpy="0 0 0.4"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="100" velocity="10"/></joint>
  <link name="l2"><inertial><origin xyz="0.1 -0.02 0" rpy="0 0 0"/><mass value="0.9"/>
    <inertia ixx="5e-4" ixy="0" ixz="0" iyy="6e-3" iyz="0" izz="6e-3"/></inertial></link>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.22 -0.03 0" rpy="0 0 -0.2"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="100" velocity="10"/></joint>
  <link name="l3"><inertial><origin xyz="0.05 0.01 0" rpy="0 0 0"/><mass value="0.2"/>
    <inertia ixx="1e-5" ixy="0" ixz="0" iyy="2e-4" iyz="0" izz="2e-4"/></inertial></link>
  <joint name="je" type="fixed"><parent link="l3"/><child link="ee"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/></joint>
  <link name="ee"/>
</robot>
"""


def test_grouping_general_planar_geometry(tmp_path, rng):
    """Grouping rules with p_y != 0, rotated joint frames, off-axis centres of mass and
    out-of-plane inertia: the reduction is exact, MYR_j != 0, each arm's 9 base parameters are
    minimal, and the analytic closed-chain null directions hold at consistent states."""
    path = tmp_path / "offset3r.urdf"
    path.write_text(OFFSET_URDF)
    arms = [load_arm(path, base=((x, -0.2, 0.0), (0.0, 0.0, yaw)), name=f"a{i}",
                     gravity=(0.0, -9.81, 0.0))
            for i, (x, yaw) in enumerate(((-0.4, 0.0), (0.4, math.pi)))]
    m = osm.ObjectSpaceModel(arms, ((-0.2, 0.0), (0.2, 0.0, math.pi)), 0.5, 0.01)
    reg = rg.ObjectRegressor(m)
    assert np.abs(reg.theta_true[[2, 5, 8]]).min() > 1e-3  # MYR_j of arm 1 non-zero
    d = reg.create_data()
    K = reg.base_map.T
    rows = []
    for _ in range(40):  # joint-space identity: q need not close the chain
        q = rng.uniform(-math.pi, math.pi, 6)
        X = rng.normal(size=3)
        Xd, Xd_r, Xdd_r = rng.normal(size=(3, 3))
        try:
            Yf = rg.full_regressor(reg, d, X, Xd, Xd_r, Xdd_r, q)
        except SingularConfigurationError:
            continue
        Y = rg.regressor(reg, d, X, Xd, Xd_r, Xdd_r, q)
        assert np.abs(Yf - Y @ K).max() <= REGRESSOR_IDENTITY * np.abs(Yf).max()
        rows.append(Y)
    assert len(rows) >= 30
    # open-chain minimality with this geometry (rank 9 per arm)
    pm = arms[0].model
    pd = pm.createData()
    Yb = np.vstack([pin.computeJointTorqueRegressor(pm, pd, *rng.normal(size=(3, 3)))[
        :, rg._ARM_COLS] for _ in range(40)])
    s = np.linalg.svd(Yb / np.linalg.norm(Yb, axis=0), compute_uv=False)
    assert s[0] / s[-1] <= REGRESSOR_RANK_COND
    # closed-chain null directions at CONSISTENT states: poses around (0, 0.1, 0), both arms
    # by damped least squares (solve_ik) from a fixed start (elbows as in S0)
    od = m.create_data()
    q_start = np.array([1.8, -1.8, -0.3, -2.2, 1.6, 0.4])
    worst, n_ok = 0.0, 0
    for _ in range(20):
        X = np.array([rng.uniform(-0.03, 0.03), rng.uniform(0.07, 0.15), rng.uniform(-0.1, 0.1)])
        try:
            q = osm.joint_configuration(m, od, X, q0=q_start)
        except (UnreachablePoseError, SingularConfigurationError):
            continue
        if np.abs(osm.closure_residual(m, od, q, X)).max() > 1e-10:
            continue
        Y = rg.regressor(reg, d, X, *rng.normal(size=(3, 3)), q)
        worst = max(worst, np.abs(Y @ reg.null_basis).max() / np.abs(Y).max())
        n_ok += 1
    assert n_ok >= 10
    assert worst <= REGRESSOR_NULL


# ------------------------------------------------------------------------------------------
# S3 mapping, errors, speed
# ------------------------------------------------------------------------------------------
def test_s3_initial_estimate_and_error(reg):
    th0 = s3_initial_estimate(reg)
    assert th0.shape == (20,)
    assert np.array_equal(th0[:9], th0[9:18])  # identical arms
    assert th0[0] == 0.11 and th0[18] == 0.16 and th0[19] == 0.01
    assert rg.param_error_rel(reg, reg.theta_true) == 0.0
    expected = math.sqrt(sum((a - b) ** 2 for a, b in zip(th0, reg.theta_true, strict=True))
                         / sum(b * b for b in reg.theta_true))
    e0 = rg.param_error_rel(reg, th0)
    assert e0 == pytest.approx(expected, rel=1e-14)
    print(f"S3 initial estimate: param_error_rel = {e0:.4f}")
    with pytest.raises(ShapeError):
        rg.param_error_rel(reg, th0[:19])


def test_errors_and_immutability(model, reg):
    d = reg.create_data()
    z = np.zeros(3)
    X = np.array([0.0, 0.1, 0.0])
    with pytest.raises(ShapeError):
        rg.regressor(reg, d, X[:2], z, z, z)
    with pytest.raises(ShapeError):
        rg.regressor(reg, d, X, z, z, z, q=np.zeros(5))
    with pytest.raises(NonPhysicalError):
        rg.regressor(reg, d, X, np.array([np.nan, 0, 0]), z, z)
    with pytest.raises(SingularConfigurationError):  # both arms stretched: det J_i = 0
        rg.regressor(reg, d, X, z, z, z, q=np.zeros(6))
    with pytest.raises(ShapeError):
        rg.ObjectRegressor("not a model")  # type: ignore[arg-type]
    with pytest.raises(AttributeError):
        reg.n_params = 3
    with pytest.raises(ValueError):
        reg.theta_true[0] = 1.0
    horizontal = s0_model(gravity=(0.0, 0.0, -9.81))
    with pytest.raises(NonPhysicalError, match="plane of motion"):
        rg.ObjectRegressor(horizontal)
