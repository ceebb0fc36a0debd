"""gmsh-generated slab meshes, graded towards the load, read through meshio.

    from meshes import MeshSpec, slab_mesh
    mesh = slab_mesh(MeshSpec(width=4, height=1, h_min=0.01, h_max=0.2))

and, without gmsh, meshes aligned with the bond directions of a triangular lattice
(:mod:`meshes.aligned`):

    from meshes import AlignedSpec, aligned_mesh
    mesh = aligned_mesh(AlignedSpec(width=4, height=1, rows=16, levels=3, radius=0.25))
"""

from .aligned import AlignedSpec, aligned_mesh
from .locate import TriangleLocator
from .session import gmsh_session
from .slab_mesh import BOUNDARIES, REGIONS, SlabMesh, cache_info, clear_cache, slab_mesh
from .spec import MeshSizeError, MeshSpec

__all__ = ["BOUNDARIES", "REGIONS", "AlignedSpec", "MeshSizeError", "MeshSpec", "SlabMesh", "TriangleLocator", "aligned_mesh", "cache_info",
           "clear_cache", "gmsh_session", "slab_mesh"]
