"""The exported animation renders in a real browser (headless Chromium, the flags known to work
on this machine: PLATFORM-FACTS.md) and shows the robots and the beam: colour masks of their
distinct colours on the screenshot, against a render of the same scene emptied. The screenshot
is taken once the scene has loaded (its colours present), not after one fixed time."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from matplotlib.colors import rgb_to_hsv
from PIL import Image

from flexdyn.scenario.loader import load_scenario
from flexdyn.viz import LiveViewer, export_html
from flexdyn.viz.export import scene_and_result
from helpers import REPO, run_cli
from tolerances import VIZ_MIN_PIXELS

SCENARIO = "s0"  # the S0 study; its coupled case (arms + flexible beam) is drawn
CASE = "coupled_ctc"
DURATION_S = 0.05
ARTIFACTS = REPO / "tests" / "artifacts"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run",
                  "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--window-size=1024,768"]
# virtual-time budgets [ms] tried in turn until the scene has loaded (its colours are on the
# screenshot); the last one failing fails the test
BUDGETS_MS = (3000, 6000, 12000, 24000)
# hues [deg] of the s0_arm URDF materials (blue, orange, green links) and of the beam (magenta)
ROBOT_HUES = {"blue": 213.0, "orange": 28.0, "green": 134.0}
BEAM_HUE = 300.0


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (the README's test command installs it)")
        pytest.skip("chromium not installed (outside CI)")
    return exe


def screenshot(exe: str, html: Path, png: Path, budget_ms: int = BUDGETS_MS[0]) -> np.ndarray:
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run([exe, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                               f"--virtual-time-budget={budget_ms}", f"--screenshot={png}",
                               html.resolve().as_uri()],
                              capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0 and png.is_file(), proc.stderr[-2000:]
    return np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255.0


def scene_loaded(img: np.ndarray) -> bool:
    """The scene is drawn: the beam's and every robot colour's pixels are on the image."""
    return all(hue_mask(img, hue).sum() >= VIZ_MIN_PIXELS
               for hue in (BEAM_HUE, *ROBOT_HUES.values()))


def screenshot_loaded(exe: str, html: Path, png: Path) -> np.ndarray:
    """A screenshot taken once the scene has loaded: retried with longer virtual-time budgets
    (BUDGETS_MS) while its colours are missing; the last attempt is returned either way (the
    test's assertions then say what is missing)."""
    for budget in BUDGETS_MS:
        img = screenshot(exe, html, png, budget)
        if scene_loaded(img):
            break
    return img


def hue_mask(img: np.ndarray, hue: float, width: float = 15.0) -> np.ndarray:
    hsv = rgb_to_hsv(img)
    d = np.abs((hsv[..., 0] * 360.0 - hue + 180.0) % 360.0 - 180.0)
    return (d < width) & (hsv[..., 1] > 0.4) & (hsv[..., 2] > 0.2)


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    exe = chromium()
    tmp = tmp_path_factory.mktemp("browser")
    d = load_scenario(SCENARIO).data
    d["s0_study"]["duration"] = DURATION_S
    d["s0_study"]["cases"] = [CASE]
    d["outputs"]["plots"] = False
    (tmp / "short.toml").write_text(tomli_w.dumps(d))
    out = tmp / "run"
    proc = run_cli(["run", str(tmp / "short.toml"), "--out", str(out), "--no-progress"], cwd=tmp)
    assert proc.returncode == 0, proc.stderr
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    info = export_html(out, ARTIFACTS / f"{SCENARIO}.html", fps=30.0, time_scale=20.0, case=CASE)
    scene, _ = scene_and_result(out, case=CASE)
    with LiveViewer(lifetime=120.0) as viewer:  # the same scene, camera and background, emptied
        scene.draw(viewer.vis)
        viewer.vis["flexdyn"].delete()
        (tmp / "empty.html").write_text(viewer.vis.static_html())
    full = screenshot_loaded(exe, info.path, ARTIFACTS / f"{SCENARIO}.png")
    empty = screenshot(exe, tmp / "empty.html", ARTIFACTS / f"{SCENARIO}-empty.png")
    return info, full, empty


def test_export_is_small_and_standalone(renders):
    info, _, _ = renders
    text = info.path.read_text()
    assert info.bytes < 3e6 and len(info.frames) >= 10
    assert "http://" not in text.split("<script>")[0] and "<script src" not in text


def test_robots_and_beam_visible(renders):
    _, full, empty = renders
    assert full.shape == (768, 1024, 3)
    beam = hue_mask(full, BEAM_HUE)
    assert beam.sum() - hue_mask(empty, BEAM_HUE).sum() >= VIZ_MIN_PIXELS
    cols = {}
    for name, hue in ROBOT_HUES.items():
        m = hue_mask(full, hue)
        assert m.sum() - hue_mask(empty, hue).sum() >= VIZ_MIN_PIXELS, name
        cols[name] = np.nonzero(m.any(axis=0))[0]
    # two arms, one on each side of the beam: their blue links lie left and right of it
    bx = np.nonzero(beam.any(axis=0))[0]
    assert cols["blue"].min() < bx.min() and cols["blue"].max() > bx.max()
    # the beam is a long horizontal bar (held horizontally at the start), not a blob
    by = np.nonzero(beam.any(axis=1))[0]
    assert bx.max() - bx.min() > 5 * (by.max() - by.min() + 1)
