"""Distribution of force magnitudes ``P(f/<f>)`` and its exponential tail."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core import checks


@dataclass(frozen=True)
class ForceDistribution:
    """Histogram density of ``f/<f>`` and the fit ``log P = intercept + slope * f/<f>``
    over the tail ``f/<f> >= tail_from`` (bins with at least ``min_count`` entries).

    ``tail_range`` is the span of bin centres used; ``slope_error`` its standard error
    (Poisson weights); ``tail_bins`` the number of bins fitted.  ``tensile_fraction`` is
    the fraction of nonzero forces that are tensile.

    Not available: with fewer than 3 tail bins of ``min_count`` forces (a small system:
    ``force_distribution([1, 2, 3])``) there is no fit; then ``tail_bins`` is 0 and
    ``slope``, ``intercept``, ``slope_error`` and ``tail_range`` are NaN (the histogram is
    still there)."""

    centres: np.ndarray
    density: np.ndarray
    counts: np.ndarray
    mean: float
    slope: float
    intercept: float
    slope_error: float
    tail_range: tuple
    tensile_fraction: float
    n_forces: int
    tail_bins: int = 0


#: Most histogram bins (``max f/<f> / bin_width``).
MAX_BINS = 10**7


def _systems(forces):
    """The per-system force arrays of ``forces`` (see :func:`force_distribution`)."""
    if hasattr(forces, "bond_forces"):
        return [forces.bond_forces]
    try:
        scalar = isinstance(forces, (str, bytes)) or np.ndim(forces) == 0 or len(forces) == 0
    except ValueError:  # ragged nesting: an ensemble of systems of different sizes
        scalar = False
    if scalar:
        raise ValueError("forces must be an array of bond forces, a micro solution, or a non-empty "
                         f"sequence of either; got {forces!r}")
    if isinstance(forces, np.ndarray) and forces.ndim == 1:
        return [forces]
    first = forces[0]
    if hasattr(first, "bond_forces") or np.ndim(first) > 0:
        return [f.bond_forces if hasattr(f, "bond_forces") else f for f in forces]
    return [forces]


def force_distribution(forces, *, bin_width=0.1, tail_from=2.0, min_count=10, normalise="ensemble"):
    """Distribution of force magnitudes with its exponential tail.

    Parameters
    ----------
    forces : array, MicroSolution, or sequence of either
        Bond forces (tension positive) of one system or of an ensemble (a list of
        arrays, one per system); a solution stands for its ``bond_forces``.  Zero forces
        (open bonds, rattlers) are left out.
    bin_width : float
        Histogram bin width in units of the mean force.
    tail_from : float
        Start of the fitted tail, in units of the mean force.
    min_count : int
        Bins with fewer entries are left out of the fit (Poisson noise).
    normalise : {"ensemble", "system"}
        Divide by the ensemble mean force or by each system's own mean.
    """
    bin_width = checks.positive("bin_width", bin_width)
    tail_from = checks.nonnegative("tail_from", tail_from)
    min_count = checks.integer("min_count", min_count, low=1)
    checks.choice("normalise", normalise, ("ensemble", "system"))
    systems = [checks.finite_array("forces", f, shape=(None,)) for f in _systems(forces)]
    systems = [f[f != 0] for f in systems]
    allf = np.concatenate(systems)
    if allf.size == 0:
        raise ValueError("forces: no nonzero force to build a distribution from")
    mags = [np.abs(f) for f in systems]
    mean = float(np.concatenate(mags).mean())
    if normalise == "ensemble":
        scaled = np.concatenate(mags) / mean
    else:
        scaled = np.concatenate([m / m.mean() for m in mags if m.size])
    if scaled.max() / bin_width > MAX_BINS:
        raise ValueError(f"bin_width must be >= {scaled.max() / MAX_BINS:.3g} (at most {MAX_BINS:.0e} bins up to "
                         f"the largest f/<f> = {scaled.max():.3g}), got {bin_width:g}")
    edges = np.arange(0.0, scaled.max() + bin_width, bin_width)
    counts, edges = np.histogram(scaled, bins=edges)
    centres = 0.5 * (edges[1:] + edges[:-1])
    density = counts / (counts.sum() * bin_width)
    use = (centres >= tail_from) & (counts >= min_count)
    n_tail = int(use.sum())
    if n_tail >= 3:
        # weighted least squares on log P, weights = counts (var of log count ~ 1/count)
        w = counts[use].astype(float)
        A = np.column_stack([np.ones(use.sum()), centres[use]])
        y = np.log(density[use])
        W = np.sqrt(w)
        coef, *_ = np.linalg.lstsq(A * W[:, None], y * W, rcond=None)
        cov = np.linalg.inv((A * w[:, None]).T @ A)
        slope, intercept, err = float(coef[1]), float(coef[0]), float(np.sqrt(cov[1, 1]))
        rng = (float(centres[use].min()), float(centres[use].max()))
    else:
        # not available (class docstring): too few tail bins for a fit
        n_tail = 0
        slope = intercept = err = float("nan")
        rng = (float("nan"), float("nan"))
    return ForceDistribution(centres, density, counts, mean, slope, intercept, err, rng,
                             float(np.mean(allf > 0)), int(allf.size), n_tail)
