"""ruff runs with the test command: the repository is lint-clean under pyproject.toml's rules
(including PLC2701: no private name imported from another module)."""

from __future__ import annotations

import subprocess
import sys

from helpers import REPO


def test_ruff_clean() -> None:
    out = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(REPO)],
                         cwd=REPO, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
