"""The one pipeline: a network, its solution, the equivalent continuum slab, its
solution, the coarse-grained fields and the micro-continuum distances, for one
description, building only what the description asks for.

A :class:`Pairing` says what to build: the network (:class:`MicroPlan`, or a network
passed to :func:`run`), the load (:class:`LoadPlan`), the floor and walls, the continuum
solution (:class:`ContinuumPlan`; the counterpart of a network is its equivalent slab,
:func:`micro.equivalent_slab`), the coarse-graining (:class:`CoarseGrainPlan`), the floor
profile (``floor_points``), the bulk fields (``grid``) and the distances (``measures``,
names of :mod:`compare.measures`).  :func:`run` executes it and returns a
:class:`Paired` that records what was built, what was skipped and the time of each
stage.  ``slab run``, ``slab crossover``, :func:`compare.crossover.run` and
:func:`compare.overlay.compute` are thin layers over :func:`run`.

Frames: the arrays of a :class:`Paired` are in the continuum frame of
:mod:`micro.equivalent` (``x`` from the loaded particle, floor ``z = 0`` at the
bottom-row centres, slab ``-L/2 <= x <= L/2``, ``0 <= z <= h``); the coarse-grained
field at ``(x, z)`` is evaluated at the network point ``(x, z + z0)``,
``z0 = Paired.z0``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
import warnings
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Optional

import numpy as np

import micro
from continuum import CosseratMaterial, PointForce, Slab, cosserat, series
from continuum import load as continuum_load
from continuum import one_sided as one_sided_continuum
from continuum import solve as fe_solve
from core import checks, diagnostics
from core.linsolve import METHODS as SOLVERS
from micro.distribution import force_distribution
from micro.equivalent import equivalent_height, equivalent_width, floor_level

from . import contact_stress as cs
from . import force_chains as fc
from . import measures as M
from .kernels import kernel as make_kernel

METHODS = ("series", "fe")
#: The continuum models a pairing can lay over its network: classical elasticity, or the
#: Cosserat (micropolar) slab of :mod:`continuum.cosserat` with a packing's
#: :func:`micro.cosserat_moduli` (frictional packings: the rotations and the antisymmetric stress).
CONTINUUM_MODELS = ("classical", "cosserat")
#: The moduli of a network's continuum (:class:`ContinuumPlan`): the perfect lattice's
#: Cauchy-Born moduli (a packing: its isotropic estimate) or the network's own effective
#: moduli (:func:`micro.effective_moduli`).
CONTINUUM_MODULI = ("lattice", "effective")
LOAD_KINDS = ("point", "compression", "rest")
#: The meshes of a one-sided continuum (:class:`ContinuumPlan`, ``continuum.solve(..., mesh=)``).
CONTINUUM_MESHES = ("graded", "wedge", "aligned")
#: The profiles of a one-sided continuum's spread load a pairing takes (:class:`ContinuumPlan`,
#: ``continuum.solve(..., load_profile=)``): the uniform traction (the network's own, the
#: default) or the smooth ``cos^2`` load of the same second moment (:func:`continuum_load_width`).
CONTINUUM_LOAD_PROFILES = ("uniform", "cos2")
#: The one-sided continuum's knobs of :class:`ContinuumPlan` (and of a scene's ``[continuum]``)
#: with their defaults: ``(name, default)``.
ONE_SIDED_KNOBS = (("mesh", "graded"), ("intorder", None), ("load_profile", None))
#: The state a network is compared in with its continuum (:class:`Pairing`, ``state``):
#: ``"total"`` (the loaded state, weight included, against the continuum with the
#: network's weight) or ``"response"`` (the loaded state less the resting state,
#: :func:`micro.load_response`, against the weightless continuum under the same force).
STATES = micro.response.STATES
#: How a :class:`PackingPlan` makes its packing.
PACKING_PROTOCOLS = ("deposit", "compress", "hexagonal")
#: :class:`PackingPlan` fields that say how the packing is solved, not how it is made (not
#: in its cache key).
SOLVE_OPTIONS = ("solve_frictionless", "gaps", "on_instability")
#: What a :class:`PackingPlan` does with a load its frictional solve refuses.
ON_INSTABILITY = ("refuse", "engine")
#: Environment variable naming the folder of cached packings (``off``: no cache).
PACKING_CACHE_ENV = "SLAB_PACKING_CACHE"


# ----------------------------------------------------------------------------- the description
@dataclass(frozen=True)
class MicroPlan:
    """The network: :func:`micro.slab_lattice` of these parameters, and how it is solved.

    ``columns`` is the resolved number (``micro.columns_for(rows, aspect)`` when a scene
    gives an aspect); ``one_sided`` springs are solved by the active set.
    """

    rows: int
    columns: int
    K1: float = 1.0
    K2: float = 1.0
    disorder: float = 0.0
    disorder_kind: str = "uniform"
    cutoff: Optional[float] = None
    seed: Optional[int] = None
    layout: str = "symmetric"
    one_sided: bool = False

    def __post_init__(self):
        # checked here, not only when built: a plan is also a scene's record and a study's key
        # (a Generator seed is kept as given: it is not a record)
        names = ("columns", "rows", "K1", "K2", "disorder", "cutoff", "seed", "disorder_kind", "layout")
        values = micro.lattice.check_parameters(*(getattr(self, n) for n in names))
        for name, value in zip(names, values):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "one_sided", checks.boolean("one_sided", self.one_sided))

    @property
    def active_set(self) -> bool:
        return self.one_sided

    def build(self):
        """The network (:func:`micro.slab_lattice`)."""
        return micro.slab_lattice(self.rows, columns=self.columns, K1=self.K1, K2=self.K2, disorder=self.disorder,
                                  cutoff=self.cutoff, seed=self.seed, disorder_kind=self.disorder_kind,
                                  layout=self.layout)


@dataclass(frozen=True)
class PackingPlan:
    """The network as a packing of disks, and how it is made.

    ``protocol``: ``"deposit"`` (:func:`micro.deposit`: poured under gravity between two
    walls onto a floor, LAMMPS), ``"compress"`` (:func:`micro.compress_packing`: jammed in a
    box with a lid at ``pressure``, no gravity, LAMMPS) or ``"hexagonal"``
    (:func:`micro.hexagonal_packing`: disks on a triangular lattice at rest under their
    weight, no engine).  ``columns``, ``rows``: the engine's ``columns * rows`` disks (the
    hexagonal packing's long rows and rows).  Radii: ``size_distribution`` ``"uniform"`` in
    ``[Rmax (1 - polydispersity), Rmax]`` or ``"bidisperse"`` (``size_ratio``), mean
    diameter 1.  Contacts: ``kn``, ``kt`` (mean weights per mean diameter), Coulomb
    ``friction`` between disks and ``wall_friction`` with the floor and walls.  ``seed``
    makes the packing (the same seed, the same packing).  ``solve_frictionless`` (an
    option of the solve, like ``MicroPlan.one_sided``): the packing made with its friction
    is solved without (``micro.solve(..., friction=0, wall_friction=0)``: the same disks
    and resting forces, frictionless contacts), to compare a frictional packing with its
    frictionless counterpart.  ``gaps`` (a solve option too, in mean diameters, in [0, 1]):
    near pairs, disks and disks and walls closer than ``gaps`` but not touching, join the
    solve as one-sided contacts with their initial gap (``micro.solve(pk, gaps=gaps)``,
    :func:`micro.near_contacts`): a poured packing's loose top rests on arches over such
    gaps, and with its resting contacts alone the solve finds no static state beyond a small
    load.  ``on_instability`` (a solve option): ``"refuse"`` (the refusal,
    :class:`micro.PackingInstabilityError`, is raised) or ``"engine"`` (a refusal with an
    accepted state is handed to LAMMPS, :func:`micro.rearrange`, and the rearranged state is
    the solution, its report in ``sol.info["rearranged"]``; compared in the pairing's state
    like any other, a response taken as fields).

    The engine's packings are cached on disk (:meth:`build`), keyed by these parameters
    (the solve options left out).
    """

    protocol: str = "deposit"
    columns: int = 20
    rows: int = 10
    polydispersity: float = 0.0
    size_distribution: str = "uniform"
    size_ratio: float = 1.4
    friction: float = 0.0
    wall_friction: float = 0.0
    kn: float = 6000.0
    kt: float = 3000.0
    pressure: float = 6.0
    seed: int = 0
    solve_frictionless: bool = False
    gaps: float = 0.0
    on_instability: str = "refuse"

    def __post_init__(self):
        checks.choice("protocol", self.protocol, PACKING_PROTOCOLS)
        checks.choice("on_instability", self.on_instability, ON_INSTABILITY)
        if not isinstance(self.solve_frictionless, (bool, np.bool_)):
            raise ValueError(f"solve_frictionless must be True or False, got {self.solve_frictionless!r}")
        object.__setattr__(self, "columns", checks.integer("columns", self.columns, low=2))
        object.__setattr__(self, "rows", checks.integer("rows", self.rows, low=2))
        micro.lattice.check_size(self.columns, self.rows)
        high = 0.1 if self.protocol == "hexagonal" else 1.0
        object.__setattr__(self, "polydispersity", checks.real("polydispersity", self.polydispersity, low=0.0,
                                                               high=high, high_open=True))
        checks.choice("size_distribution", self.size_distribution, micro.SIZE_DISTRIBUTIONS)
        if self.protocol == "hexagonal" and self.size_distribution != "uniform":
            raise ValueError(f"size_distribution: a hexagonal packing has uniform radii, got "
                             f"{self.size_distribution!r}")
        object.__setattr__(self, "size_ratio", checks.real("size_ratio", self.size_ratio, low=1.0, high=10.0))
        object.__setattr__(self, "friction", checks.nonnegative("friction", self.friction))
        object.__setattr__(self, "wall_friction", checks.nonnegative("wall_friction", self.wall_friction))
        object.__setattr__(self, "kn", checks.positive("kn", self.kn))
        object.__setattr__(self, "kt", checks.real("kt", self.kt, low=0.0, high=self.kn))
        object.__setattr__(self, "pressure", checks.real("pressure", self.pressure, low=0.0, high=0.05 * self.kn,
                                                         low_open=True))
        object.__setattr__(self, "seed", checks.integer("seed", self.seed, low=0))
        object.__setattr__(self, "gaps", checks.real("gaps", self.gaps, low=0.0, high=1.0))

    @property
    def active_set(self) -> bool:
        """Packings' contacts are one-sided: always solved by an active set."""
        return True

    def key(self) -> str:
        """The cache key: sha256 of the parameters, the file format, the package version, the
        protocols' revision (:data:`micro.deposition.PROTOCOL_REVISION`) and the LAMMPS
        version (each may make a different packing from the same seed)."""
        def _version(name):
            try:
                return metadata.version(name)
            except metadata.PackageNotFoundError:
                return "unknown"
        made = {k: v for k, v in dataclasses.asdict(self).items() if k not in SOLVE_OPTIONS}
        text = json.dumps(dict(made, format=micro.packing.PACKING_FORMAT, version=_version("granular-slab"),
                               revision=micro.deposition.PROTOCOL_REVISION, lammps=_version("lammps")), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:24]

    def make(self):
        """The packing, made now (no cache)."""
        if self.protocol == "hexagonal":
            return micro.hexagonal_packing(self.columns, self.rows, polydispersity=self.polydispersity,
                                           friction=self.friction, wall_friction=self.wall_friction, kn=self.kn,
                                           kt=self.kt, seed=self.seed)
        common = dict(polydispersity=self.polydispersity, friction=self.friction, wall_friction=self.wall_friction,
                      kn=self.kn, kt=self.kt, seed=self.seed, size_distribution=self.size_distribution,
                      size_ratio=self.size_ratio)
        if self.protocol == "deposit":
            return micro.deposit(self.columns, self.rows, **common)
        return micro.compress_packing(self.columns, self.rows, pressure=self.pressure, **common)

    def build(self, cache="default"):
        """The packing as made: read from the cache when it is there, else made and stored.

        Parameters
        ----------
        cache : path, None or "default"
            Folder of cached packings (``<key>.npz``, :meth:`micro.Packing.save`);
            ``None``: no cache; ``"default"``: :func:`packing_cache_dir`.  Hexagonal
            packings take milliseconds and are never cached.
        """
        folder = packing_cache_dir() if cache == "default" else (None if cache is None else Path(cache))
        if folder is None or self.protocol == "hexagonal":
            return self.make()
        path = folder / f"{self.protocol}-{self.key()}.npz"
        if path.exists():
            try:
                return micro.Packing.load(path)
            except (OSError, ValueError, KeyError):
                pass  # unreadable (an older format, a damaged file): made again and replaced
        pk = self.make()
        try:
            pk.save(path)
        except OSError as exc:
            warnings.warn(f"the packing could not be cached in {folder} ({exc}); it will be made again next time",
                          RuntimeWarning, stacklevel=2)
        return pk


