"""Cost of the servo laws against IBVS, and of the pose estimator per estimate.

Run:  python benchmarks/bench_laws.py [--repeat 7] [--json out.json]

Three tables, each the best of ``--repeat`` interleaved rounds on one core (CPU time, so other
processes on a shared machine inflate the figures less than wall time would):

1. the law's numerics per sample (``drake_vs.features.servo_law`` on the tutorial4pts start,
   four points), in microseconds and as a ratio to the ibvs law;
2. one sample of the whole sampled free-camera loop (FreeCamera exact hold, PointCamera,
   RelativePose for the pose-based laws, ServoController; 0.04 s period) per law, against the
   same loop with ``IbvsController``;
3. the pose estimator per estimate, cold (linear start + Gauss-Newton) and warm-started from
   the previous frame's pose (the tracker case: the camera moved 1 mm and 0.5 deg), for the
   square (4 coplanar), the puma object (5 coplanar) and non-coplanar 4-, 5- and 6-point
   targets (exact pixels), and the 4-point one cold with 0.3 px of noise (where the P3P
   multi-start refines several starts instead of stopping at the first exact one);
4. one sample of the shipped loop as a scenario builds it (``build_loop`` of tutorial4pts with
   ``controller.law`` set, RunJudge and loggers included, the early stop disabled), per law and
   pose source (``estimated``: a PoseEstimator, cold start every sample), against law ibvs.
"""

from __future__ import annotations

import argparse
import json
import time
import timeit

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_vs.features import Goal, Measurement, ServoParameters, feature_set_for, servo_law
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.pose import PoseTarget, estimate_pose
from drake_vs.se3 import pose_vector_from_rigid_transform
from drake_vs.systems import FreeCamera, IbvsController, PointCamera
from drake_vs.systems.ibvs_controller import IbvsParameters
from drake_vs.systems.relative_pose import RelativePose
from drake_vs.systems.servo_controller import ServoController

from _timing import pin_to_one_core, unbounded_simulator

K = CameraIntrinsics(800.0, 800.0, 319.5, 239.5, 640, 480)
SQUARE = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])
PUMA_OBJECT = np.array([[0.012, 0.022, 0.0], [-0.012, 0.022, 0.0], [0.0, 0.0, 0.0],
                        [-0.012, -0.022, 0.0], [0.012, -0.022, 0.0]])
BOX = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.05], [-0.1, 0.1, 0.0],
                [0.0, 0.05, -0.08], [0.03, -0.04, 0.1]])
LAWS = {
    "ibvs": dict(law="ibvs"),
    "pbvs camera_in_desired": dict(law="pbvs"),
    "pbvs target_in_camera": dict(law="pbvs", pbvs_translation="target_in_camera"),
    "hybrid": dict(law="hybrid"),
    "partitioned": dict(law="partitioned"),
}


def _tutorial_poses():
    tu = np.radians([10.0, -10.0, 50.0])
    X_CO = RigidTransform(RotationMatrix(AngleAxis(np.linalg.norm(tu), tu / np.linalg.norm(tu))), [0.15, -0.1, 1.0])
    return X_CO, RigidTransform([0.0, 0.0, 0.75])


def _measure(X_CO, points):
    p_C = X_CO.multiply(points.T).T
    return (p_C[:, :2] / p_C[:, 2:]).reshape(-1), p_C[:, 2].copy(), pose_vector_from_rigid_transform(X_CO)


def _best(functions: dict, number: int, repeat: int) -> dict:
    """Best CPU time per call (s) of each function, the rounds interleaved."""
    best = {name: np.inf for name in functions}
    for _ in range(repeat):
        for name, f in functions.items():
            best[name] = min(best[name], timeit.timeit(f, number=number, timer=time.process_time) / number)
    return best


def law_numerics(repeat: int) -> dict:
    X_CO, X_DO = _tutorial_poses()
    s, Z, pose = _measure(X_CO, SQUARE)
    s_star, Z_star, pose_star = _measure(X_DO, SQUARE)
    m, g = Measurement(s, Z, None, pose), Goal(s_star, Z_star, pose_star)
    functions = {}
    for name, kwargs in LAWS.items():
        p = ServoParameters(gain=0.5, period=0.04, **kwargs)
        fixed = feature_set_for(p, m, g, SQUARE) if p.uses_pose else None  # built once, as ServoController does
        functions[name] = lambda p=p, fixed=fixed: servo_law(p, Measurement(s, Z, None, pose), g, SQUARE, fixed)
    return _best(functions, 2000, repeat)


