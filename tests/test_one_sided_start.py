"""Starting the one-sided Newton iteration from another mesh's solve (``start=``, the stages of
``mesh="wedge"``), and the smooth ``cos2`` load of the uniform load's second moment
(``continuum.solve(..., load_profile="cos2")``)."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from continuum import (
    CosseratMaterial,
    Material,
    PointForce,
    Slab,
    fem,
    one_sided,
    solve,
)
from continuum.load import COS2_LOAD_WIDTH, ONE_SIDED_LOAD_WIDTH
from continuum.resolution import ONE_SIDED_BAND, ONE_SIDED_FAN, mesh_spec
from continuum.single import solve_once
from meshes import slab_mesh

ROW = math.sqrt(3.0) / 2


def _slab(rows=10):
    """The paper's geometry (L/h = 3.19, F / (g h^2) = 0.21) at ``rows`` rows."""
    h = (rows - 1) * ROW
    return (Slab(width=float(round(80.0 / (29 * ROW) * h)), height=h,
                 material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0 / ROW),
            PointForce(150.0 * ((rows - 1) / 29) ** 2))


def _on(sl, force, mesh, **kw):
    fe, info, _ = one_sided.assemble_and_solve(sl, force, mesh, order=2, load_width=1.0, **kw)
    return fe, info


def test_a_start_from_another_mesh_reaches_the_same_minimiser():
    # the energy is convex: from the coarse solve's displacement the iteration ends where it
    # ends from the gravity state, to the Newton tolerance; from the solve's own displacement on
    # its own mesh it is already balanced (P2 interpolated at its own nodes is itself)
    sl, force = _slab()
    coarse = solve(sl, force, order=2, resolution=0.25)
    mesh = slab_mesh(mesh_spec(sl, 0.5, order=2))
    fe_cold, cold = _on(sl, force, mesh)
    fe_warm, warm = _on(sl, force, mesh, start=coarse)
    assert warm["start"] == {"n_dofs": coarse.info["n_dofs"], "resolution": 0.25} and cold["start"] is None
    assert np.abs(fe_warm.x - fe_cold.x).max() <= 1e-7 * np.abs(fe_cold.x).max()
    e_cold, e_warm = cold["newton"]["energy"][-1], warm["newton"]["energy"][-1]
    assert abs(e_warm - e_cold) <= 1e-10 * abs(e_cold)
    assert np.all(np.diff(warm["newton"]["energy"]) <= 1e-12 * abs(e_cold))  # every step lowers it
    own = solve(sl, force, order=2, resolution=0.5)
    _, again = _on(sl, force, own.mesh, start=own)
    assert again["newton"]["iterations"] == 0


@pytest.mark.parametrize("change, match", [
    ({"force": PointForce(10.0)}, "force differs from"),
    ({"load_width": 2.0}, "load_width differs from"),
    ({"load_profile": "cos2"}, "load_profile differs from"),
    ({"force": PointForce(10.0), "load_width": 2.0}, "force, load_width differ from"),
])
def test_a_start_that_solves_another_problem_is_refused(change, match):
    sl, force = _slab()
    coarse = solve(sl, force, order=2, resolution=0.25)
    mesh = slab_mesh(mesh_spec(sl, 0.25, order=2))
    kw = {"load_width": 1.0, **change}
    f = kw.pop("force", force)
    with pytest.raises(ValueError, match=rf"start: .*{match}"):
        one_sided.assemble_and_solve(sl, f, mesh, order=2, start=coarse, **kw)
    with pytest.raises(ValueError, match="start: sol must be the solution of a one-sided slab"):
        one_sided.assemble_and_solve(sl, force, mesh, order=2, load_width=1.0, start=mesh)


def test_the_wedge_mesh_is_found_in_stages_each_started_from_the_one_before():
    sl, force = _slab()
    s = solve(sl, force, resolution=0.5, mesh="wedge")
    info = s.info
    stages = one_sided.WEDGE_STAGES
    assert [p["resolution"] for p in info["wedge_stages"]] == [0.5] * (len(stages) - 1)
    # the stages before the last only find the edge: balanced to WEDGE_STAGE_RTOL, the answer to the default
    assert [p["rtol_newton"] for p in info["wedge_stages"]] == [one_sided.WEDGE_STAGE_RTOL] * (len(stages) - 1)
    assert info["rtol_newton"] == 1e-10 and info["newton"]["residual"][-1] <= 1e-10
    assert info["start"]["n_dofs"] == info["wedge_stages"][-1]["n_dofs"] < info["n_dofs"]
    assert info["wedge_band"]["size"] == pytest.approx(stages[-1][0] * ONE_SIDED_BAND * sl.height / 0.5)
    assert info["fan"]["size"] == pytest.approx(stages[-1][1] * ONE_SIDED_FAN * sl.height / 0.5)
    total = force.magnitude + sl.gravity * sl.height * sl.width
    assert abs(s.floor_force + total) <= 1e-10 * total


