"""Quasi-static frictional statics of packings: balance of forces and torques, the
friction cones, path dependence, the frictionless and all-stick limits against
independent solves, mirror symmetry, rattlers, instabilities and bad input."""

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import micro
from micro import coulomb, friction
from micro.contact import contacts
from micro.friction import OPEN, SLIP, STICK


@pytest.fixture(scope="module")
def pk():
    return micro.hexagonal_packing(9, 5, seed=1)


@pytest.fixture(scope="module")
def loaded(pk):
    return micro.solve(pk, force=20.0, angle=60.0, increments=4)


def assert_balanced(sol, load):
    assert np.abs(sol.net_forces()).max() <= 1e-10 * load
    assert np.abs(sol.net_torques()).max() <= 1e-10 * load


def assert_in_cones(sol):
    fn, ft, mu, st = (sol.contact_normal_forces, sol.contact_tangential_forces, sol.friction, sol.state)
    scale = np.abs(fn).max()
    assert fn.max() <= 0.0
    assert np.all(np.abs(ft) <= -mu * fn + 1e-13 * scale)
    assert np.allclose(np.abs(ft[st == SLIP]), -mu[st == SLIP] * fn[st == SLIP], rtol=1e-12, atol=1e-13 * scale)
    assert np.all(fn[st == OPEN] == 0.0) and np.all(ft[st == OPEN] == 0.0)


def test_resting_packing_is_balanced(pk):
    rest = micro.solve(pk, force=0.0)
    assert rest.info["increments"][0]["iterations"] == 0   # the stored state is already balanced
    assert_balanced(rest, 1.0)
    x, fz = rest.floor_forces()
    assert np.all(fz <= 0) and np.all(np.diff(x) > 0)
    up = rest.boundary_contacts()[2][:, 1].sum()
    assert abs(up - pk.weight.sum()) <= 1e-10 * pk.weight.sum()   # floor and walls carry the weight


def test_balance_cones_and_counts(pk, loaded):
    assert_balanced(loaded, 20.0)
    assert_in_cones(loaded)
    inc = loaded.info["increments"]
    assert [round(h["load_factor"], 12) for h in inc] == [0.0, 0.25, 0.5, 0.75, 1.0]
    last = inc[-1]
    assert last["slip"] > 0 and last["open"] > 0 and last["stick"] > 0
    n = len(loaded.state)
    assert last["open"] + last["stick"] + last["slip"] == n
    assert last["slip"] == int(np.sum(loaded.state == SLIP))
    # the whole packing: boundary forces balance the loads
    _, _, F = loaded.boundary_contacts()
    assert np.allclose(F.sum(axis=0), -loaded.external_forces.sum(axis=0), rtol=0, atol=1e-10 * 20)
    # rotations are largest next to the loaded particle
    lp = pk.load_particle
    near = np.hypot(*(pk.positions - pk.positions[lp]).T) < 1.1
    assert np.abs(loaded.rotations[near]).max() == np.abs(loaded.rotations).max()


def test_state_changes_per_increment_are_counted(pk, loaded):
    # info["increments"][k]["changed"]: contacts in another state than after increment k - 1
    rest = micro.solve(pk, force=0.0)  # the lambda = 0 state of every load path from rest
    one = micro.solve(pk, force=20.0, angle=60.0, increments=1)
    assert [h["load_factor"] for h in one.info["increments"]] == [0.0, 1.0]
    assert [h["changed"] for h in one.info["increments"]] == [0, int(np.sum(one.state != rest.state))]
    assert one.info["increments"][1]["changed"] > 0
    # along a path of four, every contact that ends in another state changed at least once
    four = [h["changed"] for h in loaded.info["increments"]]
    assert four[0] == 0 and sum(four) >= int(np.sum(loaded.state != rest.state))


def test_contact_segments_virial(pk, loaded):
    """sum over segments of force_a vector_b = sum of wall forces x contact point + loads x
    centres: the sign convention that the Glasser-Goldhirsch stress is built on."""
    start, vec, force = loaded.contact_segments()
    lhs = np.einsum("sa,sb->ab", force, vec)
    p, point, F = loaded.boundary_contacts()
    rhs = np.einsum("sa,sb->ab", F, point) + np.einsum("pa,pb->ab", loaded.external_forces, pk.positions)
    assert np.abs(lhs - rhs).max() <= 1e-10 * np.abs(lhs).max()
    # each particle's segments balance its load
    idx = np.array([np.flatnonzero((pk.positions == s).all(axis=1))[0] for s in start])
    tot = np.zeros_like(pk.positions)
    np.add.at(tot, idx, force)
    assert np.abs(tot + loaded.external_forces).max() <= 1e-10 * 20


