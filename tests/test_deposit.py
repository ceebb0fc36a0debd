"""Packings poured (and compressed) with LAMMPS: rest, balance, friction cones, reproducibility.

Small packings only (~100-250 particles, a few seconds each); the paper's 2320-particle
pour and its timing are in ``benchmarks/deposit.py``.
"""

import os
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np
import pytest
import scipy.sparse as sp

import micro
from micro import deposition, engine
from micro.deposition import (
    DECAY_TIME,
    REST_ENERGY,
    NotAtRestError,
    _drag,
    _relax,
    _repair_tangential,
    _setup,
    _timestep,
    _walls,
    find_rattlers,
    sample_radii,
    top_layer,
)
from micro.packing import FLOOR, LEFT, RIGHT, TOP, net_load
from micro.plots import packing as packing_plot
from compare import force_chains

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

needs_lammps = pytest.mark.skipif(not engine.available(), reason="LAMMPS (extra 'lammps') cannot be loaded")


@pytest.fixture(scope="module")
def frictional():
    return micro.deposit(16, 8, polydispersity=0.1, friction=0.5, wall_friction=0.35, seed=7, force_tol=1e-6)


@pytest.fixture(scope="module")
def frictionless():
    return micro.deposit(12, 8, polydispersity=0.1, seed=3, force_tol=1e-6)


# ----------------------------------------------------------------------------- engine
def _version_in_worker(_):
    return engine.version()


