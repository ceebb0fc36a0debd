"""Quasi-static frictional statics of a packing of disks.

``micro.solve(pk, ...)`` for a :class:`~micro.packing.Packing`.  Three dofs per
particle (``u_x``, ``u_z``, ``theta``; kinematics in :mod:`micro.contact`), every
contact (particle-particle, floor, side walls) a normal spring ``kn`` that opens when
its force would become tensile and a tangential spring ``kt`` at the contact point,
capped by Coulomb, ``|f_t| <= mu |f_n|``.  Geometrically linear: small displacements
about the resting configuration, whose contact forces (``pk.normal_forces``,
``pk.tangential_forces`` and the wall ones) are the starting state (the overlaps are
not used: the stored forces are the pre-stress).

Contact law over a load increment (backward Euler return mapping), from the state at
the start of the increment (displacement ``u_p``, elastic tangential stretch ``xi_p =
-f_t / kt``) to the trial displacement ``u``::

    f_n = min(0, f_n0 + kn Gn u)                       (open: f_n = f_t = 0, xi = 0)
    f_t* = -kt (xi_p + Gt (u - u_p))                   (trial tangential force)
    f_t = f_t*            if |f_t*| <= mu |f_n|        (stick)
    f_t = mu |f_n| f_t*/|f_t*|   otherwise              (slip: the slip opposes the
                                                        tangential displacement increment)

Balance on every free dof: ``F(lambda) - Gn^T f_n + Gt^T f_t = 0`` (forces and torques),
with the load ``F(lambda)`` = gravity + ``lambda`` times the point force.

Method.  ``lambda`` goes from 0 (the resting state re-balanced under gravity alone: a
packing relaxed by damped dynamics is balanced only to its kinetic-energy criterion) to
1 in ``increments`` equal steps.  Each increment is solved by :mod:`micro.coulomb`, from
the extrapolated displacement of the last increment (the predictor): first by a
semismooth Newton method on the full Coulomb problem (the nonsymmetric generalised
Jacobian ``Gn^T Dnn Gn + Gt^T Dtt Gt + Gt^T (mu s kn) Gn`` of the open, stick and slip
sets of the current iterate -- the slip coupling is the cap's dependence on the normal
force -- globalised by the exact line search of the frozen-cap energy).  Where that has
not converged in its budget, the friction caps ``mu |f_n|`` are frozen and the increment
minimises a convex piecewise-quadratic energy (one-sided normal springs, Huber
tangential terms; semismooth Newton with an exact line search on a Cholesky refactorised
on a fixed pattern), the caps are updated from its normal forces (a fixed point with
Anderson mixing) and coupled Newton steps are tried after each minimisation.  An increment is
accepted when the largest unbalanced force or torque is below ``rtol`` (1e-12) of the
load; the forces are the return mapping of the accepted displacement, so every sticking
contact is inside its cone and every slipping one on it, exactly.

What is refused or reported.  An increment of the requested size on which the coupled
Newton method fails is halved at once (the cap fixed point is tried from a sixteenth of
the requested increment down, :data:`FALLBACK_FROM`: it costs several times more solves
than two half increments); one whose caps do not converge in
``max_iterations`` updates, or whose set of contact states cycles (a set met again with
the caps no closer to their fixed point), is halved (``info["halvings"]``, ``info["cycles"]``), up to
``max_halvings`` times in a row.  If even the smallest increment fails, or a state
moves a particle by more than ``max_displacement`` (where geometric linearity no longer
holds), the load drives a mechanism -- the top row buckling under an oblique force is
the typical case -- and :class:`PackingInstabilityError` names the particles that move.

Every returned state, frictionless or frictional, is then checked as a whole: a disk that
carries load and has lost every contact is a mechanism (refused); one that carries nothing
and has lost every contact is a rattler of that state (displacement zero, listed in
``rattlers``); every other disk must stay within ``max_displacement`` (its centre and its
surface, ``r |theta|``), or the state is refused with ``reason="displacement"``.  The
bound matters most for frictionless packings, which are nearly isostatic: a disk whose
contacts below open (a compressed packing's lid lifting off under a top force) can be left
wedged between two side neighbours, its contacts a degree off the horizontal; the linear
model gives it a vertical stiffness of ``kn sin^2`` of that angle, a balanced answer tens
of diameters away, where the real packing rearranges.  Load on rattlers (their weight, a
top force on the top layer's) is dropped and counted in ``info["dropped_load"]``; a top
force dropped so is named by a :class:`~micro.statics.DroppedLoadWarning`.

With ``stability=True`` every accepted state (the resting one included) is also checked for
stability: the symmetric tangent of its closed contacts plus the initial-stress (geometric)
stiffness of its normal forces must be positive definite (:mod:`micro.buckling`), else the
path is refused with ``cause="buckling"``; ``geometric=True`` puts that stiffness into the
increments (the pre-stress of the last accepted state).

Frictionless packings (``kt = 0`` or ``mu = 0`` everywhere) go to the one-sided active
set of :mod:`micro.active_set` on the contact network (walls as fixed ghost particles,
the resting forces as pre-stress): translations only, path independent.
"""

from __future__ import annotations

import inspect
import time
import warnings
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np
from scipy.spatial import cKDTree

from core import checks
from core.diagnostics import ModelWarning

from . import boundary as bd
from . import buckling as bk
from .active_set import ActiveSetConvergenceError, ActiveSetCyclingError, solve_one_sided
from .contact import Contacts, contact_forces, contacts
from .buckling import transverse_slots
from .coulomb import OPEN, SLIP, STICK, CoulombIncrements, IncrementFailure
from .linsolve import SingularStiffnessError
from .load import point_force
from .network import Network
from .packing import FLOOR, LEFT, RIGHT, TOP, Packing, find_rattlers, rattler_threshold
from .statics import DroppedLoadWarning, LinearSystem, MechanismError
from .statics import solve as statics_solve

#: Start each increment from the extrapolated displacement of the last one.
PREDICTOR = True
#: An increment larger than this fraction of the requested one is halved as soon as the
#: coupled Newton method fails; smaller ones try the cap fixed point first.  Where Newton
#: fails it is stalled (a line search of steps falling to a few per cent while contacts
#: with caps of 1e-3 weights, and disks whose contacts all slip, change state one or two per
#: step), not far from a solution that a smaller increment reaches in a few steps: at 1e5
#: disks the last increment failed in 25 steps, the fixed point on half of it ran 164 steps
#: (15 cap updates) and cycled, a quarter of it took 9 steps (benchmarks/friction.py --big).
#: From an eighth down the fixed point still ran 200-250 steps on single increments of the
#: paper's packing at 30 degrees where one more halving costs a Newton attempt
#: (``benchmarks/friction.py --seeds``, results/friction_seeds.txt).
FALLBACK_FROM = 0.0625

#: the most load increments a solve takes (as micro.relax.relax_load_path)
MAX_INCREMENTS = 10_000
PACKING_FLOORS = ("rigid", "frictionless")
PACKING_WALLS = ("roller", "frictionless", "free")
METHODS = ("auto", "newton")


#: ``info["second_order_force"]`` above which a state is reported as near the limit of the
#: geometrically linear model (:class:`GeometricNonlinearityWarning`).
SECOND_ORDER_WARN = 0.1


class GeometricNonlinearityWarning(ModelWarning):
    """A state inside ``max_displacement`` whose contacts turn far enough that the overlap
    change the linear model leaves out is a sizeable fraction of the load."""


