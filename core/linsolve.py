"""Sparse linear solvers of symmetric stiffness matrices, for every layer above.

One family for the finite-element systems of :mod:`continuum` and the network stiffness
of :mod:`micro`: the same method names, the same errors, one ``"auto"`` rule whose
thresholds are measured per use (``benchmarks/linsolve.py`` prints the crossovers).

Methods
-------
``"auto"``
    PARDISO when installed and the system has at least the use's threshold of unknowns
    (:data:`AUTO_PARDISO_FROM`: a lower one once PARDISO has run in the process, its
    start-up being paid), SuperLU otherwise.
``"pardiso"``
    MKL PARDISO through ``pypardiso`` (in the base install where MKL has wheels: x86-64
    Linux and Windows), on the upper triangle: real symmetric positive definite
    (``mtype = 2``) or, for the indefinite mixed u-p systems, symmetric indefinite
    (``mtype = -2``).  Minimum-degree ordering below :data:`PARDISO_ND_FROM` unknowns,
    parallel nested dissection from there (from :data:`PARDISO_ND_REUSE_FROM` for a matrix
    refactorised many times on its pattern).
``"splu"``
    scipy's SuperLU with the minimum-degree ordering of ``A^T + A`` and diagonal pivots
    (symmetric mode): the fill-reducing ordering suited to symmetric patterns (scipy's
    default COLAMD fills about twice as much).  The fallback where PARDISO is missing.
``"spsolve"``
    Plain ``scipy.sparse.linalg.spsolve``, the naive reference of the benchmarks.
``"amg"``
    Conjugate gradients preconditioned by smoothed-aggregation AMG (``pyamg``), positive
    definite systems only, to a relative residual ``rtol`` checked on the true residual
    (:class:`AmgConvergenceError` otherwise).  For systems too large to factorise; the
    caller passes a near-null space (a network: its rigid-body modes) where it has one.
    On a node-blocked system the local near-mechanisms (:func:`soft_modes`) are deflated.

Errors
------
:class:`SingularStiffnessError` (a ``ValueError``) for a singular or not positive definite
matrix, :class:`AmgConvergenceError` (a ``SingularStiffnessError``) for an iterative solve
that misses its tolerance; a method that is not installed is a ``ValueError`` naming it.

Threads
-------
After each PARDISO call the Intel OpenMP threads that MKL runs keep spinning for
``KMP_BLOCKTIME`` (200 ms by default) before they sleep; numpy's threaded OpenBLAS called
inside that window competes with them for the cores.  The back-substitution (the last
call of every solve) therefore runs with the OpenMP block time set to zero, reached
through ``threadpoolctl``'s controller of the loaded OpenMP runtime, and restored after
it: the threads sleep as soon as a solve returns (``tests/test_linsolve.py`` measures the
idle CPU after a solve), while the factorisation keeps the default, under which its many
parallel regions follow each other without waking threads.

How many threads PARDISO runs is chosen per handle, before its analysis, by
:func:`pardiso_threads` (one place): one thread for a matrix of fewer than
:data:`PARDISO_THREADS_FROM` stored nonzeros, where the threads' synchronisation costs more
than they share out, and from there as many as the machine's load leaves cores free
(:func:`free_cores`: with none free, threads wait for each other); a count the user set
(``MKL_NUM_THREADS``, else ``OMP_NUM_THREADS``) is obeyed at every size, and a pool worker's
share of the cores (:func:`limit_threads`) caps it.  PARDISO fixes a handle's thread count
at its analysis and keeps per-thread work space from phase to phase: the count is set
(``mkl_set_num_threads_local``) around every call of one handle alike, never changed between
them (a crash).  ``benchmarks/linsolve_threads.py`` measures one against two threads.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import functools
import importlib.metadata
import importlib.util
import os
import threading
import time
import warnings

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import threadpoolctl
from scipy.sparse.csgraph import connected_components

from . import checks, vcycle

METHODS = ("auto", "pardiso", "splu", "spsolve", "amg")
#: what a matrix is, for the "auto" thresholds: a network's stiffness (micro), a finite-
#: element system (continuum), or the repeated refactorisations of a one-sided network
USES = ("network", "fe", "one_sided", "general")

#: ``"auto"`` uses PARDISO from this many unknowns, per use: ``(cold, warm)``, the first
#: before PARDISO has run in the process (its start-up, MKL loading its kernels, is then
#: part of the cost), the second after.  ``benchmarks/linsolve.py`` measures both
#: crossovers against SuperLU on network and finite-element matrices (its results file
#: lists them); the values are rounded to the sizes where PARDISO is clearly ahead.
#: One-sided solves refactorise the same pattern many times, and only PARDISO repeats the
#: numerical phase alone: it pays from small sizes (``benchmarks/micro.py --only one_sided``).
AUTO_PARDISO_FROM = {
    "network": (80_000, 20_000),
    "fe": (80_000, 20_000),
    "one_sided": (1_000, 1_000),
    # nonsymmetric Jacobians (slipping frictional contacts, :func:`factorize_general`): a
    # PARDISO nonsymmetric refactorisation was measured slower than a SuperLU factorisation
    # at 7e3 unknowns on 2 busy cores
    "general": (40_000, 40_000),
}

#: From this many unknowns PARDISO orders by nested dissection instead of minimum degree
#: (the same time there, and less memory; ``benchmarks/micro.py``).
PARDISO_ND_FROM = 1_000_000

#: The same for a matrix refactorised many times on one pattern (``PardisoFactor(...,
#: reuse=True)``: the Newton and active-set iterations of one-sided and frictional solves,
#: the "one_sided" and "general" uses): there the ordering is paid once and every numerical
#: factorisation is cheaper with nested dissection's smaller fill.  Measured on this
#: project's matrices (``benchmarks/linsolve.py --orderings``): equal at 7e3 unknowns, 30 % less at
#: 6e4, half at 3e5 (a packing's frictional Jacobian), 30 % less at 2e5-6e5 (a lattice's
#: stiffness), while a single factorisation of a lattice stiffness is 10-30 % dearer there.
PARDISO_ND_REUSE_FROM = 20_000

#: relative residual a direct solve through :func:`solve` must reach before it is trusted
#: (SuperLU with diagonal pivots on an indefinite system may miss it: then refined, and
#: if that fails solved again with threshold pivoting)
RESIDUAL = 1e-10


class SingularStiffnessError(ValueError):
    """The stiffness is singular (or not positive definite): a floppy mode, a mechanism,
    or a body not held by enough supports."""


#: the values of :attr:`AmgFactor.CYCLE` and :attr:`AmgFactor.SETUP`
CYCLES = ("compiled", "pyamg")
SETUPS = ("lanczos", "pyamg")


class AmgConvergenceError(SingularStiffnessError):
    """Conjugate gradients preconditioned by AMG did not reach the requested tolerance
    within ``maxiter`` iterations (a :class:`SingularStiffnessError`: whoever handles a
    singular stiffness handles this too; the usual cause is a (nearly) floppy mode)."""


@functools.lru_cache(maxsize=1)
def have_pardiso() -> bool:
    # cached: the installed packages do not change in a process, and the look-up costs 0.4 ms
    return importlib.util.find_spec("pypardiso") is not None


@functools.lru_cache(maxsize=1)
def have_pyamg() -> bool:
    return importlib.util.find_spec("pyamg") is not None


def available() -> list[str]:
    """The methods that can run here, best first (without ``"auto"``)."""
    return (["pardiso"] if have_pardiso() else []) + ["splu", "spsolve"] + (["amg"] if have_pyamg() else [])


#: MKL loaded in this process (a resource, like the handle pool); the pool worker's share of
#: the cores (:func:`limit_threads`), None outside a pool
_state = {"pardiso_started": False, "share": None}


def pardiso_started() -> bool:
    """Whether PARDISO has run in this process (its start-up is paid)."""
    return _state["pardiso_started"]


def resolve(method: str, n: int | None = None, *, use: str = "network", definite: bool = True) -> str:
    """The method that ``method`` stands for on a system of ``n`` unknowns.

    Parameters
    ----------
    method : {"auto", "pardiso", "splu", "spsolve", "amg"}
    n : int, optional
        Unknowns; ``None``: no size known yet (``"auto"`` then answers as for a large system).
    use : {"network", "fe", "one_sided"}
        Which thresholds of :data:`AUTO_PARDISO_FROM` apply.
    definite : bool
        False for a symmetric indefinite system (the mixed u-p formulation): AMG is refused.
    """
    checks.choice("solver", method, METHODS)
    checks.choice("use", use, USES)
    if method == "auto":
        if not have_pardiso():
            return "splu"
        cold, warm = AUTO_PARDISO_FROM[use]
        least = warm if pardiso_started() else cold
        return "splu" if n is not None and n < least else "pardiso"
    if method == "pardiso" and not have_pardiso():
        raise ValueError("solver='pardiso' needs pypardiso (MKL), which has no wheels for this platform; "
                         "use solver='auto', 'splu' or 'spsolve'")
    if method == "amg" and not have_pyamg():
        raise ValueError("solver='amg' needs pyamg (pip install pyamg)")
    if method == "amg" and not definite:
        raise ValueError("solver='amg' needs a positive definite system; the mixed (u-p) formulation is "
                         "indefinite: use 'pardiso', 'splu' or 'spsolve'")
    return method


# --- threads ---------------------------------------------------------------------------

_omp = {}  # the Intel OpenMP runtime's ctypes handle, found once (None: not loaded)


def _intel_openmp():
    if "lib" not in _omp:
        lib = None
        for c in threadpoolctl.ThreadpoolController().lib_controllers:
            if c.internal_api == "openmp" and hasattr(c.dynlib, "kmp_set_blocktime"):
                lib = c.dynlib
                lib.kmp_get_blocktime.restype = ctypes.c_int
                break
        _omp["lib"] = lib
    return _omp["lib"]


@contextlib.contextmanager
def _quiet_after():
    """Run the enclosed OpenMP call with block time 0: its threads sleep when it returns."""
    lib = _intel_openmp()
    if lib is None:
        yield
        return
    old = lib.kmp_get_blocktime()
    lib.kmp_set_blocktime(0)
    try:
        yield
    finally:
        lib.kmp_set_blocktime(old)


@contextlib.contextmanager
def _local_threads(mkl, n):
    """MKL's thread count for the calling thread set to ``n`` in the block, restored after."""
    old = mkl.MKL_Set_Num_Threads_Local(ctypes.c_int(n))
    try:
        yield
    finally:
        mkl.MKL_Set_Num_Threads_Local(ctypes.c_int(old))


