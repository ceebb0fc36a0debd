"""A Cosserat (micropolar) plane-strain slab: displacement ``(u_x, u_z)`` and microrotation ``phi``.

Kinematics (``phi`` counter-clockwise in the ``(x, z)`` plane, ``x`` right, ``z`` up; the
sign of the particles' rotations in :mod:`micro.contact`)::

    e_ij = du_j/dx_i - eps_ij phi        (eps_xz = 1, eps_zx = -1)
    k_i  = dphi/dx_i

so ``e_xz = du_z/dx - phi`` and ``e_zx = du_x/dz + phi``; a rigid rotation
(``u = theta (-z, x)``, ``phi = theta``) strains nothing.  The symmetric part of ``e`` is the
classical strain; its antisymmetric part is ``omega - phi`` with the macro-rotation
``omega = (du_z/dx - du_x/dz) / 2``.

Isotropic constitutive law (``sigma_ij``: force component ``j`` on a surface of normal ``i``;
``m_i``: couple per unit length on a surface of normal ``i``)::

    sigma_ij = lambda e_kk delta_ij + (mu + mu_c) e_ij + (mu - mu_c) e_ji
    m_i      = B k_i

from the energy density ``W = W_classical(eps(u)) + 2 mu_c (omega - phi)**2 + (B/2) |grad phi|**2``.
It is positive definite iff ``mu > 0``, ``lambda + mu > 0`` (the plane-strain classical part),
``mu_c > 0`` and ``B > 0``; ``mu_c = 0`` (the rotation decouples: ``u`` is the classical field
exactly) or ``B = 0`` (``phi = omega`` pointwise: the classical field again, for
``mu_c > 0``) are accepted as the two classical limits, not both.  The characteristic
(bending) length is ``l = sqrt(B / (4 mu))`` and the coupling number
``N = sqrt(mu_c / (mu + mu_c))``: a layer's rotation boundary layer decays over ``l / N``
(:func:`sheared_layer`).

Equilibrium: ``d_i sigma_ij = 0`` and ``d_i m_i + sigma_xz - sigma_zx = 0``.  Results are
returned in the convention of :func:`compare.coarse_grain` (``full=True``): ``s_ab`` with
``a`` the force component and ``b`` the surface normal (traction ``t_a = s_ab n_b``), so
``sxz = sigma_zx`` is the flux of x-force through horizontal lines; the stress is returned
whole, ``(n, 4)``: ``sxx, szz, sxz, szx``, and ``sxz - szx = div m``.

Finite elements (scikit-fem, on the meshes of :mod:`meshes` like the classical slab): Pk
displacement and Pk rotation (equal order, ``order`` 1 to 4), the displacement formulation
only (no mixed u-p: nearly incompressible Cosserat materials are refused).  Boundary
conditions, the classical ones for ``u`` (:mod:`continuum.fem`) and for ``phi``:

- rigid floor: ``u = 0`` and, by default, ``phi = 0`` (``floor_rotation="fixed"``: the floor
  holds the grains' rotation, no rolling); ``floor_rotation="free"`` leaves ``phi`` free
  (``m_z = 0`` on the floor);
- frictionless and Winkler floors: ``phi`` free (a floor that does not hold the grains
  sideways does not hold their rotation either); substrate floors are not supported;
- walls: roller (``u_x = 0``, ``phi`` free), clamped (``u = 0``, ``phi = 0``), free (nothing).

Loads: a :class:`~continuum.load.PointForce` and/or a :class:`PointCouple` at ``(0, h)``,
nodal loads on the load node's displacement and rotation dofs (the Dirac tested with the
basis), and gravity.  The floor stress is recovered from the nodal reactions as in the
classical solve (:mod:`continuum.floor_traction`), so floor and wall reactions balance the
load, forces and moment, to round-off (:attr:`CosseratSolution.reactions`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from skfem import Basis, BilinearForm, ElementVector, MeshTri, asm

from core import checks, linsolve
from meshes import slab_mesh

from . import budget, selfcheck
from .fem import (_SCALAR, FEResult, _elastic_form, _facet_dofs, balance, essential_dofs, facets_of,
                  remove_translation, scalar_facet_dofs, slab_load, winkler_matrix)
from .load import PointForce
from .material import Material
from .resolution import mesh_spec
from .solution import ContinuumSolution

FLOOR_ROTATIONS = ("fixed", "free")
#: Cosserat materials with ``lambda`` above this multiple of ``mu`` lock in the displacement
#: formulation (the classical solve switches to u-p there; this one has no mixed form)
LOCKING_RATIO = 10.0


@dataclass(frozen=True)
class CosseratMaterial(Material):
    """An isotropic micropolar material (module docstring): the classical part ``C11 = C22 =
    lambda + 2 mu``, ``C12 = lambda``, ``C66 = mu`` (a :class:`Material`, so a
    :class:`~continuum.slab.Slab` holds it and ``Floor.winkler_scaled`` resolves against it),
    the coupling modulus ``mu_c`` and the bending modulus ``bending`` (``B``, force: couple per
    unit length per unit curvature).

    Build one with :meth:`from_lame` or :meth:`from_classical`.  Validated on construction:
    ``mu > 0``, ``lambda + mu > 0``, ``mu_c >= 0``, ``bending >= 0``, not both zero.
    """

    mu_c: float = 0.0
    bending: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        if not self.is_isotropic:
            raise ValueError(f"a CosseratMaterial has an isotropic classical part (C11 = C22, C66 = (C11 - C12)/2), "
                             f"got {self.label}; build it with CosseratMaterial.from_lame")
        if self.one_sided:
            raise ValueError("one_sided: a CosseratMaterial is linear")
        object.__setattr__(self, "mu_c", checks.nonnegative("mu_c", self.mu_c))
        object.__setattr__(self, "bending", checks.nonnegative("bending", self.bending))
        if self.mu_c == 0.0 and self.bending == 0.0:
            raise ValueError("mu_c and bending are both 0: the microrotation is then undetermined (no energy "
                             "depends on it); give mu_c > 0 or bending > 0, or use the classical Material")

    @classmethod
    def from_lame(cls, lam, mu, mu_c, bending, *, label=None) -> "CosseratMaterial":
        """From ``lambda``, ``mu`` (plane-strain Lame moduli, ``mu > 0``, ``lambda + mu > 0``),
        the coupling modulus ``mu_c >= 0`` and the bending modulus ``bending >= 0`` (not both 0)."""
        mu = checks.positive("mu", mu)
        lam = checks.real("lam", lam, low=-mu, high=1e12 * mu, low_open=True)  # beyond: incompressible to round-off
        mu_c = checks.nonnegative("mu_c", mu_c)
        bending = checks.nonnegative("bending", bending)
        if label is None:
            label = f"cosserat(lambda={lam:g}, mu={mu:g}, mu_c={mu_c:g}, B={bending:g})"
        return cls(lam + 2 * mu, lam + 2 * mu, lam, mu, label=label, mu_c=mu_c, bending=bending)

    @classmethod
    def from_classical(cls, material, mu_c, length) -> "CosseratMaterial":
        """The classical isotropic ``material`` with the coupling modulus ``mu_c`` and the
        characteristic length ``length`` (``B = 4 mu length**2``; ``length >= 0``)."""
        if not isinstance(material, Material) or not material.is_isotropic:
            raise ValueError(f"material must be an isotropic continuum.Material, got {material!r}")
        lam, mu = material.lame
        mu_c = checks.nonnegative("mu_c", mu_c)  # before the label formats it
        length = checks.nonnegative("length", length)
        bending = 4.0 * mu * length * length  # a product: float ** raises OverflowError
        if not math.isfinite(bending):
            raise ValueError(f"length: the bending modulus 4 mu length**2 overflows (mu={mu:g}, length={length:g})")
        return cls.from_lame(lam, mu, mu_c, bending, label=f"cosserat({material.label}, mu_c={mu_c:g}, l={length:g})")

    @property
    def lam(self) -> float:
        return self.C12

    @property
    def mu(self) -> float:
        return self.C66

    @property
    def length(self) -> float:
        """Characteristic length ``l = sqrt(B / (4 mu))``."""
        return math.sqrt(self.bending / (4.0 * self.mu))

    @property
    def coupling_number(self) -> float:
        """``N = sqrt(mu_c / (mu + mu_c))``, in ``[0, 1)``."""
        return math.sqrt(self.mu_c / (self.mu + self.mu_c))

    @property
    def classical(self) -> Material:
        """The classical (symmetric-stress) part as a plain :class:`Material`."""
        return Material(self.C11, self.C22, self.C12, self.C66, label=f"classical part of {self.label}")

    def rotated(self, theta) -> "CosseratMaterial":
        """Isotropic: the same material in any axes."""
        checks.real("theta", theta)
        return self


@dataclass(frozen=True)
class PointCouple:
    """A point couple at the top centre ``(0, h)`` of a Cosserat slab.

    Parameters
    ----------
    moment : float
        Couple per unit thickness (force x length), counter-clockwise in ``(x, z)`` positive;
        finite and not 0.
    """

    moment: float = 1.0

    def __post_init__(self):
        m = checks.real("moment", self.moment)
        if m == 0.0:
            raise ValueError("moment must be a finite number other than 0 (counter-clockwise positive)")
        object.__setattr__(self, "moment", m)


@dataclass(frozen=True)
class _Load:
    """The loads at ``(0, h)`` together: ``fx``, ``fz`` (as :class:`PointForce`) and ``couple``."""

    fx: float
    fz: float
    couple: float


def as_load(load) -> _Load:
    """A PointForce, a PointCouple or a sequence of them (summed) as one :class:`_Load`."""
    items = list(load) if isinstance(load, (list, tuple)) else [load]
    if not items:
        raise ValueError("force must be a PointForce, a PointCouple or a sequence of them, got an empty sequence")
    fx = fz = c = 0.0
    for it in items:
        if isinstance(it, PointForce):
            fx, fz = fx + it.fx, fz + it.fz
        elif isinstance(it, PointCouple):
            c += it.moment
        else:
            raise ValueError(f"force must be a continuum.PointForce, a continuum.PointCouple or a sequence of them, "
                             f"got {type(it).__name__}")
    return _Load(fx, fz, c)


# ---------------------------------------------------------------------------------- assembly
def _omega(u):
    """Macro-rotation ``(du_z/dx - du_x/dz) / 2`` of a vector field (``u.grad[i][j] = du_i/dx_j``)."""
    return 0.5 * (u.grad[1][0] - u.grad[0][1])


def stiffness(material: CosseratMaterial, skmesh: MeshTri, order: int = 2):
    """The Cosserat stiffness on a scikit-fem triangle mesh.

    Parameters
    ----------
    material : CosseratMaterial
    skmesh : skfem.MeshTri
    order : {1, 2, 3, 4}
        Lagrange order of both the displacement and the rotation.

    Returns
    -------
    K : (n, n) scipy.sparse.csr_matrix
        Symmetric positive semi-definite; unknowns ``[u (n_u, skfem vector order: 2 s + c), phi]``.
    basis_u, basis_s, basis_phi : skfem.Basis
        The vector displacement basis, the scalar basis of one component (``2 s + c``
        numbering) and the rotation basis (dof ``r`` is unknown ``n_u + r``).
    """
    e_s = _SCALAR[order]()
    e_u = ElementVector(e_s)
    # affine triangles: phi psi is of degree 2k, the strain terms 2(k - 1): 2k integrates all exactly
    basis_u = Basis(skmesh, e_u, intorder=2 * order)
    basis_s = Basis(skmesh, e_s, quadrature=basis_u.quadrature)
    basis_phi = basis_s  # equal order: the same scalar space
    mu_c, B = material.mu_c, material.bending

    @BilinearForm
    def rot_uu(u, v, w):
        return 4.0 * mu_c * _omega(u) * _omega(v)

    @BilinearForm
    def rot_up(u, q, w):
        return -4.0 * mu_c * _omega(u) * q

    @BilinearForm
    def rot_pp(p, q, w):
        return 4.0 * mu_c * p * q + B * (p.grad[0] * q.grad[0] + p.grad[1] * q.grad[1])

    Auu = asm(_elastic_form(material.matrix), basis_u)
    if mu_c > 0:
        Auu = Auu + asm(rot_uu, basis_u)
        Apu = asm(rot_up, basis_u, basis_phi)
    else:
        Apu = sp.csr_matrix((basis_phi.N, basis_u.N))
    App = asm(rot_pp, basis_phi)
    K = sp.bmat([[Auu, Apu.T], [Apu, App]], format="csr")
    return K, basis_u, basis_s, basis_phi


# ---------------------------------------------------------------------------------- the solve
def solve(slab, force=None, order=None, rtol=None, *, resolution=None, h_min=None, h_max=None, grading=None,
          formulation="auto", solver="auto", max_dofs=None, floor_rotation="fixed",
          max_memory=budget.MAX_MEMORY) -> "CosseratSolution":
    """Finite-element Green's function of a Cosserat ``slab`` (``slab.material`` a
    :class:`CosseratMaterial`): reached through :func:`continuum.solve`, which dispatches here.

    Parameters
    ----------
    slab : Slab
        Rigid, frictionless or Winkler floor; roller, clamped or free walls; gravity.
    force : PointForce, PointCouple or a sequence of them
        Applied at ``(0, h)`` (default: ``PointForce(1.0, 90.0)``).
    order : {1, 2, 3, 4}
        Lagrange order of displacement and rotation (default 2).
    resolution, h_min, h_max, grading, solver
        As :func:`continuum.solve`.  The mesh must resolve the rotation boundary layers,
        of width ``l / N`` (:attr:`CosseratMaterial.length`, :attr:`~CosseratMaterial.coupling_number`),
        to see the couple stresses: set ``h_max`` below it.
    floor_rotation : {"fixed", "free"}
        On a rigid floor: ``phi = 0`` (the floor holds the rotation) or ``phi`` free.
    rtol, max_dofs, formulation
        Not available (no error estimate; displacement formulation only): ``rtol`` and
        ``max_dofs`` must be None, ``formulation`` ``"auto"`` or ``"displacement"``.

    Returns
    -------
    CosseratSolution
    """
    m = slab.material
    if not isinstance(m, CosseratMaterial):
        raise ValueError(f"slab.material must be a CosseratMaterial, got {type(m).__name__}")
    load = as_load(PointForce() if force is None else force)
    if rtol is not None or max_dofs is not None:
        raise ValueError("rtol / max_dofs: a Cosserat slab has no error estimate (its accuracy knob is not "
                         "calibrated); give order and resolution (or h_max below the boundary-layer width l/N)")
    checks.choice("formulation", formulation, ("auto", "displacement"))
    order = 2 if order is None or (isinstance(order, str) and order == "auto") else order
    order = checks.integer("order", order, low=1, high=4)
    checks.choice("floor_rotation", floor_rotation, FLOOR_ROTATIONS)
    if slab.floor.kind == "substrate":
        raise ValueError("floor: a substrate floor is not supported under a Cosserat slab; use rigid, "
                         "frictionless or Winkler")
    if m.lam > LOCKING_RATIO * m.mu:
        raise ValueError(f"material: lambda/mu = {m.lam / m.mu:.3g} > {LOCKING_RATIO:g}, nearly incompressible; "
                         "the Cosserat solve has no mixed formulation and would lock")
    linsolve.resolve(solver, use="fe")
    resolution = 1.0 if resolution is None else checks.real("resolution", resolution, low=0.0, high=1e3,
                                                           low_open=True)
    t0 = time.perf_counter()
    spec = mesh_spec(slab, resolution, h_min, h_max, grading, order=order)
    predicted = budget.predict(spec, order, fields=3)
    budget.check(predicted, max_memory=max_memory)
    mesh = slab_mesh(spec)
    t1 = time.perf_counter()
    skmesh = MeshTri(np.ascontiguousarray(mesh.points.T), np.ascontiguousarray(mesh.triangles.T))
    K, basis_u, basis_s, basis_phi = stiffness(m, skmesh, order)
    n_u, n = basis_u.N, K.shape[0]
    floor_facets = facets_of(skmesh, mesh.boundaries["floor"])
    wall_facets = np.concatenate([facets_of(skmesh, mesh.boundaries[k]) for k in ("left", "right")])
    A = K
    if slab.floor.kind == "winkler":
        W = winkler_matrix(slab.floor, skmesh, basis_u.elem, floor_facets)
        A = K + sp.block_diag([W, sp.csr_matrix((n - n_u, n - n_u))], format="csr")
    F = slab_load(slab, load, mesh, skmesh, basis_u.elem, basis_u, None, n)
    F[n_u + basis_phi.nodal_dofs[0, mesh.load_node]] += load.couple
    fixed_u, pinned = essential_dofs(slab, load, mesh, skmesh, basis_s, basis_u, floor_facets)
    fixed_phi = []
    if m.bending == 0.0:
        # no gradient of phi in the energy: phi = omega pointwise, and no boundary condition on it
        floor_rotation = "free"
    elif slab.floor.kind == "rigid" and floor_rotation == "fixed":
        fixed_phi.append(scalar_facet_dofs(basis_phi, floor_facets))
    if slab.walls == "clamped" and m.bending > 0.0:
        fixed_phi.append(scalar_facet_dofs(basis_phi, wall_facets))
    fixed = np.unique(np.concatenate([fixed_u] + [n_u + f for f in fixed_phi]).astype(np.int64))
    free = np.setdiff1d(np.arange(n), fixed)
    t2 = time.perf_counter()
    x = np.zeros(n)
    x[free], used = linsolve.solve(A[free][:, free].tocsr(), F[free], solver, use="fe", definite=True)
    t3 = time.perf_counter()
    if pinned:
        remove_translation(x, skmesh, basis_u, basis_s, floor_facets, order)
    # what the supports (floor springs included) exert on the slab: K x - F of the slab alone
    R = K @ x - F
    floor_z = _facet_dofs(basis_s, floor_facets, components=(1,))
    reaction = np.zeros(n_u)
    reaction[floor_z] = R[floor_z]
    # the a-posteriori check of continuum.selfcheck: residual, and floor + walls against the load
    bnorm = np.linalg.norm(F[free]) or 1.0
    residual = float(np.linalg.norm(F[free] - A[free] @ x) / bnorm)
    support = np.union1d(fixed_u, _facet_dofs(basis_s, floor_facets))
    scale = float(np.hypot(load.fx, load.fz)) + slab.gravity * slab.width * slab.height + abs(load.couple) / slab.height
    check = selfcheck.verify(balance(R[:n_u], support, load, slab, residual, scale=scale),
                             f"continuum.solve (Cosserat, {slab.floor.describe()} floor, {slab.walls} walls)")
    fe = FEResult(skmesh=skmesh, basis_u=basis_u, basis_s=basis_s, x=x, n_u=n_u, regions=[],
                  floor_facets=floor_facets, reaction=reaction, floor_z_dofs=floor_z, solver=used,
                  formulation="cosserat", pinned=pinned,
                  timings={"assemble": t2 - t1, "solve": t3 - t2})
    info = {"h_min": spec.h_min, "h_max": spec.h_max, "grading": spec.grading, "resolution": resolution,
            "n_elements": mesh.n_elements, "n_dofs": int(n), "order": order, "formulation": "cosserat",
            "solver": used, "floor_rotation": floor_rotation if slab.floor.kind == "rigid" else "free",
            "load": {"fx": load.fx, "fz": load.fz, "couple": load.couple},
            "material": {"lambda": m.lam, "mu": m.mu, "mu_c": m.mu_c, "bending": m.bending, "length": m.length},
            "timings": {"mesh": t1 - t0, **fe.timings}, "check": check,
            "predicted": {k: float(v) for k, v in predicted.items()}}
    sol = CosseratSolution(slab, load, mesh, fe, info, basis_phi, R, fixed, floor_facets, wall_facets)
    info["timings"]["total"] = time.perf_counter() - t0
    return sol


class CosseratSolution(ContinuumSolution):
    """The solution of a Cosserat slab: everything of :class:`ContinuumSolution`
    (``floor_stress``, ``floor_reaction``, ``displacement``, ``info``) and the rotation, the
    whole (non-symmetric) stress, the couple stress and the support reactions.

    ``force`` is the load applied: an object with ``fx``, ``fz`` and ``couple``.
    """

    def __init__(self, slab, load, mesh, fe, info, basis_phi, R, fixed, floor_facets, wall_facets):
        self._basis_phi = basis_phi
        self._phi = fe.x[fe.n_u:]
        self._R, self._fixed = R, fixed
        self._floor_facets, self._wall_facets = floor_facets, wall_facets
        super().__init__(slab, load, mesh, fe, info)

    # ------------------------------------------------------------------ fields
    def _gradients(self, points):
        """``grad u`` (2, 2, n) with ``[i, j] = du_i/dx_j``, ``phi`` (n,) and ``grad phi`` (2, n)."""
        _, cells, X = self._locate(points)
        fe, bp = self._fe, self._basis_phi
        b = fe.basis_u
        G = np.zeros((2, 2, len(cells)))
        for k in range(b.Nbfun):
            phi = b.elem.gbasis(b.mapping, X, k, tind=cells)[0]
            G += phi.grad[:, :, :, 0] * fe.u[b.element_dofs[k, cells]]
        p = np.zeros(len(cells))
        g = np.zeros((2, len(cells)))
        for k in range(bp.Nbfun):
            f = bp.elem.gbasis(bp.mapping, X, k, tind=cells)[0]
            c = self._phi[bp.element_dofs[k, cells]]
            p += np.asarray(f)[:, 0] * c
            g += f.grad[:, :, 0] * c
        return G, p, g

    def rotation(self, points) -> np.ndarray:
        """Microrotation ``phi`` (radians, counter-clockwise) at ``points`` (n, 2) -> (n,)."""
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros(0)
        return self._gradients(pts)[1]

    def macro_rotation(self, points) -> np.ndarray:
        """``omega = (du_z/dx - du_x/dz) / 2`` at ``points`` (n, 2) -> (n,)."""
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros(0)
        G = self._gradients(pts)[0]
        return 0.5 * (G[1, 0] - G[0, 1])

    def stress(self, points) -> np.ndarray:
        """The whole stress at ``points`` (n, 2) -> (n, 4): ``sxx, szz, sxz, szx``, tension positive.

        ``s_ab``: force component ``a`` on a surface of normal ``b`` (traction ``t_a = s_ab n_b``,
        the convention of :func:`compare.coarse_grain`): ``sxz`` is the x-force through a
        horizontal line, ``szx`` the z-force through a vertical one.  The first three columns
        mean what they mean for a classical slab; ``sxz - szx = div m`` (moment balance),
        ``= 4 mu_c (phi - omega)``.  Piecewise polynomial (per element), singular at the load.
        """
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros((0, 4))
        m = self.slab.material
        G, p, _ = self._gradients(pts)
        # e_ij = du_j/dx_i - eps_ij phi, with G[j, i] = du_j/dx_i
        e_xx, e_zz = G[0, 0], G[1, 1]
        e_xz, e_zx = G[1, 0] - p, G[0, 1] + p
        tr = e_xx + e_zz
        a, b = m.mu + m.mu_c, m.mu - m.mu_c
        sig_xz = a * e_xz + b * e_zx  # sigma_xz: normal x, force z = s_zx
        sig_zx = a * e_zx + b * e_xz  # normal z, force x = s_xz
        return np.column_stack([m.lam * tr + 2 * m.mu * e_xx, m.lam * tr + 2 * m.mu * e_zz, sig_zx, sig_xz])

    def _wall_shear(self, q):
        # the wall's traction along z on a surface of normal x
        return self.stress(q)[:, 3]

    def couple_stress(self, points) -> np.ndarray:
        """``(m_x, m_z) = B grad phi`` at ``points`` (n, 2) -> (n, 2): couple per unit length
        (counter-clockwise) on a surface of normal x, z."""
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros((0, 2))
        return self.slab.material.bending * self._gradients(pts)[2].T

    def floor_rotation(self, x) -> np.ndarray:
        """``phi(x, 0)`` on the floor for an array of ``x``."""
        x = self._floor_x(x)
        pts = np.column_stack([self._inside(x.ravel()), np.zeros(x.size)])
        return self.rotation(pts).reshape(x.shape)

    # ------------------------------------------------------------------ balance
    @property
    def reactions(self) -> dict:
        """Total force and couple the supports exert on the slab: ``{"floor": (Fx, Fz, M),
        "walls": (Fx, Fz, M)}``, ``M`` counter-clockwise about the load point ``(0, h)``
        (moments of the nodal forces plus the reaction couples).  Dofs held by both the floor
        and a wall (the corners) count as floor; Winkler springs are floor.  With the load
        ``(fx, fz, couple)`` the sums vanish to round-off (a test)."""
        fe, bp = self._fe, self._basis_phi
        n_u = fe.n_u
        R = self._R
        loc = fe.basis_s.doflocs  # (2, n_s) nodal point of every scalar dof
        h = self.slab.height
        floor_u = _facet_dofs(fe.basis_s, self._floor_facets)
        floor_p = n_u + scalar_facet_dofs(bp, self._floor_facets)
        floor = np.concatenate([floor_u, floor_p])
        held = np.zeros(len(R), dtype=bool)
        held[self._fixed] = True
        walls = np.setdiff1d(np.flatnonzero(held), floor)
        if self.slab.floor.kind == "winkler":
            floor = np.union1d(floor, floor_u)
        out = {}
        for name, dofs in (("floor", floor), ("walls", walls)):
            r = np.zeros(len(R))
            r[dofs] = R[dofs]
            ru = r[:n_u].reshape(-1, 2)  # rows: scalar dof s, components x, z
            fx, fz = ru[:, 0].sum(), ru[:, 1].sum()
            moment = np.sum(loc[0] * ru[:, 1] - (loc[1] - h) * ru[:, 0]) + r[n_u:].sum()
            out[name] = (float(fx), float(fz), float(moment))
        return out

    def __repr__(self):
        i = self.info
        return (f"CosseratSolution(order={i['order']}, n_elements={i['n_elements']}, n_dofs={i['n_dofs']}, "
                f"l={i['material']['length']:g}, mu_c={i['material']['mu_c']:g}, solver={i['solver']!r})")


# ---------------------------------------------------------------------------------- closed forms
def sheared_layer(material: CosseratMaterial, height, z, shear=0.0, couple=0.0):
    """The exact response of a layer ``0 <= z <= height``, infinite in ``x``, held at ``z = 0``
    (``u = 0``, ``phi = 0``) and loaded on top by a uniform shear traction ``shear`` (x-force
    per unit length) and couple ``couple`` (per unit length), with ``u_z = 0``.

    The fields depend on ``z`` only: ``s_xz = shear`` everywhere, and with
    ``alpha = N / l`` (``alpha**2 = 4 mu mu_c / (B (mu + mu_c))``)::

        phi = -shear/(2 mu) (1 - cosh(alpha (h - z)) / cosh(alpha h)) + couple sinh(alpha z) / (B alpha cosh(alpha h))
        du_x/dz = (shear - 2 mu_c phi) / (mu + mu_c)

    (the classical layer: ``phi = omega = -shear/(2 mu)``, ``u_x = shear z / mu``).

    Returns
    -------
    u_x, phi : (n,) arrays at the heights ``z``.
    """
    m = material
    z = checks.finite_array("z", z)
    h = checks.positive("height", height)
    if m.mu_c == 0 or m.bending == 0:
        raise ValueError("material: the layer solution needs mu_c > 0 and bending > 0")
    a = math.sqrt(4 * m.mu * m.mu_c / (m.bending * (m.mu + m.mu_c)))
    ch = math.cosh(a * h)
    s0 = -shear / (2 * m.mu)
    phi = s0 * (1 - np.cosh(a * (h - z)) / ch) + couple * np.sinh(a * z) / (m.bending * a * ch)
    # u_x = int_0^z (shear - 2 mu_c phi) / (mu + mu_c)
    int_phi = (s0 * (z + (np.sinh(a * (h - z)) - math.sinh(a * h)) / (a * ch))
               + couple * (np.cosh(a * z) - 1) / (m.bending * a * a * ch))
    ux = (shear * z - 2 * m.mu_c * int_phi) / (m.mu + m.mu_c)
    return ux, phi
