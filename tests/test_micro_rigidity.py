"""The compiled pebble game (micro.rigidity) against the plain one it replaced and
against the null space of the rigidity matrix."""

import numpy as np
import scipy.linalg as sl

import micro
from micro import boundary as bd
from micro.rigidity import floppy_particles


class _ReferenceGame:
    """The plain pebble game (lists and sets, one ground for everything), as it was."""

    def __init__(self, n):
        self.pebbles = [2] * n
        self.out = [[] for _ in range(n)]

    def find(self, start, blocked):
        out, peb = self.out, self.pebbles
        seen = {blocked, start}
        parent = {start: None}
        stack = [start]
        while stack:
            a = stack.pop()
            for b in out[a]:
                if b in seen:
                    continue
                seen.add(b)
                parent[b] = a
                if peb[b] > 0:
                    peb[b] -= 1
                    peb[start] += 1
                    while parent[b] is not None:
                        a2 = parent[b]
                        out[a2].remove(b)
                        out[b].append(a2)
                        b = a2
                    return True
                stack.append(b)
        return False

    def add(self, u, v):
        while self.pebbles[u] < 2 and self.find(u, v):
            pass
        while self.pebbles[v] < 2 and self.find(v, u):
            pass
        if self.pebbles[u] + self.pebbles[v] < 4:
            return
        self.pebbles[u] -= 1
        self.out[u].append(v)


def reference_floppy(N, bonds, supported):
    g0, g1 = N, N + 1
    both = np.flatnonzero(supported.all(axis=1))
    one = np.flatnonzero(supported.any(axis=1) & ~supported.all(axis=1))
    n = N + 2 + len(one)
    game = _ReferenceGame(n)
    game.add(g0, g1)
    for p in both:
        game.add(int(p), g0)
        game.add(int(p), g1)
    for j, p in enumerate(one):
        game.add(N + 2 + j, g0)
        game.add(N + 2 + j, g1)
        game.add(int(p), N + 2 + j)
    for i, j in bonds:
        game.add(int(i), int(j))
    while game.pebbles[g0] < 2 and game.find(g0, g1):
        pass
    while game.pebbles[g1] < 2 and game.find(g1, g0):
        pass
    inn = [[] for _ in range(n)]
    for a, targets in enumerate(game.out):
        for b in targets:
            inn[b].append(a)
    floppy = np.zeros(n, dtype=bool)
    stack = [a for a in range(n) if a not in (g0, g1) and game.pebbles[a] > 0]
    floppy[stack] = True
    while stack:
        b = stack.pop()
        for a in inn[b]:
            if not floppy[a] and a not in (g0, g1):
                floppy[a] = True
                stack.append(a)
    return floppy[:N]


def null_space_floppy(positions, bonds, supported):
    """Particles moved by some mechanism: the null space of the dense rigidity matrix."""
    N = len(positions)
    d = positions[bonds[:, 1]] - positions[bonds[:, 0]]
    d /= np.linalg.norm(d, axis=1)[:, None]
    held = np.flatnonzero(supported.ravel())
    R = np.zeros((len(bonds) + len(held), 2 * N))
    i = np.arange(len(bonds))
    for k in range(2):
        R[i, 2 * bonds[:, 0] + k] = -d[:, k]
        R[i, 2 * bonds[:, 1] + k] = d[:, k]
    R[len(bonds) + np.arange(len(held)), held] = 1.0
    ns = sl.null_space(R, rcond=1e-9)
    return np.abs(ns).reshape(N, 2, -1).max(axis=(1, 2)) > 1e-8 if ns.size else np.zeros(N, bool)


def _cases(count):
    rng = np.random.default_rng(12)
    for seed in range(count):
        net = micro.triangular_lattice(8 + seed % 5, 6 + seed % 3, disorder=0.02, seed=seed)
        # dilute from 10 % (well rigid) to 45 % (beyond rigidity percolation)
        bonds = net.bonds[rng.random(net.n_bonds) > rng.uniform(0.1, 0.45)]
        floor, walls = [("rigid", "roller"), ("frictionless", "roller"), ("rigid", "free")][seed % 3]
        fixed, _, spring = bd.constraints(net, bd.floor_model(floor), walls)
        yield net, bonds, fixed | (spring > 0)


def test_same_floppy_sets_as_the_reference_game_and_the_null_space():
    n_floppy = n_residue = n_cases = 0
    for net, bonds, sup in _cases(60):
        fl, info = floppy_particles(net.n_particles, bonds, sup, return_info=True)
        np.testing.assert_array_equal(fl, reference_floppy(net.n_particles, bonds, sup))
        if n_cases % 5 == 0:
            np.testing.assert_array_equal(fl, null_space_floppy(net.positions, bonds, sup))
        n_cases += 1
        n_floppy += fl.sum()
        n_residue += info["residue"]
    # the cases exercise the residue game, not only the growth, and have floppy parts
    assert n_floppy > 500 and n_residue > n_floppy


def test_concurrent_bars_to_one_particle_leave_a_rotation():
    # a rigid triangle hung from a single held particle by three bars: it turns about it
    pos = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 1.2], [1.4, 2.0], [5.0, 0.0]])
    bonds = np.array([[1, 2], [2, 3], [1, 3], [0, 1], [0, 2], [0, 3], [4, 3]])
    sup = np.zeros((5, 2), bool)
    sup[0] = True
    sup[4, 1] = True
    fl = floppy_particles(5, bonds, sup)
    np.testing.assert_array_equal(fl, [False, True, True, True, True])
    np.testing.assert_array_equal(fl, null_space_floppy(pos, bonds, sup))
    np.testing.assert_array_equal(fl, reference_floppy(5, bonds, sup))


def test_a_paper_network_beyond_the_old_limit_solves():
    # 4e5 particles (the plain game stopped at 3e5 and left floppy modes to the factorisation)
    net = micro.triangular_lattice(700, 600, disorder=0.02, cutoff=1.02, seed=5)
    fixed, _, spring = bd.constraints(net, bd.floor_model("rigid"), "roller")
    fl, info = floppy_particles(net.n_particles, net.bonds, fixed | (spring > 0), return_info=True)
    assert info["grown"] + info["residue"] == net.n_particles and fl.sum() <= info["residue"]
    assert 0 < fl.sum() < 1e-3 * net.n_particles
