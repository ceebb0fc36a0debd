"""The continuum of one-sided springs: nonlinear FE for ``Material.lattice(K1, K2, one_sided=True)``.

The energy.  Each bond family ``f`` of the triangular lattice (directions ``n_f``: horizontal,
+60 and -60 degrees; stiffness per unit area ``c_f = (2/sqrt 3) k_f``) contributes only while
its strain ``eps_f = n_f . eps(u) . n_f`` is compressive:

    E(u) = int_slab sum_f c_f/2 min(eps_f, 0)**2 dA + (linear parts)/2 - F.u ,

where the linear parts are a substrate (linear elastic) and Winkler springs, and ``F`` holds
the force (spread over ``load_width`` of the top surface, or at a point: "The load's width"
below) and the weight ``-gravity`` per unit area.  ``E`` is convex, C1 and piecewise
quadratic; its minimiser is the static solution, the stress ``sigma = sum_f c_f min(eps_f, 0)
n_f n_f`` (tension positive, every family carrying only compression).  ``u`` is the *total*
displacement, so the strain that decides whether a family is open includes the gravity
pre-strain, as the bond extension of :func:`micro.solve` does.

The method (as the network's, :mod:`micro.active_set`): a regularised semismooth Newton
method over the quadrature points.  Starting from the gravity state (the linear solve under
gravity alone, itself checked for open families and iterated if needed), each step solves

    (sum_f G_f^T diag(w c_f chi_f) G_f + A_lin) d = r ,   chi_f = 1 closed, gamma open,

with ``r = F - grad E(u)`` the out-of-balance force, ``G_f`` the map from displacement dofs to
``eps_f`` at the quadrature points (weights ``w``), and ``gamma = 1e-2 |r|/|F|`` (between
``1e-9`` and ``0.1``) keeping a little of the open families' stiffness: it bounds the first
steps, where large regions open at once, and fades to a non-singular plain Newton step.  The
step is the full one when it lowers ``E`` by at least ``ARMIJO r.d`` (it then moves the
open/closed set as far as the direction says), else the exact minimiser of ``E`` along ``d``
(:func:`core.piecewise.line_search`): the energy falls at every step, and since every Newton
matrix is positive definite with eigenvalues bounded between ``EPS_OPEN`` times and once the
all-closed stiffness, the iteration converges from any start (a descent method with uniformly
bounded metrics on a convex function with a Lipschitz gradient).  Its rate is not always
fast: where two families are open over large regions (a load heavier than the slab) only one
direction is stiff there, the energy is flat along many modes and the iteration needs a
few hundred steps (``MAX_ITERATIONS``; ``benchmarks/one_sided_continuum.py`` counts them).  The
iteration stops when ``|r| <= rtol |F|`` (default 1e-10): the balance is then that of the true
one-sided energy at every quadrature point; a convex energy that keeps falling far below
its starting scale is refused as a mechanism (:class:`OneSidedConvergenceError`).  The
element matrices (one batched product of each element's strain operator with itself) are
summed into a fixed sparse pattern (computed once, the upper triangle) by one sparse product;
PARDISO then repeats only its numerical factorisation per step (``use="one_sided"`` of
:func:`core.linsolve.resolve`), and a step whose matrix is the last one's (the force's first,
every family closed, is the gravity state's) reuses its factorisation.  A mirror-symmetric
problem (a vertical force on a mirror-symmetric mesh, every gmsh mesh of a slab, over a floor
without the couplings C16, C26) is iterated on the left half of the mesh
(:mod:`continuum.symmetry`, its symmetric part), with the whole slab's energy and norms, so the steps are the whole mesh's to round-off on half the unknowns
(``info["mirror"]``; ``benchmarks/one_sided_continuum.py --speed`` times it against the whole
mesh and says where the time goes: the factorisations, one per step).  With every family
closed at every quadrature point the Newton matrix is exactly the linear stiffness of
``Material.lattice(K1, K2)`` (same quadrature), so where the linear solution keeps every
family compressed the one-sided solution *is* the linear one.

Well-posedness where a family opens.  Where the horizontal family is open the remaining
stiffness is the ``K1 = 0`` lattice: semi-definite, with the zero-energy strain ``exx =
-3 ezz, gxz = 0`` (both oblique strains zero), locally hyperbolic (stress carried along the
+-60 degree characteristics).  Where two families open only one direction is stiff.  The
problem stays well posed as long as every characteristic through an open region leaves it into
closed material or a support: the zero mode of the open region is then held by its
surroundings, as the rows of the isostatic network are held by the rows below.  Under gravity
the oblique families are compressed everywhere (``eps_+- = 3/4 eps_zz < 0``) and, with roller
walls, the horizontal family sits at exactly zero strain; the point force opens it in a wedge
below the load (where Poisson expansion pulls it) and in the lower corners of the response,
always surrounded by material where it is closed.  Measured
(``tests/test_one_sided_continuum.py``): in the paper's case the Newton matrix on the final
set without regularisation is positive definite, so the discrete problem has a unique
solution.  Under heavier loads (a force of the order of the slab's weight) two families open
over large regions, the matrix on the final set is singular and the displacement there is
not unique; the stress still is: the energy is strictly convex in the strain of every
closed family (``c/2 min(e, 0)^2`` has a derivative with Lipschitz constant ``c``, so two
minimisers ``u1, u2`` have ``sum w/(2c) (s(u1) - s(u2))^2 <= E(u1) - E(u2) = 0``).

The floor stress in the mesh limit (``benchmarks/one_sided_continuum.py --bench`` measures
all of this in one run).  In the paper's case the relative L2 error of the floor response
falls with the mesh, but its maximum does not: it sits on the steep inner flank of each peak
(``|x|`` about 0.36-0.38 h, inside the open wedge just short of its edge at the floor), and
the difference between a level and the same order at twice the resolution stays at a few
per cent of the response's peak at every resolution measured, on the graded meshes and on
nested uniform refinements of one mesh alike; the centre of the double peak keeps falling
too, as in the networks as they grow, while the peak position and height stay.  What it is
not: the reference (the finest solves differ from each other as much as from the coarse
ones), the recovery of the floor stress (it is the consistent reaction of
:mod:`continuum.floor_traction`; the stress of the strain at ``z = 0`` is further off), the
quadrature of the kinked energy in the elements an open/closed boundary cuts (a degree-6
rule moves the floor stress by less than the error and not towards the reference; but see
"Integrating the kink" below: the rule moves it by about as much as the mesh does), the
Newton iteration (its residual is at round-off).  What the measurements point to: inside the open wedge only the
oblique families are stiff, ``sigma = s_+ n_+ n_+ + s_- n_- n_-``, and equilibrium makes each
``s_+-`` constant along its own direction (up to the weight): the wedge carries onto the
floor, undamped, what its boundary feeds in, and the flank's floor stress is the oblique
stress fed in high on the far side of the wedge, below the load, where a sliver in which the
other oblique family opens as well runs along the wedge boundary, about one element wide at
every resolution (its area falls with the mesh; ``--bench`` prints it).  The error is then
that of open/closed structures at the scale of the mesh and of their transport through the
wedge, not a power of the element size.  Refinement driven by the open/closed state does
not cure it either: splitting, three times over, every element a switching boundary cuts
(with its neighbours) left the difference between successive meshes at a few per cent of the peak,
still on the flank, while the Newton iterations grew several-fold on the refined meshes.
The stress is unique on each mesh (above), so the answer is reproducible; its pointwise floor
value is known to a few per cent of the response's peak, which is well under one per cent
of the floor stress *with* the weight, the norm of ``rtol`` (:func:`continuum.solve`: each
level checked at twice the resolution, stopped with a warning where the estimate stalls).

Integrating the kink (``intorder``).  The energy of an element an open/closed boundary cuts is
the integral of a kinked function, and how it is integrated is part of the discretisation.
The default is the linear solve's rule up to P2 (degree 2 for P2, three points: each point open
or closed) and degree 12 from P3 on (:func:`default_intorder`); ``intorder=k`` a rule of degree ``k`` (up to :data:`MAX_INTORDER`); ``intorder="exact"``
(P2 only) integrates the energy, its gradient and its generalised Hessian exactly over each
element's compressed part (:mod:`continuum.clipped`: the P2 strain is linear, the part a
triangle cut by a line), which makes the discrete problem the Galerkin restriction of the
one-sided energy, with no quadrature error, and the line search exact
(:meth:`_Energy.line_search`).  Measured (``benchmarks/one_sided_continuum.py --agreement``,
paper's case, load over d, every variant on the same meshes; ``one_sided_agreement.txt``): the
rule moves the floor response by about as much as the mesh does.  At resolution 1 degree 2
and "exact" give centre/peak 0.130 and 0.146 (the largest difference of the two responses, 1.7e-2
of the peak, is at the centre), higher rules tend to "exact" (degree 6 closer than 2, a test: 16 closer still), and P3 on the linear solve's rule (degree 4)
is 3-5e-2 of the peak off the others (centre/peak 0.08-0.09, where P3 with a degree-12 rule
gives 0.12): the apparent disagreement between P2 and P3 of earlier measurements was P3's
rule, now degree 12 by default.  As the mesh is refined the variants meet: at resolution 8 (1.28M unknowns) "exact" and
degree 2 are 4.4e-3 of the response's peak apart, 5.3e-4 in the norm of ``rtol``, and five
references of two mesh families and both integrations (1.0-2.8M unknowns) are at most 8.8e-4
apart: what the floor stress of the paper's case is known to (the centre of the double peak
still drifts at 2.8M unknowns: centre/peak 0.122 at resolution 8, 0.114 at 12; the drift is the
uniform load's, whose ends are singular points whose rays the open wedge carries to the floor: a
``cos2`` load of the same second moment settles there, ``--smooth``); "exact" also falls faster between the last
two levels (5.1e-3 of the peak from resolution 4 to 8 against 9.3e-3) and takes fewer Newton
steps (19 against 27 at resolution 1, 31 against 48 at resolution 2).  It is not the default:
at the resolutions of ordinary solves (0.5-2) it is no closer to the two references than the
degree-2 rule, and the recorded one-sided results are the default's.  The free top surface is
where the two integrations differ in kind: there the oblique families carry nothing, so they
sit at zero strain and any force opens them at some top vertex, which "exact" sees and the
rule's interior points do not.

Meshes aligned with the lattice (``continuum.solve(..., mesh="aligned")``, :mod:`meshes.aligned`,
:func:`aligned_spec`).  Rows of equilateral triangles whose edges run along the three bond
directions, so that the +-60 degree characteristics of the open wedge and the horizontal
family are mesh lines, graded towards the load by red refinement (green closure in the
transition layers).  They do not cure the mesh limit above (``benchmarks/one_sided_continuum.py
--aligned`` measures it): in the paper's case the largest difference of the floor response
between successive aligned levels (every element halved) stays at a few per cent of its peak,
on uniform and on graded aligned meshes alike, as on the gmsh meshes, and it moves to the
centre of the double peak, which keeps falling with the mesh; the aligned meshes are not more
accurate than the graded ones at any resolution measured, and need more Newton iterations
at the same unknowns, so they are a keyword, not the default.  What does change the picture
is the width of the slab at the same ``F / (g h^2)``: in narrower slabs (``L/h`` 1.2 and 2,
the walls closer to the open wedge) the same aligned levels converge, slowly (the difference
between levels falls by about 1.8 and 4.8 per halving), while at the paper's ``L/h = 3.2`` it
does not fall.  The one-sided networks behave the same way as they grow (their centre/peak
keeps falling): P1 on the aligned mesh of spacing ``d`` has the network's bonds as its
element edges and gives nearly the network's floor response, so the network growing and this
continuum's mesh being refined are nearly one sequence, and the pointwise floor response of the
one-sided continuum in the paper's geometry is not known better than a few per cent of its
peak by any discretisation tried.  The load point matters most: refining the mesh at the load
alone, everything else fixed, moves the floor response by several per cent of its peak at
every halving of the element size there, back and forth, the centre of the double peak and
the peak's height most, with no sign of a limit, while the Newton iterations grow several-fold
(on aligned and graded meshes alike).  A point force has no finite energy, and without
linearity nothing makes its solution the limit of spread loads: the element size at the load
acts as the load's width, and the network, whose force acts on one particle, has its own
(``d``).  (All of the above was measured with the point force, before the load's width below.)

The load's width.  So the load of this continuum is not a point force: ``continuum.solve``
spreads it uniformly over ``load_width`` lattice spacings of the top surface, centred at ``x =
0`` (default :data:`continuum.load.ONE_SIDED_LOAD_WIDTH` = 1 d, ``info["load"]``), the
traction ``F / w`` over ``|x| < w/2``.  Why this one: a network's force on a top-row particle
is, coarse-grained, a traction over that particle's cell of the top surface, width ``d``:
forces on every top particle sum to the uniform traction (``micro.solve(top_force=...)``
against a uniform pressure), as the weight per particle is spread over its cell's area; the
loaded particle's two oblique bonds reach the row below at ``x = +-d/2``, the ends of this
load; and in the paper's case it gives the network's centre/peak (0.12, below).  A ``cos^2``
profile of width ``d`` (narrower: half the second moment) gives about half that centre, which
moves more with the mesh.  The traction is lumped onto the top vertices by their hats
(:func:`continuum.fem.spread_load`), so that every vertex is pushed: the consistent P2 load of
a traction varying within a facet pulls the facet's end vertex up, which a tension-free
material cannot hold, and the energy fell without bound (measured for the uniform load: the
residual stuck at 4e-3; the ``cos^2`` load that stalled at 3e-5 in an earlier session, on a
mesh not kept, is the same pull by its tails, to judge by the sign of its vertex shares).  Such a stagnating step is now refused at once
(``STALLED_STEPS``).  The element size at the load is at most ``LOAD_SIZE * w / resolution``
(:mod:`continuum.resolution`: ten elements across the load at resolution 1).

With the width fixed the floor response converges under mesh refinement, slowly: in the
paper's case (``benchmarks/one_sided_continuum.py --width``) the largest difference between
successive levels is 3.6e-2, 4.0e-2, 1.8e-2, 1.4e-2 of the peak from resolution 0.25 to 4 (4k
to 344k unknowns, 23-48 Newton iterations), while the point force on the same meshes does not
fall (5.7e-2, 5.3e-2, 6.2e-2); it sits on the peak's steep inner flank (``|x|`` 0.37-0.39 h),
where the open horizontal region meets the floor and the response has a corner (next
section).  On the 10-row slab the difference halves from resolution 0.25 to 1 (a test), and not
beyond (3.7e-2, 1.8e-2, then 2.1e-2 from resolution 1 to 2).  Not what limits it: the floor mesh
there (a band of elements 0.1 d / resolution at the floor under the flank: 3.3e-2, 2.2e-2) or
the load's ends (grading the mesh to 0.01 d / resolution at ``x = +-d/2`` brings back the point
force's behaviour: 2.6e-2, 2.2e-2, 2.5e-2 with 82-221 Newton iterations; the traction's jump
is a singular point too).  The issue's ``1e-3`` of the peak is far from reached (1.4e-2 at 98k
unknowns against 344k).  The width -> 0 behaviour: below the element size at the load the
spread load is lumped onto the load vertex and its neighbours in shares proportional to
``w`` and tends to the mesh's point force (a test), whose answer has no mesh limit (above);
above it the answer moves with the width more than with the mesh (centre/peak 0.40, 0.27,
0.13, 0.01, -0.05 for 4 d to d/4, the same to 0.015 at two resolutions; at d/8, d/16 -0.059,
-0.061 at resolution 1 and -0.083, -0.083 at resolution 2: on each mesh the narrowing loads
settle, but where still moves with the mesh, so whether a narrow-load limit exists is open;
it is far from the network's answer either way).  The point force has no finite-energy solution, so there is no point-force continuum
problem to converge to, and a nodal force on a mesh is no load of a fixed width; the width
is part of the model, as the particle's size is part of the network.  ``load_width=0``
keeps the point force.  Where the continuum is well
resolved: the floor force (to round-off), the peak's position, the open regions, the L2 norm
of the floor response; pointwise, to about 1e-2 of the peak at a fixed width.

Where the pointwise error comes from (``benchmarks/one_sided_continuum.py --wedge``, paper's case,
P2, load over ``d``, every variant against a much finer solve of the same run).  The largest
error of the floor response sits at a *corner* of the response at the wedge's foot, where the
edge of the region in which the horizontal family is open meets the floor (``|x|`` about
0.40-0.41 h, just outside the inner flank; no jump: the L2 norm converges, and the reference's
response is continuous there).  Outside the corner the response falls linearly (by about 0.8
of its peak per h, local exponent 1.0-1.1 of the drop from the peak), inside it rises along the
steep inner flank (about 5 peaks per h), rounded off over the last 0.01-0.02 h (local exponents
1.45-1.90 of the drop over 0.005-0.04 h on the finest solves: the corner smeared over the
elements there).  A corner whose position is off by ``delta`` gives a pointwise error of about
the slope jump times ``delta``: 6 peaks per h times 0.003 h is 1.8 % of the peak, the size of the errors measured (on the
graded and wedge meshes; on meshes fitted to the edge the corner stays within 0.002-0.004 h and the
error stays at 1-2 %: the level inside the wedge, "Meshes fitted to the open/closed edge" below).  The corner is where the
open/closed interface of the horizontal family, a free boundary running from the load to the
floor, ends, so its position is that of the whole edge: on the graded mesh the edge crosses
elements of ``h_max`` (0.04 h / resolution) and the foot moves inwards with every level
(``|x|/h`` 0.427, 0.427, 0.413, 0.408 at resolution 0.5, 1, 2, 4; the finest solve measured,
559k unknowns with every size halved per level and the band below, 0.404).  Refining a band of
elements ``ONE_SIDED_BAND * h / resolution`` along the edge (``mesh="wedge"``: the edge found by
a first solve at a quarter of the resolution, :func:`wedge_edge`, :attr:`meshes.MeshSpec.band`)
brings the foot at resolution 1 to within 0.007 h of the finest solve (``|x|/h`` 0.4147 against
0.4075; graded 0.4271) and its pointwise error to 0.6 of the graded mesh's (1.3e-2 against
2.2e-2 of the peak) at 1.2 times the unknowns, but not at resolution 2 (1.0e-2 against 8.4e-3;
on 6- and 10-row slabs the gain is mixed: differences between levels 2.2e-2, 2.3e-2, 6.6e-3
against 3.7e-2, 1.8e-2, 2.1e-2 at 10 rows, resolution 0.25 to 2), and the corner still moves
by about 0.003 h per halving of every element, so the maximum norm falls slowly whatever the mesh.  The edge itself is steeper than the
characteristics (``|x| / (h - z)`` 0.36-0.51 against ``1/sqrt 3``), so the +-60 degree
characteristics from the load's ends leave the wedge at once and reach the floor at ``|x|``
about 0.6 h through closed material, where the response has no feature (the differences there
are below 2e-3 of the peak).  What the load's ends do set is the *level* of the response inside
the wedge: refining only the elements at the load (0.2, 0.1, 0.05, 0.025 d at resolution 1 on
the wedge mesh) moves centre/peak by up to 0.025 (0.115, 0.116, 0.141, 0.131), bands of 0.005 h
and 0.0025 h along the characteristics from ``x = +-d/2`` move it to 0.119 and 0.108 (31 and 154
Newton iterations; the finest solves measured: 0.107 to 0.119) -- although the same bands on the graded mesh
at resolution 1, without the wedge's band, gave its lowest error in one run (1.0e-2 of the peak,
relative L2 3.7e-3, 64k unknowns), and a ``cos^2`` load of the same width moves as much (0.045, 0.058, 0.068),
so the traction's jump is not the only cause: the open/closed structure at the load, at the
scale of the elements there, feeds the wedge.  The sliver where a second family opens runs
along the wedge's edge near the load (``z > 0.7 h``).  The issue's target, ``1e-3`` of the
response's peak in 5 s, is not met: the wedge mesh at resolution 1 is 1.3e-2 from the wedge
mesh at resolution 4 (the graded mesh at resolution 1: 2.2e-2), and the finest solves differ
from each other by 8.6e-3 (graded against wedge at resolution 4, 344k and 378k unknowns); in
the norm of ``rtol`` (the total floor stress, the weight included) that is 1.6e-3 (graded
2.6e-3), in the relative L2 norm of the response 7.9e-3 (graded 9.7e-3).  In the norm of
``rtol`` the graded mesh at resolution 2 is within 9.9e-4 of the reference (the times of every variant: ``benchmarks/results/one_sided_wedge.txt``).
(This paragraph's ``mesh="wedge"`` is the one-pass mesh of before :data:`WEDGE_STAGES`; what the
staged mesh does, for the uniform and the smooth load: the README, "Where the pointwise error
comes from" and "The issue's target with the smooth load".)

Meshes fitted to the open/closed edge (``benchmarks/one_sided_continuum.py --fitted``, section 9,
paper's case, P2, load over ``d``).  The edge as a curve (:func:`open_edge`: where ``eps_h``
falls to zero on levels graded towards the floor, its foot extrapolated) made a line of the
mesh (:attr:`meshes.MeshSpec.embed`: nodes and element edges on it, the foot a floor vertex,
the band's sizes along it), from a first graded solve, then iterated (each next mesh fitted to
the blend of the edge it was fitted to and the edge it gave) does not make the floor response
converge faster, and does not settle: (1) the solution's edge does not follow the mesh line
(fitted to a foot at 0.444 h the solve's own edge lands at 0.407 h), and the response's corner
hardly moves when the line is moved by hand (feet of the line 0.395-0.42 h: the corner stays at
0.4055-0.4095 h at resolution 1, 0.404-0.4055 h at resolution 2), so the corner is not pinned by
the mesh; (2) the foot of the edge found from a solve jitters by about 0.004 h from pass to pass
on the same resolution (0.4067, 0.4155, 0.4095, 0.4147 at resolution 1): near the foot the
strain is discontinuous between elements and on a rigid floor ``eps_h`` vanishes on the floor
itself, so the edge there is known to an element, and the fixed point is not sharper than the
mesh; (3) what the maximum error is made of at these sizes is the *level* inside the wedge, not
the corner's position: moving the line (or the element size at the load) moves centre/peak by
up to 0.02 (0.104-0.125) and the response by 1-2 % of its peak, while the corner stays.  The
two finest solves, fitted and wedge meshes at resolution 4 (381k and 378k unknowns), differ by
9.9e-3 of the peak (at the centre: centre/peak 0.109 against 0.119; relative L2 9.7e-3, 1.2e-3
in the ``rtol`` norm) and two passes of the fitted one by 5.8e-3 (at the corner), so no
reference is good to 1e-3 pointwise.  Against them (A fitted, B wedge): the fitted mesh at
resolution 1 is 1.3e-2 / 1.8e-2 of the peak after one pass, 1.1-2.2e-2 / 1.6-2.4e-2 over four
passes; the wedge mesh 1.1e-2 / 1.3e-2, the graded mesh 2.3e-2 / 2.2e-2; at resolution 2 fitted
0.6-1.4e-2 / 0.6-0.8e-2, wedge 7.8e-3 / 1.0e-2, graded 1.3e-2 / 8.4e-3 (the times of every
variant: ``benchmarks/results/one_sided_fitted.txt``).  The element size at the load sets
the level, not the corner: 0.2, 0.1, 0.05, 0.025 d give centre/peak 0.099, 0.114, 0.122, 0.123
on one fitted mesh (0.108, 0.130, 0.141, 0.131 graded) with the corner within 0.001 h (0.4061-
0.4069 h; graded 0.4175-0.4187 h), so a fitted mesh would have to resolve the load's region
as well, and that has shown no limit at these sizes.  So the fitted mesh is a measurement, not a
``mesh=`` option: it is not more accurate than the wedge mesh at equal resolution, and each pass
costs a solve.

The initial-stress (geometric stiffness) term.  A body pre-stressed by ``sigma0`` (here the
gravity state, ``sigma0_zz = -g (h - z)``) has, at second order in the displacement, the extra
energy ``1/2 int sigma0 : (grad u^T grad u) dA``.  It does not appear here, on purpose: the
networks it is compared with (:func:`micro.solve`) are geometrically linear (bond extension
``e = n . (u_j - u_i)`` about the reference positions, no ``t/l (I - n n)`` term), so their
stabilisation by gravity is only that gravity *closes* bonds, which the total strain above
already holds.  The term is also of relative size ``|sigma0| / c ~ g h / K``, which in a
linear model is arbitrary (the stress response depends on ``F / (g h^2)`` and ``K2/K1`` only):
adding it would make the continuum depend on the absolute load, which the networks do not.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from skfem import Basis, ElementVector, MeshTri, asm
from skfem.quadrature import get_quadrature
from skfem.refdom import RefTri

from core import checks, linsolve
from core.diagnostics import ModelWarning, PicklableError
from core.piecewise import line_search
from meshes import AlignedSpec

from . import clipped, symmetry
from .fem import (
    LOAD_PROFILES,
    FEResult,
    Region,
    _elastic_form,
    _facet_dofs,
    balance,
    displacement_element,
    essential_dofs,
    facets_of,
    slab_load,
    split,
    spread_load,
    winkler_matrix,
)
from .fem import _mirror as _mirror_map
from .load import ONE_SIDED_LOAD_PROFILE, load_width_of
from .solution import ContinuumSolution

#: names of the three bond families, in the order of ``Material.families``
FAMILIES = ("horizontal", "+60", "-60")
#: ``gamma = REGULARISATION |r| / |F|`` of the open families in the Newton matrix ...
REGULARISATION = 1e-2
#: ... kept between these (the lower one only keeps the matrix non-singular)
EPS_OPEN, GAMMA_MAX = 1e-9, 1e-1
#: a family counts as closed in the Newton matrix up to this strain, relative to the largest
#: strain: the horizontal family of the gravity state sits at exactly zero (round-off either side)
CLOSED_TOL = 1e-12
MAX_ITERATIONS = 500
#: the element order of ``continuum.solve`` for a one-sided material when none is given: P3
#: (on its degree-12 rule) gives no better floor stress than P2 at the same unknowns
#: (``benchmarks/one_sided_continuum.py --agreement``)
DEFAULT_ORDER = 2
#: the resolution of a scene's one-sided continuum when the scene sets neither rtol nor a resolution
SCENE_RESOLUTION = 0.5
#: the lattice-aligned mesh (``continuum.solve(..., mesh="aligned")``, :func:`aligned_spec`) at
#: resolution 1: rows of the coarse mesh (its edge ``2 h / (sqrt 3 rows)``), rounds of red
#: refinement towards the load and the radius of the first, relative to ``h``: about the
#: unknowns of the graded mesh at the same resolution
ALIGNED_ROWS, ALIGNED_LEVELS, ALIGNED_RADIUS = 32, 3, 0.25
#: the highest degree of scikit-fem's quadrature rules on triangles (``intorder`` above it is refused)
MAX_INTORDER = 19
#: the degrees whose rules on triangles have a weight <= 0 (3 and 7), refused by :func:`check_intorder`
SIGNED_INTORDERS = tuple(d for d in range(MAX_INTORDER + 1) if np.min(get_quadrature(RefTri, d)[1]) <= 0)
#: the quadrature degree of the one-sided energy for P3 and above when none is given: the linear
#: solve's degree ``2 (order - 1)`` (4 for P3) decides open and closed on too few points, and its
#: floor stress is 3-5e-2 of the response's peak off every other discretisation in the paper's
#: case, where degree 8 is within 1e-3 of the rules' limit and 12 within 4e-4 at resolution 1
#: (``benchmarks/one_sided_continuum.py --agreement``)
HIGH_ORDER_INTORDER = 12


def default_intorder(order: int) -> int:
    """The quadrature degree of the one-sided energy at element ``order`` when none is given:
    the linear solve's (``max(2, 2 (order - 1))``: 2 for P1 and P2) up to P2, and
    :data:`HIGH_ORDER_INTORDER` from P3 on."""
    return max(2, 2 * (order - 1)) if order <= 2 else max(HIGH_ORDER_INTORDER, 2 * (order - 1))


def check_intorder(intorder, order: int) -> tuple:
    """``(degree, exact)`` of a valid ``intorder`` at element ``order``: a quadrature degree in
    ``[2 (order - 1), MAX_INTORDER]`` (``None``: :func:`default_intorder`), or ``"exact"``
    (order 2 only; the degree is then the degree-2 rule's, whose three points carry the strain);
    anything else is refused by name, before any work (:func:`continuum.solve` calls it first)."""
    low = 2 * (order - 1)
    if isinstance(intorder, str):
        if intorder != "exact":
            raise ValueError(f"intorder must be an integer in [{low}, {MAX_INTORDER}] (a quadrature degree) or "
                             f"'exact' (order 2), got {intorder!r}")
        # "exact" (P2): the energy integrated exactly over each element's compressed part
        # (:mod:`continuum.clipped`), on the strain at the three points of the degree-2 rule
        if order != 2:
            raise ValueError(f"intorder='exact' integrates the one-sided energy exactly where the strain is "
                             f"linear in each element: order 2 (P2), got order={order}; give a quadrature "
                             f"degree in [{low}, {MAX_INTORDER}] for order {order}")
        return default_intorder(order), True
    if intorder is None:
        return default_intorder(order), False
    degree = checks.integer("intorder", intorder, low=low, high=MAX_INTORDER)
    if degree in SIGNED_INTORDERS:
        # a weight <= 0 makes the energy summed on the rule's points non-convex where an element is
        # part open (a closed point of negative weight): the Newton matrix is indefinite there
        raise ValueError(f"intorder={degree}: scikit-fem's degree-{degree} rule on triangles has a weight <= 0, so "
                         "the one-sided energy on its points is not convex where an element is part open (the "
                         f"Newton matrix indefinite); give a degree in [{low}, {MAX_INTORDER}] other than "
                         f"{', '.join(map(str, SIGNED_INTORDERS))}" + (" or 'exact'" if order == 2 else ""))
    return degree, False


#: the exact line search (P2 integrated exactly) stops when the energy's slope along the step is
#: this share of its slope at the start, or after this many trial steps
LINE_TOL, LINE_STEPS = 1e-12, 60
#: the smallest Newton tolerance (relative to the load, the weight included): the balance reaches
#: 2-8e-15 of the load on the paper's meshes at resolution 0.5-1, a tolerance of 1e-15 ran
#: into max_iterations
RTOL_MIN = 1e-13
#: a point force whose load (norm) is below this share of the whole load, the weight included,
#: is balanced to ``rtol / FORCE_SHARE`` of itself (the tolerance of its iteration tightened in
#: proportion, :func:`_force_rtol`): the plain ``rtol`` of the whole load took no Newton step for
#: a force of 1e-12 of the weight, whose response came out as the gravity state's (99 % off), and
#: one step at 1e-11 (83 % off) ...
FORCE_SHARE = 1e-1
#: ... down to the round-off, where the response of a force balanced to ``RTOL_MIN`` of the load
#: would be off by more than this share of itself: refused
FORCE_RESOLVED = 1e-3
#: a full Newton step is taken when it lowers the energy by this share of ``r.d``
ARMIJO = 1e-4
#: an energy this many times below its starting scale means a mechanism (no minimiser) ...
UNBOUNDED = 1e8
#: ... as do this many successive full steps that change neither the open/closed set nor the
#: out-of-balance force (relative change below ``STALLED``): the step repeats for ever (a full
#: step on an unchanged set that balanced anything would change the force by its own size;
#: integrated exactly, the cut elements along a mechanism move a little at each step, changing
#: the force by about 1e-4 of itself, where the quadrature's points change it by round-off)
STALLED_STEPS, STALLED = 3, 1e-3
#: ... while the out-of-balance force is at least this share of the load: a mechanism that the
#: load drives leaves the load's part along it out of balance (measured 5e-3 to 6e-2 of the
#: load; a pull of 1e-2 of the force, above 1e-3).  Near the minimiser the regularisation is
#: small and a soft mode can repeat a full step that changes neither set nor force for many
#: steps before a family closes: a narrow load (``load_width=0.01``) on a wedge mesh was refused
#: as a mechanism at 7e-6 of the load and, not stopped, balanced to 4e-11 in 221 steps
STALLED_RESIDUAL = 1e-4


def _dot(a, b) -> float:
    # no BLAS ddot: threaded, it competes with the sparse solvers' threads on a busy machine
    return float(np.einsum("i,i->", a, b))


def _norm(a) -> float:
    return float(np.sqrt(_dot(a, a)))


class OneSidedConvergenceError(PicklableError, RuntimeError):
    """The Newton iteration did not balance the one-sided energy (within ``max_iterations``, or
    there is no minimum).  ``trace``: the iteration so far (``NewtonTrace.as_dict``), ``u``:
    the last iterate (all dofs)."""

    def __init__(self, message, trace=None, u=None):
        super().__init__(message)
        self.trace = trace.as_dict() if trace is not None else None
        self.u = u


def check_supported(slab, force=None):
    """Refuse the one-sided problems without a stable equilibrium (before meshing)."""
    if slab.gravity <= 0.0:
        raise ValueError(
            "gravity must be > 0 for a one-sided material (Material.lattice(..., one_sided=True)): the "
            "weight pre-compresses the bond families; without it every family far from the load sits at "
            "zero strain and the network it stands for is a mechanism (micro.solve refuses it too)")
    if slab.walls == "free":
        raise ValueError(
            "walls must be 'roller' or 'clamped' for a one-sided material: with free walls gravity spreads "
            "the slab sideways, the horizontal family opens everywhere and the oblique families alone "
            "are a mechanism that the weight drives (no static equilibrium, as for the network)")


class _Energy:
    """The one-sided energy of the slab region on the free dofs, with a fixed-pattern Newton matrix.

    ``Gl`` (F, E, Q, Nb): ``eps_f`` at quadrature point ``q`` of element ``e`` per unit value
    of its local dof ``i``; ``k`` (F, E, Q): ``c_f w_eq``; ``dofs`` (Nb, E) the element dofs.

    ``mirror`` (a :class:`continuum.symmetry.Mirror`, or None): the energy is that of the left
    half of a mirror-symmetric problem (``basis`` over the left elements, ``free`` without the
    right half's dofs and the axis' ``u_x``).  A symmetric field's energy is then twice the
    half's, and its out-of-balance force is the half's at the left dofs and twice it on the
    axis: :meth:`norm` and :attr:`scale` give the whole slab's values, so that the iteration
    (its regularisation, line searches and stops) is the whole mesh's, on half the unknowns.
    """

    def __init__(self, basis, n_f, c_f, free, n_u, A_lin, mirror=None, exact=False):
        grads = [basis.basis[i][0].grad for i in range(basis.Nbfun)]  # each (2, 2, E, Q)
        G = np.stack(grads, axis=-1)  # (2, 2, E, Q, Nb): d(u_a)/d(x_b)
        self.Gl = np.einsum("fa,fb,abeqi->feqi", n_f, n_f, G)
        self.k = c_f[:, None, None] * basis.dx[None]
        self.c_f = np.asarray(c_f, dtype=np.float64)
        # exact integration (P2: the strain linear in each element, :mod:`continuum.clipped`):
        # the element's energy, force and generalised Hessian over its compressed part,
        # from the strain at the three points of the degree-2 rule
        self.exact = bool(exact)
        if self.exact:
            self._P = clipped.vertex_map(basis.quadrature[0])
            self._area = basis.dx.sum(axis=1)  # (E,)
            self._full = self.k[..., None] * np.eye(self.k.shape[2])  # (F, E, Q, Q): every point closed
        self.dofs = basis.element_dofs  # (Nb, E)
        self.n_u = n_u
        self.free = free
        self.A_lin = A_lin
        self.mirror = mirror
        self.scale = 1.0 if mirror is None else 2.0
        self._w2 = None
        if mirror is not None:
            w2 = np.full(n_u, 2.0)
            w2[mirror.axis] = 4.0
            self._w2 = w2[free]
        self._nf = len(free)
        self._indices = None
        # the all-closed elements' upper entries and their sum on the pattern, by the weights' ndim
        self._closed_upper = {}

    def norm(self, r) -> float:
        """The whole slab's Euclidean norm of a force ``r`` on the free dofs."""
        return _norm(r) if self._w2 is None else float(np.sqrt(np.einsum("i,i,i->", self._w2, r, r)))

    def open_fractions(self, eps, tol=0.0) -> list:
        """The open fraction (by area) of each family of the whole slab at the strains ``eps``
        (F, E, Q): open where ``eps_f > tol``, at the quadrature points, or exactly where
        integrated exactly (on a mirrored half the +60 and -60 families are each other's images)."""
        area = self.k.sum(axis=(1, 2))
        if self.exact:
            a_open = self.open_parts(eps, tol).sum(axis=-1)  # (F, E)
            o = [float(a_open[i].sum() / self._area.sum()) for i in range(3)]
        else:
            o = [float(np.sum(self.k[f] * (eps[f] > tol)) / area[f]) for f in range(3)]
        if self.mirror is not None:
            o[1] = o[2] = 0.5 * (o[1] + o[2])
        return o

    def _pattern(self):
        """The fixed pattern (made on the first matrix: a solution's energy may never need one):
        the upper triangle (CSR) of the element entries between free dofs and the linear
        part's; ``_sum`` (entries x element pairs) adds each element's upper pair ``i <= j`` into
        its entry, ``_A_data`` the linear part's values on the pattern (fixed)."""
        fmap = -np.ones(self.n_u, dtype=np.int64)
        fmap[self.free] = np.arange(self._nf)
        nf = self._nf
        F, E, Q, Nb = self.Gl.shape
        self._GlT = np.ascontiguousarray(self.Gl.transpose(1, 0, 2, 3).reshape(E, F * Q, Nb))
        self._iu, self._ju = np.triu_indices(Nb)
        ld = fmap[self.dofs].T  # (E, Nb)
        I, J = ld[:, self._iu], ld[:, self._ju]
        keep = (I >= 0) & (J >= 0)
        A_lin = self.A_lin
        A_ff = sp.triu(A_lin[self.free][:, self.free]).tocoo() if A_lin is not None else sp.coo_matrix((nf, nf))
        # a local pair is one entry of the upper triangle whichever of its dofs is numbered first
        rows = np.concatenate([np.minimum(I, J)[keep], A_ff.row])
        cols = np.concatenate([np.maximum(I, J)[keep], A_ff.col])
        key = rows.astype(np.int64) * nf + cols
        ukey, slot = np.unique(key, return_inverse=True)
        self._indices = (ukey % nf).astype(np.int32)
        self._indptr = np.searchsorted(ukey // nf, np.arange(nf + 1)).astype(np.int32)
        n_el = int(keep.sum())
        self._sum = sp.csr_matrix((np.ones(n_el), (slot[:n_el], np.flatnonzero(keep.ravel()))),
                                  shape=(len(ukey), keep.size))
        # each element pair's entry (E, pairs), -1 where a dof is fixed: the moved elements' changes
        self._slot = np.full(keep.shape, -1, dtype=np.int64)
        self._slot[keep] = slot[:n_el]
        self._A_data = np.bincount(slot[n_el:], weights=A_ff.data, minlength=len(ukey))

    def strains(self, u) -> np.ndarray:
        """``eps_f`` (F, E, Q) of the displacement ``u`` (n_u,)."""
        return np.einsum("feqi,ie->feq", self.Gl, u[self.dofs])

    def _vertex(self, eps) -> np.ndarray:
        return eps @ self._P.T

    def _cut(self, eps, tol):
        """The vertex values less ``tol`` (F, E, 3), the number of them ``<= 0`` (F, E), and the
        family and element indices of the elements the level ``eps_f = tol`` cuts."""
        v = self._vertex(eps) - tol
        n = (v <= 0.0).sum(axis=-1)
        f, e = np.nonzero((n == 1) | (n == 2))
        return v, n, f, e

    def open_parts(self, eps, tol=0.0) -> np.ndarray:
        """Integrated exactly: ``int lambda_v dA`` (F, E, 3) over the part of each element where
        ``eps_f > tol`` (``lambda_v`` the element's barycentric functions): summed over ``v`` the
        open part's area, divided by it the barycentric coordinates of its centroid.  The open
        part is integrated itself (the region where ``-(eps_f - tol) <= 0``), not as the
        element less its closed part, so that a sliver has its own area, not a difference."""
        v, n, f, e = self._cut(eps, tol)
        rows = np.where((n == 0)[..., None], self._area[None, :, None] / 3.0, np.zeros(v.shape))  # the full mass's row sums
        rows[f, e] = clipped.region_mass(-v[f, e], self._area[e]).sum(axis=-1)
        return rows

    def _cut_mass(self, v, f, e) -> np.ndarray:
        """``c_f`` times the mass matrices (m, Q, Q), in the points' basis, of the part of the
        cut elements ``(f, e)`` where the vertex values ``v`` are ``<= 0``."""
        M = clipped.region_mass(v[f, e], self._area[e])
        return self.c_f[f][:, None, None] * (self._P.T @ M @ self._P)

    def _mass(self, eps, tol=0.0) -> np.ndarray:
        """``c_f`` times the mass matrices (F, E, Q, Q) of the part of each element where
        ``eps_f <= tol`` (exact integration)."""
        v, n, f, e = self._cut(eps, tol)
        W = self._full * (n == 3)[..., None, None]
        W[f, e] = self._cut_mass(v, f, e)
        return W

    def stresses(self, eps) -> tuple:
        """``(s, energy)``: the family stresses times weights ``s`` (F, E, Q) whose
        :meth:`internal_force` is the energy's gradient, and the one-sided energy of the
        strains ``eps`` (the whole slab's when mirrored: times :attr:`scale`, by the caller)."""
        if not self.exact:
            neg = np.minimum(eps, 0.0)
            s = self.k * neg
            return s, 0.5 * float(np.einsum("feq,feq->", s, neg))
        v, n, f, e = self._cut(eps, 0.0)
        s = np.where((n == 3)[..., None], self.k * eps, 0.0)
        s[f, e] = (self._cut_mass(v, f, e) @ eps[f, e][..., None])[..., 0]
        return s, 0.5 * float(np.einsum("feq,feq->", s, eps))

    def closed(self, eps, tol) -> np.ndarray:
        """Where each family counts as closed in the Newton matrix: at the quadrature points
        (F, E, Q), or, integrated exactly, at the elements' vertices (F, E, 3)."""
        return (self._vertex(eps) if self.exact else eps) <= tol

    def newton_weights(self, eps, gamma, tol) -> np.ndarray:
        """The Newton matrix's family weights: ``chi`` (F, E, Q), 1 closed and ``gamma`` open,
        or, integrated exactly, ``c_f`` times the mass matrices (F, E, Q, Q) of the closed part
        plus ``gamma`` times those of the open part."""
        if not self.exact:
            return np.where(eps <= tol, 1.0, gamma)
        Mc = self._mass(eps, tol)
        return Mc + gamma * (self._full - Mc)

    def line_search(self, e, c, quad, lin) -> float:
        """The exact minimiser in ``(0, 1]`` of the energy along a step whose strain change is
        ``c`` from ``e`` (both (F, E, Q)); ``quad``, ``lin`` as :func:`core.piecewise.line_search`.

        Integrated exactly, ``phi'(alpha) = sum_f c_f int_T- (e + alpha c) c + alpha quad + lin``
        (``T-`` the compressed part at ``alpha``) is continuous and non-decreasing: its root by
        safeguarded Newton steps (``phi''`` the generalised Hessian along the step), from the
        pointwise line search's root.  Elements compressed (or stretched) at every vertex at
        both ends of the step are so all along it (the vertex values are linear in ``alpha``):
        their terms are fixed, the others are integrated afresh at each trial."""
        alpha = line_search(e.ravel(), c.ravel(), self.k.ravel(), quad, lin)
        if not self.exact:
            return alpha
        v0, v1 = self._vertex(e), self._vertex(e + c)
        closed = (v0 <= 0.0).all(axis=-1) & (v1 <= 0.0).all(axis=-1)
        moving = ~closed & ~((v0 > 0.0).all(axis=-1) & (v1 > 0.0).all(axis=-1))
        kc = self.k[closed] * c[closed]  # the closed elements' mass matrices are diagonal
        lin = lin + float(np.einsum("mq,mq->", kc, e[closed]))
        quad = quad + float(np.einsum("mq,mq->", kc, c[closed]))
        fi = np.nonzero(moving)[0]
        em, cm, am, cf = e[moving], c[moving], self._area[np.nonzero(moving)[1]], self.c_f[fi]

        def derivatives(a):
            y = em + a * cm
            M = cf[:, None, None] * (self._P.T @ clipped.region_mass(y @ self._P.T, am) @ self._P)
            Mc = (M @ cm[..., None])[..., 0]
            return float(np.einsum("mq,mq->", Mc, y)) + a * quad + lin, float(np.einsum("mq,mq->", Mc, cm)) + quad

        d1, _ = derivatives(1.0)
        if d1 <= 0.0:
            return 1.0
        tol = LINE_TOL * abs(derivatives(0.0)[0])
        lo, hi = 0.0, 1.0
        a = min(max(alpha, 1e-12), 1.0 - 1e-12)
        for _ in range(LINE_STEPS):
            d, h = derivatives(a)
            if abs(d) <= tol:
                break
            lo, hi = (a, hi) if d < 0.0 else (lo, a)
            step = a - d / h if h > 0.0 else -1.0
            a = step if lo < step < hi else 0.5 * (lo + hi)
        return a

    def internal_force(self, s) -> np.ndarray:
        """``sum G_f^T s`` (n_u,) of family stresses times weights ``s`` (F, E, Q)."""
        loc = np.einsum("feqi,feq->ie", self.Gl, s)
        return np.bincount(self.dofs.ravel(), weights=loc.ravel(), minlength=self.n_u)

    def _element_matrices(self, chi, idx) -> np.ndarray:
        """The Newton matrices (m, Nb, Nb) of the elements ``idx`` with family weights ``chi``
        (F, E, Q), or integrated exactly (F, E, Q, Q): one batched product of each element's
        (F Q, Nb) strain operator with itself."""
        G = self._GlT[idx]
        if chi.ndim == 4:
            # integrated exactly: a (Q, Q) block per family and element (:meth:`newton_weights`)
            F, _, Q, _ = chi.shape
            Wb = np.zeros((len(idx), F * Q, F * Q))
            for f in range(F):
                Wb[:, f * Q:(f + 1) * Q, f * Q:(f + 1) * Q] = chi[f, idx]
            return np.matmul(G.transpose(0, 2, 1), np.matmul(Wb, G))
        kl = (self.k[:, idx] * chi[:, idx]).transpose(1, 0, 2).reshape(len(idx), -1)  # (m, F Q)
        return np.matmul((G * kl[:, :, None]).transpose(0, 2, 1), G)

    def upper(self, chi) -> sp.csr_matrix:
        """Upper triangle (CSR, sorted, the same index arrays every call) of the Newton
        matrix on the free dofs with family weights ``chi`` (F, E, Q) in [0, 1], or integrated
        exactly (F, E, Q, Q): ``sum_f G_f^T diag(k_f chi_f) G_f`` element by element, summed
        onto the pattern by one sparse product (only the values change between calls).  An
        element closed in every family has the linear stiffness, kept from the first call:
        only the others' matrices are formed again."""
        if self._indices is None:
            self._pattern()
        closed_w = self._full if chi.ndim == 4 else 1.0
        key = chi.ndim
        if key not in self._closed_upper:
            every = np.arange(self._GlT.shape[0])
            vals = self._element_matrices(np.broadcast_to(closed_w, chi.shape), every)[:, self._iu, self._ju]
            self._closed_upper[key] = (vals, self._sum @ vals.ravel() + self._A_data)
        vals, data = self._closed_upper[key]
        moved = np.flatnonzero(~(chi == closed_w).reshape(chi.shape[0], chi.shape[1], -1).all(axis=(0, 2)))
        if len(moved):
            # the moved elements' change from the linear stiffness, onto the pattern
            delta = self._element_matrices(chi, moved)[:, self._iu, self._ju] - vals[moved]
            slot = self._slot[moved].ravel()
            on = slot >= 0
            data = data + np.bincount(slot[on], weights=delta.ravel()[on], minlength=len(data))
        return sp.csr_matrix((data, self._indices, self._indptr), shape=(self._nf, self._nf))

    def matrix(self, chi) -> sp.csr_matrix:
        """Newton matrix (full, symmetric) on the free dofs with family weights ``chi`` (F, E, Q)."""
        U = self.upper(chi)
        d = sp.diags(U.diagonal())
        return (U + U.T - d).tocsr()


@dataclass
class NewtonTrace:
    """One Newton solve: per iteration (the state *before* the step) energy, residual, the open
    fraction (by area) of each family, the regularisation and the step length."""

    energy: list = field(default_factory=list)
    residual: list = field(default_factory=list)
    open_fraction: list = field(default_factory=list)
    gamma: list = field(default_factory=list)
    alpha: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"iterations": len(self.alpha), "full_steps": int(sum(a == 1.0 for a in self.alpha)), "energy": list(self.energy), "residual": list(self.residual),
                "open_fraction": [list(o) for o in self.open_fraction], "gamma": list(self.gamma),
                "alpha": list(self.alpha)}


class _Factors:
    """The Newton matrices of one solve, all on the fixed pattern of :class:`_Energy`: PARDISO
    (``use="one_sided"`` of :func:`core.linsolve.resolve`) repeats only its numerical phase
    on the upper triangle, the ordering and symbolic analysis are done once; the other
    methods factorise the full matrix afresh."""

    def __init__(self, en: _Energy, solver: str):
        self.en = en
        self.method = linsolve.resolve(solver, en._nf, use="one_sided")
        self.factor = None
        self.count = 0
        self._chi = None

    def solve(self, chi, r) -> np.ndarray:
        # the same weights give the same matrix: the force's first step, every family closed,
        # is the gravity state's matrix
        if self._chi is None or not np.array_equal(chi, self._chi):
            self._factorise(chi)
        d = self.factor.solve(r)
        if not np.all(np.isfinite(d)):
            raise linsolve.SingularStiffnessError("the one-sided Newton matrix is singular (non-finite step)")
        return d

    def _factorise(self, chi):
        self._chi = chi
        U = self.en.upper(chi)
        if self.method == "pardiso":
            if self.factor is None:
                self.factor = linsolve.PardisoFactor(U, upper=True, reuse=True)
            else:
                self.factor.refactor(U, upper=True, same_pattern=True)
        else:
            self.factor = linsolve.factorize((U + U.T - sp.diags(U.diagonal())).tocsr(), self.method,
                                             use="one_sided")
        self.count += 1


def _newton(en: _Energy, F, u, A_lin, factors: _Factors, rtol, max_iterations, what):
    """Minimise the energy from ``u`` (n_u, zero on fixed dofs); returns ``(u, trace)``.

    Each step: the regularised semismooth Newton direction ``d`` (module docstring), the full
    step when it lowers the energy by at least ``ARMIJO`` of its first-order prediction
    ``r.d`` (it then moves the open/closed set as far as the direction says, which the
    exact minimiser along ``d``, stopped at the first family that closes, does not), the
    exact minimiser along ``d`` (:func:`core.piecewise.line_search`) otherwise: either way
    the energy falls at every step."""
    free = en.free
    Ff = F[free]
    fnorm = en.norm(Ff) or 1.0
    tr = NewtonTrace()
    energy0 = 1e-300
    r_prev = closed_prev = eps_next = None
    repeats = 0
    for it in range(max_iterations + 1):
        # the strain is linear in u: the step's strain updates it (one strain evaluation per step)
        eps = en.strains(u) if eps_next is None else eps_next
        s_w, e_slab = en.stresses(eps)
        g = en.internal_force(s_w)
        Au = A_lin @ u if A_lin is not None else 0.0
        r = (F - g - Au)[free]
        energy = e_slab - _dot(F, u)
        if A_lin is not None:
            energy += 0.5 * _dot(u, Au)
        energy *= en.scale  # the whole slab's (twice a mirrored half's)
        rn = en.norm(r)
        tol_e = CLOSED_TOL * max(float(np.abs(eps).max()), 1e-300)
        closed = en.closed(eps, tol_e)
        tr.energy.append(energy)
        tr.residual.append(rn / fnorm)
        tr.open_fraction.append(en.open_fractions(eps, tol_e))
        if rn <= rtol * fnorm:
            return u, tr
        if it == 1:
            # the scale: the energy after the first step (every family closed: the linear
            # solution's, as the network's active set takes it)
            energy0 = max(abs(energy), 1e-300)
        elif it > 1 and energy < -UNBOUNDED * energy0:
            # a convex energy that keeps falling this far has no minimiser
            raise OneSidedConvergenceError(
                f"the one-sided slab ({what}) has no stable equilibrium: after {it} Newton iterations the "
                f"energy is {-energy / energy0:.1e} times its starting scale and still falling (the load "
                "drives a mechanism of the compressed families)", tr, u)
        # a full step that leaves the open/closed set and the out-of-balance force as they were
        # will be repeated for ever: the energy is linear and falling along the step (a
        # mechanism that the load drives), which the energy's bound above takes hundreds of
        # steps to see
        same = (tr.alpha and tr.alpha[-1] == 1.0 and r_prev is not None and rn >= STALLED_RESIDUAL * fnorm
                and np.array_equal(closed, closed_prev) and en.norm(r - r_prev) <= STALLED * rn)
        repeats = repeats + 1 if same else 0
        if repeats >= STALLED_STEPS:
            raise OneSidedConvergenceError(
                f"the one-sided slab ({what}) has no stable equilibrium: after {it} Newton iterations the last "
                f"{repeats} full steps left the open/closed set and the out-of-balance force ({rn / fnorm:.3g} of "
                "the load) unchanged while the energy fell by the same amount each: the load drives a mechanism "
                "of the compressed families", tr, u)
        r_prev, closed_prev = r, closed
        if it == max_iterations:
            break
        gamma = min(GAMMA_MAX, max(EPS_OPEN, REGULARISATION * rn / fnorm))
        d = np.zeros_like(u)
        d[free] = factors.solve(en.newton_weights(eps, gamma, tol_e), r)
        c = en.strains(d)
        Ad = A_lin @ d if A_lin is not None else np.zeros_like(d)
        quad, lin = _dot(d, Ad), _dot(u, Ad) - _dot(F, d)
        full_drop = en.stresses(eps + c)[1] - e_slab + 0.5 * quad + lin
        decrease = _dot(r, d[free])
        if decrease > 0 and full_drop <= -ARMIJO * decrease:
            alpha = 1.0
        else:
            alpha = en.line_search(eps, c, quad, lin)
        u = u + alpha * d
        eps_next = eps + c if alpha == 1.0 else eps + alpha * c
        tr.gamma.append(gamma)
        tr.alpha.append(float(alpha))
    raise OneSidedConvergenceError(
        f"the one-sided Newton iteration ({what}) did not balance within max_iterations={max_iterations}: "
        f"relative residual {tr.residual[-1]:.3g} (rtol {rtol:g}); raise max_iterations or refine the mesh", tr, u)


def _force_rtol(en: _Energy, F, Fg, rtol) -> float:
    """The stop of the force's Newton iteration (relative to the whole load ``F``, the weight
    ``Fg`` included): ``rtol``, tightened in proportion where the force is below
    :data:`FORCE_SHARE` of the load, so that its response is balanced to ``rtol /
    FORCE_SHARE`` of the force itself; a force too small for that above the round-off
    (:data:`RTOL_MIN`) to within :data:`FORCE_RESOLVED` is refused by name."""
    fp, ft = en.norm((F - Fg)[en.free]), en.norm(F[en.free])
    if fp == 0.0 or fp >= FORCE_SHARE * ft:
        return rtol  # no force (the gravity state is the answer), or a force of the load's size
    need = rtol * fp / (FORCE_SHARE * ft)
    if need < RTOL_MIN and RTOL_MIN * ft > FORCE_RESOLVED * fp:
        raise ValueError(
            f"force: the point force's load is {fp / ft:.1e} of the whole load with the weight (their norms), below "
            f"what a one-sided solve resolves (its balance reaches {RTOL_MIN:g} of the load, round-off, which is "
            f"more than {FORCE_RESOLVED:g} of this force): raise force.magnitude by a factor of at least "
            f"{RTOL_MIN * ft / (FORCE_RESOLVED * fp):.2g} (or lower the slab's gravity by as much)")
    return max(need, RTOL_MIN)


def _mirror(slab, force, mesh, basis_s, regions, n_u):
    """The :class:`continuum.symmetry.Mirror` of a mirror-symmetric one-sided problem (a vertical
    force, a mesh that is its own mirror image, a substrate without the couplings ``C16, C26``),
    else None.  The floors, walls, gravity, the load's profile and the lattice's families (the
    +60 and -60 ones each other's images) are symmetric; a coupled substrate is not (its
    mirror image has the opposite couplings), as in the linear solve (:mod:`continuum.fem`)."""
    if force.fx != 0.0:
        return None
    if slab.floor.material is not None and slab.floor.material.has_couplings:
        return None
    return _mirror_map(mesh, basis_s, regions, n_u)


def _check_start(start, slab, force, load_width, load_profile, confinement) -> None:
    """``start`` must be a one-sided solve of this very problem (another mesh's): a start from a
    different slab, force or load would still converge, but is a mistake the caller should hear of."""
    if start is None:
        return
    _check_solution("start", start)
    load = start.info.get("load", {})
    same = {"slab": start.slab == slab, "force": start.force == force,
            "load_width": float(load.get("width", -1.0)) == load_width,
            "load_profile": load_width == 0 or load.get("profile") == load_profile,
            "confinement": float(start.info.get("confinement", 0.0)) == confinement}
    bad = [k for k, ok in same.items() if not ok]
    if bad:
        verb = "differs" if len(bad) == 1 else "differ"
        raise ValueError(f"start: the starting solution solves another problem (its {', '.join(bad)} {verb} from "
                         "this solve's); give a solve of the same slab, force and load on another mesh, or None")


def _started(u, start, basis_u, free) -> np.ndarray:
    """``u`` (the gravity state, its prescribed values) with the free dofs ``free`` set to
    ``start``'s displacement at this basis's nodes (x components at the even dofs)."""
    v = start.displacement(np.ascontiguousarray(basis_u.doflocs[:, 0::2].T))
    u0 = np.empty_like(u)
    u0[0::2], u0[1::2] = v[:, 0], v[:, 1]
    out = u.copy()
    out[free] = u0[free]
    return out


def assemble_and_solve(slab, force, mesh, order: int = 2, solver: str = "auto", rtol: float = 1e-10,
                       max_iterations: int = MAX_ITERATIONS, confinement: float = 0.0, intorder=None,
                       load_width: float = 0.0, load_profile: str = ONE_SIDED_LOAD_PROFILE, mirror=None,
                       start=None):
    """Solve the one-sided slab on ``mesh``: ``(FEResult, info, state)`` (see module docstring).

    ``start`` (a :class:`OneSidedSolution` of the same slab, force and load on another mesh,
    usually a coarser one; default None: from the gravity state): the force's Newton iteration
    starts from its displacement, interpolated at this mesh's nodes (the walls' and floor's
    prescribed values kept).  The energy is convex and every step lowers it, so any start
    reaches the same minimiser (to the Newton tolerance); a nearby one with the open regions
    nearly in place needs fewer steps than the gravity state, whose first step is the
    all-closed linear solution (``info["start"]``; each stage of ``mesh="wedge"`` starts from
    the one before, :data:`WEDGE_STAGES`).

    ``mirror`` (default: wherever the problem is mirror-symmetric, a vertical force on a
    mirror-symmetric mesh; False: the whole mesh): the Newton iteration runs on the left half
    (:mod:`continuum.symmetry`, the symmetric part only: the problem is not linear, so a
    symmetric problem's solution is the symmetric one, which the iteration from the symmetric
    gravity state keeps), with the whole slab's norms and energies (:class:`_Energy`), so it
    takes the whole mesh's steps on half the unknowns; the solution is mirrored onto the right
    half (``info["mirror"]``).

    ``intorder`` (default :func:`default_intorder`: the linear solve's up to P2, 12 from P3 on): the degree of the
    quadrature rule on which the open/closed state is decided and the energy integrated (2
    (order - 1) .. :data:`MAX_INTORDER`); a higher one samples the kink of ``min(eps_f, 0)**2``
    in the elements an open/closed boundary cuts more finely.  ``"exact"`` (order 2): the
    energy integrated exactly over each element's compressed part (:mod:`continuum.clipped`;
    "Integrating the kink" in the module docstring: the choice moves the floor stress by
    about as much as the mesh does, ``benchmarks/one_sided_continuum.py --agreement``).

    ``confinement`` (>= 0, roller walls on a frictionless floor only): the walls are pushed in
    by ``confinement * L/2`` each, a uniform horizontal pre-strain ``-confinement`` that closes
    the horizontal family (the lateral confinement of a compacted packing); with it a small
    enough point force keeps every family compressed, and the solution is the linear one.
    """
    check_supported(slab, force)
    rtol = checks.real("rtol", rtol, low=RTOL_MIN, high=1e-3)
    max_iterations = checks.integer("max_iterations", max_iterations, low=1, high=10_000)
    intorder, exact = check_intorder(intorder, order)
    confinement = checks.real("confinement", confinement, low=0.0, high=0.5)
    load_width = load_width_of(slab, load_width)
    checks.choice("load_profile", load_profile, LOAD_PROFILES)
    if mirror is not None:
        mirror = checks.boolean("mirror", mirror)  # None: wherever the problem is symmetric
    _check_start(start, slab, force, load_width, load_profile, confinement)
    if confinement > 0 and (slab.walls != "roller" or slab.floor.kind != "frictionless"):
        raise ValueError("confinement > 0 needs walls='roller' on a frictionless floor (the walls slide "
                         f"inwards along the floor), got walls={slab.walls!r}, floor {slab.floor.describe()}")
    t0 = time.perf_counter()
    floor = slab.floor
    mat = slab.material
    n_f, c_f = mat.families
    skmesh = MeshTri(np.ascontiguousarray(mesh.points.T), np.ascontiguousarray(mesh.triangles.T))
    e_s = displacement_element(order, False)
    e_u = ElementVector(e_s)
    # the quadrature of the linear solve: all closed, the Newton matrix is its stiffness exactly
    basis_u = Basis(skmesh, e_u, intorder=intorder)
    basis_s = Basis(skmesh, e_s, quadrature=basis_u.quadrature)
    n_u = basis_u.N
    two = floor.kind == "substrate"
    slab_el = np.flatnonzero(mesh.region == 0)
    b_slab = Basis(skmesh, e_u, elements=slab_el, quadrature=basis_u.quadrature) if two else basis_u
    regions = [Region("slab", slab_el, split(mat.matrix, False))]
    A_lin = None
    if two:
        sub_el = np.flatnonzero(mesh.region == 1)
        reg = Region("substrate", sub_el, split(floor.material.matrix, False))
        reg.A = asm(_elastic_form(reg.split.C_r), Basis(skmesh, e_u, elements=sub_el,
                                                        quadrature=basis_u.quadrature)).tocsr()
        regions.append(reg)
        A_lin = reg.A
    floor_facets = facets_of(skmesh, mesh.boundaries["floor"])
    floor_z = _facet_dofs(basis_s, floor_facets, components=(1,))
    if floor.kind == "winkler":
        W = winkler_matrix(floor, skmesh, e_u, floor_facets)
        A_lin = W if A_lin is None else (A_lin + W).tocsr()
    Fg = slab_load(slab, _NoForce, mesh, skmesh, e_u, basis_u, slab_el if two else None, n_u)
    if load_width > 0:
        top = facets_of(skmesh, mesh.boundaries["top"])
        F = Fg + spread_load(force, load_width, skmesh, basis_u, top, n_u, load_profile)
    else:
        F = slab_load(slab, force, mesh, skmesh, e_u, basis_u, slab_el if two else None, n_u)
    fixed, _ = essential_dofs(slab, force, mesh, skmesh, basis_s, basis_u, floor_facets)
    free = np.setdiff1d(np.arange(n_u), fixed)
    en = _Energy(b_slab, n_f, c_f, free, n_u, A_lin, exact=exact)
    # the iteration's energy: the left half's where the problem is mirror-symmetric
    mir = _mirror(slab, force, mesh, basis_s, regions, n_u) if mirror is None or mirror else None
    if mir is not None:
        left = symmetry.left_elements(mesh.points, mesh.triangles, slab_el)
        b_left = Basis(skmesh, e_u, elements=left, quadrature=basis_u.quadrature)
        A_half = None
        if two:
            A_half = asm(_elastic_form(regions[1].split.C_r),
                         Basis(skmesh, e_u, elements=symmetry.left_elements(mesh.points, mesh.triangles, sub_el),
                               quadrature=basis_u.quadrature)).tocsr()
        if floor.kind == "winkler":
            springs = floor_facets[skmesh.p[0, skmesh.facets[:, floor_facets]].sum(axis=0) < 0.0]
            W = winkler_matrix(floor, skmesh, e_u, springs)
            A_half = W if A_half is None else (A_half + W).tocsr()
        held = np.flatnonzero(mir.held(+1))
        en_it = _Energy(b_left, n_f, c_f, np.setdiff1d(free, held), n_u, A_half, mirror=mir, exact=exact)
        F_it, Fg_it, A_it = mir.load(F, +1), mir.load(Fg, +1), A_half
    else:
        en_it, F_it, Fg_it, A_it = en, F, Fg, A_lin
    t1 = time.perf_counter()

    # the gravity state: Newton from the walls' prescribed displacement under the weight alone;
    # its first step, every family closed, is the linear solve, and it ends there unless the
    # weight itself opens a family (it does not with roller walls)
    u = np.zeros(n_u)
    if confinement > 0:
        # the walls' displacement, extended over the slab as the uniform horizontal
        # compression, which keeps every family closed at the start
        wx = 2 * np.arange(basis_s.N)
        u[wx] = -confinement * basis_u.doflocs[0, wx]
        if mir is not None:
            u[mir.right] = 0.0
    rtol_force = _force_rtol(en_it, F_it, Fg_it, rtol)
    factors = _Factors(en_it, solver)
    u, tr_g = _newton(en_it, Fg_it, u, A_it, factors, rtol, max_iterations, "gravity state")
    eps_g = en.strains(u if mir is None else mir.field(u, +1))
    if start is not None:
        u = _started(u, start, basis_u, en_it.free)
    u, tr = _newton(en_it, F_it, u, A_it, factors, rtol_force, max_iterations, "gravity and point force")
    if mir is not None:
        u = mir.field(u, +1)
    t2 = time.perf_counter()

    eps = en.strains(u)
    g_slab = en.internal_force(en.stresses(eps)[0])
    rows = floor_z
    reaction = np.zeros(n_u)
    reaction[rows] = g_slab[rows] - F[rows]
    slab_dofs = np.unique(basis_u.element_dofs[:, slab_el])
    support = np.union1d(np.intersect1d(fixed, slab_dofs), _facet_dofs(basis_s, floor_facets))
    check = balance(g_slab - F, support, force, slab, tr.residual[-1])
    t3 = time.perf_counter()
    fe = FEResult(skmesh=skmesh, basis_u=basis_u, basis_s=basis_s, x=u, n_u=n_u, regions=regions,
                  floor_facets=floor_facets, reaction=reaction, floor_z_dofs=rows, solver=factors.method,
                  formulation="one-sided", pinned=False,
                  timings={"assemble": t1 - t0, "solve": t2 - t1, "recover": t3 - t2}, check=check)
    # the slab's elements only: over a substrate the mesh has more (eps is the slab's)
    qp = b_slab.mapping.F(b_slab.quadrature[0], tind=b_slab.tind)  # (2, E_slab, Q)
    # the element vertices (E_slab, 3, 2), in the order of the barycentric functions of :mod:`continuum.clipped`
    vx = b_slab.mapping.F(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), tind=b_slab.tind)
    state = {"eps": eps, "eps_gravity": eps_g, "weights": en.k / c_f[:, None, None],
             "points": np.stack([qp[0], qp[1]], axis=-1), "vertices": np.stack([vx[0], vx[1]], axis=-1),
             "energy": en}
    info = {"gravity_state": tr_g.as_dict(), "newton": tr.as_dict(), "rtol_newton": rtol, "rtol_force": rtol_force,
            "intorder": "exact" if exact else intorder,
            "factorisations": factors.count, "mirror": mir is not None,
            "confinement": confinement,
            "start": None if start is None else {"n_dofs": int(start.info.get("n_dofs", len(start._fe.x))),
                                                 "resolution": start.info.get("resolution")},
            "load": {"width": load_width, "profile": load_profile if load_width > 0 else "point",
                     "unit": "lattice spacing d (the slab's length unit)"}}
    return fe, info, state


