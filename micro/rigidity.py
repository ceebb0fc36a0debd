"""Generic rigidity of a pinned bar network: the 2D pebble game, compiled, near-linear.

Which particles of a network are rigidly held by the boundary?  For bars in generic
positions (disordered networks) this is combinatorial (Laman's theorem) and the pebble
game of Jacobs & Hendrickson (J. Comput. Phys. 137, 346, 1997) decides it exactly.

Three stages, each exact for generic positions:

1. *Growth from the ground* (Henneberg type-I moves): the boundary is one rigid body
   (a held direction is a bar to it).  A particle with two bars to the rigid body
   (held in both directions, one held direction and one bond, or two bonds to rigid
   particles) is rigid and joins it.  A breadth-first sweep, ``O(N + B)``; on a
   network well above rigidity percolation (the paper's 12 % dilution) it takes in
   nearly every rigid particle.
2. *The residue*: the particles not taken in split into connected components of the
   bonds among them; the rigid body is pinned, so the components are independent.
   Each gets its own ground (two nodes joined by a bar) and anchor nodes tied rigidly
   to that ground: one per grown particle it is bonded to (bars meeting at one point
   are concurrent: they leave a rotation about it), one per held direction.
3. *The pebble game* on all the residue components at once (no edge crosses between
   them, so no search does): every bar played, the ground of each component pinned
   (three pebbles held on it), and every particle from which a free pebble can still
   be reached has a motion relative to the ground: it is *floppy*.  A node holds two
   pebbles, so its out-degree is at most two: the directed pebble graph is an
   ``(n, 2)`` array, and the searches are compiled with numba (plain Python without
   it: the same code, slower).

Generically floppy particles are floppy in every realisation (special positions only
lower the rank), so the test is also a safe first pass on perfect lattices with cut
bonds; their additional non-generic mechanisms (parallel bars) it cannot see.

For networks in generic position, unloaded floppy particles carry no force, so they
are removed from the solve (:mod:`micro.rattlers`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

try:  # compiled searches; without numba the same functions run as plain Python
    import numba

    _jit = numba.njit(cache=True, nogil=True)
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - numba is a base dependency where wheels exist
    def _jit(f):
        return f

    HAVE_NUMBA = False


@_jit
def _adjacency(n, bu, bv):
    """CSR adjacency of the bonds ``(bu, bv)`` by a counting sort: ``indptr``, the
    neighbour and the bond of each entry."""
    indptr = np.zeros(n + 1, np.int64)
    for e in range(len(bu)):
        indptr[bu[e] + 1] += 1
        indptr[bv[e] + 1] += 1
    for p in range(n):
        indptr[p + 1] += indptr[p]
    fill = indptr[:n].copy()
    nbr = np.empty(indptr[n], np.int64)
    bond = np.empty(indptr[n], np.int64)
    for e in range(len(bu)):
        u = bu[e]
        v = bv[e]
        nbr[fill[u]] = v
        bond[fill[u]] = e
        fill[u] += 1
        nbr[fill[v]] = u
        bond[fill[v]] = e
        fill[v] += 1
    return indptr, nbr, bond


@_jit
def _unique_bonds(n, bu, bv):
    """The distinct bars of the bonds ``(bu, bv)`` (self-bonds dropped) as ``(lo, hi)``
    pairs ordered by ``lo`` then ``hi``: a counting sort by ``lo`` and an insertion sort of
    each particle's few partners, ``O(B)`` (no sort of ``B`` keys)."""
    start = np.zeros(n + 1, np.int64)
    for e in range(len(bu)):
        if bu[e] != bv[e]:
            start[min(bu[e], bv[e]) + 1] += 1
    for p in range(n):
        start[p + 1] += start[p]
    fill = start[:n].copy()
    hi = np.empty(start[n], np.int64)
    for e in range(len(bu)):
        if bu[e] != bv[e]:
            lo = min(bu[e], bv[e])
            hi[fill[lo]] = max(bu[e], bv[e])
            fill[lo] += 1
    out_lo = np.empty(start[n], np.int64)
    out_hi = np.empty(start[n], np.int64)
    m = 0
    for p in range(n):
        a, b = start[p], start[p + 1]
        for k in range(a + 1, b):
            v = hi[k]
            j = k - 1
            while j >= a and hi[j] > v:
                hi[j + 1] = hi[j]
                j -= 1
            hi[j + 1] = v
        for k in range(a, b):
            if k == a or hi[k] != hi[k - 1]:
                out_lo[m] = p
                out_hi[m] = hi[k]
                m += 1
    return out_lo[:m], out_hi[:m]


