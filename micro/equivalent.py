"""The continuum slab a network corresponds to.

Mapping (network built by :func:`micro.triangular_lattice`, ``d = 1``)
--------------------------------------------------------------------
- **material**: ``Material.lattice(K1, K2)``, the Cauchy-Born limit of the lattice
  (:meth:`continuum.Material.lattice`); the floor stress depends on ``K2/K1`` only.
  ``moduli="effective"``: the network's own effective moduli (:mod:`micro.effective`),
  for disordered and diluted networks.
- **height** ``h = (rows - 1) sqrt(3)/2``: from the bottom-row centres, where the floor
  holds the network (rigid / frictionless floor: the centres are held; winkler floor:
  the floor springs attach there), to the top-row centres, where the point force acts.
- **width** ``L`` = distance between the centres of the left and right wall particles
  (``columns - 1`` for the symmetric layout): the roller or clamped walls hold the
  centres of the row ends.
- **floor**: ``rigid`` -> ``Floor.rigid()``, ``frictionless`` -> ``Floor.frictionless()``,
  winkler ``(kn, kt)`` per bottom particle -> ``Floor.winkler(kn / a, kt / a)`` with
  ``a = 1`` the spacing of the bottom row (springs per unit length).
- **walls** as given; ``"mirror"`` (symmetry planes through the wall particles' centres)
  is a roller wall.
- **gravity** (a weight per particle, as :func:`micro.solve` takes it): the body force
  ``N w / (L h)`` (:func:`body_force` with the network), so that the slab puts the
  network's whole weight on the floor (body force x area = total weight, lattices and
  packings alike).  The network's bottom row and half its top row lie outside the slab
  ``L x h``: spread over it, their weight makes the body force heavier than the bulk
  density ``w / (sqrt(3)/2)`` by ``N (sqrt(3)/2) / (L h) - 1`` (19 % at 8 rows, 2 % at 64;
  an ``O(d/h)`` difference like the lattice's other discreteness).  Floor forces, which
  every distance compares, carry the whole weight; the bulk density would leave the
  continuum's floor lighter than the network's by that fraction of the weight.

Packings (:class:`micro.Packing`)
---------------------------------
- **height**: from the mean centre height of the particles touching the floor to the
  mean centre height of the top layer; **width**: between the mean centres of the
  particles touching the left and the right wall (the wall plane minus a mean radius
  where no particle touches it); ``x`` from the loaded particle as for lattices.
- **material**: an isotropic estimate, not a measured modulus: the affine
  (Voigt) average of the normal contact springs, ``lambda = mu = n Z kn l^2 / 16``
  (``n`` particles per unit area, ``Z`` mean number of force-carrying particle contacts
  per particle, ``l`` the mean distance between contacting centres), i.e.
  ``Material.lattice(k, k)`` with ``k = kn n Z l^2 sqrt(3) / 12`` (``k = kn`` for the
  triangular lattice, ``n = 2/sqrt 3``, ``Z = 6``, ``l = 1``).  Affine estimates
  overestimate the moduli of disordered packings and the tangential springs are left
  out; the floor stress of an isotropic slab on a rigid floor does not depend on the
  modulus, only on Poisson's ratio (1/3 here).
- **floor share** of a floor contact: from the midpoint to its left neighbour to the
  midpoint to its right neighbour, clipped to the walls.

The micro floor force of contact ``i`` compares with ``sigma_zz(x_i, 0) * a_i``, ``a_i``
the length of floor the contact stands for (:func:`floor_share`: the bottom-row spacing
1, halved on a wall line); :func:`floor_stress` returns ``fz_i / a_i``.  The two corner
contacts, on the wall lines, also carry the discrete boundary layer of the zig-zag side
of the lattice (an ``O(1/h)`` absolute, ``O(1)`` relative, local difference), so the
comparison is made on the other contacts.  With this
mapping the relative difference between the two falls as ``1/h`` as the lattice grows
at fixed aspect ratio (``tests/test_micro_continuum.py``: fitted log-log slopes -0.8 to
-1.1 for isotropic and anisotropic lattices, rigid, frictionless and winkler floors); the residual ``O(1/h)`` is
the discreteness of the lattice (a half-row ambiguity of where the continuum
boundaries sit, the finite load spot), not a fitted parameter.
"""

