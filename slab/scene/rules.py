"""The physics rules of a scene: what keys of different sections must agree on.

:mod:`slab.scene.validate` checks each section by itself; these rules check the scene as
a whole, in this order:

- a spring network (``micro`` in ``scene.models``) needs lattice springs, sets the slab's
  size itself (no ``slab.width``/``slab.height``) and rests on a rigid, frictionless or
  Winkler floor (not a substrate); it needs ``micro.rows``;
- a packing (``micro.kind = "packing"``) has no ``[material]`` (its continuum moduli are
  its own isotropic estimate), needs ``micro.columns``, rests on a rigid or frictionless
  floor between roller (frictional, ``micro.wall_friction``) or no walls, takes a point
  force and/or ``load.top_force``, or rests under its own load (``load.kind = "rest"``,
  micro only: its weight, the lid of a compressed packing), and its parameters are ones
  :class:`compare.pipeline.PackingPlan` accepts;
- a Cosserat continuum (``continuum.model = "cosserat"``) is a frictional packing's
  (``micro.kind = "packing"``, ``micro.friction > 0``, ``micro.kt > 0``, not
  ``micro.solve_frictionless``) or a continuum-only scene's ``[material] kind =
  "cosserat"`` (``E``, ``nu``, ``mu_c``, ``length``; the model follows from it), solved by
  finite elements (not ``method = "series"``); ``continuum.floor_rotation`` belongs to it; a
  substrate is classical;
- ``compare.state`` (the state a network is laid on its continuum in,
  :class:`compare.pipeline.Pairing`) needs both models and a point load; a packing's is
  ``"response"`` unless the scene says ``"total"`` (written into the normalised content), a
  lattice's ``"total"`` (left out of it: the content and its hash as before the key), and
  one-sided springs refuse ``"response"``;
- a ``load.top_force`` has no continuum counterpart: ``scene.models = ["micro"]``;
- ``load.width`` (diameters) or ``load.fraction`` (of the height ``h``; not both) spread the
  point force over the top surface of a lattice network (not a packing) and its continuum
  alike, which must then be one-sided (a linear slab takes the point force); the width fits
  the network's top surface (:func:`load_width_rules`);
- ``continuum.mesh`` (``"graded"``, ``"wedge"``, ``"aligned"``), ``continuum.intorder`` (a
  quadrature degree or ``"exact"``) and ``continuum.load_profile`` (``"uniform"``, ``"cos2"``)
  are knobs of the one-sided continuum (``micro.one_sided``), refused where
  :func:`continuum.solve` refuses them (:func:`one_sided_knob_rules`); the network's load stays
  uniform, a ``"cos2"`` continuum load has its second moment;
- a continuum-only scene needs ``slab.width`` and ``slab.height``;
- a compression load is applied to a network alone (``scene.models = ["micro"]``), which
  then has no floor (only the outputs of :data:`~slab.scene.schema.COMPRESSION_OUTPUTS`),
  with two-sided springs;
- ``[micro]`` and ``[continuum]`` are only given for models the scene includes, and every
  output's models are included (:data:`~slab.scene.schema.OUTPUT_NEEDS`);
- the material (and a substrate's) is one the continuum constructors accept (positive
  definite stiffness);
- every swept value gives a valid scene, ``study.mode = "zip"`` sweeps lists of equal
  length, and seed ensembles and crossover studies need a network.
"""

from __future__ import annotations

import copy
import warnings

import micro
from compare.pipeline import PackingPlan, continuum_load_width
from continuum import one_sided as one_sided_continuum
from micro.lattice import ROW_SPACING

from .schema import (COMPRESSION_OUTPUTS, OUTPUTS, OUTPUT_NEEDS, PACKING_FLOORS, PACKING_WALLS, SCHEMA,
                     STUDY_SECTIONS, SceneError)
from .specs import MaterialSpec
from .validate import Validator, set_path


def normalise(data, source="<scene>") -> dict:
    """The normalised content of a raw scene dict (as parsed from TOML): every section
    checked, every default filled in, the physics rules applied.

    Raises
    ------
    SceneError
        At the first problem, naming its key path.
    """
    v = Validator(source)
    n = v.sections(data)
    apply(n, data, v)
    return n


