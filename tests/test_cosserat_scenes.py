"""A frictional packing paired with its Cosserat slab through scenes: ``[continuum] model =
"cosserat"`` (compare.pipeline.counterpart, micro.cosserat_moduli), ``slab run`` (the
rotation fields and the antisymmetric stress of both), ``slab crossover`` (the packing
grown), and the scene rules."""

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import micro
from compare import pipeline
from continuum import CosseratMaterial, accuracy
from continuum.cosserat import CosseratSolution
from slab import scene
from slab.plan import make_plan
from slab.run import execute
from test_cli import slab, write  # the CLI test helpers, written once

HEXC = """
[scene]
name = "hexc"
models = ["continuum", "micro"]
outputs = ["floor_profile", "bulk_fields"]
[micro]
kind = "packing"
protocol = "hexagonal"
columns = 15
rows = 7
polydispersity = 0.008
friction = 0.94
wall_friction = 0.35
[continuum]
model = "cosserat"
resolution = 0.5
[load]
magnitude = 10.0
angle = 75.0
gravity = 1.0
[compare]
grid = [25, 13]
state = "total"
"""


@pytest.fixture(autouse=True)
def packing_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(pipeline.PACKING_CACHE_ENV, str(tmp_path / "cache"))


def err(text):
    with pytest.raises(scene.SceneError) as info:
        scene.loads(text, source="bad.toml")
    return info.value


def test_the_pairing_lays_the_packings_cosserat_slab_over_it():
    """The one place the continuum is chosen (pipeline.counterpart) gives the packing's
    Voigt Cosserat moduli; the continuum carries the packing's weight and force, so its floor
    takes all of it (roller walls hold no vertical force); the rotations of the disks,
    coarse-grained, and the slab's phi agree in sign and shape (both turn away from the load
    on either side of it)."""
    res = execute(make_plan(scene.loads(HEXC)))
    pk, ds, csol = res.paired.network, res.dataset, res.paired.continuum
    assert isinstance(csol, CosseratSolution)
    m, m_ref = res.paired.slab.material, micro.cosserat_moduli(pk)
    assert isinstance(m, CosseratMaterial)
    assert (m.lam, m.mu, m.mu_c, m.bending) == (m_ref.lam, m_ref.mu, m_ref.mu_c, m_ref.bending)
    assert ds.attrs["continuum_model"] == "cosserat" and ds.attrs["cosserat_floor_rotation"] == "fixed"
    assert ds.attrs["cosserat_length"] == pytest.approx(m.length)
    load = 1.0 * float(np.sum(pk.weight)) + 10.0 * np.sin(np.radians(75.0))
    assert float(ds["floor_force_continuum"]) == pytest.approx(-load, rel=1e-9)
    assert float(ds["err_floor"]) < 0.1  # measured 0.038
    for v in ("micro_rotation", "continuum_rotation", "micro_stress_antisym", "continuum_stress_antisym",
              "continuum_stress_szx"):
        assert ds[v].dims == ("gz", "gx"), v
    mr, cr = ds["micro_rotation"].values, ds["continuum_rotation"].values
    ok = np.isfinite(mr) & np.isfinite(cr)
    assert np.corrcoef(mr[ok], cr[ok])[0, 1] > 0.8  # measured 0.93
    # the continuum's antisymmetric stress is its moment balance: 4 mu_c (phi - omega)
    X, Z = np.meshgrid(ds["gx"].values, ds["gz"].values)
    pts = np.column_stack([X.ravel(), Z.ravel()])[[40, 100, 200]]
    s = csol.stress(pts)
    assert np.allclose(s[:, 2] - s[:, 3], 4 * m.mu_c * (csol.rotation(pts) - csol.macro_rotation(pts)),
                       rtol=1e-9, atol=1e-12 * np.abs(s).max())
    assert np.isfinite(float(ds["max_antisym_micro"])) and np.isfinite(float(ds["max_antisym_continuum"]))
    # compared in its load response (a packing's default): the weightless slab carries the force
    # alone, and the packing's response, its rest taken off, is laid on it
    resp = execute(make_plan(scene.loads(HEXC.replace('state = "total"', ""))))
    ds = resp.dataset
    assert ds.attrs["compare_state"] == "response" and resp.paired.slab.gravity == 0.0
    assert float(ds["floor_force_continuum"]) == pytest.approx(-10.0 * np.sin(np.radians(75.0)), rel=1e-9)
    assert float(ds["continuum_lateral_ratio"]) == pytest.approx(m.lam / (m.lam + 2 * m.mu), rel=1e-9)
    mr, cr = ds["micro_rotation"].values, ds["continuum_rotation"].values
    ok = np.isfinite(mr) & np.isfinite(cr)
    assert np.corrcoef(mr[ok], cr[ok])[0, 1] > 0.8


