"""gmsh slab meshes: physical groups, the load node, grading, symmetry, caching, workers, bad input."""

import concurrent.futures as cf
import multiprocessing as mp

import numpy as np
import pytest

from meshes import MeshSpec, cache_info, slab_mesh


def _lengths(mesh, name):
    e = mesh.boundaries[name]
    d = mesh.points[e[:, 0]] - mesh.points[e[:, 1]]
    return np.hypot(d[:, 0], d[:, 1])


def _areas(mesh):
    a, b, c = (mesh.points[mesh.triangles[:, i]] for i in range(3))
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def test_groups_cover_the_boundary_and_the_load_is_a_node():
    mesh = slab_mesh(MeshSpec(width=3.0, height=1.5, h_min=0.01, h_max=0.2, substrate_depth=0.5))
    p = mesh.points
    assert np.array_equal(p[mesh.load_node], [0.0, 1.5])
    for name, length, coord, value in (("floor", 3.0, 1, 0.0), ("top", 3.0, 1, 1.5), ("base", 3.0, 1, -0.5),
                                       ("left", 1.5, 0, -1.5), ("right", 1.5, 0, 1.5),
                                       ("substrate_left", 0.5, 0, -1.5), ("substrate_right", 0.5, 0, 1.5)):
        assert _lengths(mesh, name).sum() == pytest.approx(length, rel=1e-12), name
        assert np.allclose(p[mesh.boundaries[name].ravel(), coord], value, atol=1e-12), name
    area = _areas(mesh)
    assert np.all(area > 0)  # counter-clockwise, no degenerate triangle
    assert area[mesh.region == 0].sum() == pytest.approx(3.0 * 1.5, rel=1e-12)
    assert area[mesh.region == 1].sum() == pytest.approx(3.0 * 0.5, rel=1e-12)
    # substrate triangles lie below the floor, slab triangles above
    zc = p[mesh.triangles, 1].mean(axis=1)
    assert np.all(zc[mesh.region == 1] < 0) and np.all(zc[mesh.region == 0] > 0)
    # every node is used (no orphan gmsh nodes)
    assert len(np.unique(mesh.triangles)) == len(p)


def test_no_substrate_groups_without_substrate():
    mesh = slab_mesh(MeshSpec(width=2.0, height=1.0, h_min=0.05, h_max=0.2))
    assert len(mesh.boundaries["base"]) == 0 and np.all(mesh.region == 0)


def test_mesh_is_mirror_symmetric():
    mesh = slab_mesh(MeshSpec(width=2.0, height=1.0, h_min=0.01, h_max=0.15))
    p = mesh.points
    a = p[np.lexsort((p[:, 1], p[:, 0]))]
    m = p * [-1.0, 1.0]
    b = m[np.lexsort((m[:, 1], m[:, 0]))]
    assert np.array_equal(a, b)


def test_size_field_is_graded_towards_the_load():
    spec = MeshSpec(width=4.0, height=1.0, h_min=0.005, h_max=0.2, grading=0.3)
    mesh = slab_mesh(spec)
    t = mesh.triangles
    near = np.any(t == mesh.load_node, axis=1)
    edges = np.concatenate([mesh.points[t[:, i]] - mesh.points[t[:, (i + 1) % 3]] for i in range(3)])
    lengths = np.hypot(edges[:, 0], edges[:, 1]).reshape(3, -1).max(axis=0)
    assert lengths[near].max() < 2.5 * spec.h_min
    # far from the load the elements reach h_max (but not much more)
    assert 0.6 * spec.h_max < lengths.max() < 1.6 * spec.h_max
    # size grows with distance: mean edge in rings around the load
    r = np.hypot(*(mesh.points[t].mean(axis=1) - [0.0, 1.0]).T)
    ring = [lengths[(r > a) & (r < 1.5 * a)].mean() for a in (0.02, 0.08, 0.3)]
    assert ring[0] < ring[1] < ring[2]


