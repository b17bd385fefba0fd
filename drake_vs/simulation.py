"""Simulate a scenario with Drake's Simulator and judge how it ended.

``simulate(scenario)`` builds the loop, runs it with the scenario's integrator until the
loop's :class:`~drake_vs.systems.run_judge.RunJudge` ends it (converged, diverged, features
lost, singular, local minimum, limit reached) or the duration elapses, and returns a
:class:`SimulationResult` with the log arrays and the summary.  Nothing computed before a stop
is lost: the log holds every sample up to it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorStatus

from drake_vs.log_collection import run_log
from drake_vs.loops import Loop, build_loop
from drake_vs.run_control import RunStopped, interruptible
from drake_vs.run_log import RunLog, RunSummary
from drake_vs.run_summary import Outcome, summarize
from drake_vs.scenario import Scenario, load_scenario
from drake_vs.systems.run_judge import verdict_of
from drake_vs.verdicts import RunError, Verdict

__all__ = ["SimulationResult", "build_loop", "make_simulator", "simulate"]


def _advance(simulator: Simulator, loop: Loop, outcome: Outcome) -> None:
    """Run to the end time or the judge's verdict, then complete the last sample's decisions."""
    status = simulator.Initialize()
    if status.reason() != SimulatorStatus.ReturnReason.kReachedTerminationCondition:
        status = simulator.AdvanceTo(loop.end_time())
    if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
        outcome.verdict, outcome.reason = verdict_of(status.message())
    if loop.logs.records:
        # The decisions taken at the last instant (the samples' updates) complete the last row.
        simulator.AdvancePendingEvents()


@dataclass
class SimulationResult:
    """What :func:`simulate` returns."""

    scenario: Scenario
    log: RunLog
    summary: RunSummary
    loop: Loop


def make_simulator(loop: Loop) -> Simulator:
    """A Simulator for the loop with the scenario's integrator settings (Drake's SimulatorConfig)."""
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(loop.scenario.simulation.integrator, simulator)
    return simulator


def depth_limit(loop: Loop, root_context) -> float:
    """The camera-retreat bound (m): ``max_depth_ratio`` times the largest initial or desired depth."""
    camera = loop.point_camera
    initial = camera.depths_output.Eval(camera.GetMyContextFromRoot(root_context))
    ratio = loop.scenario.simulation.max_depth_ratio
    return ratio * max(float(np.max(initial)), float(np.max(loop.desired_depths)))


#: Rough cost of one simulator step (s), to tell a user what a refused run would have cost:
#: about 0.1 ms for a free-camera sample, 0.3 ms for an arm's 1 ms step (docs/performance.md).
STEP_COST = {"free_camera": 1e-4, "arm": 3e-4}


def check_run_cost(loop: Loop) -> None:
    """Refuse, before it starts, a run that would take more steps than ``simulation.max_steps``."""
    sim = loop.scenario.simulation
    steps = loop.minimum_steps()
    if steps > sim.max_steps:
        cost = steps * STEP_COST["arm" if loop.robot is not None else "free_camera"]
        loop.scenario.where("simulation.max_steps").fail(
            f"the run would take at least {steps:.3g} simulator steps ({sim.duration:g} s simulated; about "
            f"{cost / 3600:.3g} h of computing) and the bound is {sim.max_steps:.3g}; shorten "
            "simulation.duration, lengthen the time steps, or raise simulation.max_steps to run it")


def simulate(scenario: Scenario | str, loop: Loop | None = None, initial_pose_WC: np.ndarray | None = None,
             wall_time_limit: float | None = None, extend=None, configure=None) -> SimulationResult:
    """Build (unless ``loop`` is given), run and judge a scenario.

    Whatever ends the run (a verdict, the duration, Ctrl-C, SIGTERM, ``wall_time_limit``, a
    system refusing its input, a failed simulation step), the result holds the log of every
    sample up to then and a summary whose verdict says why it ended.

    Args:
        scenario: a Scenario or the name/path of one.
        loop: a diagram already built from ``scenario`` (reused across runs by sweeps).
        initial_pose_WC: free-camera loops: start from this camera pose vector instead of the
            scenario's.
        wall_time_limit: stop (verdict ``interrupted``) after this many seconds of wall time
            (main thread only).
        extend, configure: views of the run (see :class:`drake_vs.views.RunViews`):
            ``extend(builder, ViewPorts)`` when the loop is built here, ``configure(simulator,
            loop)`` once the simulator is made.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if loop is None:
        loop = build_loop(scenario, extend=extend)
    check_run_cost(loop)
    simulator = make_simulator(loop)
    if configure is not None:
        configure(simulator, loop)
    context = simulator.get_mutable_context()
    if initial_pose_WC is not None:
        camera = loop.free_camera.camera
        camera.set_pose(camera.GetMyMutableContextFromRoot(context), initial_pose_WC)
    judge = loop.judge
    judge.set_depth_limit(judge.GetMyMutableContextFromRoot(context), depth_limit(loop, context))

    start = time.perf_counter()
    outcome = Outcome()
    try:
        with interruptible(wall_time_limit):
            _advance(simulator, loop, outcome)
    except RunError as error:  # a system refused its input (a broken camera image): keep the log so far
        outcome.verdict, outcome.reason = Verdict.ERROR, str(error)
    except (KeyboardInterrupt, RunStopped) as stop:
        why = stop.reason if isinstance(stop, RunStopped) else "interrupted by the user (Ctrl-C)"
        outcome.verdict, outcome.reason = Verdict.INTERRUPTED, f"{why} at t = {simulator.get_context().get_time():.4g} s"
    except (RuntimeError, ArithmeticError, np.linalg.LinAlgError) as error:  # Drake refused a step, a law failed
        outcome.verdict, outcome.reason = Verdict.ERROR, f"the simulation failed at t = " \
            f"{simulator.get_context().get_time():.4g} s: {str(error).splitlines()[0] if str(error) else type(error).__name__}"
    wall_time = time.perf_counter() - start

    log = run_log(loop, simulator.get_context())
    summary = summarize(loop, log, outcome, simulator.get_context(), wall_time, simulator.get_num_steps_taken())
    return SimulationResult(scenario=scenario, log=log, summary=summary, loop=loop)
