"""micro.solve side by side with an independent engine: LAMMPS energy minimisation.

The same bonded network is built in LAMMPS (PyPI package ``lammps``, optional extra
``lammps``) and relaxed by energy minimisation; its bond forces are compared with
``micro.solve``'s and the two run times are compared side by side.

How the micro model is matched (``micro.boundary``, ``micro.statics``)
----------------------------------------------------------------------
- ``units lj``, ``dimension 2``, ``atom_style bond``; micro ``(x, z)`` is LAMMPS ``(x, y)``.
  Positions are written to a data file with 17 significant digits (exact round trip) and
  shifted vertically so that the box is centred on the origin (halves the round-off of
  the bond lengths; a rigid shift changes nothing physically).
- Every micro bond is a ``bond_style harmonic`` bond.  LAMMPS's harmonic energy is
  ``K (r - r0)^2``, so ``K = k / 2`` gives micro's tension ``k (r - r0)``; ``r0`` is the
  micro rest length (one bond type per distinct exact ``(k, r0)`` pair, so no rounding
  pre-stresses the network).
- Rigid floor: the bottom row (``net.floor_particles``) held, ``fix setforce 0 0 0``;
  frictionless floor: ``fix setforce NULL 0 NULL``.  Roller walls: the wall particles
  (``net.left_particles``, ``net.right_particles``) held horizontally,
  ``fix setforce 0 NULL NULL``; clamped walls: ``0 0 0``.  During minimisation a zeroed force
  component keeps that coordinate where it is, exactly micro's prescribed ``u = 0``.
  (Winkler floors are not modelled here.)
- The point force on ``net.load_particle``: ``fix addforce`` with ``fix_modify energy yes``
  so that the minimiser sees the work term ``-x . F`` and minimises the total energy.
- ``min_style cg`` with ``min_modify line quadratic`` (the quadratic line search works
  from forces, so it keeps converging below the round-off of the energy), ``etol = 0``
  and a tolerance on the largest force component (``norm inf``) of ``1e-9`` of the load, or
  the round-off floor ``10 eps k_max L`` if larger (a 2-norm tolerance grows past that
  floor with the number of particles, and CG would then run to its iteration cap).

Why two loads
-------------
LAMMPS is geometrically nonlinear (bond directions rotate with the displacements) while
micro is linear statics about the reference positions.  The nonlinearity is set by the
largest bond rotation (or strain) ``theta`` the load brings, so the load is sized from
micro's unit-force solution to give ``theta`` = ``--load`` (default ``1e-4``); sizing it by a
stiffness instead fails for strongly anisotropic lattices.  A single load then differs from
micro by a relative ``O(theta)``, while the central difference of the loads ``+F`` and
``-F``, ``(t(F) - t(-F)) / 2``, cancels the even orders and keeps only ``O(theta^2)``.
The smallest useful load is set by round-off: forces computed from coordinates of size
``L`` carry an absolute error ``~ eps k_max L``, the floor of the CG residual, so a tiny
``theta`` trades nonlinearity for noise.  The table reports both, the single load and the
central difference.

Differences are ``max |t_lammps - t_micro| / max |t_micro|`` over all bonds; ``diff u`` is
the same for the (central-difference) displacements, which also checks the stiffness
convention ``K = k / 2`` (bond forces alone do not change when every stiffness is
scaled).  ``residual`` is the largest force LAMMPS leaves on a free component, over
``F``.  The time ratio is the LAMMPS ``minimize`` time of ONE load over the ``micro.solve``
time (best of a few warm runs, default solver), measured in the same process; LAMMPS setup
(reading the data file) is shown apart.  LAMMPS runs serially (one MPI rank, no OpenMP).

    python benchmarks/lammps_compare.py [--sizes 21x10 101x50 201x100] [--load 1e-4]
        [--K1 1 --K2 1 --floor rigid|frictionless --walls roller|clamped|free --angle 90]

Measured here (LAMMPS 2025-07-22 wheel, shared 2-core machine, isotropic, rigid floor, roller
walls): central-difference bond forces agree to 5e-9 (205 particles) ... 2.5e-8 (80 100
particles) of the largest force, a single load to 5.5e-5 (= 0.55 theta); LAMMPS's
minimisation takes 0.5x (205 particles), 2.5x (5 025), 5.7x (20 050) and 11x (80 100)
micro.solve's time.  With K1/K2 = 100 round-off limits the agreement to ~4e-7.

Without LAMMPS the script prints why and exits with status 0.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import sys
import tempfile
import time

import numpy as np

# run as a script, this folder is sys.path[0] and benchmarks/micro.py would shadow the package
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_HERE, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)
import micro  # noqa: E402
from micro import engine  # noqa: E402


def load_lammps():
    """The ``lammps.lammps`` class, or raise ImportError saying why it is unavailable
    (``micro.engine``: the MPICH library of the ``mpich`` wheel is preloaded, so no
    library path has to be set)."""
    return engine.lammps_class()


# atom types encode which displacement components are held
FREE, HOLD_X, HOLD_Z, HOLD_XZ = 1, 2, 3, 4


def held_components(net, floor="rigid", walls="roller"):
    """(N, 2) bool: displacement components held at zero (micro.boundary's model, rebuilt
    from the network's documented particle sets)."""
    if floor not in ("rigid", "frictionless"):
        raise ValueError(f"floor must be 'rigid' or 'frictionless' for the LAMMPS comparison, got {floor!r}")
    if walls not in ("roller", "clamped", "free"):
        raise ValueError(f"walls must be 'roller', 'clamped' or 'free', got {walls!r}")
    held = np.zeros((net.n_particles, 2), dtype=bool)
    wall = np.concatenate([net.left_particles, net.right_particles])
    if walls == "roller":
        held[wall, 0] = True
    elif walls == "clamped":
        held[wall] = True
    held[net.floor_particles, 1] = True
    if floor == "rigid":
        held[net.floor_particles, 0] = True
    return held


def _write_data(path, net, held, shift):
    pos = net.positions - shift
    N, B = net.n_particles, net.n_bonds
    atype = np.full(N, FREE)
    atype[held[:, 0] & ~held[:, 1]] = HOLD_X
    atype[~held[:, 0] & held[:, 1]] = HOLD_Z
    atype[held[:, 0] & held[:, 1]] = HOLD_XZ
    # one bond type per distinct exact (k, r0): no rounding of rest lengths
    coeffs, btype = np.unique(np.column_stack([net.stiffness, net.rest_length]), axis=0, return_inverse=True)
    btype = btype.ravel() + 1
    lo = pos.min(axis=0) - 2.0
    hi = pos.max(axis=0) + 2.0
    with open(path, "w") as fh:
        fh.write("micro network\n\n")
        fh.write(f"{N} atoms\n{B} bonds\n4 atom types\n{len(coeffs)} bond types\n\n")
        fh.write(f"{lo[0]:.17g} {hi[0]:.17g} xlo xhi\n{lo[1]:.17g} {hi[1]:.17g} ylo yhi\n-0.5 0.5 zlo zhi\n\n")
        fh.write("Masses\n\n" + "".join(f"{t} 1.0\n" for t in range(1, 5)) + "\n")
        fh.write("Bond Coeffs # harmonic\n\n")
        for t, (k, r0) in enumerate(coeffs, start=1):
            fh.write(f"{t} {0.5 * k:.17g} {r0:.17g}\n")
        fh.write("\nAtoms # bond\n\n")
        ids = np.arange(1, N + 1)
        np.savetxt(fh, np.column_stack([ids, np.ones(N), atype, pos, np.zeros(N)]),
                   fmt=["%d", "%d", "%d", "%.17g", "%.17g", "%.17g"])
        fh.write("\nBonds\n\n")
        np.savetxt(fh, np.column_stack([np.arange(1, B + 1), btype, net.bonds + 1]), fmt="%d")
    return len(coeffs)


def lammps_solve(net, force, angle=90.0, floor="rigid", walls="roller", *, ftol=None, maxiter=100000,
                 lammps_class=None):
    """Relax ``net`` under a point force by LAMMPS energy minimisation.

    Parameters
    ----------
    net : micro.Network
    force, angle : float
        Point force on ``net.load_particle`` (micro convention: 90 pushes down).  A negative
        ``force`` pulls the other way (used for the central difference).
    floor, walls : str
        As in ``micro.solve`` (rigid | frictionless floor; roller | clamped | free walls).
    ftol : float, optional
        LAMMPS force tolerance on the largest force component (``min_modify norm inf``);
        default ``1e-9 |F|`` or the round-off level ``10 eps k L`` if that is larger.
    maxiter : int
        Cap on CG iterations (CG needs a few per lattice column).

    Returns
    -------
    dict with ``bond_forces`` (B,) tension positive ``k (r - r0)`` from LAMMPS's relaxed
    positions, ``displacements`` (N, 2), ``residual`` (largest force left on a free
    component, relative to ``|F|``), ``iterations``, ``setup`` and ``minimize`` (seconds),
    ``bond_types``, ``stop`` (LAMMPS's stopping criterion).
    """
    lammps = lammps_class or load_lammps()
    held = held_components(net, floor, walls)
    a = np.radians(angle)
    fx = 0.0 if angle == 90.0 else force * np.cos(a)
    fz = -force * np.sin(a)
    if ftol is None:
        # largest force component left on a free dof: 1e-9 of the load, but not below the
        # round-off of forces computed from coordinates of size L (~ eps k L), which CG cannot beat
        eps_floor = 10 * np.finfo(float).eps * float(net.stiffness.max()) * float(np.abs(net.positions).max())
        ftol = max(1e-9 * abs(force), eps_floor)
    # centre the box on the origin: halves the size of the coordinates, hence their round-off
    pos0 = net.positions
    shift = np.array([0.0, 0.5 * (pos0[:, 1].min() + pos0[:, 1].max())])
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "net.data")
        n_types = _write_data(data, net, held, shift)
        log = os.path.join(tmp, "log.lammps")
        lmp = lammps(cmdargs=["-screen", "none", "-log", log, "-nocite"])
        try:
            t0 = time.perf_counter()
            lmp.commands_string(f"""
                units lj
                dimension 2
                boundary f f p
                atom_style bond
                atom_modify sort 0 0.0
                bond_style harmonic
                read_data {data}
                special_bonds lj 0.0 1.0 1.0
                comm_modify cutoff 3.0
                neighbor 0.5 bin
                neigh_modify delay 0 every 1 check yes
                group load id {int(net.load_particle) + 1}
                group hx type {HOLD_X}
                group hz type {HOLD_Z}
                group hxz type {HOLD_XZ}
                fix push load addforce {fx:.17g} {fz:.17g} 0.0
                fix_modify push energy yes
                fix hold_x hx setforce 0.0 NULL NULL
                fix hold_z hz setforce NULL 0.0 NULL
                fix hold_xz hxz setforce 0.0 0.0 0.0
                fix plane all enforce2d
                thermo_style custom step pe fnorm fmax
                thermo 0
                min_style cg
                min_modify line quadratic norm inf
            """)
            setup = time.perf_counter() - t0
            t0 = time.perf_counter()
            lmp.command(f"minimize 0.0 {ftol:.6g} {maxiter} {10 * maxiter}")
            t_min = time.perf_counter() - t0
            iterations = int(lmp.get_thermo("step"))
            ids = np.asarray(lmp.numpy.extract_atom("id")).astype(np.int64) - 1
            x = np.empty((net.n_particles, 2))
            x[ids] = np.asarray(lmp.numpy.extract_atom("x"))[:, :2]
            f = np.empty((net.n_particles, 2))
            f[ids] = np.asarray(lmp.numpy.extract_atom("f"))[:, :2]
        finally:
            lmp.close()
        with open(log) as fh:
            stop = re.search(r"Stopping criterion = (.*)", fh.read())
        stop = stop.group(1).strip() if stop else "?"
    x += shift
    d = x[net.bonds[:, 1]] - x[net.bonds[:, 0]]
    r = np.linalg.norm(d, axis=1)
    t = net.stiffness * (r - net.rest_length)
    residual = float(np.abs(np.where(held, 0.0, f)).max() / abs(force))
    return dict(bond_forces=t, displacements=x - net.positions, residual=residual, iterations=iterations,
                setup=setup, minimize=t_min, bond_types=n_types, stop=stop)