#: the variables the native thread pools read when they start (MKL and PARDISO, the Intel
#: and GNU OpenMP runtimes, OpenBLAS)
THREAD_VARIABLES = ("MKL_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")


#: PARDISO runs on more than one thread only for a matrix of at least this many stored
#: nonzeros (the upper triangle of a symmetric one, all of a nonsymmetric one), and only on
#: the cores the machine's load leaves free (:func:`free_cores`): with a core free, two threads
#: paid on the large systems and little on the paper's frictional Jacobians, and with none
#: free they lost on every size measured (``benchmarks/linsolve_threads.py``, its results
#: file).  0: threads at every size; a very large number: never.
PARDISO_THREADS_FROM = 300_000


def _user_threads(environ) -> int | None:
    """The thread count the user set for MKL: ``MKL_NUM_THREADS``, else ``OMP_NUM_THREADS``
    (its first level, as OpenMP reads ``"4,2"``); None when neither is set."""
    for var in ("MKL_NUM_THREADS", "OMP_NUM_THREADS"):
        raw = environ.get(var, "").strip()
        if not raw:
            continue
        first = raw.split(",")[0].strip()
        if not first.isdigit() or int(first) < 1:
            raise ValueError(f"the environment variable {var} must be a positive integer (threads), got {raw!r}")
        return int(first)
    return None


def free_cores(load=None, cores=None) -> int:
    """The cores the machine's recent load leaves to this process, at least 1:
    ``round(cores + 1 - load)``, ``load`` the 1-minute load average (which counts this
    process's own running thread, hence the 1); all the cores where the load is not known.

    Two PARDISO threads synchronise thousands of times per second: with no core free, a
    descheduled partner stalls the other, and they are slower than one thread."""
    cores = (os.cpu_count() or 1) if cores is None else checks.integer("cores", cores, low=1)
    if load is None:
        try:
            load = os.getloadavg()[0]
        except (OSError, AttributeError):  # no load average on this platform
            return cores
    load = checks.real("load", load, low=0.0)
    return int(min(cores, max(1, round(cores + 1 - load))))


def pardiso_threads(nnz: int, available: int, *, environ=None, share=None, free=None) -> int:
    """The threads of one PARDISO handle whose stored matrix has ``nnz`` nonzeros.

    Parameters
    ----------
    nnz : int
        Stored nonzeros (the upper triangle of a symmetric matrix).
    available : int
        The threads MKL would run now (``mkl_get_max_threads``: the cores, or a limit set in
        the environment when MKL was loaded, by ``threadpoolctl`` or by :func:`limit_threads`);
        never exceeded.
    environ : mapping, optional
        Where the user's ``MKL_NUM_THREADS`` / ``OMP_NUM_THREADS`` are read (default
        ``os.environ``).
    share : int, optional
        The pool worker's share of the cores set by :func:`limit_threads` (default: this
        process's, None outside a pool).
    free : int, optional
        Cores free for this process (default :func:`free_cores`, from the load average; read
        only for a matrix of :data:`PARDISO_THREADS_FROM` nonzeros or more).

    Returns
    -------
    int
        The user's count when set (outside a pool: at every size, at most ``available``).
        Otherwise one thread below :data:`PARDISO_THREADS_FROM` nonzeros and from there
        the least of ``available``, the free cores and the pool worker's share.
    """
    nnz = checks.integer("nnz", nnz, low=0)
    available = checks.integer("available", available, low=1)
    share = _state["share"] if share is None else checks.integer("share", share, low=1)
    if share is None:  # in a pool worker the variables are limit_threads', not the user's
        user = _user_threads(os.environ if environ is None else environ)
        if user is not None:
            return min(user, available)
    if nnz < PARDISO_THREADS_FROM:
        return 1
    free = free_cores() if free is None else checks.integer("free", free, low=1)
    return min(available, free, share or available)


