"""Builder parts shared by every loop: each adds one part to a DiagramBuilder and returns the
ports it exposes (the goal, the ideal camera, the law, the judge, the loggers)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, LogVectorOutput, Multiplexer, VectorLogSink

from drake_vs.control_law import IbvsParameters
from drake_vs.features import Law, ServoParameters
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.loops.protocol import ControllerPorts, Goal, LoggedSignal, Measurement, PosePorts
from drake_vs.projection import project_points, transform_points
from drake_vs.scenario import Geometry, Scenario, ScenarioError
from drake_vs.se3 import pose_vector_from_rigid_transform
from drake_vs.systems import IbvsController, PointCamera
from drake_vs.systems.relative_pose import RelativePose
from drake_vs.systems.run_judge import ArmRules, JudgeRules, JudgeTiming, RunJudge
from drake_vs.systems.servo_controller import ServoController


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


def ideal_measurement(camera: PointCamera, builder: DiagramBuilder | None = None) -> Measurement:
    """The point camera's features, depths and visible flags; with ``builder``, split from its
    ``measurement`` output by a C++ Demultiplexer (``point_camera_split``: one Python callback
    a sample for the three instead of four)."""
    if builder is None:
        return Measurement(camera.features_output, camera.depths_output, camera.visible_output,
                           pixels=camera.pixels_output)
    n = camera.num_points
    split = builder.AddNamedSystem("point_camera_split", Demultiplexer([2 * n, n, n]))
    builder.Connect(camera.measurement_output, split.get_input_port())
    return Measurement(split.get_output_port(0), split.get_output_port(1), split.get_output_port(2),
                       pixels=camera.pixels_output)


def desired_pose_vector(scenario: Scenario, geometry: Geometry, p_OP: np.ndarray, intrinsics: CameraIntrinsics,
                        believed: CameraIntrinsics) -> np.ndarray:
    """X_C*O (pose vector) as a pose-based law gets it: with ``pose_source: true`` the desired
    pose itself; else estimated from the desired image's pixels (the true camera's) with the
    believed intrinsics, as a real robot would, so a calibration error enters X_C*O as it
    enters X_CO.  An estimate that fails is an error naming ``poses.X_CO_desired``."""
    X_CO = geometry.X_CO_desired
    if scenario.controller.true_pose:
        return pose_vector_from_rigid_transform(X_CO)
    xy, _ = project_points(transform_points(X_CO.rotation().matrix(), X_CO.translation(), p_OP),
                           where="target point (desired pose)")
    pixels = intrinsics.normalized_to_pixel(xy).reshape(-1)
    from drake_vs.pose import PoseTarget, estimate_pose  # an estimated pose only (start-up)

    estimate = estimate_pose(pixels, None, PoseTarget(p_OP), believed)
    if not estimate.valid:
        scenario.where("poses.X_CO_desired").fail(
            f"the desired pose cannot be estimated from the desired image ({estimate.reason}); a pose-based "
            "law with controller.pose_source: estimated needs it")
    return estimate.pose_CO


def add_pose_source(builder: DiagramBuilder, scenario: Scenario, measurement: Measurement, p_OP: np.ndarray,
                    believed: CameraIntrinsics, desired_pose_CO: np.ndarray, camera_pose: OutputPort,
                    target_pose: OutputPort) -> PosePorts:
    """The pose a pose-based law uses: a PoseEstimator on the measured pixels and validity with
    the believed intrinsics (``pose_source: estimated``, direct feedthrough: the estimate of
    the pixels the law acts on), or the true ``X_CO`` from the camera and target poses in W."""
    if scenario.controller.true_pose:
        relative = builder.AddNamedSystem("relative_pose", RelativePose())
        builder.Connect(camera_pose, relative.camera_pose_input)
        builder.Connect(target_pose, relative.target_pose_input)
        return PosePorts(relative, relative.pose_output, desired_pose_CO)
    from drake_vs.systems.pose_estimator import PoseEstimator  # an estimated pose only (start-up)

    estimator = builder.AddNamedSystem("pose_estimator", PoseEstimator(p_OP, believed))
    builder.Connect(measurement.pixels, estimator.pixels_input)
    builder.Connect(measurement.valid, estimator.valid_input)
    return PosePorts(estimator, estimator.pose_output, desired_pose_CO, estimator.pose_valid_output,
                     estimator.reprojection_rms_output, estimator.estimate_reason_output)


def add_servo_controller(builder: DiagramBuilder, parameters: ServoParameters, measurement: Measurement, goal: Goal,
                         use_validity: bool, p_OP: np.ndarray, pose: PosePorts | None,
                         tracking: bool = False) -> ControllerPorts:
    """The scenario's law on the measurement: ``IbvsController`` for ibvs (exactly the loop
    of before), else a ``ServoController`` (pbvs and hybrid also fed the ``pose``).
    ``tracking``: the tracking law (ibvs only), whose feed-forward and gain ports the caller
    connects."""
    if parameters.law is Law.IBVS:
        return add_ibvs_controller(builder, _ibvs_parameters_of(parameters), measurement, goal, use_validity,
                                   tracking=tracking)
    if tracking:
        raise ScenarioError(f"tracking a plan needs controller.law: ibvs (the tracking law is IBVS with "
                            f"feed-forward), got '{parameters.law.value}'")
    n = goal.depths.shape[0]
    controller = builder.AddNamedSystem("servo_controller", ServoController(n, parameters, target_points=p_OP))
    _connect_point_inputs(builder, controller, measurement, goal, use_validity)
    if parameters.uses_pose:
        builder.Connect(pose.pose_CO, controller.pose_input)
        if pose.valid is not None:
            builder.Connect(pose.valid, controller.pose_valid_input)
        desired = builder.AddNamedSystem("desired_pose_CO", ConstantVectorSource(pose.desired_pose_CO))
        builder.Connect(desired.get_output_port(), controller.desired_pose_input)
    return ControllerPorts(controller, controller.camera_twist_output, controller.interaction_condition_output,
                           law_error=controller.feature_error_output, pose=pose if parameters.uses_pose else None)


def _ibvs_parameters_of(p: ServoParameters) -> IbvsParameters:
    return IbvsParameters(gain=p.gain, depth_mode=p.depth_mode, pseudo_inverse=p.pseudo_inverse, damping=p.damping,
                          max_linear_speed=p.max_linear_speed, max_angular_speed=p.max_angular_speed,
                          period=p.period, constant_depth=p.constant_depth)


def add_law(builder: DiagramBuilder, scenario: Scenario, parameters: ServoParameters, measurement: Measurement,
            goal: Goal, use_validity: bool, p_OP: np.ndarray, geometry: Geometry, intrinsics: CameraIntrinsics,
            believed: CameraIntrinsics, camera_pose: OutputPort, target_pose: OutputPort,
            tracking: bool = False) -> ControllerPorts:
    """The law of ``controller.law`` with, for pbvs and hybrid, its pose source and desired pose
    (``tracking``: see :func:`add_servo_controller`)."""
    pose = None
    if parameters.uses_pose:
        desired = desired_pose_vector(scenario, geometry, p_OP, intrinsics, believed)
        pose = add_pose_source(builder, scenario, measurement, p_OP, believed, desired, camera_pose, target_pose)
    return add_servo_controller(builder, parameters, measurement, goal, use_validity, p_OP, pose, tracking)


def add_ibvs_controller(builder: DiagramBuilder, parameters: IbvsParameters, measurement: Measurement, goal: Goal,
                        use_validity: bool, tracking: bool = False) -> ControllerPorts:
    """The IBVS law on the measurement; ``use_validity`` drops lost features (>= 3 needed);
    ``tracking``: the tracking law, whose feed-forward and gain ports the caller connects."""
    n = goal.depths.shape[0]
    controller = builder.AddNamedSystem("ibvs_controller", IbvsController(n, parameters, tracking=tracking))
    _connect_point_inputs(builder, controller, measurement, goal, use_validity)
    return ControllerPorts(controller, controller.camera_twist_output, controller.interaction_condition_output)


def _connect_point_inputs(builder: DiagramBuilder, controller, measurement: Measurement, goal: Goal,
                          use_validity: bool) -> None:
    """The inputs every law has (IbvsController and ServoController name them alike): s, Z, s*,
    Z*, and the features' validity when ``use_validity``."""
    builder.Connect(measurement.features, controller.features_input)
    builder.Connect(measurement.depths, controller.depths_input)
    builder.Connect(goal.features_port, controller.desired_features_input)
    builder.Connect(goal.depths_port, controller.desired_depths_input)
    if use_validity:
        builder.Connect(measurement.valid, controller.feature_valid_input)


