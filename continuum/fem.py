"""Finite-element discretisation of the slab: plane-strain anisotropic elasticity on scikit-fem
(the full 3x3 Voigt stiffness, couplings ``C16, C26`` included).

Elements (triangles from :mod:`meshes`):

- ``order=k`` (1 to 4): continuous Pk displacement; with the mixed formulation Taylor-Hood
  Pk-P(k-1) for ``k >= 2``, MINI (P1 + bubble, P1) for ``k = 1``.

Mixed (u-p) formulation.  The stiffness is split as ``C = C_r + kappa m m^T`` where ``m`` is
the unit eigenvector of the normal block ``[[C11, C12], [C12, C22]]`` with the larger
eigenvalue ``lam_l`` and ``kappa = lam_l - lam_s`` (so the normal block of ``C_r`` is
``lam_s I``; for an isotropic material ``kappa m m^T = lambda (1,1)(1,1)^T``, the usual split).
The stiff part is carried by an independent pressure-like field ``p = kappa m . eps(u)``
(tension positive), one per material region, giving the symmetric indefinite system::

    [ A    B^T      ] [u]   [f]
    [ B   -M/kappa  ] [p] = [0]

which does not lock as ``kappa / C66 -> infinity`` (``nu -> 1/2``).  ``formulation="auto"``
uses it when ``lam_l > 10 max(lam_s, C66)`` (isotropic: ``nu > 0.45``).

Boundary conditions: rigid floor ``u = 0``, frictionless ``u_z = 0``, Winkler a boundary
term ``int (kn u_z v_z + kt u_x v_x) ds`` on the floor, substrate a second region with its own
material and ``u = 0`` on its base; walls (also on the substrate's sides) roller ``u_x = 0``,
clamped ``u = 0``, free nothing.  The point force is a nodal load on the node at ``(0, h)``
(exact for Lagrange elements: the Dirac delta tested with the basis).  Gravity is a body force
``-gravity`` in ``z`` on the slab (the substrate is taken weightless).

A mirror-symmetric problem (every material without the couplings ``C16, C26``, on a mesh
that is its own mirror image with no element across ``x = 0``) is assembled over the left half
and solved once per symmetry part with load (:mod:`continuum.symmetry`): the whole mesh's
solution to round-off, at about half the unknowns per factorisation.

When nothing resists a horizontal translation (free walls on a frictionless floor or on a
Winkler floor with ``kt = 0``) the translation is removed by holding ``u_x`` at the load node
and then shifting ``u_x`` so that its mean over the floor is zero; that changes no stress.  A
horizontal force component has no equilibrium then and is refused.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from skfem import (Basis, BilinearForm, ElementTriMini, ElementTriP1, ElementTriP2, ElementTriP3, ElementTriP4,
                   ElementVector, FacetBasis, LinearForm, MeshTri, asm)
from skfem.assembly.basis import CellBasis
from skfem.element.element_h1 import ElementH1

from core import linsolve

from . import assembly, symmetry
from .elements import MAX_ORDER, ElementTriPk, reference_integrals

FORMULATIONS = ("auto", "displacement", "mixed")
#: ``formulation="auto"`` goes mixed above this ratio of ``kappa`` to ``min(lam_s, C66)``
MIXED_RATIO = 10.0


@dataclass
class Split:
    """``C = C_r + kappa m m^T`` (see module docstring); ``kappa = 0`` for a displacement region."""

    C_r: np.ndarray
    m: np.ndarray
    kappa: float

    @property
    def mixed(self) -> bool:
        return self.kappa > 0


def split(C: np.ndarray, mixed: bool) -> Split:
    if not mixed:
        return Split(np.array(C, dtype=np.float64), np.zeros(2), 0.0)
    w, V = np.linalg.eigh(C[:2, :2])
    m = V[:, 1] * np.sign(V[:, 1].sum() or 1.0)
    kappa = float(w[1] - w[0])
    C_r = np.array(C, dtype=np.float64)
    C_r[:2, :2] -= kappa * np.outer(m, m)
    return Split(C_r, m, kappa)


def wants_mixed(C: np.ndarray) -> bool:
    """Nearly incompressible: the stiff normal eigenvalue dwarfs both the soft one and C66.

    (A near-singular lattice has a *soft* eigenvalue near 0 but a stiff one of order C66:
    no locking there, and the displacement formulation is used.)
    """
    w = np.linalg.eigvalsh(C[:2, :2])
    if not w[1] > MIXED_RATIO * max(w[0], C[2, 2]):
        return False
    # with couplings C16, C26 the remainder C_r of the split must stay positive
    # semi-definite for the u-p system to be stable; where it does not, the displacement
    # formulation is used
    return bool(np.linalg.eigvalsh(split(C, True).C_r)[0] >= -1e-12 * w[1])


class DofBasis(CellBasis):
    """A scikit-fem ``CellBasis`` on every element whose basis-function values at the quadrature
    points (``basis``) are tabulated only when something asks for them.

    The assembly (:mod:`continuum.assembly`) works from reference integrals and needs only the
    dof layout (``element_dofs``, ``nodal_dofs``, ``N``, ``doflocs``...); tabulating every
    basis function of a vector P7 on every element was a tenth of a solve's time.  Everything
    else (``probes``, ``interpolate``, forms) behaves as in ``CellBasis``."""

    def __init__(self, mesh, elem, intorder=None, quadrature=None):
        super(CellBasis, self).__init__(mesh, elem, None, intorder, quadrature, mesh.refdom, None, True)
        # the dof locations as scikit-fem's (its own loop over the local dofs, one numpy
        # assignment per dof and coordinate, was most of this basis's set-up at P7)
        loc = self.mapping.F(elem.doflocs.T)  # (2, n_elements, nb)
        self.doflocs = np.zeros((loc.shape[0], self.N))
        self.doflocs[:, self.dofs.element_dofs] = loc.transpose(0, 2, 1)
        self.tind, self.nelems = None, mesh.nelements
        self.dx = np.abs(self.mapping.detDF(self.X)) * np.broadcast_to(self.W, (self.nelems, self.W.shape[-1]))

    def __getattr__(self, name):
        if name == "basis":  # only reached while it is not yet tabulated
            self.basis = [self.elem.gbasis(self.mapping, self.X, j, tind=self.tind) for j in range(self.Nbfun)]
            return self.basis
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


def _strain(u):
    return (u.grad[0][0], u.grad[1][1], u.grad[0][1] + u.grad[1][0])


def _elastic_form(C):
    C = np.asarray(C, dtype=np.float64)
    pairs = [(i, j, float(C[i, j])) for i in range(3) for j in range(3) if C[i, j] != 0.0]

    @BilinearForm
    def a(u, v, w):
        e, f = _strain(u), _strain(v)
        return sum(c * e[j] * f[i] for i, j, c in pairs)

    return a


def _coupling_form(m):
    m0, m1 = float(m[0]), float(m[1])

    @BilinearForm
    def b(u, q, w):
        return q * (m0 * u.grad[0][0] + m1 * u.grad[1][1])

    return b


@BilinearForm
def _mass(p, q, w):
    return p * q


@dataclass
class Region:
    """One material region's share of the system."""

    name: str
    elements: np.ndarray
    split: Split
    basis_p: Basis | None = None
    p_dofs: np.ndarray | None = None  # pressure dofs of basis_p kept (touched by the region)
    p_slice: slice | None = None  # where they sit in the unknown vector
    A: sp.csr_matrix | None = None
    B: sp.csr_matrix | None = None  # (n_p kept, n_u)
    M: sp.csr_matrix | None = None  # pressure mass / kappa
    condensed: object = None  # continuum.assembly.Condensed of a condensed region


