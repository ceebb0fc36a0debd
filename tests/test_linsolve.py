"""The one sparse-solver family (core.linsolve) shared by continuum and micro."""

import os
import time

import numpy as np
import pytest
import scipy.sparse as sp

import continuum
import micro
from core import linsolve

needs_pardiso = pytest.mark.skipif(not linsolve.have_pardiso(), reason="no MKL wheels on this platform")


def _laplacian(n, shift=0.0):
    return sp.diags([-1.0, 2.0 + shift, -1.0], [-1, 0, 1], shape=(n, n), format="csr")


def test_one_error_hierarchy_exported_by_micro():
    assert micro.SingularStiffnessError is linsolve.SingularStiffnessError
    assert micro.AmgConvergenceError is linsolve.AmgConvergenceError
    assert issubclass(linsolve.AmgConvergenceError, linsolve.SingularStiffnessError)
    assert issubclass(linsolve.SingularStiffnessError, ValueError)


@pytest.mark.parametrize("method", [m for m in linsolve.available() if m != "amg"])
def test_singular_matrix_is_a_singular_stiffness_error(method):
    K = _laplacian(50).tolil()
    K[0, 0], K[-1, -1] = 1.0, 1.0  # free-free chain: constants are a null vector
    with pytest.raises(linsolve.SingularStiffnessError):
        linsolve.solve(K.tocsr(), np.ones(50), method)
    with pytest.raises(linsolve.SingularStiffnessError, match="empty row"):
        linsolve.factorize(sp.csr_matrix((3, 3)), method)


def test_bad_method_and_use_refused():
    with pytest.raises(ValueError, match="solver"):
        linsolve.resolve("cholmod", 10)
    with pytest.raises(ValueError, match="use"):
        linsolve.resolve("auto", 10, use="lattice")
    with pytest.raises(ValueError, match="indefinite"):
        linsolve.resolve("amg", 10, definite=False)


def test_auto_thresholds_per_use_and_start_up(monkeypatch):
    monkeypatch.setattr(linsolve, "have_pardiso", lambda: True)
    for use, (cold, warm) in linsolve.AUTO_PARDISO_FROM.items():
        assert warm <= cold
        monkeypatch.setitem(linsolve._state, "pardiso_started", False)
        assert linsolve.resolve("auto", cold - 1, use=use) == "splu"     # a cold start costs more
        assert linsolve.resolve("auto", cold, use=use) == "pardiso"
        monkeypatch.setitem(linsolve._state, "pardiso_started", True)
        assert linsolve.resolve("auto", warm, use=use) == "pardiso"      # started: PARDISO is faster
        assert linsolve.resolve("auto", warm - 1, use=use) == "splu"
    monkeypatch.setattr(linsolve, "have_pardiso", lambda: False)
    assert linsolve.resolve("auto", 10**7) == "splu"
    with pytest.raises(ValueError, match="pardiso.*splu"):
        linsolve.resolve("pardiso", 10)


def test_forced_fallback_gives_the_same_solutions(monkeypatch):
    """Where MKL has no wheels "auto" is SuperLU: forced here, the network and the FE
    solution equal those of the default path (PARDISO where installed) to round-off."""
    net = micro.triangular_lattice(131, 100)  # 2.6e4 dofs
    slab = continuum.Slab(4.0, 1.0, continuum.Material.lattice(1.0, 0.5), walls="clamped")
    x = np.linspace(-1.5, 1.5, 7)
    assert min(linsolve.AUTO_PARDISO_FROM["network"][1], linsolve.AUTO_PARDISO_FROM["fe"][1]) <= 24_000
    monkeypatch.setitem(linsolve._state, "pardiso_started", True)  # "auto" picks PARDISO where it can
    ref_net = micro.solve(net, angle=80.0)
    # 4.8e4 unknowns: the mirror-symmetric slab is factorised on its half, 2.4e4 of them
    ref_fe = continuum.solve(slab, order=2, resolution=1.4)
    if linsolve.have_pardiso():
        assert ref_net.info["solver"] == "pardiso" and ref_fe.info["solver"] == "pardiso"
    monkeypatch.setattr(linsolve, "have_pardiso", lambda: False)
    assert "pardiso" not in linsolve.available()
    fb_net = micro.solve(net, angle=80.0)
    fb_fe = continuum.solve(slab, order=2, resolution=1.4)
    assert fb_net.info["solver"] == "splu" and fb_fe.info["solver"] == "splu"
    f = ref_net.bond_forces
    assert np.abs(fb_net.bond_forces - f).max() <= 1e-12 * np.abs(f).max()
    s = ref_fe.floor_stress(x)
    assert np.abs(fb_fe.floor_stress(x) - s).max() <= 1e-10 * np.abs(s).max()


