"""Repeatability of the tests that were flaky or platform-dependent, outside
the test command: each is run ``--repeat`` times (default 10) in a fresh pytest process, and
the passes, failures and durations are recorded.

* ``tests/test_browser.py`` (headless Chromium screenshot of the exported animation; the
  screenshot is taken once the scene has loaded);
* ``tests/test_s1_study.py::test_link_fast_lqr_damps_the_link_vibration`` (closed-loop
  eigenvalues selected by mode identity, MAC, instead of a frequency band).

Writes bench/results/reliability.json (machine info, load average, per test: runs, passed,
failed, durations, the tail of the output of failed runs).

Run: .venv/bin/python bench/bench_reliability.py [--repeat N] [--only SUBSTRING] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ("tests/test_browser.py",
         "tests/test_s1_study.py::test_link_fast_lqr_damps_the_link_vibration")


def run_once(nodeid: str) -> tuple[bool, float, str]:
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           nodeid], cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    return proc.returncode == 0, wall, (proc.stdout + proc.stderr)[-3000:]


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=10, help="runs per test (default 10)")
    ap.add_argument("--only", default=None, help="run only the tests whose id contains this")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "reliability.json",
                    help="result JSON")
    args = ap.parse_args()
    doc = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                       "cpus": os.cpu_count()},
           "load_average_start": os.getloadavg(), "repeat": args.repeat, "tests": {}}
    for nodeid in TESTS:
        if args.only and args.only not in nodeid:
            continue
        rows = [run_once(nodeid) for _ in range(args.repeat)]
        doc["tests"][nodeid] = {
            "runs": len(rows), "passed": sum(ok for ok, _, _ in rows),
            "failed": sum(not ok for ok, _, _ in rows),
            "durations_s": [round(w, 2) for _, w, _ in rows],
            "failures": [tail for ok, _, tail in rows if not ok]}
        print(f"{nodeid}: {doc['tests'][nodeid]['passed']}/{len(rows)} passed", flush=True)
    doc["load_average_end"] = os.getloadavg()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    return doc


if __name__ == "__main__":
    main()
