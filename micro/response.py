"""The load response of a network: a loaded state less its resting state.

A packing poured or compressed by an engine rests under a pre-stress that the engine's
history made (the pour, the compression, the damping), not the elastic response of its
contact stiffness to its weight: the lateral stress ratio at rest ``sigma_xx / sigma_zz``
measured 0.93 in the paper's poured 80 x 29 packing and 0.35 in a settled hexagonal one,
where the linear continuum of their contact springs gives ``C12 / C22`` (1/3 for the
central-force estimate, 1/7 for the Voigt moduli with tangential springs).  What the
continuum describes is the *increment* of stress the load adds: the loaded state less the
resting state under the same weight, the same floor, walls and friction.  A spring lattice
built stress-free is linear: its loaded state less its state under the weight alone is
exactly its weightless response to the load (to round-off).

:func:`load_response` forms that difference from two solutions of the same network; the
result reads like a micro solution (``floor_forces``, ``boundary_contacts``, and for
packings ``contact_segments``, ``rotations``), so that every tool that reads a solution
(:func:`compare.coarse_grain`, the floor profiles, the distances of
:mod:`compare.measures`) reads the response the same way.  It is exact: the coarse-grained
stress and the floor forces are linear in the contact forces of a geometrically linear
solution, so the difference of the two states' segments (the rest's with their forces
negated) gives the difference of their stresses.

A state the engine rearranged (:func:`micro.rearrange`: disks moved, contacts lost and
gained) is not a solution of the rest's contact network, so its contact-by-contact
difference with the rest is not defined; its *fields* are, whatever the contacts did
(:class:`RearrangedResponse`): the coarse-grained stress (the difference of the two states'
segments, as above: exact) and the floor-force profile on the rest's floor contacts (the
rearranged floor forces spread over their floor cells and gathered on the rest's cells,
less the rest's).  Such a response contains the rearrangement's own change of the weight's
distribution (the settling of the disks the engine moved) besides the load's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .friction import PackingSolution
from .statics import MicroSolution

#: The two states a network can be compared in (:mod:`compare.pipeline`).
STATES = ("total", "response")


def _same(name, a, b, what):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or not np.array_equal(a, b):
        raise ValueError(f"rest: its {name} differ from the loaded state's ({what}); a response is the difference "
                         "of two solutions of the same network with the same floor and walls")


@dataclass(frozen=True, eq=False, repr=False)
class LoadResponse:
    """``loaded - rest`` of two solutions of one spring network (:func:`load_response`).

    Attributes
    ----------
    loaded, rest : micro.MicroSolution
        The loaded state and the resting state (the same network, floor and walls).
    network : micro.Network
    bond_forces : (B,)
        Bond force increments, tension positive.
    displacements : (N, 2)
    external_forces : (N, 2)
        The load the response answers: the point force (and any load the rest has not).
    load_particle : int
    info : dict
        ``state`` ("response"), ``residual`` (the larger of the two states' own residuals).
    """

    loaded: object
    rest: object
    info: dict = field(default_factory=dict)

    @property
    def network(self):
        return self.loaded.network

    @property
    def load_particle(self) -> int:
        return int(self.loaded.load_particle)

    @property
    def bond_forces(self) -> np.ndarray:
        return np.asarray(self.loaded.bond_forces, float) - np.asarray(self.rest.bond_forces, float)

    @property
    def open_bonds(self) -> np.ndarray:
        """(B,) bool: bonds open in both states (they carry no increment)."""
        return np.asarray(self.loaded.open_bonds) & np.asarray(self.rest.open_bonds)

    @property
    def displacements(self) -> np.ndarray:
        return np.asarray(self.loaded.displacements, float) - np.asarray(self.rest.displacements, float)

    @property
    def external_forces(self) -> np.ndarray:
        return np.asarray(self.loaded.external_forces, float) - np.asarray(self.rest.external_forces, float)

    @property
    def rattlers(self) -> np.ndarray:
        return np.union1d(self.loaded.rattlers, self.rest.rattlers).astype(np.int64)

    def floor_forces(self):
        """``(x, fz)``: the floor contacts (as :meth:`micro.MicroSolution.floor_forces`) and the
        vertical force increment on each (negative = pressing down)."""
        x, fz = self.loaded.floor_forces()
        x0, fz0 = self.rest.floor_forces()
        _same("floor contacts", x, x0, "positions")
        return x, np.asarray(fz, float) - np.asarray(fz0, float)

    def boundary_contacts(self):
        """``(particle, point, force)``: the loaded state's boundary contacts, then the rest's
        with their forces negated (the coarse-grained stress is linear in them)."""
        p1, x1, f1 = self.loaded.boundary_contacts()
        p0, x0, f0 = self.rest.boundary_contacts()
        return (np.concatenate([p1, p0]).astype(np.int64), np.concatenate([x1, x0]).reshape(-1, 2),
                np.concatenate([np.asarray(f1, float), -np.asarray(f0, float)]).reshape(-1, 2))

    def net_forces(self) -> np.ndarray:
        """(N, 2) total force increment on every particle: zero when both states balance."""
        return np.asarray(self.loaded.net_forces(), float) - np.asarray(self.rest.net_forces(), float)

    def __repr__(self):
        _, fz = self.floor_forces()
        return (f"{type(self).__name__}({self.network.n_particles} particles; the loaded state less its rest: "
                f"floor force {float(np.sum(fz)):.6g}; residual {self.info.get('residual', float('nan')):.2g})")


@dataclass(frozen=True, eq=False, repr=False)
class PackingResponse(LoadResponse):
    """``loaded - rest`` of two solutions of one packing (:func:`load_response`): also the
    tangential forces, the rotations and the contact half-segments of the coarse-grained
    stress (:meth:`micro.PackingSolution.contact_segments`)."""

    @property
    def tangential_forces(self) -> np.ndarray:
        return np.asarray(self.loaded.tangential_forces, float) - np.asarray(self.rest.tangential_forces, float)

    @property
    def rotations(self) -> np.ndarray:
        return np.asarray(self.loaded.rotations, float) - np.asarray(self.rest.rotations, float)

    @property
    def contact_normal_forces(self) -> np.ndarray:
        return self.loaded.contact_normal_forces - self.rest.contact_normal_forces

    @property
    def contact_tangential_forces(self) -> np.ndarray:
        return self.loaded.contact_tangential_forces - self.rest.contact_tangential_forces

    @property
    def state(self) -> np.ndarray:
        """The loaded state's contact states (open, stick, slip)."""
        return self.loaded.state

    def contact_segments(self):
        """``(start, vector, force)``: the loaded state's half-segments, then the rest's with
        their forces negated (both closed sets: a contact that opens under the load gives back
        its resting force)."""
        s1, v1, f1 = self.loaded.contact_segments()
        s0, v0, f0 = self.rest.contact_segments()
        return (np.concatenate([s1, s0]).reshape(-1, 2), np.concatenate([v1, v0]).reshape(-1, 2),
                np.concatenate([np.asarray(f1, float), -np.asarray(f0, float)]).reshape(-1, 2))

    def net_torques(self) -> np.ndarray:
        """(N,) total torque increment on every particle: zero when both states balance."""
        return np.asarray(self.loaded.net_torques(), float) - np.asarray(self.rest.net_torques(), float)


def _floor_cells(x):
    """Boundaries (n + 1,) of the floor cells of the sorted contact positions ``x`` (n,):
    half-way to the neighbours, the outer cells symmetric about their contact (one mean
    diameter for a lone contact)."""
    if x.size == 1:
        return np.array([x[0] - 0.5, x[0] + 0.5])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def gather_floor_forces(x_from, f_from, x_onto) -> np.ndarray:
    """Floor forces ``f_from`` at the sorted contacts ``x_from``, each spread uniformly over
    its floor cell (:func:`_floor_cells`), gathered on the floor cells of the sorted
    contacts ``x_onto`` (half-way between them, the outer ones unbounded): (m,), the same
    total; on the same contacts it returns ``f_from`` (to round-off)."""
    x_from = np.asarray(x_from, dtype=np.float64)
    f_from = np.asarray(f_from, dtype=np.float64)
    x_onto = np.asarray(x_onto, dtype=np.float64)
    if x_onto.size == 0:
        return np.zeros(0)
    if x_from.size == 0:
        return np.zeros(x_onto.size)
    # the cumulative floor force is piecewise linear between the cells' boundaries
    cum = np.concatenate([[0.0], np.cumsum(f_from)])
    inner = np.interp(0.5 * (x_onto[1:] + x_onto[:-1]), _floor_cells(x_from), cum)
    return np.diff(np.concatenate([[0.0], inner, [cum[-1]]]))


@dataclass(frozen=True, eq=False, repr=False)
class RearrangedResponse(PackingResponse):
    """A state the engine rearranged (:func:`micro.rearrange`) less the resting state of
    the packing it came from, as fields (module docstring): what the floor profile, the
    coarse-grained stress and the distances of :mod:`compare.measures` read.

    ``network`` is the rest's (the frame, floor level, walls and floor cells of the
    comparison); ``floor_forces`` are on the rest's floor contacts; ``contact_segments``
    are the rearranged state's then the rest's with their forces negated (the
    coarse-grained stress of the response is the difference of the two states' to
    round-off); ``displacements``, ``rotations``, ``external_forces``, ``net_forces`` and
    ``net_torques`` are per disk (the disks are the same).  Per-contact quantities
    (``bond_forces``, ``tangential_forces``, ``contact_normal_forces``, ``state``, ...)
    have no difference here and are refused, naming the states to read them from:
    ``loaded`` (the rearranged state, its own contacts) and ``rest``."""

    @property
    def network(self):
        return self.rest.network

    def floor_forces(self):
        """``(x, fz)``: the rest's floor contacts (from the load point, increasing) and the
        vertical force increment on each floor cell (negative = pressing down): the
        rearranged state's floor forces gathered on the rest's cells
        (:func:`gather_floor_forces`) less the rest's.  The total is the difference of the
        two states' floor forces; on unchanged floor contacts each is the contact's.  (The
        coarse-grained floor stress, :func:`compare.contact_stress.floor_stress`, takes the
        two states' fields themselves, not these gathered forces.)"""
        x, fz = self.loaded.floor_forces()
        x0, fz0 = self.rest.floor_forces()
        return x0, gather_floor_forces(x, fz, x0) - np.asarray(fz0, float)

    def _per_contact(self, name):
        raise ValueError(f"{name}: a state rearranged in the engine has other contacts than its rest, so a response "
                         f"has no value per contact; read response.loaded.{name} (the rearranged state) and "
                         f"response.rest.{name}")

    bond_forces = property(lambda self: self._per_contact("bond_forces"))
    tangential_forces = property(lambda self: self._per_contact("tangential_forces"))
    contact_normal_forces = property(lambda self: self._per_contact("contact_normal_forces"))
    contact_tangential_forces = property(lambda self: self._per_contact("contact_tangential_forces"))
    open_bonds = property(lambda self: self._per_contact("open_bonds"))
    state = property(lambda self: self._per_contact("state"))

    def boundary_contacts(self):
        return self._per_contact("boundary_contacts()")

    def __repr__(self):
        _, fz = self.floor_forces()
        return (f"{type(self).__name__}({self.network.n_particles} disks; rearranged in the engine, less the "
                f"packing's rest, as fields: floor force {float(np.sum(fz)):.6g}; "
                f"residual {self.info.get('residual', float('nan')):.2g})")


def _rearranged_of(loaded, rest) -> bool:
    """``loaded`` is a state the engine rearranged from ``rest``'s packing (checked: the
    same disks, ``loaded.network.positions - loaded.displacements`` its resting positions)."""
    if not (isinstance(loaded, PackingSolution) and loaded.network.meta.get("rearranged")):
        return False
    a, b = loaded.network, rest.network
    if a.n_particles != b.n_particles or not np.array_equal(np.asarray(a.radius), np.asarray(b.radius)):
        raise ValueError("rest: its disks are not those of the rearranged state (a rearranged state's response "
                         "is taken from the rest of the packing it came from)")
    origin = np.asarray(a.positions, float) - np.asarray(loaded.displacements, float)
    if not np.allclose(origin, np.asarray(b.positions, float), rtol=0.0, atol=1e-9):
        raise ValueError("rest: its positions are not those the rearranged state moved from (a rearranged state's "
                         "response is taken from the rest of the packing it came from)")
    return True


def load_response(loaded, rest) -> LoadResponse:
    """The loaded state less the resting state of the same network (module docstring).

    Parameters
    ----------
    loaded, rest : micro.MicroSolution or micro.PackingSolution
        Two solutions of one network (the same object, or the same contacts: a packing
        solved with ``gaps`` has its near pairs in both), the same floor and walls; ``rest``
        typically ``micro.solve(net, force=0, ...)`` under the loaded state's weight.
        ``loaded`` may be a state the engine rearranged from ``rest``'s packing
        (:func:`micro.rearrange`: ``loaded.network.meta["rearranged"]``), whose response
        is taken as fields (:class:`RearrangedResponse`).

    Returns
    -------
    LoadResponse, PackingResponse or RearrangedResponse
        Reads like a solution (``floor_forces``, ``boundary_contacts``, for packings
        ``contact_segments`` and ``rotations``); ``info["state"] = "response"``.

    Raises
    ------
    ValueError
        The two are not solutions of one network (named).
    """
    kinds = (PackingSolution, MicroSolution)
    for name, s in (("loaded", loaded), ("rest", rest)):
        if not isinstance(s, kinds):
            raise ValueError(f"{name} must be a micro solution (micro.solve), got {type(s).__name__}")
    # (a rearranged state, micro.RearrangedSolution, is a PackingSolution of its own kind)
    if isinstance(loaded, PackingSolution) != isinstance(rest, PackingSolution):
        raise ValueError(f"rest: a {type(rest).__name__} is not a resting state of a {type(loaded).__name__}")
    if int(loaded.load_particle) != int(rest.load_particle):
        raise ValueError(f"rest: its load particle {rest.load_particle} is not the loaded state's "
                         f"{loaded.load_particle}")
    info = {"state": "response", "residual": max(float(loaded.info.get("residual", 0.0)),
                                                 float(rest.info.get("residual", 0.0)))}
    if _rearranged_of(loaded, rest):
        return RearrangedResponse(loaded, rest, dict(info, rearranged=True))
    if loaded.network is not rest.network:
        _same("positions", loaded.network.positions, rest.network.positions, "another network")
        _same("bonds", loaded.network.bonds, rest.network.bonds, "another contact network")
    if isinstance(loaded, PackingSolution):
        if loaded.contacts.n_contacts != rest.contacts.n_contacts:
            raise ValueError("rest: its contacts differ from the loaded state's (solve both with the same gaps)")
        return PackingResponse(loaded, rest, info)
    return LoadResponse(loaded, rest, info)


__all__ = ["STATES", "LoadResponse", "PackingResponse", "RearrangedResponse", "gather_floor_forces", "load_response"]