class PackingInstabilityError(MechanismError):
    """The load drives a mechanism of the packing (no nearby static state); a
    :class:`~micro.statics.MechanismError`.

    Attributes
    ----------
    particles : (P,) int
        The particles that move along the mechanism (largest displacement first).
    load_factor : float
        Fraction of the point force reached by the last balanced state.
    reason : str
        ``"displacement"`` (a balanced state moved a particle beyond ``max_displacement``;
        for frictionless packings, solved at the full load at once, ``load_factor`` is 0),
        ``"mechanism"`` also when a loaded particle lost every contact,
        or why the smallest increment failed: ``"mechanism"`` (the frozen-cap energy
        falls without bound: a Newton iterate moved a particle ten times that far),
        ``"cycling"``, ``"no convergence"``, ``"singular"``; ``"buckling"`` (the stability
        check of ``solve(..., stability=True)``: the tangent of an accepted state, with the
        initial-stress stiffness of its contact forces, has a negative eigenvalue).
    cause : str
        Which kind of refusal it is, as far as the solver can know: ``"bound"`` (reason
        ``"displacement"``: the solver converged, a balanced state of the linear model
        exists there, but it moves disks beyond ``max_displacement``, where the model is no
        longer the packing; whether the real packing gives way there, the model cannot
        tell), ``"mechanism"`` (the linear model itself has no state: the frozen-cap energy
        falls without bound, or a loaded disk lost every contact) or ``"solver"``
        (``"cycling"``, ``"no convergence"``, ``"singular"``: the iteration found no
        balanced state even on the smallest increment, which does not show that none
        exists; other solver settings may reach one); from :func:`micro.relax_load_path`
        ``"engine"`` (reason ``"engine: lost disks"``: in the engine's dynamics the packing gave
        way, disks thrown out of the box); ``"buckling"`` (reason ``"buckling"``: a balanced
        state whose tangent stiffness with the initial-stress term of its contact forces is
        not positive definite, :mod:`micro.buckling`: the packing buckles between
        ``load_factor`` and ``target``; ``mode`` says how).
    target : float
        The load fraction of the refused state (``"bound"``) or of the smallest increment
        that failed; ``load_factor`` is the last one accepted.
    accepted : PackingSolution or None
        The last accepted state of a frictional load path (balanced at ``load_factor`` of the
        point force; its ``external_forces`` are that load, ``info["load_factor"]`` says it,
        ``info["force"]``, ``info["angle"]`` the full load refused): what
        :func:`micro.rearrange` hands over to the engine.  None for a refusal under gravity
        alone, of a frictionless packing (solved at once) or of the final checks.
    solution : None
    mode : micro.buckling.Mode or None
        With cause ``"buckling"``: the lowest eigenvalue of the tangent, the particles that
        move most in its mode and their rows from the top.
    """

    CAUSES: ClassVar[dict] = {"displacement": "bound", "mechanism": "mechanism", "cycling": "solver",
                              "no convergence": "solver", "singular": "solver", "engine: lost disks": "engine",
                              "buckling": "buckling"}

    def __init__(self, message, particles, load_factor=0.0, reason="mechanism", solution=None, target=None,
                 mode=None):
        super().__init__(message, particles, load_factor, reason, solution)
        self.cause = self.CAUSES.get(self.reason, "solver")
        self.target = float(self.load_factor if target is None else target)
        self.accepted = None
        self.mode = mode


def _with_accepted(err, state):
    """``err`` carrying the last accepted state of its load path (``err.accepted``)."""
    err.accepted = state
    return err


@dataclass(frozen=True, eq=False)
class PackingSolution:
    """A loaded, balanced state of a packing.

    Per-contact arrays come in the order of :func:`micro.contact.contacts`: the packing's
    bonds (``C``), then its wall contacts (``W``); contacts dropped from the solve (of
    rattlers, or with walls removed) carry zero force and are marked open.

    Attributes
    ----------
    network : Packing
    displacements : (N, 2)
        Displacements from the resting positions (mean diameters; 0 on rattlers).
    rotations : (N,)
        Rotations from the resting state (radians, counter-clockwise in ``(x, z)``).
    contact_normal_forces, contact_tangential_forces : (C + W,)
        Normal force (tension positive, <= 0) and tangential force (on ``j`` along
        ``t``; for walls the force the particle exerts on the wall along ``t``), in mean
        particle weights.
    state : (C + W,) int8
        :data:`OPEN`, :data:`STICK` or :data:`SLIP`.
    friction : (C + W,)
        Coulomb coefficient of every contact in this solve.
    rattlers : (R,) int
        Particles taken out of the solve.
    external_forces : (N, 2)
        The applied loads (gravity and the point force; 0 on rattlers).
    load_particle : int
    contacts : micro.contact.Contacts
    info : dict
        ``method``, ``increments`` (one dict per accepted increment: ``load_factor``,
        ``iterations``, ``open``, ``stick``, ``slip``, ``halvings``, ``residual``, ``cap_updates``,
        ``changed``: the contacts whose state (open, stick, slip) differs from the last
        increment's, 0 for the first, ``lambda = 0``),
        ``iterations`` (total), ``halvings``, ``cycles``, ``factorizations``, ``low_rank_solves``
        (linear solves made as low-rank updates of a factorisation instead), ``low_rank_columns``
        (back-substitutions for the updates' new columns), ``failed_iterations`` and
        ``failed_factorizations`` (the work of attempts that failed and were halved),
        ``newton_cycles`` (attempts stopped early as cycling or crawling, :mod:`micro.coulomb`),
        ``near_cycles`` (attempts stopped early at a near-cycle, ``micro.coulomb.CYCLE_VISITS``),
        ``residual`` (largest unbalanced force or torque over the load), ``max_cone``
        (largest ``|f_t| - mu |f_n|`` over the load, <= 0), ``max_displacement``,
        ``max_rotation``, ``timings`` ...
    """

    network: Packing
    displacements: np.ndarray
    rotations: np.ndarray
    contact_normal_forces: np.ndarray
    contact_tangential_forces: np.ndarray
    state: np.ndarray
    friction: np.ndarray
    rattlers: np.ndarray
    external_forces: np.ndarray
    load_particle: int
    contacts: Contacts
    info: dict = field(default_factory=dict)
    #: (C + W,) transverse forces of the initial-stress term (``solve(..., geometric=True)``,
    #: :mod:`micro.buckling`): on ``j`` along ``t`` through the centres (no torque); None: 0
    contact_transverse_forces: np.ndarray = None

    def __repr__(self):
        # one line: what was solved and how (the arrays are attributes)
        i, pk = self.info, self.network
        counts = {name: int(np.count_nonzero(self.state == code)) for name, code in
                  (("open", OPEN), ("stick", STICK), ("slip", SLIP))}
        load = f"force={i.get('force', 0.0):g} at {i.get('angle', 90.0):g} deg"
        if i.get("gravity"):
            load += f", gravity {i['gravity']:g} per unit mass"
        if i.get("top_force"):
            load += f", top_force {i['top_force']:g}"
        try:
            floor = f"floor force {float(np.sum(self.floor_forces()[1])):.6g}; "
        except Exception:  # a state without floor contacts (a compressed box's lid): no total
            floor = ""
        incs = i.get("increments")
        return (f"PackingSolution({pk.n_particles} disks, {self.contacts.n_contacts} contacts "
                f"({counts['open']} open, {counts['stick']} stick, {counts['slip']} slip), "
                f"{len(self.rattlers)} rattlers; {load}; {floor}"
                f"residual {i.get('residual', float('nan')):.2g}; method={i.get('method', '?')!r}"
                + (f", {len(incs)} increments" if isinstance(incs, list) else "") + ")")

    # ------------------------------------------------------------------ per contact kind
    @property
    def bond_forces(self) -> np.ndarray:
        """(C,) normal forces of the particle-particle contacts, tension positive (<= 0)."""
        return self.contact_normal_forces[:self.contacts.n_pairs]

    @property
    def tangential_forces(self) -> np.ndarray:
        """(C,) tangential forces of the particle-particle contacts (on ``j`` along ``t``)."""
        return self.contact_tangential_forces[:self.contacts.n_pairs]

    @property
    def open_bonds(self) -> np.ndarray:
        """(C,) bool: particle-particle contacts that are open."""
        return self.state[:self.contacts.n_pairs] == OPEN

    @property
    def slipping_bonds(self) -> np.ndarray:
        """(C,) bool: particle-particle contacts that slip."""
        return self.state[:self.contacts.n_pairs] == SLIP

    @property
    def wall_normal_forces(self) -> np.ndarray:
        return self.contact_normal_forces[self.contacts.n_pairs:]

    @property
    def wall_tangential_forces(self) -> np.ndarray:
        return self.contact_tangential_forces[self.contacts.n_pairs:]

    # ------------------------------------------------------------------ reports
    def _wall_force_on_particles(self):
        """(W,) particle, (W, 2) point, (W, 2) force the wall exerts on the particle."""
        ct, m = self.contacts, slice(self.contacts.n_pairs, None)
        F = contact_forces(ct, self.contact_normal_forces, self.contact_tangential_forces)[m]
        return ct.i[m], ct.points(self.network.positions)[m], F, ct.side[m]

    def floor_forces(self):
        """Floor contact forces.

        Returns
        -------
        x : (F,) horizontal position of each floor contact measured from the loaded
            particle (:attr:`Packing.load_x`: of a rearranged packing, where that particle
            rested before the engine moved it), increasing.
        fz : (F,) vertical force the packing exerts on the floor (negative = pressing down).
        """
        p, pts, F, side = self._wall_force_on_particles()
        fl = np.flatnonzero(side == FLOOR)
        fl = fl[np.argsort(pts[fl, 0], kind="stable")]
        return pts[fl, 0] - self.network.load_x, -F[fl, 1]

    def boundary_contacts(self):
        """Every contact with the floor and the walls.

        Returns
        -------
        particle : (M,) int
        point : (M, 2) contact point on the plane.
        force : (M, 2) force the boundary exerts on the particle (normal and tangential).
        """
        p, pts, F, _ = self._wall_force_on_particles()
        return p.astype(np.int64), pts, F

    def _generalised(self):
        N = self.network.n_particles
        Gn, Gt = self.contacts.matrices(N)
        g = -(Gn.T @ self.contact_normal_forces) + Gt.T @ self.contact_tangential_forces
        if self.contact_transverse_forces is not None:
            cols, gs = transverse_slots(self.contacts)
            g = g + Contacts.csr(cols, gs, 3 * N).T @ self.contact_transverse_forces
        g = g.reshape(N, 3)
        g[:, :2] += self.external_forces
        g[self.rattlers] = 0.0
        return g

    def net_forces(self) -> np.ndarray:
        """(N, 2) total force on every particle (contacts + loads): zero in balance."""
        return self._generalised()[:, :2]

    def net_torques(self) -> np.ndarray:
        """(N,) total torque on every particle about its centre: zero in balance."""
        return self._generalised()[:, 2]

    def contact_segments(self):
        """The half-segments of every contact, for the coarse-grained stress.

        Every particle-particle contact gives two segments (from the centre of ``i`` and
        from the centre of ``j`` to the contact point), every wall contact one (from the
        particle's centre to the contact point on the plane); closed contacts only.

        Returns
        -------
        start : (S, 2) the particle centre.
        vector : (S, 2) from the centre to the contact point (the branch vector ``b``).
        force : (S, 2) the full contact force (normal + tangential) that the contact
            partner (particle or wall) exerts *on the particle at* ``start``.

        With ``phi`` the coarse-graining kernel, the Glasser-Goldhirsch contact stress
        (tension positive, in general not symmetric) is

            sigma_ab(r) = sum_segments force_a vector_b int_0^1 ds phi(r - start - s vector),

        which is ``-1/2 sum_{i != j} f_ij,a r_ij,b int ...`` (``f_ij`` on ``i`` from ``j``,
        ``r_ij = x_i - x_j``) with each bond's line split at its contact point, and with
        the wall contacts integrated from the centre to the plane.
        """
        ct = self.contacts
        # the transverse force of the initial-stress term acts along t like f_t (its lever
        # is the branch's, the segments' own)
        tr = 0.0 if self.contact_transverse_forces is None else self.contact_transverse_forces
        F = contact_forces(ct, self.contact_normal_forces, self.contact_tangential_forces + tr)
        closed = self.state != OPEN
        pos = self.network.positions
        pair = closed & ~ct.wall
        wall = closed & ct.wall
        start = np.concatenate([pos[ct.i[pair]], pos[ct.j[pair]], pos[ct.i[wall]]])
        vec = np.concatenate([ct.li[pair, None] * ct.normal[pair], -ct.lj[pair, None] * ct.normal[pair],
                              ct.points(pos)[wall] - pos[ct.i[wall]]])
        force = np.concatenate([F[pair], -F[pair], F[wall]])
        return start.reshape(-1, 2), vec.reshape(-1, 2), force.reshape(-1, 2)


