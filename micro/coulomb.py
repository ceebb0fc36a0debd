"""One load increment of frictional contacts: coupled semismooth Newton, Tresca minimisations as fallback.

The increment problem of :mod:`micro.friction` (one-sided normal springs ``kn``,
tangential springs ``kt`` capped by Coulomb, backward-Euler return mapping from the state
``(u_p, xi_p)`` at the start of the increment) is not a minimisation: the cap
``mu |f_n|`` moves with the normal force.  With the caps frozen at ``g`` it is one
(the *Tresca* problem)::

    E_g(u) = sum_c kn/2 min(e_c, 0)^2 + sum_c H_g(xi_c) - f.u ,
    e = fn0/kn + Gn u ,   xi = xi_p + Gt (u - u_p) ,
    H_g(xi) = kt xi^2 / 2              for kt |xi| <= g   (stick)
            = g |xi| - g^2 / (2 kt)    beyond              (slip),

convex, C1 and piecewise quadratic (``H_g`` is Huber's function), whose gradient is
minus the balance residual with the caps ``g``.  Its semismooth Newton method with the
exact line search of :func:`core.piecewise.line_search` lowers ``E_g`` at every step and
stops at the minimiser (the matrix ``Gn^T Dn Gn + Gt^T Dt Gt`` is symmetric: a Cholesky
factorisation refactorised numerically on a fixed pattern).

The Coulomb increment is solved first by a semismooth Newton method on the full
return-mapping residual from the caller's predictor (:meth:`CoulombIncrements.coupled`):
the generalised Jacobian of the current contact states, nonsymmetric with the slip
coupling ``Gt^T (mu s kn) Gn`` (the cap moves with the normal force), refactorised on a
fixed pattern.  A full step is kept when it at least halves the residual norm; else its
length is the exact minimiser of ``E_g`` with the caps of the current iterate (whose
gradient there is minus the residual), along the coupled direction when that descends
``E_g``, else along the Tresca Newton direction.  Open, stick and slip sets (and slip
signs) are those of the return mapping at every iterate: a primal active-set method.
With the states right the equations are linear and a full step ends at the balance.

If it has not converged in :data:`NEWTON_ITERATIONS` steps, the cap fixed point takes
over from its last iterate: Tresca minimisations, each followed by a few coupled Newton
steps, with the caps updated from the minimiser's normal forces, ``g <- mu |f_n|``
(Anderson-mixed) in between.

Open contacts and slipping ones keep a fraction ``gamma`` of ``kn`` in the matrices (a
rotation held only by slipping contacts would make them singular); ``gamma`` follows the
residual down to 1e-9, so the last steps are Newton steps.  It follows it in bands (a
value is kept while the residual stays within :data:`GAMMA_BAND` of the one it was set
from), so that the matrices of successive steps differ only on the contacts that changed
state.  Such a matrix is solved as a low-rank (Woodbury) update of the last factorisation
(:meth:`CoulombIncrements._updated`: one solve per contact that changed between stick and
slip, two per contact that opened or closed, one per step) while the update has at most
``RANK_MAX`` columns, and refactorised beyond: most steps of a slow increment change one to
three contacts, far fewer than a refactorisation costs in solves.  A step whose states and
slip signs are those of the step before, with a residual at most :data:`CHORD` of that
step's, reuses its matrix (a chord step): the regularisation would otherwise fall with the
residual and force a refactorisation on the last, quadratically converging steps of every
increment, while the old matrix still contracts the residual by about its ``gamma``.  The
solution is accepted
only as the return mapping of its displacement with a residual below the tolerance, so
sticking contacts are inside their cones and slipping ones on them exactly.

An increment fails (:class:`IncrementFailure`, the caller halves it) when the fixed point
does not converge in its budget, when its contact states cycle (a set of states met
again without a lower residual), when a matrix is singular, or when a Tresca iterate
or a Newton iterate moves a particle further than the caller's bound (the
frozen-cap energy falls without bound along a mechanism: the top row buckling).  An
attempt whose failure would only be halved (no fixed point after it) stops before its
budget once it is seen to be hopeless: an iterate that repeats an earlier one
(:data:`CYCLE_RTOL`), an iterate entering one set of contact states for the
:data:`CYCLE_VISITS`-th time with a flat residual (a near-cycle, repeating only to a few
digits), or :data:`CRAWL` damped steps in a row inside one set of contact
states with the residual falling by less than :data:`CRAWL_FALL` each.  Such a crawl
approaches the point where the energy's minimiser along the (fixed) Newton direction
stops moving with the caps, not a balanced state; measured on the paper's packing, the
attempts stopped so all failed when run to the end of their budget (the same halvings and
states), so the stop saves their remaining steps without changing the path.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from core.linsolve import PardisoFactor, SingularStiffnessError, factorize, factorize_general, resolve
from core.piecewise import line_search

#: Contact states.
OPEN, STICK, SLIP = 0, 1, 2

#: Smallest fraction of ``kn`` that open and slipping contacts keep in the matrices.
EPS_REG = 1e-9
#: ``gamma = REGULARISATION * |R| / |F|``, capped at ``GAMMA_MAX``.
REGULARISATION = 1e-2
GAMMA_MAX = 1e-1
#: Newton steps of one Tresca minimisation.
TRESCA_ITERATIONS = 60
#: Coupled Newton steps tried after each Tresca solve.
POLISH_ITERATIONS = 8
#: Coupled Newton steps from the predictor before the cap fixed point takes over.
NEWTON_ITERATIONS = 25
#: A full coupled Newton step is kept when it brings the residual norm below this
#: fraction (else the step length comes from the frozen-cap energy).
FULL_STEP = 0.5
#: Cap updates without halving the distance to the fixed point that make a recurring set
#: of contact states a cycle.
STALL = 6
#: Memory of the Anderson mixing of the caps (0: the plain fixed point).
ANDERSON = 10
#: Largest rank of the low-rank (Woodbury) update of a factorisation: a matrix differing
#: from the last factorised one by at most RANK_MAX columns is solved through it (one
#: column per contact changed between stick and slip, two per contact opened or closed),
#: beyond that it is refactorised (0: always refactorise).
RANK_MAX = 40
#: ``gamma`` is kept while the residual's value stays within this factor of the one it was
#: set from (a matrix that differs only on the contacts that changed state: low rank).
GAMMA_BAND = 10.0
#: A coupled Newton step whose contact states (and slip signs) are those of the last step,
#: with a residual norm at most this fraction of the last one, reuses the last step's
#: matrix (0: never).
CHORD = 0.1
#: A coupled Newton iterate whose contact states, slip signs and residual norm (to this
#: relative tolerance) are those of an earlier iterate of the same attempt is on a cycle:
#: the attempt stops there when its failure would only be halved (0: never).
CYCLE_RTOL = 1e-9
#: Damped steps in a row within one set of contact states (a rejected full step, the states
#: and slip signs unchanged, the residual norm fallen by less than CRAWL_FALL) after which
#: an attempt whose failure would only be halved stops (0: never).
CRAWL = 3
CRAWL_FALL = 0.05
#: An iterate that enters a set of contact states (and slip signs) for the CYCLE_VISITS-th
#: time within one attempt, the residual norms at the set's last CYCLE_VISITS entries
#: (this one included) within a factor 1 / CYCLE_FALL of each other and this one no lower
#: than the others, is on a near-cycle: the attempt stops there when its failure would
#: only be halved (0: never).  Measured on the paper's packing: cycles of 3-5 contacts at
#: their caps (period ~6 steps, the same contacts in successive halvings) whose iterates
#: repeat only to 2-3 digits, where the exact repeat of CYCLE_RTOL fires late or never.
CYCLE_VISITS = 3
CYCLE_FALL = 0.5
#: Halvings of a rejected full coupled step tried on the residual norm before the frozen-cap
#: energy's line search (0: none; 2: half and a quarter of the step), each kept when it
#: brings the residual norm below ``1 - BACKTRACK_SLOPE * alpha`` of the current one, on
#: networks of at least BACKTRACK_FROM unknowns.  Measured at two sizes only: on the 80 x 29
#: packing's six angles (6918 unknowns, five seeds) it costs more iterations and refuses a
#: solvable angle; on the 10^5-particle load (3e5 unknowns) its stalled last increment
#: converges where the energy's line search creeps, and the whole load takes a fifth of the
#: work (benchmarks/friction.py --big, benchmarks/friction_increment.py).  The threshold
#: between them is not measured: a failed attempt costs a few refactorisations, cheap at the
#: small size and what dominates at the large one.
BACKTRACK = 2
BACKTRACK_SLOPE = 0.25
BACKTRACK_FROM = 100_000


def _dot(a, b) -> float:
    # no BLAS next to PARDISO's spinning OpenMP threads (core.linsolve, Threads)
    return float(np.einsum("i,i->", a, b))


class IncrementFailure(Exception):
    """An increment without a balanced state: ``reason`` and the last direction ``d``."""

    def __init__(self, reason, d):
        super().__init__(reason)
        self.reason = reason
        self.d = d


class _Pattern:
    """``Gn^T Dnn Gn + Gt^T Dtt Gt + Gt^T Dtn Gn`` on the fixed pattern of all contacts
    (entries that cancel are kept), from the (M, 6) column slots of
    :meth:`micro.contact.Contacts.slots`: ``data = Ann Dnn + Att Dtt + Atn Dtn``, sparse
    matrix-vector products.  ``upper``: only the upper triangle (symmetric matrices,
    ``Dtn = 0``), as PARDISO's Cholesky reads it."""

    def __init__(self, cols, gn, gt, n, upper=False, gs=None):
        M = len(cols)
        a, b = np.meshgrid(np.arange(6), np.arange(6), indexing="ij")
        a, b = a.ravel(), b.ravel()
        R, C = cols[:, a], cols[:, b]
        ok = (R >= 0) & (C >= 0)
        if upper:
            ok &= R <= C
        keys = (R * n + C)[ok]
        contact = np.broadcast_to(np.arange(M)[:, None], R.shape)[ok]
        vnn, vtt, vtn = ((gn[:, a] * gn[:, b])[ok], (gt[:, a] * gt[:, b])[ok], (gt[:, a] * gn[:, b])[ok])
        vss = None if gs is None else (gs[:, a] * gs[:, b])[ok]
        uniq, inv = np.unique(np.concatenate([keys, np.arange(n, dtype=np.int64) * (n + 1)]), return_inverse=True)
        inv = inv[:len(keys)]
        self.n, self.nnz = n, len(uniq)
        rows = uniq // n
        self.indices = (uniq % n).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(np.int32)
        shape = (len(uniq), M)
        self.Ann = sp.csr_matrix((vnn, (inv, contact)), shape=shape)
        self.Att = sp.csr_matrix((vtt, (inv, contact)), shape=shape)
        self.Atn = None if upper else sp.csr_matrix((vtn, (inv, contact)), shape=shape)
        # the geometric stiffness Gs^T diag(w) Gs (micro.buckling) on the same pattern: Gs
        # has the slots of Gn (the translations)
        self.Ass = None if vss is None else sp.csr_matrix((vss, (inv, contact)), shape=shape)
        self.diag = np.searchsorted(uniq, np.arange(n, dtype=np.int64) * (n + 1))
        self.upper = upper

    def matrix(self, dnn, dtt, dtn=None, dss=None):
        data = self.Ann @ dnn + self.Att @ dtt
        if dtn is not None:
            data += self.Atn @ dtn
        if dss is not None:
            data += self.Ass @ dss
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))

    def full(self, U):
        """The whole symmetric matrix of an upper triangle from :meth:`matrix`."""
        return (U + U.T - sp.diags(U.data[self.diag])).tocsr()


