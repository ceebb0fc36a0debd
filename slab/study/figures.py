"""The figures of a study: each scalar result against the first numeric swept parameter
(``study.png``/``.pdf``), and the averages of an ensemble's shared profiles."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.figures import save_figure


#: Results plotted first by :func:`plot_table` (the comparisons, then the profiles' peaks).
PLOT_FIRST = ("err_floor", "err_cg", "err_bulk",
              "floor_peak_micro", "floor_peak_continuum", "continuum_error_estimate", "force_mean")


def plot_table(df, out: Path, swept: list) -> list:
    """Each scalar result against the first numeric swept parameter (PNG and PDF)."""
    from matplotlib.figure import Figure

    from pandas.api.types import is_numeric_dtype

    numeric = [k for k in swept if k in df and is_numeric_dtype(df[k]) and k != "micro.seed"]
    if not numeric:
        return []
    x = numeric[0]
    others = [k for k in swept if k != x]
    cand = [c for c in df.columns if c not in swept and c not in ("point", "timing_wall_s", "mesh_size",
                                                                  "element_order", "solver")
            and is_numeric_dtype(df[c]) and df[c].nunique() > 1
            and not c.startswith(("time_", "t_")) and "residual" not in c and not c.startswith("floor_force")]
    first = [c for c in PLOT_FIRST if c in cand]
    metrics = (first + [c for c in cand if c not in first])[:6]
    if not metrics:
        return []
    fig = Figure(figsize=(4.0 * min(3, len(metrics)), 3.2 * ((len(metrics) + 2) // 3)))
    ncol = min(3, len(metrics))
    nrow = (len(metrics) + ncol - 1) // ncol
    for i, m in enumerate(metrics):
        ax = fig.add_subplot(nrow, ncol, i + 1)
        groups = df.groupby(others) if others else [((), df)]
        for key, g in groups:
            g = g.sort_values(x)
            key = key if isinstance(key, tuple) else (key,)
            label = ", ".join(f"{k}={v}" for k, v in zip(others, key)) if others else None
            ax.plot(g[x], g[m], "o-", ms=3, label=label)
        if others and i == 0:
            ax.legend(fontsize=6)
        ax.set_xlabel(x)
        ax.set_ylabel(m)
    fig.tight_layout()
    return [Path(p) for p in save_figure(fig, out, "study", dpi=120)]


def plot_ensemble(datasets: list, out: Path) -> list:
    """Averages over all points of the profiles they share (PNG and PDF): the force
    distribution (mean of the per-point histograms) and the floor profile (mean and
    spread), when every point has them on the same grid."""
    from matplotlib.figure import Figure

    paths = []
    if len(datasets) < 2:
        return paths
    for var, coord, stem, xlabel, ylabel, log in (
            ("force_hist", "force_bin", "ensemble_force_distribution", "|f| / <|f|>", "P", True),
            ("micro_floor_szz", "x_floor", "ensemble_floor_profile", "x", r"$\sigma_{zz}(x, 0)$", False)):
        if not all(var in ds and coord in ds.coords for ds in datasets):
            continue
        xs = [ds[coord].values for ds in datasets]
        if any(x.shape != xs[0].shape or not np.allclose(x, xs[0]) for x in xs):
            continue
        ys = np.array([ds[var].values for ds in datasets])
        mean, std = ys.mean(axis=0), ys.std(axis=0)
        fig = Figure(figsize=(5.6, 4.0))
        ax = fig.add_subplot(111)
        if log:
            ax.semilogy(xs[0], np.where(mean > 0, mean, np.nan), "o-", ms=3)
        else:
            ax.plot(xs[0], mean, "-")
            ax.fill_between(xs[0], mean - std, mean + std, alpha=0.3)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"ensemble of {len(datasets)} points")
        fig.tight_layout()
        paths += [Path(p) for p in save_figure(fig, out, stem, dpi=120)]
    return paths
