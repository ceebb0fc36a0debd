"""Sparse solvers for the symmetric positive definite network stiffness.

:func:`factorize` picks the fastest available direct solver and returns an object
whose ``solve(b)`` reuses the factorisation (the one-sided active set relies on it).

Methods
-------
``"auto"``
    PARDISO if installed and the system has at least ``AUTO_PARDISO_MIN_DOF`` dofs
    (``AUTO_PARDISO_MIN_DOF_WARM`` once PARDISO has run in the process: its start-up is
    paid), SuperLU otherwise.
``"pardiso"``
    MKL PARDISO through ``pypardiso`` (optional extra ``fast``), run as a real
    symmetric positive definite solver (``mtype = 2``, upper triangle; minimum-degree
    ordering below ``PARDISO_ND_FROM`` dofs, parallel nested dissection from there): the
    default for large systems when installed.
``"splu"``
    scipy SuperLU with the minimum-degree ordering of ``A^T + A`` (a fill-reducing
    ordering suited to symmetric matrices; the scipy default COLAMD fills about twice
    as much on these matrices).  The fallback.
``"spsolve"``
    Plain ``scipy.sparse.linalg.spsolve`` (the reference of the benchmark).
``"amg"``
    pyamg smoothed aggregation (optional extra ``amg``) with the rigid-body modes of
    the plane (two translations and the rotation) as near-null space, used as a
    preconditioner of conjugate gradients to relative residual ``rtol`` (checked on the
    true residual; :class:`AmgConvergenceError` if not reached in ``maxiter`` iterations):
    for systems too large to factorise.  :func:`factorize` alone has no particle
    positions: it falls back to constants as near-null space (about 10x slower on a
    network); ``micro.solve(..., solver="amg")`` passes the rigid-body modes.

Threads.  After each PARDISO call MKL's OpenMP threads keep spinning for
``KMP_BLOCKTIME`` (200 ms by default) before they sleep; a threaded OpenBLAS call from
numpy inside that window competes with them for the cores and can be 10-20x slower
(measured once on 2 cores: 2000 dot products of length 2e4 in 0.15 s instead of 0.008 s;
not reproduced in later runs).  ``KMP_BLOCKTIME=0`` in the environment, set before the
first import, removes the window but made PARDISO itself 12-15% slower here, so the
default is kept; loops that interleave PARDISO with many small vector operations (the
one-sided active set) avoid BLAS instead.
"""

from __future__ import annotations

import importlib.util
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from core import checks

METHODS = ("auto", "pardiso", "splu", "spsolve", "amg")


class SingularStiffnessError(ValueError):
    """The stiffness is singular: the network has a floppy mode the graph checks missed."""


def have_pardiso() -> bool:
    return importlib.util.find_spec("pypardiso") is not None


def have_pyamg() -> bool:
    return importlib.util.find_spec("pyamg") is not None


#: "auto" uses SuperLU below this many dofs while PARDISO has not run in the process:
#: MKL's start-up (about 0.25 s, once per process) costs more than a SuperLU solve there.
AUTO_PARDISO_MIN_DOF = 40_000

#: ... and below this many once PARDISO has run (a study solving many networks): above it
#: PARDISO is faster (measured 5460 dofs: 0.014 s against SuperLU's 0.019 s; 22 120 dofs:
#: 0.045 s against 0.104 s).
AUTO_PARDISO_MIN_DOF_WARM = 5_000

_pardiso_started = False  # MKL loaded in this process (a resource, like the handle pool)


def resolve_method(method: str, n_dof: int | None = None) -> str:
    checks.choice("solver", method, METHODS)
    if method == "auto":
        if not have_pardiso():
            return "splu"
        least = AUTO_PARDISO_MIN_DOF_WARM if _pardiso_started else AUTO_PARDISO_MIN_DOF
        return "splu" if n_dof is not None and n_dof < least else "pardiso"
    if method == "pardiso" and not have_pardiso():
        raise ValueError("solver='pardiso' needs pypardiso (pip install granular-slab[fast])")
    if method == "amg" and not have_pyamg():
        raise ValueError("solver='amg' needs pyamg (pip install granular-slab[amg])")
    return method


