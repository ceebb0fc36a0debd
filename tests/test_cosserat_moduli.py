"""micro.cosserat_moduli: the Voigt Cosserat moduli of a frictional packing, against closed
forms, against micro.effective_moduli, and the Cosserat example on a packing."""

import importlib.util
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import micro
from continuum import CosseratMaterial
from micro.cosserat import isotropic_part, voigt_stiffness

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "cosserat_packing.py"


@pytest.fixture(scope="module")
def pk():
    return micro.hexagonal_packing(15, 9, polydispersity=0.0, seed=1)


def test_isotropic_moduli_follow_the_closed_form_of_the_contact_sums(pk):
    m, info = micro.cosserat_moduli(pk, full_output=True)
    assert isinstance(m, CosseratMaterial)
    S, kn, kt = info["S"], pk.kn, pk.kt
    # the isotropic part is the rotation average of the fabric: exact for any packing
    assert m.lam == pytest.approx(S * (kn - kt) / 8, rel=1e-12)
    assert m.mu == pytest.approx(S * (kn + kt) / 8, rel=1e-12)
    assert m.mu_c == pytest.approx(S * kt / 4, rel=1e-12)
    # equal disks: l = (d/2) sqrt(kt / (kn + kt)), d/2 less half the overlap
    r = pk.radius.mean() - 0.5 * pk.overlaps.mean()
    assert m.length == pytest.approx(r * np.sqrt(kt / (kn + kt)), rel=1e-3)
    # a hexagonal fabric is nearly isotropic (the slab's bond counts differ by direction)
    assert info["residual"] < 0.05
    assert micro.cosserat_moduli(pk, bending=2.0).bending == 2.0


def test_central_part_is_the_affine_stiffness_of_effective_moduli(pk):
    """kt = 0: the symmetric (Voigt, engineering shear) restriction of the Cosserat stiffness
    is the unrelaxed stiffness effective_moduli computes; relaxation softens it a little."""
    C4, _, _ = voigt_stiffness(pk, kt=0.0)
    P = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 0.5], [0, 0, 0.5]])  # (exx, ezz, gxz) -> (exx, ezz, exz, ezx)
    eff, info = micro.effective_moduli(replace(pk, friction=0.0, wall_friction=0.0), full_output=True)
    assert np.allclose(P.T @ C4 @ P, info["affine"], rtol=0, atol=1e-10 * np.abs(info["affine"]).max())
    # isotropic parts: Voigt against the relaxed moduli (fixed boundary): measured 1.8 % here and
    # 0.9 % on 31 x 17 (the fixed boundary's O(1/size); a perfect lattice relaxes nothing in bulk)
    lam0, mu0, _, _ = isotropic_part(C4)
    Q = np.linalg.pinv(P)  # (exx, ezz, exz, ezx) -> Voigt, symmetric part
    lam_e, mu_e, muc_e, _ = isotropic_part(Q.T @ eff.matrix @ Q)
    assert muc_e == pytest.approx(0.0, abs=1e-9 * mu_e)
    assert 0.0 < (lam0 - lam_e) / lam_e < 0.025 and 0.0 < (mu0 - mu_e) / mu_e < 0.025


def test_frictionless_packings_and_other_objects_are_refused(pk):
    with pytest.raises(ValueError, match="frictionless"):
        micro.cosserat_moduli(replace(pk, friction=0.0))  # walls still frictional
    with pytest.raises(ValueError, match="pk"):
        micro.cosserat_moduli(micro.triangular_lattice(5, 4))
    with pytest.raises(ValueError, match="bending"):
        micro.cosserat_moduli(pk, bending=-1.0)


