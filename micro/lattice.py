"""Triangular lattices of disks, perfect, disordered and cutoff-diluted.

Geometry (diameter ``d = 1``): horizontal rows spaced ``sqrt(3)/2``, the bottom row's
centres at ``z = 0.5`` so the disks touch the floor ``z = 0``.  Two layouts:

``"symmetric"`` (default)
    Rows alternate between ``columns`` and ``columns - 1`` particles, the short rows
    sitting in the gaps of the long ones; the top row is long.  The lattice is
    mirror-symmetric about the loaded particle when ``columns`` is odd, and only the
    long rows touch the side walls.
``"staggered"``
    Every row holds ``columns`` particles and odd rows are shifted by ``+1/2``: the
    square patch of the seed's disordered ensemble (31 columns x 35 rows = 1085
    particles, about 31 x 30.4 diameters).

Bonds join nearest neighbours: horizontal bonds (same row) of stiffness ``K1`` and
oblique bonds (neighbouring rows, at +-60 degrees) of stiffness ``K2``.  Every rest
length is the initial length, so the reference state is force free.

Disorder: every lattice point is displaced at random (numpy ``Generator`` seeded with
``seed``) by an amount set by ``disorder`` and ``disorder_kind``; with a ``cutoff``,
particles are connected when their displaced centres are closer than ``cutoff``
(otherwise the perfect-lattice topology is kept).  Readings of the seed's
"displaced by +-0.04 d" (see :data:`DISORDER_KINDS`):

- ``"uniform"`` (default): each coordinate uniform in ``[-a, a]``;
- ``"sign"``: each coordinate displaced by exactly ``+a`` or ``-a``;
- ``"gaussian"``: each coordinate normal with standard deviation ``a``;
- ``"radial"``: a displacement of length ``a`` in a uniformly random direction.

The default is the reading that reproduces both the seed's ~12 % dilution and the
-3.8 slope of the force-distribution tail (see ``benchmarks/micro_disorder.py``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.spatial import cKDTree

from core import checks

from .network import HORIZONTAL, OBLIQUE, Network

#: Vertical distance between neighbouring rows (diameters): the one definition in the project.
ROW_SPACING = math.sqrt(3.0) / 2.0

#: The seed's disordered ensemble (1085 particles in a square, connected below 1.02 d),
#: with the reading of "displaced by +-0.04 d" that reproduces its ~12 % dilution: each
#: coordinate uniform in a window of total width 0.04 d (``disorder = 0.02``).
#: ``micro.triangular_lattice(**SEED_ENSEMBLE, seed=s)``; see benchmarks/micro_disorder.py.
SEED_ENSEMBLE = dict(columns=31, rows=35, disorder=0.02, cutoff=1.02, disorder_kind="uniform",
                     layout="staggered")
LAYOUTS = ("symmetric", "staggered")
DISORDER_KINDS = ("uniform", "sign", "gaussian", "radial")
#: Largest cutoff: below the next-nearest-neighbour distance sqrt(3) minus twice the
#: largest displacement of half a diameter... kept simply below sqrt(3).
MAX_CUTOFF = 1.7
#: Distances within this (diameters) of ``cutoff`` count as at the cutoff: the lattice
#: spacing computed from ``sqrt(3)/2`` rows is 1 only to round-off, and a perfect lattice
#: with ``cutoff=1.0`` lost a quarter of its bonds to it.
CUTOFF_TOLERANCE = 1e-9

#: the most particles a network or packing is built with (``columns * rows``): a network
#: takes a few hundred bytes per particle, so 10^8 is tens of GB; beyond it numpy would
#: spend minutes before failing.  Larger perfect lattices: :mod:`micro.series`.
MAX_PARTICLES = 10**8


def check_size(columns: int, rows: int) -> None:
    """Refuse ``columns * rows`` above :data:`MAX_PARTICLES` with a ``ValueError``."""
    if columns * rows > MAX_PARTICLES:
        raise ValueError(f"columns * rows must be at most {MAX_PARTICLES:.0e} particles, got "
                         f"{columns} * {rows} = {columns * rows:.3g} (micro.series gives perfect "
                         f"lattices' floor forces without building the network)")


#: Largest stiffness ratio K1/K2 of a network (and smallest, K1 = 0 apart): beyond it the
#: stiffness matrix is singular to round-off (a floppy mode the graph checks cannot see).
MAX_STIFFNESS_RATIO = 1e12


def check_parameters(columns, rows, K1=1.0, K2=1.0, disorder=0.0, cutoff=None, seed=None,
                     disorder_kind="uniform", layout="symmetric") -> tuple:
    """The parameters of :func:`triangular_lattice`, validated (a ``ValueError`` naming the
    first bad one) and normalised, in that order; also what a plan of a lattice checks
    when it is made (:class:`compare.pipeline.MicroPlan`)."""
    columns = checks.integer("columns", columns, low=2)
    rows = checks.integer("rows", rows, low=2)
    check_size(columns, rows)
    K1 = checks.nonnegative("K1", K1)
    K2 = checks.positive("K2", K2)
    if K1 != 0.0 and not (K2 / MAX_STIFFNESS_RATIO <= K1 <= K2 * MAX_STIFFNESS_RATIO):
        raise ValueError(f"K1/K2 must be 0 or in [1e-12, 1e12] (got K1={K1:g}, K2={K2:g}): beyond that the "
                         "network's stiffness matrix is singular to round-off")
    disorder = checks.real("disorder", disorder, low=0.0, high=0.5, high_open=True)
    if cutoff is not None:
        cutoff = checks.real("cutoff", cutoff, low=0.0, high=MAX_CUTOFF, low_open=True)
    checks.choice("disorder_kind", disorder_kind, DISORDER_KINDS)
    checks.choice("layout", layout, LAYOUTS)
    seed = _check_seed(seed)
    return columns, rows, K1, K2, disorder, cutoff, seed, disorder_kind, layout


def _lattice_points(columns: int, rows: int, layout: str):
    r = np.arange(rows)
    if layout == "symmetric":
        long_row = (rows - 1 - r) % 2 == 0
        counts = np.where(long_row, columns, columns - 1)
    else:
        counts = np.full(rows, columns)
    row = np.repeat(r, counts)
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    col = np.arange(row.size) - np.repeat(start, counts)
    if layout == "symmetric":
        x = col - (counts[row] - 1) / 2.0
    else:
        x = col - (columns - 1) / 2.0 + 0.5 * (row % 2)
    z = 0.5 + ROW_SPACING * row
    return np.column_stack([x, z]).astype(np.float64), row.astype(np.int64), col.astype(np.int64)


def _lattice_bonds(points: np.ndarray, row: np.ndarray):
    # nearest neighbours of the perfect lattice are exactly at distance 1
    pairs = cKDTree(points).query_pairs(1.0 + 1e-6, output_type="ndarray")
    return np.sort(pairs, axis=1)


def _displacements(rng, n: int, amplitude: float, kind: str) -> np.ndarray:
    if kind == "uniform":
        return rng.uniform(-amplitude, amplitude, size=(n, 2))
    if kind == "sign":
        return amplitude * rng.choice([-1.0, 1.0], size=(n, 2))
    if kind == "gaussian":
        return rng.normal(0.0, amplitude, size=(n, 2))
    phi = rng.uniform(0.0, 2 * math.pi, size=n)
    return amplitude * np.column_stack([np.cos(phi), np.sin(phi)])


def _check_seed(seed):
    """``None``, a numpy Generator or SeedSequence, or an integer >= 0 (as numpy accepts)."""
    if seed is None or isinstance(seed, (np.random.Generator, np.random.SeedSequence)):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be None, an integer >= 0 or a numpy Generator, got {seed!r}")
    return int(seed)


def triangular_lattice(columns, rows, K1=1.0, K2=1.0, disorder=0.0, cutoff=None, seed=None,
                       *, disorder_kind="uniform", layout="symmetric") -> Network:
    """Build a triangular lattice of disks of diameter 1.

    Parameters
    ----------
    columns : int
        Particles in the long rows, >= 2 (``columns * rows <= MAX_PARTICLES``, 10^8).
    rows : int
        Number of horizontal rows, >= 2 (a single row has no oblique bonds and is not a
        slab).
    K1, K2 : float
        Stiffness of horizontal and oblique springs.  ``K2 > 0``; ``K1 >= 0`` (``K1 = 0``
        is the isostatic limit: the horizontal bonds are left out).
    disorder : float
        Displacement amplitude ``a`` in diameters, ``0 <= a < 0.5``.
    cutoff : float or None
        If given (``0 < cutoff <= 1.7``), connect particles whose displaced centres are
        at most ``cutoff`` apart (to 1e-9 d: at ``cutoff=1`` a perfect lattice keeps every
        bond); otherwise keep the perfect lattice's bonds.
    seed : int, numpy Generator or None
        Seed of the random displacements.
    disorder_kind : {"uniform", "sign", "gaussian", "radial"}
        How ``disorder`` is read (module docstring).
    layout : {"symmetric", "staggered"}
        Row layout (module docstring).

    Returns
    -------
    Network
        Positions in the frame where the loaded particle (the top-row particle nearest
        the centre) sits at ``x = 0``.
    """
    columns, rows, K1, K2, disorder, cutoff, seed, disorder_kind, layout = check_parameters(
        columns, rows, K1, K2, disorder, cutoff, seed, disorder_kind, layout)

    lattice, row, col = _lattice_points(columns, rows, layout)
    N = len(lattice)
    positions = lattice.copy()
    if disorder > 0.0:
        rng = np.random.default_rng(seed)
        positions += _displacements(rng, N, disorder, disorder_kind)

    if cutoff is None:
        bonds = _lattice_bonds(lattice, row)
    else:
        bonds = np.sort(cKDTree(positions).query_pairs(cutoff + CUTOFF_TOLERANCE, output_type="ndarray"), axis=1)
        if len(bonds) == 0:
            raise ValueError(
                f"cutoff={cutoff!r} connects no pair of particles (nearest distances are about 1); "
                f"use a cutoff in (0, {MAX_CUTOFF}] larger than the closest spacing"
            )
    bonds = bonds[np.lexsort((bonds[:, 1], bonds[:, 0]))].astype(np.int64)
    family = np.where(row[bonds[:, 0]] == row[bonds[:, 1]], HORIZONTAL, OBLIQUE).astype(np.int8)
    stiffness = np.where(family == HORIZONTAL, K1, K2).astype(np.float64)
    if K1 == 0.0:
        keep = stiffness > 0
        bonds, family, stiffness = bonds[keep], family[keep], stiffness[keep]

    top = np.flatnonzero(row == rows - 1)
    # nearest the centre; ties (even columns) go to the left one
    load = int(top[np.lexsort((lattice[top, 0], np.abs(lattice[top, 0])))[0]])
    shift = positions[load, 0]
    positions[:, 0] -= shift
    lattice[:, 0] -= shift

    # wall contacts: disk edges at the outermost lattice extent
    left_edge = lattice[:, 0] - 0.5
    right_edge = lattice[:, 0] + 0.5
    left = np.flatnonzero(left_edge <= left_edge.min() + 1e-9)
    right = np.flatnonzero(right_edge >= right_edge.max() - 1e-9)

    rest = np.linalg.norm(positions[bonds[:, 1]] - positions[bonds[:, 0]], axis=1)
    return Network(
        positions=positions,
        radius=np.full(N, 0.5),
        bonds=bonds,
        stiffness=stiffness,
        rest_length=rest,
        family=family,
        row=row,
        column=col,
        floor_particles=np.flatnonzero(row == 0),
        left_particles=left,
        right_particles=right,
        top_particles=top,
        load_particle=load,
        rows=rows,
        columns=columns,
        K1=K1,
        K2=K2,
        meta=dict(layout=layout, disorder=disorder, disorder_kind=disorder_kind, cutoff=cutoff,
                  seed=seed if not isinstance(seed, np.random.Generator) else "Generator",
                  lattice_positions=lattice),
    )


#: Largest aspect ratio L/h of a network's slab (10^8 particles allow about 10^4 at two rows).
MAX_ASPECT = 1e6


def columns_for(rows, aspect) -> int:
    """Odd ``columns`` (so that the load sits on the centre line) whose equivalent slab
    (:func:`micro.equivalent_slab`: ``h = (rows - 1) sqrt(3)/2``, ``L = columns - 1``)
    has ``L/h`` closest to ``aspect``; at least 3.

    Parameters
    ----------
    rows : int
        Rows, >= 2.
    aspect : float
        Width over height of the equivalent slab, in ``(0, 1e6]``.
    """
    rows = checks.integer("rows", rows, low=2)
    aspect = checks.real("aspect", aspect, low=0.0, high=MAX_ASPECT, low_open=True)
    half = max(1, int(round(0.5 * aspect * (rows - 1) * ROW_SPACING)))
    return 2 * half + 1


def slab_lattice(rows, *, columns=None, aspect=None, K1=1.0, K2=1.0, disorder=0.0, cutoff=None, seed=None,
                 disorder_kind="uniform", layout="symmetric") -> Network:
    """The network of a slab described by its size: the one builder that scenes, studies
    and the crossover study all call.

    Parameters
    ----------
    rows : int
        Rows, >= 2.
    columns : int, optional
        Particles in the long rows (>= 2).  Exactly one of ``columns`` and ``aspect``.
    aspect : float, optional
        ``L/h`` of the equivalent slab, > 0: ``columns = columns_for(rows, aspect)``.
    K1, K2, disorder, cutoff, seed, disorder_kind, layout
        As for :func:`triangular_lattice`.
    """
    if (columns is None) == (aspect is None):
        raise ValueError(f"give exactly one of columns and aspect, got columns={columns!r}, aspect={aspect!r}")
    if columns is None:
        columns = columns_for(rows, aspect)
    return triangular_lattice(columns, rows, K1=K1, K2=K2, disorder=disorder, cutoff=cutoff, seed=seed,
                              disorder_kind=disorder_kind, layout=layout)


def dilution(net: Network) -> float:
    """Fraction of the perfect lattice's bonds missing from ``net`` (0 for a perfect lattice)."""
    checks.instance("net", net, Network, "a micro.Network (from micro.triangular_lattice)")
    lattice = net.meta.get("lattice_positions")
    if lattice is None:
        raise ValueError("net has no lattice_positions in its meta: not built by triangular_lattice")
    full = len(_lattice_bonds(lattice, net.row))
    return 1.0 - net.n_bonds / full


