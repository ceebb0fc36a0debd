"""Exact coarse-graining: identities that hold for any kernel width.

Every check here is an identity of the Glasser–Goldhirsch stress (force balance
across a line, the uniform-strain stress of a perfect lattice, symmetry for central
forces) or an independent evaluation of the same integral (brute-force quadrature).
"""

import math
import warnings

import numpy as np
import pytest
from numpy.polynomial.legendre import leggauss
from scipy.integrate import quad

import compare
import micro
from micro.stiffness import affine_tension
from compare.contact_stress import Contacts, body_force, contacts, stress, stress_grid, stress_line
from compare.kernels import kernel
from continuum.material import Material, NearSingularMaterialWarning

KERNELS = ("gaussian", "lucy", "heaviside")


# ---------------------------------------------------------------------------- helpers
def line_flux(con, z0, xlo, xhi, ker, order=12):
    """``int_xlo^xhi sigma(x, z0) dx`` (full tensor, (2, 2)) independently of the
    evaluation code's structure: the integrand is analytic between the x where the
    line z = z0 meets a segment's support edge (a disk around either end, the strip
    of half-width ``cutoff`` around its line) or the segment's line itself; at a
    breakpoint it may go like a square root, which ``x = mid - half cos(theta)`` makes
    smooth, so Gauss–Legendre in theta on each piece is accurate to round-off."""
    a, b = con.start, con.end
    d = b - a
    ell = np.hypot(d[:, 0], d[:, 1])
    a, d, ell = a[ell > 0], d[ell > 0], ell[ell > 0]
    t = d / ell[:, None]
    c = ker.cutoff
    brk = [np.array([xlo, xhi])]
    for e in (a, a + d):
        h2 = c**2 - (z0 - e[:, 1]) ** 2
        ok = h2 >= 0
        brk += [e[ok, 0] - np.sqrt(h2[ok]), e[ok, 0] + np.sqrt(h2[ok])]
    slanted = t[:, 1] != 0
    for q in (-c, 0.0, c):
        brk.append(a[slanted, 0] + (q + (z0 - a[slanted, 1]) * t[slanted, 0]) / t[slanted, 1])
    x = np.unique(np.concatenate(brk))
    x = x[(x >= xlo) & (x <= xhi)]
    g, w = leggauss(order)
    theta, wt = 0.5 * math.pi * (g + 1), 0.5 * math.pi * w
    mid, half = 0.5 * (x[1:] + x[:-1]), 0.5 * (x[1:] - x[:-1])
    xs = (mid[:, None] - half[:, None] * np.cos(theta)[None, :]).ravel()
    weights = (half[:, None] * (wt * np.sin(theta))[None, :]).ravel()
    s = stress(np.column_stack([xs, np.full_like(xs, z0)]), con, kernel=ker, full=True)
    return np.einsum("i,iab->ab", weights, s)


def cumulative_marginal(ker, t):
    """``Phi(t) = int_{-inf}^t phi_1``: the fraction of a kernel centred at height 0 that
    lies below height ``t`` (independent quadrature of the 1D marginal)."""
    c = ker.cutoff
    if t <= -c:
        return 0.0
    if t >= c:
        return 1.0
    return quad(lambda s: float(ker.marginal(s)), -c, t, epsabs=1e-15, epsrel=1e-15, limit=200)[0]


def all_point_forces(sol):
    """Every force that is not a contact stress: external loads at particle centres and
    boundary forces at their contact points: (positions (M, 2), forces (M, 2))."""
    pos = sol.network.positions
    ext = sol.external_forces
    loaded = np.flatnonzero(np.any(ext != 0, axis=1))
    _, point, force = sol.boundary_contacts()
    return np.concatenate([pos[loaded], point]), np.concatenate([ext[loaded], force])


@pytest.fixture(scope="module")
def slab_solutions():
    net = micro.triangular_lattice(24, 20)
    return {
        "vertical_roller": micro.solve(net, force=1.0, angle=90.0, floor="rigid", walls="roller"),
        "oblique_free": micro.solve(net, force=1.0, angle=60.0, floor="rigid", walls="free"),
        "oblique_roller": micro.solve(net, force=1.3, angle=60.0, floor="rigid", walls="roller"),
        "frictionless_roller": micro.solve(net, force=1.0, angle=90.0, floor="frictionless", walls="roller"),
    }


