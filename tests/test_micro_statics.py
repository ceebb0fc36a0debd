"""Harmonic statics of spring networks: balance, symmetry, uniform strain, floors,
walls, solvers, floppy modes, stability at the extremes."""

import dataclasses
import warnings

import numpy as np
import pytest

import micro
from core.linsolve import have_pardiso, have_pyamg


def free_particles(sol):
    held = (sol.owner != 0).any(axis=1)
    keep = np.ones(sol.network.n_particles, dtype=bool)
    keep[sol.rattlers] = False
    return keep & ~held


def assert_balanced(sol, load=1.0, tol=1e-10):
    net_f = sol.net_forces()
    # every particle, free or held, balances bonds + loads + boundary forces
    assert np.abs(net_f).max() <= tol * load
    # and free particles with no boundary force at all
    free = free_particles(sol)
    internal = -(micro.stiffness.compatibility(sol.network).T @ sol.bond_forces).reshape(-1, 2)
    assert np.abs((internal + sol.external_forces)[free]).max() <= tol * load


FLOORS = ["rigid", "frictionless", ("winkler", 2.0, 0.5), {"kn": 0.3, "kt": 0.0}]
WALLS = ["roller", "clamped", "free"]


@pytest.mark.parametrize("floor", FLOORS, ids=str)
@pytest.mark.parametrize("walls", WALLS)
def test_balance_and_floor_sum(floor, walls):
    net = micro.triangular_lattice(13, 9, K1=1.0, K2=2.5)
    if walls == "free" and (floor == "frictionless" or isinstance(floor, dict)):
        with pytest.raises(ValueError, match="slide"):
            micro.solve(net, floor=floor, walls=walls)
        return
    sol = micro.solve(net, force=2.0, angle=75.0, floor=floor, walls=walls, gravity=0.1, top_force=0.05)
    assert_balanced(sol, load=2.0)
    applied = sol.external_forces.sum(axis=0)
    particle, point, force = sol.boundary_contacts()
    # the boundary balances the applied load exactly
    assert np.allclose(force.sum(axis=0), -applied, rtol=0, atol=1e-12)
    x, fz = sol.floor_forces()
    if walls == "roller":  # frictionless walls carry no vertical force
        assert abs(fz.sum() - applied[1]) <= 1e-12 * abs(applied[1])
    # contact points: floor at the disk bottoms, walls at the disk sides
    on_floor = np.isin(particle, net.floor_particles) & np.isclose(point[:, 1], 0.0)
    assert on_floor.sum() == len(x)
    walls_pts = ~on_floor
    r = net.radius[particle[walls_pts]]
    dx = np.abs(point[walls_pts, 0] - net.positions[particle[walls_pts], 0])
    assert np.allclose(dx, r)


def test_floor_forces_sum_to_vertical_force_and_x_from_load():
    net = micro.triangular_lattice(15, 10)
    sol = micro.solve(net, force=3.0, angle=60.0)
    x, fz = sol.floor_forces()
    assert np.all(np.diff(x) > 0)
    assert np.allclose(x, np.sort(net.positions[net.floor_particles, 0]))
    assert abs(fz.sum() + 3.0 * np.sin(np.radians(60.0))) < 1e-12
    assert np.all(fz < 0)


def test_left_right_symmetry_vertical_force():
    net = micro.triangular_lattice(21, 12, K1=0.7, K2=1.3)
    sol = micro.solve(net, force=1.0, angle=90.0)
    x, fz = sol.floor_forces()
    assert np.allclose(x, -x[::-1], atol=1e-13)
    assert np.abs(fz - fz[::-1]).max() < 1e-13
    # bond forces map onto their mirror images
    mid = net.positions[net.bonds].mean(axis=1)
    key = {tuple(np.round(m, 9)): i for i, m in enumerate(mid)}
    mirror = np.array([key[tuple(np.round(m * [-1, 1], 9) + 0.0)] for m in mid])
    assert np.abs(sol.bond_forces - sol.bond_forces[mirror]).max() < 1e-13
    assert np.abs(sol.displacements[:, 0] + sol.displacements[mirror_particles(net), 0]).max() < 1e-13


def mirror_particles(net):
    p = net.positions
    key = {tuple(np.round(q, 9)): i for i, q in enumerate(p)}
    return np.array([key[tuple(np.round(q * [-1, 1], 9) + 0.0)] for q in p])


