"""Peak resident memory of long ``s0-arm-swing`` runs (a 1000 s simulated
run at most 50 MB above a 10 s run; the test command checks the same bound at 100 s,
tests/test_partial_outputs.py).

Each duration runs ``flexdyn run`` (plots on, as shipped) in a fresh process that reports its
own peak RSS (``resource.getrusage(RUSAGE_SELF).ru_maxrss``); samples are streamed to disk
during the run and only a thinned copy (at most 20 000 rows) stays in memory for the plots.
Writes bench/results/memory.json (machine info, load, per duration: peak RSS [MB], wall time,
samples in timeseries.npz).

Run: .venv/bin/python bench/bench_memory.py [--durations 10 100 1000] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import tomli_w

from flexdyn.scenario.loader import load_scenario

ROOT = Path(__file__).resolve().parents[1]
BOUND_MB = 50.0


def peak_rss(duration: float, tmp: Path) -> dict:
    d = load_scenario("s0-arm-swing").data
    d["simulation"]["duration"] = duration
    path = tmp / f"swing-{duration:g}.toml"
    path.write_text(tomli_w.dumps(d))
    out = tmp / f"out-{duration:g}"
    code = ("import resource, sys; from flexdyn.cli import main; "
            f"rc = main(['run', {str(path)!r}, '--out', {str(out)!r}, '--no-progress']); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(rc)")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-P", "-c", code], cwd=tmp, capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"run of {duration:g} s failed: {proc.stderr[-2000:]}")
    with np.load(out / "timeseries.npz") as data:
        samples = int(data["main/t"].shape[0])
    return {"duration_s": duration, "peak_rss_mb": int(proc.stdout.split()[-1]) / 1024.0,
            "wall_s": wall, "samples": samples}


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--durations", type=float, nargs="+", default=[10.0, 100.0, 1000.0],
                    help="simulated durations [s]; the first is the reference")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "memory.json",
                    help="result JSON")
    args = ap.parse_args()
    doc = {"machine": {"platform": platform.platform(), "python": platform.python_version(),
                       "cpus": os.cpu_count()}, "load_average_start": os.getloadavg(),
           "bound_mb": BOUND_MB, "runs": []}
    with tempfile.TemporaryDirectory() as tmp:
        for duration in args.durations:
            row = peak_rss(duration, Path(tmp))
            doc["runs"].append(row)
            print(json.dumps(row), flush=True)
    ref = doc["runs"][0]["peak_rss_mb"]
    for row in doc["runs"]:
        row["above_reference_mb"] = row["peak_rss_mb"] - ref
        row["within_bound"] = row["above_reference_mb"] <= BOUND_MB
    doc["load_average_end"] = os.getloadavg()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    return doc


if __name__ == "__main__":
    main()