def test_path_dependence(pk):
    weak = replace(pk, friction=0.2, wall_friction=0.2)
    one = micro.solve(weak, force=20.0, angle=45.0, increments=1)
    many = micro.solve(weak, force=20.0, angle=45.0, increments=8)
    for sol in (one, many):
        assert_balanced(sol, 20.0)
        assert_in_cones(sol)
        assert sol.info["increments"][-1]["slip"] > 0
    assert np.abs(one.tangential_forces - many.tangential_forces).max() > 1e-3 * 20.0


def test_frictionless_limit_is_the_one_sided_active_set(pk):
    smooth = replace(pk, friction=0.0, wall_friction=0.0)
    ref = micro.solve(smooth, force=20.0, angle=60.0)
    assert ref.info["method"] == "one-sided active set"
    assert np.all(ref.tangential_forces == 0.0) and np.all(ref.rotations == 0.0)
    assert_balanced(ref, 20.0)
    for kw in (dict(pk=smooth), dict(pk=replace(pk, kt=0.0))):
        newton = micro.solve(kw["pk"], force=20.0, angle=60.0, method="newton", increments=3)
        assert newton.info["method"] == "frictional semismooth Newton"
        assert np.abs(newton.contact_tangential_forces).max() <= 1e-12 * 20
        assert np.abs(newton.contact_normal_forces - ref.contact_normal_forces).max() <= 1e-9 * 20
        assert np.abs(newton.displacements - ref.displacements).max() <= 1e-9 * np.abs(ref.displacements).max()


@pytest.mark.parametrize("kt", [3000.0, 6000.0])   # the paper's kt = kn/2, and kt = kn
def test_infinite_friction_is_the_linear_all_stick_solve(pk, kt):
    pk = replace(pk, kt=kt)
    sticky = replace(pk, friction=1e12, wall_friction=1e12)
    sol = micro.solve(sticky, force=0.5, angle=70.0, increments=1)
    rest = micro.solve(sticky, force=0.0)
    assert not np.any(sol.state == SLIP)
    closed = sol.state == STICK
    # contacts that open or close under the load are those touching without force at rest,
    # so the forces of the closed set are linear in the displacement from rest
    changed = closed != (rest.state == STICK)
    assert np.all(rest.contact_normal_forces[changed] == 0.0)
    # the linear 3-dof system of the closed contacts, solved independently
    ct = contacts(pk)
    Gn, Gt = ct.matrices(pk.n_particles)
    Gn, Gt = Gn[closed], Gt[closed]
    K = (pk.kn * Gn.T @ Gn + pk.kt * Gt.T @ Gt).tocsc()
    f = np.zeros((pk.n_particles, 3))
    f[pk.load_particle, :2] = micro.load.point_force(0.5, 70.0)
    u = spla.spsolve(K, f.ravel()).reshape(-1, 3)
    scale = np.abs(u).max()
    assert np.abs(sol.displacements - u[:, :2]).max() <= 1e-9 * scale
    assert np.abs(sol.rotations - u[:, 2]).max() <= 1e-9 * scale
    fn = rest.contact_normal_forces[closed] + pk.kn * (Gn @ u.ravel())
    ft = rest.contact_tangential_forces[closed] - pk.kt * (Gt @ u.ravel())
    assert np.abs(sol.contact_normal_forces[closed] - fn).max() <= 1e-9
    assert np.abs(sol.contact_tangential_forces[closed] - ft).max() <= 1e-9


def _mirror_map(pk):
    key = np.round(pk.positions * 1e6).astype(np.int64)
    lookup = {tuple(k): i for i, k in enumerate(key)}
    return np.array([lookup[(-k[0], k[1])] for k in key])


