"""Fuzz the public boundary: every call in a process of its own, with a time and memory limit.

    python benchmarks/fuzz_boundary.py                 # every case
    python benchmarks/fuzz_boundary.py --only floor    # cases whose id contains "floor"
    python benchmarks/fuzz_boundary.py --cli           # the command-line cases too

Each case is a snippet of Python (or a command line).  An outcome is one of

- ``refused``: a ``ValueError`` (or one of the project's own errors) whose message names the
  word the case expects (the parameter);
- ``unnamed``: a ``ValueError`` whose message does not name it;
- ``ok``: it returned; ``nan`` if what it returned holds a NaN or an infinity;
- ``CRASH``: any other exception (its type and message);
- ``TIMEOUT`` / ``DIED``: the time limit was reached / the process died (memory).

The cases that should be refused carry their word; those that should work carry ``None``.
The table ends with the count of each outcome; a clean boundary has no CRASH, TIMEOUT, DIED,
unnamed and no ``nan`` where a result was expected.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

SETUP = """
import math, numpy as np
import continuum, micro, compare
from continuum import Material, Floor, Slab, PointForce, solve, series
from micro.distribution import force_distribution
from compare import force_chains, pipeline, crossover, overlay, measures, ensemble, contact_stress
def net(): return micro.triangular_lattice(11, 6)
def msol(): return micro.solve(net())
def slab(**kw): return Slab(4.0, 1.0, Material.lattice(1.0, 1.0), **kw)
def csol(): return solve(slab(), PointForce(), order=1, resolution=0.5)
def pk(): return micro.hexagonal_packing(11, 5)
"""

# (id, code, word): word is what a refusal must name; None where the call must work
CASES = [
    # ---- issue 13, item 3, as filed
    ("floor_stress_string", "csol().floor_stress('0')", "x"),
    ("floor_stress_bool", "csol().floor_stress([True])", "x"),
    ("stress_string", "csol().stress([['0', '1']])", "points"),
    ("stress_bool", "csol().stress([[True, False]])", "points"),
    ("series_floor_string", "series.floor_stress(slab(), PointForce(), '0')", "x"),
    ("series_floor_bool", "series.floor_stress(slab(), PointForce(), [True])", "x"),
    ("cg_none", "compare.coarse_grain(None, [[0, 1]])", "sol"),
    ("cg_points_bool", "compare.coarse_grain(msol(), [[True, False]])", "points"),
    ("cg_floor_none", "compare.floor_stress(None, [0.0])", "sol"),
    ("micro_solve_none", "micro.solve(None)", "net"),
    ("eff_moduli_none", "micro.effective_moduli(None)", "net"),
    ("equiv_none", "micro.equivalent_slab(None)", "net"),
    ("contacts_none", "contact_stress.stress([[0, 1]], None)", "contacts"),
    ("pipeline_abc", "pipeline.run('abc')", "pairing"),
    ("hexpack_no_gravity", "micro.solve(micro.hexagonal_packing(21, 9), force=1, gravity=0)", "gravity"),
    ("equiv_one_sided_g0", "micro.equivalent_slab(net(), one_sided=True)", "gravity"),
    ("kernel_wide", "compare.kernel('gaussian', width=1e160).marginal(np.array([0.0]))", "width"),
    ("kernel_narrow", "compare.kernel('gaussian', width=1e-160).marginal(np.array([0.0]))", "width"),
    ("cg_wide", "compare.coarse_grain(msol(), [[0, 1]], width=1e160)", "width"),
    ("cg_narrow", "compare.coarse_grain(msol(), [[0, 1]], width=1e-160)", "width"),
    ("cg_floor_narrow", "compare.floor_stress(msol(), [0, .5], width=1e-160)", "width"),
    ("cg_floor_wide", "compare.floor_stress(msol(), [0, .5], width=1e160)", "width"),
    ("slab_tiny", "solve(Slab(1e-300, 1e-300, Material.lattice(1, 1)), PointForce(), order=1)", "width"),
    ("slab_tiny_ctor", "Slab(1e-300, 1e-300, Material.lattice(1, 1))", "width"),
    ("lattice_huge", "micro.triangular_lattice(10**12, 4)", "columns"),
    ("cg_full_yes", "compare.coarse_grain(msol(), [[0, 1]], full='yes')", "full"),
    ("material_lattice_tiny", "Material.lattice(1e-300, 1)", "K1"),
    ("resolution_1e3", "solve(slab(), PointForce(), order=1, resolution=1e3)", "resolution"),
    ("load_1e300", "csol_ = solve(slab(), PointForce(1e300), order=1, resolution=0.5); r = csol_.floor_stress([0.0])",
     "magnitude"),
    ("fd_three", "d = force_distribution([1, 2, 3]); r = (d.tail_bins == 0 and math.isnan(d.slope)) or 1 / 0", None),
    ("sff_cuts_nan", "force_chains.strong_force_fraction(msol(), cuts=[float('nan')])", "cuts"),
    ("cutoff_1", "n = micro.triangular_lattice(21, 12, cutoff=1.0); "
                 "r = n.n_bonds == micro.triangular_lattice(21, 12).n_bonds or 1 / 0", None),
]


def _run_case(code: str, timeout: float, mem_gb: float) -> dict:
    prog = SETUP + "\n" + f"""
