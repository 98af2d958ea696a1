"""flexdyn: dynamics and control of robot manipulators with flexible beams.

Layers (see docs/architecture.md): ``flexdyn.rigid`` (Pinocchio arms), ``flexdyn.beam`` (Euler-
Bernoulli beams: assumed modes, FEM, modal bases, floating-frame bodies), ``flexdyn.assembly``
(bodies joined by attachments, planar and spatial), ``flexdyn.sim`` (integrators, results,
energy), ``flexdyn.scenario`` (TOML scenarios and runner), ``flexdyn.control`` (controllers,
reduced models, trajectories; source folder ``control/``).

The names in ``__all__`` are the curated public API. They are imported lazily (PEP 562): ``import
flexdyn`` loads none of numpy's heavy companions (scipy, numba, pinocchio, matplotlib, meshcat);
the first use of a name imports the module that defines it.

Example::

    import flexdyn
    sc = flexdyn.load_scenario("s0-passive").with_overrides({"simulation.duration": 0.5})
    run = sc.run()                       # flexdyn.RunResult: cases and metrics
    run.metrics["main"]["energy_balance_rel"]
"""

from __future__ import annotations

import importlib
from typing import Any

from flexdyn.errors import FlexdynError  # noqa: F401  (public, in __all__; light)

__version__ = "0.1.0"

# public name -> module that defines it
_EXPORTS: dict[str, str] = {
    # rigid arms
    "load_arm": "flexdyn.rigid.robots",
    "ArmModel": "flexdyn.rigid.arm",
    "solve_ik": "flexdyn.rigid.ik",
    # beams and modal bases
    "Material": "flexdyn.beam.section",
    "Section": "flexdyn.beam.section",
    "BeamProperties": "flexdyn.beam.section",
    "ModalBasis": "flexdyn.beam.basis",
    "TruncatedBasis": "flexdyn.beam.basis",
    "AnalyticBasis": "flexdyn.beam.analytic",
    "AnalyticTorsionBasis": "flexdyn.beam.analytic",
    "FEMBeam": "flexdyn.beam.fem",
    "FEMBasis": "flexdyn.beam.fem_basis",
    "CraigBamptonBasis": "flexdyn.beam.fem_basis",
    "StackedBasis": "flexdyn.beam.stacked",
    "FloatingBeam": "flexdyn.beam.floating",
    "FloatingBeam3D": "flexdyn.beam.floating",
    "kelvin_voigt": "flexdyn.beam.damping",
    # bodies, attachments, assemblies (planar and spatial)
    "ArmBody": "flexdyn.assembly.planar",
    "RigidBody2D": "flexdyn.assembly.planar",
    "FlexBody": "flexdyn.assembly.planar",
    "Attachment": "flexdyn.assembly.planar",
    "Assembly": "flexdyn.assembly.planar",
    "AssemblySystem": "flexdyn.assembly.planar",
    "ArmBody3D": "flexdyn.assembly.spatial",
    "FlexBody3D": "flexdyn.assembly.spatial",
    "Weld3D": "flexdyn.assembly.spatial",
    "Assembly3D": "flexdyn.assembly.spatial",
    "AssemblySystem3D": "flexdyn.assembly.spatial",
    "static_hold": "flexdyn.assembly.statics",
    "linearize": "flexdyn.assembly.linear",
    "LinearModel": "flexdyn.assembly.linear",
    "Platform2D": "flexdyn.assembly.platform",
    # flexible-link arms
    "FlexArm": "flexdyn.flexarm.model",
    "FlexArmSystem": "flexdyn.flexarm.model",
    # simulation
    "IntegratorSettings": "flexdyn.sim.integrators",
    "integrate": "flexdyn.sim.integrators",
    "Trajectory": "flexdyn.sim.integrators",
    "ArmSystem": "flexdyn.sim.arm_system",
    "simulate": "flexdyn.sim.simulate",
    "SimulationResult": "flexdyn.sim.result",
    # controllers
    "JointPD": "flexdyn.control.joint_pd",
    "ObjectComputedTorque": "flexdyn.studies.s0.laws",
    "ModalVelocityFeedback": "flexdyn.studies.s0.laws",
    "BoundaryRateFeedback": "flexdyn.studies.s0.laws",
    "CooperativeComposite": "flexdyn.studies.s0.laws",
    "PositionOnlyAdaptive": "flexdyn.control.adaptive",
    "SlotineLiAdaptive": "flexdyn.control.adaptive",
    "ComputedTorque": "flexdyn.control.adaptive",
    "DynamicSurfaceControl": "flexdyn.control.dynamic_surface",
    "FastLQR": "flexdyn.control.dynamic_surface",
    "SingularPerturbationComposite": "flexdyn.control.dynamic_surface",
    # scenarios
    "load_scenario": "flexdyn.scenario.loader",
    "loads_scenario": "flexdyn.scenario.loader",
    "list_scenarios": "flexdyn.scenario.loader",
    "Scenario": "flexdyn.scenario.loader",
    "RunResult": "flexdyn.scenario.loader",
    # parameter sweeps (the sweep extra)
    "sweep": "flexdyn.sweep.runner",
}

__all__ = sorted([*_EXPORTS, "FlexdynError"])


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562) and cache it in the module."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'flexdyn' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
