"""The ``slab`` command line on tiny scenes: bad input (exit code 2, one line), model
only what a scene requires, run / sweep / crossover / tradeoff outputs, Dask."""

import json
import socket
import time

import numpy as np
import pandas as pd
import pytest

from slab import cli, plan, scene, study

MICRO_ONLY = """
[scene]
name = "tiny-micro"
models = ["micro"]
outputs = ["floor_profile"]
[micro]
rows = 4
"""

BOTH_FLOOR = """
[scene]
name = "tiny-both"
models = ["continuum", "micro"]
outputs = ["floor_profile"]
[micro]
rows = 4
[continuum]
method = "fe"
order = 1
resolution = 0.5
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def slab(argv, capsys):
    code = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# ----------------------------------------------------------------------------- bad input
def test_scene_typo_exit_2_one_line_naming_file_and_key(tmp_path, capsys):
    p = write(tmp_path, MICRO_ONLY.replace("rows = 4", "rows = 4\nrowz = 5"))
    code, out, err = slab(["run", p, "--out", tmp_path / "o"], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert str(p) in err and "micro.rowz" in err and "did you mean 'micro.rows'" in err


@pytest.mark.parametrize("line, key", [('rows = "4"', "micro.rows"), ("rows = 0", "micro.rows"),
                                       ("rows = 4\nseed = -1", "micro.seed")])
def test_scene_type_and_range_errors_exit_2(tmp_path, capsys, line, key):
    p = write(tmp_path, MICRO_ONLY.replace("rows = 4", line))
    code, _, err = slab(["run", p, "--plan"], capsys)
    assert code == 2 and key in err and "allowed" in err and err.count("\n") == 1


def test_sweep_without_values_and_unwritable_out(tmp_path, capsys):
    p = write(tmp_path, MICRO_ONLY)
    code, _, err = slab(["sweep", p, "--param", "micro.rows=", "--out", tmp_path / "o"], capsys)
    assert code == 2 and "micro.rows" in err and "at least one value" in err
    code, _, err = slab(["sweep", p, "--out", tmp_path / "o"], capsys)
    assert code == 2 and "nothing to sweep" in err
    code, _, err = slab(["sweep", p, "--param", "micro.rowz=3,4", "--out", tmp_path / "o"], capsys)
    assert code == 2 and "'micro.rows'" in err
    blocker = write(tmp_path, "x", "file")
    code, _, err = slab(["run", p, "--out", blocker / "sub", "--quiet"], capsys)
    assert code == 2 and "cannot be written" in err and str(blocker / "sub") in err


def test_jobs_zero_is_refused(tmp_path, capsys):
    p = write(tmp_path, MICRO_ONLY)
    for bad in ("0", "-1"):
        code, _, err = slab(["sweep", p, "--param", "micro.rows=3,4", "--jobs", bad, "--out", tmp_path / "o"], capsys)
        assert code == 2 and "--jobs must be an integer >= 1" in err and err.count("\n") == 1
    assert not (tmp_path / "o" / "points").exists()


def test_scheduler_that_does_not_answer(tmp_path, capsys, monkeypatch):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr(study.executors, "CONNECT_TIMEOUT", 2.0)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    p = write(tmp_path, MICRO_ONLY)
    t0 = time.monotonic()
    code, _, err = slab(["sweep", p, "--param", "micro.rows=3,4", "--scheduler", f"tcp://127.0.0.1:{port}",
                         "--out", tmp_path / "o", "--quiet"], capsys)
    assert code == 2 and "no Dask scheduler answered" in err and time.monotonic() - t0 < 15


def test_set_overrides_a_scene_value_and_is_validated(tmp_path, capsys):
    p = write(tmp_path, MICRO_ONLY)
    code, out, _ = slab(["run", p, "--set", "micro.rows=5", "--plan"], capsys)
    # columns from the default aspect L/h = 2 of the equivalent slab: micro.columns_for(5, 2.0)
    assert code == 0 and "7 x 5 triangular lattice" in out
    code, _, err = slab(["run", p, "--set", "micro.rowz=5", "--plan"], capsys)
    assert code == 2 and "micro.rowz" in err and "'micro.rows'" in err
    code, _, err = slab(["run", p, "--set", "micro.rows=1", "--plan"], capsys)
    assert code == 2 and "micro.rows" in err and "out of range" in err


def test_every_subcommand_has_help_out_quiet(capsys):
    for name in ("run", "sweep", "crossover", "tradeoff", "demo"):
        with pytest.raises(SystemExit) as e:
            cli.main([name, "--help"])
        assert e.value.code == 0
        text = capsys.readouterr().out
        assert "--out" in text and "--quiet" in text, name


# ----------------------------------------------------------------------------- the plan
def _forbid(monkeypatch, module, name):
    calls = []

    def boom(*a, **k):
        calls.append(name)
        raise AssertionError(f"{name} must not be called for this scene")

    monkeypatch.setattr(module, name, boom)
    return calls


def test_floor_profile_only_does_no_bulk_coarse_graining(tmp_path, capsys, monkeypatch):
    from compare import contact_stress as cg

    s = scene.loads(BOTH_FLOOR)
    pl = plan.make_plan(s)
    assert pl.pairing.grid is None and "bulk coarse-graining" in pl.skipped()
    assert "continuum bulk fields" in pl.skipped()
    for name in ("coarse_grain_grid", "stress_grid", "stress", "coarse_grain"):
        _forbid(monkeypatch, cg, name)
    code, out, err = slab(["run", write(tmp_path, BOTH_FLOOR), "--out", tmp_path / "o"], capsys)
    assert code == 0, err
    assert "- bulk coarse-graining" in out
    ds = study.read_result(tmp_path / "o" / "result.nc")
    assert "micro_stress" not in ds and "continuum_stress" not in ds
    assert "micro_floor_szz" in ds and "continuum_floor_szz" in ds
    # the instrumentation does catch a bulk request
    bulk = scene.loads(BOTH_FLOOR.replace('outputs = ["floor_profile"]', 'outputs = ["bulk_fields"]'))
    assert plan.make_plan(bulk).pairing.grid == (41, 21)
    from slab import run

    with pytest.raises(AssertionError, match="coarse_grain_grid must not be called"):
        run.execute(plan.make_plan(bulk))


def test_micro_only_scene_builds_no_mesh_and_two_sided_springs_no_active_set(monkeypatch):
    import continuum
    import micro.active_set

    from slab import run

    _forbid(monkeypatch, continuum, "solve")
    _forbid(monkeypatch, continuum.series, "solve")
    _forbid(monkeypatch, micro.active_set, "solve_one_sided")
    s = scene.loads(MICRO_ONLY)
    pl = plan.make_plan(s)
    assert pl.continuum is None and {"finite-element mesh", "micro active set"} <= set(pl.skipped())
    ds = run.execute(pl).dataset
    assert ds["floor_force_micro"] == pytest.approx(-1.0, abs=1e-12)  # the floor carries the load
    one = scene.loads(MICRO_ONLY + "one_sided = true\n[load]\ngravity = 0.02\n")
    assert "micro active set" in plan.make_plan(one).built()
    with pytest.raises(AssertionError, match="solve_one_sided must not be called"):
        run.execute(plan.make_plan(one))


def test_auto_order_meets_target_with_least_work():
    """The order the plan picks for an accuracy target is the one whose rtol solve really
    needs the fewest unknowns solved (every level and its check; measured against the other
    orders the solver chooses from, each held fixed)."""
    import warnings

    from continuum import Material, PointForce, Slab, solve

    slab_ = Slab(4.0, 1.0, Material.lattice(1.0, 1.0))
    for rtol in (1e-2, 1e-3, 1e-4):
        k, _ = plan.choose_order(rtol, slab=slab_)
        assert k in plan.FE_ORDERS
        work = {}
        for j in (3, 5, 6):
            with warnings.catch_warnings():
                warnings.simplefilter("error")          # the target must be met, not given up on
                sol = solve(slab_, PointForce(), order=j, rtol=rtol)
            assert sol.error_estimate <= rtol
            work[j] = sum(lv["n_dofs"] * (not lv["reused_check"]) + lv["estimator"]["n_dofs"]
                          for lv in sol.info["levels"])
        assert work[k] == min(work.values()), (rtol, k, work)


# ----------------------------------------------------------------------------- outputs
def test_run_writes_verified_result_report_and_figures(tmp_path, capsys):
    p = write(tmp_path, MICRO_ONLY.replace('outputs = ["floor_profile"]',
                                           'outputs = ["floor_profile", "force_chains", "force_distribution"]'))
    code, out, err = slab(["run", p, "--out", tmp_path / "o", "--quiet"], capsys)
    assert code == 0 and out == "", err
    o = tmp_path / "o"
    ds = study.read_result(o / "result.nc")
    assert ds.attrs["scene_hash"] == scene.load(p).content_hash()
    # the floor profile on the slab [-L/2, L/2] carries the floor forces times the part of
    # each one's kernel marginal that lies on the slab (coarse-graining conserves force)
    from compare.kernels import kernel

    x = ds["x_floor"].values
    xc, fz = ds["x_contact"].values, ds["micro_floor_fz"].values
    assert fz.sum() == pytest.approx(-1.0, abs=1e-12)
    fine = np.linspace(x[0], x[-1], 20001)
    inside = [np.trapezoid(kernel("gaussian", 1.0).marginal(fine - c), fine) for c in xc]
    assert np.trapezoid(ds["micro_floor_szz"].values, x) == pytest.approx(np.dot(fz, inside), rel=1e-4)
    for stem in ("floor_profile", "force_chains", "force_distribution"):
        assert (o / f"{stem}.png").stat().st_size > 0 and (o / f"{stem}.pdf").stat().st_size > 0
    assert "skipped" in (o / "report.txt").read_text()
    assert json.loads((o / "summary.json").read_text())["n_particles"] > 0
    # a file people can open: every variable says what it is, counts are integers
    import xarray as xr

    with xr.open_dataset(o / "result.nc") as opened:
        bare = [str(n) for n in opened.variables if not {"units", "long_name"} <= set(opened[n].attrs)]
        assert not bare, bare
        assert opened["micro_floor_fz"].attrs["units"] == "F" and opened["x_floor"].attrs["units"] == "d"
        for n in ("n_particles", "n_bonds", "n_open_bonds"):
            assert opened[n].dtype.kind == "i", n
        assert int(opened["n_particles"]) == json.loads((o / "summary.json").read_text())["n_particles"]


def test_sweep_resume_and_provenance_refusal(tmp_path, capsys):
    text = MICRO_ONLY.replace("rows = 4", "rows = 4\ndisorder = 0.05")
    p = write(tmp_path, text)
    o = tmp_path / "o"
    code, out, err = slab(["sweep", p, "--param", "micro.rows=3,4", "--seeds", "2", "--out", o, "--jobs", "1"],
                          capsys)
    assert code == 0, err
    assert "4 computed, 0 already done" in out
    t = pd.read_csv(o / "table.csv")
    assert len(t) == 4 and t["point"].is_unique and set(t["micro.seed"]) == {0, 1}
    assert (o / "study.png").exists() and (o / "study.pdf").exists()
    before = {f.name: (f.stat().st_ino, f.stat().st_mtime_ns) for f in (o / "points").glob("p-*.nc")}
    code, out, _ = slab(["sweep", p, "--param", "micro.rows=3,4", "--seeds", "2", "--out", o, "--gather"], capsys)
    assert code == 0 and "0 computed, 4 already done" in out
    assert {f.name: (f.stat().st_ino, f.stat().st_mtime_ns) for f in (o / "points").glob("p-*.nc")} == before
    import xarray as xr

    with xr.open_dataset(o / "table.nc") as grid, xr.open_dataset(o / "profiles.nc") as prof:
        assert dict(grid.sizes) == {"micro_rows": 2, "micro_seed": 2}
        assert set(prof.micro_floor_szz.dims) == {"micro_rows", "micro_seed", "x_floor_index"}
        for _, r in t.iterrows():  # the gathered peak is the table's, cell by cell
            cell = prof.sel(micro_rows=r["micro.rows"], micro_seed=r["micro.seed"])
            assert float(-np.nanmin(cell.micro_floor_szz)) == pytest.approx(r["floor_peak_micro"], rel=1e-12)
            assert str(cell.point.values) == r["point"]
    p2 = write(tmp_path, text.replace("disorder = 0.05", "disorder = 0.1"), "s2.toml")
    code, _, err = slab(["sweep", p2, "--param", "micro.rows=3,4", "--seeds", "2", "--out", o], capsys)
    assert code == 2 and "micro.disorder: 0.05 -> 0.1" in err and "refusing to resume" in err


def test_dask_local_cluster_gives_the_local_pool_results(tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    p = write(tmp_path, MICRO_ONLY.replace("rows = 4", "rows = 4\ndisorder = 0.05"))
    args = ["sweep", p, "--seeds", "3", "--quiet"]
    assert slab(args + ["--jobs", "2", "--out", tmp_path / "pool"], capsys)[0] == 0
    code, _, err = slab(args + ["--workers", "2", "--out", tmp_path / "dask"], capsys)
    assert code == 0, err
    a = sorted((tmp_path / "pool" / "points").glob("*.nc"))
    b = sorted((tmp_path / "dask" / "points").glob("*.nc"))
    assert [f.name for f in a] == [f.name for f in b] and len(a) == 3
    for fa, fb in zip(a, b):
        da, db = study.read_result(fa), study.read_result(fb)
        assert da.attrs["scene_hash"] == db.attrs["scene_hash"]
        names = sorted(v for v in da.variables if not str(v).startswith("time_"))  # timings differ
        assert names == sorted(v for v in db.variables if not str(v).startswith("time_"))
        assert "micro_floor_fz" in names and "micro_floor_szz" in names
        for v in names:
            np.testing.assert_array_equal(da[v].values, db[v].values)


def test_crossover_difference_falls_with_size(tmp_path, capsys, monkeypatch):
    p = write(tmp_path, BOTH_FLOOR.replace('method = "fe"\n', ""))
    o = tmp_path / "x"
    code, out, err = slab(["crossover", p, "--rows", "4,8", "--jobs", "1", "--out", o], capsys)
    assert code == 0, err
    t = pd.read_csv(o / "crossover.csv")
    assert list(t["rows"]) == [4, 8]
    for m in ("err_floor", "err_cg"):  # the network approaches the continuum as it grows
        assert t[m].iloc[1] < t[m].iloc[0]
    for stem in ("overlay_floor", "overlay_contours", "overlay_chains", "crossover"):
        assert (o / f"{stem}.png").exists() and (o / f"{stem}.pdf").exists()
    assert len(list((o / "points").glob("p-*.nc"))) == 2
    assert "err_floor" in out and "crossover" in out
    # resumable like any study: a re-run computes nothing (a point function that would fail
    # is never called, and the point files are the same files, untouched)
    from slab import crossover as slab_crossover

    before = {f.name: (f.stat().st_ino, f.stat().st_mtime_ns) for f in (o / "points").glob("p-*.nc")}
    calls = _forbid(monkeypatch, slab_crossover, "crossover_point")
    code, _, err = slab(["crossover", p, "--rows", "4,8", "--jobs", "1", "--out", o, "--quiet"], capsys)
    assert code == 0, err
    assert calls == []
    assert {f.name: (f.stat().st_ino, f.stat().st_mtime_ns) for f in (o / "points").glob("p-*.nc")} == before
    assert pd.read_csv(o / "crossover.csv")["err_floor"].tolist() == t["err_floor"].tolist()


def test_pareto_front():
    from slab.tradeoff import pareto

    t = np.array([1.0, 2.0, 3.0, 1.5, 0.5])
    e = np.array([1e-2, 1e-3, 1e-3, 2e-2, 1.0])
    assert pareto(t, e).tolist() == [True, True, False, False, True]


def test_tradeoff_table_and_plot(tmp_path, capsys):
    p = write(tmp_path, """
