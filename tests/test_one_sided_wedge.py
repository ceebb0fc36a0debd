"""The one-sided continuum's mesh refined along the edge of its open wedge (continuum.solve(...,
mesh="wedge")), the polyline band of meshes.MeshSpec it is made of, and the floor on the
element size at a one-sided slab's load (below it the Newton iteration stops converging)."""

import itertools
import math

import numpy as np
import pytest

from continuum import Material, PointForce, Slab, one_sided, solve
from continuum.resolution import (
    ONE_SIDED_BAND,
    ONE_SIDED_MIN_LOAD,
    ONE_SIDED_MIN_POINT_LOAD,
    mesh_spec,
)
from meshes import MeshSpec, slab_mesh

ROW = math.sqrt(3.0) / 2


def _slab(rows):
    """The paper's geometry (L/h = 3.19, F / (g h^2) = 0.21) at ``rows`` rows."""
    h = (rows - 1) * ROW
    return (Slab(width=float(round(80.0 / (29 * ROW) * h)), height=h,
                 material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0 / ROW),
            PointForce(150.0 * ((rows - 1) / 29) ** 2))


def _segment_distance(p, a, b):
    a, b = np.asarray(a), np.asarray(b)
    t = np.clip(((p - a) @ (b - a)) / np.dot(b - a, b - a), 0.0, 1.0)
    return np.hypot(*(p - a - t[:, None] * (b - a)).T)


def test_a_band_refines_the_mesh_along_its_polyline_on_both_halves():
    band = ((0.0, 1.0), (-0.3, 0.5), (-0.5, 0.0))
    plain = MeshSpec(width=3.0, height=1.0, h_min=0.05, h_max=0.1, grading=0.3)
    spec = MeshSpec(width=3.0, height=1.0, h_min=0.05, h_max=0.1, grading=0.3, band=band, band_size=0.01)
    for s in (plain, spec):
        m = slab_mesh(s)
        P, T = m.points, m.triangles
        c = P[T].mean(axis=1)
        edge = np.max(np.hypot(*(P[T] - P[np.roll(T, 1, axis=1)]).transpose(2, 0, 1)), axis=1)
        # elements on the band (the left polyline and its mirror image), away from the load's graded disc
        mirrored = np.column_stack([-np.abs(c[:, 0]), c[:, 1]])
        d = np.min([_segment_distance(mirrored, a, b) for a, b in itertools.pairwise(band)], axis=0)
        if s is spec:
            on = (d < s.band_size) & (c[:, 1] < 0.7)
            assert on.sum() > 40 and np.any(c[on, 0] > 0) and np.any(c[on, 0] < 0)
            assert edge[on].max() <= 2.5 * s.band_size
            assert edge[d > 0.3].min() >= 4 * s.band_size  # the rest is not refined
        else:
            assert np.median(edge[(d < 0.05) & (c[:, 1] < 0.7)]) >= 5 * spec.band_size
    # the mirror image node for node, as for every slab mesh
    m = slab_mesh(spec)
    left = np.round(m.points[m.points[:, 0] < 0] * [-1, 1], 9)
    right = np.round(m.points[m.points[:, 0] > 0], 9)
    assert {tuple(p) for p in left} == {tuple(p) for p in right}


@pytest.mark.parametrize("kw, match", [
    ({"band": ((0.0, 1.0),), "band_size": 0.01}, "at least two points"),
    ({"band": ((0.2, 1.0), (0.0, 0.0)), "band_size": 0.01}, r"band\[0\] x"),
    ({"band": ((0.0, 1.0), (-0.2, 1.5)), "band_size": 0.01}, r"band\[1\] z"),
    ({"band": ((0.0, 1.0), (-0.2, 0.0))}, "band_size must be > 0"),
    ({"band": "0,1", "band_size": 0.01}, "sequence of"),
    ({"band": tuple((-0.001 * i, 1.0 - 0.01 * i) for i in range(65)), "band_size": 0.01}, "at most 64"),
    ({"band_size": 0.01}, "no band is given"),  # was accepted and ignored
])
def test_bad_bands_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        MeshSpec(width=3.0, height=1.0, h_min=0.05, h_max=0.1, **kw)


def test_the_wedge_edge_runs_from_the_load_to_the_foot_of_the_open_horizontal_family():
    # the paper's case on a coarse mesh: the wedge below the load where the horizontal family
    # is open meets the floor just outside the response's peak (0.418 h in the network)
    sl, force = _slab(30)
    s = solve(sl, force, order=2, resolution=0.25)
    edge = np.array(one_sided.wedge_edge(s))
    h = sl.height
    assert tuple(edge[0]) == (0.0, h) and edge[-1, 1] == 0.0
    assert np.all(np.diff(edge[:, 1]) < 0) and np.all(edge[:, 0] <= 0)
    assert np.all(-edge[:, 0] <= (h - edge[:, 1]) / math.sqrt(3.0) + 0.5)  # inside the load's cone
    assert 0.38 <= -edge[-1, 0] / h <= 0.46
    # open just inside the edge, closed beyond it (mid-height layers, both sides)
    mid = edge[(edge[:, 1] > 0.15 * h) & (edge[:, 1] < 0.75 * h)]
    for sgn in (-1, 1):
        inside = np.column_stack([sgn * 0.85 * mid[:, 0], mid[:, 1]])
        outside = np.column_stack([sgn * (mid[:, 0] - 0.08 * h), mid[:, 1]])
        assert s.is_open(inside, "horizontal").mean() >= 0.8
        assert not s.is_open(outside, "horizontal").any()


