"""The multigrid of :class:`core.linsolve.AmgFactor` on node-blocked matrices: the
smoothed-aggregation set-up from pyamg's parts, and the V-cycle compiled.

The set-up (:func:`smoothed_aggregation`) is pyamg's ``smoothed_aggregation_solver`` with
the options ``AmgFactor`` uses (symmetric strength of every coupling, standard aggregation,
the candidates fitted unsmoothed, one Jacobi step ``P = T - (omega / rho) D^{-1} A T`` on
the tentative prolongator ``T``), step by step with pyamg's own functions, except for two
things: the spectral radius ``rho`` of ``D^{-1} A`` comes from a seeded Lanczos run on
``D^{-1/2} A D^{-1/2}`` through the compiled product (pyamg's restarted Arnoldi starts from
the unseeded global random state, and was the largest part of its set-up), and ``A T`` is
scaled by rows instead of a row-scaled copy of ``A`` being multiplied (the same product, one
copy of the finest matrix less).

pyamg's multilevel solver then holds the hierarchy (the level matrices ``A``, the
prolongations ``P`` and restrictions ``R = P^T``, the coarsest solver); :class:`VCycle` runs
the cycle on it, with the same mathematics as pyamg's ``aspreconditioner(cycle="V")`` and
the pre-smoother a forward block Gauss-Seidel sweep, the post-smoother a backward one:

    x = 0;  x <- forward sweep (A, b);  r = b - A x;  x += P V(R r);  x <- backward sweep (A, b)

with ``V`` the same cycle on the next level and the coarsest level solved by pyamg's
coarse solver.  The result is pyamg's to round-off (``tests/test_amg_cycle.py``); what
differs is the work:

- pyamg's preconditioner runs its stand-alone solver for one iteration, which computes the
  residual norm ``|b - A x|`` before and after the cycle: two passes over the finest matrix
  per application that nothing uses;
- the forward sweep starts from ``x = 0``, so it reads the lower triangle of each row only
  (the upper one multiplies zeros), and the residual after it needs the strict upper
  triangle only (``b - (D + L) x`` is the sweep's own remainder), which the symmetry of the
  level matrix turns into the transposes of the lower blocks just read, scattered: sweep and
  residual together read half the matrix once, where pyamg reads it twice;
- the backward sweep likewise reads the lower triangle only (the new ``x_i`` goes to the
  rows below through the transposed blocks of row ``i``): half the matrix, in one pass;
- the kernels (numba) are written for the block size of each level (2 x 2 node blocks on
  the finest level of a plane network, 3 x 3 on the coarse ones), where pyamg's and scipy's
  generic block loops take longer per block;
- one thread: numba's parallel loops run on GNU OpenMP, and with that runtime loaded MKL's
  PARDISO threads no longer go to sleep when a solve returns (``core.linsolve``'s block-time
  control is Intel OpenMP's); and on a shared 2-core machine a second thread for the
  products cost more CPU time than it saved in wall time.

Without numba the cycle is not available (:data:`HAVE_NUMBA`); ``AmgFactor`` then keeps
pyamg's.
"""

from __future__ import annotations

import numpy as np

try:
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - numba is a base dependency where wheels exist
    HAVE_NUMBA = False


