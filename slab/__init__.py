"""The command line, scene files, sweeps and studies (the top layer)."""

__version__ = "0.1.0"
