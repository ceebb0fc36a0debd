"""The continuum Green's function of a slab: how the floor response changes with anisotropy.

Solves the finite-element problem (``continuum.solve`` with an accuracy request) for lattice
materials from isotropic (K1 = K2) to near-isostatic (K1/K2 = 1e-3), on a rigid floor, and
plots -sigma_zz [F/h] at the floor against x/h (PNG and PDF), with the semi-analytical series on top.  The single
peak under the load splits in two, moving to x = +-h/sqrt(3) (the characteristics of the
isostatic lattice).  Prints the error estimate of each solve and its true error against the series.

Run:  python examples/green_function.py [folder]
"""

import sys
import warnings
from pathlib import Path

import numpy as np

from continuum import Material, NearSingularMaterialWarning, PointForce, Slab, series, solve
from core import figures as fs


def main(folder="green_function_out", ratios=(1.0, 0.1, 1e-2, 1e-3), rtol=1e-3):
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    x = np.linspace(-1.5, 1.5, 301)
    fig = fs.new_figure((7, 4.2))
    ax = fig.add_subplot()
    results = {}
    for r in ratios:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NearSingularMaterialWarning)  # we know: the fan is resolved
            slab = Slab(width=3.0, height=1.0, material=Material.lattice(r, 1.0))
        sol = solve(slab, PointForce(1.0, 90.0), rtol=rtol)
        s, ref = sol.floor_stress(x), series.floor_stress(slab, PointForce(1.0, 90.0), x)
        err = np.max(np.abs(s - ref)) / np.max(np.abs(ref))
        peak = abs(x[np.argmin(s)])
        results[r] = {"x": x, "sigma_zz": s, "error": err, "estimate": sol.error_estimate, "peak_x": peak}
        print(f"K1/K2 = {r:g}: P{sol.info['order']}, {sol.info['n_dofs']} dofs, "
              f"error estimate {sol.error_estimate:.1e}, true error {err:.1e}, peak at |x|/h = {peak:.3f}")
        ax.plot(x, -s, lw=1.8, color=f"C{len(results) - 1}", label=f"K1/K2 = {r:g}, FE")
        ax.plot(x, -ref, "k:", lw=0.8, label="series" if len(results) == 1 else None)
    ax.axvline(1 / np.sqrt(3), color="0.6", lw=0.6, ls="--")
    ax.axvline(-1 / np.sqrt(3), color="0.6", lw=0.6, ls="--")
    ax.set_xlabel(fs.axis_label("x", "h"))
    ax.set_ylabel(fs.stress_label(floor=True))
    ax.set_title("slab L = 3h on a rigid floor, roller walls; dotted: series; dashed: x = ±h/√3",
                 fontsize=fs.TITLE_SIZE)
    fs.legend(ax)
    fig.tight_layout()
    paths = fs.save_figure(fig, out, "green_function", dpi=110)
    print(f"wrote {' and '.join(paths)}")
    return results


if __name__ == "__main__":
    main(*sys.argv[1:2])
