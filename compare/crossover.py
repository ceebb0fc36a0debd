"""Crossover study: at what size does a spring network look like an elastic continuum?

For a list of lattice sizes (``rows``; the width follows at a fixed aspect ratio) the
study solves the network (:func:`micro.solve`) and its equivalent continuum slab
(:func:`micro.equivalent_slab`, solved by the semi-analytical :mod:`continuum.series`
or, optionally, the finite-element :func:`continuum.solve`), coarse-grains the network
and measures the distance between the two.

The distances are those of :mod:`compare.measures` (one definition each, with its
formula there and in the README): ``err_floor`` (micro floor forces per length against
``sigma_zz(x, 0)``, share-weighted L2), ``err_cg`` (coarse-grained floor forces against
the equally smeared continuum floor stress) and ``err_bulk`` (coarse-grained stress
against the continuum stress over the slab without ``R = c + d`` of the load point and
the corners).  Each size is one :func:`compare.pipeline.run` of
:func:`compare.pipeline.size_pairing`; :func:`size_row` turns its result into a table
row and :func:`assemble` fits the sizes into a :class:`CrossoverResult`.

Fit: ``err = A (h/d)**p`` by least squares in log-log over the sizes with a finite
error (at least three: two points leave no scatter to measure the fit by), with the
standard error of ``p``; the size where an error falls below 10 %, 5 %, 1 % is
``(thr/A)**(1/p)``, flagged as an extrapolation when it lies outside the sizes fitted,
and, for reference, the smallest measured size at or below it.

One-sided crossovers (``one_sided=True``): the network of one-sided springs under its weight
against the one-sided continuum (:mod:`continuum.one_sided`) of its own size, at a fixed
``g h^2 / F`` and ``L/h``.  Below the load the horizontal family is open and the material is
locally hyperbolic: each oblique family carries its force down its own direction undamped,
so the floor response keeps the shape of the load at the top at every depth, on the grain
scale, where an elastic slab forgets it as ``(w/h)^2``: spreading the network's force from
one particle over five changes its floor response by an amount that does not fall with the
size up to ``w/h`` of about 1/10 (and slowly beyond), a harmonic lattice's by one that falls
four times per doubling of the size
(``benchmarks/one_sided_crossover.py``, the README's one-sided section).  So a network's
force on one particle has no exact continuum counterpart: the continuum's load over one
``d`` (the default), over two, a ``cos^2`` of width ``d`` or two narrow loads at ``x = +-d/2``
each leave a distance that does not fall to zero with the size and moves with the shape
chosen.  ``load_width`` spreads the force over the same width on both sides (the network's
top-row particles each take their cell's part of the uniform traction), over a width fixed in
``d`` (which still leaves a plateau: ``w/h`` shrinks as the network grows, the continuum
problem changes with the size and a difference at the centre grows), or ``load_fraction``
spreads it over a fixed fraction of each size's height: then every size solves the same
continuum problem and the distance falls with the size, a crossover in the plain sense (down
to about the continuum's own discretisation error).  With
the default load (one particle against one ``d``) the distances of a one-sided study are a
plateau set by the load's description, and their fitted exponent is not a crossover exponent.
"""

from __future__ import annotations

import csv
import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

import micro
from core import checks
from core import figures as fs
from core.figures import save_figure

from . import pipeline
from .kernels import kernel as make_kernel
from .measures import DESCRIPTIONS, NAMES

DEFAULT_ROWS = (4, 8, 16, 32, 64, 128, 256)
THRESHOLDS = (0.10, 0.05, 0.01)
MEASURES = NAMES
#: Points of the continuum floor curve drawn for every size (:func:`plot_profiles`).
PROFILE_POINTS = 401


