"""Bulk assembly of the linear stiffness of a central-force network.

For a bond ``b`` from particle ``i`` to ``j`` with reference unit vector ``n`` the
extension to linear order is ``e_b = n . (u_j - u_i)``: the rows of the sparse
compatibility matrix ``C`` (B x 2N, four entries per row).  The tension is
``t_b = k_b e_b`` (positive = tension) and the stiffness ``K = C^T diag(k) C``; the
force the bonds exert on the particles is ``-C^T t``.  Everything is built from
index arrays in one go (no loop over bonds).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def compatibility(net, bonds=None) -> sp.csr_matrix:
    """(B, 2N) matrix mapping displacements (flattened ``(N, 2)``, C order) to extensions.

    ``bonds`` selects a subset (index array or bool mask); default all.
    """
    b = net.bonds if bonds is None else net.bonds[bonds]
    n = net.directions if bonds is None else net.directions[bonds]
    nb = len(b)
    idx_t = np.int64 if 2 * net.n_particles > 2**31 - 1 else np.int32
    cols = np.empty((nb, 4), dtype=idx_t)
    cols[:, 0] = 2 * b[:, 0]
    cols[:, 1] = 2 * b[:, 0] + 1
    cols[:, 2] = 2 * b[:, 1]
    cols[:, 3] = 2 * b[:, 1] + 1
    data = np.empty((nb, 4))
    data[:, 0] = -n[:, 0]
    data[:, 1] = -n[:, 1]
    data[:, 2] = n[:, 0]
    data[:, 3] = n[:, 1]
    # rows need sorted column indices: i < j, so the order above is already sorted
    indptr = np.arange(0, 4 * nb + 1, 4, dtype=idx_t)
    return sp.csr_matrix((data.ravel(), cols.ravel(), indptr), shape=(nb, 2 * net.n_particles))


def stiffness_matrix(C: sp.csr_matrix, k: np.ndarray, spring=None) -> sp.csr_matrix:
    """``K = C^T diag(k) C + diag(spring)`` as CSR (2N x 2N), symmetric positive semi-definite."""
    K = (C.T.tocsr() @ sp.diags(k) @ C).tocsr()
    if spring is not None and np.any(spring):
        K = K + sp.diags(np.asarray(spring, dtype=np.float64).ravel())
        K = K.tocsr()
    K.sum_duplicates()
    K.sort_indices()
    return K


def affine_tension(net, eps) -> np.ndarray:
    """Bond tensions ``(B,)`` of the uniform (affine) strain ``eps`` (2x2, symmetric,
    tensor strain) to linear order: ``T_b = k_b l_b (n_b . eps . n_b)``, tension positive.

    The reference against which a coarse-grained stress of a uniformly strained lattice is
    checked (``Material.lattice`` is its continuum limit).
    """
    eps = np.asarray(eps, dtype=np.float64)
    if eps.shape != (2, 2) or not np.allclose(eps, eps.T) or not np.all(np.isfinite(eps)):
        raise ValueError(f"eps must be a finite symmetric 2x2 strain tensor, got {eps!r}")
    d = net.positions[net.bonds[:, 1]] - net.positions[net.bonds[:, 0]]
    ell = np.hypot(d[:, 0], d[:, 1])
    n = d / ell[:, None]
    return net.stiffness * ell * np.einsum("bi,ij,bj->b", n, eps, n)
