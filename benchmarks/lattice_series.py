"""Exact lattice Green's functions at any size: ``micro.series.floor_forces`` against the
sparse solve of the same lattice (``micro.solve(..., walls="mirror")``), and alone up to
10^8 particles.

    python benchmarks/lattice_series.py               # side by side 10^3 .. 10^5, series to 10^8
    python benchmarks/lattice_series.py --big         # side by side up to 10^6 (20-120 s, 3-7 GB)
    python benchmarks/lattice_series.py --max 1e9     # series further

Lattices of aspect ``L/h = 2`` (``columns = 2 h + 1``, ``h = (rows - 1) sqrt(3)/2``), a
vertical unit force.  Each case runs in a fresh process, so its peak resident memory (the
process's, imports included: about 100 MB for numpy and scipy alone) is its own.  Columns:

- side by side: time of the sparse solve (network built and solved) and of the series,
  their ratio, the peak memory of each, and the largest difference of the floor forces
  relative to the largest force;
- one row (``micro.series.row_response``) at the largest size: the bottom, middle and top
  rows (the top row keeps every mode: the rows below it carry no load to decay);
- crossover reach: the series against ``continuum.series`` on the equivalent slab up to
  ``h = 10^4 d``, the difference times ``h`` (about constant: it falls as ``1/h``);
- series alone: time, peak memory, how many of the ``columns`` Fourier modes were still
  live at the floor (the others decayed below ``micro.series.DROP`` on the way down), and
  the time with no mode dropped (``DROP = 0``, every mode swept through every row) with the
  largest difference the dropping makes.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import resource
import subprocess
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)


def lattice_for(n):
    """``(columns, rows)`` of about ``n`` particles at ``L/h = 2``."""
    rows = max(2, int(round(math.sqrt(n / math.sqrt(3)))))
    h = (rows - 1) * math.sqrt(3) / 2
    return int(round(2 * h)) | 1, rows


def child_sparse(n, K1, floor):
    import time

    import numpy as np

    import micro

    c, r = lattice_for(n)
    t0 = time.perf_counter()
    net = micro.triangular_lattice(c, r, K1=K1, K2=1.0)
    sol = micro.solve(net, floor=floor, walls="mirror")
    x, fz = sol.floor_forces()
    t1 = time.perf_counter()
    xs, fs = micro.series.floor_forces(c, r, K1, 1.0, floor)
    diff = float(np.abs(fs - fz).max() / np.abs(fz).max()) if np.array_equal(xs, x) else float("nan")
    return dict(columns=c, rows=r, particles=net.n_particles, time=t1 - t0, solver=sol.info["solver"], diff=diff)


def child_series(n, K1, floor, drop=None):
    """The series at its default ``drop``; with ``drop`` given, timed at that ``drop`` and
    compared with the default (the default's time is not reported then)."""
    import time

    import numpy as np

    import micro

    c, r = lattice_for(n)
    kw = {} if drop is None else dict(drop=drop)
    t0 = time.perf_counter()
    res = micro.series.floor_response(c, r, K1, 1.0, floor, **kw)
    t1 = time.perf_counter()
    out = dict(columns=c, rows=r, particles=res.info["n_particles"], time=t1 - t0,
               live=res.info["modes_live_at_floor"], modes=res.info["modes"], sum=float(res.fz.sum()))
    if drop is not None:
        ref = micro.series.floor_response(c, r, K1, 1.0, floor)
        out["diff"] = float(np.abs(ref.fz - res.fz).max() / np.abs(res.fz).max())
    return out


def child_row(n, K1, floor, which):
    import time

    import micro

    c, r = lattice_for(n)
    row = {"bottom": 0, "middle": r // 2, "top": r - 1}[which]
    t0 = time.perf_counter()
    res = micro.series.row_response(c, r, row, K1, 1.0, floor)
    t1 = time.perf_counter()
    return dict(columns=c, rows=r, row=row, particles=res.info["n_particles"], time=t1 - t0,
                live=res.info["modes_live"], modes=res.info["modes"],
                load_displacement=float(-res.displacements[res.x == 0.0, 1][0]) if which == "top" else None)


def run(kind, n, K1, floor, drop=None):
    args = [sys.executable, os.path.abspath(__file__), "--child", kind, repr(n), repr(K1), json.dumps(floor)]
    if drop is not None:
        args.append(drop if isinstance(drop, str) else repr(drop))
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode:
        raise RuntimeError(p.stderr[-2000:])
    return json.loads(p.stdout.strip().splitlines()[-1])


def _label(floor):
    return floor if isinstance(floor, str) else f"winkler({floor[1]:g},{floor[2]:g})"


def _floor_arg(s):
    v = json.loads(s)
    return tuple(v) if isinstance(v, list) else v


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", action="store_true", help="side by side up to 1e6 particles")
    ap.add_argument("--max", type=float, default=1e8, help="largest series size (particles)")
    ap.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        kind, n, K1, floor = a.child[:4]
        drop = float(a.child[4]) if len(a.child) > 4 and kind != "row" else None
        if kind == "row":
            res = child_row(float(n), float(K1), _floor_arg(floor), a.child[4])
        elif kind == "reach":
            res = child_reach(float(n), float(K1), _floor_arg(floor))
        else:
            f = child_sparse if kind == "sparse" else child_series
            res = f(float(n), float(K1), _floor_arg(floor), *(() if kind == "sparse" else (drop,)))
        res["peak_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps(res))
        return

    cases = [(1.0, "rigid"), (0.01, "rigid"), (1.0, ["winkler", 0.5, 0.5])]
    print("side by side: sparse solve (walls='mirror') vs micro.series, the same lattice")
    print(f"{'K1/K2':>6} {'floor':>16} {'particles':>10} {'sparse s':>9} {'series s':>9} {'ratio':>7} "
          f"{'sparse MB':>9} {'series MB':>9} {'max |diff|':>10}  solver")
    sizes = [1e3, 1e4, 1e5] + ([1e6] if a.big else [])
    for K1, floor in cases:
        for n in sizes:
            sp = run("sparse", n, K1, floor)
            se = run("series", n, K1, floor)
            print(f"{K1:6g} {_label(floor):>16} {sp['particles']:10d} {sp['time']:9.3f} {se['time']:9.4f} "
                  f"{sp['time'] / se['time']:7.0f} {sp['peak_MB']:9.0f} {se['peak_MB']:9.0f} {sp['diff']:10.1e}  "
                  f"{sp['solver']}")
    print()
    print("series alone (time and peak memory of the whole process); 'no drop': every mode through every row")
    print(f"{'K1/K2':>6} {'floor':>16} {'columns':>7} {'rows':>6} {'particles':>11} {'time s':>8} {'peak MB':>8} "
          f"{'live/modes':>12} {'no drop s':>9} {'no-drop MB':>10} {'drop diff':>9}")
    n = 1e6
    while n <= a.max * 1.0001:
        for K1, floor in cases:
            se = run("series", n, K1, floor)
            nd = run("series", n, K1, floor, drop=0.0)
            print(f"{K1:6g} {_label(floor):>16} {se['columns']:7d} {se['rows']:6d} {se['particles']:11d} "
                  f"{se['time']:8.2f} {se['peak_MB']:8.0f} {se['live']:>5d}/{se['modes']:<6d} {nd['time']:9.2f} "
                  f"{nd['peak_MB']:10.0f} {nd['diff']:9.1e}")
        n *= 10
    n = n / 10
    print()
    print("one row (micro.series.row_response: displacements and bond forces), K1/K2 = 1, rigid floor")
    print(f"{'row':>8} {'particles':>11} {'time s':>8} {'peak MB':>8} {'live/modes':>12}")
    for which in ("bottom", "middle", "top"):
        ro = run("row", n, 1.0, "rigid", which)
        print(f"{which:>8} {ro['particles']:11d} {ro['time']:8.2f} {ro['peak_MB']:8.0f} {ro['live']:>5d}/{ro['modes']:<6d}")
    print()
    print("crossover reach: isotropic lattice on a rigid floor at L/h = 2 against continuum.series on its")
    print("equivalent slab (relative L2 floor-stress difference over every contact, corners included)")
    print(f"{'h/d':>8} {'particles':>11} {'series s':>9} {'continuum s':>11} {'difference':>10} {'x h':>7}")
    for h in (1e2, 1e3, 1e4):
        ro = run("reach", h, 1.0, "rigid")
        print(f"{ro['h']:8.0f} {ro['particles']:11d} {ro['time']:9.2f} {ro['time_continuum']:11.2f} "
              f"{ro['difference']:10.2e} {ro['difference'] * ro['h']:7.3f}")


def child_reach(h, K1, floor):
    """The lattice of height ``h`` at ``L/h = 2`` against the continuum series."""
    import time
    import warnings

    import numpy as np

    import micro
    from continuum import PointForce, series

    r = int(round(h / (math.sqrt(3) / 2))) + 1
    c = int(round(2 * (r - 1) * math.sqrt(3) / 2)) | 1
    t0 = time.perf_counter()
    res = micro.series.floor_response(c, r, K1, 1.0, floor)
    t1 = time.perf_counter()
    slab = micro.series.equivalent_slab(c, r, K1, 1.0, floor)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = series.floor_stress(slab, PointForce(1.0, 90.0), res.x)
    t2 = time.perf_counter()
    return dict(h=slab.height, particles=res.info["n_particles"], time=t1 - t0, time_continuum=t2 - t1,
                difference=float(np.linalg.norm(res.stress - s) / np.linalg.norm(s)))


if __name__ == "__main__":
    if "--child" in sys.argv:  # one case of a run, in its own process: its output is the parent's
        main()
    else:
        with results.record("lattice_series"):
            main()
