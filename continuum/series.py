r"""Semi-analytical (Fourier/modal) reference solution for a slab with roller side walls.

This is the project's own reference: every finite-element answer of :mod:`continuum.solve`
can be checked against it.  It is exact up to the truncation of one rapidly converging
Fourier series, whose length is chosen automatically for a requested tolerance.

Problem
-------
A slab ``-L/2 <= x <= L/2``, ``0 <= z <= h`` of orthotropic plane-strain stiffness
(:class:`~continuum.material.Material`; Voigt ``xx, zz, xz`` with engineering shear)::

    sxx = C11 ux,x + C12 uz,z      szz = C12 ux,x + C22 uz,z      sxz = C66 (ux,z + uz,x)

in equilibrium ``sxx,x + sxz,z = 0``, ``sxz,x + szz,z = g_z`` (``g_z = slab.gravity``,
weight per unit area, acting in ``-z``), loaded at the top by the point force ``(fx, fz)``
at ``(0, h)``: ``sxz(x, h) = fx delta(x)``, ``szz(x, h) = fz delta(x)`` (``fz < 0`` pushes
down; tension positive, so the floor sees ``szz < 0``).  Roller walls: ``ux = 0`` and
``sxz = 0`` at ``x = +-L/2``.  Floors at ``z = 0``:

- rigid: ``ux = uz = 0``;
- frictionless: ``uz = 0``, ``sxz = 0``;
- Winkler: the floor pushes on the slab with ``-(kt ux, kn uz)``, i.e. ``sxz = kt ux``,
  ``szz = kn uz`` at ``z = 0``;
- substrate: a layer ``-depth <= z <= 0`` of ``floor.material``, bonded to the slab
  (``u`` and ``(sxz, szz)`` continuous at ``z = 0``), on a rigid no-slip base at
  ``z = -depth``; the roller walls extend through it and it carries no gravity (the
  body force acts on the slab only).

Fourier modes
-------------
Roller walls are mirror planes, so the response is an exact sum of modes ``k = pi nu / L``
(``nu = 0, 1, 2, ...``), each satisfying ``ux = 0`` and ``sxz = 0`` at ``x = +-L/2``:

- even ``nu = 2n`` (symmetric, driven by ``fz``)::

      ux = U sin kx,  uz = W cos kx,  sxx = P cos kx,  szz = S cos kx,  sxz = T sin kx

- odd ``nu = 2m + 1`` (antisymmetric, driven by ``fx``)::

      ux = U cos kx,  uz = W sin kx,  sxx = P sin kx,  szz = S sin kx,  sxz = T cos kx

On ``[-L/2, L/2]`` the point load is ``delta(x) = 1/L + (2/L) sum_n cos(2 pi n x/L)
= (2/L) sum_m cos(pi (2m+1) x/L)``: the modal load is constant in ``nu`` (``2/L``).
Substituting ``U -> -U, T -> -T`` maps the antisymmetric ODE onto the symmetric one, so
both use one operator.  With the scaled state ``Y = (kU, kW, T/Cr, S/Cr)``
(``Cr = C66`` of the slab, so that all four components are of one size) each mode obeys::

    dY/dz = k A Y,      A = [[0,           1, 1/c66, 0      ],
                             [-c12/c22,    0, 0,     1/c22  ],
                             [c11-c12²/c22,0, 0,     c12/c22],
                             [0,           0, -1,    0      ]]      (c = C/Cr)

and ``P = Cr [(c11 - c12²/c22) Y0 + (c12/c22) Y3]``.  The eigenvalues of ``A`` come in
pairs ``+-lambda``; ``lambda**2`` solves ``c22 c66 L² + (c12² + 2 c12 c66 - c11 c22) L
+ c11 c66 = 0``.  Isotropic: ``lambda = +-1``, each a *defective* double root; near the
isostatic lattice limit ``lambda -> +-i/sqrt(3) + O(sqrt(K1/K2))``.

Robust propagators (no eigenvector basis, no overflow)
------------------------------------------------------
``A`` is split by two ordered complex Schur factorisations, ``A Q- = Q- R-`` and
``A Q+ = Q+ R+``, ``Q+-`` orthonormal ``4x2`` bases of the decaying and growing invariant
subspaces and ``R+-`` ``2x2`` upper triangular.  Schur vectors stay orthonormal whether
or not the roots are repeated, so the isotropic (defective) case needs no special
treatment.  In a layer ``z_b <= z <= z_t``::

    Y(z) = Q- exp(k (z - z_b) R-) a + Q+ exp(k (z - z_t) R+) b

Both exponentials have arguments of non-positive real part everywhere in the layer, so
nothing overflows at any ``k h``.  For ``R = [[p, r], [0, q]]``::

    exp(tR) = [[e^{tp}, r (e^{tp} - e^{tq})/(p - q)], [0, e^{tq}]]

with the divided difference evaluated as ``t e^{t(p+q)/2} sinh(w)/w``, ``w = t (p-q)/2``,
by its Taylor series for ``|w| < 1/4`` (repeated or nearly repeated roots) and directly
otherwise; the closed-form sums below use the same split (a Taylor series in
``(p - q)/(p + q)`` below 3e-2, five terms).  Two rows of top traction, two rows of floor condition (and four continuity
rows per interface, for the substrate) give a ``4J x 4J`` system per mode (``J`` layers),
solved in one batched call.  Winkler rows are normalised, e.g.
``(Y3 - alpha Y1)/(1 + alpha)`` with ``alpha = kn/(k Cr)``, so ``kn -> 0`` and
``kn -> inf`` are both well conditioned.

Uniform mode and gravity (closed form)
--------------------------------------
For ``k = 0`` only ``uz(z)`` survives (``ux = 0`` by the walls), ``sxz = 0``::

    szz(z) = fz/L - g (h - z),   sxx = (C12/C22) szz,
    uz(z)  = uz(0) + [(fz/L - g h) z + g z²/2] / C22,

with ``uz(0) = 0`` (rigid, frictionless), ``szz(0)/kn`` (Winkler) or
``szz(0) depth / C22_sub`` (substrate).  Gravity enters only this mode.

The point-load singularity, summed in closed form
-------------------------------------------------
Near the load the modal amplitudes do not decay (``delta`` has flat Fourier
coefficients).  Each mode is therefore split into its *half-space* part, the response
of the semi-infinite body ``z < h`` to the same modal load,
``Y_hs = Q+ exp(-k (h - z) R+) b_hs`` with ``Q+[2:4] b_hs = load`` (independent of
``k``), and a *residual*, which is the floor's reflection and decays at least like
``exp(-k h Re(lambda_min))`` at every ``0 <= z <= h``.  The half-space parts of all modes
``nu >= 1`` are summed exactly: their ``nu``-dependence is ``e^{-nu w}`` (and
``nu e^{-nu w}`` from the triangular coupling, and ``1/nu`` for displacements) with
``w = (pi/L)(lambda (h - z) -+ i x)``, so each sum is a polylogarithm of integer order::

    sum_nu>=1 nu^p q^nu = Li_{-p}(q),  Li_1 = -log(1-q),  Li_{-p} = q A_p(q)/(1-q)^{p+1}

(``A_p`` Eulerian polynomials; even ``nu``: ``2^p Li_{-p}(q²)``; odd ``nu``: the rest).
This is the periodised (image-summed) anisotropic Flamant solution; with it, the stress
converges at the floor's exponential rate everywhere in the slab, including next to
the load (only the load point itself is singular and refused).

Truncation
----------
Modes ``nu = 1 .. N`` of the residual are kept.  ``N`` is the smallest for which a bound
on the remaining residual (computed amplitudes, then a geometric tail at the
asymptotic rate ``exp(-pi h Re(lambda_min)/L)`` per mode) is below
``rtol * (|F|/L + g h)``.  For a vertical force ``|F|/L + g h`` is the magnitude of the
mean floor stress, a lower bound of its peak, so ``rtol`` is relative to the peak.  Near the isostatic limit ``Re(lambda_min)`` is small
and ``N`` grows like ``sqrt(K2/K1)``; up to :data:`MAX_MODES` modes are used.

Accuracy and cost
-----------------
- Floor stress at the default ``rtol = 1e-12``: error against an ``rtol = 1e-15``
  solution below ``1e-15`` of the peak (isotropic, lattice ``K1/K2 = 1e-3``); force
  balance by quadrature to ``1e-14``.  ``truncation_bound`` overestimates the true error
  by ``10**2 .. 10**4`` (it is a bound, not an estimate).
- Bulk stress converges at the same rate everywhere, also next to the load; there the
  relative accuracy is about ``eps h / r`` (``r`` the distance to the load), the
  conditioning of a point ``z`` close to ``h`` given in absolute coordinates.
- Cost: the number of modes grows with ``L/h`` and, near the isostatic limit, as the
  response narrows (``K1/K2 -> 0``); ``stress`` at scattered points costs more than
  ``floor_stress`` (one propagator per mode and point).  A vertical force needs the even
  modes only (half the work).  Measured by ``python benchmarks/continuum.py --series``
  (results in ``benchmarks/results/continuum_series.txt``).

Units: any consistent set; stresses are force per unit length (2D), displacements
length, per the force given (the Green's function is linear in ``force.magnitude``).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from core import checks
from core.diagnostics import AccuracyWarning

from .load import PointForce
from .cosserat import CosseratMaterial
from .material import Material
from .slab import Slab

__all__ = [
    "SeriesSolution",
    "solve",
    "floor_stress",
    "floor_traction",
    "stress",
    "displacement",
    "DEFAULT_RTOL",
    "MAX_MODES",
    "WORK_MODES",
    "SeriesAccuracyWarning",
]

#: Default requested accuracy of the floor stress, relative to its peak.
DEFAULT_RTOL = 1e-12
#: Largest number of Fourier modes the automatic choice will use.
MAX_MODES = 400_000
#: Work budget: a slab whose predicted mode count (an overestimate, see :func:`solve`) exceeds
#: this is refused before any mode is solved (about L/h > 1e6 at the default rtol).
WORK_MODES = 100 * MAX_MODES
#: Work arrays are chunked to about this many (mode, point) entries.
_CHUNK = 250_000


class SeriesAccuracyWarning(AccuracyWarning):
    """The requested tolerance could not be met within :data:`MAX_MODES` modes."""


# ----------------------------------------------------------------------------- layers
@dataclass(frozen=True)
class _Layer:
    """One elastic layer's modal operator, scaled by the reference stiffness ``Cr``."""

    c11: float
    c22: float
    c12: float
    c66: float
    Qm: np.ndarray  # (4, 2) decaying invariant subspace (Re lambda < 0)
    Rm: np.ndarray  # (2, 2) upper triangular
    Qp: np.ndarray  # (4, 2) growing invariant subspace (Re lambda > 0)
    Rp: np.ndarray
    Ms: np.ndarray  # (3, 4): (P, S, T)/Cr = Ms @ Y
    sigma: float  # min Re lambda over the growing roots

    @classmethod
    def of(cls, m: Material, Cr: float) -> "_Layer":
        c11, c22, c12, c66 = m.C11 / Cr, m.C22 / Cr, m.C12 / Cr, m.C66 / Cr
        A = np.array(
            [
                [0.0, 1.0, 1.0 / c66, 0.0],
                [-c12 / c22, 0.0, 0.0, 1.0 / c22],
                [c11 - c12**2 / c22, 0.0, 0.0, c12 / c22],
                [0.0, 0.0, -1.0, 0.0],
            ]
        )
        Rm, Qm, nm = scipy.linalg.schur(A.astype(complex), output="complex", sort="lhp")
        Rp, Qp, npl = scipy.linalg.schur(A.astype(complex), output="complex", sort="rhp")
        if nm != 2 or npl != 2:  # pragma: no cover - excluded by positive definiteness
            raise ValueError(f"{m.label}: the modal operator has roots on the imaginary axis")
        Ms = np.array([[c11 - c12**2 / c22, 0, 0, c12 / c22], [0, 0, 0, 1.0], [0, 0, 1.0, 0]])
        sigma = float(min(Rp[0, 0].real, Rp[1, 1].real))
        return cls(c11, c22, c12, c66, Qm[:, :2], Rm[:2, :2], Qp[:, :2], Rp[:2, :2], Ms, sigma)


