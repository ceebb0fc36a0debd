"""The speed/accuracy trade of a scene, measured.

Two families of *numerical* error, each against the best answer to its own problem:

- **continuum** (the scene's slab): every finite-element knob (mesh resolution x element
  order at a fixed mesh; requested tolerance ``rtol`` with automatic refinement and order) and, with roller walls, the series at looser tolerances, against the
  series at ``rtol = 1e-12`` (roller walls) or else the finest finite-element solution of the
  sweep.  Error: ``max |floor stress - reference| / peak`` on the scene's floor points.
- **micro** (with a harmonic network): the direct sparse solve, AMG at several tolerances (one
  too loose for ``micro.solve``'s balance check is listed as refused, without a point) and,
  for a perfect lattice, the exact lattice series (``micro.series``), against the series
  (perfect lattice: the network is then ``micro.triangular_lattice`` with mirror walls, the
  problem the series solves exactly) or else the direct solve.  Error: ``max |floor force -
  reference| / peak`` over the floor particles.

The *physics* difference is kept apart: for a scene with a network, the coarse-graining width
``w`` is timed and its bulk distance to the continuum reference measured (``err_bulk`` of
:mod:`compare.measures`); these rows are drawn on a panel of their own, never on the
numerical-error axis, and are never on a Pareto front.

A configuration's model warnings (a coarse ``rtol`` not reached within its budget, ...)
are measurements here, not failures: they go into its ``warnings`` column; those of the
network, its equivalent slab and the reference are warned (the command line prints them
and exits non-zero on an accuracy not reached).

The table marks the Pareto front of each numerical family: configurations that no other one of
the family beats in both time and error.  The figure draws the fronts and labels every point
with its setting.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import micro
from compare import measures, pipeline
from continuum import series, solve
from compare.kernels import WIDTH_RANGE
from core import checks, diagnostics
from core import figures as fs

from .plan import continuum_slab, make_plan
from .scene import Scene


#: What the ``error`` column is, as the command prints it.
ERRORS = ("error: continuum rows (fe, fe-rtol, series), max |floor stress - reference| / peak; micro rows, "
          "max |floor force - reference| / peak; cg-width rows (physics, not numerical error), err_bulk "
          "(compare.measures: " + measures.DESCRIPTIONS["err_bulk"] + ")")
#: the family of every knob: a Pareto front per numerical family, none for the physics rows
FAMILY = {"fe": "continuum", "fe-rtol": "continuum", "series": "continuum", "micro-direct": "micro",
          "micro-amg": "micro", "lattice-series": "micro", "cg-width": "physics"}
#: the series tolerance of the continuum reference
REFERENCE_RTOL = 1e-12
#: plotted in place of an error of exactly 0 (a reference against itself, or round-off)
ERROR_FLOOR = 1e-16


@dataclass(frozen=True)
class Knobs:
    orders: tuple = (2, 3)
    resolutions: tuple = (0.5, 1.0, 2.0)
    rtols: tuple = (1e-2, 1e-3, 1e-4)
    widths: tuple = (0.5, 1.0, 2.0)
    series_rtols: tuple = (1e-3, 1e-6)
    amg_rtols: tuple = (1e-8, 1e-10, 1e-12)

    def __post_init__(self):
        # before any configuration is timed: a bad last knob was found after minutes of work
        object.__setattr__(self, "orders", tuple(checks.integer("--orders", v, low=1, high=6) for v in self.orders))
        object.__setattr__(self, "resolutions", tuple(checks.real("--resolutions", v, low=1e-3, high=1e3)
                                                      for v in self.resolutions))
        object.__setattr__(self, "rtols", tuple(checks.real("--rtols", v, low=1e-7, high=0.5) for v in self.rtols))
        object.__setattr__(self, "widths", tuple(checks.real("--widths", v, low=WIDTH_RANGE[0], high=WIDTH_RANGE[1])
                                                 for v in self.widths))


def pareto(time_s, error) -> np.ndarray:
    """Boolean mask of the non-dominated rows (no other row is at least as fast and as
    accurate, and strictly better in one)."""
    t, e = np.asarray(time_s, float), np.asarray(error, float)
    keep = np.ones(t.size, bool)
    for i in range(t.size):
        dominated = (t <= t[i]) & (e <= e[i]) & ((t < t[i]) | (e < e[i]))
        keep[i] = not dominated.any()
    return keep


def _err(s, ref) -> float:
    return float(np.max(np.abs(np.asarray(s) - ref)) / np.max(np.abs(ref)))


def _text(records) -> str:
    """A configuration's model warnings for its table cell: ``Category: message`` each."""
    return " | ".join(f"{r['category']}: {r['message']}" for r in records)


