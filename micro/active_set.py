"""One-sided springs (no tension): an active-set solve.

A one-sided spring is *closed* and acts as a linear spring while compressed
(extension ``e <= 0``); it is *open* and carries nothing when its ends separate
(``e > 0``).  The static solution minimises the convex, piecewise quadratic energy

    E(u) = sum_b k_b/2 min(e_b, 0)**2 + u.S.u/2 - f.u ,    e = C u,

and is characterised by complementarity: closed bonds have ``t_b = k_b e_b <= 0``,
open bonds have a gap ``e_b >= 0``.

Method: regularised semismooth Newton (a primal active-set method) on the true energy.
At the iterate ``u`` with out-of-balance force ``r = f - C^T (k min(e, 0)) - S u`` and
the set ``A`` of closed bonds, the step solves

    (C^T diag(k_A + gamma k_open) C + S) d = r ,     gamma = theta |r| / |f| ,

followed by an exact line search on ``E`` (``E`` is piecewise quadratic along a line,
its derivative piecewise linear: safeguarded Newton on it finds the minimiser exactly,
visiting only the bonds that cross ``e = 0`` on the step), so the energy decreases
monotonically.  A closed bond in tension then opens, an open bond that overlaps closes
(with a hysteresis of ``1e-10`` of the load's extension scale), and the iteration stops
when the set no longer changes and ``|r| <= rtol |f|`` (``1e-12``): the balance is then
exact on the final set, open bonds carrying nothing.

Why the regularisation.  Opening every bond in tension at once (the first step from the
all-closed solution) leaves large regions without horizontal springs: near-mechanisms,
along which the plain Newton step is huge and the line search cuts it to a few percent
for many iterations.  Keeping a fraction ``gamma`` of the open bonds' stiffness in the
Newton matrix (a Levenberg-Marquardt-type regularisation) bounds the step; ``gamma``
follows the residual down (``theta = REGULARISATION``), and below ``10 EPS_OPEN`` it is
``EPS_OPEN``, which only keeps the matrix non-singular, so the final steps are plain
Newton steps (fast local convergence).  The first solve, all bonds closed, only picks
the first set (its bonds in tension); the iteration then restarts from ``u = 0``, where
the residual, and so ``gamma``, is largest.  Its iterations and its cost relative to a
harmonic solve of the same network are measured by ``benchmarks/micro.py --only one_sided``
(results in ``benchmarks/results/micro.txt``).

What is refused.  A consistent set whose closed bonds form a mechanism (no gravity
pre-stress: the forces balance, the displacement is arbitrary) is found by two steps of
inverse iteration on the last factorisation (:func:`_check_stable`) and raises
:class:`~core.linsolve.SingularStiffnessError`; a load that drives a mechanism (the
energy, convex, keeps falling: ``walls="free"`` under gravity) raises
:class:`ActiveSetConvergenceError` as soon as a full Newton step on an unchanged set
leaves the residual where it was, or the energy has fallen 1e8 times below the
all-closed one.

Cost.  Every iteration is one numerical refactorisation and one back-substitution:

- *fixed pattern*: since open bonds keep ``gamma k``, every matrix has the pattern of
  the all-closed stiffness.  Its values are assembled by one sparse matrix-vector
  product ``K.data = M k_A`` (``M`` maps bond stiffnesses to matrix entries, built
  once), never by a sparse matrix product (which drops entries that cancel and so
  changes the pattern).  PARDISO then repeats only its numerical phase on the upper
  triangle: the ordering and symbolic analysis (half or more of a factorisation)
  are done once.  For this reason ``solver="auto"`` uses PARDISO, when installed, for
  one-sided solves from far smaller sizes than for one solve (``use="one_sided"`` in
  :data:`core.linsolve.AUTO_PARDISO_FROM`).
- *warm start*: each step solves for the correction from the current iterate, so a
  step on an unchanged set (the last ones) is a back-substitution on the factorisation
  already made.  Reusing a factorisation across *changed* sets (conjugate gradients
  preconditioned by it, or a Woodbury update) was measured and dropped: each changed bond
  is a rank-one change that costs about one back-substitution, the sets change by
  hundreds of bonds per step, and a refactorisation costs fewer back-substitutions than
  that in all but the last steps (``benchmarks/micro.py --only one_sided_bound`` prints
  the costs and the floor such reuse could reach).
- no BLAS in the loop: vector inner products use ``einsum``, so that no threaded BLAS
  call competes with PARDISO's OpenMP threads for the cores (see :mod:`core.linsolve`,
  Threads).

A record of every set visited detects cycling (:class:`ActiveSetCyclingError`); ``info``
records iterations, factorisations, back-substitutions and per-iteration traces (open
bonds, bonds changed since the last factorisation, ``gamma``, step length, residual).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from core.linsolve import PardisoFactor, SingularStiffnessError, factorize, resolve
from core.piecewise import line_search

#: Smallest stiffness fraction kept by open bonds in the Newton matrix (keeps it
#: non-singular when a trial set leaves a particle unsupported; the residual, and so the
#: solution, has open bonds carrying exactly nothing).
EPS_OPEN = 1e-9

#: ``theta`` of the regularisation ``gamma = theta |r| / |f|`` of open bonds in the Newton
#: matrix (measured over 1e-4 .. 1e-1 on 10^3 - 10^5 particles, K1/K2 = 0.01, 1, 100: 3e-3
#: needs as many Newton iterations as 1e-2 or fewer, far fewer at K1/K2 = 100 and 10^5
#: particles, where 1e-2 cuts most steps short in the line search; ``benchmarks/micro.py``).
REGULARISATION = 3e-3

#: Largest open-bond stiffness fraction in the Newton matrix.
GAMMA_MAX = 1e-1

#: On an unchanged set, a factorisation made with ``gamma <= REUSE_GAMMA`` is kept.
REUSE_GAMMA = 1e-6

class ActiveSetCyclingError(RuntimeError):
    """The active-set iteration returned to a set of open bonds it had already tried."""


class ActiveSetConvergenceError(RuntimeError):
    """No consistent active set within ``max_iterations``."""


def _dot(a, b) -> float:
    """Inner product without BLAS: no threaded BLAS ``ddot`` next to PARDISO's OpenMP
    threads (:mod:`core.linsolve`, Threads)."""
    return float(np.einsum("i,i->", a, b))


def _norm(a) -> float:
    return float(np.sqrt(_dot(a, a)))


class _Assembly:
    """``K(kc) = C^T diag(kc) C + diag(S)`` on the fixed pattern of the all-closed matrix.

    Only the upper triangle is stored: ``upper(kc)`` (CSR, sorted) for PARDISO,
    ``full(kc)`` for the other solvers.  ``M`` (nnz x B) maps bond stiffnesses to
    entries, so new values cost one sparse matrix-vector product.
    """

    def __init__(self, Cf: sp.csr_matrix, S: np.ndarray, particle_of_dof: np.ndarray):
        n = Cf.shape[1]
        C = sp.csr_matrix(Cf, copy=True)
        C.eliminate_zeros()
        C.sort_indices()
        B = C.shape[0]
        cnt = np.diff(C.indptr)
        m = max(int(cnt.max(initial=0)), 1)
        bond = np.repeat(np.arange(B), cnt)
        slot = np.arange(len(C.indices)) - np.repeat(C.indptr[:-1], cnt)
        # 32-bit entry names while they fit: these arrays hold ~10 entries per bond and
        # their construction is memory-bound
        p, q = np.triu_indices(m)
        itype = np.int32 if 4 * n + B * len(p) < 2**31 - 1 else np.int64
        # pad each bond to m columns with its first column and a zero coefficient
        idx = np.repeat(C.indices[C.indptr[:-1].clip(max=max(len(C.indices) - 1, 0))].astype(itype)[:, None],
                        m, axis=1) if len(C.indices) else np.zeros((B, m), dtype=itype)
        val = np.zeros((B, m))
        idx[bond, slot] = C.indices
        val[bond, slot] = C.data
        pad = (q[None, :] >= cnt[:, None])  # q >= p: a pair with a padded column
        # a bond's columns are sorted, so idx[:, p] <= idx[:, q] for p <= q: upper triangle
        I = np.where(pad, idx[:, :1], idx[:, p]).ravel()
        J = np.where(pad, idx[:, :1], idx[:, q]).ravel()
        V = (val[:, p] * val[:, q]).ravel()
        # Entries without a sort: the two dofs of a particle are consecutive (a bond's
        # columns are those of two particles), so an entry within one particle's 2x2 block
        # is named 2 I + (J - I), shared by that particle's bonds; an entry between the two
        # particles of a bond belongs to that bond alone.
        own = np.zeros(n + 1, dtype=np.int64)  # own[i] = first free dof of the particle of dof i
        first = np.ones(n, dtype=bool)
        first[1:] = np.diff(particle_of_dof) != 0
        own[:n] = np.maximum.accumulate(np.where(first, np.arange(n), 0))
        block = own[J] == own[I]
        name = np.where(block, 2 * I + (J - I), 0)
        name[~block] = 2 * n + np.arange(int((~block).sum()))
        used = np.zeros(2 * n + int((~block).sum()), dtype=bool)
        used[name] = True
        used[2 * np.arange(n)] = True  # every diagonal (floor springs)
        ids = np.flatnonzero(used)
        rows = np.empty(len(ids), dtype=np.int64)
        cols = np.empty(len(ids), dtype=np.int64)
        d = ids < 2 * n
        rows[d] = ids[d] // 2
        cols[d] = rows[d] + ids[d] % 2
        rows[~d], cols[~d] = I[~block], J[~block]
        P = sp.coo_matrix((np.arange(1, len(ids) + 1, dtype=np.float64), (rows, cols)), shape=(n, n)).tocsr()
        P.sort_indices()
        slot_of = np.zeros(len(used), dtype=itype)
        slot_of[ids[P.data.astype(np.int64) - 1]] = np.arange(P.nnz)
        self.n = n
        self.indices, self.indptr = P.indices.astype(np.int32), P.indptr.astype(np.int32)
        # bond-major (row b of M^T: the entries bond b touches)
        bond_ptr = np.arange(0, len(V) + 1, len(p))
        self.M = sp.csr_matrix((V, slot_of[name], bond_ptr), shape=(B, P.nnz)).T
        self.diag_slot = slot_of[2 * np.arange(n)]
        self.base = np.zeros(P.nnz)
        self.base[self.diag_slot] = S

    def upper(self, kc) -> sp.csr_matrix:
        return sp.csr_matrix((self.M @ kc + self.base, self.indices, self.indptr), shape=(self.n, self.n))

    def full(self, kc) -> sp.csr_matrix:
        U = self.upper(kc)
        return (U + U.T - sp.diags(U.data[self.diag_slot])).tocsr()


class _Solver:
    """The factorisation of the current Newton matrix, refactorised on demand (PARDISO:
    numerical phase only, on the fixed pattern)."""

    def __init__(self, system, red, asm, kc):
        self.system, self.red, self.asm = system, red, asm
        n = asm.n
        # numerical refactorisations reuse PARDISO's ordering (SuperLU's start from scratch)
        self.method = resolve(system.solver, n, use="one_sided")
        self.factorizations = 0
        self.backsolves = 0
        self._factor(kc, first=True)

    def _factor(self, kc, first=False):
        t = time.perf_counter()
        if self.method == "pardiso":
            if first:
                self.F = PardisoFactor(self.asm.upper(kc), upper=True, reuse=True)
            else:  # the fixed-pattern assembly guarantees the pattern
                self.F.refactor(self.asm.upper(kc), upper=True, same_pattern=True)
        elif self.method == "amg":
            self.F = self.system.factor(dict(self.red, K=self.asm.full(kc)))
        else:
            K = self.asm.full(kc)
            if not len(K.indptr) or np.any(np.diff(K.indptr) == 0):
                raise SingularStiffnessError("the stiffness has an empty row: a degree of freedom no spring holds")
            self.F = factorize(K, self.method, use="one_sided")
        dt = time.perf_counter() - t
        self.system.timings["factorize"] = self.system.timings.get("factorize", 0.0) + dt
        self.factorizations += 1

    refactor = _factor

    def solve(self, r):
        x = self.F.solve(r)
        self.backsolves += 1
        return x


def _line_search(e, c, x, d, S, f, k):
    """Exact minimiser ``alpha`` of ``E(x + alpha d)`` in (0, 1] (1 if E still decreases there).

    ``phi'(alpha) = sum_b k_b min(e_b + alpha c_b, 0) c_b + alpha d.S.d + x.S.d - f.d`` is
    piecewise linear and non-decreasing: :func:`core.piecewise.line_search` finds its root
    exactly, visiting only the bonds that cross ``e = 0``."""
    Sd = S * d
    return line_search(e, c, k, _dot(d, Sd), _dot(x, Sd) - _dot(f, d))


def _check_stable(lin, closed, k_all, gamma, Cf, CfT, S):
    """Refuse a consistent set whose closed bonds leave a mechanism.

    The iteration keeps a fraction ``gamma`` of the open bonds' stiffness in its matrix
    ``K_gamma = K_0 + gamma K_open``, so it also balances a set that cannot carry a load
    change: a mechanism of the closed bonds (``K_0 v = 0``), along which the displacement
    is arbitrary.  Such a mode maximises ``mu = v.K_open.v / v.K_gamma.v`` at ``1/gamma``,
    while on a stable set ``mu`` stays well below it; two steps of inverse iteration with
    the factorisation already made (``v <- K_gamma^-1 K_open v``, seeded start) find the
    mode, at the price of two back-substitutions."""
    k_open = np.where(closed, 0.0, k_all)
    if not np.any(k_open > 0):
        return
    k_gamma = np.where(closed, k_all, gamma * k_all)
    v = np.random.default_rng(0).standard_normal(Cf.shape[1])
    for _ in range(2):
        v = lin.solve(CfT @ (k_open * (Cf @ v)))
        v /= max(_norm(v), 1e-300)
    cv = Cf @ v
    mu = _dot(k_open * cv, cv) / max(_dot(k_gamma * cv, cv) + _dot(S * v, v), 1e-300)
    if not mu < 0.1 / gamma:
        raise SingularStiffnessError(
            f"one-sided springs: the consistent set of {int((~closed).sum())} open bonds leaves a mechanism "
            "(the closed bonds cannot hold every particle): the network needs gravity pre-stress (or a "
            "larger one) to be stable")


def _unloaded_floppy(system, red, closed, k_all):
    """The set's mechanism, if it moves only particles that carry nothing.

    A particle whose bonds have all opened and that carries no load (in a packing without
    gravity: one that only the pre-stress held) is floppy in the consistent set but in
    balance with zero force: a rattler of the solution, not a mechanism.  The floppy
    particles of the closed bonds (the graph checks and pebble game of
    :mod:`micro.rattlers`) are found; if none of them carries a load, they are taken out
    (``red`` with them removed and their bonds' stiffness zero) and the rest is rigid;
    otherwise None (a mechanism the load drives)."""
    _, fl = system.floppy(closed & (k_all > 0))
    new = fl.removed & ~red["floppy"].removed
    if not new.any() or len(fl.stabilised) or np.any(red["f_eff"][new]):
        return None
    b = system.net.bonds
    dead = new[b[:, 0]] | new[b[:, 1]]
    if np.any(closed & dead & (k_all > 0)):
        return None  # a closed bond of a floppy particle: it may carry force, not a rattler
    removed = red["floppy"].removed | new
    floppy = type(fl)(removed, red["floppy"].bond_alive & ~dead, red["floppy"].stabilised,
                      red["floppy"].perpendicular)
    return dict(red, k=np.where(dead, 0.0, k_all), floppy=floppy)


def solve_one_sided(system, *, load_particle, info, initial_open=None, max_iterations=100,
                    regularisation=REGULARISATION, rtol=1e-12):
    """Solve a :class:`micro.statics.LinearSystem` with one-sided (tensionless) bonds.

    Regularised semismooth Newton on the true energy (module docstring).  ``regularisation``
    is ``theta`` in ``gamma = theta |r| / |f|``; ``rtol`` the relative residual (true
    internal forces, open bonds carrying nothing) at which a consistent set is accepted.
    """
    t0 = time.perf_counter()
    B = system.net.n_bonds
    if initial_open is None:
        closed = np.ones(B, dtype=bool)
    else:
        initial_open = np.asarray(initial_open)
        if initial_open.shape != (B,) or initial_open.dtype != bool:
            raise ValueError(f"initial_open must be a bool array of shape ({B},), got "
                             f"{initial_open.dtype} {initial_open.shape}")
        closed = ~initial_open

    # reference: every bond closed (floppy particles of the full network removed for good)
    red = system.reduce(np.ones(B, dtype=bool))
    free_idx = red["free_idx"]
    k_all = red["k"]
    Cf = system.C[:, free_idx].tocsr()
    CfT = Cf.T.tocsr()
    S = system.spring.ravel()[free_idx]
    if len(red["floppy"].stabilised):
        raise SingularStiffnessError("one-sided springs on a network with collinear (stabilised) particles "
                                     "are not supported")
    f = red["rhs"]
    fnorm = max(_norm(f), 1e-300)
    t = time.perf_counter()
    asm = _Assembly(Cf, S, free_idx // 2)
    system.timings["assemble"] = system.timings.get("assemble", 0.0) + time.perf_counter() - t

    # extension scale of the load: force over the softest spring
    scale_e = max(np.abs(f).max(initial=0.0), 1e-300) / max(k_all[k_all > 0].min(initial=1.0), 1e-300)
    tol = 1e-10 * scale_e

    def gamma_of(res):
        g = regularisation * res
        return EPS_OPEN if g < 10 * EPS_OPEN else min(g, GAMMA_MAX)

    e0 = system.e0  # pre-stress of the reference state as an extension offset (zero for lattices)
    x = np.zeros(len(f))
    ex = e0.copy()    # extensions of the current iterate, e0 + Cf @ x
    r0 = f - CfT @ (k_all * np.minimum(e0, 0.0))  # true out-of-balance force at x = 0
    r = r0.copy()
    res = 1.0
    gamma = gamma_of(res)
    lin = _Solver(system, red, asm, np.where(closed, k_all, gamma * k_all))
    factored = (closed.copy(), gamma)
    trace = dict(open=[], changed=[], gamma=[], alpha=[], res=[], refactor=[])
    seen = {}
    iterations = 0
    gamma_floor = False  # set when the regularisation alone held a step: plain Newton from then on
    res_prev = np.inf
    energy_ref = 1.0
    for iterations in range(1, max_iterations + 1):
        changed = int(np.count_nonzero(closed != factored[0]))
        refactored = False
        # on an unchanged set, a factorisation whose open bonds kept at most REUSE_GAMMA of
        # their stiffness is the Newton matrix to that relative accuracy: its step is used
        # (a back-substitution) rather than a refactorisation for a smaller gamma
        reuse = changed == 0 and factored[1] <= REUSE_GAMMA
        if (changed or gamma != factored[1]) and not reuse:
            lin.refactor(np.where(closed, k_all, gamma * k_all))
            factored = (closed.copy(), gamma)
            refactored = True
        d = lin.solve(r)
        if not np.all(np.isfinite(d)):
            raise SingularStiffnessError("the one-sided network has no stable equilibrium for this trial "
                                         "set of contacts (linear solve failed)")
        c = Cf @ d
        trace["open"].append(int((~closed).sum()))
        trace["changed"].append(changed)
        trace["gamma"].append(gamma)
        trace["refactor"].append(refactored)
        alpha = _line_search(ex, c, x, d, S, f, k_all)
        trace["alpha"].append(float(alpha))
        x = x + alpha * d
        ex = ex + alpha * c
        r = f - (CfT @ (k_all * np.minimum(ex, 0.0)) + S * x)
        res = _norm(r) / fnorm
        trace["res"].append(res)
        # hysteresis: a bond changes state only when clearly on the other side
        new_closed = np.where(closed, ex <= tol, ex < -tol)
        same_set = np.array_equal(new_closed, closed)
        if res <= rtol and same_set:
            break
        em = np.minimum(ex, 0.0)
        energy = 0.5 * _dot(k_all * em, em) + 0.5 * _dot(S * x, x) - _dot(f, x)
        if iterations == 1:
            energy_ref = abs(energy)
        elif energy < -1e8 * max(energy_ref, 1e-300):
            # a convex energy that keeps falling this far has no minimiser
            raise ActiveSetConvergenceError(
                f"one-sided springs: no stable equilibrium: after {iterations} iterations the energy is "
                f"{-energy / max(energy_ref, 1e-300):.1e} times that of the all-closed network and still "
                "falling (the load drives a mechanism of the closed bonds: too little gravity pre-stress, "
                "or walls that do not confine, such as walls='free')")
        if changed == 0 and same_set and alpha == 1.0 and res > 0.5 * res_prev:
            # a full Newton step on an unchanged set that leaves the residual: the closed
            # bonds are (nearly) a mechanism along it, held only by the regularisation
            if gamma_floor:
                if res <= 1e-6:
                    # the round-off floor of an ill-conditioned set (1e-8 at K1/K2 = 1e4),
                    # not a mechanism: that leaves a residual of order one.  The polish,
                    # the stability check and the balance check of the solution follow
                    break
                raise ActiveSetConvergenceError(
                    f"one-sided springs: no stable equilibrium: the closed bonds of the set reached after "
                    f"{iterations} iterations ({int((~closed).sum())} open) form a mechanism that the load "
                    f"drives (relative residual {res:.2g}); add gravity pre-stress, or confining walls")
            gamma_floor = True
        key = np.packbits(new_closed).tobytes()
        if key in seen and energy >= seen[key] - 1e-14 * abs(seen[key]) and not np.array_equal(new_closed, closed):
            raise ActiveSetCyclingError(
                f"the active set cycled after {iterations} iterations: set {iterations} repeats an earlier "
                f"one without lowering the energy ({int((~new_closed).sum())} open bonds); "
                "the one-sided problem may have no stable solution (add gravity pre-stress)")
        seen[key] = energy
        closed = new_closed
        res_prev = res
        gamma = EPS_OPEN if gamma_floor else gamma_of(res)
        if iterations == 1 and initial_open is None:
            # the all-closed solve only picks the first set (its bonds in tension): the Newton
            # iteration then starts afresh from u = 0, where the residual, and so gamma, is
            # largest -- the first, largest opening is taken with the most regularisation
            # (measured: 1-2 fewer iterations on 10^3 - 10^5 particles, rarely one more)
            x, ex, r, res_prev = np.zeros(len(f)), e0.copy(), r0.copy(), np.inf
            gamma = gamma_of(1.0)
            seen.clear()  # energies from before the restart are not comparable
    else:
        raise ActiveSetConvergenceError(
            f"one-sided springs: no consistent active set after max_iterations={max_iterations} "
            f"({int((~closed).sum())} bonds open at the last iterate, relative residual {res:.2g})")

    try:
        _check_stable(lin, closed, k_all, factored[1], Cf, CfT, S)
    except SingularStiffnessError:
        red = _unloaded_floppy(system, red, closed, k_all)
        if red is None:
            raise
        k_all = red["k"]
    # The iteration balanced the true forces, min(e, 0) k; the solution reports k e on every
    # closed bond, and bonds inside the hysteresis (0 < e <= tol) differ by up to k tol
    # (1e-8 of the load at K1/K2 = 1e-4).  Balance those forces to round-off: a step or
    # two on the factorisation already made.
    k_set = np.where(closed, k_all, 0.0)
    ex = e0 + Cf @ x  # afresh: the iteration updated the extensions step by step

    def set_residual(x, ex):
        return f - (CfT @ (k_set * ex) + S * x)

    r_set = set_residual(x, ex)
    for _ in range(2):
        if _norm(r_set) <= 1e-13 * fnorm:
            break
        x_try = x + lin.solve(r_set)
        ex_try = e0 + Cf @ x_try
        r_try = set_residual(x_try, ex_try)
        if not _norm(r_try) < _norm(r_set):  # an ill-conditioned set: the step would not help
            break
        x, ex, r_set = x_try, ex_try, r_try
    u = system.displacement(red, x)
    active = closed & (k_all > 0)
    red_final = dict(red, k=np.where(active, k_all, 0.0))
    info = dict(info, solver=lin.method, iterations=iterations, factorizations=lin.factorizations,
                backsolves=lin.backsolves,
                max_tension=float(np.max(np.where(active, k_all * ex, 0.0), initial=0.0)),
                alpha=trace["alpha"], residual_trace=trace["res"], gamma_trace=trace["gamma"],
                n_open_trace=trace["open"], changed_trace=trace["changed"], refactor_trace=trace["refactor"],
                min_gap=float(np.min(np.where(~active & (k_all > 0), ex, np.inf), initial=np.inf)))
    sol = system.finish(red_final, u, active, load_particle=load_particle, info=info)
    sol.info["timings"]["total"] = time.perf_counter() - t0 + system.timings["assemble_C"]
    return sol