def uniform_strain_patch(columns, rows, K1, K2, eps):
    """A perfect lattice under the uniform strain ``eps`` (2x2, symmetric): linear bond
    tension ``T = k l (t . eps . t)`` in every bond."""
    net = micro.triangular_lattice(columns, rows, K1=K1, K2=K2)
    return net, Contacts.from_bonds(net.positions, net.bonds, affine_tension(net, eps))


# ---------------------------------------------------------------------------- kernels
@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("width", [0.3, 1.0, 2.5])
def test_kernel_integrates_to_one_after_truncation(name, width):
    ker = kernel(name, width)
    total = quad(lambda r: 2 * math.pi * r * float(ker(r)), 0, ker.cutoff, epsabs=1e-15, epsrel=1e-14)[0]
    assert abs(total - 1.0) < 1e-13
    # second moment: the width is the RMS radius (Gaussian: up to its 3w truncation)
    r2 = quad(lambda r: 2 * math.pi * r**3 * float(ker(r)), 0, ker.cutoff, epsabs=1e-15, epsrel=1e-14)[0]
    assert abs(r2 - ker.second_moment) < 1e-12 * width**2
    if name != "gaussian":
        assert abs(r2 - width**2) < 1e-12 * width**2


@pytest.mark.parametrize("cut", [1.5, 3.0, 8.0])
def test_truncated_gaussian_renormalised(cut):
    ker = kernel("gaussian", 0.7, cutoff=cut)
    assert ker.cutoff == pytest.approx(cut * 0.7, rel=1e-15)
    total = quad(lambda r: 2 * math.pi * r * float(ker(r)), 0, ker.cutoff, epsabs=1e-15, epsrel=1e-14)[0]
    assert abs(total - 1.0) < 1e-13
    # far from the cutoff it is the seed's exp(-(r/w)^2)/(pi w^2) times 1/(1 - e^{-cut^2})
    assert float(ker(0.3)) == pytest.approx(math.exp(-(0.3 / 0.7) ** 2) / (math.pi * 0.49) / (1 - math.exp(-cut**2)),
                                            rel=1e-14)
    assert float(ker(ker.cutoff * (1 + 1e-12))) == 0.0


def test_mercury_gaussian_convention():
    """MercuryCG's Gaussian of standard deviation sigma is ours with w = sqrt(2) sigma."""
    sigma = 0.4
    ker = kernel("gaussian", math.sqrt(2) * sigma, cutoff=10.0)
    r = np.linspace(0, 3 * sigma, 7)
    mercury = np.exp(-(r**2) / (2 * sigma**2)) / (2 * math.pi * sigma**2)
    assert np.allclose(ker(r), mercury, rtol=1e-14, atol=0)


@pytest.mark.parametrize("name", KERNELS)
def test_exact_line_integral_matches_brute_force_quadrature(name):
    """The closed forms (erf, the Lucy polynomial + asinh, the disk chord) against
    adaptive quadrature of phi along random segments, split at the kinks."""
    rng = np.random.default_rng(7)
    for width in (0.4, 1.0):
        ker = kernel(name, width)
        n = 60
        a = rng.uniform(-2, 2, (n, 2))
        b = a + rng.uniform(-2.5, 2.5, (n, 2))
        # points near the segment (within ~1.5 cutoffs), some on it, some beyond its ends
        p = a + rng.uniform(-0.3, 1.3, (n, 1)) * (b - a) + rng.uniform(-1.5, 1.5, (n, 2)) * ker.cutoff
        p[::6] = a[::6] + 0.37 * (b[::6] - a[::6])  # points on the segment itself
        d = b - a
        ell2 = (d**2).sum(1)
        got = np.empty(n)
        ref = np.empty(n)
        for i in range(n):
            # sigma_xx of a unit x-force on one segment is d_x * int_0^1 phi ds
            con = Contacts(a[i : i + 1], b[i : i + 1], np.array([[1.0, 0.0]]))
            got[i] = stress(p[i : i + 1], con, kernel=ker, full=True)[0, 0, 0] / d[i, 0]
            s0 = float(np.dot(p[i] - a[i], d[i]) / ell2[i])
            q = float(np.hypot(*(p[i] - a[i] - s0 * d[i])))
            brk = [s0]
            if q < ker.cutoff:
                h = math.sqrt(ker.cutoff**2 - q**2) / math.sqrt(ell2[i])
                brk += [s0 - h, s0 + h]
            brk = sorted(s for s in brk if 0 < s < 1)
            f = lambda s: float(ker(math.hypot(*(p[i] - a[i] - s * d[i]))))  # noqa: E731
            edges = [0.0, *brk, 1.0]
            ref[i] = sum(quad(f, lo, hi, epsabs=1e-16, epsrel=1e-15, limit=200)[0] for lo, hi in zip(edges[:-1], edges[1:]))
        # absolute, on the scale of the kernel's peak 1/(pi w^2)
        assert np.max(np.abs(got - ref)) * width**2 < 1e-12
        assert np.count_nonzero(ref) > n // 2


