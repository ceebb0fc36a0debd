"""Floors and side walls of a network, and their continuum equivalents.

Floor models (the ``floor`` argument of :func:`micro.solve`)
-----------------------------------------------------------
``"rigid"`` (or ``continuum.Floor.rigid()``)
    No slip: every bottom-row particle is held in place (``u = 0``).  The force the
    floor exerts on particle ``i`` is the reaction that balances it; its contact point
    is ``(x_i, z_i - r_i)``.
``"frictionless"`` (or ``Floor.frictionless()``)
    Bottom-row particles held vertically (``u_z = 0``), free to slide.
``("winkler", kn, kt)``, ``{"kn": kn, "kt": kt}``, :class:`FloorModel` or ``Floor.winkler(kn, kt)``
    Compliant floor: a normal spring ``kn`` and a tangential spring ``kt`` (force per
    unit displacement) between every bottom-row particle and a fixed floor point; the
    floor pushes on the particle with ``(-kt u_x, -kn u_z)``.  ``kn > 0``, ``kt >= 0``.
    With the bottom-row spacing ``d = 1`` these are also the per-unit-length Winkler
    stiffnesses of the continuum floor ``Floor.winkler(kn, kt)``.

Floor contacts are two-sided (they hold tension as well), also with one-sided bonds.

Walls (``walls`` argument)
--------------------------
The wall particles are the row ends whose disk edges reach the outermost extent of
the lattice (:attr:`Network.left_particles`, :attr:`Network.right_particles`); the
contact point is ``(x_i -+ r_i, z_i)``.

- ``"roller"``: frictionless wall, ``u_x = 0`` (the wall pushes horizontally only);
- ``"clamped"``: ``u = 0``;
- ``"free"``: no wall;
- ``"mirror"``: the walls are mirror-symmetry planes, and the network is the cell of the
  lattice continued by reflection at them (period twice the wall distance).  The planes
  pass through the centres of the wall particles: a triangular lattice is mirror
  symmetric about a vertical line through a site, whereas a plane at the disk edges
  would need a particle on it in the rows that do not reach the wall.  What is exact
  for the reflected lattice, restricted to one cell:

  * a wall particle (on the plane) has ``u_x = 0`` (symmetry), all its bonds at full
    stiffness (the bonds to its mirror images are images of its real bonds);
  * a particle on the plane is shared by two cells, so its floor springs, its weight
    and a top-row load on it count half (``kn/2``, ``g/2``); a point force on it is
    refused (it is not shared in any natural way);
  * the end particle of a row that does not reach the wall (the short rows of the
    symmetric layout, every other row of the staggered one) sits half a spacing from
    the plane; in the reflected lattice a horizontal bond ``K1`` joins it to its mirror
    image across the plane, stretched by ``2 u_x``.  Half of it belongs to the cell:
    a horizontal spring of stiffness ``2 K1`` from the particle to the wall (the
    half-bond, a spring of half the length).  Its force is a wall reaction.

  With these the perfect lattice under mirror walls is translation invariant in the
  reflected picture, and :mod:`micro.series` solves it exactly by discrete Fourier
  modes.  ``"roller"`` differs only by the missing half-bonds and full springs and
  weights on the wall particles.  The continuum equivalent is a roller wall.

Continuum equivalents are in :mod:`micro.equivalent`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core import checks

FLOOR_KINDS = ("rigid", "frictionless", "winkler")
WALL_KINDS = ("roller", "clamped", "free", "mirror")

#: dof owners, used to attribute boundary reactions to floor or walls
NONE, FLOOR, WALL, PRESCRIBED = 0, 1, 2, 3


@dataclass(frozen=True)
class FloorModel:
    """Floor under a network: ``kind`` in rigid | frictionless | winkler; ``kn``, ``kt``
    per-particle spring constants of a winkler floor."""

    kind: str = "rigid"
    kn: float = 0.0
    kt: float = 0.0

    def __post_init__(self):
        checks.choice("floor kind", self.kind, FLOOR_KINDS)
        if self.kind == "winkler":
            object.__setattr__(self, "kn", checks.positive("kn", self.kn))
            object.__setattr__(self, "kt", checks.nonnegative("kt", self.kt))

    def describe(self) -> str:
        if self.kind == "winkler":
            return f"winkler(kn={self.kn:g}, kt={self.kt:g})"
        return self.kind


def scaled_winkler(net, kn_scaled, kt_scaled=0.0) -> FloorModel:
    """The per-particle Winkler floor of dimensionless stiffness ``kn h / C22`` and
    ``kt h / C66`` under ``net``: ``h = (rows - 1) sqrt(3)/2`` the height of its equivalent
    slab and ``C22 = (2/sqrt 3)(9 K2/8)``, ``C66 = (2/sqrt 3)(3 K2/8)`` the Cauchy-Born
    moduli of its lattice (``Material.lattice``; they do not depend on ``K1``), the bottom-row
    spacing 1.  A fixed reference, whatever continuum the network is then compared with, so
    the network's springs are the same for every comparison; the equivalent slab gets the
    same springs per unit length (``Floor.winkler(kn, kt)``).
    """
    sn = checks.positive("kn_scaled", kn_scaled)
    st = checks.nonnegative("kt_scaled", kt_scaled)
    h = (net.rows - 1) * math.sqrt(3.0) / 2.0
    if not h > 0:
        raise ValueError(f"rows must be >= 2 for a scaled winkler floor (the slab height), got {net.rows}")
    c = 2.0 / math.sqrt(3.0)
    return FloorModel("winkler", sn * c * 9 * net.K2 / 8 / h, st * c * 3 * net.K2 / 8 / h)


def floor_model(floor, net=None) -> FloorModel:
    """Normalise any accepted floor specification (module docstring) to a :class:`FloorModel`.

    A scaled Winkler floor, ``("winkler_scaled", kn h / C22, kt h / C66)`` or
    ``continuum.Floor.winkler_scaled(...)``, needs ``net`` (:func:`scaled_winkler`)."""
    if isinstance(floor, FloorModel):
        return floor
    scaled = None
    if isinstance(floor, tuple) and len(floor) == 3 and floor[0] == "winkler_scaled":
        scaled = floor[1:]
    elif getattr(floor, "scaled", None) is not None:
        scaled = floor.scaled
    if scaled is not None:
        if net is None:
            raise ValueError("floor: a scaled winkler floor (kn h / C22) needs the network it carries; "
                             "use micro.solve(net, floor=...) or micro.boundary.scaled_winkler(net, ...)")
        return scaled_winkler(net, *scaled)
    if isinstance(floor, str):
        if floor == "winkler":
            raise ValueError("floor='winkler' needs stiffnesses: use floor=('winkler', kn, kt) "
                             "or floor={'kn': kn, 'kt': kt}")
        return FloorModel(checks.choice("floor", floor, ("rigid", "frictionless")))
    if isinstance(floor, dict):
        unknown = set(floor) - {"kn", "kt"}
        if unknown or "kn" not in floor:
            raise ValueError(f"floor as a dict must be {{'kn': kn, 'kt': kt}}, got {floor!r}")
        return FloorModel("winkler", floor["kn"], floor.get("kt", 0.0))
    if isinstance(floor, tuple):
        if len(floor) == 3 and floor[0] == "winkler":
            return FloorModel("winkler", floor[1], floor[2])
        raise ValueError(f"floor as a tuple must be ('winkler', kn, kt) or ('winkler_scaled', kn h/C22, kt h/C66), "
                         f"got {floor!r}")
    kind = getattr(floor, "kind", None)  # a continuum.Floor (duck-typed: no import cycle)
    if kind in ("rigid", "frictionless"):
        return FloorModel(kind)
    if kind == "winkler":
        return FloorModel("winkler", floor.kn, floor.kt)
    if kind is not None:
        raise ValueError(f"floor kind {kind!r} has no network model; use rigid, frictionless or winkler")
    raise ValueError(f"floor must be 'rigid', 'frictionless', ('winkler', kn, kt), {{'kn':..,'kt':..}} "
                     f"or a continuum.Floor; got {floor!r}")


def constraints(net, floor: FloorModel, walls: str):
    """Fixed dofs and floor springs of a network on ``floor`` between ``walls``.

    Returns
    -------
    fixed : (N, 2) bool
        Dofs held at zero displacement.
    owner : (N, 2) int8
        Who holds each fixed dof (``FLOOR`` or ``WALL``); the floor takes precedence.
    spring : (N, 2) float64
        Spring stiffness to a fixed point on every dof: the winkler floor, and with mirror
        walls the half-bonds ``2 K1`` and the halving of floor springs on the planes.
    """
    checks.choice("walls", walls, WALL_KINDS)
    N = net.n_particles
    fixed = np.zeros((N, 2), dtype=bool)
    owner = np.zeros((N, 2), dtype=np.int8)
    spring = np.zeros((N, 2))
    walled = np.concatenate([net.left_particles, net.right_particles])
    if walls in ("roller", "mirror"):
        fixed[walled, 0] = True
        owner[walled, 0] = WALL
    elif walls == "clamped":
        fixed[walled] = True
        owner[walled] = WALL
    fp = net.floor_particles
    if floor.kind == "rigid":
        fixed[fp] = True
        owner[fp] = FLOOR
    elif floor.kind == "frictionless":
        fixed[fp, 1] = True
        owner[fp, 1] = FLOOR
    else:
        spring[fp, 0] = floor.kt
        spring[fp, 1] = floor.kn
        # a winkler-supported dof is not fixed, unless a wall holds it
        if walls == "mirror":
            # a floor particle on a mirror plane is shared by two cells
            spring[np.intersect1d(fp, walled)] *= 0.5
        sprung = (spring > 0) & ~fixed
        owner[sprung] = FLOOR
    if walls == "mirror" and net.K1 > 0:
        for ends in half_bond_particles(net):
            np.add.at(spring[:, 0], ends, 2.0 * net.K1)  # a one-particle row is tied to both walls
            owner[ends, 0] = np.where(owner[ends, 0] == FLOOR, FLOOR, WALL)  # the floor takes precedence
    return fixed, owner, spring


def half_bond_particles(net):
    """``(left, right)``: the first and last particles of the rows that do not reach the left
    and the right wall; with mirror walls each is tied to its wall by a half-bond ``2 K1``
    (module docstring)."""
    N = net.n_particles
    idx = np.arange(N)
    first = np.full(net.rows, N, dtype=np.int64)
    last = np.full(net.rows, -1, dtype=np.int64)
    # the first and last of a row by lattice column (the order is that of the rows' x)
    key = net.row.astype(np.int64) * (N + 1) + net.column
    order = np.argsort(key, kind="stable")
    r_sorted = net.row[order]
    starts = np.flatnonzero(np.r_[True, r_sorted[1:] != r_sorted[:-1]])
    stops = np.r_[starts[1:], N] - 1
    first[r_sorted[starts]] = idx[order][starts]
    last[r_sorted[stops]] = idx[order][stops]
    first, last = first[first < N], last[last >= 0]
    return (np.setdiff1d(first, net.left_particles), np.setdiff1d(last, net.right_particles))
