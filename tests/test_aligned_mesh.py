"""Lattice-aligned slab meshes (meshes.aligned): exact cover, conformity, groups, symmetry,
edge directions, grading, bad input, and linear elasticity on them converging to the series."""

import math

import numpy as np
import pytest

from continuum import Floor, Material, PointForce, Slab, fem, series
from continuum.solution import ContinuumSolution
from meshes import AlignedSpec, aligned_mesh

SPECS = [AlignedSpec(3.0, 1.0, 5), AlignedSpec(3.0, 1.0, 5, levels=4, radius=0.5),
         AlignedSpec(80.0, 29 * math.sqrt(3) / 2, 8, levels=3, radius=10.0), AlignedSpec(1.3, 1.0, 7, levels=2)]


def _areas(mesh):
    a, b, c = (mesh.points[mesh.triangles[:, i]] for i in range(3))
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def _edges(mesh):
    t = mesh.triangles
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0, return_counts=True)


def _angles(mesh, e):
    d = mesh.points[e[:, 1]] - mesh.points[e[:, 0]]
    return np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 180.0


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: f"{s.rows}rows-{s.levels}levels")
def test_the_mesh_covers_the_slab_exactly_and_conforms(spec):
    mesh = aligned_mesh(spec)
    L, h = spec.width, spec.height
    area = _areas(mesh)
    assert np.all(area > 0)  # counter-clockwise, none degenerate
    assert area.sum() == pytest.approx(L * h, rel=1e-13)
    edges, count = _edges(mesh)
    # conforming: an edge is shared by two triangles or lies on the boundary (a hanging node
    # would leave a long edge and its two halves each with one triangle, inside the slab)
    assert count.max() == 2
    boundary = edges[count == 1]
    p = mesh.points
    x, z = p[boundary, 0], p[boundary, 1]  # (k, 2) each: the two ends
    on_boundary = ((np.abs(z).max(axis=1) < 1e-12 * h) | (np.abs(z - h).max(axis=1) < 1e-12 * h)
                   | ((np.abs(np.abs(x) - L / 2).max(axis=1) < 1e-12 * L) & (x[:, 0] * x[:, 1] > 0)))
    assert on_boundary.all()
    groups = mesh.boundaries
    assert sum(len(groups[k]) for k in ("floor", "top", "left", "right")) == len(boundary)
    for name, length, coord, value in (("floor", L, 1, 0.0), ("top", L, 1, h), ("left", h, 0, -L / 2),
                                       ("right", h, 0, L / 2)):
        e = groups[name]
        d = p[e[:, 0]] - p[e[:, 1]]
        assert np.hypot(d[:, 0], d[:, 1]).sum() == pytest.approx(length, rel=1e-13), name
        assert np.allclose(p[e.ravel(), coord], value, rtol=0, atol=1e-12 * max(L, h)), name
    assert np.array_equal(p[mesh.load_node], [0.0, h])
    assert len(np.unique(mesh.triangles)) == len(p) and np.all(mesh.region == 0)


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: f"{s.rows}rows-{s.levels}levels")
def test_the_mesh_is_mirror_symmetric(spec):
    mesh = aligned_mesh(spec)
    p = mesh.points
    tri = np.sort(np.round(p[mesh.triangles], 9).view(complex)[..., 0], axis=1)
    mir = np.sort(np.round(p[mesh.triangles] * [-1.0, 1.0], 9).view(complex)[..., 0], axis=1)
    tri, mir = (np.where(np.abs(t.real) < 1e-12, 1j * t.imag, t) for t in (tri, mir))
    key = lambda t: np.unique(np.stack([t.real, t.imag], axis=-1).reshape(len(t), -1), axis=0)
    assert np.array_equal(key(tri), key(mir))


