"""What the variables of the toolkit's netCDF files mean: CF-style ``units`` and
``long_name``, which are integers, and names usable as attributes.

Units are written in the toolkit's own units: ``d`` is the length unit of the scene (the
particle diameter for a network, ``d = 1``), ``F`` the force unit of ``load.magnitude``;
a two-dimensional stress (and a floor force per unit length) is ``F d-1``; ``1`` marks a
count or a ratio, ``s`` wall-clock seconds.  (``d`` and ``F`` are not udunits symbols,
which the ``units_convention`` attribute of every file says.)
"""

from __future__ import annotations

import re

import numpy as np

from compare.measures import DESCRIPTIONS

UNITS_CONVENTION = ("d: the scene's length unit (the particle diameter, d = 1, for a network); F: the force "
                    "unit of load.magnitude; F d-1: force per unit length (2D stress); 1: count or ratio; "
                    "s: seconds (d and F are not udunits symbols)")

#: ``name: (units, long_name)`` of every variable the toolkit writes.
VARIABLES = {
    # coordinates
    "x_floor": ("d", "horizontal position on the floor, from the loaded point"),
    "x_contact": ("d", "horizontal position of a floor contact, from the loaded particle"),
    "x": ("d", "horizontal position of a floor contact, from the loaded particle"),
    "x_cg": ("d", "horizontal position of the coarse-grained floor profile, from the loaded point"),
    "gx": ("d", "horizontal position of the bulk-field grid"),
    "gz": ("d", "height of the bulk-field grid above the continuum floor (a network's bottom-row centres)"),
    "component": ("1", "stress component (sxx, szz, sxz; tension positive)"),
    "force_bin": ("1", "bond force magnitude over its mean, |f|/<|f|> (bin centre)"),
    "bond": ("1", "bond index"),
    "point": ("1", "study point id (sha256 of its swept values)"),
    # micro
    "micro_floor_fz": ("F", "vertical force on the floor at each contact (negative presses the floor)"),
    "floor_force_micro": ("F", "total vertical force of the network on the floor"),
    "micro_floor_szz": ("F d-1", "coarse-grained micro floor stress sigma_zz(x, 0)"),
    "floor_peak_micro": ("F d-1", "peak of -sigma_zz(x, 0) of the coarse-grained micro floor profile"),
    "rest_lateral_ratio": ("1", "lateral ratio int sxx / int szz of the resting state over the slab's centre "
                                "(compare.measures.lateral_ratio; a load-response comparison)"),
    "continuum_lateral_ratio": ("1", "lateral ratio C12/C22 of the continuum's weight state (uniaxial strain)"),
    "micro_stress": ("F d-1", "coarse-grained micro stress on the bulk grid (sxx, szz, sxz)"),
    "micro_residual": ("1", "relative force residual of the micro solve"),
    "micro_load_dropped": ("1", "1 when load acted on particles taken out of the network (DroppedLoadWarning)"),
    "micro_dropped_load": ("F", "total magnitude of the load dropped on particles taken out of the network"),
    "n_warnings": ("1", "number of model warnings of the run (attribute model_warnings lists them)"),
    "accuracy_not_met": ("1", "1 when a requested accuracy was not reached (an AccuracyWarning), else 0"),
    "n_particles": ("1", "number of particles"),
    "n_bonds": ("1", "number of bonds"),
    "n_open_bonds": ("1", "number of open (tension-free) bonds"),
    "load_width_micro": ("d", ("width of the top surface the network's point force is spread over (its top-row "
                               "particles take their cells' parts; 0: the loaded particle alone)")),
    "load_width_continuum": ("d", ("width of the one-sided continuum's load (the traction F / width over the top "
                                   "surface)")),
    "force_hist": ("1", "probability density of |f|/<|f|> over the bonds"),
    "force_mean": ("F", "mean bond force magnitude <|f|>"),
    "bond_x0": ("d", "x of a bond's first particle"),
    "bond_z0": ("d", "z of a bond's first particle"),
    "bond_x1": ("d", "x of a bond's second particle"),
    "bond_z1": ("d", "z of a bond's second particle"),
    "bond_force": ("F", "bond force (tension positive)"),
    "bond_open": ("1", "1 when the bond is open (a one-sided spring that would be in tension), else 0"),
    # packings
    "bond_tangential": ("F", "tangential contact force (on the bond's second particle, along n rotated +90 deg)"),
    "bond_radius0": ("d", "radius of a bond's first particle (its contact point lies that far along the bond)"),
    "particle": ("1", "particle index"),
    "particle_x": ("d", "x of a particle centre"),
    "particle_z": ("d", "z of a particle centre"),
    "particle_radius": ("d", "particle radius"),
    "particle_rotation": ("rad", "rotation of a particle from its resting state (counter-clockwise)"),
    "n_sticking": ("1", "number of sticking contacts"),
    "n_slipping": ("1", "number of slipping contacts (on their Coulomb limit)"),
    "max_rotation": ("rad", "largest particle rotation |theta|"),
    "max_rotation_x": ("d", "x of the most rotated particle, from the loaded particle"),
    "max_rotation_depth": ("d", "depth of the most rotated particle below the loaded particle"),
    "max_rotation_far": ("rad", "largest |theta| farther than 1.5 d from the loaded particle"),
    "micro_stress_szx": ("F d-1", "coarse-grained micro stress szx (z-force through vertical lines; a "
                                  "frictional packing's stress is not symmetric: micro_stress sxz is the "
                                  "x-force through horizontal lines)"),
    # strong forces (compare.force_chains)
    "cut": ("1", "horizontal cut index"),
    "cut_z": ("d", "height of a horizontal cut"),
    "cut_depth": ("d", "depth of a horizontal cut below the top-layer centres"),
    "strong_fraction": ("1", "fraction of the vertical load above the cut carried by contacts with |F| > mean"),
    "total_fraction": ("1", "fraction of the vertical load above the cut carried by all crossing contacts"),
    "wall_fraction": ("1", "fraction of the vertical load above the cut carried by the side walls"),
    "n_strong": ("1", "contacts crossing the cut with |F| above the mean"),
    "n_crossing": ("1", "contacts crossing the cut"),
    "strong_fraction_mean": ("1", "strong-force load fraction averaged over the cuts (the topmost left out)"),
    "direction": ("degree", "direction of the line of centres from the horizontal (bin centre)"),
    "direction_strong": ("1", "|F|-weighted share of the strong contacts per direction bin"),
    "direction_all": ("1", "|F|-weighted share of all force-carrying contacts per direction bin"),
    "strong_share_lattice": ("1", "share of the strong |F| within 5 deg of 0, +-60 deg"),
    "strong_share_30": ("1", "share of the strong |F| within 5 deg of +-30, 90 deg"),
    "direction_force_strong": ("1", "|F|-weighted share of the strong contacts per bin of the direction of the "
                                    "contact force itself (normal + tangential)"),
    "strong_force_share_lattice": ("1", "share of the strong |F| whose force direction is within 5 deg of 0, +-60 deg"),
    "strong_force_share_30": ("1", "share of the strong |F| whose force direction is within 5 deg of +-30, 90 deg"),
    # continuum
    "continuum_floor_szz": ("F d-1", "continuum floor stress sigma_zz(x, 0)"),
    "continuum_floor_szz_at_contacts": ("F d-1", "continuum floor stress sigma_zz(x, 0) at the floor contacts"),
    "floor_force_continuum": ("F", "total vertical force of the continuum slab on the floor"),
    "floor_peak_continuum": ("F d-1", "peak of -sigma_zz(x, 0) of the continuum floor profile"),
    "continuum_stress": ("F d-1", "continuum stress on the bulk grid (sxx, szz, sxz)"),
    "continuum_error_estimate": ("1", "estimated maximum error of the continuum floor stress over its peak"),
    # comparisons
    **{name: ("1", text) for name, text in DESCRIPTIONS.items()},  # compare.measures: one definition each
    "profile_share": ("d", "floor length each contact stands for"),
    "profile_micro": ("F d-1", "micro floor force per unit length at each contact"),
    "profile_continuum": ("F d-1", "continuum floor stress sigma_zz at each contact"),
    "profile_micro_cg": ("F d-1", "coarse-grained micro floor stress sigma_zz(x, 0)"),
    "profile_continuum_cg": ("F d-1", "continuum floor stress coarse-grained with the same kernel"),
    # sizes
    "rows": ("1", "rows of particles"),
    "columns": ("1", "columns of particles"),
    "h": ("d", "slab height"),
    "L": ("d", "slab width"),
    "element_order": ("1", "finite-element order (0: no finite elements)"),
    "mesh_size": ("d", "smallest mesh element size (0: no mesh)"),
    "solver": ("1", "how the point was solved"),
    "warnings": ("1", "model warnings of the point, 'Category: message' each, joined by ' | '"),
    "timing_wall_s": ("s", "wall-clock time of the point"),
    "timing_cpu_s": ("s", "CPU time of the process that computed the point"),
}
#: What a NaN means in the variables that may hold one (each NaN is "not available"); a
#: variable holding NaN gets this as its ``comment`` attribute when it is written.
NOT_AVAILABLE = {
    "continuum_stress": "NaN at the load point (0, h), where the continuum stress is singular (~1/r): "
                        "not available there",
    "micro_stress": "NaN where the grid point lies outside the network (not available)",
    **{name: "NaN: not available (the continuum reference vanishes on the points compared, or no point is "
             "left to compare: the slab is smaller than the kernel's reach)" for name in DESCRIPTIONS},
}
NOT_AVAILABLE_DEFAULT = "NaN: not available (not computed for this point)"
#: Prefixes whose variables are timings.
TIMING_PREFIXES = ("time_", "t_")
#: Variables that hold counts or flags and are stored as integers.
INTEGERS = frozenset({"n_particles", "n_bonds", "n_open_bonds", "micro_load_dropped", "n_warnings",
                      "accuracy_not_met", "rows", "columns",
                      "n_sticking", "n_slipping", "n_strong", "n_crossing", "particle", "cut",
                      "element_order", "bond", "bond_open", "micro_rows", "micro_columns", "micro_seed"})

