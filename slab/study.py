"""Studies: sweeps over scene parameters and seed ensembles, one result file per point.

A study is a base scene and a set of points, each point a ``{dotted.key.path: value}``
override of the base (``micro.rows``, ``material.K1``, ``floor.kn``, ``load.angle``,
``compare.width``, ``micro.seed``, ...).  Points are computed by a local process pool
(default), inline (``jobs=1``), or on a Dask cluster (``scheduler=ADDRESS`` or
``workers=N`` for a local one).

Results
-------
Each point is written to ``<out>/points/p-<id>.nc`` (netCDF through xarray) atomically: a
temporary file in the same folder, flushed, then :func:`os.replace`.  Its attributes carry
the provenance: the sha256 of the point's canonical scene JSON (``scene_hash``) and the
scene itself (``scene_json``), the package version, the solver, mesh size, element order
and timings, and a checksum of the data (``slab_checksum``) that is verified whenever the
file is read back.

Resume: re-running a study in the same folder skips every point whose file is present and
verified; a missing, truncated or corrupted file is (re)computed, never silently read.  A
folder whose points were made from a different scene or package version is refused, with
the difference named.  When every point is present the study table (one row per point:
the swept values and the scalar results) is written as ``table.nc`` and ``table.csv``.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import os
import socket
import sys
import time
import uuid
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from . import __version__
from core.figures import save_figure
from .scene import SceneError, Scene, canonical_json, check_sweep, diff

#: Version of the on-disk layout.
FORMAT = 1
MANIFEST = "study.json"
POINTS_DIR = "points"

#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 10.0


class StudyError(ValueError):
    """A study that cannot be run as asked (bad sweep, bad folder, provenance mismatch)."""


class StudyIncomplete(RuntimeError):
    """Some points were not computed (a worker died, or points failed); re-run to finish."""


def netcdf_engine() -> str:
    """``h5netcdf`` when installed, else ``scipy`` (netCDF3, no extra dependency)."""
    try:
        import h5netcdf  # noqa: F401

        return "h5netcdf"
    except ImportError:
        return "scipy"


# ----------------------------------------------------------------------------- points
@dataclass(frozen=True)
class Point:
    """One study point: the override values and the resulting scene."""

    values: dict
    scene: Scene = field(compare=False)

    @property
    def id(self) -> str:
        """Stable id from the override values (not from the base scene, so that a base
        scene that changed is caught as a provenance mismatch, not as a new point)."""
        return hashlib.sha256(canonical_json(self.values).encode()).hexdigest()[:16]

    @property
    def filename(self) -> str:
        return f"p-{self.id}.nc"

    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.values.items()) or "(base scene)"


def parse_values(text: str, name: str = "--param") -> list:
    """Parse the VALUES of ``--param NAME=VALUES``.

    ``a,b,c`` (a list; numbers, true/false or words), ``start:stop:num`` (``num`` evenly
    spaced numbers, ends included) or ``start:stop:num:log`` (geometric spacing).
    """
    text = text.strip()
    if not text:
        raise StudyError(f"{name}: a sweep needs at least one value (NAME=v1,v2,... or NAME=start:stop:num)")
    if ":" in text and "," not in text:
        parts = text.split(":")
        if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] != "log"):
            raise StudyError(f"{name}: a range is start:stop:num or start:stop:num:log, got {text!r}")
        try:
            a, b = float(parts[0]), float(parts[1])
            n = int(parts[2])
        except ValueError:
            raise StudyError(f"{name}: a range is start:stop:num (numbers), got {text!r}") from None
        if n < 1:
            raise StudyError(f"{name}: a range needs num >= 1, got {n}")
        if len(parts) == 4:
            if a <= 0 or b <= 0:
                raise StudyError(f"{name}: a log range needs start, stop > 0, got {text!r}")
            vals = np.geomspace(a, b, n)
        else:
            vals = np.linspace(a, b, n)
        ints = all(float(p).is_integer() for p in parts[:2]) and "." not in parts[0] + parts[1] and len(parts) == 3
        out = [float(v) for v in vals]
        if ints and all(v.is_integer() for v in out):
            return [int(v) for v in out]
        return out
    items = [t.strip() for t in text.split(",")]
    if any(t == "" for t in items):
        raise StudyError(f"{name}: empty value in {text!r}")
    return [_scalar(t) for t in items]


def _scalar(t: str):
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t.strip("'\"")


def parse_params(params: list[str]) -> dict:
    """``["micro.rows=4,8", "material.K1=0.1:1:3"]`` -> ``{path: [values]}``."""
    out = {}
    for p in params or []:
        if "=" not in p:
            raise StudyError(f"--param {p!r}: expected NAME=VALUES, e.g. micro.rows=4,8,16")
        name, vals = p.split("=", 1)
        name = name.strip()
        if not name:
            raise StudyError(f"--param {p!r}: the parameter name is empty")
        out[name] = parse_values(vals, name=f"--param {name}")
    return out


def expand(scene: Scene, sweep: Optional[dict] = None, seeds=None, mode: Optional[str] = None) -> list[Point]:
    """The points of a study.

    Parameters
    ----------
    scene : Scene
        The base scene; its ``[study]`` section supplies the sweep, seeds and mode, which
        ``sweep`` (``{path: [values]}``, e.g. from the command line), ``seeds`` (an int
        ensemble size or a list) and ``mode`` ("grid" or "zip") extend or replace.
    """
    merged = {k: list(v) for k, v in scene.study.sweep}
    origin = scene.source
    if sweep:
        base = {k: v for k, v in scene.data.items() if k not in ("study", "crossover")}
        try:
            merged.update(check_sweep(base, sweep, origin, prefix="--param "))
        except SceneError as exc:
            raise StudyError(str(exc)) from None
    mode = mode or scene.study.mode
    if mode not in ("grid", "zip"):
        raise StudyError(f"--mode must be 'grid' or 'zip', got {mode!r}")
    if seeds is None:
        seeds = scene.study.seeds
    elif isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            raise StudyError(f"--seeds must be >= 1, got {seeds}")
        seeds = list(range(seeds))
    if seeds is not None:
        if scene.micro is None:
            raise StudyError("a seed ensemble needs scene.models to include 'micro'")
        if "micro.seed" in merged:
            raise StudyError("micro.seed is both swept and given as an ensemble (seeds); use one of them")
        merged["micro.seed"] = list(seeds)
    if not merged:
        raise StudyError("nothing to sweep: give --param NAME=VALUES (or --seeds N), or a [study.sweep] "
                         "table in the scene")
    names = list(merged)
    if mode == "zip":
        ens = merged.pop("micro.seed", None) if seeds is not None else None
        zipped = [n for n in names if n != "micro.seed" or ens is None]
        lens = {n: len(merged[n]) for n in zipped}
        if len(set(lens.values())) > 1:
            raise StudyError("mode 'zip' needs value lists of equal length, got "
                             + ", ".join(f"{k}: {v}" for k, v in lens.items()))
        combos = [dict(zip(zipped, vals)) for vals in zip(*(merged[n] for n in zipped))]
        if ens is not None:
            combos = [{**c, "micro.seed": s} for c in combos for s in ens]
    else:
        combos = [dict(zip(names, vals)) for vals in itertools.product(*(merged[n] for n in names))]
    points = []
    for values in combos:
        try:
            sc = scene.with_values(values)
        except SceneError as exc:
            raise StudyError(f"point {values}: {exc}") from None
        points.append(Point(values=values, scene=sc))
    ids = [p.id for p in points]
    if len(set(ids)) != len(ids):
        raise StudyError("the sweep lists the same point twice")
    return points


# ----------------------------------------------------------------------------- files
def _canonical_bytes(ds) -> bytes:
    """Deterministic bytes of a dataset's variables, independent of the file format
    (values as little-endian float64, strings as UTF-8)."""
    h = hashlib.sha256()
    for name in sorted(map(str, ds.variables)):
        var = ds.variables[name]
        h.update(name.encode() + b"\0" + repr(tuple(var.dims)).encode() + repr(var.shape).encode())
        arr = np.asarray(var.values)
        if arr.dtype.kind in "biuf":
            h.update(np.ascontiguousarray(arr, dtype="<f8").tobytes())
        else:
            h.update("\x1f".join(map(str, arr.ravel().tolist())).encode())
    return h.digest()


def checksum(ds) -> str:
    """sha256 (hex) of a dataset's variables (see :func:`_canonical_bytes`)."""
    return _canonical_bytes(ds).hex()