def test_mirror_symmetry():
    sym = micro.hexagonal_packing(9, 5, seed=3, symmetric=True)
    P = _mirror_map(sym)
    assert np.array_equal(sym.radius[P], sym.radius)
    a = micro.solve(sym, force=20.0, angle=60.0, increments=4)
    b = micro.solve(sym, force=20.0, angle=120.0, increments=4)
    scale = np.abs(a.displacements).max()
    assert np.abs(b.displacements[P] - a.displacements * [-1, 1]).max() <= 1e-9 * scale
    assert np.abs(b.rotations[P] + a.rotations).max() <= 1e-9 * np.abs(a.rotations).max()
    x, fa = a.floor_forces()
    xb, fb = b.floor_forces()
    assert np.allclose(xb, -x[::-1], atol=1e-12) and np.abs(fb - fa[::-1]).max() <= 1e-9 * 20
    v = micro.solve(sym, force=20.0, angle=90.0, increments=2)
    assert np.abs(v.displacements[P] - v.displacements * [-1, 1]).max() <= 1e-9 * np.abs(v.displacements).max()


def test_newton_start_and_cap_fixed_point_agree(pk, monkeypatch):
    """The coupled Newton method from the predictor and the cap fixed point (Tresca
    minimisations) solve the same increment problems: the same path, the same state."""
    fast = micro.solve(pk, force=20.0, angle=45.0, increments=4)
    assert fast.info["tresca_solves"] == 0   # Newton alone
    monkeypatch.setattr(coulomb, "NEWTON_ITERATIONS", 0)
    monkeypatch.setattr(friction, "FALLBACK_FROM", 1.0)   # the fixed point on every increment
    slow = micro.solve(pk, force=20.0, angle=45.0, increments=4)
    assert slow.info["tresca_solves"] >= 4   # each loaded increment by the fixed point
    for sol in (fast, slow):
        assert_balanced(sol, 20.0)
        assert_in_cones(sol)
    assert np.array_equal(fast.state, slow.state)
    scale = np.abs(fast.displacements).max()
    assert np.abs(fast.displacements - slow.displacements).max() <= 1e-9 * scale
    assert np.abs(fast.rotations - slow.rotations).max() <= 1e-9 * np.abs(fast.rotations).max()
    assert np.abs(fast.contact_tangential_forces - slow.contact_tangential_forces).max() <= 1e-9 * 20


def test_a_failed_newton_is_halved_before_the_cap_fixed_point(monkeypatch):
    """Where the coupled Newton method fails on an increment (here its budget cut to 3 steps,
    as a stalled line search spends the 25 of a 1e5-disk increment), halving the increment
    again is cheaper than the cap fixed point on the half: fewer Newton iterations and
    factorisations for the same balanced path (the fixed point ran on the half increment
    when FALLBACK_FROM was 0.5)."""
    pk = micro.hexagonal_packing(21, 9)
    monkeypatch.setattr(coulomb, "NEWTON_ITERATIONS", 3)
    runs, ours = {}, friction.FALLBACK_FROM
    for fallback_from in (ours, 0.5):
        monkeypatch.setattr(friction, "FALLBACK_FROM", fallback_from)
        sol = micro.solve(pk, force=150.0, angle=90.0, increments=2)
        assert_balanced(sol, 150.0)
        assert_in_cones(sol)
        runs[fallback_from] = sol.info
    default, half = runs[ours], runs[0.5]
    assert half["cap_updates"] > 0   # the mechanism: the fixed point on a half increment
    assert default["iterations"] < 0.6 * half["iterations"]
    assert default["factorizations"] < 0.8 * half["factorizations"]


