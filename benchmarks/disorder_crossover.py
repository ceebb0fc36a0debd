"""The crossover of the disordered network (disorder 0.02, cutoff 1.02: the seed's 12 %
dilution) measured four ways: single realisations and the ensemble mean, each against
the continuum of the perfect lattice's moduli and of the effective moduli.

    python benchmarks/disorder_crossover.py [--rows 8 16 32 64] [--seeds 16]

Prints one row per size and the fitted exponents of ``err = A (h/d)^p``.  The measure is
``err_floor`` of :mod:`compare.measures` (relative L2 of the floor forces per unit
length against the continuum floor stress).  The cost is dominated by the rattler
analysis of ``micro.solve`` on disordered networks (printed per size).
"""

import argparse
import os
import sys
import time

# benchmarks/micro.py would shadow the micro package
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]

import compare  # noqa: E402

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--rows", type=int, nargs="+", default=[8, 16, 32, 64])
p.add_argument("--seeds", type=int, default=16)
p.add_argument("--disorder", type=float, default=0.02)
p.add_argument("--cutoff", type=float, default=1.02)
a = p.parse_args()

t0 = time.perf_counter()
res = compare.ensemble.disorder_crossover(a.rows, range(a.seeds), disorder=a.disorder, cutoff=a.cutoff)
cols = ("single_lattice", "single_effective", "mean_lattice", "mean_effective", "noise", "systematic_effective")
print(f"disorder {a.disorder}, cutoff {a.cutoff}, rigid floor, roller walls, L/h = 2, {a.seeds} seeds; "
      "measure: err_floor (relative L2, floor forces per length, no coarse-graining)")
print(f"{'rows':>5} {'h/d':>7} {'n':>3} " + " ".join(f"{c:>20}" for c in cols)
      + f" {'C11_eff/C11_lat':>15} {'C12/C11':>8} {'s':>6}")
C11_lat = 2 / 3**0.5 * (1 + 1 / 8)
for t in res["table"]:
    vals = []
    for c in cols:
        se = t.get(c + "_stderr")
        vals.append(f"{t[c]:.3f}" + (f" +- {se:.3f}" if se is not None else "") )
    print(f"{t['rows']:5d} {t['h']:7.2f} {t['n_seeds']:3d} " + " ".join(f"{v:>20}" for v in vals)
          + f" {t['C11_eff'] / C11_lat:15.3f} {t['C12_eff'] / t['C11_eff']:8.3f} {t['seconds']:6.1f}")
print("fitted exponents p of err = A (h/d)^p:")
for m, f in res["fit"].items():
    if f is not None:
        print(f"  {m:>18}: p = {f['exponent']:+.2f} +- {f['exponent_stderr']:.2f}  A = {f['prefactor']:.3f}"
              f"  (h/d = {f['h_range'][0]:.3g} to {f['h_range'][1]:.3g}, {f['n_points']} sizes)")
print(f"total {time.perf_counter() - t0:.1f} s")
