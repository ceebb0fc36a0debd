"""A Winkler floor of dimensionless stiffness: the continuum profile is the same at every
size, and a network's floor springs follow its height."""

import math

import numpy as np
import pytest

import micro
from continuum import Floor, Material, PointForce, Slab, series
from slab import scene as sc
from slab.plan import micro_floor


def test_scaled_winkler_profile_is_the_same_at_every_height():
    """Elasticity has no length scale but the floor's C22/kn: with kn = s C22 / h the
    profile h * sigma_zz(x/h) does not depend on h (two sizes, to the series' round-off)."""
    m = Material.lattice(1.0, 2.0)
    f = PointForce(1.0, 90.0)
    xi = np.linspace(-1.2, 1.2, 25)
    prof = []
    for h in (1.0, 13.0):
        slab = Slab(width=2.6 * h, height=h, material=m, floor=Floor.winkler_scaled(0.7, 0.3))
        assert slab.floor.kn == pytest.approx(0.7 * m.C22 / h) and slab.floor.kt == pytest.approx(0.3 * m.C66 / h)
        prof.append(h * series.floor_stress(slab, f, xi * h))
    np.testing.assert_allclose(prof[0], prof[1], atol=1e-10 * np.abs(prof[0]).max())
    # a fixed kn does change it: the profile at h = 13 on the h = 1 springs differs
    fixed = Slab(width=2.6 * 13, height=13.0, material=m, floor=Floor.winkler(0.7 * m.C22, 0.3 * m.C66))
    assert np.abs(13 * series.floor_stress(fixed, f, xi * 13) - prof[0]).max() > 0.1 * np.abs(prof[0]).max()


def test_network_floor_springs_follow_its_height_and_match_the_slab():
    c = 2 / math.sqrt(3)
    for rows in (9, 33):
        net = micro.triangular_lattice(2 * rows + 1, rows, K1=1.0, K2=2.0)
        h = (rows - 1) * math.sqrt(3) / 2
        fm = micro.boundary.floor_model(("winkler_scaled", 0.7, 0.3), net)
        assert fm.kn == pytest.approx(0.7 * c * 9 * 2.0 / 8 / h)
        assert fm.kt == pytest.approx(0.3 * c * 3 * 2.0 / 8 / h)
        slab = micro.equivalent_slab(net, floor=Floor.winkler_scaled(0.7, 0.3))
        assert slab.floor.kn == pytest.approx(fm.kn) and slab.floor.kt == pytest.approx(fm.kt)
        sol = micro.solve(net, floor=("winkler_scaled", 0.7, 0.3))
        x, fz = sol.floor_forces()
        assert fz.sum() == pytest.approx(-1.0, rel=1e-10)  # the floor springs carry the load


def test_scaled_floor_needs_a_network_and_valid_stiffnesses():
    with pytest.raises(ValueError, match="kn_scaled"):
        Floor.winkler_scaled(0.0)
    with pytest.raises(ValueError, match="kt_scaled"):
        Floor.winkler_scaled(1.0, -1.0)
    with pytest.raises(ValueError, match="needs the network"):
        micro.boundary.floor_model(("winkler_scaled", 1.0, 0.0))


def test_scene_key_scaled_gives_the_scaled_floor_to_network_and_slab():
    s = sc.loads('[scene]\nmodels = ["continuum", "micro"]\noutputs = ["floor_profile"]\n'
                 '[floor]\nkind = "winkler"\nscaled = true\nkn = 1.0\nkt = 0.5\n[micro]\nrows = 9\n')
    assert s.floor.build() == Floor.winkler_scaled(1.0, 0.5)
    net = micro.triangular_lattice(s.micro.columns, s.micro.rows)
    slab = micro.equivalent_slab(net, floor=micro_floor(s))
    fm = micro.boundary.floor_model(micro_floor(s), net)
    assert slab.floor.kn == pytest.approx(fm.kn) and slab.floor.kn == pytest.approx(slab.material.C22 / slab.height)
    with pytest.raises(sc.SceneError, match="floor.scaled"):
        sc.loads('[scene]\nmodels = ["continuum"]\noutputs = ["floor_profile"]\n[slab]\nwidth = 2.0\nheight = 1.0\n'
                 '[floor]\nkind = "rigid"\nscaled = true\n')
