"""Exports people can open: FE fields (VTU/XDMF) and networks (VTU, CSV, netCDF), each read
back by an independent reader (meshio, pandas, xarray) with the values of the solution."""

import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pandas as pd
import pytest
import xarray as xr

import micro
from continuum import Floor, Material, PointForce, Slab, series, solve
from continuum import export as cexport
from micro import export as mexport


@pytest.fixture(scope="module")
def fe():
    # a substrate floor: two regions, both exported
    slab = Slab(width=4.0, height=1.0, material=Material.lattice(1.0, 1.0),
                floor=Floor.substrate(Material.isotropic(2.0, 0.3), 0.5))
    return solve(slab, PointForce(1.0, 60.0), order=2, h_min=0.05, h_max=0.25)


@pytest.mark.parametrize("suffix", [".vtu", ".xdmf"])
def test_fe_fields_read_back_by_meshio(fe, tmp_path, suffix):
    path = cexport.write_vtk(fe, tmp_path / f"fields{suffix}")
    m = meshio.read(path)
    assert [c.type for c in m.cells] == ["triangle6"]
    tri = m.cells[0].data
    pts = m.points[:, :2]
    # every node is a P2 node: vertices + edge midpoints, each midpoint halfway along its edge
    np.testing.assert_allclose(pts[tri[:, 3]], 0.5 * (pts[tri[:, 0]] + pts[tri[:, 1]]), atol=1e-14)
    np.testing.assert_allclose(pts[tri[:, 4]], 0.5 * (pts[tri[:, 1]] + pts[tri[:, 2]]), atol=1e-14)
    np.testing.assert_allclose(pts[tri[:, 5]], 0.5 * (pts[tri[:, 2]] + pts[tri[:, 0]]), atol=1e-14)
    assert len(tri) == fe.info["n_elements"] and 2 * len(pts) == fe.info["n_dofs"]
    # displacement: the FE field interpolated at the nodes (away from the boundary, where
    # the interpolation does not nudge the point inside)
    inner = (np.abs(pts[:, 0]) < 1.9) & (pts[:, 1] > -0.45) & (pts[:, 1] < 0.95)
    u = fe.displacement(pts[inner])
    np.testing.assert_allclose(m.point_data["displacement"][inner, :2], u, rtol=0, atol=1e-12 * np.abs(u).max())
    assert np.all(m.point_data["displacement"][:, 2] == 0)
    # cell stress: the FE stress at each centroid
    centre = pts[tri[:, :3]].mean(axis=1)
    s = fe.stress(centre)
    np.testing.assert_allclose(m.cell_data["stress"][0], s, rtol=0, atol=1e-10 * np.abs(s).max())
    # the regions: the substrate below z = 0
    region = m.cell_data["region"][0]
    assert set(np.unique(region)) == {0, 1}
    np.testing.assert_array_equal(region == 1, centre[:, 1] < 0)
    # the node stress is the mean of the element values there: at a vertex of a single
    # triangle (a slab corner) it is that triangle's value, linear in the element
    sp = m.point_data["stress"]
    count = np.bincount(tri.ravel(), minlength=len(pts))
    lone = np.flatnonzero(count == 1)
    assert len(lone)
    cell = np.array([np.flatnonzero((tri == k).any(axis=1))[0] for k in lone])
    q = pts[lone] + 1e-9 * (centre[cell] - pts[lone])  # just inside that triangle
    np.testing.assert_allclose(sp[lone], fe.stress(q), rtol=1e-6, atol=1e-8 * np.abs(s).max())


def test_fe_export_refusals(fe, tmp_path):
    with pytest.raises(ValueError, match="path must end in one of .vtu, .xdmf"):
        cexport.write_vtk(fe, tmp_path / "x.vtk")
    with pytest.raises(ValueError, match="sol must be a finite-element ContinuumSolution"):
        cexport.write_vtk(series, tmp_path / "x.vtu")


def test_fe_p1_and_p3_export_on_the_vertex_mesh(tmp_path):
    slab = Slab(width=4.0, height=1.0, material=Material.lattice(1.0, 1.0))
    sol = solve(slab, PointForce(1.0, 90.0), order=3, h_min=0.05, h_max=0.4)
    m = meshio.read(cexport.write_vtk(sol, tmp_path / "p3.vtu"))
    assert [c.type for c in m.cells] == ["triangle"] and len(m.points) == len(sol.mesh.points)
    pts = m.points[:, :2]
    inner = (np.abs(pts[:, 0]) < 1.9) & (pts[:, 1] > 0.05) & (pts[:, 1] < 0.95)
    u = sol.displacement(pts[inner])
    np.testing.assert_allclose(m.point_data["displacement"][inner, :2], u, atol=1e-12 * np.abs(u).max())


