"""Speed of the micro solver: harmonic lattices 10^3 .. 10^6 particles, the one-sided
active set relative to one linear solve, and PARDISO vs scipy spsolve side by side.

    python benchmarks/micro.py            # 10^3 .. 10^5, ratios
    python benchmarks/micro.py --big      # also 10^6 particles (1155 columns x 866 rows, ~3x10^6 bonds)
    python benchmarks/micro.py --only one_sided   # one section
    python benchmarks/micro.py --only one_sided_bound --one-sided-sizes 10000,100000 --ratios 0.01,1,100
                                                  # what bounds a one-sided solve's cost (PARDISO phases)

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
    "one_sided_bound": "run_one_sided_bound",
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


def _phase_clock():
    """Wrap PARDISO's calls (:meth:`core.linsolve.PardisoFactor._phase`) to accumulate CPU and
    wall time per phase (11 ordering + symbolic analysis, 22 numerical factorisation, 33
    back-substitution): ``clock.take()`` returns and resets ``{phase: [calls, cpu, wall]}``."""
    import time

    from core.linsolve import PardisoFactor

    acc = {}
    original = PardisoFactor._phase

    def timed(self, phase, b=None):
        c, w = time.process_time(), time.perf_counter()
        try:
            return original(self, phase, b)
        finally:
            a = acc.setdefault(phase, [0, 0.0, 0.0])
            a[0] += 1
            a[1] += time.process_time() - c
            a[2] += time.perf_counter() - w

    PardisoFactor._phase = timed

    class Clock:
        @staticmethod
        def take():
            out = {k: list(v) for k, v in acc.items()}
            acc.clear()
            return out

    return Clock


def run_one_sided_bound(n, K1="1.0", repeats=2):
    """What bounds a one-sided solve's cost, measured on its own PARDISO calls (CPU time).

    Side by side in one process, best of ``repeats`` by CPU: the bare harmonic linear solve
    (PARDISO as ``micro.solve`` uses it: minimum-degree analysis, numerical factorisation,
    back-substitutions) and the one-sided solve (nested-dissection analysis once, a numerical
    refactorisation per Newton step).  From the one-sided solve's trace: the bonds changed
    before each refactorisation, and the floor that any reuse of a factorisation across
    changed sets (a Woodbury update or CG preconditioned by it, which need about one
    back-substitution per changed bond) would reach on this sequence of sets,
    ``sum_i min(refactorisation, changed_i * back-substitution)`` in place of the
    refactorisations.  ``iterations_for_5``: the most Newton steps that fit 5 bare solves
    at the measured costs of the analysis, a refactorisation plus the rest of a step, and
    the set-up."""
    import time

    import micro

    if not _have_pardiso():
        raise RuntimeError("the one-sided bound is measured on PARDISO's phases: PARDISO is not installed")
    clock = _phase_clock()
    c, r = _lattice_for(n)
    net = micro.triangular_lattice(c, r, K1=float(K1), K2=1.0)
    small = micro.triangular_lattice(21, 10, K1=float(K1), K2=1.0)
    micro.solve(small, force=150.0, gravity=1.0, solver="pardiso")
    micro.solve(small, force=150.0, gravity=1.0, one_sided=True, solver="pardiso")
    clock.take()
    best_h, best_s = None, None
    for _ in range(repeats):
        t = time.process_time()
        micro.solve(net, force=150.0, gravity=1.0, solver="pardiso")
        ph = (time.process_time() - t, clock.take())
        t, w = time.process_time(), time.perf_counter()
        s = micro.solve(net, force=150.0, gravity=1.0, one_sided=True, solver="pardiso")
        ps = (time.process_time() - t, time.perf_counter() - w, clock.take(), s)
        best_h = ph if best_h is None or ph[0] < best_h[0] else best_h
        best_s = ps if best_s is None or ps[0] < best_s[0] else best_s
    hp = best_h[1]
    bare = sum(hp[k][1] for k in (11, 22, 33) if k in hp)
    cpu, wall, sp_, s = best_s
    i = s.info
    analysis, numeric, back = sp_[11][1], sp_[22], sp_[33]
    # the first numerical phase follows the analysis; the rest are refactorisations
    refactor = (numeric[1] / numeric[0]) if numeric[0] else 0.0
    per_back = back[1] / max(back[0], 1)
    pardiso = analysis + numeric[1] + back[1]
    rest = cpu - pardiso
    changed = [ch for ch, f in zip(i["changed_trace"], i["refactor_trace"]) if f]
    floor = cpu - refactor * len(changed) + sum(min(refactor, ch * per_back) for ch in changed)
    steps = max(i["iterations"], 1)
    per_step = refactor + per_back + rest / steps
    fit = int((5 * bare - analysis) // per_step) if per_step > 0 else 0
    return {"K1": float(K1), "particles": net.n_particles, "dofs": i["n_dof"], "iterations": i["iterations"],
            "factorizations": i["factorizations"], "backsolves": i["backsolves"], "bare": bare, "cpu": cpu,
            "wall": wall, "ratio": cpu / bare, "analysis": analysis, "refactor": refactor, "backsolve": per_back,
            "rest": rest, "harmonic_analysis": hp[11][1], "harmonic_numeric": hp[22][1], "changed": changed,
            "floor_ratio": floor / bare, "iterations_for_5": fit, "residual": i["residual"]}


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
    if args.only == "one_sided_bound":
        _bound_table(args)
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


def _bound_table(args):
    print("\nwhat bounds a one-sided solve (gravity + force of 150 weights), CPU time of PARDISO's own calls,")
    print("best of 2 by CPU, side by side with the bare harmonic linear solve of the same network ('bare': PARDISO's")
    print("minimum-degree analysis + numerical factorisation + back-substitutions inside micro.solve). Units of")
    print("'bare': analysis = the one-sided nested-dissection ordering and symbolic phase (once); refac. = one")
    print("numerical (re)factorisation; back = one back-substitution; rest = everything that is not PARDISO")
    print("(rattler analysis, assembly, line searches, residuals). 'floor' = the ratio if every refactorisation")
    print("were replaced by changed-bonds back-substitutions where that is cheaper (Woodbury / CG on the last")
    print("factorisation: about one back-substitution per changed bond); 'its<=5' = the most Newton steps")
    print("that fit 5 bare solves at these costs")
    print(f"{'K1/K2':>6} {'particles':>9} {'bare s':>7} {'1-sided s':>9} {'wall s':>7} {'ratio':>6} {'its':>4} "
          f"{'fact':>4} {'analysis':>8} {'refac.':>6} {'back':>6} {'rest':>5} {'refac/back':>10} {'floor':>6} "
          f"{'its<=5':>6}  changed before each refactorisation")
    for K1 in args.ratios.split(","):
        for n in [int(float(v)) for v in args.one_sided_sizes.split(",")]:
            r = run("one_sided_bound", n, K1)
            b = r["bare"]
            print(f"{r['K1']:6g} {r['particles']:>9} {b:7.3f} {r['cpu']:9.3f} {r['wall']:7.3f} {r['ratio']:6.2f} "
                  f"{r['iterations']:4d} {r['factorizations']:4d} {r['analysis'] / b:8.2f} {r['refactor'] / b:6.2f} "
                  f"{r['backsolve'] / b:6.3f} {r['rest'] / b:5.2f} {r['refactor'] / r['backsolve']:10.1f} "
                  f"{r['floor_ratio']:6.2f} {r['iterations_for_5']:6d}  {r['changed']}", flush=True)


if __name__ == "__main__":
    main()
