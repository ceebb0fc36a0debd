"""The speed/accuracy trade of a scene, measured.

For the scene's continuum slab, every finite-element knob (mesh resolution x element
order at a fixed mesh; requested tolerance ``rtol`` with automatic refinement) is timed
and its floor stress compared with the reference: the semi-analytical series when the
slab has roller walls, else the finest finite-element solution of the sweep.  For a
scene with a network, the coarse-graining width ``w`` is timed and its bulk distance
to the continuum reference measured (``err_bulk`` of :mod:`compare.measures`: the
deviation that a width buys).  The table
marks the Pareto front: configurations that no other one beats in both time and error.
A configuration's model warnings (a coarse ``rtol`` not reached within its budget, ...)
are measurements here, not failures: they go into its ``warnings`` column; those of the
network, its equivalent slab and the reference are warned (the command line prints them
and exits non-zero on an accuracy not reached).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from compare import measures, pipeline
from continuum import series, solve
from core import diagnostics
from core import figures as fs

from .plan import continuum_slab, make_plan
from .scene import Scene


#: What the ``error`` column is, as the command prints it.
ERRORS = ("error: FE rows, max |floor stress - reference| / peak; cg-width rows, err_bulk (compare.measures: "
          + measures.DESCRIPTIONS["err_bulk"] + ")")


@dataclass(frozen=True)
class Knobs:
    orders: tuple = (1, 2)
    resolutions: tuple = (0.5, 1.0, 2.0)
    rtols: tuple = (0.1, 0.03, 0.01)
    widths: tuple = (0.5, 1.0, 2.0)


def pareto(time_s, error) -> np.ndarray:
    """Boolean mask of the non-dominated rows (no other row is at least as fast and as
    accurate, and strictly better in one)."""
    t, e = np.asarray(time_s, float), np.asarray(error, float)
    keep = np.ones(t.size, bool)
    for i in range(t.size):
        dominated = (t <= t[i]) & (e <= e[i]) & ((t < t[i]) | (e < e[i]))
        keep[i] = not dominated.any()
    return keep


def _text(records) -> str:
    """A configuration's model warnings for its table cell: ``Category: message`` each."""
    return " | ".join(f"{r['category']}: {r['message']}" for r in records)


def _err(s, ref) -> float:
    return float(np.max(np.abs(s - ref)) / np.max(np.abs(ref)))


def measure(scene: Scene, knobs: Knobs = Knobs(), *, progress: bool = True):
    """Run every configuration; returns ``(table DataFrame, reference name)``."""
    import pandas as pd
    from tqdm.auto import tqdm

    pr = make_plan(scene).pairing
    net = pr.micro.build() if pr.micro is not None else None
    slab = pipeline.counterpart(pr, net) if net is not None else continuum_slab(scene)
    force = scene.load.build()
    x = np.linspace(-slab.width / 2, slab.width / 2, scene.compare.floor_points)
    jobs = [("fe", k, r, None) for k in knobs.orders for r in knobs.resolutions]
    jobs += [("fe-rtol", k, None, t) for k in knobs.orders for t in knobs.rtols]
    n_cg = len(knobs.widths) if net is not None else 0
    bar = tqdm(total=len(jobs) + n_cg + 1, desc="tradeoff", unit="solve", disable=not progress)
    rows = []
    if slab.walls == "roller":
        ref_name = "series"
        t0 = time.perf_counter()
        ref_sol = series.solve(slab, force, rtol=1e-10)
        ref = np.asarray(ref_sol.floor_stress(x))
        bar.update(1)
        rows.append(dict(knob="series", order=0, resolution=np.nan, rtol=1e-10, width=np.nan,
                         wall_time=time.perf_counter() - t0, error=0.0, n_dofs=0, warnings=""))
    else:
        ref_name = "finest FE"
        t0 = time.perf_counter()
        ref_sol = solve(slab, force, order=max(knobs.orders), rtol=None, resolution=2 * max(knobs.resolutions))
        ref = np.asarray(ref_sol.floor_stress(x))
        bar.update(1)
    for kind, k, r, tol in jobs:
        t0 = time.perf_counter()
        recs = []
        with diagnostics.recording(recs, kind, reemit=False):
            sol = solve(slab, force, order=k, rtol=tol, **({} if r is None else {"resolution": r}))
        dt = time.perf_counter() - t0
        rows.append(dict(knob=kind, order=k, resolution=float(sol.info.get("resolution", r or np.nan)),
                         rtol=np.nan if tol is None else tol, width=np.nan, wall_time=dt,
                         error=_err(np.asarray(sol.floor_stress(x)), ref),
                         n_dofs=int(sol.info.get("n_dofs", 0)), warnings=_text(recs)))
        bar.update(1)
    if net is not None:
        # the micro solution alone: no continuum, no coarse-graining in the pipeline
        only_micro = dataclasses.replace(pr, continuum=None, coarse_grain=None, floor_points=None, grid=None,
                                         measures=(), force_distribution=False)
        msol = pipeline.run(only_micro, network=net).sol
        for w in knobs.widths:
            t0 = time.perf_counter()
            err = measures.bulk_distance(msol, ref_sol, slab, width=w, kernel=scene.compare.kernel).value
            dt = time.perf_counter() - t0
            rows.append(dict(knob="cg-width", order=0, resolution=np.nan, rtol=np.nan, width=w, wall_time=dt,
                             error=err, n_dofs=0, warnings=""))
            bar.update(1)
    bar.close()
    df = pd.DataFrame(rows)
    df["pareto"] = False
    fe = df["knob"].isin(["fe", "fe-rtol"])
    df.loc[fe, "pareto"] = pareto(df.loc[fe, "wall_time"], np.maximum(df.loc[fe, "error"], 1e-16))
    return df, ref_name


def plot(df, out, ref_name: str, title: str = "") -> list:
    fig = fs.new_figure((6.8, 4.6))
    ax = fig.add_subplot(111)
    styles = {"fe": "o", "fe-rtol": "s", "cg-width": "^"}
    for knob, g in df.groupby("knob"):
        if knob == "series":
            continue
        for order, gg in g.groupby("order"):
            lab = {"fe": f"FE order {order}, fixed mesh", "fe-rtol": f"FE order {order}, rtol",
                   "cg-width": "coarse-graining width: err_bulk vs continuum"}[knob]
            ax.loglog(gg["wall_time"], np.maximum(gg["error"], 1e-16), styles.get(knob, "o"), label=lab, alpha=0.8)
    front = df[df["pareto"]].sort_values("wall_time")
    if len(front):
        ax.loglog(front["wall_time"], np.maximum(front["error"], 1e-16), "k-", lw=1.2, label="Pareto front (FE)")
        ax.loglog(front["wall_time"], np.maximum(front["error"], 1e-16), "o", mfc="none", mec="k", ms=11)
    fs.log_axes(ax)
    ax.set_xlabel("wall time  [s]")
    ax.set_ylabel(f"error vs {ref_name}  (FE: max floor-stress error / peak; CG: err_bulk)")
    ax.set_title(title or "speed / accuracy", fontsize=fs.TITLE_SIZE)
    ax.grid(True, which="major", alpha=0.3)
    fs.legend(ax, fontsize=7)
    fig.tight_layout()
    return [Path(p) for p in fs.save_figure(fig, out, "tradeoff", dpi=130)]
