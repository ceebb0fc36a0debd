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
against the same slab solved at order ``k + 1`` on the same mesh (:func:`companion`): the
estimate is the maximum difference of the two floor stresses on the dense points, relative to
the peak.  Where the check is much more accurate than the level it is the level's true error
within the check's error (``benchmarks/fe_knob.py`` prints estimate / true error for every
case of its matrix).  The returned solution is the level itself (order ``k``); the check only
measures it.

*The mesh: hp.*  An ``rtol`` level of order 5 or 6, and of order 3 unless the material's
response fan is narrower than :data:`HP_FAN_WIDTH` (then P3 is graded), uses the ``"hp"`` mesh family of
:mod:`continuum.resolution`: large elements away from the load, a few geometric layers at the
load, sizes proportional to the distance from every wall corner down to a tiny size, on which
the error falls exponentially with the order.  Orders 1 and 2 use the per-order
``"graded"`` family of the default solve.

*The error model* (:func:`predicted_error`: the one model of the solver's error, also used by
``slab.plan.choose_order``): on the hp family ``e(k, r) = HP_ERROR_AT_1[k] (w r)**-k``
(:data:`HP_ERROR_AT_1_MIXED` for the mixed formulation), with ``w`` the material's :func:`fan_factor` (1 unless its response fan is narrow); on the graded
family ``ERROR_AT_1[k] r**-ORDER[k]`` (:data:`NARROW_GRADED_P3` for P3 on a narrow fan).  The constants are rounded up from the worst case of
``benchmarks/fe_knob.py``'s matrix, so that a level predicted to meet ``rtol`` usually does.

*Levels.*  Without ``order`` the first level is the pair of an order of :func:`knob_orders`
(:data:`KNOB_ORDERS`) and a resolution predicted to meet ``rtol`` with the fewest unknowns solved (the level and
its check, :func:`plan_level`).  While the estimate exceeds ``rtol`` the model is recalibrated
by it (``e -> e * estimate / predicted``) and the next level is again the cheapest predicted to
meet ``rtol``: a higher order on the same mesh (p-refinement: when it is the last check's
order, that solve is reused and only its own check is new) or a finer mesh (h-refinement by a
factor between :data:`RATIO` and 4).  With ``order`` given only the mesh is refined.  P4 is not
a level of the automatic choice: P4 and P5 differ too little on one mesh for P5 to measure P4
(measured ratios of their errors 1.6 to 3), so P4 only checks P3.

Each level is recorded in ``sol.info["levels"]``: order, resolution, unknowns, seconds,
estimate, the check's order/resolution/unknowns/seconds and, from the second level at the same
order on, the order observed in the resolution (``estimate ~ r**-p``).

*Progress.*  Each level is logged (``logging.getLogger("continuum.accuracy")``, level INFO):
the ``slab`` command prints these lines on stderr (unless ``--quiet``).

