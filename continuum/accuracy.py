"""The accuracy knob: refine until an error estimate of the floor stress meets ``rtol``.

What ``rtol`` controls (the *floor-stress norm*): the maximum of ``|sigma_zz error|`` over the
floor sample points :func:`sample_x`, relative to the peak ``|sigma_zz|`` there.  With roller
walls the sample points cover the whole floor.  With clamped or free walls they stop
:data:`WALL_MARGIN` ``* h`` (at most ``L/4``) short of each wall: the wall meets the floor (or
the slab/substrate interface) in a corner where, depending on the pair of conditions, the
stress is singular (measured: clamped wall on a Winkler floor or on a substrate of another
material, free wall on a rigid floor or a substrate) and no mesh makes the pointwise stress
converge there; a fixed margin in units of ``h`` keeps the norm meaningful while the corner's
polluted zone (a few elements, shrinking as ``1/resolution``) falls inside it.  Roller walls
(symmetry planes) make no singular corner.

Two solves at resolutions ``r1 < r2`` give floor stresses ``s1, s2`` at the sample points.
If the error falls as ``r**-p`` (``p`` = :data:`ORDER`, the asymptotic order measured in
``tests/test_fem_convergence.py``), the error of the finer one is estimated by Richardson as
``|s2 - s1| / ((r2/r1)**p - 1)``, in the norm above.  While the estimate exceeds ``rtol`` the
resolution is raised by the factor the same model predicts (times a margin) and the pair
moves up.  The finer solution is returned, with the estimate in ``sol.error_estimate``, the
levels in ``sol.info["levels"]`` and the norm in ``sol.info["accuracy"]``.

Work budget: no level is solved with more than ``max_dofs`` displacement unknowns (predicted
from the mesh before assembling, default :data:`MAX_DOFS`), nor beyond :data:`MAX_LEVELS` levels or
:data:`MAX_RESOLUTION`.  When the budget stops the refinement first, the best (finest)
solution is returned with a :class:`ToleranceNotReachedWarning` stating the estimate reached.
"""

from __future__ import annotations

import warnings

import numpy as np

from core.diagnostics import AccuracyWarning
from meshes import MeshSpec, slab_mesh

from .resolution import mesh_spec
from .single import solve_once

#: measured asymptotic order of the floor-stress error in the resolution (uniform scaling)
ORDER = {1: 1.0, 2: 2.0, 3: 3.0, 4: 3.0}
#: error at resolution 1 relative to the peak, roughly (sets the starting resolution)
ERROR_AT_1 = {1: 1e-2, 2: 1e-3, 3: 1e-4, 4: 2e-5}
#: the order chosen when only ``rtol`` is given
AUTO_ORDER = 3
#: resolution ratio of the first two levels
RATIO = 1.5
MAX_LEVELS = 6
#: coarsest starting level per order (P4 from 0.25 was measured pre-asymptotic: estimate 0.13-0.45
#: of the true error, which exceeded rtol = 1e-3 once; from 0.5, 0.76-3.3)
MIN_RESOLUTION = {1: 0.25, 2: 0.25, 3: 0.25, 4: 0.5}
#: resolution beyond which the solver stops refining (memory / time)
MAX_RESOLUTION = 64.0


#: distance (in units of the slab height h) kept from clamped or free walls by the floor-stress norm
WALL_MARGIN = 0.2
#: default work budget: most unknowns of one level (the time per level is in the output of
#: benchmarks/continuum.py; the levels before the last add about as much again)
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


def sample_x(slab) -> np.ndarray:
    """Floor points of the floor-stress norm: x/h in {0, +-0.5, +-1} and a 41-point grid,
    within ``L/2 - wall_margin(slab)`` of the centre."""
    L2, h = slab.width / 2, slab.height
    X = L2 - wall_margin(slab)
    x = np.concatenate([[0.0, 0.5 * h, -0.5 * h, h, -h], np.linspace(-X, X, 41)])
    return np.unique(x[np.abs(x) <= X])


def norm_info(slab) -> dict:
    X = slab.width / 2 - wall_margin(slab)
    return {"norm": "max |sigma_zz(x, 0) error| over the floor points |x| <= x_max, relative to the peak "
                    "|sigma_zz| there (continuum.accuracy.sample_x)",
            "x_max": float(X), "wall_margin": float(wall_margin(slab)), "n_points": int(len(sample_x(slab)))}