@pytest.mark.parametrize("name", KERNELS)
def test_extreme_widths_stay_exact(name):
    """A kernel a thousand times narrower than the bond sees, in the bond's middle, the
    whole 1D marginal: int_0^1 phi ds = phi_1(q)/l; a kernel a thousand times wider sees
    the bond as a point: phi(midpoint) to O((l/w)^2)."""
    a, b = np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]])
    con = Contacts(a, b, np.array([[-2.0, 0.0]]))  # compressive: sigma_xx = -2 * int phi
    for w, p in ((1e-3, [0.5, 3e-4]), (1e-3, [0.5, 5e-3]), (1e3, [0.2, 700.0])):
        ker = kernel(name, w)
        got = stress(np.array([p]), con, kernel=ker, full=True)[0]
        if w < 1:
            expect = -2.0 * float(ker.marginal(p[1]))
            assert got[0, 0] == pytest.approx(expect, rel=1e-12, abs=1e-300)
        else:
            expect = -2.0 * float(ker(math.hypot(p[0] - 0.5, p[1])))
            assert got[0, 0] == pytest.approx(expect, rel=1e-6)
        assert np.all(np.isfinite(got)) and got[1, 1] == 0.0 and got[0, 1] == 0.0


@pytest.mark.parametrize("name", KERNELS)
def test_grid_points_and_line_agree_and_threads_do_not_matter(slab_solutions, name):
    """Three evaluation paths (tensor grid with its own Gaussian fast path, k-d tree
    points, lines) give the same field; so do 1 and 2 threads."""
    sol = slab_solutions["oblique_roller"]
    con = contacts(sol)
    x = np.linspace(-11.4, 12.4, 37)
    z = np.sort(np.concatenate([np.linspace(0.0, 17.0, 22), [0.25]]))  # uneven spacing
    g = stress_grid(x, z, con, 0.8, name, full=True, workers=2)
    X, Z = np.meshgrid(x, z)
    p = stress(np.column_stack([X.ravel(), Z.ravel()]), con, 0.8, name, full=True, workers=1)
    scale = np.abs(p).max()
    assert np.max(np.abs(g.reshape(-1, 2, 2) - p)) < 1e-13 * scale
    pts, s = stress_line([x[0], z[5]], [x[-1], z[5]], len(x), con, 0.8, name)
    assert np.max(np.abs(s - g[5][:, [0, 1, 0], [0, 1, 1]])) < 1e-13 * scale


# ---------------------------------------------------------------------------- balance
@pytest.mark.parametrize("width", [0.5, 1.0, 2.0])
def test_sigma_zz_flux_balances_vertical_load(slab_solutions, width):
    """int sigma_zz(x, z0) dx = F_z on a line farther than the kernel's reach from the
    floor contacts and from the loaded particle; the line runs past the walls."""
    sol = slab_solutions["vertical_roller"]
    ker = kernel("gaussian", width)
    pos = sol.network.positions
    zload = pos[sol.network.load_particle, 1]
    z0 = 0.5 * (ker.cutoff + zload - ker.cutoff)
    assert ker.cutoff < z0 < zload - ker.cutoff
    xlo, xhi = pos[:, 0].min() - 0.5 - ker.cutoff, pos[:, 0].max() + 0.5 + ker.cutoff
    flux = line_flux(contacts(sol), z0, xlo, xhi, ker)
    Fz = sol.external_forces[:, 1].sum()
    assert Fz == pytest.approx(-1.0, abs=1e-14)
    # roller walls push horizontally only, so no vertical force leaves sideways (their
    # horizontal pushes above and below z0 make the shear flux nonzero: see the
    # any-height identity below)
    assert abs(flux[1, 1] - Fz) < 1e-8


