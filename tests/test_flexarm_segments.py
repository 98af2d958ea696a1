"""Segmented flexible links (large deflections): a link split into floating-frame segments
clamped tip to root, as bodies of the closed-form minimal-coordinate chain.

Checks: one segment is the unsegmented model bit for bit; a cantilever under its weight and a
tip load with a tip rotation of ~0.5 rad against the elastica (exact inextensible solution,
shooting with solve_ivp + brentq, computed here) within 1 % in tip displacement with <= 8
segments, converging under refinement; at small deflection segmented and single-segment arms
agree; the scenario key ``flexarm.segments`` and its errors; the validity monitor per segment."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize

from flexdyn.errors import NonPhysicalError, ScenarioError
from flexdyn.flexarm import FlexArm, read_skeleton
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.flexarm.minimal_form import flexible_arm_terms
from flexdyn.flexarm.skeleton import RigidPart, Skeleton
from flexdyn.runners.flexarm import linearised_eigenvalues, stable_step
from flexdyn.scenario.loader import load_scenario, loads_scenario
from flexdyn.scenario.runner import run_scenario
from helpers import two_joint_torques
from tolerances import (
    CLOSED_FORM_ARM_TERMS,
    CLOSED_FORM_FUSED_RK4,
    CLOSED_FORM_REDUCED_KERNEL,
    DAMPING_RATIO,
    ELASTICA_SEGMENTED_REL,
    SEGMENTS_SMALL_DEFLECTION_REL,
    SEGMENTS_TIP_DEFLECTION_REL,
    SEGMENTS_TIP_JACOBIAN_FD,
    SEGMENTS_UNSPLIT_DAMPING,
)

G = 9.81
TIP_MASS = 2.0  # kg on the 0.4 m strip: tip rotation ~0.5 rad


def cantilever(tip_mass: float = TIP_MASS) -> Skeleton:
    """Link 2 of two_link_flexible (L = 0.4 m, EI = 3.195 N m^2, rhoA = 0.2 kg/m... as in the
    URDF) alone, horizontal, clamped at the origin, a point mass at its tip."""
    sk = read_skeleton("two_link_flexible")
    lk = dataclasses.replace(sk.links[1], hub=None, tip=RigidPart("load", tip_mass, 0.0))
    return Skeleton("cantilever", (0.0, 0.0, 0.0), (lk,), sk.urdf_path)


def elastica_tip(L: float, EI: float, q: float, P: float) -> np.ndarray:
    """Tip (x, y) [m] of the inextensible elastica clamped horizontally at the origin under a
    distributed dead load q [N/m] and a tip dead load P [N], both along -y: with theta(s) the
    section angle and M(s) the bending moment, x' = cos theta, y' = sin theta,
    theta' = M / EI, M' = (P + q (L - s)) cos theta, theta(0) = 0, M(L) = 0 (shooting on M(0))."""

    def rhs(s, z):
        return [np.cos(z[2]), np.sin(z[2]), z[3] / EI, (P + q * (L - s)) * np.cos(z[2])]

    def shoot(M0):
        sol = scipy.integrate.solve_ivp(rhs, (0.0, L), [0.0, 0.0, 0.0, M0], rtol=1e-12,
                                        atol=1e-14)
        return sol.y[:, -1]

    lin = P * L + 0.5 * q * L * L
    M0 = scipy.optimize.brentq(lambda m: shoot(m)[3], -lin, 0.0, xtol=1e-14, rtol=1e-14)
    z = shoot(M0)
    return np.array([z[0], z[1]]), float(z[2])


def _static_tip(segments: int, modes: int) -> np.ndarray:
    arm = FlexArm(cantilever(), [0], n_modes=modes, gravity=(0.0, -G))
    cf = ClosedFormArm(arm, segments)
    nu, _ = cf.static_deflection(np.zeros(1))
    P, _, _ = cf.tip_kinematics(nu, np.zeros(cf.n_nu))
    return P[0].copy()


def test_one_segment_is_the_unsegmented_model() -> None:
    """One segment per link: B, H, K, D equal the minimal-form terms of the assembly route
    (null-space projection of the constrained multibody model, an independent derivation)."""
    arm = FlexArm("two_link_flexible", n_modes=3, gravity=(0.0, -G), modal_damping_ratio=0.01)
    b = ClosedFormArm(arm, [1, 1])
    rng = np.random.default_rng(3)
    nu, nud = rng.normal(size=b.n_nu) * 0.1, rng.normal(size=b.n_nu)
    t = flexible_arm_terms(arm, *arm.configure(nu, nud))
    Bb, Hb = (x.copy() for x in b.terms(nu, nud))
    assert np.max(np.abs(Bb - t.B)) <= CLOSED_FORM_ARM_TERMS * np.max(np.abs(t.B))
    assert np.max(np.abs(Hb - t.H)) <= CLOSED_FORM_ARM_TERMS * max(1.0, np.max(np.abs(t.H)))
    assert np.max(np.abs(b.K - t.K)) <= CLOSED_FORM_ARM_TERMS * np.max(np.abs(t.K))
    assert np.max(np.abs(b.D - t.D)) <= CLOSED_FORM_ARM_TERMS * np.max(np.abs(t.D))


def test_segmented_arm_layout_and_energy_identity() -> None:
    """nu = (theta, delta per segment, q_m); B symmetric positive definite; the tip Jacobian
    J of :meth:`ClosedFormArm.tip_kinematics` gives the tip velocity J nud of a central
    difference of the tip position along nud."""
    arm = FlexArm("two_link_flexible", n_modes=2, gravity=(0.0, -G))
    cf = ClosedFormArm(arm, 3)
    assert cf.segments == (3, 3) and cf.nd == 12 and cf.n_nu == 14
    rng = np.random.default_rng(5)
    nu, nud = rng.normal(size=cf.n_nu) * 0.05, rng.normal(size=cf.n_nu)
    B, _ = cf.terms(nu, nud)
    assert np.allclose(B, B.T, atol=0.0) and np.min(np.linalg.eigvalsh(B)) > 0
    P0, J, _ = (x.copy() for x in cf.tip_kinematics(nu, nud))
    h = 1e-6
    Pp = cf.tip_kinematics(nu + h * nud, nud)[0].copy()
    Pm = cf.tip_kinematics(nu - h * nud, nud)[0].copy()
    fd = (Pp - Pm) / (2 * h)
    assert np.max(np.abs(fd - J @ nud)) <= SEGMENTS_TIP_JACOBIAN_FD * max(1.0, np.max(np.abs(fd)))


def test_cantilever_matches_the_elastica_and_converges() -> None:
    """Convergence table (tip displacement error relative to the elastica's, 4 modes per
    segment; tip rotation 0.459 rad): measured 1: 1.07e-1, 2: 1.43e-2, 4: 1.72e-3,
    8: 2.08e-4 (16: 2.5e-5), order 3 in the segment length (halving it divides the error by
    8.3); 2..6 modes per segment give the same errors to three digits."""
    sk = cantilever()
    lk = sk.links[0]
    L, EI, rhoA = lk.length, lk.beam.EIz, lk.beam.rhoA
    ref, tip_angle = elastica_tip(L, EI, rhoA * G, TIP_MASS * G)
    assert 0.45 < -tip_angle < 0.55  # the large-rotation regime the issue asks for
    disp = np.linalg.norm(ref - [L, 0.0])
    errs = {}
    for k in (1, 2, 4, 8):
        p = _static_tip(k, 4)
        errs[k] = float(np.linalg.norm(p[:2] - ref) / disp)
    assert errs[8] <= ELASTICA_SEGMENTED_REL and errs[4] <= ELASTICA_SEGMENTED_REL
    assert errs[1] > 0.05  # one segment is outside its range: the reason for segments
    assert errs[1] > errs[2] > errs[4] > errs[8]
    # at least second order in the segment length (measured: third, ratio 8.3)
    assert errs[2] / errs[4] > 4.0 and errs[4] / errs[8] > 4.0


HARD = """
[scenario]
name = "seg"
kind = "flexarm"
[world]
gravity = [0.0, 0.0, -9.81]
[flexarm]
urdf = "two_link_flexible"
modes = {modes}
{seg}
modal_damping_ratio = 0.01
{torques}[simulation]
integrator = "rk4"
dt = {dt}
duration = {T}
output_dt = 1e-3
"""
SMOOTH = HARD.replace("{torques}", two_joint_torques("{a}", "{b}", "sinusoid",
                                                     "frequency = 1.0"))
HARD = HARD.replace("{torques}", two_joint_torques("{a}", "{b}"))


def test_small_deflection_segmented_equals_single_segment() -> None:
    """Sinusoidal torques at 1 Hz (0.1 and 0.03 N m; max |w|/L 0.0064): one segment with 4
    modes per link against 2 segments of 2 modes each, joint angles over 1 s. Smooth torques:
    bang-bang steps ring the high modes, and the joint angles then measure modal truncation
    (4 against 8 single-segment modes differ by 2.8e-3) rather than the segmentation.
    Measured 5.1e-4, all of it the damping model: with the link's modal damping taken on the
    straight chain for both (static moment of the carried arm included), 2.5e-5."""
    single = run_scenario(loads_scenario(SMOOTH.format(modes=4, seg="", a=0.1, b=0.03,
                                                       dt=1e-4, T=1.0)))["main"]
    assert single.metrics["link1_max_deflection_ratio"] < 0.01
    seg = run_scenario(loads_scenario(SMOOTH.format(modes=2, seg="segments = 2", a=0.1,
                                                    b=0.03, dt=5e-5, T=1.0)))["main"]
    q1, q2 = single["theta"], seg["theta"]
    assert q1.shape == q2.shape
    rel = np.max(np.abs(q2 - q1)) / np.max(np.abs(q1))
    assert rel <= SEGMENTS_SMALL_DEFLECTION_REL
    # the tip deflections in the link root frames agree too
    d = np.max(np.abs(seg["tip_deflection"] - single["tip_deflection"]))
    assert d <= SEGMENTS_TIP_DEFLECTION_REL * np.max(np.abs(single["tip_deflection"]))


def test_segmented_link_damping_is_modal_on_the_whole_link() -> None:
    """The segmented link's damping gives every mode of the link (segment coordinates,
    clamped at the root, outboard arm locked straight) the ratio zeta, read from the damped
    eigenvalues of the first-order system; the same construction on an unsegmented link
    reproduces the arm's modal damping up to the carried body's static moment (the
    clamped-mass basis keeps its mass and inertia only)."""
    from flexdyn.beam.damping import equivalent_damping_ratios

    zeta = 0.02
    arm = FlexArm("two_link_flexible", n_modes=2, gravity=None, modal_damping_ratio=zeta)
    cf = ClosedFormArm(arm, 3)
    r = np.arange(2, 8)  # link 1: 3 segments x 2 modes
    B0 = cf.mass(np.zeros(cf.n_nu))[np.ix_(r, r)].copy()
    ratios = equivalent_damping_ratios(B0, cf.K[np.ix_(r, r)], cf.D[np.ix_(r, r)])
    assert ratios.shape == (6,)
    assert np.max(np.abs(ratios - zeta)) <= DAMPING_RATIO * zeta
    # link 2 carries nothing outboard (its payload is its own tip body): the construction on
    # the unsegmented arm reproduces the arm's modal damping of link 2
    from flexdyn.beam.damping import modal_damping

    one = ClosedFormArm(arm)
    r2 = np.array([4, 5])
    B2 = one.mass(np.zeros(one.n_nu))[np.ix_(r2, r2)].copy()
    D2 = modal_damping(B2, one.K[np.ix_(r2, r2)], zeta)
    assert np.max(np.abs(D2 - one.D[np.ix_(r2, r2)])) <= SEGMENTS_UNSPLIT_DAMPING * np.max(
        np.abs(D2))


def test_segments_key_validity_and_errors() -> None:
    """The monitor reports per-segment ratios (each segment in its own frame); a hard-driven
    arm that fires with one segment is silent with four; bad values are named errors."""
    import warnings

    txt = HARD.format(modes=2, seg="segments = 4", a=0.8, b=0.25, dt=1e-4, T=0.4)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        r = run_scenario(loads_scenario(txt))["main"]
    m = r.metrics
    assert m["validity_ok"] is True and m["link1_segments"] == m["link2_segments"] == 4
    # the link as a whole is far outside the single-beam range
    assert np.max(np.abs(r["tip_deflection"][:, 0])) / 0.5 > 0.05
    assert 0 < m["link1_max_deflection_ratio"] < 0.05
    with pytest.warns(RuntimeWarning, match="link1.*segments") as rec:
        run_scenario(loads_scenario(txt.replace("segments = 4", "segments = 1")
                                    .replace("dt = 0.0001", "dt = 5e-4")))
    # the warning names the key and a count; the 4-segment run above shows 4 is enough
    hint = re.search(r"link1.*flexarm\.segments = (\d+)", str(rec[0].message))
    assert hint and 2 <= int(hint.group(1)) <= 4
    for bad, key in (("segments = 0", "flexarm.segments"), ("segments = [2, 2, 2]",
                                                             "flexarm.segments")):
        with pytest.raises(ScenarioError, match=key):
            run_scenario(loads_scenario(txt.replace("segments = 4", bad)))
    with pytest.raises(ScenarioError, match="flexarm.segments"):
        run_scenario(loads_scenario(txt.replace("segments = 4", 'segments = 2\nmodel = '
                                                '"assembly"')))


def test_segment_counts_errors() -> None:
    arm = FlexArm("two_link_flexible", [1], n_modes=2, gravity=None)
    with pytest.raises(NonPhysicalError, match="rigid"):
        ClosedFormArm(arm, [2, 2])
    cf = ClosedFormArm(arm, 4)
    assert cf.segments == (1, 4)


def test_stable_step_shrinks_with_segments() -> None:
    """Shorter segments carry higher frequencies: the RK4 limit falls with the segment count
    (what the scenario's step check enforces)."""
    arm = FlexArm("two_link_flexible", n_modes=2, gravity=None)
    h = []
    for k in (1, 2, 4):
        cf = ClosedFormArm(arm, k)
        z = np.zeros(cf.n_nu)
        h.append(stable_step("rk4", linearised_eigenvalues(cf, z, z, np.zeros(2))))
    assert h[0] > h[1] > h[2] > 0


def test_segments_through_the_cli(tmp_path) -> None:
    """``flexdyn run FILE`` with ``flexarm.segments``: a static sag on 3 segments writes its
    metrics; a bad value exits 2 and the message names the key and the file."""
    import json

    from flexdyn.cli import main as cli_main

    sag = """
[scenario]
name = "sag"
kind = "flexarm"
[world]
gravity = [0.0, -9.81, 0.0]
[flexarm]
urdf = "two_link_flexible"
flexible = [1]
modes = 2
segments = [1, 3]
analysis = "static"
[simulation]
duration = 1.0
"""
    f = tmp_path / "sag.toml"
    f.write_text(sag)
    assert cli_main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())["cases"]["main"]
    assert m["segments"] == 3 and m["validity_ok"] is True
    bad = tmp_path / "bad.toml"
    bad.write_text(sag.replace("segments = [1, 3]", "segments = 2.5"))
    assert cli_main(["run", str(bad), "--out", str(tmp_path / "o2")]) == 2
    with pytest.raises(ScenarioError, match=r"flexarm\.segments") as e:
        run_scenario(load_scenario(bad))
    assert e.value.key == "flexarm.segments" and str(bad) in str(e.value)