def time_micro(net, force, repeats=3, **kw):
    """micro.solve (harmonic) and its best wall time over ``repeats`` warm runs."""
    sol = micro.solve(net, force=force, **kw)  # warm-up (imports, solver selection)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = micro.solve(net, force=force, **kw)
        best = min(best, time.perf_counter() - t0)
    return sol, best


def max_rotation(net, displacements):
    """Largest bond rotation or strain, ``max |du| / r0`` over the bonds (radians or
    strain): the size of the geometric nonlinearity a load brings."""
    du = displacements[net.bonds[:, 1]] - displacements[net.bonds[:, 0]]
    return float((np.linalg.norm(du, axis=1) / net.rest_length).max())


def load_for(net, target=1e-4, angle=90.0, floor="rigid", walls="roller"):
    """Point-force magnitude whose linear response rotates or strains no bond by more than
    ``target``: micro's unit-force solution scaled (the response is linear)."""
    unit = micro.solve(net, force=1.0, angle=angle, floor=floor, walls=walls)
    return target / max_rotation(net, unit.displacements)


def compare(columns, rows, load=1e-4, K1=1.0, K2=1.0, floor="rigid", walls="roller", angle=90.0,
            lammps_class=None):
    """One row of the table: micro vs LAMMPS (single load and central difference)."""
    net = micro.triangular_lattice(columns, rows, K1=K1, K2=K2)
    F = load_for(net, load, angle, floor, walls)
    sol, t_micro = time_micro(net, F, angle=angle, floor=floor, walls=walls)
    ref = sol.bond_forces
    scale = np.abs(ref).max()
    plus = lammps_solve(net, F, angle, floor, walls, lammps_class=lammps_class)
    minus = lammps_solve(net, -F, angle, floor, walls, lammps_class=lammps_class)
    central = 0.5 * (plus["bond_forces"] - minus["bond_forces"])
    u_central = 0.5 * (plus["displacements"] - minus["displacements"])
    u_ref = sol.displacements
    return dict(
        columns=columns, rows=rows, particles=net.n_particles, bonds=net.n_bonds, load=load, force=F,
        diff_single=float(np.abs(plus["bond_forces"] - ref).max() / scale),
        diff_central=float(np.abs(central - ref).max() / scale),
        diff_u=float(np.abs(u_central - u_ref).max() / np.abs(u_ref).max()),
        residual=max(plus["residual"], minus["residual"]), iterations=plus["iterations"],
        t_micro=t_micro, t_setup=plus["setup"], t_lammps=plus["minimize"],
        ratio=plus["minimize"] / t_micro, solver=sol.info["solver"],
    )


