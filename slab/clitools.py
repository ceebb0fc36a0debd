"""Shared pieces of the ``slab`` subcommands: common options, scene loading, output."""

from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

from . import scene as scene_mod
from .study import StudyError, check_out_dir, parse_values, remove_stale_temporaries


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
