"""Pictures: force chains and the force distribution (matplotlib, Agg, no screen).

Force chains are drawn the paper's way (Goldenberg & Goldhirsch, figs. 3, 6, 8) in the
toolkit's style (:mod:`core.figures`): every bond a segment between the particle
centres, compressive forces grey, tensile forces black, line width proportional to the
force magnitude; a legend names the colours and gives a force scale (reference line
widths with their values).  Open bonds of a one-sided solve are marked (thin red dots),
tangential contact forces of a packing are drawn as bars across the contact (teal,
width on the same force scale) and disks of different radii are outlined.
"""

from __future__ import annotations

import numpy as np

from core import checks
from core import figures as style

from .distribution import ForceDistribution, force_distribution


def _figure(figsize):
    return style.new_figure(figsize)


def reference_forces(f_max: float, n: int = 3) -> np.ndarray:
    """Round force values for the force scale of a legend: up to ``n`` round numbers in
    ``(0, f_max]``, largest last."""
    from matplotlib.ticker import MaxNLocator

    if not np.isfinite(f_max) or f_max <= 0:
        return np.array([])
    t = MaxNLocator(nbins=n + 1, steps=[1, 2, 2.5, 5, 10]).tick_values(0.0, f_max)
    t = t[(t > 0) & (t <= f_max * (1 + 1e-9))]
    return t[-n:]