def packing_cache_dir() -> Optional[Path]:
    """The folder of cached packings: ``$SLAB_PACKING_CACHE`` (``off``, ``0`` or empty:
    no cache), else ``$XDG_CACHE_HOME/granular-slab/packings`` (``~/.cache/...``)."""
    env = os.environ.get(PACKING_CACHE_ENV)
    if env is not None:
        return None if env.strip().lower() in ("", "0", "off", "none", "no") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "granular-slab" / "packings"


@dataclass(frozen=True)
class LoadPlan:
    """A point force ``magnitude`` at ``angle`` degrees on the loaded particle (and the
    top-centre of the slab) with ``gravity`` (weight per unit area, down; for a packing
    the weight per unit mass, see :func:`solve_network`), or an isotropic
    ``compression`` of the network by ``strain`` (no floor, no continuum), or a packing
    at ``rest`` under its own load (:func:`micro.resting_state`: its weight, the lid of a
    compressed packing; no continuum).  ``increments``: load steps of a packing's frictional solve (its path).
    ``top_force``: a uniform downward force on every top-layer particle (``F`` each;
    ramped with the point force), on a network only (no continuum counterpart).
    ``width``: the point force spread uniformly over ``width`` diameters ``d`` of the top
    surface, on both sides alike: the network's top-row particles each take the part over their
    cell (``micro.solve(..., load_width=width)``), the continuum the traction ``F / width``
    (``continuum.solve(..., load_width=width)``, a one-sided continuum only: a linear slab takes
    the point force); None (the default): the network's force on the loaded particle alone and
    the continuum's own default (a one-sided continuum's load over one ``d``, the loaded
    particle's cell).  0 or at least ``1e-6``; a lattice network only, a point load only, and with
    a continuum only a one-sided one by finite elements (else refused by :class:`Pairing`)."""

    kind: str = "point"
    magnitude: float = 1.0
    angle: float = 90.0
    gravity: float = 0.0
    strain: Optional[float] = None
    increments: int = 10
    top_force: float = 0.0
    width: Optional[float] = None

    def __post_init__(self):
        checks.choice("load kind", self.kind, LOAD_KINDS)
        if self.width is not None:
            w = checks.real("load width", self.width, low=0.0, high=checks.MAX_FORCE) or 0.0  # -0.0: 0
            if 0 < w < 1e-6:
                raise ValueError(f"load width must be None, 0 (the point force) or at least 1e-6 (diameters d), got {w:g}")
            if self.kind != "point":
                raise ValueError(f"load width={w:g} spreads the point force; load kind {self.kind!r} has none "
                                 "(width None)")
            object.__setattr__(self, "width", w)
        object.__setattr__(self, "increments", checks.integer("increments", self.increments, low=1))
        object.__setattr__(self, "top_force", checks.real("top_force", self.top_force, low=0.0,
                                                          high=checks.MAX_FORCE))
        object.__setattr__(self, "magnitude", checks.real("magnitude", self.magnitude, low=0.0,
                                                          high=checks.MAX_FORCE))
        object.__setattr__(self, "angle", checks.real("angle", self.angle, low=0.0, high=180.0))
        object.__setattr__(self, "gravity", checks.real("gravity", self.gravity, low=0.0, high=checks.MAX_FORCE))
        if self.kind == "compression":
            object.__setattr__(self, "strain", checks.real("strain", self.strain))

    def force(self) -> PointForce:
        return PointForce(self.magnitude, self.angle)


