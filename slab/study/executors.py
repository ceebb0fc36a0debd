"""Where the points of a study are computed: inline, a local process pool, or Dask.

:func:`executor` yields ``submit(func, points)``, an iterator of ``(point, outcome)`` in
completion order, where ``outcome`` is ``(dataset, where)`` or the exception the point
raised.  The process-pool workers cannot outlive the study: each one asks the kernel to
kill it when its parent dies (``PR_SET_PDEATHSIG`` on Linux) and, on every system,
watches its parent's pid and exits when it changes (the parent was killed and the worker
re-parented).  :func:`is_retryable` tells failures that may pass on a re-run (a worker
died, memory or I/O ran out, a connection dropped) from deterministic ones.

:func:`process_pool` is the one local pool (the study's points, :func:`slab.angles.solve_angles`'s
load paths): its workers are forked on Linux (a worker starts in milliseconds with the
parent's modules and data, where a spawned one imports numpy, scipy, MKL and the packages
again and is sent its data pickled), spawned elsewhere (macOS's system libraries are not
safe to fork); each runs its native thread pools (PARDISO's OpenMP threads above all) on
its share of the cores, ``cpus // workers`` (:func:`core.linsolve.limit_threads`):
PARDISO's default of one thread per core in each of two workers put four spinning threads
on two cores, and every point took several times its serial time
(``benchmarks/friction.py --sweep`` measures a sweep's points).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import multiprocessing
import os
import pickle
import signal
import socket
import sys
import threading
import time
import uuid
import warnings
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as futures_as_completed
from concurrent.futures.process import BrokenProcessPool

from core import checks, linsolve

from .errors import StudyError

#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 10.0
#: Seconds between a pool worker's checks that its parent is still alive.
PARENT_POLL = 0.25
#: ``errno`` values of an ``OSError`` that may pass on a re-run.
TRANSIENT_ERRNO = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EAGAIN, errno.ENOMEM, errno.EMFILE,
                             errno.ENFILE, errno.EINTR, errno.ETIMEDOUT})
_PR_SET_PDEATHSIG = 1


def timed(func, scene):
    """Run one point (in a worker): the dataset and where/how long it ran."""
    t0, c0 = time.perf_counter(), time.process_time()
    ds = func(scene)
    return ds, {"wall_time": time.perf_counter() - t0, "cpu_time": time.process_time() - c0,
                "host": socket.gethostname(), "pid": os.getpid()}


def _pooled(func, scene):
    """:func:`timed` in a pool worker: an exception that does not survive pickling (its
    class cannot be rebuilt from its message) is sent as a ``RuntimeError`` naming it,
    not lost with the worker's result (the pool would report a dead worker)."""
    try:
        return timed(func, scene)
    except Exception as exc:
        raise sendable(exc) from None


def sendable(exc: Exception) -> Exception:
    """``exc`` if it survives a pickle round trip (the way back from a worker), else a
    ``RuntimeError`` with its class name and message."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")
    return exc


#: a pool worker's own data, set once by its initializer (:func:`process_pool`'s
#: ``payload``: e.g. the packing every task of :func:`slab.angles.solve_angles` loads)
_WORKER: dict = {}


def _start_worker(parent_pid: int, threads: int, payload):
    die_with_parent(parent_pid)
    linsolve.limit_threads(threads)
    _WORKER["payload"] = payload


def worker_payload():
    """The ``payload`` this pool worker was started with (None outside a worker)."""
    return _WORKER.get("payload")


def start_method() -> str:
    """The start method of :func:`process_pool`'s workers: ``"fork"`` on Linux, the
    system's default elsewhere (module docstring)."""
    if sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods():
        return "fork"
    return multiprocessing.get_start_method(allow_none=False)


