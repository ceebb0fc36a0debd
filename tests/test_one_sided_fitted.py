"""Meshes fitted to a curve (meshes.MeshSpec(embed=True): the band a line of the mesh) and the
open/closed edge of a one-sided slab's horizontal family as such a curve
(continuum.one_sided.open_edge)."""

import itertools
import math

import numpy as np
import pytest

from continuum import Material, PointForce, Slab, one_sided, solve
from continuum.single import solve_once
from meshes import MeshSpec, slab_mesh

ROW = math.sqrt(3.0) / 2
BAND = ((0.0, 1.0), (-0.2, 0.6), (-0.31, 0.3), (-0.37, 0.07), (-0.41, 0.0))


def _edges(T):
    e = np.sort(np.vstack([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
    return {tuple(p) for p in e}


def _on_segment(P, a, b, tol):
    a, b = np.asarray(a), np.asarray(b)
    t = ((P - a) @ (b - a)) / np.dot(b - a, b - a)
    d = np.abs((P[:, 0] - a[0]) * (b - a)[1] - (P[:, 1] - a[1]) * (b - a)[0]) / np.linalg.norm(b - a)
    sel = np.flatnonzero((d <= tol) & (t >= -1e-12) & (t <= 1 + 1e-12))
    return sel[np.argsort(t[sel])]


def test_an_embedded_band_is_made_of_element_edges_on_both_halves():
    spec = MeshSpec(width=3.2, height=1.0, h_min=0.004, h_max=0.04, band=BAND, band_size=0.01, embed=True)
    m = slab_mesh(spec)
    P, E = m.points, _edges(m.triangles)
    for sgn in (-1.0, 1.0):
        for a, b in itertools.pairwise(BAND):
            a, b = (sgn * a[0], a[1]), (sgn * b[0], b[1])
            nodes = _on_segment(P, a, b, 1e-10)
            # the segment's ends are nodes, and the nodes on it are joined by element edges end to end
            assert np.allclose(P[nodes[0]], a, atol=1e-12) and np.allclose(P[nodes[-1]], b, atol=1e-12)
            assert len(nodes) >= 2
            assert all(tuple(sorted(p)) in E for p in itertools.pairwise(nodes))
    # the foot is a vertex of the floor, on both sides; the floor still spans the slab
    floor = np.unique(m.boundaries["floor"])
    xf = np.sort(P[floor, 0])
    assert np.any(np.abs(xf - BAND[-1][0]) < 1e-12) and np.any(np.abs(xf + BAND[-1][0]) < 1e-12)
    assert xf[0] == -1.6 and xf[-1] == 1.6 and np.all(P[floor, 1] == 0.0)
    # the same band unembedded refines there without putting nodes on it
    plain = slab_mesh(MeshSpec(width=3.2, height=1.0, h_min=0.004, h_max=0.04, band=BAND, band_size=0.01))
    assert np.min(np.hypot(*(plain.points - BAND[2]).T)) > 1e-6


@pytest.mark.parametrize("kw, match", [
    ({"embed": True}, "no band is given"),
    ({"embed": "yes", "band": BAND, "band_size": 0.01}, "embed must be True or False"),
    ({"embed": True, "band": ((0.0, 1.0), (-0.3, 0.2), (-0.2, 0.5)), "band_size": 0.01}, "z strictly decreasing"),
    ({"embed": True, "band": ((0.0, 1.0), (0.0, 0.5), (-0.2, 0.0)), "band_size": 0.01}, r"band\[1\]"),
    ({"embed": True, "band": ((-0.1, 1.0), (-0.2, 0.5)), "band_size": 0.01}, r"band\[0\]"),
    ({"embed": True, "band": ((0.0, 1.0), (-1.6, 0.0)), "band_size": 0.01}, r"band\[1\]"),
])
def test_bad_embedded_bands_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        MeshSpec(width=3.2, height=1.0, h_min=0.004, h_max=0.04, **kw)


def _slab(rows):
    h = (rows - 1) * ROW
    return (Slab(width=float(round(80.0 / (29 * ROW) * h)), height=h,
                 material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0 / ROW),
            PointForce(150.0 * ((rows - 1) / 29) ** 2))


def test_the_open_edge_is_the_zero_of_the_horizontal_strain_at_the_wedges_outer_boundary():
    sl, force = _slab(10)
    s = solve(sl, force, order=2, resolution=0.5)
    h = sl.height
    edge = np.array(one_sided.open_edge(s))
    assert tuple(edge[0]) == (0.0, h) and edge[-1, 1] == 0.0 and np.all(np.diff(edge[:, 1]) < 0)
    # an independent search on ten times finer samples: nothing is open beyond the edge (within
    # the load's cone), and on most levels the outermost open point is the edge's crossing to
    # within one coarse sample (the strain is discontinuous between elements: an open corner of
    # one element, narrower than the fine samples, can lie just outside it)
    step = one_sided.EDGE_STEP * h
    top = np.abs(s._state["eps"][0]).max()
    near = []
    for x0, z in edge[1:-1]:
        reach = (h - z) / math.sqrt(3.0) + 0.5
        x = -np.linspace(0.0, reach, int(reach / (0.1 * step)) + 1)
        e = s.family_strain(np.column_stack([x, np.full_like(x, z)]))[:, 0]
        outer = x[np.flatnonzero(e > one_sided.WEDGE_OPEN * top)[-1]]
        assert outer >= x0 - step
        near.append(abs(outer - x0) <= step)
    assert np.mean(near) >= 0.8
    # the foot: within the lowest elements' reach of the lowest level, inside the paper's range
    assert 0.36 <= -edge[-1, 0] / h <= 0.46
    assert abs(edge[-1, 0] - edge[-2, 0]) <= 0.05 * h


def test_a_mesh_fitted_to_the_open_edge_has_it_as_element_edges_and_balances_the_load():
    sl, force = _slab(10)
    edge = one_sided.open_edge(solve(sl, force, order=2, resolution=0.5))
    s = solve_once(sl, force, 2, 0.5, family="embedded", band=edge, one_sided_options={"load_width": 1.0})
    P, E = s.mesh.points, _edges(s.mesh.triangles)
    for a, b in itertools.pairwise(edge):
        nodes = _on_segment(P, a, b, 1e-9 * sl.height)
        assert all(tuple(sorted(p)) in E for p in itertools.pairwise(nodes))
    assert np.any(np.abs(P[:, 0] - edge[-1][0]) + np.abs(P[:, 1]) < 1e-12)
    total = force.magnitude + sl.gravity * sl.height * sl.width
    assert abs(s.floor_force + total) <= 1e-10 * total
    assert s.info["newton"]["residual"][-1] <= 1e-10
    with pytest.raises(ValueError, match="family='embedded' is for a one-sided material"):
        solve_once(Slab(width=3.0, height=1.0, material=Material.lattice(1.0, 1.0), gravity=1.0), PointForce(1.0),
                   2, 0.5, family="embedded", band=edge)


@pytest.mark.parametrize("levels", [(0.5,), (0.2, 0.1), (0.0, 0.5), (0.5, 1.0), ((0.1, 0.2),)])
def test_bad_edge_levels_are_refused_before_any_work(levels):
    with pytest.raises(ValueError, match="levels must be at least two increasing relative heights"):
        one_sided.open_edge(None, levels=levels)


def test_what_is_not_a_one_sided_solve_or_not_numbers_is_refused_by_name():
    with pytest.raises(ValueError, match="levels must be at least two increasing"):
        one_sided.open_edge(None, levels=(0.1, "a"))
    sl = Slab(width=3.0, height=1.0, material=Material.lattice(1.0, 1.0), gravity=1.0)
    linear = solve_once(sl, PointForce(1.0), 2, 0.5)
    for what in (one_sided.open_edge, one_sided.wedge_edge):
        for sol in (None, "sol", linear):
            with pytest.raises(ValueError, match="sol must be the solution of a one-sided slab"):
                what(sol)
    # an oblique solve's edge is not its own mirror image (a fitted mesh is mirrored)
    os_slab, force = _slab(10)
    with pytest.raises(ValueError, match="force must be vertical"):
        one_sided.open_edge(solve_once(os_slab, PointForce(force.magnitude, 70.0), 2, 0.3))
    # the fitted mesh needs its curve; a string is not True
    os_slab, force = _slab(10)
    with pytest.raises(ValueError, match="no band is given"):
        solve_once(os_slab, force, 2, 0.5, family="embedded")
    from continuum.resolution import mesh_spec

    with pytest.raises(ValueError, match="embed must be True or False"):
        mesh_spec(os_slab, 0.5, band=BAND, embed="no")
