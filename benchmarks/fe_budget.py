"""The FE work budget: predicted unknowns and memory beside the measured ones (a benchmark).

Each case is solved in a fresh process (``continuum.solve`` on a fixed mesh, solver
``"auto"``), which reports the mesh it made, its unknowns, wall time and peak resident memory
above the process's resident memory before the solve (``ru_maxrss``); the parent prints
``continuum.budget.predict`` of the same mesh spec beside them, and the ratios.  The
constants of :mod:`continuum.budget` are fitted to this table.  Also timed: the refusals
of two cases beyond the default budget (an L/h = 1000 slab on the default mesh, which
reached 7.6 GB before dying with MemoryError, and a substrate slab of width 1e300).

    python benchmarks/fe_budget.py [--quick]

Results go to ``benchmarks/results/fe_budget.txt`` as well.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

from continuum import Floor, Material, Slab, budget, series, solve  # noqa: E402
from continuum.fem import wants_mixed  # noqa: E402
from continuum.resolution import mesh_spec  # noqa: E402

CHILD = r"""
import json, resource, sys, time
from continuum import Floor, Material, Slab, solve
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096
L, order, res, floor = json.loads(sys.argv[1])
fl = Floor.rigid() if floor == "rigid" else Floor.substrate(Material.isotropic(0.2, 0.3), 0.5)
slab = Slab(L, 1.0, Material.lattice(1.0, 1.0), floor=fl)
solve(Slab(2.0, 1.0, Material.lattice(1.0, 1.0)), order=1, resolution=0.2)  # imports and solver start-up
base = rss()
t = time.perf_counter()
sol = solve(slab, order=order, resolution=res, max_memory=1e12)
dt = time.perf_counter() - t
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"elements": sol.info["n_elements"], "dofs": len(sol._fe.x), "seconds": dt,
                  "memory": peak - base, "solver": sol.info["solver"]}))
"""

CASES = [  # (L, order, resolution, floor)
    (4.0, 1, 2.0, "rigid"),
    (4.0, 2, 1.0, "rigid"),
    (4.0, 2, 3.0, "rigid"),
    (4.0, 2, 6.0, "rigid"),
    (40.0, 2, 2.0, "rigid"),
    (4.0, 3, 3.0, "rigid"),
    (4.0, 4, 2.0, "rigid"),
    (4.0, 2, 3.0, "substrate"),
]
QUICK = [CASES[1], CASES[2], CASES[5]]


def predicted(L, order, res, floor):
    fl = Floor.rigid() if floor == "rigid" else Floor.substrate(Material.isotropic(0.2, 0.3), 0.5)
    slab = Slab(L, 1.0, Material.lattice(1.0, 1.0), floor=fl)
    return budget.predict(mesh_spec(slab, res, order=order), order, wants_mixed(slab.material.matrix))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="three cases only")
    args = ap.parse_args(argv)
    with results.record("fe_budget", sys.argv[1:]):
        print("case (L/h, order, resolution, floor)   elements pred/meas   unknowns pred/meas   "
              "memory MB pred/meas  ratio   time s  solver")
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.dirname(_HERE), os.environ.get("PYTHONPATH", "")]))
        for case in (QUICK if args.quick else CASES):
            p = predicted(*case)
            out = subprocess.run([sys.executable, "-c", CHILD, json.dumps(case)], capture_output=True, text=True,
                                 env=env, check=True)
            m = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{case[0]:6g} P{case[1]} r={case[2]:<4g} {case[3]:9s}   {p['elements']:9.0f} {m['elements']:9d}  "
                  f"{p['dofs']:9.0f} {m['dofs']:9d}   {p['memory'] / 1e6:8.0f} {m['memory'] / 1e6:8.0f}  "
                  f"{p['memory'] / max(m['memory'], 1):5.2f}  {m['seconds']:7.1f}  {m['solver']}")
        print()
        print("refusals before meshing (default budget max_memory = "
              f"{budget.MAX_MEMORY / 1e9:g} GB):")
        for what, call in [
            ("solve(Slab(1000, 1, lattice(1, 1)))",
             lambda: solve(Slab(1000.0, 1.0, Material.lattice(1.0, 1.0)))),
            ("series.solve(Slab(1e300, 10, iso, substrate))",
             lambda: series.solve(Slab(1e300, 10.0, Material.isotropic(1.0, 0.25),
                                       floor=Floor.substrate(Material.isotropic(0.2, 0.3), 5.0)),
                                  None or __import__("continuum").PointForce())),
        ]:
            t = time.perf_counter()
            try:
                call()
                msg = "not refused"
            except ValueError as exc:
                msg = str(exc)
            print(f"  {what}: {time.perf_counter() - t:.2f} s: {msg}")


if __name__ == "__main__":
    main()
