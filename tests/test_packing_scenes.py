"""Packings in scenes: the packing file and its cache, the scene rules of a packing,
``slab run`` of a packing (tangential forces, rotations, the asymmetric stress, strong
forces) and seed ensembles (means and standard errors)."""

import dataclasses
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

import compare
import micro
from compare import ensemble, pipeline
from compare import force_chains as fc
from compare.force_chains import strong_force_fraction
from slab import cli, scene, study
from slab.crossover import crossover_scene
from slab.plan import make_plan
from slab.run import execute, figures

HEX = """
[scene]
name = "hex"
models = ["continuum", "micro"]
outputs = ["floor_profile", "bulk_fields", "force_chains", "strong_forces"]
[micro]
kind = "packing"
protocol = "hexagonal"
columns = 15
rows = 7
polydispersity = 0.008
friction = 0.94
wall_friction = 0.35
[load]
magnitude = 10.0
gravity = 1.0
[compare]
grid = [13, 7]
"""


def err(text):
    with pytest.raises(scene.SceneError) as info:
        scene.loads(text, source="bad.toml")
    return info.value


@pytest.fixture(autouse=True)
def packing_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(pipeline.PACKING_CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def same_packing(a, b):
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == np.asarray(y).dtype and np.array_equal(x, y), f.name
        else:
            assert x == y, f.name


# ----------------------------------------------------------------------------- the file, the cache
def test_packing_file_round_trip(tmp_path):
    pk = micro.hexagonal_packing(9, 5, seed=3)
    back = micro.Packing.load(pk.save(tmp_path / "pk.npz"))
    same_packing(pk, back)
    # the loaded packing solves to the same state
    a = micro.solve(pk, force=5.0, increments=2)
    b = micro.solve(back, force=5.0, increments=2)
    assert np.array_equal(a.bond_forces, b.bond_forces)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="not a packing file"):
        micro.Packing.load(tmp_path / "other.npz")
    with pytest.raises(ValueError, match="path must end in .npz"):
        pk.save(tmp_path / "pk.txt")


def test_engine_packings_are_made_once_per_parameters(monkeypatch, packing_cache):
    made = []

    def fake_deposit(columns, rows, seed=None, **kw):  # the engine, counted
        made.append(seed)
        return micro.hexagonal_packing(columns, rows, seed=seed, friction=kw["friction"])

    monkeypatch.setattr(micro, "deposit", fake_deposit)
    plan = pipeline.PackingPlan("deposit", 9, 5, friction=0.5, seed=2)
    first = plan.build()
    again = plan.build()
    assert made == [2]
    same_packing(first, again)
    # a solve option is not a new packing; another seed is
    nf = dataclasses.replace(plan, solve_frictionless=True)
    assert nf.key() == plan.key()
    same_packing(nf.build(), first)
    assert made == [2]
    dataclasses.replace(plan, seed=3).build()
    assert made == [2, 3]
    # a damaged cache file is made again, never read half
    (path,) = [p for p in packing_cache.glob("*.npz") if plan.key() in p.name]
    path.write_bytes(b"garbage")
    plan.build()
    assert made == [2, 3, 2]
    monkeypatch.setenv(pipeline.PACKING_CACHE_ENV, "off")
    plan.build()
    assert made == [2, 3, 2, 2]
    # a new revision of the pour protocol is a new packing: the cached one is not served
    monkeypatch.setenv(pipeline.PACKING_CACHE_ENV, str(packing_cache))
    plan.build()
    assert made == [2, 3, 2, 2]
    monkeypatch.setattr(micro.deposition, "PROTOCOL_REVISION", micro.deposition.PROTOCOL_REVISION + 1)
    plan.build()
    assert made == [2, 3, 2, 2, 2]


