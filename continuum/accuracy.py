"""The accuracy knob: refine until an error estimate of the floor stress meets ``rtol``.

What ``rtol`` controls (the *floor-stress norm*): the maximum of ``|sigma_zz error|`` over the
whole floor ``|x| <= x_max``, relative to the peak ``|sigma_zz|`` there.  With roller walls
``x_max = L/2``.  With clamped or free walls the norm stops :data:`WALL_MARGIN` ``* h`` (at
most ``L/4``) short of each wall: the wall meets the floor (or the slab/substrate interface) in
a corner where, depending on the pair of conditions, the stress is singular (clamped wall on a
Winkler floor or on a substrate of another material, free wall on a rigid floor or a
substrate) and no mesh makes the pointwise stress converge there.  Every corner a clamped or
free wall makes (with the floor, the free top and a substrate's base) is graded
(:mod:`continuum.resolution`), so that its singularity does not slow the convergence
elsewhere.

*Dense sampling.*  The maximum is taken over :func:`dense_floor_x`: on every interval between
consecutive floor nodes of the meshes compared, its ends and ``2 order + 1`` interior points
(the floor traces are polynomials of degree ``order`` on each floor edge), plus a uniform grid:
the sampled maximum is the maximum of the piecewise polynomials to a fraction of a percent.

*The estimate: measured one order up.*  Each level ``(order k, resolution r)`` is checked
against the same slab solved at order ``k + 1`` on the same mesh (:func:`companion`; P4, the
highest order there is, against P4 at ``2 r``): the estimate is the maximum difference of the
two floor stresses on the dense points, relative to the peak.  The check is much more accurate
than the level (P4 against P3, measured against the series: 7-40 times smaller errors from
resolution 0.34 on, 1-20 times at 0.15), so the estimate is the level's true error within the
check's error, and stays within a factor 2 on pre-asymptotic coarse meshes, where a
three-level Richardson estimate with its observed order was off by factors 0.3 to 30.  The returned solution is the level
itself (order ``k``), the check only measures it.

*Refinement.*  While the estimate exceeds ``rtol`` the resolution is raised by the factor
``1.15 (estimate / rtol)**(1/p)`` (between :data:`RATIO` and 4), with ``p`` the order
*observed* between the last two levels (``estimate ~ r**-p``; the nominal :data:`ORDER` for
the first step).  Each level is recorded in ``sol.info["levels"]``: resolution, unknowns,
seconds, estimate, the check's order/resolution/unknowns/seconds and, from the second level
on, the observed order.

*Order and start.*  Without ``order``, :func:`auto_order` picks the element order for
``rtol``, and the first level's resolution is the one the error model ``ERROR_AT_1[order] *
r**-ORDER[order]`` predicts to meet ``rtol``, but not below :data:`MIN_RESOLUTION`, so that a
loose tolerance starts on a coarser mesh than a tight one.

*Progress.*  Each level is logged (``logging.getLogger("continuum.accuracy")``, level INFO):
the ``slab`` command prints these lines on stderr (unless ``--quiet``).

Work budget: no level, and no check, is solved with more than ``max_dofs`` displacement
unknowns (predicted from the mesh before assembling, default :data:`MAX_DOFS`), nor beyond :data:`MAX_LEVELS`
levels or :data:`MAX_RESOLUTION`.  When the budget stops the refinement first, the best
(finest) solution is returned with a :class:`ToleranceNotReachedWarning` stating the estimate
reached.
"""

from __future__ import annotations

import logging
import time
import warnings

import numpy as np

from core.diagnostics import AccuracyWarning
from meshes import MeshSpec, slab_mesh

from .resolution import mesh_spec
from .single import solve_once

log = logging.getLogger(__name__)

