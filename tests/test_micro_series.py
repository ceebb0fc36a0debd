"""micro.series: exact floor forces of a perfect lattice between mirror walls, and the mirror
walls of micro.solve they are exact for."""

import math

import numpy as np
import pytest

import micro
from continuum import PointForce, series
from micro import series as ms
from micro.lattice import ROW_SPACING


def sparse(columns, rows, K1, K2, floor, angle, **kw):
    net = micro.triangular_lattice(columns, rows, K1=K1, K2=K2)
    return micro.solve(net, force=1.0, angle=angle, floor=floor, walls="mirror", **kw)


CASES = [
    # columns odd/even, rows odd (long bottom row) / even (short bottom row)
    (5, 3), (12, 7), (41, 30), (60, 25),
]
FLOORS = ["rigid", "frictionless", ("winkler", 2.0, 0.5), ("winkler", 0.05, 0.0)]


@pytest.mark.parametrize("columns, rows", CASES)
@pytest.mark.parametrize("ratio", [0.01, 1.0, 100.0])
@pytest.mark.parametrize("floor", FLOORS, ids=str)
def test_equal_to_the_sparse_solve(columns, rows, ratio, floor):
    angle = 60.0 if columns % 2 else 90.0
    K2 = 0.7
    sol = sparse(columns, rows, ratio * K2, K2, floor, angle)
    x, fz = sol.floor_forces()
    xs, fs = ms.floor_forces(columns, rows, ratio * K2, K2, floor, force=1.0, angle=angle)
    np.testing.assert_array_equal(xs, x)
    assert np.abs(fs - fz).max() <= 1e-10 * np.abs(fz).max()


@pytest.mark.parametrize("angle", [0.0, 30.0, 90.0, 135.0, 180.0])
def test_any_angle(angle):
    # the horizontal part of the load is antisymmetric: at 0 and 180 degrees the floor
    # forces are odd about the load and cancel
    x, fz = sparse(31, 16, 1.0, 1.0, "rigid", angle).floor_forces()
    xs, fs = ms.floor_forces(31, 16, angle=angle)
    assert np.abs(fs - fz).max() <= 1e-10 * np.abs(fz).max()
    assert fs.sum() == pytest.approx(-math.sin(math.radians(angle)), abs=1e-13)


def test_isostatic_lattice_on_a_rigid_floor():
    x, fz = sparse(21, 12, 0.0, 1.0, "rigid", 90.0).floor_forces()
    xs, fs = ms.floor_forces(21, 12, K1=0.0)
    assert np.abs(fs - fz).max() <= 1e-10 * np.abs(fz).max()


def test_balance_at_a_large_size():
    # 1.2e6 particles: the floor carries the load to round-off
    res = ms.floor_response(1201, 1000, K1=0.3, K2=1.0, floor=("winkler", 1.0, 1.0), force=2.0, angle=70.0)
    assert res.info["n_particles"] == 1000 * 1201 - 500
    assert res.fz.sum() == pytest.approx(-2.0 * math.sin(math.radians(70.0)), rel=1e-12)
    assert len(res.x) == 1200 and res.share.sum() == 1200


def test_mirror_wall_is_the_cell_of_the_reflected_lattice():
    """The lattice of twice the width with the load and its mirror image equals, on its left
    half, the lattice with a mirror wall there: checks the half-bonds (short rows cross the
    middle plane), the halved floor springs and weights on the plane, against full bonds,
    springs and weights in the wide lattice."""
    C, R = 9, 8  # short bottom row: the half-bond acts on the floor particles too
    W = C - 1
    floor = ("winkler", 1.5, 0.4)
    small = micro.triangular_lattice(C, R, K1=0.6, K2=1.0)
    wide = micro.triangular_lattice(2 * W + 1, R, K1=0.6, K2=1.0)
    # the small lattice's load particle (top centre, x = 0) and its image in the wide one
    xw = wide.positions[:, 0] - wide.positions[wide.top_particles, 0].min()
    top = wide.top_particles
    a = top[np.argmin(np.abs(xw[top] - W / 2))]
    b = top[np.argmin(np.abs(xw[top] - 3 * W / 2))]
    for angle, gravity in ((60.0, 0.0), (90.0, 0.3)):
        s = micro.solve(small, angle=angle, floor=floor, walls="mirror", gravity=gravity)
        w1 = micro.solve(wide, angle=angle, floor=floor, walls="mirror", gravity=gravity, load_particle=a)
        w2 = micro.solve(wide, angle=180.0 - angle, floor=floor, walls="mirror", load_particle=b)
        _, fs = s.floor_forces()
        _, f1 = w1.floor_forces()
        _, f2 = w2.floor_forces()
        fw = f1 + f2
        n = len(fs)
        # left cell of the wide lattice; a floor particle on the middle plane is shared
        left = fw[:n].copy()
        if R % 2:
            left[-1] /= 2
        assert np.abs(left - fs).max() <= 1e-12 * np.abs(fs).max()
        assert np.abs(fw[::-1][:n] - left).max() <= 1e-12 * np.abs(fs).max()  # mirror symmetric


