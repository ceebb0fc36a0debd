"""The continuum of one-sided springs against one-sided networks, its cost, accuracy and robustness.

Run ``python benchmarks/one_sided_continuum.py [--out DIR] [--bench] [--sweep] [--quick] [--resolution R]``
(``R``: the continuum's mesh resolution in sections 1-2, default 0.5), or
``python benchmarks/one_sided_continuum.py --aligned [--quick]`` for section 5 alone (written to
``benchmarks/results/one_sided_aligned.txt``).

1. The paper's case (30 rows x 81 columns, K1 = K2 = 1, rigid floor, roller walls, gravity 1 per
   particle) on a sweep of the force F / weight: floor response to the point force (floor force
   with the load less the floor force of the weight alone, per unit length), peak position,
   centre/peak, the half-width at the floor of the region where horizontal bonds (network) and
   the horizontal family (continuum) are open, and the share of the network's horizontal bonds
   whose state (open/closed) the continuum predicts at their midpoint.
2. Growing networks at the paper's F / (weight h^2) and L/h: the relative L2 distance of the
   network floor response to the continuum of the same size (its load spread over one lattice
   spacing d, the default: a width d/h that shrinks with the size, so each size has its own
   continuum) and to the 30-row continuum scaled to the size, and their fitted powers of h; then the crossover study of
   :func:`compare.crossover.run` (``one_sided=True``, the one measure ``err_floor`` of
   :mod:`compare.measures`, of the total floor stress, weight included).
3. ``--bench``: cost and accuracy of the continuum in the paper's case: P2 and P3 at several
   mesh resolutions against a much finer P2 solve, in the same run (max error of the floor
   response over the whole floor relative to its peak and where it is, the same away from the
   steep inner flank of the peaks, relative L2 error, the difference from the same order at
   twice the resolution, the floor stress recovered from the strain instead of the consistent
   reaction, a degree-6 quadrature rule), with Newton iterations and seconds; then nested
   uniform refinements of one mesh (every triangle split in four) with the differences
   between levels and the area of the sliver where a second family opens below the load
   (why the maximum does not fall: :mod:`continuum.one_sided`).
4. ``--sweep``: robustness over F / weight 0.1 .. 1000 and K1/K2 0.01 .. 100 (the paper's
   geometry, P2 at resolution 0.25): solved (iterations, seconds) or refused (the reason);
   and the slab whose Newton iteration once failed, at the default mesh.

6. ``--width`` (alone, written to ``benchmarks/results/one_sided_width.txt``): the load spread
   uniformly over the loaded particle's cell (``continuum.solve``'s default ``load_width`` = 1
   lattice spacing) against the point force on the same graded meshes: the largest difference
   of the floor response between successive levels, its observed order, each level's error
   against the finest and the issue's target stated met or not; then the width at a fixed
   mesh (4 d to d/16: how the answer moves as the load narrows).

7. ``--wedge`` (alone, written to ``benchmarks/results/one_sided_wedge.txt``, figure
   ``one_sided_wedge`` in ``--out``): where the pointwise error of the floor response comes from
   and what refining there buys, paper's case, P2, load over d: every variant against a much
   finer reference solved in the same run (``mesh="wedge"`` at resolution 4; the graded mesh at
   resolution 4 against it gives the reference's own uncertainty), in three norms side by side
   (max of the response / its peak, relative L2 of the response, max / peak of the total floor
   stress, the norm of ``rtol``), with wall and CPU seconds; the corner of the response at the
   wedge's foot (its position on each mesh, the slopes on both sides and the local exponents of
   the reference); the load's region (the element size at the load, a band along the
   characteristics from the load's ends); and the issue's target stated met or not.
8. ``--load-size`` (alone, written to ``benchmarks/results/one_sided_load_size.txt``): the
   element size at the load below which the Newton iteration does not converge
   (:data:`continuum.resolution.ONE_SIDED_MIN_LOAD`), on two slabs, spread and point loads,
   solved on meshes made directly (below the floor that ``continuum.solve`` applies).
9. ``--speed [--versus DIR] [--speed-res R,R,...]`` (alone, written to
   ``benchmarks/results/one_sided_speed.txt``): the cost of the one-sided Newton solve, paper's
   case, P2, graded meshes, load over d.  (a) Side by side in one run, each solve in a fresh
   process after a warm-up solve (the MKL start-up excluded), alternating: this checkout and the
   checkout ``DIR`` (default: none), wall and CPU seconds, Newton iterations, factorisations, and
   the largest difference of their floor stresses (relative to its peak; the solution is unique,
   so the paths must agree to round-off and the Newton tolerance).  (b) Where the time goes, per
   resolution (this checkout, CPU seconds by timers around each part): meshing, set-up (bases,
   strain operators, loads), Newton matrices, PARDISO factorisations and solves, strains and
   forces, line searches, the rest of the iteration, post-processing (reactions and the floor
   stress at 16001 points).  (c) ``solve(..., rtol=1e-3)``: its levels, estimates and seconds.

10. ``--fitted`` (alone, written to ``benchmarks/results/one_sided_fitted.txt``, figure
   ``one_sided_fitted`` in ``--out``): meshes fitted to the open/closed edge of the horizontal
   family (:func:`continuum.one_sided.open_edge`, an embedded line of the gmsh geometry,
   :attr:`meshes.MeshSpec.embed`), iterated from a first graded solve (each next mesh fitted to
   the blend of the edge it was fitted to and the edge it gave), paper's case, P2, load over d:
   two references of different families in the same run (fitted and wedge meshes at resolution
   4) and how far apart they are; per pass at resolutions 1 and 2 the foot of the edge (in/out),
   the response's peak (its corner), centre/peak and the three norms of section 7 against both
   references, with cumulative wall and CPU seconds; the fitted line moved by hand (its foot
   0.395-0.42 h: does the corner follow the mesh line?); the element size at the load on the
   fitted and graded meshes (does the corner or the level inside the wedge depend on it?); and
   the issue's target stated met or not.

11. ``--agreement [--fine | --finest]`` (alone, written to ``benchmarks/results/one_sided_agreement.txt``, figure
   ``one_sided_agreement`` in ``--out``): do discretisations of the one energy agree?  Paper's case,
   load over d, every solve on the graded P2 meshes of its resolution: P2 with the energy integrated
   exactly (``intorder="exact"``, :mod:`continuum.clipped`), with the default degree-2 rule and a
   degree-6 rule; P3 with the linear solve's degree-4 rule and its default degree-12 rule
   (:func:`continuum.one_sided.default_intorder`); each family's levels
   (differences to the previous level, observed orders), the finest solves against each other
   (response and the norm of ``rtol``), and every solve against the two finest P2 solves as
   references (``--fine``: both at resolution 8, 1.3M unknowns each, and two more of P2 "exact":
   resolution 8 with its characteristic band halved, the wedge mesh at resolution 6 with both
   bands halved; ``--finest``: also the graded mesh at resolution 12, 2.8M unknowns), whose
   distance says what the floor stress is known to; the issue's target stated met or not and whether the references can
   tell.

   ``--smooth`` (alone, the same results file): the centre of the double peak against the load's
   ends: the band along the characteristics from the load refined alone, for the uniform load
   over d and a cos^2 load of the same second moment (whose value and slope vanish at its ends);
   then the smooth load under mesh refinement against a finer solve, and on the wedge mesh with
   its bands refined (the foot of the flank) against four finer solves of both mesh families.

12. ``--target [--quick] [--references FILE]`` (alone, written to ``benchmarks/results/one_sided_target.txt``,
   figure ``one_sided_target`` in ``--out``): the issue's target (1e-3 of the peak in <= 5 s) with
   the smooth load (``load_profile="cos2"`` over 1.597 d): four references (the graded mesh at
   resolution 6, the wedge mesh of a ``mesh="wedge"`` solve's edge at 6, 8 and 10; 1.5-3.5M
   unknowns, 20 min, 11 GB), how far apart they are and from their mean; ``mesh="wedge"`` at
   resolutions 0.5-1.5, each in a fresh process (one thread and the thread policy), against them;
   the target stated met or not (the error against the mean plus the references' spread about
   it).  ``--references FILE``: the references' responses read from ``FILE`` (.npz) if it exists,
   else written there.

13. ``--oblique`` (alone, written to ``benchmarks/results/one_sided_oblique.txt``): the one-sided
   continuum under oblique forces (90, 75, 65 degrees; 10 rows of the paper's geometry, graded
   meshes at resolutions 0.25-2): the floor response's change per level, the energy, the
   displacement at the top centre and d/2 below it (what ``continuum.one_sided.ObliqueLoadWarning``
   says).

5. ``--aligned``: meshes aligned with the lattice directions (:mod:`meshes.aligned`,
   ``continuum.solve(..., mesh="aligned")``) against the graded gmsh meshes, paper's case, P2:
   the largest difference of the floor response between successive levels (every element
   halved) and where, centre/peak, Newton iterations, wall and CPU seconds; uniform aligned
   meshes too; the same for narrower slabs (L/h = 1.2, 2) at the paper's F / (g h^2); P1 on
   the aligned mesh of spacing d against the network itself (the mesh's edges are the
   network's bonds: P1 there is a network of one-sided springs, up to the walls, the floor
   contacts and the weight per particle); the mesh refined at the load alone (the floor
   response moves with the element size at the load, with no sign of a limit, and the Newton
   iterations grow); and the issue's target (1e-3 of the peak in <= 5 s) stated met or not.

The figure (PNG + PDF): floor responses of the networks and of the continuum, the open
regions of the horizontal family, and the distances against the size.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import itertools
import math
import os
import sys
import time

# benchmarks/micro.py would shadow the micro package when this folder is on the path
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from skfem import MeshTri  # noqa: E402

import micro  # noqa: E402
from compare import crossover  # noqa: E402
from continuum import Floor, Material, PointForce, Slab, one_sided, solve  # noqa: E402
from continuum.one_sided import OneSidedConvergenceError  # noqa: E402
from continuum.resolution import mesh_spec  # noqa: E402
from continuum.single import solve_once  # noqa: E402
from meshes import AlignedSpec, aligned_mesh, slab_mesh  # noqa: E402
from meshes.slab_mesh import SlabMesh  # noqa: E402
from core.figures import save_figure  # noqa: E402
from micro.equivalent import floor_share  # noqa: E402

ROW = math.sqrt(3.0) / 2
RESOLUTION = 0.5


def network_case(rows, columns, force, load_width=0.0):
    net = micro.triangular_lattice(columns, rows)
    t = time.perf_counter()
    s = micro.solve(net, force=force, gravity=1.0, one_sided=True, load_width=load_width)
    g = micro.solve(net, force=0.0, gravity=1.0, one_sided=True)
    seconds = time.perf_counter() - t
    x, fz = s.floor_forces()
    _, fg = g.floor_forces()
    share = floor_share(net, x)
    ok = share > 0
    resp = np.where(ok, -(fz - fg) / np.where(ok, share, 1.0), 0.0)
    return net, s, x[ok], resp[ok], seconds


def continuum_case(net, force, resolution=RESOLUTION):
    sl = micro.equivalent_slab(net, one_sided=True, gravity=1.0)
    t = time.perf_counter()
    c = solve(sl, PointForce(force), order=2, resolution=resolution)
    return sl, c, time.perf_counter() - t


def continuum_response(sl, c, x):
    return -c.floor_stress(x) - sl.gravity * sl.height


def peak_stats(x, r, h):
    right = x >= 0
    xr, rr = x[right], r[right]
    i = int(np.argmax(rr))
    centre = rr[np.argmin(np.abs(xr))]
    return xr[i] / h, centre / rr[i]


#: the band above the floor where the open regions' half-widths are compared: from the second
#: row (the floor row's bonds join two held particles and carry nothing) to 0.1 h, and within
#: 0.75 h of the load (away from the lower corners, where small loads open a few bonds too)
BAND = (0.4, 0.1, 0.75)


def open_halfwidth_network(net, sol, h):
    """Largest |x| / h of an open horizontal bond in the band above the floor (:data:`BAND`)."""
    mid = net.positions[net.bonds].mean(axis=1)
    x0 = net.positions[net.load_particle, 0]
    z = mid[:, 1] - 0.5
    sel = (net.family == 0) & sol.open_bonds & (z > BAND[0]) & (z < BAND[1] * h) & (np.abs(mid[:, 0] - x0) < BAND[2] * h)
    return float(np.abs(mid[sel, 0] - x0).max()) / h if sel.any() else 0.0


def open_halfwidth_continuum(c, h):
    p, _ = c.open_region("horizontal")
    sel = (p[:, 1] > BAND[0]) & (p[:, 1] < BAND[1] * h) & (np.abs(p[:, 0]) < BAND[2] * h)
    return float(np.abs(p[sel, 0]).max()) / h if sel.any() else 0.0


def agreement(net, sol, c):
    """Share of horizontal bonds (away from the top row and the walls) whose open state the
    continuum's horizontal family reproduces at the bond midpoint (continuum z = z - 1/2)."""
    mid = net.positions[net.bonds].mean(axis=1)
    x0 = net.positions[net.load_particle, 0]
    pts = np.column_stack([mid[:, 0] - x0, mid[:, 1] - 0.5])
    L2, h = c.slab.width / 2, c.slab.height
    sel = (net.family == 0) & (np.abs(pts[:, 0]) < L2 - 1) & (pts[:, 1] > 0.4) & (pts[:, 1] < h - 0.4)
    mine = c.is_open(pts[sel], "horizontal")
    return float(np.mean(mine == sol.open_bonds[sel])), int(sel.sum())


