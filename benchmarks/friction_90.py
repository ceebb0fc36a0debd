"""The paper's claim at 90 degrees: frictional disks against frictionless linear springs.

    python benchmarks/friction_90.py                 # hexagonal 80 x 29 and the poured packing
    python benchmarks/friction_90.py --cases hexagonal

Goldenberg & Goldhirsch (section on friction): "for an applied force at 90 degrees the
frictional forces are small enough such that the results obtained in this case [the
photoelastic experiments of Geng et al., frictional disks] are described quite well by a
model of frictionless particles with linear force-displacement laws [Goldenberg 2002]".
The paper does not solve its DEM packing without friction: the frictionless model is the
triangular lattice of linear springs of its section on frictionless systems (harmonic, and
one-sided under gravity with a force of 150 weights), and the experiments' quantity is the
response to the force.  Here, on the paper's frictional system (kn = 6000, kt = 3000, mu
0.94, mu_wall 0.35, F at 90 degrees on the top-centre disk), the floor profile of the
frictional packing's response (:func:`micro.load_response`: loaded less resting state) and
of its total state against, on the same disks and contacts:

- ``frictionless``: the same packing solved without friction
  (``micro.solve(..., friction=0, wall_friction=0)``: one-sided normal springs), its
  response taken from its own frictionless rest;
- ``kt / 4``, ``kt / 16``: the frictional packing with softer tangential springs (the same
  friction): the limit in which the frictional response tends to the frictionless one;

and, the paper's own frictionless model, the perfect triangular lattice of the same rows
and columns (``micro.triangular_lattice``, springs ``kn``, rigid floor, roller walls):
``lattice one-sided`` (one-sided springs under the weight, 1 per particle) and
``lattice harmonic`` (two-sided springs).

Distances: relative L2 of the coarse-grained floor profiles (Gaussian, w = 1 d,
:func:`compare.contact_stress.traction`) on ``|x| <= L/2`` against the frictional
packing's, in each state; ``peak``: the profile's maximum over the frictional one's;
``t/n``: ``sum |df_t| / sum |df_n|`` of the response over the particle contacts (how large
the frictional forces are).  Systems: the frictional DEM scene as it is (``micro.protocol =
"hexagonal"``, 2306 disks) at F = 150, 15, 1.5; its poured packing (``micro.protocol =
"deposit"``, 2320 disks, LAMMPS, cached) with its near pairs (gaps 0.1 d) at F = 30 and 3: it
takes no more (the scene file says why).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import sys
import time
import warnings

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np

import micro
from compare import contact_stress as cs
from micro.friction import OPEN, SLIP
from slab import scene
from slab.plan import make_plan

SCENE = os.path.join(os.path.dirname(_HERE), "scenes", "frictional_dem.toml")
WIDTH = 1.0


def _profile(sol, x):
    xc, fz = sol.floor_forces()
    return cs.traction(x, np.asarray(xc, float), -np.asarray(fz, float), width=WIDTH)


def _solve(net, force, **kw):
    """(loaded, response) or the reason there is none."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ld = micro.solve(net, force=force, angle=90.0, **kw)
            rest = micro.solve(net, force=0.0, angle=90.0, **{k: v for k, v in kw.items() if k != "increments"})
        return ld, micro.load_response(ld, rest), ""
    except (micro.PackingInstabilityError, ValueError) as exc:
        return None, None, f"{type(exc).__name__}: {str(exc)[:110]}"


def _tn(resp):
    """sum |df_t| / sum |df_n| of a packing response over the particle contacts."""
    ld, rs = resp.loaded, resp.rest
    n = ld.contacts.n_pairs
    dt = ld.contact_tangential_forces[:n] - rs.contact_tangential_forces[:n]
    dn = ld.contact_normal_forces[:n] - rs.contact_normal_forces[:n]
    return float(np.abs(dt).sum() / np.abs(dn).sum())


