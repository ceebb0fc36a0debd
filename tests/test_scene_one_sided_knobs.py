"""Scenes reach the one-sided continuum's knobs of ``continuum.solve``: ``[continuum] mesh``,
``intorder`` and ``load_profile`` go through ``compare.pipeline.ContinuumPlan`` to the solve
(the scene's floor stress is the direct solve's with the same knobs, to round-off), bad values
and knobs of a continuum that has none are refused at the scene boundary with the key named,
and scenes without the keys keep their plan, their records and their content hash."""

import numpy as np
import pytest
from one_sided_scenes import one_sided_scene

import continuum
from compare import pipeline
from continuum import PointForce
from continuum.load import COS2_LOAD_WIDTH
from slab import scene
from slab.plan import make_plan
from slab.run import execute, parameters
from slab.scene import SceneError


def _one_sided(rows=10, cont=None, models=("continuum", "micro"), one_sided=True, **load):
    """A one-sided lattice under gravity (g h^2 / F of the paper's case), the continuum coarse."""
    return one_sided_scene(rows, 0.25, "k", cont, models, one_sided, **load)


def _refused(d, key, match=None):
    with pytest.raises(SceneError) as exc:
        scene.from_dict(d)
    assert exc.value.key == key, str(exc.value)
    if match is not None:
        assert match in str(exc.value)
    return exc.value


@pytest.mark.parametrize("knobs, load, direct", [
    # the paper's target combination: the cos2 load over its default width (the loaded particle's
    # cell's second moment), the wedge mesh in stages, the energy integrated exactly
    ({"mesh": "wedge", "intorder": "exact", "load_profile": "cos2"}, {},
     {"mesh": "wedge", "intorder": "exact", "load_profile": "cos2"}),
    # a spread network load: the continuum's cos2 load over 1.597 times its width; a degree
    ({"intorder": 4, "load_profile": "cos2"}, {"width": 2.0},
     {"intorder": 4, "load_profile": "cos2", "load_width": 2.0 * COS2_LOAD_WIDTH}),
    ({"mesh": "aligned", "load_profile": "uniform"}, {"width": 2.0},
     {"mesh": "aligned", "load_width": 2.0}),
])
def test_the_knobs_reach_continuum_solve(knobs, load, direct):
    sc = scene.from_dict(_one_sided(cont=knobs, **load))
    res = execute(make_plan(sc))
    p, ds = res.paired, res.dataset
    ref = continuum.solve(p.slab, PointForce(1.0), resolution=0.25, **direct)
    x = p.floor["x"]
    peak = np.max(np.abs(p.floor["continuum"]))
    # the same solve: the same floor stress to round-off
    assert np.max(np.abs(ref.floor_stress(x) - p.floor["continuum"])) <= 1e-12 * peak
    assert ds.attrs["continuum_mesh"] == ref.info["mesh_family"] == knobs.get("mesh", "graded")
    assert ds.attrs["continuum_intorder"] == str(ref.info["intorder"])
    assert ds.attrs["continuum_load_profile"] == ref.info["load"]["profile"] == knobs.get("load_profile", "uniform")
    assert float(ds["load_width_continuum"]) == pytest.approx(direct.get("load_width", COS2_LOAD_WIDTH),
                                                              rel=1e-15)
    # the network's load stays uniform over its own width (or on its loaded particle)
    assert float(ds["load_width_micro"]) == load.get("width", 0.0)
    # the figures' titles name the knobs given
    ds.attrs["scene_json"] = sc.canonical_json()  # as slab run writes it
    assert parameters(ds).endswith("continuum: " + ", ".join(
        t for t in (f"{knobs['load_profile']} load" if "load_profile" in knobs and knobs["load_profile"] != "uniform"
                    else "", f"{knobs['mesh']} mesh" if "mesh" in knobs else "",
                    f"intorder {knobs['intorder']}" if "intorder" in knobs else "") if t))
    # both carry the same load: force plus weight on the floor
    assert float(ds["floor_force_micro"]) == pytest.approx(float(ds["floor_force_continuum"]), rel=1e-9)


