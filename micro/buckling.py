r"""The initial-stress (geometric) stiffness of disk contacts and the stability of a state.

The statics of :mod:`micro.friction` are geometrically linear: every contact keeps the
direction ``n`` of its resting line of centres.  This module adds the second-order term
that the linear model leaves out -- the turning of a loaded contact's line of centres --
as a stiffness about the current (accepted) state, and the check whether the tangent
stiffness with it is still positive definite.

Derivation
----------
Conventions of :mod:`micro.contact`: a particle-particle contact ``c`` between ``i`` and
``j`` has the branch vector ``b = x_j - x_i``, its length ``l = |b| = l_i + l_j``, the unit
normal ``n = b / l`` and the tangent ``t = (-n_z, n_x)``; the normal force ``f_n`` is
*tension positive* (a compressed contact has ``f_n < 0``) and the force on ``j`` is
``-f_n n + f_t t``.

*Normal force.*  For disks the normal force is central: it acts along the line of centres
whatever the disks' rotations, so the force on ``j`` is ``F_j = -f_n(l) n(b)`` exactly, with
``f_n(l) = f_n0 + kn (l - l_0)``.  Differentiating, with ``dn/db = (I - n n^T) / l`` and
``dl/db = n^T``::

    -dF_j/db = kn n n^T + (f_n / l) (I - n n^T) .

The first term is the linear model's (``kn Gn^T Gn``); the second is the initial-stress
stiffness, on the relative translation only (``b`` does not depend on the rotations)::

    K_g = sum_c (f_n,c / l_c) Gs_c^T Gs_c ,     Gs_c u = t . (u_j - u_i) ,

the symmetric Hessian of ``sum_c (f_n,c / l_c) (t . (u_j - u_i))^2 / 2``: the energy of the
normal force over the transverse relative displacement ``s``, which turns the line of
centres by ``s / l`` and moves the force ``-f_n s / l`` across it (on ``j`` along ``t``).  A
compressed contact (``f_n < 0``) softens: ``K_g`` is negative semi-definite.  It is exact
to second order for disks (a disk rolling over another: its centre on a circle of radius
``l``, ``-f_n l (1 - cos phi) ~ f_n s^2 / (2 l)`` with ``s = l phi``, the potential of a disk
balanced on another, which rolls off).

*Tangential force.*  ``f_t t`` turns with ``n`` too: ``d(f_t t)/db = -(f_t / l) n t^T``, a
non-symmetric term (the spring's force direction follows the line of centres, a follower
load), and the contact point's levers ``l_i = r_i - overlap / 2`` change with the overlap,
``-f_t dl_i/db = (f_t / 2) n^T`` on the torques.  Both are of order ``|f_t| / l <= mu
|f_n| / l``, and their symmetric part is indefinite (eigenvalues ``+-|f_t| / (2 l)``): they
are the non-conservative part of friction, and friction's own non-conservative tangent
(the cap moving with the normal force) is not part of the stability check either (below).
Kept here is the normal-force term only: symmetric, conservative and exact for disks.  The
split of a contact's stiffness into a constitutive and a geometric part, and the rolling
and contact-curvature terms beside them, are those of the stability analyses of granular
assemblies (Bagi; Kuhn & Chang); which of their terms those papers keep for disks was not
checked against them here.

*Walls and the floor* are planes: a disk on a plane has the fixed normal of the plane (the
contact point is the disk's surface point facing it whatever the disk's position along the
plane, and its rotation), so ``n`` does not turn and the geometric stiffness of a wall
contact is zero; its tangential force keeps the plane's direction and the lever ``r`` of
:mod:`micro.contact`.

The incremental model
---------------------
Per load increment the pre-stress is that of the last accepted state (an
updated-Lagrangian-lite model): ``w_c = f_n,c / l_c`` of its closed particle contacts,
fixed over the increment, and the transverse forces it has built up so far, ``g_p``.  Over
the increment from ``u_p`` the transverse force of contact ``c`` (on ``j`` along ``t``, through
the centres: no torque) is ``g = g_p - w Gs (u - u_p)`` and the generalised force
``Gs^T g`` joins the balance; the Jacobian gains ``K_g = Gs^T diag(w) Gs``.  The model stays
linear in the geometry (the contacts' ``n``, ``t`` and levers are the resting ones).

Stability
---------
A state is stable when the symmetric tangent of its closed contacts is positive definite::

    K = Gn^T kn Gn  (closed)  +  Gt^T kt Gt  (sticking)  +  K_g  (its normal forces),

slipping contacts with their tangential stiffness at zero: the Hessian of the frozen-cap
energy the increment minimises (:mod:`micro.coulomb`) plus the geometric stiffness.  (The
tangent of a slipping contact with the cap moving with the normal force,
``Gt^T (mu s kn) Gn``, has a symmetric part that is indefinite on its own contact:
Hill's second-order work criterion with non-associated friction flags every slip;
not checked.)  Closed contacts stay closed under a small perturbation (their ``f_n <
0``), so positive definiteness on them is the local condition; an open contact carries
nothing.  A negative eigenvalue means an incremental displacement that lowers the energy:
the packing buckles there, whatever the increments.  Zero eigenvalues (a disk whose
contacts all slip turning freely, a disk rolling on the floor) are neutral:
:data:`STABILITY_TOL` of ``kn`` is the margin below zero that counts as negative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from core import checks
from core.linsolve import PardisoFactor, SingularStiffnessError, have_pardiso

from .contact import Contacts
from .coulomb import OPEN, STICK, _Pattern

#: An eigenvalue of the tangent below ``-STABILITY_TOL * kn`` is negative (weights per
#: diameter per kn): zero modes (free rotations of slipping disks) sit at round-off, and a
#: state one increment past a bifurcation at about the load times the increment over ``l``.
STABILITY_TOL = 1e-7
#: the tangent is factorised densely up to this many unknowns when PARDISO is absent
DENSE_UP_TO = 3000


def transverse_slots(ct: Contacts, sel=None, dof_of=None):
    """Column slots and coefficients of ``Gs``: ``s = t . (u_j - u_i)``, the transverse
    relative translation of the centres (``Gt`` of :meth:`Contacts.slots` without its
    rotation terms).  Returns ``cols`` (M, 6) and ``gs`` (M, 6), as ``Contacts.slots``."""
    cols, _, gt = ct.slots(sel, dof_of)
    gs = gt.copy()
    gs[:, 2] = 0.0
    gs[:, 5] = 0.0
    return cols, gs


def geometric_weights(ct: Contacts, fn, closed, sel=None) -> np.ndarray:
    """``w = f_n / l`` (weights per diameter; <= 0 in compression) of the contacts ``sel``
    (default all): closed particle contacts only, 0 on walls (planes do not turn) and open
    contacts.  ``fn`` and ``closed`` are given per selected contact."""
    sel = np.arange(ct.n_contacts) if sel is None else np.asarray(sel)
    l = ct.li[sel] + ct.lj[sel]
    pair = ~ct.wall[sel]
    return np.where(pair & np.asarray(closed, dtype=bool), np.asarray(fn, dtype=np.float64) / np.where(pair, l, 1.0),
                    0.0)


def geometric_stiffness(Gs, w) -> sp.csr_matrix:
    """``K_g = Gs^T diag(w) Gs`` (n, n), symmetric, negative semi-definite where ``w <= 0``."""
    return (Gs.T @ sp.diags(w) @ Gs).tocsr()


def tangent(Gn, Gt, state, kn, kt, Gs=None, w=None) -> sp.csr_matrix:
    """The symmetric tangent of a state (module docstring): closed contacts with ``kn``,
    sticking ones with ``kt``, slipping ones without tangential stiffness, plus ``K_g`` of
    the weights ``w`` when given.  ``state`` per contact (:data:`micro.coulomb.OPEN`, ...)."""
    state = np.asarray(state)
    K = Gn.T @ sp.diags(np.where(state != OPEN, float(kn), 0.0)) @ Gn
    K = K + Gt.T @ sp.diags(np.where(state == STICK, float(kt), 0.0)) @ Gt
    if Gs is not None and w is not None:
        K = K + geometric_stiffness(Gs, w)
    return ((K + K.T) * 0.5).tocsr()


def _negative_pivots(A) -> int:
    """The number of negative eigenvalues of the symmetric ``A``, or 0/1 (definite or not)."""
    n = A.shape[0]
    if have_pardiso():
        try:
            PardisoFactor(A, definite=True)
            return 0
        except SingularStiffnessError:
            return 1
    if n <= DENSE_UP_TO:
        try:
            np.linalg.cholesky(A.toarray())
            return 0
        except np.linalg.LinAlgError:
            return 1
    # Sylvester: the signs of the pivots of a symmetric LDL^T (SuperLU in symmetric mode,
    # diagonal pivots only)
    lu = spla.splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                   options={"SymmetricMode": True})
    return int(np.sum(lu.U.diagonal() < 0))


def _square(name, K, n=None) -> sp.csr_matrix:
    """``K`` as a square sparse float64 matrix (of size ``n`` when given) with finite entries,
    or a ``ValueError`` naming it."""
    if not sp.issparse(K):
        raise ValueError(f"{name} must be a scipy.sparse matrix (micro.buckling.tangents gives them), "
                         f"got {type(K).__name__}")
    K = sp.csr_matrix(K, dtype=np.float64)
    if K.shape[0] != K.shape[1] or (n is not None and K.shape[0] != n):
        want = "square" if n is None else f"{n} x {n}"
        raise ValueError(f"{name} must be {want}, got shape {K.shape}")
    if not np.all(np.isfinite(K.data)):
        raise ValueError(f"{name} must have finite entries (no NaN or infinity)")
    return K


def is_stable(K, kn) -> bool:
    """Whether the symmetric tangent ``K`` has no eigenvalue below ``-STABILITY_TOL kn``."""
    K = _square("K", K)
    kn = checks.positive("kn", kn)
    n = K.shape[0]
    if n == 0:
        return True
    shift = STABILITY_TOL * float(kn)
    return _negative_pivots((K + shift * sp.identity(n, format="csr")).tocsr()) == 0


def lowest_mode(K, kn):
    """The lowest eigenvalue and its unit eigenvector of the symmetric ``K`` (n, n).

    Shift-invert Lanczos at a shift just below the eigenvalue, found by bisection with
    definiteness tests from the Gershgorin bound (where ``K - sigma I`` is certainly
    definite) up to 0; meant for an indefinite tangent (it is called once, when the check
    fires)."""
    n = K.shape[0]
    absK = abs(K)
    lo = float(np.min(K.diagonal() - (np.asarray(absK.sum(axis=1)).ravel() - abs(K.diagonal()))))
    lo = min(lo, -STABILITY_TOL * kn) * 1.01
    hi = -STABILITY_TOL * float(kn)
    eye = sp.identity(n, format="csr")
    for _ in range(40):  # K - lo I definite, K - hi I not
        mid = 0.5 * (lo + hi)
        if _negative_pivots((K - mid * eye).tocsr()) == 0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-3 * abs(hi):
            break
    if n <= 3:
        vals, vecs = np.linalg.eigh(K.toarray())
        return float(vals[0]), vecs[:, 0]
    sigma = lo - 1e-3 * abs(lo)
    vals, vecs = spla.eigsh(sp.csc_matrix(K), k=1, sigma=sigma, which="LM")
    return float(vals[0]), vecs[:, 0]


def buckling_factor(K_T, K_g, kn) -> float:
    """The factor ``m`` by which the normal forces of a state would have to grow for its
    tangent ``K_T + m K_g`` to lose definiteness (inf where ``K_g`` has no negative part).

    ``K_T`` the constitutive tangent (:func:`tangent` without ``K_g``), definite up to its
    zero modes: the largest eigenvalue ``1/m`` of ``-K_g v = (1/m) (K_T + eps I) v``
    (``eps`` = :data:`STABILITY_TOL` ``kn``: a zero mode of ``K_T`` that ``K_g`` softens
    gives ``m`` of order ``eps / |K_g|``, i.e. unstable at once).  A measure of how far a
    stable state is from buckling (1: at it).  ``kn`` the packing's normal stiffness
    (weights per diameter, > 0)."""
    K_T = _square("K_T", K_T)
    K_g = _square("K_g", K_g, K_T.shape[0])
    kn = checks.positive("kn", kn)
    n = K_T.shape[0]
    if n == 0 or K_g.nnz == 0 or float(np.abs(K_g.data).max(initial=0.0)) == 0.0:
        return float("inf")
    M = (K_T + STABILITY_TOL * float(kn) * sp.identity(n, format="csr")).tocsc()
    A = (-K_g).tocsc()
    if n <= 3:
        import scipy.linalg as sla

        top = float(sla.eigh(A.toarray(), M.toarray(), eigvals_only=True)[-1])
    else:
        lu = spla.splu(M)
        Minv = spla.LinearOperator((n, n), matvec=lu.solve, dtype=np.float64)
        top = float(spla.eigsh(A, k=1, M=M, Minv=Minv, which="LA", return_eigenvectors=False,
                               tol=1e-6, maxiter=5000)[0])
    return float("inf") if top <= 0 else 1.0 / top


@dataclass(frozen=True)
class Mode:
    """The buckling mode of a state: the lowest eigenvalue of its tangent (weights per
    diameter), the particles that move most in it (largest first), their share of the
    mode's translation, and their row counted from the top (1: the top row)."""

    eigenvalue: float
    particles: np.ndarray
    amplitude: np.ndarray
    rows_from_top: np.ndarray