def _divdiff(p, q, t, ep=None, eq=None):
    """``(e^{tp} - e^{tq}) / (p - q)`` for complex scalars p, q and real array t, stably.

    ``ep, eq`` may pass in ``e^{tp}, e^{tq}`` already computed.
    """
    t = np.asarray(t, dtype=float)
    if ep is None:
        ep, eq = np.exp(p * t), np.exp(q * t)
    w = 0.5 * (p - q) * t
    small = np.abs(w) < 0.25
    if p != q:
        out = (ep - eq) / (p - q)
    else:
        out = np.zeros(t.shape, dtype=complex)
    if np.any(small):
        ts, ws = t[small], w[small]
        w2 = ws * ws
        sinhc = 1 + w2 / 6 * (1 + w2 / 20 * (1 + w2 / 42 * (1 + w2 / 72 * (1 + w2 / 110))))
        out[small] = ts * np.exp(0.5 * (p + q) * ts) * sinhc
    return out


def _expm_apply(R, t, c0, c1):
    """``exp(t R) @ (c0, c1)`` for upper-triangular 2x2 ``R``; broadcasting arrays."""
    p, q, r = R[0, 0], R[1, 1], R[0, 1]
    ep, eq = np.exp(p * t), np.exp(q * t)
    return ep * c0 + r * _divdiff(p, q, t, ep, eq) * c1, eq * c1


