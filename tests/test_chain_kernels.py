"""Compiled serial-chain arm terms (flexdyn.rigid.chain) against Pinocchio on every kind of
chain the kernels accept: the S0 arm, UR5, Panda with its two prismatic fingers (nq 9), the
two-link flexible arm's rigid skeleton, a double pendulum on continuous joints (nq 4, nv 2),
and placed bases with oblique gravity; random states from a fixed seed. Also: damping and
armature, one compiled version for every chain and parameter set, the kernels' argument
counts, and the named errors."""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from flexdyn.errors import FlexdynError, ShapeError, UnknownFrameError, UnsupportedJointError
from flexdyn.rigid import chain as C
from flexdyn.rigid.arm import ArmModel
from flexdyn.rigid.robots import load_arm, resolve_urdf
from tolerances import CHAIN_PINOCCHIO_REL

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
N_STATES = 4
G_PLANAR = (0.0, -9.81, 0.0)
G_SPATIAL = (0.0, 0.0, -9.81)
BASE = ((0.4, -0.25, 0.6), (0.3, -0.5, 1.1))  # xyz (m), rpy (rad): every axis rotated
CASES = {
    "s0_arm": ("s0_arm", None, G_PLANAR),
    "ur5": ("ur5", None, G_SPATIAL),
    "panda": ("panda", None, G_SPATIAL),
    "two_link_flexible": ("two_link_flexible", None, G_PLANAR),
    "continuous": ("double_pendulum_continuous", None, G_SPATIAL),
    "ur5_placed": ("ur5", BASE, G_SPATIAL),
    "panda_placed_oblique_g": ("panda", BASE, (1.2, -0.7, -9.7)),
}


def _rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    scale = float(np.max(np.abs(b), initial=0.0))
    return float(np.max(np.abs(a - b), initial=0.0)) / (scale if scale > 0 else 1.0)