def response_l2(net_x, net_r, sl, c, scale_x=1.0, scale_r=1.0):
    rc = continuum_response(sl, c, np.clip(net_x * scale_x, -sl.width / 2, sl.width / 2)) * scale_r
    return float(np.linalg.norm(net_r - rc) / np.linalg.norm(rc))


def flank_mask(x, h):
    """Away from the steep inner flank of each peak (0.25 h < |x| < 0.45 h), where the
    continuum's floor response rises by half its peak within a few elements."""
    return ~((np.abs(x) > 0.25 * h) & (np.abs(x) < 0.45 * h))


def _refined(mesh):
    """The mesh with every triangle split in four (nested uniform refinement: every element
    size halves, the open/closed boundaries are sampled twice as finely)."""
    m = MeshTri(np.ascontiguousarray(mesh.points.T), np.ascontiguousarray(mesh.triangles.T)).refined()
    P, T = m.p.T.copy(), m.t.T.copy()
    e = m.facets[:, m.boundary_facets()].T
    a, b = P[e[:, 0]], P[e[:, 1]]
    L2, H = mesh.spec.width / 2, mesh.spec.height
    tol = 1e-9 * H
    on = {"floor": (1, 0.0), "top": (1, H), "left": (0, -L2), "right": (0, L2)}
    bnd = {k: np.zeros((0, 2), dtype=np.int64) for k in mesh.boundaries}
    for k, (ax_, v) in on.items():
        bnd[k] = e[(np.abs(a[:, ax_] - v) < tol) & (np.abs(b[:, ax_] - v) < tol)]
    return SlabMesh(points=P, triangles=T, region=np.zeros(len(T), dtype=np.int64), boundaries=bnd,
                    load_node=int(np.argmin(np.hypot(P[:, 0], P[:, 1] - H))), spec=mesh.spec, seconds=0.0)


def _on_mesh(sl, force, mesh, **kw):
    fe, info, state = one_sided.assemble_and_solve(sl, force, mesh, order=2, **kw)
    info.update({"order": 2, "n_elements": mesh.n_elements, "n_dofs": fe.n_u})
    return one_sided.OneSidedSolution(sl, force, mesh, fe, info, state)


def bench(paper_net, h, width, quick=False):
    print("\n3. cost and accuracy of the continuum, paper's case (F = 150 w), against P2 at resolution 2")
    print(f"   load average {os.getloadavg()[0]:.1f} (1 min); OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '-')}")
    xs = np.linspace(-width / 2, width / 2, 1601)
    on_floor = np.column_stack([xs, np.full_like(xs, 1e-9 * h)])
    sl = micro.equivalent_slab(paper_net, one_sided=True, gravity=1.0)
    force = PointForce(150.0)
    runs = []
    cases = ((2, 2.0, None), (2, 0.25, None), (2, 0.5, None), (2, 1.0, None), (3, 0.5, None), (3, 1.0, None),
             (2, 0.5, 6))
    if quick:
        cases = ((2, 0.5, None), (2, 0.125, None), (2, 0.25, None), (2, 0.25, 6))
    for order, res, intorder in cases:
        t = time.perf_counter()
        cc = solve_once(sl, force, order, res, one_sided_options=None if intorder is None else {"intorder": intorder})
        tc = time.perf_counter() - t
        grad = -cc.stress(on_floor)[:, 1] - sl.gravity * sl.height
        runs.append((order, res, intorder, cc, tc, continuum_response(sl, cc, xs), grad))
    ref, ref_grad = runs[0][5], runs[0][6]
    pk = ref.max()
    away = flank_mask(xs, h)
    p2 = {res: rr for order, res, io, _, _, rr, _ in runs if order == 2 and io is None}
    print(f"{'order':>5} {'res':>5} {'quad':>4} {'dofs':>7} {'Newton it':>9} {'factor.':>7} {'seconds':>8} "
          f"{'peak x/h':>9} {'centre/peak':>12} {'max err/peak':>13} {'at x/h':>7} {'away from flank':>16} "
          f"{'L2 err':>8} {'to 2x res':>9} {'gradient-recovered':>19}")
    for order, res, io, cc, tc, rr, gg in runs:
        pkx, cp = peak_stats(xs, rr, h)
        err = np.abs(rr - ref)
        nxt = p2.get(2 * res) if order == 2 and io is None else None
        step = f"{np.abs(rr - nxt).max() / pk:9.2e}" if nxt is not None else f"{'':>9}"
        print(f"{order:5d} {res:5.2f} {io or cc.info.get('intorder', 0):4d} {cc.info['n_dofs']:7d} "
              f"{cc.info['newton']['iterations']:9d} {cc.info['factorisations']:7d} {tc:8.2f} {pkx:9.3f} {cp:12.3f} "
              f"{err.max() / pk:13.2e} {abs(xs[np.argmax(err)]) / h:7.3f} {err[away].max() / pk:16.2e} "
              f"{np.linalg.norm(rr - ref) / np.linalg.norm(ref):8.2e} {step} "
              f"{np.abs(gg - ref_grad).max() / pk:19.2e}")
    print("   (the first row is the reference itself; 'quad': degree of the quadrature rule; 'to 2x res': max "
          "difference from the same order at twice the resolution, relative to the peak; 'gradient-recovered': "
          "the floor stress from the strain at z = 0 against the reference's, instead of the consistent reaction)")

    print("\n   nested uniform refinement of the resolution-0.25 mesh (every triangle split in four), P2:")
    print(f"{'level':>5} {'elements':>9} {'dofs':>7} {'Newton it':>9} {'seconds':>8} {'max diff to next/peak':>22} "
          f"{'at x/h':>7} {'L2 diff to next':>16} {'-60 sliver area/h^2':>19}")
    mesh = slab_mesh(mesh_spec(sl, 0.125 if quick else 0.25, order=2))
    levels = []
    for lev in range(2 if quick else 3):
        if lev:
            mesh = _refined(mesh)
        t = time.perf_counter()
        cc = _on_mesh(sl, force, mesh)
        levels.append((lev, mesh.n_elements, cc, time.perf_counter() - t, continuum_response(sl, cc, xs)))
    for i, (lev, ne, cc, tc, rr) in enumerate(levels):
        st = cc._state
        q = st["points"]
        tongue = (q[..., 0] < 0) & (q[..., 0] > -0.4 * h) & (q[..., 1] > 0.5 * h) & (q[..., 1] < 0.8 * h)
        only = (st["eps"][2] > 0) & (st["eps"][0] <= 0) & tongue
        area = float(np.sum(st["weights"][2][only]))
        if i + 1 < len(levels):
            d = rr - levels[i + 1][4]
            tail = (f"{np.abs(d).max() / pk:22.2e} {abs(xs[np.argmax(np.abs(d))]) / h:7.3f} "
                    f"{np.linalg.norm(d) / np.linalg.norm(ref):16.2e}")
        else:
            tail = f"{'':>22} {'':>7} {'':>16}"
        print(f"{lev:5d} {ne:9d} {cc.info['n_dofs']:7d} {cc.info['newton']['iterations']:9d} {tc:8.2f} {tail} "
              f"{area / h**2:19.2e}")
    print("   ('-60 sliver area': where the -60 family is open and the horizontal one closed in -0.4 h < x < 0, "
          "0.5 h < z < 0.8 h: the sliver along the open wedge's flank below the load)")


def _timed(fn, *args, **kw):
    t, c = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t, time.process_time() - c


def _level_table(name, sl, force, xs, h, runs):
    """Print one family's levels: ``runs`` a list of (label, solution, wall, cpu)."""
    resp = [continuum_response(sl, c, xs) for _, c, _, _ in runs]
    pk = resp[-1].max()
    for i, ((label, c, wall, cpu), r) in enumerate(zip(runs, resp)):
        pkx, cp = peak_stats(xs, r, h)
        if i + 1 < len(runs):
            d = np.abs(r - resp[i + 1])
            nxt = f"{d.max() / pk:14.2e} {abs(xs[np.argmax(d)]) / h:7.3f}"
        else:
            nxt = f"{'':>14} {'':>7}"
        print(f"{name:>16} {label:>14} {c.info['n_dofs']:7d} {c.info['newton']['iterations']:9d} {wall:7.2f} {cpu:7.2f} "
              f"{pkx:9.3f} {r.max():8.4f} {cp:12.3f} {nxt}")
    return resp


def _machine_line():
    """The load and thread setting a section's times were measured at."""
    print(f"   load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}; "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '-')}")


def _paper_case():
    """The paper's one-sided case: 29 rows of 80 under their weight, F = 150 weights; (h, slab, force)."""
    h = 29 * ROW
    return h, Slab(width=80.0, height=h, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0 / ROW), \
        PointForce(150.0)


def aligned_study(quick=False):
    """Section 5 (see the module docstring)."""
    print("5. lattice-aligned meshes against graded meshes, one-sided continuum, P2")
    _machine_line()
    head = (f"{'family':>16} {'level':>14} {'dofs':>7} {'Newton it':>9} {'wall s':>7} {'cpu s':>7} {'peak x/h':>9} "
            f"{'peak':>8} {'centre/peak':>12} {'max diff/peak':>14} {'at x/h':>7}")
    h, paper, force = _paper_case()
    xs = np.linspace(-40.0, 40.0, 3201)
    res = (0.25, 0.5) if quick else (0.25, 0.5, 1.0)
    print("\n   the paper's case (30 x 81 slab, F = 150 w); 'max diff/peak': to the next level, over the whole floor, "
          "relative to the peak of the floor response (floor stress less the weight)")
    print(head)
    fams = {}
    for fam, mk in (("graded (gmsh)", lambda r: solve_once(paper, force, 2, r)),
                    ("aligned", lambda r: solve(paper, force, order=2, resolution=r, mesh="aligned")),
                    ("aligned uniform", lambda r: _on_mesh(paper, force, aligned_mesh(
                        AlignedSpec(paper.width, paper.height, int(32 * r)))))):
        runs = []
        # the uniform aligned meshes are the cheapest per level: one more, to see the plateau
        for r in res + ((2.0,) if fam == "aligned uniform" and not quick else ()):
            c, wall, cpu = _timed(mk, r)
            runs.append((f"res {r:g}" if fam != "aligned uniform" else f"{int(32 * r)} rows", c, wall, cpu))
        fams[fam] = _level_table(fam, paper, force, xs, h, runs)
    a, g = fams["aligned"][-1], fams["graded (gmsh)"][-1]
    print(f"   finest aligned against finest graded: max {np.abs(a - g).max() / g.max():.2e} of the peak "
          f"(at x/h {abs(xs[np.argmax(np.abs(a - g))]) / h:.3f})")

    print("\n   refinement at the load alone, the rest of the mesh fixed (the paper's case): aligned, 16 rows and "
          "0..5 rounds within h/4 of the load (halved each round); graded (gmsh), resolution 0.5 with h_min "
          "0.8 .. 0.0125 d; 'max diff/peak' to the next row")
    print(head)
    runs = []
    for lev in ((0, 2, 4) if quick else (0, 1, 2, 3, 4, 5)):
        spec = AlignedSpec(paper.width, paper.height, 16, levels=lev, radius=0.25 * h)
        c, wall, cpu = _timed(_on_mesh, paper, force, aligned_mesh(spec), max_iterations=3000)
        runs.append((f"h_min {spec.h_min:.3g}", c, wall, cpu))
    _level_table("aligned 16 rows", paper, force, xs, h, runs)
    runs = []
    for hmin in ((0.8, 0.2) if quick else (0.8, 0.2, 0.05, 0.0125)):
        c, wall, cpu = _timed(solve_once, paper, force, 2, 0.5, h_min=hmin, one_sided_options={"max_iterations": 3000})
        runs.append((f"h_min {hmin:g}", c, wall, cpu))
    _level_table("graded res 0.5", paper, force, xs, h, runs)

    print("\n   narrower slabs, the paper's F / (g h^2) = 0.2 (h = 1, g = 1, F = 0.2), aligned meshes (3 rounds "
          "within h/4 of the load)")
    print(head)
    for L in ((1.2, 3.19) if quick else (1.2, 2.0, 3.19)):
        sl = Slab(L, 1.0, Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0)
        x = np.linspace(-L / 2, L / 2, int(1000 * L) + 1)
        runs = []
        for n in ((8, 16) if quick else (8, 16, 32)):
            spec = AlignedSpec(L, 1.0, n, levels=3, radius=0.25)
            c, wall, cpu = _timed(_on_mesh, sl, PointForce(0.2), aligned_mesh(spec), max_iterations=2000)
            runs.append((f"{n} rows", c, wall, cpu))
        _level_table(f"L/h = {L:g}", sl, PointForce(0.2), x, 1.0, runs)

    print("\n   P1 on the aligned mesh of spacing d (29 and 59 rows) against the one-sided network of the same size")
    print(f"{'rows':>5} {'dofs':>7} {'Newton it':>9} {'wall s':>7} {'max |net - P1|/peak':>20} {'at x/h':>7} "
          f"{'same, |x| < L/2 - 2':>20} {'L2':>8} {'centre/peak net':>16} {'P1':>7}")
    for rows, cols in ((30, 81),) if quick else ((30, 81), (60, 161)):
        F = 150.0 * ((rows - 1) / 29) ** 2
        net, _, x, r, _ = network_case(rows, cols, F)
        sl = micro.equivalent_slab(net, one_sided=True, gravity=1.0)
        m = aligned_mesh(AlignedSpec(sl.width, sl.height, rows - 1))
        t = time.perf_counter()
        fe, info, state = one_sided.assemble_and_solve(sl, PointForce(F), m, order=1, max_iterations=3000)
        c = one_sided.OneSidedSolution(sl, PointForce(F), m, fe, {"order": 1, "n_elements": m.n_elements,
                                                                  "n_dofs": fe.n_u, **info}, state)
        wall = time.perf_counter() - t
        rc = continuum_response(sl, c, x)
        pk = r.max()
        d = np.abs(rc - r)
        inner = np.abs(x) < sl.width / 2 - 2.0
        print(f"{rows:5d} {fe.n_u:7d} {info['newton']['iterations']:9d} {wall:7.2f} {d.max() / pk:20.2e} "
              f"{abs(x[np.argmax(d)]) / sl.height:7.3f} {d[inner].max() / pk:20.2e} "
              f"{np.linalg.norm(rc - r) / np.linalg.norm(r):8.2e} {r[np.argmin(np.abs(x))] / pk:16.3f} "
              f"{rc[np.argmin(np.abs(x))] / rc.max():7.3f}")
    steps = [np.abs(u - v).max() / fams[f][-1].max() for f in fams for u, v in zip(fams[f][:-1], fams[f][1:])]
    print(f"\n   target of the issue (1e-3 of the peak in <= 5 s): NOT met. The smallest difference between "
          f"successive levels measured above (paper's case, any family) is {min(steps):.2e} of the response's peak; "
          "no family converges pointwise there, so no mesh reaches 1e-3 at any cost measured")


