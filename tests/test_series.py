"""Tests of the semi-analytical Fourier/modal reference ``continuum.series``.

Each test checks the series against something it does not use: balance laws evaluated
by independent quadrature, closed forms (Flamant, the nu-independence of the
frictionless kernel), limits (Winkler -> rigid/frictionless, substrate -> thicker slab,
the isostatic lattice), finite-difference equilibrium and constitutive checks, and the
plain (unsubtracted) modal sum.
"""

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.special import roots_legendre

from continuum import Floor, Material, PointForce, Slab, series
from continuum.material import NearSingularMaterialWarning

ISO = Material.isotropic(1.0, 0.3)
ORTHO = Material.orthotropic(3.0, 1.0, 0.5, 0.4)


def lattice(K1, K2=1.0):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NearSingularMaterialWarning)
        return Material.lattice(K1, K2)


def gauss(a, b, n):
    x, w = roots_legendre(n)
    return 0.5 * (b - a) * x + 0.5 * (a + b), 0.5 * (b - a) * w


FLOORS = {
    "rigid": Floor.rigid(),
    "frictionless": Floor.frictionless(),
    "winkler": Floor.winkler(2.0, 1.0),
    "substrate": Floor.substrate(Material.isotropic(2.0, 0.2), 0.5),
}


# ----------------------------------------------------------------------------- balance
@pytest.mark.parametrize("floor", list(FLOORS))
@pytest.mark.parametrize("angle", [90.0, 60.0, 135.0])
@pytest.mark.parametrize("gravity", [0.0, 0.3])
def test_force_and_moment_balance(floor, angle, gravity):
    """Floor and wall tractions balance the load: vertical and horizontal forces, and the
    moment about the load point, each by Gauss quadrature of the returned fields."""
    L, h = 4.0, 1.0
    sol = series.solve(Slab(L, h, ORTHO, FLOORS[floor], gravity=gravity), PointForce(1.0, angle))
    f = sol.force
    xq, wq = gauss(-L / 2, L / 2, 300)
    zq, wz = gauss(0.0, h, 200)
    tr = sol.floor_traction(xq)  # (sxz, szz) at z = 0
    s_right = sol.stress(np.column_stack([np.full_like(zq, L / 2), zq]))[:, 0]
    s_left = sol.stress(np.column_stack([np.full_like(zq, -L / 2), zq]))[:, 0]
    # vertical: the floor carries the load and the weight
    assert abs(wq @ tr[:, 1] - (f.fz - gravity * h * L)) < 1e-13
    # horizontal: floor shear (on the slab: -sxz) and roller-wall normal reactions
    assert abs(f.fx - wq @ tr[:, 0] + wz @ (s_right - s_left)) < 1e-13
    # moment about (0, h); gravity has no moment by symmetry
    mom = -wq @ (xq * tr[:, 1]) - h * (wq @ tr[:, 0]) + wz @ ((h - zq) * (s_right - s_left))
    assert abs(mom) < 1e-13
    if angle != 90.0:
        assert abs(wz @ (s_right - s_left)) > 1e-3  # the walls really do carry load


