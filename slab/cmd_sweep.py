"""``slab sweep SCENE --param NAME=VALUES``: a study over scene parameters and seeds."""

from __future__ import annotations

import sys

from . import clitools, study
from .cmd_run import _safe


def register(sub):
    p = sub.add_parser(
        "sweep", help="sweep scene parameters (and seed ensembles); one result file per point, resumable",
        description="Run a scene for every combination of parameter values. NAME is any scene key path "
                    "(micro.rows, material.K1, floor.kn, load.angle, compare.width, micro.seed, ...); VALUES "
                    "is a list a,b,c or a range start:stop:num (add :log for geometric spacing). Sweeps and "
                    "seeds may also be declared in the scene's [study] table. Re-running with the same --out "
                    "skips the points already done and recomputes missing or corrupted ones.")
    clitools.add_scene(p)
    p.add_argument("--param", "-p", action="append", default=[], metavar="NAME=VALUES",
                   help="a swept parameter, e.g. micro.rows=4,8,16 or material.K1=0.1:1:4 (repeatable)")
    p.add_argument("--seeds", type=int, default=None, metavar="N",
                   help="an ensemble: repeat every point for micro.seed = 0..N-1")
    p.add_argument("--mode", choices=("grid", "zip"), default=None,
                   help="grid: all combinations (default); zip: the i-th values together")
    p.add_argument("--gather", action="store_true",
                   help="also gather every point's profiles into one dataset, profiles.nc (on the grid of the "
                        "swept parameters for a product sweep)")
    clitools.add_executor(p)
    clitools.add_common(p, "slab-out/<scene name>-sweep")
    p.set_defaults(func=main)


def main(args) -> int:
    scene = clitools.load_scene(args)
    sweep = study.parse_params(args.param)
    points = study.expand(scene, sweep, seeds=args.seeds, mode=args.mode)
    out = clitools.out_dir(args, f"slab-out/{_safe(scene.name)}-sweep")
    clitools.say(args, f"slab sweep: {len(points)} points of {scene.name!r} -> {out}")
    try:
        res = study.run(points, out, jobs=args.jobs, scheduler=args.scheduler, workers=args.workers,
                        quiet=args.quiet, base=scene)
    except study.StudyIncomplete as exc:
        print(f"slab sweep: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"slab sweep: interrupted; the points done are saved in {out}; re-run to finish", file=sys.stderr)
        return 130
    gathered = ""
    if args.gather:
        study.write_atomic(study.gather(out), out / "profiles.nc")
        gathered = f", {out}/profiles.nc"
    if not args.quiet:
        print(study.summary(res.table, swept=sorted({k for p in points for k in p.values})))
        print(f"\n{len(res.computed)} computed, {len(res.skipped)} already done"
              + (f", {len(res.recomputed)} recomputed (corrupted)" if res.recomputed else "")
              + f"; {res.wall_time:.1f} s; table: {out}/table.csv, {out}/table.nc{gathered}"
              + (f"; figures: {', '.join(p.name for p in res.figures)}" if res.figures else ""))
    return clitools.report_study_warnings("sweep", res)
