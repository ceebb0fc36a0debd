"""Two PARDISO threads on the paper's six angles: which way of running them is robustly faster.

    python benchmarks/friction_threads.py                 # 5 alternating rounds of every variant
    python benchmarks/friction_threads.py --rounds 3 --variants 1,2 --angles 90,60

The six angles (80 x 29 hexagonal packing, F = 150 weights, 10 increments) solved one after
the other in this process, once per variant per round, the variants alternating within
each round so that a change of the machine's load hits them alike:

- ``1``: PARDISO (MKL) on one thread (the benchmarks' default);
- ``2``: on two threads, OpenMP's default block time (its threads spin for 200 ms after a
  parallel region: the next refactorisation finds them awake);
- ``2-block0``: two threads, block time 0 everywhere (``KMP_BLOCKTIME=0``: they sleep at
  once and are woken for every parallel region);
- ``2-nodyn``: two threads with ``MKL_DYNAMIC`` off (MKL may not drop threads it judges
  idle).

Not measurable: two threads for the refactorisations and one for the back-substitutions
(``mkl_set_num_threads_local(1)`` around PARDISO's phase 33, restored after) segfaults in
the next refactorisation of the same handle (the nonsymmetric ``mtype = 11`` Jacobians):
PARDISO keeps per-thread work space from phase to phase, and the thread count may not
change between the phases of one factorisation.  Its back-substitutions are sequential
anyway (``iparm(25) = 0``, MKL's default).

Each row: the wall and CPU time of the six angles per round, their spread, and the
iterations (the same in every variant: the paths are the same; asserted).  The thread
counts are set at run time (``threadpoolctl``; ``MKL_NUM_THREADS=1`` at start).
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import importlib.util
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != _HERE]
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np
import threadpoolctl

_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)
import micro
from core import linsolve

ANGLES = (90.0, 75.0, 60.0, 45.0, 30.0, 15.0)
VARIANTS = ("1", "2", "2-block0", "2-nodyn")


def _mkl():
    for c in threadpoolctl.ThreadpoolController().lib_controllers:
        if c.internal_api == "mkl":
            return c.dynlib
    raise SystemExit("MKL is not loaded: this benchmark measures PARDISO's threads")


@contextlib.contextmanager
def variant(name):
    mkl, omp = _mkl(), linsolve._intel_openmp()
    ctl = threadpoolctl.ThreadpoolController().select(internal_api=["mkl", "openmp"])
    n = 1 if name == "1" else 2
    ctl.limit(limits=n)
    # core.linsolve.pardiso_threads obeys the variable (the user's count) over MKL's limit
    os.environ["MKL_NUM_THREADS"] = str(n)
    block = omp.kmp_get_blocktime() if omp is not None else None
    dyn = mkl.MKL_Get_Dynamic()
    try:
        if name == "2-block0" and omp is not None:
            omp.kmp_set_blocktime(0)
        if name == "2-nodyn":
            mkl.MKL_Set_Dynamic(ctypes.c_int(0))
        yield
    finally:
        if omp is not None:
            omp.kmp_set_blocktime(block)
        mkl.MKL_Set_Dynamic(ctypes.c_int(dyn))
        ctl.limit(limits=1)
        os.environ["MKL_NUM_THREADS"] = "1"


def six(pk, force, increments, angles=ANGLES):
    wall, cpu, its = time.perf_counter(), time.process_time(), []
    for a in angles:
        try:
            its.append(micro.solve(pk, force=force, angle=a, increments=increments).info["iterations"])
        except micro.PackingInstabilityError as err:
            its.append(f"U{err.load_factor:.3g}")
    return time.perf_counter() - wall, time.process_time() - cpu, its


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--variants", type=str, default=",".join(VARIANTS))
    ap.add_argument("--force", type=float, default=150.0)
    ap.add_argument("--increments", type=int, default=10)
    ap.add_argument("--angles", type=str, default=",".join(f"{a:g}" for a in ANGLES))
    args = ap.parse_args(argv)
    # by name before the packing is built (--rounds 0 or no variant ended in numpy's empty-array errors)
    if args.rounds < 1:
        ap.error(f"--rounds: >= 1; got {args.rounds}")
    try:
        angles = [float(a) for a in args.angles.split(",") if a.strip()]
    except ValueError:
        ap.error(f"--angles: degrees from the horizontal, e.g. 90,60; got {args.angles!r}")
    if not angles:
        ap.error("--angles: at least one angle")
    names = [v for v in args.variants.split(",") if v]
    if not names:
        ap.error(f"--variants: at least one of {', '.join(VARIANTS)}")
    for v in names:
        if v not in VARIANTS:
            raise SystemExit(f"--variants: one of {', '.join(VARIANTS)}; got {v!r}")
    pk = micro.hexagonal_packing(80, 29)
    six(pk, args.force, args.increments, angles[:1])  # warm: MKL loaded, every cache filled
    print(f"packing 80 x 29: {pk.n_particles} particles; the angles {args.angles} per variant per round, wall s / CPU s, "
          f"variants alternating; OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}, "
          f"KMP_BLOCKTIME={os.environ.get('KMP_BLOCKTIME', 'unset')}\n")
    rows = {v: [] for v in names}
    ref = None
    for r in range(args.rounds):
        line = []
        for v in (names if r % 2 == 0 else names[::-1]):
            with variant(v):
                w, c, its = six(pk, args.force, args.increments, angles)
            ref = ref or its
            assert its == ref, f"variant {v}: iterations {its}, not {ref}"
            rows[v].append((w, c))
            line.append(f"{v} {w:.2f}/{c:.2f}")
        print(f"round {r + 1}: " + ", ".join(line) + f"; load average {' '.join(f'{x:.1f}' for x in os.getloadavg())}",
              flush=True)
    print(f"\niterations per angle (every variant): {ref}\n")
    print(f"{'variant':>9} {'wall min':>8} {'median':>7} {'max':>7} {'spread':>7} {'cpu med':>7} {'wall/1':>7}")
    base = np.median([w for w, _ in rows[names[0]]])
    for v in names:
        w = np.array([x for x, _ in rows[v]])
        c = np.array([x for _, x in rows[v]])
        print(f"{v:>9} {w.min():8.2f} {np.median(w):7.2f} {w.max():7.2f} {w.max() - w.min():7.2f} "
              f"{np.median(c):7.2f} {np.median(w) / base:7.2f}")
    print(f"\n(wall/1: median wall over that of variant {names[0]}); load average now "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    with results.record("friction_threads"):
        main()