def draw_forces(ax, segments, forces, *, open_bonds=None, tangential=None, contact_radius=None, centres=None,
                radii=None, width_scale=None, max_width=4.0, split_at_mean=False, legend=True, force_unit="F",
                legend_kwargs=None) -> dict:
    """Draw bond forces into ``ax`` (the array-level core of :func:`force_chains`).

    Parameters
    ----------
    ax : matplotlib Axes
    segments : (B, 2, 2) float
        Bond end points ``[[x_i, z_i], [x_j, z_j]]`` (particle centres, in ``d``).
    forces : (B,) float
        Central (normal) bond forces, tension positive.
    open_bonds : (B,) bool, optional
        Bonds that are open (one-sided springs): drawn as thin red dots.
    tangential : (B,) float, optional
        Tangential contact forces (packings with friction): bars across each contact,
        of width on the same scale as the normal forces; the contact point is where the
        disks touch (``contact_radius`` given) or the bond's midpoint.
    contact_radius : (B,) float, optional
        Radius of each bond's first particle: the contact point lies that far from the
        first end along the bond.
    centres, radii : (N, 2), (N,) float, optional
        Disk outlines, drawn when given (callers pass them for non-uniform radii).
    width_scale : float, optional
        Line width (points) per unit force; default ``max_width`` for the largest force.
    max_width : float
        Line width of the largest force (points), > 0.
    split_at_mean : bool
        The paper's fig. 3: forces above the mean (of the nonzero ones) solid with width
        proportional to the force, the others thin dotted lines.  Default: every force
        solid with width proportional to it.
    legend : bool
        A legend beside the axes: the colours and the force scale.
    force_unit : str
        The unit of the forces, for the force scale (``"F"``: the applied point force).

    Returns
    -------
    dict
        The artists by name: ``"compressive"``, ``"tensile"`` (``LineCollection``; with
        ``split_at_mean`` also ``"weak compressive"``, ``"weak tensile"`` and the aliases
        ``"strong compressive"``, ``"strong tensile"``), ``"open"``, ``"tangential"``,
        ``"disks"`` (when drawn), ``"legend"``; and ``"width_scale"`` (points per unit force).
    """
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.lines import Line2D

    seg = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
    f = checks.finite_array("forces", forces)
    if f.shape != (seg.shape[0],):
        raise ValueError(f"forces must have one entry per segment ({seg.shape[0]}), got shape {f.shape}")
    max_width = checks.positive("max_width", max_width)
    mag = np.abs(f)
    ft = None if tangential is None else checks.finite_array("tangential", tangential, shape=f.shape)
    f_max = max(mag.max(initial=0.0), 0.0 if ft is None else np.abs(ft).max(initial=0.0))
    if width_scale is None:
        width_scale = max_width / f_max if f_max > 0 else 1.0
    width_scale = checks.positive("width_scale", width_scale)
    opened = np.zeros(f.shape, bool) if open_bonds is None else np.asarray(open_bonds, bool).reshape(f.shape)
    nz = (f != 0) & ~opened
    mean = mag[nz].mean() if nz.any() else 0.0
    out = {"width_scale": width_scale}
    if centres is not None and radii is not None:
        c = np.asarray(centres, float).reshape(-1, 2)
        d = 2.0 * np.asarray(radii, float).reshape(-1)
        disks = EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=c, offset_transform=ax.transData,
                                  facecolors="none", edgecolors=style.DISK, linewidths=0.5, zorder=1)
        ax.add_collection(disks)
        out["disks"] = disks
    for sign, quantity, name in ((f < 0, "compression", "compressive"), (f > 0, "tension", "tensile")):
        colour = style.style(quantity)["color"]
        strong = sign & nz & ((mag > mean) if split_at_mean else True)
        lc = LineCollection(seg[strong], linewidths=width_scale * mag[strong], colors=colour,
                            linestyles="solid", capstyle="round", zorder=3)
        ax.add_collection(lc)
        out[name] = lc
        if split_at_mean:
            weak = sign & nz & (mag <= mean)
            lw = LineCollection(seg[weak], linewidths=0.5, colors=colour, linestyles="dotted", zorder=2)
            ax.add_collection(lw)
            out[f"weak {name}"] = lw
            out[f"strong {name}"] = lc
    if opened.any():
        st = style.style("open")
        lo = LineCollection(seg[opened], linewidths=st["lw"], colors=st["color"], linestyles="dotted", zorder=2)
        ax.add_collection(lo)
        out["open"] = lo
    if ft is not None:
        # a bar across the contact, along the tangent, a third of a diameter long
        dvec = seg[:, 1] - seg[:, 0]
        length = np.linalg.norm(dvec, axis=1)
        n = dvec / np.where(length > 0, length, 1.0)[:, None]
        if contact_radius is not None:
            ri = checks.finite_array("contact_radius", contact_radius, shape=f.shape)
            point = seg[:, 0] + ri[:, None] * n
        else:
            point = 0.5 * (seg[:, 0] + seg[:, 1])
        t = np.column_stack([-n[:, 1], n[:, 0]])
        show = ft != 0
        half = (1.0 / 6.0) * length[show, None]
        bars = np.stack([point[show] - half * t[show], point[show] + half * t[show]], axis=1)
        lt = LineCollection(bars, linewidths=width_scale * np.abs(ft[show]), colors=style.TANGENTIAL,
                            capstyle="butt", zorder=4)
        ax.add_collection(lt)
        out["tangential"] = lt
    if legend:
        handles = [Line2D([], [], color=style.COMPRESSION, lw=2.0, label="compression"),
                   Line2D([], [], color=style.TENSION, lw=2.0, label="tension")]
        if split_at_mean:
            handles.append(Line2D([], [], color=style.COMPRESSION, lw=0.5, ls=":", label="|f| below the mean"))
        if opened.any():
            handles.append(Line2D([], [], color=style.OPEN_BOND, lw=0.8, ls=":", label="open bond (no force)"))
        if ft is not None:
            handles.append(Line2D([], [], color=style.TANGENTIAL, lw=2.0, label="tangential force"))
        for v in reference_forces(f_max)[::-1]:
            handles.append(Line2D([], [], color="0.3", lw=width_scale * v, solid_capstyle="butt",
                                  label=f"|f| = {v:g} {force_unit}"))
        kw = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, title="bond forces",
                  handlelength=2.5)
        kw.update(legend_kwargs or {})
        out["legend"] = style.legend(ax, handles=handles, **kw)
    return out


def _uniform(radius) -> bool:
    r = np.asarray(radius, float)
    return r.size == 0 or np.ptp(r) <= 1e-9 * max(float(np.abs(r).max()), 1e-300)


