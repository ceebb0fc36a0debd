"""Where the time of a small high-order FE solve goes: ``solve(slab, force, rtol=1e-5)`` on the
isotropic slab L = 4h (a P6 level and its P7 check on one hp mesh, a few thousand unknowns),
the case timed side by side with NGSolve in ``benchmarks/fe_knob.py``.

Tables, in the order printed:

- the CPU time per stage of one solve (mean over ``--solves`` warm solves after three
  warm-up ones; ``--clear``: the mesh cache emptied before each solve, so that meshing is
  counted as in ``fe_knob.py``), measured by wrapping the stages' functions with CPU timers
  (nested stages are counted in their callers as well);
- the static condensation's element solve ``K_ii^-1 [K_ib | f_i]``
  (:class:`continuum.assembly.Condensed`): numpy's batched ``solve`` (what the library
  uses) against the batched Cholesky with triangular sweeps over the interior rows that it
  replaced, for the interior blocks of P3 to P7 and 10^2 to 10^4 elements.

    python benchmarks/fe_overhead.py [--solves 30] [--clear]

Run it with ``OMP_NUM_THREADS=1`` (the stage times are single-thread CPU times).  Results go
to ``benchmarks/results/fe_overhead.txt`` as well.
"""

from __future__ import annotations

import argparse
import collections
import importlib
import importlib.util
import os
import sys
import time
import timeit

# run as a script, this folder is sys.path[0] and this file would shadow the continuum package
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np  # noqa: E402

import meshes  # noqa: E402
from continuum import Material, PointForce, Slab, solve  # noqa: E402

#: (module, attribute, label): the stages timed (a function or a class, looked up where its
#: callers look it up)
STAGES = (
    ("meshes.slab_mesh", "_generate", "meshing (gmsh)"),
    ("continuum.single", "assemble_and_solve", "assemble_and_solve (all of it)"),
    ("core.linsolve", "solve_deflated", "  solve_deflated"),
    ("core.linsolve", "SpluFactor", "    SuperLU factorisation"),
    ("continuum.assembly", "Condensed.matrix", "  condensed global matrix (scatter)"),
    ("continuum.assembly", "Condensed", "  static condensation (element solves)"),
    ("continuum.fem", "DofBasis", "  scikit-fem bases (dof layout)"),
    ("continuum.assembly", "elastic_elements", "  element matrices"),
    ("continuum.fem", "_mirror", "  mirror map of the unknowns"),
    ("continuum.fem", "deflation_modes", "  rigid-body modes"),
    ("continuum.fem", "_free_motions", "  free rigid motions (SVD)"),
    ("continuum.fem", "essential_dofs", "  held dofs"),
    ("continuum.single", "ContinuumSolution", "solution (floor traction recovery)"),
    ("continuum.solution", "ContinuumSolution.floor_stress", "floor stress at the dense points"),
    ("continuum.accuracy", "plan_level", "planning the level"),
    ("continuum.accuracy", "dense_floor_x", "dense floor points"),
)


def _timed(table, label, f):
    def g(*args, **kwargs):
        c0 = time.process_time()
        try:
            return f(*args, **kwargs)
        finally:
            table[label] += time.process_time() - c0
    return g


