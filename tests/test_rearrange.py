"""A refused frictional load handed to LAMMPS (``micro.rearrange``).

Skipped when LAMMPS cannot be loaded (the error for a missing engine is tested without it).
The small packing: ``hexagonal_packing(12, 7)`` under 150 weights at 5 degrees, whose loaded
disk the solve refuses to move beyond 0.1 d at 0.7 F (the top row giving way); in the engine
it rolls off along the top row to the wall.  The engine's precision: its rest criterion (the
largest net force LAMMPS applies below ``force_tol``, 1e-5 weights) plus the dashpot and drag
forces of the residual motion, which the forces read back leave out (bounded by the read-back
check at ``10 force_tol``).
"""

import numpy as np
import pytest

import micro
from micro import engine
from micro.relax import MOVED, Rearrangement, rearrange

FORCE_TOL = 1e-5
needs_engine = pytest.mark.skipif(not engine.available(), reason="LAMMPS cannot be loaded")


def _refusal(pk, **kw):
    try:
        micro.solve(pk, **kw)
    except micro.PackingInstabilityError as err:
        return err
    raise AssertionError("the solve was not refused")


@pytest.fixture(scope="module")
def buckling():
    pk = micro.hexagonal_packing(12, 7, seed=0)
    err = _refusal(pk, force=150.0, angle=5.0, increments=10)
    return pk, err


@pytest.fixture(scope="module")
def handed(buckling):
    return rearrange(buckling[1])


def test_the_refusal_carries_its_last_accepted_state(buckling):
    pk, err = buckling
    acc = err.accepted
    assert err.cause == "bound" and err.target > err.load_factor > 0
    assert acc.info["load_factor"] == err.load_factor
    # balanced at that level of the force, to the solver's tolerance
    F = 150.0
    assert np.abs(acc.net_forces()).max() <= 1e-10 * F and np.abs(acc.net_torques()).max() <= 1e-10 * F
    fz = acc.external_forces[acc.load_particle, 1] + pk.weight[acc.load_particle]
    assert fz == pytest.approx(-err.load_factor * F * np.sin(np.radians(5.0)), rel=1e-12)
    # and within the bound the refusal is about
    assert acc.info["increments"][-1]["load_factor"] == err.load_factor
    assert np.hypot(*acc.displacements.T).max() <= 0.1


@needs_engine
def test_the_hand_over_comes_to_rest_balanced_to_the_engines_precision(handed):
    re = handed
    assert isinstance(re, Rearrangement) and re.at_rest and re.reason is None and re.load_factor == 1.0
    sol = re.solution
    assert isinstance(sol, micro.PackingSolution)
    # every disk balanced (forces and torques) at the full load, to the engine's precision
    assert np.abs(sol.net_forces()).max() <= 10 * FORCE_TOL
    assert np.abs(sol.net_torques()).max() <= 10 * FORCE_TOL
    assert sol.info["residual_force"] <= 10 * FORCE_TOL
    # the floor and walls carry the whole weight and the full force
    _, _, f = sol.boundary_contacts()
    load = np.array([150.0 * np.cos(np.radians(5.0)), -150.0 * np.sin(np.radians(5.0))])
    np.testing.assert_allclose(-f.sum(axis=0), load - [0.0, sol.network.weight.sum()],
                               atol=sol.network.n_particles * 10 * FORCE_TOL)
    # no tension, every contact inside its cone (the engine's Coulomb limit)
    assert sol.contact_normal_forces.max() <= 0.0
    assert np.all(np.abs(sol.contact_tangential_forces) <= sol.friction * np.abs(sol.contact_normal_forces)
                  * (1 + 1e-9) + 1e-12)
    # the springs were handed over exactly (fewer contacts than dofs)
    assert re.info["handover"]["history_error"] <= 1e-12


@needs_engine
def test_the_contact_bookkeeping_adds_up(handed):
    re = handed
    closed = int(np.count_nonzero(re.start.state != micro.friction.OPEN))
    assert len(re.kept) + len(re.lost) == closed
    assert len(re.kept) + len(re.gained) == re.solution.contacts.n_contacts
    rows = {tuple(r) for r in re.kept}
    assert rows.isdisjoint({tuple(r) for r in re.lost}) and rows.isdisjoint({tuple(r) for r in re.gained})
    # the kept and gained are the solution's contacts, as rows (i, j) and (i, -1 - side)
    ct = re.solution.contacts
    have = {(int(i), int(j) if s < 0 else -1 - int(s)) for i, j, s in zip(ct.i, ct.j, ct.side)}
    assert have == rows | {tuple(r) for r in re.gained}


