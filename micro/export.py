"""A solved network or packing with its forces, as files other tools open: two tables
(pandas / CSV), one netCDF dataset (xarray), one VTK file (ParaView: PolyData, or an unstructured grid
through meshio).

Two tables, one row per particle and one per contact:

- **particles**: ``particle``, ``x``, ``z`` (reference centre), ``radius``, ``ux``, ``uz``
  (displacement), ``rotation`` (radians, counter-clockwise; 0 for a spring network),
  ``fx_load``, ``fz_load`` (applied loads: point force, gravity), ``fx_boundary``,
  ``fz_boundary`` (force of the floor and walls on the particle; of a spring network only,
  a packing's wall contacts are rows of the contact table), ``rattler`` (1 when taken out
  of the solve).
- **contacts**: ``contact``, ``i``, ``j`` (particles; ``j = -1`` for a wall contact of a
  packing), ``wall`` (-1 between particles, else 0 floor, 1 left, 2 right, 3 top),
  ``x``, ``z`` (contact point), ``nx``, ``nz`` (unit normal from ``i`` to ``j`` or to the
  wall), ``normal_force`` (tension positive), ``tangential_force`` (on ``j`` along
  ``t = (-n_z, n_x)``; 0 for central springs), ``state`` (0 open, 1 closed and sticking,
  2 slipping: :data:`micro.coulomb.OPEN`, ``STICK``, ``SLIP``; a closed spring of a network
  is 1).

Units: lengths in particle diameters ``d`` (the mean diameter of a packing), forces in the
unit of the load (a packing's: mean particle weights).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .coulomb import OPEN, SLIP, STICK
from .friction import PackingSolution
from .statics import MicroSolution

#: ``column: (units, long_name)`` of the particle table.
PARTICLE_COLUMNS = {
    "particle": ("1", "particle index"),
    "x": ("d", "horizontal position of the particle centre (reference state)"),
    "z": ("d", "height of the particle centre above the floor (reference state)"),
    "radius": ("d", "particle radius"),
    "ux": ("d", "horizontal displacement"),
    "uz": ("d", "vertical displacement"),
    "rotation": ("radian", "rotation, counter-clockwise in (x, z) (0 without rotational freedom)"),
    "fx_load": ("F", "horizontal applied load (point force and gravity)"),
    "fz_load": ("F", "vertical applied load (point force and gravity; negative pushes down)"),
    "fx_boundary": ("F", "horizontal force of the floor and walls on the particle (spring networks)"),
    "fz_boundary": ("F", "vertical force of the floor and walls on the particle (spring networks)"),
    "rattler": ("1", "1 when the particle was taken out of the solve (a rattler), else 0"),
}
#: ``column: (units, long_name)`` of the contact table.
CONTACT_COLUMNS = {
    "contact": ("1", "contact index (bonds first, then the wall contacts of a packing)"),
    "i": ("1", "first particle"),
    "j": ("1", "second particle (-1: a wall)"),
    "wall": ("1", "-1 between two particles, else the wall: 0 floor, 1 left, 2 right, 3 top"),
    "x": ("d", "horizontal position of the contact point"),
    "z": ("d", "height of the contact point"),
    "nx": ("1", "x of the unit normal from particle i to particle j (or to the wall)"),
    "nz": ("1", "z of the unit normal from particle i to particle j (or to the wall)"),
    "normal_force": ("F", "normal contact force, tension positive"),
    "tangential_force": ("F", "tangential contact force on j along t = (-nz, nx) (0 for central springs)"),
    "state": ("1", "0 open, 1 closed (sticking), 2 slipping"),
}
INTEGER_COLUMNS = frozenset({"particle", "rattler", "contact", "i", "j", "wall", "state"})
UNITS_CONVENTION = ("d: particle diameter (mean diameter of a packing); F: the force unit of the load (mean "
                    "particle weights for a packing); 1: index, flag or ratio (d and F are not udunits symbols)")


def _check(sol):
    if not isinstance(sol, (MicroSolution, PackingSolution)):
        raise ValueError(f"sol must be a micro.solve result (MicroSolution or PackingSolution), got "
                         f"{type(sol).__name__}")


def columns(sol) -> tuple[dict, dict]:
    """The two tables as ``({column: (N,) array}, {column: (M,) array})`` (see the module
    docstring), in the orders of :data:`PARTICLE_COLUMNS` and :data:`CONTACT_COLUMNS`."""
    _check(sol)
    net = sol.network
    pos = np.asarray(net.positions, float)
    N = len(pos)
    rattler = np.zeros(N, dtype=np.int32)
    rattler[np.asarray(sol.rattlers, dtype=np.int64)] = 1
    u = np.asarray(sol.displacements, float)
    load = np.asarray(sol.external_forces, float)
    if isinstance(sol, PackingSolution):
        rot = np.asarray(sol.rotations, float)
        boundary = np.zeros((N, 2))  # in the contact table, as wall contacts
        ct = sol.contacts
        i, j, wall = ct.i, ct.j, ct.side.astype(np.int32)
        point, normal = ct.points(pos), ct.normal
        fn, ft = sol.contact_normal_forces, sol.contact_tangential_forces
        state = sol.state.astype(np.int32)
    else:
        rot = np.zeros(N)
        boundary = np.asarray(sol.reactions, float)
        b = np.asarray(net.bonds, dtype=np.int64).reshape(-1, 2)
        i, j = b[:, 0], b[:, 1]
        wall = np.full(len(b), -1, dtype=np.int32)
        d = pos[j] - pos[i]
        length = np.hypot(d[:, 0], d[:, 1])
        normal = d / length[:, None]
        r = np.asarray(net.radius, float)
        # the contact point splits the line of centres in the ratio of the radii
        point = pos[i] + normal * (length * r[i] / (r[i] + r[j]))[:, None]
        fn = np.asarray(sol.bond_forces, float)
        ft = np.zeros(len(b))
        state = np.where(np.asarray(sol.open_bonds, bool), OPEN, STICK).astype(np.int32)
    parts = {"particle": np.arange(N, dtype=np.int32), "x": pos[:, 0], "z": pos[:, 1],
             "radius": np.asarray(net.radius, float), "ux": u[:, 0], "uz": u[:, 1], "rotation": rot,
             "fx_load": load[:, 0], "fz_load": load[:, 1], "fx_boundary": boundary[:, 0],
             "fz_boundary": boundary[:, 1], "rattler": rattler}
    M = len(i)
    conts = {"contact": np.arange(M, dtype=np.int32), "i": np.asarray(i, np.int32), "j": np.asarray(j, np.int32),
             "wall": wall, "x": point[:, 0], "z": point[:, 1], "nx": normal[:, 0], "nz": normal[:, 1],
             "normal_force": np.asarray(fn, float), "tangential_force": np.asarray(ft, float), "state": state}
    return parts, conts


def tables(sol):
    """``(particles, contacts)`` as :class:`pandas.DataFrame` (see the module docstring)."""
    import pandas as pd  # loaded on use

    parts, conts = columns(sol)
    return pd.DataFrame(parts), pd.DataFrame(conts)


def write_csv(sol, stem) -> tuple[Path, Path]:
    """Write ``<stem>_particles.csv`` and ``<stem>_contacts.csv`` (one header line of
    column names; :func:`pandas.read_csv` reads them back)."""
    stem = Path(stem)
    parts, conts = tables(sol)
    paths = (stem.with_name(stem.name + "_particles.csv"), stem.with_name(stem.name + "_contacts.csv"))
    parts.to_csv(paths[0], index=False, float_format="%.17g")
    conts.to_csv(paths[1], index=False, float_format="%.17g")
    return paths


def to_dataset(sol):
    """The two tables as one :class:`xarray.Dataset` over the dimensions ``particle`` and
    ``contact``: every variable with CF-style ``units`` and ``long_name``, the indices,
    flags and states as 32-bit integers; the contact variables are named ``contact_x``,
    ``contact_z`` where a particle's would clash."""
    import xarray as xr  # loaded on use

    parts, conts = columns(sol)
    data = {}
    for name, v in parts.items():
        if name != "particle":
            data[name] = ("particle", v, _attrs(PARTICLE_COLUMNS[name]))
    for name, v in conts.items():
        if name != "contact":
            key = f"contact_{name}" if name in ("x", "z") else name
            data[key] = ("contact", v, _attrs(CONTACT_COLUMNS[name]))
    data["state"][2]["flag_values"] = np.array([OPEN, STICK, SLIP], dtype=np.int32)
    data["state"][2]["flag_meanings"] = "open closed_or_stick slip"
    coords = {"particle": ("particle", parts["particle"], _attrs(PARTICLE_COLUMNS["particle"])),
              "contact": ("contact", conts["contact"], _attrs(CONTACT_COLUMNS["contact"]))}
    kind = "packing" if isinstance(sol, PackingSolution) else "network"
    return xr.Dataset(data, coords=coords, attrs={"kind": kind, "load_particle": int(sol.load_particle),
                                                   "units_convention": UNITS_CONVENTION})


