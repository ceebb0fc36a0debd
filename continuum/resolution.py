"""How fine a mesh is: from the user's knobs to a :class:`meshes.MeshSpec`.

One number, ``resolution`` (default 1), scales the whole graded mesh: element size
``h_min = H_MIN[order] * h / resolution`` at the load and ``h_max = H_MAX[order] * h / resolution``
far from it (``h`` the slab height), growing at ``GRADING[order]`` per unit distance in between.
The defaults per order were chosen with ``benchmarks/continuum.py`` (lattice K1 = K2, L = 4h,
rigid floor), measured error of the floor stress at x/h in {0, 0.5, 1} relative to the peak at
resolution 1: 2.6e-3 (P1), 7e-4 (P2), 7e-5 (P3), 1.7e-5 (P4).  Doubling the
resolution halves every element, so the error falls by ``2**p`` with the measured order ``p``
(see ``tests/test_fem_convergence.py``); ``h_min``/``h_max``/``grading`` can also be given directly.

The mesh adapts to the material's response width.  An anisotropic material responds in fans
along the characteristic lines ``x = +-s (h - z)`` from the load, where ``s`` is the real
part of the characteristic roots ``p`` of ``C22 C66 p^4 + (C11 C22 - C12^2 - 2 C12 C66) p^2
+ C11 C66 = 0``; the fan's relative width is the imaginary part (1 for an isotropic material,
0.35 for the lattice K1/K2 = 0.1, 0.11 for K1/K2 = 0.01).  When ``min |Im p| <``
:data:`FAN_WIDTH` the mesh is also refined along those lines, to a size ``FAN * |Im p| * h /
resolution`` (at most h_max): a fixed number of elements across the fan.

Clamped and free walls can meet the floor (or the slab/substrate interface), the free top and
a substrate's base in singular corners (see :mod:`continuum.accuracy`); the mesh is then also
graded towards every wall corner, from a size ``CORNER * H_MIN[order] * h / resolution`` there.  Measured
(lattice slab L = 4h over a soft substrate, clamped walls, P3): without it the Richardson
estimate stalled at 0.02 up to 59 000 unknowns; with it rtol = 1e-4 is met with 13 000.
"""

from __future__ import annotations

import functools

import numpy as np

from meshes import MeshSizeError, MeshSpec
from meshes.spec import LENGTH_RANGE as MESH_LENGTHS
from core import checks

from .load import load_width_of

#: default sizes relative to the slab height at resolution 1 (calibrated by benchmarks/continuum.py)
H_MIN = {1: 0.002, 2: 0.004, 3: 0.01, 4: 0.01}
H_MAX = {1: 0.02, 2: 0.04, 3: 0.12, 4: 0.15}
GRADING = {1: 0.2, 2: 0.25, 3: 0.3, 4: 0.3}
FAN = 0.12
#: fans narrower than this (``min |Im p|``, relative to the isotropic 1) get a refined band
FAN_WIDTH = 0.6
#: element size along the characteristics of a one-sided lattice, relative to h (resolution 1)
ONE_SIDED_FAN = 0.01
#: element size along the edge of the open wedge of a one-sided lattice (where its horizontal
#: family opens below the load: :func:`continuum.one_sided.wedge_edge`), relative to h at resolution 1
ONE_SIDED_BAND = 0.01
#: element size at a spread load (the one-sided continuum's, :mod:`continuum.one_sided`), as a
#: fraction of its width at resolution 1: the sizes at the load are at most this (10 elements
#: across the load at resolution 1, the paper's case's graded size at the load)
LOAD_SIZE = 0.1
#: the smallest element at the load of a one-sided slab, relative to h, for a spread load and for
#: the point force: below them the Newton iteration of :mod:`continuum.one_sided` stops
#: converging within its 500 iterations (measured with the solves of ``benchmarks/one_sided_continuum.py
#: --load-size``, P2, resolution 1: a
#: spread load failed at 1e-4 h on the 4 x 1 slab and the paper's case and converged at 2e-4 h
#: in 186-193 iterations; the point force, whose answer has no mesh limit, failed at 4e-4 h on
#: the 4 x 1 slab and needed 100-200 iterations at 1e-3 h); sizes from ``resolution`` and
#: ``load_width`` are floored there, a smaller ``h_min`` is refused
ONE_SIDED_MIN_LOAD, ONE_SIDED_MIN_POINT_LOAD = 2e-4, 1e-3
#: element size at a floor corner of a clamped or free wall, in units of the size at the load
CORNER = 1.0
#: the mesh families: ``"graded"`` (per-order sizes, the default solve) and ``"hp"`` (for high orders)
FAMILIES = ("graded", "hp")
#: the ``"hp"`` family at resolution 1, relative to h: elements ``h_max`` away from the load,
#: graded (``grading``) from ``h_min`` at the load, then ``layers`` geometric layers cut at the
#: load, each ``layer_ratio`` times the one outside it (:attr:`meshes.MeshSpec.load_layers`: a
#: few triangles per layer); at every wall corner (clamped or free walls) sizes graded down to
#: ``corner`` and then ``corner_layers`` geometric layers of the same ratio
#: (:attr:`meshes.MeshSpec.corner_layers`; measured on five walled slabs, P5 and P6 at
#: resolutions 1 and 1.5: the floor-stress error of the size field graded to 1e-5 h in
#: 35-45 % fewer unknowns, P6 at resolution 1 9-17k instead of 16-29k); and a band along narrow fans of
#: ``fan`` times their relative width at the load, widening by ``fan_growth`` times it per unit
#: distance from the load (the fan widens with the depth), and ``fan_spread`` times the fan's
#: width wide at every depth (:attr:`meshes.MeshSpec.fan_spread`: the fan's whole width, not only
#: its centre line; a band one element wide left the fan's foot on the floor, where the floor
#: stress peaks, to elements as large as the fan is wide, and the P3 error at resolutions 0.7 to
#: 2 jumped by factors 2 to 5 with where the floor nodes fell, K1/K2 = 0.1:
#: ``benchmarks/fe_fan_band.py``).  With it the error falls
#: exponentially in the order on one mesh (``benchmarks/fe_knob.py`` measures it per order).
#: The floor-stress error is that of the elements away from the load (measured: the same to two
#: digits with 2, 4 or 6 layers, from P3 to P7); the family before, a size field graded towards
#: the load down to 1e-5 h, spent half of its elements there
HP = {"h_min": 0.15, "h_max": 0.35, "grading": 1.5, "fan": 0.4, "corner": 0.05, "fan_growth": 0.1,
      "layers": 3, "layer_ratio": 0.15, "corner_layers": 4, "fan_spread": 1.0}