Work budget: no level, and no check, is solved with more than ``max_dofs`` displacement
unknowns (predicted from the mesh before assembling, default :data:`MAX_DOFS`), nor beyond
:data:`MAX_LEVELS` levels or :data:`MAX_RESOLUTION`.  When the budget stops the refinement
first, the best (finest) solution is returned with a :class:`ToleranceNotReachedWarning`
stating the estimate reached.
"""

from __future__ import annotations

import functools
import logging
import time
import warnings

import numpy as np

from core.diagnostics import AccuracyWarning
from meshes import MeshSizeError, MeshSpec, slab_mesh

from . import budget, one_sided
from .fem import MAX_SOLVE_ORDER, wants_mixed
from .resolution import characteristic_roots, mesh_spec
from .single import solve_once

log = logging.getLogger(__name__)

#: the graded family (orders 1, 2 of an rtol solve; the default solve): the floor-stress error
#: at resolution 1 relative to the peak, roughly, and its nominal order in the resolution
ERROR_AT_1 = {1: 1e-2, 2: 1e-3, 3: 1e-4, 4: 2e-5}
ORDER = {1: 1.0, 2: 2.0, 3: 3.0, 4: 3.0}
#: the graded family's P3 for a fan narrower than HP_FAN_WIDTH (K1/K2 = 0.01): error at
#: resolution 1 and order in the resolution, measured (L = 4h and 8h, P3 checked by P4) 9e-4 to
#: 1.3e-3 at resolution 0.5, 3e-4 to 5e-4 at 1, 2e-4 to 3e-4 at 2: the fan, not the load,
#: limits it, and the hp family's P5 and P6 take over below about 1e-3
NARROW_GRADED_P3 = (8e-4, 0.7)
#: and its coarsest level (below it the error grows much faster than the model: 2e-2 at 0.15)
NARROW_GRADED_MIN_RESOLUTION = 0.4
#: the hp family (orders 3 to 6): the error at resolution 1 relative to the peak, the worst over
#: the wide-fan materials of benchmarks/fe_knob.py rounded up, with the displacement formulation
#: (measured: the P(k+1) estimate times ``(w r)**k`` at resolutions 0.7, 1 and 1.5, every case of
#: the matrix: P3 up to 5.5e-3, P5 1.0e-4, P6 7.5e-6; the narrow fans' errors on the hp mesh
#: with its band as wide as the fan: :data:`FAN_POWER`); it falls as ``(w r)**-order``
HP_ERROR_AT_1 = {3: 7e-3, 4: 1.2e-3, 5: 1.2e-4, 6: 1e-5}
#: the same for the mixed (u-p) formulation, nearly incompressible slabs (nu = 0.49: P3 up to
#: 5.5e-3, P6 2.0e-5 with roller walls, 3.9e-5 with free walls on a rigid floor)
HP_ERROR_AT_1_MIXED = {3: 7e-3, 4: 1.2e-3, 5: 1.2e-4, 6: 4e-5}
#: the orders an rtol solve without ``order`` chooses from (P4 only checks P3: see the docstring)
KNOB_ORDERS = (3, 5, 6)
#: a Cosserat rtol solve (graded family) takes P4 below this rtol, P3 above (:func:`auto_order`)
AUTO_ORDER_P4_BELOW = 3e-5
#: below this fan width (``min |Im p|``) P3 and P4 use the graded family (its fan band is made
#: for them); orders 5 and 6 take the hp family for every material
HP_FAN_WIDTH = 0.2
#: the fan width (``min |Im p|``, :func:`continuum.resolution.characteristic_roots`) from which
#: on the response fan no longer slows the hp family, and the power of the width ratio in
#: :func:`fan_factor`: the hp error at resolution r is that of a wide fan at ``w r``.  With the
#: hp mesh's band as wide as the fan (``fan_spread``, :mod:`continuum.resolution`) every order
#: takes the same power (``benchmarks/fe_fan_band.py``, L = 8h, rigid floor): K1/K2 = 0.1 (width
#: 0.35, ``w`` 0.85) has its P3 to P6 errors at resolutions 0.7 to 3 below the model, and
#: K1/K2 = 0.01 (width 0.11, ``w`` 0.6) needs 0.72 to 1.1 for P5 and P6 at resolutions 0.7 to
#: 1.25; ``w`` = 1 for K1/K2 = 0.1 made its free-walled slab (L = 4h) miss its first level at
#: rtol 1e-2 and 1e-3 (estimates 1.2 and 1.5 times the prediction).  The band one element wide
#: before needed the power 0.67, and 1.2 for P3, whose errors jumped between resolutions
FAN_REFERENCE, FAN_POWER = 0.6, 0.4
#: the order of a solve given neither ``order`` nor ``rtol`` (at resolution 1: within 1e-3 of the peak
#: for every material of benchmarks/fe_knob.py, where P2 is not for anisotropic lattices)
DEFAULT_ORDER = 3
#: :func:`work` counts the unknowns on the mesh below this many predicted ones; above, it takes
#: the prediction times HP_UNDERCOUNT (the prediction's measured undercount on hp meshes with
#: load layers: 1.1-1.4 with roller walls, 1.6-3.7 with clamped or free walls, whose corner
#: rings it undercounts, 0.35-0.7 for narrow fans, whose band it overcounts)
COUNT_BELOW, HP_UNDERCOUNT = 100_000, 3.0
#: plan_level counts the unknowns on the meshes of the candidates predicted within this factor
#: of the cheapest (each count is a gmsh run, about 10 ms), with roller walls and with clamped or
#: free walls: the prediction's undercount varies between the resolutions of one slab by 1.2
#: (roller walls; narrow fans 1.3: a candidate left uncounted costs at most 6 % more than the
#: cheapest) and by 2.1 (the corner rings of clamped and free walls); with 1.5 for all, rtol =
#: 1e-2 on K1/K2 = 0.1 meshed a P5 candidate 1.3 times dearer and took as long as 1e-3
COUNT_MARGIN, COUNT_MARGIN_WALLED = 1.25, 2.2
#: smallest resolution step between levels of one order
RATIO = 1.5
#: most levels of one rtol solve
MAX_LEVELS = 8
#: coarsest level per order on the graded family, and on the hp family (below it the error no
#: longer falls monotonically with the order)
MIN_RESOLUTION = {1: 0.25, 2: 0.15, 3: 0.15, 4: 0.25}
HP_MIN_RESOLUTION = 0.7
#: a one-sided level whose estimate fell by less than this factor from the previous level's
#: stops the refinement: its pointwise floor error does not fall with the mesh (see the docstring)
ONE_SIDED_STALL = 1.5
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


def fan_width(slab) -> float:
    """The relative width of the material's response fan, ``min |Im p|`` (1: isotropic)."""
    if slab.material.one_sided:
        return 1.0
    return float(np.min(np.abs(characteristic_roots(slab.material.matrix).imag)))