def _row(knob, setting, wall_time, error, **kw):
    row = dict(knob=knob, setting=setting, order=0, resolution=np.nan, rtol=np.nan, width=np.nan,
               wall_time=float(wall_time), error=float(error), n_dofs=0, warnings="")
    row.update(kw)
    return row


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _perfect_lattice(plan) -> bool:
    return (plan is not None and not plan.one_sided and plan.disorder == 0.0 and plan.cutoff is None)


def micro_rows(pairing, net, knobs: Knobs, bar=None) -> list:
    """The micro family: direct, AMG at ``knobs.amg_rtols`` and (perfect lattice) the lattice series,
    each timed and compared with the reference (module docstring)."""
    p, mp = pairing, pairing.micro
    if mp is None or mp.one_sided or isinstance(net, micro.Packing):
        return []
    force, angle = p.load.magnitude, p.load.angle
    gravity = pipeline.gravity_per_particle(p.load.gravity)
    exact = _perfect_lattice(mp) and gravity == 0.0 and isinstance(p.floor, str)
    rows = []
    if exact:
        # the problem the series solves exactly: the perfect lattice under mirror walls
        net = micro.triangular_lattice(mp.columns, mp.rows, K1=mp.K1, K2=mp.K2)
        walls = "mirror"
        (xs, ref), dt = _timed(lambda: micro.series.floor_forces(mp.columns, mp.rows, K1=mp.K1, K2=mp.K2,
                                                                 floor=p.floor, force=force, angle=angle))
    else:
        walls = p.walls

    def run(solver, rtol=1e-10):
        return micro.solve(net, force=force, angle=angle, floor=p.floor, walls=walls, gravity=gravity,
                           solver=solver, amg_rtol=rtol).floor_forces()[1]

    fz, t_direct = _timed(lambda: run("auto"))
    if not exact:
        ref = fz
    n = 2 * net.n_particles
    rows.append(_row("micro-direct", f"direct ({walls} walls)", t_direct, _err(fz, ref), n_dofs=n))
    if bar is not None:
        bar.update(1)
    if exact:
        rows.append(_row("lattice-series", "lattice series", dt, 0.0, n_dofs=n))
    for tol in knobs.amg_rtols:
        try:
            fz, t = _timed(lambda: run("amg", tol))
            err, setting = _err(fz, ref), f"AMG rtol={tol:g}"
        except (micro.SingularStiffnessError, micro.AmgConvergenceError) as exc:
            # a loose tolerance leaves more unbalanced force than micro.solve accepts: refused, no point
            t, err, setting = np.nan, np.nan, f"AMG rtol={tol:g}: refused ({type(exc).__name__})"
        rows.append(_row("micro-amg", setting, t, err, rtol=tol, n_dofs=n))
        if bar is not None:
            bar.update(1)
    return rows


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
    jobs += [("fe-rtol", None, None, t) for t in knobs.rtols]  # the order the solver picks for rtol
    n_micro = (1 + len(knobs.amg_rtols)) if net is not None else 0
    n_cg = len(knobs.widths) if net is not None else 0
    bar = tqdm(total=len(jobs) + n_cg + n_micro + 1, desc="tradeoff", unit="solve", disable=not progress)
    rows = []
    if slab.walls == "roller":
        ref_name = f"series (rtol {REFERENCE_RTOL:g})"
        ref_sol, t_ref = _timed(lambda: series.solve(slab, force, rtol=REFERENCE_RTOL))
        ref = np.asarray(ref_sol.floor_stress(x))
        bar.update(1)
        rows.append(_row("series", f"series rtol={REFERENCE_RTOL:g}", t_ref, 0.0,
                         rtol=REFERENCE_RTOL))
        for tol in knobs.series_rtols:
            s, t = _timed(lambda: series.solve(slab, force, rtol=tol).floor_stress(x))
            rows.append(_row("series", f"series rtol={tol:g}", t, _err(s, ref), rtol=tol))
    else:
        ref_name = "finest FE"
        ref_sol = solve(slab, force, order=max(knobs.orders), rtol=None, resolution=2 * max(knobs.resolutions))
        ref = np.asarray(ref_sol.floor_stress(x))
        bar.update(1)
    for kind, k, r, tol in jobs:
        t0 = time.perf_counter()
        recs = []
        with diagnostics.recording(recs, kind, reemit=False):
            sol = solve(slab, force, order=k, rtol=tol, **({} if r is None else {"resolution": r}))
        s = np.asarray(sol.floor_stress(x))
        dt = time.perf_counter() - t0
        order = sol.info["order"]
        setting = (f"P{order} r={r:g}" if kind == "fe" else
                   f"rtol={tol:g}" + (f" P{order}" if k is not None else f" (auto P{order})"))
        rows.append(_row(kind, setting, dt, _err(s, ref), order=order,
                         resolution=float(sol.info.get("resolution", r or np.nan)),
                         rtol=np.nan if tol is None else tol, n_dofs=int(sol.info.get("n_dofs", 0)),
                         warnings=_text(recs)))
        bar.update(1)
    if net is not None:
        rows += micro_rows(pr, net, knobs, bar)
        # the micro solution alone: no continuum, no coarse-graining in the pipeline
        only_micro = dataclasses.replace(pr, continuum=None, coarse_grain=None, floor_points=None, grid=None,
                                         measures=(), force_distribution=False)
        msol = pipeline.run(only_micro, network=net).sol
        for w in knobs.widths:
            t0 = time.perf_counter()
            err = measures.bulk_distance(msol, ref_sol, slab, width=w, kernel=scene.compare.kernel).value
            dt = time.perf_counter() - t0
            rows.append(_row("cg-width", f"w={w:g}", dt, err, width=w))
            bar.update(1)
    bar.close()
    df = pd.DataFrame(rows)
    df["family"] = df["knob"].map(FAMILY)
    df["pareto"] = False
    for fam in ("continuum", "micro"):
        sel = df["family"] == fam
        sel &= np.isfinite(df["error"]) & np.isfinite(df["wall_time"])
        if sel.any():
            df.loc[sel, "pareto"] = pareto(df.loc[sel, "wall_time"], np.maximum(df.loc[sel, "error"], ERROR_FLOOR))
    return df, ref_name


