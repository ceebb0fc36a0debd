"""``slab run SCENE``: plan and run one scene, write its data, report and figures."""

from __future__ import annotations

import argparse
import json
import sys
import time

from continuum import export as cexport
from continuum.solution import ContinuumSolution
from core import diagnostics
from micro import export as mexport

from . import clitools
from .plan import make_plan
from .run import execute, figures, warning_records
from .study import Point, stamp as _stamp, write_atomic, write_text_atomic


def register(sub):
    p = sub.add_parser("run", help="run one scene: build only what its outputs need, write data and figures",
                       description="Plan and run one scene. Only what the scene's outputs need is built; "
                                   "the report lists what was modelled, skipped and why. Writes result.nc "
                                   "(netCDF with provenance), report.txt and figures (PNG and PDF). Model "
                                   "warnings are printed one line each and kept in result.nc (model_warnings); "
                                   "exit code 3 when a requested accuracy was not reached, 4 when load was "
                                   "dropped (see slab --help).")
    clitools.add_scene(p)
    clitools.add_common(p, "slab-out/<scene name>")
    p.add_argument("--plan", action="store_true", help="print the plan (what would be modelled) and stop")
    p.add_argument("--format", dest="formats", metavar="LIST", default="nc", type=_formats,
                   help="what to write besides result.nc, comma-separated: vtk (continuum.vtu: the FE fields; "
                        "network.vtp: particles and contacts with their forces, for ParaView), csv "
                        "(network_particles.csv, network_contacts.csv and network.nc); default: nc only")
    p.set_defaults(func=main)


#: ``--format`` values: result.nc is always written.
FORMATS = ("nc", "vtk", "csv")


def _formats(text: str) -> tuple:
    got = tuple(dict.fromkeys(t.strip() for t in text.split(",") if t.strip()))
    bad = [t for t in got if t not in FORMATS]
    if bad or not got:
        raise argparse.ArgumentTypeError(f"must be a comma-separated list of {', '.join(FORMATS)}, got {text!r}")
    return got


def main(args) -> int:

    scene = clitools.load_scene(args)
    warned = []
    # warnings of the plan (the scene's own slab) go into the result file with the solves'
    with diagnostics.recording(warned, "plan", reemit=args.plan):
        plan = make_plan(scene)
    if args.plan:
        print(plan.report())
        return 0
    out = clitools.out_dir(args, f"slab-out/{_safe(scene.name)}")
    clitools.say(args, plan.report())
    t0 = time.perf_counter()
    result = execute(plan, progress=not args.quiet, warned=warned)
    wall = time.perf_counter() - t0
    ds = _stamp(result.dataset, Point(values={}, scene=scene), {"wall_time": wall, "host": "", "pid": 0})
    write_atomic(ds, out / "result.nc")
    write_text_atomic(plan.report() + "\n", out / "report.txt")
    figs = figures(ds, out, scene.name)  # the stamped dataset: its scene_json titles the figures
    exported = export(result.paired, out, args.formats)
    scalars = {k: float(v) for k, v in result.dataset.data_vars.items() if v.ndim == 0}
    records = warning_records(ds)
    write_text_atomic(json.dumps(scalars, indent=1, sort_keys=True) + "\n", out / "summary.json")
    if not args.quiet:
        print()
        width = max(map(len, scalars), default=0)
        for k, v in scalars.items():
            print(f"  {k:<{width}}  {v:.6g}")
        print(f"\nwall time {wall:.2f} s; wrote {out}/result.nc, report.txt, summary.json"
              + "".join(f", {p.name}" for p in exported) + (f" and {len(figs)} figure files" if figs else ""))
    return clitools.report_warnings("run", records)


def export(paired, out, formats) -> list:
    """Write the ``formats`` (``vtk``, ``csv``) of a run's solutions to ``out``; the paths
    written.  A series continuum (no mesh) has no VTK file, which is said on stderr."""
    paths = []
    csol, msol = getattr(paired, "continuum", None), getattr(paired, "sol", None)
    if "vtk" in formats:
        if isinstance(csol, ContinuumSolution):
            paths.append(cexport.write_vtk(csol, out / "continuum.vtu"))
        elif csol is not None:
            print("slab run: --format vtk: the continuum was solved by the series (no mesh): no continuum.vtu",
                  file=sys.stderr)
        if msol is not None:
            paths.append(mexport.write_vtk(msol, out / "network.vtp"))
    if "csv" in formats and msol is not None:
        paths += list(mexport.write_csv(msol, out / "network"))
        paths.append(mexport.write_netcdf(msol, out / "network.nc"))
    return paths


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