[scene]
models = ["continuum"]
outputs = ["floor_profile"]
[slab]
width = 4.0
height = 2.0
[material]
kind = "isotropic"
E = 1.0
nu = 0.25
""")
    o = tmp_path / "t"
    code, out, err = slab(["tradeoff", p, "--orders", "1,2", "--resolutions", "0.5,1", "--rtols", "0.1",
                           "--out", o, "--quiet"], capsys)
    assert code == 0, err
    t = pd.read_csv(o / "tradeoff.csv")
    fe = t[t["knob"] == "fe"].set_index(["order", "resolution"])
    # refining the mesh and raising the order reduce the error against the series
    assert fe.loc[(1, 1.0), "error"] < fe.loc[(1, 0.5), "error"]
    assert fe.loc[(2, 1.0), "error"] < fe.loc[(1, 1.0), "error"]
    # the front is the Pareto front of the continuum rows (FE and series): no such row dominates
    # a front row (at least as fast and as accurate, better in one), and every other is dominated
    fe_rows = t[t["family"] == "continuum"]
    assert set(fe_rows["knob"]) == {"fe", "fe-rtol", "series"}
    front, rest = fe_rows[fe_rows["pareto"]], fe_rows[~fe_rows["pareto"]]
    assert len(front) >= 1 and not t.loc[t["family"] == "physics", "pareto"].any()

    def dominated(r, by):
        tt, ee = by["wall_time"], np.maximum(by["error"], 1e-16)
        e = max(r["error"], 1e-16)
        return ((tt <= r["wall_time"]) & (ee <= e) & ((tt < r["wall_time"]) | (ee < e))).any()

    assert not any(dominated(r, fe_rows) for _, r in front.iterrows())
    assert all(dominated(r, front) for _, r in rest.iterrows())
    assert (o / "tradeoff.png").exists() and (o / "tradeoff.pdf").exists()
    # every configuration reached what it was asked: its warnings column is empty
    assert "warnings" in t.columns and t["warnings"].isna().all() and ": warning: " not in err


def test_run_removes_temporary_files_of_an_interrupted_run(tmp_path, capsys):
    import subprocess
    import sys

    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()  # a pid that is gone: the writer of the leftover died
    o = tmp_path / "o"
    o.mkdir()
    stale = o / f".result.nc.{child.pid}.0a1b2c3d.tmp"
    stale.write_bytes(b"CDF\x01")
    code, _, err = slab(["run", write(tmp_path, MICRO_ONLY), "--out", o, "--quiet"], capsys)
    assert code == 0, err
    assert not stale.exists() and (o / "result.nc").exists()
    assert not list(o.glob(".*"))


EFFECTIVE = """
[scene]
name = "tiny-effective"
models = ["continuum", "micro"]
outputs = ["floor_profile"]
[micro]
rows = 6
disorder = 0.02
cutoff = 1.02
[continuum]
method = "series"
moduli = "effective"
[study]
seeds = [1, 2, 3]
"""


def test_crossover_of_a_seed_ensemble_against_the_effective_continuum(tmp_path, capsys):
    """[continuum] moduli = "effective" with [study] seeds: every size is the ensemble
    mean of the realisations' distances, each against the continuum of its own effective
    moduli, with the standard error of that mean."""
    p = write(tmp_path, EFFECTIVE)
    code, out, _ = slab(["run", p, "--plan"], capsys)
    assert code == 0 and "continuum moduli: the network's own effective moduli" in out
    o = tmp_path / "x"
    code, out, err = slab(["crossover", p, "--rows", "6,8", "--jobs", "1", "--out", o, "--quiet"], capsys)
    assert code == 0, err
    t = pd.read_csv(o / "crossover.csv")
    assert list(t["rows"]) == [6, 8] and list(t["n_seeds"]) == [3, 3]
    per = {}
    for f in (o / "points").glob("p-*.nc"):
        ds = study.read_result(f)
        per.setdefault(int(ds["rows"]), []).append(float(ds["err_floor"]))
    for _, r in t.iterrows():
        e = np.array(per[int(r["rows"])])
        assert len(e) == 3 and r["err_floor"] == pytest.approx(e.mean(), rel=1e-12)
        assert r["err_floor_stderr"] == pytest.approx(e.std(ddof=1) / np.sqrt(3), rel=1e-9)
    # each realisation against its own moduli: the seeds' continua differ, so do their distances
    assert np.ptp(per[8]) > 0
    assert "moduli=effective" in (o / "crossover.txt").read_text()


def test_effective_moduli_of_a_perfect_lattice_give_the_lattice_continuum(tmp_path, capsys):
    """The periodic closure of a perfect lattice has its Cauchy-Born moduli to round-off,
    so the crossover against the 'effective' continuum is the one against the lattice's."""
    base = BOTH_FLOOR.replace('method = "fe"\norder = 1\nresolution = 0.5\n', 'method = "series"\n')
    errs = {}
    for moduli in ("lattice", "effective"):
        p = write(tmp_path, base + f'moduli = "{moduli}"\n', name=f"{moduli}.toml")
        code, _, err = slab(["crossover", p, "--rows", "6,8", "--jobs", "1", "--out", tmp_path / moduli, "--quiet"],
                            capsys)
        assert code == 0, err
        errs[moduli] = pd.read_csv(tmp_path / moduli / "crossover.csv")
    for m in ("err_floor", "err_cg"):
        np.testing.assert_allclose(errs["effective"][m], errs["lattice"][m], rtol=1e-6)