def limit_threads(n: int) -> None:
    """Run every native thread pool of this process (MKL's PARDISO, OpenMP, OpenBLAS) on at
    most ``n`` threads, for the rest of the process.

    For a worker process that shares the cores with others (a pool of ``jobs`` workers on
    ``jobs x n`` cores): two workers whose PARDISO each starts one OpenMP thread per core
    have four spinning threads on two cores.  The pools loaded already are set through
    ``threadpoolctl``; for those not loaded yet (MKL is loaded by the first PARDISO handle)
    the variables :data:`THREAD_VARIABLES` are set in the process's environment, which
    they read when they start.  Meant for a process of its own (a pool worker): it changes
    that process's environment.  ``n`` at most the machine's CPUs: more threads than cores
    only oversubscribe them, and a count beyond a C int crashes MKL's PARDISO."""
    n = checks.integer("threads", n, low=1, high=os.cpu_count() or 1)
    _state["share"] = n
    for var in THREAD_VARIABLES:
        os.environ[var] = str(n)
    threadpoolctl.ThreadpoolController().limit(limits=n)


# --- factorisations --------------------------------------------------------------------


class Factor:
    """A reusable solver for ``K x = b``; ``solve`` accepts (n,) or (n, m) right-hand sides.

    ``seconds`` is the time spent factorising, ``n_solves`` the solves made."""

    method = "none"

    def __init__(self, K):
        self.n = K.shape[0]
        self.seconds = 0.0
        self.n_solves = 0

    def solve(self, b):  # pragma: no cover - interface
        raise NotImplementedError

    def __call__(self, b):
        return self.solve(b)


@functools.lru_cache(maxsize=1)
def _mkl_rt() -> str | None:
    """Path of MKL's runtime library from the installed ``mkl`` distribution's file list
    (its wheel's record), or None (MKL installed otherwise: pypardiso searches itself).

    pypardiso's own search, when ``ctypes.util.find_library`` fails (it does in a venv),
    globs the whole environment recursively for every handle it makes: 0.2 s CPU each
    with a warm file cache, about 1 s cold."""
    try:
        files = importlib.metadata.distribution("mkl").files or []
    except importlib.metadata.PackageNotFoundError:
        return None
    for f in sorted(files, key=lambda f: len(str(f))):
        if f.name.startswith("libmkl_rt.so") or f.name in ("mkl_rt.dll", "mkl_rt.2.dll", "libmkl_rt.dylib"):
            path = f.locate()
            if path.exists():
                return str(path.resolve())
    return None


_MKL_ENV = threading.Lock()


def _pardiso_handle(mtype):
    """A new ``pypardiso.PyPardisoSolver``, told where MKL is (:func:`_mkl_rt`) through its
    ``PYPARDISO_MKL_RT`` variable, set only while the handle is made (under a lock) and
    restored after: the process's environment is left as it was.  A path the user set
    is kept."""
    import pypardiso

    path = _mkl_rt()
    if path is None or "PYPARDISO_MKL_RT" in os.environ:
        return pypardiso.PyPardisoSolver(mtype=mtype)
    with _MKL_ENV:
        os.environ["PYPARDISO_MKL_RT"] = path
        try:
            return pypardiso.PyPardisoSolver(mtype=mtype)
        finally:
            os.environ.pop("PYPARDISO_MKL_RT", None)


#: Idle PARDISO handles, per matrix type.  The first ``PyPardisoSolver`` of a process costs
#: more than factorising a 10^4-unknown system (MKL start-up), so handles are recycled
#: (memory freed) instead of re-created (:func:`_pardiso_handle`).  A pool of resources, not of results.
_PARDISO_POOL: dict[int, list] = {2: [], -2: [], 11: []}


class PardisoFactor(Factor):
    """MKL PARDISO on the upper triangle of a symmetric matrix.

    Parameters
    ----------
    K : (n, n) sparse, symmetric (or its upper triangle, with ``upper=True``).
    upper : bool
        ``K`` is already the upper triangle.
    ordering : {"auto", "md", "nd"}
        Minimum degree or nested dissection; ``"auto"``: minimum degree below
        :data:`PARDISO_ND_FROM` unknowns.
    definite : bool
        Positive definite (``mtype = 2``) or symmetric indefinite (``mtype = -2``).
    symmetric : bool
        False: a general real matrix (``mtype = 11``, the whole matrix is stored; Jacobians
        of slipping frictional contacts).
    reuse : bool
        The matrix will be refactorised many times on its pattern (:meth:`refactor`): the
        ``"auto"`` ordering turns to nested dissection from :data:`PARDISO_ND_REUSE_FROM`.
    """

    method = "pardiso"

    def __init__(self, K, upper=False, ordering="auto", definite=True, symmetric=True, reuse=False):
        super().__init__(K)
        checks.choice("ordering", ordering, ("auto", "md", "nd"))
        if ordering == "auto":
            ordering = "md" if K.shape[0] < (PARDISO_ND_REUSE_FROM if reuse else PARDISO_ND_FROM) else "nd"
        t = time.perf_counter()
        self.symmetric = bool(symmetric)
        self.mtype = (2 if definite else -2) if self.symmetric else 11
        self._A = self._stored(K, upper)
        pool = _PARDISO_POOL[self.mtype]
        self._solver = pool.pop() if pool else _pardiso_handle(self.mtype)
        _state["pardiso_started"] = True
        mkl = self._solver.libmkl
        #: this handle's threads, fixed for all its calls (:func:`pardiso_threads`)
        self.threads = pardiso_threads(self._A.nnz, int(mkl.MKL_Get_Max_Threads()))
        # non-default parameters; no built-in iterative refinement (callers refine when
        # needed), which makes back-substitutions several times faster.  Ordering: minimum
        # degree ("md") for moderate sizes -- its analysis is much cheaper than METIS nested
        # dissection -- and parallel nested dissection ("nd") from PARDISO_ND_FROM, as fast
        # there with less fill.  iparm[23] = 10 (two-level parallel factorisation) segfaults
        # once gmsh has run in the same process (gmsh's libgomp next to MKL's libiomp5): off
        self._solver.set_iparm(1, 1)
        self._solver.set_iparm(2, 3 if ordering == "nd" else 0)
        if not self.symmetric:
            # MKL's defaults for mtype 11, which iparm(1) = 1 would otherwise zero: pivot
            # perturbation 1e-13, scaling and weighted matching (the Newton iteration works
            # with the true residual, so a perturbed pivot only costs an iteration)
            self._solver.set_iparm(10, 13)
            self._solver.set_iparm(11, 1)
            self._solver.set_iparm(13, 1)
        elif not definite:
            # symmetric indefinite (saddle point): Bunch-Kaufman pivoting, small pivots
            # perturbed to 1e-8, symmetric scaling and weighted matching (MKL's advice for
            # saddle-point systems; callers refine against the residual)
            self._solver.set_iparm(10, 8)
            self._solver.set_iparm(11, 1)
            self._solver.set_iparm(13, 1)
            self._solver.set_iparm(21, 1)
        self.ordering = ordering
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
        once per pattern: pypardiso's own call converts them again on every call, which
        costs as much as a back-substitution."""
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
        with _quiet_after() if phase == 33 else contextlib.nullcontext(), _local_threads(p.libmkl, self.threads):
            p._mkl_pardiso(p.pt.ctypes.data_as(ctypes.POINTER(p._pt_type[0])), one, one,
                           ctypes.byref(ctypes.c_int32(p.mtype)), ctypes.byref(ctypes.c_int32(phase)),
                           ctypes.byref(ctypes.c_int32(A.shape[0])), A.data.ctypes.data_as(f64),
                           self._ia.ctypes.data_as(i32), self._ja.ctypes.data_as(i32),
                           p.perm.ctypes.data_as(i32),
                           ctypes.byref(ctypes.c_int32(1 if b.ndim == 1 else b.shape[1])),
                           p.iparm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(p.msglvl)),
                           b.ctypes.data_as(f64), x.ctypes.data_as(f64), ctypes.byref(err))
        if err.value != 0:
            if phase == 33:
                raise pypardiso.pardiso_wrapper.PyPardisoError(err.value)
            kind = "positive definite" if self.mtype == 2 else "non-singular"
            if self.mtype == 11:
                raise SingularStiffnessError(f"the Jacobian is singular (PARDISO error {err.value}): a mechanism")
            raise SingularStiffnessError(
                f"the stiffness is not {kind} (PARDISO error {err.value}): a floppy mode (a mechanism) "
                "remains, or the body is not held by its supports")
        return x

    def refactor(self, K, upper=False, same_pattern=False) -> bool:
        """Numerical refactorisation of a matrix with the same sparsity pattern, reusing
        the ordering and symbolic analysis; False if the pattern differs (nothing done).

        ``upper``: ``K`` is already the upper triangle (CSR, sorted indices), e.g. from a
        fixed-pattern assembly; ``same_pattern``: the caller guarantees the pattern (its
        index arrays are those of the factorised matrix)."""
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
            with _local_threads(self._solver.libmkl, self.threads):
                self._solver.free_memory(everything=True)
            _PARDISO_POOL[self.mtype].append(self._solver)
        except Exception:
            pass


class SpluFactor(Factor):
    """SuperLU, minimum degree on ``A^T + A``, diagonal pivots (symmetric mode)."""

    method = "splu"

    def __init__(self, K):
        super().__init__(K)
        t = time.perf_counter()
        try:
            self._lu = spla.splu(sp.csc_matrix(K), permc_spec="MMD_AT_PLUS_A",
                                 diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
        except RuntimeError as err:
            raise SingularStiffnessError(
                f"the stiffness is singular ({err}): a floppy mode (a mechanism) remains, or the body "
                "is not held by its supports") from None
        self.seconds = time.perf_counter() - t

    def refactor(self, K) -> bool:
        self.__init__(K)
        return True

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
    ``method="pardiso"`` (and "auto" from the ``"general"`` threshold of
    :data:`AUTO_PARDISO_FROM`), else :class:`GeneralFactor` (SuperLU)."""
    checks.choice("solver", method, ("auto", "pardiso", "splu"))
    K = sp.csr_matrix(K)
    if K.shape[0] and np.any(np.diff(K.indptr) == 0):
        raise SingularStiffnessError("the Jacobian has an empty row: a degree of freedom no contact holds")
    if resolve(method, K.shape[0], use="general") == "pardiso":
        return PardisoFactor(K, symmetric=False, reuse=True)
    return GeneralFactor(K)


