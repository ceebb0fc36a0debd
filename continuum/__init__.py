"""Continuum side: anisotropic plane-strain elasticity of a slab under a point force.

The scripting interface (README, "The scripting interface")::

    from continuum import Material, Floor, Slab, PointForce, solve, series
"""

from . import series
from .accuracy import ToleranceNotReachedWarning
from .cosserat import CosseratMaterial, PointCouple
from .floor import Floor
from .load import PointForce
from .material import Material, NearSingularMaterialWarning
from .one_sided import ObliqueLoadWarning
from .selfcheck import SelfCheckError, SelfCheckWarning
from .slab import Slab
from .solve import solve

__all__ = ["Material", "Floor", "Slab", "PointForce", "solve", "series", "NearSingularMaterialWarning",
           "ToleranceNotReachedWarning", "CosseratMaterial", "PointCouple", "SelfCheckWarning", "SelfCheckError",
           "ObliqueLoadWarning"]
