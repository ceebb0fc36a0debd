"""The crossover of one-sided networks to the one-sided continuum: what the distance's plateau is.

Run ``python benchmarks/one_sided_crossover.py [--sections mesh,shapes,spread] [--rows 8,16,32,64,128]
[--resolution 2] [--out DIR] [--quick]`` (results in ``benchmarks/results/one_sided_crossover.txt``;
the figure ``one_sided_crossover.png/.pdf`` in ``--out``).

The paper's case scaled (K1 = K2 = 1, rigid floor, roller walls, weight 1 per particle,
F / (weight h^2) and L/h of 30 rows x 81 under 150 weights) at growing sizes; each network
against the one-sided continuum of its own size (:func:`micro.equivalent_slab`, P2 on the
graded mesh at ``--resolution``), the floor response (floor force with the load less that of
the weight alone, per unit length) compared by its relative L2 distance over the floor
particles, its largest difference relative to the continuum's peak, where the squared
difference sits (the share of it at ``|x| < 0.25 h``: between the peaks, inside the open
wedge; ``0.25 h < |x| < 0.6 h``: the peaks and their flanks, up to the wedge's edge ``h/sqrt 3``
at the floor; beyond), and the centre/peak ratios of both.

- ``mesh``: is the plateau the continuum's mesh error?  The load over ``d`` (the default) at
  resolutions 1, 2, 4: the L2 difference between successive resolutions and each one's
  distance to the network.
- ``shapes``: the network's force on one particle against continua whose load has other
  shapes: uniform over ``d`` (the default), uniform over ``2 d``, ``cos^2`` of width ``d``, and
  two narrow loads at ``x = +-d/2`` (profile ``"ends"`` of width ``1.25 d``: strips of ``d/4``
  centred where the loaded particle's oblique bonds reach the row below).  Does the plateau
  move with the continuum's load shape?
- ``spread``: the network's force spread uniformly over several top particles
  (``micro.solve(..., load_width=w)``) against the continuum with the same uniform load,
  ``w = 3 d``, ``5 d`` and ``w = h/8`` (a load of fixed shape relative to the slab: the
  continuum problem is then the same at every size, so the distance is a crossover in the
  plain sense).  Does the distance then fall with ``h``?

- ``pipeline``: the one measure through the one pipeline, :func:`compare.crossover.run`
  (``one_sided=True``, the continuum at the scene resolution): ``err_floor`` and ``err_cg`` of the
  total floor stress with the default load (one particle against one ``d``) and with
  ``load_fraction=1/8`` (both sides spread over ``h/8``).

Each distance is fitted by ``A h^p`` over rows >= 16 (and >= 32), with the standard error of
``p``.  Timings: wall and CPU seconds (``time.process_time``) per solve.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import sys
import time

# benchmarks/micro.py would shadow the micro package when this folder is on the path
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]


def _load(name):
    spec = importlib.util.spec_from_file_location(f"_{name}", os.path.join(_HERE, f"{name}.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


results = _load("_results")
osc = _load("one_sided_continuum")  # the paper's case, the floor response, peak statistics

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

import micro  # noqa: E402
from continuum import PointForce  # noqa: E402
from continuum.single import solve_once  # noqa: E402
from core.figures import save_figure  # noqa: E402

ROW = osc.ROW
PAPER_ROWS, PAPER_COLUMNS, PAPER_FORCE = 30, 81, 150.0
H_PAPER = (PAPER_ROWS - 1) * ROW
ASPECT = (PAPER_COLUMNS - 1) / H_PAPER
ZONES = (0.25, 0.6)  # |x|/h bounds of the zones of the squared difference (module docstring)
WALL_LAYER = 5.0  # d: the zone at each wall (the lattice wall's boundary layer is a few d wide)
#: continuum loads of the ``shapes`` section: (label, profile, width in d)
SHAPES = (("uniform d", "uniform", 1.0), ("uniform 2d", "uniform", 2.0), ("cos2 d", "cos2", 1.0),
          ("two at +-d/2", "ends", 1.25))
#: network load widths of the ``spread`` section (d; "h/8" scales with the size)
SPREADS = (3.0, 5.0, "h/8")
ALL_SECTIONS = "mesh,shapes,spread,pipeline"


def size_of(rows):
    h = (rows - 1) * ROW
    columns = round(ASPECT * h) + 1
    return h, columns, PAPER_FORCE * (h / H_PAPER) ** 2


def timed(fn, *args, **kw):
    t, c = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    return out, time.perf_counter() - t, time.process_time() - c


_networks = {}


def network(rows, load_width=0.0):
    """The network's floor response at ``rows`` (cached per width): (net, x, response, wall, cpu)."""
    key = (rows, float(load_width))
    if key not in _networks:
        _, columns, F = size_of(rows)
        (net, _, x, r, _), wall, cpu = timed(osc.network_case, rows, columns, F, load_width)
        _networks[key] = (net, x, r, wall, cpu)
    return _networks[key]


