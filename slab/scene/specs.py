"""The typed sections of a validated scene, and the model objects they build.

Each section of a scene becomes a small frozen dataclass; those that describe a model
object build it (:meth:`MaterialSpec.build` -> :class:`continuum.Material`,
:meth:`FloorSpec.build` -> :class:`continuum.Floor`, :meth:`LoadSpec.build` ->
:class:`continuum.PointForce`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

from continuum.floor import Floor
from continuum.load import PointForce
from continuum.cosserat import CosseratMaterial
from continuum.material import Material

from .schema import DEFAULT_RTOL


@dataclass(frozen=True)
class MaterialSpec:
    kind: str
    K1: Optional[float] = None
    K2: Optional[float] = None
    E: Optional[float] = None
    nu: Optional[float] = None
    C11: Optional[float] = None
    C22: Optional[float] = None
    C12: Optional[float] = None
    C66: Optional[float] = None
    #: cosserat: the coupling modulus and the characteristic length (B = 4 mu length**2)
    mu_c: Optional[float] = None
    length: Optional[float] = None

    def build(self) -> Material:
        """The :class:`continuum.Material` (a :class:`continuum.CosseratMaterial` for
        ``kind = "cosserat"``)."""
        if self.kind == "cosserat":
            return CosseratMaterial.from_classical(Material.isotropic(self.E, self.nu), self.mu_c, self.length)
        if self.kind == "lattice":
            return Material.lattice(self.K1, self.K2)
        if self.kind == "isotropic":
            return Material.isotropic(self.E, self.nu)
        return Material.orthotropic(self.C11, self.C22, self.C12, self.C66)


@dataclass(frozen=True)
class FloorSpec:
    kind: str = "rigid"
    kn: Optional[float] = None
    kt: Optional[float] = None
    #: winkler: kn, kt are kn h / C22 and kt h / C66 (Floor.winkler_scaled)
    scaled: bool = False
    depth: Optional[float] = None
    material: Optional[MaterialSpec] = None

    def build(self) -> Floor:
        """The :class:`continuum.Floor`."""
        if self.kind == "winkler" and self.scaled:
            return Floor.winkler_scaled(self.kn, self.kt or 0.0)
        if self.kind == "winkler":
            return Floor.winkler(self.kn, self.kt or 0.0)
        if self.kind == "substrate":
            return Floor.substrate(self.material.build(), self.depth)
        return Floor(self.kind)


@dataclass(frozen=True)
class SlabSpec:
    width: Optional[float] = None
    height: Optional[float] = None
    walls: str = "roller"


@dataclass(frozen=True)
class LoadSpec:
    kind: str = "point"
    strain: Optional[float] = None
    magnitude: float = 1.0
    angle: float = 90.0
    gravity: float = 0.0
    top_force: float = 0.0
    #: the point force spread over ``width`` diameters of the top surface on both sides, or over
    #: ``fraction`` of the slab's height (``width = fraction * h``); None: the models' defaults
    width: Optional[float] = None
    fraction: Optional[float] = None

    def build(self) -> PointForce:
        """The :class:`continuum.PointForce`."""
        return PointForce(self.magnitude, self.angle)

    def width_for(self, height: float) -> Optional[float]:
        """The load's width (diameters ``d``) on a slab of ``height`` (d): ``width``, or
        ``fraction * height``; None when the scene gives neither (each model's default: the
        network's force on its loaded particle, a one-sided continuum's load over one ``d``)."""
        if self.fraction is not None:
            return float(self.fraction) * float(height)
        return None if self.width is None else float(self.width)


@dataclass(frozen=True)
class MicroSpec:
    rows: Optional[int] = None
    columns: Optional[int] = None
    aspect: Optional[float] = None
    disorder: float = 0.0
    disorder_kind: str = "uniform"
    cutoff: Optional[float] = None
    layout: str = "symmetric"
    seed: int = 0
    one_sided: bool = False
    #: "lattice" or "packing"; the keys below are a packing's (None for a lattice)
    kind: str = "lattice"
    protocol: Optional[str] = None
    polydispersity: Optional[float] = None
    size_distribution: Optional[str] = None
    size_ratio: Optional[float] = None
    friction: Optional[float] = None
    wall_friction: Optional[float] = None
    kn: Optional[float] = None
    kt: Optional[float] = None
    pressure: Optional[float] = None
    increments: Optional[int] = None
    solve_frictionless: Optional[bool] = None
    gaps: Optional[float] = None
    on_instability: Optional[str] = None

    @property
    def is_packing(self) -> bool:
        return self.kind == "packing"


@dataclass(frozen=True)
class ContinuumSpec:
    method: str = "auto"
    order: Any = "auto"
    rtol: Optional[float] = None
    resolution: Optional[float] = None
    solver: str = "auto"
    #: "classical" or "cosserat" (a frictional packing's micropolar slab)
    model: str = "classical"
    floor_rotation: str = "fixed"
    moduli: str = "lattice"
    #: a one-sided continuum's mesh, quadrature (a degree or "exact"; None: the solver's) and
    #: spread load's profile (None: the solver's, uniform)
    mesh: str = "graded"
    intorder: Any = None
    load_profile: Optional[str] = None

    @property
    def target(self) -> Optional[float]:
        """The accuracy target in force: ``rtol``, or 0.01 when neither ``rtol`` nor a
        fixed ``resolution`` is given."""
        if self.rtol is None and self.resolution is None:
            return DEFAULT_RTOL
        return self.rtol


@dataclass(frozen=True)
class CompareSpec:
    width: float = 1.0
    kernel: str = "gaussian"
    grid: tuple = (41, 21)
    floor_points: int = 201
    #: "total" | "response"; None: the network's default (compare.pipeline.compared_state)
    state: Optional[str] = None


@dataclass(frozen=True)
class StudySpec:
    mode: str = "grid"
    seeds: Optional[tuple] = None
    sweep: tuple = ()  # ((path, (values...)), ...)


@dataclass(frozen=True)
class CrossoverSpec:
    rows: Optional[tuple] = None
    threshold: float = 0.1
