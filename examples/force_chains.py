"""Force chains in spring networks, in the style of the seed's figures.

1. a triangular lattice of harmonic springs with a vertical force at the top centre;
2. the same lattice with one-sided springs under gravity, force = 150 particle weights
   (horizontal springs below the load open; the floor response has two peaks);
3. a disordered, diluted network of the seed's ensemble under 1 % isotropic
   compression, and the force distribution P(f/<f>) of a small ensemble with its
   fitted exponential tail.

    python examples/force_chains.py [--out DIR] [--columns 61] [--rows 30] [--systems 20]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import micro
from micro.distribution import force_distribution
from micro.lattice import SEED_ENSEMBLE
from micro.plots import force_chains, force_distribution_plot
from core.figures import save_figure


def main(argv=None):
    p = argparse.ArgumentParser(description="force-chain pictures of spring networks")
    p.add_argument("--out", type=Path, default=Path("force_chains_out"))
    p.add_argument("--columns", type=int, default=61)
    p.add_argument("--rows", type=int, default=30)
    p.add_argument("--systems", type=int, default=20)
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    net = micro.triangular_lattice(args.columns, args.rows)
    half = min(15, args.columns // 2)
    harmonic = micro.solve(net, force=1.0)
    fig, ax, _ = force_chains(harmonic, xlim=(-half, half))
    ax.set_title("harmonic springs, vertical force at the top centre")
    save_figure(fig, args.out, "harmonic", dpi=120)

    one_sided = micro.solve(net, force=150.0, gravity=1.0, one_sided=True)
    weight = micro.solve(net, force=0.0, gravity=1.0, one_sided=True)
    # forces in particle weights: the applied force is 150 of them
    fig, ax, _ = force_chains(one_sided, xlim=(-half, half), force_unit="mg")
    ax.set_title("one-sided springs, gravity, force = 150 weights")
    save_figure(fig, args.out, "one_sided", dpi=120)
    x, fz = one_sided.floor_forces()
    response = -(fz - weight.floor_forces()[1])

    sols = [micro.compress(micro.triangular_lattice(**SEED_ENSEMBLE, seed=s), strain=0.01)
            for s in range(args.systems)]
    # forces in spring constant x diameter (a prescribed strain, no applied force); forces
    # below the mean dotted, as in the paper's diluted network
    fig, ax, _ = force_chains(sols[0], force_unit="K d", split_at_mean=True)  # the paper's fig. 3
    ax.set_title("disordered network, 1 % isotropic compression")
    save_figure(fig, args.out, "disordered", dpi=120)
    dist = force_distribution([s.bond_forces for s in sols])
    fig, ax, _ = force_distribution_plot(dist)
    save_figure(fig, args.out, "distribution", dpi=120)

    dilution = np.mean([micro.dilution(s.network) for s in sols])
    print(f"one-sided: {one_sided.open_bonds.sum()} open bonds, {one_sided.info['iterations']} active-set "
          f"iterations; floor response peaks at x = {x[np.argmax(response)]:+.1f} "
          f"(centre {response[np.argmin(np.abs(x))]:.2f}, peak {response.max():.2f})")
    print(f"disordered ensemble of {args.systems}: dilution {100 * dilution:.1f} %, "
          f"tail slope {dist.slope:.2f} +- {dist.slope_error:.2f}, "
          f"tensile fraction {100 * dist.tensile_fraction:.1f} %")
    return dict(one_sided=one_sided, response=(x, response), distribution=dist, dilution=dilution)


if __name__ == "__main__":
    main()
