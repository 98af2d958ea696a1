"""The documented bench commands produce their JSON (smoke runs with --quick into a temp dir;
performance targets live in bench/results, not in timed tests)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import REPO


@pytest.mark.parametrize("script", ["bench_rigid.py", "bench_beam_bases.py", "bench_floating.py",
                                    "bench_regressor.py"])
def test_bench_script_writes_json(script: str, tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, str(REPO / "bench" / script), "--quick", "--out",
                           str(out)], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    assert doc  # a non-empty JSON document
    text = json.dumps(doc)
    assert "cpu" in text  # machine information recorded beside the numbers


def test_committed_results_cover_what_the_issues_ask() -> None:
    """Rigid terms for the S0 arm and UR5; basis builds for 1..20 modes and 4..256 elements;
    floating-frame terms for modes 1..20."""
    res = REPO / "bench" / "results"
    rigid = json.dumps(json.loads((res / "rigid.json").read_text()))
    for key in ("s0_arm", "ur5", "mass_matrix", "coriolis_matrix", "gravity", "frame_jacobian",
                "frame_bias_acceleration", "forward_dynamics"):
        assert key in rigid, key
    bases = json.loads((res / "beam_bases.json").read_text())
    assert {str(n) for n in (1, 20)} <= set(map(str, bases["amm_build_s"]))
    assert {str(n) for n in (4, 256)} <= set(map(str, bases["fem_build_s"]))
    floating = json.dumps(json.loads((res / "floating.json").read_text()))
    for key in ("mass_matrix", "bias", "forward_dynamics", "point_jacobian"):
        assert key in floating, key
