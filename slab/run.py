"""Execute a planned scene: call the continuum, micro and compare packages for exactly
the parts that :mod:`slab.plan` decided to build, and gather the results in one
:class:`xarray.Dataset` (the form a study stores per point).

Dataset layout (only the parts that were built are present)::

    coords   x_floor (continuum/coarse-grained floor profile), x_contact (floor contacts),
             gx, gz (bulk grid), component = sxx, szz, sxz, force_bin
    micro    micro_floor_fz (x_contact)          vertical force on the floor per contact
             micro_floor_szz (x_floor)           coarse-grained floor stress (1D, width w)
             micro_stress (gz, gx, component)    coarse-grained bulk stress
             force_hist (force_bin), force_bin_edges
             bond_x0, bond_z0, bond_x1, bond_z1, bond_force (bond)   for force chains
    continuum continuum_floor_szz (x_floor), continuum_floor_szz_at_contacts (x_contact),
             continuum_stress (gz, gx, component)
    scalars  floor_force_micro, floor_force_continuum, floor_peak_micro, floor_peak_continuum,
             floor_difference (max |micro - continuum| / max |continuum| on the floor,
             leaving out the 3 w next to the walls where the kernel is cut off),
             floor_l2_difference, bulk_difference, micro_residual, continuum_error_estimate,
             n_particles, n_bonds, n_open_bonds, time_micro, time_continuum, time_coarse_grain
    attrs    solver, mesh_size, element_order, n_elements, n_dofs, plan (the report), ...
"""

from __future__ import annotations

import dataclasses
import json
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.figures import save_figure as _save_pair
from .plan import Plan, gravity_per_particle, make_plan
from .scene import Scene

COMPONENTS = ("sxx", "szz", "sxz")


@dataclass
class RunResult:
    plan: Plan
    dataset: object
    figures: list = field(default_factory=list)
    wall_time: float = 0.0
    calls: dict = field(default_factory=dict)


def build_network(scene: Scene):
    import micro

    m = scene.micro
    return micro.triangular_lattice(m.columns, m.rows, K1=scene.material.K1, K2=scene.material.K2,
                                    disorder=m.disorder, cutoff=m.cutoff, seed=m.seed,
                                    disorder_kind=m.disorder_kind, layout=m.layout)


def micro_floor(scene: Scene):
    f = scene.floor
    if f.kind == "winkler":
        return f.build()
    return f.kind


def continuum_slab(scene: Scene, net=None):
    """The continuum slab of a scene: the network's equivalent slab when there is a
    network, else the scene's ``[slab]``."""
    from continuum import Slab

    if net is not None:
        import micro

        slab = micro.equivalent_slab(net, floor=micro_floor(scene), walls=scene.slab.walls)
        if scene.load.gravity:
            # the same total weight as the network's particles (each weighs
            # gravity * sqrt(3)/2), spread over the equivalent slab
            weight = net.positions.shape[0] * gravity_per_particle(scene.load.gravity)
            slab = dataclasses.replace(slab, gravity=weight / (slab.width * slab.height))
        return slab
    return Slab(width=scene.slab.width, height=scene.slab.height, material=scene.material.build(),
                floor=scene.floor.build(), walls=scene.slab.walls, gravity=scene.load.gravity)


def solve_continuum(cplan, slab, force):
    """Series or finite-element solution, as planned."""
    from continuum import series, solve

    if cplan.method == "series":
        rtol = min(cplan.rtol, 0.1) if cplan.rtol is not None else 1e-8
        return series.solve(slab, force, rtol=rtol)
    kw = {}
    if cplan.resolution is not None:
        kw["resolution"] = cplan.resolution
    if cplan.solver != "auto":
        kw["solver"] = cplan.solver
    return solve(slab, force, order=cplan.order, rtol=cplan.rtol, **kw)


