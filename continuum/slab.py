"""The slab: geometry, material, floor and side walls."""

from __future__ import annotations

from dataclasses import InitVar, dataclass, field
from typing import Optional

from core import checks

from .floor import LENGTH_RANGE, Floor
from .material import Material

WALLS = ("roller", "clamped", "free")


@dataclass(frozen=True)
class Slab:
    """A rectangular slab ``-width/2 <= x <= width/2``, ``0 <= z <= height``.

    Parameters
    ----------
    width, height : float
        ``L`` and ``h``, in ``[1e-100, 1e100]`` (any length unit).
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
        Body force per unit area pointing in ``-z`` (weight density, force per length
        squared), >= 0.  The Green's function is per unit point force; gravity adds a
        load of its own.  Not a weight per particle, which :func:`micro.solve`'s
        ``gravity`` is: :func:`micro.body_force` converts (for the triangular lattice
        ``weight / (sqrt(3)/2)``, one particle per cell of area ``sqrt(3)/2 d^2``).
    body_force : float, optional
        The same as ``gravity``, spelled by its meaning; give one of the two (the slab
        keeps it as ``gravity``).
    """

    width: float
    height: float
    material: Material
    floor: Floor = field(default_factory=Floor.rigid)
    walls: str = "roller"
    gravity: float = 0.0
    body_force: InitVar[Optional[float]] = None

    def __post_init__(self, body_force=None):
        if body_force is not None:
            if self.gravity:
                raise ValueError(f"body_force={body_force!r} and gravity={self.gravity!r}: both are the body force "
                                 "per unit area; give one of them")
            object.__setattr__(self, "gravity", body_force)
        lo, hi = LENGTH_RANGE
        object.__setattr__(self, "width", checks.real("width", self.width, low=lo, high=hi))
        object.__setattr__(self, "height", checks.real("height", self.height, low=lo, high=hi))
        if not isinstance(self.material, Material):
            raise ValueError(f"material must be a continuum.Material, got {type(self.material).__name__}")
        if not isinstance(self.floor, Floor):
            raise ValueError(f"floor must be a continuum.Floor, got {type(self.floor).__name__}")
        object.__setattr__(self, "floor", self.floor.resolved(self.height, self.material))
        checks.choice("walls", self.walls, WALLS)
        # named as the caller spelled it
        object.__setattr__(self, "gravity", checks.nonnegative("gravity" if body_force is None else "body_force",
                                                               self.gravity))

    @property
    def aspect(self) -> float:
        """``L / h``."""
        return self.width / self.height