def _attrs(meta) -> dict:
    return {"units": meta[0], "long_name": meta[1]}


def write_netcdf(sol, path) -> Path:
    """:func:`to_dataset` written to ``path`` (netCDF3 through scipy, which every install
    has; :func:`xarray.open_dataset` reads it)."""
    path = Path(path)
    to_dataset(sol).to_netcdf(path, engine="scipy")
    return path


def to_meshio(sol):
    """The network as a :class:`meshio.Mesh` of ``line`` cells, one per contact.

    Points: the particle centres (reference state), then one point per wall contact (its
    contact point on the wall).  Point data: ``radius`` (0 on wall points), ``displacement``
    and ``load`` (3-vectors, z-component of VTK = 0), ``rattler``, ``particle`` (-1 on wall
    points).  Cell data (per contact): ``normal_force``, ``tangential_force``, ``state``,
    ``wall``, ``i``, ``j``.  In ParaView, a Glyph filter (sphere, scale by ``radius``) draws
    the particles and a Tube filter coloured by ``normal_force`` the force chains.
    """
    import meshio  # loaded on use

    parts, conts = columns(sol)
    N = len(parts["x"])
    walls = np.flatnonzero(conts["j"] < 0)
    xy = np.concatenate([np.column_stack([parts["x"], parts["z"]]),
                         np.column_stack([conts["x"][walls], conts["z"][walls]])])
    pts = np.column_stack([xy, np.zeros(len(xy))])
    ends = conts["j"].astype(np.int64)
    ends[walls] = N + np.arange(len(walls))
    lines = np.column_stack([conts["i"].astype(np.int64), ends])
    pad = np.zeros(len(walls))

    def vec(a, b):
        return np.column_stack([np.concatenate([a, pad]), np.concatenate([b, pad]), np.zeros(len(xy))])

    point_data = {"radius": np.concatenate([parts["radius"], pad]),
                  "displacement": vec(parts["ux"], parts["uz"]), "load": vec(parts["fx_load"], parts["fz_load"]),
                  "rattler": np.concatenate([parts["rattler"], pad.astype(np.int32)]),
                  "particle": np.concatenate([parts["particle"], np.full(len(walls), -1, np.int32)])}
    cell_data = {k: [conts[k]] for k in ("normal_force", "tangential_force", "state", "wall", "i", "j")}
    return meshio.Mesh(pts, [("line", lines)], point_data=point_data, cell_data=cell_data)


