"""Scenario kind ``"flexarm"``: a planar serial arm from URDF with flexible links and joints.

Model
-----
:class:`~flexdyn.flexarm.model.FlexArm` (links as root-frame floating beams on assumed modes
with clamped-mass boundary conditions or FEM modes, flexible joints after Spong, "Modeling and
control of elastic joint robots", 1987) built from ``[flexarm]`` (tables and keys:
:mod:`flexdyn.scenario.flexarm_format`). Gravity is the in-plane part (gx, gy) of
``world.gravity``. Analyses (``flexarm.analysis``):

* ``dynamic``: on the compiled minimal-coordinate model
  (:class:`~flexdyn.flexarm.closed_form.ClosedFormArm`, De Luca & Siciliano, "Closed-form
  dynamic model of planar multilink lightweight robots", IEEE SMC 21(4), 1991) with
  ``model = "closed_form"`` (default; RK4 compiled in whole output intervals, any other
  integrator through :func:`flexdyn.sim.integrators.integrate`), or on the assembly model
  (``model = "assembly"``: :class:`~flexdyn.flexarm.model.FlexArmSystem`, the reference). The
  joint torques (open-loop profiles + a ``[[controllers]]`` joint PD) are held over each
  integrator step (sampled at its start; the PD at ``rate_hz`` if given). State
  x = (nu, nud, W_in, W_diss) with nu = (theta, delta, q_m); B nudd + H + K nu + D nud = E tau.
  ``initial = "static"`` starts from the static sag at theta0 with the holding torques added as
  a constant feed-forward (case ``static`` is written before the dynamic case ``main``).
* ``static``: the equilibrium under gravity at theta0 (:func:`flexdyn.flexarm.static_deflection`:
  Newton on the unactuated rows), tip deflections and holding torques. With segmented links
  (``flexarm.segments``, :mod:`flexdyn.flexarm.segments`) the equilibrium is solved on the
  segment chain itself (:meth:`~flexdyn.flexarm.closed_form.ClosedFormArm.static_deflection`,
  hybrid Powell from the undeflected arm).
* ``frequencies``: the arm linearised about each of ``flexarm.frequencies.configurations``
  (:func:`flexdyn.flexarm.frequencies`), joints locked (actuated coordinates held) or free (the
  hubs' inertia on free joints); table ``frequencies.csv`` and a plot of the first four.

Alternate model (``flexarm.coupling = "alternate"``, dynamic analysis): the S1-form model with
the inertia blocks between joint angles and modal coordinates set to zero
(:mod:`flexdyn.flexarm.minimal_form`: B_theta,delta = B_delta,theta = 0, everything else kept).
On the closed-form model it is :class:`AlternateClosedFormSystem` (the compiled B and H, the
alternate B solved in numpy at every stage; any integrator), on the assembly model
:class:`~flexdyn.flexarm.model.FlexArmSystem` of a ``FlexArm(coupling="alternate")``. It is not
a Lagrangian model: its ``energy_balance_rel`` measures the energy it does not conserve. Not
supported (named errors): segmented links, a moving base, analysis ``"frequencies"``; the
static analysis does not depend on the inertia and is the full model's.

Step-size safety: before a fixed-step explicit integration (euler, heun, rk4) the system is
linearised at the initial state by central differences of the closed-form accelerations (a
joint PD's gains included); every eigenvalue lambda (its real part clipped at 0: a physical
instability is not the step's) must satisfy |R(lambda h)| <= 1 with the method's stability
function R (Euler 1 + z, Heun 1 + z + z^2/2, RK4 the degree-4 Taylor polynomial; RK4 on the
imaginary axis: |lambda| h <= 2.83, on the negative real axis 2.79). Otherwise
:class:`~flexdyn.errors.StepSizeError` (exit 2) names the fastest mode and the largest stable
step, unless ``simulation.allow_unstable_step = true``.

Moving base (``[base]``, :mod:`flexdyn.assembly.platform`): ``kind = "orbit"`` (a platform in a
circular orbit: gravity-gradient pitch, optionally translating under Hill's equations and with
Hill's field on the links, ``orbital_terms``) or ``"free"`` (free-floating, translating; started
with the base rates that make the momentum zero). The URDF's base pose is the mount point in the
platform's body axes. Dynamic analysis on the assembly model only (``model = "assembly"``; the
step-size check linearises the arm on a fixed base) and the frequency analysis; channels add
the platform's coordinates, pitch, momentum; metrics ``pitch_max_rad``, ``pitch_final_rad``
(and, free-floating, ``momentum_com_max``, the largest |angular momentum about the centre of
mass| [kg m^2/s]).

Validity monitor: for every flexible link the largest |w(s, t)| / L and |w'(s, t)| over the run
(41 stations, every recorded sample; w in the link's root frame), metrics
``max_deflection_ratio`` / ``max_slope_rad`` (one flexible link) or ``<link>_max_...``
(several). Beyond ``validity.max_deflection_ratio`` (0.05) or ``validity.max_slope_rad`` (0.1)
a :class:`RuntimeWarning` names the link and suggests segments (docs/flexarm.md gives the
measured comparison that sets the defaults). A segmented link is checked per segment, each in
its own root frame against the same bounds (the worst segment reported, ``<link>_segments``
the count).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import flexdyn.scenario.flexarm_format  # noqa: F401  (registers the tables)
from flexdyn.assembly.platform import Platform2D, orbit_rate
from flexdyn.control.sampled import ZeroOrderHold
from flexdyn.errors import (
    FlexdynError,
    ScenarioError,
    SimulationDivergedError,
    StepSizeError,
)
from flexdyn.flexarm import FlexArm, FlexArmSystem, FlexibleJoint, read_skeleton
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.flexarm.minimal_form import frequencies, static_deflection
from flexdyn.flexarm.moving_base import zero_momentum_rates
from flexdyn.flexarm.skeleton import RigidPart, Skeleton
from flexdyn.scenario.flexarm_format import TORQUE_KEYS, TORQUE_REQUIRED
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import register_runner, settings_from, simulate_system
from flexdyn.sim.integrators import IntegratorSettings
from flexdyn.sim.result import SimulationResult

Array = NDArray[np.float64]

__all__ = ["build_flexarm", "build_platform", "torque_table", "ClosedFormSystem",
           "AlternateClosedFormSystem", "alternate_closed_form_accelerations",
           "linearised_eigenvalues", "stable_step", "check_step", "validity_metrics",
           "run_flexarm", "plot_flexarm"]

EXPLICIT = ("euler", "heun", "rk4")
FD_STEP = 1e-6  # relative central-difference step of the linearisation (state units)
N_STATIONS = 41  # validity monitor: stations along each flexible link
MAX_STATE = 1e8  # divergence threshold on |(nu, nud)|_inf


def _err(scenario: Scenario, key: str, expected: Any, got: Any, cls: type = ScenarioError,
         **kw: Any) -> FlexdynError:
    return cls(f"{scenario.path}: {key}: expected {expected}, got {got!r}",
               file=str(scenario.path), key=key, expected=expected, got=got, **kw)


def _cfg(scenario: Scenario) -> dict[str, Any]:
    d = scenario.data
    if "flexarm" not in d:
        raise _err(scenario, "flexarm", "a [flexarm] table (kind = 'flexarm')", None)
    return d["flexarm"]


def _joint_index(scenario: Scenario, sk: Skeleton, j: Any, key: str) -> int:
    names = [lk.joint for lk in sk.links]
    if isinstance(j, str):
        if j not in names:
            raise _err(scenario, key, f"one of {names}", j)
        return names.index(j)
    if not 1 <= j <= sk.n:
        raise _err(scenario, key, f"a 1-based joint index in 1..{sk.n}", j)
    return int(j) - 1


def _skeleton(scenario: Scenario, cfg: dict[str, Any]) -> Skeleton:
    src = cfg["urdf"]
    if src.endswith(".urdf") or "/" in src:
        p = Path(src).expanduser()
        src = str(p if p.is_absolute() else (Path(scenario.path).resolve().parent / p))
        cfg["urdf"] = src  # the resolved scenario.toml then reruns from anywhere
    try:
        sk = read_skeleton(src)
    except FlexdynError as exc:
        raise ScenarioError(f"{scenario.path}: flexarm.urdf: {exc}", file=str(scenario.path),
                            key="flexarm.urdf", expected=getattr(exc, "expected", None),
                            got=getattr(exc, "got", None)) from exc
    if "payload_mass" in cfg:
        last = sk.links[-1]
        tip = (RigidPart("payload", cfg["payload_mass"], cfg["payload_inertia"])
               if cfg["payload_mass"] > 0 or cfg["payload_inertia"] > 0 else None)
        sk = dataclasses.replace(sk, links=(*sk.links[:-1], dataclasses.replace(last, tip=tip)))
    elif cfg.get("payload_inertia", 0.0) > 0:
        raise _err(scenario, "flexarm.payload_inertia", "payload_mass with it", "no mass")
    return sk


_PLATFORM_KEYS = ("mass", "inertia_axial", "inertia_transverse", "inertia_pitch")


def build_platform(scenario: Scenario) -> tuple[Platform2D | None, bool]:
    """(platform or None, orbital_terms) of the ``[base]`` table (module docstring); every bad
    combination a :class:`ScenarioError` naming the key and the file.

    Parameters
    ----------
    scenario : Scenario
        A validated ``kind = "flexarm"`` scenario.
    """
    base = scenario.data.get("base") or {}
    kind = base.get("kind", "fixed")
    orbit_keys = [k for k in ("orbit_period", "orbit_rate") if k in base]
    if kind == "fixed":
        extra = [k for k in (*_PLATFORM_KEYS, *orbit_keys, "translation") if k in base]
        extra += [k for k in ("orbital_terms", "pitch0", "pitch_rate0") if base.get(k)]
        if extra:
            raise _err(scenario, f"base.{extra[0]}", "no platform keys with kind = 'fixed'",
                       base[extra[0]])
        return None, False
    for k in _PLATFORM_KEYS:
        if k not in base:
            raise _err(scenario, f"base.{k}", f"a value for kind = {kind!r}", None)
    if kind == "orbit":
        if len(orbit_keys) != 1:
            raise _err(scenario, "base.orbit_period", "exactly one of orbit_period and "
                       "orbit_rate for kind = 'orbit'", orbit_keys)
        n = (orbit_rate(base["orbit_period"]) if "orbit_period" in base
             else float(base["orbit_rate"]))
        translation = bool(base.get("translation", False))
    else:
        for k, bad in (("orbit_period", "orbit_period" in base),
                       ("orbit_rate", "orbit_rate" in base),
                       ("orbital_terms", base.get("orbital_terms")),
                       ("translation", base.get("translation") is False),
                       ("pitch_rate0", base.get("pitch_rate0"))):
            if bad:
                raise _err(scenario, f"base.{k}", "no orbit keys, translation true, zero "
                           "pitch_rate0 (the base rates follow from zero momentum) with kind "
                           "= 'free'", base[k])
        n, translation = None, True
    try:
        pl = Platform2D(base["mass"], base["inertia_axial"], base["inertia_transverse"],
                        base["inertia_pitch"], orbit_rate=n, translation=translation)
    except FlexdynError as exc:
        raise ScenarioError(f"{scenario.path}: base: {exc}", file=str(scenario.path),
                            key="base", expected=getattr(exc, "expected", None),
                            got=getattr(exc, "got", None)) from exc
    return pl, bool(base.get("orbital_terms", False))


def build_flexarm(scenario: Scenario, with_base: bool = True, coupling: str | None = None
                  ) -> FlexArm:
    """The :class:`FlexArm` of a validated ``kind = "flexarm"`` scenario; every bad value or
    combination a :class:`ScenarioError` naming the key and the file.

    Parameters
    ----------
    scenario : Scenario
        A validated ``kind = "flexarm"`` scenario.
    with_base : bool
        Put the arm on the ``[base]`` platform (False: on the ground, as the closed-form model
        and the step-size check take it).
    coupling : str, optional
        The arm's coupling ("full" | "alternate"); default ``flexarm.coupling`` on the
        assembly model and "full" on the closed-form model (whose alternate form is
        :class:`AlternateClosedFormSystem`).
    """
    cfg = _cfg(scenario)
    platform, orbital = build_platform(scenario) if with_base else (None, False)
    sk = _skeleton(scenario, cfg)
    nj = sk.n
    joints: list[FlexibleJoint | None] = [None] * nj
    for k, jt in enumerate(cfg["joints"]):
        key = f"flexarm.joints[{k}]"
        i = _joint_index(scenario, sk, jt["joint"], f"{key}.joint")
        if joints[i] is not None:
            raise _err(scenario, f"{key}.joint", "one entry per joint", jt["joint"])
        joints[i] = FlexibleJoint(jt["stiffness"], jt["damping"], jt.get("motor_inertia"),
                                  jt["gear_ratio"], jt["motor_damping"])
    flexible = cfg.get("flexible")
    if flexible is not None:
        flexible = [int(i) for i in flexible]
        bad = [i for i in flexible if i >= nj or sk.links[i].beam is None]
        if bad:
            ok = [i for i, lk in enumerate(sk.links) if lk.beam is not None]
            raise _err(scenario, "flexarm.flexible", f"indices of links with beam data {ok}",
                       flexible)
    n_flex = len([i for i, lk in enumerate(sk.links) if lk.beam is not None]
                 if flexible is None else flexible)
    for key in ("modes", "modal_damping_ratio", "joint_damping"):
        v = cfg[key]
        if isinstance(v, list) and len(v) != nj:
            raise _err(scenario, f"flexarm.{key}", f"one value or one per link ({nj})", v)
    modes = cfg["modes"]
    modes = [int(m) for m in modes] if isinstance(modes, list) else int(modes)
    for key in ("theta0", "thetadot0"):
        if key in cfg and len(cfg[key]) != nj:
            raise _err(scenario, f"flexarm.{key}", f"{nj} values (one per joint)", cfg[key])
    g = scenario.data["world"]["gravity"]
    grav = (g[0], g[1]) if (g[0] or g[1]) else None
    try:
        arm = FlexArm(sk, flexible, method=cfg["method"], n_modes=modes,
                      n_elements=cfg["elements"], carried=cfg["carried"],
                      stiffness_scale=cfg["ei_scale"], gravity=grav,
                      modal_damping_ratio=cfg["modal_damping_ratio"],
                      joint_damping=cfg["joint_damping"], joints=joints,
                      hub_rotors=cfg["hub_rotors"], platform=platform,
                      orbital_terms=orbital,
                      coupling=coupling if coupling is not None else
                      cfg["coupling"] if cfg["model"] == "assembly" else "full")
    except FlexdynError as exc:
        raise ScenarioError(f"{scenario.path}: flexarm: {exc}", file=str(scenario.path),
                            key="flexarm", expected=getattr(exc, "expected", None),
                            got=getattr(exc, "got", None)) from exc
    if n_flex == 0 and not arm.nm:
        raise _err(scenario, "flexarm.flexible", "at least one flexible link or joint", flexible)
    return arm


# ---------------------------------------------------------------------------------------------
# torque profiles (vectorised over time)
# ---------------------------------------------------------------------------------------------

def _samples(scenario: Scenario, spec: dict[str, Any], key: str) -> tuple[Array, Array]:
    p = Path(spec["file"]).expanduser()
    if not p.is_absolute():
        p = Path(scenario.path).resolve().parent / p
    try:
        data = np.atleast_2d(np.loadtxt(p, dtype=float))
    except (OSError, ValueError) as exc:
        raise _err(scenario, f"{key}.file", "a readable text file of rows 't tau'",
                   f"{p} ({exc})") from exc
    col = spec.get("column", 1)
    if data.shape[1] < col + 1 or data.shape[0] < 2:
        raise _err(scenario, f"{key}.column", f"a column of the {data.shape[1]}-column file with"
                   " >= 2 rows", col)
    t, u = data[:, 0], data[:, col]
    if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(data[:, [0, col]])):
        raise _err(scenario, f"{key}.file", "finite rows with strictly increasing times", str(p))
    return t, u


def _profile(scenario: Scenario, spec: dict[str, Any], key: str) -> Callable[[Array], Array]:
    prof = spec["profile"]
    extra = [k for k in spec if k not in ("joint", "profile", *TORQUE_KEYS[prof])]
    if extra:
        raise _err(scenario, f"{key}.{extra[0]}", f"a key of profile {prof!r} "
                   f"({', '.join(TORQUE_KEYS[prof])})", extra[0])
    for k in TORQUE_REQUIRED[prof]:
        if k not in spec:
            raise _err(scenario, f"{key}.{k}", f"a value (required by profile {prof!r})", None)
    g = spec.get
    if prof == "constant":
        v = spec["value"]
        return lambda t: np.full(np.shape(t), v)
    if prof == "pulses":
        times, values = np.asarray(spec["times"]), np.asarray(spec["values"])
        if times.size != values.size or times.size == 0 or np.any(np.diff(times) <= 0):
            raise _err(scenario, f"{key}.values", "as many values as strictly increasing times",
                       spec["values"])
        table = np.concatenate(([g("before", 0.0)], values))
        return lambda t: table[np.searchsorted(times, t, side="right")]
    if prof == "bang-bang":
        a, w, t0 = spec["amplitude"], spec["width"], g("t0", 0.0)
        return lambda t: np.where((t >= t0) & (t < t0 + w), a,
                                  np.where((t >= t0 + w) & (t < t0 + 2 * w), -a, 0.0))
    if prof == "sinusoid":
        a, f, ph, off = spec["amplitude"], spec["frequency"], g("phase", 0.0), g("offset", 0.0)
        return lambda t: off + a * np.sin(2.0 * math.pi * f * np.asarray(t) + ph)
    ts, us = _samples(scenario, spec, key)
    return lambda t: np.interp(t, ts, us)


def torque_table(scenario: Scenario, nj: int, joint_names: list[str]
                 ) -> Callable[[Array], Array]:
    """tau(t) (nt, nj) [N m] of the ``[[flexarm.torques]]`` profiles, vectorised over t."""
    cfg = _cfg(scenario)
    sk_names = joint_names
    fns: list[tuple[int, Callable]] = []
    seen: set[int] = set()
    for k, spec in enumerate(cfg["torques"]):
        key = f"flexarm.torques[{k}]"
        j = spec["joint"]
        if isinstance(j, str):
            if j not in sk_names:
                raise _err(scenario, f"{key}.joint", f"one of {sk_names}", j)
            i = sk_names.index(j)
        else:
            if not 1 <= j <= nj:
                raise _err(scenario, f"{key}.joint", f"a 1-based joint index in 1..{nj}", j)
            i = j - 1
        if i in seen:
            raise _err(scenario, f"{key}.joint", "one torque profile per joint", j)
        seen.add(i)
        fns.append((i, _profile(scenario, spec, key)))

    def table(t: Array) -> Array:
        t = np.atleast_1d(np.asarray(t, float))
        out = np.zeros((t.size, nj))
        for i, f in fns:
            out[:, i] = f(t)
        return out

    return table


# ---------------------------------------------------------------------------------------------
# controller, systems
# ---------------------------------------------------------------------------------------------

def _controller(scenario: Scenario, arm: FlexArm, theta0: Array):
    """(JointPD | None, control period [s] | None) of ``[[controllers]]``."""
    ctrls = scenario.data.get("controllers", [])
    if not ctrls:
        return None, None
    name = _cfg(scenario)["name"]
    if len(ctrls) > 1:
        raise _err(scenario, "controllers", "at most one controller for a flexarm", len(ctrls))
    c = ctrls[0]
    if c.get("kind", "joint-pd") != "joint-pd":
        raise _err(scenario, "controllers[0].kind", "joint-pd for a flexarm", c["kind"])
    if c["robot"] != name:
        raise _err(scenario, "controllers[0].robot", f"{name!r} (flexarm.name)", c["robot"])
    from flexdyn.control.joint_pd import JointPD
    from flexdyn.rigid.robots import load_arm

    g = tuple(scenario.data["world"]["gravity"])
    try:
        rigid = load_arm(str(arm.skeleton.urdf_path), gravity=g)
        pd = JointPD(rigid, theta0, c["kp"], c["kd"],
                     gravity_compensation=c["gravity_compensation"], amplitude=c["amplitude"],
                     frequency=c["frequency"])
    except FlexdynError as exc:
        raise ScenarioError(f"{scenario.path}: controllers[0]: {exc}", file=str(scenario.path),
                            key="controllers[0]", expected=getattr(exc, "expected", None),
                            got=getattr(exc, "got", None)) from exc
    return pd, (1.0 / c["rate_hz"] if "rate_hz" in c else None)


class _HeldTorque:
    """Joint torques held over a step: open-loop table + feed-forward + PD on (theta, thetadot);
    ``latch(t, theta, thetadot)`` samples, ``value`` is the held torque (nj,) [N m]. With a
    ``period`` the PD goes through the sampled-data actuator
    (:class:`~flexdyn.control.sampled.ZeroOrderHold`: t_k = t0 + k period from an integer
    counter), without one it is sampled at every step start."""

    def __init__(self, table: Callable, nj: int, tau_ff: Array, pd: Any, period: float | None,
                 t0: float = 0.0) -> None:
        self.table, self.tau_ff, self.pd, self.period = table, tau_ff, pd, period
        self.value = np.zeros(nj)
        self._pd = np.zeros(nj)
        self._hold = (None if pd is None or period is None
                      else ZeroOrderHold(pd, period, initial=np.zeros(nj), t0=t0))

    def latch(self, t: float, theta: Array, thetadot: Array) -> None:
        if self._hold is not None:
            self._hold.latch(t, theta, thetadot)
            self._pd = np.asarray(self._hold.held, float)
        elif self.pd is not None:
            self._pd = np.asarray(self.pd(t, theta, thetadot), float)
        self.value = self.table(np.array([t]))[0] + self.tau_ff + self._pd


class ClosedFormSystem:
    """A :class:`ClosedFormArm` under held joint torques, for
    :func:`flexdyn.sim.integrators.integrate`: x = (nu, nud, W_in, W_diss) (2 n_nu + 2,),
    W_in' = (E tau) . nud, W_diss' = nud . D nud; ``begin_step`` samples the torque."""

    def __init__(self, cf: ClosedFormArm, torque: _HeldTorque) -> None:
        self.cf, self.torque, self.n = cf, torque, cf.n_nu
        self.units = {"theta": "rad", "thetadot": "rad/s", "delta": "modal",
                      "motor_angle": "rad", "tau": "N m",
                      "kinetic_energy": "J", "potential_energy": "J", "work_in": "J",
                      "work_diss": "J"}

    def begin_step(self, t: float, x: Array) -> None:
        nj = self.cf.nj
        self.torque.latch(t, x[:nj], x[self.n:self.n + nj])

    def rhs(self, t: float, x: Array) -> Array:
        n = self.n
        nu, nud = x[:n], x[n:2 * n]
        tau = self.torque.value
        a = self.cf.accelerations(nu, nud, tau)
        return np.concatenate([nud, a, [float((self.cf.E @ tau) @ nud),
                                        float(nud @ (self.cf.D @ nud))]])

    def outputs(self, t: float, x: Array) -> dict[str, Array]:
        n, nj = self.n, self.cf.nj
        T, V = self.cf.energies(x[:n], x[n:2 * n])
        nd = self.cf.nd
        return {"theta": x[:nj].copy(), "thetadot": x[n:n + nj].copy(),
                "delta": x[nj:nj + nd].copy(), "motor_angle": x[nj + nd:n].copy(),
                "tau": self.torque.value.copy(),
                "kinetic_energy": np.array(T), "potential_energy": np.array(V),
                "work_in": np.array(x[2 * n]), "work_diss": np.array(x[2 * n + 1])}


def alternate_closed_form_accelerations(cf: ClosedFormArm, nu: Array, nud: Array, tau: Array
                                        ) -> Array:
    """nudd (n_nu,) of the alternate model on the closed-form terms (module docstring):
    B_alt nudd = E tau - H - K nu - D nud, B_alt = B(nu) with its (theta, delta) and
    (delta, theta) blocks zeroed.

    Parameters
    ----------
    cf : ClosedFormArm
        The compiled minimal-coordinate model (nu = (theta, delta, q_m)).
    nu, nud : ndarray, shape (n_nu,)
        Minimal coordinates and rates.
    tau : ndarray, shape (nj,)
        Joint torques [N m].
    """
    B, H = cf.terms(nu, nud)
    Ba = B.copy()
    nj, nd = cf.nj, cf.nd
    Ba[:nj, nj:nj + nd] = 0.0
    Ba[nj:nj + nd, :nj] = 0.0
    return np.linalg.solve(Ba, cf.E @ tau - H - cf.K @ nu - cf.D @ nud)


class AlternateClosedFormSystem(ClosedFormSystem):
    """:class:`ClosedFormSystem` with the alternate model's accelerations
    (:func:`alternate_closed_form_accelerations`); the same state, books and outputs."""

    def rhs(self, t: float, x: Array) -> Array:
        n = self.n
        nu, nud = x[:n], x[n:2 * n]
        tau = self.torque.value
        a = alternate_closed_form_accelerations(self.cf, nu, nud, tau)
        return np.concatenate([nud, a, [float((self.cf.E @ tau) @ nud),
                                        float(nud @ (self.cf.D @ nud))]])


class _AlternateModel:
    """The closed-form model's names that :func:`linearised_eigenvalues` reads, with the
    alternate accelerations."""

    def __init__(self, cf: ClosedFormArm) -> None:
        self.cf, self.n_nu, self.nj = cf, cf.n_nu, cf.nj

    def accelerations(self, nu: Array, nud: Array, tau: Array) -> Array:
        return alternate_closed_form_accelerations(self.cf, nu, nud, tau)


# ---------------------------------------------------------------------------------------------
# step-size safety
# ---------------------------------------------------------------------------------------------

def linearised_eigenvalues(cf: ClosedFormArm, nu: Array, nud: Array, tau: Array,
                           kp: Array | None = None, kd: Array | None = None) -> Array:
    """Eigenvalues [1/s] of d(nu, nud)'/d(nu, nud) at (nu, nud) under the torque tau (nj,) plus
    a joint PD -kp dtheta - kd dthetadot, by central differences of the accelerations."""
    n, nj = cf.n_nu, cf.nj
    kp = np.zeros(nj) if kp is None else np.broadcast_to(kp, (nj,))
    kd = np.zeros(nj) if kd is None else np.broadcast_to(kd, (nj,))
    x0 = np.concatenate([nu, nud])
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    for c in range(2 * n):
        h = FD_STEP * max(1.0, abs(x0[c]))
        acc = []
        for sgn in (1.0, -1.0):
            x = x0.copy()
            x[c] += sgn * h
            t = tau - kp * (x[:nj] - nu[:nj]) - kd * (x[n:n + nj] - nud[:nj])
            acc.append(cf.accelerations(x[:n], x[n:], t).copy())
        A[n:, c] = (acc[0] - acc[1]) / (2 * h)
    return np.linalg.eigvals(A)


def _amplification(method: str, z: np.ndarray) -> np.ndarray:
    if method == "euler":
        R = 1 + z
    elif method == "heun":
        R = 1 + z + z * z / 2
    else:
        R = 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24
    return np.abs(R)


def stable_step(method: str, eigenvalues: Array, tol: float = 1e-12) -> float:
    """Largest h [s] with |R(lambda h)| <= 1 + tol for every eigenvalue (real parts clipped at
    0) by bisection from the RK4 real-axis bound; inf when every eigenvalue is 0, 0 when no
    positive step is stable (Euler and Heun on an undamped oscillation)."""
    lam = np.asarray(eigenvalues, complex)
    lam = np.minimum(lam.real, 0.0) + 1j * lam.imag
    lam = lam[np.abs(lam) > 0]
    if lam.size == 0:
        return math.inf

    def ok(h: float) -> bool:
        return bool(np.all(_amplification(method, lam * h) <= 1.0 + tol))

    lo, hi = 0.0, 4.0 / float(np.max(np.abs(lam)))
    if ok(hi):
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def check_step(scenario: Scenario, method: str, dt: float, eigenvalues: Array) -> dict:
    """Raise :class:`StepSizeError` if a fixed explicit ``method`` with step dt is unstable on
    the linearised system (module docstring), unless ``simulation.allow_unstable_step``.
    Returns the metrics ``fastest_mode_rad_s``, ``max_stable_dt_s``."""
    lam = np.asarray(eigenvalues, complex)
    fast = float(np.max(np.abs(lam))) if lam.size else 0.0
    out = {"fastest_mode_rad_s": fast, "max_stable_dt_s": None}
    if method not in EXPLICIT:
        return out
    hmax = stable_step(method, lam)
    out["max_stable_dt_s"] = hmax if math.isfinite(hmax) else None
    clipped = np.minimum(lam.real, 0.0) + 1j * lam.imag
    stable = bool(np.all(_amplification(method, clipped * dt) <= 1.0 + 1e-12))
    if not stable and not scenario.data["simulation"].get("allow_unstable_step", False):
        raise StepSizeError(
            f"{scenario.path}: simulation.dt: expected a step <= {hmax:.4g} s, the stability "
            f"limit of {method} for the fastest mode |lambda| = {fast:.4g} 1/s (|R(lambda h)| "
            f"<= 1; rk4 on the imaginary axis |lambda| h <= 2.83), got {dt:g} s (set "
            "simulation.allow_unstable_step = true to run anyway)", file=str(scenario.path),
            key="simulation.dt", expected=hmax, got=dt, limit=hmax, method=method,
            fastest_mode=fast)
    return out


# ---------------------------------------------------------------------------------------------
# post-processing: tips, validity
# ---------------------------------------------------------------------------------------------

def _link_label(arm: FlexArm, i: int) -> str:
    return arm.skeleton.links[i].name


def validity_metrics(arm: FlexArm, delta: Array, bounds: dict[str, float],
                     cf: ClosedFormArm | None = None) -> tuple[dict[str, float], list[str]]:
    """Validity monitor (module docstring): metrics and warning sentences of the modal history
    delta (nt, nd) (the arm's layout, or that of ``cf`` when given: with segmented links the
    ratios are each segment's |w| / l and |w'| in its own frame, the largest over the link's
    segments reported, ``<link>_segments`` the count)."""
    delta = np.atleast_2d(delta)
    if cf is not None and len(cf.bodies) != cf.nj:
        return _segment_validity(arm, cf, delta, bounds)
    metrics: dict[str, float] = {}
    msgs = []
    one = len(arm.flexible) == 1
    for i in arm.flexible:
        basis = arm.bases[i]
        L = float(arm.skeleton.links[i].length)
        s = np.linspace(0.0, L, N_STATIONS)
        d = delta[:, arm.delta_slices[i]]
        w = d @ np.asarray(basis.shapes(s, "v", 0), float).T
        sl = d @ np.asarray(basis.shapes(s, "v", 1), float).T
        ratio, slope = float(np.max(np.abs(w)) / L), float(np.max(np.abs(sl)))
        name = _link_label(arm, i)
        pre = "" if one else f"{name}_"
        metrics[f"{pre}max_deflection_ratio"] = ratio
        metrics[f"{pre}max_slope_rad"] = slope
        if ratio > bounds["max_deflection_ratio"] or slope > bounds["max_slope_rad"]:
            msgs.append(f"flexible link {name}: max |w|/L = {ratio:.3g} (bound "
                        f"{bounds['max_deflection_ratio']:g}), max slope = {slope:.3g} rad "
                        f"(bound {bounds['max_slope_rad']:g}): beyond the small-deflection "
                        "range of the single floating-frame beam; split the link into segments "
                        f"(flexarm.segments = {_segments_hint(1, ratio, slope, bounds)}) or "
                        "lower the load")
    metrics["validity_ok"] = not msgs
    return metrics, msgs


def _segments_hint(k: int, ratio: float, slope: float, bounds: dict[str, float]) -> int:
    """Segment count suggested by the monitor: a segment of a link bent to curvature kappa has
    |w|/l ~ kappa l / 2 and slope ~ kappa l, both proportional to its length, so k segments
    beyond the bounds by a factor f become ceil(f k) (capped at the key's 64)."""
    f = max(ratio / bounds["max_deflection_ratio"], slope / bounds["max_slope_rad"])
    return int(min(64, max(k + 1, np.ceil(f * k))))


def _segment_validity(arm: FlexArm, cf: ClosedFormArm, delta: Array, bounds: dict[str, float]
                      ) -> tuple[dict[str, float], list[str]]:
    metrics: dict[str, float] = {}
    msgs = []
    one = len(arm.flexible) == 1
    worst: dict[int, list[float]] = {i: [0.0, 0.0] for i in arm.flexible}
    for i, _, basis, sl_d in cf.segment_table():
        ls = float(basis.length)
        s = np.linspace(0.0, ls, N_STATIONS)
        d = delta[:, sl_d]
        w = d @ np.asarray(basis.shapes(s, "v", 0), float).T
        sl = d @ np.asarray(basis.shapes(s, "v", 1), float).T
        worst[i][0] = max(worst[i][0], float(np.max(np.abs(w)) / ls))
        worst[i][1] = max(worst[i][1], float(np.max(np.abs(sl))))
    for i in arm.flexible:
        ratio, slope = worst[i]
        name = _link_label(arm, i)
        pre = "" if one else f"{name}_"
        k = cf.segments[i]
        metrics[f"{pre}max_deflection_ratio"] = ratio
        metrics[f"{pre}max_slope_rad"] = slope
        metrics[f"{pre}segments"] = k
        if ratio > bounds["max_deflection_ratio"] or slope > bounds["max_slope_rad"]:
            msgs.append(f"flexible link {name} ({k} segments): max |w|/l of a segment = "
                        f"{ratio:.3g} (bound {bounds['max_deflection_ratio']:g}), max slope in a "
                        f"segment's frame = {slope:.3g} rad (bound {bounds['max_slope_rad']:g}): "
                        "beyond the small-deflection range of the segments; use more segments "
                        f"(flexarm.segments = {_segments_hint(k, ratio, slope, bounds)}) or "
                        "lower the load")
    metrics["validity_ok"] = not msgs
    return metrics, msgs


def _warn_validity(msgs: list[str]) -> None:
    for m in msgs:
        warnings.warn(m, RuntimeWarning, stacklevel=3)


def _tip_channels(cf: ClosedFormArm, nu: Array) -> dict[str, Array]:
    nt = nu.shape[0]
    pos = np.zeros((nt, cf.nj, 2))
    z = np.zeros(cf.n_nu)
    for k in range(nt):
        P, _, _ = cf.tip_kinematics(nu[k], z)
        pos[k] = P[:, :2]
    return {"link_tips": pos, "tip_x": pos[:, -1, 0].copy(), "tip_y": pos[:, -1, 1].copy()}


UNITS = {"theta": "rad", "thetadot": "rad/s", "delta": "modal", "deltadot": "modal/s",
         "motor_angle": "rad",
         "tau": "N m", "tip_deflection": "m", "link_tips": "m", "tip_x": "m", "tip_y": "m",
         "kinetic_energy": "J", "potential_energy": "J", "work_in": "J", "work_diss": "J"}


# ---------------------------------------------------------------------------------------------
# analyses
# ---------------------------------------------------------------------------------------------

def _theta0(cfg: dict[str, Any], nj: int) -> tuple[Array, Array]:
    return (np.asarray(cfg.get("theta0", np.zeros(nj)), float),
            np.asarray(cfg.get("thetadot0", np.zeros(nj)), float))


def _static(scenario: Scenario, arm: FlexArm, cf: ClosedFormArm, theta: Array
            ) -> tuple[SimulationResult, Array, Array]:
    t0 = time.perf_counter()
    try:
        if len(cf.bodies) != cf.nj:  # segmented links: on the chain itself
            nu0, tau0 = cf.static_deflection(theta)
        else:
            nu0, tau0 = static_deflection(arm, theta)
    except FlexdynError as exc:
        raise SimulationDivergedError(f"{scenario.path}: static solve: {exc}",
                                      result=None) from exc
    tip = cf.tip_deflections(nu0)
    ch = {"theta": nu0[None, :arm.nj], "delta": nu0[None, arm.nj:arm.nj + cf.nd],
          "tau": tau0[None], "tip_deflection": tip[None], **_tip_channels(cf, nu0[None])}
    res = SimulationResult(t=np.zeros(1), channels=ch, units={k: UNITS[k] for k in ch})
    for i in range(arm.nj):
        res.metrics[f"holding_torque{i + 1}_nm"] = float(tau0[i])
    for i in arm.flexible:
        res.metrics[f"{_link_label(arm, i)}_tip_deflection_m"] = float(tip[i])
    res.metrics["tip_x_m"] = float(ch["tip_x"][0])
    res.metrics["tip_y_m"] = float(ch["tip_y"][0])
    vm, msgs = validity_metrics(arm, ch["delta"], scenario.data["validity"], cf)
    res.metrics.update(vm)
    _warn_validity(msgs)
    res.metrics["wall_time_s"] = time.perf_counter() - t0
    return res, nu0, tau0


def _simulate_compiled(cf: ClosedFormArm, x: Array, held: _HeldTorque,
                       settings: IntegratorSettings) -> tuple[Array, Array, Array, str]:
    """RK4 with the torque held over each step (compiled loop: one call without a controller,
    one per control sample with it), recorded every ``record_every`` steps. Returns
    (t (N,), states (N, 2n+2), tau (N, nj) held from each sample time on, status)."""
    n, nj, dt = cf.n_nu, cf.nj, settings.dt
    n_steps, rec = settings.n_steps, settings.record_every
    taus = held.table(np.arange(n_steps) * dt) + held.tau_ff
    X = np.zeros((n_steps // rec + 2, x.size))
    X[0] = x
    rows = 1
    if held.pd is None:
        r, done = cf.simulate(x, dt, taus, rec, X, 1, 0, MAX_STATE)
        rows += r
    else:
        # the PD is held for `every` steps: check_control_period has made period / dt an
        # integer, so the blocks fall on the sample times t_k = k period
        every = 1 if held.period is None else max(1, int(round(held.period / dt)))
        done = 0
        while done < n_steps:
            b = min(n_steps, done + every)
            taus[done:b] += np.asarray(held.pd(done * dt, x[:nj], x[n:n + nj]), float)
            r, k = cf.simulate(x, dt, taus[done:b], rec, X, rows, done, MAX_STATE)
            rows += r
            full = k == b - done
            done += k
            if not full:
                break
    X = X[:rows]
    steps = np.minimum(np.arange(rows) * rec, n_steps)
    if done < n_steps:  # diverged: the last row is the state after step `done`
        steps[-1] = done
    t = steps * dt
    tau = taus[np.minimum(steps, n_steps - 1)]
    status = "ok" if done == n_steps and np.all(np.isfinite(X[-1])) else "diverged"
    return t, X, tau, status


def _closed_form_channels(cf: ClosedFormArm, t: Array, X: Array, tau: Array
                          ) -> dict[str, Array]:
    n, nj, nd = cf.n_nu, cf.nj, cf.nd
    nu, nud = X[:, :n], X[:, n:2 * n]
    T, V, P = cf.outputs(X)
    if len(cf.bodies) != nj:  # segmented links: the tip's offset from the root frame's axis
        tipd = cf.root_frame_deflections(nu[:, :nj], P)
    else:
        phiL = np.zeros((n, nj))  # tip deflections = nu @ phiL
        for i in cf.arm.flexible:
            r = nj + np.arange(nd)[cf.arm.delta_slices[i]]
            phiL[r, i] = cf.arm.body(i).body.station("tip").phi_v[0]
        tipd = nu @ phiL
    ch = {"theta": nu[:, :nj].copy(), "thetadot": nud[:, :nj].copy(),
          "delta": nu[:, nj:nj + nd].copy(), "deltadot": nud[:, nj:nj + nd].copy(),
          "motor_angle": nu[:, nj + nd:].copy(), "tau": tau, "tip_deflection": tipd,
          "link_tips": P[:, :, :2].copy(), "tip_x": P[:, -1, 0].copy(),
          "tip_y": P[:, -1, 1].copy(), "kinetic_energy": T, "potential_energy": V,
          "work_in": X[:, 2 * n].copy(), "work_diss": X[:, 2 * n + 1].copy()}
    return ch


def _dynamic_metrics(res: SimulationResult, arm: FlexArm, nj: int) -> None:
    th = res["theta"]
    for i in range(nj):
        res.metrics[f"theta{i + 1}_final_rad"] = float(th[-1, i])
    res.metrics["max_joint_torque_nm"] = float(np.max(np.abs(res["tau"])))
    for i in arm.flexible:
        res.metrics[f"{_link_label(arm, i)}_max_tip_deflection_m"] = float(
            np.max(np.abs(res["tip_deflection"][:, i])))


def _dynamic(scenario: Scenario, arm: FlexArm, cf: ClosedFormArm, progress: bool | None
             ) -> dict[str, SimulationResult]:
    cfg = _cfg(scenario)
    sim = scenario.data["simulation"]
    settings = settings_from(sim)
    nj, n = arm.nj, cf.n_nu
    theta0, thetadot0 = _theta0(cfg, nj)
    results: dict[str, SimulationResult] = {}
    nu0 = np.zeros(n)
    nu0[:nj] = theta0
    if arm.nm:
        nu0[nj + cf.nd:] = theta0[list(arm.flex_joints)]
    tau_ff = np.zeros(nj)
    if cfg.get("initial", "rest") == "static":
        sres, nu0, tau_ff = _static(scenario, arm, cf, theta0)
        results["static"] = sres
    nud0 = np.zeros(n)
    nud0[:nj] = thetadot0
    if arm.nm:
        nud0[nj + cf.nd:] = thetadot0[list(arm.flex_joints)]
    pd, period = _controller(scenario, arm, theta0)
    if period is not None:
        from flexdyn.scenario.runner import check_control_period

        check_control_period(scenario, "controllers[0]", period, settings)
    table = torque_table(scenario, nj, [lk.joint for lk in arm.skeleton.links])
    held = _HeldTorque(table, nj, tau_ff, pd, period)
    held.latch(0.0, nu0[:nj], nud0[:nj])
    kp = kd = None
    if pd is not None:
        kp, kd = pd.kp, pd.kd
    alternate = cfg["coupling"] == "alternate"
    model = _AlternateModel(cf) if alternate else cf  # the same accelerations on both routes
    step = check_step(scenario, settings.method, settings.dt,
                      linearised_eigenvalues(model, nu0, nud0, held.value, kp, kd))
    held = _HeldTorque(table, nj, tau_ff, pd, period)
    bounds = scenario.data["validity"]
    if arm.nb:
        nu0, nud0 = _base_initial(scenario, arm, nu0, nud0)
    try:
        if cfg["model"] == "assembly":
            res = _dynamic_assembly(arm, nu0, nud0, held, settings, progress)
        elif settings.method == "rk4" and not alternate:
            x = np.concatenate([nu0, nud0, [0.0, 0.0]])
            w0 = time.perf_counter()
            t, X, tau, status = _simulate_compiled(cf, x, held, settings)
            ch = _closed_form_channels(cf, t, X, tau)
            wall = time.perf_counter() - w0  # integration and post-processing
            res = SimulationResult(t=t, channels=ch, units={k: UNITS[k] for k in ch},
                                   status=status,
                                   message="" if status == "ok" else
                                   f"|state| exceeded {MAX_STATE:g} at t = {t[-1]:g} s")
            res.metrics["energy_balance_rel"] = res.energy_balance_rel()
            sim_t = float(t[-1])
            res.metrics["wall_time_s"] = wall
            res.metrics["realtime_factor"] = sim_t / wall if wall > 0 else None
            res.metrics["simulated_time_s"] = sim_t
            if status != "ok":
                raise SimulationDivergedError(f"{scenario.path}: {res.message}", result=res)
        else:
            system = (AlternateClosedFormSystem if alternate else ClosedFormSystem)(cf, held)
            x0 = np.concatenate([nu0, nud0, [0.0, 0.0]])
            res = simulate_system(system, x0, settings, progress)
            nu_rows = _nu_rows(res)
            res.channels.update(_tip_channels(cf, nu_rows))
            res.channels["tip_deflection"] = np.array([cf.tip_deflections(v) for v in nu_rows])
            res.units.update({k: UNITS[k] for k in ("link_tips", "tip_x", "tip_y",
                                                      "tip_deflection")})
    except SimulationDivergedError as exc:
        part = getattr(exc, "result", None)
        if part is not None:
            results["main"] = part
        exc.results = results
        raise
    res.metrics.update(step)
    _dynamic_metrics(res, arm, nj)
    if arm.nb:
        pitch = res["pitch"]
        res.metrics["pitch_max_rad"] = float(np.max(np.abs(pitch)))
        res.metrics["pitch_final_rad"] = float(pitch[-1])
        if arm.platform.orbit_rate is None:
            res.metrics["momentum_com_max"] = float(np.max(np.abs(res["momentum"][:, 2])))
    vm, msgs = validity_metrics(arm, res["delta"], bounds, cf)
    res.metrics.update(vm)
    _warn_validity(msgs)
    results["main"] = res
    return results


def _base_initial(scenario: Scenario, arm: FlexArm, nu0: Array, nud0: Array
                  ) -> tuple[Array, Array]:
    """nu0, nud0 extended by the platform's coordinates and rates (module docstring)."""
    base = scenario.data["base"]
    qb = np.zeros(arm.nb)
    qb[-1] = base["pitch0"]
    nu = np.concatenate([nu0, qb])
    if arm.platform.orbit_rate is None:
        q, _ = arm.configure(nu)
        return nu, zero_momentum_rates(arm, q, nud0)
    vb = np.zeros(arm.nb)
    vb[-1] = base["pitch_rate0"]
    return nu, np.concatenate([nud0, vb])


def _nu_rows(res: SimulationResult) -> Array:
    """nu (N, n_nu) = (theta, delta, motor angles) of a closed-form result's channels."""
    return np.concatenate([res["theta"], res["delta"], res["motor_angle"]], axis=1)


def _dynamic_assembly(arm: FlexArm, nu0: Array, nud0: Array, held: _HeldTorque,
                      settings: IntegratorSettings, progress: bool | None) -> SimulationResult:
    class _Torque:
        def latch(self, t: float, q: Array, v: Array) -> None:
            nu = arm.nu_of(q)
            held.latch(t, nu[:arm.nj], (arm.S @ v)[:arm.nj])

        def __call__(self, t: float, q: Array, v: Array) -> Array:
            return held.value

    system = FlexArmSystem(arm, _Torque())
    x0 = system.initial_state(nu0, nud0)
    res = simulate_system(system, x0, settings, progress)
    q = res["q"]
    pos = np.zeros((q.shape[0], arm.nj, 2))
    for k in range(q.shape[0]):
        for i in range(arm.nj):
            b = arm.body(i)
            pos[k, i] = b.point_pose(q[k][arm.asm.slices[b.name]], "tip")[:2]
    res.channels.update({"link_tips": pos, "tip_x": pos[:, -1, 0].copy(),
                         "tip_y": pos[:, -1, 1].copy()})
    res.units.update({k: UNITS[k] for k in ("link_tips", "tip_x", "tip_y")})
    return res


def _frequencies(scenario: Scenario, arm: FlexArm) -> dict[str, SimulationResult]:
    cfg = _cfg(scenario)
    fq = cfg.get("frequencies")
    if fq is None:
        raise _err(scenario, "flexarm.frequencies", "a [flexarm.frequencies] table with "
                   "configurations (analysis = 'frequencies')", None)
    th = []
    for k, c in enumerate(fq["configurations"]):
        if len(c["theta"]) != arm.nj:
            raise _err(scenario, f"flexarm.frequencies.configurations[{k}].theta",
                       f"{arm.nj} joint angles", c["theta"])
        th.append(c["theta"])
    t0 = time.perf_counter()
    n = fq["n"]
    F = np.full((len(th), n), np.nan)
    for k, theta in enumerate(th):
        f = np.sort(frequencies(arm, theta, joints=fq["joints"], n=None))
        if fq["joints"] == "free" or (arm.nb and arm.platform.orbit_rate is None):
            # drop the rigid-body (zero) modes of a gravity-free arm or free-floating base
            f = f[np.abs(f) > 1e-6 * max(1.0, float(np.max(np.abs(f))))]
        F[k, :min(n, f.size)] = f[:n]
    ch = {"theta": np.asarray(th, float), "frequencies_hz": F}
    res = SimulationResult(t=np.arange(len(th), dtype=float), channels=ch,
                           units={"theta": "rad", "frequencies_hz": "Hz"})
    for k in range(n):
        col = F[:, k]
        res.metrics[f"f{k + 1}_min_hz"] = float(np.nanmin(col)) if np.any(np.isfinite(col)) \
            else None
        res.metrics[f"f{k + 1}_max_hz"] = float(np.nanmax(col)) if np.any(np.isfinite(col)) \
            else None
    res.metrics["configurations"] = len(th)
    res.metrics["wall_time_s"] = time.perf_counter() - t0
    return {"main": res}


def run_flexarm(scenario: Scenario, progress: bool | None = None
                ) -> dict[str, SimulationResult]:
    """Run a ``kind = "flexarm"`` scenario (module docstring)."""
    cfg = _cfg(scenario)
    if cfg["analysis"] != "dynamic":
        for key, present in (("flexarm.torques", cfg["torques"]),
                             ("controllers", scenario.data.get("controllers"))):
            if present:
                raise _err(scenario, key, f"no inputs for analysis = {cfg['analysis']!r} "
                           "(inputs drive the dynamic analysis only)", f"{len(present)} entries")
    if "frequencies" in cfg and cfg["analysis"] != "frequencies":
        raise _err(scenario, "flexarm.frequencies", "analysis = 'frequencies' with this table",
                   cfg["analysis"])
    arm = build_flexarm(scenario)
    if arm.nb and cfg["analysis"] == "static":
        raise _err(scenario, "base.kind", "'fixed' for analysis = 'static' (no gravity on a "
                   "moving base)", scenario.data["base"]["kind"])
    if arm.nb and cfg["analysis"] == "dynamic" and cfg["model"] != "assembly":
        raise _err(scenario, "flexarm.model", "'assembly' with a moving base ([base] kind "
                   f"{scenario.data['base']['kind']!r})", cfg["model"])
    segments = cfg["segments"]
    if isinstance(segments, list) and len(segments) != arm.nj:
        raise _err(scenario, "flexarm.segments", f"one value or one per link ({arm.nj})",
                   segments)
    segments = [int(k) for k in segments] if isinstance(segments, list) else int(segments)
    split = any(k > 1 for k in (segments if isinstance(segments, list) else [segments]))
    if split and (cfg["analysis"] == "frequencies" or cfg["model"] == "assembly"):
        what = ("analysis = 'frequencies'" if cfg["analysis"] == "frequencies"
                else "model = 'assembly'")
        raise _err(scenario, "flexarm.segments", f"1 with {what} (segmented links run on the "
                   "closed-form chain: analyses 'dynamic' and 'static')", segments)
    if cfg["coupling"] == "alternate":
        unsupported = [(cfg["analysis"] == "frequencies", "flexarm.analysis", "'dynamic' or "
                        "'static' (the frequencies are the full model's)", cfg["analysis"]),
                       (split, "flexarm.segments", "1 (segmented links have no alternate "
                        "model)", segments),
                       (bool(arm.nb), "base.kind", "'fixed' (a moving base has no alternate "
                        "model)", (scenario.data.get("base") or {}).get("kind"))]
        for bad, key, expected, got in unsupported:
            if bad:
                raise _err(scenario, key, f"{expected} with flexarm.coupling = 'alternate'",
                           got)
    if cfg["analysis"] == "frequencies":
        return _frequencies(scenario, arm)
    if cfg["analysis"] == "static" and not np.any(arm.gravity):
        raise _err(scenario, "world.gravity", "an in-plane gravity (gx, gy) != 0 for "
                   "analysis = 'static'", scenario.data["world"]["gravity"])
    try:
        cf = ClosedFormArm(build_flexarm(scenario, with_base=False, coupling="full")
                           if arm.nb or arm.coupling != "full" else arm, segments)
    except FlexdynError as exc:
        key = "flexarm.segments" if getattr(exc, "name", None) == "segments" else "flexarm"
        raise ScenarioError(f"{scenario.path}: {key}: {exc}", file=str(scenario.path),
                            key=key, expected=getattr(exc, "expected", None),
                            got=getattr(exc, "got", None)) from exc
    if cfg["analysis"] == "static":
        theta0, _ = _theta0(cfg, arm.nj)
        res, _, _ = _static(scenario, arm, cf, theta0)
        return {"main": res}
    return _dynamic(scenario, arm, cf, progress)


def plot_flexarm(out_dir: Path, scenario: Scenario, results: dict[str, SimulationResult]
                 ) -> list[Path]:
    """frequencies.csv and frequencies.png (first four against the configuration) of a
    frequency map; the tip path of a dynamic run."""
    import matplotlib.pyplot as plt

    from flexdyn.scenario.plots import save_figure

    files: list[Path] = []
    res = results.get("main")
    if res is None:
        return files
    if "frequencies_hz" in res.channels:
        th, F = res["theta"], res["frequencies_hz"]
        head = ",".join([f"theta{i + 1}_rad" for i in range(th.shape[1])]
                        + [f"f{k + 1}_hz" for k in range(F.shape[1])])
        np.savetxt(out_dir / "frequencies.csv", np.hstack([th, F]), delimiter=",",
                   header=head, comments="")
        files.append(out_dir / "frequencies.csv")
        var = np.ptp(th, axis=0)
        j = int(np.argmax(var)) if th.shape[0] > 1 else 0
        fig, ax = plt.subplots(figsize=(7, 4))
        for k in range(min(4, F.shape[1])):
            ax.plot(th[:, j], F[:, k], "o-", label=f"mode {k + 1}")
        ax.set_xlabel(f"theta{j + 1} [rad]")
        ax.set_ylabel("f [Hz]")
        ax.grid(True, alpha=0.3)
        ax.legend()
        save_figure(fig, out_dir / "frequencies.png", files)
    elif "tip_x" in res.channels and res.t.size > 1:
        fig, ax = plt.subplots(figsize=(5, 5))
        ax.plot(res["tip_x"], res["tip_y"])
        ax.set_xlabel("tip x [m]")
        ax.set_ylabel("tip y [m]")
        ax.set_aspect("equal")
        ax.grid(True, alpha=0.3)
        save_figure(fig, out_dir / "tip_path.png", files)
    return files


register_runner("flexarm", run_flexarm, plotter=plot_flexarm)
