"""Crossover study: the micro-continuum distance falls as a power of the size."""

import csv
import math
import os
import re

import numpy as np
import pytest

import micro
from compare import crossover
from compare.force_chains import strong_force_fraction


def test_power_law_fit_recovers_exponent_and_thresholds():
    h = np.array([5.0, 10.0, 20.0, 40.0, np.nan])
    err = 4.0 * h**-1.3
    err[2] = np.nan  # skipped, not fitted
    f = crossover.fit_power_law(h, err)
    assert f["exponent"] == pytest.approx(-1.3, rel=1e-12)
    assert f["prefactor"] == pytest.approx(4.0, rel=1e-12)
    for t in crossover.THRESHOLDS:
        assert 4.0 * f["h_at"][t] ** -1.3 == pytest.approx(t, rel=1e-12)
    assert f["measured_at"][0.1] == 40.0 and f["measured_at"][0.01] is None
    assert f["exponent_stderr"] == pytest.approx(0.0, abs=1e-12)  # an exact power law: no scatter
    assert f["h_range"] == (5.0, 40.0) and f["n_points"] == 3
    rising = crossover.fit_power_law([1.0, 2.0, 4.0], [0.1, 0.2, 0.4])
    assert rising["h_at"][0.05] == math.inf


def test_power_law_fit_through_fewer_than_three_sizes_is_refused():
    with pytest.raises(ValueError, match="at least 3 sizes.*got 2 of 3"):
        crossover.fit_power_law([1.0, 2.0, 4.0], [0.1, 0.05, np.nan])
    assert "got 2 of 2" in crossover.fit_or_reason([1.0, 2.0], [0.1, 0.05])


def test_power_law_fit_standard_error_matches_linear_regression():
    """The exponent's standard error is the textbook one of the log-log regression
    (scipy.stats.linregress, an independent implementation)."""
    from scipy import stats

    rng = np.random.default_rng(3)
    h = np.geomspace(3.0, 200.0, 7)
    err = 0.3 * h**-0.9 * np.exp(0.1 * rng.standard_normal(h.size))
    f = crossover.fit_power_law(h, err)
    ref = stats.linregress(np.log(h), np.log(err))
    assert f["exponent"] == pytest.approx(ref.slope, rel=1e-12)
    assert f["exponent_stderr"] == pytest.approx(ref.stderr, rel=1e-10)
    assert f["log_prefactor_stderr"] == pytest.approx(ref.intercept_stderr, rel=1e-10)
    assert f["exponent_stderr"] > 0


def test_thresholds_outside_the_measured_sizes_are_flagged_extrapolations():
    h = np.array([6.06, 12.1, 24.2, 48.5])
    f = crossover.fit_power_law(h, 0.3 * h**-1.0)  # 10 % at h = 3, 5 % at 6, 1 % at 30
    assert f["extrapolated"] == {0.1: True, 0.05: True, 0.01: False}
    line = crossover.fit_text("err_floor", f)
    assert "10%: h/d=3 extrapolated" in line and "1%: h/d=30," not in line and "1%: h/d=30" in line
    assert "+- 0.000" in line and "fitted over h/d = 6.06 to 48.5 (4 sizes)" in line
    assert crossover.fit_text("err_cg", "too few").startswith("err_cg: not fitted: too few")


@pytest.fixture(scope="module")
def iso_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("crossover")
    return crossover.run(rows=[8, 16, 32, 64], out=str(out), progress=False), out


def test_isotropic_error_falls_as_one_over_h(iso_study):
    """With the equivalent-slab mapping the floor-force error falls like 1/h: each
    doubling of the size halves it (the lattice discreteness, not a fitted parameter)."""
    res, _ = iso_study
    e = res.column("err_floor")
    ratios = e[:-1] / e[1:]
    # err_floor leaves out the contacts within 5d/4 of the walls (compare.measures); on a
    # rigid floor the rest still feels the corner of floor and roller wall, so a doubling
    # divides the error by 1.7 to 2.3 over h = 6 d to 55 d rather than by exactly 2
    assert np.all(ratios > 1.6) and np.all(ratios < 2.4)
    assert -1.05 < res.fit["err_floor"]["exponent"] < -0.85
    # the bulk field converges too, once the slab is deep enough for the kernel
    b = res.column("err_bulk")
    assert np.all(np.diff(b[np.isfinite(b)]) < 0)
    # crossover sizes are ordered and bracket the measured sizes sensibly
    h_at = res.fit["err_floor"]["h_at"]
    assert h_at[0.1] < h_at[0.05] < h_at[0.01]
    assert res.column("h")[-1] > h_at[0.01] * 0.5


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _numbers(line):
    return [float(t) for t in _NUMBER.findall(line)]


