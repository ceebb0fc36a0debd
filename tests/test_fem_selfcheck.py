"""FE that checks itself: right answers over 24 orders of floor/slab stiffness, an a-posteriori
check on every solve, and a work budget refused before meshing."""


import numpy as np
import pytest

from continuum import Floor, Material, PointForce, Slab, accuracy, fem, selfcheck, series, single, solve
from core import linsolve
from core.diagnostics import AccuracyWarning

LATTICE = Material.lattice(1.0, 1.0)
PTS = np.array([[0.3, 0.5], [-1.0, 0.2], [1.5, 0.8]])


def _floor_error(sol, slab, x):
    ref = series.floor_stress(slab, PointForce(), x)
    return np.max(np.abs(sol.floor_stress(x) - ref)) / np.max(np.abs(ref))


def _bulk_error(sol, slab):
    ref = series.stress(slab, PointForce(), PTS)
    return np.max(np.abs(sol.stress(PTS) - ref)) / np.max(np.abs(ref))


def test_floor_slab_stiffness_ratio_1e_minus12_to_1e12():
    """Winkler (kn, kt in units of the slab's C22/h, C66/h; and kt = 0) and substrate floors
    from 1e-12 to 1e12 times the slab's stiffness: the floor carries the load to 1e-8 and the
    floor stress is as accurate as on a rigid floor (the stiff limit, the ordinary case) on the
    same mesh; the bulk stress too.  (Before: floor force -0.154 at kn = 1e-15, 6-17 % errors.)"""
    x = accuracy.sample_x(Slab(4.0, 1.0, LATTICE))
    rigid = Slab(4.0, 1.0, LATTICE)
    sol = solve(rigid, order=2, resolution=0.5)  # the order it was calibrated with (the default is 3 now)
    promised, promised_bulk = _floor_error(sol, rigid, x), _bulk_error(sol, rigid)
    C22, C66 = LATTICE.C22, LATTICE.C66
    for r in (1e-12, 1e-8, 1e-4, 1.0, 1e4, 1e8, 1e12):
        for floor in (Floor.winkler(r * C22, r * C66), Floor.winkler(r * C22, 0.0),
                      Floor.substrate(Material.isotropic(r * C22, 0.3), 1.0)):
            slab = Slab(4.0, 1.0, LATTICE, floor=floor)
            sol = solve(slab, order=2, resolution=0.5)
            assert abs(sol.floor_force + 1.0) <= 1e-8, (r, floor)
            # measured: 1e-12 (soft: nearly uniform) .. 1.0 times the rigid floor's error
            assert _floor_error(sol, slab, x) <= 1.01 * promised, (r, floor)
            assert _bulk_error(sol, slab) <= 2.0 * promised_bulk, (r, floor)
            chk = sol.info["check"]
            assert chk["status"] == "ok" and chk["residual"] <= 1e-10 and chk["imbalance"] <= 1e-10
            assert chk["deflated_modes"] == 1  # the vertical translation between roller walls


@pytest.mark.parametrize("solver", [m for m in ("splu", "pardiso") if m in linsolve.available()])
@pytest.mark.parametrize("slab", [
    Slab(4, 1, LATTICE, floor=Floor.winkler(1e-15, 0)),
    Slab(4, 1, LATTICE, floor=Floor.winkler(1e-12, 1e-12)),
    Slab(4, 1, LATTICE, floor=Floor.substrate(Material.isotropic(1e-12, 0.3), 0.5)),
    Slab(4, 1, Material.lattice(1e12, 1e12), floor=Floor.winkler(1, 1)),
    Slab(4, 1, LATTICE, floor=Floor.winkler(1e-20, 1e-20), walls="free"),
], ids=["winkler-1e-15", "winkler-1e-12", "substrate-1e-12", "stiff-lattice", "winkler-1e-20-free"])
def test_the_audits_cases(slab, solver):
    """Also with PARDISO, whose Cholesky meets a non-positive pivot at kn = 1e-15 (the body is
    then factorised anchored at one unknown per mode, see core.linsolve.solve_deflated), and
    below round-off (1e-20: the floor's springs vanish from the sum K_slab + K_soft)."""
    sol = solve(slab, solver=solver)
    x = np.linspace(-2, 2, 41)
    assert abs(sol.floor_force + 1.0) <= 1e-8
    if slab.walls == "roller":
        assert _floor_error(sol, slab, x) <= 1e-6  # measured 5e-13: the floor spreads the load uniformly
    else:  # no series: a floor 1e-20 times the slab's stiffness takes F/L uniformly, to 1e-20
        assert np.max(np.abs(sol.floor_stress(x) + 0.25)) <= 1e-8


def test_free_walls_reach_the_soft_limit_smoothly():
    """No series for free walls: the floor stress at floor/slab ratio 1e-12 equals that at 1e-9
    (both the soft limit, differing by O(ratio)), with three rigid modes deflated (two where
    kt = 0 pins the horizontal translation); mixed P2 and the MINI element too."""
    x = np.linspace(-1.9, 1.9, 39)
    for material, order in ((LATTICE, 2), (Material.isotropic(1.0, 0.499), 1)):
        for make, modes in ((lambda r: Floor.winkler(r, r), 3), (lambda r: Floor.winkler(r, 0.0), 2),
                            (lambda r: Floor.substrate(Material.isotropic(r, 0.3), 0.5), 3)):
            a = solve(Slab(4, 1, material, floor=make(1e-12), walls="free"), order=order, resolution=0.5)
            b = solve(Slab(4, 1, material, floor=make(1e-9), walls="free"), order=order, resolution=0.5)
            sa, sb = a.floor_stress(x), b.floor_stress(x)
            assert np.max(np.abs(sa - sb)) <= 1e-6 * np.max(np.abs(sb))
            assert abs(a.floor_force + 1) <= 1e-8 and a.info["check"]["deflated_modes"] == modes