def near_contacts(pk: Packing, gap: float) -> Packing:
    """``pk`` with its open near pairs as contacts: every pair of disks, and every disk and
    wall (floor, side walls, lid), whose surfaces are less than ``gap`` mean diameters apart
    without touching becomes a contact carrying nothing at rest (its forces and tangential
    stretch zero, appended after the packing's own bonds and wall contacts).

    In a solve such a contact is a one-sided spring with that initial gap: open until the
    load closes the gap, then a contact like the others (its tangential spring starting
    from the increment in which it closes).  The geometrically linear model knows only the
    contacts it is given, and a pour with friction leaves arches over gaps of 1e-2 to 5e-2
    diameters (the top layer of the paper's packing rests largely on its side neighbours'
    friction): without its near pairs a load of a few weights finds no support below them.

    Parameters
    ----------
    pk : Packing
    gap : float
        Largest gap, mean diameters, >= 0 (0: ``pk`` itself).

    Returns
    -------
    Packing
        ``meta["near_gap"]``, ``meta["near_pairs"]``, ``meta["near_walls"]``: the bound and the
        numbers of contacts added.
    """
    if not isinstance(pk, Packing):
        raise ValueError(f"pk must be a micro.Packing, got {type(pk).__name__}")
    gap = checks.real("gap", gap, low=0.0, high=1.0)
    if gap == 0.0:
        return pk
    pos, r = np.asarray(pk.positions, dtype=np.float64), np.asarray(pk.radius, dtype=np.float64)
    N = len(r)
    pairs = cKDTree(pos).query_pairs(2.0 * float(r.max()) + gap, output_type="ndarray").astype(np.int64)
    pairs = pairs.reshape(-1, 2)
    g = np.hypot(*(pos[pairs[:, 1]] - pos[pairs[:, 0]]).T) - r[pairs].sum(axis=1)
    b = np.sort(np.asarray(pk.bonds, dtype=np.int64).reshape(-1, 2), axis=1)
    new = pairs[(g > 0) & (g <= gap) & ~np.isin(pairs[:, 0] * N + pairs[:, 1], b[:, 0] * N + b[:, 1])]
    wp0, ws0 = np.asarray(pk.wall_particles, dtype=np.int64), np.asarray(pk.wall_side, dtype=np.int8)
    planes = [(FLOOR, pos[:, 1] - pk.floor_z), (LEFT, pos[:, 0] - pk.left_wall), (RIGHT, pk.right_wall - pos[:, 0])]
    if getattr(pk, "top_wall", None) is not None:
        planes.append((TOP, pk.top_wall - pos[:, 1]))
    wp, ws = [], []
    for side, dist in planes:
        q = np.flatnonzero((dist - r > 0) & (dist - r <= gap))
        q = q[~np.isin(q, wp0[ws0 == side])]
        wp.append(q)
        ws.append(np.full(len(q), side, dtype=np.int8))
    wp, ws = np.concatenate(wp), np.concatenate(ws)
    G, W = len(new), len(wp)

    def more(a, k):
        return np.concatenate([np.asarray(a, dtype=np.float64), np.zeros(k)])

    return replace(
        pk, bonds=np.concatenate([np.asarray(pk.bonds, dtype=np.int64).reshape(-1, 2), new]),
        normal_forces=more(pk.normal_forces, G), tangential_forces=more(pk.tangential_forces, G),
        tangential_displacement=more(pk.tangential_displacement, G),
        wall_particles=np.concatenate([wp0, wp]), wall_side=np.concatenate([ws0, ws]),
        wall_normal_forces=more(pk.wall_normal_forces, W), wall_tangential_forces=more(pk.wall_tangential_forces, W),
        wall_tangential_displacement=more(pk.wall_tangential_displacement, W),
        meta=dict(pk.meta, near_gap=gap, near_pairs=int(G), near_walls=int(W)))


def contact_gaps(pk: Packing, ct: Contacts) -> np.ndarray:
    """(M,) gap of every contact of ``pk`` (mean diameters; > 0: open, <= 0: an overlap):
    between the surfaces of the two disks, or between the disk and its wall's plane."""
    r = np.asarray(pk.radius, dtype=np.float64)
    partner = np.where(ct.wall, 0.0, r[np.where(ct.wall, 0, ct.j)])
    reach = ct.li + ct.lj if ct.reach is None else np.where(ct.wall, ct.reach, ct.li + ct.lj)
    return reach - r[ct.i] - partner


