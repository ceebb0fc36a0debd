"""Isotropic compression prescribed on the boundary of a network (no floor, no walls)."""

from __future__ import annotations

import numpy as np

from core import checks

from . import boundary as bd
from .statics import LinearSystem, _check_network, solve_harmonic


def compress(net, strain=0.01, *, solver="auto"):
    """Compress ``net`` isotropically by prescribing the boundary displacements.

    The boundary particles (:attr:`Network.boundary_particles`: bottom and top rows and
    both ends of every row) are moved to ``u = -strain (X - X_c)`` with ``X_c`` the
    centroid of all particles; the others are free.  No floor, no walls, no load.

    Parameters
    ----------
    strain : float
        Compressive strain, ``0 < strain < 1`` (0.01 = 1 %).

    Returns
    -------
    MicroSolution
        ``boundary_contacts()`` reports the prescribed particles (contact point = their
        centre); ``floor_forces()`` is empty.
    """
    _check_network(net)
    strain = checks.real("strain", strain, low=0.0, high=1.0, low_open=True, high_open=True)
    N = net.n_particles
    b = net.boundary_particles
    fixed = np.zeros((N, 2), dtype=bool)
    fixed[b] = True
    owner = np.where(fixed, bd.PRESCRIBED, bd.NONE).astype(np.int8)
    centre = net.positions.mean(axis=0)
    u = np.zeros((N, 2))
    u[b] = -strain * (net.positions[b] - centre)
    system = LinearSystem(net, np.zeros((N, 2)), fixed, owner, np.zeros((N, 2)), u_prescribed=u, solver=solver)
    info = dict(floor="none", walls="prescribed", one_sided=False, strain=strain)
    return solve_harmonic(system, load_particle=net.load_particle, info=info)
