"""Benchmark of the compare package (prints tables; not a test).

1. Coarse-graining 10^6 particles (~3x10^6 bonds) onto a 1024 x 512 grid, Gaussian
   w = d: wall and CPU time, peak memory (target: <= 10 s, <= 4 GB).
2. Time per (bond, point) evaluation of the exact closed form next to straightforward
   numerical quadrature of the same line integrals, measured in this run on the same
   pairs: vectorised 16-point Gauss-Legendre and scipy.integrate.quad per pair (with
   their errors against the closed form).
3. The CG width as a speed/accuracy knob: time and bulk error for one network.
4. The full crossover study, rows 8 to 256, isotropic, rigid floor (target: <= 2 min).

Run:  python benchmarks/compare.py [--quick]
"""

import argparse
import importlib.util
import math
import os
import resource
import sys
import time
import tracemalloc

# this script is named like the package it measures: keep its folder off the path
_here = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _here]
_spec = importlib.util.spec_from_file_location("_results", os.path.join(_here, "_results.py"))
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)

import numpy as np  # noqa: E402
from scipy.integrate import quad  # noqa: E402

import micro  # noqa: E402
from micro.stiffness import affine_tension  # noqa: E402
from compare import crossover  # noqa: E402
from compare.contact_stress import CHUNK_PAIRS, Contacts, _chord_values, _Segments, stress_grid  # noqa: E402
from compare.kernels import kernel  # noqa: E402


def strained_lattice(columns, rows, eps):
    """Triangular lattice (micro's builder) with the linear bond forces of a uniform strain."""
    net = micro.triangular_lattice(columns, rows)
    return net, Contacts.from_bonds(net.positions, net.bonds, affine_tension(net, eps))


def grid_pairs(seg, ker, x, z):
    """(segment, point) pairs the grid evaluation visits (bounding boxes of the supports)."""
    c = ker.cutoff
    xmin, xmax, zmin, zmax = seg.bbox()
    cx = np.searchsorted(x, xmax + c, "right") - np.searchsorted(x, xmin - c, "left")
    cz = np.searchsorted(z, zmax + c, "right") - np.searchsorted(z, zmin - c, "left")
    return int(np.sum(cx * cz))


