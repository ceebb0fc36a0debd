"""The quasi-static frictional solver against LAMMPS's damped relaxation of the same load path.

Skipped when LAMMPS cannot be loaded.  The bound asserted is the one the geometrically
linear solver implies (``micro.relax``): it keeps every contact's direction fixed, so a
contact force ``f`` (resting ``f_0`` plus the load's share, at most ``|f_0| + F``) turned by
the relative motion of its disks (at most ``2 |u|_max / d``, ``d = 1`` the mean diameter)
differs from the engine's by at most ``2 (|f_0|_max + F) |u|_max``, plus the engine's rest
tolerance; the contact states agree where the path holds no slip.
"""

import numpy as np
import pytest

pytest.importorskip("lammps")

import micro
from micro import engine
from micro.relax import EngineState, compare_states, relax_load_path

pytestmark = pytest.mark.skipif(not engine.available(), reason="LAMMPS cannot be loaded")

PAPER = {"polydispersity": 8e-3, "friction": 0.94, "wall_friction": 0.35, "kn": 6000.0, "kt": 3000.0}
FORCE_TOL = 1e-5  # relax_load_path's default rest criterion on the net force


@pytest.fixture(scope="module")
def poured():
    return micro.deposit(10, 6, seed=1, **PAPER)


@pytest.fixture(scope="module")
def poured_path(poured):
    return relax_load_path(poured, force=2.0, angle=90.0, increments=2)


def _bound(path, c, F):
    f0 = float(np.abs(path.packing.normal_forces).max())
    return 2.0 * (f0 + F) * c["u_max"] + 10 * FORCE_TOL


def test_the_springs_of_the_pour_are_loaded_exactly(poured, poured_path):
    info = poured_path.info
    xi = np.abs(np.concatenate([poured.tangential_displacement, poured.wall_tangential_displacement])).max()
    assert info["history_passes"] >= 1
    assert info["history_error"] <= 1e-12 * xi
    # set, the engine's net forces are the packing's own imbalance (its rest criterion);
    # without the springs they would be the tangential forces themselves
    assert info["set_net_force"] <= 2 * FORCE_TOL
    assert np.abs(poured.tangential_forces).max() > 1e4 * info["set_net_force"]
    # and the packing stays where it was: the same contacts
    assert info["rest_contacts"][0] == info["rest_contacts"][1] == info["rest_contacts"][2]


@pytest.mark.parametrize("level", [0, 1])
def test_poured_frictional_packing_agrees_within_the_geometric_bound(poured_path, level):
    st = poured_path.states[level]
    F = 2.0 * st.load_factor
    sol = micro.solve(poured_path.packing, force=F, angle=90.0, increments=level + 1)
    c = compare_states(st, sol)
    bound = _bound(poured_path, c, F)
    assert c["fn_max"] * F <= bound
    assert c["ft_max"] * F <= bound
    assert c["floor_max"] * F <= bound
    # nothing opens, closes or slips on this path: the same contact states
    assert c["open_diff"] == 0 and c["slip_diff_strict"] == 0 and c["new"] == 0
    # the solver's rotations are the engine's to first order in the displacements
    assert c["drot_max"] <= 0.25 * c["rot_max"]
    assert c["du_max"] <= 0.1 * c["u_max"]


def test_frictionless_crystal_agrees_with_the_one_sided_active_set():
    pk = micro.hexagonal_packing(11, 7, polydispersity=0.0, friction=0.0, wall_friction=0.0, kt=0.0)
    rest = relax_load_path(pk, force=0.0, increments=1).packing
    path = relax_load_path(rest, force=4.0, angle=90.0, increments=2)
    sol = micro.solve(path.packing, force=4.0, angle=90.0)
    c = compare_states(path.states[-1], sol)
    assert c["fn_max"] * 4.0 <= _bound(path, c, 4.0)
    assert c["ft_max"] == 0.0 and c["rot_max"] == 0.0
    assert np.abs(path.states[-1].tangential_forces).max() == 0.0
    assert c["open_diff"] == 0 and c["new"] == 0


def test_bad_input_is_refused_by_name(poured, poured_path):
    with pytest.raises(ValueError, match="pk"):
        relax_load_path(micro.triangular_lattice(4, 3), force=1.0)
    with pytest.raises(ValueError, match="force"):
        relax_load_path(poured, force=-1.0)
    with pytest.raises(ValueError, match="angle"):
        relax_load_path(poured, force=1.0, angle=200.0)
    with pytest.raises(ValueError, match="increments"):
        relax_load_path(poured, force=1.0, increments=0)
    with pytest.raises(ValueError, match="damping"):
        relax_load_path(poured, force=1.0, damping=0.0)
    sol = micro.solve(poured_path.packing, force=1.0, increments=1)
    with pytest.raises(ValueError, match="state"):
        compare_states(sol, sol)
    with pytest.raises(ValueError, match="sol"):
        compare_states(poured_path.states[0], poured_path.packing)
    assert isinstance(poured_path.states[0], EngineState)


def test_a_packing_that_gives_way_in_the_engine_is_no_solver_failure():
    # disks thrown out of the box: the packing gave way in the dynamics; its cause was "solver"
    # (the default of an unknown reason: "the iteration failed, which shows no mechanism") and
    # its target the last level at rest instead of the level that gave way
    with pytest.raises(micro.PackingInstabilityError) as err:
        relax_load_path(micro.hexagonal_packing(10, 5), force=1e6, angle=0.0, increments=2)
    e = err.value
    assert (e.reason, e.cause) == ("engine: lost disks", "engine")
    assert e.load_factor == 0.0 and e.target == 0.5
