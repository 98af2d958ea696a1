"""Sweeps on a real dask.distributed LocalCluster (two worker processes on 127.0.0.1):
rows equal ``flexdyn run`` of the same points bit for bit; invalid / diverged / timeout rows; a
worker killed mid-sweep loses no finished row; Ctrl-C then ``--resume`` runs exactly the
missing points and refuses a changed sweep file; exit statuses; plots without rerunning."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from flexdyn.cli import main
from flexdyn.sweep.rows import read_rows
from flexdyn.sweep.runner import engine, run_sweep
from flexdyn.sweep.spec import loads_sweep
from flexdyn.sweep.task import run_point

# metrics that measure the machine, not the physics
TIMING = ("wall_time_s", "realtime_factor")

SWING = """
[sweep]
name = "swing"
scenario = "s0-arm-swing"
metrics = []
[sweep.fixed]
"simulation.duration" = {duration}
"outputs.plots" = false
[space]
kind = "list"
{points}
"""
OK_POINTS = """
[[points]]
"robots[name=arm].damping" = 0.0
[[points]]
"robots[name=arm].damping" = 0.4
"robots[name=arm].q0" = [0.3, -0.2, 0.1]
"""
# RK4 at 0.25 s on a whirling arm: the state overflows within a few steps
DIVERGING = """
[[points]]
"simulation.dt" = 0.25
"robots[name=arm].v0" = [300.0, -300.0, 300.0]
"""


def swing(tmp: Path, points: str, duration: float = 0.2, name: str = "swing.toml") -> Path:
    path = tmp / name
    path.write_text(SWING.format(duration=duration, points=points))
    return path


@pytest.fixture(scope="module")
def client():  # noqa: ANN201
    """The LocalCluster ``flexdyn sweep`` starts (two worker processes, one thread each), after
    one short s0-arm-swing point run in this process, as ``run_sweep``'s warm-up does: numba's
    cache then holds the kernels of every point the tests submit, so the workers load them
    instead of each compiling them on a cold cache (and this process runs ``flexdyn run`` and
    the timeout check on kernels already in memory)."""
    from flexdyn.sweep.runner import tasks_of

    spec = loads_sweep(SWING.format(duration=0.01, points=OK_POINTS), "warm.toml")
    assert run_point(tasks_of(spec, spec.points[:1], None)[0])["status"] == "ok"
    with engine(None, None, 2, None, True) as c:
        yield c


def _listening(pid: int) -> set[tuple[str, int]]:
    import psutil

    return {(c.laddr.ip, c.laddr.port) for c in psutil.Process(pid).net_connections("inet")
            if c.status == psutil.CONN_LISTEN}


def test_cluster_listens_on_loopback_with_two_processes(client) -> None:  # noqa: ANN001
    from urllib.parse import urlparse

    info = client.scheduler_info()
    assert client.scheduler.address.startswith("tcp://127.0.0.1:")
    assert len(info["workers"]) == 2
    assert all(a.startswith("tcp://127.0.0.1:") for a in info["workers"])
    assert all(w["nthreads"] == 1 for w in info["workers"].values())
    pids = client.run(os.getpid)
    assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()
    dash = urlparse(client.dashboard_link)
    assert dash.hostname == "127.0.0.1"
    # the sockets themselves: scheduler and dashboard (in this process) and every socket a
    # worker process listens on are bound to the loopback address
    ports = {int(urlparse(client.scheduler.address).port), int(dash.port)}
    here = {(ip, port) for ip, port in _listening(os.getpid()) if port in ports}
    assert {port for _, port in here} == ports and {ip for ip, _ in here} == {"127.0.0.1"}
    for pid in pids.values():
        socks = _listening(pid)
        assert socks and {ip for ip, _ in socks} == {"127.0.0.1"}, socks


def test_rows_equal_flexdyn_run_point_by_point(client, tmp_path: Path) -> None:  # noqa: ANN001
    path = swing(tmp_path, OK_POINTS + DIVERGING)
    run = run_sweep(path, tmp_path / "out", client=client, warm=False, progress=False)
    df = run.frame
    assert list(df["status"]) == ["ok", "ok", "diverged"]
    assert df["error"].iloc[2] == "SimulationDivergedError"
    assert len(set(df["worker"])) >= 1 and all(w.startswith("tcp://127.0.0.1:")
                                                for w in df["worker"])
    assert (df["compile_time_s"] >= 0).all() and (df["wall_time_s"] > 0).all()
    spec = loads_sweep(path.read_text(), str(path))
    base = spec.load_base()
    for i, point in enumerate(spec.points):
        f = tmp_path / f"point{i}.toml"
        f.write_text(base.with_overrides(point.overrides).to_toml())
        code = main(["run", str(f), "--out", str(tmp_path / f"run{i}"), "--no-progress"])
        assert code == (0 if i < 2 else 1)
        case = json.loads((tmp_path / f"run{i}" / "metrics.json").read_text())["cases"]["main"]
        row = df.iloc[i]
        assert row["status"] == case["status"]
        compared = [k for k in case if k not in (*TIMING, "status", "reason")]
        assert len(compared) >= 5
        for k in compared:
            got, want = row[f"main.{k}"], case[k]
            if want is None:
                assert got is None or got != got, k  # null (NaN in the DataFrame)
            else:
                assert got == want, (i, k, got, want)  # bit-identical


def test_negative_E_is_an_invalid_row_with_the_named_error(client, tmp_path: Path) -> None:  # noqa: ANN001
    path = tmp_path / "bad.toml"
    path.write_text("""
