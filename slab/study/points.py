"""The points of a study: parameter values from the command line, and the sweep (grid or
zip) and seed-ensemble expansion of a base scene into :class:`Point` objects."""

from __future__ import annotations

import hashlib
import itertools
import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..scene import STUDY_SECTIONS, Scene, SceneError, canonical_json, check_sweep
from .errors import StudyError


@dataclass(frozen=True)
class Point:
    """One study point: the override values and the resulting scene."""

    values: dict
    scene: Scene = field(compare=False)

    @property
    def id(self) -> str:
        """Stable id from the override values (not from the base scene, so that a base
        scene that changed is caught as a provenance mismatch, not as a new point)."""
        return hashlib.sha256(canonical_json(self.values).encode()).hexdigest()[:16]

    @property
    def filename(self) -> str:
        return f"p-{self.id}.nc"

    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.values.items()) or "(base scene)"


#: Most points of one study (the sweep's combinations, seeds included), checked before they are listed.
MAX_POINTS = 100_000

def parse_values(text: str, name: str = "--param") -> list:
    """Parse the VALUES of ``--param NAME=VALUES``.

    ``a,b,c`` (a list; numbers, true/false or words), ``start:stop:num`` (``num`` evenly
    spaced numbers, ends included) or ``start:stop:num:log`` (geometric spacing).
    """
    if not isinstance(text, str):
        raise StudyError(f"{name}: the values are text (v1,v2,... or start:stop:num), got {type(text).__name__}")
    text = text.strip()
    if not text:
        raise StudyError(f"{name}: a sweep needs at least one value (NAME=v1,v2,... or NAME=start:stop:num)")
    if ":" in text and "," not in text:
        parts = text.split(":")
        if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] != "log"):
            raise StudyError(f"{name}: a range is start:stop:num or start:stop:num:log, got {text!r}")
        try:
            a, b = float(parts[0]), float(parts[1])
            n = int(parts[2])
        except ValueError:
            raise StudyError(f"{name}: a range is start:stop:num (numbers), got {text!r}") from None
        if not 1 <= n <= MAX_POINTS:
            raise StudyError(f"{name}: a range needs num in [1, {MAX_POINTS}], got {n}")
        if len(parts) == 4:
            if a <= 0 or b <= 0:
                raise StudyError(f"{name}: a log range needs start, stop > 0, got {text!r}")
            vals = np.geomspace(a, b, n)
        else:
            vals = np.linspace(a, b, n)
        ints = all(float(p).is_integer() for p in parts[:2]) and "." not in parts[0] + parts[1] and len(parts) == 3
        out = [float(v) for v in vals]
        if ints and all(v.is_integer() for v in out):
            return [int(v) for v in out]
        return out
    items = [t.strip() for t in text.split(",")]
    if any(t == "" for t in items):
        raise StudyError(f"{name}: empty value in {text!r}")
    return [_scalar(t) for t in items]


def _scalar(t: str):
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t.strip("'\"")


def parse_params(params: list[str]) -> dict:
    """``["micro.rows=4,8", "material.K1=0.1:1:3"]`` -> ``{path: [values]}``."""
    out = {}
    for p in params or []:
        if "=" not in p:
            raise StudyError(f"--param {p!r}: expected NAME=VALUES, e.g. micro.rows=4,8,16")
        name, vals = p.split("=", 1)
        name = name.strip()
        if not name:
            raise StudyError(f"--param {p!r}: the parameter name is empty")
        out[name] = parse_values(vals, name=f"--param {name}")
    return out


