"""Scenario grammar: key paths (parse, get, set), the merge rule of ``extends``, inheritance
chains (relative paths, cycles, unknown bases), the shipped S0 base file, UTF-8 decoding and
``Scenario.with_overrides``. Pure Python on small tables and files: no simulation runs."""

from __future__ import annotations

import copy
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from flexdyn.cli import main
from flexdyn.errors import (
    ExtendsCycleError,
    KeyPathError,
    ScenarioEncodingError,
    ScenarioError,
    UnknownBaseError,
)
from flexdyn.scenario.keypath import Step, format_path, get_path, merge, parse_path, set_path
from flexdyn.scenario.loader import (
    list_scenarios,
    load_scenario,
    loads_scenario,
    read_scenario_text,
    shipped_dir,
)

DOC = {
    "simulation": {"dt": 1e-3, "duration": 2.0},
    "world": {"gravity": [0.0, -9.81, 0.0]},
    "robots": [{"name": "left", "q0": [1.0, 2.0, 3.0], "base": {"xyz": [0.0, 0.0, 0.0]}},
               {"name": "right", "q0": [4.0, 5.0, 6.0], "base": {"xyz": [1.0, 0.0, 0.0]}}],
    "controllers": [{"robot": "left", "kp": 10.0}, {"robot": "right", "kp": 20.0}],
    "inputs": [],
}


# --- key paths --------------------------------------------------------------------------------

@pytest.mark.parametrize("path, steps", [
    ("a.b", (Step("a"), Step("b"))),
    ("t[3].k", (Step("t", (("index", 3),)), Step("k"))),
    ("t[name=left].k", (Step("t", (("match", ("name", "left")),)), Step("k"))),
    ("t[ name = 'left' ].k", (Step("t", (("match", ("name", "left")),)), Step("k"))),
    ('t[name="a.b[1]"]', (Step("t", (("match", ("name", "a.b[1]")),)),)),
    ("t[*].k", (Step("t", (("all", None),)), Step("k"))),
    ("m[1][*]", (Step("m", (("index", 1), ("all", None))),)),
    ("s0_study.Kp", (Step("s0_study"), Step("Kp"))),
])
def test_parse(path: str, steps: tuple) -> None:
    assert parse_path(path) == steps
    assert parse_path(format_path(steps)) == steps


@pytest.mark.parametrize("path, where", [
    ("", "non-empty"), ("a..b", "character 2"), (".a", "character 0"), ("a.", "character 2"),
    ("a[1", "closing"), ("a[-1]", "selector"), ("a[x]", "selector"), ("a[=1]", "selector"),
    ("a[name=]", "selector"), ("a b", "character 1"), ("a]b", "character 1"),
])
def test_parse_errors_name_path_and_expectation(path: str, where: str) -> None:
    with pytest.raises(KeyPathError) as err:
        parse_path(path)
    msg = str(err.value)
    assert repr(path) in msg and "expected" in msg and where in msg
    assert isinstance(err.value, ScenarioError) and isinstance(err.value, KeyError)
    assert err.value.path == path


def test_get() -> None:
    assert get_path(DOC, "simulation.duration") == 2.0
    assert get_path(DOC, "world.gravity[1]") == -9.81
    assert get_path(DOC, "robots[1].q0") == [4.0, 5.0, 6.0]
    assert get_path(DOC, "robots[name=left].q0[2]") == 3.0
    assert get_path(DOC, "robots[name=right].base.xyz") == [1.0, 0.0, 0.0]
    assert get_path(DOC, "controllers[robot=right].kp") == 20.0
    assert get_path(DOC, "robots[*].name") == ["left", "right"]
    assert get_path(DOC, "robots[*].q0[0]") == [1.0, 4.0]
    assert get_path(DOC, "inputs[*].robot") == []


