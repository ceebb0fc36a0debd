"""Scene files: strict validation, normalisation, hashing, the bundled scenes."""

import math
from pathlib import Path

import pytest

from slab import scene
from slab.scene import SceneError

SCENES = Path(__file__).resolve().parent.parent / "scenes"

MICRO = """
[scene]
models = ["micro"]
outputs = ["floor_profile"]
[micro]
rows = 4
"""


def err(text, source="bad.toml") -> SceneError:
    with pytest.raises(SceneError) as info:
        scene.loads(text, source=source)
    return info.value


def test_bundled_scenes_are_valid_and_distinct():
    files = sorted(SCENES.glob("*.toml"))
    names = {f.stem for f in files}
    # the seed's set-ups
    assert {"isotropic_rigid", "one_sided_gravity", "disordered_ensemble", "winkler_floor"} <= names
    assert any(n.startswith("anisotropic") for n in names)
    hashes = {scene.load(f).content_hash() for f in files}
    assert len(hashes) == len(files)
    default = scene.load(scene.default_scene_path())
    assert default.models == ("continuum", "micro") and default.material.K1 == default.material.K2
    assert default.floor.kind == "rigid"
    assert scene.load(SCENES / "one_sided_gravity.toml").micro.one_sided
    ens = scene.load(SCENES / "disordered_ensemble.toml")
    assert ens.study.seeds == tuple(range(100)) and ens.load.kind == "compression"


def test_typo_names_file_key_and_suggests_the_closest():
    e = err(MICRO + "rowz = 3\n")
    assert e.source == "bad.toml" and e.key == "micro.rowz"
    assert "'micro.rows'" in str(e) and str(e).startswith("bad.toml: micro.rowz: unknown key")
    assert "\n" not in str(e)
    e = err(MICRO.replace("[micro]", "[mirco]"))
    assert e.key == "mirco" and "'micro'" in str(e)


@pytest.mark.parametrize("line, key, words", [
    ('rows = "four"', "micro.rows", "must be an integer"),
    ("rows = 1", "micro.rows", "[2, 4000]"),
    ("rows = 4.5", "micro.rows", "must be an integer"),
    ("rows = true", "micro.rows", "must be an integer"),
    ("disorder = -0.1", "micro.disorder", "out of range"),
    ("one_sided = 1", "micro.one_sided", "true or false"),
])
def test_wrong_type_or_range_names_the_key(line, key, words):
    text = MICRO.replace("rows = 4", line)
    e = err(text)
    assert e.key == key and words in str(e), str(e)


def test_missing_required_values():
    assert err('[scene]\nmodels = ["micro"]\noutputs = ["floor_profile"]\n').key == "micro.rows"
    assert err('[scene]\nmodels = ["micro"]\n').key == "scene.outputs"
    e = err('[scene]\nmodels = ["continuum"]\noutputs = ["floor_profile"]\n[slab]\nwidth = 4.0\n')
    assert e.key == "slab.height" and "required" in str(e)
    e = err(MICRO + '[floor]\nkind = "winkler"\n')
    assert e.key == "floor.kn"


def test_cross_checks():
    # a network needs lattice springs; outputs need their models; keys of another kind
    assert err(MICRO + '[material]\nkind = "isotropic"\nE = 1.0\nnu = 0.2\n').key == "material.kind"
    assert err(MICRO.replace('"floor_profile"', '"overlay"')).key == "scene.outputs"
    assert err(MICRO + '[floor]\nkn = 1.0\n').key == "floor.kn"
    assert err(MICRO + '[slab]\nwidth = 3.0\n').key == "slab.width"
    e = err('[scene]\nmodels = ["continuum"]\noutputs = ["floor_profile"]\n[slab]\nwidth = 4.0\nheight = 2.0\n'
            '[material]\nkind = "lattice"\nK1 = 0.0\n')
    assert e.key == "material" and "K1 must be > 0" in str(e)
    assert err('[scene]\nmodels = ["micro"]\noutputs = ["floor_prof"]\n').key == "scene.outputs[0]"


def test_toml_syntax_error_and_missing_file(tmp_path):
    e = err("[scene\n")
    assert "not valid TOML" in str(e)
    with pytest.raises(SceneError, match="no such scene file"):
        scene.load(tmp_path / "nope.toml")


def test_scene_is_data_only():
    # strings that look like code stay strings; nothing is evaluated
    s = scene.loads(MICRO.replace("[micro]", 'description = "__import__(\'os\').system(\'false\')"\n[micro]'))
    assert s.description.startswith("__import__")
    e = err(MICRO + 'seed = "__import__(\'os\')"\n')
    assert e.key == "micro.seed"