class CoulombIncrements:
    """The increment solver of one contact network (module docstring).

    Parameters
    ----------
    Gn, Gt : (M, n) CSR
        Normal extension and tangential relative displacement of the contacts in the solve
        per dof (:meth:`micro.contact.Contacts.matrices`, restricted).
    cols, gn, gt : (M, 6)
        Their column slots and coefficients (:meth:`micro.contact.Contacts.slots`).
    kn, kt : float
        Contact stiffnesses (weights per diameter; ``kt >= 0``).
    mu : (M,)
        Coulomb coefficients.
    fn0 : (M,)
        Normal forces at zero displacement (the pre-stress; tension positive, <= 0).
    tol : float
        Accepted largest unbalanced force or torque (absolute).
    fnorm : float
        Norm of the load, the scale of ``gamma``.
    solver : {"auto", "pardiso", "splu"}
    max_move : float
        A Tresca or Newton iterate moving a particle further than this from the start of the
        increment (diameters) is taken as a mechanism.
    Gs, gs : (M, n) CSR and (M, 6), optional
        The transverse relative translation of the contacts (:func:`micro.buckling.transverse_slots`):
        with them the increments can carry the initial-stress stiffness (:meth:`set_geometric`).
    """

    def __init__(self, Gn, Gt, cols, gn, gt, kn, kt, mu, fn0, tol, fnorm, solver="auto", max_move=1.0,
                 max_outer=40, Gs=None, gs=None):
        self.Gn, self.Gt = Gn, Gt
        self.GnT, self.GtT = Gn.T.tocsr(), Gt.T.tocsr()
        self.kn, self.kt, self.mu, self.fn0 = float(kn), float(kt), mu, fn0
        self.n = Gn.shape[1]
        self.tol, self.fnorm, self.max_move, self.max_outer = tol, fnorm, max_move, max_outer
        self._cols, self._gn, self._gt, self._gs = cols, gn, gt, gs
        self.Gs = Gs
        self.GsT = None if Gs is None else Gs.T.tocsr()
        # the geometric term of the current increment (set_geometric): weights f_n / l and
        # the transverse forces at its start; None: the geometrically linear model
        self._geo_w = self._geo_g = None
        self.hess = _Pattern(cols, gn, gt, self.n, upper=True, gs=gs)
        self._jac = None
        self.sym_method = resolve(solver, self.n, use="one_sided")
        self.solver = solver
        self._sym = self._gen = None
        # per matrix kind (symmetric, general): the coefficients factorised and the
        # low-rank update on top of them (:meth:`_updated`)
        self._base = {True: None, False: None}
        self._lr = {True: None, False: None}
        self._gamma_at = None
        self.rank_max = RANK_MAX
        self.counters = dict(iterations=0, tresca=0, coupled=0, outer=0, factorizations=0, cycles=0,
                             mechanisms=0, updates=0, columns=0, newton_cycles=0,
                             near_cycles=0)
        # seconds: factorisations; all linear solves (factorisations and updates included);
        # the update's new columns (a back-substitution each)
        self.timings = dict(factorize=0.0, solve=0.0, columns=0.0)

    # ------------------------------------------------------------------ the contact law
    def forces(self, u, u_p, xi_p):
        """Return mapping at ``u`` from ``(u_p, xi_p)``: ``(fn, ft, xi, state, sign)``."""
        fn_tr = self.fn0 + self.kn * (self.Gn @ u)
        closed = fn_tr < 0.0
        fn = np.where(closed, fn_tr, 0.0)
        xi_tr = np.where(closed, xi_p + self.Gt @ (u - u_p), 0.0)
        ft_tr = -self.kt * xi_tr
        cap = -self.mu * fn
        slip = closed & (np.abs(ft_tr) > cap)
        sign = np.sign(ft_tr)
        ft = np.where(slip, sign * cap, ft_tr)
        xi = np.where(slip, -ft / self.kt if self.kt > 0 else 0.0, xi_tr)
        state = np.where(closed, np.where(slip, SLIP, STICK), OPEN).astype(np.int8)
        return fn, ft, xi, state, sign

    def residual(self, f, fn, ft):
        """Unbalanced generalised force ``f - Gn^T f_n + Gt^T f_t``."""
        return f - self.GnT @ fn + self.GtT @ ft

    def set_geometric(self, w, g_p):
        """The initial-stress term of the next increments (:mod:`micro.buckling`): weights
        ``w = f_n / l`` (M,) of the pre-stress and the transverse forces ``g_p`` (M,) at the
        increment's start; ``w = None`` switches it off.  The factorisations are renewed
        (their matrices change by ``Gs^T diag(w) Gs``)."""
        if w is not None and self.Gs is None:
            raise ValueError("set_geometric: the solver was built without Gs")
        changed = (w is None) != (self._geo_w is None) or (w is not None and not np.array_equal(w, self._geo_w))
        self._geo_w = None if w is None else np.asarray(w, dtype=np.float64).copy()
        self._geo_g = None if w is None else np.asarray(g_p, dtype=np.float64).copy()
        if changed:
            self._base = {True: None, False: None}

    def transverse(self, u, u_p):
        """(M,) transverse forces ``g = g_p - w Gs (u - u_p)`` at ``u`` (zeros without the term)."""
        if self._geo_w is None:
            return np.zeros(self.Gn.shape[0])
        return self._geo_g - self._geo_w * (self.Gs @ (u - u_p))

    def _geo_force(self, u, u_p):
        """``Gs^T g``: the generalised force of the transverse forces (0 without the term)."""
        if self._geo_w is None:
            return 0.0
        return self.GsT @ self.transverse(u, u_p)

    def caps(self, u):
        """``mu |f_n|`` of the normal forces at ``u`` (0 on open contacts)."""
        return -self.mu * np.minimum(self.fn0 + self.kn * (self.Gn @ u), 0.0)

    # ------------------------------------------------------------------ factorisations
    def _factor_sym(self, dn, dt):
        t = time.perf_counter()
        U = self.hess.matrix(dn, dt, dss=self._geo_w)
        if self.sym_method == "pardiso":
            if self._sym is None:
                # with the geometric term the matrix may be indefinite (a buckling state)
                self._sym = PardisoFactor(U, upper=True, reuse=True, definite=self.Gs is None)
            else:  # the fixed-pattern assembly guarantees the pattern
                self._sym.refactor(U, upper=True, same_pattern=True)
        else:
            self._sym = factorize(self.hess.full(U), self.sym_method, use="one_sided")
        self.counters["factorizations"] += 1
        self.timings["factorize"] += time.perf_counter() - t
        return self._sym

    def _factor_general(self, dnn, dtt, dtn):
        t = time.perf_counter()
        if self._jac is None:
            self._jac = _Pattern(self._cols, self._gn, self._gt, self.n, gs=self._gs)
        J = self._jac.matrix(dnn, dtt, dtn, dss=self._geo_w)
        if self._gen is None:
            # PARDISO's nonsymmetric refactorisation where the Cholesky is PARDISO's too
            # (SuperLU with partial pivoting is several times slower at 7e3 unknowns)
            self._gen = factorize_general(J, "pardiso" if self.sym_method == "pardiso" else self.solver)
        elif self._gen.method == "pardiso":
            self._gen.refactor(J, same_pattern=True)
        else:
            self._gen.refactor(J)
        self.counters["factorizations"] += 1
        self.timings["factorize"] += time.perf_counter() - t
        return self._gen

    def _updated(self, sym, coef, b):
        """``b`` solved with the matrix of ``coef = (dnn, dtt, dtn)`` as a low-rank update of
        the last factorised one, or None when the update needs more than ``rank_max``
        columns (the caller refactorises).

        The difference of the coefficients is ``Gn^T dnn Gn + Gt^T (dtn Gn + dtt Gt)``: a
        column ``Gn_c^T`` for each contact whose ``dnn`` differs (it opened or closed) and a
        column ``Gt_c^T`` for each whose ``dtt`` or ``dtn`` differs, so a contact that
        changes between stick and slip (or its slip sign) costs one column, one that opens
        or closes two.  With ``L`` those columns and ``R^T`` the matching rows
        (``dnn_c Gn_c``, ``dtn_c Gn_c + dtt_c Gt_c``) the matrix is ``A0 + L R^T`` and
        (Woodbury)::

            x = y - Z v,   y = A0^-1 b,   Z = A0^-1 L,   (I + R^T Z) v = R^T y.

        ``Z`` is kept for the columns already met since the factorisation (a contact that
        changes again only changes ``R``): each new column costs one solve."""
        base, lr = self._base[sym], self._lr[sym]
        if base is None:
            return None
        dn, dt, dtn = (c - c0 for c, c0 in zip(coef, base))
        F = self._sym if sym else self._gen
        need_n = np.flatnonzero(dn != 0)
        need_t = np.flatnonzero((dt != 0) | (dtn != 0))
        if not len(need_n) and not len(need_t):
            return F.solve(b)
        k = lr["k"]
        new_n = np.setdiff1d(need_n, lr["contact"][:k][~lr["tangential"][:k]], assume_unique=True)
        new_t = np.setdiff1d(need_t, lr["contact"][:k][lr["tangential"][:k]], assume_unique=True)
        m = len(new_n) + len(new_t)
        if k + m > self.rank_max:
            return None
        if m:
            L = sp.vstack([self.Gn[new_n], self.Gt[new_t]], format="csr").T.toarray()
            t = time.perf_counter()
            lr["Z"][:, k:k + m] = F.solve(L).reshape(self.n, -1)
            self.timings["columns"] += time.perf_counter() - t
            self.counters["columns"] += m
            lr["contact"][k:k + m] = np.concatenate([new_n, new_t])
            lr["tangential"][k:k + m] = np.arange(m) >= len(new_n)
            k = lr["k"] = k + m
            c = lr["contact"][:k]
            lr["Gn"], lr["Gt"] = self.Gn[c], self.Gt[c]
            # the rows of the columns' contacts on Z (k x k): the capacitance matrix below
            # is then two row scalings, no sparse product per solve
            lr["GnZ"], lr["GtZ"] = lr["Gn"] @ lr["Z"][:, :k], lr["Gt"] @ lr["Z"][:, :k]
        c, tan, Z = lr["contact"][:k], lr["tangential"][:k], lr["Z"][:, :k]
        # R^T = diag(wn) Gn_c + diag(wt) Gt_c: a column of Gn (opened or closed) carries
        # dnn, one of Gt the tangential row dtn Gn_c + dtt Gt_c
        wn = np.where(tan, dtn[c], dn[c])
        wt = np.where(tan, dt[c], 0.0)
        y = F.solve(b)
        cap = np.eye(k) + wn[:, None] * lr["GnZ"] + wt[:, None] * lr["GtZ"]
        v = np.linalg.solve(cap, wn * (lr["Gn"] @ y) + wt * (lr["Gt"] @ y))
        self.counters["updates"] += 1
        return y - Z @ v

    def linear_solve(self, dn, dt, dtn, b):
        """Solve ``(Gn^T Dn Gn + Gt^T Dt Gt + Gt^T Dtn Gn) x = b``: the Cholesky (``dtn`` None:
        symmetric) or the LU, refactorised numerically on their fixed patterns, or a
        low-rank update of the last one (:meth:`_updated`)."""
        t = time.perf_counter()
        sym = dtn is None
        coef = (dn, dt, np.zeros_like(dn) if sym else dtn)
        try:
            x = self._updated(sym, coef, b) if self.rank_max > 0 else None
            if x is None:
                F = self._factor_sym(dn, dt) if sym else self._factor_general(dn, dt, dtn)
                self._base[sym] = tuple(c.copy() for c in coef)
                # the update's columns in place (Fortran order: the first k columns are
                # one contiguous block)
                r = max(self.rank_max, 0)
                self._lr[sym] = {"k": 0, "contact": np.zeros(r, dtype=np.int64), "tangential": np.zeros(r, dtype=bool),
                                 "Z": np.zeros((self.n, r), order="F"), "Gn": None, "Gt": None}
                x = F.solve(b)
            return x
        except SingularStiffnessError:
            self._base[sym] = None
            raise
        except np.linalg.LinAlgError as err:
            raise SingularStiffnessError(f"a singular low-rank update ({err})") from err
        finally:
            self.timings["solve"] += time.perf_counter() - t

    def _gamma(self, r):
        # kept while the residual stays in its band: the matrices of successive steps then
        # differ only where contacts changed state, a low-rank update of one factorisation
        g = min(max(REGULARISATION * float(np.sqrt(_dot(r, r))) / self.fnorm, EPS_REG), GAMMA_MAX)
        if self._gamma_at is None or not self._gamma_at / GAMMA_BAND <= g <= self._gamma_at * GAMMA_BAND:
            self._gamma_at = g
        return self._gamma_at

    def _moved(self, d):
        return float(np.max(np.hypot(d[0::3], d[1::3]), initial=0.0))

    # ------------------------------------------------------------------ Tresca
    def tresca(self, f, x, u_p, xi_p, g):
        """Minimise the frozen-cap energy ``E_g`` from ``x``: semismooth Newton with the
        exact line search.  Returns the minimiser (gradient below ``tol``)."""
        self.counters["tresca"] += 1
        kn, kt = self.kn, self.kt
        b = g / kt if kt > 0 else np.zeros_like(g)
        e0 = self.fn0 / kn
        for _ in range(TRESCA_ITERATIONS):
            e = e0 + self.Gn @ x
            xi = xi_p + self.Gt @ (x - u_p)
            closed = e < 0
            stick = np.abs(xi) < b
            grad = kn * (self.GnT @ np.minimum(e, 0.0)) + self.GtT @ (kt * np.clip(xi, -b, b)) - f \
                - self._geo_force(x, u_p)
            if np.abs(grad).max(initial=0.0) <= self.tol:
                return x
            gamma = self._gamma(grad)
            dn = np.where(closed, kn, gamma * kn)
            dt = np.where(stick, kt, gamma * kn)
            try:
                d = -self.linear_solve(dn, dt, None, grad)
            except SingularStiffnessError as err:
                raise IncrementFailure("singular", np.zeros(self.n)) from err
            self.counters["iterations"] += 1
            if not np.all(np.isfinite(d)):
                raise IncrementFailure("singular", np.zeros(self.n))
            alpha = self._energy_alpha(f, x, u_p, xi_p, g, d)
            x = x + alpha * d
            if self._moved(x - u_p) > self.max_move:
                self.counters["mechanisms"] += 1
                raise IncrementFailure("mechanism", x - u_p)
        return x

    # ------------------------------------------------------------------ coupled Newton
    def _energy_alpha(self, f, x, u_p, xi_p, g, d):
        """Exact minimiser in ``(0, 1]`` of the frozen-cap energy ``E_g(x + alpha d)``
        (convex and piecewise quadratic along the line: :func:`core.piecewise.line_search`)."""
        kn, kt = self.kn, self.kt
        b = g / kt if kt > 0 else np.zeros_like(g)
        e = self.fn0 / kn + self.Gn @ x
        xi = xi_p + self.Gt @ (x - u_p)
        cn, ct_ = self.Gn @ d, self.Gt @ d
        # phi'(a) = kn Gn d . min(e + a Gn d, 0) + kt Gt d . clip(xi + a Gt d, -b, b) - f.d,
        # the clip written as xi - min(b - xi, 0) + min(b + xi, 0) (weights -kt: convex in sum)
        if kt > 0:
            ee = np.concatenate([e, b - xi, b + xi])
            cc = np.concatenate([cn, -ct_, ct_])
            kk = np.concatenate([np.full(len(e), kn), np.full(2 * len(xi), -kt)])
            quad, lin = kt * _dot(ct_, ct_), kt * _dot(xi, ct_) - _dot(f, d)
        else:
            ee, cc, kk = e, cn, np.full(len(e), kn)
            quad, lin = 0.0, -_dot(f, d)
        if self._geo_w is not None:
            # the geometric energy sum w (Gs du)^2 / 2 - g_p . Gs du (du = x - u_p): a
            # quadratic, concave where w < 0 (the line search needs phi convex along d, which
            # holds while the tangent is definite: micro.buckling's check)
            cs = self.Gs @ d
            quad += _dot(self._geo_w * cs, cs)
            lin -= _dot(self.transverse(x, u_p), cs)
        return line_search(ee, cc, kk, quad, lin)

    def coupled(self, f, x, u_p, xi_p, iterations, stop_cycles=False):
        """Semismooth Newton on the return-mapping residual (the full Coulomb problem) from
        ``x``: ``(state dict or None, last x, states)``.

        Each step solves with the generalised Jacobian of the current contact states
        (``Gn^T Dnn Gn + Gt^T Dtt Gt + Gt^T (mu s kn) Gn``: the cap moves with the normal
        force).  The full step is kept when it at least halves the residual norm (near the
        solution: quadratic convergence).  Otherwise the step length is the exact
        minimiser of the frozen-cap energy ``E_g`` with the caps ``g = mu |f_n|`` of the
        current iterate, whose gradient there is minus the residual: the coupled direction
        when it descends ``E_g``, else the Tresca Newton direction (symmetric matrix, always
        a descent direction).  Measured on the paper's packing: an Armijo backtracking on
        the residual norm instead stalls at steps of 1e-5 where a particle's contacts all
        slip (its rotation has no stiffness in the Jacobian, the regularised step spins it),
        while the energy's line search stops such a step where the contacts reach their
        caps.

        ``stop_cycles``: stop (unconverged) at an iterate that repeats an earlier one
        (:data:`CYCLE_RTOL`: the equations are piecewise linear, so a full Newton step from
        any point of a piece lands on one point, and an iteration back at an iterate it
        has met goes round the same cycle to the end of its budget), at a near-cycle
        (:data:`CYCLE_VISITS`) or after :data:`CRAWL` crawling steps (module docstring)."""
        kn, kt = self.kn, self.kt
        kept = None   # the forces and residual of an accepted full step (its trial)
        last = None   # the residual norm, states, slip signs and coefficients of the last step
        seen = {}     # residual norms of the iterates met, per set of states and slip signs
        entered, entry = {}, None   # residual norms where each set was entered; the last set
        crawl, damped = 0, False   # crawling steps in a row; the last step was damped
        for it in range(iterations + 1):
            if kept is None:
                fn, ft, xi, st, sg = self.forces(x, u_p, xi_p)
                R = self.residual(f, fn, ft) + self._geo_force(x, u_p)
            else:
                (fn, ft, xi, st, sg), R = kept
                kept = None
            if np.abs(R).max(initial=0.0) <= self.tol:
                return dict(u=x, fn=fn, ft=ft, xi=xi, state=st, g=self.transverse(x, u_p),
                            unbalanced=float(np.abs(R).max(initial=0.0))), x, st
            if it == iterations:
                break
            rn = float(np.sqrt(_dot(R, R)))
            if stop_cycles and (CYCLE_RTOL > 0 or CYCLE_VISITS > 0):
                key = (st.tobytes(), np.where(st == SLIP, sg, 0).astype(np.int8).tobytes())
                met = seen.setdefault(key, [])
                if CYCLE_RTOL > 0 and any(abs(rn - r) <= CYCLE_RTOL * rn for r in met):
                    self.counters["newton_cycles"] += 1
                    break
                met.append(rn)
                if key != entry:
                    # entered this set of states again (a step inside one set is a damped
                    # step, the crawl's business): a near-cycle when the residual norms of its
                    # last CYCLE_VISITS entries lie within a factor 1 / CYCLE_FALL and this
                    # one is no new low (an iteration that comes back lower converges, if
                    # slowly: measured on a 31 x 11 packing at 30 degrees)
                    came = entered.setdefault(key, [])
                    window = came[len(came) + 1 - CYCLE_VISITS:] if CYCLE_VISITS > 1 else []
                    if (0 < CYCLE_VISITS <= len(came) + 1 and rn >= min(window, default=0.0)
                            and min(window + [rn]) > CYCLE_FALL * max(window + [rn])):
                        self.counters["near_cycles"] += 1
                        break
                    came.append(rn)
                    entry = key
            if (last is not None and rn <= CHORD * last[0] and np.array_equal(st, last[1])
                    and np.array_equal(sg, last[2])):
                # the states of the last step and a residual that fell by CHORD or more:
                # its matrix again (a chord step, one back-substitution), not a
                # refactorisation for the regularisation of the smaller residual
                dnn, dtt, dtn = last[3]
            else:
                gamma = self._gamma(R)
                dnn = np.where(st != OPEN, kn, gamma * kn)
                dtt = np.where(st == STICK, kt, gamma * kn)
                dtn = np.where(st == SLIP, self.mu * sg * kn, 0.0)
            same = last is not None and np.array_equal(st, last[1]) and np.array_equal(sg, last[2])
            crawl = crawl + 1 if damped and same and rn > (1.0 - CRAWL_FALL) * last[0] else 0
            if stop_cycles and 0 < CRAWL <= crawl:
                self.counters["newton_cycles"] += 1
                break
            last = (rn, st, sg, (dnn, dtt, dtn))
            try:
                d = self.linear_solve(dnn, dtt, dtn, R)
            except SingularStiffnessError:
                break
            self.counters["iterations"] += 1
            self.counters["coupled"] += 1
            if not np.all(np.isfinite(d)):
                break
            y = x + d
            trial = self.forces(y, u_p, xi_p)
            Ry = self.residual(f, trial[0], trial[1]) + self._geo_force(y, u_p)
            accepted = float(np.sqrt(_dot(Ry, Ry))) <= FULL_STEP * rn
            damped = not accepted
            if accepted:
                x, kept = y, (trial, Ry)
            a = 1.0
            for _ in range(0 if accepted or self.n < BACKTRACK_FROM else BACKTRACK):
                # a fraction of the step that lowers the residual norm enough (where the
                # energy's line search is held back by a few kinks of a large network)
                a *= 0.5
                y = x + a * d
                trial = self.forces(y, u_p, xi_p)
                Ry = self.residual(f, trial[0], trial[1]) + self._geo_force(y, u_p)
                if float(np.sqrt(_dot(Ry, Ry))) <= (1.0 - BACKTRACK_SLOPE * a) * rn:
                    x, kept, accepted = y, (trial, Ry), True
                    break
            if not accepted:
                if _dot(R, d) <= 0.0:
                    # the Tresca Newton direction of E_g at x (the stick set of its caps)
                    try:
                        d = self.linear_solve(dnn, dtt, None, R)
                    except SingularStiffnessError:
                        break
                    self.counters["iterations"] += 1
                    if not np.all(np.isfinite(d)):
                        break
                x = x + self._energy_alpha(f, x, u_p, xi_p, -self.mu * fn, d) * d
            if self._moved(x - u_p) > self.max_move:
                self.counters["mechanisms"] += 1
                raise IncrementFailure("mechanism", x - u_p)
        return None, x, st

    @staticmethod
    def _anderson(hist, g, G):
        """Anderson mixing of the cap fixed point ``g <- G(g)`` (memory ``ANDERSON``):
        the plain iteration oscillates where many contacts slip."""
        r = G - g
        hist.append((g.copy(), r))
        del hist[:-ANDERSON - 1]
        if len(hist) < 2 or ANDERSON == 0:
            return G
        dR = np.column_stack([hist[k + 1][1] - hist[k][1] for k in range(len(hist) - 1)])
        dG = np.column_stack([(hist[k + 1][0] + hist[k + 1][1]) - (hist[k][0] + hist[k][1])
                              for k in range(len(hist) - 1)])
        c, *_ = np.linalg.lstsq(dR, r, rcond=1e-10)
        return np.maximum(G - dG @ c, 0.0)

    # ------------------------------------------------------------------ one increment
    def solve(self, f, u_p, xi_p, x0=None, fallback=True):
        """The balanced state at the load ``f`` from ``(u_p, xi_p)``: a dict ``u, fn, ft,
        xi, state, iterations, outer`` or :class:`IncrementFailure`.  ``x0``: the first
        iterate (a predictor; default ``u_p``), whose normal forces give the first caps."""
        it0 = self.counters["iterations"]
        x = u_p.copy() if x0 is None else x0.copy()
        # first the coupled Newton method from the predictor: it ends most increments; the
        # cap fixed point below is the fallback
        # (an attempt whose failure is halved stops at a cycle: same outcome, less work)
        done, x, _ = self.coupled(f, x, u_p, xi_p, NEWTON_ITERATIONS, stop_cycles=not fallback)
        if done is not None:
            done.update(iterations=self.counters["iterations"] - it0, outer=0)
            return done
        if not fallback:
            raise IncrementFailure("no convergence", x - u_p)
        g = self.caps(x)
        seen = set()
        best, stall = np.inf, 0
        last = np.zeros(self.n)
        hist = []
        for outer in range(self.max_outer):
            self.counters["outer"] += 1
            x_t = self.tresca(f, x, u_p, xi_p, g)
            last = x_t - x
            fn, ft, _, st, sg = self.forces(x_t, u_p, xi_p)
            key = (st.tobytes(), (sg * (st == SLIP)).astype(np.int8).tobytes())
            # (measured: trying it only once the states of two successive minimisers agree
            # costs more cap updates than it saves coupled steps)
            done, y, st = self.coupled(f, x_t, u_p, xi_p, POLISH_ITERATIONS)
            if done is not None:
                done.update(iterations=self.counters["iterations"] - it0, outer=outer + 1)
                return done
            g_new = self.caps(x_t)
            # the fixed point of the caps: a set of states met again while the caps have
            # come no closer to their fixed point for STALL updates is a cycle (Anderson
            # mixing is not monotone: a single step back is not one)
            gap = float(np.abs(g_new - g).max(initial=0.0))
            if gap < 0.5 * best:
                best, stall = gap, 0
            else:
                stall += 1
            if key in seen and stall >= STALL:
                self.counters["cycles"] += 1
                raise IncrementFailure("cycling", last)
            seen.add(key)
            x = x_t
            g = self._anderson(hist, g, g_new)
        raise IncrementFailure("no convergence", last)
