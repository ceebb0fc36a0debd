"""Frictional against frictionless disks at 90 degrees (the paper's section on friction).

The paper says the experiments' response at 90 degrees is described by frictionless linear
springs because "the frictional forces are small enough".  On a packing whose resting state
carries no tangential force the two models share that resting state exactly, so what
separates their load responses is the sticking tangential springs alone: the difference
vanishes with ``kt``, at first order.  At the paper's ``kt = kn / 2`` it is not small.
"""

import dataclasses

import numpy as np
import pytest

import micro

F = 0.05  # mean weights: the small-load limit (the resting forces are about 1 to 5)


@pytest.fixture(scope="module")
def pk():
    p = micro.hexagonal_packing(11, 7, symmetric=True, seed=1)
    assert np.abs(p.tangential_forces).max() == 0.0  # settled frictionless: no tangential rest force
    return p


def _response(p, **kw):
    loaded = micro.solve(p, force=F, angle=90.0, **kw)
    rest = micro.solve(p, force=0.0, angle=90.0, **kw)
    return micro.load_response(loaded, rest)


def test_frictional_and_frictionless_rests_coincide(pk):
    a = micro.solve(pk, force=0.0)
    b = micro.solve(pk, force=0.0, friction=0.0, wall_friction=0.0)
    weight = float(np.sum(pk.weight))
    np.testing.assert_allclose(a.contact_normal_forces, b.contact_normal_forces, rtol=0, atol=1e-12 * weight)
    np.testing.assert_allclose(a.floor_forces()[1], b.floor_forces()[1], rtol=0, atol=1e-12 * weight)
    assert np.abs(a.contact_tangential_forces).max() <= 1e-12 * weight


def test_the_response_difference_is_the_tangential_springs_and_vanishes_with_kt(pk):
    """Relative L2 distance of the floor-force responses, frictional (kt) against frictionless:
    first order in kt (the ratio of successive distances tends to 4 as kt is quartered)."""
    ref = np.asarray(_response(pk, friction=0.0, wall_friction=0.0).floor_forces()[1])
    # the response takes the force alone to the floor and walls: no weight in it
    assert -ref.sum() == pytest.approx(F, rel=0.05)
    d = []
    for kt in (pk.kt, pk.kt / 16, pk.kt / 64):
        fz = np.asarray(_response(dataclasses.replace(pk, kt=kt)).floor_forces()[1])
        d.append(np.linalg.norm(fz - ref) / np.linalg.norm(ref))
    assert d[0] > 0.05  # kt = kn / 2 (the paper's): not close
    assert 3.3 < d[1] / d[2] < 4.4
