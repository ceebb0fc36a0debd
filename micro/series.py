"""Exact floor forces of a perfect triangular lattice between mirror walls, at any size.

The lattice counterpart of :mod:`continuum.series`::

    x, fz = micro.series.floor_forces(columns, rows, K1=1.0, K2=1.0, floor="rigid", force=1.0, angle=90.0)

returns, to round-off, what ``micro.solve(micro.triangular_lattice(columns, rows, K1, K2),
force=force, angle=angle, floor=floor, walls="mirror").floor_forces()`` returns, without
building the network: 10^8 particles take seconds and a few arrays of ``columns`` numbers
(``benchmarks/lattice_series.py``).

Method
------
With mirror walls (:mod:`micro.boundary`: planes through the centres of the wall
particles) the network is one cell of the perfect lattice continued by reflection, of
period ``2 W`` in ``x`` (``W = columns - 1``, the wall distance).  That lattice is
invariant under unit translations along the rows and under the reflections, so with
``xi = x + W/2`` measured from the left plane the modes

    u_x = B_r sin(q xi),   u_z = A_r cos(q xi),   q = pi m / W,   m = 0 .. W

are exact: the stiffness maps a mode of row ``r`` to the same mode of rows ``r-1, r, r+1``
(the long rows sit at integer ``xi``, the short rows at half-integer ``xi``; the
formulas are the same for both, with ``c = cos(q/2)``, ``s = sin(q/2)``,
``a = sqrt(3)/2``).  Per mode the balance of the rows is block-tridiagonal with 2x2
blocks ``(B_r, A_r)``:

    diagonal   [[2 K1 (1 - cos q) + K2 n_r/2, 0], [0, 3 K2 n_r/2]]   (+ kt, kn on a winkler bottom row)
    row r+1    -K2 [[c/2, -a s], [a s, 3c/2]]                        (its transpose from row r+1 to r)

with ``n_r`` the number of neighbouring rows (1 for the top and bottom rows, 2 inside).
Where a mode vanishes on every site of a row its dof is absent (identity): ``B`` at
``m = 0``; ``B`` on long rows and ``A`` on short rows at ``m = W``; the held dofs of the
bottom row (rigid: both, frictionless: ``A``).  The point force ``(fx, fz)`` on the
top-row particle at ``xi_L`` and its mirror image load mode ``m`` with
``(2/W) fx sin(q xi_L)`` and ``(2/W) e_m fz cos(q xi_L)`` (``e_m = 1/2`` at ``m = 0, W``):
any angle, the horizontal part antisymmetric about ``xi_L``.

Solution: the rows are eliminated from the top down (the forward sweep of block Thomas,
vectorised over all modes at once): ``S_r = D_r - U_r S_{r+1}^-1 U_r^T`` (symmetric
positive definite, the Schur complement of the mode's stiffness) and the condensed load
``g_r = -U_r S_{r+1}^-1 g_{r+1}``; at the bottom ``S u = g`` gives the bottom rows'
amplitudes, and from them the floor force of every mode:

- rigid: ``Phi = K2 (a s B_1 + 3c/2 A_1)`` (the bonds to row 1 pulling on the held row);
- frictionless: the same, with ``B_0`` free;
- winkler: ``Phi = kn A_0``.

The floor forces are ``sum_m Phi_m cos(q xi)`` on the bottom row, one DCT (type I on a
long bottom row, type III on a short one), halved on a wall plane (a particle there is
shared by two cells).  Nothing below the top row is loaded, so no back substitution is
needed: memory is a few arrays of ``W + 1`` numbers, time ``O(rows x modes)`` and the
DCT ``O(W log W)``.  A mode whose condensed load has decayed below ``DROP`` of the
largest one is dropped (the bonds below cannot amplify it back: ``|Phi_m|`` is bounded
by a multiple of ``|g_m|`` set by the stiffness ratios), which leaves only about
``W / (depth)`` modes deep in a large slab: on a wide, deep lattice most of the work is
in the first rows.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.fft

from core import checks

from . import boundary as bd
from .equivalent import slab_of
from .lattice import ROW_SPACING
from .linsolve import SingularStiffnessError
from .load import point_force

#: Condensed load (relative to the largest mode's) below which a mode is dropped: far
#: below round-off of the floor forces, whose modes are at most O(1) of the load.
DROP = 1e-24
#: Rows between two compactions of the set of live modes.
COMPACT_EVERY = 16

_A = ROW_SPACING  # sqrt(3)/2: sine of the oblique bonds' angle


@dataclass(frozen=True, eq=False)
class LatticeFloor:
    """Floor response of a perfect lattice between mirror walls.

    Attributes
    ----------
    x : (F,) float64
        Floor contacts (bottom-row particle centres) measured from the loaded particle, in
        diameters, increasing.
    fz : (F,) float64
        Vertical force the slab exerts on the floor at each contact (negative = pressing
        down), in the unit of ``force``; the contacts on a wall plane carry their cell's half.
    share : (F,) float64
        Length of floor each contact stands for (1, halved on a wall plane): ``fz / share``
        is the floor stress per unit length of :func:`equivalent_slab`.
    info : dict
        ``method``, ``columns``, ``rows``, ``n_particles``, ``modes``, ``modes_live_at_floor``,
        ``floor``, ``K1``, ``K2``, ``force``, ``angle``, ``timings`` (seconds).
    """

    x: np.ndarray
    fz: np.ndarray
    share: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def stress(self) -> np.ndarray:
        """(F,) floor force per unit length ``fz / share`` (compare with ``sigma_zz(x, 0)``)."""
        return self.fz / self.share


def _check(columns, rows, K1, K2, floor, force, angle):
    columns = checks.integer("columns", columns, low=3)  # 2 columns put the load on a wall
    rows = checks.integer("rows", rows, low=2)
    K1 = checks.nonnegative("K1", K1)
    K2 = checks.positive("K2", K2)
    fm = bd.floor_model(floor)
    f = point_force(force, angle)
    return columns, rows, K1, K2, fm, f


def n_particles(columns: int, rows: int) -> int:
    """Particles of ``triangular_lattice(columns, rows)`` (symmetric layout, top row long)."""
    columns = checks.integer("columns", columns, low=2)
    rows = checks.integer("rows", rows, low=2)
    n_long = (rows + 1) // 2
    return n_long * columns + (rows - n_long) * (columns - 1)


def floor_response(columns, rows, K1=1.0, K2=1.0, floor="rigid", force=1.0, angle=90.0, *,
                   drop=DROP) -> LatticeFloor:
    """Floor forces of ``triangular_lattice(columns, rows, K1, K2)`` between mirror walls.

    Parameters
    ----------
    columns : int
        Particles in the long rows, >= 3 (the wall distance is ``columns - 1``).
    rows : int
        Number of rows, >= 2; the top row is long and carries the load on its particle
        nearest the centre (ties to the left, as :func:`micro.triangular_lattice`).
    K1, K2 : float
        Horizontal (>= 0) and oblique (> 0) spring stiffness.
    floor : str, tuple, dict or continuum.Floor
        ``"rigid"``, ``"frictionless"`` or ``("winkler", kn, kt)`` (:mod:`micro.boundary`).
    force : float
        Point-force magnitude, >= 0.
    angle : float
        Degrees from the horizontal in [0, 180]; 90 pushes straight down.
    drop : float
        A mode is dropped once its condensed load falls below ``drop`` times the largest
        top-row one, in [0, 1e-12] (0: every mode through every row).

    Returns
    -------
    LatticeFloor
    """
    t0 = time.perf_counter()
    columns, rows, K1, K2, fm, (fx, fz_load) = _check(columns, rows, K1, K2, floor, force, angle)
    drop = checks.real("drop", drop, low=0.0, high=1e-12)
    W = columns - 1
    M = W + 1
    m = np.arange(M, dtype=np.float64)
    q = math.pi * m / W
    c, s, cq = np.cos(q / 2), np.sin(q / 2), np.cos(q)
    # coupling of row r to row r+1 in the (B, A) = (x, z) ordering
    U = np.empty((M, 2, 2))
    U[:, 0, 0] = -K2 * c / 2
    U[:, 0, 1] = K2 * _A * s
    U[:, 1, 0] = -K2 * _A * s
    U[:, 1, 1] = -K2 * 1.5 * c
    # dofs present on long and short rows, per mode
    present = {True: np.column_stack([(m > 0) & (m < W), np.ones(M, bool)]),
               False: np.column_stack([m > 0, m < W])}

    def is_long(r):
        return (rows - 1 - r) % 2 == 0

    bottom = 0 if fm.kind != "rigid" else 1  # the lowest row with unknowns

    def mask(r):
        p = present[is_long(r)].copy()
        if r == 0 and fm.kind == "frictionless":
            p[:, 1] = False
        return p

    def diag(r):
        n_nb = (r > 0) + (r < rows - 1)
        D = np.zeros((M, 2))
        D[:, 0] = 2 * K1 * (1 - cq) + K2 * n_nb / 2
        D[:, 1] = 1.5 * K2 * n_nb
        if r == 0 and fm.kind == "winkler":
            D[:, 0] += fm.kt
            D[:, 1] += fm.kn
        return D

    # top row: load of every mode (the load particle and its mirror image)
    k_load = (columns - 1) // 2  # nearest the centre, ties to the left
    e = np.where((m == 0) | (m == W), 0.5, 1.0)
    g = np.column_stack([2.0 / W * fx * np.sin(q * k_load), 2.0 / W * e * fz_load * np.cos(q * k_load)])

    live = np.arange(M)
    p_top = mask(rows - 1)
    D_top = diag(rows - 1)
    # S_r as its three entries (a, b; b, d), g_r as two: contiguous arrays over the live modes
    a, b, d = np.where(p_top[:, 0], D_top[:, 0], 1.0), np.zeros(M), np.where(p_top[:, 1], D_top[:, 1], 1.0)
    g0, g1 = np.where(p_top[:, 0], g[:, 0], 0.0), np.where(p_top[:, 1], g[:, 1], 0.0)
    gmax0 = max(np.abs(g0).max(), np.abs(g1).max(), 1e-300)
    cache = {}

    def coupling(r):
        """Masked U_r (row r to r+1) and masked diagonal of row r, restricted to the live modes."""
        key = (is_long(r), r == 0)
        if key not in cache:
            pr, pa = mask(r)[live], mask(r + 1)[live]
            Ul, Dr = U[live], diag(r)[live]
            cache[key] = (Ul[:, 0, 0] * (pr[:, 0] & pa[:, 0]), Ul[:, 0, 1] * (pr[:, 0] & pa[:, 1]),
                          Ul[:, 1, 0] * (pr[:, 1] & pa[:, 0]), Ul[:, 1, 1] * (pr[:, 1] & pa[:, 1]),
                          np.where(pr[:, 0], Dr[:, 0], 1.0), np.where(pr[:, 1], Dr[:, 1], 1.0))
        return cache[key]

    prev = None  # row 1 before the last step, for the frictionless floor
    t_sweep = time.perf_counter()
    for r in range(rows - 2, bottom - 1, -1):
        u00, u01, u10, u11, Da, Dd = coupling(r)
        if r == 0 and fm.kind == "frictionless":
            prev = (a, b, d, g0, g1, u00, u01, u10, u11)
        det = a * d - b * b
        ia, ib, id_ = d / det, -b / det, a / det
        P00, P01 = u00 * ia + u01 * ib, u00 * ib + u01 * id_
        P10, P11 = u10 * ia + u11 * ib, u10 * ib + u11 * id_
        a = Da - (P00 * u00 + P01 * u01)
        b = -(P00 * u10 + P01 * u11)
        d = Dd - (P10 * u10 + P11 * u11)
        g0, g1 = -(P00 * g0 + P01 * g1), -(P10 * g0 + P11 * g1)
        if (rows - 2 - r) % COMPACT_EVERY == COMPACT_EVERY - 1 and r > bottom + 1:
            keep = np.maximum(np.abs(g0), np.abs(g1)) > drop * gmax0
            if not keep.all():
                live, a, b, d, g0, g1 = live[keep], a[keep], b[keep], d[keep], g0[keep], g1[keep]
                cache.clear()
    S = _blocks(a, b, d)
    u = _solve2(S, np.column_stack([g0, g1]))
    if not np.all(np.isfinite(u)) or not _definite(S):
        raise SingularStiffnessError(
            f"the lattice (K1={K1:g}, K2={K2:g}, floor {fm.describe()}) has a mechanism under mirror walls: "
            "a mode's stiffness is singular; use K1 > 0 or a floor that holds the bottom row")
    Phi = np.zeros(M)
    if fm.kind == "winkler":
        Phi[live] = fm.kn * u[:, 1]
    else:
        if fm.kind == "frictionless":
            # the bonds pull on the held dof of row 0 through row 1: u_1 from u_0 (the modes
            # are not compacted in the last two steps, so both rows have the same live set)
            a1, b1, d1, h0, h1, u00, u01, u10, u11 = prev
            rhs = np.column_stack([h0 - (u00 * u[:, 0] + u10 * u[:, 1]), h1 - (u01 * u[:, 0] + u11 * u[:, 1])])
            u = _solve2(_blocks(a1, b1, d1), rhs)
        Phi[live] = K2 * (_A * s[live] * u[:, 0] + 1.5 * c[live] * u[:, 1])
    t_dct = time.perf_counter()
    if is_long(0):
        coef = Phi / 2
        coef[[0, -1]] = Phi[[0, -1]]
        fz = scipy.fft.dct(coef, type=1)
        xi = np.arange(columns, dtype=np.float64)
        share = np.ones(columns)
        share[[0, -1]] = 0.5
    else:
        coef = Phi[:W] / 2
        coef[0] = Phi[0]
        fz = scipy.fft.dct(coef, type=3)
        xi = np.arange(W, dtype=np.float64) + 0.5
        share = np.ones(W)
    fz = fz * share  # a particle on a wall plane is shared by two cells
    t_end = time.perf_counter()
    info = dict(method="lattice series (mirror walls, exact DCT modes)", columns=columns, rows=rows,
                n_particles=n_particles(columns, rows), modes=M, modes_live_at_floor=int(len(live)),
                floor=fm.describe(), walls="mirror", K1=K1, K2=K2, force=float(force), angle=float(angle), drop=drop,
                timings=dict(setup=t_sweep - t0, sweep=t_dct - t_sweep, dct=t_end - t_dct, total=t_end - t0))
    return LatticeFloor(x=xi - k_load, fz=fz, share=share, info=info)


def floor_forces(columns, rows, K1=1.0, K2=1.0, floor="rigid", force=1.0, angle=90.0):
    """``(x, fz)``: the floor forces of ``micro.solve(micro.triangular_lattice(columns, rows, K1, K2),
    force=force, angle=angle, floor=floor, walls="mirror").floor_forces()``, exactly (to round-off),
    without building the network.  Arguments and units as :func:`floor_response`."""
    res = floor_response(columns, rows, K1, K2, floor, force, angle)
    return res.x, res.fz


def equivalent_slab(columns, rows, K1=1.0, K2=1.0, floor="rigid"):
    """The continuum slab of the lattice (as :func:`micro.equivalent_slab` of the network):
    width ``columns - 1``, height ``(rows - 1) sqrt(3)/2``, ``Material.lattice(K1, K2)``, roller
    walls (the mirror planes)."""
    columns = checks.integer("columns", columns, low=3)
    rows = checks.integer("rows", rows, low=2)
    return slab_of(float(columns - 1), (rows - 1) * ROW_SPACING, checks.nonnegative("K1", K1),
                   checks.positive("K2", K2), floor, "roller")


# ---------------------------------------------------------------------- 2x2 batches
def _blocks(a, b, d):
    """(n, 2, 2) symmetric blocks [[a, b], [b, d]]."""
    return np.stack([np.stack([a, b], axis=1), np.stack([b, d], axis=1)], axis=1)


def _definite(S, tol=1e-12):
    """Every symmetric 2x2 block positive definite beyond round-off (a mechanism makes one
    of them singular)."""
    a, b, d = S[:, 0, 0], S[:, 0, 1], S[:, 1, 1]
    big = (a + d) / 2 + np.sqrt((a - d) ** 2 / 4 + b * b)
    small = (a * d - b * b) / big
    return bool(np.all(small > tol * big))


def _inv2(S):
    det = S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] * S[:, 1, 0]
    out = np.empty_like(S)
    out[:, 0, 0] = S[:, 1, 1] / det
    out[:, 1, 1] = S[:, 0, 0] / det
    out[:, 0, 1] = -S[:, 0, 1] / det
    out[:, 1, 0] = -S[:, 1, 0] / det
    return out


def _solve2(S, g):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.einsum("mij,mj->mi", _inv2(S), g)
