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
             (these, the micro rotation and antisymmetric stress, and the distances are of
             the state laid on the continuum, attrs compare_state: "total", or "response",
             the loaded state less the resting state, against the weightless continuum --
             the default for packings; the bond and particle fields are the loaded state's)
             force_hist (force_bin), force_mean  micro.distribution.force_distribution
             bond_x0, bond_z0, bond_x1, bond_z1, bond_force, bond_open (bond)   for force chains
             (packings also bond_tangential, bond_radius0 (bond) and particle_x, particle_z,
             particle_radius, particle_rotation (particle))
             strong_fraction, total_fraction, wall_fraction, n_strong, n_crossing (cut: cut_z,
             cut_depth), direction_strong, direction_all (direction)   strong_forces
             micro_stress_szx (gz, gx)           a packing's stress is not symmetric:
                                                 micro_stress's sxz is the x-force through
                                                 horizontal lines, szx the z-force through
                                                 vertical lines; micro_stress_antisym
                                                 (gz, gx) = sxz - szx
             micro_rotation (gz, gx)             a packing's rotations coarse-grained (rad)
    continuum continuum_floor_szz (x_floor), continuum_floor_szz_at_contacts (x_contact),
             continuum_stress (gz, gx, component)  (NaN at the load point)
             a Cosserat continuum (continuum.model = "cosserat"): continuum_stress_szx,
             continuum_stress_antisym, continuum_rotation (its microrotation phi) (gz, gx)
    scalars  floor_force_micro, floor_force_continuum, floor_peak_micro, floor_peak_continuum,
             err_floor, err_cg, err_bulk (the distances of compare.measures),
             micro_residual, continuum_error_estimate, n_particles, n_bonds, n_open_bonds,
             load_width_micro (a lattice's point force spread over this many d; 0: its
             loaded particle alone), load_width_continuum (a one-sided continuum's load width,
             also attrs continuum_load_width, continuum_load_profile, continuum_mesh,
             continuum_intorder (the one-sided continuum's knobs as solved); attrs load_fraction:
             the scene's load.fraction, the width being load.fraction * h),
             micro_load_dropped, micro_dropped_load, time_micro, time_continuum, time_coarse_grain,
             n_warnings, accuracy_not_met (the model warnings, see warning_fields),
             strong_fraction_mean, strong_share_lattice, strong_share_30 (strong_forces; and
             of the force directions: direction_force_strong (direction),
             strong_force_share_lattice, strong_force_share_30),
             max_antisym_micro, max_antisym_continuum (max |sxz - szx| on the grid points
             of the err_bulk region: R = c + d from the load and the corners),
             rest_lateral_ratio, continuum_lateral_ratio (a response: sxx/szz of the resting
             state over the slab's centre, compare.measures.lateral_ratio, and the
             continuum's weight state C12/C22),
             packings: n_sticking, n_slipping, max_rotation (rad), max_rotation_x,
             max_rotation_depth (where, from the loaded particle), max_rotation_far
    attrs    compare_state, solver, mesh_size, element_order, n_elements, n_dofs, plan (the report),
             continuum_model, cosserat_lambda, _mu, _mu_c, _bending, _length, _coupling_number,
             _floor_rotation (a Cosserat continuum's moduli and floor condition),
             pipeline_built, pipeline_skipped, model_warnings, warnings, ...
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import micro
from compare import force_chains as fchains
from compare import measures, pipeline
from core import diagnostics
from core import figures as fs
from core.figures import save_figure as _save_pair
from micro import plots as mplots
from micro.friction import SLIP, STICK

from .plan import Plan, make_plan
from .scene import Scene

COMPONENTS = ("sxx", "szz", "sxz")
#: Chain directions (degrees from the horizontal) read from the strong-direction histogram:
#: the triangular lattice's, and the paper's oblique-load chains along +-30 and 90 degrees.
LATTICE_DIRECTIONS = (0.0, 60.0, -60.0)
OFF_LATTICE_DIRECTIONS = (30.0, -30.0, 90.0)
#: Rotations farther than this (d) from the loaded particle count as "away from the load".
NEAR_LOAD = 1.5


def _packing_scalars(data, pk, sol):
    """A packing solution's contact states and rotations: the largest rotation and where
    (from the loaded particle), the largest away from the load."""
    st = np.asarray(sol.state)
    data["n_sticking"] = ((), float(np.count_nonzero(st == STICK)))
    data["n_slipping"] = ((), float(np.count_nonzero(st == SLIP)))
    rot = np.abs(np.asarray(sol.rotations, float))
    # from the load point (a rearranged packing's: where its loaded disk rested, Packing.load_x)
    p = np.asarray(pk.positions, float) - [pk.load_x, float(pk.positions[sol.load_particle, 1])]
    k = int(np.argmax(rot))
    data["max_rotation"] = ((), float(rot[k]))
    # no rotation at all (frictionless, at rest): there is no "where"
    data["max_rotation_x"] = ((), float(p[k, 0]) if rot[k] > 0 else float("nan"))
    data["max_rotation_depth"] = ((), float(-p[k, 1]) + 0.0 if rot[k] > 0 else float("nan"))  # no "-0"
    far = np.hypot(p[:, 0], p[:, 1]) > NEAR_LOAD
    data["max_rotation_far"] = ((), float(rot[far].max(initial=0.0)))


def _mark_moved(ax, ds):
    """Ring the disks a rearranged state moved beyond ``micro.relax.MOVED`` (dashed rings,
    in the legend), so that the figure says what the engine rearranged."""
    if "particle_moved" not in ds:
        return
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    moved = np.flatnonzero(ds["particle_moved"].values > micro.relax.MOVED)
    x, z, r = (ds[v].values[moved] for v in ("particle_x", "particle_z", "particle_radius"))
    rings = PatchCollection([Circle((a, b), c) for a, b, c in zip(x, z, r)], facecolor="none",
                            edgecolor="tab:orange", linewidth=0.9, linestyle="--", zorder=5)
    ax.add_collection(rings)
    from matplotlib.lines import Line2D

    forces = ax.get_legend()
    if forces is not None:
        ax.add_artist(forces)  # keep the force legend beside the new one
        # add_artist clips it to the axes, which drops it from the tight bounding box of the
        # saved figure: the legend beside the axes was cut off
        forces.set_clip_on(False)
    ax.legend(handles=[Line2D([], [], marker="o", mfc="none", mec="tab:orange", ls="none",
                              label=f"moved > {micro.relax.MOVED:g} d by the engine ({len(moved)} disks)")],
              fontsize=7, loc="lower right")


def _rearranged_fields(data, attrs, re):
    """A load handed to the engine (``micro.on_instability = "engine"``,
    :func:`compare.pipeline.rearranged_solution`): what rearranged."""
    for name, value in (("rearranged_from", re["from"]), ("rearranged_load_factor", re["load_factor"]),
                        ("engine_at_rest", float(re["at_rest"])), ("n_moved", float(len(re["moved"]))),
                        ("max_moved", float(np.max(re["distance"], initial=0.0))),
                        ("contacts_kept", float(re["kept"])), ("contacts_lost", float(re["lost"])),
                        ("contacts_gained", float(re["gained"])), ("time_engine", re["wall_time"]),
                        ("handover_force_change", re["handover"]["force_change"])):
        data[name] = ((), float(value))
    data["particle_moved"] = ("particle", np.asarray(re["distance"], float))
    attrs["rearrangement"] = re["report"]
    if re["reason"]:
        attrs["rearrangement_not_at_rest"] = str(re["reason"])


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


def execute(plan: Plan, *, progress: bool = False, warned: list | None = None) -> RunResult:
    """Run the plan (:func:`compare.pipeline.run` of ``plan.pairing``); returns the
    dataset (no files written).

    The model warnings of the solves are not warned but recorded in the dataset
    (:func:`warning_fields`), after ``warned`` (records of warnings raised while the plan
    was made, e.g. a near-singular material of the scene's own slab)."""
    import xarray as xr
    from tqdm.auto import tqdm

    t_all = time.perf_counter()
    scene, pr = plan.scene, plan.pairing
    n_stages = (pr.micro is not None) * 2 + (pr.continuum is not None) + (pr.floor_points is not None) \
        + (pr.grid is not None) + len(pr.measures) + bool(pr.strong_forces and pr.micro is not None)
    bar = tqdm(total=n_stages, desc=f"run {scene.name}", unit="stage", disable=not progress, file=sys.stderr,
               bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}] {postfix}")

    def on_stage(name):
        bar.set_postfix_str(name)
        bar.update(1)

    res = pipeline.run(pr, on_stage=on_stage, warn=False)
    bar.close()
    data, coords, attrs = {}, {}, {}
    wdata, wattrs = warning_fields(list(warned or []) + res.info["warnings"])
    data.update(wdata)
    attrs.update(wattrs)
    attrs["plan"] = plan.report()
    attrs["models_built"] = ",".join(p for p in ("micro", "continuum") if getattr(plan, p) is not None)
    attrs["pipeline_built"] = ",".join(res.info["built"])
    attrs["pipeline_skipped"] = ",".join(res.info["skipped"])
    attrs["compare_state"] = res.info["state"]
    if scene.load.fraction is not None:
        attrs["load_fraction"] = float(scene.load.fraction)
    if "lateral_ratio" in res.info:
        data["rest_lateral_ratio"] = ((), float(res.info["lateral_ratio"]["rest"]))
        data["continuum_lateral_ratio"] = ((), float(res.info["lateral_ratio"]["continuum"]))
    times = res.info["times"]
    net, sol, csol, slab = res.network, res.sol, res.continuum, res.slab
    rearranged = sol.info.get("rearranged") if sol is not None else None
    if rearranged is not None:
        # the engine's state: its disks and contacts are the rearranged packing's
        net = sol.network
        _rearranged_fields(data, attrs, rearranged)

    if sol is not None:
        info = sol.info
        if "micro_warning" in res.info:
            # e.g. a diluted network whose loaded particle is floppy: say so in the data
            attrs["micro_warning"] = res.info["micro_warning"]
        data["micro_load_dropped"] = ((), float("micro_warning" in res.info))
        data["micro_dropped_load"] = ((), float(info.get("dropped_load", 0.0)))
        if isinstance(info.get("timings"), dict):
            attrs["micro_timings"] = _timings(info)
        data["n_particles"] = ((), float(net.positions.shape[0]))
        data["n_bonds"] = ((), float(net.bonds.shape[0]))
        data["n_open_bonds"] = ((), float(np.count_nonzero(sol.open_bonds)))
        if "load_width" in info and pr.load.kind == "point":
            # the width the network's point force was spread over (0: its loaded particle alone)
            data["load_width_micro"] = ((), float(info["load_width"]))
        if "residual" in info:
            data["micro_residual"] = ((), float(info["residual"]))
        if pr.micro is not None and pr.micro.active_set:
            attrs["active_set_iterations"] = int(info.get("iterations", 0))
        data["time_micro"] = ((), times.get("network", 0.0) + times["micro solution"])
        if pr.load.kind == "point":
            # in the state laid on the continuum (the response: the rest's floor forces taken off)
            xc, fz = res.compared.floor_forces()
            coords["x_contact"] = ("x_contact", np.asarray(xc, float))
            data["micro_floor_fz"] = ("x_contact", np.asarray(fz, float))
            data["floor_force_micro"] = ((), float(np.sum(fz)))
        if res.distribution is not None:
            d = res.distribution
            coords["force_bin"] = ("force_bin", d.centres)
            data["force_hist"] = ("force_bin", d.density.astype(float))
            data["force_mean"] = ((), float(d.mean))
        packing = isinstance(net, micro.Packing)
        if packing:
            _packing_scalars(data, net, sol)
        if "force_chains" in plan.outputs:
            b = np.asarray(net.bonds)
            p = np.asarray(net.positions, float)
            for name, arr in (("bond_x0", p[b[:, 0], 0]), ("bond_z0", p[b[:, 0], 1]), ("bond_x1", p[b[:, 1], 0]),
                              ("bond_z1", p[b[:, 1], 1]), ("bond_force", np.asarray(sol.bond_forces, float)),
                              ("bond_open", np.asarray(sol.open_bonds, float))):
                data[name] = ("bond", arr)
            if packing:
                data["bond_tangential"] = ("bond", np.asarray(sol.tangential_forces, float))
                data["bond_radius0"] = ("bond", np.asarray(net.radius, float)[b[:, 0]])
                for name, arr in (("particle_x", p[:, 0]), ("particle_z", p[:, 1]),
                                  ("particle_radius", np.asarray(net.radius, float)),
                                  ("particle_rotation", np.asarray(sol.rotations, float))):
                    data[name] = ("particle", arr)
        if res.strong is not None:
            ff, dh = res.strong, res.directions
            coords["cut_z"] = ("cut", ff.z)
            coords["cut_depth"] = ("cut", ff.depth)
            for name, arr in (("strong_fraction", ff.strong), ("total_fraction", ff.total),
                              ("wall_fraction", ff.wall), ("n_strong", ff.n_strong.astype(float)),
                              ("n_crossing", ff.n_crossing.astype(float))):
                data[name] = ("cut", np.asarray(arr, float))
            data["strong_fraction_mean"] = ((), ff.mean_strong())
            coords["direction"] = ("direction", dh.centres)
            data["direction_strong"] = ("direction", dh.strong)
            data["direction_all"] = ("direction", dh.all)
            data["strong_share_lattice"] = ((), dh.share_near(LATTICE_DIRECTIONS))
            data["strong_share_30"] = ((), dh.share_near(OFF_LATTICE_DIRECTIONS))
            fh = res.force_directions
            data["direction_force_strong"] = ("direction", fh.strong)
            data["strong_force_share_lattice"] = ((), fh.share_near(LATTICE_DIRECTIONS))
            data["strong_force_share_30"] = ((), fh.share_near(OFF_LATTICE_DIRECTIONS))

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
            spread = info.get("load")
            # a one-sided continuum's load is spread over a width (continuum.one_sided); the
            # pairing's slab may be one-sided while its continuum (a Cosserat slab) is not
            if isinstance(spread, dict) and "width" in spread:
                attrs["continuum_load_width"] = float(spread["width"])
                attrs["continuum_load_profile"] = str(spread["profile"])
                data["load_width_continuum"] = ((), float(spread["width"]))
                # the one-sided continuum's knobs as solved (continuum.mesh, continuum.intorder)
                attrs["continuum_mesh"] = str(info.get("mesh_family", "graded"))
                attrs["continuum_intorder"] = str(info.get("intorder"))
        if isinstance(info.get("timings"), dict):
            attrs["continuum_timings"] = _timings(info)
        est = getattr(csol, "error_estimate", None)
        if est is not None:
            data["continuum_error_estimate"] = ((), float(est))
        attrs["slab_width"] = float(slab.width)
        attrs["slab_height"] = float(slab.height)
        attrs["continuum_model"] = pr.continuum.model
        if pr.continuum.model == "cosserat":
            m = slab.material
            attrs.update(cosserat_lambda=float(m.lam), cosserat_mu=float(m.mu), cosserat_mu_c=float(m.mu_c),
                         cosserat_bending=float(m.bending), cosserat_length=float(m.length),
                         cosserat_coupling_number=float(m.coupling_number),
                         cosserat_floor_rotation=str(info.get("floor_rotation", pr.continuum.floor_rotation)))

    fl = res.floor
    if fl:
        coords["x_floor"] = ("x_floor", fl["x"])
        if "continuum" in fl:
            szz = fl["continuum"]
            data["continuum_floor_szz"] = ("x_floor", szz)
            # from the solution's own reactions (exact), not a quadrature of the sampled profile
            data["floor_force_continuum"] = ((), float(csol.floor_force))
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
        # the largest antisymmetric stress in the bulk measure's region (away from the load,
        # where the continuum's is singular, and from the corners)
        keep = (measures.bulk_mask(slab, res.bulk["x"], res.bulk["z"], pr.coarse_grain.width,
                                   pr.coarse_grain.kernel)[0] if slab is not None and pr.coarse_grain is not None
                else np.ones((len(res.bulk["z"]), len(res.bulk["x"])), dtype=bool))

        def bulk_max(a):
            a = np.abs(a[keep])
            return float(np.nanmax(a)) if np.any(np.isfinite(a)) else float("nan")

        if "micro_szx" in res.bulk:
            data["micro_stress_szx"] = (("gz", "gx"), res.bulk["micro_szx"])
            asym = res.bulk["micro"][..., 2] - res.bulk["micro_szx"]
            data["micro_stress_antisym"] = (("gz", "gx"), asym)
            data["max_antisym_micro"] = ((), bulk_max(asym))
        if "micro_rotation" in res.bulk:
            data["micro_rotation"] = (("gz", "gx"), res.bulk["micro_rotation"])
        if "continuum" in res.bulk:
            data["continuum_stress"] = (("gz", "gx", "component"), res.bulk["continuum"])
        if "continuum_szx" in res.bulk:
            data["continuum_stress_szx"] = (("gz", "gx"), res.bulk["continuum_szx"])
            asym = res.bulk["continuum"][..., 2] - res.bulk["continuum_szx"]
            data["continuum_stress_antisym"] = (("gz", "gx"), asym)
            data["max_antisym_continuum"] = ((), bulk_max(asym))
        if "continuum_rotation" in res.bulk:
            data["continuum_rotation"] = (("gz", "gx"), res.bulk["continuum_rotation"])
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
    the process pool and Dask workers), its model warnings recorded in it."""
    warned = []
    with diagnostics.recording(warned, "plan", reemit=False):
        plan = make_plan(scene)
    return execute(plan, warned=warned).dataset


def warning_fields(records: list) -> tuple[dict, dict]:
    """The model warnings of a run as dataset fields: ``(data, attrs)``.

    ``data``: ``n_warnings`` (how many), ``accuracy_not_met`` (1 when one of them is an
    :class:`core.diagnostics.AccuracyWarning`: the requested accuracy was not reached;
    a dropped load is ``micro_load_dropped``); ``attrs``:
    ``model_warnings`` (the records as JSON: category, message, stage, accuracy) and, when
    there are any, ``warnings`` (one line each, ``Category: message``, joined by ``" | "``:
    a column of the study table)."""
    recs = [dict(r) for r in records]
    data = {"n_warnings": ((), float(len(recs))),
            "accuracy_not_met": ((), float(any(r["accuracy"] for r in recs)))}
    attrs = {"model_warnings": json.dumps(recs)}
    if recs:
        attrs["warnings"] = " | ".join(f"{r['category']}: {r['message']}" for r in recs)
    return data, attrs


def warning_records(ds) -> list:
    """The model-warning records stored in a result dataset (:func:`warning_fields`);
    ``[]`` for files written before they were recorded."""
    try:
        recs = json.loads(ds.attrs.get("model_warnings", "[]") or "[]")
    except (TypeError, ValueError):
        return []
    return [r for r in recs if isinstance(r, dict) and {"category", "message"} <= set(r)]


# ----------------------------------------------------------------------------- figures
def save_figure(fig, out: Path, stem: str) -> list[Path]:
    return [Path(p) for p in _save_pair(fig, out, stem, dpi=130)]


def _g(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


def parameters(ds) -> str:
    """One line of the physical parameters of a run (from the scene stored in ``ds``), for
    figure titles: material, network size, floor, walls, load."""
    sc = _scene(ds)
    if not sc:
        return ""
    parts = []
    mat = sc.get("material", {})
    keys = {"lattice": ("K1", "K2"), "isotropic": ("E", "nu"),
            "orthotropic": ("C11", "C22", "C12", "C66"),
            "cosserat": ("E", "nu", "mu_c", "length")}.get(mat.get("kind"), ())
    if keys:
        parts.append(", ".join(f"{k}={_g(mat[k])}" for k in keys if k in mat))
    models = sc.get("scene", {}).get("models", [])
    mic = sc.get("micro")
    if mic and "micro" in models and mic.get("kind") == "packing":
        parts.append(f"{mic.get('protocol')} packing {mic.get('columns')} x {mic.get('rows')}, "
                     f"polydispersity {_g(mic.get('polydispersity'))}, mu={_g(mic.get('friction'))}, "
                     f"mu_wall={_g(mic.get('wall_friction'))}, seed {mic.get('seed')}")
    elif mic and "micro" in models:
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
    if "angle" in load and load.get("magnitude", 1.0):
        F = float(load.get("magnitude", 1.0))
        parts.append(f"angle {_g(load['angle'])}" + r"$^\circ$" + (f", F={_g(F)}" if F != 1.0 else ""))
    if "width" in load:
        parts.append(f"load spread over {_g(load['width'])} d")
    if "fraction" in load:
        parts.append(f"load spread over {_g(load['fraction'])} h")
    if load.get("top_force"):
        parts.append(f"{_g(load['top_force'])} per top disk")
    if load.get("kind") == "rest":
        parts.append("at rest under its own load")
    if load.get("gravity"):
        parts.append(f"g={_g(load['gravity'])}")
    cont = sc.get("continuum") or {}
    knobs = [f"{cont['load_profile']} load" if "load_profile" in cont else "",
             f"{cont['mesh']} mesh" if "mesh" in cont else "",
             f"intorder {cont['intorder']}" if "intorder" in cont else ""]
    if any(knobs):
        # the one-sided continuum's knobs (the defaults are left out of the scene's content)
        parts.append("continuum: " + ", ".join(k for k in knobs if k))
    # the state compared, as run
    if ds.attrs.get("compare_state", sc.get("compare", {}).get("state")) == "response":
        parts.append("load response (rest subtracted)")
    if "rearranged_from" in ds:
        parts.append(f"rearranged in LAMMPS from {float(ds['rearranged_from']):.3g} F"
                     + ("" if float(ds["engine_at_rest"]) else
                        f", NOT at rest beyond {float(ds['rearranged_load_factor']):.3g} F"))
    return "; ".join(parts)


def _wrapped(params: str, width: int = 100) -> str:
    """The parameter line of a title broken at its ``"; "`` separators into lines of about
    ``width`` characters (a long line would shrink the figure's axes to fit it)."""
    lines = [""]
    for part in params.split("; "):
        if lines[-1] and len(lines[-1]) + 2 + len(part) > width:
            lines.append(part)
        else:
            lines[-1] = f"{lines[-1]}; {part}" if lines[-1] else part
    return "\n".join(lines)


def _edges(centres):
    """Bin edges of equal bins with these centres."""
    c = np.asarray(centres, float)
    w = c[1] - c[0] if c.size > 1 else 1.0
    return np.concatenate([c - 0.5 * w, [c[-1] + 0.5 * w]])


def _scene(ds) -> dict:
    try:
        return json.loads(ds.attrs.get("scene_json", "{}"))
    except (TypeError, ValueError):
        return {}


def _units(ds):
    """How the figures scale forces and stresses: ``(force, force_unit, stress_unit)``.

    Under a point force ``F`` (with or without gravity, whose weights are given in the
    same unit) every force is drawn in units of ``F`` and every stress (a force per unit
    length in 2D) as ``sigma h / F``, in units of ``F/h``.  A prescribed compression has
    no force scale: forces in spring constant times diameter (``K d``), stresses in ``K``."""
    load = _scene(ds).get("load", {})
    F = float(load.get("magnitude", 1.0) or 0.0)
    if load.get("kind", "point") == "point" and F > 0:
        return F, "F", "F/h"
    if load.get("kind") == "rest":
        # a packing's own load: forces in mean particle weights (the unit of kn and pressure)
        return 1.0, "mg", "mg/d"
    top = float(load.get("top_force", 0.0) or 0.0)
    if top > 0:
        # a uniform load f on the top-layer disks (about one per d): stresses in f/d
        return top, "f", "f/d"
    return 1.0, "K d", "K"


def _rotation_figure(ds, out, name, sub, h, k, stress_unit) -> list:
    """The rotation fields and the antisymmetric stresses, micro beside continuum (rows), on
    one symmetric colour scale per row (98th percentile of |value|: the load point is
    singular in the continuum)."""
    xh, zh = ds["gx"].values / h, ds["gz"].values / h
    rows = [("rotation", [("micro_rotation", "micro: disks' rotations, coarse-grained"),
                          ("continuum_rotation", r"continuum: Cosserat $\varphi$")], 1e3,
             "rotation [mrad], counter-clockwise"),
            ("antisym", [("micro_stress_antisym", "micro: coarse-grained"),
                         ("continuum_stress_antisym", "continuum (Cosserat)")], k,
             rf"$\sigma_{{xz}} - \sigma_{{zx}}$  [{stress_unit}]")]
    rows = [(r, [(v, t) for v, t in panels if v in ds], f, lab) for r, panels, f, lab in rows]
    rows = [r for r in rows if r[1]]
    ncol = max(len(r[1]) for r in rows)
    fig = fs.new_figure((4.6 * ncol + 0.8, 3.2 * len(rows)), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(rows), ncol, squeeze=False))
    for i, (_, panels, factor, label) in enumerate(rows):
        fields = [factor * ds[v].values for v, _ in panels]
        finite = np.concatenate([f[np.isfinite(f)].ravel() for f in fields])
        q = float(np.percentile(np.abs(finite), 98)) if finite.size else 1.0
        scale = fs.colour_scale(*fields, lower=-(q or 1.0), upper=q or 1.0, symmetric=True)
        drawn = None
        for j, ((_, title), v) in enumerate(zip(panels, fields)):
            ax = axes[i, j]
            drawn = fs.contour_map(ax, xh, zh, np.where(np.isnan(v), 0.0, v), scale)
            ax.set_aspect("equal")
            ax.set_xlabel(fs.axis_label("x", "h"))
            ax.set_ylabel(fs.axis_label("z", "h"))
            ax.set_title(title, fontsize=fs.TITLE_SIZE)
        for j in range(len(panels), ncol):
            axes[i, j].set_visible(False)
        fs.colour_bar(fig, drawn, scale, ax=list(axes[i, :len(panels)]), shrink=0.9, label=label)
    fig.suptitle(f"{name}: rotations and antisymmetric stress{sub}", fontsize=fs.TITLE_SIZE)
    return save_figure(fig, out, "rotation_fields")


def figures(ds, out: Path, name: str = "run") -> list[Path]:
    """Figures of a run's dataset (PNG and PDF) for the outputs it holds, in the
    toolkit's style (:mod:`core.figures`); every title names the scene and its parameters.

    ``floor_profile``: ``-sigma_zz(x, 0)`` against ``x/h`` (micro floor forces per unit
    length as points, coarse-grained micro and continuum curves); ``bulk_fields``: maps
    of ``-sigma_zz`` (micro, continuum, their difference) against ``x/h``, ``z/h`` on one
    colour scale; ``force_chains``: the bond forces (:func:`micro.plots.draw_forces`);
    ``force_distribution``: ``P(|f|/<|f|>)``; a packing's bulk fields (and a Cosserat
    continuum's) also ``rotation_fields``: the rotation (micro coarse-grained, continuum
    ``phi``, mrad) and the antisymmetric stress ``sxz - szx`` of both, on symmetric scales."""
    paths = []
    h = float(ds.attrs.get("slab_height", 1.0)) or 1.0
    F, force_unit, stress_unit = _units(ds)
    k = {"F/h": h / F, "f/d": 1.0 / F}.get(stress_unit, 1.0)  # stress drawn: -k sigma
    params = parameters(ds)
    sub = f"\n{_wrapped(params)}" if params else ""
    if "x_floor" in ds.coords and ("micro_floor_szz" in ds or "continuum_floor_szz" in ds):
        fig = fs.new_figure((6.4, 4.4))
        ax = fig.add_subplot(111)
        if "continuum_floor_szz" in ds:
            ax.plot(ds["x_floor"] / h, -k * ds["continuum_floor_szz"], **fs.style("continuum"), label="continuum")
        if "micro_floor_fz" in ds:
            # contacts one diameter apart: a force per contact is a force per unit length d
            ax.plot(ds["x_contact"] / h, -k * ds["micro_floor_fz"], **fs.style("micro"),
                    label="micro: floor force per unit length")
        if "micro_floor_szz" in ds:
            w = _scene(ds).get("compare", {}).get("width")
            ax.plot(ds["x_floor"] / h, -k * ds["micro_floor_szz"], **fs.style("coarse_grained", 0),
                    label="micro: coarse-grained" + (f", w = {w:g} d" if isinstance(w, (int, float)) else ""))
        ax.axhline(0.0, color="0.7", lw=0.6)
        ax.set_xlabel(fs.axis_label("x", "h"))
        ax.set_ylabel(fs.stress_label(floor=True, unit=stress_unit))
        ax.set_title(f"{name}: floor profile{sub}", fontsize=fs.TITLE_SIZE)
        ax.grid(True, alpha=0.3)
        fs.legend(ax)
        paths += save_figure(fig, out, "floor_profile")
    if "gx" in ds.coords and ("micro_stress" in ds or "continuum_stress" in ds):
        panels = [v for v in ("micro_stress", "continuum_stress") if v in ds]
        fields = [-k * ds[v].sel(component="szz").values for v in panels]
        # one colour scale for both fields, so that micro and continuum compare by colour;
        # the point load is singular: clip its peak (the colour bar's arrow says so) and show
        # the load point itself, where the continuum is undefined, at the top of the scale
        scale = fs.colour_scale(*fields, upper=float(np.nanpercentile(np.concatenate(
            [v.ravel() for v in fields]), 97)))
        names = {"micro_stress": "micro (coarse-grained)", "continuum_stress": "continuum"}
        if len(fields) == 2:
            panels.append("difference")
            fields.append(fields[0] - fields[1])
            q = float(np.nanpercentile(np.abs(fields[2]), 98))
            dscale = fs.colour_scale(fields[2], lower=-q, upper=q, symmetric=True)
            names["difference"] = "difference micro - continuum"
        fig = fs.new_figure((4.6 * len(panels) + 0.8, 3.6), layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, len(panels), sharey=True))
        xh, zh = ds["gx"].values / h, ds["gz"].values / h  # the continuum frame
        drawn = {}
        for ax, key, v in zip(axes, panels, fields):
            sc = dscale if key == "difference" else scale
            if key != "difference":
                v = np.where(np.isnan(v), sc.vmax, v)
            drawn[key] = (fs.contour_map(ax, xh, zh, v, sc), sc)
            ax.set_aspect("equal")
            ax.set_xlabel(fs.axis_label("x", "h"))
            ax.set_title(names[key], fontsize=fs.TITLE_SIZE)
        axes[0].set_ylabel(fs.axis_label("z", "h"))
        field_axes = [a for a, key in zip(axes, panels) if key != "difference"]
        fs.colour_bar(fig, drawn[panels[0]][0], scale, ax=field_axes, shrink=0.9,
                      label=fs.stress_label(unit=stress_unit))
        if "difference" in drawn:
            fs.colour_bar(fig, drawn["difference"][0], dscale, ax=axes[-1], shrink=0.9,
                          label=rf"$\Delta(-\sigma_{{zz}})$  [{stress_unit}]")
        fig.suptitle(f"{name}: bulk stress{sub}", fontsize=fs.TITLE_SIZE)
        paths += save_figure(fig, out, "bulk_fields")
    if "gx" in ds.coords and any(v in ds for v in ("micro_rotation", "continuum_rotation",
                                                    "micro_stress_antisym", "continuum_stress_antisym")):
        paths += _rotation_figure(ds, out, name, sub, h, k, stress_unit)
    if "bond_force" in ds:
        fig = fs.new_figure((8.5, 4.4))
        ax = fig.add_subplot(111)
        segs = np.stack([np.column_stack([ds["bond_x0"], ds["bond_z0"]]),
                         np.column_stack([ds["bond_x1"], ds["bond_z1"]])], axis=1)
        is_open = np.asarray(ds["bond_open"], float) > 0 if "bond_open" in ds else None
        packing = "bond_tangential" in ds
        kw = {}
        if packing:
            kw = dict(tangential=ds["bond_tangential"].values / F, contact_radius=ds["bond_radius0"].values,
                      centres=np.column_stack([ds["particle_x"], ds["particle_z"]]),
                      radii=ds["particle_radius"].values)
        mplots.draw_forces(ax, segs, ds["bond_force"].values / F, open_bonds=is_open, force_unit=force_unit, **kw)
        _mark_moved(ax, ds)
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set_xlabel(fs.axis_label("x", "d") + (" (from the load point)" if packing else ""))
        ax.set_ylabel(fs.axis_label("z", "d"))
        ax.set_title(f"{name}: force chains{sub}", fontsize=fs.TITLE_SIZE)
        paths += save_figure(fig, out, "force_chains")
        if packing:
            # the paper's view: the central third of the upper half, tangential forces visible
            x, z = ds["particle_x"].values, ds["particle_z"].values
            L = float(x.max() - x.min())
            zlim = (0.5 * (z.min() + z.max()), z.max() + 1.0)
            fig = fs.new_figure((7.5, 5.2))
            ax = fig.add_subplot(111)
            mplots.draw_forces(ax, segs, ds["bond_force"].values / F, open_bonds=is_open, force_unit=force_unit,
                               **kw)
            _mark_moved(ax, ds)
            ax.set_xlim(-L / 6, L / 6)
            ax.set_ylim(*zlim)
            ax.set_aspect("equal")
            ax.set_xlabel(fs.axis_label("x", "d") + " (from the load point)")
            ax.set_ylabel(fs.axis_label("z", "d"))
            ax.set_title(f"{name}: force chains, central third of the upper half{sub}", fontsize=fs.TITLE_SIZE)
            paths += save_figure(fig, out, "force_chains_centre")
    if "strong_fraction" in ds:
        ff = fchains.ForceFraction(ds["cut_z"].values, ds["cut_depth"].values, ds["total_fraction"].values,
                                   ds["strong_fraction"].values, ds["n_crossing"].values, ds["n_strong"].values,
                                   label=name, wall=ds["wall_fraction"].values)
        paths += [Path(p) for p in fchains.plot_fractions([ff], out, "strong_fraction", references=True,
                                                          title=f"{name}: load carried by forces above the "
                                                                f"mean{sub}")]
        dh = [fchains.DirectionHistogram(_edges(ds["direction"].values), ds["direction_strong"].values,
                                         ds["direction_all"].values, float("nan"), label="lines of centres")]
        if "direction_force_strong" in ds:
            dh.append(fchains.DirectionHistogram(_edges(ds["direction"].values), ds["direction_force_strong"].values,
                                                 ds["direction_all"].values, float("nan"),
                                                 label="the contact forces themselves"))
        paths += [Path(p) for p in fchains.plot_directions(dh, out, "strong_directions",
                                                           title=f"{name}: directions of the strong forces{sub}")]
    if "force_hist" in ds:
        fig = fs.new_figure((5.4, 3.9))
        ax = fig.add_subplot(111)
        # empty bins have no logarithm: leave them out rather than draw a cliff to a floor value
        P = np.asarray(ds["force_hist"], dtype=float)
        seen = P > 0
        ax.semilogy(np.asarray(ds["force_bin"])[seen], P[seen], "o-", ms=3, color="0.3", lw=0.8,
                    label="bond forces")
        ax.set_xlabel(r"$|f|\,/\,\langle |f| \rangle$  (dimensionless)")
        ax.set_ylabel(r"probability density $P(|f| / \langle |f| \rangle)$")
        ax.set_title(f"{name}: force distribution{sub}", fontsize=fs.TITLE_SIZE)
        fs.legend(ax)
        fig.tight_layout()
        paths += save_figure(fig, out, "force_distribution")
    return paths