def force_chains(sol, ax=None, *, width_scale=None, xlim=None, zlim=None, max_width=4.0, split_at_mean=False,
                 legend=True, force_unit="F", disks=None):
    """Draw the bond forces of a solution the paper's way (module docstring).

    Parameters
    ----------
    sol : MicroSolution (or any solution with ``network`` and ``bond_forces``; optional
        ``open_bonds`` and ``tangential_forces``)
    ax : matplotlib Axes, optional
        Drawn into; default a new ``Figure`` (Agg) with one axes.
    width_scale : float, optional
        Line width (points) per unit force (default: ``max_width`` for the largest force).
    xlim, zlim : (float, float), optional
        Region shown (e.g. the central part), in ``d``.
    max_width : float
        Width of the largest force, points.
    split_at_mean : bool
        Forces at or below the mean as thin dotted lines (the paper's fig. 3).
    legend : bool
        Colours and force scale beside the axes.
    force_unit : str
        Unit of the force scale (``"F"``: the applied point force; e.g. ``"mg"`` for
        forces in particle weights).
    disks : bool, optional
        Outline the disks (default: when the radii are not all equal).

    Returns
    -------
    fig, ax, lines
        ``lines``: the artists by name (see :func:`draw_forces`).
    """
    if ax is None:
        fig = _figure((8, 6))
        ax = fig.add_subplot(111)
    else:
        fig = ax.figure
    net = sol.network
    pos = np.asarray(net.positions, float)
    radius = np.asarray(getattr(net, "radius", np.full(len(pos), 0.5)), float)
    if disks is None:
        disks = not _uniform(radius)
    bonds = np.asarray(net.bonds)
    lines = draw_forces(ax, pos[bonds], sol.bond_forces, open_bonds=getattr(sol, "open_bonds", None),
                        tangential=getattr(sol, "tangential_forces", None), contact_radius=radius[bonds[:, 0]],
                        centres=pos if disks else None, radii=radius if disks else None,
                        width_scale=width_scale, max_width=max_width, split_at_mean=split_at_mean,
                        legend=legend, force_unit=force_unit)
    ax.set_aspect("equal")
    ax.set_xlim(xlim if xlim is not None else (pos[:, 0].min() - 1, pos[:, 0].max() + 1))
    ax.set_ylim(zlim if zlim is not None else (0.0, pos[:, 1].max() + 1))
    ax.set_xlabel(style.axis_label("x", "d"))
    ax.set_ylabel(style.axis_label("z", "d"))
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
    ax.semilogy(dist.centres[ok], dist.density[ok], "o", ms=3, color="0.3", label="bond forces")
    if np.isfinite(dist.slope):
        xf = np.linspace(*dist.tail_range, 50)
        ax.semilogy(xf, np.exp(dist.intercept + dist.slope * xf), "-", color="black",
                    label=f"exponential tail, slope {dist.slope:.2f}")
    ax.set_xlabel(r"$|f|\,/\,\langle |f| \rangle$  (dimensionless)")
    ax.set_ylabel(r"probability density $P(|f| / \langle |f| \rangle)$")
    style.legend(ax)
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
    colour = np.where(pk.normal_forces > 0, style.TENSION, style.COMPRESSION)
    lines = {"contacts": LineCollection(pos[pk.bonds], linewidths=width_scale * f, colors=list(colour),
                                        capstyle="round")}
    p = pk.wall_particles
    wall_seg = np.stack([pos[p], pos[p] + r[p, None] * wall_normals], axis=1)
    lines["walls"] = LineCollection(wall_seg, linewidths=width_scale * fw, colors=style.COMPRESSION,
                                    capstyle="round")
    for lc in lines.values():
        ax.add_collection(lc)
    top = pk.top_wall if pk.top_wall is not None else pos[:, 1].max() + 1.0
    ax.plot([pk.left_wall, pk.left_wall, pk.right_wall, pk.right_wall], [top, 0.0, 0.0, top], color="black", lw=1.5)
    if pk.top_wall is not None:
        ax.plot([pk.left_wall, pk.right_wall], [top, top], color="black", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlim(xlim if xlim is not None else (pk.left_wall - 0.5, pk.right_wall + 0.5))
    ax.set_ylim(zlim if zlim is not None else (-0.5, top + 0.5))
    ax.set_xlabel(style.axis_label("x", "d") + " (from the loaded particle)")
    ax.set_ylabel(style.axis_label("z", "d"))
    # the toolkit's force scale: reference widths in mean particle weights (mg)
    scale = [Line2D([], [], color="0.3", lw=width_scale * v, solid_capstyle="butt", label=f"|f| = {v:g} mg")
             for v in reference_forces(fmax)[::-1]]
    style.legend(ax, handles=[Line2D([], [], color=style.COMPRESSION, lw=2.0, label="compression"),
                              Line2D([], [], color=style.TENSION, lw=2.0, label="tension"), *scale,
                              Patch(facecolor="0.85", edgecolor="0.6", label="rattler")],
                 loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3 + len(scale), frameon=False)
    return fig, ax, lines