class SpsolveFactor(Factor):
    """No reuse: every solve refactorises (the plain scipy reference)."""

    method = "spsolve"

    def __init__(self, K):
        super().__init__(K)
        self._K = sp.csc_matrix(K)

    def solve(self, b):
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("error", spla.MatrixRankWarning)
            try:
                x = spla.spsolve(self._K, np.asarray(b, dtype=np.float64))
            except spla.MatrixRankWarning:
                raise SingularStiffnessError(
                    "the stiffness is exactly singular (spsolve): a floppy mode (a mechanism) remains, or "
                    "the body is not held by its supports") from None
        self.seconds += time.perf_counter() - t
        self.n_solves += 1
        return x


class AmgFactor(Factor):
    """Smoothed-aggregation AMG (pyamg) as the preconditioner of conjugate gradients.

    Parameters
    ----------
    K : (n, n) sparse, symmetric positive definite, or a one-element list holding it (the
        list is emptied: the hierarchy then holds the only reference to the fine matrix).
        A BSR matrix of blocks ``blocksize`` is used as it is.
    near_null : (n, m) array, optional
        Near-null space (a network: its rigid-body modes in the dof ordering of ``K``).
        Default: constants (right for scalar problems only; on an elastic system AMG then
        needs many times the iterations).
    rtol : float
        Stopping test of every solve, ``|b - K x| <= rtol |b|`` (2-norm).
    blocksize : int
        Dofs per node (2: aggregate nodes, not single dofs).
    maxiter : int
        Conjugate-gradient iterations allowed per solve; :class:`AmgConvergenceError` if
        the tolerance is not reached within them (never a silently inaccurate answer).
    extra_candidates : int, optional
        Relaxed near-null candidates appended to ``near_null`` (default
        :data:`EXTRA_CANDIDATES`).
    deflate : bool, optional
        Deflate the local near-mechanisms of a node-blocked matrix (:func:`soft_modes`)
        around the V-cycle (default: :data:`DEFLATE` when ``blocksize > 1``).

    Soft local modes.  A diluted, disordered network holds near-mechanisms: a few
    particles on nearly aligned bonds (typically a particle with two bonds next to one with
    three) whose joint motion costs 1e-6 .. 1e-3 of an ordinary local deformation.  Neither
    the node-block smoother (it moves one particle at a time) nor the rigid-body coarse
    space represents it, so the preconditioned operator keeps one isolated eigenvalue that
    small per near-mechanism, and CG pays about 5-15 iterations for each; their number
    grows with the network (extreme values of the disorder), the iterations with it.  Found
    locally (clusters of weakly coupled nodes, their Dirichlet eigenmodes) at a cost far
    below one V-cycle, they are removed exactly by the balancing (BNN) preconditioner
    ``P = (I - Q K) M (I - K Q) + Q``, ``Q = W (W^T K W)^{-1} W^T`` (``W``: the modes, one
    sparse column each, ``M``: the V-cycle): symmetric positive definite, as CG needs, and
    the modes' eigenvalues become 1.  ``benchmarks/amg_spectrum.py`` measures the
    preconditioned spectrum (Ritz values from the CG coefficients) and the iterations with
    and without.

    Choices (measured on triangular lattices, K1/K2 = 1e-4 .. 1e4): strength of connection
    ``symmetric`` with ``theta = 0`` (every coupling): a positive theta drops whole 2x2
    blocks -- at K1 = K2 it stops coarsening, at strong anisotropy it builds much denser
    coarse levels.  The smoother is block Gauss-Seidel, a forward sweep before the coarse
    correction and the backward sweep after it: the V-cycle is then a symmetric positive
    definite preconditioner, as CG needs, at half the smoothing work of symmetric sweeps
    on both sides.  Chebyshev smoothing is cheaper per cycle but fails at K1/K2 = 1e4.
    pyamg builds the hierarchy; on a node-blocked one the cycle runs compiled
    (:mod:`core.vcycle`, :attr:`CYCLE`: the same cycle to round-off at a fraction of the
    work; ``benchmarks/amg_spectrum.py --variants pyamgcycle default`` measures both).
    """

    method = "amg"
    STRENGTH = ("symmetric", {"theta": 0.0})
    PRESMOOTHER = ("block_gauss_seidel", {"sweep": "forward", "iterations": 1})
    POSTSMOOTHER = ("block_gauss_seidel", {"sweep": "backward", "iterations": 1})
    #: CG restarts when its recursive residual met rtol but the true residual did not
    MAX_RESTARTS = 3
    #: The near-null space is given exactly (a network's rigid-body modes): pyamg's default
    #: smoothing of the candidates on every level is not needed, and was most of the set-up
    #: time (``benchmarks/micro_scaling.py``); the coarsest level is factorised sparse
    #: (pyamg's default dense pseudo-inverse costs an SVD of the coarsest matrix).
    IMPROVE_CANDIDATES = None
    COARSE_SOLVER = "splu"
    #: the hierarchy ends at MAX_COARSE unknowns or MAX_LEVELS levels, whichever comes first.
    #: Each level beyond the third adds a few CG iterations whatever the size (perfect lattices:
    #: 3 / 4 / 5 levels, 16-17 / 20-23 / 25 iterations at 1e4-4e4 particles; 34 with 5 levels
    #: against 23-24 with 4 at 1e6-3e6, ``benchmarks/amg_spectrum.py``); at 4 the coarsest
    #: level keeps about N / 1000 unknowns (1e4-2e4 at 1e7 particles), which SuperLU solves
    #: at a small fraction of a fine-level sweep.
    MAX_COARSE = 500
    MAX_LEVELS = 4

    #: Extra near-null candidates: seeded random vectors relaxed by ``CANDIDATE_SWEEPS``
    #: symmetric block Gauss-Seidel sweeps on ``K x = 0`` (adaptive smoothed aggregation):
    #: what relaxation cannot reduce, i.e. the soft local modes of a disordered network
    #: that the rigid-body modes miss, becomes interpolable (``benchmarks/micro_scaling.py``).
    EXTRA_CANDIDATES = 0
    CANDIDATE_SWEEPS = 4
    #: Deflate the local near-mechanisms (:func:`soft_modes`) of node-blocked matrices
    DEFLATE = True
    #: The V-cycle: ``"compiled"`` (:mod:`core.vcycle`, on hierarchies it supports: node
    #: blocks of 2 with up to 3 near-null vectors) or ``"pyamg"`` (pyamg's own, everywhere)
    CYCLE = "compiled"
    #: The set-up of node-blocked matrices: ``"lanczos"`` (:func:`core.vcycle.smoothed_aggregation`:
    #: pyamg's steps, the smoothing's spectral radius by a seeded Lanczos run) or ``"pyamg"``
    #: (``pyamg.smoothed_aggregation_solver``, whose Arnoldi estimate starts from numpy's
    #: global random state)
    SETUP = "lanczos"

    def __init__(self, K, near_null=None, rtol=1e-10, blocksize=1, maxiter=2000, extra_candidates=None,
                 deflate=None):
        holder = K if isinstance(K, list) else None
        K = holder[-1] if holder else K
        super().__init__(K)
        import pyamg

        # a class attribute set by hand (README): a misspelt value would silently run the other path
        checks.choice("AmgFactor.CYCLE", self.CYCLE, CYCLES)
        checks.choice("AmgFactor.SETUP", self.SETUP, SETUPS)
        t = time.perf_counter()
        self.rtol = checks.positive("rtol", rtol)
        self.maxiter = checks.integer("maxiter", maxiter, low=1)
        B = near_null if near_null is not None else np.ones((self.n, 1))
        # the hierarchy keeps the fine matrix: no second copy is kept here.  A caller may
        # hand the matrix over in a one-element list, which is emptied (so that the only
        # reference left is the hierarchy's: half the peak memory of a 10^7-particle set-up)
        if holder:
            holder.pop()
        if blocksize > 1 and sp.isspmatrix_bsr(K) and K.blocksize == (blocksize, blocksize):
            A = K
        else:
            K = sp.csr_matrix(K)
            A = K.tobsr(blocksize=(blocksize, blocksize)) if blocksize > 1 else K
        del K
        B = np.asarray(B, dtype=np.float64)
        extra = self.EXTRA_CANDIDATES if extra_candidates is None else extra_candidates
        self.extra_candidates = checks.integer("extra_candidates", extra, low=0)
        if self.extra_candidates:
            B = np.hstack([B, _relaxed_candidates(A, self.extra_candidates, self.CANDIDATE_SWEEPS, blocksize)])
        deflate = (self.DEFLATE and blocksize > 1) if deflate is None else checks.boolean("deflate", deflate)
        if deflate and blocksize < 2:
            raise ValueError("deflate=True needs a node-blocked matrix (blocksize >= 2): the soft modes are "
                             "clusters of weakly coupled nodes")
        if (self.SETUP == "lanczos" and blocksize > 1 and self.STRENGTH == ("symmetric", {"theta": 0.0})
                and self.IMPROVE_CANDIDATES is None):
            # pyamg's set-up from its parts, the spectral radius of the prolongation smoothing
            # by a seeded Lanczos run (core.vcycle.smoothed_aggregation)
            self._ml = vcycle.smoothed_aggregation(
                A, B, max_levels=self.MAX_LEVELS, max_coarse=self.MAX_COARSE, presmoother=self.PRESMOOTHER,
                postsmoother=self.POSTSMOOTHER, coarse_solver=self.COARSE_SOLVER)
        else:
            self._ml = pyamg.smoothed_aggregation_solver(
                A, B=B, symmetry="symmetric", strength=self.STRENGTH,
                presmoother=self.PRESMOOTHER, postsmoother=self.POSTSMOOTHER, max_coarse=self.MAX_COARSE,
                max_levels=self.MAX_LEVELS, improve_candidates=self.IMPROVE_CANDIDATES,
                coarse_solver=self.COARSE_SOLVER)
        # the compiled cycle (core.vcycle) where the hierarchy is node-blocked: pyamg's to
        # round-off at a third of the work; pyamg's own cycle elsewhere

        compiled = self.CYCLE == "compiled" and vcycle.supported(self._ml)
        self.cycle = "compiled" if compiled else "pyamg"
        cycle = vcycle.VCycle(self._ml) if compiled else self._ml.aspreconditioner(cycle="V")
        A0 = self._ml.levels[0].A
        self._A = (vcycle.BsrOperator(A0) if compiled else A0)
        #: the local near-mechanisms deflated: (n, k) sparse, one column each
        self.soft_modes = soft_modes(A, blocksize)[0] if deflate else None
        if self.soft_modes is not None and self.soft_modes.shape[1]:
            self._M = spla.LinearOperator(A.shape, matvec=_Balancing(A, self.soft_modes, cycle), dtype=np.float64)
        else:
            self._M = cycle
        self.seconds = time.perf_counter() - t
        self.iterations = []

    @property
    def preconditioner(self) -> spla.LinearOperator:
        """The symmetric positive definite preconditioner CG runs with (``r -> z``): the
        V-cycle, deflated when soft modes were found."""
        return spla.aslinearoperator(self._M)

    @property
    def n_soft_modes(self) -> int:
        """Local near-mechanisms deflated (0 without deflation)."""
        return 0 if self.soft_modes is None else int(self.soft_modes.shape[1])

    def solve(self, b):
        import pyamg.krylov

        b = np.asarray(b, dtype=np.float64)
        if b.ndim == 2:
            return np.column_stack([self.solve(b[:, i]) for i in range(b.shape[1])])
        A = self._A
        goal = self.rtol * np.linalg.norm(b)
        x, its, restarts = None, 0, 0
        # CG stops on its recursively updated residual, which drifts from the true one
        # near round-off: the true residual is checked, and CG restarted from x (a few times)
        while True:
            res = []
            x, _ = pyamg.krylov.cg(A, b, x0=x, tol=self.rtol, maxiter=self.maxiter - its, M=self._M, residuals=res)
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


