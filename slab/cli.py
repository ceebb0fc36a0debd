"""The ``slab`` command line.

Each subcommand lives in a module of its own (``slab/cmd_<name>.py``) that defines
``register(subparsers)``; it adds its parser and sets ``func`` to a function taking the
parsed arguments and returning an exit code.  Errors in user input are reported as one
line on stderr with exit code 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import sys
import warnings

from micro.active_set import ActiveSetConvergenceError, ActiveSetCyclingError

from . import __version__

#: Subcommand modules, in the order ``slab --help`` lists them.
COMMANDS = ["cmd_green", "cmd_run", "cmd_sweep", "cmd_crossover", "cmd_tradeoff", "cmd_demo"]


class UserError(Exception):
    """Bad input on the command line or in a scene file: reported, exit code 2."""

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="slab",
        description="Granular statics: continuum Green's functions, spring networks and their comparison.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"slab.{name}").register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    # only the text of warnings changes (formatwarning, not showwarning: recorders such as
    # pytest.warns still see every warning), and only while the command runs
    saved = warnings.formatwarning
    warnings.formatwarning = functools.partial(_one_line_warning, command=args.command)
    try:
        return _run(args)
    finally:
        warnings.formatwarning = saved


def _one_line_warning(message, category, filename, lineno, line=None, *, command=""):
    """A warning as one line naming its class, without the source line of the package code
    that raised it (which reads like a fragment of a traceback)."""
    return f"slab {command}: warning: {message} ({category.__name__})\n"


def _run(args) -> int:
    try:
        return int(args.func(args) or 0)
    except (UserError, ValueError) as exc:
        print(f"slab {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        # a one-sided network with no stable state (no gravity pre-stress) is a scene that
        # cannot be solved as given: the solver's own message, on one line, not a traceback

        if isinstance(exc, (ActiveSetCyclingError, ActiveSetConvergenceError)):
            print(f"slab {args.command}: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