def test_a_cos2_continuum_load_has_the_network_loads_second_moment():
    # the uniform load over w: w^2/12; the cos2 load (2/W) cos^2(pi x/W): W^2 (1/12 - 1/(2 pi^2))
    for w in (1.0, 2.0, 3.7):
        W = pipeline.continuum_load_width(w, "cos2")
        x = np.linspace(-W / 2, W / 2, 200001)
        q = (2.0 / W) * np.cos(np.pi * x / W) ** 2
        assert np.trapezoid(q, x) == pytest.approx(1.0, rel=1e-9)
        assert np.trapezoid(q * x ** 2, x) == pytest.approx(w ** 2 / 12, rel=1e-9)
    assert pipeline.continuum_load_width(1.0, "cos2") == COS2_LOAD_WIDTH
    assert pipeline.continuum_load_width(2.0, "uniform") == 2.0
    assert pipeline.continuum_load_width(0.0, "cos2") == 0.0
    assert pipeline.continuum_load_width(None, "cos2") is None


def test_without_the_keys_scenes_keep_their_plan_records_and_hash():
    paper = scene.load(scene.bundled_scenes_dir() / "one_sided_paper.toml")
    assert not {"mesh", "intorder", "load_profile"} & set(paper.data["continuum"])
    plan = make_plan(paper).pairing.continuum
    assert (plan.mesh, plan.intorder, plan.load_profile) == ("graded", None, None)
    # the defaults spelled out are the same scene
    d = _one_sided(rows=6)
    spelled = _one_sided(rows=6, cont={"mesh": "graded", "load_profile": "uniform"})
    assert scene.from_dict(spelled).content_hash() == scene.from_dict(d).content_hash()
    ds = execute(make_plan(scene.from_dict(d))).dataset
    ds.attrs["scene_json"] = scene.from_dict(d).canonical_json()  # as slab run writes it
    assert ds.attrs["continuum_load_profile"] == "uniform"
    assert ds.attrs["continuum_mesh"] == "graded"
    assert float(ds["load_width_continuum"]) == 1.0
    assert "continuum:" not in parameters(ds)


def test_the_bundled_smooth_scene_is_the_target_solve():
    sc = scene.load(scene.bundled_scenes_dir() / "one_sided_paper_smooth.toml")
    c = make_plan(sc).pairing.continuum
    assert (c.method, c.order, c.resolution) == ("fe", 2, 0.75)
    assert (c.mesh, c.intorder, c.load_profile) == ("wedge", "exact", "cos2")
    assert make_plan(sc).pairing.load.width is None  # the network's force on its loaded particle
    paper = scene.load(scene.bundled_scenes_dir() / "one_sided_paper.toml")
    assert scene.diff(paper.physics(), sc.physics()) == [
        "continuum.intorder: (absent) -> 'exact'", "continuum.load_profile: (absent) -> 'cos2'",
        "continuum.mesh: (absent) -> 'wedge'", "continuum.resolution: 0.5 -> 0.75"]
    assert "cos^2" in make_plan(sc).report()


@pytest.mark.parametrize("cont, key, match", [
    ({"mesh": "fine"}, "continuum.mesh", "graded | wedge | aligned"),
    ({"mesh": "wedge", "rtol": 0.01}, "continuum.mesh", "not with continuum.rtol"),
    ({"mesh": "aligned", "rtol": 0.01}, "continuum.mesh", "not with continuum.rtol"),
    ({"intorder": "exact", "order": 3}, "continuum.intorder", "order 2"),
    ({"intorder": 1}, "continuum.intorder", "[2, "),
    ({"intorder": 99}, "continuum.intorder", "[2, "),
    ({"intorder": 3}, "continuum.intorder", "weight <= 0"),
    ({"intorder": 7}, "continuum.intorder", "weight <= 0"),
    ({"intorder": 2.5}, "continuum.intorder", "quadrature degree"),
    ({"intorder": True}, "continuum.intorder", "quadrature degree"),
    ({"intorder": "exakt"}, "continuum.intorder", "quadrature degree"),
    ({"load_profile": "ends"}, "continuum.load_profile", "uniform | cos2"),
])
def test_bad_values_are_refused_with_the_key_named(cont, key, match):
    _refused(_one_sided(cont=cont), key, match)