@dataclass
class CrossoverResult:
    """Outcome of :func:`run`.

    Attributes
    ----------
    table : list of dict
        One row per size: ``rows, columns, n_particles, n_bonds, h`` (continuum height,
        in ``d``), ``L``, ``err_floor, err_cg, err_bulk``, ``t_micro, t_continuum,
        t_cg`` (seconds).
    fit : dict
        Per measure the :func:`fit_power_law` dict (``exponent`` with its
        ``exponent_stderr``, ``prefactor``, ``h_range`` fitted over, ``h_at`` and
        ``extrapolated`` per threshold, ``measured_at``; ``h`` in particle diameters), or
        None where the fit was refused (fewer than three sizes; the reason in
        ``info["fit_refused"]``).
    params : dict
        The study's inputs.
    profiles : list of dict
        Per size: ``h``; ``x``, ``share`` (floor length per contact), ``micro`` (floor
        stress per unit length), ``continuum`` (at the same ``x``); ``x_fine``,
        ``continuum_fine`` (the continuum floor stress on a fine grid); ``x_cg``,
        ``micro_cg``, ``continuum_cg`` (the coarse-grained and equally smeared profiles).
    info : dict
        ``total_seconds``, the solver used, ``fit_refused`` ({measure: reason}).
    """

    table: list
    fit: dict
    params: dict
    profiles: list = field(default_factory=list, repr=False)
    info: dict = field(default_factory=dict)

    def column(self, name) -> np.ndarray:
        return np.array([row[name] for row in self.table], dtype=float)

    def summary(self) -> str:
        """The table and the fits as text."""
        p = self.params
        lines = [
            f"crossover: {network_text(p)} floor={p['floor_label']} walls={p['walls']} "
            f"angle={p['angle']:g} kernel={p['kernel']} w={p['width']:g} aspect L/h={p['aspect']:g}"
            + (f" disorder={p['disorder']:g} cutoff={p['cutoff']} seed={p['seed']}" if "disorder" in p else "")
            + (f" moduli={p['moduli']}" if p.get("moduli", "lattice") != "lattice" else "")
            + (f" one_sided=True weight={p['weight']:g}" if p.get("one_sided") and "weight" in p else "")
            + (f" load_width={p['load_width']:g}" if "load_width" in p else "")
            + (f" load_fraction={p['load_fraction']:g} (load width fraction*h per size)"
               if "load_fraction" in p else "")
            + "".join(f" {k}={p[k]}" for k in ("continuum_mesh", "continuum_intorder", "continuum_load_profile")
                      if k in p),
            *([(f"ensemble of {p['n_seeds']} seeds per size: every distance is the mean over the realisations "
                "(each against its own continuum), +- its standard error")] if p.get("n_seeds", 1) > 1 else []),
            f"{'rows':>5} {'cols':>5} {'h/d':>8} {'err_floor':>10} {'err_cg':>10} {'err_bulk':>10} "
            f"{'t_micro':>8} {'t_cont':>7} {'t_cg':>6}",
        ]
        for r in self.table:
            lines.append(
                f"{r['rows']:5d} {r['columns']:5d} {r['h']:8.2f} {r['err_floor']:10.3e} {r['err_cg']:10.3e} "
                f"{r['err_bulk']:10.3e} {r['t_micro']:8.2f} {r['t_continuum']:7.3f} {r['t_cg']:6.2f}"
                + ("  +- " + " ".join(f"{r[m + '_stderr']:.2e}" for m in MEASURES) if "err_floor_stderr" in r else "")
            )
        for m, f in self.fit.items():
            lines.append(fit_text(m, f if f is not None else self.info.get("fit_refused", {}).get(m, "no fit")))
        lines += [f"  {m}: {DESCRIPTIONS[m]}" for m in MEASURES]
        lines.append(f"total {self.info.get('total_seconds', float('nan')):.1f} s")
        return "\n".join(lines)

    def write_csv(self, path) -> str:
        keys = list(self.table[0])
        with open(path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=keys)
            w.writeheader()
            w.writerows(self.table)
        return str(path)

    def plot(self, folder, stem="crossover") -> list:
        """Error versus ``h/d`` (log-log, fitted power laws, threshold lines) and the
        floor profiles of every size, as PNG and PDF in ``folder``; returns the paths."""
        return plot_error(self, folder, stem) + plot_profiles(self, folder, stem + "_profiles")


# ---------------------------------------------------------------------------- study
def lattice_size(rows, aspect):
    """``columns`` for ``rows`` at ``L/h = aspect``: :func:`micro.columns_for`."""
    return micro.columns_for(rows, aspect)


def floor_label(floor) -> str:
    """A floor as the reports print it."""
    if isinstance(floor, str):
        return floor
    if isinstance(floor, tuple) and floor[0] == "winkler_scaled":
        return f"winkler(kn h/C22={floor[1]:g}, kt h/C66={floor[2]:g})"
    if isinstance(floor, tuple):
        return f"winkler(kn={floor[1]:g}, kt={floor[2]:g})"
    return getattr(floor, "describe", lambda: repr(floor))()