@_jit
def _grow(indptr, nbr, n_held):
    """Henneberg type-I growth: particles with >= 2 bars to the rigid body join it."""
    N = len(n_held)
    rigid = n_held >= 2
    count = n_held.astype(np.int64)
    queue = np.empty(N, np.int64)
    tail = 0
    for p in range(N):
        if rigid[p]:
            queue[tail] = p
            tail += 1
    head = 0
    while head < tail:
        p = queue[head]
        head += 1
        for k in range(indptr[p], indptr[p + 1]):
            q = nbr[k]
            if not rigid[q]:
                count[q] += 1
                if count[q] >= 2:
                    rigid[q] = True
                    queue[tail] = q
                    tail += 1
    return rigid


@_jit
def _find(start, blocked, peb, out, seen, parent, stack, stamp):
    """Move a free pebble to ``start`` along a directed path avoiding ``blocked``."""
    seen[start] = stamp
    seen[blocked] = stamp
    parent[start] = -1
    top = 1
    stack[0] = start
    while top > 0:
        top -= 1
        a = stack[top]
        for s in range(2):
            b = out[a, s]
            if b < 0 or seen[b] == stamp:
                continue
            seen[b] = stamp
            parent[b] = a
            if peb[b] > 0:
                # reverse the path start -> ... -> b
                peb[b] -= 1
                peb[start] += 1
                while parent[b] != -1:
                    a2 = parent[b]
                    if out[a2, 0] == b:
                        out[a2, 0] = -1
                    else:
                        out[a2, 1] = -1
                    if out[b, 0] == -1:
                        out[b, 0] = a2
                    else:
                        out[b, 1] = a2
                    b = a2
                return True
            stack[top] = b
            top += 1
    return False


@_jit
def _play(n, bar_u, bar_v, g0, g1, ground):
    """Play every bar, pin every ground (``g0[c]``, ``g1[c]``), return floppy nodes."""
    peb = np.full(n, 2, np.int64)
    out = np.full((n, 2), -1, np.int64)
    seen = np.zeros(n, np.int64)
    parent = np.empty(n, np.int64)
    stack = np.empty(n, np.int64)
    stamp = 0
    for e in range(len(bar_u)):
        u = bar_u[e]
        v = bar_v[e]
        while peb[u] < 2:
            stamp += 1
            if not _find(u, v, peb, out, seen, parent, stack, stamp):
                break
        while peb[v] < 2:
            stamp += 1
            if not _find(v, u, peb, out, seen, parent, stack, stamp):
                break
        if peb[u] + peb[v] >= 4:
            peb[u] -= 1
            if out[u, 0] == -1:
                out[u, 0] = v
            else:
                out[u, 1] = v
    for c in range(len(g0)):
        while peb[g0[c]] < 2:
            stamp += 1
            if not _find(g0[c], g1[c], peb, out, seen, parent, stack, stamp):
                break
        while peb[g1[c]] < 2:
            stamp += 1
            if not _find(g1[c], g0[c], peb, out, seen, parent, stack, stamp):
                break
    # nodes that can reach a free pebble (other than a ground's) move relative to it:
    # a breadth-first sweep over the reversed edges
    indeg = np.zeros(n + 1, np.int64)
    for a in range(n):
        for s in range(2):
            if out[a, s] >= 0:
                indeg[out[a, s] + 1] += 1
    for a in range(n):
        indeg[a + 1] += indeg[a]
    inn = np.empty(indeg[n], np.int64)
    fill = indeg[:n].copy()
    for a in range(n):
        for s in range(2):
            b = out[a, s]
            if b >= 0:
                inn[fill[b]] = a
                fill[b] += 1
    floppy = np.zeros(n, np.bool_)
    tail = 0
    for a in range(n):
        if peb[a] > 0 and not ground[a]:
            floppy[a] = True
            stack[tail] = a
            tail += 1
    head = 0
    while head < tail:
        b = stack[head]
        head += 1
        for k in range(indeg[b], indeg[b + 1]):
            a = inn[k]
            if not floppy[a] and not ground[a]:
                floppy[a] = True
                stack[tail] = a
                tail += 1
    return floppy


