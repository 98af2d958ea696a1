"""Compiled (numba) kernels against the numpy reference paths: the planar floating beam
(flexdyn.beam.floating_kernels, FloatingBeam(backend=...)), the planar assembly (same module,
Assembly(backend=...)) and the planar-chain arm kernel (chain_terms, against Pinocchio
through flexdyn.rigid.arm.planar_terms). Same model, same equations, different summation order: the
results agree to round-off (KERNEL_EQUIV_REL, relative to the largest entry of each array)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.assembly import planar
from flexdyn.beam import floating as fl
from flexdyn.beam import floating_kernels as kk
from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.fem_basis import CraigBamptonBasis
from flexdyn.beam.section import ALUMINIUM, BeamProperties, Section
from flexdyn.errors import NonPhysicalError, ShapeError
from flexdyn.rigid import arm as A
from helpers import REPO
from tolerances import KERNEL_EQUIV_REL

L = 0.8
PROPS = BeamProperties.from_material(L, ALUMINIUM, Section.rect(0.02, 0.006))
N_STATES = 6


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    scale = float(np.max(np.abs(b), initial=0.0))
    return float(np.max(np.abs(a - b), initial=0.0)) / (scale if scale > 0 else 1.0)


def _residual(K, x, rhs) -> float:
    """Normwise backward error of x for K x = rhs (independent of the conditioning of K)."""
    r = K @ x - rhs
    return float(np.linalg.norm(r) / (np.linalg.norm(K, 2) * np.linalg.norm(x)
                                      + np.linalg.norm(rhs)))


@pytest.fixture
def reference_backends(monkeypatch):
    """Context in which new FloatingBeam / Assembly objects default to the numpy reference."""
    def use(backend: str) -> None:
        monkeypatch.setattr(fl, "DEFAULT_BACKEND", backend)
        monkeypatch.setattr(planar, "DEFAULT_BACKEND", backend)
    return use


def _root_beam(n: int, foreshortening: bool, backend: str) -> fl.FloatingBeam:
    basis = AnalyticBasis(PROPS, "clamped-free", n, tip_mass=0.05, tip_inertia=2e-4)
    D = np.diag(0.01 * (1.0 + np.arange(n)))
    return fl.FloatingBeam(basis, tip_mass=0.05, tip_inertia=2e-4, damping=D,
                           foreshortening=foreshortening, backend=backend,
                           gravity=(0.3, -9.81), points={"tip": L, "mid": L / 2})


def _chord_beam(n: int, foreshortening: bool, backend: str) -> fl.FloatingBeam:
    """S0's held beam: Craig-Bampton (end slopes + n - 2 fixed-interface modes), chord frame."""
    cb = CraigBamptonBasis(PROPS, 8, fixed=[(0.0, "v"), (L, "v")],
                           interface=[(0.0, "theta"), (L, "theta")], n_modes=max(n - 2, 0))
    return fl.FloatingBeam(cb, s_ref=L / 2, s_origin=L / 2, foreshortening=foreshortening,
                           backend=backend, points={"left": 0.0, "mid": L / 2, "right": L})


