"""Micro meets continuum: exact coarse-graining of network forces into a stress field,
the one pipeline that pairs a network with its continuum slab, the micro-continuum
distances, overlays on the continuum Green's function, and crossover studies versus
system size.

``compare.coarse_grain(sol, points, width=1.0, kernel="gaussian")`` -> (n, 3) stress at
any points (a plain function).  The array-level API lives in
:mod:`compare.contact_stress` (:class:`~compare.contact_stress.Contacts`,
:func:`~compare.contact_stress.stress`, :func:`~compare.contact_stress.stress_grid`, ...).

- :mod:`compare.measures`: the floor distance, the coarse-grained floor distance and the
  bulk distance (one definition each);
- :mod:`compare.pipeline`: ``run(Pairing(...))`` builds a network, its solution, the
  equivalent slab, the continuum solution, the coarse-grained fields and the measures,
  only what is asked for;
- :mod:`compare.overlay`: ``compute(net, ...)`` then ``save_all(ov, folder)`` (floor
  profile, side-by-side contour maps, force chains; PNG + PDF);
- :mod:`compare.crossover`: ``run(rows=[...], K1, K2, floor, walls, width, kernel, ...)``
  -> ``CrossoverResult`` (``.table``, ``.fit``, ``.summary()``, ``.plot(folder)``), and
  ``run_matrix`` over anisotropies and floors;
- :mod:`compare.ensemble`: disorder averaging, ``floor_profiles(columns, rows, seeds, ...)``
  (ensemble-mean floor profiles and coarse-grained fields with standard errors) and
  ``disorder_crossover(rows, seeds, ...)`` (a disordered crossover against the perfect
  lattice's and the effective moduli, single realisations and the ensemble mean);
- :mod:`compare.force_chains`: the load fraction carried by forces above the mean,
  slice by slice through the depth.

The pipeline, measure, plotting and study modules import the continuum and micro
packages and are loaded on first use.
"""

import importlib

from . import contact_stress, kernels
from .contact_stress import Contacts, coarse_grain, coarse_grain_grid, floor_stress
from .kernels import Kernel, kernel

_LAZY = ("measures", "pipeline", "overlay", "crossover", "force_chains", "ensemble")

__all__ = ["coarse_grain", "coarse_grain_grid", "contact_stress", "kernels", "Contacts", "floor_stress", "Kernel",
           "kernel", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'compare' has no attribute {name!r}")
