"""``flexdyn view DIR``: replay a saved run in the live viewer (127.0.0.1), and the ``--html``
export used by ``flexdyn run``.

By default ``view`` starts a detached loopback server, loads the scene and its animation, prints
the URL and the server's process id, and returns (the server keeps serving the scene to any
browser that opens the URL; stop it with ``kill PID``, or give ``--lifetime``). ``--block``
keeps it in the foreground until Ctrl-C.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from flexdyn.errors import UnknownFrameError

if TYPE_CHECKING:  # the viewer (meshcat) is imported when a command uses it
    from flexdyn.viz.export import ExportInfo


def _port(text: str) -> int:
    """``--port``: an integer in 1..65535 (argparse reports anything else, exit 2)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer in 1..65535, got {text!r}"
                                         ) from None
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected an integer in 1..65535, got {value}")
    return value


def _positive(kind: type) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a positive {kind.__name__}, got "
                                             f"{text!r}") from None
        if not (value > 0 and math.isfinite(value)):
            raise argparse.ArgumentTypeError(f"expected a positive {kind.__name__}, got "
                                             f"{text!r}")
        return value
    return parse


def _style_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fps", type=_positive(float), default=30.0,
                   help="playback frames per second (default 30)")
    p.add_argument("--time-scale", type=_positive(float), default=1.0,
                   help="slow motion factor (result seconds shown per wall second: 1/factor)")
    p.add_argument("--exaggeration", type=_positive(float), default=1.0,
                   help="factor on the beams' modal coordinates when drawing (default 1)")
    p.add_argument("--segments", type=_positive(int), default=24,
                   help="segments per beam (default 24)")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="replay a saved run (DIR of `flexdyn run`) in the live "
                       "meshcat viewer on 127.0.0.1")
    p.add_argument("out_dir", metavar="DIR", type=Path,
                   help="output folder of `flexdyn run` (a finished DIR or a DIR.partial-PID)")
    p.add_argument("--case", default=None,
                   help="case of the run (default: main, or the study's main coupled case)")
    p.add_argument("--port", type=_port, default=None,
                   help="web port on 127.0.0.1, 1..65535 (default: first free from 7000)")
    p.add_argument("--block", action="store_true",
                   help="keep serving in the foreground until Ctrl-C (default: return)")
    p.add_argument("--lifetime", type=_positive(float), default=None,
                   help="the server stops by itself after this many seconds")
    _style_args(p)
    p.set_defaults(func=cmd_view)


def cmd_view(args: argparse.Namespace) -> int:
    from flexdyn.viz.export import load_saved_run, play
    from flexdyn.viz.scene import AssemblyScene, SceneStyle
    from flexdyn.viz.server import LiveViewer

    style = SceneStyle(segments=args.segments, exaggeration=args.exaggeration)
    scenario, result, case = load_saved_run(args.out_dir, args.case)
    scene = AssemblyScene(scenario, style)
    args.case = case
    viewer = LiveViewer(port=args.port, lifetime=args.lifetime, detach=not args.block)
    try:
        idx = play(viewer.vis, scene, result, args.fps, args.time_scale)
    except BaseException:
        viewer.close()  # a detached server would otherwise outlive a failed playback
        raise
    print(f"viewer: {viewer.url}")
    print(f"{len(idx)} frames of {args.out_dir} ({args.case}); server pid {viewer.pid}"
          + ("" if args.block else f" (stop it with: kill {viewer.pid})"), flush=True)
    if args.block:
        try:
            while viewer.proc.poll() is None:
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass
        finally:
            viewer.close()
    return 0


def write_run_html(scenario, results: dict, path: Path, case: str | None = None,  # noqa: ANN001
                   fps: float = 30.0) -> ExportInfo | None:
    """``flexdyn run ... --html PATH``: the animation of ``results[case]`` as standalone HTML;
    prints one line saying where it went. ``case`` None: the main case
    (:func:`flexdyn.viz.export.main_case`: ``main``, else the study's coupled case
    ``coupled_composite``, then ``coupled_ctc``). An S2 study writes the meshcat scene of
    ``s2.html_case`` (:func:`flexdyn.viz.space_arm.export_scene`) and returns None."""
    from flexdyn.viz.export import export_html, main_case

    if scenario.data["scenario"]["kind"] == "s2-study":
        from flexdyn.viz.space_arm import export_scene

        case = scenario.data["s2"]["html_case"] if case is None else case
        if case not in results or results[case].status != "ok":
            raise UnknownFrameError(f"--html {path}: s2.html_case: expected a case that ran "
                                    f"(one of {', '.join(sorted(results))}), got {case!r}",
                                    frame=case, valid=sorted(results))
        export_scene(path, scenario, case, results[case])
        print(f"meshcat scene of {case} written to {path}")
        return None
    if case is None:
        case = main_case(results)
    if case not in results:
        raise UnknownFrameError(f"--html {path}: case: expected one of "
                                f"{', '.join(sorted(results))}, got {case!r}", frame=case,
                                valid=sorted(results))
    info = export_html((scenario, results[case]), path, fps=fps)
    print(f"animation written to {info.path} ({len(info.frames)} frames, "
          f"{info.bytes / 1e6:.2f} MB)")
    return info


def main(argv: Sequence[str] | None = None) -> int:
    """Standalone entry (``python -m flexdyn.cli.view view DIR``), same errors and status as
    ``flexdyn``."""
    from flexdyn.cli import _Parser
    from flexdyn.errors import FlexdynError

    parser = _Parser(prog="flexdyn")
    register(parser.add_subparsers(dest="command", required=True, parser_class=_Parser))
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except FlexdynError as exc:
        sys.stderr.write(f"flexdyn: {type(exc).__name__}: {exc}\n")
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
