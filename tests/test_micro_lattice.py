"""Network geometry, disorder readings and bad input of micro.triangular_lattice."""

import math

import numpy as np
import pytest

import micro
from micro.lattice import SEED_ENSEMBLE


def test_geometry_symmetric_layout():
    net = micro.triangular_lattice(7, 4, K1=2.0, K2=3.0)
    rows = net.row
    # long top row (7), alternating 6 / 7 down to the bottom
    assert np.bincount(rows).tolist() == [6, 7, 6, 7]
    z = net.positions[:, 1]
    assert np.allclose(z[rows == 0], 0.5)  # disks touch the floor z = 0
    assert np.allclose(np.diff(np.unique(np.round(z, 12))), math.sqrt(3) / 2)
    lp = net.load_particle
    assert rows[lp] == 3 and net.positions[lp, 0] == 0.0
    # mirror symmetric about the load particle
    mirrored = net.positions * [-1, 1]
    d = np.linalg.norm(mirrored[:, None, :] - net.positions[None, :, :], axis=2)
    assert np.allclose(d.min(axis=1), 0.0, atol=1e-12)
    # perfect lattice: unit bonds, K1 horizontal, K2 oblique, interior coordination 6
    assert np.allclose(net.lengths, 1.0) and np.allclose(net.rest_length, 1.0)
    horizontal = np.abs(net.directions[:, 1]) < 1e-12
    assert np.all(net.stiffness[horizontal] == 2.0) and np.all(net.stiffness[~horizontal] == 3.0)
    inner = (rows > 0) & (rows < 3) & (np.abs(net.positions[:, 0]) < 2.4)
    assert np.all(net.coordination()[inner] == 6)


def test_staggered_square_of_the_seed():
    net = micro.triangular_lattice(31, 35, layout="staggered")
    assert net.n_particles == 1085
    width = np.ptp(net.positions[:, 0]) + 1
    height = np.ptp(net.positions[:, 1]) + 1
    assert abs(width / height - 1) < 0.05


def test_disorder_readings_are_what_they_say():
    n = 12 * 12
    for kind in micro.DISORDER_KINDS:
        net = micro.triangular_lattice(12, 12, disorder=0.04, seed=5, disorder_kind=kind, layout="staggered")
        d = net.positions - net.meta["lattice_positions"]
        assert d.shape == (n, 2)
        if kind == "uniform":
            assert np.abs(d).max() <= 0.04 and np.abs(d).max() > 0.035
        elif kind == "sign":
            assert np.allclose(np.abs(d), 0.04)
        elif kind == "radial":
            assert np.allclose(np.linalg.norm(d, axis=1), 0.04)
        else:
            assert 0.03 < d.std() < 0.05
    a = micro.triangular_lattice(9, 9, disorder=0.03, seed=7)
    b = micro.triangular_lattice(9, 9, disorder=0.03, seed=7)
    c = micro.triangular_lattice(9, 9, disorder=0.03, seed=8)
    assert np.array_equal(a.positions, b.positions) and not np.array_equal(a.positions, c.positions)


def test_cutoff_rest_length_is_initial_length():
    net = micro.triangular_lattice(15, 15, disorder=0.02, cutoff=1.02, seed=1)
    assert np.all(net.lengths < 1.02)
    assert np.array_equal(net.rest_length, net.lengths)
    assert 0.05 < micro.dilution(net) < 0.2


def test_seed_ensemble_recipe_constants():
    assert SEED_ENSEMBLE["cutoff"] == 1.02 and SEED_ENSEMBLE["layout"] == "staggered"
    net = micro.triangular_lattice(**SEED_ENSEMBLE, seed=0)
    assert net.n_particles == 1085


@pytest.mark.parametrize("kwargs, name", [
    (dict(K1=-1.0), "K1"),
    (dict(K2=0.0), "K2"),
    (dict(K2=-2.0), "K2"),
    (dict(cutoff=0.5), "cutoff"),
    (dict(cutoff=0.0), "cutoff"),
    (dict(rows=1), "rows"),
    (dict(columns=1), "columns"),
    (dict(disorder=0.5), "disorder"),
    (dict(disorder=0.7), "disorder"),
    (dict(disorder=-0.1), "disorder"),
    (dict(disorder_kind="lorentzian"), "disorder_kind"),
    (dict(layout="hex"), "layout"),
    # used to hang in numpy for minutes instead of refusing
    (dict(columns=10**9, rows=10**9), "columns \\* rows must be at most 1e\\+08"),
])
def test_bad_lattice_input(kwargs, name):
    args = dict(columns=5, rows=4)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        micro.triangular_lattice(**args)


@pytest.mark.parametrize("kwargs, name", [
    (dict(load_particle=10_000), "load_particle"),
    (dict(load_particle=-1), "load_particle"),
    (dict(force=-1.0), "force"),
    (dict(angle=200.0), "angle"),
    (dict(gravity=-1.0), "gravity"),
    (dict(walls="sticky"), "walls"),
    (dict(floor="ice"), "floor"),
    (dict(floor=("winkler", 0.0, 1.0)), "kn"),
    (dict(floor={"kn": 1.0, "kt": -1.0}), "kt"),
    (dict(increments=3), "increments: not an option of micro.solve for a network"),
])
def test_bad_solve_input(kwargs, name):
    net = micro.triangular_lattice(5, 4)
    with pytest.raises(ValueError, match=name):
        micro.solve(net, **kwargs)


def test_non_positive_stiffness_in_network_refused():
    import dataclasses

    net = micro.triangular_lattice(5, 4)
    bad = dataclasses.replace(net, stiffness=np.where(np.arange(net.n_bonds) == 3, 0.0, 1.0))
    with pytest.raises(ValueError, match="stiffness"):
        micro.solve(bad)