# ----------------------------------------------------------------------------- closed forms
@pytest.mark.parametrize("angle", [90.0, 50.0])
def test_flamant_limit_near_the_load(angle):
    """Near the load of a wide slab (L/h = 50) the stress is Flamant's radial field
    sigma_rr = -2 (F . e_r)/(pi r); the remainder is regular, so the relative error
    falls linearly with r/h."""
    L, h = 50.0, 1.0
    sol = series.solve(Slab(L, h, ISO, Floor.rigid()), PointForce(1.0, angle))
    f = sol.force
    th = np.linspace(-1.3, 1.3, 9)  # angle from the downward vertical
    rel, rem = [], []
    for r in (1e-1, 1e-2, 1e-3, 1e-4):
        er = np.column_stack([np.sin(th), -np.cos(th)])
        pts = np.column_stack([r * er[:, 0], h + r * er[:, 1]])
        srr = -2 * (er @ [f.fx, f.fz]) / (math.pi * r)
        flamant = np.column_stack([srr * er[:, 0] ** 2, srr * er[:, 1] ** 2, srr * er[:, 0] * er[:, 1]])
        diff = sol.stress(pts) - flamant
        rel.append(np.abs(diff).max() / np.abs(flamant).max())
        rem.append(diff)
    rel = np.array(rel)
    assert rel[0] < 0.1 and np.all(rel < (1e-1, 1e-2, 1e-3, 1e-4))
    assert np.all((rel[:-1] / rel[1:] > 8) & (rel[:-1] / rel[1:] < 12))  # first order in r
    # the regular remainder has a limit at the load (same tensor from every direction)
    assert np.abs(rem[-1] - rem[-1][0]).max() < 1e-3
    assert np.abs(rem[-1] - rem[-2]).max() < 1e-3


def test_frictionless_floor_kernel_is_independent_of_nu():
    """A frictionless floor and roller walls are mirror planes: the slab is a cell of a
    periodic traction-loaded strip, whose stresses do not depend on the elastic
    constants (Michell); only the uniform sxx = C12/C22 szz of the k = 0 mode does."""
    x = np.linspace(-2.0, 2.0, 41)
    pts = np.column_stack([np.tile(x, 2), np.repeat([0.3, 0.8], 41)])
    force = PointForce(1.0, 60.0)
    ref_floor = series.floor_traction(Slab(4.0, 1.0, Material.isotropic(1.0, 0.0), Floor.frictionless()), force, x)
    ref_bulk = series.stress(Slab(4.0, 1.0, Material.isotropic(1.0, 0.0), Floor.frictionless()), force, pts)
    for nu in (0.2, 0.35, 0.45, 0.499):
        m = Material.isotropic(7.0, nu)
        s = Slab(4.0, 1.0, m, Floor.frictionless())
        assert np.abs(series.floor_traction(s, force, x) - ref_floor).max() < 1e-10
        bulk = series.stress(s, force, pts)
        assert np.abs(bulk[:, 1:] - ref_bulk[:, 1:]).max() < 1e-10
        # sxx differs by the uniform mode only
        dsxx = (m.C12 / m.C22 - 0.0) * (force.fz / 4.0)
        assert np.abs(bulk[:, 0] - ref_bulk[:, 0] - dsxx).max() < 1e-10
        # whereas the rigid (no-slip) floor does feel nu: the check above can fail
        rig = series.floor_stress(Slab(4.0, 1.0, m, Floor.rigid()), force, x)
        rig0 = series.floor_stress(Slab(4.0, 1.0, Material.isotropic(1.0, 0.0), Floor.rigid()), force, x)
        assert np.abs(rig - rig0).max() > 1e-3


def _airy_frictionless_floor(L, h, force, x):
    """Floor stress of an isotropic slab on a frictionless floor from the Airy function.

    The floor is a mirror plane, so each mode is that of a traction-loaded strip,
    phi = (A cosh kz + B kz sinh kz) {cos, sin}(kx), with sxz(h) = 0 (resp. szz(h) = 0)::

        szz(x, 0) = fz/L + (2 fz/L) sum_n (sinh kh + kh cosh kh)/(sinh kh cosh kh + kh) cos kx
                         - (2 fx/L) sum_m kh sinh kh / (kh + sinh kh cosh kh) sin kx

    with k = 2 pi n/L and k = pi (2m + 1)/L; written here with e^{-kh} so nothing
    overflows.  No elastic constant appears.
    """
    nu = np.arange(1, int(60 * L / (math.pi * h)) + 2)
    kh = nu * math.pi * h / L
    e1, e2, e4 = np.exp(-kh), np.exp(-2 * kh), np.exp(-4 * kh)
    den = (1 - e4) + 4 * kh * e2
    sym = 2 * e1 * ((1 - e2) + kh * (1 + e2)) / den
    anti = 2 * kh * e1 * (1 - e2) / den
    k = nu * math.pi / L
    even = nu % 2 == 0
    out = np.full_like(x, force.fz / L)
    out += (2 * force.fz / L) * np.cos(np.outer(x, k[even])) @ sym[even]
    out -= (2 * force.fx / L) * np.sin(np.outer(x, k[~even])) @ anti[~even]
    return out