def resting_state(pk: Packing) -> PackingSolution:
    """The resting state of a packing as a solution (no load added, no displacement):
    its contact forces as the engine left them, its weight as the external force, the
    lid of a compressed packing among the wall contacts.  What the tools that read a
    solution (force chains, coarse-graining) read of an unloaded packing.

    ``info["residual"]`` is the largest unbalanced force or torque over the largest
    weight or contact force (the engine's rest tolerance, not round-off)."""
    if not isinstance(pk, Packing):
        raise ValueError(f"pk must be a micro.Packing, got {type(pk).__name__}")
    ct = contacts(pk)
    fn = np.concatenate([pk.normal_forces, pk.wall_normal_forces]).astype(np.float64)
    ft = np.concatenate([pk.tangential_forces, pk.wall_tangential_forces]).astype(np.float64)
    mu = np.where(ct.side < 0, pk.friction, pk.wall_friction).astype(np.float64)
    state = np.where(fn < 0, STICK, OPEN).astype(np.int8)
    state[(state == STICK) & (np.abs(ft) >= mu * np.abs(fn) * (1 - 1e-9)) & (mu > 0)] = SLIP
    N = pk.n_particles
    ext = pk.resting_load()
    sol = PackingSolution(network=pk, displacements=np.zeros((N, 2)), rotations=np.zeros(N),
                          contact_normal_forces=fn, contact_tangential_forces=ft, state=state, friction=mu,
                          rattlers=np.zeros(0, dtype=np.int64), external_forces=ext, load_particle=pk.load_particle,
                          contacts=ct, info=dict(method="resting state", increments=[]))
    scale = max(float(np.abs(fn).max(initial=0.0)), float(np.abs(ext).max(initial=0.0)), 1e-300)
    sol.info["residual"] = float(np.abs(sol._generalised()).max(initial=0.0) / scale)
    return sol


# ---------------------------------------------------------------------- the solve
def solve_packing(pk: Packing, force=1.0, angle=90.0, floor="rigid", walls="roller", gravity=None, *,
                  increments=10, top_force=None, load_particle=None, friction=None, wall_friction=None, method="auto",
                  solver="auto", max_iterations=40, max_halvings=8, rtol=1e-12,
                  max_displacement=0.1, gaps=0.0, geometric=False, stability=False) -> PackingSolution:
    """Quasi-static response of a packing to a point force ramped from zero (module docstring).

    Parameters
    ----------
    pk : Packing
    force : float
        Point-force magnitude (mean particle weights, >= 0) on ``load_particle``.
    angle : float
        Degrees from the horizontal in [0, 180]; 90 pushes straight down.
    floor : {"rigid", "frictionless"}
        The floor plane, with the packing's ``wall_friction`` ("rigid") or without friction.
    walls : {"roller", "frictionless", "free"}
        The packing's side-wall planes (and the lid of a compressed packing) with its
        ``wall_friction`` ("roller", the interface's spelling), without friction, or none.
    gravity : float, optional
        Weight per unit mass (>= 0); default the packing's own (the one it rests under).
    increments : int
        Equal load increments from 0 to the full force (1 to :data:`MAX_INCREMENTS`).
    top_force : float, optional
        A uniform downward force on every particle of ``pk.top_particles`` (mean particle
        weights each, >= 0); default the packing's own ``pk.top_force`` (0 for a plain
        pour).  Like ``gravity`` it is the whole load, not an addition: the packing's own
        top force is there from the start, the difference is ramped with the point force.
    load_particle : int, optional
        Default ``pk.load_particle``.
    friction, wall_friction : float, optional
        Coulomb coefficients of this solve between disks and with the floor and walls
        (>= 0); default the packing's own.  ``friction=0, wall_friction=0`` solves the same
        disks and resting forces with frictionless contacts (the resting tangential forces
        are dropped and the first increment restores the balance).
    method : {"auto", "newton"}
        "auto": frictionless packings through the one-sided active set, the others by
        the frictional Newton method; "newton": always the frictional method.
    solver : {"auto", "pardiso", "splu"}
        Sparse factorisations of the Newton matrices: PARDISO (Cholesky of the frozen-cap
        matrices, LU of the coupled ones, numerical refactorisation on the fixed pattern)
        when installed, else SuperLU.
    max_iterations : int
        Cap updates (frozen-cap minimisations) of an increment before it is halved.
    max_halvings : int
        Consecutive halvings of an increment before the load is declared unstable.
    rtol : float
        Accepted unbalanced force or torque, relative to the load.
    max_displacement : float
        The small-displacement bound of the geometrically linear model (mean diameters):
        every returned state has ``max(|u|, r |theta|) <= max_displacement`` on every disk
        that is not a rattler, frictionless or frictional; beyond it the load is refused
        (``PackingInstabilityError``, ``reason="displacement"``, the disks named farthest
        first).  ``info["normal_turn"]`` and ``info["second_order_force"]`` say how far a
        state inside the bound is from the model's assumption (see ``_normal_turn``).
    gaps : float
        Near pairs (:func:`near_contacts`): disks, and disks and walls, less than ``gaps``
        mean diameters apart join the solve as contacts with that initial gap, which the
        load may close (>= 0; 0: the resting contacts only).  ``sol.network`` is then the
        packing with them (its ``bonds`` aligned with ``sol.bond_forces``).  A bound of the
        order of ``max_displacement`` lets a disk that the load pushes into a gap find the
        disk below it, as the engine's dynamics would.
    geometric : bool
        Add the initial-stress (geometric) stiffness of the contact forces to the increments
        (:mod:`micro.buckling`): each increment with the normal forces of the last accepted
        state turning with the lines of centres (``sol.contact_transverse_forces``, in the
        balance).  Frictional packings only.
    stability : bool
        After every accepted increment (the resting state at zero load included), check that
        the tangent of its closed contacts with the initial-stress term is positive definite
        (:func:`micro.buckling.is_stable`); where not, refuse with
        ``PackingInstabilityError(cause="buckling")`` naming the load fraction and the mode.
        Frictional packings only.

    Returns
    -------
    PackingSolution

    Raises
    ------
    ValueError
        Bad input, naming the parameter.
    PackingInstabilityError
        The load drives a mechanism (e.g. the top row buckles).
    """
    t0 = time.perf_counter()
    if not isinstance(pk, Packing):
        raise ValueError(f"pk must be a micro.Packing, got {type(pk).__name__}")
    checks.choice("floor", floor, PACKING_FLOORS)
    checks.choice("walls", walls, PACKING_WALLS)
    checks.choice("method", method, METHODS)
    checks.choice("solver", solver, ("auto", "pardiso", "splu"))
    fvec = point_force(force, angle)
    gravity = pk.gravity if gravity is None else gravity
    gravity = checks.real("gravity", gravity, low=0.0, high=checks.MAX_FORCE)
    # the bound of micro.relax.relax_load_path's, the engine's side of the same load path: refused
    # before any work (increments=10**9 ran for minutes without a word)
    increments = checks.integer("increments", increments, low=1, high=MAX_INCREMENTS)
    top_force = checks.real("top_force", pk.top_force if top_force is None else top_force, low=0.0,
                            high=checks.MAX_FORCE)
    if gravity == 0.0 and top_force == 0.0 and pk.top_wall is None:
        # contacts are one-sided: without weight, top load or lid nothing presses the
        # particles together, every contact of the resting state opens and there is no
        # resting state to load (the increment search would report a mechanism)
        raise ValueError(
            f"gravity must be > 0 for a packing without a lid or top_force (this one rests under "
            f"gravity={pk.gravity:g}): "
            "without weight or confinement every contact opens and there is no resting state to load; "
            "a compressed packing (micro.compress_packing) is held by its lid instead")
    max_iterations = checks.integer("max_iterations", max_iterations, low=1)
    max_halvings = checks.integer("max_halvings", max_halvings, low=0)
    rtol = checks.real("rtol", rtol, low=0.0, high=1e-6, low_open=True)
    max_displacement = checks.positive("max_displacement", max_displacement)
    geometric = checks.boolean("geometric", geometric)
    stability = checks.boolean("stability", stability)
    N = pk.n_particles
    lp = pk.load_particle if load_particle is None else load_particle
    lp = checks.integer("load_particle", lp, low=0, high=N - 1)
    kn = checks.positive("kn", pk.kn)
    kt = checks.nonnegative("kt", pk.kt)
    pk_mu = checks.nonnegative("friction", pk.friction if friction is None else friction)
    wall_mu = checks.nonnegative("wall_friction", pk.wall_friction if wall_friction is None else wall_friction)

    gaps = checks.real("gaps", gaps, low=0.0, high=1.0)
    pk = near_contacts(pk, gaps)
    ct = contacts(pk)
    M = ct.n_contacts
    fn0 = np.concatenate([pk.normal_forces, pk.wall_normal_forces]).astype(np.float64)
    ft0 = np.concatenate([pk.tangential_forces, pk.wall_tangential_forces]).astype(np.float64)
    if fn0.shape != (M,) or ft0.shape != (M,) or not (np.all(np.isfinite(fn0)) and np.all(np.isfinite(ft0))):
        raise ValueError("pk: the resting contact forces must be finite, one per contact (bonds, then walls)")
    if not np.all(ct.li > 0) or not np.all(ct.lj[~ct.wall] > 0):  # (NaN: a lid without top_wall)
        raise ValueError("pk: every contact point must lie inside both disks (overlaps smaller than the radii)")
    mu = np.select([ct.side < 0, ct.side == FLOOR],
                   [pk_mu, wall_mu if floor == "rigid" else 0.0],
                   wall_mu if walls == "roller" else 0.0).astype(np.float64)
    if force == 0 and top_force == 0 and gravity == 0 and not (kt > 0 and np.any(mu > 0)):
        raise ValueError("force, top_force, gravity: all 0 leaves a frictionless packing without load (every "
                         "contact would open); give one of them > 0")
    # contacts in the solve: not with a removed wall, not of a rattler
    use = ~((walls == "free") & ((ct.side == LEFT) | (ct.side == RIGHT) | (ct.side == TOP)))
    top = np.asarray(pk.top_particles, dtype=np.int64)
    # a contact whose surfaces do not touch at rest starts open, its gap as the offset of the
    # normal spring (f_n = min(0, kn (gap + Gn u))); it holds no disk at rest
    gapv = contact_gaps(pk, ct)
    apart = gapv > 0
    alive = _held(pk, ct, use & ~apart, kt > 0 and np.any(mu[use] > 0), gravity > 0,
                  np.concatenate([top if top_force > 0 else top[:0], [lp] if force > 0 else []]))
    use &= alive[ct.i] & (ct.wall | alive[np.where(ct.wall, 0, ct.j)])
    if force > 0 and not alive[lp]:
        raise ValueError(f"load_particle: particle {lp} is a rattler (no contacts carry it); choose another")
    rattlers = np.flatnonzero(~alive)
    fn0 = np.where(use, np.minimum(fn0, 0.0), 0.0)
    # the start inside the cone of this solve's friction (a frictionless floor or wall chosen
    # for a packing that rests on friction); the first solve restores the balance
    ft0 = np.where(use & ~apart, np.clip(ft0, mu * fn0, -mu * fn0), 0.0)
    fn0 = np.where(use & apart, kn * gapv, fn0)
    if kt == 0:
        ft0[:] = 0.0

    weight = np.asarray(pk.weight, dtype=np.float64)
    grav = np.zeros((N, 2))
    grav[:, 1] = -gravity * weight
    # the packing's own top force is part of the load it starts from; the rest is ramped
    rest_top = float(pk.top_force)
    grav[top, 1] -= rest_top
    point = np.zeros((N, 2))
    point[lp] = fvec
    point[top, 1] -= top_force - rest_top
    # a rattler carries nothing: its share of the load (weight, top force) is dropped, counted
    # whole in info["dropped_load"], and named by a warning when more than its weight
    requested = grav + point
    grav[~alive] = 0.0
    point[~alive] = 0.0
    dropped = float(np.abs(requested - grav - point).sum())
    _warn_dropped(pk, alive, top, top_force, dropped)
    scale = max(float(force), float(top_force), gravity * float(weight.max(initial=0.0)))
    if scale == 0.0:
        scale = max(float(np.abs(fn0).max(initial=0.0)), 1.0)
    info = dict(floor=floor, walls=walls, force=float(force), angle=float(angle), gravity=gravity,
                top_force=float(top_force), friction=pk_mu, wall_friction=wall_mu,
                n_particles=N, n_contacts=int(use.sum()), n_rattlers=int(len(rattlers)),
                dropped_load=dropped)
    frictional = kt > 0 and np.any(mu[use] > 0)
    if method == "auto" and not frictional:
        if geometric or stability:
            raise ValueError("geometric, stability: only for the frictional solve (a frictional packing, or "
                             "method='newton'); this packing is solved frictionless")
        sol = _solve_frictionless(pk, ct, use, alive, fn0, grav + point, lp, info, kn, gravity, top_force)
    else:
        sol = _solve_frictional(pk, ct, use, alive, fn0, ft0, mu, kn, kt, grav, point, lp, info, scale,
                                increments, max_iterations, max_halvings, rtol, max_displacement, solver,
                                geometric, stability)
    sol.info["timings"]["total"] = time.perf_counter() - t0
    return _final_checks(sol, scale, mu, max_displacement)


