"""The quasi-static frictional solver against LAMMPS's damped relaxation, side by side.

    python benchmarks/friction_vs_lammps.py                          # every case below
    python benchmarks/friction_vs_lammps.py --cases crystal --angles 90 60
    python benchmarks/friction_vs_lammps.py --cases pour              # the paper's pour, timed

For every case the same packing (the resting state in LAMMPS, with its tangential springs)
and the same load path (a point force on the top-centre particle ramped from zero in
``--increments`` equal levels) is solved twice:

- ``qs``: ``micro.solve(pk, force, angle, increments)`` (the quasi-static frictional solver,
  every level balanced to round-off);
- ``lammps``: ``micro.relax.relax_load_path`` (one LAMMPS session per load path: the
  packing's springs set, each level ramped in and relaxed by damped dynamics to the
  paper's rest criterion, kinetic energy per particle < 1e-9 mean weight x mean radius,
  largest net force < 1e-5); its time is that of the load levels only.

and the states at full load are compared contact by contact (``micro.relax.compare_states``):
the largest normal and tangential force differences and floor-force difference (over F), the open and slip sets, contacts LAMMPS closed, rotations and
displacements; ``bound`` is the geometric bound ``2 (|f0|max + F) |u|max / F`` (the
linearised solver keeps contact directions fixed) that the force differences should meet.

Cases:

- ``crystal``: the paper's size and contact law (80 x 29 disks, kn = 6000, kt = 3000 mean
  weights per mean diameter, mu = 0.94, mu_wall = 0.35), monodisperse on a triangular
  lattice (``micro.hexagonal_packing(80, 29, polydispersity=0)``) relaxed to rest under
  gravity in LAMMPS, F = 150 at the paper's six angles.  Not the poured packing: the poured
  80 x 29 is refused by the quasi-static solver beyond ~1 % of F, and the 8e-3 polydisperse
  hexagonal packing stores forces that are not its overlaps (in LAMMPS it settles, loses a
  quarter of its contacts and is then refused too).
- ``poured``: the paper's frictional pour at 40 x 20 (800 disks, dR/R = 8e-3), F =
  ``--poured-force`` (the poured packing gives way under larger forces) at 90 and 60 deg.
- ``frictionless``: the monodisperse crystal 40 x 20 without friction (kt = 0; LAMMPS's
  linear_nohistory), F = 150 at 90 and 60 deg (the one-sided active set).
- ``pour``: the paper's 2320-disk frictional pour (``micro.deposit(80, 29, ...)``), wall
  and CPU time (target <= 60 s).

Times: wall and CPU of the process that ran each side (LAMMPS serial, PARDISO
single-threaded): each side runs on one core at a time, so the CPU-time ratio compares them
on the same cores, and is what an unloaded core needs; the load average is in the header.
``--jobs 2``: the crystal's angles on two worker processes on each side
(``slab.angles.solve_angles``, LAMMPS's paths first, then the quasi-static solves), and the
wall time of each side's whole two-worker run beside the CPU ratio.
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

import numpy as np

_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)
import micro
from micro.relax import compare_states, relax_load_path
from slab.angles import solve_angles

PAPER = {"friction": 0.94, "wall_friction": 0.35, "kn": 6000.0, "kt": 3000.0}
ANGLES = (90.0, 75.0, 60.0, 45.0, 30.0, 15.0)


def _engine_rest(pk):
    """The packing at rest in LAMMPS under its own weight (no point force)."""
    t = time.perf_counter()
    rest = relax_load_path(pk, force=0.0, increments=1).packing
    return rest, time.perf_counter() - t


HEAD = (f"{'angle':>5} {'qs s':>7} {'qs cpu':>7} {'lmp s':>7} {'lmp cpu':>7} {'cpu x':>6} {'steps':>7} "
        f"{'fn max':>8} {'ft max':>8} {'floor':>8} {'bound':>8} {'open q/e/d':>12} {'slip q/e/d/s':>14} "
        f"{'new':>4} {'rot q':>8} {'drot':>8} {'u q':>8} {'du':>8}  note")


def _serial(rest, force, angles, increments):
    """Each angle in this process: the LAMMPS path, then the quasi-static solve of its packing."""
    for angle in angles:
        t, c = time.perf_counter(), time.process_time()
        try:
            path = relax_load_path(rest, force=force, angle=angle, increments=increments)
        except micro.PackingInstabilityError as err:
            yield angle, err, time.perf_counter() - t, time.process_time() - c, None, 0.0, 0.0
            continue
        t, c = time.perf_counter(), time.process_time()
        try:
            sol = micro.solve(path.packing, force=force, angle=angle, increments=increments)
        except micro.PackingInstabilityError as err:
            sol = err
        yield angle, path, path.info["load_wall_time"], path.info["load_cpu_time"], sol, \
            time.perf_counter() - t, time.process_time() - c


def _parallel(rest, force, angles, increments, jobs, walls):
    """The same on ``jobs`` worker processes (slab.angles.solve_angles), LAMMPS's paths first,
    then the quasi-static solves of the packing they start from (the same for every angle:
    asserted); ``walls`` gets the wall time of each side's whole pool run."""
    t = time.perf_counter()
    lmp = solve_angles(rest, angles, jobs=jobs, solve=relax_load_path, force=force, increments=increments)
    walls["lammps"] = time.perf_counter() - t
    paths = [r.solution for r in lmp if r.error is None]
    qs = {}
    if paths:
        pk = paths[0].packing
        for p in paths[1:]:
            assert np.array_equal(p.packing.positions, pk.positions) and \
                np.array_equal(p.packing.normal_forces, pk.normal_forces), "LAMMPS rested the packing differently"
        t = time.perf_counter()
        ok = [r.angle for r in lmp if r.error is None]
        qs = {r.angle: r for r in solve_angles(pk, ok, jobs=jobs, force=force, increments=increments)}
        walls["qs"] = time.perf_counter() - t
    for r in lmp:
        if r.error is not None:
            yield r.angle, r.error, r.wall_time, r.cpu_time, None, 0.0, 0.0
            continue
        q = qs[r.angle]
        yield (r.angle, r.solution, r.solution.info["load_wall_time"], r.solution.info["load_cpu_time"],
               q.solution if q.error is None else q.error, q.wall_time, q.cpu_time)


