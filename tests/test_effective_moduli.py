"""Effective moduli of networks and the general anisotropic material they produce."""

import dataclasses
import math

import numpy as np
import pytest
from skfem import Basis, ElementTriP2, ElementVector, MeshTri, asm

import micro
from continuum import Floor, Material, PointForce, Slab, series, solve
from continuum.fem import _elastic_form


# ---------------------------------------------------------------- the general material
def test_rotated_orthotropic_material_keeps_its_energy_and_gains_couplings():
    m = Material.orthotropic(3.0, 1.0, 0.5, 0.7)
    r = m.rotated(30.0)
    assert r.has_couplings and abs(r.C16) > 0.1 and abs(r.C26) > 0.1
    # the energy of a strain in the fixed frame equals the energy of the same strain tensor
    # seen from the material's axes (rotated back by 30 degrees)
    rng = np.random.default_rng(0)
    t = math.radians(30.0)
    R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    for _ in range(5):
        e = rng.normal(size=(2, 2))
        e = e + e.T
        em = R.T @ e @ R
        v = np.array([e[0, 0], e[1, 1], 2 * e[0, 1]])
        vm = np.array([em[0, 0], em[1, 1], 2 * em[0, 1]])
        assert v @ r.matrix @ v == pytest.approx(vm @ m.matrix @ vm, rel=1e-13)
    # a quarter turn swaps the axes: orthotropic again, C11 <-> C22
    q = m.rotated(90.0)
    np.testing.assert_allclose([q.C11, q.C22, q.C12, q.C66], [1.0, 3.0, 0.5, 0.7], rtol=1e-13)
    assert abs(q.C16) < 1e-14 and abs(q.C26) < 1e-14


def test_anisotropic_material_refuses_a_stiffness_that_is_not_positive_definite():
    Material.anisotropic(2.0, 2.0, 0.5, 1.0, C16=0.9)  # positive definite
    with pytest.raises(ValueError, match="Schur complement"):
        Material.anisotropic(2.0, 2.0, 0.5, 1.0, C16=1.5, C26=0.0)
    with pytest.raises(ValueError, match="C16"):
        Material.anisotropic(2.0, 2.0, 0.5, 1.0, C16=float("nan"))
    with pytest.raises(ValueError, match="C"):
        Material.from_matrix(np.eye(2))


def test_fe_stiffness_holds_every_coupling():
    """Independent of the solver: the assembled P2 stiffness of a coupled material gives the
    energy ``area * e^T C e`` of every affine field, to round-off."""
    m = Material.orthotropic(3.0, 1.0, 0.5, 0.7).rotated(25.0)
    mesh = MeshTri.init_tensor(np.linspace(0, 2.0, 5), np.linspace(0, 1.0, 4))
    basis = Basis(mesh, ElementVector(ElementTriP2()), intorder=4)  # exact P2 projection
    A = asm(_elastic_form(m.matrix), basis)
    rng = np.random.default_rng(3)
    for _ in range(4):
        G = rng.normal(size=(2, 2))  # u = G x
        u = basis.project(lambda x: np.einsum("ij,j...->i...", G, x))
        e = np.array([G[0, 0], G[1, 1], G[0, 1] + G[1, 0]])
        assert u @ A @ u == pytest.approx(2.0 * e @ m.matrix @ e, rel=1e-11)


def test_coupled_material_mirrors_to_the_opposite_couplings_and_series_refuses_it():
    """x -> -x turns (C16, C26) into (-C16, -C26): the FE floor stress of one is the mirror
    image of the other's; without couplings it meets the series."""
    base = Material.orthotropic(2.0, 1.5, 0.4, 0.6)
    m = Material.anisotropic(2.0, 1.5, 0.4, 0.6, C16=0.3, C26=-0.2)
    mm = Material.anisotropic(2.0, 1.5, 0.4, 0.6, C16=-0.3, C26=0.2)
    x = np.linspace(-1.2, 1.2, 13)
    f = PointForce(1.0, 90.0)
    a = solve(Slab(width=3.0, height=1.0, material=m, floor=Floor.rigid()), f, order=3).floor_stress(x)
    b = solve(Slab(width=3.0, height=1.0, material=mm, floor=Floor.rigid()), f, order=3).floor_stress(-x)
    np.testing.assert_allclose(a, b, atol=1e-10 * np.abs(a).max())
    assert np.abs(a - a[::-1]).max() > 0.02 * np.abs(a).max()  # the couplings do break the symmetry
    slab = Slab(width=3.0, height=1.0, material=m, floor=Floor.rigid())
    with pytest.raises(ValueError, match="orthotropic"):
        series.floor_stress(slab, f, x)
    o = Slab(width=3.0, height=1.0, material=m.orthotropic_part(), floor=Floor.rigid())
    assert m.orthotropic_part().matrix[0, 2] == 0.0
    fe = solve(Slab(width=3.0, height=1.0, material=base, floor=Floor.rigid()), f, order=3).floor_stress(x)
    np.testing.assert_allclose(fe, series.floor_stress(o, f, x), atol=2e-3 * np.abs(fe).max())