@pytest.mark.parametrize("key, value", [("mesh", "wedge"), ("intorder", 4), ("load_profile", "cos2")])
def test_a_continuum_without_one_sided_springs_refuses_the_knobs(key, value):
    _refused(_one_sided(cont={key: value}, one_sided=False, gravity=0.0), f"continuum.{key}", "one-sided")
    alone = {"scene": {"name": "c", "models": ["continuum"], "outputs": ["floor_profile"]},
             "slab": {"width": 8.0, "height": 4.0}, "continuum": {key: value}}
    _refused(alone, f"continuum.{key}", "one-sided")


def test_a_profile_of_the_point_force_and_a_cos2_load_wider_than_the_slab_are_refused():
    _refused(_one_sided(cont={"load_profile": "cos2"}, width=0.0), "continuum.load_profile", "point force")
    _refused(_one_sided(cont={"load_profile": "uniform"}, width=0.0), "continuum.load_profile", "point force")
    # 10 rows: 17 columns, L = 16 d; 12 d fits the network, 1.597 * 12 d not the slab
    scene.from_dict(_one_sided(width=12.0))
    _refused(_one_sided(cont={"load_profile": "cos2"}, width=12.0), "load.width", "wider than the slab")
    # L/h = 1: 9 columns, L = 8 d; h = 7.79 d fits the network, 1.597 h not the slab
    d = _one_sided(fraction=1.0)
    d["micro"]["aspect"] = 1.0
    scene.from_dict(d)
    d["continuum"]["load_profile"] = "cos2"
    _refused(d, "load.fraction", "wider than the slab")


def test_the_knobs_are_sweepable():
    d = _one_sided(cont={"intorder": "exact"})
    d["study"] = {"sweep": {"continuum": {"mesh": ["graded", "wedge"]}}}
    assert scene.from_dict(d).study.sweep == (("continuum.mesh", ("graded", "wedge")),)
    d["continuum"]["rtol"] = 0.01
    _refused(d, "study.sweep.continuum.mesh[1]", "not with continuum.rtol")


def test_the_pipeline_refuses_the_knobs_where_the_solver_does():
    for kw, match in (({"method": "series", "mesh": "wedge"}, "method 'fe'"),
                      ({"method": "fe", "mesh": "wedge", "rtol": 0.01}, "not with rtol"),
                      ({"method": "fe", "intorder": "exact", "order": 3}, "order 2"),
                      ({"method": "fe", "load_profile": "ends"}, "load_profile"),
                      ({"method": "fe", "mesh": "hp"}, "mesh")):
        with pytest.raises(ValueError, match=match):
            pipeline.ContinuumPlan(**kw)
    assert pipeline.ContinuumPlan("fe", 2, intorder=2).intorder == 2
    lin = pipeline.size_pairing(4, continuum="fe")
    with pytest.raises(ValueError, match="one-sided continuum"):
        pipeline.Pairing(micro=lin.micro, continuum=pipeline.ContinuumPlan("fe", 2, mesh="wedge"), load=lin.load)
    one = pipeline.size_pairing(4, continuum="fe", one_sided=True, gravity=1.0)
    with pytest.raises(ValueError, match="point force"):
        pipeline.Pairing(micro=one.micro, continuum=pipeline.ContinuumPlan("fe", 2, load_profile="cos2"),
                         load=pipeline.LoadPlan("point", 1.0, gravity=1.0, width=0.0))


def test_quadrature_degrees_with_a_weight_of_either_sign_are_refused_before_any_work():
    # the degree-3 rule's centroid weight is negative: on an element part open, a closed centroid
    # would subtract stiffness, and the solve failed with a singular (indefinite) Newton matrix
    from skfem.quadrature import get_quadrature
    from skfem.refdom import RefTri

    from continuum import one_sided

    assert one_sided.SIGNED_INTORDERS == (3, 7)
    assert all(np.min(get_quadrature(RefTri, d)[1]) > 0 for d in range(2, one_sided.MAX_INTORDER + 1)
               if d not in one_sided.SIGNED_INTORDERS)
    sc = scene.from_dict(_one_sided(rows=6))
    sl = execute(make_plan(sc)).paired.slab
    for d in one_sided.SIGNED_INTORDERS:
        with pytest.raises(ValueError, match=f"intorder={d}: .* weight <= 0"):
            continuum.solve(sl, PointForce(1.0), resolution=0.25, intorder=d)
        with pytest.raises(ValueError, match="weight <= 0"):
            pipeline.ContinuumPlan("fe", 2, intorder=d)
