"""The fast paths of the one-sided Newton solve (continuum.one_sided): the Newton matrix summed
onto its fixed pattern equals scikit-fem's quadrature assembly of the same form to round-off,
and the mirrored half iteration takes the whole mesh's steps to the same solution."""

import math

import numpy as np
import pytest
from skfem import Basis, BilinearForm, ElementVector, MeshTri, asm

from continuum import Floor, Material, PointForce, Slab, one_sided
from continuum.fem import displacement_element, facets_of, winkler_matrix
from continuum.resolution import mesh_spec
from continuum.single import solve_once
from meshes import slab_mesh

ROW = math.sqrt(3.0) / 2


def _skfem_newton_matrix(basis, n_f, c_f, chi):
    """``sum_f c_f chi_f eps_f(u) eps_f(v)`` by scikit-fem's quadrature (``chi`` (F, E, Q))."""

    @BilinearForm
    def form(u, v, w):
        out = 0.0
        for f in range(3):
            n = n_f[f]
            eu = sum(n[a] * n[b] * u.grad[a][b] for a in range(2) for b in range(2))
            ev = sum(n[a] * n[b] * v.grad[a][b] for a in range(2) for b in range(2))
            out = out + c_f[f] * w[f"chi{f}"] * eu * ev
        return out

    return asm(form, basis, **{f"chi{f}": chi[f] for f in range(3)}).tocsr()


