"""micro.hexagonal_packing at sizes where the column's own weight compresses it by more
than the small-displacement bound of a loaded state (tall or soft packings)."""

import warnings

import numpy as np

import micro
from micro.friction import resting_state
from micro.packing import FLOOR


def test_a_tall_or_soft_packing_settles_balanced():
    # kn = 60: the settle from touching contacts moves the top by ~0.6 d (at kn = 6000 the same
    # happens at ~100 rows); it was refused as a "displacement" beyond max_displacement = 0.1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pk = micro.hexagonal_packing(7, 9, kn=60.0, kt=30.0)
    assert pk.meta["settle_motion"] > 0.1
    rest = resting_state(pk)
    assert rest.info["residual"] <= 1e-12
    floor = -pk.wall_normal_forces[pk.wall_side == FLOOR].sum()
    assert abs(floor - pk.weight.sum()) <= 1e-12 * pk.weight.sum()
    assert np.all(pk.normal_forces <= 0.0)
    # and it is loaded like any other packing: balanced, inside the cones
    sol = micro.solve(pk, force=1.0, increments=2)
    assert sol.info["residual"] <= 1e-10 and sol.info["max_cone"] <= 1e-12