def floppy_particles(n_particles, bonds, supported, *, return_info=False):
    """(N,) bool: particles not rigidly connected to the boundary (generic rigidity).

    Parameters
    ----------
    n_particles : int
    bonds : (B, 2) int
        Bars between particles (a repeated pair counts once).
    supported : (N, 2) bool
        Directions held by the boundary (fixed dof or floor spring); each is a bar to
        the boundary.
    return_info : bool
        Also return a dict: ``grown`` (particles found rigid by growth), ``residue``
        (particles left to the pebble game), ``components`` (their number),
        ``largest_component``, ``compiled`` (numba in use).

    Returns
    -------
    floppy : (N,) bool
    info : dict, only with ``return_info``
    """
    N = int(n_particles)
    supported = np.asarray(supported, dtype=bool).reshape(N, 2)
    b = np.asarray(bonds, dtype=np.int64).reshape(-1, 2)
    lo, hi = _unique_bonds(N, np.ascontiguousarray(b[:, 0]), np.ascontiguousarray(b[:, 1]))
    b = np.column_stack([lo, hi])
    n_held = supported.sum(axis=1).astype(np.int64)
    # 1. growth from the ground on the symmetric adjacency
    indptr, nbr, _ = _adjacency(N, lo, hi)
    rigid = _grow(indptr, nbr, n_held)
    # 2. the residue: components of the bonds among the particles not grown
    res = np.flatnonzero(~rigid)
    floppy = np.zeros(N, dtype=bool)
    info = dict(grown=int(rigid.sum()), residue=int(len(res)), components=0, largest_component=0,
                compiled=HAVE_NUMBA)
    if len(res):
        local = np.full(N, -1, dtype=np.int64)
        local[res] = np.arange(len(res))
        inner = b[~rigid[b[:, 0]] & ~rigid[b[:, 1]]]
        cross = b[rigid[b[:, 0]] != rigid[b[:, 1]]]
        R = len(res)
        A = sp.coo_matrix((np.ones(len(inner)), (local[inner[:, 0]], local[inner[:, 1]])), shape=(R, R))
        n_comp, comp = connected_components(A, directed=False)
        info["components"] = int(n_comp)
        info["largest_component"] = int(np.bincount(comp).max())
        # bars to the rigid body.  Bonds to one grown particle meet at one point (bars
        # concurrent there leave a rotation about it): one anchor per component and grown
        # particle.  A held direction is a bar to a point of its own (one per residue
        # particle at most, else it would have grown).
        p_in = np.where(rigid[cross[:, 0]], cross[:, 1], cross[:, 0])
        q_out = np.where(rigid[cross[:, 0]], cross[:, 0], cross[:, 1])
        key, which = np.unique(np.column_stack([comp[local[p_in]], q_out]), axis=0, return_inverse=True)
        which = np.asarray(which).ravel()
        held = np.repeat(np.arange(R), n_held[res])
        to_body = np.concatenate([local[p_in], held])
        n_anchor = len(key) + len(held)
        anchor_of = np.concatenate([which, len(key) + np.arange(len(held))])
        c_anchor = np.concatenate([key[:, 0], comp[held]]).astype(np.int64)
        # nodes: residue particles, then each component's ground pair, then the anchors
        g0 = R + 2 * np.arange(n_comp)
        g1 = g0 + 1
        anchors = R + 2 * n_comp + np.arange(n_anchor)
        n = R + 2 * n_comp + n_anchor
        # the grounds first, anchors tied to them, then the bars to anchors and the bonds
        bar_u = np.concatenate([g0, anchors, anchors, to_body, local[inner[:, 0]]])
        bar_v = np.concatenate([g1, g0[c_anchor], g1[c_anchor], anchors[anchor_of], local[inner[:, 1]]])
        ground = np.zeros(n, dtype=bool)
        ground[g0] = ground[g1] = True
        fl = _play(n, bar_u, bar_v, g0, g1, ground)
        floppy[res] = fl[:R]
    return (floppy, info) if return_info else floppy