@pytest.mark.parametrize("segments", [1, 4])
def test_compiled_terms_and_rk4_equal_the_reference(segments: int) -> None:
    """The reduced kernel (point sums in each body's frame, U^T Q U) and the fused RK4 with
    preallocated work arrays and a Cholesky solve equal the point-by-point kernel with LAPACK's
    solve: B, H at random states, and 200 steps of a hard-driven arm."""
    arm = FlexArm("two_link_flexible", n_modes=2, gravity=(0.0, -9.81),
                  modal_damping_ratio=0.01)
    cf = ClosedFormArm(arm, segments)
    rng = np.random.default_rng(3)
    for _ in range(5):
        nu, nud = rng.normal(size=cf.n_nu) * 0.3, rng.normal(size=cf.n_nu) * 3.0
        B, H = (a.copy() for a in cf.terms(nu, nud))
        Br, Hr = cf.terms_reference(nu, nud)
        assert np.max(np.abs(B - Br)) <= CLOSED_FORM_REDUCED_KERNEL * np.max(np.abs(Br))
        assert np.max(np.abs(H - Hr)) <= CLOSED_FORM_REDUCED_KERNEL * np.max(np.abs(Hr))
    x = np.zeros(2 * cf.n_nu + 2)
    x[:2] = (0.3, -0.5)
    xr = x.copy()
    tau = np.array([2.0, 0.7])
    cf.rk4_step(x, 1e-4, tau, 200)
    cf.rk4_step_reference(xr, 1e-4, tau, 200)
    assert np.max(np.abs(x[:2 * cf.n_nu])) > 0.5  # moved
    assert np.max(np.abs(x - xr)) <= CLOSED_FORM_FUSED_RK4 * np.max(np.abs(xr))
