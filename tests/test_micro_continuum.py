"""Micro floor forces approach the continuum Green's function of Material.lattice(K1, K2)
as the lattice grows, with the documented mapping micro.equivalent_slab."""

import math

import numpy as np
import pytest

import micro
from compare import measures
from continuum import Floor, Material, PointForce, series
from micro.equivalent import floor_share


def floor_error(R, K1, K2, floor="rigid"):
    """The floor distance err_floor (compare.measures) of ``R`` rows at L/h = 2."""
    net = micro.slab_lattice(R, aspect=2.0, K1=K1, K2=K2)
    sol = micro.solve(net, floor=floor)
    slab = micro.equivalent_slab(net, floor=floor)
    d = measures.floor_distance(sol, series.solve(slab, PointForce(1.0, 90.0)), slab)
    return slab.height, d.value


@pytest.mark.parametrize("K1, K2, floor", [
    (1.0, 1.0, "rigid"),            # isotropic
    (1.0, 4.0, "rigid"),            # anisotropic, soft horizontally
    (4.0, 1.0, "rigid"),            # anisotropic, stiff horizontally
    (1.0, 1.0, "frictionless"),
    (1.0, 1.0, ("winkler", 0.5, 0.5)),
    (1.0, 4.0, ("winkler", 0.5, 0.1)),
    (1.0, 1.0, ("winkler_scaled", 1.0, 0.5)),   # the floor's springs follow the height
])
def test_floor_forces_converge_to_continuum_as_one_over_h(K1, K2, floor):
    hs, errs = zip(*(floor_error(R, K1, K2, floor) for R in (9, 17, 33)))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    # relative error ~ 1/h: the fitted log-log slope is close to -1 and errors fall monotonically
    assert -1.3 < slope < -0.7, (hs, errs, slope)
    assert errs[0] > errs[1] > errs[2]
    assert errs[-1] < 0.03


def test_equivalent_slab_mapping():
    net = micro.triangular_lattice(21, 9, K1=0.5, K2=2.0)
    slab = micro.equivalent_slab(net)
    assert slab.height == pytest.approx(8 * math.sqrt(3) / 2)
    assert slab.width == pytest.approx(20.0)
    assert slab.material == Material.lattice(0.5, 2.0)
    assert slab.floor == Floor.rigid() and slab.walls == "roller"
    w = micro.equivalent_slab(net, floor=("winkler", 3.0, 2.0), walls="clamped")
    assert w.floor == Floor.winkler(3.0, 2.0) and w.walls == "clamped"
    assert micro.equivalent_slab(net, floor=Floor.frictionless()).floor == Floor.frictionless()
    # floor shares tile the continuum width exactly
    x, _ = micro.solve(net).floor_forces()
    share = floor_share(net, x)
    assert share.sum() == pytest.approx(slab.width)
    assert share[0] == share[-1] == 0.5 and np.all(share[1:-1] == 1.0)


@pytest.mark.parametrize("net", [
    micro.triangular_lattice(13, 8), micro.triangular_lattice(12, 7, layout="staggered"),
    micro.triangular_lattice(111, 64), micro.triangular_lattice(27, 16, disorder=0.02, cutoff=1.02, seed=3),
    micro.hexagonal_packing(9, 5), micro.hexagonal_packing(14, 6, polydispersity=0.05, seed=2),
], ids=["8 rows", "staggered", "64 rows", "disordered", "packing", "polydisperse packing"])
def test_equivalent_slab_carries_the_networks_whole_weight(net):
    """Body force x slab area = the network's total weight, which is what its floor
    carries: the continuum floor under gravity alone balances the network's floor forces."""
    w = 0.7
    slab = micro.equivalent_slab(net, gravity=w)
    assert slab.gravity * slab.width * slab.height == pytest.approx(micro.total_weight(net, w), rel=1e-12)
    if isinstance(net, micro.Network):
        assert micro.total_weight(net, w) == pytest.approx(w * net.n_particles, rel=1e-15)
        fz = micro.solve(net, force=1.0, gravity=w).floor_forces()[1]
        assert fz.sum() == pytest.approx(-(1.0 + w * net.n_particles), rel=1e-12)
    # the series' floor reaction is the same total
    assert series.solve(slab, PointForce(1.0, 90.0)).floor_force == pytest.approx(
        -(1.0 + micro.total_weight(net, w)), rel=1e-12)


def test_equivalent_slab_with_effective_moduli_of_networks_and_packings():
    net = micro.triangular_lattice(27, 16, disorder=0.02, cutoff=1.02, seed=3)
    eff = micro.effective_moduli(net)
    assert micro.equivalent_slab(net, moduli="effective").material == eff
    assert micro.equivalent_slab(net, moduli="effective_orthotropic").material == eff.orthotropic_part()
    pk = micro.hexagonal_packing(9, 5, friction=0.0, wall_friction=0.0)
    assert micro.equivalent_slab(pk, moduli="effective").material == micro.effective_moduli(pk)
    fr = micro.hexagonal_packing(9, 5)  # a frictional packing: its rotations relax
    assert micro.equivalent_slab(fr, moduli="effective").material == micro.effective_moduli(fr)
    with pytest.raises(ValueError, match="moduli"):
        micro.equivalent_slab(pk, moduli="affine")
