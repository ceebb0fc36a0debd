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
- ``"free"``: no wall.

Continuum equivalents are in :mod:`micro.equivalent`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core import checks

FLOOR_KINDS = ("rigid", "frictionless", "winkler")
WALL_KINDS = ("roller", "clamped", "free")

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


def floor_model(floor) -> FloorModel:
    """Normalise any accepted floor specification (module docstring) to a :class:`FloorModel`."""
    if isinstance(floor, FloorModel):
        return floor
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
        raise ValueError(f"floor as a tuple must be ('winkler', kn, kt), got {floor!r}")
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
        Floor-spring stiffness on every dof (winkler floor only).
    """
    checks.choice("walls", walls, WALL_KINDS)
    N = net.n_particles
    fixed = np.zeros((N, 2), dtype=bool)
    owner = np.zeros((N, 2), dtype=np.int8)
    spring = np.zeros((N, 2))
    walled = np.concatenate([net.left_particles, net.right_particles])
    if walls == "roller":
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
    return fixed, owner, spring
