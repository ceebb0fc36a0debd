"""Point location in a straight-edged triangular mesh, in memory linear in the points.

Which triangle holds each of ``n`` points is found from the ``k`` triangles whose centroids
are nearest (a KD-tree over the centroids), by the barycentric coordinates of the point in
each candidate: the candidate whose smallest barycentric coordinate is largest holds the
point (on an edge or a vertex, one of the triangles sharing it).  On strongly graded meshes a
point inside a large triangle may have only small triangles among its nearest centroids (a
vertex where many rings of small elements meet); such points, and only they, are searched
again with a larger ``k``, and at last against every triangle.  Every pass works in blocks of
at most :data:`BLOCK_ENTRIES` point-triangle pairs, so memory is bounded whatever ``n``,
where scikit-fem's ``element_finder`` maps every point into every candidate triangle of all
points at once (``O(n min(5n, N_triangles))``: 1.7 GB for 64 000 points on an
820-triangle mesh).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

#: candidate counts of the successive nearest-centroid passes
CANDIDATES = (6, 24, 96)
#: point-triangle pairs examined at once in the exhaustive last pass (memory ~ 70 bytes each)
BLOCK_ENTRIES = 500_000


class TriangleLocator:
    """Locates points in the triangles ``t`` (3, N) with nodes ``p`` (2, n_nodes).

    Parameters
    ----------
    p : array (2, n_nodes)
        Node coordinates.
    t : array (3, N) of int
        Triangles as node indices (any orientation; straight edges).
    tol : float
        A point counts as inside a triangle when every barycentric coordinate is at least
        ``-tol`` (dimensionless).
    """

    def __init__(self, p, t, tol=1e-9):
        p = np.asarray(p, dtype=np.float64)
        t = np.asarray(t, dtype=np.int64)
        self._origin = p[:, t[0]].T                                    # (N, 2)
        jac = np.stack([p[:, t[1]] - p[:, t[0]], p[:, t[2]] - p[:, t[0]]], axis=-1).transpose(1, 0, 2)
        self._inv = np.linalg.inv(jac)                                  # (N, 2, 2): x -> (l1, l2)
        self._tree = cKDTree(p[:, t].mean(axis=1).T)
        self.n_triangles = t.shape[1]
        self.tol = float(tol)

    def _margin(self, pts, cand):
        """Smallest barycentric coordinate of each point ``pts`` (n, 2) in each of its
        candidate triangles ``cand`` (n, k): (n, k); negative outside."""
        d = pts[:, None, :] - self._origin[cand]                       # (n, k, 2)
        lam = np.einsum("nkij,nkj->nki", self._inv[cand], d)            # (n, k, 2)
        return np.minimum(np.minimum(lam[..., 0], lam[..., 1]), 1.0 - lam[..., 0] - lam[..., 1])

    def _pass(self, pts, idx, cells, k, cand_of):
        """Assign ``cells[idx]`` from the candidates ``cand_of(idx_block)`` (m, k), in blocks
        of at most :data:`BLOCK_ENTRIES` point-candidate pairs; returns the points not found."""
        left = []
        step = max(1, BLOCK_ENTRIES // k)
        for s in range(0, len(idx), step):
            blk = idx[s:s + step]
            cand = cand_of(blk)
            margin = self._margin(pts[blk], cand)
            best = np.argmax(margin, axis=1)
            ok = margin[np.arange(len(blk)), best] >= -self.tol
            cells[blk[ok]] = cand[ok, best[ok]]
            left.append(blk[~ok])
        return np.concatenate(left) if left else idx

    def __call__(self, points) -> np.ndarray:
        """Index (n,) of the triangle holding each of ``points`` (n, 2); ``-1`` where none does
        (the point lies outside the mesh by more than ``tol``)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        cells = np.full(len(pts), -1, dtype=np.int64)
        todo = np.arange(len(pts))
        N = self.n_triangles
        for k in CANDIDATES:
            if len(todo) == 0 or k >= N:
                break
            todo = self._pass(pts, todo, cells, k,
                              lambda blk, k=k: self._tree.query(pts[blk], k)[1].reshape(len(blk), k))
        if len(todo):
            every = np.arange(N)
            self._pass(pts, todo, cells, N, lambda blk: np.broadcast_to(every, (len(blk), N)))
        return cells
