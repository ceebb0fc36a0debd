"""The load paths of one packing at several angles of the point force, on worker processes.

The paper loads one packing at six angles (90, 75, 60, 45, 30, 15 degrees), each from the
same resting state: independent load paths, so ``jobs`` processes solve ``jobs`` of them at
once.  :func:`solve_angles` is the one way to do it, inline (``jobs=1``) or on the local
process pool of the studies (:func:`slab.study.executors.process_pool`: workers forked on
Linux, each with its share of the cores for PARDISO's threads, the packing handed to each
worker once).  Each angle's solve is the same call as in a serial loop, on the same
packing, single-threaded in its worker: its iterations and its state are those of the
serial solve on one thread, bit for bit (``tests/test_angles.py``).
"""

from __future__ import annotations

import inspect
import os
import time
from collections.abc import Callable
from concurrent.futures import as_completed
from dataclasses import dataclass

import numpy as np

import micro
from core import checks
from micro.statics import MechanismError

from .study import executors


@dataclass
class AngleResult:
    """One load path of :func:`solve_angles`.

    Attributes
    ----------
    angle : float
        Degrees from the horizontal (90: straight down).
    solution : object or None
        What ``solve`` returned (a :class:`micro.PackingSolution` for :func:`micro.solve`),
        None when the path was refused.
    error : micro.statics.MechanismError or None
        The refusal (e.g. :class:`micro.PackingInstabilityError`: no state of the model
        beyond a load fraction), None when solved.
    wall_time, cpu_time : float
        Seconds of wall clock and of CPU time of the process that solved it.
    pid : int
        That process.
    """

    angle: float
    solution: object = None
    error: Exception | None = None
    wall_time: float = 0.0
    cpu_time: float = 0.0
    pid: int = 0


def expected_cost(angle: float) -> float:
    """The order in which the pool takes the angles (largest first): the farther the force
    from the vertical, the more contacts slip and the more Newton iterations a path takes
    (on the paper's packing 30 degrees is the longest, 90 the shortest; 15 degrees is
    refused part of the way, after less time than 30 or 45).  Longest first, a short path
    is left to fill the last gap (``benchmarks/friction.py --jobs 2`` prints the order)."""
    return abs(90.0 - float(angle))


def _one(solve, packing, angle, kwargs) -> AngleResult:
    t, c = time.perf_counter(), time.process_time()
    try:
        sol, err = solve(packing, angle=angle, **kwargs), None
    except MechanismError as exc:
        sol, err = None, exc
    return AngleResult(float(angle), sol, err, time.perf_counter() - t, time.process_time() - c, os.getpid())


def _in_worker(angle):
    solve, packing, kwargs = executors.worker_payload()
    # an error that does not survive the way back (its class cannot be rebuilt from its
    # pickle) is sent as a RuntimeError naming it: else the pool reports a dead worker
    try:
        res = _one(solve, packing, angle, kwargs)
    except Exception as exc:  # noqa: BLE001 - every error is sent back, as itself or named
        raise executors.sendable(exc) from None
    res.error = None if res.error is None else executors.sendable(res.error)
    return res


def _check_solve(solve, packing, kwargs):
    """Refuse a ``solve`` that cannot be called as ``solve(packing, angle=a, **kwargs)``
    here, by name, not with a builtin's complaint from inside a worker."""
    what = "a function solve(packing, angle=..., **kwargs) such as micro.solve or micro.relax_load_path"
    if not callable(solve):
        raise ValueError(f"solve must be {what}, got {solve!r}")
    try:
        sig = inspect.signature(solve)
    except (TypeError, ValueError):  # a builtin or class without a signature: not a solve
        raise ValueError(f"solve must be {what}, got {solve!r} (no signature to call it with)") from None
    try:
        sig.bind(packing, angle=0.0, **kwargs)
    except TypeError as exc:
        raise ValueError(f"solve must be {what}; {getattr(solve, '__name__', solve)!r} cannot be called as "
                         f"solve(packing, angle=..., {', '.join(f'{k}=...' for k in kwargs)}): {exc}") from None


def solve_angles(packing, angles, *, jobs: int = 1, solve: Callable = micro.solve, **kwargs) -> list[AngleResult]:
    """Solve ``packing`` under the point force at each of ``angles``, on ``jobs`` processes.

    Parameters
    ----------
    packing : micro.Packing (or any network ``solve`` accepts)
        The same network for every angle; each path starts from its resting state.
    angles : list, tuple or 1-D array of float
        Degrees from the horizontal, each in [0, 180] (the range of :func:`micro.solve`);
        at least one; a repeated angle is solved again.
    jobs : int
        1: one after the other in this process (its thread settings unchanged); more: a
        local process pool of ``min(jobs, len(angles))`` workers
        (:func:`slab.study.executors.process_pool`), each on its share of the cores, the
        angles dealt largest :func:`expected_cost` first to whichever worker is free.
    solve : callable
        ``solve(packing, angle=a, **kwargs)``: :func:`micro.solve` (default) or e.g.
        :func:`micro.relax_load_path` (the same load path in LAMMPS); a module-level
        function (a spawned worker is sent it pickled).  Refused (``ValueError``) if it
        cannot be called so with these ``kwargs``.
    **kwargs
        Passed to ``solve`` for every angle: ``force=150.0, increments=10, ...``.

    Returns
    -------
    list of AngleResult
        In the order of ``angles``.  A path that is refused (a
        :class:`micro.statics.MechanismError`, e.g. :class:`micro.PackingInstabilityError`)
        is a result with its ``error``; any other exception is raised (after the pool is
        shut down).
    """
    # a list, tuple or 1-D array: a set has no order to return the results in, a dict's
    # values would be dropped, a 0-d array does not iterate
    if not (isinstance(angles, (list, tuple)) or (isinstance(angles, np.ndarray) and angles.ndim == 1)):
        raise ValueError(f"angles must be a list, tuple or 1-D array of numbers (degrees from the horizontal), "
                         f"got {angles!r}")
    # the range of micro.solve's and micro.relax_load_path's angle
    angles = [checks.real(f"angles[{i}]", a, low=0.0, high=180.0) for i, a in enumerate(angles)]
    if not angles:
        raise ValueError("angles must hold at least one angle (degrees from the horizontal)")
    jobs = checks.integer("jobs", jobs, low=1)
    if "angle" in kwargs:
        raise ValueError("angle: the angles are given by angles, not as an option of solve")
    _check_solve(solve, packing, kwargs)
    if jobs == 1 or len(angles) == 1:
        return [_one(solve, packing, a, kwargs) for a in angles]
    order = sorted(range(len(angles)), key=lambda i: -expected_cost(angles[i]))
    out = [None] * len(angles)
    with executors.process_pool(min(jobs, len(angles)), payload=(solve, packing, kwargs)) as pool:
        futures = {pool.submit(_in_worker, angles[i]): i for i in order}
        try:
            for fut in as_completed(futures):
                out[futures[fut]] = fut.result()
        finally:
            for fut in futures:
                fut.cancel()
    return out
