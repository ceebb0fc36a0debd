"""One-sided springs (no tension): an active-set solve.

A one-sided spring is *closed* and acts as a linear spring while compressed
(extension ``e <= 0``); it is *open* and carries nothing when its ends separate
(``e > 0``).  The static solution minimises the convex, piecewise quadratic energy

    E(u) = sum_b k_b/2 min(e_b, 0)**2 + u.S.u/2 - f.u ,    e = C u,

and is characterised by complementarity: closed bonds have ``t_b = k_b e_b <= 0``,
open bonds have a gap ``e_b >= 0``.

Method (primal-dual active set = semismooth Newton).  For the current set ``A`` of
closed bonds solve the linear problem ``K_A u = f``; switch off every closed bond now
in tension, switch back on every open bond whose ends now overlap, and repeat until
the set is consistent.  Safeguards:

- an exact line search on ``E`` along each Newton step (``E`` is piecewise quadratic
  along a line, so its derivative is piecewise linear: safeguarded Newton on it finds
  the minimiser exactly), so the energy decreases monotonically;
- a record of every active set visited: meeting one again without lowering the
  energy raises :class:`ActiveSetCyclingError`.

While iterating, open bonds keep a tiny stiffness ``EPS_OPEN * k`` so that a trial set
that leaves some particle unsupported does not make the matrix singular; the final
consistent set is re-solved without it, so the reported balance is exact.

Cost.  The linear algebra is arranged so that one iteration costs about one numerical
refactorisation, and often only a few back-substitutions:

- *fixed pattern*: since open bonds keep ``EPS_OPEN * k``, every ``K_A`` has the
  pattern of the all-closed stiffness.  Its values are assembled by one sparse
  matrix-vector product ``K_A.data = M k_A`` (``M`` maps bond stiffnesses to matrix
  entries, built once), never by a sparse matrix product (which drops entries that
  cancel and so changes the pattern).  PARDISO then repeats only its numerical phase
  on the upper triangle: the ordering and symbolic analysis (about two thirds of a
  factorisation) are done once.  For this reason ``solver="auto"`` uses PARDISO, when
  installed, for one-sided solves from ``ONE_SIDED_PARDISO_MIN_DOF`` dofs (a harmonic
  solve switches at a larger size, where the one factorisation dominates).
- *inexact Newton*: while the set is still changing, the Newton system need only be
  solved until its residual has dropped by the factor ``inexact``; when the set has
  changed by at most
  ``max_pcg`` bonds since the last factorisation it is solved by conjugate gradients
  preconditioned with that factorisation (a rank-``m`` change of the factorised
  matrix), warm-started from the current iterate, and refactorised only when that
  does not converge within the number of back-substitutions a refactorisation costs
  (measured as the solve goes).  A set consistent at the inexact level is re-solved
  to ``rtol``, then without the ``EPS_OPEN`` regularisation, and accepted only if that
  solution is still consistent.
- no BLAS in the loop: vector inner products use ``einsum``; a threaded BLAS ``ddot``
  next to PARDISO's spinning OpenMP threads took milliseconds each on 2 busy cores (it
  made the line search cost more than the factorisations).

``info`` records iterations, factorisations, back-substitutions and traces (open bonds,
bonds changed since the last factorisation, refactorised or not, CG iterations,
line-search steps).  Measured in ``benchmarks/micro.py --only one_sided`` (force of 150
weights under gravity, 10^3 - 5x10^4 particles): 14-19 sets, 7-16 factorisations, a
one-sided solve costs about 2-6 harmonic solves; the outer iteration count (each large
change of the set needs a refactorisation) is what is left.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from .linsolve import PardisoFactor, SingularStiffnessError, factorize, have_pardiso, resolve_method

#: Stiffness fraction kept by open bonds during the iteration.
EPS_OPEN = 1e-9

#: From this many dofs ``solver="auto"`` uses PARDISO for one-sided solves (numerical
#: refactorisations reuse its ordering; SuperLU refactorises from scratch).
ONE_SIDED_PARDISO_MIN_DOF = 1_000


class ActiveSetCyclingError(RuntimeError):
    """The active-set iteration returned to a set of open bonds it had already tried."""


class ActiveSetConvergenceError(RuntimeError):
    """No consistent active set within ``max_iterations``."""


def _dot(a, b) -> float:
    """Inner product without BLAS: a threaded BLAS ``ddot`` competes with PARDISO's
    OpenMP threads (which keep spinning after each call) and then takes milliseconds
    instead of microseconds on a busy 2-core machine."""
    return float(np.einsum("i,i->", a, b))


def _norm(a) -> float:
    return float(np.sqrt(_dot(a, a)))


def _pcg(matvec, b, x0, precond, rtol, maxiter, bnorm=None, forcing=None):
    """Preconditioned conjugate gradients to ``|r| <= rtol |b|`` (or, with ``forcing``, to
    ``|r| <= max(rtol |b|, forcing |r0|)``: an inexact Newton step); returns
    (x, iterations, converged)."""
    x = x0.copy()
    bnorm = _norm(b) if bnorm is None else bnorm
    if bnorm == 0:
        return np.zeros_like(b), 0, True
    r = b - matvec(x)
    r0 = _norm(r)
    if forcing is not None:
        rtol = max(rtol, forcing * r0 / bnorm)
    if r0 <= rtol * bnorm:
        return x, 0, True
    z = precond(r)
    p = z.copy()
    rz = _dot(r, z)
    for it in range(1, maxiter + 1):
        Ap = matvec(p)
        pAp = _dot(p, Ap)
        if not pAp > 0:
            return x, it, False
        alpha = rz / pAp
        x += alpha * p
        r -= alpha * Ap
        if _norm(r) <= rtol * bnorm:
            return x, it, True
        if it == maxiter:
            break
        z = precond(r)
        rz_new = _dot(r, z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return x, maxiter, False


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
        # pad each bond to m columns with its first column and a zero coefficient
        idx = np.repeat(C.indices[C.indptr[:-1].clip(max=max(len(C.indices) - 1, 0))].astype(np.int64)[:, None],
                        m, axis=1) if len(C.indices) else np.zeros((B, m), dtype=np.int64)
        val = np.zeros((B, m))
        idx[bond, slot] = C.indices
        val[bond, slot] = C.data
        p, q = np.triu_indices(m)
        pad = (q[None, :] >= cnt[:, None])  # q >= p: a pair with a padded column
        I = np.where(pad, idx[:, :1], np.minimum(idx[:, p], idx[:, q])).ravel()
        J = np.where(pad, idx[:, :1], np.maximum(idx[:, p], idx[:, q])).ravel()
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
        slot_of = np.zeros(len(used), dtype=np.int64)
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
    """The factorisation of one ``K_A`` (the preconditioner), refactorised on demand,
    with the measured cost of a refactorisation and of a back-substitution."""

    def __init__(self, system, red, asm, kc):
        self.system, self.red, self.asm = system, red, asm
        n = asm.n
        method = system.solver
        if method == "auto":
            method = "pardiso" if (have_pardiso() and n >= ONE_SIDED_PARDISO_MIN_DOF) else \
                resolve_method("auto", n)
        self.method = method
        self.factorizations = 0
        self.backsolves = 0
        self.t_solve = None
        self._factor(kc, first=True)

    def _factor(self, kc, first=False):
        t = time.perf_counter()
        if self.method == "pardiso":
            if first:
                self.F = PardisoFactor(self.asm.upper(kc), upper=True)
            else:  # the fixed-pattern assembly guarantees the pattern
                self.F.refactor(self.asm.upper(kc), upper=True, same_pattern=True)
        elif self.method == "amg":
            self.F = self.system.factor(dict(self.red, K=self.asm.full(kc)))
        else:
            K = self.asm.full(kc)
            if not len(K.indptr) or np.any(np.diff(K.indptr) == 0):
                raise SingularStiffnessError("the stiffness has an empty row: a degree of freedom no spring holds")
            self.F = factorize(K, self.method)
        dt = time.perf_counter() - t
        self.system.timings["factorize"] = self.system.timings.get("factorize", 0.0) + dt
        self.factorizations += 1
        # cost of the next refactorisation: PARDISO's numerical phase is about a third of
        # its first factorisation (ordering + symbolic analysis are kept)
        self.t_factor = dt * (0.35 if (first and self.method == "pardiso") else 1.0)

    refactor = _factor

    def solve(self, r):
        t = time.perf_counter()
        x = self.F.solve(r)
        dt = time.perf_counter() - t
        self.t_solve = dt if self.t_solve is None else 0.5 * (self.t_solve + dt)
        self.backsolves += 1
        return x

    def cg_budget(self) -> int:
        """Back-substitutions worth one refactorisation (CG beyond that is not worth it)."""
        if self.method == "amg":
            return 3
        if not self.t_solve:
            return 4
        return int(np.clip(self.t_factor / self.t_solve, 2, 50))


def _line_search(e, c, x, d, S, f, k):
    """Exact minimiser ``alpha`` of ``E(x + alpha d)`` in (0, 1] (1 if E still decreases there).

    ``phi'(alpha) = sum_b k_b min(e_b + alpha c_b, 0) c_b + alpha d.S.d + x.S.d - f.d`` is
    piecewise linear and non-decreasing: safeguarded Newton (bisection fallback) on it
    ends on the exact root in a few steps.  Bonds compressed over the whole step add a
    fixed linear term, so each evaluation only visits the bonds that cross ``e = 0``."""
    Sd = S * d
    dSd = _dot(d, Sd)
    lin = _dot(x, Sd) - _dot(f, d)
    y1 = e + c
    both = (e < 0) & (y1 < 0)
    kc_all = k[both] * c[both]
    lin += _dot(kc_all, e[both])
    dSd += _dot(kc_all, c[both])
    cross = (e < 0) != (y1 < 0)
    ec, cc, kcc = e[cross], c[cross], k[cross] * c[cross]

    def dphi(a):
        y = ec + a * cc
        m = y < 0
        return _dot(kcc[m], y[m]) + a * dSd + lin, _dot(kcc[m], cc[m]) + dSd

    g, h = dphi(1.0)
    if g <= 0:
        return 1.0
    g0 = abs(g)
    lo, hi, a = 0.0, 1.0, 1.0
    for _ in range(100):
        an = a - g / h if h > 0 else 0.5 * (lo + hi)
        if not lo < an < hi:
            an = 0.5 * (lo + hi)
        a = an
        g, h = dphi(a)
        if g > 0:
            hi = a
        else:
            lo = a
        if abs(g) <= 1e-14 * g0 or hi - lo <= 1e-15:
            break
    return a


def solve_one_sided(system, *, load_particle, info, initial_open=None, max_iterations=100,
                    max_pcg=64, rtol=1e-12, inexact=1e-2, line_search=True):
    """Solve a :class:`micro.statics.LinearSystem` with one-sided (tensionless) bonds.

    ``max_pcg``: largest change of the bond set (since the last factorisation) tried by
    preconditioned CG before refactorising; ``inexact``: relative residual of the Newton
    solves while the set is still changing (accepted sets are re-solved to ``rtol``).
    """
    t0 = time.perf_counter()
    net = system.net
    B = net.n_bonds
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
    fnorm = _norm(f)
    t = time.perf_counter()
    asm = _Assembly(Cf, S, free_idx // 2)
    system.timings["assemble"] = system.timings.get("assemble", 0.0) + time.perf_counter() - t

    def kc_of(cl):
        return np.where(cl, k_all, EPS_OPEN * k_all)

    def matvec_for(kc):
        return lambda x: CfT @ (kc * (Cf @ x)) + S * x

    lin = _Solver(system, red, asm, kc_of(closed))
    closed_at_factor = closed.copy()

    def exact(kc, goal):
        """Solve with the factorisation of exactly this set, polished by CG to rtol."""
        xn = lin.solve(f)
        # while the set is still changing a direct solve is plenty (only a residual check)
        xn, it, ok = _pcg(matvec_for(kc), f, xn, lin.solve, max(rtol, 1e-8) if goal is None else goal, 5, fnorm)
        return xn, it + 1, ok

    # extension scale of the load: force over the softest spring
    scale_e = max(np.abs(f).max(initial=0.0), 1e-300) / max(k_all[k_all > 0].min(initial=1.0), 1e-300)
    tol = 1e-10 * scale_e
    trace = dict(open=[], changed=[], cg=[], alpha=[], viol=[], refactor=[])
    x = np.zeros(len(f))
    ex = np.zeros(B)  # extensions of the current iterate, Cf @ x
    seen = {}
    final = False  # the current set was consistent at the inexact level: solve it to rtol
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        kc = kc_of(closed)
        changed = int(np.count_nonzero(closed != closed_at_factor))
        goal = rtol if final else None
        xn, its, ok, refactored = None, 0, False, False
        if changed == 0:
            xn, its, ok = exact(kc, goal)
        elif changed <= max_pcg and (not final or changed + 2 <= lin.cg_budget()):
            # a rank-`changed` change of the factorised matrix: CG preconditioned with the
            # factorisation, as long as it costs less than refactorising (to rtol that
            # takes about changed + 1 steps; an inexact Newton step often far fewer)
            xn, its, ok = _pcg(matvec_for(kc), f, x, lin.solve, rtol, lin.cg_budget(), fnorm,
                               forcing=None if final else inexact)
        if not ok:
            lin.refactor(kc)
            closed_at_factor = closed.copy()
            refactored = True
            xn, it2, ok = exact(kc, goal)
            its += it2
            if not ok:
                raise SingularStiffnessError("the one-sided network has no stable equilibrium for this trial "
                                             "set of contacts (linear solve did not converge)")
        solved_exactly = changed == 0 or refactored or final
        trace["open"].append(int((~closed).sum()))
        trace["changed"].append(changed)
        trace["cg"].append(its)
        trace["refactor"].append(refactored)
        e = Cf @ xn
        kk = k_all * e
        viol = max(np.max(kk[closed], initial=0.0), -np.min(kk[~closed], initial=0.0))
        trace["viol"].append(float(viol / max(np.abs(kk).max(initial=0.0), 1e-300)))
        consistent = np.all(e[closed] <= tol) and np.all(e[~closed] >= -tol)
        if consistent and solved_exactly:
            # polish without the open-bond regularisation (exact balance on this set) and
            # accept the set only if the polished solution is still consistent
            kc0 = np.where(closed, k_all, 0.0)
            x, it, _ = _pcg(matvec_for(kc0), f, xn, lin.solve, 1e-14, 40, fnorm)
            trace["cg"].append(it)
            e = ex = Cf @ x
            if np.all(e[closed] <= tol) and np.all(e[~closed] >= -tol):
                break
            closed = np.where(closed, e <= tol, e < -tol)
            final = False
            continue
        if consistent:
            x, ex = xn, e
            final = True  # same set, solved to rtol next
            continue
        d = xn - x
        c = e - ex
        alpha = _line_search(ex, c, x, d, S, f, k_all) if line_search else 1.0
        x = x + alpha * d
        e = ex = ex + alpha * c
        em = np.minimum(e, 0.0)
        E_new = 0.5 * _dot(k_all * em, em) + 0.5 * _dot(S * x, x) - _dot(f, x)
        # hysteresis: a bond changes state only when clearly on the other side
        new_closed = np.where(closed, e <= tol, e < -tol)
        trace["alpha"].append(float(alpha))
        key = np.packbits(new_closed).tobytes()
        if key in seen and E_new >= seen[key] - 1e-14 * abs(seen[key]):
            raise ActiveSetCyclingError(
                f"the active set cycled after {iterations} iterations: set {iterations} repeats an earlier "
                f"one without lowering the energy ({int((~new_closed).sum())} open bonds); "
                "the one-sided problem may have no stable solution (add gravity pre-stress)")
        seen[key] = E_new
        if np.any(new_closed != closed):
            final = False  # a new set: inexact solves again until it looks consistent
        closed = new_closed
    else:
        raise ActiveSetConvergenceError(
            f"one-sided springs: no consistent active set after max_iterations={max_iterations} "
            f"({int((~closed).sum())} bonds open at the last iterate)")

    kc = np.where(closed, k_all, 0.0)
    res = _norm(matvec_for(kc)(x) - f) / max(fnorm, 1e-300)
    if res > 1e-11:
        raise SingularStiffnessError(
            f"one-sided springs: the consistent contact set leaves particles unsupported (relative residual "
            f"{res:.2g}); the network needs more gravity pre-stress to be stable")
    e = Cf @ x
    u = system.displacement(red, x)
    active = closed & (k_all > 0)
    red_final = dict(red, k=np.where(active, k_all, 0.0))
    info = dict(info, solver=lin.method, iterations=iterations, factorizations=lin.factorizations,
                backsolves=lin.backsolves, pcg_iterations=trace["cg"],
                max_tension=float(np.max(np.where(active, k_all * e, 0.0), initial=0.0)),
                alpha=trace["alpha"], viol=trace["viol"], n_open_trace=trace["open"],
                changed_trace=trace["changed"], refactor_trace=trace["refactor"],
                min_gap=float(np.min(np.where(~active & (k_all > 0), e, np.inf), initial=np.inf)))
    sol = system.finish(red_final, u, active, load_particle=load_particle, info=info)
    sol.info["timings"]["total"] = time.perf_counter() - t0 + system.timings["assemble_C"]
    return sol
