"""Studies at scale: the sweep engine (runs -> records, on a local pool, Dask or a batched
diagram), sweep specs (``drake-vs sweep``) and the robustness study (``drake-vs study``).

* :mod:`.runs` -- a :class:`Run` (scenario + overrides + seed + key) and its record.
* :mod:`.worker` -- what executes a run (in whatever process the executor chose).
* :mod:`.executors` -- the local process pool and Dask (``dask.distributed``).
* :mod:`.table` -- the results table records stream to (Parquet or CSV), keyed by run.
* :mod:`.engine` -- :func:`run_sweep`.
"""

from drake_vs.studies.engine import SweepOutcome, run_sweep
from drake_vs.studies.executors import DaskExecutor, LocalPool
from drake_vs.studies.runs import TIMING_FIELDS, Run, comparable
from drake_vs.studies.table import ResultsTable

__all__ = ["DaskExecutor", "LocalPool", "ResultsTable", "Run", "SweepOutcome", "TIMING_FIELDS", "comparable",
           "run_sweep"]
