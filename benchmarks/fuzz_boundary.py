"""Fuzz the public boundary: every call in a process of its own, with a time and memory limit.

    python benchmarks/fuzz_boundary.py                 # every case
    python benchmarks/fuzz_boundary.py --only floor    # cases whose id contains "floor"
    python benchmarks/fuzz_boundary.py --cli           # the command-line cases too

Each case is a snippet of Python (or a command line).  An outcome is one of

- ``refused``: a ``ValueError`` (or one of the project's own errors) whose message names the
  word the case expects (the parameter);
- ``unnamed``: a ``ValueError`` whose message does not name it;
- ``ok``: it returned; ``nan`` if what it returned holds a NaN or an infinity;
- ``CRASH``: any other exception (its type and message);
- ``TIMEOUT`` / ``DIED``: the time limit was reached / the process died (memory).

The cases that should be refused carry their word; those that should work carry ``None``.
The table ends with the count of each outcome; a clean boundary has no CRASH, TIMEOUT, DIED,
unnamed and no ``nan`` where a result was expected.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

SETUP = """
import math, numpy as np
import continuum, micro, compare
from continuum import Material, Floor, Slab, PointForce, solve, series
from micro.distribution import force_distribution
from compare import force_chains, pipeline, crossover, overlay, measures, ensemble, contact_stress
import meshes
from slab import scene as slab_scene, study as slab_study
from slab.angles import solve_angles
def net(): return micro.triangular_lattice(11, 6)
def msol(): return micro.solve(net())
def slab(**kw): return Slab(4.0, 1.0, Material.lattice(1.0, 1.0), **kw)
def csol(): return solve(slab(), PointForce(), order=1, resolution=0.5)
def pk(): return micro.hexagonal_packing(11, 5)
"""

# (id, code, word): word is what a refusal must name; None where the call must work
CASES = [
    # ---- issue 13, item 3, as filed
    ("floor_stress_string", "csol().floor_stress('0')", "x"),
    ("floor_stress_bool", "csol().floor_stress([True])", "x"),
    ("stress_string", "csol().stress([['0', '1']])", "points"),
    ("stress_bool", "csol().stress([[True, False]])", "points"),
    ("series_floor_string", "series.floor_stress(slab(), PointForce(), '0')", "x"),
    ("series_floor_bool", "series.floor_stress(slab(), PointForce(), [True])", "x"),
    ("cg_none", "compare.coarse_grain(None, [[0, 1]])", "sol"),
    ("cg_points_bool", "compare.coarse_grain(msol(), [[True, False]])", "points"),
    ("cg_floor_none", "compare.floor_stress(None, [0.0])", "sol"),
    ("micro_solve_none", "micro.solve(None)", "net"),
    ("angles_none_packing", "solve_angles(None, [90.0])", "net"),
    ("angles_empty", "solve_angles(pk(), [])", "angles"),
    ("angles_negative", "solve_angles(pk(), [-1.0])", "angles"),
    ("angles_set", "solve_angles(pk(), {90.0, 60.0}, jobs=2)", "angles"),
    ("angles_0d_array", "solve_angles(pk(), np.array(90.0))", "angles"),
    ("angles_angle_twice", "solve_angles(pk(), [90.0], angle=60.0)", "angle"),
    ("angles_solve_print", "solve_angles(pk(), [90.0, 60.0], jobs=2, solve=print)", "solve"),
    ("angles_solve_dict", "solve_angles(pk(), [90.0, 60.0], jobs=2, solve=dict)", "solve"),
    ("angles_horizontal", "solve_angles(pk(), [0.0, 180.0], jobs=2, force=1.0)", None),
    ("buckling_factor_kn_nan", ("from micro import buckling as bk; "
                                "bk.buckling_factor(*bk.tangents(micro.solve(pk(), force=1.0)), float('nan'))"), "kn"),
    ("buckling_tangents_lattice", "from micro import buckling as bk; bk.tangents(msol())", "sol"),
    ("stability_lattice", "micro.solve(net(), stability=True)", "stability"),
    ("stability_string", "micro.solve(pk(), force=1.0, stability='yes')", "stability"),
    ("angles_string", "solve_angles(pk(), '90')", "angles"),
    ("angles_nan", "solve_angles(pk(), [float('nan')])", "angles"),
    ("angles_jobs_0", "solve_angles(pk(), [90.0], jobs=0)", "jobs"),
    ("angles_jobs_bool", "solve_angles(pk(), [90.0], jobs=True)", "jobs"),
    ("angles_two_workers", "solve_angles(pk(), [90.0, 60.0], jobs=2, force=1.0)", None),
    ("eff_moduli_none", "micro.effective_moduli(None)", "net"),
    ("equiv_none", "micro.equivalent_slab(None)", "net"),
    ("contacts_none", "contact_stress.stress([[0, 1]], None)", "contacts"),
    ("pipeline_abc", "pipeline.run('abc')", "pairing"),
    ("hexpack_no_gravity", "micro.solve(micro.hexagonal_packing(21, 9), force=1, gravity=0)", "gravity"),
    ("equiv_one_sided_g0", "micro.equivalent_slab(net(), one_sided=True)", "gravity"),
    ("kernel_wide", "compare.kernel('gaussian', width=1e160).marginal(np.array([0.0]))", "width"),
    ("kernel_narrow", "compare.kernel('gaussian', width=1e-160).marginal(np.array([0.0]))", "width"),
    ("cg_wide", "compare.coarse_grain(msol(), [[0, 1]], width=1e160)", "width"),
    ("cg_narrow", "compare.coarse_grain(msol(), [[0, 1]], width=1e-160)", "width"),
    ("cg_floor_narrow", "compare.floor_stress(msol(), [0, .5], width=1e-160)", "width"),
    ("cg_floor_wide", "compare.floor_stress(msol(), [0, .5], width=1e160)", "width"),
    ("slab_tiny", "solve(Slab(1e-300, 1e-300, Material.lattice(1, 1)), PointForce(), order=1)", "width"),
    ("slab_tiny_ctor", "Slab(1e-300, 1e-300, Material.lattice(1, 1))", "width"),
    ("lattice_huge", "micro.triangular_lattice(10**12, 4)", "columns"),
    ("cg_full_yes", "compare.coarse_grain(msol(), [[0, 1]], full='yes')", "full"),
    ("material_lattice_tiny", "Material.lattice(1e-300, 1)", "K1"),
    ("resolution_1e3", "solve(slab(), PointForce(), order=1, resolution=1e3)", "resolution"),
    ("load_1e300", "csol_ = solve(slab(), PointForce(1e300), order=1, resolution=0.5); r = csol_.floor_stress([0.0])",
     "magnitude"),
    ("fd_three", "d = force_distribution([1, 2, 3]); r = (d.tail_bins == 0 and math.isnan(d.slope)) or 1 / 0", None),
    ("sff_cuts_nan", "force_chains.strong_force_fraction(msol(), cuts=[float('nan')])", "cuts"),
    # objects taken apart and put together wrongly
    ("net_nan_positions", "import dataclasses; micro.solve(dataclasses.replace(net(), positions=net().positions * np.nan))",
     "positions"),
    ("net_short_stiffness", "import dataclasses; micro.solve(dataclasses.replace(net(), stiffness=net().stiffness[:3]))",
     "stiffness"),
    ("net_bad_bonds", "import dataclasses; micro.solve(dataclasses.replace(net(), bonds=net().bonds + 10**6))", "bonds"),
    ("one_sided_rtol", "solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), PointForce(0.1), "
                       "rtol=0.01)", "rtol"),
    ("one_sided_series", "series.floor_stress(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                         "PointForce(), [0.0])", "one_sided"),
    ("packing_coarse_grain", "compare.coarse_grain(micro.solve(pk(), force=1.0), [[0.0, 2.0]])", None),
    ("packing_equivalent", "micro.equivalent_slab(pk())", None),
    ("packing_resting_floor", "compare.floor_stress(micro.resting_state(pk()), [0.0, 1.0])", None),
    ("packing_compress", "micro.compress(pk())", "net"),
    ("fd_none_in_list", "force_distribution([msol(), None])", "forces"),
    ("fd_ragged", "force_distribution([[1.0, 2.0], [3.0]])", None),
    ("load_particle_huge", "micro.solve(net(), load_particle=10**9)", "load_particle"),
    ("unknown_option", "micro.solve(net(), bogus=1)", "bogus"),
    ("floor_winkler_nan", "micro.solve(net(), floor=('winkler', float('nan'), 1.0))", "kn"),
    ("floor_winkler_str", "micro.solve(net(), floor=('winkler', '1', 1.0))", "kn"),
    ("floor_dict_str", "micro.solve(net(), floor={'kn': '1'})", "kn"),
    ("floor_scaled_nan", "micro.solve(net(), floor=('winkler_scaled', float('nan'), 1.0))", "kn"),
    # ---- new this session: the V-cycle's class switches, the half-slab solve
    ("amg_cycle_bogus", ("from core.linsolve import AmgFactor; AmgFactor.CYCLE = 'compiledd'; "
                         "r = micro.solve(net(), solver='amg').floor_forces()"), "CYCLE"),
    ("amg_setup_bogus", ("from core.linsolve import AmgFactor; AmgFactor.SETUP = 'lanczoss'; "
                         "r = micro.solve(net(), solver='amg').floor_forces()"), "SETUP"),
    ("amg_cycle_pyamg", ("from core.linsolve import AmgFactor; AmgFactor.CYCLE = 'pyamg'; AmgFactor.SETUP = 'pyamg'; "
                         "r = micro.solve(net(), solver='amg').floor_forces()"), None),
    ("half_slab_c16", ("r = solve(Slab(4, 1, Material.anisotropic(2, 2, 0.5, 1, 0.1, 0.1)), PointForce(1, 60), "
                       "order=2, resolution=0.5).floor_stress([0.0, 1.0])"), None),
    ("half_slab_angle_tiny", "r = solve(slab(), PointForce(1, 1e-9), order=2, resolution=0.5).floor_stress([0.0])",
     None),
    ("one_sided_point_load", ("r = solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                              "PointForce(0.1), order=1, resolution=0.5, load_width=0).floor_stress([0.0])"), None),
    ("one_sided_width_L", ("r = solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                           "PointForce(0.1), order=1, resolution=0.5, load_width=4.0).floor_stress([0.0])"), None),
    ("one_sided_width_min", ("r = solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                             "PointForce(0.1), order=2, resolution=1.0, load_width=1e-6).floor_stress([0.0])"), None),
    ("one_sided_width_min_hp", ("r = solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                                "PointForce(0.1), order=5, resolution=1.0, load_width=1e-6).floor_stress([0.0])"),
     None),
    ("one_sided_width_clamped", ("r = solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0, "
                                 "walls='clamped'), PointForce(0.1, 30), order=2, resolution=1.0, "
                                 "load_width=2.0).floor_stress([0.0])"), None),
    ("one_sided_width_substrate", ("r = solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0, "
                                   "floor=Floor.substrate(Material.lattice(1, 1), 0.5)), PointForce(0.1), order=2, "
                                   "resolution=1.0, load_width=1.0).floor_stress([0.0])"), None),
    # the one-sided integration (intorder, continuum.clipped) and a force far below the weight
    ("one_sided_intorder_exact", ("r = solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                                  "PointForce(0.1), order=2, resolution=0.5, intorder='exact').floor_stress([0.0])"),
     None),
    ("one_sided_intorder_exact_p3", ("solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                                     "PointForce(0.1), order=3, resolution=0.5, intorder='exact')"), "intorder"),
    ("one_sided_intorder_exact_p1", ("solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                                     "PointForce(0.1), order=1, resolution=0.5, intorder='exact')"), "intorder"),
    ("one_sided_intorder_20", ("solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                               "PointForce(0.1), order=2, resolution=0.5, intorder=20)"), "intorder"),
    ("one_sided_intorder_nan", ("solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                                "PointForce(0.1), order=2, resolution=0.5, intorder=float('nan'))"), "intorder"),
    ("one_sided_intorder_str", ("solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                                "PointForce(0.1), order=2, resolution=0.5, intorder='Exact', mesh='wedge')"),
     "intorder"),
    ("one_sided_intorder_bool", ("solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                                 "PointForce(0.1), order=2, rtol=0.01, intorder=True)"), "intorder"),
    ("intorder_linear", "solve(slab(), PointForce(), intorder='exact')", "intorder"),
    ("one_sided_force_tiny", ("solve(Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0), "
                              "PointForce(1e-14), order=2, resolution=0.5, intorder='exact')"), "force"),
    ("one_sided_newton_rtol_tiny", ("from continuum.single import solve_once; solve_once(Slab(4, 1, "
                                    "Material.lattice(1, 1, one_sided=True), gravity=1.0), PointForce(0.1), 2, 0.5, "
                                    "one_sided_options={'rtol': 1e-15})"), "rtol"),
    ("clipped_nan", "continuum.clipped.region_mass([float('nan'), 1.0, -1.0], 1.0)", "ev"),
    ("clipped_huge", ("r = continuum.clipped.region_mass([1.5e308, -1.5e308, 1.0e308], 1.0); "
                      "abs(r.sum() - 0.3) < 1e-12 or 1 / 0"), None),
    ("amg_mirror_walls", "r = micro.solve(net(), solver='amg', walls='mirror', amg_rtol=1e-12).floor_forces()", None),
    ("amg_one_sided", "micro.solve(net(), solver='amg', one_sided=True, gravity=0.1)", "amg"),
    ("increments_packing_huge", "micro.solve(pk(), force=1.0, increments=10**9)", "increments"),
    ("increments_packing_bool", "micro.solve(pk(), force=1.0, increments=True)", "increments"),
    ("cutoff_1", "n = micro.triangular_lattice(21, 12, cutoff=1.0); "
                 "r = n.n_bonds == micro.triangular_lattice(21, 12).n_bonds or 1 / 0", None),
]


_PRELUDE = """
import json, sys, traceback, warnings
warnings.simplefilter("ignore")
def _finite(v, depth=0):
    if depth > 3: return True
    if isinstance(v, (str, bytes)): return True
    if isinstance(v, int): return True
    if isinstance(v, (float, np.floating, np.integer)): return bool(np.isfinite(v))
    if isinstance(v, np.ndarray):
        return not np.issubdtype(v.dtype, np.number) or bool(np.all(np.isfinite(v)))
    if isinstance(v, (tuple, list)): return all(_finite(e, depth + 1) for e in v)
    if isinstance(v, dict): return all(_finite(e, depth + 1) for e in v.values())
    return True
