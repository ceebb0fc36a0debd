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

The classical limit ``l -> 0`` (``benchmarks/cosserat.py``, which measures all of this).
With ``phi`` free on the floor the floor stress tends to the classical one at order 2 in
``l`` (the bulk couple stresses).  With ``phi = 0`` held on a rigid floor it tends to it only
at order 1, and the distance is not monotone in ``l``; that is the physics of the held
rotation, not a discretisation error (refining the mesh four times in ``h_max`` at P3
moves the held distance at ``x = 0`` by 0.01 ``l``).  The classical field rotates at the floor by
``omega = -tau / (2 mu)`` (``tau = s_xz(x, 0)``, the floor's shear traction), and holding
``phi = 0`` there makes a boundary layer of width ``l / N`` in which ``phi`` rises to ``omega``
(:func:`sheared_layer`).  In it the z-force through vertical lines changes by
``-2 N**2 tau exp(-N z / l)``, and z-force balance carries the x-derivative of its integral
onto the floor: ``delta sigma_zz(x, 0) = -2 N l dtau/dx``, first order in ``l``.  (The layer
also stiffens the floor in shear like a negative slip length ``N l``, which changes the
outer field by ``O(l)`` too, but with a coefficient four times smaller at the floor and
30 times smaller in the bulk.)  Away from the floor (at ``z = h/4``, ``h/2``) the held and the
free rotation differ by at most ``0.023 l`` (their own peaks as the scale), about 25 times
less than at the floor, and both fall towards order 2.  At the floor the held-minus-free difference per ``l`` at ``x = 0``
approaches the layer's ``-N (2 dtau/dx + slip term)`` (measured -0.08, -0.29, -0.46, -0.56 at
``l/h`` = 0.1 .. 0.0125 towards the predicted -0.86, its distance falling as ``l**0.45``); the
bulk term is positive at ``x = 0`` and of higher order, so the two cancel near ``l/h = 0.05``,
where the held distance dips.

Finite elements (scikit-fem, on the meshes of :mod:`meshes` like the classical slab): Pk
displacement and Pk rotation (equal order, ``order`` 1 to 4), the displacement formulation
only (no mixed u-p: nearly incompressible Cosserat materials, and substrates, are refused).
Boundary conditions, the classical slab's floors and walls for ``u`` (:mod:`continuum.fem`) and
for ``phi``:

- rigid floor: ``u = 0`` and, by default, ``phi = 0`` (``floor_rotation="fixed"``: the floor
  holds the grains' rotation, no rolling); ``floor_rotation="free"`` leaves ``phi`` free
  (``m_z = 0`` on the floor);
- frictionless and Winkler floors: ``phi`` free (a floor that does not hold the grains
  sideways does not hold their rotation either);
- substrate: a classical elastic layer (:meth:`Floor.substrate`) bonded to the slab, ``u``
  continuous, ``phi`` free on the interface (a classical medium carries no couple stress);
  the rotation lives on the slab only (in the substrate :meth:`CosseratSolution.rotation` is
  the substrate's ``omega``);
- walls: roller (``u_x = 0``, ``phi`` free), clamped (``u = 0``, ``phi = 0``), free (nothing).

Soft supports (Winkler floors, substrates, down to 1e-12 of the slab's stiffness and below)
are solved as the classical slab is: the slab's rigid-body motions that the supports leave
free (the rotation turning ``phi`` with ``u``) are deflated (:func:`continuum.fem.deflation_modes`,
:func:`core.linsolve.solve_deflated`), and every solve is checked a posteriori
(:mod:`continuum.selfcheck`: residual, and floor + walls against force, weight and couple;
``sol.info["check"]``).  ``rtol`` refines the mesh until the floor-stress estimate of
:mod:`continuum.accuracy` meets it, as for the classical slab.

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

from . import accuracy, budget, selfcheck
from .fem import (_SCALAR, FEResult, Region, _elastic_form, _facet_dofs, balance, deflation_modes, essential_dofs,
                  facets_of, remove_translation, scalar_facet_dofs, slab_load, split, wants_mixed, winkler_matrix)
from .load import PointForce
from .material import Material
from .resolution import mesh_spec
from .solution import ContinuumSolution

FLOOR_ROTATIONS = ("fixed", "free")
#: Cosserat materials with ``lambda`` above this multiple of ``mu`` lock in the displacement
#: formulation (the classical solve switches to u-p there; this one has no mixed form)
LOCKING_RATIO = 10.0
#: the largest ``mu_c / mu``: the coupling ``2 mu_c (omega - phi)**2`` is then a penalty on
#: ``phi = omega`` whose stiffness swamps the elastic one; above it the solve's force balance
#: degrades to a SelfCheckError while the floor stress no longer changes (the couple-stress
#: limit is reached; tests/test_boundary.py)
MAX_COUPLING_RATIO = 1e6


@dataclass(frozen=True)
class CosseratMaterial(Material):
    """An isotropic micropolar material (module docstring): the classical part ``C11 = C22 =
    lambda + 2 mu``, ``C12 = lambda``, ``C66 = mu`` (a :class:`Material`, so a
    :class:`~continuum.slab.Slab` holds it and ``Floor.winkler_scaled`` resolves against it),
    the coupling modulus ``mu_c`` and the bending modulus ``bending`` (``B``, force: couple per
    unit length per unit curvature).

    Build one with :meth:`from_lame` or :meth:`from_classical`.  Validated on construction:
    ``mu > 0``, ``lambda + mu > 0``, ``0 <= mu_c <= MAX_COUPLING_RATIO mu`` (1e6 mu), ``bending >= 0``,
    not both zero.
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
        if self.mu_c > MAX_COUPLING_RATIO * self.mu:
            raise ValueError(f"mu_c must be in [0, {MAX_COUPLING_RATIO:g} mu] = [0, {MAX_COUPLING_RATIO * self.mu:g}], "
                             f"got {self.mu_c:g}: beyond it the coupling holds phi = omega as a penalty that the "
                             "solve cannot balance (the couple-stress limit mu_c -> infinity is already reached)")
        object.__setattr__(self, "bending", checks.nonnegative("bending", self.bending))
        if self.mu_c == 0.0 and self.bending == 0.0:
            raise ValueError("mu_c and bending are both 0: the microrotation is then undetermined (no energy "
                             "depends on it); give mu_c > 0 or bending > 0, or use the classical Material")

    @classmethod
    def from_lame(cls, lam, mu, mu_c, bending, *, label=None) -> "CosseratMaterial":
        """From ``lambda``, ``mu`` (plane-strain Lame moduli, ``mu > 0``, ``lambda + mu > 0``),
        the coupling modulus ``mu_c`` in ``[0, 1e6 mu]`` and the bending modulus ``bending >= 0`` (not both 0)."""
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


def stiffness(material: CosseratMaterial, skmesh: MeshTri, order: int = 2, elements=None):
    """The Cosserat stiffness on a scikit-fem triangle mesh.

    Parameters
    ----------
    material : CosseratMaterial
    skmesh : skfem.MeshTri
    order : {1, 2, 3, 4}
        Lagrange order of both the displacement and the rotation.
    elements : (m,) int array, optional
        Assemble over these triangles only (the slab's, when the mesh also holds a
        substrate); default all.

    Returns
    -------
    K : (n, n) scipy.sparse.csr_matrix
        Symmetric positive semi-definite; unknowns ``[u (n_u, skfem vector order: 2 s + c), phi]``.
    basis_u, basis_s, basis_phi : skfem.Basis
        The vector displacement basis, the scalar basis of one component (``2 s + c``
        numbering) and the rotation basis (dof ``r`` is unknown ``n_u + r``), all over the
        whole mesh; ``K`` has the terms of ``elements`` only.
    """
    e_s = _SCALAR[order]()
    e_u = ElementVector(e_s)
    # affine triangles: phi psi is of degree 2k, the strain terms 2(k - 1): 2k integrates all exactly
    basis_u = Basis(skmesh, e_u, intorder=2 * order)
    basis_s = Basis(skmesh, e_s, quadrature=basis_u.quadrature)
    basis_phi = basis_s  # equal order: the same scalar space
    if elements is None:
        bu, bp = basis_u, basis_phi
    else:
        bu = Basis(skmesh, e_u, elements=elements, quadrature=basis_u.quadrature)
        bp = Basis(skmesh, e_s, elements=elements, quadrature=basis_u.quadrature)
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

    Auu = asm(_elastic_form(material.matrix), bu)
    if mu_c > 0:
        Auu = Auu + asm(rot_uu, bu)
        Apu = asm(rot_up, bu, bp)
    else:
        Apu = sp.csr_matrix((basis_phi.N, basis_u.N))
    App = asm(rot_pp, bp)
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
        Rigid, frictionless, Winkler or substrate floor (a classical
        :class:`~continuum.Material` layer; it carries no couple, so ``phi`` is free on the
        interface); roller, clamped or free walls; gravity.
    force : PointForce, PointCouple or a sequence of them
        Applied at ``(0, h)`` (default: ``PointForce(1.0, 90.0)``).
    order : {1, 2, 3, 4}
        Lagrange order of displacement and rotation (default 2; with ``rtol``
        :func:`continuum.accuracy.auto_order`).
    rtol : float, optional
        Requested accuracy of the floor stress, as in :func:`continuum.solve` (the same norm
        and refinement, :mod:`continuum.accuracy`: each level is checked against the same
        Cosserat slab one order up on the same mesh).  The check sees the rotation boundary
        layers only where the mesh begins to resolve them (width ``l / N``); from a start
        coarser than that the first levels' estimates can be low: give ``resolution`` to start
        finer.  ``max_dofs`` bounds each level's unknowns (displacement and rotation).
    resolution, h_min, h_max, grading, solver, max_memory
        As :func:`continuum.solve`.  The mesh must resolve the rotation boundary layers,
        of width ``l / N`` (:attr:`CosseratMaterial.length`, :attr:`~CosseratMaterial.coupling_number`),
        to see the couple stresses: set ``h_max`` below it.
    floor_rotation : {"fixed", "free"}
        On a rigid floor: ``phi = 0`` (the floor holds the rotation) or ``phi`` free.
    formulation
        ``"auto"`` or ``"displacement"`` (the only one: nearly incompressible materials, slab
        or substrate, are refused).

    Returns
    -------
    CosseratSolution
    """
    m = slab.material
    if not isinstance(m, CosseratMaterial):
        raise ValueError(f"slab.material must be a CosseratMaterial, got {type(m).__name__}")
    load = as_load(PointForce() if force is None else force)
    checks.choice("formulation", formulation, ("auto", "displacement"))
    if order is None or (isinstance(order, str) and order == "auto"):
        order = 2 if rtol is None else accuracy.auto_order(checks.real("rtol", rtol, low=1e-7, high=0.5))
    order = checks.integer("order", order, low=1, high=4)
    checks.choice("floor_rotation", floor_rotation, FLOOR_ROTATIONS)
    if m.lam > LOCKING_RATIO * m.mu:
        raise ValueError(f"material: lambda/mu = {m.lam / m.mu:.3g} > {LOCKING_RATIO:g}, nearly incompressible; "
                         "the Cosserat solve has no mixed formulation and would lock")
    if slab.floor.kind == "substrate" and wants_mixed(slab.floor.material.matrix):
        raise ValueError("floor: the substrate is nearly incompressible; the Cosserat solve has no mixed "
                         "formulation and would lock in it")
    linsolve.resolve(solver, use="fe")
    knobs = dict(h_min=h_min, h_max=h_max, grading=grading, solver=solver, max_memory=max_memory,
                 floor_rotation=floor_rotation)
    if rtol is not None:
        rtol = checks.real("rtol", rtol, low=1e-7, high=0.5)
        if h_min is not None or h_max is not None:
            raise ValueError("h_min/h_max fix the mesh and rtol chooses it: give one or the other "
                             "(with rtol, resolution sets the coarsest level)")
        if resolution is not None:
            resolution = checks.real("resolution", resolution, low=0.0, high=1e3, low_open=True)
        max_dofs = accuracy.MAX_DOFS if max_dofs is None else checks.integer("max_dofs", max_dofs, low=1000,
                                                                              high=20_000_000)
        return accuracy.solve_to_tolerance(slab, load, order, rtol, resolution, knobs, max_dofs=max_dofs,
                                           once=solve_once, fields=3)
    if max_dofs is not None:
        max_dofs = checks.integer("max_dofs", max_dofs, low=1000, high=20_000_000)
    resolution = 1.0 if resolution is None else checks.real("resolution", resolution, low=0.0, high=1e3,
                                                           low_open=True)
    return solve_once(slab, load, order, resolution, max_dofs=max_dofs, **knobs)


def solve_once(slab, load, order, resolution, *, h_min=None, h_max=None, grading=None, solver="auto",
               floor_rotation="fixed", max_dofs=None, max_memory=budget.MAX_MEMORY,
               formulation="displacement") -> "CosseratSolution":
    """One Cosserat solve on the mesh of the given knobs (no error estimate; the level solve
    of :func:`continuum.accuracy.solve_to_tolerance`).  ``load``: a :class:`_Load` (or
    what :func:`as_load` takes)."""
    m = slab.material
    load = load if isinstance(load, _Load) else as_load(load)
    t0 = time.perf_counter()
    spec = mesh_spec(slab, resolution, h_min, h_max, grading, order=order)
    predicted = budget.predict(spec, order, fields=3)
    budget.check(predicted, max_dofs=max_dofs, max_memory=max_memory)
    mesh = slab_mesh(spec)
    t1 = time.perf_counter()
    skmesh = MeshTri(np.ascontiguousarray(mesh.points.T), np.ascontiguousarray(mesh.triangles.T))
    substrate = slab.floor.kind == "substrate"
    slab_el = np.flatnonzero(mesh.region == 0) if substrate else None
    K_slab, basis_u, basis_s, basis_phi = stiffness(m, skmesh, order, elements=slab_el)
    n_u, n = basis_u.N, K_slab.shape[0]
    e_u, e_s = basis_u.elem, basis_s.elem
    floor_facets = facets_of(skmesh, mesh.boundaries["floor"])
    wall_facets = np.concatenate([facets_of(skmesh, mesh.boundaries[k]) for k in ("left", "right")])
    # the soft part (what holds the slab: Winkler springs, a substrate) apart from the slab's
    # own stiffness, so that the slab's near-rigid-body modes are deflated against it
    # (continuum.fem.deflation_modes, core.linsolve.solve_deflated), as in the classical solve
    K_soft = sp.csr_matrix((n, n))
    regions = []
    if slab.floor.kind == "winkler":
        K_soft = sp.block_diag([winkler_matrix(slab.floor, skmesh, e_u, floor_facets),
                                sp.csr_matrix((n - n_u, n - n_u))], format="csr")
    elif substrate:
        sub_el = np.flatnonzero(mesh.region == 1)
        bsub = Basis(skmesh, e_u, elements=sub_el, quadrature=basis_u.quadrature)
        K_soft = sp.block_diag([asm(_elastic_form(slab.floor.material.matrix), bsub),
                                sp.csr_matrix((n - n_u, n - n_u))], format="csr")
        regions = [Region("slab", slab_el, split(m.matrix, False)),
                   Region("substrate", sub_el, split(slab.floor.material.matrix, False))]
    A = (K_slab + K_soft).tocsr()
    F = slab_load(slab, load, mesh, skmesh, e_u, basis_u, slab_el, n)
    F[n_u + basis_phi.nodal_dofs[0, mesh.load_node]] += load.couple
    fixed_u, pinned = essential_dofs(slab, load, mesh, skmesh, basis_s, basis_u, floor_facets)
    # the rotation lives on the slab: its dofs that no slab triangle touches (inside a
    # substrate) are held at zero (empty rows)
    if substrate:
        slab_u = np.unique(basis_u.element_dofs[:, slab_el])
        phi_slab = np.unique(basis_s.element_dofs[:, slab_el])
    else:
        slab_u, phi_slab = np.arange(n_u), np.arange(n - n_u)
    fixed_phi = [np.setdiff1d(np.arange(n - n_u), phi_slab)]
    if m.bending == 0.0:
        # no gradient of phi in the energy: phi = omega pointwise, and no boundary condition on it
        floor_rotation = "free"
    elif slab.floor.kind == "rigid" and floor_rotation == "fixed":
        fixed_phi.append(scalar_facet_dofs(basis_phi, floor_facets))
    if slab.floor.kind != "rigid":
        floor_rotation = "free"
    if slab.walls == "clamped" and m.bending > 0.0:
        fixed_phi.append(scalar_facet_dofs(basis_phi, wall_facets))
    fixed = np.unique(np.concatenate([fixed_u] + [n_u + f for f in fixed_phi]).astype(np.int64))
    free = np.setdiff1d(np.arange(n), fixed)
    slab_dofs = np.concatenate([slab_u, n_u + phi_slab]).astype(np.int64)
    N = deflation_modes(slab, basis_s, basis_u, n, fixed, slab_dofs, e_s, A, free, solver, regions,
                        rotation_dofs=n_u + phi_slab)
    t2 = time.perf_counter()
    KN = K_soft @ N  # K_slab N = 0: rigid motions (the rotation turning phi with u) strain nothing
    ds = linsolve.solve_deflated(A[free][:, free], F[free], N[free], KN[free], solver, use="fe", definite=True)
    y = np.zeros(n)
    y[free] = ds.y
    x = N @ ds.a + y
    t3 = time.perf_counter()
    if pinned:
        remove_translation(x, skmesh, basis_u, basis_s, floor_facets, order)
    # what the supports (floor springs, substrate) exert on the slab: K_slab y - F (the rigid
    # part N a strains nothing, so only y enters: no cancellation)
    R = K_slab @ y - F
    floor_z = _facet_dofs(basis_s, floor_facets, components=(1,))
    reaction = np.zeros(n_u)
    reaction[floor_z] = R[floor_z]
    # the a-posteriori check of continuum.selfcheck: residual, and floor + walls against the load
    support = np.union1d(np.intersect1d(fixed_u, slab_u), _facet_dofs(basis_s, floor_facets))
    scale = float(np.hypot(load.fx, load.fz)) + slab.gravity * slab.width * slab.height + abs(load.couple) / slab.height
    check = balance(R[:n_u], support, load, slab, ds.residual, scale=scale)
    check.update(deflated_modes=int(N.shape[1]), refinements=ds.refinements)
    if N.shape[1]:
        check["rigid_amplitudes"] = [float(v) for v in ds.a]
    check = selfcheck.verify(check, f"continuum.solve (Cosserat, {slab.floor.describe()} floor, {slab.walls} walls, "
                                    f"order {order}, {n} unknowns)")
    fe = FEResult(skmesh=skmesh, basis_u=basis_u, basis_s=basis_s, x=x, n_u=n_u, regions=regions,
                  floor_facets=floor_facets, reaction=reaction, floor_z_dofs=floor_z, solver=ds.method,
                  formulation="cosserat", pinned=pinned, timings={"assemble": t2 - t1, "solve": t3 - t2},
                  y=y if N.shape[1] else None, check=check)
    info = {"h_min": spec.h_min, "h_max": spec.h_max, "grading": spec.grading, "resolution": resolution,
            "n_elements": mesh.n_elements, "n_dofs": int(n), "order": order, "formulation": "cosserat",
            "solver": ds.method, "floor_rotation": floor_rotation,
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
    def _gradients(self, points, strain=False):
        """``grad u`` (2, 2, n) with ``[i, j] = du_i/dx_j``, ``phi`` (n,), ``grad phi`` (2, n)
        and whether each point lies in the slab (not in a substrate, where there is no ``phi``).

        ``strain``: from the solution less its rigid-body part (``fe.y``, see
        :func:`continuum.fem.deflation_modes`), which gives the same strains and stresses
        without the round-off of a large rigid motion (a stiff slab on a soft floor)."""
        _, cells, X = self._locate(points)
        fe, bp = self._fe, self._basis_phi
        xv = fe.y if (strain and fe.y is not None) else fe.x
        u, phi_all = xv[:fe.n_u], xv[fe.n_u:]
        b = fe.basis_u
        G = np.zeros((2, 2, len(cells)))
        for k in range(b.Nbfun):
            f = b.elem.gbasis(b.mapping, X, k, tind=cells)[0]
            G += f.grad[:, :, :, 0] * u[b.element_dofs[k, cells]]
        p = np.zeros(len(cells))
        g = np.zeros((2, len(cells)))
        for k in range(bp.Nbfun):
            f = bp.elem.gbasis(bp.mapping, X, k, tind=cells)[0]
            c = phi_all[bp.element_dofs[k, cells]]
            p += np.asarray(f)[:, 0] * c
            g += f.grad[:, :, 0] * c
        return G, p, g, self.mesh.region[cells] == 0

    def rotation(self, points) -> np.ndarray:
        """Microrotation ``phi`` (radians, counter-clockwise) at ``points`` (n, 2) -> (n,);
        in a substrate (a classical medium) its rotation ``omega``."""
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros(0)
        G, p, _, in_slab = self._gradients(pts)
        return np.where(in_slab, p, 0.5 * (G[1, 0] - G[0, 1]))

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
        In a substrate: its classical (symmetric) stress.
        """
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros((0, 4))
        m = self.slab.material
        G, p, _, in_slab = self._gradients(pts, strain=True)
        # e_ij = du_j/dx_i - eps_ij phi, with G[j, i] = du_j/dx_i
        e_xx, e_zz = G[0, 0], G[1, 1]
        e_xz, e_zx = G[1, 0] - p, G[0, 1] + p
        tr = e_xx + e_zz
        a, b = m.mu + m.mu_c, m.mu - m.mu_c
        sig_xz = a * e_xz + b * e_zx  # sigma_xz: normal x, force z = s_zx
        sig_zx = a * e_zx + b * e_xz  # normal z, force x = s_xz
        out = np.column_stack([m.lam * tr + 2 * m.mu * e_xx, m.lam * tr + 2 * m.mu * e_zz, sig_zx, sig_xz])
        if not np.all(in_slab):
            sub = ~in_slab
            eps = np.stack([G[0, 0, sub], G[1, 1, sub], G[0, 1, sub] + G[1, 0, sub]])
            s3 = (self.slab.floor.material.matrix @ eps).T
            out[sub] = np.column_stack([s3, s3[:, 2]])
        return out

    def _wall_shear(self, q):
        # the wall's traction along z on a surface of normal x
        return self.stress(q)[:, 3]

    def couple_stress(self, points) -> np.ndarray:
        """``(m_x, m_z) = B grad phi`` at ``points`` (n, 2) -> (n, 2): couple per unit length
        (counter-clockwise) on a surface of normal x, z."""
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros((0, 2))
        _, _, g, in_slab = self._gradients(pts)
        return np.where(in_slab[:, None], self.slab.material.bending * g.T, 0.0)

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