@pytest.mark.parametrize("kw, words", [
    (dict(protocol="pour"), "protocol"),
    (dict(kt=7000.0), "kt"),
    (dict(kt=-1.0), "kt"),
    (dict(protocol="hexagonal", polydispersity=0.2), "polydispersity"),
    (dict(pressure=400.0), "pressure"),
    (dict(seed=-1), "seed"),
])
def test_packing_plan_refuses_bad_parameters(kw, words):
    with pytest.raises(ValueError, match=words):
        pipeline.PackingPlan(**{"columns": 9, "rows": 5, **kw})


def test_frictionless_solve_of_a_frictional_packing():
    """micro.solve(pk, friction=0, wall_friction=0) is the solve of the same disks made
    without friction (the hexagonal packing rests on normal forces alone, so both start
    from the same state), and the scene's micro.solve_frictionless runs it."""
    kw = dict(columns=11, rows=5, polydispersity=0.008, seed=4)
    fr = micro.hexagonal_packing(friction=0.94, wall_friction=0.35, **kw)
    ref = micro.solve(micro.hexagonal_packing(friction=0.0, wall_friction=0.0, **kw), force=10.0, gravity=1.0)
    sol = micro.solve(fr, force=10.0, gravity=1.0, friction=0.0, wall_friction=0.0)
    assert sol.info["friction"] == 0.0 and sol.info["wall_friction"] == 0.0
    np.testing.assert_allclose(sol.bond_forces, ref.bond_forces, rtol=0, atol=1e-12 * 10.0)
    assert not np.any(sol.tangential_forces) and not np.any(sol.rotations)
    # with its friction the same packing carries tangential forces
    assert np.count_nonzero(micro.solve(fr, force=10.0, gravity=1.0, increments=2).tangential_forces) > 0
    for name in ("friction", "wall_friction"):
        with pytest.raises(ValueError, match=name):
            micro.solve(fr, force=10.0, **{name: -0.1})
    sc = scene.loads(HEX.replace("columns = 15\nrows = 7", "columns = 11\nrows = 5\nseed = 4\n"
                                                           "solve_frictionless = true"))
    assert sc.micro.solve_frictionless
    run = pipeline.run(dataclasses.replace(make_plan(sc).pairing, continuum=None, grid=None, measures=()))
    np.testing.assert_allclose(run.sol.bond_forces, ref.bond_forces, rtol=0, atol=1e-12 * 10.0)


POURED = """
[scene]
name = "poured"
models = ["micro"]
outputs = ["force_chains"]
[micro]
kind = "packing"
protocol = "deposit"
columns = 10
rows = 6
polydispersity = 0.1
friction = 0.5
wall_friction = 0.35
seed = 7
increments = 2
gaps = 0.1
[load]
magnitude = 1.0
angle = 60.0
gravity = 1.0
"""


@pytest.mark.skipif(not micro.engine.available(), reason="LAMMPS (extra 'lammps') cannot be loaded")
def test_gaps_in_a_scene_are_the_solves_near_contacts():
    """micro.gaps in a scene is micro.solve(pk, gaps=...) of the same cached packing: the
    same state bit for bit, with the near pairs among its contacts (which it needs: without
    them the load finds no static state); 0 (the default) leaves the scene's content (and
    hash) as before the key; refused by name for a lattice and out of [0, 1]."""
    sc = scene.loads(POURED)
    assert sc.micro.gaps == 0.1
    plan = make_plan(sc)
    assert plan.micro.gaps == 0.1 and plan.micro.key() == dataclasses.replace(plan.micro, gaps=0.0).key()
    assert any(s.part == "near contacts" and s.built for s in plan.steps)
    run = pipeline.run(dataclasses.replace(plan.pairing, continuum=None, grid=None, measures=()))
    pk = plan.micro.build()
    ref = micro.solve(pk, force=1.0, angle=60.0, gravity=1.0, increments=2, gaps=0.1)
    assert len(ref.network.bonds) > len(pk.bonds)  # near pairs joined the solve
    for name in ("bond_forces", "tangential_forces", "displacements", "rotations"):
        assert np.array_equal(getattr(run.sol, name), getattr(ref, name)), name
    assert np.array_equal(run.sol.network.bonds, ref.network.bonds)
    # without the key the solve has the resting contacts only, and with them alone this
    # packing has no static state at F = 1 (its top rests on arches over the gaps)
    plain = scene.loads(POURED.replace("gaps = 0.1\n", ""))
    assert "gaps" not in plain.data["micro"]
    assert plain.content_hash() == scene.loads(POURED.replace("gaps = 0.1", "gaps = 0.0")).content_hash()
    with pytest.raises(micro.PackingInstabilityError):
        pipeline.run(dataclasses.replace(make_plan(plain).pairing, continuum=None, grid=None, measures=()))
    e = err(POURED.replace("gaps = 0.1", "gaps = 1.5"))
    assert e.key == "micro.gaps"
    e = err("[scene]\nmodels = [\"micro\"]\noutputs = [\"force_chains\"]\n[micro]\nrows = 4\ngaps = 0.1\n")
    assert e.key == "micro.gaps" and "micro.kind = 'packing'" in str(e)
    with pytest.raises(ValueError, match="gaps"):
        pipeline.PackingPlan(columns=9, rows=5, gaps=-0.1)