def continuum(net, rows, resolution, profile="uniform", width=1.0):
    """The continuum's floor response of the network's size: (slab, solution, wall, cpu)."""
    _, _, F = size_of(rows)
    sl = micro.equivalent_slab(net, one_sided=True, gravity=1.0)
    c, wall, cpu = timed(solve_once, sl, PointForce(F), 2, resolution,
                         one_sided_options={"load_width": width, "load_profile": profile})
    return sl, c, wall, cpu


def distances(x, r, rc, h, half_width):
    """L2 distance (all floor particles, and without the two nearest each wall, as
    :mod:`compare.measures`' ``err_floor``), max difference / continuum peak, zone shares of the
    squared difference, centre/peak and peak position of network and continuum."""
    d = r - rc
    ax = np.abs(x) / h
    wall = np.abs(x) > half_width - WALL_LAYER
    d2 = d**2
    zones = (ax < ZONES[0], (ax >= ZONES[0]) & (ax < ZONES[1]), (ax >= ZONES[1]) & ~wall, wall)
    inner = np.abs(x) <= half_width - 1.25
    pn, cn = osc.peak_stats(x, r, h)
    pc, cc = osc.peak_stats(x, rc, h)
    return {"l2": float(np.linalg.norm(d) / np.linalg.norm(rc)),
            "l2_in": float(np.linalg.norm(d[inner]) / np.linalg.norm(rc[inner])),
            "max": float(np.abs(d).max() / rc.max()), "zones": [float(d2[z].sum() / d2.sum()) for z in zones],
            "cp_net": cn, "cp_cont": cc, "peak_net": pn, "peak_cont": pc}


HEAD = (f"{'rows':>5} {'h/d':>7} {'load (network | continuum)':>34} {'dofs':>7} {'Newton':>6} {'wall s':>7} "
        f"{'cpu s':>6} {'L2 dist':>8} {'L2 inner':>8} {'max/peak':>9} {'share c|p|o|w':>19} {'c/p net':>8} "
        f"{'c/p cont':>9} "
        f"{'peak x/h net':>13} {'cont':>6}")


def row_text(rows, h, label, c, wall, cpu, m):
    z = "/".join(f"{v:.2f}" for v in m["zones"])
    return (f"{rows:5d} {h:7.2f} {label:>34} {c.info['n_dofs']:7d} {c.info['newton']['iterations']:6d} "
            f"{wall:7.1f} {cpu:6.1f} {m['l2']:8.4f} {m['l2_in']:8.4f} {m['max']:9.4f} {z:>19} {m['cp_net']:8.3f} "
            f"{m['cp_cont']:9.3f} "
            f"{m['peak_net']:13.3f} {m['peak_cont']:6.3f}")


def fit(hs, ds, lo_rows, rows):
    sel = np.array(rows) >= lo_rows
    if sel.sum() < 3:
        return None
    p, cov = np.polyfit(np.log(np.array(hs)[sel]), np.log(np.array(ds)[sel]), 1, cov=True)
    return float(p[0]), float(math.sqrt(cov[0, 0]))