@needs_pardiso
def test_pardiso_indefinite_mixed_system_agrees_with_superlu():
    # nu = 0.499: the mixed u-p formulation, a symmetric indefinite (saddle-point) system
    slab = continuum.Slab(3.0, 1.0, continuum.Material.isotropic(1.0, 0.499), walls="clamped")
    x = np.linspace(-1.0, 1.0, 5)
    a = continuum.solve(slab, order=2, solver="pardiso")
    b = continuum.solve(slab, order=2, solver="splu")
    assert a.info["formulation"] == "mixed" and a.info["solver"] == "pardiso"
    assert np.abs(a.floor_stress(x) - b.floor_stress(x)).max() <= 1e-9 * np.abs(b.floor_stress(x)).max()


@needs_pardiso
def test_pardiso_handle_finds_mkl_without_searching_the_environment(monkeypatch):
    # pypardiso globs the whole environment for libmkl_rt on every handle it makes unless
    # told the path: the handle must come from the mkl package's record, leaving the
    # process's environment as it was
    import pypardiso.pardiso_wrapper as wrapper

    def no_glob(*args, **kwargs):
        raise AssertionError(f"pypardiso searched the file system: glob{args}")

    monkeypatch.setattr(wrapper.glob, "glob", no_glob)
    monkeypatch.setattr(linsolve, "_PARDISO_POOL", {2: [], -2: [], 11: []})  # a new handle, not a pooled one
    monkeypatch.delenv("PYPARDISO_MKL_RT", raising=False)
    before = dict(os.environ)
    K = _laplacian(50, 0.1)
    F = linsolve.PardisoFactor(K)
    assert dict(os.environ) == before
    assert F._solver.libmkl._name == linsolve._mkl_rt()
    b = np.arange(50.0)
    assert np.abs(K @ F.solve(b) - b).max() <= 1e-12 * np.abs(b).max()


@needs_pardiso
def test_threads_sleep_after_a_pardiso_solve(monkeypatch):
    """MKL's OpenMP threads spin for KMP_BLOCKTIME (200 ms) after a parallel region unless
    told otherwise: measured as CPU time burnt by this process while it sleeps."""
    net = micro.triangular_lattice(201, 100)
    K = micro.stiffness.stiffness_matrix(micro.stiffness.compatibility(net), net.stiffness,
                                         np.full((net.n_particles, 2), 1e-3))
    b = np.ones(K.shape[0])
    # on every thread the process has (below PARDISO_THREADS_FROM the policy runs one, which
    # has nothing to spin)
    monkeypatch.setattr(linsolve, "PARDISO_THREADS_FROM", 0)
    monkeypatch.setattr(linsolve, "free_cores", lambda: os.cpu_count() or 1)
    for var in ("MKL_NUM_THREADS", "OMP_NUM_THREADS"):
        monkeypatch.delenv(var, raising=False)
    F = linsolve.PardisoFactor(K)
    F.solve(b)
    c = time.process_time()
    time.sleep(0.3)
    idle = time.process_time() - c
    assert idle < 0.005, f"{idle:.3f} s of CPU burnt while idle after a PARDISO solve"
    x = F.solve(b)
    assert np.linalg.norm(K @ x - b) <= 1e-12 * np.linalg.norm(b)


# --- PARDISO's thread policy (pure logic: sizes, the user's variables, the pool's share) ---


def test_pardiso_threads_by_size_without_variables(monkeypatch):
    monkeypatch.setattr(linsolve, "PARDISO_THREADS_FROM", 1000)
    assert linsolve.pardiso_threads(999, 2, environ={}, share=None, free=2) == 1
    assert linsolve.pardiso_threads(1000, 2, environ={}, share=None, free=2) == 2
    assert linsolve.pardiso_threads(10**9, 8, environ={}, share=None, free=8) == 8
    assert linsolve.pardiso_threads(10**9, 1, environ={}, share=None, free=8) == 1  # a runtime limit of one holds
    monkeypatch.setattr(linsolve, "PARDISO_THREADS_FROM", 0)  # threads at every size
    assert linsolve.pardiso_threads(0, 2, environ={}, free=2) == 2


def test_pardiso_threads_only_on_free_cores(monkeypatch):
    monkeypatch.setattr(linsolve, "PARDISO_THREADS_FROM", 1000)
    # the load average counts this process's running thread: on 2 cores, load 1.4 leaves
    # both to it, load 1.9 one, a busy machine one
    assert linsolve.free_cores(load=0.0, cores=2) == 2
    assert linsolve.free_cores(load=1.4, cores=2) == 2
    assert linsolve.free_cores(load=1.9, cores=2) == 1
    assert linsolve.free_cores(load=6.0, cores=2) == 1
    assert linsolve.free_cores(load=3.0, cores=8) == 6
    assert linsolve.pardiso_threads(10**6, 8, environ={}, free=linsolve.free_cores(load=3.0, cores=8)) == 6
    assert linsolve.pardiso_threads(10**6, 2, environ={}, free=1) == 1
    # the user's count is obeyed whatever the load
    assert linsolve.pardiso_threads(10**6, 2, environ={"MKL_NUM_THREADS": "2"}, free=1) == 2
    for kw, name in (({"load": -0.5, "cores": 2}, "load"), ({"load": float("nan"), "cores": 2}, "load"),
                     ({"load": 1.0, "cores": 0}, "cores")):
        with pytest.raises(ValueError, match=name):
            linsolve.free_cores(**kw)
    assert 1 <= linsolve.free_cores() <= (os.cpu_count() or 1)


