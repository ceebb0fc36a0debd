"""The scene of a one-sided lattice under gravity that the scene tests build on (not a test module)."""

import math

ROW = math.sqrt(3.0) / 2


def one_sided_scene(rows, resolution, name, cont=None, models=("continuum", "micro"), one_sided=True, **load):
    """A one-sided lattice of ``rows`` rows under gravity at the paper's ``g h^2 / F``, its
    continuum at ``resolution`` with the ``[continuum]`` keys ``cont``; ``load``: more ``[load]`` keys."""
    h = (rows - 1) * ROW
    d = {"scene": {"name": name, "models": list(models), "outputs": ["floor_profile"]},
         "material": {"kind": "lattice", "K1": 1.0, "K2": 1.0},
         "load": {"magnitude": 1.0, "gravity": 4.88 / h ** 2, **load},
         "micro": {"rows": rows, "one_sided": one_sided}}
    if "continuum" in models:
        d["continuum"] = {"resolution": resolution, **(cont or {})}
    return d
