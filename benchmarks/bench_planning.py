"""Speed of planning from demonstrations: the SOCP per step and the whole plan.

Run:  python benchmarks/bench_planning.py [--steps 500] [--repeat 3] [--json out.json]

Times are CPU (thread) time unless named wall: the machine may be shared.

On one core.  Plans Simulation 1's shape stretched to ``--steps`` frames (three
constant-velocity demonstrations, 6 features, 60 deg about y, at 30 fps), and reports:

* the whole ``make_plan`` (preprocessing, smoothing, every step) wall time, best of --repeat;
* per step: Drake's ``Solve`` call (Clarabel's own reported time inside it), the coefficient
  update, the arm kinematics, as median / mean / max;
* building the program once and updating it against building a fresh program every step;
* the problem size (variables, Lorentz cones, constraint rows);
* the tracking run (``--tracking``, on by default): plan_sim1's arm loop executing its plan
  (ideal camera; the plan made beforehand) for the plan's duration plus 1 s, CPU time per
  simulated second and per 1 ms step, against the same loop regulating (``planning.track:
  none``) over the same time: the cost of the trajectory source and the feed-forward.

Targets (issue 10): under 5 ms per step, under 5 s for a 500-step plan (the seed's MATLAB and
SeDuMi: about 30 s for 511 frames).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from drake_vs.planning import planner
from drake_vs.planning.config import PlanningConfig
from drake_vs.planning.kinematics import ObjectKinematics
from drake_vs.planning.socp import StepProgram
from drake_vs.planning.synthetic import generate_demonstrations, simulation_1

from _timing import pin_to_one_core, unbounded_simulator


def _stats(seconds) -> dict:
    ms = np.asarray(seconds) * 1e3
    return {"median_ms": float(np.median(ms)), "mean_ms": float(ms.mean()), "max_ms": float(ms.max())}


def _timed_plans(steps: int, repeat: int):
    """Best make_plan wall and CPU times, the CPU time of each step's update + Solve, the plan,
    the step data of the first run, the cell and the config.  CPU (thread) time is what the
    process itself used: on a machine shared with other work it is far steadier than wall time."""
    period = 1.0 / 30.0
    longest = (steps - 1) * period
    config = simulation_1(durations=[0.94 * longest, 0.97 * longest, longest], check_reachability="none")
    generated = generate_demonstrations(config)
    planning = PlanningConfig()
    captured, step_cpu = [], []
    original = StepProgram.solve

    def instrumented(self, data):
        if len(captured) < steps:
            captured.append(data)
        start = time.thread_time()
        solution = original(self, data)
        step_cpu.append(time.thread_time() - start)
        return solution

    best = {"wall_s": np.inf, "cpu_s": np.inf}
    StepProgram.solve = instrumented
    try:
        for _ in range(repeat):
            wall, cpu = time.perf_counter(), time.process_time()
            plan = planner.make_plan(generated.demonstrations, planning, workcell=generated.workcell)
            best["wall_s"] = min(best["wall_s"], time.perf_counter() - wall)
            best["cpu_s"] = min(best["cpu_s"], time.process_time() - cpu)
    finally:
        StepProgram.solve = original
    return best, step_cpu, plan, captured, generated.workcell, planning


def _component_times(plan, captured, cell, planning) -> dict:
    """CPU (thread) times of the parts of a step, and of a fresh program against the reused one."""
    arm = cell.arm()
    bounds, weights = planner.planning_bounds(planning, cell, arm), planner.planning_weights(planning, cell.num_points)
    options = dict(iterative_refinement=planning.solver_iterative_refinement)
    program = StepProgram(cell.num_points, bounds, weights, planning.solver_tolerance, **options)
    update, kin, fresh, reused = [], [], [], []
    for d in captured:
        start = time.thread_time()
        program.update(d)
        update.append(time.thread_time() - start)
    kinematics = ObjectKinematics(arm, cell.intrinsics, cell.points_O)
    for q in plan.q:
        start = time.thread_time()
        kinematics.state(q)
        kin.append(time.thread_time() - start)
    # Interleaved, so that a change of machine load hits both alike.
    for d in captured[:: max(1, len(captured) // 100)]:
        start = time.thread_time()
        StepProgram(cell.num_points, bounds, weights, planning.solver_tolerance, **options).solve(d)
        fresh.append(time.thread_time() - start)
        start = time.thread_time()
        program.solve(d)
        reused.append(time.thread_time() - start)
    return {"coefficient_update": _stats(update), "arm_kinematics": _stats(kin),
            "build_and_solve_fresh_each_step": _stats(fresh), "update_and_solve_reused_program": _stats(reused)}


def _tracking_costs(repeat: int) -> dict:
    """CPU time of plan_sim1 tracking its plan against regulating, over the same simulated span."""
    from drake_vs.loops import build_loop
    from drake_vs.scenario import load_scenario, scenario_with
    from drake_vs.scenario_planning import tracking_plan

    base = scenario_with(load_scenario("plan_sim1"), **{"simulation.stop_tolerance": 0.0})
    span = float(tracking_plan(base).t[-1]) + 1.0
    runs = {"tracking": base, "regulating": scenario_with(base, **{"planning.track": "none"})}
    out = {}
    for name, scenario in runs.items():
        build = []
        best_cpu, steps = np.inf, 0
        for _ in range(repeat):
            start = time.process_time()
            loop = build_loop(scenario)
            build.append(time.process_time() - start)
            simulator = unbounded_simulator(loop)
            start = time.process_time()
            simulator.AdvanceTo(span)
            best_cpu = min(best_cpu, time.process_time() - start)
            steps = simulator.get_num_steps_taken()
        out[name] = {"simulated_s": span, "best_cpu_s": best_cpu, "cpu_per_simulated_s": best_cpu / span,
                     "steps": steps, "cpu_per_step_us": best_cpu / steps * 1e6, "build_cpu_s_median": float(np.median(build))}
    out["tracking_over_regulating"] = out["tracking"]["best_cpu_s"] / out["regulating"]["best_cpu_s"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", default=None)
    parser.add_argument("--no-tracking", dest="tracking", action="store_false", help="skip the tracking run")
    args = parser.parse_args()
    pin_to_one_core()
    best, step_cpu, plan, captured, cell, planning = _timed_plans(args.steps, args.repeat)
    steps = plan.steps
    report = {
        "load_average_1min": os.getloadavg()[0],   # other work on the machine inflates wall times
        "plan_steps": plan.num_steps,
        "socps": len(steps),
        "problem_size": plan.problem_size,
        "make_plan_best_wall_s": best["wall_s"],
        "make_plan_best_cpu_s": best["cpu_s"],
        "make_plan_cpu_per_step_ms": best["cpu_s"] / len(steps) * 1e3,
        "update_and_solve_cpu": _stats(step_cpu),
        "solve_call_wall": _stats([s.solve_time for s in steps]),
        "clarabel_reported": _stats([s.solver_time for s in steps]),
        "iterations_mean": float(np.mean([s.iterations for s in steps])),
        **_component_times(plan, captured, cell, planning),
    }
    print(f"machine load average (1 min) at the end: {report['load_average_1min']:.1f} on {os.cpu_count()} cores")
    print(f"plan of {plan.num_steps} steps ({len(steps)} SOCPs), problem size {plan.problem_size}")
    print(f"make_plan (all of it), best of {args.repeat}: CPU {best['cpu_s']:.3f} s "
          f"({report['make_plan_cpu_per_step_ms']:.2f} ms/step), wall {best['wall_s']:.3f} s")
    for key in ("update_and_solve_cpu", "solve_call_wall", "clarabel_reported", "coefficient_update", "arm_kinematics",
                "build_and_solve_fresh_each_step", "update_and_solve_reused_program"):
        s = report[key]
        print(f"  {key:34s} median {s['median_ms']:.3f} ms  mean {s['mean_ms']:.3f} ms  max {s['max_ms']:.3f} ms")
    print(f"  Clarabel iterations per step: {report['iterations_mean']:.1f}")
    if args.tracking:
        report["tracking_run"] = tracking = _tracking_costs(args.repeat)
        for name in ("tracking", "regulating"):
            t = tracking[name]
            print(f"plan_sim1 {name:10s} {t['simulated_s']:.2f} s simulated: best CPU {t['best_cpu_s']:.3f} s "
                  f"({t['cpu_per_simulated_s']:.3f} s per simulated s, {t['cpu_per_step_us']:.0f} us per step of "
                  f"{t['steps']}); loop build {t['build_cpu_s_median']:.3f} s")
        print(f"  tracking / regulating CPU: {tracking['tracking_over_regulating']:.3f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
