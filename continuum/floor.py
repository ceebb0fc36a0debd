"""What the slab rests on: the boundary condition at ``z = 0``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from core import checks

from .material import Material

FLOOR_KINDS = ("rigid", "frictionless", "winkler", "substrate")


@dataclass(frozen=True)
class Floor:
    """The floor under the slab.  Build one with the class methods:

    - :meth:`rigid`: no slip, ``u = 0`` at ``z = 0``.
    - :meth:`frictionless`: ``u_z = 0`` and zero shear traction at ``z = 0``.
    - :meth:`winkler`: distributed springs, the floor pushes back with traction
      ``(t_x, t_z) = -(kt u_x, kn u_z)`` on the slab (force per unit length).
    - :meth:`substrate`: an elastic layer of given material and depth below the slab,
      bonded to it and resting on a rigid no-slip base at ``z = -depth``.
    """

    kind: str
    kn: float = 0.0
    kt: float = 0.0
    material: Optional[Material] = None
    depth: float = 0.0

    def __post_init__(self):
        checks.choice("floor kind", self.kind, FLOOR_KINDS)

    @classmethod
    def rigid(cls) -> "Floor":
        return cls("rigid")

    @classmethod
    def frictionless(cls) -> "Floor":
        return cls("frictionless")

    @classmethod
    def winkler(cls, kn, kt) -> "Floor":
        """Winkler foundation.

        Parameters
        ----------
        kn : float
            Normal stiffness per unit length (traction per unit displacement), > 0.
        kt : float
            Tangential stiffness per unit length, >= 0 (0: a compliant frictionless floor).
        """
        return cls("winkler", kn=checks.positive("kn", kn), kt=checks.nonnegative("kt", kt))

    @classmethod
    def substrate(cls, material, depth) -> "Floor":
        """An elastic layer of ``material`` and thickness ``depth`` (> 0) on a rigid base."""
        if not isinstance(material, Material):
            raise ValueError(f"material must be a continuum.Material, got {type(material).__name__}")
        return cls("substrate", material=material, depth=checks.positive("depth", depth))

    def describe(self) -> str:
        if self.kind == "winkler":
            return f"winkler(kn={self.kn:g}, kt={self.kt:g})"
        if self.kind == "substrate":
            return f"substrate({self.material.label}, depth={self.depth:g})"
        return self.kind
