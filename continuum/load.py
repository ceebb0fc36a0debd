"""The load: a point force at the top centre ``(0, h)``."""

from __future__ import annotations

import math
from dataclasses import dataclass

from core import checks

#: the width of the load on a one-sided continuum (``Material.lattice(..., one_sided=True)``),
#: in lattice spacings ``d`` (the length unit of ``Material.lattice``): the loaded particle's
#: cell on the top surface (``continuum.solve``'s ``load_width``; see :mod:`continuum.one_sided`)
ONE_SIDED_LOAD_WIDTH = 1.0
#: its profile (:func:`continuum.fem.load_profile`): uniform over the loaded particle's cell
ONE_SIDED_LOAD_PROFILE = "uniform"
#: the width of a ``"cos2"`` load given no width: that of the second moment of the uniform load
#: over :data:`ONE_SIDED_LOAD_WIDTH` (``w^2 (1/12 - 1/(2 pi^2)) = d^2/12``: 1.597 d), the smooth
#: load of the same spread, whose floor response has a mesh limit at the centre where the
#: uniform load's jumps at its ends send singular rays down the open wedge (:mod:`continuum.one_sided`)
COS2_LOAD_WIDTH = ONE_SIDED_LOAD_WIDTH / math.sqrt(1.0 - 6.0 / math.pi ** 2)


def load_width_of(slab, load_width=None, profile=None) -> float:
    """The validated width of the load on ``slab`` (``continuum.solve``'s ``load_width``):
    ``None`` is :data:`ONE_SIDED_LOAD_WIDTH` for a one-sided material (:data:`COS2_LOAD_WIDTH`
    for ``profile="cos2"``) and 0 (the point force) otherwise; a one-sided material takes 0 (the point force, whose answer depends on the mesh
    at the load: :mod:`continuum.one_sided`) or a width in ``[1e-6 h, L]``; a linear material
    only 0."""
    one_sided = bool(getattr(slab.material, "one_sided", False))
    if load_width is None:
        return (COS2_LOAD_WIDTH if profile == "cos2" else ONE_SIDED_LOAD_WIDTH) if one_sided else 0.0
    w = checks.real("load_width", load_width)
    if w == 0:
        return 0.0  # also for -0.0
    if not one_sided:
        raise ValueError(f"load_width={w:g}: a spread load is for a one-sided material "
                         "(Material.lattice(K1, K2, one_sided=True)); a linear slab takes the point force, "
                         "its own limit of spread loads (load_width=0 or None)")
    if not 1e-6 * slab.height <= w <= slab.width:
        # one message for every refusal, with the whole allowed set (a range [0, L] alone hid the gap)
        raise ValueError(f"load_width must be 0 (the point force) or in [1e-6 h, L] = [{1e-6 * slab.height:g}, "
                         f"{slab.width:g}] (lattice spacings), got {w:g}")
    return w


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
