"""Scenes spell the load's width (``[load] width``, diameters, and ``[load] fraction``, of the
slab's height): the width reaches the network (its top-row particles' shares) and the one-sided
continuum alike, bad values and the two keys together are refused at the scene boundary with
the key named, and ``slab crossover`` spreads the force over ``fraction * h`` at every size."""

import math

import numpy as np
import pytest
from one_sided_scenes import one_sided_scene

import micro
from compare import crossover as cc
from compare import pipeline
from slab import scene
from slab.crossover import crossover_scene
from slab.crossover import run as crossover_run
from slab.plan import make_plan
from slab.run import execute
from slab.scene import SceneError

ROW = math.sqrt(3.0) / 2


def _one_sided(rows=6, models=("continuum", "micro"), **load):
    """A one-sided lattice under gravity (g h^2 / F of the paper's case), the continuum coarse."""
    return one_sided_scene(rows, 0.5, "w", models=models, **load)


def _top_shares(res, scene_):
    """The point force's share on each particle, as the network was loaded (its weight taken off)."""
    g = pipeline.gravity_per_particle(scene_.load.gravity)
    fz = -(res.paired.sol.external_forces[:, 1] + g) / scene_.load.magnitude
    return fz[np.abs(fz) > 1e-14], np.flatnonzero(np.abs(fz) > 1e-14)


def _solve(d):
    sc = scene.from_dict(d)
    return sc, execute(make_plan(sc))


def test_load_width_reaches_the_network_and_the_continuum():
    sc, res = _solve(_one_sided(width=3.0))
    assert make_plan(sc).pairing.load.width == 3.0
    # three top-row particles take the traction over their cells of one d: a third each
    shares, where = _top_shares(res, sc)
    assert np.sort(shares) == pytest.approx([1 / 3] * 3, abs=1e-15)
    assert set(where) <= set(np.asarray(res.paired.network.top_particles).tolist())
    ds = res.dataset
    assert float(ds["load_width_micro"]) == 3.0 == res.paired.sol.info["load_width"]
    assert res.paired.continuum.info["load"]["width"] == 3.0 == float(ds["load_width_continuum"])
    assert ds.attrs["continuum_load_profile"] == "uniform"
    # the network and the continuum hold the same load: force plus weight on the floor
    assert float(ds["floor_force_micro"]) == pytest.approx(float(ds["floor_force_continuum"]), rel=1e-9)
    assert "load width" in make_plan(sc).report()


def test_load_fraction_is_a_width_of_fraction_h_on_both_sides():
    rows, f = 6, 0.5
    w = f * (rows - 1) * ROW  # 2.165 d: the loaded particle's cell and 0.58 d of each neighbour's
    sc, res = _solve(_one_sided(rows, fraction=f))
    shares, _ = _top_shares(res, sc)
    side = (w - 1.0) / 2 / w
    assert np.sort(shares) == pytest.approx(sorted([side, 1.0 / w, side]), abs=1e-14)
    ds = res.dataset
    assert float(ds["load_width_micro"]) == pytest.approx(w, rel=1e-15)
    assert float(ds["load_width_continuum"]) == pytest.approx(w, rel=1e-15)
    assert ds.attrs["load_fraction"] == f
    # the same as the width given directly (one problem, two spellings)
    _, direct = _solve(_one_sided(rows, width=w))
    assert float(direct.dataset["err_floor"]) == pytest.approx(float(ds["err_floor"]), rel=1e-12)


def test_without_the_keys_the_models_keep_their_defaults_and_the_content_hash():
    d = _one_sided()
    sc = scene.from_dict(d)
    assert make_plan(sc).pairing.load.width is None
    assert "width" not in sc.data["load"] and "fraction" not in sc.data["load"]
    # a bundled scene's normalised content has no trace of the keys
    paper = scene.load(scene.bundled_scenes_dir() / "one_sided_paper.toml")
    assert '"fraction"' not in paper.canonical_json() and '"width":1.0' not in paper.canonical_json().split(
        '"load"')[1].split("}")[0]


def test_a_two_sided_network_alone_takes_a_spread_force():
    d = _one_sided(models=("micro",), width=3.0)
    d["micro"]["one_sided"] = False
    d["load"].pop("gravity")
    sc, res = _solve(d)
    shares, _ = _top_shares(res, sc)
    assert np.sort(shares) == pytest.approx([1 / 3] * 3, abs=1e-15)
    assert "load_width_continuum" not in res.dataset


def _refused(d, key, match):
    with pytest.raises(SceneError) as info:
        scene.from_dict(d, source="w.toml")
    assert info.value.key == key
    assert match in str(info.value)
    return info.value


@pytest.mark.parametrize("bad", [-1.0, "3", True, float("inf"), float("nan")])
def test_bad_widths_are_refused_with_the_key_named(bad):
    _refused(_one_sided(width=bad), "load.width", "")


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5, "0.1", float("nan")])
def test_bad_fractions_are_refused_with_the_key_named(bad):
    _refused(_one_sided(fraction=bad), "load.fraction", "")


