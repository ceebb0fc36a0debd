"""Coarse-graining functions (kernels) ``phi(r)`` in 2D and their exact chord integrals.

Every kernel is radial, non-negative, normalised to unit integral over the plane and
has compact support ``|r| < cutoff``.  The coarse-grained stress of a bond needs the
integral of ``phi`` along a straight segment; along a line at distance ``q`` from the
kernel centre, with ``u`` the coordinate along the line, each kernel here has a closed
form antiderivative, so :meth:`Kernel.chord` returns

    ``int_A^B phi(sqrt(u**2 + q**2)) du``     for ``-m <= A <= B <= m``,
    ``m = sqrt(cutoff**2 - q**2)``

exactly (to round-off): no quadrature anywhere.

Width convention
----------------
``width`` ``w`` is the kernel's root-mean-square radius, ``<|r|**2> = w**2``, so that two
kernels of equal width smooth a field equally to leading order (the smoothing error is
``(w**2 / 4) laplacian(sigma)`` for any radial kernel).  For the Gaussian this is the
seed's ``phi(r) = exp(-(|r|/w)**2) / (pi w**2)``.

============  ==============================================  ==================  =====================
name          ``phi(r)`` for ``r < cutoff``                    cutoff (default)    MercuryCG equivalent
============  ==============================================  ==================  =====================
gaussian      ``exp(-(r/w)**2) / (pi w**2 N)``,                ``3 w`` (any        ``Gaussian`` with
              ``N = 1 - exp(-(cutoff/w)**2)``                  ``cutoff >= w``)    ``sigma = w/sqrt(2)``
lucy          ``5/(pi c**2) (1 + 3r/c)(1 - r/c)**3``           ``c = sqrt(28/5) w``  ``Lucy`` with
                                                                                  ``width = c``
heaviside     ``1/(pi R**2)`` (a disk)                         ``R = sqrt(2) w``   ``Heaviside`` with
                                                                                  ``width = R``
============  ==============================================  ==================  =====================

MercuryCG writes its Gaussian with the standard deviation ``sigma`` per axis,
``exp(-|r|**2 / (2 sigma**2)) / (2 pi sigma**2)``: ``w_here = sqrt(2) * sigma_Mercury``.
Its default cutoff ``3 sigma`` is ``2.12 w``; ours, ``3 w``, drops the Gaussian to
``exp(-9) = 1.2e-4`` of its peak.  Truncation is exact bookkeeping, not an approximation
of the formula: the truncated kernel is renormalised by ``N`` so it integrates to 1, and
all identities (force balance, uniform-strain stress) hold for it exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import special

from core import checks

KERNELS = ("gaussian", "lucy", "heaviside")

#: Default Gaussian truncation radius in units of the width.
GAUSSIAN_CUTOFF = 3.0
#: Allowed Gaussian truncation radii (in widths): below 1 the kernel is a disk-like
#: blob, beyond 10 the truncation is below double precision anyway.
GAUSSIAN_CUTOFF_RANGE = (1.0, 10.0)
#: Allowed widths (length): the chord formulas hold ``w**4`` and ``1/w**2``, which stay
#: normal floats inside this range (beyond it they overflow or lose all digits).
WIDTH_RANGE = (1e-50, 1e50)


@dataclass(frozen=True)
class Kernel:
    """A normalised, truncated radial coarse-graining function.

    Build one with :func:`kernel`.

    Attributes
    ----------
    name : str
        ``"gaussian"``, ``"lucy"`` or ``"heaviside"``.
    width : float
        RMS radius ``w`` (length), > 0.
    cutoff : float
        Support radius: ``phi(r) = 0`` for ``r >= cutoff``.
    norm : float
        Peak value ``phi(0)`` (1/length**2), including the truncation correction.
    """

    name: str
    width: float
    cutoff: float
    norm: float

    # ------------------------------------------------------------------ values
    def __call__(self, r) -> np.ndarray:
        """``phi`` at distance(s) ``r`` (array, length) from the centre; 1/length**2."""
        r = np.abs(np.asarray(r, dtype=np.float64))
        inside = r < self.cutoff
        if self.name == "gaussian":
            val = self.norm * np.exp(-((r / self.width) ** 2))
        elif self.name == "lucy":
            rho = r / self.cutoff
            val = self.norm * (1.0 + 3.0 * rho) * (1.0 - rho) ** 3
        else:
            val = np.full_like(r, self.norm)
        return np.where(inside, val, 0.0)

    def half_chord(self, q2) -> np.ndarray:
        """``m = sqrt(cutoff**2 - q**2)`` (0 where the line misses the support)."""
        m = np.maximum(self.cutoff**2 - np.asarray(q2, dtype=np.float64), 0.0)
        return np.sqrt(m, out=m) if m.ndim else np.sqrt(m)

    def chord(self, A, B, q2) -> np.ndarray:
        """Exact ``int_A^B phi(sqrt(u**2 + q2)) du`` (1/length), elementwise.

        Requires ``-m <= A <= B <= m`` with ``m = half_chord(q2)`` (the caller clips
        the interval to the support); arrays broadcast together.
        """
        A = np.asarray(A, dtype=np.float64)
        B = np.asarray(B, dtype=np.float64)
        q2 = np.asarray(q2, dtype=np.float64)
        if self.name == "gaussian":
            iw = 1.0 / self.width
            # plain erf difference: its absolute error (1e-16 of the peak) is all
            # that matters in a sum of contributions, and it costs two calls
            d = special.erf(B * iw)
            d -= special.erf(A * iw)
            e = np.exp(q2 * -(iw * iw))
            d *= e
            d *= self.norm * 0.5 * math.sqrt(math.pi) * self.width
            return d
        if self.name == "heaviside":
            return self.norm * (B - A)
        return self.norm * (_lucy_antiderivative(B, q2, self.cutoff) - _lucy_antiderivative(A, q2, self.cutoff))

    def marginal(self, x) -> np.ndarray:
        """1D marginal ``int phi(x, z) dz`` (1/length): the kernel for coarse-graining
        point forces on a line (floor forces into a traction)."""
        q2 = np.asarray(x, dtype=np.float64) ** 2
        m = self.half_chord(q2)
        return self.chord(-m, m, q2)

    @property
    def second_moment(self) -> float:
        """``<|r|**2>`` computed from the truncated kernel (equals ``width**2`` for
        Lucy and Heaviside, and for the Gaussian up to the truncation)."""
        c, w = self.cutoff, self.width
        if self.name == "gaussian":
            # int_0^c 2 pi r^3 exp(-r^2/w^2) dr = pi w^4 (1 - (1 + c^2/w^2) e^{-c^2/w^2})
            t = (c / w) ** 2
            return self.norm * math.pi * w**4 * (1.0 - (1.0 + t) * math.exp(-t))
        return w**2

    def describe(self) -> str:
        return f"{self.name}(w={self.width:g}, cutoff={self.cutoff:g})"


def _lucy_antiderivative(u, q2, c):
    """Antiderivative in ``u`` of ``1 - 6 rho^2 + 8 rho^3 - 3 rho^4`` with
    ``rho = sqrt(u^2 + q^2)/c``; the ``rho^3`` term integrates to
    ``(u/8)(2u^2 + 5q^2) s + (3 q^4/8) asinh(u/|q|)``, ``s = sqrt(u^2 + q^2)``."""
    u2 = u * u
    s = np.sqrt(u2 + q2)
    q = np.sqrt(q2)
    with np.errstate(divide="ignore", invalid="ignore"):
        ash = np.where(q > 1e-150 * c, q2 * q2 * np.arcsinh(u / np.where(q > 0, q, 1.0)), 0.0)
    i2 = u * (u2 / 3.0 + q2)
    i3 = u * (2.0 * u2 + 5.0 * q2) * s / 8.0 + 3.0 * ash / 8.0
    i4 = u * (u2 * u2 / 5.0 + 2.0 * q2 * u2 / 3.0 + q2 * q2)
    return u - 6.0 * i2 / c**2 + 8.0 * i3 / c**3 - 3.0 * i4 / c**4


def kernel(name="gaussian", width=1.0, cutoff=None) -> Kernel:
    """Build a coarse-graining kernel.

    Parameters
    ----------
    name : {"gaussian", "lucy", "heaviside"}
    width : float
        RMS radius ``w`` (length), in ``[1e-50, 1e50]``; see the module docstring for each
        kernel's shape and the MercuryCG conversion.
    cutoff : float, optional
        Gaussian only: truncation radius in units of ``width``, in [1, 10]
        (default 3).  Lucy and Heaviside have their own compact support.

    Returns
    -------
    Kernel
    """
    if isinstance(name, Kernel):
        return name
    checks.choice("kernel", name, KERNELS)
    w = checks.real("width", width, low=WIDTH_RANGE[0], high=WIDTH_RANGE[1])
    if name == "gaussian":
        lo, hi = GAUSSIAN_CUTOFF_RANGE
        k = GAUSSIAN_CUTOFF if cutoff is None else checks.real("cutoff", cutoff, low=lo, high=hi)
        c = k * w
        # -expm1(-k^2) = 1 - exp(-k^2) without cancellation
        norm = 1.0 / (math.pi * w**2 * -math.expm1(-(k**2)))
        return Kernel("gaussian", w, c, norm)
    if cutoff is not None:
        raise ValueError(
            f"cutoff applies to the gaussian kernel only; the {name} kernel's support is fixed by its width"
        )
    if name == "lucy":
        c = math.sqrt(28.0 / 5.0) * w
        return Kernel("lucy", w, c, 5.0 / (math.pi * c**2))
    R = math.sqrt(2.0) * w
    return Kernel("heaviside", w, R, 1.0 / (math.pi * R**2))