def width_study(quick=False):
    """Section 6 (see the module docstring)."""
    print("6. the load spread over a width (continuum.solve's load_width, lattice spacings d), paper's case, P2")
    _machine_line()
    head = (f"{'load':>16} {'level':>14} {'dofs':>7} {'Newton it':>9} {'wall s':>7} {'cpu s':>7} {'peak x/h':>9} "
            f"{'peak':>8} {'centre/peak':>12} {'max diff/peak':>14} {'at x/h':>7}")
    h, paper, force = _paper_case()
    xs = np.linspace(-40.0, 40.0, 3201)
    res = (0.25, 0.5, 1.0) if quick else (0.25, 0.5, 1.0, 2.0, 4.0)
    print("\n   mesh refinement at a fixed load (graded gmsh meshes, every size halved per level; the element size at "
          "the load 0.1 d / resolution for both loads); 'max diff/peak': to the next level, whole floor, relative to "
          "the peak of the floor response (floor stress less the weight)")
    print(head)
    fams = {}
    for name, w in (("uniform, d", 1.0), ("point", 0.0)):
        runs = []
        for r in res if w > 0 else res[:-1]:
            c, wall, cpu = _timed(solve, paper, force, order=2, resolution=r, load_width=w)
            runs.append((f"res {r:g}", c, wall, cpu))
        fams[name] = (runs, _level_table(name, paper, force, xs, h, runs))
    for name, (runs, resp) in fams.items():
        steps = [np.abs(u - v).max() / resp[-1].max() for u, v in itertools.pairwise(resp)]
        orders = [math.log2(a / b) for a, b in itertools.pairwise(steps)]
        print(f"   {name}: differences between levels " + ", ".join(f"{v:.2e}" for v in steps)
              + "; observed order per halving " + ", ".join(f"{v:.2f}" for v in orders))
    runs, resp = fams["uniform, d"]
    ref = resp[-1]
    print(f"   uniform load of width d against its finest level ({runs[-1][0]}): max error/peak of each coarser level "
          + ", ".join(f"{lab} {np.abs(r - ref).max() / ref.max():.2e} ({wall:.1f} s wall, {cpu:.1f} s cpu)"
                      for (lab, _, wall, cpu), r in zip(runs[:-1], resp[:-1])))
    best = min(np.abs(r - ref).max() / ref.max() for r in resp[:-1])
    print(f"   target of the issue (1e-3 of the peak in <= 5 s): {'met' if best <= 1e-3 else 'NOT met'}: the best "
          f"level but the reference is within {best:.2e} of it")

    print("\n   the width at a fixed mesh (resolution 1 and 2; the element size at the load 0.1 w / resolution at most); "
          "'max diff/peak': to the next narrower load")
    print(head)
    widths = (2.0, 1.0, 0.5) if quick else (4.0, 2.0, 1.0, 0.5, 0.25, 0.125, 0.0625)
    for r in (1.0,) if quick else (1.0, 2.0):
        runs = []
        # (the narrowest two at resolution 1 only: the elements at the load shrink with the width)
        for w in widths if r == 1.0 else widths[:5]:
            c, wall, cpu = _timed(solve, paper, force, order=2, resolution=r, load_width=w)
            runs.append((f"w {w:g} d", c, wall, cpu))
        _level_table(f"uniform, res {r:g}", paper, force, xs, h, runs)


def _foot(c, h):
    """|x| / h of the widest open horizontal quadrature point in the lowest 2 % of the height
    within the load's cone: the wedge's foot on the floor."""
    p, _ = c.open_region("horizontal")
    sel = (p[:, 1] < 0.02 * h) & (np.abs(p[:, 0]) < h / np.sqrt(3.0))
    return float(np.abs(p[sel, 0]).max()) / h if sel.any() else float("nan")


def wedge_study(out, quick=False):
    """Section 7 (see the module docstring)."""
    print("7. where the pointwise floor error comes from, and refining there; paper's case, P2, load over d")
    _machine_line()
    h, paper, force = _paper_case()
    xs = np.linspace(-40.0, 40.0, 16001)
    r_ref = 1.0 if quick else 4.0
    ref, rw, rc = _timed(solve, paper, force, order=2, resolution=r_ref, mesh="wedge")
    R = continuum_response(paper, ref, xs)
    pk = R.max()
    total = (R + paper.gravity * h).max()
    print(f"\n   reference: mesh='wedge', resolution {r_ref:g}: {ref.info['n_dofs']} unknowns, "
          f"{ref.info['newton']['iterations']} Newton iterations, {rw:.1f} s wall, {rc:.1f} s cpu (its passes included); "
          f"response peak {pk:.4f} at x/h {abs(xs[np.argmax(R)]) / h:.4f}, centre/peak {R[len(xs) // 2] / pk:.4f}, "
          f"wedge foot |x|/h {_foot(ref, h):.4f}")
    head = (f"{'variant':>30} {'dofs':>7} {'Newton':>6} {'wall s':>7} {'cpu s':>6} {'max/peak':>9} {'at x/h':>7} "
            f"{'L2 rel':>8} {'total max':>9} {'centre/peak':>11} {'peak x/h':>8} {'foot x/h':>8}")
    print("   'max/peak': max over the floor of |response - reference| / the reference response's peak; 'L2 rel': "
          "relative L2 of the response; 'total max': max |floor stress - reference| / peak of the total floor "
          "stress (weight included: the norm of rtol)")
    print(head)
    res = (0.25, 0.5) if quick else (0.5, 1.0, 2.0)
    variants = [(f"graded, res {r:g}", {"resolution": r}) for r in res + (() if quick else (4.0,))]
    variants += [(f"wedge, res {r:g}", {"resolution": r, "mesh": "wedge"}) for r in res]
    # the load's region on the wedge mesh at resolution 1: finer elements at the load (h_min in d;
    # the default is 0.1 d) and, as a polyline band, the characteristics from the load's ends
    variants += [(f"wedge, res 1, h_min {hm:g} d", {"resolution": 1.0, "mesh": "wedge", "h_min": hm})
                 for hm in ((0.05,) if quick else (0.2, 0.05, 0.025))]
    # the settings between resolution 1 and 2 (the 5 s budget) and P3 at about P2's unknowns
    if not quick:
        variants += [("graded, res 1.5", {"resolution": 1.5}), ("wedge, res 1.5", {"resolution": 1.5, "mesh": "wedge"}),
                     ("graded P3, res 0.7", {"resolution": 0.7, "order": 3}),
                     ("graded P3, res 1", {"resolution": 1.0, "order": 3})]
    rows, cost = {}, {}
    for name, kw in variants:
        c, wall, cpu = _timed(solve, paper, force, **{"order": 2, **kw})
        r = continuum_response(paper, c, xs)
        d = np.abs(r - R)
        rows[name] = r
        cost[name] = (cpu, d.max() / pk, d.max() / total)
        print(f"{name:>30} {c.info['n_dofs']:7d} {c.info['newton']['iterations']:6d} {wall:7.1f} {cpu:6.1f} "
              f"{d.max() / pk:9.2e} {abs(xs[np.argmax(d)]) / h:7.3f} {np.linalg.norm(r - R) / np.linalg.norm(R):8.2e} "
              f"{d.max() / total:9.2e} {r[len(xs) // 2] / r.max():11.4f} {abs(xs[np.argmax(r)]) / h:8.4f} "
              f"{_foot(c, h):8.4f}")
    # the characteristics from the load's ends, x = +-(d/2 + (h - z)/sqrt 3) and x = +-(d/2 - (h - z)/sqrt 3),
    # as one polyline in the left half (mirrored onto the right), at half the band's size
    s3 = np.sqrt(3.0)
    chars = ((-0.5 - h / s3, 0.0), (-0.5, h), (0.0, h - s3 / 2 * 0.5), (0.5 - h / s3, 0.0))
    spec = mesh_spec(paper, 1.0, order=2, load_width=1.0, band=chars)
    spec = dataclasses.replace(spec, band_size=0.5 * spec.band_size)
    t, cp = time.perf_counter(), time.process_time()
    c = _on_mesh(paper, force, slab_mesh(spec), load_width=1.0)
    wall, cpu = time.perf_counter() - t, time.process_time() - cp
    r = continuum_response(paper, c, xs)
    d = np.abs(r - R)
    cost["graded res 1 + load-end chars"] = (cpu, d.max() / pk, d.max() / total)
    print(f"{'graded res 1 + load-end chars':>30} {c.info['n_dofs']:7d} {c.info['newton']['iterations']:6d} {wall:7.1f} "
          f"{cpu:6.1f} {d.max() / pk:9.2e} {abs(xs[np.argmax(d)]) / h:7.3f} "
          f"{np.linalg.norm(r - R) / np.linalg.norm(R):8.2e} {d.max() / total:9.2e} {r[len(xs) // 2] / r.max():11.4f} "
          f"{abs(xs[np.argmax(r)]) / h:8.4f} {_foot(c, h):8.4f}")

    # the corner at the foot: the reference's drop from its peak at distances inside and outside
    xr, yr = xs[xs > 0], R[xs > 0]
    i = int(np.argmax(yr))
    dd = np.array([0.005, 0.01, 0.02, 0.04]) * h
    print(f"\n   the corner of the reference's response at its peak x/h = {xr[i] / h:.4f} (the wedge's foot "
          f"{_foot(ref, h):.4f}): drop from the peak at distance 0.005, 0.01, 0.02, 0.04 h, mean slope (per h) and local "
          "exponent of the drop")
    for side, sgn in (("inside (towards the centre)", -1), ("outside", 1)):
        drop = np.array([yr[i] - np.interp(xr[i] + sgn * v, xr, yr) for v in dd])
        expo = np.polyfit(np.log(dd), np.log(np.maximum(drop, 1e-300)), 1)[0]
        print(f"   {side:>28}: " + ", ".join(f"{v:.4f}" for v in drop) + "; slope "
              + ", ".join(f"{v / q * h:.1f}" for v, q in zip(drop, dd)) + f"; exponent {expo:.2f}")

    fig, ax = plt.subplots(1, 3, figsize=(18, 4.8))
    for name, shade in (("graded, res 1", "0.6"), ("wedge, res 1", "0.3")) if not quick else (("wedge, res 0.5", "0.3"),):
        ax[0].plot(xs / h, rows[name] * h / 150.0, "-", lw=0.9, color=shade, label=name)
        ax[1].plot(xs / h, (rows[name] - R) / pk, "-", lw=0.9, color=shade, label=name)
    if "graded, res 2" in rows:
        ax[1].plot(xs / h, (rows["graded, res 2"] - R) / pk, "--", lw=0.9, color="0.45", label="graded, res 2")
    ax[0].plot(xs / h, R * h / 150.0, "-", lw=1.4, color="k", label=f"reference (wedge, res {r_ref:g})")
    for a in ax[:2]:
        a.set_xlim(0.0, 0.7)
        a.set_xlabel("x / h")
        a.legend(fontsize=7)
    ax[0].set_ylabel("floor response  -Δσ_zz h / F  (per unit length)")
    ax[0].set_title("floor response (right half)")
    ax[1].set_ylabel("(response - reference) / peak")
    ax[1].set_title("pointwise error: the corner at the wedge's foot")
    pts, st = ref._state["points"].reshape(-1, 2), ref._state["eps"]
    for f, (shade, label) in enumerate((("0.7", "horizontal open"), ("k", "+60 open"), ("0.4", "-60 open"))):
        op = (st[f].ravel() > 0) & (np.abs(pts[:, 0]) < 0.9 * h)
        ax[2].plot(pts[op, 0] / h, pts[op, 1] / h, ".", ms=0.6, color=shade, label=label)
    edge = np.array(ref.info["wedge_band"]["edge"])
    ax[2].plot(edge[:, 0] / h, edge[:, 1] / h, "-", color="k", lw=0.8, label="wedge edge (found by the stage before; mirrored)")
    zz = np.linspace(0.0, 1.0, 2)
    for sgn in (-1, 1):
        ax[2].plot(sgn * (0.5 / h + (1 - zz) / s3), zz, ":", color="k", lw=0.7)
    ax[2].set_xlim(-0.9, 0.9)
    ax[2].set_ylim(0.0, 1.02)
    ax[2].set_aspect("equal")
    ax[2].set_xlabel("x / h")
    ax[2].set_ylabel("z / h")
    ax[2].set_title("open families (reference)\ndotted: characteristics from the load's ends")
    ax[2].legend(fontsize=7, loc="lower left", markerscale=12)
    paths = save_figure(fig, out, "one_sided_wedge")
    print("   figure:", ", ".join(paths))
    best = min((np.abs(r - R).max() / pk, n) for n, r in rows.items() if f"res {r_ref:g}" not in n)
    print(f"   target of the issue (1e-3 of the peak in <= 5 s): NOT met: the best variant below the reference's "
          f"resolution ({best[1]}) is within {best[0]:.2e} of it, and the graded mesh at the reference's resolution "
          f"differs from the reference by {np.abs(rows[f'graded, res {r_ref:g}'] - R).max() / pk:.2e}"
          if f"graded, res {r_ref:g}" in rows else "")
    # the same question in the norm of rtol (the total floor stress), and what 5 s of CPU buy in both norms
    below = {n: v for n, v in cost.items() if f"res {r_ref:g}" not in n}
    met = sorted((v[0], n) for n, v in below.items() if v[2] <= 1e-3)
    fast = {n: v for n, v in below.items() if v[0] <= 5.0}
    print("   in the norm of rtol (max |floor stress - reference| / its peak <= 1e-3): "
          + (f"met by {', '.join(f'{n} ({c:.1f} s cpu)' for c, n in met)}" if met else "met by no variant")
          + (f"; within 5 s cpu the best is {min(fast, key=lambda n: fast[n][2])} "
             f"({fast[min(fast, key=lambda n: fast[n][2])][2]:.2e} total, "
             f"{fast[min(fast, key=lambda n: fast[n][2])][1]:.2e} of the response's peak)" if fast else ""))