def test_slab_run_and_crossover_on_the_cosserat_scene(tmp_path, capsys):
    p = write(tmp_path, HEXC)
    code, out, err_ = slab(["run", p, "--out", tmp_path / "run", "--quiet"], capsys)
    assert code == 0, err_
    assert (tmp_path / "run" / "rotation_fields.png").exists()
    ds = xr.open_dataset(tmp_path / "run" / "result.nc")
    assert "continuum_rotation" in ds and "micro_stress_antisym" in ds
    code, out, err_ = slab(["crossover", p, "--rows", "5,9", "--jobs", "1", "--out", tmp_path / "xo", "--quiet"],
                           capsys)
    assert code == 0, err_
    t = pd.read_csv(tmp_path / "xo" / "crossover.csv")
    assert list(t["rows"]) == [5, 9] and list(t["columns"]) == [11, 19]
    # the packing approaches its Cosserat slab as it grows (measured 0.064, 0.038, 0.019 at 5,
    # 7, 11 rows)
    assert t["err_floor"].iloc[1] < 0.7 * t["err_floor"].iloc[0]
    assert "cosserat continuum" in (tmp_path / "xo" / "crossover.txt").read_text()


@pytest.mark.parametrize("change, key", [
    (('model = "cosserat"', 'model = "cosserat"\nmethod = "series"'), "continuum.method"),
    (("friction = 0.94", "friction = 0.0"), "continuum.model"),
    (('model = "cosserat"', 'floor_rotation = "free"'), "continuum.floor_rotation"),
    (('model = "cosserat"', 'model = "micropolar"'), "continuum.model"),
])
def test_cosserat_scene_rules(change, key):
    e = err(HEXC.replace(*change))
    assert e.key == key


def test_a_lattice_has_no_cosserat_moduli():
    text = ("[scene]\nmodels = [\"continuum\", \"micro\"]\noutputs = [\"floor_profile\"]\n[micro]\nrows = 4\n"
            "[continuum]\nmodel = \"cosserat\"\n")
    assert err(text).key == "continuum.model"
    with pytest.raises(ValueError, match="PackingPlan"):
        pipeline.Pairing(micro=pipeline.MicroPlan(rows=4, columns=7),
                         continuum=pipeline.ContinuumPlan("fe", model="cosserat"))
    with pytest.raises(ValueError, match="finite elements"):
        pipeline.ContinuumPlan("series", model="cosserat")


def test_bundled_cosserat_scene():
    s = scene.load(scene.bundled_scenes_dir() / "frictional_cosserat.toml")
    assert s.continuum.model == "cosserat" and s.micro.is_packing and s.micro.friction > 0
    plan = make_plan(s)
    assert plan.pairing.continuum.model == "cosserat" and plan.pairing.continuum.method == "fe"
    assert "continuum model" in plan.report()
    # a classical scene's normalised content (and so its hash) has no Cosserat keys
    c = scene.load(scene.bundled_scenes_dir() / "isotropic_rigid.toml").data["continuum"]
    assert "model" not in c and "floor_rotation" not in c


@pytest.mark.parametrize("name", ["cosserat_slab.toml", "frictional_cosserat.toml"])
def test_a_cosserat_scene_with_an_accuracy_target_plans_a_cosserat_order(name):
    # the classical planner picks P5/P6 (hp meshes), which a Cosserat slab does not have:
    # cosserat_slab.toml (rtol by default 0.01, order "auto") ended in KeyError 5
    s = scene.load(scene.bundled_scenes_dir() / name)
    for rtol, order in ((1e-2, 3), (1e-5, 4)):
        c = make_plan(s.with_values({"continuum.rtol": rtol})).pairing.continuum
        assert (c.model, c.order, c.rtol) == ("cosserat", order, rtol)
        assert c.order == accuracy.auto_order(rtol)
    assert make_plan(s).pairing.continuum.order == 3  # the scene's default target, 0.01


COSSERAT_SLAB = """
[scene]
models = ["continuum"]
outputs = ["floor_profile", "bulk_fields"]
[slab]
width = 2.0
height = 1.0
[material]
kind = "cosserat"
E = 1.0
nu = 0.25
mu_c = 0.2
length = 0.1
[continuum]
resolution = 0.5
order = 2
[load]
angle = 75.0
[compare]
grid = [21, 11]
"""


