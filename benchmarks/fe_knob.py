"""The FE accuracy knob measured: is ``solve(..., rtol=...)`` honest, and what does it cost?

For a matrix of slabs (materials: isotropic nu = 0.3 and 0.49, lattice K1/K2 = 1, 0.1, 0.01;
floors: rigid, frictionless, Winkler soft and stiff, substrate; walls: roller, clamped, free)
and requested tolerances, each row gives the solver's estimate, the true error, their ratio,
the wall time (all levels and their checks) and the unknowns of the returned solution.

True error: the maximum of ``|sigma_zz(x, 0) - reference|`` over the dense floor points
(``continuum.accuracy.dense_floor_x`` of the returned solution, with an 8001-point uniform
grid; with clamped or free walls inside the norm's wall margin), relative to the reference's
peak.  Reference: ``continuum.series`` (rtol 1e-12) for roller walls; for clamped and free
walls a much finer solve of the project itself (P6 on the hp mesh at resolution
``--ref-resolution``, its own accuracy printed: the difference to P6 at two thirds of that
resolution; a ratio is counted only where the error is at least 5 times that).

Tables, in the order printed: where NGSolve is installed (the optional ``bench`` extra),
``rtol = 1e-5`` timed side by side with NGSolve's order-6 solve of the same slab on a mesh
refined geometrically towards the load, both against the series, in the same run; the error,
unknowns and time per order on the hp mesh family; the default solve (``solve(slab, force)``:
no order, no rtol), whose error the README promises to be at most 1e-3 of the peak for every
material of the matrix; the knob.

    python benchmarks/fe_knob.py [--quick] [--rtols 1e-2,1e-3,1e-4,1e-5] [--cases 'NAME;NAME...']

Results go to ``benchmarks/results/fe_knob.txt`` as well.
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
from continuum import Floor, Material, PointForce, Slab, series, solve  # noqa: E402
from continuum.accuracy import dense_floor_x  # noqa: E402
from continuum.solve import solve_once  # noqa: E402

MATERIALS = {
    "iso nu=0.3": Material.isotropic(1.0, 0.3),
    "iso nu=0.49": Material.isotropic(1.0, 0.49),
    "K1/K2=1": Material.lattice(1.0, 1.0),
    "K1/K2=0.1": Material.lattice(0.1, 1.0),
    "K1/K2=0.01": Material.lattice(0.01, 1.0),
}
FLOORS = {
    "rigid": Floor.rigid(),
    "frictionless": Floor.frictionless(),
    "winkler soft": Floor.winkler_scaled(0.3, 0.3),
    "winkler stiff": Floor.winkler_scaled(30.0, 30.0),
    "substrate": Floor.substrate(Material.isotropic(0.3, 0.3), 0.5),
}
FORCE = PointForce(1.0, 80.0)
#: knob rows solved in less CPU time than this (s) are solved again, up to this many times, and
#: the best times kept: at a load average of 5 to 9 single 50 ms solves varied by 20-30 %, as
#: much as rtol 1e-2 and 1e-3 differ there
REPEAT_BELOW = (0.3, 3)
#: the order of the reference of walled slabs (on the hp mesh at --ref-resolution)
REF_ORDER = 6


def case_list():
    """(name, slab): every material on a rigid floor (L = 4h and the issue's L = 8h), every
    floor under two materials, and every wall kind over three floors."""
    out = []
    for m in MATERIALS:
        out.append((f"{m}, rigid, roller, L=8", Slab(8.0, 1.0, MATERIALS[m])))
    for f in FLOORS:
        for m in ("K1/K2=1", "K1/K2=0.1", "iso nu=0.49"):
            out.append((f"{m}, {f}, roller, L=4", Slab(4.0, 1.0, MATERIALS[m], floor=FLOORS[f])))
    for w in ("clamped", "free"):
        for f in ("rigid", "winkler stiff", "substrate"):
            for m in ("K1/K2=1", "iso nu=0.49"):
                out.append((f"{m}, {f}, {w}, L=4", Slab(4.0, 1.0, MATERIALS[m], floor=FLOORS[f], walls=w)))
    out.append(("K1/K2=0.1, rigid, free, L=4", Slab(4.0, 1.0, MATERIALS["K1/K2=0.1"], walls="free")))
    return out


QUICK = {"K1/K2=1, rigid, roller, L=8", "K1/K2=0.1, rigid, roller, L=8", "K1/K2=0.01, rigid, roller, L=8",
         "iso nu=0.49, winkler soft, roller, L=4", "K1/K2=1, substrate, roller, L=4",
         "iso nu=0.49, rigid, clamped, L=4", "K1/K2=1, substrate, free, L=4"}


class Reference:
    """The reference floor stress of one slab (series, or a fine P4 solve, cached)."""

    def __init__(self, slab, ref_resolution):
        self.slab = slab
        self.sol = None
        self.accuracy = 0.0
        self.seconds = 0.0
        if slab.walls != "roller":
            t0 = time.perf_counter()
            self.sol = solve_once(slab, FORCE, REF_ORDER, ref_resolution, family="hp")
            coarse = solve_once(slab, FORCE, REF_ORDER, ref_resolution / 1.5, family="hp")
            self.seconds = time.perf_counter() - t0
            x = dense_floor_x(slab, self.sol, coarse)
            s = self.sol.floor_stress(x)
            self.accuracy = float(np.max(np.abs(s - coarse.floor_stress(x))) / np.max(np.abs(s)))

    def __call__(self, x):
        if self.sol is None:
            return series.floor_stress(self.slab, FORCE, x)
        return self.sol.floor_stress(x)

    @property
    def name(self):
        return "series" if self.sol is None else f"P{REF_ORDER} hp fine (+-{self.accuracy:.0e})"


def true_error(sol, ref):
    x = dense_floor_x(sol.slab, sol, *([] if ref.sol is None else [ref.sol]), order=7, uniform=8001)
    r = ref(x)
    return float(np.max(np.abs(sol.floor_stress(x) - r)) / np.max(np.abs(r)))


def ngsolve_floor_stress(slab, force, order=6, maxh=0.25, levels=8, half=False):
    """NGSolve (optional, the ``bench`` extra) on the same slab: isotropic material, rigid floor,
    roller walls, the point force a nodal load at the load vertex (NGSolve's H1 basis is
    hierarchical: only the vertex function is non-zero there), the mesh refined geometrically
    towards the load (``RefineHP``).  Returns ``(callable x -> sigma_zz(x, 0), unknowns, seconds)``;
    the time covers meshing, assembly and the sparse Cholesky solve (no TaskManager: its
    spinning threads were measured to slow it down 20 times on this shared machine).
    ``half``: a vertical force solved on the left half with ``u_x = 0`` on ``x = 0`` and half the
    force there (the mirror symmetry the project's solve uses, :mod:`continuum.symmetry`)."""
    import ngsolve as ng
    from netgen.geom2d import SplineGeometry

    L, h = slab.width, slab.height
    C = slab.material.matrix
    lam, mu = C[0, 1], C[2, 2]
    t0 = time.perf_counter()
    geo = SplineGeometry()
    if half:
        if force.angle != 90.0:
            raise ValueError("half=True is for a vertical force")
        corners = [((-L / 2, 0), 0), ((0, 0), 0), ((0, h), 1), ((-L / 2, h), 0)]
        bcs = ["floor", "mid", "top", "left"]
    else:
        corners = [((-L / 2, 0), 0), ((0, 0), 0), ((L / 2, 0), 0), ((L / 2, h), 0), ((0, h), 1), ((-L / 2, h), 0)]
        bcs = ["floor", "floor", "right", "top", "top", "left"]
    pts = [geo.AppendPoint(*p, hpref=hp) for p, hp in corners]
    for i, bc in enumerate(bcs):
        geo.Append(["line", pts[i], pts[(i + 1) % len(bcs)]], bc=bc, leftdomain=1, rightdomain=0)
    mesh = ng.Mesh(geo.GenerateMesh(maxh=maxh))
    mesh.RefineHP(levels=levels, factor=0.2)
    fes = ng.VectorH1(mesh, order=order, dirichlet="floor", dirichletx="left|right|mid")
    u, v = fes.TnT()

    def sig(w):
        e = ng.Sym(ng.Grad(w))
        return 2 * mu * e + lam * ng.Trace(e) * ng.Id(2)

    a = ng.BilinearForm(ng.InnerProduct(sig(u), ng.Sym(ng.Grad(v))) * ng.dx).Assemble()
    f = ng.LinearForm(fes).Assemble()
    vid = [i for i, vv in enumerate(mesh.vertices) if abs(vv.point[0]) < 1e-12 and abs(vv.point[1] - h) < 1e-12][0]
    dofs = fes.GetDofNrs(ng.NodeId(ng.VERTEX, vid))
    th = np.radians(force.angle)
    share = 0.5 if half else 1.0
    f.vec[dofs[0]] += share * force.magnitude * np.cos(th)
    f.vec[dofs[1]] -= share * force.magnitude * np.sin(th)
    gfu = ng.GridFunction(fes)
    gfu.vec.data = a.mat.Inverse(fes.FreeDofs(), inverse="sparsecholesky") * f.vec
    seconds = time.perf_counter() - t0
    szz = sig(gfu)[1, 1]
    return (lambda x: np.array([szz(mesh(-abs(float(xx)) if half else float(xx), 0.0)) for xx in x])), \
        int(fes.ndof), seconds


#: rounds of the side-by-side with NGSolve (the first a warm-up; the best of the others counts:
#: at a load average of 5 to 9 single CPU times of the same solve varied by 30 %)
ROUNDS = 5


def ngsolve_side_by_side():
    """The project's rtol = 1e-5 against NGSolve's order-6 graded solve of the same slab, in
    the same run: each timed from an empty mesh cache (meshing included on both sides), the
    project with its default solver (PARDISO, MKL threads as installed), NGSolve on one thread.
    The project solves the mirror-symmetric slab on its half (:mod:`continuum.symmetry`);
    NGSolve is also timed on the half slab with the same symmetry condition, the like-for-like
    ratio beside the ratio to NGSolve's whole-slab solve."""
    try:
        import ngsolve  # noqa: F401
    except ImportError:
        print("\n(NGSolve not installed: pip install -e '.[bench]' for the side-by-side with it)")
        return
    print("\n== rtol = 1e-5 side by side with NGSolve order 6, graded towards the load (same slab) ==")
    print("(time s: wall clock; cpu s: CPU time of the process, the fairer measure on this shared machine)")
    print(f"{'case':34s} {'solver':34s} {'dofs':>8s} {'time s':>7s} {'cpu s':>6s} {'true err':>9s} {'estimate':>9s}")
    force = PointForce(1.0, 90.0)
    for name, slab in (("iso nu=0.3, rigid, roller, L=4", Slab(4.0, 1.0, MATERIALS["iso nu=0.3"])),
                       ("K1/K2=1, rigid, roller, L=8", Slab(8.0, 1.0, MATERIALS["K1/K2=1"]))):
        x = dense_floor_x(slab, uniform=4001)
        ref = series.floor_stress(slab, force, x)
        peak = np.max(np.abs(ref))
        times, cpus = {}, {}
        for rep in range(ROUNDS):  # interleaved (the machine's load drifts); the first is a warm-up
            meshes.clear_cache()
            t0, c0 = time.perf_counter(), time.process_time()
            sol = solve(slab, force, rtol=1e-5)
            dt, dc = time.perf_counter() - t0, time.process_time() - c0
            if rep:
                times.setdefault("slab", []).append(dt)
                cpus.setdefault("slab", []).append(dc)
            xs = dense_floor_x(slab, sol, order=7, uniform=4001)
            rs = series.floor_stress(slab, force, xs)
            err = np.max(np.abs(sol.floor_stress(xs) - rs)) / np.max(np.abs(rs))
            lv = "+".join(f"P{v['order']}/P{v['estimator']['order']}" for v in sol.info["levels"])
            print(f"{name:34s} {'slab rtol=1e-5 (' + lv + ')':34s} {sol.info['n_dofs']:8d} "
                  f"{dt:7.2f} {dc:6.3f} {err:9.2e} {sol.error_estimate:9.2e}", flush=True)
            for maxh, levels, half in ((0.3, 6, False), (0.25, 8, False), (0.25, 8, True)):
                c0 = time.process_time()
                fn, n, t = ngsolve_floor_stress(slab, force, 6, maxh, levels, half=half)
                dc = time.process_time() - c0  # meshing, assembly and the solve (and the probe set-up)
                if rep:
                    times.setdefault((maxh, half), []).append(t)
                    cpus.setdefault((maxh, half), []).append(dc)
                err = np.max(np.abs(fn(x) - ref)) / peak
                what = f"NGSolve P6 maxh={maxh} hp levels={levels}" + (" half" if half else "")
                print(f"{name:34s} {what:34s} {n:8d} {t:7.2f} {dc:6.3f} {err:9.2e} {'-':>9s}", flush=True)
        for key, what in (((0.25, False), "NGSolve maxh=0.25"), ((0.25, True), "NGSolve maxh=0.25 on the half slab")):
            print(f"{'':34s} slab / {what}, best of the last {ROUNDS - 1} each: wall time "
                  f"{min(times['slab']) / min(times[key]):.2f}, CPU time {min(cpus['slab']) / min(cpus[key]):.2f} "
                  f"(load average {os.getloadavg()[0]:.1f})", flush=True)


ORDER_CASES = (("iso nu=0.3, rigid, roller, L=4", Slab(4.0, 1.0, MATERIALS["iso nu=0.3"])),
               ("K1/K2=0.1, rigid, roller, L=8", Slab(8.0, 1.0, MATERIALS["K1/K2=0.1"])),
               ("iso nu=0.49, rigid, roller, L=4", Slab(4.0, 1.0, MATERIALS["iso nu=0.49"])))


def orders_table():
    """Error, unknowns and time per order on the hp mesh family (one solve each, no estimate)."""
    print("\n== per order on the hp mesh (continuum.solve.solve_once(..., family='hp')), against the series ==")
    print(f"{'case':34s} {'resol':>5s} {'order':>5s} {'dofs':>8s} {'time s':>7s} {'true err':>9s}")
    for name, slab in ORDER_CASES:
        for r in (0.7, 1.0, 1.5, 2.0):
            for k in (3, 4, 5, 6, 7):
                meshes.clear_cache()
                t0 = time.perf_counter()
                sol = solve_once(slab, FORCE, k, r, family="hp")
                dt = time.perf_counter() - t0
                x = dense_floor_x(slab, sol, order=k, uniform=4001)
                ref = series.floor_stress(slab, FORCE, x)
                err = np.max(np.abs(sol.floor_stress(x) - ref)) / np.max(np.abs(ref))
                print(f"{name:34s} {r:5.2f} {k:5d} {sol.info['n_dofs']:8d} {dt:7.2f} {err:9.2e}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a subset of the cases, rtol 1e-2 and 1e-3")
    ap.add_argument("--rtols", default=None, help="comma-separated tolerances (default 1e-2,1e-3,1e-4,1e-5)")
    ap.add_argument("--cases", default=None, help="substrings of case names to keep, separated by ';'")
    ap.add_argument("--ref-resolution", type=float, default=3.0, help="P6 hp reference resolution (walled slabs)")
    ap.add_argument("--no-default", action="store_true", help="skip the default-solve table")
    ap.add_argument("--no-ngsolve", action="store_true", help="skip the side-by-side with NGSolve")
    ap.add_argument("--no-orders", action="store_true", help="skip the per-order table")
    args = ap.parse_args(argv)
    rtols = [float(t) for t in (args.rtols or ("1e-2,1e-3" if args.quick else "1e-2,1e-3,1e-4,1e-5")).split(",")
             if t != "none"]
    cases = case_list()
    if args.quick:
        cases = [c for c in cases if c[0] in QUICK]
    if args.cases:
        keys = args.cases.split(";")  # case names hold commas
        cases = [c for c in cases if any(k in c[0] for k in keys)]
    warnings.simplefilter("ignore")
    with results.record("fe_knob", argv):
        print(f"force {FORCE.magnitude:g} at {FORCE.angle:g} deg; true error = max over the dense floor "
              f"(see the docstring) / peak; times: wall clock, mesh cache emptied per case")
        if not args.no_ngsolve:
            ngsolve_side_by_side()
        if not args.no_orders:
            orders_table()
        refs, refs_err = {}, {}
        if not args.no_default:
            print("\n== the default solve: solve(slab, force) ==")
            print(f"{'case':44s} {'order':>5s} {'dofs':>8s} {'time s':>7s} {'true err':>9s}  reference")
            for name, slab in cases:
                refs[name] = ref = Reference(slab, args.ref_resolution)
                meshes.clear_cache()
                t0 = time.perf_counter()
                sol = solve(slab, FORCE)
                dt = time.perf_counter() - t0
                refs_err[name] = true_error(sol, ref)
                print(f"{name:44s} {sol.info['order']:5d} {sol.info['n_dofs']:8d} {dt:7.2f} "
                      f"{refs_err[name]:9.2e}  {ref.name}", flush=True)
        print("\n== the knob: solve(slab, force, rtol=rtol) ==")
        print(f"(work: unknowns solved, every level and its check; cpu s: CPU time of the process; times: "
              f"the best of up to {REPEAT_BELOW[1]} solves where one takes less than {REPEAT_BELOW[0]:g} s CPU)")
        print(f"{'case':44s} {'rtol':>7s} {'estimate':>9s} {'true err':>9s} {'est/true':>8s} {'met':>4s} "
              f"{'levels':>6s} {'order':>5s} {'dofs':>8s} {'work':>8s} {'time s':>7s} {'cpu s':>6s}")
        ratios, worst, tol_rows, unmet = [], [], {}, []
        for name, slab in cases:
            ref = refs.get(name) or Reference(slab, args.ref_resolution)
            for rtol in rtols:
                dt = dc = np.inf
                for _ in range(REPEAT_BELOW[1]):  # short solves again: the best of a few
                    meshes.clear_cache()
                    t0, c0 = time.perf_counter(), time.process_time()
                    sol = solve(slab, FORCE, rtol=rtol)
                    dt, dc = min(dt, time.perf_counter() - t0), min(dc, time.process_time() - c0)
                    if dc > REPEAT_BELOW[0]:
                        break
                true = true_error(sol, ref)
                ratio = sol.error_estimate / true
                work = sum(lv["n_dofs"] + lv["estimator"]["n_dofs"] for lv in sol.info["levels"])
                if true > 5 * ref.accuracy:  # the reference resolves this error: the ratio means something
                    ratios.append(ratio)
                    worst.append(true / rtol if sol.info["rtol_met"] else np.nan)
                if not sol.info["rtol_met"]:
                    unmet.append(f"{name} at {rtol:g}")
                print(f"{name:44s} {rtol:7.0e} {sol.error_estimate:9.2e} {true:9.2e} {ratio:8.2f} "
                      f"{'yes' if sol.info['rtol_met'] else 'NO':>4s} {len(sol.info['levels']):6d} "
                      f"{sol.info['order']:5d} {sol.info['n_dofs']:8d} {work:8d} {dt:7.2f} {dc:6.2f}", flush=True)
                tol_rows.setdefault(name, {})[rtol] = (dt, dc, work)
        r = np.array(ratios)
        if len(r) == 0:
            return
        print("\n== the promises ==")
        print(f"estimate within a factor 2 of the true dense-floor error: {np.sum((r >= 0.5) & (r <= 2.0))} of "
              f"{len(r)} solves (reference at least 5x finer than the error); est/true min {r.min():.2f}, "
              f"median {np.median(r):.2f}, max {r.max():.2f}")
        print(f"rtol met (estimate <= rtol): {sum(len(v) for v in tol_rows.values()) - len(unmet)} of "
              f"{sum(len(v) for v in tol_rows.values())} solves" + (f"; not met: {', '.join(unmet)}" if unmet else ""))
        w = np.array(worst)
        w = w[np.isfinite(w)]
        if len(w):
            print(f"true error / rtol where rtol was met: max {w.max():.2f} ({np.sum(w > 1)} solves above 1)")
        pairs = [(n, v[1e-2], v[1e-3]) for n, v in tol_rows.items() if 1e-2 in v and 1e-3 in v]
        if pairs:
            for i, what in ((0, "wall time"), (1, "CPU time"), (2, "unknowns solved")):
                slower = [n for n, a, b in pairs if not a[i] < b[i]]
                print(f"rtol 1e-2 cheaper than 1e-3 in {what}: {len(pairs) - len(slower)} of {len(pairs)} cases"
                      + (f" (not: {'; '.join(slower)})" if slower else ""))
        loose = [sorted(v.items(), reverse=True) for v in tol_rows.values() if len(v) > 1]
        cheaper = sum(all(a[1][1] < b[1][1] for a, b in zip(rows[:-1], rows[1:])) for rows in loose)
        print(f"cases whose CPU time grows strictly with each tighter rtol: {cheaper} of {len(loose)}")
        if refs:
            print(f"the default solve: max true error {max(refs_err.values()):.2e} of the peak over {len(refs_err)} "
                  f"cases (the promise: <= 1e-3)")
        print(f"load average at the end: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