# ----------------------------------------------------------------------------- scene rules
@pytest.mark.parametrize("edit, key, words", [
    (("protocol = \"hexagonal\"", "protocol = \"hexagonal\"\ndisorder = 0.1"), "micro.disorder",
     "only used with micro.kind = 'lattice'"),
    (("[micro]", "[material]\nK1 = 1.0\n[micro]"), "material", "no [material]"),
    (("[load]", "[floor]\nkind = \"winkler\"\nkn = 3.0\n[load]"), "floor.kind", "rigid or frictionless"),
    (("[load]", "[slab]\nwalls = \"clamped\"\n[load]"), "slab.walls", "roller"),
    (("gravity = 1.0", "gravity = 1.0\ntop_force = 1.0"), "load.top_force", "no continuum counterpart"),
    (("magnitude = 10.0", "magnitude = 0.0"), "load.magnitude", "without a load.top_force"),
    (("protocol = \"hexagonal\"", "protocol = \"deposit\"\npressure = 3.0"), "micro.pressure", "'compress'"),
    (("columns = 15\n", ""), "micro.columns", "required"),
    (("magnitude = 10.0\ngravity = 1.0", "kind = \"rest\""), "load.kind", "no continuum counterpart"),
    (("[load]", "[load]\nkind = \"rest\""), "load.magnitude", "a packing at rest carries its own load"),
])
def test_packing_scene_rules(edit, key, words):
    e = err(HEX.replace(*edit))
    assert e.key == key and words in str(e)


def test_rest_is_for_packings():
    e = err("[scene]\nmodels = [\"micro\"]\noutputs = [\"force_chains\"]\n[micro]\nrows = 4\n[load]\nkind = \"rest\"\n")
    assert e.key == "load.kind" and "micro.kind = 'packing'" in str(e)


def test_lattice_keys_of_a_packing_are_refused_and_lattices_unchanged():
    e = err("[scene]\nmodels = [\"micro\"]\noutputs = [\"force_chains\"]\n[micro]\nrows = 4\nfriction = 0.5\n")
    assert e.key == "micro.friction" and "micro.kind = 'packing'" in str(e)
    # a lattice's normalised content has no packing keys (its content hash is as before packings)
    lat = scene.load(scene.bundled_scenes_dir() / "isotropic_rigid.toml")
    assert "kind" not in lat.data["micro"] and "friction" not in lat.data["micro"]
    assert "top_force" not in lat.data["load"]
    pk = scene.loads(HEX)
    assert pk.material is None and "material" not in pk.data and pk.micro.is_packing
    # a packing's crossover grows the packing (tests/test_cosserat_scenes.py)
    xs = crossover_scene(pk)
    assert xs.micro.is_packing and xs.outputs == ("floor_profile", "bulk_fields")