@needs_engine
def test_the_report_names_the_disks_that_rearranged(buckling, handed):
    pk, _ = buckling
    re = handed
    start = pk.positions + re.start.displacements
    dist = np.hypot(*(re.solution.network.positions - start).T)
    np.testing.assert_allclose(re.distance, dist, atol=1e-12)
    assert np.array_equal(np.sort(re.moved), np.flatnonzero(dist > MOVED))
    assert np.all(np.diff(re.distance[re.moved]) <= 0)  # farthest first
    # the top row gives way: the loaded disk leaves its site, by more than a diameter
    assert re.moved[0] == pk.load_particle and re.distance[pk.load_particle] > 1.0
    # displacements are from the packing's rest, as in the quasi-static solution
    np.testing.assert_allclose(re.solution.network.positions - re.solution.displacements, pk.positions,
                               atol=1e-12)
    text = re.report()
    assert f"{len(re.moved)} disks moved" in text and "at rest under the full force" in text


def test_bad_input_is_refused_before_any_work(buckling):
    with pytest.raises(ValueError, match="refusal must be a micro.PackingInstabilityError"):
        rearrange(ValueError("not a refusal"))
    with pytest.raises(ValueError, match="carries no accepted state"):
        rearrange(micro.PackingInstabilityError("refused under gravity alone", [], 0.0, "mechanism"))
    pk, err = buckling
    with pytest.raises(ValueError, match="increments"):
        rearrange(err, increments=0)
    # a refusal with an accepted state, of a floor the engine does not have
    frictionless_floor = _refusal(pk, force=150.0, angle=5.0, increments=10, floor="frictionless")
    assert frictionless_floor.accepted is not None
    with pytest.raises(ValueError, match="floor='frictionless'"):
        rearrange(frictionless_floor)


def test_a_missing_engine_is_a_clear_error(buckling, monkeypatch):
    monkeypatch.setattr(engine, "_STATE", {"error": "the Python package 'lammps' is not installed (test)"})
    with pytest.raises(engine.EngineUnavailableError, match="lammps"):
        rearrange(buckling[1])


@needs_engine
def test_the_scene_key_hands_the_refused_load_over(tmp_path, capsys, handed):
    """`slab run frictional_dem` on the small packing with micro.on_instability = "engine":
    exit 0, the rearranged state written with its report (the same as micro.rearrange's),
    the force chains drawn with the moved disks."""
    from slab import cli, study

    small = ["--set", "micro.columns=12", "--set", "micro.rows=7", "--set", "micro.seed=0",
             "--set", "load.angle=5", "--set", "micro.on_instability=engine"]
    o = tmp_path / "run"
    code = cli.main(["run", "frictional_dem", *small, "--out", str(o), "--quiet"])
    _, errs = capsys.readouterr()
    assert code == 0 and "Traceback" not in errs, errs
    ds = study.read_result(o / "result.nc")
    assert float(ds["rearranged_from"]) == handed.start.info["load_factor"]
    assert float(ds["engine_at_rest"]) == 1.0 and float(ds["rearranged_load_factor"]) == 1.0
    assert int(ds["n_moved"]) == len(handed.moved) and int(ds["contacts_lost"]) == len(handed.lost)
    np.testing.assert_allclose(ds["particle_moved"].values, handed.distance, atol=1e-6)
    # compared as a load response, like any point (the rest's floor cells, its floor forces taken off)
    assert ds.attrs["compare_state"] == "response" and "disks moved" in ds.attrs["rearrangement"]
    rest = micro.solve(handed.start.network, force=0.0, angle=5.0, gravity=1.0, increments=1)
    x, fz = micro.load_response(handed.solution, rest).floor_forces()
    np.testing.assert_allclose(ds["x_contact"].values, x, atol=1e-9)
    np.testing.assert_allclose(ds["micro_floor_fz"].values, fz, atol=1e-6)
    # the force chains are the rearranged packing's (its contacts, where its disks are)
    np.testing.assert_allclose(ds["particle_x"].values, handed.solution.network.positions[:, 0], atol=1e-6)
    assert len(ds["bond_force"]) == handed.solution.network.n_bonds
    for stem in ("force_chains", "force_chains_centre", "floor_profile"):
        assert (o / f"{stem}.png").stat().st_size > 0 and (o / f"{stem}.pdf").stat().st_size > 0


@pytest.fixture(scope="module")
def poured():
    """A pour handed over below its buckling: the refusal forced by a tiny bound (3e-4 d)
    at 0.25 of 2 weights, taken on to the full force by the engine."""
    pk = micro.deposit(10, 6, seed=1, polydispersity=8e-3, friction=0.94, wall_friction=0.35)
    err = _refusal(pk, force=2.0, angle=90.0, increments=4, max_displacement=3e-4)
    return pk, err, rearrange(err, increments=2)


def _cells(x):
    # floor cells of sorted contacts: half-way to the neighbours, the outer ones symmetric
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


