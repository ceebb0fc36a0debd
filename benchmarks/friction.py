"""Quasi-static frictional statics of a packing: the paper's six loaded states, and a big one.

    python benchmarks/friction.py                      # 80 x 29 (~2300 particles), F = 150
    python benchmarks/friction.py --columns 40 --rows 15 --increments 5
    python benchmarks/friction.py --big                # + ~1e5 particles at 90 degrees
    python benchmarks/friction.py --big --angles ""    # that alone (results/friction_big.txt)
    python benchmarks/friction.py --big --angles "" --big-packing big.npz --gaps 0.1   # a poured one
    python benchmarks/friction.py --threads 0          # no variable: core.linsolve's per-handle policy
    python benchmarks/friction.py --threads 1,2 --jobs 2   # one thread, two threads, two workers side by side
    python benchmarks/friction.py --threads 1,2 --jobs 2 --repeat 5   # the same five times, alternating: spread
    python benchmarks/friction.py --sweep --jobs 2     # slab sweep frictional_dem: a point's cost beyond its solve
    python benchmarks/friction.py --trade --angles 60  # speed against accuracy (results/friction_trade.txt)
    python benchmarks/friction.py --profile            # where each angle's time goes (results/friction_profile.txt)
    python benchmarks/friction.py --seeds 0,1,2,3,4 --set CHORD=0   # over packings, constants set (friction_seeds.txt)

A hexagonal packing of slightly polydisperse frictional disks (``micro.hexagonal_packing``:
dR/R = 8e-3, kn = 6000, kt = 3000, mu = 0.94, mu_wall = 0.35, at rest under gravity) is
loaded on the same resting state by a point force of 150 weights at 90, 75, 60, 45, 30 and
15 degrees, ramped in equal increments.  For each angle: wall time, linear solves
(factorisations), cap updates (frozen-cap minimisations), coupled Newton steps, halvings,
the contact states at full load, the largest rotation and its distance from the loaded
particle -- or the instability reported, with the particles it names.  The frictionless
solve of the same packing (one-sided active set) at 90 degrees is timed beside it.
``--big``: a 500 x 200 packing (~1e5 particles) at 90 degrees, wall time and peak memory,
the parts of the solve, and the final state's balance and cone checks; ``--big-packing``: a
saved packing instead (``Packing.save``, e.g. the paper's pour at 1e5 disks written by
``benchmarks/deposit.py --big 400x250 --save``), solved with near pairs ``--gaps``.
``--trade``: the speed/accuracy trade at each angle given: the number of increments (the
path is backward Euler in the load: its error against the finest path) and the balance
tolerance ``rtol``, each row timed and compared with the reference of 40 increments.
``--profile``: per angle, the solve's time split into refactorisations, the low-rank
updates' column solves, the other back-substitutions and the rest (contact law, residuals,
line searches, Python), and the work of the attempts that failed and were halved.
``--seeds``: the angles on packings of several seeds (``--set NAME=VALUE``: with a constant
of ``micro.coulomb`` or ``micro.friction`` changed): the iteration count of the hard angles
moves chaotically with any knob of the Newton iteration, so changes are compared over seeds.

``--jobs N``: after the serial tables, the same angles on N worker processes
(``slab.angles.solve_angles``: the packing built once here and inherited by the forked
workers, the angles dealt farthest from the vertical first, one PARDISO thread per worker);
each row is the worker's, asserted to be the serial path bit for bit (iterations,
factorisations, states, forces), and the summary gives the wall time from the pool's start
to its end beside the serial runs' wall and CPU of the same invocation.

Times: wall clock and the CPU time of the process (on a machine shared with other jobs
the wall clock is up to the number of jobs per core times the CPU time).

MKL runs PARDISO single-threaded unless ``--threads`` says otherwise (the variable
``MKL_NUM_THREADS`` is set before MKL loads): on a 2-core machine shared with other jobs
its OpenMP threads wait for each other, and each refactorisation takes several times
longer.  ``--threads 0`` sets no variable: the library's per-handle choice
(``core.linsolve.pardiso_threads``, one thread for matrices of this size) decides.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import os
import resource
import sys
import time
from dataclasses import replace

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != _HERE]


def _thread_counts(text):
    try:
        counts = [int(v) for v in str(text).split(",") if v.strip()]
    except ValueError:
        raise SystemExit(f"--threads: a thread count or a list of them, e.g. 1 or 1,2; got {text!r}") from None
    cpus = os.cpu_count() or 1
    if not counts or any(n < 0 or n > cpus for n in counts) or 0 in counts[1:]:
        raise SystemExit(f"--threads: counts in [1, {cpus}] (the CPUs; 0, MKL's default, only first or alone); "
                         f"got {text!r}")
    return counts


def _angles(text):
    """``--angles`` as a list of floats, at least one (an empty list recorded an empty run)."""
    try:
        angles = [float(a) for a in str(text).split(",") if a.strip()]
    except ValueError:
        raise SystemExit(f"--angles: degrees from the horizontal, e.g. 90,60; got {text!r}") from None
    if not angles:
        raise SystemExit(f"--angles: at least one angle, e.g. 90,60; got {text!r}")
    return angles


def _threads(argv):
    # before numpy, scipy or MKL load: the first thread count is read once from the
    # environment; the others are set at run time (threadpoolctl) before their table
    ap = argparse.ArgumentParser(add_help=False)
    ap.add_argument("--threads", type=str, default="1")
    n = _thread_counts(ap.parse_known_args(argv)[0].threads)[0]
    if n > 0:
        os.environ["MKL_NUM_THREADS"] = str(n)
    return n


_THREADS = _threads(sys.argv[1:])

import numpy as np  # noqa: E402

_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)
import threadpoolctl

import micro  # noqa: E402
from micro import coulomb, friction
from slab import angles as load_angles
from slab.study import executors

ANGLES = (90.0, 75.0, 60.0, 45.0, 30.0, 15.0)


def _peak_gb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def _row(pk, angle, force, increments, t_ref, gaps=0.0):
    t, c = time.perf_counter(), time.process_time()
    try:
        sol, err = micro.solve(pk, force=force, angle=angle, increments=increments, gaps=gaps), None
    except micro.PackingInstabilityError as exc:
        sol, err = None, exc
    dt, dc = time.perf_counter() - t, time.process_time() - c
    _print_row(pk, angle, dt, dc, t_ref, sol, err)
    return dt, dc, sol if err is None else err


def _print_row(pk, angle, dt, dc, t_ref, sol, err, note=""):
    lp = pk.load_particle
    if err is not None:
        print(f"{angle:5.0f} {dt:7.2f} {dc:6.2f} {dt / t_ref:6.1f} {'':>5} {'':>5} {'':>5} {'':>5} {'':>5} {'':>4} {'':>5} "
              f"{'':>5} {'':>5} {'':>8} {'':>5}  unstable beyond {err.load_factor:.3g} of F ({err.reason}): {len(err.particles)} "
              f"particles, e.g. {', '.join(map(str, err.particles[:6]))} (rows from the top: "
              f"{_rows_from_top(pk, err.particles[:6])}){note}")
        return
    i = sol.info
    last = i["increments"][-1]
    k = int(np.argmax(np.abs(sol.rotations)))
    dist = float(np.hypot(*(pk.positions[k] - pk.positions[lp])))
    print(f"{angle:5.0f} {dt:7.2f} {dc:6.2f} {dt / t_ref:6.1f} {i['iterations']:5d} {i['factorizations']:5d} "
          f"{i.get('low_rank_solves', 0):5d} {i['cap_updates']:5d} {i['coupled_steps']:5d} {i['halvings']:4d} {last['open']:5d} {last['stick']:5d} "
          f"{last['slip']:5d} {i['max_rotation']:8.2e} {dist:5.1f}  balanced to {i['residual']:.1e}{note}")


def _trade(pk, angle, force):
    """Increments and rtol against time and the difference from the finest path."""
    print(f"\nspeed against accuracy at {angle:g} deg (reference: 40 increments, rtol 1e-12); differences in "
          "units of F:\nd fn, d ft: largest difference of a normal / tangential contact force; d floor: of a floor "
          "force;\nstates: contacts in another state (open/stick/slip) than in the reference\n")
    runs = [(40, 1e-12), (20, 1e-12), (10, 1e-12), (10, 1e-10), (5, 1e-12), (2, 1e-12), (1, 1e-12)]
    ref = None
    print(f"{'incr':>4} {'rtol':>7} {'time s':>7} {'cpu s':>6} {'fact':>5} {'halv':>4} {'d fn':>8} {'d ft':>8} "
          f"{'d floor':>8} {'states':>6}")
    for n, rtol in runs:
        t, c = time.perf_counter(), time.process_time()
        try:
            sol = micro.solve(pk, force=force, angle=angle, increments=n, rtol=rtol)
        except micro.PackingInstabilityError as err:
            print(f"{n:4d} {rtol:7.0e} {time.perf_counter() - t:7.2f} {time.process_time() - c:6.2f}  unstable "
                  f"beyond {err.load_factor:.3g} of F ({err.reason})")
            continue
        dt, dc = time.perf_counter() - t, time.process_time() - c
        if ref is None:
            ref = sol
        dfn = np.abs(sol.contact_normal_forces - ref.contact_normal_forces).max() / force
        dft = np.abs(sol.contact_tangential_forces - ref.contact_tangential_forces).max() / force
        dfl = np.abs(sol.floor_forces()[1] - ref.floor_forces()[1]).max() / force
        nst = int(np.sum(sol.state != ref.state))
        print(f"{n:4d} {rtol:7.0e} {dt:7.2f} {dc:6.2f} {sol.info['factorizations']:5d} {sol.info['halvings']:4d} "
              f"{dfn:8.1e} {dft:8.1e} {dfl:8.1e} {nst:6d}")


def _pivots(pk, angles, force, runs):
    """What path following in the load would cost, from measured parts, before building it.

    A piecewise-linear homotopy in ``lambda`` takes every change of a contact's state
    (open/closed, stick/slip, slip sign) at its breakpoint, one pivot each; each pivot is
    at least one back-substitution with the current factorisation (the new column of a
    low-rank update; two for a contact that opens or closes), with a refactorisation every
    ``RANK_MAX`` columns (``micro.coulomb``'s update).  The number of pivots
    is bounded below by the contacts that changed state between successive increments of
    ever finer increment solves (a contact that changes and changes back inside one
    increment is not seen): it grows with the number of increments."""
    print(f"\npath following in the load, estimated (F = {force:g}): pivots >= the state changes between successive "
          "increments of the increment solver;\nthe parts timed on the solver's Jacobian at the first stable angle's "
          "final state, LU (PARDISO mtype 11), CPU ms\n")
    sol = None
    for angle in angles:
        try:
            sol = micro.solve(pk, force=force, angle=angle, increments=runs[0])
            break
        except micro.PackingInstabilityError:
            continue
    # the solver's own Jacobian at that state (the coefficients of micro.coulomb's Newton
    # steps, regularised as at convergence), LU on its fixed pattern
    ct, N = sol.contacts, pk.n_particles
    alive = np.ones(N, dtype=bool)
    alive[sol.rattlers] = False
    use = alive[ct.i] & (ct.wall | alive[np.where(ct.wall, 0, ct.j)])
    Gn, Gt, cols, gn, gt, _ = friction._matrices(ct, alive, use, N)
    st, mu = sol.state[use], sol.friction[use]
    law = coulomb.CoulombIncrements(Gn, Gt, cols, gn, gt, pk.kn, pk.kt, mu, np.zeros(len(st)), 1e-12, 1.0,
                                    solver="pardiso")
    g = coulomb.EPS_REG * pk.kn
    F = law._factor_general(np.where(st != coulomb.OPEN, pk.kn, g), np.where(st == coulomb.STICK, pk.kt, g),
                            np.where(st == coulomb.SLIP, mu * np.sign(sol.contact_tangential_forces[use]) * pk.kn, 0.0))
    K = F._A
    b1, b2 = np.ones(K.shape[0]), np.ones((K.shape[0], 2))
    d = np.ones(Gn.shape[1])

    def ms(fn, reps):
        c = time.process_time()
        for _ in range(reps):
            fn()
        return (time.process_time() - c) / reps * 1e3

    t_fact = ms(lambda: F.refactor(K, same_pattern=True), 20)
    t1, t2 = ms(lambda: F.solve(b1), 100), ms(lambda: F.solve(b2), 100)
    t_ratio = ms(lambda: np.min(np.abs(Gn @ d) + np.abs(Gt @ d)), 200)
    per = t1 + t_fact / max(coulomb.RANK_MAX, 1) + t_ratio
    print(f"{K.shape[0]} unknowns: refactorisation {t_fact:.2f}, solve with 1 column {t1:.2f}, with 2 columns {t2:.2f}, "
          f"ratio test {t_ratio:.2f}\nper pivot: floor (1 column) {t1:.2f}, estimate (1 column + a refactorisation "
          f"per {coulomb.RANK_MAX} columns + ratio test) {per:.2f}\n")
    print(f"{'angle':>5} {'incr':>5} {'cpu s':>6} {'fact':>5} {'iter':>5} {'changes':>7}   path following at the "
          "finest: floor s, estimate s")
    tot = {"cpu": 0.0, "floor": 0.0, "est": 0.0}
    for angle in angles:
        for n in runs:
            c = time.process_time()
            try:
                s_ = micro.solve(pk, force=force, angle=angle, increments=n)
                hist, info = s_.info["increments"], s_.info
            except micro.PackingInstabilityError as err:
                print(f"{angle:5.0f} {n:5d} {time.process_time() - c:6.2f}  unstable beyond {err.load_factor:.3g} of F")
                continue
            dc = time.process_time() - c
            P = sum(h["changed"] for h in hist)
            if n == runs[0]:
                tot["cpu"] += dc
            line = f"{angle:5.0f} {n:5d} {dc:6.2f} {info['factorizations']:5d} {info['iterations']:5d} {P:7d}"
            if n == runs[-1]:
                tot["floor"] += P * t1 / 1e3
                tot["est"] += P * per / 1e3
                line += f"   {P * t1 / 1e3:.2f}, {P * per / 1e3:.2f}"
            print(line)
    print(f"\nall stable angles: increment solver ({runs[0]} increments) {tot['cpu']:.2f} s CPU; path following at least "
          f"{tot['floor']:.2f} s, estimated {tot['est']:.2f} s (pivots of {runs[-1]} increments, a lower bound); load "
          f"average {' '.join(f'{v:.1f}' for v in os.getloadavg())}")


def _profile(pk, angles, force, increments):
    """Where the time of each angle goes: the parts of the solve, and the share of the
    attempts that failed and were halved."""
    print(f"\nwhere the time goes (F = {force:g}, {increments} increments); seconds of wall clock inside the "
          "solve unless marked CPU;\nfact: numerical refactorisations (count, s); cols: back-substitutions for the "
          "low-rank updates' new columns (count, s);\nsubst: the other back-substitutions and the updates' small "
          "dense algebra; rest: contact law, residuals, line searches, Python;\nfailed: iterations, "
          "factorisations and seconds of the attempts that failed and were halved\n")
    print(f"{'angle':>5} {'cpu s':>6} {'wall s':>6} {'iter':>5} {'fact':>5} {'fact s':>6} {'cols':>5} {'cols s':>6} "
          f"{'subst s':>7} {'rest s':>6} {'failed it':>9} {'fail fact':>9} {'fail s':>6}")
    tot = {"cpu": 0.0, "wall": 0.0, "fact": 0.0, "cols": 0.0, "subst": 0.0, "rest": 0.0, "failed": 0.0}
    for angle in angles:
        t, c = time.perf_counter(), time.process_time()
        try:
            sol = micro.solve(pk, force=force, angle=angle, increments=increments)
        except micro.PackingInstabilityError as err:
            dt, dc = time.perf_counter() - t, time.process_time() - c
            tot["cpu"] += dc
            tot["wall"] += dt
            print(f"{angle:5.0f} {dc:6.2f} {dt:6.2f}  unstable beyond {err.load_factor:.3g} of F ({err.reason}): "
                  "no counters returned")
            continue
        dt, dc = time.perf_counter() - t, time.process_time() - c
        i, tm = sol.info, sol.info["timings"]
        subst = tm["solve"] - tm["factorize"] - tm["columns"]
        rest = tm["total_newton"] - tm["solve"]
        for k, v in (("cpu", dc), ("wall", dt), ("fact", tm["factorize"]), ("cols", tm["columns"]), ("subst", subst),
                     ("rest", rest), ("failed", tm["failed_attempts"])):
            tot[k] += v
        print(f"{angle:5.0f} {dc:6.2f} {dt:6.2f} {i['iterations']:5d} {i['factorizations']:5d} {tm['factorize']:6.2f} "
              f"{i['low_rank_columns']:5d} {tm['columns']:6.2f} {subst:7.2f} {rest:6.2f} {i['failed_iterations']:9d} "
              f"{i['failed_factorizations']:9d} {tm['failed_attempts']:6.2f}")
    print(f"\nall angles: {tot['cpu']:.2f} s CPU, {tot['wall']:.2f} s wall; of the stable angles' solves: "
          f"factorisations {tot['fact']:.2f} s, update columns {tot['cols']:.2f} s, other substitutions "
          f"{tot['subst']:.2f} s, the rest {tot['rest']:.2f} s; failed attempts {tot['failed']:.2f} s; load average "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}")


def _seeds(args, seeds, settings):
    """The six angles on packings of several seeds, with solver constants set (NAME=VALUE of
    micro.coulomb or micro.friction): the cost of the hard angles moves chaotically with any
    knob of the Newton iteration, so a change is measured over seeds, not on one packing."""
    results.set_constants(settings, coulomb, friction)
    print(f"\nsolver constants set: {', '.join(settings) or 'none (the defaults)'}; F = {args.force:g}, "
          f"{args.increments} increments; per angle: CPU s, iterations / factorisations / halvings "
          "(U: unstable beyond that load factor)\n")
    total = {"cpu": 0.0, "iterations": 0, "factorizations": 0}
    for seed in seeds:
        pk = micro.hexagonal_packing(args.columns, args.rows, seed=seed)
        row, cpu = [], 0.0
        for angle in (float(a) for a in args.angles.split(",") if a):
            c = time.process_time()
            try:
                i = micro.solve(pk, force=args.force, angle=angle, increments=args.increments).info
                what = f"{i['iterations']}/{i['factorizations']}/{i['halvings']}"
                total["iterations"] += i["iterations"]
                total["factorizations"] += i["factorizations"]
            except micro.PackingInstabilityError as err:
                what = f"U{err.load_factor:.3g}"
            dc = time.process_time() - c
            cpu += dc
            row.append(f"{angle:g}: {dc:.2f} {what}")
        total["cpu"] += cpu
        print(f"seed {seed}: {cpu:6.2f} s CPU | " + " | ".join(row))
    print(f"\nall seeds: {total['cpu']:.2f} s CPU, {total['iterations']} iterations, {total['factorizations']} "
          f"factorisations (stable angles); load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}")


HEAD = (f"{'angle':>5} {'time s':>7} {'cpu s':>6} {'/fl.':>6} {'solve':>5} {'fact':>5} {'lr':>5} {'caps':>5} "
        f"{'coupl':>5} {'halv':>4} {'open':>5} {'stick':>5} {'slip':>5} {'max rot':>8} {'at d':>5}  result")


def _set_threads(n):
    """MKL's (PARDISO's) and its OpenMP runtime's threads from now on (threadpoolctl; numpy's
    OpenBLAS left as it is); what they report."""
    ctl = threadpoolctl.ThreadpoolController().select(internal_api=["mkl", "openmp"])
    if n > 0:
        ctl.limit(limits=n)
        # core.linsolve.pardiso_threads obeys the variable (the user's count) over MKL's limit
        os.environ["MKL_NUM_THREADS"] = str(n)
    return ", ".join(f"{d['internal_api']} {d['num_threads']}" for d in threadpoolctl.threadpool_info()
                     if d["internal_api"] in ("mkl", "openmp")) or f"{n} (MKL not loaded yet: its variable)"


def _same(a, b) -> str:
    """'' if two results of one angle are the same path bit for bit, else what differs."""
    if (a is None) != (b is None) or isinstance(a, Exception) != isinstance(b, Exception):
        return "solved in one run, refused in the other"
    if isinstance(a, Exception):
        same = (type(a) is type(b) and a.load_factor == b.load_factor and a.reason == b.reason
                and np.array_equal(a.particles, b.particles))
        return "" if same else f"refused differently ({a.load_factor}, {a.reason} / {b.load_factor}, {b.reason})"
    keys = ("iterations", "factorizations", "low_rank_solves", "cap_updates", "coupled_steps", "halvings")
    bad = [k for k in keys if a.info.get(k) != b.info.get(k)]
    bad += [k for k in ("state", "contact_normal_forces", "contact_tangential_forces", "displacements", "rotations")
            if not np.array_equal(getattr(a, k), getattr(b, k))]
    return ", ".join(bad)


def _angle_tables(pk, angles, args, t_smooth):
    """The six angles: one serial table per thread count of --threads, then (--jobs N)
    the same angles on N worker processes, each row checked against the serial one
    solved on one thread (bit for bit: iterations, factorisations, states, forces)."""
    counts = _thread_counts(args.threads)
    rounds = []
    for r in range(args.repeat):
        runs, loud = [], r == 0
        for n in counts:
            live = _set_threads(n) if n > 0 else "MKL's default"
            if loud:
                print(f"serial, one angle after the other; threads: {live}\n{HEAD}")
            total = cpu = 0.0
            res = {}
            with contextlib.ExitStack() as stack:
                if not loud:  # the rounds after the first: their summary line only
                    stack.enter_context(contextlib.redirect_stdout(stack.enter_context(open(os.devnull, "w"))))
                for angle in angles:
                    dt, dc, res[angle] = _row(pk, angle, args.force, args.increments, t_smooth)
                    total += dt
                    cpu += dc
            runs.append((f"serial, {n or 'default'} thread{'s' if n != 1 else ''}", total, cpu, res, n))
            if loud:
                print(f"\nall angles: {total:.2f} s wall, {cpu:.2f} s CPU (target <= 10 s on 2 cores); load average "
                      f"now {' '.join(f'{v:.1f}' for v in os.getloadavg())}\n")
        if args.jobs > 1:
            _set_threads(counts[0])
            ref = next((x for x in runs if x[4] == 1), runs[0])
            t, c = time.perf_counter(), time.process_time()
            par = load_angles.solve_angles(pk, angles, jobs=args.jobs, force=args.force, increments=args.increments)
            wall, parent_cpu = time.perf_counter() - t, time.process_time() - c
            workers = {}
            for x in par:
                workers[x.pid] = workers.get(x.pid, 0.0) + x.wall_time
            if loud:
                order = sorted(angles, key=lambda a: -load_angles.expected_cost(a))
                print(f"{len(workers)} worker processes ({executors.start_method()}, "
                      f"{executors.worker_threads(args.jobs)} PARDISO thread each), the angles dealt "
                      f"{', '.join(f'{a:g}' for a in order)}; each row: the worker's wall and CPU time, and "
                      f"whether the path is that of the table of {ref[0]} bit for bit\n{HEAD}")
            res = {}
            for x in par:
                what = _same(ref[3][x.angle], x.solution if x.error is None else x.error)
                # the worker's path must be the serial one's: same iterations, states, forces
                assert not what, f"{x.angle:g} deg on a worker differs from the serial solve: {what}"
                res[x.angle] = x.solution if x.error is None else x.error
                if loud:
                    _print_row(pk, x.angle, x.wall_time, x.cpu_time, t_smooth, x.solution, x.error,
                               note=f"; pid {x.pid}, = serial")
            cpu = sum(x.cpu_time for x in par) + parent_cpu
            busy = ", ".join(f"{v:.2f}" for v in sorted(workers.values(), reverse=True))
            runs.append((f"{args.jobs} workers", wall, cpu, res, 1))
            if loud:
                print(f"\nall angles on {args.jobs} workers: {wall:.2f} s wall from the pool's start to its end "
                      f"(workers busy {busy} s), {cpu:.2f} s CPU (workers' and this process's); the same paths as "
                      f"serially, bit for bit (asserted); load average now "
                      f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}\n")
        rounds.append(runs)
        print(f"round {r + 1}: " + "; ".join(f"{name} {w:.2f} s wall, {c:.2f} s CPU" for name, w, c, _, _ in runs)
              + f" (target <= 10 s wall on 2 cores); load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}",
              flush=True)
    if len(rounds) > 1:
        print(f"\nover {len(rounds)} alternating rounds, wall s: min / median / max (CPU s median)")
        for k, (name, *_rest) in enumerate(rounds[0]):
            w = np.array([rd[k][1] for rd in rounds])
            c = np.array([rd[k][2] for rd in rounds])
            print(f"  {name:>22}: {w.min():.2f} / {np.median(w):.2f} / {w.max():.2f}  ({np.median(c):.2f})")


def _sweep(args):
    """``slab sweep frictional_dem`` (the scene's six angles) inline and on ``--jobs``
    workers: per point its wall time in the worker, the frictional solve's own time and the
    rest (the scene's packing, the resting state, the continuum, coarse-graining, strong
    forces, the dataset); the whole sweep's wall and CPU (this process and its workers)."""
    import json
    import shutil
    import tempfile

    import xarray as xr

    from slab import scene as scenes
    from slab import study

    base = scenes.load(scenes.bundled_scenes_dir() / "frictional_dem.toml")
    points = study.expand(base)
    print(f"\nslab sweep frictional_dem: {len(points)} points ({', '.join(p.label() for p in points)}); "
          f"per point: wall s in its process, of which the frictional solve (micro.solve's timings) and the "
          "rest; refused points write no file\n")
    for jobs in dict.fromkeys((1, args.jobs)):
        out = tempfile.mkdtemp(prefix="friction-sweep-")
        kids = resource.getrusage(resource.RUSAGE_CHILDREN)
        t, c = time.perf_counter(), time.process_time()
        try:
            study.run(points, out, jobs=jobs, quiet=True, base=base, figures=True)
            failed = "none"
        except study.StudyIncomplete as exc:
            failed = "; ".join(f"{k[:6]}: {v[:60]}..." for k, v in exc.failed.items())
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        now = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu += (now.ru_utime + now.ru_stime) - (kids.ru_utime + kids.ru_stime)
        rows = []
        for f in sorted(os.listdir(os.path.join(out, "points"))):
            with xr.open_dataset(os.path.join(out, "points", f)) as ds:
                angle = json.loads(ds.attrs["scene_json"])["load"]["angle"]
                solve = json.loads(ds.attrs["micro_timings"])["total"]
                rows.append((angle, float(ds.attrs["timing_wall_s"]), solve, float(ds.attrs["timing_cpu_s"])))
        shutil.rmtree(out, ignore_errors=True)
        print(f"{'inline' if jobs == 1 else f'{jobs} workers'}:  angle  point s  solve s  rest s  point cpu s")
        for angle, w, sv, pc in sorted(rows, key=lambda r: -r[0]):
            print(f"{'':>10}{angle:5.0f} {w:8.2f} {sv:8.2f} {w - sv:7.2f} {pc:12.2f}")
        print(f"  the sweep: {wall:.2f} s wall, {cpu:.2f} s CPU (this process and its workers); points "
              f"{sum(r[1] for r in rows):.2f} s wall, {sum(r[3] for r in rows):.2f} s CPU, of which solves "
              f"{sum(r[2] for r in rows):.2f} s wall; failed: {failed}; "
              f"load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}\n", flush=True)


def _rows_from_top(pk, particles):
    z = pk.positions[:, 1]
    return ", ".join(f"{(z.max() - z[p]) / (np.sqrt(3) / 2):.0f}" for p in particles)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--columns", type=int, default=80)
    ap.add_argument("--rows", type=int, default=29)
    ap.add_argument("--force", type=float, default=150.0)
    ap.add_argument("--increments", type=int, default=10)
    ap.add_argument("--angles", type=str, default=",".join(f"{a:g}" for a in ANGLES))
    ap.add_argument("--big", action="store_true", help="also a 500 x 200 packing (~1e5 particles) at 90 deg")
    ap.add_argument("--big-size", type=str, default="500x200")
    ap.add_argument("--big-packing", type=str, default="", help="a saved packing (.npz) for --big")
    ap.add_argument("--gaps", type=float, default=0.0, help="near pairs of the --big solve (mean diameters)")
    ap.add_argument("--threads", type=str, default="1", help="MKL threads of the serial table (0: MKL's default); "
                    "a list, e.g. 1,2: one serial table per count, side by side in this run")
    ap.add_argument("--jobs", type=int, default=1, help="also the angles on this many worker processes "
                    "(slab.angles.solve_angles: one PARDISO thread each), beside the serial tables")
    ap.add_argument("--sweep", action="store_true", help="only `slab sweep frictional_dem` inline and on --jobs "
                    "workers: what a sweep point costs beyond its solve")
    ap.add_argument("--repeat", type=int, default=1, help="the serial tables and the worker run this many times, "
                    "alternating (the tables printed in full once, then one summary line per round)")
    ap.add_argument("--trade", action="store_true", help="only the speed/accuracy table at each angle given")
    ap.add_argument("--profile", action="store_true", help="only where the time of each angle goes "
                    "(results/friction_profile.txt)")
    ap.add_argument("--pivots", type=str, default="", help="only the path-following estimate, from increment solves "
                    "with these numbers of increments, e.g. 10,40 (results/friction_pivots.txt)")
    ap.add_argument("--seeds", type=str, default="", help="only the six angles on packings of these seeds, e.g. "
                    "0,1,2,3,4 (results/friction_seeds.txt)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="a constant of micro.coulomb or micro.friction, e.g. CHORD=0 (with --seeds or --big)")
    args = ap.parse_args(argv)
    # refused by name: --jobs 0 and --repeat 0 ran one serial round without a word
    if args.jobs < 1:
        ap.error(f"--jobs: worker processes, >= 1 (1: the serial tables only); got {args.jobs}")
    if args.repeat < 1:
        ap.error(f"--repeat: rounds, >= 1; got {args.repeat}")
    _angles(args.angles)
    print(f"MKL threads: {os.environ.get('MKL_NUM_THREADS', 'default') if _THREADS > 0 else 'default'}; the code "
          f"measured: {os.path.dirname(os.path.dirname(os.path.abspath(micro.__file__)))}")
    if args.seeds:
        _seeds(args, [int(v) for v in args.seeds.split(",")], args.set)
        return
    if args.sweep:
        _sweep(args)
        return
    if args.set:
        results.set_constants(args.set, coulomb, friction)
        print(f"solver constants set: {', '.join(args.set)}")
    t = time.perf_counter()
    pk = micro.hexagonal_packing(args.columns, args.rows)
    t_pack = time.perf_counter() - t
    print(f"packing {args.columns} x {args.rows}: {pk.n_particles} particles, {pk.n_bonds} contacts + "
          f"{len(pk.wall_particles)} wall contacts; built and settled in {t_pack:.2f} s")
    if args.trade:
        for angle in (float(a) for a in args.angles.split(",") if a):
            _trade(pk, angle, args.force)
        return
    if args.profile:
        _profile(pk, [float(a) for a in args.angles.split(",") if a], args.force, args.increments)
        return
    if args.pivots:
        _pivots(pk, [float(a) for a in args.angles.split(",") if a], args.force,
                [int(v) for v in args.pivots.split(",")])
        return
    t = time.perf_counter()
    try:
        smooth = micro.solve(replace(pk, friction=0.0, wall_friction=0.0), force=args.force, angle=90.0)
        what = f"{smooth.info['iterations']} iterations"
    except micro.PackingInstabilityError as err:
        # (reported, not hidden: a frictionless packing of these disks may have no nearby state)
        what = f"refused: {str(err)[:160]}..."
    t_smooth = time.perf_counter() - t
    print(f"frictionless (one-sided active set) at 90 deg: {t_smooth:.2f} s, {what}\n")
    print("time: wall clock, cpu: CPU time of the process; /fl.: wall time over the frictionless solve;\n"
          "solves: linear solves; fact: factorisations; lr: solves as low-rank updates; caps: cap updates (frozen-cap minimisations);\n"
          "coupled: coupled Newton steps; halv: increment halvings; open/stick/slip at full load\n")
    angles = [float(a) for a in args.angles.split(",") if a]
    if angles:
        _angle_tables(pk, angles, args, t_smooth)
    if args.big:
        t, c0 = time.perf_counter(), time.process_time()
        if args.big_packing:
            big = micro.Packing.load(args.big_packing)
            what = f"{args.big_packing} ({big.meta.get('protocol')}, {big.meta.get('columns')} x {big.meta.get('rows')})"
        else:
            c, r = (int(v) for v in args.big_size.split("x"))
            big = micro.hexagonal_packing(c, r)
            what = f"hexagonal {c} x {r}"
        t_pack = time.perf_counter() - t
        print(f"\nbig packing {what}: {big.n_particles} particles, {big.n_bonds} contacts + "
              f"{len(big.wall_particles)} wall contacts; built or read in {t_pack:.1f} s wall, "
              f"{time.process_time() - c0:.1f} s CPU; peak memory so far {_peak_gb():.2f} GB; gaps {args.gaps:g}; "
              f"load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
        print(f"{'angle':>5} {'time s':>7} {'cpu s':>6} {'/pack':>6} {'solve':>5} {'fact':>5} {'lr':>5} {'caps':>5} {'coupl':>5} {'halv':>4} "
              f"{'open':>5} {'stick':>5} {'slip':>5} {'max rot':>8} {'at d':>5}  result")
        _, _, sol = _row(big, 90.0, args.force, args.increments, t_pack, gaps=args.gaps)
        if not isinstance(sol, Exception):
            i = sol.info
            print(f"final state: residual {i['residual']:.2e} of the load (<= 1e-10 required), friction-cone excess "
                  f"{i['max_cone']:.2e} (<= 0), largest tension {i['max_tension']:.1e}; {i['n_dof']} unknowns; "
                  f"seconds: {', '.join(f'{k} {v:.1f}' for k, v in i['timings'].items())}")
        print(f"peak memory of the process: {_peak_gb():.2f} GB (target: loaded in <= 300 s); load average "
              f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    # the big run alone (--angles "") keeps its own results file
    alone = "--big" in sys.argv and any(a in ("--angles=", "--angles") for a in sys.argv) and \
        ("--angles=" in sys.argv or sys.argv[sys.argv.index("--angles") + 1:][:1] == [""])
    name = "friction_sweep" if "--sweep" in sys.argv else "friction_trade" if "--trade" in sys.argv else "friction_profile" if "--profile" in sys.argv else \
        "friction_seeds" if any(a.startswith("--seeds") for a in sys.argv) else \
        "friction_pivots" if any(
        a.startswith("--pivots") for a in sys.argv) else "friction_big" if alone else "friction"
    with results.record(name):
        main()
