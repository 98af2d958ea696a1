"""Nothing lost: a run streams into DIR.partial-PID and survives SIGKILL and Ctrl-C; an earlier
good DIR stays whole until a run finishes; memory stays bounded on long runs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from flexdyn.cli import main
from flexdyn.scenario.loader import load_scenario
from flexdyn.sim.result import chunk_files, read_results
from tolerances import MEMORY_GROWTH_MB

CLI = [sys.executable, "-P", "-m", "flexdyn.cli"]


def _scenario(tmp: Path, name: str, duration: float, plots: bool = False) -> Path:
    d = load_scenario(name).data
    d["simulation"]["duration"] = duration
    d["outputs"]["plots"] = plots
    path = tmp / f"{name}-{duration:g}.toml"
    path.write_text(tomli_w.dumps(d))
    return path


def _default_sigint() -> None:
    # a shell without job control starts background jobs with SIGINT ignored, and a child
    # would inherit that: the run gets Python's own Ctrl-C handling whatever started pytest
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(tmp: Path, scenario: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([*CLI, "run", str(scenario), "--out", str(out), "--no-progress"],
                            cwd=tmp, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)


def _first_chunk(proc: subprocess.Popen, out: Path, timeout: float = 240.0) -> Path:
    """The partial folder once its first chunk is on disk."""
    partial = out.with_name(f"{out.name}.partial-{proc.pid}")
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if partial.is_dir() and any(chunk_files(p) for p in (partial / "chunks").glob("*")):
            return partial
        if proc.poll() is not None:
            pytest.fail(f"the run ended before streaming a chunk: {proc.communicate()}")
        time.sleep(0.1)
    proc.kill()
    pytest.fail("no chunk appeared")


def test_sigkill_leaves_a_readable_partial_folder(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    """SIGKILL 3 s after the first chunk: the partial folder stays, with metrics.json status
    running, chunks numpy.load reads (more than one: flushed every 2 s) and that
    ``flexdyn view`` replays."""
    out = tmp_path / "run"
    proc = _start(tmp_path, _scenario(tmp_path, "s0-passive", 1000.0), out)
    partial = _first_chunk(proc, out)
    time.sleep(3.0)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists() and partial.is_dir()
    assert json.loads((partial / "metrics.json").read_text())["status"] == "running"
    files = chunk_files(partial / "chunks" / "main")
    assert len(files) >= 2
    t = []
    for f in files:
        with np.load(f) as data:
            assert {"t", "q", "v"} <= set(data.files)
            t.append(data["t"])
    t = np.concatenate(t)
    assert np.all(np.diff(t) > 0) and t[0] == 0.0
    results = read_results(partial)
    assert len(results["main"].t) == len(t)
    capsys.readouterr()
    assert main(["view", str(partial), "--lifetime", "5"]) == 0  # returns: non-blocking
    shown = capsys.readouterr().out
    assert "viewer: http://127.0.0.1:" in shown and "(main)" in shown
    pid = int(shown.split("server pid ")[1].split()[0])
    try:
        os.kill(pid, signal.SIGTERM)
    except ProcessLookupError:
        pass


def test_ctrl_c_writes_interrupted_and_keeps_dir_whole_until_then(tmp_path: Path) -> None:
    """A good DIR from an earlier run (with its PNGs) is untouched while a new run into it
    streams; SIGINT then gives exit 130, status interrupted with the samples computed so far,
    and none of the earlier files (no stale PNGs)."""
    out = tmp_path / "run"
    out.mkdir()  # an earlier run's folder (its files stand for any earlier outputs)
    (out / "metrics.json").write_text('{"scenario": "s0-arm-swing", "status": "ok"}')
    (out / "main_joints.png").write_bytes(b"\x89PNG earlier plot")
    (out / "timeseries.npz").write_bytes(b"earlier")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = _start(tmp_path, _scenario(tmp_path, "s0-arm-swing", 1000.0), out)
    _first_chunk(proc, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] == "interrupted"
    case = doc["cases"]["main"]
    assert case["status"] == "interrupted" and case["t_end_s"] > 0.0
    assert not list(out.glob("*.png")) and not (out / "chunks").exists()
    with np.load(out / "timeseries.npz") as data:
        assert data["main/t"][-1] == pytest.approx(case["t_end_s"])
    assert not list(tmp_path.glob("run.partial-*")) and not list(tmp_path.glob("run.old-*"))


def _peak_rss_mb(tmp: Path, duration: float) -> float:
    path = _scenario(tmp, "s0-arm-swing", duration, plots=True)
    code = ("import resource, sys; from flexdyn.cli import main; "
            f"rc = main(['run', {str(path)!r}, '--out', {str(tmp / f'o{duration:g}')!r}, "
            "'--no-progress']); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); sys.exit(rc)")
    proc = subprocess.run([sys.executable, "-P", "-c", code], cwd=tmp, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return int(proc.stdout.strip().splitlines()[-1]) / 1024.0  # Linux: kB


def test_peak_memory_of_a_long_run_is_bounded(tmp_path: Path) -> None:
    """Peak resident memory of a 100 s s0-arm-swing run (1e5 samples of 32 values) at most
    MEMORY_GROWTH_MB above that of a 10 s run; the 1000 s figure is in bench/bench_memory.py."""
    short = _peak_rss_mb(tmp_path, 10.0)
    long = _peak_rss_mb(tmp_path, 100.0)
    assert long - short <= MEMORY_GROWTH_MB, (short, long)
    with np.load(tmp_path / "o100" / "timeseries.npz") as data:
        assert data["main/t"].shape == (100_001,)  # every sample kept on disk