def _expm_tri(R, t):
    """``exp(t R)`` for upper-triangular 2x2 ``R`` and real array ``t`` -> (..., 2, 2)."""
    t = np.asarray(t, dtype=float)
    out = np.zeros(t.shape + (2, 2), dtype=complex)
    out[..., 0, 0] = np.exp(R[0, 0] * t)
    out[..., 1, 1] = np.exp(R[1, 1] * t)
    out[..., 0, 1] = R[0, 1] * _divdiff(R[0, 0], R[1, 1], t)
    return out


# ----------------------------------------------------------------------------- polylogs
def _eulerian(n):
    """Coefficients of the Eulerian polynomial ``A_n`` (``A_0 = A_1 = 1``)."""
    row = [1]
    for m in range(1, n + 1):
        new = [0] * m
        for j in range(m):
            a = (j + 1) * row[j] if j < len(row) else 0
            b = (m - j) * row[j - 1] if 0 < j <= len(row) else 0
            new[j] = a + b
        row = new
    return row


_EULER = [_eulerian(n) for n in range(12)]


def _li(p, q, omq):
    """``sum_{nu>=1} nu^p q^nu`` (``Li_{-p}(q)``) for integer ``p >= -1``; ``omq = 1 - q``."""
    if p == -1:
        return -np.log(omq)
    poly = np.zeros_like(q)
    for c in reversed(_EULER[p]):
        poly = poly * q + c
    return q * poly / omq ** (p + 1)


def _family_sum(p, w, parity):
    """``sum nu^p e^{-nu w}`` over even (``parity=0``, ``nu >= 2``) or odd ``nu``."""
    q = np.exp(-w)
    omq = -np.expm1(-w)
    q2 = np.exp(-2 * w)
    omq2 = -np.expm1(-2 * w)
    even = 2.0**p * _li(p, q2, omq2)
    if parity == 0:
        return even
    return _li(p, q, omq) - even


def _trig_sums(p, lam, d, x, kappa, parity):
    """Family sums of ``nu^p e^{-nu kappa lam d}`` times ``cos`` and ``sin(nu kappa x)``."""
    fp = _family_sum(p, kappa * (lam * d - 1j * x), parity)
    fm = _family_sum(p, kappa * (lam * d + 1j * x), parity)
    return 0.5 * (fp + fm), (fp - fm) / 2j