def test_the_wedge_mesh_refines_along_the_edge_and_balances_the_load():
    sl, force = _slab(10)
    s = solve(sl, force, resolution=0.5, mesh="wedge")
    info = s.info
    assert info["mesh_family"] == "wedge" and info["wedge_pass"]["resolution"] == 0.25
    assert info["wedge_band"]["size"] == pytest.approx(one_sided.WEDGE_STAGES[-1][0] * ONE_SIDED_BAND * sl.height / 0.5)
    edge = np.array(info["wedge_band"]["edge"])
    # the elements at the wedge's foot are the band's
    P, T = s.mesh.points, s.mesh.triangles
    c = P[T].mean(axis=1)
    near = np.hypot(c[:, 0] - edge[-1, 0], c[:, 1]) < 0.02 * sl.height
    size = np.max(np.hypot(*(P[T] - P[np.roll(T, 1, axis=1)]).transpose(2, 0, 1)), axis=1)
    assert near.any() and size[near].max() <= 2.5 * info["wedge_band"]["size"]
    total = force.magnitude + sl.gravity * sl.height * sl.width
    assert abs(s.floor_force + total) <= 1e-10 * total
    assert s.info["newton"]["residual"][-1] <= 1e-10


def test_the_open_region_and_the_wedge_mesh_over_a_substrate_are_the_slabs():
    # over a substrate the mesh has the substrate's elements too; the open region (and the
    # wedge's edge found from it) are the slab's quadrature points only (were the whole mesh's
    # points against the slab's strains: an IndexError / a numpy broadcast error)
    from continuum import Floor
    sl = Slab(width=8.0, height=2.0, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=2.0,
              floor=Floor.substrate(Material.isotropic(1.0, 0.3), 1.0))
    s = solve(sl, PointForce(10.0), order=2, resolution=0.5)
    pts, areas = s.open_region("horizontal")
    assert areas.sum() == pytest.approx(s.info["open_area"]["horizontal"], rel=1e-12)
    assert pts[:, 1].min() >= 0.0 and np.all(s.is_open(pts[:50]))
    w = solve(sl, PointForce(10.0), order=2, resolution=0.5, mesh="wedge")
    edge = np.array(w.info["wedge_band"]["edge"])
    assert len(edge) > 2 and edge[-1, 1] == 0.0 and np.all(edge[:, 1] >= 0.0)


def test_the_wedge_mesh_is_refused_where_it_means_nothing():
    linear = Slab(width=3.0, height=1.0, material=Material.lattice(1.0, 1.0), gravity=1.0)
    with pytest.raises(ValueError, match="mesh='wedge' is for a one-sided material"):
        solve(linear, PointForce(1.0), mesh="wedge")
    sl, force = _slab(10)
    with pytest.raises(ValueError, match="not with rtol"):
        solve(sl, force, mesh="wedge", rtol=1e-2)
    with pytest.raises(ValueError, match=r"mesh='wedge' refines along the open wedge of a vertical force .*angle=70"):
        solve(sl, PointForce(force.magnitude, 70.0), mesh="wedge")


def test_the_element_at_a_one_sided_load_is_floored_or_refused():
    # below about 1e-4 h at the load (spread load) or 4e-4 h (point force) the Newton iteration
    # did not balance within 500 iterations (benchmarks/one_sided_continuum.py --load-size):
    # sizes from resolution and load_width stop at the bound, a smaller h_min is refused before
    # any meshing
    sl = Slab(width=4.0, height=1.0, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0)
    for order, family in ((2, "graded"), (5, "hp")):
        spec = mesh_spec(sl, 1.0, order=order, family=family, load_width=1e-6)
        assert spec.load_size == pytest.approx(ONE_SIDED_MIN_LOAD * sl.height)
    assert mesh_spec(sl, 10.0, load_width=0.0).load_size == pytest.approx(ONE_SIDED_MIN_POINT_LOAD * sl.height)
    # above the bound nothing changes (the paper's load at resolution 1: 0.1 d)
    paper, _ = _slab(30)
    assert mesh_spec(paper, 1.0, load_width=1.0).h_min == pytest.approx(0.1)
    for kw, bound in (({"load_width": 1e-3, "h_min": 1e-4}, ONE_SIDED_MIN_LOAD),
                      ({"load_width": 0.0, "h_min": 5e-4}, ONE_SIDED_MIN_POINT_LOAD)):
        with pytest.raises(ValueError, match=rf"h_min=.* must be >= {bound:g}"):
            solve(sl, PointForce(0.1), **kw)
    # a linear slab keeps any h_min
    linear = Slab(width=4.0, height=1.0, material=Material.lattice(1.0, 1.0))
    assert mesh_spec(linear, 1.0, h_min=1e-5).h_min == 1e-5
