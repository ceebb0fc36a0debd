"""The scene schema: every key of every section, its type, default and allowed range.

This module is data: :data:`SCHEMA` maps ``section -> key -> F``.  What a key may hold by
itself is said here; what keys must agree on across sections (a network needs lattice
springs, an output needs its model, ...) is in :mod:`slab.scene.rules`; how a TOML table
is checked against the schema is in :mod:`slab.scene.validate`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

from compare.pipeline import CONTINUUM_LOAD_PROFILES, CONTINUUM_MESHES, CONTINUUM_MODULI, STATES
from continuum.one_sided import MAX_INTORDER, SIGNED_INTORDERS
from continuum.floor import LENGTH_RANGE
from compare.kernels import WIDTH_RANGE
from core import checks
from micro.lattice import ROW_SPACING  # noqa: F401  (re-exported by slab.scene; defined once, in micro)


class SceneError(ValueError):
    """A scene that is not valid: carries the file, the key path and what is allowed."""

    def __init__(self, source, key: str, message: str, allowed: str | None = None):
        self.source = str(source) if source is not None else "<scene>"
        self.key = key
        self.message = message
        self.allowed = allowed
        text = f"{self.source}: {key}: {message}" if key else f"{self.source}: {message}"
        if allowed:
            text += f" (allowed: {allowed})"
        super().__init__(text)


@dataclass(frozen=True)
class F:
    """One key of the schema."""

    kind: str  # float, int, bool, str, choice, choices, floats, ints, order, intorder, seeds, table
    default: Any = None
    required: bool = False
    low: Optional[float] = None
    high: Optional[float] = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple = ()
    length: Optional[int] = None
    doc: str = ""

    def allowed(self) -> str:
        if self.kind in ("choice", "choices"):
            what = " | ".join(map(str, self.choices))
            return what if self.kind == "choice" else f"a list of: {what}"
        if self.kind == "bool":
            return "true or false"
        if self.kind == "str":
            return "a string"
        if self.kind == "order":
            return '1, 2, 3, 4, 5, 6 or "auto"'
        if self.kind == "intorder":
            return (f'an integer in [2 (order - 1), {MAX_INTORDER}] but {", ".join(map(str, SIGNED_INTORDERS))} (a '
                    'quadrature degree with positive weights) or "exact" (order 2)')
        if self.kind == "seeds":
            return f"an integer in [1, {MAX_SEEDS}] (ensemble size) or a list of integers >= 0"
        if self.kind == "table":
            return "a table"
        base = {"float": "a number", "int": "an integer", "floats": "a list of numbers",
                "ints": "a list of integers"}[self.kind]
        rng = checks.range_text(self.low, self.high, self.low_open, self.high_open, fmt="g", unbounded="")
        if self.length:
            base += f" of length {self.length}"
        return f"{base} {rng}".strip()


#: The largest ensemble a scene's ``study.seeds`` asks for.
MAX_SEEDS = 100_000
#: The most columns a scene's lattice has (``micro.columns``), so the widest load (diameters).
SCHEMA_MAX_COLUMNS = 20000

MODELS = ("continuum", "micro")
OUTPUTS = ("floor_profile", "bulk_fields", "force_chains", "force_distribution", "strong_forces", "overlay")
#: ``cosserat``: an isotropic micropolar material (continuum-only scenes), E, nu, the coupling
#: modulus mu_c and the characteristic length (CosseratMaterial.from_classical).
MATERIAL_KINDS = ("lattice", "isotropic", "orthotropic", "cosserat")
FLOOR_KINDS = ("rigid", "frictionless", "winkler", "substrate")
#: Networks: a triangular spring lattice, or a packing of disks.
NETWORK_KINDS = ("lattice", "packing")
PACKING_PROTOCOLS = ("deposit", "compress", "hexagonal")
#: The continuum laid over the network: classical elasticity or a Cosserat (micropolar) slab.
CONTINUUM_MODELS = ("classical", "cosserat")

MATERIAL = {
    "kind": F("choice", "lattice", choices=MATERIAL_KINDS),
    "K1": F("float", None, low=0.0),
    "K2": F("float", None, low=0.0, low_open=True),
    "E": F("float", None, low=0.0, low_open=True),
    "nu": F("float", None, low=-1.0, high=0.5, low_open=True, high_open=True),
    "C11": F("float", None),
    "C22": F("float", None),
    "C12": F("float", None),
    "C66": F("float", None),
    "mu_c": F("float", None, low=0.0),
    "length": F("float", None, low=0.0, high=LENGTH_RANGE[1]),
}
#: The parameters of each material kind, and the defaults of those that have one.
MATERIAL_KEYS = {"lattice": ("K1", "K2"), "isotropic": ("E", "nu"),
                 "orthotropic": ("C11", "C22", "C12", "C66"), "cosserat": ("E", "nu", "mu_c", "length")}
MATERIAL_DEFAULTS = {"K1": 1.0, "K2": 1.0}
#: The floor keys that belong to one floor kind only.
FLOOR_KEYS = {"winkler": ("kn", "kt", "scaled"), "substrate": ("depth", "material")}

SCHEMA: dict[str, dict[str, F]] = {
    "scene": {
        "name": F("str", None),
        "description": F("str", ""),
        "models": F("choices", None, required=True, choices=MODELS),
        "outputs": F("choices", None, required=True, choices=OUTPUTS),
    },
    "slab": {
        "width": F("float", None, low=LENGTH_RANGE[0], high=LENGTH_RANGE[1]),
        "height": F("float", None, low=LENGTH_RANGE[0], high=LENGTH_RANGE[1]),
        "walls": F("choice", "roller", choices=("roller", "clamped", "free")),
    },
    "material": MATERIAL,
    "floor": {
        "kind": F("choice", "rigid", choices=FLOOR_KINDS),
        "kn": F("float", None, low=0.0, low_open=True),
        "kt": F("float", None, low=0.0),
        # winkler: kn, kt are the dimensionless kn h / C22, kt h / C66 (the springs follow the slab)
        "scaled": F("bool", False),
        "depth": F("float", None, low=LENGTH_RANGE[0], high=LENGTH_RANGE[1]),
        "material": F("table"),
    },
    "load": {
        "kind": F("choice", "point", choices=("point", "compression", "rest")),
        "strain": F("float", None, low=0.0, high=1.0, low_open=True, high_open=True),
        # 0 only with a top_force (rules)
        "magnitude": F("float", 1.0, low=0.0, high=checks.MAX_FORCE),
        "angle": F("float", 90.0, low=0.0, high=180.0, low_open=True, high_open=True),
        "gravity": F("float", 0.0, low=0.0, high=checks.MAX_FORCE),
        "top_force": F("float", None, low=0.0, high=checks.MAX_FORCE),
        # the point force spread over a width on both sides (diameters d; rules: a lattice, with
        # a continuum one-sided springs), or over a fraction of the slab's height; not both
        "width": F("float", None, low=0.0, high=float(SCHEMA_MAX_COLUMNS)),
        "fraction": F("float", None, low=0.0, high=1.0, low_open=True),
    },
    "micro": {
        "kind": F("choice", "lattice", choices=NETWORK_KINDS),
        "rows": F("int", None, low=2, high=4000),
        "columns": F("int", None, low=3, high=SCHEMA_MAX_COLUMNS),
        "aspect": F("float", None, low=0.1, high=50.0),
        "disorder": F("float", 0.0, low=0.0, high=0.5, high_open=True),
        "disorder_kind": F("choice", "uniform", choices=("uniform", "sign", "gaussian", "radial")),
        "cutoff": F("float", None, low=0.0, high=1.7, low_open=True),
        "layout": F("choice", "symmetric", choices=("symmetric", "staggered")),
        "seed": F("int", 0, low=0, high=2**63 - 1),
        "one_sided": F("bool", False),
        # packings (kind = "packing")
        "protocol": F("choice", "deposit", choices=PACKING_PROTOCOLS),
        "polydispersity": F("float", 0.0, low=0.0, high=1.0, high_open=True),
        "size_distribution": F("choice", "uniform", choices=("uniform", "bidisperse")),
        "size_ratio": F("float", 1.4, low=1.0, high=10.0),
        "friction": F("float", 0.0, low=0.0),
        "wall_friction": F("float", 0.0, low=0.0),
        "kn": F("float", 6000.0, low=0.0, low_open=True),
        "kt": F("float", 3000.0, low=0.0),
        "pressure": F("float", 6.0, low=0.0, low_open=True),
        "increments": F("int", 10, low=1, high=10000),
        "solve_frictionless": F("bool", False),
        # near pairs closer than this (mean diameters) solved as one-sided contacts
        "gaps": F("float", 0.0, low=0.0, high=1.0),
        # a load the quasi-static solve refuses: refused (the default) or handed to the engine
        "on_instability": F("choice", "refuse", choices=("refuse", "engine")),
    },
    "continuum": {
        "method": F("choice", "auto", choices=("auto", "fe", "series")),
        "order": F("order", "auto"),  # 1..6; continuum.solve says which it supports
        "rtol": F("float", None, low=1e-7, high=0.5),
        "resolution": F("float", None, low=0.0, high=100.0, low_open=True),
        "solver": F("choice", "auto", choices=("auto", "pardiso", "splu", "spsolve", "amg")),
        # "cosserat": a frictional packing's Cosserat slab (micro.cosserat_moduli), finite elements
        "model": F("choice", "classical", choices=CONTINUUM_MODELS),
        # the Cosserat slab's rotation on a rigid floor: held (phi = 0) or free
        "floor_rotation": F("choice", "fixed", choices=("fixed", "free")),
        "moduli": F("choice", "lattice", choices=CONTINUUM_MODULI),
        # the one-sided continuum's knobs (micro.one_sided; rules): its mesh, the quadrature of its
        # energy (a degree or "exact") and its spread load's profile (the network's is uniform)
        "mesh": F("choice", "graded", choices=CONTINUUM_MESHES),
        "intorder": F("intorder", None),
        "load_profile": F("choice", None, choices=CONTINUUM_LOAD_PROFILES),
    },
    "compare": {
        "width": F("float", 1.0, low=WIDTH_RANGE[0], high=WIDTH_RANGE[1]),
        "kernel": F("choice", "gaussian", choices=("gaussian", "lucy", "heaviside")),
        "grid": F("ints", [41, 21], low=2, high=2000, length=2),
        "floor_points": F("int", 201, low=3, high=100000),
        # the state laid on the continuum: "total" (weight included) or "response" (the
        # loaded state less the resting state, weightless continuum); default by the
        # network (rules): response for a packing, total for a lattice
        "state": F("choice", None, choices=STATES),
    },
    "study": {
        "mode": F("choice", "grid", choices=("grid", "zip")),
        "seeds": F("seeds", None),
        "sweep": F("table"),
    },
    "crossover": {
        "rows": F("ints", None, low=2, high=4000),
        "threshold": F("float", 0.1, low=0.0, high=1.0, low_open=True, high_open=True),
    },
}

#: Sections that describe how a scene is studied, not what one point computes; they
#: are left out of a point's content hash.
STUDY_SECTIONS = ("study", "crossover")
#: Keys that are labels only (not physics); left out of the content hash too.
LABEL_KEYS = (("scene", "name"), ("scene", "description"))
#: The ``[micro]`` keys of each network kind (``rows``, ``columns``, ``seed`` are shared;
#: ``pressure`` belongs to ``protocol = "compress"`` only).
MICRO_KEYS = {"lattice": ("aspect", "disorder", "disorder_kind", "cutoff", "layout", "one_sided"),
              "packing": ("protocol", "polydispersity", "size_distribution", "size_ratio", "friction",
                          "wall_friction", "kn", "kt", "pressure", "increments", "solve_frictionless", "gaps",
                          "on_instability")}
#: Floors and walls of a packing (micro.solve_packing).
PACKING_FLOORS = ("rigid", "frictionless")
PACKING_WALLS = ("roller", "free")
#: Outputs and the models each one needs.
OUTPUT_NEEDS = {"force_chains": ("micro",), "force_distribution": ("micro",), "strong_forces": ("micro",),
                "overlay": ("continuum", "micro")}
#: Outputs of a compressed network (it has no floor).
COMPRESSION_OUTPUTS = ("force_chains", "force_distribution", "bulk_fields")

DEFAULT_ASPECT = 2.0
DEFAULT_RTOL = 1e-2
DEFAULT_STRAIN = 0.01
#: The largest scene file read (bytes): a scene is a few hundred bytes of TOML, and a path
#: such as /dev/zero must not be read without limit.
MAX_SCENE_BYTES = 1 << 20