def _warn_dropped(pk, alive, top, top_force, dropped):
    """A top force on rattlers of the top layer cannot be carried: say so (their weight
    alone is the usual, documented drop, reported in ``info["dropped_load"]`` only)."""
    lost = top[~alive[top]]
    if top_force > 0 and len(lost):
        warnings.warn(
            f"{len(lost)} disks of the top layer ({_names(lost)}) are rattlers (fewer contacts than hold "
            f"them): the top force on them, {top_force:g} each, was dropped (the load dropped in all, weights "
            f"of rattlers included: {dropped:.3g}); under it they would fall onto their neighbours, a rearrangement this model does "
            "not follow", DroppedLoadWarning, stacklevel=4)


def _names(p, shown=8):
    p = [int(i) for i in p]
    return ", ".join(map(str, p[:shown])) + (f", ... ({len(p)} in all)" if len(p) > shown else "")


def closed_contacts(i, j, wall, state, n):
    """(N,) number of closed (sticking or slipping) contacts of every particle, from the
    contacts' particles ``i``, ``j`` (M,), ``wall`` (M,) bool and ``state`` (M,)."""
    closed = np.asarray(state) != OPEN
    return np.bincount(i[closed], minlength=n) + np.bincount(j[closed & ~wall], minlength=n)


def particle_motion(u, theta, radius):
    """(N,) how far each disk's surface moves: ``max(|u|, r |theta|)`` (mean diameters)."""
    return np.maximum(np.hypot(u[:, 0], u[:, 1]), radius * np.abs(theta))


#: A refused state whose largest motion grew over the last increment by more than this
#: factor times its mean rate over the path before is reported as softening (the linear model
#: approaching a mechanism), else as growing in proportion to the load.
SOFTENING = 2.0


def _too_far(motion, max_displacement, target, lam, particles, ncl, what, before=None):
    """Refuse a state that moves particles beyond the geometrically linear model's bound.

    ``before``: the largest motion of the last accepted state (at ``lam``), to say whether
    the motion grew in proportion to the load up to the bound or rose faster (softening)."""
    far = np.flatnonzero(motion > max_displacement)
    if not len(far):
        return
    far = far[np.argsort(-motion[far], kind="stable")]
    moved = particles[far]
    few = ", ".join(f"{int(p)} ({motion[k]:.3g} d, {int(ncl[k])} contacts)" for p, k in zip(moved[:6], far[:6]))
    trend = ""
    if before is not None and lam > 0 and target > lam:
        # the rate over the last increment against the mean rate of the path before it: a
        # mechanism of the linear model shows as a rise, a stiff path as a ratio near 1
        ratio = (motion[far[0]] - before) / (target - lam) / max(before / lam, 1e-300)
        trend = (f"  The largest motion was {before:.3g} d at {lam:.3g} of the load and grew over the last "
                 f"increment at {ratio:.2g} times its mean rate before: " +
                 ("the linear model softens (approaching a mechanism)." if ratio > SOFTENING else
                  "in proportion to the load, no softening in the linear model."))
    raise PackingInstabilityError(
        f"the {what} at {target:.3g} of the load is balanced (the solver converged) but moves {len(far)} "
        f"particles by up to {motion[far[0]]:.3g} mean diameters (their surfaces: max(|u|, r |theta|)), beyond "
        f"max_displacement={max_displacement:g}, the bound of the geometrically linear contact model it was "
        f"solved with: {few}; states up to {lam:.3g} of the load were accepted.{trend}  Refused because the "
        "model ends there, not because a mechanism was found: whether the packing gives way (a disk wedged "
        "between nearly collinear contacts, a top row buckling as its contact lines turn, which the model "
        "leaves out) the model cannot tell; micro.relax_load_path loads the same packing in the engine",
        moved[:50], lam, "displacement", target=target)


