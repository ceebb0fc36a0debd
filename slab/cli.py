"""The ``slab`` command line.

Each subcommand lives in a module of its own (``slab/cmd_<name>.py``) that defines
``register(subparsers)``; it adds its parser and sets ``func`` to a function taking the
parsed arguments and returning an exit code.  Errors in user input are reported as one
line on stderr with exit code 2, never as a traceback.

Model warnings (:class:`core.diagnostics.ModelWarning`) are printed one line each, and
decide the exit code when the command itself succeeded (:data:`slab.clitools.EXIT_CODES`):
those raised in this process are caught here; those of models run for result files (run,
sweep, crossover, demo: possibly in worker processes) are recorded in the files and
printed by the command from there.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import logging
import sys
import warnings

from core.diagnostics import ModelWarning, record_of
from micro.active_set import ActiveSetConvergenceError, ActiveSetCyclingError
from micro.deposition import NotAtRestError
from micro.statics import MechanismError

from . import __version__
from .clitools import EXIT_CODES, combine_exit, warnings_exit

#: Subcommand modules, in the order ``slab --help`` lists them.
COMMANDS = ["cmd_green", "cmd_run", "cmd_sweep", "cmd_crossover", "cmd_tradeoff", "cmd_demo"]


class UserError(Exception):
    """Bad input on the command line or in a scene file: reported, exit code 2."""

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="slab",
        description="Granular statics: continuum Green's functions, spring networks and their comparison.",
        epilog="exit codes:\n" + "\n".join(f"  {code:<4} {text}" for code, text in EXIT_CODES.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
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
    # only the text of warnings changes (formatwarning), and showwarning is wrapped, not
    # replaced (recorders such as pytest.warns still see every warning), only while the
    # command runs; every model warning is shown, not once per source line
    seen = []
    with warnings.catch_warnings():
        warnings.simplefilter("always", ModelWarning)
        shown = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, ModelWarning):
                seen.append(record_of(message, category))
            shown(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        saved = warnings.formatwarning
        warnings.formatwarning = functools.partial(_one_line_warning, command=args.command)
        progress = _Progress(args.command) if not getattr(args, "quiet", False) else None
        try:
            code = _run(args)
        finally:
            warnings.formatwarning = saved
            if progress is not None:
                progress.close()
    return combine_exit(code, warnings_exit(seen))


#: loggers whose INFO lines are progress a user waits on (one line per refinement level)
PROGRESS_LOGGERS = ("continuum.accuracy",)


class _Progress:
    """While a command runs, the progress loggers' INFO lines go to stderr as ``slab CMD: ...``."""

    def __init__(self, command):
        self.handler = logging.StreamHandler(sys.stderr)
        self.handler.setFormatter(logging.Formatter(f"slab {command}: %(message)s"))
        self.saved = []
        for name in PROGRESS_LOGGERS:
            lg = logging.getLogger(name)
            self.saved.append((lg, lg.level))
            lg.addHandler(self.handler)
            lg.setLevel(logging.INFO)

    def close(self):
        for lg, level in self.saved:
            lg.removeHandler(self.handler)
            lg.setLevel(level)


def _one_line_warning(message, category, filename, lineno, line=None, *, command=""):
    """A warning as one line naming its class, without the source line of the package code
    that raised it (which reads like a fragment of a traceback)."""
    text = " ".join(str(message).split())
    return f"slab {command}: warning: {text} ({category.__name__})\n"


def _run(args) -> int:
    try:
        return int(args.func(args) or 0)
    except (UserError, ValueError) as exc:
        print(f"slab {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        # a one-sided network with no stable state (no gravity pre-stress), a load that
        # drives a (near-)mechanism, an engine that does not come to rest: a scene that
        # cannot be solved as given: the solver's own message, on one line, not a traceback
        if isinstance(exc, (ActiveSetCyclingError, ActiveSetConvergenceError, MechanismError, NotAtRestError)):
            print(f"slab {args.command}: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
