"""The 15 degree refusal of the frictional 80 x 29 packing: the packing's, or the solver's?

    python benchmarks/friction_buckling.py                                  # every case below
    python benchmarks/friction_buckling.py --cases hexagonal                # quasi-static only (seconds)
    python benchmarks/friction_buckling.py --cases rest --seeds 0,1 --angles 15
    python benchmarks/friction_buckling.py --cases crystal --angles 15,30
    python benchmarks/friction_buckling.py --cases geometric                # the stability check (minutes)

The quasi-static solve (``micro.solve``) of ``micro.hexagonal_packing(80, 29, seed=s)`` (the
packing of ``benchmarks/friction.py``: dR/R = 8e-3, kn = 6000, kt = 3000, mu = 0.94,
mu_wall = 0.35) under F = 150 weights at 15 degrees is refused between 0.70 and 0.775 F.
Three measurements tell what that refusal is:

- ``hexagonal``: the quasi-static path of that packing level by level (``--step`` of F, each
  level a solve of its own with the same equal increments), with the small-displacement
  bound raised (``--qs-bound``) so that the states beyond the refusal are seen: the largest
  disk motion ``max(|u|, r |theta|)``, which disk, its closed contacts, the increment
  halvings, and the motion per unit load (``dm/dlam``: a mechanism of the linear model would
  show as a rise); then the refusal with the default bound (0.1 d), its ``reason``, its
  ``cause`` and the load fraction reached.
- ``rest``: the same disks in the engine (``micro.relax_load_path``: LAMMPS, each level
  relaxed to rest by damped dynamics to the paper's criterion).  The hexagonal packing's
  stored forces are not its overlaps (dR/R = 8e-3 on a perfect lattice: overlaps of 1e-3 to
  9e-3 d), so in the engine it first settles to another resting state (``path.packing``:
  contacts lost, forces changed; printed).  Both sides are then loaded from that one state:
  the engine through the load levels, the quasi-static solve from ``path.packing`` at every
  level (with the near pairs ``--gaps``, which the engine closes as it moves): per level the
  engine's largest disk displacement and how many disks moved more than 0.1 d (of them in
  the two top rows), the quasi-static one, their largest difference ``du`` and the largest
  contact-force difference ``dfn`` (over F, :func:`micro.relax.compare_states`), or the
  quasi-static refusal.  Seeds ``--seeds``.
- ``crystal``: the same with the monodisperse triangular packing (polydispersity 0, overlap
  1e-5 d: its overlaps are its forces to 0.06 weights, so the engine's rest is the
  quasi-static one): the one case where the quasi-static refusal point of the packing
  itself can be put beside the engine's.

- ``geometric``: the initial-stress (geometric) stiffness and the stability check of
  :mod:`micro.buckling` (``micro.solve(..., geometric=, stability=)``), seeds ``--seeds``:
  the resting packing under gravity alone (the check must pass: the buckling factor ``m``, by
  which every contact force would have to grow for the tangent to lose definiteness); the
  15 degree path with the check, where it fires against the bound (default and raised);
  ``m`` and ``lam m`` (the load fraction of a buckling if ``m`` fell as ``1/lam``) along the
  path; the same from the engine's rest (``--rest-check``: one engine level for the rest, then
  the quasi-static path from it with the near pairs), to put beside the engine's giving way
  (0.4 F on seeds 0 and 4, 0.6 F on seed 3, seed 1 holding: the ``rest`` case); and at
  ``--compare-angles`` the states with and without the geometric term (floor profile and
  contact forces: largest differences over their largest values; iterations,
  factorisations, CPU seconds) and the cost of the check.

Times: wall and CPU of this process (LAMMPS serial, PARDISO single-threaded).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != _HERE]
os.environ.setdefault("MKL_NUM_THREADS", "1")  # before MKL loads: side by side with serial LAMMPS

import warnings

import numpy as np
import scipy.sparse as sp

_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)
import micro
from micro import buckling as bk
from micro.friction import closed_contacts, particle_motion
from micro.relax import compare_states, relax_load_path

F = 150.0
SIZE = (80, 29)


def _load():
    return " ".join(f"{v:.1f}" for v in os.getloadavg())


def _solve(pk, lam, angle, k, **kw):
    """The quasi-static state at ``lam`` F reached in ``k`` equal increments (the levels
    ``j lam / k``), or the refusal."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return micro.solve(pk, force=lam * F, angle=angle, increments=k, **kw), None
        except micro.PackingInstabilityError as err:
            return None, err