def apply(n: dict, data: dict, v: Validator):
    """Apply the physics rules to the sections ``n`` checked from the raw ``data``
    (in place: keys a model does not use are dropped)."""
    models, outputs = n["scene"]["models"], n["scene"]["outputs"]
    micro = "micro" in models
    kind = n["floor"]["kind"]
    packing = micro and n["micro"].get("kind") == "packing"
    if packing:
        packing_rules(n, data, v)
    elif micro and n["material"]["kind"] != "lattice":
        v.err("material.kind", f"a spring network needs kind = 'lattice', got {n['material']['kind']!r}",
              "lattice (when scene.models includes micro)")

    sraw = data.get("slab", {})
    if micro:
        for key in ("width", "height"):
            if key in sraw:
                v.err(f"slab.{key}", "is set by the network when scene.models includes micro "
                      "(use micro.rows, micro.columns or micro.aspect)")
        n["slab"] = {"walls": n["slab"]["walls"]}
    else:
        for key in ("width", "height"):
            if n["slab"][key] is None:
                v.err(f"slab.{key}", "is required for a continuum-only scene", SCHEMA["slab"][key].allowed())

    if n["load"]["kind"] == "rest":
        if not packing:
            v.err("load.kind", "'rest' is a packing at rest under its own load (micro.kind = 'packing')",
                  "point | compression (with a lattice)")
        elif models != ["micro"]:
            v.err("load.kind", "a packing at rest has no continuum counterpart: scene.models = ['micro']")

    if n["load"]["kind"] == "compression":
        if models != ["micro"]:
            v.err("load.kind", "a compression load is applied to a network only: scene.models = ['micro']")
        bad = [o for o in outputs if o not in COMPRESSION_OUTPUTS]
        if bad:
            v.err("scene.outputs", f"{bad[0]!r} needs a floor, and a compressed network has none",
                  ", ".join(COMPRESSION_OUTPUTS) + " (with load.kind = 'compression')")

    if micro:
        mi = n["micro"]
        if mi["rows"] is None:
            v.err("micro.rows", "is required when scene.models includes micro", SCHEMA["micro"]["rows"].allowed())
        if mi.get("one_sided") and n["load"]["kind"] == "compression":
            v.err("micro.one_sided", "a compression is solved with two-sided springs only",
                  "false (with load.kind = 'compression')")
        if mi.get("one_sided") and "continuum" in models and n.get("continuum"):
            # the continuum of one-sided springs (continuum.one_sided) is nonlinear and
            # stands on the weight's pre-compression
            if n["continuum"].get("method") == "series":
                v.err("continuum.method", "the series is linear; one-sided springs have the nonlinear "
                      "continuum of one-sided bond families, solved by finite elements", "auto | fe")
            if not n["load"].get("gravity"):
                v.err("load.gravity", "micro.one_sided springs and their continuum need the gravity pre-stress "
                      "(without it the network is a mechanism)", "> 0 (with micro.one_sided)")
    else:
        if "micro" in data:
            v.err("micro", "is only used when scene.models includes 'micro'")
        n["micro"] = None

    if "continuum" in models:
        cosserat_rules(n, data, v, packing)
    if "continuum" not in models:
        if "continuum" in data:
            v.err("continuum", "is only used when scene.models includes 'continuum'")
        n["continuum"] = None
    elif n["continuum"].get("moduli", "lattice") == "lattice":
        # the default: a scene's normalised content (its hash too) is as before the key
        n["continuum"].pop("moduli", None)
    else:
        if not micro:
            v.err("continuum.moduli", "'effective' are a network's own moduli: scene.models must include "
                  "'micro' (a continuum-only scene has its [material])", "lattice (without micro)")
        elif micro and n["micro"].get("one_sided"):
            v.err("continuum.moduli", "the effective moduli are linear elastic; one-sided springs have the "
                  "lattice's continuum", "lattice (with micro.one_sided)")

    state_rules(n, data, v, packing)
    load_width_rules(n, v, packing)
    if "continuum" in models:
        one_sided_knob_rules(n, data, v, packing)

    if micro and kind == "substrate":
        v.err("floor.kind", "a spring network rests on a rigid, frictionless or winkler floor, not a substrate",
              "rigid | frictionless | winkler (when scene.models includes micro)")

    for out in outputs:
        for m in OUTPUT_NEEDS.get(out, ()):
            if m not in models:
                v.err("scene.outputs", f"{out!r} needs model {m!r} in scene.models",
                      f"outputs for models {models}: " + ", ".join(
                          o for o in OUTPUTS if all(x in models for x in OUTPUT_NEEDS.get(o, ()))))

    if "top_force" in n["load"] and models != ["micro"]:
        v.err("load.top_force", "a uniform load on the top layer has no continuum counterpart: "
              "scene.models = ['micro']")

    if "continuum" in models and n["material"] is not None:
        check_build(v, "material", lambda: MaterialSpec(**n["material"]).build())
        if kind == "substrate":
            check_build(v, "floor.material", lambda: MaterialSpec(**n["floor"]["material"]).build())

    st = n["study"]
    if st["sweep"]:
        base = {k: val for k, val in data.items() if k not in STUDY_SECTIONS}
        st["sweep"] = check_sweep(base, st["sweep"], v.source, prefix="study.sweep.")
    if st["mode"] == "zip" and len({len(vals) for vals in st["sweep"].values()}) > 1:
        v.err("study.sweep", "mode = 'zip' needs lists of equal length",
              ", ".join(f"{k}: {len(vals)}" for k, vals in st["sweep"].items()))
    if st["seeds"] is not None and not micro:
        v.err("study.seeds", "a seed ensemble needs scene.models to include 'micro'")
    if n["crossover"]["rows"] is not None and not micro:
        v.err("crossover", "a crossover study needs scene.models to include 'micro'")


