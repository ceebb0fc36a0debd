"""Crossover study: at what size does a spring network look like an elastic continuum?

For a list of lattice sizes (``rows``; the width follows at a fixed aspect ratio) the
study solves the network (:func:`micro.solve`) and its equivalent continuum slab
(:func:`micro.equivalent_slab`, solved by the semi-analytical :mod:`continuum.series`
or, optionally, the finite-element :func:`continuum.solve`), coarse-grains the network
and measures the distance between the two.

Norms (all relative, all in the continuum frame of :mod:`micro.equivalent`: floor at
the bottom-row centres, ``x`` from the loaded particle)
    ``err_floor``
        Weighted discrete L2 distance between the micro floor forces per unit length
        ``f_i / a_i`` (``a_i``: the floor length the contact stands for,
        :func:`micro.equivalent.floor_share`) and ``sigma_zz(x_i, 0)``:
        ``sqrt(sum a_i (f_i/a_i - s_i)**2 / sum a_i s_i**2)``.  No coarse-graining:
        the primary, parameter-free measure.
    ``err_cg``
        L2 distance on ``[-L/2, L/2]`` between the coarse-grained floor stress
        (:func:`compare.coarse_grain.floor_stress`, width ``w``) and the continuum floor
        stress smeared with the same 1D kernel (so the comparison has no ``O(w**2/h**2)``
        smoothing bias), relative to the latter's L2 norm.
    ``err_bulk``
        Frobenius L2 distance between the coarse-grained micro stress and the continuum
        stress (all three components) on a grid covering the lower half of the slab at
        least one kernel cutoff from the floor and the walls, relative to the
        continuum's norm there (NaN when that region is empty).  The continuum is not
        smeared here: the bias is ``(w**2/4) laplacian(sigma) / sigma ~ (w/h)**2``.

Fit: ``err = A (h/d)**p`` by least squares in log-log over the sizes with a finite
error; the size where an error falls below 10 %, 5 %, 1 % is ``(thr/A)**(1/p)`` and, for
reference, the smallest measured size at or below it.
"""

from __future__ import annotations

import csv
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from core import checks
from core.figures import save_figure

from . import coarse_grain as cg
from .kernels import kernel as make_kernel

DEFAULT_ROWS = (4, 8, 16, 32, 64, 128, 256)
THRESHOLDS = (0.10, 0.05, 0.01)
MEASURES = ("err_floor", "err_cg", "err_bulk")
ROW_SPACING = math.sqrt(3.0) / 2.0


@dataclass
class CrossoverResult:
    """Outcome of :func:`run`.

    Attributes
    ----------
    table : list of dict
        One row per size: ``rows, columns, n_particles, n_bonds, h`` (continuum height,
        in ``d``), ``L``, ``err_floor, err_cg, err_bulk``, ``t_micro, t_continuum,
        t_cg`` (seconds).
    fit : dict
        Per measure: ``{"exponent": p, "prefactor": A, "h_at": {0.1: h, ...},
        "measured_at": {0.1: h or None, ...}}`` (``h`` in particle diameters).
    params : dict
        The study's inputs.
    profiles : list of dict
        Per size: ``h``; ``x``, ``share`` (floor length per contact), ``micro`` (floor
        stress per unit length), ``continuum`` (at the same ``x``); ``x_cg``,
        ``micro_cg``, ``continuum_cg`` (the coarse-grained and equally smeared profiles).
    info : dict
        ``total_seconds`` and the solver used.
    """

    table: list
    fit: dict
    params: dict
    profiles: list = field(default_factory=list, repr=False)
    info: dict = field(default_factory=dict)

    def column(self, name) -> np.ndarray:
        return np.array([row[name] for row in self.table], dtype=float)

    def summary(self) -> str:
        """The table and the fits as text."""
        p = self.params
        lines = [
            f"crossover: K1={p['K1']:g} K2={p['K2']:g} floor={p['floor_label']} walls={p['walls']} "
            f"angle={p['angle']:g} kernel={p['kernel']} w={p['width']:g} aspect L/h={p['aspect']:g}"
            + (f" disorder={p['disorder']:g} cutoff={p['cutoff']} seed={p['seed']}" if "disorder" in p else ""),
            f"{'rows':>5} {'cols':>5} {'h/d':>8} {'err_floor':>10} {'err_cg':>10} {'err_bulk':>10} "
            f"{'t_micro':>8} {'t_cont':>7} {'t_cg':>6}",
        ]
        for r in self.table:
            lines.append(
                f"{r['rows']:5d} {r['columns']:5d} {r['h']:8.2f} {r['err_floor']:10.3e} {r['err_cg']:10.3e} "
                f"{r['err_bulk']:10.3e} {r['t_micro']:8.2f} {r['t_continuum']:7.3f} {r['t_cg']:6.2f}"
            )
        for m, f in self.fit.items():
            if f is None:
                lines.append(f"{m}: too few finite points to fit")
                continue
            at = ", ".join(f"{100 * t:g}%: h/d={f['h_at'][t]:.3g}" for t in THRESHOLDS)
            lines.append(f"{m}: err = {f['prefactor']:.3g} (h/d)^{f['exponent']:.3f};  below {at}")
        lines.append(f"total {self.info.get('total_seconds', float('nan')):.1f} s")
        return "\n".join(lines)

    def write_csv(self, path) -> str:
        keys = list(self.table[0])
        with open(path, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=keys)
            w.writeheader()
            w.writerows(self.table)
        return str(path)

    def plot(self, folder, stem="crossover") -> list:
        """Error versus ``h/d`` (log-log, fitted power laws, threshold lines) and the
        floor profiles of every size, as PNG and PDF in ``folder``; returns the paths."""
        return plot_error(self, folder, stem) + plot_profiles(self, folder, stem + "_profiles")


