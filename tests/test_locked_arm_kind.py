"""The ``arm`` scenario kind honours locked joints: example-robot-data's panda (9 configuration
variables) runs with the fingers locked by default, q0 given for the 7 arm joints or for all 9
(the fingers where they are locked); any other length is a named error with the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from flexdyn.cli import main

ARM = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
TEXT = """
[scenario]
name = "panda-swing"
[[robots]]
name = "panda"
urdf = "panda"
q0 = {q0}
[simulation]
duration = 0.01
[outputs]
plots = false
"""


@pytest.mark.parametrize(("q0", "code"), [(ARM, 0), (ARM + [0.0, 0.0], 0), (ARM + [0.0], 2)],
                         ids=["arm-joints", "all-joints", "eight"])
def test_panda_q0_forms(tmp_path: Path, capsys, q0, code) -> None:  # noqa: ANN001
    path = tmp_path / "panda.toml"
    path.write_text(TEXT.format(q0=q0))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == code
    if code == 2:
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "robots[0].q0" in err[0] and "panda.toml" in err[0]
