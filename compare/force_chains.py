"""How much of the load do the strong forces carry?  Slice by slice through the depth.

The seed (Fig. "forcechainspercent") cuts a packing by horizontal lines and finds that
the forces larger than the mean carry about 80 % of the applied vertical force.  Here:
for a cut at height ``z`` the bonds crossing it (one end below, one above) transmit the
vertical force ``sum T n_z`` (``T`` tension positive, ``n`` the unit vector from the lower
to the upper particle: a compressed bond pushes the lower particle down).  The fraction
carried by the strong bonds is

    ``strong(z) = sum_{crossing, |T| > mean} T n_z / F_z``

with ``F_z`` the total vertical external force above the cut, and ``total(z)`` the same
sum over all crossing bonds (1 when no wall carries vertical force).  ``mean`` is the
mean ``|T|`` over all force-carrying bonds of the network (``"global"``, the seed's
choice) or over the bonds crossing that cut (``"slice"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core import checks
from core import figures as fs
from core.figures import save_figure


@dataclass(frozen=True)
class ForceFraction:
    """Per cut: ``z`` (height of the cut, diameters), ``depth`` (below the top-row
    centres), ``total`` and ``strong`` fractions of the vertical load above the cut,
    ``n_crossing`` and ``n_strong`` bonds."""

    z: np.ndarray
    depth: np.ndarray
    total: np.ndarray
    strong: np.ndarray
    n_crossing: np.ndarray
    n_strong: np.ndarray
    label: str = ""

    def mean_strong(self, skip_top=1):
        """Average strong fraction over the cuts (without the ``skip_top`` topmost)."""
        s = self.strong[:-skip_top] if skip_top else self.strong
        return float(np.mean(s)) if s.size else float("nan")


def strong_force_fraction(sol, mean="global", cuts=None, label="") -> ForceFraction:
    """Fraction of the vertical load carried by forces larger than the mean, per cut.

    Parameters
    ----------
    sol : micro solution (``network``, ``bond_forces``, ``external_forces``)
    mean : {"global", "slice"}
    cuts : array of heights, optional
        Default: midway between consecutive particle rows (for lattices; the mean row
        heights for disordered ones).
    """
    checks.choice("mean", mean, ("global", "slice"))
    net = sol.network
    T = np.asarray(getattr(sol, "bond_forces", None) if sol is not None else None, dtype=float)
    if T.ndim != 1 or T.shape[0] != net.bonds.shape[0]:
        raise ValueError("the solution carries no bond forces")
    pos = net.positions
    zi, zj = pos[net.bonds[:, 0], 1], pos[net.bonds[:, 1], 1]
    lo, hi = np.minimum(zi, zj), np.maximum(zi, zj)
    d = pos[net.bonds[:, 1]] - pos[net.bonds[:, 0]]
    nz = np.abs(d[:, 1]) / np.hypot(d[:, 0], d[:, 1])  # from lower to upper: n_z >= 0
    if cuts is None:
        row = getattr(net, "row", None)
        if row is not None:
            zr = np.array([pos[row == k, 1].mean() for k in range(int(row.max()) + 1)])
        else:
            zr = np.unique(np.round(pos[:, 1], 6))
        cuts = 0.5 * (zr[1:] + zr[:-1])
    cuts = np.asarray(cuts, dtype=float)
    ext = np.asarray(sol.external_forces, dtype=float)
    carrying = T != 0
    gmean = np.abs(T[carrying]).mean() if carrying.any() else 0.0
    cross = (lo[None, :] < cuts[:, None]) & (hi[None, :] > cuts[:, None])  # (ncut, B)
    fz = T * nz
    total = cross @ fz
    if mean == "global":
        thr = np.full(len(cuts), gmean)
    else:
        cnt = np.maximum((cross & carrying).sum(axis=1), 1)
        thr = (cross * np.abs(T)).sum(axis=1) / cnt
    strong_mask = cross & (np.abs(T)[None, :] > thr[:, None])
    strong = strong_mask @ fz
    above = (pos[:, 1][None, :] > cuts[:, None]) @ ext[:, 1]  # vertical load above each cut
    with np.errstate(invalid="ignore", divide="ignore"):
        tot_f = np.where(above != 0, total / above, np.nan)
        str_f = np.where(above != 0, strong / above, np.nan)
    top = pos[net.top_particles, 1].mean() if hasattr(net, "top_particles") else pos[:, 1].max()
    return ForceFraction(cuts, top - cuts, tot_f, str_f, cross.sum(axis=1), strong_mask.sum(axis=1), label)


def study(rows=40, columns=61, disorder=(0.0, 0.05, 0.1), load="point", seed=1, mean="global"):
    """Strong-force fractions for a lattice and disordered networks (``disorder`` as in
    :func:`micro.triangular_lattice`), under a point force (``load="point"``) or a
    uniform load on the top row (``"uniform"``, the seed's case).  Returns a list of
    :class:`ForceFraction`."""
    import micro

    checks.choice("load", load, ("point", "uniform"))
    out = []
    for dis in disorder:
        net = micro.triangular_lattice(columns, rows, disorder=dis, seed=seed)
        if load == "point":
            sol = micro.solve(net, force=1.0, angle=90.0)
        else:
            sol = micro.solve(net, force=0.0, top_force=1.0 / len(net.top_particles))
        out.append(strong_force_fraction(sol, mean=mean, label=f"{load} load, disorder {dis:g}"))
    return out


def plot_fractions(fractions, folder, stem="force_fraction", title="") -> list:
    """Fraction of the vertical load carried by all and by the strong (> mean) forces
    versus depth, PNG and PDF."""
    fig = fs.new_figure((6.5, 4.5))
    ax = fig.add_subplot()
    for i, ff in enumerate(fractions):
        line, = ax.plot(ff.depth, ff.strong, "-o", ms=2.5, color=f"C{i % 10}", label=f"> mean: {ff.label}")
        ax.plot(ff.depth, ff.total, ":", color=line.get_color(), lw=1, label=f"all forces: {ff.label}")
    ax.set_xlabel("depth below the top row  [d]")
    ax.set_ylabel("fraction of the vertical load (dimensionless)")
    ax.set_ylim(0, 1.1)
    ax.set_title(title or "Load carried by forces larger than the mean (dotted: all forces)", fontsize=fs.TITLE_SIZE)
    ax.grid(True, alpha=0.3)
    fs.legend(ax, fontsize=7)
    return save_figure(fig, folder, stem)