if HAVE_NUMBA:
    _serial = numba.njit(cache=True, nogil=True)
    _inline = numba.njit(cache=True, nogil=True, inline="always")

    # Block times a slice of x, for the block shapes of a plane network's hierarchy (2 x 2
    # nodes, 3 x 3 aggregates with the three rigid-body modes, 2 x 3 / 3 x 2 between them),
    # written out and returned as scalars: the kernels below keep the row's sums in
    # registers (loops over a block size known at run time only, or sums accumulated into
    # array slices, were measured slower).
    @_inline
    def _b22(d, k, x, j):
        x0, x1 = x[j], x[j + 1]
        return d[k, 0, 0] * x0 + d[k, 0, 1] * x1, d[k, 1, 0] * x0 + d[k, 1, 1] * x1

    @_inline
    def _b33(d, k, x, j):
        x0, x1, x2 = x[j], x[j + 1], x[j + 2]
        return (d[k, 0, 0] * x0 + d[k, 0, 1] * x1 + d[k, 0, 2] * x2,
                d[k, 1, 0] * x0 + d[k, 1, 1] * x1 + d[k, 1, 2] * x2,
                d[k, 2, 0] * x0 + d[k, 2, 1] * x1 + d[k, 2, 2] * x2)

    @_inline
    def _b23(d, k, x, j):
        x0, x1, x2 = x[j], x[j + 1], x[j + 2]
        return (d[k, 0, 0] * x0 + d[k, 0, 1] * x1 + d[k, 0, 2] * x2,
                d[k, 1, 0] * x0 + d[k, 1, 1] * x1 + d[k, 1, 2] * x2)

    @_inline
    def _b32(d, k, x, j):
        x0, x1 = x[j], x[j + 1]
        return (d[k, 0, 0] * x0 + d[k, 0, 1] * x1, d[k, 1, 0] * x0 + d[k, 1, 1] * x1,
                d[k, 2, 0] * x0 + d[k, 2, 1] * x1)

    @_serial
    def _mv22(ip, ix, d, x, y, acc):
        for i in range(len(ip) - 1):
            s0 = s1 = 0.0
            for k in range(ip[i], ip[i + 1]):
                t0, t1 = _b22(d, k, x, 2 * ix[k])
                s0 += t0
                s1 += t1
            if acc:
                s0 += y[2 * i]
                s1 += y[2 * i + 1]
            y[2 * i], y[2 * i + 1] = s0, s1

    @_serial
    def _mv33(ip, ix, d, x, y, acc):
        for i in range(len(ip) - 1):
            s0 = s1 = s2 = 0.0
            for k in range(ip[i], ip[i + 1]):
                t0, t1, t2 = _b33(d, k, x, 3 * ix[k])
                s0 += t0
                s1 += t1
                s2 += t2
            if acc:
                s0 += y[3 * i]
                s1 += y[3 * i + 1]
                s2 += y[3 * i + 2]
            y[3 * i], y[3 * i + 1], y[3 * i + 2] = s0, s1, s2

    @_serial
    def _mv23(ip, ix, d, x, y, acc):
        for i in range(len(ip) - 1):
            s0 = s1 = 0.0
            for k in range(ip[i], ip[i + 1]):
                t0, t1 = _b23(d, k, x, 3 * ix[k])
                s0 += t0
                s1 += t1
            if acc:
                s0 += y[2 * i]
                s1 += y[2 * i + 1]
            y[2 * i], y[2 * i + 1] = s0, s1

    @_serial
    def _mv32(ip, ix, d, x, y, acc):
        for i in range(len(ip) - 1):
            s0 = s1 = s2 = 0.0
            for k in range(ip[i], ip[i + 1]):
                t0, t1, t2 = _b32(d, k, x, 2 * ix[k])
                s0 += t0
                s1 += t1
                s2 += t2
            if acc:
                s0 += y[3 * i]
                s1 += y[3 * i + 1]
                s2 += y[3 * i + 2]
            y[3 * i], y[3 * i + 1], y[3 * i + 2] = s0, s1, s2

    # The sweeps read the strict lower block triangle and the diagonal only: the matrix is
    # symmetric, so the upper block (j, i) a sweep needs is the transpose of the lower block
    # (i, j) it has just read, and its contribution is scattered to row j from row i instead
    # of gathered in row j.  One pass over half the matrix per sweep: the gathered upper
    # halves (a second pass of the forward sweep, a backward sweep streaming whole rows in
    # descending order) were measured at 1.5 - 3 times a product over the whole matrix on the
    # 3 x 3 levels.
    @_inline
    def _t22(d, k, x0, x1):
        return d[k, 0, 0] * x0 + d[k, 1, 0] * x1, d[k, 0, 1] * x0 + d[k, 1, 1] * x1

    @_inline
    def _t33(d, k, x0, x1, x2):
        return (d[k, 0, 0] * x0 + d[k, 1, 0] * x1 + d[k, 2, 0] * x2,
                d[k, 0, 1] * x0 + d[k, 1, 1] * x1 + d[k, 2, 1] * x2,
                d[k, 0, 2] * x0 + d[k, 1, 2] * x1 + d[k, 2, 2] * x2)

    @_serial
    def _forward2(ip, ix, dp, d, dinv, b, x, r):
        """One forward sweep from ``x = 0`` (into ``x``) and the residual ``r = b - A x``
        after it: 2 x 2 blocks."""
        for i in range(len(ip) - 1):
            s0, s1 = b[2 * i], b[2 * i + 1]
            for k in range(ip[i], dp[i]):  # the lower triangle: x is still 0 beyond i
                t0, t1 = _b22(d, k, x, 2 * ix[k])
                s0 -= t0
                s1 -= t1
            x0 = dinv[i, 0, 0] * s0 + dinv[i, 0, 1] * s1
            x1 = dinv[i, 1, 0] * s0 + dinv[i, 1, 1] * s1
            x[2 * i], x[2 * i + 1] = x0, x1
            k = dp[i]
            r[2 * i] = s0 - (d[k, 0, 0] * x0 + d[k, 0, 1] * x1)
            r[2 * i + 1] = s1 - (d[k, 1, 0] * x0 + d[k, 1, 1] * x1)
            for k in range(ip[i], dp[i]):  # row j < i owes A_ji x_i = A_ij^T x_i
                j = 2 * ix[k]
                t0, t1 = _t22(d, k, x0, x1)
                r[j] -= t0
                r[j + 1] -= t1

    @_serial
    def _forward3(ip, ix, dp, d, dinv, b, x, r):
        """:func:`_forward2` for 3 x 3 blocks."""
        for i in range(len(ip) - 1):
            s0, s1, s2 = b[3 * i], b[3 * i + 1], b[3 * i + 2]
            for k in range(ip[i], dp[i]):
                t0, t1, t2 = _b33(d, k, x, 3 * ix[k])
                s0 -= t0
                s1 -= t1
                s2 -= t2
            x0 = dinv[i, 0, 0] * s0 + dinv[i, 0, 1] * s1 + dinv[i, 0, 2] * s2
            x1 = dinv[i, 1, 0] * s0 + dinv[i, 1, 1] * s1 + dinv[i, 1, 2] * s2
            x2 = dinv[i, 2, 0] * s0 + dinv[i, 2, 1] * s1 + dinv[i, 2, 2] * s2
            x[3 * i], x[3 * i + 1], x[3 * i + 2] = x0, x1, x2
            t0, t1, t2 = _b33(d, dp[i], x, 3 * i)
            r[3 * i], r[3 * i + 1], r[3 * i + 2] = s0 - t0, s1 - t1, s2 - t2
            for k in range(ip[i], dp[i]):
                j = 3 * ix[k]
                t0, t1, t2 = _t33(d, k, x0, x1, x2)
                r[j] -= t0
                r[j + 1] -= t1
                r[j + 2] -= t2

    @_serial
    def _backward2(ip, ix, dp, d, dinv, b, x, acc):
        """One backward block Gauss-Seidel sweep on ``A x = b``, in place: 2 x 2 blocks.
        ``acc`` (n,): work space, overwritten (the upper-triangle sums, scattered)."""
        acc[:] = 0.0
        for i in range(len(ip) - 2, -1, -1):
            s0, s1 = b[2 * i] - acc[2 * i], b[2 * i + 1] - acc[2 * i + 1]
            for k in range(ip[i], dp[i]):  # the old x below i
                t0, t1 = _b22(d, k, x, 2 * ix[k])
                s0 -= t0
                s1 -= t1
            x0 = dinv[i, 0, 0] * s0 + dinv[i, 0, 1] * s1
            x1 = dinv[i, 1, 0] * s0 + dinv[i, 1, 1] * s1
            x[2 * i], x[2 * i + 1] = x0, x1
            for k in range(ip[i], dp[i]):  # the new x_i in the rows below, still to come
                j = 2 * ix[k]
                t0, t1 = _t22(d, k, x0, x1)
                acc[j] += t0
                acc[j + 1] += t1

    @_serial
    def _backward3(ip, ix, dp, d, dinv, b, x, acc):
        """:func:`_backward2` for 3 x 3 blocks, each row's blocks visited in descending order:
        the rows are then read as one descending stream (measured a third faster on the 3 x 3
        levels, whose rows span several cache lines; slower on the 2 x 2 level)."""
        acc[:] = 0.0
        for i in range(len(ip) - 2, -1, -1):
            s0, s1, s2 = b[3 * i] - acc[3 * i], b[3 * i + 1] - acc[3 * i + 1], b[3 * i + 2] - acc[3 * i + 2]
            for k in range(dp[i] - 1, ip[i] - 1, -1):
                t0, t1, t2 = _b33(d, k, x, 3 * ix[k])
                s0 -= t0
                s1 -= t1
                s2 -= t2
            x0 = dinv[i, 0, 0] * s0 + dinv[i, 0, 1] * s1 + dinv[i, 0, 2] * s2
            x1 = dinv[i, 1, 0] * s0 + dinv[i, 1, 1] * s1 + dinv[i, 1, 2] * s2
            x2 = dinv[i, 2, 0] * s0 + dinv[i, 2, 1] * s1 + dinv[i, 2, 2] * s2
            x[3 * i], x[3 * i + 1], x[3 * i + 2] = x0, x1, x2
            for k in range(dp[i] - 1, ip[i] - 1, -1):
                j = 3 * ix[k]
                t0, t1, t2 = _t33(d, k, x0, x1, x2)
                acc[j] += t0
                acc[j + 1] += t1
                acc[j + 2] += t2

    @_serial
    def _diagonal_positions(ip, ix, dp):
        """``dp[i]``: the slot of block (i, i) in row i; -1 when it is not stored."""
        for i in range(len(ip) - 1):
            dp[i] = -1
            for k in range(ip[i], ip[i + 1]):
                if ix[k] == i:
                    dp[i] = k
                    break

    _MATVEC = {(2, 2): _mv22, (3, 3): _mv33, (2, 3): _mv23, (3, 2): _mv32}
    _SWEEPS = {2: (_forward2, _backward2), 3: (_forward3, _backward3)}