def size_row(paired) -> tuple:
    """One size of the study from a :func:`compare.pipeline.run` result: the table row
    (``rows, columns, n_particles, n_bonds, h, L``, the distances, ``t_micro,
    t_continuum, t_cg`` in s) and the floor profiles."""
    net, slab, t = paired.network, paired.slab, paired.info["times"]
    plan = paired.pairing.micro  # a packing has no rows and columns of its own: its plan's
    rows, columns = (getattr(net, "rows", None) or plan.rows), (getattr(net, "columns", None) or plan.columns)
    row = dict(rows=int(rows), columns=int(columns), n_particles=int(net.positions.shape[0]),
               n_bonds=int(net.bonds.shape[0]), h=float(slab.height), L=float(slab.width),
               **{m: paired.measure(m) for m in MEASURES},
               t_micro=t.get("network", 0.0) + t.get("micro solution", 0.0), t_continuum=t.get("continuum solution", 0.0),
               t_cg=sum(t.get(m, 0.0) for m in MEASURES))
    fl, cg = paired.distances["err_floor"].data, paired.distances["err_cg"].data
    # the continuum curve of the profile figure, on a grid much finer than the contacts
    x_fine = np.linspace(-slab.width / 2, slab.width / 2, PROFILE_POINTS)
    profile = dict(h=row["h"], x=fl["x"], share=fl["share"], micro=fl["micro"], continuum=fl["continuum"],
                   x_fine=x_fine, continuum_fine=np.asarray(paired.continuum.floor_stress(x_fine), float),
                   x_cg=cg["x"], micro_cg=cg["micro"], continuum_cg=cg["continuum"])
    return row, profile


def assemble(table, profiles, params, seconds) -> "CrossoverResult":
    """The study from its sizes: rows sorted by size, power laws fitted
    (:func:`fit_power_law`)."""
    order = np.argsort([r["rows"] for r in table], kind="stable")
    table = [table[i] for i in order]
    profiles = [profiles[i] for i in order]
    fits = {m: fit_or_reason([t["h"] for t in table], [t[m] for t in table]) for m in MEASURES}
    fit = {m: (f if isinstance(f, dict) else None) for m, f in fits.items()}
    refused = {m: f for m, f in fits.items() if not isinstance(f, dict)}
    return CrossoverResult(table, fit, params, profiles, info=dict(total_seconds=seconds, fit_refused=refused,
                                                                   continuum=params.get("continuum")))


def load_text(p, sep=" ") -> str:
    """A one-sided study's springs, weight and load (``params``), for headers and titles: the
    same network sizes give different studies with them ("" for a linear one)."""
    if not p.get("one_sided"):
        return ""
    text = f"{sep}one-sided springs" + (f"{sep}weight g h^2/F={p['weight']:g}" if "weight" in p else "")
    if p.get("load_width") == 0:
        text += f"{sep}point force on both sides"
    elif "load_width" in p:
        text += f"{sep}load over {p['load_width']:g} d"
    elif "load_fraction" in p:
        text += f"{sep}load over {p['load_fraction']:g} h"
    return text


def network_text(p, sep=" ") -> str:
    """What the study grows: ``params["network"]`` (a packing's description) or the lattice's
    ``K1``, ``K2``."""
    if p.get("network"):
        return p["network"]
    return f"K1={p['K1']:g}{sep}K2={p['K2']:g}"


def study_params(rows, K1, K2, floor, walls, width, kernel, aspect, angle, continuum, rtol=None, disorder=0.0,
                 cutoff=None, seed=None, disorder_kind="uniform") -> dict:
    """The ``params`` of a :class:`CrossoverResult`."""
    params = dict(rows=sorted(rows), K1=K1, K2=K2, floor=floor, floor_label=floor_label(floor), walls=walls,
                  width=float(width), kernel=make_kernel(kernel, width).name, aspect=aspect, angle=float(angle),
                  continuum=continuum, rtol=rtol)
    if disorder or cutoff is not None:
        params.update(disorder=float(disorder), cutoff=cutoff, seed=seed, disorder_kind=disorder_kind)
    return params


def write(result, out) -> None:
    """``crossover.csv``, ``crossover.txt`` and the plots of ``result`` in ``out``."""
    result.write_csv(os.path.join(out, "crossover.csv"))
    with open(os.path.join(out, "crossover.txt"), "w") as fh:
        fh.write(result.summary() + "\n")
    result.plot(out)


