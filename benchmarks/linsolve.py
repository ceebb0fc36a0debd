"""Where ``solver="auto"`` should switch from SuperLU to PARDISO, per use.

For network stiffnesses (harmonic triangular lattices, rigid floor) and finite-element
systems (the default graded meshes of ``continuum.solve``, P2 and P3, at growing
resolution) it times, on the same matrix side by side, SuperLU (factorisation + solve)
and PARDISO once it has started (best of 3 each), and measures PARDISO's start-up (the
first factorisation in a fresh process minus a later one of the same matrix).  It prints
the smallest size from which PARDISO is faster with its start-up already paid ("warm")
and with it still to pay ("cold"): the thresholds of ``core.linsolve.AUTO_PARDISO_FROM``.

    python benchmarks/linsolve.py [--quick]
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

import numpy as np  # noqa: E402

from core import linsolve  # noqa: E402


def network_matrix(particles):
    import micro
    from micro import boundary as bd
    from micro.load import external_forces
    from micro.statics import LinearSystem

    columns = int(round(np.sqrt(particles * 2 / np.sqrt(3)))) | 1
    rows = max(2, int(round(particles / columns)))
    net = micro.triangular_lattice(columns, rows)
    f, _ = external_forces(net)
    fixed, owner, spring = bd.constraints(net, bd.FloorModel("rigid"), "roller")
    red = LinearSystem(net, f, fixed, owner, spring).reduce(np.ones(net.n_bonds, dtype=bool))
    return red["K"], red["rhs"]


def fe_matrix(order, resolution):
    """The free-dof system ``continuum.solve`` factorises (captured at the solver call)."""
    import continuum

    seen = {}
    original = linsolve.solve

    def capture(K, b, method="auto", **kw):
        seen["K"], seen["b"] = K, b
        return original(K, b, "splu", **kw)

    linsolve.solve = capture
    try:
        slab = continuum.Slab(4.0, 1.0, continuum.Material.lattice(1.0, 1.0))
        continuum.solve(slab, order=order, resolution=resolution)
    finally:
        linsolve.solve = original
    return seen["K"], seen["b"]


def packing_matrix(columns, rows):
    """The all-stick stiffness ``kn Gn^T Gn + kt Gt^T Gt`` of a resting hexagonal packing
    (u_x, u_z, theta per disk; the walls and floor hold it)."""
    import micro
    from micro.contact import contacts

    pk = micro.hexagonal_packing(columns, rows, settle=False)
    Gn, Gt = contacts(pk).matrices(pk.n_particles)
    K = (pk.kn * (Gn.T @ Gn) + pk.kt * (Gt.T @ Gt)).tocsr()
    return K, np.ones(K.shape[0])


def orderings(cases):
    """First factorisation and refactorisation, md against nd (CPU s)."""
    print(f"\n{'case':>34} {'unknowns':>9} {'md first':>9} {'md refac':>9} {'nd first':>9} {'nd refac':>9} "
          f"{'refac md/nd':>11} {'first md/nd':>11}")
    for name, (K, b), symmetric in cases:
        row = {}
        for o in ("md", "nd"):
            c = time.process_time()
            F = linsolve.PardisoFactor(K, ordering=o, symmetric=symmetric)
            t1 = time.process_time() - c
            t2 = np.inf
            for _ in range(2):
                c = time.process_time()
                F.refactor(K)
                t2 = min(t2, time.process_time() - c)
            x = F.solve(b)
            assert np.abs(K @ x - b).max() <= 1e-8 * np.abs(b).max()
            row[o] = (t1, t2)
            del F
        (m1, m2), (n1, n2) = row["md"], row["nd"]
        print(f"{name:>34} {K.shape[0]:>9} {m1:9.3f} {m2:9.3f} {n1:9.3f} {n2:9.3f} {m2 / n2:11.2f} {m1 / n1:11.2f}",
              flush=True)


def best(f, repeat=3):
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return min(out)


def startup():
    """PARDISO's start-up: the first factorisation of a process minus a later one (child process)."""
    code = ("import time, json, sys; sys.path[:] = [p for p in sys.path if p]; "
            "import scipy.sparse as sp, numpy as np; from core import linsolve; "
            "K = sp.diags([-1, 2.5, -1], [-1, 0, 1], shape=(2000, 2000), format='csr'); b = np.ones(2000); "
            "t = time.perf_counter(); linsolve.PardisoFactor(K).solve(b); t1 = time.perf_counter() - t; "
            "t = time.perf_counter(); linsolve.PardisoFactor(K).solve(b); t2 = time.perf_counter() - t; "
            "print(json.dumps(t1 - t2))")
    env = dict(os.environ, PYTHONPATH=os.path.dirname(_HERE) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    vals = [json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                                      check=True).stdout) for _ in range(3)]
    return float(np.median(vals))


