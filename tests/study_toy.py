"""A cheap, deterministic study-point function for the study-engine tests.

A closed-form "floor profile" of a scene, so that the engine (sweeps, pools, files,
resume) is tested apart from the solvers; the real point function is tested in
test_cli.py.  ``STUDY_TOY_SLEEP`` (seconds) slows each point down for the kill test.
"""

import os
import time

import numpy as np
import xarray as xr


def profile(scene):
    time.sleep(float(os.environ.get("STUDY_TOY_SLEEP", "0")))
    rows = scene.micro.rows
    x = np.linspace(-3.0, 3.0, 13)
    w = rows * (1.0 + scene.material.K2 / scene.material.K1) / 4 + 0.1 * scene.micro.seed
    szz = -np.exp(-(x / w) ** 2) / (np.sqrt(np.pi) * w)
    return xr.Dataset(
        {"floor_szz": ("x", szz), "peak": ((), float(szz.min())), "width": ((), float(w))},
        coords={"x": x},
        attrs={"solver": "toy", "mesh_size": 0.0, "element_order": 0},
    )
