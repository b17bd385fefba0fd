"""Speed of the arm scenarios: wall time per simulated second, continuous vs discrete plant.

Run:  python benchmarks/bench_arm.py [--duration 10] [--repeat 3] [--json out.json]

Times ``Simulator.AdvanceTo`` only (best of ``--repeat``), early stopping disabled, on one
core.  Also measures the pydrake cost that decides the design of the arm diagram: an idle
Python LeafSystem (no events) in a diagram with continuous state, per integrator step.
"""

from __future__ import annotations

import argparse
import json
import time

from drake_vs import load_scenario, scenario_with

from _timing import best_run, pin_to_one_core

CASES = [
    ("puma_eye_in_hand, discrete plant (shipped)", "puma_eye_in_hand", {}),
    ("puma_eye_in_hand, continuous plant, rk2 1 ms", "puma_eye_in_hand", {"robot.plant_time_step": 0.0}),
    ("puma_eye_in_hand, continuous plant, rk3 1e-6", "puma_eye_in_hand",
     {"robot.plant_time_step": 0.0, "simulation.integrator.integration_scheme": "runge_kutta3",
      "simulation.integrator.max_step_size": 0.01}),
    # Not exact: a 2 ms plant and torque period moves the trajectories (features 6e-4, joint angles
    # 5e-4, joint rates 1e-2, torques 4e-2 of their largest magnitudes; the same convergence time).
    ("puma_eye_in_hand, discrete plant and torque at 2 ms", "puma_eye_in_hand",
     {"robot.plant_time_step": 0.002, "robot.torque_period": 0.002}),
    ("puma_eye_to_hand, discrete plant (shipped)", "puma_eye_to_hand", {}),
    ("puma_eye_to_hand, continuous plant, rk2 1 ms", "puma_eye_to_hand", {"robot.plant_time_step": 0.0}),
    ("puma_dynamic_vs, discrete plant (shipped)", "puma_dynamic_vs", {}),
    ("puma_dynamic_vs, continuous plant, rk2 1 ms", "puma_dynamic_vs", {"robot.plant_time_step": 0.0}),
]


def idle_python_system_cost(steps: int = 3000) -> float:
    """Seconds per RK2 step added by one idle Python LeafSystem when the diagram has continuous state."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
    from pydrake.systems.framework import DiagramBuilder, LeafSystem
    from pydrake.systems.primitives import ConstantVectorSource, Integrator

    def run(n):
        builder = DiagramBuilder()
        integrator = builder.AddSystem(Integrator(1))
        source = builder.AddSystem(ConstantVectorSource([1.0]))
        builder.Connect(source.get_output_port(), integrator.get_input_port())
        for _ in range(n):
            builder.AddSystem(LeafSystem())
        simulator = Simulator(builder.Build())
        ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta2", max_step_size=0.001), simulator)
        simulator.Initialize()
        start = time.perf_counter()
        simulator.AdvanceTo(steps * 0.001)
        return time.perf_counter() - start

    return (min(run(4) for _ in range(3)) - min(run(0) for _ in range(3))) / (4 * steps)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    pin_to_one_core()
    rows = []
    print(f"{'case':52s} {'wall s':>7s} {'x real time':>11s} {'ms/sim s':>9s} {'steps':>6s}")
    for label, name, overrides in CASES:
        s = scenario_with(load_scenario(name), **{"simulation.duration": args.duration,
                                                  "simulation.stop_tolerance": 0.0, **overrides})
        best, steps, _ = best_run(s, args.duration, args.repeat)
        rows.append(dict(case=label, wall_s=best, real_time_factor=args.duration / best,
                         ms_per_simulated_s=best / args.duration * 1e3, steps=steps))
        print(f"{label:52s} {best:7.3f} {args.duration / best:11.1f} {best / args.duration * 1e3:9.1f} {steps:6d}")
    idle = idle_python_system_cost()
    print(f"idle Python LeafSystem in a diagram with continuous state: {idle * 1e6:.1f} us per RK2 step")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"cases": rows, "idle_python_leaf_us_per_rk2_step": idle * 1e6}, f, indent=2)


if __name__ == "__main__":
    main()
