"""The one-sided continuum's load spread over a width (continuum.solve(..., load_width)): the
load vector pushes at every vertex with the force as its resultant, the floor response
converges under mesh refinement at a fixed width (where the point force's does not), the
width -> 0 limit is the mesh's point-force answer, and the Newton iteration that stalled on a
spread load converges with the energy falling at every step."""

import math

import numpy as np
import pytest
from skfem import ElementTriP2, ElementVector, MeshTri

from continuum import Floor, Material, PointForce, Slab, fem, load, solve
from continuum.resolution import mesh_spec
from meshes import slab_mesh

ROW = math.sqrt(3.0) / 2


def _slab(rows):
    """The paper's geometry (L/h = 3.19, F / (g h^2) = 0.21) at ``rows`` rows: h = (rows - 1) sqrt(3)/2 d."""
    h = (rows - 1) * ROW
    return (Slab(width=float(round(80.0 / (29 * ROW) * h)), height=h,
                 material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0 / ROW),
            PointForce(150.0 * ((rows - 1) / 29) ** 2))


@pytest.mark.parametrize("profile", fem.LOAD_PROFILES)
def test_spread_load_pushes_at_every_vertex_with_the_force_as_resultant(profile):
    sl, _ = _slab(10)
    mesh = slab_mesh(mesh_spec(sl, 0.5, order=2, load_width=1.3))
    sk = MeshTri(np.ascontiguousarray(mesh.points.T), np.ascontiguousarray(mesh.triangles.T))
    from skfem import Basis
    basis = Basis(sk, ElementVector(ElementTriP2()))
    top = fem.facets_of(sk, mesh.boundaries["top"])
    force = PointForce(2.0, 60.0)
    F = fem.spread_load(force, 1.3, sk, basis, top, basis.N, profile)
    fx, fz = F[0::2], F[1::2]
    # every share has the force's direction (a push, as a particle's), on vertices only
    assert np.all(fx >= 0) and np.all(fz <= 0) and np.count_nonzero(fz) >= 3
    assert not np.any(F[basis.nodal_dofs.max() + 1:])
    assert abs(fx.sum() - force.fx) <= 1e-14 * force.magnitude
    assert abs(fz.sum() - force.fz) <= 1e-14 * force.magnitude
    # the moment about x = 0 of a symmetric profile vanishes; each vertex's share is the
    # profile against its hat, checked by an independent fine midpoint rule
    xv = basis.doflocs[0, 1::2]
    assert abs(np.dot(xv, fz)) <= 1e-14 * force.magnitude
    x = np.linspace(-0.65, 0.65, 2_000_001)
    xm, dx = 0.5 * (x[1:] + x[:-1]), x[1] - x[0]
    nodes = np.flatnonzero(fz)
    pts = np.sort(sk.p[0, np.unique(sk.facets[:, top])])
    for dof in nodes[:4]:
        xi = xv[dof]
        i = np.searchsorted(pts, xi)
        left, right = pts[max(i - 1, 0)], pts[min(i + 1, len(pts) - 1)]
        hat = np.clip(np.minimum((xm - left) / (xi - left), (right - xm) / (right - xi)), 0.0, 1.0)
        share = np.sum(fem.load_profile(xm, 1.3, profile) * hat) * dx
        assert fz[dof] / force.fz == pytest.approx(share, abs=1e-6)


def _levels(load_width, resolutions=(0.25, 0.5, 1.0)):
    sl, force = _slab(10)
    x = np.linspace(-sl.width / 2, sl.width / 2, 4001)
    out = []
    for r in resolutions:
        s = solve(sl, force, order=2, resolution=r, load_width=load_width)
        out.append((s, -s.floor_stress(x) - sl.gravity * sl.height))
    return out


def test_the_floor_response_converges_under_mesh_refinement_at_a_fixed_width():
    # 10 rows, load uniform over one lattice spacing (the default): the largest difference of
    # the floor response between successive levels (every element halved) falls by about 2
    # (measured: 3.7e-2, 1.8e-2 of its peak); the point force on the same meshes does not
    # converge (4.5e-2, 6.2e-2: the element size at the load acts as its width)
    levels = _levels(None)
    assert all(s.info["load"] == {"width": 1.0, "profile": "uniform", "unit": "lattice spacing d (the slab's "
                                  "length unit)"} for s, _ in levels)
    r = [resp for _, resp in levels]
    peak = r[-1].max()
    d1, d2 = np.abs(r[0] - r[1]).max() / peak, np.abs(r[1] - r[2]).max() / peak
    assert math.log2(d1 / d2) >= 0.6 and d2 < 2.5e-2
    point = _levels(0.0)
    p = [resp for _, resp in point]
    e1, e2 = np.abs(p[0] - p[1]).max() / peak, np.abs(p[1] - p[2]).max() / peak
    assert e2 > e1  # the point force: no convergence
    assert all(s.info["load"]["profile"] == "point" and s.info["load"]["width"] == 0.0 for s, _ in point)


def test_a_load_narrower_than_the_element_tends_linearly_to_the_mesh_point_force_answer():
    # below the element size at the load the spread load is lumped onto the load vertex and
    # its neighbours in shares proportional to the width: the answer tends to the point
    # force's on that mesh, which itself depends on the mesh (no limit: continuum.one_sided)
    sl, force = _slab(10)
    x = np.linspace(-sl.width / 2, sl.width / 2, 2001)
    hmin = 0.2
    point = solve(sl, force, order=2, resolution=0.25, h_min=hmin, load_width=0.0).floor_stress(x)
    diffs = [np.abs(solve(sl, force, order=2, resolution=0.25, h_min=hmin, load_width=w).floor_stress(x)
                    - point).max() for w in (1e-2 * hmin, 1e-3 * hmin)]
    assert 0.05 <= diffs[1] / diffs[0] <= 0.2
    assert diffs[0] <= 1e-2 * np.abs(point).max()