def _relaxed_candidates(A, k, sweeps, blocksize, seed=12345):
    """(n, k) seeded random vectors after ``sweeps`` symmetric block Gauss-Seidel sweeps on
    ``A x = 0``, each scaled to a largest entry of 1: the error relaxation leaves."""
    from pyamg.relaxation.relaxation import block_gauss_seidel, gauss_seidel

    rng = np.random.default_rng(seed)
    X = rng.standard_normal((A.shape[0], k))
    zero = np.zeros(A.shape[0])
    for j in range(k):
        x = np.ascontiguousarray(X[:, j])
        if blocksize > 1:
            block_gauss_seidel(A, x, zero, iterations=sweeps, sweep="symmetric", blocksize=blocksize)
        else:
            gauss_seidel(A, x, zero, iterations=sweeps, sweep="symmetric")
        X[:, j] = x / (np.abs(x).max() or 1.0)
    return X


#: :func:`soft_modes`: a node is weakly coupled with at most this many neighbours (a plane
#: central-force network: a particle with two or three bonds), clusters of at most
#: SOFT_MAX_CLUSTER such nodes are analysed, and a cluster mode is soft when its energy,
#: scaled by the node blocks (``D^{-1/2} K_cc D^{-1/2}``), is below SOFT_THRESHOLD
SOFT_MAX_NEIGHBOURS = 4
SOFT_MAX_CLUSTER = 16
SOFT_THRESHOLD = 1e-2


