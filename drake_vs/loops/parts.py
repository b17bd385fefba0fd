"""Builder parts shared by every loop: each adds one part to a DiagramBuilder and returns the
ports it exposes (the goal, the ideal camera, the law, the judge, the loggers)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, VectorLogSink

from drake_vs.control_law import IbvsParameters
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.loops.protocol import ControllerPorts, Goal, Measurement
from drake_vs.projection import project_points, transform_points
from drake_vs.scenario import Geometry, Scenario
from drake_vs.systems import IbvsController, PointCamera
from drake_vs.systems.run_judge import ArmRules, JudgeRules, JudgeTiming, RunJudge


def desired_measurement(geometry: Geometry, p_OP: np.ndarray, intrinsics: CameraIntrinsics | None = None,
                        believed: CameraIntrinsics | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Desired features s* (2N, normalized, interleaved) and depths Z* (N, m).

    With ``believed`` intrinsics (a calibration error), s* is what the controller computes
    from the desired image: the true pixels (``intrinsics``) through the believed ones."""
    X_CO = geometry.X_CO_desired
    xy, Z = project_points(transform_points(X_CO.rotation().matrix(), X_CO.translation(), p_OP),
                           where="target point (desired pose)")
    if believed is not None and believed is not intrinsics:
        xy = believed.pixel_to_normalized(intrinsics.normalized_to_pixel(xy))
    return xy.reshape(-1), Z


def add_goal(builder: DiagramBuilder, features: np.ndarray, depths: np.ndarray) -> Goal:
    """Constant sources of s* and Z*."""
    features_source = builder.AddNamedSystem("desired_features", ConstantVectorSource(features))
    depths_source = builder.AddNamedSystem("desired_depths", ConstantVectorSource(depths))
    return Goal(features, depths, features_source.get_output_port(), depths_source.get_output_port())


def add_point_camera(builder: DiagramBuilder, scenario: Scenario, p_OP: np.ndarray, intrinsics: CameraIntrinsics,
                     believed: CameraIntrinsics, camera_pose: OutputPort, target_pose: OutputPort,
                     compiled: bool = True) -> PointCamera:
    """The ideal pinhole camera of the scenario, fed by the camera and target poses in W.
    ``compiled``: project with the compiled kernel (pass False when an error-controlled
    integrator sees the features, see PointCamera)."""
    camera = builder.AddNamedSystem("point_camera", PointCamera(
        p_OP, intrinsics, image_margin=scenario.simulation.image_margin,
        believed_intrinsics=None if believed is intrinsics else believed, compiled=compiled))
    builder.Connect(camera_pose, camera.camera_pose_input)
    builder.Connect(target_pose, camera.target_pose_input)
    return camera


def ideal_measurement(camera: PointCamera) -> Measurement:
    return Measurement(camera.features_output, camera.depths_output, camera.visible_output)


def add_ibvs_controller(builder: DiagramBuilder, parameters: IbvsParameters, measurement: Measurement, goal: Goal,
                        use_validity: bool) -> ControllerPorts:
    """The IBVS law on the measurement; ``use_validity`` drops lost features (>= 3 needed)."""
    n = goal.depths.shape[0]
    controller = builder.AddNamedSystem("ibvs_controller", IbvsController(n, parameters))
    builder.Connect(measurement.features, controller.features_input)
    builder.Connect(measurement.depths, controller.depths_input)
    builder.Connect(goal.features_port, controller.desired_features_input)
    builder.Connect(goal.depths_port, controller.desired_depths_input)
    if use_validity:
        builder.Connect(measurement.valid, controller.feature_valid_input)
    return ControllerPorts(controller, controller.camera_twist_output, controller.interaction_condition_output)


def add_judge(builder: DiagramBuilder, scenario: Scenario, measurement: Measurement, goal: Goal,
              controller: ControllerPorts, timing: JudgeTiming, min_depth: float, arm: ArmRules | None = None,
              num_joints: int = 0) -> RunJudge:
    """The RunJudge on the measurement, the goal and the law's outputs (arm inputs are the
    caller's to connect)."""
    sim = scenario.simulation
    rules = JudgeRules(tolerance=sim.stop_tolerance, stop_on_loss=sim.on_feature_loss == "stop",
                       gain=scenario.controller.gain, local_minimum=isinstance(controller.system, IbvsController),
                       min_depth=min_depth)
    judge = builder.AddNamedSystem("run_judge", RunJudge(
        goal.depths.shape[0], rules, timing, arm=arm, num_joints=num_joints,
        with_detections=measurement.detections is not None))
    builder.Connect(measurement.features, judge.features_input)
    builder.Connect(measurement.depths, judge.depths_input)
    builder.Connect(measurement.valid, judge.valid_input)
    builder.Connect(goal.features_port, judge.desired_features_input)
    builder.Connect(controller.camera_twist, judge.camera_twist_input)
    builder.Connect(controller.interaction_condition, judge.interaction_condition_input)
    if measurement.detections is not None:
        builder.Connect(measurement.detections, judge.detections_input)
    return judge


def add_loggers(builder: DiagramBuilder, ports: dict[str, OutputPort], period: float,
                suffix: str = "_log") -> dict[str, VectorLogSink]:
    """One VectorLogSink per port, named ``<name><suffix>``, publishing every ``period`` s
    (0: every step)."""
    loggers = {}
    for name, port in ports.items():
        logger = LogVectorOutput(port, builder, publish_period=period)
        logger.set_name(name + suffix)
        loggers[name] = logger
    return loggers
