"""The public boundary (issue 13, item 3): every case found by fuzzing the entry points
(``benchmarks/fuzz_boundary.py``) is refused with a ``ValueError`` that names the parameter,
or answered right.  Before the fix each of these ended in an AttributeError, TypeError,
OverflowError, ZeroDivisionError or MemoryError from deep inside, a misleading error, a
silent NaN, or a string or boolean taken for a number.
"""

import functools
import math

import numpy as np
import pytest

import compare
import continuum
import meshes
import micro
from compare import contact_stress, crossover, ensemble, force_chains, measures, overlay, pipeline
from continuum import Floor, Material, PointForce, Slab, series, solve
from core import checks
from micro import engine
from micro.distribution import force_distribution
from slab import scene as slab_scene
from slab import study as slab_study


@functools.cache
def _net():
    return micro.triangular_lattice(11, 6)


@functools.cache
def _msol():
    return micro.solve(_net())


def _slab(**kw):
    return Slab(4.0, 1.0, Material.lattice(1.0, 1.0), **kw)


@functools.cache
def _csol():
    return solve(_slab(), PointForce(), order=1, resolution=0.5)


@functools.cache
def _packing():
    return micro.hexagonal_packing(11, 5)


# (id, call, word the message must name); each raised something else or nothing before
REFUSED = [
    # strings and booleans are not coordinates (numpy converts both to floats)
    ("fe floor_stress string", lambda: _csol().floor_stress("0"), "x"),
    ("fe floor_stress bool", lambda: _csol().floor_stress([True]), "x"),
    ("fe floor_stress mixed bool", lambda: _csol().floor_stress([0.5, True]), "x"),
    ("fe stress string", lambda: _csol().stress([["0", "1"]]), "points"),
    ("fe stress bool", lambda: _csol().stress(np.array([[True, False]])), "points"),
    ("series floor_stress string", lambda: series.floor_stress(_slab(), PointForce(), "0"), "x"),
    ("series floor_stress bool", lambda: series.floor_stress(_slab(), PointForce(), [True]), "x"),
    ("coarse_grain points bool", lambda: compare.coarse_grain(_msol(), [[True, False]]), "points"),
    ("coarse_grain points None", lambda: compare.coarse_grain(_msol(), [[None, 1.0]]), "points"),
    # None or a string where a network, a solution, contacts or a pairing is expected
    ("coarse_grain sol None", lambda: compare.coarse_grain(None, [[0.0, 1.0]]), "sol must be"),
    ("floor_stress sol None", lambda: compare.floor_stress(None, [0.0]), "sol must be"),
    ("equivalent_slab None", lambda: micro.equivalent_slab(None), "net must be"),
    ("stress contacts None", lambda: contact_stress.stress([[0.0, 1.0]], None), "contacts must be"),
    ("stress_grid contacts str", lambda: contact_stress.stress_grid([0.0, 1.0], [0.0, 1.0], "abc"),
     "contacts must be"),
    ("pipeline.run str", lambda: pipeline.run("abc"), "pairing must be"),
    ("pipeline.run network str", lambda: pipeline.run(pipeline.size_pairing(4), network="abc"), "network must be"),
    # a packing without weight or lid has no resting state (was: PackingInstabilityError)
    ("packing without gravity", lambda: micro.solve(_packing(), force=1.0, gravity=0.0), "gravity must be > 0"),
    # the one-sided continuum needs gravity: refused where the slab is made, not by solve
    ("one-sided equivalent slab g=0", lambda: micro.equivalent_slab(_net(), one_sided=True), "gravity must be > 0"),
    ("one-sided equivalent slab free walls",
     lambda: micro.equivalent_slab(_net(), walls="free", one_sided=True, gravity=1.0), "walls must be"),
    # kernel widths whose powers overflow (OverflowError) or vanish (NaN)
    ("kernel width 1e160", lambda: compare.kernel("gaussian", width=1e160), "width must be in"),
    ("kernel width 1e-160", lambda: compare.kernel("lucy", width=1e-160), "width must be in"),
    ("coarse_grain width 1e160", lambda: compare.coarse_grain(_msol(), [[0.0, 1.0]], width=1e160), "width"),
    ("floor_stress width 1e-160", lambda: compare.floor_stress(_msol(), [0.0, 0.5], width=1e-160), "width"),
    # lengths whose powers underflow (ZeroDivisionError in the mesh estimate)
    ("Slab 1e-300", lambda: Slab(1e-300, 1e-300, Material.lattice(1.0, 1.0)), "width must be in"),
    ("Slab height 1e300", lambda: Slab(1.0, 1e300, Material.lattice(1.0, 1.0)), "height must be in"),
    ("substrate depth 1e-300", lambda: Floor.substrate(Material.lattice(1.0, 1.0), 1e-300), "depth must be in"),
    # forces whose squares overflow (NaN in result.nc)
    ("PointForce 1e300", lambda: PointForce(1e300), "magnitude must be in"),
    ("micro force 1e300", lambda: micro.solve(_net(), force=1e300), "force must be in"),
    # sizes checked before allocating
    ("lattice 1e12 columns", lambda: micro.triangular_lattice(10**12, 4), "columns * rows"),
    # booleans that are not booleans ('yes' is truthy)
    ("coarse_grain full='yes'", lambda: compare.coarse_grain(_msol(), [[0.0, 1.0]], full="yes"), "full must be"),
    ("effective_moduli full_output=1", lambda: micro.effective_moduli(_net(), full_output=1), "full_output must be"),
    ("crossover progress='no'", lambda: compare.crossover.run(rows=[4], progress="no"), "progress must be"),
    ("hexagonal_packing settle='no'", lambda: micro.hexagonal_packing(11, 5, settle="no"), "settle must be"),
    # messages that named no parameter
    ("Material.lattice K1 1e-300", lambda: Material.lattice(1e-300, 1.0), "K1 must be >="),
    ("resolution 1e3", lambda: solve(_slab(), PointForce(), order=1, resolution=1e3), "resolution=1000"),
    # found by benchmarks/fuzz_boundary.py
    ("resolution 1e-300", lambda: solve(_slab(), PointForce(), order=1, resolution=1e-300), "resolution must be"),
    ("h_max 1e-300", lambda: solve(_slab(), PointForce(), order=1, h_max=1e-300), "h_max must be"),
    ("grading 1e-300 (ZeroDivisionError)", lambda: solve(_slab(), PointForce(), order=1, grading=1e-300),
     "grading must be"),
    ("MeshSpec substrate_depth 1e300", lambda: meshes.MeshSpec(4.0, 1.0, 0.05, 0.5, substrate_depth=1e300),
     "substrate_depth must be"),
    ("columns_for aspect 1e300", lambda: micro.columns_for(6, 1e300), "aspect must be"),
    ("slab_lattice aspect 1e300", lambda: micro.slab_lattice(6, aspect=1e300), "aspect must be"),
    ("dilution None (AttributeError)", lambda: micro.dilution(None), "net must be"),
    ("lattice K1/K2 1e300 (SingularStiffnessError)", lambda: micro.triangular_lattice(11, 6, K1=1e300), "K1"),
    ("micro gravity 1e300", lambda: micro.solve(_net(), gravity=1e300), "gravity must be in"),
    ("micro top_force 1e300", lambda: micro.solve(_net(), force=0.0, top_force=1e300), "top_force must be in"),
    ("packing gravity 1e300", lambda: micro.solve(_packing(), gravity=1e300), "gravity must be in"),
    ("force_distribution bin_width 1e-300", lambda: force_distribution(_msol(), bin_width=1e-300), "bin_width"),
    ("coarse_grain points 1e300", lambda: compare.coarse_grain(_msol(), [[1e300, 0.0]]), "points must lie"),
    ("coarse_grain_grid x 1e300 (IndexError)", lambda: compare.coarse_grain_grid(_msol(), [1e300], [1.0]), "x"),
    ("floor_stress x 1e300", lambda: compare.floor_stress(_msol(), [1e300]), "x must lie"),
    ("stress_line n 1e20", lambda: contact_stress.stress_line([0, 1], [0, 2], 10**20,
                                                               contact_stress.contacts(_msol())), "n must be"),
    ("from_bonds tension named", lambda: contact_stress.Contacts.from_bonds([[0, 0], [1, 0]], [[0, 1]], "0"),
     "tension"),
    ("size_pairing disorder nan", lambda: pipeline.size_pairing(6, disorder=float("nan")), "disorder must be"),
    ("size_pairing cutoff -1", lambda: pipeline.size_pairing(6, cutoff=-1.0), "cutoff must be"),
    ("size_pairing seed 'a'", lambda: pipeline.size_pairing(6, seed="a"), "seed must be"),
    ("size_pairing floor 'nope'", lambda: pipeline.size_pairing(6, floor="nope"), "floor must be"),
    ("size_pairing rtol 1j", lambda: pipeline.size_pairing(6, rtol=1j), "rtol must be"),
    ("size_pairing bulk 'yes'", lambda: pipeline.size_pairing(6, bulk="yes"), "bulk must be"),
    ("size_pairing angle 1e300", lambda: pipeline.size_pairing(6, angle=1e300), "angle must be"),
    ("fit_power_law h [True] (IndexError)", lambda: crossover.fit_power_law([True], [0.1]), "h must be"),
    ("fit_power_law err length", lambda: crossover.fit_power_law([4.0, 8.0], [0.1]), "err must have shape"),
    ("fit_power_law thresholds None (TypeError)", lambda: crossover.fit_power_law([4, 8, 16], [.4, .2, .1], None),
     "thresholds"),
    ("fit_power_law thresholds nan", lambda: crossover.fit_power_law([4, 8, 16], [.4, .2, .1], [float("nan")]),
     "thresholds"),
    ("crossover out 1.0 (TypeError)", lambda: crossover.run(rows=[4], out=1.0, progress=False), "out must be"),
    ("overlay fe 'yes'", lambda: overlay.compute(_net(), fe="yes"), "fe must be"),
    ("overlay contour_width named", lambda: overlay.compute(_net(), contour_width="1"), "contour_width"),
    ("strong_force_fraction None (AttributeError)", lambda: force_chains.strong_force_fraction(None), "sol must be"),
    ("strong_force_fraction cut above (NaN)", lambda: force_chains.strong_force_fraction(_msol(), cuts=[1e300]),
     "cuts must lie"),
    ("strong_directions None (AttributeError)", lambda: force_chains.strong_directions(None), "sol must be"),
    ("strong_directions bins 1e20", lambda: force_chains.strong_directions(_msol(), bins=10**20), "bins must be"),
    ("force_chains.study disorder None (TypeError)", lambda: force_chains.study(disorder=None), "disorder"),
    ("floor_profiles width '1'", lambda: ensemble.floor_profiles(11, 6, [0, 1], width="1"), "width must be"),
    ("relative_l2 a '0'", lambda: measures.relative_l2("0", [1.0]), "a must be"),
    ("floor_distance sol None (AttributeError)", lambda: measures.floor_distance(None, None, None), "sol must be"),
    ("floor_distance continuum None", lambda: measures.floor_distance(_msol(), None, None), "continuum must be"),
    ("scene.load None (TypeError)", lambda: slab_scene.load(None), "scene path"),
    ("parse_values None (AttributeError)", lambda: slab_study.parse_values(None), "--param"),
    # the coupling as a penalty the solve cannot balance: slab run cosserat_slab --set
    # material.mu_c=1e300 ended in a SelfCheckError traceback (relative residual 1.6e6)
    ("cosserat mu_c 1e300 (SelfCheckError)",
     lambda: continuum.CosseratMaterial.from_lame(1.0, 1.0, 1e300, 0.1), "mu_c must be in [0, 1e+06 mu]"),
    ("cosserat mu_c 1e10 mu (SelfCheckError)",
     lambda: continuum.CosseratMaterial.from_classical(Material.isotropic(2.5, 0.25), 1e10, 0.1), "mu_c must be in"),
    # below float64's epsilon no residual is small enough: CG ran its 2000 iterations first
    ("micro.solve amg_rtol 1e-300 (AmgConvergenceError after maxiter)",
     lambda: micro.solve(_net(), solver="amg", amg_rtol=1e-300), "amg_rtol must be in"),
]


