"""Micro versus continuum for one scene: the seed's three figures.

A triangular lattice of 24 rows (h ~ 20 d) and 41 columns on a rigid floor between
roller walls, pushed down at the top centre.  Writes into the folder given as the
first argument (default ``overlay_out``):

- ``overlay_floor.png/pdf``: -h sigma_zz at the floor vs x/h: continuum (series),
  micro floor forces per unit length, coarse-grained micro stress for w = 1 and 3 d;
- ``overlay_contours.png/pdf``: coarse-grained micro -h sigma_zz next to the continuum;
- ``overlay_chains.png/pdf``: the force chains.

Run:  python examples/overlay.py [folder] [rows] [columns]
"""

import sys

import compare
import micro


def main(folder="overlay_out", rows=24, columns=41):
    net = micro.triangular_lattice(columns, rows, K1=1.0, K2=1.0)
    ov = compare.overlay.compute(net, angle=90.0, floor="rigid", walls="roller", widths=(1.0, 3.0))
    paths = compare.overlay.save_all(ov, folder)
    # how close the two pictures are (compare.measures)
    for name, d in ov.distances.items():
        print(f"h/d = {ov.h:.2f}: {name} = {d.value:.3%}  ({compare.measures.DESCRIPTIONS[name]})")
    for kind, p in paths.items():
        print(f"{kind}: {', '.join(p)}")
    return ov, paths


if __name__ == "__main__":
    args = sys.argv[1:]
    main(args[0] if args else "overlay_out", *(int(a) for a in args[1:3]))
