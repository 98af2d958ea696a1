"""``flexdyn.simulate``: integrate a system built in Python and package a SimulationResult.

A thin layer over :func:`flexdyn.sim.integrators.integrate` with the semantics of the scenario
runner's :func:`flexdyn.scenario.runner.simulate_system` (the same common metrics:
``energy_balance_rel``, ``wall_time_s``, ``realtime_factor``, ``simulated_time_s``, the
integrator's counters and the system's own metrics), so that a system assembled by hand gives
the same result as the scenario that describes it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from flexdyn.errors import ShapeError, UsageError
from flexdyn.sim.integrators import IntegratorSettings
from flexdyn.sim.result import SimulationResult

__all__ = ["simulate", "initial_state", "joint_torques"]

TorqueLaw = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def _slices(system: Any) -> tuple[dict[str, slice], dict[str, slice]]:
    asm = getattr(system, "asm", None)
    if asm is None:
        raise UsageError(f"controller mapping: expected an assembly system (with .asm), got "
                         f"{type(system).__name__}", expected="AssemblySystem",
                         got=type(system).__name__)
    if hasattr(asm, "qslices"):
        return asm.qslices, asm.vslices
    return asm.slices, asm.slices


def joint_torques(system: Any, laws: Mapping[str, TorqueLaw]) -> TorqueLaw:
    """One generalised-input callback from per-robot laws of an assembly system.

    Parameters
    ----------
    system : AssemblySystem or AssemblySystem3D
        The system whose bodies the names refer to.
    laws : mapping of str to callable
        Robot (body) name -> ``law(t, q_robot, v_robot) -> tau_robot`` (N m, the robot's
        velocity coordinates), e.g. :class:`flexdyn.control.joint_pd.JointPD`.

    Returns
    -------
    callable
        ``torque(t, q, v) -> (nv,)``: the sum of the laws on their bodies' velocity slices
        (zeros elsewhere), evaluated at every integrator stage.
    """
    qsl, vsl = _slices(system)
    unknown = [n for n in laws if n not in vsl]
    if unknown:
        raise UsageError(f"controller: expected robot names among {', '.join(vsl)}, got "
                         f"{unknown[0]!r}", expected=sorted(vsl), got=unknown[0])
    nv = system.asm.nv
    table = [(qsl[n], vsl[n], law) for n, law in laws.items()]

    def torque(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau = np.zeros(nv)
        for qs, vs, law in table:
            tau[vs] += law(t, q[qs], v[vs])
        return tau

    return torque


def initial_state(system: Any, q0: Any, v0: Any = None) -> np.ndarray:
    """The first-order initial state of ``system`` from configuration ``q0`` and velocity
    ``v0`` (default zeros).

    Systems with ``initial_state(q0, v0)`` (ArmSystem, FlexArmSystem) build it themselves; an
    assembly system's state is ``(q (nq,), v (nv,), W_in, W_diss)`` with the input work and the
    dissipated energy starting at 0 J.

    Parameters
    ----------
    system : Any
        An integrable system.
    q0 : array_like
        Configuration (the system's coordinates: rad, m; unit quaternions for spatial beams).
    v0 : array_like, optional
        Velocity (rad/s, m/s), default zeros.

    Returns
    -------
    numpy.ndarray
        x0.
    """
    if hasattr(system, "initial_state"):
        q = np.asarray(q0, float)
        return system.initial_state(q, np.zeros_like(q) if v0 is None else np.asarray(v0, float))
    asm = getattr(system, "asm", None)
    if asm is None:
        raise UsageError(f"q0: expected a system with initial_state(q0, v0) or an assembly "
                         f"system, got {type(system).__name__} (give x0 instead)",
                         expected="x0", got=type(system).__name__)
    nq, nv = getattr(asm, "nq", asm.nv), asm.nv
    q = np.asarray(q0, float).reshape(-1)
    v = np.zeros(nv) if v0 is None else np.asarray(v0, float).reshape(-1)
    if q.shape != (nq,) or v.shape != (nv,):
        raise ShapeError(f"q0, v0: expected shapes ({nq},), ({nv},), got {q.shape}, {v.shape}",
                         name="q0", expected=((nq,), (nv,)), got=(q.shape, v.shape))
    return np.concatenate([q, v, [0.0, 0.0]])


def simulate(system: Any, duration: float, *, x0: Any = None, q0: Any = None, v0: Any = None,
             dt: float = 1e-3, controller: TorqueLaw | Mapping[str, TorqueLaw] | None = None,
             integrator: str = "rk4", output_dt: float | None = None, rtol: float = 1e-9,
             atol: float = 1e-12, progress: bool | None = False, **options: Any
             ) -> SimulationResult:
    """Integrate ``system`` from t = 0 over ``duration`` and return its SimulationResult.

    Parameters
    ----------
    system : Any
        A system for :func:`flexdyn.sim.integrators.integrate` (``rhs``, ``outputs``,
        ``units``; e.g. :class:`flexdyn.AssemblySystem`, :class:`flexdyn.ArmSystem`).
    duration : float
        Final time [s].
    x0 : array_like, optional
        Initial state. When absent it is built from ``q0`` / ``v0`` (:func:`initial_state`).
    q0, v0 : array_like, optional
        Initial configuration and velocity (used when ``x0`` is None).
    dt : float
        Fixed step [s] (for ``"adaptive"`` the output interval unless ``output_dt`` is given).
    controller : callable or mapping, optional
        The generalised input for this run, installed as ``system.torque`` (the system's own is
        restored afterwards): ``torque(t, q, v) -> (nv,)`` over the whole system, or a mapping
        robot name -> ``law(t, q_robot, v_robot)`` (:func:`joint_torques`). None: the system's
        own input.
    integrator : str
        One of :data:`flexdyn.sim.integrators.METHODS` (``"rk4"``, ``"heun"``, ``"etd2"``, ...).
    output_dt : float, optional
        Recording interval [s] (a multiple of ``dt``; default every step).
    rtol, atol : float
        Tolerances of ``"adaptive"`` (and of ``"trapezoidal"``'s Newton iteration).
    progress : bool or None
        Progress bar (None: when stderr is a terminal).
    **options
        Further :class:`~flexdyn.sim.integrators.IntegratorSettings` fields (``solver``,
        ``linearize_every``, ``max_state``, ...).

    Returns
    -------
    SimulationResult
        Channels of ``system.outputs`` at the recorded times, with the common metrics.

    Raises
    ------
    SimulationDivergedError
        The state became non-finite or too large; the partial result is its ``result`` field.
    """
    from flexdyn.sim.run import simulate_system

    settings = IntegratorSettings(method=integrator, dt=dt, duration=duration,
                                  output_dt=output_dt, rtol=rtol, atol=atol, **options)
    if x0 is None:
        if q0 is None:
            raise UsageError("simulate: expected x0 or q0, got neither", expected="x0 or q0",
                             got=None)
        x0 = initial_state(system, q0, v0)
    x0 = np.asarray(x0, float)
    if controller is None:
        return simulate_system(system, x0, settings, progress)
    if not hasattr(system, "torque"):
        raise UsageError(f"controller: expected a system with a generalised input (torque), "
                         f"got {type(system).__name__}", expected="a torque attribute",
                         got=type(system).__name__)
    law = joint_torques(system, controller) if isinstance(controller, Mapping) else controller
    own = system.torque
    system.torque = law
    try:
        return simulate_system(system, x0, settings, progress)
    finally:
        system.torque = own
