"""One finite-element solve on the mesh of the given knobs (no error estimate).

Below both :mod:`continuum.solve` (the public entry point) and :mod:`continuum.accuracy`
(the refinement to a tolerance, which calls it level by level).
"""

from __future__ import annotations

import time

from meshes import aligned_mesh, slab_mesh

from . import budget, one_sided, selfcheck
from .fem import assemble_and_solve, wants_mixed
from .load import load_width_of
from .resolution import mesh_spec
from .solution import ContinuumSolution


def _pass_info(sol) -> dict:
    """What ``info`` records of a pass of ``mesh="wedge"`` (a solve before the answer)."""
    return {"resolution": sol.info["resolution"], "n_dofs": sol.info["n_dofs"],
            "newton_iterations": sol.info["newton"]["iterations"], "rtol_newton": sol.info["rtol_newton"],
            "seconds": sol.info["timings"]["total"]}


def solve_once(slab, force, order, resolution, *, h_min=None, h_max=None, grading=None, family="graded",
               formulation="auto", solver="auto", one_sided_options=None, max_dofs=None,
               max_memory=budget.MAX_MEMORY, band=(), band_scale=1.0, fan_scale=1.0,
               start=None) -> ContinuumSolution:
    """One solve on the mesh of the given knobs (no error estimate).

    ``one_sided_options``: keywords of :func:`continuum.one_sided.assemble_and_solve`
    (``rtol``, ``max_iterations``, ``confinement``, ``load_width``, ``load_profile``,
    ``intorder``: a quadrature degree or ``"exact"``) for a
    one-sided material; without ``load_width`` the one-sided load is spread over
    :data:`continuum.load.ONE_SIDED_LOAD_WIDTH` (the default of ``continuum.solve``).
    ``family``: the mesh family (``"graded"`` or ``"hp"``, :func:`continuum.resolution.mesh_spec`;
    ``"aligned"``, a one-sided material only: :func:`continuum.one_sided.aligned_spec`).
    ``max_dofs``, ``max_memory``: the work budget, checked on the prediction of
    :func:`continuum.budget.predict` before meshing (``ValueError`` beyond it).
    ``family="wedge"`` (a one-sided material): the graded mesh, also refined along the edge of
    the open wedge below the load (:func:`continuum.one_sided.wedge_edge`), found by a first
    solve on the graded mesh at a quarter of the resolution (at least
    :data:`continuum.one_sided.WEDGE_PASS_MIN`), then by one solve on each of the wedge meshes
    of :data:`continuum.one_sided.WEDGE_STAGES` but the last, each refined along the edge of the
    solve before it and started from it; this solve is the last stage, started from the one
    before; the passes' cost is part of this solve's.  ``family="banded"`` (internal: a stage
    of ``"wedge"``): the graded mesh refined along ``band`` with the sizes scaled by
    ``band_scale``, ``fan_scale`` (:func:`continuum.resolution.mesh_spec`), no passes.
    ``start``: a one-sided solve of the same problem the Newton iteration starts from
    (:func:`continuum.one_sided.assemble_and_solve`).
    ``family="embedded"`` with ``band`` (a one-sided material; not reached from
    ``continuum.solve``): the graded mesh refined along ``band`` as the wedge mesh and fitted to
    it, ``band`` a line of the mesh (:attr:`meshes.MeshSpec.embed`; a curve of
    :func:`continuum.one_sided.open_edge`, the open/closed edge of an earlier solve), used by
    ``benchmarks/one_sided_continuum.py --fitted``, which measures that fitting the mesh to the
    edge does not make the floor response converge faster (:mod:`continuum.one_sided`)."""
    t0 = time.perf_counter()
    first = None
    stages = []
    scales = (band_scale, fan_scale)
    if slab.material.one_sided:
        # the load's width (default: the profile's, continuum.load.load_width_of) sizes the mesh at the load
        one_sided_options = dict(one_sided_options or {})
        one_sided_options["load_width"] = load_width_of(slab, one_sided_options.get("load_width"),
                                                        one_sided_options.get("load_profile"))
    if family == "aligned":
        spec = one_sided.aligned_spec(slab, resolution)
    else:
        band = tuple(band) if family in ("embedded", "banded") else ()
        if family == "embedded" and not slab.material.one_sided:
            raise ValueError("family='embedded' is for a one-sided material (Material.lattice(K1, K2, "
                             "one_sided=True)); linear materials use the graded meshes")
        if family == "wedge":
            if not slab.material.one_sided:
                raise ValueError("mesh='wedge' is for a one-sided material (Material.lattice(K1, K2, "
                                 "one_sided=True)); linear materials use the graded meshes")
            if force is not None and force.fx != 0.0:
                # the band is the left half's edge, mirrored: an oblique force's wedge is not
                # symmetric, and its finer stages made the solve slower or refused near 60 degrees
                raise ValueError(f"mesh='wedge' refines along the open wedge of a vertical force (angle=90; its mesh "
                                 f"is mirror-symmetric), got angle={force.angle:g}: use mesh='graded'")
            knobs = {"h_min": h_min, "h_max": h_max, "grading": grading, "solver": solver,
                     "one_sided_options": one_sided_options, "max_dofs": max_dofs, "max_memory": max_memory}
            r1 = max(one_sided.WEDGE_PASS_MIN, one_sided.WEDGE_PASS * resolution)
            start = first = solve_once(slab, force, order, r1, **knobs)
            # the stages before the last only find the edge and the start: balanced more loosely
            loose = {**knobs, "one_sided_options": {**one_sided_options, "rtol": max(
                one_sided_options.get("rtol", 1e-10), one_sided.WEDGE_STAGE_RTOL)}}
            for stage in one_sided.WEDGE_STAGES[:-1]:
                start = solve_once(slab, force, order, resolution, family="banded", band=one_sided.wedge_edge(start),
                                   band_scale=stage[0], fan_scale=stage[1], start=start, **loose)
                stages.append(start)
            band = one_sided.wedge_edge(start)
            scales = one_sided.WEDGE_STAGES[-1]
        spec = mesh_spec(slab, resolution, h_min, h_max, grading, order=order,
                         family="graded" if family in ("wedge", "embedded", "banded") else family,
                         load_width=(one_sided_options or {}).get("load_width"), band=band,
                         embed=family == "embedded", band_scale=scales[0], fan_scale=scales[1])
    mats = [slab.material] + ([slab.floor.material] if slab.floor.kind == "substrate" else [])
    mixed = formulation == "mixed" or (formulation == "auto" and not slab.material.one_sided
                                       and any(wants_mixed(m.matrix) for m in mats))
    predicted = budget.predict(spec, order, mixed)
    budget.check(predicted, max_dofs=max_dofs, max_memory=max_memory)
    mesh = aligned_mesh(spec) if family == "aligned" else slab_mesh(spec)
    t1 = time.perf_counter()
    if slab.material.one_sided:
        opts = {**one_sided_options, "start": start}
        fe, extra, state = one_sided.assemble_and_solve(slab, force, mesh, order=order, solver=solver, **opts)
    else:
        fe, extra, state = assemble_and_solve(slab, force, mesh, order=order, formulation=formulation,
                                              solver=solver), {}, None
    t2 = time.perf_counter()
    # the a-posteriori check: warn or refuse rather than return a wrong answer
    warn = selfcheck.WARN
    if slab.material.one_sided:
        warn = max(warn, 10.0 * extra.get("rtol_newton", 0.0))
    check = selfcheck.verify(fe.check, f"continuum.solve ({slab.floor.describe()} floor, {slab.walls} walls, "
                                       f"order {order}, {len(fe.x)} unknowns)", warn=warn)
    timings = {"mesh": t1 - t0, **fe.timings}
    info = {
        # the element size at the load (after the gmsh family's load layers); aligned meshes
        # have no h_max or grading of their own: their row spacing stands for h_max
        "h_min": spec.h_min if family == "aligned" else spec.load_size,
        "h_max": spec.spacing if family == "aligned" else spec.h_max,
        "grading": None if family == "aligned" else spec.grading, "resolution": resolution,
        "mesh_family": family,
        "n_elements": mesh.n_elements, "n_dofs": int(len(fe.x)), "order": order,
        "formulation": fe.formulation, "solver": fe.solver, "timings": timings,
        "mesh_cached": mesh.seconds > t1 - t0, "check": check,
        "predicted": {"elements": int(predicted["elements"]), "dofs": int(predicted["dofs"]),
                      "memory": float(predicted["memory"])}, **extra,
    }
    if family == "aligned":
        info["aligned"] = {"rows": spec.rows, "levels": spec.levels, "radius": spec.radius}
    elif spec.fan_slope > 0:
        info["fan"] = {"slope": spec.fan_slope, "size": spec.fan_size}
    if family in ("wedge", "embedded", "banded"):
        info["wedge_band"] = {"edge": [list(p) for p in spec.band], "size": spec.band_size}
    if first is not None:
        # the passes are part of this solve's cost: their time is in timings["mesh"]
        info["wedge_pass"] = _pass_info(first)
        info["wedge_stages"] = [_pass_info(p) for p in stages]
    if state is not None:
        sol = one_sided.OneSidedSolution(slab, force, mesh, fe, info, state)
    else:
        sol = ContinuumSolution(slab, force, mesh, fe, info)
    timings["recover"] = timings.get("recover", 0.0) + time.perf_counter() - t2
    timings["total"] = time.perf_counter() - t0
    return sol

