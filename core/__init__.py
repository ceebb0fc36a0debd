"""The neutral base layer: input validation, figure conventions and saving, sparse solvers.

Every package of the toolkit imports from here; this package imports nothing of the
project (layers: ``core`` <- ``meshes`` <- ``continuum`` <- ``micro`` <- ``compare`` <- ``slab``).
"""
