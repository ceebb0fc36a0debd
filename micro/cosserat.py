"""Cosserat (micropolar) moduli of a frictional packing from its contact stiffnesses.

:func:`cosserat_moduli` returns a :class:`continuum.CosseratMaterial`.

Homogenisation: the kinematic (Voigt) assumption
------------------------------------------------
Every particle follows a uniform Cosserat field: it translates by ``u_p = x_p . grad u`` and
rotates by a uniform ``theta``, so with the contact kinematics of :mod:`micro.contact` the
relative displacement of a contact of branch vector ``l n`` (``l = l_i + l_j``, centre to
centre) is ``l n_i e_ij`` with the Cosserat strain ``e_ij = du_j/dx_i - eps_ij theta`` of
:mod:`continuum.cosserat`.  The contact energy ``(kn (n.e.n)^2 + kt (n.e.t)^2) l^2 / 2``
summed over the particle-particle contacts and divided by the area ``A`` (the convex hull of
the centres, as :func:`micro.effective_moduli` uses) gives the 4th-order stiffness::

    C_ijkl = (1/A) sum_c l^2 (kn n_i n_j n_k n_l + kt n_i t_j n_k t_l)

and its isotropic part (least squares over ``lambda d_ij d_kl + (mu + mu_c) d_ik d_jl +
(mu - mu_c) d_il d_jk``; exact for a 6-fold contact fabric).  For an isotropic fabric,
with ``S = (1/A) sum_c l^2`` (``= n_c <l^2>``, the contact density times the mean squared
branch length, Kruyt & Rothenburg's 2D Voigt estimate for ``lambda``, ``mu``)::

    lambda = S (kn - kt) / 8,    mu = S (kn + kt) / 8,    mu_c = S kt / 4.

The bending modulus.  Smooth disks (no rolling resistance) take no energy from a gradient
of rotation when the fields are evaluated at the contact points: a relative rotation of
two disks rolls them.  Expanded about the particle centres instead (each particle's half of
the contact), a rotation gradient ``k`` slides the contact by ``l_j l (n.k)`` seen from
``i`` and ``l_i l (n.k)`` from ``j``, which gives::

    B = (1/A) sum_c kt (l_i^2 + l_j^2) l^2 / 4        (isotropic part)

so ``l = sqrt(B / (4 mu)) = (d/2) sqrt(kt / (kn + kt))`` for equal disks of diameter
``d``: a particle-scale length.  That split between the local and the gradient energy is a
choice of reference point, not a property of the packing; the value is the particle-centred
estimate and ``bending=`` overrides it.

Tangential springs act only where friction holds them, so a frictionless packing (no
Cosserat coupling: its grains rotate freely) is refused; :func:`micro.effective_moduli` gives
its classical moduli, which equal the ``kt = 0`` part above before relaxation (a test).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from continuum import CosseratMaterial
from core import checks

from .contact import contacts
from .effective import effective_stiffness
from .packing import Packing

#: the 4 strain components in the order used here: (e_xx, e_zz, e_xz, e_zx), e_ij = du_j/dx_i
_COMPONENTS = ((0, 0), (1, 1), (0, 1), (1, 0))


def voigt_stiffness(pk: Packing, kn=None, kt=None):
    """The kinematic (Voigt) Cosserat stiffness of a packing's particle-particle contacts.

    Parameters
    ----------
    pk : Packing
    kn, kt : float, optional
        Contact stiffnesses (default the packing's ``kn``, ``kt``).

    Returns
    -------
    C : (4, 4)
        ``W = e . C . e / 2`` for ``e = (e_xx, e_zz, e_xz, e_zx)`` (force per unit length).
    bending : (2, 2)
        The particle-centred curvature stiffness ``B_ab`` (``W = k . B . k / 2``).
    info : dict
        ``area``, ``S = sum l^2 / A``, ``n_contacts``, ``mean_branch``.
    """
    if not isinstance(pk, Packing):
        raise ValueError(f"pk must be a micro.Packing, got {type(pk).__name__}")
    kn = float(pk.kn) if kn is None else checks.nonnegative("kn", kn)
    kt = float(pk.kt) if kt is None else checks.nonnegative("kt", kt)
    if pk.n_bonds == 0:
        raise ValueError("pk: the packing has no particle-particle contacts")
    ct = contacts(pk)
    N = pk.n_particles
    Gn, Gt = ct.matrices(N)
    pairs = slice(0, ct.n_pairs)
    Gn, Gt = Gn[pairs], Gt[pairs]
    X = pk.positions - pk.positions.mean(axis=0)
    # one affine field per strain component: u_j(p) = X_p,i for the component (i, j), theta = 0
    U = np.zeros((3 * N, 4))
    for a, (i, j) in enumerate(_COMPONENTS):  # 4 columns, not a loop over particles
        U[j::3, a] = X[:, i]
    area = float(ConvexHull(pk.positions).volume)
    En, Et = Gn @ U, Gt @ U
    C = (kn * En.T @ En + kt * Et.T @ Et) / area
    ell = ct.li[pairs] + ct.lj[pairs]
    n = ct.normal[pairs]
    w = kt * (ct.li[pairs] ** 2 + ct.lj[pairs] ** 2) * ell**2 / 2
    Bt = np.einsum("c,ca,cb->ab", w, n, n) / area
    info = dict(area=area, S=float(np.sum(ell**2) / area), n_contacts=int(ct.n_pairs),
                mean_branch=float(ell.mean()), kn=kn, kt=kt)
    return 0.5 * (C + C.T), 0.5 * (Bt + Bt.T), info


def isotropic_part(C):
    """``(lambda, mu, mu_c, residual)``: the least-squares isotropic Cosserat tensor closest to
    the (4, 4) stiffness ``C`` of :func:`voigt_stiffness` and the relative Frobenius size of the
    rest (0 for an isotropic fabric)."""
    C = checks.finite_array("C", C, shape=(4, 4))
    d = np.eye(2)
    T = np.array([[[d[i, j] * d[k, l], d[i, k] * d[j, l], d[i, l] * d[j, k]] for (k, l) in _COMPONENTS]
                  for (i, j) in _COMPONENTS])  # (4, 4, 3), 64 numbers
    a, *_ = np.linalg.lstsq(T.reshape(16, 3), C.ravel(), rcond=None)
    rest = C.ravel() - T.reshape(16, 3) @ a
    lam, mu, mu_c = a[0], 0.5 * (a[1] + a[2]), 0.5 * (a[1] - a[2])
    return float(lam), float(mu), float(mu_c), float(np.linalg.norm(rest) / np.linalg.norm(C))


#: The homogenisations of :func:`cosserat_moduli`'s ``lambda``, ``mu``, ``mu_c``.
HOMOGENISATIONS = ("voigt", "relaxed")


#: position in the classical (3, 3) Voigt stiffness (xx, zz, engineering shear) of each of the
#: 4 strain components: the shear stiffness acts on e_xz + e_zx
_VOIGT_OF = np.array([0, 1, 2, 2])


def cosserat_moduli(pk: Packing, *, homogenisation="voigt", bending=None, full_output=False):
    """The isotropic Cosserat material of a frictional packing (module docstring).

    Parameters
    ----------
    pk : Packing
        Frictional between particles (``kt > 0`` and ``friction > 0``).
    homogenisation : {"voigt", "relaxed"}
        ``"voigt"``: ``lambda``, ``mu``, ``mu_c`` of the kinematic assumption (module
        docstring); ``"relaxed"``: the isotropic part of the packing's own stiffness with
        the translations and rotations of the inner disks relaxed non-affinely
        (:func:`micro.effective_moduli`, fixed boundary), and ``mu_c`` from the relaxed
        uniform-rotation test there (``info["mu_c"]``).  ``B`` is the particle-centred
        estimate in both.
    bending : float, optional
        Bending modulus ``B`` (>= 0) replacing the particle-centred estimate.
    full_output : bool
        Also return ``info``: the (4, 4) stiffness ``C``, the bending tensor, ``residual``
        (the anisotropic part of ``C`` relative to ``C``), ``area``, ``S``, ``n_contacts``,
        ``mean_branch``, ``coordination`` (mean particle-particle contacts per particle not a
        rattler).

    Returns
    -------
    continuum.CosseratMaterial
        ``lambda``, ``mu``, ``mu_c`` and ``B`` in force per unit length (mean weights per
        mean diameter for a packing of :mod:`micro.deposition`).
    """
    if not isinstance(pk, Packing):
        raise ValueError(f"pk must be a micro.Packing, got {type(pk).__name__}")
    if not (pk.kt > 0 and pk.friction > 0):
        raise ValueError(f"pk: a packing frictionless between particles (kt={pk.kt:g}, friction={pk.friction:g}) "
                         "has no Cosserat "
                         "coupling (its grains rotate freely); micro.effective_moduli gives its classical moduli")
    checks.choice("homogenisation", homogenisation, HOMOGENISATIONS)
    C, Bt, info = voigt_stiffness(pk)
    lam, mu, mu_c, residual = isotropic_part(C)
    if homogenisation == "relaxed":
        _, eff = effective_stiffness(pk)
        # the classical stiffness as a (4, 4) one symmetric in the shears: its isotropic part
        # the same way as the kinematic one's (mu_c from the rotation test, not from it)
        lam, mu, _, residual = isotropic_part(np.asarray(eff["matrix"])[np.ix_(_VOIGT_OF, _VOIGT_OF)])
        mu_c = float(eff["mu_c"])
        info.update(relaxed=eff["matrix"], relaxed_seconds=eff["seconds"])
    B = 0.5 * float(np.trace(Bt)) if bending is None else checks.nonnegative("bending", bending)
    live = np.setdiff1d(np.arange(pk.n_particles), pk.rattlers)
    coord = float(2 * pk.n_bonds / max(len(live), 1))
    how = "Voigt" if homogenisation == "voigt" else "relaxed"
    m = CosseratMaterial.from_lame(lam, mu, mu_c, B,
                                   label=f"cosserat(packing of {pk.n_particles}, {how}, kn={pk.kn:g}, kt={pk.kt:g})")
    info.update(C=C, bending_tensor=Bt, residual=residual, coordination=coord, homogenisation=homogenisation,
                bending_source="given" if bending is not None else "particle-centred Voigt")
    return (m, info) if full_output else m
