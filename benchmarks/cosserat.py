"""The Cosserat slab: its classical limit l -> 0, its cost beside the classical solve, and the
coarse-grained antisymmetric stress of a frictional packing against the kernel width.

    python benchmarks/cosserat.py            # l/h = 0.2 ... 0.025
    python benchmarks/cosserat.py --big      # and l/h = 0.0125 (~180 000 unknowns)

1. Isotropic slab (E = 1, nu = 1/4), L = 2h, rigid floor, roller walls, vertical unit force;
   mu_c = mu/2 (N = 0.58); the mesh resolves the rotation boundary layer, l/N wide
   (h_max = l, h_min = 0.004 h; h_max = l/2 changes the numbers in the third digit).  Max
   |floor stress - classical| over |x| <= 0.6 h relative to the classical peak (classical:
   P3, resolution 2), with the rotation held at the floor (phi = 0; also the signed
   difference at x = 0 divided by l/h) and free (m_z = 0); the time of the Cosserat solve and
   of the classical P2 solve on the same mesh, side by side.
2. ``micro.hexagonal_packing(41, 21)`` under 80 weights at 90 deg: the largest
   coarse-grained |s_xz - s_zx| along z = h/2 for Gaussian kernels of width w, beside the
   Cosserat slab's (Voigt moduli).
"""

from __future__ import annotations

import argparse
import importlib.util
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
from continuum import CosseratMaterial, Material, PointForce, Slab, cosserat, solve  # noqa: E402
from micro.equivalent import floor_level  # noqa: E402


def limit_table(lengths):
    mc = Material.isotropic(1.0, 0.25)
    lam, mu = mc.lame
    x = np.linspace(-0.6, 0.6, 25)
    ref = solve(Slab(2.0, 1.0, mc), PointForce(), order=3, resolution=2).floor_stress(x)
    peak = np.abs(ref).max()
    print(f"{'l/h':>6} {'dofs':>7} {'phi=0 at floor':>15} {'(x=0)/l':>8} {'phi free':>9} {'t cosserat s':>13} "
          f"{'t classical s':>14} {'ratio':>6}")
    prev = None
    for ell in lengths:
        m = CosseratMaterial.from_classical(mc, 0.5 * mu, ell)
        knobs = dict(h_max=ell, h_min=0.004)
        d = []
        for fr in ("fixed", "free"):
            t = time.perf_counter()
            sol = cosserat.solve(Slab(2.0, 1.0, m), PointForce(), **knobs, floor_rotation=fr)
            tc = time.perf_counter() - t
            diff = (sol.floor_stress(x) - ref) / peak
            d.append(float(np.abs(diff).max()))
            if fr == "fixed":
                centre = float(diff[len(x) // 2] / ell)
        t = time.perf_counter()
        solve(Slab(2.0, 1.0, mc), PointForce(), **knobs)
        tk = time.perf_counter() - t
        rate = "" if prev is None else f"  (free: x{prev / d[1]:.2f} per halving)"
        prev = d[1]
        print(f"{ell:6.4f} {sol.info['n_dofs']:7d} {d[0]:15.2e} {centre:8.3f} {d[1]:9.2e} {tc:13.2f} {tk:14.2f} "
              f"{tc / tk:6.1f}{rate}", flush=True)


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