def stage_table(n_solves, clear):
    slab, force = Slab(4.0, 1.0, Material.isotropic(1.0, 0.3)), PointForce(1.0, 90.0)
    table = collections.defaultdict(float)
    undo = []
    for mod_name, attr, label in STAGES:
        owner = importlib.import_module(mod_name)
        *path, name = attr.split(".")
        for p in path:
            owner = getattr(owner, p)
        f = getattr(owner, name)
        undo.append((owner, name, f))
        setattr(owner, name, _timed(table, label, f))
    try:
        for _ in range(3):
            if clear:
                meshes.clear_cache()
            sol = solve(slab, force, rtol=1e-5)
        table.clear()
        c0, t0 = time.process_time(), time.perf_counter()
        for _ in range(n_solves):
            if clear:
                meshes.clear_cache()
            sol = solve(slab, force, rtol=1e-5)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    finally:
        for owner, name, f in undo:
            setattr(owner, name, f)
    lv = "+".join(f"P{v['order']}/P{v['estimator']['order']}" for v in sol.info["levels"])
    print(f"\n== CPU time per stage of solve(iso nu=0.3 L=4h, rtol=1e-5): {lv}, {sol.info['n_dofs']} unknowns, "
          f"mean of {n_solves} solves{', mesh cache emptied before each' if clear else ', meshes cached'} ==")
    print(f"{'stage':44s} {'ms':>7s}")
    print(f"{'the whole solve (CPU)':44s} {cpu / n_solves * 1e3:7.2f}   (wall {wall / n_solves * 1e3:.2f} ms, "
          f"load average {os.getloadavg()[0]:.1f})")
    for _, _, label in STAGES:
        print(f"{label:44s} {table[label] / n_solves * 1e3:7.2f}")


def _cholesky_sweeps(K, B):
    """``K^-1 B`` by a batched Cholesky and triangular sweeps over the rows (the former code)."""
    L = np.linalg.cholesky(K)
    d = 1.0 / np.diagonal(L, axis1=1, axis2=2)
    m = L.shape[-1]
    Y = np.empty_like(B)
    Y[:, 0, :] = B[:, 0, :] * d[:, 0, None]
    for j in range(1, m):
        Y[:, j, :] = (B[:, j, :] - np.matmul(L[:, j:j + 1, :j], Y[:, :j, :])[:, 0, :]) * d[:, j, None]
    U = np.ascontiguousarray(L.transpose(0, 2, 1))
    X = np.empty_like(B)
    X[:, m - 1, :] = Y[:, m - 1, :] * d[:, m - 1, None]
    for j in range(m - 2, -1, -1):
        X[:, j, :] = (Y[:, j, :] - np.matmul(U[:, j:j + 1, j + 1:], X[:, j + 1:, :])[:, 0, :]) * d[:, j, None]
    return X


def condensation_table():
    print("\n== static condensation: K_ii^-1 [K_ib | f_i] for all elements (random SPD blocks, seeded) ==")
    print(f"{'order':>5s} {'elements':>8s} {'interior':>8s} {'columns':>7s} {'cholesky+sweeps ms':>18s} "
          f"{'numpy solve ms':>14s} {'ratio':>6s} {'max |diff|':>10s}")
    rng = np.random.default_rng(0)
    for k in (3, 4, 5, 6, 7):
        m, r = (k - 1) * (k - 2), 6 * k + 1  # interior vector dofs; boundary dofs and the load
        for ne in (100, 1000, 10000):
            A = rng.standard_normal((ne, m, m))
            K = A @ A.transpose(0, 2, 1) + m * np.eye(m)
            B = rng.standard_normal((ne, m, r))
            reps = max(1, 2000 // ne)
            t_old = min(timeit.repeat(lambda K=K, B=B: _cholesky_sweeps(K, B), number=reps, repeat=5)) / reps
            t_new = min(timeit.repeat(lambda K=K, B=B: np.linalg.solve(K, B), number=reps, repeat=5)) / reps
            diff = float(np.max(np.abs(_cholesky_sweeps(K, B) - np.linalg.solve(K, B))))
            print(f"{k:5d} {ne:8d} {m:8d} {r:7d} {t_old * 1e3:18.3f} {t_new * 1e3:14.3f} {t_old / t_new:6.2f} "
                  f"{diff:10.1e}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--solves", type=int, default=30, help="timed solves (after three warm-up ones)")
    ap.add_argument("--clear", action="store_true", help="empty the mesh cache before each solve")
    args = ap.parse_args(argv)
    if args.solves < 1:
        ap.error(f"--solves must be at least 1, got {args.solves}")
    with results.record("fe_overhead", argv):
        stage_table(args.solves, args.clear)
        condensation_table()


if __name__ == "__main__":
    main()