@dataclass
class FEResult:
    """Everything a :class:`~continuum.solution.ContinuumSolution` needs from a solve."""

    skmesh: MeshTri
    basis_u: Basis
    basis_s: Basis  # scalar basis of one displacement component (vector dof = 2 s + c)
    x: np.ndarray  # all unknowns: displacement dofs, then the pressures of each mixed region
    n_u: int
    regions: list
    floor_facets: np.ndarray
    reaction: np.ndarray  # (n_u,) the force the floor (or substrate) exerts on the slab, at floor dofs
    floor_z_dofs: np.ndarray
    timings: dict = field(default_factory=dict)
    solver: str = ""
    formulation: str = ""
    pinned: bool = False
    #: ``x`` less the slab's rigid-body motion (``x - N a``, see :func:`deflation_modes`), which
    #: carries the slab's strain without the round-off of a large rigid motion; None: ``x`` itself
    y: np.ndarray | None = None
    #: the a-posteriori check of the solve (:func:`balance`): residual, imbalance, support forces
    check: dict | None = None

    @property
    def u(self) -> np.ndarray:
        return self.x[: self.n_u]

    @property
    def u_strain(self) -> np.ndarray:
        """The displacement dofs that carry the slab's strain (``u`` up to a rigid motion)."""
        return self.u if self.y is None else self.y[: self.n_u]


def facets_of(skmesh: MeshTri, edges: np.ndarray) -> np.ndarray:
    """skfem facet indices of boundary edges given as node pairs (k, 2)."""
    if len(edges) == 0:
        return np.zeros(0, dtype=np.int64)
    n = skmesh.p.shape[1]
    f = np.sort(skmesh.facets, axis=0)
    keys = f[0].astype(np.int64) * n + f[1]
    order = np.argsort(keys)
    e = np.sort(np.asarray(edges, dtype=np.int64), axis=1)
    want = e[:, 0] * n + e[:, 1]
    pos = np.searchsorted(keys, want, sorter=order)
    idx = order[np.minimum(pos, len(order) - 1)]
    if not np.array_equal(keys[idx], want):  # pragma: no cover - mesh groups are mesh edges
        raise RuntimeError("a boundary edge of the mesh is not a facet")
    return idx


def _facet_dofs(basis_s: Basis, facets: np.ndarray, components=(0, 1)) -> np.ndarray:
    """Vector displacement dofs (the given components) whose basis functions live on ``facets``.

    ``basis_s`` is the scalar basis of one component; skfem's vector element interleaves
    the components, so the vector dof of scalar dof ``s`` and component ``c`` is ``2 s + c``.
    """
    if len(facets) == 0:
        return np.zeros(0, dtype=np.int64)
    s = scalar_facet_dofs(basis_s, facets)
    return np.concatenate([2 * s + c for c in components]).astype(np.int64)


def scalar_facet_dofs(basis_s: Basis, facets: np.ndarray) -> np.ndarray:
    """Dofs of the scalar basis whose functions do not vanish on ``facets`` (sorted)."""
    nodes = np.unique(basis_s.mesh.facets[:, facets])
    out = [basis_s.nodal_dofs[:, nodes].ravel()]
    if basis_s.facet_dofs.size:
        out.append(basis_s.facet_dofs[:, facets].ravel())
    return np.unique(np.concatenate(out)).astype(np.int64)


