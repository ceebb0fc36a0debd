"""The state a network is laid on its continuum in: ``"total"`` (weight included) or the load
``"response"`` (the loaded state less the resting state, :func:`micro.load_response`,
against the weightless continuum) -- the pipeline's ``Pairing.state``, its defaults
(packings: response, lattices: total), the scene key ``compare.state`` and its refusals."""

import dataclasses

import numpy as np
import pytest

import compare
import micro
from compare import measures as M
from compare import pipeline as P
from micro.packing import LEFT, RIGHT
from slab import scene
from slab.plan import make_plan
from slab.run import execute

HEX = """
[scene]
name = "hex"
models = ["continuum", "micro"]
outputs = ["floor_profile", "bulk_fields", "force_chains"]
[micro]
kind = "packing"
protocol = "hexagonal"
columns = 15
rows = 7
polydispersity = 0.008
friction = 0.94
wall_friction = 0.35
increments = 4
[load]
magnitude = 10.0
angle = 60.0
gravity = 1.0
[compare]
grid = [13, 7]
"""

LATTICE = """
[scene]
name = "lat"
models = ["continuum", "micro"]
outputs = ["floor_profile"]
[micro]
rows = 6
[load]
gravity = 0.2
"""


def lattice_pairing(state, gravity):
    return P.Pairing(micro=P.MicroPlan(rows=7, columns=15), continuum=P.ContinuumPlan("series"),
                     coarse_grain=P.CoarseGrainPlan(1.0), load=P.LoadPlan("point", 1.0, 60.0, gravity=gravity),
                     floor_points=101, measures=M.NAMES, state=state)


def test_a_stress_free_lattice_less_its_weight_state_is_its_weightless_response():
    """Linear springs: (F + weight) - weight = F alone, to round-off, on both sides; the
    comparison of the response is the weightless comparison."""
    resp = P.run(lattice_pairing("response", 0.3))
    bare = P.run(lattice_pairing("total", 0.0))
    assert resp.info["state"] == "response" and "rest state" in resp.info["built"]
    assert resp.slab.gravity == 0.0 and resp.rest.info["force"] == 0.0
    F = 1.0
    np.testing.assert_allclose(resp.compared.bond_forces, bare.sol.bond_forces, rtol=0, atol=1e-12 * F)
    x, fz = resp.compared.floor_forces()
    xb, fzb = bare.sol.floor_forces()
    np.testing.assert_array_equal(x, xb)
    np.testing.assert_allclose(fz, fzb, rtol=0, atol=1e-12 * F)
    # the bulk stress too (boundary contacts of both states): the CG field at any points
    pts = np.array([[0.3, 1.0], [-2.0, 3.0], [4.0, 0.2]])
    np.testing.assert_allclose(compare.coarse_grain(resp.compared, pts), compare.coarse_grain(bare.sol, pts),
                               rtol=0, atol=1e-12 * F)
    for m in M.NAMES:
        assert resp.measure(m) == pytest.approx(bare.measure(m), rel=1e-9)
    # while the total state of the weighted lattice is another comparison
    total = P.run(lattice_pairing(None, 0.3))
    assert total.info["state"] == "total" and total.rest is None and total.slab.gravity > 0
    assert abs(total.measure("err_bulk") - resp.measure("err_bulk")) > 1e-3


def squeezed(pk, force):
    """``pk`` with a self-stress added to its resting state: every long row (a row whose
    end disks touch both walls) pressed along itself by ``force`` (its horizontal contacts
    and its two wall contacts): balanced, torque free, and it raises ``sxx`` alone."""
    pos = pk.positions
    wp, ws = np.asarray(pk.wall_particles), np.asarray(pk.wall_side)
    b = np.asarray(pk.bonds)
    horizontal = np.abs(pos[b[:, 0], 1] - pos[b[:, 1], 1]) < 1e-9
    fn, wn = pk.normal_forces.copy(), pk.wall_normal_forces.copy()
    for z in np.unique(pos[wp[ws == LEFT], 1]):
        row = np.abs(pos[:, 1] - z) < 1e-9
        fn[horizontal & row[b[:, 0]] & row[b[:, 1]]] -= force
        wn[((ws == LEFT) | (ws == RIGHT)) & row[wp]] -= force
    return dataclasses.replace(pk, normal_forces=fn, wall_normal_forces=wn)


