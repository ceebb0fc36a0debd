"""The scripting interface of the README, spelled exactly as users' scripts spell it.

Each call is checked against a law it must obey (balance, symmetry, an independent
reference), so that a change that keeps a name but breaks its meaning fails here.
"""

import math

import numpy as np
import pytest

import compare
import micro
from continuum import Floor, Material, PointForce, Slab, series, solve


def test_continuum_interface():
    m = Material.lattice(1.0, 1.0)
    assert m.is_isotropic
    for mat in (Material.isotropic(1.0, 0.3), Material.orthotropic(2.0, 1.0, 0.3, 0.5), m):
        assert np.all(np.linalg.eigvalsh(mat.matrix) > 0)
    floors = [Floor.rigid(), Floor.frictionless(), Floor.winkler(10.0, 5.0), Floor.substrate(m, 0.5)]
    assert [f.kind for f in floors] == ["rigid", "frictionless", "winkler", "substrate"]

    L, h = 4.0, 1.0
    slab = Slab(width=L, height=h, material=m, floor=Floor.rigid(), walls="roller")
    force = PointForce(magnitude=1.0, angle=90.0)
    sol = solve(slab, force, order=2, rtol=None)
    x = np.array([0.0, 0.5, 1.0])
    ref = series.floor_stress(slab, force, x)
    fe = sol.floor_stress(x)
    assert fe.shape == (3,) and np.all(ref < 0)              # tension positive: the floor is pressed
    assert np.max(np.abs(fe - ref)) < 1e-3 * np.max(np.abs(ref))
    # the floor carries the whole load
    xs = np.linspace(-L / 2, L / 2, 4001)
    total = np.trapezoid(series.floor_stress(slab, force, xs), xs)
    assert total == pytest.approx(-1.0, abs=1e-6)
    pts = np.array([[0.3, 0.5], [-0.3, 0.5]])
    s = sol.stress(pts)
    assert s.shape == (2, 3)
    # columns sxx, szz, sxz: mirror symmetry flips the sign of sxz only
    np.testing.assert_allclose(s[0, :2], s[1, :2], rtol=1e-10)
    assert s[0, 2] == pytest.approx(-s[1, 2], rel=1e-10)
    np.testing.assert_allclose(s, series.stress(slab, force, pts), rtol=0, atol=2e-3 * np.abs(ref).max())


def test_micro_interface():
    net = micro.triangular_lattice(21, 10, K1=1.0, K2=1.0, disorder=0.0, cutoff=None, seed=None)
    assert net.positions.shape[1] == 2 and net.bonds.shape[1] == 2
    sol = micro.solve(net, force=1.0, angle=90.0, floor="rigid", walls="roller",
                      one_sided=False, gravity=0.0)
    assert sol.bond_forces.shape == (len(net.bonds),)
    x, fz = sol.floor_forces()
    assert fz.sum() == pytest.approx(-1.0, abs=1e-10)      # the slab presses the floor down
    # x is measured from the loaded particle, so a vertical load gives a symmetric profile
    order = np.argsort(x)
    np.testing.assert_allclose(x[order], -x[order][::-1], atol=1e-12)
    np.testing.assert_allclose(fz[order], fz[order][::-1], atol=1e-12)
    assert np.all(sol.bond_forces[np.abs(sol.bond_forces) > 1e-9].min() < 0)   # compressive somewhere

    comp = micro.compress(net, strain=0.01)
    # a uniform isotropic compression of a perfect lattice: every bond in equal compression
    k = net.stiffness
    np.testing.assert_allclose(comp.bond_forces, -0.01 * k * net.rest_length, rtol=1e-10)


def test_compare_interface():
    net = micro.triangular_lattice(41, 24)
    sol = micro.solve(net, force=1.0, angle=90.0)
    zc = 0.5 + 12 * math.sqrt(3) / 2 * 0.5       # mid-height, far from floor and load
    xs = np.linspace(net.positions[:, 0].min() - 3, net.positions[:, 0].max() + 3, 1201)
    xs = xs[(xs >= net.positions[:, 0].min()) & (xs <= net.positions[:, 0].max())]
    pts = np.column_stack([xs, np.full_like(xs, zc)])
    s = compare.coarse_grain(sol, pts, width=1.0, kernel="gaussian")
    assert s.shape == (len(xs), 3)
    # the stress at mid-height is compressive under the load, and sxz is odd in x
    mid = np.argmin(np.abs(xs))
    assert s[mid, 1] < 0
    assert abs(s[mid, 2]) < 1e-10 * abs(s[mid, 1]) + 1e-14


def test_mirror_walls_and_the_lattice_series():
    # the exact lattice Green's function equals the sparse solve with mirror walls
    net = micro.triangular_lattice(15, 8, K1=0.5, K2=1.0)
    x, fz = micro.solve(net, force=1.0, angle=60.0, floor="rigid", walls="mirror").floor_forces()
    xs, fzs = micro.series.floor_forces(15, 8, K1=0.5, K2=1.0, floor="rigid", force=1.0, angle=60.0)
    np.testing.assert_allclose(xs, x, atol=1e-12)
    np.testing.assert_allclose(fzs, fz, rtol=1e-10, atol=1e-12)
    assert fzs.sum() == pytest.approx(-math.sin(math.radians(60.0)), abs=1e-10)


def test_effective_moduli_of_the_perfect_lattice_are_cauchy_born():
    m = micro.effective_moduli(micro.triangular_lattice(12, 12, K1=0.5, K2=1.0))
    ref = Material.lattice(0.5, 1.0)
    for name in ("C11", "C22", "C12", "C66"):
        assert getattr(m, name) == pytest.approx(getattr(ref, name), rel=1e-6)


def test_one_sided_continuum_carries_load_and_weight():
    slab = Slab(width=8.0, height=2.5, material=Material.lattice(1.0, 1.0, one_sided=True),
                floor=Floor.rigid(), walls="roller", gravity=1.0)
    sol = solve(slab, PointForce(magnitude=1.5, angle=90.0))
    # the floor carries the point force and the weight of the slab (8 x 2.5 x 1)
    assert sol.floor_force == pytest.approx(-(1.5 + 20.0), rel=1e-8)


def test_coarse_grain_anywhere():
    net = micro.triangular_lattice(21, 10)
    sol = micro.solve(net, force=1.0)
    far = compare.coarse_grain(sol, [[0.0, 40.0], [60.0, 4.0]], width=1.0, kernel="gaussian")
    inside = compare.coarse_grain(sol, [[0.0, 4.0]], width=1.0, kernel="gaussian")
    assert np.all(np.isfinite(far)) and np.all(far == 0.0)     # beyond the kernel's reach
    assert inside[0, 1] < 0
