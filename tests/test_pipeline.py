"""The one pipeline and the one definition of each micro-continuum distance."""

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

import compare
import micro
from compare import crossover, measures, pipeline
from continuum import PointForce, series
from slab import cli, plan, run, scene

ANISO = scene.bundled_scenes_dir() / "anisotropic_k2_over_k1_10.toml"


def _aniso(rows):
    return scene.load(ANISO).with_values({"micro.rows": rows})


# ----------------------------------------------------------------------------- measures
def test_bulk_distance_falls_with_size_on_the_anisotropic_scene():
    """The bulk measure leaves out R = 3w + d about the load and the corners: it falls
    with the size (the old max-norm over a grid through the load read 0.24, 0.17, 0.18)."""
    values = [float(run.execute(plan.make_plan(_aniso(r))).dataset["err_bulk"]) for r in (8, 16, 24)]
    assert np.all(np.isfinite(values))
    assert values[0] > values[1] > values[2], values
    assert values[2] < 0.8 * values[0]


@pytest.fixture(scope="module")
def lattice16():
    net = micro.slab_lattice(16, aspect=2.0, K1=0.1, K2=1.0)
    sol = micro.solve(net)
    slab = micro.equivalent_slab(net)
    return sol, slab, series.solve(slab, PointForce(1.0, 90.0))


class _Scaled:
    """A 'continuum' whose fields are given functions (to test the formulas)."""

    def __init__(self, floor, stress):
        self.floor_stress, self.stress = floor, stress


def test_distances_follow_their_formulas(lattice16):
    sol, slab, cont = lattice16
    x, s_micro = micro.equivalent.floor_stress(sol)
    # err_floor: a continuum equal to the micro floor stress per length is at distance 0,
    # one twice as large at 1/2, whatever the weights
    lookup = lambda xs: np.interp(xs, x, s_micro)  # noqa: E731
    assert measures.floor_distance(sol, _Scaled(lookup, None), slab).value == pytest.approx(0.0, abs=1e-15)
    assert measures.floor_distance(sol, _Scaled(lambda xs: 2 * lookup(xs), None), slab).value == \
        pytest.approx(0.5, rel=1e-13)
    d = measures.floor_distance(sol, cont, slab)
    used = d.data["used"]
    # the contacts on and next to the wall lines are left out, the others kept
    assert np.all(np.abs(d.data["x"][~used]) > slab.width / 2 - 1.25)
    assert used.sum() == len(used) - 2  # 16 rows: a short bottom row, one contact at d/2 per wall
    manual = np.sqrt(np.sum((d.data["micro"] - d.data["continuum"])[used] ** 2) / np.sum(d.data["continuum"][used] ** 2))
    assert d.value == pytest.approx(manual, rel=1e-13)
    # err_bulk: the coarse-grained field itself is at distance 0, twice it at 1/2
    z0 = micro.equivalent.floor_level(sol.network)
    cgf = lambda p: compare.coarse_grain(sol, np.asarray(p) + [0.0, z0], width=1.0)  # noqa: E731
    assert measures.bulk_distance(sol, _Scaled(None, cgf), slab).value == pytest.approx(0.0, abs=1e-12)
    assert measures.bulk_distance(sol, _Scaled(None, lambda p: 2 * cgf(p)), slab).value == \
        pytest.approx(0.5, rel=1e-12)
    # err_cg: the continuum smeared with the kernel's marginal keeps a uniform stress
    # uniform wherever the kernel lies on the floor, and the distance is the L2 of its data
    xs = np.linspace(-slab.width / 2 + 3.0, slab.width / 2 - 3.0, 7)
    flat = measures.smeared_floor_stress(_Scaled(lambda q: np.full(np.shape(q), -0.3), None), slab, xs)
    # Gauss-Legendre on panels of w/2 against the marginal's square-root edge at the
    # cutoff (panels not aligned with it): a quadrature error below 1e-6 relative
    np.testing.assert_allclose(flat, -0.3, rtol=1e-6)
    c = measures.floor_cg_distance(sol, cont, slab)
    assert c.value == pytest.approx(measures.relative_l2(c.data["micro"], c.data["continuum"]), rel=1e-14)
    assert 0 < c.value < 0.1 and np.max(np.diff(c.data["x"])) <= 0.25 + 1e-12


