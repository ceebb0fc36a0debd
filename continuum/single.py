"""One finite-element solve on the mesh of the given knobs (no error estimate).

Below both :mod:`continuum.solve` (the public entry point) and :mod:`continuum.accuracy`
(the refinement to a tolerance, which calls it level by level).
"""

from __future__ import annotations

import time

from meshes import slab_mesh

from . import one_sided
from .fem import assemble_and_solve
from .resolution import mesh_spec
from .solution import ContinuumSolution


def solve_once(slab, force, order, resolution, *, h_min=None, h_max=None, grading=None, formulation="auto",
               solver="auto", one_sided_options=None) -> ContinuumSolution:
    """One solve on the mesh of the given knobs (no error estimate).

    ``one_sided_options``: keywords of :func:`continuum.one_sided.assemble_and_solve`
    (``rtol``, ``max_iterations``, ``confinement``) for a one-sided material."""
    t0 = time.perf_counter()
    spec = mesh_spec(slab, resolution, h_min, h_max, grading, order=order)
    mesh = slab_mesh(spec)
    t1 = time.perf_counter()
    if slab.material.one_sided:
        fe, extra, state = one_sided.assemble_and_solve(slab, force, mesh, order=order, solver=solver,
                                                        **(one_sided_options or {}))
    else:
        fe, extra, state = assemble_and_solve(slab, force, mesh, order=order, formulation=formulation,
                                              solver=solver), {}, None
    t2 = time.perf_counter()
    timings = {"mesh": t1 - t0, **fe.timings}
    info = {
        "h_min": spec.h_min, "h_max": spec.h_max, "grading": spec.grading, "resolution": resolution,
        "n_elements": mesh.n_elements, "n_dofs": int(len(fe.x)), "order": order,
        "formulation": fe.formulation, "solver": fe.solver, "timings": timings,
        "mesh_cached": mesh.seconds > t1 - t0, **extra,
    }
    if spec.fan_slope > 0:
        info["fan"] = {"slope": spec.fan_slope, "size": spec.fan_size}
    if state is not None:
        sol = one_sided.OneSidedSolution(slab, force, mesh, fe, info, state)
    else:
        sol = ContinuumSolution(slab, force, mesh, fe, info)
    timings["recover"] = timings.get("recover", 0.0) + time.perf_counter() - t2
    timings["total"] = time.perf_counter() - t0
    return sol
