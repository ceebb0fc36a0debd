"""The tables of a study: one row per point (``table.csv``), the same as netCDF
(``table.nc``: a grid over the swept parameters when the sweep is a product), the
per-point profiles gathered into one dataset (``profiles.nc``), a text summary and the
study figures.

In the netCDF files a swept parameter is a coordinate named so that it can be used as an
attribute (``micro.rows`` -> ``ds.micro_rows``), its scene key path kept in the ``key``
attribute; every variable has ``units`` and ``long_name`` (:mod:`slab.study.variables`).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from compare.ensemble import mean_and_stderr, mean_profiles

from .. import __version__
from .errors import CorruptResult, StudyError
from .points import Point, product_axes
from .store import MANIFEST, POINTS_DIR, read_result, write_atomic, write_text_atomic
from .variables import describe, netcdf_name

#: Attributes of a point file that are results too (one value per point).
SCALAR_ATTRS = ("solver", "mesh_size", "element_order", "timing_wall_s", "timing_cpu_s", "warnings")


def scalars(ds) -> dict:
    """The scalar results of a point dataset (integers kept as integers)."""
    out = {}
    for name, v in ds.data_vars.items():
        if v.ndim == 0 and v.dtype.kind in "biuf":
            out[str(name)] = int(v.values) if v.dtype.kind in "biu" else float(v.values)
    for key in SCALAR_ATTRS:
        if key in ds.attrs and ds.attrs[key] != "":
            out.setdefault(key, ds.attrs[key])
    return out


def assemble_table(points: list[Point], results: dict):
    """One row per point: ``point`` id, the swept values, the scalar results."""
    import pandas as pd

    rows = []
    for p in points:
        row = {"point": p.id}
        row.update(p.values)
        row.update(scalars(results[p.id]))
        rows.append(row)
    return pd.DataFrame(rows)


def _names(columns, swept) -> dict:
    """``{column: netCDF name}``, refusing two columns that would get one name."""
    names = {c: netcdf_name(c) for c in columns}
    seen = {}
    for c, n in names.items():
        if n in seen:
            raise StudyError(f"table columns {seen[n]!r} and {c!r} would both be stored as {n!r}")
        seen[n] = c
    return names


def column_attrs(datasets) -> dict:
    """``{name: {"units", "long_name"}}`` of the scalar results, as the point datasets
    describe them (the first that does)."""
    out = {}
    for ds in datasets:
        for name, v in ds.data_vars.items():
            meta = {k: v.attrs[k] for k in ("units", "long_name") if k in v.attrs}
            if v.ndim == 0 and meta and str(name) not in out:
                out[str(name)] = meta
    return out


def table_dataset(df, swept: list, attrs: dict | None = None):
    """The study table as an :class:`xarray.Dataset`.

    When the rows are every combination of the swept values (a product sweep) the
    dataset is a grid: one dimension per swept parameter, its values sorted, every result
    an array over them, and the point ids in the variable ``point``.  Otherwise the
    dimension is ``point`` and the swept values are coordinates along it.  ``attrs``
    (from :func:`column_attrs`) describe the results; the others get the toolkit's own
    description (:func:`slab.study.variables.describe`).
    """

    swept = [k for k in swept if k in df.columns]
    names = _names(df.columns, swept)
    df = df.copy()
    for c in df.columns:
        if df[c].dtype == object:
            df[c] = df[c].astype(str)
    combos = df[swept].astype(str).agg("\x1f".join, axis=1) if swept else None
    counts = [df[k].nunique() for k in swept]
    grid = bool(swept) and combos.is_unique and int(np.prod(counts)) == len(df)
    if grid:
        ds = df.set_index(swept).to_xarray()
        layout = "grid"
    else:
        ds = df.set_index("point").to_xarray().set_coords(swept)
        layout = "points"
    ds = ds.rename({c: names[c] for c in list(ds.variables) if c in names and names[c] != c})
    attrs = attrs or {}
    for c, n in names.items():
        if n in ds.variables:
            ds[n].attrs.update(attrs.get(c) or describe(n, key=c if c in swept else None))
    ds.attrs.update({"package_version": __version__, "n_points": len(df), "layout": layout,
                     "swept": json.dumps(swept)})
    return ds


def write_table(df, out: Path, swept: list | None = None, attrs: dict | None = None):
    """``table.csv`` (one row per point, the scene key paths as column names) and
    ``table.nc`` (:func:`table_dataset`) in ``out``, both atomic."""
    write_text_atomic(df.to_csv(index=False), out / "table.csv")
    write_atomic(table_dataset(df, list(swept or []), attrs), out / "table.nc")


def gather(out, variables=None):
    """The profiles of every point of the study in ``out`` as one dataset.

    Parameters
    ----------
    out : path
        A study folder (its ``study.json`` lists the points; every point file is read
        and verified).
    variables : list of str, optional
        The variables to gather (default: every variable with a dimension).

    Returns
    -------
    xarray.Dataset
        On the grid of the swept parameters when the study is a product (else along
        ``point``).  A profile dimension whose coordinate values are the same for every
        point stays a coordinate; one that differs (``x_floor`` of different sizes)
        becomes a position index ``<dim>_index`` and its values the variable ``<dim>``
        over the points, padded with NaN where a point has fewer samples.
    """
    import xarray as xr

    out = Path(out)
    try:
        man = json.loads((out / MANIFEST).read_text())
    except (OSError, ValueError) as exc:
        raise StudyError(f"{out}: not a study folder ({MANIFEST} cannot be read: {exc})") from None
    ids = list(man["points"])
    order = man.get("sweep_order") or sorted({k for v in man["points"].values() for k in v})
    values = [{k: man["points"][i][k] for k in order if k in man["points"][i]} for i in ids]
    datasets, missing = [], []
    for i, v in zip(ids, values):
        try:
            datasets.append(read_result(out / POINTS_DIR / f"p-{i}.nc"))
        except CorruptResult as exc:
            missing.append(f"p-{i}.nc ({', '.join(f'{k}={x}' for k, x in v.items())}) {exc}")
    if missing:
        raise StudyError(f"{out}: {len(missing)} of {len(ids)} points are not available (re-run the study "
                         f"to complete it): " + "; ".join(missing[:3]))
    if variables is None:
        variables = sorted({str(v) for ds in datasets for v in ds.data_vars if ds[v].ndim >= 1})
    missing = [v for v in variables if not all(v in ds for ds in datasets)]
    if missing:
        raise StudyError(f"variables={missing}: not in every point of {out}")
    parts = [ds[variables] for ds in datasets]
    dims = sorted({str(d) for p in parts for d in p.dims})
    for d in dims:
        coords = [p[d].values if d in p.coords else None for p in parts]
        same = all(c is not None and c.shape == coords[0].shape and np.array_equal(c, coords[0]) for c in coords)
        if not same:
            parts = [_positional(p, d) for p in parts]
    for p, i in zip(parts, ids):
        p["point_id"] = ((), i)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = xr.concat(parts, dim="point", join="outer", fill_value=np.nan, coords="minimal",
                       compat="override", data_vars="all")
    ds.attrs = {}  # the first point's provenance is not the gathered dataset's
    swept = list(values[0]) if values else []
    axes = product_axes([Point(values=v, scene=None) for v in values])
    for k in swept:
        ds = ds.assign_coords({netcdf_name(k): ("point", [v[k] for v in values])})
    if axes is not None and swept:
        if len(swept) == 1:
            ds = ds.swap_dims(point=netcdf_name(swept[0])).sortby(netcdf_name(swept[0]))
        else:
            ds = ds.set_index(point=[netcdf_name(k) for k in swept]).unstack("point")
        ds = ds.rename_vars(point_id="point").transpose(*[netcdf_name(k) for k in swept], ...)
    else:
        ds = ds.drop_vars("point_id").assign_coords(point=ids)
    for k in swept:
        ds[netcdf_name(k)].attrs.update(describe(netcdf_name(k), key=k))
    for d in dims:
        if f"{d}_index" in ds.dims:
            ds[d].attrs["comment"] = f"NaN where a point has fewer than {ds.sizes[f'{d}_index']} samples"
            ds[f"{d}_index"].attrs.update(units="1", long_name=f"position in the {d} profile of a point")
    ds.attrs.update({"package_version": __version__, "n_points": len(ids), "swept": json.dumps(swept),
                     "layout": "grid" if axes is not None and swept else "points"})
    return ds


#: The profiles an ensemble averages: ``(variable, its coordinate)``.
ENSEMBLE_PROFILES = (("micro_floor_szz", "x_floor"), ("strong_fraction", "cut_depth"),
                     ("total_fraction", "cut_depth"), ("wall_fraction", "cut_depth"),
                     ("direction_strong", "direction"), ("direction_force_strong", "direction"))
#: Scalars of every point whose ensemble mean and standard error are given.
ENSEMBLE_SCALARS = ("strong_fraction_mean", "strong_share_lattice", "strong_share_30", "strong_force_share_lattice",
                    "strong_force_share_30", "floor_peak_micro",
                    "max_rotation", "max_rotation_far", "err_floor", "err_cg", "err_bulk")


def ensemble(datasets, seeds=None):
    """The ensemble of a seed sweep as one dataset (``ensemble.nc``).

    For every profile of :data:`ENSEMBLE_PROFILES` that all points have, the
    realisations interpolated onto a common grid (:func:`compare.ensemble.mean_profiles`:
    packings of different seeds have floor contacts and cuts at different places) as
    ``<var>`` (``micro_seed``, grid), and ``<var>_mean``, ``<var>_std``, ``<var>_stderr``
    (standard error of the mean), ``<var>_count`` on the grid; for every scalar of
    :data:`ENSEMBLE_SCALARS` the per-seed values and ``<name>_ensemble_mean``,
    ``<name>_ensemble_stderr``.
    """
    import xarray as xr

    seeds = list(range(len(datasets))) if seeds is None else list(seeds)
    data, coords = {}, {"micro_seed": ("micro_seed", np.asarray(seeds))}
    for var, coord in ENSEMBLE_PROFILES:
        if not datasets or not all(var in ds and coord in ds.variables for ds in datasets) or len(datasets) < 2:
            continue
        pm = mean_profiles([ds[coord].values for ds in datasets], [ds[var].values for ds in datasets])
        units, long_name = describe(var).get("units", "1"), describe(var).get("long_name", var)
        coords[coord] = (coord, pm.x, describe(coord))
        data[var] = (("micro_seed", coord), pm.samples, {"units": units, "long_name": f"{long_name} (per seed)"})
        for k, what in (("mean", "ensemble mean"), ("std", "standard deviation over the seeds"),
                        ("stderr", "standard error of the ensemble mean")):
            data[f"{var}_{k}"] = (coord, getattr(pm, k), {"units": units, "long_name": f"{long_name}: {what}"})
        data[f"{var}_count"] = (coord, pm.count.astype(np.int32), {"units": "1", "long_name": "seeds averaged"})
    for name in ENSEMBLE_SCALARS:
        if datasets and all(name in ds and ds[name].ndim == 0 for ds in datasets):
            vals = np.array([float(ds[name]) for ds in datasets])
            meta = describe(name)
            data[f"{name}_per_seed"] = ("micro_seed", vals, meta)
            m, _, se, _ = mean_and_stderr(vals[:, None])
            data[f"{name}_ensemble_mean"] = ((), float(m[0]), {**meta, "long_name": f"{meta.get('long_name', name)}: "
                                                                                    "ensemble mean"})
            data[f"{name}_ensemble_stderr"] = ((), float(se[0]), {**meta, "long_name": f"{meta.get('long_name', name)}"
                                                                                       ": standard error of the mean"})
    ds = xr.Dataset({k: xr.Variable(*v) for k, v in data.items()},
                    coords={k: xr.Variable(*v) for k, v in coords.items()})
    ds.attrs.update({"package_version": __version__, "n_points": len(datasets)})
    return ds


def _positional(p, d):
    """``p`` with dimension ``d`` replaced by a position index ``<d>_index`` (its
    coordinate values kept as the variable ``d``), so that profiles of different
    lengths line up by position."""
    if d not in p.dims:
        return p
    coord = p[d] if d in p.variables else None
    p = p.drop_vars(d) if coord is not None else p
    p = p.rename_dims({d: f"{d}_index"})
    if coord is not None:
        p[d] = (f"{d}_index", coord.values, dict(coord.attrs))
    return p.assign_coords({f"{d}_index": np.arange(p.sizes[f"{d}_index"])})


def summary(df, swept=None, max_rows: int = 40) -> str:
    """A text table of the study: the swept parameters, then the results that vary
    between points (constant columns are listed once underneath)."""
    import pandas as pd

    swept = [c for c in (swept or []) if c in df.columns]
    # the warnings' text is printed one line each by the command, not squeezed into the table
    rest = [c for c in df.columns if c not in swept and c not in ("point", "warnings")]
    varying = [c for c in rest if df[c].nunique(dropna=False) > 1]
    constant = [c for c in rest if c not in varying]
    with pd.option_context("display.max_columns", 14, "display.width", 160, "display.precision", 4):
        text = df[swept + varying].head(max_rows).to_string(index=False)
    if len(df) > max_rows:
        text += f"\n... {len(df) - max_rows} more rows in table.csv"
    if constant:
        text += "\nsame for every point: " + ", ".join(f"{c} = {df[c].iloc[0]}" for c in constant)
    return text
