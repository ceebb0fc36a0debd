"""A frictional packing under a vertical and an oblique point force against its Cosserat slab.

The packing: :func:`micro.hexagonal_packing` (slightly polydisperse frictional disks,
kn = 6000, kt = 3000, mu = 0.94, at rest under gravity).  The continuum: the slab of
:func:`micro.equivalent_slab` with the packing's Voigt Cosserat moduli
(:func:`micro.cosserat_moduli`), rigid floor holding the rotation, roller walls, the same
point force; the classical slab of the same ``lambda``, ``mu`` beside it.  The micro
response is the loaded state less the state under gravity alone (the continuum is linear
and weightless: :func:`micro.load_response`, the pipeline's ``state = "response"``).  Three panels per force angle:

1. the floor stress ``-sigma_zz h / F``: the packing's floor contact forces per unit floor
   length (:func:`micro.equivalent.floor_stress`), the Cosserat and the classical slab;
2. the rotation along a band at mid-height: every particle's rotation, their Gaussian
   running mean (width 2 d), the continuum microrotation ``phi`` and macro-rotation ``omega``;
3. the antisymmetric stress ``(s_xz - s_zx) h / F`` along the same line: the packing's
   coarse-grained stress (Gaussian kernel, :func:`compare.coarse_grain`) and the continuum's.

    python examples/cosserat_packing.py [--out DIR] [--columns 41 --rows 21] [--force 80]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import compare
import micro
from continuum import PointForce, Slab, solve
from core.figures import MICRO, axis_label, legend, new_figure, save_figure, style
from micro.equivalent import floor_level
from micro.equivalent import floor_stress as micro_floor_stress

ANGLES = (90.0, 75.0)


def _running_mean(x, values, grid, width):
    w = np.exp(-0.5 * ((grid[:, None] - x[None, :]) / width) ** 2)
    return (w @ values) / w.sum(axis=1)


def main(argv=None):
    p = argparse.ArgumentParser(description="a frictional packing against its Cosserat slab")
    p.add_argument("--out", type=Path, default=Path("cosserat_packing_out"))
    p.add_argument("--columns", type=int, default=41)
    p.add_argument("--rows", type=int, default=21)
    p.add_argument("--force", type=float, default=80.0, help="point force in mean particle weights")
    p.add_argument("--seed", type=int, default=2)
    p.add_argument("--cg-width", type=float, default=1.5, help="coarse-graining width (diameters)")
    p.add_argument("--h-max", type=float, default=0.25, help="continuum element size far from the load (d)")
    args = p.parse_args(argv)

    pk = micro.hexagonal_packing(args.columns, args.rows, seed=args.seed)
    mat, minfo = micro.cosserat_moduli(pk, full_output=True)
    slab = micro.equivalent_slab(pk, moduli=mat)
    classical = Slab(slab.width, slab.height, mat.classical, floor=slab.floor, walls=slab.walls)
    h, z0 = slab.height, floor_level(pk)
    F = args.force
    base = micro.solve(pk, force=0.0)
    print(f"packing {args.columns} x {args.rows}: {pk.n_particles} particles, coordination "
          f"{minfo['coordination']:.2f}; slab {slab.width:.2f} x {h:.2f} d")
    print(f"Voigt Cosserat moduli: lambda = {mat.lam:.1f}, mu = {mat.mu:.1f}, mu_c = {mat.mu_c:.1f}, "
          f"B = {mat.bending:.1f}  (l = {mat.length:.3f} d, N = {mat.coupling_number:.3f}, anisotropic rest "
          f"{minfo['residual']:.3f})")
    band = np.flatnonzero(np.abs(pk.positions[:, 1] - z0 - 0.5 * h) <= 1.0)
    xline = np.linspace(-0.5 * slab.width + 1.0, 0.5 * slab.width - 1.0, 161)
    line_c = np.column_stack([xline, np.full_like(xline, 0.5 * h)])
    line_pk = line_c + [0.0, z0]

    fig = new_figure(figsize=(13.0, 7.2), layout="constrained")
    axes = fig.subplots(len(ANGLES), 3)
    out = {"moduli": mat, "angles": {}}
    print(f"\n{'angle':>5} {'L2 floor cosserat':>18} {'L2 floor classical':>19} {'corr rot':>9} "
          f"{'max |asym| CG':>14} {'max |asym| cont':>16}")
    for row, angle in zip(axes, ANGLES):
        sol = micro.solve(pk, force=F, angle=angle)
        response = micro.load_response(sol, base)  # the loaded state less the resting state
        cs = solve(slab, PointForce(F, angle), h_max=args.h_max)
        cl = solve(classical, PointForce(F, angle), h_max=args.h_max)
        # floor: the load's share of the floor forces per unit length
        xf, resp = micro_floor_stress(response)
        inside = np.abs(xf) <= 0.5 * slab.width
        xf, resp = xf[inside], resp[inside]
        s_cos, s_cl = cs.floor_stress(xf), cl.floor_stress(xf)
        l2 = [float(np.linalg.norm(resp - s) / np.linalg.norm(resp)) for s in (s_cos, s_cl)]
        ax = row[0]
        xs = np.linspace(-0.5 * slab.width, 0.5 * slab.width, 401)
        ax.plot(xf / h, -resp * h / F, label="packing (floor forces / length)", **style("micro"))
        ax.plot(xs / h, -cs.floor_stress(xs) * h / F, label="Cosserat slab", **style("continuum"))
        ax.plot(xs / h, -cl.floor_stress(xs) * h / F, label="classical slab", **style("continuum_fe"))
        ax.set_xlabel(axis_label("x"))
        ax.set_ylabel(r"$-\sigma_{zz}(x, 0)$ [F/h]")
        ax.set_title(f"floor stress, force at {angle:g} deg", fontsize=9)
        legend(ax)
        # rotations along the mid-height band
        xr, rot = pk.positions[band, 0], response.rotations[band]
        mean = _running_mean(xr, rot, xline, 2.0)
        phi, omega = cs.rotation(line_c), cs.macro_rotation(line_c)
        corr = float(np.corrcoef(np.interp(xr, xline, phi), rot)[0, 1])
        ax = row[1]
        ax.plot(xr / h, rot * 1e3, color=MICRO, marker=".", ms=2.5, ls="none", alpha=0.5,
                label=r"particles, $|z - h/2| \leq d$")
        ax.plot(xline / h, mean * 1e3, color=MICRO, lw=1.2, label="particles, running mean (2 d)")
        ax.plot(xline / h, phi * 1e3, label=r"Cosserat $\varphi$", **style("continuum"))
        ax.plot(xline / h, omega * 1e3, label=r"Cosserat $\omega$", **style("continuum_fe"))
        ax.set_xlabel(axis_label("x"))
        ax.set_ylabel("rotation at z = h/2 [mrad], counter-clockwise")
        ax.set_title(f"rotations, F = {F:g} weights", fontsize=9)
        legend(ax)
        # antisymmetric stress along the same line
        cg = compare.coarse_grain(response, line_pk, width=args.cg_width, full=True)
        asym_cg = cg[:, 0, 1] - cg[:, 1, 0]
        st = cs.stress(line_c)
        asym_c = st[:, 2] - st[:, 3]
        ax = row[2]
        ax.plot(xline / h, asym_cg * h / F, label=f"packing, coarse-grained (w = {args.cg_width:g} d)",
                **style("coarse_grained"))
        ax.plot(xline / h, asym_c * h / F, label="Cosserat slab", **style("continuum"))
        ax.axhline(0.0, color="0.7", lw=0.6)
        ax.set_xlabel(axis_label("x"))
        ax.set_ylabel(r"$(\sigma_{xz} - \sigma_{zx})(x, h/2)$ [F/h]")
        ax.set_title("antisymmetric stress at z = h/2", fontsize=9)
        legend(ax)
        print(f"{angle:5.0f} {l2[0]:18.3f} {l2[1]:19.3f} {corr:9.3f} {np.abs(asym_cg).max() * h / F:14.2e} "
              f"{np.abs(asym_c).max() * h / F:16.2e}")
        out["angles"][angle] = dict(l2_cosserat=l2[0], l2_classical=l2[1], rotation_correlation=corr,
                                    asym_cg=asym_cg, asym_continuum=asym_c, x=xline, phi=phi, omega=omega,
                                    rotation_mean=mean, floor_x=xf, floor_micro=resp, floor_cosserat=s_cos,
                                    floor_classical=s_cl, reactions=cs.reactions)
    out["figure"] = save_figure(fig, args.out, "cosserat_packing")
    print(f"\nfigure: {out['figure'][0]}")
    return out


if __name__ == "__main__":
    main()
