"""The Cosserat (micropolar) slab: classical limits, closed forms of a layer, balance to
round-off, mirror symmetry, refusals (continuum.cosserat)."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from skfem import FacetBasis, LinearForm, MeshTri, asm

from continuum import CosseratMaterial, Floor, Material, PointCouple, PointForce, Slab, cosserat, series, solve
from continuum.fem import _facet_dofs, scalar_facet_dofs

CLASSICAL = Material.isotropic(1.0, 0.25)
LAM, MU = CLASSICAL.lame


def cos_mat(mu_c=0.5 * MU, length=0.1):
    return CosseratMaterial.from_classical(CLASSICAL, mu_c, length)


def rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


# ------------------------------------------------------------------ the classical limits
def test_zero_coupling_is_the_classical_slab_to_round_off():
    """mu_c = 0 decouples the rotation: u is the classical field on the same mesh."""
    force = PointForce(1.0, 70.0)
    a = solve(Slab(3.0, 1.0, cos_mat(mu_c=0.0, length=0.2)), force, resolution=0.5)
    b = solve(Slab(3.0, 1.0, CLASSICAL), force, order=2, resolution=0.5)
    x = np.linspace(-1.5, 1.5, 31)
    assert rel(a.floor_stress(x), b.floor_stress(x)) < 1e-10
    pts = np.array([[0.3, 0.4], [-1.1, 0.8], [0.7, 0.05]])
    s = a.stress(pts)
    assert s.shape == (3, 4)
    assert np.allclose(s[:, :3], b.stress(pts), rtol=0, atol=1e-10 * np.abs(s).max())
    assert np.allclose(s[:, 2], s[:, 3], rtol=0, atol=1e-10 * np.abs(s).max())  # symmetric
    assert np.allclose(a.displacement(pts), b.displacement(pts), rtol=0, atol=1e-10)


def test_zero_bending_converges_to_the_classical_slab_under_refinement():
    """B = 0: phi = omega pointwise in the limit; the equal-order FE approaches it at second order."""
    force = PointForce(1.0, 70.0)
    x = np.linspace(-1.0, 1.0, 21)
    errs = []
    for res in (0.5, 1.0):
        c = solve(Slab(2.0, 1.0, CLASSICAL), force, order=2, resolution=res).floor_stress(x)
        s = solve(Slab(2.0, 1.0, CosseratMaterial.from_lame(LAM, MU, 0.5 * MU, 0.0)), force,
                  resolution=res).floor_stress(x)
        errs.append(rel(s, c))
    # measured 6.8e-4 -> 2.0e-4 (and 5.7e-5 at resolution 2): order 1.8
    assert errs[1] < errs[0] / 3.0 and errs[1] < 3e-4


def test_small_coupling_departs_from_the_classical_slab_linearly():
    force = PointForce(1.0, 90.0)
    x = np.linspace(-1.0, 1.0, 21)
    c = solve(Slab(2.0, 1.0, CLASSICAL), force, order=2, resolution=0.5).floor_stress(x)
    d = [rel(solve(Slab(2.0, 1.0, cos_mat(mu_c=f * MU, length=0.3)), force, resolution=0.5).floor_stress(x), c)
         for f in (0.02, 0.01, 0.005)]
    # d = a mu_c + b mu_c^2 (same mesh, so no discretisation difference): the ratio of successive
    # differences tends to 2, its distance from 2 halving (measured 1.927, 1.962, then 1.981)
    r1, r2 = d[0] / d[1], d[1] / d[2]
    assert d[0] > 1e-3 and r1 < r2 < 2.0
    assert (2.0 - r2) == pytest.approx((2.0 - r1) / 2, rel=0.15)


def test_vanishing_length_gives_the_classical_floor_stress():
    """l -> 0 with the rotation free at the floor: the floor stress tends to the classical
    one (at |x| <= 0.6 h), the mesh resolving the rotation boundary layer (h_max = l/2)."""
    force = PointForce(1.0, 90.0)
    x = np.linspace(-0.6, 0.6, 13)
    c = solve(Slab(2.0, 1.0, CLASSICAL), force, order=3, resolution=2).floor_stress(x)
    d = []
    for ell in (0.2, 0.1, 0.05):
        sol = cosserat.solve(Slab(2.0, 1.0, cos_mat(length=ell)), force, h_max=ell / 2, h_min=0.004,
                             floor_rotation="free")
        d.append(rel(sol.floor_stress(x), c))
    # measured 0.066, 0.031, 0.012 (benchmarks/cosserat.py: towards order 2 at smaller l)
    assert d[0] / d[1] > 1.9 and d[1] / d[2] > 2.3 and d[2] < 0.015


# ------------------------------------------------------------------ closed forms
def _layer(m, h, n, shear, couple, order=2):
    """A layer 0 <= z <= h held at z = 0 (u = 0, phi = 0), u_z = 0 everywhere, uniform top shear
    and couple; the walls carry nothing else (their natural conditions hold for the 1D field)."""
    mesh = MeshTri.init_tensor(np.linspace(0, 0.5 * h, 3), np.linspace(0, h, n + 1))
    K, bu, bs, bp = cosserat.stiffness(m, mesh, order)
    n_u = bu.N
    top = mesh.facets_satisfying(lambda p: np.isclose(p[1], h))
    bot = mesh.facets_satisfying(lambda p: np.isclose(p[1], 0.0))

    @LinearForm
    def traction(v, w):
        return shear * v[0]

    @LinearForm
    def moment(q, w):
        return couple * q

    F = np.concatenate([asm(traction, FacetBasis(mesh, bu.elem, facets=top)),
                        asm(moment, FacetBasis(mesh, bp.elem, facets=top))])
    fixed = np.concatenate([_facet_dofs(bs, bot), 2 * np.arange(bs.N) + 1, n_u + scalar_facet_dofs(bp, bot)])
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    u = np.zeros(K.shape[0])
    u[free] = spla.spsolve(K[free][:, free].tocsc(), F[free])
    z = np.linspace(0, h, 41)
    pts = np.vstack([np.full_like(z, 0.25 * h), z])
    return z, bs.probes(pts) @ u[:n_u:2], bp.probes(pts) @ u[n_u:]


@pytest.mark.parametrize("shear, couple", [(1.0, 0.0), (0.0, 0.1)], ids=["shear", "couple"])
def test_layer_under_uniform_shear_or_couple_matches_the_closed_form(shear, couple):
    m = CosseratMaterial.from_lame(0.4, 1.0, 0.5, 4 * 1.0 * 0.1**2)  # l = 0.1 h, N = 0.58
    errs = []
    for n in (16, 32):
        z, ux, phi = _layer(m, 1.0, n, shear, couple)
        ue, pe = cosserat.sheared_layer(m, 1.0, z, shear, couple)
        errs.append(max(rel(ux, ue), rel(phi, pe)))
    # measured: shear 3.1e-4 -> 4.7e-5, couple 4.7e-4 -> 1.2e-4
    assert errs[1] < 2e-4 and errs[1] < errs[0] / 3.5
    # the couple stiffens the layer: under shear it moves less than the classical tau h / mu
    if shear:
        assert ue[-1] < shear / m.mu and ue[-1] > 0.9 * shear / m.mu


# ------------------------------------------------------------------ balance and symmetry
@pytest.mark.parametrize("floor", [Floor.rigid(), Floor.frictionless(), Floor.winkler(30.0, 10.0)],
                         ids=["rigid", "frictionless", "winkler"])
@pytest.mark.parametrize("walls", ["roller", "clamped", "free"])
def test_floor_and_wall_reactions_balance_force_couple_and_weight(floor, walls):
    if floor.kind == "frictionless" and walls == "free":
        load = [PointForce(2.0, 90.0), PointCouple(0.3)]
    else:
        load = [PointForce(2.0, 65.0), PointCouple(0.3)]
    slab = Slab(3.0, 1.0, cos_mat(), floor=floor, walls=walls, gravity=0.4)
    sol = solve(slab, load, resolution=0.4)
    r = sol.reactions
    fx, fz, c = sol.force.fx, sol.force.fz, sol.force.couple
    weight = 0.4 * 3.0 * 1.0
    # moment of the weight about (0, h): the slab is symmetric, so zero
    total = np.array(r["floor"]) + np.array(r["walls"]) + np.array([fx, fz - weight, c])
    assert np.max(np.abs(total)) < 1e-10 * 2.0
    # the recovered floor traction integrates to the floor's vertical reaction
    xs = np.unique(sol.mesh.points[sol.mesh.boundaries["floor"].ravel(), 0])
    g, w = np.polynomial.legendre.leggauss(6)
    a, b = xs[:-1], xs[1:]
    pts = (0.5 * (b - a)[:, None] * (g + 1) + a[:, None]).ravel()
    integral = np.sum(sol.floor_stress(pts).reshape(len(a), -1) * w * 0.5 * (b - a)[:, None])
    assert integral == pytest.approx(-sol.floor_reaction, rel=1e-10)
    if walls == "roller":
        assert sol.floor_reaction == pytest.approx(-fz + weight, rel=1e-11)


def test_mirror_symmetry_of_force_and_couple():
    slab = Slab(3.0, 1.0, cos_mat(), walls="clamped")
    x = np.linspace(0.0, 1.5, 16)
    pts = np.array([[0.3, 0.4], [1.1, 0.8], [0.7, 0.05]])
    mirror = pts * [-1, 1]
    v = solve(slab, PointForce(1.0, 90.0), resolution=0.5)
    s = v.floor_stress(x)
    assert np.max(np.abs(v.floor_stress(-x) - s)) < 1e-11 * np.abs(s).max()
    p = v.rotation(pts)
    assert np.allclose(v.rotation(mirror), -p, rtol=0, atol=1e-11 * np.abs(p).max())
    # sxx, szz even; sxz, szx odd under x -> -x
    a, b = v.stress(pts), v.stress(mirror)
    assert np.allclose(b, a * [1, 1, -1, -1], rtol=0, atol=1e-10 * np.abs(a).max())
    # an oblique force and its mirror image
    f60, f120 = solve(slab, PointForce(1.0, 60.0), resolution=0.5), solve(slab, PointForce(1.0, 120.0), resolution=0.5)
    xx = np.linspace(-1.5, 1.5, 31)
    assert np.max(np.abs(f120.floor_stress(-xx) - f60.floor_stress(xx))) < 1e-11
    # a couple and its opposite; a couple alone presses the floor antisymmetrically
    c1, c2 = solve(slab, PointCouple(0.5), resolution=0.5), solve(slab, PointCouple(-0.5), resolution=0.5)
    s1 = c1.floor_stress(xx)
    assert np.max(np.abs(c2.floor_stress(-xx) - s1)) < 1e-11 * np.abs(s1).max()
    assert np.max(np.abs(s1 + c1.floor_stress(-xx))) < 1e-11 * np.abs(s1).max()
    # the rotation is a pseudo-scalar: mirrored it changes sign, so a couple's rotation field is even
    assert np.allclose(c2.rotation(mirror), -c1.rotation(pts), rtol=0, atol=1e-11)
    assert np.allclose(c1.rotation(mirror), c1.rotation(pts), rtol=0, atol=1e-11)


def test_couple_stress_balances_the_antisymmetric_stress():
    """Moment balance d_i m_i = sxz - szx (= 4 mu_c (phi - omega)), checked away from the
    load with a finite difference of the couple stress of a P3 field."""
    sol = solve(Slab(3.0, 1.0, cos_mat(length=0.2)), [PointForce(1.0, 60.0), PointCouple(0.2)], order=3,
                resolution=1.0)
    p = np.array([[0.45, 0.55], [-0.6, 0.3], [0.2, 0.25]])
    s = sol.stress(p)
    m = sol.slab.material
    assert np.allclose(s[:, 2] - s[:, 3], 4 * m.mu_c * (sol.rotation(p) - sol.macro_rotation(p)), rtol=1e-10,
                       atol=1e-12)
    h = 1e-3
    div = ((sol.couple_stress(p + [h, 0])[:, 0] - sol.couple_stress(p - [h, 0])[:, 0])
           + (sol.couple_stress(p + [0, h])[:, 1] - sol.couple_stress(p - [0, h])[:, 1])) / (2 * h)
    # the strong form holds to the discretisation error of the second derivatives of phi
    # (measured 2 to 6 % here); the weak form balances the moments exactly (reactions test)
    assert np.allclose(div, s[:, 2] - s[:, 3], rtol=0.1, atol=0)


# ------------------------------------------------------------------ refusals
@pytest.mark.parametrize("kwargs, name", [
    (dict(lam=0.4, mu=0.0, mu_c=1.0, bending=1.0), "mu"),
    (dict(lam=-1.5, mu=1.0, mu_c=1.0, bending=1.0), "lam"),
    (dict(lam=0.4, mu=1.0, mu_c=-1.0, bending=1.0), "mu_c"),
    (dict(lam=0.4, mu=1.0, mu_c=1.0, bending=float("nan")), "bending"),
    (dict(lam=0.4, mu=1.0, mu_c=0.0, bending=0.0), "mu_c and bending"),
])
def test_bad_moduli_are_refused_by_name(kwargs, name):
    with pytest.raises(ValueError, match=name):
        CosseratMaterial.from_lame(**kwargs)


def test_unsupported_requests_are_refused():
    slab = Slab(3.0, 1.0, cos_mat())
    with pytest.raises(ValueError, match="series"):
        series.floor_stress(slab, PointForce(), [0.0])
    with pytest.raises(ValueError, match="substrate is nearly incompressible"):
        solve(Slab(3.0, 1.0, cos_mat(), floor=Floor.substrate(Material.isotropic(1.0, 0.49), 0.5)))
    with pytest.raises(ValueError, match="moment"):
        PointCouple(0.0)
    with pytest.raises(ValueError, match="force"):
        solve(slab, "down")
    with pytest.raises(ValueError, match="floor_rotation"):
        cosserat.solve(slab, floor_rotation="rolling")
    with pytest.raises(ValueError, match="incompressible"):
        solve(Slab(3.0, 1.0, CosseratMaterial.from_lame(20.0, 1.0, 0.5, 0.1)))
    with pytest.raises(ValueError, match="points"):
        solve(slab, resolution=0.3).rotation([[0.0, 2.0]])
