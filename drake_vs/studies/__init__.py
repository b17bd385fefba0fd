"""Studies at scale: the sweep engine (runs -> records, on a local pool, Dask or a batched
diagram), sweep specs (``drake-vs sweep``) and the robustness study (``drake-vs study``).

* :mod:`.runs` -- a :class:`Run` (scenario + overrides + seed + key) and its record.
* :mod:`.worker` -- what executes a run (in whatever process the executor chose).
* :mod:`.executors` -- the local process pool and Dask (``dask.distributed``).
* :mod:`.table` -- the results table records stream to (Parquet or CSV), keyed by run.
* :mod:`.engine` -- :func:`run_sweep`.
"""

from drake_vs._lazy import lazy_exports

# Imported on first use (PEP 562): the CLI registers the study commands at start-up, and a
# `drake-vs simulate` should not import the engine, its executors and their workers.
_EXPORTS = {
    "DaskExecutor": "drake_vs.studies.executors",
    "LocalPool": "drake_vs.studies.executors",
    "ResultsTable": "drake_vs.studies.table",
    "Run": "drake_vs.studies.runs",
    "SweepOutcome": "drake_vs.studies.engine",
    "TIMING_FIELDS": "drake_vs.studies.runs",
    "comparable": "drake_vs.studies.runs",
    "run_sweep": "drake_vs.studies.engine",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = ["DaskExecutor", "LocalPool", "ResultsTable", "Run", "SweepOutcome", "TIMING_FIELDS", "comparable",
           "run_sweep"]