@pytest.mark.parametrize("aspect", [1.0, 4.0, 20.0])
@pytest.mark.parametrize("angle", [90.0, 60.0])
def test_frictionless_floor_matches_airy_closed_form(aspect, angle):
    """Isotropic slab on a frictionless floor: the series equals the independently
    derived Airy-function kernel for every nu."""
    L, h = aspect, 1.0
    f = PointForce(1.0, angle)
    x = np.linspace(-L / 2, L / 2, 61)
    ref = _airy_frictionless_floor(L, h, f, x)
    for nu in (0.1, 0.3, 0.49):
        got = series.floor_stress(Slab(L, h, Material.isotropic(2.0, nu), Floor.frictionless()), f, x)
        assert np.abs(got - ref).max() < 1e-13 * np.abs(ref).max()


def test_singular_part_matches_plain_modal_sum():
    """The half-space part summed in closed form (polylogarithms) agrees with the plain
    modal sum at interior points, where the latter converges on its own."""
    # the plain sum converges like exp(-k (h - z) Re(lambda)): stay >= 0.3 h below the top
    pts = np.array([[0.3, 0.5], [-1.0, 0.2], [0.1, 0.7], [2.0, 0.5], [0.7, 0.0], [-2.0, 0.7]])
    # nearly repeated roots on both sides of the switch between the Taylor and the direct
    # divided differences (|p - q|/|p + q| = 3e-2 at C11 = 1.002)
    near_iso = [Material.orthotropic(1.0 + e, 1.0, 0.3, 0.35) for e in (1e-4, 1.9e-3, 2.1e-3)]
    for m in (ISO, ORTHO, lattice(1e-2), Material.isotropic(1.0, 0.4999), *near_iso):
        for floor in ("rigid", "winkler", "substrate"):
            s = Slab(4.0, 1.0, m, FLOORS[floor])
            f = PointForce(1.0, 70.0)
            a = series.solve(s, f)
            b = series.solve(s, f, subtract_singular=False, n_modes=3000)
            assert np.abs(a.stress(pts) - b.stress(pts)).max() < 1e-12 * np.abs(a.stress(pts)).max()
            assert np.abs(a.displacement(pts) - b.displacement(pts)).max() < 1e-12 * np.abs(a.displacement(pts)).max()