def auto_order(rtol: float) -> int:
    """The order of an rtol solve of a Cosserat slab (graded family only: P3, P4 below 3e-5);
    the classical slab chooses its order per level (:func:`plan_level`)."""
    return 3 if rtol >= AUTO_ORDER_P4_BELOW else 4


def _microrotation(slab) -> bool:
    return getattr(slab.material, "mu_c", None) is not None


def family(slab, order: int) -> str:
    """The mesh family of an rtol level of ``order``: ``"hp"`` from order 3 on unless the
    material's fan is narrower than :data:`HP_FAN_WIDTH` (then from order 5 on: the graded
    family's sizes are made for orders up to 4), else ``"graded"`` (always for a Cosserat slab)."""
    if _microrotation(slab) or getattr(slab.material, "one_sided", False):  # the hp family is measured for the classical slab only
        return "graded"
    return "hp" if order >= 5 or (order >= 3 and fan_width(slab) >= HP_FAN_WIDTH) else "graded"


def knob_orders(slab) -> tuple:
    """The orders an rtol solve without ``order`` chooses from: :data:`KNOB_ORDERS` (P3 on the
    graded family for a fan narrower than :data:`HP_FAN_WIDTH`, checked by P4 there; P5 and
    P6 on the hp family); a one-sided material keeps its default order."""
    if getattr(slab.material, "one_sided", False):
        return (one_sided.DEFAULT_ORDER,)
    return KNOB_ORDERS


def fan_factor(slab) -> float:
    """``w`` of the error model: ``min(1, (min |Im p| / FAN_REFERENCE)**FAN_POWER)``."""
    return float(min(1.0, (max(fan_width(slab), 1e-6) / FAN_REFERENCE) ** FAN_POWER))


def predicted_error(slab, order: int, resolution: float) -> float:
    """The error model: the floor-stress error (relative to the peak) of an rtol level of
    ``order`` at ``resolution`` on its family's mesh (see the module docstring)."""
    if family(slab, order) == "hp":
        return _hp_constants(slab)[order] * (fan_factor(slab) * resolution) ** -float(order)
    e1, p = _graded_model(slab, order)
    return e1 * resolution ** -p