from __future__ import annotations


import numpy as np

from continuum import Floor, Material, Slab
from continuum.one_sided import check_supported
from core import checks

from .boundary import WALL_KINDS, floor_model
from .effective import effective_moduli
from .network import Network
from .lattice import ROW_SPACING
from .packing import LEFT, RIGHT, Packing

#: Bottom-row particle spacing (diameters): floor springs per unit length = per particle / this.
FLOOR_SPACING = 1.0
#: Area per particle of the triangular lattice (d = 1): weight per unit area = weight per particle / this.
CELL_AREA = ROW_SPACING


def total_weight(net, gravity) -> float:
    """Total weight of ``net`` under :func:`micro.solve`'s ``gravity``: ``gravity`` per
    particle for a network (``N gravity``); for a :class:`micro.Packing` its weight per
    unit mass, so ``gravity * sum(pk.weight)`` over the particles that are not rattlers
    (their weight is dropped by the solve)."""
    g = checks.nonnegative("gravity", gravity)
    if isinstance(net, Packing):
        alive = np.ones(net.n_particles, dtype=bool)
        alive[np.asarray(net.rattlers, dtype=np.int64)] = False
        return float(g * np.asarray(net.weight)[alive].sum())
    return float(net.positions.shape[0] * g)


def body_force(weight, net=None) -> float:
    """The body force per unit area (:class:`continuum.Slab`'s ``gravity``) that stands
    for a weight per particle (:func:`micro.solve`'s ``gravity``).

    Parameters
    ----------
    weight : float
        Weight per particle of a triangular lattice (force units, >= 0); for a
        :class:`micro.Packing` (with ``net``) its weight per unit mass, as
        :func:`micro.solve` takes it.
    net : Network or Packing, optional
        With it (what :func:`equivalent_slab` uses): the network's whole weight
        (:func:`total_weight`) spread over its equivalent slab, ``total / (L h)``, so that
        slab and network put the same total force on the floor.  Without it: the
        lattice's bulk weight density ``weight / (sqrt(3)/2)`` (one particle per cell of
        area ``sqrt(3)/2 d^2``), what the interior of a large lattice carries per unit
        area; the two differ by ``N (sqrt(3)/2) / (L h) - 1`` (the bottom row's and half
        the top row's cells lie outside the slab): ``O(d/h)``.

    Returns
    -------
    float
        Force per unit area (``F d^-2``), pointing down.
    """
    if net is None:
        return checks.nonnegative("weight", weight) / CELL_AREA
    return total_weight(net, weight) / (equivalent_width(net) * equivalent_height(net))


def weight_per_particle(body_force_per_area) -> float:
    """The inverse of the bulk conversion of :func:`body_force`: the weight per particle
    of a triangular lattice (``d = 1``) whose interior carries ``body_force_per_area``,
    ``body_force_per_area * sqrt(3)/2``."""
    return checks.nonnegative("body force", body_force_per_area) * CELL_AREA


def equivalent_height(net) -> float:
    if isinstance(net, Packing):
        return float(net.positions[net.top_particles, 1].mean() - floor_level(net))
    return (net.rows - 1) * ROW_SPACING


def _wall_centre(pk: Packing, side, wall, sign) -> float:
    """Mean ``x`` of the centres of the particles touching ``side`` (or the plane moved
    inwards by a mean radius when none touches it)."""
    p = pk.wall_particles[pk.wall_side == side]
    if p.size:
        return float(pk.positions[p, 0].mean())
    return float(wall + sign * pk.radius.mean())


def equivalent_width(net) -> float:
    if isinstance(net, Packing):
        return _wall_centre(net, RIGHT, net.right_wall, -1.0) - _wall_centre(net, LEFT, net.left_wall, 1.0)
    x = net.positions[:, 0] if "lattice_positions" not in net.meta else net.meta["lattice_positions"][:, 0]
    return float(x[net.right_particles].mean() - x[net.left_particles].mean())


