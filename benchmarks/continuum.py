"""Speed versus accuracy of the continuum finite-element solver (a benchmark, not a test).

Case: slab h = 1, L = 4, Material.lattice(1, 1), rigid floor, roller walls, vertical unit force.
Error: relative floor-stress error at x/h in {0, 0.5, 1} against the series,
``max_i |s_FE(x_i) - s(x_i)| / |s(x_i)|`` (pointwise relative: the stricter measure; the error
relative to the peak is printed too).  Time: wall time end to end (meshing with an empty mesh
cache, assembly, solve, recovery, evaluation), best of ``--repeat`` runs (the machine is shared).

Rows: graded meshes (the default of ``continuum.solve``, scaled by ``resolution``) for P1-P4,
uniform gmsh meshes (``h_min = h_max``) for P2/P3, the available sparse solvers on one
configuration, and the naive baseline: a uniform structured P2 mesh (``skfem.MeshTri.init_tensor``)
solved with ``scipy.sparse.linalg.spsolve`` (same assembly and the same consistent floor
traction recovery, so the ratio measures the mesh, order and solver choices).  The last lines
give the time to reach the target error (default 1e-4) and the ratio to the baseline, both
measured in this run.

    python benchmarks/continuum.py [--target 1e-4] [--repeat 2] [--quick]
    python benchmarks/continuum.py --series     # the cost of the series reference

Results go to ``benchmarks/results/continuum.txt`` (``continuum_series.txt``) as well.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
import warnings

# run as a script, this folder is sys.path[0] and this file would shadow the continuum package
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np  # noqa: E402

import meshes  # noqa: E402
from continuum import Material, NearSingularMaterialWarning, PointForce, Slab, series, solve  # noqa: E402
from continuum.fem import assemble_and_solve  # noqa: E402
from core.linsolve import available as available_solvers  # noqa: E402
from continuum.solution import ContinuumSolution  # noqa: E402

SLAB = Slab(width=4.0, height=1.0, material=Material.lattice(1.0, 1.0))
FORCE = PointForce(1.0, 90.0)
X = np.array([0.0, 0.5, 1.0])


def errors(s, ref):
    e = np.abs(s - ref)
    return float(np.max(e / np.abs(ref))), float(np.max(e) / np.max(np.abs(ref)))


def timed(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        meshes.clear_cache()
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def ours(order, resolution=1.0, solver="auto", uniform=False):
    def run():
        kw = {}
        if uniform:
            from continuum.resolution import H_MAX

            hm = H_MAX[order] / resolution
            kw = dict(h_min=hm, h_max=hm)
        sol = solve(SLAB, FORCE, order=order, resolution=resolution, solver=solver, **kw)
        return sol, sol.floor_stress(X)

    return run


class _StructuredMesh:
    """A uniform structured triangulation in the shape of :class:`meshes.SlabMesh`."""

    def __init__(self, n):
        import skfem

        L, h = SLAB.width, SLAB.height
        m = skfem.MeshTri.init_tensor(np.linspace(-L / 2, L / 2, int(round(L * n)) + 1), np.linspace(0, h, n + 1))
        self.points, self.triangles = m.p.T.copy(), m.t.T.copy()
        self.region = np.zeros(len(self.triangles), dtype=int)
        f = m.facets[:, m.boundary_facets()].T
        pf = self.points[f]
        on = lambda c, v: np.all(np.abs(pf[:, :, c] - v) < 1e-12, axis=1)  # noqa: E731
        self.boundaries = {"floor": f[on(1, 0.0)], "top": f[on(1, h)], "left": f[on(0, -L / 2)],
                           "right": f[on(0, L / 2)]}
        for k in ("base", "substrate_left", "substrate_right"):
            self.boundaries[k] = np.zeros((0, 2), dtype=int)
        self.load_node = int(np.flatnonzero((np.abs(self.points[:, 0]) < 1e-12) & (np.abs(self.points[:, 1] - h) < 1e-12))[0])
        self.n_elements = len(self.triangles)


def naive(n):
    def run():
        mesh = _StructuredMesh(n)
        fe = assemble_and_solve(SLAB, FORCE, mesh, order=2, formulation="displacement", solver="spsolve")
        sol = ContinuumSolution(SLAB, FORCE, mesh, fe, {"n_dofs": len(fe.x), "order": 2, "solver": "spsolve"})
        return sol, sol.floor_stress(X)

    return run


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--target", type=float, default=1e-4, help="target relative error")
    ap.add_argument("--repeat", type=int, default=2, help="runs per row (best time is kept)")
    ap.add_argument("--quick", action="store_true", help="fewer rows")
    ap.add_argument("--baseline-budget", type=float, default=20.0,
                    help="stop refining the naive baseline after a run longer than this (s)")
    ap.add_argument("--series", action="store_true", help="time the series reference instead")
    args = ap.parse_args(argv)
    argv = sys.argv[1:] if argv is None else argv
    if args.series:
        with results.record("continuum_series", argv):
            series_cost(args.repeat)
        return 0
    with results.record("continuum", argv):
        return _fe(args)


def series_cost(repeat):
    """Modes and time of the series: solve + floor_stress at 100 points, and stress at 100
    scattered points, over width and anisotropy (best of ``repeat``)."""
    rng = np.random.default_rng(0)
    warnings.simplefilter("ignore", NearSingularMaterialWarning)  # the near-singular lattices are meant
    print("series reference (continuum.series), rigid floor, roller walls, h = 1, unit vertical force")
    print(f"{'material':<22} {'L/h':>5} {'modes':>7} {'floor 100 pts s':>16} {'stress 100 pts s':>17}")
    for name, mat in (("isotropic (lattice 1,1)", Material.lattice(1.0, 1.0)),
                      ("lattice K1/K2 = 1e-3", Material.lattice(1e-3, 1.0)),
                      ("lattice K1/K2 = 1e-4", Material.lattice(1e-4, 1.0))):
        for L in (4.0, 50.0):
            slab = Slab(width=L, height=1.0, material=mat)
            x = np.linspace(-L / 2, L / 2, 100)
            pts = np.column_stack([rng.uniform(-L / 2, L / 2, 100), rng.uniform(0.0, 1.0, 100)])

            def floor():
                sol = series.solve(slab, FORCE)
                sol.floor_stress(x)
                return sol

            t_floor, sol = timed(floor, repeat)
            t_stress, _ = timed(lambda: series.solve(slab, FORCE).stress(pts), repeat)
            print(f"{name:<22} {L:5g} {sol.n_modes:7d} {t_floor:16.4f} {t_stress:17.4f}", flush=True)


def _fe(args):
    ref = series.floor_stress(SLAB, FORCE, X)
    print(f"case: L=4, h=1, lattice(1,1), rigid floor, roller walls, unit vertical force; x/h = {X.tolist()}")
    print(f"series: sigma_zz = {np.array2string(ref, precision=8)}")
    print(f"sparse solvers available: {available_solvers()}\n")
    head = f"{'method':<34} {'n_dofs':>8} {'err(pointwise)':>15} {'err/peak':>10} {'time [s]':>9}"
    print(head)
    print("-" * len(head))
    rows = []

    def row(label, fn):
        t, (sol, s) = timed(fn, args.repeat)
        e, ep = errors(s, ref)
        rows.append((label, t, e, ep))
        print(f"{label:<34} {sol.info['n_dofs']:>8} {e:>15.2e} {ep:>10.2e} {t:>9.3f}", flush=True)

    res = {1: [0.5, 1, 2], 2: [0.5, 1, 2, 3], 3: [0.5, 0.75, 1, 1.5, 2], 4: [0.5, 0.75, 1, 1.5]}
    if args.quick:
        res = {1: [1], 2: [1, 2], 3: [0.75, 1, 1.5], 4: [0.75, 1]}
    for order in (1, 2, 3, 4):
        for r in res[order]:
            row(f"graded P{order} resolution {r:g}", ours(order, r))
    for order, rs in ((2, [1, 2]), (3, [1, 2])):
        for r in rs if not args.quick else rs[:1]:
            row(f"uniform P{order} h={0.04 / r if order == 2 else 0.12 / r:.3g}", ours(order, r, uniform=True))
    for name in available_solvers():
        row(f"graded P3 resolution 1, {name}", ours(3, 1.0, solver=name))
    print()
    base = []
    for n in (8, 16, 24, 32, 48, 64, 96):
        t, (sol, s) = timed(naive(n), 1)
        e, ep = errors(s, ref)
        base.append((n, t, e, ep))
        print(f"{'naive: uniform P2 n=' + str(n) + '/h, spsolve':<34} {sol.info['n_dofs']:>8} {e:>15.2e} {ep:>10.2e} {t:>9.3f}",
              flush=True)
        if e <= args.target or t > args.baseline_budget:
            break
    status = 0
    for k, measure in ((2, "pointwise relative error"), (3, "error relative to the peak")):
        print(f"\n{measure}, target {args.target:g}:")
        hit = [(r[1], r[0], r[k]) for r in rows if r[k] <= args.target]
        if not hit:
            print("  no configuration reached it")
            status = 1
            continue
        t_best, label, e_best = min(hit)
        print(f"  fastest: {label}: {t_best:.3f} s (error {e_best:.2e})")
        base_hit = [(b[1], b[0], b[k]) for b in base if b[k] <= args.target]
        if base_hit:
            t_base, n, e_base = base_hit[0]
            print(f"  naive baseline: n={n}/h, {t_base:.3f} s (error {e_base:.2e})")
            print(f"  speed-up at equal accuracy: {t_base / t_best:.1f}x")
        else:
            n, t_base, e_base = base[-1][0], base[-1][1], base[-1][k]
            print(f"  naive baseline did not reach it by n={n}/h ({t_base:.3f} s, error {e_base:.2e}): "
                  f"speed-up > {t_base / t_best:.1f}x (a lower bound)")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
