"""Where does the network become elastic?  The crossover for every anisotropy and floor.

For K1/K2 = 1, 0.1, 0.01 (K2 = 1) on a rigid floor and on a compliant Winkler floor, the
relative L2 distance between the micro floor forces and the continuum Green's function of
the equivalent slab is measured over lattice sizes and fitted by a power law in h/d; the
table says at which height it falls below 10 %, 5 % and 1 %.  Then the fraction of the
vertical load that the forces larger than the mean carry, slice by slice through the depth
(the seed finds about 80 % in a packing), for a lattice and two disordered networks.

Writes ``matrix.txt/png/pdf``, one folder per case, and ``force_fraction.png/pdf`` into the
folder given as the first argument (default ``crossover_matrix_out``)::

    python examples/crossover_matrix.py [folder] [--quick]

The full run (rows 4 to 256) takes about a minute on two cores; ``--quick`` stops at 32 rows.
"""

import sys

import numpy as np

from compare import crossover, force_chains


def main(folder="crossover_matrix_out", quick=False):
    rows = [4, 8, 16, 32] if quick else list(crossover.DEFAULT_ROWS)
    results = crossover.run_matrix(rows=rows, out=folder, progress=not quick, bulk=not quick)
    print(crossover.matrix_summary(results))
    fractions = force_chains.study(rows=16 if quick else 40, columns=25 if quick else 61)
    force_chains.plot_fractions(fractions, folder)
    for ff in fractions:
        print(f"{ff.label}: forces > mean carry {np.mean(ff.strong):.0%} of the load on average")
    return results, fractions


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    main(args[0] if args else "crossover_matrix_out", quick="--quick" in sys.argv)