class ObliqueLoadWarning(ModelWarning):
    """A one-sided slab under an oblique force: its floor response has not been seen to converge
    under mesh refinement (``benchmarks/one_sided_continuum.py --oblique``); the message says
    how far it moved.  Issued by ``continuum.solve``."""


#: the first solve that finds the edge of the open wedge (:func:`wedge_edge`) for the mesh of a
#: one-sided slab at resolution ``r`` is at resolution ``max(WEDGE_PASS_MIN, r * WEDGE_PASS)``
WEDGE_PASS, WEDGE_PASS_MIN = 0.25, 0.25
#: the wedge meshes of ``mesh="wedge"`` after its graded first pass, each refined along the edge
#: of the open wedge found by the solve before it and started from it, the last one the answer:
#: ``(band_scale, fan_scale)`` of each, the element sizes along that edge (``ONE_SIDED_BAND h /
#: resolution``) and along the characteristics from the load (``ONE_SIDED_FAN h / resolution``)
#: scaled by them (:func:`continuum.resolution.mesh_spec`).  A graded first pass misplaces the
#: edge near the floor by more than the band is wide; the middle stage, on a mesh already
#: refined there, finds it (``benchmarks/one_sided_continuum.py --target`` measures both)
WEDGE_STAGES = ((0.5, 0.5), (0.25, 0.25))
#: the Newton tolerance of the stages before the last (they find the edge and the start)
WEDGE_STAGE_RTOL = 1e-6
#: the edge is sampled in this many layers of the slab's height
WEDGE_LAYERS = 16
#: a strain counts as open for the edge above this share of the largest horizontal strain (the
#: gravity state's horizontal family sits at zero, round-off either side)
WEDGE_OPEN = 1e-6