def _refusal(err, lam=1.0):
    """The refusal of a solve to ``lam`` F, its load fractions in units of F."""
    if err is None:
        return "not refused"
    return (f"refused beyond {lam * err.load_factor:.3g} F (reason {err.reason!r}, cause "
            f"{getattr(err, 'cause', '?')!r}; particles {', '.join(map(str, err.particles[:4]))})")


def _hexagonal(seeds, angles, step, top, bound):
    print(f"\n== hexagonal: the quasi-static path of micro.hexagonal_packing({SIZE[0]}, {SIZE[1]}, seed) (the packing of "
          f"benchmarks/friction.py), levels of {step:g} F, each solved in equal increments of {step:g} F, "
          f"max_displacement raised to {bound:g} d;\nm: largest disk motion max(|u|, r |theta|) (d) and the disk; "
          "dm/dlam: its change per unit load fraction since the level before; contacts: its closed contacts; "
          "halv: halvings of the path\n")
    for seed in seeds:
        pk = micro.hexagonal_packing(*SIZE, seed=seed)
        for angle in angles:
            t, c = time.perf_counter(), time.process_time()
            _, err = _solve(pk, 1.0, angle, round(1 / step))
            print(f"seed {seed}, {angle:g} deg, load particle {pk.load_particle}, default bound 0.1 d: "
                  f"{_refusal(err)}; {time.perf_counter() - t:.1f} s wall, {time.process_time() - c:.1f} s CPU")
            if err is not None:
                print(f"  message: {err}")
            if angle >= 20:  # the control: the path's end only
                continue
            print(f"  {'lam':>5} {'m d':>7} {'disk':>5} {'dm/dlam':>7} {'>0.1':>4} {'contacts':>8} {'halv':>4}")
            prev = None
            for k in range(round(0.45 / step), round(top / step) + 1):
                lam = k * step
                sol, e = _solve(pk, lam, angle, k, max_displacement=bound)
                if sol is None:
                    print(f"  {lam:5.2f} {_refusal(e, lam)}")
                    break
                m = particle_motion(sol.displacements, sol.rotations, pk.radius)
                ct = sol.contacts
                ncl = closed_contacts(ct.i, ct.j, ct.wall, sol.state, pk.n_particles)
                i = int(np.argmax(m))
                slope = "" if prev is None else f"{(m[i] - prev) / step:7.3f}"
                prev = m[i]
                if slope:
                    print(f"  {lam:5.2f} {m[i]:7.4f} {i:5d} {slope:>7} {int(np.sum(m > 0.1)):4d} {int(ncl[i]):8d} "
                          f"{sol.info['halvings']:4d}")