else:  # pragma: no cover
    _MATVEC, _SWEEPS = {}, {}

#: the block shapes the compiled cycle has kernels for
BLOCK_SHAPES = tuple(_MATVEC)


def _bsr(M, blocksize=None, sort=True):
    """``M`` as a BSR matrix (with sorted indices when ``sort``: the sweeps split each row at
    its diagonal block; the products take any order)."""
    import scipy.sparse as sp

    if not sp.issparse(M) or M.format != "bsr" or (blocksize and M.blocksize != blocksize):
        M = sp.bsr_matrix(M, blocksize=blocksize) if blocksize else sp.bsr_matrix(M)
    if sort and not M.has_sorted_indices:
        M.sort_indices()
    return M


#: Lanczos steps of the spectral radius estimate in :func:`smoothed_aggregation`
LANCZOS_STEPS = 20


def spectral_radius(A, dinv, steps=None, seed=0) -> float:
    """Largest eigenvalue of ``D^{-1} A`` (``dinv``: (n,) the inverse diagonal, >= 0) for a
    symmetric positive semi-definite BSR matrix ``A``, from ``steps`` Lanczos steps on the
    symmetric ``D^{-1/2} A D^{-1/2}`` from a seeded random start: the largest Ritz value, a
    lower bound that converges from below (dimensionless)."""
    import scipy.linalg

    steps = LANCZOS_STEPS if steps is None else steps
    d = np.sqrt(dinv)
    op = BsrOperator(A) if (_bsr(A, sort=False).blocksize in _MATVEC) else None
    q = np.random.default_rng(seed).standard_normal(A.shape[0])
    q /= np.linalg.norm(q)
    q_old, beta, alphas, betas = np.zeros_like(q), 0.0, [], []
    w = np.empty_like(q)
    for _ in range(min(steps, A.shape[0])):
        u = d * q
        if op is not None:
            op.matvec(u, out=w)
        else:
            w = np.asarray(A @ u).ravel()
        w *= d
        alpha = float(w @ q)
        w -= alpha * q
        w -= beta * q_old
        beta = float(np.linalg.norm(w))
        alphas.append(alpha)
        betas.append(beta)
        if beta <= 1e-14 * abs(alpha):  # an invariant subspace: the Ritz values are exact
            break
        q_old, q = q, w / beta
        w = np.empty_like(q)
    return float(scipy.linalg.eigh_tridiagonal(np.array(alphas), np.array(betas[:-1]), eigvals_only=True)[-1])


