"""The arm loops: camera, law, joint-level control and a MultibodyPlant Puma 560.

Resolved-rate control (``robot.control: resolved_rate``)::

    plant ─state─► arm_frame_poses ─camera_pose, target_pose─► point_camera ─features, depths─►
    ibvs_controller ─camera_twist─► resolved_rate_ik ─joint_velocity_command─► commanded_position
    (q0 + the discrete integral) ─► state_and_desired_state [q_d; qdot_d; q; qdot] ─► pd_acceleration ─► inverse_dynamics
    ─generalized_force─► [torque_hold] ─► torque_saturation ─actuation─► plant

The law (``controller.law``: ``ibvs_controller``, or a ``servo_controller`` with, for pbvs and
hybrid, a ``pose_estimator`` on the measured pixels or the true ``relative_pose``) is evaluated
(continuous, no state) when the differential IK samples it, every
frame period T: the twist of frame k is computed from frame k and applied from t_k, without
delay.  With a rendered camera, ``rgbd_sensor ─► feature_extractor`` replaces the ideal
measurement (the point camera stays, for the record) and the IK samples ``latency`` after each
frame.  The joint-space computed torque runs in the torque loop: a discrete plant samples it
every ``plant_time_step``; a continuous plant gets it through a zero-order hold at
``torque_period``.

Tracking (a planning scenario with ``planning.track: plan`` or ``reference``): the plan's
trajectory source replaces the constant goal (``plan_trajectory ─desired_features,
desired_depths─► ibvs_controller``, and its feed-forward and gain schedule into the tracking
law; :mod:`drake_vs.loops.tracking_parts`), its xi(t) is logged, and the judge waits for the
plan's end.

Visual computed torque (``robot.control: visual_computed_torque``)::

    ... point_camera ─features, depths─► visual_computed_torque ─actuation─► torque_saturation ─► plant

An extrinsic calibration error (``sensor.calibration_error.extrinsic_rotation_deg``, eye-to-hand)
gives the controller its own ArmModel, whose camera frame sits at the believed ``X_WC``: the
differential IK (or the visual computed torque) maps the twist through it, while the plant,
``arm_frame_poses``, the camera and the judge keep the true one.

Rows are logged once per frame period (features, camera and target poses, plant state,
applied torque, camera Jacobian condition); the IK's and the extractor's records hold what
each frame decided; the plant state and the torque command are also logged at the torque-loop
rate, to find every joint or torque limit touched.  Each rate has one logger
(``frame_rate_log``, ``torque_rate_log``) of a Multiplexer of its signals: every system in the
diagram costs at every 1 kHz simulator step, whatever its own rate.  The plant has a SceneGraph
only when something renders the camera or draws the arm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder, OutputPort

from drake_vs.arm_model import ArmModel
from drake_vs.loops.arm_parts import (
    ResolvedRatePorts,
    add_arm_plant,
    add_joint_computed_torque,
    add_rendered_camera,
    add_resolved_rate,
    add_torque_saturation,
    add_visual_computed_torque,
)
from drake_vs.loops.parts import (
    add_goal,
    add_judge,
    add_law,
    add_point_camera,
    add_shared_logger,
    desired_measurement,
    ideal_measurement,
    law_rows,
)
from drake_vs.loops.protocol import (
    ControllerPorts,
    Goal,
    LogPlan,
    Loop,
    Measurement,
    RobotParts,
    SampleRecord,
    ViewPorts,
)
from drake_vs.loops.tracking_parts import TrackingParts, add_plan_goal, connect_tracking
from drake_vs.scenario import (
    Geometry,
    Scenario,
    ScenarioError,
    believed_camera_mount,
    believed_intrinsics,
    checked_transform,
    make_intrinsics,
    servo_parameters,
    target_points,
    tracks,
)
from drake_vs.scenario.poses import check_points_in_front
from drake_vs.systems.run_judge import ArmRules, JudgeTiming
from drake_vs.target_model import model_path, read_target_model


def arm_geometry(scenario: Scenario, arm: ArmModel, q0) -> Geometry:
    """The initial poses from the joint angles and the desired camera pose from ``X_CO_desired``
    (the target where it is at the start; an object in the gripper moves with it)."""
    where = scenario.where("robot.q_initial_deg")
    outside = [j for j in range(arm.num_joints)
               if not arm.joint_limits[j, 0] <= q0[j] <= arm.joint_limits[j, 1]]
    if outside:
        j = outside[0]
        lo, hi = np.degrees(arm.joint_limits[j])
        where.fail(f"joint {j + 1} at {np.degrees(q0[j]):.4g} deg is outside its limits [{lo:.4g}, {hi:.4g}] deg")
    context = arm.context_at(q0)
    check_points_in_front(where, arm.X_CO(context), target_points(scenario), "target point (initial configuration)")
    X_CO_desired = checked_transform(scenario.where("poses.X_CO_desired"), scenario.poses.X_CO_desired)
    X_WO = arm.X_WO(context)
    return Geometry(X_WO=X_WO, X_WC_initial=arm.X_WC(context), X_WC_desired=X_WO @ X_CO_desired.inverse())


@dataclass(frozen=True)
class RecordPorts:
    """What a sampled system records of each sample, to be logged at the frame period: its
    ``sample_time`` port, the ``signals`` it decided, and its ``offset`` after the frame (see
    :class:`~drake_vs.loops.protocol.SampleRecord`)."""

    sample_time: OutputPort
    signals: dict[str, OutputPort]
    offset: float = 0.0


@dataclass(frozen=True)
class ArmControl:
    """The law and the joint-level control of an arm loop: the law's ports, the torque command
    (and whether it is already held at the torque period), the resolved-rate parts (None for
    visual computed torque), and what it adds to the log (records and rows)."""

    controller: ControllerPorts
    torque_command: OutputPort
    torque_is_held: bool
    resolved_rate: ResolvedRatePorts | None
    records: list[RecordPorts]
    rows: dict


def add_arm_control(builder: DiagramBuilder, scenario: Scenario, arm: ArmModel, q0: np.ndarray, arm_plant,
                    measurement: Measurement, goal: Goal, delay: float, continuous_torque_law: bool,
                    geometry: Geometry, intrinsics, believed, tracking: TrackingParts | None = None,
                    believed_arm: ArmModel | None = None) -> ArmControl:
    """Resolved rate (the law's twist through differential IK and joint computed torque) or
    visual computed torque, per ``robot.control``.  The law (``controller.law``) is evaluated
    when the IK samples it: continuous (period 0), without the exact-hold discretization (the
    IK holds joint rates, not the camera twist).  ``tracking``: the tracking law on the plan's
    feed-forward and gain (resolved rate, law ibvs only).  ``believed_arm``: the arm model the
    IK or the visual computed torque maps the twist through (the believed camera mount; None:
    ``arm``)."""
    controller_arm = arm if believed_arm is None else believed_arm
    robot, T = scenario.robot, scenario.controller.period
    if tracking is not None and not robot.resolved_rate:
        scenario.where("robot.control").fail("tracking a plan (planning.track) needs robot.control: resolved_rate "
                                             "(the tracking law commands a twist); set planning.track: none to "
                                             "regulate with visual computed torque")
    if not robot.resolved_rate:
        law = add_visual_computed_torque(builder, controller_arm, robot, measurement, goal, arm_plant.state,
                                         continuous_torque_law)
        controller = ControllerPorts(law, law.camera_twist_output, law.interaction_condition_output)
        return ArmControl(controller, law.actuation_output, not continuous_torque_law, None, [],
                          {"twist": controller.camera_twist})
    use_validity = scenario.sensor.rendered or scenario.simulation.on_feature_loss == "continue"
    controller = add_law(builder, scenario, servo_parameters(scenario, period=0.0, exact_hold=False), measurement,
                         goal, use_validity, target_points(scenario), geometry, intrinsics, believed,
                         arm_plant.camera_pose, arm_plant.target_pose, tracking=tracking is not None)
    if tracking is not None:
        connect_tracking(builder, controller.system, tracking)
    resolved_rate = add_resolved_rate(builder, controller_arm, robot, q0, controller.camera_twist, T, delay)
    torque_command = add_joint_computed_torque(builder, arm, robot.kp, robot.kd, robot.ki, arm_plant.state,
                                               resolved_rate.desired_position, resolved_rate.desired_velocity)
    ik = resolved_rate.ik
    ik_record = RecordPorts(ik.sample_time_output, {"twist": ik.commanded_twist_output,
                                                    "joint_velocity_command": ik.joint_velocity_command_output},
                            offset=delay)
    return ArmControl(controller, torque_command, False, resolved_rate, [ik_record], law_rows(controller))


def add_arm_judge(builder: DiagramBuilder, scenario: Scenario, arm: ArmModel, arm_plant, measurement: Measurement,
                  goal: Goal, control: ArmControl, delay: float, min_depth: float, converge_after: float = 0.0):
    """The RunJudge of an arm loop, at each frame (``delay`` after it, when the IK acts); no
    convergence before ``converge_after`` (s; a tracking run's plan end)."""
    judge = add_judge(builder, scenario, measurement, goal, control.controller,
                      JudgeTiming(scenario.controller.period, delay), min_depth,
                      arm=ArmRules(scenario.robot.stuck_time, arm.joint_limits, arm), num_joints=arm.num_joints,
                      converge_after=converge_after)
    builder.Connect(arm_plant.state, judge.robot_state_input)
    if control.resolved_rate is not None:
        ik = control.resolved_rate.ik
        builder.Connect(ik.stuck_since_output, judge.ik_stuck_since_input)
        builder.Connect(ik.ik_scaling_output, judge.ik_scaling_input)
        builder.Connect(control.resolved_rate.commanded_position.get_output_port(), judge.commanded_position_input)
    return judge


def frame_record(extractor, law_signals: dict[str, OutputPort] | None = None) -> RecordPorts:
    """The extractor's record of each frame: what it measured, and ``law_signals`` (the law's
    error, the pose estimate's validity: outputs computed from the measurement the extractor
    holds), so that row k holds the law's error of frame k, the one the judge judged."""
    return RecordPorts(extractor.sample_time_output, {"features": extractor.features_output,
                                                      "valid": extractor.valid_output,
                                                      "measured_depths": extractor.depths_output,
                                                      **(law_signals or {})})


def add_frame_rate_logs(builder: DiagramBuilder, period: float, rows: dict[str, OutputPort],
                        records: list[RecordPorts]) -> tuple[dict, list[SampleRecord]]:
    """Every signal logged at the frame period (the rows and the sampled systems' records) in
    one logger (:func:`~drake_vs.loops.parts.add_shared_logger`).  Returns the row signals and
    the records, as :class:`~drake_vs.loops.protocol.LoggedSignal`."""
    ports = {("row", name): port for name, port in rows.items()}
    for i, record in enumerate(records):
        ports[(i, "sample_time")] = record.sample_time
        ports.update({(i, name): port for name, port in record.signals.items()})
    logged = add_shared_logger(builder, ports, period, "frame_rate")
    samples = [SampleRecord(logged[(i, "sample_time")], {name: logged[(i, name)] for name in record.signals},
                            offset=record.offset) for i, record in enumerate(records)]
    return {name: logged[("row", name)] for name in rows}, samples


def build_arm_loop(scenario: Scenario, continuous_torque_law: bool = False, extend=None) -> Loop:
    """Build the arm diagram of a scenario with a ``robot`` section (see the module docstring).

    ``continuous_torque_law`` makes the visual computed-torque law continuous (direct
    feedthrough instead of a held torque), for linearizing a continuous-plant loop.
    ``extend(builder, ViewPorts)``, if given, adds views (Meshcat, progress) before the diagram
    is built."""
    robot = scenario.robot
    if robot is None:
        raise ScenarioError(f"{scenario.source}: robot: this scenario has no robot section")
    intrinsics, believed = make_intrinsics(scenario), believed_intrinsics(scenario)
    p_OP = target_points(scenario)
    arm = ArmModel(robot.camera_mount(scenario.where("robot")), robot.joint_limits())
    # The controller's own model only for an extrinsic error (else the very same model).
    believed_arm = ArmModel(believed_camera_mount(scenario), robot.joint_limits()) \
        if scenario.sensor.calibration_error.has_extrinsic_error() else arm
    q0 = robot.q_initial()
    geometry = arm_geometry(scenario, arm, q0)
    T, sensor = scenario.controller.period, scenario.sensor
    target = read_target_model(model_path(sensor.target_model)) if sensor.rendered else None
    delay = sensor.latency if sensor.rendered else 0.0
    builder = DiagramBuilder()

    # A SceneGraph only when something renders the camera or draws the arm (the views).
    arm_plant = add_arm_plant(builder, robot, arm, q0, target, scene_graph=sensor.rendered or extend is not None)
    # The compiled projection where the features enter the law at its samples only; the visual
    # computed torque acts on them every torque period, and its closed loop grows last-bit
    # differences of the projection to 1e-8 in the torques over a run: Python projection there.
    compiled = T > 0 and not continuous_torque_law and robot.control != "visual_computed_torque"
    point_camera = add_point_camera(builder, scenario, p_OP, intrinsics, believed, arm_plant.camera_pose,
                                    arm_plant.target_pose, compiled=compiled)
    measurement, rendered = ideal_measurement(point_camera), None
    if sensor.rendered:
        rendered, measurement = add_rendered_camera(builder, arm_plant, arm.mount, sensor, target, intrinsics,
                                                    believed, T, point_camera.depths_output)
    tracking = None
    if tracks(scenario) != "none":  # the plan's trajectory instead of the constant goal
        goal, tracking = add_plan_goal(builder, scenario, believed)
    else:
        goal = add_goal(builder, *desired_measurement(geometry, p_OP, intrinsics, believed))
    control = add_arm_control(builder, scenario, arm, q0, arm_plant, measurement, goal, delay, continuous_torque_law,
                              geometry, intrinsics, believed, tracking, believed_arm)
    torque_limits = robot.torque_limit_scale * arm.torque_limits
    plant_holds_torque = robot.discrete_plant and abs(robot.plant_time_step - robot.torque_period) < 1e-12
    applied, saturated = add_torque_saturation(
        builder, robot, arm_plant, control.torque_command, torque_limits,
        needs_hold=not control.torque_is_held and not continuous_torque_law and not plant_holds_torque)
    judge = add_arm_judge(builder, scenario, arm, arm_plant, measurement, goal, control, delay, point_camera.min_depth,
                          tracking.end_time if tracking is not None else 0.0)

    rows = {"features": measurement.features, "camera_pose": arm_plant.camera_pose,
            "target_pose": arm_plant.target_pose, "state": arm_plant.state,
            "camera_jacobian_condition": arm_plant.frame_poses.camera_jacobian_condition_output,
            **control.rows, "torque": saturated}
    if tracking is not None:
        rows["planned_features"] = tracking.features
    records = list(control.records)
    if rendered is not None:  # the features are the extractor's record; the true ones are rows
        del rows["features"]
        rows["true_features"] = point_camera.features_output
        # The law acts (and is judged) on frame k at t_k + latency; at the row times t_k the
        # extractor still holds frame k - 1, so the law's signals join the frame record.
        law_signals = {name: rows.pop(name) for name in law_rows(control.controller)}
        records.append(frame_record(rendered.extractor, law_signals))
    fast = add_shared_logger(builder, {"state": arm_plant.state, "torque_command": applied}, robot.torque_period,
                             "torque_rate")
    row_logs, sample_records = add_frame_rate_logs(builder, T, rows, records)
    plan = LogPlan(T, row_logs, sample_records, fast)
    if extend is not None:
        extend(builder, ViewPorts(arm_plant.camera_pose, arm_plant.target_pose, p_OP, intrinsics, T,
                                  float(goal.depths.mean()), measurement.valid, arm_plant.scene_graph,
                                  rendered.extractor.dot_colors if rendered is not None else None))

    diagram = builder.Build()
    diagram.set_name(scenario.name)
    resolved_rate = control.resolved_rate
    parts = RobotParts(arm=arm, plant=arm_plant.plant, model_instance=arm_plant.model_instance, q_initial=q0,
                       torque_limits=torque_limits, ik=resolved_rate.ik if resolved_rate else None,
                       commanded_position=resolved_rate.commanded_position if resolved_rate else None)
    return Loop(scenario=scenario, diagram=diagram, geometry=geometry, intrinsics=intrinsics,
                believed_intrinsics=believed, goal=goal, point_camera=point_camera, controller=control.controller,
                judge=judge, logs=plan, robot=parts, rendered=rendered, tracking=tracking)