[sweep]
name = "bad-beam"
scenario = "s0-passive"
metrics = ["main.energy_balance_rel"]
[space]
kind = "list"
[[points]]
"beams[name=beam].E" = -71e9
""")
    df = run_sweep(path, tmp_path / "out", client=client, warm=False, progress=False).frame
    row = df.iloc[0]
    assert row["status"] == "invalid" and row["error"] == "ScenarioError"
    assert "beams[0].E: expected a value > 0, got -71000000000.0" in row["reason"]
    assert row["main.energy_balance_rel"] is None


def test_timeout_is_checked_between_chunks() -> None:
    spec = loads_sweep(SWING.format(duration=100.0, points=OK_POINTS), "t.toml")
    from flexdyn.sweep.runner import tasks_of

    task = tasks_of(spec, [spec.points[0]], timeout_s=0.3)[0]
    t0 = time.perf_counter()
    row = run_point(task)
    assert row["status"] == "timeout" and row["error"] == "RunTimeoutError"
    assert "--timeout 0.3 s" in row["reason"]
    # stopped at the first chunk after the budget, far from the 100 s of simulated time
    assert time.perf_counter() - t0 < 60.0


def test_killed_worker_loses_no_finished_row_and_its_point_is_retried(
        client, tmp_path: Path) -> None:  # noqa: ANN001
    """SIGKILL (what a nanny's memory kill amounts to) the worker running a point mid-sweep:
    the sweep completes, every row finished before the kill stays as it was, and the point is
    rescheduled once: ``ok`` when its second run finishes, ``lost`` when that worker is killed
    too (done here when the second run is caught in time)."""
    assert client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures) == 1
    points = "".join(f'[[points]]\n"robots[name=arm].damping" = {0.05 * k}\n'
                     for k in range(3))
    path = swing(tmp_path, points, duration=3.0)
    out = tmp_path / "out"
    seen: dict[str, object] = {"kills": []}

    def busy() -> dict[str, list[str]]:
        return {w: list(keys) for w, keys in client.processing().items() if keys}

    dead: set[str] = set()

    def kill(worker: str) -> bool:
        try:
            pid = client.run(os.getpid, workers=[worker])[worker]
        except (OSError, KeyError):  # the worker is gone already (CommClosedError is OSError)
            return False
        os.kill(pid, signal.SIGKILL)
        dead.add(worker)
        seen["kills"].append(pid)
        return True

    def killer() -> None:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and "key" not in seen:
            rows = read_rows(out)
            now = busy()
            if rows and now:
                seen["rows"] = rows
                worker, keys = next(iter(now.items()))
                if kill(worker):
                    seen["key"] = keys[0]
            time.sleep(0.02)
        pid = str(seen.get("key", "")).split("-")[2:3]
        while time.monotonic() < deadline:  # the point's second run: kill it too if caught
            if pid and pid[0] in {r["point_id"] for r in read_rows(out)}:
                return
            again = [w for w, keys in busy().items() if seen["key"] in keys and w not in dead]
            if again and kill(again[0]):
                return
            time.sleep(0.02)

    th = threading.Thread(target=killer)
    th.start()
    run = run_sweep(path, out, client=client, warm=False, progress=False)
    th.join()
    assert seen["kills"], "no worker was killed mid-sweep"
    print(f"worker kills: {len(seen['kills'])}")
    df = run.frame
    assert len(df) == 3 and set(df["status"]) <= {"ok", "lost"}
    killed = df[df["point_id"] == str(seen["key"]).split("-")[2]].iloc[0]
    if len(seen["kills"]) == 2:  # died twice: rescheduled once, then lost
        assert killed["status"] == "lost" and killed["error"] == "KilledWorker"
        assert "rescheduled once" in killed["reason"]
    else:  # died once: its second run finished
        assert killed["status"] == "ok"
    final = {r["point_id"]: r for r in read_rows(out)}
    for r in seen["rows"]:
        assert final[r["point_id"]] == r  # every row finished before the kill is still there
    # the nannies bring the killed workers back: the cluster keeps its two workers (a
    # replacement slower to start than Dask's lost-worker timeout would be given up for good)
    client.wait_for_workers(2, timeout=240)
    assert len(client.scheduler_info()["workers"]) == 2


def _wait_rows(folder: Path, n: int, proc: subprocess.Popen, limit: float = 240.0) -> None:
    deadline = time.monotonic() + limit
    while len(read_rows(folder)) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no rows arrived"
        time.sleep(0.05)


def test_interrupt_then_resume_runs_exactly_the_missing_points(client, tmp_path: Path,  # noqa: ANN001
                                                               capsys) -> None:  # noqa: ANN001
    """SIGINT to a ``flexdyn sweep`` process (connected to the test cluster), then
    ``--resume``: exactly the missing points run; a changed sweep file is refused (exit 2);
    one diverged row makes the exit status 1; ``--plot`` draws from the folder."""
    points = "".join(f'[[points]]\n"robots[name=arm].damping" = {0.1 * k}\n'
                     for k in range(6)) + DIVERGING
    path = swing(tmp_path, points, duration=1.0)
    out = tmp_path / "out"
    address = client.scheduler.address
    cmd = [sys.executable, "-P", "-m", "flexdyn.cli", "sweep", str(path), "--out", str(out),
           "--scheduler", address, "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    _wait_rows(out, 2, proc)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=240)
    assert proc.returncode == 130, stderr
    assert f"dask: scheduler {address}; dashboard http://127.0.0.1:" in stdout
    assert "--resume" in stderr
    first = read_rows(out)
    assert 2 <= len(first) < 7
    import pandas as pd

    assert len(pd.read_parquet(out / "results.parquet")) == len(first)
    # a changed sweep file is refused
    changed = tmp_path / "changed.toml"
    changed.write_text(path.read_text().replace("= 0.5", "= 0.55"))
    capsys.readouterr()
    assert main(["sweep", str(changed), "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexdyn: SweepFileError: ") and "changed" in err
    assert len(err.strip().splitlines()) == 1
    # resume: exactly the missing points; one diverged row, so the exit status is 1
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--scheduler", address,
                 "--no-progress"]) == 1
    lines = [json.loads(x) for x in (out / "rows.jsonl").read_text().splitlines()]
    ids = [r["point_id"] for r in lines]
    assert len(ids) == len(set(ids)) == 7  # nothing ran twice
    spec = loads_sweep(path.read_text(), str(path))
    done_first = {r["point_id"] for r in first}
    assert {r["point_id"] for r in lines if r["session"] == 2} == (
        {p.point_id for p in spec.points} - done_first)
    df = pd.read_parquet(out / "results.parquet")
    assert list(df["point_id"]) == [p.point_id for p in spec.points]
    assert list(df["status"]) == ["ok"] * 6 + ["diverged"]
    # plots from the folder, without rerunning
    assert main(["sweep", str(out), "--plot", "main.max_joint_torque_nm"]) == 0
    png = out / "plots" / "main.max_joint_torque_nm.png"
    assert png.is_file() and png.stat().st_size > 5000
    assert len(read_rows(out)) == 7


#: overrides that make one point of each shipped sweep a short run (the sweep's own grid and
#: metrics otherwise)
SHORT = {"s0-gains": {"s0_study.duration": 0.05, "s0_study.fast_duration": 0.05},
         "s1-payload": {"simulation.duration": 0.05},
         "beam-convergence": {}}


#: the test file that runs each shipped sweep's base scenario: a shipped-sweep check runs in
#: that file's xdist group (after its tests, on the same pytest-xdist worker), so the study's
#: kernels are in memory or in numba's cache by then and the check compiles nothing the suite
#: does not compile anyway
STUDY_TESTS = {"s0-gains": "tests/test_s0_study.py", "s1-payload": "tests/test_s1_study.py",
               "beam-convergence": "tests/test_flexarm_scenarios.py"}


def test_study_groups_are_test_files_that_run_the_studies() -> None:
    """The xdist groups the shipped-sweep checks (and the pickling check of
    test_sweep_spec.py) join are test files of this suite: a renamed file would leave the check
    to compile its study's kernels on its own."""
    from helpers import REPO

    for name in (*STUDY_TESTS.values(), "tests/test_s0_assembly_scenarios.py"):
        assert (REPO / name).is_file(), name


@pytest.fixture(scope="module")
def inprocess_client():  # noqa: ANN201
    """A Dask client on a cluster inside this process (one worker thread, ``inproc://``
    transport): a task runs on the kernels this process already holds."""
    from distributed import Client

    with Client(processes=False, n_workers=1, threads_per_worker=1,
                dashboard_address=None) as c:
        yield c


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xdist_group(STUDY_TESTS[n]))
                                  for n in sorted(SHORT)])
