"""Packings of disks made by an engine: poured under gravity, or compressed isotropically.

Both protocols run LAMMPS (:mod:`micro.engine`) in 2D (``dimension 2``, ``fix
enforce2d``, disks with the disk moment of inertia, ``fix nve/sphere disc``), with

- particle contacts ``pair_style granular``: ``hooke`` normal (``kn``, force independent of
  the radii), ``linear_history`` tangential (``kt``, Coulomb limit ``friction``; with
  ``kt = 0`` ``linear_nohistory``, a tangential dashpot only) and ``mass_velocity`` damping;
- the floor, the side walls (and the lid of a compression) as ``fix wall/gran`` planes with
  the same contact law and their own friction ``wall_friction``.

Units: mean diameter 1, mean particle mass 1 and gravity 1 (so the mean weight is 1 and
the time unit is ``sqrt(d / g)``); the masses are proportional to the disk areas.

Rest: the run goes on in chunks until the kinetic energy (translational and rotational)
per particle is below ``rest_energy`` mean weights times the mean radius (the paper's
criterion, ``1e-9``) and the largest net force left on a particle is below
``force_tol`` mean weights.  Damping only matters on the way: the resting state is a static
equilibrium of the spring contact law alone.

Read back: positions, radii, the particle-particle contacts (``compute pair/local``:
the tangential force, with the normal force ``kn * overlap`` from the geometry, exact at
rest) and the wall contacts (``fix wall/gran ... contacts``: the force the wall exerts).
The tangential-spring history is ``xi = -f_t / kt``: LAMMPS rescales ``xi`` to the Coulomb
cap of a slipping contact, so at rest the relation holds for sticking and sliding contacts
alike.  The read-back is checked against the net force and torque LAMMPS applied to every
particle (see :func:`_repair_tangential` for the one LAMMPS defect this catches); a
mismatch above ``10 force_tol`` is an error, never a silently wrong packing.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse import csgraph

from core import checks
from core.diagnostics import PicklableError

from . import engine
from .lattice import check_size
from .packing import FLOOR, LEFT, RIGHT, TOP, Packing, find_rattlers, net_load, rattler_threshold, wall_normals

#: Size distributions of :func:`deposit` and :func:`compress_packing`.
SIZE_DISTRIBUTIONS = ("uniform", "bidisperse")

#: The paper's rest criterion: kinetic energy per particle in mean weights x mean radius.
REST_ENERGY = 1e-9
#: Revision of the pour and compression protocols: raised whenever a change makes a different
#: packing from the same parameters and seed, so that caches keyed by it (the pipeline's
#: packing cache) never serve a packing the code would no longer make.  2: the relaxation after
#: a contact-law change runs LAMMPS's setup (before, its time step was read from the heap).
PROTOCOL_REVISION = 2

MEAN_RADIUS = 0.5


# ----------------------------------------------------------------------------- input
def _check_seed(seed):
    """An integer seed (drawn when ``None``, and recorded, so every packing can be remade)."""
    if seed is None:
        return int(np.random.SeedSequence().entropy % (2**63))
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be None or an integer >= 0, got {seed!r}")
    return int(seed)


def _check_common(polydispersity, friction, wall_friction, kn, kt, size_distribution, size_ratio,
                  damping, rest_energy, force_tol):
    p = checks.real("polydispersity", polydispersity, low=0.0, high=1.0, high_open=True)
    mu = checks.nonnegative("friction", friction)
    mu_w = checks.nonnegative("wall_friction", wall_friction)
    kn = checks.positive("kn", kn)
    kt = checks.nonnegative("kt", kt)
    if kt > kn:
        # beyond kt = kn a linear tangential spring makes the contact stiffer sideways than
        # normally, which no elastic contact does (Mindlin: kt/kn = 2(1-nu)/(2-nu) <= 1)
        raise ValueError(f"kt must be in [0, kn] = [0, {kn:g}], got {kt!r}")
    if 0.0 < kt < 1e-9 * kn:
        # LAMMPS divides the tangential history by kt: a vanishing spring blows the run up
        raise ValueError(f"kt must be 0 (no tangential spring) or >= 1e-9 kn = {1e-9 * kn:.3g}, got {kt!r}")
    dist = checks.choice("size_distribution", size_distribution, SIZE_DISTRIBUTIONS)
    ratio = checks.real("size_ratio", size_ratio, low=1.0, high=10.0)
    zeta = checks.real("damping", damping, low=0.0, high=1.0, low_open=True)
    e = checks.positive("rest_energy", rest_energy)
    ftol = checks.positive("force_tol", force_tol)
    return p, mu, mu_w, kn, kt, dist, ratio, zeta, e, ftol


def sample_radii(n, polydispersity=0.0, size_distribution="uniform", size_ratio=1.4, rng=None):
    """Radii of ``n`` disks whose mean diameter is 1.

    ``"uniform"``: uniform in ``[Rmax (1 - polydispersity), Rmax]`` with
    ``Rmax = 0.5 / (1 - polydispersity / 2)``; ``"bidisperse"``: half the disks (the number
    rounded down) of diameter ratio ``size_ratio`` to the other half (O'Hern et al. 2003:
    1.4), each diameter spread by ``polydispersity`` as above, in a random order.
    """
    rng = np.random.default_rng(rng)
    if size_distribution == "uniform":
        rmax = MEAN_RADIUS / (1.0 - 0.5 * polydispersity)
        return rng.uniform(rmax * (1.0 - polydispersity), rmax, n)
    small = 2.0 * MEAN_RADIUS / (1.0 + size_ratio)
    base = np.where(np.arange(n) < n // 2, small, small * size_ratio)
    # exact mean diameter 1 also for odd n
    base *= MEAN_RADIUS / base.mean()
    spread = rng.uniform(1.0 - polydispersity, 1.0, n) / (1.0 - 0.5 * polydispersity)
    return rng.permutation(base) * spread


# ----------------------------------------------------------------------------- engine
def _contact_args(kn, kt, mu, zeta, m_eff):
    """``pair_coeff`` / ``fix wall/gran`` arguments of the linear spring-dashpot with Coulomb.

    ``mass_velocity`` damping is ``eta0 * m_eff * v_n``; ``eta0 = 2 zeta sqrt(kn / m_eff)``
    makes it a fraction ``zeta`` of the critical damping of a contact of effective mass
    ``m_eff``.  The tangential dashpot is half the normal one.
    """
    eta0 = 2.0 * zeta * np.sqrt(kn / m_eff)
    if kt == 0:
        # no tangential spring: LAMMPS's linear_history rescales the history of a sliding
        # contact by 1 / kt (NaN coordinates at kt = 0).  A tangential dashpot capped by
        # Coulomb carries nothing at rest, so the resting state is frictionless, as the
        # statics take kt = 0 to be.
        tangential = f"linear_nohistory 0.5 {mu:.17g}"
    else:
        tangential = f"linear_history {kt:.17g} 0.5 {mu:.17g}"
    return f"hooke {kn:.17g} {eta0:.17g} tangential {tangential} damping mass_velocity"


def _setup(lmp, radius, mass, pos, vel, box, kn, kt, mu, mu_w, zeta, gravity, dt, rotations=False):
    """A 2D granular system of disks at ``pos`` with velocities ``vel``; returns the
    contact arguments of the walls.  ``rotations``: every disk carries a unit vector
    (LAMMPS's dipole, turned by the integrator with the disk: ``update dipole``) from which
    :func:`_rotations` reads the angle the disk has turned through."""
    n = len(radius)
    (xlo, xhi), (zlo, zhi) = box
    lmp.commands_string(f"""
        units lj
        dimension 2
        boundary f f p
        atom_style {"hybrid sphere dipole" if rotations else "sphere"}
        atom_modify map array
        comm_modify vel yes
        region box block {xlo:.17g} {xhi:.17g} {zlo:.17g} {zhi:.17g} -0.5 0.5
        create_box 1 box
    """)
    x3 = np.zeros((n, 3))
    x3[:, :2] = pos
    v3 = np.zeros((n, 3))
    v3[:, :2] = vel
    lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, x3.ravel().tolist(), v3.ravel().tolist())
    ids = np.asarray(lmp.numpy.extract_atom("id")) - 1
    lmp.numpy.extract_atom("radius")[:] = radius[ids]
    lmp.numpy.extract_atom("rmass")[:] = mass[ids]
    pair = _contact_args(kn, kt, mu, zeta, 0.5)
    wall = _contact_args(kn, kt, mu_w, zeta, 1.0)
    lmp.commands_string(f"""
        pair_style granular
        pair_coeff * * {pair}
        neighbor {0.2 * 2 * radius.max():.6g} bin
        neigh_modify delay 0 every 1 check yes
        fix integrate all {_INTEGRATE_ROT if rotations else _INTEGRATE}
        fix plane all enforce2d
        compute ke all ke
        compute rke all erotate/sphere
        compute pl all pair/local force p1 p2 cutoff radius
        compute pp all property/local patom1 patom2 cutoff radius
        thermo_style custom step c_ke c_rke
        thermo 0
        timestep {dt:.17g}
    """)
    if rotations:
        lmp.command("set group all dipole 1 0 0")
    if gravity:
        lmp.command(f"fix gravity all gravity {gravity:.17g} vector 0 -1 0")
    return wall


#: The integrators of :func:`_setup` (disks; with the rotation tracker turned along).
_INTEGRATE = "nve/sphere disc"
_INTEGRATE_ROT = "nve/sphere update dipole disc"


def _rotations(lmp, n):
    """(N,) angle (radians, counter-clockwise) each disk has turned through since
    :func:`_setup` with ``rotations=True`` (in (-pi, pi]: far beyond what a static load turns)."""
    ids = np.asarray(lmp.numpy.extract_atom("id")).astype(np.int64) - 1
    mu = np.asarray(lmp.numpy.extract_atom("mu"))
    theta = np.empty(n)
    theta[ids] = np.arctan2(mu[:, 1], mu[:, 0])
    return theta


def _walls(lmp, wall, left, right, floor, top=None):
    """The floor and the two side walls (and a lid at ``top``): one ``fix wall/gran`` plane
    each (fix ``w<side>``), so that each reports its own contacts."""
    lmp.command(f"fix w{FLOOR} all wall/gran granular {wall} yplane {floor:.17g} NULL contacts")
    lmp.command(f"fix w{LEFT} all wall/gran granular {wall} xplane {left:.17g} NULL contacts")
    lmp.command(f"fix w{RIGHT} all wall/gran granular {wall} xplane NULL {right:.17g} contacts")
    if top is not None:
        lmp.command(f"fix w{TOP} all wall/gran granular {wall} yplane NULL {top:.17g} contacts")


def _drag(lmp, viscous):
    """Background drag on translation (``-viscous m v``) and rotation (the same rate for a
    mean disk, ``-viscous I_mean omega``): a rattler spinning in its cage would otherwise
    never come to rest."""
    if viscous > 0:
        lmp.command(f"fix drag all viscous {viscous:.17g}")
        lmp.command(f"fix spin all viscous/sphere {viscous * 0.5 * MEAN_RADIUS**2:.17g}")


def _kinetic_energy(lmp) -> float:
    return float(lmp.numpy.extract_compute("ke", 0, 0)) + float(lmp.numpy.extract_compute("rke", 0, 0))


def _net_force(lmp) -> float:
    """Largest net force component, or torque, on any particle (of the last step)."""
    f = np.asarray(lmp.numpy.extract_atom("f"))[:, :2]
    tq = np.asarray(lmp.numpy.extract_atom("torque"))[:, 2]
    return float(max(np.abs(f).max(), np.abs(tq).max())) if f.size else 0.0


def _run(lmp, steps, first=False):
    """``run steps``; ``first=False`` skips LAMMPS's setup (``pre no post no``), which is
    only right when nothing has changed since the last run: a ``pair_coeff``, a new or
    removed fix or a new time step takes effect only through the setup (with ``pre no`` the
    new ``pair granular`` contact model keeps an unset time step, whatever the heap held)."""
    lmp.command(f"run {int(steps)}" + ("" if first else " pre no post no"))


#: Time (units of ``sqrt(d / g)``) over which :func:`_relax` expects the motion to decay:
#: the background drag alone halves a free disk's kinetic energy in ``ln 2 / (2 viscous)``
#: (0.35 at the default), contact damping a rattler's in a few collisions, and a pour falls
#: its height in ``sqrt(2 h)``; kinetic energy and net force that have not halved within
#: this much damped motion are fed by something (:class:`NotAtRestError`).
DECAY_TIME = 200.0


class NotAtRestError(PicklableError, RuntimeError):
    """The engine's damped dynamics did not come to rest.

    Attributes
    ----------
    reason : str
        ``"max_steps"`` (still settling when the cap was reached) or ``"no decay"``: over
        :data:`DECAY_TIME` of damped motion neither the kinetic energy nor the largest net
        force halved -- energy is fed in (an engine instability, or a load that the packing
        cannot hold), so more steps would not help.
    steps : int
        Steps run.
    kinetic_energy : float
        Kinetic energy per particle at the end (mean weights x mean radius).
    net_force : float
        Largest net force component or torque on a particle at the end (mean weights).
    particle : int
        The particle (0-based, the engine's order: the particles as given) carrying it.
    """

    def __init__(self, message, reason, steps, kinetic_energy, net_force, particle):
        super().__init__(message)
        self.reason = str(reason)
        self.steps = int(steps)
        self.kinetic_energy = float(kinetic_energy)
        self.net_force = float(net_force)
        self.particle = int(particle)


def _largest_net_force(lmp):
    """(particle, its position (x, z)) of the largest net force component or torque."""
    ids = np.asarray(lmp.numpy.extract_atom("id")).astype(np.int64) - 1
    f = np.asarray(lmp.numpy.extract_atom("f"))[:, :2]
    tq = np.asarray(lmp.numpy.extract_atom("torque"))[:, 2]
    k = int(np.argmax(np.maximum(np.abs(f).max(axis=1), np.abs(tq))))
    return int(ids[k]), np.asarray(lmp.numpy.extract_atom("x"))[k, :2].copy()


def _relax(lmp, n, rest_energy, force_tol, check_every, max_steps, steps_done=0):
    """Run until at rest (kinetic energy per particle and largest net force); returns steps.

    The first chunk runs with LAMMPS's setup, so that whatever the caller changed before
    (contact law, walls, gravity, forces) takes effect; a motion that does not decay
    (:data:`DECAY_TIME`) or the cap ``max_steps`` is a :class:`NotAtRestError`."""
    e_tol = rest_energy * MEAN_RADIUS * n
    window = max(int(np.ceil(DECAY_TIME / float(lmp.extract_global("dt")))), check_every)
    steps = steps_done
    ref = None  # (kinetic energy, net force, step) the motion must fall below half of
    while True:
        _run(lmp, check_every, first=steps == steps_done)
        steps += check_every
        ke, fmax = _kinetic_energy(lmp), _net_force(lmp)
        if ke < e_tol and fmax < force_tol:
            return steps
        if ref is None or ke < e_tol or ke < 0.5 * ref[0] or fmax < 0.5 * ref[1]:
            ref = (ke, fmax, steps)
        stalled = steps - ref[2] >= window
        if stalled or steps >= max_steps:
            i, x_i = _largest_net_force(lmp)
            state = (f"kinetic energy per particle {ke / n:.3g}, largest net force {fmax:.3g} on disk {i} at "
                     f"({x_i[0]:.3g}, {x_i[1]:.3g})")
            if stalled:
                msg = (f"the motion does not decay: over the last {steps - ref[2]} steps ({DECAY_TIME:g} time "
                       f"units of damped dynamics) neither the kinetic energy nor the largest net force halved "
                       f"({state}); energy is being fed in -- an engine instability or a load the packing cannot "
                       f"hold -- and more steps would not bring it to rest")
            else:
                msg = (f"the packing did not come to rest within max_steps = {max_steps} steps ({state}); raise "
                       f"max_steps or relax rest_energy / force_tol")
            raise NotAtRestError(msg, "no decay" if stalled else "max_steps", steps, ke / n, fmax, i)


def _read(lmp, n):
    """Positions, radii and the contact data of the current state, in particle order."""
    _run(lmp, 0, first=True)  # evaluates the local computes on the current state
    ids = np.asarray(lmp.numpy.extract_atom("id")).astype(np.int64) - 1
    if len(ids) != n:
        raise RuntimeError(f"LAMMPS lost {n - len(ids)} particles (they left the box)")
    pos = np.empty((n, 2))
    pos[ids] = np.asarray(lmp.numpy.extract_atom("x"))[:, :2]
    radius = np.empty(n)
    radius[ids] = np.asarray(lmp.numpy.extract_atom("radius"))
    # copies: the numpy views point into LAMMPS's memory, freed when the session closes
    pl = np.array(lmp.numpy.extract_compute("pl", 2, 2), dtype=np.float64).reshape(-1, 3)
    pp = np.array(lmp.numpy.extract_compute("pp", 2, 2), dtype=np.float64).reshape(-1, 2).astype(np.int64) - 1
    walls = {}
    for side in (FLOOR, LEFT, RIGHT, TOP):
        if f"w{side}" in lmp.available_ids("fix"):
            arr = np.empty((n, 8))
            arr[ids] = np.asarray(lmp.numpy.extract_fix(f"w{side}", 1, 2)).reshape(-1, 8)
            walls[side] = arr
    # the net force and torque LAMMPS applies: the reference the read-back is checked against
    net = np.empty((n, 3))
    net[ids, :2] = np.asarray(lmp.numpy.extract_atom("f"))[:, :2]
    net[ids, 2] = np.asarray(lmp.numpy.extract_atom("torque"))[:, 2]
    return pos, radius, pl, pp, walls, net


def _pair_contacts(pos, radius, pl, pp):
    """The touching pairs as bonds ``i < j`` (sorted) and the tangential force on ``j``
    along ``t`` of each, from LAMMPS's tangential force on its atom ``I``."""
    a, b = pp[:, 0], pp[:, 1]
    d = pos[b] - pos[a]
    r = np.linalg.norm(d, axis=1)
    touching = radius[a] + radius[b] - r > 0
    a, b, ft_on_a = a[touching], b[touching], pl[touching, 1:3]
    swap = a > b
    i = np.where(swap, b, a)
    j = np.where(swap, a, b)
    # LAMMPS's p1, p2: the tangential force on its atom I; the force on j is minus that when
    # I = i, and that itself when I = j
    f_on_j = np.where(swap[:, None], ft_on_a, -ft_on_a)
    order = np.lexsort((j, i))
    i, j, f_on_j = i[order], j[order], f_on_j[order]
    n = pos[j] - pos[i]
    n /= np.linalg.norm(n, axis=1)[:, None]
    t = np.column_stack([-n[:, 1], n[:, 0]])
    return np.column_stack([i, j]), np.einsum("ij,ij->i", f_on_j, t)


def _wall_contacts(pos, radius, walls, left, right, floor, top):
    """(particle, side, overlap, tangential force) of every wall contact, sorted."""
    gaps = {FLOOR: pos[:, 1] - floor, LEFT: pos[:, 0] - left, RIGHT: right - pos[:, 0]}
    if top is not None:
        gaps[TOP] = top - pos[:, 1]
    parts, sides, overlap, ft = [], [], [], []
    for side, arr in walls.items():
        ov = radius - gaps[side]
        hit = np.flatnonzero((arr[:, 0] != 0) & (ov > 0))
        nx, nz = wall_normals([side])[0]
        # the force the particle exerts on the wall along t = (-n_z, n_x) is minus the
        # wall's force on it
        ft.append(-(arr[hit, 1:3] @ np.array([-nz, nx])))
        parts.append(hit)
        sides.append(np.full(len(hit), side, dtype=np.int8))
        overlap.append(ov[hit])
    parts = np.concatenate(parts).astype(np.int64)
    sides = np.concatenate(sides)
    overlap = np.concatenate(overlap)
    ft = np.concatenate(ft)
    order = np.lexsort((sides, parts))
    return parts[order], sides[order], overlap[order], ft[order]


# ----------------------------------------------------------------------------- analysis
def top_layer(positions, radius, left, right, samples_per_diameter=20):
    """The particles seen from above (highest surface over some ``x`` between the walls),
    sorted by ``x``.

    The surface is sampled every ``1 / samples_per_diameter``; each particle covers the
    samples under it (vectorised by repeating particles over their samples).
    """
    dx = 1.0 / samples_per_diameter
    xs0 = left + 0.5 * dx
    lo = np.ceil((positions[:, 0] - radius - xs0) / dx).astype(np.int64)
    hi = np.floor((positions[:, 0] + radius - xs0) / dx).astype(np.int64)
    m = int(np.floor((right - xs0) / dx)) + 1
    lo = np.clip(lo, 0, m - 1)
    hi = np.clip(hi, 0, m - 1)
    count = np.maximum(hi - lo + 1, 0)
    owner = np.repeat(np.arange(len(radius)), count)
    start = np.repeat(lo - np.cumsum(count) + count, count)
    sample = start + np.arange(count.sum())
    xs = xs0 + sample * dx
    h = positions[owner, 1] + np.sqrt(np.maximum(radius[owner] ** 2 - (xs - positions[owner, 0]) ** 2, 0.0))
    order = np.lexsort((-h, sample))
    first = np.r_[True, sample[order][1:] != sample[order][:-1]]
    top = np.unique(owner[order][first])
    return top[np.argsort(positions[top, 0], kind="stable")]


#: Unknowns of a block of :func:`_least_norm` solved by a dense ``lstsq``; larger blocks by LSQR.
DENSE_BLOCK = 200


def _least_norm(A, b):
    """Least-squares solution of least norm of the sparse system ``A x = b``, block by block.

    The rows and columns fall apart into the connected blocks of the bipartite graph of
    ``A`` (mismatched particles and their contacts: a few, small, wherever a read-back goes
    wrong), and the least-norm solution of a block-diagonal system is that of each block:
    dense ``lstsq`` (SVD) per block up to :data:`DENSE_BLOCK` unknowns, the same solution
    to round-off as one dense solve of all of ``A`` (whose memory, 3 x particles times
    contacts, is gigabytes once thousands of particles of a 1e5 pour mismatch); LSQR from
    zero (which also converges to the least-norm solution) beyond.  The loop runs over
    blocks, not particles."""
    m, n = A.shape
    graph = sp.bmat([[None, A], [A.T, None]], format="csr")
    _, label = csgraph.connected_components(graph != 0, directed=False)
    row_label, col_label = label[:m], label[m:]
    x = np.zeros(n)
    col_order = np.argsort(col_label, kind="stable")
    row_order = np.argsort(row_label, kind="stable")
    blocks, col_start = np.unique(col_label[col_order], return_index=True)
    col_end = np.append(col_start[1:], n)
    row_start = np.searchsorted(row_label[row_order], blocks, side="left")
    row_end = np.searchsorted(row_label[row_order], blocks, side="right")
    Acsr = A.tocsr()
    for c0, c1, r0, r1 in zip(col_start, col_end, row_start, row_end):
        cj, ri = col_order[c0:c1], row_order[r0:r1]
        if not len(ri):
            continue  # columns in no equation: 0, their least norm
        block = Acsr[ri][:, cj]
        if len(cj) <= DENSE_BLOCK:
            x[cj] = np.linalg.lstsq(block.toarray(), b[ri], rcond=None)[0]
        else:
            x[cj] = spla.lsqr(block, b[ri], atol=1e-15, btol=1e-15, conlim=1e15, iter_lim=20 * len(cj))[0]
    return x


def _repair_tangential(lammps_net, mine, pos, radius, bonds, ft, tol):
    """Correct the tangential forces that ``compute pair/local`` read from a wrong history slot.

    LAMMPS's ``pair granular`` ``single()`` finds a contact's history by searching ``j`` in
    ``i``'s list of the pair style's neighbour list; when the compute's own list stores the
    pair under the other atom, the search fails and the value read is another contact's (or
    uninitialised memory).  Such a contact shows as a mismatch between the net force and
    torque rebuilt from the read-back and the ones LAMMPS applied, on both its particles.
    The tangential forces of the contacts between two mismatched particles are then solved
    for, by least squares (:func:`_least_norm`), from LAMMPS's net forces and torques (three
    equations per mismatched particle); returns the corrected forces and the number of
    contacts changed.  A contact with a particle that matches is right (a wrong value shows
    on both particles), and is kept: solving for it too, from the equations of one of its
    particles only, would move it off its value and unbalance the particle that matched.
    """
    bad = np.abs(mine - lammps_net).max(axis=1) > tol
    if not bad.any():
        return ft, 0
    unknown = np.flatnonzero(bad[bonds[:, 0]] & bad[bonds[:, 1]])
    rows = np.flatnonzero(bad)
    where = -np.ones(len(radius), np.int64)
    where[rows] = np.arange(len(rows))
    i, j = bonds[unknown, 0], bonds[unknown, 1]
    d = pos[j] - pos[i]
    r = np.linalg.norm(d, axis=1)
    t = np.column_stack([-d[:, 1], d[:, 0]]) / r[:, None]
    ov = radius[i] + radius[j] - r
    # sparse: a few thousand mismatched particles of a 1e5 pour would make a dense
    # (3 x particles) x (contacts) matrix of gigabytes; two particles, three rows each, per contact
    cols = np.arange(len(unknown))
    R, C, V = [], [], []
    for p, sign, lever in ((i, -1.0, radius[i] - 0.5 * ov), (j, 1.0, radius[j] - 0.5 * ov)):
        k = where[p]
        ok = k >= 0
        R += [3 * k[ok], 3 * k[ok] + 1, 3 * k[ok] + 2]
        C += [cols[ok]] * 3
        V += [sign * t[ok, 0], sign * t[ok, 1], -lever[ok]]
    A = sp.csr_matrix((np.concatenate(V), (np.concatenate(R), np.concatenate(C))),
                      shape=(3 * len(rows), len(unknown)))
    # unknown contacts' current values taken out, then solved for: the least-squares solution
    # of least norm, as one dense lstsq of the whole matrix gives it, but block by block
    rhs = (lammps_net - mine)[rows].ravel() + A @ ft[unknown]
    sol = _least_norm(A, rhs)
    ft = ft.copy()
    changed = np.abs(sol - ft[unknown]) > tol
    ft[unknown] = sol
    return ft, int(changed.sum())


# ----------------------------------------------------------------------------- assembly
def _contact_state(pos, radius, pl, pp, walls, lammps_net, external, *, left, right, floor, top, kn, force_tol):
    """The contacts of a state read back by :func:`_read`, checked against LAMMPS's net forces.

    ``external`` (N, 2) is every external force on the disks (weight, top force, a point
    force).  Returns the bonds and their normal and tangential forces, the wall contacts
    ``(particle, side, normal force, tangential force)``, the largest contact force, the
    number of tangential forces repaired (:func:`_repair_tangential`) and the mismatch
    left (LAMMPS's damping and drag of the residual motion); a mismatch above the tolerance
    is a ``RuntimeError``.
    """
    n = len(radius)
    bonds, ft = _pair_contacts(pos, radius, pl, pp)
    d = pos[bonds[:, 1]] - pos[bonds[:, 0]]
    fn = -kn * (radius[bonds].sum(axis=1) - np.linalg.norm(d, axis=1))
    wp, ws, wov, wft = _wall_contacts(pos, radius, walls, left, right, floor, top)
    wfn = -kn * wov
    scale = max(np.abs(fn).max(initial=0.0), np.abs(wfn).max(initial=0.0), 1.0)
    # above the damping and drag forces of the residual motion, far below a wrong history
    tol = max(1e-9 * scale, 10.0 * force_tol)
    ext = np.zeros((n, 3))
    ext[:, :2] = external

    def net(ft):
        return net_load(n, pos, radius, bonds, fn, ft, wp, ws, wfn, wft, np.zeros(n), 0.0) + ext

    ft, repaired = _repair_tangential(lammps_net, net(ft), pos, radius, bonds, ft, tol)
    # what is left is LAMMPS's own damping and drag on the residual motion (<< tol at rest)
    mismatch = float(np.abs(net(ft) - lammps_net).max())
    if mismatch > tol:
        raise RuntimeError(f"the contact forces read back from LAMMPS do not add up to its net forces "
                           f"(mismatch {mismatch:.3g} of the largest contact force {scale:.3g})")
    return {"bonds": bonds.astype(np.int64), "fn": fn, "ft": ft, "wp": wp, "ws": ws, "wfn": wfn, "wft": wft,
            "scale": scale, "repaired": repaired, "mismatch": mismatch}


def _build(pos, radius, mass, pl, pp, walls, lammps_net, *, left, right, floor, top, kn, kt, mu, mu_w, gravity,
           force_tol, meta, top_particles=None, top_force=0.0, shift=None,
           load_particle=None):
    """The :class:`Packing` of a state at rest read back by :func:`_read`, in the frame with
    the floor at ``z = 0`` and the load particle at ``x = 0`` (``shift``: the frame's origin
    in LAMMPS's coordinates, default found from the state)."""
    n = len(radius)
    top_p = top_layer(pos, radius, left, right) if top_particles is None else np.asarray(top_particles)
    external = np.zeros((n, 2))
    external[:, 1] = -gravity * mass
    external[top_p, 1] -= top_force
    c = _contact_state(pos, radius, pl, pp, walls, lammps_net, external, left=left, right=right, floor=floor,
                       top=top, kn=kn, force_tol=force_tol)
    bonds, fn, ft, wp, ws, wfn, wft, scale = (c[k] for k in ("bonds", "fn", "ft", "wp", "ws", "wfn", "wft", "scale"))
    meta["repaired_tangential"] = c["repaired"]
    meta["readback_mismatch"] = c["mismatch"]
    xi = -ft / kt if kt > 0 else np.zeros_like(ft)
    wxi = -wft / kt if kt > 0 else np.zeros_like(wft)
    # a force below round-off of the largest is no load path
    needed = rattler_threshold(n, gravity > 0, kt > 0 and mu > 0, top_p if top_force > 0 else ())
    rattlers = find_rattlers(n, bonds, wp, needed, np.abs(fn) > 1e-12 * scale, np.abs(wfn) > 1e-12 * scale)
    centre = 0.5 * (left + right)
    # the top disk nearest the centre that something holds (a rattler cannot take a force)
    held = np.setdiff1d(top_p, rattlers)
    pick = held if len(held) else top_p
    load = int(pick[np.argmin(np.abs(pos[pick, 0] - centre))]) if load_particle is None else int(load_particle)
    if shift is None:
        shift = np.array([pos[load, 0], floor])
    floor = floor - shift[1]
    pos = pos - shift
    return Packing(
        positions=pos, radius=radius, weight=mass.copy(), bonds=bonds.astype(np.int64),
        normal_forces=fn, tangential_forces=ft, tangential_displacement=xi,
        wall_particles=wp, wall_side=ws, wall_normal_forces=wfn, wall_tangential_forces=wft,
        wall_tangential_displacement=wxi, left_wall=float(left - shift[0]), right_wall=float(right - shift[0]),
        kn=kn, kt=kt, friction=mu, wall_friction=mu_w, gravity=float(gravity), top_particles=top_p,
        load_particle=load, rattlers=rattlers, meta=meta, floor_z=float(floor),
        top_z=float(np.mean(pos[top_p, 1] + radius[top_p])),
        top_wall=None if top is None else float(top - shift[1]), top_force=float(top_force),
    )


def _timestep(kn, mass, radius_fraction=0.05):
    """A twentieth of the collision time ``pi sqrt(m_eff / kn)`` of the lightest pair."""
    m_eff = 0.5 * mass.min()
    return radius_fraction * np.pi * np.sqrt(m_eff / kn)


def _masses(radius):
    return radius**2 / np.mean(radius**2)


def deposit(columns, rows, polydispersity=0.0, friction=0.0, wall_friction=0.0, kn=6000.0, kt=3000.0, seed=None,
            *, width=None, size_distribution="uniform", size_ratio=1.4, damping=0.5, viscous=1.0,
            rest_energy=REST_ENERGY, force_tol=1e-5, check_every=500, max_steps=2_000_000, top_force=0.0,
            final_gravity=1.0, pour_wall_friction=None, pour_friction=None) -> Packing:
    """Pour ``columns * rows`` disks under gravity between two walls onto a floor; relax to rest.

    Parameters
    ----------
    columns : int >= 2
        Distance between the side walls, in mean diameters (and particles per layer).
    rows : int >= 1
        Layers (about): ``columns * rows`` particles are poured.
    polydispersity : float in [0, 1)
        Radii uniform in ``[Rmax (1 - polydispersity), Rmax]`` (mean diameter 1).
    friction, wall_friction : float >= 0
        Coulomb coefficients between particles, and with the walls and the floor.
    kn, kt : float
        Normal (> 0) and tangential (``0 <= kt <= kn``) contact stiffness, mean weights per
        mean diameter (the paper's ``kn = 3000 m g / R`` is 6000).
    width : float, optional
        Distance between the walls (mean diameters), default ``columns``.  Nearly
        monodisperse disks crystallise in rows of ``columns`` disks, whose diameters add up
        to ``columns`` only on average: in a box exactly that wide about half the rows end up
        squeezed between the walls, with horizontal forces of ``kn`` times the excess
        (tens of mean weights for the paper's packing); ``width = columns * d_max`` (the
        largest diameter) leaves every row room.
    seed : int >= 0, optional
        Seeds the radii, the initial positions and velocities; the same seed gives the same
        packing, bit for bit, whatever ran before in the process (LAMMPS runs serially and
        deterministically; every change of the contact law, walls or loads after the pour
        takes effect through LAMMPS's setup, never from memory it left unset).  Drawn (and recorded in
        ``meta["seed"]``) when ``None``.
    size_distribution : {"uniform", "bidisperse"}
        ``"bidisperse"``: half the disks ``size_ratio`` times the diameter of the others.
    damping : float in (0, 1]
        Contact damping, fraction of the critical damping of a contact of two mean disks.
    viscous : float >= 0
        A background drag ``-viscous * m * v`` (per unit time, and the same rate on the
        rotation of a mean disk) that speeds up the relaxation of the slow collective modes
        and stops spinning rattlers; it acts only on moving particles, so the resting state
        is a static equilibrium of the contacts, walls and weight alone.
    rest_energy : float
        Rest criterion: kinetic energy per particle below this many mean weights x mean radius.
    force_tol : float
        ... and the largest net force component (mean weights) and torque (mean weights x
        mean diameters) on a particle below this.  Frictional packings can creep after the
        kinetic energy criterion is met (a contact on its Coulomb limit sliding slowly under
        gravity against the drag, net forces of a few 1e-6 that fade over 1e5 steps or
        more): far smaller values can cost many times the pour.
    check_every, max_steps : int
        Steps between rest checks, and the cap (a :class:`NotAtRestError`, a
        ``RuntimeError``, if reached; also, long before it, when the motion stops decaying:
        reason ``"no decay"``, see :data:`DECAY_TIME`).
    top_force : float >= 0
        After the pour has come to rest: a downward force (mean weights) on each disk of the
        top layer, held while the packing relaxes to rest again (``pk.top_force``; those
        disks are ``pk.top_particles``).
    final_gravity : float >= 0
        Weight per unit mass the packing finally rests under (``pk.gravity``); the pour
        itself is under gravity 1.  ``final_gravity=0`` with a ``top_force`` is the paper's
        frictionless system: pressed from above, no gravity.
    pour_wall_friction : float >= 0, optional
        Friction of the floor and walls during the pour (default ``wall_friction``); when
        it differs, ``wall_friction`` is switched on at rest (the wall contacts' tangential
        springs start unstretched) and the packing relaxes again.  ``pour_wall_friction=0``
        keeps the walls from holding the pour by friction.
    pour_friction : float >= 0, optional
        Friction between the disks during the pour (default ``friction``); when it differs,
        ``friction`` is switched on at rest (tangential springs unstretched) and the packing
        relaxes again.  ``pour_friction=0`` (with ``pour_wall_friction=0``) pours a
        frictionless packing and makes it frictional at rest: the paper's near-monodisperse
        frictional pour otherwise locks in contact forces of about 100 mean weights.

    Returns
    -------
    Packing
        In the frame with the floor at ``z = 0`` and the load particle (the top-layer
        particle nearest the centre) at ``x = 0``; ``meta`` records the protocol, engine,
        seed, steps, time step, final kinetic energy and net force, and the wall time
        (``meta["stages"]``: the steps of the pour and of the relaxation after the change).
    """
    columns = checks.integer("columns", columns, low=2)
    rows = checks.integer("rows", rows, low=1)
    check_size(columns, rows)
    p, mu, mu_w, kn, kt, dist, ratio, zeta, e_rest, ftol = _check_common(
        polydispersity, friction, wall_friction, kn, kt, size_distribution, size_ratio, damping, rest_energy,
        force_tol)
    viscous = checks.nonnegative("viscous", viscous)
    check_every = checks.integer("check_every", check_every, low=1)
    max_steps = checks.integer("max_steps", max_steps, low=1)
    top_force = checks.nonnegative("top_force", top_force)
    g_final = checks.nonnegative("final_gravity", final_gravity)
    mu_pour = mu_w if pour_wall_friction is None else checks.nonnegative("pour_wall_friction", pour_wall_friction)
    mu_pair = mu if pour_friction is None else checks.nonnegative("pour_friction", pour_friction)
    if g_final == 0 and top_force == 0:
        raise ValueError("final_gravity: 0 needs a top_force > 0 (nothing else would press the disks together: "
                         "every contact would open)")
    seed = _check_seed(seed)
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    n = columns * rows
    radius = sample_radii(n, p, dist, ratio, rng)
    mass = _masses(radius)
    width = float(columns) if width is None else checks.real("width", width, low=2.0 * radius.max(), low_open=True)
    # start on a loose grid a little above the final layers (no overlaps, a short fall),
    # shuffled and jittered so that the pour is random
    cell = 2.0 * radius.max() * 1.02
    per_row = max(int(width // cell), 1)
    slot = np.arange(n)
    ix, iz = slot % per_row, slot // per_row
    spacing = width / per_row
    slack = spacing - 2.0 * radius.max()
    pos = np.column_stack([(ix + 0.5) * spacing + rng.uniform(-0.5, 0.5, n) * slack,
                           radius.max() * 1.02 + iz * cell * 1.02])
    pos = pos[rng.permutation(n)]
    vel = rng.normal(0.0, 0.1, (n, 2))
    height = pos[:, 1].max() + 4.0
    dt = _timestep(kn, mass)
    engine_meta = {}
    with engine.lammps_session() as lmp:
        wall = _setup(lmp, radius, mass, pos, vel, ((0.0, width), (-1.0, height)), kn, kt, mu_pair, mu_pour, zeta,
                      1.0, dt)
        _walls(lmp, wall, 0.0, width, 0.0)
        _drag(lmp, viscous)
        steps = _relax(lmp, n, e_rest, ftol, check_every, max_steps)
        stages = {"pour": steps}
        top_p = None
        if top_force > 0 or g_final != 1.0 or mu_pour != mu_w or mu_pair != mu:
            if mu_pair != mu:
                lmp.command(f"pair_coeff * * {_contact_args(kn, kt, mu, zeta, 0.5)}")
            top_p = _change_load(lmp, n, width, kn, kt, mu_w, zeta, mu_pour != mu_w, g_final, top_force)
            steps = _relax(lmp, n, e_rest, ftol, check_every, max_steps, steps_done=steps)
            stages["relax"] = steps - stages["pour"]
        ke = _kinetic_energy(lmp) / n
        fmax = _net_force(lmp)
        pos_r, radius_r, pl, pp, walls, lammps_net = _read(lmp, n)
        engine_meta = {"engine": "LAMMPS", "version": engine.version()}
    meta = dict(protocol="deposit", **engine_meta, seed=seed, columns=columns, rows=rows, width=width,
                polydispersity=p,
                size_distribution=dist, size_ratio=ratio if dist == "bidisperse" else None, damping=zeta,
                viscous=viscous, timestep=dt, steps=steps, stages=stages, kinetic_energy=ke, max_net_force=fmax,
                rest_energy=e_rest, force_tol=ftol, pour_wall_friction=mu_pour, pour_friction=mu_pair,
                wall_time=None)
    pk = _build(pos_r, radius_r, mass, pl, pp, walls, lammps_net, left=0.0, right=width, floor=0.0, top=None, kn=kn, kt=kt,
                mu=mu, mu_w=mu_w, gravity=g_final, force_tol=ftol, meta=meta, top_particles=top_p,
                top_force=top_force)
    meta["wall_time"] = time.perf_counter() - t0
    return pk


def _change_load(lmp, n, width, kn, kt, mu_w, zeta, walls, gravity, top_force):
    """At rest after the pour: the walls' friction (``walls``: new ``fix wall/gran`` planes,
    whose tangential springs start unstretched), gravity and a force on the top layer
    changed as asked.  Returns the top layer that carries the force (or None)."""
    if walls:
        for side in (FLOOR, LEFT, RIGHT):
            lmp.command(f"unfix w{side}")
        _walls(lmp, _contact_args(kn, kt, mu_w, zeta, 1.0), 0.0, width, 0.0)
    if gravity != 1.0:
        lmp.command("unfix gravity")
        if gravity > 0:
            lmp.command(f"fix gravity all gravity {gravity:.17g} vector 0 -1 0")
    if top_force <= 0:
        return None
    ids = np.asarray(lmp.numpy.extract_atom("id")).astype(np.int64) - 1
    pos = np.empty((n, 2))
    pos[ids] = np.asarray(lmp.numpy.extract_atom("x"))[:, :2]
    radius = np.empty(n)
    radius[ids] = np.asarray(lmp.numpy.extract_atom("radius"))
    top = top_layer(pos, radius, 0.0, width)
    lmp.command("group top id " + " ".join(str(int(i) + 1) for i in top))
    lmp.command(f"fix press top addforce 0 {-top_force:.17g} 0")
    return top


def _wall_pressure(lmp, walls_ids, length):
    """Mean normal force per unit length the walls exert (mean weights per mean diameter)."""
    total = 0.0
    for side, axis in walls_ids:
        arr = np.asarray(lmp.numpy.extract_fix(f"w{side}", 1, 2)).reshape(-1, 8)
        total += float(np.abs(arr[:, 1 + axis]).sum())
    return total / length


def compress_packing(columns, rows, pressure=6.0, polydispersity=0.0, friction=0.0, wall_friction=0.0, kn=6000.0,
                     kt=3000.0, seed=None, *, size_distribution="bidisperse", size_ratio=1.4, damping=0.5,
                     viscous=1.0, rest_energy=REST_ENERGY, force_tol=1e-5, pressure_tol=0.02, max_strain_rate=0.05,
                     check_every=200, max_steps=2_000_000) -> Packing:
    """Jam ``columns * rows`` disks by isotropic compression in a box to a target pressure.

    The disks start on a loose jittered grid (``columns`` by ``rows`` cells, no overlaps,
    random velocities) in a box of floor, side walls and lid, without gravity.  The right
    wall and the lid move towards the floor-left corner with one strain ``1 - lambda`` (so
    the box keeps its aspect ratio), driven by a servo on the wall pressure (the mean normal
    force per unit length on the four walls); once within ``pressure_tol`` the walls stop,
    the packing relaxes to rest (the criteria of :func:`deposit`), and the strain is corrected
    by secant steps on the resting pressure until that is within ``pressure_tol`` too.
    Walls are ``fix wall/gran/region`` planes moved by LAMMPS (``region plane ... move``),
    so that they move smoothly and their velocity enters the damping.

    Parameters
    ----------
    columns, rows : int >= 2
        The initial grid (``columns * rows`` particles).
    pressure : float > 0
        Target wall pressure, mean weights per mean diameter (``pressure / kn`` is about
        the mean overlap per diameter; the default is ``1e-3 kn``).
    polydispersity, friction, wall_friction, kn, kt, seed, damping, viscous, rest_energy, force_tol
        As in :func:`deposit`.
    size_distribution, size_ratio
        Default ``"bidisperse"`` 1 : 1.4 by diameter, half and half (O'Hern et al. 2003).
    pressure_tol : float in (0, 1)
        Relative tolerance on the resting wall pressure.
    max_strain_rate : float > 0
        Largest compression rate of the servo, per unit time.

    Returns
    -------
    Packing
        ``gravity = 0``; the lid is ``top_wall`` and its contacts have side :data:`TOP`;
        the floor at ``z = 0`` and the load particle (the top-layer particle nearest the
        centre) at ``x = 0``; ``meta["pressure"]`` is the resting wall pressure reached,
        ``meta["packing_fraction"]`` the disk area over the box area.
    """
    columns = checks.integer("columns", columns, low=2)
    rows = checks.integer("rows", rows, low=2)
    check_size(columns, rows)
    pressure = checks.positive("pressure", pressure)
    p, mu, mu_w, kn, kt, dist, ratio, zeta, e_rest, ftol = _check_common(
        polydispersity, friction, wall_friction, kn, kt, size_distribution, size_ratio, damping, rest_energy,
        force_tol)
    viscous = checks.nonnegative("viscous", viscous)
    pressure_tol = checks.real("pressure_tol", pressure_tol, low=0.0, high=1.0, low_open=True, high_open=True)
    rate_max = checks.positive("max_strain_rate", max_strain_rate)
    check_every = checks.integer("check_every", check_every, low=1)
    max_steps = checks.integer("max_steps", max_steps, low=1)
    if pressure > 0.05 * kn:
        raise ValueError(f"pressure must be <= 0.05 kn = {0.05 * kn:g} (overlaps of a few percent of a "
                         f"diameter at most; linear contacts), got {pressure!r}")
    seed = _check_seed(seed)
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    n = columns * rows
    radius = sample_radii(n, p, dist, ratio, rng)
    mass = _masses(radius)
    cell = 2.0 * radius.max() * 1.05
    W0, H0 = columns * cell, rows * cell
    slot = rng.permutation(n)
    slack = cell - 2.0 * radius
    pos = np.column_stack([(slot % columns + 0.5) * cell + rng.uniform(-0.5, 0.5, n) * slack,
                           (slot // columns + 0.5) * cell + rng.uniform(-0.5, 0.5, n) * slack])
    vel = rng.normal(0.0, 0.1, (n, 2))
    dt = _timestep(kn, mass)
    walls_ids = [(FLOOR, 1), (LEFT, 0), (RIGHT, 0), (TOP, 1)]
    disk_area = float(np.pi * np.sum(radius**2))
    with engine.lammps_session() as lmp:
        wall = _setup(lmp, radius, mass, pos, vel, ((-1.0, W0 + 1.0), (-1.0, H0 + 1.0)), kn, kt, mu, mu_w, zeta,
                      0.0, dt)
        state = {"lam": 1.0, "time": 0.0}

        def set_rate(rate):
            # lambda(t) continuous in time, linear from now on: the walls never jump
            if "lam" in lmp.available_ids("variable"):
                state["lam"] = float(lmp.extract_variable("lam"))
                state["time"] = float(lmp.get_thermo("time"))
            lmp.command(f"variable lam equal {state['lam']:.17g}-{rate * state['lam']:.17g}*(time-{state['time']:.17g})")

        def advance(steps, first=False):
            _run(lmp, steps, first=first)

        set_rate(0.0)
        lmp.commands_string(f"""
            variable dxr equal {W0:.17g}*(v_lam-1)
            variable dzt equal {H0:.17g}*(v_lam-1)
            region r{FLOOR} plane 0 0 0 0 1 0 side in units box
            region r{LEFT} plane 0 0 0 1 0 0 side in units box
            region r{RIGHT} plane {W0:.17g} 0 0 -1 0 0 side in move v_dxr NULL NULL units box
            region r{TOP} plane 0 {H0:.17g} 0 0 -1 0 side in move NULL v_dzt NULL units box
        """)
        for side, _ in walls_ids:
            lmp.command(f"fix w{side} all wall/gran/region granular {wall} region r{side} contacts")
        _drag(lmp, viscous)
        steps = 0
        first = True
        inside = 0
        # 1. servo: compress at the largest rate until contacts load the walls, then in
        #    proportion to the pressure error (a contact network's pressure is ~ kn x strain)
        while True:
            lam = float(lmp.extract_variable("lam"))
            P = _wall_pressure(lmp, walls_ids, 2.0 * lam * (W0 + H0)) if not first else 0.0
            # a single collision with a wall can touch the target in passing: the servo stops
            # once the pressure has stayed within the tolerance for several checks
            inside = inside + 1 if abs(pressure - P) < pressure_tol * pressure else 0
            if inside >= 5:
                break
            if P < 0.5 * pressure:
                rate = rate_max
            else:
                rate = float(np.clip(0.5 * (pressure - P) / kn / (check_every * dt), -rate_max, rate_max))
            set_rate(rate)
            advance(check_every, first=first)
            first = False
            steps += check_every
            if steps >= max_steps:
                raise RuntimeError(f"the compression did not reach pressure = {pressure:g} within max_steps = "
                                   f"{max_steps} steps (wall pressure {P:.3g})")
        # 2. walls held: relax to rest, then secant steps on the resting pressure
        set_rate(0.0)
        history = []
        while True:
            steps = _relax(lmp, n, e_rest, ftol, check_every, max_steps, steps_done=steps)
            lam = float(lmp.extract_variable("lam"))
            P = _wall_pressure(lmp, walls_ids, 2.0 * lam * (W0 + H0))
            history.append((lam, P))
            if abs(P - pressure) < pressure_tol * pressure:
                break
            if len(history) > 20:
                raise RuntimeError(f"the resting pressure did not settle within pressure_tol = {pressure_tol:g} "
                                   f"of {pressure:g} in 20 corrections (last {P:.4g})")
            slope = -4.0 * kn  # dP/dlambda of a dense contact network, a first guess
            if len(history) >= 2:
                (l1, p1), (l2, p2) = history[-2], history[-1]
                if l2 != l1 and np.isfinite((p2 - p1) / (l2 - l1)) and (p2 - p1) / (l2 - l1) < 0:
                    slope = (p2 - p1) / (l2 - l1)
            # pressure rises as the box shrinks (slope < 0); steps of at most 1 % of strain
            target = lam + float(np.clip((pressure - P) / slope, -0.01 * lam, 0.01 * lam))
            # move there in one smooth ramp over a few chunks, then hold
            ramp = 5 * check_every
            set_rate((lam - target) / lam / (ramp * dt))
            advance(ramp)
            steps += ramp
            set_rate(0.0)
        ke = _kinetic_energy(lmp) / n
        fmax = _net_force(lmp)
        lam = float(lmp.extract_variable("lam"))
        pos_r, radius_r, pl, pp, walls, lammps_net = _read(lmp, n)
        engine_meta = {"engine": "LAMMPS", "version": engine.version()}
    width, height = W0 * lam, H0 * lam
    meta = dict(protocol="compress", **engine_meta, seed=seed, columns=columns, rows=rows, polydispersity=p,
                size_distribution=dist, size_ratio=ratio if dist == "bidisperse" else None, damping=zeta,
                viscous=viscous, timestep=dt, steps=steps, kinetic_energy=ke, max_net_force=fmax,
                rest_energy=e_rest, force_tol=ftol, target_pressure=pressure, pressure=history[-1][1],
                corrections=len(history) - 1, packing_fraction=disk_area / (width * height), width=width,
                height=height, wall_time=None)
    pk = _build(pos_r, radius_r, mass, pl, pp, walls, lammps_net, left=0.0, right=width, floor=0.0, top=height,
                kn=kn, kt=kt, mu=mu, mu_w=mu_w, gravity=0.0, force_tol=ftol, meta=meta)
    meta["wall_time"] = time.perf_counter() - t0
    return pk
