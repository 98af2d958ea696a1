"""Scenario ``hub-spinup``: a beam clamped to a hub spun up by
a cycloidal ramp to Omega = 6 rad/s > omega_1 = 3.80 rad/s (Kane, Ryan & Banerjee 1987).

Checks, all against independent references:
- the full model (centrifugal stiffening from the foreshortening kinematics) stays bounded, run
  through the CLI: status ok, and after the ramp the tip deflection obeys the bound given by the
  conserved Jacobi integral and the positive-definite linearised stiffness;
- the model without foreshortening (softening kept) diverges: the same scenario raises
  SimulationDivergedError, and at constant Omega the deflection grows exactly at the linearised
  rate sigma = sqrt(Omega^2 - omega_1^2);
- below omega_1 both models stay bounded;
- the energy balance closes; the rotating frequencies match the FEM K + K_G - Omega^2 M_t model.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import flexdyn.runners.hub as hr
from flexdyn.beam.analytic import AnalyticBasis
from flexdyn.beam.fem import spinning_frequencies
from flexdyn.beam.floating import FloatingBeam
from flexdyn.control.trajectories import CycloidalRamp
from flexdyn.errors import ScenarioError, SimulationDivergedError
from flexdyn.scenario.loader import load_scenario, loads_scenario
from flexdyn.scenario.runner import run_scenario, simulate_system
from flexdyn.sim.integrators import IntegratorSettings
from flexdyn.sim.result import read_timeseries
from helpers import REPO
from tolerances import (
    BETA_L_TABLE,
    HUB_ENERGY_REL,
    HUB_GROWTH_RATE_REL,
    HUB_JACOBI_REL,
    HUB_LINEAR_EXACT,
    HUB_TRAPEZOID_REL,
    SPINNING_REL,
)

BETA1_L = 1.8751040687119611  # first clamped-free root of cos cosh = -1 (standard tables)
SHIPPED = REPO / "flexdyn" / "scenarios" / "hub-spinup.toml"
L_SHIPPED = 10.0  # m, the shipped beam (checked in test_shipped_parameters)


def _cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """``flexdyn ARGS`` in a subprocess, importing the runner first (it registers the kind even
    before flexdyn.scenario.runner imports it)."""
    code = ("import sys, flexdyn.runners.hub; from flexdyn.cli import main; "
            f"sys.exit(main({args!r}))")
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


def _jacobi(system: hr.HubSpinupSystem, eta: np.ndarray, etad: np.ndarray,
            Omega: float) -> float:
    """Jacobi integral h = T2 - T0 + V of the eta motion at constant rate (theta = 0 by
    rotation invariance): T2 = etad^T M_ee etad / 2, T0 = v_P^T M_PP(eta) v_P / 2, V = eta K eta
    / 2; conserved exactly by the undamped model once the hub turns at a constant rate."""
    q = np.zeros(3 + system.n)
    q[3:] = eta
    vP = np.array([0.0, system.hub_radius * Omega, Omega])
    M = system.body.mass_matrix(system.data, q)
    return float(0.5 * etad @ M[3:, 3:] @ etad + 0.5 * eta @ system.body.K @ eta
                 - 0.5 * vP @ M[:3, :3] @ vP)


def _post_ramp_bound(system: hr.HubSpinupSystem, chans: dict[str, np.ndarray],
                     Omega: float) -> tuple[float, float, float]:
    """(max |v(L)| after the ramp, the bound |Phi(L)|_{K_eff^-1} sqrt(2 (h - h0)) on it, the
    relative spread of h after the ramp). K_eff = -d eta''/d eta of the linearised model at
    Omega, which must be positive definite for a bound to exist (checked by the caller)."""
    after = chans["thetadot"] >= Omega
    eta, etad = chans["eta"][after], chans["etadot"][after]
    h0 = _jacobi(system, np.zeros(system.n), np.zeros(system.n), Omega)
    h = np.array([_jacobi(system, e, ed, Omega) for e, ed in zip(eta, etad, strict=True)]) - h0
    K_eff = -hr.linearise(system, Omega)[system.n:, :system.n]
    K_eff = 0.5 * (K_eff + K_eff.T)
    phi = system.phi_tip
    bound = math.sqrt(phi @ np.linalg.solve(K_eff, phi) * 2.0 * h.max())
    return (float(np.abs(chans["tip_deflection"][after]).max()), bound,
            float((h.max() - h.min()) / h.max()))


def _keff_min(system: hr.HubSpinupSystem, Omega: float) -> float:
    K_eff = -hr.linearise(system, Omega)[system.n:, :system.n]
    return float(np.linalg.eigvalsh(0.5 * (K_eff + K_eff.T)).min())


@pytest.fixture(scope="module")
def shipped() -> tuple[hr.HubSpinupSystem, dict]:
    sc = load_scenario("hub-spinup")
    return hr.build_hub_spinup(sc)[0], sc.data


@pytest.fixture(scope="module")
def cli_full(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("hub_full")
    proc = _cli(["run", "hub-spinup", "--out", str(out), "--no-progress"], out)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return out


def test_shipped_parameters(shipped) -> None:
    """omega_1 = (beta_1 L)^2 sqrt(EI / rhoA) / L^2 and Omega > omega_1 (the acceptance case)."""
    system, data = shipped
    beam = data["hub_beam"]
    w1 = BETA1_L**2 * math.sqrt(beam["EI"] / beam["rhoA"]) / beam["length"] ** 2
    assert system.omega1 == pytest.approx(w1, rel=BETA_L_TABLE)
    assert data["hub_spinup"]["stiffening"] is True
    assert system.ramp.rate > 1.5 * system.omega1
    assert beam["length"] == L_SHIPPED


def test_full_model_bounded_through_cli(cli_full: Path, shipped) -> None:
    """Full model, Omega = 1.58 omega_1: the run completes, the deflection stays a few % of L,
    and after the ramp |v(L)| obeys the Jacobi-integral bound (h conserved, K_eff > 0)."""
    system, data = shipped
    L = data["hub_beam"]["length"]
    doc = json.loads((cli_full / "metrics.json").read_text())
    m = doc["cases"]["full"]
    for key in ("max_tip_deflection_m", "omega1_rad_s", "final_rate_rad_s", "energy_balance_rel",
                "wall_time_s", "realtime_factor"):
        assert m[key] is not None, key
    assert m["final_rate_rad_s"] == pytest.approx(6.0)
    assert m["final_rate_rad_s"] > m["omega1_rad_s"]
    assert m["stiffening"] is True
    assert m["growth_rate_1_s"] < HUB_LINEAR_EXACT * m["final_rate_rad_s"]  # no unstable root
    assert 0.0 < m["max_tip_deflection_m"] < 0.1 * L  # measured 0.576 m (5.8 % of L)
    assert (cli_full / "full_hub_spinup.png").is_file()
    r = read_timeseries(cli_full / "timeseries.npz")["full"]
    assert r.t[-1] == pytest.approx(data["simulation"]["duration"])
    assert np.isfinite(r["tip_deflection"]).all()
    Omega = m["final_rate_rad_s"]
    assert _keff_min(system, Omega) > 0.0
    vmax, bound, spread = _post_ramp_bound(system, r.channels, Omega)
    assert spread < HUB_JACOBI_REL
    assert vmax <= bound  # measured 3.8e-3 m after the ramp
    assert vmax == pytest.approx(m["max_tip_deflection_after_ramp_m"], rel=1e-12)


def test_energy_balance_closes(cli_full: Path) -> None:
    """T + V - E0 - W_in (W_in = integral of the hub power tau thetadot) relative to the largest
    elastic energy, and the project metric energy_balance_rel (relative to the kinetic energy)."""
    r = read_timeseries(cli_full / "timeseries.npz")["full"]
    E = r["kinetic_energy"] + r["potential_energy"]
    err = E - E[0] - r["work_in"] + r["work_diss"]
    assert np.abs(err).max() / r["potential_energy"].max() < HUB_ENERGY_REL
    m = json.loads((cli_full / "metrics.json").read_text())["cases"]["full"]
    assert m["energy_balance_rel"] < HUB_ENERGY_REL
    # the hub power is the work input: tau thetadot integrated (trapezoid) follows W_in
    w_trap = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(r.t) * (
        r["hub_torque"][1:] * r["thetadot"][1:] + r["hub_torque"][:-1] * r["thetadot"][:-1]))])
    assert np.abs(w_trap - r["work_in"]).max() < HUB_TRAPEZOID_REL * np.abs(r["work_in"]).max()


def test_no_stiffening_diverges_through_cli(tmp_path: Path) -> None:
    """The same scenario with stiffening = false: SimulationDivergedError (exit 1), status
    ``diverged``, the physics metrics of the failed case null (only the stopping time and the
    timing kept), and the partial time series written: by then the tip deflection exceeds the
    beam length. (The growth rate itself is checked against the linearised eigenvalue by
    test_growth_rate_matches_linearised_eigenvalue.)"""
    text = SHIPPED.read_text().replace("stiffening = true", "stiffening = false")
    assert "stiffening = false" in text
    path = tmp_path / "hub-nostiff.toml"
    path.write_text(text)
    out = tmp_path / "out"
    proc = _cli(["run", str(path), "--out", str(out), "--no-progress"], tmp_path)
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "SimulationDivergedError" in proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] == "diverged"
    m = doc["cases"]["no_stiffening"]
    assert m["status"] == "diverged"
    assert m["simulated_time_s"] < 30.0  # stopped early (measured 10.8 s)
    assert m["max_tip_deflection_m"] is None and m["growth_rate_1_s"] is None
    with np.load(out / "timeseries.npz") as ts:
        tip = ts["no_stiffening/tip_deflection"]
    assert np.max(np.abs(tip)) > 10.0  # > L: unbounded (measured 1.07e3 m)


def _constant_rate_run(system: hr.HubSpinupSystem, eta0: np.ndarray, duration: float,
                       dt: float = 5e-3):
    x0 = system.initial_state(eta0=eta0)
    settings = IntegratorSettings(method="rk4", dt=dt, duration=duration, output_dt=1e-2)
    return simulate_system(system, x0, settings)


def test_growth_rate_matches_linearised_eigenvalue(shipped) -> None:
    """Hub already at Omega = 6 rad/s (ramp finished at t = 0). Without stiffening, every mode
    displaced by 1e-4: ln|v(L)| grows at sigma = sqrt(Omega^2 - omega_1^2) = 4.645 1/s until the
    run diverges. The full model, mode 1 displaced by 1e-2 (tip 5.8 mm; large enough that the
    elastic part of h stands above the round-off of its rigid part, 7200 J): bounded by its
    Jacobi bound over 4 s (about three periods). That run uses RK4 at 0.5 ms: K_G couples mode 1
    to mode 5 (|eta_5| / |eta_1| ~ 7e-4, ~1e-3 of h), and RK4 damps mode 5 numerically by
    (omega_5 h)^6 / 144 per step: ~1 % at 5 ms (a 1e-3 drift of h), ~1e-8 at 0.5 ms."""
    base, _ = shipped
    Omega = base.ramp.rate
    sigma = math.sqrt(Omega**2 - base.omega1**2)
    ramp = CycloidalRamp(Omega, 1.0, t0=-1.0)
    soft = hr.HubSpinupSystem(base.props, ramp, modes=base.n, stiffening=False)
    with pytest.raises(SimulationDivergedError) as info:
        _constant_rate_run(soft, 1e-4 * np.ones(soft.n), 8.0)
    r = info.value.result
    assert r.status == "diverged"
    sel = r.t >= 2.0
    assert sel.sum() > 50
    rate = np.polyfit(r.t[sel], np.log(np.abs(r["tip_deflection"][sel])), 1)[0]
    assert rate == pytest.approx(sigma, rel=HUB_GROWTH_RATE_REL)
    lam = np.linalg.eigvals(hr.linearise(soft, Omega))
    assert lam.real.max() == pytest.approx(sigma, rel=HUB_LINEAR_EXACT)

    full = hr.HubSpinupSystem(base.props, ramp, modes=base.n, stiffening=True)
    rf = _constant_rate_run(full, 1e-2 * np.eye(full.n)[0], 4.0, dt=5e-4)
    assert rf.status == "ok"
    vmax, bound, spread = _post_ramp_bound(full, rf.channels, Omega)
    assert vmax <= bound
    assert spread < HUB_JACOBI_REL
    assert vmax < 1e-3 * L_SHIPPED


def test_below_omega1_both_bounded() -> None:
    """Omega = 0.5 omega_1: both models are stable (K_eff > 0) and stay within the Jacobi bound;
    the model without stiffening is the softer one (larger deflection)."""
    peak = {}
    for stiffening in (True, False):
        sc = load_scenario("hub-spinup")
        sc.data["hub_spinup"].pop("rate")
        sc.data["hub_spinup"].update(rate_ratio=0.5, stiffening=stiffening)
        sc.data["simulation"].update(duration=20.0)
        case = "full" if stiffening else "no_stiffening"
        r = run_scenario(sc)[case]
        system = hr.build_hub_spinup(sc)[0]
        Omega = 0.5 * system.omega1
        assert r.status == "ok"
        assert r.metrics["final_rate_rad_s"] == pytest.approx(Omega, rel=1e-12)
        lam_min = _keff_min(system, Omega)
        expected = system.omega1**2 - Omega**2  # no stiffening: K - Omega^2 I, mode 1
        if stiffening:
            assert lam_min > expected * (1.0 + 10 * SPINNING_REL)
        else:
            assert lam_min == pytest.approx(expected, rel=HUB_LINEAR_EXACT)
        vmax, bound, spread = _post_ramp_bound(system, r.channels, Omega)
        assert vmax <= bound
        assert spread < HUB_JACOBI_REL
        assert r.metrics["max_tip_deflection_m"] < 0.1 * system.props.length
        peak[case] = r.metrics["max_tip_deflection_m"]
    assert peak["full"] < peak["no_stiffening"]




@pytest.mark.parametrize(("tip_mass", "hub_radius"), [(0.0, 0.0), (1.2, 1.0)],
                         ids=["shipped", "tip-hub"])
def test_rotating_frequencies_match_fem(shipped, tip_mass: float, hub_radius: float) -> None:
    """Linearised about the steady spin, the full model's first three in-plane frequencies match
    flexdyn.beam.fem.spinning_frequencies(plane="in") (40 Hermite elements) to 1 %."""
    base, _ = shipped
    system = hr.HubSpinupSystem(base.props, base.ramp, modes=base.n, tip_mass=tip_mass,
                                hub_radius=hub_radius)
    for Omega in (0.0, 0.5 * system.omega1, system.omega1, base.ramp.rate, 2 * system.omega1):
        f = hr.rotating_frequencies(system, Omega)[:3]
        f_fem = spinning_frequencies(system.props, 40, Omega, plane="in", n=3,
                                     tip_mass=tip_mass, hub_radius=hub_radius, bending="v")
        assert np.abs(f / f_fem - 1.0).max() < SPINNING_REL, (Omega, f, f_fem)
    f0 = hr.rotating_frequencies(system, 0.0)[0]
    f6 = hr.rotating_frequencies(system, base.ramp.rate)[0]
    assert f6 / f0 - 1.0 > 10 * SPINNING_REL  # the stiffening is visible at the tolerance


def test_foreshortening_flag_only_removes_S(shipped) -> None:
    """FloatingBeam(foreshortening=False): the tip stays at x = L for any eta (S = 0), the
    default body is unchanged, and the transverse position and mass blocks agree."""
    base, _ = shipped
    basis = AnalyticBasis(base.props, "clamped-free", 3, plane="v")
    full = FloatingBeam(basis, gravity=[0.0, 0.0])
    flat = FloatingBeam(basis, gravity=[0.0, 0.0], foreshortening=False)
    assert full.foreshortening and not flat.foreshortening
    q = np.array([0.1, -0.2, 0.3, 0.5, -0.2, 0.1])
    L = base.props.length
    pf = full.point_pose(full.create_data(), q, L)
    pn = flat.point_pose(flat.create_data(), q, L)
    c, s = math.cos(q[2]), math.sin(q[2])
    v = basis.shapes(np.array([L]), "v", 0)[0] @ q[3:]
    assert pn[:2] == pytest.approx(q[:2] + np.array([c * L - s * v, s * L + c * v]), abs=1e-12)
    assert np.linalg.norm(pf[:2] - pn[:2]) > 1e-3  # the default body does foreshorten
    Mf = full.mass_matrix(full.create_data(), q)
    Mn = flat.mass_matrix(flat.create_data(), q)
    assert Mn[3:, 3:] == pytest.approx(np.eye(3), abs=1e-10)  # sum m phi phi^T, q-independent
    assert np.abs(Mf[3:, 3:] - np.eye(3)).max() > 1e-4  # + sum m (S eta)(S eta)^T


_BAD = """robots = []
[scenario]
name = "bad"
kind = "hub-spinup"
[hub_beam]
length = 1.0
{beam}
[hub_spinup]
ramp_time = 1.0
{hub}
[simulation]
duration = 0.1
"""


@pytest.mark.parametrize(("beam", "hub", "key"), [
    ("EI = 1.0\nrhoA = 1.0", "rate = 1.0\nrate_ratio = 0.5", "hub_spinup.rate"),
    ("EI = 1.0\nrhoA = 1.0", "", "hub_spinup.rate"),
    ("EI = 1.0", "rate = 1.0", "hub_beam"),
    ("EI = 1.0\nrhoA = 1.0\nE = 7e10", "rate = 1.0", "hub_beam"),
])
def test_bad_input_names_the_key(beam: str, hub: str, key: str) -> None:
    sc = loads_scenario(_BAD.format(beam=beam, hub=hub))
    with pytest.raises(ScenarioError) as info:
        hr.build_hub_spinup(sc)
    assert info.value.key == key
    assert "expected" in str(info.value)


def test_material_form_equals_direct_form() -> None:
    """[hub_beam] given by E, rho, section = [B, H] is EI = E B H^3 / 12, rhoA = rho B H."""
    E, rho, B, H = 7e10, 2700.0, 0.01, 0.004
    a = loads_scenario(_BAD.format(beam=f"E = {E}\nrho = {rho}\nsection = [{B}, {H}]",
                                   hub="rate = 1.0"))
    b = loads_scenario(_BAD.format(beam=f"EI = {E * B * H**3 / 12}\nrhoA = {rho * B * H}",
                                   hub="rate = 1.0"))
    sa, sb = hr.build_hub_spinup(a)[0], hr.build_hub_spinup(b)[0]
    assert sa.omega1 == pytest.approx(sb.omega1, rel=1e-12)