def test_cosserat_packing_example(tmp_path):
    spec = importlib.util.spec_from_file_location("cosserat_packing_example", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(["--out", str(tmp_path), "--columns", "21", "--rows", "11", "--force", "40", "--h-max", "0.5"])
    assert (tmp_path / "cosserat_packing.png").stat().st_size > 20000
    F = 40.0
    for angle, r in out["angles"].items():
        # the continuum balances the load on floor and walls to round-off
        fx, fz, _ = np.array(r["reactions"]["floor"]) + np.array(r["reactions"]["walls"])
        assert fx == pytest.approx(-F * np.cos(np.radians(angle)), abs=1e-9 * F)
        assert fz == pytest.approx(F * np.sin(np.radians(angle)), rel=1e-11)
        # the packing's floor response is the continuum's to within 20 % (L2) and the particles
        # turn with the continuum's rotation field
        assert r["l2_cosserat"] < 0.2 and r["rotation_correlation"] > 0.5


def _relaxed(pk):
    return micro.effective_moduli(pk, full_output=True)


def test_relaxed_frictional_stiffness_is_the_voigt_one_before_relaxation_and_softer_after(pk):
    """A frictional packing's effective stiffness (kn and kt, rotations relaxed): its affine
    part is the symmetric restriction of voigt_stiffness (an independent assembly), the
    relaxed one lies below it (positive semi-definite difference)."""
    C4, _, _ = voigt_stiffness(pk)
    P = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 0.5], [0, 0, 0.5]])
    eff, info = _relaxed(pk)
    assert info["rotations"] == "relaxed"
    scale = np.abs(info["affine"]).max()
    assert np.allclose(P.T @ C4 @ P, info["affine"], rtol=0, atol=1e-10 * scale)
    assert np.linalg.eigvalsh(info["affine"] - eff.matrix)[0] > -1e-9 * scale
    # the relaxed coupling below the Voigt one, mu_c = S kt / 4
    assert 0.0 < info["mu_c"] <= micro.cosserat_moduli(pk).mu_c * (1 + 1e-12)


def test_relaxed_frictional_stiffness_tends_to_the_central_one_as_kt_vanishes(pk):
    """kt -> 0 with friction: the three-dof relaxation tends to the central-force relaxation
    of the same contacts (two dofs a disk), the difference falling like kt."""
    central = micro.effective_moduli(replace(pk, friction=0.0, wall_friction=0.0)).matrix
    diffs = [np.abs(_relaxed(replace(pk, kt=kt))[0].matrix - central).max() / np.abs(central).max()
             for kt in (pk.kn * 1e-3, pk.kn * 1e-4)]
    assert diffs[0] < 1e-2
    assert diffs[1] == pytest.approx(diffs[0] / 10, rel=0.05)


def test_a_perfect_triangular_packing_relaxes_only_at_its_boundary():
    """Equal disks on a triangular lattice: the affine field balances every inner disk's
    forces and torques (each is a centre of symmetry with six contacts), so the relaxed
    stiffness and coupling differ from Voigt only through the boundary disks' rotations: an
    O(1/size) difference, halved when the packing doubles."""
    gaps = []
    for n in (8, 16):
        p = micro.hexagonal_packing(2 * n + 1, n + 1, polydispersity=0.0, settle=False)
        eff, info = _relaxed(p)
        m_v = micro.cosserat_moduli(p)
        gaps.append((np.abs(eff.matrix - info["affine"]).max() / np.abs(info["affine"]).max(),
                     abs(info["mu_c"] - m_v.mu_c) / m_v.mu_c))
    (s8, c8), (s16, c16) = gaps
    assert 0 < s8 < 0.05 and 0 < c8 < 0.1
    assert 1.6 < s8 / s16 < 2.6 and 1.6 < c8 / c16 < 2.6


def test_relaxed_cosserat_moduli_are_the_isotropic_part_of_the_relaxed_stiffness(pk):
    m = micro.cosserat_moduli(pk, homogenisation="relaxed")
    eff, info = _relaxed(pk)
    C = eff.matrix
    # least squares over the tensor components: C1111, C2222, 2 x C1122, 4 x C1212
    A = np.array([[1, 2], [1, 2], [1, 0], [1, 0], [0, 1], [0, 1], [0, 1], [0, 1]], float)
    b = np.array([C[0, 0], C[1, 1], C[0, 1], C[1, 0], C[2, 2], C[2, 2], C[2, 2], C[2, 2]])
    (lam, mu), *_ = np.linalg.lstsq(A, b, rcond=None)
    assert m.lam == pytest.approx(lam, rel=1e-12) and m.mu == pytest.approx(mu, rel=1e-12)
    assert m.mu_c == pytest.approx(info["mu_c"], rel=1e-12)
    assert m.bending == micro.cosserat_moduli(pk).bending
    with pytest.raises(ValueError, match="homogenisation"):
        micro.cosserat_moduli(pk, homogenisation="reuss")
