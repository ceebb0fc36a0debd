"""Does a network of one-sided (tensionless) springs have an equilibrium at all?

Springs that only push can hold a load only if it lies in the cone of the pushes: a
compressed bond pushes particle ``i`` away from its neighbour ``j``, so the load on
``i`` must be a non-negative combination of the directions from ``i`` to its
neighbours (plus either sign of a held direction).  A particle of a diluted network
under gravity whose bonds all point up or sideways from it can only *hang* from them:
moving it down opens every bond it has, the load does work and nothing resists, so the
convex energy of :mod:`micro.active_set` is unbounded below and no active set can be
consistent.

By Farkas' lemma the global statement is a linear program: a tension-free equilibrium
exists if and only if no virtual motion ``v`` (zero on held dofs) opens or keeps every
bond (``C v >= 0``) while the load does positive work (``f . v > 0``).  The per-particle
cone test above finds the usual culprits in ``O(B)``; the program (HiGHS, box
``|v| <= 1``) finds collective ones (a cluster that hangs as a whole) on networks up to
``LP_LIMIT`` free dofs.  ``micro.solve(..., one_sided=True)`` runs the cone test before
the active set and the program when the active set fails, and refuses with
:class:`NoTensionlessEquilibriumError`, naming the particles.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from core.diagnostics import PicklableError

from .active_set import ActiveSetConvergenceError

#: Largest number of free dofs on which the global linear program is run.
LP_LIMIT = 200_000

#: Angles (radians) closer than this to the edge of a cone count as outside it.
ANGLE_TOL = 1e-9


class NoTensionlessEquilibriumError(PicklableError, ActiveSetConvergenceError):
    """The load drives a mechanism that only opens bonds: no equilibrium without tension.

    Attributes
    ----------
    particles : (P,) int
        The particles that cannot be held (they move without bound).
    """

    def __init__(self, message, particles):
        super().__init__(message)
        self.particles = np.asarray(particles, dtype=np.int64)


def unheld_particles(positions, bonds, loads, held) -> np.ndarray:
    """(N,) bool: loaded particles whose load lies outside the cone of their pushes.

    Parameters
    ----------
    positions : (N, 2)
    bonds : (B, 2) int
        Bonds that can push (closed, with stiffness).
    loads : (N, 2)
        Applied forces (gravity points down: ``(0, -g)``).
    held : (N, 2) bool
        Directions held by a boundary (either sign of reaction).
    """
    N = len(positions)
    b = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    d = positions[b[:, 1]] - positions[b[:, 0]]
    d /= np.linalg.norm(d, axis=1)[:, None]
    # generators: from each end to its neighbour, and both signs of every held direction
    hp, hk = np.nonzero(held)
    unit = np.eye(2)[hk]
    ends = np.concatenate([b[:, 0], b[:, 1], hp, hp])
    vec = np.concatenate([d, -d, unit, -unit])
    fi = loads[ends]
    # signed angle from the load to each generator
    ang = np.arctan2(fi[:, 0] * vec[:, 1] - fi[:, 1] * vec[:, 0], np.einsum("ij,ij->i", fi, vec))
    left = np.full(N, np.inf)   # smallest angle on one side of the load
    right = np.full(N, np.inf)  # and on the other
    pos = ang >= 0
    np.minimum.at(left, ends[pos], ang[pos])
    np.minimum.at(right, ends[~pos], -ang[~pos])
    along = np.zeros(N, dtype=bool)
    along[ends[np.abs(ang) < ANGLE_TOL]] = True
    inside = along | (left + right < np.pi - ANGLE_TOL)
    return (np.abs(loads).max(axis=1) > 0) & ~inside


def load_driven_mechanism(C, loads, free_idx, n_particles):
    """The motion that opens bonds and lets the load do the most work, or None.

    Maximises ``f . v`` over ``C v >= 0``, ``|v| <= 1``, ``v = 0`` off ``free_idx``
    (HiGHS).  Returns ``(v (N, 2), work)`` when the work is positive (above round-off
    of the load), else None.
    """
    f = loads.ravel()[free_idx]
    res = linprog(-f, A_ub=-C[:, free_idx], b_ub=np.zeros(C.shape[0]), bounds=(-1.0, 1.0), method="highs")
    if res.status != 0:
        return None
    work = -float(res.fun)
    if not work > 1e-9 * max(np.abs(f).sum(), 1e-300):
        return None
    v = np.zeros(2 * n_particles)
    v[free_idx] = res.x
    return v.reshape(-1, 2), work


def _names(p, shown=12):
    p = [int(i) for i in p]
    return ", ".join(map(str, p[:shown])) + (f", ... ({len(p)} in all)" if len(p) > shown else "")


def check_held(system):
    """Before a one-sided solve: refuse at once when some loaded particle of ``system``
    (rattlers left out) can only hang from its bonds (the per-particle cone test)."""
    net = system.net
    b, fl = system.floppy(np.ones(net.n_bonds, dtype=bool))
    live = b[fl.bond_alive]
    loads = np.where(fl.removed[:, None], 0.0, system.f_ext)
    unheld = unheld_particles(net.positions, net.bonds[live], loads, system.supported & ~fl.removed[:, None])
    if unheld.any():
        p = np.flatnonzero(unheld)
        raise NoTensionlessEquilibriumError(
            f"one-sided springs: no stable equilibrium without tension: {len(p)} loaded particles can only "
            f"hang from their bonds (every bond points up or sideways from them and no boundary holds them "
            f"against their load), so they fall without bound, opening every bond: particles {_names(p)}; "
            "remove them, bond them (a larger cutoff), or use two-sided springs", p)


def diagnose(system, error):
    """After a failed one-sided solve of ``system``: a :class:`NoTensionlessEquilibriumError`
    naming the particles that move without bound along a load-driven mechanism that only
    opens bonds (the global program), or ``error`` itself when an equilibrium exists (or
    the network has more than ``LP_LIMIT`` free dofs)."""
    net = system.net
    red = system.reduce(np.ones(net.n_bonds, dtype=bool))
    live = red["k"] > 0
    if len(red["free_idx"]) <= LP_LIMIT:
        found = load_driven_mechanism(system.C.tocsc()[np.flatnonzero(live)], red["f_eff"], red["free_idx"],
                                      net.n_particles)
        if found is not None:
            v, work = found
            p = np.flatnonzero(np.abs(v).max(axis=1) > 1e-9)
            return NoTensionlessEquilibriumError(
                f"one-sided springs: no stable equilibrium without tension: the load drives a mechanism that "
                f"only opens bonds (a cluster that can only hang as a whole; work {work:.3g} for a unit "
                f"motion): {len(p)} particles move without bound: {_names(p)}; bond them (a larger cutoff), "
                "or use two-sided springs", p)
    return error