@pytest.mark.parametrize("call, word", [pytest.param(c, w, id=i) for i, c, w in REFUSED])
def test_refused_by_name(call, word):
    with pytest.raises(ValueError) as err:
        call()
    assert word in str(err.value)


def test_boolean_and_real_helpers():
    assert checks.boolean("flag", np.bool_(True)) is True
    for bad in ("yes", 1, None, [True]):
        with pytest.raises(ValueError, match="flag must be True or False"):
            checks.boolean("flag", bad)
    # numeric arrays of any real dtype pass, object arrays of numbers too
    for good in ([1, 2.5], np.arange(3), np.array([1.0, 2], dtype=object), np.float32([1.5])):
        assert checks.finite_array("x", good).dtype == np.float64
    for bad in ("1", [1, "2"], [[1.0, True]], np.array([True]), [1 + 2j], None):
        with pytest.raises(ValueError, match="x must be an array of real numbers"):
            checks.finite_array("x", bad)


# ---------------------------------------------------------------- answered right instead
def test_cutoff_one_keeps_every_bond_of_a_perfect_lattice():
    # distances computed from sqrt(3)/2 rows are 1 only to round-off: 24 % of the bonds
    # of triangular_lattice(21, 12, cutoff=1.0) were lost
    perfect = micro.triangular_lattice(21, 12)
    cut = micro.triangular_lattice(21, 12, cutoff=1.0)
    assert cut.n_bonds == perfect.n_bonds
    assert np.array_equal(np.sort(cut.bonds, axis=1), np.sort(perfect.bonds, axis=1))
    # and the cutoff still cuts: just below the spacing no bond survives
    with pytest.raises(ValueError, match="connects no pair"):
        micro.triangular_lattice(21, 12, cutoff=0.999)


