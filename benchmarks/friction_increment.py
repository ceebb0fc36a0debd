"""The hard last increment of the 10^5-particle frictional load, saved once and replayed.

    python benchmarks/friction_increment.py --save /tmp/big_last.npz      # load to 0.9 F, save, stop
    python benchmarks/friction_increment.py --replay /tmp/big_last.npz    # the last increment alone
    python benchmarks/friction_increment.py --replay /tmp/big_last.npz --set BACKTRACK=2 --budget 300

``benchmarks/friction.py --big`` (hexagonal 500 x 200, F = 150 at 90 deg, 10 increments)
spends most of its time in the increment from 0.9 F to F: increments 1-9 converge in 5-16
Newton steps each, the last one stalls and is halved.  ``--save`` runs that load once and
writes, when the last increment is first attempted, what the increment solver
(:meth:`micro.coulomb.CoulombIncrements.solve`) takes: the loads at 0.9 F and F, the state at
0.9 F (displacements, tangential stretches) and the predictor, with the packing itself (so
the replay does not rebuild it).  ``--replay`` solves that increment alone with the halving
rules of :func:`micro.friction._solve_frictional` (restated here: halve on failure, the cap
fixed point from ``FALLBACK_FROM`` of the increment down, back to the full increment after a
success), printing every attempt (load factor,
outcome, CPU seconds, Newton steps, factorisations, cap updates) and the total.  ``--set
NAME=VALUE`` changes a constant of ``micro.coulomb`` or ``micro.friction`` first.  Results go to ``benchmarks/results/friction_increment.txt``.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != _HERE]
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np

_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)
import micro
from micro import coulomb, friction


class _Stop(Exception):
    pass


def _save(path, size, force, increments):
    c, r = (int(v) for v in size.split("x"))
    t, p = time.perf_counter(), time.process_time()
    pk = micro.hexagonal_packing(c, r)
    pk.save(path + ".packing.npz")
    print(f"packing {c} x {r}: {pk.n_particles} particles, {time.perf_counter() - t:.1f} s wall, "
          f"{time.process_time() - p:.1f} s CPU", flush=True)
    orig = coulomb.CoulombIncrements.solve
    last = 1.0 - 1.0 / increments
    seen = {}

    def solve(self, f, u_p, xi_p, x0=None, fallback=True):
        seen.setdefault("f0", f.copy())   # the first call: gravity alone (lambda = 0)
        lam = float(np.dot(f - seen["f0"], seen["dir"]) / np.dot(seen["dir"], seen["dir"])) if "dir" in seen else None
        if lam is None and "f0" in seen and np.any(f != seen["f0"]):
            seen["dir"] = (f - seen["f0"]) * increments   # the first increment's load, scaled to F
            lam = 1.0 / increments
        t = time.process_time()
        if lam is not None and abs(lam - 1.0) < 1e-9 and "f_last" in seen:
            np.savez(path, f_prev=seen["f_last"], f=f, u_p=u_p, xi_p=xi_p, x0=u_p if x0 is None else x0,
                     lam_prev=last, lam_before=last - 1.0 / increments, force=force, increments=increments)
            print(f"saved the start of the last increment to {path}", flush=True)
            raise _Stop()
        res = orig(self, f, u_p, xi_p, x0, fallback)
        if lam is not None and abs(lam - last) < 1e-9:
            seen["f_last"] = f.copy()
        print(f"  increment to {lam if lam is not None else 0.0:.4g} F: {res['iterations']} steps, "
              f"{time.process_time() - t:.1f} s CPU", flush=True)
        return res

    coulomb.CoulombIncrements.solve = solve
    t, p = time.perf_counter(), time.process_time()
    try:
        micro.solve(pk, force=force, angle=90.0, increments=increments)
        print("the load finished without reaching its last increment (nothing saved)")
    except _Stop:
        print(f"load to {last:g} F: {time.perf_counter() - t:.1f} s wall, {time.process_time() - p:.1f} s CPU")
    finally:
        coulomb.CoulombIncrements.solve = orig


def _replay(path, budget):
    S = np.load(path)
    pk = micro.Packing.load(path + ".packing.npz")
    orig = coulomb.CoulombIncrements.solve
    lam0, lam1 = float(S["lam_prev"]), 1.0

    def load(lam):
        return S["f_prev"] + (lam - lam0) / (lam1 - lam0) * (S["f"] - S["f_prev"])

    def drive(law):
        u, xi = S["u_p"], S["xi_p"]
        # the predictor of the saved attempt is u + (u - u_before): the state one increment back
        prev = (float(S["lam_before"]), 2 * u - S["x0"])
        lam, base = lam0, lam1 - lam0
        step = base
        smallest_step = base / 2 ** 8
        c0, w0, k0 = time.process_time(), time.perf_counter(), dict(law.counters)
        print(f"{'to F':>8} {'fallbk':>6} {'result':>15} {'cpu s':>6} {'steps':>5} {'fact':>5} {'caps':>5}")
        while lam < lam1 - 1e-12:
            target = min(lam + step, lam1)
            if lam1 - target < 1e-12:
                target = lam1
            smallest = step <= smallest_step
            x0 = u + (target - lam) / (lam - prev[0]) * (u - prev[1])
            fb = smallest or step <= base * friction.FALLBACK_FROM
            a0, t = dict(law.counters), time.process_time()
            try:
                res, why = orig(law, load(target), u, xi, x0, fb), "balanced"
            except coulomb.IncrementFailure as err:
                res, why = None, err.reason
            d = {k: law.counters[k] - a0[k] for k in ("iterations", "factorizations", "outer")}
            print(f"{target:8.5f} {fb!s:>6} {why:>15} {time.process_time() - t:6.1f} "
                  f"{d['iterations']:5d} {d['factorizations']:5d} {d['outer']:5d}", flush=True)
            if res is None:
                if smallest:
                    print("refused: the smallest increment failed")
                    break
                step *= 0.5
            else:
                prev, u, xi, lam = (lam, u), res["u"], res["xi"], target
                step = min(2 * step, base)
            if time.process_time() - c0 > budget:
                print(f"CPU budget of {budget:g} s used up")
                break
        d = {k: law.counters[k] - k0[k] for k in law.counters}
        print("total: " + json.dumps(dict(reached=round(lam, 6), cpu=round(time.process_time() - c0, 1),
                                          wall=round(time.perf_counter() - w0, 1), **d)), flush=True)
        raise _Stop()

    def solve(self, *a, **k):
        drive(self)

    coulomb.CoulombIncrements.solve = solve
    try:
        micro.solve(pk, force=float(S["force"]), angle=90.0, increments=int(S["increments"]))
    except _Stop:
        pass
    finally:
        coulomb.CoulombIncrements.solve = orig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--save", type=str, default="")
    ap.add_argument("--replay", type=str, default="")
    ap.add_argument("--size", type=str, default="500x200")
    ap.add_argument("--force", type=float, default=150.0)
    ap.add_argument("--increments", type=int, default=10)
    ap.add_argument("--budget", type=float, default=1200.0, help="CPU seconds of the replay")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    args = ap.parse_args(argv)
    results.set_constants(args.set, coulomb, friction)
    print(f"the code measured: {os.path.dirname(os.path.dirname(os.path.abspath(micro.__file__)))}; "
          f"constants set: {', '.join(args.set) or 'none'}")
    if args.save:
        _save(args.save, args.size, args.force, args.increments)
    if args.replay:
        _replay(args.replay, args.budget)


if __name__ == "__main__":
    with results.record("friction_increment"):
        main()