def run(rows=DEFAULT_ROWS, K1=1.0, K2=1.0, floor="rigid", walls="roller", width=1.0, kernel="gaussian",
        aspect=2.0, angle=90.0, bulk=True, continuum="series", out=None, progress=True, *,
        disorder=0.0, cutoff=None, seed=None, disorder_kind="uniform", layout="symmetric",
        rtol=None, moduli="lattice", one_sided=False, weight=0.0, load_width=None,
        load_fraction=None) -> CrossoverResult:
    """Run the crossover study (module docstring).

    Parameters
    ----------
    rows : sequence of int
        Lattice rows, each >= 3 (the height is ``(rows - 1) sqrt(3)/2`` diameters).
    K1, K2 : float
        Horizontal and oblique spring constants (> 0).
    floor : "rigid", "frictionless" or ("winkler", kn, kt)
        The floor under network and slab (a compliant floor: Winkler springs per unit
        length, with ``d = 1`` the same per particle).
    walls : {"roller", "clamped", "free"}
        Side walls; ``continuum="series"`` needs roller walls.
    width : float
        Coarse-graining width (RMS radius, diameters), > 0.
    kernel : {"gaussian", "lucy", "heaviside"}
    aspect : float
        ``L/h`` of the equivalent slab, > 0 (``columns = micro.columns_for(rows, aspect)``).
    angle : float
        Load angle in degrees (90 = straight down), unit magnitude.
    bulk : bool
        Also measure the bulk field (``err_bulk``).
    continuum : {"series", "fe"}
        Continuum solver: the semi-analytical series (fast, roller walls) or FE.
    out : path, optional
        Folder: writes ``crossover.csv``, ``crossover.txt`` and the plots there.
    progress : bool
        Print one line per size to stderr.
    disorder, cutoff, seed, disorder_kind, layout
        The network of every size, as in :func:`micro.triangular_lattice` (default: the
        perfect lattice).
    moduli : {"lattice", "effective"}
        The continuum's moduli (:class:`compare.pipeline.ContinuumPlan`): the lattice's
        ``Material.lattice(K1, K2)``, or every network's own effective moduli (for
        disordered networks; :mod:`compare.ensemble` for ensembles).
    rtol : float, optional
        Accuracy of the continuum solution (series truncation, FE target); default the
        series' own (1e-12) and FE's fixed mesh.
    one_sided, weight
        One-sided springs (no tension) under gravity, compared with the continuum of
        one-sided bond families (:mod:`continuum.one_sided`; needs ``continuum="fe"``).
        ``weight`` (> 0 with ``one_sided``) is the dimensionless load ``g h**2 / F`` (``g``
        the weight per unit area of the slab, ``F`` the point force): held fixed as the
        network grows, so that every size solves the same dimensionless problem and one
        continuum profile (``sigma h / F`` against ``x / h``) serves them all; each size
        has ``F = 1`` and ``g = weight / h**2``.
    load_width : float, optional
        With ``one_sided``: the force spread uniformly over ``load_width`` diameters of the
        top surface on both sides (:class:`compare.pipeline.LoadPlan`'s ``width``: the network's
        top-row particles each take their cell's part, the continuum the traction
        ``F / load_width``).  None (default): the network's force on the loaded particle and the
        continuum's load over one ``d`` (its cell).  Fixed in ``d``, so its share ``w/h`` of the
        slab shrinks as the network grows (module docstring: one-sided crossovers).
    load_fraction : float, optional
        With ``one_sided``, instead of ``load_width``: the width a fixed fraction of each
        size's height, ``load_width = load_fraction * h`` (in ``(0, 1]``), so that every size
        solves the same continuum problem and the distance measures the network's approach
        to it (module docstring).

    Returns
    -------
    CrossoverResult
    """
    rows = [checks.integer("rows", r, low=3) for r in np.atleast_1d(np.asarray(rows)).tolist()]
    if not rows:
        raise ValueError("rows must list at least one size")
    K1 = checks.positive("K1", K1)
    K2 = checks.positive("K2", K2)
    aspect = checks.positive("aspect", aspect)
    bulk, progress = checks.boolean("bulk", bulk), checks.boolean("progress", progress)
    checks.choice("walls", walls, ("roller", "clamped", "free"))
    checks.choice("continuum", continuum, ("series", "fe"))
    one_sided = checks.boolean("one_sided", one_sided)
    weight = checks.real("weight", weight, low=0.0, high=1e12)
    if one_sided and not weight > 0:
        raise ValueError("weight must be > 0 with one_sided springs: g h^2 / F, the weight that pre-compresses "
                         "them (the paper's 30 rows x 81 under 150 particle weights: about 4.9)")
    if weight > 0 and not one_sided:
        raise ValueError("weight > 0 needs one_sided=True: with linear springs gravity only adds its own "
                         "response, and the study compares the point force's")
    if continuum == "series" and walls != "roller":
        raise ValueError("continuum='series' needs walls='roller'; use continuum='fe' for other walls")
    if load_width is not None:
        load_width = checks.real("load_width", load_width, low=0.0, high=1e12) or 0.0  # -0.0: the point force
        if 0 < load_width < 1e-6:
            raise ValueError(f"load_width must be None, 0 (the point force) or at least 1e-6 (diameters d; at most "
                             f"the top row of the smallest network), got {load_width:g}")
        if not one_sided:
            raise ValueError(f"load_width={load_width:g} needs one_sided=True: a linear continuum takes the point "
                             "force (continuum.solve), the limit of spread loads")
    if load_fraction is not None:
        load_fraction = checks.real("load_fraction", load_fraction, low=0.0, high=1.0, low_open=True)
        if not one_sided:
            raise ValueError(f"load_fraction={load_fraction:g} needs one_sided=True: a linear continuum takes the "
                             "point force (continuum.solve), the limit of spread loads")
        if load_width is not None:
            raise ValueError("give load_width (fixed, in d) or load_fraction (a fraction of h), not both")
    make_kernel(kernel, width)
    if out is not None:  # before the work: a folder that cannot be written is a ValueError
        checks.folder("out", out)
    t_start = time.perf_counter()
    table, profiles = [], []
    for r in sorted(rows):
        pairing = pipeline.size_pairing(r, aspect=aspect, K1=K1, K2=K2, floor=floor, walls=walls, angle=angle,
                                        width=width, kernel=kernel, continuum=continuum, rtol=rtol, bulk=bulk,
                                        disorder=disorder, cutoff=cutoff, seed=seed, disorder_kind=disorder_kind,
                                        layout=layout, moduli=moduli, one_sided=one_sided,
                                        gravity=weight / ((r - 1) * micro.ROW_SPACING) ** 2 if one_sided else 0.0,
                                        load_width=load_width if load_fraction is None
                                        else load_fraction * (r - 1) * micro.ROW_SPACING)
        try:
            paired = pipeline.run(pairing)
        except ValueError as e:
            if load_fraction is None or "load_width" not in str(e):
                raise
            # the width the user did not give: say where it came from
            raise ValueError(f"load_fraction={load_fraction:g} spreads the load over load_fraction * h = "
                             f"{pairing.load.width:g} d at {r} rows, which does not fit: {e}") from e
        row, profile = size_row(paired)
        table.append(row)
        profiles.append(profile)
        if progress:
            print(f"crossover rows={r:4d} cols={row['columns']:4d} h/d={row['h']:7.2f} "
                  + " ".join(f"{m}={row[m]:.3e}" for m in MEASURES)
                  + f" ({row['t_micro'] + row['t_continuum'] + row['t_cg']:.2f} s)", file=sys.stderr, flush=True)
    params = study_params(rows, K1, K2, floor, walls, width, kernel, aspect, angle, continuum, rtol, disorder,
                          cutoff, seed, disorder_kind)
    if one_sided:
        params.update(one_sided=True, weight=float(weight))
        if load_width is not None:
            params["load_width"] = float(load_width)
        if load_fraction is not None:
            params["load_fraction"] = float(load_fraction)
    result = assemble(table, profiles, params, time.perf_counter() - t_start)
    if out is not None:
        write(result, out)
    return result


