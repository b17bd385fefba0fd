"""Speed of planning from demonstrations: the SOCP per step and the whole plan.

Run:  python benchmarks/bench_planning.py [--steps 500] [--repeat 3] [--json out.json]

On one core.  Plans Simulation 1's shape stretched to ``--steps`` frames (three
constant-velocity demonstrations, 6 features, 60 deg about y, at 30 fps), and reports:

* the whole ``make_plan`` (preprocessing, smoothing, every step) wall time, best of --repeat;
* per step: Drake's ``Solve`` call (Clarabel's own reported time inside it), the coefficient
  update, the arm kinematics, as median / mean / max;
* building the program once and updating it against building a fresh program every step;
* the problem size (variables, Lorentz cones, constraint rows).

Targets (issue 10): under 5 ms per step, under 5 s for a 500-step plan (the seed's MATLAB and
SeDuMi: about 30 s for 511 frames).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from _timing import pin_to_one_core

from drake_vs.planning import planner
from drake_vs.planning.config import PlanningConfig
from drake_vs.planning.kinematics import ObjectKinematics
from drake_vs.planning.socp import StepProgram
from drake_vs.planning.synthetic import generate_demonstrations, simulation_1


def _stats(seconds) -> dict:
    ms = np.asarray(seconds) * 1e3
    return {"median_ms": float(np.median(ms)), "mean_ms": float(ms.mean()), "max_ms": float(ms.max())}


def _timed_plans(steps: int, repeat: int):
    """(best make_plan wall time, the plan, the step data of the first run, the cell, config)."""
    period = 1.0 / 30.0
    longest = (steps - 1) * period
    config = simulation_1(durations=[0.94 * longest, 0.97 * longest, longest], check_reachability="none")
    generated = generate_demonstrations(config)
    planning = PlanningConfig()
    captured = []
    original = StepProgram.solve

    def capture(self, data):
        captured.append(data)
        return original(self, data)

    best, plan = np.inf, None
    try:
        for i in range(repeat):
            StepProgram.solve = capture if i == 0 else original
            start = time.perf_counter()
            plan = planner.make_plan(generated.demonstrations, planning, workcell=generated.workcell)
            best = min(best, time.perf_counter() - start)
    finally:
        StepProgram.solve = original
    return best, plan, captured, generated.workcell, planning


def _component_times(plan, captured, cell, planning) -> dict:
    arm = cell.arm()
    bounds, weights = planner.planning_bounds(planning, cell, arm), planner.planning_weights(planning, cell.num_points)
    options = dict(iterative_refinement=planning.solver_iterative_refinement)
    program = StepProgram(cell.num_points, bounds, weights, planning.solver_tolerance, **options)
    update, kin, fresh, reused = [], [], [], []
    for d in captured:
        start = time.perf_counter()
        program.update(d)
        update.append(time.perf_counter() - start)
    kinematics = ObjectKinematics(arm, cell.intrinsics, cell.points_O)
    for q in plan.q:
        start = time.perf_counter()
        kinematics.state(q)
        kin.append(time.perf_counter() - start)
    # Interleaved, so that a change of machine load hits both alike.
    for d in captured[:: max(1, len(captured) // 100)]:
        start = time.perf_counter()
        StepProgram(cell.num_points, bounds, weights, planning.solver_tolerance, **options).solve(d)
        fresh.append(time.perf_counter() - start)
        start = time.perf_counter()
        program.solve(d)
        reused.append(time.perf_counter() - start)
    return {"coefficient_update": _stats(update), "arm_kinematics": _stats(kin),
            "build_and_solve_fresh_each_step": _stats(fresh), "update_and_solve_reused_program": _stats(reused)}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    pin_to_one_core()
    best, plan, captured, cell, planning = _timed_plans(args.steps, args.repeat)
    steps = plan.steps
    report = {
        "plan_steps": plan.num_steps,
        "socps": len(steps),
        "problem_size": plan.problem_size,
        "make_plan_best_s": best,
        "make_plan_per_step_ms": best / len(steps) * 1e3,
        "solve_call": _stats([s.solve_time for s in steps]),
        "clarabel_reported": _stats([s.solver_time for s in steps]),
        "iterations_mean": float(np.mean([s.iterations for s in steps])),
        **_component_times(plan, captured, cell, planning),
    }
    print(f"plan of {plan.num_steps} steps ({len(steps)} SOCPs), problem size {plan.problem_size}")
    print(f"make_plan (all of it), best of {args.repeat}: {best:.3f} s = {report['make_plan_per_step_ms']:.2f} ms/step")
    for key in ("solve_call", "clarabel_reported", "coefficient_update", "arm_kinematics",
                "build_and_solve_fresh_each_step", "update_and_solve_reused_program"):
        s = report[key]
        print(f"  {key:34s} median {s['median_ms']:.3f} ms  mean {s['mean_ms']:.3f} ms  max {s['max_ms']:.3f} ms")
    print(f"  Clarabel iterations per step: {report['iterations_mean']:.1f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