@pytest.mark.parametrize("make", [_root_beam, _chord_beam], ids=["root", "chord"])
@pytest.mark.parametrize("foreshortening", [True, False])
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_beam_kernel_matches_numpy(make, foreshortening, n, rng):
    if make is _chord_beam and n < 2:
        pytest.skip("the Craig-Bampton basis has the two interface slopes")
    ref = make(n, foreshortening, "numpy")
    ker = make(n, foreshortening, "numba")
    assert ref.backend == "numpy" and ker.backend == "numba"
    dr, dk = ref.create_data(), ker.create_data()
    points = tuple(ref.point_names) + (0.37 * L,)
    worst = worst_solve = worst_res = 0.0
    for _ in range(N_STATES):
        q = np.concatenate([rng.normal(size=3), 0.03 * rng.normal(size=ref.n)])
        v = np.concatenate([rng.normal(size=3), rng.normal(size=ref.n)])
        Q = rng.normal(size=ref.nv)
        Mr, br, pr = ref.planar_terms(dr, q, v, points)
        Mk, bk, pk = ker.planar_terms(dk, q, v, points)
        errs = [_rel(Mk, Mr), _rel(bk, br)]
        for (p1, J1, a1), (p2, J2, a2) in zip(pk, pr, strict=True):
            errs += [_rel(p1, p2), _rel(J1, J2), _rel(a1, a2)]
        errs.append(_rel(ker.mass_matrix(dk, q), ref.mass_matrix(dr, q)))
        errs.append(_rel(ker.bias(dk, q, v), ref.bias(dr, q, v)))
        errs.append(abs(ker.kinetic_energy(dk, q, v) - ref.kinetic_energy(dr, q, v))
                    / ref.kinetic_energy(dr, q, v))
        worst = max(worst, *errs)
        assert np.allclose(Mk, Mk.T, rtol=0.0, atol=0.0)  # written symmetric
        # accelerations: a solve with M, whose conditioning amplifies the round-off of the terms
        Mr = ref.mass_matrix(dr, q).copy()
        rhs = Q - ref.bias(dr, q, v)
        ak, ar = ker.forward_dynamics(dk, q, v, Q), ref.forward_dynamics(dr, q, v, Q)
        worst_solve = max(worst_solve, _rel(ak, ar) / np.linalg.cond(Mr))
        worst_res = max(worst_res, _residual(Mr, ak, rhs))
    assert worst <= KERNEL_EQUIV_REL, worst
    assert worst_solve <= KERNEL_EQUIV_REL * 1e-3, worst_solve
    assert worst_res <= KERNEL_EQUIV_REL, worst_res


def test_beam_kernel_returns_fresh_arrays(rng):
    """planar_terms keeps its return semantics: results are not overwritten by the next call."""
    body = _root_beam(3, True, "numba")
    data = body.create_data()
    q, v = rng.normal(size=body.nv) * 0.05, rng.normal(size=body.nv)
    M1, b1, p1 = body.planar_terms(data, q, v, ("tip",))
    keep = (M1.copy(), b1.copy(), [x.copy() for x in p1[0]])
    body.planar_terms(data, q + 0.1, v + 0.1, ("tip",))
    assert np.array_equal(M1, keep[0]) and np.array_equal(b1, keep[1])
    assert all(np.array_equal(x, y) for x, y in zip(p1[0], keep[2], strict=True))


def test_backend_argument_is_checked():
    basis = AnalyticBasis(PROPS, "clamped-free", 2)
    with pytest.raises(NonPhysicalError, match="backend"):
        fl.FloatingBeam(basis, backend="fortran")
    with pytest.raises(NonPhysicalError, match="backend"):
        planar.Assembly([], [], backend="fortran")


def test_wrap_kernel_is_ieee_remainder(rng):
    xs = np.concatenate([rng.normal(size=2000) * 30.0, rng.normal(size=200) * 1e-9,
                         [0.0, 3.2, -3.2, 2 * math.pi, -2 * math.pi, 1e5, 7 * math.pi + 1e-3]])
    got = np.array([kk._wrap(x) for x in xs])
    want = np.array([math.remainder(x, 2 * math.pi) for x in xs])
    assert np.array_equal(got, want)


@pytest.mark.parametrize("yaw", [0.0, math.pi, 0.7])
def test_chain_kernel_matches_pinocchio(rng, yaw):
    from flexdyn.rigid.robots import load_arm

    arm = load_arm("s0_arm", base=((0.5, -0.26, 0.0), (0.0, 0.0, yaw)),
                   gravity=(0.3, -9.81, 0.0))
    # the end effector, a mid-chain body frame and the base frame (fixed: zero Jacobian)
    frames = (arm.ee_frame_id, arm.frame_id(arm.frame_names[-3]), arm.frame_id(
        arm.frame_names[0]))
    nv = arm.nv
    damp = np.array([0.3, 0.2, 0.1])
    par, sgn, o0, c0, m, izz, fb, f0, g = A.planar_chain_spec(arm, frames)
    assert fb[-1] == -1 and fb[0] == nv - 1
    data = arm.create_data()
    for _ in range(N_STATES):
        q, v = rng.uniform(-np.pi, np.pi, nv), rng.normal(size=nv)
        M, h, pts = A.planar_terms(arm, data, q, v, frames)
        h = h + damp * v
        off, kp = 2, 1
        Mo, ho = np.zeros((nv + 4, nv + 4)), np.zeros(nv + 4)
        pose, PJ, pb = (np.zeros((len(frames) + 2, 3)), np.zeros((len(frames) + 2, 3, nv + 4)),
                        np.zeros((len(frames) + 2, 3)))
        V = kk.chain_terms(q, v, par, sgn, o0, c0, m, izz, damp, fb, f0, g, off, Mo, ho, kp,
                           pose, PJ, pb)
        # J: the gravity potential's scale m g x 1 m (in-plane gravity here; the kernel's V
        # leaves out the constant -sum m g_z z that the assembly adds, AssemblySystem)
        V_scale = np.abs(m).sum() * np.linalg.norm(g) * 1.0
        assert abs(V - A.potential_energy(arm, data, q)) <= KERNEL_EQUIV_REL * V_scale
        assert _rel(Mo[off:off + nv, off:off + nv], M) <= KERNEL_EQUIV_REL
        assert _rel(ho[off:off + nv], h) <= KERNEL_EQUIV_REL
        for k, (p, J, a) in enumerate(pts):
            assert _rel(pose[kp + k], p) <= KERNEL_EQUIV_REL
            assert _rel(PJ[kp + k][:, off:off + nv], J) <= KERNEL_EQUIV_REL
            assert _rel(pb[kp + k], a) <= KERNEL_EQUIV_REL
        assert not PJ[kp][:, :off].any() and not PJ[kp][:, off + nv:].any()