def _engine(pk, what, angle, step, top, gaps):
    """One engine load path and the quasi-static states from its rest, level by level."""
    n = round(top / step)
    t, c = time.perf_counter(), time.process_time()
    try:
        path = relax_load_path(pk, force=top * F, angle=angle, increments=n)
    except micro.PackingInstabilityError as err:
        print(f"{what}, {angle:g} deg: the engine lost disks: {err}")
        return
    t_e, c_e = time.perf_counter() - t, time.process_time() - c
    rp = path.packing
    a, b, _ = path.info["rest_contacts"]
    print(f"{what}, {angle:g} deg: engine {t_e:.0f} s wall, {c_e:.0f} s CPU ({path.info['steps']} steps); its rest: "
          f"{b} contacts of the packing's {a} kept, largest force change {path.info['rest_change']:.3g} weights; "
          f"load average {_load()}")
    for g in sorted({0.0, gaps}):
        _, err = _solve(rp, 1.0, angle, round(1 / step), gaps=g)
        print(f"  quasi-static from the engine's rest to F, gaps {g:g}: {_refusal(err)}")
    top_rows = np.zeros(rp.n_particles, dtype=bool)
    z = rp.positions[:, 1]
    top_rows[z > z.max() - 1.5 * np.sqrt(3) / 2] = True
    print(f"  quasi-static levels with gaps {gaps:g}")
    print(f"  {'lam':>5} | {'u eng':>7} {'disk':>5} {'>0.1':>4} {'top2':>4} {'steps':>6} | "
          f"{'m qs':>7} {'disk':>5} {'du':>7} {'dfn/F':>7} {'new':>4}")
    for s in path.states:
        k = round(s.load_factor * n)
        lam = k * step
        u = np.hypot(*s.displacements.T)
        i = int(np.argmax(u))
        moved = u > 0.1
        line = (f"  {lam:5.2f} | {u[i]:7.4f} {i:5d} {int(moved.sum()):4d} {int((moved & top_rows).sum()):4d} "
                f"{s.info['steps']:6d} | ")
        sol, err = _solve(rp, lam, angle, k, gaps=gaps)
        if sol is None:
            line += _refusal(err, lam)
        else:
            m = particle_motion(sol.displacements, sol.rotations, rp.radius)
            cs = compare_states(s, sol)
            line += (f"{m.max():7.4f} {int(np.argmax(m)):5d} {cs['du_max']:7.4f} {cs['fn_max']:7.3f} "
                     f"{cs['new']:4d}")
        print(line, flush=True)


def _factor(sol):
    """The buckling factor of a state (:func:`micro.buckling.buckling_factor`)."""
    KT, Kg = bk.tangents(sol)
    return bk.buckling_factor(KT, Kg, sol.network.kn)


def _hill(sol):
    """Whether the tangent with the symmetric part of the slip coupling ``Gt^T (mu s kn) Gn``
    (the non-associated Coulomb tangent of the slipping contacts, Hill's second-order work)
    added is still definite: the variant of the check that is not used."""
    KT, Kg = bk.tangents(sol)
    ct, pk = sol.contacts, sol.network
    Gn, Gt = ct.matrices(pk.n_particles)
    slip = sol.state == 2
    C = Gt.T @ sp.diags(np.where(slip, sol.friction * np.sign(sol.contact_tangential_forces) * pk.kn, 0.0)) @ Gn
    return bk.is_stable((KT + Kg + 0.5 * (C + C.T)).tocsr(), pk.kn)


def _check_path(pk, angle, what, levels, **kw):
    """The path to F with the stability check at the default and a raised bound, and the
    buckling factor at ``levels``."""
    for bound in (0.1, 0.3):
        for geometric in (False, True):
            t, c = time.perf_counter(), time.process_time()
            sol, err = _solve(pk, 1.0, angle, 20, stability=True, geometric=geometric, max_displacement=bound, **kw)
            where = "not refused" if err is None else (
                f"refused beyond {err.load_factor:.3g} F, target {err.target:.3g} (cause {err.cause!r})")
            extra = ""
            if err is not None and err.cause == "buckling":
                md = err.mode
                extra = (f"; eigenvalue {md.eigenvalue:.3g}, mode particles {', '.join(map(str, md.particles[:6]))}, "
                         f"rows from the top {', '.join(map(str, md.rows_from_top[:6]))}")
            print(f"  {what} {angle:g} deg, 20 increments, check on, geometric={geometric!s:5}, bound {bound:g} d: "
                  f"{where}{extra}; {time.perf_counter() - t:.1f} s wall, {time.process_time() - c:.1f} s CPU")
    print(f"  {'lam':>5} {'m':>8} {'lam m':>7} {'m qs d':>7} {'hill':>5}")
    for lam in levels:
        sol, err = _solve(pk, lam, angle, max(1, round(lam / 0.05)), max_displacement=0.3, **kw)
        if sol is None:
            print(f"  {lam:5.2f} {_refusal(err, lam)}")
            continue
        m = _factor(sol)
        print(f"  {lam:5.2f} {m:8.3g} {lam * m:7.3g} {sol.info['max_motion']:7.4f} "
              f"{'def' if _hill(sol) else 'indef':>5}", flush=True)


