"""Where AMG-CG's iterations come from on a network: the spectrum of the preconditioned
stiffness, perfect lattice against the disordered one, per AMG setting, side by side.

The networks of ``benchmarks/micro_scaling.py`` (a square-ish patch, rigid floor, roller
walls, unit point force): the paper's disordered network (disorder 0.02, cutoff 1.02) and
the perfect lattice of the same size.  For each size and kind (a fresh process each, so
that its peak memory is its own) and each AMG variant (``core.linsolve.AmgFactor``
settings), printed: levels, the local near-mechanisms deflated (``core.linsolve.soft_modes``),
set-up and CG time (CPU and wall), CG iterations to ``|r| <= 1e-10 |b|`` (the true residual
checked), the hierarchy's memory and the process's peak, and the three smallest Ritz
values of the preconditioned operator (Lanczos from the coefficients of a second,
plain CG run with the same preconditioner): an isolated small one is a soft mode the
hierarchy misses, a low bulk edge a weak cycle.  Then the growth of the iterations with N
per variant (fitted exponent) and the load average.

    python benchmarks/amg_spectrum.py [--sizes 1e5 3e5 1e6] [--kinds perfect disordered]
        [--variants previous default levels10 nodeflate] [--no-ritz]

Variants: ``previous`` (the default before: no deflation, up to 10 levels), ``default``
(today's ``AmgFactor``: soft modes deflated, at most 4 levels), ``levels10`` (deflated, up
to 10 levels), ``nodeflate`` (4 levels, not deflated), ``sym`` (symmetric block
Gauss-Seidel before and after), ``cand1`` (one relaxed near-null candidate,
``extra_candidates=1``), ``pyamgcycle`` (today's default on pyamg's own V-cycle, not the
compiled one of ``core.vcycle``), ``pyamg`` (pyamg's set-up and cycle: the default before
``core.vcycle``).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import resource
import subprocess
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]

_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np  # noqa: E402

SYM = ("block_gauss_seidel", {"sweep": "symmetric", "iterations": 1})
#: variant -> (AmgFactor class attributes, keyword arguments)
VARIANTS = {
    "previous": ({"MAX_LEVELS": 10}, {"deflate": False}),
    "default": ({}, {}),
    "levels10": ({"MAX_LEVELS": 10}, {}),
    "nodeflate": ({}, {"deflate": False}),
    "sym": ({"PRESMOOTHER": SYM, "POSTSMOOTHER": SYM}, {}),
    "cand1": ({}, {"extra_candidates": 1}),
    "pyamgcycle": ({"CYCLE": "pyamg"}, {}),
    "pyamg": ({"CYCLE": "pyamg", "SETUP": "pyamg"}, {}),
}


def _system(n, kind, seed):
    """The node-blocked AMG matrix of micro.solve (held dofs decoupled), its load and rigid modes."""
    import micro
    from micro import boundary as bd
    from micro.linsolve import rigid_body_modes
    from micro.statics import LinearSystem, external_forces

    rows = max(round(np.sqrt(n / 1.15)), 3)
    columns = max(round(n / rows), 3)
    if kind == "disordered":
        net = micro.triangular_lattice(columns, rows, disorder=0.02, cutoff=1.02, seed=seed)
    else:
        net = micro.triangular_lattice(columns, rows)
    f, _ = external_forces(net, 1.0, 90.0, 0.0, 0.0, None)
    fixed, owner, spring = bd.constraints(net, bd.floor_model("rigid", net), "roller")
    red = LinearSystem(net, f, fixed, owner, spring, solver="amg").reduce(np.ones(net.n_bonds, bool))
    b = np.zeros(2 * net.n_particles)
    b[red["free_idx"]] = red["rhs"]
    B = rigid_body_modes(net.positions - net.positions.mean(axis=0))
    return net.n_particles, red["K_embedded"].tobsr(blocksize=(2, 2)), b, B


def _hierarchy_gb(ml):
    total = 0
    for level in ml.levels:
        for name in ("A", "P", "R"):
            M = getattr(level, name, None)
            if M is not None and hasattr(M, "data"):
                total += M.data.nbytes + M.indices.nbytes + M.indptr.nbytes
    return total / 2**30


def one(n, kind, variants, seed, ritz):
    from core.linsolve import AmgFactor, cg_ritz_values

    particles, K, b, B = _system(n, kind, seed)
    for name in variants:
        attrs, kwargs = VARIANTS[name]
        cls = type("Variant", (AmgFactor,), attrs)
        c, w = time.process_time(), time.perf_counter()
        F = cls(K.copy(), near_null=B, rtol=1e-10, blocksize=2, **kwargs)
        setup = (time.process_time() - c, time.perf_counter() - w)
        c, w = time.process_time(), time.perf_counter()
        x = F.solve(b)
        cg = (time.process_time() - c, time.perf_counter() - w)
        true = float(np.linalg.norm(b - K @ x) / np.linalg.norm(b))
        low = cg_ritz_values(K, F.preconditioner, b)[:3].tolist() if ritz else []
        print(json.dumps({"n": particles, "kind": kind, "variant": name, "levels": len(F._ml.levels),
                          "coarse": int(F._ml.levels[-1].A.shape[0]), "soft": F.n_soft_modes, "setup": setup,
                          "cg": cg, "its": int(F.iterations[0]), "true": true, "gb": _hierarchy_gb(F._ml),
                          "ritz": low, "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}),
              flush=True)
        del F, x


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=float, nargs="+", default=[1e5, 3e5, 1e6])
    p.add_argument("--kinds", nargs="+", default=["perfect", "disordered"], choices=["perfect", "disordered"])
    p.add_argument("--variants", nargs="+", default=["previous", "default", "levels10", "nodeflate"],
                   choices=sorted(VARIANTS))
    p.add_argument("--seed", type=int, default=6)
    p.add_argument("--no-ritz", action="store_true", help="skip the second CG run that gives the Ritz values")
    p.add_argument("--one", type=float, help=argparse.SUPPRESS)
    p.add_argument("--kind", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.one:
        return one(int(args.one), args.kind, args.variants, args.seed, not args.no_ritz)
    with results.record("amg_spectrum", sys.argv[1:] if argv is None else argv):
        _table(args)


def _table(args):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.dirname(_HERE), os.environ.get("PYTHONPATH", "")]))
    print("AMG-CG on the micro_scaling networks (rigid floor, roller walls, unit point force), rtol 1e-10;")
    print("soft: local near-mechanisms deflated; ritz: three smallest Ritz values of the preconditioned stiffness;")
    print(f"times CPU / wall s (one thread: OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')})")
    print(f"{'N':>9} {'kind':>10} {'variant':>13} {'lev':>3} {'coarse':>6} {'soft':>4} {'set-up s':>13} "
          f"{'CG s':>13} {'its':>4} {'true res':>8} {'hier GB':>7} {'peak GB':>7}  ritz")
    rows = []
    for n in args.sizes:
        for kind in args.kinds:
            cmd = [sys.executable, os.path.abspath(__file__), "--one", str(n), "--kind", kind, "--seed", str(args.seed),
                   "--variants", *args.variants] + (["--no-ritz"] if args.no_ritz else [])
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
            if proc.returncode:
                print(f"{int(n):>9} {kind:>10} failed: {proc.stderr.strip().splitlines()[-1:]}", flush=True)
                continue
            for line in proc.stdout.strip().splitlines():
                d = json.loads(line)
                rows.append(d)
                print(f"{d['n']:>9} {d['kind']:>10} {d['variant']:>13} {d['levels']:>3} {d['coarse']:>6} {d['soft']:>4} "
                      f"{d['setup'][0]:6.2f}/{d['setup'][1]:6.2f} {d['cg'][0]:6.2f}/{d['cg'][1]:6.2f} {d['its']:>4} "
                      f"{d['true']:8.1e} {d['gb']:7.2f} {d['rss']:7.2f}  {' '.join(f'{v:.1e}' for v in d['ritz'])}",
                      flush=True)
    print("\nCG iterations ~ N^a, fitted over the sizes (least squares in log-log), and CPU per iteration")
    for kind in args.kinds:
        for v in args.variants:
            mine = sorted((r for r in rows if r["kind"] == kind and r["variant"] == v), key=lambda r: r["n"])
            if len(mine) < 2:
                continue
            N = np.log([r["n"] for r in mine])
            a = np.polyfit(N, np.log([r["its"] for r in mine]), 1)[0]
            per = " ".join(f"{r['cg'][0] / r['its'] * 1e3:.0f}" for r in mine)
            print(f"  {kind:>10} {v:>13}: its {' '.join(str(r['its']) for r in mine)}  a = {a:5.2f}  "
                  f"CPU ms per iteration {per}")
    print(f"\nload average at the end: {' '.join(f'{x:.1f}' for x in os.getloadavg())} (2 cores)")


if __name__ == "__main__":
    main()
