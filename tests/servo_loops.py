"""Test helpers: closed servo loops on a free camera, built two ways.

* :func:`sampled_loop`: the law's pure function and the camera moved by SciPy's matrix
  exponential of the held twist (an exact zero-order hold written independently of Drake);
* :func:`drake_loop`: a Drake diagram FreeCamera (exact hold) + PointCamera + RelativePose or
  PoseEstimator + ServoController, simulated by Drake's Simulator.

The target frame O is the world frame, so ``X_CO = X_WC^-1``.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput
from servo_geometry import goal_of, measure, moved, pose_vector

from drake_vs.features import servo_law
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.systems import FreeCamera, PointCamera
from drake_vs.systems.pose_estimator import PoseEstimator
from drake_vs.systems.relative_pose import RelativePose
from drake_vs.systems.servo_controller import ServoController

K = CameraIntrinsics(800.0, 800.0, 319.5, 239.5, 640, 480)


def camera_centre(T_CO):
    """p_WC = p_OC with O = W."""
    return -T_CO[:3, :3].T @ T_CO[:3, 3]


def sampled_loop(parameters, T_CO, T_DO, points, steps, feature_set):
    """Run the sampled law for ``steps`` periods; returns (poses (steps+1) of X_CO, errors e_k
    of ``feature_set``, twists)."""
    goal = goal_of(T_DO, points)
    poses, errors, twists = [T_CO], [], []
    for _ in range(steps + 1):
        m = measure(poses[-1], points)
        errors.append(feature_set.error(feature_set.value(m, goal), feature_set.desired(goal)))
        twist, _, reason = servo_law(parameters, m, goal, points)
        assert reason is None, reason
        twists.append(twist)
        poses.append(moved(poses[-1], twist, parameters.period))
    return poses[:-1], np.array(errors), np.array(twists)


@dataclass
class DrakeRun:
    times: np.ndarray
    camera_poses: np.ndarray  # (K, 7) X_WC
    depths: np.ndarray  # (K, N)
    features: np.ndarray  # (K, 2N)
    desired_features: np.ndarray
    controller: object
    context: object


def build_drake_loop(parameters, T_CO, T_DO, points, pose_source="true", log_period=None):
    """``(diagram, free_camera, controller, loggers, goal)`` of the loop (see the module
    docstring); a continuous law (period 0) gets a continuous FreeCamera."""
    period = parameters.period
    builder = DiagramBuilder()
    camera = builder.AddNamedSystem("free_camera", FreeCamera(pose_vector(np.linalg.inv(T_CO)),
                                                              hold_period=period if period > 0 else None))
    target = builder.AddNamedSystem("target_pose", ConstantVectorSource(np.array([1.0, 0, 0, 0, 0, 0, 0])))
    point_camera = builder.AddNamedSystem("point_camera", PointCamera(points, K))
    controller = builder.AddNamedSystem("servo", ServoController(len(points), parameters, target_points=points))
    goal = goal_of(T_DO, points)
    for name, value in (("desired_features", goal.features), ("desired_depths", goal.depths)):
        source = builder.AddSystem(ConstantVectorSource(value))
        builder.Connect(source.get_output_port(), controller.GetInputPort(name))
    builder.Connect(camera.camera_pose_output, point_camera.camera_pose_input)
    builder.Connect(target.get_output_port(), point_camera.target_pose_input)
    builder.Connect(point_camera.features_output, controller.features_input)
    builder.Connect(point_camera.depths_output, controller.depths_input)
    if parameters.uses_pose:
        desired_pose = builder.AddSystem(ConstantVectorSource(goal.pose_CO))
        builder.Connect(desired_pose.get_output_port(), controller.desired_pose_input)
        if pose_source == "true":
            relative = builder.AddNamedSystem("relative_pose", RelativePose())
            builder.Connect(camera.camera_pose_output, relative.camera_pose_input)
            builder.Connect(target.get_output_port(), relative.target_pose_input)
            builder.Connect(relative.pose_output, controller.pose_input)
        else:
            estimator = builder.AddNamedSystem("pose_estimator", PoseEstimator(points, K))
            builder.Connect(point_camera.pixels_output, estimator.pixels_input)
            builder.Connect(point_camera.visible_output, estimator.valid_input)
            builder.Connect(estimator.pose_output, controller.pose_input)
            builder.Connect(estimator.pose_valid_output, controller.pose_valid_input)
    builder.Connect(controller.camera_twist_output, camera.camera_twist_input)
    logs = {name: LogVectorOutput(port, builder, log_period or period) for name, port in (
        ("pose", camera.camera_pose_output), ("depths", point_camera.depths_output),
        ("features", point_camera.features_output))}
    return builder.Build(), camera, controller, logs, goal


def drake_loop(parameters, T_CO, T_DO, points, duration, pose_source="true") -> DrakeRun:
    """Simulate the sampled law on a free camera with Drake (see the module docstring)."""
    diagram, _, controller, logs, goal = build_drake_loop(parameters, T_CO, T_DO, points, pose_source)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    data = {name: log.FindLog(context).data().T for name, log in logs.items()}
    return DrakeRun(logs["pose"].FindLog(context).sample_times(), data["pose"], data["depths"], data["features"],
                    goal.features, controller, controller.GetMyContextFromRoot(context))
