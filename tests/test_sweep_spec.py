"""Sweep files (flexdyn.sweep.spec): every space, seeds, point ids, named errors; and the model
objects a task could be tempted to carry pickle (pickle and cloudpickle) into equal models.
No Dask cluster here (tests/test_sweep.py runs them)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from scipy.stats import qmc

from flexdyn.errors import FlexdynError, NothingRandomError, SweepFileError
from flexdyn.sweep.spec import load_sweep, loads_sweep, point_id, shipped_sweeps

BASE = """
[sweep]
name = "t"
scenario = "s0-arm-swing"
metrics = ["main.energy_balance_rel"]
[sweep.fixed]
"simulation.duration" = 0.01
"""


def spec(text: str):  # noqa: ANN201
    return loads_sweep(BASE + text, file="t.toml")


def test_grid_is_the_product_first_parameter_slowest() -> None:
    s = spec("""
[[parameters]]
path = "robots[name=arm].damping"
name = "c"
values = [0.0, 0.5]
[[parameters]]
path = "simulation.dt"
range = [1e-4, 1e-2]
num = 3
scale = "log"
""")
    got = [(p.params["c"], p.params["simulation.dt"]) for p in s.points]
    dts = np.geomspace(1e-4, 1e-2, 3)
    assert got == [(c, float(d)) for c in (0.0, 0.5) for d in dts]
    assert s.columns == ("c", "simulation.dt")
    assert s.points[0].overrides == {"simulation.duration": 0.01,
                                     "robots[name=arm].damping": 0.0,
                                     "simulation.dt": float(dts[0])}


def test_zip_list_and_mismatched_zip() -> None:
    s = spec("""
[space]
kind = "zip"
[[parameters]]
path = "robots[0].damping"
values = [0.1, 0.2]
[[parameters]]
path = "simulation.dt"
values = [1e-3, 2e-3]
""")
    assert [tuple(p.params.values()) for p in s.points] == [(0.1, 1e-3), (0.2, 2e-3)]
    s = spec("""
[space]
kind = "list"
[[points]]
"robots[0].damping" = 0.3
[[points]]
"simulation.dt" = 5e-4
""")
    assert [p.params for p in s.points] == [{"robots[0].damping": 0.3},
                                             {"simulation.dt": 5e-4}]
    assert s.columns == ("robots[0].damping", "simulation.dt")
    with pytest.raises(SweepFileError, match="equal lengths") as e:
        spec("""
[space]
kind = "zip"
[[parameters]]
path = "robots[0].damping"
values = [0.1, 0.2]
[[parameters]]
path = "simulation.dt"
values = [1e-3]
""")
    assert e.value.file == "t.toml" and e.value.key == "parameters"


def test_random_samples_follow_numpy_generator_with_the_seed() -> None:
    text = """
[space]
kind = "random"
samples = 5
seed = 7
[[parameters]]
path = "robots[0].damping"
name = "u"
distribution = "uniform"
range = [0.0, 2.0]
[[parameters]]
path = "simulation.dt"
name = "n"
distribution = "normal"
mean = 1e-3
std = 1e-5
[[parameters]]
path = "simulation.duration"
name = "l"
distribution = "log-uniform"
range = [0.01, 1.0]
"""
    s = spec(text)
    rng = np.random.default_rng(7)
    u, n = rng.uniform(0.0, 2.0, 5), rng.normal(1e-3, 1e-5, 5)
    lg = np.exp(rng.uniform(np.log(0.01), np.log(1.0), 5))
    assert [p.params["u"] for p in s.points] == list(u)
    assert [p.params["n"] for p in s.points] == list(n)
    assert [p.params["l"] for p in s.points] == list(lg)
    assert [p.point_id for p in spec(text).points] == [p.point_id for p in s.points]


def test_sobol_maps_scipy_sequence_onto_ranges() -> None:
    s = spec("""
[space]
kind = "sobol"
samples = 8
seed = 3
[[parameters]]
path = "robots[0].damping"
name = "c"
range = [0.0, 1.0]
[[parameters]]
path = "simulation.dt"
name = "dt"
range = [1e-4, 1e-2]
scale = "log"
""")
    u = qmc.Sobol(d=2, scramble=True, seed=3).random(8)
    assert np.array_equal([p.params["c"] for p in s.points], u[:, 0])
    assert np.allclose([p.params["dt"] for p in s.points], 10.0 ** (-4 + 2 * u[:, 1]),
                       rtol=1e-15, atol=0)


def test_point_id_hashes_overrides_and_seed_only() -> None:
    a = point_id({"x": 1.0, "y": [1, 2]}, None)
    assert a == point_id({"y": [1, 2], "x": 1.0}, None)
    assert a != point_id({"x": 1.0, "y": [1, 2]}, 0)
    assert a != point_id({"x": 1.5, "y": [1, 2]}, None)
    assert len(a) == 16


def test_repetitions_on_a_scenario_without_randomness_is_named() -> None:
    with pytest.raises(NothingRandomError, match="repetitions") as e:
        loads_sweep(BASE.replace('metrics', 'repetitions = 3\nmetrics') + """