def _loop(law_kwargs, X_CO, X_DO, ibvs_controller=False):
    builder = DiagramBuilder()
    camera = builder.AddSystem(FreeCamera(pose_vector_from_rigid_transform(X_CO.inverse()), hold_period=0.04))
    target = builder.AddSystem(ConstantVectorSource(np.array([1.0, 0, 0, 0, 0, 0, 0])))
    point_camera = builder.AddSystem(PointCamera(SQUARE, K))
    if ibvs_controller:
        controller = builder.AddSystem(IbvsController(4, IbvsParameters(gain=0.5, period=0.04)))
    else:
        controller = builder.AddSystem(ServoController(4, ServoParameters(gain=0.5, period=0.04, **law_kwargs),
                                                       target_points=SQUARE))
    s_star, Z_star, pose_star = _measure(X_DO, SQUARE)
    for name, value in (("desired_features", s_star), ("desired_depths", Z_star)):
        builder.Connect(builder.AddSystem(ConstantVectorSource(value)).get_output_port(), controller.GetInputPort(name))
    builder.Connect(camera.camera_pose_output, point_camera.camera_pose_input)
    builder.Connect(target.get_output_port(), point_camera.target_pose_input)
    builder.Connect(point_camera.features_output, controller.GetInputPort("features"))
    builder.Connect(point_camera.depths_output, controller.GetInputPort("depths"))
    if controller.HasInputPort("pose_CO"):
        relative = builder.AddSystem(RelativePose())
        builder.Connect(camera.camera_pose_output, relative.camera_pose_input)
        builder.Connect(target.get_output_port(), relative.target_pose_input)
        builder.Connect(relative.pose_output, controller.GetInputPort("pose_CO"))
        builder.Connect(builder.AddSystem(ConstantVectorSource(pose_star)).get_output_port(),
                        controller.GetInputPort("desired_pose_CO"))
    builder.Connect(controller.GetOutputPort("camera_twist"), camera.camera_twist_input)
    return builder.Build()


def loop_samples(repeat: int, duration: float = 4.0) -> dict:
    X_CO, X_DO = _tutorial_poses()
    diagrams = {"IbvsController": _loop({}, X_CO, X_DO, ibvs_controller=True)}
    diagrams.update({name: _loop(kwargs, X_CO, X_DO) for name, kwargs in LAWS.items()})
    samples = round(duration / 0.04) + 1
    best = {name: np.inf for name in diagrams}
    for _ in range(repeat):
        for name, diagram in diagrams.items():
            simulator = Simulator(diagram)
            simulator.Initialize()
            start = time.process_time()
            simulator.AdvanceTo(duration)
            best[name] = min(best[name], (time.process_time() - start) / samples)
    return best


def pose_estimates(repeat: int) -> dict:
    tu = np.radians([8.0, -6.0, 25.0])
    turn = RotationMatrix(AngleAxis(np.linalg.norm(tu), tu / np.linalg.norm(tu)))
    facing = RotationMatrix.MakeXRotation(np.pi)
    cases = {
        "square (4 coplanar)": (SQUARE, RigidTransform(turn, [0.05, -0.03, 0.8])),
        "puma object (5 coplanar)": (PUMA_OBJECT, RigidTransform(turn @ facing, [0.03, 0.02, 0.36])),
        "box4 (4 non-coplanar)": (BOX[[0, 1, 2, 4]], RigidTransform(turn, [0.05, -0.03, 0.7])),
        "box5 (5 non-coplanar)": (BOX[:5], RigidTransform(turn, [0.05, -0.03, 0.7])),
        "box6 (6 non-coplanar)": (BOX, RigidTransform(turn, [0.05, -0.03, 0.7])),
    }
    step = RigidTransform(RotationMatrix(AngleAxis(np.radians(0.5), [0.6, 0.8, 0.0])), [0.001, 0.0, 0.0])
    functions = {}
    for name, (points, X_CO) in cases.items():
        target = PoseTarget(points)
        uv = K.normalized_to_pixel(_measure(X_CO, points)[0].reshape(-1, 2))
        previous = pose_vector_from_rigid_transform(step @ X_CO)
        assert estimate_pose(uv, None, target, K).valid and estimate_pose(uv, None, target, K, previous).start == "warm"
        functions[name + ", cold"] = lambda uv=uv, target=target: estimate_pose(uv, None, target, K)
        functions[name + ", warm"] = lambda uv=uv, target=target, previous=previous: estimate_pose(
            uv, None, target, K, previous)
        if name.startswith("box4"):  # noisy pixels: the P3P multi-start refines several starts
            noisy = uv + np.random.default_rng(3).normal(scale=0.3, size=uv.shape)
            assert estimate_pose(noisy, None, target, K).start == "p3p"
            functions[name + ", 0.3 px noise, cold"] = lambda uv=noisy, target=target: estimate_pose(
                uv, None, target, K)
    s, Z, _ = _measure(cases["square (4 coplanar)"][1], SQUARE)
    m, g = Measurement(s, Z), Goal(s + 0.01, Z)
    functions["(ibvs law numerics, for scale)"] = lambda: servo_law(ServoParameters(), m, g)
    return _best(functions, 300, repeat)