def test_bundled_paper_scenes():
    a = scene.load(scene.bundled_scenes_dir() / "frictionless_polydisperse.toml")
    assert a.micro.is_packing and a.micro.polydispersity == 0.1 and a.micro.friction == 0.0
    assert a.load.kind == "rest" and a.micro.protocol == "compress" and len(a.study.seeds) >= 20
    b = scene.load(scene.bundled_scenes_dir() / "frictional_dem.toml")
    # the paper's packing as the triangular crystal it is in effect (the poured one is one key away)
    assert b.micro.protocol == "hexagonal"
    assert (b.micro.columns, b.micro.rows, b.micro.kn, b.micro.kt) == (80, 29, 6000.0, 3000.0)
    assert (b.micro.friction, b.micro.wall_friction, b.micro.polydispersity) == (0.94, 0.35, 0.008)
    assert dict(b.study.sweep)["load.angle"] == (90.0, 75.0, 60.0, 45.0, 30.0, 15.0)
    # the six angles are one packing: one cache key
    keys = {make_plan(b.with_values({"load.angle": t})).micro.key() for t in (90.0, 15.0)}
    assert len(keys) == 1


# ----------------------------------------------------------------------------- slab run
def test_frictional_dem_scene_runs_and_its_sweep_reports_15_degrees(tmp_path, capsys):
    """The bundled scene on a smaller packing (20 x 9, F = 200 weights: its 15 degrees is refused
    at 0.75 F as the 80 x 29's is at 0.8 F): `slab run` exits 0 with the load carried, and
    `slab sweep` over 90 and 15 degrees reports the 15 degree point as failed, with the reason."""
    small = ["--set", "micro.columns=20", "--set", "micro.rows=9", "--set", "load.magnitude=200"]
    o = tmp_path / "run"
    code = cli.main(["run", "frictional_dem", *small, "--out", str(o), "--quiet"])
    _, errs = capsys.readouterr()
    assert code == 0 and "Traceback" not in errs, errs
    ds = study.read_result(o / "result.nc")
    # the floor and the walls carry the force and the weight (the whole packing balanced)
    pk = micro.hexagonal_packing(20, 9, seed=1)
    sol = micro.solve(pk, force=200.0, angle=90.0, increments=10)
    _, _, f = sol.boundary_contacts()
    np.testing.assert_allclose(f.sum(axis=0), [0.0, 200.0 + pk.weight.sum()], rtol=1e-10, atol=1e-8)
    # what the run wrote is the load response of that solve: the floor's share of the force, the
    # walls (friction 0.35) holding the rest
    rest = micro.solve(pk, force=0.0, angle=90.0)
    floor = float(sol.floor_forces()[1].sum() - rest.floor_forces()[1].sum())
    assert float(ds["floor_force_micro"]) == pytest.approx(floor, rel=1e-9)
    assert -200.0 < floor < -0.5 * 200.0
    for stem in ("floor_profile", "force_chains", "force_chains_centre", "strong_fraction"):
        assert (o / f"{stem}.png").stat().st_size > 0 and (o / f"{stem}.pdf").stat().st_size > 0
    code = cli.main(["sweep", "frictional_dem", *small, "--param", "load.angle=90,15", "--jobs", "1",
                     "--out", str(tmp_path / "sweep"), "--quiet"])
    _, errs = capsys.readouterr()
    assert code == 1 and "1 of 2 points failed deterministically" in errs and "load.angle=15" in errs, errs
    assert "PackingInstabilityError" in errs and "is balanced (the solver converged)" in errs
    assert "beyond max_displacement=0.1" in errs and "states up to 0.7 of the load were accepted" in errs
    assert "Traceback" not in errs


