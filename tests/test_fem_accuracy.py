"""The accuracy knob: solve(..., rtol=...) and its error estimate, checked against independent
references on the dense floor (the series for roller walls, a much finer P4 solve otherwise).

A fast subset of the matrix of benchmarks/fe_knob.py, which runs the whole of it."""

import functools
import logging

import numpy as np
import pytest

from continuum import accuracy
from continuum import Floor, Material, PointForce, Slab, series, solve
from continuum.accuracy import (KNOB_ORDERS, ToleranceNotReachedWarning, dense_floor_x, knob_orders, plan_level,
                                predicted_dofs, predicted_error, sample_x, wall_margin)
from continuum.solve import solve_once

FORCE = PointForce(1.0, 80.0)
CASES = {
    "lattice, rigid, L=4": Slab(4.0, 1.0, Material.lattice(1.0, 1.0)),
    "K1/K2=0.1, rigid, L=8": Slab(8.0, 1.0, Material.lattice(0.1, 1.0)),
    "K1/K2=0.2, frictionless": Slab(3.0, 1.0, Material.lattice(0.2, 1.0), floor=Floor.frictionless()),
    "nu=0.49, soft winkler": Slab(4.0, 1.0, Material.isotropic(1.0, 0.49), floor=Floor.winkler_scaled(0.3, 0.3)),
    "orthotropic, winkler": Slab(2.0, 1.0, Material.orthotropic(3.0, 1.0, 0.5, 0.4), floor=Floor.winkler(1.0, 1.0)),
}


def dense_error(sol, ref_fn, *others):
    """Max |error| / peak over the dense floor points of ``sol`` (and of the reference's mesh)."""
    x = dense_floor_x(sol.slab, sol, *others, order=4, uniform=4001)
    ref = ref_fn(x)
    return float(np.max(np.abs(sol.floor_stress(x) - ref)) / np.max(np.abs(ref)))


@pytest.mark.parametrize("rtol", [1e-2, 1e-3, 1e-4])
@pytest.mark.parametrize("case", ["lattice, rigid, L=4", "K1/K2=0.2, frictionless", "orthotropic, winkler"])
def test_the_estimate_is_the_dense_error_within_a_factor_two(case, rtol):
    slab = CASES[case]
    sol = solve(slab, FORCE, rtol=rtol)
    true = dense_error(sol, lambda x: series.floor_stress(slab, FORCE, x))
    est = sol.error_estimate
    # measured est/true 0.85 - 1.3 (benchmarks/fe_knob.py); the promise is a factor 2
    assert 0.5 <= est / true <= 2.0
    assert sol.info["rtol_met"] and est <= rtol and true <= rtol
    assert sol.info["rtol"] == rtol and sol.info["levels"][-1]["error_estimate"] == est
    # the norm is the whole floor, sampled densely (not 41 points)
    assert sol.info["accuracy"]["x_max"] == slab.width / 2 and sol.info["accuracy"]["n_points"] > 2000


def test_dense_points_hold_every_floor_node_and_points_between():
    slab = CASES["lattice, rigid, L=4"]
    a, b = solve_once(slab, FORCE, 2, 0.5), solve_once(slab, FORCE, 3, 0.7)
    x = dense_floor_x(slab, a, b, order=3)
    for s in (a, b):
        nodes = np.unique(s.mesh.points[s.mesh.boundaries["floor"].ravel(), 0])
        assert np.isin(nodes, x).all()
    # 2 order + 1 = 7 points inside each interval of the union of the two floor partitions
    union = np.unique(np.concatenate([np.unique(s.mesh.points[s.mesh.boundaries["floor"].ravel(), 0]) for s in (a, b)]))
    inside = np.searchsorted(union, x, side="left")
    assert np.min(np.bincount(inside[~np.isin(x, union)])[1:]) >= 7
    assert np.array_equal(sample_x(slab), dense_floor_x(slab)) and np.all(np.diff(x) > 0)


@pytest.mark.parametrize("case", ["K1/K2=0.1, rigid, L=8", "nu=0.49, soft winkler"])
def test_the_default_solve_is_within_1e3_of_the_peak(case):
    # measured 4.8e-4 (K1/K2 = 0.1, L = 8h: 1.9e-3 with the former default P2) and 7.8e-6
    slab = CASES[case]
    sol = solve(slab, FORCE)
    assert sol.error_estimate is None and "levels" not in sol.info
    assert dense_error(sol, lambda x: series.floor_stress(slab, FORCE, x)) <= 1e-3


