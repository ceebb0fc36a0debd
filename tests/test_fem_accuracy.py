"""The accuracy knob: solve(..., rtol=...) and its error estimate, checked against the series."""

import numpy as np
import pytest

from continuum import Floor, Material, PointForce, Slab, series, solve
from continuum.accuracy import sample_x

CASES = {
    "lattice, rigid, L=4": Slab(4.0, 1.0, Material.lattice(1.0, 1.0)),
    "anisotropic lattice, frictionless": Slab(3.0, 1.0, Material.lattice(0.2, 1.0), floor=Floor.frictionless()),
    "orthotropic, winkler": Slab(2.0, 1.0, Material.orthotropic(3.0, 1.0, 0.5, 0.4), floor=Floor.winkler(1.0, 1.0)),
}


@pytest.mark.parametrize("rtol", [1e-3, 1e-4])
@pytest.mark.parametrize("case", list(CASES))
def test_error_estimate_is_honest_and_the_tolerance_is_met(case, rtol):
    slab = CASES[case]
    force = PointForce(1.0, 80.0)
    sol = solve(slab, force, rtol=rtol)
    x = sample_x(slab)
    ref = series.floor_stress(slab, force, x)
    true = np.max(np.abs(sol.floor_stress(x) - ref)) / np.max(np.abs(ref))
    est = sol.error_estimate
    # measured ratios est/true: 0.3 - 2.3 over these and harder cases (rtol down to 1e-5)
    assert 0.25 <= est / true <= 4.0
    assert est <= rtol and true <= 2 * rtol
    assert len(sol.info["levels"]) >= 2 and sol.info["rtol"] == rtol


def test_a_tighter_tolerance_costs_more_and_gives_less_error():
    slab = CASES["lattice, rigid, L=4"]
    loose, tight = solve(slab, rtol=1e-2), solve(slab, rtol=1e-5)
    assert tight.info["n_dofs"] > 3 * loose.info["n_dofs"]
    assert tight.error_estimate < 1e-5 < loose.error_estimate


def test_without_rtol_there_is_no_estimate():
    sol = solve(CASES["lattice, rigid, L=4"], resolution=0.5)
    assert sol.error_estimate is None and "levels" not in sol.info
    for key in ("h_min", "h_max", "n_elements", "n_dofs", "order", "solver", "formulation"):
        assert key in sol.info
    assert set(sol.info["timings"]) >= {"mesh", "assemble", "solve", "total"}