@pytest.mark.parametrize("width", [0.6, 1.5])
def test_sigma_xz_flux_balances_horizontal_load(slab_solutions, width):
    sol = slab_solutions["oblique_free"]
    ker = kernel("gaussian", width)
    pos = sol.network.positions
    zload = pos[sol.network.load_particle, 1]
    z0 = 0.5 * zload
    assert ker.cutoff < z0 < zload - ker.cutoff
    xlo, xhi = pos[:, 0].min() - 0.5 - ker.cutoff, pos[:, 0].max() + 0.5 + ker.cutoff
    flux = line_flux(contacts(sol), z0, xlo, xhi, ker)
    Fx, Fz = sol.external_forces.sum(axis=0)
    assert Fx == pytest.approx(0.5, abs=1e-14)
    assert abs(flux[0, 1] - Fx) < 1e-8  # sigma_xz: x-force through a horizontal line
    assert abs(flux[1, 1] - Fz) < 1e-8


@pytest.mark.parametrize("name,width", [("gaussian", 1.0), ("lucy", 1.0), ("heaviside", 0.8)])
def test_flux_identity_at_any_height(slab_solutions, name, width):
    """The exact statement behind the balance tests, at every height (next to the floor,
    through the wall contacts, across the load): the flux through z = z0 equals minus the
    point forces (loads, floor and wall reactions) weighted by the fraction of their
    kernel below z0."""
    sol = slab_solutions["oblique_roller"]
    ker = kernel(name, width)
    pos = sol.network.positions
    at, F = all_point_forces(sol)
    xlo, xhi = pos[:, 0].min() - 0.5 - ker.cutoff, pos[:, 0].max() + 0.5 + ker.cutoff
    con = contacts(sol)
    for z0 in (0.0, 0.3, 1.1, 7.77, pos[:, 1].max() - 0.2, pos[:, 1].max() + 0.4):
        # the disk's chord has the strongest kinks: more nodes per piece
        flux = line_flux(con, z0, xlo, xhi, ker, order=20 if name == "heaviside" else 12)
        frac = np.array([cumulative_marginal(ker, z0 - zc) for zc in at[:, 1]])
        expect = -(F * frac[:, None]).sum(axis=0)
        assert np.max(np.abs(flux[:, 1] - expect)) < 1e-8, z0


def test_divergence_balances_body_force(slab_solutions):
    """div sigma + b = 0 pointwise (b: the coarse-grained point forces), checked with a
    high-order central difference where the smooth (long-cutoff) Gaussian is used."""
    sol = slab_solutions["oblique_roller"]
    ker = kernel("gaussian", 1.2, cutoff=8.0)
    con = contacts(sol)
    at, F = all_point_forces(sol)
    rng = np.random.default_rng(3)
    p = np.column_stack([rng.uniform(-10, 11, 12), rng.uniform(0, 17, 12)])
    h = 0.05
    c = np.array([1, -8, 0, 8, -1]) / (12 * h)
    div = np.zeros((len(p), 2))
    for axis in (0, 1):
        for k, ck in zip(range(-2, 3), c):
            if ck:
                q = p.copy()
                q[:, axis] += k * h
                div += ck * stress(q, con, kernel=ker, full=True)[:, :, axis]
    b = body_force(p, at, F, kernel=ker)
    scale = np.abs(b).max()
    assert np.max(np.abs(div + b)) < 2e-5 * scale  # O(h^4) difference error
    assert scale > 1e-3


