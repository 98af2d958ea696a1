"""meshcat visualisation of assemblies: scenes, playback, standalone HTML export and a
live viewer bound to 127.0.0.1. See :mod:`flexdyn.viz.scene`, :mod:`flexdyn.viz.export` and
:mod:`flexdyn.viz.server`."""

from flexdyn.viz.export import ExportInfo, export_html, inline_html, play, scene_and_result
from flexdyn.viz.scene import AssemblyScene, BeamDrawing, Obstacle, SceneStyle, load_run
from flexdyn.viz.server import HOST, LiveViewer

__all__ = ["HOST", "AssemblyScene", "BeamDrawing", "ExportInfo", "LiveViewer", "Obstacle",
           "SceneStyle", "export_html", "inline_html", "load_run", "play", "scene_and_result"]
