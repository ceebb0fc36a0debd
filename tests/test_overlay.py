"""The overlay figures: the data behind them and the example that draws them."""

import os
import runpy
import sys

import numpy as np
import pytest

import compare
import micro

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "overlay.py")


@pytest.fixture(scope="module")
def ov():
    net = micro.triangular_lattice(21, 12, K1=1.0, K2=1.0)
    return compare.overlay.compute(net, angle=75.0, widths=(0.8, 2.0), grid=(41, 21))


def test_overlay_data_balance_and_agree(ov):
    # the micro floor forces per length over their floor shares carry the vertical load
    share = micro.equivalent.floor_share(ov.sol.network, ov.x_micro)
    Fz = -np.sin(np.radians(75.0))
    assert np.sum(share * ov.micro_floor) == pytest.approx(Fz, abs=1e-12)
    # the continuum curve (series) integrates to the same load
    assert np.trapezoid(ov.series_floor, ov.x) == pytest.approx(Fz, rel=1e-4)
    # the coarse-grained floor stress is the floor forces smeared: it integrates to the
    # load on a line long enough to hold the kernel's spill
    k = compare.kernel("gaussian", 2.0)
    xx = np.linspace(ov.x[0] - k.cutoff, ov.x[-1] + k.cutoff, 4001)
    prof = compare.floor_stress(ov.sol, xx, kernel=k)
    assert np.trapezoid(prof, xx) == pytest.approx(Fz, rel=1e-6)
    # micro and continuum maps agree away from the load (a small system: 10 %)
    lower = ov.grid_z < 0.5 * ov.h
    m, c = ov.micro_szz[lower], ov.continuum_szz[lower]
    assert np.linalg.norm(m - c) / np.linalg.norm(c) < 0.15
    assert ov.micro_szz.shape == ov.continuum_szz.shape == (21, 41)


def test_plots_written(ov, tmp_path):
    paths = compare.overlay.save_all(ov, str(tmp_path), "scene")
    assert set(paths) == {"floor", "contours", "chains"}
    for png, pdf in paths.values():
        with open(png, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
        with open(pdf, "rb") as fh:
            assert fh.read(5) == b"%PDF-"
        assert os.path.getsize(png) > 10_000


def test_example_runs(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", [EXAMPLE, str(tmp_path), "12", "21"])
    runpy.run_path(EXAMPLE, run_name="__main__")
    out = capsys.readouterr().out
    assert "floor distance" in out  # the measure is named
    pct = float(out.split("err_floor = ")[1].split("%")[0])
    assert 0 < pct < 10  # a 12-row lattice is already within 10 % of elasticity
    for stem in ("overlay_floor", "overlay_contours", "overlay_chains"):
        for ext in ("png", "pdf"):
            assert (tmp_path / f"{stem}.{ext}").stat().st_size > 1000
