"""The continuum of one-sided springs (continuum.one_sided): the all-closed limit is linear
elasticity to round-off, the paper's case is double-peaked like the network, the Newton
iteration lowers the energy monotonically and balances the load."""

import math

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from continuum import Floor, Material, PointForce, Slab, accuracy, fem, one_sided, series, solve
from continuum.resolution import mesh_spec
from continuum.single import solve_once
from continuum.solution import ContinuumSolution
from meshes import slab_mesh

ROW = math.sqrt(3.0) / 2


@pytest.mark.parametrize("K1, K2", [(1.0, 1.0), (0.3, 2.0)])
def test_family_energy_is_the_lattice_stiffness_when_all_closed(K1, K2):
    m = Material.lattice(K1, K2, one_sided=True)
    n, c = m.families
    V = np.stack([n[:, 0] ** 2, n[:, 1] ** 2, n[:, 0] * n[:, 1]], axis=1)  # eps_f = V @ (exx, ezz, gxz)
    assert np.abs(V.T @ np.diag(c) @ V - Material.lattice(K1, K2).matrix).max() <= 1e-15 * m.C22
    assert np.array_equal(m.matrix, Material.lattice(K1, K2).matrix)


@pytest.mark.parametrize("K1, K2", [(1.0, 1.0), (0.5, 2.0)])
def test_equals_linear_elasticity_where_every_family_stays_compressed(K1, K2):
    # walls pushed in (horizontal pre-strain -1e-2) and gravity close every family; a small
    # oblique force keeps them closed at every quadrature point: the solution is the linear one.
    # (On the degree-2 rule: at the free top surface the oblique families carry nothing, so they
    # sit at zero strain there and any force opens them at some top vertex; the exactly
    # integrated energy sees that, the rule's interior points do not.  The exact integration's
    # own identity, every element closed at its vertices, is the next test.)
    sl = Slab(width=2.0, height=1.0, material=Material.lattice(K1, K2, one_sided=True),
              floor=Floor.frictionless(), gravity=1.0)
    lin_slab = Slab(width=2.0, height=1.0, material=Material.lattice(K1, K2), floor=Floor.frictionless(),
                    gravity=1.0)
    mesh = slab_mesh(mesh_spec(sl, 0.3, order=2))
    f = PointForce(1e-5, 80.0)
    fe, info, state = one_sided.assemble_and_solve(sl, f, mesh, order=2, confinement=1e-2, intorder=2)
    s = one_sided.OneSidedSolution(sl, f, mesh, fe, {"order": 2, "n_elements": mesh.n_elements,
                                                     "n_dofs": fe.n_u, **info}, state)
    lin = ContinuumSolution(lin_slab, f, mesh, fem.assemble_and_solve(lin_slab, f, mesh, order=2), {})
    zero_force = ContinuumSolution(lin_slab, f, mesh, fem.assemble_and_solve(lin_slab, PointForce(1e-300), mesh,
                                                                             order=2), {})
    assert all(v == 0.0 for v in s.info["open_fraction"].values())
    x = np.linspace(-1.0, 1.0, 41)
    response = np.abs(lin.floor_stress(x) - zero_force.floor_stress(x)).max()   # the point force's share
    assert np.abs(s.floor_stress(x) - lin.floor_stress(x)).max() <= 1e-7 * response
    # in the bulk: the linear stress plus the uniform confinement stress sxx = -eps0 (C11 - C12^2/C22)
    m = sl.material
    pts = np.random.default_rng(0).random((50, 2)) * [2.0, 1.0] - [1.0, 0.0]
    conf = np.array([-1e-2 * (m.C11 - m.C12**2 / m.C22), 0.0, 0.0])
    assert np.abs(s.stress(pts) - lin.stress(pts) - conf).max() <= 1e-10 * np.abs(conf).max()