def test_band_and_fan_scales_scale_those_sizes_only():
    sl, _ = _slab()
    band = ((0.0, sl.height), (-3.0, 0.0))
    base = mesh_spec(sl, 0.5, band=band)
    fine = mesh_spec(sl, 0.5, band=band, band_scale=0.25, fan_scale=0.5)
    assert fine.band_size == pytest.approx(0.25 * base.band_size)
    assert fine.fan_size == pytest.approx(0.5 * base.fan_size)
    assert (fine.h_min, fine.h_max, fine.grading) == (base.h_min, base.h_max, base.grading)
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(ValueError, match="band_scale"):
            mesh_spec(sl, 0.5, band=band, band_scale=bad)
        with pytest.raises(ValueError, match="fan_scale"):
            mesh_spec(sl, 0.5, fan_scale=bad)


def test_the_default_cos2_width_has_the_uniform_loads_second_moment():
    # w^2 (1/12 - 1/(2 pi^2)) = d^2 / 12, integrated from the profile the load vector is made of
    w = COS2_LOAD_WIDTH
    total = quad(lambda x: fem.load_profile(x, w, "cos2"), -w / 2, w / 2, epsabs=1e-14)[0]
    second = quad(lambda x: x * x * fem.load_profile(x, w, "cos2"), -w / 2, w / 2, epsabs=1e-14)[0]
    assert total == pytest.approx(1.0, abs=1e-12)
    assert second == pytest.approx(ONE_SIDED_LOAD_WIDTH ** 2 / 12, rel=1e-12)
    sl, force = _slab()
    s = solve(sl, force, order=2, resolution=0.25, load_profile="cos2")
    assert s.info["load"]["profile"] == "cos2" and s.info["load"]["width"] == pytest.approx(1.5970, abs=1e-4)
    assert solve(sl, force, order=2, resolution=0.25, load_profile="cos2", load_width=2.0).info["load"]["width"] == 2.0
    assert solve(sl, force, order=2, resolution=0.25).info["load"] | {} == {
        "width": 1.0, "profile": "uniform", "unit": s.info["load"]["unit"]}


def test_load_profile_refusals():
    sl, force = _slab()
    with pytest.raises(ValueError, match="load_profile must be one of"):
        solve(sl, force, load_profile="gauss")
    with pytest.raises(ValueError, match="load_width=0 is the point force"):
        solve(sl, force, load_profile="cos2", load_width=0)
    linear = Slab(width=3.0, height=1.0, material=Material.lattice(1.0, 1.0), gravity=1.0)
    with pytest.raises(ValueError, match="a linear slab takes the point force"):
        solve(linear, PointForce(1.0), load_profile="cos2")
    cos = Slab(width=3.0, height=1.0, material=CosseratMaterial.from_lame(1.0, 1.0, 0.5, 0.1))
    with pytest.raises(ValueError, match="a Cosserat slab takes the point force"):
        solve(cos, PointForce(1.0), load_profile="uniform")
    # solve_once with the profile but no width: the profile's default width sizes mesh and load alike
    once = solve_once(sl, force, 2, 0.25, one_sided_options={"load_profile": "cos2"})
    assert once.info["load"]["width"] == COS2_LOAD_WIDTH


def test_a_narrow_load_on_the_wedge_mesh_is_balanced_not_refused_as_a_mechanism():
    # its last stage, started from the one before, repeated a full step that changed neither
    # the open/closed set nor the out-of-balance force (7e-6 of the load) three times and was
    # refused as "no stable equilibrium"; it is a soft mode near the minimiser, which the
    # iteration leaves (one_sided.STALLED_RESIDUAL): balanced in about 220 steps
    sl, force = _slab()
    s = solve(sl, force, resolution=0.25, mesh="wedge", load_width=0.01)
    nt = s.info["newton"]
    assert nt["residual"][-1] <= 1e-10 and s.info["check"]["status"] == "ok"
    E = np.array(nt["energy"])
    assert np.all(np.diff(E) <= 1e-12 * np.abs(E).max())
    total = force.magnitude + sl.gravity * sl.height * sl.width
    assert abs(s.floor_force + total) <= 1e-10 * total
