"""Studies: sweeps over scene parameters and seed ensembles, one result file per point.

A study is a base scene and a set of points, each point a ``{dotted.key.path: value}``
override of the base (``micro.rows``, ``material.K1``, ``floor.kn``, ``load.angle``,
``compare.width``, ``micro.seed``, ...).  Points are computed by a local process pool
(default), inline (``jobs=1``), or on a Dask cluster (``scheduler=ADDRESS`` or
``workers=N`` for a local one).

The package is split by concept; every name is importable from ``slab.study``:

- :mod:`slab.study.points` -- parsing values, the sweep (grid or zip) and seed expansion;
- :mod:`slab.study.store` -- per-point netCDF files (atomic writes, checksums,
  provenance, the manifest, clean-up of interrupted writes);
- :mod:`slab.study.executors` -- inline, process pool (workers die with their parent),
  Dask; which failures are retryable;
- :mod:`slab.study.tables` and :mod:`slab.study.variables` -- the study table (a grid over
  the swept parameters for a product sweep), gathered profiles, units and long names;
- :mod:`slab.study.figures` -- the study figures;
- :mod:`slab.study.runner` -- :func:`run`, which puts them together and resumes.
"""

from .. import __version__
from .errors import CorruptResult, StudyError, StudyIncomplete
from .executors import CONNECT_TIMEOUT, check_jobs, is_retryable
from .figures import PLOT_FIRST, plot_ensemble, plot_table
from .points import Point, expand, parse_params, parse_values, product_axes
from .runner import StudyFigureWarning, StudyResult, default_point_function, run
from .store import (FORMAT, MANIFEST, POINTS_DIR, checksum, check_out_dir, netcdf_engine, read_result,
                    remove_stale_temporaries, stamp, write_atomic, write_text_atomic)
from .tables import assemble_table, column_attrs, gather, summary, table_dataset, write_table
from .variables import UNITS_CONVENTION, VARIABLES, annotate, describe, netcdf_name

#: Old private spelling used by ``slab run`` (the point's provenance stamp).
_stamp = stamp

__all__ = ["StudyError", "StudyIncomplete", "CorruptResult", "Point", "expand", "parse_params", "parse_values",
           "product_axes", "run", "StudyResult", "StudyFigureWarning", "default_point_function", "read_result",
           "write_atomic", "write_text_atomic", "checksum", "check_out_dir", "netcdf_engine", "stamp",
           "remove_stale_temporaries", "assemble_table", "column_attrs", "write_table", "table_dataset", "gather", "summary",
           "plot_table", "plot_ensemble", "annotate", "describe", "netcdf_name", "VARIABLES", "UNITS_CONVENTION",
           "FORMAT", "MANIFEST", "POINTS_DIR", "CONNECT_TIMEOUT", "PLOT_FIRST", "check_jobs", "is_retryable"]
