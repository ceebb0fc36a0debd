"""One meaning per name: gravity per particle (micro) versus per unit area (continuum) and
their conversion, the AMG tolerance of micro.solve spelled amg_rtol, compact reprs."""

import dataclasses
import math
import warnings

import numpy as np
import pytest

import micro
from continuum import Material, PointForce, Slab, series, solve


@pytest.fixture(scope="module")
def lattice():
    return micro.slab_lattice(8, aspect=2.0)


def test_body_force_of_a_lattice_carries_its_weight_to_the_floor(lattice):
    """A lattice under a weight per particle and its equivalent slab under micro.body_force
    of it put the same total force on the floor: the network's from its reactions, the
    series' and the FE's from theirs."""
    w, F = 0.3, 1.0
    sol = micro.solve(lattice, force=F, gravity=w)
    total = float(sol.floor_forces()[1].sum())
    assert total == pytest.approx(-(F + w * lattice.n_particles), rel=1e-13)
    slab = dataclasses.replace(micro.equivalent_slab(lattice), gravity=micro.body_force(w, lattice))
    assert series.solve(slab, PointForce(F, 90.0)).floor_force == pytest.approx(total, rel=1e-13)
    assert solve(slab, PointForce(F, 90.0), order=2, resolution=0.5).floor_force == pytest.approx(total, rel=1e-10)


def test_body_force_bulk_density_and_its_inverse(lattice):
    w = 0.3
    cell = math.sqrt(3) / 2  # area per particle of the triangular lattice, d = 1
    assert micro.body_force(w) == pytest.approx(w / cell, rel=1e-15)
    assert micro.weight_per_particle(micro.body_force(w)) == pytest.approx(w, rel=1e-15)
    # the whole-network form differs from the bulk density by the cells outside the slab
    # (the bottom row's and half the top row's): N cell / (L h), 19 % at 8 rows
    L, h = micro.equivalent.equivalent_width(lattice), micro.equivalent.equivalent_height(lattice)
    assert micro.body_force(w, lattice) / micro.body_force(w) == pytest.approx(
        lattice.n_particles * cell / (L * h), rel=1e-13)
    big = micro.slab_lattice(64, aspect=2.0)
    assert abs(micro.body_force(w, big) / micro.body_force(w) - 1) < 0.05
    with pytest.raises(ValueError, match="weight"):
        micro.body_force(-1.0)


def test_packing_body_force_is_its_weight_spread_over_its_slab():
    pk = micro.hexagonal_packing(9, 5)
    slab = micro.equivalent_slab(pk)
    expected = pk.gravity * np.asarray(pk.weight).sum() / (slab.width * slab.height)
    assert micro.body_force(pk.gravity, pk) == pytest.approx(expected, rel=1e-13)


def test_gravity_spelled_by_its_meaning_in_both_packages(lattice):
    a = micro.solve(lattice, force=1.0, gravity=0.2)
    b = micro.solve(lattice, force=1.0, weight=0.2)
    assert np.array_equal(a.bond_forces, b.bond_forces)
    with pytest.raises(ValueError, match="weight=.*gravity=.*give one"):
        micro.solve(lattice, gravity=0.2, weight=0.2)
    m = Material.lattice(1.0, 1.0)
    assert Slab(4.0, 1.0, m, body_force=0.5) == Slab(4.0, 1.0, m, gravity=0.5)
    assert dataclasses.replace(Slab(4.0, 1.0, m, body_force=0.5), width=3.0).gravity == 0.5
    with pytest.raises(ValueError, match="body_force=.*gravity=.*give one"):
        Slab(4.0, 1.0, m, gravity=0.5, body_force=0.5)
    # a bad value is named as the caller spelled it
    with pytest.raises(ValueError, match="body_force must be"):
        Slab(4.0, 1.0, m, body_force=-1.0)
    with pytest.raises(ValueError, match="weight must be"):
        micro.solve(lattice, weight=-1.0)


def test_amg_tolerance_is_amg_rtol_and_rtol_is_deprecated(lattice):
    pytest.importorskip("pyamg")
    ref = micro.solve(lattice, angle=70.0, solver="splu")
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        new = micro.solve(lattice, angle=70.0, solver="amg", amg_rtol=1e-12)
    with pytest.warns(DeprecationWarning, match="amg_rtol"):
        old = micro.solve(lattice, angle=70.0, solver="amg", rtol=1e-12)
    assert np.array_equal(new.bond_forces, old.bond_forces)
    assert np.abs(new.bond_forces - ref.bond_forces).max() <= 1e-9 * np.abs(ref.bond_forces).max()
    with pytest.raises(ValueError, match="amg_rtol"):
        micro.solve(lattice, solver="amg", amg_rtol=-1.0)
    # a relative residual of 1 is met by u = 0: such a tolerance would pass the balance check
    # with any answer (amg_rtol=2 gave bond forces off by half the load)
    for bad in (1.0, 2.0):
        with pytest.raises(ValueError, match=r"amg_rtol must be in \[2\.22\d*e-16, 1\.0\)"):
            micro.solve(lattice, solver="amg", amg_rtol=bad)


def _short(text):
    return "\n" not in text and len(text) < 400 and "array(" not in text


def test_reprs_are_one_line_summaries(lattice):
    sol = micro.solve(lattice, force=1.0, gravity=0.1)
    r = repr(sol)
    assert _short(r) and r.startswith("MicroSolution(harmonic, 100 particles")
    assert "floor force -11," in r and "solver=" in r  # -(1 + 100 * 0.1)
    slab = Slab(4.0, 1.0, Material.lattice(1.0, 1.0))
    fe = solve(slab, PointForce(1.0, 90.0), rtol=0.05)
    r = repr(fe)
    assert _short(r) and "floor force -1;" in r and f"{fe.info['n_dofs']} dofs" in r and "rtol 0.05" in r
    r = repr(series.solve(slab, PointForce(1.0, 90.0)))
    assert _short(r) and r.startswith("SeriesSolution(") and "floor force -1;" in r and "modes" in r
    pk = micro.hexagonal_packing(9, 5)
    psol = micro.solve(pk, force=2.0)
    r = repr(psol)
    assert _short(r) and r.startswith(f"PackingSolution({pk.n_particles} disks")
    assert f"floor force {float(psol.floor_forces()[1].sum()):.6g};" in r and "increments" in r


def test_network_and_packing_reprs_are_one_line_summaries():
    net = micro.triangular_lattice(11, 4, disorder=0.01, seed=3)
    r = repr(net)
    assert _short(r) and f"{len(net.positions)} particles, {len(net.bonds)} bonds" in r
    assert "disorder=0.01" in r and "seed=3" in r
    pk = micro.hexagonal_packing(9, 5)
    r = repr(pk)
    assert _short(r) and r.startswith(f"Packing(hexagonal, {pk.n_particles} particles, {pk.n_bonds} contacts")
    assert f"friction={pk.friction:g}" in r