@dataclass(frozen=True)
class ContinuumPlan:
    """How the continuum is solved: ``method`` ``"series"`` (truncated to ``rtol``, the
    series' default when None) or ``"fe"`` (:func:`continuum.solve` with ``order``,
    ``rtol``, ``resolution``, ``solver``; ``predicted_resolution`` is the plan's
    prediction, for the report).  ``moduli`` (:data:`CONTINUUM_MODULI`): the material of
    a network's equivalent slab, ``"lattice"`` (``Material.lattice(K1, K2)``; a packing's
    isotropic estimate) or ``"effective"`` (the network's own :func:`micro.effective_moduli`:
    disorder, dilution and non-affine relaxation; by finite elements with the couplings
    ``C16, C26``, by the series without them, as it needs).  A pairing's own ``slab`` keeps
    its material.

    ``model``: ``"classical"`` (the network's equivalent slab, :func:`micro.equivalent_slab`)
    or ``"cosserat"`` (a frictional packing's Cosserat slab: the same slab with the moduli of
    :func:`micro.cosserat_moduli`, ``moduli="lattice"`` its Voigt homogenisation,
    ``"effective"`` its relaxed one, solved by :func:`continuum.cosserat.solve` with
    ``floor_rotation`` on a rigid floor; finite elements only).

    The knobs of a one-sided continuum (``Material.lattice(K1, K2, one_sided=True)``, the
    counterpart of ``MicroPlan.one_sided`` springs; finite elements, classical model;
    :func:`continuum.solve`'s keywords of the same names, refused by :class:`Pairing` for any
    other continuum): ``mesh`` (:data:`CONTINUUM_MESHES`: ``"graded"``, the default,
    ``"wedge"``, not with ``rtol``, or ``"aligned"``, not with ``rtol``), ``intorder`` (None:
    the solver's quadrature; a degree in ``[2 (order - 1), continuum.one_sided.MAX_INTORDER]``,
    or ``"exact"`` at order 2) and ``load_profile`` (:data:`CONTINUUM_LOAD_PROFILES`; None: the
    solver's, ``"uniform"``): the shape of the continuum's spread load.  The network has no
    such profile (``micro.solve(..., load_width)`` spreads its force uniformly over the top
    particles within the width): with ``"cos2"`` the continuum's load is the ``cos^2`` load of
    the same second moment as the network's (:func:`continuum_load_width`)."""

    method: str
    order: Optional[int] = None
    rtol: Optional[float] = None
    resolution: Optional[float] = None
    solver: str = "auto"
    predicted_resolution: Optional[float] = None
    model: str = "classical"
    floor_rotation: str = "fixed"
    moduli: str = "lattice"
    mesh: str = "graded"
    intorder: object = None
    load_profile: Optional[str] = None

    def __post_init__(self):
        checks.choice("continuum method", self.method, METHODS)
        checks.choice("continuum moduli", self.moduli, CONTINUUM_MODULI)
        checks.choice("continuum mesh", self.mesh, CONTINUUM_MESHES)
        if self.load_profile is not None:
            checks.choice("continuum load_profile", self.load_profile, CONTINUUM_LOAD_PROFILES)
        if self.order is not None:
            object.__setattr__(self, "order", checks.integer("order", self.order, low=1, high=6))
        if self.rtol is not None:
            object.__setattr__(self, "rtol", checks.real("rtol", self.rtol, low=0.0, high=1.0, low_open=True,
                                                         high_open=True))
        if self.resolution is not None:
            object.__setattr__(self, "resolution", checks.positive("resolution", self.resolution))
        checks.choice("solver", self.solver, SOLVERS)
        checks.choice("continuum model", self.model, CONTINUUM_MODELS)
        checks.choice("floor_rotation", self.floor_rotation, cosserat.FLOOR_ROTATIONS)
        if self.model == "cosserat" and self.method != "fe":
            raise ValueError(f"continuum model 'cosserat' is solved by finite elements only (method 'fe'), "
                             f"got method {self.method!r}")
        knobs = self.one_sided_knobs
        if knobs and (self.method != "fe" or self.model != "classical"):
            raise ValueError(f"continuum {', '.join(knobs)}: knobs of the one-sided continuum, solved by finite "
                             f"elements (method 'fe', model 'classical'), got method {self.method!r}, model "
                             f"{self.model!r}")
        if self.mesh != "graded" and self.rtol is not None:
            raise ValueError(f"continuum mesh={self.mesh!r} is a fixed mesh at resolution: not with rtol={self.rtol:g} "
                             "(the levels of rtol are graded meshes)")
        if self.intorder is not None:
            # the solver's own check, before any work (an integer degree in range, or "exact" at order 2)
            order = self.order if self.order is not None else one_sided_continuum.DEFAULT_ORDER
            degree, exact = one_sided_continuum.check_intorder(self.intorder, order)
            object.__setattr__(self, "intorder", "exact" if exact else degree)

    @property
    def one_sided_knobs(self) -> list:
        """The one-sided continuum's knobs given other than their defaults, as ``"name=value"``."""
        return [f"{n}={getattr(self, n)!r}" for n, default in ONE_SIDED_KNOBS if getattr(self, n) != default]


