"""The study folder on disk: per-point netCDF files written atomically with a checksum,
provenance stamps and checks, the manifest, and the clean-up of interrupted writes.

Each point is written to ``<out>/points/p-<id>.nc`` atomically: a temporary file in the
same folder (``.<name>.<pid>.<random>.tmp``), flushed, then :func:`os.replace`.  Its
attributes carry the provenance: the sha256 of the point's canonical scene JSON
(``scene_hash``) and the scene itself (``scene_json``), the package version, the solver,
mesh size, element order and timings, and a checksum of the data (``slab_checksum``) that
is verified whenever the file is read back.  Every variable gets CF-style ``units`` and
``long_name`` (:mod:`slab.study.variables`).
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import json
import os
import sys
import time
import uuid
import warnings
from pathlib import Path
from typing import Optional

import numpy as np

from .. import __version__
from ..scene import Scene, canonical_json, diff
from .errors import CorruptResult, StudyError
from .points import Point
from .variables import annotate

#: Version of the on-disk layout.
FORMAT = 1
MANIFEST = "study.json"
POINTS_DIR = "points"


def netcdf_engine() -> str:
    """``h5netcdf`` when installed, else ``scipy`` (netCDF3, no extra dependency)."""
    try:
        import h5netcdf  # noqa: F401

        return "h5netcdf"
    except ImportError:
        return "scipy"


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
    """Annotate a dataset and make it writable as netCDF3: no bool / int64 / object attrs."""
    ds = annotate(ds)
    for name in list(ds.variables):
        v = ds.variables[name]
        if v.dtype == bool:
            ds[name] = v.astype("i1")
        elif v.dtype.kind in "iu" and v.dtype.itemsize == 8:
            ds[name] = v.astype("f8") if np.any(np.abs(v.values) >= 2**31) else v.astype("i4")
        ds[name].attrs = {k: _attr(a) for k, a in v.attrs.items()}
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


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")


def write_atomic(ds, path, *, engine: Optional[str] = None) -> Path:
    """Write ``ds`` to ``path`` as netCDF so that ``path`` is either absent or complete:
    a temporary file in the same folder, flushed to disk, then :func:`os.replace`."""
    path = Path(path)
    engine = engine or netcdf_engine()
    ds = _prepare(ds)
    ds.attrs["slab_checksum"] = checksum(ds)
    ds.attrs["slab_complete"] = 1
    tmp = _tmp_name(path)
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
    """Write ``text`` to ``path`` (UTF-8) so that ``path`` is either absent or complete."""
    path = Path(path)
    tmp = _tmp_name(path)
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


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def remove_stale_temporaries(folder) -> list[Path]:
    """Delete the temporary files of writes that were interrupted (``.<name>.<pid>.<random>.tmp``
    whose writing process is gone, and write probes of dead processes); returns them.

    A temporary file of a process that is still running is left alone: it may be a
    write in progress.
    """
    folder = Path(folder)
    removed = []
    if not folder.is_dir():
        return removed
    for f in list(folder.glob(".*.tmp")) + list(folder.glob(".write-test-*")):
        # .<name>.<pid>.<hex>.tmp (see _tmp_name) and .write-test-<pid>-<hex> (check_out_dir)
        field = f.name.split(".")[-3] if f.suffix == ".tmp" else (f.name.split("-") + ["", "", ""])[2]
        pid = int(field) if field.isdigit() else None
        if pid is not None and pid != os.getpid() and _alive(pid):
            continue
        with contextlib.suppress(FileNotFoundError):
            f.unlink()
            removed.append(f)
    return removed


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


# ----------------------------------------------------------------------------- provenance
def stamp(ds, p: Point, where: dict):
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
        # the CPU time of the process that computed the point (its threads included): on a
        # shared machine the wall time is that times the number of jobs per core
        "timing_cpu_s": float(where.get("cpu_time", 0.0)),
    })
    for key in ("solver", "mesh_size", "element_order"):
        attrs.setdefault(key, "")
    ds.attrs = attrs
    return ds


def provenance_problem(ds, p: Point) -> Optional[str]:
    """Why a stored point file does not belong to ``p`` (version or scene), or ``None``."""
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


def check_manifest(out: Path, base: Scene, swept: list):
    """Refuse a folder whose manifest records another package version or base scene."""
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
    d = diff(_drop(old, ignore), _drop(new, ignore))
    if d:
        raise StudyError(f"{out}: the folder holds a study of a different scene, refusing to resume "
                         f"(use another --out): " + "; ".join(d[:5]))


def _drop(d: dict, paths) -> dict:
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


def write_manifest(out: Path, base: Scene, points: list):
    man = {
        "format": FORMAT,
        "package": "granular-slab",
        "package_version": __version__,
        "scene_name": base.name,
        "base_scene": base.physics(),
        "base_scene_hash": base.content_hash(),
        "swept": sorted({k for p in points for k in p.values}),
        "sweep_order": list(dict.fromkeys(k for p in points for k in p.values)),
        "points": {p.id: p.values for p in points},
    }
    write_text_atomic(json.dumps(man, indent=1, sort_keys=True), out / MANIFEST)
