"""Disorder averaging over seeds: ensemble floor profiles and the four-way crossover."""

import numpy as np
import pytest

import compare
import micro


def test_ensemble_profile_balances_the_load_and_matches_the_ensemble_moduli():
    seeds = range(5)
    pts = np.array([[0.0, 3.0], [2.0, 4.0]])
    ens = compare.ensemble.floor_profiles(21, 10, seeds, disorder=0.02, cutoff=1.02, cg_points=pts)
    assert ens.samples.shape == (len(ens.seeds), len(ens.x))
    # every realisation carries the unit load to the floor, so does the mean, to round-off
    np.testing.assert_allclose(ens.samples @ ens.share, -1.0, rtol=1e-9)
    assert ens.mean @ ens.share == pytest.approx(-1.0, rel=1e-9)
    assert np.all(ens.stderr > 0) and ens.cg_mean.shape == (2, 3) and np.all(ens.cg_stderr > 0)
    np.testing.assert_allclose(ens.stderr, ens.samples.std(axis=0, ddof=1) / np.sqrt(len(ens.seeds)))
    # the effective moduli of the same networks (periodic closures), by the other route
    em = micro.ensemble_moduli(ens.seeds, 21, 10, disorder=0.02, cutoff=1.02, layout="symmetric")
    np.testing.assert_allclose(ens.info["moduli_mean"], em.mean.matrix, rtol=1e-12)


def test_perfect_lattice_crossover_is_the_crossover_study_four_times():
    """Without disorder all four measures are the crossover study's err_floor and the
    effective moduli are the lattice's: an independent route to the same numbers."""
    res = compare.ensemble.disorder_crossover([6, 10], [0, 1], disorder=0.0, cutoff=None)
    ref = compare.crossover.run(rows=[6, 10], bulk=False, progress=False)
    for t, r in zip(res["table"], ref.table):
        for m in compare.ensemble.MEASURES:
            assert t[m] == pytest.approx(r["err_floor"], rel=1e-9)
        assert t["noise"] == 0.0 and t["systematic_effective"] == pytest.approx(t["mean_effective"])


def test_bad_ensembles_are_refused():
    with pytest.raises(ValueError, match="seeds"):
        compare.ensemble.floor_profiles(21, 10, [3])
    with pytest.raises(ValueError, match="seeds"):
        compare.ensemble.disorder_crossover([8], "ab")
    with pytest.raises(ValueError, match="rows"):
        compare.ensemble.disorder_crossover([3], [0, 1])


def test_a_loaded_particle_on_two_nearly_collinear_bonds_is_left_out_of_the_means():
    """Seed 616 at 8 rows: the loaded particle hangs on its two horizontal bonds, 0.3 degrees
    from collinear, so they carry ~F / (2 theta) (bond forces ~ 100 F; the perfect lattice's
    are below F).  Such realisations make the mean over realisations diverge; the means
    leave them out (n_outliers), the medians keep them."""
    net = micro.triangular_lattice(13, 8, disorder=0.02, cutoff=1.02, seed=616)
    at = net.bonds[(net.bonds == net.load_particle).any(axis=1)]
    d = net.positions[at[:, 1]] - net.positions[at[:, 0]]
    assert len(at) == 2 and abs(abs(d[0] @ d[1]) / np.prod(np.linalg.norm(d, axis=1)) - 1) < 1e-4
    res = compare.ensemble.disorder_crossover([8], [3, 4, 616])
    t = res["table"][0]
    assert t["n_outliers"] == 1 and t["n_seeds"] == 2 and t["max_bond_force"] > 50
    kept = compare.ensemble.disorder_crossover([8], [3, 4])["table"][0]
    for m in ("single_effective", "mean_effective", "fluctuation", "cg_single_lattice"):
        assert t[m] == pytest.approx(kept[m], rel=1e-9)