#: nominal asymptotic order of the floor-stress error in the resolution (uniform scaling); it
#: only predicts the starting mesh: the estimate uses the order observed on the levels
ORDER = {1: 1.0, 2: 2.0, 3: 3.0, 4: 3.0}
#: error at resolution 1 relative to the peak, roughly (sets the starting resolution)
ERROR_AT_1 = {1: 1e-2, 2: 1e-3, 3: 1e-4, 4: 2e-5}
#: the order chosen when only ``rtol`` is given, by the tightest rtol it serves (see auto_order)
AUTO_ORDERS = ((3e-5, 3), (0.0, 4))
#: the order of a solve given neither ``order`` nor ``rtol`` (at resolution 1: within 1e-3 of the peak
#: for every material of benchmarks/fe_knob.py, where P2 is not for anisotropic lattices)
DEFAULT_ORDER = 3
#: the default order of an rtol solve of intermediate tolerance (kept for callers of the name)
AUTO_ORDER = 3
#: smallest resolution step between levels
RATIO = 1.5
#: lowest order a refinement step assumes (a smaller observed one would make a giant step)
P_MIN = 0.5
#: most levels of one rtol solve
MAX_LEVELS = 8
#: coarsest starting level per order
MIN_RESOLUTION = {1: 0.25, 2: 0.15, 3: 0.15, 4: 0.25}
#: resolution beyond which the solver stops refining (memory / time)
MAX_RESOLUTION = 64.0
#: points of the uniform grid added to the dense floor sampling
UNIFORM_POINTS = 2001

#: distance (in units of the slab height h) kept from clamped or free walls by the floor-stress norm
WALL_MARGIN = 0.2
#: default work budget: most unknowns of one level (the time per level is in the output of
#: benchmarks/fe_knob.py; the levels before the last add about as much again)
MAX_DOFS = 250_000


class ToleranceNotReachedWarning(AccuracyWarning, RuntimeWarning):
    """``solve(..., rtol=...)`` stopped refining (at ``max_dofs``, :data:`MAX_LEVELS` or
    :data:`MAX_RESOLUTION`) before its error estimate met ``rtol``; the message states the
    estimate reached, which is also ``sol.error_estimate``."""


def auto_order(rtol: float) -> int:
    """The element order an ``rtol`` solve uses when none is given (the cheapest measured by
    ``benchmarks/fe_knob.py``: P2 down to 3e-3, P3 down to 3e-5, P4 below)."""
    for tightest, k in AUTO_ORDERS:
        if rtol >= tightest:
            return k
    return AUTO_ORDERS[-1][1]  # pragma: no cover - the last entry serves every rtol


def wall_margin(slab) -> float:
    """Distance from each wall of the floor points the norm leaves out (0 for roller walls)."""
    if slab.walls == "roller":
        return 0.0
    return min(WALL_MARGIN * slab.height, 0.25 * slab.width)


def x_max(slab) -> float:
    """Half-width of the floor the norm covers."""
    return slab.width / 2 - wall_margin(slab)


def floor_nodes_x(mesh) -> np.ndarray:
    """Sorted ``x`` of the floor nodes of a mesh."""
    e = mesh.boundaries["floor"]
    return np.unique(mesh.points[e.ravel(), 0])


def dense_floor_x(slab, *solutions, order: int = 4, uniform: int = UNIFORM_POINTS) -> np.ndarray:
    """Floor points (sorted, ``|x| <= x_max(slab)``) on which the maximum of the floor-stress
    norm is taken: the union of the floor nodes of the ``solutions``' meshes, ``2 order + 1``
    interior points on every interval between consecutive ones, and ``uniform`` equispaced
    points.  ``order``: the highest element order among them (the traces are polynomials of that
    degree on each floor edge).  Without solutions: the uniform grid and ``x/h`` in {0, +-0.5, +-1}.
    """
    X, h = x_max(slab), slab.height
    parts = [np.linspace(-X, X, uniform), np.array([0.0, 0.5 * h, -0.5 * h, h, -h])]
    if solutions:
        nodes = np.unique(np.concatenate([floor_nodes_x(s.mesh) for s in solutions]))
        nodes = np.unique(np.concatenate([nodes, [-X, X]]))
        nodes = nodes[np.abs(nodes) <= X]
        t = np.linspace(0.0, 1.0, 2 * order + 3)[1:-1]
        a, b = nodes[:-1], nodes[1:]
        parts += [nodes, (a[:, None] + t[None, :] * (b - a)[:, None]).ravel()]
    x = np.unique(np.concatenate(parts))
    return x[np.abs(x) <= X]