#: displacement element and, for the mixed formulation, the pressure element of each order
#: (scikit-fem's own up to P4, :class:`continuum.elements.ElementTriPk` above: the same family)
_SCALAR = {1: ElementTriP1, 2: ElementTriP2, 3: ElementTriP3, 4: ElementTriP4,
           **{k: (lambda k=k: ElementTriPk(k)) for k in range(5, MAX_ORDER + 1)}}
#: the element orders a solve accepts (an error estimate one order up uses MAX_ORDER - 1 at most)
ORDERS = (1, 2, 3, 4, 5, 6)
#: the highest order a solve is made at (its checks one order up: 7)
MAX_SOLVE_ORDER = 7


def displacement_element(order: int, mixed: bool):
    """Scalar element of one displacement component."""
    if order == 1 and mixed:
        return ElementTriMini()
    return _SCALAR[order]()


def pressure_element(order: int):
    return ElementTriP1() if order <= 2 else _SCALAR[order - 1]()


def assemble_and_solve(slab, force, mesh, order: int = 2, formulation: str = "auto",
                       solver: str = "auto", condense=None, mirror=None) -> FEResult:
    """Assemble the system for ``slab`` under ``force`` on ``mesh`` and solve it.

    Parameters
    ----------
    slab : continuum.Slab
    force : continuum.PointForce
    mesh : meshes.SlabMesh
        Must have been made for this slab (same width, height and substrate depth).
    order : int
        1 to :data:`MAX_SOLVE_ORDER`.
    formulation : {"auto", "displacement", "mixed"}
    solver : {"auto", "pardiso", "splu", "spsolve", "amg"}
        See :mod:`core.linsolve` (``use="fe"``).
    condense : bool, optional
        Condense the element-interior displacement dofs out before the global solve
        (:class:`continuum.assembly.Condensed`; the same solution to round-off, a smaller
        system).  Default: from order 3 on (both formulations).
    mirror : bool, optional
        Solve the symmetric and the antisymmetric part on the left half of the mesh
        (:mod:`continuum.symmetry`; the same solution to round-off, about half the unknowns
        per factorisation).  Default: wherever the problem is mirror-symmetric (every material
        without the couplings ``C16, C26`` on a mirror-symmetric mesh); False: the whole mesh.

    Returns
    -------
    FEResult
        With the nodal reactions of the slab at the floor's vertical dofs (``reaction``), the
        input of the consistent traction recovery (:mod:`continuum.floor_traction`).
    """
    t0 = time.perf_counter()
    floor = slab.floor
    materials = [("slab", slab.material)]
    if floor.kind == "substrate":
        materials.append(("substrate", floor.material))
    if formulation == "auto":
        mixed_any = [wants_mixed(m.matrix) for _, m in materials]
    else:
        mixed_any = [formulation == "mixed"] * len(materials)
    mixed = any(mixed_any)
    skmesh = MeshTri(np.ascontiguousarray(mesh.points.T), np.ascontiguousarray(mesh.triangles.T))
    e_s = displacement_element(order, mixed)
    e_u = ElementVector(e_s)
    # the matrices are assembled from reference integrals (continuum.assembly, exact on affine
    # triangles): the bases need no quadrature of their own, one point keeps them cheap
    basis_u = DofBasis(skmesh, e_u, intorder=1)
    basis_s = DofBasis(skmesh, e_s, quadrature=basis_u.quadrature)
    n_u = basis_u.N
    dofs_s = basis_s.element_dofs
    # the mirror-symmetric problem is assembled over the left half only (continuum.symmetry)
    half = (mirror is None or bool(mirror)) and not any(m.has_couplings for _, m in materials)

    def assembled(elements):
        return symmetry.left_elements(mesh.points, mesh.triangles, elements) if half else elements

    regions = []
    offset = n_u
    # the element-interior displacement dofs are condensed out element by element
    # (continuum.assembly.Condensed): the global system keeps the vertex and edge dofs and, with
    # the mixed formulation, the pressures (continuous: shared between elements)
    # (mixed: only where the remainder C_r is definite, so that each interior block is)
    condensable = order >= 3 and all(not mx or _definite(split(m.matrix, True).C_r)
                                     for (_, m), mx in zip(materials, mixed_any))
    condense = condensable if condense is None else bool(condense and condensable)
    b_u = 2 * 3 * order  # local displacement dofs on an element's boundary
    for k, ((name, mat), mx) in enumerate(zip(materials, mixed_any)):
        elements = np.flatnonzero(mesh.region == k)
        reg = Region(name, elements, split(mat.matrix, mx))
        asm_el = assembled(elements)
        sub = None if len(materials) == 1 and not half else asm_el
        if reg.split.mixed:
            e_p = pressure_element(order)
            bp = Basis(skmesh, e_p, elements=elements, quadrature=basis_u.quadrature)
            dp = bp.dofs.element_dofs[:, elements]
            touched = np.zeros(bp.N, dtype=bool)
            touched[dp] = True
            keep = np.flatnonzero(touched)  # the pressure dofs of the region's elements
            reg.basis_p, reg.p_dofs = bp, keep
            reg.p_slice = slice(offset, offset + len(keep))
            offset += len(keep)
            pglob = np.full(bp.N, -1, dtype=np.int64)
            pglob[keep] = np.arange(reg.p_slice.start, reg.p_slice.stop)
        if condense:
            Ke = assembly.elastic_elements(skmesh, e_s, reg.split.C_r, elements=sub)
            gd = assembly.vector_dofs(dofs_s, sub)
            fe = np.zeros(gd.shape)
            if k == 0 and slab.gravity > 0:  # the slab's weight (a substrate is weightless)
                _, J = assembly.affine(skmesh, sub)
                fe[:, 1::2] = -slab.gravity * J[:, None] * reference_integrals(e_s)["m"][None, :]
            nb_kept = b_u
            if reg.split.mixed:
                # the whole u-p element block, local order (boundary u, pressures, interior u)
                Be, Me = assembly.coupling_elements(skmesh, e_s, e_p, reg.split.m, elements=asm_el)
                npe, m = Be.shape[1], Ke.shape[1] + Be.shape[1]
                pos_u = np.concatenate([np.arange(b_u), np.arange(b_u + npe, m)])
                pos_p = np.arange(b_u, b_u + npe)
                full = np.zeros((len(asm_el), m, m))
                full[:, pos_u[:, None], pos_u[None, :]] = Ke
                full[:, pos_p[:, None], pos_u[None, :]] = Be
                full[:, pos_u[:, None], pos_p[None, :]] = Be.transpose(0, 2, 1)
                full[:, pos_p[:, None], pos_p[None, :]] = -Me / reg.split.kappa
                Ke = full
                gd = np.concatenate([gd[:, :b_u], pglob[bp.dofs.element_dofs[:, asm_el].T], gd[:, b_u:]], axis=1)
                fe = np.concatenate([fe[:, :b_u], np.zeros((len(asm_el), npe)), fe[:, b_u:]], axis=1)
                nb_kept = b_u + npe
            reg.condensed = assembly.Condensed(Ke, gd, fe, nb_kept)
        else:
            reg.A = assembly.elastic_matrix(skmesh, e_s, dofs_s, reg.split.C_r, n_u, elements=sub)
            if reg.split.mixed:
                B, M = assembly.coupling_matrices(skmesh, e_s, dofs_s, e_p, bp.dofs.element_dofs, reg.split.m, n_u,
                                                  bp.N, elements=asm_el)
                reg.B = B[keep]
                reg.M = M[keep][:, keep] / reg.split.kappa
        regions.append(reg)
    n = offset
    for reg in regions:
        if reg.condensed is not None:  # the whole region's system, its pressures included
            reg.A = reg.condensed.matrix(n)

    # the floor
    floor_facets = facets_of(skmesh, mesh.boundaries["floor"])
    floor_z = _facet_dofs(basis_s, floor_facets, components=(1,))
    # the stiff part (the slab's own blocks) and the soft part (what holds it: Winkler springs,
    # a substrate) apart: the near-rigid-body modes of the slab are deflated against the soft
    # part (see deflation_modes), which needs K_soft N exactly
    K_slab = _region_system(regions[0], n_u, n)
    K_soft = None
    for reg in regions[1:]:
        K_soft = _region_system(reg, n_u, n)
    if floor.kind == "winkler":
        springs = floor_facets
        if half:
            springs = floor_facets[skmesh.p[0, skmesh.facets[:, floor_facets]].sum(axis=0) < 0.0]
        W = winkler_matrix(floor, skmesh, e_u, springs, basis_s.element_dofs)
        K_soft = W if n == n_u else sp.block_diag([W, sp.csr_matrix((n - n_u, n - n_u))], format="csr")
    K = K_slab if K_soft is None else (K_slab + K_soft).tocsr()
    if K_soft is None:
        K_soft = sp.csr_matrix((n, n))
    indefinite = any(reg.split.mixed for reg in regions)

    # loads (point force, gravity on the slab; the weight over the elements assembled)
    F_point = slab_load(slab, force, mesh, skmesh, e_u, basis_u, None, n, gravity=False)
    if condense:  # the weight condensed onto the element boundaries
        F_weight = regions[0].condensed.load(n)
        interior = np.concatenate([reg.condensed.interior for reg in regions])
    else:
        slab_el = None if len(materials) == 1 and not half else assembled(regions[0].elements)
        F_weight = slab_load(slab, force, mesh, skmesh, e_u, basis_u, slab_el, n) - F_point
        interior = np.zeros(0, dtype=np.int64)
    fixed, pinned = essential_dofs(slab, force, mesh, skmesh, basis_s, basis_u, floor_facets)
    slab_dofs = _region_dofs(basis_u, regions[0], skmesh)
    mir = _mirror(mesh, basis_s, regions, n) if half else None
    if mir is None and half:  # the mesh is not a mirror image of itself: assemble the whole of it
        return assemble_and_solve(slab, force, mesh, order, formulation, solver, condense, mirror=False)
    # the load of the whole mesh (the weight, gravity's symmetric load, mirrored onto the right half)
    F_slab = F_point + (F_weight if mir is None else mir.force(F_weight, 1))
    if mir is None:
        parts = [(None, F_slab, fixed)]
    else:
        parts = []
        for s in (1, -1):
            held = mir.held(s)
            held[fixed] = True
            parts.append((s, mir.load(F_slab, s), held))
        solved = [p for p in parts if np.any(p[1])] or parts[:1]  # a part of no load is zero
        # (the rigid motions of a part not solved still count among the slab's free ones)
        unsolved_modes = sum(_free_motions(slab, basis_s, basis_u, n, np.flatnonzero(p[2]),
                                           slab_dofs[~mir.is_right[slab_dofs]], e_s)[1].shape[1]
                             for p in parts if not any(p is q for q in solved))
        parts = solved
    t1 = time.perf_counter()

    x, y, R = np.zeros(n), np.zeros(n), -F_slab
    amplitudes, residual, refinements, modes = [], 0.0, 0, 0 if mir is None else unsolved_modes
    for part, F, held in parts:
        keep = np.ones(n, dtype=bool)
        keep[held] = False
        keep[interior] = False
        free = np.flatnonzero(keep)
        own = slab_dofs if mir is None else slab_dofs[~mir.is_right[slab_dofs]]
        if mir is not None:
            held = np.flatnonzero(held)
        N = deflation_modes(slab, basis_s, basis_u, n, held, own, e_s, K, free, solver, regions)
        KN = K_soft @ N  # K_slab N = 0: the modes are rigid motions of the slab, exactly
        ds = linsolve.solve_deflated(K[free][:, free], F[free], N[free], KN[free], solver, use="fe",
                                     definite=not indefinite)
        yp = np.zeros(n)
        yp[free] = ds.y
        xp = N @ ds.a + yp
        if condense:  # the interior dofs from the boundary ones, element by element
            for reg in regions:  # (the element loads, the weight, are the symmetric part's)
                reg.condensed.recover(xp, load=part is None or part > 0)
                reg.condensed.recover(yp, load=part is None or part > 0)
        # the force on the slab from its supports, at every slab dof: the slab-region rows of
        # K_slab y - f (the rigid part N a strains nothing, so only y enters: no cancellation)
        rp = K_slab @ yp
        if mir is not None:
            xp, yp, rp = mir.field(xp, part), mir.field(yp, part), mir.force(rp, part)
        x += xp
        y += yp
        R += rp
        amplitudes += [float(v) for v in ds.a]
        residual, refinements = max(residual, ds.residual), max(refinements, ds.refinements)
        modes += int(N.shape[1])
    t2 = time.perf_counter()

    # the held dofs of the slab and every floor dof (masks: sorted sets without a sort)
    on_slab, on_support = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    on_slab[slab_dofs] = True
    on_support[fixed[on_slab[fixed]]] = True
    on_support[_facet_dofs(basis_s, floor_facets)] = True
    support = np.flatnonzero(on_support)
    check = balance(R[:n_u], support, force, slab, residual)
    check.update(deflated_modes=modes, refinements=refinements)
    if modes:
        check["rigid_amplitudes"] = amplitudes
    if mir is not None:
        check["mirror_parts"] = len(parts)

    if pinned:
        remove_translation(x, skmesh, basis_u, basis_s, floor_facets, order)

    rows = floor_z
    reaction = np.zeros(n_u)
    reaction[rows] = R[rows]
    t3 = time.perf_counter()
    return FEResult(skmesh=skmesh, basis_u=basis_u, basis_s=basis_s, x=x, n_u=n_u, regions=regions, floor_facets=floor_facets,
                    reaction=reaction, floor_z_dofs=rows, solver=ds.method,
                    formulation="mixed" if mixed else "displacement", pinned=pinned,
                    timings={"assemble": t1 - t0, "solve": t2 - t1, "recover": t3 - t2},
                    y=y if modes else None, check=check)


