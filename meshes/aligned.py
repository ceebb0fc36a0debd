"""Slab meshes aligned with the directions of a triangular lattice (no gmsh).

The slab ``-L/2 <= x <= L/2``, ``0 <= z <= h`` is cut into ``rows`` horizontal strips of
height ``h / rows``; each row line carries nodes spaced ``s = 2 h / (sqrt(3) rows)`` apart,
offset by ``s/2`` from row to row, the top row through ``x = 0`` (so the load point ``(0, h)``
is a node), and each strip is triangulated by joining its two rows in order of ``x``: away
from the walls every triangle is equilateral, with edges at 0 and +-60 degrees, the
directions of the lattice's bond families.  The vertical walls cut the rows: every row gets a
node on each wall, the row nodes closer than ``WALL_GAP * s`` to a wall are dropped, and the
strip's end is closed by the triangles between the wall and the first row nodes (so the floor,
the top and the walls are mesh lines and the triangles cover the slab exactly).

Grading towards the load: ``levels`` rounds of red refinement (each triangle split into four
similar ones by joining its edge midpoints, which keeps every edge direction), round ``l``
splitting every triangle of size ``s / 2**(l-1)`` that comes within ``radius * 2**-(l-1)``
of the load point.  The refinement is kept conforming: a triangle two of whose edges carry a
midpoint, or one of whose edges' halves does (a neighbour two rounds finer), is split as well,
until no such triangle is left; at the end each triangle with one midpoint on an edge is
bisected from the opposite vertex (green closure; only these closure triangles have edges off
the lattice directions).  Everything is vectorised over triangles; the loops run over rows,
rounds and closure sweeps.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from core import checks

from .slab_mesh import BOUNDARIES, SlabMesh

#: row nodes closer than this many spacings to a wall are dropped (no sliver triangles)
WALL_GAP = 0.3
ROW = math.sqrt(3.0) / 2.0
#: refuse meshes above this many triangles (before building them)
MAX_ELEMENTS = 4_000_000


@dataclass(frozen=True)
class AlignedSpec:
    """Parameters of a lattice-aligned slab mesh (:func:`aligned_mesh`).

    Parameters
    ----------
    width, height : float
        Slab ``L`` and ``h`` (> 0).
    rows : int
        Number of horizontal strips of the coarse mesh (1 to 2000): its edge length is
        ``s = 2 h / (sqrt(3) rows)``.
    levels : int
        Rounds of red refinement towards the load (0 to 12): the triangles at the load have
        edge ``s / 2**levels``.
    radius : float
        Round ``l`` refines every triangle within ``radius / 2**(l-1)`` of the load point
        (same unit as ``h``; > 0; ignored when ``levels = 0``).
    """

    width: float
    height: float
    rows: int
    levels: int = 0
    radius: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "width", checks.real("width", self.width, low=1e-100, high=1e100))
        object.__setattr__(self, "height", checks.real("height", self.height, low=1e-100, high=1e100))
        object.__setattr__(self, "rows", checks.integer("rows", self.rows, low=1, high=2000))
        object.__setattr__(self, "levels", checks.integer("levels", self.levels, low=0, high=12))
        object.__setattr__(self, "radius", checks.real("radius", self.radius, low=1e-100, high=1e100))
        if self.width < 2 * self.spacing:
            raise ValueError(f"rows must give a spacing s = 2 h / (sqrt 3 rows) <= width / 2, got rows={self.rows} "
                             f"(s = {self.spacing:.3g}) for width {self.width:g}")
        est = self.estimated_elements()
        if est > MAX_ELEMENTS:
            raise ValueError(f"the aligned mesh would have about {est:.3g} triangles (> {MAX_ELEMENTS:g}): "
                             "lower rows, levels or radius")

    @property
    def spacing(self) -> float:
        """Edge length ``s`` of the coarse mesh."""
        return self.height / (self.rows * ROW)

    @property
    def h_min(self) -> float:
        """Edge length at the load."""
        return self.spacing / 2**self.levels

    def estimated_elements(self) -> float:
        """Triangles of the coarse mesh plus, per round, those of the refined half disc."""
        s = self.spacing
        n = 2 * self.width / s * self.rows
        for lev in range(1, self.levels + 1):
            r = min(self.radius / 2 ** (lev - 1), math.hypot(self.width / 2, self.height))
            a = min(0.5 * math.pi * (r + s / 2 ** (lev - 1)) ** 2, self.width * self.height)
            n += 3 * a / (ROW / 2 * (s / 2**lev) ** 2)
        return n


def aligned_mesh(spec: AlignedSpec) -> SlabMesh:
    """The lattice-aligned mesh of ``spec`` as a :class:`~meshes.SlabMesh` (groups ``floor``,
    ``top``, ``left``, ``right``; region 0 everywhere; ``load_node`` at ``(0, h)``;
    ``spec`` is the :class:`AlignedSpec`)."""
    if not isinstance(spec, AlignedSpec):
        # ValueError, as every refusal of bad input in the project (slab_mesh too)
        raise ValueError(f"spec must be a meshes.AlignedSpec, got {type(spec).__name__}")  # noqa: TRY004
    t0 = time.perf_counter()
    p, t = _coarse(spec)
    p, t = _refine_towards_load(p, t, spec)
    t = _ccw(p, t)
    L2, h = spec.width / 2, spec.height
    bnd = _boundaries(p, t, L2, h)
    load = np.flatnonzero((np.abs(p[:, 0]) <= 1e-12 * spec.width) & (np.abs(p[:, 1] - h) <= 1e-12 * h))
    if len(load) != 1:  # pragma: no cover - the top row runs through x = 0
        raise RuntimeError("the load point (0, h) is not a mesh node")
    region = np.zeros(len(t), dtype=np.int64)
    for arr in [p, t, region, *bnd.values()]:
        arr.flags.writeable = False
    return SlabMesh(points=p, triangles=t, region=region, boundaries=bnd, load_node=int(load[0]), spec=spec,
                    seconds=time.perf_counter() - t0)


def _row_nodes(spec: AlignedSpec, j: int) -> np.ndarray:
    """x of the nodes of row ``j`` (0 the floor), the wall nodes included, increasing and
    exactly symmetric about ``x = 0``."""
    s, L2 = spec.spacing, spec.width / 2
    off = 0.5 * s * ((spec.rows - j) % 2)
    xp = off + np.arange(math.ceil(L2 / s) + 2) * s
    xp = xp[(xp > 0) & (xp < L2 - WALL_GAP * s)]
    mid = [0.0] if off == 0 else []
    return np.concatenate([[-L2], -xp[::-1], mid, xp, [L2]])


def _coarse(spec: AlignedSpec):
    """Nodes (n, 2) and triangles (m, 3) of the coarse aligned mesh."""
    n = spec.rows
    xs = [_row_nodes(spec, j) for j in range(n + 1)]
    start = np.concatenate([[0], np.cumsum([len(x) for x in xs])])
    p = np.concatenate([np.stack([x, np.full(len(x), spec.height * j / n)], axis=1) for j, x in enumerate(xs)])
    tris = []
    for j in range(n):
        xb, xt = xs[j], xs[j + 1]
        ib, it = start[j] + np.arange(len(xb)), start[j + 1] + np.arange(len(xt))
        # the strip's zipper: after the wall edge (ib[0], it[0]), every further node, in order
        # of x (bottom first on a tie), makes a triangle with the latest node of the other row
        xa = np.concatenate([xb[1:], xt[1:]])
        bottom = np.concatenate([np.ones(len(xb) - 1, bool), np.zeros(len(xt) - 1, bool)])
        node = np.concatenate([ib[1:], it[1:]])
        order = np.lexsort((~bottom, xa))
        node, bottom = node[order], bottom[order]
        pos = np.arange(len(node))
        last_b = np.maximum.accumulate(np.where(bottom, pos, -1))
        last_t = np.maximum.accumulate(np.where(~bottom, pos, -1))
        # the latest node of each row strictly before this one (the wall nodes before any)
        prev_b = np.concatenate([[-1], last_b[:-1]])
        prev_t = np.concatenate([[-1], last_t[:-1]])
        nb = np.where(prev_b >= 0, node[np.maximum(prev_b, 0)], ib[0])
        nt = np.where(prev_t >= 0, node[np.maximum(prev_t, 0)], it[0])
        tris.append(np.where(bottom[:, None], np.stack([nb, node, nt], axis=1), np.stack([nt, nb, node], axis=1)))
    t = np.concatenate(tris)
    # the zipper runs from left to right, so the wall ends differ: keep the left half (and the
    # triangles symmetric about x = 0) and mirror it, for a mesh exactly symmetric about x = 0
    mirror = np.concatenate([start[j] + np.arange(len(x))[::-1] for j, x in enumerate(xs)])
    cx = p[t, 0].sum(axis=1)
    left, middle = cx < -1e-9 * spec.spacing, np.abs(cx) <= 1e-9 * spec.spacing
    return p, np.concatenate([t[left], t[middle], mirror[t[left]]])


def _ccw(p, t):
    a, b, c = (p[t[:, i]] for i in range(3))
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    t = t.copy()
    t[cross < 0] = t[cross < 0][:, [0, 2, 1]]
    return t


class _Midpoints:
    """Edge midpoints created so far: sorted int64 keys ``a * K + b`` (a < b) -> node index."""

    K = 1 << 31

    def __init__(self):
        self.keys = np.zeros(0, dtype=np.int64)
        self.nodes = np.zeros(0, dtype=np.int64)

    def key(self, a, b):
        return np.minimum(a, b).astype(np.int64) * self.K + np.maximum(a, b)

    def find(self, a, b):
        """Midpoint node of each edge ``(a, b)``, -1 where there is none."""
        k = self.key(a, b)
        i = np.searchsorted(self.keys, k)
        i = np.minimum(i, len(self.keys) - 1)
        hit = (len(self.keys) > 0) & (self.keys[i] == k) if len(self.keys) else np.zeros(k.shape, bool)
        return np.where(hit, self.nodes[i] if len(self.keys) else -1, -1)

    def add(self, p, a, b):
        """Midpoints of the edges ``(a, b)``, created where missing: ``(p, nodes)``."""
        m = self.find(a, b)
        new = m < 0
        if np.any(new):
            k, first = np.unique(self.key(a[new], b[new]), return_index=True)
            aa, bb = a[new][first], b[new][first]
            ids = len(p) + np.arange(len(k))
            p = np.vstack([p, 0.5 * (p[aa] + p[bb])])
            keys = np.concatenate([self.keys, k])
            nodes = np.concatenate([self.nodes, ids])
            o = np.argsort(keys, kind="stable")
            self.keys, self.nodes = keys[o], nodes[o]
            m = self.find(a, b)
        return p, m


def _red(p, t, rnd, sel, mids: _Midpoints):
    """Split the triangles ``sel`` (bool) of ``t`` (refinement rounds ``rnd``) into four:
    ``(p, t, rnd)``, the children at the end."""
    a, b, c = t[sel, 0], t[sel, 1], t[sel, 2]
    p, mab = mids.add(p, a, b)
    p, mbc = mids.add(p, b, c)
    p, mca = mids.add(p, c, a)
    kids = np.concatenate([np.stack(x, axis=1) for x in ((a, mab, mca), (mab, b, mbc), (mca, mbc, c),
                                                          (mab, mbc, mca))])
    return p, np.concatenate([t[~sel], kids]), np.concatenate([rnd[~sel], np.tile(rnd[sel] + 1, 4)])


def _hanging(t, mids: _Midpoints):
    """Per triangle: midpoint node on each edge (m, 3; -1 none) and whether a half of an edge
    carries a midpoint (a neighbour two rounds finer)."""
    m = np.stack([mids.find(t[:, i], t[:, (i + 1) % 3]) for i in range(3)], axis=1)
    deep = np.zeros(len(t), dtype=bool)
    for i in range(3):
        has = m[:, i] >= 0
        mi = np.maximum(m[:, i], 0)
        deep |= has & ((mids.find(t[:, i], mi) >= 0) | (mids.find(mi, t[:, (i + 1) % 3]) >= 0))
    return m, deep


def _conform(p, t, rnd, mids):
    """Red-split every triangle with two or three hanging edges or a doubly split edge, until none."""
    while True:
        m, deep = _hanging(t, mids)
        bad = ((m >= 0).sum(axis=1) >= 2) | deep
        if not np.any(bad):
            return p, t, rnd, m
        p, t, rnd = _red(p, t, rnd, bad, mids)


def _refine_towards_load(p, t, spec: AlignedSpec):
    if spec.levels == 0:
        return p, t
    mids = _Midpoints()
    load = np.array([0.0, spec.height])
    rnd = np.zeros(len(t), dtype=np.int64)  # refinement round of each triangle
    for lev in range(1, spec.levels + 1):
        r = spec.radius / 2 ** (lev - 1)
        # distance from the load to the triangle, within one edge (its nearest vertex or centroid)
        pts = p[t]
        d = np.minimum(np.linalg.norm(pts - load, axis=2).min(axis=1),
                       np.linalg.norm(pts.mean(axis=1) - load, axis=1))
        edge = np.linalg.norm(pts[:, 0] - pts[:, 1], axis=1)
        p, t, rnd = _red(p, t, rnd, (rnd == lev - 1) & (d <= r + edge), mids)
        p, t, rnd, _ = _conform(p, t, rnd, mids)
    p, t, rnd, m = _conform(p, t, rnd, mids)
    # green closure: bisect each triangle with one hanging edge from its opposite vertex
    one = (m >= 0).sum(axis=1) == 1
    i = np.argmax(m[one] >= 0, axis=1)
    tt = t[one]
    a = tt[np.arange(len(tt)), i]
    b = tt[np.arange(len(tt)), (i + 1) % 3]
    c = tt[np.arange(len(tt)), (i + 2) % 3]
    mm = m[one][np.arange(len(tt)), i]
    green = np.concatenate([np.stack([a, mm, c], axis=1), np.stack([mm, b, c], axis=1)])
    return p, np.concatenate([t[~one], green])


def _boundaries(p, t, L2, h):
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    k = np.sort(e, axis=1)
    u, _inv, cnt = np.unique(k, axis=0, return_inverse=True, return_counts=True)
    b = u[cnt == 1]
    a, c = p[b[:, 0]], p[b[:, 1]]
    tol = 1e-9 * max(L2, h)
    on = {"floor": (np.abs(a[:, 1]) < tol) & (np.abs(c[:, 1]) < tol),
          "top": (np.abs(a[:, 1] - h) < tol) & (np.abs(c[:, 1] - h) < tol),
          "left": (np.abs(a[:, 0] + L2) < tol) & (np.abs(c[:, 0] + L2) < tol),
          "right": (np.abs(a[:, 0] - L2) < tol) & (np.abs(c[:, 0] - L2) < tol)}
    bnd = {name: np.zeros((0, 2), dtype=np.int64) for name in BOUNDARIES}
    for name, sel in on.items():
        bnd[name] = b[sel].astype(np.int64)
    return bnd
