"""Execute a planned scene: :func:`compare.pipeline.run` of the plan's pairing (exactly
the parts that :mod:`slab.plan` decided to build), gathered in one
:class:`xarray.Dataset` (the form a study stores per point).

Dataset layout (only the parts that were built are present; the continuum frame of
:mod:`micro.equivalent`: floor at the bottom-row centres, ``continuum_z_offset`` above
the network's floor)::

    coords   x_floor (floor profile), x_contact (floor contacts),
             gx, gz (bulk grid over the slab), component = sxx, szz, sxz, force_bin
    micro    micro_floor_fz (x_contact)          vertical force on the floor per contact
             micro_floor_szz (x_floor)           coarse-grained floor stress (1D, width w)
             micro_stress (gz, gx, component)    coarse-grained bulk stress
             force_hist (force_bin), force_mean  micro.distribution.force_distribution
             bond_x0, bond_z0, bond_x1, bond_z1, bond_force (bond)   for force chains
    continuum continuum_floor_szz (x_floor), continuum_floor_szz_at_contacts (x_contact),
             continuum_stress (gz, gx, component)  (NaN at the load point)
    scalars  floor_force_micro, floor_force_continuum, floor_peak_micro, floor_peak_continuum,
             err_floor, err_cg, err_bulk (the distances of compare.measures),
             micro_residual, continuum_error_estimate, n_particles, n_bonds, n_open_bonds,
             time_micro, time_continuum, time_coarse_grain
    attrs    solver, mesh_size, element_order, n_elements, n_dofs, plan (the report),
             pipeline_built, pipeline_skipped, ...
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from compare import measures, pipeline
from core.figures import save_figure as _save_pair

from .plan import Plan, make_plan
from .scene import Scene

COMPONENTS = ("sxx", "szz", "sxz")


@dataclass
class RunResult:
    plan: Plan
    dataset: object
    figures: list = field(default_factory=list)
    wall_time: float = 0.0
    calls: dict = field(default_factory=dict)
    paired: object = field(default=None, repr=False)


def _timings(info) -> str:
    return json.dumps({k: float(v) for k, v in info["timings"].items() if isinstance(v, (int, float))},
                      sort_keys=True)


def execute(plan: Plan, *, progress: bool = False) -> RunResult:
    """Run the plan (:func:`compare.pipeline.run` of ``plan.pairing``); returns the
    dataset (no files written)."""
    import xarray as xr
    from tqdm.auto import tqdm

    t_all = time.perf_counter()
    scene, pr = plan.scene, plan.pairing
    n_stages = (pr.micro is not None) * 2 + (pr.continuum is not None) + (pr.floor_points is not None) \
        + (pr.grid is not None) + len(pr.measures)
    bar = tqdm(total=n_stages, desc=f"run {scene.name}", unit="stage", disable=not progress, file=sys.stderr,
               bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}] {postfix}")

    def on_stage(name):
        bar.set_postfix_str(name)
        bar.update(1)

    res = pipeline.run(pr, on_stage=on_stage)
    bar.close()
    data, coords, attrs = {}, {}, {}
    attrs["plan"] = plan.report()
    attrs["models_built"] = ",".join(p for p in ("micro", "continuum") if getattr(plan, p) is not None)
    attrs["pipeline_built"] = ",".join(res.info["built"])
    attrs["pipeline_skipped"] = ",".join(res.info["skipped"])
    times = res.info["times"]
    net, sol, csol, slab = res.network, res.sol, res.continuum, res.slab

    if sol is not None:
        info = sol.info
        if "micro_warning" in res.info:
            # e.g. a diluted network whose loaded particle is floppy: say so in the data
            attrs["micro_warning"] = res.info["micro_warning"]
            data["micro_load_dropped"] = ((), 1.0)
        if isinstance(info.get("timings"), dict):
            attrs["micro_timings"] = _timings(info)
        data["n_particles"] = ((), float(net.positions.shape[0]))
        data["n_bonds"] = ((), float(net.bonds.shape[0]))
        data["n_open_bonds"] = ((), float(np.count_nonzero(sol.open_bonds)))
        if "residual" in info:
            data["micro_residual"] = ((), float(info["residual"]))
        if pr.micro is not None and pr.micro.active_set:
            attrs["active_set_iterations"] = int(info.get("iterations", 0))
        data["time_micro"] = ((), times.get("network", 0.0) + times["micro solution"])
        if pr.load.kind == "point":
            xc, fz = sol.floor_forces()
            coords["x_contact"] = ("x_contact", np.asarray(xc, float))
            data["micro_floor_fz"] = ("x_contact", np.asarray(fz, float))
            data["floor_force_micro"] = ((), float(np.sum(fz)))
        if res.distribution is not None:
            d = res.distribution
            coords["force_bin"] = ("force_bin", d.centres)
            data["force_hist"] = ("force_bin", d.density.astype(float))
            data["force_mean"] = ((), float(d.mean))
        if "force_chains" in plan.outputs:
            b = np.asarray(net.bonds)
            p = np.asarray(net.positions, float)
            for name, arr in (("bond_x0", p[b[:, 0], 0]), ("bond_z0", p[b[:, 0], 1]), ("bond_x1", p[b[:, 1], 0]),
                              ("bond_z1", p[b[:, 1], 1]), ("bond_force", np.asarray(sol.bond_forces, float))):
                data[name] = ("bond", arr)

    if csol is not None:
        data["time_continuum"] = ((), times["continuum solution"])
        info = getattr(csol, "info", {}) or {}
        if pr.continuum.method == "series":
            attrs["element_order"] = 0
            attrs["mesh_size"] = 0.0
            attrs["n_modes"] = int(info.get("n_modes", getattr(csol, "n_modes", 0)) or 0)
        else:
            attrs["element_order"] = int(info.get("order", pr.continuum.order))
            attrs["mesh_size"] = float(info.get("h_min", 0.0))
            attrs["mesh_size_max"] = float(info.get("h_max", 0.0))
            attrs["n_elements"] = int(info.get("n_elements", 0))
            attrs["n_dofs"] = int(info.get("n_dofs", 0))
            attrs["resolution"] = float(info.get("resolution", 0.0))
            if "levels" in info:
                attrs["continuum_levels"] = len(info["levels"])
        if isinstance(info.get("timings"), dict):
            attrs["continuum_timings"] = _timings(info)
        est = getattr(csol, "error_estimate", None)
        if est is not None:
            data["continuum_error_estimate"] = ((), float(est))
        attrs["slab_width"] = float(slab.width)
        attrs["slab_height"] = float(slab.height)

    fl = res.floor
    if fl:
        coords["x_floor"] = ("x_floor", fl["x"])
        if "continuum" in fl:
            szz = fl["continuum"]
            data["continuum_floor_szz"] = ("x_floor", szz)
            data["floor_force_continuum"] = ((), float(np.trapezoid(szz, fl["x"])))
            data["floor_peak_continuum"] = ((), float(-szz.min()))
        if "continuum_contact" in fl:
            data["continuum_floor_szz_at_contacts"] = ("x_contact", fl["continuum_contact"])
        if "micro" in fl:
            data["micro_floor_szz"] = ("x_floor", fl["micro"])
            data["floor_peak_micro"] = ((), float(-fl["micro"].min()))
    cg_time = times.get("floor profile", 0.0) if (fl and "micro" in fl) else 0.0
    if res.bulk:
        coords["gx"] = ("gx", res.bulk["x"])
        coords["gz"] = ("gz", res.bulk["z"])
        coords["component"] = ("component", np.array(COMPONENTS))
        attrs["continuum_z_offset"] = float(res.z0)
        if "micro" in res.bulk:
            data["micro_stress"] = (("gz", "gx", "component"), res.bulk["micro"])
            cg_time += times["bulk fields"]
        if "continuum" in res.bulk:
            data["continuum_stress"] = (("gz", "gx", "component"), res.bulk["continuum"])
    if cg_time:
        data["time_coarse_grain"] = ((), cg_time)
    for name, d in res.distances.items():
        data[name] = ((), float(d.value))
        attrs[f"{name}_definition"] = measures.DESCRIPTIONS[name]

    attrs["solver"] = "+".join(res.info["solvers"])
    attrs.setdefault("element_order", 0)
    attrs.setdefault("mesh_size", 0.0)
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    return RunResult(plan=plan, dataset=ds, wall_time=time.perf_counter() - t_all, calls=res.info["calls"],
                     paired=res)


def run_point(scene: Scene):
    """One study point: plan and execute ``scene``; the dataset (picklable function for
    the process pool and Dask workers)."""
    return execute(make_plan(scene)).dataset


# ----------------------------------------------------------------------------- figures
def save_figure(fig, out: Path, stem: str) -> list[Path]:
    return [Path(p) for p in _save_pair(fig, out, stem, dpi=130)]


def _g(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


def parameters(ds) -> str:
    """One line of the physical parameters of a run (from the scene stored in ``ds``), for
    figure titles: material, network size, floor, walls, load."""
    try:
        sc = json.loads(ds.attrs.get("scene_json", "{}"))
    except (TypeError, ValueError):
        return ""
    parts = []
    mat = sc.get("material", {})
    keys = {"lattice": ("K1", "K2"), "isotropic": ("E", "nu"),
            "orthotropic": ("C11", "C22", "C12", "C66")}.get(mat.get("kind"), ())
    if keys:
        parts.append(", ".join(f"{k}={_g(mat[k])}" for k in keys if k in mat))
    models = sc.get("scene", {}).get("models", [])
    mic = sc.get("micro")
    if mic and "micro" in models:
        desc = f"{mic.get('rows', '?')} rows"
        if mic.get("one_sided"):
            desc += ", one-sided"
        if mic.get("disorder"):
            desc += f", disorder {_g(mic['disorder'])}"
        parts.append(desc)
    fl = sc.get("floor", {})
    if fl:
        extra = ", ".join(f"{k}={_g(fl[k])}" for k in ("kn", "kt", "depth") if k in fl)
        parts.append(f"{fl.get('kind', '?')} floor" + (f" ({extra})" if extra else ""))
    walls = sc.get("slab", {}).get("walls")
    if walls:
        parts.append(f"{walls} walls")
    load = sc.get("load", {})
    if "angle" in load:
        parts.append(f"angle {_g(load['angle'])}" + r"$^\circ$")
    if load.get("gravity"):
        parts.append(f"g={_g(load['gravity'])}")
    return "; ".join(parts)


def figures(ds, out: Path, name: str = "run") -> list[Path]:
    """Figures of a run's dataset (PNG and PDF) for the outputs it holds; every title names
    the scene and its parameters."""
    from matplotlib.figure import Figure

    paths = []
    h = float(ds.attrs.get("slab_height", 1.0)) or 1.0
    params = parameters(ds)
    sub = f"\n{params}" if params else ""
    if "x_floor" in ds.coords and ("micro_floor_szz" in ds or "continuum_floor_szz" in ds):
        fig = Figure(figsize=(6, 4))
        ax = fig.add_subplot(111)
        if "micro_floor_fz" in ds:
            ax.plot(ds["x_contact"] / h, -h * ds["micro_floor_fz"], "k.", ms=4, label="micro: floor forces")
        if "micro_floor_szz" in ds:
            ax.plot(ds["x_floor"] / h, -h * ds["micro_floor_szz"], "C0-", label="micro: coarse-grained")
        if "continuum_floor_szz" in ds:
            ax.plot(ds["x_floor"] / h, -h * ds["continuum_floor_szz"], "C3--", label="continuum")
        ax.set_xlabel("x / h")
        ax.set_ylabel(r"$-h\,\sigma_{zz}(x, 0)$")
        ax.set_title(f"{name}: floor profile{sub}", fontsize=9 if sub else None)
        ax.legend(fontsize=8)
        fig.tight_layout()
        paths += save_figure(fig, out, "floor_profile")
    if "gx" in ds.coords and ("micro_stress" in ds or "continuum_stress" in ds):
        panels = [k for k in ("micro_stress", "continuum_stress") if k in ds]
        fig = Figure(figsize=(5 * len(panels), 3.9))
        fields = [-h * ds[k].sel(component="szz").values for k in panels]
        # one colour scale for every panel, so that micro and continuum compare by colour; the
        # point load is singular: clip its peak (and show the load point itself, where the
        # continuum field is undefined, at the top of the scale rather than as a hole)
        lo, hi = np.nanpercentile(np.concatenate([v.ravel() for v in fields]), [1, 97])
        if not hi > lo:
            hi = lo + 1e-12 * max(1.0, abs(lo))
        levels = np.linspace(lo, hi, 21)
        for i, (k, v) in enumerate(zip(panels, fields)):
            ax = fig.add_subplot(1, len(panels), i + 1)
            v = np.clip(np.where(np.isnan(v), hi, v), lo, hi)
            cs = ax.contourf(ds["gx"], ds["gz"], v, levels=levels, cmap="viridis")
            fig.colorbar(cs, ax=ax)
            ax.set_aspect("equal")
            ax.set_xlabel("x")
            ax.set_ylabel("z")
            ax.set_title(("micro (coarse-grained)" if k.startswith("micro") else "continuum") + r": $-h\sigma_{zz}$")
        fig.suptitle(f"{name}: bulk stress{sub}", fontsize=9)
        fig.tight_layout()
        paths += save_figure(fig, out, "bulk_fields")
    if "bond_force" in ds:
        from matplotlib.collections import LineCollection

        fig = Figure(figsize=(7, 4))
        ax = fig.add_subplot(111)
        f = -ds["bond_force"].values  # compression positive for drawing
        segs = np.stack([np.column_stack([ds["bond_x0"], ds["bond_z0"]]),
                         np.column_stack([ds["bond_x1"], ds["bond_z1"]])], axis=1)
        scale = np.max(np.abs(f)) or 1.0
        lc = LineCollection(segs, linewidths=0.2 + 4 * np.abs(f) / scale,
                            colors=np.where(f >= 0, "k", "r"))
        ax.add_collection(lc)
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set_xlabel("x / d")
        ax.set_ylabel("z / d")
        ax.set_title(f"{name}: force chains (black compression, red tension){sub}", fontsize=9)
        fig.tight_layout()
        paths += save_figure(fig, out, "force_chains")
    if "force_hist" in ds:
        fig = Figure(figsize=(5, 3.6))
        ax = fig.add_subplot(111)
        # empty bins have no logarithm: leave them out rather than draw a cliff to a floor value
        P = np.asarray(ds["force_hist"], dtype=float)
        seen = P > 0
        ax.semilogy(np.asarray(ds["force_bin"])[seen], P[seen], "o-", ms=3)
        ax.set_xlabel("|f| / <|f|>")
        ax.set_ylabel("P")
        ax.set_title(f"{name}: force distribution{sub}", fontsize=9)
        fig.tight_layout()
        paths += save_figure(fig, out, "force_distribution")
    return paths