def packing_rules(n: dict, data: dict, v: Validator):
    """The rules of a packing scene (module docstring); ``n["material"]`` becomes None."""
    mi = n["micro"]
    if "material" in data:
        v.err("material", "a packing has no [material]: its continuum moduli are its own isotropic estimate "
              "(micro.kn and the contact network)")
    n["material"] = None
    if mi["columns"] is None:
        v.err("micro.columns", "is required with micro.kind = 'packing'", SCHEMA["micro"]["columns"].allowed())
    if n["floor"]["kind"] not in PACKING_FLOORS:
        v.err("floor.kind", f"a packing rests on a rigid or frictionless floor, got {n['floor']['kind']!r}",
              " | ".join(PACKING_FLOORS) + " (with micro.kind = 'packing')")
    if n["slab"]["walls"] not in PACKING_WALLS:
        v.err("slab.walls", f"a packing's walls are roller (its wall planes, with micro.wall_friction) or free "
              f"(none), got {n['slab']['walls']!r}", " | ".join(PACKING_WALLS) + " (with micro.kind = 'packing')")
    if n["load"]["kind"] == "compression":
        v.err("load.kind", "a packing takes a point force and/or load.top_force, or rests under its own load, "
              "not a compression", "point | rest (with micro.kind = 'packing')")
    check_build(v, "micro", lambda: packing_plan(mi))


def cosserat_rules(n: dict, data: dict, v: Validator, packing: bool):
    """The rules of ``continuum.model`` (module docstring)."""
    c, raw = n["continuum"], data.get("continuum", {})
    if (n["floor"].get("material") or {}).get("kind") == "cosserat":
        v.err("floor.material.kind", "a substrate is a classical elastic layer", "isotropic | orthotropic")
    if n["material"] is not None and n["material"]["kind"] == "cosserat":
        # a continuum-only scene's own Cosserat slab (a network's has its packing's moduli)
        if raw.get("model", "cosserat") != "cosserat":
            v.err("continuum.model", "a material of kind = 'cosserat' is a Cosserat slab",
                  "cosserat (with material.kind = 'cosserat')")
        c["model"] = "cosserat"
        if c["method"] == "series":
            v.err("continuum.method", "a Cosserat slab is solved by finite elements", "auto | fe "
                  "(with material.kind = 'cosserat')")
        return
    if c["model"] != "cosserat":
        if "floor_rotation" in raw:
            v.err("continuum.floor_rotation", "belongs to a Cosserat continuum", "continuum.model = 'cosserat'")
        # a classical continuum's normalised content is as before the Cosserat keys (its hash too)
        c.pop("model", None)
        c.pop("floor_rotation", None)
        return
    mi = n["micro"] if "micro" in n["scene"]["models"] else None
    if not packing or mi is None:
        v.err("continuum.model", "a Cosserat continuum takes its moduli from a frictional packing "
              "(micro.cosserat_moduli) or from its [material]", "micro.kind = 'packing' with scene.models "
              "including micro, or material.kind = 'cosserat' in a continuum-only scene")
    if not (mi["kt"] > 0 and mi["friction"] > 0) or mi.get("solve_frictionless"):
        v.err("continuum.model", f"a Cosserat continuum needs tangential springs held by friction between the "
              f"disks (micro.kt = {mi['kt']:g}, micro.friction = {mi['friction']:g}"
              + (", solved frictionless" if mi.get("solve_frictionless") else "") + "): a frictionless packing's "
              "grains rotate freely", "micro.kt > 0, micro.friction > 0, micro.solve_frictionless = false")
    if c["method"] == "series":
        v.err("continuum.method", "a Cosserat slab is solved by finite elements", "auto | fe "
              "(with continuum.model = 'cosserat')")


