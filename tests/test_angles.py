"""slab.angles.solve_angles: one packing's load paths at several angles on worker
processes are the serial paths bit for bit; the pool's workers run one native thread
each on two cores; refusals come back from a worker with their attributes."""

import os
import pickle

import numpy as np
import pytest
import threadpoolctl
from test_micro_buckling import _chain  # the row of disks that buckles, written once

import micro
from continuum.one_sided import OneSidedConvergenceError
from core import linsolve
from micro.deposition import NotAtRestError
from micro.tensionless import NoTensionlessEquilibriumError
from slab.angles import solve_angles
from slab.study import executors


@pytest.fixture(scope="module")
def packing():
    return micro.hexagonal_packing(20, 9, seed=1)


def test_two_workers_give_the_serial_paths_bit_for_bit(packing):
    # 200 weights on the 20 x 9 packing: 60 degrees is carried (contacts slip), 15 refused at
    # 0.7 of the load (the scene test's case)
    kw = {"force": 200.0, "increments": 10}
    serial = [micro.solve(packing, angle=60.0, **kw)]
    with pytest.raises(micro.PackingInstabilityError) as refused:
        micro.solve(packing, angle=15.0, **kw)
    par = solve_angles(packing, [60.0, 15.0], jobs=2, **kw)
    assert [r.angle for r in par] == [60.0, 15.0]
    # each in a worker of its own (the longest first, both at once), none in this process
    assert len({r.pid for r in par}) == 2 and os.getpid() not in {r.pid for r in par}
    a, b = serial[0], par[0].solution
    assert par[0].error is None and a.info["coupled_steps"] > 0 and np.count_nonzero(a.state == micro.friction.SLIP)
    for k in ("iterations", "factorizations", "cap_updates", "coupled_steps", "halvings"):
        assert a.info[k] == b.info[k], k
    for k in ("state", "contact_normal_forces", "contact_tangential_forces", "displacements", "rotations"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    err = par[1].error
    assert par[1].solution is None and isinstance(err, micro.PackingInstabilityError)
    assert (err.load_factor, err.reason, err.cause, str(err)) == (refused.value.load_factor, refused.value.reason,
                                                                  refused.value.cause, str(refused.value))
    assert np.array_equal(err.particles, refused.value.particles)


def test_inline_is_the_serial_loop(packing):
    res = solve_angles(packing, [90.0], jobs=2, force=50.0)  # one angle: no pool
    assert res[0].pid == os.getpid() and res[0].error is None
    ref = micro.solve(packing, force=50.0, angle=90.0)
    assert np.array_equal(res[0].solution.contact_normal_forces, ref.contact_normal_forces)


def _threads_here():
    return {d["internal_api"]: d["num_threads"] for d in threadpoolctl.threadpool_info()}


def test_pool_workers_share_the_cores():
    # two workers on this machine's cores: each runs its native pools (OpenBLAS here, MKL
    # and OpenMP when loaded) on cpus // 2 threads, whatever the parent runs
    with executors.process_pool(2) as pool:
        seen = pool.submit(_threads_here).result()
    want = executors.worker_threads(2)
    assert want == max(1, (os.cpu_count() or 1) // 2)
    assert seen and all(n == want for n in seen.values()), seen


def test_refusals_survive_pickling():
    # the way back from a worker: an error whose __init__ takes more than the message
    e = micro.PackingInstabilityError("no state", [3, 1], 0.75, "displacement", target=0.85)
    f = pickle.loads(pickle.dumps(e))
    assert (type(f), str(f), f.load_factor, f.reason, f.cause, f.target) == (
        micro.PackingInstabilityError, "no state", 0.75, "displacement", "bound", 0.85)
    assert np.array_equal(f.particles, [3, 1])
    for exc, attr, value in ((NotAtRestError("moving", "steps", 10, 1e-3, 0.2, 7), "particle", 7),
                             (OneSidedConvergenceError("stalled", u=np.ones(3)), "u", np.ones(3)),
                             (NoTensionlessEquilibriumError("floppy", [4]), "particles", [4])):
        g = pickle.loads(pickle.dumps(exc))
        assert type(g) is type(exc) and str(g) == str(exc) and np.array_equal(getattr(g, attr), value)
    # one that cannot be rebuilt is sent as a RuntimeError naming it, not lost with the worker
    class Local(Exception):
        pass
    assert isinstance(executors.sendable(Local("x")), RuntimeError)
    assert str(executors.sendable(Local("x"))) == "Local: x"


@pytest.mark.parametrize("kw, name", [({"angles": []}, "angles"), ({"angles": [-1.0]}, r"angles\[0\]"),
                                      ({"angles": [90.0, 180.5]}, r"angles\[1\]"), ({"angles": "90"}, "angles"),
                                      ({"angles": [True]}, r"angles\[0\]"), ({"angles": [90.0], "jobs": 0}, "jobs"),
                                      ({"angles": [90.0], "solve": "micro.solve"}, "solve")])
def test_bad_input_is_refused_by_name(packing, kw, name):
    with pytest.raises(ValueError, match=name):
        solve_angles(packing, **kw)


def test_a_buckling_refusal_arrives_whole_from_a_worker():
    # the row of three disks pressed from the side (angle 180, micro.solve's range, and 179):
    # refused by the stability check in a worker, with the serial refusal's cause, target,
    # mode and last stable state
    pk, kw = _chain(), {"force": 60.0, "increments": 24, "stability": True}
    par = solve_angles(pk, [180.0, 179.0, 0.0], jobs=2, **kw)
    assert os.getpid() not in {r.pid for r in par} and par[2].error is None
    for r in par[:2]:
        with pytest.raises(micro.PackingInstabilityError) as serial:
            micro.solve(pk, angle=r.angle, **kw)
        s, e = serial.value, r.error
        assert (e.cause, e.reason, e.load_factor, e.target, str(e)) == ("buckling", "buckling", s.load_factor,
                                                                         s.target, str(s))
        assert e.mode.eigenvalue == s.mode.eigenvalue < 0 and list(e.mode.particles) == list(s.mode.particles) == [1]
        assert np.array_equal(e.mode.rows_from_top, s.mode.rows_from_top)
        assert e.accepted.info["load_factor"] == s.accepted.info["load_factor"] == e.load_factor
        for k in ("contact_normal_forces", "contact_tangential_forces", "displacements", "state"):
            assert np.array_equal(getattr(e.accepted, k), getattr(s.accepted, k)), k


def _solve_of_a_disk(packing, angle):
    return angle


@pytest.mark.parametrize("kw, name", [
    ({"angles": {90.0, 60.0}}, "angles"),             # a set: no order to return the results in
    ({"angles": {90.0: 1}}, "angles"),                # a dict
    ({"angles": np.array(90.0)}, "angles"),           # a 0-d array (does not iterate)
    ({"angles": [90.0], "angle": 60.0}, "angle"),     # the angle twice
    ({"angles": [90.0, 60.0], "jobs": 2, "solve": print}, "solve"),   # a builtin that takes anything but angle=
    ({"angles": [90.0, 60.0], "jobs": 2, "solve": dict}, "solve"),    # no signature
    ({"angles": [90.0, 60.0], "jobs": 2, "solve": np.sum}, "solve"),  # not callable as solve(pk, angle=...)
    ({"angles": [90.0], "solve": _solve_of_a_disk, "force": 1.0}, "solve"),   # takes no force
])
def test_what_is_not_a_solve_or_a_list_of_angles_is_refused_here(packing, kw, name):
    # refused in this process by name, before a pool starts (not a builtin's TypeError from a worker)
    with pytest.raises(ValueError, match=name):
        solve_angles(packing, **kw)


def test_a_packing_option_with_no_packing_names_the_network():
    # micro.solve(None, increments=...) said "increments: not an option ... for a network"
    with pytest.raises(ValueError, match="net must be a micro.Network .* or a micro.Packing"):
        solve_angles(None, [90.0], force=1.0, increments=2)


def test_a_thread_count_beyond_the_cpus_is_refused_by_name():
    # 2**31 threads segfaulted MKL's PARDISO at its first factorisation, 10**6 made it 4 times
    # slower; refused before the process's environment is touched
    cpus = os.cpu_count() or 1
    before = {v: os.environ.get(v) for v in linsolve.THREAD_VARIABLES}
    for n in (cpus + 1, 2**31, 0):
        with pytest.raises(ValueError, match=r"threads must be an integer in \[1, "):
            linsolve.limit_threads(n)
    assert {v: os.environ.get(v) for v in linsolve.THREAD_VARIABLES} == before


class _TwoArgumentError(Exception):
    def __init__(self, what, angle):
        super().__init__(f"{what} at {angle} deg")


def _solve_that_fails_at_60(packing, angle, **kwargs):
    if angle == 60.0:
        raise _TwoArgumentError("no state", angle)  # does not rebuild from its pickle
    return angle


def test_an_error_that_does_not_pickle_arrives_named_not_as_a_dead_worker(packing):
    # it was "BrokenProcessPool: a process in the process pool was terminated abruptly"
    with pytest.raises(RuntimeError, match=r"^_TwoArgumentError: no state at 60.0 deg$"):
        solve_angles(packing, [90.0, 60.0], jobs=2, solve=_solve_that_fails_at_60)
