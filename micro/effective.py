"""Effective (homogenised) elastic moduli of a network, with non-affine relaxation.

:func:`effective_moduli` returns the 2D stiffness of a network as a
:class:`continuum.Material` (Voigt ``xx, zz, xz``, engineering shear, couplings ``C16,
C26`` included), in force per unit length (2D stiffness, ``d = 1``).

Method
------
Three uniform-strain tests, the unit strains ``exx``, ``ezz`` and ``gxz``.  A particle
moves by ``u_i = eps . X_i + w_i``: the affine part plus a relaxation ``w`` found by
minimising the spring energy, ``K w = -C^T k a`` with ``a_b = l_b n_b . eps . n_b`` the
affine extension of bond ``b`` (``C``, ``K``: :mod:`micro.stiffness`).  One sparse
factorisation of ``K`` serves the three right-hand sides.  The relaxed extensions
``e = a + C w`` give the stiffness from the energy, ``C_ab = (e_a^T k e_b) / A``, which is
symmetric positive semi-definite by construction (equal to the virial of the bond forces
``(1/A) sum_b t_b l_b n_b n_b`` at equilibrium).

``boundary="periodic"`` (the default where the network allows it: a network of
:func:`micro.triangular_lattice`)
    The network is closed periodically: the box is ``Lx`` wide (``columns`` for the
    staggered layout; ``columns - 1`` for the symmetric one, whose right wall particles
    are identified with the left ones and dropped) and ``Lz = rows' sqrt(3)/2`` high, with
    ``rows'`` the rows rounded down to an even number (the top row is dropped for odd
    ``rows``), and the bonds are rebuilt by the rule that built the network (the
    perfect-lattice neighbours, or every pair closer than ``cutoff``) under the minimum
    image.  ``w`` is periodic and ``A = Lx Lz``.  No boundary layer: a perfect lattice
    gives the Cauchy-Born moduli :meth:`continuum.Material.lattice` to round-off, and a
    disordered one the moduli of its bulk.
``boundary="fixed"`` (any network, and packings)
    The boundary particles (:attr:`Network.boundary_particles`; for a
    :class:`~micro.packing.Packing` those touching a wall or the floor and the top layer)
    are moved affinely, the others relax.  ``A`` is the area of the convex hull of the
    centres.  The bonds along the hull count in full where their cell is cut in half, and
    the boundary is stiffer than the bulk: an ``O(1/L)`` error (a perfect lattice
    ``n x n``: about ``0.5/n`` relative, ``tests/test_effective_moduli.py``).

Floppy parts (rattlers, dangling clusters: diluted networks) carry no energy; ``K`` is
regularised by ``DELTA`` times the mean spring constant on the diagonal so that it can be
factorised, which adds at most ``DELTA`` relative stiffness.  Packings: the contact
springs of the resting contacts between disks, no pre-stress term.  A frictionless packing
(``kt = 0`` or no friction): the normal springs ``kn`` (central forces, two dofs a disk).
A frictional packing (``kt > 0`` and ``friction > 0``): the sticking contact, normal
``kn`` and tangential ``kt`` springs on the relative displacement of the contact points
(:mod:`micro.contact`), three dofs a disk (``u_x, u_z, theta``).  The boundary disks'
translations are moved affinely, every rotation and the inner translations relax (a
classical test: the macroscopic rotation is 0); no contact opens or slips (the
small-strain tangent of the resting state).  ``info["mu_c"]`` is the Cosserat coupling
relaxed: every disk turned by the same angle, the boundary translations held, the inner
ones relaxed, the energy per area ``2 mu_c`` per unit angle squared
(:func:`micro.cosserat_moduli` with ``homogenisation="relaxed"``).  Every resting contact
between disks counts, those at zero normal force too (whose Coulomb cone is a point), as in
the central-force tests.  On a triangular packing the relaxed stiffness is the kinematic
(Voigt) one up to the boundary layer and the polydispersity (every disk is a centre of
symmetry, so the affine field balances forces and torques); a poured, disordered packing
relaxes its shear modulus much more (``benchmarks/response.py``, the README).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import ConvexHull, cKDTree

from continuum import Material
from core import checks

from .contact import contacts
from .lattice import CUTOFF_TOLERANCE, ROW_SPACING, bond_keep_mask, triangular_lattice
from .linsolve import factorize, resolve_method
from .network import Network
from .packing import Packing

BOUNDARIES = ("auto", "periodic", "fixed")

#: Diagonal regularisation of the relaxation stiffness, relative to the mean spring
#: constant (floppy parts of diluted networks make ``K`` singular).
DELTA = 1e-10

#: A network whose relaxed stiffness has an eigenvalue below this fraction of its affine
#: stiffness is floppy (well above the regulariser's ``DELTA``).
FLOPPY = 1e-8

#: Voigt unit strains (xx, zz, xz with engineering shear) as tensors.
_UNIT_STRAINS = np.array([[[1.0, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 1.0]], [[0.0, 0.5], [0.5, 0.0]]])


@dataclass(frozen=True)
class EnsembleModuli:
    """Effective moduli over an ensemble of realisations.

    Attributes
    ----------
    mean : continuum.Material
        The material of the ensemble-mean stiffness.
    samples : (n, 3, 3)
        Every realisation's Voigt stiffness.
    std, stderr : (3, 3)
        Sample standard deviation (``ddof = 1``) and standard error ``std / sqrt(n)``.
    seeds : tuple
    info : dict
        Parameters, the per-sample ``info`` of :func:`effective_moduli` and total seconds.
    """

    mean: Material
    samples: np.ndarray
    std: np.ndarray
    stderr: np.ndarray
    seeds: tuple
    info: dict = field(default_factory=dict)


def _periodic_closure(net: Network):
    """Positions, bonds, minimum-image bond vectors, stiffnesses and box of the periodic
    closure of a network of :func:`micro.triangular_lattice` (module docstring)."""
    meta = net.meta
    lat = meta["lattice_positions"]
    rows = net.rows - (net.rows % 2)
    if rows < 4:
        raise ValueError(f"rows must be >= 4 for a periodic closure (got {net.rows}); use boundary='fixed'")
    keep = net.row < rows
    if meta.get("layout") == "symmetric":
        Lx = float(net.columns - 1)
        keep &= ~np.isin(np.arange(net.n_particles), net.right_particles)
    else:
        Lx = float(net.columns)
    Lz = rows * ROW_SPACING
    cutoff = meta.get("cutoff")
    reach = 1.0 if cutoff is None else cutoff
    if Lx <= 2 * reach + 1 or Lz <= 2 * reach + 1:
        raise ValueError(f"columns must be >= 4 for a periodic closure (got {net.columns}); use boundary='fixed'")
    idx = np.flatnonzero(keep)
    box = np.array([Lx, Lz])
    pos = net.positions[idx]
    origin = lat[idx].min(axis=0) - 0.25
    if cutoff is None:
        # the perfect lattice's neighbours, found on the undisplaced points
        pts = np.mod(lat[idx] - origin, box)
        pairs = cKDTree(pts, boxsize=box).query_pairs(1.0 + 1e-6, output_type="ndarray")
    else:
        pts = np.mod(pos - origin, box)
        pairs = cKDTree(pts, boxsize=box).query_pairs(cutoff + CUTOFF_TOLERANCE, output_type="ndarray")
    pairs = np.sort(pairs, axis=1)
    d = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    d -= box * np.round(d / box)
    row = net.row[idx]
    k = np.where(row[pairs[:, 0]] == row[pairs[:, 1]], net.K1, net.K2).astype(np.float64)
    live = k > 0
    if "bond_keep" in meta:
        # the same dilution as the network's own bonds (a function of the particle pair)
        live &= bond_keep_mask(idx[pairs], net.n_particles, meta["bond_keep"], meta["bond_seed"])
    return dict(n=len(idx), bonds=pairs[live], d=d[live], k=k[live], area=Lx * Lz, box=(Lx, Lz),
                dropped=int(net.n_particles - len(idx)))


def _compat(bonds, n_vec, n):
    nb = len(bonds)
    cols = np.column_stack([2 * bonds[:, 0], 2 * bonds[:, 0] + 1, 2 * bonds[:, 1], 2 * bonds[:, 1] + 1])
    data = np.column_stack([-n_vec[:, 0], -n_vec[:, 1], n_vec[:, 0], n_vec[:, 1]])
    return sp.csr_matrix((data.ravel(), cols.ravel(), np.arange(0, 4 * nb + 1, 4)), shape=(nb, 2 * n))


def _affine(d):
    """(B, 3) affine extensions ``l n . eps . n`` of the three Voigt unit strains."""
    ell = np.hypot(d[:, 0], d[:, 1])
    n = d / ell[:, None]
    return np.einsum("bi,aij,bj->ba", n, _UNIT_STRAINS, n) * ell[:, None], n


def _relax(K, rhs, solver, timings):
    t = time.perf_counter()
    F = factorize(K, solver)
    timings["factorize"] = time.perf_counter() - t
    t = time.perf_counter()
    x = F.solve(rhs)
    timings["solve"] = time.perf_counter() - t
    return np.asarray(x).reshape(rhs.shape), F.method


def _periodic(net, solver, timings):
    t = time.perf_counter()
    cl = _periodic_closure(net)
    a, nv = _affine(cl["d"])
    C = _compat(cl["bonds"], nv, cl["n"])
    k = cl["k"]
    K = (C.T @ sp.diags(k) @ C).tocsr() + sp.identity(2 * cl["n"], format="csr") * (DELTA * k.mean())
    rhs = -(C.T @ (k[:, None] * a))
    timings["assemble"] = time.perf_counter() - t
    w, method = _relax(K, rhs, solver, timings)
    e = a + C @ w
    info = dict(boundary="periodic", box=cl["box"], area=cl["area"], n_particles=cl["n"],
                n_bonds=int(len(k)), dropped_particles=cl["dropped"])
    return e, a, k, cl["area"], method, info


def _sample(obj):
    """Positions, bonds, spring constants, boundary particles, area of a Network or Packing."""
    if isinstance(obj, Packing):
        pos = obj.positions
        k = np.full(obj.n_bonds, float(obj.kn))
        bnd = np.union1d(obj.wall_particles, obj.top_particles)
        return pos, np.asarray(obj.bonds), k, bnd, float(ConvexHull(pos).volume)
    pos = obj.positions
    return (pos, obj.bonds, np.asarray(obj.stiffness, dtype=np.float64), obj.boundary_particles,
            float(ConvexHull(pos).volume))


def _frictional(pk, solver, timings):
    """The fixed-boundary tests of a frictional packing: normal springs ``kn`` and sticking
    tangential springs ``kt`` on the particle-particle contacts, three dofs a disk (module
    docstring); returns what :func:`_fixed` does, with ``e`` and ``a`` the (2B, 3) relaxed
    and affine spring extensions (normal rows, then tangential) and ``k`` their stiffnesses."""
    t = time.perf_counter()
    pos = pk.positions
    N = len(pos)
    ct = contacts(pk)
    Gn, Gt = ct.matrices(N)
    pairs = slice(0, ct.n_pairs)
    G = sp.vstack([Gn[pairs], Gt[pairs]]).tocsr()
    k = np.concatenate([np.full(ct.n_pairs, float(pk.kn)), np.full(ct.n_pairs, float(pk.kt))])
    K = (G.T @ sp.diags(k) @ G).tocsr() + sp.identity(3 * N, format="csr") * (DELTA * float(pk.kn))
    X = pos - pos.mean(axis=0)
    U = np.zeros((N, 3, 3))
    U[:, :2, :] = np.einsum("aij,nj->nia", _UNIT_STRAINS, X)  # rotations 0: the strains are symmetric
    U = U.reshape(3 * N, 3)
    a = G @ U
    held = np.zeros((N, 3), dtype=bool)
    held[np.union1d(pk.wall_particles, pk.top_particles), :2] = True  # translations; every rotation relaxes
    held = held.ravel()
    free, hold = np.flatnonzero(~held), np.flatnonzero(held)
    rhs = -(K[free][:, hold] @ U[hold])
    timings["assemble"] = time.perf_counter() - t
    w, method = _relax(K[free][:, free], np.asarray(rhs), solver, timings)
    U[free] = w
    e = G @ U
    area = float(ConvexHull(pos).volume)
    # the Cosserat coupling relaxed: every disk turned by 1 (the field theta), the boundary
    # translations held at 0, the others relaxed; its energy per area is 2 mu_c
    rot = np.zeros((N, 3), dtype=bool)
    rot[:, 2] = True
    rot = rot.ravel() | held
    free_r, hold_r = np.flatnonzero(~rot), np.flatnonzero(rot)
    Ur = np.zeros(3 * N)
    Ur[2::3] = 1.0
    wr, _ = _relax(K[free_r][:, free_r], np.asarray(-(K[free_r][:, hold_r] @ Ur[hold_r]))[:, None], solver, timings)
    Ur[free_r] = wr[:, 0]
    er = G @ Ur
    mu_c = float(er @ (k * er)) / area / 4.0
    info = dict(boundary="fixed", area=area, n_particles=N, n_bonds=int(ct.n_pairs), n_boundary=int(len(hold) // 2),
                rotations="relaxed", mu_c=mu_c)
    return e, a, k, area, method, info


def _fixed(obj, solver, timings):
    if isinstance(obj, Packing) and obj.kt > 0 and obj.frictional:
        return _frictional(obj, solver, timings)
    t = time.perf_counter()
    pos, bonds, k, bnd, area = _sample(obj)
    N = len(pos)
    d = pos[bonds[:, 1]] - pos[bonds[:, 0]]
    a, nv = _affine(d)
    C = _compat(bonds, nv, N)
    K = (C.T @ sp.diags(k) @ C).tocsr() + sp.identity(2 * N, format="csr") * (DELTA * k.mean())
    X = pos - pos.mean(axis=0)
    U = np.einsum("aij,nj->nia", _UNIT_STRAINS, X).reshape(2 * N, 3)  # affine fields, (2N, 3)
    held = np.zeros((N, 2), dtype=bool)
    held[bnd] = True
    held = held.ravel()
    free = np.flatnonzero(~held)
    hold = np.flatnonzero(held)
    rhs = -(K[free][:, hold] @ U[hold])
    timings["assemble"] = time.perf_counter() - t
    w, method = _relax(K[free][:, free], np.asarray(rhs), solver, timings)
    U[free] = w
    e = C @ U
    info = dict(boundary="fixed", area=float(area), n_particles=N, n_bonds=int(len(k)),
                n_boundary=int(len(bnd)))
    return e, a, k, float(area), method, info


def effective_moduli(net, *, boundary="auto", solver="auto", full_output=False):
    """The effective 2D stiffness of a network or packing (module docstring).

    Parameters
    ----------
    net : Network or Packing
        Central springs; a packing: normal springs ``kn``, and for a frictional one
        tangential springs ``kt`` with its disks' rotations relaxed (module docstring).
    boundary : {"auto", "periodic", "fixed"}
        ``"auto"``: periodic for a network of :func:`micro.triangular_lattice` with at
        least 4 rows and columns, fixed otherwise.
    solver : str
        Sparse solver of :mod:`micro.linsolve` (``"auto"``, ``"pardiso"``, ``"splu"``, ...).
    full_output : bool
        Also return the ``info`` dict.

    Returns
    -------
    continuum.Material
        ``C11, C22, C12, C66, C16, C26`` in force per unit length; with ``full_output``
        ``(material, info)``, ``info`` holding ``boundary``, ``area``, ``box`` (periodic),
        ``n_particles``, ``n_bonds``, ``matrix`` (3x3), ``affine`` (the stiffness without
        relaxation: Cauchy-Born on the network's geometry), ``solver`` and ``timings``;
        for a frictional packing ``rotations = "relaxed"`` and ``mu_c``.

    Raises
    ------
    ValueError
        For an unknown ``boundary`` or ``solver``, a periodic closure of a network that has
        none, or a network with no stiffness (e.g. below rigidity
        percolation the stiffness is only semi-definite and no ``Material`` exists: the
        error says so, and ``full_output`` is of no help; use :func:`stiffness_matrix`).
    """
    full_output = checks.boolean("full_output", full_output)
    mat, info = _moduli(net, boundary, solver)
    # floppy networks keep only the regulariser's stiffness, DELTA of the springs'
    if np.linalg.eigvalsh(mat)[0] <= FLOPPY * np.linalg.eigvalsh(info["affine"])[-1]:
        raise ValueError(
            f"net: its effective stiffness has a zero mode (smallest eigenvalue {np.linalg.eigvalsh(mat)[0]:.3g}, "
            "below 1e-8 of the affine stiffness): the network is floppy, as a diluted network below "
            "rigidity percolation is; effective_stiffness gives the matrix")
    try:
        m = Material.from_matrix(info["matrix"], label=_label(net, info))
    except ValueError as err:
        raise ValueError(f"net: its effective stiffness is not positive definite ({err}); a diluted network "
                         "below rigidity percolation has none -- effective_stiffness gives the matrix") from None
    return (m, info) if full_output else m


def effective_stiffness(net, *, boundary="auto", solver="auto"):
    """The 3x3 Voigt effective stiffness and ``info`` of :func:`effective_moduli`, without
    building a :class:`continuum.Material` (so also for a floppy network, where it is
    semi-definite or zero)."""
    return _moduli(net, boundary, solver)


def _label(net, info):
    kind = "packing" if isinstance(net, Packing) else "network"
    return f"effective({kind}, {info['n_particles']} particles, {info['boundary']})"


def _moduli(net, boundary, solver):
    if not isinstance(net, (Network, Packing)):
        raise ValueError(f"net must be a micro.Network or micro.Packing, got {type(net).__name__}")
    checks.choice("boundary", boundary, BOUNDARIES)
    resolve_method(solver)
    if solver == "amg":
        raise ValueError("solver='amg' is not supported here (three right-hand sides on one factorisation); "
                         "use 'auto', 'pardiso' or 'splu'")
    if isinstance(net, Network) and (np.any(net.tangential_stiffness != 0) or net.dofs_per_particle != 2):
        raise ValueError("tangential_stiffness: only central springs are supported")
    periodic_ok = (isinstance(net, Network) and "lattice_positions" in net.meta and net.rows >= 4
                   and net.columns >= 5)
    if boundary == "auto":
        boundary = "periodic" if periodic_ok else "fixed"
    if boundary == "periodic" and not periodic_ok:
        raise ValueError("boundary='periodic' needs a network of micro.triangular_lattice with at least 4 rows "
                         "and 5 columns (its building rule closes it periodically); use boundary='fixed'")
    t0 = time.perf_counter()
    timings = {}
    e, a, k, area, method, info = (_periodic if boundary == "periodic" else _fixed)(net, solver, timings)
    Cm = e.T @ (k[:, None] * e) / area
    Cm = 0.5 * (Cm + Cm.T)
    info.update(matrix=Cm, affine=a.T @ (k[:, None] * a) / area, solver=method, timings=timings,
                seconds=time.perf_counter() - t0)
    return Cm, info


def ensemble_moduli(seeds, columns, rows, K1=1.0, K2=1.0, disorder=0.0, cutoff=None, *,
                    disorder_kind="uniform", layout="staggered", boundary="auto", solver="auto") -> EnsembleModuli:
    """Effective moduli of :func:`micro.triangular_lattice` realisations, one per seed.

    Parameters
    ----------
    seeds : sequence of int
        At least 2 distinct seeds.
    columns, rows, K1, K2, disorder, cutoff, disorder_kind, layout
        As :func:`micro.triangular_lattice`.
    boundary, solver
        As :func:`effective_moduli`.

    Returns
    -------
    EnsembleModuli
        Mean material, samples, standard deviation and standard error of every entry.
    """
    try:
        seeds = tuple(seeds)
    except TypeError:
        raise ValueError(f"seeds must be a sequence of at least 2 integers, got {seeds!r}") from None
    if len(seeds) < 2 or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must hold at least 2 distinct integers, got {seeds!r}")
    t0 = time.perf_counter()
    samples, infos = [], []
    for s in seeds:  # one realisation per seed: each is a vectorised solve
        net = triangular_lattice(columns, rows, K1, K2, disorder, cutoff, s, disorder_kind=disorder_kind,
                                 layout=layout)
        Cm, info = _moduli(net, boundary, solver)
        samples.append(Cm)
        infos.append({k: v for k, v in info.items() if k != "matrix"})
    S = np.array(samples)
    std = S.std(axis=0, ddof=1)
    mean = Material.from_matrix(S.mean(axis=0), label=f"ensemble mean of {len(seeds)} networks")
    info = dict(columns=columns, rows=rows, K1=K1, K2=K2, disorder=disorder, cutoff=cutoff, layout=layout,
                samples=infos, seconds=time.perf_counter() - t0)
    return EnsembleModuli(mean=mean, samples=S, std=std, stderr=std / math.sqrt(len(seeds)), seeds=seeds, info=info)