@dataclass(frozen=True)
class CoarseGrainPlan:
    """Coarse-graining of the network: kernel ``kernel`` of width ``width`` (d), and the
    extra widths of the floor profile (``floor_widths``, for overlays)."""

    width: float = 1.0
    kernel: str = "gaussian"
    floor_widths: tuple = ()

    def __post_init__(self):
        make_kernel(self.kernel, self.width)
        for w in self.floor_widths:
            make_kernel(self.kernel, checks.real("floor_widths", w))


@dataclass(frozen=True)
class Pairing:
    """What :func:`run` builds (module docstring).

    Attributes
    ----------
    micro : MicroPlan or None
        The network; None: no micro side (unless a network is passed to :func:`run`).
    continuum : ContinuumPlan or None
        None: no continuum solution.
    coarse_grain : CoarseGrainPlan or None
        None: no coarse-graining (no micro floor profile or bulk field, no ``err_cg`` or
        ``err_bulk``).
    load : LoadPlan
    floor : "rigid", "frictionless" or ("winkler", kn, kt)
        The network's floor (its continuum counterpart: :func:`micro.equivalent_slab`).
    walls : {"roller", "clamped", "free", "mirror"}
    slab : continuum.Slab, optional
        The continuum slab when there is no network (a network's is its equivalent slab).
    floor_points : int or None
        Points of the floor profile on ``[-L/2, L/2]``; None: no floor profile.
    grid : (nx, nz) or None
        The bulk fields on an ``nx`` by ``nz`` grid over the slab; None: none.
    measures : tuple of str
        Names in :data:`compare.measures.NAMES`.
    force_distribution : bool
        Also the distribution of bond forces (:func:`micro.distribution.force_distribution`).
    strong_forces : bool
        Also the load fraction of the strong forces through the depth and the strong
        directions (:mod:`compare.force_chains`).
    state : {"total", "response"} or None
        What of the network is laid on the continuum (:data:`STATES`, :func:`compared_state`):
        ``"total"``, the loaded state with its weight, against the continuum carrying the
        network's weight; ``"response"``, the loaded state less the resting state under the
        same weight (:func:`micro.load_response`), against the weightless continuum under
        the same force.  None (the default): ``"response"`` for a packing, ``"total"`` for a
        spring lattice.  A packing's resting state is a pre-stress its making left (a pour,
        a compression, or the frictionless springs a hexagonal packing is settled with): its
        lateral ratio ``sigma_xx/sigma_zz`` is not the continuum's ``C12/C22``, so its total
        state measures that history; its response to the load is what the elastic continuum
        describes.  A lattice built stress-free is linear: its gravity state *is* its
        elastic response to its weight, and ``"response"`` equals its weightless response
        (to round-off).  ``"response"`` is refused (naming ``state``) for one-sided springs
        (their continuum is nonlinear and stands on the weight's pre-compression); without a
        continuum or a point load nothing is compared and the state is moot.
    """

    micro: Optional[MicroPlan] = None
    continuum: Optional[ContinuumPlan] = None
    coarse_grain: Optional[CoarseGrainPlan] = None
    load: LoadPlan = LoadPlan()
    floor: object = "rigid"
    walls: str = "roller"
    slab: Optional[Slab] = None
    floor_points: Optional[int] = None
    grid: Optional[tuple] = None
    measures: tuple = ()
    force_distribution: bool = False
    strong_forces: bool = False
    state: Optional[str] = None

    def __post_init__(self):
        for name, value, cls, what in (("micro", self.micro, (MicroPlan, PackingPlan), "a MicroPlan, a PackingPlan"),
                                       ("continuum", self.continuum, ContinuumPlan, "a ContinuumPlan"),
                                       ("coarse_grain", self.coarse_grain, CoarseGrainPlan, "a CoarseGrainPlan"),
                                       ("slab", self.slab, Slab, "a Slab")):
            if value is not None:
                checks.instance(name, value, cls, f"{what} or None")
        checks.instance("load", self.load, LoadPlan, "a LoadPlan")
        f = self.floor
        if not (isinstance(f, tuple) and len(f) == 3 and f[0] == "winkler_scaled") and getattr(f, "scaled", None) is None:
            micro.boundary.floor_model(f)  # a bad floor named now (a scaled one needs the network)
        checks.choice("walls", self.walls, micro.boundary.WALL_KINDS)
        object.__setattr__(self, "force_distribution", checks.boolean("force_distribution", self.force_distribution))
        for m in self.measures:
            checks.choice("measures", m, M.NAMES)
        object.__setattr__(self, "measures", tuple(self.measures))
        if self.floor_points is not None:
            object.__setattr__(self, "floor_points", checks.integer("floor_points", self.floor_points, low=3))
        if self.grid is not None:
            g = tuple(self.grid)
            if len(g) != 2:
                raise ValueError(f"grid must be (nx, nz), two integers >= 2, got {self.grid!r}")
            object.__setattr__(self, "grid", tuple(checks.integer("grid", n, low=2) for n in g))
        if self.load.kind in ("compression", "rest") and (self.continuum is not None or self.measures):
            raise ValueError(f"load kind {self.load.kind!r} has no continuum counterpart: continuum and measures "
                             "must be empty")
        if self.continuum is not None and self.continuum.method == "series" and self.walls != "roller":
            raise ValueError(f"continuum method 'series' needs walls='roller', got walls={self.walls!r}; "
                             "use method 'fe'")
        if (self.continuum is not None and self.continuum.model == "cosserat" and self.micro is not None
                and not isinstance(self.micro, PackingPlan)):
            raise ValueError("continuum model 'cosserat': its moduli are a frictional packing's "
                             "(micro.cosserat_moduli); the micro plan must be a PackingPlan, got a lattice")
        if self.load.top_force and (self.continuum is not None or self.measures):
            raise ValueError("load top_force has no continuum counterpart: continuum and measures must be empty")
        if self.load.width is not None and isinstance(self.micro, PackingPlan):
            raise ValueError(f"load width={self.load.width:g}: a spread point force is for a lattice network "
                             "(micro.solve(..., load_width)); a packing takes it on its loaded disk (width None)")
        if self.load.width and self.continuum is not None:
            # the series (and a linear FE slab) take the point force: the network's load spread
            # over a width would be compared with a continuum's point force
            one = (getattr(self.slab.material, "one_sided", False) if self.slab is not None
                   else isinstance(self.micro, MicroPlan) and self.micro.one_sided)
            if not one or self.continuum.method == "series":
                raise ValueError(f"load width={self.load.width:g}: a spread load has a continuum counterpart only in "
                                 "a one-sided continuum by finite elements (micro one_sided=True, continuum method "
                                 "'fe'); a linear continuum takes the point force (width None or 0)")
        if self.continuum is not None:
            knobs = self.continuum.one_sided_knobs
            one = (getattr(self.slab.material, "one_sided", False) if self.slab is not None
                   else isinstance(self.micro, MicroPlan) and self.micro.one_sided)
            if knobs and not one:
                raise ValueError(f"continuum {', '.join(knobs)}: knobs of the one-sided continuum (micro "
                                 "one_sided=True); a linear continuum is solved on the graded meshes by its own "
                                 "quadrature and takes the point force")
            if self.continuum.load_profile is not None and self.load.width == 0:
                raise ValueError(f"continuum load_profile={self.continuum.load_profile!r} shapes a spread load; "
                                 "load width=0 is the point force (on both sides)")
        if self.state is not None:
            # (without a continuum or a point load nothing is compared: the state is moot, recorded "total")
            checks.choice("state", self.state, STATES)
            if self.state == "response" and isinstance(self.micro, MicroPlan) and self.micro.one_sided:
                raise ValueError("state 'response': one-sided springs have a nonlinear continuum that stands on the "
                                 "weight's pre-compression (continuum.one_sided), so their response to the force "
                                 "is not a weightless one; use state 'total' (or None)")