def test_bulk_region_quadrature_measures_its_area():
    """The graded grid's weights integrate the region: the slab less a half disk at the load
    and four quarter disks at the corners (to the grid's resolution of the disks' edges)."""
    from continuum import Material, Slab

    slab = Slab(width=80.0, height=40.0, material=Material.lattice(1.0, 1.0))
    x, z, W, R = measures.bulk_region(slab, width=1.0)
    assert R == pytest.approx(4.0)
    area = slab.width * slab.height - 0.5 * math.pi * R**2 - math.pi * R**2
    assert W.sum() == pytest.approx(area, rel=2e-3)
    dx = np.diff(x)
    assert dx.min() == pytest.approx(0.25, rel=0.05)  # min(w, d)/4 at the foci
    assert dx.max() <= slab.height / 32 * (1 + 1e-9)
    assert np.all(dx[1:] / dx[:-1] < 1.25) and np.all(dx[:-1] / dx[1:] < 1.25)  # graded, no jumps


# ----------------------------------------------------------------------------- pipeline
def test_pipeline_builds_only_what_is_asked(monkeypatch):
    from compare import contact_stress

    def boom(*a, **k):
        raise AssertionError("bulk coarse-graining must not run")

    monkeypatch.setattr(contact_stress, "coarse_grain_grid", boom)
    monkeypatch.setattr(contact_stress, "stress_grid", boom)
    pr = pipeline.size_pairing(8, bulk=False)
    res = pipeline.run(pr)
    assert set(res.distances) == {"err_floor", "err_cg"}
    assert {"bulk fields", "err_bulk", "floor profile"} <= set(res.info["skipped"])
    assert res.info["built"] == ["network", "micro solution", "continuum solution", "err_floor", "err_cg"]
    only_micro = pipeline.run(dataclasses.replace(pr, continuum=None, measures=()))
    assert only_micro.continuum is None and not only_micro.distances
    with pytest.raises(AssertionError, match="bulk coarse-graining"):
        pipeline.run(dataclasses.replace(pr, measures=("err_bulk",)))


def test_pairing_refuses_bad_descriptions_by_name():
    with pytest.raises(ValueError, match="measures"):
        pipeline.Pairing(measures=("err_max",))
    with pytest.raises(ValueError, match="series.*roller"):
        pipeline.Pairing(continuum=pipeline.ContinuumPlan("series"), walls="clamped")
    with pytest.raises(ValueError, match="grid"):
        pipeline.Pairing(grid=(3,))
    with pytest.raises(ValueError, match="method"):
        pipeline.ContinuumPlan("spectral")
    with pytest.raises(ValueError, match="columns"):
        pipeline.MicroPlan(rows=8, columns=1)
    # a NaN stiffness used to pass the description and surface only when built
    with pytest.raises(ValueError, match="K1 must be finite"):
        pipeline.size_pairing(8, K1=float("nan"))
    with pytest.raises(ValueError, match="K2 must be > 0"):
        pipeline.MicroPlan(rows=8, columns=13, K2=0.0)
    with pytest.raises(ValueError, match="columns \\* rows must be at most"):
        pipeline.size_pairing(10**7)
    with pytest.raises(ValueError, match="exactly one of columns and aspect"):
        micro.slab_lattice(8, columns=13, aspect=2.0)


