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


def packing(pk, ax=None, *, width_scale=None, max_width=3.0, xlim=None, zlim=None):
    """Draw a packing: the disks with their radii and the resting contact forces.

    Every contact is a segment between the two centres (a wall contact: from the centre to
    the wall) of width proportional to the magnitude of the full contact force (normal and
    tangential), compression grey and tension black (a packing at rest has none); the
    walls and the floor are black lines, rattlers are filled light grey.

    Parameters
    ----------
    pk : micro.Packing
    ax : matplotlib Axes, optional
        Drawn into; default a new ``Figure`` (Agg) with one axes.
    width_scale : float, optional
        Line width (points) per unit force (default: ``max_width`` for the largest force).
    xlim, zlim : (float, float), optional
        Region shown.

    Returns
    -------
    fig, ax, lines
        ``lines``: the ``LineCollection`` of the particle contacts (``"contacts"``) and of the
        wall contacts (``"walls"``), for inspection.
    """
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    if ax is None:
        width = pk.right_wall - pk.left_wall
        height = (pk.top_wall if pk.top_wall is not None else pk.positions[:, 1].max() + 1.0)
        fig = _figure((min(16.0, 2.0 + 0.2 * width), min(12.0, 1.5 + 0.2 * height)))
        ax = fig.add_subplot(111)
    else:
        fig = ax.figure
    pos, r = pk.positions, pk.radius
    face = np.full((pk.n_particles, 4), (1.0, 1.0, 1.0, 0.0))
    face[pk.rattlers] = (0.85, 0.85, 0.85, 1.0)
    ax.add_collection(EllipseCollection(2 * r, 2 * r, np.zeros_like(r), units="xy", offsets=pos,
                                        offset_transform=ax.transData, facecolors=face,
                                        edgecolors="0.6", linewidths=0.4))
    f = np.hypot(pk.normal_forces, pk.tangential_forces)
    wall_normals = np.array([[0.0, -1.0], [-1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])[pk.wall_side.astype(np.int64)]
    fw = np.hypot(pk.wall_normal_forces, pk.wall_tangential_forces)
    fmax = max(f.max(initial=0.0), fw.max(initial=0.0), 1e-300)
    if width_scale is None:
        width_scale = max_width / fmax
    colour = np.where(pk.normal_forces > 0, "black", "0.45")
    lines = {"contacts": LineCollection(pos[pk.bonds], linewidths=width_scale * f, colors=list(colour),
                                        capstyle="round")}
    p = pk.wall_particles
    wall_seg = np.stack([pos[p], pos[p] + r[p, None] * wall_normals], axis=1)
    lines["walls"] = LineCollection(wall_seg, linewidths=width_scale * fw, colors="0.45", capstyle="round")
    for lc in lines.values():
        ax.add_collection(lc)
    top = pk.top_wall if pk.top_wall is not None else pos[:, 1].max() + 1.0
    ax.plot([pk.left_wall, pk.left_wall, pk.right_wall, pk.right_wall], [top, 0.0, 0.0, top], color="black", lw=1.5)
    if pk.top_wall is not None:
        ax.plot([pk.left_wall, pk.right_wall], [top, top], color="black", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlim(xlim if xlim is not None else (pk.left_wall - 0.5, pk.right_wall + 0.5))
    ax.set_ylim(zlim if zlim is not None else (-0.5, top + 0.5))
    ax.set_xlabel("x / d (from the loaded particle)")
    ax.set_ylabel("z / d")
    ax.legend(handles=[Line2D([], [], color="0.45", lw=max_width, label=f"compression, {fmax:.3g} mean weights"),
                       Line2D([], [], color="0.45", lw=max_width / 4, label=f"{fmax / 4:.3g}"),
                       Patch(facecolor="0.85", edgecolor="0.6", label="rattler")],
              loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8, frameon=False)
    return fig, ax, lines
