"""The work budget of a finite-element solve, predicted from the mesh spec before meshing.

:func:`predict` turns a :class:`meshes.MeshSpec` and the element order into the unknowns and
the peak memory of the solve, without meshing:

- elements ``n_e``: :meth:`meshes.MeshSpec.estimated_elements` (the size field integrated
  over the slab);
- unknowns: a triangulation has about ``n_e / 2`` nodes and ``3 n_e / 2`` edges, so a vector
  Pk field has about ``k**2 n_e`` unknowns (the pressure of the mixed formulation adds the
  scalar P(k-1) count, P1 for k <= 2);
- memory: the assembly holds every element matrix at once, ``(k + 1)**2 (k + 2)**2`` entries
  per element (value and two indices, then the sparse matrix they are summed into), and the
  factorisation of a 2D finite-element matrix fills about ``n log2 n`` entries:

      bytes ~ ASSEMBLY_BYTES * entries + FACTOR_BYTES * n log2(n) + BASE_BYTES * n_e

  with the constants fitted to the peak resident memory measured by ``benchmarks/fe_budget.py``
  (P1-P4, 2e4 to 1e6 unknowns, rigid floor and substrate), which prints the prediction beside
  the measurement for each case: the prediction errs on the high side, so that a solve it
  admits fits.

:func:`check` refuses a solve whose prediction exceeds ``max_dofs`` or ``max_memory`` with a
``ValueError`` that names the knob to turn.
"""

from __future__ import annotations

import math

#: default memory budget of one solve (bytes): a laptop's share
MAX_MEMORY = 4e9
#: bytes per assembled element-matrix entry (value and indices, their intermediate copies,
#: the sparse matrices they are summed into: the stiff and soft parts and their sum)
ASSEMBLY_BYTES = 100.0
#: bytes per ``n log2 n`` of the factorisation (fill, ordering and solver work space); small
#: beside the assembly up to 10^6 unknowns, it grows faster
FACTOR_BYTES = 4.0
#: bytes per element and ``k**2 / 4`` for the mesh, the bases (values and gradients at the
#: quadrature points) and the recovery
BASE_BYTES = 2500.0


def predict(spec, order: int, mixed: bool = False, fields: int = 2) -> dict:
    """Predicted ``elements``, ``dofs`` (all unknowns) and ``memory`` (bytes) of a solve of
    order ``order`` on the mesh of ``spec`` (a :class:`meshes.MeshSpec`; nothing is meshed).

    ``fields``: scalar Pk fields per node (2: the displacement; 3: with a Cosserat rotation)."""
    n_e = float(spec.estimated_elements())
    k = int(order)
    n = 0.5 * fields * k * k * n_e
    if mixed:
        n += (0.5 if k <= 2 else 0.5 * (k - 1) ** 2) * n_e
    per_element = (fields * (k + 1) * (k + 2) // 2) ** 2
    memory = (ASSEMBLY_BYTES * per_element * n_e + FACTOR_BYTES * n * math.log2(max(n, 2.0))
              + BASE_BYTES * n_e * fields * (k * k) / 8.0)
    return {"elements": n_e, "dofs": n, "memory": memory}


def check(prediction: dict, max_dofs=None, max_memory=MAX_MEMORY) -> None:
    """Refuse a solve predicted beyond ``max_dofs`` unknowns or ``max_memory`` bytes."""
    n, mem = prediction["dofs"], prediction["memory"]
    cure = ("coarsen the mesh (a lower resolution, larger h_min/h_max or grading), a lower order, "
            "or a smaller slab")
    if max_dofs is not None and n > max_dofs:
        raise ValueError(f"max_dofs: the mesh would give about {n:.3g} unknowns (about {prediction['elements']:.3g} "
                         f"elements), more than max_dofs={max_dofs:g}; {cure}, or raise max_dofs")
    if max_memory is not None and mem > max_memory:
        raise ValueError(f"max_memory: the solve would need about {mem / 1e9:.3g} GB ({n:.3g} unknowns, about "
                         f"{prediction['elements']:.3g} elements), more than max_memory={max_memory / 1e9:g} GB; "
                         f"{cure}, or raise max_memory (bytes)")
