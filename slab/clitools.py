"""Shared pieces of the ``slab`` subcommands: common options, scene loading, output."""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

from . import scene as scene_mod
from .study import StudyError, check_out_dir, parse_values, remove_stale_temporaries

#: Exit codes of every ``slab`` command (``slab --help`` lists them, README too).
EXIT_OK = 0
EXIT_INCOMPLETE = 1
EXIT_USAGE = 2
EXIT_ACCURACY = 3
EXIT_DROPPED_LOAD = 4
EXIT_INTERRUPTED = 130
EXIT_CODES = {
    EXIT_OK: "done; every model reached what it was asked for",
    EXIT_INCOMPLETE: "a study is incomplete: some points failed (those done are saved; the message says "
                     "whether a re-run may help)",
    EXIT_USAGE: "bad input on the command line or in a scene (one line names the parameter), or a model "
                "that cannot be solved as given",
    EXIT_ACCURACY: "results written, but a requested accuracy was not reached (an AccuracyWarning, e.g. "
                   "continuum.rtol; the warning says by how much)",
    EXIT_DROPPED_LOAD: "results written, but load on particles taken out of a network was dropped (a "
                       "DroppedLoadWarning: that load never reached the floor)",
    EXIT_INTERRUPTED: "interrupted (the points done are saved)",
}
#: The model warning that exits with EXIT_DROPPED_LOAD (micro.DroppedLoadWarning).
DROPPED_LOAD = "DroppedLoadWarning"


def add_common(parser: argparse.ArgumentParser, default_out: str):
    parser.add_argument("--out", metavar="DIR", default=None,
                        help=f"output folder (created; default: {default_out})")
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress bars or report, errors only")


def add_scene(parser: argparse.ArgumentParser):
    parser.add_argument("scene", metavar="SCENE",
                        help="scene file (TOML), or the name of a bundled scene (e.g. isotropic_rigid)")
    parser.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                        help="override one scene value, e.g. --set micro.rows=8 (repeatable)")


def add_executor(parser: argparse.ArgumentParser):
    g = parser.add_argument_group("where points are computed (default: a local process pool)")
    g.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                   help="local worker processes (default: the number of CPUs; 1 computes inline)")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="start a local Dask cluster with N worker processes (needs the 'dask' extra)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on the Dask scheduler at ADDRESS, e.g. tcp://10.0.0.5:8786 (needs the 'dask' extra)")


def resolve_scene_path(text: str) -> Path:
    p = Path(text)
    if p.exists():
        return p
    bundled = scene_mod.bundled_scenes_dir()
    for cand in (bundled / text, bundled / f"{text}.toml"):
        if cand.exists():
            return cand
    return p  # scene.load reports it missing


def load_scene(args) -> "scene_mod.Scene":
    s = scene_mod.load(resolve_scene_path(args.scene))
    over = {}
    for item in getattr(args, "overrides", []) or []:
        if "=" not in item:
            raise StudyError(f"--set {item!r}: expected KEY=VALUE, e.g. micro.rows=8")
        key, val = item.split("=", 1)
        vals = parse_values(val, name=f"--set {key}")
        over[key.strip()] = vals[0] if len(vals) == 1 else vals
    if over:
        s = scene_mod.from_dict(_override(s, over), source=s.source)
    return s


def _override(s, over: dict) -> dict:
    d = copy.deepcopy(s.data)
    for k, v in over.items():
        try:
            scene_mod.set_path(d, k, v, source="--set")
        except scene_mod.SceneError as exc:
            if "cannot itself be swept" in exc.message:
                # study settings may be set from the command line too
                sec, key = k.split(".", 1)
                d.setdefault(sec, {})[key] = v
            else:
                raise
    return d


def out_dir(args, default: str) -> Path:
    """The output folder, created and writable, without the temporary files of writes
    that an earlier, interrupted run left there."""
    out = check_out_dir(args.out or default)
    remove_stale_temporaries(out)
    return out


def say(args, *msg):
    if not getattr(args, "quiet", False):
        print(*msg)


def warn(msg: str):
    print(msg, file=sys.stderr)


# ----------------------------------------------------------------------------- model warnings
def warning_line(command: str, record: dict, label: str | None = None) -> str:
    """One line for a model-warning record (:func:`core.diagnostics.record_of`)."""
    where = f"{label}: " if label else ""
    return f"slab {command}: warning: {where}{record['message']} ({record['category']})"


def report_warnings(command: str, records, label: str | None = None) -> int:
    """Print every record on stderr, one line each (also with ``--quiet``: they change the
    exit code); returns the exit code they call for (:func:`warnings_exit`)."""
    for r in records:
        print(warning_line(command, r, label), file=sys.stderr)
    return warnings_exit(records)


def report_study_warnings(command: str, res) -> int:
    """:func:`report_warnings` for every point of a :class:`slab.study.StudyResult`, each
    line naming its point; the exit code of all of them."""
    code = EXIT_OK
    for p in res.points:
        code = combine_exit(code, report_warnings(command, res.warnings.get(p.id, []), p.label()))
    return code


def warnings_exit(records) -> int:
    """:data:`EXIT_ACCURACY` when a record is an accuracy not reached, else
    :data:`EXIT_DROPPED_LOAD` when one is a dropped load, else :data:`EXIT_OK`."""
    records = list(records)
    if any(r.get("accuracy") for r in records):
        return EXIT_ACCURACY
    if any(r.get("category") == DROPPED_LOAD for r in records):
        return EXIT_DROPPED_LOAD
    return EXIT_OK


def combine_exit(code: int, warned: int) -> int:
    """The exit code of a command that returned ``code`` and whose warnings call for
    ``warned``: a failure (1, 2, 130) stands; of the warning codes the accuracy wins over
    the dropped load."""
    if code not in (EXIT_OK, EXIT_ACCURACY, EXIT_DROPPED_LOAD):
        return code
    for c in (EXIT_ACCURACY, EXIT_DROPPED_LOAD):
        if c in (code, warned):
            return c
    return EXIT_OK