def _states(arm: ArmModel, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(N_STATES):
        yield arm.random_configuration(rng), rng.uniform(-2.0, 2.0, arm.nv)


def _pinocchio(model: pin.Model, q: np.ndarray, v: np.ndarray, fids) -> dict:
    d = model.createData()
    out = {"M": pin.crba(model, d, q).copy(), "nle": pin.nonLinearEffects(model, d, q, v).copy(),
           "g": pin.computeGeneralizedGravity(model, d, q).copy(),
           "T": pin.computeKineticEnergy(model, d, q, v),
           "U": pin.computePotentialEnergy(model, d, q)}
    pin.computeJointJacobians(model, d, q)
    pin.forwardKinematics(model, d, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, d)
    out["oMi"] = np.array([d.oMi[j].homogeneous for j in range(1, model.njoints)])
    out["oMf"] = np.array([d.oMf[f].homogeneous for f in fids]).reshape(-1, 4, 4)
    out["J"] = np.array([pin.getFrameJacobian(model, d, f, LWA) for f in fids]
                        ).reshape(-1, 6, model.nv)
    out["Jdv"] = np.array([pin.getFrameClassicalAcceleration(model, d, f, LWA).vector
                           for f in fids]).reshape(-1, 6)
    g = model.gravity.linear
    # scale of the potential's terms: sum_k m_k |g| |c_k|
    out["U_scale"] = sum(model.inertias[j].mass * np.linalg.norm(g)
                         * np.linalg.norm(d.oMi[j].act(model.inertias[j].lever))
                         for j in range(1, model.njoints))
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_arm_terms_equal_pinocchio(case: str) -> None:
    source, base, gravity = CASES[case]
    arm = load_arm(source, base=base, gravity=gravity, locked_joints=[])  # every joint: fingers too
    fids = list(range(arm.model.nframes))  # every frame, the world-fixed ones included
    spec = C.chain_spec(arm, fids)
    work = C.chain_work(spec)
    assert spec.frame_ids.tolist() == fids
    worst = 0.0
    for k, (q, v) in enumerate(_states(arm, seed=len(case))):
        ref = _pinocchio(arm.model, q, v, fids)
        C.arm_terms(spec, work, q, v)
        errs = {key: _rel(getattr(work, key), ref[key])
                for key in ("M", "nle", "g", "oMi", "oMf", "J", "Jdv")}
        T_scale = max(abs(ref["T"]), 1e-300)
        errs["T"] = abs(work.energy[0] - ref["T"]) / T_scale
        errs["U"] = abs(work.energy[1] - ref["U"]) / ref["U_scale"]
        assert max(errs.values()) < CHAIN_PINOCCHIO_REL, (case, k, errs)
        assert np.array_equal(work.M, work.M.T)
        worst = max(worst, *errs.values())
        # the single-purpose calls give the same numbers as the fused one
        fused = {key: getattr(work, key).copy() for key in ("M", "nle", "g", "J", "Jdv")}
        C.mass_matrix(spec, work, q)
        C.gravity_torque(spec, work, q)
        C.bias_forces(spec, work, q, v)
        C.frame_jacobians(spec, work, q)
        C.frame_bias_accelerations(spec, work, q, v)
        for key, val in fused.items():
            np.testing.assert_array_equal(getattr(work, key), val, err_msg=key)
        work.oMf[...] = np.nan
        C.forward_kinematics(spec, work, q)
        assert _rel(work.oMf, ref["oMf"]) < CHAIN_PINOCCHIO_REL
        T, U = C.energies(spec, work, q, v)
        assert (T, U) == (work.energy[0], work.energy[1])
        assert abs(T - ref["T"]) / T_scale < CHAIN_PINOCCHIO_REL
    print(f"{case}: worst relative difference to Pinocchio {worst:.2e}")


def test_damping_and_armature_from_a_plain_pinocchio_model() -> None:
    """A pin.Model used as it is: the armature enters M and T as in Pinocchio 3+, the spec's
    damping D adds D v to nle (Pinocchio's nle has none)."""
    model = load_arm("panda", locked_joints=[]).model.copy()
    rng = np.random.default_rng(7)
    model.armature = rng.uniform(0.01, 0.2, model.nv)
    damping = rng.uniform(0.1, 2.0, model.nv)
    spec = C.chain_spec(model, ["panda_hand_tcp", "panda_leftfinger"], damping=damping)
    work = C.chain_work(spec)
    q = pin.randomConfiguration(model)
    v = rng.uniform(-2.0, 2.0, model.nv)
    fids = [model.getFrameId("panda_hand_tcp"), model.getFrameId("panda_leftfinger")]
    ref = _pinocchio(model, q, v, fids)
    C.arm_terms(spec, work, q, v)
    assert _rel(work.M, ref["M"]) < CHAIN_PINOCCHIO_REL
    bare = C.chain_spec(load_arm("panda", locked_joints=[]).model)
    bare_work = C.chain_work(bare)
    C.mass_matrix(bare, bare_work, q)
    assert _rel(work.M - bare_work.M, np.diag(model.armature)) < CHAIN_PINOCCHIO_REL
    assert _rel(work.nle, ref["nle"] + damping * v) < CHAIN_PINOCCHIO_REL
    assert abs(work.energy[0] - ref["T"]) / ref["T"] < CHAIN_PINOCCHIO_REL
    assert _rel(work.J, ref["J"]) < CHAIN_PINOCCHIO_REL
    scalar = C.chain_spec(model, damping=0.5)
    assert np.all(scalar.damping == 0.5)


def test_one_compiled_version_serves_every_chain_and_parameter_set() -> None:
    """A second arm with other masses, base and gravity, a different robot and a different
    frame list reuse the compiled code: the dispatcher's signature count stays at one."""
    kernel = C.KERNELS["evaluate"]
    arm = load_arm("ur5")
    spec = C.chain_spec(arm, ["tool0"])
    work = C.chain_work(spec)
    q, v = next(_states(arm, seed=1))
    C.arm_terms(spec, work, q, v)
    n0 = len(kernel.signatures)
    assert n0 == 1, kernel.signatures
    heavy = arm.model.copy()
    for j in range(1, heavy.njoints):
        Y = heavy.inertias[j]
        heavy.inertias[j] = pin.Inertia(2.5 * Y.mass, Y.lever + 0.01, 2.5 * Y.inertia)
    other = ArmModel(heavy, name="ur5_heavy", base=BASE, gravity=(0.0, -9.81, 0.0))
    panda = load_arm("panda", locked_joints=[])
    for a, frames in ((other, ["tool0", "wrist_1_link"]), (panda, []),
                      (load_arm("double_pendulum_continuous"), [0])):
        s = C.chain_spec(a, frames, damping=0.1)
        w = C.chain_work(s)
        qq, vv = next(_states(a, seed=2))
        C.arm_terms(s, w, qq, vv)
        C.mass_matrix(s, w, qq)
        C.energies(s, w, qq, vv)
        kernel(s, w, qq, vv, C.WHAT["all"])  # the dispatcher itself: same types
        ref = _pinocchio(a.model, qq, vv, s.frame_ids.tolist())
        assert _rel(w.M, ref["M"]) < CHAIN_PINOCCHIO_REL
    assert len(kernel.signatures) == n0


def test_kernels_take_at_most_twelve_arguments() -> None:
    module = inspect.getmodule(C.KERNELS["evaluate"].py_func)
    kernels = {name: obj for name, obj in vars(module).items() if hasattr(obj, "py_func")}
    assert set(C.KERNELS) <= set(kernels) and len(kernels) >= 8
    counts = {name: len(inspect.signature(k.py_func).parameters) for name, k in kernels.items()}
    assert max(counts.values()) <= 12, counts


def test_named_errors() -> None:
    path, _ = resolve_urdf("ur5")
    floating = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    with pytest.raises(UnsupportedJointError) as err:
        C.chain_spec(floating)
    assert err.value.got == "JointModelFreeFlyer" and isinstance(err.value, ValueError)
    arm = load_arm("ur5")
    with pytest.raises(UnknownFrameError):
        C.chain_spec(arm, ["no_such_frame"])
    with pytest.raises(UnknownFrameError):
        C.chain_spec(arm.model, [10_000])
    with pytest.raises(ShapeError):
        C.chain_spec(arm, damping=np.ones(5))
    with pytest.raises(FlexdynError):
        C.chain_spec(arm, damping=[np.nan] * 6)
    spec = C.chain_spec(arm, ["tool0"])
    work = C.chain_work(spec)
    with pytest.raises(ShapeError) as err:
        C.arm_terms(spec, work, np.zeros(5), np.zeros(6))
    assert err.value.expected == (6,) and err.value.got == (5,)
    with pytest.raises(ShapeError):
        panda = load_arm("panda", locked_joints=[])
        C.arm_terms(spec, C.chain_work(C.chain_spec(panda, ["panda_hand_tcp"])),
                    np.zeros(6), np.zeros(6))
    joints = spec.joints.copy()
    joints[3, 0] = 5  # a parent after its child: the kernels would read unset placements
    joints.setflags(write=False)
    with pytest.raises(ShapeError):
        C.chain_work(spec._replace(joints=joints))
    assert not spec.mass.flags.writeable  # constants are read-only, and must be
    with pytest.raises(ShapeError):
        C.chain_work(spec._replace(mass=spec.mass.copy()))


def test_reduced_model_with_locked_fingers() -> None:
    """Panda with its fingers locked by Pinocchio's reduced model (nq 7) is a chain like any
    other: the fingers' bodies are folded into the hand."""
    arm = load_arm("panda", locked_joints=[], base=BASE)
    model = arm.model
    locked = [model.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    q_lock = pin.neutral(model)
    q_lock[7:] = 0.02
    reduced = pin.buildReducedModel(model, locked, q_lock)
    assert reduced.nq == 7
    spec = C.chain_spec(reduced, ["panda_hand_tcp"], damping=0.0)
    work = C.chain_work(spec)
    rng = np.random.default_rng(3)
    q = pin.randomConfiguration(reduced)
    v = rng.uniform(-2.0, 2.0, 7)
    ref = _pinocchio(reduced, q, v, spec.frame_ids.tolist())
    C.arm_terms(spec, work, q, v)
    for key in ("M", "nle", "g", "oMf", "J", "Jdv"):
        assert _rel(getattr(work, key), ref[key]) < CHAIN_PINOCCHIO_REL, key


_FRESH_PROCESS = """
import json
import numpy as np
from flexdyn.rigid import chain as C
from flexdyn.rigid.robots import load_arm
arm = load_arm("panda", locked_joints=[], base=((1.0, 2.0, 0.5), (0.0, 0.0, 1.0)),
               gravity=(0.0, -9.81, 0.0))
spec = C.chain_spec(arm, ["panda_hand_tcp", "panda_link4"], damping=0.3)
work = C.chain_work(spec)
C.arm_terms(spec, work, np.full(9, 0.1), np.ones(9))
st = C.KERNELS["evaluate"].stats
print(json.dumps({"hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values()),
                  "signatures": len(C.KERNELS["evaluate"].signatures)}))
"""


def test_a_new_process_with_another_robot_loads_the_kernel_from_the_cache(tmp_path: Path
                                                                           ) -> None:
    arm = load_arm("ur5")
    spec = C.chain_spec(arm, ["tool0"])
    C.arm_terms(spec, C.chain_work(spec), np.zeros(6), np.zeros(6))  # compiled and cached
    proc = subprocess.run([sys.executable, "-c", _FRESH_PROCESS], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    stats = json.loads(proc.stdout.strip().splitlines()[-1])
    assert stats == {"hits": 1, "misses": 0, "signatures": 1}, stats