def fit_text(name, hs, ds, rows):
    parts = []
    for lo in (16, 32):
        f = fit(hs, ds, lo, rows)
        if f:
            parts.append(f"rows >= {lo}: h^{f[0]:.2f} +- {f[1]:.2f}")
    return f"   {name}: " + ", ".join(f"{v:.4f}" for v in ds) + ("; fit " + "; ".join(parts) if parts else "")


def print_fits(name, cur):
    """The distances of one load variant over the sizes (``cur`` rows of the section's curves)
    with their fitted powers, and the centre/peak ratios."""
    rows, hs = [c[0] for c in cur], [c[1] for c in cur]
    print(fit_text(f"{name}: L2 distance", hs, [c[2] for c in cur], rows))
    print(fit_text(f"{name}: L2 inner (no wall pair)", hs, [c[5] for c in cur], rows))
    print(f"   {name}: centre/peak network " + ", ".join(f"{c[3]:.3f}" for c in cur) + "; continuum "
          + ", ".join(f"{c[4]:.3f}" for c in cur))


def mesh_section(rows_list, quick):
    print("\nmesh: the continuum (load uniform over d) at resolutions 1, 2, 4 against the network (force on one "
          "particle); 'to next res': relative L2 difference of the continuum's floor response to the next resolution "
          "(at the network's floor particles)")
    print(HEAD + f" {'to next res':>12}")
    out = {}
    for rows in rows_list:
        if rows < 32:
            continue
        h = size_of(rows)[0]
        net, x, r, _, _ = network(rows)
        levels = (1.0, 2.0) if quick or rows > 64 else (1.0, 2.0, 4.0)
        sols = []
        for res in levels:
            sl, c, wall, cpu = continuum(net, rows, res)
            sols.append((res, c, wall, cpu, osc.continuum_response(sl, c, x)))
        for i, (res, c, wall, cpu, rc) in enumerate(sols):
            m = distances(x, r, rc, h, sl.width / 2)
            nxt = (f"{np.linalg.norm(rc - sols[i + 1][4]) / np.linalg.norm(sols[i + 1][4]):12.4f}"
                   if i + 1 < len(sols) else f"{'':>12}")
            print(row_text(rows, h, f"point | uniform d, res {res:g}", c, wall, cpu, m) + " " + nxt, flush=True)
            out.setdefault(str(res), []).append((rows, h, m["l2"], m["cp_net"], m["cp_cont"], m["l2_in"]))
    return out


def shapes_section(rows_list, resolution):
    print(f"\nshapes: the network's force on one particle against continua with other load shapes (resolution "
          f"{resolution:g}); 'L2 inner': without the two floor particles nearest each wall (as err_floor); "
          f"'share c|p|o|w': share of the squared difference at |x| < {ZONES[0]} h | {ZONES[0]}-{ZONES[1]} h | "
          f"beyond, up to {WALL_LAYER:g} d from the walls | the last {WALL_LAYER:g} d at the walls")
    print(HEAD)
    curves = {label: [] for label, _, _ in SHAPES}
    profiles = {}
    for rows in rows_list:
        h = size_of(rows)[0]
        net, x, r, wn, cn = network(rows)
        print(f"   network {rows} rows: {net.n_particles} particles, {wn:.1f} s wall / {cn:.1f} s cpu")
        for label, prof, w in SHAPES:
            sl, c, wall, cpu = continuum(net, rows, resolution, prof, w)
            rc = osc.continuum_response(sl, c, x)
            m = distances(x, r, rc, h, sl.width / 2)
            print(row_text(rows, h, f"point | {label}", c, wall, cpu, m), flush=True)
            curves[label].append((rows, h, m["l2"], m["cp_net"], m["cp_cont"], m["l2_in"]))
            if rows == max(rows_list):
                profiles[label] = (x / h, r * h / size_of(rows)[2], rc * h / size_of(rows)[2])
    for label, cur in curves.items():
        print_fits(f"point | {label}", cur)
    return curves, profiles


def spread_width(w, h):
    return h / 8 if w == "h/8" else float(w)