# ---------------------------------------------------------------------------- uniform strain
@pytest.mark.parametrize("K1,K2", [(1.0, 1.0), (0.1, 1.0), (0.01, 1.0)])
@pytest.mark.parametrize("width", [2.0, 3.0])
def test_uniform_strain_gives_lattice_moduli(K1, K2, width):
    """A perfect lattice under uniform strain gives, in its interior, sigma = C : eps with
    C = Material.lattice(K1, K2) (Voigt, engineering shear), to round-off.  Pointwise
    exactness needs a kernel whose Fourier transform vanishes on the reciprocal lattice
    (|G| = 4 pi/sqrt 3): the Gaussian of width >= 2 with a long cutoff (ripple
    exp(-|G|^2 w^2/4) < 1e-22)."""
    eps = np.array([[1.3e-3, 0.4e-3], [0.4e-3, -0.7e-3]])
    ker = kernel("gaussian", width, cutoff=8.0)
    net, con = uniform_strain_patch(2 * int(ker.cutoff) + 14, 2 * int(ker.cutoff / 0.866) + 16, K1, K2, eps)
    pos = net.positions
    centre = 0.5 * (pos.min(0) + pos.max(0))
    rng = np.random.default_rng(0)
    p = centre + rng.uniform(-3, 3, (10, 2))
    got = stress(p, con, kernel=ker)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NearSingularMaterialWarning)
        C = Material.lattice(K1, K2).matrix
    expect = C @ np.array([eps[0, 0], eps[1, 1], 2 * eps[0, 1]])
    assert np.max(np.abs(got - expect[None, :])) < 1e-13 * np.abs(expect).max()


@pytest.mark.parametrize("name", KERNELS)
def test_uniform_strain_ripple_at_fine_width(name):
    """At a fine width the pointwise field ripples with the lattice period around the
    exact value: its cell average is C : eps (sampled spectrally on a 24 x 24 grid of one
    period parallelogram) and the ripple shrinks with the width."""
    eps = np.array([[1e-3, 0.0], [0.0, 1e-3]])
    C = Material.lattice(1.0, 1.0).matrix
    expect = C @ np.array([1e-3, 1e-3, 0.0])
    net, con = uniform_strain_patch(22, 26, 1.0, 1.0, eps)
    centre = net.positions[net.load_particle] - np.array([0.0, 10 * math.sqrt(3) / 2])
    M = 24
    s, t = np.meshgrid(np.arange(M) / M, np.arange(M) / M)
    a1, a2 = np.array([1.0, 0.0]), np.array([0.5, math.sqrt(3) / 2])
    cell = centre + s.ravel()[:, None] * a1 + t.ravel()[:, None] * a2
    ripple = []
    for w in (0.7, 1.0, 1.4):
        got = stress(cell, con, w, name)
        if name == "gaussian":
            # untruncated, the periodic field is smooth: its sampled mean is exact up to
            # aliasing of harmonic 24 (nil); the 3w truncation's jump makes it 3e-7
            mean = stress(cell, con, kernel=kernel(name, w, cutoff=8.0)).mean(axis=0)
            assert np.max(np.abs(mean - expect)) < 1e-12 * expect.max()
        ripple.append(np.abs(got - expect).max() / expect.max())
    assert ripple[0] > ripple[1] > ripple[2]


def test_symmetric_for_central_forces(slab_solutions):
    """Frictionless floor and roller walls push along the branch vectors: every force is
    central, so sigma_xz = sigma_zx everywhere.  A no-slip floor's sideways push on the
    vertical floor branches breaks symmetry only within one cutoff of the floor."""
    x = np.linspace(-11.4, 12.4, 25)
    z = np.linspace(0.0, 17.4, 30)
    ker = kernel("gaussian", 1.0)
    s = stress_grid(x, z, contacts(slab_solutions["frictionless_roller"]), kernel=ker, full=True)
    scale = np.abs(s).max()
    assert np.max(np.abs(s[..., 0, 1] - s[..., 1, 0])) < 1e-14 * scale
    s = stress_grid(x, z, contacts(slab_solutions["vertical_roller"]), kernel=ker, full=True)
    asym = np.abs(s[..., 0, 1] - s[..., 1, 0]).max(axis=1)
    far = z > 0.5 + ker.cutoff
    assert np.max(asym[far]) < 1e-14 * scale
    assert np.max(asym[~far]) > 1e-6 * scale


