"""Networks near a mechanism: ``micro.solve`` refuses a bond force far beyond the load.

The case that made the bound: seed 616 of the disordered network of ``compare.ensemble``
(disorder 0.02, cutoff 1.02, 13 x 8) has its loaded particle on its two horizontal bonds
alone, about 0.3 degrees from collinear; the exact linear answer to a unit force is
balanced, with bond forces of 187 F and displacements of 4e5 d.
"""

import math

import numpy as np
import pytest

import micro
from slab import cli


def near_mechanism():
    return micro.triangular_lattice(13, 8, disorder=0.02, cutoff=1.02, seed=616)


def test_a_particle_on_two_nearly_collinear_bonds_is_refused_and_named():
    net = near_mechanism()
    lp = net.load_particle
    at = np.flatnonzero((net.bonds == lp).any(axis=1))
    d = net.positions[net.bonds[at, 1]] - net.positions[net.bonds[at, 0]]
    turn = math.acos(min(1.0, abs(d[0] @ d[1]) / np.prod(np.linalg.norm(d, axis=1))))
    assert len(at) == 2 and turn < math.radians(0.5)
    with pytest.raises(micro.MechanismError, match="near a mechanism") as info:
        micro.solve(net, force=1.0)
    err = info.value
    assert err.reason == "force" and lp in err.particles and set(net.bonds[at].ravel()) <= set(err.particles)
    assert f"loaded particle {lp}" in str(err) and "max_force=10" in str(err)
    # the refused state is the exact linear answer, balanced, with forces ~ F / (2 theta)
    sol = err.solution
    assert sol.info["force_ratio"] > 100 and np.abs(sol.net_forces()).max() < 1e-10 * sol.info["force_ratio"]
    assert np.abs(sol.displacements[lp]).max() > 1e4
    # asked for, it is returned (the same state), and the bound is a keyword
    same = micro.solve(net, force=1.0, max_force=None)
    assert np.array_equal(same.bond_forces, sol.bond_forces) and same.info["force_ratio"] == sol.info["force_ratio"]
    assert micro.solve(net, force=1.0, max_force=1e3).info["force_ratio"] == sol.info["force_ratio"]
    # scale free: a force 1000 times larger is refused the same way
    with pytest.raises(micro.MechanismError):
        micro.solve(net, force=1000.0)


def test_force_ratio_of_ordinary_networks_is_far_below_the_bound():
    """The perfect lattice's loaded top particle hangs on two bonds at 60 degrees: each
    carries F / (2 sin 60) = F / sqrt(3), the largest bond force; under gravity the total
    load (every weight) bounds every bond; a one-sided network the same."""
    net = micro.slab_lattice(8, aspect=2.0)
    assert micro.solve(net, force=1.0).info["force_ratio"] == pytest.approx(1 / math.sqrt(3), rel=1e-9)
    heavy = micro.solve(net, force=1.0, gravity=1.0)
    weight = 1.0 + net.n_particles
    assert heavy.info["force_ratio"] == pytest.approx(np.abs(heavy.bond_forces).max() / weight, rel=1e-12)
    assert micro.solve(net, force=5.0, gravity=1.0, one_sided=True).info["force_ratio"] < 0.1
    dis = micro.triangular_lattice(13, 8, disorder=0.02, cutoff=1.02, seed=3)
    assert micro.solve(dis, force=1.0).info["force_ratio"] < 2.0


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), "10"])
def test_max_force_bad_input(bad):
    with pytest.raises(ValueError, match="max_force"):
        micro.solve(micro.slab_lattice(4, aspect=2.0), force=1.0, max_force=bad)


def test_packing_refusals_are_mechanism_errors():
    assert issubclass(micro.PackingInstabilityError, micro.MechanismError)
    with pytest.raises(ValueError, match="max_force"):
        micro.solve(micro.hexagonal_packing(5, 3), force=1.0, max_force=10.0)


def test_slab_run_of_a_near_mechanism_says_so_in_one_line(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text('[scene]\nname = "near"\nmodels = ["micro"]\noutputs = ["floor_profile"]\n'
                 "[micro]\nrows = 8\ncolumns = 13\ndisorder = 0.02\ncutoff = 1.02\nseed = 616\n")
    code = cli.main(["run", str(p), "--out", str(tmp_path / "o")])
    _, err = capsys.readouterr()
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if "error:" in ln]
    assert code == 2 and "Traceback" not in err and len(lines) == 1 and "near a mechanism" in lines[0]