def test_a_refused_point_on_the_process_pool_is_reported_not_a_dead_worker(tmp_path, capsys):
    """The sweep's default path (a pool of workers): the refusal of 15 degrees comes back from
    its worker as the error it is (it did not pickle, and the pool reported a dead worker and
    saved no point), and the other point is saved."""
    small = ["--set", "micro.columns=20", "--set", "micro.rows=9", "--set", "load.magnitude=200"]
    code = cli.main(["sweep", "frictional_dem", *small, "--param", "load.angle=90,15", "--jobs", "2",
                     "--out", str(tmp_path / "sweep"), "--quiet"])
    _, errs = capsys.readouterr()
    assert code == 1 and "1 of 2 points failed deterministically" in errs and "load.angle=15" in errs, errs
    assert "PackingInstabilityError" in errs and "beyond max_displacement=0.1" in errs
    assert "worker process died" not in errs and len(list((tmp_path / "sweep" / "points").glob("p-*.nc"))) == 1


def test_run_of_a_frictional_packing(tmp_path):
    sc = scene.loads(HEX)
    res = execute(make_plan(sc))
    ds, paired = res.dataset, res.paired
    sol = paired.sol
    assert isinstance(sol.network, micro.Packing) and sol.info["residual"] < 1e-10
    # tangential forces and rotations are written, and they are the solve's
    assert np.array_equal(ds["bond_tangential"].values, sol.tangential_forces)
    assert np.array_equal(ds["particle_rotation"].values, sol.rotations)
    assert np.count_nonzero(ds["bond_tangential"].values) > 0
    assert float(ds["max_rotation"]) == pytest.approx(np.abs(sol.rotations).max())
    assert float(ds["max_rotation_far"]) <= float(ds["max_rotation"])
    # the asymmetric stress: sxz and szx of the grid are the full tensor at those points, of
    # the state laid on the continuum (a packing's default: its load response)
    assert ds.attrs["compare_state"] == "response"
    X, Z = np.meshgrid(ds["gx"].values, ds["gz"].values + paired.z0)
    full = compare.coarse_grain(paired.compared, np.column_stack([X.ravel(), Z.ravel()]), width=1.0, full=True)
    np.testing.assert_allclose(ds["micro_stress"].sel(component="sxz").values.ravel(), full[:, 0, 1],
                               rtol=1e-10, atol=1e-12 * np.abs(full).max())
    np.testing.assert_allclose(ds["micro_stress_szx"].values.ravel(), full[:, 1, 0], rtol=1e-10,
                               atol=1e-12 * np.abs(full).max())
    assert np.abs(full[:, 0, 1] - full[:, 1, 0]).max() > 1e-6 * np.abs(full).max()
    # balance of the particles above every cut: crossing contacts + walls carry the load
    np.testing.assert_allclose(ds["total_fraction"] + ds["wall_fraction"], 1.0, atol=1e-9)
    assert np.isclose(float(ds["direction_strong"].sum()), 1.0)
    paths = {p.name for p in figures(ds, tmp_path, sc.name)}
    assert {"force_chains_centre.png", "strong_fraction.png", "strong_directions.png",
            "floor_profile.png", "bulk_fields.png"} <= paths


def test_strong_directions_of_the_forces_themselves():
    """of="force": without friction the contact forces lie along the lines of centres (the
    two histograms agree); with it the tangential forces turn them off the lattice directions."""
    pk = micro.hexagonal_packing(15, 7, seed=2)
    fl = micro.solve(pk, force=10.0, gravity=1.0, friction=0.0, wall_friction=0.0)
    a, b = fc.strong_directions(fl), fc.strong_directions(fl, of="force")
    np.testing.assert_allclose(b.strong, a.strong, atol=1e-12)
    fr = micro.solve(pk, force=10.0, angle=60.0, gravity=1.0, increments=4)
    c, f = fc.strong_directions(fr, bins=180), fc.strong_directions(fr, bins=180, of="force")
    assert np.abs(f.strong - c.strong).max() > 0.01
    # the lines of centres of a near crystal are the lattice directions; the forces leave them
    lattice = (0.0, 60.0, -60.0)
    assert c.share_near(lattice, tolerance=0.5) == pytest.approx(1.0, abs=1e-12)
    assert f.share_near(lattice, tolerance=0.5) < 0.99
    with pytest.raises(ValueError, match="of"):
        fc.strong_directions(fr, of="normal")