@pytest.mark.parametrize("material", ["iso", "ortho", "lattice"])
def test_equilibrium_constitutive_and_boundary_conditions(material):
    """Finite differences of the returned fields: div sigma = (0, g), sigma = C : eps(u);
    and the boundary conditions (traction-free top, roller walls, Winkler floor)."""
    m = {"iso": ISO, "ortho": ORTHO, "lattice": lattice(1e-2)}[material]
    g = 0.4
    L, h, kn, kt = 4.0, 1.0, 2.0, 1.0
    sol = series.solve(Slab(L, h, m, Floor.winkler(kn, kt), gravity=g), PointForce(1.0, 60.0))
    rng = np.random.default_rng(1)
    P = np.column_stack([rng.uniform(-1.9, 1.9, 20), rng.uniform(0.05, 0.95, 20)])
    e = 1e-5
    S = lambda dx, dz: sol.stress(P + [dx, dz])  # noqa: E731
    U = lambda dx, dz: sol.displacement(P + [dx, dz])  # noqa: E731
    s0 = S(0, 0)
    dSx, dSz = (S(e, 0) - S(-e, 0)) / (2 * e), (S(0, e) - S(0, -e)) / (2 * e)
    dUx, dUz = (U(e, 0) - U(-e, 0)) / (2 * e), (U(0, e) - U(0, -e)) / (2 * e)
    scale = np.abs(s0).max()
    assert np.abs(dSx[:, 0] + dSz[:, 2]).max() < 1e-5 * scale
    assert np.abs(dSx[:, 2] + dSz[:, 1] - g).max() < 1e-5 * scale
    eps = np.column_stack([dUx[:, 0], dUz[:, 1], dUz[:, 0] + dUx[:, 1]])
    assert np.abs(eps @ m.matrix.T - s0).max() < 1e-6 * scale
    # top surface traction free away from the load (the closed-form part at h - z = 0)
    xt = np.array([-2.0, -1.3, -0.5, -0.01, 1e-4, 0.2, 1.9, 2.0])
    top = sol.stress(np.column_stack([xt, np.full_like(xt, h)]))
    assert np.abs(top[:, 1:]).max() < 1e-11
    # roller walls
    zw = np.linspace(0, h, 7)
    for xw in (-L / 2, L / 2):
        p = np.column_stack([np.full_like(zw, xw), zw])
        assert np.abs(sol.stress(p)[:, 2]).max() < 1e-14
        assert np.abs(sol.displacement(p)[:, 0]).max() < 1e-14
    # Winkler floor: sxz = kt ux, szz = kn uz
    xf = np.linspace(-L / 2, L / 2, 9)
    u = sol.displacement(np.column_stack([xf, 0 * xf]))
    tr = sol.floor_traction(xf)
    assert np.abs(tr[:, 0] - kt * u[:, 0]).max() < 1e-13
    assert np.abs(tr[:, 1] - kn * u[:, 1]).max() < 1e-13


def test_rigid_floor_displacement_vanishes():
    for floor in ("rigid", "frictionless"):
        sol = series.solve(Slab(3.0, 1.0, ORTHO, FLOORS[floor]), PointForce(1.0, 60.0))
        x = np.linspace(-1.5, 1.5, 13)
        u = sol.displacement(np.column_stack([x, 0 * x]))
        assert np.abs(u[:, 1]).max() < 1e-14
        if floor == "rigid":
            assert np.abs(u[:, 0]).max() < 1e-14
        else:
            assert np.abs(u[:, 0]).max() > 1e-2  # it does slide


# ----------------------------------------------------------------------------- convergence
def test_floor_stress_converges_exponentially_with_modes():
    """The truncation error of the floor stress falls like exp(-pi h Re(lambda) N / L)."""
    s = Slab(4.0, 1.0, ISO, Floor.rigid())
    f = PointForce(1.0, 70.0)
    x = np.linspace(-2.0, 2.0, 41)
    ref = series.solve(s, f, rtol=1e-15).floor_stress(x)
    Ns = np.arange(8, 37, 4)
    err = np.array([np.abs(series.floor_stress(s, f, x, n_modes=N) - ref).max() for N in Ns])
    slope = -np.polyfit(Ns, np.log(err), 1)[0]
    rate = math.pi * 1.0 / 4.0  # Re(lambda) = 1 for an isotropic material
    assert 0.85 * rate < slope < 1.05 * rate
    assert err[-1] < 1e-11


@pytest.mark.parametrize("material", ["iso", "lattice"])
def test_automatic_mode_count_meets_rtol(material):
    m = ISO if material == "iso" else lattice(1e-3)
    s = Slab(4.0, 1.0, m, Floor.rigid())
    f = PointForce(1.0, 70.0)
    x = np.linspace(-2.0, 2.0, 81)
    ref = series.solve(s, f, rtol=1e-15)
    peak = np.abs(ref.floor_stress(x)).max()
    last = 0
    for rtol in (1e-3, 1e-6, 1e-10):
        sol = series.solve(s, f, rtol=rtol)
        assert sol.n_modes > last
        last = sol.n_modes
        assert sol.truncation_bound <= rtol
        assert np.abs(sol.floor_stress(x) - ref.floor_stress(x)).max() <= rtol * peak
    assert ref.truncation_bound <= 1e-15


