"""Regressions from a user's audit: bad input refused with a clear ValueError, interface
calls that work as spelled, command-line runs that say what they modelled.

Each test reproduces a problem that was found (a traceback from inside numpy or Python, a
study that silently ran a different network than its scene, figures without parameters)
and asserts the fixed behaviour.
"""

import json

import numpy as np
import pytest

import compare
import micro
from continuum import Material, Slab
from micro.distribution import force_distribution
from core import checks


# ---------------------------------------------------------------------------- continuum
@pytest.mark.parametrize("bad", [None, [0.0], "a"])
def test_orthotropic_refuses_non_numbers_by_name(bad):
    # the label used to format C11 with :g before validation: TypeError from str.format
    with pytest.raises(ValueError, match="C11 must be a real number"):
        Material.orthotropic(bad, 1.0, 0.0, 1.0)


def test_huge_moduli_do_not_overflow_the_definiteness_check():
    # C12**2 raised OverflowError for moduli ~1e300; the check is scale free now
    big = Material.lattice(1e300, 1e300)
    unit = Material.lattice(1.0, 1.0)
    np.testing.assert_allclose(big.matrix / 1e300, unit.matrix, rtol=1e-14)
    with pytest.raises(ValueError, match="positive definite"):
        Material.orthotropic(1e300, 1e300, 1e300, 1.0)


def test_choice_refuses_arrays_and_lists():
    # a one-element array passed ``value in allowed`` and was stored as Slab.walls
    for bad in (np.array(["roller"]), ["roller"], None, 1):
        with pytest.raises(ValueError, match="walls must be one of"):
            Slab(width=4.0, height=1.0, material=Material.lattice(1.0, 1.0), walls=bad)
    assert checks.choice("walls", np.str_("free"), ("roller", "free")) == "free"


# ---------------------------------------------------------------------------- micro
@pytest.mark.parametrize("bad", ["a", 1.5, -1, True])
def test_lattice_seed_is_checked(bad):
    # these reached numpy's SeedSequence (TypeError / ValueError from bit_generator.pyx)
    with pytest.raises(ValueError, match="seed must be"):
        micro.triangular_lattice(11, 6, disorder=0.1, seed=bad)


def test_lattice_seed_numpy_integer_is_the_same_seed():
    a = micro.triangular_lattice(11, 6, disorder=0.1, seed=np.int64(3)).positions
    b = micro.triangular_lattice(11, 6, disorder=0.1, seed=3).positions
    c = micro.triangular_lattice(11, 6, disorder=0.1, seed=4).positions
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_force_distribution_takes_solutions():
    # passing a solution raised TypeError: 'MicroSolution' object is not subscriptable
    sol = micro.solve(micro.triangular_lattice(11, 6))
    ref = force_distribution(sol.bond_forces)
    one = force_distribution(sol)
    two = force_distribution([sol, sol])
    assert one.n_forces == ref.n_forces and np.array_equal(one.counts, ref.counts)
    assert two.n_forces == 2 * ref.n_forces and np.array_equal(two.counts, 2 * ref.counts)
    for bad in (None, 1.0, [], [[np.nan]]):
        with pytest.raises(ValueError, match="forces"):
            force_distribution(bad)


# ---------------------------------------------------------------------------- compare
def test_coarse_grain_narrow_kernel_is_bounded_and_exact(monkeypatch):
    # width=1e-9 split every bond into 1e9 pieces: MemoryError (1.6 TiB) from numpy
    from compare import contact_stress as cg

    sol = micro.solve(micro.triangular_lattice(11, 6))
    pts = np.array([[0.0, 2.0], [0.25, 3.1], [1.0, 2.6], [-0.7, 1.4]])
    tiny = compare.coarse_grain(sol, pts, width=1e-9)
    assert tiny.shape == (4, 3) and np.all(np.isfinite(tiny))
    # capping the pieces changes only the search radius, never the exact line integrals:
    # at w = 0.01 (cutoff 0.03, ~33 pieces per bond uncapped) the two agree to round-off
    capped = compare.coarse_grain(sol, pts, width=0.01)
    monkeypatch.setattr(cg, "MAX_PIECES", 10**6)
    free = compare.coarse_grain(sol, pts, width=0.01)
    assert np.max(np.abs(free)) > 0
    np.testing.assert_allclose(capped, free, rtol=0, atol=1e-12 * np.max(np.abs(free)))


