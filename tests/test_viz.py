"""Scenes of assemblies (flexdyn.viz): the drawn beams are the model's deflected beams, the
animation carries them frame by frame, and the live viewer listens on 127.0.0.1 only."""

from __future__ import annotations

import re
import socket
import subprocess
import sys
import urllib.request

import numpy as np
import psutil
import pytest
import tomli_w

from flexdyn.errors import NonPhysicalError, ScenarioError, ShapeError
from flexdyn.runners.assembly import build_assembly3d
from flexdyn.scenario.loader import load_scenario, loads_scenario
from flexdyn.scenario.runner import run_scenario, write_outputs
from flexdyn.viz import AssemblyScene, BeamDrawing, LiveViewer, Obstacle, SceneStyle, load_run
from flexdyn.viz.export import scene_and_result
from tolerances import VIZ_GEOMETRY_M

SCENARIO = "s0-passive"
DURATION_S = 0.05


def short(name: str, duration: float) -> object:
    d = load_scenario(name).data
    d["simulation"]["duration"] = duration
    d["outputs"]["plots"] = False
    return loads_scenario(tomli_w.dumps(d))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    sc = short(SCENARIO, DURATION_S)
    results = run_scenario(sc, progress=False)
    out = tmp_path_factory.mktemp("viz_run")
    write_outputs(out, sc, results)
    return out


@pytest.fixture(scope="module")
def scene_result(run_dir):
    return scene_and_result(run_dir, SceneStyle(segments=40))


def beam_q(scene, name, q):
    return np.asarray(q)[scene._beam_q[name]]