def packing_stiffness(pk: Packing) -> float:
    """The spring ``k`` of the isotropic estimate ``Material.lattice(k, k)`` of a packing
    (module docstring): ``kn n Z l^2 sqrt(3) / 12``, in mean weights per mean diameter."""
    alive = np.ones(pk.n_particles, dtype=bool)
    alive[np.asarray(pk.rattlers, dtype=np.int64)] = False
    b = np.asarray(pk.bonds)
    carrying = (np.asarray(pk.normal_forces) < 0) & alive[b[:, 0]] & alive[b[:, 1]]
    if not carrying.any():
        raise ValueError("pk: no particle contact carries force; the packing has no elastic estimate")
    n_alive = int(alive.sum())
    Z = 2.0 * carrying.sum() / n_alive
    d = pk.positions[b[carrying, 1]] - pk.positions[b[carrying, 0]]
    ell2 = float(np.mean(np.einsum("ij,ij->i", d, d)))
    area = (pk.right_wall - pk.left_wall) * float((pk.positions[alive, 1] + pk.radius[alive]).max() - pk.floor_z)
    return float(pk.kn * (n_alive / area) * Z * ell2 * np.sqrt(3.0) / 12.0)


def floor_level(net) -> float:
    """Height of the continuum floor in the network's frame: the bottom-row centres of
    the lattice (``z = 0.5`` for :func:`micro.triangular_lattice`; the undisplaced ones
    for a disordered network).  A continuum point ``(x, z)`` is the network point
    ``(x, z + floor_level(net))``."""
    z = net.positions[:, 1] if "lattice_positions" not in net.meta else net.meta["lattice_positions"][:, 1]
    return float(np.mean(z[net.floor_particles]))


MODULI = ("lattice", "effective", "effective_orthotropic")


def equivalent_slab(net, floor="rigid", walls="roller", one_sided=False, gravity=0.0, *, moduli="lattice"):
    """The continuum :class:`continuum.Slab` of ``net`` (module docstring).

    Parameters
    ----------
    floor, walls
        As :func:`micro.solve` (a scaled winkler floor is resolved against ``net``).
    one_sided, gravity
        ``one_sided`` gives the continuum of one-sided springs, ``Material.lattice(K1, K2,
        one_sided=True)``; ``gravity`` (weight per particle, as in :func:`micro.solve`; for
        a packing its weight per unit mass) the body force of the module docstring,
        :func:`body_force` of ``net``: body force x ``L h`` = :func:`total_weight`.
    moduli : {"lattice", "effective", "effective_orthotropic"} or continuum.Material
        ``"lattice"``: ``Material.lattice(K1, K2)``, the perfect lattice's Cauchy-Born
        moduli; ``"effective"``: :func:`micro.effective_moduli` of this network (its
        periodic closure: disorder and dilution relaxed non-affinely), couplings ``C16``,
        ``C26`` included (FE only); ``"effective_orthotropic"``: the same without the
        couplings (a realisation's couplings are fluctuations of a statistically
        mirror-symmetric ensemble; the Fourier series needs them zero); a ``Material``:
        that one (e.g. an ensemble mean, :func:`micro.ensemble_moduli`).  Anything but
        ``"lattice"`` is linear elastic (``one_sided`` refused).  A packing: ``"lattice"``
        is its isotropic estimate (module docstring), ``"effective"`` its
        :func:`micro.effective_moduli` (fixed boundary; a frictional packing's with its
        tangential springs and rotations relaxed).

    Raises ``ValueError`` for ``K1 = 0`` with the lattice moduli (no elastic continuum
    limit, see :meth:`continuum.Material.lattice`).
    """
    checks.instance("net", net, (Network, Packing), "a micro.Network or micro.Packing")
    checks.choice("walls", walls, WALL_KINDS)
    if isinstance(net, Packing):
        material = None
        if isinstance(moduli, Material):
            material = moduli
        else:
            checks.choice("moduli", moduli, MODULI)
            if moduli != "lattice":
                # its contact stiffness relaxed non-affinely, boundary held affinely
                # (micro.effective; a frictional packing's rotations relax too)
                material = effective_moduli(net)
                if moduli == "effective_orthotropic":
                    material = material.orthotropic_part()
        if material is not None and one_sided:
            raise ValueError("moduli: a given or effective material is linear elastic; one_sided=True needs "
                             "moduli='lattice'")
        # else the isotropic affine estimate of the module docstring (packings have no K1, K2)
        k = packing_stiffness(net)
        return slab_of(equivalent_width(net), equivalent_height(net), k, k, floor_model(floor), walls,
                       one_sided=one_sided, body_force=body_force(gravity, net), material=material)
    if isinstance(moduli, Material):
        material = moduli
    else:
        checks.choice("moduli", moduli, MODULI)
        material = None
        if moduli != "lattice":
            material = effective_moduli(net)
            if moduli == "effective_orthotropic":
                material = material.orthotropic_part()
    if material is not None and one_sided:
        raise ValueError("moduli: the effective moduli are linear elastic; one_sided=True needs moduli='lattice'")
    return slab_of(equivalent_width(net), equivalent_height(net), net.K1, net.K2, floor_model(floor, net), walls,
                   one_sided=one_sided, body_force=body_force(gravity, net), material=material)