@pytest.mark.parametrize("K1, K2", [(1.0, 1.0), (0.3, 2.0)])
def test_uniform_strain_equal_forces(K1, K2):
    net = micro.triangular_lattice(17, 12, K1=K1, K2=K2)
    sol = micro.compress(net, strain=0.01)
    horizontal = net.family == 0
    # affine compression is the exact solution: each bond shortens by 1 %
    assert np.allclose(sol.bond_forces[horizontal], -0.01 * K1, rtol=1e-12, atol=0)
    assert np.allclose(sol.bond_forces[~horizontal], -0.01 * K2, rtol=1e-12, atol=0)
    assert_balanced(sol, load=0.01 * max(K1, K2))
    x, fz = sol.floor_forces()
    assert len(x) == 0
    particle, point, force = sol.boundary_contacts()
    assert np.array_equal(np.sort(particle), net.boundary_particles)
    assert np.allclose(point, net.positions[particle])


_OPTIONAL = {"pardiso": have_pardiso, "amg": have_pyamg}


def _needs(solver):
    if solver in _OPTIONAL and not _OPTIONAL[solver]():
        pytest.skip(f"solver {solver!r} needs an optional extra that is not installed")


@pytest.mark.parametrize("solver", ["splu", "spsolve", "pardiso", "amg"])
def test_solvers_agree(solver):
    _needs(solver)
    net = micro.triangular_lattice(21, 14, K1=0.5, K2=1.0)
    ref = micro.solve(net, angle=70.0, floor=("winkler", 1.0, 1.0), solver="splu")
    sol = micro.solve(net, angle=70.0, floor=("winkler", 1.0, 1.0), solver=solver, amg_rtol=1e-12)
    assert sol.info["solver"] == solver
    tol = 1e-9 if solver == "amg" else 1e-12
    assert np.abs(sol.bond_forces - ref.bond_forces).max() <= tol * np.abs(ref.bond_forces).max()


@pytest.mark.parametrize("K1", [0.5, 1e-2, 1e2])
def test_amg_multilevel_agrees_anisotropic(K1):
    """A lattice large enough for a real AMG hierarchy (the one above is solved on a
    single level), isotropic and anisotropic: CG to rtol reproduces the direct solve."""
    _needs("amg")
    net = micro.triangular_lattice(61, 40, K1=K1, K2=1.0)
    ref = micro.solve(net, angle=70.0, floor=("winkler", 1.0, 1.0), solver="splu")
    sol = micro.solve(net, angle=70.0, floor=("winkler", 1.0, 1.0), solver="amg", amg_rtol=1e-12)
    assert sol.info["solver"] == "amg" and sol.info["cg_iterations"][0] > 1
    assert np.abs(sol.bond_forces - ref.bond_forces).max() <= 1e-9 * np.abs(ref.bond_forces).max()


def test_amg_not_converged_is_an_error():
    _needs("amg")
    from micro.linsolve import AmgConvergenceError, AmgFactor, rigid_body_modes
    from micro.stiffness import compatibility, stiffness_matrix

    net = micro.triangular_lattice(61, 40, K1=1e-2, K2=1.0)
    # every particle on a weak spring: SPD, but far from solved in 3 iterations
    K = stiffness_matrix(compatibility(net), net.stiffness, np.full((net.n_particles, 2), 1e-6))
    F = AmgFactor(K, near_null=rigid_body_modes(net.positions), rtol=1e-10, blocksize=2, maxiter=3)
    b = np.random.default_rng(0).standard_normal(K.shape[0])
    with pytest.raises(AmgConvergenceError, match="maxiter=3"):
        F.solve(b)
    x = AmgFactor(K, near_null=rigid_body_modes(net.positions), rtol=1e-10, blocksize=2).solve(b)
    assert np.linalg.norm(b - K @ x) <= 1e-10 * np.linalg.norm(b)


@pytest.mark.parametrize("ratio", [1e-4, 1e-2, 1.0, 1e2, 1e4])
def test_stiffness_ratio_extremes(ratio):
    net = micro.triangular_lattice(21, 12, K1=ratio, K2=1.0)
    sol = micro.solve(net)
    assert_balanced(sol)
    x, fz = sol.floor_forces()
    assert abs(fz.sum() + 1.0) < 1e-10