_SPEED_CHILD = r"""
import json, math, sys, time
import numpy as np
from continuum import Material, PointForce, Slab, solve
row = math.sqrt(3.0) / 2
sl = Slab(width=80.0, height=29 * row, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0 / row)
solve(sl, PointForce(150.0), order=2, resolution=0.25)  # warm-up: MKL's start-up, imports
res, out, kw = float(sys.argv[1]), sys.argv[2], json.loads(sys.argv[3])
t, c = time.perf_counter(), time.process_time()
s = solve(sl, PointForce(150.0), order=2, resolution=res, **kw)
wall, cpu = time.perf_counter() - t, time.process_time() - c
np.save(out, s.floor_stress(np.linspace(-40.0, 40.0, 16001)))
passes = [s.info["wedge_pass"]] + s.info.get("wedge_stages", []) if "wedge_pass" in s.info else []
print(json.dumps({"wall": wall, "cpu": cpu, "dofs": s.info["n_dofs"], "iterations": s.info["newton"]["iterations"],
                  "factorisations": s.info.get("factorisations"), "mirror": s.info.get("mirror", False),
                  "stages": [p["newton_iterations"] for p in passes] + [s.info["newton"]["iterations"]],
                  "stage_dofs": [p["n_dofs"] for p in passes]}))
"""


def _speed_child(checkout, res, out, solve_kw=None, threads=None):
    """One solve of the paper's case at ``res`` (with ``solve_kw``) by the packages of ``checkout``
    in a fresh process, after a warm-up solve: ``(info, floor stress at 16001 points)``;
    ``threads`` "1" (OMP_NUM_THREADS=1) or "auto" (the thread policy of :mod:`core.linsolve`,
    whatever the environment says), default: the environment's."""
    import json
    import subprocess

    env = dict(os.environ, PYTHONPATH=checkout)
    if threads is not None:
        for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            env.pop(k, None)
        if threads == "1":
            env["OMP_NUM_THREADS"] = "1"
    run = subprocess.run([sys.executable, "-c", _SPEED_CHILD, str(res), out, json.dumps(solve_kw or {})], env=env,
                         cwd=checkout, capture_output=True, text=True, check=True)
    return json.loads(run.stdout.strip().splitlines()[-1]), np.load(out)


def _phase_timers():
    """CPU timers around the parts of the one-sided solve (patched in for this measurement)."""
    from core import linsolve, piecewise

    tm = {}
    patched = []

    def wrap(owner, name, key):
        f = getattr(owner, name)

        def timed(*a, **k):
            c = time.process_time()
            try:
                return f(*a, **k)
            finally:
                tm[key] = tm.get(key, 0.0) + time.process_time() - c
                tm[key + " calls"] = tm.get(key + " calls", 0) + 1

        setattr(owner, name, timed)
        patched.append((owner, name, f))

    wrap(one_sided._Energy, "upper", "Newton matrices")
    wrap(one_sided._Energy, "strains", "strains")
    wrap(one_sided._Energy, "internal_force", "forces")
    wrap(linsolve.PardisoFactor, "refactor", "factorisations")
    wrap(linsolve.PardisoFactor, "__init__", "analysis + first factorisation")
    wrap(linsolve.PardisoFactor, "solve", "PARDISO solves")
    wrap(one_sided, "line_search", "line searches")
    wrap(one_sided, "_newton", "Newton")
    wrap(one_sided, "assemble_and_solve", "one-sided solve")
    from continuum import single

    wrap(single, "slab_mesh", "mesh")

    def restore():
        for owner, name, f in patched:
            setattr(owner, name, f)

    return tm, restore, piecewise


def speed_study(versus=None, resolutions=(1.0, 2.0, 3.0)):
    """Section 9 (see the module docstring)."""
    import tempfile

    print("9. the speed of the one-sided Newton solve: paper's case, P2, graded meshes, load over d")
    _machine_line()
    here = os.path.dirname(_HERE)
    _, paper, force = _paper_case()
    xs = np.linspace(-40.0, 40.0, 16001)
    if versus:
        print(f"\n   (a) side by side, each solve in a fresh process after a warm-up: this checkout ({here}) and "
              f"{versus}")
        print(f"{'resolution':>10} {'dofs':>7} {'checkout':>10} {'mirror':>6} {'Newton':>6} {'factor.':>7} {'wall s':>7} "
              f"{'cpu s':>7} {'cpu ratio':>9} {'floor stress diff / peak':>24}")
        with tempfile.TemporaryDirectory() as tmp:
            for res in resolutions:
                rv, fv = _speed_child(versus, res, os.path.join(tmp, "v.npy"))
                rh, fh = _speed_child(here, res, os.path.join(tmp, "h.npy"))
                diff = float(np.abs(fh - fv).max() / np.abs(fv).max())
                for name, r in (("versus", rv), ("this", rh)):
                    ratio = f"{rv['cpu'] / r['cpu']:9.2f}" if name == "this" else f"{'':>9}"
                    print(f"{res:10g} {r['dofs']:7d} {name:>10} {r['mirror']!s:>6} {r['iterations']:6d} "
                          f"{r['factorisations']!s:>7} {r['wall']:7.2f} {r['cpu']:7.2f} {ratio} "
                          f"{diff if name == 'this' else float('nan'):24.1e}")
        print("   ('cpu ratio': the versus checkout's CPU time over this one's; the two solves are the same "
              "problem on the same mesh, whose solution is unique)")

    print("\n   (b) where the CPU time goes (this checkout, in this process; timers around each part)")
    solve(paper, force, order=2, resolution=0.25)  # MKL's start-up, imports
    keys = ("mesh", "set-up + recovery", "Newton matrices", "analysis + first factorisation", "factorisations",
            "PARDISO solves", "strains", "forces", "line searches", "rest of Newton", "solution + floor stress")
    print(f"{'resolution':>10} {'dofs':>7} {'Newton':>6} {'factor.':>7} {'line s.':>7} {'total cpu':>9} "
          + " ".join(f"{k:>{max(8, len(k))}}" for k in keys))
    for res in resolutions:
        tm, restore, _ = _phase_timers()
        try:
            c0 = time.process_time()
            s = solve(paper, force, order=2, resolution=res)
            s.floor_stress(xs)
            total = time.process_time() - c0
        finally:
            restore()
        inside = ("Newton matrices", "analysis + first factorisation", "factorisations", "PARDISO solves",
                  "strains", "forces", "line searches")
        parts = {k: tm.get(k, 0.0) for k in inside}
        # the strains and forces of the set-up and the reactions are outside the iteration
        parts["rest of Newton"] = tm["Newton"] - sum(parts.values())
        parts["mesh"] = tm.get("mesh", 0.0)
        parts["set-up + recovery"] = tm["one-sided solve"] - tm["Newton"]
        parts["solution + floor stress"] = total - tm["one-sided solve"] - parts["mesh"]
        print(f"{res:10g} {s.info['n_dofs']:7d} {s.info['newton']['iterations']:6d} {s.info['factorisations']:7d} "
              f"{tm.get('line searches calls', 0):7d} {total:9.2f} "
              + " ".join(f"{parts[k]:>{max(8, len(k))}.2f}" for k in keys))
    print("   (mesh: gmsh (in this process) and the mesh's arrays; set-up + recovery: bases, strain operators, "
          "loads, then the reactions and the balance check; Newton matrices: the fixed-pattern assembly of every "
          "factorised matrix; the first PARDISO call includes the ordering; strains and forces include the "
          "recovery's; solution + floor stress: the solution object, its self-check and the floor stress at "
          "16001 points)")

    print("\n   (c) solve(..., rtol=1e-3): the one-sided levels (each checked at twice the resolution)")
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s, wall, cpu = _timed(solve, paper, force, rtol=1e-3)
    for lv in s.info["levels"]:
        print(f"   level: resolution {lv['resolution']:g}, {lv['n_dofs']} unknowns, estimate {lv['error_estimate']:.2e} "
              f"(check: resolution {lv['estimator']['resolution']:g}, {lv['estimator']['n_dofs']} unknowns)")
    print(f"   rtol=1e-3 {'met' if s.info['rtol_met'] else 'NOT met'}: estimate {s.error_estimate:.2e}, returned "
          f"resolution {s.info['resolution']:g}, {wall:.1f} s wall, {cpu:.1f} s cpu in all"
          + "".join(f"; warning: {w.message}" for w in caught))


def _fit_solve(sl, force, resolution, edge, h_min=None):
    """One solve on the mesh fitted to ``edge`` (``continuum.single.solve_once``'s ``"embedded"`` family)."""
    return solve_once(sl, force, 2, resolution, h_min=h_min, family="embedded", band=edge,
                      one_sided_options={"load_width": 1.0})


def _relaxed(old, new, weight=0.5):
    """The edge ``(1 - weight) old + weight new``, ``new`` interpolated in z onto ``old``'s heights
    (the plain fixed-point iteration swings the foot from side to side)."""
    zo, xo = np.array(old).T[1], np.array(old).T[0]
    zn, xn = np.array(new).T[1], np.array(new).T[0]
    x = (1 - weight) * xo + weight * np.interp(zo, zn[::-1], xn[::-1])
    return tuple((float(a), float(b)) for a, b in zip(x, zo))


def _fitted_passes(sl, force, resolution, passes, first_resolution=None):
    """The fitted iteration: a graded solve at ``first_resolution`` (default a quarter of
    ``resolution``, at least 0.25), then ``passes`` solves on fitted meshes; a list of
    ``(solution, edge fitted to, edge found, cumulative wall, cumulative cpu)``."""
    t, c = time.perf_counter(), time.process_time()
    r1 = max(0.25, resolution / 4) if first_resolution is None else first_resolution
    edge = one_sided.open_edge(solve(sl, force, order=2, resolution=r1))
    out = []
    for _ in range(passes):
        sol = _fit_solve(sl, force, resolution, edge)
        new = one_sided.open_edge(sol)
        out.append((sol, edge, new, time.perf_counter() - t, time.process_time() - c))
        edge = _relaxed(edge, new)
    return out


def _norms(sl, c, xs, refs, h):
    """``(response, text)``: max/peak, L2 rel and total max against each reference, corner, centre/peak, foot."""
    r = continuum_response(sl, c, xs)
    parts = []
    for R in refs:
        d = np.abs(r - R)
        parts.append(f"{d.max() / R.max():9.2e} {np.linalg.norm(r - R) / np.linalg.norm(R):8.2e} "
                     f"{d.max() / (R + sl.gravity * h).max():9.2e}")
    edge = one_sided.open_edge(c)
    foot = abs(edge[-1][0]) / h if edge else float("nan")
    return r, (" | ".join(parts) + f" {abs(xs[np.argmax(r)]) / h:8.4f} {r[len(xs) // 2] / r.max():8.4f} {foot:8.4f}")


