"""Scenario kind ``"smart-beam"``: a beam with bonded piezoelectric patches and viscoelastic
layers, released from a static tip deflection, under active damping laws sampled at the step.

Model: :func:`flexdyn.control.smart_beam.build_smart_plant` (FEM beam with the patches'
composite sections, layers reduced with their Zener / Kelvin-Voigt cores, modal structural
damping ``[smart_beam] damping_ratio``); the loop is stepped exactly at ``simulation.dt`` (the
control period: one zero-order-hold map per step, :func:`flexdyn.control.smart_beam.
simulate_loop`), so ``simulation.integrator`` is not used. The ports are the collocated pairs
of ``[[piezo]]`` (single patches add their mass and stiffness only). Tables:
:mod:`flexdyn.scenario.smart_format`.

Laws (:mod:`flexdyn.control.vibration_feedback`, :mod:`flexdyn.control.lqg`), designed on the
beam without layers so that a case with layers runs the same law: DVF V = -g sgn(r) i
(``added_zeta``: g = 2 zeta omega_1 / |r_1|, the first-order damping added to mode 1), PPF on
the charge (``gain_ratio`` = g |G(0)|), PD on the sensor voltage, modal LQG on ``n_design``
modes (the plant's other modes are its spillover test). Saturation at the voltage limit.

Metrics per case: ``zeta_mode1..3`` (continuous closed-loop eigenvalues matched to the real
modes by MAC), ``frequency_mode1_hz``, ``settle_time_s`` (the tip deflection into 2 % of
its largest value, its initial one; :func:`flexdyn.sim.metrics.settle_time`),
``piezo_voltage_peak_v``, ``energy_balance_rel`` (exact books of the voltages' work and the
dissipation), ``closed_loop_stable`` and ``max_real_part_1_s`` (continuous loop),
``sampled_spectral_radius`` (the sampled loop at dt, saturation aside; < 1 stable),
``largest_stable_sampled_gain`` (dvf [V/A], ppf [V/C]: the largest gain whose sampled loop is
stable, bisection up to 1e6 times the case's gain), ``loss_factor_mode1`` and
``mse_loss_factor_mode1`` (cases with layers: complex eigenvalue and modal strain energy,
:meth:`flexdyn.beam.layers.LayeredBeam.loss_factors`), ``cpu_time_s``, ``wall_time_s``. Plots:
``bode_collocated.png`` (charge/voltage of the first pair, poles and zeros marked),
``dvf_root_locus.png``, ``tip_response.png``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flexdyn.beam.section import BeamProperties, Material, Section
from flexdyn.errors import FlexdynError, ScenarioError, SimulationDivergedError
from flexdyn.scenario.loader import Scenario
from flexdyn.scenario.runner import register_runner, run_cases
from flexdyn.scenario.smart_format import (
    ACTIVE_KINDS,
    check_smart_tables,
    piezo_patches,
    viscoelastic_layers,
)
from flexdyn.sim.integrators import single_threaded_blas
from flexdyn.sim.metrics import settle_time
from flexdyn.sim.result import SimulationResult

if TYPE_CHECKING:  # the plant and the laws load python-control: imported when a run starts
    from flexdyn.control.smart_beam import SmartBeamPlant
    from flexdyn.control.vibration_feedback import VibrationLaw

__all__ = ["SmartSetup", "build_smart_setup", "run_smart_beam", "plot_smart_beam"]

UNITS = {"tip": "m", "voltage": "V", "kinetic_energy": "J", "potential_energy": "J",
         "work_in": "J", "work_diss": "J"}
GAIN_SEARCH_MAX = 1e6  # largest_stable_sampled_gain: searched up to this multiple of the gain


def _fail(scenario: Scenario, key: str, expected: str, got: Any) -> ScenarioError:
    file = str(scenario.path)
    return ScenarioError(f"{file}: {key}: expected {expected}, got {got!r}", file=file, key=key,
                         expected=expected, got=got)


def _rewrap(scenario: Scenario, key: str, exc: FlexdynError) -> ScenarioError:
    file = str(scenario.path)
    return ScenarioError(f"{file}: {key}: {exc}", file=file, key=key,
                         expected=getattr(exc, "expected", None), got=getattr(exc, "got", None))


class SmartSetup:
    """What a smart-beam scenario describes: the plants (one per set of layers), the laws
    (one per active-damping controller), the cases, the initial state and the step.

    Attributes: ``bare`` (:class:`~flexdyn.control.smart_beam.SmartBeamPlant` without
    layers), ``plants`` {tuple of layer names: plant}, ``laws`` {controller name: law},
    ``kinds`` {controller name: kind}, ``cases`` [(name, controller or None, layer names)],
    ``tip0`` [m], ``dt`` [s], ``duration`` [s], ``every`` (recording stride in steps).
    """

    def __init__(self) -> None:
        self.bare: SmartBeamPlant
        self.plants: dict[tuple[str, ...], SmartBeamPlant] = {}
        self.laws: dict[str, VibrationLaw] = {}
        self.kinds: dict[str, str] = {}
        self.gains: dict[str, float] = {}
        self.cases: list[tuple[str, str | None, tuple[str, ...]]] = []
        self.tip0 = 0.0
        self.dt = 0.0
        self.duration = 0.0
        self.every = 1


def _law(scenario: Scenario, i: int, c: dict[str, Any], bare: SmartBeamPlant,
         pairs: dict[str, tuple[int, int]], limits: np.ndarray) -> tuple[VibrationLaw, float]:
    """(law, its scalar gain or nan) of controllers[i] on the pairs of ``bare``."""
    from flexdyn.control.lqg import ModalLQG
    from flexdyn.control.vibration_feedback import (
        DirectVelocityFeedback,
        PositivePositionFeedback,
        VoltagePD,
    )

    m = len(pairs)
    names = list(pairs)
    on = np.ones(m)
    if "patch" in c:
        on = np.array([1.0 if n == c["patch"] else 0.0 for n in names])
    lim = np.full(m, c["voltage_limit"]) if "voltage_limit" in c else limits
    lim_arg = None if np.all(np.isinf(lim)) else lim
    signs = [bare.residue_sign(j, j) for j in range(m)]
    kind = c["kind"]
    if kind == "dvf":
        sel = int(np.argmax(on))
        g = c["gain"] if "gain" in c else bare.dvf_gain(c["added_zeta"], 0, sel, sel)
        return DirectVelocityFeedback(g * on, signs, m=m, voltage_limit=lim_arg), float(g)
    if kind == "ppf":
        sel = int(np.argmax(on))
        model = bare.patched_model
        assert model is not None
        g = c["gain"] if "gain" in c else c["gain_ratio"] / abs(model.dc_gain(sel, sel))
        wf = 2.0 * math.pi * c["filter_hz"] if "filter_hz" in c else float(bare.omega[0])
        zf = c.get("filter_zeta", 0.3)
        return PositivePositionFeedback(g * on, wf, zf, signs, m=m,
                                        voltage_limit=lim_arg), float(g)
    if kind == "voltage-pd":
        return VoltagePD(c["kp"] * on, c["kd"] * on, bare.capacitance, signs, m=m,
                         voltage_limit=lim_arg), float("nan")
    if "patch" in c:
        raise _fail(scenario, f"controllers[{i}].patch", "no patch for kind 'lqg' (it uses "
                    "every collocated pair)", c["patch"])
    model = bare.patched_model
    assert model is not None
    if c["n_design"] > model.n:
        raise _fail(scenario, f"controllers[{i}].n_design", f"at most smart_beam.modes = "
                    f"{model.n}", c["n_design"])
    return ModalLQG(model, c["n_design"], c["target_zeta"], observer_zeta=c.get("observer_zeta"),
                    voltage_limit=lim_arg), float("nan")


def build_smart_setup(scenario: Scenario, bare_only: bool = False) -> SmartSetup:
    """Validate the smart-beam tables across each other and build the plants and laws
    (``bare_only``: the plant without layers alone)."""
    from flexdyn.control.smart_beam import build_smart_plant

    d = scenario.data
    file = str(scenario.path)
    if "smart_beam" not in d:
        raise _fail(scenario, "smart_beam", "a [smart_beam] table for kind 'smart-beam'", None)
    if d.get("robots"):
        raise _fail(scenario, "robots", "none for kind 'smart-beam'", len(d["robots"]))
    check_smart_tables(d, file)
    for i, c in enumerate(d.get("controllers", [])):
        if c["kind"] not in ACTIVE_KINDS:
            raise _fail(scenario, f"controllers[{i}].kind", "an active-damping kind ("
                        f"{', '.join(ACTIVE_KINDS)}) for kind 'smart-beam'", c["kind"])
    sb = d["smart_beam"]
    patches, act, sen, pairs = piezo_patches(d, file, sb["name"])
    if not pairs:
        raise _fail(scenario, "piezo", "at least one collocated pair (kind = "
                    "'collocated-pair') on the smart_beam", len(patches))
    a_idx = [act[j] for j, _ in pairs.values()]
    s_idx = [sen[k] for _, k in pairs.values()]
    sim = d["simulation"]
    su = SmartSetup()
    su.dt = sim["dt"]
    su.duration = sim["duration"]
    out_dt = sim.get("output_dt", su.dt)
    ratio = out_dt / su.dt
    su.every = max(1, int(round(ratio)))
    if abs(ratio - su.every) > 1e-9 * su.every:
        raise _fail(scenario, "simulation.output_dt", f"a whole number of steps dt = "
                    f"{su.dt:g} s", out_dt)
    su.tip0 = sb["tip_deflection"]
    try:
        props = BeamProperties.from_material(
            sb["length"], Material(E=sb["E"], rho=sb["rho"], G=sb.get("G", sb["E"] / 2.6)),
            Section.rect(sb["width"], sb["thickness"]))
    except FlexdynError as exc:
        raise _rewrap(scenario, "smart_beam", exc) from exc

    def plant(layer_names: tuple[str, ...], fit_hz: float) -> SmartBeamPlant:
        layers = viscoelastic_layers(d, file, sb["name"], list(layer_names), fit_hz)
        try:
            return build_smart_plant(props, sb["thickness"], patches, a_idx, s_idx,
                                     layers=layers, n_modes=sb["modes"],
                                     elements=sb["elements"], bc=sb["bc"],
                                     zeta_s=sb["damping_ratio"], loss_modes=1)
        except FlexdynError as exc:
            key = "layers" if layer_names else "smart_beam"
            raise _rewrap(scenario, key, exc) from exc

    su.bare = plant((), 1.0)
    su.plants[()] = su.bare
    if bare_only:
        return su
    limits = np.array([patches[a].voltage_limit or math.inf for a in a_idx], dtype=float)
    for i, c in enumerate(d.get("controllers", [])):
        try:
            law, g = _law(scenario, i, c, su.bare, pairs, limits)
        except ScenarioError:
            raise
        except FlexdynError as exc:
            raise _rewrap(scenario, f"controllers[{i}]", exc) from exc
        su.laws[c["name"]] = law
        su.kinds[c["name"]] = c["kind"]
        su.gains[c["name"]] = g
    fit_hz = float(su.bare.omega[0]) / (2.0 * math.pi)
    cases = d.get("cases") or [{"name": "open_loop", "layers": []}]
    for case in cases:
        key = tuple(case["layers"])
        if key not in su.plants:
            su.plants[key] = plant(key, fit_hz)
        su.cases.append((case["name"], case.get("controller"), key))
    return su


def _with_gain(law: VibrationLaw, g: float) -> VibrationLaw:
    """The law of the same kind and channels at scalar gain g (the case's gain pattern)."""
    from flexdyn.control.vibration_feedback import DirectVelocityFeedback, PositivePositionFeedback

    on = (np.asarray(law.gain) > 0).astype(float)  # type: ignore[attr-defined]
    if isinstance(law, DirectVelocityFeedback):
        return DirectVelocityFeedback(g * on, law.sign, m=law.m)
    assert isinstance(law, PositivePositionFeedback)
    return PositivePositionFeedback(g * on, law.omega_f, law.zeta_f, law.sign, m=law.m)


def largest_stable_sampled_gain(plant: SmartBeamPlant, law: VibrationLaw, g: float,
                                dt: float, rel_tol: float = 1e-3) -> float | None:
    """Largest scalar gain in (0, GAIN_SEARCH_MAX g] whose loop sampled at dt [s] is stable
    (spectral radius of :func:`~flexdyn.control.smart_beam.sampled_loop_matrix` < 1), by
    bisection in log g from the case's gain g; None when g itself is unstable."""
    from flexdyn.control.smart_beam import sampled_loop_matrix
    from flexdyn.control.vibration_feedback import spectral_radius

    def stable(gain: float) -> bool:
        return spectral_radius(sampled_loop_matrix(plant, _with_gain(law, gain), dt)) < 1.0

    if not stable(g):
        return None
    lo, hi = g, g * GAIN_SEARCH_MAX
    if stable(hi):
        return float(hi)
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return float(lo)


def run_case(su: SmartSetup, name: str) -> SimulationResult:
    """One case of a :class:`SmartSetup` (module docstring for the metrics)."""
    from flexdyn.control.smart_beam import sampled_loop_matrix, simulate_loop
    from flexdyn.control.vibration_feedback import spectral_radius

    case = next(c for c in su.cases if c[0] == name)
    _, ctrl, layers = case
    plant = su.plants[layers]
    law = None if ctrl is None else su.laws[ctrl]
    A_cl = plant.closed_loop(law)
    _, zeta, _ = plant.modal_damping(A_cl, 3)
    growth = float(np.max(np.linalg.eigvals(A_cl).real))
    rho = spectral_radius(sampled_loop_matrix(plant, law, su.dt))
    x0 = plant.static_state(su.tip0)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    run = simulate_loop(plant, law, x0, su.dt, su.duration, su.every)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    channels = {"tip": run.tip, "voltage": run.voltage, "kinetic_energy": run.kinetic,
                "potential_energy": run.potential, "work_in": run.work_in,
                "work_diss": run.work_diss}
    res = SimulationResult(t=run.t, channels=channels, units=dict(UNITS))
    if not all(np.isfinite(v).all() for v in channels.values()):
        res.status = "diverged"
        res.message = "non-finite states (the sampled loop is unstable)"
        raise SimulationDivergedError(f"case {name}: non-finite states (sampled spectral "
                                      f"radius {rho:.6g})", result=res)
    m: dict[str, Any] = {f"zeta_mode{k + 1}": float(zeta[k]) for k in range(len(zeta))}
    m["frequency_mode1_hz"] = float(plant.omega[0]) / (2.0 * math.pi)
    m["settle_time_s"] = settle_time(run.t, run.tip)
    m["piezo_voltage_peak_v"] = run.voltage_peak
    m["energy_balance_rel"] = run.energy_balance_rel
    m["closed_loop_stable"] = growth < 0.0
    m["max_real_part_1_s"] = growth
    m["sampled_spectral_radius"] = rho
    if ctrl is not None and su.kinds[ctrl] in ("dvf", "ppf"):
        m["gain"] = su.gains[ctrl]
        m["largest_stable_sampled_gain"] = largest_stable_sampled_gain(
            plant, law, su.gains[ctrl], su.dt)  # type: ignore[arg-type]
    if layers and plant.loss is not None:
        m["loss_factor_mode1"] = float(plant.loss.loss_factors[0])
        m["mse_loss_factor_mode1"] = float(plant.loss.mse_loss_factors[0])
    m["cpu_time_s"] = cpu
    m["wall_time_s"] = wall
    m["simulated_time_s"] = float(run.t[-1])
    res.metrics.update(m)
    return res


def run_smart_beam(scenario: Scenario, progress: bool | None = None
                   ) -> dict[str, SimulationResult]:
    """Every ``[[cases]]`` entry in order (``open_loop`` alone when there are none)."""
    with single_threaded_blas():
        su = build_smart_setup(scenario)
        return run_cases([c[0] for c in su.cases], lambda name: run_case(su, name))


def plot_smart_beam(out_dir: Path, scenario: Scenario,
                    results: dict[str, SimulationResult]) -> list[Path]:
    """``bode_collocated.png``, ``dvf_root_locus.png`` and ``tip_response.png`` (module
    docstring). Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flexdyn.control.vibration_feedback import DirectVelocityFeedback
    from flexdyn.scenario.plots import save_figure

    with single_threaded_blas():
        su = build_smart_setup(scenario, bare_only=True)
    model = su.bare.patched_model
    assert model is not None
    files: list[Path] = []
    # Bode plot of the first pair's charge per volt, poles and zeros marked
    poles = np.sort(model.omega)
    z = model.zeros(0, 0)
    zeros = np.sort(z.imag[z.imag > 0])
    w = np.logspace(np.log10(0.3 * poles[0]), np.log10(1.5 * poles[-1]), 2000)
    G = model.frequency_response(w, 0, 0)
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 6.0))
    ax1.loglog(w / (2 * math.pi), np.abs(G), lw=1.0)
    for wp in poles:
        ax1.axvline(wp / (2 * math.pi), color="C3", lw=0.6, ls=":")
    ax1.plot(poles / (2 * math.pi), np.abs(model.frequency_response(poles, 0, 0)), "x",
             color="C3", label="poles")
    if zeros.size:
        ax1.plot(zeros / (2 * math.pi), np.abs(model.frequency_response(zeros, 0, 0)), "o",
                 mfc="none", color="C2", label="zeros")
    ax1.set_ylabel("|Q / V| [C/V]")
    ax1.legend(fontsize=8)
    ax2.semilogx(w / (2 * math.pi), np.unwrap(np.angle(G)) * 180 / math.pi, lw=1.0)
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [Hz]")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"{scenario.name}: collocated charge / voltage (poles and zeros alternate)",
                 fontsize=10)
    save_figure(fig, Path(out_dir) / "bode_collocated.png", files)
    # root locus of DVF on the bare beam: closed-loop eigenvalues for g over six decades
    g_ref = su.bare.dvf_gain(0.05)
    fig, ax = plt.subplots(figsize=(6.5, 6.0))
    lam_all = []
    gains = g_ref * np.logspace(-3, 3, 121)
    for g in gains:
        law = DirectVelocityFeedback(g, su.bare.residue_sign(), m=1)
        lam = np.linalg.eigvals(su.bare.closed_loop(law))
        lam_all.append(lam[lam.imag >= 0])
    pts = np.concatenate(lam_all)
    ax.plot(pts.real, pts.imag, ".", ms=2, color="C0", label="closed loop, g > 0")
    ol = np.linalg.eigvals(su.bare.A)
    ax.plot(ol.real, ol.imag, "x", color="C3", label="open loop (g = 0)")
    ax.plot(np.zeros_like(zeros), zeros, "o", mfc="none", color="C2",
            label="zeros (g -> inf)")
    top = 1.2 * float(su.bare.omega[min(3, su.bare.n - 1)])
    ax.set_ylim(0, top)
    ax.set_xlim(-0.8 * top, 0.05 * top)
    ax.set_xlabel("Re s [1/s]")
    ax.set_ylabel("Im s [rad/s]")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax.set_title("DVF root locus, V = -g sgn(r) i (collocated: left half-plane for all g)",
                 fontsize=9)
    save_figure(fig, Path(out_dir) / "dvf_root_locus.png", files)
    # tip responses
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for case, r in results.items():
        if "tip" in r.channels:
            ax.plot(r.t, 1e3 * r["tip"], lw=0.8, label=case)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tip deflection [mm]")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(True, alpha=0.3)
    save_figure(fig, Path(out_dir) / "tip_response.png", files)
    return files


register_runner("smart-beam", run_smart_beam, plotter=plot_smart_beam)
