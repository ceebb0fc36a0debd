"""Quasi-static frictional statics of a packing: the paper's six loaded states.

    python benchmarks/friction.py                      # 80 x 29 (~2300 particles), F = 150
    python benchmarks/friction.py --columns 40 --rows 15 --increments 5

A hexagonal packing of slightly polydisperse frictional disks (``micro.hexagonal_packing``:
dR/R = 8e-3, kn = 6000, kt = 3000, mu = 0.94, mu_wall = 0.35, at rest under gravity) is
loaded on the same resting state by a point force of 150 weights at 90, 75, 60, 45, 30 and
15 degrees, ramped in equal increments.  For each angle: wall time, Newton iterations,
factorisations, cap updates (frozen-cap minimisations) and halvings, the contact states at full load, the
largest rotation and its distance from the loaded particle -- or the instability
reported.  The frictionless solve of the same packing (one-sided active set) at 90
degrees is timed beside it.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import replace
import sys
import time

import numpy as np

# benchmarks/micro.py would shadow the package: keep this directory off the path
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != _HERE]

import micro  # noqa: E402

ANGLES = (90.0, 75.0, 60.0, 45.0, 30.0, 15.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--columns", type=int, default=80)
    ap.add_argument("--rows", type=int, default=29)
    ap.add_argument("--force", type=float, default=150.0)
    ap.add_argument("--increments", type=int, default=10)
    ap.add_argument("--angles", type=str, default=",".join(f"{a:g}" for a in ANGLES))
    args = ap.parse_args(argv)
    t = time.perf_counter()
    pk = micro.hexagonal_packing(args.columns, args.rows)
    t_pack = time.perf_counter() - t
    print(f"packing {args.columns} x {args.rows}: {pk.n_particles} particles, {pk.n_bonds} contacts + "
          f"{len(pk.wall_particles)} wall contacts; built and settled in {t_pack:.2f} s")
    t = time.perf_counter()
    smooth = micro.solve(replace(pk, friction=0.0, wall_friction=0.0), force=args.force, angle=90.0)
    t_smooth = time.perf_counter() - t
    print(f"frictionless (one-sided active set) at 90 deg: {t_smooth:.2f} s, "
          f"{smooth.info['iterations']} iterations\n")
    head = (f"{'angle':>5} {'time s':>7} {'/frictionless':>13} {'iter':>5} {'fact':>5} {'caps':>5} {'halv':>5} "
            f"{'open':>5} {'stick':>5} {'slip':>5} {'max rot':>8} {'at d':>5}  result")
    print(head)
    total = 0.0
    lp = pk.load_particle
    for angle in (float(a) for a in args.angles.split(",")):
        t = time.perf_counter()
        try:
            sol = micro.solve(pk, force=args.force, angle=angle, increments=args.increments)
        except micro.PackingInstabilityError as err:
            dt = time.perf_counter() - t
            total += dt
            print(f"{angle:5.0f} {dt:7.2f} {dt / t_smooth:13.1f} {'':>5} {'':>5} {'':>5} {'':>5} {'':>5} {'':>5} "
                  f"{'':>5} {'':>8} {'':>5}  unstable beyond {err.load_factor:.3g} of F: particles "
                  f"{', '.join(map(str, err.particles[:6]))}")
            continue
        dt = time.perf_counter() - t
        total += dt
        i = sol.info
        last = i["increments"][-1]
        k = int(np.argmax(np.abs(sol.rotations)))
        dist = float(np.hypot(*(pk.positions[k] - pk.positions[lp])))
        print(f"{angle:5.0f} {dt:7.2f} {dt / t_smooth:13.1f} {i['iterations']:5d} {i['factorizations']:5d} "
              f"{i['cap_updates']:5d} {i['halvings']:5d} {last['open']:5d} {last['stick']:5d} {last['slip']:5d} "
              f"{i['max_rotation']:8.2e} {dist:5.1f}  balanced to {i['residual']:.1e}")
    print(f"\nall angles: {total:.2f} s (target <= 10 s on 2 cores)")


if __name__ == "__main__":
    main()