def test_low_rank_update_solves_the_changed_matrix(pk):
    """The Woodbury update of one factorisation solves the matrix of other contact
    coefficients on a few contacts (states changed: stick to slip with the coupling, closed
    to open) as a fresh factorisation does, to round-off; beyond the rank bound it
    refactorises."""
    ct = contacts(pk)
    alive = np.ones(pk.n_particles, dtype=bool)
    use = np.ones(ct.n_contacts, dtype=bool)
    Gn, Gt, cols, gn, gt, _ = friction._matrices(ct, alive, use, pk.n_particles)
    M, kn, kt = Gn.shape[0], pk.kn, pk.kt
    mu = np.full(M, 0.5)
    law = coulomb.CoulombIncrements(Gn, Gt, cols, gn, gt, kn, kt, mu, np.full(M, -1.0), 1e-12, 1.0,
                                    solver="splu")
    rng = np.random.default_rng(3)
    b = rng.standard_normal(Gn.shape[1])
    dnn, dtt, dtn = np.full(M, kn), np.full(M, kt), np.zeros(M)
    law.linear_solve(dnn, dtt, dtn, b)
    assert law.counters["factorizations"] == 1
    for step in range(3):   # the changed set grows, then one contact changes again
        k = rng.choice(M, size=3, replace=False)
        dtt[k[:2]], dtn[k[:2]] = 1e-3 * kn, mu[k[:2]] * kn * np.array([1.0, -1.0])   # slip
        dnn[k[2]], dtt[k[2]] = 1e-3 * kn, 1e-3 * kn                                   # open
        x = law.linear_solve(dnn, dtt, dtn, b)
        J = (Gn.T @ sp.diags(dnn) @ Gn + Gt.T @ sp.diags(dtt) @ Gt + Gt.T @ sp.diags(dtn) @ Gn).tocsc()
        assert np.abs(J @ x - b).max() <= 1e-10 * np.abs(b).max()
        assert np.abs(x - spla.spsolve(J, b)).max() <= 1e-9 * np.abs(x).max()
    assert law.counters["factorizations"] == 1 and law.counters["updates"] == 3
    # one back-substitution per column: a Gn column per opened contact, a Gt column per
    # contact whose tangential coefficients changed, each once however often it changes
    assert law.counters["columns"] == np.sum(dnn != kn) + np.sum((dtt != kt) | (dtn != 0))
    law.rank_max = 2   # now over the bound: a refactorisation
    dtt[:5] = 2 * kt
    x = law.linear_solve(dnn, dtt, dtn, b)
    assert law.counters["factorizations"] == 2


def test_low_rank_updates_give_the_refactorised_path(pk, monkeypatch):
    """The same load path with every Newton matrix factorised afresh (RANK_MAX = 0) and
    with low-rank updates: the same states, displacements and forces to 1e-9 of the load."""
    fast = micro.solve(pk, force=20.0, angle=45.0, increments=4)
    monkeypatch.setattr(coulomb, "RANK_MAX", 0)
    slow = micro.solve(pk, force=20.0, angle=45.0, increments=4)
    assert fast.info["low_rank_solves"] > 0 and slow.info["low_rank_solves"] == 0
    assert slow.info["factorizations"] > fast.info["factorizations"]
    for sol in (fast, slow):
        assert_balanced(sol, 20.0)
        assert_in_cones(sol)
    assert np.array_equal(fast.state, slow.state)
    assert np.abs(fast.displacements - slow.displacements).max() <= 1e-9 * np.abs(fast.displacements).max()
    assert np.abs(fast.rotations - slow.rotations).max() <= 1e-9 * np.abs(fast.rotations).max()
    assert np.abs(fast.contact_normal_forces - slow.contact_normal_forces).max() <= 1e-9 * 20
    assert np.abs(fast.contact_tangential_forces - slow.contact_tangential_forces).max() <= 1e-9 * 20


def test_chord_steps_give_the_path_with_fewer_factorisations(pk, monkeypatch):
    """Once the contact states stop changing and the residual falls fast, the last matrix
    is reused (chord steps) instead of refactorising for a smaller regularisation: the
    same states, displacements and forces to 1e-9 of the load, fewer factorisations."""
    chord = micro.solve(pk, force=20.0, angle=45.0, increments=4)
    monkeypatch.setattr(coulomb, "CHORD", 0.0)
    newton = micro.solve(pk, force=20.0, angle=45.0, increments=4)
    assert chord.info["factorizations"] < newton.info["factorizations"]
    for sol in (chord, newton):
        assert_balanced(sol, 20.0)
        assert_in_cones(sol)
    assert np.array_equal(chord.state, newton.state)
    assert np.abs(chord.displacements - newton.displacements).max() <= 1e-9 * np.abs(newton.displacements).max()
    assert np.abs(chord.contact_normal_forces - newton.contact_normal_forces).max() <= 1e-9 * 20
    assert np.abs(chord.contact_tangential_forces - newton.contact_tangential_forces).max() <= 1e-9 * 20