@pytest.mark.parametrize("order", [1, 2, 3])
def test_fixed_pattern_matrix_equals_scikit_fem_assembly(order):
    # a small slab on a Winkler floor (the linear part on the pattern too), random family weights
    # per quadrature point, some dofs fixed: the upper triangle the solver factorises is
    # scikit-fem's matrix on the free dofs
    sl = Slab(width=3.0, height=1.0, material=Material.lattice(0.7, 1.3, one_sided=True),
              floor=Floor.winkler(50.0, 20.0), gravity=1.0)
    mesh = slab_mesh(mesh_spec(sl, 0.4, order=order))
    sk = MeshTri(np.ascontiguousarray(mesh.points.T), np.ascontiguousarray(mesh.triangles.T))
    e_u = ElementVector(displacement_element(order, False))
    basis = Basis(sk, e_u, intorder=max(2, 2 * (order - 1)))
    n_f, c_f = sl.material.families
    W = winkler_matrix(sl.floor, sk, e_u, facets_of(sk, mesh.boundaries["floor"]))
    rng = np.random.default_rng(3)
    free = np.sort(rng.choice(basis.N, size=basis.N - basis.N // 7, replace=False))
    en = one_sided._Energy(basis, n_f, c_f, free, basis.N, W)
    chi = rng.random(en.k.shape)
    chi[rng.random(chi.shape) < 0.3] = 1e-9  # open families, as the iteration weighs them
    K = (_skfem_newton_matrix(basis, n_f, c_f, chi) + W)[free][:, free]
    U = en.upper(chi)
    assert U.has_sorted_indices and np.all(U.tocoo().row <= U.tocoo().col)
    full = en.matrix(chi)
    assert abs(full - K).max() <= 1e-13 * abs(K).max()
    # the same pattern at every call: only the values change
    U2 = en.upper(np.ones_like(chi))
    assert U2.indptr is U.indptr and np.shares_memory(U2.indices, U.indices)
    # most elements closed in every family (their kept linear stiffness), a few moved: as scikit-fem's
    part = np.ones_like(chi)
    moved = rng.random(chi.shape[1]) < 0.2
    part[:, moved] = chi[:, moved]
    K_part = (_skfem_newton_matrix(basis, n_f, c_f, part) + W)[free][:, free]
    assert abs(en.matrix(part) - K_part).max() <= 1e-13 * abs(K_part).max()
    K_closed = (_skfem_newton_matrix(basis, n_f, c_f, np.ones_like(chi)) + W)[free][:, free]
    assert abs(en.matrix(np.ones_like(chi)) - K_closed).max() <= 1e-13 * abs(K_closed).max()


def test_exact_newton_matrix_of_a_part_open_state_is_the_sum_of_its_element_matrices():
    # integrated exactly (P2): the matrix kept for the closed elements plus the moved elements'
    # changes equals the sum of every element's matrix of the same weights, formed afresh
    sl = Slab(width=3.0, height=1.0, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0)
    _, _, state = one_sided.assemble_and_solve(sl, PointForce(4.0), slab_mesh(mesh_spec(sl, 0.4, order=2)),
                                                   order=2, intorder="exact", load_width=0.3, mirror=False)
    en, eps = state["energy"], state["eps"]
    Wt = en.newton_weights(eps, 1e-3, 0.0)
    moved = ~(Wt == en._full).reshape(3, Wt.shape[1], -1).all(axis=(0, 2))
    assert 0.05 < moved.mean() < 0.95  # part open, part closed
    U = en.upper(Wt)
    every = np.arange(Wt.shape[1])
    direct = en._sum @ en._element_matrices(Wt, every)[:, en._iu, en._ju].ravel() + en._A_data
    assert np.abs(U.data - direct).max() <= 1e-13 * np.abs(direct).max()


def _paper_small():
    h = 9 * ROW
    return Slab(width=24.0, height=h, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0 / ROW)


def test_mirrored_half_takes_the_whole_meshs_steps_to_the_same_solution():
    sl, f = _paper_small(), PointForce(30.0)
    whole = solve_once(sl, f, 2, 0.5, one_sided_options={"mirror": False})
    half = solve_once(sl, f, 2, 0.5)
    assert half.info["mirror"] and not whole.info["mirror"]
    a, b = whole.info["newton"], half.info["newton"]
    assert a["iterations"] == b["iterations"] >= 5
    # the whole slab's energy and residual at every step (the regularisation and stops see them)
    assert np.allclose(a["energy"], b["energy"], rtol=1e-11, atol=0.0)
    assert np.allclose(a["residual"], b["residual"], rtol=1e-7, atol=1e-13)
    assert np.allclose(a["open_fraction"], b["open_fraction"], rtol=0.0, atol=1e-12)
    assert half.info["factorisations"] < whole.info["factorisations"] + 1
    x = np.linspace(-12.0, 12.0, 241)
    fw = whole.floor_stress(x)
    assert np.abs(half.floor_stress(x) - fw).max() <= 1e-12 * np.abs(fw).max()
    pts = np.random.default_rng(1).random((100, 2)) * [24.0, sl.height] - [12.0, 0.0]
    sw = whole.stress(pts)
    assert np.abs(half.stress(pts) - sw).max() <= 1e-11 * np.abs(sw).max()
    # the mirrored field is the solution's: the floor reactions balance the load
    total = 30.0 + sl.gravity * sl.height * sl.width
    assert abs(half.floor_force + total) <= 1e-10 * total
    assert half.info["open_fraction"] == pytest.approx(whole.info["open_fraction"], abs=1e-12)


def test_an_oblique_force_is_solved_on_the_whole_mesh():
    sl = _paper_small()
    s = solve_once(sl, PointForce(30.0, 80.0), 2, 0.3)
    assert not s.info["mirror"]
    total_z = 30.0 * math.sin(math.radians(80.0)) + sl.gravity * sl.height * sl.width
    assert abs(s.floor_force + total_z) <= 1e-10 * total_z


def test_a_coupled_substrate_is_solved_on_the_whole_mesh():
    # a substrate with the couplings C16, C26 is not its own mirror image: the mirrored half
    # (taken before for any vertical force) gave a floor stress 11 % of the peak off the whole mesh's
    base = _paper_small()
    sub = Material.anisotropic(2.0, 1.5, 0.5, 0.6, C16=0.3, C26=0.1)
    sl = Slab(width=base.width, height=base.height, material=base.material, gravity=base.gravity,
              floor=Floor.substrate(sub, 3.0))
    f = PointForce(30.0)
    s = solve_once(sl, f, 2, 0.5)
    whole = solve_once(sl, f, 2, 0.5, one_sided_options={"mirror": False})
    assert not s.info["mirror"]
    x = np.linspace(-11.9, 11.9, 239)
    fw = whole.floor_stress(x)
    assert np.abs(s.floor_stress(x) - fw).max() <= 1e-12 * np.abs(fw).max()
    # the solution is not symmetric (else the mirrored half would have been right)
    assert np.abs(fw - fw[::-1]).max() > 1e-2 * np.abs(fw).max()


def test_the_mirror_switch_is_true_false_or_none():
    sl, f = _paper_small(), PointForce(30.0)
    for bad in ("no", 0, 1.0):
        with pytest.raises(ValueError, match="mirror must be True or False"):
            solve_once(sl, f, 2, 0.3, one_sided_options={"mirror": bad})