def test_a_loose_tolerance_is_cheaper_than_a_tight_one():
    slab = CASES["K1/K2=0.1, rigid, L=8"]
    work = {}
    for rtol in (1e-2, 1e-3):
        sol = solve(slab, FORCE, rtol=rtol)
        # everything solved: every level and its check
        work[rtol] = sum(lv["n_dofs"] + lv["estimator"]["n_dofs"] for lv in sol.info["levels"])
        assert sol.error_estimate <= rtol
    # (unknowns are deterministic: the promise itself, no margin for noise needed) measured 9.2e3
    # against 1.2e4 on the hp mesh with load layers: 1e-2 is one P5 level at resolution 0.7, 1e-3
    # one P5 level at 0.94, where on the mesh graded towards the load 1e-2 was P3 (1.4e4) and 1e-3
    # took P5 and P6 (5.6e4)
    assert work[1e-2] < work[1e-3]
    assert len(sol.info["levels"]) == 1


def test_levels_are_logged_with_the_observed_order_and_the_total_time(caplog):
    slab = CASES["K1/K2=0.1, rigid, L=8"]
    with caplog.at_level(logging.INFO, logger="continuum.accuracy"):
        sol = solve(slab, FORCE, order=3, rtol=1e-3, resolution=0.3)  # fixed order, a coarse start: h-levels
    lines = [r.getMessage() for r in caplog.records if r.name == "continuum.accuracy"]
    levels = sol.info["levels"]
    assert len(levels) >= 2 and len(lines) == len(levels) + 1
    assert all(f"level {i + 1}: P3" in line for i, line in enumerate(lines[:-1]))
    assert "observed order" in lines[1] and "s in all" in lines[-1]
    # the order observed between levels: the estimates fall as resolution**-p
    p = levels[1]["observed_order"]
    e0, e1 = levels[0]["error_estimate"], levels[1]["error_estimate"]
    assert e0 / e1 == pytest.approx((levels[1]["resolution"] / levels[0]["resolution"]) ** p)
    assert sol.info["timings"]["total_all_levels"] >= sum(lv["seconds"] + lv["estimator"]["seconds"] for lv in levels)


def test_the_order_for_rtol_and_without():
    sol = solve(CASES["lattice, rigid, L=4"], resolution=0.5)
    assert sol.info["order"] == 3 and sol.error_estimate is None
    for key in ("h_min", "h_max", "n_elements", "n_dofs", "order", "solver", "formulation"):
        assert key in sol.info
    assert set(sol.info["timings"]) >= {"mesh", "assemble", "solve", "total"}
    # with rtol the first level is the cheapest (order, resolution) the error model predicts to meet it
    slab = CASES["lattice, rigid, L=4"]
    for rtol in (1e-2, 1e-5):
        k, r = plan_level(slab, rtol, KNOB_ORDERS)
        assert predicted_error(slab, k, r) <= rtol * (1 + 1e-9)
        sol = solve(slab, FORCE, rtol=rtol)
        assert (sol.info["levels"][0]["order"], sol.info["levels"][0]["resolution"]) == (k, pytest.approx(r))
    # a loose tolerance takes a low order, a tight one a high order
    assert plan_level(slab, 1e-2, KNOB_ORDERS)[0] == 3 and plan_level(slab, 1e-5, KNOB_ORDERS)[0] == 6
    # a narrow fan (K1/K2 = 0.01) chooses from the same orders: P3 on the graded mesh, P5, P6 on the hp one
    with pytest.warns(UserWarning, match="close to singular"):
        narrow = Slab(4.0, 1.0, Material.lattice(0.01, 1.0))
    assert knob_orders(narrow) == KNOB_ORDERS
    assert accuracy.family(narrow, 3) == "graded" and accuracy.family(narrow, 6) == "hp"


def _narrow(width):
    with pytest.warns(UserWarning, match="close to singular"):
        return Slab(width, 1.0, Material.lattice(0.01, 1.0))


