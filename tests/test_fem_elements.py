"""Lagrange triangles of any order (continuum.elements) and the vectorised assembly
(continuum.assembly): equal to scikit-fem's own elements and quadrature assembly to round-off,
conforming, and converging exponentially in the order on the hp mesh."""

import numpy as np
import pytest
from skfem import (Basis, BilinearForm, ElementTriP1, ElementTriP2, ElementTriP3, ElementTriP4, ElementVector,
                   FacetBasis, LinearForm, MeshTri, asm)

from continuum import Material, PointForce, Slab, series
from continuum import assembly
from continuum.accuracy import dense_floor_x
from continuum.elements import MAX_ORDER, ElementTriPk
from continuum.fem import _coupling_form, _elastic_form, _mass, scalar_facet_dofs
from continuum.solve import solve_once


def _mesh():
    m = MeshTri.init_circle(2)
    p = m.p * np.array([[2.0], [1.0]]) + 0.1 * np.sin(3.0 * m.p[::-1])  # distorted, anisotropic triangles
    return MeshTri(p, m.t)


@pytest.mark.parametrize("k, theirs", [(1, ElementTriP1), (2, ElementTriP2), (3, ElementTriP3), (4, ElementTriP4)])
def test_the_element_of_order_k_is_scikit_fems(k, theirs):
    ours, ref = ElementTriPk(k), theirs()
    assert np.array_equal(ours.doflocs, ref.doflocs)
    assert (ours.nodal_dofs, ours.facet_dofs, ours.interior_dofs) == (ref.nodal_dofs, ref.facet_dofs, ref.interior_dofs)
    X = np.random.default_rng(1).random((2, 40)) * 0.5
    for i in range(len(ref.doflocs)):
        (a, da), (b, db) = ours.lbasis(X, i), ref.lbasis(X, i)
        assert np.max(np.abs(a - b)) < 1e-12 and np.max(np.abs(da - db)) < 1e-11


@pytest.mark.parametrize("k", [5, 6, 7])
def test_high_orders_interpolate_and_conform(k):
    e = ElementTriPk(k)
    # Lagrange: phi_i(node_j) = delta_ij
    V = np.array([e.lbasis(e.doflocs.T, i)[0] for i in range(len(e.doflocs))])
    assert np.max(np.abs(V - np.eye(len(V)))) < 1e-11
    # a polynomial of degree k is interpolated exactly, and the interpolant is one continuous
    # function: the same value from the two triangles on either side of every interior edge
    m = _mesh()
    b = Basis(m, e, intorder=1)

    def f(x, y):
        return x**k - 2.0 * x * y ** (k - 1) + y**2 + 1.0

    u = f(*b.doflocs)
    rng = np.random.default_rng(2)
    pts = np.array([[0.3, -0.2], [0.9, 0.1], [-1.1, 0.35]]).T + 0.01 * rng.standard_normal((2, 3))
    assert np.max(np.abs(b.probes(pts) @ u - f(*pts))) < 1e-10
    inner = np.flatnonzero(m.f2t[1] >= 0)
    for side in (0, 1):
        fb = FacetBasis(m, e, facets=inner, side=side)
        vals = np.asarray(fb.interpolate(u)[0])
        if side == 0:
            first = vals
    assert np.max(np.abs(first - vals)) < 1e-10


@pytest.mark.parametrize("k", [1, 2, 3, 4, 5, 6])
def test_vectorised_assembly_is_scikit_fems(k):
    m = _mesh()
    e = ElementTriPk(k)
    bu = Basis(m, ElementVector(e), intorder=2 * k)
    bs = Basis(m, e, intorder=1)
    C = np.array([[3.0, 1.2, 0.3], [1.2, 2.0, -0.2], [0.3, -0.2, 0.9]])  # with couplings C16, C26
    half = np.arange(0, m.t.shape[1], 2)
    for elements in (None, half):
        ref = asm(_elastic_form(C), bu if elements is None else Basis(m, ElementVector(e), intorder=2 * k,
                                                                      elements=elements))
        ours = assembly.elastic_matrix(m, e, bs.element_dofs, C, bu.N, elements=elements)
        assert abs(ref - ours).max() <= 1e-13 * abs(ref).max()
    if k >= 2:
        ep = ElementTriPk(k - 1)
        bp = Basis(m, ep, quadrature=bu.quadrature)
        B, M = assembly.coupling_matrices(m, e, bs.element_dofs, ep, bp.element_dofs, [0.6, 0.8], bu.N, bp.N)
        B0, M0 = asm(_coupling_form([0.6, 0.8]), bu, bp), asm(_mass, bp)
        assert abs(B - B0).max() <= 1e-13 * abs(B0).max() and abs(M - M0).max() <= 1e-13 * abs(M0).max()
    load = asm(LinearForm(lambda v, w: v), Basis(m, e, intorder=2 * k))
    assert np.max(np.abs(assembly.load_vector(m, e, bs.element_dofs, bs.N) - load)) <= 1e-15
    facets = m.boundary_facets()
    trace = assembly.EdgeTrace(m, e, bs.element_dofs, facets)
    Mf = asm(BilinearForm(lambda u, v, w: u * v), FacetBasis(m, e, facets=facets))
    assert abs(trace.mass(bs.N) - Mf).max() <= 1e-14
    # the block of the facets' own dofs, built without the whole matrix
    on = scalar_facet_dofs(bs, facets)
    assert abs(trace.mass(bs.N, on) - Mf.tocsr()[on][:, on]).max() <= 1e-14