# ---------------------------------------------------------------------------- slab
def test_green_unwritable_out_is_one_line_error(tmp_path, capsys):
    from slab.cli import main

    blocker = tmp_path / "file"
    blocker.write_text("")
    code = main(["green", "--out", str(blocker / "sub"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "cannot be written" in err and "Traceback" not in err


def _capture_figures(monkeypatch):
    import slab.run as run

    figs = {}
    monkeypatch.setattr(run, "save_figure", lambda fig, out, stem: figs.setdefault(stem, fig) and [])
    return figs


def test_run_figures_carry_parameters_and_one_colour_scale(tmp_path, monkeypatch):
    from slab.cli import main

    figs = _capture_figures(monkeypatch)
    code = main(["run", "isotropic_rigid", "--set", "micro.rows=5", "--set", "material.K1=0.5",
                 "--set", "load.angle=60", "--out", str(tmp_path), "--quiet"])
    assert code == 0
    title = figs["floor_profile"].axes[0].get_title()
    assert "K1=0.5" in title and "5 rows" in title and "angle 60" in title
    bulk = figs["bulk_fields"]
    assert "K1=0.5" in bulk._suptitle.get_text()
    panels = [ax for ax in bulk.axes if ax.get_title()]
    # micro, continuum, their difference; lengths in slab heights
    assert len(panels) == 3 and all(ax.get_xlabel() == "x / h" for ax in panels)
    assert panels[0].get_ylabel() == "z / h"
    levels = [ax.collections[0].levels if hasattr(ax.collections[0], "levels") else None for ax in panels]
    if levels[0] is None:  # matplotlib >= 3.8: the ContourSet is the artist itself
        levels = [[c for c in ax.get_children() if hasattr(c, "levels")][0].levels for ax in panels]
    np.testing.assert_array_equal(levels[0], levels[1])           # micro and continuum on one scale
    assert levels[2][0] == -levels[2][-1]                         # the difference centred on zero


def test_force_distribution_figure_leaves_empty_bins_out(tmp_path, monkeypatch):
    import xarray as xr

    from slab.run import figures

    figs = _capture_figures(monkeypatch)
    hist = np.array([0.5, 0.3, 0.0, 0.1, 0.0, 0.0])
    ds = xr.Dataset({"force_hist": ("force_bin", hist)}, coords={"force_bin": np.arange(6) * 0.5 + 0.25},
                    attrs={"scene_json": json.dumps({"material": {"kind": "lattice", "K1": 1.0, "K2": 2.0}})})
    figures(ds, tmp_path, "t")
    ax = figs["force_distribution"].axes[0]
    y = ax.lines[0].get_ydata()
    np.testing.assert_array_equal(y, hist[hist > 0])
    assert "K2=2" in ax.get_title()


def _scene(**sections):
    from slab import scene

    d = {"scene": {"name": "t", "models": ["continuum", "micro"], "outputs": ["floor_profile"]},
         "material": {"kind": "lattice", "K1": 1.0, "K2": 1.0}}
    for k, v in sections.items():
        d.setdefault(k, {}).update(v)
    return scene.from_dict(d, source="test.toml")


def test_crossover_runs_the_scene_network_not_a_perfect_lattice():
    # the crossover point used to build the perfect lattice whatever the scene's disorder
    from slab.crossover import crossover_point, crossover_scene

    perfect = crossover_point(crossover_scene(_scene(micro={"rows": 6})))
    dis = [crossover_point(crossover_scene(_scene(micro={"rows": 6, "disorder": 0.1, "seed": s})))
           for s in (0, 1)]
    e0, e1, e2 = (float(d["err_floor"]) for d in (perfect, *dis))
    assert len({e0, e1, e2}) == 3  # each network its own answer


@pytest.mark.parametrize("sections, key", [({"micro": {"rows": 6, "one_sided": True}}, "micro.one_sided"),
                                           ({"micro": {"rows": 6}, "load": {"gravity": 0.01}}, "load.gravity")])
def test_crossover_refuses_what_it_cannot_model(sections, key):
    from slab.crossover import crossover_scene
    from slab.scene import SceneError
    from slab.study import StudyError

    # one-sided springs without gravity: refused when the scene is read (a crossover of
    # one-sided springs under gravity is modelled: tests/test_cli.py)
    with pytest.raises((StudyError, SceneError), match=key):
        crossover_scene(_scene(**sections))


def test_coarse_floor_stress_is_float_even_out_of_reach():
    # bincount over no pairs returned int zeros: array([0]) of dtype int64
    sol = micro.solve(micro.triangular_lattice(11, 6))
    far = compare.floor_stress(sol, [100.0, 200.0])
    assert far.dtype == np.float64 and np.array_equal(far, [0.0, 0.0])


def test_overlay_refuses_bad_widths_and_grids_by_name():
    from compare import overlay

    net = micro.triangular_lattice(11, 6)
    # these were IndexError (empty widths, a 1-point grid) and MemoryError (a 1e5 x 1e5 grid)
    for kw, word in ((dict(widths=()), "widths"), (dict(grid=(1, 1)), "grid"), (dict(grid=(10**5, 10**5)), "grid"),
                     (dict(grid=5), "grid")):
        with pytest.raises(ValueError, match=word):
            overlay.compute(net, **kw)


def test_compare_unwritable_folder_is_a_value_error(tmp_path):
    from compare import crossover as cc

    blocker = tmp_path / "file"
    blocker.write_text("")
    # FileNotFoundError / NotADirectoryError from os.makedirs before; now refused before the work
    with pytest.raises(ValueError, match="cannot be created"):
        cc.run(rows=[4], out=str(blocker / "sub"), progress=False)


def test_one_sided_must_be_a_bool():
    net = micro.triangular_lattice(11, 6)
    with pytest.raises(ValueError, match="one_sided must be True or False"):
        micro.solve(net, one_sided="no", gravity=0.01)  # truthy: used to run the active set
    a = micro.solve(net, one_sided=np.bool_(False)).bond_forces
    assert np.array_equal(a, micro.solve(net).bond_forces)


def test_unstable_one_sided_scene_is_one_line_error(tmp_path, capsys):
    # one-sided springs without gravity pre-stress leave a mechanism (an earlier solver cycled
    # instead): this was a traceback from the CLI
    from slab.cli import main

    code = main(["run", "one_sided_gravity", "--set", "load.gravity=0", "--set", "micro.rows=6",
                 "--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "mechanism" in err and "gravity pre-stress" in err and "Traceback" not in err
    assert err.count("\n") == 1


def test_cli_warnings_are_one_line_and_still_recordable(tmp_path):
    import subprocess
    import sys
    import warnings

    from continuum.material import NearSingularMaterialWarning
    from slab.cli import main

    args = ["green", "--K1", "0.01", "--K2", "1", "--order", "1", "--points", "5", "--out", str(tmp_path), "--quiet"]
    # in a process of its own: pytest records warnings instead of printing them
    run = subprocess.run([sys.executable, "-m", "slab.cli", *args], capture_output=True, text=True, timeout=120)
    err = run.stderr
    # the warning used to come with the package's source line under it
    assert run.returncode == 0 and "slab green: warning:" in err and "NearSingularMaterialWarning" in err
    assert err.count("\n") == err.count("warning:")
    before = warnings.formatwarning
    with pytest.warns(NearSingularMaterialWarning):
        main(args)
    assert warnings.formatwarning is before


# ---------------------------------------------------------------- FE solution edge cases
def test_fe_and_series_floor_stress_shapes_agree():
    from continuum import Material, PointForce, Slab, series, solve

    slab_ = Slab(4.0, 1.0, Material.lattice(1.0, 1.0))
    sol = solve(slab_, PointForce(), order=1)
    assert sol.floor_stress([]).shape == (0,)
    assert sol.floor_displacement([]).shape == (0,)
    assert series.floor_stress(slab_, PointForce(), []).shape == (0,)
    fe0, se0 = sol.floor_stress(0.5), series.floor_stress(slab_, PointForce(), 0.5)
    assert np.shape(fe0) == np.shape(se0) == ()
    assert series.floor_traction(slab_, PointForce(), 0.5).shape == (2,)
    # the scalar path gives the same number as the array path
    assert float(se0) == series.floor_stress(slab_, PointForce(), [0.5])[0]
    assert float(fe0) == sol.floor_stress([0.5])[0]


def test_tiny_h_min_refused_before_gmsh():
    from continuum import Material, PointForce, Slab, solve

    with pytest.raises(ValueError, match=r"h_min must be >= 1e-9 \* max"):
        solve(Slab(4.0, 1.0, Material.lattice(1.0, 1.0)), PointForce(), order=1, h_min=1e-12)
