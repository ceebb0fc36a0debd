"""The data model of a packing: disks in contact, at rest between two walls on a floor.

A :class:`Packing` is what a deposition (or compression) protocol returns and what the
frictional statics of :func:`micro.solve` start from.  It is a contact network: the
particle-particle contacts are its bonds (so every tool that reads ``positions``,
``radius`` and ``bonds`` accepts it), and the contacts with the floor and the two side
walls are listed beside them.

Units: lengths in mean particle diameters (the mean diameter is 1), forces in mean
particle weights (the mean weight is 1, gravity points along ``-z``).  Stiffnesses are
in mean weights per mean diameter (the paper's ``kn = 3000 m g / R`` is 6000 here).
Coordinates: ``x`` horizontal, ``z`` vertical, floor at ``z = 0``, the walls at
``x = left_wall`` and ``x = right_wall``.  Signs: normal forces tension positive (so a
resting contact has a normal force <= 0); the tangential force of contact ``(i, j)`` is
the force on ``j`` along ``t = (-n_z, n_x)``, with ``n`` the unit vector from ``i`` to
``j``; the force on ``i`` is the opposite.  For a wall contact ``n`` points from the
particle to the wall (``(0, -1)`` for the floor) and the tangential force is the force
the particle exerts on the wall along ``t``.

Contact model (linear spring-dashpot, as LAMMPS ``pair granular`` with ``hooke`` normal
and ``linear_history`` tangential and a Coulomb limit): normal force
``-kn * overlap`` with ``overlap = r_i + r_j - |x_j - x_i|`` (> 0 in contact), tangential
spring ``-kt * xi`` with ``|kt xi| <= mu |f_n|``.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Optional

import numpy as np

from .network import bond_vectors

#: Wall kinds, stored in :attr:`Packing.wall_side` (``TOP``: the lid of a compressed packing).
FLOOR, LEFT, RIGHT, TOP = 0, 1, 2, 3


@dataclass(frozen=True, eq=False)
class Packing:
    """A packing of disks at rest.

    Attributes
    ----------
    positions : (N, 2) float64
        Disk centres ``(x, z)``, in the frame in which the loaded particle sits at ``x = 0``
        (a packing rearranged by the engine, :func:`micro.rearrange`, keeps the frame of the
        packing it came from: :attr:`load_x`).
    radius : (N,) float64
        Disk radii (mean diameter 1).
    weight : (N,) float64
        Particle weights (mean 1; proportional to the disk area).
    bonds : (C, 2) int64
        Particle-particle contacts ``(i, j)``, ``i < j``.
    normal_forces : (C,) float64
        Resting normal contact forces, tension positive (<= 0).
    tangential_forces : (C,) float64
        Resting tangential forces (see the module docstring for the sign).
    tangential_displacement : (C,) float64
        The tangential springs' elastic stretch ``xi`` (history), with
        ``tangential_forces = -kt * xi`` up to the Coulomb cap.
    wall_particles : (W,) int64
        Particles in contact with the floor or a wall.
    wall_side : (W,) int8
        :data:`FLOOR`, :data:`LEFT`, :data:`RIGHT` or (compressed packings only) :data:`TOP`.
    wall_normal_forces, wall_tangential_forces, wall_tangential_displacement : (W,) float64
        The same for the wall contacts.
    left_wall, right_wall : float
        ``x`` of the side-wall planes.
    kn, kt : float
        Normal and tangential contact stiffness (mean weights per mean diameter).
    friction, wall_friction : float
        Coulomb coefficients between particles and with the walls and floor.
    gravity : float
        Weight per unit mass the packing rests under (1 for poured packings, 0 for
        compressed ones).
    top_particles : (T,) int64
        The particles of the top layer, sorted by ``x``.
    load_particle : int
        The top-layer particle nearest the centre (the point force acts on it).
    rattlers : (R,) int64
        Particles that carry no force in the resting state (fewer than the contacts
        needed to hold them); kept in the packing, taken out of solves.
    floor_z : float
        ``z`` of the floor (0).
    top_z : float, optional
        Height of the free top surface: the mean of ``z + r`` over the top layer.
    top_wall : float, optional
        ``z`` of the lid (normal ``(0, 1)`` from the particle) of a compressed packing;
        ``None`` for a poured one.
    top_force : float
        Downward force (mean weights) on each particle of ``top_particles`` that the
        packing rests under (:func:`micro.deposit` with ``top_force``; 0 otherwise).
    meta : dict
        How it was made: protocol, engine and version, seed, polydispersity and size
        distribution, number of steps, final kinetic energy per particle, wall time.
    """

    positions: np.ndarray
    radius: np.ndarray
    weight: np.ndarray
    bonds: np.ndarray
    normal_forces: np.ndarray
    tangential_forces: np.ndarray
    tangential_displacement: np.ndarray
    wall_particles: np.ndarray
    wall_side: np.ndarray
    wall_normal_forces: np.ndarray
    wall_tangential_forces: np.ndarray
    wall_tangential_displacement: np.ndarray
    left_wall: float
    right_wall: float
    kn: float
    kt: float
    friction: float
    wall_friction: float
    gravity: float
    top_particles: np.ndarray
    load_particle: int
    rattlers: np.ndarray
    meta: dict = field(default_factory=dict)
    floor_z: float = 0.0
    top_z: Optional[float] = None
    top_wall: Optional[float] = None
    top_force: float = 0.0

    def __repr__(self):
        # the arrays are attributes; the summary says what packing this is
        protocol = self.meta.get("protocol", "packing")
        seed = self.meta.get("seed")
        return (f"Packing({protocol}, {len(self.positions)} particles, {len(self.bonds)} contacts"
                f" + {len(self.wall_particles)} with walls, {len(self.rattlers)} rattlers, "
                f"kn={self.kn:g}, kt={self.kt:g}, friction={self.friction:g}, "
                f"wall_friction={self.wall_friction:g}, gravity={self.gravity:g}"
                + (f", seed={seed!r}" if seed is not None else "") + ")")

    def __post_init__(self):
        for name in ("positions", "radius", "weight", "bonds", "normal_forces", "tangential_forces",
                     "tangential_displacement", "wall_particles", "wall_side", "wall_normal_forces",
                     "wall_tangential_forces", "wall_tangential_displacement"):
            arr = getattr(self, name)
            if isinstance(arr, np.ndarray):
                arr.setflags(write=False)

    # ------------------------------------------------------------------ derived
    @property
    def n_particles(self) -> int:
        return len(self.positions)

    @property
    def n_bonds(self) -> int:
        return len(self.bonds)

    @property
    def load_x(self) -> float:
        """``x`` of the load point, from which floor positions are measured (d): the loaded
        particle's centre; for a packing rearranged by the engine (:func:`micro.rearrange`,
        whose loaded disk may have rolled away) where that disk rested before the hand-over
        (``meta["load_x"]``), so that its floor lies in the frame of the packing it came from
        and of the continuum's load point."""
        if "load_x" in self.meta:
            return float(self.meta["load_x"])
        return float(self.positions[self.load_particle, 0])

    @property
    def frictional(self) -> bool:
        """True when tangential springs act (``kt > 0`` and some friction)."""
        return self.kt > 0 and max(self.friction, self.wall_friction) > 0

    def resting_load(self) -> np.ndarray:
        """(N, 2) the external force the packing rests under: its weight (``gravity``
        times ``weight``) and ``top_force`` on each top-layer particle, along ``-z``."""
        f = np.zeros((self.n_particles, 2))
        f[:, 1] = -self.gravity * np.asarray(self.weight, dtype=np.float64)
        f[np.asarray(self.top_particles, dtype=np.int64), 1] -= self.top_force
        return f

    @property
    def floor_particles(self) -> np.ndarray:
        """Particles touching the floor, sorted by ``x``."""
        p = self.wall_particles[self.wall_side == FLOOR]
        return p[np.argsort(self.positions[p, 0], kind="stable")]

    @property
    def directions(self) -> np.ndarray:
        """(C, 2) unit vectors from particle ``i`` to particle ``j`` of every contact."""
        d = bond_vectors(self.positions, self.bonds)
        return d / np.linalg.norm(d, axis=1)[:, None]

    @property
    def overlaps(self) -> np.ndarray:
        """(C,) ``r_i + r_j - |x_j - x_i|`` of every contact (> 0 in contact)."""
        return self.radius[self.bonds].sum(axis=1) - np.linalg.norm(bond_vectors(self.positions, self.bonds), axis=1)

    def coordination(self) -> np.ndarray:
        """(N,) number of contacts per particle, wall contacts included."""
        n = np.bincount(self.bonds.ravel(), minlength=self.n_particles)
        return n + np.bincount(self.wall_particles, minlength=self.n_particles)

    def balance(self):
        """Force and torque left on every particle by its contacts, walls and weight.

        Returns
        -------
        force : (N, 2)
            Net force (mean weights): contacts + walls + :meth:`resting_load`.
        torque : (N,)
            Net torque about the centre (mean weights x mean diameters, counter-clockwise
            in the ``(x, z)`` plane positive), with LAMMPS's lever arms: ``r_i - overlap / 2``
            for particle contacts, ``r`` for wall contacts.
        """
        out = net_load(self.n_particles, self.positions, self.radius, self.bonds, self.normal_forces,
                       self.tangential_forces, self.wall_particles, self.wall_side, self.wall_normal_forces,
                       self.wall_tangential_forces, self.weight, self.gravity,
                       top=self.resting_load()[:, 1] + self.gravity * np.asarray(self.weight))
        return out[:, :2], out[:, 2]

    # ------------------------------------------------------------------ files
    def save(self, path) -> Path:
        """Write the packing to ``path`` (``.npz``, uncompressed; written to a temporary
        file in the same folder and renamed, so a reader never sees half a file).

        Every field is stored: the arrays as they are, the scalars as 0-d arrays, ``meta``
        as JSON (it must hold JSON values only: numbers, strings, lists, dicts, None).
        :meth:`load` gives back an equal packing.
        """
        path = Path(path)
        if path.suffix != ".npz":
            raise ValueError(f"path must end in .npz, got {str(path)!r}")
        arrays = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "meta":
                arrays["meta_json"] = np.array(json.dumps(_json_meta(v), sort_keys=True))
            elif v is None:
                continue  # optional scalars (top_z, top_wall) absent stay None
            else:
                arrays[f.name] = np.asarray(v)
        arrays["format"] = np.array(PACKING_FORMAT)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".npz.tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **arrays)
                fh.flush()
                os.fsync(fh.fileno())
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 is for secrets; a cache is shared
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(cls, path) -> "Packing":
        """Read a packing written by :meth:`save`.

        Raises
        ------
        ValueError
            The file is not a packing of this format (names the missing field).
        """
        path = Path(path)
        with np.load(path, allow_pickle=False) as z:
            if "format" not in z.files or int(z["format"]) != PACKING_FORMAT:
                raise ValueError(f"{path}: not a packing file of format {PACKING_FORMAT}")
            kw = {}
            for f in fields(cls):
                if f.name == "meta":
                    kw["meta"] = json.loads(str(z["meta_json"]))
                elif f.name in z.files:
                    v = z[f.name]
                    kw[f.name] = v if f.name in _ARRAYS else v.item()
                elif f.name not in _OPTIONAL:
                    raise ValueError(f"{path}: the packing file has no field {f.name!r}")
        return cls(**kw)

    def friction_excess(self):
        """``|f_t| - mu |f_n|`` of every particle contact (C,) and wall contact (W,); <= 0
        inside the friction cone, 0 on it (sliding)."""
        return (np.abs(self.tangential_forces) - self.friction * np.abs(self.normal_forces),
                np.abs(self.wall_tangential_forces) - self.wall_friction * np.abs(self.wall_normal_forces))


