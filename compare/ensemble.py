"""Disorder averaging: ensemble-mean floor profiles and coarse-grained fields over seeds,
and the crossover of a disordered network measured three ways.

A disordered network (:func:`micro.triangular_lattice` with ``disorder``, ``cutoff``)
differs from the continuum in two ways that one crossover curve mixes: its moduli are
not the perfect lattice's (dilution and non-affine relaxation soften it), and one
realisation carries noise of its own.  :func:`disorder_crossover` separates them by
measuring, at every size,

``single_lattice``
    one realisation against the continuum of the perfect lattice's ``Material.lattice(K1,
    K2)`` (what :func:`compare.crossover.run` measures for a disordered network);
``single_effective``
    one realisation against the continuum of its own effective moduli
    (:func:`micro.effective_moduli`, orthotropic part: the Fourier series needs
    ``C16 = C26 = 0``; a realisation's couplings are fluctuations of a statistically
    mirror-symmetric ensemble);
``mean_effective``
    the ensemble-mean floor profile against the continuum of the ensemble-mean
    effective moduli;
``mean_lattice``
    the ensemble mean against the perfect lattice's moduli;

each as the floor distance ``err_floor`` of :mod:`compare.measures` (micro floor forces per
unit length against ``sigma_zz`` at the contacts, weighted by the floor length each
contact stands for, over the contacts ``5d/4`` or more from the walls), with the contacts
at their lattice positions (so that all realisations share them).  The single
errors are averaged over the realisations (with their standard error); ``noise`` is the
relative L2 norm of the ensemble mean's standard error, the part of ``mean_*`` that is
sampling noise, and ``systematic_* = sqrt(mean_*^2 - noise^2)`` (0 when the mean is within
its noise) the part that is not (``E |mean - c|^2 = |bias|^2 + |stderr|^2``).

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

from . import measures
from .contact_stress import MAX_COORDINATE, coarse_grain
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
        standard error (``moduli_stderr``), seconds.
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
                   width=1.0, kernel="gaussian") -> EnsembleProfile:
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

    Returns
    -------
    EnsembleProfile
    """
    seeds = _seeds(seeds)
    make_kernel(kernel, width)  # before the ensemble is solved
    if cg_points is not None:
        cg_points = checks.finite_array("cg_points", cg_points, shape=(None, 2), limit=MAX_COORDINATE)
    t0 = time.perf_counter()
    prof, cgs, mats, mods, used, skipped = [], [], [], [], [], []
    x0 = share0 = None
    for s in seeds:  # one realisation per seed; each solve is a vectorised sparse solve
        net = micro.triangular_lattice(columns, rows, K1, K2, disorder, cutoff, s, disorder_kind=disorder_kind,
                                       layout=layout)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", micro.DroppedLoadWarning)
                sol = micro.solve(net, force=1.0, angle=angle, floor=floor, walls=walls)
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
    if len(used) < 2:
        raise ValueError(f"seeds: fewer than 2 of the {len(seeds)} realisations could be solved (skipped: {skipped})")
    P = np.array(prof)
    n = len(used)
    M = np.array(mods)
    cg_mean = cg_se = None
    if cgs:
        cg_mean, _, cg_se, _ = mean_and_stderr(np.array(cgs))
    info = dict(columns=columns, rows=rows, K1=K1, K2=K2, disorder=disorder, cutoff=cutoff, floor=floor,
                width=micro.equivalent.equivalent_width(net),
                walls=walls, angle=angle, layout=layout, skipped=tuple(skipped), moduli_mean=M.mean(axis=0),
                moduli_stderr=M.std(axis=0, ddof=1) / math.sqrt(n), seconds=time.perf_counter() - t0)
    p_mean, _, p_se, _ = mean_and_stderr(P)
    return EnsembleProfile(x=x0, share=share0, samples=P, mean=p_mean, stderr=p_se, cg_mean=cg_mean, cg_stderr=cg_se,
                           materials=tuple(mats), seeds=tuple(used), info=info)


def _continuum(net, floor, walls, material, x, angle):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NearSingularMaterialWarning)
        slab = micro.equivalent_slab(net, floor=floor, walls=walls, moduli=material)
        return series.floor_stress(slab, PointForce(1.0, angle), x)