@needs_engine
def test_a_rearranged_response_is_the_total_less_the_rest_as_fields(buckling, handed):
    """The rearranged state's response (``micro.load_response`` of the engine's state and the
    packing's rest: other contacts, so fields, not contact-by-contact differences): its
    coarse-grained stress is the total's less the rest's to round-off, its floor force left of
    every boundary of the rest's floor cells is the total's less the rest's (each floor force
    spread over its cell), its floor lies in the original frame, and what has no difference
    per contact is refused by name."""
    from compare import contact_stress as cs

    pk, _ = buckling
    sol = handed.solution
    rest = micro.solve(pk, force=0.0, angle=5.0, increments=1)
    r = micro.load_response(sol, rest)
    assert isinstance(r, micro.RearrangedResponse) and r.network is pk and r.info["rearranged"]
    gx, gz = np.linspace(pk.left_wall, pk.right_wall, 29), np.linspace(0.3, 6.5, 17)
    total, at_rest = cs.coarse_grain_grid(sol, gx, gz, full=True), cs.coarse_grain_grid(rest, gx, gz, full=True)
    scale = np.abs(total).max()
    np.testing.assert_allclose(cs.coarse_grain_grid(r, gx, gz, full=True), total - at_rest, rtol=0, atol=1e-12 * scale)
    xf = np.linspace(pk.left_wall, pk.right_wall, 61)
    np.testing.assert_allclose(cs.floor_stress(r, xf), cs.floor_stress(sol, xf) - cs.floor_stress(rest, xf),
                               rtol=0, atol=1e-12 * scale)
    # the floor: the rest's contacts, the loaded state's forces gathered on their cells
    x, fz = r.floor_forces()
    x1, f1 = sol.floor_forces()
    x0, f0 = rest.floor_forces()
    assert np.array_equal(x, x0)
    # in the original frame: the bottom row stays put (to 0.1 d) while the loaded disk rolled away
    assert handed.distance[pk.load_particle] > 1.0
    assert np.abs(x1[:, None] - x0[None, :]).min(axis=1).max() <= MOVED
    c1 = _cells(x1)
    frac = np.clip((0.5 * (x0[1:] + x0[:-1])[:, None] - c1[None, :-1]) / np.diff(c1)[None, :], 0.0, 1.0)
    left_total = frac @ f1  # the loaded state's floor force left of each inner boundary of the rest's cells
    F = 150.0
    np.testing.assert_allclose(np.cumsum(fz)[:-1], left_total - np.cumsum(f0)[:-1], rtol=0, atol=1e-12 * F)
    assert np.sum(fz) == pytest.approx(np.sum(f1) - np.sum(f0), abs=1e-12 * F)
    # per disk: balanced as both states are
    assert np.abs(r.net_forces()).max() <= 10 * FORCE_TOL + 1e-9 * F
    np.testing.assert_allclose(r.displacements, sol.displacements - rest.displacements, atol=0)
    for name in ("bond_forces", "contact_normal_forces", "state"):
        with pytest.raises(ValueError, match=f"{name}: a state rearranged in the engine"):
            getattr(r, name)
    # the rest of another packing is refused
    other = micro.solve(micro.hexagonal_packing(12, 7, seed=1), force=0.0, angle=5.0, increments=1)
    with pytest.raises(ValueError, match="rest: its (disks|positions)"):
        micro.load_response(sol, other)


@needs_engine
def test_a_hand_over_that_moved_nothing_responds_as_the_quasi_static_solve(poured):
    """Where the engine moved nothing (a pour handed over below its buckling), the rearranged
    response is the quasi-static full-load solve's response: floor force per contact within the
    geometric bound of the linear model, ``2 (|f_0| + F) |u|`` (the engine's forces are
    ``kn`` times the overlaps of the displaced disks), plus the engine's rest tolerance; the
    coarse-grained stress within that bound relative to the load."""
    from compare import contact_stress as cs

    pk, _, re = poured
    assert re.at_rest and len(re.moved) == 0
    F = 2.0
    rest = micro.solve(pk, force=0.0, angle=90.0, increments=1)
    qs = micro.solve(pk, force=F, angle=90.0, increments=4)
    r_engine, r_qs = micro.load_response(re.solution, rest), micro.load_response(qs, rest)
    assert isinstance(r_engine, micro.RearrangedResponse) and not isinstance(r_qs, micro.RearrangedResponse)
    bound = 2 * (float(np.abs(pk.normal_forces).max()) + F) * float(np.hypot(*qs.displacements.T).max())
    x_e, f_e = r_engine.floor_forces()
    x_q, f_q = r_qs.floor_forces()
    assert np.array_equal(x_e, x_q)
    assert np.abs(f_e - f_q).max() <= bound + 10 * FORCE_TOL
    gx, gz = np.linspace(pk.left_wall, pk.right_wall, 31), np.linspace(0.5, 5.0, 15)
    s_e, s_q = cs.coarse_grain_grid(r_engine, gx, gz), cs.coarse_grain_grid(r_qs, gx, gz)
    assert np.linalg.norm(s_e - s_q) <= bound / F * np.linalg.norm(s_q)