#: The anisotropies and floors of the standard study matrix (K2 = 1; the compliant
#: floor: Winkler springs kn = kt = 0.5 per unit length, i.e. per bottom particle).
MATRIX_K1 = (1.0, 0.1, 0.01)
MATRIX_FLOORS = ("rigid", ("winkler", 0.5, 0.5))


def run_matrix(rows=DEFAULT_ROWS, K1s=MATRIX_K1, floors=MATRIX_FLOORS, width=1.0, kernel="gaussian",
               aspect=2.0, bulk=True, out=None, progress=True) -> dict:
    """:func:`run` for every anisotropy ``K1/K2`` (``K2 = 1``) and floor.

    Returns ``{(K1, floor_label): CrossoverResult}``; with ``out``, each case goes to
    its own subfolder and ``matrix.txt`` / ``matrix.png`` / ``matrix.pdf`` compare them.
    """
    results = {}
    for K1 in K1s:
        for floor in floors:
            sub = None
            if out is not None:
                sub = os.path.join(out, f"K1_{K1:g}_{floor_label(floor).replace(' ', '').replace(',', '_')}")
            res = run(rows=rows, K1=K1, K2=1.0, floor=floor, width=width, kernel=kernel, aspect=aspect, bulk=bulk,
                      out=sub, progress=progress)
            results[(K1, floor_label(floor))] = res
    if out is not None:
        with open(os.path.join(out, "matrix.txt"), "w") as fh:
            fh.write(matrix_summary(results) + "\n")
        plot_matrix(results, out)
    return results