# ----------------------------------------------------------------------------- one network, one number
def test_slab_run_slab_crossover_and_compare_crossover_agree(tmp_path, capsys):
    """For the same scene the three entry points build the same network and report the
    same distances: they all run the one pipeline."""
    sc = _aniso(8)
    ds = run.execute(plan.make_plan(sc)).dataset
    cols = micro.columns_for(8, 2.0)
    assert sc.micro.columns == cols == 13
    # slab crossover, through the command line
    code = cli.main(["crossover", str(ANISO), "--rows", "8", "--jobs", "1", "--out", str(tmp_path / "x"), "--quiet"])
    assert code == 0, capsys.readouterr().err
    t = pd.read_csv(tmp_path / "x" / "crossover.csv")
    # compare.crossover with the scene's parameters written out
    res = crossover.run(rows=[8], K1=0.1, K2=1.0, aspect=2.0, width=1.0, rtol=0.01, progress=False)
    row = res.table[0]
    assert int(t["columns"][0]) == row["columns"] == cols
    assert int(t["n_particles"][0]) == row["n_particles"] == int(ds["n_particles"])
    assert int(t["n_bonds"][0]) == row["n_bonds"] == int(ds["n_bonds"])
    for m in measures.NAMES:
        assert np.isfinite(row[m])
        assert float(ds[m]) == pytest.approx(row[m], rel=1e-12), m
        assert float(t[m][0]) == pytest.approx(row[m], rel=1e-12), m
    assert "err_bulk" in res.summary() and measures.DESCRIPTIONS["err_bulk"] in res.summary()


def test_a_frictional_packing_goes_through_the_pipeline():
    """A packing is a network of the pipeline: its equivalent slab spans its floor-contact
    centres to its top layer and its wall-contact centres, the floor shares tile that
    width, the micro floor profile carries the whole floor force, and the distances are
    computed from the full contact forces."""
    import micro
    from compare import pipeline as P
    from micro.equivalent import floor_share

    pk = micro.hexagonal_packing(21, 9, seed=3)
    pr = P.Pairing(continuum=P.ContinuumPlan("series"), coarse_grain=P.CoarseGrainPlan(1.0),
                   load=P.LoadPlan("point", 20.0, 60.0, gravity=1.0, increments=4), floor_points=401,
                   measures=("err_floor", "err_cg"), state="total")
    out = P.run(pr, network=pk)
    z = pk.positions[:, 1]
    assert out.slab.height == pytest.approx(z[pk.top_particles].mean() - z[pk.floor_particles].mean(), rel=1e-12)
    share = floor_share(pk, out.floor["x_contact"])
    assert share.sum() == pytest.approx(out.slab.width, rel=1e-12)
    assert np.all(share > 0)
    fz = out.floor["fz_contact"]
    # the floor carries the weight and the load less what the frictional side walls hold
    particle, point, fb = out.sol.boundary_contacts()
    side = point[:, 1] > 1e-9
    ext_z = -(pk.weight.sum() + 20.0 * np.sin(np.radians(60.0)))
    assert fz.sum() == pytest.approx(ext_z + fb[side, 1].sum(), abs=1e-9 * abs(ext_z))
    assert 0 < fb[side, 1].sum() < 0.2 * abs(ext_z)
    assert out.sol.info["increments"] and "err_floor" in out.distances
    assert 0 < out.measure("err_floor") < 1 and 0 < out.measure("err_cg") < 1
    # compared in its load response (a packing's default): the floor carries the force alone,
    # less the walls' share of the response
    resp = P.run(dataclasses.replace(pr, state=None), network=pk)
    assert resp.info["state"] == "response" and resp.slab.gravity == 0.0
    _, point, fb = resp.compared.boundary_contacts()
    side = point[:, 1] > 1e-9
    force_z = -20.0 * np.sin(np.radians(60.0))
    assert resp.floor["fz_contact"].sum() == pytest.approx(force_z + fb[side, 1].sum(), abs=1e-9 * abs(ext_z))
    assert resp.continuum.floor_force == pytest.approx(force_z, rel=1e-6)
    assert 0 < resp.measure("err_floor") < 1 and 0 < resp.measure("err_cg") < 1
