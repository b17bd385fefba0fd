"""Where an arm run's time goes: which Python callbacks run at which rate, and the C++ floor.

Run:  python benchmarks/bench_arm_callbacks.py [--scenario puma_eye_in_hand] [--repeat 3]

1. Counts the Python function calls (drake_vs, pydrake's Python layer, NumPy's) made inside
   ``Simulator.AdvanceTo`` per simulated second, with today's diagram and StopMonitor: a
   count near 1000 is a callback at the 1 kHz torque rate, near 30 one at the frame rate.
2. Times ``AdvanceTo`` (CPU time, best of ``--repeat``, interleaved) for: today's diagram with
   the monitor; the same without a monitor; and the C++ floor of the torque loop: the same
   discrete plant, Drake's InverseDynamics + MatrixGain PD + saturation and the two
   torque-rate loggers, with a constant desired state (no camera, law or IK at all).
"""

from __future__ import annotations

import argparse
import collections
import sys
import time

import numpy as np
from _timing import pin_to_one_core
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, Saturation

from drake_vs import load_scenario, scenario_with
from drake_vs.simulation import StopMonitor, build_loop, make_simulator


def count_python_calls(scenario, duration):
    loop = build_loop(scenario)
    simulator = make_simulator(loop)
    simulator.set_monitor(StopMonitor(loop, max_depth=1e9))
    simulator.Initialize()
    counts = collections.Counter()

    def profile(frame, event, arg):
        if event == "call":
            code = frame.f_code
            path = code.co_filename
            where = path.split("site-packages/")[-1] if "site-packages" in path else path.split("/")[-1]
            counts[f"{where}:{code.co_name}"] += 1

    sys.setprofile(profile)
    try:
        simulator.AdvanceTo(duration)
    finally:
        sys.setprofile(None)
    return {name: n / duration for name, n in counts.items()}, simulator.get_num_steps_taken() / duration


def cpp_floor(scenario, controller=True, loggers=True):
    """A diagram with only the torque loop (all Drake C++) of the scenario's arm (without the
    inverse dynamics and PD: a zero torque; without loggers: none)."""
    from drake_vs.arm_builder import add_joint_computed_torque, joint_limits_of, mount_of
    from drake_vs.arm_model import ArmModel, add_arm_with_frames
    from drake_vs import puma560
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph

    r = scenario.robot
    arm = ArmModel(mount_of(scenario), joint_limits_of(scenario))
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=r.plant_time_step)
    model, _, _ = add_arm_with_frames(plant, mount_of(scenario), joint_limits_of(scenario))
    q0 = np.radians(np.asarray(r.q_initial_deg, dtype=float))
    for name, q_i in zip(puma560.JOINT_NAMES, q0):
        plant.GetJointByName(name, model).set_default_angle(float(q_i))
    plant.Finalize()
    state = plant.get_state_output_port(model)
    n = arm.num_joints
    if controller:
        desired = builder.AddSystem(ConstantVectorSource(np.concatenate([q0 + 0.1, np.zeros(n)])))
        torque = add_joint_computed_torque(builder, arm, r.kp, r.kd, 0.0, state, desired.get_output_port())
        limits = r.torque_limit_scale * arm.torque_limits
        saturation = builder.AddSystem(Saturation(-limits, limits))
        builder.Connect(torque, saturation.get_input_port())
        builder.Connect(saturation.get_output_port(), plant.get_actuation_input_port(model))
    else:
        torque = builder.AddSystem(ConstantVectorSource(np.zeros(n))).get_output_port()
        builder.Connect(torque, plant.get_actuation_input_port(model))
    if loggers:
        LogVectorOutput(state, builder, r.torque_period)
        LogVectorOutput(torque, builder, r.torque_period)
    diagram = builder.Build()
    diagram.arm_model = arm  # InverseDynamics keeps a pointer to arm.plant: keep it alive
    return diagram


def time_advance(make_simulator_fn, duration):
    simulator = make_simulator_fn()
    simulator.Initialize()
    start = time.process_time()
    simulator.AdvanceTo(duration)
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenario", default="puma_eye_in_hand")
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    pin_to_one_core()
    scenario = scenario_with(load_scenario(args.scenario), **{"simulation.duration": args.duration,
                                                              "simulation.stop_tolerance": 0.0})
    rates, steps = count_python_calls(scenario, 1.0)
    print(f"{args.scenario}: {steps:.0f} simulator steps per simulated second; Python calls per simulated second:")
    for name, rate in sorted(rates.items(), key=lambda item: -item[1])[:25]:
        print(f"  {rate:8.0f}  {name}")

    from pydrake.systems.analysis import Simulator

    def today(monitor):
        def make():
            loop = build_loop(scenario)
            simulator = make_simulator(loop)
            if monitor:
                simulator.set_monitor(StopMonitor(loop, max_depth=1e9))
            return simulator
        return make

    floors = {label: cpp_floor(scenario, controller, loggers) for label, controller, loggers in (
        ("C++ floor: plant + ID/PD torque loop + 2 loggers", True, True),
        ("C++ floor: plant + ID/PD torque loop", True, False),
        ("C++ floor: the discrete plant alone (zero torque)", False, False))}
    variants = {"today (with StopMonitor)": today(True), "today without a monitor": today(False)}
    variants.update({label: (lambda d=d: Simulator(d)) for label, d in floors.items()})
    best = {label: float("inf") for label in variants}
    for _ in range(args.repeat):
        for label, make in variants.items():
            best[label] = min(best[label], time_advance(make, args.duration))
    print(f"CPU time of AdvanceTo({args.duration:g} s), best of {args.repeat}:")
    for label, t in best.items():
        print(f"  {label:52s} {t:7.3f} s  {args.duration / t:6.1f}x real time")


if __name__ == "__main__":
    main()