def _mirror(mesh, basis_s, regions, n):
    """The :class:`continuum.symmetry.Mirror` of the unknowns (displacements, then each mixed
    region's pressures), or None where the mesh is not its own mirror image or an element
    straddles the axis (a lattice-aligned mesh: its halves are not meshes)."""
    if symmetry.straddles(mesh.points, mesh.triangles):
        return None
    loc = np.array(basis_s.doflocs, dtype=np.float64)
    if basis_s.interior_dofs.size:  # (the MINI bubble has no node: its element's centroid)
        centroids = mesh.points[mesh.triangles].mean(axis=1).T
        for row in basis_s.interior_dofs:
            gone = ~np.isfinite(loc[0, row])
            loc[:, row[gone]] = centroids[:, gone]
    s = np.arange(loc.shape[1])
    blocks = [(loc, np.column_stack([2 * s, 2 * s + 1]), [-1.0, 1.0], [0, 1])]
    for reg in regions:
        if reg.split.mixed:
            p = np.arange(reg.p_slice.start, reg.p_slice.stop)
            blocks.append((reg.basis_p.doflocs[:, reg.p_dofs], p[:, None], [1.0], [1]))
    try:
        return symmetry.Mirror(n, blocks, float(np.ptp(mesh.points, axis=0).max()))
    except ValueError:
        return None