def _geometric(seeds, angles, compare, rest, paths=True, crystal=False):
    print("\n== geometric: the stability check (micro.solve(..., stability=True): the tangent of each accepted state "
          "with the initial-stress term of its contact forces positive definite?) and the geometric term in the "
          "increments (geometric=True);\nm: the factor by which every contact force of the state would have to grow "
          "for its tangent to lose definiteness (1: buckling); lam m: where the path would buckle if m fell as "
          "1/lam\n")
    if crystal:
        # the monodisperse crystal: its engine rest is nearly its own (the cleanest case; the
        # engine gives way at 0.6 F, the crystal case of this benchmark); hill: the variant
        # with the slip coupling's symmetric part ('indef': it would fire)
        pk = micro.hexagonal_packing(*SIZE, polydispersity=0.0, overlap=1e-5)
        for angle in angles:
            _check_path(pk, angle, "crystal (overlap 1e-5)", (0.05, 0.2, 0.4, 0.6))
            path = relax_load_path(pk, force=0.05 * F, angle=angle, increments=1)
            _check_path(path.packing, angle, "crystal engine rest, gaps 0.1", (0.2, 0.4, 0.5, 0.6), gaps=0.1)
    for seed in seeds:
        pk = micro.hexagonal_packing(*SIZE, seed=seed)
        c = time.process_time()
        _, err = _solve(pk, 0.0, 90.0, 1, stability=True)
        print(f"seed {seed}: gravity alone, check: {'stable' if err is None else _refusal(err)}; resting m "
              f"{_factor(micro.solve(pk, force=0.0)):.4g}; {time.process_time() - c:.1f} s CPU")
        for angle in angles if paths else []:
            _check_path(pk, angle, f"seed {seed}", (0.2, 0.4, 0.6, 0.8))
        if rest:
            t, c = time.perf_counter(), time.process_time()
            path = relax_load_path(pk, force=0.05 * F, angle=15.0, increments=1)
            print(f"  the engine's rest: {time.perf_counter() - t:.0f} s wall, {time.process_time() - c:.0f} s CPU")
            _check_path(path.packing, 15.0, f"seed {seed} engine rest, gaps 0.1", (0.2, 0.3, 0.4, 0.5, 0.6),
                        gaps=0.1)
        for angle in compare:
            row = []
            sols = {}
            for variant in ("linear", "geometric", "check"):
                kw = {"geometric": variant == "geometric", "stability": variant == "check"}
                c = time.process_time()
                s, e = _solve(pk, 1.0, angle, 10, **kw)
                sols[variant] = (s, e, time.process_time() - c)
            (a, ea, ca), (b, eb, cb), (k, ek, ck) = sols["linear"], sols["geometric"], sols["check"]
            if a is None or b is None:
                print(f"  {angle:g} deg: linear {_refusal(ea)}, geometric {_refusal(eb)}")
                continue
            fa, fb = a.floor_forces()[1], b.floor_forces()[1]
            dfl = float(np.abs(fb - fa).max() / np.abs(fa).max())
            dfn = float(np.abs(b.contact_normal_forces - a.contact_normal_forces).max() / F)
            dft = float(np.abs(b.contact_tangential_forces - a.contact_tangential_forces).max() / F)
            nst = int(np.sum(a.state != b.state))
            row.append(f"  {angle:g} deg at F: geometric vs linear: floor profile {dfl:.2e} of its peak, normal forces "
                       f"{dfn:.2e} F, tangential {dft:.2e} F, {nst} contact states differ, largest motion "
                       f"{a.info['max_motion']:.4f} / {b.info['max_motion']:.4f} d; iterations {a.info['iterations']} / "
                       f"{b.info['iterations']}, factorisations {a.info['factorizations']} / "
                       f"{b.info['factorizations']}, halvings {a.info['halvings']} / {b.info['halvings']}; CPU "
                       f"{ca:.2f} / {cb:.2f} s; the check alone: "
                       + ("stable" if ek is None else _refusal(ek)) + f", {ck:.2f} s CPU "
                       f"({k.info['timings']['stability'] if k is not None else float('nan'):.2f} s in "
                       f"{k.info['stability_checks'] if k is not None else 0} checks)")
            print("\n".join(row), flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["hexagonal", "rest", "crystal"],
                    choices=["hexagonal", "rest", "crystal", "geometric"])
    ap.add_argument("--seeds", type=str, default="0,1,2,3,4")
    ap.add_argument("--angles", type=str, default="15,30")
    ap.add_argument("--step", type=float, default=0.1, help="load levels at 15 deg, fraction of F")
    ap.add_argument("--top", type=float, default=0.9, help="the last level at 15 deg (30 deg: 1.0), fraction of F")
    ap.add_argument("--step30", type=float, default=0.2, help="load levels at 30 deg (the control)")
    ap.add_argument("--size", type=str, default="80x29", help="columns x rows (smaller: a quick check)")
    ap.add_argument("--gaps", type=float, default=0.1, help="near pairs of the quasi-static solves from the "
                    "engine's rest (mean diameters)")
    ap.add_argument("--qs-bound", type=float, default=0.3, help="max_displacement of the hexagonal case's levels")
    ap.add_argument("--compare-angles", type=str, default="90,60,30", help="geometric case: states with and without "
                    "the geometric term at these angles")
    ap.add_argument("--rest-check", action="store_true", help="geometric case: also from the engine's rest")
    ap.add_argument("--crystal", action="store_true", help="geometric case: also the monodisperse crystal and its "
                    "engine rest")
    ap.add_argument("--compare-only", action="store_true", help="geometric case: the resting check and the "
                    "comparison at --compare-angles only")
    args = ap.parse_args(argv)
    global SIZE
    SIZE = tuple(int(v) for v in args.size.split("x"))
    seeds = [int(v) for v in args.seeds.split(",") if v]
    angles = [float(v) for v in args.angles.split(",") if v]
    print(f"the code measured: {os.path.dirname(os.path.dirname(os.path.abspath(micro.__file__)))}; "
          f"F = {F:g} weights; load average {_load()}")
    if "hexagonal" in args.cases:
        _hexagonal(seeds, angles, 0.05, 1.0, args.qs_bound)
    if "geometric" in args.cases:
        _geometric(seeds, [a for a in angles if a < 20],
                   [float(v) for v in args.compare_angles.split(",") if v], args.rest_check and not args.compare_only,
                   not args.compare_only, args.crystal)
    if "rest" in args.cases or "crystal" in args.cases:
        print("\n== the engine (micro.relax_load_path) and the quasi-static solve from the engine's rest, level by "
              f"level ({args.step:g} F);\nu eng: the engine's largest disk displacement from its rest (d) and the disk; "
              ">0.1, top2: disks moved more than 0.1 d, of them in the two top rows; steps: the level's time steps;\n"
              "m qs: the quasi-static largest motion; du: largest displacement difference (d); dfn/F: largest "
              "normal-force difference over F; new: contacts the engine closed that the solve has not\n")
    for angle in angles:
        top, step = (args.top, args.step) if angle < 20 else (1.0, args.step30)
        if "rest" in args.cases:
            for seed in seeds:
                _engine(micro.hexagonal_packing(*SIZE, seed=seed), f"rest of hexagonal seed {seed}", angle,
                        step, top, args.gaps)
        if "crystal" in args.cases:
            _engine(micro.hexagonal_packing(*SIZE, polydispersity=0.0, overlap=1e-5), "crystal (overlap 1e-5)",
                    angle, step, top, args.gaps)
    print(f"\nload average at the end {_load()}")


if __name__ == "__main__":
    with results.record("friction_buckling"):
        main()