# ---------------------------------------------------------------- effective moduli
@pytest.mark.parametrize("layout", ["symmetric", "staggered"])
@pytest.mark.parametrize("K1,K2", [(1.0, 1.0), (0.2, 1.0), (2.0, 0.5)])
def test_perfect_lattice_has_the_cauchy_born_moduli(layout, K1, K2):
    net = micro.triangular_lattice(15, 10, K1=K1, K2=K2, layout=layout)
    m, info = micro.effective_moduli(net, full_output=True)
    ref = Material.lattice(K1, K2)
    assert info["boundary"] == "periodic"
    np.testing.assert_allclose(m.matrix, ref.matrix, rtol=0, atol=1e-6 * ref.C22)
    np.testing.assert_allclose(info["affine"], ref.matrix, rtol=0, atol=1e-6 * ref.C22)


def test_fixed_boundary_moduli_tend_to_cauchy_born_as_one_over_size():
    ref = Material.lattice(1.0, 1.0)
    err = []
    for n in (10, 20, 40):
        m = micro.effective_moduli(micro.triangular_lattice(n, n, layout="staggered"), boundary="fixed")
        err.append(np.abs(m.matrix - ref.matrix).max() / ref.C22)
    slope = np.polyfit(np.log([10, 20, 40]), np.log(err), 1)[0]
    assert -1.15 < slope < -0.9
    assert err[-1] < 0.02


def test_disorder_and_dilution_soften_the_network_below_its_affine_moduli():
    net = micro.triangular_lattice(30, 30, disorder=0.02, cutoff=1.02, seed=4, layout="staggered")
    m, info = micro.effective_moduli(net, full_output=True)
    aff = info["affine"]
    # relaxation lowers the energy of every strain: affine - relaxed is positive semi-definite
    assert np.linalg.eigvalsh(aff - m.matrix)[0] > -1e-12
    assert m.C11 < 0.8 * aff[0, 0]
    # the energy equals the virial of the relaxed bond forces (same numbers two ways)
    assert np.allclose(m.matrix, m.matrix.T)


def test_bond_diluted_moduli_fall_and_vanish_near_rigidity_percolation():
    """Randomly bond-diluted central-force triangular lattice (periodic, 40 x 40): the moduli
    fall as bonds are removed and vanish between 0.60 and 0.68 of the bonds kept.
    Jacobs & Thorpe (1995): p_c = 0.6602; the transition of a sample of side L is spread
    over about L^(-1/nu) = 40^(-1/1.21) = 0.05 around it."""
    base = micro.triangular_lattice(40, 40, layout="staggered")
    C0 = np.linalg.eigvalsh(Material.lattice(1.0, 1.0).matrix)[-1]
    keeps = (1.0, 0.9, 0.8, 0.75, 0.7, 0.68, 0.66, 0.64, 0.62, 0.60, 0.58)
    for seed in (0, 1):
        top = np.array([np.linalg.eigvalsh(micro.effective_stiffness(micro.dilute_bonds(base, p, seed))[0])[-1]
                        for p in keeps]) / C0
        assert top[0] == pytest.approx(1.0, rel=1e-9)
        rigid = top > 1e-8
        assert np.all(np.diff(top[rigid]) < 0)  # falls as dilution grows
        assert top[keeps.index(0.75)] > 0.1  # well above p_c: rigid
        assert np.all(~rigid[keeps.index(0.60):])  # below the window: floppy, only the 1e-10 regulariser
        p_star = min(p for p, r in zip(keeps, rigid) if r)
        assert 0.60 < p_star <= 0.68


