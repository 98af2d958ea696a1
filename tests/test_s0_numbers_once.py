"""S0's beam and layout numbers are written once: in the base scenario file
``flexdyn/scenarios/_s0-system.toml``. Every shipped S0 (and S3) scenario extends it, no other
shipped scenario file and no module under ``flexdyn/`` or ``control/`` outside the S0 study
writes them as values (numeric literals of the code; comments and docstrings may quote them),
and the study's plant set-up reads them from the base file."""

from __future__ import annotations

import io
import math
import tokenize
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from helpers import REPO

BASE = "_s0-system"
SCENARIOS = REPO / "flexdyn" / "scenarios"
# S0 Table 2's beam mass [kg] and length [m], the layout's base ordinate [m] and the beam
# section's width [m] (the section string "rect:0.056x0.01")
NUMBERS = {0.68, 0.45, 0.26, 0.056}
SECTION = "0.056x0.01"
S0_FILES = ("s0", "s0-passive", "s0-static", "s0-open-loop", "s3")


def _toml(name: str) -> dict[str, Any]:
    return tomllib.loads((SCENARIOS / f"{name}.toml").read_text(encoding="utf-8"))


def _values(x: Any, path: str = "") -> Iterator[tuple[str, Any]]:
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _values(v, f"{path}.{k}" if path else k)
    elif isinstance(x, list):
        for i, v in enumerate(x):
            yield from _values(v, f"{path}[{i}]")
    else:
        yield path, x


def _is_s0_value(v: Any) -> bool:
    if isinstance(v, bool):
        return False
    if isinstance(v, int | float):
        return abs(float(v)) in NUMBERS
    return isinstance(v, str) and SECTION in v


def test_shipped_s0_files_extend_the_base() -> None:
    for name in S0_FILES:
        chain, cur = [name], name
        while "extends" in (d := _toml(cur)):
            cur = d["extends"]
            chain.append(cur)
        assert chain[-1] == BASE, f"{name}.toml: expected to extend {BASE}, chain {chain}"


def test_no_other_scenario_file_repeats_the_numbers() -> None:
    base = dict(_values(_toml(BASE)))
    assert any(_is_s0_value(v) for v in base.values())  # the check can see them
    found = [(p.name, k, v) for p in sorted(SCENARIOS.glob("*.toml")) if p.stem != BASE
             for k, v in _values(tomllib.loads(p.read_text(encoding="utf-8")))
             if _is_s0_value(v)]
    assert found == []


def _literals(path: Path) -> Iterator[tuple[int, str]]:
    """(line, token) of the numeric literals and the S0 section string in a Python file."""
    tokens = tokenize.generate_tokens(io.StringIO(path.read_text(encoding="utf-8")).readline)
    for tok in tokens:
        if tok.type == tokenize.NUMBER:
            try:
                value = abs(float(tok.string))
            except ValueError:  # complex or other literal forms
                continue
            if any(math.isclose(value, n, rel_tol=0.0, abs_tol=1e-15) for n in NUMBERS):
                yield tok.start[0], tok.string
        elif tok.type == tokenize.STRING and SECTION in tok.string and '"""' not in tok.string:
            yield tok.start[0], tok.string


def test_no_module_outside_the_s0_study_repeats_them() -> None:
    study = REPO / "flexdyn" / "studies" / "s0"
    files = [p for root in (REPO / "flexdyn", REPO / "control") for p in sorted(root.rglob("*.py"))
             if study not in p.parents]
    assert len(files) > 50
    # tokenize only the files whose text holds one of the numbers at all (fast pre-filter)
    needles = ("0.68", "0.45", "0.26", "0.056", ".68", ".45", ".26", ".056")
    suspects = [p for p in files if any(n in p.read_text(encoding="utf-8") for n in needles)]
    found = [(str(p.relative_to(REPO)), line, tok) for p in suspects
             for line, tok in _literals(p)]
    assert found == []


def test_the_study_reads_them_from_the_base_file() -> None:
    from flexdyn.studies.s0.model import S0_BEAM_LENGTH, S0_BEAM_MASS, S0_LAYOUT

    d = _toml(BASE)
    assert (S0_BEAM_MASS, S0_BEAM_LENGTH) == (d["object"]["mass"], d["object"]["length"])
    assert S0_BEAM_LENGTH == d["beams"][0]["length"]
    assert S0_LAYOUT.bases == tuple((r["base"]["xyz"][0], r["base"]["xyz"][1],
                                     r["base"]["rpy"][2]) for r in d["robots"])
    # and the study's module holds no copy of its own
    study = REPO / "flexdyn" / "studies" / "s0" / "model.py"
    assert list(_literals(study)) == []
