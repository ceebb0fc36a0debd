"""Scenes: one physical set-up, described as data in TOML.

A scene says what is being modelled (geometry, springs or material, floor, walls, load,
gravity), with which models (``continuum``, ``micro`` or both), which outputs are wanted
and how accurately.  It is read with :mod:`tomllib` and validated strictly against the
schema below: an unknown key (a typo: the closest valid key is suggested), a wrong type,
a value out of range or a missing required value raises :class:`SceneError` naming the
file, the key path and what is allowed.  A scene is data only: nothing in it is executed,
evaluated, imported or unpickled.

The package is split by concept; every name is importable from ``slab.scene``:

- :mod:`slab.scene.schema` -- the keys, their types, defaults and ranges (data);
- :mod:`slab.scene.validate` -- each section checked by itself against the schema;
- :mod:`slab.scene.rules` -- the physics rules: what keys of different sections must
  agree on (a network needs lattice springs, an output needs its model, ...);
- :mod:`slab.scene.specs` and :mod:`slab.scene.build` -- the frozen :class:`Scene`, its
  sections and the model objects they build;
- :mod:`slab.scene.files` -- reading (bounded: a file over 1 MiB, or ``/dev/zero``, is
  refused) and writing TOML, the bundled scenes.

Reference (every section is optional unless marked; defaults in brackets)::

    [scene]
    name = "isotropic-rigid"             # free text [file stem]
    description = "..."                  # free text [""]
    models  = ["continuum", "micro"]     # subset of continuum, micro            (required)
    outputs = ["floor_profile"]          # subset of floor_profile, bulk_fields,
                                         # force_chains, force_distribution, strong_forces,
                                         # overlay (required)

    [slab]                               # continuum geometry; only for continuum-only scenes
    width = 40.0                         # L > 0 (required without micro)
    height = 20.0                        # h > 0 (required without micro)
    walls = "roller"                     # roller | clamped | free ["roller"]

    [material]                           # kind = lattice | isotropic | orthotropic | cosserat ["lattice"]
    kind = "lattice"
    K1 = 1.0                             # lattice: horizontal springs >= 0 [1.0]
    K2 = 1.0                             # lattice: oblique springs > 0 [1.0]
    # isotropic: E > 0, nu in (-1, 0.5);  orthotropic: C11, C22, C12, C66
    # cosserat (continuum-only scenes; continuum.model follows): E, nu, the coupling modulus
    #   mu_c >= 0 and the characteristic length >= 0 (bending modulus B = 4 mu length**2)

    [floor]                              # kind = rigid | frictionless | winkler | substrate ["rigid"]
    kind = "winkler"
    kn = 10.0                            # winkler: normal stiffness > 0 (required)
    kt = 0.0                             # winkler: tangential stiffness >= 0 [0.0]
    scaled = false                       # winkler: kn, kt are kn h/C22, kt h/C66 (springs follow the slab) [false]
    depth = 5.0                          # substrate: layer depth > 0 (required)
    [floor.material]                     # substrate: same keys as [material], not lattice

    [load]
    kind = "point"                       # point: force at the top centre | compression: isotropic
                                         # compression of the network's boundary (micro only,
                                         # no floor; outputs force_chains, force_distribution,
                                         # bulk_fields) | rest: a packing at rest under its
                                         # own load (micro.resting_state: its weight, the lid
                                         # of a compressed packing; micro only, no other
                                         # load keys) ["point"]
    strain = 0.01                        # compression: strain in (0, 1) [0.01]
    magnitude = 1.0                      # > 0 [1.0]
    angle = 90.0                         # degrees from horizontal in (0, 180) [90.0]
    gravity = 0.0                        # weight per unit area, >= 0 [0.0]; on a lattice each
                                         # particle weighs gravity * sqrt(3)/2 and the equivalent
                                         # continuum slab carries the same total weight; on a
                                         # packing the weight per unit mass (1: its own weight)
    top_force = 0.0                      # a downward force on every top-layer particle, >= 0
                                         # [0.0]; micro only (scene.models = ["micro"]);
                                         # magnitude may then be 0
    width = 3.0                          # the point force spread uniformly over this many
                                         # diameters d of the top surface, alike on the network
                                         # (each top-row particle takes its cell's part) and on
                                         # the continuum (the traction F / width), 0 (the
                                         # loaded particle alone; the continuum's point force)
                                         # or in [1e-6 max(1, h), columns - 1]; a lattice
                                         # network, with a continuum one-sided springs [none:
                                         # the network's loaded particle, a one-sided
                                         # continuum's load over one d]
    fraction = 0.125                     # instead of width: the width fraction * h of this
                                         # slab, (0, 1]; in `slab crossover` of every size (the
                                         # same continuum problem at each size) [none]

    [micro]                              # the spring network (models include micro)
    kind = "lattice"                     # lattice | packing (disks in contact, below) ["lattice"]
    rows = 16                            # integer >= 2 (required with micro)
    columns = 33                         # integer >= 3 [from aspect]
    aspect = 2.0                         # L/h of the equivalent slab when columns is not given [2.0]
    disorder = 0.0                       # positional disorder amplitude (units of d) in [0, 0.5) [0.0]
    disorder_kind = "uniform"            # uniform | sign | gaussian | radial ["uniform"]
    cutoff = 1.02                        # bond cutoff distance in (0, 1.7] [none: lattice bonds]
    layout = "symmetric"                 # symmetric | staggered row layout ["symmetric"]
    seed = 0                             # integer >= 0 [0]
    one_sided = false                    # springs carry no tension [false]
    # kind = "packing" (rows, columns (required) and seed as above; the lattice keys are refused,
    # and so is [material]: the continuum moduli are the packing's own isotropic estimate; floor
    # rigid | frictionless, walls roller | free, a point force and/or load.top_force):
    protocol = "deposit"                 # deposit (poured under gravity, LAMMPS) | compress (jammed
                                         # in a box with a lid, no gravity, LAMMPS) | hexagonal
                                         # (disks on a triangular lattice at rest) ["deposit"];
                                         # the engine's packings are cached on disk by their
                                         # parameters ($SLAB_PACKING_CACHE, "off": no cache)
    polydispersity = 0.0                 # radii uniform in [Rmax (1 - p), Rmax], [0, 1) [0.0]
    size_distribution = "uniform"        # uniform | bidisperse ["uniform"]
    size_ratio = 1.4                     # bidisperse diameter ratio in [1, 10] [1.4]
    friction = 0.0                       # Coulomb coefficient between disks >= 0 [0.0]
    wall_friction = 0.0                  # ... with the floor and walls >= 0 [0.0]
    kn = 6000.0                          # normal stiffness, mean weights per mean diameter [6000]
    kt = 3000.0                          # tangential stiffness in [0, kn] [3000]
    pressure = 6.0                       # compress: the lid pressure [6.0]
    increments = 10                      # load steps of the frictional solve [10]
    solve_frictionless = false           # solve the same packing without friction [false]
    gaps = 0.0                           # near pairs closer than this (mean diameters, [0, 1])
                                         # join the solve as one-sided contacts with their
                                         # initial gap (micro.near_contacts) [0.0]
    on_instability = "refuse"            # a load the frictional solve refuses
                                         # (micro.PackingInstabilityError): refuse (the run
                                         # fails, a sweep reports the point as failed) | engine
                                         # (micro.rearrange: from the last accepted state LAMMPS
                                         # takes the load on to the full force; the rearranged
                                         # state is the solution, its report in the results)
                                         # ["refuse"]

    [continuum]
    method = "auto"                      # fe (finite elements) | series (semi-analytical) |
                                         # auto: series for roller walls, else fe ["auto"]
    order = "auto"                       # element order 1..4 | "auto" ["auto": least work for rtol]
    rtol = 0.01                          # accuracy target of the floor stress in [1e-7, 0.5]
                                         # [0.01 unless resolution is given]
    resolution = 1.0                     # mesh fineness > 0: fixed mesh without rtol,
                                         # starting mesh with it [none]
    solver = "auto"                      # auto | pardiso | splu | spsolve | amg ["auto"]
    model = "classical"                  # classical | cosserat: a frictional packing's
                                         # micropolar slab (micro.cosserat_moduli; fe) ["classical"]
    floor_rotation = "fixed"             # cosserat: phi = 0 on a rigid floor | free ["fixed"]
    moduli = "lattice"                   # a network's continuum: lattice (Cauchy-Born
                                         # Material.lattice(K1, K2); a packing's isotropic
                                         # estimate) | effective (the network's own
                                         # micro.effective_moduli: disordered, diluted
                                         # networks, packings; with cosserat: its relaxed
                                         # homogenisation, lattice: Voigt) ["lattice"]

    [compare]
    width = 1.0                          # coarse-graining width w > 0 [1.0]
    kernel = "gaussian"                  # gaussian | lucy | heaviside ["gaussian"]
    grid = [41, 21]                      # bulk-field grid points [nx, nz], each >= 2 [[41, 21]]
    floor_points = 201                   # points of the continuum floor profile >= 3 [201]
    state = "response"                   # the state laid on the continuum (both models, a point
                                         # load): total (weight included, the continuum carries
                                         # the network's weight) | response (the loaded state
                                         # less the resting state, micro.load_response, against
                                         # the weightless continuum; refused for one-sided
                                         # springs) [response for a packing, total for a lattice]

    [study]                              # used by `slab sweep` (the command line may add more)
    mode = "grid"                        # grid (all combinations) | zip (element-wise) ["grid"]
    seeds = 4                            # ensemble: each point for micro.seed = 0..3, or a list [none]
    [study.sweep]
    "micro.rows" = [8, 12, 16]           # any scene key path = list of values

    [crossover]                          # used by `slab crossover`
    rows = [4, 6, 8, 12, 16]             # system sizes (integers >= 2)
    threshold = 0.1                      # relative difference that counts as "continuum" (0, 1) [0.1]
"""

