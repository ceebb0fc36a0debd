"""A cheap, deterministic study-point function for the study-engine tests.

A closed-form "floor profile" of a scene, so that the engine (sweeps, pools, files,
resume) is tested apart from the solvers; the real point function is tested in
test_cli.py.  ``STUDY_TOY_SLEEP`` (seconds) slows each point down.  For the kill test,
``STUDY_TOY_SLOW_FROM`` (rows) holds the points from that size on until the file
``STUDY_TOY_GATE`` exists (an event the test controls, not a duration: the kill lands while
they run however loaded the machine is), for at most ``STUDY_TOY_SLOW`` seconds (a bound,
so that a test that fails never leaves a worker waiting); without a gate they sleep
``STUDY_TOY_SLOW`` seconds.
"""

import os
import time

import numpy as np
import xarray as xr


def profile(scene):
    rows = scene.micro.rows
    slow_from = os.environ.get("STUDY_TOY_SLOW_FROM")
    if slow_from is not None and rows >= int(slow_from):
        hold = float(os.environ.get("STUDY_TOY_SLOW", "0"))
        gate = os.environ.get("STUDY_TOY_GATE")
        if gate is None:
            time.sleep(hold)
        else:
            until = time.monotonic() + hold
            while not os.path.exists(gate) and time.monotonic() < until:
                time.sleep(0.02)
    else:
        time.sleep(float(os.environ.get("STUDY_TOY_SLEEP", "0")))
    x = np.linspace(-3.0, 3.0, 13)
    w = rows * (1.0 + scene.material.K2 / scene.material.K1) / 4 + 0.1 * scene.micro.seed
    szz = -np.exp(-(x / w) ** 2) / (np.sqrt(np.pi) * w)
    ds = xr.Dataset(
        {"floor_szz": ("x", szz), "peak": ((), float(szz.min())), "width": ((), float(w))},
        coords={"x": x},
        attrs={"solver": "toy", "mesh_size": 0.0, "element_order": 0},
    )
    # a point function describes what it returns (the study keeps its own words)
    ds["peak"].attrs.update(units="F d-1", long_name="toy peak floor stress")
    ds["width"].attrs.update(units="d", long_name="toy profile width")
    ds["floor_szz"].attrs.update(units="F d-1", long_name="toy floor stress")
    return ds


def ragged(scene):
    """The profile on a grid whose length grows with the size (as a network's floor
    contacts do), for gathering profiles of different lengths."""
    n = 5 + 2 * scene.micro.rows
    x = np.linspace(-3.0, 3.0, n)
    ds = profile(scene)
    w = float(ds["width"])
    out = xr.Dataset({"floor_szz": ("x", -np.exp(-(x / w) ** 2)), "peak": ((), -1.0), "width": ((), w),
                       "n_samples": ((), float(n))}, coords={"x": x}, attrs=dict(ds.attrs))
    for name in ("floor_szz", "peak", "width"):
        out[name].attrs.update(ds[name].attrs)
    return out


def fails_deterministically(scene):
    if scene.micro.rows == 4:
        raise ValueError("micro.rows = 4 is not supported by the toy")
    return profile(scene)


def runs_out_of_memory(scene):
    if scene.micro.rows == 4:
        raise MemoryError("toy out of memory")
    return profile(scene)