def test_force_distribution_without_a_tail_says_so():
    # slope was a bare NaN; now the fit is marked as not available
    d = force_distribution([1.0, 2.0, 3.0])
    assert d.tail_bins == 0 and math.isnan(d.slope) and math.isnan(d.slope_error)
    assert np.isclose(np.sum(d.density) * 0.1, 1.0)  # the histogram is still there
    rng = np.random.default_rng(0)
    e = force_distribution(-rng.exponential(1.0, 20000))
    assert e.tail_bins >= 3 and abs(e.slope + 1.0) < 0.1


def test_relative_l2_is_scale_free():
    # a load of 1e300 overflowed the squares: err_floor and err_bulk were NaN in result.nc
    rng = np.random.default_rng(1)
    a, b, w = rng.normal(size=50), rng.normal(size=50), rng.uniform(size=50)
    ref = measures.relative_l2(a, b, w)
    for s in (1e-300, 1e300):
        assert measures.relative_l2(s * a, s * b, w) == pytest.approx(ref, rel=1e-14)
    assert math.isnan(measures.relative_l2(a, np.zeros(50)))  # documented: not available


def test_nan_in_written_files_is_marked(tmp_path):
    # the NaN at the load point in continuum_stress carried no attribute saying so
    import xarray as xr

    from slab.study import write_atomic

    ds = xr.Dataset({"continuum_stress": (("gz", "gx"), np.array([[1.0, np.nan]])),
                     "err_bulk": ((), np.nan), "err_floor": ((), 0.1), "other": ((), np.nan)})
    write_atomic(ds, tmp_path / "r.nc")
    back = xr.open_dataset(tmp_path / "r.nc")
    assert "singular" in back.continuum_stress.attrs["comment"]
    assert "not available" in back.err_bulk.attrs["comment"]
    assert "not available" in back.other.attrs["comment"]
    assert "comment" not in back.err_floor.attrs  # no NaN, no comment