def test_the_spread_load_that_stalled_newton_converges_with_the_energy_falling():
    # the paper's case at resolution 0.25 (elements of 0.4 d at the load): a uniform load of
    # width d with the element's consistent P2 load pulled the top surface up at the load's
    # ends and the energy fell without bound (residual stuck at 4e-3); lumped onto the
    # vertices it pushes everywhere and balances
    sl, force = _slab(30)
    s = solve(sl, force, order=2, resolution=0.25)
    nt = s.info["newton"]
    assert nt["residual"][-1] <= 1e-10 and nt["iterations"] <= 60
    E = np.array(nt["energy"])
    assert np.all(np.diff(E) <= 1e-13 * np.abs(E).max())
    total = force.magnitude + sl.gravity * sl.height * sl.width
    assert abs(s.floor_force + total) <= 1e-10 * total
    # the paper's double peak, its centre at the 30-row network's 0.12
    x = np.linspace(0.0, sl.width / 2, 801)
    resp = -s.floor_stress(x) - sl.gravity * sl.height
    assert 0.38 <= x[np.argmax(resp)] / sl.height <= 0.46
    assert 0.05 <= resp[0] / resp.max() <= 0.2


def test_load_width_refusals():
    sl, force = _slab(10)
    allowed = r"load_width must be 0 \(the point force\) or in \[1e-6 h, L\]"
    for bad in (-1.0, 2 * sl.width, 1e-9, -1e-9):  # each refusal names the whole allowed set
        with pytest.raises(ValueError, match=allowed):
            solve(sl, force, load_width=bad)
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValueError, match="load_width must be finite"):
            solve(sl, force, load_width=bad)
    with pytest.raises(ValueError, match="load_width"):
        solve(sl, force, load_width="1")
    lin = Slab(width=4.0, height=1.0, material=Material.lattice(1.0, 1.0), floor=Floor.rigid())
    with pytest.raises(ValueError, match="load_width=1: a spread load is for a one-sided material"):
        solve(lin, PointForce(1.0), load_width=1.0)
    with pytest.raises(ValueError, match="a spread load is for a one-sided material"):
        solve(lin, PointForce(1.0), load_width=-1.0)
    assert load.load_width_of(lin) == 0.0 and load.load_width_of(sl) == load.ONE_SIDED_LOAD_WIDTH


@pytest.mark.parametrize("intorder", [None, "exact"])
def test_a_pull_on_the_free_surface_is_refused_as_a_mechanism_within_a_few_steps(intorder):
    # a load pulling a top vertex up (as the consistent P2 load of a traction varying within a
    # facet pulls its end vertices) has no equilibrium in a tension-free material: the energy
    # falls only linearly along a full step that changes nothing else and is repeated for
    # ever, which the iteration refuses within a few steps instead of after max_iterations
    # (integrated exactly, the cut elements move a little at each step: the force changes by
    # about 1e-4 of itself, still far from what a balancing step does)
    from continuum import one_sided
    from continuum.single import solve_once

    sl, force = _slab(10)
    s = solve_once(sl, force, 2, 0.25, one_sided_options={} if intorder is None else {"intorder": intorder})
    en, fe = s._state["energy"], s._fe
    top = fem.facets_of(fe.skmesh, s.mesh.boundaries["top"])
    F = fem.slab_load(sl, one_sided._NoForce, s.mesh, fe.skmesh, fe.basis_u.elem, fe.basis_u, None, en.n_u)
    F += fem.spread_load(force, 1.0, fe.skmesh, fe.basis_u, top, en.n_u, "uniform")
    vertices = np.unique(fe.skmesh.facets[:, top])
    pulled = vertices[np.argmin(np.abs(s.mesh.points[vertices, 0] - 1.5))]
    F[fe.basis_u.nodal_dofs[1, pulled]] += 1e-2 * force.magnitude
    with pytest.raises(one_sided.OneSidedConvergenceError, match="no stable equilibrium") as err:
        one_sided._newton(en, F, np.zeros(en.n_u), None, one_sided._Factors(en, "auto"), 1e-10, 500, "a pull")
    assert "full steps left the open/closed set" in str(err.value)
    tr = err.value.trace
    assert tr["iterations"] <= 60 and tr["residual"][-1] > 1e-3
    assert np.all(np.diff(tr["energy"]) <= 1e-13 * np.abs(tr["energy"]).max())


SCENE = """
[scene]
name = "tiny-one-sided"
models = ["continuum", "micro"]
outputs = ["floor_profile"]
[material]
kind = "lattice"
K1 = 1.0
K2 = 1.0
[load]
magnitude = 1.0
gravity = 0.05
[micro]
rows = 6
aspect = 2.0
one_sided = true
[continuum]
resolution = 0.3
"""


def test_a_one_sided_scene_spreads_the_continuum_load_over_one_lattice_spacing(tmp_path):
    from compare import pipeline
    from slab import plan, scene

    p = tmp_path / "s.toml"
    p.write_text(SCENE)
    paired = pipeline.run(plan.make_plan(scene.load(str(p))).pairing)
    c = paired.continuum
    assert c.info["load"]["width"] == load.ONE_SIDED_LOAD_WIDTH and c.info["load"]["profile"] == "uniform"
    # the element size at the load resolves it (ten elements across at resolution 1)
    assert c.info["h_min"] <= 0.1 * load.ONE_SIDED_LOAD_WIDTH / 0.3 + 1e-12
    # the continuum carries what the network's floor does
    assert c.floor_force == pytest.approx(paired.sol.floor_forces()[1].sum(), rel=1e-9)
