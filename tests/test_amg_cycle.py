"""The compiled V-cycle of AmgFactor (core.vcycle) against pyamg's own cycle.

The case: the paper's diluted network (disorder 0.02, cutoff 1.02), 61 x 40, seed 17, rigid
floor, roller walls, a unit force on the top (as tests/test_amg_soft_modes.py: three
near-mechanisms deflated; a hierarchy of two levels), and a perfect 121 x 80 lattice (three
levels: the cycle's recursion).
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import micro
from micro import boundary as bd
from micro.linsolve import rigid_body_modes
from micro.statics import LinearSystem, external_forces

pytest.importorskip("pyamg")
pytest.importorskip("numba")
from core import vcycle
from core.linsolve import AmgFactor


def _system(columns=61, rows=40, seed=17, disorder=0.02, cutoff=1.02):
    net = micro.triangular_lattice(columns, rows, disorder=disorder, cutoff=cutoff, seed=seed)
    f, _ = external_forces(net, 1.0, 90.0, 0.0, 0.0, None)
    fixed, owner, spring = bd.constraints(net, bd.floor_model("rigid", net), "roller")
    red = LinearSystem(net, f, fixed, owner, spring, solver="amg").reduce(np.ones(net.n_bonds, bool))
    b = np.zeros(2 * net.n_particles)
    b[red["free_idx"]] = red["rhs"]
    B = rigid_body_modes(net.positions - net.positions.mean(axis=0))
    return red["K_embedded"].tobsr(blocksize=(2, 2)), b, B


class _PyamgCycle(AmgFactor):
    CYCLE = "pyamg"


@pytest.mark.parametrize("kind", ["disordered", "perfect"])
def test_the_compiled_cycle_is_pyamgs_to_round_off(kind):
    K, b, B = _system() if kind == "disordered" else _system(121, 80, disorder=0.0, cutoff=None, seed=None)
    F = AmgFactor(K.copy(), near_null=B, blocksize=2, deflate=False)
    assert F.cycle == "compiled" and len(F._ml.levels) == (2 if kind == "disordered" else 3)
    V, M = F._M, F._ml.aspreconditioner(cycle="V")
    rng = np.random.default_rng(3)
    for r in [b, *rng.standard_normal((3, K.shape[0]))]:
        y, ref = V @ r, M @ r
        assert np.linalg.norm(y - ref) <= 1e-13 * np.linalg.norm(ref)
    # symmetric, as CG needs (pyamg's cycle is, to round-off): u.(V v) = v.(V u)
    u, v = rng.standard_normal((2, K.shape[0]))
    assert abs(u @ (V @ v) - v @ (V @ u)) <= 1e-12 * np.linalg.norm(u) * np.linalg.norm(V @ v)


def test_the_compiled_products_are_scipys_to_round_off():
    K, _, B = _system()
    F = AmgFactor(K.copy(), near_null=B, blocksize=2)
    rng = np.random.default_rng(5)
    lv = F._ml.levels[0]
    for M in (K, lv.P, lv.R, F._ml.levels[1].A):  # block shapes 2x2, 2x3, 3x2, 3x3
        op = vcycle.BsrOperator(M)
        x, y = rng.standard_normal(M.shape[1]), rng.standard_normal(M.shape[0])
        ref = M @ x
        assert np.linalg.norm(op @ x - ref) <= 1e-14 * np.linalg.norm(ref)
        acc = y.copy()
        op.matvec(x, out=acc, accumulate=True)
        assert np.linalg.norm(acc - (y + ref)) <= 1e-14 * np.linalg.norm(y + ref)


def test_cg_takes_no_more_iterations_on_the_compiled_cycle_and_meets_the_reference():
    # a cycle that were not pyamg's (an error in a sweep, a transposed transfer, a lost
    # round-off remainder) would cost iterations on this case with its near-mechanisms.  The
    # two cycles differ by round-off only, which CG's recursion amplifies to some percent of
    # the residual after 20-45 iterations (measured 3 - 10 %): where a residual lies that close
    # to rtol the counts may differ by one
    K, b, B = _system()
    x_ref = spla.spsolve(sp.csc_matrix(K), b)
    for deflate in (False, True):
        new = AmgFactor(K.copy(), near_null=B, blocksize=2, deflate=deflate)
        old = _PyamgCycle(K.copy(), near_null=B, blocksize=2, deflate=deflate)
        assert (new.cycle, old.cycle) == ("compiled", "pyamg")
        for F in (new, old):
            x = F.solve(b)
            assert np.linalg.norm(b - K @ x) <= 1e-10 * np.linalg.norm(b)
            assert np.abs(x - x_ref).max() <= 1e-8 * np.abs(x_ref).max()
        assert new.iterations[0] <= old.iterations[0] + 1


def test_hierarchies_without_node_blocks_keep_pyamgs_cycle():
    K, b, _ = _system()
    F = AmgFactor(sp.csr_matrix(K), rtol=1e-10)  # scalar aggregation: 1 x 1 blocks
    assert F.cycle == "pyamg"
    x = F.solve(b)
    assert np.linalg.norm(b - K @ x) <= 1e-10 * np.linalg.norm(b)
    with pytest.raises(ValueError, match="compiled V-cycle"):
        vcycle.VCycle(F._ml)


def _exact_radius(M):
    """Largest eigenvalue of ``M = D^-1 A`` (real, non-negative: similar to a symmetric
    positive semi-definite matrix), by ARPACK to machine precision: the reference."""
    return float(abs(spla.eigs(sp.csr_matrix(M), k=1, which="LM", tol=0, return_eigenvectors=False)[0]))


def test_the_lanczos_spectral_radius_meets_the_exact_one_from_below():
    K, _, _ = _system()
    from pyamg.util.utils import get_diagonal

    dinv = get_diagonal(K, inv=True)
    exact = _exact_radius(sp.diags(dinv) @ K)
    rho = vcycle.spectral_radius(K, dinv)
    assert exact * (1 - 1e-3) <= rho <= exact * (1 + 1e-12)
    assert vcycle.spectral_radius(K, dinv) == rho  # seeded: the same value every time


def test_the_set_up_is_pyamgs_given_the_same_spectral_radius(monkeypatch):
    # pyamg estimates rho(D^-1 A) by Arnoldi from numpy's global random state; with both given
    # the exact radius every level (A, P, R, near-null space) must agree to round-off
    import pyamg
    from pyamg.aggregation import smooth

    K, _, B = _system(121, 80, disorder=0.0, cutoff=None, seed=None)
    monkeypatch.setattr(smooth, "approximate_spectral_radius", _exact_radius)
    monkeypatch.setattr(vcycle, "spectral_radius", lambda A, dinv: _exact_radius(sp.diags(dinv) @ A))
    opts = {"max_levels": AmgFactor.MAX_LEVELS, "max_coarse": AmgFactor.MAX_COARSE,
            "presmoother": AmgFactor.PRESMOOTHER, "postsmoother": AmgFactor.POSTSMOOTHER}
    ours = vcycle.smoothed_aggregation(K.copy(), B, **opts)
    ref = pyamg.smoothed_aggregation_solver(K.copy(), B=B, symmetry="symmetric", strength=AmgFactor.STRENGTH,
                                            improve_candidates=None, coarse_solver="splu", **opts)
    assert len(ours.levels) == len(ref.levels) == 3
    for a, b in zip(ours.levels, ref.levels):
        assert np.abs(a.B - b.B).max() <= 1e-13 * np.abs(b.B).max()
        for name in ("A", "P", "R"):
            if hasattr(b, name):
                x, y = getattr(a, name), getattr(b, name)
                assert x.shape == y.shape and abs(x - y).max() <= 1e-12 * abs(y).max()


def test_the_default_set_up_is_deterministic_and_costs_no_iterations():
    K, b, B = _system()
    first, second = (AmgFactor(K.copy(), near_null=B, blocksize=2) for _ in range(2))
    for a, c in zip(first._ml.levels, second._ml.levels):
        assert (a.A != c.A).nnz == 0
    pyamgs = type("PyamgSetUp", (AmgFactor,), {"SETUP": "pyamg"})(K.copy(), near_null=B, blocksize=2)
    x, _ = first.solve(b), pyamgs.solve(b)
    assert np.linalg.norm(b - K @ x) <= 1e-10 * np.linalg.norm(b)
    assert first.iterations[0] <= pyamgs.iterations[0] + 1


@pytest.mark.parametrize("level", [0, 1])
def test_the_lower_triangle_sweeps_are_the_block_gauss_seidel_sweeps(level):
    # the sweeps read the lower block triangle only (the upper blocks are the transposes of
    # the lower ones): against the sweeps solved as block-triangular systems with the whole
    # level matrix, 2 x 2 (level 0) and 3 x 3 blocks (level 1), of a diluted network with
    # three levels
    K, _, B = _system(121, 80)
    F = AmgFactor(K.copy(), near_null=B, blocksize=2, deflate=False)
    L = vcycle.VCycle(F._ml)._levels[level]
    A = sp.csr_matrix(F._ml.levels[level].A)
    bs = F._ml.levels[level].A.blocksize[0]
    blk = np.arange(A.shape[0]) // bs
    coo = A.tocoo()
    lower = sp.csr_matrix((coo.data * (blk[coo.row] >= blk[coo.col]), (coo.row, coo.col)), shape=A.shape)
    upper = sp.csr_matrix((coo.data * (blk[coo.row] <= blk[coo.col]), (coo.row, coo.col)), shape=A.shape)
    strict = sp.csr_matrix((coo.data * (blk[coo.row] > blk[coo.col]), (coo.row, coo.col)), shape=A.shape)
    rng = np.random.default_rng(11)
    b, x0 = rng.standard_normal((2, A.shape[0]))
    x, r = np.zeros(L.n), np.empty(L.n)
    L.forward(*L.args, L.dinv, b, x, r)  # from x = 0: x = (D + L)^-1 b, r = b - A x
    ref = spla.spsolve(sp.csc_matrix(lower), b)
    assert np.linalg.norm(x - ref) <= 1e-12 * np.linalg.norm(ref)
    assert np.linalg.norm(r - (b - A @ x)) <= 1e-12 * np.linalg.norm(b)
    x = x0.copy()  # backward from x0: x = (D + U)^-1 (b - L_strict x0)
    L.backward(*L.args, L.dinv, b, x, np.full(L.n, np.nan))  # the work space is overwritten
    ref = spla.spsolve(sp.csc_matrix(upper), b - strict @ x0)
    assert np.linalg.norm(x - ref) <= 1e-12 * np.linalg.norm(ref)