def _work(sol):
    """Unknowns solved: every level and its check."""
    return sum(lv["n_dofs"] + lv["estimator"]["n_dofs"] for lv in sol.info["levels"])


def test_a_narrow_fan_meets_a_tight_rtol_on_the_hp_mesh():
    # K1/K2 = 0.01 at rtol = 1e-4: the graded P3 path converged at order 0.7 and stopped at the
    # work budget (est 2.9e-4 after 138 000 unknowns at L = 8h); P6 on the hp mesh meets it at once
    slab = _narrow(3.0)
    sol = solve(slab, FORCE, rtol=1e-4)
    true = dense_error(sol, lambda x: series.floor_stress(slab, FORCE, x))
    assert sol.info["rtol_met"] and true <= 1e-4 and 0.5 <= sol.error_estimate / true <= 2.0
    assert [(lv["order"], lv["mesh_family"]) for lv in sol.info["levels"]] == [(6, "hp")]


def test_loose_tolerances_take_one_level_on_narrow_and_anisotropic_fans():
    # the error model's fan factor: K1/K2 = 0.1 at rtol = 1e-2 took two P3 levels (its error at the
    # first was 2.3 times the prediction) and cost more time than rtol = 1e-3 (one P5 level); a
    # narrow fan's 1e-2 took two graded P3 levels from resolution 0.15 (error 10 times the model)
    for slab in (Slab(4.0, 1.0, Material.lattice(0.1, 1.0), floor=Floor.frictionless()), _narrow(3.0)):
        sols = {rtol: solve(slab, FORCE, rtol=rtol) for rtol in (1e-2, 1e-3)}
        assert all(len(s.info["levels"]) == 1 and s.info["rtol_met"] for s in sols.values())
        assert _work(sols[1e-2]) < _work(sols[1e-3])


def test_p_refinement_onto_the_check_is_planned_and_reuses_it(monkeypatch):
    slab = CASES["lattice, rigid, L=4"]
    # after a P5 level (checked by P6) at resolution 1 that missed rtol, P6 on the same mesh is
    # predicted to meet it: that level costs only its own check (P7), cheaper than any other
    rtol = predicted_error(slab, 6, 1.0) * 1.01
    assert plan_level(slab, rtol, KNOB_ORDERS, 1.0, after=(5, 1.0, 6)) == (6, 1.0)
    # and the solve takes it: a model too optimistic about P5 makes the first level P5 and miss
    # (and right about P6 on that mesh)
    monkeypatch.setitem(accuracy.HP_ERROR_AT_1, 5, 2e-5)
    monkeypatch.setitem(accuracy.HP_ERROR_AT_1, 6, 2e-6)
    sol = solve(slab, FORCE, rtol=1e-4)
    levels = sol.info["levels"]
    assert [lv["order"] for lv in levels] == [5, 6] and levels[1]["reused_check"]
    assert levels[1]["resolution"] == levels[0]["resolution"] and levels[1]["seconds"] == 0.0
    assert levels[1]["n_dofs"] == levels[0]["estimator"]["n_dofs"]
    true = dense_error(sol, lambda x: series.floor_stress(slab, FORCE, x))
    assert sol.info["rtol_met"] and true <= 1e-4 and 0.5 <= sol.error_estimate / true <= 2.0


# ------------------------------------------------------------------ clamped and free walls
# The wall/floor corner of a clamped or free wall can carry a stress singularity (clamped wall on a
# substrate of another material or on a Winkler floor, free wall on a rigid floor): the norm rtol
# controls then leaves out 0.2 h next to each wall.  Every corner of such a wall (with the floor,
# the free top, a substrate's base) is graded, so that none slows the convergence elsewhere.
WALLED = {
    "clamped, soft substrate": Slab(4.0, 1.0, Material.lattice(1.0, 1.0), walls="clamped",
                                    floor=Floor.substrate(Material.isotropic(0.2, 0.3), 0.5)),
    "nu=0.49, clamped, rigid": Slab(4.0, 1.0, Material.isotropic(1.0, 0.49), walls="clamped"),
    "free, rigid": Slab(4.0, 1.0, Material.lattice(1.0, 1.0), walls="free"),
}


@functools.lru_cache(maxsize=None)
def walled_reference(case):
    return solve_once(WALLED[case], FORCE, 4, 2.0)  # much finer: within 2e-5 of resolution 3 (benchmarks/fe_knob.py)