def test_widths_that_do_not_fit_the_network_are_refused():
    # 6 rows, aspect 2: 11 columns, the slab 10 d wide
    cols = micro.columns_for(6, 2.0)
    e = _refused(_one_sided(width=cols + 1.0), "load.width", "does not fit")
    assert f"{cols - 1:g}]" in str(e) and e.allowed.startswith("0 or")
    _refused(_one_sided(width=1e-9), "load.width", "does not fit")
    narrow = _one_sided(fraction=1.0)
    narrow["micro"]["aspect"] = 0.5  # f h beyond the slab's width
    _refused(narrow, "load.fraction", "1 h = 4.33013 d")
    # width 0: the force on the loaded particle alone (and the continuum's point force)
    assert make_plan(scene.from_dict(_one_sided(width=0.0))).pairing.load.width == 0.0


def test_the_two_keys_are_exclusive():
    e = _refused(_one_sided(width=3.0, fraction=0.125), "load.fraction", "not both")
    assert "load.width" in str(e)
    # also when a sweep brings the other one in
    d = _one_sided(fraction=0.125)
    d["study"] = {"sweep": {"load.width": [1.0, 3.0]}}
    _refused(d, "study.sweep.load.width[0]", "not both")


@pytest.mark.parametrize("change, match", [
    ({"micro": {"one_sided": False}}, "a linear continuum takes the point force"),
    ({"load": {"kind": "compression"}}, "only used with load.kind = 'point'"),
])
def test_spread_loads_the_library_has_no_model_for_are_refused(change, match):
    d = _one_sided(width=3.0)
    for sec, vals in change.items():
        d[sec].update(vals)
    if change.get("load", {}).get("kind") == "compression":
        d["scene"]["models"] = ["micro"]
        d["scene"]["outputs"] = ["force_chains"]
        d["micro"]["one_sided"] = False
        d["load"] = {"kind": "compression", "width": 3.0}
    _refused(d, "load.width", match)


def test_a_continuum_alone_and_a_packing_refuse_a_spread_load():
    cont = {"scene": {"models": ["continuum"], "outputs": ["floor_profile"]},
            "slab": {"width": 20.0, "height": 10.0}, "load": {"width": 3.0}}
    _refused(cont, "load.width", "scene.models must include 'micro'")
    pk = {"scene": {"models": ["micro"], "outputs": ["floor_profile"]},
          "micro": {"kind": "packing", "protocol": "hexagonal", "rows": 4, "columns": 9},
          "load": {"fraction": 0.2, "gravity": 1.0}}
    _refused(pk, "load.fraction", "a packing takes its point force on its loaded disk")


def test_the_width_is_sweepable():
    sc = scene.from_dict(_one_sided(width=3.0))
    for w in (1.0, 5.0):
        assert make_plan(sc.with_values({"load.width": w})).pairing.load.width == w
    with pytest.raises(SceneError) as info:
        sc.with_values({"load.width": 50.0})
    assert info.value.key == "load.width"


def test_the_matched_crossover_scene_spreads_fraction_h_at_every_size(tmp_path):
    sc = scene.load(scene.bundled_scenes_dir() / "one_sided_crossover_matched.toml")
    assert sc.load.fraction == 0.125 and sc.load.width is None and sc.micro.one_sided
    # the scene's own slab: h/8 of 30 rows
    assert make_plan(sc).pairing.load.width == pytest.approx(0.125 * 29 * ROW, rel=1e-15)
    rows = [5, 7]
    run = crossover_run(sc, tmp_path, rows=rows, quiet=True)
    xs = crossover_scene(sc)
    import xarray as xr

    seen = {}
    for f in sorted((tmp_path / "points").glob("*.nc")):
        with xr.open_dataset(f) as ds:
            seen[round(float(ds.attrs["slab_height"]) / ROW) + 1] = (
                float(ds["load_width_micro"]), float(ds["load_width_continuum"]))
    for r in rows:
        w = 0.125 * (r - 1) * ROW
        assert seen[r] == pytest.approx((w, w), rel=1e-14)
    assert run.result.params["load_fraction"] == 0.125
    assert "load_fraction=0.125" in (tmp_path / "crossover.txt").read_text()
    # L/h of the scene kept at every size (its columns are the 30-row network's)
    assert [t["columns"] for t in run.result.table] == [micro.columns_for(r, 80 / (29 * ROW)) for r in rows]
    # the same study as the library's (compare.crossover.run with load_fraction)
    lib = cc.run(rows=rows, progress=False, **{k: v for k, v in _args(xs).items() if k != "rows"})
    for a, b in zip(run.result.table, lib.table):
        assert a["err_floor"] == pytest.approx(b["err_floor"], rel=1e-9)


def _args(xs):
    from slab.crossover import compare_args

    kw = compare_args(xs)
    assert kw["load_fraction"] == 0.125 and "load_width" not in kw
    return kw