# ----------------------------------------------------------------------------- symmetry
def test_left_right_symmetry_for_a_vertical_force():
    sol = series.solve(Slab(4.0, 1.0, ORTHO, Floor.winkler(3.0, 1.0)), PointForce(2.0, 90.0))
    x = np.linspace(0.0, 2.0, 21)
    t, tm = sol.floor_traction(x), sol.floor_traction(-x)
    assert np.abs(t[:, 1] - tm[:, 1]).max() <= 1e-15 * np.abs(t[:, 1]).max()
    assert np.abs(t[:, 0] + tm[:, 0]).max() <= 1e-15 * np.abs(t[:, 1]).max()
    pts = np.column_stack([x, np.full_like(x, 0.6)])
    a, b = sol.stress(pts), sol.stress(pts * [-1, 1])
    assert np.abs(a[:, :2] - b[:, :2]).max() < 1e-14 and np.abs(a[:, 2] + b[:, 2]).max() < 1e-14


@pytest.mark.parametrize("angle", [30.0, 60.0, 85.0])
def test_mirror_symmetry_angle_and_its_supplement(angle):
    """sigma_zz(x) at angle a equals sigma_zz(-x) at 180 - a; sigma_xz flips sign."""
    s = Slab(4.0, 1.0, ORTHO, FLOORS["substrate"])
    x = np.linspace(-2.0, 2.0, 41)
    a = series.floor_traction(s, PointForce(1.0, angle), x)
    b = series.floor_traction(s, PointForce(1.0, 180.0 - angle), -x)
    assert np.abs(a[:, 1] - b[:, 1]).max() < 1e-14
    assert np.abs(a[:, 0] + b[:, 0]).max() < 1e-14
    assert np.abs(a[:, 1] - a[::-1, 1]).max() > 1e-3  # an oblique force is not symmetric


# ----------------------------------------------------------------------------- limits
def test_winkler_tends_to_rigid_and_frictionless_at_first_order():
    L, h = 4.0, 1.0
    f = PointForce(1.0, 70.0)
    x = np.linspace(-2.0, 2.0, 41)
    for kt_factor, limit in ((1.0, Floor.rigid()), (0.0, Floor.frictionless())):
        ref = series.floor_traction(Slab(L, h, ISO, limit), f, x)
        errs = []
        for kn in (1e3, 1e4, 1e5, 1e6):
            w = series.floor_traction(Slab(L, h, ISO, Floor.winkler(kn, kt_factor * kn)), f, x)
            errs.append(np.abs(w - ref).max())
        ratios = np.array(errs[:-1]) / np.array(errs[1:])
        assert np.all((ratios > 9.5) & (ratios < 10.5)), ratios  # error ~ C66/(kn h)
        assert errs[-1] < 1e-5


@pytest.mark.parametrize("angle", [90.0, 60.0])
def test_substrate_of_own_material_is_a_thicker_slab(angle):
    """Slab h on a substrate of its own material (depth D, rigid base) == a slab h + D on
    a rigid floor; the interface z = 0 is the thick slab's z = D."""
    h, D, L = 1.0, 0.7, 4.0
    f = PointForce(1.0, angle)
    for m in (ISO, ORTHO):
        sub = series.solve(Slab(L, h, m, Floor.substrate(m, D)), f)
        thick = series.solve(Slab(L, h + D, m, Floor.rigid()), f)
        x = np.linspace(-L / 2, L / 2, 41)
        a = sub.floor_traction(x)
        b = thick.stress(np.column_stack([x, np.full_like(x, D)]))[:, [2, 1]]
        assert np.abs(a - b).max() < 1e-12
        pts = np.column_stack([x, np.full_like(x, 0.5)])
        assert np.abs(sub.stress(pts) - thick.stress(pts + [0, D])).max() < 1e-12
        assert np.abs(sub.displacement(pts) - thick.displacement(pts + [0, D])).max() < 1e-12


