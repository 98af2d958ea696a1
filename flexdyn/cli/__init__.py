"""The ``flexdyn`` command line.

Subcommands (exact names, see README): ``list``, ``run``, ``modes``, ``view``.
Exit status: 0 success, 2 bad input (one-line named error on stderr), 1 a simulation diverged
or failed (partial output written), 130 interrupted (Ctrl-C; partial output written).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from flexdyn.errors import FlexdynError, SimulationDivergedError

# Each module exposes ``register(subparsers)`` which adds its subcommand(s) and sets
# ``func(args) -> int`` as the parser default.
_COMMAND_MODULES = ("flexdyn.cli.run", "flexdyn.cli.modes", "flexdyn.cli.view",
                    "flexdyn.cli.sweep")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, status 2
        sys.stderr.write(f"flexdyn: UsageError: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="flexdyn", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in _COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except SimulationDivergedError as exc:
        sys.stderr.write(f"flexdyn: {type(exc).__name__}: {exc}\n")
        return 1
    except FlexdynError as exc:
        sys.stderr.write(f"flexdyn: {type(exc).__name__}: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("flexdyn: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