def _definite(C) -> bool:
    w = np.linalg.eigvalsh(C)
    return bool(w[0] > 1e-9 * w[-1])


def _region_system(reg, n_u, n) -> sp.csr_matrix:
    """One region's blocks ``[[A, B^T], [B, -M]]`` placed in the full ``n x n`` system (a
    condensed region's ``A`` is that already)."""
    if reg.condensed is not None or (not reg.split.mixed and n == n_u):
        return reg.A
    A = sp.coo_matrix(reg.A)
    rows, cols, data = [A.row], [A.col], [A.data]
    if reg.split.mixed:
        B = sp.coo_matrix(reg.B)
        M = sp.coo_matrix(reg.M)
        p0 = reg.p_slice.start
        rows += [B.row + p0, B.col, M.row + p0]
        cols += [B.col, B.row + p0, M.col + p0]
        data += [B.data, B.data, -M.data]
    return sp.csr_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def _region_dofs(basis_u, reg, skmesh) -> np.ndarray:
    """The unknowns of a region: the displacement dofs of its elements and its pressures."""
    mask = np.zeros(basis_u.N, dtype=bool)
    mask[basis_u.element_dofs[:, reg.elements]] = True
    u = np.flatnonzero(mask)
    if reg.split.mixed:
        u = np.concatenate([u, np.arange(reg.p_slice.start, reg.p_slice.stop)])
    return u.astype(np.int64)


