"""The study engine: sweep expansion, executors, atomic result files, resume, corruption,
provenance.  Points are computed by the closed-form ``study_toy.profile`` so these tests
exercise the engine, not the solvers."""

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import threadpoolctl
import xarray as xr

import study_toy
from slab import scene, study
from slab.study import StudyError, StudyIncomplete

HERE = Path(__file__).resolve().parent

BASE = """
[scene]
models = ["micro"]
outputs = ["floor_profile"]
[micro]
rows = 4
[material]
K1 = 1.0
K2 = 1.0
"""


def base(text=BASE):
    return scene.loads(text, source="toy.toml")


def points(s=None, **kw):
    s = s or base()
    kw.setdefault("sweep", {"micro.rows": [3, 4, 5]})
    return study.expand(s, **kw)


def go(pts, out, **kw):
    kw.setdefault("jobs", 1)
    kw.setdefault("quiet", True)
    kw.setdefault("figures", False)
    return study.run(pts, out, func=study_toy.profile, **kw)


# ----------------------------------------------------------------------------- sweeps
def test_parse_values():
    assert study.parse_values("4,8,16") == [4, 8, 16]
    assert study.parse_values("0.5,1") == [0.5, 1]
    assert study.parse_values("0:1:3") == [0.0, 0.5, 1.0]
    assert study.parse_values("4:8:3") == [4, 6, 8]
    assert np.allclose(study.parse_values("1:100:3:log"), [1, 10, 100])
    assert study.parse_values("true,rigid") == [True, "rigid"]
    for bad in ("", " ", "1,,2", "1:2", "a:b:3"):
        with pytest.raises(StudyError):
            study.parse_values(bad)
    with pytest.raises(StudyError, match="micro.rows.*at least one value"):
        study.parse_params(["micro.rows="])


def test_expand_grid_zip_and_seeds():
    s = base()
    grid = study.expand(s, {"micro.rows": [3, 4], "material.K2": [1.0, 2.0, 3.0]})
    assert len(grid) == 6 and len({p.id for p in grid}) == 6
    assert {(p.scene.micro.rows, p.scene.material.K2) for p in grid} == {
        (r, k) for r in (3, 4) for k in (1.0, 2.0, 3.0)}
    z = study.expand(s, {"micro.rows": [3, 4], "material.K2": [1.0, 2.0]}, mode="zip")
    assert [(p.scene.micro.rows, p.scene.material.K2) for p in z] == [(3, 1.0), (4, 2.0)]
    with pytest.raises(StudyError, match="equal length"):
        study.expand(s, {"micro.rows": [3, 4], "material.K2": [1.0]}, mode="zip")
    ens = study.expand(s, {"micro.rows": [3, 4]}, seeds=3)
    assert sorted((p.scene.micro.rows, p.scene.micro.seed) for p in ens) == [
        (r, k) for r in (3, 4) for k in range(3)]
    # seeds declared in the scene
    ens2 = study.expand(base(BASE + "[study]\nseeds = [5, 7]\n"))
    assert [p.scene.micro.seed for p in ens2] == [5, 7]


def test_sweep_errors_name_the_parameter():
    s = base()
    with pytest.raises(StudyError, match="nothing to sweep"):
        study.expand(s)
    with pytest.raises(StudyError, match=r"--param micro\.rowz.*'micro\.rows'"):
        study.expand(s, {"micro.rowz": [3]})
    with pytest.raises(StudyError, match=r"--param micro\.rows\[1\]"):
        study.expand(s, {"micro.rows": [3, 1]})
    with pytest.raises(StudyError, match="no values"):
        study.expand(s, {"micro.rows": []})