# ---------------------------------------------------------------------------- floor profile
def test_floor_stress_is_coarse_grained_floor_forces(slab_solutions):
    sol = slab_solutions["vertical_roller"]
    xf, fz = sol.floor_forces()
    ker = kernel("lucy", 0.9)
    x = np.linspace(xf.min() - ker.cutoff, xf.max() + ker.cutoff, 4001)
    prof = compare.floor_stress(sol, x, 0.9, "lucy")
    # integrates to the total floor force (Gauss-Legendre on panels; smooth kernel)
    g, wg = leggauss(12)
    edges = np.linspace(x[0], x[-1], 200)
    xm = (0.5 * (edges[:-1, None] + edges[1:, None]) + 0.5 * np.diff(edges)[:, None] * g).ravel()
    integral = (np.repeat(0.5 * np.diff(edges), 12) * np.tile(wg, 199) * compare.floor_stress(sol, xm, 0.9, "lucy")).sum()
    assert abs(integral - fz.sum()) < 1e-6 * abs(fz.sum())
    assert fz.sum() == pytest.approx(-1.0, abs=1e-12)
    # a narrow kernel resolves the individual forces: at a contact, nothing else reaches
    narrow = kernel("heaviside", 0.2)
    at = compare.floor_stress(sol, xf, kernel=narrow)
    assert np.allclose(at, fz * float(narrow.marginal(0.0)), rtol=1e-13, atol=0)


# ---------------------------------------------------------------------------- bad input
def test_bad_input(slab_solutions):
    sol = slab_solutions["vertical_roller"]
    pts = np.array([[0.0, 5.0]])
    with pytest.raises(ValueError, match="width"):
        compare.coarse_grain(sol, pts, width=0.0)
    with pytest.raises(ValueError, match="width"):
        compare.coarse_grain(sol, pts, width=-1.0)
    with pytest.raises(ValueError, match="kernel"):
        compare.coarse_grain(sol, pts, kernel="triangle")
    with pytest.raises(ValueError, match="points"):
        compare.coarse_grain(sol, np.array([[0.0, np.nan]]))

    class NoForces:
        network = sol.network
        bond_forces = None

    with pytest.raises(ValueError, match="no forces"):
        compare.coarse_grain(NoForces(), pts)
    with pytest.raises(ValueError, match="no forces"):
        compare.coarse_grain(object(), pts)
    with pytest.raises(ValueError, match="cutoff"):
        compare.coarse_grain(sol, pts, kernel="lucy", cutoff=2.0)
    with pytest.raises(ValueError, match="cutoff"):
        compare.coarse_grain(sol, pts, cutoff=0.5)


def test_interface_spelling(slab_solutions):
    """compare.coarse_grain(sol, points, width, kernel) -> (n, 3) sxx, szz, sxz."""
    sol = slab_solutions["vertical_roller"]
    pts = np.array([[0.0, 5.0], [3.0, 2.0]])
    out = compare.coarse_grain(sol, pts, width=1.0, kernel="gaussian")
    full = compare.coarse_grain(sol, pts, 1.0, "gaussian", full=True)
    assert out.shape == (2, 3)
    assert np.array_equal(out, full[:, [0, 1, 0], [0, 1, 1]])
    assert out[0, 1] < 0  # compression under the load, tension positive


