"""Disorder averaging: ensemble-mean floor profiles and coarse-grained fields over seeds,
and the crossover of a disordered network decomposed.

A disordered network (:func:`micro.triangular_lattice` with ``disorder``, ``cutoff``)
differs from the continuum in ways that one crossover curve mixes: its moduli are not
the perfect lattice's (dilution and non-affine relaxation soften it), one realisation
carries noise of its own, and the ensemble mean may keep a systematic difference.
:func:`disorder_crossover` separates them by measuring, at every size,

``single_lattice``
    one realisation against the continuum of the perfect lattice's ``Material.lattice(K1,
    K2)`` (what :func:`compare.crossover.run` measures for a disordered network);
``single_effective``
    one realisation against the continuum of its own effective moduli
    (:func:`micro.effective_moduli`, orthotropic part: the Fourier series needs
    ``C16 = C26 = 0``; a realisation's couplings are fluctuations of a statistically
    mirror-symmetric ensemble);
``mean_effective``, ``mean_lattice``
    the ensemble-mean floor profile against the continuum of the ensemble-mean effective
    moduli, and of the perfect lattice's;
``fluctuation``
    one realisation minus the ensemble mean, relative to the continuum: the noise of a
    single realisation;
``systematic_effective``
    the ensemble mean minus its effective continuum with the sampling noise taken out,
    ``sqrt(mean_effective^2 - noise^2)`` (``E |mean - c|^2 = |bias|^2 + |stderr|^2``;
    0 when the mean is within its noise; a bootstrap standard error), ``noise`` being the
    relative L2 norm of the ensemble mean's standard error;
``moduli``
    the continuum of the lattice's moduli minus that of the effective moduli: the error
    of taking the wrong moduli;

each at two scales: the contacts themselves (``err_floor`` of :mod:`compare.measures`:
micro floor forces per unit length against ``sigma_zz`` at the contacts, weighted by the
floor length each contact stands for, over the contacts ``5d/4`` or more from the walls)
and coarse-grained over a probe that grows with the slab (``err_cg`` at Gaussian width
``w = h/8``, prefix ``cg_``), with the contacts at their lattice positions (so that all
realisations share them).  Realisations with a near-mechanism at the load (a bond force
above ``max_force`` times the load: ``micro.solve`` refuses them, :class:`micro.MechanismError`)
are left out of the means and counted; the medians keep their refused linear states.

What the disordered crossover is
--------------------------------
Measured for the seed's network (``disorder=0.02, cutoff=1.02``: 12 % of the bonds
missing), rigid floor, roller walls, ``L/h = 2``, h = 6 to 110 d, 1024 to 32 seeds per
size (``python benchmarks/disorder_crossover.py``; the numbers in
``benchmarks/results/disorder_crossover.txt``, the figure beside it):

- The moduli are not the cause.  The effective moduli are 0.58 of the lattice's
  (``C22/C11 = 1.04``, ``C12/C11 = 0.29``, ``C66/C11 = 0.37`` against 1, 1/3, 1/3), but a
  rigid floor's profile depends on their ratios only, and the lattice-moduli continuum is
  within 0.3 % of the effective one at every size (``moduli`` 0.0006-0.0027); single
  distances with either moduli agree to 1e-3.
- At the contacts a single realisation never reaches the continuum: its floor forces
  fluctuate by 48 % of the local stress (relative L2) about the ensemble mean at every
  size, exponent -0.007 +- 0.011.  No size makes one realisation's contact forces
  continuum-like; only averaging does.
- Averaged in space over a probe of a fixed fraction of the slab (``w = h/8``) a single
  realisation converges as ``1.7 (h/d)^-0.85+-0.02`` (the local slope steepening from
  -0.8 to -0.93 over the sizes): below 10 % from ``h ~ 28 d``, 5 % from ``h ~ 64 d``
  (measured), 1 % at ``h ~ 430 d`` (extrapolated).  This is not white, self-averaging
  contact noise, which would fall as ``h^-1/2`` with amplitude 0.48 (sqrt(2 pi) w)^-1/2
  (0.08 at 128 rows, against 0.030 measured): neighbouring contacts share the load
  (their fluctuations are anticorrelated), so a probe averages them out faster.
- The ensemble mean has no systematic difference from its effective continuum beyond
  its noise: at ``w = h/8`` 0.0025-0.0065 (+- 0.003-0.004) from h = 13 d on, below the
  perfect lattice's own discreteness distance (0.022 to 0.0024); disorder averaging
  smooths the lattice's discreteness (at 8 rows 0.021 +- 0.005 against 0.055).  At the
  contacts it is 0.007-0.031 (+- 0.006-0.016), the order of the perfect lattice's
  distance there (0.040 to 0.003), too noisy for a power law.
- 1-3 % of the realisations (17 of 1013 at 8 rows, 7 of 252 at 32; none of the 124 and
  29 at 64 and 128 rows) have a near-mechanism at the load, their loaded particle on two
  nearly collinear bonds: bond forces up to 510 F, a tail ``P(err > t) ~ 1/t`` of the
  distance that makes the plain mean over realisations diverge (with them, 1.03 +- 0.19
  at 8 rows and 1.16 +- 0.61 at 16; without, 0.50 and 0.48).

So a "crossover exponent" of a disordered network is a property of the measure, not of
the network: none at the contacts, about -0.85 (tending to -1) for a probe ``~ h``, and
the ensemble mean sits on the continuum within noise.

Profiles are averaged by contact: with ``disorder < 1/2`` the floor contacts keep their
lattice order, and each is placed at its lattice position.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

import micro
from continuum import Material, PointForce, series
from continuum.material import NearSingularMaterialWarning
from core import checks
from core import figures as fs

from . import measures
from .contact_stress import MAX_COORDINATE, coarse_grain, traction
from .crossover import fit_or_reason, lattice_size
from .kernels import kernel as make_kernel

MEASURES = ("single_lattice", "single_effective", "mean_effective", "mean_lattice")


@dataclass(frozen=True)
class EnsembleProfile:
    """Floor profiles (and optionally coarse-grained stresses) of an ensemble of networks.

    Attributes
    ----------
    x : (F,)
        Lattice position of every floor contact, measured from the loaded particle (d).
    share : (F,)
        Floor length each contact stands for (:func:`micro.equivalent.floor_share`).
    samples : (n, F)
        Floor stress per unit length ``fz / share`` of every realisation (F d^-1,
        negative = pressing on the floor).
    mean, stderr : (F,)
        Ensemble mean and its standard error ``std / sqrt(n)`` (``ddof = 1``).
    cg_mean, cg_stderr : (P, 3) or None
        The same for the coarse-grained stress ``sxx, szz, sxz`` at ``cg_points``.
    materials : tuple of continuum.Material
        Every realisation's effective moduli (:func:`micro.effective_moduli`).
    seeds : tuple
        The seeds averaged over: those whose network carries the load.  A realisation is
        skipped (and listed in ``info["skipped"]``) when its loaded particle is a rattler
        (the force is dropped; the floor would carry nothing) or when it holds a mechanism
        that the rattler checks of :func:`micro.solve` do not remove.
    info : dict
        Parameters, the ensemble-mean effective stiffness (``moduli_mean``, 3x3) and its
        standard error (``moduli_stderr``), ``max_bond_force`` (n,): every realisation's
        largest bond force magnitude per unit load, seconds.
    """

    x: np.ndarray
    share: np.ndarray
    samples: np.ndarray
    mean: np.ndarray
    stderr: np.ndarray
    cg_mean: np.ndarray | None
    cg_stderr: np.ndarray | None
    materials: tuple
    seeds: tuple
    info: dict = field(default_factory=dict)

    @property
    def mean_material(self) -> Material:
        """The material of the ensemble-mean effective stiffness."""
        return Material.from_matrix(self.info["moduli_mean"], label=f"ensemble mean of {len(self.seeds)} networks")


@dataclass(frozen=True)
class ProfileMean:
    """The ensemble mean of profiles sampled on different grids (one per realisation).

    Attributes
    ----------
    x : (K,)
        The common grid (inside every realisation's range).
    samples : (n, K)
        Every realisation interpolated linearly onto ``x`` (NaN where it has no value).
    mean, std, stderr : (K,)
        Mean, standard deviation (``ddof = 1``) and standard error ``std / sqrt(count)``
        over the realisations that have a value at each point.
    count : (K,) int
        Realisations with a value at each point.
    """

    x: np.ndarray
    samples: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    stderr: np.ndarray
    count: np.ndarray

    @property
    def n(self) -> int:
        return int(self.samples.shape[0])


def mean_and_stderr(samples):
    """Mean, standard deviation (``ddof = 1``), standard error and count over axis 0 of
    ``samples`` (NaN entries left out); the one estimate of every ensemble here."""
    A = np.asarray(samples, dtype=np.float64)
    count = np.sum(np.isfinite(A), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns stay NaN
        mean = np.nanmean(A, axis=0)
        std = np.nanstd(A, axis=0, ddof=1)
    std = np.where(count >= 2, std, np.nan)
    return mean, std, std / np.sqrt(np.maximum(count, 1)), count


def mean_profiles(xs, ys, x=None) -> ProfileMean:
    """Ensemble mean of profiles ``ys[k]`` sampled at ``xs[k]`` (each increasing or
    decreasing; NaN values allowed), interpolated onto a common grid.

    Parameters
    ----------
    xs, ys : sequences of (K_k,) arrays
        At least 2 realisations.
    x : (K,) array, optional
        The common grid; default the first realisation's points inside the range that
        every realisation covers.

    Returns
    -------
    ProfileMean
    """
    if len(xs) != len(ys) or len(xs) < 2:
        raise ValueError(f"xs, ys: at least 2 profiles of equal count are needed, got {len(xs)} and {len(ys)}")
    pairs = []
    for k, (a, b) in enumerate(zip(xs, ys)):
        a = np.asarray(a, dtype=np.float64).ravel()
        b = np.asarray(b, dtype=np.float64).ravel()
        if a.shape != b.shape or a.size < 2 or not np.all(np.isfinite(a)):
            raise ValueError(f"xs[{k}], ys[{k}]: a profile needs >= 2 finite positions, one value each")
        order = np.argsort(a, kind="stable")
        pairs.append((a[order], b[order]))
    lo = max(a[0] for a, _ in pairs)
    hi = min(a[-1] for a, _ in pairs)
    if x is None:
        a0 = pairs[0][0]
        x = a0[(a0 >= lo - 1e-12) & (a0 <= hi + 1e-12)]
    x = checks.finite_array("x", x, shape=(None,))
    if x.size == 0 or lo > hi:
        raise ValueError("xs: the profiles have no range in common")
    samples = np.array([np.interp(x, a, b, left=np.nan, right=np.nan) for a, b in pairs])
    mean, std, se, count = mean_and_stderr(samples)
    return ProfileMean(x=x, samples=samples, mean=mean, std=std, stderr=se, count=count)


def _seeds(seeds):
    try:
        seeds = tuple(int(s) for s in seeds)
    except (TypeError, ValueError):
        raise ValueError(f"seeds must be a sequence of at least 2 integers, got {seeds!r}") from None
    if len(seeds) < 2 or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must hold at least 2 distinct integers, got {seeds!r}")
    return seeds


def floor_profiles(columns, rows, seeds, K1=1.0, K2=1.0, disorder=0.02, cutoff=1.02, *, floor="rigid",
                   walls="roller", angle=90.0, disorder_kind="uniform", layout="symmetric", cg_points=None,
                   width=1.0, kernel="gaussian", max_force=micro.MAX_FORCE) -> EnsembleProfile:
    """Ensemble-averaged floor profile of ``micro.triangular_lattice(columns, rows, K1, K2,
    disorder, cutoff, seed)`` over ``seeds`` under a unit point force.

    Parameters
    ----------
    columns, rows, K1, K2, disorder, cutoff, disorder_kind, layout
        As :func:`micro.triangular_lattice`.
    seeds : sequence of int
        At least 2 distinct seeds.
    floor, walls, angle
        As :func:`micro.solve` (unit force magnitude).
    cg_points : (P, 2) array, optional
        Points (network frame) where the coarse-grained stress is averaged too.
    width, kernel
        Coarse-graining (:func:`compare.coarse_grain`).
    max_force : float or None
        As :func:`micro.solve`: a realisation whose solve is refused as near a mechanism
        (a bond force beyond ``max_force`` times the load, :class:`micro.MechanismError`)
        keeps its refused linear state in ``samples`` (for medians), is flagged in
        ``info["outliers"]`` and left out of ``mean``, ``stderr`` and the coarse-grained
        means; None: every realisation counts.

    Returns
    -------
    EnsembleProfile
    """
    seeds = _seeds(seeds)
    make_kernel(kernel, width)  # before the ensemble is solved
    if cg_points is not None:
        cg_points = checks.finite_array("cg_points", cg_points, shape=(None, 2), limit=MAX_COORDINATE)
    t0 = time.perf_counter()
    prof, cgs, mats, mods, used, skipped, peak, outliers = [], [], [], [], [], [], [], []
    x0 = share0 = None
    for s in seeds:  # one realisation per seed; each solve is a vectorised sparse solve
        net = micro.triangular_lattice(columns, rows, K1, K2, disorder, cutoff, s, disorder_kind=disorder_kind,
                                       layout=layout)
        outlier = False
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", micro.DroppedLoadWarning)
                sol = micro.solve(net, force=1.0, angle=angle, floor=floor, walls=walls, max_force=max_force)
        except micro.MechanismError as exc:
            # near a mechanism at the load: its (balanced, exact) linear state is kept for the
            # medians and left out of the means
            sol, outlier = exc.solution, True
        except micro.SingularStiffnessError:
            # a mechanism the graph checks of micro.solve do not find: this realisation has no
            # static response to average (counted in info["skipped"])
            skipped.append(s)
            continue
        if sol.info["dropped_load"] > 0:
            # the loaded particle is a rattler: the force never enters the network
            skipped.append(s)
            continue
        _, fz = sol.floor_forces()
        lat = net.meta["lattice_positions"]
        fp = np.flatnonzero((sol.owner == micro.boundary.FLOOR).any(axis=1))
        fp = fp[np.argsort(net.positions[fp, 0], kind="stable")]
        x = lat[fp, 0] - lat[net.load_particle, 0]
        share = micro.equivalent.floor_share(net, x)
        if x0 is None:
            x0, share0 = x, share
        elif len(x) != len(x0) or np.abs(x - x0).max() > 1e-9:
            raise ValueError("disorder: the floor contacts differ between realisations; averaging by contact "
                             "needs the same floor row in every network")
        prof.append(np.where(share > 0, fz / np.where(share > 0, share, 1.0), 0.0))
        if cg_points is not None:
            cgs.append(coarse_grain(sol, cg_points, width=width, kernel=kernel))
        m, info = micro.effective_moduli(net, full_output=True)
        mats.append(m)
        mods.append(info["matrix"])
        used.append(s)
        peak.append(float(np.abs(sol.bond_forces).max()))
        outliers.append(outlier)
    keep = ~np.array(outliers, dtype=bool)
    if keep.sum() < 2:
        raise ValueError(f"seeds: fewer than 2 of the {len(seeds)} realisations could be solved and are not near a "
                         f"mechanism (skipped: {skipped}; near a mechanism, max_force={max_force}: "
                         f"{[s for s, o in zip(used, outliers) if o]})")
    P = np.array(prof)
    n = int(keep.sum())
    M = np.array(mods)[keep]
    cg_mean = cg_se = None
    if cgs:
        cg_mean, _, cg_se, _ = mean_and_stderr(np.array(cgs)[keep])
    info = dict(columns=columns, rows=rows, K1=K1, K2=K2, disorder=disorder, cutoff=cutoff, floor=floor,
                width=micro.equivalent.equivalent_width(net),
                walls=walls, angle=angle, layout=layout, skipped=tuple(skipped), max_bond_force=np.array(peak),
                outliers=~keep, max_force=max_force,
                moduli_mean=M.mean(axis=0),
                moduli_stderr=M.std(axis=0, ddof=1) / math.sqrt(n), seconds=time.perf_counter() - t0)
    p_mean, _, p_se, _ = mean_and_stderr(P[keep])
    return EnsembleProfile(x=x0, share=share0, samples=P, mean=p_mean, stderr=p_se, cg_mean=cg_mean, cg_stderr=cg_se,
                           materials=tuple(mats), seeds=tuple(used), info=info)


def _continuum(net, floor, material, angle):
    """The series solution of the equivalent slab of ``net`` with ``material`` (roller walls)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NearSingularMaterialWarning)
        slab = micro.equivalent_slab(net, floor=floor, walls="roller", moduli=material)
        return slab, series.solve(slab, PointForce(1.0, angle))


