"""Scene files: one physical set-up, described as data in TOML.

A scene says what is being modelled (geometry, springs or material, floor, walls, load,
gravity), with which models (``continuum``, ``micro`` or both), which outputs are wanted
and how accurately.  It is read with :mod:`tomllib` and validated strictly against the
schema below: an unknown key (a typo: the closest valid key is suggested), a wrong type,
a value out of range or a missing required value raises :class:`SceneError` naming the
file, the key path and what is allowed.  A scene is data only: nothing in it is executed,
evaluated, imported or unpickled.

Reference (every section is optional unless marked; defaults in brackets)::

    [scene]
    name = "isotropic-rigid"             # free text [file stem]
    description = "..."                  # free text [""]
    models  = ["continuum", "micro"]     # subset of continuum, micro            (required)
    outputs = ["floor_profile"]          # subset of floor_profile, bulk_fields,
                                         # force_chains, force_distribution, overlay (required)

    [slab]                               # continuum geometry; only for continuum-only scenes
    width = 40.0                         # L > 0 (required without micro)
    height = 20.0                        # h > 0 (required without micro)
    walls = "roller"                     # roller | clamped | free ["roller"]

    [material]                           # kind = lattice | isotropic | orthotropic ["lattice"]
    kind = "lattice"
    K1 = 1.0                             # lattice: horizontal springs >= 0 [1.0]
    K2 = 1.0                             # lattice: oblique springs > 0 [1.0]
    # isotropic: E > 0, nu in (-1, 0.5);  orthotropic: C11, C22, C12, C66

    [floor]                              # kind = rigid | frictionless | winkler | substrate ["rigid"]
    kind = "winkler"
    kn = 10.0                            # winkler: normal stiffness > 0 (required)
    kt = 0.0                             # winkler: tangential stiffness >= 0 [0.0]
    depth = 5.0                          # substrate: layer depth > 0 (required)
    [floor.material]                     # substrate: same keys as [material], not lattice

    [load]
    kind = "point"                       # point: force at the top centre | compression: isotropic
                                         # compression of the network's boundary (micro only,
                                         # no floor; outputs force_chains, force_distribution,
                                         # bulk_fields) ["point"]
    strain = 0.01                        # compression: strain in (0, 1) [0.01]
    magnitude = 1.0                      # > 0 [1.0]
    angle = 90.0                         # degrees from horizontal in (0, 180) [90.0]
    gravity = 0.0                        # weight per unit area, >= 0 [0.0]; on a lattice each
                                         # particle weighs gravity * sqrt(3)/2 and the equivalent
                                         # continuum slab carries the same total weight

    [micro]                              # the spring network (models include micro)
    rows = 16                            # integer >= 2 (required with micro)
    columns = 33                         # integer >= 3 [from aspect]
    aspect = 2.0                         # width/height used when columns is not given [2.0]
    disorder = 0.0                       # positional disorder amplitude (units of d) in [0, 0.5) [0.0]
    disorder_kind = "uniform"            # uniform | sign | gaussian | radial ["uniform"]
    cutoff = 1.02                        # bond cutoff distance in (0, 1.7] [none: lattice bonds]
    layout = "symmetric"                 # symmetric | staggered row layout ["symmetric"]
    seed = 0                             # integer >= 0 [0]
    one_sided = false                    # springs carry no tension [false]

    [continuum]
    method = "auto"                      # fe (finite elements) | series (semi-analytical) |
                                         # auto: series for roller walls, else fe ["auto"]
    order = "auto"                       # element order 1..4 | "auto" ["auto": least work for rtol]
    rtol = 0.01                          # accuracy target of the floor stress in [1e-7, 0.5]
                                         # [0.01 unless resolution is given]
    resolution = 1.0                     # mesh fineness > 0: fixed mesh without rtol,
                                         # starting mesh with it [none]
    solver = "auto"                      # auto | pardiso | splu | spsolve | amg ["auto"]

    [compare]
    width = 1.0                          # coarse-graining width w > 0 [1.0]
    kernel = "gaussian"                  # gaussian | lucy | heaviside ["gaussian"]
    grid = [41, 21]                      # bulk-field grid points [nx, nz], each >= 2 [[41, 21]]
    floor_points = 201                   # points of the continuum floor profile >= 3 [201]

    [study]                              # used by `slab sweep` (the command line may add more)
    mode = "grid"                        # grid (all combinations) | zip (element-wise) ["grid"]
    seeds = 4                            # ensemble: each point for micro.seed = 0..3, or a list [none]
    [study.sweep]
    "micro.rows" = [8, 12, 16]           # any scene key path = list of values

    [crossover]                          # used by `slab crossover`
    rows = [4, 6, 8, 12, 16]             # system sizes (integers >= 2)
    threshold = 0.1                      # relative difference that counts as "continuum" (0, 1) [0.1]
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from core import checks

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]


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


# ----------------------------------------------------------------------------- schema
@dataclass(frozen=True)
class F:
    """One key of the schema."""

    kind: str  # float, int, bool, str, choice, choices, floats, ints, order, seeds, any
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
            return '1, 2, 3, 4 or "auto"'
        if self.kind == "seeds":
            return "an integer >= 1 (ensemble size) or a list of integers >= 0"
        base = {"float": "a number", "int": "an integer", "floats": "a list of numbers",
                "ints": "a list of integers"}[self.kind]
        rng = _range_text(self.low, self.high, self.low_open, self.high_open)
        if self.length:
            base += f" of length {self.length}"
        return f"{base} {rng}".strip()


def _range_text(low, high, low_open, high_open) -> str:
    return checks.range_text(low, high, low_open, high_open, fmt="g", unbounded="")


MODELS = ("continuum", "micro")
OUTPUTS = ("floor_profile", "bulk_fields", "force_chains", "force_distribution", "overlay")
MATERIAL_KINDS = ("lattice", "isotropic", "orthotropic")
FLOOR_KINDS = ("rigid", "frictionless", "winkler", "substrate")

_MATERIAL = {
    "kind": F("choice", "lattice", choices=MATERIAL_KINDS),
    "K1": F("float", None, low=0.0),
    "K2": F("float", None, low=0.0, low_open=True),
    "E": F("float", None, low=0.0, low_open=True),
    "nu": F("float", None, low=-1.0, high=0.5, low_open=True, high_open=True),
    "C11": F("float", None),
    "C22": F("float", None),
    "C12": F("float", None),
    "C66": F("float", None),
}
_MATERIAL_KEYS = {"lattice": ("K1", "K2"), "isotropic": ("E", "nu"),
                  "orthotropic": ("C11", "C22", "C12", "C66")}
_MATERIAL_DEFAULTS = {"K1": 1.0, "K2": 1.0}

SCHEMA: dict[str, dict[str, F]] = {
    "scene": {
        "name": F("str", None),
        "description": F("str", ""),
        "models": F("choices", None, required=True, choices=MODELS),
        "outputs": F("choices", None, required=True, choices=OUTPUTS),
    },
    "slab": {
        "width": F("float", None, low=0.0, low_open=True),
        "height": F("float", None, low=0.0, low_open=True),
        "walls": F("choice", "roller", choices=("roller", "clamped", "free")),
    },
    "material": _MATERIAL,
    "floor": {
        "kind": F("choice", "rigid", choices=FLOOR_KINDS),
        "kn": F("float", None, low=0.0, low_open=True),
        "kt": F("float", None, low=0.0),
        "depth": F("float", None, low=0.0, low_open=True),
        "material": F("table"),
    },
    "load": {
        "kind": F("choice", "point", choices=("point", "compression")),
        "strain": F("float", None, low=0.0, high=1.0, low_open=True, high_open=True),
        "magnitude": F("float", 1.0, low=0.0, low_open=True),
        "angle": F("float", 90.0, low=0.0, high=180.0, low_open=True, high_open=True),
        "gravity": F("float", 0.0, low=0.0),
    },
    "micro": {
        "rows": F("int", None, low=2, high=4000),
        "columns": F("int", None, low=3, high=20000),
        "aspect": F("float", None, low=0.1, high=50.0),
        "disorder": F("float", 0.0, low=0.0, high=0.5, high_open=True),
        "disorder_kind": F("choice", "uniform", choices=("uniform", "sign", "gaussian", "radial")),
        "cutoff": F("float", None, low=0.0, high=1.7, low_open=True),
        "layout": F("choice", "symmetric", choices=("symmetric", "staggered")),
        "seed": F("int", 0, low=0, high=2**63 - 1),
        "one_sided": F("bool", False),
    },
    "continuum": {
        "method": F("choice", "auto", choices=("auto", "fe", "series")),
        "order": F("order", "auto"),  # 1..4; continuum.solve says which it supports
        "rtol": F("float", None, low=1e-7, high=0.5),
        "resolution": F("float", None, low=0.0, high=100.0, low_open=True),
        "solver": F("choice", "auto", choices=("auto", "pardiso", "splu", "spsolve", "amg")),
    },
    "compare": {
        "width": F("float", 1.0, low=0.0, low_open=True),
        "kernel": F("choice", "gaussian", choices=("gaussian", "lucy", "heaviside")),
        "grid": F("ints", [41, 21], low=2, high=2000, length=2),
        "floor_points": F("int", 201, low=3, high=100000),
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

DEFAULT_ASPECT = 2.0
DEFAULT_RTOL = 1e-2
ROW_SPACING = math.sqrt(3.0) / 2.0


# ----------------------------------------------------------------------------- the scene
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

    def build(self):
        """The :class:`continuum.Material`."""
        from continuum.material import Material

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
    depth: Optional[float] = None
    material: Optional[MaterialSpec] = None

    def build(self):
        """The :class:`continuum.Floor`."""
        from continuum.floor import Floor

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

    def build(self):
        from continuum.load import PointForce

        return PointForce(self.magnitude, self.angle)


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


@dataclass(frozen=True)
class ContinuumSpec:
    method: str = "auto"
    order: Any = "auto"
    rtol: Optional[float] = None
    resolution: Optional[float] = None
    solver: str = "auto"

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


@dataclass(frozen=True)
class StudySpec:
    mode: str = "grid"
    seeds: Optional[tuple] = None
    sweep: tuple = ()  # ((path, (values...)), ...)


@dataclass(frozen=True)
class CrossoverSpec:
    rows: Optional[tuple] = None
    threshold: float = 0.1


@dataclass(frozen=True)
class Scene:
    """A validated scene.  Build with :func:`load`, :func:`loads` or :func:`from_dict`.

    ``data`` is the normalised content (every default filled in, lists as lists): the
    form that is hashed, overridden and written back.
    """

    name: str
    description: str
    models: tuple
    outputs: tuple
    slab: SlabSpec
    material: MaterialSpec
    floor: FloorSpec
    load: LoadSpec
    micro: Optional[MicroSpec]
    continuum: ContinuumSpec
    compare: CompareSpec
    study: StudySpec
    crossover: CrossoverSpec
    data: dict = field(repr=False, compare=False, hash=False)
    source: str = field(default="<scene>", compare=False)

    # -- identity --------------------------------------------------------------------
    def physics(self) -> dict:
        """The normalised content that determines one point's results (no study or
        crossover sections, no labels)."""
        d = copy.deepcopy(self.data)
        for s in STUDY_SECTIONS:
            d.pop(s, None)
        for sec, key in LABEL_KEYS:
            d.get(sec, {}).pop(key, None)
        return d

    def canonical_json(self) -> str:
        return canonical_json(self.physics())

    def content_hash(self) -> str:
        """sha256 (hex) of :meth:`canonical_json`."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()

    # -- derived ---------------------------------------------------------------------
    def get(self, path: str):
        """Value at a dotted key path (``"micro.rows"``) in the normalised content."""
        node = self.data
        for part in path.split("."):
            if not isinstance(node, dict) or part not in node:
                raise KeyError(path)
            node = node[part]
        return node

    def with_values(self, values: dict, origin: str | None = None) -> "Scene":
        """A new, re-validated scene with ``{dotted.path: value}`` replaced: one study
        point, so the ``study`` and ``crossover`` sections are dropped."""
        d = {k: copy.deepcopy(v) for k, v in self.data.items() if k not in STUDY_SECTIONS}
        for path, value in values.items():
            set_path(d, path, value, source=origin or self.source)
        return from_dict(d, source=origin or self.source)

    def describe(self) -> str:
        return f"{self.name}: models {', '.join(self.models)}; outputs {', '.join(self.outputs)}"