def _trig_divdiff_sums(p, a, b, d, x, kappa, parity):
    """Family sums of ``nu^p (e^{-nu kappa a d} - e^{-nu kappa b d})/(a - b)`` x cos, sin."""
    m, delta = 0.5 * (a + b), 0.5 * (a - b)
    if abs(delta) < 3e-2 * abs(m):
        # Taylor in delta about m: sum_i G^{(2i+1)}(m) delta^{2i} / (2i+1)!, with
        # d/da acting on each term as -nu kappa d.
        cs = np.zeros(np.broadcast(d, x).shape, dtype=complex)
        sn = np.zeros_like(cs)
        for i in range(5):  # truncation ~ (delta/m)^10 < 1e-15
            j = 2 * i + 1
            c, s = _trig_sums(p + j, m, d, x, kappa, parity)
            f = (-kappa * d) ** j * delta ** (2 * i) / math.factorial(j)
            cs = cs + f * c
            sn = sn + f * s
        return cs, sn
    ca, sa = _trig_sums(p, a, d, x, kappa, parity)
    cb, sb = _trig_sums(p, b, d, x, kappa, parity)
    return (ca - cb) / (a - b), (sa - sb) / (a - b)


# ----------------------------------------------------------------------------- solution
@dataclass
class SeriesSolution:
    """Modal solution of a slab with roller walls; evaluate it with the methods.

    Attributes
    ----------
    slab, force :
        The problem solved.
    n_modes : int
        Fourier modes ``k = pi nu / L``, ``nu = 1 .. n_modes``, kept in the residual
        series (``nu = 0`` and the singular half-space part are exact).
    truncation_bound : float
        Bound on the truncation error of any stress component anywhere in the slab
        (the discarded computed modes plus a geometric tail at the asymptotic rate),
        relative to ``|F|/L + g h`` (for a vertical force the mean floor stress, a
        lower bound of its peak).
    info : dict
        Provenance: method, rtol, n_modes, truncation bound, decay rate, timings (s).
    """

    slab: Slab
    force: PointForce
    n_modes: int
    truncation_bound: float
    info: dict = field(default_factory=dict)
    # internals
    _layers: tuple = field(default=(), repr=False)
    _Cr: float = field(default=1.0, repr=False)
    _nu: np.ndarray = field(default=None, repr=False)  # (N,) loaded mode numbers
    _a: np.ndarray = field(default=None, repr=False)  # (N, 2) slab decaying coefficients (residual)
    _b: np.ndarray = field(default=None, repr=False)  # (N, 2) slab growing coefficients (residual)
    _bhs: tuple = field(default=(), repr=False)  # (b_hs even, b_hs odd), (2,) each
    _w0: float = field(default=0.0, repr=False)  # floor displacement of the uniform mode

    def __repr__(self):
        # one line, not the dataclass's fields (the internals are mode arrays)
        sl, f = self.slab, self.force
        return (f"SeriesSolution(slab {sl.width:g} x {sl.height:g}, {sl.material.label}, floor {sl.floor.kind}, "
                f"walls {sl.walls}" + (f", gravity {sl.gravity:g} per unit area" if sl.gravity else "")
                + f"; force {f.magnitude:g} at {f.angle:g} deg; floor force {self.floor_force:.6g}; "
                f"Fourier series, {self.n_modes} modes, truncation bound {self.truncation_bound:.2g})")

    # ---------------------------------------------------------------- public
    def floor_stress(self, x) -> np.ndarray:
        """``sigma_zz(x, 0)`` at the floor, shape ``(n,)`` (negative: pressing down); a
        scalar ``x`` gives a 0-d array, as the FE solution's ``floor_stress`` does.

        For a substrate floor this is the slab/substrate interface ``z = 0``.
        ``x`` in ``[-L/2, L/2]``, measured from the load.
        """
        scalar = np.ndim(x) == 0
        x = self._check_x(x)
        pts = np.column_stack([x, np.zeros_like(x)])
        out = self._fields(pts, want_stress=True)[:, 1]
        return out.reshape(()) if scalar else out

    @property
    def floor_force(self) -> float:
        """``int sigma_zz(x, 0) dx`` over the floor (negative: the slab presses on it), the
        uniform mode's ``L (f_z/L - g h)`` exactly: every other mode, and the summed
        half-space part, is a cosine or sine of ``pi nu x / L`` (``nu >= 1``) that
        integrates to zero over ``[-L/2, L/2]``; ``fz`` the force's vertical component
        (negative down), ``g`` the body force per unit area."""
        return float(self.force.fz - self.slab.gravity * self.slab.width * self.slab.height)

    def floor_traction(self, x) -> np.ndarray:
        """``(sigma_xz, sigma_zz)`` at the floor, shape ``(n, 2)``.

        The slab pushes on the floor with ``(sigma_xz, sigma_zz)``: the floor exerts
        ``-(sigma_xz, sigma_zz)`` on the slab.
        """
        scalar = np.ndim(x) == 0
        x = self._check_x(x)
        pts = np.column_stack([x, np.zeros_like(x)])
        s = self._fields(pts, want_stress=True)
        return s[0, [2, 1]] if scalar else s[:, [2, 1]]

    def stress(self, points) -> np.ndarray:
        """Stress at ``points`` ``(n, 2)`` of the slab -> ``(n, 3)``: ``sxx, szz, sxz``.

        Points ``(x, z)`` with ``|x| <= L/2``, ``0 <= z <= h``, anywhere except the load
        point itself; the top surface is allowed (traction free off the load).  Converges
        at the floor's rate everywhere (the point-load singularity is summed in closed
        form); next to the load the relative accuracy is about ``eps h / r``.
        """
        return self._fields(self._check_points(points), want_stress=True)

    def displacement(self, points) -> np.ndarray:
        """Displacement ``(ux, uz)`` at ``points`` ``(n, 2)`` -> ``(n, 2)``."""
        return self._fields(self._check_points(points), want_stress=False)

    # ---------------------------------------------------------------- checks
    def _check_x(self, x):
        x = checks.finite_array("x", x)
        if x.ndim == 0:
            x = x.reshape(1)
        if x.ndim != 1:
            raise ValueError(f"x must be a 1-D array of positions, got shape {x.shape}")
        half = 0.5 * self.slab.width
        if np.any(np.abs(x) > half * (1 + 1e-12)):
            raise ValueError(f"x must lie in [-L/2, L/2] = [{-half:g}, {half:g}]")
        return np.clip(x, -half, half)

    def _check_points(self, points):
        pts = checks.finite_array("points", points, shape=(None, 2))
        half, h = 0.5 * self.slab.width, self.slab.height
        if np.any(np.abs(pts[:, 0]) > half * (1 + 1e-12)):
            raise ValueError(f"points: x must lie in [-L/2, L/2] = [{-half:g}, {half:g}]")
        if np.any(pts[:, 1] < -1e-12 * h) or np.any(pts[:, 1] > h * (1 + 1e-12)):
            raise ValueError(f"points: z must lie in [0, h] = [0, {h:g}] (the slab)")
        pts = np.column_stack([np.clip(pts[:, 0], -half, half), np.clip(pts[:, 1], 0.0, h)])
        r = np.hypot(pts[:, 0], h - pts[:, 1])
        if np.any(r <= 1e-12 * h):
            raise ValueError("points: the load point (0, h) itself is singular; evaluate near it instead")
        return pts

    # ---------------------------------------------------------------- evaluation
    def _fields(self, pts, want_stress):
        slab, f = self.slab, self.force
        L, h, g = slab.width, slab.height, slab.gravity
        m = slab.material
        x, z = pts[:, 0], pts[:, 1]
        n = len(x)
        nout = 3 if want_stress else 2
        out = np.zeros((n, nout))
        # uniform mode (closed form)
        s0 = f.fz / L - g * (h - z)
        if want_stress:
            out[:, 0] += m.C12 / m.C22 * s0
            out[:, 1] += s0
        else:
            out[:, 1] += self._w0 + ((f.fz / L - g * h) * z + 0.5 * g * z * z) / m.C22
        # singular half-space part of all modes nu >= 1 (closed form)
        out += self._halfspace(x, h - z, want_stress)
        # residual modes
        if len(self._nu) > 0:
            out += self._residual(x, z, want_stress)
        return out

    def _halfspace(self, x, d, want_stress):
        lay, Cr = self._layers[0], self._Cr
        L = self.slab.width
        kappa = math.pi / L
        Q, R = lay.Qp, lay.Rp
        a, b, r = R[0, 0], R[1, 1], R[0, 1]
        out = np.zeros((len(x), 3 if want_stress else 2))
        if want_stress:
            M = Cr * (lay.Ms @ Q)  # (3, 2)
            p = 0
            # channels: P, S, T ; even: cos, cos, sin ; odd: sin, sin, -cos
            trig_of = {0: ((0, 1), (0, 1), (1, 1)), 1: ((1, 1), (1, 1), (0, -1))}
        else:
            M = Q[:2, :] * (L / math.pi)  # U, W per 1/nu
            p = -1
            # even: U sin, W cos ; odd: -U cos, W sin
            trig_of = {0: ((1, 1), (0, 1)), 1: ((0, -1), (1, 1))}
        for parity in (0, 1):
            bh = self._bhs[parity]
            if not np.any(bh):
                continue
            Va = M[:, 0] * bh[0]
            Vb = M[:, 1] * bh[1]
            Vr = M[:, 0] * (r * bh[1])
            ca, sa = _trig_sums(p, a, d, x, kappa, parity)
            cb, sb = _trig_sums(p, b, d, x, kappa, parity)
            cr, sr = _trig_divdiff_sums(p, a, b, d, x, kappa, parity)
            sums = ((ca, sa), (cb, sb), (cr, sr))
            for ch, (t, sign) in enumerate(trig_of[parity]):
                tot = Va[ch] * sums[0][t] + Vb[ch] * sums[1][t] + Vr[ch] * sums[2][t]
                out[:, ch] += sign * tot.real
        return out

    def _residual(self, x, z, want_stress):
        lay, Cr = self._layers[0], self._Cr
        h, L = self.slab.height, self.slab.width
        nu = self._nu
        k = nu * (math.pi / L)
        N = len(nu)
        odd = nu % 2 == 1
        if want_stress:
            Mm, Mp = Cr * (lay.Ms @ lay.Qm), Cr * (lay.Ms @ lay.Qp)
            scale = np.ones(N)
            chans = ((0, 0, 1), (1, 0, 1), (2, 1, -1))  # (row of M, even-mode trig 0=cos 1=sin, odd sign)
        else:
            Mm, Mp = lay.Qm[:2, :], lay.Qp[:2, :]
            scale = 1.0 / k
            chans = ((0, 1, -1), (1, 0, 1))
        nch = len(chans)
        # cos/sin coefficient of each channel: even modes take trig et, odd modes the other
        # trig with sign osign (the U -> -U, T -> -T map of the antisymmetric family)
        wcos = np.array([np.where(odd, 0.0, 1.0) if et == 0 else np.where(odd, osign, 0.0) for _, et, osign in chans]).T
        wsin = np.array([np.where(odd, osign, 0.0) if et == 0 else np.where(odd, 0.0, 1.0) for _, et, osign in chans]).T
        rows = [row for row, _, _ in chans]
        a0, a1, b0, b1 = self._a[:, :1], self._a[:, 1:], self._b[:, :1], self._b[:, 1:]

        def amplitudes(zz):  # (N, len(zz), nch) real modal amplitudes at heights zz
            c0, c1 = _expm_apply(lay.Rm, k[:, None] * zz[None, :], a0, a1)
            d0, d1 = _expm_apply(lay.Rp, k[:, None] * (zz[None, :] - h), b0, b1)
            amp = (Mm[rows, 0][:, None, None] * c0 + Mm[rows, 1][:, None, None] * c1
                   + Mp[rows, 0][:, None, None] * d0 + Mp[rows, 1][:, None, None] * d1).real
            return np.moveaxis(amp, 0, -1) * scale[:, None, None]

        out = np.zeros((len(x), nch))
        step = max(1, _CHUNK // max(N, 1))
        uz, inv = np.unique(z, return_inverse=True)
        if len(uz) <= 16:  # a few rows of points (the floor): one amplitude vector per row
            for iz in range(len(uz)):
                amp = amplitudes(uz[iz:iz + 1])[:, 0, :]  # (N, nch)
                ccos, csin = amp * wcos, amp * wsin
                idx = np.nonzero(inv == iz)[0]
                for j0 in range(0, len(idx), step):
                    sel = idx[j0:j0 + step]
                    kx = np.outer(x[sel], k)
                    out[sel] = np.cos(kx) @ ccos + np.sin(kx) @ csin
            return out
        for i0 in range(0, len(x), step):  # scattered points
            xs, zs = x[i0:i0 + step], z[i0:i0 + step]
            amp = amplitudes(zs)  # (N, m, nch)
            kx = k[:, None] * xs[None, :]
            cos, sin = np.cos(kx)[..., None], np.sin(kx)[..., None]
            out[i0:i0 + step] = np.sum(amp * (cos * wcos[:, None, :] + sin * wsin[:, None, :]), axis=0)
        return out


# ----------------------------------------------------------------------------- solve
def _floor_rows(slab, k, Cr):
    """Floor condition rows ``B @ Y(0) = 0`` per mode, shape (N, 2, 4)."""
    fl = slab.floor
    N = len(k)
    B = np.zeros((N, 2, 4))
    if fl.kind in ("rigid", "substrate"):
        B[:, 0, 0] = 1.0
        B[:, 1, 1] = 1.0
    elif fl.kind == "frictionless":
        B[:, 0, 2] = 1.0
        B[:, 1, 1] = 1.0
    else:  # winkler: T = kt U, S = kn W  ->  Y2 = beta Y0, Y3 = alpha Y1
        beta = fl.kt / (k * Cr)
        alpha = fl.kn / (k * Cr)
        B[:, 0, 2] = 1.0 / (1 + beta)
        B[:, 0, 0] = -beta / (1 + beta)
        B[:, 1, 3] = 1.0 / (1 + alpha)
        B[:, 1, 1] = -alpha / (1 + alpha)
    return B


def _solve_modes(slab, layers, Cr, nu, bhs, subtract=True):
    """Residual coefficients ``(a, b)`` of the slab layer for modes ``nu`` (N,).

    Solved in chunks of modes so that memory stays bounded (a substrate mode is 8x8).
    """
    step = 16384
    if len(nu) <= step:
        return _solve_mode_chunk(slab, layers, Cr, nu, bhs, subtract)
    parts = [_solve_mode_chunk(slab, layers, Cr, nu[i:i + step], bhs, subtract) for i in range(0, len(nu), step)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _solve_mode_chunk(slab, layers, Cr, nu, bhs, subtract):
    L, h = slab.width, slab.height
    k = nu * (math.pi / L)
    N = len(k)
    sub = slab.floor.kind == "substrate"
    J = 2 if sub else 1
    M = np.zeros((N, 4 * J, 4 * J), dtype=complex)
    s0 = layers[0]
    # top traction rows (z = h)
    M[:, 0:2, 0:2] = s0.Qm[2:4, :] @ _expm_tri(s0.Rm, k * h)
    M[:, 0:2, 2:4] = s0.Qp[2:4, :]
    Ep = _expm_tri(s0.Rp, -k * h)
    Yb_a = np.broadcast_to(s0.Qm, (N, 4, 2))  # Y(0) from a
    Yb_b = s0.Qp @ Ep  # Y(0) from b
    if not sub:
        B = _floor_rows(slab, k, Cr)
        M[:, 2:4, 0:2] = B @ Yb_a
        M[:, 2:4, 2:4] = B @ Yb_b
    else:
        s1 = layers[1]
        D = slab.floor.depth
        M[:, 2:6, 0:2] = Yb_a
        M[:, 2:6, 2:4] = Yb_b
        M[:, 2:6, 4:6] = -(s1.Qm @ _expm_tri(s1.Rm, k * D))
        M[:, 2:6, 6:8] = -s1.Qp
        M[:, 6:8, 4:6] = s1.Qm[0:2, :]
        M[:, 6:8, 6:8] = s1.Qp[0:2, :] @ _expm_tri(s1.Rp, -k * D)
    # residual: b = b_hs + b'; the half-space part satisfies the top rows exactly
    bh = np.where((nu % 2 == 0)[:, None], bhs[0][None, :], bhs[1][None, :])
    if subtract:
        rhs = -np.einsum("nij,nj->ni", M[:, :, 2:4], bh)
        rhs[:, 0:2] = 0.0
    else:  # the full modal response to the top load (Q+[2:4] b_hs = load)
        rhs = np.zeros((N, 4 * J), dtype=complex)
        rhs[:, 0:2] = bh @ s0.Qp[2:4, :].T
    X = np.linalg.solve(M, rhs[..., None])[..., 0]
    return X[:, 0:2], X[:, 2:4]


def _mode_bound(layer, a, b, k, h, Cr):
    """Bound on a residual mode's stress amplitude anywhere in ``0 <= z <= h``."""
    grow = 1 + k * h * max(abs(layer.Rm[0, 1]), abs(layer.Rp[0, 1]))
    nm = np.linalg.norm(layer.Ms @ layer.Qm, 2) + 1.0
    npl = np.linalg.norm(layer.Ms @ layer.Qp, 2) + 1.0
    return Cr * grow * (nm * np.linalg.norm(a, axis=1) + npl * np.linalg.norm(b, axis=1))


def solve(
    slab: Slab, force: PointForce, *, rtol: float = DEFAULT_RTOL, n_modes=None, subtract_singular: bool = True
) -> SeriesSolution:
    """Build the modal solution of ``slab`` under ``force``.

    Parameters
    ----------
    slab : Slab
        Must have ``walls="roller"``; any floor kind.
    force : PointForce
        Applied at ``(0, h)``.
    rtol : float
        Requested truncation accuracy of the stress, relative to ``|F|/L + g h`` (a
        lower bound of the peak floor stress), in ``[1e-15, 1e-1]``.  Ignored when
        ``n_modes`` is given.
    n_modes : int, optional
        Keep exactly modes ``nu = 1 .. n_modes`` (``k = pi nu/L``) of the residual series.
    subtract_singular : bool
        True (default): sum the half-space part of every mode in closed form, so that
        stresses converge at the floor's rate everywhere.  False: plain modal sum, kept
        as an independent check; it converges like ``exp(-k (h - z) Re lambda)`` and so
        needs ``n_modes`` of order ``L/(h - z)`` at points below the top surface (the
        automatic mode count is then valid at the floor only).

    Returns
    -------
    SeriesSolution
    """
    t0 = time.perf_counter()
    if not isinstance(slab, Slab):
        raise ValueError(f"slab must be a continuum.Slab, got {type(slab).__name__}")
    if not isinstance(force, PointForce):
        raise ValueError(f"force must be a continuum.PointForce, got {type(force).__name__}")
    if slab.material.one_sided:
        raise ValueError(
            f"material {slab.material.label}: the series is linear elasticity; a one-sided material is "
            "nonlinear, use continuum.solve (finite elements, continuum.one_sided)")
    if isinstance(slab.material, CosseratMaterial):
        raise ValueError(f"material {slab.material.label}: the series is classical elasticity; a Cosserat "
                         "slab is solved by continuum.solve (finite elements, continuum.cosserat)")
    if slab.walls != "roller":
        raise ValueError(
            f"walls={slab.walls!r}: the Fourier series exists for roller walls only "
            "(walls='roller'); use continuum.solve (finite elements) for clamped or free walls"
        )
    for what, mat in (("slab.material", slab.material), ("slab.floor.material", slab.floor.material)):
        if mat is not None and mat.has_couplings:
            raise ValueError(
                f"{what} has couplings C16={mat.C16:g}, C26={mat.C26:g}: the Fourier series supports "
                "orthotropic materials (C16 = C26 = 0) only, whose response to a vertical force is "
                "mirror-symmetric mode by mode; use continuum.solve (finite elements) or "
                "material.orthotropic_part()"
            )
    rtol = checks.real("rtol", rtol, low=1e-15, high=0.1)
    if n_modes is not None:
        n_modes = checks.integer("n_modes", n_modes, low=0, high=MAX_MODES)
    if not isinstance(subtract_singular, (bool, np.bool_)):
        raise ValueError(f"subtract_singular must be True or False, got {subtract_singular!r}")

    L, h, g = slab.width, slab.height, slab.gravity
    Cr = slab.material.C66
    layers = [_Layer.of(slab.material, Cr)]
    if slab.floor.kind == "substrate":
        layers.append(_Layer.of(slab.floor.material, Cr))
    s0 = layers[0]
    # half-space coefficients for the modal loads (T, S)/Cr at the top
    B0 = np.linalg.inv(s0.Qp[2:4, :])
    bhs = (B0 @ np.array([0.0, 2 * force.fz / L]) / Cr, B0 @ np.array([-2 * force.fx / L, 0.0]) / Cr)

    kappa = math.pi / L
    rate = kappa * h * s0.sigma  # asymptotic decay per unit nu of the residual at the floor
    scale = abs(force.magnitude) / L + g * h
    active_family = (bool(np.any(bhs[0])), bool(np.any(bhs[1])))  # even (fz), odd (fx)
    rho = math.exp(-rate)

    def modes_upto(nmax):
        """Residual coefficients of the loaded modes nu <= nmax, and per-nu bounds."""
        nu_all = np.arange(1, nmax + 1)
        act = np.where(nu_all % 2 == 0, active_family[0], active_family[1])
        nu_act = nu_all[act].astype(float)
        a_, b_ = _solve_modes(slab, layers, Cr, nu_act, bhs, subtract_singular)
        A_ = np.zeros(nmax)
        A_[act] = _mode_bound(s0, a_, b_, nu_act * kappa, h, Cr)
        tail = np.cumsum(A_[::-1])[::-1]  # tail[i] = sum_{j >= i} A_j
        # after[i]: bound on what is left out when nu <= i is kept (geometric beyond nmax)
        after = np.append(tail, 0.0) + A_[-4:].max() * rho / (1 - rho) * 2.0
        return nu_act, a_, b_, after

    if n_modes is None:
        target = rtol * scale
        # decay exp(-rate nu) times a polynomial prefactor; the margin is checked below
        need = (math.log(1 / rtol) + math.log1p(L / h) + math.log1p(1 / rate) + 10) / rate if rate > 0 else math.inf
        if not need <= WORK_MODES:
            # the work budget, before anything is allocated: the modes a slab this wide needs
            # (this count overestimates the modes used about tenfold) cannot be summed
            raise ValueError(
                f"slab.width: L/h = {L / h:.3g} needs about {need:.3g} Fourier modes for rtol={rtol:g} "
                f"(decay {rate:.3g} per mode), beyond the series' budget of {WORK_MODES:.3g}: make the slab "
                "narrower (the response is confined to a few h around the load), or raise rtol")
        nmax = int(math.ceil(need))
        nmax = max(16, min(nmax, MAX_MODES))
        while True:
            nu, a, b, after = modes_upto(nmax)
            if after[-1] <= target or nmax >= MAX_MODES:
                break
            nmax = min(int(1.5 * nmax), MAX_MODES)
        ok = np.nonzero(after <= target)[0]
        if len(ok) == 0:
            N = nmax
            warnings.warn(
                f"series: rtol={rtol:g} not reached with {MAX_MODES} modes "
                f"(truncation bound {after[-1] / scale:.2e}): the material is so close to singular "
                f"(min Re lambda = {s0.sigma:.2e}) that the floor response is narrower than the "
                "shortest wavelength kept; pass n_modes, or use a larger K1/K2",
                SeriesAccuracyWarning,
                stacklevel=2,
            )
        else:
            N = int(ok[0])
    else:
        N = n_modes
        nu, a, b, after = modes_upto(N + max(16, N // 4))  # extra modes estimate the tail
    bound = float(after[N] / scale)
    keep = nu <= N
    nu, a, b = nu[keep], a[keep], b[keep]

    # uniform mode: floor displacement
    s_floor = force.fz / L - g * h
    kind = slab.floor.kind
    if kind == "winkler":
        w0 = s_floor / slab.floor.kn
    elif kind == "substrate":
        w0 = s_floor * slab.floor.depth / slab.floor.material.C22
    else:
        w0 = 0.0

    t1 = time.perf_counter()
    info = {
        "method": "Fourier modes with Schur propagators; half-space part summed in closed form",
        "rtol": None if n_modes is not None else rtol,
        "n_modes": N,
        "n_modes_solved": int(len(nu)),
        "truncation_bound": bound,
        "subtract_singular": bool(subtract_singular),
        "decay_rate_per_mode": rate,
        "min_re_lambda": s0.sigma,
        "timings": {"modes": t1 - t0},
    }
    return SeriesSolution(
        slab=slab, force=force, n_modes=N, truncation_bound=bound, info=info,
        _layers=tuple(layers), _Cr=Cr, _nu=nu, _a=a, _b=b, _w0=w0,
        _bhs=bhs if subtract_singular else (np.zeros(2), np.zeros(2)),
    )


# ----------------------------------------------------------------------------- API
def floor_stress(slab: Slab, force: PointForce, x, *, rtol: float = DEFAULT_RTOL, n_modes=None) -> np.ndarray:
    """``sigma_zz(x, 0)`` at the floor, shape ``(n,)``; see :func:`solve` for the knobs."""
    return solve(slab, force, rtol=rtol, n_modes=n_modes).floor_stress(x)


def floor_traction(slab: Slab, force: PointForce, x, *, rtol: float = DEFAULT_RTOL, n_modes=None) -> np.ndarray:
    """``(sigma_xz, sigma_zz)`` at ``(x, 0)``, shape ``(n, 2)``."""
    return solve(slab, force, rtol=rtol, n_modes=n_modes).floor_traction(x)


def stress(slab: Slab, force: PointForce, points, *, rtol: float = DEFAULT_RTOL, n_modes=None) -> np.ndarray:
    """Stress ``(sxx, szz, sxz)`` at ``points`` ``(n, 2)`` in the slab -> ``(n, 3)``."""
    return solve(slab, force, rtol=rtol, n_modes=n_modes).stress(points)


def displacement(slab: Slab, force: PointForce, points, *, rtol: float = DEFAULT_RTOL, n_modes=None) -> np.ndarray:
    """Displacement ``(ux, uz)`` at ``points`` ``(n, 2)`` in the slab -> ``(n, 2)``."""
    return solve(slab, force, rtol=rtol, n_modes=n_modes).displacement(points)