#: Version of the ``.npz`` layout of :meth:`Packing.save`.
PACKING_FORMAT = 1
_ARRAYS = ("positions", "radius", "weight", "bonds", "normal_forces", "tangential_forces",
           "tangential_displacement", "wall_particles", "wall_side", "wall_normal_forces",
           "wall_tangential_forces", "wall_tangential_displacement", "top_particles", "rattlers")
_OPTIONAL = ("floor_z", "top_z", "top_wall")


def _json_meta(v):
    """``meta`` with numpy scalars and arrays turned into JSON values."""
    if isinstance(v, dict):
        return {str(k): _json_meta(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_meta(x) for x in v]
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def wall_normals(side):
    """(W, 2) unit normals from the particle to the wall of each wall contact."""
    table = np.array([[0.0, -1.0], [-1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    return table[np.asarray(side, dtype=np.int64)]


def net_load(n, pos, radius, bonds, fn, ft, wp, ws, wfn, wft, weight, gravity, top=None):
    """(N, 3): net force ``(x, z)`` and torque on every particle from its contacts, walls and
    weight (see :meth:`Packing.balance`; arrays as the :class:`Packing` fields); ``top``
    (N,), optional: a further vertical external force (``-top_force`` on the top layer)."""
    i, j = bonds[:, 0], bonds[:, 1]
    d = pos[j] - pos[i]
    r = np.linalg.norm(d, axis=1)
    nrm = d / r[:, None]
    t = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    ov = radius[i] + radius[j] - r
    # the force on j is -f_n n + f_t t (f_n tension positive), its opposite on i
    f_j = -fn[:, None] * nrm + ft[:, None] * t
    out = np.zeros((n, 3))
    np.add.at(out[:, :2], j, f_j)
    np.add.at(out[:, :2], i, -f_j)
    np.add.at(out[:, 2], i, -(radius[i] - 0.5 * ov) * ft)
    np.add.at(out[:, 2], j, -(radius[j] - 0.5 * ov) * ft)
    wn = wall_normals(ws)
    wt = np.column_stack([-wn[:, 1], wn[:, 0]])
    # on the particle: f_n n (pushing it off the wall when f_n < 0) and -f_t t
    np.add.at(out[:, :2], wp, wfn[:, None] * wn - wft[:, None] * wt)
    np.add.at(out[:, 2], wp, -radius[wp] * wft)
    out[:, 1] -= gravity * weight
    if top is not None:
        out[:, 1] += top
    return out


def find_rattlers(n, bonds, wall_particles, needed, carrying=None, wall_carrying=None):
    """Particles with fewer than ``needed`` (int or (N,) ints) force-carrying contacts,
    pruned to a fixed point.

    Taking a rattler out takes its contacts from its neighbours, which may then become
    rattlers too.  ``carrying`` (C,) and ``wall_carrying`` (W,) bool select the contacts that
    carry force (default all).
    """
    alive = np.ones(len(bonds), bool) if carrying is None else np.asarray(carrying, bool).copy()
    walls = wall_particles if wall_carrying is None else wall_particles[np.asarray(wall_carrying, bool)]
    wall_count = np.bincount(walls, minlength=n)
    rattler = np.zeros(n, bool)
    while True:
        count = np.bincount(bonds[alive].ravel(), minlength=n) + wall_count
        new = (count < needed) & ~rattler
        if not new.any():
            return np.flatnonzero(rattler)
        rattler |= new
        alive &= ~(rattler[bonds[:, 0]] | rattler[bonds[:, 1]])
        wall_count = np.where(rattler, 0, wall_count)


def rattler_threshold(n, weighted, frictional, loaded=()):
    """(N,) contacts a disk needs to be held: 2 under a load (its weight, or a force on
    the ``loaded`` particles) or with friction, else 3.

    A frictionless disk without a load balances only compressive forces that span the
    plane, three at least (two would have to be collinear and opposite: a disk squeezed
    between two, which buckles); a loaded one, or a frictional one (contact forces inside
    their cones), can rest on two.  One never holds a disk: it rolls off."""
    needed = np.full(n, 2 if weighted or frictional else 3, dtype=np.int64)
    needed[np.asarray(loaded, dtype=np.int64)] = 2
    return needed
