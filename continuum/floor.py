"""What the slab rests on: the boundary condition at ``z = 0``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from core import checks
from meshes.spec import LENGTH_RANGE as MESH_LENGTHS

from .material import Material

FLOOR_KINDS = ("rigid", "frictionless", "winkler", "substrate")


#: Allowed lengths of a slab and a substrate (any unit): the mesh and the series form powers
#: of the lengths, which stay normal floats inside this range (``Slab(1e-300, 1e-300)``
#: divided by zero in the mesh estimate).
LENGTH_RANGE = (1e-100, MESH_LENGTHS[1])


@dataclass(frozen=True)
class Floor:
    """The floor under the slab.  Build one with the class methods:

    - :meth:`rigid`: no slip, ``u = 0`` at ``z = 0``.
    - :meth:`frictionless`: ``u_z = 0`` and zero shear traction at ``z = 0``.
    - :meth:`winkler`: distributed springs, the floor pushes back with traction
      ``(t_x, t_z) = -(kt u_x, kn u_z)`` on the slab (force per unit length).
    - :meth:`winkler_scaled`: a Winkler floor given by dimensionless stiffnesses
      ``kn h / C22`` and ``kt h / C66``, turned into ``kn``, ``kt`` by the :class:`Slab` it
      carries (so the floor's effect on the profile stays the same as the slab grows).
    - :meth:`substrate`: an elastic layer of given material and depth below the slab,
      bonded to it and resting on a rigid no-slip base at ``z = -depth``.
    """

    kind: str
    kn: float = 0.0
    kt: float = 0.0
    material: Optional[Material] = None
    depth: float = 0.0
    #: ``(kn h / C22, kt h / C66)`` of a scaled Winkler floor (:meth:`winkler_scaled`), else None
    scaled: Optional[tuple] = None

    def __post_init__(self):
        checks.choice("floor kind", self.kind, FLOOR_KINDS)

    @classmethod
    def winkler_scaled(cls, kn_scaled, kt_scaled=0.0) -> "Floor":
        """A Winkler floor of dimensionless stiffness: ``kn = kn_scaled C22 / h`` and
        ``kt = kt_scaled C66 / h`` for the slab of height ``h`` and moduli ``C22``, ``C66``
        that rests on it (the :class:`Slab` resolves them).  ``kn_scaled`` is the ratio of the
        slab's vertical compliance ``h / C22`` to the floor's ``1 / kn``: at a fixed value
        the floor stress profile in ``x / h`` is the same for every ``h`` (large: a nearly
        rigid floor; small: a soft one that spreads the load).

        Parameters
        ----------
        kn_scaled : float
            ``kn h / C22``, > 0.
        kt_scaled : float
            ``kt h / C66``, >= 0.
        """
        sn = checks.positive("kn_scaled", kn_scaled)
        st = checks.nonnegative("kt_scaled", kt_scaled)
        return cls("winkler", scaled=(sn, st))

    def resolved(self, height, material) -> "Floor":
        """This floor on a slab of ``height`` and ``material``: a scaled Winkler floor becomes
        ``Floor.winkler(kn, kt)`` (keeping ``scaled``); any other floor is returned as is."""
        if self.scaled is None:
            return self
        sn, st = self.scaled
        return Floor("winkler", kn=sn * material.C22 / height, kt=st * material.C66 / height, scaled=self.scaled)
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
        """An elastic layer of ``material`` and thickness ``depth`` (in ``[1e-100, 1e100]``) on a rigid base."""
        if not isinstance(material, Material):
            raise ValueError(f"material must be a continuum.Material, got {type(material).__name__}")
        depth = checks.real("depth", depth, low=LENGTH_RANGE[0], high=LENGTH_RANGE[1])
        return cls("substrate", material=material, depth=depth)

    def describe(self) -> str:
        if self.kind == "winkler" and self.scaled is not None:
            return (f"winkler(kn h/C22={self.scaled[0]:g}, kt h/C66={self.scaled[1]:g}"
                    + (f": kn={self.kn:g}, kt={self.kt:g})" if self.kn > 0 else ")"))
        if self.kind == "winkler":
            return f"winkler(kn={self.kn:g}, kt={self.kt:g})"
        if self.kind == "substrate":
            return f"substrate({self.material.label}, depth={self.depth:g})"
        return self.kind
