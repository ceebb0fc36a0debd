"""Strict checks of a scene's TOML against :mod:`slab.scene.schema`, one section at a time.

Every value is checked for its type and range, every key against the schema (an unknown
key names the closest valid one), and keys that belong to one kind of floor, material or
load only are refused with another kind.  The first problem raises :class:`SceneError`
(one line: file, key path, what is wrong, what is allowed), which the command line turns
into exit code 2.  What keys of different sections must agree on is checked afterwards,
by :mod:`slab.scene.rules`.
"""

from __future__ import annotations

import copy
import difflib
import math
from typing import Any

from .schema import (DEFAULT_ASPECT, DEFAULT_STRAIN, F, FLOOR_KEYS, MATERIAL, MATERIAL_DEFAULTS, MATERIAL_KEYS,
                     MAX_SEEDS, MICRO_KEYS, SCHEMA, STUDY_SECTIONS, SceneError)


def suggest(key, candidates, prefix="") -> str:
    """`` (did you mean 'prefix.closest'?)`` for the closest candidate, or ``""``."""
    close = difflib.get_close_matches(str(key), list(candidates), n=1, cutoff=0.6)
    if not close:
        close = [c for c in candidates if c.lower() == str(key).lower()]
    return f" (did you mean {prefix + close[0]!r}?)" if close else ""


def type_name(v) -> str:
    """The TOML name of a value's type, for messages."""
    return {bool: "boolean", int: "integer", float: "number", str: "string", list: "list",
            dict: "table"}.get(type(v), type(v).__name__)