def bench_big(columns, rows, nx, nz, width=1.0):
    eps = np.array([[1e-3, 2e-4], [2e-4, -5e-4]])
    t = time.perf_counter()
    net, con = strained_lattice(columns, rows, eps)
    t_build = time.perf_counter() - t
    pos = net.positions
    x = np.linspace(pos[:, 0].min(), pos[:, 0].max(), nx)
    z = np.linspace(0.0, pos[:, 1].max() + 0.5, nz)
    ker = kernel("gaussian", width)
    t0, c0 = time.perf_counter(), time.process_time()
    s = stress_grid(x, z, con, kernel=ker)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    t0 = time.perf_counter()
    stress_grid(x, z, con, kernel=ker, workers=1)
    wall1 = time.perf_counter() - t0
    # memory in a separate pass: tracing allocations costs time
    tracemalloc.start()
    stress_grid(x, z, con, kernel=ker)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    npairs = grid_pairs(_Segments(con, ker.cutoff), ker, x, z)
    # interior check: the uniform strain's stress (up to the fine-width ripple)
    inner = s[nz // 4 : 3 * nz // 4, nx // 4 : 3 * nx // 4].reshape(-1, 3)
    return dict(particles=pos.shape[0], bonds=net.bonds.shape[0], build=t_build, wall=wall, cpu=cpu, wall1=wall1,
                peak_gb=peak / 1e9, rss_gb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
                pairs=npairs, ns_per_pair=1e9 * wall / npairs, interior_spread=float(np.ptp(inner[:, 1]) / abs(inner[:, 1].mean())))


def bench_per_pair(n_pairs=400_000, n_quad=2000, width=1.0, seed=0):
    """Closed form vs quadrature on the same random (segment, point) pairs near the segments."""
    rng = np.random.default_rng(seed)
    ker = kernel("gaussian", width)
    ang = rng.uniform(0, 2 * math.pi, n_pairs)
    ax, az = rng.uniform(-1, 1, n_pairs), rng.uniform(-1, 1, n_pairs)
    tx, tz = np.cos(ang), np.sin(ang)
    ell = np.ones(n_pairs)
    px = ax + rng.uniform(-ker.cutoff, ker.cutoff + 1, n_pairs)
    pz = az + rng.uniform(-ker.cutoff, ker.cutoff, n_pairs)
    reps = 5
    t = time.perf_counter()
    for _ in range(reps):
        exact = _chord_values(ker, ax, az, tx, tz, ell, px, pz)
    t_exact = (time.perf_counter() - t) / reps / n_pairs
    # vectorised Gauss-Legendre along the segment (what one would write first)
    g, wg = np.polynomial.legendre.leggauss(16)
    s = 0.5 * (g + 1)
    t = time.perf_counter()
    gl = np.zeros(n_pairs)
    for k in range(16):
        gl += 0.5 * wg[k] * ker(np.hypot(px - ax - s[k] * tx, pz - az - s[k] * tz))
    t_gl = (time.perf_counter() - t) / n_pairs
    # adaptive scalar quadrature, per pair
    idx = rng.choice(n_pairs, n_quad, replace=False)
    t = time.perf_counter()
    q = np.array([quad(lambda u: float(ker(math.hypot(px[i] - ax[i] - u * tx[i], pz[i] - az[i] - u * tz[i]))),
                       0, 1, epsabs=1e-13, epsrel=1e-12, limit=200)[0] for i in idx])
    t_quad = (time.perf_counter() - t) / n_quad
    peak = ker.norm
    return dict(exact_ns=1e9 * t_exact, gl_ns=1e9 * t_gl, quad_ns=1e9 * t_quad,
                gl_err=float(np.max(np.abs(gl - exact)) / peak), quad_err=float(np.max(np.abs(q - exact[idx])) / peak))


def bench_widths(rows=128, widths=(0.5, 1.0, 2.0, 4.0)):
    """CG width: cost of a 400 x 200 bulk map and the bulk error against the continuum."""
    out = []
    for w in widths:
        t = time.perf_counter()
        res = crossover.run(rows=[rows], width=w, progress=False)
        out.append(dict(width=w, err_cg=res.table[0]["err_cg"], err_bulk=res.table[0]["err_bulk"],
                        t_cg=res.table[0]["t_cg"], total=time.perf_counter() - t))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 10^5-particle CG case and rows up to 128")
    args = ap.parse_args(argv)
    cols, rows = (447, 224) if args.quick else (1414, 707)

    print("== 1. coarse-graining onto a 1024 x 512 grid, gaussian w = d ==")
    b = bench_big(cols, rows, 1024, 512)
    print(f"particles {b['particles']:,}  bonds {b['bonds']:,}  (lattice + forces built in {b['build']:.1f} s)")
    print(f"wall {b['wall']:.2f} s (1 thread: {b['wall1']:.2f} s)   cpu {b['cpu']:.2f} s   "
          f"peak traced memory {b['peak_gb']:.2f} GB   process max RSS {b['rss_gb']:.2f} GB")
    print(f"machine load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"(segment, point) pairs {b['pairs']:,}: {b['ns_per_pair']:.0f} ns per pair wall, "
          f"{1e9 * b['cpu'] / b['pairs']:.0f} ns per pair CPU; chunk {CHUNK_PAIRS:,} pairs")
    print(f"interior sigma_zz relative spread (fine-width lattice ripple): {b['interior_spread']:.1e}")
    ok = b["wall"] <= 10.0 and b["peak_gb"] <= 4.0
    print("target <= 10 s and <= 4 GB:", "met" if ok else "NOT met")

    print("\n== 2. per (bond, point) evaluation: closed form vs numerical quadrature (same pairs) ==")
    p = bench_per_pair()
    print(f"{'method':34s} {'ns/pair':>10s} {'ratio':>8s} {'max error / peak':>17s}")
    print(f"{'exact closed form (erf)':34s} {p['exact_ns']:10.1f} {1.0:8.1f} {'round-off':>17s}")
    print(f"{'Gauss-Legendre 16 pts, vectorised':34s} {p['gl_ns']:10.1f} {p['gl_ns'] / p['exact_ns']:8.1f} {p['gl_err']:17.1e}")
    print(f"{'scipy quad per pair (1e-12)':34s} {p['quad_ns']:10.0f} {p['quad_ns'] / p['exact_ns']:8.0f} {p['quad_err']:17.1e}")

    print("\n== 3. CG width: speed / accuracy (rows 128, isotropic, rigid floor) ==")
    print(f"{'w/d':>5s} {'err_cg':>10s} {'err_bulk':>10s} {'t_cg s':>8s}")
    for r in bench_widths(rows=64 if args.quick else 128):
        print(f"{r['width']:5.1f} {r['err_cg']:10.3e} {r['err_bulk']:10.3e} {r['t_cg']:8.2f}")

    print("\n== 4. full crossover study, isotropic, rigid floor ==")
    rows_list = [8, 16, 32, 64, 128] if args.quick else [8, 16, 32, 64, 128, 256]
    t = time.perf_counter()
    res = crossover.run(rows=rows_list, progress=False)
    dt = time.perf_counter() - t
    print(res.summary())
    print(f"wall {dt:.1f} s; target <= 120 s:", "met" if dt <= 120 else "NOT met")
    return 0


if __name__ == "__main__":
    with results.record("compare"):
        status = main()
    sys.exit(status)