def canonical_json(obj) -> str:
    """Deterministic JSON: sorted keys, no whitespace, floats as repr."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def diff(a: dict, b: dict, prefix: str = "") -> list[str]:
    """Key paths where two nested dicts differ, as ``"path: a -> b"`` lines."""
    out = []
    for k in sorted(set(a) | set(b)):
        p = f"{prefix}{k}"
        if k not in a:
            out.append(f"{p}: (absent) -> {b[k]!r}")
        elif k not in b:
            out.append(f"{p}: {a[k]!r} -> (absent)")
        elif isinstance(a[k], dict) and isinstance(b[k], dict):
            out.extend(diff(a[k], b[k], p + "."))
        elif a[k] != b[k]:
            out.append(f"{p}: {a[k]!r} -> {b[k]!r}")
    return out


# ----------------------------------------------------------------------------- reading
def load(path) -> Scene:
    """Read and validate a scene file."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SceneError(path, "", "no such scene file") from None
    except OSError as exc:
        raise SceneError(path, "", f"cannot be read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SceneError(path, "", "is not UTF-8 text (a scene is a TOML file)") from None
    return loads(text, source=str(path), default_name=path.stem)


def loads(text: str, source: str = "<scene>", default_name: str = "scene") -> Scene:
    """Validate a scene given as TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(source, "", f"not valid TOML: {exc}") from None
    data.setdefault("scene", {})
    if isinstance(data["scene"], dict):
        data["scene"].setdefault("name", default_name)
    return from_dict(data, source=source)


def from_dict(data: dict, source: str = "<scene>") -> Scene:
    """Validate a nested dict (as parsed from TOML)."""
    v = _Validator(source)
    norm = v.document(data)
    return _build(norm, source)


def set_path(d: dict, path: str, value, source="<scene>"):
    """Set ``d[a][b] = value`` for ``path = "a.b"``; unknown keys are refused with a
    suggestion."""
    parts = path.split(".")
    if not path or any(not p for p in parts):
        raise SceneError(source, path, "not a key path", "section.key, e.g. micro.rows")
    if parts[0] not in SCHEMA:
        raise SceneError(source, path, f"unknown section {parts[0]!r}{_suggest(parts[0], SCHEMA)}",
                         ", ".join(SCHEMA))
    if parts[0] in STUDY_SECTIONS:
        raise SceneError(source, path, "a study setting cannot itself be swept")
    schema = SCHEMA[parts[0]]
    node = d.setdefault(parts[0], {})
    if len(parts) == 3 and parts[:2] == ["floor", "material"]:
        schema = _MATERIAL
        node = node.setdefault("material", {})
        key = parts[2]
    elif len(parts) == 2:
        key = parts[1]
    else:
        raise SceneError(source, path, "not a key path", "section.key, e.g. micro.rows")
    if key not in schema or schema[key].kind == "table":
        keys = [k for k, f in schema.items() if f.kind != "table"]
        raise SceneError(source, path, f"unknown key{_suggest(key, keys, '.'.join(parts[:-1]) + '.')}",
                         ", ".join(f"{'.'.join(parts[:-1])}.{k}" for k in keys))
    if parts[0] == "micro" and key in ("columns", "aspect"):
        node.pop("aspect" if key == "columns" else "columns", None)
    node[key] = value


def check_sweep(base: dict, sweep: dict, source, prefix: str = "") -> dict:
    """Validate ``{dotted.path: [values]}`` against a raw scene dict: every value must
    give a valid scene.  Returns the sweep with lists of validated values."""
    out = {}
    for path, values in sweep.items():
        key = f"{prefix}{path}"
        if not isinstance(values, (list, tuple)):
            values = [values]
        if len(values) == 0:
            raise SceneError(source, key, "has no values", "a non-empty list of values")
        checked = []
        for i, val in enumerate(values):
            probe = copy.deepcopy(base)
            try:
                set_path(probe, path, val, source=source)
            except SceneError as exc:
                raise SceneError(source, key, exc.message, exc.allowed) from None
            try:
                norm = _Validator(source).document(probe)
            except SceneError as exc:
                msg = exc.message if exc.key == path else (
                    f"value {val!r}: {exc.key}: {exc.message}" if exc.key else f"value {val!r}: {exc.message}")
                raise SceneError(source, f"{key}[{i}]", msg, exc.allowed) from None
            sec, *rest = path.split(".")
            node = norm[sec]
            for r in rest:
                node = node[r]
            checked.append(node)
        if len(set(map(repr, checked))) != len(checked):
            raise SceneError(source, key, "lists a value twice", "distinct values")
        out[path] = checked
    return out


def _suggest(key, candidates, prefix="") -> str:
    close = difflib.get_close_matches(str(key), list(candidates), n=1, cutoff=0.6)
    if not close:
        close = [c for c in candidates if c.lower() == str(key).lower()]
    return f" (did you mean {prefix + close[0]!r}?)" if close else ""


class _Validator:
    def __init__(self, source):
        self.source = source

    def err(self, key, message, allowed=None):
        raise SceneError(self.source, key, message, allowed)

    # -- values ----------------------------------------------------------------------
    def value(self, key: str, f: F, v):
        k = f.kind
        if k == "float":
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                self.err(key, f"must be a number, got {_tname(v)} {v!r}", f.allowed())
            v = float(v)
            if not math.isfinite(v):
                self.err(key, f"must be finite, got {v!r}", f.allowed())
            self.range(key, f, v)
            return v
        if k == "int":
            if isinstance(v, float) and v.is_integer() and abs(v) < 2**53:
                v = int(v)
            if isinstance(v, bool) or not isinstance(v, int):
                self.err(key, f"must be an integer, got {_tname(v)} {v!r}", f.allowed())
            self.range(key, f, v)
            return v
        if k == "bool":
            if not isinstance(v, bool):
                self.err(key, f"must be true or false, got {_tname(v)} {v!r}", f.allowed())
            return v
        if k == "str":
            if not isinstance(v, str):
                self.err(key, f"must be a string, got {_tname(v)} {v!r}", f.allowed())
            return v
        if k == "choice":
            if not isinstance(v, str) or v not in f.choices:
                hint = _suggest(v, f.choices) if isinstance(v, str) else ""
                self.err(key, f"{v!r} is not allowed{hint}", f.allowed())
            return v
        if k == "choices":
            if isinstance(v, str):
                v = [v]
            if not isinstance(v, list) or not v:
                self.err(key, f"must be a non-empty list, got {_tname(v)} {v!r}", f.allowed())
            out = []
            for i, item in enumerate(v):
                if not isinstance(item, str) or item not in f.choices:
                    hint = _suggest(item, f.choices) if isinstance(item, str) else ""
                    self.err(f"{key}[{i}]", f"{item!r} is not allowed{hint}", f.allowed())
                if item in out:
                    self.err(f"{key}[{i}]", f"{item!r} is listed twice")
                out.append(item)
            return [c for c in f.choices if c in out]  # canonical order
        if k in ("floats", "ints"):
            if not isinstance(v, list) or not v:
                self.err(key, f"must be a non-empty list, got {_tname(v)} {v!r}", f.allowed())
            if f.length and len(v) != f.length:
                self.err(key, f"must have {f.length} entries, got {len(v)}", f.allowed())
            one = F("float" if k == "floats" else "int", low=f.low, high=f.high,
                    low_open=f.low_open, high_open=f.high_open)
            return [self.value(f"{key}[{i}]", one, item) for i, item in enumerate(v)]
        if k == "order":
            if v == "auto":
                return v
            if isinstance(v, bool) or not isinstance(v, int) or v not in (1, 2, 3, 4):
                self.err(key, f"{v!r} is not allowed", f.allowed())
            return v
        if k == "seeds":
            if isinstance(v, bool):
                self.err(key, f"must be an integer or a list, got {v!r}", f.allowed())
            if isinstance(v, int):
                if v < 1:
                    self.err(key, f"an ensemble needs at least 1 seed, got {v}", f.allowed())
                return list(range(v))
            if isinstance(v, list) and v:
                one = F("int", low=0, high=2**63 - 1)
                vals = [self.value(f"{key}[{i}]", one, s) for i, s in enumerate(v)]
                if len(set(vals)) != len(vals):
                    self.err(key, "lists a seed twice", f.allowed())
                return vals
            self.err(key, f"must be an integer or a non-empty list, got {_tname(v)} {v!r}", f.allowed())
        raise AssertionError(k)  # pragma: no cover

    def range(self, key, f: F, v):
        bad = (f.low is not None and (v < f.low or (f.low_open and v == f.low))) or (
            f.high is not None and (v > f.high or (f.high_open and v == f.high)))
        if bad:
            self.err(key, f"{v!r} is out of range", f.allowed())

    # -- tables ----------------------------------------------------------------------
    def table(self, prefix: str, schema: dict, raw) -> dict:
        if not isinstance(raw, dict):
            self.err(prefix, f"must be a table ([{prefix}]), got {_tname(raw)}")
        for key in raw:
            if key not in schema:
                keys = list(schema)
                self.err(f"{prefix}.{key}", f"unknown key{_suggest(key, keys, prefix + '.')}",
                         ", ".join(f"{prefix}.{k}" for k in keys))
        out = {}
        for key, f in schema.items():
            if f.kind == "table":
                continue
            if key in raw:
                out[key] = self.value(f"{prefix}.{key}", f, raw[key])
            elif f.required:
                self.err(f"{prefix}.{key}", "is required", f.allowed())
            else:
                out[key] = copy.deepcopy(f.default)
        return out

    def material(self, prefix, raw) -> dict:
        m = self.table(prefix, _MATERIAL, raw)
        kind = m["kind"]
        for k, ks in _MATERIAL_KEYS.items():
            if k == kind:
                continue
            for key in ks:
                if key in raw and not (key in _MATERIAL_KEYS[kind]):
                    self.err(f"{prefix}.{key}", f"is not a parameter of kind = {kind!r}",
                             ", ".join(f"{prefix}.{x}" for x in _MATERIAL_KEYS[kind]))
        out = {"kind": kind}
        for key in _MATERIAL_KEYS[kind]:
            val = m[key]
            if val is None:
                val = _MATERIAL_DEFAULTS.get(key)
            if val is None:
                self.err(f"{prefix}.{key}", f"is required for kind = {kind!r}",
                         _MATERIAL[key].allowed() or "a number")
            out[key] = val
        return out

    def document(self, data: dict) -> dict:
        if not isinstance(data, dict):
            self.err("", "a scene must be a TOML document of tables")
        for sec, val in data.items():
            if sec not in SCHEMA:
                self.err(sec, f"unknown section{_suggest(sec, SCHEMA)}", ", ".join(f"[{s}]" for s in SCHEMA))
        if "scene" not in data:
            self.err("scene", "the [scene] table is required (models, outputs)")
        n: dict[str, Any] = {}
        n["scene"] = self.table("scene", SCHEMA["scene"], data["scene"])
        if n["scene"]["name"] is None:
            n["scene"]["name"] = "scene"
        models, outputs = n["scene"]["models"], n["scene"]["outputs"]
        micro = "micro" in models

        # material
        n["material"] = self.material("material", data.get("material", {}))
        if micro and n["material"]["kind"] != "lattice":
            self.err("material.kind", f"a spring network needs kind = 'lattice', got {n['material']['kind']!r}",
                     "lattice (when scene.models includes micro)")

        # floor
        fraw = data.get("floor", {})
        fl = self.table("floor", SCHEMA["floor"], fraw)
        kind = fl["kind"]
        per_kind = {"winkler": ("kn", "kt"), "substrate": ("depth", "material")}
        for key in ("kn", "kt", "depth", "material"):
            if key in fraw and key not in per_kind.get(kind, ()):
                owner = "winkler" if key in ("kn", "kt") else "substrate"
                self.err(f"floor.{key}", f"is only used with kind = {owner!r}, not {kind!r}")
        floor = {"kind": kind}
        if kind == "winkler":
            if fl["kn"] is None:
                self.err("floor.kn", "is required for kind = 'winkler'", SCHEMA["floor"]["kn"].allowed())
            floor["kn"] = fl["kn"]
            floor["kt"] = 0.0 if fl["kt"] is None else fl["kt"]
        elif kind == "substrate":
            if fl["depth"] is None:
                self.err("floor.depth", "is required for kind = 'substrate'", SCHEMA["floor"]["depth"].allowed())
            if "material" not in fraw:
                self.err("floor.material", "is required for kind = 'substrate' ([floor.material] table)")
            floor["depth"] = fl["depth"]
            floor["material"] = self.material("floor.material", fraw["material"])
        n["floor"] = floor

        # slab geometry
        sraw = data.get("slab", {})
        sl = self.table("slab", SCHEMA["slab"], sraw)
        if micro:
            for key in ("width", "height"):
                if key in sraw:
                    self.err(f"slab.{key}", "is set by the network when scene.models includes micro "
                             "(use micro.rows, micro.columns or micro.aspect)")
            sl = {"walls": sl["walls"]}
        else:
            for key in ("width", "height"):
                if sl[key] is None:
                    self.err(f"slab.{key}", "is required for a continuum-only scene",
                             SCHEMA["slab"][key].allowed())
        n["slab"] = sl

        lraw = data.get("load", {})
        n["load"] = ld = self.table("load", SCHEMA["load"], lraw)
        if ld["kind"] == "compression":
            for key in ("magnitude", "angle", "gravity"):
                if isinstance(lraw, dict) and key in lraw:
                    self.err(f"load.{key}", "is only used with load.kind = 'point'")
            if models != ["micro"]:
                self.err("load.kind", "a compression load is applied to a network only: scene.models = ['micro']")
            bad = [o for o in outputs if o not in ("force_chains", "force_distribution", "bulk_fields")]
            if bad:
                self.err("scene.outputs", f"{bad[0]!r} needs a floor, and a compressed network has none",
                         "force_chains, force_distribution, bulk_fields (with load.kind = 'compression')")
            ld["strain"] = 0.01 if ld["strain"] is None else ld["strain"]
            for key in ("magnitude", "angle", "gravity"):
                ld.pop(key)
        elif ld["strain"] is not None:
            self.err("load.strain", "is only used with load.kind = 'compression'")

        # micro
        if micro:
            mraw = data.get("micro", {})
            mi = self.table("micro", SCHEMA["micro"], mraw)
            if mi["rows"] is None:
                self.err("micro.rows", "is required when scene.models includes micro",
                         SCHEMA["micro"]["rows"].allowed())
            if mi["one_sided"] and n["load"]["kind"] == "compression":
                self.err("micro.one_sided", "a compression is solved with two-sided springs only",
                         "false (with load.kind = 'compression')")
            if mi["columns"] is not None and mi["aspect"] is not None:
                self.err("micro.aspect", "give micro.columns or micro.aspect, not both")
            if mi["columns"] is None:
                mi["aspect"] = DEFAULT_ASPECT if mi["aspect"] is None else mi["aspect"]
            else:
                mi.pop("aspect")
            n["micro"] = mi
        else:
            if "micro" in data:
                self.err("micro", "is only used when scene.models includes 'micro'")
            n["micro"] = None

        if "continuum" in models:
            n["continuum"] = self.table("continuum", SCHEMA["continuum"], data.get("continuum", {}))
        elif "continuum" in data:
            self.err("continuum", "is only used when scene.models includes 'continuum'")
        else:
            n["continuum"] = None
        n["compare"] = self.table("compare", SCHEMA["compare"], data.get("compare", {}))

        if micro and kind == "substrate":
            self.err("floor.kind", "a spring network rests on a rigid, frictionless or winkler floor, not a substrate",
                     "rigid | frictionless | winkler (when scene.models includes micro)")

        # outputs vs models
        needs = {"force_chains": ("micro",), "force_distribution": ("micro",),
                 "overlay": ("continuum", "micro")}
        for out in outputs:
            for m in needs.get(out, ()):
                if m not in models:
                    self.err("scene.outputs", f"{out!r} needs model {m!r} in scene.models",
                             f"outputs for models {models}: " + ", ".join(
                                 o for o in OUTPUTS if all(x in models for x in needs.get(o, ()))))

        # physical consistency, checked by the real constructors
        if "continuum" in models:
            self.check_build("material", lambda: MaterialSpec(**n["material"]).build())
            if kind == "substrate":
                self.check_build("floor.material", lambda: MaterialSpec(**n["floor"]["material"]).build())

        # study
        straw = data.get("study", {})
        st = self.table("study", SCHEMA["study"], straw)
        sweep = {}
        if "sweep" in straw:
            if not isinstance(straw["sweep"], dict):
                self.err("study.sweep", "must be a table of key path = [values]")
            base = {k: v for k, v in data.items() if k not in STUDY_SECTIONS}
            sweep = check_sweep(base, _flatten(straw["sweep"]), self.source, prefix="study.sweep.")
        st["sweep"] = sweep
        if st["mode"] == "zip" and len({len(v) for v in sweep.values()}) > 1:
            self.err("study.sweep", "mode = 'zip' needs lists of equal length",
                     ", ".join(f"{k}: {len(v)}" for k, v in sweep.items()))
        if st["seeds"] is not None and not micro:
            self.err("study.seeds", "a seed ensemble needs scene.models to include 'micro'")
        n["study"] = st
        n["crossover"] = self.table("crossover", SCHEMA["crossover"], data.get("crossover", {}))
        if n["crossover"]["rows"] is not None and not micro:
            self.err("crossover", "a crossover study needs scene.models to include 'micro'")
        return n

    def check_build(self, key, fn):
        import warnings

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                fn()
        except ValueError as exc:
            self.err(key, str(exc))


def _flatten(d: dict, prefix="") -> dict:
    out = {}
    for k, v in d.items():
        p = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, p + "."))
        else:
            out[p] = v
    return out


def _tname(v) -> str:
    return {bool: "boolean", int: "integer", float: "number", str: "string", list: "list",
            dict: "table"}.get(type(v), type(v).__name__)


def columns_for(rows: int, aspect: float) -> int:
    """An odd number of columns (so that one particle sits on the centre line) giving
    width/height close to ``aspect`` for ``rows`` rows of spacing sqrt(3)/2."""
    height = (rows - 1) * ROW_SPACING + 1.0
    c = max(3, int(round(aspect * height)))
    return c if c % 2 == 1 else c + 1


def _build(n: dict, source: str) -> Scene:
    def mat(d):
        return MaterialSpec(**d)

    fl = dict(n["floor"])
    if "material" in fl:
        fl["material"] = mat(fl["material"])
    st = n["study"]
    sweep = tuple((k, tuple(v)) for k, v in st["sweep"].items())
    seeds = None if st["seeds"] is None else tuple(st["seeds"])
    cr = n["crossover"]
    return Scene(
        name=n["scene"]["name"],
        description=n["scene"]["description"],
        models=tuple(n["scene"]["models"]),
        outputs=tuple(n["scene"]["outputs"]),
        slab=SlabSpec(**n["slab"]),
        material=mat(n["material"]),
        floor=FloorSpec(**fl),
        load=LoadSpec(**n["load"]),
        micro=None if n["micro"] is None else _micro(n["micro"]),
        continuum=ContinuumSpec(**(n["continuum"] or {})),
        compare=CompareSpec(**{**n["compare"], "grid": tuple(n["compare"]["grid"])}),
        study=StudySpec(mode=st["mode"], seeds=seeds, sweep=sweep),
        crossover=CrossoverSpec(rows=None if cr["rows"] is None else tuple(cr["rows"]),
                                threshold=cr["threshold"]),
        data=_json_clean(n),
        source=source,
    )


def _micro(mi: dict) -> MicroSpec:
    mi = dict(mi)
    if mi.get("columns") is None:
        mi["columns"] = columns_for(mi["rows"], mi["aspect"])
    return MicroSpec(**mi)


def _json_clean(n: dict) -> dict:
    """Drop None values so the normalised content round-trips through JSON and TOML."""
    if isinstance(n, dict):
        return {k: _json_clean(v) for k, v in n.items() if v is not None}
    if isinstance(n, list):
        return [_json_clean(v) for v in n]
    return n


def bundled_scenes_dir() -> Path:
    """The bundled scenes: ``slab/scenes`` (package data; the project's top-level
    ``scenes/`` links to it)."""
    return Path(__file__).resolve().parent / "scenes"


def default_scene_path() -> Path:
    return bundled_scenes_dir() / "isotropic_rigid.toml"


def dumps(scene_or_data) -> str:
    """TOML text of a scene's normalised content (a tiny writer: tables of scalars and
    lists, which is all a scene holds)."""
    data = scene_or_data.data if isinstance(scene_or_data, Scene) else scene_or_data
    lines: list[str] = []

    def emit(prefix, table):
        scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in table.items() if isinstance(v, dict)}
        if prefix and (scalars or not subs):
            lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
        if scalars:
            lines.append("")
        for k, v in subs.items():
            emit(f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k), v)

    emit("", data)
    return "\n".join(lines)


def _toml_key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v))
