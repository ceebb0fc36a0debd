"""The crossover-matrix example (quick mode): every anisotropy and floor approaches the
continuum as the lattice grows, and the strong forces carry most but not all of the load."""

import os
import runpy

import numpy as np

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "crossover_matrix.py")


def test_crossover_matrix_example(tmp_path):
    main = runpy.run_path(EXAMPLE)["main"]
    results, fractions = main(str(tmp_path), quick=True)
    assert len(results) == 6
    for (K1, floor), res in results.items():
        err = res.column("err_floor")
        # past the smallest (micro-dominated) sizes the distance falls with size; the
        # strongly anisotropic lattice is non-monotonic at a few rows (the seed's crossover)
        assert err[-1] < err[-2] < err[0], (K1, floor, err)
        assert -1.5 < res.fit["err_floor"]["exponent"] < -0.6, (K1, floor)
    for name in ("matrix.txt", "matrix.png", "matrix.pdf", "force_fraction.png", "force_fraction.pdf"):
        assert (tmp_path / name).exists()
    for ff in fractions:
        # all forces together carry the whole vertical load through every slice (balance)...
        np.testing.assert_allclose(ff.total, 1.0, atol=1e-10)
        # ...the forces above the mean only a part of it
        assert 0.5 < np.mean(ff.strong) < 1.0