def disorder_crossover(rows, seeds, K1=1.0, K2=1.0, disorder=0.02, cutoff=1.02, *, aspect=2.0, floor="rigid",
                       angle=90.0, disorder_kind="uniform", layout="symmetric", progress=False) -> dict:
    """The crossover of a disordered network measured the four ways of the module docstring.

    Parameters
    ----------
    rows : sequence of int
        Sizes (rows >= 4); columns follow at ``L/h = aspect`` (:func:`compare.crossover.lattice_size`).
    seeds : sequence of int
        The ensemble (at least 2).
    K1, K2, disorder, cutoff, disorder_kind, layout
        As :func:`micro.triangular_lattice`.
    floor, angle
        As :func:`micro.solve`; roller walls (the Fourier series).

    Returns
    -------
    dict
        ``table`` (one dict per size: ``rows``, ``columns``, ``h``, every measure of
        :data:`MEASURES`, ``single_*_stderr``, ``noise``, ``systematic_effective``,
        ``systematic_lattice``, ``n_seeds`` (realisations used), ``C11_eff``, ``C22_eff``,
        ``C12_eff``, ``C66_eff`` (ensemble means), ``seconds``), ``fit`` (measure ->
        :func:`compare.crossover.fit_power_law`; None where fewer than three sizes were
        measured), ``params``.
    """
    rows = sorted(checks.integer("rows", r, low=4) for r in np.atleast_1d(rows).tolist())
    seeds = _seeds(seeds)
    aspect = checks.positive("aspect", aspect)
    table = []
    for r in rows:
        t0 = time.perf_counter()
        cols = lattice_size(r, aspect)
        ens = floor_profiles(cols, r, seeds, K1, K2, disorder, cutoff, floor=floor, angle=angle,
                             disorder_kind=disorder_kind, layout=layout)
        net0 = micro.triangular_lattice(cols, r, K1, K2, disorder, cutoff, ens.seeds[0], disorder_kind=disorder_kind,
                                        layout=layout)
        # err_floor of compare.measures: the contacts WALL_BAND or more from the wall lines
        L = ens.info["width"]
        inside = (ens.share > 0) & (np.abs(ens.x) <= 0.5 * L - measures.WALL_BAND)
        x, w = ens.x[inside], ens.share[inside]
        _rel_l2 = measures.relative_l2
        lat = _continuum(net0, floor, "roller", "lattice", x, angle)
        single_eff = [_rel_l2(p[inside], _continuum(net0, floor, "roller", m.orthotropic_part(), x, angle), w)
                      for p, m in zip(ens.samples, ens.materials)]
        single_lat = [_rel_l2(p[inside], lat, w) for p in ens.samples]
        mean_eff = _continuum(net0, floor, "roller", ens.mean_material.orthotropic_part(), x, angle)
        row = dict(rows=r, columns=cols, h=(r - 1) * math.sqrt(3) / 2,
                   single_lattice=float(np.mean(single_lat)),
                   single_lattice_stderr=float(np.std(single_lat, ddof=1) / math.sqrt(len(ens.seeds))),
                   single_effective=float(np.mean(single_eff)),
                   single_effective_stderr=float(np.std(single_eff, ddof=1) / math.sqrt(len(ens.seeds))),
                   n_seeds=len(ens.seeds),
                   mean_effective=_rel_l2(ens.mean[inside], mean_eff, w),
                   mean_lattice=_rel_l2(ens.mean[inside], lat, w),
                   noise=float(np.sqrt(np.sum(w * ens.stderr[inside] ** 2) / np.sum(w * mean_eff ** 2))),
                   seconds=time.perf_counter() - t0)
        # E|mean - c|^2 = |bias|^2 + |stderr|^2: the systematic part with the noise taken out
        row["systematic_effective"] = math.sqrt(max(row["mean_effective"] ** 2 - row["noise"] ** 2, 0.0))
        row["systematic_lattice"] = math.sqrt(max(row["mean_lattice"] ** 2 - row["noise"] ** 2, 0.0))
        C = ens.info["moduli_mean"]
        row.update(C11_eff=C[0, 0], C22_eff=C[1, 1], C12_eff=C[0, 1], C66_eff=C[2, 2])
        table.append(row)
        if progress:
            print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()), flush=True)
    fits = {m: fit_or_reason([t["h"] for t in table], [t[m] for t in table]) for m in MEASURES + ("noise",)}
    fit = {m: (f if isinstance(f, dict) else None) for m, f in fits.items()}
    params = dict(rows=rows, seeds=seeds, K1=K1, K2=K2, disorder=disorder, cutoff=cutoff, aspect=aspect,
                  floor=floor, angle=angle, layout=layout,
                  measure="err_floor of compare.measures (" + measures.DESCRIPTIONS["err_floor"] + ")")
    return dict(table=table, fit=fit, params=params)