def fitted_study(out, quick=False):
    """Section 9 (see the module docstring)."""
    print("9. meshes fitted to the open/closed edge of the horizontal family (embedded line), iterated; "
          "paper's case, P2, load over d")
    _machine_line()
    h, paper, force = _paper_case()
    xs = np.linspace(-40.0, 40.0, 16001)
    r_ref = 1.5 if quick else 4.0
    fit_ref = _fitted_passes(paper, force, r_ref, 2, first_resolution=r_ref / 4)
    wedge_ref, ww, wc = _timed(solve, paper, force, order=2, resolution=r_ref, mesh="wedge")
    RW = continuum_response(paper, wedge_ref, xs)
    RF = continuum_response(paper, fit_ref[-1][0], xs)
    print(f"\n   references at resolution {r_ref:g}: A = fitted (2 passes after a graded first pass at {r_ref / 4:g}), "
          f"B = mesh='wedge'")
    for name, c, wall, cpu in [(f"A pass {k + 1}", p[0], p[3], p[4]) for k, p in enumerate(fit_ref)] + [("B wedge", wedge_ref, ww, wc)]:
        r = continuum_response(paper, c, xs)
        e = one_sided.open_edge(c)
        print(f"   {name:>9}: {c.info['n_dofs']} unknowns, {c.info['newton']['iterations']} Newton, {wall:.1f} s wall, "
              f"{cpu:.1f} s cpu (cumulative); corner (peak) x/h {abs(xs[np.argmax(r)]) / h:.4f}, centre/peak "
              f"{r[len(xs) // 2] / r.max():.4f}, foot of the edge {abs(e[-1][0]) / h:.4f}")
    for a, b, ra, rb in (("A pass 1", "A pass 2", continuum_response(paper, fit_ref[0][0], xs), RF),
                         ("A pass 2", "B", RF, RW)):
        d = np.abs(ra - rb)
        print(f"   {a} vs {b}: max/peak {d.max() / rb.max():.2e} at x/h {abs(xs[np.argmax(d)]) / h:.3f}, L2 rel "
              f"{np.linalg.norm(ra - rb) / np.linalg.norm(rb):.2e}, total max {d.max() / (rb + paper.gravity * h).max():.2e}")
    refs = (RF, RW)
    cols = (f"{'max/peak':>9} {'L2 rel':>8} {'total max':>9}")
    head = (f"{'variant':>34} {'dofs':>7} {'Newton':>6} {'wall s':>7} {'cpu s':>6} {'line foot':>9} | {cols} (vs A) | "
            f"{cols} (vs B) {'peak x/h':>8} {'c/p':>8} {'foot x/h':>8}")
    print("\n   every variant against both references: max over the floor of |response - reference| / its peak, "
          "relative L2 of the response, max |floor stress - reference| / peak of the total floor stress (the rtol "
          "norm); 'line foot': the foot of the edge the mesh was fitted to, 'foot x/h' the one its solution gives; "
          "seconds of a fitted pass are cumulative (first pass included)")
    print(head)
    res = (1.0,) if quick else (1.0, 2.0)
    rows = {}
    for r in res:
        for name, kw in ((f"graded, res {r:g}", {}), (f"wedge, res {r:g}", {"mesh": "wedge"})):
            c, wall, cpu = _timed(solve, paper, force, order=2, resolution=r, **kw)
            rows[name], text = _norms(paper, c, xs, refs, h)
            print(f"{name:>34} {c.info['n_dofs']:7d} {c.info['newton']['iterations']:6d} {wall:7.1f} {cpu:6.1f} "
                  f"{'':>9} | {text}")
        for k, (c, edge, _, wall, cpu) in enumerate(_fitted_passes(paper, force, r, 2 if quick else 4)):
            name = f"fitted, res {r:g}, pass {k + 1}"
            rows[name], text = _norms(paper, c, xs, refs, h)
            print(f"{name:>34} {c.info['n_dofs']:7d} {c.info['newton']['iterations']:6d} {wall:7.1f} {cpu:6.1f} "
                  f"{abs(edge[-1][0]) / h:9.4f} | {text}")
            if k == 0 and r == 1.0:
                fig_sol = c
    # the line moved by hand: the first pass's edge scaled so that its foot is at the given |x|/h
    base = fit_ref[0][1]
    for r in res:
        for target in ((0.40, 0.41) if quick else (0.395, 0.40, 0.405, 0.41, 0.415, 0.42)):
            edge = tuple((x * target * h / abs(base[-1][0]), z) for x, z in base)
            c, wall, cpu = _timed(_fit_solve, paper, force, r, edge)
            name = f"line moved, res {r:g}"
            _, text = _norms(paper, c, xs, refs, h)
            print(f"{name:>34} {c.info['n_dofs']:7d} {c.info['newton']['iterations']:6d} {wall:7.1f} {cpu:6.1f} "
                  f"{target:9.4f} | {text}")
    # the element size at the load (h_min in d; the default is 0.1 d at resolution 1)
    line = tuple((x * 0.41 * h / abs(base[-1][0]), z) for x, z in base)
    for hm in ((0.05,) if quick else (0.2, 0.1, 0.05, 0.025)):
        for name, fn, args in ((f"graded, res 1, h_min {hm:g} d", solve, {"order": 2, "resolution": 1.0, "h_min": hm}),
                               (f"fitted line, res 1, h_min {hm:g} d", _fit_solve, None)):
            if args is None:
                c, wall, cpu = _timed(_fit_solve, paper, force, 1.0, line, h_min=hm)
            else:
                c, wall, cpu = _timed(fn, paper, force, **args)
            _, text = _norms(paper, c, xs, refs, h)
            print(f"{name:>34} {c.info['n_dofs']:7d} {c.info['newton']['iterations']:6d} {wall:7.1f} {cpu:6.1f} "
                  f"{0.41 if args is None else float('nan'):9.4f} | {text}")

    # the figure: the fitted mesh (resolution 1, first pass) over the open/closed sets near the foot
    fig, ax = plt.subplots(1, 2, figsize=(14, 5.2))
    m = fig_sol.mesh
    P, T = m.points / h, m.triangles
    ax[0].triplot(P[:, 0], P[:, 1], T, lw=0.25, color="0.55")
    pts, eps = fig_sol._state["points"].reshape(-1, 2) / h, fig_sol._state["eps"][0].ravel()
    win = (pts[:, 0] > -0.5) & (pts[:, 0] < -0.3) & (pts[:, 1] < 0.12)
    op = win & (eps > 0)
    cl = win & (eps <= 0)
    ax[0].plot(pts[cl, 0], pts[cl, 1], ".", ms=1.6, color="0.6", label="horizontal family closed (compressed)")
    ax[0].plot(pts[op, 0], pts[op, 1], ".", ms=1.6, color="k", label="horizontal family open (stretched)")
    e_in = np.array(fig_sol.info["wedge_band"]["edge"]) / h
    e_out = np.array(one_sided.open_edge(fig_sol)) / h
    ax[0].plot(e_in[:, 0], e_in[:, 1], "-", color="k", lw=1.6, label="embedded line (edge of the first, graded solve)")
    ax[0].plot(e_out[:, 0], e_out[:, 1], "--", color="k", lw=1.2, label="edge of this solve (open_edge)")
    ax[0].set_xlim(-0.5, -0.3)
    ax[0].set_ylim(0.0, 0.12)
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("x / h")
    ax[0].set_ylabel("z / h")
    ax[0].set_title("fitted mesh at resolution 1 near the wedge's foot (left half)")
    ax[0].legend(fontsize=7, loc="upper right", markerscale=6)
    for name, style in (("fitted, res 1, pass 1", ("-", "0.55")), ("fitted, res 1, pass 2", ("--", "0.55")),
                        ("wedge, res 1", (":", "0.3")), ("graded, res 1", ("-.", "0.3"))):
        ax[1].plot(xs / h, (rows[name] - RW) / RW.max(), style[0], color=style[1], lw=1.0, label=name)
    ax[1].plot(xs / h, (RF - RW) / RW.max(), "-", color="k", lw=1.4, label=f"reference A - reference B (res {r_ref:g})")
    ax[1].set_xlim(0.0, 0.7)
    ax[1].set_xlabel("x / h")
    ax[1].set_ylabel("(floor response - reference B) / its peak")
    ax[1].set_title("pointwise error of the floor response (right half)")
    ax[1].legend(fontsize=7)
    paths = save_figure(fig, out, "one_sided_fitted")
    print("   figure:", ", ".join(paths))
    d_ref = np.abs(RF - RW).max() / RW.max()
    best = min((max(np.abs(r - R).max() / R.max() for R in refs), n) for n, r in rows.items())
    print(f"   target of the issue (1e-3 of the peak in <= 5 s): NOT met: the two references differ by {d_ref:.2e} of the "
          f"peak, and the variant closest to both ({best[1]}) is within {best[0]:.2e} of each" if d_ref > 1e-3 or best[0] > 1e-3
          else "   target of the issue: met (see the rows above)")


def load_size_study():
    """Section 8 (see the module docstring)."""
    print("8. the element size at the load below which the one-sided Newton iteration does not converge "
          "(500 iterations), P2, meshes made directly")
    _machine_line()
    m = Material.lattice(1.0, 1.0, one_sided=True)
    slabs = (("4 x 1, F = 0.1", Slab(4.0, 1.0, m, gravity=1.0), PointForce(0.1)),
             ("paper's case", Slab(80.0, 29 * ROW, m, gravity=1.0 / ROW), PointForce(150.0)))
    print(f"{'slab':>28} {'load':>8} {'size/h':>8} {'status':>8} {'Newton it':>9} {'cpu s':>6}")
    for name, sl, f in slabs:
        for rel in (1e-3, 4e-4, 2e-4, 1e-4):
            for load in ("spread", "point"):
                base = mesh_spec(sl, 1.0, order=2, load_width=1.0)
                spec = dataclasses.replace(base, h_min=rel * sl.height)
                w = 10 * rel * sl.height if load == "spread" else 0.0
                t = time.process_time()
                try:
                    c = _on_mesh(sl, f, slab_mesh(spec), load_width=w)
                    status, it = "ok", c.info["newton"]["iterations"]
                except OneSidedConvergenceError as exc:
                    status, it = "FAILED", (exc.trace or {}).get("iterations", "")
                print(f"{name:>28} {load:>8} {rel:8.1e} {status:>8} {it!s:>9} {time.process_time() - t:6.1f}",
                      flush=True)


SWEEP_F = (0.1, 1.0, 10.0, 150.0, 1000.0)
SWEEP_K1 = (0.01, 0.1, 1.0, 10.0, 100.0)


def sweep(quick=False):
    print("\n4. robustness: F / weight x K1/K2 (K2 = 1), 30 x 81 paper geometry, P2 resolution 0.25")
    print(f"   load average {os.getloadavg()[0]:.1f} (1 min)")
    h = 29 * ROW
    print(f"{'F/weight':>9} {'K1/K2':>7} {'status':>8} {'Newton it':>9} {'seconds':>8} {'open horiz.':>11} "
          f"{'open +60':>9}  reason")
    for F in SWEEP_F[::2] if quick else SWEEP_F:
        for K1 in SWEEP_K1[::2] if quick else SWEEP_K1:
            sl = Slab(width=80.0, height=h, material=Material.lattice(K1, 1.0, one_sided=True), gravity=1.0 / ROW)
            t = time.perf_counter()
            try:
                c = solve(sl, PointForce(F), resolution=0.25)
                of = c.info["open_fraction"]
                print(f"{F:9g} {K1:7g} {'solved':>8} {c.info['newton']['iterations']:9d} "
                      f"{time.perf_counter() - t:8.2f} {of['horizontal']:11.3f} {of['+60']:9.3f}")
            except (OneSidedConvergenceError, ValueError) as exc:
                print(f"{F:9g} {K1:7g} {'refused':>8} {'':>9} {time.perf_counter() - t:8.2f} {'':>11} {'':>9}  "
                      f"{type(exc).__name__}: {exc}")
    print("\n   the slab that once failed (OneSidedConvergenceError after 100 iterations, residual 4e-3):")
    sl = Slab(width=4.0, height=1.0, material=Material.lattice(1.0, 1.0, one_sided=True), floor=Floor.rigid(),
              gravity=1.0)
    t = time.perf_counter()
    c = solve(sl, PointForce(5.0))
    nt = c.info["newton"]
    print(f"   solve(Slab(width=4, height=1, ..., floor=Floor.rigid(), gravity=1.0), PointForce(5.0)): "
          f"{nt['iterations']} Newton iterations ({nt['full_steps']} full steps), residual {nt['residual'][-1]:.1e}, "
          f"{c.info['n_dofs']} dofs, {time.perf_counter() - t:.1f} s; open area: "
          + ", ".join(f"{k} {v:.3f}" for k, v in c.info["open_fraction"].items()))


#: the discretisations of section 11: (label, short label, order, quadrature degree: None for the
#: default, "exact" for the exact integration of :mod:`continuum.clipped`)
AGREEMENT_FAMILIES = (("P2, exact", "P2/exact", 2, "exact"), ("P2, degree 2 (default)", "P2/q2", 2, None),
                      ("P2, degree 6", "P2/q6", 2, 6), ("P3, degree 4 (linear solve's)", "P3/q4", 3, 4),
                      ("P3, degree 12 (default)", "P3/q12", 3, None))


