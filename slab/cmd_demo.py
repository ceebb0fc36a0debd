"""``slab demo``: the isotropic crossover study on the bundled default scene."""

from __future__ import annotations

import sys
import time

from . import clitools, crossover, scene, study
from .cmd_crossover import report

#: Sizes of the demo: small enough for < 2 minutes on 2 cores, large enough to see the
#: difference fall.
DEMO_ROWS = (4, 8, 16, 32, 64, 128, 256)


def register(sub):
    p = sub.add_parser(
        "demo", help="the isotropic crossover study on the bundled default scene (a couple of minutes at most)",
        description="Run the micro-to-continuum crossover study of an isotropic spring lattice on a rigid "
                    "floor (the bundled scene isotropic_rigid) and write the overlay and crossover figures "
                    "and the table to a folder (default ./slab-demo).")
    clitools.add_executor(p)
    clitools.add_common(p, "slab-demo")
    p.set_defaults(func=main)


def main(args) -> int:

    t0 = time.perf_counter()
    sc = scene.load(scene.default_scene_path())
    out = clitools.out_dir(args, "slab-demo")
    clitools.say(args, f"slab demo: crossover study of {sc.name!r} ({sc.source}), rows {list(DEMO_ROWS)}")
    try:
        res = crossover.run(sc, out, rows=DEMO_ROWS, jobs=args.jobs, scheduler=args.scheduler,
                            workers=args.workers, quiet=args.quiet)
    except study.StudyIncomplete as exc:
        print(f"slab demo: {exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(report(res, out))
    print(f"slab demo: results in {out.resolve()} ({time.perf_counter() - t0:.0f} s)")
    return clitools.report_study_warnings("demo", res.study)