class EmbeddedFactor:
    """Solve a reduced system ``K_ff x = b`` through a solver of the full, node-blocked
    system in which every held dof is decoupled (identity row and column): AMG then
    aggregates particles (2x2 blocks) instead of single dofs."""

    def __init__(self, inner, free_idx, n_full):
        self.inner, self.free_idx, self.n_full = inner, free_idx, n_full
        self.method, self.seconds = inner.method, inner.seconds

    @property
    def iterations(self):
        return self.inner.iterations

    @property
    def n_solves(self):
        return self.inner.n_solves

    def solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        full = np.zeros((self.n_full,) + b.shape[1:])
        full[self.free_idx] = b
        return self.inner.solve(full)[self.free_idx]

    __call__ = solve


def embed(K_ff, free_idx, n_full):
    """The full ``n_full`` matrix with ``K_ff`` on ``free_idx`` and identity elsewhere."""
    K = sp.coo_matrix(K_ff)
    held = np.setdiff1d(np.arange(n_full), free_idx)
    rows = np.concatenate([free_idx[K.row], held])
    cols = np.concatenate([free_idx[K.col], held])
    scale = K.diagonal().mean() if K.nnz else 1.0
    data = np.concatenate([K.data, np.full(len(held), scale)])
    return sp.csr_matrix((data, (rows, cols)), shape=(n_full, n_full))


class Factor:
    """A reusable solver for ``K x = b``; ``solve`` accepts (n,) or (n, m) right-hand sides."""

    method = "none"

    def __init__(self, K):
        self.n = K.shape[0]
        self.seconds = 0.0
        self.n_solves = 0

    def solve(self, b):  # pragma: no cover - interface
        raise NotImplementedError

    def __call__(self, b):
        return self.solve(b)


#: From this many dofs PARDISO orders by nested dissection instead of minimum degree
#: (measured at 2x10^6 dofs: the same time, 3.26 GB instead of 3.86 GB).
PARDISO_ND_FROM = 1_000_000

#: Idle PARDISO handles.  The first ``PyPardisoSolver`` of a process costs 0.25-0.5 s
#: (MKL start-up), more than factorising a 10^4-dof network, so handles are recycled
#: (memory freed) instead of re-created.  A cache of resources, not of results.
_PARDISO_POOL: list = []


