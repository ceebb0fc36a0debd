"""One-sided crossovers with the load spread on both sides (compare.pipeline.LoadPlan width,
compare.crossover.run(load_width=...)): the width reaches the network and the continuum, the
network holds the whole load, and bad widths are refused before any solve."""

import math

import numpy as np
import pytest

from compare import crossover, pipeline

ROW = math.sqrt(3.0) / 2
#: g h^2 / F of the paper's case (30 rows x 81, 150 particle weights)
WEIGHT = (1.0 / ROW) * (29 * ROW) ** 2 / 150.0


def test_the_width_reaches_both_sides_and_the_network_holds_the_load():
    rows = 8
    g = WEIGHT / ((rows - 1) * ROW) ** 2
    p = pipeline.size_pairing(rows, aspect=3.185, continuum="fe", one_sided=True, gravity=g, load_width=3.0,
                              bulk=False)
    out = pipeline.run(p)
    assert out.sol.info["load_width"] == 3.0
    assert out.continuum.info["load"] == {"width": 3.0, "profile": "uniform", "unit": out.continuum.info["load"]["unit"]}
    # three top particles carry the unit force, a third each; the floor holds it and the weight
    ext = out.sol.external_forces[:, 1] + pipeline.gravity_per_particle(g)
    assert np.sort(ext[ext != 0]) == pytest.approx([-1 / 3] * 3, abs=1e-15)
    _, fz = out.sol.floor_forces()
    total = 1.0 + pipeline.network_weight(p, out.network)
    assert fz.sum() == pytest.approx(-total, rel=1e-12)
    # without a width: the network's force on one particle, the continuum's own default (one d)
    plain = pipeline.run(pipeline.size_pairing(rows, aspect=3.185, continuum="fe", one_sided=True, gravity=g,
                                               bulk=False))
    assert plain.sol.info["load_width"] == 0.0 and plain.continuum.info["load"]["width"] == 1.0


@pytest.mark.parametrize("bad", [-1.0, "3", True, float("inf")])
def test_bad_load_widths_are_refused(bad):
    with pytest.raises(ValueError, match="load width"):
        pipeline.LoadPlan("point", 1.0, 90.0, gravity=1.0, width=bad)
    with pytest.raises(ValueError, match="load_width"):
        crossover.run(rows=(8,), continuum="fe", one_sided=True, weight=WEIGHT, load_width=bad, progress=False)


def test_a_spread_load_needs_one_sided_springs_and_a_lattice():
    with pytest.raises(ValueError, match="load_width=3 needs one_sided=True"):
        crossover.run(rows=(8,), continuum="fe", load_width=3.0, progress=False)
    with pytest.raises(ValueError, match="lattice network"):
        pipeline.Pairing(micro=pipeline.PackingPlan(), load=pipeline.LoadPlan("point", 1.0, 90.0, width=3.0))
