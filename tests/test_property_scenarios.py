"""Property: no valid-looking scenario file makes ``flexdyn run`` end in a traceback.

Random files are the shipped ``s0-arm-swing`` with one to three mutations (a value replaced by a
random number, vector, string or boolean; a key deleted; an unknown key added; an ``[[inputs]]``
table of random profile keys added), run in-process through ``flexdyn.cli.main``. The exit
status must be 0 (ran), 1 (the simulation failed, e.g. diverged) or 2 (bad input, one line on
stderr), never an escaped exception. Simulated time is capped at 0.05 s and the step at >= 1e-4 s
(a tiny step is a run-time bound owned by the integrator settings, not this property); the
adaptive integrator is left out for the same reason (its step shrinks without bound on a
diverging state).
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import tempfile
import tomllib
from pathlib import Path
from typing import Any

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexdyn.cli import main
from flexdyn.scenario.format import INPUT, PROFILES
from flexdyn.scenario.loader import shipped_dir

TEMPLATE: dict[str, Any] = tomllib.loads((shipped_dir() / "s0-arm-swing.toml").read_text())
TEMPLATE["simulation"]["duration"] = 0.05
TEMPLATE["outputs"]["plots"] = False
MAX_DURATION = 0.05
MIN_DT = 1e-4


def _leaves(d: Any, path: tuple = ()) -> list[tuple]:
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out += _leaves(v, (*path, k))
    elif isinstance(d, list) and d and all(isinstance(x, dict) for x in d):
        for i, v in enumerate(d):
            out += _leaves(v, (*path, i))
    else:
        out.append(path)
    return out


LEAVES = _leaves(TEMPLATE)
TABLES = [(), ("scenario",), ("world",), ("robots", 0), ("simulation",), ("outputs",),
          ("robots", 0, "base")]

numbers = st.one_of(
    st.floats(min_value=-10.0, max_value=10.0),
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(min_value=-10**6, max_value=10**6),
    st.sampled_from([0, 1, -1, 0.0, 1e-3, 0.05, 1e300, -1e300, 5e-324, math.nan, math.inf]),
)
WORDS = ["rk4", "euler", "heun", "trapezoidal", "etd2", "adaptive", "ee", "link3", "base_link",
         "s0_arm", "s1_arm", "two_link_flexible", "ur5", "panda", "joint1", "joint3", "arm",
         "assembly", "object-space", "torque", "motion", "", "x/y.urdf", "nope"]
words = st.one_of(st.sampled_from(WORDS), st.text(max_size=6))
scalars = st.one_of(numbers, st.booleans(), words)
anything = st.one_of(scalars, st.lists(numbers, max_size=7), st.lists(scalars, max_size=4))


def like(v: Any) -> st.SearchStrategy:
    """Values of the same shape as the template's ``v`` (valid-looking), now and then anything."""
    if isinstance(v, bool):
        same = st.booleans()
    elif isinstance(v, int | float):
        same = numbers
    elif isinstance(v, str):
        same = st.one_of(st.just(v), words)
    elif isinstance(v, list):
        n = len(v)
        same = st.lists(numbers, min_size=max(n - 1, 0), max_size=n + 1)
    else:
        same = anything
    return st.one_of(same, same, same, same, same, anything)


# optional keys of the arm-kind tables, with values of their own shape
OPTIONAL = {
    ("simulation",): {"output_dt": numbers, "rtol": numbers, "atol": numbers,
                      "integrator": words},
    ("robots", 0): {"saturate_torques": st.booleans(),
                    "damping": st.one_of(numbers, st.lists(numbers, min_size=2, max_size=4)),
                    "locked_joints": st.lists(words, max_size=3), "ee_frame": words,
                    "v0": st.lists(numbers, min_size=2, max_size=4)},
    ("outputs",): {"frames": st.lists(words, max_size=3)},
    ("world",): {"gravity": st.lists(numbers, min_size=2, max_size=4)},
}


