"""Packings against their continuum in the total state and in the load response.

    python benchmarks/response.py                      # every case
    python benchmarks/response.py --cases cosserat     # the hexagonal packing only
    python benchmarks/response.py --cases moduli       # which moduli / walls fit its response
    python benchmarks/response.py --cases length       # the Cosserat length against its rotations

For each packing scene, one table: the continuum (classical: the packing's isotropic
central-force estimate, or with ``moduli = "effective"`` its relaxed frictional stiffness,
:func:`micro.effective_moduli`; Cosserat: its Voigt moduli, or the relaxed ones,
:func:`micro.cosserat_moduli` with ``homogenisation``) by the state laid on it (``total``: the loaded
packing with its resting pre-stress against the slab carrying the packing's weight;
``response``: the loaded packing less its resting state, :func:`micro.load_response`,
against the weightless slab), with ``err_floor``, ``err_cg``, ``err_bulk``
(:mod:`compare.measures`) and the wall time of each pipeline run
(:func:`compare.pipeline.run`, the micro solve included).  Then the weight-state claim:
the lateral ratio ``int sxx / int szz`` of the resting state over the slab's centre
(:func:`compare.measures.lateral_ratio`) beside the continuum's weight state, ``C12/C22``
of each set of moduli; and the same ratio of the continuum's own weight state, solved
(the slab with its weight and no force), as a check of ``C12/C22``.

Scenes: ``scenes/frictional_cosserat.toml`` (hexagonal 41 x 21, 80 weights at 75 deg) as it
is; ``scenes/frictional_dem.toml`` with ``micro.protocol = "deposit"`` (the paper's poured 80 x 29
packing, LAMMPS) with its
near pairs (``micro.near_contacts(pk, 0.1)``) and a force it takes (``--dem-force``, 30
weights at 90 deg by default): the scene's 150 weights find no static state of the
poured packing (the scene file says why).

``--cases moduli`` (the hexagonal scene, response state, at each of ``--forces``): the four
continua against three versions of the packing's contacts (as built; ``wall_friction = 0``,
whose walls carry no vertical force, as the continuum's roller walls; ``friction = 100``, no
contact slips), with the counts of open and slipping contacts and the share of the vertical
force the floor takes.  ``--cases length``: the Cosserat slab (relaxed) with its bending
modulus scaled (:data:`BENDING_FACTORS`) and its coupling scaled (:data:`MU_C_FACTORS`),
the packing's coarse-grained rotations against the slab's microrotation (relative L2 and
correlation over the ``err_bulk`` region) beside ``err_floor`` and ``err_bulk``.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import os
import sys
import time
from unittest import mock

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np

import micro
from compare import measures as M
from compare import pipeline as P
from continuum import CosseratMaterial, PointForce, Slab
from continuum import solve as fe_solve
from slab import scene
from slab.plan import make_plan

SCENES = os.path.join(os.path.dirname(_HERE), "scenes")
MODELS = ("classical", "cosserat")
STATES = ("total", "response")
#: (model, ContinuumPlan.moduli, states) of each table: the default moduli in both states,
#: the packing's own relaxed moduli (micro.effective_moduli, rotations relaxed) in the response
RUNS = (("classical", "lattice", STATES), ("classical", "effective", ("response",)),
        ("cosserat", "lattice", STATES), ("cosserat", "effective", ("response",)))
MODULI_NAMES = {("classical", "lattice"): "central", ("classical", "effective"): "relaxed",
                ("cosserat", "lattice"): "Voigt", ("cosserat", "effective"): "relaxed"}


def _pairing(name, force=None, angle=None, protocol=None):
    sc = scene.load(os.path.join(SCENES, f"{name}.toml"))
    values = {} if protocol is None else {"micro.protocol": protocol}
    if force is not None:
        values["load.magnitude"] = force
    if angle is not None:
        values["load.angle"] = angle
    if values:
        sc = sc.with_values(values)
    pr = make_plan(sc).pairing
    # the Cosserat scene names its model; the DEM scene has no bulk output: both get the
    # bulk measure and a continuum at the scenes' default accuracy
    cont = pr.continuum if pr.continuum is not None else P.ContinuumPlan("fe", order=2, rtol=1e-2)
    if cont.method != "fe":
        cont = P.ContinuumPlan("fe", order=2, rtol=cont.rtol or 1e-2)
    cg = pr.coarse_grain or P.CoarseGrainPlan(1.0)
    return sc, dataclasses.replace(pr, continuum=cont, coarse_grain=cg, measures=M.NAMES, grid=None,
                                   floor_points=None, force_distribution=False, strong_forces=False)


def _weight_ratio(slab, width, kernel):
    """``int sxx / int szz`` of the slab's own weight state (its weight, a vanishing force),
    over the region of :func:`compare.measures.lateral_ratio`."""
    sol = fe_solve(slab, PointForce(1e-12 * slab.gravity * slab.width * slab.height, 90.0), order=2, rtol=1e-3)
    fx, zl, zh = M.LATERAL_REGION
    X, Z = np.meshgrid(np.linspace(-fx * slab.width, fx * slab.width, 21),
                       np.linspace(zl * slab.height, zh * slab.height, 11))
    s = np.asarray(sol.stress(np.column_stack([X.ravel(), Z.ravel()])))
    return float(s[:, 0].sum() / s[:, 1].sum())


def case(label, name, pk, force=None, angle=None):
    sc, base = _pairing(name, force, angle)
    ld = base.load
    print(f"\n## {label}: {sc.name}, {pk.n_particles} disks, F = {ld.magnitude:g} weights at {ld.angle:g} deg, "
          f"{ld.increments} increments, CG width {base.coarse_grain.width:g}")
    print(f"{'continuum':>10} {'moduli':>9} {'state':>9} {'err_floor':>10} {'err_cg':>8} {'err_bulk':>9} {'wall s':>7}")
    ratios = {}
    for model, moduli, states in RUNS:
        cont = dataclasses.replace(base.continuum, model=model, moduli=moduli, floor_rotation="fixed")
        for state in states:
            pr = dataclasses.replace(base, continuum=cont, state=state)
            t0 = time.perf_counter()
            out = P.run(pr, network=pk, warn=False)
            dt = time.perf_counter() - t0
            print(f"{model:>10} {MODULI_NAMES[model, moduli]:>9} {state:>9} {out.measure('err_floor'):10.4f} "
                  f"{out.measure('err_cg'):8.4f} {out.measure('err_bulk'):9.4f} {dt:7.1f}", flush=True)
            if moduli != "lattice":
                continue
            if state == "response":
                ratios[model] = (out.info["lateral_ratio"], out.slab.material)
            else:
                ratios.setdefault("weighted", {})[model] = out.slab
    rest = ratios["classical"][0]["rest"]
    print(f"\nlateral ratio sxx/szz over |x| <= L/4, h/4 <= z <= 3h/4: resting packing {rest:.4f}")
    for model in MODELS:
        lr, mat = ratios[model]
        slab = ratios["weighted"][model]
        solved = _weight_ratio(Slab(slab.width, slab.height, mat, floor=slab.floor, walls=slab.walls,
                                    gravity=slab.gravity), base.coarse_grain.width, base.coarse_grain.kernel) \
            if model == "classical" else float("nan")
        extra = f", its weight state solved: {solved:.4f}" if np.isfinite(solved) else ""
        print(f"  {model:>9} continuum weight state C12/C22 = {lr['continuum']:.4f}{extra}")


#: ``--cases moduli``: the packing as built, without wall friction, and sticking (friction 100:
#: no contact slips; contacts still open), each against four continua.
MICRO_VARIANTS = (("as built", {}), ("wall_friction 0", {"wall_friction": 0.0}), ("friction 100", {"friction": 100.0}))
CONTINUA = (("classical", "lattice", "classical, isotropic central estimate (nu 1/3)"),
            ("classical", "effective", "classical, relaxed frictional moduli"),
            ("cosserat", "lattice", "Cosserat, Voigt"),
            ("cosserat", "effective", "Cosserat, relaxed"))


def moduli_case(name, pk, forces):
    """The response of the hexagonal packing against continua of four sets of moduli, for
    three variants of the packing's contacts, at each force of ``forces``."""
    sc, base = _pairing(name)
    ld = base.load
    eff, info = micro.effective_moduli(pk, full_output=True)
    cv = micro.cosserat_moduli(pk)
    cr = micro.cosserat_moduli(pk, homogenisation="relaxed")
    print(f"\n## moduli: {sc.name}, {pk.n_particles} disks, response state, force at {ld.angle:g} deg, "
          f"CG width {base.coarse_grain.width:g}")
    print(f"relaxed frictional stiffness (micro.effective_moduli, {info['seconds']:.2f} s): C11 {eff.C11:.0f}, "
          f"C22 {eff.C22:.0f}, C12 {eff.C12:.0f}, C66 {eff.C66:.0f}, C12/C22 {eff.C12 / eff.C22:.4f}, mu_c "
          f"{info['mu_c']:.0f}")
    print(f"Voigt Cosserat: lambda {cv.lam:.0f}, mu {cv.mu:.0f}, mu_c {cv.mu_c:.0f}, B {cv.bending:.0f}; relaxed: "
          f"lambda {cr.lam:.0f}, mu {cr.mu:.0f}, mu_c {cr.mu_c:.0f}; isotropic central estimate k = "
          f"{micro.equivalent.packing_stiffness(pk):.0f} (nu 1/3)")
    print(f"{'F':>5} {'packing':>16} {'open':>5} {'slip':>5} {'floor share':>11} {'continuum':>48} "
          f"{'err_floor':>9} {'err_cg':>7} {'err_bulk':>8}")
    for force in forces:
        for vname, change in MICRO_VARIANTS:
            net = dataclasses.replace(pk, **change) if change else pk
            for model, moduli, label in CONTINUA:
                cont = dataclasses.replace(base.continuum, model=model, moduli=moduli, floor_rotation="fixed")
                pr = dataclasses.replace(base, continuum=cont, state="response",
                                         load=dataclasses.replace(ld, magnitude=force))
                out = P.run(pr, network=net, warn=False)
                st = out.sol.state
                _, fz = out.compared.floor_forces()
                share = -float(np.sum(fz)) / (force * np.sin(np.radians(ld.angle)))
                print(f"{force:5g} {vname:>16} {int(np.sum(st == micro.friction.OPEN)):5d} "
                      f"{int(np.sum(st == micro.friction.SLIP)):5d} {share:11.4f} {label:>48} "
                      f"{out.measure('err_floor'):9.4f} {out.measure('err_cg'):7.4f} {out.measure('err_bulk'):8.4f}",
                      flush=True)


