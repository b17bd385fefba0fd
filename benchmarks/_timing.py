"""Shared helpers of the benchmarks: one core, and the best wall time of a scenario's run."""

from __future__ import annotations

import os
import time


def pin_to_one_core() -> None:
    """Run on one core (the benchmarks report single-core figures)."""
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        pass


def unbounded_simulator(loop):
    """An initialized Simulator of ``loop`` whose RunJudge has the camera-retreat bound lifted
    (a benchmark's run must not stop early on it)."""
    from drake_vs.simulation import make_simulator

    simulator = make_simulator(loop)
    judge = loop.judge
    judge.set_depth_limit(judge.GetMyMutableContextFromRoot(simulator.get_mutable_context()), 1e9)
    simulator.Initialize()
    return simulator


def best_run(scenario, duration: float, repeat: int) -> tuple[float, int, object]:
    """(best wall time of Simulator.AdvanceTo(duration), steps, last loop) over ``repeat``
    fresh builds, with the loop's RunJudge (callers disable early stops, e.g. a tolerance of
    0; the camera-retreat bound is lifted here)."""
    from drake_vs.loops import build_loop

    best, steps, loop = float("inf"), 0, None
    for _ in range(repeat):
        loop = build_loop(scenario)
        simulator = unbounded_simulator(loop)
        start = time.perf_counter()
        simulator.AdvanceTo(duration)
        best = min(best, time.perf_counter() - start)
        steps = simulator.get_num_steps_taken()
    return best, steps, loop


def best_per_sample(diagram, duration: float, period: float, repeat: int) -> float:
    """Best wall time (s) per sample of ``period`` of Simulator.AdvanceTo(duration) on fresh
    simulators of ``diagram``."""
    from pydrake.systems.analysis import Simulator

    best = float("inf")
    for _ in range(repeat):
        simulator = Simulator(diagram)
        simulator.Initialize()
        start = time.perf_counter()
        simulator.AdvanceTo(duration)
        best = min(best, time.perf_counter() - start)
    return best / (round(duration / period) + 1)