def test_shipped_sweep_runs_one_short_point(inprocess_client, tmp_path: Path,  # noqa: ANN001
                                            name: str) -> None:
    import dataclasses

    from flexdyn.sweep.spec import load_sweep

    spec = load_sweep(name)
    extra = SHORT[name]
    first = spec.points[0]
    short = dataclasses.replace(spec, fixed={**spec.fixed, **extra}, points=(
        dataclasses.replace(first, overrides={**first.overrides, **extra}),))
    base = spec.load_base()
    for point in spec.points:  # every point of the shipped grid is a valid scenario
        base.with_overrides(point.overrides)
    df = run_sweep(short, tmp_path / name, client=inprocess_client, warm=False,
                   progress=False).frame
    row = df.iloc[0]
    assert row["status"] == "ok", row["reason"]
    assert {c: row[c] for c in spec.columns} == first.params
    # (a settle time is null in a run this short, diverged_at_s when nothing diverged)
    wanted = [m for m in spec.metrics if not m.endswith(("settle_time_s", "diverged_at_s"))]
    assert all(row[m] is not None and row[m] == row[m] for m in wanted), row.to_dict()
    if not spec.metrics:  # every metric of every case
        assert sum(c.endswith(".energy_balance_rel") for c in df.columns) >= 1


def test_python_api_with_an_existing_client(client, tmp_path: Path) -> None:  # noqa: ANN001
    import flexdyn

    path = tmp_path / "grid.toml"
    path.write_text(SWING.format(duration=0.1, points="").replace('kind = "list"', """kind = "grid"
[[parameters]]
path = "robots[name=arm].damping"
name = "c"
values = [0.0, 0.3]
[[parameters]]
path = "robots[name=arm].q0"
name = "q0"
values = [[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]]
"""))
    df = flexdyn.sweep(path, tmp_path / "out", client=client, warm=False)
    assert len(df) == 4 and (df["status"] == "ok").all()
    assert client.status == "running"  # the caller's client is left open
    assert list(df["c"]) == [0.0, 0.0, 0.3, 0.3]
    table = df.assign(q0=df["q0"].map(tuple)).pivot(index="c", columns="q0",
                                                    values="main.max_joint_torque_nm")
    assert table.shape == (2, 2) and table.notna().all().all()
    import importlib.util

    if importlib.util.find_spec("xarray") is None:
        from flexdyn.errors import MissingExtraError

        with pytest.raises(MissingExtraError, match="xarray"):
            flexdyn.sweep(path, tmp_path / "out2", client=client, warm=False, dataset=True)