def test_isostatic_limit():
    net = micro.triangular_lattice(15, 10, K1=0.0)
    assert np.all(net.family == 1)
    sol = micro.solve(net, walls="roller")
    assert_balanced(sol)
    # isostatic: forces follow from balance alone; the same for any oblique stiffness
    net2 = micro.triangular_lattice(15, 10, K1=0.0, K2=7.0)
    assert np.allclose(micro.solve(net2).bond_forces, sol.bond_forces, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="K1"):
        micro.solve(net, walls="free")
    with pytest.raises(ValueError, match="K1"):
        micro.equivalent_slab(net)


def test_single_row_refused():
    with pytest.raises(ValueError, match="rows"):
        micro.triangular_lattice(10, 1)


@pytest.mark.parametrize("walls", ["roller", "free"])
def test_very_soft_floor_is_a_rigid_punch(walls):
    # a network far stiffer than its floor moves as a rigid body: uniform floor forces
    net = micro.triangular_lattice(15, 8)
    sol = micro.solve(net, floor=("winkler", 1e-10, 1e-10), walls=walls)
    assert_balanced(sol)
    x, fz = sol.floor_forces()
    assert np.allclose(fz, -1.0 / len(x), rtol=1e-6)


def test_very_stiff_floor_is_rigid():
    net = micro.triangular_lattice(15, 8)
    rigid = micro.solve(net, floor="rigid")
    stiff = micro.solve(net, floor=("winkler", 1e10, 1e10))
    assert_balanced(stiff)
    assert np.abs(stiff.floor_forces()[1] - rigid.floor_forces()[1]).max() < 1e-8


def _drop_bonds(net, drop):
    keep = ~np.isin(np.arange(net.n_bonds), drop)
    return dataclasses.replace(net, bonds=net.bonds[keep], stiffness=net.stiffness[keep],
                               rest_length=net.rest_length[keep], family=net.family[keep],
                               tangential_stiffness=net.tangential_stiffness[keep])


def _bonds_of(net, p):
    return np.flatnonzero((net.bonds == p).any(axis=1))


def test_rattlers_dangling_and_collinear_removed_before_factorising():
    net = micro.triangular_lattice(15, 10)
    pos = net.positions
    find = lambda x, r: int(np.flatnonzero((np.abs(pos[:, 0] - x) < 1e-9) & (net.row == r))[0])
    isolated = find(-4.0, 5)                  # a rattler: no bond left
    dangling = find(4.0, 5)                   # one bond left
    collinear = find(0.5, 4) if np.any((np.abs(pos[:, 0] - 0.5) < 1e-9) & (net.row == 4)) else find(0.0, 4)
    drop = list(_bonds_of(net, isolated))
    b = _bonds_of(net, dangling)
    drop += list(b[1:])
    b = _bonds_of(net, collinear)
    drop += [i for i in b if net.family[i] != 0]  # keep only its two horizontal bonds
    sick = _drop_bonds(net, drop)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = micro.solve(sick, solver="splu")
    assert isolated in sol.rattlers and dangling in sol.rattlers
    assert collinear in sol.info["stabilised"]
    assert_balanced(sol)
    assert np.all(sol.bond_forces[np.isin(sick.bonds, sol.rattlers).any(axis=1)] == 0)
    # a load on a rattler cannot be carried: dropped with a warning
    with pytest.warns(micro.DroppedLoadWarning):
        micro.solve(sick, gravity=1.0)


def test_unsupported_cluster_and_mechanism_in_disordered_network():
    net = micro.triangular_lattice(15, 10, disorder=0.01, seed=3)
    # cut a triangle of three particles loose: an unsupported rigid cluster
    p = np.flatnonzero((net.row == 6) & (np.abs(net.positions[:, 0] - 3) < 0.6))[0]
    tri = [p, p + 1]
    q = np.flatnonzero((net.row == 7) & (np.abs(net.positions[:, 0] - net.positions[p, 0] - 0.5) < 0.1))[0]
    tri.append(q)
    inside = np.isin(net.bonds, tri).all(axis=1)
    touching = np.isin(net.bonds, tri).any(axis=1) & ~inside
    # a hinged pair: two particles each bonded to one another and to one neighbour (a mechanism)
    a = np.flatnonzero((net.row == 3) & (np.abs(net.positions[:, 0] + 3) < 0.6))[0]
    bb = a + 1
    ab = _bonds_of(net, a)
    bbb = _bonds_of(net, bb)
    pair = np.intersect1d(ab, bbb)
    keep_a = [i for i in ab if i not in pair][:1]
    keep_b = [i for i in bbb if i not in pair][-1:]
    drop = list(np.flatnonzero(touching)) + [i for i in ab if i not in pair and i not in keep_a] + \
        [i for i in bbb if i not in pair and i not in keep_b]
    sick = _drop_bonds(net, drop)
    sol = micro.solve(sick)
    assert set(tri) <= set(sol.rattlers.tolist())
    assert {a, bb} <= set(sol.rattlers.tolist())
    assert_balanced(sol)


