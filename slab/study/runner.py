"""Running a study: compute every point not already in the folder, then the tables and
figures.

Resume: re-running a study in the same folder skips every point whose file is present and
verified; a missing, truncated or corrupted file is (re)computed, never silently read, and
the temporary files of interrupted writes are removed.  A folder whose points were made
from a different scene or package version is refused, with the difference named.
"""

from __future__ import annotations

import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

from ..run import run_point, warning_records
from ..scene import Scene
from .errors import CorruptResult, StudyError, StudyIncomplete
from .executors import check_jobs, executor, is_retryable, is_worker_death
from .figures import plot_ensemble, plot_table
from .points import Point
from .store import (POINTS_DIR, check_manifest, check_out_dir, provenance_problem, read_result,
                    remove_stale_temporaries, stamp, write_atomic, write_manifest)
from .tables import assemble_table, column_attrs, ensemble, write_table


class StudyFigureWarning(UserWarning):
    """A study figure could not be drawn (the table and point files are written)."""


def default_point_function():
    """The point function of ``slab sweep``: :func:`slab.run.run_point`."""
    return run_point


@dataclass
class StudyResult:
    """What :func:`run` did: the folder, the table, which points were computed.

    ``figure_errors`` lists the figures that could not be drawn (each also warned as a
    :class:`StudyFigureWarning`); ``removed`` the stale temporary files deleted on resume;
    ``warnings`` the model warnings recorded in each point's file (``{point id: [record,
    ...]}``, :func:`slab.run.warning_records`), those of points computed earlier included.
    """

    out: Path
    points: list
    computed: list
    skipped: list
    recomputed: list
    table: object = None
    failed: dict = field(default_factory=dict)
    wall_time: float = 0.0
    figures: list = field(default_factory=list)
    figure_errors: list = field(default_factory=list)
    removed: list = field(default_factory=list)
    warnings: dict = field(default_factory=dict)
    #: a seed ensemble (only micro.seed swept): its means and standard errors (ensemble.nc)
    ensemble: object = None


