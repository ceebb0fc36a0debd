"""Speed of the micro solver: harmonic lattices 10^3 .. 10^6 particles, the one-sided
active set relative to one linear solve, and PARDISO vs scipy spsolve side by side.

    python benchmarks/micro.py            # 10^3 .. 10^5, ratios
    python benchmarks/micro.py --big      # also 10^6 particles (1155 columns x 866 rows, ~3x10^6 bonds)
    python benchmarks/micro.py --only one_sided   # one section

Each case runs in a fresh process so that its peak resident memory is its own.  The tables
go to ``benchmarks/results/micro.txt`` too (with the date, the machine and the versions).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys

# this file is called micro.py: keep its directory off the path so `import micro` is the package
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

CASES = {
    "harmonic": "run_harmonic",
    "one_sided": "run_one_sided",
    "versus": "run_versus",
}


#: the 10^6-particle case: 1155 columns x 866 rows (1 000 230 particles, a square slab)
BIG = "1155x866"


def _lattice_for(n):
    """(columns, rows) of about ``n`` particles, or those of a ``"COLUMNSxROWS"`` string."""
    import math

    if isinstance(n, str):
        c, r = n.split("x")
        return int(c), int(r)
    columns = int(round(math.sqrt(n * 2 / math.sqrt(3)))) | 1
    rows = max(2, int(round(n / columns)))
    return columns, rows


def run_harmonic(n, solver="auto"):
    import time

    import micro

    c, r = _lattice_for(n)
    t0 = time.perf_counter()
    net = micro.triangular_lattice(c, r)
    t1 = time.perf_counter()
    sol = micro.solve(net, solver=solver)
    t2 = time.perf_counter()
    tm = sol.info["timings"]
    return dict(particles=net.n_particles, bonds=net.n_bonds, dofs=sol.info["n_dof"], solver=sol.info["solver"],
                build=t1 - t0, solve=t2 - t1, factorize=tm.get("factorize", 0.0), total=t2 - t0,
                residual=sol.info["residual"])


def run_one_sided(n, K1="1.0", repeats=3):
    """One-sided vs harmonic on the same network, side by side, each a full ``micro.solve``
    (assembly, rattler checks, factorisation(s), solves).  A warm-up on a small lattice first:
    process start-up (imports, MKL's PARDISO handle, about 0.5 s once per process) is not the
    cost of either solve.  Best of ``repeats`` alternated runs of each."""
    import time

    import numpy as np

    import micro

    c, r = _lattice_for(n)
    net = micro.triangular_lattice(c, r, K1=float(K1), K2=1.0)
    small = micro.triangular_lattice(21, 10, K1=float(K1), K2=1.0)
    for solver in ("auto", "pardiso") if _have_pardiso() else ("auto",):
        micro.solve(small, force=150.0, gravity=1.0, solver=solver)
    micro.solve(small, force=150.0, gravity=1.0, one_sided=True)
    th, ts, tsame, tls, parts = [], [], [], [], []
    for _ in range(repeats):
        t = time.perf_counter()
        h = micro.solve(net, force=150.0, gravity=1.0)
        th.append(time.perf_counter() - t)
        t = time.perf_counter()
        s = micro.solve(net, force=150.0, gravity=1.0, one_sided=True)
        ts.append(time.perf_counter() - t)
        tm = s.info["timings"]
        parts.append((tm.get("factorize", 0.0), tm.get("rattlers", 0.0) + tm.get("assemble", 0.0)))
        # the harmonic solve with the linear solver the one-sided solve used
        t = time.perf_counter()
        same = micro.solve(net, force=150.0, gravity=1.0, solver=s.info["solver"])
        tsame.append(time.perf_counter() - t)
        # the bare linear solve inside it: factorisation + back-substitution
        tls.append(same.info["timings"]["factorize"] + same.info["timings"].get("solve", 0.0))
    best = int(np.argmin(ts))
    return dict(particles=net.n_particles, dofs=s.info["n_dof"], harmonic_solver=h.info["solver"], K1=float(K1),
                factor_time=parts[best][0], setup_time=parts[best][1],
                refactor_trace=[bool(v) for v in s.info["refactor_trace"]], changed=s.info["changed_trace"],
                solver=s.info["solver"], harmonic=min(th), harmonic_same=min(tsame), one_sided=min(ts),
                ratio=min(ts) / min(th), ratio_same=min(ts) / min(tsame), ratio_ls=min(ts) / min(tls),
                linear_solve=min(tls), iterations=s.info["iterations"],
                factorizations=s.info["factorizations"], backsolves=s.info["backsolves"],
                open_bonds=int(s.open_bonds.sum()), residual=s.info["residual"])


def _have_pardiso():
    from core.linsolve import have_pardiso

    return have_pardiso()


def run_versus(n):
    """The same reduced stiffness solved by every linear solver, side by side."""
    import time

    import numpy as np

    import micro
    from micro import boundary as bd
    from core.linsolve import have_pardiso
    from micro.linsolve import factorize
    from micro.load import external_forces
    from micro.statics import LinearSystem

    c, r = _lattice_for(n)
    net = micro.triangular_lattice(c, r)
    f, _ = external_forces(net)
    fixed, owner, spring = bd.constraints(net, bd.FloorModel("rigid"), "roller")
    red = LinearSystem(net, f, fixed, owner, spring).reduce(np.ones(net.n_bonds, dtype=bool))
    K, b = red["K"], red["rhs"]
    out = dict(particles=net.n_particles, dofs=K.shape[0])
    ref = None
    methods = (["pardiso"] if have_pardiso() else []) + ["splu", "spsolve", "amg"]
    for m in methods:
        t = time.perf_counter()
        if m == "amg":
            # as micro.solve does it: smoothed aggregation with the rigid-body near-nullspace
            # of the particle dofs (plain factorize(K, "amg") would not know the modes)
            F = LinearSystem(net, f, fixed, owner, spring, solver="amg", rtol=1e-10).factor(red)
        else:
            F = factorize(K, m, rtol=1e-10)
        x = F.solve(b)
        out[m] = time.perf_counter() - t
        if ref is None:
            ref = x
        out[m + "_err"] = float(np.abs(x - ref).max() / np.abs(ref).max())
    return out


def _child(case, n, *extra):
    import resource

    res = globals()[CASES[case]](n if "x" in n else int(n), *extra)
    res["peak_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(res))


def run(case, n, *extra):
    p = subprocess.run([sys.executable, os.path.abspath(__file__), "--child", case, str(n), *extra],
                       capture_output=True, text=True)
    if p.returncode:
        raise RuntimeError(p.stderr)
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", action="store_true", help="include 10^6 particles")
    ap.add_argument("--versus", type=int, default=225_000, help="particles of the side-by-side case "
                    "(225000 particles = 4.5e5 dofs)")
    ap.add_argument("--only", choices=sorted(CASES), help="run one section only")
    ap.add_argument("--solvers", default="auto", help="comma-separated solvers of the harmonic table "
                    "(e.g. auto,splu: the default install against the scipy fallback)")
    ap.add_argument("--ratios", default="1", help="comma-separated K1/K2 of the one-sided table (K2 = 1), "
                    "e.g. 0.01,1,100")
    ap.add_argument("--one-sided-sizes", default="1000,10000,50000,100000",
                    help="comma-separated particle counts of the one-sided table")
    ap.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        _child(*args.child)
        return
    with results.record("micro", sys.argv[1:] if argv is None else argv):
        _tables(args)


def _tables(args):
    sizes = [1_000, 10_000, 100_000] + ([BIG] if args.big else [])
    if args.only in (None, "harmonic"):
        print("harmonic triangular lattice, rigid floor, roller walls (assembled and solved)")
        print(f"{'particles':>10} {'bonds':>9} {'dofs':>9} {'solver':>8} {'build s':>8} {'solve s':>8} "
              f"{'factor s':>9} {'total s':>8} {'peak MB':>8} {'residual':>9}")
        for n in sizes:
            for solver in args.solvers.split(","):
                r = run("harmonic", n, solver)
                print(f"{r['particles']:>10} {r['bonds']:>9} {r['dofs']:>9} {r['solver']:>8} {r['build']:8.2f} "
                      f"{r['solve']:8.2f} {r['factorize']:9.2f} {r['total']:8.2f} {r['peak_MB']:8.0f} "
                      f"{r['residual']:9.1e}", flush=True)

    if args.only in (None, "one_sided"):
        print("\none-sided springs, gravity + force of 150 weights: cost relative to one harmonic solve")
        print("(full micro.solve each, same network, side by side, best of 3; 'same' = the harmonic solve with the")
        print(" linear solver the one-sided solve used; 'vs LS' = one-sided time over the bare linear solve,")
        print(" factorisation + back-substitution, inside that harmonic solve)")
        print(f"{'particles':>10} {'dofs':>7} {'solvers':>14} {'harm s':>7} {'same s':>7} {'1-sided s':>9} "
              f"{'ratio':>6} {'same':>5} {'vs LS':>6} {'iters':>6} {'factor.':>7} {'backsolves':>10} {'open':>6} "
              f"{'residual':>9}")
        detail = []
        for K1 in args.ratios.split(","):
            if len(args.ratios.split(",")) > 1 or K1 != "1":
                print(f"K1/K2 = {K1}")
            for n in [int(float(v)) for v in args.one_sided_sizes.split(",")]:
                r = run("one_sided", n, K1)
                detail.append(r)
                solvers = f"{r['harmonic_solver']}/{r['solver']}"
                print(f"{r['particles']:>10} {r['dofs']:>7} {solvers:>14} {r['harmonic']:7.3f} {r['harmonic_same']:7.3f} "
                      f"{r['one_sided']:9.3f} {r['ratio']:6.1f} {r['ratio_same']:5.1f} {r['ratio_ls']:6.1f} "
                      f"{r['iterations']:6d} {r['factorizations']:7d} {r['backsolves']:10d} {r['open_bonds']:6d} "
                      f"{r['residual']:9.1e}", flush=True)
        print("\nwhere a one-sided solve's time goes (the fastest of the repeats): the first factorisation (ordering,")
        print("symbolic and numerical phases) and the numerical refactorisations, against the rest (rattler and")
        print("pebble-game analysis, assembly, line searches, residuals); 'changed' = bonds that changed state")
        print("before each refactorisation")
        print(f"{'K1/K2':>7} {'particles':>10} {'1-sided s':>9} {'bare LS s':>9} {'factor. s':>9} {'setup s':>7} "
              f"{'rest s':>7} {'per refactor/LS':>15}  changed")
        for r in detail:
            rest = r["one_sided"] - r["factor_time"] - r["setup_time"]
            per = (r["factor_time"] / max(r["factorizations"], 1)) / r["linear_solve"]
            ch = [c for c, f in zip(r["changed"], r["refactor_trace"]) if f]
            print(f"{r['K1']:7g} {r['particles']:>10} {r['one_sided']:9.3f} {r['linear_solve']:9.3f} "
                  f"{r['factor_time']:9.3f} {r['setup_time']:7.3f} {rest:7.3f} {per:15.2f}  {ch}")
    if args.only not in (None, "versus"):
        return

    print("\nthe same matrix, every linear solver side by side")
    r = run("versus", args.versus)
    names = [m for m in ("pardiso", "splu", "spsolve", "amg") if m in r]
    print(f"{'particles':>10} {'dofs':>9} " + " ".join(f"{m + ' s':>10}" for m in names) +
          f" {'spsolve/pardiso':>16} {'peak MB':>8}")
    ratio = r["spsolve"] / r["pardiso"] if "pardiso" in r else float("nan")
    print(f"{r['particles']:>10} {r['dofs']:>9} " + " ".join(f"{r[m]:10.2f}" for m in names) +
          f" {ratio:16.1f} {r['peak_MB']:8.0f}")
    print("  max difference from the first solver: " + ", ".join(f"{m} {r[m + '_err']:.1e}" for m in names))


if __name__ == "__main__":
    main()