# ---------------------------------------------------------------------------- study
def lattice_size(rows, aspect):
    """``columns`` (odd, so the load sits on the centre line) for ``rows`` at
    ``L/h = aspect`` with ``h = (rows - 1) sqrt(3)/2`` and ``L = columns - 1``."""
    h = (rows - 1) * ROW_SPACING
    half = max(1, int(round(0.5 * aspect * h)))
    return 2 * half + 1


def _floor_label(floor):
    if isinstance(floor, str):
        return floor
    if isinstance(floor, tuple):
        return f"winkler(kn={floor[1]:g}, kt={floor[2]:g})"
    return getattr(floor, "describe", lambda: repr(floor))()


def run(rows=DEFAULT_ROWS, K1=1.0, K2=1.0, floor="rigid", walls="roller", width=1.0, kernel="gaussian",
        aspect=2.0, angle=90.0, bulk=True, continuum="series", out=None, progress=True, *,
        disorder=0.0, cutoff=None, seed=None, disorder_kind="uniform", layout="symmetric") -> CrossoverResult:
    """Run the crossover study (module docstring).

    Parameters
    ----------
    rows : sequence of int
        Lattice rows, each >= 3 (the height is ``(rows - 1) sqrt(3)/2`` diameters).
    K1, K2 : float
        Horizontal and oblique spring constants (> 0).
    floor : "rigid", "frictionless" or ("winkler", kn, kt)
        The floor under network and slab (a compliant floor: Winkler springs per unit
        length, with ``d = 1`` the same per particle).
    walls : {"roller", "clamped", "free"}
        Side walls; ``continuum="series"`` needs roller walls.
    width : float
        Coarse-graining width (RMS radius, diameters), > 0.
    kernel : {"gaussian", "lucy", "heaviside"}
    aspect : float
        ``L/h``, > 0.
    angle : float
        Load angle in degrees (90 = straight down), unit magnitude.
    bulk : bool
        Also measure the bulk field (``err_bulk``).
    continuum : {"series", "fe"}
        Continuum solver: the semi-analytical series (fast, roller walls) or FE.
    out : path, optional
        Folder: writes ``crossover.csv``, ``crossover.txt`` and the plots there.
    progress : bool
        Print one line per size to stderr.
    disorder, cutoff, seed, disorder_kind, layout
        The network of every size, as in :func:`micro.triangular_lattice` (default: the
        perfect lattice): a disordered network is compared with the continuum of its
        lattice's ``K1``, ``K2``.

    Returns
    -------
    CrossoverResult
    """
    import micro
    from continuum import PointForce, series
    from continuum.material import NearSingularMaterialWarning

    rows = [checks.integer("rows", r, low=3) for r in np.atleast_1d(np.asarray(rows)).tolist()]
    if not rows:
        raise ValueError("rows must list at least one size")
    K1 = checks.positive("K1", K1)
    K2 = checks.positive("K2", K2)
    aspect = checks.positive("aspect", aspect)
    checks.choice("walls", walls, ("roller", "clamped", "free"))
    checks.choice("continuum", continuum, ("series", "fe"))
    if continuum == "series" and walls != "roller":
        raise ValueError("continuum='series' needs walls='roller'; use continuum='fe' for other walls")
    ker = make_kernel(kernel, width)
    force = PointForce(1.0, angle)
    if out is not None:  # before the work: a folder that cannot be written is a ValueError
        checks.folder("out", out)
    t_start = time.perf_counter()
    table, profiles = [], []
    for r in sorted(rows):
        cols = lattice_size(r, aspect)
        t0 = time.perf_counter()
        net = micro.triangular_lattice(cols, r, K1=K1, K2=K2, disorder=disorder, cutoff=cutoff, seed=seed,
                                       disorder_kind=disorder_kind, layout=layout)
        sol = micro.solve(net, force=1.0, angle=angle, floor=floor, walls=walls)
        t1 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NearSingularMaterialWarning)
            slab = micro.equivalent_slab(net, floor=floor, walls=walls)
            if continuum == "series":
                floor_fn = lambda x: series.floor_stress(slab, force, x)  # noqa: E731
                stress_fn = lambda p: series.stress(slab, force, p)  # noqa: E731
            else:
                from continuum import solve as fe_solve

                fe = fe_solve(slab, force)
                floor_fn, stress_fn = fe.floor_stress, fe.stress
        x, s_micro = micro.equivalent.floor_stress(sol)
        share = micro.equivalent.floor_share(net, x)
        inside = share > 0
        s_cont = floor_fn(x[inside])
        t2 = time.perf_counter()
        err_floor = _rel_l2(s_micro[inside], s_cont, share[inside])
        err_cg, (xg, t_micro_cg, t_cont_cg) = _floor_cg_error(sol, slab, floor_fn, ker)
        err_bulk = _bulk_error(sol, slab, stress_fn, ker) if bulk else float("nan")
        t3 = time.perf_counter()
        row = dict(rows=r, columns=cols, n_particles=int(net.positions.shape[0]), n_bonds=int(net.bonds.shape[0]),
                   h=float(slab.height), L=float(slab.width), err_floor=err_floor, err_cg=err_cg,
                   err_bulk=err_bulk, t_micro=t1 - t0, t_continuum=t2 - t1, t_cg=t3 - t2)
        table.append(row)
        profiles.append(dict(h=float(slab.height), x=x[inside], share=share[inside], micro=s_micro[inside],
                             continuum=s_cont,
                             x_cg=xg, micro_cg=t_micro_cg, continuum_cg=t_cont_cg))
        if progress:
            print(f"crossover rows={r:4d} cols={cols:4d} h/d={slab.height:7.2f} err_floor={err_floor:.3e} "
                  f"err_cg={err_cg:.3e} err_bulk={err_bulk:.3e} ({t3 - t0:.2f} s)", file=sys.stderr, flush=True)
    fit = {m: fit_power_law([t["h"] for t in table], [t[m] for t in table]) for m in MEASURES}
    params = dict(rows=sorted(rows), K1=K1, K2=K2, floor=floor, floor_label=_floor_label(floor), walls=walls,
                  width=float(width), kernel=ker.name, aspect=aspect, angle=float(angle), continuum=continuum)
    if disorder or cutoff is not None:
        params.update(disorder=float(disorder), cutoff=cutoff, seed=seed, disorder_kind=disorder_kind)
    result = CrossoverResult(table, fit, params, profiles,
                             info=dict(total_seconds=time.perf_counter() - t_start, continuum=continuum))
    if out is not None:
        result.write_csv(os.path.join(out, "crossover.csv"))
        with open(os.path.join(out, "crossover.txt"), "w") as fh:
            fh.write(result.summary() + "\n")
        result.plot(out)
    return result