class PardisoFactor(Factor):
    method = "pardiso"

    def __init__(self, K, upper=False, ordering="auto", symmetric=True):
        super().__init__(K)
        import pypardiso

        checks.choice("ordering", ordering, ("auto", "md", "nd"))
        if ordering == "auto":
            ordering = "md" if K.shape[0] < PARDISO_ND_FROM else "nd"
        t = time.perf_counter()
        # symmetric positive definite (mtype 2, upper triangle) or general (mtype 11, the
        # whole matrix: Jacobians of slipping frictional contacts)
        self.symmetric = bool(symmetric)
        mtype = 2 if self.symmetric else 11
        self._A = self._stored(K, upper)
        global _pardiso_started
        pooled = [k for k, h in enumerate(_PARDISO_POOL) if h.mtype == mtype]
        self._solver = _PARDISO_POOL.pop(pooled[-1]) if pooled else pypardiso.PyPardisoSolver(mtype=mtype)
        _pardiso_started = True
        # non-default parameters; no built-in iterative refinement (statics.refine does it
        # only when needed): 1.6x faster overall than pypardiso's defaults on these
        # matrices, and 5-10x faster back-substitutions.  Ordering ("auto"): minimum
        # degree ("md") for a single factorisation -- its analysis is 3x cheaper than
        # METIS nested dissection, and a harmonic solve 1.25-1.6x faster from 10^3 to
        # 2x10^5 particles; from PARDISO_ND_FROM dofs parallel nested dissection ("nd"),
        # as fast there and 16 % less memory (10^6 particles).  The one-sided active set
        # repeats the numerical phase, where nested dissection has less fill, yet measured
        # it is as fast with minimum degree up to 10^5 particles (within 5 %), so it uses
        # the same choice
        self._solver.set_iparm(1, 1)
        self._solver.set_iparm(2, 3 if ordering == "nd" else 0)
        if not self.symmetric:
            # MKL's defaults for mtype 11, which iparm(1) = 1 would otherwise zero: pivot
            # perturbation 1e-13, scaling and weighted matching (the Newton iteration works
            # with the true residual, so a perturbed pivot only costs an iteration)
            self._solver.set_iparm(10, 13)
            self._solver.set_iparm(11, 1)
            self._solver.set_iparm(13, 1)
        self.ordering = ordering
        # iparm[23] = 10 (two-level parallel factorisation) makes the numerical phase 1.2-1.3x
        # faster, but segfaults once gmsh has run in the same process (two OpenMP runtimes:
        # gmsh's libgomp, MKL's libiomp5), as it does in every comparison: not used
        self._phase(11)  # fill-reducing ordering and symbolic factorisation
        self._phase(22)  # numerical factorisation
        self.seconds = time.perf_counter() - t

    def _stored(self, K, upper):
        """The matrix as PARDISO reads it: CSR, sorted; the upper triangle when symmetric."""
        if self.symmetric:
            A = sp.csr_matrix(K) if upper else sp.triu(sp.csr_matrix(K), format="csr")
        else:
            A = sp.csr_matrix(K)
        A.sort_indices()
        return A

    def _phase(self, phase, b=None):
        """One PARDISO call (``phase`` 11 analysis, 22 numerical factorisation, 33 solve).

        Calls MKL through pypardiso's handle, but with the 1-based int32 index arrays made
        once per pattern: pypardiso's own call converts them again on every call (about
        2 ms per call at 10^5 dofs, the price of a back-substitution)."""
        import ctypes

        import pypardiso

        A = self._A
        if getattr(self, "_ia_for", None) is not A.indptr:
            self._ia = (A.indptr.astype(np.int32) + 1)
            self._ja = (A.indices.astype(np.int32) + 1)
            self._ia_for = A.indptr
        if b is None:
            b = np.zeros((A.shape[0], 1))
        x = np.zeros_like(b)
        p = self._solver
        err = ctypes.c_int32(0)
        i32, f64 = ctypes.POINTER(ctypes.c_int32), ctypes.POINTER(ctypes.c_double)
        one = ctypes.byref(ctypes.c_int32(1))
        p._mkl_pardiso(p.pt.ctypes.data_as(ctypes.POINTER(p._pt_type[0])), one, one,
                       ctypes.byref(ctypes.c_int32(p.mtype)), ctypes.byref(ctypes.c_int32(phase)),
                       ctypes.byref(ctypes.c_int32(A.shape[0])), A.data.ctypes.data_as(f64),
                       self._ia.ctypes.data_as(i32), self._ja.ctypes.data_as(i32), p.perm.ctypes.data_as(i32),
                       ctypes.byref(ctypes.c_int32(1 if b.ndim == 1 else b.shape[1])),
                       p.iparm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(p.msglvl)),
                       b.ctypes.data_as(f64), x.ctypes.data_as(f64), ctypes.byref(err))
        if err.value != 0:
            if phase == 33:
                raise pypardiso.pardiso_wrapper.PyPardisoError(err.value)
            raise SingularStiffnessError(
                f"the network stiffness is not positive definite (PARDISO error {err.value}): a floppy "
                "mode (mechanism) remains after removing rattlers, dangling particles and unsupported clusters")
        return x

    def refactor(self, K, upper=False, same_pattern=False) -> bool:
        """Numerical refactorisation of a matrix with the same sparsity pattern, reusing
        the ordering and symbolic analysis (about a third of the cost); False if the
        pattern differs (nothing done).  ``upper``: ``K`` is already the upper triangle
        (CSR, sorted indices), e.g. from a fixed-pattern assembly; ``same_pattern``: the
        caller guarantees the pattern (its index arrays are those of the factorised matrix)."""
        if same_pattern:
            A = K
        else:
            A = self._stored(K, upper)
            if not (np.array_equal(A.indptr, self._A.indptr) and np.array_equal(A.indices, self._A.indices)):
                return False
            A.indptr, A.indices = self._A.indptr, self._A.indices  # keep the cached 1-based copies valid
        t = time.perf_counter()
        self._A = A
        self._phase(22)
        self.seconds += time.perf_counter() - t
        return True

    def solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        vec = b.ndim == 1
        x = self._phase(33, np.asfortranarray(b[:, None] if vec else b))
        self.n_solves += 1
        return x[:, 0] if vec else np.ascontiguousarray(x)

    def __del__(self):
        try:
            self._solver.free_memory(everything=True)
            _PARDISO_POOL.append(self._solver)
        except Exception:
            pass


