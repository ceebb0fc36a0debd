"""Vectorised assembly on affine triangles from reference-element integrals.

On an affine triangle ``x = A xi + b`` the gradients are ``grad phi = A^-T grad_xi phi``, so
every element matrix of plane elasticity with constant moduli is a fixed combination of the
reference integrals of :func:`continuum.elements.reference_integrals`:

    int_e d_a phi_i d_b phi_j = |det A| sum_pq G_ap G_bq S_pq,ij,    G = A^-T,

and all of them at once are one matrix product ``(n_e * 4, 4) @ (4, nb**2)``.  This replaces
scikit-fem's quadrature loop over pairs of basis functions (``nb**2`` Python-level kernels per
form: 3136 for a vector P6), which dominated the solve at high order.  Boundary terms on the
floor (the Winkler springs, the trace mass, point values of the floor traces) are done the same
way on the floor edges.  The results equal scikit-fem's assembly to round-off (a test).

Dof numbering is scikit-fem's: ``element_dofs`` of the scalar basis, and the vector dof of
scalar dof ``s`` and component ``c`` is ``2 s + c`` (``ElementVector`` interleaves them).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .elements import reference_integrals, tabulate

# strain (exx, ezz, gxz) of phi e_c is B[c] grad phi
_B = np.array([[[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]],
               [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]])
# the reference triangle's edges in scikit-fem's facet order, as (start vertex, end vertex)
_REF_VERTS = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
_EDGES = ((0, 1), (1, 2), (0, 2))
#: interior dofs of an element from which :class:`Condensed` solves its blocks by LAPACK
#: (numpy's batched ``solve``) rather than by batched row sweeps (12: the vector P5 interior)
LAPACK_FROM = 12


def affine(skmesh, elements=None):
    """``G`` (n_e, 2, 2), ``G[e, a, p] = (A_e^-1)[p, a]``, and ``|det A_e|`` (n_e,)."""
    t = skmesh.t if elements is None else skmesh.t[:, elements]
    p = skmesh.p
    a00, a10 = p[0, t[1]] - p[0, t[0]], p[1, t[1]] - p[1, t[0]]
    a01, a11 = p[0, t[2]] - p[0, t[0]], p[1, t[2]] - p[1, t[0]]
    det = a00 * a11 - a01 * a10
    inv = np.empty((len(det), 2, 2))  # inv[e, p, a] = (A^-1)[p, a]
    inv[:, 0, 0], inv[:, 0, 1] = a11 / det, -a01 / det
    inv[:, 1, 0], inv[:, 1, 1] = -a10 / det, a00 / det
    return np.ascontiguousarray(inv.transpose(0, 2, 1)), np.abs(det)


def elastic_elements(skmesh, elem, C, elements=None) -> np.ndarray:
    """The element stiffness matrices (n_e, 2 nb, 2 nb) of ``int eps(v)^T C eps(u)`` over
    ``elements`` (default all), local vector dof ``2 i + c`` for scalar local dof ``i`` and
    component ``c``; ``C`` (3, 3) the Voigt stiffness."""
    S = reference_integrals(elem)["S"]
    nb = S.shape[-1]
    G, J = affine(skmesh, elements)
    D = np.einsum("cva,vw,dwb->cdab", _B, np.asarray(C, dtype=np.float64), _B)
    # W[e, c, d, p, q] = |det| sum_ab D[c, d, a, b] G[e, a, p] G[e, b, q]
    GG = np.einsum("eap,ebq->eabpq", G, G).reshape(len(J), 4, 4)
    W = np.matmul(D.reshape(4, 4), GG) * J[:, None, None]  # (e, cd, pq)
    # Ke[e, (i, c), (j, d)] = sum_pq W[e, cd, pq] S[pq, ij], in the local order 2 i + c at once:
    # one product with S spread over the component pairs (a transpose of the product afterwards,
    # or writing it block by block, cost more than the product itself)
    Ke = W.reshape(len(J), 16) @ _spread(S)
    return Ke.reshape(len(J), 2 * nb, 2 * nb)


def _spread(S):
    """``T[(c, d, p, q), (i, c', j, d')] = S[p, q, i, j] delta_cc' delta_dd'`` (16, 4 nb**2)."""
    nb = S.shape[-1]
    T = np.zeros((2, 2, 2, 2, nb, 2, nb, 2))
    for c in range(2):
        for d in range(2):
            T[c, d, :, :, :, c, :, d] = S
    return T.reshape(16, 4 * nb * nb)


def vector_dofs(element_dofs, elements=None) -> np.ndarray:
    """Global vector dofs (n_e, 2 nb) in the local order ``2 i + c`` (global ``2 s + c``)."""
    dofs = element_dofs if elements is None else element_dofs[:, elements]
    g = 2 * dofs.T.astype(np.int64)
    return (g[:, :, None] + np.arange(2)[None, None, :]).reshape(len(g), -1)


def scatter(Ke, gdofs, n) -> sp.csr_matrix:
    """Sum element matrices (n_e, m, m) at global dofs (n_e, m) into an (n, n) matrix."""
    rows = np.broadcast_to(gdofs[:, :, None], Ke.shape)
    cols = np.broadcast_to(gdofs[:, None, :], Ke.shape)
    return sp.csr_matrix((Ke.ravel(), (rows.ravel(), cols.ravel())), shape=(n, n))


def elastic_matrix(skmesh, elem, element_dofs, C, n, elements=None) -> sp.csr_matrix:
    """``int eps(v)^T C eps(u)`` (n, n) over ``elements`` (default all) for the vector field of
    the scalar element ``elem`` (dofs ``element_dofs`` (nb, n_elements) of the whole mesh);
    ``C`` (3, 3) the Voigt stiffness."""
    return scatter(elastic_elements(skmesh, elem, C, elements), vector_dofs(element_dofs, elements), n)


class Condensed:
    """Static condensation of the element-interior dofs of a displacement region.

    The interior dofs of an element (scalar local dofs from ``3 k`` on, :math:`(k-1)(k-2)/2`
    of them) couple to no other element, so ``K_ii`` is block diagonal and they are
    eliminated element by element before the global system is formed:
    ``K_c = K_bb - K_bi K_ii^-1 K_ib`` and ``f_c = f_b - K_bi K_ii^-1 f_i`` per element, and
    recovered after it, ``u_i = K_ii^-1 (f_i - K_ib u_b)``.  The condensed system has the
    solution of the full one at the vertex and edge dofs exactly (round-off); for P6 it has 16
    of every 36 unknowns.

    ``K_ii`` (symmetric positive definite) of a few interior dofs (P3, P4) is factorised by
    a batched Cholesky, and the triangular solves run over the interior rows, each for all
    elements at once; from :data:`LAPACK_FROM` interior dofs on (P5 and up) numpy's batched
    ``solve`` (one LAPACK call per element, looped in C) costs less than those row sweeps
    (``benchmarks/fe_overhead.py``).

    Parameters
    ----------
    With the mixed formulation the element's pressure dofs (continuous, shared with the
    neighbours) are kept with the boundary ones: the element matrix is then the whole u-p
    block ``[[K, B^T], [B, -M/kappa]]`` in the local order (boundary displacements, pressures,
    interior displacements), and the condensed one is the same for the first two.

    Parameters
    ----------
    Ke : (n_e, m, m) element matrices, the ``n_boundary`` kept local dofs first, then the interior
        displacement dofs (local order ``2 i + c`` for these)
    gdofs : (n_e, m) their global dofs
    fe : (n_e, m) element load vectors (or None: none)
    n_boundary : int
        Local dofs kept: the displacement dofs on the element boundary (vertices and edges:
        ``2 * 3 k``) and, mixed, the element's pressure dofs.
    """

    def __init__(self, Ke, gdofs, fe, n_boundary):
        b = int(n_boundary)
        self.b, self.gdofs = b, gdofs
        Kbb, Kii = Ke[:, :b, :b], Ke[:, b:, b:]
        Kib = Ke[:, b:, :b]
        fe = np.zeros(gdofs.shape) if fe is None else fe
        rhs = np.concatenate([Kib, fe[:, b:, None]], axis=2)
        if Kii.shape[-1] >= LAPACK_FROM:
            X = np.linalg.solve(Kii, rhs)  # K_ii^-1 [K_ib | f_i]
        else:
            try:
                L = np.linalg.cholesky(Kii)
                Y = _forward(L, rhs)  # L^-1 [K_ib | f_i]
                X = _backward(L, Y)  # K_ii^-1 [K_ib | f_i]
            except np.linalg.LinAlgError:  # pragma: no cover - K_ii of an elastic element is definite
                X = np.linalg.solve(Kii, rhs)
        # K_bi K_ii^-1 [K_ib | f_i] = K_ib^T X (K symmetric)
        KbiX = np.matmul(np.ascontiguousarray(Kib.transpose(0, 2, 1)), X)
        self.Kc = Kbb - KbiX[:, :, :b]
        self.fc = fe[:, :b] - KbiX[:, :, b]
        # the interior dofs from the boundary ones: u_i = X_f - X_K u_b
        self.XK, self.Xf = np.ascontiguousarray(X[:, :, :b]), np.ascontiguousarray(X[:, :, b])
        interior = np.zeros(int(gdofs.max()) + 1 if gdofs.size else 0, dtype=bool)
        interior[gdofs[:, b:]] = True
        self.interior = np.flatnonzero(interior)

    def matrix(self, n) -> sp.csr_matrix:
        return scatter(self.Kc, self.gdofs[:, :self.b], n)

    def load(self, n) -> np.ndarray:
        return np.bincount(self.gdofs[:, :self.b].ravel(), weights=self.fc.ravel(), minlength=n)

    def recover(self, x, load=True) -> None:
        """Fill the interior dofs of ``x`` (n,) in place from its boundary dofs (``load``:
        with the element loads; False for a field of no load, such as a rigid-body mode)."""
        ui = -np.matmul(self.XK, x[self.gdofs[:, :self.b]][:, :, None])[:, :, 0]
        if load:
            ui += self.Xf
        x[self.gdofs[:, self.b:]] = ui


def _forward(L, B):
    """``L^-1 B`` for lower-triangular ``L`` (n_e, m, m) and ``B`` (n_e, m, r), row by row
    (each row for all elements at once)."""
    Y = np.empty_like(B)
    d = 1.0 / np.diagonal(L, axis1=1, axis2=2)
    Y[:, 0, :] = B[:, 0, :] * d[:, 0, None]
    for j in range(1, L.shape[-1]):
        Y[:, j, :] = (B[:, j, :] - np.matmul(L[:, j:j + 1, :j], Y[:, :j, :])[:, 0, :]) * d[:, j, None]
    return Y


def _backward(L, B):
    """``L^-T B`` for lower-triangular ``L`` (n_e, m, m) and ``B`` (n_e, m, r), row by row."""
    m = L.shape[-1]
    U = np.ascontiguousarray(L.transpose(0, 2, 1))  # upper triangular
    X = np.empty_like(B)
    d = 1.0 / np.diagonal(L, axis1=1, axis2=2)
    X[:, m - 1, :] = B[:, m - 1, :] * d[:, m - 1, None]
    for j in range(m - 2, -1, -1):
        X[:, j, :] = (B[:, j, :] - np.matmul(U[:, j:j + 1, j + 1:], X[:, j + 1:, :])[:, 0, :]) * d[:, j, None]
    return X


def coupling_elements(skmesh, elem_u, elem_p, m, elements=None):
    """The mixed formulation's element matrices over ``elements`` (default all): ``Be``
    (n_e, np, 2 nb), ``int q (m_x d_x u_x + m_z d_z u_z)`` in the displacement's local order
    ``2 i + c``, and the pressure mass ``Me`` (n_e, np, np), ``int p q``."""
    ref = reference_integrals(elem_u, elem_p)
    R, Mp = ref["R"], ref["Mp"]
    npb, nb = R.shape[1], R.shape[2]
    G, J = affine(skmesh, elements)
    # Be[e, l, i, c] = |det| m_c sum_p G[e, c, p] R[p, l, i]
    Gm = G * (np.asarray(m, dtype=np.float64)[None, :, None] * J[:, None, None])
    Be = (Gm.reshape(-1, 2) @ R.reshape(2, npb * nb)).reshape(len(J), 2, npb, nb).transpose(0, 2, 3, 1)
    return np.ascontiguousarray(Be).reshape(len(J), npb, 2 * nb), J[:, None, None] * Mp[None]


def coupling_matrices(skmesh, elem_u, element_dofs_u, elem_p, element_dofs_p, m, n_u, n_p, elements=None):
    """The mixed formulation's ``B`` (n_p, n_u): ``int q (m_x d_x u_x + m_z d_z u_z)`` and the
    pressure mass ``M`` (n_p, n_p): ``int p q``, over ``elements`` (default all)."""
    Be, Me = coupling_elements(skmesh, elem_u, elem_p, m, elements)
    du = element_dofs_u if elements is None else element_dofs_u[:, elements]
    dp = element_dofs_p if elements is None else element_dofs_p[:, elements]
    rows = np.broadcast_to(dp.T.astype(np.int64)[:, :, None], Be.shape)
    cols = np.broadcast_to(vector_dofs(du)[:, None, :], Be.shape)
    B = sp.csr_matrix((Be.ravel(), (rows.ravel(), cols.ravel())), shape=(n_p, n_u))
    r = np.broadcast_to(dp.T.astype(np.int64)[:, :, None], Me.shape)
    c = np.broadcast_to(dp.T.astype(np.int64)[:, None, :], Me.shape)
    M = sp.csr_matrix((Me.ravel(), (r.ravel(), c.ravel())), shape=(n_p, n_p))
    return B, M


def load_vector(skmesh, elem, element_dofs, n_s, elements=None) -> np.ndarray:
    """``int phi_s`` (n_s,) over ``elements`` (default all): a unit body force's load per scalar dof."""
    mref = reference_integrals(elem)["m"]
    _, J = affine(skmesh, elements)
    dofs = element_dofs if elements is None else element_dofs[:, elements]
    return np.bincount(dofs.ravel(), weights=(mref[:, None] * J[None, :]).ravel(), minlength=n_s)