def _agreement_solve(paper, force, order, r, degree, wedge_edge=None, fan=1.0, band=1.0, load_width=1.0,
                     profile="uniform"):
    """One solve of section 11 on the graded P2 mesh of resolution ``r`` (its characteristic band
    ``fan`` times as fine; with ``wedge_edge`` also refined along that edge, ``band`` times as fine
    as ``mesh="wedge"``), the load spread over ``load_width`` with ``profile`` (P2 only):
    ``(solution, wall s, cpu s)``."""
    spec = mesh_spec(paper, r, order=2, load_width=load_width, band=wedge_edge or ())
    spec = dataclasses.replace(spec, fan_size=spec.fan_size * fan, band_size=spec.band_size * band)
    opts = {} if degree is None else {"intorder": degree}
    return _timed(lambda: _on_mesh(paper, force, slab_mesh(spec), load_width=load_width, load_profile=profile,
                                   **opts)
                  if order == 2 else solve_once(paper, force, order, r, h_min=spec.h_min, h_max=spec.h_max,
                                                grading=spec.grading, one_sided_options=opts, max_dofs=10**7,
                                                max_memory=20e9))


def agreement_study(out, quick=False, fine=False, finest=False):
    """Section 11 (see the module docstring)."""
    print("11. do the discretisations of the one-sided continuum agree? paper's case, load over d")
    _machine_line()
    h, paper, force = _paper_case()
    xs = np.linspace(-40.0, 40.0, 16001)
    g_h = paper.gravity * h
    p2res = (0.5, 1.0) if quick else (0.5, 1.0, 2.0, 4.0)
    p3res = (0.5, 1.0) if quick else (0.5, 1.0, 2.0)
    print("   each family: one energy (Material.lattice(1, 1, one_sided=True), the load spread over d), one "
          "element order and one integration of the energy (a quadrature rule, on whose points the open/closed "
          "state is decided, or exact over each element's compressed part); every family on the same meshes "
          "(the graded P2 mesh of continuum.resolution.mesh_spec at each resolution); 'to previous': max over "
          "the floor of |response - the same family one level coarser| / its peak; 'total': the same of the "
          "total floor stress (weight included) / its peak, the norm of rtol")
    head = (f"{'family':>26} {'res':>4} {'dofs':>8} {'Newton':>6} {'wall s':>7} {'cpu s':>7} {'peak':>7} "
            f"{'peak x/h':>8} {'centre/peak':>11} {'to previous':>11} {'at x/h':>6} {'total':>8}")
    print(head)
    runs, steps, finest = [], {}, {}

    def row(label, r, c, wall, cpu, prev):
        R = continuum_response(paper, c, xs)
        pkx, cp = peak_stats(xs, R, h)
        tail = f"{'':>11} {'':>6} {'':>8}"
        if prev is not None:
            d = np.abs(R - prev)
            steps[label].append((c.info["n_dofs"], d.max() / R.max()))
            tail = f"{d.max() / R.max():11.2e} {abs(xs[np.argmax(d)]) / h:6.3f} {d.max() / (R + g_h).max():8.2e}"
        print(f"{label:>26} {r:4g} {c.info['n_dofs']:8d} {c.info['newton']['iterations']:6d} {wall:7.1f} "
              f"{cpu:7.1f} {R.max():7.4f} {pkx:8.3f} {cp:11.4f} {tail}")
        return R

    for label, tag, order, degree in AGREEMENT_FAMILIES:
        prev, steps[label] = None, []
        levels = p3res if order == 3 else p2res + ((8.0,) if fine and degree in ("exact", None) else ())
        for r in levels:
            c, wall, cpu = _agreement_solve(paper, force, order, r, degree)
            prev = row(label, r, c, wall, cpu, prev)
            runs.append((f"{tag} r{r:g}", c.info["n_dofs"], wall, cpu, prev))
        finest[f"{tag} r{r:g}"] = prev
    rates = []
    for label, st in steps.items():
        if len(st) >= 2:
            (n0, d0), (n1, d1) = st[-2], st[-1]
            # unknowns grow as resolution^2: an order p in the element size is d ~ dofs^(-p/2)
            rates.append(f"{label} {-2.0 * math.log(d1 / d0) / math.log(n1 / n0):.2f}")
    if rates:
        print("   observed order in the element size of the last two differences between levels: " + ", ".join(rates))

    # where the error sits: the characteristic band from the load (the centre of the double peak)
    # and the edge of the open wedge (the foot of the flank), each refined beyond its default
    first, _, _ = _agreement_solve(paper, force, 2, 1.5 if fine else 0.5, "exact")
    edge = one_sided.wedge_edge(first)
    print(f"\n   P2, exact, refined where the error sits: the band along the characteristics from the load "
          f"('fan', x its default size) and along the edge of the open wedge (found by an exact solve at "
          f"resolution {1.5 if fine else 0.5:g}, one_sided.wedge_edge; 'band', x mesh='wedge''s size)")
    print(head)
    variants = [(1.0, 0.5, None), (1.0, 0.5, 1.0), (1.0, 0.5, 0.5), (1.5, 0.5, 1.0), (1.5, 0.5, 0.5)]
    if quick:
        variants = variants[:2]
    for r, fan, band in variants:
        tag = f"P2/exact r{r:g} fan {fan:g}" + ("" if band is None else f" band {band:g}")
        steps[tag] = []
        c, wall, cpu = _agreement_solve(paper, force, 2, r, "exact", None if band is None else edge, fan,
                                        1.0 if band is None else band)
        runs.append((tag, c.info["n_dofs"], wall, cpu, row(tag, r, c, wall, cpu, None)))
    refs = {}
    if fine:
        # two more references: the finest graded mesh with its characteristic band halved, and the
        # wedge mesh at resolution 6 with both bands halved (a second mesh family)
        print("\n   references of other meshes (P2, exact)")
        print(head)
        more = (("P2/exact r8 fan 0.5", 8.0, None, 0.5, 1.0), ("P2/exact r6 wedge fan 0.5 band 0.5", 6.0, edge, 0.5, 0.5))
        # --finest: the graded mesh at resolution 12 as well (2.8M unknowns, about 6 GB)
        for tag, r, ed, fan, band in more + ((("P2/exact r12", 12.0, None, 1.0, 1.0),) if finest else ()):
            steps[tag] = []
            c, wall, cpu = _agreement_solve(paper, force, 2, r, "exact", ed, fan, band)
            refs[tag] = row(tag, r, c, wall, cpu, None)
    refs.update({n: v for n, v in finest.items() if n.startswith(("P2/exact", "P2/q2"))})
    names = list(finest)
    pk = max(v.max() for v in finest.values())
    total = max((v + g_h).max() for v in finest.values())
    print("\n   the finest solve of each family against the others: max over the floor of the difference / the "
          "largest response peak (upper triangle), the same of the total floor stress / its peak, the norm of "
          "rtol (lower triangle)")
    print(f"{'':>14}" + "".join(f"{n:>14}" for n in names))
    for i, a in enumerate(names):
        cells = []
        for j, b in enumerate(names):
            d = np.abs(finest[a] - finest[b]).max()
            cells.append("" if i == j else f"{d / (pk if j > i else total):.2e}")
        print(f"{a:>14}" + "".join(f"{cell:>14}" for cell in cells))
    rn = list(refs)
    unc = max(np.abs(refs[a] - refs[b]).max() for a in rn for b in rn if a < b)
    print(f"\n   references ({', '.join(rn)}): at most {unc / total:.2e} apart in the norm of rtol ({unc / pk:.2e} "
          "of the response's peak): what the floor stress of the paper's case is known to")
    print(f"{'solve':>36} {'dofs':>8} {'wall s':>7} {'cpu s':>7} {'to the farthest reference':>26} {'response':>9} "
          f"{'within 1e-3':>11}")
    best = None
    for name, n, wall, cpu, R in runs:
        if name in refs:
            continue
        e = max(np.abs(R - v).max() for v in refs.values())
        ok = e / total <= 1e-3
        if ok and (best is None or cpu < best[1]):
            best = (name, cpu, wall, e / total)
        print(f"{name:>36} {n:8d} {wall:7.1f} {cpu:7.1f} {e / total:26.2e} {e / pk:9.2e} {'yes' if ok else 'no':>11}")
    if best is None:
        verdict = "NOT met: no solve of this run is within 1e-3 of every reference"
    else:
        verdict = (f"{'met' if best[1] <= 5.0 else 'NOT met'}: the cheapest solve within 1e-3 of every reference "
                   f"is {best[0]} ({best[3]:.2e}; {best[1]:.1f} s cpu, {best[2]:.1f} s wall)")
    print(f"   target of the issue (1e-3 of the peak, the norm of rtol, in <= 5 s): {verdict}; the references agree "
          f"to {unc / total:.1e}, so a claim at 1e-3 carries that uncertainty")

    fig, ax = plt.subplots(1, 3, figsize=(17, 4.6))
    marks = dict(zip(steps, ("o", "s", "^", "v", "D")))
    shades = dict(zip(steps, ("k", "0.35", "0.6", "k", "0.5")))
    styles = dict(zip(steps, ("-", "-", "-", "--", "--")))
    base_name = next(iter(finest))
    base = finest[base_name]
    for (name, v), label in zip(finest.items(), steps):
        ax[0].plot(xs / h, v * h / force.magnitude, styles[label], color=shades[label], lw=1.0, label=name)
        ax[1].plot(xs / h, (v - base) / pk, styles[label], color=shades[label], lw=1.0, label=f"{name} - {base_name}")
    for label, st in steps.items():
        if len(st):
            ax[2].loglog([c for c, _ in st], [d for _, d in st], styles[label], marker=marks[label], ms=4,
                         color=shades[label], label=label)
    ax[0].set_xlim(0.0, 0.8)
    ax[0].set_xlabel("x / h")
    ax[0].set_ylabel("floor response  -Δσ_zz h / F  (per unit length)")
    ax[0].set_title("finest solve of each discretisation")
    ax[1].set_xlim(0.0, 1.6)
    ax[1].set_xlabel("x / h")
    ax[1].set_ylabel("difference of floor responses / peak")
    ax[1].set_title("how far apart they are")
    ax[2].set_xlabel("unknowns of the finer level")
    ax[2].set_ylabel("max difference between levels / peak")
    ax[2].set_title("each family against itself one level coarser")
    for a in ax:
        a.legend(fontsize=7)
    fig.tight_layout()
    print("figure:", ", ".join(save_figure(fig, out, "one_sided_agreement")))


