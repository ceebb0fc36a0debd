"""The Cosserat slab on the classical slab's floors: soft Winkler floors and substrates
deflated (right over 20 orders of floor stiffness), the self-check on every solve, the
substrate floor, and the accuracy knob rtol (continuum.cosserat)."""

import numpy as np
import pytest

from continuum import CosseratMaterial, Floor, Material, PointCouple, PointForce, Slab, accuracy, cosserat, selfcheck
from continuum import solve

CLASSICAL = Material.isotropic(1.0, 0.25)
LAM, MU = CLASSICAL.lame
C22, C66 = CLASSICAL.C22, CLASSICAL.C66
X = np.linspace(-2.0, 2.0, 41)


def cos_mat(mu_c=0.5 * MU, length=0.1):
    return CosseratMaterial.from_classical(CLASSICAL, mu_c, length)


def rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def _floors(r):
    return (Floor.winkler(r * C22, r * C66), Floor.winkler(r * C22, 0.0),
            Floor.substrate(Material.isotropic(r * C22, 0.3), 1.0))


@pytest.mark.parametrize("r", [1e-12, 1e-4, 1e8])
def test_decoupled_cosserat_slab_equals_the_classical_one_on_every_soft_floor(r):
    """mu_c = 0: the displacement is the classical field on the same mesh, whatever holds the
    slab, from floors 1e-12 to 1e8 times its stiffness (the classical solve is deflated and
    tested against the series in test_fem_selfcheck)."""
    for floor in _floors(r):
        a = solve(Slab(4.0, 1.0, cos_mat(mu_c=0.0, length=0.2), floor=floor), resolution=0.5)
        b = solve(Slab(4.0, 1.0, CLASSICAL, floor=floor), order=2, resolution=0.5)
        assert rel(a.floor_stress(X), b.floor_stress(X)) < 1e-8, floor
        assert abs(a.floor_force + 1.0) <= 1e-8
        chk = a.info["check"]
        assert chk["status"] == "ok" and chk["residual"] <= 1e-10 and chk["imbalance"] <= 1e-10
        assert chk["deflated_modes"] == 1  # the vertical translation between roller walls


@pytest.mark.parametrize("walls, modes", [("roller", 1), ("free", 3)])
def test_coupled_slab_on_a_vanishing_floor_spreads_the_load_uniformly(walls, modes):
    """A floor 1e-12 times as stiff as the slab takes the load by the slab's rigid motion, to
    O(1e-12): the force F as a uniform pressure F/L, and, where no wall holds the rotation
    (free walls), the couple M as the linear pressure of a rigid tilt, ``12 M x / L**3``; the
    deflated solve gets it to 1e-8.  Rigid modes deflated: the vertical translation (roller
    walls), all three (free).  (A substrate between roller walls is compressed uniformly by
    the slab's translation; between free walls it is a rigid punch on a layer, not uniform.)"""
    floors = [Floor.winkler(1e-12 * C22, 1e-12 * C66)]
    if walls == "roller":
        floors.append(Floor.substrate(Material.isotropic(1e-12 * C22, 0.3), 1.0))
    for floor in floors:
        sol = solve(Slab(4.0, 1.0, cos_mat(), floor=floor, walls=walls), [PointForce(), PointCouple(0.2)],
                    resolution=0.5)
        x = np.linspace(-1.9, 1.9, 39)
        tilt = 12 * 0.2 * x / 4.0**3 if walls == "free" else 0.0
        assert np.max(np.abs(sol.floor_stress(x) - (-0.25 + tilt))) <= 1e-8
        assert sol.info["check"]["deflated_modes"] == modes
        r = sol.reactions
        total = np.array(r["floor"]) + np.array(r["walls"]) + np.array([0.0, -1.0, 0.2])
        assert np.max(np.abs(total)) < 1e-9


def test_the_check_refuses_the_undeflated_solve(monkeypatch):
    """Without the deflation the soft floor's load is lost in round-off: the self-check of
    every Cosserat solve finds the imbalance and refuses the answer."""
    monkeypatch.setattr(cosserat, "deflation_modes", lambda *a, **k: np.zeros((a[3], 0)))
    with pytest.raises(selfcheck.SelfCheckError, match="imbalance"):
        solve(Slab(4.0, 1.0, cos_mat(), floor=Floor.winkler(1e-15, 0.0)), resolution=0.5, solver="splu")