def write_vtk(sol, path) -> Path:
    """Write the network with its forces to ``path``: ``.vtp`` (VTK PolyData: the points
    and lines of :func:`to_meshio` with its fields, as text, values to 17 digits) or
    ``.vtu`` (the same as an unstructured grid, through meshio; ``meshio.read(path)`` reads
    it back).  Both open in ParaView."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".vtp", ".vtu"):
        raise ValueError(f"path must end in .vtp or .vtu, got {str(path)!r}")
    mesh = to_meshio(sol)
    if suffix == ".vtu":
        mesh.write(path, file_format="vtu")
    else:
        path.write_text(_polydata(mesh))
    return path


def _data_array(name, values) -> str:
    v = np.asarray(values)
    kind = "Int32" if v.dtype.kind in "iu" else "Float64"
    fmt = "%d" if kind == "Int32" else "%.17g"
    comps = f' NumberOfComponents="{v.shape[1]}"' if v.ndim == 2 else ""
    label = f' Name="{name}"' if name else ""
    text = " ".join(fmt % x for x in v.ravel())
    return f'<DataArray type="{kind}"{label}{comps} format="ascii">{text}</DataArray>\n'


def _polydata(mesh) -> str:
    """VTK XML PolyData text of a mesh of ``line`` cells (a format meshio does not write)."""
    lines = mesh.cells[0].data
    out = ['<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian">\n<PolyData>\n',
           f'<Piece NumberOfPoints="{len(mesh.points)}" NumberOfVerts="0" NumberOfLines="{len(lines)}" '
           'NumberOfStrips="0" NumberOfPolys="0">\n<PointData Scalars="radius">\n']
    out += [_data_array(k, v) for k, v in mesh.point_data.items()]
    out.append('</PointData>\n<CellData Scalars="normal_force">\n')
    out += [_data_array(k, v[0]) for k, v in mesh.cell_data.items()]
    out.append("</CellData>\n<Points>\n" + _data_array("", mesh.points) + "</Points>\n<Lines>\n")
    out.append(_data_array("connectivity", lines.ravel().astype(np.int32)))
    out.append(_data_array("offsets", (2 * np.arange(1, len(lines) + 1)).astype(np.int32)))
    out.append("</Lines>\n</Piece>\n</PolyData>\n</VTKFile>\n")
    return "".join(out)