#: ``--cases length``: the bending modulus B as multiples of the particle-centred estimate.
BENDING_FACTORS = (0.0, 0.01, 1.0, 100.0, 1e4)
#: ... and with B at its estimate, mu_c as multiples of the homogenised one.
MU_C_FACTORS = (0.1, 10.0)


def length_case(name, pk, forces, homogenisation="relaxed"):
    """The Cosserat slab's characteristic length against the packing's own rotation field:
    the response's coarse-grained disk rotations (:func:`compare.contact_stress.coarse_grain_rotation`)
    against the slab's microrotation, relative L2 over the err_bulk region, for B from
    :data:`BENDING_FACTORS` (l = sqrt(B / 4 mu)), with its err_bulk."""
    sc, base = _pairing(name)
    ld = base.load
    cm = micro.cosserat_moduli(pk, homogenisation=homogenisation)
    print(f"\n## length: {sc.name}, {pk.n_particles} disks, response state, Cosserat ({homogenisation}) with B = "
          f"factor x {cm.bending:.0f} (particle-centred), mu_c {cm.mu_c:.0f}, mu {cm.mu:.0f}")
    print(f"{'F':>5} {'B factor':>9} {'mu_c fac':>8} {'l [d]':>7} {'err_rot':>8} {'err_floor':>9} {'err_bulk':>8} {'corr':>6}")
    cont = dataclasses.replace(base.continuum, model="cosserat", moduli="effective" if homogenisation == "relaxed"
                               else "lattice", floor_rotation="fixed")
    for force in forces:
        pr = dataclasses.replace(base, continuum=cont, state="response", load=dataclasses.replace(ld, magnitude=force))
        slab0 = P.counterpart(pr, pk)
        nx = round(slab0.width) + 1
        nz = round(slab0.height) + 1
        scan = [(fac, 1.0) for fac in BENDING_FACTORS] + [(1.0, fc) for fc in MU_C_FACTORS]
        for fac, fc in scan:
            mat = CosseratMaterial.from_lame(cm.lam, cm.mu, fc * cm.mu_c, fac * cm.bending)
            slab = dataclasses.replace(slab0, material=mat)
            # the pipeline chooses the continuum of a network itself (compare.pipeline.counterpart):
            # the scan hands it this B through the one function it asks
            with mock.patch.object(micro, "cosserat_moduli", lambda *a, mat=mat, **k: mat):
                out = P.run(dataclasses.replace(pr, grid=(nx, nz)), network=pk, warn=False)
            rm, rc = out.bulk["micro_rotation"], out.bulk["continuum_rotation"]
            keep, _ = M.bulk_mask(slab, out.bulk["x"], out.bulk["z"], base.coarse_grain.width,
                                  base.coarse_grain.kernel)
            keep &= np.isfinite(rc)
            err = float(np.linalg.norm(rm[keep] - rc[keep]) / np.linalg.norm(rm[keep]))
            corr = float(np.corrcoef(rm[keep], rc[keep])[0, 1])
            print(f"{force:5g} {fac:9g} {fc:8g} {np.sqrt(fac * cm.bending / (4 * cm.mu)):7.3f} {err:8.4f} "
                  f"{out.measure('err_floor'):9.4f} {out.measure('err_bulk'):8.4f} {corr:6.3f}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="cosserat,moduli,length,dem", help="comma-separated: cosserat, moduli, length, dem")
    ap.add_argument("--forces", default="80,8", help="forces of --cases moduli (mean weights)")
    ap.add_argument("--dem-force", type=float, default=30.0, help="force on the poured packing (mean weights)")
    ap.add_argument("--dem-gaps", type=float, default=0.1, help="near pairs of the poured packing (diameters)")
    args = ap.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    with results.record("response", argv):
        if "cosserat" in cases:
            _, pr = _pairing("frictional_cosserat")
            case("hexagonal packing", "frictional_cosserat", pr.micro.build())
        if "moduli" in cases:
            _, pr = _pairing("frictional_cosserat")
            moduli_case("frictional_cosserat", pr.micro.build(), [float(f) for f in args.forces.split(",")])
        if "length" in cases:
            _, pr = _pairing("frictional_cosserat")
            length_case("frictional_cosserat", pr.micro.build(), [float(f) for f in args.forces.split(",")])
        if "dem" in cases:
            _, pr = _pairing("frictional_dem", protocol="deposit")  # the scene's default is the hexagonal one
            t0 = time.perf_counter()
            pk = pr.micro.build()
            print(f"\npoured packing: {pk.n_particles} disks in {time.perf_counter() - t0:.1f} s (cache: "
                  f"{P.packing_cache_dir()})")
            near = micro.near_contacts(pk, args.dem_gaps)
            print(f"near pairs within {args.dem_gaps:g} d: {near.meta['near_pairs']} pairs, "
                  f"{near.meta['near_walls']} wall contacts added")
            case("poured packing", "frictional_dem", near, force=args.dem_force)
        print(f"\nload average at the end: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
