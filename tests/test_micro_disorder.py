"""The seed's disordered ensemble: ~12 % dilution, few (weak) tensile forces, exponential
tail of P(f/<f>) with log-slope about -3.8 -- and the reading of "+-0.04 d" behind it.

The full 100-system ensemble is benchmarks/micro_disorder.py (100 systems: dilution
12.2 %, tail slope -3.46 +- 0.04 for f/<f> >= 2, -3.7 for >= 2.2, -3.9 for >= 2.5).
Here 20 systems: the slope's standard error is ~0.1, so the window of 0.6 around -3.8
covers the fitted value's noise (3 sigma) and the fit-window dependence above.
"""

import numpy as np
import pytest

import micro
from micro.distribution import force_distribution
from micro.lattice import SEED_ENSEMBLE


@pytest.fixture(scope="module")
def ensemble():
    nets = [micro.triangular_lattice(**SEED_ENSEMBLE, seed=s) for s in range(20)]
    sols = [micro.compress(n, strain=0.01) for n in nets]
    return nets, sols


def test_seed_reading_dilution(ensemble):
    nets, _ = ensemble
    dil = np.array([micro.dilution(n) for n in nets])
    assert 0.11 < dil.mean() < 0.13


def test_other_readings_dilute_far_more():
    # "+-0.04" read as the amplitude (uniform, exact sign, gaussian sd, radial) gives 28-37 %
    for kind in micro.DISORDER_KINDS:
        dil = np.mean([micro.dilution(micro.triangular_lattice(31, 35, disorder=0.04, cutoff=1.02, seed=s,
                                                               disorder_kind=kind, layout="staggered"))
                       for s in range(3)])
        assert dil > 0.25, kind


def test_force_distribution_tail_and_few_tensile(ensemble):
    _, sols = ensemble
    forces = [s.bond_forces[s.bond_forces != 0] for s in sols]
    allf = np.concatenate(forces)
    # few tensile forces, and weak ones: they carry under 5 % of the total force
    assert np.abs(allf[allf > 0]).sum() < 0.05 * np.abs(allf).sum()
    d = force_distribution(forces)
    assert abs(d.slope + 3.8) < 0.6, (d.slope, d.slope_error)
    # a perfect lattice under the same compression: all forces equal, no tail at all
    perfect = micro.compress(micro.triangular_lattice(31, 35, layout="staggered"))
    assert np.ptp(perfect.bond_forces) < 1e-12


def test_tail_fit_recovers_a_known_exponential():
    rng = np.random.default_rng(0)
    f = rng.exponential(1.0, size=200_000)  # P(f/<f>) = exp(-f/<f>): slope -1
    d = force_distribution(f, tail_from=1.0)
    assert abs(d.slope + 1.0) < 4 * d.slope_error + 0.01
    g = rng.gamma(4.0, 0.25, size=200_000)  # tail exp(-4 f) f^3: local slope -> -4 + 3/f
    d = force_distribution(g, tail_from=2.0, min_count=20)
    lo, hi = d.tail_range
    expected = -4.0 + 3.0 / np.sqrt(lo * hi)
    assert abs(d.slope - expected) < 0.3


def test_disordered_solution_balanced(ensemble):
    _, sols = ensemble
    for s in sols[:5]:
        assert np.abs(s.net_forces()).max() < 1e-10 * np.abs(s.bond_forces).max()