# ----------------------------------------------------------------------------- the result
@dataclass
class Paired:
    """What :func:`run` built (None where it was not built).

    Attributes
    ----------
    pairing : Pairing
    network, sol : micro network and solution
    slab : continuum.Slab
        The equivalent slab of the network (with the network's weight spread over it),
        or the pairing's slab.
    continuum : continuum solution (series or FE)
    z0 : float
        Network height of the continuum floor (:func:`micro.equivalent.floor_level`).
    floor : dict
        The floor profile: ``x`` (n,), ``continuum`` (``sigma_zz(x, 0)``), ``micro``
        (coarse-grained, width ``w``), ``micro_widths`` ({w: (n,)} for the extra widths),
        ``x_contact``, ``fz_contact`` (the micro floor forces), ``continuum_contact``
        (``sigma_zz`` at the contacts, clipped to the slab).
    bulk : dict
        ``x`` (nx,), ``z`` (nz,) and ``micro``, ``continuum`` (nz, nx, 3) ``sxx, szz, sxz``
        (the continuum NaN at the load point, where it is singular); for a packing also
        ``micro_szx`` (nz, nx): its stress is not symmetric (``sxz`` the x-force through
        horizontal lines, ``szx`` the z-force through vertical lines), and
        ``micro_rotation`` (nz, nx), the particles' rotations coarse-grained
        (:func:`compare.contact_stress.coarse_grain_rotation`, rad, counter-clockwise); for a
        Cosserat continuum ``continuum_szx`` and ``continuum_rotation`` (its microrotation
        ``phi``), NaN at the load point.
    distances : dict
        ``{name: compare.measures.Distance}``.
    distribution : micro.distribution.ForceDistribution
    strong : compare.force_chains.ForceFraction
        The load fraction of the strong forces per horizontal cut.
    directions : compare.force_chains.DirectionHistogram
        The strong contacts' directions (lines of centres).
    force_directions : compare.force_chains.DirectionHistogram
        The directions of the strong contact forces themselves (``of="force"``; a
        packing's tangential forces turn them off the lines of centres).
    rest : micro solution or None
        The resting state the response is taken from (``state == "response"``): the same
        network under its weight alone (``micro.solve(..., force=0)``, the same floor, walls,
        friction), None otherwise.
    compared : micro solution
        What the floor profile, the bulk fields and the distances read of the network:
        ``sol`` (``state == "total"``) or ``micro.load_response(sol, rest)`` (of a state
        the engine rearranged, :class:`micro.RearrangedResponse`: its floor profile and
        coarse-grained stress less the rest's, as fields).
        ``sol`` stays the loaded state itself (force chains, strong forces, rotations).
    info : dict
        ``built``, ``skipped`` (lists of stage names), ``times`` ({stage: s}),
        ``calls`` ({function: count}), ``solvers``, ``warnings`` (the model warnings of
        the solves, see :func:`run`), ``state`` (the state compared, :func:`compared_state`),
        with a response ``lateral_ratio`` (:func:`compare.measures.lateral_ratio` of the
        resting state, beside the continuum's ``C12/C22``, when there is a coarse-graining)
        and the solvers' own ``info``.
    """

    pairing: Pairing
    network: object = None
    sol: object = None
    slab: object = None
    continuum: object = None
    z0: float = 0.0
    floor: dict = field(default_factory=dict)
    bulk: dict = field(default_factory=dict)
    distances: dict = field(default_factory=dict)
    distribution: object = None
    strong: object = None
    directions: object = None
    force_directions: object = None
    rest: object = None
    compared: object = None
    info: dict = field(default_factory=dict)

    def measure(self, name) -> float:
        """The value of a distance, NaN if it was not computed."""
        d = self.distances.get(name)
        return float("nan") if d is None else float(d.value)


def gravity_per_particle(gravity: float) -> float:
    """Weight per particle of a triangular lattice (d = 1) for a weight per unit area
    (:func:`micro.weight_per_particle`): each particle occupies ``sqrt(3)/2``."""
    return micro.weight_per_particle(gravity)


def continuum_load_width(width, profile=None):
    """The width (``d``) of a one-sided continuum's load of ``profile`` matched to the network's
    load spread uniformly over ``width`` (:class:`LoadPlan`'s ``width``; None: the solver's
    default, itself so matched to the network's loaded particle, and None is returned).

    A uniform load is spread over the same width; a ``"cos2"`` load over
    ``width * COS2_LOAD_WIDTH / ONE_SIDED_LOAD_WIDTH`` (1.597 ``width``, :mod:`continuum.load`):
    the ``cos^2`` load with the uniform one's second moment ``width^2 / 12``, as the solver's
    default cos2 width (1.597 d) is that of the loaded particle's cell.  0 (the point force) is 0."""
    if width is None or not width or profile != "cos2":
        return width
    return float(width) * continuum_load.COS2_LOAD_WIDTH / continuum_load.ONE_SIDED_LOAD_WIDTH


def solve_continuum(cplan: ContinuumPlan, slab, force, load_width=None):
    """The continuum solution of ``slab`` under ``force`` as ``cplan`` says (a Cosserat
    slab by :func:`continuum.cosserat.solve`, with the plan's ``floor_rotation``);
    ``load_width``: :class:`LoadPlan`'s ``width``, the network's (None: the solver's default;
    a ``"cos2"`` profile's width matched to it, :func:`continuum_load_width`); a one-sided
    continuum's ``mesh``, ``intorder`` and ``load_profile`` passed as the plan gives them."""
    if isinstance(slab.material, CosseratMaterial):
        if cplan.method != "fe":
            raise ValueError("a Cosserat slab is solved by finite elements only (method 'fe')")
        kw = {"resolution": cplan.resolution, "solver": cplan.solver}
        return cosserat.solve(slab, force, order=cplan.order, rtol=cplan.rtol,
                              floor_rotation=cplan.floor_rotation, **kw)
    if cplan.method == "series" and getattr(slab.material, "one_sided", False):
        raise ValueError("continuum method 'series': the series is linear and a one-sided material is not; "
                         "use method 'fe' (continuum.one_sided)")
    if cplan.method == "series":
        if cplan.rtol is None:
            return series.solve(slab, force)
        return series.solve(slab, force, rtol=min(cplan.rtol, 0.1))
    kw = {} if load_width is None else {"load_width": continuum_load_width(load_width, cplan.load_profile)}
    if cplan.mesh != "graded":
        kw["mesh"] = cplan.mesh
    if cplan.intorder is not None:
        kw["intorder"] = cplan.intorder
    if cplan.load_profile is not None:
        kw["load_profile"] = cplan.load_profile
    if cplan.resolution is not None:
        kw["resolution"] = cplan.resolution
    if cplan.solver != "auto":
        kw["solver"] = cplan.solver
    return fe_solve(slab, force, order=cplan.order if cplan.order is not None else 2, rtol=cplan.rtol, **kw)