def spread_section(rows_list, resolution):
    print(f"\nspread: the network's force spread uniformly over w (micro.solve load_width) against the continuum's "
          f"uniform load over the same w (resolution {resolution:g}); last line per size: the force on one particle "
          "against the spread network of the same size (how much the spread moves the network)")
    print(HEAD)
    curves = {str(w): [] for w in SPREADS}
    profiles = {}
    for rows in rows_list:
        h, _, F = size_of(rows)
        for w in SPREADS:
            ww = spread_width(w, h)
            net, x, r, wn, cn = network(rows, ww)
            sl, c, wall, cpu = continuum(net, rows, resolution, "uniform", ww)
            rc = osc.continuum_response(sl, c, x)
            m = distances(x, r, rc, h, sl.width / 2)
            print(row_text(rows, h, f"w = {ww:.3g} d | uniform {ww:.3g} d", c, wall, cpu, m)
                  + f"   (network {wn:.1f} s wall / {cn:.1f} s cpu)", flush=True)
            curves[str(w)].append((rows, h, m["l2"], m["cp_net"], m["cp_cont"], m["l2_in"]))
            if rows == max(rows_list):
                profiles[str(w)] = (x / h, r * h / F, rc * h / F, ww)
        rp = network(rows)[2]
        r5 = network(rows, 5.0)[2]
        print(f"   {rows} rows: network with the force on one particle against the network spread over 5 d: "
              f"L2 {np.linalg.norm(rp - r5) / np.linalg.norm(r5):.4f}")
    for w, cur in curves.items():
        print_fits(f"w = {w} | uniform {w}", cur)
    return curves, profiles


def pipeline_section(rows_list):
    from compare import crossover

    weight = (1.0 / ROW) * H_PAPER**2 / PAPER_FORCE
    print(f"\npipeline: compare.crossover.run(one_sided=True, weight={weight:.3f}, continuum='fe', bulk=False), "
          "err_floor and err_cg of the total floor stress (weight included)")
    out = {}
    for label, kw in (("default load", {}), ("load_fraction=1/8", {"load_fraction": 0.125})):
        (cr, wall, cpu) = timed(crossover.run, rows=rows_list, aspect=ASPECT, continuum="fe", one_sided=True,
                                weight=weight, bulk=False, progress=False, **kw)
        print(f"   {label} ({wall:.0f} s wall, {cpu:.0f} s cpu)")
        print(f"{'rows':>5} {'h':>7} {'err_floor':>10} {'err_cg':>8}")
        for row in cr.table:
            print(f"{row['rows']:5d} {row['h']:7.2f} {row['err_floor']:10.4f} {row['err_cg']:8.4f}")
        for m in ("err_floor", "err_cg"):
            f = cr.fit.get(m)
            if f:
                print(f"   {m} ~ h^{f['exponent']:.2f} +- {f['exponent_stderr']:.2f}")
        out[label] = [(row["rows"], row["h"], row["err_floor"], row["err_cg"]) for row in cr.table]
    return out


def _variants(data):
    """(label, curve, style) of every load variant measured, for the distance panels."""
    out = []
    shades = iter(("0.0", "0.35", "0.55", "0.75", "0.15", "0.45", "0.65"))
    marks = iter("osd^vP*")
    for label, cur in data.get("shapes", ({}, {}))[0].items():
        out.append((f"network: one particle | continuum: {label}", cur, "-", next(marks), next(shades)))
    for w, cur in data.get("spread", ({}, {}))[0].items():
        out.append((f"both spread uniformly over w = {w}" + (" d" if w != "h/8" else ""), cur, "--", next(marks),
                    next(shades)))
    return out


