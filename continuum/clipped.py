"""Exact integrals of a one-sided energy density over triangles where the strain is linear.

The one-sided energy of a bond family is ``c/2 min(eps, 0)**2`` per unit area
(:mod:`continuum.one_sided`).  On a P2 element the family strain ``eps`` is linear, so the
region of the triangle where it is compressive, ``T- = {eps < 0}``, is the triangle cut by a
straight line: empty, the whole triangle, a corner triangle, or the triangle less a corner
triangle.  Over ``T-`` every integral the Newton method needs has a polynomial integrand of
degree 2:

    energy    c/2 int_T- eps^2        = c/2 e^T M(T-) e
    force     c   int_T- eps phi_q    = c (M(T-) e)_q
    Hessian   c   int_T- phi_q phi_r  = c M(T-)_qr

with ``e`` the values of ``eps`` at three points of the element (any three not on a line; here
the points of the element's degree-2 quadrature rule), ``phi_q`` the linear functions that
are 1 at point ``q`` and 0 at the other two, and ``M(S)`` their mass matrix over the region
``S``.  The kink of ``min(eps, 0)**2`` is where ``eps = 0``, on the boundary of ``T-``, where
the integrand of the energy vanishes together with its derivative: moving the boundary
contributes nothing to the first two derivatives, so these are the exact gradient and the
exact generalised Hessian of the element's energy (a *Galerkin* discretisation of the
one-sided energy, with no quadrature error), where a quadrature rule decides open or closed
at each of its points and integrates the kink only approximately.

The mass matrix of a triangle ``S`` in the barycentric functions ``lambda_v`` of the element
(``S``'s vertices having barycentric coordinates ``L`` (3 x 3), area ``|S|``) is exact for
linear functions:

    int_S lambda lambda^T = |S|/12 (L^T L + (L^T 1)(L^T 1)^T) ,

(the familiar ``|S|/12 [[2, 1, 1], [1, 2, 1], [1, 1, 2]]`` when ``S`` is the element).  A corner
triangle at vertex ``i``, cut where ``eps`` changes sign on its two edges, has vertices
``v_i`` and ``v_i + t_j (v_j - v_i)``, ``t_j = e_i / (e_i - e_j)``, and area ``t_j t_k |T|``.
In the basis ``phi`` of the three points, ``M_phi = P^T M_lambda P`` with ``P`` the vertex
values of ``phi`` (``e_vertices = P e``); for the whole element ``M_phi`` is the degree-2 rule's
weights on the diagonal (the rule integrates quadratics exactly), so an element that is
closed everywhere gets exactly its quadrature stiffness, the linear solve's.
"""

from __future__ import annotations

import numpy as np

#: the barycentric mass matrix of a triangle of unit area
_UNIT_MASS = (np.ones((3, 3)) + np.eye(3)) / 12.0


def vertex_map(points) -> np.ndarray:
    """``P`` (3, 3): vertex values of a linear function from its values at three points.

    ``points`` (2, 3): the points in the reference triangle ``(0, 0), (1, 0), (0, 1)`` (as the
    columns of a scikit-fem quadrature rule); ``e_vertices = P @ e_points``."""
    X = np.asarray(points, dtype=np.float64)
    if X.shape != (2, 3):
        raise ValueError(f"exact one-sided integration needs three points per element (a linear strain: "
                         f"P2), got points of shape {X.shape}")
    lam = np.stack([1.0 - X[0] - X[1], X[0], X[1]])  # (vertex, point)
    return np.linalg.inv(lam.T)


def region_mass(ev, area) -> np.ndarray:
    """Barycentric mass matrices (..., 3, 3) of the part of each triangle where a linear
    function is ``<= 0``: ``ev`` (..., 3) its vertex values, ``area`` (...) the triangles' areas."""
    ev = np.asarray(ev, dtype=np.float64)
    area = np.broadcast_to(np.asarray(area, dtype=np.float64), ev.shape[:-1])
    if not (np.isfinite(ev).all() and np.isfinite(area).all()):
        # a NaN compares as not <= 0: it would count as open (no area), silently
        raise ValueError("region_mass: the vertex values ev and the areas must be finite numbers, got "
                         f"{int((~np.isfinite(ev)).sum())} non-finite vertex values and "
                         f"{int((~np.isfinite(area)).sum())} non-finite areas")
    neg = ev <= 0.0
    n = neg.sum(axis=-1)
    M = np.zeros(ev.shape + (3,))
    full = n == 3
    M[full] = area[full][:, None, None] * _UNIT_MASS
    cut = (n == 1) | (n == 2)
    if not cut.any():
        return M
    e, nc, a = ev[cut], n[cut], area[cut]
    # the cut is where e changes sign, whatever its scale: scaled to at most 1 the differences
    # below cannot overflow (a cut triangle has a positive vertex value, so the scale is > 0)
    e = e / np.abs(e).max(axis=-1, keepdims=True)
    # the odd vertex: the one negative vertex, or the one positive vertex
    i = np.where(nc == 1, np.argmax(neg[cut], axis=-1), np.argmin(neg[cut], axis=-1))
    j, k = (i + 1) % 3, (i + 2) % 3
    rows = np.arange(len(i))
    ei, ej, ek = e[rows, i], e[rows, j], e[rows, k]
    # the signs of e_i and e_j (e_k) differ, so the denominators are not zero
    tj, tk = ei / (ei - ej), ei / (ei - ek)
    L = np.zeros((len(i), 3, 3))  # rows: the corner triangle's vertices in barycentric coordinates
    L[rows, :, i] = 1.0
    L[rows, 1, i] -= tj
    L[rows, 1, j] = tj
    L[rows, 2, i] -= tk
    L[rows, 2, k] = tk
    s = L.sum(axis=1)  # (m, 3): L^T 1
    corner = ((tj * tk * a) / 12.0)[:, None, None] * (np.einsum("mav,maw->mvw", L, L) + s[:, :, None] * s[:, None, :])
    whole = a[:, None, None] * _UNIT_MASS
    M[cut] = np.where((nc == 1)[:, None, None], corner, whole - corner)
    return M

