"""The free-camera (kinematic) loop: the textbook closed loop, as a named Drake Diagram.

::

    desired_features ─┐
    desired_depths ───┤
                      ▼
    free_camera ─camera_pose─► point_camera ─features, depths─► ibvs_controller ─camera_twist─┐
                                 (or servo_controller)
        ▲                          ▲                                  │                      │
        │                   target_pose (constant X_WO,               ▼                      │
        │                   or MovingTarget)                     run_judge                   │
        └────────────────────────────────────────────────────────────────────────────────────┘

The law is ``controller.law``: ``IbvsController`` for ibvs, else a ``ServoController``; pbvs
and hybrid also get the pose of the target, from a ``pose_estimator`` on the point camera's
pixels (believed intrinsics) or the true one (``relative_pose``), and a constant desired pose.

Loggers record the features, the camera and target poses (rows, at the samples) and, for a
sampled law, the controller's record of each sample (its time and twist).
"""

from __future__ import annotations

from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import ConstantVectorSource

from drake_vs.loops.parts import (
    add_goal,
    add_judge,
    add_law,
    add_loggers,
    add_point_camera,
    desired_measurement,
    ideal_measurement,
    law_rows,
)
from drake_vs.loops.protocol import FreeCameraParts, LogPlan, Loop, SampleRecord, ViewPorts
from drake_vs.scenario import (
    Geometry,
    Scenario,
    believed_intrinsics,
    derive_geometry,
    make_intrinsics,
    servo_parameters,
    target_points,
)
from drake_vs.se3 import pose_vector_from_rigid_transform
from drake_vs.systems import FreeCamera
from drake_vs.systems.moving_target import MovingTarget
from drake_vs.systems.run_judge import JudgeTiming


def add_target_pose(builder: DiagramBuilder, scenario: Scenario, geometry: Geometry) -> OutputPort:
    """The target's pose in W: constant, or moving with ``target.twist``."""
    pose_WO = pose_vector_from_rigid_transform(geometry.X_WO)
    if scenario.target.twist is None:
        return builder.AddNamedSystem("target_pose", ConstantVectorSource(pose_WO)).get_output_port()
    return builder.AddNamedSystem("target_pose", MovingTarget(pose_WO, scenario.target.twist)).get_output_port()


def build_free_camera_loop(scenario: Scenario, extend=None) -> Loop:
    """Build the free-camera loop of a scenario (see the module docstring).  ``extend(builder,
    ViewPorts)``, if given, adds views (Meshcat, progress) before the diagram is built."""
    intrinsics = make_intrinsics(scenario)
    believed = believed_intrinsics(scenario)
    geometry = derive_geometry(scenario)
    p_OP = target_points(scenario)
    parameters = servo_parameters(scenario)
    sim = scenario.simulation
    builder = DiagramBuilder()

    hold = parameters.period if (parameters.sampled and sim.camera_motion == "exact_hold") else None
    free_camera = builder.AddNamedSystem(
        "free_camera", FreeCamera(pose_vector_from_rigid_transform(geometry.X_WC_initial), hold_period=hold))
    target_pose = add_target_pose(builder, scenario, geometry)
    # A continuous law feeds the features to the error-controlled integrator: Python projection.
    point_camera = add_point_camera(builder, scenario, p_OP, intrinsics, believed, free_camera.camera_pose_output,
                                    target_pose, compiled=parameters.sampled)
    measurement = ideal_measurement(point_camera, builder)
    goal = add_goal(builder, *desired_measurement(geometry, p_OP, intrinsics, believed))
    controller = add_law(builder, scenario, parameters, measurement, goal, sim.on_feature_loss == "continue", p_OP,
                         geometry, intrinsics, believed, free_camera.camera_pose_output, target_pose)
    builder.Connect(controller.camera_twist, free_camera.camera_twist_input)
    # An all-discrete loop is judged at its samples; one that integrates between samples (a
    # continuous law, or an integrated camera motion) at every step, as its state changes.
    all_discrete = parameters.sampled and hold is not None
    timing = JudgeTiming(parameters.period) if all_discrete else JudgeTiming(None)
    judge = add_judge(builder, scenario, measurement, goal, controller, timing, point_camera.min_depth)

    row_period = parameters.period if parameters.sampled else sim.log_period
    rows = {"features": measurement.features, "camera_pose": free_camera.camera_pose_output,
            "target_pose": target_pose, **law_rows(controller)}
    records = []
    if parameters.sampled:
        held = controller.system
        logs = add_loggers(builder, {"sample_time": held.sample_time_output, "twist": controller.camera_twist},
                           row_period, suffix="_record")
        records.append(SampleRecord(logs.pop("sample_time"), logs))
    else:
        rows["twist"] = controller.camera_twist
    plan = LogPlan(parameters.period if parameters.sampled else None, add_loggers(builder, rows, row_period), records)
    if extend is not None:
        extend(builder, ViewPorts(free_camera.camera_pose_output, target_pose, p_OP, intrinsics,
                                  parameters.period or sim.log_period or 1.0 / 30.0, float(goal.depths.mean()),
                                  measurement.valid))

    diagram = builder.Build()
    diagram.set_name(scenario.name)
    return Loop(scenario=scenario, diagram=diagram, geometry=geometry, intrinsics=intrinsics,
                believed_intrinsics=believed, goal=goal, point_camera=point_camera, controller=controller,
                judge=judge, logs=plan, free_camera=FreeCameraParts(free_camera))
