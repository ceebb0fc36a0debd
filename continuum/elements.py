"""Lagrange triangles of any order for scikit-fem, and their reference-element integrals.

scikit-fem ships ``ElementTriP1`` to ``ElementTriP4``; :class:`ElementTriPk` is the same
family for any order ``k >= 1``, with the same layout of degrees of freedom (so that it is
interchangeable with them: ``ElementTriPk(3)`` and ``ElementTriP3`` have the same basis
functions in the same order, a test checks it):

- one dof per vertex, ``k - 1`` per edge, ``(k - 1)(k - 2)/2`` inside;
- the nodes are the equispaced points ``(b/k, c/k)`` of the reference triangle
  ``(0, 0), (1, 0), (0, 1)``; the edge nodes run from the lower to the higher local vertex
  (edges ``(0, 1)``, ``(1, 2)``, ``(0, 2)``, scikit-fem's facet order), which is the global
  orientation of every edge because ``MeshTri`` sorts each triangle's vertex indices;
- the basis function of the node with barycentric multi-index ``(a, b, c)``, ``a + b + c = k``,
  is ``P_a(l0) P_b(l1) P_c(l2)`` with ``l0 = 1 - x - y, l1 = x, l2 = y`` and
  ``P_n(l) = prod_{m < n} (k l - m)/(m + 1)`` (exact, no Vandermonde inversion).

:func:`reference_integrals` tabulates, once per element, the integrals over the reference
triangle that an affine triangle's stiffness, coupling and mass matrices are made of (see
:mod:`continuum.fem`, which assembles with them instead of a quadrature loop per element).
"""

from __future__ import annotations

import numpy as np
from skfem.element.element_h1 import ElementH1
from skfem.quadrature import get_quadrature
from skfem.refdom import RefTri

#: highest order :class:`ElementTriPk` is offered for (the solver's orders go to 6; a check one
#: order up needs 7, and 8 is kept for a margin)
MAX_ORDER = 8


def multi_indices(k: int) -> np.ndarray:
    """The barycentric multi-indices ``(a, b, c)`` (n, 3) of the Pk nodes, in scikit-fem's dof order."""
    idx = [(k, 0, 0), (0, k, 0), (0, 0, k)]
    idx += [(k - j, j, 0) for j in range(1, k)]  # edge (0, 1)
    idx += [(0, k - j, j) for j in range(1, k)]  # edge (1, 2)
    idx += [(k - j, 0, j) for j in range(1, k)]  # edge (0, 2)
    idx += [(k - b - c, b, c) for c in range(1, k) for b in range(1, k - c)]  # interior
    return np.array(idx, dtype=np.int64).reshape(-1, 3)


def _factors(k: int, lam):
    """``[(P_n(lam), P_n'(lam)) for n in 0..k]`` (see the module docstring): each ``P_n`` is
    ``P_(n-1)`` times one more factor, so all of them cost one pass."""
    value, deriv = np.ones_like(lam), np.zeros_like(lam)
    out = [(value, deriv)]
    for m in range(k):
        f = (k * lam - m) / (m + 1)
        value, deriv = value * f, deriv * f + value * (k / (m + 1))
        out.append((value, deriv))
    return out


