"""One figure style for the whole toolkit, and saving every figure as PNG and PDF.

Every figure of the toolkit is drawn with the pieces here, so that the same quantity
looks the same everywhere:

=========================  ==============================================================
quantity                   look (:func:`style`)
=========================  ==============================================================
``"micro"``                micro floor forces per unit length: open blue circles
``"continuum"``            continuum (series, or FE when it is the only one): black line
``"continuum_fe"``         continuum by finite elements beside the series: orange dashes
``"coarse_grained"``       coarse-grained micro field, one colour per width (``index``)
``"compression"``          compressive bond forces: grey (the paper's convention)
``"tension"``              tensile bond forces: black
``"open"``                 open bonds of a one-sided solve (no force): thin red dots
``"tangential"``           tangential contact forces of a packing: teal
``"disk"``                 particle outlines: light grey circles
=========================  ==============================================================

Axis labels (:func:`axis_label`, :func:`stress_label`) always carry their unit: lengths
in slab heights ``h`` or particle diameters ``d``, stresses (forces per unit length in
2D) in units of ``F/h`` for a point force ``F`` on a slab of height ``h``, so
``-sigma_zz [F/h]`` is the paper's ``-h sigma_zz / F``.

Contour maps share a colour scale (:func:`colour_scale`) whose ticks and contour levels
are round numbers; where a field is clipped (the point load is singular) the colour bar
says so with an ``extend`` arrow (:func:`colour_bar`).  Differences are drawn on a
diverging map centred on zero.

matplotlib is imported only when a figure is made (Agg, no screen).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from . import checks

FORMATS = ("png", "pdf")

#: Colours of the quantities (see the module docstring).
COMPRESSION = "0.55"
TENSION = "black"
OPEN_BOND = "tab:red"
TANGENTIAL = "#1b9e9e"
MICRO = "tab:blue"
CONTINUUM = "black"
CONTINUUM_FE = "tab:orange"
DISK = "0.82"
#: Coarse-grained curves, one per kernel width (in the order the widths are given).
COARSE_GRAINED = ("tab:green", "tab:purple", "tab:brown", "tab:olive", "tab:pink", "tab:cyan")
#: Colour maps: fields (one sign dominates) and differences (centred on zero).
FIELD_CMAP = "viridis"
DIFFERENCE_CMAP = "RdBu_r"
#: Title and legend font sizes.
TITLE_SIZE = 9
LEGEND_SIZE = 8

_STYLES = {
    "micro": dict(color=MICRO, marker="o", ms=3.5, mfc="none", ls="none", mew=0.9),
    "continuum": dict(color=CONTINUUM, ls="-", lw=1.6),
    "continuum_fe": dict(color=CONTINUUM_FE, ls="--", lw=1.4),
    "coarse_grained": dict(ls="-", lw=1.2),
    "compression": dict(color=COMPRESSION, ls="-", solid_capstyle="round"),
    "tension": dict(color=TENSION, ls="-", solid_capstyle="round"),
    "open": dict(color=OPEN_BOND, ls=":", lw=0.8),
    "tangential": dict(color=TANGENTIAL, ls="-", solid_capstyle="butt"),
    "disk": dict(color=DISK, lw=0.5),
}
QUANTITIES = tuple(_STYLES)

#: Markers of the micro-continuum measures (error plots), in the order of
#: ``compare.crossover.MEASURES``.
MEASURE_MARKERS = ("o", "s", "^", "D", "v")


def style(quantity: str, index: int = 0, **overrides) -> dict:
    """Line keywords (for ``Axes.plot``) of a quantity of the table above.

    ``index`` picks the colour of the ``index``-th coarse-graining width; ``overrides``
    replace single keywords (e.g. ``lw``)."""
    checks.choice("quantity", quantity, QUANTITIES)
    kw = dict(_STYLES[quantity])
    if quantity == "coarse_grained":
        kw["color"] = COARSE_GRAINED[checks.integer("index", index, low=0) % len(COARSE_GRAINED)]
    kw.update(overrides)
    return kw


def size_colours(n: int) -> list:
    """``n`` colours for a sequence of system sizes, small (dark) to large (light)."""
    import matplotlib

    n = checks.integer("n", n, low=1)
    cmap = matplotlib.colormaps[FIELD_CMAP]
    return [cmap(0.85 * i / max(1, n - 1)) for i in range(n)]


# ---------------------------------------------------------------------------- labels
LENGTH_UNITS = ("h", "d", "L")


def axis_label(coordinate: str, unit: str = "h") -> str:
    """``"x / h"``, ``"z / d"``, ...: a coordinate in units of the slab height ``h``,
    the particle diameter ``d`` or the slab width ``L``."""
    checks.choice("coordinate", coordinate, ("x", "z", "depth"))
    checks.choice("unit", unit, LENGTH_UNITS)
    return f"{coordinate} / {unit}"


def stress_label(component: str = "zz", *, floor: bool = False, unit: str = "F/h", sign: int = -1) -> str:
    r"""Label of a stress component with its unit, e.g. ``-σzz(x, 0) [F/h]``.

    In 2D a stress is a force per unit length; ``unit="F/h"`` says that the values
    drawn are ``sigma h / F`` (the paper's ``h sigma_zz`` per unit force).  ``sign=-1``
    labels the compression-positive ``-sigma`` that the figures draw."""
    checks.choice("component", component, ("xx", "zz", "xz"))
    checks.choice("sign", sign, (-1, 1))
    where = "(x, 0)" if floor else ""
    minus = "-" if sign < 0 else ""
    return rf"${minus}\sigma_{{{component}}}{where}$  [{unit}]"


def force_label(unit: str = "F") -> str:
    """``"|f| [F]"``: a bond force magnitude in units of the applied force."""
    return f"|f|  [{unit}]"


# ---------------------------------------------------------------------------- colour scales
@dataclass(frozen=True)
class ColourScale:
    """A colour scale shared by several maps.

    Attributes
    ----------
    vmin, vmax : float
        The ends of the scale (round numbers); values beyond them are clipped.
    ticks : (K,) float
        Colour-bar ticks (round numbers, from ``vmin`` to ``vmax``).
    levels : (M,) float
        Contour levels (the ticks subdivided evenly).
    extend : {"neither", "min", "max", "both"}
        The ends at which the data were clipped.
    cmap : str
    """

    vmin: float
    vmax: float
    ticks: np.ndarray
    levels: np.ndarray
    extend: str
    cmap: str

    def clip(self, field) -> np.ndarray:
        """The field clipped to the scale (NaN kept)."""
        return np.clip(np.asarray(field, dtype=float), self.vmin, self.vmax)


def _round_ticks(lo: float, hi: float, n: int, lo_fixed: bool, hi_fixed: bool) -> np.ndarray:
    """Round ticks from ``lo`` to ``hi``: a free end rounds outwards, a clip limit inwards
    (the colour bar's arrow says that there is more beyond it)."""
    from matplotlib.ticker import MaxNLocator

    t = MaxNLocator(nbins=n, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    step = float(t[1] - t[0])
    eps = 1e-9
    first = (np.ceil(lo / step - eps) if lo_fixed else np.floor(lo / step + eps)) * step
    last = (np.floor(hi / step + eps) if hi_fixed else np.ceil(hi / step - eps)) * step
    if last - first < 0.5 * step:  # a clip window narrower than one step: its own ends
        return np.array([lo, hi])
    k = int(round((last - first) / step))
    # integer multiples of the step, rounded to its digits: no 0.30000000000000004
    digits = max(0, 2 - int(np.floor(np.log10(step))))
    return np.round((np.round(first / step) + np.arange(k + 1)) * step, digits)


def colour_scale(*fields, lower=None, upper=None, symmetric=False, cmap=None, n_ticks=6,
                 levels_per_tick=4, zero_fraction=0.02) -> ColourScale:
    """One colour scale for several fields, with round ticks and levels.

    Parameters
    ----------
    *fields : arrays
        The fields drawn on this scale (NaN ignored).
    lower, upper : float, optional
        Clip limits (e.g. a few times the floor peak, to keep a singular point load from
        washing out the map); data beyond them are clipped and ``extend`` says so.
    symmetric : bool
        A scale ``[-m, m]`` centred on zero, on the diverging map (for differences).
    cmap : str, optional
        Default :data:`FIELD_CMAP`, or :data:`DIFFERENCE_CMAP` when ``symmetric``.
    n_ticks : int
        About this many colour-bar ticks.
    levels_per_tick : int
        Contour levels per tick interval.
    zero_fraction : float
        Values of the minority sign smaller than this fraction of the range (round-off
        around zero) do not stretch the scale past zero; they are clipped to it.
    """
    vals = np.concatenate([np.asarray(f, dtype=float).ravel() for f in fields]) if fields else np.array([])
    vals = vals[np.isfinite(vals)]
    if vals.size == 0:
        raise ValueError("fields: a colour scale needs at least one finite value")
    n_ticks = checks.integer("n_ticks", n_ticks, low=2, high=20)
    levels_per_tick = checks.integer("levels_per_tick", levels_per_tick, low=1, high=20)
    dmin, dmax = float(vals.min()), float(vals.max())
    lo = dmin if lower is None else max(dmin, float(lower))
    hi = dmax if upper is None else min(dmax, float(upper))
    lo_fixed, hi_fixed = lower is not None and dmin < lo, upper is not None and dmax > hi
    if symmetric:
        m = max(abs(lo), abs(hi))
        lo, hi = -m, m
        lo_fixed = hi_fixed = lo_fixed or hi_fixed
    else:
        span = hi - lo
        if lo < 0 < hi and -lo < zero_fraction * span:
            lo, lo_fixed = 0.0, True
        elif lo < 0 < hi and hi < zero_fraction * span:
            hi, hi_fixed = 0.0, True
    if not hi > lo:
        pad = 1e-12 + 1e-6 * abs(hi)
        lo, hi = lo - pad, hi + pad
    ticks = _round_ticks(lo, hi, n_ticks, lo_fixed, hi_fixed)
    if symmetric and ticks.size > 2:  # keep zero in the middle after rounding
        step = ticks[1] - ticks[0]
        k = int(round(max(abs(ticks[0]), abs(ticks[-1])) / step))
        ticks = np.round(np.arange(-k, k + 1) * step, max(0, 2 - int(np.floor(np.log10(step)))))
    vmin, vmax = float(ticks[0]), float(ticks[-1])
    levels = np.linspace(vmin, vmax, (len(ticks) - 1) * levels_per_tick + 1)
    tol = 1e-12 * (vmax - vmin)
    below, above = dmin < vmin - tol, dmax > vmax + tol
    extend = {(False, False): "neither", (True, False): "min", (False, True): "max", (True, True): "both"}[
        (below, above)]
    return ColourScale(vmin, vmax, ticks, levels, extend,
                       cmap or (DIFFERENCE_CMAP if symmetric else FIELD_CMAP))


def contour_map(ax, x, z, field, scale: ColourScale):
    """Filled contours of ``field`` (shape ``(len(z), len(x))``) on ``scale``; NaN points
    are left blank.  Returns the contour set (for :func:`colour_bar`)."""
    return ax.contourf(x, z, scale.clip(field), levels=scale.levels, cmap=scale.cmap, extend=scale.extend)


def colour_bar(fig, mappable, scale: ColourScale, *, ax=None, label: str = "", **kwargs):
    """A colour bar with the scale's round ticks and its ``extend`` arrows."""
    kwargs.setdefault("extend", scale.extend)
    cb = fig.colorbar(mappable, ax=ax, ticks=scale.ticks, **kwargs)
    cb.set_label(label)
    return cb


# ---------------------------------------------------------------------------- figures
def new_figure(figsize=(7.0, 4.8), **kwargs):
    """A matplotlib ``Figure`` (Agg, no pyplot state); ``kwargs`` go to ``Figure``
    (e.g. ``layout="constrained"``)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, **kwargs)


def log_axes(ax, x=True, y=True):
    """Logarithmic axes labelled with plain round numbers (1, 2, 5, 10, 20, ... and
    0.01, 0.02, 0.05, ...) rather than powers of ten with minor-tick clutter."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for on, axis, setter in ((x, ax.xaxis, ax.set_xscale), (y, ax.yaxis, ax.set_yscale)):
        if not on:
            continue
        setter("log")
        axis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(plain)
        axis.set_minor_formatter(NullFormatter())
    return ax


def power_law_label(prefactor: float, exponent: float, variable: str = "h/d") -> str:
    """``"fit 0.31 (h/d)^-0.91"`` in mathtext."""
    return rf"fit ${prefactor:.2g}\,({variable})^{{{exponent:.2f}}}$"


def legend(ax, **kwargs):
    """The toolkit's legend: small font, frame slightly transparent."""
    kwargs.setdefault("fontsize", LEGEND_SIZE)
    kwargs.setdefault("framealpha", 0.85)
    return ax.legend(**kwargs)


def save_figure(fig, folder, stem: str, dpi: int = 150) -> list[str]:
    """Save a matplotlib figure as ``folder/stem.png`` and ``folder/stem.pdf``.

    The folder is created if needed (an unwritable one is a ``ValueError`` naming it);
    the PNG is rasterised at ``dpi``.  Returns the two paths.
    """
    checks.folder("folder", folder)
    paths = []
    for ext in FORMATS:
        path = os.path.join(os.fspath(folder), f"{stem}.{ext}")
        fig.savefig(path, dpi=dpi if ext == "png" else None, bbox_inches="tight")
        paths.append(path)
    return paths