def _size(text):
    try:
        c, r = text.lower().split("x")
        return int(c), int(r)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 100x50 (columns x rows), got {text!r}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=_size, nargs="+", default=[(21, 10), (101, 50), (201, 100)],
                   help="columns x rows (odd columns: mirror-symmetric lattice)")
    p.add_argument("--load", type=float, default=1e-4, help="largest bond rotation / strain the point force brings (linear estimate)")
    p.add_argument("--K1", type=float, default=1.0)
    p.add_argument("--K2", type=float, default=1.0)
    p.add_argument("--floor", default="rigid", choices=["rigid", "frictionless"])
    p.add_argument("--walls", default="roller", choices=["roller", "clamped", "free"])
    p.add_argument("--angle", type=float, default=90.0)
    args = p.parse_args(argv)
    try:
        lammps_class = load_lammps()
    except ImportError as exc:
        print(f"LAMMPS comparison skipped: {exc}")
        return 0
    print(f"micro.solve vs LAMMPS minimisation (cg, quadratic line search); K1={args.K1:g} K2={args.K2:g}, "
          f"floor={args.floor}, walls={args.walls}, load at {args.angle:g} deg sized to a largest bond rotation of {args.load:g}")
    print("diff = max|t_lammps - t_micro| / max|t_micro|; single: load +F; central: (t(+F) - t(-F))/2; "
          "diff u: same for central displacements; "
          "ratio = LAMMPS minimize (one load) / micro.solve")
    head = (f"{'size':>9} {'particles':>9} {'bonds':>7} {'diff single':>11} {'diff central':>12} "
            f"{'F':>8} {'diff u':>8} {'residual':>9} {'cg iters':>8} {'micro s':>8} {'solver':>8} {'lmp setup s':>11} "
            f"{'lmp min s':>9} {'ratio':>7}")
    print(head)
    for c, r in args.sizes:
        row = compare(c, r, args.load, args.K1, args.K2, args.floor, args.walls, args.angle, lammps_class)
        print(f"{c:>4}x{r:<4} {row['particles']:>9} {row['bonds']:>7} {row['diff_single']:>11.2e} "
              f"{row['diff_central']:>12.2e} {row['force']:>8.1e} {row['diff_u']:>8.1e} {row['residual']:>9.1e} {row['iterations']:>8} "
              f"{row['t_micro']:>8.4f} {row['solver']:>8} {row['t_setup']:>11.3f} {row['t_lammps']:>9.3f} "
              f"{row['ratio']:>7.2f}", flush=True)
    return 0


if __name__ == "__main__":
    with results.record("lammps_compare"):
        status = main()
    sys.exit(status)