from .build import Scene, canonical_json, columns_for, diff, from_dict
from .files import bundled_scenes_dir, default_scene_path, dumps, load, loads
from .rules import check_sweep, normalise
from .schema import (DEFAULT_ASPECT, DEFAULT_RTOL, FLOOR_KINDS, LABEL_KEYS, MATERIAL_KINDS, MAX_SCENE_BYTES, MODELS,
                     OUTPUTS, ROW_SPACING, SCHEMA, STUDY_SECTIONS, F, SceneError)
from .specs import (CompareSpec, ContinuumSpec, CrossoverSpec, FloorSpec, LoadSpec, MaterialSpec, MicroSpec,
                    SlabSpec, StudySpec)
from .validate import set_path

__all__ = ["Scene", "SceneError", "load", "loads", "from_dict", "dumps", "normalise", "set_path", "check_sweep",
           "canonical_json", "diff", "columns_for", "bundled_scenes_dir", "default_scene_path", "SCHEMA", "F",
           "MODELS", "OUTPUTS", "MATERIAL_KINDS", "FLOOR_KINDS", "STUDY_SECTIONS", "LABEL_KEYS", "DEFAULT_ASPECT",
           "DEFAULT_RTOL", "ROW_SPACING", "MAX_SCENE_BYTES", "MaterialSpec", "FloorSpec", "SlabSpec", "LoadSpec",
           "MicroSpec", "ContinuumSpec", "CompareSpec", "StudySpec", "CrossoverSpec"]
