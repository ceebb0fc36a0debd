"""micro.solve against an independent engine: LAMMPS energy minimisation of the same network.

Skipped when LAMMPS (optional extra ``lammps``) is not installed or its library cannot be
loaded.  Small lattices only; the size sweep and the timings are in
``benchmarks/lammps_compare.py``.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import micro

pytest.importorskip("lammps")

_path = Path(__file__).resolve().parents[1] / "benchmarks" / "lammps_compare.py"
_spec = importlib.util.spec_from_file_location("lammps_compare", _path)
lc = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(lc)

try:
    LAMMPS = lc.load_lammps()
except ImportError as exc:  # e.g. the wheel's MPI library is missing
    pytest.skip(str(exc), allow_module_level=True)

CASES = [
    # columns, rows, K1, K2, angle, floor, walls
    (21, 10, 1.0, 1.0, 90.0, "rigid", "roller"),
    (20, 9, 0.3, 1.7, 60.0, "frictionless", "clamped"),
    (15, 8, 40.0, 0.5, 120.0, "rigid", "free"),
]


def _forces(net, F, angle, floor, walls):
    plus = lc.lammps_solve(net, F, angle, floor, walls, lammps_class=LAMMPS)
    minus = lc.lammps_solve(net, -F, angle, floor, walls, lammps_class=LAMMPS)
    return plus, minus


@pytest.mark.parametrize("columns, rows, K1, K2, angle, floor, walls", CASES)
def test_bond_forces_agree_with_lammps(columns, rows, K1, K2, angle, floor, walls):
    """The linear response of LAMMPS's (nonlinear) minimisation -- the central difference
    of the loads +F and -F -- equals micro's bond forces and displacements to 1e-6 of the
    largest one, and LAMMPS ends in balance."""
    net = micro.triangular_lattice(columns, rows, K1=K1, K2=K2)
    F = lc.load_for(net, 1e-4, angle, floor, walls)
    ref = micro.solve(net, force=F, angle=angle, floor=floor, walls=walls)
    plus, minus = _forces(net, F, angle, floor, walls)
    assert plus["residual"] < 1e-7 and minus["residual"] < 1e-7
    central = 0.5 * (plus["bond_forces"] - minus["bond_forces"])
    assert np.abs(central - ref.bond_forces).max() < 1e-6 * np.abs(ref.bond_forces).max()
    # displacements too: they, unlike bond forces, change when every stiffness is scaled
    u = 0.5 * (plus["displacements"] - minus["displacements"])
    assert np.abs(u - ref.displacements).max() < 1e-6 * np.abs(ref.displacements).max()


def test_single_load_difference_is_geometric_nonlinearity():
    """With one load the difference from linear statics is first order in F/k: ten times
    the load gives ten times the difference (a mismatch of the model -- a wrong boundary,
    stiffness or rest length -- would not scale like that)."""
    net = micro.triangular_lattice(21, 10)
    diffs = []
    for F in (1e-3, 1e-4):
        ref = micro.solve(net, force=F).bond_forces
        t = lc.lammps_solve(net, F, lammps_class=LAMMPS)["bond_forces"]
        diffs.append(np.abs(t - ref).max() / np.abs(ref).max())
    assert diffs[1] < 1e-4
    assert 9.0 < diffs[0] / diffs[1] < 11.0


def test_comparison_refuses_floors_it_does_not_model():
    net = micro.triangular_lattice(5, 3)
    with pytest.raises(ValueError, match="floor"):
        lc.held_components(net, floor="winkler")
    with pytest.raises(ValueError, match="walls"):
        lc.held_components(net, walls="sticky")
