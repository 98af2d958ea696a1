"""``flexdyn list`` and ``flexdyn run`` (see README for the contract).

``run`` writes into ``DIR.partial-<pid>/`` and renames it over ``DIR`` at the end
(:class:`flexdyn.scenario.runner.RunFolder`); its exit status follows the run's status
(:data:`flexdyn.sim.result.EXIT_CODES`: ok 0, invalid 2, diverged / failed 1, interrupted 130).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from flexdyn.errors import FlexdynError, SimulationDivergedError, UsageError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("list", help="print the shipped scenario names, one per line")
    p.set_defaults(func=cmd_list)
    p = sub.add_parser("run", help="run a scenario and write its outputs")
    p.add_argument("scenario", metavar="NAME_OR_PATH",
                   help="a shipped scenario name (see `flexdyn list`) or a scenario TOML file")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output directory (default ./flexdyn-out/NAME); written as "
                        "DIR.partial-PID while running, renamed over DIR at the end")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--html", type=Path, default=None, metavar="FILE",
                   help="also write the animation as a standalone HTML file (scenario kinds "
                        "with a scene: assembly, s0-study)")
    p.add_argument("--case", action="append", default=[], metavar="NAME",
                   help="run only this case (repeatable; kinds with named cases, e.g. s4's "
                        "GROUP/VARIANT)")
    p.add_argument("--group", action="append", default=[], metavar="NAME",
                   help="run only the cases of this group (repeatable)")
    p.set_defaults(func=cmd_run)


def cmd_list(args: argparse.Namespace) -> int:
    from flexdyn.scenarios import list_scenarios

    for name in list_scenarios():
        print(name)
    return 0


def _check_html(scenario, path: Path) -> None:  # noqa: ANN001 - Scenario
    """``--html`` needs a kind that has a scene; refused before the run otherwise."""
    from flexdyn.viz.scene import SCENE_KINDS

    kinds = (*SCENE_KINDS, "s2-study")
    kind = scenario.data["scenario"]["kind"]
    if kind not in kinds:
        raise UsageError(f"--html {path}: expected a scenario of a kind with a scene "
                         f"({', '.join(kinds)}), got {scenario.name!r} of kind {kind!r}",
                         name="--html", expected=kinds, got=kind)


def _partial_results(exc: SimulationDivergedError) -> dict:
    partial = dict(getattr(exc, "results", None) or {})
    if getattr(exc, "result", None) is not None and not partial:
        partial = {"main": exc.result}
    return partial


def cmd_run(args: argparse.Namespace) -> int:
    import flexdyn.runners  # noqa: F401  (registers the general kinds)
    import flexdyn.studies  # noqa: F401  (registers the study kinds)
    from flexdyn.scenario.loader import load_scenario
    from flexdyn.scenario.runner import RunFolder, run_scenario
    from flexdyn.sim.integrators import compile_seconds, single_threaded_blas, streaming
    from flexdyn.sim.result import EXIT_CODES, case_record, run_status

    compile0 = compile_seconds()  # the clock is installed before any kernel compiles
    scenario = load_scenario(args.scenario)
    if args.case or args.group:
        from flexdyn.scenario.runner import select_cases

        scenario = select_cases(scenario, args.case, args.group)
    out = args.out if args.out is not None else Path("flexdyn-out") / scenario.name
    if args.html is not None:
        _check_html(scenario, args.html)
    folder = RunFolder(out).open(scenario)
    interrupted = False
    results: dict = {}
    start = time.perf_counter()
    try:
        with single_threaded_blas(), streaming(folder.store):
            results = run_scenario(scenario, progress=False if args.no_progress else None)
    except SimulationDivergedError as exc:
        results = _partial_results(exc)
        if not results:
            results = folder.streamed()
            for r in results.values():
                r.status, r.message = getattr(exc, "status", "diverged"), str(exc)
    except KeyboardInterrupt:
        interrupted = True
    except FlexdynError as exc:
        results = folder.streamed()
        if not results:
            folder.discard()  # bad input found while setting the run up: nothing is written
            raise
        # a named error after cases ran (a later case's set-up, a post-processing check):
        # what was computed is kept with status failed
        for r in results.values():
            r.status, r.message = "failed", f"{type(exc).__name__}: {exc}"
        _finish(folder, scenario, results, "failed", start, compile0, plots=False)
        sys.stderr.write(f"flexdyn: {type(exc).__name__}: {exc} (what was computed is in "
                         f"{out}, status failed)\n")
        return EXIT_CODES["failed"]
    except BaseException as exc:
        # an unexpected error: what was streamed is kept (status failed), then it propagates
        results = folder.streamed()
        for r in results.values():
            r.status, r.message = "failed", f"{type(exc).__name__}: {exc}"
        _finish(folder, scenario, results, "failed", start, compile0, plots=False)
        raise
    wall = time.perf_counter() - start
    if interrupted:
        results = folder.streamed()
        for r in results.values():
            r.status = "interrupted"
            r.message = (f"interrupted by the user at t = {r.t[-1]:.6g} s of this case; "
                         f"metrics not computed")
    status = run_status(results, interrupted)
    # the final writing is not interrupted by a second Ctrl-C
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        _finish(folder, scenario, results, status, start, compile0, plots=not interrupted,
                wall=wall)
    finally:
        signal.signal(signal.SIGINT, old)
    for case, r in results.items():
        if r.status != "ok":
            last = f"{float(r.t[-1]):.6g} s" if len(r.t) else "none"
            kind = {"interrupted": "interrupted", "diverged": "SimulationDivergedError"
                    }.get(r.status, "failed")
            sys.stderr.write(f"flexdyn: {kind}: case {case} {r.status} (last sample at t = "
                             f"{last}): {r.message}\n")
    if status == "ok" and args.html is not None:
        from flexdyn.cli.view import write_run_html

        write_run_html(scenario, results, args.html)
    for case, r in results.items():
        rec = case_record(r)  # what metrics.json holds (null physics when not ok)
        shown = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                          for k, v in rec.items() if k not in ("status", "reason"))
        print(f"{scenario.name}/{case}: [{r.status}] {shown}")
    print(f"outputs written to {out} (status {status})")
    if status != "ok":
        sys.stderr.write(f"flexdyn: run {status}; what was computed is in {out}\n")
    return EXIT_CODES[status]


def _finish(folder, scenario, results: dict, status: str, start: float,  # noqa: ANN001
            compile0: float, plots: bool, wall: float | None = None) -> None:
    from flexdyn.sim.integrators import compile_seconds

    paths = {getattr(r, "path", "reference") for r in results.values()}
    run = {"wall_time_s": time.perf_counter() - start if wall is None else wall,
           "compile_time_s": compile_seconds() - compile0,
           "path": "compiled" if "compiled" in paths else "reference"}
    folder.finish(scenario, results, status, run, plots=plots)