def test_mirror_differs_from_roller_only_by_the_wall_rules():
    net = micro.triangular_lattice(21, 10)
    m = micro.solve(net, walls="mirror")
    r = micro.solve(net, walls="roller")
    assert np.all(m.displacements[net.left_particles, 0] == 0)
    d = np.abs(m.floor_forces()[1] - r.floor_forces()[1]).max() / np.abs(r.floor_forces()[1]).max()
    assert 1e-3 < d < 0.2  # the half-bonds change the response near the walls
    # the half-bond forces are wall reactions: the walls carry no net vertical force
    p, _, f = m.boundary_contacts()
    assert f[:, 1].sum() + m.external_forces[:, 1].sum() == pytest.approx(0.0, abs=1e-12)
    assert micro.equivalent_slab(net, walls="mirror").walls == "roller"


def test_series_approaches_the_continuum_as_one_over_h_everywhere():
    # mirror walls leave no zig-zag boundary layer: every contact, corners included, is compared
    hs, errs = [], []
    for R in (33, 129, 513):
        C = 2 * (R - 1) + 1  # L/h ~ 2.3, odd: a centred load
        res = ms.floor_response(C, R, K1=1.0, K2=2.0)
        slab = ms.equivalent_slab(C, R, K1=1.0, K2=2.0)
        s_cont = series.floor_stress(slab, PointForce(1.0, 90.0), res.x)
        hs.append(slab.height)
        errs.append(np.linalg.norm(res.stress - s_cont) / np.linalg.norm(s_cont))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert -1.15 < slope < -0.85, (hs, errs, slope)
    assert errs[-1] < 2e-3


@pytest.mark.parametrize("kw, name", [
    (dict(columns=2), "columns"), (dict(rows=1), "rows"), (dict(columns=5.5), "columns"),
    (dict(K1=-1.0), "K1"), (dict(K2=0.0), "K2"), (dict(force=-1.0), "force"),
    (dict(angle=200.0), "angle"), (dict(angle=float("nan")), "angle"), (dict(floor="soft"), "floor"),
    (dict(floor=("winkler", -1.0, 0.0)), "kn"), (dict(floor=("winkler", 1.0, -1.0)), "kt"),
])
def test_bad_arguments_are_named(kw, name):
    args = dict(columns=11, rows=6)
    args.update(kw)
    with pytest.raises(ValueError, match=name):
        ms.floor_forces(**args)


@pytest.mark.parametrize("floor", ["frictionless", ("winkler", 0.3, 0.0)], ids=str)
def test_mechanism_is_refused(floor):
    # K1 = 0 on a floor that does not hold the bottom row horizontally: a floppy mode,
    # refused like the sparse solve refuses it
    with pytest.raises(micro.SingularStiffnessError, match="mechanism"):
        ms.floor_forces(41, 30, K1=0.0, floor=floor)
    with pytest.raises(micro.SingularStiffnessError):
        sparse(41, 30, 0.0, 1.0, floor, 90.0)


def test_point_force_on_a_mirror_plane_is_refused():
    net = micro.triangular_lattice(7, 4)
    with pytest.raises(ValueError, match="load_particle"):
        micro.solve(net, walls="mirror", load_particle=int(net.top_particles[0]))


