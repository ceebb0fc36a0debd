"""Triangular meshes of a slab (optionally over a substrate layer), graded towards the load.

gmsh (Python API) meshes the left half ``-L/2 <= x <= 0`` with a size field
``size(r) = min(h_max, h_min + grading * r)`` in the distance ``r`` from the load point
``(0, h)``, which is a geometric vertex and so a mesh node; optionally the size is also
small along the two characteristic lines of a near-singular material, and near the corners
of the walls ``(+-L/2, 0)``, ``(+-L/2, h)`` and ``(+-L/2, -depth)`` (``corner_size``), and along a
polyline (``band``, ``band_size``: a curve found from a solve; with ``embed`` the polyline is
also a line of the geometry, so its points are nodes and its segments element edges).  The mesh is read
from gmsh's memory (nodes and the elements of each physical group) and mirrored about ``x = 0``,
so the full mesh is exactly left-right symmetric; then, optionally, geometric layers are cut
at the load (``load_layers``: the triangles there split by a fixed ratio, a few per layer).
Meshes are cached by their :class:`~meshes.spec.MeshSpec` (in-process), so a study does not
mesh the same slab twice.

Optionally also on disk, shared by worker processes and runs: set the environment variable
``SLAB_MESH_CACHE`` to a directory (unset: no disk cache, nothing written).  A mesh is stored
there as ``.npz`` under a hash of its spec, the gmsh version and :data:`CACHE_FORMAT`; it is
written to a temporary file and renamed (atomic, so concurrent workers never read half a file),
and an unreadable file is remade.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import math
import os
import tempfile
import time
from dataclasses import dataclass, field

import numpy as np

from .session import gmsh_session
from .spec import MeshSpec

#: physical groups of a slab mesh: boundary lines (node pairs) and regions
BOUNDARIES = ("floor", "top", "left", "right", "base", "substrate_left", "substrate_right")
REGIONS = ("slab", "substrate")


@dataclass(frozen=True, eq=False)
class SlabMesh:
    """A linear triangle mesh of a slab, with its physical groups.

    Attributes
    ----------
    points : (n, 2) float64
        Node coordinates ``(x, z)``.
    triangles : (m, 3) int
        Node indices, counter-clockwise.
    region : (m,) int
        0 for slab triangles, 1 for substrate triangles.
    boundaries : dict[str, (k, 2) int]
        Boundary edges (node pairs) of each group in :data:`BOUNDARIES` (empty if absent).
        ``floor`` is the line ``z = 0`` (the slab/substrate interface when there is a substrate),
        ``base`` the rigid base ``z = -depth`` of a substrate.
    load_node : int
        Index of the node at ``(0, h)``.
    spec : MeshSpec
    seconds : float
        Time taken by gmsh (and the mirroring and load layers) to make it.
    """

    points: np.ndarray
    triangles: np.ndarray
    region: np.ndarray
    boundaries: dict = field(repr=False)
    load_node: int
    spec: MeshSpec
    seconds: float

    @property
    def n_elements(self) -> int:
        return len(self.triangles)

    @property
    def edge_lengths(self) -> tuple[float, float]:
        """Shortest and longest edge."""
        t = self.triangles
        e = np.concatenate([self.points[t[:, i]] - self.points[t[:, (i + 1) % 3]] for i in range(3)])
        lengths = np.hypot(e[:, 0], e[:, 1])
        return float(lengths.min()), float(lengths.max())


def slab_mesh(spec: MeshSpec) -> SlabMesh:
    """The mesh for ``spec``, from the in-process cache when it was made before."""
    if not isinstance(spec, MeshSpec):
        raise ValueError(f"spec must be a meshes.MeshSpec, got {type(spec).__name__}")
    return _cached(spec)


@functools.lru_cache(maxsize=64)
def _cached(spec: MeshSpec) -> SlabMesh:
    directory = os.environ.get(CACHE_ENV)
    if not directory:
        return _generate(spec)
    path = os.path.join(directory, f"{_cache_key(spec)}.npz")
    mesh = _load(path, spec)
    if mesh is None:
        mesh = _generate(spec)
        _store(path, mesh)
    return mesh


#: environment variable naming the on-disk mesh cache directory (unset: none)
CACHE_ENV = "SLAB_MESH_CACHE"
#: bumped whenever the mesh generation changes (so old cache files are not reused)
CACHE_FORMAT = 6


def _cache_key(spec: MeshSpec) -> str:
    import gmsh

    fields = tuple((f.name, repr(getattr(spec, f.name))) for f in dataclasses.fields(spec))
    text = repr((CACHE_FORMAT, gmsh.__version__, fields))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _store(path: str, mesh: SlabMesh) -> None:
    os.makedirs(os.path.dirname(path), exist_ok=True)
    arrays = {"points": mesh.points, "triangles": mesh.triangles, "region": mesh.region,
              "load_node": np.array(mesh.load_node), "seconds": np.array(mesh.seconds)}
    arrays |= {f"boundary_{k}": v for k, v in mesh.boundaries.items()}
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".npz.tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _load(path: str, spec: MeshSpec):
    """The mesh stored at ``path``, or None if absent or unreadable."""
    if not os.path.exists(path):
        return None
    try:
        with np.load(path) as z:
            bnd = {k: z[f"boundary_{k}"] for k in BOUNDARIES}
            mesh = dict(points=z["points"], triangles=z["triangles"], region=z["region"], boundaries=bnd,
                        load_node=int(z["load_node"]), seconds=float(z["seconds"]))
    except Exception:  # a corrupt or foreign file: make the mesh again (and overwrite it)
        return None
    for arr in [mesh["points"], mesh["triangles"], mesh["region"], *bnd.values()]:
        arr.flags.writeable = False
    return SlabMesh(**mesh, spec=spec)


def clear_cache() -> None:
    """Forget all cached meshes."""
    _cached.cache_clear()


def cache_info():
    """``functools`` cache statistics (hits, misses, size)."""
    return _cached.cache_info()


def _size_expression(spec: MeshSpec) -> str:
    h = spec.height
    expr = f"{spec.h_min!r} + {spec.grading!r}*Sqrt(x*x + (y - {h!r})*(y - {h!r}))"
    if spec.fan_slope > 0:
        s = spec.fan_slope
        # distance to the line x = -s (h - z) (the left half's characteristic)
        dist = f"Abs(x + {s!r}*({h!r} - y))/{math.hypot(1.0, s)!r}"
        along = f"{spec.fan_size!r}"
        if spec.fan_growth > 0:
            along += f" + {spec.fan_growth!r}*Sqrt(x*x + (y - {h!r})*(y - {h!r}))"
        if spec.fan_spread > 0:
            # the fan itself, not only its centre line: no grading within fan_spread (h - z) of it
            dist = f"Max(0, {dist} - {spec.fan_spread!r}*({h!r} - y))"
        expr = f"Min({expr}, {along} + {spec.grading!r}*{dist})"
    for (ax, az), (bx, bz) in zip(spec.band[:-1], spec.band[1:]):
        # distance to the segment a-b of the band (the left half's; the right one is its mirror)
        dx, dz = bx - ax, bz - az
        ll = dx * dx + dz * dz
        if ll == 0.0:
            continue
        # (MathEval reads no sign after an operator: every number in parentheses)
        px, pz = f"(x - ({ax!r}))", f"(y - ({az!r}))"
        t = f"Max(0, Min(1, ({px}*({dx!r}) + {pz}*({dz!r}))/{ll!r}))"
        ex, ez = f"({px} - {t}*({dx!r}))", f"({pz} - {t}*({dz!r}))"
        expr = f"Min({expr}, {spec.band_size!r} + {spec.grading!r}*Sqrt({ex}*{ex} + {ez}*{ez}))"
    if spec.corner_size > 0:
        # distance to the left half's wall corners (the right ones are their mirror images)
        L2 = spec.width / 2
        zs = [0.0, h] + ([-spec.substrate_depth] if spec.substrate_depth > 0 else [])
        for z in zs:
            dz = f"(y + {-z!r})" if z < 0 else f"(y - {z!r})"  # MathEval does not parse "y - -0.4"
            expr = (f"Min({expr}, {spec.corner_size!r} + {spec.grading!r}*"
                    f"Sqrt((x + {L2!r})*(x + {L2!r}) + {dz}*{dz}))")
    return f"Min({spec.h_max!r}, {expr})"


def _generate(spec: MeshSpec) -> SlabMesh:
    t0 = time.perf_counter()
    L2, h, D = spec.width / 2, spec.height, spec.substrate_depth
    with gmsh_session() as gmsh:
        geo = gmsh.model.geo
        gmsh.model.add("slab")
        p_fl, p_fc, p_tc, p_tl = (geo.addPoint(-L2, 0, 0), geo.addPoint(0, 0, 0),
                                  geo.addPoint(0, h, 0), geo.addPoint(-L2, h, 0))
        # an embedded band ending on the floor splits the floor line there (its foot is a vertex)
        band = list(spec.band) if spec.embed else []
        tol = 1e-9 * max(spec.width, h)
        foot = geo.addPoint(band[-1][0], 0, 0) if band and abs(band[-1][1]) <= tol else None
        floors = [geo.addLine(p_fl, p_fc)] if foot is None else [geo.addLine(p_fl, foot), geo.addLine(foot, p_fc)]
        mid, top, left = geo.addLine(p_fc, p_tc), geo.addLine(p_tc, p_tl), geo.addLine(p_tl, p_fl)
        slab_surface = geo.addPlaneSurface([geo.addCurveLoop([*floors, mid, top, left])])
        if D > 0:
            p_bl, p_bc = geo.addPoint(-L2, -D, 0), geo.addPoint(0, -D, 0)
            sub_left, base, sub_mid = (geo.addLine(p_fl, p_bl), geo.addLine(p_bl, p_bc),
                                       geo.addLine(p_bc, p_fc))
            sub_surface = geo.addPlaneSurface([geo.addCurveLoop([sub_left, base, sub_mid,
                                                                 *[-f for f in reversed(floors)]])])
        if band:
            ends = {0: p_tc} if abs(band[0][0]) <= tol and abs(band[0][1] - h) <= tol else {}
            if foot is not None:
                ends[len(band) - 1] = foot
            tags = [ends[i] if i in ends else geo.addPoint(x, z, 0) for i, (x, z) in enumerate(band)]
            embedded = [geo.addLine(a, b) for a, b in itertools.pairwise(tags)]
        geo.synchronize()
        if band:
            gmsh.model.mesh.embed(1, embedded, 2, slab_surface)
        gmsh.model.addPhysicalGroup(1, floors, name="floor")
        gmsh.model.addPhysicalGroup(1, [top], name="top")
        gmsh.model.addPhysicalGroup(1, [left], name="left")
        gmsh.model.addPhysicalGroup(2, [slab_surface], name="slab")
        if D > 0:
            gmsh.model.addPhysicalGroup(1, [base], name="base")
            gmsh.model.addPhysicalGroup(1, [sub_left], name="substrate_left")
            gmsh.model.addPhysicalGroup(2, [sub_surface], name="substrate")
        fld = gmsh.model.mesh.field
        f = fld.add("MathEval")
        fld.setString(f, "F", _size_expression(spec))
        fld.setAsBackgroundMesh(f)
        opt = gmsh.option.setNumber
        opt("Mesh.MeshSizeExtendFromBoundary", 0)
        opt("Mesh.MeshSizeFromPoints", 0)
        opt("Mesh.MeshSizeFromCurvature", 0)
        opt("Mesh.Algorithm", 6)  # frontal-Delaunay: well-shaped triangles in a graded field
        gmsh.model.mesh.generate(2)
        half = _Half(gmsh)  # read from gmsh's memory (a .msh file round trip took half the time)
    mesh = _mirror(half, spec)
    if spec.load_layers:
        mesh = _load_layers(mesh, spec.load_layers, spec.layer_ratio)
    if spec.corner_layers:
        for v in _corner_nodes(mesh["points"], spec):
            mesh = _load_layers(mesh, spec.corner_layers, spec.layer_ratio, node=v)
    return SlabMesh(**mesh, spec=spec, seconds=time.perf_counter() - t0)


def _corner_nodes(points, spec: MeshSpec) -> list:
    """The nodes at the corners the walls make (floor, top and, over a substrate, base; both sides)."""
    L2, tol = spec.width / 2, 1e-12 * max(spec.width, spec.height)
    zs = [0.0, spec.height] + ([-spec.substrate_depth] if spec.substrate_depth > 0 else [])
    out = []
    for side in (-1.0, 1.0):
        for z in zs:
            hit = np.flatnonzero((np.abs(points[:, 0] - side * L2) <= tol) & (np.abs(points[:, 1] - z) <= tol))
            if len(hit) != 1:  # pragma: no cover - the corners are geometric vertices
                raise RuntimeError(f"the wall corner ({side * L2:g}, {z:g}) is not a mesh node")
            out.append(int(hit[0]))
    return out


def _load_layers(mesh: dict, layers: int, ratio: float, node=None) -> dict:
    """The mesh with ``layers`` geometric layers at the load node, or at ``node`` (a wall
    corner, :attr:`MeshSpec.corner_layers`; see :class:`MeshSpec`).

    Each pass splits every triangle ``(v, a, b)`` at the load node ``v``: new nodes ``a' = v +
    ratio (a - v)`` and ``b'`` on its two edges at ``v`` (shared with the neighbour across each
    edge, so the mesh stays conforming; on the top and on ``x = 0`` when ``a`` is), the triangle
    ``(v, a', b')`` and the trapezoid ``(a', a, b, b')`` cut along its shorter diagonal (a rule
    the mirror image follows too: the mesh stays left-right symmetric).  Orientations are kept."""
    v = mesh["load_node"] if node is None else node
    points, tri, region = mesh["points"], np.array(mesh["triangles"]), np.array(mesh["region"])
    bnd = {k: np.array(e) for k, e in mesh["boundaries"].items()}
    bnd_at = [name for name, e in bnd.items() if np.any(e == v)]  # the groups through the load node
    for _ in range(layers):
        at = np.flatnonzero((tri[:, 0] == v) | (tri[:, 1] == v) | (tri[:, 2] == v))
        t = tri[at]
        start = np.argmax(t == v, axis=1)  # rotate each to (v, a, b): the same orientation
        t = np.take_along_axis(t, (start[:, None] + np.arange(3)) % 3, axis=1)
        ends = np.unique(t[:, 1:])  # the far ends of the edges at v
        n = len(points)
        points = np.vstack([points, points[v] + ratio * (points[ends] - points[v])])
        a, b = t[:, 1], t[:, 2]
        a2, b2 = n + np.searchsorted(ends, a), n + np.searchsorted(ends, b)
        short = np.hypot(*(points[a2] - points[b]).T) <= np.hypot(*(points[a] - points[b2]).T)
        vv = np.full(len(t), v)
        inner = np.stack([vv, a2, b2], axis=1)
        first = np.where(short[:, None], np.stack([a2, a, b], axis=1), np.stack([a2, a, b2], axis=1))
        second = np.where(short[:, None], np.stack([a2, b, b2], axis=1), np.stack([a, b, b2], axis=1))
        keep = np.ones(len(tri), dtype=bool)
        keep[at] = False
        tri = np.vstack([tri[keep], inner, first, second])
        region = np.concatenate([region[keep], np.tile(region[at], 3)])
        for name in bnd_at:
            e = bnd[name]
            hit = (e[:, 0] == v) | (e[:, 1] == v)
            far = np.where(e[hit, 0] == v, e[hit, 1], e[hit, 0])
            mid = n + np.searchsorted(ends, far)
            bnd[name] = np.vstack([e[~hit], np.column_stack([np.full(len(far), v), mid]), np.column_stack([mid, far])])
    for arr in [points, tri, region, *bnd.values()]:
        arr.flags.writeable = False
    return dict(mesh, points=points, triangles=tri, region=region, boundaries=bnd)


class _Half:
    """The half mesh gmsh made: ``points`` (n, 3) and the cells of each physical group."""


    def __init__(self, gmsh):
        tags, coords, _ = gmsh.model.mesh.getNodes()
        tags = np.asarray(tags, dtype=np.int64)
        self.points = np.asarray(coords, dtype=np.float64).reshape(-1, 3)
        index = np.zeros(int(tags.max()) + 1 if len(tags) else 0, dtype=np.int64)
        index[tags] = np.arange(len(tags))
        self.groups = {}
        for dim, tag in gmsh.model.getPhysicalGroups():
            name = gmsh.model.getPhysicalName(dim, tag)
            cells = []
            for entity in gmsh.model.getEntitiesForPhysicalGroup(dim, tag):
                types, _, nodes = gmsh.model.mesh.getElements(dim, entity)
                for t, nn in zip(types, nodes):
                    if t == (1 if dim == 1 else 2):
                        cells.append(index[np.asarray(nn, dtype=np.int64)].reshape(-1, dim + 1))
            self.groups[name] = np.vstack(cells) if cells else np.zeros((0, dim + 1), dtype=np.int64)

    def cells(self, name: str, kind: str) -> np.ndarray:
        width = 3 if kind == "triangle" else 2
        c = self.groups.get(name)
        return c if c is not None and c.shape[1] == width else np.zeros((0, width), dtype=np.int64)


def _cells(half, name: str, kind: str) -> np.ndarray:
    return half.cells(name, kind)


def _mirror(half, spec: MeshSpec) -> dict:
    """Full mesh from the left half: reflect ``x -> -x`` and merge the nodes on ``x = 0``."""
    p = np.asarray(half.points[:, :2], dtype=np.float64)
    tri = [_cells(half, "slab", "triangle"), _cells(half, "substrate", "triangle")]
    used = np.unique(np.concatenate([t.ravel() for t in tri]))
    renum = -np.ones(len(p), dtype=np.int64)
    renum[used] = np.arange(len(used))
    p = p[used]
    on_mid = np.abs(p[:, 0]) <= 1e-12 * spec.width
    p[on_mid, 0] = 0.0
    n = len(p)
    image = np.arange(n)
    image[~on_mid] = n + np.arange(np.count_nonzero(~on_mid))
    points = np.vstack([p, p[~on_mid] * [-1.0, 1.0]])
    tris, region = [], []
    for k, t in enumerate(tri):
        t = renum[t]
        tris += [t, image[t[:, [0, 2, 1]]]]  # the mirror image reverses orientation: swap two nodes
        region += [np.full(2 * len(t), k)]
    triangles = np.vstack(tris)
    # counter-clockwise
    a, b, c = (points[triangles[:, i]] for i in range(3))
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    triangles[cross < 0] = triangles[cross < 0][:, [0, 2, 1]]
    bnd = {}
    for name, mirrored_name in (("floor", None), ("top", None), ("left", "right"), ("base", None),
                                ("substrate_left", "substrate_right")):
        e = renum[_cells(half, name, "line")]
        if mirrored_name is None:
            bnd[name] = np.vstack([e, image[e]])
        else:
            bnd[name], bnd[mirrored_name] = e, image[e]
    load = np.flatnonzero(on_mid & (np.abs(p[:, 1] - spec.height) <= 1e-12 * spec.height))
    if len(load) != 1:  # pragma: no cover - the load point is a geometric vertex
        raise RuntimeError("the load point (0, h) is not a mesh node")
    for arr in [points, triangles, *bnd.values()]:
        arr.flags.writeable = False
    region = np.concatenate(region)
    region.flags.writeable = False
    return dict(points=points, triangles=triangles, region=region, boundaries=bnd, load_node=int(load[0]))
