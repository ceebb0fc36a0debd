"""A gmsh session as a context manager.

gmsh keeps global state; it is initialised and finalised around each use so that meshing
works in worker processes and threads (``interruptible=False``: gmsh must not install a
signal handler outside the main thread), with a lock since the state is per process.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager

_LOCK = threading.Lock()


@contextmanager
def gmsh_session():
    """Yield the initialised ``gmsh`` module; finalise it on exit (also on error)."""
    import gmsh

    with _LOCK:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.option.setNumber("General.Verbosity", 0)
            yield gmsh
        finally:
            gmsh.finalize()
