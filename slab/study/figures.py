"""The figures of a study: each scalar result against the first numeric swept parameter
(``study.png``/``.pdf``), and the averages of an ensemble's shared profiles, in the
toolkit's style (:mod:`core.figures`).

Axes are labelled with short readable names (:data:`NAMES`) and the units of
:mod:`slab.study.variables` (not the raw keys of the result table); distances between
micro and continuum and error estimates are drawn on a logarithmic axis
(:func:`is_error`), and so is a swept size that spans a decade or more.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.force_chains import plot_fraction_ensemble
from core import figures as fs

from .tables import ensemble
from .variables import describe

#: Results plotted first by :func:`plot_table` (the comparisons, then the profiles' peaks).
PLOT_FIRST = ("err_floor", "err_cg", "err_bulk",
              "floor_peak_micro", "floor_peak_continuum", "continuum_error_estimate", "force_mean")

#: Short names of scene keys and result columns for axis labels (units are added from
#: :mod:`slab.study.variables`).
NAMES = {
    "micro.rows": "network rows",
    "micro.columns": "network columns",
    "micro.aspect": "aspect ratio L/h",
    "micro.disorder": "disorder a",
    "micro.cutoff": "bond cutoff",
    "micro.seed": "seed",
    "material.K1": "K1, horizontal springs",
    "material.K2": "K2, oblique springs",
    "material.E": "Young's modulus E",
    "material.nu": r"Poisson's ratio $\nu$",
    "floor.kn": r"floor stiffness $k_n$",
    "floor.kt": r"floor stiffness $k_t$",
    "floor.depth": "substrate depth",
    "slab.width": "slab width L",
    "slab.height": "slab height h",
    "load.angle": "force angle",
    "load.magnitude": "force F",
    "load.gravity": "gravity g",
    "load.strain": "compressive strain",
    "compare.width": "coarse-graining width w",
    "continuum.order": "element order",
    "continuum.resolution": "mesh resolution",
    "continuum.rtol": "requested tolerance rtol",
    "err_floor": "err_floor, floor distance",
    "err_cg": "err_cg, CG floor distance",
    "err_bulk": "err_bulk, bulk distance",
    "floor_peak_micro": r"micro floor peak $-\sigma_{zz}$",
    "floor_peak_continuum": r"continuum floor peak $-\sigma_{zz}$",
    "continuum_error_estimate": "FE error estimate",
    "force_mean": r"mean bond force $\langle |f| \rangle$",
    "n_open_bonds": "open bonds",
    "load.width": "load width",
    "load.fraction": "load width / h",
    "load_width_micro": "network's load width",
    "load_width_continuum": "continuum's load width",
    "n_particles": "particles",
    "n_bonds": "bonds",
    "micro_load_dropped": "load dropped",
}
#: The report of a load handed to the engine (``micro.on_instability = "engine"``): it marks
#: the points it is in, and is not plotted as a result itself.
REARRANGED = ("rearranged_from", "rearranged_load_factor", "engine_at_rest", "n_moved", "max_moved",
              "contacts_kept", "contacts_lost", "contacts_gained", "handover_force_change")
_COUNTS = ("micro.rows", "micro.columns", "micro.seed", "n_open_bonds", "n_particles", "n_bonds",
           "continuum.order", "micro_load_dropped")


def is_error(key: str) -> bool:
    """A relative distance or error (drawn on a log axis)."""
    return "difference" in key or key.startswith("err") or "error" in key or key == "continuum.rtol"


def label(key: str, swept: bool = False) -> str:
    """Axis label of a result column (or, ``swept``, a scene key path): its short name and
    its unit (``[F/d]``, ``[deg]``, ``(relative)``, ``(count)``, ``(dimensionless)``)."""
    name = NAMES.get(key, key.replace("_", " "))
    units = describe(key, key=key if swept else None).get("units")
    if units is None:
        return name
    if units == "1":
        kind = "relative" if is_error(key) else "count" if key in _COUNTS else "dimensionless"
        return f"{name} ({kind})"
    pretty = {"F d-1": "F/d", "F d-2": "F/d²", "degree": "deg"}.get(units, units)
    return f"{name}  [{pretty}]"


def plot_table(df, out: Path, swept: list, first=PLOT_FIRST) -> list:
    """Each scalar result against the first numeric swept parameter (PNG and PDF), with
    readable labels and units, log axes for the distances; points rearranged in the engine
    (a ``rearranged_from`` value) ringed, in the legend.

    ``first``: result columns to draw first (the others follow, six panels at most)."""
    from pandas.api.types import is_numeric_dtype

    numeric = [k for k in swept if k in df and is_numeric_dtype(df[k]) and k != "micro.seed"]
    if not numeric:
        return []
    x = numeric[0]
    others = [k for k in swept if k != x]
    # the warning counts are printed and tabled, not plotted as results
    cand = [c for c in df.columns if c not in swept and c not in ("point", "timing_wall_s", "timing_cpu_s", "mesh_size",
                                                                  "element_order", "solver", "n_warnings",
                                                                  "accuracy_not_met")
            and is_numeric_dtype(df[c]) and df[c].nunique() > 1
            and not c.startswith(("time_", "t_")) and "residual" not in c and not c.startswith("floor_force")
            and c not in REARRANGED
            # the widths a swept load.width was spread over echo the swept axis
            and not (c.startswith("load_width_") and "load.width" in swept)]
    top = [c for c in first if c in cand]
    metrics = (top + [c for c in cand if c not in top])[:6]
    if not metrics:
        return []
    ncol = min(3, len(metrics))
    nrow = (len(metrics) + ncol - 1) // ncol
    fig = fs.new_figure((4.3 * ncol, 3.4 * nrow), layout="constrained")
    xs = np.asarray(df[x], dtype=float)
    log_x = bool(np.all(xs > 0) and xs.max() >= 8 * xs.min())
    groups = list(df.groupby(others)) if others else [((), df)]
    # points whose refused load the engine rearranged: compared like the others, ringed
    moved = (np.isfinite(np.asarray(df["rearranged_from"], dtype=float)) if "rearranged_from" in df
             else np.zeros(len(df), dtype=bool))
    for i, m in enumerate(metrics):
        ax = fig.add_subplot(nrow, ncol, i + 1)
        for j, (key, g) in enumerate(groups):
            g = g.sort_values(x)
            key = key if isinstance(key, tuple) else (key,)
            lab = ", ".join(f"{NAMES.get(k, k)} = {v:g}" if isinstance(v, (int, float)) else f"{NAMES.get(k, k)} = {v}"
                            for k, v in zip(others, key)) if others else None
            ax.plot(g[x], g[m], "o-", ms=3.5, lw=1.0, color=f"C{j % 10}", label=lab)
        ys = np.asarray(df[m], dtype=float)
        if moved.any():
            ax.plot(xs[moved], ys[moved], "o", ms=10, mfc="none", mec="tab:orange", mew=1.3, ls="none", zorder=5,
                    label="rearranged in LAMMPS (micro.on_instability = engine)")
        log_y = is_error(m) and bool(np.all(ys[np.isfinite(ys)] > 0))
        fs.log_axes(ax, x=log_x, y=log_y)
        if (others or moved.any()) and i == 0:
            fs.legend(ax, fontsize=6)
        ax.set_xlabel(label(x, swept=True))
        ax.set_ylabel(label(m))
        ax.grid(True, which="major", alpha=0.3)
    return [Path(p) for p in fs.save_figure(fig, out, "study", dpi=120)]


def plot_ensemble(datasets: list, out: Path, ens=None) -> list:
    """Averages over all points of the profiles they share (PNG and PDF): the force
    distribution (mean of the per-point histograms, when every point has it on the same
    grid), the floor profile and the strong-force load fraction through the depth (the
    ensemble mean, its standard error and the spread, :func:`slab.study.tables.ensemble`
    ``ens``, from the points when not given)."""
    paths = []
    if len(datasets) < 2:
        return paths
    if ens is None:
        ens = ensemble(datasets)
    if all("force_hist" in ds and "force_bin" in ds.coords for ds in datasets):
        xs = [ds["force_bin"].values for ds in datasets]
        if all(x.shape == xs[0].shape and np.allclose(x, xs[0]) for x in xs):
            mean = np.array([ds["force_hist"].values for ds in datasets]).mean(axis=0)
            fig = fs.new_figure((5.8, 4.0), layout="constrained")
            ax = fig.add_subplot(111)
            ax.semilogy(xs[0], np.where(mean > 0, mean, np.nan), "o-", ms=3, lw=0.8, color="0.3",
                        label=f"mean of {len(datasets)} points")
            ax.set_xlabel(r"$|f|\,/\,\langle |f| \rangle$  (dimensionless)")
            ax.set_ylabel(r"probability density $P(|f| / \langle |f| \rangle)$")
            ax.set_title(f"ensemble of {len(datasets)} points", fontsize=fs.TITLE_SIZE)
            fs.legend(ax)
            paths += [Path(p) for p in fs.save_figure(fig, out, "ensemble_force_distribution", dpi=120)]
    if "micro_floor_szz_mean" in ens:
        x = ens["x_floor"].values
        mean, se, std = (ens[f"micro_floor_szz_{k}"].values for k in ("mean", "stderr", "std"))
        fig = fs.new_figure((5.8, 4.0), layout="constrained")
        ax = fig.add_subplot(111)
        st = fs.style("coarse_grained", 0)
        ax.fill_between(x, -mean - std, -mean + std, color=st["color"], alpha=0.15,
                        label="± one standard deviation (spread)")
        ax.fill_between(x, -mean - se, -mean + se, color=st["color"], alpha=0.4,
                        label="± one standard error of the mean")
        ax.plot(x, -mean, **st, label=f"mean of {ens.sizes['micro_seed']} seeds (coarse-grained)")
        ax.set_xlabel(fs.axis_label("x", "d") + " (from the loaded particle)")
        ax.set_ylabel(fs.stress_label(floor=True, unit="F/d"))
        ax.set_title(f"ensemble of {ens.sizes['micro_seed']} seeds: floor profile", fontsize=fs.TITLE_SIZE)
        fs.legend(ax)
        paths += [Path(p) for p in fs.save_figure(fig, out, "ensemble_floor_profile", dpi=120)]
    if "strong_fraction_mean" in ens and "cut_depth" in ens.dims:
        paths += [Path(p) for p in plot_fraction_ensemble(
            ens["cut_depth"].values, ens["strong_fraction_mean"].values, ens["strong_fraction_stderr"].values,
            ens["strong_fraction_std"].values, out, "ensemble_strong_fraction", n=ens.sizes["micro_seed"],
            title=f"ensemble of {ens.sizes['micro_seed']} seeds: load carried by forces above the mean")]
    return paths