def smoothed_aggregation(A, B, *, max_levels, max_coarse, presmoother, postsmoother, coarse_solver="splu",
                         omega=4.0 / 3.0):
    """The smoothed-aggregation hierarchy of ``A`` as a pyamg ``MultilevelSolver``.

    Parameters
    ----------
    A : (n, n) BSR, symmetric positive definite, square blocks (the nodes); used in place
        as the finest level.
    B : (n, m) near-null space (a network: its rigid-body modes).
    max_levels, max_coarse
        The hierarchy ends at ``max_levels`` levels or when a level has at most
        ``max_coarse`` nodes (pyamg's rule).
    presmoother, postsmoother, coarse_solver
        As pyamg's.
    omega : float
        Jacobi weight of the prolongation smoothing (pyamg's default 4/3).
    """
    import scipy.sparse as sp
    from pyamg.aggregation.aggregate import standard_aggregation
    from pyamg.aggregation.tentative import fit_candidates
    from pyamg.multilevel import MultilevelSolver
    from pyamg.relaxation.smoothing import change_smoothers
    from pyamg.strength import symmetric_strength_of_connection
    from pyamg.util.utils import get_diagonal, scale_rows

    A = _bsr(A, sort=False)
    B = np.asarray(B, dtype=np.float64).reshape(A.shape[0], -1)
    A.symmetry = "symmetric"
    levels = [MultilevelSolver.Level()]
    levels[0].A, levels[0].B = A, B
    while len(levels) < max_levels and A.shape[0] // A.blocksize[0] > max_coarse:
        C = symmetric_strength_of_connection(A, theta=0.0)
        aggregates, _ = standard_aggregation(C)
        del C
        T, Bc = fit_candidates(aggregates, B)
        dinv = get_diagonal(A, inv=True)
        AT = A @ T
        AT = AT if AT.format == "bsr" and AT.blocksize == T.blocksize else sp.bsr_matrix(AT, blocksize=T.blocksize)
        scale_rows(AT, (omega / spectral_radius(A, dinv)) * dinv, copy=False)
        P = T - AT
        del AT, T
        P = _bsr(P if P.format == "bsr" else sp.bsr_matrix(P, blocksize=(A.blocksize[0], B.shape[1])), sort=False)
        R = P.T
        Ac = R @ A @ P
        # kept in the product's order: the aggregation of the next level visits the couplings
        # in it (pyamg's hierarchy, the same aggregates); VCycle sorts the rows later
        Ac = _bsr(Ac if Ac.format == "bsr" else sp.bsr_matrix(Ac, blocksize=(B.shape[1], B.shape[1])), sort=False)
        Ac.symmetry = "symmetric"
        levels[-1].P, levels[-1].R = P, R
        levels.append(MultilevelSolver.Level())
        levels[-1].A, levels[-1].B = Ac, Bc
        A, B = Ac, Bc
    ml = MultilevelSolver(levels, coarse_solver=coarse_solver)
    change_smoothers(ml, presmoother, postsmoother)
    return ml


