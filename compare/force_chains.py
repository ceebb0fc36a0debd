"""How much of the load do the strong forces carry?  Slice by slice through the depth.

The paper cuts a packing by horizontal lines and finds that the forces larger than the
mean carry about 80 % of the applied vertical force (an exponential force distribution
would give 2/e).  Here: for a cut at height ``z`` the contacts crossing it (one
particle below, one above) transmit the vertical force ``sum F_z``, ``F`` the full
contact force (normal + tangential for packings; ``T n`` for central springs, ``T``
tension positive, ``n`` from the lower to the upper particle) that the upper particle
exerts on the lower one (a compressed contact pushes the lower particle down).  With
``F_load(z)`` the vertical external force on the particles above the cut (point force,
uniform top load, weight),

    ``strong(z) = sum_{crossing, |F| > mean} F_z / F_load(z)``,

``total(z)`` the same sum over all crossing contacts and ``wall(z)`` the vertical force
the side walls take from the particles above the cut over ``F_load(z)``, so that
``total + wall = 1`` in every slice (balance of the particles above the cut; ``wall = 0``
for frictionless or roller walls of a lattice).  The lid of a compressed packing
(:data:`micro.packing.TOP` contacts) is its load on the top layer: its force counts in
``F_load``, not in ``wall``; :func:`micro.resting_state` makes a solution of a packing at
rest (the paper's frictionless system: disks between side walls and a floor, pressed
from above, no gravity).  ``mean`` is the mean ``|F|`` over all
force-carrying particle contacts (``"global"``, the paper's choice) or over those crossing
that cut (``"slice"``).  The strong forces alone are not in balance: ``strong`` need not
be constant through the depth.

:func:`strong_directions` is the histogram of the strong contacts' directions (angle
of the line of centres from the horizontal, folded to ``(-90, 90]``), weighted by
``|F|``: chains along the lattice directions (0, ±60°) or along ±30° and 90° show up as
its peaks.  In a near crystal the lines of centres are the lattice directions whatever
the forces; ``of="force"`` histograms the direction of the full contact force instead,
which the tangential forces turn away from the line of centres (the paper's ±30° chains
"of the forces themselves, and not just the contact points").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import micro
from core import checks
from core import figures as fs
from core.figures import save_figure
from micro.contact import contact_forces
from micro.packing import TOP


@dataclass(frozen=True)
class ForceFraction:
    """Per cut: ``z`` (height of the cut, diameters), ``depth`` (below the top-row
    centres), ``total``, ``strong`` and ``wall`` fractions of the vertical load above
    the cut (module docstring), ``n_crossing`` and ``n_strong`` contacts."""

    z: np.ndarray
    depth: np.ndarray
    total: np.ndarray
    strong: np.ndarray
    n_crossing: np.ndarray
    n_strong: np.ndarray
    label: str = ""
    wall: np.ndarray = field(default=None)

    def mean_strong(self, skip_top=1):
        """Average strong fraction over the cuts (without the ``skip_top`` topmost)."""
        s = self.strong[:-skip_top] if skip_top else self.strong
        return float(np.mean(s)) if s.size else float("nan")


def contact_vectors(sol):
    """The particle contacts of a micro solution as force vectors.

    Returns
    -------
    lower, upper : (C,) int
        The lower and the upper particle of every contact (by centre height).
    force : (C, 2)
        Force the upper particle exerts on the lower one (mean weights): ``T n`` for a
        central spring, the full contact force (normal + tangential) for a packing.
    """
    net = sol.network
    pos = np.asarray(net.positions, dtype=np.float64)
    ct = getattr(sol, "contacts", None)
    if ct is not None and hasattr(ct, "n_pairs"):  # a packing: the full contact force
        m = ct.n_pairs
        F = contact_forces(ct, sol.contact_normal_forces, sol.contact_tangential_forces)[:m]  # on i from j
        i, j = ct.i[:m], ct.j[:m]
    else:
        T = np.asarray(getattr(sol, "bond_forces", None), dtype=np.float64)
        if T.ndim != 1 or T.shape[0] != net.bonds.shape[0]:
            raise ValueError("the solution carries no bond forces")
        i, j = net.bonds[:, 0], net.bonds[:, 1]
        d = pos[j] - pos[i]
        F = T[:, None] * d / np.hypot(d[:, 0], d[:, 1])[:, None]  # on i from j (tension pulls i to j)
    swap = pos[i, 1] > pos[j, 1]
    lower, upper = np.where(swap, j, i), np.where(swap, i, j)
    return lower, upper, np.where(swap[:, None], -F, F)


def cut_fractions(z_lower, z_upper, force_z, magnitude, cuts, load_above, threshold, wall_above=None):
    """Fractions of the load through horizontal cuts, from arrays (module docstring).

    Parameters
    ----------
    z_lower, z_upper : (C,) heights of the lower and upper particle of every contact.
    force_z : (C,) vertical force the upper particle exerts on the lower one.
    magnitude : (C,) ``|F|`` of every contact (what "strong" compares).
    cuts : (K,) heights of the cuts.
    load_above : (K,) vertical external force on the particles above each cut.
    threshold : float or (K,)
        Contacts with ``magnitude > threshold`` are strong.
    wall_above : (K,), optional
        Vertical force the walls exert on the particles above each cut.

    Returns
    -------
    total, strong, wall : (K,) fractions (NaN where ``load_above`` is 0);
    n_crossing, n_strong : (K,) counts.
    """
    cuts = np.asarray(cuts, dtype=np.float64)
    cross = (np.asarray(z_lower)[None, :] < cuts[:, None]) & (np.asarray(z_upper)[None, :] > cuts[:, None])
    thr = np.broadcast_to(np.asarray(threshold, dtype=np.float64), cuts.shape)
    strong_mask = cross & (np.asarray(magnitude)[None, :] > thr[:, None])
    fz = np.asarray(force_z, dtype=np.float64)
    load_above = np.asarray(load_above, dtype=np.float64)
    wall_above = np.zeros_like(cuts) if wall_above is None else np.asarray(wall_above, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        den = np.where(load_above != 0, load_above, np.nan)
        return (cross @ fz) / den, (strong_mask @ fz) / den, -wall_above / den, cross.sum(axis=1), \
            strong_mask.sum(axis=1)


def _network_of(sol):
    """The network of a micro solution, or a ``ValueError`` naming ``sol``."""
    net = getattr(sol, "network", None)
    if net is None or getattr(sol, "bond_forces", None) is None:
        raise ValueError(f"sol must be a micro solution (from micro.solve), got {type(sol).__name__}")
    return net


def _default_cuts(net):
    pos = net.positions
    row = getattr(net, "row", None)
    if row is not None:
        zr = np.array([pos[row == k, 1].mean() for k in range(int(row.max()) + 1)])
    else:  # a packing: one cut per mean layer thickness between the lowest and highest centre
        z = pos[:, 1]
        n = max(int(round((z.max() - z.min()) / (np.sqrt(3.0) / 2))), 1)
        zr = np.linspace(z.min(), z.max(), n + 1)
    return 0.5 * (zr[1:] + zr[:-1])


def strong_force_fraction(sol, mean="global", cuts=None, label="") -> ForceFraction:
    """Fraction of the vertical load carried by forces larger than the mean, per cut.

    Parameters
    ----------
    sol : micro solution (``network``, ``bond_forces``, ``external_forces``), lattice
        or packing (the full contact force, normal + tangential).
    mean : {"global", "slice"}
    cuts : array of heights, optional
        Default: midway between consecutive particle rows (lattices; the mean row
        heights for disordered ones), or one cut per ``sqrt(3)/2`` of height (packings).
    """
    checks.choice("mean", mean, ("global", "slice"))
    net = _network_of(sol)
    if not isinstance(label, str):
        raise ValueError(f"label must be a str, got {type(label).__name__}")
    pos = np.asarray(net.positions, dtype=np.float64)
    lower, upper, F = contact_vectors(sol)
    mag = np.hypot(F[:, 0], F[:, 1])
    cuts = _default_cuts(net) if cuts is None else checks.finite_array("cuts", cuts, shape=(None,))
    lo, hi = float(pos[:, 1].min()), float(pos[:, 1].max())
    if cuts.size and not (np.all(cuts > lo) and np.all(cuts < hi)):
        # a cut that no contact crosses carries no load: its fractions would be 0/0
        raise ValueError(f"cuts must lie between the lowest and highest particle centres ({lo:.4g}, {hi:.4g}), "
                         f"got {cuts.min():.4g} to {cuts.max():.4g}")
    zl, zu = pos[lower, 1], pos[upper, 1]
    carrying = mag > 0
    if mean == "global":
        thr = mag[carrying].mean() if carrying.any() else 0.0
    else:
        cross = (zl[None, :] < cuts[:, None]) & (zu[None, :] > cuts[:, None]) & carrying[None, :]
        thr = (cross * mag).sum(axis=1) / np.maximum(cross.sum(axis=1), 1)
    ext = np.asarray(sol.external_forces, dtype=np.float64)
    above = pos[:, 1][None, :] > cuts[:, None]  # (K, N)
    load_above = above @ ext[:, 1]
    wall_above = np.zeros_like(cuts)
    bc = getattr(sol, "boundary_contacts", None)
    if callable(bc):
        particle, _, fb = bc()
        particle = np.asarray(particle, dtype=np.int64)
        if particle.size:
            fbz = np.asarray(fb, dtype=np.float64)[:, 1]
            ct = getattr(sol, "contacts", None)
            lid = np.zeros(particle.size, dtype=bool)
            if ct is not None and hasattr(ct, "side"):
                lid = ct.side[ct.n_pairs:] == TOP  # boundary_contacts come in wall-contact order
            # the lid of a compressed packing is its load on the top layer, not a wall
            load_above = load_above + above[:, particle[lid]] @ fbz[lid]
            wall_above = above[:, particle[~lid]] @ fbz[~lid]
    total, strong, wall, nc, ns = cut_fractions(zl, zu, F[:, 1], mag, cuts, load_above, thr, wall_above)
    tp = getattr(net, "top_particles", None)
    top = pos[tp, 1].mean() if tp is not None else pos[:, 1].max()
    return ForceFraction(cuts, top - cuts, total, strong, nc, ns, label, wall)


@dataclass(frozen=True)
class DirectionHistogram:
    """Directions of the strong contacts: ``edges`` (bins + 1,) degrees from the
    horizontal in ``[-90, 90]``; ``strong`` (bins,) the ``|F|``-weighted share of the
    strong contacts per bin (sums to 1); ``all`` the same for every force-carrying
    contact; ``threshold`` the mean ``|F|``."""

    edges: np.ndarray
    strong: np.ndarray
    all: np.ndarray
    threshold: float
    label: str = ""

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    def share_near(self, angles, tolerance=5.0) -> float:
        """Share of the strong weight within ``tolerance`` degrees of any of ``angles``
        (folded like the histogram)."""
        c = self.centres
        a = np.asarray(angles, dtype=np.float64)
        d = np.abs(((c[:, None] - a[None, :]) + 90.0) % 180.0 - 90.0)
        return float(self.strong[(d <= tolerance).any(axis=1)].sum())


#: What :func:`strong_directions` measures the direction of.
DIRECTION_OF = ("contact", "force")


def strong_directions(sol, bins=36, label="", of="contact") -> DirectionHistogram:
    """The ``|F|``-weighted histogram of the directions of the strong (``|F| > mean``)
    particle contacts (module docstring); ``bins`` equal bins over ``(-90, 90]``;
    ``of``: ``"contact"`` the line of centres, ``"force"`` the full contact force."""
    bins = checks.integer("bins", bins, low=2, high=100_000)
    checks.choice("of", of, DIRECTION_OF)
    pos = np.asarray(_network_of(sol).positions, dtype=np.float64)
    lower, upper, F = contact_vectors(sol)
    mag = np.hypot(F[:, 0], F[:, 1])
    carrying = mag > 0
    if not carrying.any():
        raise ValueError("the solution carries no contact forces")
    thr = float(mag[carrying].mean())
    d = pos[upper] - pos[lower] if of == "contact" else -F  # a compressive force on the lower one points down
    ang = np.degrees(np.arctan2(d[:, 1], d[:, 0]))  # lower -> upper: in [0, 180]
    ang = np.where(ang > 90.0, ang - 180.0, ang)  # folded to (-90, 90]
    # offset the edges by half a bin so that 0, +-30, +-60, 90 fall on bin centres when bins | 180/30
    edges = np.linspace(-90.0, 90.0, bins + 1) + 90.0 / bins
    ang = np.where(ang > edges[-1], ang - 180.0, ang)
    ang = np.where(ang < edges[0], ang + 180.0, ang)
    strong = carrying & (mag > thr)
    hs, _ = np.histogram(ang[strong], edges, weights=mag[strong])
    ha, _ = np.histogram(ang[carrying], edges, weights=mag[carrying])
    return DirectionHistogram(edges, hs / hs.sum(), ha / ha.sum(), thr, label)


def study(rows=40, columns=61, disorder=(0.0, 0.05, 0.1), load="point", seed=1, mean="global"):
    """Strong-force fractions for a lattice and disordered networks (``disorder`` as in
    :func:`micro.triangular_lattice`), under a point force (``load="point"``) or a
    uniform load on the top row (``"uniform"``, the seed's case).  Returns a list of
    :class:`ForceFraction`."""
    checks.choice("load", load, ("point", "uniform"))
    checks.choice("mean", mean, ("global", "slice"))
    disorder = checks.finite_array("disorder", disorder, shape=(None,))
    if disorder.size == 0:
        raise ValueError("disorder must list at least one amplitude")
    out = []
    for dis in disorder:
        net = micro.triangular_lattice(columns, rows, disorder=dis, seed=seed)
        if load == "point":
            sol = micro.solve(net, force=1.0, angle=90.0)
        else:
            sol = micro.solve(net, force=0.0, top_force=1.0 / len(net.top_particles))
        out.append(strong_force_fraction(sol, mean=mean, label=f"{load} load, disorder {dis:g}"))
    return out


#: The paper's strong-force load fraction of the frictionless system (about 80 %), and
#: what an exponential force distribution gives (2/e).
PAPER_STRONG_FRACTION = 0.8
EXPONENTIAL_STRONG_FRACTION = 2.0 / np.e


def plot_fractions(fractions, folder, stem="force_fraction", title="", references=False) -> list:
    """Fraction of the vertical load carried by all and by the strong (> mean) forces
    versus depth, PNG and PDF; ``references``: the paper's 0.8 and 2/e as lines."""
    fig = fs.new_figure((6.5, 4.5))
    ax = fig.add_subplot()
    for i, ff in enumerate(fractions):
        line, = ax.plot(ff.depth, ff.strong, "-o", ms=2.5, color=f"C{i % 10}", label=f"> mean: {ff.label}")
        ax.plot(ff.depth, ff.total, ":", color=line.get_color(), lw=1, label=f"all forces: {ff.label}")
    if references:
        _reference_lines(ax)
    ax.set_xlabel("depth below the top row  [d]")
    ax.set_ylabel("fraction of the vertical load (dimensionless)")
    # 0 to 1.1 holds a resting or loaded state's fractions; a state the engine rearranged can carry
    # more than the load above a cut through its contacts (the walls give some back): show it whole
    vals = np.concatenate([np.concatenate([np.asarray(ff.total, float), np.asarray(ff.strong, float)])
                           for ff in fractions] or [np.zeros(0)])
    vals = vals[np.isfinite(vals)]
    ax.set_ylim(min(0.0, 1.05 * float(vals.min(initial=0.0))), max(1.1, 1.05 * float(vals.max(initial=0.0))))
    ax.set_title(title or "Load carried by forces larger than the mean (dotted: all forces)", fontsize=fs.TITLE_SIZE)
    ax.grid(True, alpha=0.3)
    fs.legend(ax, fontsize=7)
    return save_figure(fig, folder, stem)


def _reference_lines(ax):
    ax.axhline(PAPER_STRONG_FRACTION, color="k", ls="--", lw=0.8, label="paper: about 0.80")
    ax.axhline(EXPONENTIAL_STRONG_FRACTION, color="k", ls="-.", lw=0.8, label="exponential distribution: 2/e")


def plot_fraction_ensemble(depth, mean, stderr, std, folder, stem="strong_fraction_ensemble", title="",
                           n=None) -> list:
    """The ensemble's strong-force load fraction through the depth: the mean with its
    standard error (band) and the spread of the realisations (one standard deviation,
    lighter band), against the paper's 0.8 and 2/e; PNG and PDF.  ``depth`` in
    diameters below the top layer."""
    fig = fs.new_figure((6.5, 4.5))
    ax = fig.add_subplot()
    what = f" of {n} packings" if n else ""
    ax.fill_between(depth, mean - std, mean + std, color="0.88", label="± 1 standard deviation (spread)")
    ax.fill_between(depth, mean - stderr, mean + stderr, color="0.65", label="± 1 standard error of the mean")
    ax.plot(depth, mean, "-o", ms=3, color="k", lw=1.2, label=f"forces > mean: ensemble mean{what}")
    _reference_lines(ax)
    ax.set_xlabel("depth below the top layer  [d]")
    ax.set_ylabel("fraction of the vertical load (dimensionless)")
    low = np.nanmin(np.asarray(mean, float) - np.asarray(std, float), initial=0.4)
    ax.set_ylim(min(0.4, np.floor(10 * low) / 10 if np.isfinite(low) else 0.4), 1.1)
    ax.set_title(title or "Load carried by forces larger than the mean", fontsize=fs.TITLE_SIZE)
    ax.grid(True, alpha=0.3)
    fs.legend(ax, fontsize=7, loc="best")
    return save_figure(fig, folder, stem)


def plot_directions(histograms, folder, stem="strong_directions", title="") -> list:
    """The ``|F|``-weighted histograms of the strong forces' directions
    (:func:`strong_directions`), one step curve each, with the lattice directions (0,
    ±60°, solid) and ±30°, 90° (dotted) marked; PNG and PDF."""
    fig = fs.new_figure((6.5, 4.2))
    ax = fig.add_subplot()
    greys = ("k", "0.55", "tab:blue", "tab:orange")
    for i, hist in enumerate(histograms):
        ax.stairs(hist.strong, hist.edges, color=greys[i % len(greys)], lw=1.4 if i == 0 else 1.2,
                  ls="-" if i == 0 else "--", label=f"forces > mean: {hist.label}" if hist.label else "forces > mean")
    for a in (-60.0, 0.0, 60.0):
        ax.axvline(a, color="0.75", lw=0.8, zorder=0)
    for a in (-30.0, 30.0, 90.0):
        ax.axvline(a, color="0.75", lw=0.8, ls=":", zorder=0)
    ax.plot([], [], color="0.75", lw=0.8, label="lattice directions 0, ±60°")
    ax.plot([], [], color="0.75", lw=0.8, ls=":", label="±30°, 90°")
    ax.set_xlim(-90, 90)
    ax.set_xticks(np.arange(-90, 91, 30))
    ax.set_xlabel("direction from the horizontal (line of centres or contact force, see legend)  [deg]")
    ax.set_ylabel("share of the strong |F| per bin (dimensionless)")
    ax.set_title(title or "Directions of the forces larger than the mean", fontsize=fs.TITLE_SIZE)
    ax.grid(True, alpha=0.3)
    fs.legend(ax, fontsize=7)
    return save_figure(fig, folder, stem)