def system(label, pk, forces, gaps=0.0, max_displacement=None):
    L = float(pk.right_wall - pk.left_wall)
    x = np.linspace(-L / 2 + 1, L / 2 - 1, 4 * int(L))
    cols, rows = pk.meta.get("columns"), pk.meta.get("rows")
    print(f"\n## {label}: {pk.n_particles} disks, kn {pk.kn:g}, kt {pk.kt:g}, mu {pk.friction:g}, mu_wall "
          f"{pk.wall_friction:g}, gaps {gaps:g}; rest sum |f_t| / sum |f_n| = "
          f"{np.abs(pk.tangential_forces).sum() / np.abs(pk.normal_forces).sum():.3f}")
    print(f"{'F':>6} {'model':>18} {'open':>5} {'slip':>5} {'t/n':>6} {'d total':>8} {'d response':>10} "
          f"{'peak':>6} {'wall s':>7}  note")
    kw = dict(increments=10)
    if gaps:
        kw["gaps"] = gaps
    lat_cols = cols or round(L)
    lat_rows = rows or 29
    lattice = micro.triangular_lattice(lat_cols, lat_rows, K1=pk.kn, K2=pk.kn)
    for force in forces:
        t0 = time.perf_counter()
        ref_ld, ref, why = _solve(pk, force, **kw)
        if ref is None:
            print(f"{force:6g} {'frictional':>18}  no static state: {why}")
            continue
        ref_tot, ref_res = _profile(ref_ld, x), _profile(ref, x)
        st = ref_ld.state
        print(f"{force:6g} {'frictional':>18} {int(np.sum(st == OPEN)):5d} {int(np.sum(st == SLIP)):5d} "
              f"{_tn(ref):6.3f} {0:8.4f} {0:10.4f} {1:6.3f} {time.perf_counter() - t0:7.1f}", flush=True)
        variants = [("frictionless", pk, dict(kw, friction=0.0, wall_friction=0.0)),
                    ("kt / 4", dataclasses.replace(pk, kt=pk.kt / 4), kw),
                    ("kt / 16", dataclasses.replace(pk, kt=pk.kt / 16), kw)]
        if max_displacement:
            variants.append((f"frictionless {max_displacement:g}", pk,
                             dict(kw, friction=0.0, wall_friction=0.0, max_displacement=max_displacement)))
        for name, net, k in variants:
            t0 = time.perf_counter()
            ld, res, why = _solve(net, force, **k)
            if res is None:
                print(f"{force:6g} {name:>18}  no static state: {why}")
                continue
            st = ld.state
            a, b = _profile(ld, x), _profile(res, x)
            print(f"{force:6g} {name:>18} {int(np.sum(st == OPEN)):5d} {int(np.sum(st == SLIP)):5d} "
                  f"{_tn(res) if net.kt > 0 and k.get('friction', 1) > 0 else 0.0:6.3f} "
                  f"{np.linalg.norm(a - ref_tot) / np.linalg.norm(ref_tot):8.4f} "
                  f"{np.linalg.norm(b - ref_res) / np.linalg.norm(ref_res):10.4f} {b.max() / ref_res.max():6.3f} "
                  f"{time.perf_counter() - t0:7.1f}", flush=True)
        for name, one_sided in (("lattice one-sided", True), ("lattice harmonic", False)):
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ld = micro.solve(lattice, force=force, one_sided=one_sided, gravity=1.0)
                rs = micro.solve(lattice, force=0.0, one_sided=one_sided, gravity=1.0)
            res = micro.load_response(ld, rs)
            a, b = _profile(ld, x), _profile(res, x)
            n_open = int(np.sum(ld.open_bonds)) if one_sided else 0
            print(f"{force:6g} {name:>18} {n_open:5d} {0:5d} {0.0:6.3f} "
                  f"{np.linalg.norm(a - ref_tot) / np.linalg.norm(ref_tot):8.4f} "
                  f"{np.linalg.norm(b - ref_res) / np.linalg.norm(ref_res):10.4f} {b.max() / ref_res.max():6.3f} "
                  f"{time.perf_counter() - t0:7.1f}  {lat_cols} x {lat_rows}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="hexagonal,poured", help="comma-separated: hexagonal, poured")
    args = ap.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    base = scene.load(SCENE)
    with results.record("friction_90", argv):
        if "hexagonal" in cases:
            pk = make_plan(base.with_values({"micro.protocol": "hexagonal"})).pairing.micro.build()
            system("hexagonal packing (frictional_dem, micro.protocol = hexagonal)", pk, (150.0, 15.0, 1.5),
                   max_displacement=0.2)
        if "poured" in cases:
            pk = make_plan(base.with_values({"micro.protocol": "deposit"})).pairing.micro.build()
            system("poured packing (frictional_dem, LAMMPS, seed 1)", pk, (30.0, 3.0), gaps=0.1)
        print(f"\nload average at the end: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