def _bond_uniform(i, j, n, seed) -> np.ndarray:
    """A uniform number in [0, 1) for every bond ``(i, j)``, ``i < j``, a pure function of
    ``(i, j, n, seed)`` (splitmix64 of the pair's key): the same bond gets the same number in
    the network and in its periodic closure (:mod:`micro.effective`)."""
    with np.errstate(over="ignore"):
        z = (np.asarray(i, dtype=np.uint64) * np.uint64(n) + np.asarray(j, dtype=np.uint64)
             + np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15))
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) / float(2**53)


def bond_keep_mask(bonds, n_particles, keep, seed) -> np.ndarray:
    """(B,) bool: which of ``bonds`` (original particle indices) a random bond dilution keeping
    a fraction ``keep`` with ``seed`` keeps (see :func:`dilute_bonds`)."""
    b = np.sort(np.asarray(bonds, dtype=np.int64), axis=1)
    return _bond_uniform(b[:, 0], b[:, 1], n_particles, seed) < keep


def dilute_bonds(net: Network, keep, seed=0) -> Network:
    """Random bond dilution: every bond of ``net`` kept independently with probability ``keep``.

    Whether a bond is kept is a function of its two particles and ``seed`` only, so the
    dilutions of one network at growing ``keep`` are nested (every bond kept at ``keep`` is
    kept at any larger value) and the periodic closure of :func:`micro.effective_moduli`
    dilutes its wrap-around bonds the same way (``meta["bond_keep"]``, ``meta["bond_seed"]``).

    Parameters
    ----------
    keep : float
        Fraction of bonds kept, in (0, 1].
    seed : int
        >= 0.
    """
    if not isinstance(net, Network):
        raise ValueError(f"net must be a micro.Network, got {type(net).__name__}")
    keep = checks.real("keep", keep, low=0.0, high=1.0, low_open=True)
    seed = checks.integer("seed", seed, low=0, high=2**63 - 1)
    if "bond_keep" in net.meta:
        raise ValueError("net is already bond-diluted; dilute the undiluted network with the product of the "
                         "two keep fractions")
    m = bond_keep_mask(net.bonds, net.n_particles, keep, seed)
    meta = dict(net.meta, bond_keep=keep, bond_seed=seed)
    return dataclasses.replace(net, bonds=net.bonds[m].copy(), stiffness=net.stiffness[m].copy(),
                               rest_length=net.rest_length[m].copy(), family=net.family[m].copy(),
                               tangential_stiffness=net.tangential_stiffness[m].copy(), meta=meta)
