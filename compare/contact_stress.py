"""The exact Glasser–Goldhirsch contact stress of a static network of particles.

For particles ``i`` with contact forces ``f_ij`` (the force ON ``i`` exerted BY ``j``) and
branch vectors ``r_ij = r_i - r_j``, the coarse-grained contact stress is
(Goldenberg & Goldhirsch, eq. ``stress``; the kinetic term vanishes in statics)::

    sigma_ab(r) = -1/2 sum_{i != j} f_ij,a r_ij,b int_0^1 ds phi(r - r_i + s r_ij)

The point ``r_i - s r_ij`` runs along the segment from ``r_i`` to ``r_j``; each pair
appears twice with the same product, so a bond contributes once with the factor 1/2
dropped.  For a spring of tension ``T`` (tension positive) ``f_ij = -T r_ij/|r_ij|``
and the contribution is ``+T l n_a n_b <phi>_segment``: tension positive, as in
continuum mechanics.

Boundaries (MercuryCG's convention, Weinhart et al. 2012)
    A contact between particle ``i`` and a fixed boundary (floor, wall, a particle
    held in place) at contact point ``c`` is a segment from ``r_i`` to ``c`` carrying
    the force the boundary exerts on ``i``.  With it the stress field runs all the
    way to the boundary and the floor forces enter the stress at the floor.

The exact identity and external forces
    Differentiating under the integral, ``d/ds phi(r - r_i + s r_ij)`` is the
    directional derivative along the segment, so for every kernel

        ``div sigma (r) = sum_i (sum_j f_ij) phi(r - r_i) - sum_c F_c phi(r - c)``

    and with particle balance ``sum_j f_ij + F_i^boundary + F_i^ext = 0``:

        ``div sigma + b = 0``,  ``b(r) = sum_i F_i^ext phi(r - r_i) + sum_c F_c phi(r - c)``.

    External forces (the point load, gravity) are therefore NOT part of the contact
    stress: they act as a coarse-grained body force at the point of application
    (:func:`body_force`).  Consequently, along any line farther than the kernel cutoff
    from every loaded particle and every boundary contact, the stress flux equals
    exactly the total force on the side of the line: for a horizontal line at height
    ``z0`` between the floor and the load, ``int sigma_az(x, z0) dx = F_a`` (the
    applied load; tension-positive so ``sigma_zz`` integrates to ``F_z < 0``).  The
    integral must run over the whole line including the kernel's spill beyond the
    walls (the smeared field is nonzero up to one cutoff outside the network).
    ``load_at="surface"`` instead treats the point load as a contact at the top of the
    loaded particle (a segment from its centre to ``(x, z + r)``), so the load enters at
    the free surface where the continuum problem applies it.

Component order
    ``full=True`` gives ``(n, 2, 2)`` with ``[[sxx, sxz], [szx, szz]]``, first index the
    force component ``a``, second the branch component ``b``: ``sigma_xz`` is the flux of
    x-force through horizontal lines.  Central forces give a symmetric tensor; a
    tangential boundary force on a non-parallel branch (a no-slip floor pushing
    sideways on a segment that points straight down) does not, within a cutoff of
    that contact.  The ``(n, 3)`` form returns ``sxx, szz, sxz``.

The floor stress profile
    At the floor line ``z = 0`` the smeared stress is a convolution with a kernel half of
    which lies below the floor, so it reads about half the traction.  The coarse-grained
    *floor* stress (:func:`floor_stress`) is instead the floor forces per unit length,
    coarse-grained with the kernel's 1D marginal: ``sigma_zz(x) = sum_c f_c phi_1(x - x_c)``,
    what a pressure probe of size ``w`` reads; it integrates exactly to the total floor
    force and, as the seed notes, only floor forces enter it.

Cost
    Bonds longer than the kernel cutoff are split into exact sub-segments; each
    segment is paired only with evaluation points within ``cutoff + length/2`` of its
    midpoint (index ranges on a tensor grid, a k-d tree for scattered points), so the
    work is (number of segments) x (points per kernel support), in chunks of bounded
    memory.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy import special
from scipy.spatial import cKDTree

from core import checks
from micro.response import LoadResponse

from .kernels import Kernel, kernel as make_kernel

#: Pairs (segment, point) evaluated per chunk: small enough for the working arrays
#: (about 25 of this length) to stay in cache, large enough to amortise the calls.
CHUNK_PAIRS = 300_000
#: At most this many pieces per segment: splitting only narrows the search radius (the chord
#: integral is exact for any length), so for a kernel much narrower than a bond the pieces
#: may be longer than its cutoff instead of multiplying without bound (a width of 1e-9 d
#: would otherwise ask for 1e9 pieces per bond).
MAX_PIECES = 16
#: Largest coordinate magnitude of points and particles (length): the neighbour search
#: squares distances, which overflow beyond about 1e154.
MAX_COORDINATE = 1e100
#: Most points of :func:`stress_line` (10^7 points of (2, 2) stress are 320 MB).
MAX_LINE_POINTS = 10**7


# ---------------------------------------------------------------------------- contacts
@dataclass(frozen=True)
class Contacts:
    """Force-carrying segments: bonds between particles and contacts with boundaries.

    Attributes
    ----------
    start : (K, 2) float64
        ``r_i``, the particle on which ``force`` acts.
    end : (K, 2) float64
        ``r_j`` (the other particle) or the contact point on a boundary.
    force : (K, 2) float64
        ``f_ij``, the force exerted ON the particle at ``start`` BY ``j`` / the boundary.
    """

    start: np.ndarray
    end: np.ndarray
    force: np.ndarray

    def __post_init__(self):
        s = checks.finite_array("start", self.start, shape=(None, 2))
        e = checks.finite_array("end", self.end, shape=(s.shape[0], 2))
        f = checks.finite_array("force", self.force, shape=(s.shape[0], 2))
        object.__setattr__(self, "start", s)
        object.__setattr__(self, "end", e)
        object.__setattr__(self, "force", f)

    def __len__(self):
        return self.start.shape[0]

    @classmethod
    def from_bonds(cls, positions, bonds, tension) -> "Contacts":
        """Central bonds of tension ``tension`` (positive = pulling the ends together).

        positions (N, 2), bonds (B, 2) int, tension (B,).
        """
        positions = checks.finite_array("positions", positions, shape=(None, 2), limit=MAX_COORDINATE)
        bonds = np.asarray(bonds)
        if bonds.ndim != 2 or bonds.shape[1] != 2 or not np.issubdtype(bonds.dtype, np.integer):
            raise ValueError(f"bonds must be an integer array of shape (B, 2), got {bonds.shape} {bonds.dtype}")
        if bonds.size and (bonds.min() < 0 or bonds.max() >= positions.shape[0]):
            raise ValueError(f"bonds must index positions (0..{positions.shape[0] - 1})")
        tension = checks.finite_array("tension (bond forces)", tension, shape=(bonds.shape[0],))
        a, b = positions[bonds[:, 0]], positions[bonds[:, 1]]
        d = b - a
        ell = np.hypot(d[:, 0], d[:, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            n = np.where(ell[:, None] > 0, d / np.where(ell > 0, ell, 1.0)[:, None], 0.0)
        # force on the first particle: a tensile bond pulls it towards the second
        return cls(a, b, tension[:, None] * n)

    @classmethod
    def concatenate(cls, parts) -> "Contacts":
        parts = [p for p in parts if p is not None]
        return cls(
            np.concatenate([p.start for p in parts]),
            np.concatenate([p.end for p in parts]),
            np.concatenate([p.force for p in parts]),
        )

    def tensor(self) -> np.ndarray:
        """``W_ab = -f_a (start - end)_b`` per segment, (K, 2, 2): the segment's stress
        times area when the kernel is uniform over it."""
        return -self.force[:, :, None] * (self.start - self.end)[:, None, :]


# ---------------------------------------------------------------------------- engine
class _Segments:
    """Segments prepared for evaluation: zero-length ones dropped (zero branch), long
    ones split into equal pieces no longer than ``max_len``, at most ``MAX_PIECES`` of them
    (exact: the line integral is additive and every piece carries the same ``f (x) t``)."""

    def __init__(self, contacts: Contacts, max_len: float):
        a, b, f = contacts.start, contacts.end, contacts.force
        d = b - a
        ell = np.hypot(d[:, 0], d[:, 1])
        keep = (ell > 0) & np.any(f != 0, axis=1)
        a, d, f, ell = a[keep], d[keep], f[keep], ell[keep]
        t = d / ell[:, None]
        npieces = np.clip(np.ceil(ell / max_len), 1, MAX_PIECES).astype(np.int64)
        if np.any(npieces > 1):
            idx = np.repeat(np.arange(len(ell)), npieces)
            first = np.cumsum(npieces) - npieces
            j = np.arange(idx.size) - first[idx]
            frac = j / npieces[idx]
            a = a[idx] + frac[:, None] * d[idx]
            ell = ell[idx] / npieces[idx]
            t, f = t[idx], f[idx]
        self.ax, self.az = np.ascontiguousarray(a[:, 0]), np.ascontiguousarray(a[:, 1])
        self.tx, self.tz = np.ascontiguousarray(t[:, 0]), np.ascontiguousarray(t[:, 1])
        self.ell = ell
        # W/l = f (x) t: per-unit-chord weight, components xx, xz, zx, zz
        self.wl = np.stack([f[:, 0] * t[:, 0], f[:, 0] * t[:, 1], f[:, 1] * t[:, 0], f[:, 1] * t[:, 1]], axis=1)
        self.n = len(ell)

    def bbox(self):
        bx, bz = self.ax + self.ell * self.tx, self.az + self.ell * self.tz
        return np.minimum(self.ax, bx), np.maximum(self.ax, bx), np.minimum(self.az, bz), np.maximum(self.az, bz)

    def midpoints(self):
        return np.column_stack([self.ax + 0.5 * self.ell * self.tx, self.az + 0.5 * self.ell * self.tz])


def _chord_values(ker: Kernel, ax, az, tx, tz, ell, px, pz):
    """Chord integrals ``l * int_0^1 phi(p - a - s l t) ds`` for pairs given
    per-pair segment data (start ``a``, unit direction ``t``, length ``l``) and points."""
    dx = px - ax
    dz = pz - az
    u0 = dx * tx
    u0 += dz * tz
    q = dx * tz
    q -= dz * tx
    q2 = np.square(q, out=q)
    m = ker.half_chord(q2)
    B = np.minimum(u0, m)
    u0 -= ell
    A = np.maximum(u0, -m, out=u0)
    np.minimum(A, B, out=A)
    return ker.chord(A, B, q2)


def _pair_values(ker: Kernel, seg: _Segments, k, px, pz):
    return _chord_values(ker, seg.ax[k], seg.az[k], seg.tx[k], seg.tz[k], seg.ell[k], px, pz)


def _chunks(counts, limit):
    """Split consecutive segments into runs of at most ``limit`` pairs (at least one segment)."""
    cum = np.cumsum(counts)
    bounds = [0]
    while bounds[-1] < len(counts):
        start = bounds[-1]
        base = cum[start - 1] if start > 0 else 0
        stop = int(np.searchsorted(cum, base + limit, side="right"))
        bounds.append(max(stop, start + 1))
    return bounds


def _run(tasks, fn, shape, workers):
    """Run ``fn(task) -> array`` over tasks in ``workers`` threads, summing results
    (numpy and scipy release the GIL inside these kernels)."""
    workers = _workers(workers)
    if workers == 1 or len(tasks) < 2:
        out = np.zeros(shape)
        for t in tasks:
            out += fn(t)
        return out

    def run_slice(ts):
        acc = np.zeros(shape)
        for t in ts:
            acc += fn(t)
        return acc

    with ThreadPoolExecutor(max_workers=workers) as pool:
        parts = list(pool.map(run_slice, [tasks[i::workers] for i in range(workers)]))
    return sum(parts[1:], parts[0])


def _workers(workers):
    if workers is None:
        return max(1, min(4, os.cpu_count() or 1))
    return checks.integer("workers", workers, low=1)


def _grid_stress(seg: _Segments, ker: Kernel, x, z, workers=None):
    """Stress on a tensor grid.  Each segment meets the grid points in an index box
    ``cz x cx`` (its support's bounding box); segments are grouped by box shape so a
    group's pairs form a regular ``(n, cz, cx)`` array and every per-segment and
    per-row/column quantity enters by broadcasting, without materialised repeats."""
    nx, nz = len(x), len(z)
    if seg.n == 0:
        return np.zeros((nx * nz, 4))
    c = ker.cutoff
    xmin, xmax, zmin, zmax = seg.bbox()
    ilo = np.searchsorted(x, xmin - c, side="left")
    cx = np.searchsorted(x, xmax + c, side="right") - ilo
    jlo = np.searchsorted(z, zmin - c, side="left")
    cz = np.searchsorted(z, zmax + c, side="right") - jlo
    active = np.flatnonzero((cx > 0) & (cz > 0))
    shape_key = cx[active].astype(np.int64) * (nz + 1) + cz[active]
    order = np.argsort(shape_key, kind="stable")
    active, shape_key = active[order], shape_key[order]
    starts = np.flatnonzero(np.r_[True, shape_key[1:] != shape_key[:-1]])
    stops = np.r_[starts[1:], len(active)]
    tasks = []
    for a, b in zip(starts, stops):
        gx, gz = int(cx[active[a]]), int(cz[active[a]])
        step = max(1, CHUNK_PAIRS // (gx * gz))
        tasks += [(active[i : min(i + step, b)], gx, gz) for i in range(a, b, step)]

    gauss = ker.name == "gaussian"
    if gauss:
        # lengths in units of w; the kernel's constant folded into the weights
        iw = 1.0 / ker.width
        xs, zs = x * iw, z * iw
        at = (seg.ax * seg.tx + seg.az * seg.tz) * iw
        ac = (seg.ax * seg.tz - seg.az * seg.tx) * iw
        ells = seg.ell * iw
        c2 = (ker.cutoff * iw) ** 2
        wfac = seg.wl * (ker.norm * 0.5 * math.sqrt(math.pi) * ker.width)
    else:
        xs, zs = x, z

    def chunk(task):
        ks, gx, gz = task
        n = len(ks)
        ox = np.arange(gx)
        oz = np.arange(gz)
        X = xs[ilo[ks][:, None] + ox]  # (n, cx)
        Z = zs[jlo[ks][:, None] + oz]  # (n, cz)
        tx, tz = seg.tx[ks][:, None], seg.tz[ks][:, None]
        if gauss:
            # u0 = (p - a).t, q = (p - a) x t, both separable in (x, z)
            u0 = (X * tx)[:, None, :] + (Z * tz - at[ks][:, None])[:, :, None]
            q2 = (X * tz)[:, None, :] - (Z * tx + ac[ks][:, None])[:, :, None]
            np.square(q2, out=q2)
            m = np.subtract(c2, q2)
            np.maximum(m, 0.0, out=m)
            np.sqrt(m, out=m)
            B = np.minimum(u0, m)
            # A = max(u0 - l, -m) = -min(l - u0, m): no negation pass
            np.subtract(ells[ks][:, None, None], u0, out=u0)
            nA = np.minimum(u0, m, out=u0)
            val = special.erf(B, out=B)
            val += special.erf(nA, out=nA)
            np.maximum(val, 0.0, out=val)  # an empty chord has A > B
            np.negative(q2, out=q2)
            val *= np.exp(q2, out=q2)
            W = wfac[ks]
        else:
            ax, az = seg.ax[ks][:, None, None], seg.az[ks][:, None, None]
            px = np.broadcast_to(X[:, None, :], (n, gz, gx))
            pz = np.broadcast_to(Z[:, :, None], (n, gz, gx))
            val = _chord_values(ker, ax, az, tx[:, :, None], tz[:, :, None], seg.ell[ks][:, None, None], px, pz)
            W = seg.wl[ks]
        it = np.int32 if nx * nz < 2**31 and n * gx * gz < 2**31 else np.int64  # scipy's own choice
        p = (jlo[ks] * nx + ilo[ks]).astype(it)[:, None, None] + (oz * nx).astype(it)[None, :, None] + ox.astype(it)
        indptr = np.arange(n + 1, dtype=it) * it(gx * gz)
        # scatter-add through a (segments x points) CSR matrix: no sorting
        M = sp.csr_matrix((val.ravel(), p.ravel(), indptr), shape=(n, nx * nz))
        return M.T @ W

    return _run(tasks, chunk, (nx * nz, 4), workers)


def _points_stress(seg: _Segments, ker: Kernel, points, workers=None):
    npts = points.shape[0]
    if seg.n == 0 or npts == 0:
        return np.zeros((npts, 4))
    tree = cKDTree(points)
    radius = ker.cutoff + 0.5 * float(seg.ell.max()) * (1 + 1e-12) + 1e-12
    mid = seg.midpoints()
    # segments per chunk from the mean number of points per support area
    area = (points.max(0) - points.min(0) + 2 * radius).prod()
    per_seg = max(1.0, npts * math.pi * radius**2 / max(area, 1e-300))
    step = max(1, int(CHUNK_PAIRS / per_seg))

    def chunk(s0):
        sub = cKDTree(mid[s0 : s0 + step])
        pairs = sub.sparse_distance_matrix(tree, radius, output_type="ndarray")
        if pairs.size == 0:
            return 0.0
        k = pairs["i"].astype(np.int64)
        p = pairs["j"].astype(np.int64)
        val = _pair_values(ker, seg, k + s0, points[p, 0], points[p, 1])
        M = sp.coo_matrix((val, (k, p)), shape=(min(step, seg.n - s0), npts))
        return M.T @ seg.wl[s0 : s0 + step]

    return _run(list(range(0, seg.n, step)), chunk, (npts, 4), workers)


def as_kernel(kernel, width, cutoff) -> Kernel:
    if isinstance(kernel, Kernel):
        return kernel
    if not isinstance(kernel, str):
        raise ValueError(f"kernel must be one of 'gaussian', 'lucy', 'heaviside'; got {kernel!r}")
    return make_kernel(kernel, width, cutoff)


def _finish(out4, full, shape):
    if full:
        return out4.reshape(shape + (2, 2))
    return out4[:, [0, 3, 1]].reshape(shape + (3,))


# ---------------------------------------------------------------------------- array API
def stress(points, contacts: Contacts, width=1.0, kernel="gaussian", *, cutoff=None, full=False,
           workers=None) -> np.ndarray:
    """Coarse-grained contact stress at scattered points.

    Parameters
    ----------
    points : (n, 2) array
        Evaluation points ``(x, z)`` (any position: no domain check here).
    contacts : Contacts
        The force-carrying segments (bonds and boundary contacts).
    width : float
        Kernel RMS radius (length), > 0.
    kernel : {"gaussian", "lucy", "heaviside"} or Kernel
    cutoff : float, optional
        Gaussian truncation in widths (default 3).
    full : bool
        Return the full ``(n, 2, 2)`` tensor instead of ``(n, 3)`` ``sxx, szz, sxz``.
    workers : int, optional
        Threads (default: the number of cores, at most 4).  The result does not
        depend on it beyond summation order (round-off).

    Returns
    -------
    ndarray, force per length (2D stress), tension positive.
    """
    ker = as_kernel(kernel, width, cutoff)
    points = checks.finite_array("points", points, shape=(None, 2), limit=MAX_COORDINATE)
    checks.instance("contacts", contacts, Contacts, "a compare.Contacts (compare.contact_stress.contacts(sol))")
    checks.boolean("full", full)
    seg = _Segments(contacts, max_len=ker.cutoff)
    return _finish(_points_stress(seg, ker, points, workers), full, (points.shape[0],))


def stress_grid(x, z, contacts: Contacts, width=1.0, kernel="gaussian", *, cutoff=None, full=False,
                workers=None) -> np.ndarray:
    """Coarse-grained contact stress on the tensor grid ``x`` (nx,) by ``z`` (nz,)
    (each strictly increasing, spacing arbitrary).  Returns ``(nz, nx, 3)`` (or
    ``(nz, nx, 2, 2)`` with ``full``); row ``j`` is height ``z[j]``."""
    ker = as_kernel(kernel, width, cutoff)
    x = _increasing("x", x)
    z = _increasing("z", z)
    checks.instance("contacts", contacts, Contacts, "a compare.Contacts (compare.contact_stress.contacts(sol))")
    checks.boolean("full", full)
    seg = _Segments(contacts, max_len=ker.cutoff)
    return _finish(_grid_stress(seg, ker, x, z, workers), full, (len(z), len(x)))


def stress_line(start, end, n, contacts: Contacts, width=1.0, kernel="gaussian", *, cutoff=None, full=False):
    """Stress at ``n`` equally spaced points from ``start`` to ``end`` (inclusive).
    Returns ``(points (n, 2), stress (n, 3))``."""
    start = checks.finite_array("start", start, shape=(2,))
    end = checks.finite_array("end", end, shape=(2,))
    n = checks.integer("n", n, low=1, high=MAX_LINE_POINTS)
    s = np.linspace(0.0, 1.0, n)
    pts = start[None, :] + s[:, None] * (end - start)[None, :]
    return pts, stress(pts, contacts, width, kernel, cutoff=cutoff, full=full)


def body_force(points, positions, forces, width=1.0, kernel="gaussian", *, cutoff=None) -> np.ndarray:
    """Coarse-grained density ``b(r) = sum_i F_i phi(r - r_i)`` of point forces
    ``forces`` (N, 2) applied at ``positions`` (N, 2); (n, 2), force per area.
    With it ``div sigma + b = 0`` exactly (see the module docstring)."""
    ker = as_kernel(kernel, width, cutoff)
    points = checks.finite_array("points", points, shape=(None, 2), limit=MAX_COORDINATE)
    positions = checks.finite_array("positions", positions, shape=(None, 2), limit=MAX_COORDINATE)
    forces = checks.finite_array("forces", forces, shape=(positions.shape[0], 2))
    nz = np.any(forces != 0, axis=1)
    positions, forces = positions[nz], forces[nz]
    out = np.zeros((points.shape[0], 2))
    if positions.shape[0] == 0 or points.shape[0] == 0:
        return out
    pairs = cKDTree(positions).sparse_distance_matrix(cKDTree(points), ker.cutoff, output_type="ndarray")
    i, j = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    phi = ker(np.hypot(*(points[j] - positions[i]).T))
    for c in range(2):
        out[:, c] = np.bincount(j, weights=phi * forces[i, c], minlength=points.shape[0])
    return out


def traction(x, contact_x, contact_force, width=1.0, kernel="gaussian", *, cutoff=None) -> np.ndarray:
    """Point forces on a line coarse-grained into a force per unit length with the
    kernel's 1D marginal: ``t(x) = sum_c F_c phi_1(x - x_c)``.

    contact_x (M,), contact_force (M,) or (M, k); returns (n,) or (n, k).
    """
    ker = as_kernel(kernel, width, cutoff)
    x = checks.finite_array("x", x, shape=(None,), limit=MAX_COORDINATE)
    cx = checks.finite_array("contact_x", contact_x, shape=(None,), limit=MAX_COORDINATE)
    F = checks.finite_array("contact_force", contact_force)
    if F.shape[0] != cx.shape[0]:
        raise ValueError(f"contact_force must have {cx.shape[0]} rows, got {F.shape[0]}")
    pairs = cKDTree(cx[:, None]).sparse_distance_matrix(cKDTree(x[:, None]), ker.cutoff, output_type="ndarray")
    i, j = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    phi = ker.marginal(x[j] - cx[i])
    # float64 even when no contact is within reach (bincount of no pairs returns int zeros)
    if F.ndim == 1:
        return np.bincount(j, weights=phi * F[i], minlength=x.size).astype(np.float64)
    return np.stack([np.bincount(j, weights=phi * F[i, c], minlength=x.size) for c in range(F.shape[1])],
                    axis=1).astype(np.float64)


def _increasing(name, v):
    v = checks.finite_array(name, v, shape=(None,), limit=MAX_COORDINATE)
    if v.size == 0 or np.any(np.diff(v) <= 0):
        raise ValueError(f"{name} must be a non-empty, strictly increasing 1D array")
    return v


# ---------------------------------------------------------------------------- micro solutions
LOAD_AT = ("centre", "surface")


def contacts(sol, load_at="centre") -> Contacts:
    """The force-carrying segments of a micro solution.

    If the solution offers ``sol.contact_segments()`` returning ``(start (M, 2),
    vector (M, 2), force (M, 2))`` -- half-segments from a particle centre to the
    contact point with the full (normal + tangential) force on that particle, the
    floor and wall contacts included (as frictional packings do) -- those are the
    contacts (both halves of a particle contact together carry ``-f_ij (x) r_ij``, the
    bond's term).  Otherwise every bond of ``sol.network`` (reference positions) with
    its central force ``sol.bond_forces``, and then every boundary contact
    (``sol.boundary_contacts()``: a segment from the particle centre to the contact
    point).  ``load_at="surface"`` adds the external point forces as
    contacts at the top of their particles (see the module docstring); ``"centre"``
    (default, the literal formula) leaves them as body forces."""
    checks.choice("load_at", load_at, LOAD_AT)
    halves = getattr(sol, "contact_segments", None)
    if callable(halves):
        start, vector, force = (np.asarray(a, dtype=np.float64) for a in halves())
        start = checks.finite_array("contact_segments start", start, shape=(None, 2))
        vector = checks.finite_array("contact_segments vector", vector, shape=(start.shape[0], 2))
        parts = [Contacts(start, start + vector, force)]
        net = getattr(sol, "network", None)
        pos = None if net is None else np.asarray(net.positions, dtype=np.float64)
        bc = None  # the wall contacts are among the segments already
    else:
        net, tension = _network_and_forces(sol)
        pos = np.asarray(net.positions, dtype=np.float64)
        parts = [Contacts.from_bonds(pos, np.asarray(net.bonds), tension)]
        bc = getattr(sol, "boundary_contacts", None)
    if callable(bc) and pos is not None:
        particle, point, force = bc()
        particle = np.asarray(particle, dtype=np.int64)
        if particle.size:
            parts.append(Contacts(pos[particle], np.asarray(point, float), np.asarray(force, float)))
    if load_at == "surface" and pos is not None:
        ext = np.asarray(getattr(sol, "external_forces", np.zeros_like(pos)), dtype=np.float64)
        loaded = np.flatnonzero(np.any(ext != 0, axis=1))
        if loaded.size:
            r = np.broadcast_to(np.asarray(net.radius, dtype=np.float64), (pos.shape[0],))[loaded]
            top = pos[loaded] + np.column_stack([np.zeros_like(r), r])
            parts.append(Contacts(pos[loaded], top, ext[loaded]))
    return Contacts.concatenate(parts)


def domain(sol):
    """``(xmin, xmax, zmin, zmax)`` of the network's particles (centres +- radius)."""
    net, _ = _network_and_forces(sol)
    pos = np.asarray(net.positions, dtype=np.float64)
    r = np.broadcast_to(np.asarray(net.radius, dtype=np.float64), (pos.shape[0],))
    return ((pos[:, 0] - r).min(), (pos[:, 0] + r).max(), (pos[:, 1] - r).min(), (pos[:, 1] + r).max())


def _network_and_forces(sol):
    net = getattr(sol, "network", None)
    tension = getattr(sol, "bond_forces", None)
    if net is None or tension is None:
        raise ValueError(
            f"sol must be a micro solution (from micro.solve or micro.compress), got {type(sol).__name__}: "
            "it carries no forces: coarse_grain needs a micro solution with "
            "sol.network and sol.bond_forces (from micro.solve or micro.compress)"
        )
    tension = np.asarray(tension, dtype=np.float64)
    nb = np.asarray(net.bonds).shape[0]
    if tension.shape != (nb,) or not np.all(np.isfinite(tension)):
        raise ValueError(
            f"the solution's bond_forces must be {nb} finite values (one per bond), got shape {tension.shape}"
        )
    return net, tension


def coarse_grain(sol, points, width=1.0, kernel="gaussian", *, cutoff=None, load_at="centre", full=False):
    """Coarse-grained stress of a micro solution at any points.

    Parameters
    ----------
    sol : micro solution
        Needs ``sol.contact_segments()`` or ``sol.network`` (positions, bonds, radius)
        with ``sol.bond_forces``, and, for the boundary contacts,
        ``sol.boundary_contacts()`` (see :func:`contacts`).
    points : (n, 2) array
        ``(x, z)`` anywhere, in the network's frame (``x`` from the loaded particle,
        floor at ``z = 0``); the field is defined everywhere and vanishes farther than
        the kernel cutoff from every contact segment.
    width : float
        Kernel RMS radius in particle diameters, > 0 (Gaussian:
        ``phi = exp(-(r/w)**2)/(pi w**2)``).
    kernel : {"gaussian", "lucy", "heaviside"}
    cutoff, load_at, full : see :func:`stress`, :func:`contacts`.

    Returns
    -------
    (n, 3) ``sxx, szz, sxz`` (tension positive), or (n, 2, 2) with ``full``.
    """
    ker = as_kernel(kernel, width, cutoff)
    points = checks.finite_array("points", points, shape=(None, 2), limit=MAX_COORDINATE)
    return stress(points, contacts(sol, load_at), kernel=ker, full=full)


def coarse_grain_grid(sol, x, z, width=1.0, kernel="gaussian", *, cutoff=None, load_at="centre", full=False):
    """:func:`coarse_grain` on the tensor grid ``x`` by ``z``: ``(nz, nx, 3)``."""
    ker = as_kernel(kernel, width, cutoff)
    x = _increasing("x", x)
    z = _increasing("z", z)
    return stress_grid(x, z, contacts(sol, load_at), kernel=ker, full=full)


def coarse_grain_rotation(sol, points, width=1.0, kernel="gaussian", *, cutoff=None) -> np.ndarray:
    """The particles' rotations coarse-grained: the mass-weighted kernel mean

        ``phi(r) = sum_p m_p theta_p k(r - r_p) / sum_p m_p k(r - r_p)``

    (``m_p`` proportional to the disk area ``R_p**2``; rad, counter-clockwise in ``(x, z)``,
    the sign of :attr:`micro` solutions' ``rotations``), the microrotation field a Cosserat
    continuum's ``phi`` is compared with.  ``points`` (n, 2) in the network's frame; NaN
    where no particle lies within the kernel's reach.  (n,)."""
    ker = as_kernel(kernel, width, cutoff)
    if getattr(sol, "network", None) is None:
        _network_and_forces(sol)  # the error naming what a micro solution carries
    # the rotations are per disk: no contact forces needed (a rearranged state's response,
    # micro.RearrangedResponse, has none per contact)
    net = sol.network
    theta = getattr(sol, "rotations", None)
    if theta is None:
        raise ValueError("coarse_grain_rotation needs a packing's solution (sol.rotations, from micro.solve)")
    points = checks.finite_array("points", points, shape=(None, 2), limit=MAX_COORDINATE)
    pos = np.asarray(net.positions, dtype=np.float64)
    theta = checks.finite_array("rotations", theta, shape=(pos.shape[0],))
    mass = np.broadcast_to(np.asarray(net.radius, dtype=np.float64), (pos.shape[0],)) ** 2
    out = np.full(points.shape[0], np.nan)
    if points.shape[0] == 0:
        return out
    pairs = cKDTree(pos).sparse_distance_matrix(cKDTree(points), ker.cutoff, output_type="ndarray")
    i, j = pairs["i"].astype(np.int64), pairs["j"].astype(np.int64)
    w = ker(np.hypot(*(points[j] - pos[i]).T)) * mass[i]
    num = np.bincount(j, weights=w * theta[i], minlength=points.shape[0])
    den = np.bincount(j, weights=w, minlength=points.shape[0])
    has = den > 0
    out[has] = num[has] / den[has]
    return out


def floor_stress(sol, x, width=1.0, kernel="gaussian", *, cutoff=None) -> np.ndarray:
    """Coarse-grained floor stress ``sigma_zz(x, 0)`` (n,): the floor forces per unit
    length smeared with the kernel's 1D marginal (see the module docstring).
    ``x`` measured from the loaded particle; negative = the slab presses on the floor.

    A load response (:func:`micro.load_response`) gets its two states' difference: the
    smearing is linear in the floor forces, so that is the smeared increment where the
    states share their floor contacts, and for a state the engine rearranged
    (:class:`micro.RearrangedResponse`, whose floor contacts moved) the field itself less
    the rest's, not a smearing of its forces gathered on the rest's floor cells."""
    ker = as_kernel(kernel, width, cutoff)
    if isinstance(sol, LoadResponse):
        return floor_stress(sol.loaded, x, kernel=ker) - floor_stress(sol.rest, x, kernel=ker)
    if not callable(getattr(sol, "contact_segments", None)):
        _network_and_forces(sol)
    if not callable(getattr(sol, "floor_forces", None)):
        raise ValueError("floor_stress needs a micro solution with sol.floor_forces() (from micro.solve)")
    xf, fz = sol.floor_forces()
    return traction(x, np.asarray(xf, float), np.asarray(fz, float), kernel=ker)