def characteristic_roots(C: np.ndarray) -> np.ndarray:
    """The two roots ``p`` (Re p >= 0, Im p > 0) of the plane-wave equation of ``C``."""
    C = np.asarray(C, dtype=np.float64)
    return _roots(float(C[0, 0]), float(C[1, 1]), float(C[0, 1]), float(C[2, 2])).copy()


@functools.lru_cache(maxsize=256)
def _roots(C11, C22, C12, C66):
    # cached: the rtol planner asks for the same material's roots a few dozen times per solve
    b = C11 * C22 - C12**2 - 2 * C12 * C66
    q = np.roots([C22 * C66, b, C11 * C66]).astype(complex)  # roots in p^2
    p = np.sqrt(q)
    return np.where(p.imag < 0, -p, p)


def _one_sided_load_size(slab, h_min, h_max, given, shrink, least) -> float:
    """``h_min`` of a one-sided slab whose element at the load (``h_min * shrink``, ``shrink`` the
    load layers' factor) is at least ``least * h`` (:data:`ONE_SIDED_MIN_LOAD` for a spread
    load, :data:`ONE_SIDED_MIN_POINT_LOAD` for the point force): floored when it came from
    ``resolution`` / ``load_width``, refused when ``h_min`` was given (ValueError)."""
    bound = least * slab.height
    if h_min * shrink >= bound * (1 - 1e-12):
        return h_min
    if given:
        raise ValueError(
            f"h_min={h_min:g} makes elements of {h_min * shrink:.3g} at the load of a one-sided slab, below "
            f"{least:g} h = {bound:.3g} (the {'spread' if least == ONE_SIDED_MIN_LOAD else 'point'} load's bound), "
            "where the Newton iteration stops converging: h_min must be "
            f">= {bound / shrink:.3g} here" + (" (a load narrower than the elements is spread over the load vertex "
                                              "and its neighbours, so a finer mesh at the load adds nothing)"
                                              if least == ONE_SIDED_MIN_LOAD else ""))
    return min(h_max, bound / shrink)


def family_sizes(family: str, order: int) -> tuple[float, float, float, float, float]:
    """``(h_min, h_max, grading, fan, corner)`` at resolution 1 (sizes relative to ``h``) of a
    mesh family: ``"graded"`` (the per-order defaults :data:`H_MIN`, :data:`H_MAX`,
    :data:`GRADING`) or ``"hp"`` (:data:`HP`, the same for every order)."""
    if family == "hp":
        return HP["h_min"], HP["h_max"], HP["grading"], HP["fan"], HP["corner"]
    k = min(order, max(H_MIN))
    return H_MIN[k], H_MAX[k], GRADING[k], FAN, CORNER * H_MIN[k]