def _prepare(ds):
    """Make a dataset writable as netCDF3: no bool / int64 / object attrs."""
    ds = ds.copy()
    for name in list(ds.variables):
        v = ds.variables[name]
        if v.dtype == bool:
            ds[name] = v.astype("i1")
        elif v.dtype.kind in "iu" and v.dtype.itemsize == 8:
            ds[name] = v.astype("f8") if np.any(np.abs(v.values) >= 2**31) else v.astype("i4")
    ds.attrs = {k: _attr(v) for k, v in ds.attrs.items()}
    return ds


def _attr(v):
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, (int, np.integer)):
        return int(v) if abs(int(v)) < 2**31 else float(v)
    if isinstance(v, (float, np.floating, str)):
        return v
    if v is None:
        return ""
    return json.dumps(v, sort_keys=True, default=str)


def write_atomic(ds, path, *, engine: Optional[str] = None) -> Path:
    """Write ``ds`` to ``path`` as netCDF so that ``path`` is either absent or complete:
    a temporary file in the same folder, flushed to disk, then :func:`os.replace`."""
    path = Path(path)
    engine = engine or netcdf_engine()
    ds = _prepare(ds)
    ds.attrs["slab_checksum"] = checksum(ds)
    ds.attrs["slab_complete"] = 1
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        ds.to_netcdf(tmp, engine=engine)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    _fsync_dir(path.parent)
    return path