def _free_motions(slab, basis_s, basis_u, n, fixed, slab_dofs, e_s, rotation_dofs=None):
    """The candidate rigid motions ``c`` (n, 3) of :func:`deflation_modes` and the combinations
    ``V`` (3, m) of them that the ``fixed`` dofs leave free, and the Lagrange mask of the scalar dofs."""
    loc = basis_s.doflocs
    h = slab.height
    n_s = basis_s.N
    lagrange = np.ones(n_s, dtype=bool)
    if isinstance(e_s, ElementTriMini):
        lagrange[basis_s.interior_dofs.ravel()] = False
    c = np.zeros((n, 3))
    ix, iz = 2 * np.arange(n_s), 2 * np.arange(n_s) + 1
    c[ix, 0] = lagrange
    c[iz, 1] = lagrange
    c[ix, 2] = np.where(lagrange, -(loc[1] - h), 0.0)
    c[iz, 2] = np.where(lagrange, loc[0], 0.0)
    on_slab = np.zeros(n, dtype=bool)
    on_slab[slab_dofs] = True
    on_slab[basis_u.N:] = False  # pressures: a rigid motion carries none
    c[~on_slab] = 0.0
    if rotation_dofs is not None:
        c[rotation_dofs, 2] = 1.0
        on_slab[rotation_dofs] = True
    c[:, 2] /= max(slab.width, slab.height)  # the three columns of one size
    held = fixed[on_slab[fixed]]
    if len(held):
        # only V is wanted: the thin SVD (U of all the held dofs squared was a tenth of a
        # second at 10^4 of them); full V when fewer rows than columns
        _, sv, Vt = np.linalg.svd(c[held], full_matrices=len(held) < 3)
        rank = int(np.sum(sv > 1e-10 * max(sv.max(), 1.0)))
        V = Vt[rank:].T
    else:
        V = np.eye(3)
    return c, V, lagrange


def deflation_modes(slab, basis_s, basis_u, n, fixed, slab_dofs, e_s, K, free, solver, regions,
                    rotation_dofs=None) -> np.ndarray:
    """The slab's rigid-body motions that its supports leave free, as unknown vectors (n, m).

    Candidates: the translations ``u = (1, 0)``, ``(0, 1)`` and the rotation
    ``u = (-(z - h), x)`` about the load point, interpolated at the slab's dofs (exact: Pk
    holds linear fields; the MINI bubble and every pressure are zero; ``rotation_dofs``, the
    unknowns of a Cosserat microrotation, turn with the rotation by the same angle), combined into the
    motions that vanish at the slab's fixed dofs (the null space of those rows, by SVD).  A
    rigid floor or roller walls on a frictionless floor leave none; a Winkler floor or a
    substrate leaves the vertical translation under roller walls and all three under free walls
    (the translation along x is held by the pin at the load node where nothing else holds it).

    Under a substrate each mode is extended into the substrate's own dofs by the discrete
    elastic field it drives there (with the mode at the interface and the base held), so that
    ``K N`` vanishes at every dof but those of the interface: ``N`` is then the near-null space
    itself, not only its trace on the slab.  For the vertical translation between roller walls
    over an orthotropic substrate that field is the uniform compression ``u_z = (z + D)/D``
    (a linear field, which the elements hold exactly: no solve); otherwise the substrate's
    system is solved for it.
    """
    c, V, lagrange = _free_motions(slab, basis_s, basis_u, n, fixed, slab_dofs, e_s, rotation_dofs)
    loc = basis_s.doflocs
    iz = 2 * np.arange(basis_s.N) + 1
    if V.shape[1] == 0:
        return np.zeros((n, 0))
    N = c @ V
    N[fixed] = 0.0
    in_slab = np.zeros(n, dtype=bool)
    in_slab[slab_dofs] = True
    other = free[~in_slab[free]]
    sub = regions[1] if len(regions) > 1 else None
    vertical = V.shape[1] == 1 and abs(abs(V[1, 0]) - 1.0) < 1e-12
    if len(other) and vertical and slab.walls == "roller" and not slab.floor.material.has_couplings:
        N = c[:, [1]].copy()
        D = slab.floor.depth
        zs = loc[1]
        below = np.zeros(n, dtype=bool)
        below[other] = True
        below[basis_u.N:] = False
        sel = below[iz] & lagrange  # a MINI bubble's coefficient of a linear field is zero
        N[iz[sel], 0] = (zs[sel] + D) / D
        if sub.split.mixed:  # the uniform strain's pressure, kappa m . eps = kappa m_z / D
            N[sub.p_slice, 0] = sub.split.kappa * sub.split.m[1] / D
        N[fixed] = 0.0
    elif len(other):
        # the substrate's response to each mode at the interface (base and walls held)
        Koo = K[other][:, other]
        rhs = -(K[other] @ N)
        ext, _ = linsolve.solve(Koo, rhs, solver, use="fe", definite=not np.any(other >= basis_u.N))
        N[other] = ext.reshape(len(other), -1)
    return N