def _case(name, rest, force, angles, increments, jobs=1):
    print(f"\n{name}: {rest.n_particles} disks, {rest.n_bonds} contacts + {len(rest.wall_particles)} with walls at "
          f"rest in LAMMPS; F = {force:g} in {increments} levels"
          + (f"; the angles on {jobs} worker processes, both sides (one LAMMPS process, one PARDISO thread each)"
             if jobs > 1 else ""))
    print("forces over F; bound = 2 (|f0|max + F) |u|max / F; open/slip: qs / lammps / in one only (slip: within "
          "1e-2 of the cone / strict); new: contacts LAMMPS closed; rot, u: largest in qs, and the difference")
    print(HEAD)
    tq_all = tl_all = cq_all = cl_all = 0.0
    walls = {}
    runs = _serial(rest, force, angles, increments) if jobs == 1 else \
        _parallel(rest, force, angles, increments, jobs, walls)
    for angle, path, tl, cl, sol, tq, cq in runs:
        if isinstance(path, Exception):
            print(f"{angle:5.0f} {'':>7} {'':>7} {tl:7.1f} {cl:7.1f}  lammps: {path}", flush=True)
            continue
        steps = sum(s.info["steps"] for s in path.states)
        note = ""
        if isinstance(sol, Exception):
            err, sol = sol, None
            note = (f"qs: unstable beyond {err.load_factor:.3g} of F ({err.reason}), particles "
                    f"{', '.join(map(str, err.particles[:6]))}")
        tq_all, tl_all, cq_all, cl_all = tq_all + tq, tl_all + tl, cq_all + cq, cl_all + cl
        st = path.states[-1]
        moved = float(np.hypot(*st.displacements.T).max())
        note += f"{'; ' if note else ''}lammps: |u|max {moved:.3g}"
        if path.info["history_passes"]:
            note += f", springs set to {path.info['history_error']:.1e}"
        note += f", rest moved {path.info['rest_change']:.1e}"
        if sol is None:
            print(f"{angle:5.0f} {tq:7.2f} {cq:7.2f} {tl:7.1f} {cl:7.1f} {cl / max(cq, 1e-9):6.1f} {steps:7d} "
                  f"{'':>8} {'':>8} {'':>8} {'':>8} {'':>12} {'':>14} {'':>4} {'':>8} {'':>8} {'':>8} {'':>8}  {note}",
                  flush=True)
            continue
        m = compare_states(st, sol)
        f0 = float(np.abs(path.packing.normal_forces).max(initial=0.0))
        bound = 2.0 * (f0 + force) * m["u_max"] / force
        print(f"{angle:5.0f} {tq:7.2f} {cq:7.2f} {tl:7.1f} {cl:7.1f} {cl / max(cq, 1e-9):6.1f} {steps:7d} "
              f"{m['fn_max']:8.1e} {m['ft_max']:8.1e} {m['floor_max']:8.1e} {bound:8.1e} "
              f"{m['open_q']:>4}/{m['open_e']}/{m['open_diff']:<3} "
              f"{m['slip_q']:>4}/{m['slip_e']}/{m['slip_diff']}/{m['slip_diff_strict']:<2} {m['new']:4d} "
              f"{m['rot_max']:8.1e} {m['drot_max']:8.1e} {m['u_max']:8.1e} {m['du_max']:8.1e}  {note}", flush=True)
    print(f"all angles: qs {tq_all:.2f} s wall, {cq_all:.2f} s CPU; lammps {tl_all:.1f} s wall, {cl_all:.1f} s CPU "
          f"(the load levels); CPU ratio lammps / qs {cl_all / max(cq_all, 1e-9):.1f}, each side on one core at a "
          "time (LAMMPS serial, PARDISO on one thread) (targets: qs <= 10 s, >= 10x faster)")
    if walls:
        print(f"on {jobs} worker processes each side, wall from the pool's start to its end: qs {walls.get('qs', 0):.2f} s,"
              f" lammps {walls['lammps']:.1f} s (each path's rest in LAMMPS included); wall ratio lammps / qs "
              f"{walls['lammps'] / max(walls.get('qs', 0), 1e-9):.1f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=["crystal", "poured", "frictionless", "pour"],
                    choices=["crystal", "poured", "frictionless", "pour"])
    ap.add_argument("--angles", nargs="*", type=float, default=list(ANGLES))
    ap.add_argument("--force", type=float, default=150.0)
    ap.add_argument("--poured-force", type=float, default=2.0)
    ap.add_argument("--increments", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=1, help="the angles of a case on this many worker processes, both "
                    "sides (slab.angles.solve_angles)")
    args = ap.parse_args(argv)
    # by name before the engine's rest (minutes), not from inside solve_angles after it
    if args.jobs < 1:
        ap.error(f"--jobs: worker processes, >= 1; got {args.jobs}")
    if not args.angles:
        ap.error("--angles: at least one angle")
    if not micro.engine.available():
        print("skipped: LAMMPS cannot be loaded (pip install -e '.[lammps]')")
        return 0
    print(f"LAMMPS {micro.engine.version()}, serial; MKL threads {os.environ.get('MKL_NUM_THREADS')}")
    if "crystal" in args.cases:
        rest, t = _engine_rest(micro.hexagonal_packing(80, 29, polydispersity=0.0, **PAPER))
        print(f"\n(crystal: rested in LAMMPS in {t:.1f} s wall)")
        _case("crystal 80 x 29 (monodisperse, triangular, frictional)", rest, args.force, args.angles,
              args.increments, args.jobs)
    if "poured" in args.cases:
        t = time.perf_counter()
        pk = micro.deposit(40, 20, polydispersity=8e-3, seed=args.seed, **PAPER)
        print(f"\n(poured 40 x 20: made in {time.perf_counter() - t:.1f} s wall)")
        _case(f"poured 40 x 20 (dR/R = 8e-3, seed {args.seed})", pk, args.poured_force,
              [a for a in (90.0, 60.0) if a in args.angles] or args.angles[:1], args.increments, args.jobs)
    if "frictionless" in args.cases:
        rest, t = _engine_rest(micro.hexagonal_packing(40, 20, polydispersity=0.0, friction=0.0, wall_friction=0.0,
                                                       kn=6000.0, kt=0.0))
        _case("frictionless crystal 40 x 20 (kt = 0)", rest, args.force,
              [a for a in (90.0, 60.0) if a in args.angles] or args.angles[:1], args.increments, args.jobs)
    if "pour" in args.cases:
        t, c = time.perf_counter(), time.process_time()
        pk = micro.deposit(80, 29, polydispersity=8e-3, seed=args.seed, **PAPER)
        tw, tc = time.perf_counter() - t, time.process_time() - c
        m = pk.meta
        print(f"\nthe paper's pour, 80 x 29 = {pk.n_particles} disks (seed {args.seed}): {tw:.1f} s wall, {tc:.1f} s CPU, "
              f"{m['steps']} steps, {1e6 * tc / (m['steps'] * pk.n_particles):.3f} CPU us per particle-step, "
              f"KE/N {m['kinetic_energy'] / 0.5:.1e} m g R, net force {m['max_net_force']:.1e} (target <= 60 s)")
    return 0


if __name__ == "__main__":
    with results.record("friction_vs_lammps"):
        status = main()
    sys.exit(status)