def supported(ml) -> bool:
    """Whether the compiled cycle runs pyamg hierarchy ``ml``: numba present, two levels or
    more, every level matrix BSR with square blocks of 2 or 3, every transfer BSR with block
    shapes of :data:`BLOCK_SHAPES` (a node-blocked plane network with its rigid-body modes)."""
    import scipy.sparse as sp

    if not HAVE_NUMBA or len(ml.levels) < 2:
        return False
    for lv in ml.levels[:-1]:
        for M in (lv.A, lv.P, lv.R):
            if not (sp.issparse(M) and M.format == "bsr" and M.blocksize in _MATVEC):
                return False
        if lv.A.blocksize[0] != lv.A.blocksize[1]:
            return False
    return True


class BsrOperator:
    """``x -> A x`` for a BSR matrix of one of :data:`BLOCK_SHAPES` through the compiled
    product."""

    def __init__(self, A):
        self.A = _bsr(A, sort=False)
        self.shape = self.A.shape
        self.dtype = np.dtype(np.float64)
        self._kernel = _MATVEC[self.A.blocksize]
        self._args = (self.A.indptr, self.A.indices, np.ascontiguousarray(self.A.data, dtype=np.float64))

    def matvec(self, x, out=None, accumulate=False):
        """``A x`` (into ``out`` when given; ``out += A x`` when ``accumulate``)."""
        x = np.ascontiguousarray(np.ravel(x), dtype=np.float64)
        y = np.empty(self.shape[0]) if out is None else out
        self._kernel(*self._args, x, y, accumulate)
        return y

    __matmul__ = matvec


