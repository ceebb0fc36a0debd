"""The result of a finite-element solve: the Green's function of the slab, with provenance."""

from __future__ import annotations

import numpy as np

from core import checks
from meshes import TriangleLocator

from .fem import scalar_facet_dofs
from .floor_traction import FloorTrace


class ContinuumSolution:
    """Finite-element solution for one slab and force.

    Attributes
    ----------
    slab, force
        The problem solved.
    mesh : meshes.SlabMesh
    error_estimate : float or None
        Estimated relative error of the floor stress (max over the floor sample points,
        relative to the peak ``|sigma_zz|`` there; away from clamped or free walls by a
        margin, see :mod:`continuum.accuracy` and ``info["accuracy"]``), when the solve was
        asked for an accuracy (``rtol``); ``None`` otherwise.
    info : dict
        ``h_min``, ``h_max``, ``n_elements``, ``n_dofs``, ``order``, ``formulation``, ``solver``,
        ``timings`` (seconds: ``mesh``, ``assemble``, ``solve``, ``recover``, ``total``) and,
        after an ``rtol`` solve, the ``levels`` tried, ``rtol``, ``rtol_met``, ``max_dofs`` and
        ``accuracy`` (the norm the estimate is in: its description, ``x_max``, ``wall_margin``).
    """

    def __init__(self, slab, force, mesh, fe, info, error_estimate=None):
        self.slab, self.force, self.mesh, self._fe = slab, force, mesh, fe
        self.info = info
        self.error_estimate = error_estimate
        self._locator = None  # built on the first bulk evaluation: floor-only runs never need it
        sdofs = scalar_facet_dofs(fe.basis_s, fe.floor_facets)
        self._trace = FloorTrace(fe.basis_s, fe.floor_facets, sdofs)
        self._zdofs = 2 * sdofs + 1
        R = fe.reaction[self._zdofs].copy()
        if slab.walls == "clamped":
            # the floor's two corner nodes are also clamped wall nodes: their reaction holds the
            # wall's shear traction tested with the corner function too, which the floor trace
            # must not carry (measured: an O(1) error at x = +-L/2 that rings over a few floor
            # elements and never converges); take the wall's share out, integrated from the FE stress
            corner, share = self._wall_share_at_floor_corners(sdofs)
            R[corner] -= share
        # traction the floor exerts on the slab, t_z; sigma_zz(x, 0) = -t_z
        self._tz = self._trace.recover(R)
        #: total vertical force the floor exerts on the slab: the sum of the nodal reactions at the
        #: floor (with clamped walls, less the walls' share at the two corner nodes)
        self.floor_reaction = float(R.sum())

    def _wall_share_at_floor_corners(self, sdofs):
        """Positions in ``sdofs`` of the floor's corner nodes and the wall's part of their reaction.

        ``int_wall (sigma n)_z phi_c ds`` over the slab's wall edges at each corner node ``c``
        (``n`` the outward normal, ``(-1, 0)`` left, ``(1, 0)`` right), Gauss-Legendre on each edge.
        """
        mesh, fe = self.mesh, self._fe
        L2 = self.slab.width / 2
        pts = mesh.points
        gx, gw = np.polynomial.legendre.leggauss(fe.basis_s.elem.maxdeg + 3)
        pos, share = [], []
        for side, sign in (("left", -1.0), ("right", 1.0)):
            nodes = np.flatnonzero((np.abs(pts[:, 0] - sign * L2) <= 1e-12 * L2) & (np.abs(pts[:, 1]) <= 1e-12 * L2))
            if len(nodes) != 1:  # pragma: no cover - the corners are geometric vertices
                raise RuntimeError(f"the {side} floor corner is not a mesh node")
            c = int(nodes[0])
            edges = mesh.boundaries[side]
            edges = edges[np.any(edges == c, axis=1)]
            a, b = pts[edges[:, 0]], pts[edges[:, 1]]
            t = 0.5 * (gx + 1.0)
            q = (a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]).reshape(-1, 2)
            ds = (0.5 * np.hypot(*(b - a).T)[:, None] * gw[None, :]).ravel()
            sxz = self._wall_shear(q)
            q_in = q.copy()
            q_in[:, 0] -= sign * 1e-10 * L2
            s = int(fe.basis_s.nodal_dofs[0, c])
            phi = fe.basis_s.probes(q_in.T).tocsc()[:, [s]].toarray().ravel()
            pos.append(int(np.searchsorted(sdofs, s)))
            share.append(float(np.sum(sign * sxz * phi * ds)))
        return np.array(pos), np.array(share)

    def _wall_shear(self, q):
        """The z-traction on a surface of normal x at the points ``q`` (n, 2): ``sxz``."""
        return self.stress(q)[:, 2]

    # ------------------------------------------------------------------ floor
    def floor_stress(self, x) -> np.ndarray:
        """``sigma_zz(x, 0)`` (tension positive) for an array of ``x`` in ``[-L/2, L/2]``.

        From the consistent traction recovery (see :mod:`continuum.floor_traction`): its
        integral over the floor is ``-floor_reaction`` exactly.  For a substrate floor this is
        the stress at the slab/substrate interface.
        """
        x = self._floor_x(x)
        if x.size == 0:
            return np.zeros(x.shape)
        return -self._trace.evaluate(self._tz, self._inside(x.ravel())).reshape(x.shape)

    @property
    def floor_force(self) -> float:
        """``int sigma_zz(x, 0) dx`` over the floor (= minus the total vertical floor reaction)."""
        return -self.floor_reaction

    def floor_displacement(self, x) -> np.ndarray:
        """``u_z(x, 0)`` on the floor, from the trace of the displacement."""
        x = self._floor_x(x)
        if x.size == 0:
            return np.zeros(x.shape)
        return self._trace.evaluate(self._fe.u[self._zdofs], self._inside(x.ravel())).reshape(x.shape)

    def _inside(self, x):
        L2 = self.slab.width / 2
        return np.clip(x, -L2 * (1 - 1e-13), L2 * (1 - 1e-13))

    def _floor_x(self, x):
        x = checks.finite_array("x", x)
        L2 = self.slab.width / 2
        if np.any(np.abs(x) > L2 * (1 + 1e-12)):
            raise ValueError(f"x must lie on the floor, in [-{L2:g}, {L2:g}]")
        return x

    # ------------------------------------------------------------------ bulk
    def _locate(self, points):
        pts = checks.finite_array("points", points, shape=(None, 2))
        L2, h = self.slab.width / 2, self.slab.height
        z_low = -self.slab.floor.depth if self.slab.floor.kind == "substrate" else 0.0
        tol = 1e-12 * max(L2, h)
        if np.any((np.abs(pts[:, 0]) > L2 + tol) | (pts[:, 1] > h + tol) | (pts[:, 1] < z_low - tol)):
            raise ValueError(f"points must lie in the slab, -{L2:g} <= x <= {L2:g}, {z_low:g} <= z <= {h:g}")
        # onto the slab's rectangle (points outside it by round-off); the locator takes points on
        # an element's edge (barycentric >= -1e-9), so a boundary point is located where it is:
        # nudged inside (by 1e-10 of the slab, as before), a node of a small element at the load
        # moved the field interpolated there by 2e-8 of its element
        q = np.column_stack([np.clip(pts[:, 0], -L2, L2), np.clip(pts[:, 1], z_low, h)])
        basis = self._fe.basis_u
        if self._locator is None:
            self._locator = TriangleLocator(basis.mesh.p, basis.mesh.t)
        cells = self._locator(q)
        if np.any(cells < 0):
            # cannot happen for points inside the slab's rectangle(s); kept as a clear refusal
            raise ValueError(f"{np.count_nonzero(cells < 0)} point(s) lie in no triangle of the mesh")
        X = basis.mapping.invF(q.T[:, :, None], tind=cells)
        return pts, cells, X

    def displacement(self, points) -> np.ndarray:
        """``(u_x, u_z)`` at ``points`` (n, 2) -> (n, 2), interpolated from the FE field."""
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros((0, 2))
        _, cells, X = self._locate(pts)
        fe = self._fe
        b = fe.basis_u
        out = np.zeros((len(pts), 2))
        for k in range(b.Nbfun):
            phi = b.elem.gbasis(b.mapping, X, k, tind=cells)[0]
            coef = fe.u[b.element_dofs[k, cells]]
            out += (np.asarray(phi)[:, :, 0] * coef).T
        return out

    def _strain_at(self, pts):
        """Voigt strain ``(exx, ezz, gxz)`` (3, n) of the FE field at ``pts`` (n, 2), with the
        triangle holding each point and its reference coordinates."""
        _, cells, X = self._locate(pts)
        return self._strain_in(cells, X), cells, X

    def _strain_in(self, cells, X):
        """Voigt strain (3, n) at the reference coordinates ``X`` (2, n, 1) of the triangles
        ``cells`` (n,)."""
        fe = self._fe
        b = fe.basis_u
        # in the slab the strain comes from u less its rigid-body part (fe.u_strain): a large
        # rigid motion (a stiff slab on a soft floor) would swamp it in round-off
        in_slab = self.mesh.region[cells] == 0
        u, u_slab = fe.u, fe.u_strain
        grad = np.zeros((2, 2, len(cells)))
        for k in range(b.Nbfun):
            phi = b.elem.gbasis(b.mapping, X, k, tind=cells)[0]
            dofs = b.element_dofs[k, cells]
            coef = np.where(in_slab, u_slab[dofs], u[dofs])
            grad += phi.grad[:, :, :, 0] * coef
        return np.stack([grad[0, 0], grad[1, 1], grad[0, 1] + grad[1, 0]])

    def stress(self, points) -> np.ndarray:
        """Stress ``(sxx, szz, sxz)`` at ``points`` (n, 2) -> (n, 3), tension positive.

        Evaluated from the FE field in the triangle containing each point (on an edge: one of
        them): ``C_r eps(u) + p m`` in the mixed formulation, ``C eps(u)`` otherwise.  It is
        discontinuous across elements and converges one order slower than the displacement
        (``O(h^order)`` away from the load); near the load point it is singular (``~1/r``) and
        the FE stress is only meaningful a few elements away.  For the floor, prefer
        :meth:`floor_stress`, which is equilibrium-consistent.
        """
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros((0, 3))
        _, cells, X = self._locate(pts)
        return self._stress_in(cells, X)

    def _stress_in(self, cells, X) -> np.ndarray:
        """Stress (n, 3) at the reference coordinates ``X`` (2, n, 1) of the triangles
        ``cells`` (n,): the value inside that triangle (the FE stress jumps between them)."""
        eps = self._strain_in(cells, X)
        fe = self._fe
        region = self.mesh.region[cells]
        out = np.zeros((len(cells), 3))
        for r, reg in enumerate(fe.regions):
            sel = region == r
            if not np.any(sel):
                continue
            out[sel] = (reg.split.C_r @ eps[:, sel]).T
            if reg.split.mixed:
                bp = reg.basis_p
                pfull = np.zeros(bp.N)
                pfull[reg.p_dofs] = fe.x[reg.p_slice]
                p = np.zeros(np.count_nonzero(sel))
                for k in range(bp.Nbfun):
                    phi = bp.elem.gbasis(bp.mapping, X[:, sel], k, tind=cells[sel])[0]
                    p += np.asarray(phi)[:, 0] * pfull[bp.dofs.element_dofs[k, cells[sel]]]
                out[sel, 0] += reg.split.m[0] * p
                out[sel, 1] += reg.split.m[1] * p
        return out

    def _repr_parts(self) -> str:
        """The one-line summary shared by the FE solutions' reprs: the slab, the load, the
        floor force total and how it was computed."""
        i, sl, f = self.info, self.slab, self.force
        est = "" if self.error_estimate is None else f", error estimate {self.error_estimate:.2g}"
        if "rtol" in i:
            est += f" (rtol {i['rtol']:g}{'' if i.get('rtol_met', True) else ', not met'})"
        return (f"slab {sl.width:g} x {sl.height:g}, {sl.material.label}, floor {sl.floor.kind}, walls {sl.walls}"
                + (f", gravity {sl.gravity:g} per unit area" if sl.gravity else "")
                + f"; force {f.magnitude:g} at {f.angle:g} deg; floor force {self.floor_force:.6g}; "
                f"P{i['order']} {i.get('formulation', '')}, {i['n_elements']} elements, {i['n_dofs']} dofs, "
                f"solver={i['solver']!r}{est}")

    def __repr__(self):
        return f"ContinuumSolution({self._repr_parts()})"