def resolution_for(slab, order: int, error: float, scale: float = 1.0) -> float:
    """The resolution at which ``scale * predicted_error(slab, order, r)`` is ``error``."""
    if family(slab, order) == "hp":
        return (scale * _hp_constants(slab)[order] / error) ** (1.0 / order) / fan_factor(slab)
    e1, p = _graded_model(slab, order)
    return (scale * e1 / error) ** (1.0 / p)


def _hp_constants(slab) -> dict:
    """:data:`HP_ERROR_AT_1`, or :data:`HP_ERROR_AT_1_MIXED` where the solve is mixed (u-p)."""
    mats = [slab.material] + ([slab.floor.material] if slab.floor.kind == "substrate" else [])
    return HP_ERROR_AT_1_MIXED if any(_mixed(*m.matrix.ravel()) for m in mats) else HP_ERROR_AT_1


@functools.lru_cache(maxsize=256)
def _mixed(*C) -> bool:
    # cached: the planner asks a few dozen times per solve (two eigenvalue problems each)
    return wants_mixed(np.reshape(C, (3, 3)))


def _graded_model(slab, order: int) -> tuple:
    """``(error at resolution 1, order in the resolution)`` of the graded family."""
    if order == 3 and not _microrotation(slab) and fan_width(slab) < HP_FAN_WIDTH:
        return NARROW_GRADED_P3
    return ERROR_AT_1[order], ORDER[order]


def min_resolution(slab, order: int) -> float:
    """The coarsest level of ``order``: on the hp family :data:`HP_MIN_RESOLUTION`, divided by
    :func:`fan_factor` for a fan narrower than :data:`HP_FAN_WIDTH` (the fan must be resolved
    as well as a wide fan's: below, P6 and P7 share much of their error and the estimate falls
    short).  K1/K2 = 0.1 (width 0.35) needs no more (measured at 0.7, L = 8h: P5, P6, P7 errors
    1.5e-3, 3.0e-4, 8.9e-5, so each check is 3 to 5 times closer than its level); divided by its
    factor, its rtol = 1e-2 cost as much as 1e-3 (both a P5 level at resolution 1)."""
    if family(slab, order) == "hp":
        narrow = fan_width(slab) < HP_FAN_WIDTH
        return HP_MIN_RESOLUTION / fan_factor(slab) if narrow else HP_MIN_RESOLUTION
    if _graded_model(slab, order) is NARROW_GRADED_P3:
        return NARROW_GRADED_MIN_RESOLUTION
    return MIN_RESOLUTION[order]


def _spec(slab, order, resolution, grading=None):
    return mesh_spec(slab, resolution, None, None, grading, order=order, family=family(slab, order))


def work(slab, order: int, resolution: float, count: bool = False) -> float:
    """Unknowns of a level of ``order`` at ``resolution`` on its family's mesh, predicted by
    :func:`continuum.budget.predict` (nothing meshed; times :data:`HP_UNDERCOUNT` on the hp
    family) or, with ``count`` on an hp mesh of fewer than :data:`COUNT_BELOW` predicted
    unknowns, counted on the mesh (cached, and the same mesh for every order at a resolution)."""
    try:
        spec = _spec(slab, order, resolution)
    except MeshSizeError:
        return float("inf")
    predicted = budget.predict(spec, order)["dofs"]
    if family(slab, order) != "hp":
        return predicted
    if count and predicted <= COUNT_BELOW:
        return float(_dofs(slab_mesh(spec), order))
    return predicted * HP_UNDERCOUNT