def write_text_atomic(text: str, path) -> Path:
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    return path


def _fsync_dir(path: Path):
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


class CorruptResult(Exception):
    """A result file that cannot be trusted (truncated, altered or unfinished)."""


def read_result(path):
    """Read a result file written by :func:`write_atomic` and verify it.

    Raises :class:`CorruptResult` when it cannot be opened, has no completion marker or
    its data do not match the stored checksum.
    """
    import xarray as xr

    path = Path(path)
    try:
        with open(path, "rb") as fh:
            magic = fh.read(4)
        engine = "h5netcdf" if magic.startswith(b"\x89HDF") else "scipy"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with xr.open_dataset(path, engine=engine, mask_and_scale=False, decode_times=False) as ds:
                ds = ds.load()
    except Exception as exc:  # any failure to read is corruption, whatever raised it
        raise CorruptResult(f"cannot be read ({type(exc).__name__}: {exc})") from None
    if int(ds.attrs.get("slab_complete", 0)) != 1 or "slab_checksum" not in ds.attrs:
        raise CorruptResult("has no completion marker")
    stored = ds.attrs["slab_checksum"]
    if checksum(ds) != stored:
        raise CorruptResult("data do not match the stored checksum")
    return ds


# ----------------------------------------------------------------------------- execution
def _timed(func, scene):
    """Run one point (in a worker): the dataset and where/how long it ran."""
    t0 = time.perf_counter()
    ds = func(scene)
    return ds, {"wall_time": time.perf_counter() - t0, "host": socket.gethostname(), "pid": os.getpid()}


def default_point_function():
    from .run import run_point

    return run_point


