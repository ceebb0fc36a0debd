"""PARDISO on one thread against two, side by side, on the project's large systems.

    python benchmarks/linsolve_threads.py                          # every case, 3 rounds
    python benchmarks/linsolve_threads.py --cases one_sided2 --rounds 5 --variants 1,2,policy

Run it without ``OMP_NUM_THREADS`` / ``MKL_NUM_THREADS`` in the environment: the variants set
the thread count themselves.  Each case is built once, solved once to warm up (MKL's start-up,
imports, the mesh and packing caches), then solved once per variant per round, the variants
alternating (``1, 2`` in odd rounds, ``2, 1`` in even ones) so that a change of the machine's
load hits them alike.  Variants:

- ``1`` / ``2``: every PARDISO handle on one / two threads (the user's override,
  ``MKL_NUM_THREADS``, set for the solve; MKL's own limit raised to it by ``threadpoolctl``);
- ``policy``: no variable set: :func:`core.linsolve.pardiso_threads` chooses per handle.

Cases: ``friction`` (the paper's 80 x 29 hexagonal frictional packing, F = 150 weights at 45
deg, 10 increments: nonsymmetric Jacobians of ~7e3 unknowns), ``friction_big`` (a hexagonal
packing of ~1e4 disks at 90 deg, 3 increments), ``one_sided1/2/3`` (the one-sided continuum of
the paper's case, ``continuum.solve(slab, force, order=2, resolution=r)``: ~50 refactorisations
of one SPD matrix), ``lattice1e5`` / ``lattice1e6`` (harmonic triangular lattices, one SPD
factorisation), ``moduli1e5`` (``micro.effective_moduli`` of a disordered 316 x 316 network).

Per run: wall and CPU time (``time.process_time``: all threads of the process) and the
1-minute load average before it; per case: the PARDISO handles made (unknowns, stored
nonzeros, nonzeros of the factor from PARDISO's analysis, the threads the handle ran) and the
largest difference of the case's result between the variants relative to its size (asserted
at most 1e-8: two threads sum in another order, the same answer to round-off).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != _HERE]

import numpy as np
import threadpoolctl

_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import micro
from continuum import Material, PointForce, Slab, solve
from core import linsolve

ROW = math.sqrt(3.0) / 2
VARIANTS = ("1", "2", "policy")
#: largest relative difference of a case's result between variants (round-off of another summation order)
SAME = 1e-8


def _rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(np.abs(np.asarray(b)).max(), 1e-300))


# --- cases: build() once, run(built) -> result vector --------------------------------------

def _friction_build():
    return micro.hexagonal_packing(80, 29)


def _friction_run(pk):
    return micro.solve(pk, force=150.0, angle=45.0, increments=10).displacements.ravel()


def _friction_big_build():
    return micro.hexagonal_packing(171, 59)


def _friction_big_run(pk):
    return micro.solve(pk, force=150.0, angle=90.0, increments=3).displacements.ravel()


def _one_sided_build():
    return Slab(width=80.0, height=29 * ROW, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0 / ROW)


def _one_sided_run(res):
    xs = np.linspace(-40.0, 40.0, 4001)

    def run(slab):
        return solve(slab, PointForce(150.0), order=2, resolution=res).floor_stress(xs)
    return run


def _lattice_build(columns, rows):
    return lambda: micro.triangular_lattice(columns, rows)


def _lattice_run(net):
    return micro.solve(net).displacements.ravel()


def _moduli_build():
    return micro.triangular_lattice(316, 316, disorder=0.02, cutoff=1.02, seed=1, layout="staggered")


def _moduli_run(net):
    m = micro.effective_moduli(net, solver="pardiso")
    return np.array([m.C11, m.C22, m.C12, m.C66, m.C16, m.C26])


CASES = {
    "friction": (_friction_build, _friction_run),
    "friction_big": (_friction_big_build, _friction_big_run),
    "one_sided1": (_one_sided_build, _one_sided_run(1.0)),
    "one_sided2": (_one_sided_build, _one_sided_run(2.0)),
    "one_sided3": (_one_sided_build, _one_sided_run(3.0)),
    "lattice1e5": (_lattice_build(341, 293), _lattice_run),
    "lattice1e6": (_lattice_build(1155, 866), _lattice_run),
    "moduli1e5": (_moduli_build, _moduli_run),
}


# --- instrumentation: the handles a run makes ---------------------------------------------

_handles = []
_orig_phase = linsolve.PardisoFactor._phase


def _phase(self, phase, b=None):
    if phase == 11:
        self._solver.iparm[17] = -1  # report the factor's nonzeros (PARDISO's iparm(18))
        x = _orig_phase(self, phase, b)
        _handles.append((self.n, self._A.nnz, int(self._solver.iparm[17]), self.threads, self.mtype))
        return x
    return _orig_phase(self, phase, b)


linsolve.PardisoFactor._phase = _phase


def _set_variant(v):
    for var in linsolve.THREAD_VARIABLES:
        os.environ.pop(var, None)
    if v != "policy":
        os.environ["MKL_NUM_THREADS"] = v
    cores = os.cpu_count() or 1
    # MKL's own limit: the variant's count, or the cores for the policy (MKL's default)
    threadpoolctl.ThreadpoolController().select(internal_api="mkl").limit(limits=cores if v == "policy" else int(v))


def _run(case, built, v):
    _set_variant(v)
    _handles.clear()
    load = os.getloadavg()[0]
    w, c = time.perf_counter(), time.process_time()
    out = CASES[case][1](built)
    return time.perf_counter() - w, time.process_time() - c, load, out, list(_handles)


def _summary(handles):
    if not handles:
        return "no PARDISO handle"
    kinds = sorted(set(handles))
    return "; ".join(f"{sum(h == k for h in handles)} x (n {k[0]}, nnz {k[1]}, factor nnz {k[2]}, "
                     f"{k[3]} thread{'s' if k[3] > 1 else ''}, mtype {k[4]})" for k in kinds)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES), help=f"comma-separated, of {', '.join(CASES)}")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--variants", default="1,2", help=f"comma-separated, of {', '.join(VARIANTS)}")
    args = ap.parse_args(argv)
    cases = [c for c in args.cases.split(",") if c]
    variants = [v for v in args.variants.split(",") if v]
    for c in cases:
        if c not in CASES:
            raise SystemExit(f"--cases: each one of {', '.join(CASES)}; got {c!r}")
    for v in variants:
        if v not in VARIANTS:
            raise SystemExit(f"--variants: each one of {', '.join(VARIANTS)}; got {v!r}")
    if args.rounds < 1:
        raise SystemExit(f"--rounds must be >= 1, got {args.rounds}")
    user = {v: os.environ.get(v) for v in linsolve.THREAD_VARIABLES if os.environ.get(v)}
    print(f"PARDISO threads, {' vs '.join(variants)}, {args.rounds} alternating rounds; cores {os.cpu_count()}; "
          f"PARDISO_THREADS_FROM {linsolve.PARDISO_THREADS_FROM}; thread variables at start: {user or 'none'}")
    summary = []
    for case in cases:
        built = CASES[case][0]()
        _run(case, built, variants[0])  # warm-up
        rows = {v: [] for v in variants}
        ref, diff, made = None, 0.0, {}
        print(f"\n{case}:")
        for r in range(args.rounds):
            line = []
            for v in (variants if r % 2 == 0 else variants[::-1]):
                w, c, load, out, handles = _run(case, built, v)
                ref = out if ref is None else ref
                diff = max(diff, _rel(out, ref))
                rows[v].append((w, c, load))
                made[v] = handles
                line.append(f"{v}: {w:7.2f} s wall {c:7.2f} s CPU (load {load:4.1f})")
            print(f"  round {r + 1}: " + " | ".join(line), flush=True)
        assert diff <= SAME, f"{case}: the variants' results differ by {diff:.1e} (relative), above {SAME:.0e}"
        for v in variants:
            print(f"  {v:>6} handles: {_summary(made[v])}")
        print(f"  largest difference between variants / largest value: {diff:.1e}")
        base = np.median([x[0] for x in rows[variants[0]]])
        for v in variants:
            w = np.array([x[0] for x in rows[v]])
            c = np.array([x[1] for x in rows[v]])
            summary.append((case, v, w.min(), np.median(w), w.max(), np.median(c), np.median(w) / base,
                            sum(a < b for a, b in zip(w, [x[0] for x in rows[variants[0]]]))))
    print(f"\n{'case':>13} {'variant':>7} {'wall min':>8} {'median':>7} {'max':>7} {'CPU med':>7} "
          f"{'wall/' + variants[0]:>7} {'rounds faster than ' + variants[0]:>26}")
    for case, v, lo, med, hi, cpu, ratio, faster in summary:
        print(f"{case:>13} {v:>7} {lo:8.2f} {med:7.2f} {hi:7.2f} {cpu:7.2f} {ratio:7.2f} {faster:26d}")
    print(f"\n(wall/{variants[0]}: median wall over variant {variants[0]}'s, same case; load average now "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())})")


if __name__ == "__main__":
    with results.record("linsolve_threads"):
        main()