def _check_solution(what, sol) -> None:
    """``sol`` must be a one-sided solve's (the strains of its families are what is read)."""
    if not isinstance(sol, OneSidedSolution):
        msg = (f"{what}: sol must be the solution of a one-sided slab (continuum.solve with "
               f"Material.lattice(K1, K2, one_sided=True)), got {type(sol).__name__}")
        raise ValueError(msg)  # noqa: TRY004 (bad input is a ValueError throughout)


def wedge_edge(sol, layers: int = WEDGE_LAYERS) -> tuple:
    """The edge of the open wedge below the load, as a polyline in the left half of the slab.

    The wedge is the region where the horizontal family is open (stretched) within the
    characteristic cone of the load, ``|x| <= (h - z)/sqrt 3 + w/2`` (``w`` the load's width):
    in it the material is the ``K1 = 0`` lattice and the floor response below it is carried
    undamped along the +-60 degree characteristics, so where its edge meets the floor the
    response has a corner, whose position is that of the edge (module docstring, "Where the
    pointwise error comes from").  Returns ``((0, h), (-x_1, z_1), ..., (-x_f, 0))``: the load,
    the largest ``|x|`` of an open quadrature point in each of ``layers`` layers of the height
    (at the layer's middle), and the wedge's foot on the floor (the lowest half-layer); both
    sides are folded onto the left one (the mesh is mirror-symmetric).  Empty when the
    horizontal family is nowhere open in the cone."""
    _check_solution("wedge_edge", sol)
    layers = checks.integer("layers", layers, low=1, high=60)
    st = sol._state
    eps = st["eps"][0].ravel()
    pts = st["points"].reshape(-1, 2)
    h = sol.slab.height
    w = float(sol.info.get("load", {}).get("width", 0.0))
    x, z = np.abs(pts[:, 0]), pts[:, 1]
    top = float(np.abs(eps).max())
    sel = (eps > WEDGE_OPEN * top) & (x <= (h - z) / np.sqrt(3.0) + 0.5 * w)
    if not sel.any():
        return ()
    x, z = x[sel], z[sel]
    dz = h / layers
    edge = [(0.0, h)]
    for k in range(layers - 1, -1, -1):
        inside = (z >= k * dz) & (z < (k + 1) * dz)
        if inside.any():
            edge.append((-float(x[inside].max()), (k + 0.5) * dz))
    foot = z < 0.5 * dz
    if foot.any():
        edge.append((-float(x[foot].max()), 0.0))
    return tuple(edge) if len(edge) > 1 else ()