@pytest.mark.parametrize("path, words", [
    ("simulation.duratio", ["simulation.duratio", "dt, duration"]),
    ("robots[2].q0", ["robots[2]", "0..1"]),
    ("inputs[0]", ["inputs[0]", "empty"]),
    ("robots[name=middle].q0", ["robots[name=middle]", "left, right", "0 matches"]),
    ("simulation.dt.x", ["simulation.dt", "a table"]),
    ("world[0]", ["world[0]", "an array"]),
    ("world.gravity[name=x]", ["gravity[name=x]", "array of tables"]),
])
def test_get_errors(path: str, words: list[str]) -> None:
    with pytest.raises(KeyPathError) as err:
        get_path(DOC, path)
    msg = str(err.value)
    assert repr(path) in msg and "expected" in msg
    for w in words:
        assert w in msg, (w, msg)


def test_duplicate_match_is_an_error() -> None:
    doc = {"t": [{"name": "a"}, {"name": "a"}]}
    with pytest.raises(KeyPathError, match="exactly one table with name = 'a'.*2 matches"):
        get_path(doc, "t[name=a]")


def test_set() -> None:
    doc = copy.deepcopy(DOC)
    set_path(doc, "simulation.duration", 0.5)
    set_path(doc, "robots[name=left].q0", [0.1, 0.2, 0.3])
    set_path(doc, "robots[1].q0[0]", -4.0)
    set_path(doc, "robots[*].damping", 0.2)          # missing last key: created
    set_path(doc, "outputs.extra.plots", False)      # missing tables: created
    value = [1.0, 2.0]
    set_path(doc, "robots[*].v0", value)
    value.append(3.0)                                # stored copies, not the caller's list
    assert doc["simulation"]["duration"] == 0.5
    assert doc["robots"][0]["q0"] == [0.1, 0.2, 0.3]
    assert doc["robots"][1]["q0"] == [-4.0, 5.0, 6.0]
    assert [r["damping"] for r in doc["robots"]] == [0.2, 0.2]
    assert doc["outputs"] == {"extra": {"plots": False}}
    assert doc["robots"][0]["v0"] == [1.0, 2.0] and doc["robots"][0]["v0"] is not \
        doc["robots"][1]["v0"]
    assert DOC["simulation"]["duration"] == 2.0      # module constant untouched (deep copy)


@pytest.mark.parametrize("path", ["inputs[*].kind", "robots[5].q0", "robots[name=x].q0",
                                  "simulation.dt.x", "robots[0].q0[3]"])
def test_set_errors(path: str) -> None:
    doc = copy.deepcopy(DOC)
    with pytest.raises(KeyPathError, match=re.escape(repr(path))):
        set_path(doc, path, 1.0)
    assert doc == DOC


# --- merge rule -------------------------------------------------------------------------------

def test_merge_rules() -> None:
    base = {"a": {"x": 1, "y": {"p": 1, "q": 2}}, "v": [1, 2, 3],
            "t": [{"name": "l", "k": 1, "m": [1]}, {"name": "r", "k": 2}],
            "u": [{"kind": "a", "k": 1}], "s": "base"}
    child = {"a": {"y": {"q": 20, "z": 3}}, "v": [9],
             "t": [{"name": "r", "k": 20}, {"name": "new", "k": 3}, {"name": "l", "m": [7, 8]}],
             "u": [{"kind": "b"}], "s": "child", "n": 5}
    keep_base, keep_child = copy.deepcopy(base), copy.deepcopy(child)
    out = merge(base, child)
    assert out["a"] == {"x": 1, "y": {"p": 1, "q": 20, "z": 3}}      # tables merge
    assert out["v"] == [9]                                             # plain arrays replace
    assert out["t"] == [{"name": "l", "k": 1, "m": [7, 8]},            # by name, at its place
                        {"name": "r", "k": 20}, {"name": "new", "k": 3}]  # new names appended
    assert out["u"] == [{"kind": "b"}]                                 # unnamed tables replace
    assert out["s"] == "child" and out["n"] == 5
    assert base == keep_base and child == keep_child                   # inputs untouched
    out["t"][0]["m"].append(0)
    assert base["t"][0]["m"] == [1]                                    # no shared objects