def plan_level(slab, rtol, orders, scale=1.0, after=None):
    """The cheapest next level ``(order, resolution)`` predicted to meet ``rtol``.

    ``orders``: the orders allowed; ``scale``: the model's calibration (estimate / predicted
    of the last level); ``after``: the last level ``(order, resolution, check order)``, or None
    for the first.  After a level, the next one has an order at least as high and, at the same
    order, a resolution at least :data:`RATIO` times finer; its cost is the unknowns of the
    new solves (a level whose order is the last check's, on the same mesh, reuses that solve).
    The costs are predicted for every candidate and counted on the meshes of those within a
    factor :data:`COUNT_MARGIN` (:data:`COUNT_MARGIN_WALLED`) of the cheapest prediction.  Returns ``(order, resolution)``."""
    candidates = []
    for k in orders:
        if after is not None and k < after[0]:
            continue
        r = max(resolution_for(slab, k, rtol, scale), min_resolution(slab, k))
        if after is not None:
            k0, r0, _ = after
            r = max(r, r0 * (RATIO if k == k0 else 1.0))
            if k != k0 and r < r0 * RATIO:
                r = r0  # a higher order on the same mesh: no new mesh for a small gain
        r = min(r, MAX_RESOLUTION)
        reuse = after is not None and k == after[2] and r == after[1]

        def cost(count, k=k, r=r, reuse=reuse):
            return (0.0 if reuse else work(slab, k, r, count)) + work(slab, k + 1, r, count)

        candidates.append((k, r, cost))
    predicted = [c(False) for _, _, c in candidates]
    least = min(predicted)
    margin = COUNT_MARGIN if slab.walls == "roller" else COUNT_MARGIN_WALLED
    counted = [c(True) if p <= margin * least else np.inf for (_, _, c), p in zip(candidates, predicted)]
    i = int(np.argmin(counted))
    return candidates[i][0], candidates[i][1]


def predicted_dofs(slab, order, resolution, knobs, mesh_order=None) -> int:
    """Displacement unknowns of order ``order`` on the mesh of a level of ``mesh_order``
    (default ``order``) at ``resolution`` (meshed, and so cached, not assembled).

    A planar triangulation with V nodes and F triangles has E = V + F - 1 edges, so a Pk
    displacement has ``2 (V + (k-1) E + F (k-1)(k-2)/2)`` unknowns (the pressure of a mixed
    formulation adds less than a third more).
    """
    spec = _spec(slab, order if mesh_order is None else mesh_order, resolution, knobs.get("grading"))
    return _dofs(slab_mesh(spec), order)