def solve_network(pairing: Pairing, net):
    """``micro.solve`` of ``net`` under the pairing's load.

    A lattice network is solved with ``pairing.micro.one_sided`` and the weight per
    particle :func:`gravity_per_particle`; a :class:`micro.Packing` by its frictional
    (or, with ``kt = 0``, frictionless) statics with ``pairing.load.gravity`` as the
    weight per unit mass (each disk weighs ``gravity * pk.weight``), the point force ramped
    in ``pairing.load.increments``, the near pairs of ``pairing.micro.gaps`` added; a packing at ``rest`` is :func:`micro.resting_state`
    (its own contact forces, no solve)."""
    p = pairing
    if p.load.kind == "rest":
        if not isinstance(net, micro.Packing):
            raise ValueError(f"load kind 'rest' is a packing at rest; got a {type(net).__name__}")
        return micro.resting_state(net)
    if isinstance(net, micro.Packing):
        plan = p.micro if isinstance(p.micro, PackingPlan) else PackingPlan()
        kw = {"friction": 0.0, "wall_friction": 0.0} if plan.solve_frictionless else {}
        if plan.gaps:
            kw["gaps"] = plan.gaps
        try:
            return micro.solve(net, force=p.load.magnitude, angle=p.load.angle, floor=p.floor, walls=p.walls,
                               gravity=p.load.gravity, increments=p.load.increments,
                               top_force=p.load.top_force or None, **kw)  # none given: the packing's own
        except micro.PackingInstabilityError as err:
            if plan.on_instability != "engine":
                raise
            if err.accepted is None:
                # the engine was asked for: say why it was not used, not only the refusal
                why = ("the frictionless solve takes the load at once" if plan.solve_frictionless
                       or not net.friction and not net.wall_friction else
                       "it was refused under gravity alone or by the final checks")
                raise micro.PackingInstabilityError(
                    f"{err}  [on_instability='engine' not used: this refusal carries no accepted state to hand "
                    f"over ({why}); only a frictional load path refused beyond a state it accepted goes to the "
                    "engine (micro.rearrange)]", err.particles, err.load_factor, err.reason, err.solution,
                    err.target) from err
            return rearranged_solution(micro.rearrange(err))
    kw = {"top_force": p.load.top_force} if p.load.top_force else {}
    if p.load.width is not None:
        kw["load_width"] = p.load.width
    return micro.solve(net, force=p.load.magnitude, angle=p.load.angle, floor=p.floor, walls=p.walls,
                       one_sided=p.micro.one_sided if p.micro is not None else False,
                       gravity=gravity_per_particle(p.load.gravity), **kw)


def rearranged_solution(re):
    """The solution of a :class:`micro.Rearrangement` with its report in
    ``info["rearranged"]``: ``from`` (the load fraction handed over), ``load_factor``
    (reached at rest), ``at_rest``, ``reason``, ``moved`` (disks beyond ``micro.relax.MOVED``
    from the state handed over, farthest first), ``distance`` (N,), ``kept``, ``lost``,
    ``gained`` (counts), ``handover`` (the engine's forces against the solver's), ``report``
    (text) and the engine's ``wall_time``, ``cpu_time``."""
    sol = re.solution
    sol.info["rearranged"] = {
        "from": float(re.start.info["load_factor"]), "load_factor": float(re.load_factor), "at_rest": bool(re.at_rest),
        "reason": re.reason, "moved": re.moved, "distance": re.distance, "kept": len(re.kept), "lost": len(re.lost),
        "gained": len(re.gained), "handover": dict(re.info["handover"]), "report": re.report(),
        "wall_time": float(re.info["wall_time"]), "cpu_time": float(re.info["cpu_time"])}
    return sol


def network_weight(pairing: Pairing, net) -> float:
    """Total weight of the network under the pairing's gravity (:func:`micro.total_weight`)."""
    g = pairing.load.gravity if isinstance(net, micro.Packing) else gravity_per_particle(pairing.load.gravity)
    return micro.total_weight(net, g)


def compared_state(pairing: Pairing, net) -> str:
    """The state ``net`` is compared in with its continuum (:class:`Pairing`, ``state``):
    the pairing's own, else ``"response"`` for a :class:`micro.Packing` and ``"total"`` for
    a spring network.  ``"total"`` when there is nothing to compare (no point load or no
    continuum).  A solution ``sol`` the engine rearranged (``info["rearranged"]``) is
    compared in the same state as any other: its response is taken as fields
    (:class:`micro.RearrangedResponse`), its contacts not being the rest's."""
    if pairing.load.kind != "point" or pairing.continuum is None:
        return "total"
    if pairing.state is not None:
        return pairing.state
    return "response" if isinstance(net, micro.Packing) else "total"


def rest_state(pairing: Pairing, net):
    """The resting state of ``net`` under the pairing's load less its point force: the same
    network, weight, floor, walls and friction (:func:`solve_network` with ``magnitude =
    0``; a packing's in one increment: nothing is ramped)."""
    rest = dataclasses.replace(pairing, load=dataclasses.replace(pairing.load, magnitude=0.0, increments=1))
    return solve_network(rest, net)


def counterpart(pairing: Pairing, net):
    """The continuum slab of a network: its equivalent slab (:func:`micro.equivalent_slab`;
    for a packing the isotropic estimate of :mod:`micro.equivalent`) with the moduli of
    ``pairing.continuum.moduli`` (with ``pairing.continuum.model == "cosserat"`` the
    packing's Cosserat moduli, :func:`micro.cosserat_moduli`) and the network's total
    weight (:func:`network_weight`) spread over it as gravity.  A lattice of one-sided springs
    (``pairing.micro.one_sided``) has the continuum of one-sided bond families,
    ``Material.lattice(K1, K2, one_sided=True)`` (:mod:`continuum.one_sided`), which needs
    the weight (``load.gravity > 0``, as the network does).

    Compared in the ``"response"`` state (:func:`compared_state`) the slab is weightless:
    the network's resting state is taken off, the continuum carries the force alone.

    This is the one place where the continuum of a pairing is chosen."""
    g = pairing.load.gravity if isinstance(net, micro.Packing) else gravity_per_particle(pairing.load.gravity)
    if compared_state(pairing, net) == "response":
        g = 0.0
    moduli = "lattice"
    if pairing.continuum is not None and pairing.continuum.model == "cosserat":
        if not isinstance(net, micro.Packing):
            raise ValueError(f"continuum model 'cosserat' needs a frictional packing (micro.cosserat_moduli), "
                             f"got a {type(net).__name__}")
        # "lattice": the kinematic (Voigt) homogenisation; "effective": the packing's own
        # relaxed stiffness (micro.effective_moduli with the rotations)
        moduli = micro.cosserat_moduli(
            net, homogenisation="relaxed" if pairing.continuum.moduli == "effective" else "voigt")
    elif pairing.continuum is not None and pairing.continuum.moduli == "effective":
        # the series needs an orthotropic material (a realisation's couplings are
        # fluctuations of a statistically mirror-symmetric ensemble); FE keeps them
        moduli = "effective_orthotropic" if pairing.continuum.method == "series" else "effective"
    one_sided = (isinstance(pairing.micro, MicroPlan) and pairing.micro.one_sided
                 and not isinstance(net, micro.Packing))
    return micro.equivalent_slab(net, floor=pairing.floor, walls=pairing.walls, one_sided=one_sided, gravity=g,
                                 moduli=moduli)