@pytest.mark.parametrize("K1, K2", [(1.0, 1.0), (0.5, 2.0)])
def test_exact_integration_of_closed_elements_is_the_linear_stiffness(K1, K2):
    # P2 integrated exactly (intorder="exact"): an element compressed at its three vertices is
    # compressed all over, and its stiffness is the degree-2 rule's (the linear solve's,
    # tests/test_one_sided_fast.py) to round-off; its energy's gradient is the internal force
    # of its stresses, checked by central differences of the energy across open/closed cuts
    sl = Slab(width=2.0, height=1.0, material=Material.lattice(K1, K2, one_sided=True), gravity=1.0)
    mesh = slab_mesh(mesh_spec(sl, 0.3, order=2))
    fe, info, state = one_sided.assemble_and_solve(sl, PointForce(1.0), mesh, order=2, load_width=0.2,
                                                   intorder="exact")
    assert info["intorder"] == "exact"
    en = state["energy"]
    closed = -np.ones_like(state["eps"])
    K_exact = en.matrix(en.newton_weights(closed, 0.0, 0.0))
    K_rule = en.matrix(np.ones_like(closed))
    assert abs(K_exact - K_rule).max() <= 1e-13 * abs(K_rule).max()
    rng = np.random.default_rng(5)
    u = fe.x + 0.3 * np.abs(fe.x).max() * rng.standard_normal(fe.n_u)
    eps = en.strains(u)
    v = en._vertex(eps)
    assert ((v > 0).any(axis=-1) & (v <= 0).any(axis=-1)).mean() > 0.2  # many elements cut
    s_w, _ = en.stresses(eps)
    g = en.internal_force(s_w)
    for _ in range(3):
        d = rng.standard_normal(fe.n_u) * np.abs(fe.x).max()
        err = []
        for h in (1e-3, 1e-4):
            fd = (en.stresses(en.strains(u + h * d))[1] - en.stresses(en.strains(u - h * d))[1]) / (2 * h)
            err.append(abs(fd - g @ d) / abs(g @ d))
        # second order: the gradient is the energy's (a wrong one would leave a fixed error)
        assert err[1] <= 2e-2 * err[0] and err[1] <= 1e-5


@pytest.fixture(scope="module")
def paper():
    """The paper's case: 30 rows x 81 columns' slab, force 150 particle weights."""
    h = 29 * ROW
    sl = Slab(width=80.0, height=h, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0 / ROW)
    return sl, solve(sl, PointForce(150.0), order=2, resolution=0.25)


def test_paper_case_is_double_peaked_as_the_network(paper):
    sl, s = paper
    h = sl.height
    x = np.linspace(0.0, sl.width / 2, 401)
    response = -s.floor_stress(x) - sl.gravity * h          # the floor response to the point force
    peak = np.argmax(response)
    # measured on the 30 x 81 one-sided network: peaks at +-0.42 h, centre/peak 0.12
    assert 0.38 <= x[peak] / h <= 0.46
    assert response[0] < 0.15 * response[peak]
    # the harmonic lattice responds with a single central peak
    lin = series.floor_stress(Slab(width=sl.width, height=h, material=Material.lattice(1.0, 1.0)),
                              PointForce(150.0), x)
    assert np.argmax(-lin) == 0
    # horizontal family open in a wedge below the load, reaching the floor within |x| < 0.5 h
    assert s.is_open([[0.0, 0.5 * h]])[0] and s.is_open([[0.0, 0.05 * h]])[0]
    assert not s.is_open([[0.8 * h, 0.05 * h]])[0]
    p, a = s.open_region("horizontal")
    floor_band = p[:, 1] < 0.05 * h
    assert np.abs(p[floor_band, 0]).max() < 0.5 * h
    assert abs(a.sum() - s.info["open_area"]["horizontal"]) <= 1e-12 * a.sum()