def run(points: list[Point], out, *, func: Optional[Callable] = None, jobs: Optional[int] = None,
        scheduler: Optional[str] = None, workers: Optional[int] = None, quiet: bool = False,
        base: Optional[Scene] = None, figures: bool = True) -> StudyResult:
    """Compute every point not already in ``out`` and assemble the study table.

    Parameters
    ----------
    points : list of Point
        From :func:`slab.study.expand`.
    out : path
        The study folder (created).  Re-running with the same folder resumes.
    func : callable, optional
        ``func(scene) -> xarray.Dataset`` for one point; default :func:`slab.run.run_point`.
        Must be picklable (a module-level function).
    jobs : int, optional
        Local process pool size >= 1 (default: the number of CPUs); 1 computes inline.
        The pool's workers exit when this process dies.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``).
    workers : int, optional
        Start a local Dask cluster with this many worker processes.
    base : Scene, optional
        The base scene, recorded in the folder manifest and checked on resume.
    figures : bool
        Draw the study figures; a figure that fails is reported (a
        :class:`StudyFigureWarning` and ``StudyResult.figure_errors``), not hidden.

    Raises
    ------
    StudyError
        Unwritable folder, provenance mismatch, scheduler that does not answer, ``jobs < 1``.
    StudyIncomplete
        Some points could not be computed; those done are saved.  Its message and its
        ``retryable``/``deterministic`` attributes say which failures a re-run may fix (a
        worker died, memory or I/O ran out) and which it repeats (the point raises).
    """
    t_start = time.perf_counter()
    if not points:
        raise StudyError("the study has no points")
    if scheduler is None and workers is None:
        check_jobs(jobs)
    func = func or default_point_function()
    out = check_out_dir(out)
    pdir = out / POINTS_DIR
    pdir.mkdir(exist_ok=True)
    removed = remove_stale_temporaries(pdir) + remove_stale_temporaries(out)
    if removed:
        _say(quiet, f"slab: removed {len(removed)} temporary file(s) of interrupted writes in {out}")
    swept = list(dict.fromkeys(k for p in points for k in p.values))
    check_manifest(out, base or points[0].scene, sorted(swept))

    # what is there already
    todo, skipped, recomputed, cached = [], [], [], {}
    mismatches = []
    for p in points:
        path = pdir / p.filename
        if not path.exists():
            todo.append(p)
            continue
        try:
            ds = read_result(path)
        except CorruptResult as exc:
            _say(quiet, f"slab: {path.name} ({p.label()}) {exc}; recomputing it")
            recomputed.append(p)
            todo.append(p)
            continue
        problem = provenance_problem(ds, p)
        if problem:
            mismatches.append(f"{path.name} ({p.label()}): {problem}")
            continue
        cached[p.id] = ds
        skipped.append(p)
    if mismatches:
        raise StudyError(f"{out}: the folder holds results that disagree with this study, refusing to resume "
                         f"(use another --out): " + "; ".join(mismatches[:3])
                         + (f"; and {len(mismatches) - 3} more" if len(mismatches) > 3 else ""))
    write_manifest(out, base or points[0].scene, points)

    computed, failed, retryable = [], {}, {}
    if todo:
        if skipped and not quiet:
            _say(quiet, f"slab: resuming in {out}: {len(skipped)} of {len(points)} points done, "
                        f"{len(todo)} to compute")
        with executor(jobs, scheduler, workers, len(todo)) as submit:
            bar = _progress(len(points), len(points) - len(todo), quiet)
            try:
                for p, outcome in submit(func, todo):
                    if isinstance(outcome, BaseException):
                        if is_worker_death(outcome):
                            raise StudyIncomplete(
                                f"a worker process died ({type(outcome).__name__}: {outcome}); "
                                f"{len(skipped) + len(computed)} of {len(points)} points are saved in {out}; "
                                "re-run the same command to compute the rest",
                                failed={p.id: str(outcome)}, retryable={p.id: str(outcome)}) from None
                        failed[p.id] = f"{p.label()}: {type(outcome).__name__}: {outcome}"
                        if is_retryable(outcome):
                            retryable[p.id] = failed[p.id]
                        bar.update(1)
                        continue
                    ds, where = outcome
                    write_atomic(stamp(ds, p, where), pdir / p.filename)
                    cached[p.id] = read_result(pdir / p.filename)
                    computed.append(p)
                    bar.update(1)
            finally:
                bar.close()
    result = StudyResult(out=out, points=points, computed=computed, skipped=skipped, recomputed=recomputed,
                         failed=failed, removed=removed)
    if failed:
        # the table of what is done, the failed points as rows with their error (a sweep with a
        # point refused by design, e.g. a load beyond the model, still has its table); the
        # study figures and the ensemble wait for a complete study
        done = [p for p in points if p.id in cached]
        if done:
            import pandas as pd

            table = assemble_table(done, cached)
            rows = [dict({"point": p.id}, **p.values) for p in points if p.id in failed]
            table = pd.concat([table, pd.DataFrame(rows)], ignore_index=True)
            table["error"] = [failed.get(i, "") for i in table["point"]]
            order = {p.id: k for k, p in enumerate(points)}
            table = table.sort_values("point", key=lambda c: c.map(order), kind="stable", ignore_index=True)
            write_table(table, out, swept, column_attrs(cached[p.id] for p in done))
            result.table = table
        raise StudyIncomplete(_failure_message(failed, retryable, len(points), out), failed=failed,
                              retryable=retryable)
    result.warnings = {p.id: warning_records(cached[p.id]) for p in points}
    result.table = assemble_table(points, cached)
    write_table(result.table, out, swept, column_attrs(cached[p.id] for p in points))
    if swept == ["micro.seed"] and len(points) >= 2:
        # a seed ensemble: the means and standard errors of the profiles the points share
        try:
            result.ensemble = ensemble([cached[p.id] for p in points], [p.values["micro.seed"] for p in points])
        except ValueError as exc:  # profiles without a common range: the table stands, say why
            warnings.warn(f"the ensemble could not be averaged ({exc})", StudyFigureWarning, stacklevel=2)
        else:
            write_atomic(result.ensemble, out / "ensemble.nc")
    if figures:
        _figures(result, out, swept, [cached[p.id] for p in points])
    result.wall_time = time.perf_counter() - t_start
    return result


def _failure_message(failed: dict, retryable: dict, n: int, out) -> str:
    fixed = [m for k, m in failed.items() if k not in retryable]
    parts = []
    if fixed:
        parts.append(f"{len(fixed)} of {n} points failed deterministically (computing them again gives the same "
                     f"error; change the scene or the swept values): " + "; ".join(fixed[:3])
                     + (f"; and {len(fixed) - 3} more" if len(fixed) > 3 else ""))
    if retryable:
        msgs = list(retryable.values())
        parts.append(f"{len(msgs)} of {n} points failed for a reason that may pass (memory, I/O, a lost "
                     f"connection); re-run the same command to retry them: " + "; ".join(msgs[:3])
                     + (f"; and {len(msgs) - 3} more" if len(msgs) > 3 else ""))
    return (f"the points done are saved in {out} (and table.csv, table.nc: the failed points as rows with "
            "their error); " + " | ".join(parts))


def _figures(result: StudyResult, out: Path, swept: list, datasets: list):
    """Draw the study figures; each failure is warned and recorded, never hidden."""
    jobs = [("study", lambda: plot_table(result.table, out, swept))]
    if swept == ["micro.seed"]:  # an ensemble: average what the points share
        jobs.append(("ensemble", lambda: plot_ensemble(datasets, out, result.ensemble)))
    for name, draw in jobs:
        try:
            result.figures += draw()
        except Exception as exc:  # a figure must not lose the computed study; it is reported
            msg = f"the {name} figure could not be drawn ({type(exc).__name__}: {exc})"
            result.figure_errors.append(msg)
            warnings.warn(msg, StudyFigureWarning, stacklevel=3)


def _say(quiet, msg):
    if not quiet:
        print(msg, file=sys.stderr)


def _progress(total, initial, quiet):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc="study", unit="point", disable=quiet, file=sys.stderr,
                dynamic_ncols=True)
