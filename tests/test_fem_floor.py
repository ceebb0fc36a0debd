"""Balance laws and symmetries of the finite-element solution, to round-off; limits of the floors."""

import numpy as np
import pytest

from continuum import Floor, Material, PointForce, Slab, series, solve

MAT = Material.lattice(1.0, 1.0)


@pytest.mark.parametrize("floor", [Floor.rigid(), Floor.frictionless(), Floor.winkler(3.0, 1.0),
                                   Floor.substrate(Material.isotropic(2.0, 0.3), 0.4)],
                         ids=["rigid", "frictionless", "winkler", "substrate"])
@pytest.mark.parametrize("order", [1, 2])
def test_floor_reactions_balance_the_applied_vertical_force(floor, order):
    slab = Slab(3.0, 1.0, Material.lattice(0.5, 1.0), floor=floor, walls="roller")
    force = PointForce(2.5, 70.0)
    sol = solve(slab, force, order=order, resolution=0.5)
    # sum of nodal reactions (roller walls carry no vertical force)
    assert sol.floor_reaction == pytest.approx(-force.fz, rel=1e-12)
    # and the recovered traction integrates to the same, exactly (Gauss-Legendre on each edge)
    x, w = np.polynomial.legendre.leggauss(8)
    xs = np.unique(sol.mesh.points[sol.mesh.boundaries["floor"].ravel(), 0])
    a, b = xs[:-1], xs[1:]
    pts = (0.5 * (b - a)[:, None] * (x + 1) + a[:, None]).ravel()
    integral = np.sum(sol.floor_stress(pts).reshape(len(a), -1) * w * 0.5 * (b - a)[:, None])
    assert integral == pytest.approx(force.fz, rel=1e-11)


def test_gravity_adds_the_weight_to_the_floor_force():
    slab = Slab(3.0, 1.0, MAT, gravity=0.7)
    sol = solve(slab, PointForce(1.0, 90.0), resolution=0.5)
    assert sol.floor_reaction == pytest.approx(1.0 + 0.7 * 3.0 * 1.0, rel=1e-12)


def test_vertical_force_gives_a_symmetric_response():
    slab = Slab(3.0, 1.0, Material.orthotropic(3.0, 1.0, 0.5, 0.4), floor=Floor.winkler(2.0, 0.5))
    sol = solve(slab, PointForce(1.0, 90.0), resolution=0.5)
    x = np.linspace(0.0, 1.5, 31)
    s = sol.floor_stress(x)
    assert np.max(np.abs(sol.floor_stress(-x) - s)) <= 1e-12 * np.max(np.abs(s))
    pts = np.array([[0.3, 0.4], [1.1, 0.8], [0.7, 0.05]])
    a, b = sol.stress(pts), sol.stress(pts * [-1, 1])
    assert np.allclose(a * [1, 1, -1], b, rtol=0, atol=1e-11 * np.abs(a).max())
    u, v = sol.displacement(pts), sol.displacement(pts * [-1, 1])
    assert np.allclose(u * [-1, 1], v, rtol=0, atol=1e-11 * np.abs(u).max())


@pytest.mark.parametrize("angle", [30.0, 60.0, 85.0])
def test_mirror_symmetry_between_angle_and_its_supplement(angle):
    slab = Slab(3.0, 1.0, Material.lattice(0.3, 1.0), floor=Floor.rigid(), walls="clamped")
    a = solve(slab, PointForce(1.0, angle), resolution=0.5)
    b = solve(slab, PointForce(1.0, 180.0 - angle), resolution=0.5)
    x = np.linspace(-1.5, 1.5, 41)
    s = a.floor_stress(x)
    assert np.max(np.abs(b.floor_stress(-x) - s)) <= 1e-11 * np.max(np.abs(s))


def test_winkler_floor_tends_to_the_rigid_floor():
    slab = Slab(3.0, 1.0, MAT)
    x = np.array([0.0, 0.5, 1.0])
    rigid = solve(slab, order=3).floor_stress(x)
    diffs = []
    for k in (1e2, 1e4, 1e6):
        wink = solve(Slab(3.0, 1.0, MAT, floor=Floor.winkler(k, k)), order=3).floor_stress(x)
        diffs.append(np.max(np.abs(wink - rigid)) / np.max(np.abs(rigid)))
    # the difference falls like 1/k (the floor's compliance) until the discretisation error
    assert diffs[0] > 1e-3 and diffs[1] < diffs[0] / 50 and diffs[2] < 1e-4


def test_substrate_of_the_slab_material_matches_a_thicker_slab():
    m = Material.isotropic(1.0, 0.3)
    x = np.array([0.0, 0.4, 0.9])
    layered = solve(Slab(3.0, 1.0, m, floor=Floor.substrate(m, 0.5)), order=3)
    thick = solve(Slab(3.0, 1.5, m), order=3)
    # the interface stress of the layered slab is the stress at height 0.5 of the thick slab
    s_layer = layered.floor_stress(x)
    s_thick = thick.stress(np.column_stack([x, np.full_like(x, 0.5)]))[:, 1]
    assert np.max(np.abs(s_layer - s_thick)) < 2e-4 * np.max(np.abs(s_thick))
    # and its base carries what the thick slab's floor carries
    ref = series.floor_stress(Slab(3.0, 1.5, m), PointForce(), x)
    assert np.max(np.abs(thick.floor_stress(x) - ref)) < 2e-4 * np.max(np.abs(ref))


