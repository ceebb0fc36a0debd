"""The Cosserat slab: its classical limit l -> 0, its cost beside the classical solve, and the
coarse-grained antisymmetric stress of a frictional packing against the kernel width.

    python benchmarks/cosserat.py            # l/h = 0.2 ... 0.025
    python benchmarks/cosserat.py --big      # and l/h = 0.0125 (~180 000 unknowns)

1. Isotropic slab (E = 1, nu = 1/4), L = 2h, rigid floor, roller walls, vertical unit force;
   mu_c = mu/2 (N = 0.58); the mesh resolves the rotation boundary layer, l/N wide
   (h_max = l, h_min = 0.004 h).  Max |floor stress - classical| over |x| <= 0.6 h relative
   to the classical peak (classical: P3 graded to 0.002 h, h_max = 0.05 h), with the rotation
   held at the floor (phi = 0; also the signed difference at x = 0 divided by l/h) and free
   (m_z = 0); the time of the Cosserat solve and of the classical P2 solve on the same mesh,
   side by side.  Then where the held rotation's first-order term lives: the held-minus-free
   floor difference per l at x = 0 against the floor-layer prediction of
   continuum.cosserat's docstring (-N l (2 dtau/dx + d sigma/d delta), from the classical
   field alone), and the distances of sigma_zz on the lines z = h/4 and h/2 (relative to
   their own peaks) held and free, with their difference per l; a mesh check (P3, h_max/4)
   of the held value at l/h = 0.05.
2. ``micro.hexagonal_packing(41, 21)`` under 80 weights at 90 deg: the largest
   coarse-grained |s_xz - s_zx| along z = h/2 for Gaussian kernels of width w, beside the
   Cosserat slab's (Voigt moduli).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np  # noqa: E402

import compare  # noqa: E402
import micro  # noqa: E402
from continuum import CosseratMaterial, Floor, Material, PointForce, Slab, cosserat, solve  # noqa: E402
from micro.equivalent import floor_level  # noqa: E402


def _reference(mc, x, lines):
    """The classical slab (P3, graded to 0.002 h at the load, h_max = 0.05 h): floor stress,
    sigma_zz on the lines, the x-derivative of the floor shear traction, and the derivative
    of the floor stress and of the lines' sigma_zz with respect to a slip length ``delta``
    (a Winkler floor ``kt = mu / delta``, ``kn`` 1e7: ``u_x = delta du_x/dz`` at the floor),
    by a difference at ``delta = 1e-3 h`` on the same mesh."""
    lam, mu = mc.lame
    knobs = dict(order=3, h_min=0.002, h_max=0.05)
    c0 = solve(Slab(2.0, 1.0, mc), PointForce(), **knobs)
    eps = 1e-4
    tau = lambda xx: c0.stress(np.column_stack([xx, np.zeros_like(xx)]))[:, 2]  # noqa: E731
    dtau = (tau(x + eps) - tau(x - eps)) / (2 * eps)
    d = 1e-3
    c1 = solve(Slab(2.0, 1.0, mc, floor=Floor.winkler(1e7, mu / d)), PointForce(), **knobs)
    f0 = c0.floor_stress(x)
    l0 = {z: c0.stress(p)[:, 1] for z, p in lines.items()}
    return dict(floor=f0, lines=l0, dtau=dtau, slip_floor=(c1.floor_stress(x) - f0) / d,
                slip_lines={z: (c1.stress(p)[:, 1] - l0[z]) / d for z, p in lines.items()}, n_dofs=c0.info["n_dofs"])


def limit_table(lengths, mesh_check=0.05):
    mc = Material.isotropic(1.0, 0.25)
    lam, mu = mc.lame
    N = math.sqrt(0.5 / 1.5)  # mu_c = mu / 2
    x = np.linspace(-0.6, 0.6, 25)
    i0 = len(x) // 2
    lines = {z: np.column_stack([x, np.full_like(x, z)]) for z in (0.25, 0.5)}
    ref = _reference(mc, x, lines)
    peak = np.abs(ref["floor"]).max()
    # the floor layer where phi = 0 is held (module docstring of continuum.cosserat): the
    # floor stress changes by -2 N l dtau/dx inside it and, outside, by the field of a
    # negative slip length N l (-N l d sigma/d delta); both first order in l
    layer = -2 * N * ref["dtau"] / peak
    slip = -N * ref["slip_floor"] / peak
    print(f"classical reference: P3, h_min = 0.002 h, h_max = 0.05 h ({ref['n_dofs']} dofs)")
    print(f"floor layer prediction for (held - free) / l at x = 0: {layer[i0] + slip[i0]:.3f} "
          f"(inner -2 N dtau/dx: {layer[i0]:.3f}, outer slip: {slip[i0]:.3f})\n")
    print(f"{'l/h':>6} {'dofs':>7} {'phi=0 at floor':>15} {'(x=0)/l':>8} {'phi free':>9} {'t cosserat s':>13} "
          f"{'t classical s':>14} {'ratio':>6}")
    prev, rows = None, []
    for ell in lengths:
        m = CosseratMaterial.from_classical(mc, 0.5 * mu, ell)
        knobs = dict(h_max=ell, h_min=0.004)
        d, r = [], {}
        for fr in ("fixed", "free"):
            t = time.perf_counter()
            sol = cosserat.solve(Slab(2.0, 1.0, m), PointForce(), **knobs, floor_rotation=fr)
            tc = time.perf_counter() - t
            diff = (sol.floor_stress(x) - ref["floor"]) / peak
            r[fr] = (diff, {z: (sol.stress(p)[:, 1] - ref["lines"][z]) / np.abs(ref["lines"][z]).max()
                            for z, p in lines.items()})
            d.append(float(np.abs(diff).max()))
            if fr == "fixed":
                centre = float(diff[i0] / ell)
        t = time.perf_counter()
        solve(Slab(2.0, 1.0, mc), PointForce(), order=2, **knobs)
        tk = time.perf_counter() - t
        rate = "" if prev is None else f"  (free: x{prev / d[1]:.2f} per halving)"
        prev = d[1]
        rows.append((ell, r))
        print(f"{ell:6.4f} {sol.info['n_dofs']:7d} {d[0]:15.2e} {centre:8.3f} {d[1]:9.2e} {tc:13.2f} {tk:14.2f} "
              f"{tc / tk:6.1f}{rate}", flush=True)
    print("\nphi held against phi free: where the first-order term lives (sigma_zz; the lines relative to "
          "their own peak)")
    print(f"{'l/h':>6} {'(held-free)/l x=0':>18} {'predicted':>9} {'max |held-pred|/l':>17} "
          f"{'z=h/4: held':>11} {'free':>9} {'max|h-f|/l':>10} {'z=h/2: held':>11} {'free':>9} {'max|h-f|/l':>10}")
    for ell, r in rows:
        hf = (r["fixed"][0] - r["free"][0]) / ell
        cols = []
        for z in lines:
            a, b = r["fixed"][1][z], r["free"][1][z]
            cols += [np.abs(a).max(), np.abs(b).max(), np.abs(a - b).max() / ell]
        print(f"{ell:6.4f} {hf[i0]:18.3f} {layer[i0] + slip[i0]:9.3f} {np.abs(hf - layer - slip).max():17.3f} "
              f"{cols[0]:11.2e} {cols[1]:9.2e} {cols[2]:10.4f} {cols[3]:11.2e} {cols[4]:9.2e} {cols[5]:10.4f}",
              flush=True)
    if mesh_check:
        ell = mesh_check
        m = CosseratMaterial.from_classical(mc, 0.5 * mu, ell)
        out = []
        for order, hm, hmin in ((2, ell, 0.004), (3, ell / 4, 0.002)):
            s = cosserat.solve(Slab(2.0, 1.0, m), PointForce(), order=order, h_max=hm, h_min=hmin)
            out.append((order, hm, s.info["n_dofs"], float((s.floor_stress(x[i0:i0 + 1])[0] - ref["floor"][i0])
                                                           / peak / ell)))
        print(f"\nmesh check at l/h = {ell:g}, phi held: (x=0)/l = " + ", ".join(
            f"{v:.4f} (P{o}, h_max = {hm:g}, {n} dofs)" for o, hm, n, v in out)
              + ": the held term is not a discretisation error", flush=True)


def antisymmetric_table(widths):
    pk = micro.hexagonal_packing(41, 21, seed=2)
    mat = micro.cosserat_moduli(pk)
    slab = micro.equivalent_slab(pk, moduli=mat)
    h, z0 = slab.height, floor_level(pk)
    F = 80.0
    base = micro.solve(pk, force=0.0)
    sol = micro.solve(pk, force=F, angle=90.0)
    x = np.linspace(-0.4 * slab.width, 0.4 * slab.width, 161)
    line = np.column_stack([x, np.full_like(x, 0.5 * h)])
    cs = solve(slab, PointForce(F, 90.0), h_max=0.25)
    st = cs.stress(line)
    print(f"\npacking 41 x 21, F = {F:g} weights at 90 deg; Cosserat slab l = {mat.length:.3f} d, N = "
          f"{mat.coupling_number:.3f}: max |s_xz - s_zx| h/F at z = h/2, |x| <= 0.4 L")
    print(f"{'w / d':>6} {'coarse-grained':>15}")
    for w in widths:
        cg = compare.coarse_grain(sol, line + [0, z0], width=w, full=True) - \
            compare.coarse_grain(base, line + [0, z0], width=w, full=True)
        print(f"{w:6.2f} {np.abs(cg[:, 0, 1] - cg[:, 1, 0]).max() * h / F:15.2e}", flush=True)
    print(f"{'slab':>6} {np.abs(st[:, 2] - st[:, 3]).max() * h / F:15.2e}  (pointwise FE, P2, h_max = 0.25 d)")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--big", action="store_true", help="also l/h = 0.0125")
    args = p.parse_args(argv)
    with results.record("cosserat", argv if argv is not None else sys.argv[1:]):
        limit_table((0.2, 0.1, 0.05, 0.025) + ((0.0125,) if args.big else ()))
        antisymmetric_table((1.0, 1.5, 3.0, 6.0))


if __name__ == "__main__":
    main()
