"""Floppy modes found on the graph, before anything is factorised.

A central-force network has a singular stiffness when some particles can move
without stretching a spring.  Three kinds are found here from the bond graph and the
bond directions alone, to a fixed point (removing one particle can make its neighbour
floppy).  The graph sweeps are compiled (numba, as the pebble game): one breadth-first
sweep from the ground and one queue of dangling particles reach the fixed point, since
both tests only fail more on a smaller network and taking off a particle with one bond
disconnects nothing; ``O(N + B)``, a fraction of the game's own time:

1. *Unsupported clusters and rattlers*: connected components of the bond graph that
   reach no constrained particle (floor, wall, floor spring, prescribed particle).
2. *Dangling particles*: at most one spring or constraint (a single bond with a free
   end carries no force).  They are removed with their bond.
3. *Collinear particles*: every spring and constraint of the particle lies along one
   line (a particle in the middle of a straight chain).  The motion perpendicular to
   that line stretches nothing to linear order; it is removed by a stabilising spring
   along that perpendicular, which carries no force unless a load acts across the
   line (then the problem has no static solution and the load is reported dropped).

4. *Generically floppy particles*: every particle not rigidly connected to the boundary
   by the pebble game (:mod:`micro.rigidity`: compiled, near-linear, any size), e.g. two
   rigid clusters joined by a single hinge particle.  Exact for disordered (generic)
   networks; on perfect lattices with cut bonds it finds every mechanism the bond graph
   implies (a generically floppy particle is floppy in every realisation).

Removed particles carry zero force.  Mechanisms of special positions only (parallel or
concurrent bars of a perfect lattice) are not found here; the solver then stops with a
clear ``SingularStiffnessError`` rather than a scipy traceback.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rigidity import _adjacency, _jit, floppy_particles

#: Directions whose 2x2 direction tensor has ``det < RANK_TOL * trace**2`` are collinear:
#: collinear to round-off, no more.  A stabilising spring on a particle whose bonds are only
#: nearly collinear (a disordered network's two-bond particle, ``det / trace**2`` of order
#: ``1e-9``) would carry a force of that order and leave the state unbalanced by it; such a
#: particle is solved as what it is, a stiff direction and a soft one.
RANK_TOL = 1e-14


@dataclass(frozen=True)
class FloppyModes:
    """Result of :func:`find_floppy`.

    Attributes
    ----------
    removed : (N,) bool
        Particles taken out of the solve (rattlers, dangling particles, unsupported
        clusters).
    bond_alive : (B,) bool
        Bonds (of the given set) still in the solve.
    stabilised : (S,) int
        Collinear particles given a stabilising spring.
    perpendicular : (S, 2)
        Unit vector of the floppy direction of each stabilised particle.
    """

    removed: np.ndarray
    bond_alive: np.ndarray
    stabilised: np.ndarray
    perpendicular: np.ndarray

    @property
    def rattlers(self) -> np.ndarray:
        return np.flatnonzero(self.removed)


@_jit
def _prune(indptr, nbr, bond, bu, bv, alive, bond_alive, n_sup):
    """Take off (in place) the particles that reach no support through the bonds still
    alive, then, one by one, those left with at most one spring or support."""
    n = len(alive)
    queue = np.empty(n, np.int64)
    reach = np.zeros(n, np.bool_)
    degree = n_sup.copy()
    tail = 0
    for p in range(n):
        if alive[p] and n_sup[p] > 0:
            reach[p] = True
            queue[tail] = p
            tail += 1
    head = 0
    while head < tail:
        p = queue[head]
        head += 1
        for k in range(indptr[p], indptr[p + 1]):
            q = nbr[k]
            if bond_alive[bond[k]] and alive[q]:
                # q is reached through this bond: it counts towards p's degree
                degree[p] += 1
                if not reach[q]:
                    reach[q] = True
                    queue[tail] = q
                    tail += 1
    tail = 0
    for p in range(n):
        alive[p] = alive[p] and reach[p]
        if alive[p] and degree[p] <= 1:
            queue[tail] = p
            tail += 1
    head = 0
    while head < tail:
        p = queue[head]
        head += 1
        alive[p] = False
        for k in range(indptr[p], indptr[p + 1]):
            q = nbr[k]
            if bond_alive[bond[k]] and alive[q]:
                bond_alive[bond[k]] = False
                degree[q] -= 1
                if degree[q] == 1:  # queued once, when it first drops to one
                    queue[tail] = q
                    tail += 1
    for e in range(len(bu)):
        bond_alive[e] = bond_alive[e] and alive[bu[e]] and alive[bv[e]]


@_jit
def _take_off(indptr, nbr, bond, bu, bv, alive, bond_alive, n_sup, gone):
    """Take off (in place) the particles ``gone`` with their bonds, then, one by one, the
    neighbours left with at most one spring or support.  Only the neighbourhood of
    ``gone`` is visited: no component is cut off from the supports by taking off the
    pebble game's floppy particles (the supports' rigid cluster is connected and holds
    every particle it keeps by two bars at least), so no sweep from the ground is needed."""
    n = len(alive)
    queue = np.empty(n, np.int64)
    queued = np.zeros(n, np.bool_)
    tail = 0
    for p in gone:
        if alive[p]:
            queued[p] = True
            queue[tail] = p
            tail += 1
    head = 0
    while head < tail:
        p = queue[head]
        head += 1
        alive[p] = False
        for k in range(indptr[p], indptr[p + 1]):
            q = nbr[k]
            if bond_alive[bond[k]]:
                bond_alive[bond[k]] = False
                if alive[q] and not queued[q]:
                    degree = n_sup[q]
                    for j in range(indptr[q], indptr[q + 1]):
                        if bond_alive[bond[j]] and alive[nbr[j]]:
                            degree += 1
                    if degree <= 1:
                        queued[q] = True
                        queue[tail] = q
                        tail += 1
    return tail - len(gone)


@_jit
def _tensor(n, bu, bv, nvec, pos, bond_alive, supported):
    """Direction tensor ``sum n n^T`` (xx, xz, zz) of each particle over its live bonds,
    a held direction adding its unit dyad.  The unit vectors are ``nvec`` or, when it is
    empty, those of the bonds between ``pos``."""
    T = np.zeros((n, 3))
    given = len(nvec) > 0
    for e in range(len(bu)):
        if bond_alive[e]:
            if given:
                x = nvec[e, 0]
                z = nvec[e, 1]
            else:
                x = pos[bv[e], 0] - pos[bu[e], 0]
                z = pos[bv[e], 1] - pos[bu[e], 1]
                s = 1.0 / np.sqrt(x * x + z * z)
                x *= s
                z *= s
            for p in (bu[e], bv[e]):
                T[p, 0] += x * x
                T[p, 1] += x * z
                T[p, 2] += z * z
    for p in range(n):
        if supported[p, 0]:
            T[p, 0] += 1.0
        if supported[p, 1]:
            T[p, 2] += 1.0
    return T


def find_floppy(n_particles: int, bonds: np.ndarray, directions: np.ndarray | None,
                supported: np.ndarray, *, positions: np.ndarray | None = None) -> FloppyModes:
    """Find floppy particles of a network.

    Parameters
    ----------
    n_particles : int
    bonds : (B, 2) int
        Bonds that carry stiffness (open or zero-stiffness bonds left out).
    directions : (B, 2) or None
        Unit bond vectors; None: those of the bonds between ``positions`` (computed on the
        fly, without a ``(B, 2)`` array: memory at 10^7 particles).
    supported : (N, 2) bool
        Dofs held by a constraint or a floor spring.
    positions : (N, 2), optional
        Particle positions, needed when ``directions`` is None.
    """
    N = int(n_particles)
    bonds = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    if directions is None:
        if positions is None:
            raise ValueError("find_floppy: give the bond directions or the particle positions")
        n = np.zeros((0, 2))
        pos = np.ascontiguousarray(positions, dtype=np.float64).reshape(N, 2)
    else:
        n = np.ascontiguousarray(directions, dtype=np.float64).reshape(-1, 2)
        pos = np.zeros((0, 2))
    supported = np.ascontiguousarray(supported, dtype=bool).reshape(N, 2)
    bu, bv = np.ascontiguousarray(bonds[:, 0]), np.ascontiguousarray(bonds[:, 1])
    n_sup = supported.sum(axis=1).astype(np.int64)
    alive = np.ones(N, dtype=bool)
    bond_alive = np.ones(len(bonds), dtype=bool)
    indptr, nbr, bond = _adjacency(N, bu, bv)
    # 1./2. unsupported components and dangling particles, to their fixed point; then
    # 4. the pebble game on what is left; what it takes off can leave more of 1./2.
    _prune(indptr, nbr, bond, bu, bv, alive, bond_alive, n_sup)
    game = floppy_particles(N, bonds[bond_alive], supported & alive[:, None])
    _take_off(indptr, nbr, bond, bu, bv, alive, bond_alive, n_sup, np.flatnonzero(game & alive))
    # 3. collinear particles
    T = _tensor(N, bu, bv, n, pos, bond_alive, supported)
    tr = T[:, 0] + T[:, 2]
    det = T[:, 0] * T[:, 2] - T[:, 1] ** 2
    collinear = alive & (det < RANK_TOL * tr**2)
    stab = np.flatnonzero(collinear)
    # eigenvector of the smaller eigenvalue of [[a, b], [b, c]]
    a, bb, c = T[stab, 0], T[stab, 1], T[stab, 2]
    lam = 0.5 * (a + c) - np.sqrt(0.25 * (a - c) ** 2 + bb**2)
    v = np.where(np.abs(bb)[:, None] > 1e-14 * (a + c)[:, None],
                 np.column_stack([bb, lam - a]),
                 np.where((a <= c)[:, None], [[1.0, 0.0]], [[0.0, 1.0]]))
    v = v / np.linalg.norm(v, axis=1)[:, None] if len(stab) else np.zeros((0, 2))
    return FloppyModes(~alive, bond_alive, stab, v)