def _assert_same_path_fewer_iterations(early, full, force):
    """An early-stopped run ``early`` took the path of ``full`` (same load factors, states,
    displacements and forces to 1e-9) with fewer iterations, all saved in failed attempts."""
    assert [h["load_factor"] for h in early.info["increments"]] == [h["load_factor"] for h in full.info["increments"]]
    assert np.array_equal(early.state, full.state)
    assert np.abs(early.displacements - full.displacements).max() <= 1e-9 * np.abs(full.displacements).max()
    assert np.abs(early.contact_normal_forces - full.contact_normal_forces).max() <= 1e-9 * force
    assert np.abs(early.contact_tangential_forces - full.contact_tangential_forces).max() <= 1e-9 * force
    saved = full.info["iterations"] - early.info["iterations"]
    assert saved > 0
    assert full.info["failed_iterations"] - early.info["failed_iterations"] == saved


def test_a_crawling_attempt_stops_early_on_the_same_path(monkeypatch):
    """An attempt that will be halved stops once its damped steps crawl inside one set of
    contact states (coupled Newton's line search taking a few per cent per step): the same
    halvings, the same states and forces as running it to the end of its budget, with fewer
    iterations, all of them saved in the failed attempts."""
    pk = micro.hexagonal_packing(21, 9, seed=0)
    runs = {}
    for crawl, cycle in ((coulomb.CRAWL, coulomb.CYCLE_RTOL), (0, 0.0)):
        monkeypatch.setattr(coulomb, "CRAWL", crawl)
        monkeypatch.setattr(coulomb, "CYCLE_RTOL", cycle)
        sol = micro.solve(pk, force=150.0, angle=30.0, increments=1)
        assert_balanced(sol, 150.0)
        assert_in_cones(sol)
        runs[crawl > 0] = sol
    early, full = runs[True], runs[False]
    assert early.info["newton_cycles"] > 0 and full.info["newton_cycles"] == 0
    _assert_same_path_fewer_iterations(early, full, 150.0)


def test_a_near_cycle_stops_the_attempt_on_the_same_path(monkeypatch):
    """An attempt that will be halved stops when it enters one set of contact states for the
    third time with its residual flat (a near-cycle over a few contacts at their caps, whose
    iterates repeat only to a few digits): the same halvings, states and forces as running
    it to the end of its budget, with fewer iterations, all saved in the failed attempts."""
    pk = micro.hexagonal_packing(31, 11, seed=1)
    runs = {}
    for visits in (coulomb.CYCLE_VISITS, 0):
        monkeypatch.setattr(coulomb, "CYCLE_VISITS", visits)
        sol = micro.solve(pk, force=150.0, angle=45.0, increments=4)
        assert_balanced(sol, 150.0)
        assert_in_cones(sol)
        runs[visits > 0] = sol
    early, full = runs[True], runs[False]
    assert early.info["near_cycles"] > 0 and full.info["near_cycles"] == 0
    _assert_same_path_fewer_iterations(early, full, 150.0)


def test_the_work_of_failed_attempts_is_counted(pk, monkeypatch):
    """Every Newton iteration belongs to an accepted increment or to an attempt that failed
    and was halved: the two add up to the total, exactly."""
    monkeypatch.setattr(coulomb, "NEWTON_ITERATIONS", 2)   # too few for the full increment
    sol = micro.solve(pk, force=20.0, angle=60.0, increments=1)
    i = sol.info
    assert i["halvings"] > 0 and i["failed_iterations"] > 0
    assert i["iterations"] == sum(h["iterations"] for h in i["increments"]) + i["failed_iterations"]
    assert 0 <= i["failed_factorizations"] <= i["factorizations"]
    assert 0.0 < i["timings"]["failed_attempts"] <= i["timings"]["total_newton"]
    assert_balanced(sol, 20.0)