# ----------------------------------------------------------------------------- networks
@pytest.fixture(scope="module")
def net_sol():
    net = micro.triangular_lattice(9, 6)
    return micro.solve(net, force=20.0, angle=60.0, one_sided=True, gravity=1.0)


@pytest.fixture(scope="module")
def pk_sol():
    pk = micro.hexagonal_packing(9, 5, seed=1)
    return micro.solve(pk, force=2.0, angle=60.0, gravity=1.0)


def test_network_vtu_read_back_by_meshio(net_sol, tmp_path):
    m = meshio.read(mexport.write_vtk(net_sol, tmp_path / "net.vtu"))
    net = net_sol.network
    np.testing.assert_array_equal(m.points[:, :2], net.positions)
    np.testing.assert_array_equal(m.point_data["radius"], net.radius)
    np.testing.assert_array_equal(m.point_data["displacement"][:, :2], net_sol.displacements)
    np.testing.assert_array_equal(m.cells[0].data, net.bonds)
    np.testing.assert_array_equal(m.cell_data["normal_force"][0], net_sol.bond_forces)
    np.testing.assert_array_equal(m.cell_data["state"][0] == 0, net_sol.open_bonds)
    assert net_sol.open_bonds.any()  # one-sided under an oblique force: some bonds open


def _vtp_piece(path):
    root = ET.parse(path).getroot()
    assert root.get("type") == "PolyData"
    return root.find("PolyData/Piece")


def _vtp_array(piece, path, name=None):
    for a in piece.findall(path + "/DataArray"):
        if name is None or a.get("Name") == name:
            kind = int if a.get("type") == "Int32" else float
            v = np.array([kind(t) for t in a.text.split()])
            n = int(a.get("NumberOfComponents", 1))
            return v.reshape(-1, n) if n > 1 else v
    raise KeyError(name)


def test_network_polydata_parsed_back(pk_sol, tmp_path):
    # VTK XML PolyData (meshio reads no PolyData): parsed with the standard library's XML
    piece = _vtp_piece(mexport.write_vtk(pk_sol, tmp_path / "pk.vtp"))

    def array(path, name=None):
        return _vtp_array(piece, path, name)

    ref = mexport.to_meshio(pk_sol)
    assert int(piece.get("NumberOfLines")) == pk_sol.contacts.n_contacts
    np.testing.assert_array_equal(array("Points"), ref.points)
    np.testing.assert_array_equal(array("Lines", "connectivity").reshape(-1, 2), ref.cells[0].data)
    np.testing.assert_array_equal(array("Lines", "offsets"), 2 * np.arange(1, pk_sol.contacts.n_contacts + 1))
    np.testing.assert_array_equal(array("CellData", "normal_force"), pk_sol.contact_normal_forces)
    np.testing.assert_array_equal(array("CellData", "tangential_force"), pk_sol.contact_tangential_forces)
    np.testing.assert_array_equal(array("CellData", "state"), pk_sol.state)
    np.testing.assert_array_equal(array("PointData", "radius")[:pk_sol.network.n_particles], pk_sol.network.radius)


def test_packing_vtu_has_wall_contacts_and_slip_states(pk_sol, tmp_path):
    m = meshio.read(mexport.write_vtk(pk_sol, tmp_path / "pk.vtu"))
    ct = pk_sol.contacts
    N = pk_sol.network.n_particles
    assert len(m.cells[0].data) == ct.n_contacts
    np.testing.assert_array_equal(m.cell_data["normal_force"][0], pk_sol.contact_normal_forces)
    np.testing.assert_array_equal(m.cell_data["tangential_force"][0], pk_sol.contact_tangential_forces)
    np.testing.assert_array_equal(m.cell_data["state"][0], pk_sol.state)
    # a wall contact is a line from the centre to its contact point on the wall
    w = np.flatnonzero(ct.wall)
    ends = m.cells[0].data[w, 1]
    assert np.all(ends >= N) and np.all(m.point_data["particle"][ends] == -1)
    np.testing.assert_allclose(m.points[ends, :2], ct.points(pk_sol.network.positions)[w], atol=1e-15)
    floor = ct.side[w] == 0
    np.testing.assert_allclose(m.points[ends[floor], 1], pk_sol.network.floor_z, atol=1e-12)


def test_network_tables_to_csv_balance_every_particle(net_sol, tmp_path):
    pp, cp = mexport.write_csv(net_sol, tmp_path / "net")
    parts, conts = pd.read_csv(pp), pd.read_csv(cp)
    assert len(parts) == net_sol.network.n_particles and len(conts) == net_sol.network.n_bonds
    assert parts["particle"].dtype.kind == "i" and conts["state"].dtype.kind == "i"
    # from the CSV alone: contact forces + loads + boundary forces balance on every particle
    n = conts[["nx", "nz"]].to_numpy()
    f_on_j = -conts["normal_force"].to_numpy()[:, None] * n  # tension pulls j back towards i
    net = np.zeros((len(parts), 2))
    np.add.at(net, conts["j"].to_numpy(), f_on_j)
    np.add.at(net, conts["i"].to_numpy(), -f_on_j)
    net += parts[["fx_load", "fz_load"]].to_numpy() + parts[["fx_boundary", "fz_boundary"]].to_numpy()
    assert np.abs(net).max() < 1e-10
    np.testing.assert_array_equal(conts["normal_force"], net_sol.bond_forces)  # %.17g: exact


