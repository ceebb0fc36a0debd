"""The load: a point force at the top centre ``(0, h)``."""

from __future__ import annotations

import math
from dataclasses import dataclass

from core import checks


@dataclass(frozen=True)
class PointForce:
    """A point force applied at the top centre of the slab.

    Parameters
    ----------
    magnitude : float
        In ``(0, 1e100]`` (force per unit thickness in plane strain).
    angle : float
        Degrees from the horizontal, in (0, 180): 90 pushes straight down, 60 pushes
        down and towards +x.
    """

    magnitude: float = 1.0
    angle: float = 90.0

    def __post_init__(self):
        object.__setattr__(self, "magnitude", checks.real("magnitude", self.magnitude, low=0.0, high=checks.MAX_FORCE,
                                                                 low_open=True))
        object.__setattr__(
            self, "angle", checks.real("angle", self.angle, low=0.0, high=180.0, low_open=True, high_open=True)
        )

    @property
    def fx(self) -> float:
        """Horizontal component (positive towards +x)."""
        # exact zero for a vertical force, so that symmetry tests hold to round-off
        return 0.0 if self.angle == 90.0 else self.magnitude * math.cos(math.radians(self.angle))

    @property
    def fz(self) -> float:
        """Vertical component (negative: pushes down into the slab)."""
        return -self.magnitude * math.sin(math.radians(self.angle))
