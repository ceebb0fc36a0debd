"""The continuum of one-sided springs against one-sided networks, and its cost.

Run ``python benchmarks/one_sided_continuum.py [--out DIR] [--bench]``.

1. The paper's case (30 rows x 81 columns, K1 = K2 = 1, rigid floor, roller walls, gravity 1 per
   particle) on a sweep of the force F / weight: floor response to the point force (floor force
   with the load less the floor force of the weight alone, per unit length), peak position,
   centre/peak, the half-width at the floor of the region where horizontal bonds (network) and
   the horizontal family (continuum) are open, and the share of the network's horizontal bonds
   whose state (open/closed) the continuum predicts at their midpoint.
2. Growing networks at the paper's dimensionless load (F / (weight h^2) and L/h fixed, so that one
   continuum profile, in units of F/h against x/h, serves every size): the relative L2 distance
   of the network floor response to the continuum's, and its fitted power of h.
3. ``--bench``: time and floor-response change between mesh resolutions (P2) of the paper's case.

The figure (PNG + PDF): floor responses of the networks and of the continuum, and the open
regions of the horizontal family.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import sys
import time

# benchmarks/micro.py would shadow the micro package when this folder is on the path
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import micro  # noqa: E402
from continuum import PointForce, solve  # noqa: E402
from core.figures import save_figure  # noqa: E402
from micro.equivalent import floor_share  # noqa: E402

ROW = math.sqrt(3.0) / 2
RESOLUTION = 0.5


def network_case(rows, columns, force):
    net = micro.triangular_lattice(columns, rows)
    t = time.perf_counter()
    s = micro.solve(net, force=force, gravity=1.0, one_sided=True)
    g = micro.solve(net, force=0.0, gravity=1.0, one_sided=True)
    seconds = time.perf_counter() - t
    x, fz = s.floor_forces()
    _, fg = g.floor_forces()
    share = floor_share(net, x)
    ok = share > 0
    resp = np.where(ok, -(fz - fg) / np.where(ok, share, 1.0), 0.0)
    return net, s, x[ok], resp[ok], seconds


def continuum_case(net, force, resolution=RESOLUTION):
    sl = micro.equivalent_slab(net, one_sided=True, gravity=1.0)
    t = time.perf_counter()
    c = solve(sl, PointForce(force), order=2, resolution=resolution)
    return sl, c, time.perf_counter() - t


def continuum_response(sl, c, x):
    return -c.floor_stress(x) - sl.gravity * sl.height


def peak_stats(x, r, h):
    right = x >= 0
    xr, rr = x[right], r[right]
    i = int(np.argmax(rr))
    centre = rr[np.argmin(np.abs(xr))]
    return xr[i] / h, centre / rr[i]


#: the band above the floor where the open regions' half-widths are compared: from the second
#: row (the floor row's bonds join two held particles and carry nothing) to 0.1 h, and within
#: 0.75 h of the load (away from the lower corners, where small loads open a few bonds too)
BAND = (0.4, 0.1, 0.75)


def open_halfwidth_network(net, sol, h):
    """Largest |x| / h of an open horizontal bond in the band above the floor (:data:`BAND`)."""
    mid = net.positions[net.bonds].mean(axis=1)
    x0 = net.positions[net.load_particle, 0]
    z = mid[:, 1] - 0.5
    sel = (net.family == 0) & sol.open_bonds & (z > BAND[0]) & (z < BAND[1] * h) & (np.abs(mid[:, 0] - x0) < BAND[2] * h)
    return float(np.abs(mid[sel, 0] - x0).max()) / h if sel.any() else 0.0


def open_halfwidth_continuum(c, h):
    p, _ = c.open_region("horizontal")
    sel = (p[:, 1] > BAND[0]) & (p[:, 1] < BAND[1] * h) & (np.abs(p[:, 0]) < BAND[2] * h)
    return float(np.abs(p[sel, 0]).max()) / h if sel.any() else 0.0


def agreement(net, sol, c):
    """Share of horizontal bonds (away from the top row and the walls) whose open state the
    continuum's horizontal family reproduces at the bond midpoint (continuum z = z - 1/2)."""
    mid = net.positions[net.bonds].mean(axis=1)
    x0 = net.positions[net.load_particle, 0]
    pts = np.column_stack([mid[:, 0] - x0, mid[:, 1] - 0.5])
    L2, h = c.slab.width / 2, c.slab.height
    sel = (net.family == 0) & (np.abs(pts[:, 0]) < L2 - 1) & (pts[:, 1] > 0.4) & (pts[:, 1] < h - 0.4)
    mine = c.is_open(pts[sel], "horizontal")
    return float(np.mean(mine == sol.open_bonds[sel])), int(sel.sum())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="one-sided-continuum", help="folder of the figure")
    ap.add_argument("--bench", action="store_true", help="also time the continuum at three mesh resolutions")
    args = ap.parse_args(argv)

    rows, columns = 30, 81
    h = (rows - 1) * ROW
    width = columns - 1.0
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.4))

    print("1. the paper's case, 30 rows x 81 columns: sweep of F/weight")
    print(f"{'F/weight':>9} {'peak x/h net':>13} {'cont':>7} {'centre/peak net':>16} {'cont':>7} "
          f"{'open |x|/h at floor net':>24} {'cont':>7} {'horiz. state agree':>19} {'L2 dist':>8} "
          f"{'t net s':>8} {'t cont s':>9} {'Newton it':>9}")
    styles = {50.0: (":", "^"), 150.0: ("-", "o"), 450.0: ("--", "s")}
    paper = None
    for F in (50.0, 150.0, 450.0):
        net, s, x, r, tn = network_case(rows, columns, F)
        sl, c, tc = continuum_case(net, F)
        rc = continuum_response(sl, c, x)
        pn, cn = peak_stats(x, r, h)
        pc, cc = peak_stats(x, rc, h)
        agree, nb = agreement(net, s, c)
        dist = float(np.linalg.norm(r - rc) / np.linalg.norm(rc))
        print(f"{F:9.0f} {pn:13.3f} {pc:7.3f} {cn:16.3f} {cc:7.3f} {open_halfwidth_network(net, s, h):24.3f} "
              f"{open_halfwidth_continuum(c, h):7.3f} {agree:19.3f} {dist:8.3f} {tn:8.2f} {tc:9.2f} "
              f"{c.info['newton']['iterations']:9d}")
        xx = np.linspace(-width / 2, width / 2, 801)
        ax[1].plot(x / h, r * h / F, styles[F][1], ms=2.5, color="0.5", mfc="none", label=f"network, F = {F:g} w")
        ax[1].plot(xx / h, continuum_response(sl, c, xx) * h / F, styles[F][0], color="k",
                   label=f"continuum, F = {F:g} w")
        if F == 150.0:
            paper = (net, s, sl, c)

    print("\n2. growing networks at the paper's F/(weight h^2) and L/h")
    net, s, sl, c = paper
    print(f"{'rows':>5} {'columns':>8} {'h':>7} {'F/weight':>9} {'peak x/h':>9} {'centre/peak':>12} "
          f"{'L2 dist to continuum':>21} {'t net s':>8}")
    sizes, dists = [], []
    xx = np.linspace(-width / 2, width / 2, 801)
    ax[0].plot(xx / h, continuum_response(sl, c, xx) * h / 150.0, "-", color="k", lw=1.5,
               label="continuum (one-sided)")
    shades = {16: "0.7", 30: "0.45", 60: "0.2"}
    for rws in (16, 30, 60):
        hh = (rws - 1) * ROW
        cols = int(round(width / h * hh)) + 1
        F = 150.0 * (hh / h) ** 2
        netk, sk, x, r, tn = network_case(rws, cols, F)
        # the same dimensionless problem: the continuum profile in F/h against x/h
        rc = continuum_response(sl, c, np.clip(x * h / hh, -width / 2, width / 2)) * (F / 150.0) * (h / hh)
        d = float(np.linalg.norm(r - rc) / np.linalg.norm(rc))
        pk, cp = peak_stats(x, r, hh)
        sizes.append(hh)
        dists.append(d)
        print(f"{rws:5d} {cols:8d} {hh:7.2f} {F:9.1f} {pk:9.3f} {cp:12.3f} {d:21.3f} {tn:8.2f}")
        ax[0].plot(x / hh, r * hh / F, "o-", ms=2, lw=0.6, color=shades[rws], label=f"network {rws} rows")
    slope = np.polyfit(np.log(sizes), np.log(dists), 1)[0]
    print(f"fitted distance ~ h^{slope:.2f}")

    # open regions of the horizontal family, paper case
    mid = net.positions[net.bonds].mean(axis=1)
    x0 = net.positions[net.load_particle, 0]
    ob = (net.family == 0) & s.open_bonds
    p, _ = c.open_region("horizontal")
    ax[2].plot(p[:, 0] / h, p[:, 1] / h, ".", ms=1, color="0.6", label="continuum: horizontal family open")
    ax[2].plot((mid[ob, 0] - x0) / h, (mid[ob, 1] - 0.5) / h, "s", ms=2.5, mfc="none", color="k",
               label="network: horizontal bond open")
    ax[2].set_xlim(-1.0, 1.0)
    ax[2].set_ylim(0.0, 1.15)
    ax[2].set_xlabel("x / h")
    ax[2].set_ylabel("z / h")
    ax[2].set_title("open horizontal bonds, F = 150 w")
    ax[2].legend(fontsize=7, loc="upper right")
    for a, title in ((ax[0], "growing networks, F/(w h^2) fixed"), (ax[1], "30 x 81: sweep of F/weight")):
        a.set_xlabel("x / h")
        a.set_ylabel("floor response  -Δσ_zz h / F  (per unit length)")
        a.set_xlim(-1.5, 1.5)
        a.set_title(title)
        a.legend(fontsize=7)
    paths = save_figure(fig, args.out, "one_sided_floor_response")
    print("figure:", ", ".join(paths))

    if args.bench:
        print("\n3. cost and mesh convergence of the continuum, paper's case (P2)")
        print(f"{'resolution':>10} {'dofs':>7} {'Newton it':>9} {'seconds':>8} {'peak x/h':>9} {'centre/peak':>12} "
              f"{'max change from previous / peak':>32}")
        xs = np.linspace(-width / 2, width / 2, 401)
        prev = None
        for res in (0.25, 0.5, 1.0):
            slb, cc, tc = continuum_case(paper[0], 150.0, resolution=res)
            rr = continuum_response(slb, cc, xs)
            pk, cp = peak_stats(xs, rr, h)
            ch = "" if prev is None else f"{np.abs(rr - prev).max() / rr.max():32.2e}"
            print(f"{res:10.2f} {cc.info['n_dofs']:7d} {cc.info['newton']['iterations']:9d} {tc:8.2f} {pk:9.3f} "
                  f"{cp:12.3f} {ch}")
            prev = rr


if __name__ == "__main__":
    with results.record("one_sided_continuum"):
        main()
