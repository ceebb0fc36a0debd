"""AMG with relaxed near-null candidates beside the rigid-body modes (adaptive
smoothed aggregation, core.linsolve.AmgFactor extra_candidates)."""

import numpy as np
import pytest

import micro
from micro import boundary as bd
from micro.linsolve import rigid_body_modes
from micro.statics import LinearSystem, external_forces

pytest.importorskip("pyamg")
from core.linsolve import AmgFactor


def _system(columns, rows):
    """The AMG matrix (node-blocked, held dofs decoupled) of a disordered paper network."""
    net = micro.triangular_lattice(columns, rows, disorder=0.02, cutoff=1.02, seed=6)
    f, _ = external_forces(net, 1.0, 90.0, 0.0, 0.0, None)
    fixed, owner, spring = bd.constraints(net, bd.floor_model("rigid", net), "roller")
    red = LinearSystem(net, f, fixed, owner, spring, solver="amg").reduce(np.ones(net.n_bonds, bool))
    b = np.zeros(2 * net.n_particles)
    b[red["free_idx"]] = red["rhs"]
    return net, red["K_embedded"], b


def test_a_relaxed_candidate_cuts_cg_iterations_at_the_same_accuracy():
    net, K, b = _system(61, 40)
    B = rigid_body_modes(net.positions - net.positions.mean(axis=0))
    its, xs = [], []
    for extra in (0, 1):
        F = AmgFactor(K.tobsr(blocksize=(2, 2)), near_null=B, rtol=1e-10, blocksize=2, extra_candidates=extra)
        xs.append(F.solve(b))
        its.append(F.iterations[0])
        assert np.linalg.norm(b - K @ xs[-1]) <= 1e-10 * np.linalg.norm(b)
        # the coarse unknowns per aggregate: the three rigid modes and the candidates
        assert F._ml.levels[1].A.blocksize == (3 + extra, 3 + extra)
    # the disordered network's soft local modes, missed by the rigid-body modes, are
    # interpolated: CG needs clearly fewer iterations to the same tolerance
    assert its[1] <= 0.85 * its[0]
    assert np.abs(xs[1] - xs[0]).max() <= 1e-8 * np.abs(xs[0]).max()


def test_extra_candidates_checked():
    net, K, _ = _system(21, 10)
    with pytest.raises(ValueError, match="extra_candidates"):
        AmgFactor(K, near_null=rigid_body_modes(net.positions), blocksize=2, extra_candidates=-1)
