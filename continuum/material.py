"""Plane-strain elastic materials: the 2D stiffness of the slab.

A material is stored as its 2D stiffness in Voigt form, with axes 1 = x (horizontal)
and 2 = z (vertical) and engineering shear strain ``gamma_xz = du_x/dz + du_z/dx``::

    [sxx]   [C11 C12 C16] [exx ]
    [szz] = [C12 C22 C26] [ezz ]
    [sxz]   [C16 C26 C66] [gxz ]

The couplings ``C16``, ``C26`` (normal strain to shear stress) are zero for an
orthotropic material with axes along x and z (every constructor but
:meth:`Material.anisotropic` and :meth:`Material.rotated`); the finite elements solve the
general case, the Fourier series (:mod:`continuum.series`) the orthotropic one only.

Stiffnesses are forces per unit length in 2D (per unit thickness of a plane-strain
body): any consistent unit.  Tension is positive.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from core import checks
from core.diagnostics import ModelWarning

#: Below this ratio of the softest normal-stress eigenvalue to C66 the material is
#: called near-singular: its response is a narrow, nearly hyperbolic fan that a
#: mesh must resolve (see :attr:`Material.near_singular`).
NEAR_SINGULAR_RATIO = 0.05


class NearSingularMaterialWarning(ModelWarning):
    """The stiffness is positive definite but close to singular."""


#: The smallest K1/K2 of Material.lattice: below it C11 C22 - C12**2 is round-off.
MIN_K1_RATIO = 1e-12


@dataclass(frozen=True)
class Material:
    """Plane-strain stiffness ``C11, C22, C12, C66`` and couplings ``C16, C26`` (module
    docstring).

    Build one with :meth:`isotropic`, :meth:`orthotropic`, :meth:`lattice` or
    :meth:`anisotropic`; construction validates positive definiteness.
    """

    C11: float
    C22: float
    C12: float
    C66: float
    label: str = "orthotropic"
    #: spring stiffnesses of a lattice material (:meth:`lattice`), else None
    K1: float | None = None
    K2: float | None = None
    #: each bond family of the lattice acts only in compression (:meth:`lattice`)
    one_sided: bool = False
    C16: float = 0.0
    C26: float = 0.0

    def __post_init__(self):
        for name in ("C11", "C22", "C12", "C66", "C16", "C26"):
            object.__setattr__(self, name, checks.real(name, getattr(self, name)))
        if self.C11 <= 0 or self.C22 <= 0 or self.C66 <= 0:
            raise ValueError(
                "the stiffness must be positive definite: C11, C22 and C66 must be > 0 "
                f"(got C11={self.C11!r}, C22={self.C22!r}, C66={self.C66!r})"
            )
        # relative form, C12**2/(C11*C22) < 1: no overflow for huge moduli (float ** raises
        # OverflowError where a product just gives inf)
        if (self.C12 / self.C11) * (self.C12 / self.C22) >= 1.0 - 1e-14:
            raise ValueError(
                "the stiffness must be positive definite: C11*C22 - C12**2 must be > 0, "
                f"got {self.C11 * self.C22 - self.C12 * self.C12!r} (C11={self.C11!r}, C22={self.C22!r}, "
                f"C12={self.C12!r}); a semi-definite stiffness makes the static problem hyperbolic "
                "(stress propagates along characteristics) and an elastic solve is ill-posed"
            )
        if not isinstance(self.one_sided, (bool, np.bool_)):
            raise ValueError(f"one_sided must be True or False, got {self.one_sided!r}")
        if self.one_sided and (self.K1 is None or self.K2 is None):
            raise ValueError("one_sided=True needs the bond families of a lattice: use "
                             "Material.lattice(K1, K2, one_sided=True)")
        if self.C16 != 0.0 or self.C26 != 0.0:
            # the normal block is positive definite (above); the full matrix is iff its Schur
            # complement on the shear entry is positive
            c = np.array([self.C16, self.C26])
            schur = self.C66 - c @ np.linalg.solve(self.matrix[:2, :2], c)
            if not schur > 1e-14 * self.C66:
                raise ValueError(
                    "the stiffness must be positive definite: with the couplings C16, C26 the shear "
                    f"Schur complement C66 - c^T N^-1 c must be > 0, got {schur!r} (C16={self.C16!r}, "
                    f"C26={self.C26!r}, C66={self.C66!r})"
                )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def isotropic(cls, E, nu) -> "Material":
        """Isotropic material in plane strain.

        Parameters
        ----------
        E : float
            Young's modulus, > 0.
        nu : float
            Poisson's ratio (3D), in (-1, 0.5).  Values up to 0.4999 and beyond are
            accepted; the finite-element solver uses a mixed formulation so it does not
            lock as ``nu -> 0.5``.
        """
        E = checks.positive("E", E)
        nu = checks.real("nu", nu, low=-1.0, high=0.5, low_open=True, high_open=True)
        lam = E * nu / ((1 + nu) * (1 - 2 * nu))
        mu = E / (2 * (1 + nu))
        return cls(lam + 2 * mu, lam + 2 * mu, lam, mu, label=f"isotropic(E={E:g}, nu={nu:g})")

    @classmethod
    def orthotropic(cls, C11, C22, C12, C66) -> "Material":
        """Orthotropic 2D stiffness; must be positive definite."""
        # validate before the label formats them, so that None or a list gets the usual message
        C11, C22, C12, C66 = (checks.real(n, v) for n, v in zip(("C11", "C22", "C12", "C66"), (C11, C22, C12, C66)))
        m = cls(C11, C22, C12, C66, label=f"orthotropic({C11:g}, {C22:g}, {C12:g}, {C66:g})")
        m._warn_if_near_singular()
        return m

    @classmethod
    def anisotropic(cls, C11, C22, C12, C66, C16=0.0, C26=0.0, *, label=None) -> "Material":
        """General (monoclinic in the plane) 2D stiffness with the couplings ``C16``
        (``sxz`` from ``exx``) and ``C26`` (``sxz`` from ``ezz``); must be positive definite.

        With ``C16 = C26 = 0`` it equals :meth:`orthotropic`.
        """
        vals = [checks.real(n, v) for n, v in zip(("C11", "C22", "C12", "C66", "C16", "C26"),
                                                   (C11, C22, C12, C66, C16, C26))]
        if label is None:
            label = "anisotropic(" + ", ".join(f"{v:g}" for v in vals) + ")"
        m = cls(*vals[:4], label=label, C16=vals[4], C26=vals[5])
        m._warn_if_near_singular()
        return m

    @classmethod
    def from_matrix(cls, C, *, label="anisotropic") -> "Material":
        """The material of a 3x3 Voigt stiffness ``C`` (xx, zz, xz; engineering shear),
        symmetrised; ``ValueError`` if it is not finite and positive definite."""
        C = checks.finite_array("C", C, shape=(3, 3))
        C = 0.5 * (C + C.T)
        return cls.anisotropic(C[0, 0], C[1, 1], C[0, 1], C[2, 2], C[0, 2], C[1, 2], label=label)

    def rotated(self, theta) -> "Material":
        """The material turned by ``theta`` degrees counter-clockwise in the x-z plane.

        ``C' = T C T^T`` with ``T`` the Voigt stress rotation (engineering shear), so that
        a stress ``s`` of the original material in its own axes appears as ``T s`` in the
        fixed x-z frame.  An orthotropic material turned by an angle that is not a multiple
        of 90 degrees has couplings ``C16, C26``.
        """
        t = math.radians(checks.real("theta", theta))
        c, s = math.cos(t), math.sin(t)
        T = np.array([[c * c, s * s, -2 * s * c], [s * s, c * c, 2 * s * c], [s * c, -s * c, c * c - s * s]])
        return Material.from_matrix(T @ self.matrix @ T.T, label=f"{self.label} rotated by {float(theta):g} deg")

    @property
    def has_couplings(self) -> bool:
        """True when ``C16`` or ``C26`` is not zero (not orthotropic in the x-z axes)."""
        return self.C16 != 0.0 or self.C26 != 0.0

    def orthotropic_part(self) -> "Material":
        """The material with ``C16 = C26 = 0`` (for a statistically mirror-symmetric
        disordered network the couplings are fluctuations that average to zero)."""
        if not self.has_couplings:
            return self
        return Material(self.C11, self.C22, self.C12, self.C66, label=f"orthotropic part of {self.label}")

    @classmethod
    def lattice(cls, K1, K2, one_sided=False) -> "Material":
        """Continuum (long-wavelength) limit of a triangular spring lattice.

        The lattice has spacing ``d = 1``, horizontal rows, horizontal springs of
        stiffness ``K1`` and oblique springs (at +-60 degrees) of stiffness ``K2``.
        For central springs of length ``l`` and stiffness ``k`` the Cauchy-Born energy
        density is ``(1/2A) sum_b k l**2 (n_b . eps . n_b)**2`` with the unit-cell
        area ``A = sqrt(3)/2`` holding one horizontal and two oblique bonds, so
        ``C_ijkl = (1/A) sum_b k l**2 n_i n_j n_k n_l``.  With ``n = (1, 0)`` and
        ``(1/2, +-sqrt(3)/2)``::

            C11 = (2/sqrt 3) (K1 + K2/8)
            C22 = (2/sqrt 3) (9 K2/8)
            C12 = C66 = (2/sqrt 3) (3 K2/8)      (Cauchy relation: central forces)

        For ``K1 = K2`` this is isotropic with 2D Poisson ratio ``C12/C11 = 1/3``
        (3D plane-strain ``nu = 1/4``).  ``det = (2/sqrt 3)**2 (9/8) K1 K2`` vanishes at
        ``K1 = 0``: the isostatic limit is only semi-definite and is refused.
        The stress response depends on ``K2/K1`` only.

        One-sided springs (``one_sided=True``, springs that carry no tension): each bond
        family ``f`` (directions :attr:`families`) contributes only while its total strain
        ``eps_f = n_f . eps . n_f`` (the gravity pre-strain included) is compressive, so the
        energy density is convex and piecewise quadratic::

            W(eps) = sum_f (k_f / 2) (2/sqrt 3) min(eps_f, 0)**2

        which is ``eps . C . eps / 2`` with the moduli above while every family is
        compressed.  :func:`continuum.solve` then solves the nonlinear problem (see
        :mod:`continuum.one_sided`); :attr:`matrix` is the all-closed stiffness.

        Parameters
        ----------
        K1, K2 : float
            Spring stiffnesses (force per unit extension), ``K2 > 0``, ``K1 >= 1e-12 K2``.
        one_sided : bool
            Springs carry no tension (default False: harmonic springs).
        """
        K2 = checks.positive("K2", K2)
        K1 = checks.nonnegative("K1", K1)
        if K1 == 0.0:
            raise ValueError(
                "K1 must be > 0: with K1 = 0 (no horizontal springs, the isostatic limit) "
                "the lattice stiffness is only semi-definite (C11*C22 = C12**2) and the "
                "continuum problem is hyperbolic, so no elastic Green's function exists; "
                "use a small positive K1 (K1/K2 >= 1e-4) to approach the limit"
            )
        if K1 < MIN_K1_RATIO * K2:
            # C12**2/(C11 C22) = K2/(8 K1 + K2): within round-off of 1 the positive-definiteness
            # test below would fail with a determinant of pure round-off, naming no parameter
            raise ValueError(
                f"K1 must be >= {MIN_K1_RATIO:g} * K2 = {MIN_K1_RATIO * K2:.3g} (got K1={K1:.3g}, K2={K2:.3g}): "
                "nearer the isostatic limit K1 = 0 the lattice stiffness is semi-definite to round-off; "
                "use K1/K2 >= 1e-4 to approach the limit"
            )
        if not isinstance(one_sided, (bool, np.bool_)):
            raise ValueError(f"one_sided must be True or False, got {one_sided!r}")
        c = 2.0 / math.sqrt(3.0)
        tail = ", one_sided=True" if one_sided else ""
        m = cls(c * (K1 + K2 / 8), c * 9 * K2 / 8, c * 3 * K2 / 8, c * 3 * K2 / 8,
                label=f"lattice(K1={K1:g}, K2={K2:g}{tail})", K1=K1, K2=K2, one_sided=bool(one_sided))
        m._warn_if_near_singular()
        return m

    # ------------------------------------------------------------------ properties
    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 Voigt stiffness (xx, zz, xz) with engineering shear, float64."""
        return np.array([[self.C11, self.C12, self.C16], [self.C12, self.C22, self.C26],
                         [self.C16, self.C26, self.C66]])

    @property
    def families(self) -> tuple[np.ndarray, np.ndarray]:
        """Bond families of a lattice material: ``(n, c)``.

        ``n`` (3, 2): unit directions, horizontal ``(1, 0)`` then ``(1/2, +-sqrt 3/2)``;
        ``c`` (3,): their stiffness per unit area ``(2/sqrt 3) k_f`` (force per unit length),
        so that ``C = sum_f c_f (n_f n_f)(n_f n_f)`` in Voigt form.  ``ValueError`` for a
        material that is not :meth:`lattice`.
        """
        if self.K1 is None:
            raise ValueError(f"families are defined for lattice materials only, not {self.label}")
        s3 = math.sqrt(3.0) / 2
        n = np.array([[1.0, 0.0], [0.5, s3], [0.5, -s3]])
        return n, (2.0 / math.sqrt(3.0)) * np.array([self.K1, self.K2, self.K2], dtype=np.float64)

    @property
    def compliance(self) -> np.ndarray:
        """Inverse of :attr:`matrix`."""
        return np.linalg.inv(self.matrix)

    @property
    def is_isotropic(self) -> bool:
        """True when ``C11 = C22`` and ``C66 = (C11 - C12)/2`` to 1e-12 relative."""
        tol = 1e-12 * self.C11
        if self.has_couplings:
            return False
        return abs(self.C11 - self.C22) <= tol and abs(self.C11 - self.C12 - 2 * self.C66) <= tol

    @property
    def lame(self) -> tuple[float, float]:
        """``(lambda, mu)`` of an isotropic material (plane strain); ValueError otherwise."""
        if not self.is_isotropic:
            raise ValueError(f"lame is defined for isotropic materials only, not {self.label}")
        return self.C12, self.C66

    @property
    def poisson_2d(self) -> float:
        """2D Poisson ratio ``C12/C11`` (for an isotropic material ``nu/(1-nu)``)."""
        return self.C12 / self.C11

    @property
    def near_singular(self) -> bool:
        """True when the softest eigenvalue of the normal-stress block is below
        ``NEAR_SINGULAR_RATIO * C66``: the case of a lattice with ``K1/K2 -> 0``.

        Near-incompressibility is not near-singularity in this sense (there one
        eigenvalue grows while the others stay of order ``C66``).
        """
        lam_min = np.linalg.eigvalsh(self.matrix[:2, :2])[0]
        return bool(lam_min < NEAR_SINGULAR_RATIO * self.C66)

    def _warn_if_near_singular(self):
        if self.near_singular:
            warnings.warn(
                f"{self.label} is close to singular: the response to a point force is a narrow, "
                "nearly hyperbolic fan; the mesh must resolve it (use a fine mesh or rtol)",
                NearSingularMaterialWarning,
                stacklevel=3,
            )
