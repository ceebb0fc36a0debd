"""Study executors side by side: inline, local process pool, local Dask cluster.

The same study (an ensemble of small disordered networks under a point load, micro and
continuum floor profiles) is run by each executor into a fresh folder; the table prints
the wall time, the ratio to inline, and checks that every executor produced the same
results (floor profiles equal to round-off; timings differ by nature).

    python benchmarks/study_executors.py [--points N] [--rows R]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

# benchmarks/micro.py and benchmarks/compare.py would shadow the packages of those names
sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(os.path.dirname(os.path.abspath(__file__)), "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np  # noqa: E402

from slab import scene, study  # noqa: E402

SCENE = """
[scene]
models = ["continuum", "micro"]
outputs = ["floor_profile"]
[micro]
rows = {rows}
disorder = 0.04
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=8)
    ap.add_argument("--rows", type=int, default=24)
    args = ap.parse_args()
    base = scene.loads(SCENE.format(rows=args.rows), source="benchmark")
    points = study.expand(base, seeds=args.points)
    runs = [("inline", dict(jobs=1)), ("process pool x2", dict(jobs=2))]
    try:
        import dask.distributed  # noqa: F401

        runs.append(("dask LocalCluster x2", dict(workers=2)))
    except ImportError:
        pass
    tmp = Path(tempfile.mkdtemp(prefix="slab-bench-"))
    rows, ref = [], None
    try:
        for name, kw in runs:
            out = tmp / name.replace(" ", "_")
            t0 = time.perf_counter()
            res = study.run(points, out, quiet=True, figures=False, base=base, **kw)
            dt = time.perf_counter() - t0
            prof = {p.id: study.read_result(out / study.POINTS_DIR / p.filename)["micro_floor_szz"].values
                    for p in points}
            same = ref is None or all(np.array_equal(prof[k], ref[k]) for k in ref)
            ref = ref or prof
            rows.append((name, len(res.computed), dt, same))
            # resume: nothing to compute
            t0 = time.perf_counter()
            study.run(points, out, quiet=True, figures=False, base=base, **kw)
            rows[-1] += (time.perf_counter() - t0,)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    t_inline = rows[0][2]
    print(f"{args.points} points, {args.rows}-row networks (micro + continuum series)")
    print(f"{'executor':<22} {'points':>6} {'wall [s]':>9} {'vs inline':>9} {'resume [s]':>10} {'same results':>12}")
    for name, n, dt, same, t_resume in rows:
        print(f"{name:<22} {n:>6} {dt:>9.2f} {dt / t_inline:>9.2f} {t_resume:>10.2f} {str(same):>12}")


if __name__ == "__main__":
    with results.record("study_executors"):
        main()