def matrix_summary(results) -> str:
    """One line per case: fitted exponent with its standard error and the sizes for
    10/5/1 % (floor measure); a size outside the measured range is marked ``*``
    (an extrapolation of the fitted law)."""
    lines = [f"{'K1/K2':>6} {'floor':>28} {'exponent':>15} {'h(10%)':>8} {'h(5%)':>8} {'h(1%)':>8}  "
             "err_floor by h/d"]
    marked = False
    for (K1, fl), res in results.items():
        f = res.fit["err_floor"]
        errs = " ".join(f"{r['h']:.0f}:{r['err_floor']:.2g}" for r in res.table)
        if f is None:
            lines.append(f"{K1:6g} {fl:>28} {'-':>15}  {errs}")
            continue
        sizes = []
        for t in THRESHOLDS:
            star = "*" if f["extrapolated"][t] and math.isfinite(f["h_at"][t]) else ""
            marked = marked or bool(star)
            sizes.append(f"{f['h_at'][t]:.3g}{star}".rjust(8))
        exp = f"{f['exponent']:.3f}+-{f['exponent_stderr']:.3f}"
        lines.append(f"{K1:6g} {fl:>28} {exp:>15} {' '.join(sizes)}  {errs}")
    if marked:
        lines.append("* outside the sizes measured: an extrapolation of the fitted law")
    return "\n".join(lines)


def plot_matrix(results, folder, stem="matrix", measure="err_floor") -> list:
    """Error versus ``h/d`` for every case of :func:`run_matrix` on one log-log plot."""
    fig = fs.new_figure((7.0, 5.0))
    ax = fig.add_subplot()
    for i, ((K1, fl), res) in enumerate(results.items()):
        h, e = res.column("h"), res.column(measure)
        ok = np.isfinite(e)
        mk = "o" if "rigid" in fl else "s"
        f = res.fit.get(measure)
        lab = f"K1/K2 = {K1:g}, {fl}" + (rf": $\propto (h/d)^{{{f['exponent']:.2f}}}$" if f else "")
        ax.loglog(h[ok], e[ok], mk + "-", color=f"C{i}", lw=0.8, ms=4, label=lab)
    _thresholds(ax, None)
    fs.log_axes(ax)
    first = next(iter(results.values()))
    ax.set_xlabel("slab height h / d")
    ax.set_ylabel(f"L2 distance, {MEASURE_LABELS.get(measure, measure)} (relative)")
    ax.set_title(f"Micro vs continuum by anisotropy and floor ({first.params['kernel']} "
                 f"w = {first.params['width']:g} d, L/h = {first.params['aspect']:g})", fontsize=fs.TITLE_SIZE)
    ax.grid(True, which="both", alpha=0.3)
    fs.legend(ax, fontsize=7)
    return _save(fig, folder, stem)


#: Fewest sizes a power law is fitted through: two points fix the two parameters and
#: leave nothing to measure the fit's uncertainty by.
MIN_FIT_POINTS = 3


class FitRefused(ValueError):
    """Too few sizes with a finite, positive error to fit a power law through."""