def _compare_assemblies(ref: planar.Assembly, ker: planar.Assembly, states, rng
                        ) -> tuple[float, float, float]:
    """(worst relative difference of the terms, worst relative difference of the solved
    quantities divided by cond(KKT), worst backward error of the kernel solutions in the
    reference equations)."""
    terms = solve = resid = 0.0
    n = ref.nv
    for q, v in states:
        tau = rng.normal(size=n)
        er = [x.copy() for x in planar.evaluate(ref, q, v)]
        ek = planar.evaluate(ker, q, v)
        terms = max(terms, *(_rel(a, b) for a, b in zip(ek[:2] + ek[3:], er[:2] + er[3:],
                                                        strict=True)))
        # phi is a difference of poses (~0 on the constraint manifold): round-off is relative to
        # the poses, not to phi itself
        scale = max(float(np.max(np.abs(er[2]), initial=0.0)),
                    float(np.max(np.abs(ker._pose), initial=0.0)))
        terms = max(terms, float(np.max(np.abs(ek[2] - er[2]), initial=0.0)) / scale)
        pr = planar.dissipation_power(ref, q, v)
        terms = max(terms, abs(planar.dissipation_power(ker, q, v) - pr) / max(abs(pr), 1e-300))
        for bg in ((0.0, 0.0), (30.0, 0.7)):
            ar, lr = planar.constrained_dynamics(ref, q, v, tau, bg)
            K, rhs = ref._K.copy(), ref._rhs.copy()
            ak, lk = planar.constrained_dynamics(ker, q, v, tau, bg)
            cond = np.linalg.cond(K)
            solve = max(solve, _rel(ak, ar) / cond, _rel(lk, lr) / cond)
            resid = max(resid, _residual(K, np.concatenate([ak, lk]), rhs))
        qn = q + 1e-4 * rng.normal(size=n)
        qr, vr = planar.project(ref, qn, v)
        qk, vk = planar.project(ker, qn, v)
        terms = max(terms, _rel(qk, qr))
        solve = max(solve, _rel(vk, vr) / cond)
    return terms, solve, resid


def _check(worst: tuple[float, float, float]) -> None:
    terms, solve, resid = worst
    assert terms <= KERNEL_EQUIV_REL, worst
    # forward error of a solve = conditioning x input round-off (~1e-15): scaled by cond(K)
    assert solve <= KERNEL_EQUIV_REL * 1e-3, worst
    assert resid <= KERNEL_EQUIV_REL, worst


def test_s0_assembly_matches_numpy(reference_backends, rng):
    from flexdyn.runners.assembly import build_assembly
    from flexdyn.scenario.loader import load_scenario

    def build(backend):
        reference_backends(backend)
        sc = load_scenario("s0-passive")
        sc.data["beams"][0]["modes"] = 4
        sc.data["beams"][0]["retardation_time"] = 1e-4  # damped beam: D etadot in the bias
        return build_assembly(sc)

    ref, q0, _ = build("numpy")
    ker, _, _ = build("numba")
    assert ker.backend == "numba" and ker._ftab.shape[0] == 1  # the beam is compiled
    assert [p[0] for p in ker._plan] == [planar._CHAIN, planar._CHAIN]
    states = [(q0 + 0.05 * rng.normal(size=ref.nv), rng.normal(size=ref.nv))
              for _ in range(N_STATES)]
    _check(_compare_assemblies(ref, ker, states, rng))
    # the integrable system gives the same right-hand side
    x = np.concatenate([states[0][0], states[0][1], [0.0, 0.0]])
    fr = planar.AssemblySystem(ref).rhs(0.0, x)
    cond = np.linalg.cond(ref._K)
    fk = planar.AssemblySystem(ker).rhs(0.0, x)
    assert _rel(fk, fr) <= KERNEL_EQUIV_REL * 1e-3 * cond