def test_free_walls_on_a_frictionless_floor_remove_the_rigid_mode():
    slab = Slab(3.0, 1.0, MAT, floor=Floor.frictionless(), walls="free")
    sol = solve(slab, order=3)
    assert sol.info["n_dofs"] > 0
    x = np.linspace(-1.5, 1.5, 61)
    s = sol.floor_stress(x)
    assert np.all(np.isfinite(s)) and sol.floor_reaction == pytest.approx(1.0, rel=1e-12)
    # the horizontal translation is fixed by a zero mean floor u_x; symmetric field
    floor_nodes = np.unique(sol.mesh.boundaries["floor"].ravel())
    ux = sol.displacement(sol.mesh.points[floor_nodes])[:, 0]
    assert abs(ux.mean()) < 1e-12 * np.abs(ux).max()
    assert np.max(np.abs(sol.floor_stress(-x) - s)) < 1e-11
    # far from the walls, free and roller walls give the same floor stress (wide slab)
    xc = np.linspace(-1.0, 1.0, 21)
    free = solve(Slab(16.0, 1.0, MAT, floor=Floor.frictionless(), walls="free"), order=3, resolution=0.7)
    roller = series.floor_stress(Slab(16.0, 1.0, MAT, floor=Floor.frictionless()), PointForce(), xc)
    assert np.max(np.abs(free.floor_stress(xc) - roller)) < 1e-3 * np.max(np.abs(roller))
    # the same with a Winkler floor without friction
    w = solve(Slab(3.0, 1.0, MAT, floor=Floor.winkler(5.0, 0.0), walls="free"), order=2, resolution=0.5)
    assert w.floor_reaction == pytest.approx(1.0, rel=1e-9)


def test_oblique_force_with_nothing_to_balance_it_is_refused():
    slab = Slab(3.0, 1.0, MAT, floor=Floor.frictionless(), walls="free")
    with pytest.raises(ValueError, match="no static equilibrium"):
        solve(slab, PointForce(1.0, 60.0))


def test_winkler_floor_stress_is_kn_times_the_floor_displacement():
    slab = Slab(3.0, 1.0, MAT, floor=Floor.winkler(3.0, 1.0))
    sol = solve(slab, PointForce(1.0, 60.0), resolution=0.5)
    x = np.linspace(-1.5, 1.5, 31)
    assert np.max(np.abs(sol.floor_stress(x) - 3.0 * sol.floor_displacement(x))) < 1e-13


def _edge_quadrature(sol, name, n=8):
    """Gauss-Legendre points and weights on the boundary edges of group ``name``."""
    e = sol.mesh.boundaries[name]
    a, b = sol.mesh.points[e[:, 0]], sol.mesh.points[e[:, 1]]
    t, w = np.polynomial.legendre.leggauss(n)
    pts = (a[:, None, :] + 0.5 * (t + 1)[None, :, None] * (b - a)[:, None, :]).reshape(-1, 2)
    ds = (0.5 * np.hypot(*(b - a).T)[:, None] * w[None, :]).ravel()
    return pts, ds


@pytest.mark.parametrize("floor", [Floor.rigid(), Floor.substrate(Material.isotropic(0.5, 0.3), 0.4)],
                         ids=["rigid", "substrate"])
def test_clamped_walls_and_floor_share_the_vertical_load(floor):
    # with clamped walls the floor's corner nodes are wall nodes too; the floor force excludes the
    # walls' share, so floor + walls balance the load (walls integrated from the FE stress: to
    # discretisation accuracy), and the floor trace still integrates to the floor force exactly
    slab = Slab(3.0, 1.0, MAT, floor=floor, walls="clamped")
    force = PointForce(1.0, 75.0)
    sol = solve(slab, force, order=3, resolution=1.0)
    pts, ds = _edge_quadrature(sol, "floor")
    assert np.sum(sol.floor_stress(pts[:, 0]) * ds) == pytest.approx(sol.floor_force, rel=1e-11)
    walls = 0.0
    for side, sign in (("left", -1.0), ("right", 1.0)):
        q, dq = _edge_quadrature(sol, side)
        walls += np.sum(sign * sol.stress(q)[:, 2] * dq)  # (sigma n)_z, the wall's force on the slab
    # measured imbalance: 1.2e-5 (rigid), 1.0e-3 (substrate; the clamped/free top corners are singular
    # and not graded, so the wall integral of the FE stress converges there as ~r**-0.8)
    assert sol.floor_reaction + walls == pytest.approx(-force.fz, rel=3e-3)
    assert abs(walls) > 0.01  # the walls do carry part of the load