@pytest.mark.skipif(not engine.available(), reason="LAMMPS (extra 'lammps') cannot be loaded")
def test_deposit_without_tangential_spring_comes_to_rest():
    # kt = 0 was accepted and LAMMPS stopped on "Non-numeric atom coords" (linear_history
    # divides by kt); a vanishing kt is refused, kt = 0 pours a packing at rest
    with pytest.raises(ValueError, match="kt must be 0"):
        micro.deposit(6, 3, kt=1e-300, seed=1)
    pk = micro.deposit(6, 3, kt=0.0, seed=1)
    force, torque = pk.balance()
    # at rest to the engine's force tolerance (force_tol = 1e-5 mean weights)
    assert np.max(np.abs(force)) < 1e-5 and np.max(np.abs(torque)) < 1e-5
    assert np.all(pk.normal_forces <= 0)  # contacts only push


def _network_with(**changes):
    import dataclasses

    return dataclasses.replace(_net(), **changes)


@pytest.mark.parametrize("changes, word", [
    (dict(positions=np.full((63, 2), np.nan)), "positions must contain only finite"),  # was SingularStiffnessError
    (dict(stiffness=np.ones(3)), "stiffness must have shape"),                          # was a broadcast error
    (dict(bonds=np.array([[0, 10**6]])), "bonds must index"),                            # was IndexError
    (dict(load_particle=10**6), "load_particle must be"),
], ids=["nan positions", "short stiffness", "bond to a missing particle", "load particle"])
def test_a_network_put_together_by_hand_is_checked(changes, word):
    with pytest.raises(ValueError, match=word):
        _network_with(**changes)


