"""Where an arm run's time goes: which Python callbacks run at which rate, and the floors.

Run:  python benchmarks/bench_arm_callbacks.py [--scenario puma_eye_in_hand] [--duration 5] [--repeat 3]

1. Counts the Python function calls (drake_vs and pydrake's Python layer) made inside
   ``Simulator.AdvanceTo`` per simulated second: a count near 1000 is a callback at the 1 kHz
   torque rate, near 30 one at the frame rate.
2. CPU time of ``AdvanceTo`` (best of ``--repeat``, interleaved) for: the shipped diagram; the
   same with the camera, law and IK at 1 Hz (``controller.period = 1``: what is left is the
   discrete plant and the all-C++ 1 kHz torque loop with its loggers); and the discrete plant
   alone, held by its gravity torque (``bench_arm_steps.py`` splits the step further).
"""

from __future__ import annotations

import argparse
import collections
import sys
import time

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_vs import load_scenario, puma560, scenario_with
from drake_vs.loops import build_loop
from drake_vs.simulation import make_simulator

from _timing import pin_to_one_core


def loop_simulator(scenario):
    loop = build_loop(scenario)
    simulator = make_simulator(loop)
    judge = loop.judge  # lift the camera-retreat bound: every run covers the duration
    judge.set_depth_limit(judge.GetMyMutableContextFromRoot(simulator.get_mutable_context()), 1e9)
    return simulator


def count_python_calls(scenario, duration):
    simulator = loop_simulator(scenario)
    simulator.Initialize()
    counts = collections.Counter()

    def profile(frame, event, arg):
        if event == "call":
            path = frame.f_code.co_filename
            if "drake_vs" in path or "pydrake" in path:
                where = path.split("site-packages/")[-1] if "site-packages" in path else path.split("/")[-1]
                counts[f"{where}:{frame.f_code.co_name}"] += 1

    sys.setprofile(profile)
    try:
        simulator.AdvanceTo(duration)
    finally:
        sys.setprofile(None)
    return {name: n / duration for name, n in counts.items()}, simulator.get_num_steps_taken() / duration


def plant_alone(scenario):
    """The scenario's robot model in a discrete plant at its time step, held by its gravity
    torque at the ready pose (it stays put).  Under zero torque (before) the arm fell onto its
    joint limits, whose SAP constraints made each step several times dearer than the loop's."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=scenario.robot.plant_time_step)
    puma560.add_puma560(plant)
    plant.Finalize()
    gravity = -plant.CalcGravityGeneralizedForces(plant.CreateDefaultContext())
    hold = builder.AddSystem(ConstantVectorSource(gravity))
    builder.Connect(hold.get_output_port(), plant.get_actuation_input_port())
    return Simulator(builder.Build())


def time_advance(make, duration):
    simulator = make()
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
    slow_frames = scenario_with(scenario, **{"controller.period": 1.0})
    variants = {"shipped diagram": lambda: loop_simulator(scenario),
                "camera, law and IK at 1 Hz (plant + C++ torque loop)": lambda: loop_simulator(slow_frames),
                "the discrete plant alone (held by its gravity torque)": lambda: plant_alone(scenario)}
    best = {label: float("inf") for label in variants}
    for _ in range(args.repeat):
        for label, make in variants.items():
            best[label] = min(best[label], time_advance(make, args.duration))
    print(f"CPU time of AdvanceTo({args.duration:g} s), best of {args.repeat}:")
    for label, t in best.items():
        print(f"  {label:56s} {t:7.3f} s  {args.duration / t:6.1f}x real time")


if __name__ == "__main__":
    main()