def _extent(net, slab):
    if slab is not None:
        return float(slab.width), float(slab.height)
    return equivalent_width(net), equivalent_height(net)


def run(pairing: Pairing, network=None, on_stage=None, *, warn: bool = True) -> Paired:
    """Execute ``pairing`` (module docstring); ``network`` replaces the one
    ``pairing.micro`` describes; ``on_stage(name)`` is called after each built stage
    (for progress bars).

    Every model warning of the solves (:class:`core.diagnostics.ModelWarning`: an
    accuracy not reached, load dropped on floppy particles, a near-singular material) is
    recorded in ``info["warnings"]`` (:func:`core.diagnostics.record_of`: category,
    message, stage, accuracy) and, with ``warn`` (the default), warned again to the
    caller; ``warn=False`` leaves the reporting to the caller (the command line writes
    them into its result files and prints them from there)."""
    p = checks.instance("pairing", pairing, Pairing, "a compare.pipeline.Pairing (e.g. size_pairing(rows))")
    if network is not None:
        checks.instance("network", network, (micro.Network, micro.Packing), "a micro.Network or micro.Packing")
    if on_stage is not None and not callable(on_stage):
        raise ValueError(f"on_stage must be a function of the stage name, got {type(on_stage).__name__}")
    built, skipped, times, calls = [], [], {}, {}
    out = Paired(p)
    recorded = out.info.setdefault("warnings", [])

    def stage(name, t0):
        built.append(name)
        times[name] = time.perf_counter() - t0
        if on_stage is not None:
            on_stage(name)

    # ------------------------------------------------------------------ micro
    net = network
    if net is None and p.micro is not None:
        t0 = time.perf_counter()
        net = p.micro.build()
        stage("network", t0)
    if net is not None:
        t0 = time.perf_counter()
        with diagnostics.recording(recorded, "micro solution", reemit=warn):
            if p.load.kind == "compression":
                sol = micro.compress(net, strain=p.load.strain)
                calls["micro.compress"] = 1
            else:
                sol = solve_network(p, net)
                calls["micro.solve"] = 1
        dropped = [r for r in recorded if r["category"] == micro.DroppedLoadWarning.__name__]
        if dropped:
            # e.g. a diluted network whose loaded particle is floppy (kept: the older spelling)
            out.info["micro_warning"] = dropped[-1]["message"]
        stage("micro solution", t0)
        out.network, out.sol, out.z0 = net, sol, floor_level(net)
        out.compared = sol
    else:
        skipped.append("micro solution")
    state = compared_state(p, net) if net is not None else "total"
    out.info["state"] = state
    if net is not None and state == "response":
        weighted = p.load.gravity > 0 or isinstance(net, micro.Packing)
        if weighted:
            t0 = time.perf_counter()
            with diagnostics.recording(recorded, "rest state", reemit=warn):
                out.rest = rest_state(p, net)
            calls["micro.solve"] += 1
            out.compared = micro.load_response(out.sol, out.rest)
            stage("rest state", t0)
        # a weightless lattice rests unstressed: its loaded state is its response
    else:
        skipped.append("rest state")

    # ------------------------------------------------------------------ continuum
    # a point load or a packing at rest stands on its floor (a compression has none)
    has_point_load = p.load.kind in ("point", "rest")
    if net is not None and p.load.kind == "point":
        with diagnostics.recording(recorded, "equivalent slab", reemit=warn):
            out.slab = counterpart(p, net)
    elif p.slab is not None:
        out.slab = p.slab
    if p.continuum is not None:
        if out.slab is None:
            raise ValueError("pairing: a continuum solution needs a network or a slab")
        t0 = time.perf_counter()
        with diagnostics.recording(recorded, "continuum solution", reemit=warn):
            out.continuum = solve_continuum(p.continuum, out.slab, p.load.force(), p.load.width)
        calls["continuum." + ("series.solve" if p.continuum.method == "series" else "solve")] = 1
        stage("continuum solution", t0)
    else:
        skipped.append("continuum solution")
    csol, sol = out.continuum, out.compared  # what is laid on the continuum (the loaded state: out.sol)
    cgp = p.coarse_grain if sol is not None else None
    L, h = _extent(net, out.slab) if (net is not None or out.slab is not None) else (None, None)

    # ------------------------------------------------------------------ floor profile
    if p.floor_points is not None and (csol is not None or (cgp is not None and has_point_load)):
        t0 = time.perf_counter()
        x = np.linspace(-L / 2, L / 2, p.floor_points)
        fl = dict(x=x)
        if csol is not None:
            fl["continuum"] = np.asarray(csol.floor_stress(x), dtype=np.float64)
        if sol is not None and has_point_load:
            xc, fz = sol.floor_forces()
            fl["x_contact"], fl["fz_contact"] = np.asarray(xc, float), np.asarray(fz, float)
            if csol is not None:
                fl["continuum_contact"] = np.asarray(csol.floor_stress(np.clip(fl["x_contact"], -L / 2, L / 2)),
                                                     dtype=np.float64)
            if cgp is not None:
                fl["micro"] = cs.floor_stress(sol, x, width=cgp.width, kernel=cgp.kernel)
                fl["micro_widths"] = {w: cs.floor_stress(sol, x, width=w, kernel=cgp.kernel) for w in cgp.floor_widths}
                calls["compare.floor_stress"] = 1 + len(cgp.floor_widths)
        out.floor = fl
        stage("floor profile", t0)
    else:
        skipped.append("floor profile")

    # ------------------------------------------------------------------ bulk fields
    if p.grid is not None and (csol is not None or cgp is not None):
        t0 = time.perf_counter()
        nx, nz = p.grid
        gx = np.linspace(-L / 2, L / 2, nx)
        gz = np.linspace(0.0, h, nz)
        bulk = dict(x=gx, z=gz)
        if cgp is not None and isinstance(net, micro.Packing):
            # frictional contacts: the stress is not symmetric; szx (z-force through
            # vertical lines) is kept beside sxz (x-force through horizontal lines)
            full = np.asarray(cs.coarse_grain_grid(sol, gx, gz + out.z0, width=cgp.width, kernel=cgp.kernel,
                                                   full=True))
            bulk["micro"] = np.stack([full[..., 0, 0], full[..., 1, 1], full[..., 0, 1]], axis=-1)
            bulk["micro_szx"] = full[..., 1, 0]
            Xg, Zg = np.meshgrid(gx, gz + out.z0)
            bulk["micro_rotation"] = cs.coarse_grain_rotation(sol, np.column_stack([Xg.ravel(), Zg.ravel()]),
                                                              width=cgp.width, kernel=cgp.kernel).reshape(Xg.shape)
            calls["compare.coarse_grain_grid"] = 1
        elif cgp is not None:
            bulk["micro"] = np.asarray(cs.coarse_grain_grid(sol, gx, gz + out.z0, width=cgp.width, kernel=cgp.kernel))
            calls["compare.coarse_grain_grid"] = 1
        if csol is not None:
            X, Z = np.meshgrid(gx, gz)
            pts = np.column_stack([X.ravel(), Z.ravel()])
            # the load point is singular: NaN there
            at_load = np.hypot(pts[:, 0], pts[:, 1] - h) < 1e-9 * max(L, h)
            st = np.asarray(csol.stress(pts[~at_load]), dtype=np.float64)
            field_ = np.full((pts.shape[0], st.shape[1]), np.nan)
            field_[~at_load] = st
            bulk["continuum"] = field_[:, :3].reshape(nz, nx, 3)
            if st.shape[1] == 4:  # a Cosserat slab's stress is not symmetric either
                bulk["continuum_szx"] = field_[:, 3].reshape(nz, nx)
            if callable(getattr(csol, "rotation", None)):
                rot = np.full(pts.shape[0], np.nan)
                rot[~at_load] = csol.rotation(pts[~at_load])
                bulk["continuum_rotation"] = rot.reshape(nz, nx)
        out.bulk = bulk
        stage("bulk fields", t0)
    else:
        skipped.append("bulk fields")

    # ------------------------------------------------------------------ distances
    for name in M.NAMES:
        ok = name in p.measures and csol is not None and sol is not None and has_point_load
        if ok and name != "err_floor":
            ok = cgp is not None
        if not ok:
            skipped.append(name)
            continue
        t0 = time.perf_counter()
        if name == "err_floor":
            out.distances[name] = M.floor_distance(sol, csol, out.slab)
        elif name == "err_cg":
            out.distances[name] = M.floor_cg_distance(sol, csol, out.slab, cgp.width, cgp.kernel)
        else:
            out.distances[name] = M.bulk_distance(sol, csol, out.slab, cgp.width, cgp.kernel)
        stage(name, t0)

    if out.rest is not None and cgp is not None and out.slab is not None:
        t0 = time.perf_counter()
        out.info["lateral_ratio"] = {"rest": M.lateral_ratio(out.rest, out.slab, cgp.width, cgp.kernel),
                                     "continuum": M.continuum_lateral_ratio(out.slab.material)}
        stage("lateral ratio", t0)
    sol = out.sol  # the loaded state itself: its forces, chains and directions
    if p.force_distribution and sol is not None and np.any(np.asarray(sol.bond_forces) != 0):
        out.distribution = force_distribution(sol)
        built.append("force distribution")
    elif p.force_distribution:
        skipped.append("force distribution")

    if p.strong_forces and sol is not None and has_point_load:
        t0 = time.perf_counter()
        out.strong = fc.strong_force_fraction(sol)
        out.directions = fc.strong_directions(sol)
        out.force_directions = fc.strong_directions(sol, of="force")
        stage("strong forces", t0)
    elif p.strong_forces:
        skipped.append("strong forces")

    out.info.update(built=built, skipped=skipped, times=times, calls=calls,
                    solvers=[s for s in (f"micro:{sol.info.get('solver', '?')}" if sol is not None else None,
                                         _continuum_label(p.continuum, csol)) if s])
    return out


