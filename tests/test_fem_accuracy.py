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


# ------------------------------------------------------------------ clamped and free walls
# The wall/floor corner of a clamped or free wall can carry a stress singularity (clamped wall on a
# substrate of another material or on a Winkler floor, free wall on a rigid floor): the norm rtol
# controls then leaves out 0.2 h next to each wall, and the mesh is graded towards the corners
# (continuum.accuracy).  Before, such a solve never met rtol = 1e-2 (the estimate stalled at ~0.03
# past 1.5M unknowns).
WALLED = {
    "clamped, soft substrate": Slab(4.0, 1.0, Material.lattice(1.0, 1.0), walls="clamped",
                                    floor=Floor.substrate(Material.isotropic(0.2, 0.3), 0.5)),
    "clamped, lattice substrate": Slab(4.0, 1.0, Material.lattice(1.0, 1.0), walls="clamped",
                                       floor=Floor.substrate(Material.lattice(1.0, 1.0), 0.5)),
    "free, rigid": Slab(4.0, 1.0, Material.lattice(1.0, 1.0), walls="free"),
}


@pytest.mark.parametrize("rtol", [1e-2, 1e-4])
@pytest.mark.parametrize("case", list(WALLED))
def test_walled_slabs_meet_rtol_with_an_honest_estimate(case, rtol):
    from continuum.solve import solve_once

    slab, force = WALLED[case], PointForce(1.0, 80.0)
    sol = solve(slab, force, rtol=rtol)
    x = sample_x(slab)
    assert np.max(np.abs(x)) == pytest.approx(2.0 - 0.2) and sol.info["accuracy"]["wall_margin"] == 0.2
    ref = solve_once(slab, force, 4, 1.5).floor_stress(x)  # much finer: within 6e-6 of resolution 4 (measured)
    true = np.max(np.abs(sol.floor_stress(x) - ref)) / np.max(np.abs(ref))
    # measured est/true: 0.68 - 0.79 (rtol 1e-2), 1.06 - 1.5 (rtol 1e-4)
    assert sol.info["rtol_met"] and sol.error_estimate <= rtol and true <= rtol
    assert 0.25 <= sol.error_estimate / true <= 4.0
    assert sol.info["n_dofs"] < (10_000 if rtol == 1e-2 else 30_000)  # measured 3300-4900, 13000-16300


def test_clamped_corner_floor_stress_is_the_interface_stress():
    # a substrate of the slab's own material: (+-L/2, 0) is a smooth point of the clamped wall,
    # where the floor trace must agree with the stress of the field (before the wall's share was
    # taken out of the corner node's reaction it was off by 2% of the peak and rang over 3 elements)
    from continuum.solve import solve_once

    slab = WALLED["clamped, lattice substrate"]
    sol = solve_once(slab, PointForce(), 3, 1.0)
    x = np.array([-2.0, -1.98, -1.95, 1.95, 1.98, 2.0])
    direct = sol.stress(np.column_stack([x, np.zeros_like(x)]))[:, 1]
    peak = np.abs(sol.floor_stress(np.array([0.0])))[0]
    assert np.max(np.abs(sol.floor_stress(x) - direct)) <= 2e-4 * peak  # measured 2e-5


def test_the_work_budget_stops_refinement_with_a_warning():
    from continuum.accuracy import ToleranceNotReachedWarning, predicted_dofs

    slab = WALLED["clamped, soft substrate"]
    with pytest.warns(ToleranceNotReachedWarning, match=r"max_dofs=20000: estimated floor-stress error") as rec:
        sol = solve(slab, rtol=1e-6, max_dofs=20_000)
    assert f"{sol.error_estimate:.3g}" in str(rec[0].message)
    assert not sol.info["rtol_met"] and sol.error_estimate > 1e-6
    assert all(lv["n_dofs"] <= 20_000 for lv in sol.info["levels"]) and len(sol.info["levels"]) >= 2
    # the budget is checked on the mesh before assembly: the prediction is the exact count
    assert predicted_dofs(slab, 3, sol.info["resolution"], {}) == sol.info["n_dofs"]
    with pytest.raises(ValueError, match="max_dofs"):
        solve(slab, rtol=1e-2, max_dofs=10)
    with pytest.raises(ValueError, match="max_dofs"):
        solve(slab, max_dofs=10_000)
