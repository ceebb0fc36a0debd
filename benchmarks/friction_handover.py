"""The 15 degree refusal handed over to LAMMPS (``micro.rearrange``): what rearranges.

    python benchmarks/friction_handover.py                       # seeds 0-2, 15 degrees
    python benchmarks/friction_handover.py --seeds 0 --angles 15,10 --figures DIR
    python benchmarks/friction_handover.py --bound 0.02 --angles 90 --seeds 0   # control: what the
                                   # hand-over's settling alone moves (a load that does not buckle)
    python benchmarks/friction_handover.py --packing crystal --seeds 0 # forces = overlaps

For ``micro.hexagonal_packing(80, 29, seed=s)`` (the packing of ``benchmarks/friction.py``
and of the ``frictional_dem`` scene: dR/R = 8e-3, kn = 6000, kt = 3000, mu = 0.94,
mu_wall = 0.35) under F = 150 weights: the quasi-static solve (10 increments) and its
refusal, then ``micro.rearrange`` of that refusal: the engine relaxes the accepted state at
its level (the hand-over), then takes the force on to F in steps of 0.05 F.  Printed per
seed: the refusal (load fraction accepted, refused), the hand-over (the engine's forces in
the state handed over against the solver's: the hexagonal packing's resting forces are not
its overlaps), per level the disks moved more than 0.1 d from the state handed over (of them
in the two top rows), the farthest, the contacts, steps and CPU time; the contacts kept,
lost, gained; the floor profile: the engine's at the hand-over level and at F against the
quasi-static one at the accepted level (largest difference per floor disk, over F, and the
total floor force); wall and CPU time of the solve and of the engine.  ``--figures``: the
floor profiles per seed (PNG and PDF).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != _HERE]
os.environ.setdefault("MKL_NUM_THREADS", "1")  # side by side with serial LAMMPS

import warnings

import numpy as np

_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)
import micro

F = 150.0
SIZE = (80, 29)


def _floor(particles, fz, n):
    out = np.zeros(n)
    out[particles] = fz
    return out


def _figure(path, tag, seed, angle, pk, qs, qs_inc, re):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = (pk.positions[:, 0] - pk.positions[pk.load_particle, 0]) / float(pk.top_z - pk.floor_z)
    lam_a = re.start.info["load_factor"]
    e0, e1 = (_floor(lv["floor_particles"], lv["floor_forces"], pk.n_particles) for lv in (re.levels[0], re.levels[-1]))
    on = np.union1d(np.flatnonzero(qs), np.union1d(np.flatnonzero(e0), np.flatnonzero(e1)))
    on = on[np.argsort(x[on])]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharex=True)
    ax = axes[0]
    ax.plot(x[on], -qs[on], "-", color="0.55", lw=1.5, label=f"quasi-static, {lam_a:.3g} F (last accepted)")
    ax.plot(x[on], -e0[on], ":", color="k", lw=1.0, label=f"engine, hand-over level {lam_a:.3g} F")
    ax.plot(x[on], -e1[on], "-", color="k", lw=0.8, label=f"engine, rearranged, {re.load_factor:.3g} F")
    ax.set_ylabel("floor force per disk, -f_z [mean weights]")
    ax.set_title("floor forces", fontsize=9)
    ax = axes[1]
    d = 1.0 - lam_a
    lam_b = max(round(10 * (lam_a - d)), 0) / 10
    ax.plot(x[on], -qs_inc[on], "-", color="0.55", lw=1.5,
            label=f"quasi-static, {lam_b:.3g} to {lam_a:.3g} F (the last {lam_a - lam_b:.3g} F accepted)")
    ax.plot(x[on], -(e1 - e0)[on], "-", color="k", lw=0.8, label=f"engine, {lam_a:.3g} to {re.load_factor:.3g} F")
    ax.set_ylabel("floor force increment per disk [mean weights]")
    ax.set_title(f"what a load increment of {d:.3g} F adds, before and after the hand-over", fontsize=9)
    for ax in axes:
        ax.set_xlabel("x / h (from the loaded disk's rest)")
        ax.axhline(0.0, color="0.8", lw=0.6)
        ax.legend(fontsize=7)
    fig.suptitle(f"hexagonal_packing{SIZE} (polydispersity {pk.meta['polydispersity']:g}), seed {seed}, "
                 f"F = {F:g} at {angle:g} deg: micro.rearrange", fontsize=10)
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(os.path.join(path, f"handover_floor_{tag}.{ext}"), dpi=130)
    plt.close(fig)


def _qs_floor(sol, n):
    """(N,) vertical floor force of every disk in a quasi-static solution (0 off the floor)."""
    ct = sol.contacts
    fl = np.flatnonzero(ct.side == 0)
    return _floor(ct.i[fl], sol.contact_normal_forces[fl], n)


def _packing(kind, seed):
    if kind == "crystal":
        # monodisperse, overlaps 1e-5 d: its resting forces are its overlaps (to 0.06 weights),
        # so the engine is handed the solver's very state (its springs by least squares: more
        # contacts than 3 N dofs)
        return micro.hexagonal_packing(*SIZE, polydispersity=0.0, overlap=1e-5, seed=seed)
    return micro.hexagonal_packing(*SIZE, seed=seed)


def run(seeds, angles, figures, bound, kind="hexagonal"):
    what = "polydispersity=0, overlap=1e-5 (the crystal)" if kind == "crystal" else "seed"
    print(f"micro.rearrange of the quasi-static refusal: hexagonal_packing({SIZE[0]}, {SIZE[1]}, {what}), F = {F:g}, "
          f"10 increments, max_displacement {bound:g} d; engine levels of 0.05 F from the accepted level; load average "
          f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}\n")
    for seed in seeds:
        pk = _packing(kind, seed)
        z = pk.positions[:, 1]
        top2 = z > z.max() - 1.5 * np.sqrt(3) / 2
        for angle in angles:
            t, c = time.perf_counter(), time.process_time()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    micro.solve(pk, force=F, angle=angle, increments=10, max_displacement=bound)
                    print(f"seed {seed}, {angle:g} deg: not refused")
                    continue
                except micro.PackingInstabilityError as err:
                    refusal = err
            tq, cq = time.perf_counter() - t, time.process_time() - c
            print(f"seed {seed}, {angle:g} deg: quasi-static refused beyond {refusal.load_factor:.3g} F (target "
                  f"{refusal.target:.3g}, cause {refusal.cause!r}); {tq:.1f} s wall, {cq:.1f} s CPU")
            t, c = time.perf_counter(), time.process_time()
            with warnings.catch_warnings():
                warnings.simplefilter("always")
                re = micro.rearrange(refusal)
            te, ce = time.perf_counter() - t, time.process_time() - c
            h = re.info["handover"]
            print(f"  engine: {te:.1f} s wall, {ce:.1f} s CPU, {re.info['steps']} steps; "
                  f"{'at rest under F' if re.at_rest else 'NOT at rest: ' + str(re.reason)}")
            print(f"  hand-over: engine forces vs the solver's up to {h['force_change']:.3g} weights (normal "
                  f"{h['normal_change']:.3g}, tangential {h['tangential_change']:.3g}); {h['unmatched']} closed "
                  f"contacts without overlap, {h['extra']} overlaps the solver has open; springs set to "
                  f"{h['history_error']:.2g} d; net force there {h['net_force']:.3g}")
            print(f"  {'lam':>5} {'moved':>5} {'max d':>7} {'contacts':>8} {'steps':>7} {'CPU s':>6}")
            for lv in re.levels:
                print(f"  {lv['load_factor']:5.3g} {lv['moved']:5d} {lv['max_distance']:7.3g} "
                      f"{lv['contacts']:8d} {lv['steps']:7d} {lv['cpu_time']:6.1f}")
            mv = re.moved
            print(f"  at {re.load_factor:.3g} F: {len(mv)} disks moved > 0.1 d ({int(top2[mv].sum())} in the two top "
                  f"rows): " + ", ".join(f"{int(p)} {re.distance[p]:.3g} d" for p in mv[:6]))
            print(f"  contacts handed over {len(re.kept) + len(re.lost)}: kept {len(re.kept)}, lost {len(re.lost)}, "
                  f"gained {len(re.gained)}; residual {re.solution.info['residual']:.2g} of the load "
                  f"({re.solution.info['residual_force']:.2g} weights)")
            acc = re.start
            lam_a = acc.info["load_factor"]
            fq = _qs_floor(acc, pk.n_particles)
            for name, lv in (("hand-over level", re.levels[0]), ("rearranged", re.levels[-1])):
                fe = _floor(lv["floor_particles"], lv["floor_forces"], pk.n_particles)
                k = int(np.argmax(np.abs(fe - fq)))
                print(f"  floor, engine {name} at {lv['load_factor']:.3g} F vs quasi-static at "
                      f"{lam_a:.3g} F: largest difference {np.abs(fe - fq).max() / F:.3g} F "
                      f"(disk {k}, x = {pk.positions[k, 0] - pk.positions[pk.load_particle, 0]:.3g}), totals "
                      f"{-fe.sum():.5g} / {-fq.sum():.5g} weights, peaks {-fe.min():.3g} / {-fq.min():.3g}")
            # what the last (1 - lam_a) F adds to the floor: in the engine after the hand-over,
            # and quasi-statically over the same load before it (the path's own levels)
            d = 1.0 - lam_a
            k0 = round(10 * (lam_a - d))
            lam_b = max(k0, 0) / 10  # the quasi-static increment's start (the rest when lam_a < d)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                before = micro.solve(pk, force=(lam_a - d) * F, angle=angle, increments=max(k0, 1),
                                     max_displacement=bound) if k0 > 0 else micro.solve(pk, force=0.0, angle=angle)
            q_inc = fq - _qs_floor(before, pk.n_particles)
            e_inc = (_floor(re.levels[-1]["floor_particles"], re.levels[-1]["floor_forces"], pk.n_particles)
                     - _floor(re.levels[0]["floor_particles"], re.levels[0]["floor_forces"], pk.n_particles))
            x = pk.positions[:, 0] - pk.positions[pk.load_particle, 0]
            print(f"  floor increment of {d:.3g} F: engine {lam_a:.3g}->{re.load_factor:.3g} F total {-e_inc.sum():.4g}, "
                  f"peak {-e_inc.min():.3g} at x = {x[np.argmin(e_inc)]:.3g}, rms {np.sqrt(np.mean(e_inc**2)):.3g}; "
                  f"quasi-static {lam_b:.3g}->{lam_a:.3g} F total {-q_inc.sum():.4g}, peak {-q_inc.min():.3g} at "
                  f"x = {x[np.argmin(q_inc)]:.3g}, rms {np.sqrt(np.mean(q_inc**2)):.3g} (weights; F sin(angle) "
                  f"x {d:.3g} = {d * F * np.sin(np.radians(angle)):.4g})")
            if figures:
                _figure(figures, f"{kind}_seed{seed}_{angle:g}deg_bound{bound:g}", seed, angle, pk, fq, q_inc, re)
            print()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--angles", default="15")
    ap.add_argument("--figures", default=None, help="folder for the floor-profile figures")
    ap.add_argument("--packing", choices=("hexagonal", "crystal"), default="hexagonal")
    ap.add_argument("--bound", type=float, default=0.1,
                    help="max_displacement of the quasi-static solve (a smaller bound hands over earlier)")
    a = ap.parse_args(argv)
    seeds = [int(s) for s in a.seeds.split(",")]
    angles = [float(s) for s in a.angles.split(",")]
    if a.figures:
        os.makedirs(a.figures, exist_ok=True)
    with results.record("friction_handover", sys.argv[1:] if argv is None else list(argv)):
        run(seeds, angles, a.figures, a.bound, a.packing)


if __name__ == "__main__":
    main()