def _outcome(code, env):
    try:
        exec(compile(code, "<case>", "exec"), env)
        r = env.get("r")
        return {"kind": "ok" if _finite(r) else "nan", "message": repr(r)[:200]}
    except ValueError as e:
        return {"kind": "ValueError", "type": type(e).__name__, "message": str(e)}
    except Exception as e:
        tb = traceback.extract_tb(e.__traceback__)[-1]
        return {"kind": "CRASH", "type": type(e).__name__, "message": str(e)[:300],
                "where": f"{'/'.join(tb.filename.split('/')[-2:])}:{tb.lineno}"}
"""


FIXTURES = """
_NET, _MSOL, _CSOL, _PK = net(), msol(), csol(), pk()
net, msol, csol, pk = (lambda: _NET), (lambda: _MSOL), (lambda: _CSOL), (lambda: _PK)
"""

#: bad values per kind of parameter; those marked * are not of the parameter's type and must
#: never be accepted (``accepted!``)
BAD = {
    "real": ["*'1'", "*True", "*None", "*[1.0]", "*1j", "float('nan')", "float('inf')", "-1.0", "0.0",
             "1e300", "1e-300"],
    "int": ["*'3'", "*True", "*None", "*2.5", "*float('nan')", "-1", "0", "10**20"],
    "array": ["*'0'", "*[True]", "*None", "[float('nan')]", "[[[0.0]]]", "[]", "[1e300]"],
    "points": ["*'0'", "*[[True, 0.0]]", "*None", "[[float('nan'), 0]]", "[0.0, 1.0]", "[[0.0, 1.0, 2.0]]",
               "[[1e300, 0]]", "np.zeros((0, 2))"],
    "choice": ["*'nope'", "*None", "*1", "*['rigid']", "*''"],
    "bool": ["*'yes'", "*None", "*1", "*'False'"],
    "obj": ["*None", "*'abc'", "*1.0", "*[]"],
    "seed": ["*'a'", "-1", "*2.5", "*True", "10**30"],
}

#: (callee, {parameter: (baseline, kind)}): one case per parameter and bad value, the
#: others at their baseline (keyword arguments throughout)
SPECS = [
    ("Material.isotropic", {"E": ("1.0", "real"), "nu": ("0.3", "real")}),
    ("Material.orthotropic", {"C11": ("2.0", "real"), "C22": ("2.0", "real"), "C12": ("0.5", "real"),
                              "C66": ("1.0", "real")}),
    ("Material.lattice", {"K1": ("1.0", "real"), "K2": ("1.0", "real"), "one_sided": ("False", "bool")}),
    ("Material.anisotropic", {"C11": ("2.0", "real"), "C22": ("2.0", "real"), "C12": ("0.5", "real"),
                              "C66": ("1.0", "real"), "C16": ("0.1", "real"), "C26": ("0.1", "real")}),
    ("Material.from_matrix", {"C": ("np.diag([2.0, 2.0, 1.0])", "array")}),
    ("Material.lattice(1, 1).rotated", {"theta": ("30.0", "real")}),
    ("continuum.CosseratMaterial.from_lame", {"lam": ("1.0", "real"), "mu": ("1.0", "real"), "mu_c": ("0.5", "real"),
                                              "bending": ("0.1", "real")}),
    ("continuum.CosseratMaterial.from_classical", {"material": ("Material.isotropic(1.0, 0.3)", "obj"),
                                                   "mu_c": ("0.5", "real"), "length": ("0.1", "real")}),
    ("continuum.PointCouple", {"moment": ("1.0", "real")}),
    ("solve", {"slab": ("Slab(4.0, 1.0, continuum.CosseratMaterial.from_lame(1, 1, 0.5, 0.1))", "obj"),
               "force": ("continuum.PointCouple(1.0)", "obj"), "order": ("2", "int"), "resolution": ("0.5", "real")}),
    ("Floor.winkler", {"kn": ("1.0", "real"), "kt": ("1.0", "real")}),
    ("Floor.winkler_scaled", {"kn_scaled": ("1.0", "real"), "kt_scaled": ("1.0", "real")}),
    ("Floor.substrate", {"material": ("Material.lattice(1, 1)", "obj"), "depth": ("0.5", "real")}),
    ("Slab", {"width": ("4.0", "real"), "height": ("1.0", "real"), "material": ("Material.lattice(1, 1)", "obj"),
              "floor": ("Floor.rigid()", "obj"), "walls": ("'roller'", "choice"), "gravity": ("0.0", "real")}),
    ("PointForce", {"magnitude": ("1.0", "real"), "angle": ("90.0", "real")}),
    ("solve", {"slab": ("slab()", "obj"), "force": ("PointForce()", "obj"), "order": ("1", "int"),
               "resolution": ("0.5", "real"), "h_min": ("None", "real"), "h_max": ("None", "real"),
               "grading": ("None", "real"), "formulation": ("'auto'", "choice"), "solver": ("'auto'", "choice"),
               "max_dofs": ("None", "int")}),
    ("solve", {"slab": ("slab()", "obj"), "rtol": ("0.05", "real")}),
    ("csol().floor_stress", {"x": ("[0.0, 0.5]", "array")}),
    ("csol().floor_displacement", {"x": ("[0.0, 0.5]", "array")}),
    ("csol().stress", {"points": ("[[0.0, 0.5]]", "points")}),
    ("csol().displacement", {"points": ("[[0.0, 0.5]]", "points")}),
    ("series.floor_stress", {"slab": ("slab()", "obj"), "force": ("PointForce()", "obj"),
                             "x": ("[0.0, 0.5]", "array"), "rtol": ("1e-12", "real"), "n_modes": ("None", "int")}),
    ("series.stress", {"slab": ("slab()", "obj"), "force": ("PointForce()", "obj"), "points": ("[[0.0, 0.5]]", "points")}),
    ("series.displacement", {"slab": ("slab()", "obj"), "force": ("PointForce()", "obj"),
                             "points": ("[[0.0, 0.5]]", "points")}),
    ("micro.triangular_lattice", {"columns": ("11", "int"), "rows": ("6", "int"), "K1": ("1.0", "real"),
                                  "K2": ("1.0", "real"), "disorder": ("0.1", "real"), "cutoff": ("1.1", "real"),
                                  "seed": ("1", "seed"), "disorder_kind": ("'uniform'", "choice"),
                                  "layout": ("'symmetric'", "choice")}),
    ("micro.slab_lattice", {"rows": ("6", "int"), "aspect": ("2.0", "real")}),
    ("micro.columns_for", {"rows": ("6", "int"), "aspect": ("2.0", "real")}),
    ("micro.dilution", {"net": ("net()", "obj")}),
    ("micro.dilute_bonds", {"net": ("net()", "obj"), "keep": ("0.9", "real"), "seed": ("0", "seed")}),
    ("micro.solve", {"net": ("net()", "obj"), "force": ("1.0", "real"), "angle": ("90.0", "real"),
                     "floor": ("'rigid'", "choice"), "walls": ("'roller'", "choice"),
                     "one_sided": ("False", "bool"), "gravity": ("0.0", "real"), "top_force": ("0.0", "real")}),
    ("micro.solve", {"net": ("net()", "obj"), "one_sided": ("True", "bool"), "gravity": ("0.1", "real"),
                     "force": ("1.0", "real")}),
    ("micro.solve", {"net": ("pk()", "obj"), "force": ("1.0", "real"), "angle": ("60.0", "real"),
                     "gravity": ("1.0", "real"), "top_force": ("0.0", "real"), "floor": ("'rigid'", "choice"),
                     "walls": ("'roller'", "choice")}),
    ("micro.compress", {"net": ("net()", "obj"), "strain": ("0.01", "real"), "solver": ("'auto'", "choice")}),
    ("msol().floor_forces", {}),
    ("micro.series.floor_forces", {"columns": ("11", "int"), "rows": ("6", "int"), "K1": ("1.0", "real"),
                                   "K2": ("1.0", "real"), "floor": ("'rigid'", "choice"), "force": ("1.0", "real"),
                                   "angle": ("90.0", "real")}),
    ("micro.deposit", {"columns": ("4", "int"), "rows": ("2", "int"), "polydispersity": ("0.0", "real"),
                       "friction": ("0.0", "real"), "wall_friction": ("0.0", "real"), "kn": ("6000.0", "real"),
                       "kt": ("3000.0", "real"), "seed": ("1", "seed"), "max_steps": ("1", "int")}),
    ("micro.compress_packing", {"columns": ("4", "int"), "rows": ("2", "int"), "pressure": ("6.0", "real"),
                                "max_steps": ("1", "int")}),
    ("micro.effective_moduli", {"net": ("net()", "obj"), "boundary": ("'auto'", "choice"),
                                "solver": ("'auto'", "choice"), "full_output": ("False", "bool")}),
    ("micro.equivalent_slab", {"net": ("net()", "obj"), "floor": ("'rigid'", "choice"),
                               "walls": ("'roller'", "choice"), "one_sided": ("False", "bool"),
                               "gravity": ("0.0", "real"), "moduli": ("'lattice'", "choice")}),
    ("micro.hexagonal_packing", {"columns": ("11", "int"), "rows": ("5", "int"), "polydispersity": ("0.008", "real"),
                                 "friction": ("0.94", "real"), "overlap": ("1e-3", "real"), "gravity": ("1.0", "real"),
                                 "seed": ("0", "seed"), "symmetric": ("False", "bool"), "settle": ("False", "bool")}),
    ("micro.ensemble_moduli", {"seeds": ("[0, 1]", "array"), "columns": ("11", "int"), "rows": ("6", "int"),
                               "disorder": ("0.05", "real")}),
    ("micro.resting_state", {"pk": ("pk()", "obj")}),
    ("force_distribution", {"forces": ("msol().bond_forces", "array"), "bin_width": ("0.1", "real"),
                            "tail_from": ("2.0", "real"), "min_count": ("10", "int"),
                            "normalise": ("'ensemble'", "choice")}),
    ("compare.coarse_grain", {"sol": ("msol()", "obj"), "points": ("[[0.0, 2.0]]", "points"),
                              "width": ("1.0", "real"), "kernel": ("'gaussian'", "choice"),
                              "cutoff": ("None", "real"), "load_at": ("'centre'", "choice"), "full": ("False", "bool")}),
    ("compare.coarse_grain_grid", {"sol": ("msol()", "obj"), "x": ("[0.0, 1.0]", "array"),
                                   "z": ("[1.0, 2.0]", "array"), "width": ("1.0", "real")}),
    ("compare.floor_stress", {"sol": ("msol()", "obj"), "x": ("[0.0, 0.5]", "array"), "width": ("1.0", "real"),
                              "kernel": ("'gaussian'", "choice"), "cutoff": ("None", "real")}),
    ("compare.kernel", {"name": ("'gaussian'", "choice"), "width": ("1.0", "real"), "cutoff": ("None", "real")}),
    ("compare.kernel('lucy').chord", {"A": ("[-0.5]", "array"), "B": ("[0.5]", "array"), "q2": ("[0.1]", "array")}),
    ("contact_stress.stress_line", {"start": ("[0.0, 1.0]", "array"), "end": ("[0.0, 3.0]", "array"),
                                    "n": ("5", "int"), "contacts": ("contact_stress.contacts(msol())", "obj")}),
    ("contact_stress.traction", {"x": ("[0.0]", "array"), "contact_x": ("[0.0, 1.0]", "array"),
                                 "contact_force": ("[1.0, 1.0]", "array"), "width": ("1.0", "real")}),
    ("contact_stress.body_force", {"points": ("[[0.0, 1.0]]", "points"), "positions": ("[[0.0, 1.0]]", "points"),
                                   "forces": ("[[0.0, -1.0]]", "points")}),
    ("contact_stress.contacts", {"sol": ("msol()", "obj"), "load_at": ("'centre'", "choice")}),
    ("contact_stress.Contacts.from_bonds", {"positions": ("[[0.0, 0.0], [1.0, 0.0]]", "points"),
                                            "bonds": ("[[0, 1]]", "array"), "tension": ("[1.0]", "array")}),
    ("pipeline.size_pairing", {"rows": ("6", "int"), "aspect": ("2.0", "real"), "K1": ("1.0", "real"),
                               "K2": ("1.0", "real"), "floor": ("'rigid'", "choice"), "walls": ("'roller'", "choice"),
                               "angle": ("90.0", "real"), "width": ("1.0", "real"), "kernel": ("'gaussian'", "choice"),
                               "continuum": ("'series'", "choice"), "rtol": ("None", "real"), "bulk": ("True", "bool"),
                               "disorder": ("0.0", "real"), "cutoff": ("None", "real"), "seed": ("None", "seed")}),
    ("pipeline.run", {"pairing": ("pipeline.size_pairing(6)", "obj")}),
    ("crossover.fit_power_law", {"h": ("[4.0, 8.0, 16.0]", "array"), "err": ("[0.4, 0.2, 0.1]", "array"),
                                 "thresholds": ("(0.1,)", "array")}),
    ("crossover.run", {"rows": ("[4, 5]", "array"), "K1": ("1.0", "real"), "width": ("1.0", "real"),
                       "aspect": ("2.0", "real"), "angle": ("90.0", "real"), "floor": ("'rigid'", "choice"),
                       "kernel": ("'gaussian'", "choice"), "continuum": ("'series'", "choice"),
                       "bulk": ("False", "bool"), "progress": ("False", "bool"), "out": ("None", "obj")}),
    ("overlay.compute", {"net": ("net()", "obj"), "angle": ("90.0", "real"), "floor": ("'rigid'", "choice"),
                         "walls": ("'roller'", "choice"), "widths": ("(1.0,)", "array"),
                         "kernel": ("'gaussian'", "choice"), "fe": ("False", "bool"), "grid": ("(21, 11)", "array"),
                         "contour_width": ("None", "real")}),
    ("force_chains.strong_force_fraction", {"sol": ("msol()", "obj"), "mean": ("'global'", "choice"),
                                            "cuts": ("[1.0, 2.0]", "array"), "label": ("''", "obj")}),
    ("force_chains.strong_directions", {"sol": ("msol()", "obj"), "bins": ("36", "int")}),
    ("force_chains.study", {"rows": ("6", "int"), "columns": ("11", "int"), "disorder": ("(0.0,)", "array"),
                            "load": ("'point'", "choice"), "seed": ("1", "seed"), "mean": ("'global'", "choice")}),
    ("ensemble.floor_profiles", {"columns": ("11", "int"), "rows": ("6", "int"), "seeds": ("[0, 1]", "array"),
                                 "disorder": ("0.02", "real"), "cutoff": ("1.02", "real"),
                                 "cg_points": ("None", "points"), "width": ("1.0", "real")}),
    ("measures.relative_l2", {"a": ("[1.0, 2.0]", "array"), "b": ("[1.0, 2.5]", "array")}),
    ("measures.floor_distance", {"sol": ("msol()", "obj"), "continuum": ("series.solve(micro.equivalent_slab(net()), PointForce())", "obj"),
                                 "slab": ("micro.equivalent_slab(net())", "obj")}),
    ("meshes.MeshSpec", {"width": ("4.0", "real"), "height": ("1.0", "real"), "h_min": ("0.05", "real"),
                         "h_max": ("0.5", "real"), "grading": ("0.25", "real"), "substrate_depth": ("0.0", "real"),
                         "fan_slope": ("0.0", "real"), "fan_size": ("0.0", "real"), "corner_size": ("0.0", "real")}),
    ("meshes.slab_mesh", {"spec": ("meshes.MeshSpec(4.0, 1.0, 0.05, 0.5)", "obj")}),
    # ---- new this session: load_width, corner_layers / fan_spread, amg_rtol, increments
    ("solve", {"slab": ("Slab(4, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0)", "obj"),
               "force": ("PointForce(0.1)", "obj"), "order": ("1", "int"), "resolution": ("0.5", "real"),
               "load_width": ("1.0", "real")}),
    ("solve", {"slab": ("slab()", "obj"), "order": ("1", "int"), "resolution": ("0.5", "real"),
               "load_width": ("0.0", "real")}),
    ("solve", {"slab": ("Slab(4.0, 1.0, continuum.CosseratMaterial.from_lame(1, 1, 0.5, 0.1))", "obj"),
               "order": ("2", "int"), "resolution": ("0.5", "real"), "load_width": ("0.0", "real")}),
    ("meshes.MeshSpec", {"width": ("4.0", "real"), "height": ("1.0", "real"), "h_min": ("0.05", "real"),
                         "h_max": ("0.5", "real"), "fan_slope": ("0.5", "real"), "fan_size": ("0.05", "real"),
                         "fan_growth": ("0.1", "real"), "fan_spread": ("0.5", "real"),
                         "corner_size": ("0.1", "real"), "corner_layers": ("2", "int"),
                         "load_layers": ("2", "int"), "layer_ratio": ("0.15", "real")}),
    ("meshes.slab_mesh", {"spec": (("meshes.MeshSpec(4.0, 1.0, 0.05, 0.5, corner_size=0.2, corner_layers=3, "
                                    "fan_slope=0.5, fan_size=0.05, fan_spread=0.5)"), "obj")}),
    ("micro.solve", {"net": ("net()", "obj"), "solver": ("'amg'", "choice"), "amg_rtol": ("1e-10", "real")}),
    ("micro.solve", {"net": ("pk()", "obj"), "force": ("1.0", "real"), "increments": ("2", "int")}),
    ("micro.solve", {"net": ("net()", "obj"), "increments": ("2", "int")}),
    ("slab_scene.loads", {"text": ("'[scene]\\nname = \"t\"\\nmodels = [\"micro\"]\\noutputs = [\"floor_profile\"]\\n'",
                                   "obj")}),
    ("slab_scene.load", {"path": ("'isotropic_rigid'", "obj")}),
    ("slab_study.parse_values", {"text": ("'1,2,3'", "obj")}),
]


def generated_cases():
    """One case per parameter of :data:`SPECS` and value of :data:`BAD`, plus the baseline."""
    cases = []
    for callee, params in SPECS:
        base = {k: v for k, (v, _) in params.items()}
        call = lambda kw: f"{callee}({', '.join(f'{k}={v}' for k, v in kw.items())})"
        cases.append((f"{callee}()", call(base), None))
        for name, (_, kind) in params.items():
            for bad in BAD[kind]:
                typed = bad.startswith("*")
                value = bad.lstrip("*")
                cases.append((f"{callee}({name}={value})", call(dict(base, **{name: value})),
                              ("!" if typed else "") + name))
    return cases


#: command lines (``slab ...``): each must exit 0 or 2 with one line naming the word
CLI_CASES = [
    ("cli run magnitude 1e300", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set", "load.magnitude=1e300"],
     "load.magnitude"),
    ("cli run width 1e-300", ["run", "isotropic_rigid", "--set", "slab.width=1e-300"], "slab.width"),
    ("cli run compare.width 1e-160", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set",
                                      "compare.width=1e-160"], "compare.width"),
    ("cli run compare.width 1e160", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set",
                                     "compare.width=1e160"], "compare.width"),
    ("cli run /dev/zero", ["run", "/dev/zero"], "scene"),
    ("cli run directory", ["run", "/tmp"], "scene"),
    ("cli run rows string", ["run", "isotropic_rigid", "--set", "micro.rows=abc"], "micro.rows"),
    ("cli run set no =", ["run", "isotropic_rigid", "--set", "micro.rows"], "--set"),
    ("cli run resolution 1e3", ["run", "isotropic_rigid", "--set", "micro.rows=5",
                                "--set", "continuum.resolution=1e3"], "resolution"),
    ("cli run K1 1e-300", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set", "material.K1=1e-300"],
     "K1"),
    ("cli run K1 1e300", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set", "material.K1=1e300"], "K1"),
    ("cli run cutoff tiny", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set", "micro.disorder=0.1",
                             "--set", "micro.cutoff=0.1"], "cutoff"),
    # a floor too soft to matter: the slab sinks whole and the floor stress is uniform, F/L (right)
    ("cli run winkler soft", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set", "floor.kind=winkler",
                              "--set", "floor.kn=1e-300", "--set", "floor.kt=0"], None),
    ("cli run gravity huge", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set", "load.gravity=1e300"],
     "load.gravity"),
    ("cli run angle tiny", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set", "load.angle=1e-300"],
     None),  # in (0, 180): a horizontal force
    ("cli run seed negative", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set", "micro.seed=-1"],
     "micro.seed"),
    ("cli run grid huge", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set", "compare.grid=[2000,2000]"],
     "compare.grid"),
    ("cli run width huge", ["run", "isotropic_rigid", "--set", "slab.width=1e100"], "slab.width"),
    ("cli run aspect 50", ["run", "isotropic_rigid", "--set", "micro.rows=3", "--set", "micro.aspect=50"], None),
    # ---- new this session: the frictional increments, the Cosserat scene's keys
    ("cli run increments 0", ["run", "frictional_dem", "--set", "micro.increments=0"], "micro.increments"),
    ("cli run increments 1e9", ["run", "frictional_dem", "--set", "micro.increments=1000000000"],
     "micro.increments"),
    ("cli run increments abc", ["run", "frictional_dem", "--set", "micro.increments=abc"], "micro.increments"),
    ("cli run increments 2.5", ["run", "frictional_dem", "--set", "micro.increments=2.5"], "micro.increments"),
    ("cli run increments lattice", ["run", "isotropic_rigid", "--set", "micro.rows=5", "--set",
                                    "micro.increments=3"], "micro.increments"),
    ("cli cosserat", ["run", "cosserat_slab"], None),
    ("cli cosserat length 0", ["run", "cosserat_slab", "--set", "material.length=0"], None),  # B = 0: phi = omega
    ("cli cosserat length nan", ["run", "cosserat_slab", "--set", "material.length=nan"], "material.length"),
    ("cli cosserat length 1e300", ["run", "cosserat_slab", "--set", "material.length=1e300"], "length"),
    ("cli cosserat length 1e-300", ["run", "cosserat_slab", "--set", "material.length=1e-300"], None),
    ("cli cosserat mu_c -1", ["run", "cosserat_slab", "--set", "material.mu_c=-1"], "material.mu_c"),
    ("cli cosserat mu_c 1e300", ["run", "cosserat_slab", "--set", "material.mu_c=1e300"], "mu_c"),
    ("cli cosserat nu 0.5", ["run", "cosserat_slab", "--set", "material.nu=0.5"], "material.nu"),
    ("cli cosserat rotation bogus", ["run", "cosserat_slab", "--set", "continuum.floor_rotation=bogus"],
     "continuum.floor_rotation"),
    ("cli cosserat rotation free", ["run", "cosserat_slab", "--set", "continuum.floor_rotation=free"], None),
    ("cli cosserat rtol 1e-7", ["run", "cosserat_slab", "--set", "continuum.rtol=1e-7"], None),  # exit 3
    ("cli cosserat order 6", ["run", "cosserat_slab", "--set", "continuum.resolution=0.5", "--set",
                              "continuum.order=6"], "order"),
    ("cli cosserat solver amg", ["run", "cosserat_slab", "--set", "continuum.solver=amg"], None),
    ("cli cosserat series", ["run", "cosserat_slab", "--set", "continuum.method=series"], "continuum.method"),
    ("cli cosserat winkler", ["run", "cosserat_slab", "--set", "floor.kind=winkler", "--set", "floor.kn=1e-300",
                              "--set", "floor.kt=0"], None),
    ("cli cosserat angle 1e-300", ["run", "cosserat_slab", "--set", "load.angle=1e-300"], None),
    ("cli cosserat gravity", ["run", "cosserat_slab", "--set", "load.gravity=1e300"], "load.gravity"),
    ("cli cosserat width tiny", ["run", "cosserat_slab", "--set", "slab.width=1e-300"], "slab.width"),
    ("cli one_sided width", ["run", "one_sided_gravity", "--set", "micro.rows=5", "--set", "slab.width=1e-300"],
     "slab.width"),
    ("cli sweep jobs 0", ["sweep", "isotropic_rigid", "-p", "micro.rows=4,5", "--jobs", "0"], "--jobs"),
    ("cli sweep jobs -3", ["sweep", "isotropic_rigid", "-p", "micro.rows=4,5", "--jobs", "-3"], "--jobs"),
    ("cli sweep workers 0", ["sweep", "isotropic_rigid", "-p", "micro.rows=4,5", "--workers", "0"], "--workers"),
    ("cli sweep param bad", ["sweep", "isotropic_rigid", "-p", "micro.rows=a,b"], "micro.rows"),
    ("cli sweep param empty", ["sweep", "isotropic_rigid", "-p", "micro.rows="], "micro.rows"),
    ("cli sweep seeds 0", ["sweep", "isotropic_rigid", "--seeds", "0"], "--seeds"),
    ("cli sweep seeds huge", ["sweep", "isotropic_rigid", "--seeds", "1000000000000"], "--seeds"),
    ("cli crossover rows 2", ["crossover", "isotropic_rigid", "--rows", "2,4"], "--rows"),
    ("cli crossover threshold 2", ["crossover", "isotropic_rigid", "--rows", "4,5", "--threshold", "2"],
     "--threshold"),
    ("cli crossover threshold nan", ["crossover", "isotropic_rigid", "--rows", "4,5", "--threshold", "nan"],
     "--threshold"),
    ("cli green width 1e-300", ["green", "--width", "1e-300"], "width"),
    ("cli green force 1e300", ["green", "--force", "1e300"], "magnitude"),
    ("cli green K1 1e-300", ["green", "--K1", "1e-300", "--K2", "1"], "K1"),
    ("cli green points 0", ["green", "--points", "0"], "--points"),
    ("cli green order 9", ["green", "--order", "9"], "order"),
    ("cli green rtol 0", ["green", "--rtol", "0"], "rtol"),
    ("cli green nan angle", ["green", "--angle", "nan"], "angle"),
    ("cli tradeoff orders", ["tradeoff", "isotropic_rigid", "--orders", "0,9"], "--orders"),
    ("cli tradeoff widths", ["tradeoff", "isotropic_rigid", "--widths", "1e-300"], "width"),
    ("cli tradeoff rtols", ["tradeoff", "isotropic_rigid", "--rtols", "nan"], "--rtols"),
    ("cli tradeoff resolutions", ["tradeoff", "isotropic_rigid", "--resolutions", "1e9"], "resolution"),
]


def _run_cli(args, timeout) -> dict:
    out = tempfile.mkdtemp(prefix="fuzz-cli-")
    if "--out" not in args and args[0] != "demo":
        args = args + ["--out", os.path.join(out, "o"), "--quiet"]
    env = dict(os.environ, PYTHONPATH=ROOT, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    try:
        p = subprocess.run([sys.executable, "-m", "slab.cli", *args], capture_output=True, text=True,
                           timeout=timeout, env=env, cwd=out)
    except subprocess.TimeoutExpired:
        return {"kind": "TIMEOUT"}
    err = p.stderr.strip()
    errors = [line for line in err.splitlines() if "warning:" not in line]
    if "Traceback" in err:
        return {"kind": "CRASH", "type": "traceback", "message": err.splitlines()[-1][:300]}
    if p.returncode == 2 and len(errors) == 1:
        return {"kind": "ValueError", "type": "exit 2", "message": errors[0]}
    if p.returncode in (0, 3):  # 3: a requested accuracy not reached (slab run's documented exit code)
        nan = _nan_in_outputs(os.path.join(out, "o"))
        return {"kind": "nan" if nan else "ok",
                "message": (nan or f"exit {p.returncode}") + (" | " + err if err else "")}
    return {"kind": "CRASH", "type": f"exit {p.returncode}", "message": err[-300:]}


def _nan_in_outputs(folder) -> str:
    """The netCDF variables of ``folder`` holding a NaN without a ``comment`` saying why."""
    import glob

    import numpy as np
    import xarray as xr

    bad = []
    for f in glob.glob(os.path.join(folder, "**", "*.nc"), recursive=True):
        with xr.open_dataset(f) as ds:
            for name, v in ds.variables.items():
                if v.dtype.kind == "f" and np.isnan(v.values).any() and "comment" not in v.attrs:
                    bad.append(f"{os.path.basename(f)}:{name}")
    return ", ".join(bad)


def _run_case(code: str, timeout: float, mem_gb: float) -> dict:
    """``code`` in a fresh interpreter (``--spawn``)."""
    prog = SETUP + _PRELUDE + f"\nprint('@@' + json.dumps(_outcome({code!r}, dict(globals()))))\n"
    env = dict(os.environ, PYTHONPATH=ROOT, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1")
    limit = int(mem_gb * 2**30)

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    try:
        p = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, timeout=timeout,
                           env=env, preexec_fn=cap, cwd=tempfile.gettempdir())
    except subprocess.TimeoutExpired:
        return {"kind": "TIMEOUT"}
    for line in p.stdout.splitlines()[::-1]:
        if line.startswith("@@"):
            return json.loads(line[2:])
    return {"kind": "DIED", "message": (p.stderr.strip().splitlines() or ["?"])[-1][:200]}


class ForkServer:
    """The modules imported and the fixtures built once; each case runs in a fork of this
    process (a process of its own, with its own time and memory limit, at the cost of a
    fork rather than of an interpreter start)."""

    def __init__(self):
        for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
            os.environ[k] = "1"  # no thread pool crosses a fork
        self.env = {}
        exec(compile(SETUP + _PRELUDE + FIXTURES, "<setup>", "exec"), self.env)

    def run(self, code: str, timeout: float, mem_gb: float) -> dict:
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: never returns
            os.close(r)
            try:
                limit = int(mem_gb * 2**30)
                resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
                os.chdir(tempfile.mkdtemp(prefix="fuzz-"))
                out = self.env["_outcome"](code, dict(self.env))
                data = json.dumps(out).encode()
            except BaseException as e:  # MemoryError while reporting, ...
                data = json.dumps({"kind": "DIED", "message": repr(e)[:200]}).encode()
            os.write(w, data)
            os._exit(0)
        os.close(w)
        chunks, deadline = [], time.monotonic() + timeout
        import select

        while True:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([r], [], [], max(left, 0))
            if not ready:
                os.kill(pid, 9)
                os.waitpid(pid, 0)
                os.close(r)
                return {"kind": "TIMEOUT"}
            chunk = os.read(r, 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
        os.close(r)
        _, status = os.waitpid(pid, 0)
        if not chunks:
            return {"kind": "DIED", "message": f"status {status}"}
        return json.loads(b"".join(chunks))


def _as_assignment(code: str) -> str:
    """``expr`` -> ``r = expr`` so that its value is checked for NaN."""
    last = code.rsplit(";", 1)
    tail = last[-1].strip()
    if "=" in tail.split("(")[0]:
        return code
    return (last[0] + "; " if len(last) == 2 else "") + "r = " + tail


def classify(res: dict, word) -> str:
    kind = res["kind"]
    typed = word is not None and word.startswith("!")
    word = word.lstrip("!") if word else word
    if kind == "ValueError":
        if word is None:
            return "refused?"  # a call that should work was refused
        return "refused" if word.lower() in res["message"].lower() else "unnamed"
    if kind == "ok" and word is not None:
        return "accepted!" if typed else "accepted"
    return kind


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="run the cases whose id contains this text")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds per case")
    ap.add_argument("--memory", type=float, default=3.0, help="GB of address space per case")
    ap.add_argument("--cli", action="store_true", help="the command-line cases too")
    ap.add_argument("--spawn", action="store_true", help="a fresh interpreter per case instead of a fork")
    ap.add_argument("--show", default="", help="only print outcomes in this comma list (e.g. CRASH,nan)")
    args = ap.parse_args(argv)
    cases = [c for c in CASES + generated_cases() if args.only in c[0]]
    if args.cli:
        cases += [c for c in CLI_CASES if args.only in c[0]]
    server = None if args.spawn else ForkServer()
    show = set(filter(None, args.show.split(",")))
    counts: dict = {}
    for cid, code, word in cases:
        t0 = time.perf_counter()
        if isinstance(code, list):
            res = _run_cli(code, args.timeout)
        elif args.spawn:
            res = _run_case(_as_assignment(code), args.timeout, args.memory)
        else:
            res = server.run(_as_assignment(code), args.timeout, args.memory)
        out = classify(res, word)
        counts[out] = counts.get(out, 0) + 1
        msg = " ".join(str(res.get("message", "")).split())
        extra = f" {res.get('type', '')} {res.get('where', '')}".rstrip()
        if show and out not in show:
            continue
        print(f"{cid:28s} {out:9s} {time.perf_counter() - t0:5.1f}s{extra}: {msg[:150]}", flush=True)
    print("outcomes:", ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))


if __name__ == "__main__":
    main()
