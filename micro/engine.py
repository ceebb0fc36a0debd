"""LAMMPS, the DEM engine behind :func:`micro.deposit`, loaded from a plain pip install.

The PyPI ``lammps`` wheels link ``libmpi.so.12`` (MPICH), which the ``mpich`` wheel (the
``mpi`` extra of ``lammps``) installs into ``<prefix>/lib``: a folder the dynamic loader
does not search from a virtual environment.  Before the LAMMPS library is opened the MPI
library is therefore loaded once per process with ``RTLD_GLOBAL`` from where the ``mpich``
distribution says it put it (so no ``LD_LIBRARY_PATH`` is needed, also in worker
processes, which preload it for themselves on first use).

Every LAMMPS instance lives inside :func:`lammps_session`: created with ``-screen none
-log none -nocite`` (it prints nothing) and closed on exit, also on error, so no engine
state outlives a call.
"""

from __future__ import annotations

import ctypes
import os
import sys
import threading
from contextlib import contextmanager
from importlib import metadata

#: How to get the engine, quoted in every error that says it is missing.
INSTALL_HINT = ("pip install 'lammps[mpi]' (or the project's extras: pip install -e '.[test]' or "
                "'.[lammps]'; wheels exist for Linux x86_64/aarch64 and macOS arm64)")

#: LAMMPS packages :func:`micro.deposit` needs.
REQUIRED_PACKAGES = ("GRANULAR",)

_MPI_NAMES = ("libmpi.so.12", "libmpi.12.dylib")
_LOCK = threading.Lock()
_STATE: dict = {}


class EngineUnavailableError(ImportError):
    """LAMMPS (or a package of it that is needed) cannot be loaded; the message says why
    and how to install it."""


def _mpi_candidates():
    """Paths of the MPICH shared library, from the ``mpich`` distribution's file list
    first, then ``<prefix>/lib`` of this interpreter."""
    try:
        dist = metadata.distribution("mpich")
        for f in dist.files or ():
            if f.name in _MPI_NAMES:
                yield os.path.realpath(dist.locate_file(f))
    except metadata.PackageNotFoundError:
        pass
    for prefix in (sys.prefix, sys.base_prefix):
        for name in _MPI_NAMES:
            yield os.path.join(prefix, "lib", name)


def _preload_mpi():
    for path in _mpi_candidates():
        if os.path.exists(path):
            try:
                ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
                return path
            except OSError:
                continue
    return None


def lammps_class():
    """The ``lammps.lammps`` class, ready to construct, with the required packages checked.

    Raises
    ------
    EngineUnavailableError
        The Python package is not installed, its shared library (or MPI) cannot be
        loaded, or it lacks the GRANULAR package; the message says how to install it.
    """
    with _LOCK:
        if "class" in _STATE:
            return _STATE["class"]
        if "error" in _STATE:
            raise EngineUnavailableError(_STATE["error"])
        mpi = _preload_mpi()
        try:
            from lammps import lammps  # heavy optional dependency, loaded on first use
        except ImportError as exc:
            _STATE["error"] = f"the Python package 'lammps' is not installed ({exc}); {INSTALL_HINT}"
            raise EngineUnavailableError(_STATE["error"]) from exc
        try:
            lmp = lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
        except OSError as exc:  # the shared library or its MPI cannot be opened
            where = f" (MPI preloaded from {mpi})" if mpi else " (no MPICH library found to preload)"
            _STATE["error"] = f"the LAMMPS shared library cannot be loaded: {exc}{where}; {INSTALL_HINT}"
            raise EngineUnavailableError(_STATE["error"]) from exc
        try:
            missing = [p for p in REQUIRED_PACKAGES if p not in lmp.installed_packages]
            version = lmp.version()
        finally:
            lmp.close()
        if missing:
            _STATE["error"] = (f"this LAMMPS build ({version}) lacks the package(s) {', '.join(missing)}; "
                               f"{INSTALL_HINT}")
            raise EngineUnavailableError(_STATE["error"])
        _STATE["class"] = lammps
        _STATE["version"] = version
        _STATE["mpi"] = mpi
        return lammps


def available() -> bool:
    """True when :func:`lammps_class` would succeed."""
    try:
        lammps_class()
    except EngineUnavailableError:
        return False
    return True


def version() -> int:
    """The LAMMPS version number (e.g. ``20250722``)."""
    lammps_class()
    return _STATE["version"]


@contextmanager
def lammps_session(log: str | None = None):
    """Yield a fresh serial LAMMPS instance that prints nothing; closed on exit.

    Parameters
    ----------
    log : str, optional
        A log file to write (default none).
    """
    cls = lammps_class()
    lmp = cls(cmdargs=["-screen", "none", "-log", log or "none", "-nocite"])
    try:
        yield lmp
    finally:
        lmp.close()