def test_stiff_substrate_tends_to_rigid_floor():
    L, h = 4.0, 1.0
    f = PointForce(1.0, 60.0)
    x = np.linspace(-2.0, 2.0, 21)
    ref = series.floor_traction(Slab(L, h, ISO, Floor.rigid()), f, x)
    errs = [
        np.abs(series.floor_traction(Slab(L, h, ISO, Floor.substrate(Material.isotropic(E, 0.3), 0.5)), f, x) - ref).max()
        for E in (1e2, 1e3, 1e4)
    ]
    assert 9 < errs[0] / errs[1] < 11 and 9 < errs[1] / errs[2] < 11


def test_near_isostatic_lattice_is_double_peaked_at_h_over_sqrt3():
    """K1/K2 -> 0: the floor response splits into two peaks that approach the
    characteristics x = +-h/sqrt(3) of the oblique bonds."""
    h = 1.0
    errs = []
    for K1 in (1e-2, 1e-3, 1e-4):
        sol = series.solve(Slab(4.0, h, lattice(K1), Floor.rigid()), PointForce(1.0, 90.0))
        res = minimize_scalar(lambda x: sol.floor_stress([x])[0], bounds=(0.3, 0.9), method="bounded",
                              options={"xatol": 1e-10})
        xp = res.x
        centre = sol.floor_stress([0.0])[0]
        left = sol.floor_stress([-xp])[0]
        assert abs(left - res.fun) < 1e-12 * abs(res.fun)  # the mirror peak
        assert abs(centre) < 0.01 * abs(res.fun)  # double-peaked: little load right below
        errs.append(abs(xp - h / math.sqrt(3)))
    errs = np.array(errs)
    ratios = errs[:-1] / errs[1:]
    assert np.all((ratios > 8) & (ratios < 12)), errs  # offset ~ K1/K2
    assert errs[-1] < 1e-4


def test_lattice_force_along_a_bond_goes_to_one_characteristic():
    """A force at 60 degrees points along the oblique bonds: near the isostatic limit the
    floor sees a single peak at x = h/tan(60) = h/sqrt(3)."""
    errs, others = [], []
    for K1 in (1e-2, 1e-3):
        sol = series.solve(Slab(4.0, 1.0, lattice(K1), Floor.rigid()), PointForce(1.0, 60.0))
        res = minimize_scalar(lambda x: sol.floor_stress([x])[0], bounds=(0.3, 0.9), method="bounded",
                              options={"xatol": 1e-10})
        others.append(abs(sol.floor_stress([-res.x])[0]) / abs(res.fun))  # other characteristic
        errs.append(abs(res.x - 1 / math.sqrt(3)))
    assert errs[1] < 1e-5 and errs[0] > 10 * errs[1]
    assert others[1] < 2e-3 and others[0] > 5 * others[1]


# ----------------------------------------------------------------------------- stability
@pytest.mark.parametrize("aspect", [1.0, 5.0, 50.0])
@pytest.mark.parametrize(
    "floor",
    [Floor.rigid(), Floor.frictionless(), Floor.winkler(1e-12, 1e-12), Floor.winkler(1e12, 1e12), Floor.winkler(1e12, 0.0)],
    ids=["rigid", "frictionless", "soft-winkler", "stiff-winkler", "stiff-winkler-kt0"],
)
def test_extremes_are_finite_and_balanced(aspect, floor):
    h = 1.0
    L = aspect * h
    f = PointForce(1.0, 60.0)
    sol = series.solve(Slab(L, h, ISO, floor), f)
    xq, wq = gauss(-L / 2, L / 2, 600)
    szz = sol.floor_stress(xq)
    assert np.all(np.isfinite(szz))
    assert abs(wq @ szz - f.fz) < 1e-12
    if floor.kind == "winkler" and floor.kn < 1:  # a floating slab: the uniform mode only
        assert np.abs(szz - f.fz / L).max() < 1e-5 * abs(f.fz / L)
    pts = np.column_stack([np.linspace(-L / 2, L / 2, 11), np.linspace(0, 0.99 * h, 11)])
    assert np.all(np.isfinite(sol.stress(pts))) and np.all(np.isfinite(sol.displacement(pts)))


