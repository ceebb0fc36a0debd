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
the set is consistent.  Two safeguards:

- an exact line search on ``E`` along each Newton step, so the energy decreases
  monotonically and the iteration cannot cycle in exact arithmetic;
- a record of every active set visited: meeting one again without lowering the
  energy raises :class:`ActiveSetCyclingError`.

While iterating, open bonds keep a tiny stiffness ``eps * k`` so that a trial set that
leaves some particle unsupported does not make the matrix singular; the final
consistent set is re-solved without it, so the reported balance is exact.

Cost.  Open bonds keep ``eps * k`` during the iteration, so every ``K_A`` has the
sparsity pattern of the all-closed stiffness: PARDISO's ordering and symbolic analysis
(about two thirds of a factorisation) are done once and each new set costs only a
numerical refactorisation.  When the set changed by at most ``max_pcg`` bonds since the
last factorisation, the system is instead solved by conjugate gradients preconditioned
with that factorisation (a rank-``m`` change converges in about ``m + 1``
back-substitutions), warm-started from the previous iterate.  ``info`` records
iterations, factorisations and back-substitutions.  Measured (benchmarks/micro.py): a
one-sided solve costs 5-20 harmonic solves -- the iteration count (10-25 sets for a
force of 150 weights) is the limit, not the linear algebra.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from .linsolve import SingularStiffnessError

#: Stiffness fraction kept by open bonds during the iteration.
EPS_OPEN = 1e-9


class ActiveSetCyclingError(RuntimeError):
    """The active-set iteration returned to a set of open bonds it had already tried."""


class ActiveSetConvergenceError(RuntimeError):
    """No consistent active set within ``max_iterations``."""


def _pcg(matvec, b, x0, precond, rtol, maxiter):
    """Preconditioned conjugate gradients; returns (x, iterations, converged)."""
    x = x0.copy()
    r = b - matvec(x)
    bnorm = np.linalg.norm(b)
    if bnorm == 0:
        return np.zeros_like(b), 0, True
    if np.linalg.norm(r) <= rtol * bnorm:
        return x, 0, True
    z = precond(r)
    p = z.copy()
    rz = r @ z
    for it in range(1, maxiter + 1):
        Ap = matvec(p)
        pAp = p @ Ap
        if pAp <= 0:
            return x, it, False
        alpha = rz / pAp
        x += alpha * p
        r -= alpha * Ap
        if np.linalg.norm(r) <= rtol * bnorm:
            return x, it, True
        z = precond(r)
        rz_new = r @ z
        p = z + (rz_new / rz) * p
        rz = rz_new
    return x, maxiter, False


