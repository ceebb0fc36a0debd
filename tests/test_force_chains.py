"""Force chains measured: the load fraction of the strong forces through the depth and
the directions of the strong contacts, for lattices and frictional packings."""

import math

import numpy as np
import pytest

import micro
from compare.force_chains import cut_fractions, strong_directions, strong_force_fraction


@pytest.fixture(scope="module")
def frictional():
    pk = micro.hexagonal_packing(21, 11, seed=5)
    return micro.solve(pk, force=30.0, angle=60.0, floor="rigid", walls="roller", increments=4)


def test_all_contacts_and_walls_carry_the_load_above_every_cut(frictional):
    """A frictional packing (full contact force, frictional side walls): in every slice
    the crossing contacts plus the walls above carry the whole vertical load above, to
    round-off; the walls take a share, the strong contacts most of it."""
    ff = strong_force_fraction(frictional)
    assert len(ff.z) >= 8
    assert np.max(np.abs(ff.total + ff.wall - 1.0)) < 1e-10
    assert np.max(np.abs(ff.wall)) > 1e-3
    assert np.all((ff.strong > 0.3) & (ff.strong < ff.total + 1e-12))
    sl = strong_force_fraction(frictional, mean="slice")
    assert np.max(np.abs(sl.total + sl.wall - 1.0)) < 1e-10


def test_frictionless_walls_leave_the_whole_load_to_the_contacts():
    pk = micro.hexagonal_packing(21, 11, seed=5, friction=0.0, wall_friction=0.0, kt=0.0)
    sol = micro.solve(pk, force=30.0, angle=90.0)
    ff = strong_force_fraction(sol)
    assert np.max(np.abs(ff.wall)) < 1e-12
    assert np.max(np.abs(ff.total - 1.0)) < 1e-10


def test_an_exponential_force_distribution_gives_two_over_e():
    """Forces with P(f) = exp(-f) (mean 1) all crossing one cut vertically: those above
    the mean carry int_1^inf f e^-f df = 2/e of the load (quantiles of the distribution,
    so the sum is a midpoint rule of that integral)."""
    n = 200_000
    f = -np.log1p(-(np.arange(n) + 0.5) / n)
    total, strong, wall, nc, ns = cut_fractions(np.zeros(n), np.ones(n), -f, f, [0.5], [-f.sum()], f.mean())
    assert total[0] == pytest.approx(1.0, abs=1e-12)
    assert abs(strong[0] - 2 / math.e) < 1e-4
    assert ns[0] == pytest.approx(n / math.e, rel=1e-3)  # P(f > 1) = 1/e


def test_strong_directions_of_a_near_crystal_follow_the_lattice(frictional):
    """In a slightly polydisperse triangular packing every contact lies along 0 or
    +-60 degrees: the histogram puts its weight there, none near +-30 or 90."""
    h = strong_directions(frictional, bins=36)
    assert h.strong.sum() == pytest.approx(1.0, abs=1e-12) and h.all.sum() == pytest.approx(1.0, abs=1e-12)
    assert h.share_near([0.0, 60.0, -60.0], tolerance=5.0) > 0.99
    assert h.share_near([30.0, -30.0, 90.0], tolerance=5.0) < 1e-12
    np.testing.assert_allclose(h.centres[[0, -1]], [-85.0, 90.0])
    with pytest.raises(ValueError, match="bins"):
        strong_directions(frictional, bins=1)


def test_a_uniform_top_load_on_a_frictional_packing():
    """``top_force`` pushes every top-layer particle down; the slices balance it (with the
    weight) to round-off, and a negative one is refused by name."""
    pk = micro.hexagonal_packing(21, 11, seed=5)
    sol = micro.solve(pk, force=0.0, top_force=5.0, increments=2)
    ext = sol.external_forces.sum(axis=0)
    assert ext[1] == pytest.approx(-(pk.weight.sum() + 5.0 * len(pk.top_particles)), rel=1e-13)
    ff = strong_force_fraction(sol)
    assert np.max(np.abs(ff.total + ff.wall - 1.0)) < 1e-10
    with pytest.raises(ValueError, match="top_force"):
        micro.solve(pk, force=0.0, top_force=-1.0)


def test_resting_state_is_the_packing_at_rest():
    """A packing's own resting state as a solution: no displacement, its weight as the
    load, balanced as the packing is, and measured like any solution."""
    pk = micro.hexagonal_packing(21, 11, seed=5)
    rest = micro.resting_state(pk)
    force, torque = pk.balance()
    scale = np.abs(pk.normal_forces).max()
    assert rest.info["residual"] == pytest.approx(max(np.abs(force).max(), np.abs(torque).max()) / scale, rel=1e-6,
                                                  abs=1e-13)
    assert rest.info["residual"] < 1e-10
    np.testing.assert_array_equal(rest.bond_forces, pk.normal_forces)
    ff = strong_force_fraction(rest)
    assert np.max(np.abs(ff.total + ff.wall - 1.0)) < 1e-9
    with pytest.raises(ValueError, match="pk"):
        micro.resting_state(micro.triangular_lattice(5, 4))


def test_the_fraction_figure_shows_every_fraction(tmp_path, monkeypatch):
    """A rearranged state's contacts can carry more than the load above a cut (the walls give
    some back: 'all forces' above 1.1 on the 15 degree hand-over); a fixed 0-1.1 axis cut the
    curve off the figure."""
    from compare import force_chains
    from compare.force_chains import ForceFraction

    drawn = []
    monkeypatch.setattr(force_chains, "save_figure", lambda fig, folder, stem: drawn.append(fig) or [])
    d = np.linspace(1.0, 20.0, 8)
    high = ForceFraction(z=d, depth=d, total=np.linspace(1.0, 1.6, 8), strong=np.full(8, 0.8),
                         n_crossing=np.ones(8), n_strong=np.ones(8), label="rearranged")
    force_chains.plot_fractions([high], tmp_path)
    lo, hi = drawn[0].axes[0].get_ylim()
    assert lo <= 0.0 and hi >= 1.6
    usual = ForceFraction(z=d, depth=d, total=np.ones(8), strong=np.full(8, 0.8), n_crossing=np.ones(8),
                          n_strong=np.ones(8))
    force_chains.plot_fractions([usual], tmp_path)
    assert drawn[1].axes[0].get_ylim() == (0.0, 1.1)   # the usual axis for the usual states