def test_the_check_refuses_what_the_undeflated_solve_returned(monkeypatch):
    """Without the deflation (the formulation before) the floor force on kn = 1e-15 was -0.154:
    the check finds the imbalance and refuses the answer."""
    monkeypatch.setattr(fem, "deflation_modes", lambda *a: np.zeros((a[3], 0)))
    with pytest.raises(selfcheck.SelfCheckError, match="imbalance"):
        # SuperLU, the solver "auto" chose for it (PARDISO refuses the matrix outright)
        solve(Slab(4, 1, LATTICE, floor=Floor.winkler(1e-15, 0)), solver="splu")


def test_the_check_warns_with_its_numbers(monkeypatch):
    monkeypatch.setattr(selfcheck, "WARN", 1e-300)
    with pytest.warns(selfcheck.SelfCheckWarning, match=r"relative residual .*: imbalance") as rec:
        sol = solve(Slab(4, 1, LATTICE), resolution=0.5)
    assert f"{sol.info['check']['residual']:.2e}" in str(rec[0].message)
    assert sol.info["check"]["status"] == "warned"
    # an AccuracyWarning: the command line exits 3 on a solve whose own check failed
    assert issubclass(selfcheck.SelfCheckWarning, AccuracyWarning)


@pytest.mark.parametrize("walls, floor", [("clamped", Floor.winkler(1e-12, 1e-12)), ("roller", Floor.rigid()),
                                          ("free", Floor.frictionless())])
def test_the_check_balances_floor_walls_force_and_weight(walls, floor):
    """Clamped walls on a soft floor carry the load themselves; with gravity the supports
    carry the weight g L h as well: every support force is in the balance."""
    slab = Slab(4, 1, LATTICE, floor=floor, walls=walls, gravity=0.5)
    sol = solve(slab, resolution=0.5)
    chk = sol.info["check"]
    assert chk["applied_force"] == pytest.approx([0.0, -1.0 - 0.5 * 4], abs=1e-14)
    assert np.allclose(chk["support_force"], [0.0, 3.0], atol=1e-9)
    assert chk["imbalance"] <= 1e-10
    if walls == "clamped":
        assert abs(sol.floor_force) < 0.05  # the walls hold it
    else:
        assert sol.floor_force == pytest.approx(-3.0, abs=1e-9)


def test_one_sided_solves_are_checked_too():
    slab = Slab(2, 1, Material.lattice(1, 1, one_sided=True), gravity=1.0)
    sol = solve(slab, PointForce(2.0), order=1, resolution=0.5)
    chk = sol.info["check"]
    assert chk["status"] == "ok" and chk["imbalance"] <= 1e-8
    assert chk["applied_force"][1] == pytest.approx(-2.0 - 2.0)


# ------------------------------------------------------------------------- the work budget
def _no_meshing(monkeypatch):
    """Make any mesh generation fail: a refusal "before meshing" must not reach gmsh."""
    def mesh_built(*args, **kwargs):
        raise AssertionError("a mesh was built before the refusal")
    for module in (single, accuracy):
        monkeypatch.setattr(module, "slab_mesh", mesh_built)


def test_a_mesh_beyond_the_memory_budget_is_refused_before_meshing(monkeypatch):
    """L/h = 1000 on the default mesh ran 205 s and died with MemoryError at 7.6 GB."""
    _no_meshing(monkeypatch)
    with pytest.raises(ValueError, match=r"max_memory: the solve would need about .* GB") as exc:
        solve(Slab(1000.0, 1.0, LATTICE))
    assert "raise max_memory" in str(exc.value) and "resolution" in str(exc.value)
    with pytest.raises(ValueError, match="max_dofs: the mesh would give about"):
        solve(Slab(1000.0, 1.0, LATTICE), max_dofs=1_000_000, max_memory=1e15)
    with pytest.raises(ValueError, match="max_memory must be"):
        solve(Slab(4.0, 1.0, LATTICE), max_memory=-1.0)
    with pytest.raises(ValueError, match="max_memory: "):
        solve(Slab(4.0, 1.0, LATTICE), max_memory=1e6)  # the smallest budget refuses the default mesh


def test_a_substrate_slab_1e300_wide_is_refused_fast(monkeypatch):
    """A scene with slab.width = 1e300 on a substrate never ended (in the series)."""
    with pytest.raises(ValueError, match="width must be in"):  # beyond the lengths floats hold (the Slab)
        Slab(1e300, 10.0, Material.isotropic(1.0, 0.25))
    # the widest slab that can be made: refused by the series' mode budget and the mesh, fast
    slab = Slab(1e100, 10.0, Material.isotropic(1.0, 0.25), floor=Floor.substrate(Material.isotropic(0.2, 0.3), 5.0))
    _no_meshing(monkeypatch)  # refused from the mode budget and the mesh prediction, not after meshing
    with pytest.raises(ValueError, match="slab.width: L/h = 1e"):
        series.solve(slab, PointForce())
    with pytest.raises(ValueError):
        solve(slab)


def test_the_prediction_is_close_and_recorded():
    sol = solve(Slab(4.0, 1.0, LATTICE, floor=Floor.substrate(Material.isotropic(0.2, 0.3), 0.5)), order=2)
    p = sol.info["predicted"]
    # the k**2 unknowns per element leave out the boundary's share: low by a few % on meshes
    # of 1e4 elements and more (benchmarks/fe_budget.py), by 12 % on a 1e3-element P3 mesh
    assert 0.9 <= p["dofs"] / sol.info["n_dofs"] <= 1.1
    assert 0.9 <= p["elements"] / sol.info["n_elements"] <= 1.1
    assert p["memory"] > 0

