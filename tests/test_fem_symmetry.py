"""The mirror-symmetric solve (continuum.symmetry): the half mesh's symmetric and antisymmetric
parts give the whole mesh's solution to round-off, for every floor, wall kind and formulation."""

import numpy as np
import pytest

from continuum import Floor, Material, PointForce, Slab, single
from continuum.accuracy import dense_floor_x
from continuum.fem import assemble_and_solve
from continuum.symmetry import Mirror

POINTS = np.array([[0.3, 0.5], [-1.2, 0.2], [1.7, 0.9], [0.0, 0.4]])


def _both(monkeypatch, slab, force, order, family="graded"):
    """The solve on the whole mesh and the default (mirrored) one, same slab and mesh."""
    out = []
    for mirror in (False, None):
        monkeypatch.setattr(single, "assemble_and_solve",
                            lambda *a, mirror=mirror, **k: assemble_and_solve(*a, mirror=mirror, **k))
        out.append(single.solve_once(slab, force, order, 1.0, family=family))
    return out


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(a)))


@pytest.mark.parametrize("material, floor, walls, angle, order, gravity", [
    (Material.isotropic(1.0, 0.3), Floor.rigid(), "roller", 80.0, 6, 0.0),
    (Material.lattice(0.1, 1.0), Floor.winkler_scaled(0.3, 0.3), "free", 75.0, 3, 0.5),
    (Material.isotropic(1.0, 0.49), Floor.substrate(Material.isotropic(0.3, 0.3), 0.5), "clamped", 60.0, 4, 0.2),
    (Material.isotropic(1.0, 0.3), Floor.substrate(Material.isotropic(0.3, 0.49), 0.5), "roller", 90.0, 1, 0.3),
    (Material.lattice(1.0, 1.0), Floor.frictionless(), "free", 90.0, 2, 0.0),
    (Material.isotropic(1.0, 0.49), Floor.rigid(), "roller", 70.0, 2, 0.0),
])
def test_the_half_mesh_solve_is_the_whole_mesh_solve(monkeypatch, material, floor, walls, angle, order, gravity):
    slab = Slab(4.0, 1.0, material, floor=floor, walls=walls, gravity=gravity)
    whole, half = _both(monkeypatch, slab, PointForce(1.0, angle), order)
    assert "mirror_parts" not in whole.info["check"]
    # an oblique force has both parts, a vertical one only the symmetric part
    assert half.info["check"]["mirror_parts"] == (1 if angle == 90.0 else 2)
    x = dense_floor_x(slab, whole, uniform=301)
    assert _rel(whole.floor_stress(x), half.floor_stress(x)) < 1e-10
    assert _rel(whole.stress(POINTS), half.stress(POINTS)) < 1e-10
    assert abs(whole.floor_force - half.floor_force) < 1e-10
    # the mirrored solve checks itself as the whole one does: its reactions balance the load
    assert half.info["check"]["imbalance"] < 1e-9


def test_a_vertical_force_gives_a_symmetric_field(monkeypatch):
    slab = Slab(4.0, 1.0, Material.lattice(1.0, 1.0), floor=Floor.winkler_scaled(0.3, 0.3), walls="clamped")
    _, half = _both(monkeypatch, slab, PointForce(1.0, 90.0), 3)
    p = np.array([[0.7, 0.3], [1.5, 0.8]])
    s, m = half.stress(p), half.stress(p * [-1.0, 1.0])
    # sxx, szz even in x, sxz odd
    assert np.allclose(s[:, :2], m[:, :2], rtol=1e-10, atol=1e-12)
    assert np.allclose(s[:, 2], -m[:, 2], rtol=1e-10, atol=1e-12)


def test_a_material_with_couplings_is_solved_on_the_whole_mesh():
    m = Material.lattice(1.0, 1.0).rotated(20.0)
    assert m.has_couplings
    sol = single.solve_once(Slab(4.0, 1.0, m), PointForce(1.0, 90.0), 3, 1.0)
    assert "mirror_parts" not in sol.info["check"]
    assert sol.info["check"]["imbalance"] < 1e-9


def test_the_mirror_refuses_nodes_that_are_not_mirror_images():
    x = np.array([-1.0, 0.0, 1.0 + 1e-6])
    loc = np.vstack([x, np.zeros(3)])
    with pytest.raises(ValueError, match="mirror"):
        Mirror(3, [(loc, np.arange(3)[:, None], [1.0], [1])], 1.0)
    # mirror images: the left node maps to the right one, the axis node to itself
    mir = Mirror(3, [(np.vstack([[-1.0, 0.0, 1.0], np.zeros(3)]), np.arange(3)[:, None], [1.0], [1])], 1.0)
    assert list(mir.image) == [2, 1, 0]


def test_points_on_a_rounding_boundary_are_still_matched():
    # the sorted match rounds to the tolerance: an image a round-off away across a rounding
    # boundary falls back to the k-d tree
    tol = 1e-9
    z = np.array([0.5 * tol, 0.0, 0.0, 0.0, 0.5 * tol * (1 + 1e-9)])  # rounds to 0 and to 1
    loc = np.vstack([[-1.0, -2.0, 0.0, 2.0, 1.0], z])
    mir = Mirror(5, [(loc, np.arange(5)[:, None], [1.0], [1])], 1.0)
    assert list(mir.image) == [4, 3, 2, 1, 0]


def test_a_mesh_with_elements_across_the_axis_is_solved_whole():
    # the lattice-aligned meshes have triangles across x = 0: no half mesh, the whole one
    from continuum.solution import ContinuumSolution
    from meshes import AlignedSpec, aligned_mesh
    slab = Slab(2.5, 1.0, Material.lattice(1.0, 1.0))
    mesh = aligned_mesh(AlignedSpec(2.5, 1.0, 8, levels=2, radius=0.4))
    fe = assemble_and_solve(slab, PointForce(1.0, 90.0), mesh, order=2)
    assert "mirror_parts" not in fe.check and fe.check["imbalance"] < 1e-9
    sol = ContinuumSolution(slab, PointForce(1.0, 90.0), mesh, fe, {})
    assert abs(sol.floor_force + 1.0) < 1e-9