def test_top_force_of_a_frictionless_packing():
    sc = scene.loads(HEX.replace('models = ["continuum", "micro"]', 'models = ["micro"]')
                     .replace('"bulk_fields", ', "")
                     .replace("friction = 0.94\nwall_friction = 0.35", "friction = 0.0\nwall_friction = 0.0")
                     .replace("magnitude = 10.0\ngravity = 1.0", "magnitude = 0.0\ntop_force = 2.0"))
    res = execute(make_plan(sc))
    sol = res.paired.sol
    pk = sol.network
    # the load is the top force alone: the floor and walls carry the number of top disks times it
    assert res.dataset.attrs["solver"].startswith("micro:")
    assert sol.external_forces[:, 1].sum() == pytest.approx(-2.0 * len(pk.top_particles), rel=1e-12)
    ff = strong_force_fraction(sol)
    np.testing.assert_allclose(ff.total + ff.wall, 1.0, atol=1e-9)


def test_packing_at_rest():
    """load.kind = "rest": the packing's own resting forces (no solve), balanced by the
    floor and walls cut by cut."""
    sc = scene.loads(HEX.replace('models = ["continuum", "micro"]', 'models = ["micro"]')
                     .replace('"bulk_fields", ', "").replace("magnitude = 10.0\ngravity = 1.0", 'kind = "rest"'))
    res = execute(make_plan(sc))
    sol, ds = res.paired.sol, res.dataset
    pk = sol.network
    np.testing.assert_array_equal(sol.bond_forces, pk.normal_forces)
    np.testing.assert_array_equal(sol.tangential_forces, pk.tangential_forces)
    # its load is its weight; the floor carries nearly all of it (the walls some, by friction),
    # and per cut the crossing contacts and the walls carry all of it
    assert sol.external_forces[:, 1].sum() == pytest.approx(-pk.gravity * float(np.sum(pk.weight)), rel=1e-12)
    assert -float(np.sum(sol.floor_forces()[1])) == pytest.approx(float(np.sum(pk.weight)) * pk.gravity, rel=0.02)
    np.testing.assert_allclose(ds["total_fraction"] + ds["wall_fraction"], 1.0, atol=1e-9)
    assert float(ds["max_rotation"]) == 0.0 and np.isnan(float(ds["max_rotation_x"]))


def test_even_columns_pair_with_the_continuum():
    """A packing's loaded particle sits off the middle of its walls (even columns): the
    floor contacts beyond the centred equivalent slab are left out of err_floor."""
    sc = scene.loads(HEX.replace("columns = 15\nrows = 7", "columns = 12\nrows = 4")
                     .replace('"bulk_fields", "force_chains", "strong_forces"', "")
                     .replace("[compare]\ngrid = [13, 7]\n", ""))
    res = pipeline.run(make_plan(sc).pairing)
    d = res.distances["err_floor"]
    assert np.all(np.abs(d.data["x"]) <= 0.5 * res.slab.width) and 0 < d.value < 1


# ----------------------------------------------------------------------------- ensembles
def test_mean_profiles_on_shifted_grids():
    xs = [np.linspace(-5, 5, 21), np.linspace(-4.5, 5.5, 17), np.linspace(-6, 4.8, 40)]
    line = [2.0 * x + 1.0 for x in xs]
    pm = ensemble.mean_profiles(xs, line)
    assert pm.x.min() >= -4.5 and pm.x.max() <= 4.8 and pm.n == 3
    np.testing.assert_allclose(pm.mean, 2.0 * pm.x + 1.0, atol=1e-12)  # linear interpolation is exact
    np.testing.assert_allclose(pm.stderr, 0.0, atol=1e-12)
    pm = ensemble.mean_profiles(xs[:2], [np.ones(21), -np.ones(17)])
    np.testing.assert_allclose(pm.mean, 0.0, atol=1e-15)
    np.testing.assert_allclose(pm.std, math.sqrt(2.0))
    np.testing.assert_allclose(pm.stderr, 1.0)
    with pytest.raises(ValueError, match="no range in common"):
        ensemble.mean_profiles([np.array([0.0, 1.0]), np.array([2.0, 3.0])], [np.zeros(2), np.zeros(2)])