def test_newton_energy_falls_monotonically_and_the_load_balances(paper):
    sl, s = paper
    E = np.array(s.info["newton"]["energy"])
    assert len(E) >= 3
    assert np.all(np.diff(E) <= 1e-13 * np.abs(E).max())
    assert s.info["newton"]["residual"][-1] <= 1e-10
    total = 150.0 + sl.gravity * sl.height * sl.width
    assert abs(s.floor_force + total) <= 1e-10 * total
    # no family carries tension: the stress is compressive along every family direction
    pts = np.random.default_rng(2).random((200, 2)) * [sl.width, sl.height] - [sl.width / 2, 0.0]
    st = s.stress(pts)
    n, _ = sl.material.families
    along = st[:, None, 0] * n[None, :, 0] ** 2 + st[:, None, 1] * n[None, :, 1] ** 2 + 2 * st[:, None, 2] * n[None, :, 0] * n[None, :, 1]
    open_ = s.family_strain(pts) > 0
    # a family's own stress is c min(eps, 0) <= 0; the total normal stress along an open family's
    # direction comes from the others
    assert np.all(along[~open_.any(axis=1)] <= 1e-12 * np.abs(st).max())


def test_open_regions_are_held_by_their_surroundings(paper):
    # the generalised Hessian of the final set (open families weightless) is positive definite
    _, s = paper
    K = s.tangent_stiffness(0.0)
    lam_min = spla.eigsh(K, k=1, sigma=0.0, which="LM", return_eigenvectors=False)[0]
    lam_max = spla.eigsh(K, k=1, which="LA", return_eigenvectors=False)[0]
    assert lam_min > 1e-9 * lam_max


def test_refusals():
    m = Material.lattice(1.0, 1.0, one_sided=True)
    with pytest.raises(ValueError, match="gravity must be > 0"):
        solve(Slab(width=2.0, height=1.0, material=m), PointForce(1.0))
    with pytest.raises(ValueError, match="walls must be 'roller' or 'clamped'"):
        solve(Slab(width=2.0, height=1.0, material=m, walls="free", gravity=1.0), PointForce(1.0))
    with pytest.raises(ValueError, match="series is linear"):
        series.floor_stress(Slab(width=2.0, height=1.0, material=m, gravity=1.0), PointForce(1.0), [0.0])
    with pytest.raises(ValueError, match="one_sided must be True or False"):
        Material.lattice(1.0, 1.0, one_sided="yes")
    with pytest.raises(ValueError, match="formulation='mixed'"):
        solve(Slab(width=2.0, height=1.0, material=m, gravity=1.0), PointForce(1.0), formulation="mixed")
    # the quadrature degree: scikit-fem's triangle rules stop at 19 (20 was passed on and failed inside it)
    sl = Slab(width=2.0, height=1.0, material=m, gravity=1.0)
    for bad in (one_sided.MAX_INTORDER + 1, 1, 2.0, True):
        with pytest.raises(ValueError, match="intorder"):
            solve_once(sl, PointForce(1.0), 2, 0.25, one_sided_options={"intorder": bad})
    with pytest.raises(ValueError, match=r"intorder must be an integer in \[2, 19\] \(a quadrature degree\) or 'exact'"):
        solve(sl, PointForce(1.0), resolution=0.25, intorder="Exact")
    with pytest.raises(ValueError, match="intorder='exact' .* order 2"):
        solve_once(sl, PointForce(1.0), 3, 0.25, one_sided_options={"intorder": "exact"})
    with pytest.raises(ValueError, match="intorder='exact' .* order 2"):
        solve(sl, PointForce(1.0), order=3, resolution=0.25, intorder="exact")
    with pytest.raises(ValueError, match="intorder='exact' integrates a one-sided material"):
        solve(Slab(width=2.0, height=1.0, material=Material.lattice(1.0, 1.0)), PointForce(1.0), intorder="exact")
    # reached from continuum.solve, through the levels of rtol too
    assert solve(sl, PointForce(1.0), resolution=0.25, intorder="exact").info["intorder"] == "exact"
    with pytest.warns(accuracy.ToleranceNotReachedWarning):  # rtol out of the budget's reach, on purpose
        leveled = solve(sl, PointForce(1.0), rtol=1e-6, resolution=0.25, max_dofs=20_000, intorder="exact")
    assert leveled.info["intorder"] == "exact" and len(leveled.info["levels"]) >= 2


