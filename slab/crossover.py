"""``slab crossover``: compare's crossover study (:mod:`compare.crossover`), run as a
study so that every size is one resumable result file, computed in parallel (local pool
or Dask).

Each study point is one size (``micro.rows``; a packing grows with ``micro.columns`` in
proportion, under the scene's force and weight): :func:`crossover_point` plans the
scene at that size (:func:`slab.plan.make_plan`, as ``slab run`` does), runs the plan's
pairing (:func:`compare.pipeline.run`) and stores the table row of
:func:`compare.crossover.size_row` (the distances ``err_floor``, ``err_cg``,
``err_bulk`` of :mod:`compare.measures`, sizes, timings) and floor profiles.  The sizes
are then put together with :func:`compare.crossover.assemble` into one
:class:`compare.crossover.CrossoverResult` and plotted with its own figures: the overlay
of the floor profiles (``crossover_profiles.png/.pdf``), the overlay figures of one size
(``overlay_*``) and the error against size (``crossover.png/.pdf``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

import micro
from compare import crossover as cc
from compare import ensemble, overlay, pipeline
from core import diagnostics

from . import study
from .plan import make_plan
from .run import warning_fields
from .scene import Scene, from_dict

DEFAULT_ROWS = (8, 16, 32, 64)
MEASURES = cc.MEASURES


@dataclass
class CrossoverRun:
    result: object  # compare.crossover.CrossoverResult
    study: study.StudyResult
    threshold: float
    crossover_rows: Optional[int]
    figures: list = field(default_factory=list)

    @property
    def rows(self):
        return [int(r["rows"]) for r in self.result.table]


def crossover_scene(scene: Scene) -> Scene:
    """The scene reduced to what a crossover point computes: both models, floor profile
    (and the bulk measure when the scene asks for bulk fields or an overlay)."""
    if scene.micro is None:
        raise study.StudyError(f"{scene.source}: scene.models: a crossover study needs 'micro' (and 'continuum')")
    # the study compares Green's functions of linear springs (per unit point force); it must
    # not quietly run a different network than the scene describes.  A packing is grown
    # with its parameters (rows, and columns in proportion); it rests under its weight, which
    # its continuum carries too, and takes the scene's force (frictional contacts: the
    # response is not per unit force)
    if scene.micro.is_packing:
        outs = ["floor_profile"] + [o for o in ("bulk_fields",) if o in scene.outputs]
        d = dict(scene.data)
        d["scene"] = dict(d["scene"], models=["continuum", "micro"], outputs=outs)
        d.setdefault("continuum", {})
        return from_dict(d, source=scene.source)
    if scene.micro.one_sided:
        # one-sided springs respond nonlinearly to the force and the weight together: every size
        # keeps the scene's dimensionless load g h^2 / F (run() scales the gravity with the rows)
        if not scene.load.gravity:
            raise study.StudyError(f"{scene.source}: load.gravity: micro.one_sided springs stand on the weight's "
                                   "pre-compression (without it the network is a mechanism); set load.gravity > 0")
    elif scene.load.gravity:
        raise study.StudyError(
            f"{scene.source}: load.gravity: a crossover study compares the response to the point force alone "
            f"(per unit force; with linear springs gravity only adds its own response); got "
            f"gravity = {scene.load.gravity:g}, set load.gravity = 0 or use slab run / slab sweep")
    outs = ["floor_profile"] + [o for o in ("bulk_fields", "overlay") if o in scene.outputs]
    d = dict(scene.data)
    d["scene"] = dict(d["scene"], models=["continuum", "micro"], outputs=outs)
    d.setdefault("continuum", {})
    if "columns" in d["micro"]:
        # the study keeps L/h (compare.crossover.run's aspect): a scene's columns are its own
        # size's, and every size takes micro.columns_for(rows, aspect) (the scene's columns at its rows)
        d["micro"] = {k: v for k, v in d["micro"].items() if k != "columns"}
        d["micro"]["aspect"] = _aspect(scene)
    return from_dict(d, source=scene.source)


def _aspect(scene: Scene) -> float:
    m = scene.micro
    if m.aspect is not None:
        return float(m.aspect)
    return (m.columns - 1) / max((m.rows - 1) * micro.ROW_SPACING, 1e-12)


def _floor(scene: Scene):
    f = scene.floor
    if f.kind == "winkler":
        return ("winkler_scaled" if f.scaled else "winkler", f.kn, f.kt or 0.0)
    return f.kind


def compare_args(scene: Scene) -> dict:
    """Keyword arguments of :func:`compare.crossover.run` for a scene (one size)."""
    method = scene.continuum.method
    one_sided = scene.micro.one_sided
    if method == "auto":
        method = "series" if scene.slab.walls == "roller" and not one_sided else "fe"
    kw = dict(rows=[scene.micro.rows], K1=scene.material.K1, K2=scene.material.K2, floor=_floor(scene),
              walls=scene.slab.walls, width=scene.compare.width, kernel=scene.compare.kernel,
              aspect=_aspect(scene), angle=scene.load.angle,
              bulk=any(o in scene.outputs for o in ("bulk_fields", "overlay")), continuum=method,
              rtol=scene.continuum.rtol if one_sided else scene.continuum.target,
              moduli=scene.continuum.moduli, **network_args(scene))
    if one_sided:
        kw.update(one_sided=True, weight=weight_ratio(scene))
    # the load spread alike on both sides: over a width fixed in d, or a fraction of each size's h
    if scene.load.fraction is not None:
        kw["load_fraction"] = float(scene.load.fraction)
    elif scene.load.width is not None:
        kw["load_width"] = float(scene.load.width)
    return kw


def weight_ratio(scene: Scene) -> float:
    """``g h**2 / F`` of a one-sided scene (the dimensionless load a crossover keeps)."""
    h = (scene.micro.rows - 1) * micro.ROW_SPACING
    return float(scene.load.gravity) * h * h / float(scene.load.magnitude)


def size_gravity(scene: Scene, rows) -> list:
    """The gravity of each size of a one-sided crossover: the scene's ``g h**2 / F`` kept."""
    return [weight_ratio(scene) * float(scene.load.magnitude) / ((r - 1) * micro.ROW_SPACING) ** 2 for r in rows]