def test_merge_duplicate_names_is_an_error() -> None:
    with pytest.raises(ScenarioError, match=r"robots: expected unique names.*left"):
        merge({"robots": [{"name": "left"}]}, {"robots": [{"name": "left"}, {"name": "left"}]})


# --- extends ----------------------------------------------------------------------------------

BASE = """
[world]
gravity = [0.0, -9.81, 0.0]

[[robots]]
name = "arm"
urdf = "{urdf}"
ee_frame = "ee"
q0 = [0.0, 0.0, 0.0]
damping = 0.5

[simulation]
integrator = "rk4"
dt = 0.001
duration = 1.0
"""


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def test_extends_chain_relative_paths_and_complete_resolved_file(tmp_path: Path) -> None:
    """child -> ../bases/mid.toml -> base.toml (relative to each file); the URDF path written in
    the base is relative to the base; the resolved scenario has no extends and reloads equal."""
    urdf = (shipped_dir().parent / "urdf" / "s0_arm.urdf")
    if not urdf.is_file():
        import flexdyn.urdf

        urdf = Path(flexdyn.urdf.__file__).parent / "s0_arm.urdf"
    _write(tmp_path / "bases" / "s0_arm.urdf", urdf.read_text())
    _write(tmp_path / "bases" / "base.toml", BASE.format(urdf="s0_arm.urdf"))
    _write(tmp_path / "bases" / "mid.toml",
           'extends = "base.toml"\n[scenario]\nname = "mid"\n[simulation]\nduration = 2.0\n')
    child = _write(tmp_path / "runs" / "child.toml", (
        'extends = "../bases/mid.toml"\n[scenario]\nname = "child"\n'
        '[[robots]]\nname = "arm"\nq0 = [0.1, 0.2, 0.3]\n[simulation]\ndt = 5e-4\n'))
    sc = load_scenario(child)
    d = sc.data
    assert sc.name == "child" and "extends" not in d
    assert d["robots"][0]["urdf"] == str((tmp_path / "bases" / "s0_arm.urdf").resolve())
    assert d["robots"][0]["q0"] == [0.1, 0.2, 0.3] and d["robots"][0]["damping"] == 0.5
    assert (d["simulation"]["dt"], d["simulation"]["duration"]) == (5e-4, 2.0)
    assert d["world"]["gravity"] == [0.0, -9.81, 0.0]
    written = _write(tmp_path / "elsewhere" / "scenario.toml", sc.to_toml())
    assert "extends" not in tomllib.loads(written.read_text())
    assert load_scenario(written).data == d


def test_extends_shipped_name(tmp_path: Path) -> None:
    f = _write(tmp_path / "mine.toml", 'extends = "s0-passive"\n[scenario]\nname = "mine"\n'
               '[[beams]]\nname = "beam"\nmodes = 3\n[simulation]\nduration = 0.5\n')
    d = load_scenario(f).data
    ref = load_scenario("s0-passive").data
    assert d["beams"][0] == {**ref["beams"][0], "modes": 3}
    assert d["robots"] == ref["robots"] and d["attachments"] == ref["attachments"]
    assert d["simulation"] == {**ref["simulation"], "duration": 0.5}


def test_extends_cycle(tmp_path: Path) -> None:
    _write(tmp_path / "a.toml", 'extends = "b.toml"\n[scenario]\nname = "a"\n')
    _write(tmp_path / "b.toml", 'extends = "./a.toml"\n')
    _write(tmp_path / "self.toml", 'extends = "./self.toml"\n')
    with pytest.raises(ExtendsCycleError) as err:
        load_scenario(tmp_path / "a.toml")
    chain = err.value.chain
    assert [Path(c).name for c in chain] == ["a.toml", "b.toml", "a.toml"]
    assert "cycle" in str(err.value) and "b.toml" in str(err.value)
    with pytest.raises(ExtendsCycleError, match="self.toml -> .*self.toml"):
        load_scenario(tmp_path / "self.toml")