_NOT_NAME = re.compile(r"[^0-9A-Za-z_]")


def netcdf_name(key: str) -> str:
    """A variable name usable as an attribute (``ds.micro_rows``) for a scene key path
    (``"micro.rows"``) or any result name: every character other than letters, digits
    and ``_`` becomes ``_``, and a leading digit gets a ``v`` in front."""
    name = _NOT_NAME.sub("_", str(key))
    return f"v{name}" if not name or name[0].isdigit() else name


def describe(name: str, key: str | None = None) -> dict:
    """``{"units", "long_name"}`` of a variable; ``key`` is the scene key path it was
    made from (a swept parameter), named in the long_name and kept as ``key``."""
    if key is not None:
        return {"long_name": f"scene parameter {key}", "key": key, "units": _key_units(key)}
    if name in VARIABLES:
        units, long_name = VARIABLES[name]
        return {"units": units, "long_name": long_name}
    if name.startswith(TIMING_PREFIXES):
        what = name.split("_", 1)[1].replace("_", " ")
        return {"units": "s", "long_name": f"wall-clock time of the {what} step"}
    return {"long_name": name.replace("_", " ")}


#: Units of the scene keys that can be swept.
_KEY_UNITS = {"micro.rows": "1", "micro.columns": "1", "micro.aspect": "1", "micro.seed": "1",
              "micro.disorder": "d", "micro.cutoff": "d", "slab.width": "d", "slab.height": "d",
              "material.K1": "F d-1", "material.K2": "F d-1", "material.E": "F d-1", "material.nu": "1",
              "material.C11": "F d-1", "material.C22": "F d-1", "material.C12": "F d-1", "material.C66": "F d-1",
              "floor.kn": "F d-2", "floor.kt": "F d-2", "floor.depth": "d", "load.magnitude": "F",
              "load.angle": "degree", "load.gravity": "F d-2", "load.top_force": "F", "load.width": "d",
              "load.fraction": "1",
              "micro.polydispersity": "1", "micro.friction": "1", "micro.wall_friction": "1",
              "micro.kn": "F d-1", "micro.kt": "F d-1", "micro.pressure": "F d-1", "micro.increments": "1", "load.strain": "1", "compare.width": "d",
              "compare.floor_points": "1", "continuum.rtol": "1", "continuum.resolution": "1",
              "continuum.order": "1", "material.mu_c": "F d-1", "material.length": "d"}