@pytest.mark.parametrize("text, key", [
    (EFFECTIVE.replace('models = ["continuum", "micro"]', 'models = ["continuum"]')
     .split("[micro]")[0] + '[slab]\nwidth = 4.0\nheight = 2.0\n[continuum]\nmoduli = "effective"\n', "continuum.moduli"),
    (EFFECTIVE.replace("cutoff = 1.02", "one_sided = true").replace('method = "series"', 'method = "fe"')
     + "[load]\ngravity = 0.05\n", "continuum.moduli"),
    (EFFECTIVE.replace('moduli = "effective"', 'moduli = "affine"'), "continuum.moduli"),
])
def test_effective_moduli_refused_where_they_do_not_exist(tmp_path, capsys, text, key):
    p = write(tmp_path, text)
    code, _, err = slab(["run", p, "--plan"], capsys)
    assert code == 2 and key in err and "Traceback" not in err


ONE_SIDED = """
[scene]
name = "tiny-one-sided"
models = ["continuum", "micro"]
outputs = ["floor_profile"]
[material]
kind = "lattice"
K1 = 1.0
K2 = 1.0
[load]
magnitude = 1.0
gravity = 0.05
[micro]
rows = 6
aspect = 2.0
one_sided = true
[continuum]
resolution = 0.3
"""