#: The two scales of :func:`disorder_crossover`: the contacts themselves and a Gaussian
#: smearing whose width grows with the slab.
SCALES = ("contact", "cg")
#: Bootstrap resamples of the systematic part's standard error (seeded: reproducible).
BOOTSTRAP = 400


def _views(scale, ens, inside, L, width):
    """How ``scale`` sees a floor: ``micro(P)`` maps profiles per unit length ``P``
    ``(n, F)`` to the compared values ``(n, K)``, ``continuum(slab, sol)`` a continuum
    solution to ``(K,)``, ``weights`` ``(K,)`` the L2 weights."""
    if scale == "contact":
        x = ens.x[inside]
        return (lambda P: P[:, inside], lambda slab, sol: np.asarray(sol.floor_stress(x), dtype=np.float64),
                ens.share[inside])
    # err_cg of compare.measures at width w: the contact forces smeared with the kernel's
    # marginal against the equally smeared continuum floor stress, on a grid of w/4
    on = ens.share > 0
    xg = np.linspace(-L / 2, L / 2, math.ceil(4 * L / width) + 1)

    def micro_view(P):
        return traction(xg, ens.x[on], (P[:, on] * ens.share[on]).T, width=width).T

    def cont_view(slab, sol):
        return measures.smeared_floor_stress(sol, slab, xg, width=width)

    return micro_view, cont_view, np.ones_like(xg)