@pytest.mark.parametrize("ref, words", [
    ("no-such-scenario", ["no-such-scenario", "s0-passive", "_s0-system"]),
    ("missing.toml", ["missing.toml", "an existing scenario file"]),
    ("sub/none", ["sub/none", "an existing scenario file"]),
])
def test_extends_unknown_base(tmp_path: Path, ref: str, words: list[str]) -> None:
    f = _write(tmp_path / "c.toml", f'extends = "{ref}"\n')
    with pytest.raises(UnknownBaseError) as err:
        load_scenario(f)
    msg = str(err.value)
    assert str(f) in msg and "extends" in msg and err.value.key == "extends"
    for w in words:
        assert w in msg


def test_extends_with_duplicate_names_names_the_file(tmp_path: Path) -> None:
    f = _write(tmp_path / "dup.toml", 'extends = "s0-passive"\n[[robots]]\nname = "left"\n'
               '[[robots]]\nname = "left"\n')
    with pytest.raises(ScenarioError, match=r"dup.toml: extends 's0-passive': robots: expected "
                       r"unique names"):
        load_scenario(f)


def test_extends_not_a_string(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"extends: expected a shipped scenario name"):
        loads_scenario("extends = 3\n")


def test_unknown_base_through_the_cli(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    f = _write(tmp_path / "c.toml", 'extends = "s0-pasive"\n')
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "UnknownBaseError" in err[0] and "s0-pasive" in err[0]
    assert not out.exists()


# --- shipped files ----------------------------------------------------------------------------

S0_FILES = ("s0-passive", "s0-static", "s0-open-loop", "s0")
# S0's beam (Table 2 + the chosen section) and layout (bases, yaw, grips, IK seeds)
S0_NUMBERS = ("0.45", "0.68", "71e9", "2700", "rect:0.056x0.01", "-0.26", "1.956", "1.612",
              "0.345", "3.141592653589793", '"s0_arm"')


def _code_lines(path: Path) -> str:
    return "\n".join(line.split("#", 1)[0] for line in path.read_text().splitlines())


def test_s0_numbers_written_once() -> None:
    """Every S0 beam / layout number is in the base file only; the S0 files extend it."""
    base = shipped_dir() / "_s0-system.toml"
    assert "_s0-system" not in list_scenarios()
    base_code = _code_lines(base)
    for num in S0_NUMBERS:
        assert num in base_code, num
    for p in shipped_dir().glob("*.toml"):
        if p == base:
            continue
        code = _code_lines(p)
        if p.stem in S0_FILES:
            assert tomllib.loads(p.read_text())["extends"] in ("_s0-system", "s0-passive")
            for num in S0_NUMBERS:
                assert num not in code, (p.name, num)


def test_shipped_s0_files_resolve_to_the_base_numbers() -> None:
    base = tomllib.loads((shipped_dir() / "_s0-system.toml").read_text())
    for name in S0_FILES:
        d = load_scenario(name).data
        for i, r in enumerate(base["robots"]):
            got = d["robots"][i]
            assert {k: got[k] for k in ("name", "urdf", "base", "ee_frame")} == \
                {k: r[k] for k in ("name", "urdf", "base", "ee_frame")}
        assert d["world"] == base["world"]
        assert d["beams"][0]["length"] == base["beams"][0]["length"]
    assert load_scenario("s0").data["beams"][0]["modes"] == 4
    assert load_scenario("s0-static").data["analysis"]["kind"] == "static"
    assert load_scenario("s0-open-loop").data["object"]["mass"] == base["object"]["mass"]


def test_base_file_is_not_runnable(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(ScenarioError, match="base file.*runnable: .*s0-passive"):
        load_scenario("_s0-system")
    assert main(["list"]) == 0
    names = capsys.readouterr().out.split()
    assert "_s0-system" not in names and "s0-passive" in names


# --- encoding ---------------------------------------------------------------------------------

GOOD = ('[scenario]\nname = "enc"\ndescription = "Gr\u00fc\u00dfe \u03b8"\n'
        '[simulation]\nduration = 1.0\n')


@pytest.mark.parametrize("data, words", [
    (b"\xef\xbb\xbf" + GOOD.encode(), ["UTF-8 byte-order mark", "byte 0"]),
    (GOOD.encode("utf-16"), ["UTF-16-LE byte-order mark"]),
    (GOOD.encode("utf-16-be"), ["NUL byte at byte 0", "line 1"]),
    (b"\xff\xfe\x00\x00" + GOOD.encode("utf-32-le"), ["UTF-32-LE byte-order mark"]),
    (GOOD.replace("\u03b8", "").encode("latin-1"), ["byte 0xfc", "line 3"]),
])
def test_encoding_errors(tmp_path: Path, capsys: pytest.CaptureFixture, data: bytes,
                         words: list[str]) -> None:
    f = tmp_path / "enc.toml"
    f.write_bytes(data)
    with pytest.raises(ScenarioEncodingError) as err:
        read_scenario_text(f)
    msg = str(err.value)
    assert str(f) in msg and "expected UTF-8" in msg
    for w in words:
        assert w in msg, (w, msg)
    assert main(["run", str(f), "--out", str(tmp_path / "o")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "ScenarioEncodingError" in lines[0] and str(f) in lines[0]


def test_utf8_text_decodes(tmp_path: Path) -> None:
    f = tmp_path / "ok.toml"
    f.write_bytes(GOOD.encode())
    assert load_scenario(f).data["scenario"]["description"] == "Gr\u00fc\u00dfe \u03b8"


# --- overrides --------------------------------------------------------------------------------

def test_with_overrides_returns_a_new_validated_scenario() -> None:
    sc = load_scenario("s0-passive")
    before = copy.deepcopy(sc.data)
    q0 = np.array([1.9, -1.6, -0.3])
    new = sc.with_overrides({"simulation.duration": 1, "robots[name=left].q0": q0,
                             "beams[*].modes": 3, "robots[*].damping": 0.1})
    assert sc.data == before and sc.overrides == {}
    d = new.data
    assert d["simulation"]["duration"] == 1.0 and isinstance(d["simulation"]["duration"], float)
    assert d["robots"][0]["q0"] == [1.9, -1.6, -0.3] and d["robots"][1]["q0"] == \
        before["robots"][1]["q0"]
    assert d["beams"][0]["modes"] == 3 and [r["damping"] for r in d["robots"]] == [0.1, 0.1]
    assert new.overrides["robots[name=left].q0"] == [1.9, -1.6, -0.3]
    assert new.get("robots[name=left].q0") == [1.9, -1.6, -0.3]
    again = new.with_overrides({"simulation.dt": 1e-4})
    assert set(again.overrides) == {*new.overrides, "simulation.dt"}


@pytest.mark.parametrize("over, cls, words", [
    ({"simulation.duration": -1.0}, ScenarioError, ["simulation.duration", "a value > 0"]),
    ({"beams[name=beam].E": "big"}, ScenarioError, ["beams[0].E", "a number"]),
    ({"simulation.durations": 1.0}, ScenarioError, ["simulation.durations", "unknown key"]),
    ({"robots[name=middle].q0": [0.0]}, KeyPathError, ["robots[name=middle]", "left, right"]),
    ({"robots[": 1}, KeyPathError, ["robots[", "closing"]),
])
def test_with_overrides_errors(over: dict, cls: type, words: list[str]) -> None:
    sc = load_scenario("s0-passive")
    with pytest.raises(cls) as err:
        sc.with_overrides(over)
    msg = str(err.value)
    assert "s0-passive.toml (overrides)" in msg and "expected" in msg or "unknown key" in msg
    for w in words:
        assert w in msg, (w, msg)
