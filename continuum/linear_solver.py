"""Sparse direct solves of the (symmetric) finite-element systems.

Solvers, best first:

- ``"auto"``: PARDISO for large systems when available, else SuperLU;
- ``"pardiso"``: MKL PARDISO through the optional extra ``fast`` (``pypardiso``), given the
  upper triangle of the symmetric matrix (``mtype`` 2 for positive definite, -2 for the
  indefinite mixed systems);
- ``"splu"``: scipy's SuperLU with the ``MMD_AT_PLUS_A`` ordering, suited to the symmetric
  sparsity pattern of finite-element matrices;
- ``"spsolve"``: plain ``scipy.sparse.linalg.spsolve`` (its default ``COLAMD`` ordering), the
  naive baseline;
- ``"amg"``: conjugate gradients preconditioned by smoothed-aggregation AMG (optional extra
  ``amg``, ``pyamg``), positive definite systems only, to ``1e-12`` relative residual.
"""

from __future__ import annotations

import importlib.util

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

SOLVERS = ("auto", "pardiso", "splu", "spsolve", "amg")
#: relative residual a diagonal-pivot SuperLU solve must reach before it is trusted
RESIDUAL = 1e-10


def available_solvers() -> list[str]:
    """The solvers that can run here (without ``"auto"``)."""
    out = []
    if importlib.util.find_spec("pypardiso") is not None:
        out.append("pardiso")
    out += ["splu", "spsolve"]
    if importlib.util.find_spec("pyamg") is not None:
        out.append("amg")
    return out


#: below this many unknowns "auto" takes SuperLU: measured faster than PARDISO on this
#: 2-core machine for every system the default meshes make (benchmarks/continuum.py)
PARDISO_FROM = 300_000


def resolve(name: str, definite: bool, n: int = 0) -> str:
    """The solver that ``name`` stands for (``"auto"``: the best available for ``n`` unknowns)."""
    from core import checks

    checks.choice("solver", name, SOLVERS)
    avail = available_solvers()
    if name == "auto":
        return "pardiso" if "pardiso" in avail and n >= PARDISO_FROM else "splu"
    if name not in avail:
        extra = {"pardiso": "fast (pip install pypardiso)", "amg": "amg (pip install pyamg)"}[name]
        raise ValueError(f"solver {name!r} is not installed here; it needs the optional extra {extra}")
    if name == "amg" and not definite:
        raise ValueError("solver 'amg' needs a positive definite system; the mixed (u-p) formulation "
                         "is indefinite: use 'pardiso', 'splu' or 'spsolve'")
    return name


def solve(K: sp.spmatrix, b: np.ndarray, solver: str = "auto", definite: bool = True) -> tuple[np.ndarray, str]:
    """Solve ``K x = b`` for symmetric ``K``; return ``(x, solver used)``."""
    name = resolve(solver, definite, K.shape[0])
    K = sp.csr_matrix(K, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if name == "pardiso":
        import pypardiso

        upper = sp.triu(K, format="csr")
        upper.sort_indices()
        ps = pypardiso.PyPardisoSolver(mtype=2 if definite else -2)
        try:
            x = ps.solve(upper, b)
        finally:
            ps.free_memory(everything=True)
    elif name == "splu":
        # symmetric mode, diagonal pivots: keeps the MMD(A^T + A) ordering (threshold pivoting
        # on the indefinite Taylor-Hood systems destroys it: minutes instead of 0.4 s);
        # checked by the residual, with iterative refinement and a pivoting fallback
        Kc = K.tocsc()
        lu = spla.splu(Kc, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        x = lu.solve(b)
        bnorm = np.linalg.norm(b) or 1.0
        for _ in range(2):
            r = b - Kc @ x
            if np.linalg.norm(r) <= RESIDUAL * bnorm:
                break
            x = x + lu.solve(r)
        if not np.all(np.isfinite(x)) or np.linalg.norm(b - Kc @ x) > RESIDUAL * bnorm:
            x = spla.spsolve(Kc, b)
            name = "splu->spsolve"
    elif name == "spsolve":
        x = spla.spsolve(K.tocsc(), b)
    else:
        import pyamg

        ml = pyamg.smoothed_aggregation_solver(K, symmetry="symmetric")
        x, info = spla.cg(K, b, rtol=1e-12, maxiter=2000, M=ml.aspreconditioner())
        if info != 0:
            raise RuntimeError(f"AMG-preconditioned CG did not converge (info={info})")
    if not np.all(np.isfinite(x)):
        raise RuntimeError(f"the {name} solve returned non-finite values: the system is singular")
    return x, name