def flatten(d: dict, prefix="") -> dict:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}``."""
    out = {}
    for k, v in d.items():
        p = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, p + "."))
        else:
            out[p] = v
    return out


def set_path(d: dict, path: str, value, source="<scene>"):
    """Set ``d[a][b] = value`` for ``path = "a.b"``; unknown keys are refused with a
    suggestion."""
    parts = path.split(".")
    if not path or any(not p for p in parts):
        raise SceneError(source, path, "not a key path", "section.key, e.g. micro.rows")
    if parts[0] not in SCHEMA:
        raise SceneError(source, path, f"unknown section {parts[0]!r}{suggest(parts[0], SCHEMA)}",
                         ", ".join(SCHEMA))
    if parts[0] in STUDY_SECTIONS:
        raise SceneError(source, path, "a study setting cannot itself be swept")
    schema = SCHEMA[parts[0]]
    node = d.setdefault(parts[0], {})
    if len(parts) == 3 and parts[:2] == ["floor", "material"]:
        schema = MATERIAL
        node = node.setdefault("material", {})
        key = parts[2]
    elif len(parts) == 2:
        key = parts[1]
    else:
        raise SceneError(source, path, "not a key path", "section.key, e.g. micro.rows")
    if key not in schema or schema[key].kind == "table":
        keys = [k for k, f in schema.items() if f.kind != "table"]
        raise SceneError(source, path, f"unknown key{suggest(key, keys, '.'.join(parts[:-1]) + '.')}",
                         ", ".join(f"{'.'.join(parts[:-1])}.{k}" for k in keys))
    if parts[0] == "micro" and key in ("columns", "aspect"):
        node.pop("aspect" if key == "columns" else "columns", None)
    node[key] = value


class Validator:
    """Checks values and tables of one scene source; :meth:`err` raises."""

    def __init__(self, source):
        self.source = source

    def err(self, key, message, allowed=None):
        raise SceneError(self.source, key, message, allowed)

    # -- values ----------------------------------------------------------------------
    def value(self, key: str, f: F, v):
        k = f.kind
        if k == "float":
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                self.err(key, f"must be a number, got {type_name(v)} {v!r}", f.allowed())
            v = float(v)
            if not math.isfinite(v):
                self.err(key, f"must be finite, got {v!r}", f.allowed())
            self.range(key, f, v)
            return v
        if k == "int":
            if isinstance(v, float) and v.is_integer() and abs(v) < 2**53:
                v = int(v)
            if isinstance(v, bool) or not isinstance(v, int):
                self.err(key, f"must be an integer, got {type_name(v)} {v!r}", f.allowed())
            self.range(key, f, v)
            return v
        if k == "bool":
            if not isinstance(v, bool):
                self.err(key, f"must be true or false, got {type_name(v)} {v!r}", f.allowed())
            return v
        if k == "str":
            if not isinstance(v, str):
                self.err(key, f"must be a string, got {type_name(v)} {v!r}", f.allowed())
            return v
        if k == "choice":
            if not isinstance(v, str) or v not in f.choices:
                hint = suggest(v, f.choices) if isinstance(v, str) else ""
                self.err(key, f"{v!r} is not allowed{hint}", f.allowed())
            return v
        if k == "choices":
            if isinstance(v, str):
                v = [v]
            if not isinstance(v, list) or not v:
                self.err(key, f"must be a non-empty list, got {type_name(v)} {v!r}", f.allowed())
            out = []
            for i, item in enumerate(v):
                if not isinstance(item, str) or item not in f.choices:
                    hint = suggest(item, f.choices) if isinstance(item, str) else ""
                    self.err(f"{key}[{i}]", f"{item!r} is not allowed{hint}", f.allowed())
                if item in out:
                    self.err(f"{key}[{i}]", f"{item!r} is listed twice")
                out.append(item)
            return [c for c in f.choices if c in out]  # canonical order
        if k in ("floats", "ints"):
            if not isinstance(v, list) or not v:
                self.err(key, f"must be a non-empty list, got {type_name(v)} {v!r}", f.allowed())
            if f.length and len(v) != f.length:
                self.err(key, f"must have {f.length} entries, got {len(v)}", f.allowed())
            one = F("float" if k == "floats" else "int", low=f.low, high=f.high,
                    low_open=f.low_open, high_open=f.high_open)
            return [self.value(f"{key}[{i}]", one, item) for i, item in enumerate(v)]
        if k == "order":
            if v == "auto":
                return v
            if isinstance(v, bool) or not isinstance(v, int) or v not in (1, 2, 3, 4, 5, 6):
                self.err(key, f"{v!r} is not allowed", f.allowed())
            return v
        if k == "intorder":
            # its range depends on the element order: checked against it by the rules
            if v == "exact":
                return v
            if isinstance(v, bool) or not isinstance(v, int):
                self.err(key, f"{v!r} is not allowed", f.allowed())
            return v
        if k == "seeds":
            if isinstance(v, bool):
                self.err(key, f"must be an integer or a list, got {v!r}", f.allowed())
            if isinstance(v, int):
                if not 1 <= v <= MAX_SEEDS:
                    self.err(key, f"an ensemble needs 1 to {MAX_SEEDS} seeds, got {v}", f.allowed())
                return list(range(v))
            if isinstance(v, list) and v:
                one = F("int", low=0, high=2**63 - 1)
                vals = [self.value(f"{key}[{i}]", one, s) for i, s in enumerate(v)]
                if len(set(vals)) != len(vals):
                    self.err(key, "lists a seed twice", f.allowed())
                return vals
            self.err(key, f"must be an integer or a non-empty list, got {type_name(v)} {v!r}", f.allowed())
        raise AssertionError(k)  # pragma: no cover

    def range(self, key, f: F, v):
        bad = (f.low is not None and (v < f.low or (f.low_open and v == f.low))) or (
            f.high is not None and (v > f.high or (f.high_open and v == f.high)))
        if bad:
            self.err(key, f"{v!r} is out of range", f.allowed())

    # -- tables ----------------------------------------------------------------------
    def table(self, prefix: str, schema: dict, raw) -> dict:
        """The table's values checked and defaults filled in (sub-tables left out)."""
        if not isinstance(raw, dict):
            self.err(prefix, f"must be a table ([{prefix}]), got {type_name(raw)}")
        for key in raw:
            if key not in schema:
                keys = list(schema)
                self.err(f"{prefix}.{key}", f"unknown key{suggest(key, keys, prefix + '.')}",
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
        """A material table: its kind and that kind's parameters only."""
        m = self.table(prefix, MATERIAL, raw)
        kind = m["kind"]
        for key in raw:
            if key != "kind" and key not in MATERIAL_KEYS[kind]:
                self.err(f"{prefix}.{key}", f"is not a parameter of kind = {kind!r}",
                         ", ".join(f"{prefix}.{x}" for x in MATERIAL_KEYS[kind]))
        out = {"kind": kind}
        for key in MATERIAL_KEYS[kind]:
            val = m[key]
            if val is None:
                val = MATERIAL_DEFAULTS.get(key)
            if val is None:
                self.err(f"{prefix}.{key}", f"is required for kind = {kind!r}",
                         MATERIAL[key].allowed() or "a number")
            out[key] = val
        return out

    def floor(self, raw) -> dict:
        """The floor table: its kind and that kind's keys only."""
        fl = self.table("floor", SCHEMA["floor"], raw)
        kind = fl["kind"]
        for key in ("kn", "kt", "scaled", "depth", "material"):
            if key in raw and key not in FLOOR_KEYS.get(kind, ()):
                owner = next(k for k, keys in FLOOR_KEYS.items() if key in keys)
                self.err(f"floor.{key}", f"is only used with kind = {owner!r}, not {kind!r}")
        floor = {"kind": kind}
        if kind == "winkler":
            if fl["kn"] is None:
                self.err("floor.kn", "is required for kind = 'winkler'", SCHEMA["floor"]["kn"].allowed())
            floor["kn"] = fl["kn"]
            floor["kt"] = 0.0 if fl["kt"] is None else fl["kt"]
            floor["scaled"] = bool(fl["scaled"])
        elif kind == "substrate":
            if fl["depth"] is None:
                self.err("floor.depth", "is required for kind = 'substrate'", SCHEMA["floor"]["depth"].allowed())
            if "material" not in raw:
                self.err("floor.material", "is required for kind = 'substrate' ([floor.material] table)")
            floor["depth"] = fl["depth"]
            floor["material"] = self.material("floor.material", raw["material"])
        return floor

    def load(self, raw) -> dict:
        """The load table: a point force, a compression or a packing at rest, with that
        kind's keys only."""
        ld = self.table("load", SCHEMA["load"], raw)
        if ld["kind"] in ("compression", "rest"):
            for key in ("magnitude", "angle", "gravity", "top_force", "width", "fraction"):
                if key in raw:
                    self.err(f"load.{key}", "is only used with load.kind = 'point'" + (
                        " (a packing at rest carries its own load: its weight, the lid of a compressed packing)"
                        if ld["kind"] == "rest" else ""))
                ld.pop(key)
        if ld["kind"] == "compression":
            ld["strain"] = DEFAULT_STRAIN if ld["strain"] is None else ld["strain"]
        else:
            if ld["strain"] is not None:
                self.err("load.strain", "is only used with load.kind = 'compression'")
        if ld.get("top_force") is None:
            # absent (0): left out of the normalised content, so that scenes without a top
            # load keep their content hash
            ld.pop("top_force", None)
        elif ld["top_force"] == 0.0:
            ld.pop("top_force")
        if ld.get("width") is not None and ld.get("fraction") is not None:
            self.err("load.fraction", "give load.width (fixed, in diameters d) or load.fraction (of the slab's "
                     "height h), not both", "one of load.width, load.fraction")
        if ld["kind"] == "point" and ld["magnitude"] == 0.0 and "top_force" not in ld:
            self.err("load.magnitude", "0 is out of range without a load.top_force", "a number > 0 "
                     "(or >= 0 with load.top_force > 0)")
        return ld

    def micro(self, raw) -> dict:
        """The network table: a lattice (``columns`` or ``aspect``, its default, not both)
        or a packing (``columns`` required); each kind's keys only.  A lattice's
        normalised table has no ``kind`` (as before packings existed: its content hash
        is unchanged)."""
        mi = self.table("micro", SCHEMA["micro"], raw)
        kind = mi.pop("kind")
        other = "packing" if kind == "lattice" else "lattice"
        for key in raw if isinstance(raw, dict) else ():
            if key in MICRO_KEYS[other]:
                self.err(f"micro.{key}", f"is only used with micro.kind = {other!r}, not {kind!r}",
                         ", ".join(f"micro.{k}" for k in MICRO_KEYS[kind]))
        for key in MICRO_KEYS[other]:
            mi.pop(key, None)
        if kind == "packing":
            mi = {"kind": "packing", **mi}
            if mi["protocol"] != "compress":
                if "pressure" in raw:
                    self.err("micro.pressure", f"is only used with micro.protocol = 'compress', not "
                             f"{mi['protocol']!r}")
                mi.pop("pressure")
            if mi["gaps"] == 0.0:
                # the default: the normalised content (and its hash) is as before the key
                mi.pop("gaps")
            if mi["on_instability"] == "refuse":
                mi.pop("on_instability")  # the default, as gaps
            return mi
        if mi["columns"] is not None and mi["aspect"] is not None:
            self.err("micro.aspect", "give micro.columns or micro.aspect, not both")
        if mi["columns"] is None:
            mi["aspect"] = DEFAULT_ASPECT if mi["aspect"] is None else mi["aspect"]
        else:
            mi.pop("aspect")
        return mi

    def study(self, raw) -> dict:
        """The study table; its sweep flattened to ``{dotted.path: values}`` (each value
        is checked against the scene by :func:`slab.scene.rules.check_sweep`)."""
        st = self.table("study", SCHEMA["study"], raw)
        st["sweep"] = {}
        if "sweep" in raw:
            if not isinstance(raw["sweep"], dict):
                self.err("study.sweep", "must be a table of key path = [values]")
            st["sweep"] = flatten(raw["sweep"])
        return st

    def sections(self, data) -> dict[str, Any]:
        """Every section checked on its own (absent sections as their defaults)."""
        if not isinstance(data, dict):
            self.err("", "a scene must be a TOML document of tables")
        for sec in data:
            if sec not in SCHEMA:
                self.err(sec, f"unknown section{suggest(sec, SCHEMA)}", ", ".join(f"[{s}]" for s in SCHEMA))
        if "scene" not in data:
            self.err("scene", "the [scene] table is required (models, outputs)")
        n: dict[str, Any] = {"scene": self.table("scene", SCHEMA["scene"], data["scene"])}
        if n["scene"]["name"] is None:
            n["scene"]["name"] = "scene"
        n["material"] = self.material("material", data.get("material", {}))
        n["floor"] = self.floor(data.get("floor", {}))
        n["slab"] = self.table("slab", SCHEMA["slab"], data.get("slab", {}))
        n["load"] = self.load(data.get("load", {}))
        n["micro"] = self.micro(data.get("micro", {}))
        n["continuum"] = self.table("continuum", SCHEMA["continuum"], data.get("continuum", {}))
        n["compare"] = self.table("compare", SCHEMA["compare"], data.get("compare", {}))
        n["study"] = self.study(data.get("study", {}))
        n["crossover"] = self.table("crossover", SCHEMA["crossover"], data.get("crossover", {}))
        return n
