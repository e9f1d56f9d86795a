"""Stage 8 (beside the report), sweeps and ensembles of simulations on Dask: the spec
(:mod:`.spec`, its values :mod:`.values` and models :mod:`.models`), one task (:mod:`.task`), the
results (:mod:`.rows`, :mod:`.store`), what is shown (:mod:`.summary`) and the Dask driver
(:mod:`.driver`, :func:`run_sweep`; docs/sweeps.md).
"""

from __future__ import annotations

from .driver import SweepResult, local_cluster, require_dask, run_sweep
from .models import build_mixture
from .rows import COLUMNS
from .spec import SCHEMA, Sweep, Task, load_spec, parse_spec
from .store import INSTALL_HINT, open_store, read_results
from .results_table import summary_table
from .task import bundle_size, run_task, run_tasks, simulate_chunks
from .values import MAX_STEPS, MAX_TASKS

__all__ = ["SCHEMA", "INSTALL_HINT", "COLUMNS", "Task", "Sweep", "SweepResult", "build_mixture",
           "load_spec", "parse_spec", "simulate_chunks", "run_task", "run_tasks", "bundle_size",
           "MAX_TASKS", "MAX_STEPS", "open_store", "read_results", "require_dask",
           "local_cluster", "run_sweep", "summary_table"]
