"""The paper's two packings as scenes, and its results on force chains and friction.

Goldenberg & Goldhirsch measure two systems; both are bundled scenes
(``scenes/frictionless_polydisperse.toml``, ``scenes/frictional_dem.toml``), and this
script runs them through the toolkit's own scene pipeline (``slab run`` / ``slab sweep``):

1. **Frictionless polydisperse disks** jammed under a frictionless lid (the load on the top
   layer: the same displacement for every top disk, where the paper has the same force),
   measured at rest, no gravity:
   the fraction of the vertical load carried, cut by cut through the depth, by the forces
   above the mean.  An ensemble of ``--packings`` packings (a seed sweep: ``ensemble.nc``
   with the mean, spread and standard error per depth) against the paper's ~80 % and 2/e.
2. **The frictional DEM packing** (80 x 29, mu = 0.94, F = 150 mg) at ``--angles``: the force
   chains of the central third of the upper half (tangential forces drawn), the strong-force
   direction histograms of the frictional and the frictionless solve of the same packing,
   the floor profile at 90 degrees against the frictionless solve, the largest rotations and
   where they are.  An angle whose load makes the packing unstable (the top row buckling)
   is reported as such.

Frictional against frictionless at 90 degrees.  The paper's sentence ("for an applied force
at 90 degrees the frictional forces are small enough such that the results [of the
photoelastic experiments] are described quite well by a model of frictionless particles with
linear force-displacement laws") is about the *response* to the force, and its frictionless
model is a spring lattice without pre-stress; the paper does not solve its DEM packing
without friction.  This script compares the same packing solved with and without friction
(``micro.solve_frictionless``, each load response taken from its own resting state: the
scenes' default ``compare.state = "response"``) and prints the floor-profile difference in
both states:

- the **total** state (weight included) differs little: the weight's floor pressure is the
  same in both and dominates;
- the **response** (loaded less resting state) differs several times more.  A packing settled
  without tangential forces (``micro.hexagonal_packing``) has the same resting state in both
  models to round-off, so this is not a mismatch of rests: the frictionless solve's contacts
  open as the load grows (its floor profile turns double-peaked), and at small loads the
  sticking tangential springs (kt = kn / 2) make the difference, which vanishes at first
  order in kt (``tests/test_frictional_response.py``);
- the paper's own frictionless model, **linear two-sided springs** ``kn`` on the perfect
  lattice of the same rows and columns (``micro.triangular_lattice``, unstressed), is much
  closer to the frictional response (printed, and drawn in the floor figure).

So the claim holds in the response against linear springs, not against the one-sided
frictionless solve of the same disks; ``benchmarks/friction_90.py`` measures it on the
paper's 80 x 29 system from 1 % to 100 % of its force (numbers: the README).

    python examples/paper_packings.py [--out DIR] [--packings 20] [--angles 90,75,60,45,30,15]
    python examples/paper_packings.py --small        # seconds: a tiny version (the test)

Packings are cached on disk (``SLAB_PACKING_CACHE``), so a second run does not pour again.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

import micro
from compare import contact_stress as cs
from compare import force_chains as fc
from core import figures as fs
from slab import scene as scenes
from slab import study
from slab.plan import make_plan
from slab.run import execute, figures
from slab.study.tables import ensemble

#: Depth cuts nearer than this (d) to the top layer or the floor are boundary layers.
BOUNDARY = 1.0
#: Width (d) of the Gaussian that coarse-grains the floor forces compared at 90 degrees.
WIDTH = 1.0


def run_scene(sc, out: Path):
    """``slab run`` of one scene into ``out``: the stamped dataset (figures written)."""
    t0 = time.perf_counter()
    res = execute(make_plan(sc))
    ds = study.stamp(res.dataset, study.Point(values={}, scene=sc), {"wall_time": time.perf_counter() - t0,
                                                                      "host": "", "pid": 0})
    out.mkdir(parents=True, exist_ok=True)
    study.write_atomic(ds, out / "result.nc")
    figures(ds, out, sc.name)
    return ds, res


def frictionless(args, out: Path) -> dict:
    """Part 1: the ensemble of frictionless packings (a seed sweep of the bundled scene)."""
    base = scenes.load(scenes.bundled_scenes_dir() / "frictionless_polydisperse.toml")
    base = base.with_values({"micro.columns": args.columns, "micro.rows": args.rows})
    points = study.expand(base, seeds=list(range(1, args.packings + 1)))
    try:
        study.run(points, out, jobs=args.jobs, quiet=True, base=base)
        failed = {}
    except study.StudyIncomplete as exc:  # a packing the engine could not make: said, and left out
        failed = exc.failed
        print(f"1. frictionless: {len(failed)} of {len(points)} packings failed and are left out: " + "; ".join(
            failed[p.id][:160] for p in points if p.id in failed))
    points = [p for p in points if p.id not in failed]
    datasets = [study.read_result(out / study.POINTS_DIR / p.filename) for p in points]
    ens = ensemble(datasets, [p.values["micro.seed"] for p in points])
    study.write_atomic(ens, out / "ensemble.nc")
    study.plot_ensemble(datasets, out, ens)
    depth = ens["cut_depth"].values
    height = float(depth.max())
    inner = (depth > BOUNDARY) & (depth < height - BOUNDARY)
    mean, se, sd = (ens[f"strong_fraction_{k}"].values for k in ("mean", "stderr", "std"))
    samples = ens["strong_fraction"].values
    balance = ens["total_fraction"].values + ens["wall_fraction"].values
    print(f"1. frictionless: {len(points)} packings of {args.columns} x {args.rows} disks "
          f"(polydispersity 0.1, at rest under the lid pressure {base.micro.pressure:g}, no gravity); "
          f"|total + wall - 1| <= {np.nanmax(np.abs(balance - 1)):.1e}")
    print(f"{'depth/d':>8} {'strong mean':>12} {'stderr':>7} {'std':>7}")
    for k in range(len(depth)):
        print(f"{depth[k]:8.2f} {mean[k]:12.3f} {se[k]:7.3f} {sd[k]:7.3f}" + ("" if inner[k] else "  (boundary)"))
    # what the force distribution alone gives: every contact carrying its force vertically
    dist = []
    for ds in datasets:
        f = np.abs(ds["bond_force"].values)
        f = f[f > 0]
        dist.append(f[f > f.mean()].sum() / f.sum())
    inner_mean = float(np.nanmean(samples[:, inner]))
    per_packing = np.nanmean(samples[:, inner], axis=1)
    inner_se = float(np.std(per_packing, ddof=1) / math.sqrt(len(per_packing)))
    print(f"strong fraction away from the top and floor: {inner_mean:.3f} +- {inner_se:.3f} (standard error over "
          f"packings); paper ~0.80; 2/e = {2 / math.e:.3f}; spread of one cut of one packing "
          f"{np.nanstd(samples[:, inner], ddof=1):.3f}; the force distribution alone (sum of f > mean over sum "
          f"of f): {np.mean(dist):.3f} +- {np.std(dist, ddof=1) / math.sqrt(len(dist)):.3f}")
    return dict(mean=inner_mean, stderr=inner_se, n=len(per_packing), ensemble=ens, failed=failed,
                distribution_only=float(np.mean(dist)))


def frictional(args, out: Path) -> dict:
    """Part 2: the frictional packing at the angles, and its frictionless solve at 90 degrees."""
    base = scenes.load(scenes.bundled_scenes_dir() / "frictional_dem.toml")
    # compared in the load response (a packing's scene default, compare.state): the frictional and
    # the frictionless solve each less its own resting state; the total state is printed beside it
    over = {"micro.columns": args.dem_columns, "micro.rows": args.dem_rows, "load.magnitude": args.force}
    if args.protocol:
        over["micro.protocol"] = args.protocol
    base = base.with_values(over)
    runs, failed = {}, {}
    for angle in args.angles:
        sc = base.with_values({"load.angle": angle})
        try:
            runs[angle] = run_scene(sc, out / f"angle_{angle:g}")
        except micro.PackingInstabilityError as exc:  # the paper's 15 degrees: the top row buckles
            failed[angle] = exc
            print(f"2. angle {angle:g}: unstable at {exc.load_factor:.2f} of the force, particles "
                  f"{', '.join(map(str, exc.particles[:6]))} move: {str(exc)[:160]}")
    ref = 90.0 if 90.0 in runs else next(iter(runs), None)
    if ref is None:
        return dict(runs=runs, failed=failed)
    nofric = run_scene(base.with_values({"load.angle": ref, "micro.solve_frictionless": True}),
                       out / f"angle_{ref:g}_frictionless")
    print(f"2. frictional packing {base.micro.columns} x {base.micro.rows} ({base.micro.protocol}), "
          f"F = {base.load.magnitude:g} mg:")
    print("   (on 0,+-60 and on +-30,90: the share of the strong |F| whose line of centres / force lies within "
          "5 deg of those directions)")
    print(f"{'angle':>6} {'slip':>5} {'open':>5} {'strong>mean':>11} {'on 0,+-60':>9} {'on +-30,90':>10} "
          f"{'force +-30,90':>13} {'max rot':>9} {'at x, depth':>13} {'max rot >1.5d':>13}")
    rows = []
    for angle, (ds, res) in runs.items():
        r = dict(angle=angle, **{k: float(ds[k]) for k in ("n_slipping", "n_open_bonds", "strong_fraction_mean",
                                                          "strong_share_lattice", "strong_share_30",
                                                          "strong_force_share_30", "max_rotation",
                                                          "max_rotation_x", "max_rotation_depth",
                                                          "max_rotation_far")})
        rows.append(r)
        print(f"{angle:6g} {r['n_slipping']:5.0f} {r['n_open_bonds']:5.0f} {r['strong_fraction_mean']:11.3f} "
              f"{r['strong_share_lattice']:9.3f} {r['strong_share_30']:10.3f} {r['strong_force_share_30']:13.3f} "
              f"{r['max_rotation']:9.2e} "
              f"{r['max_rotation_x']:6.2f},{r['max_rotation_depth']:6.2f} {r['max_rotation_far']:13.2e}")
        _rotations(res.paired.sol, angle)
    ds_f, res_f = runs[ref]
    ds_0, res_0 = nofric
    hf = res_f.paired.force_directions
    h0 = res_0.paired.force_directions
    fc.plot_directions([_label(hf, f"frictional, {ref:g} deg"), _label(h0, f"frictionless solve, {ref:g} deg"),
                        _label(res_f.paired.directions, f"frictional, {ref:g} deg: lines of centres")],
                       out, "directions_frictional_vs_frictionless",
                       title=f"Directions of the strong contact forces of the same packing, F = "
                             f"{base.load.magnitude:g} at {ref:g} deg")
    pk = res_f.paired.sol.network
    # the paper's frictionless model: linear (two-sided) springs kn on the triangular lattice of the
    # same rows and columns, unstressed (linear: its response is its weightless solve)
    lattice = micro.triangular_lattice(base.micro.columns, base.micro.rows, K1=pk.kn, K2=pk.kn)
    harmonic = micro.solve(lattice, force=base.load.magnitude, angle=ref)
    _floor_figure(ds_f, ds_0, out, ref, base.load.magnitude, harmonic)
    diff = {state: _floor_difference(getattr(res_0.paired, attr), getattr(res_f.paired, attr))
            for state, attr in (("total", "sol"), ("response", "compared"))}
    diff["harmonic"] = _floor_difference(harmonic, res_f.paired.compared)
    print(f"floor profile at {ref:g} deg against the frictional packing's (relative L2 of the coarse-grained "
          f"profiles, w = {WIDTH:g} d): its frictionless solve (each from its own rest) {diff['total']:.3f} in the "
          f"total state (weight included), {diff['response']:.3f} in the load response; the response of linear "
          f"springs kn on the perfect {base.micro.columns} x {base.micro.rows} lattice (the paper's frictionless "
          f"model) {diff['harmonic']:.3f}; strong force directions within 5 deg of +-30, 90 deg: frictional "
          f"{hf.share_near([30, -30, 90]):.3f}, frictionless {h0.share_near([30, -30, 90]):.3f}")
    return dict(runs=runs, failed=failed, rows=rows, floor_difference=diff, frictionless=nofric)


def _label(h, text):
    return fc.DirectionHistogram(h.edges, h.strong, h.all, h.threshold, label=text)


def _rotations(sol, angle, n=3):
    """Print the ``n`` largest rotations and where they are (from the loaded particle)."""
    pk = sol.network
    rel = pk.positions - pk.positions[sol.load_particle]
    rot = np.abs(sol.rotations)
    top = np.argsort(-rot)[:n]
    print("        largest rotations: " + "; ".join(
        f"{rot[k]:.2e} rad at x = {rel[k, 0]:+.2f}, depth {-rel[k, 1] + 0.0:.2f}" for k in top))


def _floor_difference(a, b):
    """Relative L2 difference of the coarse-grained floor profiles of two solutions of one
    packing (``a`` against ``b``; Gaussian of width :data:`WIDTH` over the floor contacts)."""
    xa, fa = a.floor_forces()
    xb, fb = b.floor_forces()
    x = np.linspace(min(np.min(xa), np.min(xb)), max(np.max(xa), np.max(xb)), 8 * len(xa))
    pa = cs.traction(x, np.asarray(xa, float), np.asarray(fa, float), width=WIDTH)
    pb = cs.traction(x, np.asarray(xb, float), np.asarray(fb, float), width=WIDTH)
    return float(np.linalg.norm(pa - pb) / np.linalg.norm(pb))


def _floor_figure(ds_f, ds_0, out, angle, F, harmonic):
    """Floor profile of the frictional solve against the frictionless solve of the same packing
    (the compared state of the datasets: the load response) and the linear-spring lattice."""
    fig = fs.new_figure((6.4, 4.4))
    ax = fig.add_subplot(111)
    for ds, label, colour, marker in ((ds_f, "frictional", "black", "o"), (ds_0, "frictionless solve", "0.55", "s")):
        ax.plot(ds["x_contact"], -ds["micro_floor_fz"] / F, marker, ms=3, mfc="none", color=colour,
                label=f"{label}: floor force per contact")
        ax.plot(ds["x_floor"], -ds["micro_floor_szz"] / F, "-", lw=1.2, color=colour,
                label=f"{label}: coarse-grained, w = 1 d")
    xh, fh = harmonic.floor_forces()
    xs = np.asarray(ds_f["x_floor"].values, float)
    ax.plot(xs, -cs.traction(xs, np.asarray(xh, float), np.asarray(fh, float), width=WIDTH) / F, ":", lw=1.4,
            color="black", label="linear springs, perfect lattice: coarse-grained")
    if "continuum_floor_szz" in ds_f:
        ax.plot(ds_f["x_floor"], -ds_f["continuum_floor_szz"] / F, "--", lw=1, color=fs.CONTINUUM_FE,
                label="continuum (isotropic estimate), weightless")
    ax.axhline(0.0, color="0.8", lw=0.6)
    ax.set_xlabel(fs.axis_label("x", "d") + " (from the loaded particle)")
    ax.set_ylabel(r"$-\sigma_{zz}(x, 0)$, floor force per contact  [F/d]")
    ax.set_title(f"Response to F = {F:g} mg at {angle:g} deg (rest subtracted), the same packing with and "
                 "without friction", fontsize=fs.TITLE_SIZE)
    ax.grid(True, alpha=0.3)
    fs.legend(ax, fontsize=7)
    fs.save_figure(fig, out, "floor_frictional_vs_frictionless")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("paper_packings_out"))
    p.add_argument("--packings", type=int, default=20, help="frictionless packings (seeds 1..N)")
    p.add_argument("--columns", type=int, default=40)
    p.add_argument("--rows", type=int, default=20)
    p.add_argument("--angles", default="90,75,60,45,30,15", help="force angles of the frictional packing")
    p.add_argument("--dem-columns", type=int, default=80)
    p.add_argument("--dem-rows", type=int, default=29)
    p.add_argument("--force", type=float, default=150.0)
    p.add_argument("--protocol", choices=("deposit", "hexagonal"), default=None,
                   help="the frictional packing's protocol (default the scene's: hexagonal)")
    p.add_argument("--jobs", type=int, default=1, help="processes for the frictionless ensemble")
    p.add_argument("--small", action="store_true",
                   help="a tiny version: 3 packings of 12 x 6, a 21 x 9 hexagonal frictional packing, F = 20, 90 deg")
    p.add_argument("--skip", choices=("frictionless", "frictional"), default=None)
    a = p.parse_args(argv)
    if a.small:
        a.packings, a.columns, a.rows = 3, 12, 6
        a.dem_columns, a.dem_rows, a.force, a.protocol, a.angles = 21, 9, 20.0, "hexagonal", "90"
    a.angles = [float(x) for x in str(a.angles).split(",")]
    t0 = time.perf_counter()
    out = {}
    if a.skip != "frictionless":
        out["frictionless"] = frictionless(a, a.out / "frictionless")
    if a.skip != "frictional":
        out["frictional"] = frictional(a, a.out / "frictional")
    print(f"{time.perf_counter() - t0:.0f} s; figures in {a.out}")
    return out


if __name__ == "__main__":
    main()