def mesh_spec(slab, resolution: float = 1.0, h_min=None, h_max=None, grading=None, order: int = 2,
              family: str = "graded", load_width=None, band=(), embed=False, band_scale: float = 1.0,
              fan_scale: float = 1.0) -> MeshSpec:
    """The :class:`~meshes.MeshSpec` for ``slab`` at the given knobs (validated); ``family``
    ``"graded"`` or ``"hp"`` (see the module docstring).  ``load_width`` (as ``continuum.solve``'s,
    one-sided materials; default :data:`continuum.load.ONE_SIDED_LOAD_WIDTH`): the element size
    at the load is at most ``LOAD_SIZE * load_width / resolution`` unless ``h_min`` is given.
    ``band`` (one-sided materials): a polyline in the left half, the edge of the open wedge
    (:func:`continuum.one_sided.wedge_edge`), refined to ``ONE_SIDED_BAND * h / resolution``;
    ``embed``: the band is also a line of the mesh (:attr:`meshes.MeshSpec.embed`, the mesh
    fitted to the open/closed edge, :func:`continuum.one_sided.open_edge`).  ``band_scale``,
    ``fan_scale`` (in ``(0, 1]``, one-sided materials): those sizes and that along the
    characteristics from the load scaled down (the stages of ``mesh="wedge"``,
    :data:`continuum.one_sided.WEDGE_STAGES`)."""
    resolution = checks.real("resolution", resolution, low=1e-3, high=1e3)
    band_scale = checks.real("band_scale", band_scale, low=1e-3, high=1.0)
    fan_scale = checks.real("fan_scale", fan_scale, low=1e-3, high=1.0)
    checks.choice("family", family, FAMILIES)
    f_min, f_max, f_grading, f_fan, f_corner = family_sizes(family, order)
    given = (h_min, h_max)
    h = slab.height
    lo, hi = MESH_LENGTHS
    h_max = f_max * h / resolution if h_max is None else checks.real("h_max", h_max, low=lo, high=hi)
    h_min = min(f_min * h / resolution, h_max) if h_min is None else checks.real("h_min", h_min, low=lo,
                                                                                  high=hi)
    width = load_width_of(slab, load_width)
    if width > 0 and given[0] is None:
        h_min = min(h_min, LOAD_SIZE * width / resolution)
    grading = f_grading if grading is None else grading
    if slab.material.one_sided:
        h_min = _one_sided_load_size(slab, h_min, h_max, given[0] is not None,
                                     HP["layer_ratio"] ** HP["layers"] if family == "hp" else 1.0,
                                     ONE_SIDED_MIN_LOAD if width > 0 else ONE_SIDED_MIN_POINT_LOAD)
    fan_slope = fan_size = fan_growth = fan_spread = 0.0
    if slab.material.one_sided:
        # where the horizontal family opens (a wedge below the load) the material is the
        # K1 = 0 lattice, hyperbolic: the force runs down the characteristics x = +-(h - z)/sqrt 3
        # from the load in narrow rays that the mesh must resolve
        fan_slope = 1.0 / np.sqrt(3.0)
        fan_size = fan_scale * float(min(h_max, max(h_min, ONE_SIDED_FAN * h / resolution)))
    else:
        p = characteristic_roots(slab.material.matrix)
        k = int(np.argmin(p.imag))
        if abs(p[k].imag) < FAN_WIDTH or slab.material.near_singular:
            fan_slope = float(abs(p[k].real))
            # (the hp family's h_min is its coarse size at the load, cut by layers afterwards)
            floor_size = 1e-9 * h if family == "hp" else h_min
            fan_size = float(min(h_max, max(floor_size, f_fan * abs(p[k].imag) * h / resolution)))
            if family == "hp":
                # on the coarse hp mesh a band of one size misses the fan's widening with depth
                # (measured: the error then jumps by factors up to 100 between resolutions)
                fan_growth = min(grading, HP["fan_growth"] * abs(p[k].imag) / resolution)
                fan_spread = HP["fan_spread"] * abs(p[k].imag)
    depth = slab.floor.depth if slab.floor.kind == "substrate" else 0.0
    # clamped and free walls may make singular corners (with the floor, the top, the base): grade them
    corner = 0.0 if slab.walls == "roller" else min(h_max, max(f_corner * h / resolution, 1e-9 * h))
    layers = {"load_layers": HP["layers"], "layer_ratio": HP["layer_ratio"]} if family == "hp" else {}
    if family == "hp" and corner > 0:
        layers["corner_layers"] = HP["corner_layers"]
    embed = checks.boolean("embed", embed)
    try:
        if embed and not band:
            raise ValueError("embed=True fits the mesh to a band (a line of the mesh); no band is given "
                             "(a curve of continuum.one_sided.open_edge)")
        if band:
            if not slab.material.one_sided:
                raise ValueError("band is the edge of a one-sided material's open wedge; a linear slab has none")
            layers["band"] = tuple(band)
            layers["band_size"] = band_scale * float(min(h_max, ONE_SIDED_BAND * h / resolution))
            layers["embed"] = embed
        return MeshSpec(width=slab.width, height=h, h_min=h_min, h_max=h_max, grading=grading,
                        substrate_depth=depth, fan_slope=fan_slope, fan_size=fan_size, corner_size=corner,
                        fan_growth=fan_growth, fan_spread=fan_spread, **layers)
    except MeshSizeError as err:
        # name the knob the user turned: the sizes came from resolution unless given
        knobs = [f"resolution={resolution:g}"] + [f"{k}={v:g}" for k, v in (("h_min", given[0]), ("h_max", given[1]))
                                                  if v is not None]
        raise MeshSizeError(f"{', '.join(knobs)} (order {order}, L/h = {slab.width / h:.3g}): {err}; "
                            f"lower resolution", err.elements) from None