def test_edge_trace_probes_are_point_values():
    # a mesh of the slab's floor: the trace evaluated from the edges alone equals skfem's probes
    m = MeshTri.init_tensor(np.linspace(-1.0, 1.0, 7), np.linspace(0.0, 0.5, 3))
    e = ElementTriPk(6)
    b = Basis(m, e, intorder=1)
    floor = np.flatnonzero(np.all(np.abs(m.p[1, m.facets]) < 1e-12, axis=0))
    u = np.random.default_rng(3).standard_normal(b.N)
    x = np.linspace(-1.0, 1.0, 101)
    trace = assembly.EdgeTrace(m, e, b.element_dofs, floor)
    ours = trace.probes(x, b.N) @ u
    theirs = b.probes(np.vstack([np.clip(x, -1 + 1e-13, 1 - 1e-13), np.zeros_like(x)])) @ u
    assert np.max(np.abs(ours - theirs)) < 1e-9 * np.max(np.abs(u))
    # the evaluation from each edge's own k + 1 functions: the same values to round-off
    assert np.max(np.abs(trace.evaluate(x, u) - ours)) <= 1e-13 * np.max(np.abs(u))
    # and evaluated without the matrix
    assert np.max(np.abs(trace.evaluate(x, u) - ours)) < 1e-13 * np.max(np.abs(u))


def test_bad_orders_are_refused():
    for k in (0, MAX_ORDER + 1, 2.5, True):
        with pytest.raises(ValueError, match="element order"):
            ElementTriPk(k)


def test_the_error_falls_exponentially_in_the_order_on_the_hp_mesh():
    # against the independent series, on one geometric mesh (layers cut at the load): each of
    # P3, P5, P6 several times more accurate than the order before it (measured 4.0e-3, 9.6e-5,
    # 7.5e-6 at resolution 1)
    slab = Slab(4.0, 1.0, Material.isotropic(1.0, 0.3))
    f = PointForce(1.0, 80.0)
    err = {}
    for k in (3, 5, 6):
        sol = solve_once(slab, f, k, 1.0, family="hp")
        x = dense_floor_x(slab, sol, order=k, uniform=4001)
        ref = series.floor_stress(slab, f, x)
        err[k] = np.max(np.abs(sol.floor_stress(x) - ref)) / np.max(np.abs(ref))
        spec = sol.mesh.spec
        assert sol.info["mesh_family"] == "hp" and spec.load_layers >= 2
        assert sol.info["h_min"] == pytest.approx(spec.h_min * spec.layer_ratio ** spec.load_layers)
    assert err[5] < err[3] / 10 and err[6] < err[5] / 3 and err[6] < 1e-4


@pytest.mark.parametrize("floor, walls, mixed", [("winkler", "free", False), ("substrate", "clamped", False),
                                                  ("rigid", "roller", False), ("winkler", "free", True),
                                                  ("substrate", "clamped", True), ("rigid", "roller", True)])
@pytest.mark.parametrize("order", [4, 5])  # the interior blocks by row sweeps (P4) and by LAPACK (P5)
def test_condensing_the_interior_dofs_changes_nothing(floor, walls, mixed, order):
    # the condensed system (vertex and edge dofs; mixed: and the pressures) against the full one,
    # with gravity, a soft floor's deflated rigid modes (free walls), a substrate region (mixed:
    # nearly incompressible too), clamped walls
    from continuum import Floor
    from continuum.fem import assemble_and_solve
    from continuum.resolution import mesh_spec
    from meshes import slab_mesh

    sub = Material.isotropic(0.5, 0.49) if mixed else Material.lattice(0.5, 1.0)
    fl = {"winkler": Floor.winkler(0.5, 0.2), "substrate": Floor.substrate(sub, 0.4), "rigid": Floor.rigid()}[floor]
    mat = Material.isotropic(1.0, 0.49) if mixed else Material.orthotropic(3.0, 1.0, 0.5, 0.4)
    slab = Slab(3.0, 1.0, mat, floor=fl, walls=walls, gravity=0.3)
    mesh = slab_mesh(mesh_spec(slab, 0.8, order=5, family="hp"))
    f = PointForce(1.0, 70.0)
    full = assemble_and_solve(slab, f, mesh, order=order, condense=False)
    cond = assemble_and_solve(slab, f, mesh, order=order, condense=True)
    assert cond.regions[0].condensed is not None and full.regions[0].condensed is None
    assert cond.formulation == full.formulation == ("mixed" if mixed else "displacement")
    scale = np.max(np.abs(full.u))
    assert np.max(np.abs(cond.u - full.u)) <= 1e-10 * scale
    assert np.max(np.abs(cond.x - full.x)) <= 1e-10 * np.max(np.abs(full.x))  # the pressures too
    assert np.max(np.abs(cond.u_strain - full.u_strain)) <= 1e-10 * np.max(np.abs(full.u_strain))
    assert np.max(np.abs(cond.reaction - full.reaction)) <= 1e-10 * np.max(np.abs(full.reaction))
    assert cond.check["imbalance"] <= 1e-10 and full.check["imbalance"] <= 1e-10  # balance to round-off


@pytest.mark.parametrize("k", [2, 5, 7])
def test_on_edge_are_the_functions_alive_on_each_edge(k):
    # ElementTriPk.on_edge, from the multi-indices, against the values on each reference edge
    e = ElementTriPk(k)
    s = np.linspace(0.05, 0.95, 9)
    for le, (a, b) in enumerate(((0, 1), (1, 2), (0, 2))):
        ends = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        X = (ends[a] + s[:, None] * (ends[b] - ends[a])).T
        alive = np.flatnonzero(np.abs(e.values(X)).max(axis=1) > 1e-12)
        assert np.array_equal(e.on_edge(le), alive) and len(alive) == k + 1