def _final_checks(sol, scale, mu, max_displacement):
    """The returned state: free of mechanisms, inside the small-displacement bound,
    balanced (forces and torques) and inside the friction cones; a solution with the
    particles that lost every contact while carrying nothing among its rattlers.

    Frictionless packings are solved at the full load at once: their refusals have
    ``load_factor`` 0 (no state beyond the resting one was accepted)."""
    pk, ct = sol.network, sol.contacts
    N = pk.n_particles
    live = np.ones(N, dtype=bool)
    live[sol.rattlers] = False
    ncl = closed_contacts(ct.i, ct.j, ct.wall, sol.state, N)
    loaded = np.abs(sol.external_forces).max(axis=1) > 0
    lam = float(sol.info["increments"][-2]["load_factor"]) if len(sol.info.get("increments", [])) > 1 else 0.0
    hanging = np.flatnonzero(live & (ncl == 0) & loaded)
    if len(hanging):
        raise PackingInstabilityError(
            f"the load drives a mechanism of the linear model: {len(hanging)} loaded particles lost every contact "
            f"({_names(hanging)}) at the full load: nothing holds them against their load", hanging[:50], lam,
            "mechanism", target=1.0)
    freed = np.flatnonzero(live & (ncl == 0))
    if len(freed):
        # every contact opened and nothing loads them: rattlers of this state, at rest where
        # they are (their displacement was set by the solver's regularisation, not by a force)
        keep = np.ones(N, dtype=bool)
        keep[freed] = False
        sol = replace(sol, displacements=np.where(keep[:, None], sol.displacements, 0.0),
                      rotations=np.where(keep, sol.rotations, 0.0),
                      rattlers=np.union1d(sol.rattlers, freed).astype(np.int64),
                      info=dict(sol.info, n_rattlers=int(len(sol.rattlers) + len(freed)), freed=len(freed)))
        live &= keep
    motion = particle_motion(sol.displacements, sol.rotations, pk.radius)
    idx = np.flatnonzero(live)
    _too_far(motion[idx], max_displacement, 1.0, lam, idx, ncl[idx], "solution")
    g = sol._generalised()
    residual = float(np.abs(g).max(initial=0.0) / scale)
    fn, ft = sol.contact_normal_forces, sol.contact_tangential_forces
    cone = float(np.max(np.abs(ft) + mu * fn, initial=-np.inf) / scale) if len(fn) else 0.0
    sol.info.update(residual=residual, max_cone=cone, max_tension=float(fn.max(initial=0.0) / scale),
                    max_displacement=float(np.hypot(*sol.displacements.T).max(initial=0.0)),
                    max_rotation=float(np.abs(sol.rotations).max(initial=0.0)),
                    max_motion=float(motion[idx].max(initial=0.0)))
    sol.info["normal_turn"], sol.info["second_order_force"] = _normal_turn(sol, scale)
    if not residual <= 1e-10 or not cone <= 1e-12 or not fn.max(initial=0.0) <= 0.0:
        raise SingularStiffnessError(  # never an unbalanced state returned silently
            f"the frictional solve ended unbalanced (residual {residual:.2g} of the load, cone excess "
            f"{cone:.2g}): an ill-conditioned contact network")
    if sol.info["second_order_force"] > SECOND_ORDER_WARN:
        warnings.warn(
            f"the state is near the limit of the geometrically linear contact model: a closed contact's line "
            f"of centres turns by {sol.info['normal_turn']:.3g} rad, and the overlap change the model leaves "
            f"out, kn L turn^2 / 2, is {sol.info['second_order_force']:.3g} of the load (the disks move by up "
            f"to {sol.info['max_motion']:.3g} d, max_displacement={max_displacement:g}); a smaller load or "
            "max_displacement gives states the model describes", GeometricNonlinearityWarning, stacklevel=4)
    return sol


def _normal_turn(sol, scale):
    """How far the state is from the geometrically linear model's assumption, on the closed
    particle-particle contacts: the largest turn (radians) of a line of centres,
    ``theta = |(u_j - u_i) . t| / L`` (``L = |x_j - x_i|``), which the model leaves out of
    the force directions, and the largest change of overlap it leaves out,
    ``kn L theta^2 / 2``, as a force over the load ``scale``.  Returns ``(theta, force)``."""
    ct = sol.contacts
    pair = np.flatnonzero((sol.state != OPEN) & ~ct.wall)
    if not len(pair):
        return 0.0, 0.0
    i, j = ct.i[pair], ct.j[pair]
    du = sol.displacements[j] - sol.displacements[i]
    n = ct.normal[pair]
    L = ct.li[pair] + ct.lj[pair]
    turn = np.abs(du[:, 1] * n[:, 0] - du[:, 0] * n[:, 1]) / L
    return float(turn.max()), float(np.max(sol.network.kn * L * turn**2 / 2) / scale)


def _held(pk, ct, use, frictional, weighted, loaded):
    """(N,) bool: the particles this solve can hold (the others are its rattlers).

    The packing's own rattlers, then the cascade of :func:`micro.packing.find_rattlers` on
    the contacts in use with the thresholds of this solve's load
    (:func:`micro.packing.rattler_threshold`): a frictionless disk that carries no load
    needs three contacts, so a packing poured under gravity and solved without it has more
    rattlers than it rests with."""
    N = pk.n_particles
    needed = rattler_threshold(N, weighted, frictional, np.asarray(loaded, dtype=np.int64))
    needed[np.asarray(pk.rattlers, dtype=np.int64)] = np.iinfo(np.int64).max
    w = ct.wall
    bonds = np.column_stack([ct.i[~w], ct.j[~w]])
    alive = np.ones(N, dtype=bool)
    alive[find_rattlers(N, bonds, ct.i[w], needed, use[~w], use[w])] = False
    return alive


