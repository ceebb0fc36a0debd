"""The seed's disordered ensemble, for every reading of "displaced by +-0.04 d".

Triangular lattice points (31 columns x 35 rows = 1085 particles, a square patch,
``layout="staggered"``) displaced at random, connected below ``1.02 d`` with rest length
= initial length and equal stiffness; 1 % isotropic compression of the boundary
particles.  Prints, per reading, the dilution (fraction of the perfect lattice's bonds
missing), the fraction of tensile forces and the fitted slope of ``log P(f/<f>)`` (seed:
~12 %, few tensile, -3.8).

    python benchmarks/micro_disorder.py [--systems 100]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time

# benchmarks/micro.py would shadow the micro package: keep this folder off the path
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np  # noqa: E402

import micro  # noqa: E402
from micro.distribution import force_distribution  # noqa: E402

READINGS = [
    ("uniform", 0.04, "each coordinate uniform in [-0.04, 0.04]"),
    ("uniform", 0.02, "each coordinate uniform in [-0.02, 0.02] (0.04 = full width)"),
    ("sign", 0.04, "each coordinate exactly +-0.04, random sign"),
    ("gaussian", 0.04, "each coordinate normal, sd 0.04"),
    ("radial", 0.04, "displacement of length 0.04, random direction"),
]


def ensemble(kind, amplitude, systems, seed0=0, columns=31, rows=35, tail_from=2.0):
    """Mean dilution, force distribution and the number of systems that could not be
    solved (a mechanism the generic rigidity test cannot see: non-generic positions)."""
    forces, dil, failed = [], [], 0
    for s in range(systems):
        net = micro.triangular_lattice(columns, rows, disorder=amplitude, cutoff=1.02, seed=seed0 + s,
                                       disorder_kind=kind, layout="staggered")
        dil.append(micro.dilution(net))
        try:
            sol = micro.compress(net, strain=0.01)
        except micro.SingularStiffnessError:
            failed += 1
            continue
        forces.append(sol.bond_forces[sol.bond_forces != 0])
    d = force_distribution(forces, tail_from=tail_from)
    return float(np.mean(dil)), d, failed


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--systems", type=int, default=100)
    p.add_argument("--tail-from", type=float, default=2.0, help="start of the fitted tail, in <f>")
    args = p.parse_args(argv)
    print(f"{args.systems} systems of 1085 particles, tail fit from f/<f> = {args.tail_from}")
    print(f"{'reading':<62} {'dilution':>9} {'tensile':>8} {'slope':>14} {'tail':>12} {'failed':>6} {'s':>6}")
    for kind, a, text in READINGS:
        t = time.perf_counter()
        dil, d, failed = ensemble(kind, a, args.systems, tail_from=args.tail_from)
        print(f"{text:<62} {100 * dil:8.1f}% {100 * d.tensile_fraction:7.2f}% "
              f"{d.slope:7.2f} +-{d.slope_error:4.2f} {d.tail_range[0]:5.2f}-{d.tail_range[1]:<5.2f} "
              f"{failed:6d} {time.perf_counter() - t:6.1f}")


if __name__ == "__main__":
    with results.record("micro_disorder"):
        main()
