"""Pictures: force chains and the force distribution (matplotlib, Agg, no screen)."""

from __future__ import annotations

import numpy as np

from .distribution import ForceDistribution, force_distribution


def _figure(figsize):
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def force_chains(sol, ax=None, *, width_scale=None, xlim=None, zlim=None, max_width=4.0):
    """Draw the bond forces of a solution in the style of the seed figures.

    Every bond is a segment between the particle centres; forces with magnitude above
    the mean (of nonzero forces) are solid lines of width proportional to the force
    magnitude, the others thin dotted lines; compressive forces grey, tensile black.

    Parameters
    ----------
    sol : MicroSolution
    ax : matplotlib Axes, optional
        Drawn into; default a new ``Figure`` (Agg) with one axes.
    width_scale : float, optional
        Line width per unit force (default: ``max_width`` for the largest force).
    xlim, zlim : (float, float), optional
        Region shown (e.g. the central part).

    Returns
    -------
    fig, ax, lines
        ``lines`` is a dict of the two ``LineCollection`` per sign (keys ``"strong
        compressive"``, ``"weak tensile"``, ...), for inspection.
    """
    from matplotlib.collections import LineCollection

    if ax is None:
        fig = _figure((8, 6))
        ax = fig.add_subplot(111)
    else:
        fig = ax.figure
    net = sol.network
    f = sol.bond_forces
    nz = f != 0
    mag = np.abs(f)
    mean = mag[nz].mean() if nz.any() else 1.0
    if width_scale is None:
        width_scale = max_width / max(mag.max(), 1e-300)
    seg = net.positions[net.bonds]
    lines = {}
    for sign, colour, name in ((f < 0, "0.55", "compressive"), (f > 0, "black", "tensile")):
        strong = sign & (mag > mean)
        weak = sign & (mag <= mean) & nz
        lc = LineCollection(seg[strong], linewidths=width_scale * mag[strong], colors=colour,
                            linestyles="solid", capstyle="round")
        ax.add_collection(lc)
        lw = LineCollection(seg[weak], linewidths=0.5, colors=colour, linestyles="dotted")
        ax.add_collection(lw)
        lines[f"strong {name}"] = lc
        lines[f"weak {name}"] = lw
    ax.set_aspect("equal")
    ax.set_xlim(xlim if xlim is not None else (net.positions[:, 0].min() - 1, net.positions[:, 0].max() + 1))
    ax.set_ylim(zlim if zlim is not None else (0.0, net.positions[:, 1].max() + 1))
    ax.set_xlabel("x / d")
    ax.set_ylabel("z / d")
    return fig, ax, lines


def force_distribution_plot(dist_or_forces, ax=None, **kwargs):
    """Plot ``P(f/<f>)`` on a log scale with the fitted exponential tail.

    ``dist_or_forces``: a :class:`ForceDistribution` or forces accepted by
    :func:`micro.distribution.force_distribution` (``kwargs`` passed to it).

    Returns ``fig, ax, dist``.
    """
    dist = dist_or_forces if isinstance(dist_or_forces, ForceDistribution) else \
        force_distribution(dist_or_forces, **kwargs)
    if ax is None:
        fig = _figure((6, 4.5))
        ax = fig.add_subplot(111)
    else:
        fig = ax.figure
    ok = dist.counts > 0
    ax.semilogy(dist.centres[ok], dist.density[ok], "o", ms=3, color="0.3", label="networks")
    if np.isfinite(dist.slope):
        xf = np.linspace(*dist.tail_range, 50)
        ax.semilogy(xf, np.exp(dist.intercept + dist.slope * xf), "-", color="black",
                    label=f"exp tail, slope {dist.slope:.2f}")
    ax.set_xlabel("f / <f>")
    ax.set_ylabel("P(f / <f>)")
    ax.legend()
    return fig, ax, dist