#: the levels (relative to ``h``) at which :func:`open_edge` finds the open/closed edge: graded
#: towards the floor, where the edge bends and meets it, then every ``1/16`` of the height
EDGE_LEVELS = (0.005, 0.01, 0.02, 0.04, 0.07, 0.1) + tuple(np.round(np.arange(0.15, 0.86, 0.05), 4))
#: sampling step of the edge along each level, relative to ``h``
EDGE_STEP = 2.5e-4


def open_edge(sol, levels=EDGE_LEVELS) -> tuple:
    """The open/closed edge of the horizontal family below the load as a curve: the zero level
    set of its total strain ``eps_h`` bounding the open wedge, in the left half of the slab.

    On each level ``z = t h`` (``levels``, relative heights in ``(0, 1)``, increasing) the strain
    is sampled every ``EDGE_STEP * h`` across the load's cone ``|x| <= (h - z)/sqrt 3 + w/2``;
    the edge is where ``eps_h`` falls to :data:`WEDGE_OPEN` of its largest value (linear
    between the samples; the zero, but for round-off) just outside the outermost open sample.  Returns ``((0, h), (-x_top, z_top), ..., (-x_1, z_1), (-x_foot, 0))``: the
    load point, the edge from the highest level down, and its foot on the floor, extrapolated
    linearly from the two lowest levels (on a rigid floor ``eps_h`` is zero on the floor itself,
    so the foot is where the edge of the layer above it lands).  A curve for
    :attr:`meshes.MeshSpec.band` with ``embed=True`` (the mesh fitted to the edge; what that
    buys is measured in the module docstring, "Meshes fitted to the open/closed edge").
    :func:`wedge_edge`, the band of ``mesh="wedge"``, is the coarser outline (the widest open
    quadrature point per layer) that a band of small elements needs, not a curve a mesh line
    can follow.  Empty when the horizontal family is open on fewer than two levels."""
    try:
        t = np.asarray(levels, dtype=np.float64)
    except (TypeError, ValueError):
        t = np.zeros(0)  # not numbers: refused below, by name
    if t.ndim != 1 or len(t) < 2 or not np.all((t > 0) & (t < 1)) or np.any(np.diff(t) <= 0):
        raise ValueError(f"levels must be at least two increasing relative heights in (0, 1), got {levels!r}")
    _check_solution("open_edge", sol)
    if sol.force is not None and sol.force.fx != 0.0:
        # the edge is sampled on the left half and a fitted mesh is mirrored: the right half's
        # line would be the mirror image of the left edge, not the right one
        raise ValueError(f"open_edge: the solve's force must be vertical (angle=90), got angle={sol.force.angle:g}: "
                         "the edge is taken on the left half and a mesh fitted to it is mirrored")
    h = sol.slab.height
    w = float(sol.info.get("load", {}).get("width", 0.0))
    reach = (1 - t) * h / np.sqrt(3.0) + 0.5 * w
    n = int(np.ceil(reach.max() / (EDGE_STEP * h))) + 1
    s = np.linspace(0.0, 1.0, n)
    x = -(s[None, :] * reach[:, None])  # (levels, n), from the centre outwards
    z = np.broadcast_to(t[:, None] * h, x.shape)
    eps = sol.family_strain(np.column_stack([x.ravel(), z.ravel()]))[:, 0].reshape(x.shape)
    top = float(np.abs(eps).max())
    is_open = eps > WEDGE_OPEN * top
    edge = []
    for k in range(len(t) - 1, -1, -1):
        j = np.flatnonzero(is_open[k])
        if len(j) == 0 or j[-1] == n - 1:
            continue  # nothing open, or open beyond the cone: no edge on this level
        i = j[-1]
        # the crossing of the threshold that decides "open" (linear between the samples)
        e0, e1 = eps[k, i] - WEDGE_OPEN * top, eps[k, i + 1] - WEDGE_OPEN * top
        frac = e0 / (e0 - e1) if e0 > e1 else 0.0
        edge.append((float(x[k, i] + frac * (x[k, i + 1] - x[k, i])), float(t[k] * h)))
    if len(edge) < 2:
        return ()
    (x1, z1), (x0, z0) = edge[-2], edge[-1]
    foot = x0 - z0 * (x1 - x0) / (z1 - z0)
    foot = float(np.clip(foot, -0.5 * sol.slab.width + 1e-6 * h, -1e-6 * h))
    return ((0.0, h), *edge, (foot, 0.0))