def state_rules(n: dict, data: dict, v: Validator, packing: bool):
    """The rules of ``compare.state`` (module docstring)."""
    models = n["scene"]["models"]
    given = data.get("compare", {}).get("state")
    comparable = "micro" in models and "continuum" in models and n["load"]["kind"] == "point"
    if given is not None and not comparable:
        v.err("compare.state", "is the state a network is compared in with its continuum: it needs "
              "scene.models = ['continuum', 'micro'] and a point load", "none (without a comparison)")
    one_sided = "micro" in models and not packing and n["micro"].get("one_sided")
    if given == "response" and one_sided:
        v.err("compare.state", "one-sided springs have a nonlinear continuum that stands on the weight's "
              "pre-compression: their response to the force is not a weightless one", "total (with micro.one_sided)")
    if comparable and packing:
        n["compare"]["state"] = given or "response"
    elif given == "response":
        n["compare"]["state"] = given
    else:
        # a lattice compared in its total state: the normalised content (its hash too) as before the key
        n["compare"].pop("state", None)


def load_width_rules(n: dict, v: Validator, packing: bool):
    """The rules of ``load.width`` and ``load.fraction`` (module docstring): the point force
    spread alike over the top surface of a lattice network (``micro.solve(..., load_width)``) and
    its continuum, which must then be one-sided (``continuum.solve``: a linear slab takes the
    point force, the limit of spread loads).  The width, ``width`` or ``fraction * h`` with
    ``h = (rows - 1) sqrt(3)/2``, is 0 (``load.width`` only: the force on the loaded particle and a
    point force on the continuum) or in ``[1e-6 max(1, h), columns - 1]`` diameters (the slab's
    width L of the symmetric layout, the top row's length less one cell)."""
    ld = n["load"]
    key = "load.fraction" if ld.get("fraction") is not None else "load.width" if ld.get("width") is not None else None
    if key is None:
        return
    models = n["scene"]["models"]
    if "micro" not in models:
        v.err(key, "spreads the point force over the top surface of a network and its continuum alike: "
              "scene.models must include 'micro' (a linear slab alone takes the point force, the limit of "
              "spread loads)", "none (without micro)")
    if packing:
        v.err(key, "a packing takes its point force on its loaded disk (compare.pipeline.LoadPlan width None); "
              "a spread force is for a lattice network", "none (with micro.kind = 'packing')")
    mi = n["micro"]
    if "continuum" in models and not mi.get("one_sided"):
        v.err(key, "a linear continuum takes the point force, the limit of spread loads (continuum.solve); the "
              "load's width is matched on both sides for one-sided springs", "micro.one_sided = true, or "
              "scene.models = ['micro']")
    if mi.get("rows") is None:
        return  # micro.rows is refused above
    h = (mi["rows"] - 1) * ROW_SPACING
    columns = mi["columns"] if mi.get("columns") is not None else micro.columns_for(mi["rows"], mi["aspect"])
    w = ld["width"] if key == "load.width" else ld["fraction"] * h
    if key == "load.width" and w == 0:
        return
    lo, hi = 1e-6 * max(1.0, h), float(columns - 1)
    if not lo <= w <= hi:
        what = f"{w:g} d" if key == "load.width" else f"{ld['fraction']:g} h = {w:g} d (h = {h:g} d)"
        v.err(key, f"a width of {what} does not fit this network's top surface",
              ("0 or " if key == "load.width" else "") + f"a width in [{lo:g}, {hi:g}] d (1e-6 max(1, h) to "
              f"columns - 1, the slab's width, with micro.rows = {mi['rows']}, columns {columns})")