@pytest.mark.parametrize("depth", [0.0, 0.4])
def test_load_layers_are_geometric_conforming_and_symmetric(depth):
    # the layers cut at the load (the hp family): the elements at the load shrink by the ratio per
    # layer, the mesh stays a conforming tiling of the slab (every interior edge in two triangles,
    # the area kept), left-right symmetric, counter-clockwise, with the top group still covering the top
    base = dict(width=3.0, height=1.0, h_min=0.3, h_max=0.3, substrate_depth=depth)
    coarse = slab_mesh(MeshSpec(**base))
    mesh = slab_mesh(MeshSpec(**base, load_layers=4, layer_ratio=0.2))
    assert mesh.load_node == coarse.load_node and np.array_equal(mesh.points[mesh.load_node], [0.0, 1.0])
    t = mesh.triangles
    at = np.any(t == mesh.load_node, axis=1)
    # each layer splits the triangles at the load in three
    assert mesh.n_elements == coarse.n_elements + 2 * 4 * np.count_nonzero(np.any(coarse.triangles == coarse.load_node, axis=1))
    far = np.hypot(*(mesh.points[t[at]] - mesh.points[mesh.load_node]).transpose(2, 0, 1)).max(axis=1)
    far0 = np.hypot(*(coarse.points[coarse.triangles[np.any(coarse.triangles == coarse.load_node, axis=1)]]
                      - coarse.points[coarse.load_node]).transpose(2, 0, 1)).max(axis=1)
    assert far.max() == pytest.approx(far0.max() * 0.2**4, rel=1e-12)
    area = _areas(mesh)
    assert np.all(area > 0)
    assert area[mesh.region == 0].sum() == pytest.approx(3.0, rel=1e-12)
    assert len(np.unique(t)) == len(mesh.points)
    edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, count = np.unique(edges, axis=0, return_counts=True)
    # (over a substrate the floor is the interface: inside)
    boundary = sum(len(e) for e in mesh.boundaries.values()) - (len(mesh.boundaries["floor"]) if depth else 0)
    assert set(count) <= {1, 2} and np.count_nonzero(count == 1) == boundary
    assert _lengths(mesh, "top").sum() == pytest.approx(3.0, rel=1e-12)
    assert np.allclose(mesh.points[mesh.boundaries["top"].ravel(), 1], 1.0, atol=0)
    p = mesh.points
    a = p[np.lexsort((p[:, 1], p[:, 0]))]
    m = p * [-1.0, 1.0]
    assert np.array_equal(a, m[np.lexsort((m[:, 1], m[:, 0]))])
    assert MeshSpec(**base, load_layers=4, layer_ratio=0.2).load_size == pytest.approx(0.3 * 0.2**4)


@pytest.mark.parametrize("depth", [0.0, 0.4])
def test_corner_layers_are_geometric_at_every_wall_corner(depth):
    # the layers of the hp family at the corners of clamped and free walls: at each corner (floor,
    # top, base; both walls) the elements shrink by the ratio per layer; still a conforming,
    # symmetric tiling of the slab with every boundary group covering its line
    base = {"width": 3.0, "height": 1.0, "h_min": 0.3, "h_max": 0.3, "substrate_depth": depth, "corner_size": 0.3}
    coarse = slab_mesh(MeshSpec(**base))
    mesh = slab_mesh(MeshSpec(**base, corner_layers=3, layer_ratio=0.2))
    zs = [0.0, 1.0] + ([-depth] if depth else [])
    for side in (-1.5, 1.5):
        for z in zs:
            size = []
            for m in (coarse, mesh):
                v = np.flatnonzero((m.points[:, 0] == side) & (m.points[:, 1] == z))
                assert len(v) == 1
                at = m.triangles[np.any(m.triangles == v[0], axis=1)]
                size.append(np.hypot(*(m.points[at] - m.points[v[0]]).transpose(2, 0, 1)).max())
            assert size[1] == pytest.approx(size[0] * 0.2**3, rel=1e-12)
    area = _areas(mesh)
    assert np.all(area > 0) and area.sum() == pytest.approx(3.0 * (1.0 + depth), rel=1e-12)
    t = mesh.triangles
    edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, count = np.unique(edges, axis=0, return_counts=True)
    boundary = sum(len(e) for e in mesh.boundaries.values()) - (len(mesh.boundaries["floor"]) if depth else 0)
    assert set(count) <= {1, 2} and np.count_nonzero(count == 1) == boundary
    for name, total in (("top", 3.0), ("floor", 3.0), ("left", 1.0), ("right", 1.0)):
        assert _lengths(mesh, name).sum() == pytest.approx(total, rel=1e-12)
    p = mesh.points
    m = p * [-1.0, 1.0]
    assert np.array_equal(p[np.lexsort((p[:, 1], p[:, 0]))], m[np.lexsort((m[:, 1], m[:, 0]))])