def test_plots_line_heat_map_and_scatter_matrix(tmp_path: Path) -> None:
    from flexdyn.sweep.plots import plot_metric
    from flexdyn.sweep.rows import MANIFEST, ROWS

    def folder(name: str, columns: list[str], rows: list[dict], space: str) -> Path:
        d = tmp_path / name
        d.mkdir()
        (d / MANIFEST).write_text(json.dumps({"name": name, "columns": columns, "space": space,
                                              "points": [r["point_id"] for r in rows]}))
        (d / ROWS).write_text("".join(json.dumps(r) + "\n" for r in rows))
        return d

    grid = [{"point_id": f"{i}{j}", "a": float(i), "b": 10.0 ** j, "m": i * j or None,
             "status": "ok" if i * j else "failed"} for i in range(3) for j in range(4)]
    for name, cols, space in (("line", ["a"], "zip"), ("heat", ["a", "b"], "grid"),
                              ("matrix", ["a", "b", "m2"], "random")):
        rows = [dict(r, m2=r["a"] + r["b"]) for r in grid] if name == "matrix" else grid
        png = plot_metric(folder(name, cols, rows, space), "m")
        assert png.is_file() and png.stat().st_size > 5000
    from flexdyn.errors import UsageError

    with pytest.raises(UsageError, match="expected one of the sweep's metrics"):
        plot_metric(tmp_path / "line", "nope")


