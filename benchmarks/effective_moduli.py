"""Effective moduli of disordered networks (disorder 0.02, cutoff 1.02), 10^3 to 10^5
particles: time of the periodic closure, factorisation and the three relaxations, per
solver side by side, and the moduli against the perfect lattice's.

    python benchmarks/effective_moduli.py [--max 100000] [--solvers pardiso splu]

Target (issue 11): 10^5 particles in <= 30 s.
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


import micro  # noqa: E402
from continuum import Material  # noqa: E402
from micro.linsolve import have_pardiso  # noqa: E402

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--max", type=int, default=100_000)
p.add_argument("--solvers", nargs="+", default=["pardiso", "splu"] if have_pardiso() else ["splu"])
a = p.parse_args()

with results.record("effective_moduli"):
    ref = Material.lattice(1.0, 1.0)
    print(f"{'N':>8} {'solver':>8} {'build s':>8} {'assemble':>8} {'factor':>8} {'solve':>8} {'total s':>8} "
          f"{'ratio':>6} {'C11/C11_lat':>11} {'C22/C22_lat':>11} {'C66/C66_lat':>11} {'C16/C11':>9} {'relaxed/affine C11':>18}")
    for side in (32, 100, 316):
        n = side * side
        if n > a.max:
            break
        t = time.perf_counter()
        net = micro.triangular_lattice(side, side, disorder=0.02, cutoff=1.02, seed=1, layout="staggered")
        t_build = time.perf_counter() - t
        first = None
        for solver in a.solvers:
            t = time.perf_counter()
            m, info = micro.effective_moduli(net, solver=solver, full_output=True)
            total = time.perf_counter() - t
            first = first or total
            tm = info["timings"]
            print(f"{net.n_particles:8d} {info['solver']:>8} {t_build:8.2f} {tm['assemble']:8.2f} {tm['factorize']:8.2f} "
                  f"{tm['solve']:8.2f} {total:8.2f} {total / first:6.2f} {m.C11 / ref.C11:11.3f} {m.C22 / ref.C22:11.3f} "
                  f"{m.C66 / ref.C66:11.3f} {m.C16 / m.C11:9.1e} {m.C11 / info['affine'][0, 0]:18.3f}")
