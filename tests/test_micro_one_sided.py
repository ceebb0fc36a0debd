"""One-sided springs (no tension) under gravity: complementarity, uniqueness, and the
seed's double-peaked floor response to a force of 150 particle weights."""

import numpy as np
import pytest

import scipy.sparse as sp
from scipy.optimize import linprog

import micro
from core.linsolve import have_pardiso
from micro import boundary as bd
from micro.active_set import EPS_OPEN, ActiveSetConvergenceError, _Assembly, _line_search, _unloaded_floppy
from micro.load import external_forces
from micro.statics import LinearSystem
from micro.stiffness import compatibility
from micro.tensionless import NoTensionlessEquilibriumError, load_driven_mechanism


@pytest.fixture(scope="module")
def lattice():
    return micro.triangular_lattice(41, 20)


@pytest.fixture(scope="module")
def loaded(lattice):
    return micro.solve(lattice, force=150.0, gravity=1.0, one_sided=True)


@pytest.fixture(scope="module")
def weight_only(lattice):
    return micro.solve(lattice, force=0.0, gravity=1.0, one_sided=True)


def extensions(sol):
    return compatibility(sol.network) @ sol.displacements.ravel()


def test_no_tension_and_complementarity(loaded):
    f = loaded.bond_forces
    scale = np.abs(f).max()
    assert f.max() <= 1e-12 * scale                    # no bond carries tension
    e = extensions(loaded)
    ob = loaded.open_bonds
    assert ob.sum() > 0
    assert np.all(f[ob] == 0.0)                         # open bonds carry nothing
    assert e[ob].min() >= -1e-10 * np.abs(e).max()      # ... and have a non-compressive gap
    assert np.allclose(f[~ob], loaded.network.stiffness[~ob] * e[~ob], rtol=0, atol=1e-12 * scale)
    assert np.abs(loaded.net_forces()).max() <= 1e-10 * 150.0   # balance on every particle
    x, fz = loaded.floor_forces()
    assert abs(fz.sum() + 150.0 + loaded.network.n_particles) <= 1e-10 * 150.0


def test_independent_of_starting_active_set(lattice, loaded):
    rng = np.random.default_rng(1)
    for start in (rng.random(lattice.n_bonds) < 0.3, lattice.family == 0, np.ones(lattice.n_bonds, bool)):
        other = micro.solve(lattice, force=150.0, gravity=1.0, one_sided=True, initial_open=start)
        # the same forces; the same open set wherever a bond is not exactly at contact
        # (bonds with zero extension, e.g. between two held floor particles, may be either)
        e = extensions(loaded)
        definite = np.abs(e) > 1e-9 * np.abs(e).max()
        assert np.array_equal(other.open_bonds[definite], loaded.open_bonds[definite])
        assert np.abs(other.bond_forces - loaded.bond_forces).max() <= 1e-9 * np.abs(loaded.bond_forces).max()


def test_horizontal_bonds_below_load_disconnect_and_response_double_peaks(lattice, loaded, weight_only):
    net = lattice
    mid = net.positions[net.bonds].mean(axis=1)
    ztop = net.positions[:, 1].max()
    # horizontal bonds from 3 to 12 rows below the loaded (compressed) surface, under the load
    below = (net.family == 0) & (np.abs(mid[:, 0]) < 2.0) & (mid[:, 1] < ztop - 2.5) & (mid[:, 1] > ztop - 10.5)
    assert below.sum() > 20 and loaded.open_bonds[below].all()
    assert not weight_only.open_bonds[below].any() or weight_only.bond_forces[below].min() > -1e-9
    x, fz = loaded.floor_forces()
    _, fg = weight_only.floor_forces()
    response = -(fz - fg)                               # floor response to the point force, > 0
    centre = np.argmin(np.abs(x))
    window = np.abs(x) < 0.4 * x.max()
    peak = np.argmax(np.where(window, response, -np.inf))
    assert abs(x[peak]) >= 3.0                          # the maximum is off-centre ...
    assert response[peak] > 1.5 * response[centre]      # ... well above the centre: two peaks
    assert np.allclose(response, response[::-1], rtol=1e-9)
    # the harmonic lattice responds with a single central peak
    harmonic = -micro.solve(net, force=150.0, gravity=1.0).floor_forces()[1] - (-micro.solve(
        net, force=0.0, gravity=1.0).floor_forces()[1])
    assert np.argmax(harmonic) == centre


def test_convergence_failure_is_reported(lattice):
    with pytest.raises(ActiveSetConvergenceError, match="max_iterations"):
        micro.solve(lattice, force=150.0, gravity=1.0, one_sided=True, max_iterations=2)