@dataclass
class StudyResult:
    """What :func:`run` did: the folder, the table, which points were computed."""

    out: Path
    points: list
    computed: list
    skipped: list
    recomputed: list
    table: object = None
    failed: dict = field(default_factory=dict)
    wall_time: float = 0.0
    figures: list = field(default_factory=list)


def check_out_dir(out) -> Path:
    """Create ``out`` (and parents) and make sure files can be written there."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}-{uuid.uuid4().hex[:6]}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise StudyError(f"--out {out}: the output folder cannot be written ({exc.strerror or exc})") from None
    return out


def run(points: list[Point], out, *, func: Optional[Callable] = None, jobs: Optional[int] = None,
        scheduler: Optional[str] = None, workers: Optional[int] = None, quiet: bool = False,
        base: Optional[Scene] = None, figures: bool = True) -> StudyResult:
    """Compute every point not already in ``out`` and assemble the study table.

    Parameters
    ----------
    points : list of Point
        From :func:`expand`.
    out : path
        The study folder (created).  Re-running with the same folder resumes.
    func : callable, optional
        ``func(scene) -> xarray.Dataset`` for one point; default :func:`slab.run.run_point`.
        Must be picklable (a module-level function).
    jobs : int, optional
        Local process pool size (default: the number of CPUs); 1 computes inline.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``).
    workers : int, optional
        Start a local Dask cluster with this many worker processes.
    base : Scene, optional
        The base scene, recorded in the folder manifest and checked on resume.

    Raises
    ------
    StudyError
        Unwritable folder, provenance mismatch, scheduler that does not answer.
    StudyIncomplete
        Some points could not be computed (a worker died, a point raised); those done are
        saved, and re-running completes the study.
    """
    t_start = time.perf_counter()
    if not points:
        raise StudyError("the study has no points")
    func = func or default_point_function()
    out = check_out_dir(out)
    pdir = out / POINTS_DIR
    pdir.mkdir(exist_ok=True)
    swept = sorted({k for p in points for k in p.values})
    _check_manifest(out, base or points[0].scene, swept)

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
        problem = _provenance_problem(ds, p)
        if problem:
            mismatches.append(f"{path.name} ({p.label()}): {problem}")
            continue
        cached[p.id] = ds
        skipped.append(p)
    if mismatches:
        raise StudyError(f"{out}: the folder holds results that disagree with this study, refusing to resume "
                         f"(use another --out): " + "; ".join(mismatches[:3])
                         + (f"; and {len(mismatches) - 3} more" if len(mismatches) > 3 else ""))
    _write_manifest(out, base or points[0].scene, points)

    computed, failed = [], {}
    if todo:
        if skipped and not quiet:
            _say(quiet, f"slab: resuming in {out}: {len(skipped)} of {len(points)} points done, "
                        f"{len(todo)} to compute")
        with _executor(jobs, scheduler, workers, len(todo)) as submit:
            bar = _progress(len(points), len(points) - len(todo), quiet)
            try:
                for p, outcome in submit(func, todo):
                    if isinstance(outcome, BaseException):
                        if _is_worker_death(outcome):
                            raise StudyIncomplete(
                                f"a worker process died ({type(outcome).__name__}: {outcome}); "
                                f"{len(skipped) + len(computed)} of {len(points)} points are saved in {out}; "
                                "re-run the same command to compute the rest") from None
                        failed[p.id] = f"{p.label()}: {type(outcome).__name__}: {outcome}"
                        bar.update(1)
                        continue
                    ds, where = outcome
                    ds = _stamp(ds, p, where)
                    write_atomic(ds, pdir / p.filename)
                    cached[p.id] = read_result(pdir / p.filename)
                    computed.append(p)
                    bar.update(1)
            finally:
                bar.close()
    result = StudyResult(out=out, points=points, computed=computed, skipped=skipped, recomputed=recomputed,
                         failed=failed)
    if failed:
        raise StudyIncomplete(f"{len(failed)} of {len(points)} points failed (re-run to retry them): "
                              + "; ".join(list(failed.values())[:3]))
    result.table = assemble_table(points, cached)
    write_table(result.table, out)
    if figures:
        with contextlib.suppress(Exception):
            result.figures = plot_table(result.table, out, swept)
        if swept == ["micro.seed"]:  # an ensemble: average what the points share
            with contextlib.suppress(Exception):
                result.figures += plot_ensemble([cached[p.id] for p in points], out)
    result.wall_time = time.perf_counter() - t_start
    return result


def _say(quiet, msg):
    if not quiet:
        print(msg, file=sys.stderr)


def _progress(total, initial, quiet):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc="study", unit="point", disable=quiet, file=sys.stderr,
                dynamic_ncols=True)


def _is_worker_death(exc) -> bool:
    from concurrent.futures.process import BrokenProcessPool

    if isinstance(exc, BrokenProcessPool):
        return True
    name = type(exc).__name__
    return name in ("KilledWorker", "CommClosedError")


def _stamp(ds, p: Point, where: dict):
    """Add the point's provenance to a dataset's attributes."""
    ds = ds.copy()
    attrs = dict(ds.attrs)
    attrs.update({
        "scene_hash": p.scene.content_hash(),
        "scene_json": p.scene.canonical_json(),
        "scene_name": p.scene.name,
        "point_id": p.id,
        "point_values": canonical_json(p.values),
        "package": "granular-slab",
        "package_version": __version__,
        "python_version": sys.version.split()[0],
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "host": where.get("host", ""),
        "worker_pid": where.get("pid", 0),
        "timing_wall_s": float(where.get("wall_time", 0.0)),
    })
    for key in ("solver", "mesh_size", "element_order"):
        attrs.setdefault(key, "")
    ds.attrs = attrs
    return ds


def _provenance_problem(ds, p: Point) -> Optional[str]:
    a = ds.attrs
    if a.get("package_version") != __version__:
        return f"made with package version {a.get('package_version')!r}, this is {__version__!r}"
    if a.get("scene_hash") != p.scene.content_hash():
        try:
            old = json.loads(a.get("scene_json", "{}"))
        except ValueError:
            return "scene hash differs and the stored scene cannot be read"
        d = diff(old, p.scene.physics())
        return "scene differs: " + ", ".join(d[:4]) if d else "scene hash differs"
    return None


def _check_manifest(out: Path, base: Scene, swept: list):
    path = out / MANIFEST
    if not path.exists():
        return
    try:
        man = json.loads(path.read_text())
    except (OSError, ValueError):
        return  # a broken manifest is rewritten; the point files carry their own provenance
    if man.get("package_version") != __version__:
        raise StudyError(f"{out}: made with package version {man.get('package_version')!r}, this is "
                         f"{__version__!r}; refusing to resume (use another --out)")
    old = dict(man.get("base_scene", {}))
    new = base.physics()
    ignore = set(swept) | set(man.get("swept", []))
    d = [line for line in diff(_drop(old, ignore), _drop(new, ignore))]
    if d:
        raise StudyError(f"{out}: the folder holds a study of a different scene, refusing to resume "
                         f"(use another --out): " + "; ".join(d[:5]))


def _drop(d: dict, paths) -> dict:
    import copy

    d = copy.deepcopy(d)
    for p in paths:
        node, parts = d, p.split(".")
        for part in parts[:-1]:
            node = node.get(part, {}) if isinstance(node, dict) else {}
        if isinstance(node, dict):
            node.pop(parts[-1], None)
            if parts[0] == "micro" and parts[-1] in ("rows", "columns", "aspect"):
                node.pop("columns", None)
                node.pop("aspect", None)
    return d


def _write_manifest(out: Path, base: Scene, points: list):
    man = {
        "format": FORMAT,
        "package": "granular-slab",
        "package_version": __version__,
        "scene_name": base.name,
        "base_scene": base.physics(),
        "base_scene_hash": base.content_hash(),
        "swept": sorted({k for p in points for k in p.values}),
        "points": {p.id: p.values for p in points},
    }
    write_text_atomic(json.dumps(man, indent=1, sort_keys=True), out / MANIFEST)


def _completed(futs, as_completed):
    """``(point, result | exception)`` for a ``{future: point}`` map, in completion order
    (the same for Dask and concurrent.futures futures)."""
    for fut in as_completed(futs):
        p = futs[fut]
        try:
            yield p, fut.result()
        except Exception as exc:
            yield p, exc


@contextlib.contextmanager
def _executor(jobs, scheduler, workers, n_todo):
    """Yield ``submit(func, points)`` -> iterator of ``(point, (ds, where) | exception)``
    in completion order."""
    if scheduler is not None or workers is not None:
        with _dask_client(scheduler, workers) as client:
            def submit(func, points):
                from dask.distributed import as_completed

                return _completed({client.submit(_timed, func, p.scene, pure=False,
                                                 key=f"slab-point-{p.id}-{uuid.uuid4().hex[:6]}"): p
                                   for p in points}, as_completed)

            yield submit
        return
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise StudyError(f"--jobs must be >= 1, got {jobs}")
    if jobs == 1 or n_todo == 1:
        def submit(func, points):
            for p in points:
                try:
                    yield p, _timed(func, p.scene)
                except Exception as exc:
                    yield p, exc

        yield submit
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=min(jobs, n_todo))
    try:
        def submit(func, points):
            return _completed({pool.submit(_timed, func, p.scene): p for p in points}, as_completed)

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
    if workers < 1:
        raise StudyError(f"--workers must be >= 1, got {workers}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


# ----------------------------------------------------------------------------- table
def _scalars(ds) -> dict:
    out = {}
    for name, v in ds.data_vars.items():
        if v.ndim == 0 and v.dtype.kind in "biuf":
            out[str(name)] = float(v.values)
    for key in ("solver", "mesh_size", "element_order", "timing_wall_s"):
        if key in ds.attrs and ds.attrs[key] != "":
            out.setdefault(key, ds.attrs[key])
    return out


def assemble_table(points: list[Point], results: dict):
    """One row per point: ``point`` id, the swept values, the scalar results."""
    import pandas as pd

    rows = []
    for p in points:
        ds = results[p.id]
        row = {"point": p.id}
        row.update(p.values)
        row.update(_scalars(ds))
        rows.append(row)
    return pd.DataFrame(rows)


def write_table(df, out: Path):
    """``table.csv`` and ``table.nc`` in ``out`` (both atomic)."""
    import xarray as xr

    write_text_atomic(df.to_csv(index=False), out / "table.csv")
    ds = xr.Dataset({c: ("point", df[c].to_numpy()) for c in df.columns if c != "point"},
                    coords={"point": df["point"].astype(str).to_numpy()})
    for c in list(ds.data_vars):
        if ds[c].dtype == object:
            ds[c] = ds[c].astype(str)
    ds.attrs.update({"package_version": __version__, "n_points": len(df)})
    write_atomic(ds, out / "table.nc")


def summary(df, swept=None, max_rows: int = 40) -> str:
    """A text table of the study: the swept parameters, then the results that vary
    between points (constant columns are listed once underneath)."""
    import pandas as pd

    swept = [c for c in (swept or []) if c in df.columns]
    rest = [c for c in df.columns if c not in swept and c != "point"]
    varying = [c for c in rest if df[c].nunique(dropna=False) > 1]
    constant = [c for c in rest if c not in varying]
    with pd.option_context("display.max_columns", 14, "display.width", 160, "display.precision", 4):
        text = df[swept + varying].head(max_rows).to_string(index=False)
    if len(df) > max_rows:
        text += f"\n... {len(df) - max_rows} more rows in table.csv"
    if constant:
        text += "\nsame for every point: " + ", ".join(f"{c} = {df[c].iloc[0]}" for c in constant)
    return text


#: Results plotted first by :func:`plot_table` (the comparisons, then the profiles' peaks).
PLOT_FIRST = ("floor_difference", "floor_l2_difference", "bulk_difference", "err_floor", "err_cg", "err_bulk",
              "floor_peak_micro", "floor_peak_continuum", "continuum_error_estimate", "force_mean")


def plot_table(df, out: Path, swept: list) -> list:
    """Each scalar result against the first numeric swept parameter (PNG and PDF)."""
    from matplotlib.figure import Figure

    from pandas.api.types import is_numeric_dtype

    numeric = [k for k in swept if k in df and is_numeric_dtype(df[k]) and k != "micro.seed"]
    if not numeric:
        return []
    x = numeric[0]
    others = [k for k in swept if k != x]
    cand = [c for c in df.columns if c not in swept and c not in ("point", "timing_wall_s", "mesh_size",
                                                                  "element_order", "solver")
            and is_numeric_dtype(df[c]) and df[c].nunique() > 1
            and not c.startswith(("time_", "t_")) and "residual" not in c and not c.startswith("floor_force")]
    first = [c for c in PLOT_FIRST if c in cand]
    metrics = (first + [c for c in cand if c not in first])[:6]
    if not metrics:
        return []
    fig = Figure(figsize=(4.0 * min(3, len(metrics)), 3.2 * ((len(metrics) + 2) // 3)))
    ncol = min(3, len(metrics))
    nrow = (len(metrics) + ncol - 1) // ncol
    for i, m in enumerate(metrics):
        ax = fig.add_subplot(nrow, ncol, i + 1)
        groups = df.groupby(others) if others else [((), df)]
        for key, g in groups:
            g = g.sort_values(x)
            key = key if isinstance(key, tuple) else (key,)
            label = ", ".join(f"{k}={v}" for k, v in zip(others, key)) if others else None
            ax.plot(g[x], g[m], "o-", ms=3, label=label)
        if others and i == 0:
            ax.legend(fontsize=6)
        ax.set_xlabel(x)
        ax.set_ylabel(m)
    fig.tight_layout()
    return [Path(p) for p in save_figure(fig, out, "study", dpi=120)]


def plot_ensemble(datasets: list, out: Path) -> list:
    """Averages over all points of the profiles they share (PNG and PDF): the force
    distribution (mean of the per-point histograms) and the floor profile (mean and
    spread), when every point has them on the same grid."""
    from matplotlib.figure import Figure

    paths = []
    if len(datasets) < 2:
        return paths
    for var, coord, stem, xlabel, ylabel, log in (
            ("force_hist", "force_bin", "ensemble_force_distribution", "|f| / <|f|>", "P", True),
            ("micro_floor_szz", "x_floor", "ensemble_floor_profile", "x", r"$\sigma_{zz}(x, 0)$", False)):
        if not all(var in ds and coord in ds.coords for ds in datasets):
            continue
        xs = [ds[coord].values for ds in datasets]
        if any(x.shape != xs[0].shape or not np.allclose(x, xs[0]) for x in xs):
            continue
        ys = np.array([ds[var].values for ds in datasets])
        mean, std = ys.mean(axis=0), ys.std(axis=0)
        fig = Figure(figsize=(5.6, 4.0))
        ax = fig.add_subplot(111)
        if log:
            ax.semilogy(xs[0], np.where(mean > 0, mean, np.nan), "o-", ms=3)
        else:
            ax.plot(xs[0], mean, "-")
            ax.fill_between(xs[0], mean - std, mean + std, alpha=0.3)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"ensemble of {len(datasets)} points")
        fig.tight_layout()
        paths += [Path(p) for p in save_figure(fig, out, stem, dpi=120)]
    return paths