def expand(scene: Scene, sweep: Optional[dict] = None, seeds=None, mode: Optional[str] = None) -> list[Point]:
    """The points of a study.

    Parameters
    ----------
    scene : Scene
        The base scene; its ``[study]`` section supplies the sweep, seeds and mode, which
        ``sweep`` (``{path: [values]}``, e.g. from the command line), ``seeds`` (an int
        ensemble size or a list) and ``mode`` ("grid" or "zip") extend or replace.

    Returns
    -------
    list of Point
        In "grid" mode every combination of the swept values (the last parameter varying
        fastest): a product, which :func:`slab.study.tables.write_table` stores as a grid.
    """
    merged = {k: list(v) for k, v in scene.study.sweep}
    origin = scene.source
    if sweep:
        base = {k: v for k, v in scene.data.items() if k not in STUDY_SECTIONS}
        try:
            merged.update(check_sweep(base, sweep, origin, prefix="--param "))
        except SceneError as exc:
            raise StudyError(str(exc)) from None
    mode = mode or scene.study.mode
    if mode not in ("grid", "zip"):
        raise StudyError(f"--mode must be 'grid' or 'zip', got {mode!r}")
    if seeds is None:
        seeds = scene.study.seeds
    elif isinstance(seeds, int) and not isinstance(seeds, bool):
        if not 1 <= seeds <= MAX_POINTS:
            raise StudyError(f"--seeds must be in [1, {MAX_POINTS}], got {seeds}")
        seeds = list(range(seeds))
    if seeds is not None:
        if scene.micro is None:
            raise StudyError("a seed ensemble needs scene.models to include 'micro'")
        if "micro.seed" in merged:
            raise StudyError("micro.seed is both swept and given as an ensemble (seeds); use one of them")
        merged["micro.seed"] = list(seeds)
    if not merged:
        raise StudyError("nothing to sweep: give --param NAME=VALUES (or --seeds N), or a [study.sweep] "
                         "table in the scene")
    names = list(merged)
    lengths = [len(merged[n]) for n in names]
    if mode == "zip":
        others = [len(merged[n]) for n in names if n != "micro.seed" or seeds is None]
        total = max(others, default=1) * (len(merged["micro.seed"]) if seeds is not None else 1)
    else:
        total = math.prod(lengths)
    if total > MAX_POINTS:
        # counted before the combinations are listed (a product of long lists would not fit)
        raise StudyError(f"the sweep has {total:.3g} points; a study holds at most {MAX_POINTS} "
                         f"({', '.join(f'{n}: {k}' for n, k in zip(names, lengths))})")
    if mode == "zip":
        ens = merged.pop("micro.seed", None) if seeds is not None else None
        zipped = [n for n in names if n != "micro.seed" or ens is None]
        lens = {n: len(merged[n]) for n in zipped}
        if len(set(lens.values())) > 1:
            raise StudyError("mode 'zip' needs value lists of equal length, got "
                             + ", ".join(f"{k}: {v}" for k, v in lens.items()))
        combos = [dict(zip(zipped, vals)) for vals in zip(*(merged[n] for n in zipped))]
        if ens is not None:
            combos = [{**c, "micro.seed": s} for c in combos for s in ens]
    else:
        combos = [dict(zip(names, vals)) for vals in itertools.product(*(merged[n] for n in names))]
    points = []
    for values in combos:
        try:
            sc = scene.with_values(values)
        except SceneError as exc:
            raise StudyError(f"point {values}: {exc}") from None
        points.append(Point(values=values, scene=sc))
    ids = [p.id for p in points]
    if len(set(ids)) != len(ids):
        raise StudyError("the sweep lists the same point twice")
    return points


def product_axes(points: list[Point]) -> Optional[dict]:
    """``{parameter: [values]}`` when the points are every combination of these values
    exactly once (a product sweep, whatever its mode), else ``None``."""
    if not points:
        return None
    names = list(points[0].values)
    if not names or any(list(p.values) != names for p in points):
        return None
    axes = {}
    for n in names:
        seen = []
        for p in points:
            if p.values[n] not in seen:
                seen.append(p.values[n])
        axes[n] = seen
    if int(np.prod([len(v) for v in axes.values()])) != len(points):
        return None
    combos = {tuple(repr(p.values[n]) for n in names) for p in points}
    return axes if len(combos) == len(points) else None
