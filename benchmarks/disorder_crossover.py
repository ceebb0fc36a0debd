"""The crossover of the disordered network (disorder 0.02, cutoff 1.02: the seed's 12 %
dilution) decomposed: noise of one realisation, systematic part of the ensemble mean, and
the error of the perfect lattice's moduli, at the contacts and coarse-grained over a
width that grows with the slab.

    python benchmarks/disorder_crossover.py [--rows 8 16 32 64 128] [--seeds 1024 512 256 128 32]
                                            [--cg-fraction 0.125] [--figure benchmarks/results]

``--seeds``: one number (every size) or one per size.  Prints one row per size and scale,
the fitted exponents of ``err = A (h/d)^p`` (with their standard errors) and the same
study on the perfect lattice (its distance is the lattice's discreteness alone); writes
``benchmarks/results/disorder_crossover.txt`` and the figure
``disorder_crossover.png`` / ``.pdf``.  Measures: ``err_floor`` (contacts) and ``err_cg``
at ``w = cg_fraction h`` of :mod:`compare.measures`; the parts are defined in
:func:`compare.ensemble.disorder_crossover`.
"""

import argparse
import importlib.util
import os
import sys
import time

# benchmarks/micro.py would shadow the micro package
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import compare  # noqa: E402
from continuum import Material  # noqa: E402

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--rows", type=int, nargs="+", default=[8, 16, 32, 64, 128])
p.add_argument("--seeds", type=int, nargs="+", default=[1024, 512, 256, 128, 32])
p.add_argument("--disorder", type=float, default=0.02)
p.add_argument("--cutoff", type=float, default=1.02)
p.add_argument("--cg-fraction", type=float, default=0.125)
p.add_argument("--figure", default=os.path.join(_HERE, "results"), help="folder of the figure ('' for none)")
a = p.parse_args()
if len(a.seeds) not in (1, len(a.rows)):
    p.error(f"--seeds: one number or one per size ({len(a.rows)}), got {len(a.seeds)}")
seeds = {r: range(n) for r, n in zip(a.rows, a.seeds * len(a.rows) if len(a.seeds) == 1 else a.seeds)}

SCALES = (("", "contacts"), ("cg_", f"cg w={a.cg_fraction:g}h"))
COLS = ("single_effective_median", "single_lattice", "single_effective", "mean_effective", "noise", "fluctuation",
        "systematic_effective", "moduli")


def cell(t, key):
    se = t.get(key + "_stderr")
    return f"{t[key]:.4f}" + (f"+-{se:.4f}" if se is not None else "")


with results.record("disorder_crossover"):
    t0 = time.perf_counter()
    res = compare.ensemble.disorder_crossover(a.rows, seeds, disorder=a.disorder, cutoff=a.cutoff,
                                              cg_fraction=a.cg_fraction)
    t_study = time.perf_counter() - t0
    ref = compare.ensemble.disorder_crossover(a.rows, [0, 1], disorder=0.0, cutoff=None, cg_fraction=a.cg_fraction)
    print(f"disorder {a.disorder}, cutoff {a.cutoff}, rigid floor, roller walls, L/h = 2, unit point force at 90 deg; "
          f"seeds per size { {r: len(s) for r, s in seeds.items()} }")
    print(f"realisations with a bond force above {res['params']['max_force']:g} F (a near-mechanism at the load) are "
          "left out of the means (column out) and kept in the medians")
    print("parts (compare.ensemble.disorder_crossover): fluctuation = one realisation minus the ensemble mean; "
          "systematic_effective = ensemble mean minus its effective continuum, sampling noise removed "
          "(+- bootstrap); moduli = lattice-moduli continuum minus effective-moduli continuum; "
          "noise = standard error of the ensemble mean")
    C11_lat = Material.lattice(1.0, 1.0).C11
    for prefix, label in SCALES:
        print(f"\n[{label}]")
        print(f"{'rows':>5} {'h/d':>7} {'w/d':>6} {'n':>4} {'out':>3} {'max f/F':>8} "
              + " ".join(f"{c:>22}" for c in COLS) + f" {'perfect lattice':>15}")
        for t, r in zip(res["table"], ref["table"]):
            print(f"{t['rows']:5d} {t['h']:7.2f} {t['width_cg'] if prefix else 0:6.2f} {t['n_seeds']:4d} "
                  f"{t['n_outliers']:3d} {t['max_bond_force']:8.3g} "
                  + " ".join(f"{cell(t, prefix + c):>22}" for c in COLS) + f" {r[prefix + 'mean_effective']:15.4f}")
    print("\neffective moduli (ensemble means, periodic closures) against the perfect lattice's:")
    print(f"{'rows':>5} {'C11/C11_lat':>11} {'C22/C11':>8} {'C12/C11':>8} {'C66/C11':>8}   (perfect: 1, 1, 1/3, 1/3)")
    for t in res["table"]:
        print(f"{t['rows']:5d} {t['C11_eff'] / C11_lat:11.3f} {t['C22_eff'] / t['C11_eff']:8.3f} "
              f"{t['C12_eff'] / t['C11_eff']:8.3f} {t['C66_eff'] / t['C11_eff']:8.3f}")
    print("\nfitted exponents p of err = A (h/d)^p (compare.crossover.fit_power_law, +- standard error):")
    for name, fits in (("disordered", res["fit"]), ("perfect lattice", ref["fit"])):
        for m, f in fits.items():
            if f is not None and (name == "disordered" or m.endswith("mean_effective")):
                print(f"  {name:>15} {m:>24}: p = {f['exponent']:+.3f} +- {f['exponent_stderr']:.3f}  "
                      f"A = {f['prefactor']:.3g}  (h/d = {f['h_range'][0]:.3g} to {f['h_range'][1]:.3g}, "
                      f"{f['n_points']} sizes)")
            elif f is None and name == "disordered":
                print(f"  {name:>15} {m:>24}: not fitted (a size within its noise)")
    print(f"\nstudy {t_study:.1f} s, perfect-lattice reference {time.perf_counter() - t0 - t_study:.1f} s "
          f"(per size: {', '.join(format(t['seconds'], '.0f') for t in res['table'])} s)")
    if a.figure:
        print("figure:", " ".join(compare.ensemble.plot_decomposition(res, a.figure, reference=ref)))