def test_drawn_beam_matches_point_pose_planar(scene_result, rng):
    """Stations of the drawing = FloatingBeam.point_pose at the same s, for the recorded
    configurations and for strongly deformed ones (random modal coordinates, 1e-2 m)."""
    scene, res = scene_result
    (name, bd), = scene.beams.items()
    body, data = bd.body, bd.body.create_data()
    qs = [res["q"][k] for k in (0, len(res.t) // 2, -1)]
    for _ in range(3):
        q = np.array(res["q"][-1])
        q[scene._beam_q[name]][3:] = 0.0
        qb = q[scene._beam_q[name]]
        qb[3:] = rng.normal(size=body.n) * 1e-2 / np.abs(body.basis.shapes(bd.s, "v")).max()
        q[scene._beam_q[name]] = qb
        qs.append(q)
    for q in qs:
        qb = beam_q(scene, name, q)
        drawn = scene.beam_points(name, q)
        model = np.array([body.point_pose(data, qb, float(s)) for s in bd.s])
        assert np.max(np.abs(drawn[:, :2] - model[:, :2])) < VIZ_GEOMETRY_M
        assert np.all(drawn[:, 2] == 0.0)
    # the random shapes are far from straight: the check above is not about a straight line
    chord = scene.beam_points(name, qs[-1])
    assert np.max(np.abs(np.cross(chord[-1] - chord[0], chord - chord[0])[:, 2])) > 1e-3


def test_drawn_beam_matches_recorded_deflection(scene_result):
    """At every frame of the animation, the drawn shape in the chord frame equals the run's own
    ``beam/deflection`` channel (41 stations), and the animation's segment tracks sit at the
    mid points of FloatingBeam.point_pose of their end stations at the frame's time."""
    scene, res = scene_result
    (name, bd), = scene.beams.items()
    body, data = bd.body, bd.body.create_data()
    anim, idx = scene.animation(res, fps=30.0, time_scale=20.0)
    assert len(idx) >= 10 and np.all(np.diff(idx) > 0)
    defl = res[f"{name}/deflection"]
    assert np.max(np.abs(defl)) > 1e-6  # the beam does deflect in this run
    for frame, i in enumerate(idx):
        q = res["q"][i]
        qb = beam_q(scene, name, q)
        c, s = np.cos(qb[2]), np.sin(qb[2])
        local = (scene.beam_points(name, q)[:, :2] - qb[:2]) @ np.array([[c, -s], [s, c]])
        assert np.max(np.abs(local[:, 1] - defl[i])) < VIZ_GEOMETRY_M
        for k in (0, bd.segments // 2, bd.segments - 1):
            clip = anim.clips[next(p for p in anim.clips
                                   if str(p.lower()).endswith(f"beams/{name}/seg{k:03d}"))]
            track = clip.tracks["position"]
            j = track.frames.index(frame)
            p0 = body.point_pose(data, qb, float(bd.s[k]))[:2]
            p1 = body.point_pose(data, qb, float(bd.s[k + 1]))[:2]
            assert np.max(np.abs(np.array(track.values[j][:2]) - 0.5 * (p0 + p1))) < VIZ_GEOMETRY_M


def test_drawn_beam_matches_point_pose_spatial(rng):
    """The 3-D tube of dual-arm-3d-beam: stations = FloatingBeam3D.point_pose translations;
    the exaggerated drawing is the model at c * eta; segment y axes follow the section."""
    sc = load_scenario("dual-arm-3d-beam")
    asm, q0, info = build_assembly3d(sc)
    (name, body), = info["beams"].items()
    data = body.create_data()
    qb = np.array(q0[asm.qslices[name]])
    qb[7:] = rng.normal(size=body.n) * 1e-3
    for c in (1.0, 25.0):
        bd = BeamDrawing(body, 24, c, "tube:0.012x0.009")
        qm = qb.copy()
        qm[7:] *= c
        model = np.array([body.point_pose(data, qm, float(s)).translation for s in bd.s])
        drawn = bd.points(qb)
        assert np.max(np.abs(drawn - model)) < VIZ_GEOMETRY_M
        T = bd.segment_transforms(qb)
        assert np.max(np.abs(T[:, :3, 3] - 0.5 * (model[1:] + model[:-1]))) < VIZ_GEOMETRY_M
        R = T[:, :3, :3]
        assert np.max(np.abs(np.einsum("kji,kjl->kil", R, R) - np.eye(3))) < 1e-12
    assert np.max(np.abs(drawn - bd.points(np.r_[qb[:7], 0 * qb[7:]]))) > 1e-3


def test_frames_subsampled_and_traces(scene_result):
    scene, res = scene_result
    idx = scene.frame_indices(res.t, fps=30.0, time_scale=1.0)
    # 0.05 s at 30 frames per second of real time: frames at 0 and 1/30 s
    assert list(res.t[idx]) == pytest.approx([0.0, 1.0 / 30.0], abs=1.1e-3)
    idx = scene.frame_indices(res.t, fps=30.0, time_scale=1000.0, max_frames=20)
    assert len(idx) == 20 and idx[0] == 0 and idx[-1] == len(res.t) - 1
    with pytest.raises(NonPhysicalError):
        scene.frame_indices(res.t, fps=0.0)
    ee = scene.ee_positions(res["q"][:3])
    for rb in scene.robots:
        pose = scene.asm.by_name[rb.name].point_pose(res["q"][1][scene.asm.slices[rb.name]], "ee")
        assert np.max(np.abs(ee[rb.name][1][:2] - pose[:2])) < VIZ_GEOMETRY_M


def test_bad_inputs_raise_named_errors(tmp_path, scene_result):
    scene, _ = scene_result
    with pytest.raises(ScenarioError, match="timeseries.npz|scenario.toml"):
        load_run(tmp_path)
    with pytest.raises(ScenarioError, match="assembly"):
        AssemblyScene(load_scenario("s0-open-loop"))
    with pytest.raises(NonPhysicalError, match="segments"):
        SceneStyle(segments=1)
    with pytest.raises(ShapeError, match="expected shape"):
        scene.beam_points("beam", np.zeros(3))
    with pytest.raises(NonPhysicalError, match="shape"):
        scene.add_obstacle(Obstacle("o", "cone", (1.0,)))
    with pytest.raises(ShapeError, match="3 positive sizes"):
        scene.add_obstacle(Obstacle("o", "box", (1.0, 2.0)))
    scene.add_obstacle(Obstacle("table", "box", (1.0, 0.5, 0.02)))
    assert "table" in scene.obstacles


def _listening(pid: int) -> list[tuple[str, int]]:
    conns = psutil.Process(pid).net_connections(kind="inet")
    return [(c.laddr.ip, c.laddr.port) for c in conns if c.status == psutil.CONN_LISTEN]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _other_address() -> str | None:
    for addrs in psutil.net_if_addrs().values():
        for a in addrs:
            if a.family == socket.AF_INET and not a.address.startswith("127."):
                return a.address
    return None


def _check_loopback_only(pid: int, port: int, url: str) -> None:
    socks = _listening(pid)
    assert (("127.0.0.1", port) in socks), socks
    assert all(ip == "127.0.0.1" for ip, _ in socks), socks  # web AND zmq sockets
    with urllib.request.urlopen(url, timeout=5) as r:
        assert r.status == 200 and b"meshcat" in r.read().lower()
    other = _other_address()
    if other is not None:
        with pytest.raises(OSError), socket.create_connection((other, port), timeout=2):
            pass


def test_live_viewer_bound_to_loopback_only(scene_result):
    scene, res = scene_result
    port = _free_port()
    with LiveViewer(port=port, lifetime=60.0) as viewer:
        assert viewer.url == f"http://127.0.0.1:{port}/static/"
        scene.draw(viewer.vis, res)
        scene.display(viewer.vis, res["q"][-1])
        _check_loopback_only(viewer.pid, port, viewer.url)
        html = viewer.vis.static_html()
        assert html.count("handle_command_bytearray") > 50  # embedded scene commands
    assert not psutil.pid_exists(viewer.pid) or psutil.Process(viewer.pid).status() == "zombie"


def test_view_command_returns_and_serves(run_dir):
    """`flexdyn view DIR` (via the module's own entry point) prints the URL and the server pid,
    returns, and leaves a server that answers on 127.0.0.1 only."""
    port = _free_port()
    proc = subprocess.run([sys.executable, "-P", "-m", "flexdyn.cli.view", "view", str(run_dir),
                           "--port", str(port), "--lifetime", "60", "--time-scale", "10"],
                          capture_output=True, text=True, timeout=120, cwd=run_dir)
    assert proc.returncode == 0, proc.stderr
    url = re.search(r"viewer: (\S+)", proc.stdout).group(1)
    pid = int(re.search(r"server pid (\d+)", proc.stdout).group(1))
    try:
        assert url == f"http://127.0.0.1:{port}/static/"
        assert re.search(r"\b2 frames|\b\d+ frames", proc.stdout)
        _check_loopback_only(pid, port, url)
    finally:
        psutil.Process(pid).terminate()
    bad = subprocess.run([sys.executable, "-P", "-m", "flexdyn.cli.view", "view",
                          str(run_dir / "nope")],
                         capture_output=True, text=True, timeout=120, cwd=run_dir)
    assert bad.returncode == 2 and "ScenarioError" in bad.stderr
