"""micro.solve(..., load_width): the point force spread over the top row, each top-row particle
taking the part of the uniform traction F / w over its own cell (the one-sided continuum's load
of the same width): the shares, the total force and its moment, balance, the harmonic
superposition it must equal, and the refusals."""

import numpy as np
import pytest

import micro
from micro.load import load_shares, max_load_width, top_span


def _net(columns=21, rows=8):
    return micro.triangular_lattice(columns, rows)


def _cell_overlap(net, w):
    """Independent shares: the overlap of each top particle's cell [x - 1/2, x + 1/2] with the
    load's interval, by a fine midpoint rule over the interval."""
    x0 = net.positions[net.load_particle, 0]
    s = np.linspace(x0 - w / 2, x0 + w / 2, 400_001)
    sm = 0.5 * (s[1:] + s[:-1])
    top = net.top_particles
    xt = net.positions[top, 0]
    nearest = top[np.argmin(np.abs(sm[:, None] - xt[None, :]), axis=1)]
    ids, counts = np.unique(nearest, return_counts=True)
    return dict(zip(ids.tolist(), (counts / len(sm)).tolist()))


@pytest.mark.parametrize("w", [1.6, 2.0, 3.0, 4.5, 7.0])
def test_shares_are_the_traction_over_each_cell(w):
    net = _net()
    parts, shares = load_shares(net, net.load_particle, w)
    ref = _cell_overlap(net, w)
    assert sorted(parts.tolist()) == sorted(ref)
    for p, s in zip(parts.tolist(), shares.tolist()):
        assert s == pytest.approx(ref[p], abs=1e-5)
    assert np.all(shares > 0) and abs(shares.sum() - 1.0) <= 1e-15


@pytest.mark.parametrize("angle", [90.0, 60.0])
@pytest.mark.parametrize("one_sided", [False, True])
def test_the_spread_force_is_the_force_and_the_network_balances(angle, one_sided):
    net = _net()
    F, w, g = 40.0, 5.0, 1.0
    sol = micro.solve(net, force=F, angle=angle, gravity=g, one_sided=one_sided, load_width=w)
    assert sol.info["load_width"] == w
    ext = sol.external_forces.copy()
    ext[:, 1] += g  # the weights
    fx, fz = F * np.cos(np.radians(angle)) if angle != 90 else 0.0, -F * np.sin(np.radians(angle))
    assert abs(ext[:, 0].sum() - fx) <= 1e-14 * F and abs(ext[:, 1].sum() - fz) <= 1e-14 * F
    # spread symmetrically about the loaded particle: no moment about it
    x0 = net.positions[net.load_particle, 0]
    assert abs(np.dot(net.positions[:, 0] - x0, ext[:, 1])) <= 1e-13 * F
    assert np.count_nonzero(ext[:, 1]) == 5
    # every particle in balance, and the floor (with the roller walls) holds the whole load
    assert np.abs(sol.net_forces()).max() <= 1e-9 * F
    _, fzf = sol.floor_forces()
    assert fzf.sum() == pytest.approx(fz - g * net.n_particles, rel=1e-12)


def test_a_width_up_to_one_cell_is_the_point_force_and_a_spread_is_the_sum_of_point_forces():
    net = _net()
    point = micro.solve(net, force=10.0, gravity=1.0, one_sided=True)
    for w in (1e-6, 0.5, 1.0):
        same = micro.solve(net, force=10.0, gravity=1.0, one_sided=True, load_width=w)
        assert np.array_equal(same.bond_forces, point.bond_forces)
    # harmonic springs: the spread load is the superposition of point forces on its particles
    spread = micro.solve(net, force=9.0, load_width=3.0)
    parts, shares = load_shares(net, net.load_particle, 3.0)
    total = sum(micro.solve(net, force=9.0 * s, load_particle=int(p)).bond_forces for p, s in zip(parts, shares))
    assert np.abs(spread.bond_forces - total).max() <= 1e-12 * 9.0


@pytest.mark.parametrize("bad", [-1.0, 1e-9, 22.5, float("nan"), "3", True, None])
def test_bad_widths_are_refused(bad):
    net = _net()
    assert top_span(net) == 21.0
    with pytest.raises(ValueError, match="load_width"):
        micro.solve(net, force=1.0, load_width=bad)


def test_a_spread_load_needs_a_top_row_centre_and_stays_off_mirror_walls():
    net = _net()
    inner = int(np.setdiff1d(np.arange(net.n_particles), net.top_particles)[net.n_particles // 2])
    with pytest.raises(ValueError, match="load_width=3 .*not a top-row particle"):
        micro.solve(net, force=1.0, load_width=3.0, load_particle=inner)
    micro.solve(net, force=1.0, walls="mirror", load_width=3.0)  # well inside: accepted
    with pytest.raises(ValueError, match="load_width=21 reaches a mirror wall"):
        micro.solve(net, force=1.0, walls="mirror", load_width=21.0)


def test_a_spread_load_stays_on_the_top_surface():
    # centred on a top-row particle off the middle, a load reaching past the row's end would be
    # renormalised onto what is left (the corner particle of 21 columns took 1/2 of a width-3 load,
    # not 1/3, and the traction was no longer F / w): refused with the widest width allowed there
    net = _net()
    corner = int(net.top_particles[np.argmin(net.positions[net.top_particles, 0])])
    assert max_load_width(net, corner) == pytest.approx(1.0)
    s = micro.solve(net, force=1.0, load_width=1.0, load_particle=corner)
    assert s.info["load_width"] == 1.0
    with pytest.raises(ValueError, match=r"load_width must be .*\[1e-6, 1\] .*load_particle="):
        micro.solve(net, force=1.0, load_width=3.0, load_particle=corner)
    # 20 columns: the loaded particle at x = 0 is not the middle of the row (x from -9 to 10)
    even = _net(columns=20)
    assert top_span(even) == pytest.approx(20.0)
    assert max_load_width(even, even.load_particle) == pytest.approx(19.0)
    with pytest.raises(ValueError, match="load_width must be"):
        micro.solve(even, force=1.0, load_width=20.0)
    parts, shares = load_shares(even, even.load_particle, 19.0)
    x = even.positions[parts, 0]
    assert abs(np.sum(shares * x)) <= 1e-12  # centred: no moment about the loaded particle
    assert micro.solve(net, force=1.0, load_width=-0.0).info["load_width"] == 0.0
    assert str(micro.solve(net, force=1.0, load_width=-0.0).info["load_width"]) == "0.0"