def test_equivalent_slab_of_a_one_sided_network_carries_its_weight():
    import micro

    net = micro.triangular_lattice(21, 10)
    sl = micro.equivalent_slab(net, one_sided=True, gravity=2.0)
    assert sl.material.one_sided and sl.material.K1 == net.K1 and sl.material.K2 == net.K2
    # the network's whole weight spread over the slab (micro.equivalent: body force x area = N w)
    assert sl.gravity * sl.height * sl.width == pytest.approx(2.0 * net.n_particles, rel=1e-12)
    assert sl.gravity == pytest.approx(micro.body_force(2.0, net), rel=1e-15)
    with pytest.raises(ValueError, match="gravity"):
        micro.equivalent_slab(net, one_sided=True, gravity=-1.0)


def _tension_free(sl, s, n_points=300, seed=3):
    """Largest normal stress along a family direction that is closed (compressed) there,
    relative to the largest stress: <= 0 up to round-off when no family carries tension."""
    pts = np.random.default_rng(seed).random((n_points, 2)) * [sl.width, sl.height] - [sl.width / 2, 0.0]
    st = s.stress(pts)
    n, _ = sl.material.families
    along = (st[:, None, 0] * n[None, :, 0] ** 2 + st[:, None, 1] * n[None, :, 1] ** 2
             + 2 * st[:, None, 2] * n[None, :, 0] * n[None, :, 1])
    closed_everywhere = ~(s.family_strain(pts) > 0).any(axis=1)
    return float(along[closed_everywhere].max()) / float(np.abs(st).max())


def test_a_load_heavier_than_the_slab_is_balanced_with_the_energy_falling_at_every_step():
    # once OneSidedConvergenceError after 100 iterations (relative residual 4e-3): the force
    # (5) outweighs the slab (4); a fifth of the area has the horizontal family open and a third
    # the oblique ones, regions where one family alone is stiff.  (The same slab at the default
    # resolution is benchmarks/one_sided_continuum.py's robustness case.)
    sl = Slab(width=4.0, height=1.0, material=Material.lattice(1.0, 1.0, one_sided=True), floor=Floor.rigid(),
              gravity=1.0)
    # the point force (load_width=0): spread over the default one lattice spacing, which is h
    # in this two-row slab, two families open over a few per cent of the area only
    s = solve(sl, PointForce(5.0), resolution=0.35, load_width=0.0)
    nt = s.info["newton"]
    assert nt["residual"][-1] <= 1e-10
    E = np.array(nt["energy"])
    assert np.all(np.diff(E) <= 1e-13 * np.abs(E).max())
    assert 0.1 < s.info["open_fraction"]["horizontal"] and 0.2 < s.info["open_fraction"]["+60"]
    total = 5.0 + sl.gravity * sl.height * sl.width
    assert abs(s.floor_force + total) <= 1e-10 * total
    assert _tension_free(sl, s) <= 1e-12
    # the whole floor presses (no family pulls it up), under the load too
    assert np.all(s.floor_stress(np.linspace(-2.0, 2.0, 201)) <= 1e-12 * total)


def test_rtol_estimate_of_a_one_sided_slab_against_a_finer_reference():
    # each level is checked by the same order at twice the resolution; the estimate of the
    # first level (0.25 against 0.5) must be within 2x of its error against resolution 1;
    # an rtol below what the mesh reaches stops where the estimate stalls, with the warning
    # (the point force, load_width=0: its estimate stalls at the second level; spread over the
    # default lattice spacing, 5/6 of this slab's width, the estimate keeps falling)
    sl = Slab(width=1.2, height=1.0, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0)
    f = PointForce(0.2)
    with pytest.warns(accuracy.ToleranceNotReachedWarning, match="stalls"):
        s = solve(sl, f, rtol=1e-4, resolution=0.25, load_width=0.0)
    lv = s.info["levels"]
    assert [v["resolution"] for v in lv] == [0.25, 0.5] and not s.info["rtol_met"]
    assert [v["estimator"]["resolution"] for v in lv] == [0.5, 1.0]
    assert s.info["resolution"] == 0.5 and s.error_estimate == lv[-1]["error_estimate"]
    first, ref = solve(sl, f, resolution=0.25, load_width=0.0), solve(sl, f, resolution=1.0, load_width=0.0)
    x = accuracy.dense_floor_x(sl, first, ref, order=2)
    s_ref = ref.floor_stress(x)
    true = np.abs(first.floor_stress(x) - s_ref).max() / np.abs(s_ref).max()
    assert 0.5 <= lv[0]["error_estimate"] / true <= 2.0
    # a tolerance the first level meets: one level, met, the level's own solution
    met = solve(sl, f, rtol=2 * lv[0]["error_estimate"], resolution=0.25, load_width=0.0)
    assert met.info["rtol_met"] and len(met.info["levels"]) == 1 and met.info["resolution"] == 0.25


