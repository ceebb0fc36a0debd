"""Building a scene: from the normalised content to the :class:`Scene` and its sections.

:func:`from_dict` runs the checks (:func:`slab.scene.rules.normalise`) and builds the
frozen :class:`Scene`; its sections (:mod:`slab.scene.specs`) build the model objects.  A
scene's identity is its normalised physics content: :meth:`Scene.content_hash` is the
sha256 of its canonical JSON, which leaves out labels and study settings.
"""

from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass, field
from typing import Optional

import micro

from .rules import normalise
from .schema import LABEL_KEYS, STUDY_SECTIONS
from .specs import (CompareSpec, ContinuumSpec, CrossoverSpec, FloorSpec, LoadSpec, MaterialSpec, MicroSpec,
                    SlabSpec, StudySpec)
from .validate import set_path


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
    material: Optional[MaterialSpec]  # None for a packing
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


def from_dict(data: dict, source: str = "<scene>") -> Scene:
    """Validate a nested dict (as parsed from TOML) and build the scene."""
    return _build(normalise(data, source), source)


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


def columns_for(rows: int, aspect: float) -> int:
    """Odd columns whose equivalent slab has ``L/h`` closest to ``aspect``: the one rule,
    :func:`micro.columns_for` (the same network as ``slab crossover`` and
    :func:`compare.crossover.run` build)."""
    return micro.columns_for(rows, aspect)


def _build(n: dict, source: str) -> Scene:
    fl = dict(n["floor"])
    if "material" in fl:
        fl["material"] = MaterialSpec(**fl["material"])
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
        material=None if n["material"] is None else MaterialSpec(**n["material"]),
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
    if mi.get("kind") != "packing" and mi.get("columns") is None:
        mi["columns"] = columns_for(mi["rows"], mi["aspect"])
    return MicroSpec(**mi)


def _json_clean(n):
    """Drop None values so the normalised content round-trips through JSON and TOML."""
    if isinstance(n, dict):
        return {k: _json_clean(v) for k, v in n.items() if v is not None}
    if isinstance(n, list):
        return [_json_clean(v) for v in n]
    return n