def add_judge(builder: DiagramBuilder, scenario: Scenario, measurement: Measurement, goal: Goal,
              controller: ControllerPorts, timing: JudgeTiming, min_depth: float, arm: ArmRules | None = None,
              num_joints: int = 0, converge_after: float = 0.0) -> RunJudge:
    """The RunJudge on the measurement, the goal and the law's outputs (arm inputs are the
    caller's to connect); ``converge_after`` (s): no convergence verdict before it (a tracking
    run's plan end)."""
    sim = scenario.simulation
    rules = JudgeRules(tolerance=sim.stop_tolerance, stop_on_loss=sim.on_feature_loss == "stop",
                       gain=scenario.controller.gain, local_minimum=isinstance(controller.system, IbvsController),
                       min_depth=min_depth, converge_after=converge_after)
    law_error_size = None if controller.law_error is None else controller.law_error.size()
    with_pose = controller.pose is not None and controller.pose.valid is not None
    judge = builder.AddNamedSystem("run_judge", RunJudge(
        goal.depths.shape[0], rules, timing, arm=arm, num_joints=num_joints,
        with_detections=measurement.detections is not None, law_error_size=law_error_size, with_pose=with_pose))
    builder.Connect(measurement.features, judge.features_input)
    builder.Connect(measurement.depths, judge.depths_input)
    builder.Connect(measurement.valid, judge.valid_input)
    builder.Connect(goal.features_port, judge.desired_features_input)
    builder.Connect(controller.camera_twist, judge.camera_twist_input)
    builder.Connect(controller.interaction_condition, judge.interaction_condition_input)
    if measurement.detections is not None:
        builder.Connect(measurement.detections, judge.detections_input)
    if controller.law_error is not None:
        builder.Connect(controller.law_error, judge.law_error_input)
    if controller.pose is not None and controller.pose.valid is not None:
        builder.Connect(controller.pose.valid, judge.pose_valid_input)
        builder.Connect(controller.pose.reason, judge.pose_reason_input)
    return judge