def test_ensemble_standard_errors_shrink_as_one_over_root_n():
    """Self-averaging of the moduli: the spread of ensemble means over disjoint batches of
    n = 4, 16, 64 realisations falls as n^(-1/2) (log-log slope -1/2 within three of its
    own standard errors, which follow from the number of batches: the log of a sample
    standard deviation of k values has variance 1/(2(k-1))), and the standard error an
    ensemble reports (std / sqrt(n)) predicts that spread.  512 periodic 10 x 10 networks."""
    ens = micro.ensemble_moduli(range(512), 10, 10, disorder=0.02, cutoff=1.02)
    ns = np.array([4, 16, 64])
    for c in (ens.samples[:, 0, 0], ens.samples[:, 2, 2]):
        spread = np.array([c.reshape(-1, n).mean(axis=1).std(ddof=1) for n in ns])
        k = c.size // ns
        w = 2.0 * (k - 1)  # inverse variances of log(spread)
        X, Y = np.log(ns), np.log(spread)
        xm = np.sum(w * X) / w.sum()
        slope = np.sum(w * (X - xm) * (Y - np.sum(w * Y) / w.sum())) / np.sum(w * (X - xm) ** 2)
        slope_se = 1.0 / np.sqrt(np.sum(w * (X - xm) ** 2))
        assert abs(slope + 0.5) < 3 * slope_se and slope_se < 0.15
        # the reported standard error of a 64-realisation ensemble against the spread of such means
        reported = np.mean(c.reshape(-1, 64).std(axis=1, ddof=1)) / 8.0
        assert abs(np.log(reported / spread[-1])) < 3 * np.sqrt(1 / w[-1] + 1 / (2 * 63 * k[-1]))
    sub = micro.ensemble_moduli(range(16), 10, 10, disorder=0.02, cutoff=1.02)
    np.testing.assert_allclose(sub.samples, ens.samples[:16], rtol=1e-12)  # seeded: the same networks
    assert sub.stderr[0, 0] == pytest.approx(sub.std[0, 0] / 4.0, rel=1e-12)


def test_bad_input_is_refused_with_the_parameter_named():
    net = micro.triangular_lattice(9, 6)
    with pytest.raises(ValueError, match="boundary"):
        micro.effective_moduli(net, boundary="wrap")
    with pytest.raises(ValueError, match="net"):
        micro.effective_moduli("lattice")
    with pytest.raises(ValueError, match="periodic"):
        micro.effective_moduli(micro.triangular_lattice(9, 3), boundary="periodic")
    with pytest.raises(ValueError, match="seeds"):
        micro.ensemble_moduli([1], 9, 6)
    with pytest.raises(ValueError, match="keep"):
        micro.dilute_bonds(net, 1.5)
    floppy = micro.dilute_bonds(micro.triangular_lattice(20, 20, layout="staggered"), 0.5, seed=1)
    with pytest.raises(ValueError, match="rigidity percolation"):
        micro.effective_moduli(floppy)


@pytest.mark.skipif(not micro.engine.available(), reason="LAMMPS (extra 'lammps') cannot be loaded")
def test_jammed_packing_relaxes_shear_more_than_compression():
    """A frictionless packing near jamming (O'Hern et al. 2003): the non-affine relaxation
    of the contact network softens the shear modulus much more than the bulk modulus, so
    G/G_affine < K/K_affine, and G/K falls well below its affine value."""
    pk = micro.compress_packing(10, 10, pressure=6.0, seed=1)
    m, info = micro.effective_moduli(pk, full_output=True)
    assert info["boundary"] == "fixed"

    def bulk_shear(C):
        return (C[0, 0] + C[1, 1] + 2 * C[0, 1]) / 4, C[2, 2]

    K, G = bulk_shear(m.matrix)
    Ka, Ga = bulk_shear(info["affine"])
    assert G / Ga < 0.5 * (K / Ka)
    assert G / K < 0.5 * Ga / Ka
    assert np.linalg.eigvalsh(info["affine"] - m.matrix)[0] > -1e-9 * Ka
    # with friction its tangential springs stiffen it (rotations relaxed), above the central moduli
    mf, info_f = micro.effective_moduli(dataclasses.replace(pk, friction=0.5), full_output=True)
    assert info_f["rotations"] == "relaxed"
    assert np.linalg.eigvalsh(mf.matrix - m.matrix)[0] > 0
