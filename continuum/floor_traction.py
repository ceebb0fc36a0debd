"""Equilibrium-consistent recovery of the floor traction.

The nodal reactions ``R = (K u - f)`` of the slab at the floor's vertical dofs are the
floor traction tested with the displacement basis, ``R_i = int t_z phi_i ds``.  Solving
``M t = R`` with the floor's boundary mass matrix ``M`` (the trace of one displacement
component's space on the floor edges, assembled by scikit-fem on the floor facets) gives the
traction ``t_z`` as a function in that trace space.  Since the trace basis sums to one,
``int t_z ds = sum_i R_i`` exactly: the floor force balances the applied load to round-off,
whatever the mesh.  Pointwise it is about as accurate as differentiating the displacement
(measured: within a factor 3 either way) and converges at the same order.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from .assembly import EdgeTrace


class FloorTrace:
    """Scalar functions on the floor ``z = 0`` in the trace space of a scalar basis.

    Parameters
    ----------
    basis_s : skfem Basis
        Scalar basis of one displacement component.
    floor_facets : (nf,) int
        The floor's facets.
    dofs : (k,) int
        The scalar dofs living on the floor (sorted).
    """

    def __init__(self, basis_s, floor_facets, dofs):
        self.basis_s, self.dofs = basis_s, np.asarray(dofs)
        self._edges = EdgeTrace(basis_s.mesh, basis_s.elem, basis_s.element_dofs, floor_facets)
        self.M = self._edges.mass(basis_s.N, self.dofs).tocsc()

    def recover(self, reactions: np.ndarray) -> np.ndarray:
        """Coefficients ``t`` (on :attr:`dofs`) with ``M t = reactions``."""
        return spla.splu(self.M).solve(np.asarray(reactions, dtype=np.float64))

    def evaluate(self, coef: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Value at ``(x, 0)`` of the function with coefficients ``coef`` on :attr:`dofs`."""
        x = np.asarray(x, dtype=np.float64)
        full = np.zeros(self.basis_s.N)
        full[self.dofs] = coef
        # on a floor edge only the floor dofs' functions are non-zero: the trace of the triangle
        # holding the edge, evaluated on it (no search of the whole mesh)
        return self._edges.evaluate(x, full)
