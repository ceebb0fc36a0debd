"""The micro-continuum distances: one definition of each, used by every report.

All three are relative (dimensionless) and compare a micro solution with the continuum
solution of its equivalent slab (:func:`micro.equivalent_slab`), in the continuum frame
of :mod:`micro.equivalent`: ``x`` from the loaded particle, the floor ``z = 0`` at the
bottom-row centres (network height :func:`micro.equivalent.floor_level`), the slab
``-L/2 <= x <= L/2``, ``0 <= z <= h``, the load at ``(0, h)``.  ``continuum`` is any
solution with ``floor_stress(x)`` and ``stress(points)`` (the series of
:func:`continuum.series.solve` or a finite-element :func:`continuum.solve`).

``err_floor`` -- the floor distance (:func:`floor_distance`), no coarse-graining::

    D_floor = sqrt( sum_i a_i (f_i/a_i - s_i)**2 / sum_i a_i s_i**2 ),   |x_i| <= L/2 - 5d/4

over the floor contacts ``i`` at least ``5d/4`` from the wall lines: ``f_i`` the
vertical force of contact ``i`` on the floor, ``a_i`` the floor length it stands for
(:func:`micro.equivalent.floor_share`, ``d`` for these contacts),
``s_i = sigma_zz(x_i, 0)`` of the continuum.  The contact on each wall line and its
neighbour (or, when the bottom row is short, the contact half a diameter from the wall)
are left out: they carry the discrete boundary layer of the zig-zag lattice
wall, a local difference of order one relative to the stress there, which would make
the measure fall only as ``(h/d)**-1/2`` on floors that do not hold the corners
(frictionless, Winkler).  Parameter-free; falls as ``(h/d)**-1``
(``tests/test_micro_continuum.py``).

``err_cg`` -- the coarse-grained floor distance (:func:`floor_cg_distance`)::

    D_cg = || t_micro - t_cont ||_2 / || t_cont ||_2   on -L/2 <= x <= L/2
    t_micro(x) = sum_i f_i phi_1(x - x_i)
    t_cont(x)  = int_{-L/2}^{L/2} sigma_zz(x', 0) phi_1(x - x') dx'

``phi_1`` the kernel's 1D marginal (width ``w``): the micro floor forces smeared as a
pressure probe of size ``w`` reads them, against the continuum floor stress smeared with
the same kernel (so the comparison carries no ``O(w**2/h**2)`` smoothing bias); the norm
on a uniform grid of spacing at most ``w/4``, the smeared continuum by Gauss-Legendre
quadrature on panels of ``w/2``.

``err_bulk`` -- the bulk distance (:func:`bulk_distance`)::

    D_bulk = sqrt( int_Omega |sigma_cg(x, z + z0) - sigma(x, z)|_F**2 dA
                   / int_Omega |sigma(x, z)|_F**2 dA ),   |s|_F**2 = sxx**2 + szz**2 + 2 sxz**2

``sigma_cg`` the Glasser-Goldhirsch coarse-grained stress of the network
(:func:`compare.coarse_grain`, width ``w``), ``sigma`` the continuum stress (against a
Cosserat continuum both whole, non-symmetric: ``|s|_F**2 = sxx**2 + szz**2 + sxz**2 +
szx**2``), ``Omega``
the slab without the disks of radius ``R = c + d`` about the load point and about the
four corners (``c`` the kernel cutoff, ``3 w`` for the Gaussian): within ``R`` of the
load the continuum stress is singular (``~ 1/r``) where the coarse-grained one is
smoothed over ``w`` and the load spot is one particle; at the corners the walls meet the
floor and the free surface, and the zig-zag lattice wall has its own boundary layer.
The continuum is not smeared here: the smoothing bias ``(w**2/4) laplacian(sigma)``
enters the measure.  Quadrature: the trapezoidal rule on a tensor grid graded towards
the load line, the walls, the floor and the top (spacing ``min(w, d)/4`` there, growing
by 20 % per node to at most ``h/32``).  It falls with the size, more slowly than the
floor distances: the measure weights the neighbourhood of the load, where the
continuum stress is largest.

Each function returns a :class:`Distance`: the value and the arrays it was computed
from (the profiles the crossover study plots).

``lateral_ratio`` -- not a distance: the lateral stress ratio of a state (:func:`lateral_ratio`)::

    K = int_C sigma_xx dA / int_C sigma_zz dA,   C: |x| <= L/4, h/4 <= z <= 3h/4

the coarse-grained stress over the central part of the slab, away from the walls (whose
friction carries part of the weight), the floor and the free top.  For the weight state of
an elastic slab between roller walls on a rigid floor (uniaxial strain, ``u_x = 0``) it is
``C12/C22`` (:func:`continuum_lateral_ratio`); for a packing's resting state it is what its
making left.  The pipeline reports both beside a ``"response"`` comparison
(:mod:`compare.pipeline`): the resting state the response is taken from, and the weight
state the continuum would have had.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from continuum import Slab
from core import checks
from micro.equivalent import floor_level, floor_share
from micro.equivalent import floor_stress as micro_floor_stress

from . import contact_stress as cs
from .contact_stress import as_kernel, traction

#: The measure names, as the reports, tables and datasets print them.
NAMES = ("err_floor", "err_cg", "err_bulk")
#: What each measure is, in the words of the reports.
DESCRIPTIONS = {
    "err_floor": "floor distance: micro floor forces per length vs continuum sigma_zz(x, 0), L2 over the "
                 "contacts 5d/4 or more from the walls",
    "err_cg": "CG floor distance: coarse-grained floor forces vs the equally smeared continuum floor stress, L2",
    "err_bulk": "bulk distance: CG stress vs continuum stress, Frobenius L2 over the slab without R = c + d "
                "of the load and the corners",
}
#: Growth of the bulk grid spacing from one node to the next, and the coarsest spacing in
#: units of ``h``.
GROWTH = 1.2
COARSEST = 1.0 / 32.0


@dataclass(frozen=True)
class Distance:
    """One micro-continuum distance.

    Attributes
    ----------
    name : str
        One of :data:`NAMES`.
    value : float
        The relative distance (NaN when its region is empty).
    data : dict
        The arrays it was computed from (see each function).
    info : dict
        The region and quadrature used.
    """

    name: str
    value: float
    data: dict = field(default_factory=dict, repr=False)
    info: dict = field(default_factory=dict)


def relative_l2(a, b, weights=None) -> float:
    """``sqrt(sum w (a - b)**2 / sum w b**2)`` (NaN when ``b`` vanishes: not available).

    Scale free: both are divided by their largest magnitude first, so that the squares
    neither overflow (a load of 1e300) nor underflow."""
    a = checks.finite_array("a", a)
    b = checks.finite_array("b", b, shape=a.shape)
    w = np.ones_like(b) if weights is None else checks.finite_array("weights", weights)
    scale = max(float(np.max(np.abs(a), initial=0.0)), float(np.max(np.abs(b), initial=0.0)))
    if not 0.0 < scale < np.inf:
        return float("nan")
    a, b = a / scale, b / scale
    den = float(np.sum(w * b**2))
    return float(np.sqrt(np.sum(w * (a - b) ** 2) / den)) if den > 0 else float("nan")


def _check_pair(sol, continuum, slab, needs="floor_stress"):
    """The three arguments of a distance, or a ``ValueError`` naming the one that is not
    what it should be (a micro solution, a continuum solution, its slab)."""
    if not callable(getattr(sol, "floor_forces", None)) or getattr(sol, "network", None) is None:
        raise ValueError(f"sol must be a micro solution (from micro.solve), got {type(sol).__name__}")
    if not callable(getattr(continuum, needs, None)):
        raise ValueError(f"continuum must be a continuum solution (continuum.solve or continuum.series.solve), "
                         f"got {type(continuum).__name__}")
    checks.instance("slab", slab, Slab, "a continuum.Slab (micro.equivalent_slab(net))")


#: Floor contacts closer than this to a wall line (in d) are left out of ``err_floor``.
WALL_BAND = 1.25


def floor_distance(sol, continuum, slab) -> Distance:
    """``err_floor`` (module docstring).

    ``data``: ``x`` (every contact inside the walls, from the loaded particle, d),
    ``share`` (floor length per contact, d), ``micro`` (``f_i/a_i``, force per length),
    ``continuum`` (``sigma_zz(x_i, 0)``), all ``(n,)``, negative pressing on the floor,
    and ``used`` (n,) bool: the contacts the distance is taken over.
    """
    _check_pair(sol, continuum, slab)
    x, s_micro = micro_floor_stress(sol)
    share = floor_share(sol.network, x)
    # a packing's loaded particle sits up to half a disk off the middle of its walls, while
    # the equivalent slab is centred on the load: contacts beyond its ends have no counterpart
    inside = (share > 0) & (np.abs(x) <= 0.5 * slab.width)
    x, share, s_micro = x[inside], share[inside], s_micro[inside]
    s_cont = np.asarray(continuum.floor_stress(x), dtype=np.float64)
    used = np.abs(x) <= 0.5 * slab.width - WALL_BAND
    value = relative_l2(s_micro[used], s_cont[used], share[used])
    return Distance("err_floor", value, dict(x=x, share=share, micro=s_micro, continuum=s_cont, used=used),
                    dict(n_contacts=int(used.sum()), L=float(slab.width), wall_band=WALL_BAND))


def smeared_floor_stress(continuum, slab, x, width=1.0, kernel="gaussian") -> np.ndarray:
    """The continuum floor stress smeared with the kernel's 1D marginal over the floor
    ``[-L/2, L/2]``: ``t_cont(x)`` of the module docstring, (n,)."""
    ker = as_kernel(kernel, width, None)
    L = slab.width
    npan = int(math.ceil(2 * L / ker.width))
    g, wg = np.polynomial.legendre.leggauss(8)
    edges = np.linspace(-L / 2, L / 2, npan + 1)
    half = 0.5 * np.diff(edges)
    xq = (0.5 * (edges[:-1] + edges[1:])[:, None] + half[:, None] * g[None, :]).ravel()
    wq = (half[:, None] * wg[None, :]).ravel()
    return traction(x, xq, np.asarray(continuum.floor_stress(xq), dtype=np.float64) * wq, kernel=ker)


def floor_cg_distance(sol, continuum, slab, width=1.0, kernel="gaussian") -> Distance:
    """``err_cg`` (module docstring).

    ``data``: ``x`` (uniform grid on the floor), ``micro`` (``t_micro``) and
    ``continuum`` (``t_cont``), force per length.
    """
    ker = as_kernel(kernel, width, None)
    _check_pair(sol, continuum, slab)
    L = slab.width
    x = np.linspace(-L / 2, L / 2, int(math.ceil(4 * L / ker.width)) + 1)
    t_micro = cs.floor_stress(sol, x, kernel=ker)
    t_cont = smeared_floor_stress(continuum, slab, x, kernel=ker)
    return Distance("err_cg", relative_l2(t_micro, t_cont), dict(x=x, micro=t_micro, continuum=t_cont),
                    dict(n_points=int(x.size), width=ker.width, kernel=ker.name))


def graded_nodes(a, b, foci, fine, coarse, growth=GROWTH) -> np.ndarray:
    """Nodes on ``[a, b]`` (both included) whose spacing is ``fine`` at each of ``foci``
    and grows by the factor ``growth`` per node away from them, to at most ``coarse``:
    the local spacing is ``s(t) = min(coarse, fine + (growth - 1) |t - f|)`` over the foci,
    and the nodes are equally spaced in ``N(t) = int_a^t dt'/s(t')``."""
    t = np.linspace(a, b, int(math.ceil(4 * (b - a) / fine)) + 1)
    r = np.min(np.abs(t[:, None] - np.asarray(foci, dtype=np.float64)[None, :]), axis=1)
    density = 1.0 / np.minimum(coarse, fine + (growth - 1.0) * r)
    N = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(t))])
    n = max(1, int(math.ceil(N[-1])))
    return np.interp(np.linspace(0.0, N[-1], n + 1), N, t)


def trapezoid_weights(nodes) -> np.ndarray:
    """Trapezoidal-rule weights of sorted ``nodes``."""
    d = np.diff(nodes)
    w = np.zeros_like(nodes)
    w[:-1] += 0.5 * d
    w[1:] += 0.5 * d
    return w


#: Frobenius weights of (sxx, szz, sxz): the shear appears twice in the tensor.
FROBENIUS = np.array([1.0, 1.0, 2.0])


def bulk_region(slab, width=1.0, kernel="gaussian"):
    """The bulk measure's quadrature: ``(x (nx,), z (nz,), weight (nz, nx))`` in the
    continuum frame, the weight zero outside ``Omega`` (module docstring)."""
    ker = as_kernel(kernel, width, None)
    L, h = slab.width, slab.height
    fine = 0.25 * min(ker.width, 1.0)
    coarse = max(fine, COARSEST * h)
    x = graded_nodes(-L / 2, L / 2, (-L / 2, 0.0, L / 2), fine, coarse)
    z = graded_nodes(0.0, h, (0.0, h), fine, coarse)
    keep, R = bulk_mask(slab, x, z, kernel=ker)
    W = trapezoid_weights(z)[:, None] * trapezoid_weights(x)[None, :] * keep
    return x, z, W, R


def bulk_mask(slab, x, z, width=1.0, kernel="gaussian"):
    """``(keep (nz, nx) bool, R)``: the points of the grid ``x`` by ``z`` (continuum frame)
    in ``Omega``, the slab without the disks of radius ``R = c + d`` about the load and the
    corners (module docstring)."""
    ker = as_kernel(kernel, width, None)
    L, h = slab.width, slab.height
    R = ker.cutoff + 1.0
    X, Z = np.meshgrid(np.asarray(x, dtype=np.float64), np.asarray(z, dtype=np.float64))
    keep = np.hypot(X, Z - h) >= R
    for cx in (-L / 2, L / 2):
        for cz in (0.0, h):
            keep &= np.hypot(X - cx, Z - cz) >= R
    return keep, R


#: The central region of :func:`lateral_ratio`, as fractions of ``L`` (half-width) and ``h``.
LATERAL_REGION = (0.25, 0.25, 0.75)


def lateral_ratio(sol, slab, width=1.0, kernel="gaussian", points=(21, 11)) -> float:
    """``K = int sxx / int szz`` of a micro state's coarse-grained stress over the central
    region (module docstring; ``points`` (nx, nz) of a uniform grid over it, the continuum
    frame of ``slab``).  Dimensionless; NaN where ``szz`` integrates to 0 (a weightless,
    unloaded state)."""
    ker = as_kernel(kernel, width, None)
    if getattr(sol, "network", None) is None:
        raise ValueError(f"sol must be a micro solution (from micro.solve), got {type(sol).__name__}")
    checks.instance("slab", slab, Slab, "a continuum.Slab (micro.equivalent_slab(net))")
    nx, nz = (checks.integer("points", n, low=2) for n in points)
    fx, z_lo, z_hi = LATERAL_REGION
    x = np.linspace(-fx * slab.width, fx * slab.width, nx)
    z = np.linspace(z_lo * slab.height, z_hi * slab.height, nz)
    s = cs.stress_grid(x, z + floor_level(sol.network), cs.contacts(sol), kernel=ker)
    szz = float(np.sum(s[..., 1]))
    return float(np.sum(s[..., 0]) / szz) if szz != 0.0 else float("nan")


def continuum_lateral_ratio(material) -> float:
    """``C12/C22``: the lateral ratio ``sigma_xx/sigma_zz`` of the weight state of a slab of
    ``material`` between roller walls on a rigid or frictionless floor (uniaxial strain;
    ``lambda/(lambda + 2 mu)`` for an isotropic or Cosserat material)."""
    return float(material.C12 / material.C22)


def bulk_distance(sol, continuum, slab, width=1.0, kernel="gaussian") -> Distance:
    """``err_bulk`` (module docstring).

    ``data``: ``x`` (nx,), ``z`` (nz,) the quadrature grid (continuum frame), ``weight``
    (nz, nx) its area weights (zero outside ``Omega``), ``micro`` and ``continuum``
    (nz, nx, 3) ``sxx, szz, sxz`` (NaN outside ``Omega``); against a Cosserat continuum
    (whose ``stress`` is the whole tensor, (n, 4)) the whole tensors, (nz, nx, 4) ``sxx, szz,
    sxz, szx``, with ``|s|_F**2 = sxx**2 + szz**2 + sxz**2 + szx**2`` (the same norm for a
    symmetric tensor).
    """
    ker = as_kernel(kernel, width, None)
    _check_pair(sol, continuum, slab, needs="stress")
    x, z, W, R = bulk_region(slab, kernel=ker)
    inside = W > 0
    info = dict(radius=R, width=ker.width, kernel=ker.name, n_points=int(inside.sum()))
    if not inside.any():
        return Distance("err_bulk", float("nan"), {}, info)
    z0 = floor_level(sol.network)
    X, Z = np.meshgrid(x, z)
    cont = np.asarray(continuum.stress(np.column_stack([X[inside], Z[inside]])), dtype=np.float64)
    whole = cont.shape[1] == 4  # a Cosserat continuum: the whole, non-symmetric tensor
    s_micro = cs.stress_grid(x, z + z0, cs.contacts(sol), kernel=ker, full=whole)
    if whole:
        s_micro = np.stack([s_micro[..., 0, 0], s_micro[..., 1, 1], s_micro[..., 0, 1], s_micro[..., 1, 0]], axis=-1)
    s_cont = np.full(s_micro.shape, np.nan)
    s_cont[inside] = cont
    w = W[inside][:, None] * (np.ones(4) if whole else FROBENIUS)
    s_micro[~inside] = np.nan
    value = relative_l2(s_micro[inside], s_cont[inside], w)
    return Distance("err_bulk", value, dict(x=x, z=z, weight=W, micro=s_micro, continuum=s_cont), info)
