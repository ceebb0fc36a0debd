"""Finite-element floor stress against the semi-analytical series: measured orders of convergence.

Error: max over x/h in {0, 0.5, 1} of |sigma_FE - sigma_series|, relative to the peak |sigma_series|.
``resolution`` scales every element size by 1/resolution (graded meshes, see continuum.resolution).
Measured on these cases (L = 2.5 h, vertical force, benchmarks and tests/README numbers in the
module docstrings): P2 from resolution 0.5 to 1: order 1.8-2.3 (the theory for the stress of P2 is 2);
P3 from 1 to 2: order 3.1-4.2 (theory 3; the consistent traction recovery gains a little).
The asserted bounds (1.5 and 2.5) leave room for the pre-asymptotic scatter only.
"""

import numpy as np
import pytest

from continuum import Floor, Material, PointForce, Slab, series, solve

X = np.array([0.0, 0.5, 1.0])
MATERIALS = {
    "lattice K1=K2 (isotropic)": Material.lattice(1.0, 1.0),
    "lattice K1/K2=0.2 (anisotropic)": Material.lattice(0.2, 1.0),
    "isotropic E, nu=0.3": Material.isotropic(1.0, 0.3),
}
FLOORS = {"rigid": Floor.rigid(), "frictionless": Floor.frictionless(), "winkler": Floor.winkler(2.0, 1.0)}
CASES = [(m, f) for m in MATERIALS for f in FLOORS]


def _error(slab, force, **kw):
    ref = series.floor_stress(slab, force, X)
    sol = solve(slab, force, **kw)
    return np.max(np.abs(sol.floor_stress(X) - ref)) / np.max(np.abs(ref))


@pytest.mark.parametrize("material, floor", CASES)
def test_p2_converges_at_second_order_and_the_default_meets_its_accuracy(material, floor):
    slab = Slab(2.5, 1.0, MATERIALS[material], floor=FLOORS[floor])
    force = PointForce(1.0, 90.0)
    coarse = _error(slab, force, order=2, resolution=0.5)
    fine = _error(slab, force, order=2, resolution=1.0)
    assert fine < 1e-3 and _error(slab, force) < 1e-3  # the default solve: order 3, resolution 1
    assert np.log2(coarse / fine) >= 1.5


@pytest.mark.parametrize("material, floor", CASES)
def test_p3_converges_at_third_order(material, floor):
    slab = Slab(2.5, 1.0, MATERIALS[material], floor=FLOORS[floor])
    force = PointForce(1.0, 90.0)
    e1 = _error(slab, force, order=3, resolution=1.0)
    e2 = _error(slab, force, order=3, resolution=2.0)
    assert e1 < 2e-4
    assert np.log2(e1 / e2) >= 2.5


def test_oblique_force_converges_too():
    slab = Slab(2.5, 1.0, Material.lattice(0.5, 1.0), floor=Floor.rigid())
    force = PointForce(1.0, 60.0)
    e1 = _error(slab, force, order=3, resolution=1.0)
    e2 = _error(slab, force, order=3, resolution=2.0)
    assert e2 < 2e-5 and np.log2(e1 / e2) >= 2.5


def test_bulk_stress_converges_away_from_the_load():
    slab = Slab(2.5, 1.0, Material.lattice(1.0, 1.0))
    force = PointForce(1.0, 75.0)
    pts = np.array([[0.0, 0.5], [0.4, 0.3], [-0.8, 0.6], [1.0, 0.1]])
    ref = series.stress(slab, force, pts)
    errs = [np.max(np.abs(solve(slab, force, order=3, resolution=r).stress(pts) - ref)) for r in (1.0, 2.0)]
    assert errs[1] < 3e-4 * np.max(np.abs(ref))
    assert np.log2(errs[0] / errs[1]) >= 2.0
