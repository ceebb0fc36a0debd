"""Micro laid on continuum: the seed's figures for one scene.

For a network and a load, :func:`compute` runs the pipeline (:func:`compare.pipeline.run`:
the network's solution, its equivalent continuum slab, series or FE, the coarse-grained
fields and the distances of :mod:`compare.measures`, ``Overlay.distances``) and keeps
everything needed for three figures:

- :func:`plot_floor`: ``-h sigma_zz`` at the floor versus ``x/h``: the continuum curve(s),
  the micro floor forces per unit length as points, the coarse-grained micro floor
  stress for each width;
- :func:`plot_contours`: side-by-side contour maps of ``-h sigma_zz`` in the slab, the
  coarse-grained micro field next to the continuum one, on one colour scale, and their
  difference;
- :func:`plot_force_chains`: the bond forces, line width proportional to ``|f|``.

The figures follow the toolkit's style (:mod:`core.figures`).

Frames: the continuum slab's floor sits at the bottom-row centres (see
:mod:`micro.equivalent`), so a continuum point ``(x, z)`` is the network point
``(x, z + z_floor)``; maps are drawn in the continuum frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import micro
from continuum import PointForce, series
from core import checks
from core import figures as fs
from core.figures import save_figure
from micro import plots as mplots

from . import measures, pipeline
from .kernels import kernel as make_kernel


@dataclass
class Overlay:
    """Everything :func:`compute` computed (arrays in the continuum frame, unit force)."""

    params: dict
    sol: object = field(repr=False)
    slab: object = field(repr=False)
    x_micro: np.ndarray = field(repr=False)
    micro_floor: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    series_floor: np.ndarray = field(repr=False)
    fe_floor: object = field(repr=False)
    cg_floor: dict = field(repr=False)
    grid_x: np.ndarray = field(repr=False)
    grid_z: np.ndarray = field(repr=False)
    micro_szz: np.ndarray = field(repr=False)
    continuum_szz: np.ndarray = field(repr=False)
    info: dict = field(default_factory=dict)
    distances: dict = field(default_factory=dict)

    @property
    def h(self):
        return self.slab.height

    def title(self):
        p = self.params
        return (f"{p['rows']} rows x {p['columns']} columns (h={self.h:.1f}d), K1={p['K1']:g}, K2={p['K2']:g}, "
                f"floor {p['floor']}, walls {p['walls']}, force angle {p['angle']:g}°"
                + self._disorder())

    def _disorder(self) -> str:
        meta = getattr(getattr(self.sol, "network", None), "meta", None) or {}
        a = meta.get("disorder", 0.0)
        return f", disorder {a:g} (seed {meta.get('seed')})" if a else ""


#: Largest contour grid per axis (the coarse-grained map costs bonds x kernel support,
#: its arrays nx x nz x 4).
MAX_GRID = 4096


def compute(net, angle=90.0, floor="rigid", walls="roller", widths=(1.0,), kernel="gaussian", fe=False,
            grid=(121, 61), contour_width=None) -> Overlay:
    """Solve micro and continuum for one scene and coarse-grain: one
    :func:`compare.pipeline.run`.

    Parameters
    ----------
    net : micro Network (e.g. :func:`micro.triangular_lattice`)
    angle : float
        Load angle in degrees (90 = straight down); unit force.
    floor, walls : as for :func:`micro.solve` / :func:`micro.equivalent_slab`.
    widths : sequence of float
        Coarse-graining widths (diameters) for the floor profile.
    kernel : {"gaussian", "lucy", "heaviside"}
    fe : bool
        Also solve the continuum by finite elements (:func:`continuum.solve`).
    grid : (nx, nz)
        Contour-map resolution.
    contour_width : float, optional
        Width of the coarse-grained map (default: the first of ``widths``).
    """
    widths = [checks.positive("widths", w) for w in np.atleast_1d(np.asarray(widths, dtype=object))]
    if not widths:
        raise ValueError("widths must list at least one coarse-graining width (> 0)")
    grid = tuple(grid) if isinstance(grid, (tuple, list, np.ndarray)) else (grid,)
    if len(grid) != 2:
        raise ValueError(f"grid must be (nx, nz), two integers in [2, {MAX_GRID}], got {grid!r}")
    grid = tuple(checks.integer("grid", g, low=2, high=MAX_GRID) for g in grid)
    fe = checks.boolean("fe", fe)
    if contour_width is not None:
        contour_width = checks.positive("contour_width", contour_width)
    cker = make_kernel(kernel, contour_width if contour_width is not None else widths[0])
    series_ok = walls == "roller"
    use_fe = fe or not series_ok
    pairing = pipeline.Pairing(
        continuum=pipeline.ContinuumPlan("fe" if use_fe else "series", order=2 if use_fe else None),
        coarse_grain=pipeline.CoarseGrainPlan(cker.width, kernel, floor_widths=tuple(widths)),
        load=pipeline.LoadPlan("point", 1.0, angle), floor=floor, walls=walls, floor_points=801, grid=grid,
        measures=measures.NAMES)
    res = pipeline.run(pairing, network=net)
    slab, fl = res.slab, res.floor
    x = fl["x"]
    if use_fe:
        fe_floor = fl["continuum"]
        # the series is exact for roller walls and takes milliseconds: drawn beside FE
        s_series = series.floor_stress(slab, PointForce(1.0, angle), x) if series_ok else None
    else:
        fe_floor, s_series = None, fl["continuum"]
    fd = res.distances["err_floor"]
    params = dict(rows=int(net.rows), columns=int(net.columns), K1=float(net.K1), K2=float(net.K2),
                  floor=micro.boundary.floor_model(floor, net).describe(), walls=walls, angle=float(angle),
                  widths=widths, kernel=cker.name, contour_width=cker.width)
    # the continuum stress is singular at the load point (NaN in the pipeline's field): the
    # map shows it at the most compressive value of the rest, as the field tends there
    cont = res.bulk["continuum"][..., 1]
    cont = np.where(np.isnan(cont), np.nanmin(cont), cont)
    return Overlay(params, res.sol, slab, fd.data["x"], fd.data["micro"], x, s_series, fe_floor,
                   fl["micro_widths"], res.bulk["x"], res.bulk["z"], res.bulk["micro"][..., 1], cont,
                   info=res.info, distances=res.distances)


def _save(fig, folder, stem):
    return save_figure(fig, folder, stem)


def plot_floor(ov: Overlay, folder, stem="overlay_floor") -> list:
    """``-sigma_zz(x, 0)`` in units of ``F/h`` versus ``x/h``: the continuum curves on a
    fine grid, the micro floor forces per unit length as points, the coarse-grained
    micro floor stress for each width; PNG and PDF paths."""
    h = ov.h
    fig = fs.new_figure((7.5, 4.8))
    ax = fig.add_subplot()
    if ov.series_floor is not None:
        ax.plot(ov.x / h, -h * ov.series_floor, **fs.style("continuum"), label="continuum (series)")
    if ov.fe_floor is not None:
        q = "continuum_fe" if ov.series_floor is not None else "continuum"
        ax.plot(ov.x / h, -h * ov.fe_floor, **fs.style(q), label="continuum (FE)")
    ax.plot(ov.x_micro / h, -h * ov.micro_floor, **fs.style("micro"), label="micro: floor force per unit length")
    for i, (w, prof) in enumerate(ov.cg_floor.items()):
        ax.plot(ov.x / h, -h * prof, **fs.style("coarse_grained", i),
                label=f"micro coarse-grained, {ov.params['kernel']} w = {w:g} d")
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.set_xlabel(fs.axis_label("x", "h"))
    ax.set_ylabel(fs.stress_label(floor=True))
    ax.set_title(ov.title(), fontsize=fs.TITLE_SIZE)
    ax.grid(True, alpha=0.3)
    fs.legend(ax)
    return _save(fig, folder, stem)


def plot_contours(ov: Overlay, folder, stem="overlay_contours", levels=None) -> list:
    """Maps of ``-sigma_zz`` [F/h]: coarse-grained micro | continuum on one colour scale
    (capped at 4x the floor peak: the point load is singular; the colour bar's arrow
    marks the clipped values), and their difference on a diverging scale (clipped at the
    98th percentile of its magnitude, which near the load is dominated by the
    singularity).  ``levels`` is accepted for compatibility; the levels are the colour
    scale's round ones."""
    h = ov.h
    m = -h * ov.micro_szz
    c = -h * ov.continuum_szz
    diff = m - c
    # the load spot dominates the range: cap at a few times the floor peak so that the
    # spreading through the bulk is visible
    cap = min(float(np.nanpercentile(m, 99.5)), 4.0 * float(np.max(-h * ov.micro_floor)))
    scale = fs.colour_scale(m, c, upper=cap)
    q = float(np.nanpercentile(np.abs(diff), 98.0))
    dscale = fs.colour_scale(diff, lower=-q, upper=q, symmetric=True)
    fig = fs.new_figure((15.0, 3.7), layout="constrained")
    axes = fig.subplots(1, 3, sharey=True)
    xh, zh = ov.grid_x / h, ov.grid_z / h
    names = (f"micro, coarse-grained ({ov.params['kernel']} w = {ov.params['contour_width']:g} d)", "continuum",
             "difference micro - continuum")
    for ax, f, sc, name in zip(axes, (m, c, diff), (scale, scale, dscale), names):
        cs = fs.contour_map(ax, xh, zh, f, sc)
        ax.set_title(name, fontsize=fs.TITLE_SIZE)
        ax.set_xlabel(fs.axis_label("x", "h"))
        ax.set_aspect("equal")
        if sc is scale:
            field_cs = cs
    axes[0].set_ylabel(fs.axis_label("z", "h"))
    fs.colour_bar(fig, field_cs, scale, ax=axes[:2], shrink=0.85, label=fs.stress_label())
    fs.colour_bar(fig, cs, dscale, ax=axes[2], shrink=0.85, label=r"$\Delta(-\sigma_{zz})$  [F/h]")
    fig.suptitle(ov.title(), fontsize=fs.TITLE_SIZE)
    return _save(fig, folder, stem)


def plot_force_chains(ov: Overlay, folder, stem="overlay_chains") -> list:
    """The bond forces drawn by :func:`micro.plots.force_chains` (compression grey,
    tension black, line width proportional to ``|f|``, legend with a force scale in
    units of the applied force ``F``)."""
    fig = fs.new_figure((10.0, 4.8))
    ax = fig.add_subplot()
    mplots.force_chains(ov.sol, ax=ax)
    ax.set_title("Force chains: " + ov.title(), fontsize=fs.TITLE_SIZE)
    return _save(fig, folder, stem)


def save_all(ov: Overlay, folder, stem="overlay") -> dict:
    """All three figures; returns ``{"floor": [png, pdf], "contours": [...], "chains": [...]}``."""
    return dict(floor=plot_floor(ov, folder, stem + "_floor"), contours=plot_contours(ov, folder, stem + "_contours"),
                chains=plot_force_chains(ov, folder, stem + "_chains"))