def fit_power_law(h, err, thresholds=THRESHOLDS):
    """Least-squares ``err = A h**p`` in log-log over the finite, positive errors.

    Returns
    -------
    dict
        ``exponent`` ``p`` and ``exponent_stderr`` (its standard error from the residual
        scatter, ``n - 2`` degrees of freedom), ``prefactor`` ``A`` and
        ``log_prefactor_stderr`` (standard error of ``ln A``), ``n_points`` and
        ``h_range`` (smallest and largest fitted ``h``), ``h_at`` (threshold -> size
        from the fit, ``inf`` if the fitted error does not decrease), ``extrapolated``
        (threshold -> True when that size lies outside ``h_range``: not measured, only
        the fitted law's continuation) and ``measured_at`` (threshold -> the smallest
        measured ``h`` with error at or below it, or None).

    Raises
    ------
    FitRefused
        (a ``ValueError``) fewer than :data:`MIN_FIT_POINTS` sizes with a finite,
        positive error: the message says how many there are.
    """
    # NaN marks a size or an error that is not available: left out of the fit
    h = checks.finite_array("h", h, shape=(None,), allow_nan=True)
    err = checks.finite_array("err", err, shape=(h.size,), allow_nan=True)
    thresholds = checks.finite_array("thresholds", thresholds, shape=(None,))
    if np.any((thresholds <= 0) | (thresholds >= 1)):
        raise ValueError(f"thresholds must be relative errors in (0, 1), got {thresholds.tolist()}")
    thresholds = thresholds.tolist()
    ok = np.isfinite(err) & (err > 0) & np.isfinite(h) & (h > 0)
    n = int(ok.sum())
    if n < MIN_FIT_POINTS:
        raise FitRefused(f"a power-law fit needs at least {MIN_FIT_POINTS} sizes with a finite, positive error; "
                         f"got {n} of {h.size}")
    X, Y = np.log(h[ok]), np.log(err[ok])
    (p, logA), cov = np.polyfit(X, Y, 1, cov="unscaled")
    resid = Y - (p * X + logA)
    s2 = float(resid @ resid) / (n - 2)  # residual variance; the covariance is s2 (X^T X)^-1
    A = math.exp(logA)
    lo, hi = float(h[ok].min()), float(h[ok].max())
    h_at = {t: (float((t / A) ** (1.0 / p)) if p < 0 else math.inf) for t in thresholds}
    # a relative tolerance: a threshold met exactly at a measured end is not an extrapolation
    extrapolated = {t: not (lo * (1 - 1e-12) <= v <= hi * (1 + 1e-12)) for t, v in h_at.items()}
    measured = {}
    for t in thresholds:
        below = h[ok][err[ok] <= t]
        measured[t] = float(below.min()) if below.size else None
    return dict(exponent=float(p), exponent_stderr=math.sqrt(s2 * cov[0, 0]), prefactor=A,
                log_prefactor_stderr=math.sqrt(s2 * cov[1, 1]), h_at=h_at, extrapolated=extrapolated,
                measured_at=measured, n_points=n, h_range=(lo, hi))


def fit_or_reason(h, err, thresholds=THRESHOLDS):
    """:func:`fit_power_law`, or the reason it was refused (a string)."""
    try:
        return fit_power_law(h, err, thresholds)
    except FitRefused as exc:
        return str(exc)


def fit_text(name: str, f) -> str:
    """One line of a fit for summaries: the power law with the exponent's standard error,
    the fit range, and the threshold sizes, those outside the measured range marked as
    extrapolations (``f`` a :func:`fit_power_law` dict, or the reason there is none)."""
    if not isinstance(f, dict):
        return f"{name}: not fitted: {f}"
    lo, hi = f["h_range"]
    at = []
    for t in THRESHOLDS:
        v = f["h_at"][t]
        if not math.isfinite(v):
            at.append(f"{100 * t:g}%: never (the fitted error does not fall)")
        elif f["extrapolated"][t]:
            at.append(f"{100 * t:g}%: h/d={v:.3g} extrapolated")
        else:
            at.append(f"{100 * t:g}%: h/d={v:.3g}")
    return (f"{name}: err = {f['prefactor']:.3g} (h/d)^({f['exponent']:.3f} +- {f['exponent_stderr']:.3f}) "
            f"fitted over h/d = {lo:.3g} to {hi:.3g} ({f['n_points']} sizes);  below {', '.join(at)}"
            + ("  [extrapolated: outside the sizes measured, the fitted law's continuation only]"
               if any(f["extrapolated"][t] and math.isfinite(f["h_at"][t]) for t in THRESHOLDS) else ""))


# ---------------------------------------------------------------------------- plots
def _title(res):
    p = res.params
    return (f"{network_text(p, ', ')}, floor {p['floor_label']}, walls {p['walls']}, "
            f"angle {p['angle']:g}°, {p['kernel']} w={p['width']:g}d"
            + ((f", disorder {p['disorder']:g} " + (f"(mean of {p['n_seeds']} seeds)" if p.get("n_seeds", 1) > 1
                                                     else f"(seed {p['seed']})")) if "disorder" in p else "")
            + (f", moduli {p['moduli']}" if p.get("moduli", "lattice") != "lattice" else "")
            + load_text(p, ", "))


