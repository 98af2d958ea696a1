"""Playback of a result in a meshcat viewer and export of a standalone HTML animation.

``export_html`` draws the scene in a private loopback server (:class:`LiveViewer`), loads the
animation (``repetitions=1``: meshcat 0.3.2 never plays with 0) and writes ``vis.static_html()``:
one self-contained file (three.js viewer, geometry and animation) that plays offline. Frames are
the result's samples taken at ``fps`` frames per second of playback (``time_scale`` > 1 plays in
slow motion), at most ``max_frames`` of them, which keeps the file small.
"""

from __future__ import annotations

import html as _html
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import meshcat
import numpy as np

from flexdyn.errors import OutputError, ScenarioError, ShapeError, UnknownFrameError
from flexdyn.scenario.loader import Scenario, load_scenario
from flexdyn.sim.result import SimulationResult, read_results
from flexdyn.viz.scene import COUPLED_CASES, AssemblyScene, SceneStyle
from flexdyn.viz.server import LiveViewer

__all__ = ["ExportInfo", "export_html", "play", "inline_html", "scene_and_result",
           "load_saved_run", "main_case"]

Source = str | Path | tuple[Scenario, SimulationResult] | tuple[AssemblyScene, SimulationResult]


@dataclass(frozen=True)
class ExportInfo:
    """What :func:`export_html` wrote: ``path``, ``bytes``, ``frames`` (sample indices used),
    ``fps``, ``duration_s`` (playback time).

    Parameters
    ----------
    path : Path
        The written file.
    bytes : int
        Its size.
    frames : ndarray of int
        Sample indices used as frames.
    fps : float
        Playback frames per second.
    duration_s : float
        Playback time [s].
    """

    path: Path
    bytes: int
    frames: np.ndarray
    fps: float
    duration_s: float


def main_case(cases: Any) -> str | None:
    """The case drawn by default: ``main``, else a study's main (coupled) case, else the
    only case; None when that is ambiguous."""
    names = list(cases)
    for c in COUPLED_CASES:
        if c in names:
            return c
    return names[0] if len(names) == 1 else None


def load_saved_run(out_dir: str | Path, case: str | None = None
                   ) -> tuple[Scenario, SimulationResult, str]:
    """(resolved scenario, result, case name) of a saved ``flexdyn run`` folder: a finished
    one (``timeseries.npz``) or a partial one (``DIR.partial-PID``: the chunks streamed so
    far). ``case`` None: :func:`main_case`. Errors name the folder or file: no such run,
    a corrupt ``timeseries.npz`` (:class:`~flexdyn.errors.CorruptOutputError`), an unknown
    case (the valid ones listed)."""
    out = Path(out_dir)
    if not (out / "scenario.toml").is_file():
        raise ScenarioError(f"{out}: expected a flexdyn run directory with scenario.toml, got "
                            "none", file=str(out / "scenario.toml"), key=None,
                            expected="scenario.toml", got=None)
    results = read_results(out)
    if not results:
        raise ScenarioError(f"{out}: expected a flexdyn run directory with timeseries.npz (or "
                            "the chunks of a partial run), got none",
                            file=str(out / "timeseries.npz"), key=None,
                            expected="timeseries.npz", got=None)
    name = main_case(results) if case is None else case
    if name not in results:
        raise UnknownFrameError(f"{out}: --case: expected one of {', '.join(sorted(results))}, "
                                f"got {case!r}", frame=case, valid=sorted(results))
    return load_scenario(out / "scenario.toml"), results[name], name


def scene_and_result(source: Source, style: SceneStyle | None = None, case: str | None = None
                     ) -> tuple[AssemblyScene, SimulationResult]:
    """The scene and result of a saved run directory (finished or partial; ``case`` None:
    its main case, :func:`main_case`), of a (scenario, result) pair, or of a (scene, result)
    pair (a scene built in Python, :meth:`AssemblyScene.from_assembly`; ``style`` is then the
    scene's own).

    Parameters
    ----------
    source : str or Path or tuple
        A run directory of ``flexdyn run`` (finished or ``DIR.partial-PID``), a
        ``(Scenario, SimulationResult)`` pair or an ``(AssemblyScene, SimulationResult)`` pair.
    style : SceneStyle, optional
        Drawing options.
    case : str, optional
        Case of a run directory (None: its main case).
    """
    if isinstance(source, tuple):
        if len(source) != 2 or not isinstance(source[1], SimulationResult):
            raise ShapeError("source: expected a run directory or (Scenario, SimulationResult), "
                             f"got a tuple of {len(source)}", name="source",
                             expected="(Scenario, SimulationResult)", got=len(source))
        if isinstance(source[0], AssemblyScene):
            return source
        scenario, result = source
    else:
        scenario, result, _ = load_saved_run(source, case)
    return AssemblyScene(scenario, style), result