def table(label, cases, start):
    print(f"\n{label}")
    print(f"{'case':>16} {'unknowns':>9} {'splu s':>8} {'pardiso s':>9} {'splu/pardiso':>12} "
          f"{'+start-up':>9} {'cold ratio':>10}")
    warm_from = cold_from = None
    for name, (K, b) in cases:
        t_lu = best(lambda: linsolve.SpluFactor(K).solve(b))
        t_pa = best(lambda: linsolve.PardisoFactor(K).solve(b))
        n = K.shape[0]
        print(f"{name:>16} {n:>9} {t_lu:8.4f} {t_pa:9.4f} {t_lu / t_pa:12.2f} {t_pa + start:9.4f} "
              f"{t_lu / (t_pa + start):10.2f}", flush=True)
        if t_pa < t_lu and warm_from is None:
            warm_from = n
        if t_pa + start < t_lu and cold_from is None:
            cold_from = n
    print(f"  PARDISO faster from {warm_from} unknowns once started, from {cold_from} with its start-up")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sizes")
    ap.add_argument("--orderings", action="store_true", help="only md against nd orderings (refactorisations)")
    args = ap.parse_args(argv)
    if not linsolve.have_pardiso():
        print("PARDISO (pypardiso) is not installed here: 'auto' is SuperLU everywhere")
        return
    if args.orderings:
        with results.record("linsolve_orderings", argv if argv is not None else sys.argv[1:]):
            print(f"MKL threads: {os.environ.get('MKL_NUM_THREADS', 'default')}; CPU seconds of this process; "
                  f"PARDISO_ND_FROM = {linsolve.PARDISO_ND_FROM}, PARDISO_ND_REUSE_FROM = "
                  f"{linsolve.PARDISO_ND_REUSE_FROM}")
            linsolve.PardisoFactor(network_matrix(100)[0])  # started in this process
            lat = [2_500, 10_000, 30_000] if args.quick else [2_500, 10_000, 30_000, 100_000, 300_000]
            pks = [(40, 15), (80, 29), (200, 100)] if args.quick else [(40, 15), (80, 29), (200, 100), (500, 200)]
            orderings([(f"lattice {n} particles (Cholesky)", network_matrix(n), True) for n in lat]
                      + [(f"packing {c}x{r} stick (general LU)", packing_matrix(c, r), False) for c, r in pks]
                      + [(f"packing {c}x{r} stick (Cholesky)", packing_matrix(c, r), True) for c, r in pks])
        return
    with results.record("linsolve", argv if argv is not None else sys.argv[1:]):
        start = startup()
        print(f"PARDISO start-up (first factorisation in a process minus a later one): {start:.3f} s")
        print(f"thresholds in use (cold, warm): {linsolve.AUTO_PARDISO_FROM}")
        linsolve.PardisoFactor(network_matrix(100)[0])  # started in this process
        sizes = [1_000, 2_500, 5_000, 10_000, 20_000, 40_000] if args.quick else \
            [1_000, 2_500, 5_000, 10_000, 20_000, 40_000, 80_000]
        table("network stiffness (harmonic triangular lattice, rigid floor)",
              [(f"{n} particles", network_matrix(n)) for n in sizes], start)
        res = [0.25, 0.5, 1.0, 1.5] if args.quick else [0.25, 0.5, 1.0, 1.5, 2.0, 3.0]
        table("finite-element systems (default graded mesh of continuum.solve, L/h = 4)",
              [(f"P{o} res {r:g}", fe_matrix(o, r)) for o in (2, 3) for r in res], start)


if __name__ == "__main__":
    main()
