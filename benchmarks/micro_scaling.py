"""Disordered networks from 10^3 to 10^7 particles: floppy-mode detection and the
harmonic solve, time and peak memory versus N.

The paper's network (disorder 0.02, cutoff 1.02: 12 % dilution), a square-ish patch,
rigid floor, roller walls, unit point force.  Each size runs in a fresh process, so
its peak resident memory is its own.  Printed per size: particles, the build time,
the pebble game (``micro.rigidity.floppy_particles``: growth, residue, floppy count),
the full ``micro.solve`` (which runs the game again inside, with the rattler
analysis) and its solver, and peak memory; then the measured exponents between
successive sizes next to the O(N) of the game and the O(N^1.5) of nested dissection,
and the figure ``micro_scaling.png/.pdf``.

    python benchmarks/micro_scaling.py [--sizes 1e3 1e4 1e5 1e6] [--solve-max 1e6] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

# benchmarks/micro.py would shadow the micro package: keep this folder off the path
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]

import numpy as np  # noqa: E402


def one(n, solve, seed=5):
    """Measure one size in this process; print one JSON line."""
    import micro
    from micro import boundary as bd
    from micro.rigidity import floppy_particles

    rows = max(int(round(np.sqrt(n / 1.15))), 3)
    columns = max(int(round(n / rows)), 3)
    out = dict(n=n)
    t = time.perf_counter()
    net = micro.triangular_lattice(columns, rows, disorder=0.02, cutoff=1.02, seed=seed)
    out.update(particles=net.n_particles, bonds=net.n_bonds, build=time.perf_counter() - t)
    fixed, _, spring = bd.constraints(net, bd.floor_model("rigid"), "roller")
    floppy_particles(10, np.zeros((0, 2), int), np.ones((10, 2), bool))  # compiled (cached) first
    t = time.perf_counter()
    fl, info = floppy_particles(net.n_particles, net.bonds, fixed | (spring > 0), return_info=True)
    out.update(rigidity=time.perf_counter() - t, floppy=int(fl.sum()), residue=info["residue"],
               largest_component=info["largest_component"])
    out["rss_rigidity"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    if solve:
        t = time.perf_counter()
        try:
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # loads on floppy particles dropped: counted below
                sol = micro.solve(net, force=1.0)
            out.update(solve=time.perf_counter() - t, solver=sol.info["solver"], residual=sol.info["residual"],
                       rattlers=int(len(sol.rattlers)), floor=float(-sol.floor_forces()[1].sum()))
        except Exception as err:  # reported in the table, not hidden
            out.update(solve=time.perf_counter() - t, solver=f"failed: {type(err).__name__}: {err}"[:80])
    out["rss"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    print(json.dumps(out), flush=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=float, nargs="+", default=[1e3, 1e4, 1e5, 1e6])
    p.add_argument("--solve-max", type=float, default=1e6, help="largest N also solved")
    p.add_argument("--out", default="benchmark-output")
    p.add_argument("--one", type=float, help=argparse.SUPPRESS)
    p.add_argument("--solve", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.one:
        return one(int(args.one), args.solve)
    rows = []
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.dirname(_HERE), os.environ.get("PYTHONPATH", "")]))
    print(f"{'N':>9} {'bonds':>9} {'build s':>8} {'game s':>7} {'residue':>8} {'floppy':>7} "
          f"{'solve s':>8} {'solver':>8} {'residual':>9} {'GB game':>8} {'GB all':>7}")
    for n in args.sizes:
        cmd = [sys.executable, os.path.abspath(__file__), "--one", str(n)] + (["--solve"] if n <= args.solve_max else [])
        r = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if r.returncode:
            print(f"{int(n):>9} failed: {r.stderr.strip().splitlines()[-1] if r.stderr.strip() else r.returncode}")
            continue
        d = json.loads(r.stdout.strip().splitlines()[-1])
        rows.append(d)
        solve = f"{d['solve']:8.2f} {d['solver'][:8]:>8} {d.get('residual', float('nan')):9.1e}" if "solve" in d else \
            f"{'-':>8} {'-':>8} {'-':>9}"
        print(f"{d['particles']:>9} {d['bonds']:>9} {d['build']:8.2f} {d['rigidity']:7.2f} {d['residue']:>8} "
              f"{d['floppy']:>7} {solve} {d['rss_rigidity']:8.2f} {d['rss']:7.2f}", flush=True)
    if len(rows) < 2:
        return
    print("\nexponents between successive sizes (time ~ N^a): game vs O(N), solve vs O(N^1.5)")
    for a, b in zip(rows, rows[1:]):
        ln = np.log(b["particles"] / a["particles"])
        g = np.log(max(b["rigidity"], 1e-6) / max(a["rigidity"], 1e-6)) / ln
        s = (np.log(b["solve"] / a["solve"]) / ln) if "solve" in a and "solve" in b else float("nan")
        m = np.log(b["rss"] / a["rss"]) / ln
        print(f"  {a['particles']:>9} -> {b['particles']:>9}: game {g:5.2f}  solve {s:5.2f}  memory {m:5.2f}")
    _figure(rows, args.out)


def _figure(rows, folder):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from core.figures import save_figure

    N = np.array([r["particles"] for r in rows], float)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw=dict(wspace=0.3))
    ax.loglog(N, [r["rigidity"] for r in rows], "o-", color="black", label="pebble game (floppy modes)")
    solved = [r for r in rows if "solve" in r and not r["solver"].startswith("failed")]
    if solved:
        Ns = np.array([r["particles"] for r in solved], float)
        ts = np.array([r["solve"] for r in solved])
        ax.loglog(Ns, ts, "s-", color="grey", label="micro.solve, harmonic (total)")
        ax.loglog(Ns, ts[-1] * (Ns / Ns[-1]) ** 1.5, ":", color="grey", label=r"$\propto N^{1.5}$ (nested dissection)")
    ax.loglog(N, rows[-1]["rigidity"] * N / N[-1], "--", color="black", lw=0.8, label=r"$\propto N$")
    ax.set_xlabel("particles N")
    ax.set_ylabel("wall time (s)")
    ax.legend(fontsize=8)
    bx.loglog(N, [r["rss_rigidity"] for r in rows], "o-", color="black", label="build + pebble game")
    bx.loglog(N, [r["rss"] for r in rows], "s-", color="grey", label="build + game + solve")
    bx.set_xlabel("particles N")
    bx.set_ylabel("peak resident memory (GB)")
    bx.legend(fontsize=8)
    fig.suptitle("disordered network (disorder 0.02, cutoff 1.02), rigid floor, roller walls")
    paths = save_figure(fig, folder, "micro_scaling")
    plt.close(fig)
    print("figure:", ", ".join(paths))


if __name__ == "__main__":
    main()
