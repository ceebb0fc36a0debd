"""The slab: geometry, material, floor and side walls."""

from __future__ import annotations

from dataclasses import dataclass, field

from core import checks

from .floor import Floor
from .material import Material

WALLS = ("roller", "clamped", "free")


@dataclass(frozen=True)
class Slab:
    """A rectangular slab ``-width/2 <= x <= width/2``, ``0 <= z <= height``.

    Parameters
    ----------
    width, height : float
        ``L`` and ``h``, > 0 (any length unit).
    material : Material
        Its plane-strain stiffness.
    floor : Floor
        What it rests on at ``z = 0`` (default: rigid, no slip); a
        :meth:`Floor.winkler_scaled` floor is resolved against this slab's height and
        material.
    walls : {"roller", "clamped", "free"}
        Side walls at ``x = +-L/2``: roller (``u_x = 0``, zero shear traction),
        clamped (``u = 0``) or free (traction free).
    gravity : float
        Body force per unit area pointing in ``-z`` (weight density), >= 0.
        The Green's function is per unit point force; gravity adds a load of its own.
    """

    width: float
    height: float
    material: Material
    floor: Floor = field(default_factory=Floor.rigid)
    walls: str = "roller"
    gravity: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "width", checks.positive("width", self.width))
        object.__setattr__(self, "height", checks.positive("height", self.height))
        if not isinstance(self.material, Material):
            raise ValueError(f"material must be a continuum.Material, got {type(self.material).__name__}")
        if not isinstance(self.floor, Floor):
            raise ValueError(f"floor must be a continuum.Floor, got {type(self.floor).__name__}")
        object.__setattr__(self, "floor", self.floor.resolved(self.height, self.material))
        checks.choice("walls", self.walls, WALLS)
        object.__setattr__(self, "gravity", checks.nonnegative("gravity", self.gravity))

    @property
    def aspect(self) -> float:
        """``L / h``."""
        return self.width / self.height