class SpluFactor(Factor):
    method = "splu"

    def refactor(self, K) -> bool:
        self.__init__(K)
        return True


    def __init__(self, K):
        super().__init__(K)
        t = time.perf_counter()
        try:
            self._lu = spla.splu(sp.csc_matrix(K), permc_spec="MMD_AT_PLUS_A",
                                 diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
        except RuntimeError as err:
            raise SingularStiffnessError(
                f"the network stiffness is singular ({err}): a floppy mode remains after "
                "removing rattlers, dangling particles and unsupported clusters"
            ) from None
        self.seconds = time.perf_counter() - t

    def solve(self, b):
        self.n_solves += 1
        return self._lu.solve(np.asarray(b, dtype=np.float64))


class GeneralFactor(SpluFactor):
    """SuperLU of a general (not symmetric) sparse matrix: the minimum-degree ordering of
    ``A^T + A`` (the matrices are structurally symmetric) with threshold partial pivoting,
    for Jacobians that are not symmetric (slipping frictional contacts)."""

    method = "splu"

    def __init__(self, K):
        Factor.__init__(self, K)
        t = time.perf_counter()
        try:
            self._lu = spla.splu(sp.csc_matrix(K), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1)
        except RuntimeError as err:
            raise SingularStiffnessError(f"the Jacobian is singular ({err}): a mechanism") from None
        self.seconds = time.perf_counter() - t


def factorize_general(K, method="auto") -> Factor:
    """LU factorisation of a square sparse matrix that need not be symmetric: PARDISO's
    real nonsymmetric solver (``mtype = 11``, refactorisable on the same pattern) for
    ``method="pardiso"`` (and "auto" from ``AUTO_PARDISO_MIN_DOF`` dofs), else
    :class:`GeneralFactor` (SuperLU)."""
    checks.choice("solver", method, ("auto", "pardiso", "splu"))
    K = sp.csr_matrix(K)
    if K.shape[0] and np.any(np.diff(K.indptr) == 0):
        raise SingularStiffnessError("the Jacobian has an empty row: a degree of freedom no contact holds")
    # "auto": SuperLU below AUTO_PARDISO_MIN_DOF (measured at 7e3 dofs on 2 busy cores: a
    # SuperLU factorisation 0.12 s, a PARDISO nonsymmetric refactorisation 0.25 s)
    if method == "pardiso" or (method == "auto" and have_pardiso() and K.shape[0] >= AUTO_PARDISO_MIN_DOF):
        if not have_pardiso():
            raise ValueError("solver='pardiso' needs pypardiso (pip install granular-slab[fast])")
        return PardisoFactor(K, symmetric=False)
    return GeneralFactor(K)


class SpsolveFactor(Factor):
    """No reuse: every solve refactorises (the plain scipy reference)."""

    method = "spsolve"

    def __init__(self, K):
        super().__init__(K)
        self._K = sp.csc_matrix(K)

    def solve(self, b):
        t = time.perf_counter()
        x = spla.spsolve(self._K, np.asarray(b, dtype=np.float64))
        self.seconds += time.perf_counter() - t
        self.n_solves += 1
        return x


class AmgConvergenceError(SingularStiffnessError):
    """Conjugate gradients preconditioned by AMG did not reach the requested tolerance
    within ``maxiter`` iterations (a :class:`SingularStiffnessError`: whoever handles a
    singular stiffness handles this too; the usual cause is a (nearly) floppy mode)."""


class AmgFactor(Factor):
    """Smoothed-aggregation AMG (pyamg) as the preconditioner of conjugate gradients.

    Parameters
    ----------
    K : (n, n) sparse, symmetric positive definite.
    near_null : (n, m) array, optional
        Near-null space: for a network, :func:`rigid_body_modes` in the dof ordering of
        ``K`` (``blocksize=2``: particle-major, x then z).  Default: constants (scalar
        problems only -- on a network without it AMG needs about 10x the time).
    rtol : float
        Stopping test of every solve, ``|b - K x| <= rtol |b|`` (2-norm).
    blocksize : int
        Dofs per node (2: aggregate particles, not single dofs).
    maxiter : int
        Conjugate-gradient iterations allowed per solve; :class:`AmgConvergenceError` if
        the tolerance is not reached within them (never a silently inaccurate answer).

    Choices (measured on triangular lattices, K1/K2 = 1e-4 .. 1e4, benchmarks in the
    helper report): strength of connection ``symmetric`` with ``theta = 0`` (every
    coupling): a positive theta drops whole 2x2 blocks -- at K1 = K2 it stops coarsening
    (10-20x the iterations), at K1/K2 = 1e2 it builds 4-6x denser coarse levels.  The
    smoother is block (2x2) Gauss-Seidel, a forward sweep before the coarse correction
    and the backward sweep after it: the V-cycle is then a symmetric positive definite
    preconditioner, as CG needs, at half the smoothing work of symmetric sweeps on both
    sides (1.3-1.6x the iterations, 10-25% less time).  Chebyshev smoothing is cheaper
    per cycle but fails at K1/K2 = 1e4.
    """

    method = "amg"
    #: strength of connection (pyamg spelling), see the class docstring
    STRENGTH = ("symmetric", {"theta": 0.0})
    PRESMOOTHER = ("block_gauss_seidel", {"sweep": "forward", "iterations": 1})
    POSTSMOOTHER = ("block_gauss_seidel", {"sweep": "backward", "iterations": 1})
    #: CG restarts when its recursive residual met rtol but the true residual did not
    MAX_RESTARTS = 3

    def __init__(self, K, near_null=None, rtol=1e-10, blocksize=1, maxiter=2000):
        super().__init__(K)
        import pyamg

        t = time.perf_counter()
        self.rtol, self.maxiter = rtol, maxiter
        B = near_null if near_null is not None else np.ones((self.n, 1))
        K = sp.csr_matrix(K)
        # the hierarchy keeps the fine matrix: no second copy is kept here
        A = K.tobsr(blocksize=(blocksize, blocksize)) if blocksize > 1 else K
        del K
        self._ml = pyamg.smoothed_aggregation_solver(
            A, B=np.asarray(B, dtype=np.float64), symmetry="symmetric", strength=self.STRENGTH,
            presmoother=self.PRESMOOTHER, postsmoother=self.POSTSMOOTHER, max_coarse=500)
        self.seconds = time.perf_counter() - t
        self.iterations = []

    def solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        if b.ndim == 2:
            return np.column_stack([self.solve(b[:, i]) for i in range(b.shape[1])])
        A = self._ml.levels[0].A
        goal = self.rtol * np.linalg.norm(b)
        x, its, restarts = None, 0, 0
        # CG stops on its recursively updated residual, which drifts from the true one
        # near round-off: the true residual is checked, and CG restarted from x (a few times)
        while True:
            res = []
            x = self._ml.solve(b, x0=x, tol=self.rtol, accel="cg", maxiter=self.maxiter - its, residuals=res)
            its += max(len(res) - 1, 0)  # res[0] is the initial residual
            r = np.linalg.norm(b - A @ x)
            if r <= goal or its >= self.maxiter or restarts == self.MAX_RESTARTS or not np.isfinite(r):
                break
            restarts += 1
        self.iterations.append(its)
        self.n_solves += 1
        if not r <= goal:
            rel = r / np.linalg.norm(b)
            raise AmgConvergenceError(
                f"solver='amg': conjugate gradients reached a relative residual of {rel:.2e} after {its} "
                f"iterations, not rtol={self.rtol:.1e} (maxiter={self.maxiter}); the stiffness may be "
                "singular or too ill-conditioned for it: use a direct solver (solver='pardiso' or "
                "'splu') or a larger rtol")
        return x


def rigid_body_modes(positions: np.ndarray) -> np.ndarray:
    """(2N, 3) translations in x, z and the infinitesimal rotation of particles at ``positions``."""
    n = len(positions)
    B = np.zeros((2 * n, 3))
    B[0::2, 0] = 1.0
    B[1::2, 1] = 1.0
    B[0::2, 2] = -positions[:, 1]
    B[1::2, 2] = positions[:, 0]
    return B


def factorize(K, method="auto", *, near_null=None, rtol=1e-10) -> Factor:
    """Factorise (or precondition) the SPD matrix ``K`` with ``method`` (module docstring).

    ``near_null`` ((n, m), e.g. :func:`rigid_body_modes` restricted to the free dofs) is
    the near-null space for ``"amg"``; ``rtol`` its conjugate-gradient tolerance.
    """
    K = sp.csr_matrix(K)
    method = resolve_method(method, K.shape[0])
    if K.shape[0] and np.any(np.diff(K.indptr) == 0):
        raise SingularStiffnessError("the stiffness has an empty row: a degree of freedom no spring holds")
    if method == "pardiso":
        return PardisoFactor(K)
    if method == "splu":
        return SpluFactor(K)
    if method == "spsolve":
        return SpsolveFactor(K)
    return AmgFactor(K, near_null=near_null, rtol=checks.positive("rtol", rtol))