def test_dropping_decayed_modes_changes_nothing():
    # deep in a wide slab most modes have decayed below round-off: dropping them must not
    # change the floor forces beyond round-off
    ref = ms.floor_response(601, 500, K1=0.05, K2=1.0, drop=0.0)
    res = ms.floor_response(601, 500, K1=0.05, K2=1.0)
    assert res.info["modes"] == 601 and res.info["modes_live_at_floor"] < 300
    assert ref.info["modes_live_at_floor"] == 601
    assert np.abs(res.fz - ref.fz).max() <= 1e-14 * np.abs(ref.fz).max()
    with pytest.raises(ValueError, match="drop"):
        ms.floor_response(11, 6, drop=0.1)


def _row_of_sparse(sol, row):
    """Displacements of a row and the forces of its horizontal bonds and of its oblique bonds
    to the row above, from the sparse solution, ordered by x."""
    net = sol.network
    x0 = net.positions[net.load_particle, 0]
    p = np.flatnonzero(net.row == row)
    p = p[np.argsort(net.positions[p, 0])]
    b = net.bonds
    lo, hi = np.minimum(net.row[b[:, 0]], net.row[b[:, 1]]), np.maximum(net.row[b[:, 0]], net.row[b[:, 1]])
    mid = net.positions[b, 0].mean(axis=1) - x0
    h = np.flatnonzero((lo == row) & (hi == row))
    o = np.flatnonzero((lo == row) & (hi == row + 1))
    h, o = h[np.argsort(mid[h])], o[np.argsort(mid[o])]
    return net.positions[p, 0] - x0, sol.displacements[p], mid[h], sol.bond_forces[h], mid[o], sol.bond_forces[o]


@pytest.mark.parametrize("columns, rows", [(12, 7), (41, 30)])
@pytest.mark.parametrize("ratio", [0.01, 1.0, 100.0])
@pytest.mark.parametrize("floor", FLOORS[:3], ids=str)
def test_row_response_equal_to_the_sparse_solve(columns, rows, ratio, floor):
    sol = sparse(columns, rows, ratio, 1.0, floor, 60.0)
    u_scale, f_scale = np.abs(sol.displacements).max(), np.abs(sol.bond_forces).max()
    for row in (0, 1, rows // 2, rows - 2, rows - 1):
        res = ms.row_response(columns, rows, row, ratio, 1.0, floor, angle=60.0)
        x, u, hx, hf, ox, of = _row_of_sparse(sol, row)
        np.testing.assert_allclose(res.x, x, atol=1e-12)
        np.testing.assert_allclose(res.horizontal_x, hx, atol=1e-12)
        np.testing.assert_allclose(res.oblique_x, ox, atol=1e-12)
        assert np.abs(res.displacements - u).max() <= 1e-10 * u_scale
        assert np.abs(res.horizontal_forces - hf).max(initial=0.0) <= 1e-10 * f_scale
        assert np.abs(res.oblique_forces - of).max(initial=0.0) <= 1e-10 * f_scale
    # the oblique bonds of a row carry the load down: their vertical tensions balance it (compression < 0)
    res = ms.row_response(columns, rows, rows // 2, ratio, 1.0, floor, angle=60.0)
    assert (ROW_SPACING * res.oblique_forces).sum() == pytest.approx(-math.sin(math.radians(60.0)), rel=1e-12)


def test_row_response_of_the_isostatic_lattice_and_its_arguments():
    sol = sparse(21, 12, 0.0, 1.0, "rigid", 90.0)
    res = ms.row_response(21, 12, 5, K1=0.0)
    x, u, hx, hf, ox, of = _row_of_sparse(sol, 5)
    assert len(res.horizontal_forces) == len(hf) == 0
    assert np.abs(res.oblique_forces - of).max() <= 1e-10 * np.abs(of).max()
    with pytest.raises(ValueError, match="row"):
        ms.row_response(21, 12, 12)


@pytest.mark.parametrize("columns, rows, name", [(10**12, 10**12, "columns"), (10**7, 10**5, "columns \\* rows")])
def test_sizes_beyond_the_budget_are_refused_before_allocating(columns, rows, name):
    with pytest.raises(ValueError, match=name):
        micro.series.floor_forces(columns, rows)
