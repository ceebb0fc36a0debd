"""The one-sided continuum on lattice-aligned meshes (continuum.solve(..., mesh="aligned")):
its floor response converges in a narrow slab, is mirror-symmetric, and bad keywords are refused."""

import numpy as np
import pytest

from continuum import Floor, Material, PointForce, Slab, solve

SLAB = Slab(1.2, 1.0, Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0)
FORCE = PointForce(0.2)  # F / (g h^2) = 0.2, about the paper's 0.21 (there L/h = 3.2)
X = np.linspace(-0.6, 0.6, 1201)


def _response(resolution):
    sol = solve(SLAB, FORCE, mesh="aligned", resolution=resolution)
    return -sol.floor_stress(X) - SLAB.gravity * SLAB.height, sol


def test_max_floor_error_falls_between_aligned_levels_in_a_narrow_slab():
    # rows 4, 8, 16 (every element halved): the largest difference between successive levels
    # falls by 1.67 (measured; 3.2e-2 then 1.9e-2 of the response's peak, on the flank of the
    # peak); at L/h = 3.2 it does not (benchmarks/one_sided_continuum.py --aligned)
    r4, s4 = _response(0.125)
    r8, _ = _response(0.25)
    r16, s16 = _response(0.5)
    assert (s4.info["aligned"]["rows"], s16.info["aligned"]["rows"]) == (4, 16)
    peak = r16.max()
    d1, d2 = np.abs(r4 - r8).max() / peak, np.abs(r8 - r16).max() / peak
    assert d1 / d2 >= 1.4
    assert d2 < 2.5e-2
    # the aligned mesh is mirror-symmetric, so is the response (to the Newton tolerance)
    assert np.abs(r16 - r16[::-1]).max() <= 1e-8 * peak
    # the slab carries its weight and the force
    assert s16.floor_force == pytest.approx(-(SLAB.gravity * SLAB.width * SLAB.height + FORCE.magnitude), rel=1e-9)


@pytest.mark.parametrize("kwargs, match", [({"rtol": 1e-2}, "rtol"), ({"h_min": 0.1}, "h_min"),
                                           ({"mesh": "gmsh"}, "mesh")])
def test_aligned_mesh_keyword_refusals(kwargs, match):
    with pytest.raises(ValueError, match=match):
        solve(SLAB, FORCE, **({"mesh": "aligned"} | kwargs))


def test_aligned_mesh_is_refused_for_linear_materials_and_substrates():
    with pytest.raises(ValueError, match="one-sided"):
        solve(Slab(1.2, 1.0, Material.lattice(1.0, 1.0)), mesh="aligned")
    sub = Slab(1.2, 1.0, Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0,
               floor=Floor.substrate(Material.isotropic(1.0, 0.3), 0.5))
    with pytest.raises(ValueError, match="substrate"):
        solve(sub, FORCE, mesh="aligned")