def _continuum_label(cplan, csol):
    if csol is None:
        return None
    if cplan.method == "series":
        return "continuum:series"
    return f"continuum:fe/{(getattr(csol, 'info', {}) or {}).get('solver', '?')}"


def size_pairing(rows, *, aspect=2.0, K1=1.0, K2=1.0, floor="rigid", walls="roller", angle=90.0, width=1.0,
                 kernel="gaussian", continuum="series", rtol=None, bulk=True, disorder=0.0, cutoff=None,
                 seed=None, disorder_kind="uniform", layout="symmetric", moduli="lattice", one_sided=False,
                 gravity=0.0, load_width=None) -> Pairing:
    """The pairing of one size of a crossover study: a lattice of ``rows`` at ``L/h =
    aspect`` under a unit force, its continuum by ``continuum`` (``"series"`` or
    ``"fe"``, to ``rtol``, with ``moduli`` of :class:`ContinuumPlan`), and the distances
    (``err_bulk`` with ``bulk``).

    ``one_sided`` springs under ``gravity`` (weight per unit area, per unit force; > 0):
    the continuum of one-sided bond families by finite elements (``continuum="fe"``; at the
    one-sided scene resolution, :data:`continuum.one_sided.SCENE_RESOLUTION`, unless
    ``rtol`` is given); ``load_width``: :class:`LoadPlan`'s ``width``."""
    cols = micro.columns_for(rows, aspect)
    bulk = checks.boolean("bulk", bulk)
    one_sided = checks.boolean("one_sided", one_sided)
    if one_sided and continuum != "fe":
        raise ValueError(f"continuum={continuum!r}: the series is linear; one_sided springs need continuum='fe' "
                         "(the continuum of one-sided bond families, continuum.one_sided)")
    if one_sided and not gravity > 0:
        raise ValueError(f"gravity must be > 0 with one_sided springs (the weight pre-compresses them), got "
                         f"{gravity!r}")
    resolution = one_sided_continuum.SCENE_RESOLUTION if one_sided and rtol is None else None
    return Pairing(
        micro=MicroPlan(rows=rows, columns=cols, K1=K1, K2=K2, disorder=disorder, disorder_kind=disorder_kind,
                        cutoff=cutoff, seed=seed, layout=layout, one_sided=one_sided),
        continuum=ContinuumPlan(continuum, order=None if continuum == "series" else 2, rtol=rtol,
                                resolution=resolution, moduli=moduli),
        coarse_grain=CoarseGrainPlan(width, kernel), load=LoadPlan("point", 1.0, angle, gravity=gravity, width=load_width),
        floor=floor, walls=walls, measures=M.NAMES if bulk else M.NAMES[:2])


__all__ = ["STATES", "compared_state", "CONTINUUM_MESHES", "CONTINUUM_LOAD_PROFILES", "ONE_SIDED_KNOBS", "continuum_load_width", "rest_state", "CONTINUUM_MODULI", "MicroPlan", "PackingPlan", "packing_cache_dir", "PACKING_PROTOCOLS", "LoadPlan", "ContinuumPlan", "CoarseGrainPlan", "Pairing", "Paired", "run", "counterpart",
           "solve_continuum", "gravity_per_particle", "size_pairing", "solve_network", "network_weight",
           "rearranged_solution", "ON_INSTABILITY"]
