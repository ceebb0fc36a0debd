"""``slab green``: floor profile CSV and plot from the command line; clear one-line errors."""

import csv
import json

import numpy as np
import pytest

from continuum import Floor, Material, PointForce, Slab, series
from slab.cli import main


def _read(path):
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_green_writes_profile_and_plot(tmp_path, capsys):
    out = tmp_path / "g"
    code = main(["green", "--width", "3", "--height", "1.5", "--K1", "0.5", "--K2", "1", "--angle", "60",
                 "--points", "41", "--rtol", "1e-3", "--out", str(out)])
    assert code == 0
    data = _read(out / "floor_profile.csv")
    assert set(data) == {"x", "x_over_h", "sigma_zz", "h_sigma_zz", "sigma_zz_series"}
    assert len(data["x"]) == 41 and data["x"][0] == -1.5 and data["x"][-1] == 1.5
    assert np.allclose(data["h_sigma_zz"], 1.5 * data["sigma_zz"]) and np.allclose(data["x_over_h"], data["x"] / 1.5)
    slab = Slab(3.0, 1.5, Material.lattice(0.5, 1.0))
    ref = series.floor_stress(slab, PointForce(1.0, 60.0), data["x"])
    assert np.allclose(data["sigma_zz_series"], ref, rtol=1e-9)
    assert np.max(np.abs(data["sigma_zz"] - ref)) < 2e-3 * np.max(np.abs(ref))
    assert (out / "floor_profile.png").stat().st_size > 10000
    info = json.loads((out / "floor_profile.json").read_text())
    assert info["error_estimate"] <= 1e-3 and "lattice(K1=0.5, K2=1)" in info["problem"]
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize("args, floor", [
    (["--E", "2", "--nu", "0.3", "--floor", "winkler", "--kn", "4", "--kt", "1"], Floor.winkler(4.0, 1.0)),
    (["--C11", "3", "--C22", "1", "--C12", "0.5", "--C66", "0.4", "--floor", "frictionless"], Floor.frictionless()),
])
def test_green_materials_and_floors(tmp_path, args, floor):
    assert main(["green", *args, "--points", "11", "--order", "3", "--quiet", "--out", str(tmp_path)]) == 0
    data = _read(tmp_path / "floor_profile.csv")
    mat = Material.isotropic(2.0, 0.3) if "--E" in args else Material.orthotropic(3.0, 1.0, 0.5, 0.4)
    ref = series.floor_stress(Slab(4.0, 1.0, mat, floor=floor), PointForce(), data["x"])
    assert np.max(np.abs(data["sigma_zz"] - ref)) < 1e-3 * np.max(np.abs(ref))


def test_green_without_series_has_no_series_column(tmp_path):
    assert main(["green", "--walls", "clamped", "--points", "401", "--order", "3", "--quiet",
                 "--out", str(tmp_path)]) == 0
    data = _read(tmp_path / "floor_profile.csv")
    assert "sigma_zz_series" not in data
    # clamped walls share the load with the floor (in shear): the floor carries about the force,
    # not exactly it, and the profile is symmetric
    carried = -np.trapezoid(data["sigma_zz"], data["x"])
    assert 0.9 < carried < 1.1 and abs(carried - 1.0) > 1e-4
    assert np.allclose(data["sigma_zz"], data["sigma_zz"][::-1], rtol=0, atol=1e-10)


@pytest.mark.parametrize("args, word", [
    (["--width", "-1"], "width"), (["--height", "0"], "height"), (["--K1", "-1"], "K1"),
    (["--K1", "0"], "K1 must be > 0"), (["--angle", "180"], "angle"), (["--angle", "nan"], "angle"),
    (["--force", "0"], "magnitude"), (["--E", "1"], "--nu"), (["--E", "1", "--nu", "0.3", "--K1", "1"], "one material"),
    (["--floor", "winkler"], "--kn"), (["--floor", "winkler", "--kn", "-2"], "kn"), (["--kn", "1"], "winkler only"),
    (["--order", "7"], "order"), (["--rtol", "0"], "rtol"), (["--points", "1"], "points"),
    (["--C11", "1", "--C22", "1", "--C12", "2", "--C66", "1"], "positive definite"),
    (["--width", "inf"], "width"),
])
def test_green_bad_input_is_one_line_exit_2(tmp_path, capsys, args, word):
    assert main(["green", *args, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("slab green: error:") and word in err and "\n" not in err
    assert not (tmp_path / "x").exists()


def test_green_out_must_be_a_folder(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("")
    assert main(["green", "--out", str(f)]) == 2
    assert "not a folder" in capsys.readouterr().err
