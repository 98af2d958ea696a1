"""Viscoelastic layers on FEM beams (flexdyn.beam.layers).

Independent references: Oberst's full formula (free layer, full coverage) and the exact
composite section with the complex modulus; Ross-Kerwin-Ungar (constrained layer, simply
supported with axially free ends, whose modes are exact sines); modal strain energy against the
complex eigenvalue on one mesh; the time-domain Zener model's free decay against the
frequency-domain loss factor; its energy books against its stored energy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.fem import FEMBeam
from flexdyn.beam.fem_basis import FEMBasis
from flexdyn.beam.layers import (
    ConstrainedLayer,
    FreeLayer,
    LayeredBeam,
    oberst_free_layer,
    rku_simply_supported,
)
from flexdyn.beam.section import BeamProperties, Material, Section
from flexdyn.beam.viscoelastic import ComplexModulus, KelvinVoigt, Zener
from flexdyn.errors import (
    LayerPlacementError,
    NonCausalModelError,
    NonPhysicalError,
    UnsupportedBasisError,
)
from flexdyn.sim.integrators import IntegratorSettings, integrate
from tolerances import (
    FREE_LAYER_COMPLEX_REL,
    KERNEL_EQUIV_REL,
    LAYER_ENERGY_EXACT,
    LAYER_ENERGY_REL,
    LAYER_LOGDEC_REL,
    LAYER_MSE_REL,
    LAYER_REDUCED_REL,
    LAYER_SOLVER_REL,
    LAYER_STATIC_EXACT,
    OBERST_FREQ_RATIO_REL,
    OBERST_LOSS_REL,
    RKU_FREQ_REL,
    RKU_LOSS_REL,
)

L, B, H1 = 0.5, 0.02, 0.003  # aluminium strip 500 x 20 x 3 mm
AL = Material(E=70e9, rho=2700.0)
CORE_G, CORE_RHO, CORE_H = 1.0e6, 1100.0, 2.5e-4  # soft polymer core, 0.25 mm
CONS_H = 5e-4  # aluminium constraining layer, 0.5 mm


def _props() -> BeamProperties:
    p = BeamProperties.from_material(L, AL, Section.rect(B, H1))
    return BeamProperties.planar(L, p.EIz, p.rhoA, EA=p.EA)


def _constrained(x2: float, core) -> ConstrainedLayer:  # noqa: ANN001 - a material model
    return ConstrainedLayer(0.0, x2, B, CORE_H, core, CORE_RHO, CONS_H, AL)


def _logdec_loss_factor(t: np.ndarray, y: np.ndarray, t_skip: float) -> float:
    """Loss factor Im(-s^2) / Re(-s^2) = 2 sigma w_d / (w_d^2 - sigma^2) of the decay
    e^{-sigma t} cos(w_d t) read from the peaks of y after t_skip (parabolic peak refinement,
    a straight-line fit of log peak against time)."""
    i = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    a, b, c = y[i - 1], y[i], y[i + 1]
    d = 0.5 * (a - c) / (a - 2 * b + c)
    tp = t[i] + d * (t[1] - t[0])
    yp = b - 0.25 * (a - c) * d
    sel = tp > t_skip
    slope = np.polyfit(tp[sel], np.log(yp[sel]), 1)[0]
    sigma = -slope
    wd = 2 * math.pi * (sel.sum() - 1) / (tp[sel][-1] - tp[sel][0])
    return 2 * sigma * wd / (wd**2 - sigma**2)


# --- free layer --------------------------------------------------------------------------------
@pytest.mark.parametrize("eta2", [0.1, 0.5])
def test_free_layer_full_coverage_matches_oberst(eta2: float) -> None:
    props = _props()
    E2, h2, rho2 = 2.0e9, 4e-3, 1200.0
    beam = FEMBeam(props, 20, bc="clamped-free")
    res = LayeredBeam(beam, [FreeLayer(0.0, L, h2, B, ComplexModulus(E2, eta2), rho2)]
                      ).loss_factors(3)
    ratio, eta = oberst_free_layer(AL.E, H1, E2, h2, eta2)
    assert np.all(np.abs(res.loss_factors / eta - 1.0) < OBERST_LOSS_REL)
    bare = FEMBeam(props, 20, bc="clamped-free").eigen(3, dofs=("v", "theta_z"))[0]
    mass_ratio = 1.0 + rho2 * B * h2 / props.rhoA
    assert np.all(np.abs(res.frequencies_hz / bare / math.sqrt(ratio / mass_ratio) - 1.0)
                  < OBERST_FREQ_RATIO_REL)
    # the exact composite section with the complex modulus (what Oberst linearises in eta2)
    e, h = E2 * (1 + 1j * eta2) / AL.E, h2 / H1
    R = (1 + 4 * e * h + 6 * e * h**2 + 4 * e * h**3 + e**2 * h**4) / (1 + e * h)
    assert np.all(np.abs(res.loss_factors / (R.imag / R.real) - 1.0) < FREE_LAYER_COMPLEX_REL)
    assert np.all(np.abs(res.frequencies_hz / bare / math.sqrt(R.real / mass_ratio) - 1.0)
                  < FREE_LAYER_COMPLEX_REL)


def test_free_layer_static_tip_load_has_the_composite_stiffness() -> None:
    # elastic layer (loss factor 0): tip deflection P L^3 / (3 EI_c), EI_c with the neutral
    # axis shifted (Oberst's stiffness); Hermite v and the bubble in u are exact for it
    props = _props()
    beam = FEMBeam(props, 10, bc="clamped-free")
    lb = LayeredBeam(beam, [FreeLayer(0.0, L, 4e-3, B, ComplexModulus(2e9, 0.0), 1200.0)])
    f = np.zeros(beam.ndof)
    f[beam.dof_index(-1, "v")] = 1.0
    q = np.linalg.solve(lb.stiffness(0.0).real, lb.beam_vector(f))
    ratio, _ = oberst_free_layer(AL.E, H1, 2e9, 4e-3, 0.0)
    assert abs(lb.dof_row(-1, "v") @ q / (L**3 / (3 * props.EIz * ratio)) - 1.0) < (
        LAYER_STATIC_EXACT)


def test_free_layer_faces_are_mirror_images() -> None:
    beam = FEMBeam(_props(), 10, bc="clamped-free")
    layer = {f: FreeLayer(0.1, 0.3, 2e-3, B, ComplexModulus(2e9, 0.4), 1200.0, face=f)
             for f in ("top", "bottom")}
    top = LayeredBeam(beam, [layer["top"]]).loss_factors(2)
    bottom = LayeredBeam(beam, [layer["bottom"]]).loss_factors(2)
    assert np.allclose(top.loss_factors, bottom.loss_factors, rtol=1e-9, atol=0.0)
    assert np.allclose(top.frequencies_hz, bottom.frequencies_hz, rtol=1e-12, atol=0.0)


# --- constrained layer -------------------------------------------------------------------------
def test_constrained_layer_simply_supported_matches_ross_kerwin_ungar() -> None:
    # simply supported, axial ends free (the sandwich's modes are then sin(k pi x / L));
    # the core's modulus is frequency dependent (Zener, loss peak 1.0 at 100 Hz), iterated
    core = Zener.fit(CORE_G, 1.0, 2 * math.pi * 100.0)
    beam = FEMBeam(_props(), 20)
    beam.fix(0, "v")
    beam.fix(-1, "v")
    layer = _constrained(L, core)
    res = LayeredBeam(beam, [layer]).loss_factors(3)
    f_rku, eta_rku = rku_simply_supported(L, B, H1, AL, layer, 3)
    assert np.all(np.abs(res.loss_factors / eta_rku - 1.0) < RKU_LOSS_REL)
    assert np.all(np.abs(res.frequencies_hz / f_rku - 1.0) < RKU_FREQ_REL)
    # shear parameter spans the damping peak: the three loss factors differ
    assert eta_rku.max() / eta_rku.min() > 1.5


@pytest.mark.parametrize("eta_core", [0.1, 0.2, 0.3])
def test_partial_coverage_modal_strain_energy_vs_complex_eigenvalue(eta_core: float) -> None:
    beam = FEMBeam(_props(), 16, bc="clamped-free")
    res = LayeredBeam(beam, [_constrained(L / 2, ComplexModulus(CORE_G, eta_core))]
                      ).loss_factors(3)
    assert np.all(np.abs(res.mse_loss_factors / res.loss_factors - 1.0) < LAYER_MSE_REL)
    assert np.all(res.loss_factors > 0.0)


def test_reduced_model_reproduces_the_full_loss_factors() -> None:
    core = Zener.fit(CORE_G, 0.6, 2 * math.pi * 11.0)
    props = _props()
    layers = [_constrained(L / 2, core)]
    full_beam = LayeredBeam(FEMBeam(props, 16, bc="clamped-free"), layers)
    full = full_beam.loss_factors(3)
    red = full_beam.reduce(3).loss_factors(3)
    assert np.all(np.abs(red.loss_factors / full.loss_factors - 1.0) < LAYER_REDUCED_REL)
    assert np.all(np.abs(red.frequencies_hz / full.frequencies_hz - 1.0) < LAYER_REDUCED_REL)
    # a FEM basis stands for its beam
    basis = FEMBasis(FEMBeam(props, 16, bc="clamped-free"), 3)
    again = LayeredBeam(basis, layers).loss_factors(1)
    assert again.loss_factors[0] == pytest.approx(full.loss_factors[0], rel=1e-9)


# --- time domain -------------------------------------------------------------------------------
def _zener_cantilever(eta_core: float = 0.3):  # noqa: ANN202 - (layered, reduced, loss factors)
    core = Zener.fit(CORE_G, eta_core, 2 * math.pi * 11.0)
    lb = LayeredBeam(FEMBeam(_props(), 16, bc="clamped-free"), [_constrained(L / 2, core)])
    return lb, lb.reduce(3), lb.loss_factors(1)


def test_zener_layer_log_decrement_gives_the_modal_loss_factor() -> None:
    lb, red, ref = _zener_cantilever()
    sysm = red.time_domain(output_rows={"tip": red.row(lb.dof_row(-1, "v"))})
    T1 = 1.0 / ref.frequencies_hz[0]
    x0 = sysm.initial_state(q0=1e-3 * np.eye(red.n)[0])  # the first mode, relaxed core
    res = sysm.simulate(x0, T1 / 100, 30 * T1)
    eta_td = _logdec_loss_factor(res.t, res["tip"], 4 * T1)
    assert abs(eta_td / ref.loss_factors[0] - 1.0) < LAYER_LOGDEC_REL
    assert res.metrics["energy_balance_rel"] < LAYER_ENERGY_EXACT


def test_zener_layer_in_full_fem_coordinates() -> None:
    # the time domain on the FEM's own coordinates (coarse mesh): same checks, no reduction
    core = Zener.fit(CORE_G, 0.3, 2 * math.pi * 11.0)
    lb = LayeredBeam(FEMBeam(_props(), 4, bc="clamped-free"), [_constrained(L / 2, core)])
    ref = lb.loss_factors(1)
    sysm = lb.time_domain(output_rows={"tip": lb.dof_row(-1, "v")})
    T1 = 1.0 / ref.frequencies_hz[0]
    res = sysm.simulate(sysm.initial_state(q0=1e-3 * ref.real_modes[:, 0]), T1 / 100, 30 * T1)
    eta_td = _logdec_loss_factor(res.t, res["tip"], 4 * T1)
    assert abs(eta_td / ref.loss_factors[0] - 1.0) < LAYER_LOGDEC_REL
    assert res.metrics["energy_balance_rel"] < LAYER_ENERGY_EXACT


def test_zener_layer_energy_balance_closes_under_a_force() -> None:
    lb, red, ref = _zener_cantilever()
    T1 = 1.0 / ref.frequencies_hz[0]
    shape = red.M @ np.eye(red.n)[0]

    def pulse(t: float, x: np.ndarray) -> np.ndarray:
        return (math.sin(math.pi * t / T1) if t < T1 else 0.0) * shape

    # structural damping on top (e.g. a velocity feedback law): booked in W_diss as well
    C = 1e-3 * np.eye(red.n)
    sysm = red.time_domain(force=pulse, damping=C)
    res = sysm.simulate(sysm.initial_state(), T1 / 200, 6 * T1)
    assert res.metrics["energy_balance_rel"] < LAYER_ENERGY_EXACT
    assert res["work_in"][-1] > 0 and np.all(np.diff(res["work_diss"]) >= 0.0)
    # the same system under the project's RK4 (stable step for the core's fast Ritz modes)
    traj = integrate(sysm, sysm.initial_state(),
                     IntegratorSettings(method="rk4", dt=T1 / 2000, duration=2 * T1,
                                        output_dt=T1 / 200))
    _, _, ch = traj.arrays()
    E = ch["kinetic_energy"] + ch["potential_energy"]
    err = np.abs(E - E[0] - ch["work_in"] + ch["work_diss"]).max() / ch["work_in"].max()
    assert err < LAYER_ENERGY_REL
    # free decay (no force to sample): RK4 and the exact stepper book the same dissipation
    free = red.time_domain(damping=C)
    x0 = free.initial_state(v0=1e-2 * np.eye(red.n)[0])
    exact = free.simulate(x0, T1 / 200, T1)
    _, _, ch = integrate(free, x0, IntegratorSettings(method="rk4", dt=T1 / 2000, duration=T1,
                                                      output_dt=T1 / 200)).arrays()
    assert np.abs(ch["work_diss"] - exact["work_diss"]).max() < (
        LAYER_ENERGY_REL * exact["kinetic_energy"][0])


def test_kelvin_voigt_core_closes_the_energy_balance() -> None:
    core = KelvinVoigt(CORE_G, 0.3 / (2 * math.pi * 11.0))
    lb = LayeredBeam(FEMBeam(_props(), 8, bc="clamped-free"), [_constrained(L / 2, core)])
    red = lb.reduce(2)
    sysm = red.time_domain()
    res = sysm.simulate(sysm.initial_state(q0=1e-3 * np.eye(red.n)[0]), 1e-3, 0.5)
    assert res.metrics["energy_balance_rel"] < LAYER_ENERGY_EXACT
    assert res["work_diss"][-1] > 0.5 * res["potential_energy"][0]


def test_compiled_stepper_matches_numpy_reference() -> None:
    lb, red, ref = _zener_cantilever()
    sysm = red.time_domain()
    x0 = sysm.initial_state(q0=1e-3 * np.eye(red.n)[0], v0=np.full(red.n, 1e-3))
    T1 = 1.0 / ref.frequencies_hz[0]
    a = sysm.simulate(x0, T1 / 50, 3 * T1, backend="numba")
    b = sysm.simulate(x0, T1 / 50, 3 * T1, backend="numpy")
    for key in ("q", "kinetic_energy", "potential_energy", "work_diss"):
        assert np.abs(a[key] - b[key]).max() <= KERNEL_EQUIV_REL * np.abs(b[key]).max()


def test_complex_modulus_core_has_no_time_domain_model() -> None:
    lb = LayeredBeam(FEMBeam(_props(), 8, bc="clamped-free"),
                     [_constrained(L / 2, ComplexModulus(CORE_G, 0.3))])
    with pytest.raises(NonCausalModelError):
        lb.time_domain()
    with pytest.raises(NonCausalModelError):
        lb.reduce(2).time_domain()


# --- bad values and unsupported bases ----------------------------------------------------------
@pytest.mark.parametrize("make, error", [
    (lambda: FreeLayer(0.0, 0.2, -1e-3, B, ComplexModulus(1e9, 0.1), 1200.0), NonPhysicalError),
    (lambda: _constrained(0.2, ComplexModulus(CORE_G, -0.1)), NonPhysicalError),
    (lambda: _constrained(0.2, ComplexModulus(0.0, 0.1)), NonPhysicalError),
    (lambda: ConstrainedLayer(0.0, 0.2, B, CORE_H, Zener.fit(CORE_G, 0.3, 60.0), CORE_RHO,
                              0.0, AL), NonPhysicalError),
    (lambda: FreeLayer(0.3, 0.2, 1e-3, B, ComplexModulus(1e9, 0.1), 1200.0),
     LayerPlacementError),
    (lambda: FreeLayer(0.0, 0.2, 1e-3, B, ComplexModulus(1e9, 0.1), 1200.0, face="left"),
     NonPhysicalError),
])
def test_bad_layer_values_raise_named_errors(make, error) -> None:  # noqa: ANN001
    with pytest.raises(error):
        make()


@pytest.mark.parametrize("x1, x2", [(0.0, 0.6), (-0.05, 0.2), (0.0, 0.21)])
def test_layer_outside_the_beam_or_off_the_nodes(x1: float, x2: float) -> None:
    beam = FEMBeam(_props(), 10, bc="clamped-free")
    with pytest.raises(LayerPlacementError) as err:
        LayeredBeam(beam, [FreeLayer(x1, x2, 1e-3, B, ComplexModulus(1e9, 0.1), 1200.0)])
    assert isinstance(err.value, ValueError)


def test_overlapping_layers_on_one_face() -> None:
    beam = FEMBeam(_props(), 10, bc="clamped-free")
    a = FreeLayer(0.0, 0.2, 1e-3, B, ComplexModulus(1e9, 0.1), 1200.0)
    b = _constrained(0.3, ComplexModulus(CORE_G, 0.3))
    with pytest.raises(LayerPlacementError):
        LayeredBeam(beam, [a, b])
    mirrored = FreeLayer(0.0, 0.2, 1e-3, B, ComplexModulus(1e9, 0.1), 1200.0, face="bottom")
    assert LayeredBeam(beam, [mirrored, b]).n > beam.free.size


def test_frame_beam_layers_equal_their_planar_counterparts() -> None:
    # frame beam 20 x 3 mm: plane 'v' bends through H = 3 mm, plane 'w' through B = 20 mm;
    # the layers in each plane must give the planar beam of that plane's EI and thickness
    p = BeamProperties.from_material(L, AL, Section.rect(B, H1))
    frame = BeamProperties(L, p.EIz, p.rhoA, EIy=p.EIy, EA=p.EA)
    free = ComplexModulus(2e9, 0.5)
    for plane, EI, h, w in (("v", p.EIz, H1, B), ("w", p.EIy, B, H1)):
        fbeam = FEMBeam(frame, 10, kind="frame", bc="clamped-free")
        lb = LayeredBeam(fbeam, [
            FreeLayer(0.0, 0.3, 2e-3, w, free, 1200.0, face="bottom", plane=plane),
            ConstrainedLayer(0.3, L, w, CORE_H, ComplexModulus(CORE_G, 0.3), CORE_RHO, CONS_H,
                             AL, plane=plane)])
        got = lb.loss_factors(6)
        # keep the modes bending in this plane (the other plane's modes interleave)
        dofs = fbeam.dofs_named(("v", "theta_z") if plane == "v" else ("w", "theta_y"))
        share = [np.sum(lb.to_full(got.real_modes[:, k])[dofs] ** 2)
                 / np.sum(lb.to_full(got.real_modes[:, k])[: fbeam.ndof] ** 2) for k in range(6)]
        keep = np.flatnonzero(np.asarray(share) > 0.5)[:2]
        planar = BeamProperties.planar(L, EI, p.rhoA, EA=p.EA)
        ref = LayeredBeam(FEMBeam(planar, 10, bc="clamped-free"), [
            FreeLayer(0.0, 0.3, 2e-3, w, free, 1200.0, face="bottom"),
            ConstrainedLayer(0.3, L, w, CORE_H, ComplexModulus(CORE_G, 0.3), CORE_RHO, CONS_H,
                             AL)], base_thickness=h).loss_factors(2)
        assert len(keep) == 2
        assert np.allclose(got.loss_factors[keep], ref.loss_factors, rtol=LAYER_SOLVER_REL,
                           atol=0.0)
        assert np.allclose(got.frequencies_hz[keep], ref.frequencies_hz, rtol=LAYER_SOLVER_REL,
                           atol=0.0)


def test_layers_need_a_fem_beam() -> None:
    props = _props()
    layer = _constrained(L / 2, ComplexModulus(CORE_G, 0.3))
    with pytest.raises(UnsupportedBasisError) as err:
        LayeredBeam(AnalyticBasis(props, "clamped-free", 3), [layer])
    assert isinstance(err.value, TypeError)
    with pytest.raises(UnsupportedBasisError):  # x-z bending needs a frame beam
        LayeredBeam(FEMBeam(props, 8, bc="clamped-free"),
                    [FreeLayer(0.0, 0.2, 1e-3, B, ComplexModulus(1e9, 0.1), 1200.0, plane="w")])
    with pytest.raises(NonPhysicalError):  # inextensible base: no neutral-axis shift possible
        LayeredBeam(FEMBeam(BeamProperties.planar(L, props.EIz, props.rhoA), 8,
                            bc="clamped-free"), [layer])
