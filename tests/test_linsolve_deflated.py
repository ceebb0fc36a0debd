"""core.linsolve.solve_deflated: a stiff body on supports 1e-20 times softer, against the
limit solved apart (the pseudo-inverse of the stiff part under the balanced load)."""

import numpy as np
import pytest
import scipy.sparse as sp

from core import linsolve


def _chain(n, eps):
    """n nodes on a line joined by unit springs (the stiff part, its null space the uniform
    translation), each held to ground by a spring eps (the soft part)."""
    d = np.ones(n - 1)
    K_s = sp.diags([np.r_[d, 0] + np.r_[0, d], -d, -d], [0, 1, -1], format="csr")
    K_soft = eps * sp.identity(n, format="csr")
    return K_s, K_soft


@pytest.mark.parametrize("method", [m for m in ("splu", "pardiso", "spsolve") if m in linsolve.available()])
def test_a_chain_on_soft_springs_keeps_its_deformation(method):
    n, eps, F = 50, 1e-20, 1.0
    K_s, K_soft = _chain(n, eps)
    b = np.zeros(n)
    b[0] = F
    N = np.ones((n, 1))
    out = linsolve.solve_deflated(K_s + K_soft, b, N, K_soft @ N, method)
    # the rigid part carries the load through the soft springs: n eps a = F, exactly
    assert out.a[0] == pytest.approx(F / (n * eps), rel=1e-14)
    # the deformation: the stiff chain under the load less its uniform support, to O(eps)
    ref = np.linalg.pinv(K_s.toarray()) @ (b - F / n)
    y = out.y - out.y.mean()
    assert np.max(np.abs(y - ref)) <= 1e-12 * np.max(np.abs(ref))
    assert out.residual <= 1e-12
    # stored as one vector the deformation is lost: a is 2e19 times larger than y
    x = N[:, 0] * out.a[0] + out.y
    assert np.max(np.abs((x - x.mean()) - ref)) > 1e-3 * np.max(np.abs(ref))


def test_a_mode_nothing_holds_is_refused():
    K_s, _ = _chain(10, 0.0)
    N = np.ones((10, 1))
    with pytest.raises(linsolve.SingularStiffnessError, match="held by nothing"):
        linsolve.solve_deflated(K_s, np.r_[1.0, np.zeros(9)], N, np.zeros((10, 1)), "splu")