def test_hinged_pair_of_a_perfect_lattice_found_and_removed():
    # perfect positions: the pebble game still finds a generically floppy hinged pair
    net = micro.triangular_lattice(15, 10)
    a = np.flatnonzero((net.row == 3) & (np.abs(net.positions[:, 0] + 3) < 0.6))[0]
    bb = a + 1
    ab, bbb = _bonds_of(net, a), _bonds_of(net, bb)
    pair = np.intersect1d(ab, bbb)
    # a keeps its bond to the lower-left, bb its bond to the upper-right: non-collinear pair
    keep_a = [i for i in ab if i not in pair and net.bonds[i].min() < a][:1]
    keep_b = [i for i in bbb if i not in pair and net.bonds[i].max() > bb][-1:]
    drop = [i for i in np.union1d(ab, bbb) if i not in pair and i not in keep_a and i not in keep_b]
    sick = _drop_bonds(net, drop)
    sol = micro.solve(sick)
    assert set(sol.rattlers.tolist()) == {a, bb}
    assert_balanced(sol)


def test_mechanism_of_special_positions_is_a_clear_error():
    # rows 0-4 and 5-9 joined only by parallel bars (every up-right oblique bond): generically
    # rigid, but the upper block slides across the bars; free walls do not stop it
    net = micro.triangular_lattice(15, 10)
    lo, hi = net.row[net.bonds[:, 0]], net.row[net.bonds[:, 1]]
    d = net.positions[net.bonds[:, 1]] - net.positions[net.bonds[:, 0]]
    across = np.minimum(lo, hi) == 4
    across &= np.maximum(lo, hi) == 5
    up_right = np.sign(d[:, 0]) == np.sign(d[:, 1])
    sick = _drop_bonds(net, np.flatnonzero(across & ~up_right))
    assert micro.rigidity.floppy_particles(sick.n_particles, sick.bonds, np.repeat(sick.row[:, None] == 0, 2, 1)).sum() == 0
    for solver in ("splu", "pardiso") if have_pardiso() else ("splu",):
        with pytest.raises(micro.SingularStiffnessError, match="floppy"):
            micro.solve(sick, walls="free", solver=solver)
    assert issubclass(micro.SingularStiffnessError, ValueError)


def test_tangential_springs_refused_until_friction():
    net = micro.triangular_lattice(5, 4)
    fr = dataclasses.replace(net, tangential_stiffness=np.ones(net.n_bonds))
    with pytest.raises(ValueError, match="tangential_stiffness"):
        micro.solve(fr)


def test_larger_lattice_balanced_and_solvers_agree():
    net = micro.triangular_lattice(131, 100)  # 1.3e4 particles, 2.6e4 dofs
    if have_pardiso():
        micro.solve(micro.triangular_lattice(5, 3), solver="pardiso")  # MKL started: "auto" may use it
    sol = micro.solve(net, angle=80.0)
    assert sol.info["solver"] == ("pardiso" if have_pardiso() else "splu") and sol.info["n_dof"] > 20_000
    assert_balanced(sol)
    lu = micro.solve(net, angle=80.0, solver="splu")
    assert np.abs(lu.bond_forces - sol.bond_forces).max() < 1e-12 * np.abs(sol.bond_forces).max()


def test_affine_tension_is_the_compression_solution():
    # a perfect lattice compressed on its boundary deforms affinely inside: the solved bond
    # forces are the affine tensions of eps = -strain * I
    from micro.stiffness import affine_tension

    net = micro.triangular_lattice(15, 10, K1=0.3, K2=1.0)
    sol = micro.compress(net, strain=0.01)
    np.testing.assert_allclose(sol.bond_forces, affine_tension(net, -0.01 * np.eye(2)), rtol=1e-10, atol=1e-14)
    with pytest.raises(ValueError, match="eps"):
        affine_tension(net, [[0.0, 1.0], [0.0, 0.0]])