class EdgeTrace:
    """The traces of a scalar element on a set of boundary edges (``facets`` of ``skmesh``).

    Each edge is parametrised by ``s`` in [0, 1] from its local start vertex to its local end
    vertex in the triangle that holds it; :attr:`x0`, :attr:`x1` are the ``x`` of those ends
    (the floor is the line ``z = 0``, so a floor point is located by its ``x`` alone)."""

    def __init__(self, skmesh, elem, element_dofs, facets):
        self.elem, self.facets = elem, np.asarray(facets, dtype=np.int64)
        e = skmesh.f2t[0, self.facets]
        local = np.argmax(skmesh.t2f[:, e] == self.facets[None, :], axis=0)
        self.element, self.local = e, local
        ends = np.array(_EDGES)[local]  # (nf, 2) local vertices
        t = skmesh.t[:, e]
        v0, v1 = t[ends[:, 0], np.arange(len(e))], t[ends[:, 1], np.arange(len(e))]
        self.p0, self.p1 = skmesh.p[:, v0], skmesh.p[:, v1]
        self.length = np.hypot(*(self.p1 - self.p0))
        self.dofs = element_dofs[:, e]  # (nb, nf)
        self.x0, self.x1 = self.p0[0], self.p1[0]
        lo = np.minimum(self.x0, self.x1)
        self._order = np.argsort(lo)
        self._lo = lo[self._order]
        # the local basis functions that do not vanish on each local edge (those of its two
        # vertices and its own edge dofs: k + 1 of the (k + 1)(k + 2)/2 of a Pk triangle); the
        # others vanish on it, to round-off of the barycentric coordinates
        if hasattr(elem, "on_edge"):  # ElementTriPk: from its multi-indices
            self._on = [elem.on_edge(le) for le in range(3)]
        else:  # scikit-fem's elements: found by their values on the edge
            probe = np.linspace(0.1, 0.9, 5)
            self._on = []
            for le in range(3):
                v = np.abs(self._values(np.full(len(probe), le), probe)).max(axis=1)
                self._on.append(np.flatnonzero(v > 1e-10 * v.max()))

    def _values(self, local, s, rows=None):
        """All nb basis functions (nb, n) at the points ``s`` of edges with local index ``local``
        (``rows``: those local functions only, (len(rows), n))."""
        a = _REF_VERTS[np.array(_EDGES)[local, 0]]
        b = _REF_VERTS[np.array(_EDGES)[local, 1]]
        X = (a + s[:, None] * (b - a)).T
        if hasattr(self.elem, "values"):  # ElementTriPk: all at once
            return self.elem.values(X, rows)
        v = np.array([self.elem.lbasis(X, i)[0] for i in range(len(self.elem.doflocs))])
        return v if rows is None else v[rows]

    def mass(self, n_s, dofs=None) -> sp.csr_matrix:
        """``int phi_i phi_j ds`` (n_s, n_s) over the edges; with ``dofs`` (sorted scalar dofs,
        every one whose function does not vanish on the edges among them) the block of those
        rows and columns only, (len(dofs), len(dofs)), as ``mass(n_s)[dofs][:, dofs]``."""
        deg = self.elem.maxdeg
        gx, gw = np.polynomial.legendre.leggauss(deg + 1)
        s, w = 0.5 * (gx + 1.0), 0.5 * gw
        nf = len(self.facets)
        Me = np.zeros((nf, self.dofs.shape[0], self.dofs.shape[0]))
        for le in range(3):
            sel = self.local == le
            if np.any(sel):
                phi = self._values(np.full(len(s), le), s)  # (nb, nq)
                Me[sel] = self.length[sel, None, None] * np.einsum("iq,jq,q->ij", phi, phi, w)[None]
        d = self.dofs.T.astype(np.int64)
        r = np.broadcast_to(d[:, :, None], Me.shape)
        c = np.broadcast_to(d[:, None, :], Me.shape)
        if dofs is None:
            return sp.csr_matrix((Me.ravel(), (r.ravel(), c.ravel())), shape=(n_s, n_s))
        # the entries of functions off the edge (exact zeros) dropped before the sparse matrix
        # is built, not sliced out of the whole n_s x n_s one afterwards
        pos = np.full(n_s, -1, dtype=np.int64)
        pos[np.asarray(dofs, dtype=np.int64)] = np.arange(len(dofs))
        r, c = pos[r], pos[c]
        keep = (r >= 0) & (c >= 0)
        return sp.csr_matrix((Me[keep], (r[keep], c[keep])), shape=(len(dofs), len(dofs)))

    def _locate(self, x):
        """The edge ``f`` (len(x),) holding each point and the point's parameter ``s`` on it."""
        x = np.asarray(x, dtype=np.float64)
        k = np.clip(np.searchsorted(self._lo, x, side="right") - 1, 0, len(self._lo) - 1)
        f = self._order[k]
        return f, np.clip((x - self.x0[f]) / (self.x1[f] - self.x0[f]), 0.0, 1.0)

    def _point_values(self, x):
        """The edge ``f`` (len(x),) holding each point and every basis function there (nb, len(x))."""
        f, s = self._locate(x)
        nb = self.dofs.shape[0]
        vals = np.zeros((nb, len(x)))
        for le in range(3):
            sel = self.local[f] == le
            if np.any(sel):
                vals[:, sel] = self._values(np.full(np.count_nonzero(sel), le), s[sel])
        return f, vals

    def probes(self, x, n_s) -> sp.csr_matrix:
        """The matrix (len(x), n_s) of point values at ``(x, z)`` on the edges (a point on the
        edge between two of them: either, the traces are continuous)."""
        f, vals = self._point_values(x)
        rows = np.broadcast_to(np.arange(len(f))[None, :], vals.shape)
        cols = self.dofs[:, f]
        return sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(len(f), n_s))

    def evaluate(self, x, field) -> np.ndarray:
        """``probes(x, len(field)) @ field`` without forming the matrix (a tenth of the time)."""
        # on each edge only the functions that do not vanish there (k + 1 of them)
        field = np.asarray(field, dtype=np.float64)
        f, s = self._locate(x)
        out = np.zeros(len(f))
        for le in range(3):
            sel = np.flatnonzero(self.local[f] == le)
            if len(sel):
                rows = self._on[le]
                vals = self._values(np.full(len(sel), le), s[sel], rows)
                out[sel] = np.einsum("ij,ij->j", vals, field[self.dofs[rows][:, f[sel]]])
        return out


__all__ = ["Condensed", "EdgeTrace", "affine", "coupling_elements", "coupling_matrices", "elastic_elements", "elastic_matrix",
           "load_vector", "scatter", "tabulate", "vector_dofs"]
