"""The slab's mirror symmetry ``x -> -x``: one solve on the half mesh per symmetry part.

The gmsh meshes of a slab are mirror images about ``x = 0`` node for node
(:mod:`meshes.slab_mesh`), the floor, the walls and gravity are symmetric, and so is a
material without the couplings ``C16, C26``.  The discrete problem then splits exactly into
a symmetric part (``u_x(-x, z) = -u_x(x, z)``, ``u_z(-x, z) = u_z(x, z)``, the pressure even)
and an antisymmetric one (the opposite signs), each solved on the left half ``x <= 0`` alone:

- the half's matrix ``K_L`` is assembled over the left elements only (the right elements'
  matrices are mirror images: the full matrix applied to a field of one part is ``K_L``
  mirrored);
- on the axis ``x = 0`` the part's odd components vanish (symmetric part: ``u_x``;
  antisymmetric part: ``u_z`` and the pressure);
- the load of part ``s`` (``+1`` symmetric, ``-1`` antisymmetric) is ``F_s = (F + s M F) / 2``
  (``M`` the signed mirror image of a dof vector) at the left dofs, and half of it on the axis
  (the energy of a field of one part is twice that of its left half, where the axis dofs
  count once): a vertical point force at ``(0, h)`` becomes ``F_z/2`` in the symmetric part,
  its horizontal component ``F_x/2`` in the antisymmetric one;
- the solution is the left half's, mirrored onto the right with the part's signs; the
  forces (reactions) likewise, doubled on the axis where the right half adds its equal share.

A part of zero load (the antisymmetric one under a vertical force) is not solved.  The
result equals the solve on the whole mesh to round-off (a test); each half has about half of
the unknowns, so its factorisation costs less than half (``benchmarks/fe_knob.py`` times the
rtol solve against NGSolve's).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

#: relative tolerance (of the slab's size) of the match between a dof's position and its mirror image's
MATCH_TOL = 1e-9


class Mirror:
    """The mirror map of the unknowns of one solve, and the half problem's operations.

    Parameters
    ----------
    n : int
        Number of unknowns.
    blocks : list of (locations, index, sign, odd)
        One per field: ``locations`` (2, m) the positions ``(x, z)`` of its m nodes, ``index``
        (m, c) the unknown of each of its c components there, ``sign`` (c,) each component's
        sign under the mirror map (-1 for ``u_x``, +1 for ``u_z`` and a pressure), ``odd``
        (c,) 0 where the component vanishes on the axis in the symmetric part (``u_x``), 1
        where it does in the antisymmetric part (``u_z``, a pressure).
    scale : float
        The slab's size (the match tolerance is :data:`MATCH_TOL` times it).

    Raises
    ------
    ValueError
        The nodes are not mirror images of each other (the caller solves the whole mesh).
    """

    def __init__(self, n, blocks, scale):
        tol = MATCH_TOL * scale
        self.n = int(n)
        self.image = np.arange(self.n)
        self.sign = np.ones(self.n)
        self.odd = np.ones(self.n, dtype=np.int64)
        side = np.zeros(self.n, dtype=np.int64)  # -1 left, 0 axis, 1 right
        for locations, index, sign, odd in blocks:
            x, z = np.asarray(locations, dtype=np.float64)
            index = np.asarray(index, dtype=np.int64).reshape(len(x), -1)
            left, right = np.flatnonzero(x < -tol), np.flatnonzero(x > tol)
            if len(left) != len(right):
                raise ValueError("the nodes are not mirror-symmetric")
            if len(left):
                idx = _match(np.column_stack([x[left], z[left]]), np.column_stack([-x[right], z[right]]), tol)
                self.image[index[right]] = index[left[idx]]
                self.image[index[left[idx]]] = index[right]
            self.sign[index] = sign
            self.odd[index] = odd
            side[index[left]] = -1
            side[index[right]] = 1
        self.left, self.axis, self.right = (np.flatnonzero(side == k) for k in (-1, 0, 1))
        self.is_right = side == 1

    def held(self, part: int) -> np.ndarray:
        """Mask (n,) of the unknowns held at zero in the half problem of ``part`` (+1, -1): the
        right half's and the part's odd components on the axis."""
        held = self.is_right.copy()
        held[self.axis[self.odd[self.axis] == (0 if part > 0 else 1)]] = True
        return held

    def load(self, F, part: int) -> np.ndarray:
        """The half problem's load from the whole mesh's load ``F`` (n,)."""
        g = 0.5 * (F + part * self.sign * F[self.image])
        g[self.axis] *= 0.5
        g[self.right] = 0.0
        return g

    def field(self, x, part: int) -> np.ndarray:
        """The whole mesh's field of ``part`` from the half problem's solution ``x`` (n,)."""
        out = np.array(x, dtype=np.float64)
        out[self.right] = part * self.sign[self.right] * x[self.image[self.right]]
        return out

    def force(self, r, part: int) -> np.ndarray:
        """The whole mesh's force ``K x`` of a field of ``part`` from ``r = K_L x_L`` (the left
        half's matrix on its half of the field): mirrored onto the right, and on the axis the
        right half's equal share added (its odd components cancel)."""
        out = np.array(r, dtype=np.float64)
        out[self.axis] *= 1.0 + part * self.sign[self.axis]
        out[self.right] = part * self.sign[self.right] * r[self.image[self.right]]
        return out


def _match(a, b, tol) -> np.ndarray:
    """``idx`` with ``a[idx[i]]`` within ``tol`` of ``b[i]`` (a one-to-one match of two point sets
    (m, 2)), or ValueError.  Sorted on coordinates rounded to ``tol`` (the images differ by
    round-off only); where a point falls on a rounding boundary, by a k-d tree."""
    ka, kb = np.round(a / tol).astype(np.int64), np.round(b / tol).astype(np.int64)
    oa, ob = np.lexsort((ka[:, 1], ka[:, 0])), np.lexsort((kb[:, 1], kb[:, 0]))
    idx = np.empty(len(b), dtype=np.int64)
    if np.array_equal(ka[oa], kb[ob]):
        idx[ob] = oa
        return idx
    dist, idx = cKDTree(a).query(b)
    if not np.all(dist <= tol) or np.any(np.bincount(idx, minlength=len(a)) != 1):
        raise ValueError("the nodes are not mirror-symmetric")
    return idx


def straddles(points, triangles) -> bool:
    """Whether any triangle has vertices on both sides of the axis ``x = 0``."""
    x = points[triangles, 0]
    tol = MATCH_TOL * float(np.ptp(points, axis=0).max())
    return bool(np.any((x.min(axis=1) < -tol) & (x.max(axis=1) > tol)))


def left_elements(points, triangles, elements) -> np.ndarray:
    """The ``elements`` (indices into ``triangles``) whose centroid lies at ``x < 0``."""
    return elements[points[triangles[elements], 0].sum(axis=1) < 0.0]