def test_flexarm_matches_numpy(reference_backends, rng):
    from flexdyn.flexarm import FlexArm, FlexArmSystem, FlexibleJoint

    urdf = REPO / "urdf" / "two_link_flexible.urdf"

    def build(backend):
        reference_backends(backend)
        return FlexArm(urdf, n_modes=3, modal_damping_ratio=0.02,
                       joints=[None, FlexibleJoint(stiffness=40.0, damping=0.1)])

    ref, ker = build("numpy"), build("numba")
    states = []
    for _ in range(N_STATES):
        nu = np.concatenate([rng.uniform(-np.pi, np.pi, ref.nj), 0.02 * rng.normal(size=ref.nd),
                             rng.uniform(-1, 1, ref.nm)])
        states.append(ref.configure(nu, rng.normal(size=ref.n_nu)))
    _check(_compare_assemblies(ref.asm, ker.asm, states, rng))
    x = np.concatenate([states[0][0], states[0][1], [0.0, 0.0]])
    tau = lambda t, q, v: np.array([0.3, -0.2])  # noqa: E731
    fr = FlexArmSystem(ref, tau).rhs(0.0, x)
    cond = np.linalg.cond(ref.asm._K)
    assert _rel(FlexArmSystem(ker, tau).rhs(0.0, x), fr) <= KERNEL_EQUIV_REL * 1e-3 * cond


class _HubFlex(planar.FlexBody):
    """A FlexBody with constant extra terms declared through ``constant_terms`` (the compiled
    assembly path adds them) and the same terms written as a ``terms`` override below."""

    def __init__(self, name, body, dM, db):
        super().__init__(name, body)
        self._dM, self._db = dM, db

    def constant_terms(self):
        return self._dM, self._db


class _HubFlexOverride(planar.FlexBody):
    def __init__(self, name, body, dM, db):
        super().__init__(name, body)
        self._dM, self._db = dM, db

    def terms(self, q, v, points):
        M, b, pts = super().terms(q, v, points)
        return M + self._dM, b + self._db, pts


def test_constant_terms_hook(rng):
    """A subclass declaring constant_terms stays compiled and equals the terms override."""
    beam = _root_beam(3, True, "numba")
    dM = np.zeros((beam.nv, beam.nv))
    dM[0, 0] = dM[1, 1] = 0.4
    dM[2, 2] = 3e-3
    dM[0, 2] = dM[2, 0] = 0.01  # off-diagonal too: added after the rotation to world axes
    db = np.zeros(beam.nv)
    db[:2] = (0.1, 0.4 * 9.81)
    ground = planar.RigidBody2D("ground", 1.0, 1.0)

    def asm(cls):
        b = cls("beam", _root_beam(3, True, "numba"), dM, db)
        return planar.Assembly([ground, b], [planar.Attachment("pin", "pin", "ground", (0.0, 0.0),
                                                               "beam", 0.0)])
    a1, a2 = asm(_HubFlex), asm(_HubFlexOverride)
    assert a1._ftab.shape[0] == 1 and a2._ftab.shape[0] == 0
    states = [(rng.normal(size=a1.nv) * 0.05, rng.normal(size=a1.nv)) for _ in range(N_STATES)]
    _check(_compare_assemblies(a2, a1, states, rng))


def test_assembly_shape_errors():
    from flexdyn.runners.assembly import build_assembly
    from flexdyn.scenario.loader import load_scenario

    asm, q0, _ = build_assembly(load_scenario("s0-passive"))
    with pytest.raises(ShapeError):
        planar.evaluate(asm, q0[:-1], np.zeros(asm.nv - 1))
    with pytest.raises(ValueError):
        planar.constrained_dynamics(asm, q0, np.zeros(asm.nv), np.zeros(asm.nv + 1))