def figure(data, out):
    fig, ax = plt.subplots(2, 3, figsize=(18, 10))
    variants = _variants(data)
    for k, (col, title) in enumerate(((2, "relative L2 distance, all floor particles"),
                                      (5, "the same without the two particles nearest each wall"))):
        a = ax[0, k]
        for label, cur, ls, mk, sh in variants:
            a.loglog([c[1] for c in cur], [c[col] for c in cur], ls, marker=mk, color=sh, label=label)
        a.set_xlabel("h / d")
        a.set_ylabel("relative L2 distance of the floor responses")
        a.set_title(title, fontsize=10)
        a.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        a.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        a.yaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        a.yaxis.set_minor_formatter(matplotlib.ticker.FormatStrFormatter("%.2f"))
        a.grid(True, which="both", lw=0.3, color="0.85")
    ax[0, 0].legend(fontsize=7)
    a = ax[0, 2]
    for label, cur, ls, mk, sh in variants:
        if label.startswith("network: one particle") and "uniform d" not in label:
            continue  # the network is the same for every continuum shape: one network curve
        a.semilogx([c[1] for c in cur], [c[3] for c in cur], ls, marker=mk, color=sh, mfc="none",
                   label=("network, one particle" if label.startswith("network") else label.replace("both", "network"))
                   + " (open marks)")
    for label, cur, ls, mk, sh in variants:
        a.semilogx([c[1] for c in cur], [c[4] for c in cur], ls, marker=mk, color=sh, lw=0.7,
                   label=label.split("| ")[-1].replace("continuum: ", "continuum ").replace("both", "continuum"))
    a.axhline(0.0, color="0.8", lw=0.5)
    a.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    a.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    a.set_xlabel("h / d")
    a.set_ylabel("centre / peak of the floor response")
    a.set_title("centre/peak: networks (open marks) and continua (filled)", fontsize=10)
    a.legend(fontsize=6, ncol=2)
    # floor responses at the largest size (the floor is pressed: compression > 0; none is in tension)
    sh = data.get("shapes", ({}, {}))[1]
    sp = data.get("spread", ({}, {}))[1]
    a = ax[1, 0]
    if "uniform d" in sh:
        xh, r, rc = sh["uniform d"]
        a.plot(xh, r, "o", ms=2.2, mfc="none", color="0.45", label="network, force on one particle")
        a.plot(xh, rc, "-", color="0.0", lw=1.0, label="continuum, uniform over d")
        for key, ls, c in (("two at +-d/2", ":", "0.25"), ("uniform 2d", "--", "0.6"), ("cos2 d", "-.", "0.4")):
            if key in sh:
                a.plot(xh, sh[key][2], ls, color=c, lw=1.0, label=f"continuum, {key}")
    a = ax[1, 1]
    if "5.0" in sp:
        xh, r, rc, _ = sp["5.0"]
        a.plot(xh, r, "s", ms=2.2, mfc="none", color="0.45", label="network, spread over 5 d")
        a.plot(xh, rc, "-", color="0.0", lw=1.0, label="continuum, uniform over 5 d")
    if "h/8" in sp:
        xh, r, rc, ww = sp["h/8"]
        a.plot(xh, r, "^", ms=2.2, mfc="none", color="0.7", label=f"network, spread over h/8 = {ww:.1f} d")
        a.plot(xh, rc, "--", color="0.3", lw=1.0, label="continuum, uniform over h/8")
    for a, t in ((ax[1, 0], "the force on one particle"), (ax[1, 1], "the force spread over several particles")):
        a.axhline(0.0, color="0.8", lw=0.5)
        a.set_xlim(-1.65, 1.65)
        a.set_xlabel("x / h")
        a.set_ylabel("floor response  -Δσ_zz h / F  (compression > 0)")
        a.set_title(f"largest size: {t}", fontsize=10)
        a.legend(fontsize=7)
    a = ax[1, 2]
    curves = [(f"one particle | {k}", sh[k][0], np.subtract(sh[k][1], sh[k][2])) for k in ("uniform d", "two at +-d/2")
              if k in sh]
    curves += [(f"spread {k} | uniform {k}", sp[k][0], np.subtract(sp[k][1], sp[k][2])) for k in ("5.0", "h/8")
               if k in sp]
    for (label, xh, dd), (ls, c) in zip(curves, (("-", "0.0"), (":", "0.3"), ("--", "0.5"), ("-.", "0.7"))):
        o = np.argsort(xh)
        a.plot(np.asarray(xh)[o], np.asarray(dd)[o], ls, color=c, lw=1.0, label=label)
    a.axhline(0.0, color="0.8", lw=0.5)
    a.set_xlim(-1.65, 1.65)
    a.set_xlabel("x / h")
    a.set_ylabel("network - continuum  (-Δσ_zz h / F)")
    a.set_title("largest size: where the difference sits", fontsize=10)
    a.legend(fontsize=7)
    res = ", ".join(f"{k} at resolution {data[k + '_resolution']:g}" for k in ("shapes", "spread")
                    if k + "_resolution" in data)
    fig.suptitle("one-sided networks (K1 = K2, rigid floor, roller walls, the paper's F/(w h^2) and L/h) against the "
                 f"one-sided continuum of their size (P2; {res})", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, out, "one_sided_crossover")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sections", default=ALL_SECTIONS)
    ap.add_argument("--rows", default="8,16,32,64,128")
    ap.add_argument("--resolution", type=float, default=2.0)
    ap.add_argument("--out", default="one-sided-crossover", help="folder of the figure and its data")
    ap.add_argument("--quick", action="store_true", help="sizes up to 32 rows, resolution 1, no resolution 4")
    ap.add_argument("--figure-only", action="store_true",
                    help="draw the figure from the data files of earlier runs in --out (sections run apart)")
    args = ap.parse_args(argv)
    if args.figure_only:
        data = {}
        for name in sorted(os.listdir(args.out)):
            if name.startswith("one_sided_crossover_") and name.endswith(".json"):
                with open(os.path.join(args.out, name)) as fh:
                    data.update(json.load(fh))
        print("figure:", ", ".join(figure(data, args.out)))
        return data
    rows = [int(v) for v in args.rows.split(",")]
    res = args.resolution
    if args.quick:
        rows, res = [r for r in rows if r <= 32], 1.0
    sections = args.sections.split(",")
    print(f"load average {' '.join(f'{v:.1f}' for v in os.getloadavg())} at the start; "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '-')}; micro from {os.path.dirname(micro.__file__)}")
    print(f"paper's case scaled: L/h = {ASPECT:.3f}, F/(weight h^2) = {PAPER_FORCE / H_PAPER**2:.4f}; rows {rows}")
    print("columns: L2 distance = |net - cont| / |cont| over the floor particles; "
          "max/peak = max |net - cont| / continuum peak; c/p = centre/peak")
    t0, c0 = time.perf_counter(), time.process_time()
    data = {}
    if "mesh" in sections:
        data["mesh"] = mesh_section(rows, args.quick)
    if "shapes" in sections:
        data["shapes"] = shapes_section(rows, res)
        data["shapes_resolution"] = res
    if "spread" in sections:
        data["spread"] = spread_section(rows, res)
        data["spread_resolution"] = res
    if "pipeline" in sections:
        data["pipeline"] = pipeline_section(rows)
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "one_sided_crossover_" + "_".join(sections) + ".json")
    with open(path, "w") as fh:
        json.dump({k: v for k, v in data.items()}, fh, default=lambda a: np.asarray(a).tolist())
    print("data:", path)
    if "shapes" in data or "spread" in data:
        print("figure:", ", ".join(figure(data, args.out)))
    return data
    print(f"total {time.perf_counter() - t0:.0f} s wall, {time.process_time() - c0:.0f} s cpu")


def record_name(argv) -> str:
    """``one_sided_crossover`` for all sections, ``one_sided_crossover_<sections>`` for some (two
    sections can then run side by side, each into its own results file)."""
    ap = argparse.ArgumentParser(add_help=False)
    ap.add_argument("--sections", default=ALL_SECTIONS)
    sections = ap.parse_known_args(argv)[0].sections
    return "one_sided_crossover" if set(sections.split(",")) == set(ALL_SECTIONS.split(",")) else \
        "one_sided_crossover_" + sections.replace(",", "_")


if __name__ == "__main__":
    if "--figure-only" in sys.argv[1:]:
        main()  # no results file: it measures nothing
    else:
        with results.record(record_name(sys.argv[1:])):
            main()
