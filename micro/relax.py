"""A packing loaded in the engine: the cross-check of the quasi-static frictional solver.

:func:`relax_load_path` puts a :class:`~micro.packing.Packing` into one LAMMPS session
(the contact law, walls, damping and rest criterion of :mod:`micro.deposition`, its
``_setup``, ``_relax`` and ``_read``), with the packing's tangential-spring history, lets it
come to rest under its own load, then ramps a point force on the load particle from zero
through ``increments`` equal levels, relaxing the packing by damped dynamics to the paper's
rest criterion (kinetic energy per particle below ``1e-9`` mean weight x mean radius, and
the largest net force below ``force_tol``) at every level, and reads each resting state back
(:class:`EngineState`).  :func:`compare_states` measures one such state against the
quasi-static solution of the same packing and load path (:func:`micro.solve` from
:attr:`EngineLoadPath.packing` with the same ``increments``), contact by contact.

Setting the history.  LAMMPS keeps the tangential spring of every contact as a history
vector ``h`` (the tangential displacement of ``i``'s contact point relative to ``j``'s,
built up as ``h += dt v_t`` each step from the relative tangential velocity ``v_t`` at the
contact, with the disk radii as lever arms); no command sets it.  A step with the
integrator off (no disk moves) and velocities ``V`` adds ``dt G V`` to every contact's
``h``: with ``G`` the tangential rows of the contact kinematics (:mod:`micro.contact`, the
radii as levers), the least-norm ``V`` of ``G V dt = xi`` sets the packing's springs
``xi`` (:attr:`Packing.tangential_displacement`, ``h . t = -xi``) in one step.  The step
length is made huge (the dashpots then see a vanishing velocity) and the step is split
into several, since LAMMPS takes the tangential part at the half-step normal (an error of
second order in the step); the springs left are read back, corrected the same way, and
the state is checked against LAMMPS's net forces.  ``G`` has a row per contact and three
columns per disk: a packing with more contacts than ``3 N`` (a crystal) can carry springs
no velocities make -- those are refused (a packing whose springs are all zero, such as
:func:`micro.hexagonal_packing`, needs none).

What differs between the two, by construction (measured by :func:`compare_states`):

- geometry: LAMMPS moves the disks (normals, lever arms and overlaps follow them); the
  solver is linear about the resting configuration and keeps the resting forces' directions
  fixed (no initial-stress stiffness), so forces differ by about
  ``(|f_0| + F) |u| / d``, ``|u| ~ F / kn`` -- first order in ``F / kn``;
- path: LAMMPS reaches each level by a ramp and damped oscillations, slipping where the
  motion overshoots; the solver follows the static path, so slip histories, and with them
  the tangential forces of contacts that slipped, can differ beyond that bound;
- rest: LAMMPS stops at its rest criterion, the solver balances to round-off;
- contacts: LAMMPS closes new contacts, the solver only has the resting ones.

Units as in :mod:`micro.packing` (mean diameter, mean weight; the time unit
``sqrt(d / g)``); signs and contact conventions of :class:`~micro.packing.Packing`.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from core import checks
from core.diagnostics import ModelWarning

from . import engine
from .contact import contacts
from .coulomb import OPEN, SLIP, STICK
from .deposition import (
    _INTEGRATE_ROT,
    REST_ENERGY,
    NotAtRestError,
    _build,
    _contact_state,
    _drag,
    _kinetic_energy,
    _net_force,
    _read,
    _relax,
    _rotations,
    _run,
    _setup,
    _timestep,
    _walls,
)
from .friction import PackingInstabilityError, PackingSolution
from .load import point_force
from .packing import FLOOR, LEFT, RIGHT, Packing

#: Sub-steps of one history setting, and correction passes after it.
HISTORY_SUBSTEPS = 8
HISTORY_PASSES = 4
#: Length of the history-setting steps (time units): the dashpots see ``xi / HISTORY_DT``.
HISTORY_DT = 1e9


@dataclass(frozen=True, eq=False)
class EngineState:
    """A loaded state of a packing at rest in the engine.

    Attributes
    ----------
    load_factor : float
        Fraction of the point force applied.
    force : (2,)
        The point force ``(fx, fz)`` on ``load_particle`` (mean weights).
    positions, displacements : (N, 2)
        Disk centres (the resting packing's frame) and their change from rest.
    rotations : (N,)
        Rotation of every disk from rest (radians, counter-clockwise in ``(x, z)``).
    bonds : (C, 2)
        The touching pairs ``i < j`` (new contacts included), sorted.
    normal_forces, tangential_forces : (C,)
        Their forces (tension positive; the tangential force on ``j`` along ``t``).
    wall_particles, wall_side, wall_normal_forces, wall_tangential_forces : (W,)
        The wall contacts, as in :class:`~micro.packing.Packing`.
    load_particle : int
    friction, wall_friction : float
    info : dict
        ``steps`` (of this level), ``kinetic_energy`` (per particle, mean weight x mean
        radius), ``max_net_force``, ``wall_time`` and ``cpu_time`` (s, of this level),
        ``repaired_tangential``, ``readback_mismatch``.
    """

    load_factor: float
    force: np.ndarray
    positions: np.ndarray
    displacements: np.ndarray
    rotations: np.ndarray
    bonds: np.ndarray
    normal_forces: np.ndarray
    tangential_forces: np.ndarray
    wall_particles: np.ndarray
    wall_side: np.ndarray
    wall_normal_forces: np.ndarray
    wall_tangential_forces: np.ndarray
    load_particle: int
    friction: float
    wall_friction: float
    info: dict = field(default_factory=dict)

    def floor_forces(self):
        """``(particle, fz)`` of every floor contact: the vertical force the packing exerts
        on the floor (negative = pressing down), by floor particle (sorted)."""
        fl = self.wall_side == FLOOR
        p = self.wall_particles[fl]
        order = np.argsort(p, kind="stable")
        # the floor pushes the disk up by -f_n (n = (0, -1)): the disk presses down with f_n <= 0
        return p[order], self.wall_normal_forces[fl][order]

    def slipping(self):
        """``(C,)`` and ``(W,)`` bool: closed contacts on their Coulomb limit (to 1e-9)."""
        on = np.abs(self.tangential_forces) >= self.friction * np.abs(self.normal_forces) * (1 - 1e-9)
        w_on = np.abs(self.wall_tangential_forces) >= self.wall_friction * np.abs(self.wall_normal_forces) * (1 - 1e-9)
        return on & (self.normal_forces < 0) & (self.friction > 0), \
            w_on & (self.wall_normal_forces < 0) & (self.wall_friction > 0)


@dataclass(frozen=True, eq=False)
class EngineLoadPath:
    """The load path of :func:`relax_load_path`.

    Attributes
    ----------
    packing : Packing
        The resting state in the engine, where the load path starts (and the quasi-static
        solve of the comparison should start): ``pk`` relaxed in LAMMPS under its own load.
        Equal to ``pk`` up to the rest criterion when ``pk`` came from LAMMPS; a packing
        whose stored forces are not its overlaps times ``kn`` (``micro.hexagonal_packing``)
        settles to the forces of its overlaps.
    force, angle : float
        The full point force (mean weights) and its angle (degrees from the horizontal).
    states : tuple of EngineState
        One per level ``k / increments``, ``k = 1 .. increments``.
    info : dict
        ``wall_time``, ``cpu_time`` (s, all of it), ``rest_wall_time`` (setting up and
        relaxing the packing), ``load_wall_time``, ``load_cpu_time`` (the levels), ``steps``,
        ``history_passes``, ``history_error`` (largest spring error left, mean diameters),
        ``set_net_force`` (largest net force or torque in the engine once the springs are
        set, before any motion: the packing's own imbalance; NaN when none were set),
        ``rest_change`` (largest contact-force change from ``pk`` to :attr:`packing`, mean
        weights; contacts present in both), ``engine``, ``version``, ``timestep``.
    """

    packing: Packing
    force: float
    angle: float
    states: tuple
    info: dict = field(default_factory=dict)


# ----------------------------------------------------------------------------- history
def _box(pk, pos, radius):
    """The engine's box around a packing's walls and floor: room above a free top for disks a
    load throws up (they fall back under gravity)."""
    lid = pk.top_wall
    zhi = (lid if lid is not None else float((pos[:, 1] + radius).max())) + (4.0 if lid is not None else 40.0)
    return (pk.left_wall - 1.0, pk.right_wall + 1.0), (pk.floor_z - 1.0, zhi)


def _start(lmp, pk, pos, radius, mass, box, zeta, viscous, dt):
    """The disks at ``pos`` at rest in one engine session: the packing's contact law, walls,
    floor, drag and resting top force (the point force is not on)."""
    wall = _setup(lmp, radius, mass, pos, np.zeros((len(pos), 2)), box, pk.kn, pk.kt, pk.friction, pk.wall_friction,
                  zeta, pk.gravity, dt, rotations=True)
    _walls(lmp, wall, pk.left_wall, pk.right_wall, pk.floor_z, pk.top_wall)
    _drag(lmp, viscous)
    if pk.top_force > 0:
        lmp.command("group top id " + " ".join(str(int(i) + 1) for i in np.asarray(pk.top_particles, dtype=np.int64)))
        lmp.command(f"fix press top addforce 0 {-pk.top_force:.17g} 0")
    _run(lmp, 0, first=True)


def _history_matrix(pk, ct):
    """(M, 3N) CSR: the tangential relative displacement ``s`` of every contact per dof,
    with the radii as lever arms (LAMMPS's relative velocity at the contact)."""
    r = np.asarray(pk.radius, dtype=np.float64)
    wall = ct.wall
    levers = replace(ct, li=r[ct.i], lj=np.where(wall, 0.0, r[np.where(wall, 0, ct.j)]))
    return levers.matrices(pk.n_particles)[1].tocsr()


def _local(lmp, n):
    ids = np.asarray(lmp.numpy.extract_atom("id")).astype(np.int64) - 1
    if len(ids) != n:
        raise RuntimeError(f"LAMMPS lost {n - len(ids)} particles (they left the box)")
    return ids


def _set_velocities(lmp, n, V):
    """Velocities and angular velocities of the (N, 3) dofs ``V`` (x, z, theta)."""
    ids = _local(lmp, n)
    v = lmp.numpy.extract_atom("v")
    w = lmp.numpy.extract_atom("omega")
    v[:, 0], v[:, 1], v[:, 2] = V[ids, 0], V[ids, 1], 0.0
    w[:, 0], w[:, 1], w[:, 2] = 0.0, 0.0, V[ids, 2]


def _springs(pk, state, ct):
    """The springs ``xi`` LAMMPS holds for the contacts of ``pk`` (``-f_t / kt`` of the read
    state; 0 where LAMMPS has no such contact)."""
    key = _keys(pk.n_particles, state["bonds"], state["wp"], state["ws"])
    mine = _keys(pk.n_particles, pk.bonds, pk.wall_particles, pk.wall_side)
    ft = np.zeros(ct.n_contacts)
    _, a, b = np.intersect1d(mine, key, return_indices=True)
    ft[a] = np.concatenate([state["ft"], state["wft"]])[b]
    return -ft / pk.kt


def _set_history(lmp, pk, ct, dt, external, box, least_squares=False):
    """Give LAMMPS's tangential springs the packing's ``xi`` (module docstring); returns
    the passes made, the largest spring error left (mean diameters) and the largest net
    force or torque LAMMPS applies in the state set (NaN when nothing was set).

    ``least_squares``: where no velocities make the springs exactly (more contacts than
    dofs, or singular kinematics), set the least-squares springs and return the error left
    instead of refusing."""
    n = pk.n_particles
    target = np.concatenate([pk.tangential_displacement, pk.wall_tangential_displacement]).astype(np.float64)
    if pk.kt == 0 or not np.any(target):
        return 0, 0.0, float("nan")
    G = _history_matrix(pk, ct)
    solve = None
    if G.shape[0] > G.shape[1] and not least_squares:
        raise ValueError(f"pk: {G.shape[0]} contacts with tangential springs and only {G.shape[1]} dofs: "
                         "no velocities set springs that many (a crystal); only packings with fewer contacts "
                         "than 3 N, or without springs, can be loaded in the engine")
    if G.shape[0] <= G.shape[1]:
        # least-norm velocities: V = G^T y, (G G^T) y = b; G G^T is small and sparse (one row
        # per contact, coupled through shared disks)
        GGt = (G @ G.T).tocsc()
        try:
            lu = spla.factorized(GGt + 1e-14 * sp.identity(GGt.shape[0], format="csc") * abs(GGt).max())

            def solve(b):
                return G.T @ lu(b)
        except RuntimeError as exc:
            if not least_squares:
                raise ValueError(f"pk: its contacts' tangential kinematics are singular ({exc}); its springs "
                                 "cannot be set in the engine") from exc
    if solve is None:
        def solve(b):
            # the velocities whose springs are nearest (least squares) to the ones asked for
            return spla.lsqr(G, b, atol=1e-14, btol=1e-14, iter_lim=20 * G.shape[1])[0]
    lmp.command("unfix integrate")
    lmp.command(f"timestep {HISTORY_DT:.17g}")
    scale = max(float(np.abs(target).max()), 1e-300)
    err = scale
    passes = 0
    xi = np.zeros_like(target)
    for passes in range(1, HISTORY_PASSES + 1):
        V = solve(target - xi).reshape(n, 3) / (HISTORY_DT * HISTORY_SUBSTEPS)
        _set_velocities(lmp, n, V)
        for _ in range(HISTORY_SUBSTEPS):
            # with the setup (pre yes): the engine re-reads the step length
            _run(lmp, 1, first=True)
        _set_velocities(lmp, n, np.zeros((n, 3)))
        state = _read_state(lmp, pk, external, box)
        xi = _springs(pk, state, ct)
        err = float(np.abs(xi - target).max())
        if err <= 1e-12 * max(scale, 1.0):
            break
    lmp.command(f"timestep {dt:.17g}")
    lmp.command(f"fix integrate all {_INTEGRATE_ROT}")
    # the net force and torque LAMMPS applies in the state set: the packing's own imbalance
    return passes, err, float(np.abs(state["net"]).max())


# ----------------------------------------------------------------------------- read back
def _read_state(lmp, pk, external, box, force_tol=1e-5):
    """The contact state of the current configuration (:func:`deposition._contact_state`)."""
    n = pk.n_particles
    pos, radius, pl, pp, walls, net = _read(lmp, n)
    st = _contact_state(pos, radius, pl, pp, walls, net, external, left=pk.left_wall, right=pk.right_wall,
                        floor=pk.floor_z, top=pk.top_wall, kn=pk.kn, force_tol=force_tol)
    st.update(pos=pos, radius=radius, pl=pl, pp=pp, walls=walls, net=net)
    return st


def _keys(n, bonds, wp, ws):
    """One integer per contact: ``i N + j`` for pairs, ``-(4 i + side) - 1`` for walls."""
    bonds = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    return np.concatenate([bonds[:, 0] * n + bonds[:, 1],
                           -(4 * np.asarray(wp, dtype=np.int64) + np.asarray(ws, dtype=np.int64)) - 1])


# ----------------------------------------------------------------------------- the path
def _load_level(lmp, n, fvec, lam_prev, lam, first, ramp_steps, e_rest, ftol, check_every, max_steps):
    """Take the point force ``fvec`` on the group ``load`` from ``lam_prev`` to ``lam`` of it
    over ``ramp_steps`` and relax to rest; returns the steps (``first``: create the fix)."""
    s0 = int(lmp.get_thermo("step"))
    # linear in the step from the last level to this one, then held
    lmp.command(f"variable lam equal {lam_prev:.17g}+{lam - lam_prev:.17g}*ternary(step-{s0}>={ramp_steps},1,"
                f"(step-{s0})/{ramp_steps})")
    lmp.command(f"variable fx equal {fvec[0]:.17g}*v_lam")
    lmp.command(f"variable fz equal {fvec[1]:.17g}*v_lam")
    if first:
        lmp.command("fix point load addforce v_fx v_fz 0")
    _run(lmp, ramp_steps, first=True)  # the setup: a new or changed fix takes effect
    return _relax(lmp, n, e_rest, ftol, check_every, max_steps) + ramp_steps


def relax_load_path(pk: Packing, force=1.0, angle=90.0, increments=10, *, damping=0.5, viscous=1.0,
                    rest_energy=REST_ENERGY, force_tol=1e-5, ramp_steps=2000, check_every=500,
                    max_steps=2_000_000) -> EngineLoadPath:
    """Relax a packing in LAMMPS under a point force ramped from zero in equal levels.

    Parameters
    ----------
    pk : Packing
        The resting state to load (its positions, radii, walls, contact law and
        tangential springs; a lid ``top_wall`` is a wall too).
    force : float >= 0
        Full point force (mean weights) on ``pk.load_particle``.
    angle : float in [0, 180]
        Degrees from the horizontal; 90 pushes straight down.
    increments : int >= 1
        Load levels ``k / increments`` of the force, each relaxed to rest and read back
        (the quasi-static solve of the comparison takes the same ``increments``).
    damping, viscous, rest_energy, force_tol, check_every, max_steps
        As in :func:`micro.deposit`: contact damping (fraction of critical), background
        drag (per unit time), the rest criterion, the steps between rest checks and the cap
        per level (a :class:`~micro.deposition.NotAtRestError` if reached, or when the
        motion stops decaying).
    ramp_steps : int >= 1
        Steps over which the force goes linearly from one level to the next before the
        relaxation (a step change would ring the packing and slip contacts the static path
        does not).

    Returns
    -------
    EngineLoadPath

    Raises
    ------
    ValueError
        Bad input, naming the parameter; a packing whose springs cannot be set (a crystal
        with springs).
    micro.PackingInstabilityError
        The load throws disks out of the box (the top row gives way: ``reason`` ``"engine:
        lost disks"``, ``cause`` ``"engine"``, ``load_factor`` the last level at rest, ``target`` the
        level that gave way).
    micro.NotAtRestError
        A level did not come to rest within ``max_steps``, or its motion does not decay.
    RuntimeError
        The read-back does not add up.
    engine.EngineUnavailableError
        LAMMPS cannot be loaded.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    if not isinstance(pk, Packing):
        raise ValueError(f"pk must be a micro.Packing, got {type(pk).__name__}")
    fvec = point_force(force, angle)
    increments = checks.integer("increments", increments, low=1, high=10_000)
    zeta = checks.real("damping", damping, low=0.0, high=1.0, low_open=True)
    viscous = checks.nonnegative("viscous", viscous)
    e_rest = checks.positive("rest_energy", rest_energy)
    ftol = checks.positive("force_tol", force_tol)
    ramp_steps = checks.integer("ramp_steps", ramp_steps, low=1)
    check_every = checks.integer("check_every", check_every, low=1)
    max_steps = checks.integer("max_steps", max_steps, low=1)
    if 0.0 < pk.kt < 1e-9 * pk.kn:
        raise ValueError(f"pk: kt must be 0 or >= 1e-9 kn for the engine, got kt = {pk.kt!r}")
    n = pk.n_particles
    lp = int(pk.load_particle)
    pos = np.asarray(pk.positions, dtype=np.float64)
    radius = np.asarray(pk.radius, dtype=np.float64)
    mass = np.asarray(pk.weight, dtype=np.float64)
    top_p = np.asarray(pk.top_particles, dtype=np.int64)
    lid = pk.top_wall
    box = _box(pk, pos, radius)
    if np.any(pos[:, 0] - radius < box[0][0]) or np.any(pos[:, 1] - radius < box[1][0]):
        raise ValueError("pk: disks beyond its walls or floor (by more than a diameter)")
    resting = pk.resting_load()
    dt = _timestep(pk.kn, mass)
    ct = contacts(pk)
    states = []
    with engine.lammps_session() as lmp:
        _start(lmp, pk, pos, radius, mass, box, zeta, viscous, dt)
        passes, h_err, set_net = _set_history(lmp, pk, ct, dt, resting, box)
        steps = _relax(lmp, n, e_rest, ftol, check_every, max_steps)
        st = _read_state(lmp, pk, resting, box, ftol)
        meta = dict(pk.meta, engine_rest={"steps": steps, "kinetic_energy": _kinetic_energy(lmp) / n,
                                               "max_net_force": _net_force(lmp), "history_passes": passes,
                                               "history_error": h_err, "source": pk.meta.get("protocol")})
        rest = _build(st["pos"], st["radius"], mass, st["pl"], st["pp"], st["walls"], st["net"],
                      left=pk.left_wall, right=pk.right_wall, floor=pk.floor_z, top=lid, kn=pk.kn, kt=pk.kt,
                      mu=pk.friction, mu_w=pk.wall_friction, gravity=pk.gravity, force_tol=ftol, meta=meta,
                      top_particles=top_p, top_force=pk.top_force, shift=np.zeros(2), load_particle=lp)
        pos0 = st["pos"].copy()
        theta0 = _rotations(lmp, n)
        t_rest = time.perf_counter() - t0
        t1, c1 = time.perf_counter(), time.process_time()
        lmp.command(f"group load id {lp + 1}")
        lam_prev = 0.0
        for k in range(1, increments + 1):
            tk, ck = time.perf_counter(), time.process_time()
            lam = k / increments
            try:
                level_steps = _load_level(lmp, n, fvec, lam_prev, lam, k == 1, ramp_steps, e_rest, ftol,
                                          check_every, max_steps)
            except Exception as exc:  # LAMMPS raises a bare Exception with its error line
                if "Lost atoms" not in str(exc):
                    raise
                raise PackingInstabilityError(
                    f"in LAMMPS the load throws disks out of the box between {lam_prev:.3g} and {lam:.3g} of the "
                    f"force (the top gives way and rearranges; {exc})", np.zeros(0, dtype=np.int64), lam_prev,
                    "engine: lost disks", target=lam) from exc
            steps += level_steps
            ext = resting.copy()
            ext[lp] += lam * fvec
            ke, fmax = _kinetic_energy(lmp) / n, _net_force(lmp)
            st = _read_state(lmp, pk, ext, box, ftol)
            theta = _rotations(lmp, n) - theta0
            states.append(EngineState(
                load_factor=lam, force=lam * fvec, positions=st["pos"], displacements=st["pos"] - pos0,
                rotations=(theta + np.pi) % (2 * np.pi) - np.pi, bonds=st["bonds"], normal_forces=st["fn"],
                tangential_forces=st["ft"], wall_particles=st["wp"], wall_side=st["ws"],
                wall_normal_forces=st["wfn"], wall_tangential_forces=st["wft"], load_particle=lp,
                friction=pk.friction, wall_friction=pk.wall_friction,
                info={"steps": level_steps, "kinetic_energy": ke, "max_net_force": fmax,
                          "wall_time": time.perf_counter() - tk, "cpu_time": time.process_time() - ck,
                          "repaired_tangential": st["repaired"], "readback_mismatch": st["mismatch"]}))
            lam_prev = lam
        version = engine.version()
    # how far the engine's rest is from the packing given (contacts in both)
    a = _keys(n, pk.bonds, pk.wall_particles, pk.wall_side)
    b = _keys(n, rest.bonds, rest.wall_particles, rest.wall_side)
    _, ia, ib = np.intersect1d(a, b, return_indices=True)
    fa = np.column_stack([np.concatenate([pk.normal_forces, pk.wall_normal_forces]),
                          np.concatenate([pk.tangential_forces, pk.wall_tangential_forces])])
    fb = np.column_stack([np.concatenate([rest.normal_forces, rest.wall_normal_forces]),
                          np.concatenate([rest.tangential_forces, rest.wall_tangential_forces])])
    change = float(np.abs(fa[ia] - fb[ib]).max(initial=0.0))
    info = {"wall_time": time.perf_counter() - t0, "cpu_time": time.process_time() - c0, "rest_wall_time": t_rest,
                "load_wall_time": time.perf_counter() - t1, "load_cpu_time": time.process_time() - c1, "steps": steps,
                "history_passes": passes, "history_error": h_err, "set_net_force": set_net, "rest_change": change,
                "rest_contacts": (len(a), len(b), len(ia)), "engine": "LAMMPS", "version": version, "timestep": dt,
                "damping": zeta, "viscous": viscous, "rest_energy": e_rest, "force_tol": ftol, "ramp_steps": ramp_steps}
    return EngineLoadPath(packing=rest, force=float(force), angle=float(angle), states=tuple(states), info=info)


# ----------------------------------------------------------------------------- compare
def compare_states(state: EngineState, sol: PackingSolution, cone_tol=1e-2) -> dict:
    """An engine state against the quasi-static solution of the same packing and load.

    Contacts are matched by pair (and by particle and side for the walls); a contact of
    the solution missing from the engine's state has opened there (zero force).  Forces
    are in units of the point force ``F`` of the state.

    Slip sets: the solution's slipping contacts are exactly on their cones, the engine's
    only to its rest criterion and its geometry (a contact the solution slips can rest at
    0.999 of its cone in the engine, the tangential force differing by the geometric
    bound).  ``slip_diff`` counts the contacts slipping in one and below ``1 - cone_tol``
    of the cone in the other; ``slip_diff_strict`` those slipping in one only (the engine's
    slip to 1e-9 of its cone).

    Returns
    -------
    dict
        ``F``; ``fn_max``, ``fn_rms``, ``ft_max``, ``ft_rms``: largest and rms difference
        of the normal and tangential forces over the solution's contacts, over ``F``;
        ``fn_scale``: the largest normal force of either, over ``F``; ``floor_max``: largest
        difference of the floor forces (by floor particle) over ``F``; ``open_q``,
        ``open_e``, ``open_diff``: contacts open in the solution, in the engine, in one
        only; ``slip_q``, ``slip_e``, ``slip_diff``, ``slip_diff_strict``: the same for
        slipping contacts (above);
        ``new``, ``new_max``: contacts the engine closed that the solution does not have,
        and their largest force over ``F``; ``u_max``, ``du_max``: largest displacement of
        the solution and largest difference (mean diameters); ``rot_max``, ``drot_max``,
        ``drot_rel``: the same for rotations (radians; ``drot_rel = drot_max / rot_max``);
        ``rot_where``: the particle of the solution's largest rotation and its distance
        from the load particle (mean diameters).
    """
    if not isinstance(state, EngineState):
        raise ValueError(f"state must be an EngineState, got {type(state).__name__}")
    if not isinstance(sol, PackingSolution):
        raise ValueError(f"sol must be a PackingSolution, got {type(sol).__name__}")
    pk = sol.network
    n = pk.n_particles
    if len(state.positions) != n:
        raise ValueError(f"state has {len(state.positions)} particles, the solution's packing {n}")
    ct = sol.contacts
    wall = ct.wall
    q_keys = np.where(wall, -(4 * ct.i + np.maximum(ct.side, 0)) - 1, ct.i * n + np.where(wall, 0, ct.j))
    e_keys = _keys(n, state.bonds, state.wall_particles, state.wall_side)
    e_fn = np.concatenate([state.normal_forces, state.wall_normal_forces])
    e_ft = np.concatenate([state.tangential_forces, state.wall_tangential_forces])
    slip_p, slip_w = state.slipping()
    e_slip = np.concatenate([slip_p, slip_w])
    # the engine's values on the solution's contacts (absent: opened)
    order = np.argsort(e_keys, kind="stable")
    at = np.minimum(np.searchsorted(e_keys[order], q_keys), max(len(e_keys) - 1, 0))
    have = (e_keys[order][at] == q_keys) if len(e_keys) else np.zeros(len(q_keys), bool)
    idx = np.where(have, order[at] if len(e_keys) else 0, -1)
    fn_e = np.where(have, e_fn[np.maximum(idx, 0)], 0.0)
    ft_e = np.where(have, e_ft[np.maximum(idx, 0)], 0.0)
    sl_e = have & e_slip[np.maximum(idx, 0)]
    op_e = ~have | (fn_e >= 0)
    F = float(np.hypot(*state.force))
    F = F if F > 0 else 1.0
    fn_q, ft_q = sol.contact_normal_forces, sol.contact_tangential_forces
    op_q = sol.state == OPEN
    sl_q = sol.state == SLIP
    mu = sol.friction
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_e = np.where((fn_e < 0) & (mu > 0), np.abs(ft_e) / (mu * np.abs(fn_e)), 0.0)
        ratio_q = np.where((fn_q < 0) & (mu > 0), np.abs(ft_q) / (mu * np.abs(fn_q)), 0.0)
    near = 1.0 - checks.real("cone_tol", cone_tol, low=0.0, high=1.0)
    slip_diff = int(np.sum((sl_q & (ratio_e < near)) | (sl_e & (ratio_q < near))))
    new = np.setdiff1d(np.arange(len(e_keys)), idx[have])
    # floor forces by particle
    pe, fe = state.floor_forces()
    fl = np.flatnonzero(ct.side == FLOOR)
    pq, fq = ct.i[fl], fn_q[fl]
    allp = np.union1d(pe, pq)
    ve, vq = np.zeros(len(allp)), np.zeros(len(allp))
    ve[np.searchsorted(allp, pe)] = fe
    vq[np.searchsorted(allp, pq)] = fq
    alive = np.ones(n, bool)
    alive[sol.rattlers] = False
    du = np.hypot(*(state.displacements - sol.displacements)[alive].T)
    uq = np.hypot(*sol.displacements[alive].T)
    rq = np.abs(sol.rotations)
    drot = np.abs(state.rotations - sol.rotations)[alive]
    imax = int(np.argmax(rq))
    rot_max = float(rq.max(initial=0.0))
    return {
        "F": F,
        "fn_max": float(np.abs(fn_e - fn_q).max(initial=0.0) / F),
        "fn_rms": float(np.sqrt(np.mean((fn_e - fn_q) ** 2)) / F) if len(fn_q) else 0.0,
        "ft_max": float(np.abs(ft_e - ft_q).max(initial=0.0) / F),
        "ft_rms": float(np.sqrt(np.mean((ft_e - ft_q) ** 2)) / F) if len(ft_q) else 0.0,
        "fn_scale": float(max(np.abs(fn_q).max(initial=0.0), np.abs(e_fn).max(initial=0.0)) / F),
        "floor_max": float(np.abs(ve - vq).max(initial=0.0) / F),
        "open_q": int(op_q.sum()), "open_e": int(op_e.sum()), "open_diff": int(np.sum(op_q != op_e)),
        "slip_q": int(sl_q.sum()), "slip_e": int(sl_e.sum()), "slip_diff": slip_diff,
        "slip_diff_strict": int(np.sum(sl_q != sl_e)),
        "new": len(new), "new_max": float(np.abs(e_fn[new]).max(initial=0.0) / F),
        "u_max": float(uq.max(initial=0.0)), "du_max": float(du.max(initial=0.0)),
        "rot_max": rot_max, "drot_max": float(drot.max(initial=0.0)),
        "drot_rel": float(drot.max(initial=0.0) / rot_max) if rot_max > 0 else float("nan"),
        "rot_where": (imax, float(np.hypot(*(pk.positions[imax] - pk.positions[sol.load_particle])))),
    }


# ----------------------------------------------------------------------------- hand-over
#: A disk that moved farther than this (mean diameters) from the state handed over is
#: reported as moved by :func:`rearrange` (the quasi-static model's default bound).
MOVED = 0.1


@dataclass(frozen=True, eq=False)
class Rearrangement:
    """What :func:`rearrange` found: the refused load relaxed in the engine.

    Attributes
    ----------
    solution : RearrangedSolution
        The engine's state at rest at ``load_factor`` of the force, readable like any
        solution (force chains, floor forces, coarse-graining, tables; positions along the
        floor from the loaded particle's rest position, where the force was first applied,
        not from the disk, which may have rolled away): ``network`` is the
        rearranged packing (the disks where the engine left them, the contacts it has
        there, their forces and springs; its top layer and load particle are the original
        ones, and the point force is not part of its resting load but of
        ``solution.external_forces``); ``displacements`` and ``rotations`` are measured
        from the original packing's rest (``network.positions - displacements`` are its
        positions), as in the quasi-static solution, and its floor forces are placed in the
        original packing's frame (``network.load_x``: where the loaded disk rested, the
        continuum's load point, wherever that disk went); ``state`` marks the contacts on their
        Coulomb limit (to 1e-9) as slipping; ``info["residual"]``: the largest net force or
        torque over the force, the engine's rest precision.
    start : PackingSolution
        The quasi-static state handed over (``refusal.accepted``).
    load_factor : float
        Fraction of the point force of ``solution`` (1 when ``at_rest``).
    at_rest : bool
        The engine came to rest under the full force.  False: it did not (``reason``);
        ``solution`` is then the last level at which it did.
    reason : str or None
        Why not (disks thrown out of the box, the motion did not decay, the step cap).
    distance : (N,)
        How far every disk's centre moved from the state handed over (mean diameters).
    moved : (P,) int
        The disks with ``distance > MOVED`` (0.1 d), farthest first.
    kept, lost, gained : (K, 2) int
        Contacts kept, lost and gained from the state handed over (its closed contacts) to
        ``solution``: rows ``(i, j)``, ``i < j``, for pairs and ``(i, -1 - side)`` for the
        floor and walls (``side`` as :attr:`Packing.wall_side`); ``len(kept) + len(lost)``
        is the number of closed contacts handed over.
    levels : tuple of dict
        One per load level relaxed (the hand-over level first): ``load_factor``,
        ``steps``, ``kinetic_energy`` (per particle, mean weight x mean radius),
        ``max_net_force``, ``moved`` (disks beyond ``MOVED``), ``max_distance``, ``contacts``,
        ``floor_particles``, ``floor_forces`` (the disks on the floor, sorted, and the
        vertical force each exerts on it, negative = pressing down), ``wall_time``,
        ``cpu_time``.
    info : dict
        ``handover`` (the engine's forces in the state handed over, before any motion,
        against the solver's: ``force_change`` (largest, mean weights), ``unmatched``
        (closed contacts without overlap, which the engine cannot hold), ``extra`` (overlaps
        the solver has open), ``net_force`` (largest net force or torque there),
        ``history_error`` (tangential springs not set, mean diameters), ``history_passes``),
        ``wall_time``, ``cpu_time``, ``steps``, ``engine``, ``version``, ``rest_energy``,
        ``force_tol`` and the other engine settings.
    """

    solution: PackingSolution
    start: PackingSolution
    load_factor: float
    at_rest: bool
    reason: object
    distance: np.ndarray
    moved: np.ndarray
    kept: np.ndarray
    lost: np.ndarray
    gained: np.ndarray
    levels: tuple
    info: dict = field(default_factory=dict)

    def __repr__(self):
        rest = "at rest under the full force" if self.at_rest else \
            f"NOT at rest under the full force: {self.reason}; the state shown is at {self.load_factor:.3g} F"
        far = float(self.distance.max(initial=0.0))
        return (f"Rearrangement(from {self.start.info.get('load_factor', float('nan')):.3g} F in the engine, {rest}; "
                f"{len(self.moved)} disks moved > {MOVED:g} d (up to {far:.3g} d); contacts {len(self.kept)} kept, "
                f"{len(self.lost)} lost, {len(self.gained)} gained)")

    def report(self) -> str:
        """A few lines saying what rearranged (the command line prints them)."""
        s = self.start.info
        h = self.info["handover"]
        lines = [repr(self),
                 (f"  hand-over at {s.get('load_factor', float('nan')):.3g} of F = {s.get('force', 0.0):g} at "
                  f"{s.get('angle', 90.0):g} deg: engine forces differ from the solver's by up to "
                  f"{h['force_change']:.3g} weights ({h['unmatched']} closed contacts without overlap), springs "
                  f"set to {h['history_error']:.2g} d")]
        for lv in self.levels:
            lines.append(f"  {lv['load_factor']:.3g} F: {lv['moved']} disks moved > {MOVED:g} d (up to "
                         f"{lv['max_distance']:.3g} d), {lv['contacts']} contacts, {lv['steps']} steps, "
                         f"{lv['cpu_time']:.1f} s CPU")
        far = ", ".join(f"{int(p)} ({self.distance[p]:.3g} d)" for p in self.moved[:8])
        if len(self.moved):
            lines.append(f"  moved: {far}" + (f", ... ({len(self.moved)} in all)" if len(self.moved) > 8 else ""))
        return "\n".join(lines)


def _contact_keys(n, i, j, side):
    """(M,) one integer per contact, and (M, 2) rows ``(i, j)`` / ``(i, -1 - side)``."""
    i = np.asarray(i, dtype=np.int64)
    wall = np.asarray(side) >= 0
    jj = np.where(wall, -1 - np.asarray(side, dtype=np.int64), np.asarray(j, dtype=np.int64))
    return np.where(wall, -(4 * i + np.asarray(side, dtype=np.int64)) - 1, i * n + jj), np.column_stack([i, jj])


def _handover_packing(pk, acc, closed, pos):
    """The packing of the state handed over: its disks displaced, its closed contacts that
    overlap there (the engine has no others), their forces and springs as the solver left
    them.  Returns it and the number of closed contacts without overlap."""
    ct = acc.contacts
    pair = closed & ~ct.wall
    wall = closed & ct.wall
    b = np.column_stack([ct.i[pair], ct.j[pair]])
    d = pos[b[:, 1]] - pos[b[:, 0]]
    r = np.asarray(pk.radius, dtype=np.float64)
    ov = r[b].sum(axis=1) - np.hypot(d[:, 0], d[:, 1])
    wi, ws = ct.i[wall], ct.side[wall]
    plane = np.select([ws == FLOOR, ws == LEFT, ws == RIGHT],
                      [pos[wi, 1] - pk.floor_z, pos[wi, 0] - pk.left_wall, pk.right_wall - pos[wi, 0]],
                      (pk.top_wall if pk.top_wall is not None else np.inf) - pos[wi, 1])
    wov = r[wi] - plane
    keep, wkeep = ov > 0, wov > 0
    fn, ft = acc.contact_normal_forces, acc.contact_tangential_forces
    kt = pk.kt if pk.kt > 0 else 1.0
    hand = replace(pk, positions=pos, bonds=b[keep], normal_forces=fn[pair][keep], tangential_forces=ft[pair][keep],
                   tangential_displacement=-ft[pair][keep] / kt if pk.kt > 0 else np.zeros(int(keep.sum())),
                   wall_particles=wi[wkeep], wall_side=ws[wkeep], wall_normal_forces=fn[wall][wkeep],
                   wall_tangential_forces=ft[wall][wkeep],
                   wall_tangential_displacement=-ft[wall][wkeep] / kt if pk.kt > 0 else np.zeros(int(wkeep.sum())))
    return hand, int(np.sum(~keep) + np.sum(~wkeep))


def rearrange(refusal, *, increments=None, damping=0.5, viscous=1.0, rest_energy=REST_ENERGY, force_tol=1e-5,
              ramp_steps=2000, check_every=500, max_steps=2_000_000) -> Rearrangement:
    """Hand a load the quasi-static solve refused over to LAMMPS and report what rearranges.

    From the last state the solve accepted (``refusal.accepted``: the disks displaced and
    turned, the contacts closed, the tangential springs as the solver left them) the engine
    first relaxes the packing at that level of the point force (the hand-over), then takes
    the force on to the full load in ``increments`` equal levels, each ramped over
    ``ramp_steps`` and relaxed by damped dynamics to the paper's criterion (kinetic energy
    per particle below ``rest_energy`` mean weight x mean radius and the largest net force
    below ``force_tol``), as :func:`relax_load_path` does from zero.

    What the engine is given and what it is not.  Positions, rotations (for the report) and
    the tangential springs of the closed contacts are set (the springs by the history step
    of :func:`relax_load_path`; where the kinematics cannot make them exactly, as in a
    crystal with more contacts than ``3 N`` dofs, in the least-squares sense, the error left
    in ``info["handover"]["history_error"]``).  The normal forces cannot be set: the engine's
    are ``kn`` times the overlaps of the displaced disks.  For a packing that came from the
    engine they are the solver's forces to first order in the motion; for
    :func:`micro.hexagonal_packing`, whose resting forces are not its overlaps (polydisperse
    disks on a perfect lattice), they differ by up to ``info["handover"]["force_change"]``
    (tens of weights), closed contacts without overlap open, and the hand-over level settles
    to the engine's own state first: what is reported as moved then includes that settling
    (``levels[0]``).  Contacts the solver's geometry does not have (near pairs beyond the
    solve's ``gaps``) close in the engine where the disks meet.

    Parameters
    ----------
    refusal : micro.PackingInstabilityError
        The refusal of :func:`micro.solve` on a frictional packing, with its last accepted
        state (``refusal.accepted``; the solve's floor ``"rigid"`` and walls ``"roller"``, the
        packing's own friction, gravity and top force: the engine's walls are the packing's).
    increments : int, optional
        Load levels from the accepted level to the full force (default: steps of 0.05 of it,
        at least one).
    damping, viscous, rest_energy, force_tol, ramp_steps, check_every, max_steps
        As in :func:`relax_load_path` (``max_steps`` per level).

    Returns
    -------
    Rearrangement
        ``at_rest`` False when a level did not come to rest (disks thrown out of the box,
        the motion not decaying, the step cap): then ``solution`` is the last level at rest
        and a :class:`RearrangementWarning` says so (never a partial state without a word).

    Raises
    ------
    ValueError
        ``refusal`` is not a refusal of a frictional packing's solve with an accepted state,
        or was solved with a floor, walls or load the engine does not have; bad settings.
    engine.EngineUnavailableError
        LAMMPS cannot be loaded.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    if not isinstance(refusal, PackingInstabilityError):
        raise ValueError(f"refusal must be a micro.PackingInstabilityError (the refusal of micro.solve on a packing), "
                         f"got {type(refusal).__name__}")
    acc = getattr(refusal, "accepted", None)
    if not isinstance(acc, PackingSolution):
        raise ValueError(f"refusal: it carries no accepted state to hand over (cause {refusal.cause!r}, reason "
                         f"{refusal.reason!r}): only a frictional load path refused beyond a state it accepted "
                         "(err.accepted) can be handed to the engine; relax_load_path loads a packing from its rest")
    pk, inf = acc.network, acc.info
    lam_a = float(inf["load_factor"])
    if inf.get("floor") != "rigid" or inf.get("walls") != "roller":
        raise ValueError(f"refusal: solved with floor={inf.get('floor')!r}, walls={inf.get('walls')!r}; the engine "
                         "has the packing's own floor and walls with their friction (floor='rigid', walls='roller')")
    for name, mine in (("friction", pk.friction), ("wall_friction", pk.wall_friction), ("gravity", pk.gravity),
                       ("top_force", pk.top_force)):
        if not np.isclose(inf.get(name, mine), mine, rtol=1e-12, atol=0.0):
            raise ValueError(f"refusal: solved with {name}={inf[name]!r}, the packing's is {mine!r}; the engine runs "
                             "the packing's own contact law and resting load")
    if 0.0 < pk.kt < 1e-9 * pk.kn:
        raise ValueError(f"refusal: kt must be 0 or >= 1e-9 kn for the engine, got kt = {pk.kt!r}")
    fvec = point_force(inf["force"], inf["angle"])
    if increments is None:
        increments = max(1, int(np.ceil((1.0 - lam_a) / 0.05 - 1e-9)))
    increments = checks.integer("increments", increments, low=1, high=10_000)
    zeta = checks.real("damping", damping, low=0.0, high=1.0, low_open=True)
    viscous = checks.nonnegative("viscous", viscous)
    e_rest = checks.positive("rest_energy", rest_energy)
    ftol = checks.positive("force_tol", force_tol)
    ramp_steps = checks.integer("ramp_steps", ramp_steps, low=1)
    check_every = checks.integer("check_every", check_every, low=1)
    max_steps = checks.integer("max_steps", max_steps, low=1)

    n = pk.n_particles
    lp = int(acc.load_particle)
    pos = np.asarray(pk.positions, dtype=np.float64) + acc.displacements
    radius = np.asarray(pk.radius, dtype=np.float64)
    mass = np.asarray(pk.weight, dtype=np.float64)
    box = _box(pk, pos, radius)
    closed = acc.state != OPEN
    hand, unmatched = _handover_packing(pk, acc, closed, pos)
    ct_h = contacts(hand)
    resting = pk.resting_load()
    dt = _timestep(pk.kn, mass)
    before, before_rows = _contact_keys(n, acc.contacts.i[closed], acc.contacts.j[closed], acc.contacts.side[closed])
    levels, found, reason = [], None, None
    with engine.lammps_session() as lmp:
        _start(lmp, pk, pos, radius, mass, box, zeta, viscous, dt)
        # (the point force is not on yet: LAMMPS's net forces are those of the resting load)
        passes, h_err, _ = _set_history(lmp, hand, ct_h, dt, resting, box, least_squares=True)
        st = _read_state(lmp, hand, resting, box, ftol)
        net_a = np.array(st["net"], dtype=np.float64)
        net_a[lp, :2] += lam_a * fvec
        handover = dict(_handover_change(n, acc, closed, st), unmatched=unmatched, history_error=h_err,
                        history_passes=passes, net_force=float(np.abs(net_a).max()))
        theta0 = _rotations(lmp, n)
        lmp.command(f"group load id {lp + 1}")
        steps = 0
        plan = [lam_a] + [lam_a + (1.0 - lam_a) * k / increments for k in range(1, increments + 1)]
        lam_prev = lam_a
        for k, lam in enumerate(plan):
            tk, ck = time.perf_counter(), time.process_time()
            try:
                level_steps = _load_level(lmp, n, fvec, lam_prev, lam, k == 0, ramp_steps, e_rest, ftol,
                                          check_every, max_steps)
            except NotAtRestError as exc:
                reason = f"at {lam:.3g} F the engine did not come to rest ({exc})"
                break
            except Exception as exc:  # LAMMPS raises a bare Exception with its error line
                if "Lost atoms" not in str(exc):
                    raise
                reason = (f"between {lam_prev:.3g} and {lam:.3g} F the load throws disks out of the box (LAMMPS: "
                          f"{str(exc).strip()})")
                break
            steps += level_steps
            ext = resting.copy()
            ext[lp] += lam * fvec
            st = _read_state(lmp, hand, ext, box, ftol)
            found = {"st": st, "lam": lam, "theta": _rotations(lmp, n) - theta0, "ext": ext,
                         "ke": _kinetic_energy(lmp) / n, "fmax": _net_force(lmp)}
            dist = np.hypot(*(st["pos"] - pos).T)
            fl = np.flatnonzero(st["ws"] == FLOOR)
            fl = fl[np.argsort(st["wp"][fl], kind="stable")]
            levels.append({"load_factor": float(lam), "steps": int(level_steps), "kinetic_energy": found["ke"],
                               "floor_particles": st["wp"][fl].astype(np.int64), "floor_forces": st["wfn"][fl].copy(),
                               "max_net_force": found["fmax"], "moved": int(np.sum(dist > MOVED)),
                               "max_distance": float(dist.max(initial=0.0)), "contacts": len(st["bonds"]) + len(st["wp"]),
                               "wall_time": time.perf_counter() - tk, "cpu_time": time.process_time() - ck})
            lam_prev = lam
        version = engine.version()
    info = {"handover": handover, "wall_time": time.perf_counter() - t0, "cpu_time": time.process_time() - c0,
            "steps": steps, "engine": "LAMMPS", "version": version, "timestep": dt, "damping": zeta,
            "viscous": viscous, "rest_energy": e_rest, "force_tol": ftol, "ramp_steps": ramp_steps,
            "increments": increments}
    if found is None:
        raise _no_rest(refusal, reason, info)
    sol = _engine_solution(pk, acc, found, fvec, inf)
    st = found["st"]
    after, after_rows = _contact_keys(n, np.concatenate([st["bonds"][:, 0], st["wp"]]),
                                      np.concatenate([st["bonds"][:, 1], np.full(len(st["wp"]), -1)]),
                                      np.concatenate([np.full(len(st["bonds"]), -1), st["ws"]]))
    dist = np.hypot(*(st["pos"] - pos).T)
    moved = np.flatnonzero(dist > MOVED)
    moved = moved[np.argsort(-dist[moved], kind="stable")]
    at_rest = reason is None
    out = Rearrangement(solution=sol, start=acc, load_factor=float(found["lam"]), at_rest=at_rest, reason=reason,
                        distance=dist, moved=moved, kept=before_rows[np.isin(before, after)],
                        lost=before_rows[~np.isin(before, after)], gained=after_rows[~np.isin(after, before)],
                        levels=tuple(levels), info=info)
    if not at_rest:
        warnings.warn(f"micro.rearrange: the engine found no rest under the full force ({reason}); the state "
                      f"returned is the last level at rest, {found['lam']:.3g} F (Rearrangement.at_rest is False)",
                      RearrangementWarning, stacklevel=2)
    return out


class RearrangementWarning(ModelWarning):
    """:func:`rearrange` returns the last level at rest: the engine found none under the full force."""


def _no_rest(refusal, reason, info):
    err = NotAtRestError(f"micro.rearrange: the engine did not come to rest even at the hand-over level "
                         f"{refusal.load_factor:.3g} F ({reason})", "handover", info["steps"], float("nan"),
                         float("nan"), -1)
    err.info = info
    return err


def _handover_change(n, acc, closed, st):
    """The engine's contact forces in the state handed over (before any motion) against the
    solver's: the largest difference over the closed contacts (mean weights; a contact the
    engine does not have counts with force 0), and the overlaps the solver has open."""
    ct = acc.contacts
    mine, _ = _contact_keys(n, ct.i[closed], ct.j[closed], ct.side[closed])
    theirs = _keys(n, st["bonds"], st["wp"], st["ws"])
    fe = np.concatenate([st["fn"], st["wfn"]])
    fte = np.concatenate([st["ft"], st["wft"]])
    order = np.argsort(theirs, kind="stable")
    at = np.minimum(np.searchsorted(theirs[order], mine), max(len(theirs) - 1, 0))
    have = theirs[order][at] == mine if len(theirs) else np.zeros(len(mine), bool)
    idx = order[at]
    fn_e = np.where(have, fe[idx], 0.0)
    ft_e = np.where(have, fte[idx], 0.0)
    dfn = np.abs(fn_e - acc.contact_normal_forces[closed])
    dft = np.abs(ft_e - acc.contact_tangential_forces[closed])
    return {"force_change": float(max(dfn.max(initial=0.0), dft.max(initial=0.0))),
            "normal_change": float(dfn.max(initial=0.0)), "tangential_change": float(dft.max(initial=0.0)),
            "extra": int(np.sum(~np.isin(theirs, mine)))}


@dataclass(frozen=True, eq=False)
class RearrangedSolution(PackingSolution):
    """The engine's state at rest (:func:`rearrange`): a :class:`PackingSolution` whose
    ``network`` holds the disks where the engine left them and whose ``displacements`` are
    measured from the original packing's rest.

    Positions along the floor (:meth:`floor_forces`) are measured from where the point force
    was first applied (``network.load_x``, the loaded particle's rest position: the slab's
    frame, in which the continuum's force sits), not from the loaded disk itself: that disk may
    have rolled off along the top row (at 15 degrees on the 80 x 29 packing it ends at the
    wall, 40 d away)."""

    @property
    def rest_positions(self) -> np.ndarray:
        """(N, 2) the original packing's rest positions (``network.positions - displacements``)."""
        return np.asarray(self.network.positions, dtype=np.float64) - self.displacements


def _engine_solution(pk, acc, found, fvec, inf):
    """The engine's state at rest as a :class:`PackingSolution` of the rearranged packing."""
    st, lam = found["st"], found["lam"]
    n = pk.n_particles
    kt = pk.kt
    ft, wft = st["ft"], st["wft"]
    net = replace(pk, positions=st["pos"], bonds=st["bonds"], normal_forces=st["fn"], tangential_forces=ft,
                  tangential_displacement=-ft / kt if kt > 0 else np.zeros_like(ft), wall_particles=st["wp"],
                  wall_side=st["ws"], wall_normal_forces=st["wfn"], wall_tangential_forces=wft,
                  wall_tangential_displacement=-wft / kt if kt > 0 else np.zeros_like(wft),
                  rattlers=np.zeros(0, dtype=np.int64),
                  meta=dict(pk.meta, rearranged=True, load_factor=float(lam), force=inf["force"], angle=inf["angle"],
                            load_x=pk.load_x))
    ct = contacts(net)
    fn = np.concatenate([st["fn"], st["wfn"]])
    ftt = np.concatenate([ft, wft])
    mu = np.where(ct.side < 0, pk.friction, pk.wall_friction).astype(np.float64)
    state = np.where(fn < 0, STICK, OPEN).astype(np.int8)
    state[(state == STICK) & (mu > 0) & (np.abs(ftt) >= mu * np.abs(fn) * (1 - 1e-9))] = SLIP
    rot = acc.rotations + found["theta"]
    sol = RearrangedSolution(network=net, displacements=st["pos"] - np.asarray(pk.positions, dtype=np.float64),
                          rotations=(rot + np.pi) % (2 * np.pi) - np.pi, contact_normal_forces=fn,
                          contact_tangential_forces=ftt, state=state, friction=mu,
                          rattlers=np.zeros(0, dtype=np.int64), external_forces=found["ext"],
                          load_particle=int(acc.load_particle), contacts=ct,
                          info={"floor": inf["floor"], "walls": inf["walls"], "force": inf["force"], "angle": inf["angle"],
                                    "gravity": inf["gravity"], "top_force": inf["top_force"], "friction": pk.friction,
                                    "wall_friction": pk.wall_friction, "n_particles": n, "n_contacts": ct.n_contacts,
                                    "method": "engine (LAMMPS damped dynamics)", "solver": "LAMMPS",
                                    "load_factor": float(lam), "increments": [],
                                    "kinetic_energy": found["ke"], "max_net_force": found["fmax"]})
    scale = max(float(np.hypot(*fvec)) * lam, float(np.abs(pk.resting_load()).max()), 1e-300)
    g = sol._generalised()
    sol.info.update(residual=float(np.abs(g).max(initial=0.0) / scale), residual_force=float(np.abs(g).max()),
                    max_displacement=float(np.hypot(*sol.displacements.T).max(initial=0.0)),
                    max_rotation=float(np.abs(sol.rotations).max(initial=0.0)))
    return sol
