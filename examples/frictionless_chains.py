"""The paper's frictionless result over an ensemble: the load fraction of the strong forces
through the depth.

The system: frictionless disks, radii uniform within 10 % of the largest
(``polydispersity=0.1``), confined by two side walls and a floor and pressed from above
by a frictionless lid (the load on the top layer), no gravity, forces linear in the
overlaps (``kn = 6000``): ``micro.compress_packing`` jams them at the lid pressure
``--pressure`` (mean weights per mean diameter) and the resting state
(``micro.resting_state``) is measured.  For every packing and every horizontal cut
(``--cuts`` cuts, default ``rows - 1``, evenly between the lowest and highest centre)
``compare.force_chains.strong_force_fraction`` gives the fraction of the vertical load
carried by the contacts whose force is above the mean; the table gives the mean and
standard deviation over the packings per cut, and beside it the fraction the measured
force distribution alone would give (``sum_{f > mean} f / sum f``, i.e. every contact
carrying its force vertically), and ``2/e`` (an exponential distribution).

    python examples/frictionless_chains.py [--packings 20] [--columns 30] [--rows 15] [--out DIR]

Differences from the paper: the load on the top layer is a lid (the same displacement
for the top layer, not the same force per particle), and the ensemble is of small
packings (the size is printed).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import micro
from compare.force_chains import strong_directions, strong_force_fraction
from core.figures import save_figure


def measure(seed, columns, rows, pressure, cuts):
    pk = micro.compress_packing(columns, rows, pressure=pressure, polydispersity=0.1, friction=0.0,
                                wall_friction=0.0, size_distribution="uniform", seed=seed)
    sol = micro.resting_state(pk)
    z = pk.positions[:, 1]
    edges = np.linspace(z.min(), z.max(), cuts + 1)
    ff = strong_force_fraction(sol, cuts=0.5 * (edges[1:] + edges[:-1]))
    f = np.abs(np.asarray(pk.normal_forces))
    f = f[f > 0]
    dist_only = f[f > f.mean()].sum() / f.sum()
    return pk, sol, ff, dist_only, strong_directions(sol, bins=36)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--packings", type=int, default=20)
    p.add_argument("--columns", type=int, default=30)
    p.add_argument("--rows", type=int, default=15)
    p.add_argument("--pressure", type=float, default=6.0)
    p.add_argument("--cuts", type=int, default=None, help="default rows - 1")
    p.add_argument("--out", type=Path, default=Path("frictionless_chains_out"))
    a = p.parse_args(argv)
    a.cuts = a.rows - 1 if a.cuts is None else a.cuts
    t0 = time.perf_counter()
    rows, dist, hists, resid = [], [], [], []
    for seed in range(1, a.packings + 1):
        pk, sol, ff, d, h = measure(seed, a.columns, a.rows, a.pressure, a.cuts)
        height = pk.positions[pk.top_particles, 1].mean() - pk.positions[pk.floor_particles, 1].mean()
        rows.append((ff.depth / height, ff.strong, ff.total + ff.wall))
        dist.append(d)
        hists.append(h.strong)
        resid.append(sol.info["residual"])
    wall = time.perf_counter() - t0
    depth = np.mean([r[0] for r in rows], axis=0)
    strong = np.array([r[1] for r in rows])
    balance = np.array([r[2] for r in rows])
    mean, std = strong.mean(axis=0), strong.std(axis=0, ddof=1)
    print(f"{a.packings} frictionless packings of {a.columns} x {a.rows} disks (polydispersity 0.1, "
          f"lid pressure {a.pressure:g}), {wall:.0f} s; engine rest residual <= {max(resid):.1e}; "
          f"|total + wall - 1| <= {np.abs(balance - 1).max():.1e}")
    print(f"{'depth/h':>8} {'strong mean':>12} {'std':>7} {'min':>7} {'max':>7}")
    for k in range(len(depth)):
        print(f"{depth[k]:8.3f} {mean[k]:12.3f} {std[k]:7.3f} {strong[:, k].min():7.3f} {strong[:, k].max():7.3f}")
    inner = slice(1, -1)  # the cuts next to the lid and the floor cross the boundary layers
    print(f"strong fraction, inner cuts: mean {strong[:, inner].mean():.3f}, std over packings and cuts "
          f"{strong[:, inner].std(ddof=1):.3f}; paper ~0.80; 2/e = {2 / math.e:.3f}; "
          f"the force distribution alone: {np.mean(dist):.3f} +- {np.std(dist, ddof=1):.3f}")
    h = np.mean(hists, axis=0)
    fig = Figure(figsize=(6.5, 4.5))
    ax = fig.add_subplot()
    ax.fill_between(depth, mean - std, mean + std, color="0.8", label="± 1 std over packings")
    ax.plot(depth, mean, "-o", color="k", ms=3, label=f"forces > mean, mean of {a.packings} packings")
    ax.axhline(0.8, color="k", ls="--", lw=1, label="paper: about 0.80")
    ax.axhline(2 / math.e, color="k", ls=":", lw=1, label="exponential distribution: 2/e")
    ax.set_xlabel("depth below the top layer / height (1)")
    ax.set_ylabel("fraction of the vertical load (1)")
    ax.set_ylim(0.4, 1.05)
    ax.set_title(f"Frictionless polydisperse disks, {a.columns} x {a.rows}, no gravity", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(True, alpha=0.3)
    paths = save_figure(fig, a.out, "strong_fraction_depth")
    print("strong-force directions (|F|-weighted share, bins of 5 deg):",
          " ".join(f"{c:+.0f}:{v:.3f}" for c, v in zip(np.linspace(-85, 90, 36), h) if v > 0.04))
    print("\n".join(paths))


if __name__ == "__main__":
    main()