def test_backtracking_on_the_residual_rescues_a_stalled_increment(monkeypatch):
    """An increment on which the coupled Newton method stalls (20 x 9 packing, 30 weights at
    15 deg in one increment; 1-4 disks whose closed contacts all slip, turned by up to
    0.06 rad per step) runs out of its Newton budget and is halved; with half and a quarter
    of a rejected full step tried on the residual norm first (``BACKTRACK = 2``, used by
    default from ``BACKTRACK_FROM`` unknowns, here forced) it converges without halving, in
    fewer steps.  Both balanced and inside their cones."""
    pk = micro.hexagonal_packing(20, 9, seed=1)
    halved = micro.solve(pk, force=30.0, angle=15.0, increments=1)
    assert pk.n_particles * 3 < coulomb.BACKTRACK_FROM  # the default path does not backtrack here
    monkeypatch.setattr(coulomb, "BACKTRACK_FROM", 0)
    rescued = micro.solve(pk, force=30.0, angle=15.0, increments=1)
    assert halved.info["halvings"] > 0 and halved.info["failed_iterations"] > 0
    assert rescued.info["halvings"] == 0 and rescued.info["failed_iterations"] == 0
    assert rescued.info["iterations"] < halved.info["iterations"]
    for sol in (rescued, halved):
        assert_balanced(sol, 30.0)
        assert_in_cones(sol)


def test_rattlers_are_taken_out(pk):
    inner = int(np.argmin(np.hypot(*(pk.positions - pk.positions.mean(axis=0)).T)))
    rat = replace(pk, rattlers=np.array([inner]))
    sol = micro.solve(rat, force=20.0, angle=60.0, increments=2)
    assert inner in sol.rattlers
    assert np.all(sol.displacements[inner] == 0) and sol.rotations[inner] == 0
    ct = sol.contacts
    mine = (ct.i == inner) | (ct.j == inner)
    assert np.all(sol.state[mine] == OPEN) and np.all(sol.contact_normal_forces[mine] == 0)
    assert sol.info["dropped_load"] == pytest.approx(pk.weight[inner], rel=1e-12)
    assert_balanced(sol, 20.0)


@pytest.mark.parametrize("size, angle", [((9, 5), 0.0), ((20, 9), 15.0)])   # 15 deg: the paper's buckling
def test_buckling_is_reported(size, angle):
    pk = micro.hexagonal_packing(*size, seed=1)
    with pytest.raises(micro.PackingInstabilityError) as err:
        micro.solve(pk, force=150.0, angle=angle, increments=5)
    moved = err.value.particles
    assert len(moved) and err.value.load_factor < 1.0
    assert err.value.reason in ("displacement", "mechanism")
    # the kind of refusal is kept apart from the others, with the load reached and the one refused
    assert err.value.cause == {"displacement": "bound", "mechanism": "mechanism"}[err.value.reason]
    assert err.value.load_factor < err.value.target <= 1.0
    top = pk.positions[:, 1].max()
    assert np.all(pk.positions[moved, 1] > top - 2.0)   # the top rows move


def test_refusals_say_whether_the_model_or_the_solver_ended_the_path(monkeypatch):
    """At 15 degrees the loaded disk of a 20 x 9 packing is pushed beyond the model's bound:
    a balanced state (cause "bound"), the motion growing in proportion to the load (a state just
    inside the bound, solved, is balanced and its motion scales with the load).  A Newton budget
    too small for the same load path fails in the iteration: cause "solver", and the message
    does not claim a mechanism."""
    pk = micro.hexagonal_packing(20, 9, seed=1)
    with pytest.raises(micro.PackingInstabilityError) as err:
        micro.solve(pk, force=150.0, angle=15.0, increments=5)
    e = err.value
    assert (e.reason, e.cause) == ("displacement", "bound") and e.target > e.load_factor
    assert "is balanced (the solver converged)" in str(e) and "not because a mechanism was found" in str(e)
    assert "in proportion to the load" in str(e)
    ok = micro.solve(pk, force=150.0 * e.load_factor, angle=15.0, increments=4)
    assert ok.info["residual"] < 1e-10 and ok.info["max_motion"] <= 0.1
    half = micro.solve(pk, force=75.0 * e.load_factor, angle=15.0, increments=2)
    assert 0.4 < half.info["max_motion"] / ok.info["max_motion"] < 0.6   # no softening: linear in the load
    monkeypatch.setattr(coulomb, "NEWTON_ITERATIONS", 1)
    monkeypatch.setattr(coulomb, "POLISH_ITERATIONS", 1)
    with pytest.raises(micro.PackingInstabilityError) as err:
        micro.solve(pk, force=150.0, angle=30.0, increments=1, max_iterations=1, max_halvings=0)
    e = err.value
    assert e.reason in ("no convergence", "cycling") and e.cause == "solver"
    assert "the solver's failure" in str(e) and "does not show that none exists" in str(e)
    assert e.load_factor == 0.0 and e.target == 1.0


