"""The hp mesh's fan band measured: floor-stress error versus resolution, P2 to P6, for the
anisotropic lattices whose response is a narrow fan (K1/K2 = 0.1 and 0.01, L = 8h, rigid floor,
roller walls, the force of ``benchmarks/fe_knob.py``), with the place of the largest error.

Error: the maximum of ``|sigma_zz(x, 0) - series|`` over the dense floor points
(``continuum.accuracy.dense_floor_x`` with an 8001-point uniform grid) relative to the series'
peak (``continuum.series``, an independent solution).  Each table is printed for the hp family
as it is (``HP`` of :mod:`continuum.resolution`) and, side by side in the same run, for the band
before it had a spread (``fan_growth = 0.25``, ``fan_spread = 0``: refined only along the fan's
centre line, one element wide), or any ``--variants`` (``fan:fan_growth:fan_spread`` triples).
A last column counts the steps of the resolution where the error did not fall.

    python benchmarks/fe_fan_band.py [--orders 2,3,4,5,6] [--resolutions 0.7,1,1.25,1.5,1.75,2,2.5,3]
                                     [--variants 0.4:0.25:0,0.4:0.1:1]

Results go to ``benchmarks/results/fe_fan_band.txt`` as well.
"""

from __future__ import annotations

import argparse
import importlib.util
import itertools
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np  # noqa: E402

import meshes  # noqa: E402
from continuum import Material, PointForce, Slab, resolution, series  # noqa: E402
from continuum.accuracy import dense_floor_x  # noqa: E402
from continuum.single import solve_once  # noqa: E402

FORCE = PointForce(1.0, 80.0)
CASES = {"K1/K2=0.1": Slab(8.0, 1.0, Material.lattice(0.1, 1.0)),
         "K1/K2=0.01": Slab(8.0, 1.0, Material.lattice(0.01, 1.0))}


def floor_error(slab, order, res):
    """``(error, x of the largest error, unknowns, wall s, CPU s)`` of one hp solve."""
    meshes.clear_cache()
    t0, c0 = time.perf_counter(), time.process_time()
    sol = solve_once(slab, FORCE, order, res, family="hp")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    x = dense_floor_x(slab, sol, order=order, uniform=8001)
    ref = series.floor_stress(slab, FORCE, x)
    e = np.abs(sol.floor_stress(x) - ref) / np.max(np.abs(ref))
    i = int(np.argmax(e))
    return float(e[i]), float(abs(x[i])), sol.info["n_dofs"], wall, cpu


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--orders", default="2,3,4,5,6")
    ap.add_argument("--resolutions", default="0.7,1,1.25,1.5,1.75,2,2.5,3")
    ap.add_argument("--variants", default=None, help="fan:fan_growth:fan_spread triples (default: before, now)")
    args = ap.parse_args(argv)
    orders = [int(v) for v in args.orders.split(",")]
    res = [float(v) for v in args.resolutions.split(",")]
    saved = dict(resolution.HP)
    if args.variants is None:
        variants = [(saved["fan"], 0.25, 0.0), (saved["fan"], saved["fan_growth"], saved["fan_spread"])]
    else:
        variants = [tuple(float(v) for v in t.split(":")) for t in args.variants.split(",")]
    with results.record("fe_fan_band", argv if argv is not None else sys.argv[1:]):
        try:
            for name, slab in CASES.items():
                for fan, growth, spread in variants:
                    resolution.HP.update(fan=fan, fan_growth=growth, fan_spread=spread)
                    print(f"\n== {name}, L=8, rigid, roller; hp mesh fan={fan:g} fan_growth={growth:g} "
                          f"fan_spread={spread:g}: error / |x| of the largest error / unknowns (wall s, CPU s) ==")
                    print(f"{'order':>5s} " + " ".join(f"{'r=' + format(r, 'g'):>26s}" for r in res)
                          + f" {'rises':>5s}")
                    for k in orders:
                        row = [floor_error(slab, k, r) for r in res]
                        rises = sum(b[0] >= a[0] for a, b in itertools.pairwise(row))
                        cells = " ".join(f"{e:8.1e} {x:4.2f} {n:6d} ({w:4.2f},{c:4.2f})" for e, x, n, w, c in row)
                        print(f"{'P' + str(k):>5s} {cells} {rises:5d}", flush=True)
        finally:
            resolution.HP.clear()
            resolution.HP.update(saved)


if __name__ == "__main__":
    main()
