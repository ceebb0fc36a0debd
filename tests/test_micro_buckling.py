"""The initial-stress (geometric) stiffness of disk contacts and the stability check
(:mod:`micro.buckling`, ``micro.solve(pk, ..., geometric=, stability=)``)."""

import numpy as np
import pytest
import scipy.sparse as sp

import micro
from micro import buckling as bk
from micro.contact import Contacts
from micro.packing import FLOOR, LEFT, RIGHT, Packing


def _pair(angle_deg, li=0.49, lj=0.47):
    n = np.array([[np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))]])
    t = np.column_stack([-n[:, 1], n[:, 0]])
    return Contacts(i=np.array([0]), j=np.array([1]), side=np.array([-1], dtype=np.int8), normal=n, tangent=t,
                    li=np.array([li]), lj=np.array([lj]), n_pairs=1, reach=np.array([li]))


@pytest.mark.parametrize("angle, fn0", [(37.0, -120.0), (-101.0, -3.0), (0.0, -40.0)])
def test_geometric_stiffness_is_the_derivative_of_the_exact_central_force(angle, fn0):
    """Two disks, the line of centres at ``angle``: the force on j of the exact normal spring,
    ``-f_n(l) n(b)``, differentiated by central differences in the four translations, is the
    linear model's ``kn Gn^T Gn`` plus ``K_g`` to O(h^2); without ``K_g`` it misses by
    ``|f_n| / l``."""
    kn = 6000.0
    ct = _pair(angle)
    l0 = float(ct.li[0] + ct.lj[0])
    x = np.array([[0.3, -0.2], [0.3, -0.2]]) + np.array([[0.0, 0.0], l0 * ct.normal[0]])
    Gn, _ = ct.matrices(2)
    cols, gs = bk.transverse_slots(ct)
    Gs = Contacts.csr(cols, gs, 6)
    K = (kn * Gn.T @ Gn).toarray()
    Kg = bk.geometric_stiffness(Gs, bk.geometric_weights(ct, np.array([fn0]), np.array([True]))).toarray()

    def force(u):  # generalised force of the exact spring on the dofs (x, z, theta) of both disks
        p = x + u.reshape(2, 3)[:, :2]
        b = p[1] - p[0]
        l = np.hypot(*b)
        f = (fn0 + kn * (l - l0)) * b / l   # tension positive: f_n n, the force on i
        return np.array([f[0], f[1], 0.0, -f[0], -f[1], 0.0])

    h = 1e-6
    Kfd = np.zeros((6, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        Kfd[:, k] = -(force(e) - force(-e)) / (2 * h)
    assert np.abs(Kfd - (K + Kg)).max() <= 1e-6 * kn
    # the term is the difference: the transverse relative translation (Gs^T Gs has the
    # eigenvalue 2) softened by |f_n| / l
    assert np.linalg.norm(Kfd - K, 2) >= 0.99 * 2 * abs(fn0) / l0
    assert np.allclose(Kg, Kg.T) and np.linalg.eigvalsh(Kg).max() <= 1e-12   # compressed: softening
    # the rotations do not enter (the force is central), and a wall contact has no term
    assert not np.any(Kg[[2, 5]]) and not np.any(Kg[:, [2, 5]])
    wall = Contacts(i=np.array([0]), j=np.array([-1]), side=np.array([FLOOR], dtype=np.int8),
                    normal=np.array([[0.0, -1.0]]), tangent=np.array([[1.0, 0.0]]), li=np.array([0.5]),
                    lj=np.array([0.0]), n_pairs=0, reach=np.array([0.5]))
    assert bk.geometric_weights(wall, np.array([fn0]), np.array([True]))[0] == 0.0


def _chain(kt=50.0, P0=5.0, wm=0.01):
    """Three disks in a row between the walls: the outer two on the floor, the smaller middle
    one held only by its two horizontal contacts (its small weight on their friction); a point
    force on the right disk towards -x compresses the row."""
    ro, rm, ov = 0.5, 0.45, 1e-4
    z = ro - ov
    xL = ro - ov
    xM = xL + ro + rm - ov
    xR = xM + rm + ro - ov
    ft = np.array([wm / 2, -wm / 2])
    wfn = np.array([-1 - wm / 2, -1 - wm / 2, -P0, -P0])
    return Packing(positions=np.array([[xL, z], [xM, z], [xR, z]]), radius=np.array([ro, rm, ro]),
                   weight=np.array([1.0, wm, 1.0]), bonds=np.array([[0, 1], [1, 2]]),
                   normal_forces=np.array([-P0, -P0]), tangential_forces=ft, tangential_displacement=-ft / kt,
                   wall_particles=np.array([0, 2, 0, 2]), wall_side=np.array([FLOOR, FLOOR, LEFT, RIGHT], dtype=np.int8),
                   wall_normal_forces=wfn, wall_tangential_forces=np.zeros(4), wall_tangential_displacement=np.zeros(4),
                   left_wall=0.0, right_wall=xR + ro - ov, kn=6000.0, kt=kt, friction=10.0, wall_friction=10.0,
                   gravity=1.0, top_particles=np.array([0, 1, 2]), load_particle=2,
                   rattlers=np.zeros(0, dtype=np.int64), top_z=z + ro)


def _exact_lowest(sol):
    """The lowest eigenvalue of the Hessian of the exact energy at the state ``sol``:
    one-sided normal springs on the true distances (pairs) and plane gaps (walls), by central
    second differences, plus the tangential springs of the linear model (all sticking)."""
    pk, ct = sol.network, sol.contacts
    N = pk.n_particles
    x0 = pk.positions
    u0 = np.column_stack([sol.displacements, sol.rotations]).ravel()
    fn0 = np.concatenate([pk.normal_forces, pk.wall_normal_forces])
    pair = ~ct.wall
    l0 = np.hypot(*(x0[ct.j[pair]] - x0[ct.i[pair]]).T)
    kn = pk.kn

    def normal_energy(u):
        p = x0 + u.reshape(N, 3)[:, :2]
        e = np.empty(ct.n_contacts)
        e[pair] = np.hypot(*(p[ct.j[pair]] - p[ct.i[pair]]).T) - l0
        w = ct.wall
        e[w] = -np.sum(ct.normal[w] * (u.reshape(N, 3)[ct.i[w], :2]), axis=1)
        return float(np.sum(np.minimum(fn0 + kn * e, 0.0) ** 2) / (2 * kn))

    n, h = 3 * N, 1e-5
    H = np.zeros((n, n))
    for a in range(n):
        for b in range(n):
            ea, eb = np.eye(n)[a] * h, np.eye(n)[b] * h
            H[a, b] = (normal_energy(u0 + ea + eb) - normal_energy(u0 + ea - eb) - normal_energy(u0 - ea + eb)
                       + normal_energy(u0 - ea - eb)) / (4 * h * h)
    _, Gt = ct.matrices(N)
    H += pk.kt * (Gt.T @ sp.diags((sol.state != 0).astype(float)) @ Gt).toarray()
    return float(np.linalg.eigvalsh(0.5 * (H + H.T))[0])


def test_a_row_of_disks_buckles_where_the_exact_energy_loses_its_minimum():
    """The middle disk of a compressed row is held across the row only by the tangential
    springs (Euler-like: the compression over the branch length against kt): the stability
    check refuses the path (cause "buckling", the middle disk's mode) in the increment in
    which the Hessian of the exact energy of the disks, by finite differences, turns
    indefinite; below it the check passes and the exact Hessian is definite."""
    pk = _chain()
    F, k = 60.0, 24
    with pytest.raises(micro.PackingInstabilityError) as err:
        micro.solve(pk, force=F, angle=180.0, increments=k, stability=True)
    e = err.value
    assert (e.cause, e.reason) == ("buckling", "buckling") and e.load_factor < e.target
    assert list(e.mode.particles) == [1] and e.mode.eigenvalue < 0 and "buckles" in str(e)
    # the refusal carries the last stable state (what micro.rearrange hands to the engine)
    assert e.accepted is not None and e.accepted.info["load_factor"] == pytest.approx(e.load_factor, abs=1e-15)
    below = micro.solve(pk, force=e.load_factor * F, angle=180.0, increments=1)
    beyond = micro.solve(pk, force=e.target * F, angle=180.0, increments=1)
    assert _exact_lowest(below) > 0 > _exact_lowest(beyond)
    # and the buckling factor of a state well below says where: the load at which the
    # compression (the point force, once the right wall has opened) times m reaches it
    early = micro.solve(pk, force=0.4 * e.load_factor * F, angle=180.0, increments=1)
    KT, Kg = bk.tangents(early)
    m = bk.buckling_factor(KT, Kg, pk.kn)
    compression = -float(early.bond_forces.mean())
    assert e.load_factor * F <= m * compression <= e.target * F * 1.02


def test_the_resting_packing_is_stable_and_the_geometric_states_are_balanced():
    """Gravity alone: the check passes (the resting state is a minimum; its buckling factor
    is far above 1).  With the geometric term the state is balanced with the transverse
    forces in the balance (checked by the solve to 1e-10) and differs from the linear one by
    less than the geometric term's size, |f| / (kn l) of the forces."""
    pk = micro.hexagonal_packing(20, 9, seed=1)
    rest = micro.solve(pk, force=0.0, increments=1, stability=True)
    assert rest.info["stability_checks"] == 2   # the state at zero load, then the one at full (zero) force
    KT, Kg = bk.tangents(rest)
    assert bk.buckling_factor(KT, Kg, pk.kn) > 10
    lin = micro.solve(pk, force=50.0, angle=60.0, increments=5)
    geo = micro.solve(pk, force=50.0, angle=60.0, increments=5, geometric=True)
    assert geo.info["residual"] <= 1e-10 and np.any(geo.contact_transverse_forces != 0)
    fmax = float(np.abs(lin.contact_normal_forces).max())
    dfn = float(np.abs(geo.contact_normal_forces - lin.contact_normal_forces).max())
    assert 0 < dfn <= 0.05 * fmax   # |f| / (kn l) ~ 1e-2 here


def test_geometric_and_stability_are_refused_for_the_frictionless_solve():
    pk = micro.hexagonal_packing(9, 5, seed=1)
    with pytest.raises(ValueError, match="geometric, stability"):
        micro.solve(pk, force=1.0, friction=0.0, wall_friction=0.0, stability=True)
    with pytest.raises(ValueError, match="geometric"):
        micro.solve(pk, force=1.0, geometric="yes")


def test_bad_input_to_the_buckling_factor_and_tangents_is_refused_by_name():
    # NaN or infinite kn ended in SuperLU's "exactly singular" or an ARPACK error, a negative
    # or boolean kn passed, a lattice's solution in an AttributeError, is_stable(K, nan) said False
    pk = micro.hexagonal_packing(9, 5, seed=1)
    KT, Kg = bk.tangents(micro.solve(pk, force=5.0, increments=2))
    assert 1 < bk.buckling_factor(KT, Kg, pk.kn) < np.inf
    for kn in (-1.0, 0.0, float("nan"), float("inf"), "6000", True, None):
        with pytest.raises(ValueError, match="kn"):
            bk.buckling_factor(KT, Kg, kn)
        with pytest.raises(ValueError, match="kn"):
            bk.is_stable(KT, kn)
    for args, name in (((KT.toarray(), Kg), "K_T"), ((KT, Kg[:10, :10]), "K_g"), ((None, Kg), "K_T"),
                       ((KT * np.nan, Kg), "K_T"), ((KT, Kg * np.inf), "K_g")):
        with pytest.raises(ValueError, match=name):
            bk.buckling_factor(*args, pk.kn)
    for sol in (None, micro.solve(micro.triangular_lattice(6, 4), force=1.0)):
        with pytest.raises(ValueError, match="sol must be a solved packing"):
            bk.tangents(sol)