def test_one_sided_scene_pairs_the_one_sided_network_with_the_one_sided_continuum(tmp_path, capsys):
    from compare import pipeline
    from continuum.one_sided import OneSidedSolution

    sc = scene.load(write(tmp_path, ONE_SIDED))
    pl = plan.make_plan(sc)
    assert pl.pairing.micro.one_sided and pl.pairing.continuum.method == "fe"
    paired = pipeline.run(pl.pairing)
    assert isinstance(paired.continuum, OneSidedSolution)
    sl = paired.slab
    assert sl.material.one_sided
    assert sl.gravity * sl.height * sl.width == pytest.approx(pipeline.network_weight(pl.pairing, paired.network))
    # one pipeline: the continuum carries the network's weight, the floor both of them
    assert paired.continuum.floor_force == pytest.approx(paired.sol.floor_forces()[1].sum(), rel=1e-9)
    # the series is linear: refused for one-sided springs, naming the key
    bad = write(tmp_path, ONE_SIDED.replace("[continuum]", '[continuum]\nmethod = "series"'), "bad.toml")
    code, _, err = slab(["run", bad, "--out", tmp_path / "b"], capsys)
    assert code == 2 and "continuum.method" in err
    nog = write(tmp_path, ONE_SIDED.replace("gravity = 0.05", "gravity = 0.0"), "nog.toml")
    code, _, err = slab(["run", nog, "--out", tmp_path / "g"], capsys)
    assert code == 2 and "load.gravity" in err
    # continuum.rtol is honoured: levels checked at twice the resolution, from the scene's resolution
    tol = plan.make_plan(scene.load(write(tmp_path, ONE_SIDED.replace("[continuum]", "[continuum]\nrtol = 0.2"),
                                          "tol.toml")))
    c = pipeline.run(tol.pairing).continuum
    assert c.info["rtol"] == 0.2 and c.info["rtol_met"] and c.error_estimate <= 0.2
    assert [(v["resolution"], v["estimator"]["resolution"]) for v in c.info["levels"]] == [(0.3, 0.6)]