def _dofs(mesh, k) -> int:
    V, F = len(mesh.points), mesh.n_elements
    E = V + F - 1
    return int(2 * (V + (k - 1) * E + F * (k - 1) * (k - 2) // 2))


def companion(order, resolution, fam="hp", one_sided=False):
    """How the error of a level ``(order, resolution)`` on the mesh family ``fam`` is measured:
    the same slab at ``order + 1`` on the same mesh; on the graded family from order 4 on
    (whose sizes are made for orders up to 4), and for a one-sided material at every order, at
    the same order on the mesh of twice the resolution.  Returns ``(order, resolution, same mesh)``."""
    if one_sided or (fam == "graded" and order >= 4):
        return order, 2.0 * resolution, False
    return order + 1, resolution, True


def solve_to_tolerance(slab, force, order, rtol, resolution, knobs, max_dofs=MAX_DOFS, once=None, fields=2):
    """The rtol solve (see the module docstring).  ``order``: None (the automatic choice among
    :func:`knob_orders`) or fixed; ``resolution``: the first level's, or None (planned).
    ``once(slab, force, order, resolution, **knobs)`` solves one level on the graded family
    (default: :func:`continuum.single.solve_once` with the level's family; the Cosserat slab
    passes its own, :func:`continuum.cosserat.solve_once`); ``fields``: scalar Pk fields per
    node of that solve (2 displacement components, 3 with a rotation), for the budget
    ``max_dofs`` on all of its unknowns."""
    t_start = time.perf_counter()
    os_ = bool(getattr(slab.material, "one_sided", False))
    orders = knob_orders(slab) if order is None else (int(order),)
    if max(orders) + 1 > MAX_SOLVE_ORDER:  # pragma: no cover - the orders are checked by solve
        raise ValueError(f"order must be at most {MAX_SOLVE_ORDER - 1} with rtol")
    grading = knobs.get("grading")
    # the sizes are the levels' own (rtol refuses h_min and h_max)
    knobs = {key: v for key, v in knobs.items() if key not in ("grading", "h_min", "h_max")}

    def check_of(k, res):
        """``(order, resolution, knobs)`` of the check of the level ``(k, res)``."""
        kc, rc, same = companion(k, res, family(slab, k), os_)
        if not same:
            return kc, rc, {"grading": grading}
        spec = _spec(slab, k, res, grading)  # the level's own mesh (the graded sizes depend on the order)
        return kc, rc, {"h_min": spec.h_min, "h_max": spec.h_max, "grading": spec.grading}

    def solve_level(k, res, sizes=None):
        sizes = {"grading": grading} if sizes is None else sizes
        if once is not None:
            return once(slab, force, k, res, **sizes, **knobs)
        return solve_once(slab, force, k, res, family=family(slab, k), **sizes, **knobs)

    def check_dofs(k, res):
        kc, rc, same = companion(k, res, family(slab, k), os_)
        n = predicted_dofs(slab, kc, rc, {"grading": grading}, mesh_order=k if same else kc)
        return n * fields // 2

    # a Pk mesh has about k**2 unknowns per triangle (spec.estimated_elements is an upper-ish
    # count): cap r before meshing (MeshSpec refuses meshes beyond its element limit, and gmsh
    # would take minutes on them)
    def r_cap(k, res):
        """``res``, or the resolution capped where the element estimate reaches the budget."""
        kc, rc, _ = companion(k, 1.0, family(slab, k), os_)
        limit = min(6.0 * max_dofs / (fields * kc**2), 0.5 * MeshSpec.MAX_ELEMENTS)
        try:
            if _spec(slab, k, res * rc, grading).estimated_elements() <= limit:
                return res
        except MeshSizeError:
            pass
        # the estimate at the resolution itself, a few fixed-point steps: a narrow fan's band and
        # the load layers grow slower than r**2 (extrapolated from r = 1, the cap of K1/K2 = 0.01
        # was 5 times below the budget and its rtol = 1e-5 stopped short at 1.1e-5)
        r = res
        for _ in range(6):
            try:
                est = _spec(slab, k, r * rc, grading).estimated_elements()
            except MeshSizeError:
                r *= 0.5
                continue
            r *= float(np.sqrt(limit / est))
        return r

    def within_budget(k, res):
        """``(order, resolution)``: the largest resolution <= res whose level and check fit in
        max_dofs, at order ``k`` or, where even its coarsest mesh does not fit (the hp mesh's
        rings and corners do not coarsen), at the next lower allowed order."""
        for kk in [k] + sorted((o for o in orders if o < k), reverse=True):
            rr = min(res, r_cap(kk, res))
            for _ in range(8):
                n = check_dofs(kk, rr)
                if n <= max_dofs:
                    return kk, rr
                rr *= 0.95 * np.sqrt(max_dofs / n)
        return kk, rr

    if resolution is not None:
        k, r = orders[0], float(resolution)
    elif os_:
        # no error model: the pointwise error of a one-sided slab does not fall as a power of
        # the resolution; start where a scene's one-sided continuum is solved
        k, r = orders[0], one_sided.SCENE_RESOLUTION
    else:
        k, r = plan_level(slab, rtol, orders)
    levels, budget_hit, stalled, est, p = [], False, False, np.inf, np.nan
    k_ok, r_ok = within_budget(k, r)
    if (k_ok, r_ok) != (k, r):
        budget_hit, k, r = True, k_ok, r_ok
    sol, reused = solve_level(k, r), False
    while True:
        kc, rc, sizes = check_of(k, r)
        ref = solve_level(kc, rc, sizes)
        x = dense_floor_x(slab, sol, ref, order=kc)
        s_ref = ref.floor_stress(x)
        est = float(np.max(np.abs(sol.floor_stress(x) - s_ref)) / np.max(np.abs(s_ref)))
        lv = {"order": int(k), "resolution": float(r), "n_dofs": int(sol.info["n_dofs"]),
              "seconds": 0.0 if reused else sol.info["timings"]["total"], "reused_check": reused,
              "error_estimate": est,
              "estimator": {"order": int(kc), "resolution": float(rc), "n_dofs": int(ref.info["n_dofs"]),
                            "seconds": ref.info["timings"]["total"]},
              "n_points": int(len(x)), "mesh_family": family(slab, k)}
        p = np.nan
        if levels and levels[-1]["order"] == k:  # the order observed in the resolution
            p = float(np.log(levels[-1]["error_estimate"] / est) / np.log(r / levels[-1]["resolution"]))
            lv["observed_order"] = p
        levels.append(lv)
        log.info("rtol %g, level %d: P%d, resolution %.3g, %d unknowns, estimate %.2e%s (P%d check: %d unknowns), "
                 "%.2f s", rtol, len(levels), k, r, lv["n_dofs"], est,
                 "" if np.isnan(p) else f", observed order {p:.2f}", kc, lv["estimator"]["n_dofs"],
                 lv["seconds"] + lv["estimator"]["seconds"])
        if est <= rtol or budget_hit or len(levels) >= MAX_LEVELS or r >= MAX_RESOLUTION:
            break
        if os_ and len(levels) > 1 and levels[-2]["error_estimate"] < ONE_SIDED_STALL * est:
            stalled = True
            break
        if os_:
            # the next level is the check just solved (twice the resolution), checked in turn
            k_want, r_want = k, rc
        else:
            scale = max(est / predicted_error(slab, k, r), 1e-3)
            k_want, r_want = plan_level(slab, rtol, orders, scale, after=(k, r, kc))
        k_next, r_next = within_budget(k_want, r_want)
        if k_next < k or (k_next == k and r_next < r * 1.2):  # no better level fits: stop here
            budget_hit = True
            break
        budget_hit = (k_next, r_next) != (k_want, r_want)
        # p-refinement onto the check's own solve (the hp family: one mesh for every order)
        reused = k_next == kc and r_next == rc and (family(slab, k_next) == "hp" or os_)
        sol = ref if reused else solve_level(k_next, r_next)
        k, r = k_next, r_next
    if est > rtol:
        why = (f"{len(levels)} levels: the estimate of a one-sided slab stalls (it fell from "
               f"{levels[-2]['error_estimate']:.3g} to {est:.3g} with twice the resolution; its pointwise "
               "floor error does not fall with the mesh, see continuum.one_sided)" if stalled else
               f"the work budget max_dofs={max_dofs}" if budget_hit else
               f"{len(levels)} levels" if len(levels) >= MAX_LEVELS else f"the resolution limit {MAX_RESOLUTION:g}")
        warnings.warn(f"rtol={rtol:g} not reached within {why}: estimated floor-stress error {est:.3g} "
                      f"at resolution {r:.3g} ({sol.info['n_dofs']} unknowns); returning that solution",
                      ToleranceNotReachedWarning, stacklevel=3)
    total = time.perf_counter() - t_start
    log.info("rtol %g: %s after %d levels, P%d, estimate %.2e, %d unknowns, %.2f s in all", rtol,
             "met" if est <= rtol else "NOT met", len(levels), k, est, sol.info["n_dofs"], total)
    sol.error_estimate = est
    sol.info["levels"] = levels
    sol.info["rtol"] = rtol
    sol.info["rtol_met"] = bool(est <= rtol)
    sol.info["observed_order"] = None if np.isnan(p) else float(p)
    sol.info["max_dofs"] = int(max_dofs)
    sol.info["accuracy"] = norm_info(slab, levels[-1]["n_points"])
    sol.info["timings"]["total_all_levels"] = float(total)
    return sol