def test_pardiso_threads_obey_the_users_variables(monkeypatch):
    monkeypatch.setattr(linsolve, "PARDISO_THREADS_FROM", 1000)
    # the user's count at every size (small ones too), never above what MKL runs
    assert linsolve.pardiso_threads(10, 4, environ={"MKL_NUM_THREADS": "2"}) == 2
    assert linsolve.pardiso_threads(10**6, 4, environ={"MKL_NUM_THREADS": "1"}, free=4) == 1
    assert linsolve.pardiso_threads(10, 2, environ={"OMP_NUM_THREADS": "8"}) == 2
    # MKL's variable before OpenMP's, as MKL reads them; OpenMP's nested list: its first level
    assert linsolve.pardiso_threads(10, 4, environ={"MKL_NUM_THREADS": "3", "OMP_NUM_THREADS": "1"}) == 3
    assert linsolve.pardiso_threads(10, 4, environ={"OMP_NUM_THREADS": "3,2"}) == 3
    assert linsolve.pardiso_threads(10, 4, environ={"MKL_NUM_THREADS": " ", "OMP_NUM_THREADS": "2"}) == 2
    for bad in ("0", "two", "-1", "1.5"):
        with pytest.raises(ValueError, match="MKL_NUM_THREADS must be a positive integer"):
            linsolve.pardiso_threads(10, 2, environ={"MKL_NUM_THREADS": bad})


def test_pardiso_threads_in_a_pool_worker(monkeypatch):
    monkeypatch.setattr(linsolve, "PARDISO_THREADS_FROM", 1000)
    # limit_threads' share caps the large handles; the variables it set are not the user's:
    # the small handles still run one thread
    env = {"MKL_NUM_THREADS": "2", "OMP_NUM_THREADS": "2"}
    assert linsolve.pardiso_threads(10, 4, environ=env, share=2, free=4) == 1
    assert linsolve.pardiso_threads(10**6, 4, environ=env, share=2, free=4) == 2
    assert linsolve.pardiso_threads(10**6, 4, environ=env, share=8, free=4) == 4
    assert linsolve.pardiso_threads(10**6, 4, environ=env, share=4, free=3) == 3
    assert linsolve.pardiso_threads(10**6, 1, environ=env, share=2, free=4) == 1
    # the process's share is the one limit_threads records
    monkeypatch.setitem(linsolve._state, "share", 1)
    assert linsolve.pardiso_threads(10**6, 2, environ={}, free=2) == 1
    monkeypatch.setitem(linsolve._state, "share", None)
    assert linsolve.pardiso_threads(10**6, 2, environ={}, free=2) == 2


def test_pardiso_threads_bad_input_named():
    for kw, name in (({"nnz": -1, "available": 2}, "nnz"), ({"nnz": 1.5, "available": 2}, "nnz"),
                     ({"nnz": 1, "available": 0}, "available"), ({"nnz": 1, "available": 2, "share": 0}, "share"),
                     ({"nnz": 10**12, "available": 2, "free": 0}, "free")):
        with pytest.raises(ValueError, match=name):
            linsolve.pardiso_threads(**kw, environ={})


@needs_pardiso
def test_pardiso_handle_threads_chosen_per_handle_same_solution(monkeypatch):
    """A handle's thread count follows the policy, and one or two threads solve (and
    refactorise, on a nonsymmetric matrix too) to the same answer to round-off."""
    for var in ("MKL_NUM_THREADS", "OMP_NUM_THREADS"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setitem(linsolve._state, "share", None)
    n = 60
    L = _laplacian(n)
    A = (sp.kron(L, sp.identity(n)) + sp.kron(sp.identity(n), L) + 1e-2 * sp.identity(n * n)).tocsr()
    G = (A + sp.diags(np.full(n * n - 1, 0.3), 1)).tocsr()  # nonsymmetric, same pattern class
    b = np.linspace(1.0, 2.0, n * n)
    x = {}
    monkeypatch.setattr(linsolve, "free_cores", lambda: os.cpu_count() or 1)  # not the machine's load
    for limit in (10**12, 0):
        monkeypatch.setattr(linsolve, "PARDISO_THREADS_FROM", limit)
        F = linsolve.PardisoFactor(A)
        H = linsolve.PardisoFactor(G, symmetric=False, reuse=True)
        H.refactor(2.0 * G)
        available = int(F._solver.libmkl.MKL_Get_Max_Threads())
        assert F.threads == H.threads == (1 if limit else available)
        x[limit] = (F.solve(b), H.solve(b))
    for one, many in zip(x[10**12], x[0]):
        assert np.abs(one - many).max() <= 1e-12 * np.abs(one).max()
    assert np.linalg.norm(A @ x[0][0] - b) <= 1e-12 * np.linalg.norm(b)
    assert np.linalg.norm(2.0 * G @ x[0][1] - b) <= 1e-12 * np.linalg.norm(b)