def one_sided_knob_rules(n: dict, data: dict, v: Validator, packing: bool):
    """The rules of ``continuum.mesh``, ``continuum.intorder`` and ``continuum.load_profile``
    (module docstring), the one-sided continuum's knobs of ``continuum.solve``: refused by name
    for any other continuum and where the solver refuses them (a wedge or aligned mesh with
    ``continuum.rtol``, ``"exact"`` at an order other than 2, a degree out of range, a profile of
    the point force, a cos2 load wider than the slab); the defaults (mesh ``"graded"``, profile
    ``"uniform"``) are left out of the normalised content (its hash as before the keys)."""
    c, raw = n["continuum"], data.get("continuum", {})
    given = [k for k in ("mesh", "intorder", "load_profile") if k in raw]
    mi = n["micro"] if "micro" in n["scene"]["models"] else None
    if given and (mi is None or packing or not mi.get("one_sided")):
        v.err(f"continuum.{given[0]}", "is a knob of the continuum of one-sided bond families (continuum.one_sided): "
              "a linear continuum is solved on the graded meshes by its own quadrature and takes the point force",
              "micro.one_sided = true (a lattice network in scene.models)")
    if c["mesh"] != "graded" and c["rtol"] is not None:
        v.err("continuum.mesh", f"{c['mesh']!r} is a fixed mesh at continuum.resolution: not with continuum.rtol "
              f"= {c['rtol']:g} (the levels of a tolerance are graded meshes)", "graded (with continuum.rtol)")
    if c["intorder"] is not None:
        order = c["order"] if isinstance(c["order"], int) else one_sided_continuum.DEFAULT_ORDER
        check_build(v, "continuum.intorder", lambda: one_sided_continuum.check_intorder(c["intorder"], order))
    profile = c["load_profile"]
    ld = n["load"]
    if profile is not None and ld.get("width") == 0:
        v.err("continuum.load_profile", "shapes the continuum's spread load; load.width = 0 is the point force "
              "(on both sides)", "none (with load.width = 0)")
    if profile == "cos2" and mi is not None and mi.get("rows") is not None and (
            ld.get("width") is not None or ld.get("fraction") is not None):
        # the cos2 load of the network's load's second moment is wider than it (compare.pipeline.continuum_load_width)
        h = (mi["rows"] - 1) * ROW_SPACING
        columns = mi["columns"] if mi.get("columns") is not None else micro.columns_for(mi["rows"], mi["aspect"])
        w = ld["width"] if ld.get("width") is not None else ld["fraction"] * h
        wc = continuum_load_width(w, "cos2")
        if wc > columns - 1:
            key = "load.width" if ld.get("width") is not None else "load.fraction"
            v.err(key, f"with continuum.load_profile = 'cos2' the continuum's load is spread over {wc:g} d (the "
                  f"cos2 load of the network's second moment, {wc / w:.4g} times its width {w:g} d), wider than the "
                  f"slab ({columns - 1} d)", f"a width up to {(columns - 1) * w / wc:g} d")
    if c["mesh"] == "graded":
        c.pop("mesh")
    if c["intorder"] is None:
        c.pop("intorder")
    if profile in (None, "uniform"):
        c.pop("load_profile")  # "uniform": the solver's default, the same scene as none


def packing_plan(mi: dict) -> PackingPlan:
    """The :class:`compare.pipeline.PackingPlan` of a normalised packing ``[micro]`` table."""
    keys = ("protocol", "columns", "rows", "polydispersity", "size_distribution", "size_ratio", "friction",
            "wall_friction", "kn", "kt", "pressure", "seed", "solve_frictionless", "gaps",
            "on_instability")
    return PackingPlan(**{k: mi[k] for k in keys if k in mi})


def check_build(v: Validator, key: str, fn):
    """Run a model constructor; its ``ValueError`` becomes a :class:`SceneError` at ``key``
    (its warnings are for the run, not for validation)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fn()
    except ValueError as exc:
        v.err(key, str(exc))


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
                norm = normalise(probe, source)
            except SceneError as exc:
                msg = exc.message if exc.key == path else (
                    f"value {val!r}: {exc.key}: {exc.message}" if exc.key else f"value {val!r}: {exc.message}")
                raise SceneError(source, f"{key}[{i}]", msg, exc.allowed) from None
            sec, *rest = path.split(".")
            node = norm[sec]
            for r in rest:
                # a default the normalised content leaves out (its hash as before the key): the value given
                node = node.get(r, val) if isinstance(node, dict) else val
            checked.append(node)
        if len(set(map(repr, checked))) != len(checked):
            raise SceneError(source, key, "lists a value twice", "distinct values")
        out[path] = checked
    return out
