"""The compiled object-space model (flexdyn.assembly.object_space_kernels) against its numpy
reference, the Pinocchio path of flexdyn.assembly.object_space: the terms, joint velocities,
load distribution and grasp wrenches at random states, and whole slow_ctc runs (every channel,
Heun and RK4) through the compiled loop and through the Python system; a run that leaves the
arms' reach stops the same way on both paths."""

from __future__ import annotations

import numpy as np
import pytest

import flexdyn.studies.s0.runner as s0r
from flexdyn.assembly import object_space as osm
from flexdyn.assembly import object_space_kernels as osk
from flexdyn.errors import SimulationDivergedError
from flexdyn.sim.integrators import IntegratorSettings
from flexdyn.studies.s0.laws import ObjectComputedTorque, S0Reference
from flexdyn.studies.s0.model import s0_model
from tolerances import OBJECT_SPACE_COMPILED_REL

X0 = [0.0, 0.0, 0.1]


@pytest.fixture(scope="module")
def model() -> osm.ObjectSpaceModel:
    return s0_model()


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def test_compiled_terms_equal_the_pinocchio_path(model: osm.ObjectSpaceModel,
                                                 rng: np.random.Generator) -> None:
    spec, work = osm.compiled_model(model)
    d = model.create_data()
    for _ in range(6):
        X = np.array([0.05, 0.1, 0.05]) + 0.03 * rng.standard_normal(3)
        Xd = 0.3 * rng.standard_normal(3)
        q = osm.joint_configuration(model, d, X)
        M, c, G = osm.terms(model, d, X, Xd, q)
        dets = d.dets.copy()
        qd = osm.joint_velocity(model, d, q, X, Xd)
        U = rng.uniform(-20.0, 20.0, 3)
        tau = osm.distribute(model, d, q, qd, U)
        f_o = osm.grasp_wrenches(model, d, q, qd, tau)
        assert osk.evaluate(spec, work, X, Xd, True) == osk.OK
        G_o = np.array([model.G_o[0], model.G_o[1], 0.0])
        for got, ref in ((work.q, q), (work.qd, qd), (work.Mcr, M),
                         (work.cg - work.Garm, c), (work.Garm + G_o, G), (work.dets, dets)):
            assert _rel(got, ref) < OBJECT_SPACE_COMPILED_REL
        tau_c, f_c = np.zeros(6), np.zeros(6)
        osk._distribute(spec, work, U, tau_c, f_c)
        assert _rel(tau_c, tau) < OBJECT_SPACE_COMPILED_REL
        assert _rel(f_c, f_o) < OBJECT_SPACE_COMPILED_REL


@pytest.mark.parametrize("method, duration, output_dt", [("heun", 0.2, 1e-3),
                                                          ("rk4", 0.1, 5e-3)])
def test_compiled_slow_ctc_run_equals_the_python_system(model: osm.ObjectSpaceModel,
                                                        method: str, duration: float,
                                                        output_dt: float) -> None:
    ctc = ObjectComputedTorque(model, S0Reference(), Kp=900.0, Kv=60.0)
    st = IntegratorSettings(method, 1e-3, duration, output_dt)
    fast = s0r.simulate_slow(model, ctc, X0, st, False)
    ref = s0r.simulate_slow(model, ctc, X0, st, False, compiled=False)
    assert (fast.path, ref.path) == ("compiled", "reference")
    assert np.array_equal(fast.t, ref.t) and len(ref.t) == st.n_samples
    assert set(fast.channels) == set(ref.channels)
    for k in ref.channels:
        if k == "closure":  # round-off of both paths (~4e-16 m, rad): absolute
            assert np.max(np.abs(fast[k] - ref[k])) < OBJECT_SPACE_COMPILED_REL
        else:
            assert _rel(fast[k], ref[k]) < OBJECT_SPACE_COMPILED_REL, k
    for k in ("energy_balance_rel", "rmse_x_m", "rmse_y_m", "rmse_theta_rad",
              "max_joint_torque_nm"):
        assert fast.metrics[k] == pytest.approx(ref.metrics[k], rel=1e-9, abs=1e-15), k
    assert fast.metrics["rhs_calls"] == ref.metrics["rhs_calls"]


def test_leaving_the_workspace_stops_both_paths_alike(model: osm.ObjectSpaceModel) -> None:
    # a 0.4 m circle takes the object out of the arms' reach
    ctc = ObjectComputedTorque(model, S0Reference(amplitude=0.4), Kp=900.0, Kv=60.0)
    st = IntegratorSettings("heun", 1e-3, 1.0, 1e-3)
    got = []
    for compiled in (True, False):
        with pytest.raises(SimulationDivergedError) as info:
            s0r.simulate_slow(model, ctc, X0, st, False, compiled=compiled)
        res = info.value.result
        got.append((res.status, len(res.t), res.t[-1]))
        assert "UnreachablePoseError" in str(info.value) or "Singular" in str(info.value)
    assert got[0] == got[1] and got[0][0] == "failed"