def cg_ritz_values(K, M, b, tol=1e-10, maxiter=3000) -> np.ndarray:
    """Ritz values of the preconditioned operator ``M K`` from a preconditioned CG run on
    ``K x = b``: ascending (k,), k the iterations taken.

    CG's step lengths ``alpha_j`` and ratios ``beta_j`` are the Lanczos tridiagonal matrix
    of ``M K`` in disguise (Saad, *Iterative Methods for Sparse Linear Systems*, 6.7.3):
    diagonal ``1/alpha_0``, ``1/alpha_j + beta_{j-1}/alpha_{j-1}``, off-diagonal
    ``sqrt(beta_j)/alpha_j``.  Its extreme eigenvalues converge first, so a few isolated small
    eigenvalues (near-mechanisms the preconditioner misses) show at the bottom long before CG
    converges.  ``K`` and ``M`` act by ``@`` (matrices or linear operators); ``M`` must be
    symmetric positive definite (e.g. :attr:`AmgFactor.preconditioner`).  A diagnostic, run as
    a plain CG: for solving use :func:`factorize`.
    """
    r = np.array(b, dtype=np.float64)
    z = M @ r
    p, rz, al, be = z.copy(), r @ z, [], []
    goal = tol * np.linalg.norm(r)
    while np.linalg.norm(r) > goal and len(al) < maxiter:
        q = K @ p
        al.append(rz / (p @ q))
        r -= al[-1] * q
        z = M @ r
        be.append((r @ z) / rz)
        rz = r @ z
        p = z + be[-1] * p
    al, be = np.array(al), np.array(be[:-1])
    d = 1 / al
    d[1:] += be / al[:-1]
    return scipy.linalg.eigh_tridiagonal(d, np.sqrt(be) / al[:-1], eigvals_only=True)


def soft_modes(K, blocksize=2, *, max_neighbours=None, max_cluster=None, threshold=None):
    """The local near-mechanisms of a node-blocked symmetric positive definite matrix.

    Nodes coupled to at most ``max_neighbours`` others are weakly coupled; each connected
    cluster of 2 .. ``max_cluster`` of them is cut out with the rest of the matrix held
    (its Dirichlet block ``K_cc``), and every eigenmode of ``D^{-1/2} K_cc D^{-1/2}``
    (``D``: the node blocks of ``K_cc``) with eigenvalue below ``threshold`` is a soft
    mode.  A single node is left out: a node-block smoother solves it exactly.

    Parameters
    ----------
    K : (n, n) sparse, symmetric positive definite (BSR of blocks ``blocksize`` is used as it is)
    blocksize : int
        Unknowns per node, >= 2.
    max_neighbours, max_cluster, threshold
        Default :data:`SOFT_MAX_NEIGHBOURS`, :data:`SOFT_MAX_CLUSTER`, :data:`SOFT_THRESHOLD`.

    Returns
    -------
    W : (n, k) CSR
        One column per soft mode, supported on its cluster's unknowns (largest entry 1).
        Columns of different clusters share no node and no coupling (``W^T K W`` is
        diagonal).
    energies : (k,) float
        The scaled eigenvalues, dimensionless, in (0, ``threshold``).
    """
    bs = checks.integer("blocksize", blocksize, low=2)
    zmax = checks.integer("max_neighbours", SOFT_MAX_NEIGHBOURS if max_neighbours is None else max_neighbours, low=1)
    smax = checks.integer("max_cluster", SOFT_MAX_CLUSTER if max_cluster is None else max_cluster, low=2, high=64)
    tau = checks.positive("threshold", SOFT_THRESHOLD if threshold is None else threshold)
    if not (sp.isspmatrix_bsr(K) and K.blocksize == (bs, bs)):
        K = sp.bsr_matrix(sp.csr_matrix(K), blocksize=(bs, bs))
    K.sort_indices()
    n = K.shape[0] // bs
    ip, ix = K.indptr, K.indices
    z = np.diff(ip) - 1  # couplings of each node: a positive definite matrix stores every diagonal block
    weak = np.flatnonzero((z >= 1) & (z <= zmax))
    empty = sp.csr_matrix((K.shape[0], 0))
    if len(weak) < 2:
        return empty, np.zeros(0)
    # couplings between weak nodes, from their (short) block rows only
    slots = ip[weak][:, None] + np.arange(zmax + 1)
    valid = slots < ip[weak + 1][:, None]
    nb = np.where(valid, ix[np.minimum(slots, len(ix) - 1)], -1)
    local = np.full(n, -1)
    local[weak] = np.arange(len(weak))
    li = np.broadcast_to(np.arange(len(weak))[:, None], nb.shape)
    lj = np.where(nb >= 0, local[np.maximum(nb, 0)], -1)
    keep = (lj >= 0) & (lj != li)
    G = sp.csr_matrix((np.ones(int(keep.sum()), np.int8), (li[keep], lj[keep])), shape=(len(weak), len(weak)))
    nc, lab = connected_components(G, directed=False)
    size = np.bincount(lab, minlength=nc)
    order = np.argsort(lab, kind="stable")
    start = np.concatenate([[0], np.cumsum(size)[:-1]])
    rows, cols, vals, energies = [], [], [], []
    k = 0
    for s in range(2, smax + 1):  # one batch per cluster size
        cl = np.flatnonzero(size == s)
        if not len(cl):
            continue
        nodes = weak[order[start[cl][:, None] + np.arange(s)]]  # (c, s)
        # the Dirichlet blocks: block (a, b) of K_cc from node a's row, 0 where not coupled
        a = np.repeat(nodes, s, axis=1)  # (c, s*s) row node
        bnode = np.tile(nodes, (1, s))  # column node
        sl = ip[a][..., None] + np.arange(zmax + 1)
        hit = (sl < ip[a + 1][..., None]) & (ix[np.minimum(sl, len(ix) - 1)] == bnode[..., None])
        pos = np.where(hit.any(axis=-1), np.argmax(hit, axis=-1) + ip[a], -1)
        blocks = np.where((pos >= 0)[..., None, None], K.data[np.maximum(pos, 0)], 0.0)  # (c, s*s, bs, bs)
        Kcc = blocks.reshape(len(cl), s, s, bs, bs).transpose(0, 1, 3, 2, 4).reshape(len(cl), s * bs, s * bs)
        d = np.sqrt(np.einsum("cii->ci", Kcc))
        w, U = np.linalg.eigh(Kcc / d[:, :, None] / d[:, None, :])
        c, j = np.nonzero(w < tau)
        if not len(c):
            continue
        u = U[c, :, j] / d[c]  # (m, s*bs): the modes in the cluster's unknowns
        u /= np.abs(u).max(axis=1, keepdims=True)
        dof = (bs * nodes[c][:, :, None] + np.arange(bs)).reshape(len(c), s * bs)
        rows.append(dof.ravel())
        cols.append(np.repeat(np.arange(k, k + len(c)), s * bs))
        vals.append(u.ravel())
        energies.append(w[c, j])
        k += len(c)
    if not k:
        return empty, np.zeros(0)
    W = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(K.shape[0], k))
    return W, np.concatenate(energies)