# ---------------------------------------------------------------------- frictionless
def _solve_frictionless(pk, ct, use, alive, fn0, f_ext, lp, info, kn, gravity, top_force):
    """One-sided normal springs through :func:`micro.active_set.solve_one_sided`: the walls
    become fixed ghost particles on the far side of each wall contact."""
    N = pk.n_particles
    t = time.perf_counter()
    sel = np.flatnonzero(use)
    wsel = sel[ct.wall[sel]]
    psel = sel[~ct.wall[sel]]
    W = len(wsel)
    ghost = ct.points(pk.positions)[wsel] + ct.li[wsel, None] * ct.normal[wsel]
    pos = np.concatenate([pk.positions, ghost]).reshape(-1, 2)
    bonds = np.concatenate([np.column_stack([ct.i[psel], ct.j[psel]]),
                            np.column_stack([ct.i[wsel], N + np.arange(W)])]).astype(np.int64).reshape(-1, 2)
    order = np.concatenate([psel, wsel])
    d = pos[bonds[:, 1]] - pos[bonds[:, 0]]
    none = np.zeros(0, dtype=np.int64)
    net = Network(positions=pos, radius=np.concatenate([pk.radius, np.zeros(W)]), bonds=bonds,
                  stiffness=np.full(len(bonds), kn), rest_length=np.hypot(d[:, 0], d[:, 1]),
                  family=np.zeros(len(bonds), dtype=np.int8), row=np.zeros(N + W, dtype=np.int64),
                  column=np.arange(N + W), floor_particles=none, left_particles=none, right_particles=none,
                  top_particles=np.asarray(pk.top_particles, dtype=np.int64), load_particle=lp, rows=1,
                  columns=N + W, K1=kn, K2=kn, meta=dict(packing=True))
    fixed = np.zeros((N + W, 2), dtype=bool)
    fixed[N:] = True
    owner = np.zeros((N + W, 2), dtype=np.int8)
    owner[N:] = np.where(ct.side[wsel] == FLOOR, bd.FLOOR, bd.WALL)[:, None]
    fe = np.zeros((N + W, 2))
    fe[:N] = f_ext
    system = LinearSystem(net, fe, fixed, owner, np.zeros((N + W, 2)), solver="auto", prestress=fn0[order])
    system.timings["assemble_C"] = system.timings.get("assemble_C", 0.0) + time.perf_counter() - t
    try:
        ms = solve_one_sided(system, load_particle=lp, info=dict(info, method="one-sided active set"))
    except (ActiveSetConvergenceError, ActiveSetCyclingError, SingularStiffnessError) as err:
        raise _frictionless_instability(pk, err, gravity, top_force) from err
    M = ct.n_contacts
    fn = np.zeros(M)
    fn[order] = ms.bond_forces
    # a closed contact inside the active set's hysteresis carries a tension of round-off
    # (1e-16 of the load): no tension; the balance checked afterwards includes the change
    fn[(fn > 0) & (fn <= 1e-12 * np.abs(fn).max(initial=0.0))] = 0.0
    state = np.full(M, OPEN, dtype=np.int8)
    state[order] = np.where(ms.open_bonds, OPEN, STICK)
    removed = np.zeros(N, dtype=bool)
    removed[ms.rattlers[ms.rattlers < N]] = True
    removed |= ~alive
    ext = np.where(removed[:, None], 0.0, f_ext)
    n_open = int(np.sum(state[use] == OPEN))
    inc = dict(load_factor=1.0, iterations=ms.info["iterations"], open=n_open, stick=int(use.sum()) - n_open,
               slip=0, halvings=0)
    out = dict(ms.info, increments=[inc], halvings=0, cycles=0)
    out["dropped_load"] = float(np.abs(f_ext - ext).sum())
    return PackingSolution(network=pk, displacements=np.where(removed[:, None], 0.0, ms.displacements[:N]),
                           rotations=np.zeros(N), contact_normal_forces=fn, contact_tangential_forces=np.zeros(M),
                           state=state, friction=np.zeros(M), rattlers=np.flatnonzero(removed),
                           external_forces=ext, load_particle=lp, contacts=ct, info=out)


def _frictionless_instability(pk, err, gravity, top_force):
    """The active set found no stable state: say why a frictionless packing has none."""
    same = gravity == pk.gravity and top_force == pk.top_force
    why = ("the load opens contacts, and a frictionless packing, nearly isostatic, is a mechanism once a few "
           "have opened: it would rearrange (no nearby static state in this geometrically linear model)")
    if not same:
        why += (f"; it rests under gravity {pk.gravity:g} and top force {pk.top_force:g}, this solve asks for "
                f"gravity {gravity:g} and top force {top_force:g}: pour it under that load "
                f"(micro.deposit(..., top_force={top_force:g}, final_gravity={gravity:g})) and load it from there")
    return PackingInstabilityError(f"no static state of the frictionless packing under this load: {why} "
                                   f"[{type(err).__name__}: {err}]", np.zeros(0, dtype=np.int64), 0.0)


# ---------------------------------------------------------------------- frictional
def _matrices(ct, alive, use, N):
    """(Gn, Gt) restricted to the contacts in use and the dofs of live particles, and their
    (M, 6) column slots and coefficients."""
    live = np.repeat(alive, 3)
    dof_of = -np.ones(3 * N, dtype=np.int64)
    dof_of[live] = np.arange(int(live.sum()))
    sel = np.flatnonzero(use)
    cols, gn, gt = ct.slots(sel, dof_of)
    nd = int(live.sum())
    return ct.csr(cols, gn, nd), ct.csr(cols, gt, nd), cols, gn, gt, live