def _save(fig, folder, stem):
    return save_figure(fig, folder, stem)


#: Figure labels of the measures.
MEASURE_LABELS = {"err_floor": "err_floor: floor forces per unit length (no CG)",
                  "err_cg": "err_cg: CG floor stress", "err_bulk": "err_bulk: CG bulk stress"}
#: Colours of the measures: the floor forces as the micro points, the coarse-grained
#: measures as the coarse-grained curves.
MEASURE_COLOURS = {"err_floor": fs.MICRO, "err_cg": fs.COARSE_GRAINED[0], "err_bulk": fs.COARSE_GRAINED[1]}


def _thresholds(ax, h):
    for t in THRESHOLDS:
        ax.axhline(t, color="0.6", lw=0.8, ls=":")
        if h is not None:
            ax.text(h.min() * 0.82, t * 1.05, f"{100 * t:g}%", color="0.4", fontsize=8)


def plot_error(res: CrossoverResult, folder, stem="crossover") -> list:
    """Log-log error versus ``h/d`` with fitted power laws and the 10/5/1 % lines."""
    fig = fs.new_figure((7.0, 5.0))
    ax = fig.add_subplot()
    h = res.column("h")
    for m, mk in zip(MEASURES, fs.MEASURE_MARKERS):
        e = res.column(m)
        ok = np.isfinite(e)
        if not ok.any():
            continue
        f = res.fit.get(m)
        col = MEASURE_COLOURS[m]
        ax.loglog(h[ok], e[ok], mk, color=col, label=MEASURE_LABELS[m])
        if f:
            hh = np.geomspace(h.min() * 0.8, h.max() * 1.25, 50)
            ax.loglog(hh, f["prefactor"] * hh ** f["exponent"], "-", color=col, lw=1,
                      label=fs.power_law_label(f["prefactor"], f["exponent"]))
    _thresholds(ax, h)
    fs.log_axes(ax)
    ax.set_xlabel("slab height h / d")
    ax.set_ylabel("L2 distance micro - continuum (relative)")
    ax.set_title("Crossover to elasticity: " + _title(res), fontsize=fs.TITLE_SIZE)
    ax.grid(True, which="both", alpha=0.3)
    fs.legend(ax)
    return _save(fig, folder, stem)


def plot_profiles(res: CrossoverResult, folder, stem="crossover_profiles") -> list:
    """``-sigma_zz(x, 0)`` [F/h] versus ``x/h`` for every size: the micro floor forces
    per unit length as points (at most ~60 per size) and the continuum curve on a fine
    grid, showing the approach to the elastic profile."""
    fig = fs.new_figure((8.0, 5.2))
    ax = fig.add_subplot()
    colours = fs.size_colours(len(res.profiles))
    points, curves = [], []
    for col, pr in zip(colours, res.profiles):
        h = pr["h"]
        order = np.argsort(pr["x"])
        every = order[:: max(1, len(order) // 60)]  # at most ~60 points per size stay readable
        points += ax.plot(pr["x"][every] / h, -h * pr["micro"][every], **fs.style("micro", color=col),
                          label=f"micro, h/d = {h:.3g}")
        # results stored before the fine grid existed: the continuum at the contacts
        xc, sc = (pr["x_fine"], pr["continuum_fine"]) if "x_fine" in pr else (pr["x"][order], pr["continuum"][order])
        curves += ax.plot(np.asarray(xc) / h, -h * np.asarray(sc), **fs.style("continuum", color=col, lw=1.2),
                          label=f"continuum, h/d = {h:.3g}")
    ax.set_xlim(-1.0, 1.0)
    ax.set_xlabel(fs.axis_label("x", "h"))
    ax.set_ylabel(fs.stress_label(floor=True))
    ax.set_title("Floor profiles, micro (points) vs continuum (lines):\n" + _title(res), fontsize=fs.TITLE_SIZE)
    ax.grid(True, alpha=0.3)
    # one column of points, one of curves, a row per size
    fs.legend(ax, handles=points + curves, fontsize=7, ncol=2, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              borderaxespad=0.0)
    return _save(fig, folder, stem)