def test_points_anywhere_the_field_decays_outside(slab_solutions):
    """Outside the network the field is defined: below the floor it is the floor contacts'
    segments smeared, beyond one kernel cutoff of every segment it vanishes exactly."""
    sol = slab_solutions["vertical_roller"]
    c = contacts(sol)
    ends = np.concatenate([c.start, c.end])
    below = np.array([[0.0, -0.3], [2.0, -1.0]])  # under the floor, within the kernel's reach
    far = np.array([[0.0, ends[:, 1].min() - 3.0 - 1e-9], [ends[:, 0].max() + 3.0 + 1e-9, 5.0], [1e3, -1e3]])
    s_below = compare.coarse_grain(sol, below, width=1.0)
    assert np.all(s_below[:, 1] < 0)  # the floor reactions press up: compressive
    np.testing.assert_array_equal(compare.coarse_grain(sol, far, width=1.0), 0.0)
    # the grid form agrees with the scattered form off the network too
    g = compare.coarse_grain_grid(sol, np.array([-20.0, 0.0, 2.0]), np.array([-1.0, -0.3]), width=1.0)
    np.testing.assert_allclose(g[1, 1], s_below[0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(g[0, 2], s_below[1], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(g[:, 0], 0.0)


class _HalfSegments:
    """A hand-made solution offering ``contact_segments()`` (as a frictional packing
    does): half-segments centre -> contact point with the full force on that particle."""

    def __init__(self, start, vector, force, network=None):
        self._seg = (start, vector, force)
        self.network = network

    def contact_segments(self):
        return self._seg


def test_contact_segments_of_central_bonds_reproduce_the_bond_stress(slab_solutions):
    """Two half-segments per bond, centre to midpoint, each with the bond's force on its
    particle: the same stress as the bond itself (the bond's term -f_ij (x) r_ij split in
    two), to round-off."""
    sol = slab_solutions["oblique_roller"]
    net = sol.network
    pos, b = net.positions, net.bonds
    whole = Contacts.from_bonds(pos, b, sol.bond_forces)
    mid = 0.5 * (pos[b[:, 0]] + pos[b[:, 1]])
    start = np.concatenate([pos[b[:, 0]], pos[b[:, 1]]])
    vector = np.concatenate([mid - pos[b[:, 0]], mid - pos[b[:, 1]]])
    force = np.concatenate([whole.force, -whole.force])
    # the floor and wall contacts are segments too (centre -> contact point), as a
    # frictional packing's are; boundary_contacts() is then not read again
    particle, point, fb = sol.boundary_contacts()
    start = np.concatenate([start, pos[particle]])
    vector = np.concatenate([vector, point - pos[particle]])
    force = np.concatenate([force, fb])

    class Halves(_HalfSegments):
        def boundary_contacts(self):
            raise AssertionError("the walls are among the segments")

    half = Halves(start, vector, force, network=net)
    pts = np.array([[0.0, 5.0], [3.0, 2.0], [-7.3, 9.1], [0.2, 0.4]])
    ref = compare.coarse_grain(sol, pts, width=1.0, full=True)
    np.testing.assert_allclose(compare.coarse_grain(half, pts, width=1.0, full=True), ref, rtol=1e-12,
                               atol=1e-14 * np.abs(ref).max())


def test_contact_segments_carry_the_tangential_force():
    """One contact with a tangential force: the coarse-grained stress integrates over the
    plane to sum(-f (x) (start - end)) of its two halves, -f_12 (x) r_12, asymmetric part
    included (a central-force reading would have a symmetric integral)."""
    r1, r2 = np.array([0.0, 0.0]), np.array([0.6, 0.8])  # |r12| = 1
    cpt = 0.5 * (r1 + r2)
    f12 = np.array([0.3, -1.1])  # force on 1 by 2: not along r12
    sol = _HalfSegments(np.array([r1, r2]), np.array([cpt - r1, cpt - r2]), np.array([f12, -f12]))
    x = np.linspace(-5.0, 5.6, 425)
    z = np.linspace(-5.0, 5.8, 433)
    s = compare.coarse_grain_grid(sol, x, z, width=0.7, full=True)  # (nz, nx, 2, 2)
    integral = np.trapezoid(np.trapezoid(s, x, axis=1), z, axis=0)
    expected = -np.outer(f12, r1 - r2)
    # the trapezoidal rule on a 0.025 grid: the truncated kernel jumps by exp(-9) at its
    # cutoff, a quadrature error of a few 1e-8 relative
    np.testing.assert_allclose(integral, expected, rtol=1e-6, atol=0)
    assert abs(expected[0, 1] - expected[1, 0]) > 0.5


def test_cost_is_bonds_times_support_not_bonds_times_points(monkeypatch):
    """Only (segment, point) pairs within the kernel's reach are evaluated: for a grid
    and for scattered points the number of chord evaluations per point is bounded by
    the bonds in one support (~ pi (c + l/2)^2 x 3.5 bonds per unit area), however
    large the network."""
    net, con = uniform_strain_patch(120, 100, 1.0, 1.0, np.eye(2) * 1e-3)
    seen = []
    orig = compare.kernels.Kernel.chord

    def counting(self, A, B, q2):
        seen.append(np.broadcast(A, B, q2).size)
        return orig(self, A, B, q2)

    monkeypatch.setattr(compare.kernels.Kernel, "chord", counting)
    ker = kernel("lucy", 1.0)  # the generic path (the Gaussian grid path inlines its chord)
    bound = math.pi * (ker.cutoff + 1.0) ** 2 * 3.5 * 1.5
    stress(np.array([[60.0, 40.0], [10.0, 70.0]]), con, kernel=ker)
    assert sum(seen) / 2 < bound
    seen.clear()
    x, z = np.linspace(20, 40, 11), np.linspace(20, 40, 11)
    stress_grid(x, z, con, kernel=ker)
    # boxes of a grid with spacing 2 > the support: a few points per segment at most
    assert sum(seen) / x.size / z.size < bound
    assert len(con) > 30_000


# ---------------------------------------------------------------------------- frictional packings
@pytest.fixture(scope="module")
def packing_solution():
    pk = micro.hexagonal_packing(21, 9, seed=2)
    return micro.solve(pk, force=20.0, angle=60.0, floor="rigid", walls="roller", increments=4)


def test_packing_flux_balances_load_weight_and_walls_above(packing_solution):
    """A frictional packing (normal + tangential forces, frictional walls): across a
    horizontal line farther than the kernel's reach from every centre, the sigma_xz and
    sigma_zz fluxes are the applied force plus the weight plus the wall forces on the
    particles above the line, exactly."""
    sol = packing_solution
    pk = sol.network
    assert np.abs(sol.tangential_forces).max() > 1e-3 * np.abs(sol.bond_forces).max()
    z = pk.positions[:, 1]
    ker = kernel("gaussian", 0.12)
    con = contacts(sol)
    xlo, xhi = pk.left_wall - 1.0, pk.right_wall + 1.0
    rows = np.sort(z)
    gaps = np.flatnonzero(np.diff(rows) > 2 * ker.cutoff + 0.05)
    assert len(gaps) >= 5
    particle, _, wall_force = sol.boundary_contacts()
    for g in gaps[1::2]:
        z0 = 0.5 * (rows[g] + rows[g + 1])
        above = z > z0
        expect = sol.external_forces[above].sum(axis=0) + wall_force[above[particle]].sum(axis=0)
        flux = line_flux(con, z0, xlo, xhi, ker)
        scale = np.abs(sol.external_forces).sum()
        assert np.max(np.abs(flux[:, 1] - expect)) < 1e-9 * scale, z0


def test_packing_flux_any_height_and_asymmetric_stress(packing_solution):
    """At any height (a wide kernel overlapping the centres) the flux is the smeared
    point forces above the line, and the frictional stress is returned whole: its
    ``xz`` and ``zx`` components differ."""
    sol = packing_solution
    ker = kernel("gaussian", 1.0)
    con = contacts(sol)
    at, F = all_point_forces(sol)
    pk = sol.network
    xlo, xhi = pk.left_wall - 4.0, pk.right_wall + 4.0
    scale = np.abs(sol.external_forces).sum()
    for z0 in (1.3, 3.7, 5.2):
        flux = line_flux(con, z0, xlo, xhi, ker)
        frac = np.array([cumulative_marginal(ker, z0 - zc) for zc in at[:, 1]])
        expect = -(F * frac[:, None]).sum(axis=0)
        assert np.max(np.abs(flux[:, 1] - expect)) < 1e-9 * scale, z0
    pts = np.column_stack([np.linspace(-8, 8, 33), np.full(33, 4.0)])
    full = compare.coarse_grain(sol, pts, width=1.0, full=True)
    short = compare.coarse_grain(sol, pts, width=1.0)
    assert np.allclose(short, full[:, [0, 1, 0], [0, 1, 1]], rtol=0, atol=1e-12 * np.abs(full).max())
    assert np.abs(full[:, 0, 1] - full[:, 1, 0]).max() > 1e-4 * np.abs(full).max()