def _solve_frictional(pk, ct, use, alive, fn0, ft0, mu, kn, kt, grav, point, lp, info, scale,
                      increments, max_iterations, max_halvings, rtol, max_displacement, solver,
                      geometric=False, stability=False):
    N = pk.n_particles
    t_start = time.perf_counter()
    Gn, Gt, cols, gn, gt, live = _matrices(ct, alive, use, N)
    sel = np.flatnonzero(use)
    live_p = np.flatnonzero(alive)
    Gs = gs = None
    if geometric or stability:
        dof_of = -np.ones(3 * N, dtype=np.int64)
        dof_of[live] = np.arange(int(live.sum()))
        scols, gs = transverse_slots(ct, sel, dof_of)
        Gs = ct.csr(scols, gs, int(live.sum()))

    def load(lam):
        f = np.zeros((N, 3))
        f[:, :2] = grav + lam * point
        return f.ravel()[live]

    n = Gn.shape[1]
    u = np.zeros(n)
    xi = np.where(kt > 0, -ft0[sel] / kt if kt > 0 else 0.0, 0.0)
    fn, ft = fn0[sel].copy(), ft0[sel].copy()
    tol = rtol * scale
    fnorm = max(float(np.linalg.norm(np.concatenate([load(1.0), load(0.0)]))), scale)
    law = CoulombIncrements(Gn, Gt, cols, gn, gt, kn, kt, mu[sel], fn0[sel], tol, fnorm, solver=solver,
                            max_move=10 * max_displacement, max_outer=max_iterations,
                            **({"Gs": Gs, "gs": gs} if geometric else {}))
    timings = dict(assemble=time.perf_counter() - t_start, stability=0.0)
    g = np.zeros(len(sel))  # the transverse forces of the initial-stress term (geometric)
    checks_run = [0]
    stable_state = bk.StabilityCheck(cols, gn, gt, gs, n, kn, kt) if stability else None

    def check(lam_prev, target, first, fn_acc, ft_acc, st_acc):
        # the tangent of the accepted state with the initial-stress term of its forces
        t0 = time.perf_counter()
        w = bk.geometric_weights(ct, fn_acc, st_acc != OPEN, sel)
        stable = stable_state(st_acc, w)
        checks_run[0] += 1
        timings["stability"] += time.perf_counter() - t0
        if stable:
            return
        val, vec = bk.lowest_mode(bk.tangent(Gn, Gt, st_acc, kn, kt, Gs, w), kn)
        mode = bk.describe_mode(vec, live_p, pk.positions, val)
        where = "the resting state under gravity alone" if first else \
            f"the state at {target:.4g} of the force (states up to {lam_prev:.3g} were accepted as stable)"
        few = ", ".join(f"{int(p)} (row {int(r)} from the top, {a:.2f})" for p, r, a in
                        zip(mode.particles[:8], mode.rows_from_top[:8], mode.amplitude[:8]))
        raise PackingInstabilityError(
            f"the packing buckles: {where} is balanced, but its tangent stiffness with the initial-stress "
            f"(geometric) term of its contact forces has the eigenvalue {val:.3g} weights per diameter (kn = "
            f"{kn:g}): a displacement that lowers the energy, the contact lines of compressed contacts turning "
            f"(micro.buckling).  The mode moves {len(mode.particles)} particles by at least half its largest "
            f"translation: {few}", mode.particles[:50], 0.0 if first else lam_prev, "buckling",
            target=0.0 if first else target, mode=mode)

    failed = {"iterations": 0, "factorizations": 0, "seconds": 0.0}

    def increment(lam, u_p, xi_p, x0, fallback):
        it0, f0, t0 = law.counters["iterations"], law.counters["factorizations"], time.perf_counter()
        try:
            return law.solve(load(lam), u_p, xi_p, x0, fallback)
        except IncrementFailure as err:
            # the work of attempts that were halved: what a better globalisation would save
            failed["iterations"] += law.counters["iterations"] - it0
            failed["factorizations"] += law.counters["factorizations"] - f0
            failed["seconds"] += time.perf_counter() - t0
            return None, err.reason, err.d

    def accepted():
        # the last accepted state (at lam) as a solution, what micro.rearrange hands to the engine
        FN, FT = np.zeros(ct.n_contacts), np.zeros(ct.n_contacts)
        FN[sel], FT[sel] = fn, ft
        ST = np.full(ct.n_contacts, OPEN, dtype=np.int8)
        ST[sel] = state
        U = np.zeros((N, 3))
        U.ravel()[live] = u
        return PackingSolution(
            network=pk, displacements=U[:, :2].copy(), rotations=U[:, 2].copy(), contact_normal_forces=FN,
            contact_tangential_forces=FT, state=ST, friction=mu.copy(), rattlers=np.flatnonzero(~alive),
            external_forces=np.where(alive[:, None], grav + lam * point, 0.0), load_particle=lp, contacts=ct,
            info=dict(info, method="frictional semismooth Newton", load_factor=float(lam),
                      increments=list(history), residual=history[-1]["residual"] if history else float("nan")))

    history = []
    state = None
    prev = None
    reached = 0.0  # the largest motion of the last accepted state
    lam, step, base = 0.0, 0.0, 1.0 / increments
    halvings = 0
    first = True
    while first or lam < 1.0:
        target = 0.0 if first else min(lam + step, 1.0)
        if not first and 1.0 - target < 1e-12:
            target = 1.0
        smallest = first or step <= base / 2 ** max_halvings
        # predictor: the last increment's displacement rate (the path is piecewise linear in
        # the load between changes of the contact states)
        x0 = None if prev is None or not PREDICTOR else u + (target - lam) / (lam - prev[0]) * (u - prev[1])
        if geometric:
            # the pre-stress of the last accepted state (the resting one for the first solve)
            law.set_geometric(bk.geometric_weights(ct, fn, (fn < 0) if state is None else state != OPEN, sel), g)
        res = increment(target, u, xi, x0, smallest or step <= base * FALLBACK_FROM)
        if isinstance(res, tuple):
            halvings += 1
            if smallest:
                try:
                    _unstable(res, live_p, lam, first, target)
                except PackingInstabilityError as err:
                    raise _with_accepted(err, None if first else accepted()) from None
            step *= 0.5
            continue
        u_old = u
        changed = 0 if state is None else int(np.sum(res["state"] != state))
        U3 = res["u"].reshape(-1, 3)
        motion = particle_motion(U3[:, :2], U3[:, 2], pk.radius[live_p])
        # a particle whose every contact opened while nothing loads it is a rattler of this
        # state (its motion is the solver's regularisation): not a displacement to bound
        ncl = closed_contacts(ct.i[sel], ct.j[sel], ct.wall[sel], res["state"], N)[live_p]
        held = (ncl > 0) | (np.abs(load(target).reshape(-1, 3)).max(axis=1) > 0)
        motion = np.where(held, motion, 0.0)
        try:
            _too_far(motion, max_displacement, target, lam, live_p, ncl, "increment", None if first else reached)
        except PackingInstabilityError as err:
            raise _with_accepted(err, accepted()) from None
        if stability:
            try:
                check(lam, target, first, res["fn"], res["ft"], res["state"])
            except PackingInstabilityError as err:
                # the unstable state is not accepted: the hand-over starts from the last stable one
                raise _with_accepted(err, None if first else accepted()) from None
        u, xi, fn, ft, state = res["u"], res["xi"], res["fn"], res["ft"], res["state"]
        if geometric:
            g = res["g"]
        reached = float(motion.max(initial=0.0))
        history.append(dict(load_factor=float(target), iterations=res["iterations"],
                            open=int(np.sum(state == OPEN)), stick=int(np.sum(state == STICK)),
                            slip=int(np.sum(state == SLIP)), halvings=halvings, residual=res["unbalanced"] / scale,
                            cap_updates=res["outer"], changed=changed))
        halvings = 0
        prev = None if first else (lam, u_old)
        lam = target
        if first:
            first = False
            step = base
        else:
            step = min(2 * step, base)  # back to the requested increment after a halving

    M = ct.n_contacts
    FN, FT = np.zeros(M), np.zeros(M)
    FN[sel], FT[sel] = fn, ft
    GT = None
    if geometric:
        GT = np.zeros(M)
        GT[sel] = g
    ST = np.full(M, OPEN, dtype=np.int8)
    ST[sel] = state
    U = np.zeros((N, 3))
    U.ravel()[live] = u
    ext = np.where(alive[:, None], grav + point, 0.0)
    timings.update(law.timings, total_newton=time.perf_counter() - t_start)
    c = law.counters
    out = dict(info, method="frictional semismooth Newton",
               solver=law.sym_method, increments=history,
               iterations=c["iterations"], factorizations=c["factorizations"],
               halvings=int(sum(h["halvings"] for h in history)), cycles=c["cycles"],
               tresca_solves=c["tresca"], coupled_steps=c["coupled"], cap_updates=c["outer"],
               low_rank_solves=c["updates"], low_rank_columns=c["columns"], newton_cycles=c["newton_cycles"],
               near_cycles=c["near_cycles"], geometric=bool(geometric), stability_checks=checks_run[0],
               failed_iterations=failed["iterations"], failed_factorizations=failed["factorizations"],
               n_dof=int(n), timings=dict(timings, failed_attempts=failed["seconds"]))
    return PackingSolution(network=pk, displacements=U[:, :2].copy(), rotations=U[:, 2].copy(),
                           contact_normal_forces=FN, contact_tangential_forces=FT, state=ST, friction=mu.copy(),
                           rattlers=np.flatnonzero(~alive), external_forces=ext, load_particle=lp,
                           contacts=ct, info=out, contact_transverse_forces=GT)


def _unstable(res, live_p, lam, first, target):
    _, reason, d = res
    m = np.hypot(*d.reshape(-1, 3)[:, :2].T) if len(d) else np.zeros(0)
    order = np.argsort(-m)
    moved = live_p[order][: max(1, int(np.sum(m > 0.5 * m.max(initial=0.0))))] if len(m) else np.zeros(0, int)
    where = "under gravity alone (the resting state)" if first else \
        f"from {lam:.3g} to {target:.4g} of the force (states up to {lam:.3g} were accepted)"
    names = ", ".join(map(str, moved[:8]))
    if reason == "mechanism":
        why = (f"a mechanism of the linear model: along the Newton direction the frozen-cap energy kept falling "
               f"until disks moved beyond ten times max_displacement (particles {names})")
    else:
        # the iteration's failure: it shows no mechanism (with NEWTON_ITERATIONS=15 the 30 degree
        # angle of benchmarks/friction.py is refused on two seeds that the default solves)
        why = (f"the solver's failure ({reason}): the iteration found no balanced state even on the smallest "
               f"increment, which does not show that none exists (other solver settings or increments may "
               f"reach one); its last step moved particles {names}")
    raise PackingInstabilityError(f"no balanced state {where}: {why}", moved[:50], lam, reason,
                                  target=0.0 if first else target)


def _known_options(target, kwargs, what):
    # the two solvers take different options (top_force for networks, increments for
    # packings): name the wrong one instead of a TypeError from deep inside
    allowed = [n for n, p in inspect.signature(target).parameters.items() if p.kind is p.KEYWORD_ONLY
               or n not in ("net", "pk", "force", "angle", "floor", "walls", "one_sided", "gravity")]
    for name in kwargs:
        if name not in allowed:
            raise ValueError(f"{name}: not an option of micro.solve for {what}; allowed: {', '.join(allowed)}")


def solve(net, force=1.0, angle=90.0, floor="rigid", walls="roller", one_sided=None, gravity=None, **kwargs):
    """``micro.solve``: a :class:`~micro.network.Network` goes to :func:`micro.statics.solve`
    (``one_sided`` default False, ``gravity`` default 0), a :class:`~micro.packing.Packing`
    to :func:`solve_packing` (its contacts are always one-sided: ``one_sided`` may only be
    None or True; ``gravity`` default the packing's own)."""
    # before the options are matched to a solver: a packing's options given with something
    # that is neither would be refused as "not an option ... for a network"
    checks.instance("net", net, (Network, Packing), "a micro.Network (micro.triangular_lattice) or a micro.Packing "
                    "(micro.hexagonal_packing, micro.deposit)")
    if isinstance(net, Packing):
        if one_sided is not None and one_sided is not True:
            raise ValueError(f"one_sided: the contacts of a packing are always one-sided (None or True), "
                             f"got {one_sided!r}")
        _known_options(solve_packing, kwargs, "a packing (micro.Packing)")
        return solve_packing(net, force, angle, floor, walls, gravity, **kwargs)
    _known_options(statics_solve, kwargs, "a network (micro.Network)")
    return statics_solve(net, force, angle, floor, walls, False if one_sided is None else one_sided,
                         0.0 if gravity is None else gravity, **kwargs)