# ----------------------------------------------------------------------------- results
def test_files_carry_provenance_and_table_has_every_point(tmp_path, monkeypatch):
    monkeypatch.setenv("STUDY_TOY_SLEEP", "0.5")
    pts = points()
    # (native pools left spinning by earlier tests count as this process's CPU time: one thread)
    with threadpoolctl.threadpool_limits(limits=1):
        r = go(pts, tmp_path)
    assert len(r.computed) == 3 and not r.skipped
    files = sorted((tmp_path / "points").glob("*.nc"))
    assert len(files) == 3
    for p in pts:
        ds = study.read_result(tmp_path / "points" / p.filename)
        assert ds.attrs["scene_hash"] == p.scene.content_hash()
        assert json.loads(ds.attrs["scene_json"]) == p.scene.physics()
        assert ds.attrs["package_version"] == study.__version__
        # where and how long: inline, in this process, and at least the point's sleep
        assert ds.attrs["solver"] == "toy" and ds.attrs["worker_pid"] == os.getpid()
        assert ds.attrs["host"] == socket.gethostname()
        assert 0.5 <= ds.attrs["timing_wall_s"] < 0.5 + 10.0
        # the CPU time of the point: its sleep takes none
        assert 0.0 <= ds.attrs["timing_cpu_s"] < 0.5 * ds.attrs["timing_wall_s"]
        np.testing.assert_array_equal(ds["floor_szz"].values, study_toy.profile(p.scene)["floor_szz"].values)
    import pandas as pd

    csv = pd.read_csv(tmp_path / "table.csv")
    assert sorted(csv["micro.rows"]) == [3, 4, 5] and csv["point"].is_unique
    assert (csv["timing_wall_s"] >= 0.05).all()
    with xr.open_dataset(tmp_path / "table.nc", engine="scipy") as t:
        assert dict(t.sizes) == {"micro_rows": 3}  # a one-parameter product: a grid of 3
        assert t.micro_rows.values.tolist() == [3, 4, 5] and t.micro_rows.attrs["key"] == "micro.rows"
        np.testing.assert_allclose(t["peak"].values, csv.sort_values("micro.rows")["peak"])


def test_local_pool_matches_inline(tmp_path):
    pts = points(seeds=2)
    a = go(pts, tmp_path / "inline", jobs=1)
    b = go(pts, tmp_path / "pool", jobs=2)
    assert len(b.computed) == len(pts) == 6
    pa = a.table.sort_values("point").reset_index(drop=True)
    pb = b.table.sort_values("point").reset_index(drop=True)
    for col in ("point", "micro.rows", "micro.seed", "peak", "width"):
        assert (pa[col] == pb[col]).all()


def test_resume_skips_done_points_and_computes_new_ones(tmp_path):
    go(points(), tmp_path)
    before = {f.name: f.stat().st_ino for f in (tmp_path / "points").glob("*.nc")}
    again = go(points(), tmp_path)
    assert not again.computed and len(again.skipped) == 3
    more = go(points(sweep={"micro.rows": [3, 4, 5, 6]}), tmp_path)
    assert [p.scene.micro.rows for p in more.computed] == [6] and len(more.skipped) == 3
    after = {f.name: f.stat().st_ino for f in (tmp_path / "points").glob("*.nc")}
    assert all(after[n] == ino for n, ino in before.items())  # untouched
    assert len(more.table) == 4