def test_meshes_are_cached_by_their_parameters():
    spec = MeshSpec(width=2.0, height=1.0, h_min=0.03, h_max=0.3)
    first = slab_mesh(spec)
    hits = cache_info().hits
    again = slab_mesh(MeshSpec(width=2.0, height=1.0, h_min=0.03, h_max=0.3))
    assert again is first and cache_info().hits == hits + 1
    assert not first.points.flags.writeable  # a cached mesh cannot be changed by a caller
    assert slab_mesh(MeshSpec(width=2.0, height=1.0, h_min=0.03, h_max=0.25)) is not first


def _n_elements(h_max):
    return slab_mesh(MeshSpec(width=2.0, height=1.0, h_min=0.05, h_max=h_max)).n_elements


def test_meshing_works_in_threads_and_worker_processes():
    with cf.ThreadPoolExecutor(2) as ex:
        threads = list(ex.map(_n_elements, [0.31, 0.29]))
    with cf.ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as ex:
        procs = list(ex.map(_n_elements, [0.31, 0.29]))
    assert threads == procs == [_n_elements(0.31), _n_elements(0.29)]


@pytest.mark.parametrize("kwargs, word", [
    (dict(h_min=0.0), "h_min"), (dict(h_min=-1.0), "h_min"), (dict(h_max=float("nan")), "h_max"),
    (dict(h_min=0.5, h_max=0.1), "h_min"), (dict(width=0.0), "width"), (dict(height=float("inf")), "height"),
    (dict(grading=0.0), "grading"), (dict(grading=5.0), "grading"), (dict(substrate_depth=-1.0), "substrate_depth"),
    (dict(fan_slope=0.5), "fan_size"), (dict(h_min=1e-7, h_max=1e-4), "elements"),
    (dict(load_layers=-1), "load_layers"), (dict(load_layers=2.5), "load_layers"), (dict(load_layers=21), "load_layers"),
    (dict(layer_ratio=0.9), "layer_ratio"), (dict(layer_ratio=0.0), "layer_ratio"),
    (dict(fan_spread=-0.1), "fan_spread"), (dict(fan_spread=3.0), "fan_spread"),
])
def test_bad_parameters_are_refused_before_gmsh(kwargs, word):
    args = dict(width=2.0, height=1.0, h_min=0.01, h_max=0.1) | kwargs
    with pytest.raises(ValueError, match=word):
        MeshSpec(**args)


@pytest.mark.parametrize("depth", [0.0, 0.5])
@pytest.mark.parametrize("knob, coarse", [("load_layers", {}), ("corner_layers", {"corner_size": 0.1})])
def test_layers_stop_before_coincident_nodes(knob, coarse, depth):
    # corner_layers=20 at layer_ratio 0.05 cut elements of 1e-27 at x = +-2: their nodes coincide in
    # float64 and the mesh had zero-area triangles (no error until the solve); now the most layers
    # that keep LAYER_MIN are allowed, one more is refused with that number
    from meshes.spec import LAYER_MIN

    base = {"width": 4.0, "height": 1.0, "h_min": 0.05, "h_max": 0.5, "layer_ratio": 0.05,
            "substrate_depth": depth} | coarse
    with pytest.raises(ValueError, match=f"{knob}=20 .* {knob} must be <= 7 here"):
        MeshSpec(**base, **{knob: 20})
    mesh = slab_mesh(MeshSpec(**base, **{knob: 7}))
    a = _areas(mesh)
    size = base.get("corner_size", base["h_min"])
    assert LAYER_MIN * 4.0 <= size * 0.05**7 and a.min() > 0
    assert a.sum() == pytest.approx(4.0 * (1.0 + depth), rel=1e-12)
    with pytest.raises(ValueError, match=f"{knob} must be <= 7"):
        MeshSpec(**base, **{knob: 8})


