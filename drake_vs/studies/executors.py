"""Executors: where a sweep's tasks run.  Each takes a list of tasks (see :mod:`.worker`) and
yields ``(task index, records)`` as tasks finish, in any order; the engine puts records back in
run order, so results never depend on the executor or the number of workers.

* :class:`LocalPool` -- a process pool on this machine (``processes=1``: in this process, no pool).
* :class:`DaskExecutor` -- ``dask.distributed``: an existing cluster (``scheduler="tcp://HOST:PORT"``)
  or a :class:`distributed.LocalCluster` of ``local_workers`` single-threaded worker processes.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

from drake_vs.studies.worker import execute_task


def available_cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


class ExecutorError(RuntimeError):
    """An executor that cannot start (Dask missing, a scheduler that does not answer)."""


class LocalPool:
    """A pool of ``processes`` spawned worker processes (default: all cores); 1 runs the tasks
    in this process, one after the other."""

    name = "local"

    def __init__(self, processes: int | None = None):
        if processes is not None and processes < 1:
            raise ValueError(f"LocalPool: processes must be >= 1, got {processes}")
        self.processes = available_cores() if processes is None else int(processes)

    @property
    def workers(self) -> int:
        return self.processes

    def describe(self) -> str:
        return "in-process" if self.processes == 1 else f"local pool of {self.processes} processes"

    def map_tasks(self, tasks):
        if self.processes == 1:
            for index, (texts, runs) in enumerate(tasks):
                yield index, execute_task(texts, runs)
            return
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(self.processes, max(len(tasks), 1)), mp_context=context) as pool:
            futures = {pool.submit(execute_task, texts, runs): index for index, (texts, runs) in enumerate(tasks)}
            try:
                for future in as_completed(futures):
                    yield futures[future], future.result()
            finally:
                for future in futures:
                    future.cancel()


class DaskExecutor:
    """Tasks on a Dask cluster: ``scheduler`` (an address such as ``tcp://10.0.0.5:8786``) or
    ``local_workers`` (a LocalCluster started here, one thread per worker process, closed at
    the end; ``processes=False`` makes its workers threads of this process).  Give exactly one."""

    name = "dask"

    def __init__(self, scheduler: str | None = None, local_workers: int | None = None, connect_timeout: float = 20.0,
                 processes: bool = True):
        if (scheduler is None) == (local_workers is None):
            raise ValueError("DaskExecutor: give a scheduler address or a number of local workers (one of them)")
        if local_workers is not None and local_workers < 1:
            raise ValueError(f"DaskExecutor: local_workers must be >= 1, got {local_workers}")
        self.scheduler, self.local_workers, self.connect_timeout = scheduler, local_workers, connect_timeout
        self._workers = local_workers
        self.processes = processes

    @property
    def workers(self) -> int:
        return self._workers or 0

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"Dask cluster at {self.scheduler} ({self.workers} workers)"
        return f"Dask LocalCluster of {self.local_workers} workers" + ("" if self.processes else " (threads)")

    def _client(self):
        try:
            from distributed import Client, LocalCluster
        except ImportError as error:
            raise ExecutorError("the Dask executor needs dask.distributed: pip install 'dask[distributed]'") from error
        if self.scheduler is not None:
            try:
                client = Client(self.scheduler, timeout=self.connect_timeout)
            except (OSError, TimeoutError) as error:
                raise ExecutorError(f"no Dask scheduler answered at {self.scheduler}: {error}") from error
            self._workers = len(client.scheduler_info().get("workers", {}))
            return client, None
        cluster = LocalCluster(n_workers=self.local_workers, threads_per_worker=1, processes=self.processes,
                               dashboard_address=":0", silence_logs=40)
        return Client(cluster), cluster

    def map_tasks(self, tasks):
        from distributed import as_completed as dask_completed

        client, cluster = self._client()
        try:
            futures = [client.submit(execute_task, texts, runs, pure=False) for texts, runs in tasks]
            index = {future.key: i for i, future in enumerate(futures)}
            for future in dask_completed(futures):
                yield index[future.key], future.result()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
