"""Model warnings reach the user of the command line: one line each on stderr, recorded in
the result files, and the exit code says when a requested accuracy was not reached (3) or
load was dropped (4); totals are exact (the floor force from the reactions)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import xarray as xr

from core.diagnostics import ModelWarning
from slab import cli, clitools
from test_cli import slab, write  # the CLI test helpers, written once

ROOT = Path(__file__).resolve().parents[1]

#: A continuum-only scene whose series cannot reach its rtol: K1/K2 = 1e-8 is so close to
#: the isostatic limit that 400000 modes leave a truncation bound of about 7e-3.
SERIES_NOT_REACHED = """
[scene]
name = "series-not-reached"
models = ["continuum"]
outputs = ["floor_profile"]
[material]
kind = "lattice"
K1 = 1e-8
K2 = 1.0
[slab]
width = 4.0
height = 1.0
[continuum]
method = "series"
rtol = 1e-7
"""

#: A diluted network (rows 6, L/h = 2) whose seed 32 leaves the loaded particle floppy:
#: the whole unit load is dropped; seed 31 carries it.
DILUTED = """
[scene]
name = "diluted"
models = ["continuum", "micro"]
outputs = ["floor_profile"]
[material]
kind = "lattice"
K1 = 1.0
K2 = 1.0
[micro]
rows = 6
aspect = 2.0
disorder = 0.02
cutoff = 1.02
seed = 32
"""

FE_BOTH = """
[scene]
name = "fe-both"
models = ["continuum", "micro"]
outputs = ["floor_profile"]
[micro]
rows = 5
[continuum]
method = "fe"
order = 2
resolution = 0.5
"""


def warning_lines(err):
    return [ln for ln in err.splitlines() if ": warning: " in ln]


def test_accuracy_not_reached_exits_3_prints_and_records(tmp_path, capsys):
    code, out, err = slab(["run", write(tmp_path, SERIES_NOT_REACHED), "--out", tmp_path / "o", "-q"], capsys)
    assert code == clitools.EXIT_ACCURACY == 3
    lines = warning_lines(err)
    assert len(lines) == 2 and "Traceback" not in err
    assert any(ln.endswith("(SeriesAccuracyWarning)") and "rtol=1e-07 not reached" in ln for ln in lines)
    assert any(ln.endswith("(NearSingularMaterialWarning)") for ln in lines)  # the scene's own slab, at plan time
    with xr.open_dataset(tmp_path / "o" / "result.nc") as ds:
        recs = json.loads(ds.attrs["model_warnings"])
        assert int(ds["accuracy_not_met"]) == 1 and int(ds["n_warnings"]) == 2
        assert ds["accuracy_not_met"].dtype.kind == "i" and "long_name" in ds["n_warnings"].attrs
        assert "SeriesAccuracyWarning: series: rtol=1e-07 not reached" in ds.attrs["warnings"]
    assert {r["category"] for r in recs} == {"SeriesAccuracyWarning", "NearSingularMaterialWarning"}
    assert [r["stage"] for r in recs if r["accuracy"]] == ["continuum solution"]
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["accuracy_not_met"] == 1.0


def test_dropped_load_exits_4_and_is_recorded(tmp_path, capsys):
    code, out, err = slab(["run", write(tmp_path, DILUTED), "--out", tmp_path / "o", "-q"], capsys)
    assert code == clitools.EXIT_DROPPED_LOAD == 4
    lines = warning_lines(err)
    assert len(lines) == 1 and lines[0].endswith("(DroppedLoadWarning)")
    with xr.open_dataset(tmp_path / "o" / "result.nc") as ds:
        assert int(ds["micro_load_dropped"]) == 1 and int(ds["accuracy_not_met"]) == 0
        # the whole unit load never entered the network: none of it reaches the floor
        assert float(ds["micro_dropped_load"]) == pytest.approx(1.0, abs=1e-12)
        assert float(ds["floor_force_micro"]) == 0.0
        assert float(ds["floor_force_continuum"]) == pytest.approx(-1.0, abs=1e-12)


def test_warnings_of_worker_processes_reach_the_sweep(tmp_path, capsys):
    """Points computed in the process pool: each point's warnings are in its file, printed
    by the parent with the point named, in the table, and they decide the exit code."""
    p = write(tmp_path, DILUTED)
    code, out, err = slab(["sweep", p, "-p", "micro.seed=31,32", "--jobs", "2", "--out", tmp_path / "o", "-q"],
                          capsys)
    assert code == 4
    lines = warning_lines(err)
    assert len(lines) == 1 and "micro.seed=32: " in lines[0] and lines[0].endswith("(DroppedLoadWarning)")
    df = pd.read_csv(tmp_path / "o" / "table.csv").set_index("micro.seed")
    assert df.loc[32, "n_warnings"] == 1 and df.loc[31, "n_warnings"] == 0
    assert df.loc[32, "warnings"].startswith("DroppedLoadWarning: ") and pd.isna(df.loc[31, "warnings"])
    with xr.open_dataset(tmp_path / "o" / "table.nc") as t:
        assert t["micro_load_dropped"].sel(micro_seed=32) == 1 and t["micro_load_dropped"].dtype.kind == "i"
    # resuming computes nothing, and still reports the point's warning with its exit code
    code, out, err = slab(["sweep", p, "-p", "micro.seed=31,32", "--jobs", "1", "--out", tmp_path / "o", "-q"],
                          capsys)
    assert code == 4 and len(warning_lines(err)) == 1


def test_clean_run_exits_0_and_floor_force_is_exact(tmp_path, capsys):
    """The continuum floor force comes from the FE reactions: the unit load to round-off
    (a quadrature of the 201 sampled floor stresses is off by much more)."""
    code, out, err = slab(["run", write(tmp_path, FE_BOTH), "--out", tmp_path / "o", "-q"], capsys)
    assert code == 0 and warning_lines(err) == []
    with xr.open_dataset(tmp_path / "o" / "result.nc") as ds:
        assert float(ds["floor_force_continuum"]) == pytest.approx(-1.0, abs=1e-10)
        assert float(ds["floor_force_micro"]) == pytest.approx(-1.0, abs=1e-10)
        assert int(ds["n_warnings"]) == 0 and json.loads(ds.attrs["model_warnings"]) == []
        x, s = ds["x_floor"].values, ds["continuum_floor_szz"].values
        assert abs(float(((s[1:] + s[:-1]) * (x[1:] - x[:-1])).sum() / 2) + 1.0) > 1e-6


def test_exit_codes_documented_in_help(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    assert "exit codes:" in out
    for code in (0, 1, 2, 3, 4, 130):
        assert f"  {code} " in out
    assert "AccuracyWarning" in out and "DroppedLoadWarning" in out


def test_exit_code_priority():
    assert clitools.combine_exit(0, 4) == 4 and clitools.combine_exit(4, 3) == 3 and clitools.combine_exit(3, 4) == 3
    assert clitools.combine_exit(2, 3) == 2 and clitools.combine_exit(1, 4) == 1
    assert clitools.warnings_exit([{"category": "DroppedLoadWarning", "accuracy": False},
                                   {"category": "ToleranceNotReachedWarning", "accuracy": True}]) == 3


def test_crossover_summary_refuses_two_sizes_and_flags_extrapolations(tmp_path, capsys):
    sc = tmp_path / "s.toml"
    sc.write_text(FE_BOTH.replace('method = "fe"\norder = 2\nresolution = 0.5', 'method = "series"'))
    code, out, err = slab(["crossover", sc, "--rows", "4,6", "--jobs", "1", "--out", tmp_path / "a"], capsys)
    assert code == 0
    assert "err_floor: not fitted: a power-law fit needs at least 3 sizes with a finite, positive error; got 2" in out
    code, out, err = slab(["crossover", sc, "--rows", "4,6,8", "--jobs", "1", "--out", tmp_path / "b"], capsys)
    assert code == 0
    line = next(ln for ln in out.splitlines() if ln.startswith("err_floor: err ="))
    # h/d = 2.6 to 6.06 measured: the 1 % size (about 30 d) is the fitted law's continuation
    assert "+-" in line and "fitted over h/d = 2.6 to 6.06 (3 sizes)" in line
    assert "1%: h/d=" in line and line.split("1%: h/d=")[1].split()[1].startswith("extrapolated")


def test_warnings_raised_in_the_command_process_print_and_exit_3(tmp_path):
    """Warnings of models the command runs itself (no result file in between): ``slab
    green``'s series reference of a near-isostatic lattice cannot reach its accuracy.  In a
    process of its own, as a user runs it (under pytest its recorder takes the warnings)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    run = subprocess.run([sys.executable, "-m", "slab.cli", "green", "--K1", "1e-8", "--K2", "1",
                          "--out", str(tmp_path / "g"), "-q"], capture_output=True, text=True, env=env, timeout=600)
    assert run.returncode == 3, run.stderr
    lines = run.stderr.splitlines()
    assert len(lines) == 2 and all(ln.startswith("slab green: warning: ") for ln in lines), run.stderr
    assert lines[0].endswith("(NearSingularMaterialWarning)") and lines[1].endswith("(SeriesAccuracyWarning)")


def test_plan_only_warns_the_plan_warnings(tmp_path, capsys, recwarn):
    code, out, err = slab(["run", write(tmp_path, SERIES_NOT_REACHED), "--plan"], capsys)
    assert code == 0 and "continuum solution" in out
    assert [w.category.__name__ for w in recwarn if issubclass(w.category, ModelWarning)] == \
        ["NearSingularMaterialWarning"]
