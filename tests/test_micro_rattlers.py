"""The compiled rattler analysis (micro.rattlers.find_floppy) against the plain numpy
fixed point it replaced, and the O(B) bond de-duplication of the pebble game."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

import micro
from micro import boundary as bd
from micro.rattlers import RANK_TOL, find_floppy
from micro.rigidity import _unique_bonds, floppy_particles


def _reference(N, bonds, n, supported):
    """The vectorised fixed point as it was: components reaching the ground, degree <= 1,
    the pebble game once, repeated until nothing changes; then the collinear particles."""
    alive = np.ones(N, bool)
    bond_alive = np.ones(len(bonds), bool)
    grounded = supported.any(axis=1)
    nn = np.stack([n[:, 0] ** 2, n[:, 0] * n[:, 1], n[:, 1] ** 2], axis=1)
    played = False
    while True:
        b = bonds[bond_alive]
        g = np.flatnonzero(grounded & alive)
        A = sp.coo_matrix((np.ones(len(b) + len(g)), (np.concatenate([b[:, 0], g]),
                                                      np.concatenate([b[:, 1], np.full(len(g), N)]))),
                          shape=(N + 1, N + 1))
        label = connected_components(A, directed=False)[1]
        reach = label[:N] == label[N]
        T = np.column_stack([np.bincount(b.ravel(), weights=np.repeat(nn[bond_alive][:, k], 2), minlength=N)
                             for k in range(3)])
        T[:, 0] += supported[:, 0]
        T[:, 2] += supported[:, 1]
        degree = np.bincount(b.ravel(), minlength=N) + supported.sum(axis=1)
        dead = alive & (~reach | (degree <= 1))
        if not dead.any() and not played:
            played = True
            dead = alive & floppy_particles(N, b, supported & alive[:, None])
        if not dead.any():
            break
        alive &= ~dead
        bond_alive &= alive[bonds[:, 0]] & alive[bonds[:, 1]]
    tr, det = T[:, 0] + T[:, 2], T[:, 0] * T[:, 2] - T[:, 1] ** 2
    return ~alive, bond_alive, np.flatnonzero(alive & (det < RANK_TOL * tr**2))


@pytest.mark.parametrize(("disorder", "cutoff", "keep", "floor", "walls"), [
    (0.02, 1.02, 1.0, "rigid", "roller"),   # the paper's network: a few rattlers
    (0.02, 1.02, 0.8, "rigid", "free"),     # diluted towards rigidity percolation
    (0.0, 1.5, 0.7, ("winkler", 0.3, 0.1), "roller"),  # a perfect lattice cut: collinear chains
    (0.05, 1.05, 0.75, "rigid", "clamped"),
    (0.0, 1.5, 0.62, "rigid", "free"),      # below percolation: nearly everything floppy
])
def test_compiled_rattlers_equal_the_numpy_fixed_point(disorder, cutoff, keep, floor, walls):
    rng = np.random.default_rng(7)
    net = micro.triangular_lattice(60, 45, disorder=disorder, cutoff=cutoff, seed=3)
    fixed, _, spring = bd.constraints(net, bd.floor_model(floor, net), walls)
    sup = fixed | (spring > 0)
    b = np.flatnonzero(rng.random(net.n_bonds) < keep)
    bonds, n = net.bonds[b], net.directions[b]
    removed, bond_alive, stab = _reference(net.n_particles, bonds, n, sup)
    for fl in (find_floppy(net.n_particles, bonds, n, sup),
               find_floppy(net.n_particles, bonds, None, sup, positions=net.positions)):
        np.testing.assert_array_equal(fl.removed, removed)
        np.testing.assert_array_equal(fl.bond_alive, bond_alive)
        np.testing.assert_array_equal(fl.stabilised, stab)
    assert 0 < removed.sum() < net.n_particles or keep == 1.0


def test_unique_bonds_drops_repeats_reversals_and_self_bonds_in_key_order():
    rng = np.random.default_rng(2)
    b = rng.integers(0, 40, size=(300, 2))
    lo, hi = _unique_bonds(40, b[:, 0].copy(), b[:, 1].copy())
    keep = b[b[:, 0] != b[:, 1]]
    key = np.unique(np.minimum(keep[:, 0], keep[:, 1]) * 40 + np.maximum(keep[:, 0], keep[:, 1]))
    np.testing.assert_array_equal(lo, key // 40)
    np.testing.assert_array_equal(hi, key % 40)


def test_find_floppy_without_directions_needs_positions():
    with pytest.raises(ValueError, match="positions"):
        find_floppy(3, np.array([[0, 1]]), None, np.ones((3, 2), bool))