#: The anisotropies and floors of the standard study matrix (K2 = 1; the compliant
#: floor: Winkler springs kn = kt = 0.5 per unit length, i.e. per bottom particle).
MATRIX_K1 = (1.0, 0.1, 0.01)
MATRIX_FLOORS = ("rigid", ("winkler", 0.5, 0.5))


def run_matrix(rows=DEFAULT_ROWS, K1s=MATRIX_K1, floors=MATRIX_FLOORS, width=1.0, kernel="gaussian",
               aspect=2.0, bulk=True, out=None, progress=True) -> dict:
    """:func:`run` for every anisotropy ``K1/K2`` (``K2 = 1``) and floor.

    Returns ``{(K1, floor_label): CrossoverResult}``; with ``out``, each case goes to
    its own subfolder and ``matrix.txt`` / ``matrix.png`` / ``matrix.pdf`` compare them.
    """
    results = {}
    for K1 in K1s:
        for floor in floors:
            sub = None
            if out is not None:
                sub = os.path.join(out, f"K1_{K1:g}_{_floor_label(floor).replace(' ', '').replace(',', '_')}")
            res = run(rows=rows, K1=K1, K2=1.0, floor=floor, width=width, kernel=kernel, aspect=aspect, bulk=bulk,
                      out=sub, progress=progress)
            results[(K1, _floor_label(floor))] = res
    if out is not None:
        with open(os.path.join(out, "matrix.txt"), "w") as fh:
            fh.write(matrix_summary(results) + "\n")
        plot_matrix(results, out)
    return results