@needs_lammps
def test_engine_loads_without_environment_and_prints_nothing():
    """A fresh interpreter with no library path set loads LAMMPS, finds GRANULAR, and a
    session prints nothing on stdout or stderr."""
    env = {k: v for k, v in os.environ.items() if k not in ("LD_LIBRARY_PATH", "DYLD_LIBRARY_PATH")}
    env["PYTHONPATH"] = ROOT
    code = ("from micro.engine import lammps_session\n"
            "with lammps_session() as lmp:\n"
            "    lmp.command('units lj')\n"
            "    assert 'GRANULAR' in lmp.installed_packages\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout == "" and out.stderr == ""


@needs_lammps
def test_engine_loads_in_worker_processes():
    with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
        versions = list(pool.map(_version_in_worker, range(2)))
    assert versions == [engine.version()] * 2


# ----------------------------------------------------------------------------- pour
@needs_lammps
@pytest.mark.parametrize("name", ["frictional", "frictionless"])
def test_poured_packing_is_at_rest_and_balanced(name, request):
    """Every particle's contact, wall and weight forces add up to zero (to the rest
    criterion's force_tol = 1e-6 mean weights, plus the read-back's round-off), torques too; every
    contact is compressive and inside its friction cone."""
    pk = request.getfixturevalue(name)
    assert pk.meta["kinetic_energy"] < 1e-9 * 0.5
    force, torque = pk.balance()
    assert np.abs(force).max() < 2e-6
    assert np.abs(torque).max() < 2e-6
    # the balance is not trivially met: the floor carries most of the weight
    assert -pk.wall_normal_forces[pk.wall_side == FLOOR].sum() > 0.5 * pk.weight.sum()
    assert (pk.normal_forces < 0).all() and (pk.wall_normal_forces < 0).all()
    assert (pk.overlaps > 0).all()
    fmax = np.abs(pk.normal_forces).max()
    e, e_wall = pk.friction_excess()
    assert e.max() <= 1e-9 * fmax and e_wall.max(initial=-1.0) <= 1e-9 * fmax
    if pk.friction == 0:
        assert np.abs(pk.tangential_forces).max() < 1e-12 * fmax
    else:
        # friction is at work: tangential forces are a sizeable fraction of the normal ones
        assert np.abs(pk.tangential_forces).max() > 0.05 * fmax
    np.testing.assert_allclose(-pk.kt * pk.tangential_displacement, pk.tangential_forces, atol=1e-12 * fmax)


@needs_lammps
def test_poured_packing_data_model(frictional):
    pk = frictional
    assert pk.n_particles == 16 * 8
    assert (pk.bonds[:, 0] < pk.bonds[:, 1]).all()
    assert len(np.unique(pk.bonds, axis=0)) == pk.n_bonds
    # every contact is found: a brute-force search over all pairs gives the same set
    i, j = np.triu_indices(pk.n_particles, 1)
    gap = np.linalg.norm(pk.positions[j] - pk.positions[i], axis=1) - pk.radius[i] - pk.radius[j]
    assert {tuple(b) for b in np.column_stack([i, j])[gap < 0]} == {tuple(b) for b in pk.bonds}
    # walls: the right sides, and nobody inside a wall
    x, z, r = pk.positions[:, 0], pk.positions[:, 1], pk.radius
    p, s = pk.wall_particles, pk.wall_side
    assert np.all(z[p[s == FLOOR]] < r[p[s == FLOOR]])
    assert np.all(x[p[s == LEFT]] - pk.left_wall < r[p[s == LEFT]])
    assert np.all(pk.right_wall - x[p[s == RIGHT]] < r[p[s == RIGHT]])
    assert np.isclose(pk.right_wall - pk.left_wall, 16.0)
    assert (z > 0).all() and (x > pk.left_wall).all() and (x < pk.right_wall).all()
    # mean diameter 1, mean weight 1 (within sampling), weights proportional to areas
    assert abs(2 * r.mean() - 1) < 0.02 and np.isclose(pk.weight.mean(), 1.0)
    np.testing.assert_allclose(pk.weight / r**2, (pk.weight / r**2)[0])
    assert r.min() >= r.max() * (1 - 0.1) - 1e-12
    # top layer and load particle
    assert pk.load_particle in pk.top_particles and pk.positions[pk.load_particle, 0] == 0.0
    assert np.argmax(z + r) in pk.top_particles
    assert (np.diff(x[pk.top_particles]) > 0).all()
    centre = 0.5 * (pk.left_wall + pk.right_wall)
    assert np.abs(x[pk.load_particle] - centre) == np.abs(x[pk.top_particles] - centre).min()
    assert pk.frictional and pk.gravity == 1.0 and pk.meta["protocol"] == "deposit"


@needs_lammps
def test_same_seed_same_packing(frictionless):
    again = micro.deposit(12, 8, polydispersity=0.1, seed=3, force_tol=1e-6)
    np.testing.assert_array_equal(again.positions, frictionless.positions)
    np.testing.assert_array_equal(again.bonds, frictionless.bonds)
    other = micro.deposit(12, 8, polydispersity=0.1, seed=4, force_tol=1e-6)
    assert not np.array_equal(other.radius, frictionless.radius)


@needs_lammps
def test_seed_drawn_when_none_is_recorded_and_remakes_the_packing():
    pk = micro.deposit(4, 3, seed=None)
    again = micro.deposit(4, 3, seed=pk.meta["seed"])
    np.testing.assert_array_equal(again.positions, pk.positions)


@needs_lammps
def test_kt_zero_pours_the_frictionless_packing(frictionless):
    """kt = 0 (no tangential spring) crashed LAMMPS ("Non-numeric atom coords": its
    linear_history model divides a sliding contact's history by kt).  Without friction it
    is the same pour as with any kt (no tangential force either way), to the bit; with
    friction only a tangential dashpot acts, which carries nothing at rest: the packing is
    frictionless, at rest, balanced, and the statics solve it as such."""
    again = micro.deposit(12, 8, polydispersity=0.1, seed=3, force_tol=1e-6, kt=0.0)
    np.testing.assert_array_equal(again.positions, frictionless.positions)
    np.testing.assert_array_equal(again.bonds, frictionless.bonds)
    assert np.all(again.tangential_forces == 0.0) and np.all(again.tangential_displacement == 0.0)
    damped = micro.deposit(12, 8, polydispersity=0.1, friction=0.5, seed=3, force_tol=1e-6, kt=0.0)
    assert np.all(np.isfinite(damped.positions)) and damped.meta["kinetic_energy"] < 0.5e-9
    assert not damped.frictional
    force, torque = damped.balance()
    assert np.abs(force).max() < 1e-5 and np.abs(torque).max() < 1e-5
    sol = micro.solve(damped, force=1.0)
    assert sol.info["method"] == "one-sided active set" and sol.info["residual"] < 1e-10


@needs_lammps
def test_the_papers_frictionless_system_rests_under_its_top_force_and_solves(frictionless):
    """The paper's first system (pressed from above, no gravity).  A packing poured under
    gravity is refused under that load: taking the weight away and pressing the top layer
    opens contacts of the nearly isostatic packing, which rearranges -- the engine moves
    its disks by a hundred overlaps when it does so.  Poured under it (top_force,
    final_gravity=0), it rests balanced, and micro.solve returns that resting state
    balanced to round-off, with the engine's contact forces to its rest tolerance, the
    vertical force through every cut carried by the contacts (frictionless walls)."""
    with pytest.raises(micro.PackingInstabilityError, match="final_gravity=0"):
        micro.solve(frictionless, force=0.0, top_force=5.0, gravity=0.0)
    pk = micro.deposit(12, 8, polydispersity=0.1, seed=3, force_tol=1e-6, top_force=5.0, final_gravity=0.0)
    assert pk.gravity == 0.0 and pk.top_force == 5.0 and set(pk.meta["stages"]) == {"pour", "relax"}
    force, torque = pk.balance()
    assert np.abs(force).max() < 2e-6 and np.abs(torque).max() < 2e-6
    # the top force is part of the balance: without it the top layer is 5 weights off
    assert np.allclose(pk.resting_load()[pk.top_particles], [0.0, -5.0])
    moved = np.abs((pk.positions - [pk.left_wall, 0]) - (frictionless.positions - [frictionless.left_wall, 0]))
    assert moved.max() > 100 * frictionless.overlaps.mean()
    sol = micro.solve(pk, force=0.0, gravity=0.0)        # top_force: the packing's own
    assert sol.info["residual"] < 1e-10 and sol.info["top_force"] == 5.0
    assert np.abs(sol.bond_forces - pk.normal_forces).max() < 100 * 1e-6
    ff = force_chains.strong_force_fraction(sol)
    np.testing.assert_allclose(ff.total, 1.0, atol=1e-10)
    assert np.all(ff.wall == 0.0) and np.all((ff.strong[:-1] > 0) & (ff.strong[:-1] < 1))
    # a point force on top of the top load (the same packing, still pressed)
    sol = micro.solve(pk, force=2.0, gravity=0.0)
    assert sol.info["residual"] < 1e-10 and set(pk.rattlers) <= set(sol.rattlers)


@needs_lammps
def test_the_statics_start_from_the_engines_balance(frictional):
    """The statics' contact kinematics take the wall contacts' lever arm as LAMMPS does
    (the disk radius), so a frictional packing's resting state is balanced in their model
    to the engine's rest tolerance, torques included (with the plane's foot, r - overlap,
    the torques were off by overlap x f_t, ~1e-2), and re-balancing it under its own
    weight moves nothing beyond the engine's residual."""
    rest = micro.resting_state(frictional)
    assert np.abs(rest.net_torques()).max() < 2e-6 and np.abs(rest.net_forces()).max() < 2e-6
    assert np.abs(frictional.wall_tangential_forces).max() * frictional.overlaps.max() > 100 * 2e-6
    sol = micro.solve(frictional, force=0.0)
    assert sol.info["max_displacement"] < 1e-6 and sol.info["residual"] < 1e-10


@needs_lammps
def test_poured_frictionless_then_made_frictional():
    """pour_friction=0, pour_wall_friction=0: the frictionless pour (to the engine's
    residual motion), then friction switched on at rest with unstretched tangential
    springs: a frictional packing at rest, balanced, with no friction mobilised, that the
    frictional statics load."""
    plain = micro.deposit(16, 8, polydispersity=0.1, seed=7, force_tol=1e-6)
    pk = micro.deposit(16, 8, polydispersity=0.1, friction=0.5, wall_friction=0.35, seed=7, force_tol=1e-6,
                       pour_friction=0.0, pour_wall_friction=0.0)
    assert pk.friction == 0.5 and pk.wall_friction == 0.35 and pk.frictional and "relax" in pk.meta["stages"]
    assert pk.meta["stages"]["pour"] == plain.meta["steps"]
    np.testing.assert_allclose(pk.positions, plain.positions, atol=1e-6)
    scale = np.abs(pk.normal_forces).max()
    assert np.abs(pk.tangential_forces).max() < 1e-6 * scale
    assert np.abs(pk.wall_tangential_forces).max() < 1e-6 * scale
    force, torque = pk.balance()
    assert np.abs(force).max() < 2e-6 and np.abs(torque).max() < 2e-6
    sol = micro.solve(pk, force=2.0, angle=60.0, increments=2)
    assert sol.info["residual"] < 1e-10 and np.abs(sol.tangential_forces).max() > 0.05
    # the same seed, the same packing, bit for bit, whatever ran in the process before
    again = micro.deposit(16, 8, polydispersity=0.1, friction=0.5, wall_friction=0.35, seed=7, force_tol=1e-6,
                          pour_friction=0.0, pour_wall_friction=0.0)
    assert np.array_equal(again.positions, pk.positions)
    assert np.array_equal(again.tangential_forces, pk.tangential_forces)


def _dirty_heap(value, largest=8192):
    """Fill freed heap memory of every small size with the float64 ``value`` (glibc hands
    such chunks to the next allocations of their size): memory a library reads without
    setting then holds ``value`` instead of whatever the process left there."""
    import ctypes

    libc = ctypes.CDLL("libc.so.6")
    libc.malloc.restype = ctypes.c_void_p
    libc.malloc.argtypes = [ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    blocks = []
    for size in range(16, largest, 16):
        for _ in range(8):
            p = libc.malloc(size)
            (ctypes.c_double * (size // 8)).from_address(p)[:] = [value] * (size // 8)
            blocks.append(p)
    for p in blocks:
        libc.free(p)


@needs_lammps
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the heap is filled through glibc")
@pytest.mark.parametrize("value", [0.0, 0.1])
def test_friction_switched_on_at_rest_does_not_read_unset_engine_memory(value):
    """Switching friction on at rest changes LAMMPS's contact law (``pair_coeff``); the
    relaxation after it must run LAMMPS's setup, without which the new contact model's
    time step is whatever the heap held: the packing then depended on what ran earlier in
    the process, and a heap holding 0.1 fed energy in for ever (the CI failure: kinetic
    energy per particle ~1e-5, net forces ~20 weights at max_steps)."""
    kw = {"polydispersity": 0.1, "friction": 0.5, "wall_friction": 0.35, "seed": 7, "force_tol": 1e-6,
          "pour_friction": 0.0, "pour_wall_friction": 0.0, "max_steps": 100_000}
    clean = micro.deposit(16, 8, **kw)
    _dirty_heap(value)
    dirty = micro.deposit(16, 8, **kw)
    assert np.array_equal(dirty.positions, clean.positions)
    assert np.array_equal(dirty.tangential_forces, clean.tangential_forces)
    assert dirty.meta["stages"] == clean.meta["stages"]


# ----------------------------------------------------------------------------- compress
@needs_lammps
def test_compressed_bidisperse_packing_reaches_the_pressure():
    pk = micro.compress_packing(12, 12, pressure=6.0, seed=1, force_tol=1e-6)
    assert pk.gravity == 0.0 and pk.top_wall is not None
    # the four walls' normal force per unit length, from the read-back contacts
    width, height = pk.right_wall - pk.left_wall, pk.top_wall
    P = -pk.wall_normal_forces.sum() / (2 * (width + height))
    assert abs(P - 6.0) < 0.02 * 6.0
    assert set(np.unique(pk.wall_side)) == {FLOOR, LEFT, RIGHT, TOP}
    force, torque = pk.balance()
    assert np.abs(force).max() < 2e-6 and np.abs(torque).max() < 2e-6
    # bidisperse 1 : 1.4 by diameter, half and half
    d = np.sort(2 * pk.radius)
    assert np.isclose(d[-1] / d[0], 1.4) and np.isclose(d.mean(), 1.0)
    # jammed: packing fraction near (below, with walls) the random close packing of 0.84,
    # and the non-rattlers have more than 3 contacts on average (isostatic is 4 - wall share)
    assert 0.78 < pk.meta["packing_fraction"] < 0.86
    keep = np.setdiff1d(np.arange(pk.n_particles), pk.rattlers)
    assert pk.coordination()[keep].mean() > 3.5
    assert np.all(pk.coordination()[keep] >= 3)


# ----------------------------------------------------------------------------- pieces
def test_rattlers_are_pruned_to_a_fixed_point():
    """A particle held by 3 contacts becomes a rattler when one of its supports is one."""
    bonds = np.array([[0, 1], [1, 2], [2, 3], [0, 3], [3, 4]])
    walls = np.array([0, 0, 1, 2, 3])
    # 4 has one contact (a rattler); then 3 has 3 (2, 0 and walls) and stays
    np.testing.assert_array_equal(find_rattlers(5, bonds, walls, 3), [4])
    # with the contact 2-3 carrying no force, 2 has 2 contacts: it goes, then 1, 3 and 0 in
    # turn (a cascade); with 2 needed, only 4 goes
    carrying = np.array([True, True, False, True, True])
    np.testing.assert_array_equal(find_rattlers(5, bonds, walls, 3, carrying), [0, 1, 2, 3, 4])
    np.testing.assert_array_equal(find_rattlers(5, bonds, walls, 2, carrying), [4])


def test_top_layer_of_a_pyramid():
    # two disks on the floor, one on top of them: the top one and the outer halves of the
    # bottom ones are seen from above
    pos = np.array([[0.5, 0.5], [1.5, 0.5], [1.0, 0.5 + np.sqrt(3) / 2], [3.5, 0.5]])
    r = np.full(4, 0.5)
    np.testing.assert_array_equal(top_layer(pos, r, 0.0, 4.0), [0, 2, 1, 3])
    # a disk hidden under a bigger one is not
    pos = np.array([[1.0, 0.3], [1.0, 1.3]])
    np.testing.assert_array_equal(top_layer(pos, np.array([0.3, 0.7]), 0.0, 2.0), [1])


def test_radii_distributions():
    r = sample_radii(10000, 0.2, rng=1)
    assert r.max() <= 0.5 / 0.9 and r.min() >= 0.5 / 0.9 * 0.8 and abs(r.mean() - 0.5) < 0.002
    r = sample_radii(101, 0.0, "bidisperse", 1.4, rng=1)
    assert np.isclose(2 * r.mean(), 1.0) and set(np.round(r / r.min(), 12)) == {1.0, 1.4}


@pytest.mark.parametrize("kwargs, match", [
    (dict(columns=1), "columns"),
    (dict(rows=0), "rows"),
    (dict(columns=2.5), "columns"),
    (dict(polydispersity=1.0), "polydispersity"),
    (dict(polydispersity=-0.1), "polydispersity"),
    (dict(friction=-0.1), "friction"),
    (dict(wall_friction=float("nan")), "wall_friction"),
    (dict(kn=0.0), "kn"),
    (dict(kt=-1.0), "kt"),
    (dict(kt=7000.0), "kt must be in \\[0, kn\\]"),
    (dict(size_distribution="lognormal"), "size_distribution"),
    (dict(size_ratio=0.5), "size_ratio"),
    (dict(seed=-1), "seed"),
    (dict(seed="a"), "seed"),
    (dict(damping=0.0), "damping"),
    (dict(rest_energy=0.0), "rest_energy"),
    (dict(top_force=-1.0), "top_force"),
    (dict(final_gravity=0.0), "final_gravity: 0 needs a top_force"),
    (dict(final_gravity=-1.0), "final_gravity"),
    (dict(pour_wall_friction=-0.1), "pour_wall_friction"),
    (dict(pour_friction=-0.1), "pour_friction"),
    (dict(columns=10**6, rows=10**6), "columns \\* rows must be at most"),   # was a MemoryError in numpy
])
def test_bad_input_is_refused_before_the_engine_runs(kwargs, match):
    args = dict(columns=4, rows=3)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        micro.deposit(**args)


@pytest.mark.parametrize("kwargs, match", [
    (dict(pressure=0.0), "pressure"),
    (dict(pressure=1000.0), "pressure must be <= 0.05 kn"),
    (dict(rows=1), "rows"),
    (dict(pressure_tol=1.0), "pressure_tol"),
    (dict(columns=10**5, rows=10**5), "columns \\* rows must be at most"),
])
def test_compression_bad_input(kwargs, match):
    args = dict(columns=4, rows=3)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        micro.compress_packing(**args)


@needs_lammps
def test_a_run_that_cannot_come_to_rest_in_time_says_so():
    with pytest.raises(NotAtRestError, match="max_steps") as err:
        micro.deposit(4, 3, seed=1, max_steps=100, check_every=50)
    assert err.value.reason == "max_steps" and err.value.steps == 100


@needs_lammps
def test_motion_that_energy_feeds_is_refused_long_before_max_steps():
    """A disk driven round a circle by a rotating force (no gravity, far from the walls)
    moves for ever at a steady kinetic energy and net force: refused as motion that does
    not decay, with the disk named, after DECAY_TIME of damped dynamics (not max_steps)."""
    radius, mass = np.array([0.5]), np.array([1.0])
    dt = _timestep(6000.0, mass)
    with engine.lammps_session() as lmp:
        wall = _setup(lmp, radius, mass, np.array([[5.0, 5.0]]), np.zeros((1, 2)), ((0.0, 10.0), (0.0, 10.0)),
                      6000.0, 3000.0, 0.5, 0.5, 0.5, 0.0, dt)
        _walls(lmp, wall, 0.0, 10.0, 0.0)
        _drag(lmp, 1.0)
        lmp.command("variable fx equal cos(time)")
        lmp.command("variable fz equal sin(time)")
        lmp.command("fix drive all addforce v_fx v_fz 0")
        with pytest.raises(NotAtRestError, match="does not decay") as err:
            _relax(lmp, 1, REST_ENERGY, 1e-6, 500, 1_000_000)
    assert err.value.reason == "no decay" and err.value.particle == 0
    assert err.value.steps <= DECAY_TIME / dt + 2 * 500
    assert err.value.net_force > 0.5 and err.value.kinetic_energy > 0.1


# ----------------------------------------------------------------------------- picture
@needs_lammps
def test_packings_example_draws_both_systems(tmp_path):
    """examples/packings.py pours both systems of the paper (small here) and saves their
    pictures; line widths are proportional to the contact forces."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("packings_example", os.path.join(ROOT, "examples", "packings.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    systems = mod.main(["--out", str(tmp_path), "--columns", "10", "--rows", "5", "--paper-columns", "10",
                        "--paper-rows", "5"])
    for name in ("frictionless", "frictional"):
        for ext in ("png", "pdf"):
            assert (tmp_path / f"packing_{name}.{ext}").stat().st_size > 5000
    pk = systems["frictional"]
    assert pk.friction == 0.94 and pk.wall_friction == 0.35
    _, _, lines = packing_plot(pk)
    widths = np.asarray(lines["contacts"].get_linewidths())
    f = np.hypot(pk.normal_forces, pk.tangential_forces)
    np.testing.assert_allclose(widths / f, widths[0] / f[0], rtol=1e-12)
    assert np.isclose(max(widths.max(), np.max(lines["walls"].get_linewidths())), 3.0)


def _read_back_case(frac, seed=0):
    """A packing's geometry with random tangential forces, a fraction ``frac`` of them read
    back wrong: (net forces applied, net forces rebuilt from the read-back, args, true ft)."""
    pk = micro.hexagonal_packing(24, 12)
    pos, r, b = pk.positions, pk.radius, np.asarray(pk.bonds)
    n = len(r)
    rng = np.random.default_rng(seed)
    ft = 3.0 * rng.normal(size=len(b))

    def net(f):
        return net_load(n, pos, r, b, pk.normal_forces, f, pk.wall_particles, pk.wall_side, pk.wall_normal_forces,
                        pk.wall_tangential_forces, np.zeros(n), 0.0)

    wrong = ft.copy()
    hit = rng.random(len(b)) < frac
    wrong[hit] = 10.0 * rng.normal(size=int(hit.sum()))
    return net(ft), net(wrong), (pos, r, b, wrong), ft, net, int(hit.sum())


@pytest.mark.parametrize("frac", [0.003, 0.05, 1.0])
def test_wrong_tangential_read_backs_are_repaired_exactly(frac):
    # a wrong value shows on both particles of its contact; the contacts of a mismatched
    # particle with one that matches are right and must stay so (solving for them too, from one
    # particle's equations, unbalanced the particle that matched: net errors of ~4 weights)
    true_net, mine, (pos, r, b, wrong), ft, net, k = _read_back_case(frac)
    fixed, changed = _repair_tangential(true_net, mine, pos, r, b, wrong, 1e-9)
    assert changed == k > 0
    assert np.abs(fixed - ft).max() < 1e-10
    assert np.abs(net(fixed) - true_net).max() < 1e-10


@pytest.mark.parametrize("dense_block", [0, 10_000])
def test_least_norm_blocks_equal_one_dense_lstsq(dense_block, monkeypatch):
    # over- and underdetermined blocks side by side: the least-norm least-squares solution,
    # block by block (dense or LSQR), equals one dense lstsq of the whole matrix
    rng = np.random.default_rng(3)
    blocks = [sp.random(m, n, density=0.6, random_state=rng) for m, n in ((6, 3), (3, 7), (9, 9), (1, 4), (12, 5))]
    A = sp.block_diag(blocks, format="csr")
    perm_r, perm_c = rng.permutation(A.shape[0]), rng.permutation(A.shape[1])
    A = A[perm_r][:, perm_c]
    rhs = rng.normal(size=A.shape[0])
    monkeypatch.setattr(deposition, "DENSE_BLOCK", dense_block)
    x = deposition._least_norm(A, rhs)
    ref = np.linalg.lstsq(A.toarray(), rhs, rcond=None)[0]
    assert np.abs(x - ref).max() < 1e-10 * np.abs(ref).max()