def sample_x(slab) -> np.ndarray:
    """The mesh-independent part of the dense floor points (uniform grid and ``x/h`` in
    {0, +-0.5, +-1}): a fixed set on which solutions from different meshes can be compared."""
    return dense_floor_x(slab)


def norm_info(slab, n_points: int) -> dict:
    return {"norm": "max |sigma_zz(x, 0) error| over the floor |x| <= x_max, relative to the peak |sigma_zz| "
                    "there, sampled densely (continuum.accuracy.dense_floor_x: every floor node of the levels "
                    "compared, points between them, a uniform grid)",
            "x_max": float(x_max(slab)), "wall_margin": float(wall_margin(slab)), "n_points": int(n_points)}


def predicted_dofs(slab, order, resolution, knobs) -> int:
    """Displacement unknowns of the mesh at ``resolution`` (meshed, and so cached, not assembled).

    A planar triangulation with V nodes and F triangles has E = V + F - 1 edges, so a Pk
    displacement has ``2 (V + (k-1) E + F (k-1)(k-2)/2)`` unknowns (the pressure of a mixed
    formulation adds less than a third more).
    """
    spec = mesh_spec(slab, resolution, None, None, knobs.get("grading"), order=order)
    return _dofs(slab_mesh(spec), order)


def _dofs(mesh, k) -> int:
    V, F = len(mesh.points), mesh.n_elements
    E = V + F - 1
    return int(2 * (V + (k - 1) * E + F * (k - 1) * (k - 2) // 2))


def companion(order, resolution, spec_of):
    """How the error of a level ``(order, resolution)`` is measured: a much more accurate solve
    of the same slab, ``(order + 1, the same mesh)`` for orders 1-3 (the largest order there is,
    4, has no higher one: ``(4, twice the resolution)``).  ``spec_of(resolution)``: the level's
    mesh knobs ``(h_min, h_max, grading)``.  Returns ``(order, resolution, knobs)``."""
    if order < 4:
        h_min, h_max, grading = spec_of(resolution)
        return order + 1, resolution, {"h_min": h_min, "h_max": h_max, "grading": grading}
    return order, 2.0 * resolution, {}


def start_resolution(slab, order, rtol, resolution=None) -> float:
    """The first level's resolution: ``resolution`` if given, else the one the error model
    ``ERROR_AT_1[order] * r**-ORDER[order]`` predicts to meet ``rtol``, at least
    ``MIN_RESOLUTION[order]``."""
    if resolution is not None:
        r0 = resolution
    else:
        r0 = (ERROR_AT_1[order] / rtol) ** (1.0 / ORDER[order])
        r0 = max(r0, MIN_RESOLUTION[order])
    return min(r0, MAX_RESOLUTION)


def solve_to_tolerance(slab, force, order, rtol, resolution, knobs, max_dofs=MAX_DOFS, once=solve_once, fields=2):
    """Refine until the estimate meets ``rtol`` (module docstring).  ``once(slab, force, order,
    resolution, **knobs)`` solves one level (default :func:`continuum.single.solve_once`; the
    Cosserat slab passes its own, :func:`continuum.cosserat.solve_once`); ``fields``: scalar
    Pk fields per node of that solve (2 displacement components, 3 with a rotation), for the
    budget ``max_dofs`` on all of its unknowns."""
    t_start = time.perf_counter()
    r = start_resolution(slab, order, rtol, resolution)
    grading = knobs.get("grading")

    def spec_of(res):
        spec = mesh_spec(slab, res, None, None, grading, order=order)
        return spec.h_min, spec.h_max, spec.grading

    def companion_dofs(res):
        k, rc, kn = companion(order, res, spec_of)
        spec = mesh_spec(slab, rc, kn.get("h_min"), kn.get("h_max"), kn.get("grading", grading), order=k)
        return _dofs(slab_mesh(spec), k) * fields // 2

    # elements grow about as r**2 (spec.estimated_elements is an upper-ish count), and a Pk
    # mesh has about k**2 unknowns per triangle: cap r before meshing (MeshSpec refuses
    # meshes beyond its element limit, and gmsh would take minutes on them)
    kc, rc1, _ = companion(order, 1.0, spec_of)
    per_r2 = mesh_spec(slab, rc1, None, None, grading, order=kc).estimated_elements()
    r_cap = np.sqrt(min(6.0 * max_dofs / (fields * kc**2), 0.5 * MeshSpec.MAX_ELEMENTS) / per_r2)

    def within_budget(res):
        """The largest resolution <= res whose level and companion fit in max_dofs."""
        res = min(res, r_cap)
        for _ in range(8):
            n = companion_dofs(res)
            if n <= max_dofs:
                return res
            res *= 0.95 * np.sqrt(max_dofs / n)
        return res

    levels, budget_hit, est, p = [], False, np.inf, np.nan
    r_ok = within_budget(r)
    if r_ok < r:
        budget_hit, r = True, r_ok
    while True:
        sol = once(slab, force, order, r, **knobs)
        k, rc, kn = companion(order, r, spec_of)
        ref = once(slab, force, k, rc, **{**knobs, **kn})
        x = dense_floor_x(slab, sol, ref, order=k)
        s_ref = ref.floor_stress(x)
        est = float(np.max(np.abs(sol.floor_stress(x) - s_ref)) / np.max(np.abs(s_ref)))
        lv = {"resolution": float(r), "n_dofs": int(sol.info["n_dofs"]), "seconds": sol.info["timings"]["total"],
              "error_estimate": est, "estimator": {"order": k, "resolution": float(rc),
                                                   "n_dofs": int(ref.info["n_dofs"]),
                                                   "seconds": ref.info["timings"]["total"]},
              "n_points": int(len(x))}
        if levels:  # the order observed between this level and the last
            p = float(np.log(levels[-1]["error_estimate"] / est) / np.log(r / levels[-1]["resolution"]))
            lv["observed_order"] = p
        levels.append(lv)
        log.info("rtol %g, P%d level %d: resolution %.3g, %d unknowns, estimate %.2e%s (P%d check: %d unknowns), "
                 "%.2f s", rtol, order, len(levels), r, lv["n_dofs"], est,
                 "" if np.isnan(p) else f", observed order {p:.2f}", k, lv["estimator"]["n_dofs"],
                 lv["seconds"] + lv["estimator"]["seconds"])
        if est <= rtol or budget_hit or len(levels) >= MAX_LEVELS or r >= MAX_RESOLUTION:
            break
        # the step: the observed order once there are two levels (at least P_MIN), else the
        # nominal one, with a margin; between RATIO and 4
        q = ORDER[order] if np.isnan(p) else max(p, P_MIN)
        factor = min(4.0, max(RATIO, 1.15 * (est / rtol) ** (1.0 / q)))
        r_want = min(MAX_RESOLUTION, r * factor)
        r_next = within_budget(r_want)
        if r_next < r * 1.2:  # no meaningfully finer level fits: stop here
            budget_hit = True
            break
        budget_hit = r_next < r_want
        r = r_next
    if est > rtol:
        why = (f"the work budget max_dofs={max_dofs}" if budget_hit else
               f"{len(levels)} levels" if len(levels) >= MAX_LEVELS else f"the resolution limit {MAX_RESOLUTION:g}")
        warnings.warn(f"rtol={rtol:g} not reached within {why}: estimated floor-stress error {est:.3g} "
                      f"at resolution {r:.3g} ({sol.info['n_dofs']} unknowns); returning that solution",
                      ToleranceNotReachedWarning, stacklevel=3)
    total = time.perf_counter() - t_start
    log.info("rtol %g, P%d: %s after %d levels, estimate %.2e, %d unknowns, %.2f s in all", rtol, order,
             "met" if est <= rtol else "NOT met", len(levels), est, sol.info["n_dofs"], total)
    sol.error_estimate = est
    sol.info["levels"] = levels
    sol.info["rtol"] = rtol
    sol.info["rtol_met"] = bool(est <= rtol)
    sol.info["observed_order"] = None if np.isnan(p) else float(p)
    sol.info["max_dofs"] = int(max_dofs)
    sol.info["accuracy"] = norm_info(slab, levels[-1]["n_points"])
    sol.info["timings"]["total_all_levels"] = float(total)
    return sol
