"""The accuracy knob: refine until an error estimate of the floor stress meets ``rtol``.

Two solves at resolutions ``r1 < r2`` give floor stresses ``s1, s2`` at sample points
``x`` on the floor.  If the error falls as ``r**-p`` (``p`` = :data:`ORDER`, the asymptotic
order measured in ``tests/test_fem_convergence.py``), the error of the finer one is
estimated by Richardson as ``|s2 - s1| / ((r2/r1)**p - 1)``, taken as the maximum over the
sample points and divided by the peak ``|s2|``.  While the estimate exceeds ``rtol`` the
resolution is raised by the factor the same model predicts (times a margin) and the pair
moves up.  The finer solution is returned, with the estimate in ``sol.error_estimate`` and the
levels in ``sol.info["levels"]``.
"""

from __future__ import annotations

import warnings

import numpy as np

#: measured asymptotic order of the floor-stress error in the resolution (uniform scaling)
ORDER = {1: 1.0, 2: 2.0, 3: 3.0, 4: 3.0}
#: error at resolution 1 relative to the peak, roughly (sets the starting resolution)
ERROR_AT_1 = {1: 1e-2, 2: 1e-3, 3: 1e-4, 4: 2e-5}
#: the order chosen when only ``rtol`` is given
AUTO_ORDER = 3
#: resolution ratio of the first two levels
RATIO = 1.5
MAX_LEVELS = 6
#: coarsest starting level
MIN_RESOLUTION = 0.25
#: resolution beyond which the solver stops refining (memory / time)
MAX_RESOLUTION = 64.0


def sample_x(slab) -> np.ndarray:
    """Floor points at which the error is estimated: x/h in {0, +-0.5, +-1} and a grid."""
    L2, h = slab.width / 2, slab.height
    x = np.concatenate([[0.0, 0.5 * h, -0.5 * h, h, -h], np.linspace(-L2, L2, 41)])
    return np.unique(np.clip(x, -L2, L2))


def richardson(s_coarse, s_fine, ratio, p) -> float:
    peak = np.max(np.abs(s_fine))
    return float(np.max(np.abs(s_fine - s_coarse)) / ((ratio**p - 1.0) * peak))


def solve_to_tolerance(slab, force, order, rtol, resolution, knobs):
    from .solve import solve_once

    p = ORDER[order]
    x = sample_x(slab)
    r1 = max(MIN_RESOLUTION if resolution is None else resolution, (ERROR_AT_1[order] / rtol) ** (1.0 / p) / RATIO)
    r1 = min(r1, MAX_RESOLUTION / RATIO)
    if slab.material.near_singular:
        r1 = max(r1, 1.0)
    s1 = solve_once(slab, force, order, r1, **knobs)
    levels = [{"resolution": r1, "n_dofs": s1.info["n_dofs"], "seconds": s1.info["timings"]["total"]}]
    r2 = r1 * RATIO
    while True:
        s2 = solve_once(slab, force, order, r2, **knobs)
        est = richardson(s1.floor_stress(x), s2.floor_stress(x), r2 / r1, p)
        levels.append({"resolution": r2, "n_dofs": s2.info["n_dofs"], "seconds": s2.info["timings"]["total"],
                       "error_estimate": est})
        if est <= rtol or len(levels) >= MAX_LEVELS or r2 >= MAX_RESOLUTION:
            break
        factor = min(4.0, max(RATIO, 1.15 * (est / rtol) ** (1.0 / p)))
        s1, r1, r2 = s2, r2, min(MAX_RESOLUTION, r2 * factor)
    if est > rtol:
        warnings.warn(f"rtol={rtol:g} not reached: estimated error {est:.3g} at resolution {r2:g}",
                      RuntimeWarning, stacklevel=3)
    s2.error_estimate = est
    s2.info["levels"] = levels
    s2.info["rtol"] = rtol
    s2.info["timings"]["total_all_levels"] = float(sum(lv["seconds"] for lv in levels))
    return s2