SCENARIO_LAWS = {
    "ibvs": {},
    "pbvs, true pose": {"controller.law": "pbvs", "controller.pose_source": "true"},
    "pbvs, estimated": {"controller.law": "pbvs"},
    "pbvs target_in_camera, true": {"controller.law": "pbvs", "controller.pose_source": "true",
                                    "controller.pbvs_translation": "target_in_camera"},
    "hybrid, true pose": {"controller.law": "hybrid", "controller.pose_source": "true"},
    "hybrid, estimated": {"controller.law": "hybrid"},
    "partitioned": {"controller.law": "partitioned"},
}


def scenario_loops(repeat: int, duration: float = 20.0) -> dict:
    """Per sample (s) of tutorial4pts's loop with each law (best of ``repeat`` runs)."""
    from drake_vs.loops import build_loop
    from drake_vs.scenario import load_scenario, scenario_with

    base = scenario_with(load_scenario("tutorial4pts"), **{"simulation.stop_tolerance": 0.0})
    samples = round(duration / base.controller.period) + 1
    loops = {name: build_loop(scenario_with(base, **changes)) for name, changes in SCENARIO_LAWS.items()}
    best = {name: np.inf for name in SCENARIO_LAWS}
    for _ in range(repeat):
        for name, loop in loops.items():
            simulator = unbounded_simulator(loop)
            start = time.process_time()
            simulator.AdvanceTo(duration)
            best[name] = min(best[name], (time.process_time() - start) / samples)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--json", help="also write the figures (microseconds) to this file")
    parser.add_argument("--only", choices=["laws", "loops", "poses", "scenarios"], help="run one table only")
    args = parser.parse_args()
    pin_to_one_core()
    run = lambda table, f: f(args.repeat) if args.only in (None, table) else {}
    numerics, loops, poses = run("laws", law_numerics), run("loops", loop_samples), run("poses", pose_estimates)
    scenarios = run("scenarios", scenario_loops)
    if numerics:
        print("Law numerics per sample (servo_law, 4 points):")
        for name, t in numerics.items():
            print(f"  {name:26s} {1e6 * t:7.1f} us   {t / numerics['ibvs']:5.2f} x ibvs")
    if loops:
        print("Sampled free-camera loop, per 0.04 s sample (Simulator.AdvanceTo):")
        for name, t in loops.items():
            print(f"  {name:26s} {1e6 * t:7.1f} us   {t / loops['IbvsController']:5.2f} x IbvsController loop")
    if poses:
        print("Pose estimate (estimate_pose), and the ibvs law's numerics in the same run for scale:")
        for name, t in poses.items():
            print(f"  {name:48s} {1e6 * t:7.1f} us")
    if scenarios:
        print("tutorial4pts loop as built from the scenario (build_loop: judge and loggers), per 0.04 s sample:")
        for name, t in scenarios.items():
            print(f"  {name:30s} {1e6 * t:7.1f} us   {t / scenarios['ibvs']:5.2f} x ibvs")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"law_numerics_us": {k: 1e6 * v for k, v in numerics.items()},
                       "loop_sample_us": {k: 1e6 * v for k, v in loops.items()},
                       "pose_estimate_us": {k: 1e6 * v for k, v in poses.items()},
                       "scenario_loop_sample_us": {k: 1e6 * v for k, v in scenarios.items()}}, f, indent=2)


if __name__ == "__main__":
    main()