def test_slab_mesh_needs_a_spec():
    with pytest.raises(ValueError, match="MeshSpec"):
        slab_mesh({"width": 1.0})


def test_meshing_prints_nothing(capfd):
    # fd-level capture: gmsh's C++ logger writes to fd 1 directly, meshio's reader through print
    # (a blank line per mesh when it had to guess the format of ".msh")
    capfd.readouterr()
    for spec in (MeshSpec(width=2.0, height=1.0, h_min=0.0413, h_max=0.2713),
                 MeshSpec(width=2.0, height=1.0, h_min=0.0413, h_max=0.2713, substrate_depth=0.37,
                          fan_slope=0.6, fan_size=0.05)):
        assert slab_mesh(spec).n_elements > 0
    out, err = capfd.readouterr()
    assert out == "" and err == ""


@pytest.mark.parametrize("depth", [0.0, 0.4])
def test_corner_size_grades_the_mesh_towards_every_wall_corner(depth):
    base = dict(width=4.0, height=1.0, h_min=0.01, h_max=0.2, grading=0.3, substrate_depth=depth)
    plain, graded = slab_mesh(MeshSpec(**base)), slab_mesh(MeshSpec(**base, corner_size=0.01))
    # floor, top and (over a substrate) base corners of both walls
    heights = [0.0, 1.0] + ([-depth] if depth > 0 else [])
    for mesh in (plain, graded):
        t = mesh.triangles
        lengths = np.hypot(*np.concatenate([mesh.points[t[:, i]] - mesh.points[t[:, (i + 1) % 3]]
                                            for i in range(3)]).T).reshape(3, -1).max(axis=0)
        for z in heights:
            corners = np.flatnonzero((np.abs(np.abs(mesh.points[:, 0]) - 2.0) < 1e-12)
                                     & (np.abs(mesh.points[:, 1] - z) < 1e-12))
            assert len(corners) == 2
            at_corner = lengths[np.any(np.isin(t, corners), axis=1)].max()
            if mesh is graded:
                assert at_corner < 2.5 * 0.01
            else:
                assert at_corner > 0.5 * 0.2
    # the element estimate used for validation counts the graded corners
    est = MeshSpec(**base, corner_size=0.01).estimated_elements()
    assert 0.7 < graded.n_elements / est < 1.5


def test_disk_cache_is_shared_and_remakes_unreadable_files(tmp_path, monkeypatch):
    import importlib

    sm = importlib.import_module("meshes.slab_mesh")  # the module (the package exports a function of that name)
    from meshes import clear_cache

    monkeypatch.setenv("SLAB_MESH_CACHE", str(tmp_path))
    spec = MeshSpec(width=2.0, height=1.0, h_min=0.0377, h_max=0.2377, substrate_depth=0.3, corner_size=0.05)
    clear_cache()
    made = slab_mesh(spec)
    files = list(tmp_path.glob("*.npz"))
    assert len(files) == 1 and not list(tmp_path.glob("*.tmp"))

    def no_gmsh():
        raise AssertionError("gmsh must not run for a mesh on disk")

    monkeypatch.setattr(sm, "gmsh_session", no_gmsh)
    clear_cache()  # a fresh process: only the disk has it
    loaded = slab_mesh(spec)
    assert loaded is not made and loaded.spec == spec and loaded.load_node == made.load_node
    for a, b in [(loaded.points, made.points), (loaded.triangles, made.triangles), (loaded.region, made.region),
                 *[(loaded.boundaries[k], made.boundaries[k]) for k in made.boundaries]]:
        assert np.array_equal(a, b) and not a.flags.writeable
    # another spec is another file; a corrupt file is remade
    monkeypatch.undo()
    monkeypatch.setenv("SLAB_MESH_CACHE", str(tmp_path))
    files[0].write_bytes(b"not a mesh")
    clear_cache()
    again = slab_mesh(spec)
    assert np.array_equal(again.triangles, made.triangles)
    clear_cache()
    assert np.array_equal(np.load(files[0])["triangles"], made.triangles)
    monkeypatch.delenv("SLAB_MESH_CACHE")
    clear_cache()