def aligned_spec(slab, resolution: float = 1.0) -> AlignedSpec:
    """The lattice-aligned mesh (:mod:`meshes.aligned`) of ``slab`` at ``resolution`` (> 0):
    ``ceil(ALIGNED_ROWS * resolution)`` rows, ``ALIGNED_LEVELS`` rounds of refinement within
    ``ALIGNED_RADIUS * h`` of the load (halved each round).  Not over a substrate."""
    resolution = checks.real("resolution", resolution, low=1e-3, high=1e3)
    if slab.floor.kind == "substrate":
        raise ValueError("mesh='aligned' does not mesh a substrate floor: use mesh='graded' "
                         f"(got floor {slab.floor.describe()})")
    rows = max(1, int(np.ceil(ALIGNED_ROWS * resolution - 1e-9)))
    return AlignedSpec(slab.width, slab.height, rows, levels=ALIGNED_LEVELS, radius=ALIGNED_RADIUS * slab.height)


class _NoForceType:
    """A load without the point force (the gravity state)."""

    fx = 0.0
    fz = 0.0


_NoForce = _NoForceType()


class OneSidedSolution(ContinuumSolution):
    """The solution for a slab of one-sided bond families (:mod:`continuum.one_sided`).

    Besides the :class:`~continuum.solution.ContinuumSolution` interface (``floor_stress``,
    ``stress``, ``displacement``, ``info``) it reports the Newton iteration in
    ``info["newton"]`` (``iterations``, ``energy`` and ``residual`` per iteration, the open
    area fraction of each family, ``gamma``, step lengths ``alpha``; the gravity state's in
    ``info["gravity_state"]``) and the open regions (:meth:`open_region`, :meth:`is_open`).
    """

    def __init__(self, slab, force, mesh, fe, info, state, error_estimate=None):
        self._state = state
        super().__init__(slab, force, mesh, fe, info, error_estimate=error_estimate)
        area = state["weights"].sum(axis=(1, 2))
        en = state["energy"]
        if en.exact:
            # integrated exactly the open region is each element's part where eps_f > 0, not
            # its quadrature points (as in info["newton"]["open_fraction"] and the energy)
            a_open = en.open_parts(state["eps"]).sum(axis=-1)  # (F, E)
            info["open_area"] = {name: float(a_open[f].sum()) for f, name in enumerate(FAMILIES)}
        else:
            info["open_area"] = {name: float(np.sum(state["weights"][f] * (state["eps"][f] > 0)))
                                 for f, name in enumerate(FAMILIES)}
        info["open_fraction"] = {name: info["open_area"][name] / float(area[f]) for f, name in enumerate(FAMILIES)}

    @staticmethod
    def _family(family) -> int:
        if isinstance(family, str):
            checks.choice("family", family, FAMILIES)
            return FAMILIES.index(family)
        return checks.integer("family", family, low=0, high=2)

    def family_strain(self, points) -> np.ndarray:
        """``eps_f = n_f . eps . n_f`` at ``points`` (n, 2) -> (n, 3): columns horizontal,
        +60, -60 degrees (positive: the family is stretched, so open)."""
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros((0, 3))
        eps, _, _ = self._strain_at(pts)
        n, _ = self.slab.material.families
        V = np.stack([n[:, 0] ** 2, n[:, 1] ** 2, n[:, 0] * n[:, 1]], axis=1)  # (3 families, 3 voigt)
        return (V @ eps).T

    def is_open(self, points, family="horizontal") -> np.ndarray:
        """Whether ``family`` (name or index 0-2) is open (stretched) at ``points`` (n, 2) -> (n,) bool."""
        return self.family_strain(points)[:, self._family(family)] > 0

    def open_region(self, family="horizontal"):
        """Where ``family`` is open: ``(points (m, 2), areas (m,))``, the areas summing to the open
        area, ``info["open_area"]``: the quadrature points where the family is open and their
        weights, or, integrated exactly (``intorder="exact"``), the centroid and the area of
        each element's open part (where the strain, linear in the element, is positive)."""
        f = self._family(family)
        st = self._state
        en = st["energy"]
        if not en.exact:
            m = st["eps"][f] > 0
            return st["points"][m], st["weights"][f][m]
        rows = en.open_parts(st["eps"])[f]  # (E, 3)
        a = rows.sum(axis=-1)
        m = a > 0.0
        # the centroid from its barycentric coordinates and the element's vertices (E, 3, 2)
        return np.einsum("ev,evk->ek", rows[m] / a[m, None], st["vertices"][m]), a[m]

    def tangent_stiffness(self, open_weight=0.0) -> sp.csr_matrix:
        """The Newton matrix on the free dofs at the solution, the open families weighted by
        ``open_weight`` (0: the true generalised Hessian of the one-sided energy, whose
        definiteness decides whether the open regions are held by their surroundings)."""
        w = checks.real("open_weight", open_weight, low=0.0, high=1.0)
        return self._state["energy"].matrix(self._state["energy"].newton_weights(self._state["eps"], w, 0.0))

    def stress(self, points) -> np.ndarray:
        """Stress ``(sxx, szz, sxz)`` at ``points`` (n, 2) -> (n, 3): ``sum_f c_f min(eps_f, 0)
        n_f n_f`` in the slab (every family in compression or carrying nothing), the linear
        stress in a substrate."""
        pts = checks.finite_array("points", points, shape=(None, 2))
        if len(pts) == 0:
            return np.zeros((0, 3))
        eps, cells, _ = self._strain_at(pts)
        n, c = self.slab.material.families
        V = np.stack([n[:, 0] ** 2, n[:, 1] ** 2, n[:, 0] * n[:, 1]], axis=1)
        s_f = c[:, None] * np.minimum(V @ eps, 0.0)  # (3, n)
        out = (V.T @ s_f).T
        region = self.mesh.region[cells]
        for r, reg in enumerate(self._fe.regions[1:], start=1):
            sel = region == r
            out[sel] = (reg.split.C_r @ eps[:, sel]).T
        return out

    def __repr__(self):
        return f"OneSidedSolution({self._repr_parts()}, {self.info['newton']['iterations']} Newton iterations)"