def test_no_overflow_at_short_wavelengths():
    """Thousands of modes (k h up to ~1e4) on a tall slab: scaled exponentials, no
    overflow or NaN, and the extra modes change nothing."""
    s = Slab(1.0, 2.0, ORTHO, FLOORS["substrate"])
    f = PointForce(1.0, 60.0)
    pts = np.array([[0.1, 0.0], [0.4, 1.0], [-0.2, 1.9], [0.0, 1.999]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow RuntimeWarning fails the test
        a = series.solve(s, f)
        b = series.solve(s, f, n_modes=4000)
        assert a.n_modes < 100
        assert np.abs(a.stress(pts) - b.stress(pts)).max() < 1e-12 * np.abs(a.stress(pts)).max()
        assert np.abs(a.displacement(pts) - b.displacement(pts)).max() < 1e-12 * np.abs(a.displacement(pts)).max()


def test_too_many_modes_warns(monkeypatch):
    """When MAX_MODES cannot reach rtol the series says so instead of failing silently."""
    monkeypatch.setattr(series, "MAX_MODES", 1000)
    with pytest.warns(series.SeriesAccuracyWarning, match="not reached"):
        sol = series.solve(Slab(4.0, 1.0, lattice(1e-4), Floor.rigid()), PointForce())
    assert sol.n_modes == 1000 and sol.truncation_bound > 1e-12
    assert np.all(np.isfinite(sol.floor_stress(np.linspace(-2, 2, 11))))


# ----------------------------------------------------------------------------- bad input
def test_bad_input_is_refused():
    s = Slab(4.0, 1.0, ISO)
    f = PointForce()
    with pytest.raises(ValueError, match="roller"):
        series.floor_stress(Slab(4.0, 1.0, ISO, walls="clamped"), f, [0.0])
    with pytest.raises(ValueError, match="roller"):
        series.solve(Slab(4.0, 1.0, ISO, walls="free"), f)
    with pytest.raises(ValueError, match=r"x must lie in \[-L/2, L/2\]"):
        series.floor_stress(s, f, [0.0, 2.5])
    with pytest.raises(ValueError, match="x must contain only finite"):
        series.floor_stress(s, f, [np.nan])
    with pytest.raises(ValueError, match="x must be a 1-D"):
        series.floor_stress(s, f, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="points must have shape"):
        series.stress(s, f, np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"z must lie in \[0, h\]"):
        series.stress(s, f, [[0.0, 1.5]])
    with pytest.raises(ValueError, match=r"z must lie in \[0, h\]"):
        series.displacement(s, f, [[0.0, -0.1]])
    with pytest.raises(ValueError, match="load point"):
        series.stress(s, f, [[0.0, 1.0]])
    with pytest.raises(ValueError, match="rtol"):
        series.solve(s, f, rtol=0.0)
    with pytest.raises(ValueError, match="rtol"):
        series.solve(s, f, rtol=float("nan"))
    with pytest.raises(ValueError, match="n_modes"):
        series.solve(s, f, n_modes=-1)
    with pytest.raises(ValueError, match="n_modes"):
        series.solve(s, f, n_modes=2.5)
    with pytest.raises(ValueError, match="slab must be"):
        series.solve("slab", f)
    with pytest.raises(ValueError, match="force must be"):
        series.solve(s, 1.0)
