"""Micro laid on continuum: the seed's figures for one scene.

For a network and a load, :func:`compute` runs the pipeline (:func:`compare.pipeline.run`:
the network's solution, its equivalent continuum slab, series or FE, the coarse-grained
fields and the distances of :mod:`compare.measures`, ``Overlay.distances``) and keeps
everything needed for three figures:

- :func:`plot_floor`: ``-h sigma_zz`` at the floor versus ``x/h``: the continuum curve(s),
  the micro floor forces per unit length as points, the coarse-grained micro floor
  stress for each width;
- :func:`plot_contours`: side-by-side contour maps of ``-h sigma_zz`` in the slab, the
  coarse-grained micro field next to the continuum one, on one colour scale;
- :func:`plot_force_chains`: the bond forces, line width proportional to ``|T|``.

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
from core.figures import save_figure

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
                  floor=micro.boundary.floor_model(floor).describe(), walls=walls, angle=float(angle),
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
    """``-h sigma_zz(x, 0)`` versus ``x/h``; PNG and PDF paths."""
    from matplotlib.figure import Figure

    h = ov.h
    fig = Figure(figsize=(7.5, 4.8))
    ax = fig.add_subplot()
    if ov.series_floor is not None:
        ax.plot(ov.x / h, -h * ov.series_floor, "k-", lw=1.6, label="continuum (series)")
    if ov.fe_floor is not None:
        ax.plot(ov.x / h, -h * ov.fe_floor, "--", color="tab:orange", lw=1.4, label="continuum (FE)")
    ax.plot(ov.x_micro / h, -h * ov.micro_floor, "o", ms=3.5, mfc="none", color="tab:blue",
            label="micro: floor force / length")
    for i, (w, prof) in enumerate(ov.cg_floor.items()):
        ax.plot(ov.x / h, -h * prof, "-", lw=1.1, color=f"C{i + 2}", label=f"micro coarse-grained, {ov.params['kernel']} w={w:g}d")
    ax.set_xlabel("x / h")
    ax.set_ylabel(r"$-h\,\sigma_{zz}$ at the floor (per unit force)")
    ax.set_title(ov.title(), fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, folder, stem)


def plot_contours(ov: Overlay, folder, stem="overlay_contours", levels=21) -> list:
    """Side-by-side maps of ``-h sigma_zz``: coarse-grained micro | continuum, one colour
    scale (from the micro field, capped at 4x the floor peak; both fields are clipped
    to it near the load)."""
    from matplotlib.figure import Figure

    h = ov.h
    m = -h * ov.micro_szz
    c = -h * ov.continuum_szz
    # the load spot dominates the range: cap at a few times the floor peak so that the
    # spreading through the bulk is visible
    vmax = min(float(np.percentile(m, 99.5)), 4.0 * float(np.max(-h * ov.micro_floor)))
    vmin = min(0.0, float(m.min()))
    lev = np.linspace(vmin, vmax, levels)
    fig = Figure(figsize=(11.0, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    X, Z = np.meshgrid(ov.grid_x / h, ov.grid_z / h)
    for ax, f, name in ((axes[0], m, f"micro, coarse-grained ({ov.params['kernel']} w={ov.params['contour_width']:g}d)"),
                        (axes[1], c, "continuum")):
        cs = ax.contourf(X, Z, np.clip(f, vmin, vmax), levels=lev, cmap="viridis")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("x / h")
        ax.set_aspect("equal")
    axes[0].set_ylabel("z / h")
    fig.colorbar(cs, ax=axes, shrink=0.85, label=r"$-h\,\sigma_{zz}$")
    fig.suptitle(ov.title(), fontsize=9)
    return _save(fig, folder, stem)


def plot_force_chains(ov: Overlay, folder, stem="overlay_chains") -> list:
    """The bond forces in the seed's style, drawn by :func:`micro.plots.force_chains`
    (line width ~ |T|; above-mean forces solid, the others thin dotted; compressive grey,
    tensile black)."""
    from matplotlib.figure import Figure

    from micro import plots as mplots

    fig = Figure(figsize=(9.0, 4.8))
    ax = fig.add_subplot()
    mplots.force_chains(ov.sol, ax=ax)
    ax.set_title("Force chains: " + ov.title(), fontsize=9)
    return _save(fig, folder, stem)


def save_all(ov: Overlay, folder, stem="overlay") -> dict:
    """All three figures; returns ``{"floor": [png, pdf], "contours": [...], "chains": [...]}``."""
    return dict(floor=plot_floor(ov, folder, stem + "_floor"), contours=plot_contours(ov, folder, stem + "_contours"),
                chains=plot_force_chains(ov, folder, stem + "_chains"))