def test_unconfined_one_sided_lattice_has_no_equilibrium():
    # free walls: gravity spreads the one-sided lattice sideways, the horizontal bonds open
    # and the rest is a mechanism the load drives: reported, not iterated to max_iterations
    net = micro.triangular_lattice(21, 10)
    with pytest.raises(ActiveSetConvergenceError, match="no stable equilibrium"):
        micro.solve(net, force=150.0, gravity=1.0, one_sided=True, walls="free")


def test_one_sided_without_prestress_is_a_mechanism_error():
    # without gravity the consistent set balances the force but its closed bonds are a
    # mechanism (the displacement is arbitrary along it): refused with the remedy
    net = micro.triangular_lattice(13, 6)
    with pytest.raises(micro.SingularStiffnessError, match="mechanism.*gravity pre-stress"):
        micro.solve(net, force=1.0, one_sided=True)
    # with gravity the same network is stable
    sol = micro.solve(net, force=1.0, gravity=0.05, one_sided=True)
    assert np.abs(sol.net_forces()).max() <= 1e-10


def test_bad_initial_set(lattice):
    with pytest.raises(ValueError, match="initial_open"):
        micro.solve(lattice, gravity=1.0, one_sided=True, initial_open=np.ones(3, bool))


def test_one_sided_cost_is_one_refactorisation_per_iteration(loaded):
    info = loaded.info
    assert info["iterations"] >= 2
    # each Newton step: at most one numerical refactorisation and exactly one back-substitution;
    # then two back-substitutions of the stability check (inverse iteration for a mechanism)
    # and at most two of the final balance of the reported forces
    assert info["factorizations"] <= info["iterations"]
    assert info["iterations"] + 2 <= info["backsolves"] <= info["iterations"] + 4
    # the regularisation follows the residual down to EPS_OPEN, and the residual falls to rtol
    assert info["gamma_trace"][-1] == EPS_OPEN and info["residual_trace"][-1] <= 1e-12


@pytest.mark.skipif(not have_pardiso(), reason="PARDISO (pypardiso) has no MKL wheels on this platform")
def test_one_sided_orders_and_analyses_once(lattice, monkeypatch):
    """With PARDISO the fill-reducing ordering and symbolic analysis (phase 11) are done
    once per solve; every later set costs a numerical refactorisation (phase 22) only."""
    from micro.linsolve import PardisoFactor

    calls = []
    original = PardisoFactor._phase

    def counted(self, phase, b=None):
        calls.append(phase)
        return original(self, phase, b)

    monkeypatch.setattr(PardisoFactor, "_phase", counted)
    sol = micro.solve(lattice, force=150.0, gravity=1.0, one_sided=True, solver="pardiso")
    assert calls.count(11) == 1
    assert calls.count(22) == sol.info["factorizations"] and calls.count(33) == sol.info["backsolves"]


def test_linear_solver_paths_agree(lattice, loaded):
    """SuperLU (refactorised from scratch) and the default path (PARDISO numerical
    refactorisations when installed) reach the same solution."""
    other = micro.solve(lattice, force=150.0, gravity=1.0, one_sided=True, solver="splu")
    assert other.info["solver"] == "splu"
    assert np.abs(other.bond_forces - loaded.bond_forces).max() <= 1e-9 * np.abs(loaded.bond_forces).max()


def test_compliant_floor_balance_and_complementarity(lattice):
    sol = micro.solve(lattice, force=150.0, gravity=1.0, one_sided=True, floor=("winkler", 20.0, 20.0))
    f, ob = sol.bond_forces, sol.open_bonds
    e = extensions(sol)
    assert ob.sum() > 0 and f.max() <= 1e-12 * np.abs(f).max()
    assert e[ob].min() >= -1e-10 * np.abs(e).max()
    assert np.abs(sol.net_forces()).max() <= 1e-10 * 150.0


