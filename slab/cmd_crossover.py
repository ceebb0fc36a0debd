"""``slab crossover SCENE``: the micro-to-continuum crossover study versus system size."""

from __future__ import annotations

import sys

from . import clitools, crossover, study
from .cmd_run import _safe


def register(sub):
    p = sub.add_parser(
        "crossover", help="crossover study: network floor profile vs continuum, over system size",
        description="Run the scene's network for a list of sizes (micro.rows; columns follow micro.aspect), "
                    "compare each coarse-grained floor profile with the continuum Green's function of the "
                    "equivalent slab, and report the size from which the difference stays below the "
                    "threshold. Writes one result file per size (resumable), crossover.csv/.nc and the "
                    "overlay and crossover figures (PNG and PDF).")
    clitools.add_scene(p)
    p.add_argument("--rows", default=None, metavar="LIST",
                   help="system sizes, e.g. 4,8,16 (default: the scene's [crossover] rows)")
    p.add_argument("--threshold", type=float, default=None,
                   help="err_floor (relative floor-profile difference) counted as continuum "
                        "(default: the scene's [crossover] threshold, 0.1)")
    clitools.add_executor(p)
    clitools.add_common(p, "slab-out/<scene name>-crossover")
    p.set_defaults(func=main)


def main(args) -> int:

    scene = clitools.load_scene(args)
    rows = None
    if args.rows is not None:
        rows = study.parse_values(args.rows, name="--rows")
        bad = [r for r in rows if isinstance(r, bool) or not isinstance(r, int) or r < 3]
        if bad:
            raise study.StudyError(f"--rows must be integers >= 3 (a lattice of at least three rows), got {bad[0]!r}")
    if args.threshold is not None and not 0 < args.threshold < 1:
        raise study.StudyError(f"--threshold must be in (0, 1), got {args.threshold!r}")
    out = clitools.out_dir(args, f"slab-out/{_safe(scene.name)}-crossover")
    try:
        res = crossover.run(scene, out, rows=rows, threshold=args.threshold, jobs=args.jobs,
                            scheduler=args.scheduler, workers=args.workers, quiet=args.quiet)
    except study.StudyIncomplete as exc:
        print(f"slab crossover: {exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(report(res, out))
    return clitools.report_study_warnings("crossover", res.study)


def report(res, out) -> str:
    lines = [res.result.summary()]
    if res.crossover_rows is not None:
        lines.append(f"crossover: from rows = {res.crossover_rows} on err_floor stays below {res.threshold:g}")
    else:
        lines.append(f"no crossover within rows <= {max(res.rows)} (err_floor threshold {res.threshold:g})")
    lines.append(f"wrote {out}: crossover.csv, crossover.txt, table.csv, points/, "
                 + ", ".join(p.name for p in res.figures))
    return "\n".join(lines)
