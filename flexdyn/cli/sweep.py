"""``flexdyn sweep``: run a parameter sweep on Dask, or plot a finished one (see README).

``flexdyn sweep FILE [--out DIR] [--workers N | --scheduler ADDRESS] [--resume]
[--keep-outputs] [--timeout S] [--memory-limit M] [--no-progress]`` writes ``DIR/rows.jsonl``
(one fsynced row per finished point) and ``DIR/results.parquet``; exit 0 when every row is
``ok``, 1 when any is not, 2 bad input (or the ``sweep`` extra missing), 130 interrupted.
``flexdyn sweep DIR --plot METRIC`` plots a finished sweep without rerunning it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flexdyn.errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="run a parameter sweep on Dask, or plot a finished one")
    p.add_argument("sweep", metavar="FILE_OR_DIR",
                   help="a sweep file (TOML) or a shipped sweep name; with --plot, a sweep "
                        "output folder")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default ./flexdyn-out/sweeps/NAME)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="connect to an existing Dask scheduler (tcp://host:port)")
    p.add_argument("--resume", action="store_true",
                   help="run exactly the points of DIR that have no row yet")
    p.add_argument("--keep-outputs", action="store_true",
                   help="also keep every point's run folder in DIR/points/POINT_ID")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="wall-time budget of one point, checked between integration chunks "
                        "(default 600 s)")
    p.add_argument("--memory-limit", default=None, metavar="M",
                   help="memory limit of each local worker (e.g. 2GB)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--plot", default=None, metavar="METRIC",
                   help="plot METRIC of the sweep folder FILE_OR_DIR (no run)")
    p.set_defaults(func=cmd_sweep)


def cmd_sweep(args: argparse.Namespace) -> int:
    from flexdyn.extras import require

    require("sweep", "flexdyn sweep")
    if args.plot is not None:
        from flexdyn.sweep.plots import plot_metric

        print(f"plot written to {plot_metric(args.sweep, args.plot)}")
        return 0
    if Path(args.sweep).is_dir():
        raise UsageError(f"{args.sweep}: expected a sweep file (a folder only with --plot), got "
                         f"a folder", name="FILE", expected="a sweep file", got=args.sweep)
    from flexdyn.sweep.runner import DEFAULT_TIMEOUT_S, run_sweep

    run = run_sweep(args.sweep, args.out, scheduler=args.scheduler, workers=args.workers,
                    resume=args.resume, keep_outputs=args.keep_outputs,
                    timeout_s=DEFAULT_TIMEOUT_S if args.timeout is None else args.timeout,
                    memory_limit=args.memory_limit,
                    progress=False if args.no_progress else None,
                    announce=lambda text: print(f"dask: {text}", flush=True))
    df = run.frame
    counts = df["status"].value_counts().to_dict() if len(df) else {}
    shown = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    missing = len(run.spec.points) - len(df)
    print(f"{run.spec.name}: {len(run.ran)} points run this time; rows: {shown or 'none'}"
          + (f"; {missing} points without a row" if missing else ""))
    print(f"table written to {run.out / 'results.parquet'} (rows in {run.out / 'rows.jsonl'})")
    if run.interrupted:
        sys.stderr.write(f"flexdyn: interrupted; {missing} points left, run them with "
                         f"`flexdyn sweep {args.sweep} --out {run.out} --resume`\n")
        return 130
    bad = df[df["status"] != "ok"] if len(df) else df
    for _, row in bad.head(5).iterrows():
        sys.stderr.write(f"flexdyn: point {row['point_id']} {row['status']}: {row['reason']}\n")
    if len(bad) > 5:
        sys.stderr.write(f"flexdyn: ... and {len(bad) - 5} more rows not ok\n")
    return 0 if run.all_ok else 1
