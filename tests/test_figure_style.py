"""One figure style: every figure of ``slab run`` (a bundled scene), of the overlay and of
the crossover study has a legend naming every curve, axis and colour-bar labels with
units, round colour-bar ticks, and is written as a PNG and PDF pair.

The figures are caught as they are saved (``Figure.savefig``) and inspected as objects."""

import os
import re

import numpy as np
import pytest
from matplotlib.figure import Figure

import compare
import micro
from core import figures as fs
from slab.cli import main

#: A unit in a label: "x / h", "[F/h]", "(relative)", ...
UNIT = re.compile(r"( / [hdL]\b|\[.+\]|\((relative|dimensionless|count)\))")


@pytest.fixture
def saved(monkeypatch):
    """Every figure saved while the test runs: ``{path: figure}``."""
    record = {}
    original = Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        record[os.fspath(fname)] = self
        return original(self, fname, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return record


def _is_colour_bar(ax):
    return hasattr(ax, "_colorbar")


def _round(ticks):
    """Equally spaced, a step of 1, 2, 2.5 or 5 times a power of ten, on multiples of it."""
    ticks = np.asarray(ticks, float)
    step = np.diff(ticks)
    if not np.allclose(step, step[0]):
        return False
    m = step[0] / 10.0 ** np.floor(np.log10(step[0]))
    return bool(np.isclose(m, [1, 2, 2.5, 5, 10]).any() and np.allclose(ticks / step[0], np.round(ticks / step[0])))


def check_style(saved, folder):
    """The style rules for the figures saved into ``folder``; returns ``{stem: figure}``."""
    paths = {p: f for p, f in saved.items() if os.path.dirname(p) == os.fspath(folder)}
    stems = {os.path.splitext(os.path.basename(p))[0] for p in paths}
    assert stems, "no figure saved"
    figs = {}
    for stem in stems:
        png, pdf = os.path.join(folder, stem + ".png"), os.path.join(folder, stem + ".pdf")
        assert png in paths and pdf in paths, f"{stem}: PNG and PDF"
        assert paths[png] is paths[pdf]
        with open(png, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
        with open(pdf, "rb") as fh:
            assert fh.read(5) == b"%PDF-"
        fig = figs[stem] = paths[png]
        for ax in fig.axes:
            if _is_colour_bar(ax):
                label = ax.get_ylabel() or ax.get_xlabel()
                assert UNIT.search(label), f"{stem}: colour bar label {label!r} has no unit"
                assert _round(ax._colorbar.get_ticks()), f"{stem}: colour bar ticks {ax._colorbar.get_ticks()}"
                continue
            ylabel = ax.get_ylabel() or next(  # panels sharing z with a labelled one
                (a.get_ylabel() for a in ax.get_shared_y_axes().get_siblings(ax) if a.get_ylabel()), "")
            for text in (ax.get_xlabel(), ylabel):
                assert UNIT.search(text), f"{stem}: axis label {text!r} has no unit"
            labelled = [a for a in ax.get_lines() if not a.get_label().startswith("_")]
            if labelled or ax.collections and not any(_is_colour_bar(a) for a in fig.axes):
                leg = ax.get_legend()
                assert leg is not None, f"{stem}: no legend"
                texts = {t.get_text() for t in leg.get_texts()}
                missing = [a.get_label() for a in labelled if a.get_label() not in texts]
                assert not missing, f"{stem}: curves missing from the legend: {missing}"
    return figs


def test_slab_run_figures_follow_the_style(saved, tmp_path):
    out = tmp_path / "run"
    # one-sided springs under gravity: floor profile, bulk fields and force chains with open bonds
    assert main(["run", "one_sided_gravity", "--out", str(out), "--quiet"]) == 0
    figs = check_style(saved, out)
    assert set(figs) == {"floor_profile", "bulk_fields", "force_chains"}
    chains = figs["force_chains"].axes[0]
    texts = [t.get_text() for t in chains.get_legend().get_texts()]
    assert {"compression", "tension", "open bond (no force)"} <= set(texts)
    assert any(t.startswith("|f| = ") for t in texts)                                # the force scale
    # bulk fields: micro, continuum and their difference, the first two on one scale
    maps = [a for a in figs["bulk_fields"].axes if not _is_colour_bar(a)]
    assert [a.get_title() for a in maps] == ["micro (coarse-grained)", "continuum", "difference micro - continuum"]
    bars = [a._colorbar for a in figs["bulk_fields"].axes if _is_colour_bar(a)]
    assert len(bars) == 2 and bars[0].extend in ("max", "both")                    # the load peak is clipped
    assert bars[1].norm.vmin == pytest.approx(-bars[1].norm.vmax)                   # difference centred on 0


def test_overlay_figures_follow_the_style(saved, tmp_path):
    net = micro.triangular_lattice(21, 12)
    ov = compare.overlay.compute(net, widths=(1.0, 3.0), grid=(41, 21))
    compare.overlay.save_all(ov, tmp_path)
    figs = check_style(saved, tmp_path)
    assert set(figs) == {"overlay_floor", "overlay_contours", "overlay_chains"}
    floor = figs["overlay_floor"].axes[0]
    assert len(floor.get_legend().get_texts()) == 4        # series, micro points, two widths
    maps = [a for a in figs["overlay_contours"].axes if not _is_colour_bar(a)]
    assert len(maps) == 3 and maps[2].get_title().startswith("difference")


def test_crossover_figures_follow_the_style(saved, tmp_path):
    res = compare.crossover.run(rows=[4, 8, 12], out=tmp_path, progress=False, bulk=False)
    figs = check_style(saved, tmp_path)
    assert set(figs) == {"crossover", "crossover_profiles"}
    ax = figs["crossover"].axes[0]
    assert ax.get_xscale() == ax.get_yscale() == "log"
    prof = figs["crossover_profiles"].axes[0]
    curves = [a for a in prof.get_lines() if a.get_label().startswith("continuum")]
    points = [a for a in prof.get_lines() if a.get_label().startswith("micro")]
    assert len(curves) == len(points) == 3
    for line, pr in zip(curves, res.profiles):
        x = np.asarray(line.get_xdata())
        # the continuum curve on a fine grid, far denser than the contacts, and exact on it
        assert len(x) == compare.crossover.PROFILE_POINTS > 10 * len(pr["x"])
        assert np.allclose(line.get_ydata(), -pr["h"] * pr["continuum_fine"])
        assert np.allclose(np.interp(pr["x"], pr["x_fine"], pr["continuum_fine"]), pr["continuum"],
                           rtol=0.02, atol=0.02 * np.abs(pr["continuum"]).max())


def test_study_figure_has_readable_labels_and_log_errors(saved, tmp_path):
    out = tmp_path / "sweep"
    assert main(["sweep", "isotropic_rigid", "-p", "micro.rows=4,8,32", "--out", str(out), "--quiet",
                 "--jobs", "1"]) == 0
    figs = check_style(saved, out)
    axes = [a for a in figs["study"].axes]
    assert all(a.get_xlabel() == "network rows (count)" for a in axes)
    errors = [a for a in axes if "distance" in a.get_ylabel()]
    assert errors and all(a.get_yscale() == "log" for a in errors)
    assert all(a.get_xscale() == "log" for a in axes)                                 # rows 4 to 32


def test_green_writes_png_and_pdf(saved, tmp_path):
    out = tmp_path / "green"
    assert main(["green", "--points", "41", "--order", "1", "--out", str(out), "--quiet"]) == 0
    figs = check_style(saved, out)
    assert set(figs) == {"floor_profile"}


def test_colour_scale_round_ticks_and_extend():
    rng = np.random.default_rng(1)
    field = np.concatenate([rng.uniform(-0.005, 2.841, 1000), [2.841, -0.005]])
    sc = fs.colour_scale(field)
    # round ticks; round-off below zero is clipped to zero and says so
    assert _round(sc.ticks) and sc.vmin == 0.0 and sc.vmax == 3.0 and sc.extend == "min"
    assert np.allclose(sc.levels[::4], sc.ticks) and len(sc.levels) == 4 * (len(sc.ticks) - 1) + 1
    capped = fs.colour_scale(field, upper=1.7)
    assert capped.vmax <= 1.7 and capped.extend == "both" and _round(capped.ticks)
    whole = fs.colour_scale(np.array([0.2, 0.9]), np.array([0.4, 1.3]))
    assert whole.vmin <= 0.2 and whole.vmax >= 1.3 and whole.extend == "neither"
    diff = fs.colour_scale(np.array([-0.3, 0.17]), symmetric=True)
    assert diff.vmin == -diff.vmax and diff.vmax >= 0.3 and diff.cmap == fs.DIFFERENCE_CMAP
    assert np.all(np.isnan(sc.clip(np.array([np.nan]))))
    with pytest.raises(ValueError, match="fields"):
        fs.colour_scale(np.array([np.nan]))
    with pytest.raises(ValueError, match="n_ticks"):
        fs.colour_scale(field, n_ticks=1)


def test_style_names_quantities():
    assert fs.style("compression")["color"] == "0.55" and fs.style("tension")["color"] == "black"
    assert fs.style("coarse_grained", 1)["color"] != fs.style("coarse_grained", 0)["color"]
    assert fs.style("micro", color="red")["color"] == "red"
    with pytest.raises(ValueError, match="quantity"):
        fs.style("stress")
    with pytest.raises(ValueError, match="unit"):
        fs.axis_label("x", "m")
    assert fs.axis_label("z", "d") == "z / d" and "[F/h]" in fs.stress_label(floor=True)
