"""Generic rigidity of a pinned bar network: the 2D pebble game.

Which particles of a network are rigidly held by the boundary?  For bars in generic
positions (disordered networks) this is combinatorial (Laman's theorem) and the pebble
game of Jacobs & Hendrickson (J. Comput. Phys. 137, 346, 1997) decides it exactly in
about ``O(N B)`` worst case and near-linear time in practice.

The boundary is a rigid "ground" body: two anchor nodes joined by a bar.  A particle
held in both directions is tied to both anchors (a rigid triangle); a single held
direction (roller wall, one floor spring) is a bar to an extra anchor node that is
itself tied rigidly to the ground.  After every bar has been played, the ground is
pinned (its three rigid-body pebbles held) and every particle from which a free pebble
can still be reached has a motion relative to the ground: it is *floppy*.

For networks in generic position, unloaded floppy particles carry no force, so they
are removed from the solve (:mod:`micro.rattlers`).  Perfect lattices are special
(collinear rows) and rigid anyway; they skip this test.
"""

from __future__ import annotations

import numpy as np


class _PebbleGame:
    def __init__(self, n):
        self.pebbles = [2] * n
        self.out = [[] for _ in range(n)]

    def _find(self, start, blocked):
        """Move a free pebble to ``start`` along a directed path avoiding ``blocked``."""
        out, peb = self.out, self.pebbles
        seen = set(blocked)
        seen.add(start)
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
                    # reverse the path start -> ... -> b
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
        peb = self.pebbles
        while peb[u] < 2 and self._find(u, (v,)):
            pass
        while peb[v] < 2 and self._find(v, (u,)):
            pass
        if peb[u] + peb[v] < 4:
            return False
        peb[u] -= 1
        self.out[u].append(v)
        return True


def floppy_particles(n_particles, bonds, supported) -> np.ndarray:
    """(N,) bool: particles not rigidly connected to the boundary (generic rigidity).

    Parameters
    ----------
    n_particles : int
    bonds : (B, 2) int
        Bars between particles.
    supported : (N, 2) bool
        Directions held by the boundary (fixed dof or floor spring).
    """
    N = n_particles
    supported = np.asarray(supported, dtype=bool)
    g0, g1 = N, N + 1
    both = np.flatnonzero(supported.all(axis=1))
    one = np.flatnonzero(supported.any(axis=1) & ~supported.all(axis=1))
    n_nodes = N + 2 + len(one)
    game = _PebbleGame(n_nodes)
    game.add(g0, g1)
    for p in both:
        game.add(int(p), g0)
        game.add(int(p), g1)
    for j, p in enumerate(one):
        a = N + 2 + j
        game.add(a, g0)
        game.add(a, g1)
        game.add(int(p), a)
    for i, j in np.asarray(bonds, dtype=np.int64):
        game.add(int(i), int(j))
    # pin the ground: hold three pebbles on g0, g1
    while game.pebbles[g0] < 2 and game._find(g0, (g1,)):
        pass
    while game.pebbles[g1] < 2 and game._find(g1, (g0,)):
        pass
    # nodes that can reach a free pebble (other than the ground's) move relative to the ground
    inn = [[] for _ in range(n_nodes)]
    for a, targets in enumerate(game.out):
        for b in targets:
            inn[b].append(a)
    floppy = np.zeros(n_nodes, dtype=bool)
    stack = [a for a in range(n_nodes) if a not in (g0, g1) and game.pebbles[a] > 0]
    for a in stack:
        floppy[a] = True
    while stack:
        b = stack.pop()
        for a in inn[b]:
            if not floppy[a] and a not in (g0, g1):
                floppy[a] = True
                stack.append(a)
    return floppy[:N]
