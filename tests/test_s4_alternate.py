"""The alternate model (no inertial rigid-flexible coupling) in the ``flexarm`` kind and in
study S4's ``combinations``: its defining property (the joint-modal inertia blocks are zero,
so at rest and undeflected a joint torque gives no modal acceleration and the joint
accelerations are B_tt^-1 E tau), the compiled route against the assembly route
(:func:`flexdyn.flexarm.nu_accelerations`), the ``coupling`` key's named errors, and
``coupling_effect_m`` recomputed from the two runs of a case."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexdyn.errors import ScenarioError
from flexdyn.flexarm import FlexArm, nu_accelerations, read_skeleton
from flexdyn.flexarm.closed_form import ClosedFormArm
from flexdyn.runners.flexarm import alternate_closed_form_accelerations
from flexdyn.scenario.loader import load_scenario, loads_scenario
from flexdyn.scenario.runner import run_scenario
from flexdyn.studies.s4.runner import CASES
from tolerances import KERNEL_EQUIV_REL, S4_ALTERNATE_ROUTES_REL

SK = read_skeleton("two_link_flexible")


def _arms(flexible: list[int], gravity: tuple[float, float] | None):
    kw = {"method": "amm", "n_modes": 3, "gravity": gravity, "modal_damping_ratio": 0.01}
    return (ClosedFormArm(FlexArm(SK, flexible, **kw)),
            FlexArm(SK, flexible, coupling="alternate", **kw))


@pytest.mark.parametrize("flexible", [[1], [0, 1], [0]])
def test_alternate_accelerations_two_routes_and_defining_property(flexible) -> None:
    cf, alt = _arms(flexible, (0.0, -9.81))
    rng = np.random.default_rng(7)
    n, nj, nd = cf.n_nu, cf.nj, cf.nd
    nu = rng.normal(size=n) * 0.3
    nu[nj:] *= 0.01
    nud = rng.normal(size=n) * 0.5
    nud[nj:] *= 0.01
    tau = rng.normal(size=nj)
    a = alternate_closed_form_accelerations(cf, nu, nud, tau)
    q, v = alt.configure(nu, nud)
    ref = nu_accelerations(alt, q, v, tau)
    assert np.max(np.abs(a - ref)) <= KERNEL_EQUIV_REL * np.max(np.abs(ref))
    full = nu_accelerations(alt, q, v, tau, coupling="full")
    assert np.max(np.abs(full - ref)) > 0.01 * np.max(np.abs(ref))  # the models differ
    # at rest, undeflected, no gravity: the torque drives the joints only
    cf0, _ = _arms(flexible, None)
    z = np.zeros(n)
    z[:nj] = nu[:nj]
    a0 = alternate_closed_form_accelerations(cf0, z, np.zeros(n), tau)
    B = cf0.mass(z).copy()
    assert np.max(np.abs(a0[nj:nj + nd])) == 0.0
    np.testing.assert_allclose(a0[:nj], np.linalg.solve(B[:nj, :nj], cf0.E[:nj] @ tau),
                               rtol=1e-12)
    assert np.max(np.abs(cf0.accelerations(z, np.zeros(n), tau)[nj:nj + nd])) > 0.0


BASE = """
[scenario]
name = "alt"
kind = "flexarm"

[world]
gravity = [0.0, 0.0, -9.81]

[flexarm]
urdf = "two_link_flexible"
flexible = [1]
modes = 2
modal_damping_ratio = 0.01
coupling = "{coupling}"
model = "{model}"
segments = {segments}
analysis = "{analysis}"
{extra}
[[flexarm.torques]]
joint = 1
profile = "bang-bang"
amplitude = 0.3
width = 0.02

[simulation]
integrator = "rk4"
dt = 5e-4
duration = 0.04
output_dt = 1e-3
"""


def _scenario(coupling="alternate", model="closed_form", segments=1, analysis="dynamic",
              extra=""):
    return loads_scenario(BASE.format(coupling=coupling, model=model, segments=segments,
                                      analysis=analysis, extra=extra))


def test_closed_form_and_assembly_alternate_runs_agree() -> None:
    a = run_scenario(_scenario())["main"]
    b = run_scenario(_scenario(model="assembly"))["main"]
    for ch in ("theta", "delta"):
        scale = np.max(np.abs(b.channels[ch]))
        assert np.max(np.abs(a.channels[ch] - b.channels[ch])) <= S4_ALTERNATE_ROUTES_REL * scale
    full = run_scenario(_scenario(coupling="full"))["main"]
    assert np.max(np.abs(full.channels["delta"] - a.channels["delta"])) > 0.1 * np.max(
        np.abs(full.channels["delta"]))


@pytest.mark.parametrize("kw, key", [
    ({"coupling": "none"}, "flexarm.coupling"),
    ({"segments": 2}, "flexarm.segments"),
    ({"analysis": "frequencies", "extra": "[flexarm.frequencies]\n"
      "configurations = [{theta = [0.0, 0.0]}]\n"}, "flexarm.analysis"),
    ({"model": "assembly", "extra": "[base]\nkind = 'orbit'\nmass = 100.0\n"
      "inertia_axial = 10.0\ninertia_transverse = 10.0\ninertia_pitch = 10.0\n"
      "orbit_period = 5400.0\n"}, "base.kind"),
])
def test_coupling_key_named_errors(kw, key) -> None:
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        sc = _scenario(**kw)
        if kw.get("analysis") == "frequencies":
            # the torque table is refused for a frequency analysis first: drop it
            sc = sc.with_overrides({"flexarm.torques": []})
        run_scenario(sc)


def test_coupling_effect_is_the_tip_distance_between_the_two_runs(tmp_path: Path) -> None:
    assert "combinations/rigid_flexible_alternate" in CASES
    text = Path(load_scenario("two-link-bang-bang").path).read_text(encoding="utf-8")
    short = tmp_path / "short.toml"
    short.write_text(text.replace("duration = 1.5", "duration = 0.4"), encoding="utf-8")
    sc = load_scenario("s4").with_overrides({
        "s4.manoeuvre": str(short),
        "s4.cases": ["combinations/rigid_flexible", "combinations/rigid_flexible_alternate"]})
    runs = run_scenario(sc)
    full, alt = runs["combinations/rigid_flexible"], runs["combinations/rigid_flexible_alternate"]
    assert alt.metrics["coupling"] == "alternate" and alt.t[-1] == pytest.approx(0.4)
    d = np.hypot(full.channels["tip_x"] - alt.channels["tip_x"],
                 full.channels["tip_y"] - alt.channels["tip_y"])
    assert alt.metrics["coupling_effect_m"] == pytest.approx(float(np.max(d)), rel=1e-12)
    assert alt.metrics["coupling_effect_m"] > 1e-5  # the two models differ
    assert alt.metrics["full_tip_position_error_max_m"] == pytest.approx(
        full.metrics["tip_position_error_max_m"], rel=1e-12)
    # without the inertial coupling the torque barely bends link 2
    assert alt.metrics["tip_deflection_max_m"] < 0.1 * full.metrics["tip_deflection_max_m"]