def test_exact_integration_is_the_limit_of_ever_higher_rules_and_keeps_the_iteration_honest():
    # 10 rows of the paper's geometry, load over d: degree-2, 6, 16 rules approach the exact
    # integration (each step closer), whose Newton energy falls at every step, whose load
    # balances, and whose mirrored half takes the whole mesh's steps
    h = 9 * math.sqrt(3.0) / 2
    sl = Slab(width=float(round(80.0 / (29 * math.sqrt(3.0) / 2) * h)), height=h,
              material=Material.lattice(1.0, 1.0, one_sided=True), gravity=2.0 / math.sqrt(3.0))
    f = PointForce(150.0 * (9 / 29) ** 2)
    x = np.linspace(-sl.width / 2, sl.width / 2, 2001)
    sols = {k: solve_once(sl, f, 2, 0.5, one_sided_options={"intorder": k}) for k in (2, 6, 16, "exact")}
    resp = {k: -s.floor_stress(x) - sl.gravity * sl.height for k, s in sols.items()}
    peak = resp["exact"].max()
    gaps = [np.abs(resp[k] - resp["exact"]).max() / peak for k in (2, 6, 16)]
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 2e-3 < gaps[0]
    ex = sols["exact"]
    assert ex.info["intorder"] == "exact" and ex.info["mirror"]
    assert np.all(np.diff(ex.info["newton"]["energy"]) <= 1e-12 * np.abs(ex.info["newton"]["energy"]).max())
    assert ex.info["newton"]["residual"][-1] <= 1e-10
    whole = solve_once(sl, f, 2, 0.5, one_sided_options={"intorder": "exact", "mirror": False})
    assert not whole.info["mirror"]
    assert np.abs(-whole.floor_stress(x) - sl.gravity * sl.height - resp["exact"]).max() <= 1e-9 * peak


def test_open_region_and_fractions_under_exact_integration_are_the_elements_open_parts():
    # integrated exactly a family is open on the part of each element where its (linear) strain
    # is positive: info["open_area"] and open_region must measure those parts (they measured
    # the three points of the degree-2 rule: 6e-5 of the slab off the iteration's own exact
    # fractions here, 4e-4 under a load of 1e-6 of the weight), the centroids of the open parts lie where it is open,
    # and a dense sampling of the strain finds the same fractions
    h = 9 * math.sqrt(3.0) / 2
    sl = Slab(width=25.0, height=h, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=2.0 / math.sqrt(3.0))
    weight = sl.gravity * sl.width * sl.height
    s = solve_once(sl, PointForce(weight), 2, 0.5, one_sided_options={"intorder": "exact"})  # two families open
    last = s.info["newton"]["open_fraction"][-1]
    X, Z = np.meshgrid((np.arange(500) + 0.5) / 500 * sl.width - sl.width / 2, (np.arange(200) + 0.5) / 200 * h)
    sampled = (s.family_strain(np.column_stack([X.ravel(), Z.ravel()])) > 0).mean(axis=0)
    total = sl.width * h
    for f, name in enumerate(one_sided.FAMILIES):
        assert abs(s.info["open_fraction"][name] - last[f]) <= 1e-7
        assert abs(s.info["open_fraction"][name] - sampled[f]) <= 1e-3
        pts, areas = s.open_region(name)
        assert abs(areas.sum() - s.info["open_area"][name]) <= 1e-12 * total
        big = areas > 1e-12 * total  # not a sliver of round-off strain
        assert big.sum() > 100 and s.is_open(pts[big], name).all()


