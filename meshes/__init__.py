"""gmsh-generated slab meshes, graded towards the load, read through meshio.

    from meshes import MeshSpec, slab_mesh
    mesh = slab_mesh(MeshSpec(width=4, height=1, h_min=0.01, h_max=0.2))
"""

from .locate import TriangleLocator
from .session import gmsh_session
from .slab_mesh import BOUNDARIES, REGIONS, SlabMesh, cache_info, clear_cache, slab_mesh
from .spec import MeshSizeError, MeshSpec

__all__ = ["MeshSpec", "MeshSizeError", "SlabMesh", "slab_mesh", "gmsh_session", "clear_cache", "cache_info", "BOUNDARIES", "REGIONS", "TriangleLocator"]
