"""A plain install works: ``pip install .`` (no extras, pip's real resolver, the machine's pip
configuration and cache) into a fresh virtual environment completes, and ``flexdyn run s0`` then
runs without any optional dependency group (by default on a file that extends ``s0`` with
``[s0_study] duration`` shortened, the study's command-line short form; ``--duration 0``: the
shipped run). The fresh environment's numba cache is cold: the run's ``compile_time_s`` is the
first-run compilation.

The source tree (without ``.git``, virtual environments and build products) is copied to a
temporary directory first, so the build leaves nothing in the checkout. Records the time of
each step, the number of distributions and the size of the environment, which optional
extras' modules are importable (none should be, except Pillow, which matplotlib itself
requires), and the run's exit status and metrics status. Writes bench/results/install.json
(machine info, load average at start and end).

Run: .venv/bin/python bench/bench_install.py [--scenario s0] [--duration 1.0] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IGNORE = shutil.ignore_patterns(".git", ".venv*", "build", "dist", "*.egg-info", "__pycache__",
                                "flexdyn-out", "artifacts", ".pytest_cache", ".ruff_cache")


def timed(cmd: list[str], cwd: Path, env: dict[str, str] | None = None
          ) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env)
    return proc, time.perf_counter() - t0


def tree_size_mb(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file() and not f.is_symlink()
               ) / 2**20


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="s0", help="shipped scenario to run")
    ap.add_argument("--duration", type=float, default=1.0,
                    help="[s0_study] duration of the run [s] (0: the shipped scenario as is)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "install.json",
                    help="result JSON")
    args = ap.parse_args()
    doc: dict = {"machine": {"platform": platform.platform(),
                             "python": platform.python_version(), "cpus": os.cpu_count()},
                 "load_average_start": os.getloadavg(), "scenario": args.scenario,
                 "s0_study_duration_s": args.duration or None}
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        src, venv = tmp / "src", tmp / "venv"
        shutil.copytree(ROOT, src, ignore=IGNORE)
        proc, doc["venv_s"] = timed(["python3", "-m", "venv", str(venv)], tmp)
        if proc.returncode:
            raise SystemExit(f"python3 -m venv failed: {proc.stderr[-2000:]}")
        py = str(venv / "bin" / "python")
        proc, doc["pip_install_s"] = timed([py, "-m", "pip", "install", "-q", str(src)], tmp)
        doc["pip_install_rc"] = proc.returncode
        if proc.returncode:
            doc["pip_install_stderr"] = proc.stderr[-4000:]
        else:
            listing = subprocess.run([py, "-m", "pip", "list", "--format=json"], cwd=tmp,
                                     capture_output=True, text=True, check=True)
            doc["distributions"] = len(json.loads(listing.stdout))
            doc["venv_size_mb"] = round(tree_size_mb(venv), 1)
            probe = ("import json; from flexdyn.extras import EXTRAS, missing; "
                     "print(json.dumps({e: sorted(set(EXTRAS[e]) - set(missing(e))) "
                     "for e in EXTRAS}))")
            pr = subprocess.run([py, "-P", "-c", probe], cwd=tmp, capture_output=True,
                                text=True)
            doc["extra_modules_present"] = (json.loads(pr.stdout) if pr.returncode == 0
                                            else pr.stderr[-2000:])
            out = tmp / "run-out"
            target = args.scenario
            if args.duration:
                target = str(tmp / "short.toml")
                Path(target).write_text(f'extends = "{args.scenario}"\n[s0_study]\n'
                                        f"duration = {args.duration!r}\n")
            env = {k: v for k, v in os.environ.items() if k != "FLEXDYN_FAST"}
            proc, doc["run_s"] = timed([str(venv / "bin" / "flexdyn"), "run", target,
                                        "--out", str(out), "--no-progress"], tmp, env)
            doc["run_rc"] = proc.returncode
            if proc.returncode:
                doc["run_stderr"] = proc.stderr[-4000:]
            metrics = out / "metrics.json"
            if metrics.is_file():
                m = json.loads(metrics.read_text())
                doc["run_status"] = m.get("status")
                doc["run_record"] = m.get("run")
    doc["ok"] = doc.get("pip_install_rc") == 0 and doc.get("run_rc") == 0
    doc["load_average_end"] = os.getloadavg()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(json.dumps(doc, indent=2))
    return doc


if __name__ == "__main__":
    main()