def smooth_load_study():
    """Section 11, ``--smooth`` (see the module docstring)."""
    print("11b. the centre of the double peak and the load's ends: paper's case, P2 exact, graded meshes")
    _machine_line()
    h, paper, force = _paper_case()
    xs = np.linspace(-40.0, 40.0, 16001)

    def total(R):
        return (R + paper.gravity * h).max()
    # a cos^2 load of the uniform load's second moment (w^2/12): width w / sqrt(12 (1/12 - 1/(2 pi^2)))
    w_cos = 1.0 / math.sqrt(12.0 * (1.0 / 12.0 - 1.0 / (2.0 * math.pi ** 2)))
    loads = (("uniform over d", "uniform", 1.0), (f"cos^2 over {w_cos:.3f} d", "cos2", w_cos))

    def one(profile, width, r, fan, edge=None, band=1.0):
        c, _, cpu = _agreement_solve(paper, force, 2, r, "exact", edge, fan, band, load_width=width, profile=profile)
        return c, continuum_response(paper, c, xs), cpu

    print("   the band along the characteristics from the load refined alone (resolution 2; 'fan' x its "
          "default size); 'to previous': max |response - the previous row's| / its peak and where, 'total' the "
          "same in the norm of rtol")
    print(f"{'load':>20} {'fan':>6} {'dofs':>8} {'Newton':>6} {'cpu s':>6} {'centre/peak':>11} {'to previous':>11} "
          f"{'at x/h':>6} {'total':>8}")
    for name, profile, width in loads:
        prev = None
        for fan in (1.0, 0.5, 0.25, 0.125):
            c, R, cpu = one(profile, width, 2.0, fan)
            tail = "" if prev is None else (f"{np.abs(R - prev).max() / R.max():11.2e} "
                                            f"{abs(xs[np.argmax(np.abs(R - prev))]) / h:6.3f} "
                                            f"{np.abs(R - prev).max() / total(R):8.2e}")
            print(f"{name:>20} {fan:6g} {c.info['n_dofs']:8d} {c.info['newton']['iterations']:6d} {cpu:6.1f} "
                  f"{peak_stats(xs, R, h)[1]:11.4f} {tail}")
            prev = R
    name, profile, width = loads[1]
    ref, Rref, cpu_ref = one(profile, width, 4.0, 0.125)
    print(f"\n   the smooth load under mesh refinement (its band at a quarter of the default) against resolution 4 "
          f"with the band at an eighth ({ref.info['n_dofs']} unknowns, {cpu_ref:.0f} s cpu, centre/peak "
          f"{peak_stats(xs, Rref, h)[1]:.4f})")
    print(f"{'load':>20} {'res':>4} {'dofs':>8} {'Newton':>6} {'cpu s':>6} {'centre/peak':>11} {'to reference':>12} "
          f"{'at x/h':>6} {'total':>8}")
    for r in (1.0, 1.5, 2.0, 3.0):
        c, R, cpu = one(profile, width, r, 0.25)
        d = np.abs(R - Rref)
        print(f"{name:>20} {r:4g} {c.info['n_dofs']:8d} {c.info['newton']['iterations']:6d} {cpu:6.1f} "
              f"{peak_stats(xs, R, h)[1]:11.4f} {d.max() / Rref.max():12.2e} {abs(xs[np.argmax(d)]) / h:6.3f} "
              f"{d.max() / total(Rref):8.2e}")
    # the foot: the wedge mesh (the edge of the open wedge from an exact solve at resolution 1, its
    # cost given apart) with the bands refined, against the reference above and a finer one
    ref6, Rref6, cpu6 = one(profile, width, 6.0, 0.125)
    (first, _, cpu_first) = _timed(lambda: solve_once(paper, force, 2, 1.0, one_sided_options={
        "intorder": "exact", "load_width": width, "load_profile": profile}))
    edge = one_sided.wedge_edge(first)
    def on_wedge(r, band, fan):
        return one(profile, width, r, fan, edge, band)

    # references of both families: graded (above) and wedge, at resolutions 4 and 6
    refs = {"graded r4": Rref, "graded r6": Rref6}
    for r in (4.0, 6.0):
        c, R, cpu = on_wedge(r, 0.5, 0.125)
        refs[f"wedge r{r:g}"] = R
        print(f"   reference: wedge mesh, resolution {r:g}, edge band x0.5, characteristic band x0.125: "
              f"{c.info['n_dofs']} unknowns, {cpu:.0f} s cpu, centre/peak {peak_stats(xs, R, h)[1]:.4f}")
    names = list(refs)
    pairs = [(a, b, np.abs(refs[a] - refs[b])) for i, a in enumerate(names) for b in names[i + 1:]]
    a, b, d = max(pairs, key=lambda t: t[2].max())
    print(f"\n   the smooth load's foot: the wedge mesh (edge from an exact solve at resolution 1, {cpu_first:.1f} s cpu, "
          f"not in 'cpu s') with its band along the edge ('band' x mesh='wedge''s) and along the characteristics "
          f"(a quarter) refined, against four references (graded and wedge meshes at resolutions 4 and 6, "
          f"{ref6.info['n_dofs']} graded unknowns at 6, {cpu6:.0f} s cpu); the references are at most "
          f"{d.max() / total(Rref6):.2e} apart (norm of rtol; {a} and {b}, at x/h {abs(xs[np.argmax(d)]) / h:.3f})")
    print(f"{'load':>20} {'res':>4} {'band':>5} {'dofs':>8} {'Newton':>6} {'cpu s':>6} {'centre/peak':>11} "
          + "".join(f"{'to ' + n:>15}" for n in names) + f" {'farthest at x/h':>15}")
    for r, band in ((1.0, 1.0), (1.0, 0.5), (1.5, 0.5), (2.0, 0.5)):
        c, R, cpu = on_wedge(r, band, 0.25)
        ds = [np.abs(R - v) for v in refs.values()]
        far = max(ds, key=lambda t: t.max())
        print(f"{name:>20} {r:4g} {band:5g} {c.info['n_dofs']:8d} {c.info['newton']['iterations']:6d} {cpu:6.1f} "
              f"{peak_stats(xs, R, h)[1]:11.4f} " + "".join(f"{x.max() / total(Rref6):15.2e}" for x in ds)
              + f" {abs(xs[np.argmax(far)]) / h:15.3f}")

#: section 12's references of the smooth load: (label, mesh, resolution); "graded": the graded
#: mesh with its characteristic band at an eighth; "wedge": also refined along the edge of a
#: mesh="wedge" solve at TARGET_EDGE_RES (half mesh="wedge"'s first band), every one P2 exact
TARGET_REFS = (("graded r6", "graded", 6.0), ("wedge r6", "wedge", 6.0), ("wedge r8", "wedge", 8.0),
               ("wedge r10", "wedge", 10.0))
TARGET_REFS_QUICK = (("graded r2", "graded", 2.0), ("wedge r2", "wedge", 2.0), ("wedge r3", "wedge", 3.0))
TARGET_EDGE_RES = 3.0
#: the resolutions of mesh="wedge" timed against them, and the solve's other knobs
TARGET_RES = (0.5, 0.75, 1.0, 1.5)
TARGET_SOLVE = {"mesh": "wedge", "intorder": "exact", "load_profile": "cos2"}

def target_study(out, quick=False, references=None):
    """Section 12, ``--target`` (see the module docstring); ``references``: a ``.npz`` file the
    references' floor responses are read from if it exists, else written to (so that the
    solves can be timed again without the references' 20 minutes)."""
    import tempfile

    from continuum.load import COS2_LOAD_WIDTH

    print("12. the issue's target with the smooth load: paper's case, cos^2 over "
          f"{COS2_LOAD_WIDTH:.3f} d (the uniform load's second moment), P2 exact, mesh='wedge'")
    _machine_line()
    h, paper, force = _paper_case()
    xs = np.linspace(-40.0, 40.0, 16001)
    w = COS2_LOAD_WIDTH
    opts = {"intorder": "exact", "load_profile": "cos2", "load_width": w}
    edge_res = 1.0 if quick else TARGET_EDGE_RES
    refs = {}
    first, _, cpu_first = _timed(solve_once, paper, force, 2, edge_res, family="wedge", one_sided_options=opts)
    edge = one_sided.wedge_edge(first)
    print(f"   the references' edge: mesh='wedge' at resolution {edge_res:g} ({first.info['n_dofs']} unknowns, "
          f"{cpu_first:.0f} s cpu), foot at |x|/h {-edge[-1][0] / h:.4f}")
    # why mesh="wedge" has stages: where each pass puts the edge near the floor
    print("   the edge near the floor (wedge_edge's lowest layers, z/h "
          + ", ".join(f"{z / h:.3f}" for _, z in edge[-4:-1]) + ") found by each pass, |x|/h minus the references' edge's:")
    for label, fam, r in (("graded, res 0.5", "graded", 0.5), ("graded, res 1", "graded", 1.0),
                          ("graded, res 2", "graded", 2.0), ("mesh='wedge', res 0.75", "wedge", 0.75),
                          ("mesh='wedge', res 1", "wedge", 1.0)):
        e, _, cpu_e = _timed(solve_once, paper, force, 2, r, family=fam, one_sided_options=opts)
        low = one_sided.wedge_edge(e)[-4:-1]
        print(f"{label:>26}: " + ", ".join(f"{(b[0] - a[0]) / h:+.4f}" for a, b in zip(low, edge[-4:-1]))
              + f"  ({cpu_e:.1f} s cpu)")
    if references and os.path.exists(references):
        with np.load(references) as z:
            refs = {str(k): z[k] for k in z.files}
        print(f"   the references read from {references} (computed by an earlier run of this section): {', '.join(refs)}")
    for label, kind, r in () if refs else TARGET_REFS_QUICK if quick else TARGET_REFS:
        spec = (mesh_spec(paper, r, load_width=w, fan_scale=0.125) if kind == "graded" else
                mesh_spec(paper, r, load_width=w, band=edge, band_scale=0.5, fan_scale=0.125))
        c, wall, cpu = _timed(lambda spec=spec: _on_mesh(paper, force, slab_mesh(spec), intorder="exact",
                                                         load_width=w, load_profile="cos2"))
        refs[label] = continuum_response(paper, c, xs)
        print(f"   reference {label:>10}: {c.info['n_dofs']:8d} unknowns, {c.info['newton']['iterations']:3d} Newton, "
              f"{cpu:6.0f} s cpu, centre/peak {peak_stats(xs, refs[label], h)[1]:.4f}")
        del c
    if references and not os.path.exists(references):
        np.savez(references, **refs)
    mean = np.mean(list(refs.values()), axis=0)
    total = (mean + paper.gravity * h).max()  # the peak of the total floor stress: the norm of rtol
    names = list(refs)
    print("\n   the references apart (max |difference| / peak of the total floor stress, and where, x/h)")
    print(f"{'':>12}" + "".join(f"{n:>18}" for n in names) + f"{'mean':>18}")
    for a in names:
        cells = []
        for b in names + ["mean"]:
            d = np.abs(refs[a] - (mean if b == "mean" else refs[b]))
            cells.append("" if a == b else f"{d.max() / total:.2e} @{abs(xs[np.argmax(d)]) / h:.3f}")
        print(f"{a:>12}" + "".join(f"{c:>18}" for c in cells))
    unc = max(np.abs(v - mean).max() for v in refs.values()) / total
    print(f"   their mean is the reference below; every one is within {unc:.2e} of it (its uncertainty, 'ref. unc.')")

    print("\n   mesh='wedge' (a graded pass at a quarter of the resolution, then the stages of "
          f"continuum.one_sided.WEDGE_STAGES = {one_sided.WEDGE_STAGES}), each in a fresh process after a warm-up; "
          "threads '1': OMP_NUM_THREADS=1, 'auto': PARDISO's thread policy (both cores where one is free)")
    print(f"{'res':>5} {'threads':>7} {'dofs':>8} {'stage dofs':>20} {'Newton':>14} {'wall s':>7} {'cpu s':>7} "
          f"{'to mean':>9} {'at x/h':>6} {'+ ref. unc.':>11} " + "".join(f"{'to ' + n:>14}" for n in names))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in TARGET_RES[:2] if quick else TARGET_RES:
            for threads in ("1", "auto"):
                info, f = _speed_child(os.path.dirname(_HERE), r, os.path.join(tmp, "r.npy"), TARGET_SOLVE, threads)
                R = -f - paper.gravity * h
                d = np.abs(R - mean)
                bound = d.max() / total + unc
                rows.append((r, threads, info, bound, R))
                print(f"{r:5g} {threads:>7} {info['dofs']:8d} {info['stage_dofs']!s:>20} {info['stages']!s:>14} "
                      f"{info['wall']:7.2f} {info['cpu']:7.2f} {d.max() / total:9.2e} {abs(xs[np.argmax(d)]) / h:6.3f} "
                      f"{bound:11.2e} " + "".join(f"{np.abs(R - v).max() / total:14.2e}" for v in refs.values()))
    ok = [(info["wall"], r, threads, bound) for r, threads, info, bound, _ in rows if bound <= 1e-3]
    if ok:
        wall, r, threads, bound = min(ok)
        verdict = (f"{'met' if wall <= 5.0 else 'NOT met'}: the fastest solve within 1e-3 of the references' mean "
                   f"with their uncertainty added is resolution {r:g}, threads {threads} ({bound:.2e}; {wall:.1f} s wall)")
    else:
        verdict = "NOT met: no solve of this run is within 1e-3 of the references' mean with their uncertainty added"
    print(f"   target of the issue (1e-3 of the peak, the norm of rtol, in <= 5 s) for the smooth load: {verdict}")

    fig, ax = plt.subplots(1, 3, figsize=(17, 4.6))
    shades = ("0.7", "0.55", "0.4", "0.25", "0.1")
    scale = h / force.magnitude
    ax[0].plot(xs / h, mean * scale, "-", color="0.6", lw=2.5, label="the references' mean")
    cand = [row for row in rows if row[1] == "1"]
    for r, _, info, _, R in cand:
        if r == 0.75:
            ax[0].plot(xs / h, R * scale, "--", color="k", lw=1.0, label=f"mesh='wedge', resolution {r:g}")
    for (name, v), sh in zip(refs.items(), shades):
        ax[1].plot(xs / h, (v - mean) / total, "-", color=sh, lw=0.9, label=name)
    ax[1].axhline(0.0, color="k", lw=0.5)
    for (r, _, info, _, R), st in zip(cand, ("--", "-.", ":", "-")):
        ax[2].semilogy(xs / h, np.maximum(np.abs(R - mean) / total, 1e-7), st, color="k", lw=0.8,
                       label=f"resolution {r:g} ({info['dofs']} unknowns, {info['wall']:.1f} s)")
    ax[2].axhline(unc, color="0.5", lw=1.2, label="the references' spread about their mean")
    ax[2].axhline(1e-3, color="k", lw=0.6, ls=(0, (1, 3)), label="the target, 1e-3")
    ax[0].set_xlim(0.0, 1.0)
    ax[0].set_xlabel("x / h")
    ax[0].set_ylabel("floor response  -Δσ_zz h / F  (per unit length)")
    ax[0].set_title("paper's case, cos² load over 1.597 d")
    ax[1].set_xlim(0.0, 1.0)
    ax[1].set_xlabel("x / h")
    ax[1].set_ylabel("(reference - mean) / peak of the total floor stress")
    ax[1].set_title("the references about their mean")
    ax[2].set_xlim(0.0, 1.0)
    ax[2].set_ylim(1e-6, 1e-2)
    ax[2].set_xlabel("x / h")
    ax[2].set_ylabel("|floor stress - mean| / peak of the total floor stress")
    ax[2].set_title("mesh='wedge' against the mean (norm of rtol)")
    for a in ax:
        a.legend(fontsize=7)
    fig.tight_layout()
    print("   figure:", ", ".join(save_figure(fig, out, "one_sided_target")))