def describe_mode(vec, live_particles, positions, eigenvalue, share=0.5) -> Mode:
    """The particles of a mode ``vec`` (3 dofs per live particle) whose translation is at
    least ``share`` of the largest, and their rows from the top (triangular row spacing
    ``sqrt(3)/2`` mean diameters below the highest centre)."""
    v = np.asarray(vec).reshape(-1, 3)
    a = np.hypot(v[:, 0], v[:, 1])
    a = a / max(float(a.max(initial=0.0)), 1e-300)
    order = np.argsort(-a, kind="stable")
    keep = order[a[order] >= share]
    p = np.asarray(live_particles)[keep]
    z = np.asarray(positions)[:, 1]
    rows = 1 + np.rint((z.max() - z[p]) / (np.sqrt(3.0) / 2)).astype(np.int64)
    return Mode(float(eigenvalue), p.astype(np.int64), a[keep], rows)


def tangents(sol):
    """``(K_T, K_g)`` (3N, 3N) of a :class:`~micro.friction.PackingSolution`: its constitutive
    tangent (:func:`tangent` of its contact states) and the geometric stiffness of its normal
    forces (rattlers' rows are zero)."""
    # a lattice's solution has neither contacts nor contact states: say so, not an AttributeError
    if not all(hasattr(sol, a) for a in ("network", "contacts", "state", "contact_normal_forces")):
        raise ValueError(f"sol must be a solved packing (a micro.PackingSolution from micro.solve(packing, ...)), "
                         f"got {type(sol).__name__}")
    pk, ct = sol.network, sol.contacts
    N = pk.n_particles
    Gn, Gt = ct.matrices(N)
    cols, gs = transverse_slots(ct)
    Gs = Contacts.csr(cols, gs, 3 * N)
    w = geometric_weights(ct, sol.contact_normal_forces, sol.state != OPEN)
    return tangent(Gn, Gt, sol.state, pk.kn, pk.kt), geometric_stiffness(Gs, w)