def network_args(scene: Scene) -> dict:
    """The scene's network beyond its size and springs (disorder, bond cutoff, seed, layout),
    as :func:`micro.triangular_lattice` keywords."""
    m = scene.micro
    return dict(disorder=m.disorder, cutoff=m.cutoff, seed=m.seed, disorder_kind=m.disorder_kind, layout=m.layout)


def crossover_point(scene: Scene):
    """One size of the crossover study (a study-point function): the scene planned as
    ``slab run`` plans it, its pairing run by the pipeline, compare's row and profiles
    as a dataset, with the model warnings of the size (:func:`slab.run.warning_fields`)."""
    import xarray as xr

    warned = []
    with diagnostics.recording(warned, "plan", reemit=False):
        plan = make_plan(scene)
    paired = pipeline.run(plan.pairing, warn=False)
    row, pr = cc.size_row(paired)
    data = {k: ((), float(v)) for k, v in row.items() if isinstance(v, (int, float, np.floating, np.integer))}
    wdata, wattrs = warning_fields(warned + paired.info["warnings"])
    data.update(wdata)
    # the width the force was spread over on each side at this size (load.width, load.fraction * h)
    if "load_width" in paired.sol.info:  # a lattice's (0: its loaded particle alone)
        data["load_width_micro"] = ((), float(paired.sol.info["load_width"]))
    spread = (getattr(paired.continuum, "info", None) or {}).get("load")
    if isinstance(spread, dict) and "width" in spread:
        data["load_width_continuum"] = ((), float(spread["width"]))
    data.update({
        "profile_micro": ("x", np.asarray(pr["micro"], float)),
        "profile_continuum": ("x", np.asarray(pr["continuum"], float)),
        "profile_share": ("x", np.asarray(pr["share"], float)),
        "profile_micro_cg": ("x_cg", np.asarray(pr["micro_cg"], float)),
        "profile_continuum_cg": ("x_cg", np.asarray(pr["continuum_cg"], float)),
        "profile_continuum_fine": ("x_fine", np.asarray(pr["continuum_fine"], float)),
    })
    coords = {"x": np.asarray(pr["x"], float), "x_cg": np.asarray(pr["x_cg"], float),
              "x_fine": np.asarray(pr["x_fine"], float)}
    attrs = {"solver": f"compare.pipeline/{plan.pairing.continuum.method}", "element_order": 0, "mesh_size": 0.0,
             "slab_height": float(row["h"]), "slab_width": float(row["L"]),
             "floor_label": cc.floor_label(_floor(scene)), **wattrs}
    return xr.Dataset(data, coords=coords, attrs=attrs)


