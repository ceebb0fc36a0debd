"""The toolkit's shared layer: input checks, the ``slab`` command line."""

__version__ = "0.1.0"
