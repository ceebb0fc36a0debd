"""Exact floor forces of a perfect triangular lattice between mirror walls, at any size.

The lattice counterpart of :mod:`continuum.series`::

    x, fz = micro.series.floor_forces(columns, rows, K1=1.0, K2=1.0, floor="rigid", force=1.0, angle=90.0)
    res = micro.series.floor_response(columns, rows, ...)      # x, fz, share, stress, info
    row = micro.series.row_response(columns, rows, row, ...)   # one row's displacements and bond forces

``floor_forces`` returns, to round-off, what ``micro.solve(micro.triangular_lattice(columns,
rows, K1, K2), force=force, angle=angle, floor=floor, walls="mirror").floor_forces()``
returns, without building the network: the work is ``O(rows x live modes)`` and the memory
a few arrays of ``columns`` numbers, so 10^8 particles and more are in reach (times in
``benchmarks/lattice_series.py``).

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


#: Largest ``columns`` (the modes and the per-mode work arrays are O(columns) in memory:
#: about 1 GB here) and largest ``columns * rows`` (the sweep costs O(columns * rows) time:
#: minutes here) the series accepts.
MAX_COLUMNS = 10**8
MAX_SITES = 10**11


def _check(columns, rows, K1, K2, floor, force, angle):
    columns = checks.integer("columns", columns, low=3, high=MAX_COLUMNS)  # 2 columns put the load on a wall
    rows = checks.integer("rows", rows, low=2)
    if columns * rows > MAX_SITES:
        raise ValueError(f"columns * rows must be at most {MAX_SITES:.0e} for the lattice series, "
                         f"got {columns} * {rows} = {columns * rows:.3e}")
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
    lat = _Modes(*_check(columns, rows, K1, K2, floor, force, angle))
    drop = checks.real("drop", drop, low=0.0, high=1e-12)
    columns, rows, K1, K2, fm, W, M, c, s = (lat.columns, lat.rows, lat.K1, lat.K2, lat.fm, lat.W, lat.M,
                                             lat.c, lat.s)
    t_sweep = time.perf_counter()
    live, (a, b, d, g0, g1), prev = lat.sweep_down(lat.bottom, drop)
    S = _blocks(a, b, d)
    u = _solve2(S, np.column_stack([g0, g1]))
    lat.check(S, u)
    Phi = np.zeros(M)
    if fm.kind == "winkler":
        Phi[live] = fm.kn * u[:, 1]
    else:
        if fm.kind == "frictionless":
            # the bonds pull on the held dof of row 0 through row 1: u_1 from u_0 (the modes
            # are not compacted in the last two steps, so both rows have the same live set)
            u = _up_one(prev, u)
        Phi[live] = K2 * (_A * s[live] * u[:, 0] + 1.5 * c[live] * u[:, 1])
    t_dct = time.perf_counter()
    if lat.is_long(0):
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
    return LatticeFloor(x=xi - lat.k_load, fz=fz, share=share, info=info)


@dataclass(frozen=True, eq=False)
class LatticeRow:
    """Displacements of one row and the forces of its bonds (:func:`row_response`).

    Attributes
    ----------
    row : int
        The row (0 = bottom).
    x : (n,) float64
        Particle centres of the row, measured from the loaded particle, increasing.
    displacements : (n, 2) float64
        ``(u_x, u_z)`` of every particle of the row, in the unit of ``force / K2``.
    horizontal_x, horizontal_forces : (n - 1,) float64
        Midpoints and tensions (positive = tension) of the row's horizontal bonds ``K1``
        (empty for ``K1 = 0``; the half-bonds to the mirror planes are wall reactions, not
        listed).
    oblique_x, oblique_forces : (2 W,) float64
        Midpoints (in ``x``) and tensions of the oblique bonds from the row to the row above,
        increasing in ``x`` (empty for the top row).
    info : dict
        As :class:`LatticeFloor`, with ``modes_live`` at the row.
    """

    row: int
    x: np.ndarray
    displacements: np.ndarray
    horizontal_x: np.ndarray
    horizontal_forces: np.ndarray
    oblique_x: np.ndarray
    oblique_forces: np.ndarray
    info: dict = field(default_factory=dict)


def row_response(columns, rows, row, K1=1.0, K2=1.0, floor="rigid", force=1.0, angle=90.0, *,
                 drop=DROP) -> LatticeRow:
    """Displacements and bond forces of one row of ``triangular_lattice(columns, rows, K1, K2)``
    between mirror walls, exactly as :func:`micro.solve` with ``walls="mirror"``.

    The rows above ``row`` are eliminated from the top down and those below it (unloaded)
    from the bottom up, over the modes still live at the row; the row's amplitudes solve the
    sum of the two Schur complements, the row above follows from them.  Cost ``O(rows x
    modes)``, memory ``O(columns)``.

    Parameters
    ----------
    row : int
        0 (the bottom row) to ``rows - 1`` (the loaded top row).
    columns, rows, K1, K2, floor, force, angle, drop
        As :func:`floor_response`.

    Returns
    -------
    LatticeRow
    """
    t0 = time.perf_counter()
    lat = _Modes(*_check(columns, rows, K1, K2, floor, force, angle))
    row = checks.integer("row", row, low=0, high=lat.rows - 1)
    drop = checks.real("drop", drop, low=0.0, high=1e-12)
    M = lat.M
    rho = max(row, lat.bottom)  # a rigid floor holds row 0: its bonds follow from row 1
    live, (a, b, d, g0, g1), prev = lat.sweep_down(rho, drop)
    ua, ub, ud = lat.sweep_up(rho, live)
    D = lat.diag(rho)[live]
    S = _blocks(a + ua - D[:, 0], b + ub, d + ud - D[:, 1])
    u = _solve2(S, np.column_stack([g0, g1]))
    lat.check(S, u)
    amp = np.zeros((M, 2))
    amp[live] = u
    above = None
    if rho < lat.rows - 1:
        above = np.zeros((M, 2))
        above[live] = _up_one(prev, u)
    if row < rho:  # rigid floor, row 0: held
        amp, above = np.zeros((M, 2)), amp
    xi, disp = _synthesis(lat, row, amp)
    k_load = lat.k_load
    hx, hf = np.zeros(0), np.zeros(0)
    if lat.K1 > 0:
        hx = xi[:-1] + 0.5 - k_load
        hf = lat.K1 * np.diff(disp[:, 0])
    ox, of = np.zeros(0), np.zeros(0)
    if above is not None:
        xu, du = _synthesis(lat, row + 1, above)
        # every pair half a spacing apart in x: the lower site and the upper one
        lo = np.concatenate([np.arange(len(xi)), np.arange(len(xi))])
        up = np.concatenate([np.searchsorted(xu, xi - 0.5), np.searchsorted(xu, xi + 0.5)])
        dx = np.concatenate([np.full(len(xi), -0.5), np.full(len(xi), 0.5)])
        ok = (up < len(xu)) & (up >= 0)
        ok[ok] &= np.abs(xu[up[ok]] - xi[lo[ok]] - dx[ok]) < 1e-9
        lo, up, dx = lo[ok], up[ok], dx[ok]
        t = lat.K2 * (dx * (du[up, 0] - disp[lo, 0]) + _A * (du[up, 1] - disp[lo, 1]))
        mid = xi[lo] + dx / 2 - k_load
        order = np.argsort(mid, kind="stable")
        ox, of = mid[order], t[order]
    t_end = time.perf_counter()
    info = dict(method="lattice series (mirror walls, exact DCT modes)", columns=lat.columns, rows=lat.rows,
                row=row, n_particles=n_particles(lat.columns, lat.rows), modes=M, modes_live=int(len(live)),
                floor=lat.fm.describe(), walls="mirror", K1=lat.K1, K2=lat.K2, force=float(force),
                angle=float(angle), drop=drop, timings=dict(total=t_end - t0))
    return LatticeRow(row=row, x=xi - k_load, displacements=disp, horizontal_x=hx, horizontal_forces=hf,
                      oblique_x=ox, oblique_forces=of, info=info)


def _synthesis(lat, r, amp):
    """Sites ``xi`` of row ``r`` and the displacements ``(u_x, u_z)`` there of the mode
    amplitudes ``amp`` ((M, 2): ``B, A``): sine and cosine transforms."""
    W, B, A = lat.W, amp[:, 0], amp[:, 1]
    if lat.is_long(r):
        xi = np.arange(W + 1, dtype=np.float64)
        cz = A / 2
        cz[[0, -1]] = A[[0, -1]]
        uz = scipy.fft.dct(cz, type=1)
        ux = np.zeros(W + 1)
        if W > 1:
            ux[1:-1] = scipy.fft.dst(B[1:W] / 2, type=1)  # the planes have u_x = 0
    else:
        xi = np.arange(W, dtype=np.float64) + 0.5
        cz = A[:W] / 2
        cz[0] = A[0]
        uz = scipy.fft.dct(cz, type=3)
        cx = B[1:] / 2
        cx[-1] = B[W]
        ux = scipy.fft.dst(cx, type=3)
    return xi, np.column_stack([ux, uz])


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


# ---------------------------------------------------------------------- the mode systems
class _Modes:
    """The block-tridiagonal systems of all modes of one lattice (module docstring)."""

    def __init__(self, columns, rows, K1, K2, fm, f):
        self.columns, self.rows, self.K1, self.K2, self.fm = columns, rows, K1, K2, fm
        self.W = W = columns - 1
        self.M = M = W + 1
        m = np.arange(M, dtype=np.float64)
        self.q = q = math.pi * m / W
        self.c, self.s, self.cq = np.cos(q / 2), np.sin(q / 2), np.cos(q)
        # coupling of row r to row r+1 in the (B, A) = (x, z) ordering
        U = np.empty((M, 2, 2))
        U[:, 0, 0] = -K2 * self.c / 2
        U[:, 0, 1] = K2 * _A * self.s
        U[:, 1, 0] = -K2 * _A * self.s
        U[:, 1, 1] = -K2 * 1.5 * self.c
        self.U = U
        # dofs present on long and short rows, per mode
        self.present = {True: np.column_stack([(m > 0) & (m < W), np.ones(M, bool)]),
                        False: np.column_stack([m > 0, m < W])}
        self.bottom = 0 if fm.kind != "rigid" else 1  # the lowest row with unknowns
        self.k_load = (columns - 1) // 2  # nearest the centre, ties to the left
        # top row: load of every mode (the load particle and its mirror image)
        fx, fz = f
        e = np.where((m == 0) | (m == W), 0.5, 1.0)
        self.load = np.column_stack([2.0 / W * fx * np.sin(q * self.k_load),
                                     2.0 / W * e * fz * np.cos(q * self.k_load)])

    def is_long(self, r):
        return (self.rows - 1 - r) % 2 == 0

    def mask(self, r):
        p = self.present[self.is_long(r)].copy()
        if r == 0 and self.fm.kind == "frictionless":
            p[:, 1] = False
        return p

    def diag(self, r):
        """(M, 2) diagonal of row ``r``'s block, identity on the absent dofs."""
        n_nb = (r > 0) + (r < self.rows - 1)
        D = np.zeros((self.M, 2))
        D[:, 0] = 2 * self.K1 * (1 - self.cq) + self.K2 * n_nb / 2
        D[:, 1] = 1.5 * self.K2 * n_nb
        if r == 0 and self.fm.kind == "winkler":
            D[:, 0] += self.fm.kt
            D[:, 1] += self.fm.kn
        return np.where(self.mask(r), D, 1.0)

    def coupling(self, r, live):
        """Masked U_r (row r to r+1) as four component arrays over the ``live`` modes."""
        pr, pa = self.mask(r)[live], self.mask(r + 1)[live]
        Ul = self.U[live]
        return (Ul[:, 0, 0] * (pr[:, 0] & pa[:, 0]), Ul[:, 0, 1] * (pr[:, 0] & pa[:, 1]),
                Ul[:, 1, 0] * (pr[:, 1] & pa[:, 0]), Ul[:, 1, 1] * (pr[:, 1] & pa[:, 1]))

    def sweep_down(self, r_to, drop):
        """Eliminate the rows above ``r_to`` from the top down.

        Returns ``live`` (the modes kept), ``(a, b, d, g0, g1)`` (the Schur complement and
        condensed load of row ``r_to``) and the same of row ``r_to + 1`` with the coupling
        ``U_{r_to}`` (None when ``r_to`` is the top row); the last two steps keep the live
        set, so both rows have the same one."""
        rows = self.rows
        live = np.arange(self.M)
        D = self.diag(rows - 1)
        # S_r as its three entries (a, b; b, d), g_r as two: contiguous arrays over the live modes
        a, b, d = D[:, 0].copy(), np.zeros(self.M), D[:, 1].copy()
        p = self.mask(rows - 1)
        g0, g1 = np.where(p[:, 0], self.load[:, 0], 0.0), np.where(p[:, 1], self.load[:, 1], 0.0)
        gmax0 = max(np.abs(g0).max(), np.abs(g1).max(), 1e-300)
        cache = {}
        prev = None
        for r in range(rows - 2, r_to - 1, -1):
            key = (self.is_long(r), r == 0)
            if key not in cache:
                Dr = self.diag(r)[live]
                cache[key] = self.coupling(r, live) + (Dr[:, 0], Dr[:, 1])
            u00, u01, u10, u11, Da, Dd = cache[key]
            if r == r_to:
                prev = (a, b, d, g0, g1, u00, u01, u10, u11)
            det = a * d - b * b
            ia, ib, id_ = d / det, -b / det, a / det
            P00, P01 = u00 * ia + u01 * ib, u00 * ib + u01 * id_
            P10, P11 = u10 * ia + u11 * ib, u10 * ib + u11 * id_
            a = Da - (P00 * u00 + P01 * u01)
            b = -(P00 * u10 + P01 * u11)
            d = Dd - (P10 * u10 + P11 * u11)
            g0, g1 = -(P00 * g0 + P01 * g1), -(P10 * g0 + P11 * g1)
            if (rows - 2 - r) % COMPACT_EVERY == COMPACT_EVERY - 1 and r > r_to + 1:
                keep = np.maximum(np.abs(g0), np.abs(g1)) > drop * gmax0
                if not keep.all():
                    live, a, b, d, g0, g1 = live[keep], a[keep], b[keep], d[keep], g0[keep], g1[keep]
                    cache.clear()
        return live, (a, b, d, g0, g1), prev

    def sweep_up(self, r_to, live):
        """Schur complement ``(a, b, d)`` of the (unloaded) rows ``bottom .. r_to`` onto row
        ``r_to``, over the ``live`` modes, eliminated from the bottom up."""
        D = self.diag(self.bottom)[live]
        a, b, d = D[:, 0].copy(), np.zeros(len(live)), D[:, 1].copy()
        cache = {}
        for r in range(self.bottom + 1, r_to + 1):
            key = (self.is_long(r), r - 1 == 0, r == self.rows - 1)
            if key not in cache:
                Dr = self.diag(r)[live]
                cache[key] = self.coupling(r - 1, live) + (Dr[:, 0], Dr[:, 1])
            u00, u01, u10, u11, Da, Dd = cache[key]
            det = a * d - b * b
            ia, ib, id_ = d / det, -b / det, a / det
            # Q = U^T S^-1, S' = D - Q U
            Q00, Q01 = u00 * ia + u10 * ib, u00 * ib + u10 * id_
            Q10, Q11 = u01 * ia + u11 * ib, u01 * ib + u11 * id_
            a = Da - (Q00 * u00 + Q01 * u10)
            b = -(Q00 * u01 + Q01 * u11)
            d = Dd - (Q10 * u01 + Q11 * u11)
        return a, b, d

    def check(self, S, u):
        if not np.all(np.isfinite(u)) or not _definite(S):
            raise SingularStiffnessError(
                f"the lattice (K1={self.K1:g}, K2={self.K2:g}, floor {self.fm.describe()}) has a mechanism "
                "under mirror walls: a mode's stiffness is singular; use K1 > 0 or a floor that holds the "
                "bottom row")


def _up_one(prev, u):
    """Amplitudes of row ``r + 1`` from those of row ``r`` (``prev`` from :meth:`_Modes.sweep_down`)."""
    a1, b1, d1, h0, h1, u00, u01, u10, u11 = prev
    rhs = np.column_stack([h0 - (u00 * u[:, 0] + u10 * u[:, 1]), h1 - (u01 * u[:, 0] + u11 * u[:, 1])])
    return _solve2(_blocks(a1, b1, d1), rhs)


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
