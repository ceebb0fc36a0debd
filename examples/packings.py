"""The two packings of the paper, poured with LAMMPS, and a picture of each.

1. frictionless polydisperse disks (radii uniform within 10 % of the largest), poured
   between two walls onto a floor and relaxed to rest;
2. the paper's frictional DEM packing: 80 columns, 29 rows, dR/R = 8e-3, kn = 6000,
   kt = 3000 (mean weights per mean diameter), mu = 0.94 between particles and 0.35 with
   the walls and the floor.

Each picture shows the disks with their radii and the resting contact forces (width
proportional to the force, compression grey); rattlers are filled.

    python examples/packings.py [--out DIR] [--columns 40 --rows 20] [--paper-columns 80 --paper-rows 29]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import micro
from core.figures import save_figure
from micro.plots import packing as packing_plot


def main(argv=None):
    p = argparse.ArgumentParser(description="the paper's two packings, poured with LAMMPS")
    p.add_argument("--out", type=Path, default=Path("packings_out"))
    p.add_argument("--columns", type=int, default=40, help="frictionless packing: wall distance / d")
    p.add_argument("--rows", type=int, default=20)
    p.add_argument("--paper-columns", type=int, default=80, help="frictional packing (the paper's 80 x 29)")
    p.add_argument("--paper-rows", type=int, default=29)
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    systems = {
        "frictionless": micro.deposit(args.columns, args.rows, polydispersity=0.1, seed=args.seed),
        "frictional": micro.deposit(args.paper_columns, args.paper_rows, polydispersity=8e-3, friction=0.94,
                                    wall_friction=0.35, kn=6000.0, kt=3000.0, seed=args.seed),
    }
    for name, pk in systems.items():
        fig, ax, _ = packing_plot(pk)
        ax.set_title(f"{name}: {pk.n_particles} disks, {pk.n_bonds} contacts, {len(pk.rattlers)} rattlers, "
                     f"mu = {pk.friction:g}, mu_wall = {pk.wall_friction:g}", fontsize=9)
        save_figure(fig, args.out, f"packing_{name}")
        print(f"{name:>12}: {pk.n_particles} particles, {pk.n_bonds} contacts, {len(pk.rattlers)} rattlers, "
              f"{pk.meta['steps']} steps, kinetic energy per particle {pk.meta['kinetic_energy']:.2g}, "
              f"{pk.meta['wall_time']:.1f} s")
    return systems


if __name__ == "__main__":
    main()