def slab_of(width, height, K1, K2, floor="rigid", walls="roller", one_sided=False, body_force=0.0, *,
            material=None):
    """The continuum slab ``width x height`` of a lattice ``K1, K2`` on ``floor`` between
    ``walls`` (the mapping of the module docstring); ``body_force`` per unit area (the
    slab's ``gravity``); ``material`` replaces ``Material.lattice(K1, K2)``."""
    fm = floor_model(floor)
    if fm.kind == "rigid":
        cf = Floor.rigid()
    elif fm.kind == "frictionless":
        cf = Floor.frictionless()
    else:
        cf = Floor.winkler(fm.kn / FLOOR_SPACING, fm.kt / FLOOR_SPACING)
    # mirror planes through the wall particles' centres are roller walls of the continuum
    if not isinstance(one_sided, (bool, np.bool_)):
        raise ValueError(f"one_sided must be True or False, got {one_sided!r}")
    g = checks.nonnegative("body_force", body_force)
    if material is None:
        material = Material.lattice(K1, K2, one_sided=bool(one_sided))
    slab = Slab(width=width, height=height, material=material, floor=cf,
                walls="roller" if walls == "mirror" else walls, gravity=g)
    if material.one_sided:
        check_supported(slab)  # the slab continuum.solve would refuse: refused here, by name
    return slab


def floor_share(net, x=None) -> np.ndarray:
    """Length of floor each bottom-row contact stands for, in the continuum slab of
    :func:`equivalent_slab`: the bottom-row spacing ``1``, halved for a contact sitting on
    a wall line (``|x| = L/2``: its cell is cut by the wall), 0 outside the walls.

    ``x``: contact positions as returned by ``sol.floor_forces()`` (default: those of
    ``net.floor_particles`` measured from the load particle, sorted).
    """
    if x is None:
        fp = net.floor_particles
        x0 = net.load_x if isinstance(net, Packing) else net.positions[net.load_particle, 0]
        x = np.sort(net.positions[fp, 0] - x0)
    x = np.asarray(x, dtype=np.float64)
    if isinstance(net, Packing):
        x0 = net.load_x
        xl = _wall_centre(net, LEFT, net.left_wall, 1.0) - x0
        xr = _wall_centre(net, RIGHT, net.right_wall, -1.0) - x0
        order = np.argsort(x, kind="stable")
        xs = x[order]
        mid = np.concatenate([[-np.inf], 0.5 * (xs[1:] + xs[:-1]), [np.inf]])
        share = np.empty_like(x)
        share[order] = np.clip(mid[1:], xl, xr) - np.clip(mid[:-1], xl, xr)
        return share
    lat = net.meta.get("lattice_positions", net.positions)
    xl = lat[net.left_particles, 0].mean() - lat[net.load_particle, 0]
    xr = lat[net.right_particles, 0].mean() - lat[net.load_particle, 0]
    left = np.clip(x + 0.5 * FLOOR_SPACING, xl, xr) - np.clip(x - 0.5 * FLOOR_SPACING, xl, xr)
    return left


def floor_stress(sol):
    """Micro floor stress per unit length: ``(x, fz / share)`` (see :func:`floor_share`),
    to lay on ``continuum.series.floor_stress(equivalent_slab(net), force, x)``."""
    x, fz = sol.floor_forces()
    share = floor_share(sol.network, x)
    with np.errstate(divide="ignore", invalid="ignore"):
        return x, np.where(share > 0, fz / np.where(share > 0, share, 1.0), 0.0)