[[parameters]]
path = "simulation.dt"
values = [1e-3]
""", file="t.toml")
    assert e.value.key == "sweep.repetitions" and e.value.got == 3
    assert isinstance(e.value, SweepFileError)


def test_repetitions_set_the_kind_seed_on_a_random_scenario() -> None:
    s = loads_sweep("""
[sweep]
name = "noise"
scenario = "s3"
repetitions = 3
[sweep.fixed]
"s3.cases" = ["adaptive_position_only_noisy"]
[[parameters]]
path = "s3.lam"
values = [10.0, 20.0]
""", file="n.toml")
    assert [(p.params["s3.lam"], p.seed) for p in s.points] == [
        (lam, r) for lam in (10.0, 20.0) for r in range(3)]
    assert all(p.overrides["s3.noise_seed"] == p.seed for p in s.points)
    assert len({p.point_id for p in s.points}) == 6


@pytest.mark.parametrize(("extra", "key"), [
    ("[space]\nkind = 'cube'\n", "space.kind"),
    ("[[parameters]]\npath = 'simulation.dt'\nvalues = [1e-3]\nspread = 1\n",
     "parameters[0].spread"),
    ("[[parameters]]\npath = 'simulation..dt'\nvalues = [1e-3]\n", "parameters[0].path"),
    ("[[parameters]]\npath = 'simulation.dt'\n", "parameters[0].values"),
    ("[space]\nkind = 'random'\nsamples = 4\nseed = 1\n[[parameters]]\n"
     "path = 'simulation.dt'\ndistribution = 'beta'\n", "parameters[0].distribution"),
    ("[space]\nkind = 'sobol'\nsamples = 4\n[[parameters]]\npath = 'simulation.dt'\n"
     "range = [1e-4, 1e-3]\n", "space.seed"),
])
def test_bad_sweep_file_names_file_and_key(extra: str, key: str) -> None:
    with pytest.raises(SweepFileError) as e:
        spec(extra)
    assert e.value.key == key and e.value.file == "t.toml"
    assert str(e.value).startswith(f"t.toml: {key}: expected")


def test_shipped_sweeps_load() -> None:
    assert shipped_sweeps() == ["beam-convergence", "s0-gains", "s1-payload"]
    sizes = {name: len(load_sweep(name).points) for name in shipped_sweeps()}
    assert sizes == {"beam-convergence": 20, "s0-gains": 25, "s1-payload": 12}
    s = load_sweep("s0-gains")
    base = s.load_base()
    pt = base.with_overrides(s.points[-1].overrides)
    assert pt.data["s0_study"]["Kp"] == [100000.0] * 3


# -- pickling of model objects ------------------------------------------------------------------
def _roundtrip(obj: object) -> list[object]:
    import cloudpickle

    return [pickle.loads(pickle.dumps(obj)), cloudpickle.loads(cloudpickle.dumps(obj))]


def test_arm_model_pickles_into_an_equal_model() -> None:
    from flexdyn.rigid import arm as A
    from flexdyn.rigid.robots import load_arm

    arm = load_arm("s0_arm", base=((0.1, -0.2, 0.0), (0.0, 0.0, 0.3)), gravity=(0, -9.81, 0))
    q = np.array([0.3, -0.4, 0.5])
    v = np.array([0.1, 0.2, -0.3])
    M, h = A.mass_matrix(arm, arm.create_data(), q), A.nle(arm, arm.create_data(), q, v)
    for copy in _roundtrip(arm):
        assert copy.name == arm.name and copy.frame_names == arm.frame_names
        d = copy.create_data()
        assert np.array_equal(A.mass_matrix(copy, d, q), M)
        assert np.array_equal(A.nle(copy, d, q, v), h)
        assert not copy.gravity.flags.writeable
        with pytest.raises(AttributeError):
            copy.name = "x"


# in the xdist group of the file that runs s0-passive in-process (after its tests): the beam and
# assembly kernels evaluated here are in memory or in numba's cache by then, not compiled again
@pytest.mark.xdist_group("tests/test_s0_assembly_scenarios.py")
def test_beam_and_assembly_models_pickle() -> None:
    from flexdyn.runners.assembly import build_assembly
    from flexdyn.scenario.loader import load_scenario

    sc = load_scenario("s0-passive")
    asm, q0, info = build_assembly(sc)
    fb = info["beams"]["beam"]
    qb = np.zeros(fb.nq)
    qb[3:] = 1e-3
    Mb = fb.mass_matrix(fb.create_data(), qb).copy()
    v0 = np.zeros(asm.nv)
    terms = [b.terms(q0[asm.slices[b.name]], v0[asm.slices[b.name]], ()) for b in asm.bodies]
    for beam, a in zip(_roundtrip(fb), _roundtrip(asm), strict=True):
        assert np.array_equal(beam.mass_matrix(beam.create_data(), qb), Mb)
        for b, (M, h, _) in zip(a.bodies, terms, strict=True):
            M2, h2, _ = b.terms(q0[a.slices[b.name]], v0[a.slices[b.name]], ())
            assert np.array_equal(M2, M) and np.array_equal(h2, h)


def test_errors_stay_named_through_pickle() -> None:
    exc = SweepFileError("f: k: expected 1, got 2", file="f", key="k", expected=1, got=2)
    back = pickle.loads(pickle.dumps(exc))
    assert isinstance(back, FlexdynError) and str(back) == str(exc)