@pytest.mark.skipif(not have_pardiso(), reason="PARDISO (pypardiso) has no MKL wheels on this platform")
def test_pardiso_orderings_agree_and_bad_ordering_refused():
    """Minimum degree (single factorisations) and nested dissection (repeated numerical
    phases) factorise the same matrix: the solutions agree to round-off."""
    from micro import boundary as bd
    from micro.linsolve import PardisoFactor
    from micro.load import external_forces
    from micro.statics import LinearSystem

    net = micro.triangular_lattice(61, 40)
    f, _ = external_forces(net, 1.0, 70.0)
    fixed, owner, spring = bd.constraints(net, bd.FloorModel("rigid"), "roller")
    red = LinearSystem(net, f, fixed, owner, spring).reduce(np.ones(net.n_bonds, dtype=bool))
    K, b = red["K"], red["rhs"]
    x_md = PardisoFactor(K, ordering="md").solve(b)
    x_nd = PardisoFactor(K, ordering="nd").solve(b)
    assert np.linalg.norm(K @ x_md - b) <= 1e-12 * np.linalg.norm(b)
    assert np.abs(x_md - x_nd).max() <= 1e-10 * np.abs(x_md).max()
    with pytest.raises(ValueError, match="ordering"):
        PardisoFactor(K, ordering="metis")



def _nearly_collinear(det_over_tr2):
    """A disordered network with one particle held by two bonds at an angle ``phi`` from a
    straight line, ``sin(phi)**2 / 4 = det_over_tr2`` (its direction tensor's ``det / tr**2``)."""
    net = micro.triangular_lattice(15, 10, disorder=0.02, seed=4)
    pos = net.positions.copy()
    p = int(np.flatnonzero((net.row == 5) & (np.abs(pos[:, 0]) < 0.6))[0])
    b = _bonds_of(net, p)
    horizontal = [i for i in b if net.family[i] == 0]
    sick = _drop_bonds(net, [i for i in b if i not in horizontal])
    a, c = [int(net.bonds[i][net.bonds[i] != p][0]) for i in horizontal]
    # put p on the line a-c, then off it by the height that makes the angle phi
    d = pos[c] - pos[a]
    L = np.linalg.norm(d)
    normal = np.array([-d[1], d[0]]) / L
    phi = 2 * np.arcsin(np.sqrt(det_over_tr2))
    pos[p] = 0.5 * (pos[a] + pos[c]) + normal * 0.5 * L * np.tan(phi / 2)
    sick = dataclasses.replace(sick, positions=pos,
                               rest_length=np.linalg.norm(pos[sick.bonds[:, 1]] - pos[sick.bonds[:, 0]], axis=1))
    return sick, p


@pytest.mark.parametrize("solver", ["splu"] + (["pardiso"] if have_pardiso() else []))
def test_nearly_collinear_particle_solved_balanced_not_stabilised(solver):
    # found at 10^6 particles of the paper's network: a two-bond particle with det/tr^2 = 8.9e-10
    # was given a stabilising spring, which then carried 3.5e-8 of the load
    sick, p = _nearly_collinear(1e-9)
    T = sick.directions[_bonds_of(sick, p)]
    T = T.T @ T
    assert np.linalg.det(T) / np.trace(T) ** 2 == pytest.approx(1e-9, rel=1e-3)
    sol = micro.solve(sick, solver=solver)
    assert p not in sol.info["stabilised"] and p not in sol.rattlers
    assert sol.info["residual"] <= 1e-10
    assert_balanced(sol)


def test_unbalanced_state_refused_naming_the_particles():
    # the parallel-bar mechanism of special positions (above): SuperLU factorises it, the
    # balance check refuses the state and names the particles worst out of balance, the
    # sliding upper block (rows 5-9) first
    net = micro.triangular_lattice(15, 10)
    lo, hi = net.row[net.bonds[:, 0]], net.row[net.bonds[:, 1]]
    d = net.positions[net.bonds[:, 1]] - net.positions[net.bonds[:, 0]]
    across = (np.minimum(lo, hi) == 4) & (np.maximum(lo, hi) == 5)
    sick = _drop_bonds(net, np.flatnonzero(across & (np.sign(d[:, 0]) != np.sign(d[:, 1]))))
    with pytest.raises(micro.SingularStiffnessError, match=r"on particles \d+, ") as err:
        micro.solve(sick, walls="free", solver="splu")
    named = err.value.particles
    assert len(named) and str(named[0]) in str(err.value)
    assert np.all(sick.row[named[:12]] >= 5)
