"""External loads on a network: point force (on one particle or spread over the top row),
gravity, uniform top-row force."""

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


def load_shares(net, load_particle: int, load_width: float) -> tuple[np.ndarray, np.ndarray]:
    """The top-row particles that carry a point force spread over ``load_width`` and their shares.

    The force is the uniform traction ``F / w`` over ``|x - x0| < w/2`` of the top surface
    (``x0`` the loaded particle's centre), the one-sided continuum's load of the same width
    (``continuum.solve(..., load_width=w)``, uniform profile); each top-row particle takes the
    traction over its own cell, the stretch of the top surface nearer to it than to its
    neighbours along ``x`` (the outermost cells reach half a neighbour gap beyond the last
    centres: ``[x_i - 1/2, x_i + 1/2]`` on a lattice).  So a width up to one cell puts the whole
    force on the loaded particle, ``w = 3`` puts a third on it and on each neighbour, and
    ``w = 2`` gives 1/4, 1/2, 1/4.

    Parameters
    ----------
    net : Network
    load_particle : int
        A top-row particle, the centre of the load.
    load_width : float
        In particle diameters ``d``, ``> 0`` (validated by :func:`external_forces`).

    Returns
    -------
    particles : (m,) int64
        Top-row particles with a positive share, ordered by ``x``.
    shares : (m,) float64
        Their shares of the force, positive, summing to 1 (to round-off).
    """
    top, lo, hi = _top_cells(net)
    x0 = net.positions[load_particle, 0]
    a, b = x0 - 0.5 * load_width, x0 + 0.5 * load_width
    overlap = np.clip(np.minimum(hi, b) - np.maximum(lo, a), 0.0, None)
    keep = overlap > 0
    return top[keep], overlap[keep] / overlap[keep].sum()


def _top_cells(net) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The top-row particles ordered by ``x`` and their cells ``[lo, hi]`` on the top surface
    (:func:`load_shares`): ``(top (m,) int64, lo (m,), hi (m,))``."""
    top = np.asarray(net.top_particles, dtype=np.int64)
    xt = net.positions[top, 0]
    order = np.argsort(xt, kind="stable")
    top, xt = top[order], xt[order]
    mid = 0.5 * (xt[1:] + xt[:-1])
    first = xt[0] - (mid[0] - xt[0] if len(mid) else 0.5)
    last = xt[-1] + (xt[-1] - mid[-1] if len(mid) else 0.5)
    return top, np.concatenate([[first], mid]), np.concatenate([mid, [last]])


def top_span(net) -> float:
    """The length of the top surface that the top-row particles' cells cover (:func:`load_shares`),
    in ``d``: the widest ``load_width`` accepted on a particle at its middle."""
    _, lo, hi = _top_cells(net)
    return float(hi[-1] - lo[0])


def max_load_width(net, load_particle: int) -> float:
    """The widest ``load_width`` centred on ``load_particle`` that stays on the top surface
    (the top-row particles' cells, :func:`load_shares`), in ``d``: twice the distance from its
    centre to the nearer end."""
    _, lo, hi = _top_cells(net)
    x0 = float(net.positions[load_particle, 0])
    return float(2.0 * min(x0 - lo[0], hi[-1] - x0))


def check_load_width(net, load_width, load_particle) -> float:
    """``load_width`` validated: 0 (the point force on ``load_particle`` alone) or in
    ``[1e-6, max_load_width(net, load_particle)]`` diameters, centred on a top-row particle."""
    w = checks.real("load_width", load_width)
    if w == 0:
        return 0.0  # also for -0.0
    if load_particle not in set(np.asarray(net.top_particles).tolist()):
        raise ValueError(f"load_width={w:g} spreads the force over the top row, centred on load_particle; "
                         f"load_particle={load_particle} is not a top-row particle")
    # a load reaching past the top row's ends would not be the traction F/w centred on the
    # particle: the shares renormalised over what is left put more force on one side
    wmax = max_load_width(net, load_particle)
    if not 1e-6 <= w <= wmax * (1 + 1e-12):
        raise ValueError(f"load_width must be 0 (the force on the load particle alone) or in [1e-6, {wmax:g}] "
                         f"(particle diameters: centred on load_particle={load_particle}, the load stays on the "
                         f"top row, {top_span(net):g} long), got {w:g}")
    return w


def external_forces(net, force=1.0, angle=90.0, gravity=0.0, top_force=0.0,
                    load_particle=None, load_width=0.0) -> tuple[np.ndarray, int]:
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
    load_width : float
        0 (default): the point force acts on the load particle alone; else the force (same
        magnitude and direction) is spread uniformly over ``load_width`` diameters of the top
        surface centred on the load particle, each top-row particle taking its cell's part
        (:func:`load_shares`); 0 or in ``[1e-6, max_load_width(net, load_particle)]``.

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
    load_width = check_load_width(net, load_width, load_particle)
    fp = point_force(force, angle)
    f = np.zeros((N, 2))
    f[:, 1] -= gravity
    f[net.top_particles, 1] -= top_force
    if load_width > 0:
        parts, shares = load_shares(net, load_particle, load_width)
        f[parts] += shares[:, None] * fp[None, :]
    else:
        f[load_particle] += fp
    return f, load_particle