def test_edges_run_along_the_lattice_directions_away_from_walls_and_closures():
    # unrefined: every edge off a wall triangle is at 0, 60 or 120 degrees and has length s
    spec = AlignedSpec(4.0, 1.0, 6)
    mesh = aligned_mesh(spec)
    edges, _ = _edges(mesh)
    p = mesh.points
    near_wall = np.abs(p[edges, 0]).max(axis=1) > spec.width / 2 - (1 + 0.3) * spec.spacing
    ang = _angles(mesh, edges[~near_wall])
    assert np.allclose(np.minimum(np.abs(ang[:, None] - [0.0, 60.0, 120.0, 180.0]), 360).min(axis=1), 0, atol=1e-9)
    d = p[edges[~near_wall, 1]] - p[edges[~near_wall, 0]]
    assert np.allclose(np.hypot(d[:, 0], d[:, 1]), spec.spacing, rtol=1e-12)
    # refined: red splitting keeps the directions; only the green closure adds its bisector,
    # at right angles to a lattice direction (90, 30 or 150 degrees)
    ref = aligned_mesh(AlignedSpec(4.0, 1.0, 6, levels=3, radius=0.6))
    edges, _ = _edges(ref)
    near_wall = np.abs(ref.points[edges, 0]).max(axis=1) > spec.width / 2 - (1 + 0.3) * spec.spacing
    ang = _angles(ref, edges[~near_wall])
    off = np.abs(ang[:, None] - np.arange(0.0, 181.0, 30.0)).min(axis=1)
    assert np.allclose(off, 0, atol=1e-9)
    lattice = np.abs(ang[:, None] - [0.0, 60.0, 120.0, 180.0]).min(axis=1) < 1e-9
    assert lattice.mean() > 0.9


def test_grading_reaches_the_finest_size_at_the_load():
    spec = AlignedSpec(3.0, 1.0, 4, levels=5, radius=0.4)
    mesh = aligned_mesh(spec)
    t = mesh.triangles
    at_load = np.any(t == mesh.load_node, axis=1)
    e = mesh.points[t[at_load]] - mesh.points[np.roll(t[at_load], 1, axis=1)]
    assert np.allclose(np.hypot(e[..., 0], e[..., 1]), spec.spacing / 2**5, rtol=1e-12)
    assert spec.h_min == pytest.approx(spec.spacing / 32)
    # far from the load (beyond the first round's radius plus two coarse edges) the coarse size stays
    far = np.hypot(mesh.points[t, 0], mesh.points[t, 1] - 1.0).min(axis=1) > 0.4 + 2 * spec.spacing
    e = mesh.points[t[far]] - mesh.points[np.roll(t[far], 1, axis=1)]
    assert np.hypot(e[..., 0], e[..., 1]).min() >= 0.3 * spec.spacing * 0.99  # wall triangles: >= WALL_GAP s


@pytest.mark.parametrize("kwargs, name", [({"rows": 0}, "rows"), ({"rows": 2.5}, "rows"), ({"levels": -1}, "levels"),
                                          ({"levels": 13}, "levels"), ({"radius": 0.0}, "radius"),
                                          ({"width": 0.1}, "rows"), ({"height": -1.0}, "height"),
                                          ({"rows": 2000, "levels": 12, "radius": 1e3}, "triangles")])
def test_bad_input_is_refused_naming_the_parameter(kwargs, name):
    args = {"width": 3.0, "height": 1.0, "rows": 4} | kwargs
    with pytest.raises(ValueError, match=name):
        AlignedSpec(**args)
    with pytest.raises(ValueError, match="AlignedSpec"):
        aligned_mesh("4 rows")


def _floor_error(slab, force, spec, x):
    mesh = aligned_mesh(spec)
    sol = ContinuumSolution(slab, force, mesh, fem.assemble_and_solve(slab, force, mesh, order=2), {})
    ref = series.floor_stress(slab, force, x)
    return np.abs(sol.floor_stress(x) - ref).max() / np.abs(ref).max()


@pytest.mark.parametrize("floor", [Floor.rigid(), Floor.frictionless()], ids=["rigid", "frictionless"])
def test_linear_elasticity_on_aligned_meshes_converges_at_second_order(floor):
    # P2, every element halved (rows doubled, the same refinement rounds and radius, so the
    # size near the load stays proportional to the distance from it): the floor stress
    # converges at the order of P2's stress, 2 (measured from 16 to 32 rows: 1.77 rigid,
    # 2.06 frictionless; the bound is that of the gmsh meshes' test_fem_convergence)
    slab = Slab(2.5, 1.0, Material.lattice(1.0, 1.0), floor=floor)
    force = PointForce(1.0, 90.0)
    x = np.array([0.0, 0.3, 0.6, 1.0])
    coarse = _floor_error(slab, force, AlignedSpec(2.5, 1.0, 16, levels=4, radius=0.4), x)
    fine = _floor_error(slab, force, AlignedSpec(2.5, 1.0, 32, levels=4, radius=0.4), x)
    assert fine < 1e-3
    assert np.log2(coarse / fine) >= 1.5
