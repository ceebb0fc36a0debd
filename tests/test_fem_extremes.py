"""Stability at the extremes: near-incompressible, near-singular, long/short slabs, soft/stiff
floors; bad input refused before it reaches gmsh or the sparse solver."""

import math
import warnings

import numpy as np
import pytest

from continuum import Floor, Material, NearSingularMaterialWarning, PointForce, Slab, series, solve

X = np.array([0.0, 0.5, 1.0])


def _err(sol, slab, force=PointForce(), x=X):
    ref = series.floor_stress(slab, force, x)
    return np.max(np.abs(sol.floor_stress(x) - ref)) / np.max(np.abs(ref))


@pytest.mark.parametrize("order", [1, 2])
def test_no_volumetric_locking_at_nu_0499(order):
    slab = Slab(2.5, 1.0, Material.isotropic(1.0, 0.499))
    mixed = solve(slab, order=order, resolution=0.5)
    locked = solve(slab, order=order, resolution=0.5, formulation="displacement")
    assert mixed.info["formulation"] == "mixed"  # chosen automatically
    e_mixed, e_locked = _err(mixed, slab), _err(locked, slab)
    # measured: P2 2e-4 vs 8e-2, P1 (MINI) 4e-3 vs 2.7 (P1 locks completely)
    assert e_mixed < (1e-3 if order == 2 else 1e-2)
    assert e_locked > 30 * e_mixed


def test_nu_04999_is_solved_correctly_in_the_bulk_too():
    slab = Slab(2.5, 1.0, Material.isotropic(1.0, 0.4999))
    sol = solve(slab, order=3)
    assert _err(sol, slab) < 2e-4
    pts = np.array([[0.3, 0.5], [-0.6, 0.2]])
    ref = series.stress(slab, PointForce(), pts)
    assert np.max(np.abs(sol.stress(pts) - ref)) < 1e-3 * np.max(np.abs(ref))


def test_near_singular_lattice_gives_the_double_peak_moving_to_the_characteristics():
    xs = np.linspace(0.0, 1.2, 241)
    peaks = []
    for K1 in (1e-1, 1e-2, 1e-3):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NearSingularMaterialWarning)
            m = Material.lattice(K1, 1.0)
        slab = Slab(3.0, 1.0, m)
        sol = solve(slab, order=3)
        s = sol.floor_stress(xs)
        # measured 1.5e-3 - 2.7e-3 of the peak (the mesh refines along the fans, see info["fan"])
        assert _err(sol, slab, x=xs) < 5e-3
        peaks.append(xs[np.argmin(s)])
        if K1 <= 1e-2:
            assert "fan" in sol.info
            assert abs(s[0]) < 0.01 * abs(s.min())  # double-peaked: almost nothing under the load
    dist = np.abs(np.array(peaks) - 1 / math.sqrt(3))
    assert dist[0] > dist[1] >= dist[2] and dist[2] < 0.01


def test_isostatic_limit_is_refused():
    with pytest.raises(ValueError, match="K1 must be > 0"):
        Material.lattice(0.0, 1.0)


@pytest.mark.parametrize("width, kw", [(1.0, dict(order=3)), (50.0, dict(order=3, resolution=0.5))])
def test_aspect_ratios_from_1_to_50(width, kw):
    slab = Slab(width, 1.0, Material.lattice(1.0, 1.0))
    x = X[X <= width / 2]
    sol = solve(slab, **kw)
    assert _err(sol, slab, x=x) < 1e-3
    assert sol.floor_reaction == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("k", [1e-4, 1e8])
def test_very_soft_and_very_stiff_floors(k):
    slab = Slab(3.0, 1.0, Material.lattice(1.0, 1.0), floor=Floor.winkler(k, k))
    sol = solve(slab, order=3)
    assert _err(sol, slab) < 2e-4
    if k < 1:  # a very soft floor spreads the load uniformly: -F/L
        assert np.allclose(sol.floor_stress(X), -1.0 / 3.0, rtol=1e-3)


SLAB = Slab(2.0, 1.0, Material.lattice(1.0, 1.0))


@pytest.mark.parametrize("kwargs, word", [
    (dict(order=7), "order"), (dict(order=0), "order"), (dict(order=2.0), "order"),
    (dict(rtol=0.0), "rtol"), (dict(rtol=float("nan")), "rtol"), (dict(rtol=2.0), "rtol"),
    (dict(resolution=-1.0), "resolution"), (dict(resolution=float("inf")), "resolution"),
    (dict(h_min=float("nan")), "h_min"), (dict(h_max=0.0), "h_max"), (dict(h_min=0.2, h_max=0.1), "h_min"),
    (dict(grading=-0.1), "grading"), (dict(solver="magic"), "solver"), (dict(formulation="x"), "formulation"),
    (dict(h_min=1e-6, h_max=1e-5), "elements"),
])
def test_bad_knobs_are_refused(kwargs, word):
    with pytest.raises(ValueError, match=word):
        solve(SLAB, **kwargs)


def test_bad_problem_and_queries_are_refused():
    with pytest.raises(ValueError, match="slab"):
        solve("slab")
    with pytest.raises(ValueError, match="force"):
        solve(SLAB, 1.0)
    for bad in (dict(magnitude=0.0), dict(magnitude=-1.0), dict(angle=0.0), dict(angle=180.0),
                dict(angle=float("nan"))):
        with pytest.raises(ValueError):
            PointForce(**bad)
    with pytest.raises(ValueError, match="depth"):
        Floor.substrate(Material.lattice(1.0, 1.0), 0.0)
    sol = solve(SLAB, resolution=0.3)
    with pytest.raises(ValueError, match="x must"):
        sol.floor_stress([0.0, 1.5])
    with pytest.raises(ValueError, match="finite"):
        sol.floor_stress([np.nan])
    with pytest.raises(ValueError, match="points must"):
        sol.stress([[0.0, 1.5]])
    with pytest.raises(ValueError, match="shape"):
        sol.stress([0.0, 0.5])


def test_solvers_agree():
    from core.linsolve import available

    ref = solve(SLAB, resolution=0.5, solver="spsolve").floor_stress(X)
    for name in available():
        s = solve(SLAB, resolution=0.5, solver=name)
        assert s.info["solver"] == name
        assert np.max(np.abs(s.floor_stress(X) - ref)) < 1e-9


@pytest.mark.parametrize("slab_nu, sub_nu", [(0.499, 0.3), (0.3, 0.4999)])
def test_nearly_incompressible_slab_or_substrate(slab_nu, sub_nu):
    # each region gets its own pressure field (the pressure jumps across the interface)
    slab = Slab(3.0, 1.0, Material.isotropic(1.0, slab_nu), floor=Floor.substrate(Material.isotropic(2.0, sub_nu), 0.5))
    force = PointForce(1.0, 70.0)
    sol = solve(slab, force, order=3)
    assert [r.split.mixed for r in sol._fe.regions] == [slab_nu > 0.45, sub_nu > 0.45]
    assert _err(sol, slab, force) < 1e-4


def test_rtol_with_a_fixed_mesh_is_refused():
    with pytest.raises(ValueError, match="rtol chooses"):
        solve(SLAB, rtol=1e-3, h_max=0.1)