#: marker per knob; continuum in black, micro in grey (the toolkit's two inks)
STYLES = {"fe": ("o", "k"), "fe-rtol": ("s", "k"), "series": ("D", "k"), "micro-direct": ("v", "0.45"),
          "micro-amg": ("^", "0.45"), "lattice-series": ("P", "0.45"), "cg-width": ("x", "k")}
NAMES = {"fe": "FE, fixed mesh", "fe-rtol": "FE, rtol", "series": "continuum series",
         "micro-direct": "network, direct", "micro-amg": "network, AMG", "lattice-series": "lattice series",
         "cg-width": "coarse-graining width"}


def plot(df, out, ref_name: str, title: str = "") -> list:
    physics = df[df["family"] == "physics"]
    fig = fs.new_figure((11.0, 6.0) if len(physics) else (7.6, 6.0))
    ax = fig.add_subplot(1, 2, 1) if len(physics) else fig.add_subplot(111)
    num = df[(df["family"] != "physics") & np.isfinite(df["error"])].copy()
    # a reference has error 0 against itself: drawn on the axis floor (a decade below the smallest
    # error measured), labelled as the reference, so that its time is on the plot too
    positive = num.loc[num["error"] > 0, "error"]
    floor_y = (positive.min() if len(positive) else 1.0) / 10.0
    num["y"] = np.where(num["error"] > 0, num["error"], floor_y)
    for knob, g in num.groupby("knob", sort=False):
        marker, colour = STYLES[knob]
        ax.loglog(g["wall_time"], g["y"], marker, color=colour, mfc="none"
                  if knob in ("fe-rtol", "micro-amg") else colour, label=NAMES[knob], alpha=0.9)
        for _, r in g.iterrows():
            text = r["setting"] + ("" if r["error"] > 0 else " (ref., 0)")
            ax.annotate(text, (r["wall_time"], r["y"]), fontsize=5.5, xytext=(3, 2), textcoords="offset points",
                        color=colour)
    for fam, colour, style in (("continuum", "k", "-"), ("micro", "0.45", "--")):
        front = num[(num["family"] == fam) & num["pareto"]].sort_values("wall_time")
        if len(front) > 1:
            ax.loglog(front["wall_time"], front["y"], style, color=colour, lw=1.0, label=f"Pareto front ({fam})")
    fs.log_axes(ax, y=False)
    ax.set_xlabel("wall time  [s]")
    ax.set_ylabel("numerical error: max |floor stress (force) - reference| / peak  [-]")
    ax.set_title(f"numerical error vs wall time (continuum reference: {ref_name})", fontsize=fs.TITLE_SIZE)
    ax.grid(True, which="major", alpha=0.3)
    fs.legend(ax, fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=4)
    if len(physics):
        ax2 = fig.add_subplot(1, 2, 2)
        marker, colour = STYLES["cg-width"]
        ax2.plot(physics["width"], physics["error"], marker + "-", color=colour, label="err_bulk (physics)")
        for _, r in physics.iterrows():
            ax2.annotate(f"{r['setting']}, {r['wall_time']:.2g} s", (r["width"], r["error"]), fontsize=6,
                         xytext=(3, 2), textcoords="offset points")
        ax2.set_xlabel("coarse-graining width w  [d]")
        ax2.set_ylabel("err_bulk: network vs continuum  [-]")
        ax2.set_title("micro-continuum difference (physics, not numerical error)", fontsize=fs.TITLE_SIZE)
        ax2.grid(True, alpha=0.3)
        fs.legend(ax2, fontsize=6.5)
    if title:
        fig.suptitle(title, fontsize=fs.TITLE_SIZE)
    fig.tight_layout()
    return [Path(p) for p in fs.save_figure(fig, out, "tradeoff", dpi=130)]