# ---------------------------------------------------------------- the command line
@pytest.mark.parametrize("args, word", [
    (["sweep", "isotropic_rigid", "--seeds", "1000000000000"], "--seeds must be in"),   # was MemoryError
    (["sweep", "isotropic_rigid", "-p", "micro.rows=4:5:100000000"], "num in"),
    (["sweep", "isotropic_rigid", "-p", "micro.rows=4,5", "--seeds", "100000"], "a study holds at most"),
    (["run", "isotropic_rigid", "--set", "compare.width=1e-160"], "compare.width"),     # named no key
    (["run", "isotropic_rigid", "--set", "load.magnitude=1e300"], "load.magnitude"),    # NaN in result.nc
    (["tradeoff", "isotropic_rigid", "--widths", "1e-300"], "--widths"),                # after minutes of work
    (["tradeoff", "isotropic_rigid", "--orders", "1.5"], "--orders"),                    # int(1.5) = 1, silently
    (["run", "cosserat_slab", "--set", "material.mu_c=1e300"], "mu_c must be in"),       # SelfCheckError traceback
], ids=["seeds 1e12", "range num 1e8", "product 2e5", "compare.width", "magnitude 1e300", "tradeoff widths",
        "tradeoff orders", "cosserat mu_c 1e300"])
def test_cli_refuses_by_name_before_the_work(args, word, tmp_path, capsys):
    from slab.cli import main

    code = main([*args, "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and word in err and "Traceback" not in err
    assert not (tmp_path / "o" / "points").exists()  # nothing was computed


@pytest.mark.parametrize("call, word", [
    (lambda: continuum.CosseratMaterial.from_classical(Material.isotropic(1.0, 0.3), None, 0.1), "mu_c must be"),
    (lambda: continuum.CosseratMaterial.from_classical(Material.isotropic(1.0, 0.3), 0.5, 1e300), "length"),
    (lambda: continuum.CosseratMaterial.from_lame(1e300, 1.0, 0.5, 0.1), "lam must be"),
], ids=["mu_c None (TypeError)", "length 1e300 (OverflowError)", "lam 1e300 (named no parameter)"])
def test_cosserat_materials_refused_by_name(call, word):
    with pytest.raises(ValueError, match=word):
        call()


@pytest.mark.parametrize("attr, value", [("CYCLE", "compiledd"), ("SETUP", "lanczoss")])
def test_a_misspelt_amg_class_switch_is_refused(attr, value, monkeypatch):
    # AmgFactor.CYCLE / SETUP are set by hand (README); a misspelt value silently ran pyamg's
    # cycle / set-up instead of the one asked for
    from core.linsolve import AmgFactor

    monkeypatch.setattr(AmgFactor, attr, value)
    with pytest.raises(ValueError, match=f"AmgFactor.{attr} must be one of"):
        micro.solve(_net(), solver="amg")

