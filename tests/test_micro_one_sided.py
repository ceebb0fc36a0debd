"""One-sided springs (no tension) under gravity: complementarity, uniqueness, and the
seed's double-peaked floor response to a force of 150 particle weights."""

import numpy as np
import pytest

import micro
from micro.active_set import ActiveSetConvergenceError
from micro.stiffness import compatibility


@pytest.fixture(scope="module")
def lattice():
    return micro.triangular_lattice(41, 20)


@pytest.fixture(scope="module")
def loaded(lattice):
    return micro.solve(lattice, force=150.0, gravity=1.0, one_sided=True)


@pytest.fixture(scope="module")
def weight_only(lattice):
    return micro.solve(lattice, force=0.0, gravity=1.0, one_sided=True)


def extensions(sol):
    return compatibility(sol.network) @ sol.displacements.ravel()


def test_no_tension_and_complementarity(loaded):
    f = loaded.bond_forces
    scale = np.abs(f).max()
    assert f.max() <= 1e-12 * scale                    # no bond carries tension
    e = extensions(loaded)
    ob = loaded.open_bonds
    assert ob.sum() > 0
    assert np.all(f[ob] == 0.0)                         # open bonds carry nothing
    assert e[ob].min() >= -1e-10 * np.abs(e).max()      # ... and have a non-compressive gap
    assert np.allclose(f[~ob], loaded.network.stiffness[~ob] * e[~ob], rtol=0, atol=1e-12 * scale)
    assert np.abs(loaded.net_forces()).max() <= 1e-10 * 150.0   # balance on every particle
    x, fz = loaded.floor_forces()
    assert abs(fz.sum() + 150.0 + loaded.network.n_particles) <= 1e-10 * 150.0


def test_independent_of_starting_active_set(lattice, loaded):
    rng = np.random.default_rng(1)
    for start in (rng.random(lattice.n_bonds) < 0.3, lattice.family == 0, np.ones(lattice.n_bonds, bool)):
        other = micro.solve(lattice, force=150.0, gravity=1.0, one_sided=True, initial_open=start)
        # the same forces; the same open set wherever a bond is not exactly at contact
        # (bonds with zero extension, e.g. between two held floor particles, may be either)
        e = extensions(loaded)
        definite = np.abs(e) > 1e-9 * np.abs(e).max()
        assert np.array_equal(other.open_bonds[definite], loaded.open_bonds[definite])
        assert np.abs(other.bond_forces - loaded.bond_forces).max() <= 1e-9 * np.abs(loaded.bond_forces).max()


def test_horizontal_bonds_below_load_disconnect_and_response_double_peaks(lattice, loaded, weight_only):
    net = lattice
    mid = net.positions[net.bonds].mean(axis=1)
    ztop = net.positions[:, 1].max()
    # horizontal bonds from 3 to 12 rows below the loaded (compressed) surface, under the load
    below = (net.family == 0) & (np.abs(mid[:, 0]) < 2.0) & (mid[:, 1] < ztop - 2.5) & (mid[:, 1] > ztop - 10.5)
    assert below.sum() > 20 and loaded.open_bonds[below].all()
    assert not weight_only.open_bonds[below].any() or weight_only.bond_forces[below].min() > -1e-9
    x, fz = loaded.floor_forces()
    _, fg = weight_only.floor_forces()
    response = -(fz - fg)                               # floor response to the point force, > 0
    centre = np.argmin(np.abs(x))
    window = np.abs(x) < 0.4 * x.max()
    peak = np.argmax(np.where(window, response, -np.inf))
    assert abs(x[peak]) >= 3.0                          # the maximum is off-centre ...
    assert response[peak] > 1.5 * response[centre]      # ... well above the centre: two peaks
    assert np.allclose(response, response[::-1], rtol=1e-9)
    # the harmonic lattice responds with a single central peak
    harmonic = -micro.solve(net, force=150.0, gravity=1.0).floor_forces()[1] - (-micro.solve(
        net, force=0.0, gravity=1.0).floor_forces()[1])
    assert np.argmax(harmonic) == centre


def test_convergence_failure_is_reported(lattice):
    with pytest.raises(ActiveSetConvergenceError, match="max_iterations"):
        micro.solve(lattice, force=150.0, gravity=1.0, one_sided=True, max_iterations=2)


def test_bad_initial_set(lattice):
    with pytest.raises(ValueError, match="initial_open"):
        micro.solve(lattice, gravity=1.0, one_sided=True, initial_open=np.ones(3, bool))


def test_one_sided_reuses_factorisation(loaded):
    info = loaded.info
    assert info["iterations"] >= 2
    assert info["factorizations"] <= info["iterations"] + 1