def play(vis: meshcat.Visualizer, scene: AssemblyScene, result: SimulationResult,
         fps: float = 30.0, time_scale: float = 1.0, max_frames: int = 300) -> np.ndarray:
    """Draw ``scene`` with the traces of ``result`` into ``vis`` and start its animation;
    returns the sample indices used as frames.

    Parameters
    ----------
    vis : meshcat.Visualizer
        The viewer.
    scene : AssemblyScene
        The scene of the result's scenario.
    result : SimulationResult
        The run to animate.
    fps : float
        Playback frames per second.
    time_scale : float
        Slow-motion factor (result time runs this many times slower).
    max_frames : int
        Largest number of frames.
    """
    scene.draw(vis, result)
    anim, idx = scene.animation(result, fps, time_scale, max_frames)
    vis.set_animation(anim, play=True, repetitions=1)
    return idx


def static_html(source: Source, fps: float = 30.0, time_scale: float = 1.0,
                max_frames: int = 150, style: SceneStyle | None = None,
                case: str | None = None, animate: bool = True) -> tuple[str, np.ndarray]:
    """(standalone HTML text, frame sample indices) of a run (see :func:`export_html`)."""
    scene, result = scene_and_result(source, style, case)
    with LiveViewer(lifetime=600.0) as viewer:
        if animate:
            idx = play(viewer.vis, scene, result, fps, time_scale, max_frames)
        else:
            scene.draw(viewer.vis, result)
            idx = np.zeros(1, dtype=int)
        text = viewer.vis.static_html()
    return text, idx


def export_html(source: Source, path: str | Path, fps: float = 30.0, time_scale: float = 1.0,
                max_frames: int = 150, style: SceneStyle | None = None,
                case: str | None = None) -> ExportInfo:
    """Write the animation of a run (directory of ``flexdyn run`` or (scenario, result)) as a
    standalone HTML file at ``path``.

    Parameters
    ----------
    source : str or Path or tuple
        A run directory of ``flexdyn run`` (finished or ``DIR.partial-PID``) or a
        ``(Scenario, SimulationResult)`` pair.
    path : str or Path
        Output file (folders created).
    fps : float
        Playback frames per second.
    time_scale : float
        Slow-motion factor (result time runs this many times slower).
    max_frames : int
        Largest number of frames.
    style : SceneStyle, optional
        Drawing options.
    case : str, optional
        Case of a run directory (None: its main case).
    """
    text, idx = static_html(source, fps, time_scale, max_frames, style, case)
    out = Path(path)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"--html {out}: expected a writable file, got {exc}", path=str(out),
                          expected="a writable file", got=str(exc)) from exc
    return ExportInfo(path=out, bytes=out.stat().st_size, frames=idx, fps=float(fps),
                      duration_s=(len(idx) - 1) / float(fps))


def inline_html(source: Source, height: int = 420, **kwargs: object) -> str:
    """An ``<iframe srcdoc=...>`` of the standalone animation, for notebooks
    (``IPython.display.HTML(inline_html(...))``): needs no server once rendered.

    Parameters
    ----------
    source : str or Path or tuple
        A run directory of ``flexdyn run`` (finished or ``DIR.partial-PID``) or a
        ``(Scenario, SimulationResult)`` pair.
    height : int
        Height of the frame [px].
    **kwargs
        ``fps``, ``time_scale``, ``max_frames``, ``style``, ``case`` as for
        :func:`export_html`.
    """
    text, _ = static_html(source, **kwargs)  # type: ignore[arg-type]
    return (f'<div style="width: 100%; height: {int(height)}px"><iframe srcdoc="'
            f'{_html.escape(text, quote=True)}" style="width: 100%; height: 100%; border: none">'
            '</iframe></div>')