class ElementTriPk(ElementH1):
    """Continuous piecewise polynomials of order ``k`` on triangles (Lagrange, equispaced nodes).

    Parameters
    ----------
    k : int
        The order, ``1 <= k <=`` :data:`MAX_ORDER`.
    """

    nodal_dofs = 1
    refdom = RefTri

    def __init__(self, k: int):
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= MAX_ORDER:
            raise ValueError(f"k (the element order) must be an integer in [1, {MAX_ORDER}], got {k!r}")
        k = int(k)
        self.k = k
        self.maxdeg = k
        self.facet_dofs = k - 1
        self.interior_dofs = (k - 1) * (k - 2) // 2
        self.dofnames = ["u"] * (1 + self.facet_dofs + self.interior_dofs)
        self._idx = multi_indices(k)
        self.doflocs = self._idx[:, 1:].astype(np.float64) / k

    def _all(self, X):
        """Every basis function and its gradient at ``X``: (nb, ...) and (nb, 2, ...).  scikit-fem
        asks for them one ``i`` at a time at the same points: the last table is kept."""
        X = np.asarray(X, dtype=np.float64)
        last = getattr(self, "_last", None)
        if last is not None and last[0].shape == X.shape and np.array_equal(last[0], X):
            return last[1], last[2]
        k = self.k
        lam = (1.0 - X[0] - X[1], X[0], X[1])
        # P_n(l) and P_n'(l) for n = 0..k and each barycentric coordinate
        tables = [_factors(k, l) for l in lam]
        a, b, c = self._idx.T
        pa = np.array([tables[0][n][0] for n in a]); da = np.array([tables[0][n][1] for n in a])
        pb = np.array([tables[1][n][0] for n in b]); db = np.array([tables[1][n][1] for n in b])
        pc = np.array([tables[2][n][0] for n in c]); dc = np.array([tables[2][n][1] for n in c])
        phi = pa * pb * pc
        dphi = np.stack([-da * pb * pc + pa * db * pc, -da * pb * pc + pa * pb * dc], axis=1)
        self._last = (X.copy(), phi, dphi)
        return phi, dphi

    def on_edge(self, local: int) -> np.ndarray:
        """The local dofs whose functions do not vanish on the reference triangle's edge
        ``local`` (0: vertices 0-1, 1: 1-2, 2: 0-2): those whose multi-index has no share of
        the vertex off the edge (``k + 1`` of them)."""
        return np.flatnonzero(self._idx[:, (2, 0, 1)[local]] == 0)

    def lbasis(self, X, i):
        phi, dphi = self._all(X)
        return phi[i], dphi[i]

    def values(self, X, rows=None) -> np.ndarray:
        """Every basis function at the reference points ``X`` (2, n): (nb, n); with ``rows``
        (local dof indices) those functions only, (len(rows), n)."""
        X = np.asarray(X, dtype=np.float64)
        rows = slice(None) if rows is None else np.asarray(rows, dtype=np.int64)
        last = getattr(self, "_last", None)
        if last is not None and last[0].shape == X.shape and np.array_equal(last[0], X):
            return last[1][rows]
        # the values alone (the floor traces' evaluation at thousands of points asks for no
        # gradient, which was two thirds of the work): the same products as in _all
        k, (a, b, c) = self.k, self._idx[rows].T
        tables = [np.stack([v for v, _ in _factors(k, lam)]) for lam in (1.0 - X[0] - X[1], X[0], X[1])]
        return tables[0][a] * tables[1][b] * tables[2][c]


_TABLES: dict = {}


def _key(elem):
    return (type(elem).__name__, getattr(elem, "k", elem.maxdeg))


def tabulate(elem):
    """``(X, W, phi, dphi)``: a quadrature on the reference triangle exact to degree
    ``2 maxdeg`` and the scalar element's values (nb, nq) and gradients (nb, 2, nq) there
    (computed once per kind of element)."""
    key = ("tab", _key(elem))
    if key not in _TABLES:
        X, W = get_quadrature(RefTri, 2 * elem.maxdeg)
        nb = len(elem.doflocs)
        phi = np.array([elem.lbasis(X, i)[0] for i in range(nb)])  # (nb, nq)
        dphi = np.array([elem.lbasis(X, i)[1] for i in range(nb)])  # (nb, 2, nq)
        _TABLES[key] = (X, W, phi, dphi)
    return _TABLES[key]


def reference_integrals(elem_u, elem_p=None) -> dict:
    """Integrals over the reference triangle (computed once per element pair).

    Returns ``S`` (2, 2, nb, nb): ``int d_p phi_i d_q phi_j``; ``m`` (nb,): ``int phi_i``;
    with a pressure element also ``R`` (2, np, nb): ``int psi_l d_p phi_i`` and ``Mp`` (np, np):
    ``int psi_l psi_m`` (``phi`` the scalar displacement basis, ``psi`` the pressure basis;
    both of degree at most ``maxdeg`` of ``elem_u``, integrated exactly)."""
    key = ("int", _key(elem_u), None if elem_p is None else _key(elem_p))
    if key not in _TABLES:
        X, W, phi, dphi = tabulate(elem_u)
        out = {
            # S[p, q, i, j] = int d_p phi_i d_q phi_j
            "S": np.einsum("ipq,jrq,q->prij", dphi, dphi, W),
            # m[i] = int phi_i
            "m": phi @ W,
        }
        if elem_p is not None:
            # u's rule (exact to degree 2 maxdeg) integrates the pressure products exactly too
            psi = np.array([elem_p.lbasis(X, i)[0] for i in range(len(elem_p.doflocs))])
            # R[p, l, i] = int psi_l d_p phi_i, Mp[l, m] = int psi_l psi_m
            out["R"] = np.einsum("lq,ipq,q->pli", psi, dphi, W)
            out["Mp"] = np.einsum("lq,mq,q->lm", psi, psi, W)
        _TABLES[key] = out
    return _TABLES[key]
