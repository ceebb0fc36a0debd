"""The finite-element fields of a solve as files ParaView opens: VTU or XDMF through meshio.

:func:`to_meshio` lays the solution on its own mesh: P2 solutions as quadratic triangles
(``triangle6``: the three vertices, then the midpoints of edges 0-1, 1-2, 2-0, which are
the P2 nodes), every other order on the vertex mesh (linear triangles, the nodal values at
the vertices).  Fields, in the slab's length unit and the force unit of the load
(stresses are 2D, force per unit length; tension positive):

- point data ``displacement`` (n, 3): ``u_x, u_z, 0`` (VTK vectors are 3D), the FE nodal
  values;
- point data ``stress`` (n, 3): ``sxx, szz, sxz`` at each node, the mean over the
  triangles that share it (the FE stress jumps between triangles); a Cosserat solution's
  whole stress has four columns, ``sxx, szz, sxz, szx``;
- cell data ``stress`` (m, 3): at the centroid of each triangle, the FE value there;
- cell data ``region``: 0 slab, 1 substrate.

The stress near the load point is the FE value (finite); the continuum field itself is
singular there (``~1/r``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .solution import ContinuumSolution

#: File suffixes :func:`write_vtk` writes, and meshio's name for each.
FORMATS = {".vtu": "vtu", ".xdmf": "xdmf"}

#: Reference coordinates of the nodes of a ``triangle6`` (VTK / meshio order).
_TRI6 = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]])


def _check(sol):
    if not isinstance(sol, ContinuumSolution):
        raise ValueError(f"sol must be a finite-element ContinuumSolution (continuum.solve), got "
                         f"{type(sol).__name__}: a series solution has no mesh to export")


def _nodes(sol):
    """``(points (n, 2), cells (m, k), kind, dofs (n,))``: the nodes the file carries and the
    scalar dof of each (vertices, then for P2 the edge midpoints)."""
    fe = sol._fe
    bs = fe.basis_s
    mesh = bs.mesh
    order = int(sol.info.get("order", 0))
    vertex_dofs = bs.nodal_dofs[0]
    if order == 2 and bs.facet_dofs.size:
        t2f = mesh.t2f  # skfem's edges of a triangle: (0, 1), (1, 2), (0, 2): VTK's order
        nv = mesh.p.shape[1]
        cells = np.vstack([mesh.t, nv + t2f]).T
        dofs = np.concatenate([vertex_dofs, bs.facet_dofs[0]])
        points = np.vstack([mesh.p.T, mesh.p[:, mesh.facets].mean(axis=1).T])
        return points, cells, "triangle6", dofs
    return mesh.p.T.copy(), mesh.t.T.copy(), "triangle", vertex_dofs


def to_meshio(sol):
    """The solution as a :class:`meshio.Mesh` (see the module docstring for its fields).

    Parameters
    ----------
    sol : ContinuumSolution
        A finite-element solve (:func:`continuum.solve`).

    Returns
    -------
    meshio.Mesh
    """
    import meshio  # a heavy optional dependency, loaded on use

    _check(sol)
    points, cells, kind, dofs = _nodes(sol)
    fe = sol._fe
    u = fe.u
    disp = np.zeros((len(points), 3))
    disp[:, 0] = u[2 * dofs]
    disp[:, 1] = u[2 * dofs + 1]
    m, k = cells.shape
    ref = _TRI6[:k]
    # the stress of each triangle at its own nodes, then averaged over the triangles of a node
    tri = np.repeat(np.arange(m), k)
    X = np.tile(ref.T, (1, m))[:, :, None]
    s_nodes = _element_stress(sol, tri, X)
    count = np.bincount(cells.ravel(), minlength=len(points)).astype(float)
    s_point = np.stack([np.bincount(cells.ravel(), weights=s_nodes[:, c], minlength=len(points))
                        for c in range(s_nodes.shape[1])], axis=1) / count[:, None]
    centre = np.full((2, m, 1), 1.0 / 3.0)
    s_cell = _element_stress(sol, np.arange(m), centre)
    region = np.asarray(sol.mesh.region, dtype=np.int32)
    pts3 = np.column_stack([points, np.zeros(len(points))])
    return meshio.Mesh(pts3, [(kind, cells.astype(np.int64))],
                       point_data={"displacement": disp, "stress": s_point},
                       cell_data={"stress": [s_cell], "region": [region]})


def _element_stress(sol, cells, X):
    """The stress inside the triangles ``cells`` at their reference coordinates ``X``
    (2, n, 1).  A solution whose stress is its own (one-sided, Cosserat: ``(n, 4)``) is
    asked at the point a hair inside the triangle, towards its centroid, so that the
    element search lands in that triangle."""
    if type(sol).stress is ContinuumSolution.stress:
        return sol._stress_in(cells, X)
    t = sol._fe.basis_s.mesh.t[:, cells]
    p = sol._fe.basis_s.mesh.p
    x = X[:, :, 0]
    lam = np.vstack([1.0 - x[0] - x[1], x[0], x[1]])
    lam = (1.0 - 1e-9) * lam + 1e-9 / 3.0
    q = np.einsum("kn,dkn->nd", lam, p[:, t])
    return np.asarray(sol.stress(q), float)


def write_vtk(sol, path) -> Path:
    """Write the FE fields of ``sol`` to ``path`` for ParaView (through meshio).

    Parameters
    ----------
    sol : ContinuumSolution
    path : str or Path
        ``.vtu`` (VTK unstructured grid, one file) or ``.xdmf`` (XDMF, its arrays in the HDF5
        file ``<stem>.h5`` beside it).

    Returns
    -------
    Path
        ``path``.  Read it back with ``meshio.read(path)``: ``point_data["displacement"]``,
        ``point_data["stress"]``, ``cell_data["stress"]``, ``cell_data["region"]``.
    """
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"path must end in one of {', '.join(FORMATS)}, got {str(path)!r}")
    mesh = to_meshio(sol)
    fmt = FORMATS[path.suffix.lower()]
    mesh.write(path, file_format=fmt)  # XDMF: meshio puts the arrays in an HDF5 file (h5py)
    return path