class _Level:
    def __init__(self, level):
        from pyamg.util.utils import get_block_diag

        A = _bsr(level.A)
        bs = A.blocksize[0]
        n = A.shape[0] // bs
        ip, ix = A.indptr, A.indices
        dp = np.empty(n, dtype=ip.dtype)
        _diagonal_positions(ip, ix, dp)
        if n and dp.min() < 0:
            raise ValueError("the compiled V-cycle needs every diagonal block stored")
        # pyamg's own block inverses (pseudo-inverses), cached on the matrix as its smoother does
        dinv = np.ascontiguousarray(get_block_diag(A, blocksize=bs, inv_flag=True), dtype=np.float64)
        self.n = A.shape[0]
        self.forward, self.backward = _SWEEPS[bs]
        self.args = (ip, ix, dp, np.ascontiguousarray(A.data, dtype=np.float64))
        self.dinv = dinv
        self.P, self.R = BsrOperator(level.P), BsrOperator(level.R)


class VCycle:
    """The V-cycle of a pyamg ``MultilevelSolver`` built with a forward block Gauss-Seidel
    pre-smoother and a backward one as post-smoother (one sweep each), as an operator
    ``b -> x`` (``x`` the cycle applied to ``b`` from a zero guess).

    Parameters
    ----------
    ml : pyamg.multilevel.MultilevelSolver
        A hierarchy :func:`supported` accepts, of a symmetric matrix (the sweeps read the
        lower block triangle and the diagonal of every level only).  Its level matrices are
        used in place (their indices sorted if they were not).
    """

    def __init__(self, ml):
        if not supported(ml):
            raise ValueError("the compiled V-cycle needs numba and a hierarchy of BSR levels with 2 x 2 or "
                             "3 x 3 blocks (core.vcycle.supported)")
        self._ml = ml
        self._levels = [_Level(lv) for lv in ml.levels[:-1]]
        self._coarse = ml.levels[-1].A
        self.shape = ml.levels[0].A.shape
        self.dtype = np.dtype(np.float64)

    def _cycle(self, k, b):
        L = self._levels[k]
        x = np.zeros(L.n)
        r = np.empty(L.n)
        L.forward(*L.args, L.dinv, b, x, r)
        bc = L.R.matvec(r)
        if k + 1 == len(self._levels):
            xc = np.ravel(self._ml.coarse_solver(self._coarse, bc))
        else:
            xc = self._cycle(k + 1, bc)
        L.P.matvec(xc, out=x, accumulate=True)
        L.backward(*L.args, L.dinv, b, x, r)  # r is spent: the sweep's work space
        return x

    def matvec(self, b):
        """The cycle applied to ``b`` (n,), from a zero guess: a new (n,) array."""
        b = np.ascontiguousarray(np.ravel(b), dtype=np.float64)
        return self._cycle(0, b)

    __matmul__ = matvec
    __call__ = matvec