def worker_threads(workers: int) -> int:
    """Native threads per worker of a pool of ``workers`` processes: its share of the cores."""
    return max(1, (os.cpu_count() or 1) // max(1, int(workers)))


def process_pool(workers: int, payload=None) -> ProcessPoolExecutor:
    """The local process pool of ``workers`` processes (module docstring): forked on Linux,
    each on :func:`worker_threads` native threads, each ending when this process dies;
    ``payload`` is handed to every worker once (inherited when forked, pickled once per
    worker when spawned), read there by :func:`worker_payload`."""
    workers = checks.integer("workers", workers, low=1)
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context(start_method()),
                               initializer=_start_worker, initargs=(os.getpid(), worker_threads(workers), payload))


def is_worker_death(exc) -> bool:
    """A worker process (or a Dask worker) died under the point."""
    return isinstance(exc, BrokenProcessPool) or type(exc).__name__ in ("KilledWorker", "CommClosedError")


def is_retryable(exc) -> bool:
    """Whether a point that raised ``exc`` may succeed when computed again: a dead worker,
    exhausted memory, a timeout or lost connection, or a transient I/O error.  Everything
    else (a ValueError from the model, a solver that does not converge, ...) is
    deterministic: the same point raises the same way again."""
    if is_worker_death(exc) or isinstance(exc, (MemoryError, TimeoutError, ConnectionError, InterruptedError)):
        return True
    return isinstance(exc, OSError) and exc.errno in TRANSIENT_ERRNO


def die_with_parent(parent_pid: int):
    """Process-pool initializer: end this worker when ``parent_pid`` dies."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:  # died before the request took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True, name="slab-parent-watch").start()


def _watch_parent(parent_pid: int):
    while True:
        time.sleep(PARENT_POLL)
        if os.getppid() != parent_pid:
            os._exit(1)  # nothing to clean up: the parent writes every file


def _completed(futs, as_completed):
    """``(point, result | exception)`` for a ``{future: point}`` map, in completion order
    (the same for Dask and concurrent.futures futures)."""
    for fut in as_completed(futs):
        p = futs[fut]
        try:
            yield p, fut.result()
        except Exception as exc:
            yield p, exc


def check_jobs(jobs):
    """``jobs`` as an int >= 1 (``None``: the number of CPUs)."""
    if jobs is None:
        return os.cpu_count() or 1
    try:
        return checks.integer("--jobs", jobs, low=1)
    except ValueError as exc:
        raise StudyError(str(exc)) from None


@contextlib.contextmanager
def executor(jobs, scheduler, workers, n_todo):
    """Yield ``submit(func, points)`` -> iterator of ``(point, (ds, where) | exception)``
    in completion order."""
    if scheduler is not None or workers is not None:
        with _dask_client(scheduler, workers) as client:
            def submit(func, points):
                from dask.distributed import as_completed

                return _completed({client.submit(timed, func, p.scene, pure=False,
                                                 key=f"slab-point-{p.id}-{uuid.uuid4().hex[:6]}"): p
                                   for p in points}, as_completed)

            yield submit
        return
    jobs = check_jobs(jobs)
    if jobs == 1 or n_todo == 1:
        def submit(func, points):
            for p in points:
                try:
                    yield p, timed(func, p.scene)
                except Exception as exc:
                    yield p, exc

        yield submit
        return
    pool = process_pool(min(jobs, n_todo))
    try:
        def submit(func, points):
            return _completed({pool.submit(_pooled, func, p.scene): p for p in points}, futures_as_completed)

        yield submit
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def _dask_client(scheduler, workers):
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise StudyError("--scheduler/--workers need dask.distributed: pip install 'granular-slab[dask]' "
                         "(without it the local process pool is used)") from None
    if scheduler is not None and workers is not None:
        raise StudyError("give --scheduler ADDRESS or --workers N, not both")
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise StudyError(f"--scheduler {scheduler}: no Dask scheduler answered within "
                             f"{CONNECT_TIMEOUT:g} s ({type(exc).__name__}: {exc})") from None
        try:
            yield client
        finally:
            client.close()
        return
    try:
        workers = checks.integer("--workers", workers, low=1)
    except ValueError as exc:
        raise StudyError(str(exc)) from None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
    try:
        with Client(cluster) as client:
            # its workers share this machine's cores as the process pool's do
            client.run(linsolve.limit_threads, worker_threads(workers))
            yield client
    finally:
        cluster.close()