@pytest.mark.parametrize("intorder", [2, "exact"])
def test_a_force_far_below_the_weight_is_balanced_to_its_own_size_or_refused(intorder):
    # the iteration stopped at rtol of the whole load, the weight included: a force of 1e-11 of
    # the weight took one Newton step and its response came out 83 % off (1e-12: none, the
    # gravity state's, 99 % off), both checked "ok".  The response per unit force has a limit
    # as the force goes to zero (the horizontal family at zero strain opens at any force);
    # 1e-8 of the weight sits on it (1e-6 and 1e-9 give the same to 1.2e-5 of the peak)
    h = 9 * math.sqrt(3.0) / 2
    sl = Slab(width=25.0, height=h, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=2.0 / math.sqrt(3.0))
    weight = sl.gravity * sl.width * sl.height
    x = np.linspace(-sl.width / 2, sl.width / 2, 501)
    opts = {"intorder": intorder}

    def response(m):
        s = solve_once(sl, PointForce(m * weight), 2, 0.5, one_sided_options=opts)
        return (-s.floor_stress(x) - sl.gravity * h) / (m * weight), s

    ref, _ = response(1e-8)
    tiny, s = response(1e-11)
    assert np.abs(tiny - ref).max() <= 1e-3 * ref.max()  # 3e-4: the round-off of the balance
    assert s.info["rtol_force"] < s.info["rtol_newton"] and s.info["newton"]["iterations"] >= 5
    with pytest.raises(ValueError, match=r"force: .* raise force.magnitude by a factor"):
        solve_once(sl, PointForce(1e-13 * weight), 2, 0.5, one_sided_options=opts)
    # a Newton tolerance below the round-off of the balance ran into max_iterations: refused by name
    with pytest.raises(ValueError, match=r"rtol must be in \[1e-13"):
        solve_once(sl, PointForce(1.0), 2, 0.5, one_sided_options={"rtol": 1e-15, **opts})


def test_a_bad_intorder_is_refused_before_any_mesh_is_made(monkeypatch):
    # it was refused by the assembly, after meshing (and after a wedge mesh's first pass)
    import continuum.single

    def no_mesh(*args, **kwargs):
        raise AssertionError("meshed before refusing intorder")

    monkeypatch.setattr(continuum.single, "slab_mesh", no_mesh)
    monkeypatch.setattr(continuum.single, "aligned_mesh", no_mesh)
    sl = Slab(width=2.0, height=1.0, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=1.0)
    for kw in ({"intorder": 20}, {"intorder": "exact", "order": 3}, {"intorder": "gauss", "mesh": "wedge"},
               {"intorder": float("nan"), "rtol": 1e-3}, {"intorder": True, "mesh": "aligned"}):
        with pytest.raises(ValueError, match="intorder"):
            solve(sl, PointForce(1.0), resolution=0.25, **kw)
    # the range named is the one checked: P1 takes degrees from 0 (its strain is constant per element)
    with pytest.raises(ValueError, match=r"intorder must be an integer in \[0, 19\] .* got 'Exact'"):
        solve(sl, PointForce(1.0), order=1, resolution=0.25, intorder="Exact")


def test_an_oblique_force_on_a_one_sided_slab_is_flagged_as_mesh_dependent():
    # under an oblique force the one-sided floor response moved by a tenth of its peak and more
    # per halving of the elements (benchmarks/one_sided_continuum.py --oblique): continuum.solve
    # says so; a vertical force, whose response converges, is not flagged
    import warnings

    from continuum import ObliqueLoadWarning

    sl = Slab(width=8.0, height=2.0, material=Material.lattice(1.0, 1.0, one_sided=True), gravity=2.0)
    with pytest.warns(ObliqueLoadWarning, match=r"oblique force \(angle=75\).*mesh-dependent"):
        s = solve(sl, PointForce(3.0, 75.0), order=2, resolution=0.25)
    assert s.info["check"]["status"] == "ok"
    with warnings.catch_warnings():
        warnings.simplefilter("error", ObliqueLoadWarning)
        solve(sl, PointForce(3.0), order=2, resolution=0.25)
