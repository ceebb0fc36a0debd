"""The data model: a network of disks joined by springs.

A :class:`Network` is a small frozen description: reference positions, radii, bonds
with stiffness and rest length, and the bookkeeping a solver needs to attach the
network to a floor and walls (which particles form the bottom row, the side columns,
the top row, and which particle carries the point load).

Units: lengths in particle diameters ``d = 1``; stiffness in force per unit length
(any force unit).  Coordinates: ``x`` horizontal, ``z`` vertical, floor at ``z = 0``.

Open to friction: every bond also carries a tangential stiffness (zero for the central
springs of this issue) and the network declares ``dofs_per_particle``; a later issue
adds the rotational degree of freedom (3 per particle) and tangential contact springs
without changing this layout.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from core import checks

def bond_vectors(positions: np.ndarray, bonds: np.ndarray) -> np.ndarray:
    """(B, 2) vectors ``x_j - x_i`` of the bonds ``(i, j)`` (shared by networks and packings)."""
    return positions[bonds[:, 1]] - positions[bonds[:, 0]]


#: Bond families, stored in :attr:`Network.family`.
HORIZONTAL, OBLIQUE = 0, 1


@dataclass(frozen=True, eq=False)
class Network:
    """A spring network of disks.

    Attributes
    ----------
    positions : (N, 2) float64
        Reference centres ``(x, z)``.  Lattices are built in the frame in which the
        loaded particle sits at ``x = 0``.
    radius : (N,) float64
        Disk radii (0.5 for the lattices of this package).
    bonds : (B, 2) int64
        Particle indices ``(i, j)``, ``i < j``.
    stiffness : (B,) float64
        Central (normal) spring constants, > 0.
    rest_length : (B,) float64
        Spring rest lengths; the lattices use the initial length, so the reference
        state is force free.
    family : (B,) int8
        :data:`HORIZONTAL` (same lattice row, stiffness ``K1``) or :data:`OBLIQUE`
        (neighbouring rows, ``K2``).
    row, column : (N,) int64
        Lattice row (0 = bottom) and position in the row of every particle.
    floor_particles : (F,) int64
        The bottom row (the particles resting on the floor), sorted by ``x``.
    left_particles, right_particles : int64 arrays
        Particles touching the left / right side wall (the row ends whose disk edge
        reaches the outermost extent of the lattice).
    top_particles : int64 array
        The top row, sorted by ``x``.
    load_particle : int
        The top-row particle nearest the centre (the point force acts on it).
    rows, columns : int
        Number of rows and particles in the longest row.
    K1, K2 : float
        Horizontal and oblique stiffness the lattice was built with.
    tangential_stiffness : (B,) float64
        Tangential contact stiffness (all zero here: frictionless central springs).
    dofs_per_particle : int
        2 (translations); 3 once rotations are added for friction.
    meta : dict
        How the network was built (layout, disorder, cutoff, seed, ...).
    """

    positions: np.ndarray
    radius: np.ndarray
    bonds: np.ndarray
    stiffness: np.ndarray
    rest_length: np.ndarray
    family: np.ndarray
    row: np.ndarray
    column: np.ndarray
    floor_particles: np.ndarray
    left_particles: np.ndarray
    right_particles: np.ndarray
    top_particles: np.ndarray
    load_particle: int
    rows: int
    columns: int
    K1: float
    K2: float
    tangential_stiffness: Optional[np.ndarray] = None
    dofs_per_particle: int = 2
    meta: dict = field(default_factory=dict)

    def __repr__(self):
        # the arrays are attributes; the summary says what network this is
        layout = self.meta.get("layout", "network")
        extra = "".join(f", {k}={self.meta[k]!r}" for k in ("disorder", "cutoff", "seed")
                        if self.meta.get(k) not in (None, 0, 0.0))
        return (f"Network({layout}, {len(self.positions)} particles, {len(self.bonds)} bonds, "
                f"{self.rows} rows x {self.columns} columns, K1={self.K1:g}, K2={self.K2:g}{extra})")

    def __post_init__(self):
        # a network put together by hand (or dataclasses.replace) is checked like a built one:
        # NaN positions or a bond to a missing particle were found deep in the solve
        pos = checks.finite_array("positions", self.positions, shape=(None, 2))
        N = pos.shape[0]
        bonds = checks.index_array("bonds", self.bonds, N, shape=(None, 2))
        B = bonds.shape[0]
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "bonds", bonds)
        radius = checks.finite_array("radius", self.radius)
        if radius.shape not in ((), (N,)) or np.any(radius < 0):
            # (0: the point particles a packing's walls are solved as)
            raise ValueError(f"radius must be >= 0, one per particle ({N}) or one for all")
        stiffness = checks.finite_array("stiffness", self.stiffness, shape=(B,))
        if np.any(stiffness < 0):
            raise ValueError("stiffness must be >= 0 (one per bond)")
        object.__setattr__(self, "stiffness", stiffness)
        object.__setattr__(self, "rest_length", checks.finite_array("rest_length", self.rest_length, shape=(B,)))
        for name in ("floor_particles", "left_particles", "right_particles", "top_particles"):
            object.__setattr__(self, name, checks.index_array(name, getattr(self, name), N, shape=(None,)))
        for name in ("row", "column"):
            if np.asarray(getattr(self, name)).shape != (N,):
                raise ValueError(f"{name} must have one entry per particle ({N})")
        checks.integer("load_particle", self.load_particle, low=0, high=N - 1)
        if self.tangential_stiffness is None:
            object.__setattr__(self, "tangential_stiffness", np.zeros(len(self.bonds)))
        for name in ("positions", "bonds", "stiffness"):
            getattr(self, name).setflags(write=False)

    # ------------------------------------------------------------------ derived
    @property
    def n_particles(self) -> int:
        return len(self.positions)

    @property
    def n_bonds(self) -> int:
        return len(self.bonds)

    @property
    def directions(self) -> np.ndarray:
        """(B, 2) unit vectors from particle ``i`` to particle ``j`` of every bond."""
        d = bond_vectors(self.positions, self.bonds)
        return d / np.linalg.norm(d, axis=1)[:, None]

    @property
    def lengths(self) -> np.ndarray:
        """(B,) current (reference) bond lengths."""
        return np.linalg.norm(bond_vectors(self.positions, self.bonds), axis=1)

    @property
    def boundary_particles(self) -> np.ndarray:
        """Outermost rows and columns: bottom and top rows and both ends of every row."""
        N = self.n_particles
        first = np.full(self.rows, N, dtype=np.int64)
        last = np.full(self.rows, -1, dtype=np.int64)
        idx = np.arange(N)
        np.minimum.at(first, self.row, idx)
        np.maximum.at(last, self.row, idx)
        out = np.concatenate([self.floor_particles, self.top_particles, first, last])
        return np.unique(out)

    def coordination(self) -> np.ndarray:
        """(N,) number of bonds per particle."""
        return np.bincount(self.bonds.ravel(), minlength=self.n_particles)