def balance(R, support, force, slab, residual, scale=None) -> dict:
    """The self-check of a solve: its relative residual and the balance of the support forces.

    ``R`` (n,): the force on the slab from outside at each dof (the slab's internal force less
    the applied load), ``support``: the dofs where floor and walls act.  At every other dof
    ``R`` must vanish; summed over the supports it must balance the applied point force and
    the weight ``g L h``.  Returns the totals and ``imbalance``, the size of their sum relative
    to ``|F| + g L h`` (or to ``scale``, where other loads count too).
    """
    sx = support[support % 2 == 0] if len(support) else support
    sz = support[support % 2 == 1] if len(support) else support
    n_u = len(R)
    sx, sz = sx[sx < n_u], sz[sz < n_u]
    fx_s, fz_s = float(R[sx].sum()), float(R[sz].sum())
    weight = slab.gravity * slab.width * slab.height
    ax, az = force.fx, force.fz - weight
    if scale is None:
        scale = float(np.hypot(force.fx, force.fz)) + weight
    scale = scale or 1.0
    imb = float(np.hypot(fx_s + ax, fz_s + az) / scale)
    return {"residual": float(residual), "imbalance": imb, "support_force": [fx_s, fz_s],
            "applied_force": [float(ax), float(az)]}


def _vector_of_h1(e_u) -> bool:
    """A two-component ``ElementVector`` of a scalar H1 element (the vectorised assembly's case)."""
    return isinstance(e_u, ElementVector) and e_u.dim == 2 and isinstance(e_u.elem, ElementH1)


def winkler_matrix(floor, skmesh, e_u, floor_facets, element_dofs=None) -> sp.csr_matrix:
    """``int (kn u_z v_z + kt u_x v_x) ds`` over the floor facets (the Winkler springs);
    ``element_dofs``: those of the scalar element of ``e_u`` (default: from a new basis)."""
    kn, kt = floor.kn, floor.kt
    if _vector_of_h1(e_u):
        # the scalar trace mass, on both components (vector dof 2 s + c: a Kronecker product)
        dofs = DofBasis(skmesh, e_u.elem, intorder=1).element_dofs if element_dofs is None else element_dofs
        M = assembly.EdgeTrace(skmesh, e_u.elem, dofs, floor_facets).mass(int(dofs.max()) + 1)
        return sp.kron(M, sp.diags([kt, kn]), format="csr")
    fb = FacetBasis(skmesh, e_u, facets=floor_facets)

    @BilinearForm
    def springs(u, v, w):
        return kn * u[1] * v[1] + kt * u[0] * v[0]

    return asm(springs, fb).tocsr()


def slab_load(slab, force, mesh, skmesh, e_u, basis_u, slab_elements, n, gravity=True) -> np.ndarray:
    """The load vector (n,): the point force at the load node and gravity on the slab
    (``gravity=False``: the point force alone).

    ``slab_elements``: the slab's elements when the mesh also holds a substrate (taken
    weightless), ``None`` when it is all slab."""
    F = np.zeros(n)
    node = mesh.load_node
    F[basis_u.nodal_dofs[0, node]] += force.fx
    F[basis_u.nodal_dofs[1, node]] += force.fz
    if not gravity:
        return F
    if slab.gravity > 0 and _vector_of_h1(e_u):
        bs = DofBasis(skmesh, e_u.elem, intorder=1)
        F[1:2 * bs.N:2] -= slab.gravity * assembly.load_vector(skmesh, e_u.elem, bs.element_dofs, bs.N,
                                                               elements=slab_elements)
    elif slab.gravity > 0:
        g = slab.gravity
        b_slab = Basis(skmesh, e_u, elements=slab_elements, intorder=2 * e_u.maxdeg)

        @LinearForm
        def weight(v, w):
            return -g * v[1]

        F[:basis_u.N] += asm(weight, b_slab)
    return F


#: the profiles of a spread load (:func:`spread_load`)
LOAD_PROFILES = ("uniform", "cos2", "ends")
#: ``"ends"``: the inner edge of each of its two strips, as a fraction of the half-width
ENDS_INNER = 0.6


def load_profile(x, width: float, profile: str = "uniform") -> np.ndarray:
    """The traction profile ``p(x)`` (per unit length, integral 1) of a load of ``width`` centred
    at ``x = 0``: ``"cos2"`` is ``(2/width) cos^2(pi x / width)`` for ``|x| < width/2`` (smooth:
    value and slope vanish at its ends), ``"uniform"`` is ``1/width`` there; ``"ends"`` puts half
    the force uniformly on each of two narrow strips at the ends, ``0.3 width < |x| < width/2``
    (:data:`ENDS_INNER`; two narrow loads, as the loaded particle's two oblique bonds that reach
    the row below at ``x = +-d/2``: width ``1.25 d`` centres strips of ``d/4`` there); all zero
    outside."""
    x = np.asarray(x, dtype=np.float64)
    inside = np.abs(x) < 0.5 * width
    if profile == "uniform":
        return np.where(inside, 1.0 / width, 0.0)
    if profile == "ends":
        strip = inside & (np.abs(x) > 0.5 * ENDS_INNER * width)
        return np.where(strip, 1.0 / ((1.0 - ENDS_INNER) * width), 0.0)
    return np.where(inside, (2.0 / width) * np.cos(np.pi * x / width) ** 2, 0.0)


def _load_support(width: float, profile: str) -> tuple:
    """The intervals of ``x`` where :func:`load_profile` is smooth and may be nonzero."""
    if profile == "ends":
        a, b = 0.5 * ENDS_INNER * width, 0.5 * width
        return ((-b, -a), (a, b))
    return ((-0.5 * width, 0.5 * width),)


