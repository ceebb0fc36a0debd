"""Disordered networks from 10^3 to 10^7 particles: floppy-mode detection and the
harmonic solve, time and peak memory versus N, per linear solver.

The paper's network (disorder 0.02, cutoff 1.02: 12 % dilution), a square-ish patch,
rigid floor, roller walls, unit point force.  Each size and solver runs in a fresh
process, so its peak resident memory is its own; a watchdog in this process kills a
child whose resident memory passes ``--max-gb`` or when the machine's available memory
falls below ``--min-free-gb`` (the 10^7 point is run only under it).  Printed per size
and solver: particles, the build time, the pebble game alone
(``micro.rigidity.floppy_particles``: growth, residue, floppy count), then the full
``micro.solve`` with its parts (rattler analysis, which runs the game again, assembly,
factorisation or AMG set-up, back-substitution or CG) and its balance (the largest
unbalanced force on a particle over the load), and peak memory; then the exponents
between successive sizes next to the O(N) of the game and the O(N^1.5) of nested
dissection, and the figure ``micro_scaling.png/.pdf``.

    python benchmarks/micro_scaling.py [--sizes 1e3 1e4 1e5 1e6] [--solvers pardiso amg amg-plain amg+1]
        [--direct-max 3e6] [--variant-max 1e6] [--max-gb 20] [--out DIR]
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

# benchmarks/micro.py would shadow the micro package: keep this folder off the path
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]

_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np  # noqa: E402


def one(n, solver, seed=6):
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
    asked = solver
    if solver and solver.startswith("amg") and solver != "amg":
        # AMG variants (core.linsolve.AmgFactor's class settings): "amg+k" k extra relaxed
        # near-null candidates, "amg-plain" no deflation of the soft modes, "amg-levels10" up to
        # 10 levels (4 by default), "amg-pyamgcycle" pyamg's V-cycle in place of core.vcycle's,
        # "amg-pyamg" pyamg's set-up and cycle (the default before core.vcycle);
        # "amg-plain-levels10" is the default before both, "amg-plain+1"
        from core.linsolve import AmgFactor

        rest = solver[3:]
        if "+" in rest:
            rest, k = rest.split("+")
            AmgFactor.EXTRA_CANDIDATES = int(k)
        for part in filter(None, rest.split("-")):
            if part == "plain":
                AmgFactor.DEFLATE = False
            elif part == "levels10":
                AmgFactor.MAX_LEVELS = 10
            elif part == "pyamgcycle":
                AmgFactor.CYCLE = "pyamg"
            elif part == "pyamg":
                AmgFactor.CYCLE = AmgFactor.SETUP = "pyamg"
            else:
                raise SystemExit(f"unknown AMG variant {solver!r}: amg[-plain][-levels10][-pyamgcycle|-pyamg][+k]")
        solver = "amg"
    if solver and solver != "none":
        # start-up (MKL loading its kernels, numba's cache) is not the cost of a size: paid first
        # (41 x 30: AMG builds two levels, so that the compiled cycle's kernels are loaded too)
        micro.solve(micro.triangular_lattice(41, 30, disorder=0.02, cutoff=1.02, seed=1), solver=solver)
        t, c = time.perf_counter(), time.process_time()
        try:
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # loads on floppy particles dropped: counted below
                sol = micro.solve(net, force=1.0, solver=solver)
            tm = sol.info["timings"]
            out.update(solve=time.perf_counter() - t, solve_cpu=time.process_time() - c, solver=asked if asked.startswith("amg") else sol.info["solver"], residual=sol.info["residual"],
                       rattlers=int(len(sol.rattlers)), floor=float(-sol.floor_forces()[1].sum()),
                       game_in_solve=tm.get("rattlers", 0.0), assemble=tm.get("assemble", 0.0),
                       factorize=tm.get("factorize", 0.0), backsolve=tm.get("solve", 0.0),
                       cg=int(sum(sol.info.get("cg_iterations", [0]))), soft=int(sol.info.get("amg_soft_modes", 0)))
        except Exception as err:  # reported in the table, not hidden
            out.update(solve=time.perf_counter() - t, solver=f"failed: {type(err).__name__}: {err}"[:80])
    out["rss"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    print(json.dumps(out), flush=True)


def _watch(cmd, env, max_gb, min_free_gb):
    """Run ``cmd``; kill it when its resident memory passes ``max_gb`` or the machine's available
    memory falls below ``min_free_gb``.  Returns ``(returncode, stdout, stderr, why killed or None)``."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    why = None
    while proc.poll() is None:
        try:
            with open(f"/proc/{proc.pid}/status") as f:
                rss = next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 2**20
            with open("/proc/meminfo") as f:
                avail = next(int(line.split()[1]) for line in f if line.startswith("MemAvailable")) / 2**20
        except (OSError, StopIteration):
            rss, avail = 0.0, float("inf")
        if rss > max_gb or avail < min_free_gb:
            why = f"killed by the watchdog: resident {rss:.1f} GB, machine available {avail:.1f} GB"
            proc.kill()
            break
        time.sleep(0.25)
    out, err = proc.communicate()
    return proc.returncode, out, err, why


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=float, nargs="+", default=[1e3, 1e4, 1e5, 1e6])
    p.add_argument("--solvers", nargs="+", default=["pardiso", "amg"],
                   help="linear solvers, each size in turn ('none': the pebble game alone; 'amg+k': AMG "
                   "with k extra relaxed near-null candidates; 'amg-plain': AMG without deflating the soft "
                   "modes; 'amg-levels10': up to 10 levels, not 4; 'amg-plain-levels10': the AMG default before both; "
                   "'amg-pyamgcycle': pyamg's own V-cycle, not the compiled one; 'amg-pyamg': pyamg's set-up and cycle, "
                   "the default before core.vcycle)")
    p.add_argument("--direct-max", type=float, default=3e6, help="largest N solved by a direct solver")
    p.add_argument("--variant-max", type=float, default=float("inf"),
                   help="largest N solved by the AMG variants other than the default 'amg'")
    p.add_argument("--max-gb", type=float, default=20.0, help="watchdog: largest resident memory of one run")
    p.add_argument("--min-free-gb", type=float, default=1.0, help="watchdog: least available memory left")
    p.add_argument("--seed", type=int, default=6, help="seed of the disorder (at 10^4 particles seed 5 "
                   "makes the loaded particle floppy: nothing is loaded)")
    p.add_argument("--out", default="benchmark-output")
    p.add_argument("--one", type=float, help=argparse.SUPPRESS)
    p.add_argument("--solver", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.one:
        return one(int(args.one), args.solver, args.seed)
    with results.record("micro_scaling", sys.argv[1:] if argv is None else argv):
        _table(args)


def _table(args):
    rows, games = [], []
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.dirname(_HERE), os.environ.get("PYTHONPATH", "")]))
    print(f"disordered network (disorder 0.02, cutoff 1.02, seed {args.seed}), rigid floor, roller walls, "
          "unit point force (floor: the force the floor carries)")
    print("game: the pebble game alone; in solve: rattler analysis (game included), assembly, factorisation")
    print("(AMG: its set-up), back-substitution (AMG: CG), total (wall) and its CPU time; soft: near-mechanisms")
    print("AMG deflated; balance: largest unbalanced force / load")
    print(f"{'N':>9} {'bonds':>9} {'build s':>7} {'game s':>7} {'residue':>7} {'floppy':>6} {'solver':>8} "
          f"{'rattl s':>7} {'asm s':>6} {'factor s':>8} {'solve s':>7} {'total s':>7} {'CPU s':>7} {'CG it':>5} {'soft':>4} "
          f"{'balance':>8} {'floor':>6} {'GB game':>7} {'GB all':>6}")
    for n in args.sizes:
        for solver in args.solvers:
            if not solver.startswith("amg") and solver != "none" and n > args.direct_max:
                continue
            if solver.startswith("amg") and solver != "amg" and n > args.variant_max:
                continue
            cmd = [sys.executable, os.path.abspath(__file__), "--one", str(n), "--solver", solver,
                   "--seed", str(args.seed)]
            code, out, err, why = _watch(cmd, env, args.max_gb, args.min_free_gb)
            if code or why:
                tail = err.strip().splitlines()[-1] if err.strip() else f"exit {code}"
                print(f"{int(n):>9} {solver:>8} failed: {why or tail}", flush=True)
                continue
            d = json.loads(out.strip().splitlines()[-1])
            d["asked"] = solver
            if "solve" not in d:  # --solvers none: the pebble game alone
                games.append(d)
                print(f"{d['particles']:>9} {d['bonds']:>9} {d['build']:7.2f} {d['rigidity']:7.2f} {d['residue']:>7} "
                      f"{d['floppy']:>6} {'(none)':>8} {'':>93} {d['rss_rigidity']:7.2f} {d['rss']:6.2f}", flush=True)
                continue
            rows.append(d)
            if d["solver"].startswith("failed"):
                print(f"{d['particles']:>9} {d['bonds']:>9} {d['build']:7.2f} {d['rigidity']:7.2f} {d['residue']:>7} "
                      f"{d['floppy']:>6} {solver:>8} {d['solver']}", flush=True)
                continue
            print(f"{d['particles']:>9} {d['bonds']:>9} {d['build']:7.2f} {d['rigidity']:7.2f} {d['residue']:>7} "
                  f"{d['floppy']:>6} {d['solver']:>8} {d['game_in_solve']:7.2f} {d['assemble']:6.2f} "
                  f"{d['factorize']:8.2f} {d['backsolve']:7.2f} {d['solve']:7.2f} {d.get('solve_cpu', float('nan')):7.2f} {d['cg']:5d} {d.get('soft', 0):4d} {d['residual']:8.1e} {d['floor']:6.3f} "
                  f"{d['rss_rigidity']:7.2f} {d['rss']:6.2f}", flush=True)
    ok = [r for r in rows if not r["solver"].startswith("failed")]
    if len(ok) + len(games) < 2:
        return
    print("\nexponents between successive sizes (time ~ N^a): game vs O(N), factorisation and total vs O(N^1.5)")
    for solver in args.solvers:
        mine = [r for r in ok if r["asked"] == solver]
        for a, b in zip(mine, mine[1:]):
            ln = np.log(b["particles"] / a["particles"])
            e = {k: np.log(max(b[k], 1e-6) / max(a[k], 1e-6)) / ln for k in ("rigidity", "factorize", "solve", "rss")}
            print(f"  {solver:>8} {a['particles']:>9} -> {b['particles']:>9}: game {e['rigidity']:5.2f}  "
                  f"factorisation {e['factorize']:5.2f}  total {e['solve']:5.2f}  memory {e['rss']:5.2f}")
    allgames = sorted({r["particles"]: r for r in ok + games}.values(), key=lambda r: r["particles"])
    for a, b in zip(allgames, allgames[1:]):
        g = np.log(max(b["rigidity"], 1e-6) / max(a["rigidity"], 1e-6)) / np.log(b["particles"] / a["particles"])
        print(f"  {'game':>8} {a['particles']:>9} -> {b['particles']:>9}: game {g:5.2f}")
    print("\ngame / factorisation time per N (the floppy-mode detection against the linear algebra)")
    for r in ok:
        print(f"  {r['particles']:>9} {r['solver']:>8}: {r['rigidity'] / max(r['factorize'], 1e-9):6.3f}")
    _figure(ok, games, args.out)