def test_fixed_pattern_assembly_matches_product(lattice):
    """K(k) assembled on the fixed pattern equals C^T diag(k) C + diag(S) for any k,
    including zeros and cancelling entries, and its pattern does not depend on k."""
    net = lattice
    C = compatibility(net)
    free = np.flatnonzero(np.arange(2 * net.n_particles) % 7 != 3)  # some held dofs
    Cf = C[:, free].tocsr()
    rng = np.random.default_rng(3)
    S = np.where(rng.random(len(free)) < 0.1, rng.random(len(free)), 0.0)
    asm = _Assembly(Cf, S, free // 2)
    for k in (rng.random(net.n_bonds), np.where(rng.random(net.n_bonds) < 0.5, 0.0, 1.0), np.ones(net.n_bonds)):
        ref = (Cf.T @ sp.diags(k) @ Cf + sp.diags(S)).toarray()
        U = asm.upper(k)
        assert np.array_equal(U.indices, asm.indices) and np.array_equal(U.indptr, asm.indptr)
        assert np.abs(sp.triu(U).toarray() - U.toarray()).max() == 0.0      # upper triangle only
        assert np.abs(asm.full(k).toarray() - ref).max() <= 1e-14 * np.abs(ref).max()


def test_line_search_finds_the_exact_minimiser():
    """On E(x + a d) (piecewise quadratic in a) the step is the exact minimiser in (0, 1]."""
    rng = np.random.default_rng(5)
    nb, n = 400, 50
    C = rng.standard_normal((nb, n))
    k = rng.random(nb) + 0.1
    S = rng.random(n)
    f = rng.standard_normal(n)
    x = rng.standard_normal(n)
    # a descent direction (minus the gradient), long enough that the minimiser is inside (0, 1)
    d = -(C.T @ (k * np.minimum(C @ x, 0.0)) + S * x - f)

    def E(a):
        y = x + a * d
        e = C @ y
        return 0.5 * np.sum(k * np.minimum(e, 0.0) ** 2) + 0.5 * np.sum(S * y * y) - f @ y

    while E(1.0) < E(0.5):
        d *= 4.0
    a = _line_search(C @ x, C @ d, x, d, S, f, k)
    grid = np.linspace(0.0, 1.0, 20001)
    Eg = np.array([E(t) for t in grid])
    assert 0.0 < a < 1.0
    assert E(a) <= Eg.min() + 1e-12 * abs(Eg.min())
    h = 1e-7
    assert E(a) <= min(E(a - h), E(a + h))


@pytest.mark.parametrize("installed", [True, False])
def test_one_sided_refuses_amg_with_a_reason(installed, monkeypatch):
    # the reason, not "needs pyamg", also where pyamg is missing (pip install ".[test]")
    monkeypatch.setattr(micro.linsolve, "have_pyamg", lambda: installed)
    net = micro.triangular_lattice(11, 6)
    with pytest.raises(ValueError, match="solver='amg' is not available with one_sided=True"):
        micro.solve(net, force=5.0, gravity=1.0, one_sided=True, solver="amg")


@pytest.mark.parametrize("ratio", [1e-4, 1e4])
def test_one_sided_extreme_anisotropy_balanced(ratio):
    # K1/K2 = 1e-4 makes the hysteresis of the set (relative to the softest spring) wide:
    # the reported forces are still balanced to round-off, and carry no tension
    net = micro.triangular_lattice(41, 20, K1=ratio, K2=1.0)
    sol = micro.solve(net, force=150.0, gravity=1.0, one_sided=True)
    f = sol.bond_forces
    assert sol.open_bonds.sum() > 0 and f.max() <= 1e-10 * np.abs(f).max()
    assert np.abs(sol.net_forces()).max() <= 1e-10 * 150.0


def test_round_off_floor_is_not_taken_for_a_mechanism():
    # at K1/K2 = 1e4 on 201 x 100 the residual stalls at ~1e-8 (conditioning), on a stable
    # set: solved, not refused as a load-driven mechanism (which stalls at order one)
    net = micro.triangular_lattice(201, 100, K1=1e4, K2=1.0)
    sol = micro.solve(net, force=150.0, gravity=1.0, one_sided=True)
    f = sol.bond_forces
    assert sol.open_bonds.sum() > 0 and f.max() <= 1e-10 * np.abs(f).max()
    assert np.abs(sol.net_forces()).max() <= 1e-10 * 150.0


def test_paper_network_under_gravity_names_the_particles_that_can_only_hang():
    # the paper's disordered network (12 % dilution) under gravity: some particles have no
    # bond below them, so no tension-free equilibrium exists; the refusal names them
    net = micro.triangular_lattice(81, 30, disorder=0.02, cutoff=1.02, seed=3)
    with pytest.raises(NoTensionlessEquilibriumError, match="can only hang") as err:
        micro.solve(net, force=150.0, gravity=1.0, one_sided=True)
    p = err.value.particles
    assert isinstance(err.value, ActiveSetConvergenceError) and 0 < len(p) < 0.05 * net.n_particles
    assert str(p[0]) in str(err.value)
    # each named particle alone has a motion that opens (or keeps) every bond it has while
    # its weight does work: the energy falls without bound along it (Farkas certificate)
    for i in p:
        mine = np.flatnonzero((net.bonds == i).any(axis=1))
        other = np.where(net.bonds[mine, 0] == i, net.bonds[mine, 1], net.bonds[mine, 0])
        n = net.positions[other] - net.positions[i]
        n /= np.linalg.norm(n, axis=1)[:, None]
        # maximise the work of the weight (0, -1).v with n.v <= 0 on every bond, |v| <= 1
        res = linprog([0.0, 1.0], A_ub=n, b_ub=np.zeros(len(n)), bounds=(-1, 1), method="highs")
        assert res.status == 0 and -res.fun > 1e-3


def test_where_a_tension_free_equilibrium_exists_it_is_found():
    # the same network less diluted (cutoff 1.1: every bond of the lattice kept) solves
    net = micro.triangular_lattice(81, 30, disorder=0.02, cutoff=1.1, seed=3)
    sol = micro.solve(net, force=150.0, gravity=1.0, one_sided=True)
    assert sol.info["max_tension"] <= 1e-9 * 150.0 and sol.open_bonds.any()
    assert np.abs(sol.net_forces()).max() <= 1e-9 * 150.0


@pytest.mark.parametrize("seed", [0, 2])
def test_global_program_finds_the_load_driven_mechanism_or_none(seed):
    for cutoff, exists in ((1.02, True), (1.1, False)):
        net = micro.triangular_lattice(31, 12, disorder=0.02, cutoff=cutoff, seed=seed)
        f, _ = external_forces(net, 0.0, 90.0, 1.0, 0.0, None)
        fixed, owner, spring = bd.constraints(net, bd.floor_model("rigid"), "roller")
        system = LinearSystem(net, f, fixed, owner, spring)
        red = system.reduce(np.ones(net.n_bonds, dtype=bool))
        C = system.C.tocsc()[np.flatnonzero(red["k"] > 0)]
        found = load_driven_mechanism(C, red["f_eff"], red["free_idx"], net.n_particles)
        assert (found is not None) == exists
        if exists:
            v, work = found
            # a certificate: held dofs still, every bond opens or keeps its length, the load works
            assert np.all(v[fixed] == 0) and (C @ v.ravel()).min() >= -1e-12
            assert np.isclose(work, np.einsum("ij,ij->", red["f_eff"], v)) and work > 1.0


def _pulled_pair(side_load=0.0):
    """Particle 0 held between two fixed particles below and particle 1 above, all three
    bonds pre-compressed by 0.01 (balanced); particle 1 held by three fixed particles above
    it.  Pulling 1 up by 1 opens 0-1, and 0, pushed up by the bonds below, leaves them."""
    c, s3 = 0.01, np.sqrt(3) / 2
    pos = np.array([[0, 0], [0, 1], [-s3, -0.5], [s3, -0.5], [s3, 1.5], [-s3, 1.5], [0, 2.0]])
    bonds = np.array([[0, 1], [0, 2], [0, 3], [1, 4], [1, 5], [1, 6]])
    n = len(pos)
    d = pos[bonds[:, 1]] - pos[bonds[:, 0]]
    none = np.zeros(0, dtype=np.int64)
    net = micro.Network(positions=pos, radius=np.full(n, 0.5), bonds=bonds, stiffness=np.ones(len(bonds)),
                        rest_length=np.hypot(*d.T), family=np.zeros(len(bonds), dtype=np.int8),
                        row=np.zeros(n, dtype=np.int64), column=np.arange(n), floor_particles=none,
                        left_particles=none, right_particles=none, top_particles=np.array([1]), load_particle=1,
                        rows=1, columns=n, K1=1.0, K2=1.0, meta={})
    fixed = np.zeros((n, 2), dtype=bool)
    fixed[2:] = True
    f = np.zeros((n, 2))
    f[1, 1] = 1.0
    f[0, 0] = side_load
    pre = -c * np.array([1, 1, 1, 0.5, 0.5, 0.5])
    return LinearSystem(net, f, fixed, np.zeros((n, 2), dtype=np.int8), np.zeros((n, 2)), prestress=pre)


def test_a_particle_left_unloaded_by_its_opened_bonds_is_a_rattler_not_a_mechanism():
    """Without gravity a particle that only the pre-stress held is floppy once its bonds
    open, and in balance with nothing on it: a rattler of the solution (it was refused as a
    mechanism, which made poured packings pressed from above fail under a point force)."""
    sol = micro.active_set.solve_one_sided(_pulled_pair(), load_particle=1, info={})
    np.testing.assert_array_equal(sol.rattlers, [0])
    assert np.all(sol.bond_forces[:3] == 0) and np.all(sol.displacements[0] == 0)
    # particle 1 hangs from the three bonds above it: their forces carry the pull and the
    # pre-stress they had (0.005 c each, compressive), to round-off
    assert sol.info["residual"] < 1e-14
    np.testing.assert_allclose(sol.bond_forces[3:], [-0.335, -0.335, -0.665], rtol=1e-12)
    # the same set with a load on the floppy particle is a mechanism the load drives
    for load, removed in ((0.0, [0]), (1e-3, None)):
        system = _pulled_pair(side_load=load)
        red = system.reduce(np.ones(6, dtype=bool))
        closed = np.array([False, False, False, True, True, True])
        out = _unloaded_floppy(system, red, closed, red["k"])
        if removed is None:
            assert out is None
        else:
            np.testing.assert_array_equal(np.flatnonzero(out["floppy"].removed), removed)
            np.testing.assert_array_equal(out["k"], [0, 0, 0, 1, 1, 1])
