"""The problem description: materials, floors, slabs and loads."""

import math
import warnings

import numpy as np
import pytest

from continuum.floor import Floor
from continuum.load import PointForce
from continuum.material import Material, NearSingularMaterialWarning
from continuum.slab import Slab


def lattice_stiffness_by_bond_sum(K1, K2):
    """Independent check: C_ijkl = (1/A) sum_b k_b n_i n_j n_k n_l over the three
    bond directions of a unit cell of area sqrt(3)/2, as a 3x3 Voigt matrix."""
    A = math.sqrt(3) / 2
    C = np.zeros((2, 2, 2, 2))
    for k, ang in ((K1, 0.0), (K2, 60.0), (K2, 120.0)):
        n = np.array([math.cos(math.radians(ang)), math.sin(math.radians(ang))])
        C += k * np.einsum("i,j,k,l->ijkl", n, n, n, n) / A
    return np.array([[C[0, 0, 0, 0], C[0, 0, 1, 1], 0], [C[1, 1, 0, 0], C[1, 1, 1, 1], 0], [0, 0, C[0, 1, 0, 1]]])


@pytest.mark.parametrize("K1,K2", [(1.0, 1.0), (0.1, 1.0), (3.0, 0.5)])
def test_lattice_moduli_match_bond_sum(K1, K2):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NearSingularMaterialWarning)
        m = Material.lattice(K1, K2)
    np.testing.assert_allclose(m.matrix, lattice_stiffness_by_bond_sum(K1, K2), rtol=1e-14, atol=1e-15)


def test_equal_springs_give_isotropic_lattice_with_poisson_one_third():
    m = Material.lattice(2.0, 2.0)
    assert m.is_isotropic
    assert m.poisson_2d == pytest.approx(1 / 3, rel=1e-14)
    lam, mu = m.lame
    # plane strain nu = lam / (2 (lam + mu)) = 1/4
    assert lam / (2 * (lam + mu)) == pytest.approx(0.25, rel=1e-14)


def test_isotropic_round_trip():
    E, nu = 3.0, 0.3
    m = Material.isotropic(E, nu)
    lam, mu = m.lame
    assert mu == pytest.approx(E / (2 * (1 + nu)))
    assert lam / (2 * (lam + mu)) == pytest.approx(nu)
    # plane-strain compliance: ezz = 0 is built in, so exx = (1-nu^2)/E sxx - nu(1+nu)/E szz
    S = m.compliance
    assert S[0, 0] == pytest.approx((1 - nu**2) / E)
    assert S[0, 1] == pytest.approx(-nu * (1 + nu) / E)


def test_isostatic_limit_refused_with_reason():
    with pytest.raises(ValueError, match="K1 must be > 0.*hyperbolic"):
        Material.lattice(0.0, 1.0)


def test_near_singular_lattice_warns_but_is_accepted():
    with pytest.warns(NearSingularMaterialWarning):
        m = Material.lattice(1e-3, 1.0)
    assert m.near_singular
    assert np.all(np.linalg.eigvalsh(m.matrix) > 0)


def test_near_incompressible_is_not_called_near_singular():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = Material.isotropic(1.0, 0.4999)
    assert not m.near_singular


@pytest.mark.parametrize(
    "args,name",
    [((0, 0.3), "E"), ((-1, 0.3), "E"), ((1, 0.5), "nu"), ((1, -1.0), "nu"), ((float("nan"), 0.3), "E"),
     ((1, float("inf")), "nu")],
)
def test_isotropic_bad_input_names_parameter(args, name):
    with pytest.raises(ValueError, match=rf"^{name} "):
        Material.isotropic(*args)


def test_not_positive_definite_refused():
    with pytest.raises(ValueError, match="positive definite"):
        Material.orthotropic(1.0, 1.0, 1.5, 1.0)
    with pytest.raises(ValueError, match="positive definite"):
        Material.orthotropic(1.0, 1.0, 0.2, 0.0)
    with pytest.raises(ValueError, match="K2"):
        Material.lattice(1.0, -1.0)


def test_force_components_and_sign_convention():
    down = PointForce(2.0, 90.0)
    assert (down.fx, down.fz) == (0.0, -2.0)
    f = PointForce(1.0, 60.0)
    assert f.fx == pytest.approx(0.5) and f.fz == pytest.approx(-math.sqrt(3) / 2)
    for bad in (0.0, 180.0, -5.0, float("nan")):
        with pytest.raises(ValueError, match="angle"):
            PointForce(1.0, bad)
    with pytest.raises(ValueError, match="magnitude"):
        PointForce(0.0, 90.0)


def test_floor_and_slab_validation():
    m = Material.lattice(1, 1)
    with pytest.raises(ValueError, match="kn"):
        Floor.winkler(0.0, 1.0)
    with pytest.raises(ValueError, match="kt"):
        Floor.winkler(1.0, -1.0)
    with pytest.raises(ValueError, match="depth"):
        Floor.substrate(m, 0.0)
    with pytest.raises(ValueError, match="material"):
        Floor.substrate("steel", 1.0)
    with pytest.raises(ValueError, match="width"):
        Slab(0.0, 1.0, m)
    with pytest.raises(ValueError, match="height"):
        Slab(1.0, float("inf"), m)
    with pytest.raises(ValueError, match="walls"):
        Slab(1.0, 1.0, m, walls="sticky")
    with pytest.raises(ValueError, match="gravity"):
        Slab(1.0, 1.0, m, gravity=-1.0)
    s = Slab(4.0, 1.0, m)
    assert s.floor.kind == "rigid" and s.walls == "roller" and s.aspect == 4.0
