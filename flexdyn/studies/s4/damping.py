"""Passive, active and hybrid damping of link 2 of the two-link arm (study S4, group
``damping``).

Reading of the set-up: with the joints locked, gravity off and link 1 rigid (the rigid-flexible
combination) link 2 is a clamped-free strip, clamped at joint 2 (its hub sits at the clamp and
does not move), carrying at its free end the URDF's tip body (the payload: mass m, static
moment S = m c and inertia J = J_c + m c^2 about the end, c its centre of mass beyond the end;
c = 0 on the shipped arm). The strip is the planar FEM beam of
:func:`flexdyn.control.smart_beam.build_smart_plant` (Euler-Bernoulli, nodes at every patch and
layer edge) with that tip body, ``s4.damping_modes`` modes, modal structural damping
``s4.damping_zeta_s``; the sampled loops are stepped exactly at ``s4.damping_dt``
(:func:`flexdyn.control.smart_beam.simulate_loop`) from a static tip deflection
``s4.damping_tip_deflection``.

Patches (Crawley & de Luis 1987; Preumont, *Vibration Control of Active Structures*, 3rd ed.,
2011, ch. 4): PZT-5H plates ``s4.damping_patch_thickness`` thick and as wide as the strip; the
collocated pair over ``s4.damping_pair`` (actuator on +y, sensor on -y, from joint 2), the
non-collocated sensor over ``s4.damping_sensor`` on -y. Free layer (Oberst & Frankenfeld
1952): ``s4.damping_layer_*``, a Zener core fitted to E' (1 + i eta) at the bare strip's first
frequency. Variants:

* ``open_loop``: the strip with the collocated pair, no feedback (structural damping only);
* ``free_layer_full``: no patches, the free layer over the whole strip. Check: the loss factor
  of mode 1 (complex eigenvalue, moduli at that mode's frequency) against Oberst's full formula
  at the same moduli (``oberst_loss_factor``, ``oberst_rel``);
* ``free_layer_partial``: the collocated pair and the free layer over ``s4.damping_layer_span``
  (off the pair). Check: modal strain energy against the complex eigenvalue
  (``mse_loss_factor_mode1``, ``mse_rel``);
* ``dvf_collocated``: V = -g sgn(r) i on the collocated pair, g such that the first-order
  increment g |r_1| / (2 omega_1) is ``s4.damping_added_zeta``. Checks: every residue of one
  sign (``residues_one_sign``), the sensor's modal vector equal to the actuator's
  (``sensor_equals_actuator``: the feedback adds the damping g b b^T >= 0 at every gain),
  zeros interlacing the poles (``zeros_interlace``), stable for
  gains over nine decades about it on the continuous model (``stable_every_gain``), and at
  the gain whose formula gives 1e-3 on mode 1 on the undamped strip the eigenvalues against
  zeta_k = g r_k / (2 omega_k) on the first three modes (``small_gain_zeta_modeK``,
  ``small_gain_formula_modeK``, ``small_gain_max_rel``);
* ``dvf_noncollocated``: actuator of the pair, the sensor elsewhere; the critical gain from the
  eigenvalues (``critical_gain_v_per_a``) against 2 zeta_s omega_k / |r_k| of the wrong-sign
  modes (``critical_gain_predicted_v_per_a``, mode ``critical_mode``); the loop runs at
  ``s4.damping_noncollocated_fraction`` of the critical gain;
* ``voltage_pd``: V = -s (K_p V_s + K_v dV_s/dt) on the sensor voltage (K_p
  ``s4.damping_pd_kp``, K_v = g C_p with the DVF gain g: its derivative part is that DVF);
* ``hybrid``: the partial free layer and the collocated DVF (spans not overlapping).

Metrics: ``zeta_mode1``, ``zeta_mode2`` (continuous closed loop, matched to the real modes by
MAC), ``frequency_mode1_hz``, ``loss_factor_mode1`` (layer cases), ``piezo_voltage_peak_v``,
``tip_settle_time_s`` (tip into 2 % of its initial deflection), ``energy_balance_rel``,
``closed_loop_stable``, ``sampled_spectral_radius`` (the loop sampled at ``s4.damping_dt`` on
the states it steps: every state of a bare strip; with a layer the ``s4.damping_modes``
complex pairs and two relaxation poles of :func:`flexdyn.control.smart_beam.modal_form`),
``sampled_spectral_radius_all_states`` (the same loop on every state of the layer's Ritz
reduction), ``wall_time_s``, ``cpu_time_s``, ``realtime_factor``; ``hybrid`` also
``zeta_layer_mode1``, ``dvf_increment_mode1`` (g |r_1| / (2 omega_1) on the layered strip) and
``hybrid_additivity_rel``. Time series ``tip``, ``voltage``, energies and work.

Finding: at the hybrid's gain (the bare strip's design, 2.3e6 V/A) the layered strip's loop
sampled at 10 kHz is unstable on all 24 states of its Ritz reduction (spectral radius 1.67:
the Ritz pairs above 1 kHz carry large residues of the collocated pair) but stable on the
retained modes that the study steps.

* ``torsion_dvf``: the strip as a space-frame FEM beam (bending in x-y and torsion, the payload's
  twist inertia taken equal to its izz, as the ``spatial`` group does) with a twist pair over
  the collocated pair's span (:class:`~flexdyn.beam.piezo.TwistPair`: PZT-5H plates whose
  in-plane shear coefficient d36 = ``s4.damping_twist_d36_over_d31`` d31, an orthotropic
  piezo-fibre plate at 45 deg; self-sensing: the pair is actuator and sensor), DVF on its
  current. Checks: the bending residues vanish (``bending_residue_max_rel``), and at the gain
  whose formula gives 1e-3 on the first torsion mode the eigenvalues against
  zeta_k = g r_k / (2 omega_k) on the first two torsion modes (``small_gain_max_rel``). Its
  ``zeta_mode1``, ``zeta_mode2`` are the first two TORSION modes at the design gain
  (``s4.damping_added_zeta`` on torsion mode 1); the run (the pair's modal model stepped at
  ``s4.damping_dt`` from the first torsion mode, tip twist ``s4.damping_tip_twist``,
  :func:`flexdyn.control.vibration_feedback.simulate_sampled`) gives ``tip_settle_time_s``
  (tip twist) and ``piezo_voltage_peak_v``; that loop keeps no energy books
  (``energy_balance_rel`` None).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from flexdyn.errors import ScenarioError
from flexdyn.flexarm import read_skeleton
from flexdyn.scenario.loader import Scenario
from flexdyn.sim.result import SimulationResult

__all__ = ["VARIANTS", "case", "strip_of", "tip_body_of"]

VARIANTS: tuple[str, ...] = ("open_loop", "free_layer_full", "free_layer_partial",
                             "dvf_collocated", "dvf_noncollocated", "voltage_pd", "hybrid",
                             "torsion_dvf")
"""The variants of group ``damping`` (module docstring)."""

UNITS = {"tip": "m", "voltage": "V", "kinetic_energy": "J", "potential_energy": "J",
         "work_in": "J", "work_diss": "J"}
SMALL_GAIN_ZETA = 1e-3  # the DVF small-gain check: first-order damping of mode 1
GAIN_DECADES = (-3.0, 6.0)  # the collocated stability sweep, decades about the design gain


def strip_of(sk: Any) -> tuple[Any, float, float]:
    """(beam properties, depth [m], width [m]) of link 2 of skeleton ``sk``: a solid rectangle,
    depth sqrt(12 EI_z / EA) through the bending plane, width depth sqrt(EI_y / EI_z).

    Parameters
    ----------
    sk : Skeleton
        A two-link skeleton with beam data on link 2.
    """
    b = sk.links[1].beam
    depth = math.sqrt(12.0 * b.EIz / b.EA)
    return b, depth, depth * math.sqrt(b.EIy / b.EIz)


def tip_body_of(sk: Any) -> tuple[float, float, float]:
    """(m [kg], S [kg m], J [kg m^2] about the end) of link 2's tip body (its centre of mass at
    the link's end in the skeleton: S = 0, J = izz).

    Parameters
    ----------
    sk : Skeleton
        A two-link skeleton.
    """
    tip = sk.links[1].tip
    return (0.0, 0.0, 0.0) if tip is None else (float(tip.m), 0.0, float(tip.izz))


def _fail(scenario: Scenario, key: str, expected: str, got: Any) -> ScenarioError:
    file = str(scenario.path)
    return ScenarioError(f"{file}: s4.{key}: expected {expected}, got {got!r}", file=file,
                         key=f"s4.{key}", expected=expected, got=got)


class _Setup:
    """The patches, layers and plant options of the group, read from ``[s4]``."""

    def __init__(self, scenario: Scenario) -> None:
        from flexdyn.beam.layers import FreeLayer
        from flexdyn.beam.piezo import PZT_5H, Patch, collocated_pair
        from flexdyn.beam.viscoelastic import Zener
        from flexdyn.control.smart_beam import build_smart_plant

        cfg = scenario.data["s4"]
        self.cfg = cfg
        sk = read_skeleton(cfg["urdf"])
        self.props, self.depth, self.width = strip_of(sk)
        L = self.props.length
        for key in ("damping_pair", "damping_sensor", "damping_layer_span"):
            x1, x2 = cfg[key]
            if not 0.0 <= x1 < x2 <= L:
                raise _fail(scenario, key, f"a span 0 <= x1 < x2 <= {L} m on link 2", [x1, x2])
        pair, sensor, span = cfg["damping_pair"], cfg["damping_sensor"], cfg["damping_layer_span"]
        if not (span[0] >= pair[1] or span[1] <= pair[0]):
            raise _fail(scenario, "damping_layer_span", f"a span clear of the pair {pair} "
                        "(a layer and a patch cannot share a face)", span)
        tp = cfg["damping_patch_thickness"]
        lim = cfg["damping_voltage_limit"]
        self.pair = collocated_pair(PZT_5H, pair[0], pair[1], tp, self.width, voltage_limit=lim)
        self.far = Patch(PZT_5H, sensor[0], sensor[1], tp, self.width, face="-y", poling=-1,
                         name="sensor")
        self.tip = tip_body_of(sk)
        self.kw = {"n_modes": cfg["damping_modes"], "elements": cfg["damping_elements"],
                   "tip_body": self.tip, "zeta_s": cfg["damping_zeta_s"]}
        self.build = build_smart_plant
        bare = build_smart_plant(self.props, self.depth, [], [], [], **self.kw)
        self.f_bare_hz = float(bare.omega[0]) / (2.0 * math.pi)
        core = Zener.fit(cfg["damping_layer_modulus"], cfg["damping_layer_loss"],
                         2.0 * math.pi * self.f_bare_hz)
        self.core = core

        def layer(x1: float, x2: float) -> Any:
            return FreeLayer(x1, x2, cfg["damping_layer_thickness"], self.width, core,
                             cfg["damping_layer_density"])

        self.layer = layer

    def plant(self, variant: str) -> Any:
        """The plant of a variant (module docstring)."""
        L = self.props.length
        act, sen = self.pair
        if variant == "free_layer_full":
            return self.build(self.props, self.depth, [], [], [],
                              layers=[self.layer(0.0, L)], loss_modes=2, **self.kw)
        if variant == "dvf_noncollocated":
            return self.build(self.props, self.depth, [act, self.far], [0], [1], **self.kw)
        layers = ([self.layer(*self.cfg["damping_layer_span"])]
                  if variant in ("free_layer_partial", "hybrid") else [])
        return self.build(self.props, self.depth, [act, sen], [0], [1], layers=layers,
                          loss_modes=2, **self.kw)


def _per_mode(name: str, values: Any) -> dict[str, float]:
    """{name_mode1: values[0], ...}: metrics are scalars."""
    return {f"{name}_mode{k + 1}": float(v) for k, v in enumerate(values)}


def _interlace(model: Any) -> bool:
    """Zeros of the undamped charge/voltage transfer function interlace with its poles
    (non-strict; a mode with |r_k| < 1e-6 max |r| is a cancellation and is dropped with the
    zero on it)."""
    from flexdyn.beam.electromechanical import PiezoBeamModel

    m0 = PiezoBeamModel(model.basis, model.patched, actuators=model.actuators,
                        sensors=model.sensors, damping=0.0)
    r = m0.residues()
    big = np.abs(r) >= 1e-6 * np.abs(r).max()
    z = m0.zeros()
    zs = list(np.sort(np.abs(z.imag[z.imag > 0])))
    for wk in m0.omega[~big]:
        if zs:
            zs.pop(int(np.argmin(np.abs(np.asarray(zs) - wk))))
    wp, za = m0.omega[big], np.asarray(zs)
    return bool(len(za) == len(wp) - 1 and np.all(wp[:-1] <= za) and np.all(za <= wp[1:]))


def _collocated_checks(setup: _Setup, plant: Any, g: float) -> dict[str, Any]:
    """Residue sign, interlacing, stability over nine decades of gain, and the small-gain
    formula on the undamped strip (module docstring)."""
    from flexdyn.control.vibration_feedback import DirectVelocityFeedback

    model = plant.patched_model
    r = model.residues()
    big = np.abs(r) >= 1e-6 * np.abs(r).max()
    s = plant.residue_sign()
    growth = max(float(np.max(np.linalg.eigvals(
        plant.closed_loop(DirectVelocityFeedback(gg, s, m=1))).real))
        for gg in g * np.logspace(*GAIN_DECADES, 25))
    act, sen = setup.pair
    undamped = setup.build(setup.props, setup.depth, [act, sen], [0], [1],
                           **{**setup.kw, "zeta_s": 0.0})
    g1 = undamped.dvf_gain(SMALL_GAIN_ZETA)
    _, zeta, _ = undamped.modal_damping(
        undamped.closed_loop(DirectVelocityFeedback(g1, s, m=1)), 3)
    rr = np.abs(undamped.residues()[:3])
    formula = g1 * rr / (2.0 * undamped.omega[:3])
    # c = b^T (the sensor reads what the actuator drives): V = -g i adds the damping
    # g b b^T, positive semi-definite for every g >= 0, so the energy never grows
    reciprocal = bool(np.array_equal(model.Cm[0], model.Bm[:, 0]))
    return {"residues_one_sign": bool(np.all(np.sign(r[big]) == s)), "residue_sign": s,
            "sensor_equals_actuator": reciprocal,
            "zeros_interlace": _interlace(model), "stable_every_gain": growth < 0.0,
            "max_real_part_over_gains_1_s": growth, "small_gain_v_per_a": g1,
            **_per_mode("small_gain_zeta", zeta), **_per_mode("small_gain_formula", formula),
            "small_gain_max_rel": float(np.max(np.abs(zeta / formula - 1.0)))}


def _critical(plant: Any) -> dict[str, Any]:
    """Critical gain of the non-collocated DVF (signed for mode 1) from the eigenvalues of the
    continuous loop, against 2 zeta_s omega_k / |r_k| of the wrong-sign modes."""
    from flexdyn.control.vibration_feedback import DirectVelocityFeedback, critical_gain

    model = plant.patched_model
    r = model.residues()
    s = float(np.sign(r[0]))
    wrong = np.flatnonzero(np.sign(r) != s)
    out: dict[str, Any] = {"residue_signs": " ".join("+" if x > 0 else "-" for x in r)}
    if wrong.size == 0 or model.zeta is None or not np.all(model.zeta[wrong] > 0):
        out.update({"critical_gain_v_per_a": None, "critical_gain_predicted_v_per_a": None,
                    "critical_mode": None})
        return out
    pred = 2.0 * model.zeta[wrong] * model.omega[wrong] / np.abs(r[wrong])
    k = int(wrong[int(np.argmin(pred))])
    g_pred = float(pred.min())
    g_crit = critical_gain(model, lambda g: DirectVelocityFeedback(g, s), g_pred / 100.0,
                           g_pred * 100.0)
    out.update({"critical_gain_v_per_a": g_crit, "critical_gain_predicted_v_per_a": g_pred,
                "critical_mode": k + 1, "critical_gain_rel": abs(g_crit / g_pred - 1.0),
                "dvf_sign": s})
    return out


def _torsion_case(setup: _Setup) -> SimulationResult:
    """The ``torsion_dvf`` case (module docstring)."""
    from flexdyn.beam.electromechanical import PiezoBeamModel
    from flexdyn.beam.fem_basis import FEMBasis
    from flexdyn.beam.piezo import PZT_5H, PatchedBeam, TwistPair
    from flexdyn.control.vibration_feedback import DirectVelocityFeedback, simulate_sampled
    from flexdyn.sim.metrics import settle_time

    wall0, cpu0 = time.perf_counter(), time.process_time()
    cfg = setup.cfg
    x1, x2 = cfg["damping_pair"]
    tw = TwistPair(PZT_5H, x1, x2, cfg["damping_patch_thickness"], setup.width,
                   d36=cfg["damping_twist_d36_over_d31"] * PZT_5H.d31,
                   voltage_limit=cfg["damping_voltage_limit"])
    pb = PatchedBeam(setup.props, [tw], depth_y=setup.depth, depth_z=setup.width)
    beam = pb.fem_beam(cfg["damping_elements"], kind="frame")
    m, _, J = setup.tip
    beam.add_point_mass(len(beam.nodes) - 1, m, J, J)
    basis = FEMBasis(beam, 2 * cfg["damping_modes"], planes=("v",), include_torsion=True)
    kw = {"actuators": (0,), "sensors": (0,), "tip_component": "phi"}
    model = PiezoBeamModel(basis, pb, damping=cfg["damping_zeta_s"], **kw)
    undamped = PiezoBeamModel(basis, pb, damping=0.0, **kw)
    tors = np.flatnonzero(np.asarray(basis.family) == "phi")[:2]
    r = undamped.residues()
    s = float(np.sign(r[tors[0]]))
    bend = np.setdiff1d(np.arange(len(r)), tors)
    g1 = 2.0 * SMALL_GAIN_ZETA * float(undamped.omega[tors[0]]) / abs(float(r[tors[0]]))
    z1, _ = DirectVelocityFeedback(g1, s).modal_damping(undamped)
    formula = g1 * np.abs(r[tors]) / (2.0 * undamped.omega[tors])
    g = 2.0 * cfg["damping_added_zeta"] * float(model.omega[tors[0]]) / abs(float(r[tors[0]]))
    law = DirectVelocityFeedback(g, s, voltage_limit=cfg["damping_voltage_limit"])
    zeta, _ = law.modal_damping(model)
    growth = float(np.max(np.linalg.eigvals(law.closed_loop(model)).real))
    x0 = np.zeros(2 * model.n)
    x0[tors[0]] = 1.0
    x0 *= cfg["damping_tip_twist"] / abs(float(model.tip_row @ x0[:model.n]))
    run0 = time.perf_counter()
    run = simulate_sampled(model, law, x0, cfg["damping_dt"], cfg["damping_torsion_duration"])
    run_wall = time.perf_counter() - run0
    every = max(1, int(round(cfg["damping_output_dt"] / cfg["damping_dt"])))
    t, tip = run.t[::every], run.tip[::every]
    res = SimulationResult(t=t, channels={"tip_twist": tip}, units={"tip_twist": "rad"})
    res.metrics.update({
        "zeta_mode1": float(zeta[tors[0]]), "zeta_mode2": float(zeta[tors[1]]),
        "torsion_f1_hz": float(model.omega[tors[0]]) / (2.0 * math.pi),
        "torsion_f2_hz": float(model.omega[tors[1]]) / (2.0 * math.pi),
        "frequency_mode1_hz": float(model.omega[tors[0]]) / (2.0 * math.pi),
        "gain": g, "residue_sign": s,
        "bending_residue_max_rel": float(np.max(np.abs(r[bend])) / np.max(np.abs(r))),
        "small_gain_v_per_a": g1, **_per_mode("small_gain_zeta", z1[tors]),
        **_per_mode("small_gain_formula", formula),
        "small_gain_max_rel": float(np.max(np.abs(z1[tors] / formula - 1.0))),
        "twist_gain_n_m_per_v": float(pb.gains[0]),
        "piezo_voltage_peak_v": float(np.max(np.abs(run.u))) if run.u.size else 0.0,
        "tip_settle_time_s": settle_time(t, tip), "energy_balance_rel": None,
        "closed_loop_stable": growth < 0.0, "max_real_part_1_s": growth,
        "wall_time_s": time.perf_counter() - wall0, "cpu_time_s": time.process_time() - cpu0,
        "simulated_time_s": float(run.t[-1]),
        "realtime_factor": float(run.t[-1]) / run_wall if run_wall > 0 else None})
    return res


def case(scenario: Scenario, variant: str) -> SimulationResult:
    """One case ``damping/<variant>`` (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The ``s4-study`` scenario (its ``[s4]`` ``damping_*`` keys).
    variant : str
        One of :data:`VARIANTS`.

    Returns
    -------
    SimulationResult
        Time series and metrics of the case.
    """
    from flexdyn.beam.layers import oberst_free_layer
    from flexdyn.control.smart_beam import modal_form, sampled_loop_matrix, simulate_loop
    from flexdyn.control.vibration_feedback import (
        DirectVelocityFeedback,
        VoltagePD,
        spectral_radius,
    )
    from flexdyn.sim.integrators import single_threaded_blas
    from flexdyn.sim.metrics import settle_time

    wall0, cpu0 = time.perf_counter(), time.process_time()
    with single_threaded_blas():
        setup = _Setup(scenario)
        if variant == "torsion_dvf":
            return _torsion_case(setup)
        cfg = setup.cfg
        plant = setup.plant(variant)
        m: dict[str, Any] = {}
        law = None
        if variant in ("dvf_collocated", "voltage_pd", "hybrid"):
            # designed on the strip without layers (the hybrid runs the same gain)
            design = plant if variant != "hybrid" else setup.plant("open_loop")
            g = design.dvf_gain(cfg["damping_added_zeta"])
            s = design.residue_sign()
            lim = cfg["damping_voltage_limit"]
            if variant == "voltage_pd":
                cp = float(design.capacitance[0])
                law = VoltagePD(cfg["damping_pd_kp"], g * cp, cp, s, m=1, voltage_limit=lim)
                m.update({"kp": cfg["damping_pd_kp"], "kv_s": g * cp})
            else:
                law = DirectVelocityFeedback(g, s, m=1, voltage_limit=lim)
            m["gain"] = g
            if variant == "dvf_collocated":
                m.update(_collocated_checks(setup, plant, g))
        elif variant == "dvf_noncollocated":
            m.update(_critical(plant))
            if m["critical_gain_v_per_a"] is not None:
                g = cfg["damping_noncollocated_fraction"] * m["critical_gain_v_per_a"]
                law = DirectVelocityFeedback(g, m["dvf_sign"], m=1,
                                             voltage_limit=cfg["damping_voltage_limit"])
                m["gain"] = g
        A_cl = plant.closed_loop(law)
        _, zeta, _ = plant.modal_damping(A_cl, 2)
        growth = float(np.max(np.linalg.eigvals(A_cl).real))
        dt = cfg["damping_dt"]
        modal = modal_form(plant)
        rho = spectral_radius(sampled_loop_matrix(plant, law, dt, modal=modal))
        rho_full = spectral_radius(sampled_loop_matrix(plant, law, dt))
        if variant == "hybrid":  # the DVF increment on the layered strip (first order)
            _, z_layer, _ = plant.modal_damping(plant.closed_loop(None), 1)
            inc = m["gain"] * abs(float(plant.residues()[0])) / (2.0 * float(plant.omega[0]))
            m.update({"zeta_layer_mode1": float(z_layer[0]), "dvf_increment_mode1": inc})
        x0 = plant.static_state(cfg["damping_tip_deflection"])
        every = max(1, int(round(cfg["damping_output_dt"] / dt)))
        run0 = time.perf_counter()
        run = simulate_loop(plant, law, x0, dt, cfg["damping_duration"], every, modal=modal)
        run_wall = time.perf_counter() - run0
    if plant.loss is not None:
        lf = plant.loss
        m["loss_factor_mode1"] = float(lf.loss_factors[0])
        m["mse_loss_factor_mode1"] = float(lf.mse_loss_factors[0])
        m["mse_rel"] = float(abs(lf.mse_loss_factors[0] / lf.loss_factors[0] - 1.0))
        m["layer_frequency_mode1_hz"] = float(lf.frequencies_hz[0])
        if variant == "free_layer_full":
            mu = complex(setup.core.modulus(2.0 * math.pi * float(lf.frequencies_hz[0])))
            E_base = 12.0 * setup.props.EIz / (setup.width * setup.depth ** 3)
            _, eta = oberst_free_layer(E_base, setup.depth, mu.real,
                                       cfg["damping_layer_thickness"], mu.imag / mu.real)
            m["oberst_loss_factor"] = eta
            m["oberst_rel"] = float(abs(lf.loss_factors[0] / eta - 1.0))
    m.update({f"zeta_mode{k + 1}": float(zeta[k]) for k in range(len(zeta))})
    m["frequency_mode1_hz"] = float(plant.omega[0]) / (2.0 * math.pi)
    m["bare_frequency_mode1_hz"] = setup.f_bare_hz
    m["piezo_voltage_peak_v"] = run.voltage_peak
    m["tip_settle_time_s"] = settle_time(run.t, run.tip)
    m["energy_balance_rel"] = run.energy_balance_rel
    m["closed_loop_stable"] = growth < 0.0
    m["max_real_part_1_s"] = growth
    m["sampled_spectral_radius"] = rho
    m["sampled_spectral_radius_all_states"] = rho_full
    if variant == "hybrid":
        m["hybrid_additivity_rel"] = float(abs((m["zeta_mode1"] - m["zeta_layer_mode1"])
                                               / m["dvf_increment_mode1"] - 1.0))
    m["tip_mass_kg"], m["tip_static_moment_kg_m"], m["tip_inertia_kg_m2"] = setup.tip
    m["wall_time_s"] = time.perf_counter() - wall0
    m["cpu_time_s"] = time.process_time() - cpu0
    m["simulated_time_s"] = float(run.t[-1])
    m["realtime_factor"] = float(run.t[-1]) / run_wall if run_wall > 0 else None
    ch = {"tip": run.tip, "voltage": run.voltage, "kinetic_energy": run.kinetic,
          "potential_energy": run.potential, "work_in": run.work_in,
          "work_diss": run.work_diss}
    res = SimulationResult(t=run.t, channels=ch, units=dict(UNITS))
    res.metrics.update(m)
    return res