def oblique_study():
    """Section 13, ``--oblique`` (see the module docstring)."""
    print("13. the one-sided continuum under an oblique force: 10 rows of the paper's geometry, F / (g h^2) as "
          "the paper's, load over d, P2, graded meshes")
    _machine_line()
    rows = 10
    h = (rows - 1) * ROW
    sl = Slab(width=float(round(80.0 / (29 * ROW) * h)), height=h, material=Material.lattice(1.0, 1.0, one_sided=True),
              gravity=1.0 / ROW)
    F = 150.0 * ((rows - 1) / 29) ** 2
    xs = np.linspace(-sl.width / 2, sl.width / 2, 2001)
    print("   'change': max |floor response - the previous level's| / its peak; u: the displacement at the top "
          "centre (a node of the top surface, whose families sit at zero strain: it may float) and d/2 below it")
    print(f"{'angle':>5} {'res':>5} {'dofs':>7} {'Newton':>6} {'energy':>10} {'change':>9} {'u at (0, h)':>20} "
          f"{'u at (0, h - d/2)':>20}")
    import warnings

    for ang in (90.0, 75.0, 65.0):
        prev = None
        for r in (0.25, 0.5, 1.0, 2.0):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", one_sided.ObliqueLoadWarning)
                    s = solve(sl, PointForce(F, ang), order=2, resolution=r)
            except OneSidedConvergenceError as e:
                print(f"{ang:5g} {r:5g}  refused: {str(e)[:110]}")
                continue
            R = -s.floor_stress(xs) - sl.gravity * h
            u0, u1 = s.displacement([[0.0, h], [0.0, h - 0.5]])
            change = f"{np.abs(R - prev).max() / np.abs(R).max():9.2e}" if prev is not None else f"{'':>9}"
            print(f"{ang:5g} {r:5g} {s.info['n_dofs']:7d} {s.info['newton']['iterations']:6d} "
                  f"{s.info['newton']['energy'][-1]:10.2f} {change} ({u0[0]:8.2f},{u0[1]:8.2f}) ({u1[0]:8.2f},{u1[1]:8.2f})")
            prev = R


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="one-sided-continuum", help="folder of the figure")
    ap.add_argument("--bench", action="store_true", help="also the cost and accuracy table (section 3)")
    ap.add_argument("--sweep", action="store_true", help="also the robustness sweep (section 4)")
    ap.add_argument("--quick", action="store_true", help="fewer forces and sizes")
    ap.add_argument("--aligned", action="store_true", help="section 5 alone (aligned meshes)")
    ap.add_argument("--width", action="store_true", help="section 6 alone (the load's width)")
    ap.add_argument("--resolution", type=float, default=RESOLUTION,
                    help="mesh resolution of the continuum in sections 1-2 (default 0.5)")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.1f} (1 min) at the start")

    rows, columns = 30, 81
    h = (rows - 1) * ROW
    width = columns - 1.0
    fig, ax = plt.subplots(1, 4, figsize=(21, 4.6))

    print(f"1. the paper's case, 30 rows x 81 columns: sweep of F/weight (continuum: P2, resolution {args.resolution:g})")
    print(f"{'F/weight':>9} {'peak x/h net':>13} {'cont':>7} {'centre/peak net':>16} {'cont':>7} "
          f"{'open |x|/h at floor net':>24} {'cont':>7} {'horiz. state agree':>19} {'L2 dist':>8} "
          f"{'t net s':>8} {'t cont s':>9} {'Newton it':>9}")
    forces = (50.0, 150.0, 450.0) if args.quick else (15.0, 50.0, 150.0, 450.0, 1500.0)
    shades = dict(zip(forces, ("0.75", "0.6", "0.0", "0.35", "0.2")))
    paper = None
    for F in forces:
        net, s, x, r, tn = network_case(rows, columns, F)
        sl, c, tc = continuum_case(net, F, args.resolution)
        rc = continuum_response(sl, c, x)
        pn, cn = peak_stats(x, r, h)
        pc, cc = peak_stats(x, rc, h)
        agree, nb = agreement(net, s, c)
        dist = float(np.linalg.norm(r - rc) / np.linalg.norm(rc))
        print(f"{F:9.0f} {pn:13.3f} {pc:7.3f} {cn:16.3f} {cc:7.3f} {open_halfwidth_network(net, s, h):24.3f} "
              f"{open_halfwidth_continuum(c, h):7.3f} {agree:19.3f} {dist:8.3f} {tn:8.2f} {tc:9.2f} "
              f"{c.info['newton']['iterations']:9d}")
        xx = np.linspace(-width / 2, width / 2, 801)
        if F in (50.0, 150.0, 450.0):
            ax[1].plot(x / h, r * h / F, "o", ms=2.5, color=shades[F], mfc="none", label=f"network, F = {F:g} w")
            ax[1].plot(xx / h, continuum_response(sl, c, xx) * h / F, "-", color=shades[F],
                       label=f"continuum, F = {F:g} w")
        if F == 150.0:
            paper = (net, s, sl, c)

    print("\n2. growing networks at the paper's F/(weight h^2) and L/h")
    net, s, sl, c = paper
    print("   (the load of every continuum is spread over one lattice spacing d, so each size has its own continuum, "
          "its load w = d/h of the height: 'own' is the distance to it, 'paper-size' to the 30-row continuum "
          "scaled to the size)")
    print(f"{'rows':>5} {'columns':>8} {'h':>7} {'F/weight':>9} {'peak x/h':>9} {'centre/peak':>12} "
          f"{'L2 dist, own continuum':>23} {'max/peak':>9} {'cont. centre/peak':>18} {'paper-size':>11} "
          f"{'t net s':>8} {'t cont s':>9}")
    sizes, dists, own = [], [], []
    xx = np.linspace(-width / 2, width / 2, 801)
    ax[0].plot(xx / h, continuum_response(sl, c, xx) * h / 150.0, "-", color="k", lw=1.5,
               label="continuum, 30 rows (load over d)")
    grow = (8, 16, 32, 64) if args.quick else (8, 16, 32, 64, 128)
    shades_g = dict(zip(grow, ("0.8", "0.65", "0.5", "0.35", "0.2")))
    for rws in grow:
        hh = (rws - 1) * ROW
        cols = int(round(width / h * hh)) + 1
        F = 150.0 * (hh / h) ** 2
        netk, sk, x, r, tn = network_case(rws, cols, F)
        d = response_l2(x, r, sl, c, scale_x=h / hh, scale_r=(F / 150.0) * (h / hh))
        slk, ck, tck = continuum_case(netk, F, args.resolution)
        rck = continuum_response(slk, ck, x)
        dk = float(np.linalg.norm(r - rck) / np.linalg.norm(rck))
        _, cpk = peak_stats(x, rck, hh)
        pk, cp = peak_stats(x, r, hh)
        sizes.append(hh)
        dists.append(d)
        own.append(dk)
        print(f"{rws:5d} {cols:8d} {hh:7.2f} {F:9.1f} {pk:9.3f} {cp:12.3f} {dk:23.3f} "
              f"{np.abs(r - rck).max() / rck.max():9.3f} {cpk:18.3f} {d:11.3f} {tn:8.2f} {tck:9.2f}")
        ax[0].plot(x / hh, r * hh / F, "o-", ms=2, lw=0.6, color=shades_g[rws], label=f"network {rws} rows")
    slope = np.polyfit(np.log(sizes), np.log(own), 1)[0]
    print(f"fitted distance of the response to its own continuum ~ h^{slope:.2f}; to the paper-size one "
          f"~ h^{np.polyfit(np.log(sizes), np.log(dists), 1)[0]:.2f}")

    # the one measure, through the one pipeline: compare.crossover with one-sided springs
    weight = (1.0 / ROW) * h * h / 150.0  # g h^2 / F of the paper's case
    print(f"\n   compare.crossover.run(one_sided=True, weight={weight:.3f}, continuum='fe'): err_floor and err_cg "
          "of the total floor stress (weight included)")
    cr = crossover.run(rows=grow, aspect=width / h, continuum="fe", one_sided=True, weight=weight, bulk=False,
                       progress=False)
    print(f"{'rows':>5} {'h':>7} {'err_floor':>10} {'err_cg':>8} {'t micro':>8} {'t cont':>7}")
    for row in cr.table:
        print(f"{row['rows']:5d} {row['h']:7.2f} {row['err_floor']:10.4f} {row['err_cg']:8.4f} {row['t_micro']:8.2f} "
              f"{row['t_continuum']:7.2f}")
    for m in ("err_floor", "err_cg"):
        f = cr.fit.get(m)
        if f:
            print(f"   {m} ~ h^{f['exponent']:.2f} +- {f['exponent_stderr']:.2f}")
    hs = np.array([t["h"] for t in cr.table])
    ax[3].loglog(sizes, own, "o-", color="k", label="floor response, L2, to its own continuum (load width d)")
    ax[3].loglog(sizes, dists, "^:", color="0.3", label="floor response, L2, to the 30-row continuum")
    ax[3].loglog(hs, [t["err_floor"] for t in cr.table], "s--", color="0.5", label="err_floor (total, weight incl.)")
    ax[3].set_xlabel("h / d")
    ax[3].set_ylabel("relative distance network - continuum")
    ax[3].set_title("one-sided networks to the one-sided continuum")
    ax[3].legend(fontsize=7, loc="center left")

    # open regions of the horizontal family, paper case
    mid = net.positions[net.bonds].mean(axis=1)
    x0 = net.positions[net.load_particle, 0]
    ob = (net.family == 0) & s.open_bonds
    p, _ = c.open_region("horizontal")
    ax[2].plot(p[:, 0] / h, p[:, 1] / h, ".", ms=1, color="0.6", label="continuum: horizontal family open")
    ax[2].plot((mid[ob, 0] - x0) / h, (mid[ob, 1] - 0.5) / h, "s", ms=2.5, mfc="none", color="k",
               label="network: horizontal bond open")
    ax[2].set_xlim(-1.6, 1.6)
    ax[2].set_ylim(0.0, 1.15)
    ax[2].set_xlabel("x / h")
    ax[2].set_ylabel("z / h")
    ax[2].set_title("open horizontal bonds, 30 x 81, F = 150 w")
    ax[2].legend(fontsize=7, loc="upper right")
    for a, title in ((ax[0], "growing networks, F/(w h^2) fixed"), (ax[1], "30 x 81: sweep of F/weight")):
        a.set_xlabel("x / h")
        a.set_ylabel("floor response  -Δσ_zz h / F  (per unit length)")
        a.set_xlim(-1.5, 1.5)
        a.set_title(title)
        a.legend(fontsize=7)
    paths = save_figure(fig, args.out, "one_sided_floor_response")
    print("figure:", ", ".join(paths))

    if args.bench:
        bench(paper[0], h, width, args.quick)
    if args.sweep:
        sweep(args.quick)


if __name__ == "__main__":
    if "--wedge" in sys.argv[1:]:
        with results.record("one_sided_wedge"):
            _out = sys.argv[sys.argv.index("--out") + 1] if "--out" in sys.argv[1:] else "one-sided-continuum"
            wedge_study(_out, "--quick" in sys.argv[1:])
    elif "--speed" in sys.argv[1:]:
        with results.record("one_sided_speed"):
            _sp = argparse.ArgumentParser()
            _sp.add_argument("--speed", action="store_true")
            _sp.add_argument("--versus", default=None, help="a checkout to time side by side")
            _sp.add_argument("--speed-res", default="1,2,3", help="resolutions, comma-separated")
            _a = _sp.parse_args(sys.argv[1:])
            speed_study(_a.versus, tuple(float(v) for v in _a.speed_res.split(",")))
    elif "--fitted" in sys.argv[1:]:
        with results.record("one_sided_fitted"):
            _out = sys.argv[sys.argv.index("--out") + 1] if "--out" in sys.argv[1:] else "one-sided-continuum"
            fitted_study(_out, "--quick" in sys.argv[1:])
    elif "--load-size" in sys.argv[1:]:
        with results.record("one_sided_load_size"):
            load_size_study()
    elif "--oblique" in sys.argv[1:]:
        with results.record("one_sided_oblique"):
            oblique_study()
    elif "--target" in sys.argv[1:]:
        with results.record("one_sided_target"):
            _out = sys.argv[sys.argv.index("--out") + 1] if "--out" in sys.argv[1:] else "one-sided-continuum"
            _refs = sys.argv[sys.argv.index("--references") + 1] if "--references" in sys.argv[1:] else None
            target_study(_out, "--quick" in sys.argv[1:], _refs)
    elif "--smooth" in sys.argv[1:]:
        with results.record("one_sided_agreement"):
            smooth_load_study()
    elif "--agreement" in sys.argv[1:]:
        with results.record("one_sided_agreement"):
            _out = sys.argv[sys.argv.index("--out") + 1] if "--out" in sys.argv[1:] else "one-sided-continuum"
            agreement_study(_out, "--quick" in sys.argv[1:], "--fine" in sys.argv[1:] or "--finest" in sys.argv[1:],
                            "--finest" in sys.argv[1:])
    elif "--width" in sys.argv[1:]:
        with results.record("one_sided_width"):
            width_study("--quick" in sys.argv[1:])
    elif "--aligned" in sys.argv[1:]:
        with results.record("one_sided_aligned"):
            aligned_study("--quick" in sys.argv[1:])
    else:
        with results.record("one_sided_continuum"):
            main()