def test_a_continuum_only_cosserat_scene():
    """[material] kind = "cosserat": the scene's own Cosserat slab (B = 4 mu l^2), solved by
    finite elements with the floor and walls balancing the force and the antisymmetric
    stress its moment balance 4 mu_c (phi - omega)."""
    sc = scene.loads(COSSERAT_SLAB)
    assert sc.data["continuum"]["model"] == "cosserat"
    res = execute(make_plan(sc))
    ds, csol = res.dataset, res.paired.continuum
    assert isinstance(csol, CosseratSolution)
    m = res.paired.slab.material
    assert isinstance(m, CosseratMaterial) and (m.lam, m.mu, m.mu_c) == pytest.approx((0.4, 0.4, 0.2), rel=1e-12)
    assert m.bending == pytest.approx(4 * 0.4 * 0.1**2, rel=1e-12) and ds.attrs["cosserat_length"] == pytest.approx(0.1)
    fx, fz, _ = np.array(csol.reactions["floor"]) + np.array(csol.reactions["walls"])
    assert fz == pytest.approx(np.sin(np.radians(75.0)), rel=1e-10)
    assert fx == pytest.approx(-np.cos(np.radians(75.0)), abs=1e-10)
    pts = np.array([[0.3, 0.5], [-0.6, 0.2], [0.1, 0.8]])
    s = csol.stress(pts)
    assert np.allclose(s[:, 2] - s[:, 3], 4 * m.mu_c * (csol.rotation(pts) - csol.macro_rotation(pts)),
                       rtol=1e-9, atol=1e-12 * np.abs(s).max())
    assert "continuum_rotation" in ds and "continuum_stress_antisym" in ds
    # a sweep of the length re-validates the normalised scene
    assert sc.with_values({"material.length": 0.05}).material.length == 0.05


@pytest.mark.parametrize("change, key", [
    (("[continuum]", '[continuum]\nmodel = "classical"'), "continuum.model"),
    (("[continuum]", '[continuum]\nmethod = "series"'), "continuum.method"),
    (("length = 0.1", "length = -0.1"), "material.length"),
    (("mu_c = 0.2\n", ""), "material.mu_c"),
    (("mu_c = 0.2", "mu_c = 0.0\nK1 = 1.0"), "material.K1"),
])
def test_continuum_only_cosserat_scene_refusals(change, key):
    assert err(COSSERAT_SLAB.replace(*change)).key == key


def test_a_cosserat_material_belongs_to_a_continuum_only_scene():
    lattice = COSSERAT_SLAB.replace('models = ["continuum"]', 'models = ["continuum", "micro"]').replace(
        "[slab]\nwidth = 2.0\nheight = 1.0", "[micro]\nrows = 5")
    assert err(lattice).key == "material.kind"
    sub = """
[scene]
models = ["continuum"]
outputs = ["floor_profile"]
[slab]
width = 2.0
height = 1.0
[floor]
kind = "substrate"
depth = 0.5
[floor.material]
kind = "cosserat"
E = 1.0
nu = 0.25
mu_c = 0.2
length = 0.1
"""
    assert err(sub).key == "floor.material.kind"


def test_effective_moduli_give_a_cosserat_or_classical_slab_the_packings_relaxed_stiffness():
    """``[continuum] moduli = "effective"``: the Cosserat slab gets the relaxed homogenisation
    (micro.cosserat_moduli(pk, homogenisation="relaxed")), the classical slab the packing's
    relaxed frictional stiffness (micro.effective_moduli, rotations relaxed)."""
    sc = scene.loads(HEXC.replace('[continuum]\n', '[continuum]\nmoduli = "effective"\n'))
    pr = make_plan(sc).pairing
    pk = pr.micro.build()
    m = pipeline.counterpart(pr, pk).material
    ref = micro.cosserat_moduli(pk, homogenisation="relaxed")
    assert (m.lam, m.mu, m.mu_c, m.bending) == (ref.lam, ref.mu, ref.mu_c, ref.bending)
    assert abs(m.mu - micro.cosserat_moduli(pk).mu) > 0  # not the Voigt one
    classical = scene.loads(HEXC.replace('[continuum]\nmodel = "cosserat"\n', '[continuum]\nmoduli = "effective"\n'))
    pr_c = make_plan(classical).pairing
    mc, eff = pipeline.counterpart(pr_c, pk).material, micro.effective_moduli(pk)
    assert (mc.C11, mc.C22, mc.C12, mc.C66) == (eff.C11, eff.C22, eff.C12, eff.C66)