def test_packing_tables_to_netcdf(pk_sol, tmp_path):
    path = mexport.write_netcdf(pk_sol, tmp_path / "pk.nc")
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    bare = [str(v) for v in ds.variables if not {"units", "long_name"} <= set(ds[v].attrs)]
    assert not bare
    assert dict(ds.sizes) == {"particle": pk_sol.network.n_particles, "contact": pk_sol.contacts.n_contacts}
    for v in ("i", "j", "wall", "state", "rattler"):
        assert ds[v].dtype == np.int32
    np.testing.assert_array_equal(ds.rotation.values, pk_sol.rotations)
    np.testing.assert_array_equal(ds.tangential_force.values, pk_sol.contact_tangential_forces)
    assert set(np.unique(ds.state.values)) <= {0, 1, 2} and ds.state.attrs["flag_meanings"]
    # the force of the floor and walls on the particles (f_n n - f_t t, t = (-nz, nx): its z
    # part f_n nz - f_t nx) carries the weight and the vertical load: a balance law
    w = ds.wall.values >= 0
    fz_on = ds.normal_force.values[w] * ds.nz.values[w] - ds.tangential_force.values[w] * ds.nx.values[w]
    total_load = ds.fz_load.values.sum()
    assert abs(fz_on.sum() + total_load) < 1e-8 * abs(total_load)


def test_network_export_refusal(tmp_path):
    with pytest.raises(ValueError, match="sol must be a micro.solve result"):
        mexport.tables(None)
    net = micro.triangular_lattice(5, 3)
    with pytest.raises(ValueError, match="path must end in .vtp or .vtu"):
        mexport.write_vtk(micro.solve(net), tmp_path / "n.vtk")


# ----------------------------------------------------------------------------- slab run --format
BOTH = """
[scene]
name = "tiny-both"
models = ["continuum", "micro"]
outputs = ["floor_profile", "bulk_fields"]
[micro]
rows = 4
[continuum]
method = "fe"
order = 2
resolution = 0.5
"""


def test_slab_run_format_vtk_csv(tmp_path, capsys):
    from slab import cli

    p = tmp_path / "s.toml"
    p.write_text(BOTH)
    o = tmp_path / "o"
    code = cli.main(["run", str(p), "--out", str(o), "--quiet", "--format", "vtk,csv"])
    assert code == 0, capsys.readouterr().err
    with xr.open_dataset(o / "result.nc") as res:
        res = res.load()
    # the one NaN of the continuum stress is the load point, and the file says so
    cs = res.continuum_stress
    nan = np.argwhere(np.isnan(cs.values).any(axis=2))
    assert len(nan) == 1
    gz, gx = nan[0]
    assert res.gx.values[gx] == 0.0 and res.gz.values[gz] == res.gz.values.max()
    assert "NaN at the load point" in cs.attrs["comment"]
    assert "comment" not in res.micro_stress.attrs
    fe = meshio.read(o / "continuum.vtu")
    assert fe.cells[0].type == "triangle6" and len(fe.cells[0].data) == res.attrs["n_elements"]
    assert 2 * len(fe.points) == res.attrs["n_dofs"]
    net = _vtp_piece(o / "network.vtp")
    parts = pd.read_csv(o / "network_particles.csv")
    conts = pd.read_csv(o / "network_contacts.csv")
    assert int(net.get("NumberOfPoints")) == len(parts) == int(res.n_particles)
    assert len(conts) == int(res.n_bonds)
    np.testing.assert_array_equal(_vtp_array(net, "CellData", "normal_force"), conts["normal_force"])
    # the same floor forces as result.nc: the boundary's z-force on the bottom row, minus
    bottom = np.isclose(parts["z"], parts["z"].min())
    np.testing.assert_allclose(np.sort(-parts["fz_boundary"][bottom].to_numpy()), np.sort(res.micro_floor_fz.values),
                               atol=1e-13)
    with xr.open_dataset(o / "network.nc") as nc:
        np.testing.assert_array_equal(nc.normal_force.values, conts["normal_force"].to_numpy())
    with pytest.raises(SystemExit):
        cli.main(["run", str(p), "--out", str(o), "--format", "vtk,png"])
    assert "must be a comma-separated list of nc, vtk, csv" in capsys.readouterr().err
