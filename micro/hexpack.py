"""A small explicit packing: slightly polydisperse disks on a triangular lattice.

Not a deposition (that is ``micro.deposit``): the centres are those of
:func:`micro.triangular_lattice` (symmetric layout, the long rows touching the walls)
scaled to a spacing ``s``, the radii uniform in ``[R (1 - polydispersity), R]`` with the
mean diameter 1, and ``s = 2 R (1 - polydispersity)(1 - overlap)`` so that every
nearest-neighbour pair, the bottom row and the floor, the long rows' ends and the walls
overlap slightly (by ``overlap`` of a diameter or more).  The resting state is then
solved, not relaxed: from touching contacts without force (the overlaps are not used as
forces) the one-sided normal springs are balanced under gravity (tangential forces zero,
inside every friction cone), and these contact forces become the packing's pre-stress.  Small and fast: a test configuration for
frictional statics, with exact mirror symmetry about the loaded particle on request.
"""

from __future__ import annotations

import warnings

import numpy as np

from core import checks

from .friction import GeometricNonlinearityWarning, solve_packing
from .lattice import triangular_lattice
from .packing import FLOOR, LEFT, RIGHT, Packing


def hexagonal_packing(columns, rows, *, polydispersity=0.008, friction=0.94, wall_friction=0.35, kn=6000.0,
                      kt=3000.0, overlap=1e-3, gravity=1.0, seed=0, symmetric=False, settle=True) -> Packing:
    """A triangular packing of slightly polydisperse disks at rest between two walls.

    Parameters
    ----------
    columns, rows : int
        Particles in the long rows (odd for a mirror-symmetric packing) and rows (odd: the
        top row is long); >= 2.
    polydispersity : float
        Radii uniform in ``[R (1 - p), R]`` (mean diameter 1), ``0 <= p < 0.1``.
    friction, wall_friction : float
        Coulomb coefficients (>= 0) between particles and with the walls and floor.
    kn, kt : float
        Normal and tangential contact stiffness (mean weights per mean diameter; kn > 0, kt >= 0).
    overlap : float
        Smallest overlap of neighbours (mean diameters), in (0, 0.01].
    gravity : float
        Weight per unit mass the packing rests under (>= 0).
    seed : int
        Seed of the radii.
    symmetric : bool
        Radii mirror-symmetric about ``x = 0`` (needs an odd ``columns``).
    settle : bool
        Solve the resting state under gravity (else the contacts carry no force).

    Returns
    -------
    Packing
    """
    columns = checks.integer("columns", columns, low=2)
    rows = checks.integer("rows", rows, low=2)
    p = checks.real("polydispersity", polydispersity, low=0.0, high=0.1, high_open=True)
    overlap = checks.real("overlap", overlap, low=0.0, high=0.01, low_open=True)
    friction = checks.nonnegative("friction", friction)
    wall_friction = checks.nonnegative("wall_friction", wall_friction)
    kn = checks.positive("kn", kn)
    kt = checks.nonnegative("kt", kt)
    gravity = checks.real("gravity", gravity, low=0.0, high=checks.MAX_FORCE)
    seed = checks.integer("seed", seed, low=0)
    symmetric = checks.boolean("symmetric", symmetric)
    settle = checks.boolean("settle", settle)
    if symmetric and columns % 2 == 0:
        raise ValueError(f"columns must be odd for a symmetric packing, got {columns}")
    lat = triangular_lattice(columns, rows)
    R = 0.5 / (1.0 - 0.5 * p)
    s = 2 * R * (1 - p) * (1 - overlap)
    pos = lat.positions * s
    pos[:, 1] = lat.positions[:, 1] * s - 0.5 * s + (1 - overlap) * R * (1 - p)
    N = len(pos)
    u = np.random.default_rng(seed).random(N)
    if symmetric:
        # the partner of every particle under x -> -x, by its rounded position
        key = np.round(pos * 1e6).astype(np.int64)
        order = np.lexsort((key[:, 0], key[:, 1]))
        mirror_key = key * np.array([-1, 1])
        morder = np.lexsort((mirror_key[:, 0], mirror_key[:, 1]))
        partner = np.empty(N, dtype=np.int64)
        partner[order] = morder
        u = np.minimum(u, u[partner])
    radius = R * (1 - p * u)
    weight = radius**2 / np.mean(radius**2)
    bonds = np.asarray(lat.bonds, dtype=np.int64)
    floor_p = np.asarray(lat.floor_particles, dtype=np.int64)
    left_p, right_p = np.asarray(lat.left_particles), np.asarray(lat.right_particles)
    left_wall = float(pos[left_p, 0].min() - (1 - overlap) * R * (1 - p))
    right_wall = float(pos[right_p, 0].max() + (1 - overlap) * R * (1 - p))
    wp = np.concatenate([floor_p, left_p, right_p]).astype(np.int64)
    ws = np.concatenate([np.full(len(floor_p), FLOOR), np.full(len(left_p), LEFT),
                         np.full(len(right_p), RIGHT)]).astype(np.int8)
    C, W = len(bonds), len(wp)
    pk = Packing(positions=pos, radius=radius, weight=weight, bonds=bonds, normal_forces=np.zeros(C),
                 tangential_forces=np.zeros(C), tangential_displacement=np.zeros(C), wall_particles=wp,
                 wall_side=ws, wall_normal_forces=np.zeros(W), wall_tangential_forces=np.zeros(W),
                 wall_tangential_displacement=np.zeros(W), left_wall=left_wall, right_wall=right_wall, kn=kn,
                 kt=kt, friction=friction, wall_friction=wall_friction, gravity=gravity,
                 top_particles=np.asarray(lat.top_particles, dtype=np.int64), load_particle=int(lat.load_particle),
                 rattlers=np.zeros(0, dtype=np.int64),
                 meta=dict(protocol="hexagonal", seed=seed, polydispersity=p, size_distribution="uniform",
                           overlap=overlap, columns=columns, rows=rows, symmetric=bool(symmetric)),
                 top_z=float(pos[:, 1].max() + R))
    if not settle:
        return pk
    # the resting state: the balance of one-sided normal springs (unique, found by the convex
    # active set); with no tangential force it lies inside every friction cone.  Only its
    # forces are kept: its displacement, the column's compression under its own weight from
    # touching contacts (~ gravity rows^2 / kn at the top: 0.58 d at 100 rows, kn = 6000), is
    # not a motion of the packing, so the small-displacement bound of a loaded state does not
    # apply to it (the packing's height bounds it), nor the warning on the contacts' turn
    # (recorded: meta["settle_normal_turn"]); the forces are balanced in the stored geometry
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeometricNonlinearityWarning)
        rest = solve_packing(pk, force=0.0, gravity=gravity, friction=0.0, wall_friction=0.0,
                             max_displacement=float(pk.top_z - pk.floor_z))
    ft = rest.contact_tangential_forces
    xi = -ft / kt if kt > 0 else np.zeros_like(ft)
    fn = rest.contact_normal_forces
    meta = dict(pk.meta, settle_method=rest.info["method"], settle_residual=rest.info["residual"],
                settle_motion=rest.info["max_motion"], settle_normal_turn=rest.info["normal_turn"])
    return Packing(positions=pos, radius=radius, weight=weight, bonds=bonds, normal_forces=fn[:C],
                   tangential_forces=ft[:C], tangential_displacement=xi[:C], wall_particles=wp, wall_side=ws,
                   wall_normal_forces=fn[C:], wall_tangential_forces=ft[C:], wall_tangential_displacement=xi[C:],
                   left_wall=left_wall, right_wall=right_wall, kn=kn, kt=kt, friction=friction,
                   wall_friction=wall_friction, gravity=gravity, top_particles=pk.top_particles,
                   load_particle=pk.load_particle, rattlers=rest.rattlers, meta=meta, top_z=pk.top_z)
