"""Packings poured and compressed with LAMMPS: wall time, rest and balance.

Cases (one run, side by side):

- ``paper``: the paper's frictional packing, 80 columns x 29 rows (2320 disks),
  dR/R = 8e-3, kn = 6000, kt = 3000 (mean weights per mean diameter), mu = 0.94, mu_wall
  = 0.35, poured and relaxed to the paper's rest criterion (kinetic energy per particle
  < 1e-9 mean weight x mean radius) and a largest net force and torque < 1e-5 mean weights (the default); once with
  the walls ``columns`` mean diameters apart (the interface's default) and once
  ``columns x d_max`` apart, to show what a commensurate box does to near-monodisperse
  rows (horizontal forces of tens of mean weights between the walls); and poured
  frictionless and made frictional at rest (``pour_friction=0, pour_wall_friction=0``), the
  protocol that leaves no friction-locked forces (compare ``max f`` and ``wall f``);
- ``frictionless``: 10 % polydisperse frictionless disks, 40 x 20;
- ``jammed``: bidisperse 1 : 1.4 frictionless disks compressed isotropically to a wall
  pressure of 1e-3 kn, 20 x 20;
- ``pressed``: the paper's frictionless system, 10 % polydisperse, 40 x 20, poured, then
  gravity off and 10 mean weights on every top-layer disk (``top_force``,
  ``final_gravity=0``), relaxed again;
- ``--large N``: a pour of about N particles (square box), for the timing at scale;
- ``--big COLUMNSxROWS``: the paper's frictional pour (its parameters, as ``paper``) at
  another size, e.g. ``400x250`` (1e5 disks), with the peak memory of the process
  (results in ``results/deposit_big.txt``).

Columns: wall time and CPU time of this process (s; LAMMPS runs serially in it, so the CPU
time is what an unloaded core needs), LAMMPS steps, CPU microseconds per particle-step,
final kinetic energy
per particle (mean weight x mean radius), largest net force and torque left (LAMMPS), the
largest |force| and |torque| rebuilt from the read-back contacts (``Packing.balance``),
the largest friction-cone excess (|f_t| - mu |f_n|, <= 0), contacts, rattlers, the largest
contact force, the largest side-wall force and the floor's share of the weight.

    python benchmarks/deposit.py [--cases paper frictionless jammed pressed] [--large 100000] [--seed 1]
    python benchmarks/deposit.py --cases --big 400x250 [--save big.npz]

``--save``: the ``--big`` packing written with ``Packing.save`` (``micro.Packing.load``
reads it back; ``benchmarks/friction.py --big-packing`` loads it).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import resource
import sys
import time

import numpy as np

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)
import micro  # noqa: E402
from micro.packing import FLOOR, LEFT, RIGHT  # noqa: E402

PAPER = dict(polydispersity=8e-3, friction=0.94, wall_friction=0.35, kn=6000.0, kt=3000.0)


def _d_max(polydispersity):
    return 1.0 / (1.0 - 0.5 * polydispersity)


def cases(names, seed, large, big=None):
    if "paper" in names:
        yield "paper, width 80", lambda: micro.deposit(80, 29, seed=seed, **PAPER)
        yield "paper, width 80 d_max", lambda: micro.deposit(80, 29, seed=seed, width=80 * _d_max(8e-3), **PAPER)
        yield "paper, frictionless pour", lambda: micro.deposit(80, 29, seed=seed, pour_friction=0.0,
                                                               pour_wall_friction=0.0, **PAPER)
    if "frictionless" in names:
        yield "frictionless 10 %", lambda: micro.deposit(40, 20, polydispersity=0.1, seed=seed)
    if "jammed" in names:
        yield "jammed 1:1.4", lambda: micro.compress_packing(20, 20, pressure=6.0, seed=seed)
    if "pressed" in names:
        yield "pressed 10 %, no g", lambda: micro.deposit(40, 20, polydispersity=0.1, seed=seed, top_force=10.0,
                                                          final_gravity=0.0)
    if big:
        c, r = (int(v) for v in big.lower().split("x"))
        yield f"paper {c}x{r}", lambda: micro.deposit(c, r, seed=seed, **PAPER)
    if large:
        side = int(round(np.sqrt(large)))
        yield f"pour {side}x{side}", lambda: micro.deposit(side, side, polydispersity=0.1, friction=0.5,
                                                            wall_friction=0.35, seed=seed)


def row(name, pk, wall, cpu):
    force, torque = pk.balance()
    e, e_wall = pk.friction_excess()
    side = np.isin(pk.wall_side, (LEFT, RIGHT))
    floor = -pk.wall_normal_forces[pk.wall_side == FLOOR].sum() / max(pk.gravity * pk.weight.sum(), 1e-300)
    m = pk.meta
    return (f"{name:>22} {pk.n_particles:>7} {wall:>8.1f} {cpu:>7.1f} {m['steps']:>8} "
            f"{1e6 * cpu / (m['steps'] * pk.n_particles):>8.3f} {m['kinetic_energy'] / 0.5:>9.1e} "
            f"{m['max_net_force']:>9.1e} {np.abs(force).max():>9.1e} {np.abs(torque).max():>9.1e} "
            f"{max(e.max(initial=-np.inf), e_wall.max(initial=-np.inf)):>9.1e} {pk.n_bonds:>8} {len(pk.rattlers):>6} "
            f"{-pk.normal_forces.min():>8.1f} {-pk.wall_normal_forces[side].min(initial=0.0):>8.1f} "
            f"{floor if pk.gravity else float('nan'):>6.3f}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="*", default=["paper", "frictionless", "jammed", "pressed"],
                   choices=["paper", "frictionless", "jammed", "pressed"])
    p.add_argument("--large", type=int, default=0, help="also pour about this many particles")
    p.add_argument("--big", type=str, default="", help="also the paper's pour at COLUMNSxROWS, e.g. 400x250")
    p.add_argument("--save", type=str, default="", help="write the --big packing here (.npz)")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    if not micro.engine.available():
        print("deposit benchmark skipped: LAMMPS cannot be loaded (pip install -e '.[lammps]')")
        return 0
    print(f"LAMMPS {micro.engine.version()}, serial; kinetic energy in mean weight x mean radius, forces in mean weights")
    print(f"{'case':>22} {'N':>7} {'wall s':>8} {'cpu s':>7} {'steps':>8} {'us/p/st':>8} {'KE/N':>9} {'lmp |F|':>9} "
          f"{'|F| rb':>9} {'|T| rb':>9} {'cone':>9} {'contacts':>8} {'ratt':>6} {'max f':>8} {'wall f':>8} "
          f"{'floor':>6}")
    for name, make in cases(args.cases, args.seed, args.large, args.big):
        t0, c0 = time.perf_counter(), time.process_time()
        pk = make()
        print(row(name, pk, time.perf_counter() - t0, time.process_time() - c0), flush=True)
        if args.big and name.startswith(f"paper {args.big}"):
            m = pk.meta
            print(f"{'':>22} stages {m['stages']}, time step {m['timestep']:.4g}, tangential forces repaired "
                  f"{m.get('repaired_tangential', 0)}, read-back mismatch {m.get('readback_mismatch', 0):.2g}; "
                  f"peak memory of the process "
                  f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GB", flush=True)
            if args.save:
                print(f"{'':>22} saved to {pk.save(args.save)}")
    print(f"load average at the end: {' '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    with results.record("deposit_big" if "--big" in " ".join(sys.argv) else "deposit"):
        status = main()
    sys.exit(status)
