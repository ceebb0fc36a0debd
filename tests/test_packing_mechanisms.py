"""Every state micro.solve returns for a packing is balanced, inside the small-displacement
bound it was solved under, and free of loaded mechanisms; beyond the bound it is refused
with the particles named.

The regressions: a top force or a point force on a frictionless packing jammed in a box
(micro.compress_packing) opens the lid and the contacts below some top disks, which are
then held only by their two side neighbours, contacts a degree off the horizontal (a
wedge).  The geometrically linear model gives such a disk a vertical stiffness of
kn sin^2(1 deg) and moved it tens of diameters, returned as balanced; a top force on a
rattler of the top layer was dropped without a word; a top force alone was refused
when the load particle (which it does not use) is a rattler."""

from dataclasses import replace

import numpy as np
import pytest

import micro
from micro import engine
from micro.friction import OPEN, closed_contacts, particle_motion
from micro.statics import DroppedLoadWarning

needs_lammps = pytest.mark.skipif(not engine.available(), reason="LAMMPS (extra 'lammps') cannot be loaded")

BOUND = 0.1  # the default max_displacement, mean diameters


@pytest.fixture(scope="module")
def jammed():
    # the scene frictionless_polydisperse's packing at 20 x 10 (seed 1)
    return micro.compress_packing(20, 10, pressure=6.0, polydispersity=0.1, kn=6000.0, kt=3000.0, seed=1,
                                  size_distribution="uniform")


def assert_balanced(sol, load):
    assert np.abs(sol.net_forces()).max() <= 1e-10 * load
    assert np.abs(sol.net_torques()).max() <= 1e-10 * load


def motion(sol):
    m = particle_motion(sol.displacements, sol.rotations, sol.network.radius)
    m[sol.rattlers] = 0.0
    return m


@needs_lammps
@pytest.mark.parametrize("kw, load", [(dict(force=0.0, top_force=1.0), 1.0), (dict(force=50.0), 50.0)])
def test_lid_opening_beyond_the_bound_is_refused(jammed, kw, load):
    with pytest.raises(micro.PackingInstabilityError) as err:
        micro.solve(jammed, **kw)
    assert err.value.reason == "displacement"
    # the linear model's own answer, accepted with the bound lifted: balanced, but it moves
    # the particles named, the farthest first, beyond the bound
    sol = micro.solve(jammed, max_displacement=1e9, **kw)
    assert_balanced(sol, load)
    m = motion(sol)
    named = err.value.particles
    assert m.max() > BOUND and named[0] == int(np.argmax(m))
    assert np.all(m[named] > BOUND) and np.all(np.diff(m[named]) <= 0)
    assert "max_displacement=0.1" in str(err.value) and str(int(named[0])) in str(err.value)


@needs_lammps
def test_the_lid_opened_over_a_wedged_disk(jammed):
    # the farthest disk under the top force is a top disk left with two closed contacts,
    # nearly opposite: the near-mechanism (a wedge) the linear model cannot bound
    sol = micro.solve(jammed, force=0.0, top_force=1.0, max_displacement=1e9)
    p = int(np.argmax(motion(sol)))
    assert p in jammed.top_particles and sol.displacements[p, 1] < -10.0
    ct = sol.contacts
    mine = (sol.state != OPEN) & ((ct.i == p) | (ct.j == p))
    assert np.count_nonzero(mine) == 2
    n = ct.normal[mine]
    assert np.dot(n[0], n[1]) < -np.cos(np.radians(5.0))


@needs_lammps
@pytest.mark.parametrize("friction", [0.0, 0.5])
def test_every_returned_state_is_inside_the_bound(jammed, friction):
    loads = [(dict(force=0.0, top_force=1.0), 1.0), (dict(force=10.0), 10.0), (dict(force=50.0), 50.0),
             (dict(force=10.0, angle=45.0), 10.0), (dict(force=0.0, top_force=6.0), 6.0)]
    for kw, load in loads:
        try:
            sol = micro.solve(jammed, friction=friction, wall_friction=friction, increments=4, **kw)
        except micro.PackingInstabilityError as err:
            assert len(err.particles) or err.reason != "displacement"
            continue
        assert_balanced(sol, load)
        assert motion(sol).max() <= BOUND
        assert sol.info["max_motion"] <= BOUND
        # no loaded particle without a closed contact
        ncl = closed_contacts(sol.contacts.i, sol.contacts.j, sol.contacts.wall, sol.state, jammed.n_particles)
        live = np.setdiff1d(np.arange(jammed.n_particles), sol.rattlers)
        loaded = np.abs(sol.external_forces[live]).max(axis=1) > 0
        assert np.all(ncl[live][loaded] > 0)


@pytest.fixture(scope="module")
def hexpk():
    return micro.hexagonal_packing(9, 5, seed=1)


