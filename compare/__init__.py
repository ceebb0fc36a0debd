"""Micro meets continuum: exact coarse-graining of network forces into a stress field,
overlays on the continuum Green's function, and crossover studies versus system size.

``compare.coarse_grain(sol, points, width=1.0, kernel="gaussian")`` -> (n, 3) stress
(see ``shared/INTERFACE.md``); the module :mod:`compare.coarse_grain` is itself callable
and holds the array-level API (:class:`~compare.coarse_grain.Contacts`,
:func:`~compare.coarse_grain.stress`, :func:`~compare.coarse_grain.stress_grid`, ...).
The plotting and study modules import the continuum and micro packages and are
loaded on first use:

- :mod:`compare.overlay`: ``compute(net, ...)`` then ``save_all(ov, folder)`` (floor
  profile, side-by-side contour maps, force chains; PNG + PDF);
- :mod:`compare.crossover`: ``run(rows=[...], K1, K2, floor, walls, width, kernel, ...)``
  -> ``CrossoverResult`` (``.table``, ``.fit``, ``.summary()``, ``.plot(folder)``), and
  ``run_matrix`` over anisotropies and floors;
- :mod:`compare.force_chains`: the load fraction carried by forces above the mean,
  slice by slice through the depth.
"""

import importlib

from . import coarse_grain, kernels
from .coarse_grain import Contacts, floor_stress
from .kernels import Kernel, kernel

_LAZY = ("overlay", "crossover", "force_chains")

__all__ = ["coarse_grain", "kernels", "Contacts", "floor_stress", "Kernel", "kernel", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'compare' has no attribute {name!r}")