def solve_one_sided(system, *, load_particle, info, initial_open=None, max_iterations=100,
                    max_pcg=20, rtol=1e-12, line_search=True):
    """Solve a :class:`micro.statics.LinearSystem` with one-sided (tensionless) bonds."""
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
    S = system.spring.ravel()[free_idx]
    if len(red["floppy"].stabilised):
        raise SingularStiffnessError("one-sided springs on a network with collinear (stabilised) particles "
                                     "are not supported")
    f = red["rhs"]
    counts = dict(factorizations=1, backsolves=0, pcg_iterations=[])
    F = system.factor(red)
    closed_at_factor = np.ones(B, dtype=bool)

    def precond(r):
        counts["backsolves"] += 1
        return F.solve(r)

    def matvec_for(kc):
        return lambda x: Cf.T @ (kc * (Cf @ x)) + S * x

    def energy(x):
        e = Cf @ x
        return 0.5 * np.sum(k_all * np.minimum(e, 0.0) ** 2) + 0.5 * np.sum(S * x * x) - f @ x

    def dphi(x, d, alpha):
        e = Cf @ x + alpha * (Cf @ d)
        return np.sum(k_all * np.minimum(e, 0.0) * (Cf @ d)) + S @ ((x + alpha * d) * d) - f @ d

    scale_e = None
    x = np.zeros(len(f))
    seen = {}
    E = 0.0
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        kc = np.where(closed, k_all, EPS_OPEN * k_all)
        changed = int(np.count_nonzero(closed != closed_at_factor))
        if changed == 0:
            xn, it, ok = _pcg(matvec_for(kc), f, precond(f), precond, rtol, 5)
        elif changed <= max_pcg:
            # a rank-`changed` update of the factorised matrix: CG converges in about
            # changed + 1 steps, each one back-substitution (cheaper than refactorising)
            xn, it, ok = _pcg(matvec_for(kc), f, x, precond, rtol, changed + 5)
        else:
            xn, it, ok = x, 0, False
        counts["pcg_iterations"].append(it)
        if not ok:  # a large change of the bond set: refactorise it as the new preconditioner
            Kc = (Cf.T @ sp.diags(kc) @ Cf + sp.diags(S)).tocsr()
            t_f = time.perf_counter()
            # open bonds keep eps * k, so the pattern is that of the all-closed matrix and the
            # ordering / symbolic analysis of the first factorisation is reused
            if not (hasattr(F, "refactor") and F.refactor(Kc)):
                F = system.factor(dict(red, K=Kc))
            system.timings["factorize"] += time.perf_counter() - t_f
            counts["factorizations"] += 1
            closed_at_factor = closed.copy()
            xn = precond(f)
            xn, it, ok = _pcg(matvec_for(kc), f, xn, precond, rtol, max(10 * max_pcg, 20))
            counts["pcg_iterations"].append(it)
            if not ok:
                raise SingularStiffnessError("the one-sided network has no stable equilibrium for this trial "
                                             "set of contacts (linear solve did not converge)")
        e = Cf @ xn
        if scale_e is None:
            # extension scale of the load: force over the softest spring
            scale_e = max(np.abs(f).max(initial=0.0), 1e-300) / max(k_all[k_all > 0].min(initial=1.0), 1e-300)
        tol = 1e-10 * scale_e
        counts.setdefault("open", []).append(int((~closed).sum()))
        kk = k_all * e
        viol = max(np.max(kk[closed], initial=0.0), -np.min(kk[~closed], initial=0.0))
        counts.setdefault("viol", []).append(float(viol / max(np.abs(kk).max(initial=0.0), 1e-300)))
        consistent = np.all(e[closed] <= tol) and np.all(e[~closed] >= -tol)
        if consistent:
            x = xn
            break
        # exact line search on the convex energy along d (bisection on its derivative)
        d = xn - x
        alpha = 1.0
        if line_search and dphi(x, d, 1.0) > 0:
            lo, hi = 0.0, 1.0
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if dphi(x, d, mid) > 0:
                    hi = mid
                else:
                    lo = mid
            alpha = hi
        x = x + alpha * d
        E_new = energy(x)
        e = Cf @ x
        # hysteresis: a bond changes state only when clearly on the other side
        new_closed = np.where(closed, e <= tol, e < -tol)
        counts.setdefault("alpha", []).append(alpha)
        key = np.packbits(new_closed).tobytes()
        if key in seen and E_new >= seen[key] - 1e-14 * abs(seen[key]):
            raise ActiveSetCyclingError(
                f"the active set cycled after {iterations} iterations: set {iterations} repeats an earlier "
                f"one without lowering the energy ({int((~new_closed).sum())} open bonds); "
                "the one-sided problem may have no stable solution (add gravity pre-stress)")
        seen[key] = E_new
        E = E_new
        closed = new_closed
    else:
        raise ActiveSetConvergenceError(
            f"one-sided springs: no consistent active set after max_iterations={max_iterations} "
            f"({int((~closed).sum())} bonds open at the last iterate)")

    # polish without the open-bond regularisation: exact balance on the final set
    kc = np.where(closed, k_all, 0.0)
    x, it, ok = _pcg(matvec_for(kc), f, x, precond, 1e-14, max(20 * max_pcg, 40))
    counts["pcg_iterations"].append(it)
    res = np.linalg.norm(matvec_for(kc)(x) - f) / max(np.linalg.norm(f), 1e-300)
    if res > 1e-11:
        raise SingularStiffnessError(
            f"one-sided springs: the consistent contact set leaves particles unsupported (relative residual "
            f"{res:.2g}); the network needs more gravity pre-stress to be stable")
    e = Cf @ x
    u = system.displacement(red, x)
    active = closed & (k_all > 0)
    red_final = dict(red, k=np.where(active, k_all, 0.0))
    info = dict(info, solver=F.method, iterations=iterations, factorizations=counts["factorizations"],
                backsolves=counts["backsolves"], pcg_iterations=counts["pcg_iterations"],
                max_tension=float(np.max(np.where(active, k_all * e, 0.0), initial=0.0)),
                alpha=counts.get("alpha"), viol=counts.get("viol"), n_open_trace=counts.get("open"),
                min_gap=float(np.min(np.where(~active & (k_all > 0), e, np.inf), initial=np.inf)))
    sol = system.finish(red_final, u, active, load_particle=load_particle, info=info)
    sol.info["timings"]["total"] = time.perf_counter() - t0 + system.timings["assemble_C"]
    return sol