def execute(plan: Plan, *, progress: bool = False) -> RunResult:
    """Run the plan; returns the dataset (no files written)."""
    import xarray as xr

    import sys

    from tqdm.auto import tqdm

    t_all = time.perf_counter()
    scene = plan.scene
    bulk = any(o in plan.outputs for o in ("bulk_fields", "overlay"))
    n_stages = (plan.micro is not None) + (plan.continuum is not None) + 1 + bulk
    bar = tqdm(total=n_stages, desc=f"run {scene.name}", unit="stage", disable=not progress, file=sys.stderr,
               bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}] {postfix}")
    data, coords, attrs, calls = {}, {}, {}, {}
    attrs["plan"] = plan.report()
    attrs["models_built"] = ",".join(p for p in ("micro", "continuum") if getattr(plan, p) is not None)
    solvers = []

    # ------------------------------------------------------------------ micro
    net = sol = None
    if plan.micro is not None:
        import micro

        t0 = time.perf_counter()
        net = build_network(scene)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", getattr(micro, "DroppedLoadWarning", UserWarning))
            if scene.load.kind == "compression":
                sol = micro.compress(net, strain=scene.load.strain)
                calls["micro.compress"] = 1
            else:
                sol = micro.solve(net, force=scene.load.magnitude, angle=scene.load.angle,
                                  floor=micro_floor(scene), walls=scene.slab.walls, one_sided=plan.micro.one_sided,
                                  gravity=gravity_per_particle(scene.load.gravity))
                calls["micro.solve"] = 1
        dropped = [str(w.message) for w in caught if "dropped" in str(w.message).lower()]
        if dropped:
            # e.g. a diluted network whose loaded particle is floppy: say so in the data
            attrs["micro_warning"] = dropped[0]
            data["micro_load_dropped"] = ((), 1.0)
        t_micro = time.perf_counter() - t0
        info = sol.info
        solvers.append(f"micro:{info.get('solver', '?')}")
        if isinstance(info.get("timings"), dict):
            attrs["micro_timings"] = json.dumps({k: float(v) for k, v in info["timings"].items()
                                                 if isinstance(v, (int, float))}, sort_keys=True)
        if scene.load.kind == "point":
            xc, fz = sol.floor_forces()
            coords["x_contact"] = ("x_contact", np.asarray(xc, float))
            data["micro_floor_fz"] = ("x_contact", np.asarray(fz, float))
            data["floor_force_micro"] = ((), float(np.sum(fz)))
        data["n_particles"] = ((), float(net.positions.shape[0]))
        data["n_bonds"] = ((), float(net.bonds.shape[0]))
        data["n_open_bonds"] = ((), float(np.count_nonzero(sol.open_bonds)))
        if "residual" in info:
            data["micro_residual"] = ((), float(info["residual"]))
        if plan.micro.active_set:
            attrs["active_set_iterations"] = int(info.get("iterations", 0))
        data["time_micro"] = ((), t_micro)
        bar.set_postfix_str("micro solved")
        bar.update(1)
        if "force_distribution" in plan.outputs:
            f = np.abs(np.asarray(sol.bond_forces, float))
            f = f[f > 1e-12 * max(f.max(initial=0.0), 1e-300)]
            mean = f.mean() if f.size else 1.0
            edges = np.linspace(0.0, 5.0, 51)
            hist, _ = np.histogram(f / mean, bins=edges)
            hist = hist / max(hist.sum(), 1) / np.diff(edges)  # density; zero when no force
            coords["force_bin"] = ("force_bin", 0.5 * (edges[1:] + edges[:-1]))
            data["force_hist"] = ("force_bin", hist.astype(float))
            data["force_mean"] = ((), float(mean))
        if "force_chains" in plan.outputs:
            b = np.asarray(net.bonds)
            p = np.asarray(net.positions, float)
            for name, arr in (("bond_x0", p[b[:, 0], 0]), ("bond_z0", p[b[:, 0], 1]), ("bond_x1", p[b[:, 1], 0]),
                              ("bond_z1", p[b[:, 1], 1]), ("bond_force", np.asarray(sol.bond_forces, float))):
                data[name] = ("bond", arr)

    # ------------------------------------------------------------------ continuum
    csol = slab = None
    if plan.continuum is not None or plan.coarse_grain is not None:
        slab = continuum_slab(scene, net) if (plan.continuum is not None or net is None) else None
    if plan.continuum is not None:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            csol = solve_continuum(plan.continuum, slab, scene.load.build())
        calls["continuum"] = 1
        t_cont = time.perf_counter() - t0
        data["time_continuum"] = ((), t_cont)
        info = getattr(csol, "info", {}) or {}
        if plan.continuum.method == "series":
            solvers.append("continuum:series")
            attrs["element_order"] = 0
            attrs["mesh_size"] = 0.0
            attrs["n_modes"] = int(info.get("n_modes", getattr(csol, "n_modes", 0)) or 0)
        else:
            solvers.append(f"continuum:fe/{info.get('solver', '?')}")
            attrs["element_order"] = int(info.get("order", plan.continuum.order))
            attrs["mesh_size"] = float(info.get("h_min", 0.0))
            attrs["mesh_size_max"] = float(info.get("h_max", 0.0))
            attrs["n_elements"] = int(info.get("n_elements", 0))
            attrs["n_dofs"] = int(info.get("n_dofs", 0))
            attrs["resolution"] = float(info.get("resolution", 0.0))
            if "levels" in info:
                attrs["continuum_levels"] = len(info["levels"])
        if isinstance(info.get("timings"), dict):
            attrs["continuum_timings"] = json.dumps({k: float(v) for k, v in info["timings"].items()
                                                     if isinstance(v, (int, float))}, sort_keys=True)
        est = getattr(csol, "error_estimate", None)
        if est is not None:
            data["continuum_error_estimate"] = ((), float(est))
        attrs["slab_width"] = float(slab.width)
        attrs["slab_height"] = float(slab.height)
        bar.set_postfix_str("continuum solved")
        bar.update(1)

    # ------------------------------------------------------------------ floor profiles
    L = slab.width if slab is not None else None
    want_floor = "floor_profile" in plan.outputs or "overlay" in plan.outputs
    if want_floor:
        if L is None and net is not None:
            pos = np.asarray(net.positions, float)
            L = float(pos[:, 0].max() - pos[:, 0].min() + 1.0)
        n = scene.compare.floor_points
        xf = np.linspace(-L / 2, L / 2, n)
        coords["x_floor"] = ("x_floor", xf)
        if csol is not None:
            szz = np.asarray(csol.floor_stress(xf), float)
            data["continuum_floor_szz"] = ("x_floor", szz)
            data["floor_force_continuum"] = ((), float(np.trapezoid(szz, xf)))
            data["floor_peak_continuum"] = ((), float(-szz.min()))
            if net is not None:
                xc = coords["x_contact"][1]
                data["continuum_floor_szz_at_contacts"] = ("x_contact", np.asarray(
                    csol.floor_stress(np.clip(xc, -L / 2, L / 2)), float))
        if sol is not None:
            from compare import coarse_grain as cgmod

            t0 = time.perf_counter()
            # a network's floor extends over its contacts; sample inside it
            ms = np.asarray(cgmod.floor_stress(sol, xf, width=scene.compare.width, kernel=scene.compare.kernel), float)
            calls["compare.floor_stress"] = 1
            data["micro_floor_szz"] = ("x_floor", ms)
            data["floor_peak_micro"] = ((), float(-ms.min()))
            data["time_coarse_grain"] = ((), time.perf_counter() - t0)
            if csol is not None:
                # compare where the smoothing kernel lies over the floor: within 3 w of a
                # wall it is cut off and the coarse-grained profile drops by construction
                cs = data["continuum_floor_szz"][1]
                band = np.abs(xf) <= L / 2 - 3 * scene.compare.width
                if band.sum() < 3:
                    band = np.ones_like(xf, dtype=bool)
                attrs["floor_compare_halfwidth"] = float(np.abs(xf[band]).max())
                scale = np.max(np.abs(cs))
                data["floor_difference"] = ((), float(np.max(np.abs(ms - cs)[band]) / scale))
                data["floor_l2_difference"] = ((), float(np.sqrt(np.trapezoid((ms - cs)[band] ** 2, xf[band])
                                                                 / np.trapezoid(cs[band] ** 2, xf[band]))))

    bar.set_postfix_str("floor profiles")
    bar.update(1)

    # ------------------------------------------------------------------ bulk fields
    if bulk:
        nx, nz = scene.compare.grid
        if sol is not None:
            from compare import coarse_grain as cgmod

            xmin, xmax, zmin, zmax = cgmod.domain(sol)
            gx = np.linspace(xmin, xmax, nx)
            gz = np.linspace(max(zmin, 0.0), zmax, nz)
        else:
            gx = np.linspace(-slab.width / 2, slab.width / 2, nx)
            gz = np.linspace(0.0, slab.height, nz)
        coords["gx"] = ("gx", gx)
        coords["gz"] = ("gz", gz)
        coords["component"] = ("component", np.array(COMPONENTS))
        if sol is not None and plan.coarse_grain is not None and plan.coarse_grain.grid is not None:
            from compare import coarse_grain as cgmod

            t0 = time.perf_counter()
            s = np.asarray(cgmod.coarse_grain_grid(sol, gx, gz, width=scene.compare.width,
                                                   kernel=scene.compare.kernel), float)
            calls["compare.coarse_grain_grid"] = 1
            data["micro_stress"] = (("gz", "gx", "component"), s)
            data["time_coarse_grain"] = ((), data.get("time_coarse_grain", ((), 0.0))[1]
                                         + time.perf_counter() - t0)
        if csol is not None:
            # the continuum floor is at the bottom-row centres of a network (micro.equivalent)
            z0 = float(np.min(np.asarray(net.positions)[:, 1])) if net is not None else 0.0
            attrs["continuum_z_offset"] = z0
            X, Z = np.meshgrid(np.clip(gx, -slab.width / 2, slab.width / 2), np.clip(gz - z0, 0.0, slab.height))
            pts = np.column_stack([X.ravel(), Z.ravel()])
            # the load point itself is singular: leave it out (NaN)
            at_load = (np.abs(pts[:, 0]) < 1e-9 * slab.width) & (pts[:, 1] > slab.height * (1 - 1e-9))
            cs = np.full((pts.shape[0], 3), np.nan)
            cs[~at_load] = np.asarray(csol.stress(pts[~at_load]), float)
            cs = cs.reshape(len(gz), len(gx), 3)
            data["continuum_stress"] = (("gz", "gx", "component"), cs)
            if "micro_stress" in data:
                # compare away from the load and the floor, where the kernel is whole
                w = scene.compare.width
                inner = (Z > 2 * w) & (Z < slab.height - 2 * w) & (np.abs(X) < slab.width / 2 - 2 * w)
                if inner.any():
                    ms = data["micro_stress"][1][..., 1][inner]
                    c = cs[..., 1][inner]
                    data["bulk_difference"] = ((), float(np.max(np.abs(ms - c)) / np.max(np.abs(c))))

        bar.set_postfix_str("bulk fields")
        bar.update(1)
    bar.close()

    attrs["solver"] = "+".join(solvers)
    attrs.setdefault("element_order", 0)
    attrs.setdefault("mesh_size", 0.0)
    ds = xr.Dataset({k: v for k, v in data.items()}, coords={k: v for k, v in coords.items()}, attrs=attrs)
    return RunResult(plan=plan, dataset=ds, wall_time=time.perf_counter() - t_all, calls=calls)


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