def _key_units(key: str) -> str:
    if key.startswith("floor.material."):
        key = "material." + key.split(".", 2)[2]
    return _KEY_UNITS.get(key, "1")


def annotate(ds):
    """A copy of ``ds`` with ``units`` and ``long_name`` on every variable that lacks
    them, a ``comment`` saying what its NaNs mean on every variable that holds some
    (:data:`NOT_AVAILABLE`), count variables as integers, and the units convention in the
    attributes."""
    ds = ds.copy()
    for name in list(ds.variables):
        var = ds.variables[name]
        if str(name) in INTEGERS and var.dtype.kind == "f":
            vals = var.values
            if vals.size and np.all(np.isfinite(vals)) and np.all(vals == np.round(vals)) \
                    and np.all(np.abs(vals) < 2**31):
                ds[name] = var.astype("i4") if name not in ds.coords else var
        meta = describe(str(name))
        attrs = dict(ds.variables[name].attrs)
        for k, v in meta.items():
            attrs.setdefault(k, v)
        vals = ds.variables[name].values
        if vals.dtype.kind == "f" and np.isnan(vals).any():
            # a NaN is never a number: say what it stands for, in the file
            attrs.setdefault("comment", NOT_AVAILABLE.get(str(name), NOT_AVAILABLE_DEFAULT))
        ds[name].attrs = attrs
    ds.attrs.setdefault("units_convention", UNITS_CONVENTION)
    return ds
