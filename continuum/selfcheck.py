"""The a-posteriori check of every finite-element solve.

Two numbers, computed after each solve from the solution itself (``sol.info["check"]``):

- ``residual``: ``|f - K u| / |f|`` over the free unknowns (2-norms), the linear system's
  relative residual, computed with the slab's rigid-body part kept apart (see
  :func:`continuum.fem.deflation_modes`), so round-off in a large rigid motion cannot hide
  in it; for a one-sided material the Newton iteration's final relative residual;
- ``imbalance``: the sum of every force the supports (floor and walls) exert on the slab,
  plus the applied point force and the weight ``g L h``, relative to ``|F| + g L h``: the
  floor force ``sol.floor_force`` and the walls' share must carry the load.

Above :data:`WARN` (either number) the solution is returned with a :class:`SelfCheckWarning`
stating both; above :data:`FAIL` it is refused with :class:`SelfCheckError`.  A direct solve
refined on its residual ends near 1e-13 on every case measured (``tests/test_fem_selfcheck.py``
sweeps floor/slab stiffness ratios 1e-12..1e12), so either threshold is crossed only by a
solve that went wrong.
"""

from __future__ import annotations

import warnings

from core.diagnostics import AccuracyWarning

#: above this relative residual or imbalance a solve warns
WARN = 1e-8
#: above this it is refused
FAIL = 1e-5


class SelfCheckWarning(AccuracyWarning, RuntimeWarning):
    """A solve's residual or support-force balance is worse than :data:`WARN` (the message
    states both numbers; they are also in ``sol.info["check"]``)."""


class SelfCheckError(RuntimeError):
    """A solve's residual or support-force balance is worse than :data:`FAIL`: its answer
    would be wrong, so none is returned."""


def verify(check: dict, what: str, warn: float = WARN, fail: float = FAIL) -> dict:
    """Judge ``check`` (``residual``, ``imbalance``, ``support_force``, ``applied_force``) in
    place: add ``status`` ("ok" or "warned") and the thresholds; warn or raise as above.

    ``warn``: the residual threshold may be raised by the caller where the solve was asked
    for less (a one-sided Newton tolerance above :data:`WARN`).
    """
    res, imb = check["residual"], check["imbalance"]
    worst = max(res, imb)
    check["thresholds"] = {"warn": warn, "fail": fail}
    (sx, sz), (ax, az) = check["support_force"], check["applied_force"]
    text = (f"{what}: relative residual {res:.2e}; the floor and walls push with (x, z) = ({sx:.6g}, {sz:.6g}) "
            f"against the applied force and weight ({ax:.6g}, {az:.6g}): imbalance {imb:.2e} of the load")
    if not worst <= fail:  # also NaN
        check["status"] = "failed"
        raise SelfCheckError(f"{text}: beyond {fail:g}, the solution would be wrong; "
                             "try solver='spsolve' or another formulation, and report the case")
    if worst > warn:
        check["status"] = "warned"
        warnings.warn(f"{text}: above {warn:g}, the solution may be inaccurate", SelfCheckWarning, stacklevel=4)
    else:
        check["status"] = "ok"
    return check
