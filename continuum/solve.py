"""The public finite-element solve: ``continuum.solve(slab, force, order=2, rtol=None, ...)``."""

from __future__ import annotations

import warnings

from core import checks, linsolve

from . import accuracy, budget, cosserat, one_sided
from .fem import FORMULATIONS, LOAD_PROFILES, ORDERS
from .load import PointForce, load_width_of
from .single import solve_once  # noqa: F401  (the one-mesh solve, also reached as continuum.solve.solve_once)
from .slab import Slab
from .solution import ContinuumSolution


def solve(slab, force=None, order=None, rtol=None, *, resolution=None, h_min=None, h_max=None, grading=None,
          formulation="auto", solver="auto", max_dofs=None, max_memory=None, mesh="graded",
          load_width=None, load_profile=None, intorder=None) -> ContinuumSolution:
    """Finite-element Green's function of ``slab`` under a point force at ``(0, h)``.

    Parameters
    ----------
    slab : Slab
    force : PointForce, optional
        Default: unit vertical force ``PointForce(1.0, 90.0)``.
    order : {1, 2, 3, 4, 5, 6}, optional
        Polynomial order of the displacement (Pk triangles; with the mixed formulation MINI
        for k = 1, Taylor-Hood Pk-P(k-1) otherwise).  Default (``None`` or ``"auto"``): 3
        (``continuum.accuracy.DEFAULT_ORDER``: within 1e-3 of the peak floor stress at
        resolution 1 for every material of ``benchmarks/fe_knob.py``); with ``rtol`` the
        solver chooses the order and the mesh per level (orders 3, 5, 6 on a geometric "hp"
        mesh, the cheapest predicted to meet ``rtol``: see :mod:`continuum.accuracy`), and
        a given order is kept while only the mesh is refined.  Orders 5 and 6 without ``rtol``
        use the hp mesh family (:mod:`continuum.resolution`), orders 1-4 the graded one.
    rtol : float, optional
        Requested relative accuracy of the floor stress, in ``[1e-7, 0.5]``: the norm is the
        maximum error of ``sigma_zz(x, 0)`` over the whole floor (sampled densely), relative to
        the peak ``|sigma_zz|``; with clamped or free walls it keeps ``0.2 h`` (at most ``L/4``)
        from each wall, where the wall/floor corner may carry a stress singularity that no mesh
        resolves pointwise (every wall corner is graded; see :mod:`continuum.accuracy`; the
        norm is restated in ``sol.info["accuracy"]``).  The solver refines the mesh until the
        error of a level, measured against the same slab solved one order up on the same mesh,
        meets it; that estimate is ``sol.error_estimate``.  ``None``: one solve at
        ``resolution`` (no estimate).
    max_dofs : int, optional
        Work budget in unknowns, in ``[1000, 2e7]``.  With ``rtol``: no level has more
        displacement unknowns than this (the check one order up included; predicted from the
        mesh before assembly; default
        ``continuum.accuracy.MAX_DOFS`` = 250 000); if the budget stops the refinement before
        the estimate meets ``rtol``, the finest solution is returned with a
        :class:`continuum.accuracy.ToleranceNotReachedWarning` stating the estimate reached
        (``sol.info["rtol_met"]`` is then False).  Without ``rtol`` (default: no limit but
        ``max_memory``): a mesh predicted (before meshing, :func:`continuum.budget.predict`)
        to give more unknowns is refused with a ``ValueError``.
    max_memory : float, optional
        Memory budget of each solve in bytes, in ``[1e6, 1e15]`` (default
        ``continuum.budget.MAX_MEMORY`` = 4e9): a solve whose predicted peak memory (assembly
        and factorisation, from the mesh spec before meshing) exceeds it is refused with a
        ``ValueError`` naming the knobs to turn.
    resolution : float, optional
        Mesh fineness (> 0, default 1): every element size scales as ``1/resolution``; see
        :mod:`continuum.resolution`.  With ``rtol``: the coarsest level to start from (default:
        predicted from ``rtol``).
    h_min, h_max, grading : float, optional
        Element size at the load, far from it, and its growth rate (override ``resolution``;
        not with ``rtol``, which chooses the mesh).
    formulation : {"auto", "displacement", "mixed"}
        ``"auto"``: the mixed u-p formulation for nearly incompressible materials (see
        :mod:`continuum.fem`).
    solver : {"auto", "pardiso", "splu", "spsolve", "amg"}
        Sparse solver (see :mod:`core.linsolve`); ``"auto"`` is PARDISO where installed (the
        base install on x86-64 Linux and Windows) for systems large enough to pay its
        start-up, SuperLU otherwise.

    A one-sided material (``Material.lattice(K1, K2, one_sided=True)``) makes the problem
    nonlinear: it is solved by the semismooth Newton method of :mod:`continuum.one_sided`
    (needs ``gravity > 0`` and roller or clamped walls; the displacement formulation; default
    order :data:`continuum.one_sided.DEFAULT_ORDER`), and the result is a
    :class:`continuum.one_sided.OneSidedSolution`.  With ``rtol`` its levels are order 2 (or
    the given order) from resolution :data:`continuum.one_sided.SCENE_RESOLUTION` (or the given
    one), each checked by the same order at twice the resolution (one order up on the same
    mesh does not see the one-sided error: the open/closed boundaries are the mesh's), and the
    check becomes the next level; the peak of the norm is that of the whole floor stress,
    the weight's included.  The pointwise error of a one-sided slab does not fall steadily with
    the mesh (:mod:`continuum.one_sided`): when a level's estimate falls by less than
    :data:`continuum.accuracy.ONE_SIDED_STALL` from the previous level's, the refinement stops
    there with a :class:`continuum.accuracy.ToleranceNotReachedWarning`.

    ``mesh``: ``"graded"`` (default: the gmsh meshes of :mod:`continuum.resolution`) or, for a
    one-sided material only, ``"aligned"``: the lattice-aligned mesh of :mod:`meshes.aligned`
    at ``resolution`` (:func:`continuum.one_sided.aligned_spec`; not with ``rtol``,
    ``h_min``, ``h_max``, ``grading`` or a substrate floor).  It is not more accurate than
    the graded one (:mod:`continuum.one_sided`, "Meshes aligned with the lattice").  Or, for a
    one-sided material, ``"wedge"``: the graded mesh also refined along the edge of the open
    wedge below the load (:func:`continuum.one_sided.wedge_edge`; a vertical force only, not with
    ``rtol``) and, more
    finely, along the characteristics from the load, in stages
    (:data:`continuum.one_sided.WEDGE_STAGES`): a graded solve at a quarter of the resolution
    (at least 0.25) finds the edge, a solve on a wedge mesh at ``resolution`` finds it again
    (the graded pass misplaces it near the floor by more than the band's width), and the
    answer is the solve on the finer wedge mesh of that edge, each stage's Newton iteration
    started from the stage before (``info["wedge_pass"]``, ``info["wedge_stages"]``,
    ``info["start"]``).  For the smooth load (``load_profile="cos2"``) in the paper's case it
    meets the floor stress to 1e-3 of the peak within seconds (README, "The issue's target
    with the smooth load"; ``benchmarks/one_sided_continuum.py --target``); what it buys for
    the default uniform load: :mod:`continuum.one_sided`, "Where the pointwise error comes
    from".  The element size at a one-sided slab's load is at least
    ``continuum.resolution.ONE_SIDED_MIN_LOAD * h`` (sizes from ``resolution`` and
    ``load_width`` are floored there, a smaller ``h_min`` is refused): below it the Newton
    iteration stops converging.

    ``load_width``: a one-sided material's load is not a point force but the force spread
    uniformly over ``load_width`` lattice spacings ``d`` of the top surface, centred at
    ``x = 0`` (default :data:`continuum.load.ONE_SIDED_LOAD_WIDTH` = 1: the loaded particle's
    cell; in ``[1e-6 h, L]``, or 0 for the point force, whose one-sided answer depends on the
    element size at the load and has no mesh limit: see :mod:`continuum.one_sided`).  The
    element size at the load is then at most ``continuum.resolution.LOAD_SIZE * load_width /
    resolution``; ``sol.info["load"]`` states the width and profile used.  A linear material
    takes only the point force (``None`` or 0).

    ``load_profile`` (a one-sided material's spread load only): ``"uniform"`` (default,
    :data:`continuum.load.ONE_SIDED_LOAD_PROFILE`), ``"cos2"`` (``(2/w) cos^2(pi x/w)``: smooth;
    without ``load_width`` over :data:`continuum.load.COS2_LOAD_WIDTH` = 1.597 d, the uniform
    load's second moment, the load whose floor response converges under mesh refinement at the
    centre of the double peak: "What the floor stress of the paper's case is known to" in the
    README) or ``"ends"`` (two narrow strips at the load's ends;
    :func:`continuum.fem.load_profile`).

    ``intorder`` (a one-sided material only): how the one-sided energy is integrated where an
    element is part open, part closed: a quadrature degree (default: the linear solve's, 2 for
    P2; on its points each family is open or closed; 3 and 7 are refused,
    :data:`continuum.one_sided.SIGNED_INTORDERS`: their rules have a weight <= 0, and the energy
    on their points is not convex), or ``"exact"`` (P2): the energy integrated
    exactly over each element's compressed part (:mod:`continuum.clipped`), the Galerkin
    discretisation of the one-sided energy.  The choice moves the floor stress by about as much
    as the mesh does ("Integrating the kink" in :mod:`continuum.one_sided`;
    ``benchmarks/one_sided_continuum.py --agreement``); ``sol.info["intorder"]`` records it.

    A Cosserat material (:class:`continuum.CosseratMaterial`) is solved by
    :func:`continuum.cosserat.solve` (displacement and microrotation; ``force`` may also be a
    :class:`continuum.PointCouple` or a sequence of loads), and the result is a
    :class:`continuum.cosserat.CosseratSolution`.

    Returns
    -------
    ContinuumSolution
    """
    if not isinstance(slab, Slab):
        raise ValueError(f"slab must be a continuum.Slab, got {type(slab).__name__}")
    if isinstance(slab.material, cosserat.CosseratMaterial):
        load_width_of(slab, load_width)  # a Cosserat slab takes the point force only
        if load_profile is not None:
            raise ValueError(f"load_profile={load_profile!r} shapes a one-sided material's spread load; a Cosserat "
                             "slab takes the point force")
        return cosserat.solve(slab, force, order, rtol, resolution=resolution, h_min=h_min, h_max=h_max,
                              grading=grading, formulation=formulation, solver=solver, max_dofs=max_dofs,
                              max_memory=budget.MAX_MEMORY if max_memory is None else
                              checks.real("max_memory", max_memory, low=1e6, high=1e15))
    if force is None:
        force = PointForce()
    if not isinstance(force, PointForce):
        raise ValueError(f"force must be a continuum.PointForce, got {type(force).__name__}")
    if order is None or (isinstance(order, str) and order == "auto"):
        if slab.material.one_sided:
            order = one_sided.DEFAULT_ORDER
        else:
            order = accuracy.DEFAULT_ORDER if rtol is None else None
    if order is not None:
        order = checks.integer("order", order, low=1, high=max(ORDERS))
    checks.choice("formulation", formulation, FORMULATIONS)
    checks.choice("mesh", mesh, ("graded", "aligned", "wedge"))
    if mesh != "graded" and not slab.material.one_sided:
        raise ValueError(f"mesh={mesh!r} is for a one-sided material (Material.lattice(K1, K2, one_sided=True)); "
                         "linear materials use the graded meshes")
    if mesh == "wedge" and rtol is not None:
        raise ValueError("mesh='wedge' is a fixed mesh at resolution: not with rtol (its levels are graded meshes)")
    if mesh == "aligned" and (rtol is not None or h_min is not None or h_max is not None or grading is not None):
        raise ValueError("mesh='aligned' is set by resolution alone: not with rtol, h_min, h_max or grading")
    if load_profile is not None:
        checks.choice("load_profile", load_profile, LOAD_PROFILES)
        if not slab.material.one_sided:
            raise ValueError(f"load_profile={load_profile!r} shapes a one-sided material's spread load "
                             "(Material.lattice(K1, K2, one_sided=True)); a linear slab takes the point force")
    width = load_width_of(slab, load_width, load_profile)
    if load_profile is not None and width == 0:
        raise ValueError(f"load_profile={load_profile!r} shapes a spread load; load_width=0 is the point force")
    if slab.material.one_sided:
        one_sided.check_supported(slab, force)
        if formulation == "mixed":
            raise ValueError("formulation='mixed' is not available for a one-sided material; "
                             "use 'auto' or 'displacement'")
    linsolve.resolve(solver, use="fe")
    max_memory = budget.MAX_MEMORY if max_memory is None else checks.real("max_memory", max_memory, low=1e6,
                                                                          high=1e15)
    knobs = dict(h_min=h_min, h_max=h_max, grading=grading, formulation=formulation, solver=solver,
                 max_memory=max_memory)
    if slab.material.one_sided:
        knobs["one_sided_options"] = {"load_width": width}
        if load_profile is not None:
            knobs["one_sided_options"]["load_profile"] = load_profile
        if intorder is not None:
            # refused before any meshing (a wedge mesh's first pass, the levels of rtol)
            one_sided.check_intorder(intorder, order if order is not None else one_sided.DEFAULT_ORDER)
            knobs["one_sided_options"]["intorder"] = intorder
    elif intorder is not None:
        raise ValueError(f"intorder={intorder!r} integrates a one-sided material's energy (Material.lattice(K1, "
                         "K2, one_sided=True)); a linear slab is integrated exactly by its own rule")
    if resolution is not None:
        resolution = checks.real("resolution", resolution, low=0.0, high=1e3, low_open=True)
    if rtol is not None:
        rtol = checks.real("rtol", rtol, low=1e-7, high=0.5)
        if h_min is not None or h_max is not None:
            raise ValueError("h_min/h_max fix the mesh and rtol chooses it: give one or the other "
                             "(with rtol, resolution sets the coarsest level)")
        max_dofs = accuracy.MAX_DOFS if max_dofs is None else checks.integer("max_dofs", max_dofs, low=1000,
                                                                              high=20_000_000)
        return _flag_oblique(accuracy.solve_to_tolerance(slab, force, order, rtol, resolution, knobs,
                                                         max_dofs=max_dofs))
    if max_dofs is not None:
        max_dofs = checks.integer("max_dofs", max_dofs, low=1000, high=20_000_000)
    return _flag_oblique(solve_once(slab, force, order, 1.0 if resolution is None else resolution, max_dofs=max_dofs,
                                    family=mesh if mesh != "graded" else "hp" if order >= 5 else "graded", **knobs))


def _flag_oblique(sol):
    """``sol``, with :class:`continuum.one_sided.ObliqueLoadWarning` issued first if it is a one-sided
    slab's under an oblique force (after the solve: a refused solve does not warn)."""
    if getattr(sol.slab.material, "one_sided", False) and sol.force.fx != 0.0:
        warnings.warn(
            f"a one-sided slab under an oblique force (angle={sol.force.angle:g}): its floor response has not been "
            "seen to converge under mesh refinement (at 65-75 degrees it moved by a tenth of its peak and more per "
            "halving of the elements; README, 'One-sided springs', oblique forces): treat it as mesh-dependent",
            one_sided.ObliqueLoadWarning, stacklevel=3)
    return sol
