"""Exact integrals over the compressed part of a triangle (continuum.clipped)."""

import numpy as np
import pytest
from skfem.quadrature import get_quadrature_tri

from continuum import clipped

_X2, _W2 = get_quadrature_tri(2)  # exact for quadratics on the reference triangle (area 1/2)


def _clip(poly, vals):
    """Sutherland-Hodgman: the part of a convex polygon where a linear function (its vertex
    values ``vals``) is <= 0."""
    out, out_v = [], []
    n = len(poly)
    for a in range(n):
        b = (a + 1) % n
        pa, pb, va, vb = poly[a], poly[b], vals[a], vals[b]
        if va <= 0:
            out.append(pa)
            out_v.append(va)
        if (va <= 0) != (vb <= 0):
            t = va / (va - vb)
            out.append(pa + t * (pb - pa))
            out_v.append(0.0)
    return out


def _mass_by_fan(ev, corners):
    """The barycentric mass matrix of the compressed part, by clipping the triangle and
    integrating on a fan of sub-triangles with the degree-2 rule (an independent route)."""
    corners = np.asarray(corners, dtype=float)
    part = _clip(list(corners), list(ev))
    T = np.column_stack([corners[1] - corners[0], corners[2] - corners[0]])
    M = np.zeros((3, 3))
    for k in range(1, len(part) - 1):
        a, b, c = part[0], part[k], part[k + 1]
        J = np.column_stack([b - a, c - a])
        for x, w in zip(_X2.T, _W2):
            p = a + J @ x
            xi = np.linalg.solve(T, p - corners[0])
            lam = np.array([1 - xi[0] - xi[1], xi[0], xi[1]])
            M += w * abs(np.linalg.det(J)) * np.outer(lam, lam)
    return M


def test_region_mass_equals_clipping_and_integrating_on_a_fan():
    rng = np.random.default_rng(0)
    corners = np.array([[0.3, -0.2], [2.1, 0.4], [0.7, 1.5]])
    area = 0.5 * abs(np.linalg.det(np.column_stack([corners[1] - corners[0], corners[2] - corners[0]])))
    ev = rng.standard_normal((300, 3))
    ev[:20, 0] = 0.0  # the cut through a vertex
    got = clipped.region_mass(ev, np.full(len(ev), area))
    ref = np.array([_mass_by_fan(e, corners) for e in ev])
    assert np.abs(got - ref).max() <= 1e-14 * area
    # the two sides partition the triangle (away from exact zeros, which count as compressed)
    full = clipped.region_mass(-np.ones(3), area)
    both = clipped.region_mass(ev[20:], area) + clipped.region_mass(-ev[20:], area)
    assert np.abs(both - full).max() <= 1e-15 * 12 * area
    assert abs(full.sum() - area) <= 1e-15 * area


def test_points_basis_of_the_degree_two_rule_diagonalises_the_full_mass():
    # a closed element then weighs its three points by the rule's weights, as the quadrature does
    P = clipped.vertex_map(_X2)
    M = P.T @ clipped.region_mass(-np.ones(3), 0.5) @ P
    assert np.abs(M - np.diag(_W2)).max() <= 1e-15


def test_region_mass_at_the_ends_of_the_float_range_and_refusing_non_finite_values():
    rng = np.random.default_rng(1)
    ev = rng.standard_normal((200, 3))
    ref = clipped.region_mass(ev, 0.7)
    # the cut depends on the signs and ratios of the values only: near the largest float the
    # differences e_i - e_j overflowed to inf (the corner's t = 0: the whole cut corner lost)
    for s in (1.5e308 / np.abs(ev).max(), 1e-300):
        assert np.abs(clipped.region_mass(ev * s, 0.7) - ref).max() <= 1e-15
    # signed zeros at vertices: compressed (<= 0) either way, the same mass
    z = np.array([[0.0, -1.0, 2.0], [-0.0, -1.0, 2.0], [0.0, 0.0, 1.0], [-0.0, 0.0, 1.0]])
    M = clipped.region_mass(z, 1.0)
    assert np.array_equal(M[0], M[1]) and np.array_equal(M[2], M[3]) and M[2].sum() == 0.0
    for bad in (np.nan, np.inf, -np.inf):
        e = ev[:3].copy()
        e[1, 2] = bad
        with pytest.raises(ValueError, match="region_mass: the vertex values ev .* must be finite"):
            clipped.region_mass(e, 0.7)
    with pytest.raises(ValueError, match="non-finite areas"):
        clipped.region_mass(ev[:3], np.nan)