class _Balancing:
    """``r -> (I - Q K) M (I - K Q) r + Q r`` with ``Q = W E^{-1} W^T``, ``E = W^T K W``
    (diagonal: the columns of ``W`` share no coupling), on the rows that ``W`` and ``K W``
    touch only: one copy of ``r`` and one application of ``M`` per call."""

    def __init__(self, K, W, M):
        KW = sp.csr_matrix(K @ W)
        e = np.asarray(W.multiply(KW).sum(axis=0)).ravel()
        if not np.all(e > 0):
            raise SingularStiffnessError("a soft mode has no positive energy: the matrix is not positive definite")
        self.e, self.M = e, M
        self.rw = np.flatnonzero(np.diff(W.indptr))
        self.rk = np.flatnonzero(np.diff(KW.indptr))
        self.W, self.KW = W[self.rw], KW[self.rk]
        self.Wt, self.KWt = self.W.T.tocsr(), self.KW.T.tocsr()

    def __call__(self, r):
        r = np.ravel(r)
        a = (self.Wt @ r[self.rw]) / self.e
        r1 = r.copy()
        r1[self.rk] -= self.KW @ a
        y = np.array(self.M @ r1, dtype=np.float64).ravel()
        y[self.rw] += self.W @ (a - (self.KWt @ y[self.rk]) / self.e)
        return y


class EmbeddedFactor:
    """Solve a reduced system ``K_ff x = b`` through a solver of the full, node-blocked
    system in which every held dof is decoupled (identity row and column, :func:`embed`):
    AMG then aggregates whole nodes (2x2 blocks) instead of single dofs."""

    def __init__(self, inner, free_idx, n_full):
        self.inner, self.free_idx, self.n_full = inner, free_idx, n_full
        self.method, self.seconds = inner.method, inner.seconds

    @property
    def iterations(self):
        return self.inner.iterations

    @property
    def n_solves(self):
        return self.inner.n_solves

    @property
    def n_soft_modes(self):
        return getattr(self.inner, "n_soft_modes", 0)

    def solve(self, b):
        b = np.asarray(b, dtype=np.float64)
        full = np.zeros((self.n_full,) + b.shape[1:])
        full[self.free_idx] = b
        return self.inner.solve(full)[self.free_idx]

    __call__ = solve


def embed(K_ff, free_idx, n_full):
    """The full ``n_full`` matrix with ``K_ff`` on ``free_idx`` and a scaled identity elsewhere."""
    K = sp.coo_matrix(K_ff)
    held = np.setdiff1d(np.arange(n_full), free_idx)
    rows = np.concatenate([free_idx[K.row], held])
    cols = np.concatenate([free_idx[K.col], held])
    scale = K.diagonal().mean() if K.nnz else 1.0
    data = np.concatenate([K.data, np.full(len(held), scale)])
    return sp.csr_matrix((data, (rows, cols)), shape=(n_full, n_full))


def factorize(K, method="auto", *, use="network", definite=True, near_null=None, rtol=1e-10,
              blocksize=1) -> Factor:
    """Factorise (or precondition) the symmetric matrix ``K`` with ``method``.

    Parameters
    ----------
    K : (n, n) sparse, symmetric.
    method, use, definite
        See :func:`resolve`.
    near_null : (n, m) array, optional
        Near-null space for ``"amg"``.
    rtol : float
        Conjugate-gradient tolerance of ``"amg"``.
    blocksize : int
        Dofs per node for ``"amg"``.

    Raises
    ------
    SingularStiffnessError
        An empty row, or a factorisation that finds the matrix singular.
    """
    K = sp.csr_matrix(K)
    method = resolve(method, K.shape[0], use=use, definite=definite)
    if K.shape[0] and np.any(np.diff(K.indptr) == 0):
        raise SingularStiffnessError("the stiffness has an empty row: a degree of freedom nothing holds")
    if method == "pardiso":
        return PardisoFactor(K, definite=definite, reuse=use == "one_sided")
    if method == "splu":
        return SpluFactor(K)
    if method == "spsolve":
        return SpsolveFactor(K)
    return AmgFactor(K, near_null=near_null, rtol=rtol, blocksize=blocksize)


