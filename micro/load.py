"""External loads on a network: point force, gravity, uniform top-row force."""

from __future__ import annotations

import math

import numpy as np

from core import checks


def point_force(magnitude: float, angle: float) -> np.ndarray:
    """``(fx, fz)`` of a force of ``magnitude`` at ``angle`` degrees from the horizontal;
    90 pushes straight down (``fz = -magnitude``), 60 pushes down and towards ``+x``."""
    magnitude = checks.real("force", magnitude, low=0.0, high=checks.MAX_FORCE)
    angle = checks.real("angle", angle, low=0.0, high=180.0)
    fx = 0.0 if angle == 90.0 else magnitude * math.cos(math.radians(angle))  # exact 0: symmetry
    return np.array([fx, -magnitude * math.sin(math.radians(angle))])


def external_forces(net, force=1.0, angle=90.0, gravity=0.0, top_force=0.0,
                    load_particle=None) -> tuple[np.ndarray, int]:
    """All applied loads as an ``(N, 2)`` array.

    Parameters
    ----------
    force, angle : float
        Point force magnitude (>= 0) and direction (degrees in [0, 180]) on the load
        particle.
    gravity : float
        Weight of every particle (>= 0), pointing in ``-z``.
    top_force : float
        Downward force on every top-row particle (>= 0): a uniform load on the top row.
    load_particle : int or None
        Particle taking the point force (default ``net.load_particle``).

    Returns
    -------
    forces : (N, 2) float64
    load_particle : int
    """
    N = net.n_particles
    if load_particle is None:
        load_particle = net.load_particle
    load_particle = checks.integer("load_particle", load_particle, low=0, high=N - 1)
    gravity = checks.real("gravity", gravity, low=0.0, high=checks.MAX_FORCE)
    top_force = checks.real("top_force", top_force, low=0.0, high=checks.MAX_FORCE)
    f = np.zeros((N, 2))
    f[:, 1] -= gravity
    f[net.top_particles, 1] -= top_force
    f[load_particle] += point_force(force, angle)
    return f, load_particle
