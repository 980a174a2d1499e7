"""Sweeps: many scenarios from one file, on local processes or a Dask cluster,
into one resumable table, with figures (docs/sweeps.md).

Files, one concept each: ``axes`` (an axis of the sweep file and its
values), ``spec`` (the sweep file, ``Sweep``, validated before any run),
``expand`` (axes -> runs), ``worker`` (one run in a worker, a row whatever
happens), ``executor`` (the executors' interface), ``process_pool`` (local
processes), ``dask_cluster`` (dask.distributed, imported only when used),
``table`` (``DIR/runs.csv``: atomic appends, resume), ``figures``, and
``runner`` (``run_sweep``).
"""

from .runner import SweepReport, run_sweep
from .spec import SUMMARY_KEYS, Sweep
from .table import read_table
from .worker import ROW_STATUSES

__all__ = ["ROW_STATUSES", "SUMMARY_KEYS", "Sweep", "SweepReport", "read_table", "run_sweep"]
