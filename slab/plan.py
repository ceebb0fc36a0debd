"""Model only what a scene requires.

:func:`make_plan` reads a scene's models and requested outputs and decides which parts
to build, and how finely; :meth:`Plan.report` lists what is modelled, what is skipped and
why.  The rules:

- ``micro``: the network is built and solved when the scene's models include it.  The
  active-set solve is used only for one-sided springs; two-sided springs are linear and
  take one direct sparse solve.
- ``continuum``: built only when an output needs it (``floor_profile``, ``bulk_fields``,
  ``overlay``).  ``method = "series"`` needs no mesh at all; ``"auto"`` (default) takes the
  series where it is exact (roller walls) and finite elements otherwise.  With finite elements and
  ``order = "auto"`` the element order is the one predicted to reach the accuracy target
  with the fewest unknowns (from the solver's measured error model,
  :mod:`continuum.accuracy`), and the solver refines the mesh only until its error
  estimate meets the target: the coarsest mesh that does.
- coarse-graining of the network: the bulk grid is built only for ``bulk_fields`` and
  ``overlay``; a floor profile uses the floor forces alone (a 1D smoothing, no grid).
- continuum bulk fields are evaluated only for ``bulk_fields`` and ``overlay``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import micro
from compare import measures
from compare.pipeline import CoarseGrainPlan, ContinuumPlan, LoadPlan, MicroPlan, PackingPlan, Pairing, gravity_per_particle
from compare.pipeline import continuum_load_width as pipeline_load_width
from continuum import one_sided as one_sided_continuum
from continuum import series
from continuum import accuracy
from continuum.material import Material
from continuum.slab import Slab

from .scene import Scene
from .scene.rules import packing_plan

#: Element orders the finite-element solver accepts (continuum.solve checks it too).
FE_ORDERS = (1, 2, 3, 4, 5, 6)

CONTINUUM_OUTPUTS = ("floor_profile", "bulk_fields", "overlay")
#: Why a network's continuum has its moduli: (continuum.moduli, method, packing) -> text.
_EFFECTIVE = ("the network's own effective moduli (micro.effective_moduli: uniform-strain tests with "
              "non-affine relaxation, {how})")
MODULI_WHY = {
    **{("lattice", m, False): "the perfect lattice's Cauchy-Born moduli Material.lattice(K1, K2)"
       for m in ("series", "fe")},
    **{("lattice", m, True): "the packing's isotropic estimate (affine average of its normal contact springs)"
       for m in ("series", "fe")},
    ("effective", "series", False): _EFFECTIVE.format(how="periodic closure; orthotropic part: the series has no "
                                                          "C16, C26"),
    ("effective", "fe", False): _EFFECTIVE.format(how="periodic closure; couplings C16, C26 kept"),
    ("effective", "series", True): _EFFECTIVE.format(how="boundary held affinely; orthotropic part: the series has "
                                                         "no C16, C26"),
    ("effective", "fe", True): _EFFECTIVE.format(how="boundary held affinely; couplings C16, C26 kept"),
}
#: Why a network is laid on its continuum in its state: (compare.state, packing) -> text.
STATE_WHY = {
    ("response", True): "the load response: the loaded packing less its resting state under the same weight "
                        "(micro.load_response), against the weightless continuum under the same force (a resting "
                        "state is what the packing's making left, not the continuum's elastic weight state)",
    ("response", False): "the load response: the loaded lattice less its state under the weight alone, against "
                         "the weightless continuum (for linear springs, their weightless response)",
    ("total", True): "the total state: the loaded packing with its resting pre-stress, against the continuum "
                     "carrying the packing's weight",
    ("total", False): "the total state: the loaded lattice with its weight, against the continuum carrying the "
                      "same weight (a stress-free lattice's weight state is its elastic response)",
}
BULK_OUTPUTS = ("bulk_fields", "overlay")
FLOOR_OUTPUTS = ("floor_profile", "overlay")

__all__ = ["Step", "Plan", "make_plan", "choose_order", "gravity_per_particle", "micro_floor", "MicroPlan",
           "ContinuumPlan", "CoarseGrainPlan", "LoadPlan", "Pairing", "FE_ORDERS", "continuum_slab"]


@dataclass(frozen=True)
class Step:
    """One part of the model: built or skipped, and why."""

    part: str
    built: bool
    why: str


@dataclass(frozen=True)
class Plan:
    """What a run of ``scene`` builds: ``pairing`` is what :func:`compare.pipeline.run`
    executes; ``steps`` say why each part is built or skipped."""

    scene: Scene
    pairing: Pairing
    outputs: tuple
    steps: tuple = field(default=())

    @property
    def continuum(self) -> Optional[ContinuumPlan]:
        return self.pairing.continuum

    @property
    def micro(self) -> Optional[MicroPlan]:
        return self.pairing.micro

    @property
    def coarse_grain(self) -> Optional[CoarseGrainPlan]:
        return self.pairing.coarse_grain

    def built(self) -> list[str]:
        return [s.part for s in self.steps if s.built]

    def skipped(self) -> list[str]:
        return [s.part for s in self.steps if not s.built]

    def report(self) -> str:
        """Plain-text report: modelled and skipped parts with the reason for each."""
        lines = [f"scene {self.scene.name!r} ({self.scene.source})",
                 f"  outputs: {', '.join(self.outputs)}", "  modelled:"]
        lines += [f"    + {s.part}: {s.why}" for s in self.steps if s.built]
        skipped = [s for s in self.steps if not s.built]
        if skipped:
            lines.append("  skipped:")
            lines += [f"    - {s.part}: {s.why}" for s in skipped]
        return "\n".join(lines)


#: the slab an order is chosen for when the plan has none at hand (a lattice K1 = K2, L = 4h, rigid floor)
REFERENCE_SLAB = Slab(4.0, 1.0, Material.lattice(1.0, 1.0))


def choose_order(rtol: float, orders=None, slab=None) -> tuple[int, float]:
    """The element order predicted to meet ``rtol`` with the fewest unknowns, and its resolution.

    The solver's own first level (:func:`continuum.accuracy.plan_level`, from its one error
    model): the cheapest pair (order, resolution) predicted to meet ``rtol``, counting the level
    and its check one order up, among ``orders`` (default the solver's automatic choice,
    :func:`continuum.accuracy.knob_orders`) for ``slab`` (default :data:`REFERENCE_SLAB`).
    Returns ``(order, predicted resolution)``.
    """
    slab = REFERENCE_SLAB if slab is None else slab
    usable = [k for k in (accuracy.knob_orders(slab) if orders is None else orders) if k in FE_ORDERS]
    if not usable:
        raise ValueError(f"orders: none of {orders} is an element order the solver has ({FE_ORDERS})")
    return accuracy.plan_level(slab, rtol, tuple(usable))


def make_plan(scene: Scene) -> Plan:
    """Decide what a scene needs (see the module docstring)."""
    outs = scene.outputs
    steps: list[Step] = []
    want_cont = [o for o in outs if o in CONTINUUM_OUTPUTS]
    bulk = any(o in BULK_OUTPUTS for o in outs)
    want_floor = any(o in FLOOR_OUTPUTS for o in outs)
    ld = scene.load
    inc = scene.micro.increments if scene.micro is not None and scene.micro.is_packing else 10
    width = load_width(scene)
    load = LoadPlan(ld.kind, ld.magnitude, ld.angle, ld.gravity, ld.strain, increments=inc, top_force=ld.top_force,
                    width=width)

    # ---- micro
    micro = None
    if "micro" in scene.models and scene.micro.is_packing:
        m = scene.micro
        micro = packing_plan(scene.data["micro"])
        made = {"deposit": "poured under gravity between two walls onto a floor (LAMMPS)",
                "compress": f"jammed by isotropic compression to the lid pressure {m.pressure or 0.0:g} (LAMMPS, "
                            "no gravity)",
                "hexagonal": "on a triangular lattice at rest under their weight"}[m.protocol]
        dist = (f"radii uniform within {m.polydispersity:g} of the largest" if m.size_distribution == "uniform"
                else f"bidisperse 1:{m.size_ratio:g}")
        steps.append(Step("micro network", True, f"packing of {m.columns} x {m.rows} disks {made}; {dist}; "
                          f"kn={m.kn:g}, kt={m.kt:g}, friction {m.friction:g}, wall friction {m.wall_friction:g}, "
                          f"seed {m.seed}" + ("" if m.protocol == "hexagonal" else
                                              "; cached on disk by its parameters")))
        frictional = m.kt > 0 and max(m.friction, m.wall_friction) > 0 and not m.solve_frictionless
        if m.solve_frictionless:
            steps.append(Step("frictionless solve", True, "the packing made with friction is solved with "
                              "friction = wall_friction = 0 (the same disks and resting forces)"))
        if m.gaps:
            steps.append(Step("near contacts", True, f"pairs (and disks and walls) closer than {m.gaps:g} d but "
                              "not touching join the solve as one-sided contacts with their initial gap "
                              "(micro.near_contacts)"))
        if m.on_instability == "engine":
            steps.append(Step("engine hand-over", True, "a load the frictional solve refuses is handed from its last "
                              "accepted state to LAMMPS, which takes it on to the full force by damped dynamics "
                              "(micro.rearrange); the rearranged state is the solution, compared in the state below "
                              "(a response: its floor profile and coarse-grained stress less the rest's, as fields)"))
        loads = []
        if ld.kind == "rest":
            loads.append("none added: the packing at rest under its own load (its weight, the lid of a "
                         "compressed packing; micro.resting_state)")
        elif ld.magnitude:
            loads.append(f"point force {ld.magnitude:g} at {ld.angle:g} deg")
        if ld.top_force:
            loads.append(f"{ld.top_force:g} on every top-layer disk")
        if ld.kind != "rest":
            loads.append(f"gravity {ld.gravity:g} per unit mass" if ld.gravity else "no gravity")
        steps.append(Step("micro load", True, ", ".join(loads)))
        if ld.kind == "rest":
            how = "none: the resting state is the engine's"
        elif frictional:
            how = f"frictional contacts (open, stick, slip), the load ramped in {inc} increments"
        else:
            how = "frictionless one-sided contacts (path independent)"
        steps.append(Step("micro active set", ld.kind != "rest", how))
    elif "micro" in scene.models:
        m = scene.micro
        micro = MicroPlan(rows=m.rows, columns=m.columns, K1=scene.material.K1, K2=scene.material.K2,
                          disorder=m.disorder, disorder_kind=m.disorder_kind, cutoff=m.cutoff, seed=m.seed,
                          layout=m.layout, one_sided=m.one_sided)
        desc = f"{m.columns} x {m.rows} triangular lattice, K1={scene.material.K1:g}, K2={scene.material.K2:g}"
        if m.disorder:
            desc += f", disorder {m.disorder:g} ({m.disorder_kind}), seed {m.seed}"
        if m.cutoff is not None:
            desc += f", cutoff {m.cutoff:g}"
        steps.append(Step("micro network", True, desc))
        if ld.kind == "compression":
            steps.append(Step("micro load", True, f"isotropic compression {ld.strain:g} prescribed on the "
                              "boundary particles (no floor, no point force)"))
        if width is not None:
            how = (f"load.fraction {ld.fraction:g} of h = {width:g} d" if ld.fraction is not None
                   else f"load.width {width:g} d")
            steps.append(Step("load width", True, (
                f"the point force on the loaded particle alone and, on the continuum, at a point ({how} = 0)"
                if width == 0 else
                f"the point force spread uniformly over {how} of the top surface, alike on the network (each "
                "top-row particle takes its cell's part, micro.solve(..., load_width)) and, when it is built, "
                "the continuum (the traction F / w, continuum.solve(..., load_width))")))
        if m.one_sided:
            steps.append(Step("micro active set", True, "one-sided springs: bonds that would be in tension open"))
        else:
            steps.append(Step("micro active set", False, "two-sided springs are linear: one direct sparse solve"))
    else:
        steps.append(Step("micro network", False, "scene.models does not include micro"))

    # ---- continuum
    cont = None
    if "continuum" not in scene.models:
        steps.append(Step("continuum solution", False, "scene.models does not include continuum"))
    elif not want_cont:
        steps.append(Step("continuum solution", False,
                          f"no requested output ({', '.join(outs)}) uses the continuum solution"))
    else:
        c = scene.continuum
        target = c.target
        method = c.method
        one_sided = micro is not None and isinstance(micro, MicroPlan) and micro.one_sided
        resolution = c.resolution
        if one_sided and c.rtol is None:
            # the one-sided continuum's pointwise floor error does not fall steadily with the mesh
            # (continuum.one_sided): without an explicit rtol it is one solve at a fixed
            # resolution, whose accuracy benchmarks/one_sided_continuum.py --bench measures; with
            # one, continuum.solve refines it checking each level at twice the resolution
            target = None
            resolution = c.resolution or one_sided_continuum.SCENE_RESOLUTION
        cosserat = c.model == "cosserat"
        if cosserat:
            mm = scene.material
            how = "relaxed" if c.moduli == "effective" else "Voigt"
            moduli = (f"the packing's {how} moduli (micro.cosserat_moduli)" if micro is not None else
                      f"the scene's material (E={mm.E:g}, nu={mm.nu:g}, mu_c={mm.mu_c:g}, length={mm.length:g})")
            steps.append(Step("continuum model", True, f"Cosserat (micropolar) slab with {moduli}, "
                              "displacement and rotation, rotation "
                              + ("held (phi = 0)" if c.floor_rotation == "fixed" else "free")
                              + " on a rigid floor"))
        if method == "auto" and cosserat:
            method = "fe"
            steps.append(Step("continuum method", True, "finite elements: the series has no Cosserat slab"))
        elif method == "auto":
            method = "series" if scene.slab.walls == "roller" and not one_sided else "fe"
            steps.append(Step("continuum method", True,
                              "series: exact (Fourier/modal) for roller walls, no mesh needed" if method == "series"
                              else "finite elements: one-sided springs have the nonlinear continuum of one-sided "
                              "bond families (continuum.one_sided), which the linear series cannot solve"
                              if one_sided else
                              f"finite elements: the series needs roller walls, these are {scene.slab.walls!r}"))
        if method == "series":
            cont = ContinuumPlan("series", None, target, None, c.solver, moduli=c.moduli)
            tol = min(target, 0.1) if target is not None else series.DEFAULT_RTOL
            steps.append(Step("continuum solution", True, "semi-analytical Fourier series (continuum.series), "
                              f"truncation tolerance {tol:g}"))
            steps.append(Step("finite-element mesh", False, "the series solution needs no mesh"))
        else:
            if c.order == "auto":
                if one_sided:
                    order, r = one_sided_continuum.DEFAULT_ORDER, None
                    why_order = (f"order {order}: the default of the one-sided continuum (higher orders take more "
                                 "Newton iterations for no better floor stress)")
                elif target is not None and cosserat:
                    # the Cosserat solver's own rtol order (graded family, P3 or P4): the classical
                    # planner's orders 5 and 6 are not Cosserat elements (KeyError 5 on cosserat_slab)
                    order, r = accuracy.auto_order(target), None
                    why_order = (f"order {order}: the Cosserat slab's order for rtol {target:g} (P3, P4 below "
                                 f"{accuracy.AUTO_ORDER_P4_BELOW:g}; graded meshes)")
                elif target is not None:
                    order, r = choose_order(target, slab=continuum_slab(scene) if "micro" not in scene.models
                                            else None)
                    why_order = (f"order {order}: predicted to reach rtol {target:g} with the fewest unknowns "
                                 f"(resolution ~{r:.2g})")
                else:
                    order, r = 2, None
                    why_order = "order 2 (fixed resolution, no accuracy target)"
            else:
                order, r = c.order, None
                why_order = f"order {order} (set in the scene)"
            cont = ContinuumPlan("fe", order, target, resolution, c.solver, predicted_resolution=r,
                                 model=c.model, floor_rotation=c.floor_rotation,
                                 moduli=c.moduli, mesh=c.mesh, intorder=c.intorder, load_profile=c.load_profile)
            if target is not None:
                mesh_why = (f"graded towards the load, refined only until the error estimate of the floor "
                            f"stress is below rtol {target:g}"
                            + (f" (starting at resolution {resolution:g})" if resolution else ""))
            else:
                mesh_why = f"graded towards the load at fixed resolution {resolution:g} (no error estimate)"
                if one_sided and c.rtol is None and c.resolution is None:
                    mesh_why += (", the one-sided continuum's scene default (set continuum.rtol for a refinement "
                                 "to a tolerance)")
            if c.mesh == "wedge":
                mesh_why += ("; also refined along the edge of the open wedge below the load and along the "
                             "characteristics from it, in stages (continuum.solve(..., mesh='wedge'))")
            elif c.mesh == "aligned":
                mesh_why = (f"aligned with the lattice's rows at fixed resolution {resolution:g} "
                            "(continuum.solve(..., mesh='aligned'); no error estimate)")
            steps.append(Step("continuum solution", True, f"finite elements, {why_order}"))
            steps.append(Step("finite-element mesh", True, mesh_why))
            if c.intorder is not None:
                steps.append(Step("one-sided quadrature", True,
                                  "the one-sided energy integrated exactly over each element's compressed part "
                                  "(intorder 'exact')" if c.intorder == "exact" else
                                  f"the one-sided energy on the points of the degree-{c.intorder} rule"))
            if c.load_profile == "cos2":
                steps.append(Step("continuum load profile", True, (
                    "the continuum's load is the smooth cos^2 traction with the second moment of the network's "
                    f"uniform load, over {pipeline_load_width(1.0, 'cos2'):.4g} times its width (the loaded "
                    "particle's cell of 1 d without load.width; continuum.solve(..., load_profile='cos2')); the "
                    "network's force stays spread uniformly (micro.solve has no cos^2 load)")))
        if micro is not None and not cosserat:
            steps.append(Step("continuum moduli", True, MODULI_WHY[c.moduli, method, scene.micro.is_packing]))
        steps.append(Step("continuum floor profile", True, f"sigma_zz(x, 0) at {scene.compare.floor_points} points")
                     if want_floor else Step("continuum floor profile", False, "not requested"))
        steps.append(Step("continuum bulk fields", True, f"stress on the {scene.compare.grid[0]} x "
                          f"{scene.compare.grid[1]} grid") if bulk else
                     Step("continuum bulk fields", False, "only the floor profile is requested"))
    if cont is None:
        steps.append(Step("finite-element mesh", False, "no continuum solution is needed"))

    # ---- coarse-graining
    cg = None
    if micro is not None:
        if want_floor or bulk:
            cg = CoarseGrainPlan(scene.compare.width, scene.compare.kernel)
        if want_floor:
            steps.append(Step("floor coarse-graining", True,
                              f"floor forces smoothed with the {scene.compare.kernel} kernel's 1D marginal, "
                              f"w = {scene.compare.width:g} (no grid)"))
        if bulk:
            steps.append(Step("bulk coarse-graining", True, f"exact Glasser-Goldhirsch stress on a "
                              f"{scene.compare.grid[0]} x {scene.compare.grid[1]} grid, w = {scene.compare.width:g}"))
        else:
            steps.append(Step("bulk coarse-graining", False,
                              "no bulk field or overlay is requested (the floor profile needs the floor forces only)"))
        steps.append(Step("force chains", "force_chains" in outs,
                          "bond forces drawn as lines" if "force_chains" in outs else "not requested"))
        steps.append(Step("force distribution", "force_distribution" in outs,
                          "histogram of bond forces / mean" if "force_distribution" in outs else "not requested"))
        steps.append(Step("strong forces", "strong_forces" in outs,
                          "load fraction of the forces above the mean per horizontal cut, and their directions"
                          if "strong_forces" in outs else "not requested"))
    else:
        steps.append(Step("bulk coarse-graining", False, "no network to coarse-grain"))

    # ---- distances (compare.measures)
    wanted = []
    if micro is not None and cont is not None and ld.kind == "point":
        wanted = [m for m, on in zip(measures.NAMES, (want_floor, want_floor, bulk)) if on]
    for m in measures.NAMES:
        steps.append(Step(m, True, measures.DESCRIPTIONS[m]) if m in wanted else
                      Step(m, False, "needs both models and " + ("a bulk output" if m == "err_bulk"
                                                                else "a floor profile")))

    if micro is not None and cont is not None and ld.kind == "point":
        packing = scene.micro.is_packing
        state = scene.compare.state or ("response" if packing else "total")
        why = STATE_WHY[state, packing]
        if state == "response" and isinstance(micro, PackingPlan) and micro.on_instability == "engine":
            why += ("; a state rearranged in the engine has other contacts than its rest: its response is taken "
                    "as fields (micro.RearrangedResponse), the rearrangement's own settling included")
        steps.append(Step("compared state", True, why))
    slab = continuum_slab(scene) if micro is None and cont is not None else None
    pairing = Pairing(micro=micro, continuum=cont, coarse_grain=cg, load=load,
                      floor=micro_floor(scene) if micro is not None else "rigid", walls=scene.slab.walls, slab=slab,
                      floor_points=scene.compare.floor_points if want_floor else None,
                      grid=tuple(scene.compare.grid) if bulk else None, measures=tuple(wanted),
                      force_distribution="force_distribution" in outs and micro is not None,
                      strong_forces="strong_forces" in outs and micro is not None,
                      state=scene.compare.state if cont is not None and micro is not None and ld.kind == "point"
                      else None)
    return Plan(scene=scene, pairing=pairing, outputs=tuple(outs), steps=tuple(steps))


def load_width(scene: Scene) -> Optional[float]:
    """The width (diameters ``d``) a scene spreads its point force over on both sides
    (:class:`compare.pipeline.LoadPlan`'s ``width``): ``load.width``, or ``load.fraction`` of the
    network's height ``h = (rows - 1) sqrt(3)/2`` (:func:`micro.equivalent_height` of a lattice);
    None when the scene gives neither."""
    ld = scene.load
    if ld.width is None and ld.fraction is None:
        return None
    return ld.width_for((scene.micro.rows - 1) * micro.ROW_SPACING)


def continuum_slab(scene: Scene) -> Slab:
    """The scene's own ``[slab]`` (the continuum of a scene without a network; a
    network's is its equivalent slab, :func:`compare.pipeline.counterpart`)."""
    return Slab(width=scene.slab.width, height=scene.slab.height, material=scene.material.build(),
                floor=scene.floor.build(), walls=scene.slab.walls, gravity=scene.load.gravity)


def micro_floor(scene: Scene):
    """The network's floor of a scene: its kind, or the Winkler floor."""
    f = scene.floor
    return f.build() if f.kind == "winkler" else f.kind
