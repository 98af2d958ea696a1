"""S3 study: position-only adaptive control of two arms carrying a rigid beam.

Checks: the position-only law never reads a velocity (type without velocity fields, and a
measurement that raises on any other attribute); its lead filter against the analytic transfer
function; the torque mapping realises U exactly; tracking after 20 s through the planar
assembly; bounded estimates; noise degrades it less than the backward-difference Slotine-Li law;
``flexdyn run`` of the study writes the three cases with the exact metric names."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import flexdyn.studies.s3.runner as s3
from flexdyn.assembly import object_space as osm
from flexdyn.control import adaptive as ad
from flexdyn.scenario.loader import load_scenario
from flexdyn.studies.s3.model import s3_initial_estimate
from helpers import REPO

METRICS = ("rmse_x_m", "rmse_y_m", "rmse_theta_rad", "final_position_error_m",
           "final_orientation_error_rad", "param_error_initial_rel", "param_error_final_rel",
           "velocity_used", "wall_time_s", "energy_balance_rel")


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario("s3")
    model, reg, cfg = s3.build_s3(sc)
    return sc, model, reg, cfg


def _law(setup, **kw):
    _, _, reg, cfg = setup
    traj = ad.CircleTrajectory(cfg["radius"], tuple(cfg["center"]), cfg["omega"])
    gains = ad.lead_filter_gains(lam=cfg["lam"], gamma=cfg["gamma"], beta=cfg["beta"],
                                 k_f=cfg["k_f"])
    return ad.PositionOnlyAdaptive(reg, traj, gains, kw.get("theta0", s3_initial_estimate(reg)),
                                   kw.get("Gamma", cfg["Gamma"]), cfg["control_dt"])


class _PositionsOnly:
    """A measurement that raises on any attribute other than X and q."""

    def __init__(self, X, q):
        object.__setattr__(self, "_d", {"X": X, "q": q})

    def __getattribute__(self, name):
        if name in ("X", "q"):
            return object.__getattribute__(self, "_d")[name]
        if name == "__class__":
            return object.__getattribute__(self, name)
        raise AssertionError(f"the position-only law read measurement.{name}")


def test_position_only_law_never_reads_velocities(setup, rng) -> None:
    names = {f.name for f in dataclasses.fields(ad.PositionMeasurement)}
    assert names == {"X", "q"}
    assert ad.PositionOnlyAdaptive.measurement_type is ad.PositionMeasurement
    assert not ad.PositionOnlyAdaptive.uses_velocity
    _, model, _, cfg = setup
    law = _law(setup)
    data = model.create_data()
    dt = cfg["control_dt"]
    U_spy = []
    for k in range(50):
        t = k * dt
        X = law.trajectory(t)[0] + 1e-3 * rng.normal(size=3)
        U_spy.append(law(t, _PositionsOnly(X, osm.joint_configuration(model, data, X))))
    # same inputs through the real dataclass give the same commands (the spy changed nothing)
    law2 = _law(setup)
    rng2 = np.random.default_rng(20261212)
    for k in range(50):
        t = k * dt
        X = law2.trajectory(t)[0] + 1e-3 * rng2.normal(size=3)
        U = law2(t, ad.PositionMeasurement(X, osm.joint_configuration(model, data, X)))
        assert np.array_equal(U, U_spy[k])


def test_lead_filter_matches_transfer_function(setup) -> None:
    """e = (sin w t) on every axis, Gamma = 0: the sampled e_f after the transient equals
    H(jw) e with H(s) = -(gamma s + gamma Lambda - K_f^-1 K_p) / (s + beta + gamma) to O(h w)."""
    _, _, reg, cfg = setup
    law = _law(setup, Gamma=0.0)
    g = law.gains
    w, dt = 3.0, cfg["control_dt"]
    n = int(round(4.0 / dt))
    ef = np.empty((n, 3))
    for k in range(n):
        t = k * dt
        X = law.trajectory(t)[0] - math.sin(w * t) * np.ones(3)  # e = X_d - X = sin(w t)
        law(t, ad.PositionMeasurement(X, np.zeros(6)))
        ef[k] = law.e_f
    t = np.arange(n) * dt
    H = -(g.gamma * 1j * w + g.gamma * g.lam - g.k_p / g.k_f) / (1j * w + g.beta + g.gamma)
    ref = np.imag(H[None, :] * np.exp(1j * w * t)[:, None])
    late = t > 2.0  # transient exp(-(beta + gamma) t) gone
    # first-order hold is exact for piecewise-linear e; interpolating sin(w t) errs by
    # (w h)^2 / 8, carried by p ~ |B| / sigma (B the filter input gain): bound 10 |B|/sigma (w h)^2
    sigma = g.beta + g.gamma
    B = np.max(np.abs(g.gamma * sigma + g.k_p / g.k_f - g.gamma * g.lam))
    assert np.max(np.abs(ef[late] - ref[late])) < 10.0 * B / sigma * (w * dt) ** 2


def test_exact_parameters_on_the_path_give_the_feedforward(setup) -> None:
    """X = X_d at every sample: e = e_f = 0, theta_hat stays theta_true and U = Y_d theta =
    M_cr Xdd_d + c_cr + G_cr of the object-space model."""
    _, model, reg, cfg = setup
    law = _law(setup, theta0=reg.theta_true)
    data = model.create_data()
    for k in range(20):
        t = 0.37 + k * cfg["control_dt"]
        Xd_, V, A = law.trajectory(t)
        q = osm.joint_configuration(model, data, Xd_)
        U = law(t, ad.PositionMeasurement(Xd_.copy(), q))
        M, c, G = osm.terms(model, data, Xd_, V, q)
        assert np.allclose(U, M @ A + c + G, rtol=0.0, atol=1e-10 * np.max(np.abs(G)))
    assert np.array_equal(law.theta_hat, reg.theta_true)


def test_mapping_with_desired_velocity_realises_U(setup, rng) -> None:
    """distribute with ANY closure velocity gives R^T J^-T tau = U (what the position-only
    actuation relies on)."""
    _, model, _, _ = setup
    data = model.create_data()
    for _ in range(5):
        X = np.array([0.05, 0.15, 0.05]) + 0.02 * rng.normal(size=3)
        q = osm.joint_configuration(model, data, X)
        qd = osm.joint_velocity(model, data, q, X, rng.normal(size=3))
        U = rng.normal(scale=5.0, size=3)
        tau = osm.distribute(model, data, q, qd, U)
        assert np.allclose(osm.generalized_force(model, data, q, tau), U, rtol=0.0,
                           atol=1e-10 * np.max(np.abs(U)))


@pytest.fixture(scope="module")
def study(setup):
    sc, model, reg, cfg = setup
    settings = s3.settings_from(sc.data["simulation"])
    return {c: s3.run_case(model, reg, cfg, c, settings, progress=False)
            for c in ("adaptive_position_only", "ctc_wrong_params")}


def test_position_only_tracks_after_20_s(study) -> None:
    po, ctc = study["adaptive_position_only"].metrics, study["ctc_wrong_params"].metrics
    assert study["adaptive_position_only"].t[-1] == pytest.approx(20.0)
    assert po["final_position_error_m"] < 1e-3
    assert po["final_orientation_error_rad"] < 1e-3
    assert po["final_position_error_m"] < ctc["final_position_error_m"]
    assert po["final_orientation_error_rad"] < ctc["final_orientation_error_rad"]
    assert po["velocity_used"] is False and ctc["velocity_used"] is True


def test_estimates_stay_bounded(study, setup) -> None:
    _, _, reg, _ = setup
    m = study["adaptive_position_only"].metrics
    th = study["adaptive_position_only"]["theta_hat"]
    # bounded: never beyond twice the larger of the initial and true estimates' magnitudes, and
    # the parameter error does not grow over the run
    bound = 2.0 * max(np.max(np.abs(reg.theta_true)), np.max(np.abs(th[0])))
    assert np.all(np.isfinite(th)) and m["max_param_estimate"] < bound
    assert m["param_error_final_rel"] <= m["param_error_initial_rel"]
    ctc = study["ctc_wrong_params"].metrics
    assert ctc["param_error_final_rel"] == ctc["param_error_initial_rel"]


def test_noise_degrades_position_only_less(setup) -> None:
    """Same pose-noise sequence (scenario noise_std, fixed seed): the RMSE increase over the
    noise-free run is smaller for the position-only law than for Slotine-Li fed by backward
    differences at the control rate. 3 s runs (the noise effect is immediate)."""
    sc, model, reg, cfg = setup
    settings = s3.settings_from({**sc.data["simulation"], "duration": 3.0})
    res = {c: s3.run_case(model, reg, cfg, c, settings, progress=False)
           for c in ("adaptive_position_only", "adaptive_position_only_noisy",
                     "adaptive_with_velocity", "adaptive_with_velocity_noisy")}
    inc = {law: res[f"{law}_noisy"].metrics["rmse_position_m"]
           - res[law].metrics["rmse_position_m"]
           for law in ("adaptive_position_only", "adaptive_with_velocity")}
    assert res["adaptive_with_velocity_noisy"].metrics["velocity_used"] is True
    assert inc["adaptive_position_only"] < inc["adaptive_with_velocity"]


def test_cli_run_writes_three_cases(tmp_path) -> None:
    """``flexdyn run`` of a 0.5 s copy of s3.toml (three cases) through the CLI."""
    text = (REPO / "flexdyn" / "scenarios" / "s3.toml").read_text()
    text = text.replace("duration = 20.0", "duration = 0.5").replace("plots = true",
                                                                      "plots = false")
    import re

    text, n = re.subn(r'(?ms)^cases = \[.*?\]$',
                      'cases = ["adaptive_position_only", "adaptive_with_velocity", '
                      '"ctc_wrong_params"]', text)
    assert n == 1  # the three cases only (the noisy and flexible-plant ones are not run)
    path = tmp_path / "s3_short.toml"
    path.write_text(text)
    # the child process runs the CLI with the s3 runner imported up front (kinds.load_kinds
    # registers it on demand as well)
    code = ("import sys, flexdyn.studies.s3.runner; from flexdyn.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-c", code, "run", str(path), "--out", str(out),
                        "--no-progress"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    cases = metrics.get("cases", metrics)
    assert set(cases) >= {"adaptive_position_only", "adaptive_with_velocity",
                          "ctc_wrong_params"}
    for c in ("adaptive_position_only", "adaptive_with_velocity", "ctc_wrong_params"):
        m = cases[c].get("metrics", cases[c])
        for key in METRICS:
            assert key in m, (c, key)
    assert (cases["adaptive_position_only"].get("metrics", cases["adaptive_position_only"])
            ["velocity_used"]) is False