def test_substrate_floor_balances_force_couple_and_weight():
    """A Cosserat slab bonded to a classical substrate (phi free on the interface): the
    interface and the walls carry force, couple and weight to round-off; the rotation is
    continuous into the substrate's (omega there) only to the discretisation, it has no
    boundary condition there; the substrate's stress is symmetric."""
    sub = Floor.substrate(Material.isotropic(0.5, 0.3), 0.6)
    slab = Slab(3.0, 1.0, cos_mat(), floor=sub, walls="clamped", gravity=0.3)
    sol = solve(slab, [PointForce(2.0, 65.0), PointCouple(0.3)], resolution=0.5)
    r = sol.reactions
    fx, fz, c = sol.force.fx, sol.force.fz, sol.force.couple
    total = np.array(r["floor"]) + np.array(r["walls"]) + np.array([fx, fz - 0.3 * 3.0, c])
    assert np.max(np.abs(total)) < 1e-10 * 2.0
    below = np.array([[0.3, -0.2], [-0.8, -0.5]])
    s = sol.stress(below)
    assert np.allclose(s[:, 2], s[:, 3], rtol=0, atol=1e-14)
    assert np.allclose(sol.couple_stress(below), 0.0)
    assert np.allclose(sol.rotation(below), sol.macro_rotation(below))
    assert sol.info["floor_rotation"] == "free"


def test_substrate_of_the_slab_material_under_a_decoupled_slab_is_the_classical_substrate_solve():
    sub = Floor.substrate(Material.isotropic(3.0, 0.2), 0.5)
    a = solve(Slab(3.0, 1.0, cos_mat(mu_c=0.0), floor=sub, walls="clamped"), PointForce(1.0, 70.0), resolution=0.5)
    b = solve(Slab(3.0, 1.0, CLASSICAL, floor=sub, walls="clamped"), PointForce(1.0, 70.0), order=2,
              resolution=0.5)
    x = np.linspace(-1.5, 1.5, 31)
    assert rel(a.floor_stress(x), b.floor_stress(x)) < 1e-9
    pts = np.array([[0.3, -0.2], [-0.5, 0.4]])
    assert np.allclose(a.stress(pts)[:, :3], b.stress(pts), rtol=0, atol=1e-9)


def test_rtol_bounds_the_true_floor_error_and_loose_is_cheaper():
    """rtol through continuum.solve: the estimate (one order up on the same mesh) meets rtol,
    and the true error on the dense floor, against a P4 solve on a mesh resolving the
    rotation boundary layer (l/N = 0.17 h; within 1e-5 of P4 at h_max = 0.03), is within
    twice rtol and within a factor 2 of the estimate (measured: estimate / true 1.08)."""
    slab = Slab(2.0, 1.0, cos_mat(length=0.1))
    ref = solve(slab, order=4, h_max=0.06, h_min=0.002)
    x = accuracy.dense_floor_x(slab, ref, order=4)
    s_ref = ref.floor_stress(x)
    dofs = {}
    for rtol in (1e-2, 1e-3):
        sol = solve(slab, rtol=rtol)
        assert sol.info["rtol_met"] and sol.error_estimate <= rtol
        true = np.max(np.abs(sol.floor_stress(x) - s_ref)) / np.max(np.abs(s_ref))
        assert true <= 2.0 * rtol and 0.5 <= sol.error_estimate / true <= 2.0, (rtol, true, sol.error_estimate)
        dofs[rtol] = sol.info["n_dofs"]
        assert sol.info["levels"][-1]["estimator"]["order"] == sol.info["order"] + 1
    assert dofs[1e-2] < dofs[1e-3]


def test_rtol_requests_are_checked():
    slab = Slab(2.0, 1.0, cos_mat())
    with pytest.raises(ValueError, match="rtol"):
        solve(slab, rtol=2.0)
    with pytest.raises(ValueError, match="h_min/h_max"):
        solve(slab, rtol=1e-2, h_max=0.1)
    with pytest.raises(ValueError, match="max_dofs"):
        solve(slab, rtol=1e-2, max_dofs=10)