def test_normalised_content_hash_and_round_trip():
    a = scene.loads(MICRO)
    b = scene.loads(MICRO + "disorder = 0.0\nseed = 0\n")  # explicit defaults: same physics
    assert a.content_hash() == b.content_hash()
    c = scene.loads(MICRO.replace("rows = 4", "rows = 5"))
    assert a.content_hash() != c.content_hash()
    # labels and study settings are not physics
    d = scene.loads(MICRO.replace("[scene]", '[scene]\nname = "other"') + "[study]\nseeds = 3\n")
    assert d.content_hash() == a.content_hash()
    again = scene.loads(scene.dumps(scene.load(SCENES / "substrate_floor.toml")))
    assert again.content_hash() == scene.load(SCENES / "substrate_floor.toml").content_hash()


def test_columns_follow_rows_through_the_aspect():
    s = scene.loads(MICRO)
    assert s.micro.columns % 2 == 1
    big = s.with_values({"micro.rows": 20})
    # the aspect is L/h of the equivalent slab: L = columns - 1, h = (rows - 1) sqrt(3)/2,
    # odd columns within one of 2 h
    height = 19 * math.sqrt(3) / 2
    assert abs((big.micro.columns - 1) - 2.0 * height) <= 1.0
    fixed = scene.loads(MICRO + "columns = 9\n").with_values({"micro.rows": 20})
    assert fixed.micro.columns == 9


def test_with_values_validates_overrides():
    s = scene.loads(MICRO)
    with pytest.raises(SceneError, match="micro.rows"):
        s.with_values({"micro.rows": 0})
    with pytest.raises(SceneError, match="did you mean 'material.K1'"):
        s.with_values({"material.k1": 2.0})
    assert s.with_values({"material.K1": 2.0}).material.K1 == 2.0


def test_sweep_in_scene_is_validated():
    e = err(MICRO + '[study.sweep]\n"micro.rows" = [3, 1]\n')
    assert e.key == "study.sweep.micro.rows[1]"
    e = err(MICRO + '[study.sweep]\n"micro.rowz" = [3]\n')
    assert e.key == "study.sweep.micro.rowz" and "'micro.rows'" in str(e)
    e = err(MICRO + '[study.sweep]\n"micro.rows" = []\n')
    assert "no values" in str(e)
    # nested-table spelling is the same as the quoted dotted key
    a = scene.loads(MICRO + '[study.sweep]\n"micro.rows" = [3, 5]\n')
    b = scene.loads(MICRO + '[study.sweep]\nmicro.rows = [3, 5]\n')
    assert a.study.sweep == b.study.sweep == (("micro.rows", (3, 5)),)


def test_compression_load_is_micro_only_without_floor_outputs():
    comp = MICRO.replace('outputs = ["floor_profile"]', 'outputs = ["force_distribution"]') + \
        '[load]\nkind = "compression"\n'
    s = scene.loads(comp)
    assert s.load.strain == 0.01
    assert err(comp.replace("force_distribution", "floor_profile")).key == "scene.outputs"
    assert err(comp + "angle = 60.0\n").key == "load.angle"
    assert err(comp.replace('"micro"]', '"micro", "continuum"]')).key == "load.kind"
    assert err(MICRO + "[load]\nstrain = 0.01\n").key == "load.strain"
    assert "not valid TOML" in str(err(comp + "[micro]\n"))  # a table given twice
    assert err(comp.replace("rows = 4", "rows = 4\none_sided = true")).key == "micro.one_sided"


def test_scene_files_are_read_with_a_bound(tmp_path, capsys):
    """/dev/zero (endless) and an oversized file are refused after reading at most the
    bound, with one line naming the file."""
    import time

    from slab import cli

    t0 = time.monotonic()
    with pytest.raises(SceneError, match="larger than 1024 KiB") as info:
        scene.load("/dev/zero")
    assert info.value.source == "/dev/zero" and time.monotonic() - t0 < 5
    big = tmp_path / "big.toml"
    big.write_text(MICRO + "# " + "x" * scene.MAX_SCENE_BYTES + "\n")
    with pytest.raises(SceneError, match="larger than"):
        scene.load(big)
    ok = tmp_path / "ok.toml"
    ok.write_text(MICRO + "# " + "x" * (scene.MAX_SCENE_BYTES - len(MICRO) - 10) + "\n")
    assert scene.load(ok).micro.rows == 4  # just under the bound is read whole
    assert cli.main(["run", "/dev/zero", "--plan"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "/dev/zero" in err and "Traceback" not in err


def test_validation_and_rules_are_separate_stages():
    """Each section is checked alone by slab.scene.validate; slab.scene.rules then checks
    what sections must agree on: an isotropic material is a valid [material] by itself,
    and refused only by the rule that a network needs lattice springs."""
    from slab.scene import rules, validate

    data = {"scene": {"models": ["micro"], "outputs": ["floor_profile"]}, "micro": {"rows": 4},
            "material": {"kind": "isotropic", "E": 1.0, "nu": 0.2}}
    n = validate.Validator("v.toml").sections(data)
    assert n["material"] == {"kind": "isotropic", "E": 1.0, "nu": 0.2}
    with pytest.raises(SceneError) as info:
        rules.apply(n, data, validate.Validator("v.toml"))
    assert info.value.key == "material.kind" and "lattice" in str(info.value)