class StabilityCheck:
    """:func:`is_stable` for the states of one contact network, assembled on a fixed pattern
    and refactorised numerically (the solve's check after every increment).

    ``cols, gn, gt`` the (M, 6) slots of the contacts in the solve
    (:meth:`micro.contact.Contacts.slots`), ``gs`` those of :func:`transverse_slots`,
    ``n`` the unknowns."""

    def __init__(self, cols, gn, gt, gs, n, kn, kt):
        self.pattern = _Pattern(cols, gn, gt, n, upper=True, gs=gs)
        self.kn, self.kt, self.n = float(kn), float(kt), n
        self._factor = None

    def matrix(self, state, w):
        """The upper triangle (CSR) of the tangent of contact states ``state`` and geometric
        weights ``w``."""
        state = np.asarray(state)
        return self.pattern.matrix(np.where(state != OPEN, self.kn, 0.0), np.where(state == STICK, self.kt, 0.0),
                                   dss=w)

    def __call__(self, state, w) -> bool:
        U = self.matrix(state, w)
        U.data[self.pattern.diag] += STABILITY_TOL * self.kn
        if not have_pardiso():
            return is_stable(self.pattern.full(U) - STABILITY_TOL * self.kn * sp.identity(self.n, format="csr"),
                             self.kn)
        try:
            if self._factor is None:
                self._factor = PardisoFactor(U, upper=True, reuse=True, definite=True)
            else:
                self._factor.refactor(U, upper=True, same_pattern=True)
            return True
        except SingularStiffnessError:
            # a failed factorisation leaves no factor to refactorise: start afresh next time
            self._factor = None
            return False
