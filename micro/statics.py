"""Linear statics of a spring network about its reference positions.

``micro.solve`` is the entry point: harmonic (two-sided) springs take one sparse
solve; one-sided springs go through :mod:`micro.active_set`.

Equations: with the compatibility matrix ``C`` (:mod:`micro.stiffness`), bond tensions
``t = k C u`` (tension positive), balance on every free dof
``f_ext - C^T t - s u = 0`` (``s``: floor springs), and ``u`` prescribed on held dofs.
The force a boundary exerts on a held particle is whatever balances it,
``R = C^T t - f_ext``; a floor spring exerts ``-s u``.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from core import checks
from core.diagnostics import ModelWarning, PicklableError
from core.linsolve import AmgFactor, EmbeddedFactor, SingularStiffnessError, embed

from . import active_set
from . import boundary as bd
from .active_set import ActiveSetConvergenceError, ActiveSetCyclingError
from .linsolve import factorize, resolve_method, rigid_body_modes
from .load import external_forces, load_shares
from .network import Network
from .rattlers import find_floppy
from .tensionless import check_held, diagnose
from .stiffness import compatibility, stiffness_matrix

#: Largest unbalanced force on any particle, relative to the largest load or reaction, of
#: a state a direct solve returns; above it the solve is refused, naming the particles
#: (a floppy mode missed, or a near-mechanism too ill-conditioned for double precision).
#: An AMG solve is held to what its ``amg_rtol`` guarantees (see ``LinearSystem.finish``).
RESIDUAL_LIMIT = 1e-10
#: The smallest ``amg_rtol``: a relative residual computed in float64 does not fall below the
#: machine epsilon, so a smaller one ran CG to its iteration limit (2000 V-cycles, hours at
#: 10^7 particles) before it failed.
AMG_RTOL_MIN = float(np.finfo(np.float64).eps)

#: Default ``max_force`` of :func:`solve`: the largest bond force accepted, in units of the
#: total load (the sum of the magnitudes of every applied force, or of the boundary's
#: forces when the load is prescribed displacements).  A perfect lattice's bonds carry at
#: most about 0.6 of a point force, a disordered one's a few; beyond ten times the load a
#: network is near a mechanism (see :class:`MechanismError`).
MAX_FORCE = 10.0


class DroppedLoadWarning(ModelWarning):
    """Load on particles removed as floppy (or across a collinear chain) was dropped."""


class MechanismError(PicklableError, RuntimeError):
    """The load drives a mechanism, or a near-mechanism, of the network or packing: the
    state the linear model returns is not one the real network reaches.

    For a spring network (:func:`solve`, ``reason="force"``): a bond force beyond
    ``max_force`` times the total load.  The typical case is a particle held by two nearly
    collinear bonds (a disordered network's loaded particle on its two horizontal bonds,
    ``theta`` from collinear): balanced, they carry ``~ F / (2 theta)`` and the particle
    moves ``~ F / (k theta^2)``, which grow without bound as ``theta`` closes; the linear
    answer is exact, balanced and meaningless (the bonds would turn).  A bound on the
    displacement cannot say this for a network: its equations are linear in ``F / k``, in
    whatever units the user took, while the force ratio does not depend on them.  For a
    packing (:class:`~micro.friction.PackingInstabilityError`, a subclass) the bound is on
    the displacement, in its physical units (``max_displacement``).

    Attributes
    ----------
    particles : (P,) int
        The particles concerned, the most loaded (or the farthest moved) first.
    load_factor : float
        Fraction of the load reached by the last accepted state (a network: 0, solved at
        the full load at once).
    reason : str
        ``"force"`` for a network; a packing's reasons are listed by its subclass.
    solution : MicroSolution or None
        The refused state itself (balanced; a network's ``reason="force"``), for a caller
        that wants the linear answer anyway (an ensemble's medians), else None.
    """

    def __init__(self, message, particles, load_factor=0.0, reason="mechanism", solution=None):
        super().__init__(message)
        self.particles = np.asarray(particles, dtype=np.int64)
        self.load_factor = float(load_factor)
        self.reason = str(reason)
        self.solution = solution


def load_scale(f_ext, reactions, prescribed) -> float:
    """The total load of a network state: the sum of the magnitudes of the applied forces
    ``f_ext`` (N, 2), or, with none (a load of prescribed displacements), of the forces the
    ``prescribed`` (N, 2) bool dofs' boundary exerts (``reactions``)."""
    total = float(np.hypot(f_ext[:, 0], f_ext[:, 1]).sum())
    if total > 0:
        return total
    r = np.where(prescribed, reactions, 0.0)
    return float(np.hypot(r[:, 0], r[:, 1]).sum())


def check_bond_forces(sol, max_force, scale):
    """Refuse (:class:`MechanismError`, ``reason="force"``) a network state whose largest
    bond force exceeds ``max_force`` times the total load ``scale``; the ratio is recorded
    as ``sol.info["force_ratio"]`` (the refused state's too).  ``max_force=None``: no bound."""
    t = np.abs(sol.bond_forces)
    ratio = float(t.max(initial=0.0) / scale) if scale > 0 else 0.0
    sol.info["force_ratio"] = ratio
    if max_force is None or ratio <= max_force:
        return
    bonds = sol.network.bonds
    over = np.flatnonzero(t > max_force * scale)
    over = over[np.argsort(-t[over], kind="stable")]
    # the particles of the over-loaded bonds, the most loaded first (each once)
    ends = bonds[over].ravel()
    _, first = np.unique(ends, return_index=True)
    particles = ends[np.sort(first)]
    u = np.hypot(*sol.displacements.T)
    lp = sol.load_particle
    at_load = "" if lp is None else f" (the loaded particle {int(lp)}: {u[int(lp)]:.3g})"
    shown = ", ".join(f"{int(i)}-{int(j)} ({t[b] / scale:.3g})" for (i, j), b in zip(bonds[over[:6]], over[:6]))
    raise MechanismError(
        f"the network is near a mechanism: {len(over)} bonds carry more than max_force={max_force:g} times the "
        f"total load ({scale:.3g}), up to {ratio:.3g} times: bonds {shown}{', ...' if len(over) > 6 else ''} "
        f"(particles {', '.join(map(str, particles[:8]))}); the largest displacement is {u.max(initial=0.0):.3g}"
        f"{at_load}.  A particle held by nearly collinear bonds (tension ~ F / "
        f"(2 theta), displacement ~ F / (k theta^2)): the linear answer is exact and balanced, but the bonds "
        f"would turn and no real network reaches it.  max_force=None (or a larger bound) returns it",
        particles[:50], 0.0, "force", sol)


@dataclass(frozen=True, eq=False)
class MicroSolution:
    """Static solution of a network.

    Attributes
    ----------
    network : Network
    displacements : (N, 2)
        Displacements from the reference positions (0 on removed rattlers).
    bond_forces : (B,)
        Central force in every bond, tension positive (0 for open bonds and bonds of
        rattlers).
    open_bonds : (B,) bool
        Bonds carrying no force because they are open (one-sided springs in tension
        would be) -- all False for harmonic springs.
    rattlers : (R,) int
        Particles removed from the solve as floppy (see :mod:`micro.rattlers`).
    external_forces : (N, 2)
        All applied loads (point force, gravity, top-row load), less any load that no
        spring can carry (on rattlers, across collinear chains; then a
        :class:`DroppedLoadWarning` and ``info["dropped_load"]``).
    reactions : (N, 2)
        Force the boundary (floor, floor springs, walls, prescribed particles) exerts
        on each particle (0 on free particles).
    info : dict
        ``solver``, ``n_dof``, ``n_particles``, ``n_bonds``, ``residual`` (max
        unbalanced force on a free dof relative to the largest load), ``timings``
        (seconds), ``iterations`` (active set), ``floor``, ``walls``, ...
    """

    network: Network
    displacements: np.ndarray
    bond_forces: np.ndarray
    open_bonds: np.ndarray
    rattlers: np.ndarray
    external_forces: np.ndarray
    reactions: np.ndarray
    owner: np.ndarray
    load_particle: int
    info: dict = field(default_factory=dict)

    def __repr__(self):
        # what was solved and how, in one line: the arrays are attributes, not the summary
        i, net = self.info, self.network
        kind = "one-sided" if i.get("one_sided") else "harmonic"
        load = f"force={i.get('force', 0.0):g} at {i.get('angle', 90.0):g} deg"
        if i.get("gravity"):
            load += f", weight per particle {i['gravity']:g}"
        if i.get("top_force"):
            load += f", top_force {i['top_force']:g}"
        _, fz = self.floor_forces()
        how = f"solver={i.get('solver', '?')!r}"
        if i.get("one_sided"):
            how += f", {i.get('iterations', 0)} active-set iterations"
        total = i.get("timings", {}).get("total")
        return (f"MicroSolution({kind}, {net.n_particles} particles, {net.n_bonds} bonds "
                f"({int(np.count_nonzero(self.open_bonds))} open), {len(self.rattlers)} rattlers; "
                f"floor={i.get('floor', '?')!r}, walls={i.get('walls', '?')!r}; {load}; "
                f"floor force {float(np.sum(fz)):.6g}, dropped load {i.get('dropped_load', 0.0):.3g}; "
                f"residual {i.get('residual', float('nan')):.2g}; {how}"
                + (f", {total:.3g} s)" if isinstance(total, float) else ")"))

    # ------------------------------------------------------------------ reports
    def floor_forces(self):
        """Floor contact forces.

        Returns
        -------
        x : (F,) horizontal position of each floor contact measured from the loaded
            particle (reference positions), increasing.
        fz : (F,) vertical force the slab exerts on the floor (negative = pressing down).
        """
        net = self.network
        fp = np.flatnonzero((self.owner == bd.FLOOR).any(axis=1))
        fp = fp[np.argsort(net.positions[fp, 0], kind="stable")]
        x = net.positions[fp, 0] - net.positions[self.load_particle, 0]
        fz = np.where(self.owner[fp, 1] == bd.FLOOR, -self.reactions[fp, 1], 0.0)
        return x, fz

    def boundary_contacts(self):
        """Every contact with a fixed boundary.

        Returns
        -------
        particle : (M,) int
        point : (M, 2) contact point on the boundary: floor ``(x_i, z_i - r_i)``, wall
            ``(x_i -+ r_i, z_i)``, prescribed particle: its centre.
        force : (M, 2) force the boundary exerts on the particle.
        """
        net = self.network
        pos, r = net.positions, net.radius
        parts, points, forces = [], [], []
        for kind in (bd.FLOOR, bd.WALL, bd.PRESCRIBED):
            mask = self.owner == kind
            p = np.flatnonzero(mask.any(axis=1))
            if kind == bd.WALL:
                mirror = self.info.get("walls") == "mirror"
                if mirror:
                    # the planes through the wall particles' centres; the half-bond particles
                    # (half a spacing inside) meet them at their disk edges
                    hl, hr = bd.half_bond_particles(net)
                    sides = ((np.union1d(net.left_particles, hl), -1.0, pos[net.left_particles, 0].mean()),
                             (np.union1d(net.right_particles, hr), 1.0, pos[net.right_particles, 0].mean()))
                else:
                    sides = ((net.left_particles, -1.0, None), (net.right_particles, 1.0, None))
                # left and right walls; a particle on both ends (one-particle rows) is split
                for i, (side, sign, plane) in enumerate(sides):
                    q = np.intersect1d(p, side)
                    if i == 1:
                        q = np.setdiff1d(q, sides[0][0])
                    parts.append(q)
                    xc = pos[q, 0] + sign * r[q] if plane is None else np.full(len(q), plane)
                    points.append(np.column_stack([xc, pos[q, 1]]))
                    forces.append(np.where(mask[q], self.reactions[q], 0.0))
                continue
            parts.append(p)
            if kind == bd.FLOOR:
                points.append(np.column_stack([pos[p, 0], pos[p, 1] - r[p]]))
            else:
                points.append(pos[p].copy())
            forces.append(np.where(mask[p], self.reactions[p], 0.0))
        return (np.concatenate(parts).astype(np.int64), np.concatenate(points).reshape(-1, 2),
                np.concatenate(forces).reshape(-1, 2))

    def net_forces(self) -> np.ndarray:
        """(N, 2) total force on every particle (bonds + loads + boundary): zero in balance."""
        C = compatibility(self.network)
        internal = -(C.T @ self.bond_forces).reshape(-1, 2)
        out = internal + self.external_forces + self.reactions
        out[self.rattlers] = 0.0
        return out


# ---------------------------------------------------------------------- the linear system
class LinearSystem:
    """A network with its constraints and loads, ready to be solved for any bond set.

    Builds the reduced (free-dof) stiffness for a subset of active bonds, removing
    floppy particles first.
    """

    def __init__(self, net, f_ext, fixed, owner, spring, u_prescribed=None, solver="auto", rtol=1e-10,
                 prestress=None, max_force=None):
        self.net = net
        #: bound of :func:`check_bond_forces` on the final state (None: none; a pre-stressed
        #: system, whose bonds carry more than its load at rest, is never bounded so)
        self.max_force = max_force
        self.f_ext = f_ext
        self.fixed = fixed
        self.owner = owner.copy()
        self.spring = spring
        self.u_prescribed = np.zeros((net.n_particles, 2)) if u_prescribed is None else u_prescribed
        resolve_method(solver)  # validates; "auto" is resolved per matrix size
        self.solver = solver
        self.rtol = rtol
        t = time.perf_counter()
        self.C = compatibility(net)
        self.k = np.asarray(net.stiffness, dtype=np.float64)
        # bond forces of the reference state (tension positive), as an extension offset
        # e0 = t0 / k: a one-sided bond carries k min(e0 + C u, 0) (a pre-stressed packing)
        self.e0 = np.zeros(net.n_bonds) if prestress is None else np.asarray(prestress, dtype=np.float64) / self.k
        self.timings = {"assemble": time.perf_counter() - t}
        self.timings["assemble_C"] = self.timings["assemble"]
        # a winkler spring on a dof owned by nobody belongs to the floor
        self.owner[(spring > 0) & ~fixed & (self.owner == bd.NONE)] = bd.FLOOR
        self.supported = fixed | (spring > 0)

    def floppy(self, active):
        b = np.flatnonzero(active & (self.k > 0))
        # every bond active (a harmonic solve): the network's own array, no copy
        bonds = self.net.bonds if len(b) == self.net.n_bonds else self.net.bonds[b]
        return b, find_floppy(self.net.n_particles, bonds, None, self.supported, positions=self.net.positions)

    def reduce(self, active):
        """Free dofs, rattler analysis and the stiffness restricted to them."""
        t = time.perf_counter()
        b, fl = self.floppy(active)
        self.timings["rattlers"] = self.timings.get("rattlers", 0.0) + time.perf_counter() - t
        if fl.removed.all() and np.any(self.f_ext):
            # nothing rigid is left to carry the load: a mechanism, not a solution of zeros
            raise SingularStiffnessError(
                f"every one of the {self.net.n_particles} particles is floppy (not rigidly held by the floor "
                "and walls, by the pebble game of micro.rigidity): the network is a mechanism; hold it "
                "(floor='rigid', walls='roller') or add bonds (K1 > 0)")
        t = time.perf_counter()
        alive_b = b[fl.bond_alive]
        k = np.zeros_like(self.k)
        k[alive_b] = self.k[alive_b]
        free = ~self.fixed & ~fl.removed[:, None]
        free_idx = np.flatnonzero(free.ravel())
        K = stiffness_matrix(self.C, k, self.spring)
        if len(fl.stabilised):
            kstab = float(np.mean(self.k[alive_b])) if len(alive_b) else 1.0
            p, v = fl.stabilised, fl.perpendicular
            r = np.concatenate([2 * p, 2 * p, 2 * p + 1, 2 * p + 1])
            c = np.concatenate([2 * p, 2 * p + 1, 2 * p, 2 * p + 1])
            d = kstab * np.concatenate([v[:, 0] ** 2, v[:, 0] * v[:, 1], v[:, 0] * v[:, 1], v[:, 1] ** 2])
            K = (K + sp.csr_matrix((d, (r, c)), shape=K.shape)).tocsr()
        held = np.flatnonzero(self.fixed.ravel())
        up = self.u_prescribed.ravel()
        # the prescribed displacements' load on the free dofs, K[free, held] u[held], as one
        # product with the full matrix (no column slice of it)
        load_up = None
        if np.any(up[held]):
            v = np.zeros(K.shape[0])
            v[held] = up[held]
            load_up = (K @ v)[free_idx]
        if self.solver == "amg":
            # AMG works on the full node-blocked matrix with the held dofs decoupled: built
            # from K in place, without the reduced copy (memory at 10^7 particles)
            Kff, Kemb = None, _decoupled(K, free.ravel())
        else:
            Kff, Kemb = K[free_idx][:, free_idx], None
        del K
        # loads no spring can carry are dropped (reported by finish): on removed particles,
        # and across the line of a collinear particle
        f_eff = self.f_ext.copy()
        f_eff[fl.removed] = 0.0
        if len(fl.stabilised):
            p, v = fl.stabilised, fl.perpendicular
            f_eff[p] -= np.einsum("ij,ij->i", f_eff[p], v)[:, None] * v
        rhs = f_eff.ravel()[free_idx].copy()
        if load_up is not None:
            rhs -= load_up
        self.timings["assemble"] += time.perf_counter() - t
        return dict(k=k, free=free, free_idx=free_idx, K=Kff, K_embedded=Kemb, rhs=rhs, floppy=fl, f_eff=f_eff)

    def factor(self, red):
        t = time.perf_counter()
        if self.solver == "amg":
            # node-blocked full system, rigid-body modes as near-null space
            n_full = 2 * self.net.n_particles
            Kfull = red.pop("K_embedded", None)
            if Kfull is None:
                Kfull = embed(red["K"], red["free_idx"], n_full)
            B = rigid_body_modes(self.net.positions - self.net.positions.mean(axis=0))
            # the node-blocked copy is AMG's fine matrix; the CSR one is dropped before its set-up
            holder = [Kfull.tobsr(blocksize=(2, 2))]
            del Kfull
            F = EmbeddedFactor(AmgFactor(holder, near_null=B, rtol=self.rtol, blocksize=2),
                               red["free_idx"], n_full)
        else:
            F = factorize(red["K"], self.solver, rtol=self.rtol)
        self.timings["factorize"] = self.timings.get("factorize", 0.0) + time.perf_counter() - t
        return F

    def displacement(self, red, x) -> np.ndarray:
        u = self.u_prescribed.copy().ravel()
        u[~self.fixed.ravel()] = 0.0
        u[red["free_idx"]] = x
        u = u.reshape(-1, 2)
        u[red["floppy"].removed] = 0.0
        return u

    def finish(self, red, u, active, *, load_particle, info, check=True, u_strain=None):
        """Bond forces, reactions, balance check; a :class:`MicroSolution`.

        ``u_strain``: displacements minus a rigid-body motion (``C`` annihilates it), used for
        the bond extensions to avoid cancellation when the rigid part is huge (soft floors)."""
        net = self.net
        fl = red["floppy"]
        t = red["k"] * (self.C @ (u if u_strain is None else u_strain).ravel() + self.e0)
        internal = -(self.C.T @ t).reshape(-1, 2)
        f_eff = red["f_eff"]
        reactions = -(internal + f_eff)
        # free dofs must balance; floor springs exert -s u on theirs
        free = red["free"]
        sprung = free & (self.spring > 0)
        scale = max(np.abs(self.f_ext).max(initial=0.0), np.abs(reactions[self.fixed]).max(initial=0.0), 1e-300)
        unbalanced = np.where(free, reactions - np.where(sprung, -self.spring * u, 0.0), 0.0)
        # stabilised collinear particles: the stabiliser must carry (almost) nothing
        residual = float(np.abs(unbalanced).max(initial=0.0) / scale)
        reactions = np.where(self.fixed | sprung, reactions, 0.0)
        reactions[sprung & ~self.fixed] = (-self.spring * u)[sprung & ~self.fixed]
        reactions[fl.removed] = 0.0
        limit = RESIDUAL_LIMIT
        if info.get("solver") == "amg":
            # CG stops at |r|_2 <= amg_rtol |b|_2, which bounds the largest unbalanced force by
            # amg_rtol |b|_2: the balance the user's tolerance asked for
            b2 = float(np.linalg.norm(red["rhs"])) if len(red["rhs"]) else 0.0
            limit = max(RESIDUAL_LIMIT, 1.01 * self.rtol * b2 / scale)
        if check and not residual <= limit:
            worst = np.abs(unbalanced).max(axis=1)
            bad = np.flatnonzero(worst > limit * scale)
            bad = bad[np.argsort(-worst[bad], kind="stable")]
            shown = ", ".join(str(int(p)) for p in bad[:12]) + (f", ... ({len(bad)} in all)" if len(bad) > 12 else "")
            err = SingularStiffnessError(
                f"the solve left an unbalanced force of {residual:.3g} (relative to the load; at most "
                f"{limit:.1g} is accepted) on particles {shown}: the network has a floppy mode (a "
                "mechanism) that the graph checks did not remove, or a near-mechanism there (e.g. a "
                "particle held by nearly collinear bonds) makes the stiffness too ill-conditioned "
                "for the chosen solver"
            )
            err.particles = bad
            raise err
        dropped = float(np.abs(self.f_ext - f_eff).sum())
        if dropped > 0:
            warnings.warn(
                f"{fl.removed.sum()} floppy particles removed and {len(fl.stabilised)} collinear particles "
                f"stabilised carried a load of total magnitude {dropped:.3g}, which no spring can balance; "
                "that load was dropped", DroppedLoadWarning, stacklevel=3)
        info = dict(info)
        info.update(
            n_dof=int(len(red["free_idx"])), n_particles=net.n_particles, n_bonds=net.n_bonds,
            residual=residual, n_rattlers=int(fl.removed.sum()), n_stabilised=int(len(fl.stabilised)),
            stabilised=fl.stabilised, dropped_load=float(dropped), timings=dict(self.timings),
        )
        open_b = ~active & (self.k > 0)
        sol = MicroSolution(network=net, displacements=u, bond_forces=t, open_bonds=open_b,
                            rattlers=fl.rattlers, external_forces=f_eff, reactions=reactions,
                            owner=self.owner, load_particle=load_particle, info=info)
        if check and not np.any(self.e0):
            held = self.fixed & (self.owner == bd.PRESCRIBED)
            check_bond_forces(sol, self.max_force, load_scale(self.f_ext, reactions, held))
        return sol


def _decoupled(K, free):
    """``K`` (CSR, consumed) with every held dof's row and column replaced by a diagonal entry
    of the mean diagonal: the reduced system embedded in the full one, for AMG's 2x2 node
    blocks.  Masked in place; one sum makes the result."""
    rows = np.repeat(free, np.diff(K.indptr))
    K.data *= rows & free[K.indices]
    del rows
    K.eliminate_zeros()
    d = K.diagonal()
    scale = float(d[free].mean()) if free.any() else 1.0
    return (K + sp.diags(np.where(free, 0.0, scale))).tocsr()


def _check_network(net):
    if not isinstance(net, Network):
        raise ValueError(f"net must be a micro.Network (from micro.triangular_lattice), got {type(net).__name__}")
    if np.any(net.tangential_stiffness != 0) or net.dofs_per_particle != 2:
        raise ValueError("tangential_stiffness: tangential (frictional) springs need rotational degrees of "
                         "freedom, which this solver does not have yet; use central springs only")
    if not np.all(np.isfinite(net.stiffness)) or np.any(net.stiffness <= 0):
        raise ValueError("stiffness: every bond stiffness must be finite and > 0 "
                         "(K1 = 0 lattices leave the horizontal bonds out instead)")


def solve(net, force=1.0, angle=90.0, floor="rigid", walls="roller", one_sided=False, gravity=0.0, *,
          top_force=0.0, load_particle=None, load_width=0.0, solver="auto", amg_rtol=1e-10, initial_open=None,
          max_iterations=100, weight=None, rtol=None, max_force=MAX_FORCE) -> MicroSolution:
    """Static response of a network to a point force (plus gravity and a top-row load).

    Parameters
    ----------
    net : Network
    force : float
        Point-force magnitude, >= 0, on ``load_particle`` (default the top-centre one).
    angle : float
        Degrees from the horizontal in [0, 180]; 90 pushes straight down.
    floor : str, tuple, dict, FloorModel or continuum.Floor
        ``"rigid"``, ``"frictionless"``, a winkler floor, or a scaled winkler floor
        ``("winkler_scaled", kn h / C22, kt h / C66)`` whose springs follow the network's
        height (see :mod:`micro.boundary`).
    walls : {"roller", "clamped", "free", "mirror"}
        ``"mirror"``: the side walls are mirror-symmetry planes through the wall particles'
        centres (:mod:`micro.boundary`: ``u_x = 0`` there, half-bonds ``2 K1`` tie the ends
        of the rows that do not reach the wall, floor springs, weights and top-row loads on
        the planes count half); a perfect lattice under them is solved exactly, at any
        size, by :func:`micro.series.floor_forces`.
    one_sided : bool
        Springs carry no tension (active-set solve, :mod:`micro.active_set`).  Needs a
        load that holds every particle (gravity) for the network to be stable.
    gravity : float
        Weight per particle (>= 0, in the force unit of ``force``; each particle of the
        network is pulled down by ``gravity``).  Not a body force per unit area, which
        :class:`continuum.Slab`'s ``gravity`` is: :func:`micro.body_force` converts.
    top_force : float
        Downward force on every top-row particle (>= 0).
    load_particle : int, optional
    load_width : float
        0 (default): the point force acts on ``load_particle`` alone.  Else the same force is
        spread uniformly over ``load_width`` particle diameters of the top surface, centred on
        ``load_particle`` (a top-row particle), each top-row particle taking the part over its
        own cell (:func:`micro.load.load_shares`: up to one diameter the loaded particle takes
        it all, 3 gives a third to it and to each neighbour): the load of the one-sided
        continuum of the same ``load_width`` (``continuum.solve``).  0 or in ``[1e-6, w_max]``,
        ``w_max`` twice the distance from ``load_particle`` to the nearer end of the top row's
        cells (:func:`micro.load.max_load_width`: the load stays on the top surface; the top
        row's length for its middle particle); ``info["load_width"]``.
    solver : {"auto", "pardiso", "splu", "spsolve", "amg"}
        Linear solver (:mod:`core.linsolve`); "auto" picks PARDISO when installed and
        the system is large enough to pay its start-up.
    amg_rtol : float
        Relative residual tolerance of the iterative "amg" solver (the speed/accuracy
        knob of huge systems), in ``[eps, 1)`` (``eps`` = 2.2e-16, :data:`AMG_RTOL_MIN`: no float64
        residual is smaller): CG stops at ``|r| <= amg_rtol |f|``, which the zero displacement
        already meets for ``amg_rtol >= 1``; direct solvers are exact to round-off.
    weight : float, optional
        The same as ``gravity``, spelled by its meaning (weight per particle); give one
        of the two.
    initial_open : (B,) bool, optional
        One-sided only: the starting set of open bonds (default: all closed).
    max_iterations : int
        One-sided only: limit on active-set iterations.
    rtol : float, optional
        Deprecated spelling of ``amg_rtol`` (a DeprecationWarning): ``rtol`` is the
        requested accuracy of a result elsewhere (:func:`continuum.solve`), not a linear
        solver's tolerance.
    max_force : float > 0 or None
        The largest bond force accepted, in units of the total load (the sum of the
        magnitudes of the applied forces; of the boundary's forces for a compression),
        default :data:`MAX_FORCE` (10).  Beyond it the network is near a mechanism and the
        state is refused (:class:`MechanismError`, ``reason="force"``, naming the bonds
        and particles; the refused state is ``err.solution``); ``None`` returns it.  The
        ratio is ``info["force_ratio"]``.

    Returns
    -------
    MicroSolution

    Raises
    ------
    MechanismError
        A bond force beyond ``max_force`` times the load (a near-mechanism).
    SingularStiffnessError
        A floppy mode the graph checks did not remove (the state would not balance).
    """
    _check_network(net)
    if rtol is not None:
        warnings.warn("micro.solve(rtol=...) is the AMG solver's tolerance, now spelled amg_rtol=...; rtol is "
                      "deprecated here", DeprecationWarning, stacklevel=3)
        amg_rtol = rtol
    if weight is not None:
        if gravity:
            raise ValueError(f"weight={weight!r} and gravity={gravity!r}: both are the weight per particle; "
                             "give one of them")
        gravity = checks.real("weight", weight, low=0.0, high=checks.MAX_FORCE)  # named as the caller spelled it
    if not isinstance(one_sided, (bool, np.bool_)):
        # a string such as "no" is truthy: it would quietly switch the active set on
        raise ValueError(f"one_sided must be True or False, got {one_sided!r}")
    if one_sided and solver == "amg":
        # refused before the solver is looked up: the reason holds whether pyamg is installed or not
        raise ValueError(
            "solver='amg' is not available with one_sided=True: open bonds leave near-mechanisms "
            "that the rigid-body-mode AMG preconditioner cannot handle; use solver='auto', "
            "'pardiso' or 'splu'"
        )
    if max_force is not None:
        max_force = checks.positive("max_force", max_force)
    fm = bd.floor_model(floor, net)
    checks.choice("walls", walls, bd.WALL_KINDS)
    f_ext, lp = external_forces(net, force, angle, gravity, top_force, load_particle, load_width)
    if walls == "mirror":
        f_ext = _mirror_loads(net, f_ext, lp, gravity, top_force, load_width)
    fixed, owner, spring = bd.constraints(net, fm, walls)
    system = LinearSystem(net, f_ext, fixed, owner, spring, solver=solver,
                          rtol=checks.real("amg_rtol", amg_rtol, low=AMG_RTOL_MIN, high=1.0, high_open=True),
                          max_force=max_force)
    _check_supports(system)
    _check_isostatic(net, walls)
    info = dict(floor=fm.describe(), walls=walls, one_sided=bool(one_sided), force=float(force),
                angle=float(angle), gravity=float(gravity), top_force=float(top_force),
                load_width=float(load_width) or 0.0)  # -0.0, the point force, recorded as 0
    if one_sided:
        max_iterations = checks.integer("max_iterations", max_iterations, low=1)
        check_held(system)  # particles that can only hang: refused before iterating
        try:
            return active_set.solve_one_sided(system, load_particle=lp, info=info, initial_open=initial_open,
                                   max_iterations=max_iterations)
        except (ActiveSetConvergenceError, ActiveSetCyclingError) as err:
            # no consistent set: name the particles when no tension-free equilibrium exists
            found = diagnose(system, err)
            if found is err:
                raise
            raise found from err
    return solve_harmonic(system, load_particle=lp, info=info)


def _mirror_loads(net, f_ext, lp, gravity, top_force, load_width=0.0):
    """Loads on a mirror plane count half: the particle is shared by two cells."""
    walled = np.union1d(net.left_particles, net.right_particles)
    if lp in walled:
        raise ValueError(f"load_particle={lp} sits on a mirror wall (walls='mirror'), where a point force "
                         "is shared by two cells; load a particle inside the walls")
    if load_width and np.isin(load_shares(net, lp, load_width)[0], walled).any():
        raise ValueError(f"load_width={load_width:g} reaches a mirror wall (walls='mirror'), where a load is "
                         "shared by two cells; narrow the load or load a particle farther from the walls")
    f = f_ext.copy()
    f[walled, 1] += 0.5 * gravity
    f[np.intersect1d(walled, net.top_particles), 1] += 0.5 * top_force
    return f


def refine(K, b, x, F, tol=1e-14, max_steps=4):
    """Iterative refinement of a direct solve (ill-conditioned cases: very soft floors,
    extreme stiffness ratios): ``x += F(b - K x)`` until the residual is below
    ``tol * |b|``.  Returns ``(x, steps)``."""
    if F.method == "amg" or not len(b):
        return x, 0
    bn = np.abs(b).max()
    for step in range(max_steps + 1):
        r = b - K @ x
        if not np.abs(r).max() > tol * bn:
            return x, step
        if step < max_steps:
            x = x + F.solve(r)
    return x, max_steps


def _check_supports(system):
    """Refuse supports that leave a rigid-body motion (before factorising)."""
    sup = system.supported
    if not sup[:, 0].any():
        raise ValueError(
            "floor and walls hold no horizontal displacement (e.g. floor='frictionless' or a winkler floor "
            "with kt=0, and walls='free'): the network can slide sideways; use walls='roller' or a floor "
            "with tangential stiffness")
    if not sup[:, 1].any():
        raise ValueError("nothing holds the network vertically; use a floor")


def _check_isostatic(net, walls):
    if net.K1 == 0.0 and walls == "free":
        raise ValueError(
            "K1=0 (isostatic lattice, no horizontal springs) with walls='free' is a mechanism: the row ends "
            "have a single bond below them and the stiffness is singular; use walls='roller' or 'clamped' "
            "(then the isostatic lattice is solved), or a small K1 > 0")


def solve_harmonic(system: LinearSystem, *, load_particle, info) -> MicroSolution:
    if np.any(system.e0):
        raise ValueError("prestress: a pre-stressed reference state is supported with one-sided springs only")
    t0 = time.perf_counter()
    active = np.ones(system.net.n_bonds, dtype=bool)
    red = system.reduce(active)
    F = system.factor(red)
    t = time.perf_counter()
    R = _floating_modes(system, red)
    rhs = red["rhs"]
    if R is not None:
        # soft floor: split off the rigid motion the floor springs alone resist, so that
        # bond extensions are not differences of huge displacements
        S = system.spring.ravel()[red["free_idx"]]
        a = np.linalg.solve(R.T @ (S[:, None] * R), R.T @ rhs)
        rhs = rhs - S * (R @ a)
    x = F.solve(rhs) if len(rhs) else np.zeros(0)
    x, refinements = refine(red.get("K"), rhs, x, F)
    system.timings["solve"] = time.perf_counter() - t
    u_strain = None
    if R is not None:
        u_strain = system.displacement(red, x)
        x = x + R @ a
    u = system.displacement(red, x)
    info = dict(info, solver=F.method, iterations=0, refinements=refinements)
    if F.method == "amg":
        info["cg_iterations"] = F.iterations
        info["amg_soft_modes"] = F.n_soft_modes
    sol = system.finish(red, u, active, load_particle=load_particle, info=info, u_strain=u_strain)
    sol.info["timings"]["total"] = time.perf_counter() - t0 + system.timings["assemble_C"]
    return sol


def _floating_modes(system, red):
    """Rigid-body modes (on the free dofs) held only by floor springs, or None.

    Translations and the rotation about the centroid that vanish on every held dof and
    on removed particles; only relevant with a winkler floor."""
    if not np.any(system.spring) or np.any(system.u_prescribed):
        return None
    pos = system.net.positions - system.net.positions.mean(axis=0)
    R = rigid_body_modes(pos)
    held = system.fixed.ravel()
    ok = [j for j in range(3) if not np.any(R[held, j])]
    if not ok:
        return None
    return R[red["free_idx"]][:, ok]
