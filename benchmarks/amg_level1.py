"""Where AmgFactor's time goes, level by level, and whether a cheaper smoothing of the coarse
levels or a cheaper set-up pays: disordered networks at 10^5 and 10^6 particles.

The case of ``benchmarks/amg_spectrum.py`` (the paper's network, disorder 0.02, cutoff
1.02, seed 6, rigid floor, roller walls, unit force; the node-blocked matrix of
``micro.solve(solver="amg")``, rtol 1e-10).  Each size runs in a fresh process; in it:

1. the set-up step by step (the steps of :func:`core.vcycle.smoothed_aggregation`, timed
   one by one, then the cycle's own preparation: sorting, diagonal blocks, block inverses,
   and the soft modes), with the Galerkin product in the two association orders
   ``(R A) P`` (the library's) and ``R (A P)``;
2. the CPU time of one V-cycle per level and operation (sweeps, residual, transfers), the
   mean over ``--cycles`` cycles;
3. conjugate gradients with the library's cycle, with its previous sweeps (``gs-previous``:
   the forward sweep and a second pass for the upper triangle's part of the residual, the
   backward sweep over whole rows; before the sweeps read the lower triangle only), and
   with cycle variants that change the
   smoothing on the coarse levels (level >= 1) only, every variant symmetric (checked:
   ``|u.(V v) - v.(V u)|`` relative to ``|u| |V v|`` printed), all on the same hierarchy
   and deflation, side by side in one process:

   - ``gs``: the library's cycle (forward block Gauss-Seidel before the coarse correction,
     backward after);
   - ``jacobi``: damped block Jacobi before and after (``omega = 4/3 / rho(D^-1 A)``, by a
     seeded power iteration): the same two passes over the level matrix, no recursion
     between rows;
   - ``additive``: no pass over the level matrix at all, ``x = omega D^-1 b + P V(R b)``
     (``omega = 1 / rho``: the smoother added to the coarse correction, symmetric positive
     definite);
   - ``none``: no smoothing on the coarse levels, ``x = P V(R b)``;
   - ``gs32``: the library's cycle with the coarse levels' matrices, block inverses and
     transfers stored in float32 (the arithmetic float64): half their memory traffic; a
     symmetric cycle still (of the rounded matrices), but no longer pyamg's to round-off.

    OMP_NUM_THREADS=1 PYTHONPATH=. python benchmarks/amg_level1.py [--sizes 1e5 1e6] [--cycles 10]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import resource
import subprocess
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]


def _load(name):
    spec = importlib.util.spec_from_file_location(name, os.path.join(_HERE, name + ".py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


results = _load("_results")

import numpy as np

VARIANTS = ("gs-previous", "gs", "jacobi", "additive", "none", "gs32")


def _previous_sweeps():
    """The sweeps of core.vcycle before they read the lower triangle only (commit e179993):
    the forward sweep and, in a second pass, the strict upper triangle's part of the
    residual; the backward sweep over whole rows.  The same mathematics to round-off."""
    import numba

    from core import vcycle

    _njit = numba.njit(nogil=True)  # closures: not cached

    @_njit
    def _old_forward2(ip, ix, dp, d, dinv, b, x, r):
        """One forward sweep from ``x = 0`` (into ``x``) and ``r = b - (L + D) x``: 2 x 2 blocks."""
        for i in range(len(ip) - 1):
            s0, s1 = b[2 * i], b[2 * i + 1]
            for k in range(ip[i], dp[i]):  # the lower triangle: x is still 0 beyond i
                t0, t1 = vcycle._b22(d, k, x, 2 * ix[k])
                s0 -= t0
                s1 -= t1
            x0 = dinv[i, 0, 0] * s0 + dinv[i, 0, 1] * s1
            x1 = dinv[i, 1, 0] * s0 + dinv[i, 1, 1] * s1
            x[2 * i], x[2 * i + 1] = x0, x1
            k = dp[i]
            r[2 * i] = s0 - (d[k, 0, 0] * x0 + d[k, 0, 1] * x1)
            r[2 * i + 1] = s1 - (d[k, 1, 0] * x0 + d[k, 1, 1] * x1)

    @_njit
    def _old_forward3(ip, ix, dp, d, dinv, b, x, r):
        """:func:`_old_forward2` for 3 x 3 blocks."""
        for i in range(len(ip) - 1):
            s0, s1, s2 = b[3 * i], b[3 * i + 1], b[3 * i + 2]
            for k in range(ip[i], dp[i]):
                t0, t1, t2 = vcycle._b33(d, k, x, 3 * ix[k])
                s0 -= t0
                s1 -= t1
                s2 -= t2
            x0 = dinv[i, 0, 0] * s0 + dinv[i, 0, 1] * s1 + dinv[i, 0, 2] * s2
            x1 = dinv[i, 1, 0] * s0 + dinv[i, 1, 1] * s1 + dinv[i, 1, 2] * s2
            x2 = dinv[i, 2, 0] * s0 + dinv[i, 2, 1] * s1 + dinv[i, 2, 2] * s2
            x[3 * i], x[3 * i + 1], x[3 * i + 2] = x0, x1, x2
            t0, t1, t2 = vcycle._b33(d, dp[i], x, 3 * i)
            r[3 * i], r[3 * i + 1], r[3 * i + 2] = s0 - t0, s1 - t1, s2 - t2

    @_njit
    def _old_upper2(ip, ix, dp, d, x, r):
        """``r -= U x``, ``U`` the strict upper block triangle: 2 x 2 blocks."""
        for i in range(len(ip) - 1):
            s0 = s1 = 0.0
            for k in range(dp[i] + 1, ip[i + 1]):
                t0, t1 = vcycle._b22(d, k, x, 2 * ix[k])
                s0 += t0
                s1 += t1
            r[2 * i] -= s0
            r[2 * i + 1] -= s1

    @_njit
    def _old_upper3(ip, ix, dp, d, x, r):
        """:func:`_old_upper2` for 3 x 3 blocks."""
        for i in range(len(ip) - 1):
            s0 = s1 = s2 = 0.0
            for k in range(dp[i] + 1, ip[i + 1]):
                t0, t1, t2 = vcycle._b33(d, k, x, 3 * ix[k])
                s0 += t0
                s1 += t1
                s2 += t2
            r[3 * i] -= s0
            r[3 * i + 1] -= s1
            r[3 * i + 2] -= s2

    @_njit
    def _old_backward2(ip, ix, dp, d, dinv, b, x):
        """One backward block Gauss-Seidel sweep on ``A x = b``, in place: 2 x 2 blocks."""
        for i in range(len(ip) - 2, -1, -1):
            s0, s1 = b[2 * i], b[2 * i + 1]
            for k in range(ip[i], dp[i]):  # the row but its diagonal block, in two loops: no
                t0, t1 = vcycle._b22(d, k, x, 2 * ix[k])  # test per block
                s0 -= t0
                s1 -= t1
            for k in range(dp[i] + 1, ip[i + 1]):
                t0, t1 = vcycle._b22(d, k, x, 2 * ix[k])
                s0 -= t0
                s1 -= t1
            x[2 * i] = dinv[i, 0, 0] * s0 + dinv[i, 0, 1] * s1
            x[2 * i + 1] = dinv[i, 1, 0] * s0 + dinv[i, 1, 1] * s1

    @_njit
    def _old_backward3(ip, ix, dp, d, dinv, b, x):
        """:func:`_old_backward2` for 3 x 3 blocks."""
        for i in range(len(ip) - 2, -1, -1):
            s0, s1, s2 = b[3 * i], b[3 * i + 1], b[3 * i + 2]
            for k in range(ip[i], dp[i]):
                t0, t1, t2 = vcycle._b33(d, k, x, 3 * ix[k])
                s0 -= t0
                s1 -= t1
                s2 -= t2
            for k in range(dp[i] + 1, ip[i + 1]):
                t0, t1, t2 = vcycle._b33(d, k, x, 3 * ix[k])
                s0 -= t0
                s1 -= t1
                s2 -= t2
            x[3 * i] = dinv[i, 0, 0] * s0 + dinv[i, 0, 1] * s1 + dinv[i, 0, 2] * s2
            x[3 * i + 1] = dinv[i, 1, 0] * s0 + dinv[i, 1, 1] * s1 + dinv[i, 1, 2] * s2
            x[3 * i + 2] = dinv[i, 2, 0] * s0 + dinv[i, 2, 1] * s1 + dinv[i, 2, 2] * s2


    return {2: (_old_forward2, _old_upper2, _old_backward2), 3: (_old_forward3, _old_upper3, _old_backward3)}


class _Clock:
    """CPU and wall seconds of named steps."""

    def __init__(self):
        self.cpu, self.wall = {}, {}

    def __call__(self, name, fn, *args):
        c, w = time.process_time(), time.perf_counter()
        out = fn(*args)
        self.cpu[name] = self.cpu.get(name, 0.0) + time.process_time() - c
        self.wall[name] = self.wall.get(name, 0.0) + time.perf_counter() - w
        return out


def _product(A, T):
    return A @ T


def _difference(T, AT):
    from core import vcycle

    return vcycle._bsr(T - AT, sort=False)


def _galerkin(R, A, P):
    from core import vcycle

    return vcycle._bsr(R @ A @ P, sort=False)


def _matvec(kern, ip, ix, data):
    return lambda x, y: kern(ip, ix, data, x, y, False)


def _timed_setup(K, B, clock):
    """The loop of core.vcycle.smoothed_aggregation, every step timed (the same calls)."""
    import scipy.sparse as sp
    from pyamg.aggregation.aggregate import standard_aggregation
    from pyamg.aggregation.tentative import fit_candidates
    from pyamg.strength import symmetric_strength_of_connection
    from pyamg.util.utils import get_diagonal, scale_rows

    from core import vcycle
    from core.linsolve import AmgFactor

    A, levels, rap_orders = K, [], {}
    while len(levels) + 1 < AmgFactor.MAX_LEVELS and A.shape[0] // A.blocksize[0] > AmgFactor.MAX_COARSE:
        lv = len(levels)
        C = clock(f"L{lv} strength", symmetric_strength_of_connection, A, 0.0)
        aggregates, _ = clock(f"L{lv} aggregation", standard_aggregation, C)
        del C
        T, Bc = clock(f"L{lv} fit candidates", fit_candidates, aggregates, B)
        dinv = get_diagonal(A, inv=True)
        AT = clock(f"L{lv} A T", _product, A, T)
        AT = AT if AT.format == "bsr" and AT.blocksize == T.blocksize else sp.bsr_matrix(AT, blocksize=T.blocksize)
        rho = clock(f"L{lv} spectral radius", vcycle.spectral_radius, A, dinv)
        scale_rows(AT, (4.0 / 3.0 / rho) * dinv, copy=False)
        P = clock(f"L{lv} P = T - A T", _difference, T, AT)
        del AT, T
        R = P.T
        Ac = clock(f"L{lv} RAP (R A) P", _galerkin, R, A, P)
        c, w = time.process_time(), time.perf_counter()
        alt = vcycle._bsr(R @ (A @ P), sort=False)
        rap_orders[lv] = {"(RA)P": clock.cpu[f"L{lv} RAP (R A) P"], "R(AP)": time.process_time() - c,
                          "R(AP) wall": time.perf_counter() - w,
                          "same": bool(abs(alt - Ac).max() <= 1e-12 * abs(Ac).max())}
        del alt
        levels.append((A, P, R))
        A, B = Ac, Bc
    return levels, A, rap_orders


def _block_inverse_apply(dinv, b):
    bs = dinv.shape[1]
    return np.einsum("kij,kj->ki", dinv, b.reshape(-1, bs)).ravel()


def _block_radius(L, mv, steps=15, seed=0):
    """rho(D^-1 A) on one level by a seeded power iteration (block diagonal D)."""
    x = np.random.default_rng(seed).standard_normal(L.n)
    y = np.empty(L.n)
    lam = 0.0
    for _ in range(steps):
        x /= np.linalg.norm(x)
        mv(x, y)
        z = _block_inverse_apply(L.dinv, y)
        lam = float(np.linalg.norm(z))
        x = z
    return lam


def _variant_cycle(ml, mode):
    from core import vcycle

    class Variant(vcycle.VCycle):
        def __init__(self, ml):
            super().__init__(ml)
            self.mode = mode
            self._mv, self._omega = [], []
            for L in self._levels:
                bs = L.dinv.shape[1]
                ip, ix, _, data = L.args
                kern = vcycle._MATVEC[(bs, bs)]
                mv = _matvec(kern, ip, ix, data)
                self._mv.append(mv)
                self._omega.append(_block_radius(L, mv) if mode in ("jacobi", "additive") else 1.0)
            if mode == "gs-previous":
                self._previous = _previous_sweeps()
            if mode == "gs32":  # the coarse levels' matrices and block inverses stored in float32
                for L in self._levels[1:]:
                    ip, ix, dp, data = L.args
                    L.args = (ip, ix, dp, data.astype(np.float32))
                    # symmetrised before rounding: pinv's blocks are symmetric to round-off only,
                    # and their rounding would make the cycle unsymmetric at 1e-8
                    L.dinv = (0.5 * (L.dinv + L.dinv.transpose(0, 2, 1))).astype(np.float32)
                    for op in (L.P, L.R):
                        op._args = (*op._args[:2], op._args[2].astype(np.float32))

        def _coarse_solve(self, k, bc):
            if k + 1 == len(self._levels):
                return np.ravel(self._ml.coarse_solver(self._coarse, bc))
            return self._cycle(k + 1, bc)

        def _cycle(self, k, b):
            if self.mode == "gs-previous":
                L = self._levels[k]
                forward, upper, backward = self._previous[L.dinv.shape[1]]
                x, r = np.zeros(L.n), np.empty(L.n)
                forward(*L.args, L.dinv, b, x, r)
                upper(*L.args, x, r)
                L.P.matvec(self._coarse_solve(k, L.R.matvec(r)), out=x, accumulate=True)
                backward(*L.args, L.dinv, b, x)
                return x
            if k == 0 or self.mode in ("gs", "gs32"):
                return super()._cycle(k, b)
            L, mv, rho = self._levels[k], self._mv[k], self._omega[k]
            if self.mode == "none":
                return L.P.matvec(self._coarse_solve(k, L.R.matvec(b)))
            if self.mode == "additive":
                x = _block_inverse_apply(L.dinv, b) / rho
                L.P.matvec(self._coarse_solve(k, L.R.matvec(b)), out=x, accumulate=True)
                return x
            w = 4.0 / 3.0 / rho  # jacobi: damped block Jacobi before and after
            x = w * _block_inverse_apply(L.dinv, b)
            r = np.empty(L.n)
            mv(x, r)
            r = b - r
            L.P.matvec(self._coarse_solve(k, L.R.matvec(r)), out=x, accumulate=True)
            mv(x, r)
            x += w * _block_inverse_apply(L.dinv, b - r)
            return x

    return Variant(ml)


def _cycle_profile(V, b, cycles):
    """CPU seconds per cycle of each level's operations (the library's cycle, replayed)."""
    out = {}

    def tick(key, t0):
        out[key] = out.get(key, 0.0) + (time.process_time() - t0) / cycles

    def run(k, b):
        L = V._levels[k]
        t = time.process_time()
        x = np.zeros(L.n)
        r = np.empty(L.n)
        L.forward(*L.args, L.dinv, b, x, r)
        tick(f"L{k} forward sweep + residual", t)
        t = time.process_time()
        bc = L.R.matvec(r)
        tick(f"L{k} restriction", t)
        if k + 1 == len(V._levels):
            t = time.process_time()
            xc = np.ravel(V._ml.coarse_solver(V._coarse, bc))
            tick(f"L{k + 1} coarse solve", t)
        else:
            xc = run(k + 1, bc)
        t = time.process_time()
        L.P.matvec(xc, out=x, accumulate=True)
        tick(f"L{k} prolongation", t)
        t = time.process_time()
        L.backward(*L.args, L.dinv, b, x, r)
        tick(f"L{k} backward sweep", t)
        return x

    V @ b  # the kernels compiled (or loaded from numba's cache) first
    for _ in range(cycles):
        y = run(0, b)
    assert np.allclose(y, V @ b, rtol=0, atol=1e-12 * np.abs(y).max())
    return out


def one(n, seed, cycles):
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from core import vcycle
    from core.linsolve import AmgFactor, _Balancing, soft_modes

    spectrum = _load("amg_spectrum")
    # the kernels compiled (or loaded from numba's cache) before anything is timed
    _, K, b, B = spectrum._system(2000, "disordered", seed)
    _timed_setup(K.copy(), B, _Clock())
    AmgFactor(K, near_null=B, blocksize=2).solve(b)
    particles, K, b, B = spectrum._system(n, "disordered", seed)
    rec = {"n": particles}
    # 1. the set-up, step by step, then the library's in one call (the reference total)
    clock = _Clock()
    levels, coarse, rec["rap"] = _timed_setup(K.copy(), B, clock)
    del levels, coarse
    c, w = time.process_time(), time.perf_counter()
    F = AmgFactor(K.copy(), near_null=B, rtol=1e-10, blocksize=2)
    rec["setup total"] = (time.process_time() - c, time.perf_counter() - w)
    # the cycle's preparation and the soft modes, alone (both inside the total above)
    for k, lv in enumerate(F._ml.levels[:-1]):
        A = sp.bsr_matrix(lv.A.copy(), blocksize=lv.A.blocksize)
        A.has_sorted_indices = False
        clock(f"L{k} sort_indices (cycle)", A.sort_indices)
        from pyamg.util.utils import get_block_diag

        clock(f"L{k} block inverses (cycle)", get_block_diag, A, A.blocksize[0], True)
    A0 = F._ml.levels[0].A
    clock("soft modes", soft_modes, A0, 2)
    rec["setup steps"] = {k: (clock.cpu[k], clock.wall[k]) for k in clock.cpu}
    rec["shape"] = [[int(lv.A.shape[0] // lv.A.blocksize[0]), int(lv.A.blocksize[0]),
                     round(lv.A.nnz / lv.A.blocksize[0] / lv.A.shape[0], 2)] for lv in F._ml.levels]
    # 2. one cycle per level
    rec["cycle"] = _cycle_profile(vcycle.VCycle(F._ml), b, cycles)
    # 3. CG on cycle variants, side by side
    rng = np.random.default_rng(1)
    u, v = rng.standard_normal((2, K.shape[0]))
    rec["cg"] = {}
    for mode in VARIANTS:
        c0 = time.process_time()
        V = _variant_cycle(F._ml, mode)
        V @ v  # compiled first (the previous sweeps are not cached)
        prep = time.process_time() - c0
        Vv = V @ v
        sym = abs(u @ Vv - v @ (V @ u)) / (np.linalg.norm(u) * np.linalg.norm(Vv))
        F._M = (spla.LinearOperator(A0.shape, matvec=_Balancing(A0, F.soft_modes, V), dtype=np.float64)
                if F.n_soft_modes else V)
        F.iterations = []
        c, w = time.process_time(), time.perf_counter()
        try:
            x = F.solve(b)
            its, true = int(F.iterations[0]), float(np.linalg.norm(b - K @ x) / np.linalg.norm(b))
        except Exception as e:  # noqa: BLE001 - a variant that fails is a result
            its, true = -1, repr(e)[:80]
        rec["cg"][mode] = {"cpu": time.process_time() - c, "wall": time.perf_counter() - w, "its": its,
                           "true": true, "symmetry": float(sym), "prep cpu": prep}
        del V
    rec["rss"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    print(json.dumps(rec), flush=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=float, nargs="+", default=[1e5, 1e6])
    p.add_argument("--seed", type=int, default=6)
    p.add_argument("--cycles", type=int, default=10)
    p.add_argument("--one", type=float, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.one:
        return one(int(args.one), args.seed, args.cycles)
    with results.record("amg_level1", sys.argv[1:] if argv is None else argv):
        _table(args)


def _table(args):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.dirname(_HERE), os.environ.get("PYTHONPATH", "")]))
    print(f"disordered network (disorder 0.02, cutoff 1.02, seed {args.seed}), rigid floor, roller walls, "
          f"unit force; AmgFactor rtol 1e-10; OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")
    for n in args.sizes:
        out = subprocess.run([sys.executable, os.path.abspath(__file__), "--one", str(n), "--seed", str(args.seed),
                              "--cycles", str(args.cycles)], capture_output=True, text=True, env=env, check=False)
        lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
        if not lines:
            print(f"N={n:.0e}: failed\n{out.stderr[-2000:]}")
            continue
        r = json.loads(lines[-1])
        print(f"\nN = {r['n']}  levels (block rows, block size, blocks per row): "
              + "  ".join(f"{a}x{s} ({d})" for a, s, d in r["shape"]) + f"   peak {r['rss']:.2f} GB")
        c, w = r["setup total"]
        print(f"set-up: total (AmgFactor) CPU {c:.2f} s, wall {w:.2f} s; its steps (CPU s / wall s):")
        for k, (c, w) in r["setup steps"].items():
            print(f"    {k:32s} {c:7.3f} {w:7.3f}")
        for lv, d in r["rap"].items():
            print(f"    Galerkin product, level {lv}: (R A) P {d['(RA)P']:.3f} s CPU, R (A P) {d['R(AP)']:.3f} s "
                  f"CPU ({d['R(AP) wall']:.3f} wall), equal: {d['same']}")
        tot = sum(r["cycle"].values())
        print(f"one V-cycle: {1e3 * tot:.1f} ms CPU; per level and operation (ms, share):")
        for k, s in r["cycle"].items():
            print(f"    {k:32s} {1e3 * s:8.1f} {100 * s / tot:5.1f} %")
        print("CG with coarse-level (>= 1) smoothing variants, same hierarchy and deflation:")
        print("    variant      its   CPU s  wall s  CPU/prev  true residual  symmetry")
        base = r["cg"]["gs-previous"]["cpu"]
        for mode, d in r["cg"].items():
            true = f"{d['true']:.1e}" if isinstance(d["true"], float) else d["true"]
            print(f"    {mode:11s} {d['its']:5d} {d['cpu']:7.2f} {d['wall']:7.2f} {d['cpu'] / base:7.2f}  {true:>13s}"
                  f"  {d['symmetry']:.1e}")


if __name__ == "__main__":
    main()