def test_seed_sweep_of_packings_gives_means_and_standard_errors(tmp_path):
    sc = scene.loads(HEX.replace('"bulk_fields", ', ""))
    points = study.expand(sc, seeds=[0, 1, 2])
    res = study.run(points, tmp_path / "sweep", jobs=1, quiet=True, base=sc)
    ens = res.ensemble
    assert (tmp_path / "sweep" / "ensemble.nc").exists()
    assert {"ensemble_strong_fraction.png", "ensemble_floor_profile.png"} <= {p.name for p in res.figures}
    # against the per-point files, averaged here independently (hexagonal packings share the grid)
    per = [study.read_result(tmp_path / "sweep" / "points" / p.filename) for p in points]
    order = np.argsort(per[0]["cut_depth"].values)  # the ensemble's grid runs down from the top
    np.testing.assert_allclose(ens["cut_depth"].values, per[0]["cut_depth"].values[order])
    S = np.array([ds["strong_fraction"].values[order] for ds in per])
    np.testing.assert_allclose(ens["strong_fraction_mean"].values, S.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(ens["strong_fraction_stderr"].values, S.std(axis=0, ddof=1) / math.sqrt(3),
                               rtol=1e-10, atol=1e-15)
    Fp = np.array([ds["micro_floor_szz"].values for ds in per])
    np.testing.assert_allclose(ens["micro_floor_szz_mean"].values, Fp.mean(axis=0), rtol=1e-12)
    m = np.array([float(ds["strong_fraction_mean"]) for ds in per])
    assert float(ens["strong_fraction_mean_ensemble_mean"]) == pytest.approx(m.mean())
    assert float(ens["strong_fraction_mean_ensemble_stderr"]) == pytest.approx(m.std(ddof=1) / math.sqrt(3))
    # the realisations differ (their radii do), so the standard error is not zero
    assert float(ens["micro_floor_szz_stderr"].max()) > 0


# ----------------------------------------------------------------------------- the example
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper_packings.py"


def test_paper_packings_example(tmp_path):
    spec = importlib.util.spec_from_file_location("paper_packings_example", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(["--small", "--out", str(tmp_path)])
    fl = out["frictionless"]["ensemble"]
    # the packings at rest are the engine's (LAMMPS relaxes to force_tol = 1e-5 of the mean
    # contact force), so each cut balances to that, not to round-off
    np.testing.assert_allclose(fl["total_fraction"].values + fl["wall_fraction"].values, 1.0, atol=1e-5)
    assert out["frictionless"]["failed"] == {} and out["frictionless"]["n"] == 3  # --small: 3 packings
    assert 0.3 < out["frictionless"]["mean"] < 1.0
    fr = out["frictional"]
    (row,) = fr["rows"]
    # a near crystal at 90 degrees: strong chains along the lattice directions, not +-30
    assert row["strong_share_lattice"] > 0.9 and row["strong_share_30"] < 0.05
    # at 90 degrees friction changes the total floor profile little (the weight's pressure is the
    # same in both), the response to the force much more (tests/test_frictional_response.py)
    diff = fr["floor_difference"]
    assert diff["total"] < 0.1 and diff["response"] > 3 * diff["total"]
    # the paper's frictionless model (linear springs on the perfect lattice) is the closer one
    assert diff["harmonic"] < 0.5 * diff["response"]
    for name in ("frictional/directions_frictional_vs_frictionless.png",
                 "frictional/floor_frictional_vs_frictionless.png", "frictional/angle_90/force_chains_centre.png",
                 "frictionless/ensemble_strong_fraction.png"):
        assert (tmp_path / name).stat().st_size > 5000
