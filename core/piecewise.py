"""Exact line search on a convex, piecewise-quadratic energy.

Both one-sided solvers (the spring network of :mod:`micro.active_set` and the continuum of
one-sided bond families of :mod:`continuum.one_sided`) minimise an energy of the form

    E(x) = sum_i k_i/2 min(e_i(x), 0)**2 + (quadratic in x) ,   e = C x  (linear),

so along a Newton direction ``d`` the energy ``phi(alpha) = E(x + alpha d)`` is piecewise
quadratic and its derivative piecewise linear and non-decreasing: its minimiser is found
exactly, visiting only the terms whose sign changes on the step.
"""

from __future__ import annotations

import numpy as np


def _dot(a, b) -> float:
    # no BLAS: a threaded ddot next to PARDISO's spinning OpenMP threads takes milliseconds
    # on a busy 2-core machine (see micro.active_set)
    return float(np.einsum("i,i->", a, b))


def line_search(e, c, k, quad, lin) -> float:
    """Exact minimiser ``alpha`` in ``(0, 1]`` of ``phi(alpha)`` (1 if ``phi`` still falls there).

    ``phi'(alpha) = sum_i k_i min(e_i + alpha c_i, 0) c_i + alpha quad + lin``.

    Parameters
    ----------
    e, c : (m,) float
        The one-sided quantities at the iterate and their change along the direction
        (``e_i(x)``, ``e_i(d) = C d``); negative ``e`` is the active (compressed) side.
    k : (m,) float
        Their weights.  Negative weights are allowed where ``phi`` stays convex: a Huber
        term ``H_g(y)`` is ``k y^2/2 - k/2 min(g/k - y, 0)^2 - k/2 min(g/k + y, 0)^2``
        (the frozen-cap friction of :mod:`micro.coulomb`).
    quad : float
        ``d.Q.d`` of the quadratic part, >= 0.
    lin : float
        ``phi'(0)`` of the quadratic and linear parts: ``x.Q.d - f.d``.

    Returns
    -------
    float
        Safeguarded Newton (bisection fallback) on ``phi'``: the exact root in a few steps.
        Terms compressed over the whole step add a fixed linear term, so each evaluation
        only visits the terms that cross ``e = 0``.
    """
    y1 = e + c
    both = (e < 0) & (y1 < 0)
    kc_all = k[both] * c[both]
    lin = lin + _dot(kc_all, e[both])
    quad = quad + _dot(kc_all, c[both])
    cross = (e < 0) != (y1 < 0)
    ec, cc, kcc = e[cross], c[cross], k[cross] * c[cross]

    def dphi(a):
        y = ec + a * cc
        m = y < 0
        return _dot(kcc[m], y[m]) + a * quad + lin, _dot(kcc[m], cc[m]) + quad

    g, h = dphi(1.0)
    if g <= 0:
        return 1.0
    g0 = abs(g)
    lo, hi, a = 0.0, 1.0, 1.0
    for _ in range(100):
        an = a - g / h if h > 0 else 0.5 * (lo + hi)
        if not lo < an < hi:
            an = 0.5 * (lo + hi)
        a = an
        g, h = dphi(a)
        if g > 0:
            hi = a
        else:
            lo = a
        if abs(g) <= 1e-14 * g0 or hi - lo <= 1e-15:
            break
    return a