def test_tangential_as_stiff_as_normal(pk):
    """kt = kn with the paper's friction: balanced, inside the cones, contacts slip."""
    sol = micro.solve(replace(pk, kt=pk.kn), force=20.0, angle=60.0, increments=4)
    assert_balanced(sol, 20.0)
    assert_in_cones(sol)
    assert sol.info["increments"][-1]["slip"] > 0


def test_monodisperse_crystal():
    """Polydispersity 0: a perfect crystal (every radius equal, the packing mirror symmetric
    about the loaded particle); it rests and carries the load like the others, and a
    vertical force gives a mirror-symmetric state."""
    cr = micro.hexagonal_packing(9, 5, polydispersity=0.0, seed=1)
    assert np.ptp(cr.radius) == 0.0
    P = _mirror_map(cr)
    sol = micro.solve(cr, force=20.0, angle=90.0, increments=4)
    assert_balanced(sol, 20.0)
    assert_in_cones(sol)
    scale = np.abs(sol.displacements).max()
    assert np.abs(sol.displacements[P] - sol.displacements * [-1, 1]).max() <= 1e-9 * scale
    assert np.abs(sol.rotations[P] + sol.rotations).max() <= 1e-9 * np.abs(sol.rotations).max()


def test_cycling_increment_is_halved_and_reported(pk, monkeypatch):
    """A single increment on which the contact states of the cap fixed point cycle (the
    coupled Newton steps switched off: they solve it): the cycle is detected, the
    increment halved, both reported, and the state balanced."""
    monkeypatch.setattr(coulomb, "NEWTON_ITERATIONS", 0)
    monkeypatch.setattr(friction, "FALLBACK_FROM", 1.0)   # the fixed point on every increment
    monkeypatch.setattr(coulomb, "POLISH_ITERATIONS", 0)
    weak = replace(pk, friction=0.3)
    sol = micro.solve(weak, force=20.0, angle=60.0, increments=1)
    assert sol.info["cycles"] >= 1
    assert sol.info["halvings"] >= sol.info["cycles"]
    inc = sol.info["increments"]
    assert inc[1]["halvings"] >= 1 and inc[1]["load_factor"] < 1.0
    assert_balanced(sol, 20.0)
    assert_in_cones(sol)


def test_halving_is_reported(pk, monkeypatch):
    # one cap update per increment (and four coupled steps after it) is too few: the
    # increment is halved, and reported
    monkeypatch.setattr(coulomb, "NEWTON_ITERATIONS", 0)
    monkeypatch.setattr(coulomb, "POLISH_ITERATIONS", 4)
    monkeypatch.setattr(friction, "FALLBACK_FROM", 1.0)   # the fixed point on every increment
    sol = micro.solve(pk, force=20.0, angle=60.0, increments=1, max_iterations=1)
    assert sol.info["halvings"] > 0
    assert sum(h["halvings"] for h in sol.info["increments"]) == sol.info["halvings"]
    assert 0.0 < sol.info["increments"][1]["load_factor"] < 1.0
    assert_balanced(sol, 20.0)
    assert_in_cones(sol)


@pytest.mark.parametrize("kw, name", [
    (dict(floor="winkler"), "floor"), (dict(walls="clamped"), "walls"), (dict(angle=200.0), "angle"),
    (dict(force=-1.0), "force"), (dict(increments=0), "increments"), (dict(gravity=-1.0), "gravity"),
    (dict(method="dr"), "method"), (dict(max_displacement=0.0), "max_displacement"),
    (dict(one_sided=False), "one_sided"), (dict(solver="amg"), "solver"),
    (dict(force=0.0, top_force=-1.0), "top_force"), (dict(increments=2.5), "increments"),
    ({"increments": 10**9}, r"increments must be an integer in \[1, 10000\]"),
])
def test_bad_input(pk, kw, name):
    with pytest.raises(ValueError, match=name):
        micro.solve(pk, **kw)


def test_networks_still_go_to_the_lattice_solver():
    net = micro.triangular_lattice(5, 4)
    sol = micro.solve(net, force=1.0)
    assert isinstance(sol, micro.MicroSolution)