def test_truncated_or_altered_files_are_recomputed(tmp_path):
    pts = points()
    go(pts, tmp_path)
    f_trunc = tmp_path / "points" / pts[0].filename
    f_flip = tmp_path / "points" / pts[1].filename
    data = f_trunc.read_bytes()
    f_trunc.write_bytes(data[: len(data) // 2])
    raw = bytearray(f_flip.read_bytes())
    raw[-3] ^= 0x40  # inside the last variable's data: still opens, checksum differs
    f_flip.write_bytes(bytes(raw))
    for f in (f_trunc, f_flip):
        with pytest.raises(study.CorruptResult):
            study.read_result(f)
    r = go(pts, tmp_path)
    assert {p.id for p in r.recomputed} == {pts[0].id, pts[1].id}
    assert {p.id for p in r.computed} == {pts[0].id, pts[1].id}
    for p in pts:
        ds = study.read_result(tmp_path / "points" / p.filename)
        np.testing.assert_array_equal(ds["floor_szz"].values, study_toy.profile(p.scene)["floor_szz"].values)


def test_write_is_atomic(tmp_path, monkeypatch):
    ds = study_toy.profile(base())
    target = tmp_path / "p.nc"
    real = xr.Dataset.to_netcdf

    def dies_half_way(self, path, *a, **k):
        real(self, path, *a, **k)
        with open(path, "r+b") as fh:  # a crash in the middle of writing
            fh.truncate(100)
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", dies_half_way)
    with pytest.raises(OSError, match="disk full"):
        study.write_atomic(ds, target)
    assert not target.exists() and list(tmp_path.iterdir()) == []
    monkeypatch.setattr(xr.Dataset, "to_netcdf", real)
    # an old complete file survives a failed rewrite
    study.write_atomic(ds, target)
    monkeypatch.setattr(xr.Dataset, "to_netcdf", dies_half_way)
    with pytest.raises(OSError):
        study.write_atomic(ds * 2, target)
    np.testing.assert_array_equal(study.read_result(target)["floor_szz"].values, ds["floor_szz"].values)


def _dead_pid():
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_leftover_temporary_files_are_removed_on_resume(tmp_path):
    """A temporary file of a write that was interrupted (its process is gone) does not
    count as a result and is deleted; one of a live process (a write in progress) stays."""
    pts = points()
    pdir = tmp_path / "points"
    pdir.mkdir(parents=True)
    dead = pdir / f".{pts[0].filename}.{_dead_pid()}.abcd1234.tmp"
    dead.write_bytes(b"CDF\x01junk")
    stale_table = tmp_path / f".table.nc.{_dead_pid()}.0badc0de.tmp"
    stale_table.write_bytes(b"CDF\x01")
    live = pdir / f".{pts[1].filename}.{os.getppid()}.12345678.tmp"  # an all-digit random part
    live.write_bytes(b"CDF\x01")
    r = go(pts, tmp_path)
    assert len(r.computed) == 3
    assert not dead.exists() and not stale_table.exists() and live.exists()
    assert sorted(r.removed) == sorted([dead, stale_table])
    assert sorted(f.name for f in pdir.iterdir()) == sorted([p.filename for p in pts] + [live.name])


def test_jobs_below_one_is_refused(tmp_path):
    for jobs in (0, -2, True, 1.5):
        with pytest.raises(StudyError, match=r"--jobs must be an integer( >= 1)?, got"):
            go(points(), tmp_path, jobs=jobs)
    assert not (tmp_path / "points").exists()  # refused before anything is written


def test_provenance_mismatch_is_refused_naming_the_difference(tmp_path, monkeypatch):
    go(points(), tmp_path)
    other = base(BASE.replace("K2 = 1.0", "K2 = 2.0"))
    with pytest.raises(StudyError, match=r"material\.K2: 1\.0 -> 2\.0"):
        go(points(other), tmp_path, base=other)
    # the point files alone also catch it (manifest removed)
    (tmp_path / "study.json").unlink()
    with pytest.raises(StudyError, match=r"material\.K2"):
        go(points(other), tmp_path, base=other)
    monkeypatch.setattr(study.store, "__version__", "9.9.9")
    with pytest.raises(StudyError, match="package version '0"):
        go(points(), tmp_path)


def test_unwritable_output_folder(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    with pytest.raises(StudyError, match="--out .*cannot be written"):
        go(points(), blocker / "study")


def test_failed_point_is_reported_and_retried(tmp_path, monkeypatch):
    pts = points()
    monkeypatch.setattr(study_toy, "boom", lambda sc: 1 / (sc.micro.rows - 4) and study_toy.profile(sc),
                        raising=False)
    with pytest.raises(StudyIncomplete, match="1 of 3 points failed.*micro.rows=4.*ZeroDivisionError"):
        study.run(pts, tmp_path, func=study_toy.boom, jobs=1, quiet=True, figures=False)
    assert len(list((tmp_path / "points").glob("*.nc"))) == 2
    # the table of the points done is written, the failed one a row with its error
    part = pd.read_csv(tmp_path / "table.csv")
    assert list(part["micro.rows"]) == [p.scene.micro.rows for p in pts] and len(part) == 3
    bad = part["micro.rows"] == 4
    assert "ZeroDivisionError" in part.loc[bad, "error"].item() and part.loc[~bad, "error"].isna().all()
    num = [c for c in part.columns if c not in ("point", "error") and not c.startswith("micro.")]
    assert num and part.loc[bad, num].isna().all(axis=None) and part.loc[~bad, num].notna().any(axis=None)
    r = go(pts, tmp_path)
    assert [p.scene.micro.rows for p in r.computed] == [4] and len(r.table) == 3
    assert "error" not in pd.read_csv(tmp_path / "table.csv").columns


@pytest.mark.parametrize("jobs", [1, 2])
def test_deterministic_and_retryable_failures_are_told_apart(tmp_path, jobs):
    """A point that raises from the model fails the same way again: reported as
    deterministic, without "re-run"; running out of memory may pass: "re-run to retry"."""
    pts = points()
    with pytest.raises(StudyIncomplete) as info:
        study.run(pts, tmp_path / "det", func=study_toy.fails_deterministically, jobs=jobs, quiet=True,
                  figures=False)
    e = info.value
    assert set(e.failed) == {pts[1].id} and not e.retryable and set(e.deterministic) == {pts[1].id}
    assert "failed deterministically" in str(e) and "ValueError" in str(e) and "re-run" not in str(e)
    with pytest.raises(StudyIncomplete) as info:
        study.run(pts, tmp_path / "mem", func=study_toy.runs_out_of_memory, jobs=jobs, quiet=True, figures=False)
    e = info.value
    assert set(e.retryable) == {pts[1].id} and not e.deterministic
    assert "may pass" in str(e) and "re-run the same command to retry" in str(e) and "MemoryError" in str(e)
    assert study.is_retryable(OSError(28, "No space left on device"))
    assert not study.is_retryable(FileNotFoundError(2, "No such file"))


KILL_SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {here!r})
    import study_toy
    from slab import scene, study
    s = scene.loads({base!r}, source="toy.toml")
    pts = study.expand(s, {{"micro.rows": [3, 4, 5, 6, 7, 8, 9, 10]}})
    study.run(pts, {out!r}, func=study_toy.profile, jobs=2, quiet=True, figures=False)
""")


def _pool_workers(pid):
    """Child processes forked by the pool (same command line as the parent; this leaves
    out multiprocessing's resource tracker, and any child that has already gone)."""
    kids = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        with contextlib.suppress(FileNotFoundError, ProcessLookupError):
            kids += [int(k) for k in (task / "children").read_text().split()]
    me = Path(f"/proc/{pid}/cmdline").read_bytes()
    found = []
    for k in kids:
        with contextlib.suppress(FileNotFoundError, ProcessLookupError):
            if Path(f"/proc/{k}/cmdline").read_bytes() == me:
                found.append(k)
    return found


def test_killed_worker_then_rerun_completes_every_point_once(tmp_path):
    out = tmp_path / "study"
    # The first point (3 rows) ends at once; every later one waits for a gate file that is
    # never made (at most 600 s), so when the first point's file appears the other worker is
    # inside a point, and no later point can end before the kill: an event, not a race
    # against the points' durations (with points held 0.3 s this test failed 3 of 3 times on
    # a loaded machine: every point ended before the kill)
    env = dict(os.environ, STUDY_TOY_SLEEP="0", STUDY_TOY_SLOW_FROM="4", STUDY_TOY_SLOW="600",
               STUDY_TOY_GATE=str(tmp_path / "never"))
    proc = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT.format(here=str(HERE), base=BASE, out=str(out))],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            done = list((out / "points").glob("p-*.nc")) if (out / "points").exists() else []
            if len(done) >= 1:
                break
            time.sleep(0.05)
        assert done, proc.stderr.read() if proc.poll() is not None else "no point finished"
        victims = _pool_workers(proc.pid)
        assert victims, "no worker process found"
        os.kill(victims[0], signal.SIGKILL)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0
    assert "worker process died" in stderr and "re-run" in stderr
    saved = {f.name: f.stat().st_ino for f in (out / "points").glob("p-*.nc")}
    assert len(saved) == 1  # the first point's; every other one was held at the gate
    pts = study.expand(base(), {"micro.rows": [3, 4, 5, 6, 7, 8, 9, 10]})
    r = go(pts, out)
    assert len(r.skipped) == len(saved) and len(r.computed) == 8 - len(saved)
    assert sorted(r.table["micro.rows"]) == list(range(3, 11)) and r.table["point"].is_unique
    files = sorted((out / "points").glob("p-*.nc"))
    assert len(files) == 8
    assert all((out / "points" / n).stat().st_ino == ino for n, ino in saved.items())


PARENT_SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {here!r})
    import study_toy
    from slab import scene, study
    s = scene.loads({base!r}, source="toy.toml")
    pts = study.expand(s, {{"micro.rows": [3, 4, 5, 6]}})
    study.run(pts, {out!r}, func=study_toy.profile, jobs=2, quiet=True, figures=False)
""")


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")  # a zombie has exited


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc to find the pool's workers")
def test_pool_workers_exit_when_the_parent_is_killed(tmp_path):
    """SIGKILL of the process running a study (no chance to shut its pool down): its
    workers, busy with a long point, exit too instead of running on."""
    env = dict(os.environ, STUDY_TOY_SLEEP="60")
    proc = subprocess.Popen([sys.executable, "-c", PARENT_SCRIPT.format(here=str(HERE), base=BASE,
                                                                         out=str(tmp_path / "s"))],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        workers = []
        while time.monotonic() < deadline and len(workers) < 2 and proc.poll() is None:
            time.sleep(0.05)
            workers = _pool_workers(proc.pid)
        assert len(workers) == 2, proc.stderr.read() if proc.poll() is not None else "no pool started"
        time.sleep(0.3)  # the workers are inside their first (60 s) point
        assert all(_alive(w) for w in workers)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.05)
        survivors = [w for w in workers if _alive(w)]
    finally:
        for w in workers if "workers" in dir() else []:
            if _alive(w):
                os.kill(w, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
    assert not survivors, f"workers {survivors} outlived their parent"


# ----------------------------------------------------------------------------- tables
def _every_variable_described(ds):
    bare = [str(n) for n in ds.variables if not {"units", "long_name"} <= set(ds[n].attrs)]
    assert not bare, f"variables without units/long_name: {bare}"


def test_product_sweep_table_opens_as_a_grid(tmp_path):
    pts = study.expand(base(), {"micro.rows": [3, 4], "material.K2": [3.0, 1.0, 2.0]}, seeds=2)
    r = go(pts, tmp_path)
    with xr.open_dataset(tmp_path / "table.nc") as t:
        t = t.load()
    assert t.attrs["layout"] == "grid"
    assert dict(t.sizes) == {"micro_rows": 2, "material_K2": 3, "micro_seed": 2}
    assert t.material_K2.values.tolist() == [1.0, 2.0, 3.0]  # sorted
    assert t.micro_rows.attrs["key"] == "micro.rows" and t.micro_seed.attrs["key"] == "micro.seed"
    assert t.micro_rows.dtype.kind == "i" and t.micro_seed.dtype.kind == "i"
    assert t.peak.dims == ("micro_rows", "material_K2", "micro_seed")
    _every_variable_described(t)
    assert t.peak.attrs["long_name"] == "toy peak floor stress" and t.peak.attrs["units"] == "F d-1"
    assert t.timing_wall_s.attrs["units"] == "s"
    for p in pts:  # every cell is its point: same id, same value as the point function gives
        cell = t.sel(micro_rows=p.values["micro.rows"], material_K2=p.values["material.K2"],
                     micro_seed=p.values["micro.seed"])
        assert str(cell.point.values) == p.id
        assert float(cell.peak) == float(study_toy.profile(p.scene)["peak"])
    assert len(r.table) == 12


def test_zip_sweep_table_is_indexed_by_point(tmp_path):
    pts = study.expand(base(), {"micro.rows": [3, 4, 5], "material.K2": [1.0, 2.0, 3.0]}, mode="zip")
    go(pts, tmp_path)
    with xr.open_dataset(tmp_path / "table.nc") as t:
        t = t.load()
    assert t.attrs["layout"] == "points" and dict(t.sizes) == {"point": 3}
    assert sorted(zip(t.micro_rows.values.tolist(), t.material_K2.values.tolist())) == [(3, 1.0), (4, 2.0), (5, 3.0)]
    _every_variable_described(t)


def test_point_files_have_units_long_names_and_integers(tmp_path):
    pts = points(sweep={"micro.rows": [3, 4]})
    study.run(pts, tmp_path, func=study_toy.ragged, jobs=1, quiet=True, figures=False)
    with xr.open_dataset(tmp_path / "points" / pts[0].filename) as ds:
        ds = ds.load()
    bare = [str(n) for n in ds.variables if not {"units", "long_name"} <= set(ds[n].attrs)]
    assert bare == ["n_samples"]  # the toy does not describe it, and its unit is not guessed
    assert ds["n_samples"].attrs["long_name"] == "n samples"
    assert ds["n_samples"].dtype.kind == "f"  # not a count the toolkit knows: left as given
    assert ds.x.attrs["units"] == "d" and "from the loaded particle" in ds.x.attrs["long_name"]
    assert "d:" in ds.attrs["units_convention"]


def test_gathered_profiles_form_one_dataset(tmp_path):
    # same x for every point: the profile grid is shared, stacked on the sweep grid
    pts = study.expand(base(), {"micro.rows": [3, 4], "material.K2": [1.0, 2.0]})
    go(pts, tmp_path / "same")
    g = study.gather(tmp_path / "same")
    assert set(g.floor_szz.dims) == {"x", "micro_rows", "material_K2"}
    for p in pts:
        np.testing.assert_array_equal(
            g.floor_szz.sel(micro_rows=p.values["micro.rows"], material_K2=p.values["material.K2"])
            .transpose("x").values, study_toy.profile(p.scene)["floor_szz"].values)
        assert str(g.point.sel(micro_rows=p.values["micro.rows"], material_K2=p.values["material.K2"]).values) == p.id
    # a profile whose length grows with the size: by position, padded with NaN
    pts = points(sweep={"micro.rows": [3, 5]})
    study.run(pts, tmp_path / "ragged", func=study_toy.ragged, jobs=1, quiet=True, figures=False)
    g = study.gather(tmp_path / "ragged", variables=["floor_szz"])
    assert g.attrs["layout"] == "grid" and g.sizes["x_index"] == 15
    for p in pts:
        ref = study_toy.ragged(p.scene)
        got = g.sel(micro_rows=p.values["micro.rows"])
        n = ref.sizes["x"]
        np.testing.assert_array_equal(got.floor_szz.values[:n], ref.floor_szz.values)
        np.testing.assert_array_equal(got.x.values[:n], ref.x.values)
        assert np.isnan(got.floor_szz.values[n:]).all() and got.floor_szz.values[n:].size == 15 - n
    path = tmp_path / "ragged" / "profiles.nc"
    study.write_atomic(g, path)
    with xr.open_dataset(path) as back:
        _every_variable_described(back)
        assert back.micro_rows.attrs["key"] == "micro.rows"
    with pytest.raises(StudyError, match="variables="):
        study.gather(tmp_path / "ragged", variables=["nope"])
    (tmp_path / "ragged" / "points" / pts[1].filename).unlink()
    with pytest.raises(StudyError, match=r"1 of 2 points are not available.*micro.rows=5"):
        study.gather(tmp_path / "ragged")
    # the gathered grid keeps the sweep's order of parameters (as table.nc does)
    pts = study.expand(base(), {"micro.rows": [3, 4], "material.K2": [1.0, 2.0]})
    go(pts, tmp_path / "order")
    with xr.open_dataset(tmp_path / "order" / "table.nc") as t:
        assert list(t.peak.dims) == ["micro_rows", "material_K2"]
    assert list(study.gather(tmp_path / "order").floor_szz.dims) == ["micro_rows", "material_K2", "x"]


def test_study_figures_are_drawn_and_failures_reported(tmp_path, monkeypatch):
    import warnings

    from slab.study import runner

    pts = study.expand(base(), {"micro.rows": [3, 4, 5], "material.K2": [1.0, 2.0]})
    with warnings.catch_warnings():
        warnings.simplefilter("error", study.StudyFigureWarning)
        r = go(pts, tmp_path / "ok", figures=True)
    assert sorted(f.name for f in r.figures) == ["study.pdf", "study.png"] and not r.figure_errors
    for f in r.figures:
        assert f.stat().st_size > 1000
    assert (tmp_path / "ok" / "study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    def broken(*a, **k):
        raise RuntimeError("no display")

    monkeypatch.setattr(runner, "plot_table", broken)
    with pytest.warns(study.StudyFigureWarning, match="study figure could not be drawn.*RuntimeError: no display"):
        r = go(pts, tmp_path / "broken", figures=True)
    assert r.figure_errors and "no display" in r.figure_errors[0]
    assert (tmp_path / "broken" / "table.nc").exists()  # the study itself is kept


def test_the_study_figure_rings_the_points_rearranged_in_the_engine(tmp_path, monkeypatch):
    """A sweep whose refused point the engine took on (``micro.on_instability = "engine"``)
    draws it like the others, ringed and in the legend; the report columns are no panel."""
    import matplotlib.figure
    import pandas as pd

    from slab.study import figures

    drawn = []
    monkeypatch.setattr(figures.fs, "save_figure", lambda fig, out, stem, dpi=120: drawn.append(fig) or [])
    df = pd.DataFrame({"load.angle": [90.0, 45.0, 15.0], "err_floor": [0.06, 0.27, 5.2],
                       "floor_peak_micro": [4.9, 3.3, 14.3], "rearranged_from": [np.nan, np.nan, 0.75],
                       "n_moved": [np.nan, np.nan, 323.0]})
    figures.plot_table(df, tmp_path, ["load.angle"])
    fig = drawn[0]
    assert isinstance(fig, matplotlib.figure.Figure)
    panels = [ax for ax in fig.axes if ax.get_ylabel()]
    assert [ax.get_ylabel().split(",")[0].split("  ")[0] for ax in panels] == ["err_floor", r"micro floor peak $-\sigma_{zz}$"]
    for ax, col in zip(panels, ("err_floor", "floor_peak_micro")):
        rings = [ln for ln in ax.lines if ln.get_label().startswith("rearranged in LAMMPS")]
        assert len(rings) == 1
        np.testing.assert_array_equal(rings[0].get_xdata(), [15.0])
        np.testing.assert_array_equal(rings[0].get_ydata(), [df[col].iloc[2]])
    assert "rearranged in LAMMPS" in next(t.get_text() for t in panels[0].get_legend().get_texts())
