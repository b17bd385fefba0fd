"""What executes runs, in whichever process an executor picked (this one, a pool worker, a
Dask worker).

A task is ``(scenario_texts, runs)``: the YAML text of each scenario the runs use (keyed by a
digest, so a scenario crosses a process boundary once per task, as text: pydrake's schema types
do not pickle) and the runs, whose ``scenario`` is that digest.  Each process keeps the parsed
scenarios and the loops it built (one per scenario and overrides; a run that changes only the
start pose reuses the diagram), so a worker pays for a build once.
"""

from __future__ import annotations

import hashlib
import os
import threading
import time
import traceback
from collections import OrderedDict

import numpy as np

from drake_vs.studies.runs import Run, base_record

#: Loops a process keeps built (least recently used dropped first).
LOOP_CACHE_SIZE = 16

class _Cache(threading.local):
    """Per thread (a Dask worker may run tasks in threads): parsed scenarios and built loops."""

    def __init__(self):
        self.scenarios: dict = {}
        self.loops: OrderedDict = OrderedDict()


_CACHE = _Cache()


def scenario_digest(text: str) -> str:
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _scenario(digest: str, texts: dict):
    from drake_vs.scenario import scenario_from_yaml

    scenarios = _CACHE.scenarios
    if digest not in scenarios:
        text, source, _ = texts[digest]
        scenarios[digest] = scenario_from_yaml(text, source)
    return scenarios[digest]


def _overrides_key(overrides: dict) -> tuple:
    return tuple(sorted((k, repr(v)) for k, v in overrides.items()))


def _loop_for(digest: str, texts: dict, overrides: dict):
    """``(scenario, loop)`` of a scenario with overrides, built once per process."""
    from drake_vs.loops import build_loop
    from drake_vs.scenario import scenario_with

    loops = _CACHE.loops
    key = (digest, _overrides_key(overrides))
    if key in loops:
        loops.move_to_end(key)
        return loops[key]
    scenario = _scenario(digest, texts)
    if overrides:
        scenario = scenario_with(scenario, **overrides)
    built = (scenario, build_loop(scenario))
    loops[key] = built
    while len(loops) > LOOP_CACHE_SIZE:
        loops.popitem(last=False)
    return built


def execute_run(run: Run, texts: dict) -> dict:
    """The record of one run (never raises for a run's own failure: the record says it)."""
    from drake_vs.simulation import simulate

    start = time.perf_counter()
    record = base_record(run, texts[run.scenario][2])
    record["worker"] = f"{os.getpid()}:{threading.get_ident()}"
    try:
        scenario, loop = _loop_for(run.scenario, texts, run.all_overrides())
        pose = None if run.initial_pose_WC is None else np.asarray(run.initial_pose_WC, dtype=float)
        if pose is not None and loop.free_camera is None:
            raise ValueError("initial_pose_WC is for free-camera runs; this scenario has a robot")
        result = simulate(scenario, loop=loop, initial_pose_WC=pose)
        s = result.summary
        record.update(verdict=s.verdict, reason=s.reason, final_time=s.final_time,
                      final_error_norm=s.final_error_norm, final_translation_error=s.final_translation_error,
                      final_rotation_error=s.final_rotation_error, time_error_below_1e_3=s.time_error_below_1e_3,
                      time_error_below_1e_6=s.time_error_below_1e_6, integrator_steps=s.integrator_steps)
        if run.metrics is not None:
            for name, value in run.metrics(result, run).items():
                record[f"metric.{name}"] = value
    except Exception as error:  # the run's failure is its record
        message = str(error).splitlines()[0] if str(error) else ""
        record.update(verdict="error", reason=f"{type(error).__name__}: {message}"[:500],
                      error=f"{type(error).__name__}: {message}"[:2000])
        if os.environ.get("DRAKE_VS_DEBUG"):
            record["error"] += "\n" + traceback.format_exc()
    record["wall_time"] = time.perf_counter() - start
    return record


def execute_task(texts: dict, runs: list[Run]) -> list[dict]:
    """Records of a chunk of runs, in order."""
    return [execute_run(run, texts) for run in runs]