#: The overlay figures are drawn for the study size nearest this many rows: large enough
#: for the coarse-grained field to look like a field, small enough to draw in a second.
OVERLAY_ROWS = 24


def overlay_figures(kw, rows, out) -> list:
    """The seed's three pictures for one size of the study (``overlay_floor``,
    ``overlay_contours``, ``overlay_chains``; PNG and PDF): the continuum floor curve with
    the micro floor forces and the coarse-grained profile for widths ``w`` and ``3w``,
    side-by-side maps of ``-h sigma_zz`` on one colour scale, and the force chains."""
    r = min(rows, key=lambda n: abs(n - OVERLAY_ROWS))
    net = micro.slab_lattice(r, aspect=kw["aspect"], K1=kw["K1"], K2=kw["K2"],
                             **{k: kw[k] for k in ("disorder", "cutoff", "seed", "disorder_kind", "layout") if k in kw})
    w = float(kw["width"])
    ov = overlay.compute(net, angle=float(kw["angle"]), floor=kw["floor"], walls=kw["walls"],
                         widths=(w, 3 * w), kernel=kw["kernel"])
    return [Path(f) for paths in overlay.save_all(ov, out).values() for f in paths]


def _profile(ds) -> dict:
    prof = dict(x=ds["x"].values, share=ds["profile_share"].values, micro=ds["profile_micro"].values,
                continuum=ds["profile_continuum"].values, x_cg=ds["x_cg"].values,
                micro_cg=ds["profile_micro_cg"].values, continuum_cg=ds["profile_continuum_cg"].values)
    if "x_fine" in ds.coords:  # the continuum curve on a fine grid (for the profile figure)
        prof.update(x_fine=ds["x_fine"].values, continuum_fine=ds["profile_continuum_fine"].values)
    return prof


def size_entry(datasets):
    """The table row and profiles of one size from its point datasets: one realisation as
    it is; a seed ensemble (``[study] seeds``) as the ensemble mean of every measure over
    the realisations, each measured against its own continuum (``<measure>_stderr``: the
    standard error of that mean, :func:`compare.ensemble.mean_and_stderr`; ``n_seeds``),
    and the ensemble-mean profiles (:func:`compare.ensemble.mean_profiles`)."""
    keys = ("rows", "columns", "n_particles", "n_bonds", "h", "L", *MEASURES, "t_micro", "t_continuum", "t_cg")
    vals = {k: np.array([float(ds[k]) for ds in datasets]) for k in keys}
    row = {k: float(v[0]) for k, v in vals.items()}
    for k in ("rows", "columns", "n_particles", "n_bonds"):
        row[k] = int(row[k])
    prof = _profile(datasets[0])
    prof["h"] = row["h"]
    if len(datasets) > 1:
        row["n_particles"] = round(float(vals["n_particles"].mean()))
        row["n_bonds"] = round(float(vals["n_bonds"].mean()))
        for m in MEASURES:
            mean, _, se, _ = ensemble.mean_and_stderr(vals[m])
            row[m], row[m + "_stderr"] = float(mean), float(se)
        row["n_seeds"] = len(datasets)
        for x, ys in (("x", ("micro", "continuum")), ("x_cg", ("micro_cg", "continuum_cg"))):
            ps = [_profile(ds) for ds in datasets]
            for y in ys:
                pm = ensemble.mean_profiles([q[x] for q in ps], [q[y] for q in ps], x=prof[x])
                prof[y] = pm.mean
    return row, prof