def test_the_response_of_a_packing_does_not_depend_on_its_rest_lateral_ratio():
    """Two resting states of one frictionless packing that differ by a lateral self-stress
    (the lateral ratio 0.77 against 1.15) and keep the same contact states under the load:
    the response (a linear network's) and its comparison are the same to round-off, the
    total comparison is not."""
    pk = micro.hexagonal_packing(21, 9, seed=3, friction=0.0, wall_friction=0.0, kt=0.0)
    a, b = squeezed(pk, 3.0), squeezed(pk, 6.0)
    for p in (a, b):
        assert micro.resting_state(p).info["residual"] < 1e-12
    out = {}
    for state in ("response", "total"):
        pr = P.Pairing(continuum=P.ContinuumPlan("series"), coarse_grain=P.CoarseGrainPlan(1.0),
                       load=P.LoadPlan("point", 2.0, 60.0, gravity=1.0), measures=M.NAMES, state=state)
        out[state] = [P.run(pr, network=p) for p in (a, b)]
    ra, rb = out["response"]
    np.testing.assert_array_equal(ra.sol.state, rb.sol.state)  # the same contacts open under the load
    lr = [r.info["lateral_ratio"]["rest"] for r in (ra, rb)]
    assert lr[1] - lr[0] > 0.3
    assert ra.info["lateral_ratio"]["continuum"] == pytest.approx(1 / 3, rel=1e-9)
    np.testing.assert_allclose(ra.compared.bond_forces, rb.compared.bond_forces, rtol=0, atol=1e-10 * 2.0)
    for m in M.NAMES:
        assert ra.measure(m) == pytest.approx(rb.measure(m), rel=1e-8)
    ta, tb = out["total"]
    assert abs(ta.measure("err_bulk") - tb.measure("err_bulk")) > 0.05


def test_the_response_of_a_frictional_packing_balances_the_force_alone():
    pk = micro.hexagonal_packing(15, 7, seed=2)
    F, angle = 10.0, 60.0
    loaded = micro.solve(pk, force=F, angle=angle, increments=4)
    rest = micro.solve(pk, force=0.0, increments=1)
    r = micro.load_response(loaded, rest)
    assert isinstance(r, micro.PackingResponse)
    fx, fz = F * np.cos(np.radians(angle)), -F * np.sin(np.radians(angle))
    ext = r.external_forces
    assert ext[r.load_particle] == pytest.approx([fx, fz], abs=1e-12 * F)
    assert np.abs(np.delete(ext, r.load_particle, axis=0)).max() < 1e-12 * F  # the weight is taken off
    assert np.abs(r.net_forces()).max() < 1e-10 * F and np.abs(r.net_torques()).max() < 1e-10 * F
    # the boundary carries the force: floor and walls together
    force = loaded.boundary_contacts()[2]
    f0 = rest.boundary_contacts()[2]
    assert (force.sum(axis=0) - f0.sum(axis=0)) == pytest.approx([-fx, -fz], abs=1e-9 * F)
    # the coarse-grained stress of the response is the difference of the two states'
    pts = np.array([[0.0, 3.0], [2.5, 1.5], [-4.0, 4.0]])
    np.testing.assert_allclose(compare.coarse_grain(r, pts, full=True),
                               compare.coarse_grain(loaded, pts, full=True)
                               - compare.coarse_grain(rest, pts, full=True), rtol=0, atol=1e-12 * F)
    np.testing.assert_allclose(r.rotations, loaded.rotations - rest.rotations, rtol=0, atol=0)


