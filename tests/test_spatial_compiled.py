"""The spatial floating-frame beam from modal inertia invariants (flexdyn.beam.
spatial_invariants, numpy) against the point sums they reorder, its compiled kernel
(flexdyn.beam.spatial_kernels) against the numpy reference, M SPD and the energy-rate
identity; the compiled spatial assembly (flexdyn.assembly.spatial_kernels: terms, KKT,
projection, the fused RK4 loop under joint PD laws) against the numpy reference path with
Pinocchio arms and numpy beams, over a short dual-arm-3d-beam run."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.assembly import spatial as S
from flexdyn.beam import floating as fl
from flexdyn.beam import spatial_invariants as si
from flexdyn.beam import spatial_kernels as sk
from flexdyn.beam.analytic import AnalyticBasis, AnalyticTorsionBasis
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.beam.stacked import StackedBasis
from flexdyn.runners.assembly import build_assembly3d, run_assembly
from flexdyn.scenario.loader import load_scenario
from tolerances import (
    INVARIANT_ENERGY_RATE_REL,
    INVARIANT_EQUIV_REL,
    KERNEL_EQUIV_REL,
    SPATIAL_COMPILED_RUN_REL,
)

L = 0.6


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    s = float(np.max(np.abs(b), initial=0.0))
    return float(np.max(np.abs(a - b), initial=0.0)) / (s if s > 0 else 1.0)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("dual-arm-3d-beam")


def _held(scenario, terms: str, backend: str, **kw) -> fl.FloatingBeam3D:
    """The shipped tube's Craig-Bampton body (7 coordinates), with a tip body, damping and an
    oblique gravity added so that every term is exercised."""
    asm, _, _ = build_assembly3d(scenario)
    b0 = asm.by_name["tube"].body
    return fl.FloatingBeam3D(b0.basis, s_ref=b0.s_ref, s_origin=b0.s_origin, terms=terms,
                             backend=backend, gravity=[0.4, -0.3, -9.81], tip_mass=0.05,
                             tip_inertia=np.diag([1e-4, 2e-4, 3e-4]),
                             damping=np.diag(0.01 * (1.0 + np.arange(b0.n))),
                             points={"left": 0.0, "mid": L / 2, "right": L}, **kw)


def _cantilever(terms: str, backend: str) -> fl.FloatingBeam3D:
    """Analytic clamped-free modes in both planes and in torsion, tip body, root frame."""
    props = BeamProperties.from_material(L, ALUMINIUM, Section.rect(0.02, 0.008))
    tip = (3e-5, 2e-4, 1.5e-4)
    basis = StackedBasis(
        AnalyticBasis(props, "clamped-free", 2, plane="v", tip_mass=0.05, tip_inertia=tip[2]),
        AnalyticBasis(props, "clamped-free", 2, plane="w", tip_mass=0.05, tip_inertia=tip[1]),
        AnalyticTorsionBasis(props, "clamped-free", 2, tip_polar_inertia=tip[0]))
    return fl.FloatingBeam3D(basis, terms=terms, backend=backend, tip_mass=0.05,
                             tip_inertia=tip, damping=np.diag(np.full(6, 0.02)),
                             gravity=[0.0, -9.81, -1.0], points={"tip": L})


def _state(body: fl.FloatingBeam3D, rng) -> tuple[np.ndarray, np.ndarray]:
    """Deflections up to 0.2 L (foreshortening a few % of L), fast rates, any orientation."""
    mp = body._mass_points
    eta = rng.normal(size=body.n)
    eta *= 0.2 * L / np.max(np.abs(np.r_[mp.phi_v @ eta, mp.phi_w @ eta]))
    quat = rng.normal(size=4)
    q = np.r_[rng.normal(size=3), quat / np.linalg.norm(quat), eta]
    v = np.r_[rng.normal(size=3), 3.0 * rng.normal(size=3),
              40.0 * np.abs(eta).max() * rng.normal(size=body.n)]
    return q, v


def _makers(scenario):  # noqa: ANN202
    return [lambda t, b: _held(scenario, t, b), _cantilever]


@pytest.mark.parametrize("which", [0, 1], ids=["held", "cantilever"])
@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_invariants_equal_point_sums(scenario, which, backend) -> None:
    make = _makers(scenario)[which]
    ref = make("points", "numpy")
    body = make("invariants", backend)
    rng = np.random.default_rng(11)
    dr, db = ref.create_data(), body.create_data()
    worst = 0.0
    for _ in range(4):
        q, v = _state(ref, rng)
        el = np.zeros(ref.nv)
        el[6:] = ref.K @ q[7:] + ref.D @ v[6:]  # elastic forces would hide the rest
        Mr, br = ref.mass_matrix(dr, q).copy(), ref.bias(dr, q, v).copy()
        errs = [_rel(body.mass_matrix(db, q), Mr), _rel(body.bias(db, q, v) - el, br - el)]
        V = ref.potential_energy(dr, q)
        scale = ref.mass_total * 9.9 * (np.abs(q[:3]).sum() + L) + 0.5 * q[7:] @ ref.K @ q[7:]
        errs.append(abs(body.potential_energy(db, q) - V) / scale)
        Q = rng.normal(size=ref.nv)
        errs.append(_rel(body.forward_dynamics(db, q, v, Q), ref.forward_dynamics(dr, q, v, Q))
                    / np.linalg.cond(Mr))
        worst = max(worst, *errs)
    assert worst <= INVARIANT_EQUIV_REL, worst


def test_frame_sums_equal_point_sums_without_body_terms(scenario) -> None:
    """The invariant sums alone (no rotors, no tip) equal sum m J^T J and sum m J^T (Jdot v -
    R^T g) over the mass points, formed here directly from the point Jacobians."""
    body = _held(scenario, "points", "numpy")
    inv = si.spatial_invariants(body.m, body._mass_points.a, body._mass_points.phi_v,
                                body._mass_points.phi_w, body._mass_points.S)
    rng = np.random.default_rng(5)
    data = body.create_data()
    mp = body._mass_points
    for _ in range(3):
        q, v = _state(body, rng)
        eta, etad, w = q[7:], v[6:], v[3:6]
        _, r, R = body._kin(data, q)
        MJ = data.Jf.T @ (body._m3 * data.Jf)
        W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
        rd = data.J[:, :, 6:] @ etad
        ca = W @ (W @ r + 2.0 * rd)
        ca[0] -= np.einsum("i,gij,j->g", etad, mp.S, etad)
        gF = R.T @ body.gravity
        ca -= gF[:, None]
        bJ = (body._m3flat * ca.reshape(-1)) @ data.Jf
        M, b = si.frame_sums(inv, eta, etad, w, gF)
        assert _rel(M, MJ) <= INVARIANT_EQUIV_REL
        assert _rel(b, bJ) <= INVARIANT_EQUIV_REL


def test_kernel_points_equal_numpy_points(scenario) -> None:
    ref = _held(scenario, "points", "numpy")
    body = _held(scenario, "invariants", "numba")
    pts = ("left", "mid", "right", 0.17)
    spec = body.kernel_spec(pts)
    work = sk.beam3d_work(spec)
    data = ref.create_data()
    rng = np.random.default_rng(2)
    for _ in range(3):
        q, v = _state(ref, rng)
        sk.evaluate(spec, work, q, v, sk.ALL)
        for k, p in enumerate(pts):
            assert _rel(work.oMp[k], ref.point_pose(data, q, p).homogeneous) <= KERNEL_EQUIV_REL
            assert _rel(work.J[k], ref.point_jacobian(data, q, p)) <= KERNEL_EQUIV_REL
            assert _rel(work.Jdv[k], ref.point_bias(data, q, v, p)) <= KERNEL_EQUIV_REL


@pytest.mark.parametrize("which", [0, 1], ids=["held", "cantilever"])
def test_mass_matrix_spd_and_energy_rate(scenario, which) -> None:
    """M symmetric positive definite; dE/dt = v^T Q - etad^T D etad along the motion
    (E = T + V, M a + b = Q) at Q = b (a = 0): along (q (+) t v, v) this is
    v^T Mdot v / 2 + dV/dq v = v^T b - etad^T D etad, i.e. the bias consistent with M and V
    (Mdot - 2C skew along v); fourth-order central difference, step h (a = 0 keeps the stiff
    modes' time scale out of the difference)."""
    body = _makers(scenario)[which]("invariants", "numba")
    data = body.create_data()
    rng = np.random.default_rng(3)
    h = 1e-5
    worst = 0.0
    for _ in range(3):
        q, v = _state(body, rng)
        M = body.mass_matrix(data, q).copy()
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0
        b = body.bias(data, q, v).copy()
        Q = b.copy()
        a = body.forward_dynamics(data, q, v, Q).copy()
        assert np.max(np.abs(a)) <= 1e-12 * np.max(np.abs(b)) * np.linalg.cond(M)

        def E(t: float, q=q, v=v, a=a) -> float:  # noqa: ANN001
            qt = body.integrate(q, t * v)
            vt = v + t * a
            return body.kinetic_energy(data, qt, vt) + body.potential_energy(data, qt)

        dE = (8.0 * (E(h) - E(-h)) - (E(2 * h) - E(-2 * h))) / (12.0 * h)
        power = v @ Q - fl.dissipation_power(body, data, q, v)
        worst = max(worst, abs(dE - power) / (abs(v @ Q) + abs(v @ b)))
    assert worst <= INVARIANT_ENERGY_RATE_REL, worst


def _reference_assembly(scenario):  # noqa: ANN202
    """The shipped assembly rebuilt with Pinocchio arms and numpy beams (the reference
    bodies), and the compiled one."""
    asm, q0, _ = build_assembly3d(scenario)
    bodies = []
    for b in asm.bodies:
        if isinstance(b, S.ArmBody3D):
            bodies.append(S.ArmBody3D(b.arm, b.damping, backend="pinocchio"))
        else:
            fb = b.body
            bodies.append(S.FlexBody3D(b.name, fl.FloatingBeam3D(
                fb.basis, s_ref=fb.s_ref, s_origin=fb.s_origin, gravity=fb.gravity,
                points={p: fb.station(p).s[0] for p in fb.point_names}, backend="numpy",
                terms="points")))
    return S.Assembly3D(bodies, asm.welds), asm, q0


def test_compiled_assembly_equals_reference(scenario) -> None:
    ref, asm, q0 = _reference_assembly(scenario)
    rng = np.random.default_rng(8)
    for _ in range(2):
        q = asm.integrate(q0, 1e-3 * rng.normal(size=asm.nv))
        v = 0.3 * rng.normal(size=asm.nv)
        tau = 5.0 * rng.normal(size=asm.nv)
        for x, y in zip(S.evaluate(asm, q, v, "compiled"), S.evaluate(ref, q, v, "reference"),
                        strict=True):
            assert _rel(x, y) <= KERNEL_EQUIV_REL or np.max(np.abs(x - y)) < 1e-15
        a, lam = S.constrained_dynamics(asm, q, v, tau, "compiled")
        ar, lr = S.constrained_dynamics(ref, q, v, tau, "reference")
        assert _rel(a, ar) <= SPATIAL_COMPILED_RUN_REL  # Schur complement vs dense LU
        assert _rel(lam, lr) <= SPATIAL_COMPILED_RUN_REL
        qc, vc = S.project(asm, q, v, path="compiled")
        qr, vr = S.project(ref, q, v, path="reference")
        _, _, phi, A, _ = S.evaluate(ref, qr, vr, "reference")
        assert np.max(np.abs(phi)) < 1e-13  # the projection's own tolerance
        assert np.max(np.abs(A @ vr)) <= SPATIAL_COMPILED_RUN_REL * np.max(np.abs(v))
        assert _rel(qc, qr) <= KERNEL_EQUIV_REL
        assert _rel(vc, vr) <= SPATIAL_COMPILED_RUN_REL


def test_dual_arm_short_run_compiled_equals_reference(scenario) -> None:
    """20 RK4 steps of the shipped scenario through the fused compiled loop and through the
    Python loop on the reference path: the same arithmetic up to round-off."""
    short = scenario.with_overrides({"simulation.duration": 0.005,
                                     "simulation.output_dt": 0.0025, "outputs.plots": False})
    runs = {p: run_assembly(short.with_overrides({"analysis.path": p}), progress=False)["main"]
            for p in ("compiled", "reference")}
    c, r = runs["compiled"], runs["reference"]
    assert c.metrics["path"] == "compiled" and r.metrics["path"] == "reference"
    assert c.metrics["rhs_calls"] == r.metrics["rhs_calls"] == 80
    assert c.metrics["fused_steps"] == 20 and "fused_steps" not in r.metrics
    for ch in ("q", "v", "lam", "tau", "kinetic_energy", "work_in"):
        assert _rel(c[ch], r[ch]) <= SPATIAL_COMPILED_RUN_REL, ch
    assert c.metrics["max_constraint_residual_m"] < 1e-9


def test_compiled_output_sample_equals_reference(scenario) -> None:
    """The compiled output sample (flexdyn.assembly.spatial_kernels.record: joint PD torques,
    multipliers, energies, weld residuals from one kernel call) against the numpy reference
    system's outputs, at states off the welds and at speed."""
    from flexdyn.control.joint_pd import JointPD

    ref, asm, q0 = _reference_assembly(scenario)
    laws, pds = [], []
    for i, b in enumerate(b for b in asm.bodies if isinstance(b, S.ArmBody3D)):
        qs, vs = asm.qslices[b.name], asm.vslices[b.name]
        amp = np.zeros(b.nv)
        amp[0] = 0.05 * (-1) ** i
        laws.append(S.JointPDLaw(b.name, 200.0, 20.0, q0[qs], amp, 0.2, True))
        pds.append((qs, vs, JointPD(b.arm, q0[qs], 200.0, 20.0, amplitude=amp,
                                    frequency=0.2)))

    def torque(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau = np.zeros(asm.nv)
        for qs, vs, law in pds:
            tau[vs] = law(t, q[qs], v[vs])
        return tau

    compiled = S.AssemblySystem3D(asm, joint_laws=laws, path="compiled")
    reference = S.AssemblySystem3D(ref, torque=torque, path="reference")
    rng = np.random.default_rng(21)
    for t in (0.0, 0.37):
        q = asm.integrate(q0, 1e-3 * rng.normal(size=asm.nv))
        v = 0.3 * rng.normal(size=asm.nv)
        x = np.concatenate([q, v, [0.2, 0.1]])
        got, want = compiled.outputs(t, x), reference.outputs(t, x)
        assert set(got) == set(want)
        assert want["residual_m"] > 1e-6 and want["residual_rad"] > 1e-6  # off the welds
        for ch in want:
            assert _rel(got[ch], want[ch]) <= SPATIAL_COMPILED_RUN_REL, ch
