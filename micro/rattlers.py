"""Floppy modes found on the graph, before anything is factorised.

A central-force network has a singular stiffness when some particles can move
without stretching a spring.  Three kinds are found here from the bond graph and the
bond directions alone (vectorised, iterated to a fixed point, since removing one
particle can make its neighbour floppy):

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
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .rigidity import floppy_particles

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


def find_floppy(n_particles: int, bonds: np.ndarray, directions: np.ndarray,
                supported: np.ndarray) -> FloppyModes:
    """Find floppy particles of a network.

    Parameters
    ----------
    n_particles : int
    bonds : (B, 2) int
        Bonds that carry stiffness (open or zero-stiffness bonds left out).
    directions : (B, 2)
        Unit bond vectors.
    supported : (N, 2) bool
        Dofs held by a constraint or a floor spring.
    """
    N = n_particles
    bonds = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    n = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    supported = np.asarray(supported, dtype=bool)
    alive = np.ones(N, dtype=bool)
    bond_alive = np.ones(len(bonds), dtype=bool)
    grounded_particle = supported.any(axis=1)
    pebbles_done = False
    nn = np.stack([n[:, 0] * n[:, 0], n[:, 0] * n[:, 1], n[:, 1] * n[:, 1]], axis=1)

    while True:
        # 1. components reaching the ground (node N)
        b = bonds[bond_alive]
        g = np.flatnonzero(grounded_particle & alive)
        rows = np.concatenate([b[:, 0], g])
        cols = np.concatenate([b[:, 1], np.full(len(g), N)])
        A = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(N + 1, N + 1))
        _, label = connected_components(A, directed=False)
        reach = label[:N] == label[N]
        # 2./3. direction tensor and degree
        w = nn[bond_alive]
        ends = b.ravel()
        T = np.column_stack([np.bincount(ends, weights=np.repeat(w[:, k], 2), minlength=N)
                             for k in range(3)])
        T[:, 0] += supported[:, 0]
        T[:, 2] += supported[:, 1]
        degree = np.bincount(b.ravel(), minlength=N) + supported.sum(axis=1)
        dangling = degree <= 1
        dead = alive & (~reach | dangling)
        if not dead.any() and not pebbles_done:
            pebbles_done = True
            dead = alive & floppy_particles(N, b, supported & alive[:, None])
        if not dead.any():
            break
        alive &= ~dead
        bond_alive &= alive[bonds[:, 0]] & alive[bonds[:, 1]]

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