import json, sys, traceback, warnings
warnings.simplefilter("ignore")
def _finite(v, depth=0):
    if depth > 3: return True
    if isinstance(v, (str, bytes)): return True
    if isinstance(v, (float, int, np.floating, np.integer)): return bool(np.isfinite(v))
    if isinstance(v, np.ndarray):
        return not np.issubdtype(v.dtype, np.number) or bool(np.all(np.isfinite(v)))
    if isinstance(v, (tuple, list)): return all(_finite(e, depth + 1) for e in v)
    if isinstance(v, dict): return all(_finite(e, depth + 1) for e in v.values())
    return True
try:
    r = None
    exec(compile({code!r}, "<case>", "exec"))
    out = {{"kind": "ok" if _finite(r) else "nan", "message": repr(r)[:200]}}
except ValueError as e:
    out = {{"kind": "ValueError", "type": type(e).__name__, "message": str(e)}}
except Exception as e:
    tb = traceback.extract_tb(e.__traceback__)[-1]
    out = {{"kind": "CRASH", "type": type(e).__name__, "message": str(e)[:300],
           "where": f"{{tb.filename.split('/')[-2:]}}:{{tb.lineno}}"}}
print("@@" + json.dumps(out))
"""
    # results are in the last expression assigned to r: wrap bare expressions
    env = dict(os.environ, PYTHONPATH=ROOT, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1")
    limit = int(mem_gb * 2**30)

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    try:
        p = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, timeout=timeout,
                           env=env, preexec_fn=cap, cwd=tempfile.gettempdir())
    except subprocess.TimeoutExpired:
        return {"kind": "TIMEOUT"}
    for line in p.stdout.splitlines()[::-1]:
        if line.startswith("@@"):
            return json.loads(line[2:])
    return {"kind": "DIED", "message": (p.stderr.strip().splitlines() or ["?"])[-1][:200]}


def _as_assignment(code: str) -> str:
    """``expr`` -> ``r = expr`` so that its value is checked for NaN."""
    last = code.rsplit(";", 1)
    tail = last[-1].strip()
    if "=" in tail.split("(")[0]:
        return code
    return (last[0] + "; " if len(last) == 2 else "") + "r = " + tail


def classify(res: dict, word) -> str:
    kind = res["kind"]
    if kind == "ValueError":
        if word is None:
            return "refused?"  # a call that should work was refused
        return "refused" if word.lower() in res["message"].lower() else "unnamed"
    if kind == "ok" and word is not None:
        return "accepted"
    return kind


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="run the cases whose id contains this text")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds per case")
    ap.add_argument("--memory", type=float, default=3.0, help="GB of address space per case")
    ap.add_argument("--cli", action="store_true", help="the command-line cases too")
    args = ap.parse_args(argv)
    cases = [c for c in CASES if args.only in c[0]]
    if args.cli:
        from fuzz_cli import CLI_CASES
        cases += [c for c in CLI_CASES if args.only in c[0]]
    counts: dict = {}
    for cid, code, word in cases:
        t0 = time.perf_counter()
        res = _run_case(_as_assignment(code), args.timeout, args.memory)
        out = classify(res, word)
        counts[out] = counts.get(out, 0) + 1
        msg = res.get("message", "")
        extra = f" {res.get('type', '')} {res.get('where', '')}".rstrip()
        print(f"{cid:28s} {out:9s} {time.perf_counter() - t0:5.1f}s{extra}: {msg[:150]}", flush=True)
    print("outcomes:", ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))


if __name__ == "__main__":
    main()
