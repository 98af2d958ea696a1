"""The fused compiled RK4 loop of the planar assembly (``AssemblySystem.fused_steps``,
``floating_kernels.rk4_assembly_steps``) against the Python RK4 path (``rk4_step`` with
``AssemblySystem.rhs`` / ``project``) and against the numpy reference backend: the same states,
multipliers, energies and residuals at every recorded sample, to round-off."""

from __future__ import annotations

import numpy as np
import pytest

from flexdyn.assembly import planar as P
from flexdyn.runners.assembly import build_assembly
from flexdyn.scenario.loader import load_scenario
from flexdyn.sim.integrators import IntegratorSettings, integrate
from tolerances import KERNEL_EQUIV_REL

STEPS = 60  # RK4 steps of 0.2 ms, recorded every 5


def _system(retardation: float, backend: str | None, fused: bool) -> tuple:
    sc = load_scenario("s0-passive")
    sc.data["beams"][0]["retardation_time"] = retardation
    asm, q0, _ = build_assembly(sc)
    if backend is not None:
        asm = P.Assembly(asm.bodies, asm.attachments, backend=backend)
    system = P.AssemblySystem(asm)
    if not fused:
        system.fused_steps = lambda method: None  # force the Python step loop
    x0 = np.concatenate([q0, np.zeros(asm.nv), [0.0, 0.0]])
    return system, x0


def _run(system: P.AssemblySystem, x0: np.ndarray):  # noqa: ANN202
    settings = IntegratorSettings(method="rk4", dt=2e-4, duration=STEPS * 2e-4, output_dt=1e-3)
    return integrate(system, x0, settings, progress=False)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.parametrize("retardation", [0.0, 1.2e-5], ids=["undamped", "kelvin-voigt"])
def test_fused_rk4_equals_python_rk4_and_numpy_reference(retardation: float) -> None:
    fused_sys, x0 = _system(retardation, None, True)
    assert fused_sys.fused_steps("rk4") is not None
    assert fused_sys.fused_steps("heun") is None
    fused = _run(fused_sys, x0)
    assert fused.stats["fused_steps"] == STEPS
    assert fused.n_rhs == 4 * STEPS
    for backend in (None, "numpy"):
        ref_sys, x0r = _system(retardation, backend, False)
        ref = _run(ref_sys, x0r)
        assert "fused_steps" not in ref.stats
        assert np.array_equal(fused.t, ref.t)
        for key in ("q", "v", "lam", "kinetic_energy", "potential_energy", "work_diss"):
            a, b = fused.channels[key], ref.channels[key]
            if not np.any(b):
                assert not np.any(a), key
                continue
            assert _rel(a, b) < KERNEL_EQUIV_REL, (backend, key, _rel(a, b))
        for key in ("residual_m", "residual_rad"):
            assert np.max(fused.channels[key]) < 1e-12
    if retardation:
        assert fused.channels["work_diss"][-1] > 0.0


def test_fused_loop_declines_what_it_cannot_reproduce() -> None:
    """A torque callback, external loads or Baumgarte terms keep the Python path."""
    sc = load_scenario("s0-passive")
    asm, _, _ = build_assembly(sc)
    assert P.AssemblySystem(asm, torque=lambda t, q, v: np.zeros(asm.nv)).fused_steps("rk4") \
        is None
    assert P.AssemblySystem(asm, baumgarte=(10.0, 1.0)).fused_steps("rk4") is None
    loads = [("beam", "left", lambda t: np.zeros(3))]
    assert P.AssemblySystem(asm, loads=loads).fused_steps("rk4") is None
    ref = P.Assembly(asm.bodies, asm.attachments, backend="numpy")
    assert P.AssemblySystem(ref).fused_steps("rk4") is None
