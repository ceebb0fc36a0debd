"""Sparse solvers of the network stiffness.

The solvers, their errors and the ``"auto"`` rule are the base layer's
(:mod:`core.linsolve`, re-exported here); this module adds what is about networks: the
rigid-body modes of the plane, which AMG takes as its near-null space, and the
network's ``"auto"`` thresholds (``use="network"``).
"""

from __future__ import annotations

import numpy as np

from core import linsolve as _base
from core.linsolve import (METHODS, AmgConvergenceError, AmgFactor, EmbeddedFactor, Factor,  # noqa: F401
                           GeneralFactor, PardisoFactor, SingularStiffnessError, SpluFactor, SpsolveFactor,
                           embed, factorize_general, have_pardiso, have_pyamg)


def resolve_method(method: str, n_dof: int | None = None) -> str:
    """The method ``method`` stands for on a network stiffness of ``n_dof`` unknowns."""
    return _base.resolve(method, n_dof, use="network")


def factorize(K, method="auto", *, near_null=None, rtol=1e-10):
    """:func:`core.linsolve.factorize` with the network thresholds.

    ``near_null`` ((n, m), e.g. :func:`rigid_body_modes` restricted to the free dofs) is
    the near-null space for ``"amg"``; ``rtol`` its conjugate-gradient tolerance.
    """
    return _base.factorize(K, method, use="network", near_null=near_null, rtol=rtol)


def rigid_body_modes(positions: np.ndarray) -> np.ndarray:
    """(2N, 3) translations in x, z and the infinitesimal rotation of particles at ``positions``."""
    n = len(positions)
    B = np.zeros((2 * n, 3))
    B[0::2, 0] = 1.0
    B[1::2, 1] = 1.0
    B[0::2, 2] = -positions[:, 1]
    B[1::2, 2] = positions[:, 0]
    return B