@pytest.mark.parametrize("rtol", [1e-2, 1e-3])
@pytest.mark.parametrize("case", list(WALLED))
def test_walled_slabs_meet_rtol_with_an_honest_estimate(case, rtol):
    slab = WALLED[case]
    sol = solve(slab, FORCE, rtol=rtol)
    assert wall_margin(slab) == 0.2 and sol.info["accuracy"]["x_max"] == pytest.approx(2.0 - 0.2)
    ref = walled_reference(case)
    true = dense_error(sol, ref.floor_stress, ref)
    assert sol.info["rtol_met"] and sol.error_estimate <= rtol and true <= rtol
    assert 0.5 <= sol.error_estimate / true <= 2.0


def test_clamped_corner_floor_stress_is_the_interface_stress():
    # a substrate of the slab's own material: (+-L/2, 0) is a smooth point of the clamped wall,
    # where the floor trace must agree with the stress of the field (before the wall's share was
    # taken out of the corner node's reaction it was off by 2% of the peak and rang over 3 elements)
    slab = Slab(4.0, 1.0, Material.lattice(1.0, 1.0), walls="clamped",
                floor=Floor.substrate(Material.lattice(1.0, 1.0), 0.5))
    sol = solve_once(slab, PointForce(), 3, 1.0)
    x = np.array([-2.0, -1.98, -1.95, 1.95, 1.98, 2.0])
    direct = sol.stress(np.column_stack([x, np.zeros_like(x)]))[:, 1]
    peak = np.abs(sol.floor_stress(np.array([0.0])))[0]
    assert np.max(np.abs(sol.floor_stress(x) - direct)) <= 2e-4 * peak  # measured 2e-5


def test_the_work_budget_stops_refinement_with_a_warning():
    slab = WALLED["clamped, soft substrate"]
    with pytest.warns(ToleranceNotReachedWarning, match=r"max_dofs=20000: estimated floor-stress error") as rec:
        sol = solve(slab, rtol=1e-6, max_dofs=20_000)
    assert f"{sol.error_estimate:.3g}" in str(rec[0].message)
    assert not sol.info["rtol_met"] and sol.error_estimate > 1e-6
    # every solve, the checks (one order up, on the same mesh) included, within the budget
    # (here the first level predicted for 1e-6 is already cut down to the budget: the only one)
    assert all(lv["estimator"]["n_dofs"] <= 20_000 for lv in sol.info["levels"]) and len(sol.info["levels"]) >= 1
    # the budget is checked on the mesh before assembly: the prediction is the exact count
    assert predicted_dofs(slab, sol.info["order"], sol.info["resolution"], {}) == sol.info["n_dofs"]
    with pytest.raises(ValueError, match="max_dofs"):
        solve(slab, rtol=1e-2, max_dofs=10)
    with pytest.raises(ValueError, match="max_dofs"):
        solve(slab, max_dofs=10_000)


def _hp_floor_error(slab, order, resolution):
    """Max |error| / peak of one hp solve over its dense floor points, against the series."""
    sol = solve_once(slab, FORCE, order, resolution, family="hp")
    x = dense_floor_x(slab, sol, order=order, uniform=4001)
    ref = series.floor_stress(slab, FORCE, x)
    return float(np.max(np.abs(sol.floor_stress(x) - ref)) / np.max(np.abs(ref)))


def test_the_hp_p3_error_of_an_anisotropic_fan_falls_at_every_refinement():
    # K1/K2 = 0.1: the floor stress peaks at the fan's foot; with the hp mesh's band one element
    # wide the P3 error there depended on where the floor nodes fell: 1.8e-2, 1.9e-2, 7.7e-3,
    # 8.7e-3, 1.5e-3 at these resolutions (rising twice); with the band as wide as the fan it
    # falls at every step, and stays below the error model the rtol planner uses
    slab = CASES["K1/K2=0.1, rigid, L=8"]
    res = (0.7, 1.0, 1.25, 1.5, 2.0)
    err = [_hp_floor_error(slab, 3, r) for r in res]
    assert all(b < a / 1.2 for a, b in zip(err, err[1:])), err
    assert all(e <= predicted_error(slab, 3, r) for e, r in zip(err, res)), err
