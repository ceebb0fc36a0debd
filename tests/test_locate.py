"""Point location in triangular meshes (meshes.locate) and the FE fields evaluated through it."""

import numpy as np

import continuum
from meshes import MeshSpec, TriangleLocator, slab_mesh


def _inside(p, t, cells, pts, tol=1e-9):
    """Independent check: the barycentric coordinates of each point in its triangle, by Cramer."""
    a, b, c = (p[:, t[i, cells]].T for i in range(3))
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    l1 = ((pts[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (pts[:, 1] - a[:, 1])) / det
    l2 = ((b[:, 0] - a[:, 0]) * (pts[:, 1] - a[:, 1]) - (pts[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
    return np.minimum(np.minimum(l1, l2), 1 - l1 - l2) >= -tol


def _graded():
    m = slab_mesh(MeshSpec(width=4.0, height=1.0, h_min=1e-4, h_max=0.5, grading=0.6))
    return m.points.T, m.triangles.T


def test_every_point_is_found_in_a_triangle_that_holds_it():
    p, t = _graded()
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-2, 2, 20000), rng.uniform(0, 1, 20000)])
    # points crowding the load, where triangles 1e-4 across meet large ones
    pts = np.vstack([pts, np.column_stack([rng.normal(0, 3e-3, 2000), 1 - np.abs(rng.normal(0, 3e-3, 2000))])])
    cells = TriangleLocator(p, t)(pts)
    assert np.all(cells >= 0)
    assert np.all(_inside(p, t, cells, pts))


def test_nodes_and_edge_midpoints_are_found_and_outside_points_are_not():
    p, t = _graded()
    mid = 0.5 * (p[:, t[0]] + p[:, t[1]]).T
    pts = np.vstack([p.T, mid])
    cells = TriangleLocator(p, t)(pts)
    assert np.all(cells >= 0) and np.all(_inside(p, t, cells, pts))
    out = TriangleLocator(p, t)(np.array([[0.0, 1.0 + 1e-3], [2.5, 0.5], [0.0, -0.01]]))
    assert np.all(out == -1)


def test_fallback_passes_find_points_whose_nearest_centroids_are_all_elsewhere():
    # one large triangle beside a fan of tiny ones around its vertex (0, 0): a point inside the
    # large triangle near that vertex has only tiny triangles among its nearest centroids
    n = 200
    ang = np.linspace(np.pi / 2, 2 * np.pi, n)
    ring = 1e-3 * np.column_stack([np.cos(ang), np.sin(ang)])
    p = np.vstack([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], ring]).T
    t = [[0, 1, 2]] + [[0, 3 + i, 4 + i] for i in range(n - 1)]
    t = np.array(t).T
    pts = np.array([[2e-3, 2e-3], [0.3, 0.3], [-5e-4, -5e-4]])
    cells = TriangleLocator(p, t)(pts)
    assert cells[0] == 0 and cells[1] == 0 and cells[2] > 0
    assert np.all(_inside(p, t, cells, pts))


def test_bulk_stress_equals_scikit_fem_element_finder_evaluation():
    slab = continuum.Slab(width=4.0, height=1.0, material=continuum.Material.lattice(1.0, 0.5))
    sol = continuum.solve(slab, continuum.PointForce(1.0, 60.0))
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-2, 2, 300), rng.uniform(0, 1, 300)])
    b = sol._fe.basis_u
    cells = b.mesh.element_finder(mapping=b.mapping)(pts[:, 0], pts[:, 1])
    X = b.mapping.invF(pts.T[:, :, None], tind=cells)
    np.testing.assert_allclose(sol.stress(pts), sol._stress_in(cells, X), rtol=0, atol=1e-12)