def test_load_response_refuses_two_different_networks():
    a = micro.solve(micro.slab_lattice(5, columns=11), force=1.0, gravity=0.1)
    b = micro.solve(micro.slab_lattice(6, columns=11), force=0.0, gravity=0.1)
    with pytest.raises(ValueError, match="rest"):
        micro.load_response(a, b)
    with pytest.raises(ValueError, match="loaded"):
        micro.load_response("a solution", b)
    pk = micro.hexagonal_packing(9, 5, seed=1)
    with pytest.raises(ValueError, match="rest"):
        micro.load_response(micro.solve(pk, force=1.0, increments=1), b)


def test_defaults_refusals_and_what_a_run_writes():
    # a packing is compared in its response, a lattice in its total state
    sc = scene.loads(HEX)
    assert sc.compare.state == "response" and sc.data["compare"]["state"] == "response"
    res = execute(make_plan(sc))
    ds, paired = res.dataset, res.paired
    assert ds.attrs["compare_state"] == "response" and paired.slab.gravity == 0.0
    assert "compared state" in make_plan(sc).built()
    # the floor written is the response's: the floor carries the force's share, not the weight
    fz = paired.compared.floor_forces()[1]
    np.testing.assert_allclose(ds["micro_floor_fz"].values, fz, rtol=0, atol=0)
    assert abs(float(ds["floor_force_micro"])) < 10.0
    assert float(ds["floor_force_micro"]) == pytest.approx(float(ds["floor_force_continuum"]), rel=0.2)
    assert 0.2 < float(ds["rest_lateral_ratio"]) < 0.6
    assert float(ds["continuum_lateral_ratio"]) == pytest.approx(1 / 3, rel=1e-9)
    # the bond forces drawn are the loaded state's own (all compressive)
    np.testing.assert_array_equal(ds["bond_force"].values, paired.sol.bond_forces)
    assert ds["bond_force"].values.max() <= 0.0
    tot = scene.loads(HEX.replace("[compare]", '[compare]\nstate = "total"'))
    assert tot.compare.state == "total" and tot.content_hash() != sc.content_hash()
    lat = scene.loads(LATTICE)
    assert lat.compare.state is None and "state" not in lat.data["compare"]
    # a lattice's explicit default leaves the content (and its hash) as without the key
    same = scene.loads(LATTICE.replace("gravity = 0.2", 'gravity = 0.2\n[compare]\nstate = "total"'))
    assert same.content_hash() == lat.content_hash()
    resp = scene.loads(LATTICE.replace("gravity = 0.2", 'gravity = 0.2\n[compare]\nstate = "response"'))
    assert resp.compare.state == "response" and make_plan(resp).pairing.state == "response"
    # refused, naming the key: nothing to compare, one-sided springs, a bad value
    for text, why in ((HEX.replace('models = ["continuum", "micro"]', 'models = ["micro"]')
                       .replace('outputs = ["floor_profile", "bulk_fields", "force_chains"]', 'outputs = ["force_chains"]')
                       .replace("[compare]", '[compare]\nstate = "response"'), "needs"),
                      (LATTICE.replace("[micro]", "[micro]\none_sided = true")
                       .replace("gravity = 0.2", 'gravity = 0.2\n[compare]\nstate = "response"'), "one-sided"),
                      (LATTICE + '[compare]\nstate = "weightless"\n', "not allowed")):
        with pytest.raises(scene.SceneError, match=why) as info:
            scene.loads(text)
        assert info.value.key == "compare.state"
    with pytest.raises(ValueError, match="state"):
        P.Pairing(micro=P.MicroPlan(rows=5, columns=11, one_sided=True), continuum=P.ContinuumPlan("fe"),
                  load=P.LoadPlan("point", 1.0, gravity=0.1), state="response")
    assert P.run(P.Pairing(load=P.LoadPlan("rest"), state="total"),
                 network=micro.hexagonal_packing(9, 5, seed=1)).info["state"] == "total"  # nothing compared
    with pytest.raises(ValueError, match="state"):
        P.Pairing(continuum=P.ContinuumPlan("series"), state="both")
