"""Where an arm run's 1 kHz simulator step goes: CPU time per step of reduced diagrams.

Run:  python benchmarks/bench_arm_steps.py [--scenario puma_eye_in_hand] [--duration 3] [--repeat 5]

Each row adds one part to the one above it (all built with the loop's own builder functions, so
the rows follow the code), interleaved, best of ``--repeat``, on one core:

1. the Simulator's floor: one 1 kHz DiscreteTimeIntegrator and a constant;
2. the discrete plant alone (sampled output ports, SAP, no SceneGraph; with the loop's
   arm_frame_poses, idle) under its gravity torque at q0 (it stays put: no joint-limit constraint
   enters SAP);
3. the same plant with unsampled output ports: what sampling costs (the plant's step as a discrete
   instead of an unrestricted update, no reaction forces, no witness redetermination).  NOT the
   shipped configuration: the loop's IK sees the plant's new state at a frame that falls on a
   plant step only with sampled ports, so this one moves the trajectories;
4. the plant with a SceneGraph (what a rendered or drawn arm has);
5. + the joint computed torque holding q0 (PD MatrixGain, InverseDynamics on the control plant,
   Saturation);
6. + the commanded-position integral of a (zero) joint-rate command, wired as the loop;
7. + the torque-rate logger (state and torque command every step);
8. the scenario's loop with the camera, law and IK at 1 Hz (``controller.period: 1``): the
   frame-rate systems idle at every step;
9. the scenario's loop as shipped.

Differences between rows are the parts' costs; the last two rows' difference is the frame-rate
(Python) work.  Figures vary by up to 2x on a loaded machine: compare rows of one run.  Time is
not the only measure: ``--only ROW --repeat 1`` runs one row, e.g. under
``valgrind --tool=callgrind --toggle-collect='*Simulator<double>::AdvanceTo*'`` for its
instruction count (deterministic, whatever the load).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, DiscreteTimeIntegrator

from drake_vs import load_scenario, scenario_with
from drake_vs.arm_model import ArmModel
from drake_vs.loops import build_loop
from drake_vs.loops.arm_parts import (
    add_arm_plant,
    add_joint_computed_torque,
    add_torque_saturation,
    commanded_position_system,
)
from drake_vs.loops.parts import add_shared_logger

from _timing import pin_to_one_core, unbounded_simulator

KEEP = []  # the control plants the diagrams point to


def simulator_floor(scenario):
    builder = DiagramBuilder()
    integrator = builder.AddSystem(DiscreteTimeIntegrator(1, scenario.robot.torque_period))
    one = builder.AddSystem(ConstantVectorSource([1.0]))
    builder.Connect(one.get_output_port(), integrator.get_input_port())
    return Simulator(builder.Build())


def gravity_torque(arm: ArmModel, q0) -> np.ndarray:
    context = arm.context_at(q0)
    return -arm.plant.CalcGravityGeneralizedForces(context)


def reduced_loop(scenario, parts: set[str]):
    """The plant and the 1 kHz parts named in ``parts``: 'scene_graph', 'unsampled', 'torque',
    'integral', 'log'."""
    robot = scenario.robot
    arm = ArmModel(robot.camera_mount(scenario.where("robot")), robot.joint_limits())
    KEEP.append(arm)
    q0 = robot.q_initial()
    builder = DiagramBuilder()
    if "unsampled" in parts:  # the same plant, its output ports unsampled
        real_finalize = MultibodyPlant.Finalize

        def finalize(plant, *args):
            plant.SetUseSampledOutputPorts(False)
            return real_finalize(plant, *args)

        MultibodyPlant.Finalize = finalize
        try:
            arm_plant = add_arm_plant(builder, robot, arm, q0, None, scene_graph="scene_graph" in parts)
        finally:
            MultibodyPlant.Finalize = real_finalize
    else:
        arm_plant = add_arm_plant(builder, robot, arm, q0, None, scene_graph="scene_graph" in parts)
    n = arm.num_joints
    if "torque" not in parts:
        hold = builder.AddSystem(ConstantVectorSource(gravity_torque(arm, q0)))
        builder.Connect(hold.get_output_port(), arm_plant.plant.get_actuation_input_port(arm_plant.model_instance))
        return Simulator(builder.Build())
    rate = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
    if "integral" in parts:
        commanded = builder.AddSystem(commanded_position_system(q0, robot.torque_period))
        builder.Connect(rate.get_output_port(), commanded.get_input_port())
        desired_position = commanded.get_output_port()
    else:
        desired_position = builder.AddSystem(ConstantVectorSource(q0)).get_output_port()
    command = add_joint_computed_torque(builder, arm, robot.kp, robot.kd, 0.0, arm_plant.state, desired_position,
                                        rate.get_output_port())
    applied, _ = add_torque_saturation(builder, robot, arm_plant, command, robot.torque_limit_scale * arm.torque_limits,
                                       needs_hold=False)
    if "log" in parts:
        add_shared_logger(builder, {"state": arm_plant.state, "torque_command": applied}, robot.torque_period,
                          "torque_rate")
    return Simulator(builder.Build())


def loop_simulator(scenario):
    loop = build_loop(scenario)
    KEEP.append(loop)
    return unbounded_simulator(loop)


def cpu_per_step(make, duration: float) -> tuple[float, int]:
    simulator = make()
    simulator.Initialize()
    start = time.process_time()
    simulator.AdvanceTo(duration)
    steps = simulator.get_num_steps_taken()
    return (time.process_time() - start) / steps, steps


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="puma_eye_in_hand")
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--only", type=int, nargs="*", help="run only these rows (numbers)")
    args = parser.parse_args()
    pin_to_one_core()
    s = scenario_with(load_scenario(args.scenario), **{"simulation.duration": args.duration,
                                                       "simulation.stop_tolerance": 0.0})
    if s.robot is None or not s.robot.discrete_plant:
        raise SystemExit(f"{args.scenario}: needs an arm with a discrete plant")
    slow_frames = scenario_with(s, **{"controller.period": 1.0})
    rows = {
        "1 Simulator floor (one 1 kHz DiscreteTimeIntegrator)": lambda: simulator_floor(s),
        "2 discrete plant alone (sampled ports, no SceneGraph)": lambda: reduced_loop(s, set()),
        "3   the same, unsampled ports (moves trajectories)": lambda: reduced_loop(s, {"unsampled"}),
        "4   the same, with a SceneGraph": lambda: reduced_loop(s, {"scene_graph"}),
        "5 2 + PD, InverseDynamics, Saturation": lambda: reduced_loop(s, {"torque"}),
        "6 5 + commanded-position integral": lambda: reduced_loop(s, {"torque", "integral"}),
        "7 6 + torque-rate logger": lambda: reduced_loop(s, {"torque", "integral", "log"}),
        "8 the loop, camera/law/IK at 1 Hz": lambda: loop_simulator(slow_frames),
        "9 the loop as shipped": lambda: loop_simulator(s),
    }
    if args.only:
        rows = {label: make for label, make in rows.items() if int(label.split()[0]) in args.only}
    best = {label: float("inf") for label in rows}
    steps = {}
    for _ in range(args.repeat):
        for label, make in rows.items():
            t, steps[label] = cpu_per_step(make, args.duration)
            best[label] = min(best[label], t)
            KEEP.clear()
    with open("/proc/loadavg") as f:
        load = f.read().split()[0]
    print(f"{args.scenario}: CPU time per simulator step, best of {args.repeat}, {args.duration:g} s each "
          f"(load {load}):")
    for label, t in best.items():
        print(f"  {label:56s} {t * 1e6:6.1f} us  {args.duration / (t * steps[label]):6.1f}x real time  "
              f"({steps[label]} steps)")


if __name__ == "__main__":
    main()
