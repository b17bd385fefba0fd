"""The sweep engine: :func:`run_sweep` runs a list of :class:`~drake_vs.studies.runs.Run` on an
executor and gives one record per run, in run order, whatever the executor or its number of
workers.

    from drake_vs.studies import Run, run_sweep, DaskExecutor
    runs = [Run(f"gain={g}", "tutorial4pts", {"controller.gain": g}) for g in (0.2, 0.5, 1.0)]
    outcome = run_sweep(runs)                                   # local pool, all cores
    outcome = run_sweep(runs, DaskExecutor(local_workers=2))    # Dask LocalCluster
    outcome = run_sweep(runs, table="out/sweep.parquet")        # streamed; a rerun skips done runs

:func:`iter_sweep` yields the records as runs finish (for a caller that streams them itself).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

from drake_vs.studies.executors import DaskExecutor, LocalPool
from drake_vs.studies.runs import Run, base_record
from drake_vs.studies.table import ResultsTable
from drake_vs.studies.worker import scenario_digest


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` returns.

    Attributes:
        records: one per run, in the order of the runs given.
        wall_time: seconds for the runs executed now (not those a resumed table held).
        executed: how many runs ran now; ``skipped`` how many the table already held.
        executor: a description of where they ran.
        table: the results table file, or None.
    """

    records: list[dict]
    wall_time: float
    executed: int
    skipped: int
    executor: str
    table: object = None
    workers: int = 1
    extra: dict = field(default_factory=dict)

    @property
    def runs_per_second(self) -> float:
        return self.executed / self.wall_time if self.wall_time > 0 else 0.0

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for record in self.records:
            out[record["verdict"]] = out.get(record["verdict"], 0) + 1
        return out


def _prepare(runs: list[Run]):
    """Runs whose ``scenario`` is the digest of its YAML text, and ``{digest: (text, source, name)}``."""
    from drake_vs.scenario import Scenario, load_scenario, scenario_to_yaml

    texts: dict = {}
    by_object: dict = {}
    prepared = []
    for run in runs:
        ident = id(run.scenario) if isinstance(run.scenario, Scenario) else ("name", str(run.scenario))
        if ident not in by_object:
            scenario = run.scenario if isinstance(run.scenario, Scenario) else load_scenario(run.scenario)
            text = scenario_to_yaml(scenario)
            digest = scenario_digest(text + scenario.source)
            texts[digest] = (text, scenario.source, scenario.name)
            by_object[ident] = digest
        prepared.append(dataclasses.replace(run, scenario=by_object[ident]))
    return prepared, texts


def _check_keys(runs: list[Run]) -> None:
    seen = set()
    for run in runs:
        if not isinstance(run.key, str) or not run.key:
            raise ValueError(f"run_sweep: a run's key must be a non-empty string, got {run.key!r}")
        if run.key in seen:
            raise ValueError(f"run_sweep: two runs have the key {run.key!r} (keys name rows of the results table)")
        seen.add(run.key)


def default_executor(runs: list[Run]):
    """The batched diagram when every run is a free-camera run of the sampled IBVS law
    (:func:`~drake_vs.studies.batched.all_batchable`), else a local pool on all cores."""
    from drake_vs.studies.batched import BatchedExecutor, all_batchable

    return BatchedExecutor() if all_batchable(runs) else LocalPool()


def iter_sweep(runs: list[Run], executor=None, table: ResultsTable | None = None, chunk_size: int | None = None):
    """Yield ``(position, record, fresh)`` as runs finish: ``position`` in ``runs``; ``fresh``
    False for records a resumed ``table`` already held (those come first)."""
    _check_keys(runs)
    executor = default_executor(runs) if executor is None else executor
    done = table.done() if table is not None else {}
    for i, run in enumerate(runs):
        if run.key in done:
            yield i, done[run.key], False
    todo = [(i, run) for i, run in enumerate(runs) if run.key not in done]
    if not todo:
        return
    try:
        prepared, texts = _prepare([run for _, run in todo])
    except Exception as error:  # a scenario that does not load fails its runs, not the sweep
        for i, run in todo:
            record = base_record(run, str(getattr(run.scenario, "name", run.scenario)))
            record.update(verdict="error", reason=f"{type(error).__name__}: {error}"[:500],
                          error=f"{type(error).__name__}: {error}"[:2000])
            if table is not None:
                table.add([record])
            yield i, record, True
        return
    if chunk_size is None:
        chunk_size = getattr(executor, "chunk_size", None)
    if chunk_size is None:
        chunk_size = max(1, min(16, math.ceil(len(prepared) / (4 * max(executor.workers, 1)))))
    positions = [i for i, _ in todo]
    tasks, task_positions = [], []
    for k in range(0, len(prepared), chunk_size):
        chunk = prepared[k:k + chunk_size]
        used = {run.scenario for run in chunk}
        tasks.append(({d: texts[d] for d in used}, chunk))
        task_positions.append(positions[k:k + chunk_size])
    for index, records in executor.map_tasks(tasks):
        if table is not None:
            table.add(records)
        for position, record in zip(task_positions[index], records):
            yield position, record, True


def run_sweep(runs: list[Run], executor=None, table=None, chunk_size: int | None = None, progress: bool = True,
              desc: str = "sweep") -> SweepOutcome:
    """Run every run (see the module docstring) and return the records in run order.

    Args:
        runs: the runs; keys unique.
        executor: a :class:`LocalPool`, a :class:`DaskExecutor`, or a
            :class:`~drake_vs.studies.batched.BatchedExecutor`; default (None): batched when every
            run is a free-camera run of the sampled IBVS law, else a local pool on all cores.
        table: a :class:`ResultsTable` or a file name (``.parquet``/``.csv``): records stream to
            it, and runs it already holds are not run again.
        chunk_size: runs per task (default: about four tasks per worker, at most 16 runs each).
        progress: a tqdm bar on stderr (terminals only).
    """
    from drake_vs.progress import progress_bar

    if table is not None and not isinstance(table, ResultsTable):
        table = ResultsTable(table)
    executor = default_executor(runs) if executor is None else executor
    records: list = [None] * len(runs)
    skipped = 0
    bar = progress_bar(len(runs), desc, unit="run", quiet=not progress)
    done = 0

    def advance_to(count: int) -> None:
        if count > bar.n:
            bar.update(min(count, len(runs)) - bar.n)

    # A batched executor reports the runs a batch has ended while it runs (its records come at
    # the batch's end): the bar moves with it.
    reports = hasattr(executor, "on_runs_ended")
    if reports:
        executor.on_runs_ended = lambda ended: advance_to(done + ended)
    start = time.perf_counter()
    try:
        for position, record, fresh in iter_sweep(runs, executor, table, chunk_size):
            records[position] = record
            skipped += not fresh
            done += 1
            advance_to(done)
    finally:
        if reports:
            executor.on_runs_ended = None
        bar.close()
        if table is not None:
            table.write(order=[run.key for run in runs])
    wall = time.perf_counter() - start
    return SweepOutcome(records=records, wall_time=wall, executed=len(runs) - skipped, skipped=skipped,
                        executor=executor.describe(), table=None if table is None else table.path,
                        workers=max(executor.workers, 1))


__all__ = ["DaskExecutor", "LocalPool", "SweepOutcome", "iter_sweep", "run_sweep"]
