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


def _response(rows, one_sided, load_width):
    """The floor response of the paper's case scaled to ``rows`` (floor force with the load less
    that of the weight alone, per particle; the weight only with one-sided springs, where it
    holds the network), the force on one particle (``load_width`` 0) or spread."""
    import micro

    h = (rows - 1) * ROW
    net = micro.triangular_lattice(round(3.185 * h) + 1, rows)
    F, g = 150.0 * (h / (29 * ROW)) ** 2, 1.0 if one_sided else 0.0
    loaded = micro.solve(net, force=F, gravity=g, one_sided=one_sided, load_width=load_width).floor_forces()[1]
    rest = micro.solve(net, force=0.0, gravity=g, one_sided=one_sided).floor_forces()[1] if one_sided else 0.0
    return net, F, -(loaded - rest)


def test_a_one_sided_floor_remembers_the_load_width_at_every_depth():
    # spreading the force over 5 d changes a harmonic lattice's floor response by O((w/h)^2),
    # which falls 4x per doubling of the size (measured 0.088, 0.021 at 8, 16 rows); the
    # one-sided lattice's open wedge carries the load's shape down undamped: 0.31, 0.29
    change = {}
    for one_sided in (False, True):
        for rows in (8, 16):
            r1, r5 = _response(rows, one_sided, 0.0)[2], _response(rows, one_sided, 5.0)[2]
            change[one_sided, rows] = np.linalg.norm(r1 - r5) / np.linalg.norm(r5)
    assert change[False, 8] / change[False, 16] > 3.0
    assert change[True, 8] > 0.25 and change[True, 16] > 0.25
    assert change[True, 16] > 0.8 * change[True, 8]


def test_a_load_spread_alike_on_both_sides_brings_network_and_continuum_closer():
    # 16 rows, the continuum at resolution 1: the network's force on one particle against the
    # continuum's load over d (the default) is 0.036 apart (L2 of the floor response without the
    # two particles nearest each wall), the same force spread over 5 d on both sides 0.023
    import micro
    from continuum import PointForce
    from continuum.single import solve_once

    dist = {}
    for w, cw in ((0.0, 1.0), (5.0, 5.0)):
        net, F, r = _response(16, True, w)
        x = micro.solve(net, force=0.0, gravity=1.0, one_sided=True).floor_forces()[0]
        sl = micro.equivalent_slab(net, one_sided=True, gravity=1.0)
        c = solve_once(sl, PointForce(F), 2, 1.0, one_sided_options={"load_width": cw})
        share = micro.equivalent.floor_share(net, x)
        inner = np.abs(x) <= sl.width / 2 - 1.25
        rn = r[inner] / share[inner]
        rc = -c.floor_stress(x[inner]) - sl.gravity * sl.height
        dist[w] = np.linalg.norm(rn - rc) / np.linalg.norm(rc)
    assert dist[5.0] < 0.8 * dist[0.0]


def test_load_fraction_scales_the_width_with_each_size_and_is_checked():
    r = crossover.run(rows=(8,), aspect=3.185, continuum="fe", one_sided=True, weight=WEIGHT, bulk=False,
                      progress=False, load_fraction=0.25)
    assert r.params["load_fraction"] == 0.25
    # the same as the width 0.25 h given directly (8 rows: h = 7 sqrt(3)/2)
    same = crossover.run(rows=(8,), aspect=3.185, continuum="fe", one_sided=True, weight=WEIGHT, bulk=False,
                         progress=False, load_width=0.25 * 7 * ROW)
    assert r.table[0]["err_floor"] == pytest.approx(same.table[0]["err_floor"], rel=1e-12)
    plain = crossover.run(rows=(8,), aspect=3.185, continuum="fe", one_sided=True, weight=WEIGHT, bulk=False,
                          progress=False)
    assert abs(r.table[0]["err_floor"] - plain.table[0]["err_floor"]) > 1e-4
    # the written table's header and the figures' titles say which study it is (they did not say
    # one-sided, the weight or the load: the three runs above had one header)
    from compare.crossover import _title
    heads = [x.summary().splitlines()[0] for x in (r, same, plain)]
    assert f"one_sided=True weight={WEIGHT:g}" in heads[2] and "load_" not in heads[2]
    assert "load_fraction=0.25 " in heads[0] and heads[1].endswith(f"load_width={0.25 * 7 * ROW:g}")
    assert _title(r).endswith("load over 0.25 h") and f"weight g h^2/F={WEIGHT:g}" in _title(r)
    from compare.crossover import load_text
    assert load_text({"one_sided": True, "weight": 1.0, "load_width": 0.0}).endswith("point force on both sides")
    for bad in (0.0, 1.5, "0.1"):
        with pytest.raises(ValueError, match="load_fraction"):
            crossover.run(rows=(8,), continuum="fe", one_sided=True, weight=WEIGHT, load_fraction=bad,
                          progress=False)
    with pytest.raises(ValueError, match="not both"):
        crossover.run(rows=(8,), continuum="fe", one_sided=True, weight=WEIGHT, load_width=3.0, load_fraction=0.1,
                      progress=False)
    with pytest.raises(ValueError, match="load_fraction=0.1 needs one_sided=True"):
        crossover.run(rows=(8,), continuum="fe", load_fraction=0.1, progress=False)


def test_a_spread_load_is_refused_where_it_has_no_counterpart():
    # the series (and a linear slab) take the point force: a width there compared the network's
    # spread load with the continuum's point force, silently
    lattice = pipeline.MicroPlan(columns=21, rows=12)
    for method in ("series", "fe"):
        with pytest.raises(ValueError, match="load width=3: a spread load has a continuum counterpart only"):
            pipeline.Pairing(micro=lattice, continuum=pipeline.ContinuumPlan(method),
                             load=pipeline.LoadPlan("point", 1.0, 90.0, width=3.0))
    # without a continuum, or with the point force (0), it is the network's own load
    pipeline.Pairing(micro=lattice, load=pipeline.LoadPlan("point", 1.0, 90.0, width=3.0))
    pipeline.Pairing(micro=lattice, continuum=pipeline.ContinuumPlan("series"),
                     load=pipeline.LoadPlan("point", 1.0, 90.0, width=0.0))
    # a width needs a point force to spread, and is 0 or at least 1e-6 as micro.solve's
    with pytest.raises(ValueError, match="load kind 'rest' has none"):
        pipeline.LoadPlan("rest", width=3.0)
    with pytest.raises(ValueError, match="at least 1e-6"):
        pipeline.LoadPlan("point", width=1e-9)
    with pytest.raises(ValueError, match="at least 1e-6"):
        crossover.run(rows=(8,), continuum="fe", one_sided=True, weight=WEIGHT, load_width=1e-9, progress=False)
    assert str(pipeline.LoadPlan("point", width=-0.0).width) == "0.0"


def test_a_load_fraction_too_wide_for_the_slab_says_so():
    # the width is load_fraction * h, not given by the user: the refusal names load_fraction
    with pytest.raises(ValueError, match=r"load_fraction=1 spreads the load over load_fraction \* h = 6.06218 d at 8 rows, which does not fit"):
        crossover.run(rows=(8,), aspect=0.8, continuum="fe", one_sided=True, weight=WEIGHT, load_fraction=1.0,
                      bulk=False, progress=False)