def solve(K, b, method="auto", *, use="fe", definite=True, rtol=1e-12) -> tuple[np.ndarray, str]:
    """Solve ``K x = b`` once, checked: ``(x, the method used)``.

    A direct solve must reach the relative residual :data:`RESIDUAL`; SuperLU (diagonal
    pivots, which an indefinite system may not tolerate) is refined twice and, if still
    short, replaced by threshold-pivoting ``spsolve`` (reported as ``"splu->spsolve"``).

    Raises
    ------
    SingularStiffnessError
        A singular matrix, or a solve with non-finite values.
    """
    K = sp.csr_matrix(K, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    F = factorize(K, method, use=use, definite=definite, rtol=rtol)
    name = F.method
    x = F.solve(b)
    if name in ("splu", "pardiso"):
        bnorm = np.linalg.norm(b) or 1.0
        for _ in range(2):
            r = b - K @ x
            if np.linalg.norm(r) <= RESIDUAL * bnorm:
                break
            x = x + F.solve(r)
        if name == "splu" and (not np.all(np.isfinite(x)) or np.linalg.norm(b - K @ x) > RESIDUAL * bnorm):
            x = spla.spsolve(K.tocsc(), b)
            name = "splu->spsolve"
    if not np.all(np.isfinite(x)):
        raise SingularStiffnessError(f"the {name} solve returned non-finite values: the system is singular")
    return x, name


#: most refinement steps (back-substitutions on the exact residual) of :func:`solve_deflated`
MAX_REFINE = 4


class _AnchoredFactor:
    """Solves with ``K`` less one row and column per mode of ``N`` (the unknowns where the modes
    are most independent, by pivoted QR of ``N^T``), those unknowns returned as zero."""

    def __init__(self, K, N, factor):
        m = N.shape[1]
        _, _, piv = scipy.linalg.qr(N.T, mode="economic", pivoting=True)
        self.keep = np.setdiff1d(np.arange(K.shape[0]), piv[:m])
        self.n = K.shape[0]
        self.inner = factor(K[self.keep][:, self.keep])
        self.method = f"{self.inner.method} (anchored)"

    def solve(self, b):
        x = np.zeros(self.n)
        x[self.keep] = self.inner.solve(np.asarray(b)[self.keep])
        return x


@dataclasses.dataclass
class DeflatedSolve:
    """The answer of :func:`solve_deflated`: ``x = N a + y``, kept apart.

    Attributes
    ----------
    a : (m,) float
        Amplitudes of the near-null modes ``N``.
    y : (n,) float
        The rest, ``K``-orthogonal to ``N`` (``(K N)^T y = 0``).
    method : str
        The factorisation used (``"splu->spsolve"`` when SuperLU's diagonal pivots missed
        the residual and threshold pivoting took over).
    residual : float
        ``|b - K N a - K y| / |b|`` (2-norms), computed with the exact ``K N``.
    refinements : int
        Back-substitutions after the first.
    """

    a: np.ndarray
    y: np.ndarray
    method: str
    residual: float
    refinements: int


def solve_deflated(K, b, N=None, KN=None, method="auto", *, use="fe", definite=True, rtol=RESIDUAL,
                   max_refine=MAX_REFINE, amg_rtol=1e-12) -> DeflatedSolve:
    """Solve ``K x = b`` when ``K`` has near-null modes ``N`` whose product ``K N`` is known exactly.

    A stiff body on a much softer support (a slab on soft springs or on a soft layer) has a
    stiffness ``K = K_stiff + K_soft`` whose near-rigid-body modes ``N`` (``K_stiff N = 0``)
    have energies ``eps`` times the others: ``K`` is then ill-conditioned by ``1/eps`` and
    ``x`` holds a rigid motion ``1/eps`` times its deformation.  Stored as one vector, the
    deformation drowns in round-off (its strain, ``K_stiff x``, is a difference of numbers
    ``1/eps`` times larger).  Here the two parts stay apart, ``x = N a + y``:

    - ``a = G^{-1} N^T b`` with ``G = N^T K N`` (from ``K N = K_soft N``: no cancellation);
    - ``y`` solves ``K y = b - (K N) a`` (a load the modes balance, ``N^T (b - K N a) = 0``,
      so ``y`` is of the size of the deformation), with the factorisation of ``K``, each
      correction ``K``-projected off ``N`` (``d - N G^{-1} (K N)^T d``: the factorisation's
      error lies mostly along ``N``, and the projection removes it exactly), then refined
      on the exact residual ``b - (K N) a - K y`` until it is below ``rtol |b|``.

    With no modes (``N`` None or of zero columns) this is a direct solve refined on its
    residual.

    Parameters
    ----------
    K : (n, n) sparse, symmetric.
    b : (n,) float
    N : (n, m) float, optional
        Near-null modes (linearly independent).
    KN : (n, m) float, optional
        ``K @ N`` computed without cancellation (given with ``N``).
    method, use, definite
        As :func:`factorize`.
    rtol : float
        Relative residual to reach (2-norm).
    max_refine : int
        Refinement steps allowed; if the residual is still above ``rtol`` after them (and,
        for SuperLU, after switching to threshold-pivoting ``spsolve``), the best ``y`` is
        returned with its ``residual``: the caller decides (a solve that checks itself).

    Raises
    ------
    SingularStiffnessError
        A singular matrix, a singular ``G`` (the supports hold no mode), or non-finite values.
    """
    K = sp.csr_matrix(K, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    n = K.shape[0]
    if N is None or np.shape(N)[1] == 0:
        N, KN = np.zeros((n, 0)), np.zeros((n, 0))
    N, KN = np.asarray(N, dtype=np.float64), np.asarray(KN, dtype=np.float64)
    if N.shape != (n, N.shape[1]) or KN.shape != N.shape:
        raise ValueError(f"N and KN must both have shape ({n}, m), got {N.shape} and {KN.shape}")
    bnorm = np.linalg.norm(b) or 1.0
    m = N.shape[1]
    if m:
        G = N.T @ KN
        G = 0.5 * (G + G.T)
        w = np.linalg.eigvalsh(G)
        if not w[0] > 1e-14 * w[-1]:
            raise SingularStiffnessError(
                "a rigid-body mode of the stiff part is held by nothing (its energy in the soft part is zero): "
                "the body is not held by its supports")
        a = np.linalg.solve(G, N.T @ b)
        b1 = b - KN @ a
    else:
        a, b1 = np.zeros(0), b

    def project(d):
        return d - N @ np.linalg.solve(G, KN.T @ d) if m else d

    try:
        F = factorize(K, method, use=use, definite=definite, rtol=amg_rtol)
        y = project(F.solve(b1))
        if m and not np.all(np.isfinite(y)):
            raise SingularStiffnessError("non-finite values")
    except SingularStiffnessError:
        if not m:
            raise
        # a factorisation can meet a non-positive or zero pivot where a mode's energy is below
        # round-off of the others (soft supports 1e-15 times the body's stiffness or less):
        # factorise instead with one unknown per mode held (the body anchored, well
        # conditioned); its error is along the modes, which the projection removes, up to
        # O(energy ratio), which the refinement on the exact residual takes out
        F = _AnchoredFactor(K, N, lambda A: factorize(A, method, use=use, definite=definite, rtol=amg_rtol))
        y = project(F.solve(b1))
    name = F.method
    r = b1 - K @ y
    res = np.linalg.norm(r) / bnorm
    steps = 0
    while True:
        while res > rtol and steps < max_refine and np.isfinite(res):
            y_new = y + project(F.solve(r))
            r_new = b1 - K @ y_new
            res_new = np.linalg.norm(r_new) / bnorm
            steps += 1
            if not res_new < res:  # refinement stalls: keep the better one
                break
            y, r, res = y_new, r_new, res_new
        if res <= rtol or name != "splu":
            break
        # SuperLU's diagonal pivots may not suit an indefinite system: threshold pivoting
        F, name = SpsolveFactor(K), "splu->spsolve"
        y = project(F.solve(b1))
        r = b1 - K @ y
        res = np.linalg.norm(r) / bnorm
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(a))):
        raise SingularStiffnessError(f"the {name} solve returned non-finite values: the system is singular")
    return DeflatedSolve(a=a, y=y, method=name, residual=float(res), refinements=steps)
