"""Packings against their continuum in the total state and in the load response.

    python benchmarks/response.py                      # both scenes
    python benchmarks/response.py --cases cosserat     # the hexagonal packing only

For each packing scene, one table: the continuum (classical, the packing's isotropic
estimate; Cosserat, its Voigt moduli) by the state laid on it (``total``: the loaded
packing with its resting pre-stress against the slab carrying the packing's weight;
``response``: the loaded packing less its resting state, :func:`micro.load_response`,
against the weightless slab), with ``err_floor``, ``err_cg``, ``err_bulk``
(:mod:`compare.measures`) and the wall time of each pipeline run
(:func:`compare.pipeline.run`, the micro solve included).  Then the weight-state claim:
the lateral ratio ``int sxx / int szz`` of the resting state over the slab's centre
(:func:`compare.measures.lateral_ratio`) beside the continuum's weight state, ``C12/C22``
of each set of moduli; and the same ratio of the continuum's own weight state, solved
(the slab with its weight and no force), as a check of ``C12/C22``.

Scenes: ``scenes/frictional_cosserat.toml`` (hexagonal 41 x 21, 80 weights at 75 deg) as it
is; ``scenes/frictional_dem.toml`` (the paper's poured 80 x 29 packing, LAMMPS) with its
near pairs (``micro.near_contacts(pk, 0.1)``) and a force it takes (``--dem-force``, 30
weights at 90 deg by default): the scene's 150 weights find no static state of the
poured packing (the scene file's "Known limit").
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np

import micro
from compare import measures as M
from compare import pipeline as P
from continuum import PointForce, Slab
from continuum import solve as fe_solve
from slab import scene
from slab.plan import make_plan

SCENES = os.path.join(os.path.dirname(_HERE), "scenes")
MODELS = ("classical", "cosserat")
STATES = ("total", "response")


def _pairing(name, force=None, angle=None):
    sc = scene.load(os.path.join(SCENES, f"{name}.toml"))
    values = {}
    if force is not None:
        values["load.magnitude"] = force
    if angle is not None:
        values["load.angle"] = angle
    if values:
        sc = sc.with_values(values)
    pr = make_plan(sc).pairing
    # the Cosserat scene names its model; the DEM scene has no bulk output: both get the
    # bulk measure and a continuum at the scenes' default accuracy
    cont = pr.continuum if pr.continuum is not None else P.ContinuumPlan("fe", order=2, rtol=1e-2)
    if cont.method != "fe":
        cont = P.ContinuumPlan("fe", order=2, rtol=cont.rtol or 1e-2)
    cg = pr.coarse_grain or P.CoarseGrainPlan(1.0)
    return sc, dataclasses.replace(pr, continuum=cont, coarse_grain=cg, measures=M.NAMES, grid=None,
                                   floor_points=None, force_distribution=False, strong_forces=False)


def _weight_ratio(slab, width, kernel):
    """``int sxx / int szz`` of the slab's own weight state (its weight, a vanishing force),
    over the region of :func:`compare.measures.lateral_ratio`."""
    sol = fe_solve(slab, PointForce(1e-12 * slab.gravity * slab.width * slab.height, 90.0), order=2, rtol=1e-3)
    fx, zl, zh = M.LATERAL_REGION
    X, Z = np.meshgrid(np.linspace(-fx * slab.width, fx * slab.width, 21),
                       np.linspace(zl * slab.height, zh * slab.height, 11))
    s = np.asarray(sol.stress(np.column_stack([X.ravel(), Z.ravel()])))
    return float(s[:, 0].sum() / s[:, 1].sum())


def case(label, name, pk, force=None, angle=None):
    sc, base = _pairing(name, force, angle)
    ld = base.load
    print(f"\n## {label}: {sc.name}, {pk.n_particles} disks, F = {ld.magnitude:g} weights at {ld.angle:g} deg, "
          f"{ld.increments} increments, CG width {base.coarse_grain.width:g}")
    print(f"{'continuum':>10} {'state':>9} {'err_floor':>10} {'err_cg':>8} {'err_bulk':>9} {'wall s':>7}")
    ratios = {}
    for model in MODELS:
        cont = dataclasses.replace(base.continuum, model=model, floor_rotation="fixed")
        for state in STATES:
            pr = dataclasses.replace(base, continuum=cont, state=state)
            t0 = time.perf_counter()
            out = P.run(pr, network=pk, warn=False)
            dt = time.perf_counter() - t0
            print(f"{model:>10} {state:>9} {out.measure('err_floor'):10.4f} {out.measure('err_cg'):8.4f} "
                  f"{out.measure('err_bulk'):9.4f} {dt:7.1f}", flush=True)
            if state == "response":
                ratios[model] = (out.info["lateral_ratio"], out.slab.material)
            else:
                ratios.setdefault("weighted", {})[model] = out.slab
    rest = ratios["classical"][0]["rest"]
    print(f"\nlateral ratio sxx/szz over |x| <= L/4, h/4 <= z <= 3h/4: resting packing {rest:.4f}")
    for model in MODELS:
        lr, mat = ratios[model]
        slab = ratios["weighted"][model]
        solved = _weight_ratio(Slab(slab.width, slab.height, mat, floor=slab.floor, walls=slab.walls,
                                    gravity=slab.gravity), base.coarse_grain.width, base.coarse_grain.kernel) \
            if model == "classical" else float("nan")
        extra = f", its weight state solved: {solved:.4f}" if np.isfinite(solved) else ""
        print(f"  {model:>9} continuum weight state C12/C22 = {lr['continuum']:.4f}{extra}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="cosserat,dem", help="comma-separated: cosserat, dem")
    ap.add_argument("--dem-force", type=float, default=30.0, help="force on the poured packing (mean weights)")
    ap.add_argument("--dem-gaps", type=float, default=0.1, help="near pairs of the poured packing (diameters)")
    args = ap.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    with results.record("response", argv):
        if "cosserat" in cases:
            _, pr = _pairing("frictional_cosserat")
            case("hexagonal packing", "frictional_cosserat", pr.micro.build())
        if "dem" in cases:
            _, pr = _pairing("frictional_dem")
            t0 = time.perf_counter()
            pk = pr.micro.build()
            print(f"\npoured packing: {pk.n_particles} disks in {time.perf_counter() - t0:.1f} s (cache: "
                  f"{P.packing_cache_dir()})")
            near = micro.near_contacts(pk, args.dem_gaps)
            print(f"near pairs within {args.dem_gaps:g} d: {near.meta['near_pairs']} pairs, "
                  f"{near.meta['near_walls']} wall contacts added")
            case("poured packing", "frictional_dem", near, force=args.dem_force)
        print(f"\nload average at the end: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