def test_missing_extra_exits_2_naming_it(monkeypatch, capsys) -> None:  # noqa: ANN001
    import importlib.util

    from flexdyn.cli import main

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "distributed" else real(name, *a))
    assert main(["sweep", "s0-gains"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexdyn: MissingExtraError: flexdyn sweep needs the 'sweep' extra")
    assert 'pip install "flexdyn[sweep]"' in err


def test_workers_with_scheduler_is_usage_error(tmp_path: Path) -> None:
    from flexdyn.cli import main

    assert main(["sweep", "s0-gains", "--scheduler", "tcp://127.0.0.1:1", "--workers", "2",
                 "--out", str(tmp_path / "o")]) == 2


def test_sweep_help_stays_light(tmp_path: Path) -> None:
    probe = ("import sys\nfrom flexdyn.cli import main\ntry:\n    main(['sweep', '--help'])\n"
             "except SystemExit:\n    pass\nheavy = {'dask', 'distributed', 'pandas', 'numba', "
             "'scipy', 'pinocchio'} & {m.split('.')[0] for m in sys.modules}\n"
             "print(sorted(heavy))\n")
    out = subprocess.run([sys.executable, "-P", "-c", probe], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_progress_bar_counts_done_failed_running(client, tmp_path: Path, capsys) -> None:  # noqa: ANN001
    path = swing(tmp_path, OK_POINTS + DIVERGING, duration=0.05)
    run_sweep(path, tmp_path / "out", client=client, warm=False, progress=True)
    err = capsys.readouterr().err
    assert "3/3" in err and "done 2, failed 1, running 0" in err


def test_keep_outputs_writes_each_points_run_folder(client, tmp_path: Path) -> None:  # noqa: ANN001
    path = swing(tmp_path, OK_POINTS, duration=0.05)
    run = run_sweep(path, tmp_path / "out", client=client, warm=False, progress=False,
                    keep_outputs=True)
    for pid, torque in zip(run.frame["point_id"], run.frame["main.max_joint_torque_nm"],
                           strict=True):
        doc = json.loads((tmp_path / "out" / "points" / pid / "metrics.json").read_text())
        assert doc["cases"]["main"]["max_joint_torque_nm"] == torque
        assert (tmp_path / "out" / "points" / pid / "scenario.toml").is_file()