def run(scene: Scene, out, *, rows=None, threshold=None, jobs=None, scheduler=None, workers=None,
        quiet=False) -> CrossoverRun:
    """Run the crossover study of ``scene`` into the folder ``out`` (resumable)."""
    t0 = time.perf_counter()
    rows = sorted(rows or scene.crossover.rows or DEFAULT_ROWS)
    small = [r for r in rows if r < 3]
    if small:
        raise study.StudyError(f"--rows: compare's crossover study needs rows >= 3, got {small[0]}")
    threshold = float(threshold if threshold is not None else scene.crossover.threshold)
    sc = crossover_scene(scene)
    packing = sc.micro.is_packing
    if packing:
        # the packing grows in proportion: columns / rows as in the scene
        cols = [max(2, round(r * sc.micro.columns / sc.micro.rows)) for r in rows]
        points = study.expand(sc, {"micro.rows": rows, "micro.columns": cols}, mode="zip")
    elif sc.micro.one_sided:
        points = study.expand(sc, {"micro.rows": rows, "load.gravity": size_gravity(sc, rows)}, mode="zip")
    else:
        points = study.expand(sc, {"micro.rows": rows})
    sres = study.run(points, out, func=crossover_point, jobs=jobs, scheduler=scheduler, workers=workers,
                     quiet=quiet, base=sc, figures=False)
    out = Path(out)
    by_size = {}
    for p in points:
        by_size.setdefault(int(p.values["micro.rows"]), []).append(
            study.read_result(out / study.POINTS_DIR / p.filename))
    table, profiles = [], []
    for r in rows:
        row, prof = size_entry(by_size[r])
        table.append(row)
        profiles.append(prof)
    if packing:
        m, c = sc.micro, sc.continuum
        params = cc.study_params(rows, float("nan"), float("nan"), _floor(sc), sc.slab.walls, sc.compare.width,
                                 sc.compare.kernel, _aspect(sc), sc.load.angle, "fe", c.target)
        params.update(network=f"{m.protocol} packing (friction {m.friction:g}, kn={m.kn:g}, kt={m.kt:g}, seed "
                              f"{m.seed}), F={sc.load.magnitude:g}, gravity {sc.load.gravity:g}, "
                              f"{c.model} continuum, {sc.compare.state or 'response'} state",
                      continuum_model=c.model, moduli=c.moduli, state=sc.compare.state or "response")
    else:
        kw = compare_args(sc)
        kw.pop("rows")
        params = cc.study_params(rows, kw["K1"], kw["K2"], kw["floor"], kw["walls"], kw["width"], kw["kernel"],
                                 kw["aspect"], kw["angle"], kw["continuum"], kw["rtol"], kw["disorder"], kw["cutoff"],
                                 kw["seed"], kw["disorder_kind"])
        params.update(moduli=kw["moduli"])
        if kw.get("one_sided"):
            params.update(one_sided=True, weight=kw["weight"])
            # the one-sided continuum's knobs each size was solved with (continuum.mesh, ...), where set
            c = sc.continuum
            params.update({f"continuum_{k}": getattr(c, k) for k, default in pipeline.ONE_SIDED_KNOBS
                           if getattr(c, k) != default})
        params.update({k: kw[k] for k in ("load_width", "load_fraction") if k in kw})
    params.update(n_seeds=max(len(v) for v in by_size.values()))
    result = cc.assemble(table, profiles, params, time.perf_counter() - t0)
    table = result.table
    err = np.array([t["err_floor"] for t in table])
    cross = None
    for i in range(len(table)):
        if np.all(err[i:] < threshold):
            cross = table[i]["rows"]
            break
    result.write_csv(out / "crossover.csv")
    study.write_text_atomic(result.summary() + "\n", out / "crossover.txt")
    figs = result.plot(out)
    if not packing and not kw.get("one_sided"):
        # the overlay figures draw a lattice of linear springs (compare.overlay); a one-sided
        # study has its own in slab run of the scene
        figs += overlay_figures(kw, rows, out)
    return CrossoverRun(result=result, study=sres, threshold=threshold, crossover_rows=cross,
                        figures=[Path(f) for f in figs])
