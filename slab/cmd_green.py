"""``slab green``: the continuum Green's function of one slab, as a floor profile (CSV) and a plot (PNG).

    slab green --width 4 --height 1 --K1 1 --K2 1 --floor rigid --out green/

writes ``green/floor_profile.csv`` (columns ``x``, ``x_over_h``, ``sigma_zz``,
``h_sigma_zz`` and, when the semi-analytical series applies (roller walls, no gravity),
``sigma_zz_series``), ``green/floor_profile.png`` and ``.pdf`` (``-sigma_zz`` in units of
``F/h`` against ``x/h``, in the toolkit's style) and ``green/floor_profile.json`` (the
parameters and how the solution was computed).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np

from continuum import Floor, Material, PointForce, Slab, series, solve
from core import checks
from core import figures as fs

from .study import check_out_dir


def register(sub):
    p = sub.add_parser(
        "green", help="continuum Green's function of a slab: floor profile CSV and plot (PNG and PDF)",
        description="Solve the finite-element continuum problem of a slab under a point force at the top "
                    "centre and write the floor stress profile (CSV) and a plot (PNG and PDF).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    g = p.add_argument_group("geometry")
    g.add_argument("--width", "-L", type=float, default=4.0, help="slab width L")
    g.add_argument("--height", "-H", type=float, default=1.0, help="slab height h")
    m = p.add_argument_group("material (one of: --K1/--K2, --E/--nu, --C11/--C22/--C12/--C66)")
    for name, hlp in (("K1", "horizontal lattice springs"), ("K2", "oblique lattice springs"),
                      ("E", "Young's modulus (isotropic, plane strain)"), ("nu", "Poisson's ratio"),
                      ("C11", "orthotropic C11"), ("C22", "orthotropic C22"), ("C12", "orthotropic C12"),
                      ("C66", "orthotropic C66 (engineering shear)")):
        m.add_argument(f"--{name}", type=float, default=None, help=hlp)
    f = p.add_argument_group("floor, walls, force")
    f.add_argument("--floor", default="rigid", choices=["rigid", "frictionless", "winkler"], help="floor type")
    f.add_argument("--kn", type=float, default=None, help="Winkler normal stiffness (with --floor winkler)")
    f.add_argument("--kt", type=float, default=None, help="Winkler tangential stiffness (with --floor winkler)")
    f.add_argument("--walls", default="roller", choices=["roller", "clamped", "free"], help="side walls")
    f.add_argument("--angle", type=float, default=90.0, help="force angle from the horizontal, degrees (0, 180)")
    f.add_argument("--force", type=float, default=1.0, help="force magnitude")
    s = p.add_argument_group("accuracy and output")
    s.add_argument("--order", type=int, default=None, help="element order 1-4 (default: 3, or chosen by --rtol)")
    s.add_argument("--rtol", type=float, default=None, help="requested relative accuracy of the floor stress")
    s.add_argument("--points", type=int, default=201, help="number of floor points in the profile")
    s.add_argument("--out", metavar="DIR", default="slab-green", help="output folder (created)")
    s.add_argument("--quiet", "-q", action="store_true", help="print nothing but errors")
    p.set_defaults(func=main)


def _material(args):

    lattice = [args.K1, args.K2]
    iso = [args.E, args.nu]
    ortho = [args.C11, args.C22, args.C12, args.C66]
    given = [name for name, vals in (("--K1/--K2", lattice), ("--E/--nu", iso), ("--C11..--C66", ortho))
             if any(v is not None for v in vals)]
    if len(given) > 1:
        raise ValueError(f"give one material only, got {' and '.join(given)}")
    if not given or given[0] == "--K1/--K2":
        K1 = 1.0 if args.K1 is None else args.K1
        K2 = 1.0 if args.K2 is None else args.K2
        return Material.lattice(K1, K2)
    if given[0] == "--E/--nu":
        if None in iso:
            raise ValueError("an isotropic material needs both --E and --nu")
        return Material.isotropic(args.E, args.nu)
    if None in ortho:
        raise ValueError("an orthotropic material needs all of --C11, --C22, --C12, --C66")
    return Material.orthotropic(*ortho)


def _floor(args):

    if args.floor == "winkler":
        if args.kn is None:
            raise ValueError("--floor winkler needs --kn (and optionally --kt, default 0)")
        return Floor.winkler(args.kn, 0.0 if args.kt is None else args.kt)
    if args.kn is not None or args.kt is not None:
        raise ValueError(f"--kn/--kt apply to --floor winkler only, not --floor {args.floor}")
    return Floor.rigid() if args.floor == "rigid" else Floor.frictionless()


def main(args) -> int:


    slab = Slab(width=args.width, height=args.height, material=_material(args), floor=_floor(args), walls=args.walls)
    force = PointForce(magnitude=args.force, angle=args.angle)
    n = checks.integer("--points", args.points, low=2, high=100_000)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} exists and is not a folder")
    sol = solve(slab, force, order=args.order, rtol=args.rtol)
    h = slab.height
    x = np.linspace(-slab.width / 2, slab.width / 2, n)
    szz = sol.floor_stress(x)
    ref = None
    if slab.walls == "roller" and slab.gravity == 0.0:
        try:
            ref = series.floor_stress(slab, force, x)
        except Exception as exc:  # the reference is a bonus column; the FE profile stands alone
            print(f"slab green: note: no series column ({exc})", file=sys.stderr)
    # a folder that cannot be created or written is a one-line error (exit code 2), not an
    # OSError traceback; made only now, so that bad parameters leave no folder behind
    check_out_dir(out)
    csv_path = out / "floor_profile.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["x", "x_over_h", "sigma_zz", "h_sigma_zz"] + (["sigma_zz_series"] if ref is not None else []))
        for i in range(n):
            row = [f"{x[i]:.10g}", f"{x[i] / h:.10g}", f"{szz[i]:.12g}", f"{h * szz[i]:.12g}"]
            if ref is not None:
                row.append(f"{ref[i]:.12g}")
            w.writerow(row)
    info = {"problem": _title(slab, force), "solution": _provenance(sol),
            "info": {k: v for k, v in sol.info.items() if k != "levels"}, "error_estimate": sol.error_estimate}
    (out / "floor_profile.json").write_text(json.dumps(info, indent=2, default=float) + "\n")
    k = h / force.magnitude  # stresses drawn in units of F/h
    fig_paths = _plot(out, x / h, -k * szz, None if ref is None else -k * ref, slab, force, sol)
    if not args.quiet:
        print(f"slab green: {_title(slab, force)}")
        print(f"  {_provenance(sol)}")
        if ref is not None:
            err = np.max(np.abs(szz - ref)) / np.max(np.abs(ref))
            print(f"  max |FE - series| / peak = {err:.2e}")
        print(f"  wrote {csv_path}, {fig_paths[0]} and {fig_paths[1]}")
    return 0


def _title(slab, force) -> str:
    return (f"L={slab.width:g}, h={slab.height:g}, {slab.material.label}, floor {slab.floor.describe()}, "
            f"walls {slab.walls}, F={force.magnitude:g} at {force.angle:g} deg")


def _provenance(sol) -> str:
    i = sol.info
    est = "" if sol.error_estimate is None else f", error estimate {sol.error_estimate:.2e}"
    levels = i.get("levels")
    total = ("" if not levels else
             f" ({len(levels)} levels and their checks: {i['timings']['total_all_levels']:.2f} s in all)")
    return (f"P{i['order']} {i['formulation']}, {i['n_elements']} elements, {i['n_dofs']} dofs, "
            f"solver {i['solver']}, {i['timings']['total']:.2f} s{total}{est}")


def _plot(out, xh, y, y_ref, slab, force, sol) -> list:
    """The floor profile, PNG and PDF (``out/floor_profile.*``); returns the two paths."""
    if not math.isfinite(float(max(abs(y)))):  # pragma: no cover
        raise ValueError("the floor profile is not finite")
    fig = fs.new_figure((7, 4.2))
    ax = fig.add_subplot()
    fe = "continuum_fe" if y_ref is not None else "continuum"
    if y_ref is not None:
        ax.plot(xh, y_ref, **fs.style("continuum"), label="series (semi-analytical)")
    ax.plot(xh, y, **fs.style(fe), label=f"finite elements (P{sol.info['order']})")
    ax.set_xlabel(fs.axis_label("x", "h"))
    ax.set_ylabel(fs.stress_label(floor=True))
    ax.axhline(0.0, color="0.7", lw=0.6)
    title = _title(slab, force)
    cut = title.find(", floor")
    ax.set_title(title[:cut] + "\n" + title[cut + 2:] if cut > 0 else title, fontsize=fs.TITLE_SIZE)
    fs.legend(ax)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fs.save_figure(fig, out, "floor_profile", dpi=110)