def law_rows(controller: ControllerPorts) -> dict[str, OutputPort]:
    """What a law other than ibvs adds to the rows: its error and, for an estimated pose, the
    estimate's validity and reprojection RMS."""
    rows = {}
    if controller.law_error is not None:
        rows["law_error"] = controller.law_error
    if controller.pose is not None and controller.pose.valid is not None:
        rows["pose_valid"] = controller.pose.valid
        rows["pose_rms"] = controller.pose.rms
    return rows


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


def add_shared_logger(builder: DiagramBuilder, ports: dict[str, OutputPort], period: float,
                      name: str) -> dict[str, LoggedSignal]:
    """One VectorLogSink ``<name>_log`` publishing every ``period`` s (0: every step) of a
    Multiplexer ``<name>_signals`` of ``ports``, in their order; each signal is read back as
    its columns (:class:`LoggedSignal`).  The same samples, values and times as one logger per
    port (:func:`add_loggers`) with two systems instead of one per signal: each system in a
    diagram costs every simulator step, whatever its own rate (``benchmarks/bench_arm_steps.py``)."""
    sizes = [port.size() for port in ports.values()]
    signals = builder.AddNamedSystem(f"{name}_signals", Multiplexer(sizes))
    for i, port in enumerate(ports.values()):
        builder.Connect(port, signals.get_input_port(i))
    logger = LogVectorOutput(signals.get_output_port(), builder, publish_period=period)
    logger.set_name(f"{name}_log")
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
    return {key: LoggedSignal(logger, int(start), int(size)) for key, start, size in zip(ports, starts, sizes)}