def spread_load(force, width: float, skmesh, basis_u, top_facets, n, profile: str = "uniform") -> np.ndarray:
    """The load vector (n,) of the force ``(fx, fz)`` spread as the traction ``(fx, fz) p(x)``
    over the top surface (:func:`load_profile`), lumped onto the top surface's element
    vertices: vertex ``i`` carries ``(fx, fz) int p(x) lambda_i(x) dx`` with ``lambda_i`` the
    piecewise-linear hat of the vertex (Gauss-Legendre, 16 points on each facet's part under
    each smooth piece of the load: exact for ``"uniform"`` and ``"ends"``, to round-off for
    ``"cos2"``).

    Why lumped, not the consistent load of the element: every vertex then gets a share of the
    force with its direction (``lambda_i >= 0``), a force pushing on the surface as a
    particle's does, and the resultant and the moment about ``x = 0`` are the traction's
    exactly (``sum lambda_i = 1``, ``sum lambda_i x_i = x``).  The consistent P2 load of a
    traction that varies within a facet gives its end vertices shares of *opposite* sign
    (``int p phi_i`` with the quadratic ``phi_i < 0`` on half the facet): a pull on the free
    surface, which a tension-free material cannot hold, so the one-sided energy has no minimum
    (measured: a uniform load of width ``d`` in the paper's case then stalls the Newton
    iteration at a residual of 4e-3 while the energy falls linearly without bound; the
    quadratic vertex function against a traction vanishing quadratically at the vertex, as a
    ``cos^2`` profile's tail does, gives -1/60 of its scale: a smaller pull of the same kind)."""
    F = np.zeros(n)
    ends_all = skmesh.facets[:, top_facets]  # (2, m) vertex numbers
    t, wq = np.polynomial.legendre.leggauss(16)
    for a, b in _load_support(width, profile):
        xa, xb = skmesh.p[0, ends_all[0]], skmesh.p[0, ends_all[1]]
        lo, hi = np.maximum(np.minimum(xa, xb), a), np.minimum(np.maximum(xa, xb), b)
        under = hi > lo
        if not under.any():
            continue
        xa, xb, lo, hi, ends = xa[under], xb[under], lo[under], hi[under], ends_all[:, under]
        xq = 0.5 * (lo + hi)[:, None] + 0.5 * (hi - lo)[:, None] * t[None, :]  # (m, 16)
        pw = load_profile(xq, width, profile) * (0.5 * (hi - lo))[:, None] * wq[None, :]
        lam_b = (xq - xa[:, None]) / (xb - xa)[:, None]  # the hat of vertex b on the facet
        share_b = (pw * lam_b).sum(axis=1)
        share_a = pw.sum(axis=1) - share_b
        nodes = np.concatenate([ends[0], ends[1]])
        share = np.concatenate([share_a, share_b])
        for comp, f in ((0, float(force.fx)), (1, float(force.fz))):
            np.add.at(F, basis_u.nodal_dofs[comp, nodes], f * share)
    return F


def essential_dofs(slab, force, mesh, skmesh, basis_s, basis_u, floor_facets) -> tuple[np.ndarray, bool]:
    """The displacement dofs held at zero by the floor, base and walls, and whether the
    horizontal translation had to be pinned at the load node (see module docstring)."""
    floor = slab.floor
    fixed = []
    if floor.kind == "rigid":
        fixed.append(_facet_dofs(basis_s, floor_facets))
    elif floor.kind == "frictionless":
        fixed.append(_facet_dofs(basis_s, floor_facets, components=(1,)))
    elif floor.kind == "substrate":
        fixed.append(_facet_dofs(basis_s, facets_of(skmesh, mesh.boundaries["base"])))
    wall_facets = np.concatenate([facets_of(skmesh, mesh.boundaries[k])
                                  for k in ("left", "right", "substrate_left", "substrate_right")])
    if slab.walls == "roller":
        fixed.append(_facet_dofs(basis_s, wall_facets, components=(0,)))
    elif slab.walls == "clamped":
        fixed.append(_facet_dofs(basis_s, wall_facets))
    pinned = slab.walls == "free" and (floor.kind == "frictionless" or (floor.kind == "winkler" and floor.kt == 0))
    if pinned:
        if force.fx != 0.0:
            raise ValueError(
                "an oblique force (angle != 90) on a slab with free walls on a floor without friction "
                f"({floor.describe()}) has no static equilibrium: nothing balances its horizontal "
                "component; use roller or clamped walls, a rigid floor or kt > 0"
            )
        fixed.append(np.array([basis_u.nodal_dofs[0, mesh.load_node]]))
    fixed = np.unique(np.concatenate(fixed)) if fixed else np.zeros(0, dtype=np.int64)
    return fixed, pinned


def remove_translation(x, skmesh, basis_u, basis_s, floor_facets, order):
    """Shift ``u_x`` (in place) to a zero mean over the floor: the arbitrary horizontal
    translation of a pinned solve (a constant is represented exactly: shift every x dof of
    the Lagrange basis; the MINI bubble's dofs are not nodal values and stay)."""
    floor_nodes = np.unique(skmesh.facets[:, floor_facets])
    shift = x[basis_u.nodal_dofs[0, floor_nodes]].mean()
    lagrange = np.concatenate([basis_s.nodal_dofs.ravel(), basis_s.facet_dofs.ravel(),
                               basis_s.interior_dofs.ravel() if order > 1 else np.zeros(0, int)])
    x[2 * lagrange.astype(np.int64)] -= shift