def richardson(s_coarse, s_fine, ratio, p) -> float:
    peak = np.max(np.abs(s_fine))
    return float(np.max(np.abs(s_fine - s_coarse)) / ((ratio**p - 1.0) * peak))


def predicted_dofs(slab, order, resolution, knobs) -> int:
    """Displacement unknowns of the mesh at ``resolution`` (meshed, and so cached, not assembled).

    A planar triangulation with V nodes and F triangles has E = V + F - 1 edges, so a Pk
    displacement has ``2 (V + (k-1) E + F (k-1)(k-2)/2)`` unknowns (the pressure of a mixed
    formulation adds less than a third more).
    """
    spec = mesh_spec(slab, resolution, None, None, knobs.get("grading"), order=order)
    mesh = slab_mesh(spec)
    V, F = len(mesh.points), mesh.n_elements
    E = V + F - 1
    k = order
    return int(2 * (V + (k - 1) * E + F * (k - 1) * (k - 2) // 2))


def solve_to_tolerance(slab, force, order, rtol, resolution, knobs, max_dofs=MAX_DOFS):
    p = ORDER[order]
    x = sample_x(slab)
    r1 = max(MIN_RESOLUTION[order] if resolution is None else resolution, (ERROR_AT_1[order] / rtol) ** (1.0 / p) / RATIO)
    r1 = min(r1, MAX_RESOLUTION / RATIO)
    if slab.material.near_singular:
        r1 = max(r1, 1.0)

    # elements grow about as r**2 (spec.estimated_elements is an upper-ish count), and a Pk
    # mesh has about k**2 unknowns per triangle: cap r before meshing (MeshSpec refuses
    # meshes beyond its element limit, and gmsh would take minutes on them)
    per_r2 = mesh_spec(slab, 1.0, None, None, knobs.get("grading"), order=order).estimated_elements()
    r_cap = np.sqrt(min(3.0 * max_dofs / order**2, 0.5 * MeshSpec.MAX_ELEMENTS) / per_r2)

    def within_budget(r):
        """The largest resolution <= r whose mesh fits in max_dofs (dofs grow about as r**2)."""
        r = min(r, r_cap)
        for _ in range(8):
            n = predicted_dofs(slab, order, r, knobs)
            if n <= max_dofs:
                return r, n
            r *= 0.95 * np.sqrt(max_dofs / n)
        return r, n

    budget_hit = False
    r2_want = r1 * RATIO
    r2, _ = within_budget(r2_want)
    if r2 < r2_want:
        budget_hit = True
        r1 = min(r1, r2 / RATIO)
    s1 = solve_once(slab, force, order, r1, **knobs)
    levels = [{"resolution": r1, "n_dofs": s1.info["n_dofs"], "seconds": s1.info["timings"]["total"]}]
    while True:
        s2 = solve_once(slab, force, order, r2, **knobs)
        est = richardson(s1.floor_stress(x), s2.floor_stress(x), r2 / r1, p)
        levels.append({"resolution": r2, "n_dofs": s2.info["n_dofs"], "seconds": s2.info["timings"]["total"],
                       "error_estimate": est})
        if est <= rtol or budget_hit or len(levels) >= MAX_LEVELS or r2 >= MAX_RESOLUTION:
            break
        factor = min(4.0, max(RATIO, 1.15 * (est / rtol) ** (1.0 / p)))
        r_want = min(MAX_RESOLUTION, r2 * factor)
        r_next, _ = within_budget(r_want)
        if r_next < r_want:
            budget_hit = True
            if r_next < r2 * 1.2:  # no meaningfully finer level fits: stop here
                break
        s1, r1, r2 = s2, r2, r_next
    if est > rtol:
        why = (f"the work budget max_dofs={max_dofs}" if budget_hit else
               f"{len(levels)} levels" if len(levels) >= MAX_LEVELS else f"the resolution limit {MAX_RESOLUTION:g}")
        warnings.warn(f"rtol={rtol:g} not reached within {why}: estimated floor-stress error {est:.3g} "
                      f"at resolution {r2:.3g} ({s2.info['n_dofs']} unknowns); returning that solution",
                      ToleranceNotReachedWarning, stacklevel=3)
    s2.error_estimate = est
    s2.info["levels"] = levels
    s2.info["rtol"] = rtol
    s2.info["rtol_met"] = bool(est <= rtol)
    s2.info["max_dofs"] = int(max_dofs)
    s2.info["accuracy"] = norm_info(slab)
    s2.info["timings"]["total_all_levels"] = float(sum(lv["seconds"] for lv in levels))
    return s2
