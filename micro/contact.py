"""Contact kinematics of a packing of disks with rotations (geometrically linear).

Every particle has three degrees of freedom, flattened particle-major as
``(u_x, u_z, theta)`` (``theta`` counter-clockwise in the ``(x, z)`` plane, radians).
A contact ``c`` between particle ``i`` and particle ``j`` (or a wall, which plays
``j`` and does not move) has the unit normal ``n`` from ``i`` to ``j`` (for a wall:
from the particle to the wall) and the tangent ``t = (-n_z, n_x)``, the conventions of
:class:`micro.packing.Packing`.

The contact point lies on the line of centres, split at the middle of the overlap:
``l_i = r_i - overlap / 2`` from ``i`` and ``l_j = r_j - overlap / 2`` from ``j``
(``l_i + l_j = |x_j - x_i|``); on a wall it is the point of the disk's surface facing
the plane (``l_i = r_i``, overlap ``r_i`` minus the distance from the centre to the plane
beyond it), the lever arm of LAMMPS's ``fix wall/gran``: the engine's resting state
balances its torques with it, so that the statics start from a balanced state (with the
foot of the perpendicular, ``r_i - overlap``, the resting torques of a poured frictional
packing were off by ``overlap x f_t``, 1e-2 mean weights x diameters, four orders above the
engine's rest).  To linear order the contact
point of ``j`` moves by ``u_j - theta_j l_j t`` and that of ``i`` by
``u_i + theta_i l_i t``, so the normal extension and the tangential relative
displacement (of ``j``'s contact point relative to ``i``'s) are

    e_n = n . (u_j - u_i),        s = t . (u_j - u_i) - l_i theta_i - l_j theta_j ,

the rows of the sparse matrices ``Gn`` and ``Gt`` (M x 3N).  With the normal force
``f_n`` (tension positive) and the tangential force ``f_t`` (on ``j`` along ``t``), the
force on ``j`` is ``-f_n n + f_t t``, that on ``i`` its opposite, and the torque on
``i`` is ``-l_i f_t`` (and on ``j`` ``-l_j f_t``): the generalised contact forces on the
dofs are ``-Gn^T f_n + Gt^T f_t`` (so force and torque balance are one vector identity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .packing import FLOOR, LEFT, RIGHT, TOP

#: Unit normals (particle to wall) of the walls, by wall kind.
WALL_NORMAL = {FLOOR: (0.0, -1.0), LEFT: (-1.0, 0.0), RIGHT: (1.0, 0.0), TOP: (0.0, 1.0)}


@dataclass(frozen=True, eq=False)
class Contacts:
    """All contacts of a packing, particle-particle first, then the walls.

    Attributes
    ----------
    i, j : (M,) int64
        Particles; ``j = -1`` for a wall contact.
    side : (M,) int8
        -1 for particle-particle contacts, else the wall kind (``FLOOR``, ``LEFT``, ``RIGHT``,
        ``TOP``: the lid of a compressed packing).
    normal, tangent : (M, 2)
        ``n`` and ``t = (-n_z, n_x)``.
    li, lj : (M,)
        Distances from the centres of ``i`` and ``j`` to the contact point (``lj = 0`` on walls).
    n_pairs : int
        Number of particle-particle contacts (the first ``n_pairs`` rows).
    reach : (M,), optional
        Distance from the centre of ``i`` to the contact point: ``li`` for particle
        contacts, the distance to the plane for wall contacts (whose lever ``li`` is the
        radius); :meth:`points` puts wall contacts on their planes.
    """

    i: np.ndarray
    j: np.ndarray
    side: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    li: np.ndarray
    lj: np.ndarray
    n_pairs: int
    reach: np.ndarray = None

    @property
    def n_contacts(self) -> int:
        return len(self.i)

    @property
    def wall(self) -> np.ndarray:
        return self.j < 0

    def points(self, positions) -> np.ndarray:
        """(M, 2) contact points: on the line of centres for particle contacts, on the plane
        for wall contacts (``reach``: the distance from the centre, ``li`` where not given)."""
        reach = self.li if self.reach is None else self.reach
        return positions[self.i] + reach[:, None] * self.normal

    def slots(self, sel=None, dof_of=None):
        """Column slots and coefficients of the rows of ``Gn`` and ``Gt``.

        ``sel`` selects contacts (default all); ``dof_of`` (3N,) renumbers the dofs
        (-1: not in the solve).  Returns ``cols`` (M, 6) int64 (``i``'s x, z, theta, then
        ``j``'s; -1 where absent: walls, removed dofs) and the coefficients ``gn``, ``gt``
        (M, 6) of ``e_n`` and ``s``."""
        sel = np.arange(self.n_contacts) if sel is None else np.asarray(sel)
        i, j, w = self.i[sel], self.j[sel], self.wall[sel]
        jj = np.where(w, 0, j)
        cols = np.column_stack([3 * i, 3 * i + 1, 3 * i + 2, 3 * jj, 3 * jj + 1, 3 * jj + 2]).astype(np.int64)
        if dof_of is not None:
            cols = dof_of[cols]
        cols[w, 3:] = -1
        n, t = self.normal[sel], self.tangent[sel]
        z = np.zeros(len(sel))
        gn = np.column_stack([-n[:, 0], -n[:, 1], z, n[:, 0], n[:, 1], z])
        gt = np.column_stack([-t[:, 0], -t[:, 1], -self.li[sel], t[:, 0], t[:, 1], -self.lj[sel]])
        return cols, gn, gt

    @staticmethod
    def csr(cols, g, n_dof):
        """The (M, n_dof) CSR matrix of slots ``cols`` with coefficients ``g``."""
        ok = cols >= 0
        rows = np.broadcast_to(np.arange(len(cols))[:, None], cols.shape)[ok]
        return sp.csr_matrix((g[ok], (rows, cols[ok])), shape=(len(cols), n_dof))

    def matrices(self, n_particles):
        """``(Gn, Gt)``: (M, 3N) CSR maps from the dofs to ``e_n`` and ``s``."""
        cols, gn, gt = self.slots()
        return self.csr(cols, gn, 3 * n_particles), self.csr(cols, gt, 3 * n_particles)


def contacts(pk) -> Contacts:
    """The :class:`Contacts` of a :class:`~micro.packing.Packing` (its bonds, then its
    wall contacts in the packing's order)."""
    pos, r = pk.positions, pk.radius
    b = np.asarray(pk.bonds, dtype=np.int64).reshape(-1, 2)
    d = pos[b[:, 1]] - pos[b[:, 0]]
    dist = np.hypot(d[:, 0], d[:, 1])
    n_pp = d / dist[:, None]
    overlap = r[b[:, 0]] + r[b[:, 1]] - dist
    li_pp = r[b[:, 0]] - 0.5 * overlap
    lj_pp = r[b[:, 1]] - 0.5 * overlap
    wp = np.asarray(pk.wall_particles, dtype=np.int64)
    ws = np.asarray(pk.wall_side, dtype=np.int8)
    n_w = np.array([WALL_NORMAL[k] for k in (FLOOR, LEFT, RIGHT, TOP)])[ws] if len(ws) else np.zeros((0, 2))
    top = np.nan if getattr(pk, "top_wall", None) is None else pk.top_wall
    gap = np.select([ws == FLOOR, ws == LEFT, ws == RIGHT, ws == TOP],
                    [pos[wp, 1] - pk.floor_z, pos[wp, 0] - pk.left_wall, pk.right_wall - pos[wp, 0],
                     top - pos[wp, 1]], np.nan)
    # the disk's surface point, not the foot on the plane (module docstring); NaN kept for a
    # lid without a plane, and a centre beyond its plane is no contact
    li_w = np.where(gap > 0, r[wp], np.where(np.isnan(gap), np.nan, gap))
    normal = np.concatenate([n_pp, n_w]).reshape(-1, 2)
    tangent = np.column_stack([-normal[:, 1], normal[:, 0]])
    return Contacts(
        i=np.concatenate([b[:, 0], wp]), j=np.concatenate([b[:, 1], np.full(len(wp), -1, dtype=np.int64)]),
        side=np.concatenate([np.full(len(b), -1, dtype=np.int8), ws]), normal=normal, tangent=tangent,
        li=np.concatenate([li_pp, li_w]), lj=np.concatenate([lj_pp, np.zeros(len(wp))]), n_pairs=len(b),
        reach=np.concatenate([li_pp, gap]))


def contact_forces(ct: Contacts, fn, ft) -> np.ndarray:
    """(M, 2) force on particle ``i`` of every contact: ``f_n n - f_t t``."""
    return fn[:, None] * ct.normal - ft[:, None] * ct.tangent