def test_one_sided_crossover_keeps_the_dimensionless_load(tmp_path, capsys):
    p = write(tmp_path, ONE_SIDED)
    o = tmp_path / "x"
    code, _, err = slab(["crossover", p, "--rows", "5,7", "--jobs", "1", "--out", o, "--quiet"], capsys)
    assert code == 0, err
    t = pd.read_csv(o / "crossover.csv")
    assert list(t["rows"]) == [5, 7] and np.all(np.isfinite(t["err_floor"]))
    # every size keeps the scene's g h^2 / F (the gravity falls as 1/h^2)
    h = t["h"].to_numpy()
    g = 0.05 * (5 * np.sqrt(3) / 2) ** 2 / h**2
    from slab import crossover as slab_crossover

    sc = scene.load(p)
    assert slab_crossover.size_gravity(sc, [5, 7]) == pytest.approx(list(g))


def test_run_the_bundled_cosserat_scene_end_to_end(tmp_path, capsys):
    # `slab run cosserat_slab` ended in KeyError 5 this session (the classical planner's P5 on a
    # Cosserat slab) and no test ran the bundled scene through the command line
    o = tmp_path / "o"
    code, out, err = slab(["run", "cosserat_slab", "--out", o, "--quiet"], capsys)
    assert code == 0 and out == "" and "Traceback" not in err, err
    for stem in ("floor_profile", "bulk_fields", "rotation_fields"):
        assert (o / f"{stem}.png").stat().st_size > 0 and (o / f"{stem}.pdf").stat().st_size > 0
    assert (o / "report.txt").read_text().startswith("scene 'cosserat-slab'")
    summary = json.loads((o / "summary.json").read_text())
    ds = study.read_result(o / "result.nc")
    assert ds.attrs["continuum_model"] == "cosserat" and ds.attrs["cosserat_floor_rotation"] == "fixed"
    assert int(ds["accuracy_not_met"]) == 0 and summary["accuracy_not_met"] == 0
    # roller walls carry no vertical force: the floor alone holds the unit load, in the solve's
    # reactions and in the sampled floor profile integrated over the whole floor
    assert summary["floor_force_continuum"] == pytest.approx(-1.0, abs=1e-10)
    x, szz = ds["x_floor"].values, ds["continuum_floor_szz"].values
    assert (x[0], x[-1]) == (-1.0, 1.0)
    assert np.trapezoid(szz, x) == pytest.approx(-1.0, abs=1e-4)
    # a vertical force on a mirror-symmetric slab: the floor profile is even to round-off
    assert np.max(np.abs(szz - szz[::-1])) <= 1e-12 * np.max(np.abs(szz))
    # the rotation is held on the rigid floor (floor_rotation = "fixed")
    phi = ds["continuum_rotation"].values
    assert np.nanmax(np.abs(phi[0])) <= 1e-8 * np.nanmax(np.abs(phi))