def _decompose(S, W, C_single, C_lat, C_mean, keep, rng):
    """The measures of one size at one scale (:func:`disorder_crossover`).

    ``S`` (n, K) micro values, ``W`` (K,) weights, ``C_single`` (n, K) every realisation's
    own effective continuum, ``C_lat``, ``C_mean`` (K,) the lattice's and the ensemble-mean
    moduli's continuum, ``keep`` (n,) the realisations averaged (the medians take all)."""
    rel = measures.relative_l2

    def norm2(a):
        return float(np.sum(W * a**2))

    all_lat = np.array([rel(s, C_lat, W) for s in S])
    all_eff = np.array([rel(s, c, W) for s, c in zip(S, C_single)])
    # medians over every realisation: robust to the heavy tail of near-mechanisms at the load
    med = {}
    for name, v in (("single_lattice", all_lat), ("single_effective", all_eff)):
        boot = np.median(v[rng.integers(0, v.size, size=(BOOTSTRAP, v.size))], axis=1)
        med[name + "_median"], med[name + "_median_stderr"] = float(np.median(v)), float(boot.std(ddof=1))
    S, C_single, single_lat, single_eff = S[keep], C_single[keep], all_lat[keep], all_eff[keep]
    n = S.shape[0]
    m, _, se, _ = mean_and_stderr(S)
    c2 = norm2(C_mean)
    noise = math.sqrt(norm2(se) / c2)
    # one realisation minus the ensemble mean, relative to the continuum; sqrt(n/(n-1))
    # undoes the mean's share of each realisation (E|s_k - m|^2 = (n-1)/n sigma^2)
    fluct = np.sqrt(np.sum(W * (S - m) ** 2, axis=1) / c2 * n / (n - 1))
    out = dict(single_lattice=float(single_lat.mean()),
               single_lattice_stderr=float(single_lat.std(ddof=1) / math.sqrt(n)),
               single_effective=float(single_eff.mean()),
               single_effective_stderr=float(single_eff.std(ddof=1) / math.sqrt(n)),
               mean_effective=rel(m, C_mean, W), mean_lattice=rel(m, C_lat, W), noise=noise,
               fluctuation=float(fluct.mean()), fluctuation_stderr=float(fluct.std(ddof=1) / math.sqrt(n)),
               moduli=rel(C_lat, C_mean, W), **med)
    # E|mean - c|^2 = |bias|^2 + |stderr|^2: the systematic part with the noise taken out
    for name, C in (("effective", C_mean), ("lattice", C_lat)):
        out["systematic_" + name] = math.sqrt(max(out["mean_" + name] ** 2 - noise**2, 0.0))
    # standard errors of the systematic part and of the moduli part: the same estimates on
    # ensembles resampled from this one (the moduli to first order: the continuum of the
    # mean moduli is the mean of the realisations' continua)
    sys_b, mod_b = [], []
    for chunk in np.array_split(np.arange(BOOTSTRAP), max(1, BOOTSTRAP * S.size // 20_000_000)):
        idx = rng.integers(0, n, size=(chunk.size, n))
        Sb = S[idx]
        bias2 = (np.sum(W * (Sb.mean(axis=1) - C_mean) ** 2, axis=1) - np.sum(W * Sb.var(axis=1, ddof=1), axis=1) / n)
        sys_b.append(np.sqrt(np.maximum(bias2 / c2, 0.0)))
        Cb = C_single[idx].mean(axis=1)
        mod_b.append(np.sqrt(np.sum(W * (C_lat - Cb) ** 2, axis=1) / np.sum(W * Cb**2, axis=1)))
    out["systematic_effective_stderr"] = float(np.concatenate(sys_b).std(ddof=1))
    out["moduli_stderr"] = float(np.concatenate(mod_b).std(ddof=1))
    return out


def disorder_crossover(rows, seeds, K1=1.0, K2=1.0, disorder=0.02, cutoff=1.02, *, aspect=2.0, floor="rigid",
                       angle=90.0, disorder_kind="uniform", layout="symmetric", cg_fraction=0.125,
                       max_force=micro.MAX_FORCE, progress=False) -> dict:
    """The crossover of a disordered network measured the ways of the module docstring,
    at two scales.

    Parameters
    ----------
    rows : sequence of int
        Sizes (rows >= 4); columns follow at ``L/h = aspect`` (:func:`compare.crossover.lattice_size`).
    seeds : sequence of int, or dict
        The ensemble (at least 2 seeds); a dict ``{rows: seeds}`` gives each size its own
        (more seeds for the cheap small sizes, where the systematic part is largest).
    K1, K2, disorder, cutoff, disorder_kind, layout
        As :func:`micro.triangular_lattice`.
    floor, angle
        As :func:`micro.solve`; roller walls (the Fourier series).
    cg_fraction : float
        The ``cg`` scale smears the floor with a Gaussian of width ``w = cg_fraction * h``
        (in (0, 1]): a probe that grows with the slab.
    max_force : float or None
        Realisations that :func:`micro.solve` refuses as near a mechanism, their largest
        bond force beyond ``max_force`` times the load (:class:`micro.MechanismError`), are
        left out of the means (counted in ``n_outliers``; the medians keep their refused
        linear states): a near mechanism at the load, typically the loaded particle held only by its two nearly
        collinear horizontal bonds, whose tension ``~ F / (2 theta)`` and displacement
        ``~ F / (k theta^2)`` grow without bound as their angle ``theta`` closes.  Their
        distances have a tail ``P(err > t) ~ 1/t`` at every size, so the mean over
        realisations does not converge; the perfect lattice's largest bond force is about
        ``0.6 F``.  None keeps every realisation.

    Returns
    -------
    dict
        ``table``: one dict per size with ``rows``, ``columns``, ``h``, ``width_cg`` (the
        ``cg`` width, d), ``n_seeds`` (realisations averaged), ``n_outliers`` (left out
        by ``max_force``), ``max_bond_force`` (the largest of any realisation, per unit
        load), ``single_lattice_median``, ``single_effective_median`` (+ ``_stderr``,
        bootstrap; over every realisation), ``C11_eff``, ``C22_eff``,
        ``C12_eff``, ``C66_eff`` (ensemble means), ``seconds`` and, at the contact scale
        (no prefix; ``err_floor``) and the ``cg`` scale (prefix ``cg_``; ``err_cg`` at
        ``w``): every measure of :data:`MEASURES` (the single ones with ``_stderr``),
        ``noise`` (the ensemble mean's standard error, relative L2),
        ``fluctuation`` (+ ``_stderr``: one realisation minus the ensemble mean, relative
        to the continuum, the noise of a single realisation), ``systematic_effective``
        (+ ``_stderr``, bootstrap over the seeds) and ``systematic_lattice`` (the mean's
        distance with its noise taken out), ``moduli`` (the continuum of the lattice's
        moduli against that of the ensemble-mean effective moduli).  ``fit``: measure
        (the same keys) -> :func:`compare.crossover.fit_power_law`, None where it was
        refused.  ``params``.
    """
    rows = sorted(checks.integer("rows", r, low=4) for r in np.atleast_1d(rows).tolist())
    if isinstance(seeds, dict):
        if sorted(int(k) for k in seeds) != rows:
            raise ValueError(f"seeds: a dict of seeds needs one entry per size {rows}, got {sorted(seeds)}")
        per_size = {int(k): _seeds(v) for k, v in seeds.items()}
    else:
        per_size = dict.fromkeys(rows, _seeds(seeds))
    aspect = checks.positive("aspect", aspect)
    cg_fraction = checks.real("cg_fraction", cg_fraction, low=0.0, high=1.0, low_open=True)
    if max_force is not None:
        max_force = checks.positive("max_force", max_force)
    rng = np.random.default_rng(20260101)
    table = []
    for r in rows:
        t0 = time.perf_counter()
        cols = lattice_size(r, aspect)
        ens = floor_profiles(cols, r, per_size[r], K1, K2, disorder, cutoff, floor=floor, angle=angle,
                             disorder_kind=disorder_kind, layout=layout, max_force=max_force)
        net0 = micro.triangular_lattice(cols, r, K1, K2, disorder, cutoff, ens.seeds[0], disorder_kind=disorder_kind,
                                        layout=layout)
        # err_floor of compare.measures: the contacts WALL_BAND or more from the wall lines
        L = ens.info["width"]
        inside = (ens.share > 0) & (np.abs(ens.x) <= 0.5 * L - measures.WALL_BAND)
        h = (r - 1) * math.sqrt(3) / 2
        width = cg_fraction * h
        conts_single = [_continuum(net0, floor, m.orthotropic_part(), angle) for m in ens.materials]
        cont_lat = _continuum(net0, floor, "lattice", angle)
        peak = ens.info["max_bond_force"]
        # the realisations micro.solve refused as near a mechanism (max_force) are left out
        keep = ~ens.info["outliers"]
        # the ensemble mean of the realisations averaged (the moduli's too)
        C = np.mean([m.matrix for m, k in zip(ens.materials, keep) if k], axis=0)
        mean_material = Material.from_matrix(C, label=f"ensemble mean of {int(keep.sum())} networks")
        cont_mean = _continuum(net0, floor, mean_material.orthotropic_part(), angle)
        row = dict(rows=r, columns=cols, h=h, width_cg=width, n_seeds=int(keep.sum()),
                   n_outliers=int((~keep).sum()), max_bond_force=float(peak.max()))
        for scale in SCALES:
            micro_view, cont_view, W = _views(scale, ens, inside, L, width)
            res = _decompose(micro_view(ens.samples), W, np.array([cont_view(*c) for c in conts_single]),
                             cont_view(*cont_lat), cont_view(*cont_mean), keep, rng)
            prefix = "" if scale == "contact" else scale + "_"
            row.update({prefix + k: v for k, v in res.items()})
        row.update(C11_eff=C[0, 0], C22_eff=C[1, 1], C12_eff=C[0, 1], C66_eff=C[2, 2],
                   seconds=time.perf_counter() - t0)
        table.append(row)
        if progress:
            print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
    names = [k for k in table[0] if k.split("cg_")[-1] in MEASURES + FITTED]
    fits = {m: fit_or_reason([t["h"] for t in table], [t[m] for t in table]) for m in names}
    fit = {m: (f if isinstance(f, dict) else None) for m, f in fits.items()}
    params = dict(rows=rows, seeds=per_size, K1=K1, K2=K2, disorder=disorder, cutoff=cutoff, aspect=aspect,
                  floor=floor, angle=angle, layout=layout, cg_fraction=cg_fraction, max_force=max_force,
                  measure="err_floor of compare.measures (" + measures.DESCRIPTIONS["err_floor"] + "); cg: err_cg "
                          f"at w = {cg_fraction:g} h")
    return dict(table=table, fit=fit, params=params)


#: The parts of :func:`disorder_crossover` fitted besides :data:`MEASURES`.
FITTED = ("noise", "fluctuation", "systematic_effective", "systematic_lattice", "moduli", "single_lattice_median",
          "single_effective_median")


#: The three parts of :func:`plot_decomposition`: key, legend label, marker.
PARTS = (("fluctuation", "noise: one realisation minus the ensemble mean", "o"),
         ("systematic_effective", "systematic: ensemble mean minus the effective continuum (noise removed)", "s"),
         ("moduli", "moduli: lattice-moduli minus effective-moduli continuum", "^"))


def plot_decomposition(res, folder, stem="disorder_crossover", reference=None):
    """The three parts of a disordered crossover (:func:`disorder_crossover`) against the
    size, one panel per scale, with their standard errors and fitted power laws; saved as
    ``folder/stem.png`` and ``.pdf`` (:func:`core.figures.save_figure`, which returns the
    paths).

    ``reference``: optionally the result of the same study on the perfect lattice
    (``disorder=0``), whose distance (discreteness alone) is drawn dashed."""
    fig = fs.new_figure(figsize=(10.0, 6.2), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    h = np.array([t["h"] for t in res["table"]])
    p = res["params"]
    for ax, scale, title in zip(axes, SCALES, ("contacts (err_floor: no coarse-graining)",
                                               f"coarse-grained, Gaussian w = {p['cg_fraction']:g} h (err_cg)")):
        prefix = "" if scale == "contact" else scale + "_"
        shown_values = []
        for k, (key, label, marker) in enumerate(PARTS):
            y = np.array([t[prefix + key] for t in res["table"]])
            se = np.array([t.get(prefix + key + "_stderr", 0.0) for t in res["table"]])
            colour = fs.COARSE_GRAINED[k]
            shown = y > 0
            shown_values += list(y[shown])
            ax.errorbar(h[shown], y[shown], yerr=np.minimum(se[shown], 0.999 * y[shown]), fmt=marker, color=colour,
                        mfc="none", capsize=3, label=label)
            zero = ~shown
            if zero.any():  # within its noise: plotted as its one-standard-error upper bound
                ax.plot(h[zero], se[zero], "v", color=colour, ms=5, label=f"{key}: within noise, 1 s.e. bound")
                shown_values += list(se[zero])
            f = res["fit"].get(prefix + key)
            if f is not None and f["n_points"] == len(h):
                hh = np.geomspace(h.min(), h.max(), 50)
                ax.plot(hh, f["prefactor"] * hh ** f["exponent"], "-", color=colour, lw=1,
                        label=key.split("_")[0] + " " + fs.power_law_label(f["prefactor"], f["exponent"])
                        + rf" $\pm {f['exponent_stderr']:.2f}$")
        if reference is not None:
            yr = np.array([t[prefix + "mean_effective"] for t in reference["table"]])
            ax.plot([t["h"] for t in reference["table"]], yr, "--", color=fs.CONTINUUM, lw=1,
                    label="perfect lattice: its distance (discreteness)")
        hh = np.geomspace(h.min(), h.max(), 2)
        ax.plot(hh, 0.5 * (hh / hh[0]) ** -0.5 * (0.5 if scale == "cg" else 1), ":", color="0.5", lw=1,
                label=r"slope $-1/2$")
        fs.log_axes(ax)
        # error bars that reach zero run off the bottom instead of stretching the axis
        ax.set_ylim(0.3 * min(shown_values), 3.0 * max(shown_values))
        ax.set_xlabel("h / d")
        ax.set_title(title, fontsize=fs.TITLE_SIZE)
        fs.legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=7)
    axes[0].set_ylabel("relative L2 distance (dimensionless)")
    seeds = ", ".join(f"{len(s)}" for _, s in sorted(p["seeds"].items()))
    fig.suptitle(f"disorder {p['disorder']:g}, cutoff {p['cutoff']:g}, floor {p['floor']}, roller walls, "
                 f"L/h = {p['aspect']:g}; seeds per size: {seeds}; error bars: one standard error",
                 fontsize=fs.TITLE_SIZE)
    return fs.save_figure(fig, folder, stem)
