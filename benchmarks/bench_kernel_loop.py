"""The kinematic loop (tutorial4pts) with the compiled kernels: cost per controller sample.

Run:  python benchmarks/bench_kernel_loop.py [--repeat 5] [--profile]

Variants, each the same diagram built by drake_vs.builder (see kernel_prototype.py):

* ``python + monitor``: today's systems and the Simulator monitor (StopMonitor) after each step;
* ``python + judge``: the monitor replaced by a Judge system (periodic publish at the
  controller's rate, ReachedTermination);
* ``kernels + monitor`` / ``kernels + judge``: PointCamera, IbvsController and FreeCamera
  calling drake_vs.kernels (patched on the classes);
* ``kernels, no stop check``: the floor of the three systems and four loggers.

Times ``Simulator.AdvanceTo(30 s)`` only (751 samples), early stopping disabled, in CPU time
of this process (best of ``--repeat``), on one core.  Then checks that a kernels + judge run
of the shipped scenario stops at the same sample with the same verdict as today's
``simulate``, and reports how far its log is from the Python run's.  ``--profile`` prints a
cProfile breakdown of the kernels + judge run by callback.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numpy as np
from _timing import pin_to_one_core
from kernel_prototype import build_judged_loop, judge_in_controller, patch_systems, unpatch_systems

from drake_vs import load_scenario, scenario_with
from drake_vs.simulation import StopMonitor, build_loop, make_simulator, simulate


def run_once(scenario, judged, monitor: bool, duration: float, profile=None):
    """CPU seconds of AdvanceTo(duration), and the simulator.  ``judged``: False, True (a Judge
    system) or "controller" (the verdict in the controller's update)."""
    if judged is True:
        loop, _ = build_judged_loop(scenario, tolerance=1e-300, max_depth=1e9)
    else:
        loop = build_loop(scenario)
    simulator = make_simulator(loop)
    if judged == "controller":
        judge_in_controller(loop, simulator, tolerance=1e-300, max_depth=1e9)
    if monitor:
        simulator.set_monitor(StopMonitor(loop, max_depth=1e9))
    simulator.Initialize()
    if profile is not None:
        profile.enable()
    start = time.process_time()
    simulator.AdvanceTo(duration)
    elapsed = time.process_time() - start
    if profile is not None:
        profile.disable()
    return elapsed, simulator


VARIANTS = [
    # label, kernels, judge, monitor
    ("python + monitor (today)", False, False, True),
    ("python + judge", False, True, False),
    ("kernels + monitor", True, False, True),
    ("kernels + judge", True, True, False),
    ("kernels + verdict in the controller's update", True, "controller", False),
    ("kernels, no stop check", True, False, False),
]


def time_variants(scenario, duration, repeat):
    samples = round(duration / scenario.controller.period) + 1
    best = {label: float("inf") for label, *_ in VARIANTS}
    for _ in range(repeat):  # interleaved rounds: the machine's load hits every variant alike
        for label, use_kernels, judged, monitor in VARIANTS:
            (patch_systems if use_kernels else unpatch_systems)()
            elapsed, _ = run_once(scenario, judged, monitor, duration)
            best[label] = min(best[label], elapsed)
    unpatch_systems()
    return {label: t / samples for label, t in best.items()}, samples


def check_agreement(name):
    """Stop time, verdict and log distance of kernels + judge against today's simulate()."""
    scenario = load_scenario(name)
    unpatch_systems()
    reference = simulate(scenario)
    loop0 = build_loop(scenario)
    Z0 = loop0.point_camera.depths_output.Eval(loop0.point_camera.GetMyContextFromRoot(
        loop0.diagram.CreateDefaultContext()))
    max_depth = scenario.simulation.max_depth_ratio * max(float(np.max(Z0)), float(np.max(loop0.desired_depths)))
    patch_systems()
    loop, judge = build_judged_loop(scenario, scenario.simulation.stop_tolerance, max_depth,
                                    scenario.simulation.on_feature_loss == "stop")
    simulator = make_simulator(loop)
    simulator.Initialize()
    simulator.AdvanceTo(scenario.simulation.duration)
    context = simulator.get_context()
    unpatch_systems()
    features = loop.features_log.FindLog(context).data().T
    # The verdict in the controller's update, same scenario.
    patch_systems()
    loop2 = build_loop(scenario)
    simulator2 = make_simulator(loop2)
    judge_in_controller(loop2, simulator2, scenario.simulation.stop_tolerance, max_depth,
                        scenario.simulation.on_feature_loss == "stop")
    simulator2.Initialize()
    simulator2.AdvanceTo(scenario.simulation.duration)
    unpatch_systems()
    features2 = loop2.features_log.FindLog(simulator2.get_context()).data().T
    pose = loop.camera_pose_log.FindLog(context).data().T
    ref = reference.log
    same_rows = features.shape[0] == ref.features.shape[0]
    return dict(
        reference_verdict=reference.summary.verdict, reference_time=reference.summary.final_time,
        judge_verdict=judge.verdict, judge_time=judge.time, same_rows=same_rows,
        controller_verdict=loop2.controller.__dict__.get("verdict"),
        controller_time=loop2.controller.__dict__.get("verdict_time"),
        controller_same_log=features2.shape == ref.features.shape and float(np.max(np.abs(features2 - ref.features))) < 1e-12,
        max_feature_difference=float(np.max(np.abs(features - ref.features))) if same_rows else float("nan"),
        max_pose_difference=float(np.max(np.abs(pose - ref.pose_WC))) if same_rows else float("nan"))


def profile_breakdown(scenario, duration):
    patch_systems()
    profile = cProfile.Profile()
    elapsed, _ = run_once(scenario, judged=True, monitor=False, duration=duration, profile=profile)
    unpatch_systems()
    print(f"\ncProfile of kernels + judge ({elapsed:.3f} s CPU with the profiler on); top entries by own time:")
    pstats.Stats(profile).sort_stats("tottime").print_stats(18)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--scenario", default="tutorial4pts")
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--spin", type=int, default=0,
                        help="only run kernels + judge this many times (for a sampling profiler)")
    parser.add_argument("--spin-variant", default="kernels + judge", choices=[v[0] for v in VARIANTS])
    args = parser.parse_args()
    pin_to_one_core()
    scenario = scenario_with(load_scenario(args.scenario), **{"simulation.duration": args.duration,
                                                              "simulation.stop_tolerance": 0.0})
    if args.spin:
        _, use_kernels, judged, monitor = next(v for v in VARIANTS if v[0] == args.spin_variant)
        (patch_systems if use_kernels else unpatch_systems)()
        total = sum(run_once(scenario, judged, monitor, args.duration)[0] for _ in range(args.spin))
        print(f"{args.spin_variant}: {total / args.spin:.4f} s CPU per run")
        return
    per_sample, samples = time_variants(scenario, args.duration, args.repeat)
    print(f"{args.scenario}, {samples} samples, CPU time per sample (best of {args.repeat}):")
    for label, t in per_sample.items():
        print(f"  {label:34s} {t * 1e6:8.1f} us")
    a = check_agreement(args.scenario)
    print(f"stop: today {a['reference_verdict']} at t = {a['reference_time']:.3f} s; kernels + judge "
          f"{a['judge_verdict']} at t = {a['judge_time']:.3f} s; same log rows: {a['same_rows']}; "
          f"max |features - today's| = {a['max_feature_difference']:.2e}, "
          f"max |camera pose - today's| = {a['max_pose_difference']:.2e}")
    print(f"stop with the verdict in the controller's update: {a['controller_verdict']} at t = "
          f"{a['controller_time']:.3f} s; log within 1e-12 of today's: {a['controller_same_log']}")
    if args.profile:
        profile_breakdown(scenario, args.duration)


if __name__ == "__main__":
    main()