@needs_engine
def test_a_poured_packing_is_handed_over_as_the_solver_left_it(poured):
    """A packing the engine made rests on its overlaps: handed over at a refusal forced by a
    tiny bound, the engine's forces in the state set are the solver's to the geometric bound
    of the linear model, ``2 (|f_0| + F) |u|`` (``micro.relax``), and nothing rearranges."""
    pk, err, re = poured
    assert err.cause == "bound" and err.load_factor > 0
    u = float(np.hypot(*re.start.displacements.T).max())
    f0 = float(np.abs(pk.normal_forces).max())
    h = re.info["handover"]
    assert h["unmatched"] == 0 and h["extra"] == 0 and h["history_error"] <= 1e-12 * np.abs(pk.tangential_displacement).max()
    assert 0 < h["force_change"] <= 2 * (f0 + 2.0 * err.load_factor) * u + 10 * FORCE_TOL
    assert re.at_rest and len(re.moved) == 0 and len(re.lost) == len(re.gained) == 0
    assert np.abs(re.solution.net_forces()).max() <= 10 * FORCE_TOL


@needs_engine
def test_no_rest_is_said_never_a_silent_partial_state(buckling, monkeypatch):
    """A level that does not come to rest ends the ramp: the last level at rest is returned with
    ``at_rest`` False, the reason and a warning; without any level at rest, NotAtRestError."""
    err = buckling[1]
    with pytest.raises(micro.NotAtRestError, match="hand-over level"):
        rearrange(err, max_steps=1, check_every=100)
    from micro import relax

    real, calls = relax._load_level, []

    def fail_on_the_second_level(*args, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise micro.NotAtRestError("the motion does not decay (test)", "no decay", 0, 1.0, 1.0, 0)
        return real(*args, **kw)

    monkeypatch.setattr(relax, "_load_level", fail_on_the_second_level)
    with pytest.warns(micro.RearrangementWarning, match="found no rest under the full force"):
        re = rearrange(err, increments=2)
    assert not re.at_rest and "did not come to rest" in re.reason and "does not decay" in re.reason
    assert re.load_factor == err.load_factor and len(re.levels) == 1
    assert "NOT at rest" in repr(re)
    assert np.abs(re.solution.net_forces()).max() <= 10 * FORCE_TOL  # the state returned is at rest


@needs_engine
def test_floor_positions_are_in_the_slabs_frame_when_the_loaded_disk_rolled_away(buckling, handed):
    """The loaded disk rolls off along the top row; positions along the floor stay measured
    from where the force was first applied (its rest position), as the continuum's and the
    quasi-static solution's are: measured from the disk, the floor of the 80 x 29 packing at
    15 degrees was drawn over [-3.3, 0] h against the continuum's [-1.6, 1.6] h."""
    pk, _ = buckling
    sol = handed.solution
    lp = sol.load_particle
    assert abs(sol.displacements[lp, 0]) > 1.0  # the disk has rolled away
    np.testing.assert_allclose(sol.rest_positions, pk.positions, atol=1e-12)
    x, fz = sol.floor_forces()
    _, pts, f = sol.boundary_contacts()
    on_floor = np.isclose(pts[:, 1], pk.floor_z)
    np.testing.assert_allclose(x, np.sort(pts[on_floor, 0]) - pk.positions[lp, 0], atol=1e-12)
    # the floor is under the whole slab, from wall to wall about the load point
    x0 = pk.positions[lp, 0]
    assert pk.left_wall - x0 <= x.min() < pk.left_wall - x0 + 1.0
    assert pk.right_wall - x0 - 1.0 < x.max() <= pk.right_wall - x0
    assert np.sum(fz) == pytest.approx(np.sum(f[on_floor, 1]) * -1.0, rel=1e-12)


def test_the_scene_key_says_why_a_refusal_without_an_accepted_state_is_not_handed_over(tmp_path, capsys):
    """A frictionless packing is solved at once: its refusal has no accepted state; asked for
    the engine, the run says so (the refusal alone read as if the key had been ignored)."""
    from slab import cli

    small = ["--set", "micro.columns=12", "--set", "micro.rows=7", "--set", "micro.seed=0", "--set", "load.angle=5",
             "--set", "micro.on_instability=engine", "--set", "micro.solve_frictionless=true"]
    code = cli.main(["run", "frictional_dem", *small, "--out", str(tmp_path / "run"), "--quiet"])
    _, errs = capsys.readouterr()
    assert code == 2 and "Traceback" not in errs
    assert "beyond max_displacement" in errs and "on_instability='engine' not used" in errs
    assert "frictionless solve takes the load at once" in errs