def matrix_summary(results) -> str:
    """One line per case: fitted exponent and the sizes for 10/5/1 % (floor measure)."""
    lines = [f"{'K1/K2':>6} {'floor':>28} {'exponent':>9} {'h(10%)':>8} {'h(5%)':>8} {'h(1%)':>8}  err_floor by h/d"]
    for (K1, fl), res in results.items():
        f = res.fit["err_floor"]
        errs = " ".join(f"{r['h']:.0f}:{r['err_floor']:.2g}" for r in res.table)
        if f is None:
            lines.append(f"{K1:6g} {fl:>28} {'-':>9}  {errs}")
            continue
        lines.append(f"{K1:6g} {fl:>28} {f['exponent']:9.3f} {f['h_at'][0.1]:8.3g} {f['h_at'][0.05]:8.3g} "
                     f"{f['h_at'][0.01]:8.3g}  {errs}")
    return "\n".join(lines)


def plot_matrix(results, folder, stem="matrix", measure="err_floor") -> list:
    """Error versus ``h/d`` for every case of :func:`run_matrix` on one log-log plot."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 5.0))
    ax = fig.add_subplot()
    for i, ((K1, fl), res) in enumerate(results.items()):
        h, e = res.column("h"), res.column(measure)
        ok = np.isfinite(e)
        mk = "o" if "rigid" in fl else "s"
        f = res.fit.get(measure)
        lab = f"K1/K2={K1:g}, {fl}" + (f": ~(h/d)^{f['exponent']:.2f}" if f else "")
        ax.loglog(h[ok], e[ok], mk + "-", color=f"C{i}", lw=0.8, ms=4, label=lab)
    for t in THRESHOLDS:
        ax.axhline(t, color="0.6", lw=0.8, ls=":")
    first = next(iter(results.values()))
    ax.set_xlabel("slab height h/d")
    ax.set_ylabel(f"relative L2 distance ({measure})")
    ax.set_title(f"Micro vs continuum by anisotropy and floor ({first.params['kernel']} "
                 f"w={first.params['width']:g}d, L/h={first.params['aspect']:g})", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, folder, stem)


def _rel_l2(a, b, weights=None):
    w = np.ones_like(b) if weights is None else weights
    den = np.sum(w * b**2)
    return float(np.sqrt(np.sum(w * (a - b) ** 2) / den)) if den > 0 else float("nan")


def _floor_cg_error(sol, slab, floor_fn, ker):
    """Coarse-grained micro floor stress against the equally smeared continuum one."""
    L = slab.width
    n = int(math.ceil(4 * L / ker.width)) + 1
    xg = np.linspace(-L / 2, L / 2, n)
    micro_cg = cg.floor_stress(sol, xg, kernel=ker)
    # the continuum smeared with the same 1D kernel: Gauss-Legendre on panels of w/2
    npan = int(math.ceil(2 * L / ker.width))
    g, wg = np.polynomial.legendre.leggauss(8)
    edges = np.linspace(-L / 2, L / 2, npan + 1)
    half = 0.5 * np.diff(edges)
    xq = (0.5 * (edges[:-1] + edges[1:])[:, None] + half[:, None] * g[None, :]).ravel()
    wq = (half[:, None] * wg[None, :]).ravel()
    cont_cg = cg.traction(xg, xq, floor_fn(xq) * wq, kernel=ker)
    return _rel_l2(micro_cg, cont_cg), (xg, micro_cg, cont_cg)


def _bulk_error(sol, slab, stress_fn, ker, n=(41, 17)):
    """CG micro stress vs continuum stress on the lower half of the slab, at least a
    cutoff from the floor and walls (micro frame: continuum z + the floor offset)."""
    L, h = slab.width, slab.height
    c = ker.cutoff
    z0 = float(np.min(sol.network.positions[:, 1]))  # bottom-row centres = continuum floor
    if L / 2 - c <= 0 or h / 2 <= c:
        return float("nan")
    x = np.linspace(-L / 2 + c, L / 2 - c, n[0])
    zc = np.linspace(c, h / 2, n[1])
    X, Z = np.meshgrid(x, zc)
    pts = np.column_stack([X.ravel(), Z.ravel()])
    micro_s = cg.coarse_grain_grid(sol, x, zc + z0, kernel=ker).reshape(-1, 3)
    cont = stress_fn(pts)
    # Frobenius: the shear counts twice in the tensor
    w = np.array([1.0, 1.0, 2.0])
    return float(np.sqrt(np.sum(w * (micro_s - cont) ** 2) / np.sum(w * cont**2)))


def fit_power_law(h, err, thresholds=THRESHOLDS):
    """Least-squares ``err = A h**p`` in log-log over the finite, positive errors.

    Returns ``None`` with fewer than two points, else a dict with ``exponent``,
    ``prefactor``, ``h_at`` (threshold -> size from the fit, ``inf`` if the fitted error
    does not decrease) and ``measured_at`` (threshold -> the smallest measured ``h`` with
    error at or below it, or None)."""
    h = np.asarray(h, dtype=float)
    err = np.asarray(err, dtype=float)
    ok = np.isfinite(err) & (err > 0) & np.isfinite(h) & (h > 0)
    if ok.sum() < 2:
        return None
    p, logA = np.polyfit(np.log(h[ok]), np.log(err[ok]), 1)
    A = math.exp(logA)
    h_at = {t: (float((t / A) ** (1.0 / p)) if p < 0 else math.inf) for t in thresholds}
    measured = {}
    for t in thresholds:
        below = h[ok][err[ok] <= t]
        measured[t] = float(below.min()) if below.size else None
    return dict(exponent=float(p), prefactor=A, h_at=h_at, measured_at=measured, n_points=int(ok.sum()))


# ---------------------------------------------------------------------------- plots
def _title(res):
    p = res.params
    return (f"K1={p['K1']:g}, K2={p['K2']:g}, floor {p['floor_label']}, walls {p['walls']}, "
            f"angle {p['angle']:g}°, {p['kernel']} w={p['width']:g}d"
            + (f", disorder {p['disorder']:g} (seed {p['seed']})" if "disorder" in p else ""))


def _save(fig, folder, stem):
    return save_figure(fig, folder, stem)


def plot_error(res: CrossoverResult, folder, stem="crossover") -> list:
    """Log-log error versus ``h/d`` with fitted power laws and the 10/5/1 % lines."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 5.0))
    ax = fig.add_subplot()
    h = res.column("h")
    labels = {"err_floor": "floor forces per length (no CG)", "err_cg": "CG floor stress",
              "err_bulk": "CG bulk stress (lower half)"}
    for m, mk in zip(MEASURES, ("o", "s", "^")):
        e = res.column(m)
        ok = np.isfinite(e)
        if not ok.any():
            continue
        f = res.fit.get(m)
        lab = labels[m] + (f"  ~ (h/d)^{f['exponent']:.2f}" if f else "")
        line, = ax.loglog(h[ok], e[ok], mk, label=lab)
        if f:
            hh = np.geomspace(h.min() * 0.8, h.max() * 1.25, 50)
            ax.loglog(hh, f["prefactor"] * hh ** f["exponent"], "-", color=line.get_color(), lw=1)
    for t in THRESHOLDS:
        ax.axhline(t, color="0.6", lw=0.8, ls=":")
        ax.text(h.min() * 0.82, t * 1.05, f"{100 * t:g}%", color="0.4", fontsize=8)
    ax.set_xlabel("slab height h/d")
    ax.set_ylabel("relative L2 distance micro vs continuum")
    ax.set_title("Crossover to elasticity: " + _title(res), fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, folder, stem)


def plot_profiles(res: CrossoverResult, folder, stem="crossover_profiles") -> list:
    """``-h sigma_zz`` at the floor versus ``x/h`` for every size: micro points (at most
    ~60 per size) and the continuum curve, showing the approach to the elastic profile."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 5.0))
    ax = fig.add_subplot()
    cmap = __import__("matplotlib").colormaps["viridis"]
    n = len(res.profiles)
    for i, pr in enumerate(res.profiles):
        col = cmap(i / max(1, n - 1))
        h = pr["h"]
        order = np.argsort(pr["x"])
        every = order[:: max(1, len(order) // 60)]  # at most ~60 points per size stay readable
        ax.plot(pr["x"][every] / h, -h * pr["micro"][every], "o", ms=2.5, color=col, label=f"micro h/d={h:.0f}")
        ax.plot(pr["x"][order] / h, -h * pr["continuum"][order], "-", lw=1, color=col)
    ax.set_xlim(-1.0, 1.0)
    ax.set_xlabel("x / h")
    ax.set_ylabel(r"$-h\,\sigma_{zz}$ at the floor (unit force)")
    ax.set_title("Floor profiles, micro (points) vs continuum (lines): " + _title(res), fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, folder, stem)