MARKERS = {"pardiso": ("s", "black", "PARDISO"), "amg": ("^", "grey", "AMG-CG"), "splu": ("D", "black", "SuperLU"),
           "amg+1": ("v", "black", "AMG-CG, 1 relaxed candidate"),
           "amg-plain": ("<", "black", "AMG-CG, soft modes not deflated"),
           "amg-plain-levels10": (">", "grey", "AMG-CG as before (not deflated, up to 10 levels)"),
           "amg-pyamgcycle": ("v", "grey", "AMG-CG on pyamg's V-cycle"),
           "amg-pyamg": ("o", "black", "AMG-CG on pyamg's set-up and cycle (before)")}


def _figure(rows, games, folder, load=None):
    """The figure of a run's ``rows`` (and pebble-game-only ``games``) in ``folder``; ``load``:
    the load-average text of the title (default: the load at the end of this run)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from core.figures import save_figure

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11.5, 6.8), gridspec_kw=dict(wspace=0.28))
    fig.subplots_adjust(bottom=0.36, top=0.9)
    game = {r["particles"]: r["rigidity"] for r in rows + games}
    Ng = np.array(sorted(game), float)
    ax.loglog(Ng, [game[n] for n in sorted(game)], "o--", color="black", mfc="white",
              label="pebble game (floppy modes)")
    ax.loglog(Ng, game[max(game)] * Ng / Ng[-1], "-", color="black", lw=0.6, alpha=0.6, label=r"$\propto N$")
    for solver in dict.fromkeys(r["asked"] for r in rows):
        mine = [r for r in rows if r["asked"] == solver]
        m, c, name = MARKERS.get(solver, ("x", "black", solver))
        N = np.array([r["particles"] for r in mine], float)
        ax.loglog(N, [r["solve"] for r in mine], m + "-", color=c, label=f"micro.solve with {name} (total)")
        if solver == "amg" and all("solve_cpu" in r for r in mine):
            # on a shared machine wall and CPU time part: the process's own work
            ax.loglog(N, [r["solve_cpu"] for r in mine], m + "--", color=c, lw=0.8,
                      label=f"micro.solve with {name}: CPU time")
        ax.loglog(N, [r["factorize"] for r in mine], m + ":", color=c, mfc="white",
                  label=f"{name} " + ("set-up" if solver.startswith("amg") else "factorisation"))
        bx.loglog(N, [r["rss"] for r in mine], m + "-", color=c, label=f"{name}: build + game + solve")
        if solver == "pardiso":
            f = np.array([r["factorize"] for r in mine])
            ax.loglog(N, f[-1] * (N / N[-1]) ** 1.5, "-.", color="black", lw=0.8,
                      label=r"$\propto N^{1.5}$ (nested dissection)")
    bx.loglog(Ng, [max(r["rss_rigidity"] for r in rows + games if r["particles"] == n) for n in sorted(game)], "o--",
              color="black", mfc="white", label="build + pebble game")
    bx.axhline(20.0, color="grey", lw=0.8, ls="--")
    bx.text(Ng[0], 20.0 * 1.08, "20 GB target", fontsize=8, color="grey")
    ax.axhline(300.0, color="grey", lw=0.8, ls="--")
    ax.text(Ng[0], 300.0 * 1.1, "5 min target", fontsize=8, color="grey")
    ax.set_xlabel("particles N")
    ax.set_ylabel("wall time (s)")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    bx.set_xlabel("particles N")
    bx.set_ylabel("peak resident memory (GB)")
    bx.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=1)
    fig.suptitle("disordered network (disorder 0.02, cutoff 1.02), rigid floor, roller walls; 2 cores, "
                 + (load or f"load average {os.getloadavg()[0]:.1f} at the end of the run"))
    paths = save_figure(fig, folder, "micro_scaling")
    plt.close(fig)
    print("figure:", ", ".join(paths))


if __name__ == "__main__":
    main()