def test_top_force_on_a_top_rattler_is_reported(hexpk):
    top = np.asarray(hexpk.top_particles)
    q = int(top[len(top) // 3])
    rat = replace(hexpk, rattlers=np.array([q]))
    with pytest.warns(DroppedLoadWarning, match=str(q)):
        sol = micro.solve(rat, force=0.0, top_force=3.0, increments=2)
    assert q in sol.rattlers
    # its weight and its top force, both dropped, both counted
    assert sol.info["dropped_load"] == pytest.approx(hexpk.weight[q] * hexpk.gravity + 3.0, rel=1e-12)
    assert np.all(sol.external_forces[q] == 0.0)
    assert_balanced(sol, 3.0)


def test_top_force_alone_with_a_rattler_as_load_particle(hexpk):
    lp = int(hexpk.load_particle)
    rat = replace(hexpk, rattlers=np.array([lp]))
    with pytest.raises(ValueError, match="load_particle"):
        micro.solve(rat, force=1.0)
    with pytest.warns(DroppedLoadWarning):
        sol = micro.solve(rat, force=0.0, top_force=2.0, increments=2)
    assert lp in sol.rattlers
    assert_balanced(sol, 2.0)


@needs_lammps
def test_near_the_linear_limit_is_reported(jammed):
    # inside the bound, but the contacts turn: the left-out overlap change kn L turn^2 / 2 is
    # measured against an independent evaluation from the displacements
    with pytest.warns(micro.friction.GeometricNonlinearityWarning):
        sol = micro.solve(jammed, force=15.0, angle=45.0)
    ct = sol.contacts
    pair = (sol.state != OPEN) & ~ct.wall
    du = sol.displacements[ct.j[pair]] - sol.displacements[ct.i[pair]]
    L = np.linalg.norm(jammed.positions[ct.j[pair]] - jammed.positions[ct.i[pair]], axis=1)
    n = ct.normal[pair]
    turn = np.abs(n[:, 0] * du[:, 1] - n[:, 1] * du[:, 0]) / L
    assert sol.info["normal_turn"] == pytest.approx(turn.max(), rel=1e-3)
    assert sol.info["second_order_force"] == pytest.approx(jammed.kn * np.max(L * turn**2) / 2 / 15.0, rel=1e-2)
    assert sol.info["second_order_force"] > 0.1 and sol.info["max_motion"] <= BOUND


# ----------------------------------------------------------------------------- near contacts
@pytest.fixture(scope="module")
def poured():
    # the paper's frictional disks, a small pour: its top rests on arches over gaps
    return micro.deposit(20, 10, polydispersity=8e-3, friction=0.94, wall_friction=0.35, kn=6000.0, kt=3000.0,
                         seed=2)


@needs_lammps
def test_near_contacts_are_the_open_pairs_within_the_gap(poured):
    g = 0.05
    pk = micro.near_contacts(poured, g)
    C, W = poured.n_bonds, len(poured.wall_particles)
    assert np.array_equal(pk.bonds[:C], poured.bonds) and np.array_equal(pk.wall_particles[:W], poured.wall_particles)
    assert np.all(pk.normal_forces[C:] == 0) and np.all(pk.wall_normal_forces[W:] == 0)
    # every pair, brute force
    pos, r = poured.positions, poured.radius
    i, j = np.triu_indices(poured.n_particles, 1)
    gap = np.hypot(*(pos[j] - pos[i]).T) - r[i] - r[j]
    want = {(int(a), int(b)) for a, b, s in zip(i, j, gap) if 0 < s <= g}
    want -= {tuple(sorted(map(int, b))) for b in poured.bonds}
    assert {tuple(sorted(map(int, b))) for b in pk.bonds[C:]} == want and len(want) > 0
    floor_gap = pos[:, 1] - r
    new_floor = pk.wall_particles[W:][pk.wall_side[W:] == micro.packing.FLOOR]
    assert set(map(int, new_floor)) == set(np.flatnonzero((floor_gap > 0) & (floor_gap <= g))) - set(
        map(int, poured.wall_particles[poured.wall_side == micro.packing.FLOOR]))


@needs_lammps
def test_a_load_into_a_gap_finds_the_disk_below(poured):
    # without its near pairs the load finds no support once the top disk's friction is
    # used up (refused near 3 weights); with them, the gaps it pushes the disks into close
    with pytest.raises(micro.PackingInstabilityError) as err:
        micro.solve(poured, force=10.0, increments=5)
    assert err.value.load_factor < 0.5
    sol = micro.solve(poured, force=30.0, increments=5, gaps=0.1)
    assert_balanced(sol, 30.0)
    fn, ft, mu = sol.contact_normal_forces, sol.contact_tangential_forces, sol.friction
    assert fn.max() <= 0.0 and np.all(np.abs(ft) <= -mu * fn + 1e-12 * 30.0)
    C, W = poured.n_bonds, len(poured.wall_particles)
    near = np.r_[np.arange(C, sol.network.n_bonds),
                 sol.network.n_bonds + np.arange(W, len(sol.network.wall_particles))]
    closed = near[sol.state[near] != OPEN]
    assert len(closed) > 0 and np.all(fn[closed] < 0)
    # a near contact that closed has closed its gap: the normal extension of the state
    ct = sol.contacts
    Gn, _ = ct.matrices(poured.n_particles)
    U = np.zeros((poured.n_particles, 3))
    U[:, :2], U[:, 2] = sol.displacements, sol.rotations
    gap = micro.friction.contact_gaps(sol.network, ct)
    assert np.allclose(fn[closed], poured.kn * np.minimum(gap + Gn @ U.ravel(), 0.0)[closed], rtol=1e-9,
                       atol=1e-9 * 30.0)
    assert sol.network.bonds.shape[0] == len(sol.bond_forces) and sol.info["max_motion"] <= BOUND
