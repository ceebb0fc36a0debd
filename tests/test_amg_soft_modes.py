"""AMG deflated by the local near-mechanisms of a disordered network (core.linsolve.soft_modes).

The case: the paper's diluted network (disorder 0.02, cutoff 1.02), 61 x 40, seed 17, rigid
floor, roller walls, a unit force on the top.  Three clusters of two or three particles on
nearly aligned bonds each leave one eigenvalue of the AMG-preconditioned stiffness far below
the rest (isolated near 1e-4 .. 1e-3), which costs CG about 20 extra iterations.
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
from core.linsolve import AmgFactor, cg_ritz_values, soft_modes


def _system(columns=61, rows=40, seed=17):
    net = micro.triangular_lattice(columns, rows, disorder=0.02, cutoff=1.02, seed=seed)
    f, _ = external_forces(net, 1.0, 90.0, 0.0, 0.0, None)
    fixed, owner, spring = bd.constraints(net, bd.floor_model("rigid", net), "roller")
    red = LinearSystem(net, f, fixed, owner, spring, solver="amg").reduce(np.ones(net.n_bonds, bool))
    b = np.zeros(2 * net.n_particles)
    b[red["free_idx"]] = red["rhs"]
    return net, red["K_embedded"].tobsr(blocksize=(2, 2)), b


def test_deflating_the_soft_modes_removes_their_eigenvalues_and_their_iterations():
    net, K, b = _system()
    W, energies = soft_modes(K)
    # three clusters, each a handful of weakly bonded particles (not a single one: those the
    # node-block smoother solves), every energy below the threshold
    assert W.shape == (K.shape[0], 3) and np.all((energies > 0) & (energies < 1e-2))
    nodes = [np.unique(W[:, j].nonzero()[0] // 2) for j in range(3)]
    assert all(2 <= len(c) <= 8 for c in nodes) and len(np.unique(np.concatenate(nodes))) == sum(map(len, nodes))
    assert np.allclose((W.T @ K @ W).toarray(), np.diag(np.diag((W.T @ K @ W).toarray())), atol=1e-14)
    x_ref = spla.spsolve(sp.csc_matrix(K), b)
    B = rigid_body_modes(net.positions - net.positions.mean(axis=0))
    plain = AmgFactor(K.copy(), near_null=B, blocksize=2, deflate=False)
    deflated = AmgFactor(K.copy(), near_null=B, blocksize=2)  # the default
    assert plain.n_soft_modes == 0 and deflated.n_soft_modes == 3
    low = {}
    for name, F in (("plain", plain), ("deflated", deflated)):
        x = F.solve(b)
        assert np.linalg.norm(b - K @ x) <= 1e-10 * np.linalg.norm(b)
        assert np.abs(x - x_ref).max() <= 1e-8 * np.abs(x_ref).max()
        low[name] = cg_ritz_values(K, F.preconditioner, b)[0]
    # the plain V-cycle leaves an isolated eigenvalue near 1e-4; deflated, the lowest is the
    # bulk's (about 0.1, as on networks without near-mechanisms)
    assert low["plain"] < 1e-3 and low["deflated"] > 5e-2
    assert plain.iterations[0] >= 40 and deflated.iterations[0] <= 30


def test_ritz_values_from_cg_reach_the_extreme_eigenvalues():
    # an independent spectrum: a diagonal matrix with one isolated small eigenvalue, and a
    # Jacobi-like preconditioner that leaves it isolated
    rng = np.random.default_rng(4)
    lam = np.concatenate([[1e-4], rng.uniform(0.5, 2.0, 300)])
    K, M = sp.diags(lam), sp.diags(1.0 / (1.0 + 0.1 * rng.random(301)))
    ritz = cg_ritz_values(K, M, rng.standard_normal(301), tol=1e-12)
    exact = np.sort(np.linalg.eigvals((M @ K).toarray()).real)
    # the isolated eigenvalue to round-off; the edge of the dense bulk only as far as CG's
    # convergence resolves it (measured 1.7e-6)
    assert abs(ritz[0] - exact[0]) <= 1e-8 * exact[0] and abs(ritz[-1] - exact[-1]) <= 1e-4 * exact[-1]
    assert exact[0] * (1 - 1e-10) <= ritz.min() and ritz.max() <= exact[-1] * (1 + 1e-10)  # they interlace


def test_a_perfect_lattice_has_no_soft_modes():
    net = micro.triangular_lattice(41, 30)
    f, _ = external_forces(net, 1.0, 90.0, 0.0, 0.0, None)
    fixed, owner, spring = bd.constraints(net, bd.floor_model("rigid", net), "roller")
    red = LinearSystem(net, f, fixed, owner, spring, solver="amg").reduce(np.ones(net.n_bonds, bool))
    W, energies = soft_modes(red["K_embedded"])
    assert W.shape[1] == 0 and len(energies) == 0


def test_soft_mode_parameters_checked():
    _, K, _ = _system(21, 10, seed=1)
    with pytest.raises(ValueError, match="threshold"):
        soft_modes(K, threshold=0.0)
    with pytest.raises(ValueError, match="blocksize"):
        soft_modes(K, blocksize=1)
    with pytest.raises(ValueError, match="deflate=True needs a node-blocked matrix"):
        AmgFactor(K.tocsr(), blocksize=1, deflate=True)


def test_the_hierarchy_is_capped_at_four_levels_and_the_cap_saves_iterations():
    """Each V-cycle level beyond the third costs CG iterations whatever the size: a perfect
    lattice coarsened down to a few unknowns has 5 levels uncapped."""
    net = micro.triangular_lattice(241, 160)
    f, _ = external_forces(net, 1.0, 90.0, 0.0, 0.0, None)
    fixed, owner, spring = bd.constraints(net, bd.floor_model("rigid", net), "roller")
    red = LinearSystem(net, f, fixed, owner, spring, solver="amg").reduce(np.ones(net.n_bonds, bool))
    K = red["K_embedded"].tobsr(blocksize=(2, 2))
    b = np.zeros(2 * net.n_particles)
    b[red["free_idx"]] = red["rhs"]
    B = rigid_body_modes(net.positions - net.positions.mean(axis=0))
    its = {}
    for levels in (AmgFactor.MAX_LEVELS, 10):
        F = type("Deep", (AmgFactor,), {"MAX_COARSE": 10, "MAX_LEVELS": levels})(K.copy(), near_null=B, blocksize=2)
        x = F.solve(b)
        assert np.linalg.norm(b - K @ x) <= 1e-10 * np.linalg.norm(b)
        its[len(F._ml.levels)] = F.iterations[0]
    assert AmgFactor.MAX_LEVELS == 4 and set(its) == {4, 5} and its[4] < its[5]