@st.composite
def input_tables(draw: Any) -> dict[str, Any]:
    profile = draw(st.sampled_from(sorted(PROFILES)))
    table: dict[str, Any] = {"robot": draw(st.sampled_from(["arm", "arm", "other"])),
                             "joint": draw(st.one_of(st.integers(-1, 4),
                                                     st.sampled_from(["joint1", "joint9"]))),
                             "kind": draw(st.sampled_from(["torque", "motion"])),
                             "profile": profile}
    for k in PROFILES[profile]:
        if draw(st.integers(0, 3)):
            vector = k in ("times", "values", "coeffs", "start", "end")
            n = 3 if k in ("start", "end") else draw(st.integers(0, 4))
            table[k] = draw(st.lists(numbers, min_size=n, max_size=n) if vector else numbers)
    if draw(st.integers(0, 5)) == 0:
        table[draw(st.sampled_from(sorted(INPUT)))] = draw(anything)
    return table


def _walk(d: Any, path: tuple) -> Any:
    for k in path:
        d = d[k]
    return d


@st.composite
def mutations(draw: Any) -> tuple:
    action = draw(st.sampled_from(["set"] * 6 + ["optional"] * 4 + ["input"] * 3
                                  + ["delete", "add"]))
    if action == "set":
        path = draw(st.sampled_from(LEAVES))
        return ("set", path, draw(like(_walk(TEMPLATE, path))))
    if action == "optional":
        table = draw(st.sampled_from(sorted(OPTIONAL)))
        key = draw(st.sampled_from(sorted(OPTIONAL[table])))
        return ("add", table, (key, draw(OPTIONAL[table][key])))
    if action == "input":
        return ("input", (), draw(input_tables()))
    if action == "delete":
        return ("delete", draw(st.sampled_from(LEAVES)), None)
    return ("add", draw(st.sampled_from(TABLES)),
            (draw(st.from_regex(r"[a-z_]{1,8}", fullmatch=True)), draw(anything)))


def _apply(data: dict[str, Any], mutations: list[tuple]) -> dict[str, Any]:
    data = copy.deepcopy(data)
    for action, path, arg in mutations:
        if action == "input":
            data.setdefault("inputs", []).append(arg)
            continue
        parent = _walk(data, path[:-1]) if action != "add" else _walk(data, path)
        if action == "set":
            parent[path[-1]] = arg
        elif action == "delete":
            parent.pop(path[-1], None)
        else:
            parent[arg[0]] = arg[1]
    return _bounded(data)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _bounded(data: dict[str, Any]) -> dict[str, Any]:
    """Cap the simulated time and the step (see the module docstring); an invalid value (wrong
    type, non-finite, non-positive) is left for the validator."""
    sim = data.get("simulation")
    if isinstance(sim, dict):
        if _is_number(sim.get("duration")) and sim["duration"] > MAX_DURATION:
            sim["duration"] = MAX_DURATION
        if _is_number(sim.get("dt")) and 0 < sim["dt"] < MIN_DT:
            sim["dt"] = MIN_DT
        if "dt" not in sim:
            sim["dt"] = 1e-3
        if _is_number(sim.get("output_dt")) and 0 < sim["output_dt"] < MIN_DT:
            sim["output_dt"] = MIN_DT
        if sim.get("integrator") == "adaptive":
            sim["integrator"] = "rk4"
    return data


@settings(max_examples=50, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.lists(mutations(), min_size=1, max_size=3))
def test_random_scenarios_never_end_in_a_traceback(mutations: list[tuple]) -> None:
    data = _apply(TEMPLATE, mutations)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "random.toml"
        path.write_text(tomli_w.dumps(data))
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(["run", str(path), "--out", str(Path(tmp) / "out"), "--no-progress"])
    text = err.getvalue()
    assert code in (0, 1, 2), (code, text)
    assert "Traceback" not in text, text
    if code == 2:
        assert len(text.strip().splitlines()) == 1 and str(path) in text, text