def test_outputs_written_and_consistent(iso_study):
    res, out = iso_study
    for name in ("crossover.png", "crossover.pdf", "crossover_profiles.png", "crossover_profiles.pdf"):
        assert os.path.getsize(out / name) > 1000, name
    with open(out / "crossover.png", "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    with open(out / "crossover.pdf", "rb") as fh:
        assert fh.read(5) == b"%PDF-"
    # the CSV is the table: every column of every size, values exactly as computed
    with open(out / "crossover.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["rows"]) for r in rows] == [8, 16, 32, 64]
    assert list(rows[0]) == list(res.table[0])
    for r, t in zip(rows, res.table):
        for k, v in t.items():
            assert float(r[k]) == pytest.approx(float(v), rel=1e-12, abs=0.0), k
    # the text report has one line per size with its distances, and the fitted exponents
    lines = (out / "crossover.txt").read_text().splitlines()
    for t in res.table:
        line = [ln for ln in lines if _numbers(ln)[:2] == [t["rows"], t["columns"]]]
        assert len(line) == 1, (t["rows"], lines)
        nums = _numbers(line[0])
        for m in ("err_floor", "err_cg", "err_bulk"):
            assert any(math.isclose(x, t[m], rel_tol=5e-3) for x in nums), (m, line[0])
    for m, fit in res.fit.items():
        line = [ln for ln in lines if ln.startswith(m)]
        assert len(line) == 1, m
        assert any(math.isclose(x, fit["exponent"], abs_tol=1e-3) for x in _numbers(line[0])), line[0]


def test_profiles_balance_the_load(iso_study):
    """Micro floor forces per length and the continuum floor stress both carry the unit
    load (the floor shares: a half cell at each wall)."""
    res, _ = iso_study
    for pr in res.profiles:
        assert np.sum(pr["share"] * pr["micro"]) == pytest.approx(-1.0, abs=1e-10)
    for pr, row in zip(res.profiles, res.table):
        assert np.sum(pr["share"]) == pytest.approx(row["L"], abs=1e-12)


@pytest.mark.parametrize("K1,floor", [(0.1, "rigid"), (1.0, ("winkler", 0.5, 0.5))])
def test_anisotropic_and_compliant_floor_converge(K1, floor):
    res = crossover.run(rows=[8, 16, 32, 64], K1=K1, K2=1.0, floor=floor, bulk=False, progress=False)
    e = res.column("err_floor")
    assert e[-1] < e[0] / 4
    assert res.fit["err_floor"]["exponent"] < -0.7


def test_bad_input():
    with pytest.raises(ValueError, match="rows"):
        crossover.run(rows=[2], progress=False)
    with pytest.raises(ValueError, match="width"):
        crossover.run(rows=[8], width=0.0, progress=False)
    with pytest.raises(ValueError, match="walls"):
        crossover.run(rows=[8], walls="clamped", progress=False)
    with pytest.raises(ValueError, match="K1"):
        crossover.run(rows=[8], K1=0.0, progress=False)


# ---------------------------------------------------------------------------- force chains
def test_force_fraction_balances_every_cut():
    """Across every cut between rows the bonds carry the whole vertical load (roller
    walls push horizontally), and the strong forces carry part of it."""
    net = micro.triangular_lattice(31, 20, disorder=0.1, seed=4)
    sol = micro.solve(net, force=1.0, angle=70.0)
    ff = strong_force_fraction(sol)
    assert np.max(np.abs(ff.total - 1.0)) < 1e-10
    # strong forces can carry more than the load: weak bonds may pull (tension)
    assert np.all(ff.strong > 0.3)
    assert np.all(np.diff(ff.depth) < 0)
    sl = strong_force_fraction(sol, mean="slice")
    assert np.max(np.abs(sl.total - 1.0)) < 1e-10


def test_uniform_load_on_perfect_lattice_is_carried_by_the_oblique_bonds():
    """Under a uniform top load a perfect lattice on a frictionless floor is uniformly
    compressed: all crossing (oblique) bonds carry equal forces, larger than the global
    mean (which the nearly idle horizontal bonds pull down), so strong = total = 1."""
    net = micro.triangular_lattice(21, 12)
    sol = micro.solve(net, force=0.0, top_force=0.1, floor="frictionless")
    ff = strong_force_fraction(sol)
    assert np.allclose(ff.strong, 1.0, atol=1e-10)
    with pytest.raises(ValueError, match="mean"):
        strong_force_fraction(sol, mean="median")


def test_matrix_of_anisotropies_and_floors(tmp_path):
    """The strongly anisotropic lattice (K1/K2 = 0.01) looks non-elastic longer: at the
    smallest size it is farther from its continuum than the isotropic one, yet all
    converge."""
    res = crossover.run_matrix(rows=[4, 16, 64], K1s=(1.0, 0.01), floors=("rigid",), bulk=False,
                               out=str(tmp_path), progress=False)
    assert set(res) == {(1.0, "rigid"), (0.01, "rigid")}
    iso, aniso = res[(1.0, "rigid")].column("err_floor"), res[(0.01, "rigid")].column("err_floor")
    assert aniso[0] > 2 * iso[0]
    assert aniso[-1] < aniso[0] / 10 and iso[-1] < iso[0] / 10
    text = (tmp_path / "matrix.txt").read_text()
    assert "0.01" in text and "rigid" in text
    assert (tmp_path / "matrix.png").stat().st_size > 10_000
