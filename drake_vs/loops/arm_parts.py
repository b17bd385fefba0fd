"""Builder parts of the arm loops: each adds one part and returns the ports it exposes.

* :func:`add_arm_plant`: the MultibodyPlant with the Puma 560 (and the target model when it is
  rendered), its camera and target frames, and their poses (ArmFramePoses);
* :func:`add_rendered_camera`: Drake's RgbdSensor (VTK or GL) and the dot FeatureExtractor;
* :func:`add_resolved_rate`: differential IK of the camera twist and the commanded joint
  trajectory ``[q_d; qdot_d]``;
* :func:`add_joint_computed_torque`: Drake's inverse dynamics with PD joint-space control;
* :func:`add_visual_computed_torque`: the image-space computed-torque law;
* :func:`add_torque_saturation`: the actuator limits (and a hold at the torque period).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.controllers import InverseDynamics, InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import (
    AffineSystem,
    MatrixGain,
    Multiplexer,
    Saturation,
    ZeroOrderHold,
)

from drake_vs import puma560
from drake_vs.arm_model import EYE_IN_HAND, ArmModel, add_arm_with_frames
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.loops.protocol import Goal, Measurement, RenderedCamera
from drake_vs.rendering import add_renderer, camera_config, make_rgbd_sensor
from drake_vs.scenario import RobotConfig, SensorConfig
from drake_vs.systems.arm_frame_poses import ArmFramePoses
from drake_vs.systems.feature_extractor import FeatureExtractor
from drake_vs.systems.resolved_rate_ik import ResolvedRateIK
from drake_vs.systems.visual_computed_torque import VisualComputedTorque
from drake_vs.target_model import TargetModel, add_target


@dataclass(frozen=True)
class ArmPlantPorts:
    """The simulated arm: its plant, scene graph (None when nothing renders or draws the arm),
    robot instance, state port and the poses of the camera and target frames it moves (pose
    vectors in W)."""

    plant: object
    scene_graph: object
    model_instance: object
    state: OutputPort
    frame_poses: ArmFramePoses

    @property
    def camera_pose(self) -> OutputPort:
        return self.frame_poses.camera_pose_output

    @property
    def target_pose(self) -> OutputPort:
        return self.frame_poses.target_pose_output


def add_arm_plant(builder: DiagramBuilder, robot: RobotConfig, arm: ArmModel, q0: np.ndarray,
                  target: TargetModel | None, scene_graph: bool = True) -> ArmPlantPorts:
    """The arm's MultibodyPlant at ``q0``, with the target's model (for a rendered camera) on its
    parent frame, and the camera and target poses from its state.

    With ``scene_graph`` (needed to render the camera or draw the arm) the plant is connected to
    a SceneGraph that holds the models' visuals; without, it is alone: the models have no
    collision geometry, so the plant computes the same steps either way (bit for bit), and a
    system less costs less at every simulator step."""
    mount = arm.mount
    if scene_graph or target is not None:
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=robot.plant_time_step)
        scene_graph.set_name("scene_graph")
    else:
        plant, scene_graph = builder.AddSystem(MultibodyPlant(time_step=robot.plant_time_step)), None
    plant.set_name("plant")
    model, _, _ = add_arm_with_frames(plant, mount, robot.joint_limits())
    for name, q_i in zip(puma560.JOINT_NAMES, q0):
        plant.GetJointByName(name, model).set_default_angle(float(q_i))
    if target is not None:
        parent = plant.world_frame() if mount.kind == EYE_IN_HAND else puma560.flange_frame(plant, model)
        add_target(plant, target, parent, mount.X_parent_O)
    plant.Finalize()
    state = plant.get_state_output_port(model)
    frame_poses = builder.AddNamedSystem("arm_frame_poses", ArmFramePoses(arm))
    builder.Connect(state, frame_poses.robot_state_input)
    return ArmPlantPorts(plant, scene_graph, model, state, frame_poses)


def add_rendered_camera(builder: DiagramBuilder, arm_plant: ArmPlantPorts, mount, sensor: SensorConfig,
                        target: TargetModel, intrinsics: CameraIntrinsics, believed: CameraIntrinsics,
                        period: float, model_depths: OutputPort) -> tuple[RenderedCamera, Measurement]:
    """The rendered camera at frame C (on the flange or in the world) and the dot extractor
    sampling it every ``period``; depths from the depth image or, with ``depth_source: model``,
    the ``model_depths`` port, sampled with the frame."""
    plant, scene_graph = arm_plant.plant, arm_plant.scene_graph
    renderer = add_renderer(scene_graph, sensor.renderer)
    if mount.kind == EYE_IN_HAND:
        flange = puma560.flange_frame(plant, arm_plant.model_instance)
        parent_id = plant.GetBodyFrameIdOrThrow(flange.body().index())
        X_PC = flange.GetFixedPoseInBodyFrame() @ mount.X_parent_C
    else:
        parent_id, X_PC = scene_graph.world_frame_id(), mount.X_parent_C
    depth_from_image = sensor.depth_source == "image"
    config = camera_config(intrinsics, X_PC, renderer, depth=depth_from_image, fps=1.0 / period)
    rgbd = builder.AddNamedSystem("rgbd_sensor", make_rgbd_sensor(parent_id, config))
    builder.Connect(scene_graph.get_query_output_port(), rgbd.query_object_input_port())
    extractor = builder.AddNamedSystem("feature_extractor", FeatureExtractor(
        target.colors, believed, period=period, offset=0.0, pixel_noise=sensor.pixel_noise,
        noise_seed=sensor.noise_seed))
    builder.Connect(rgbd.color_image_output_port(), extractor.color_image_input)
    if depth_from_image:
        builder.Connect(rgbd.depth_image_32F_output_port(), extractor.depth_image_input)
    else:
        builder.Connect(model_depths, extractor.model_depths_input)
    measurement = Measurement(extractor.features_output, extractor.depths_output, extractor.valid_output,
                              extractor.detections_output, extractor.pixels_output)
    return RenderedCamera(rgbd, extractor), measurement


@dataclass(frozen=True)
class ResolvedRatePorts:
    """The differential IK, its commanded position q_d (the integral of its rate) and the
    desired joint position and velocity ``q_d``, ``qdot_d`` for the joint controller."""

    ik: ResolvedRateIK
    commanded_position: AffineSystem
    desired_position: OutputPort
    desired_velocity: OutputPort


def commanded_position_system(q0: np.ndarray, time_step: float) -> AffineSystem:
    """``q_d = q0 + x``, ``x[k+1] = x[k] + h u[k]`` (``x[0] = 0``): the commanded position, the
    integral of the joint-rate command ``u`` from ``q0`` at the torque period ``h``, as one
    discrete AffineSystem (A = I, B = h I, C = I, D = 0, y0 = q0).  Bit for bit Drake's
    ``DiscreteTimeIntegrator(n, h)`` (``x + h u``) plus an ``Adder`` of a constant ``q0``
    (``q0 + x``): the identity's products are exact and D = 0 is skipped.  One system instead
    of three, whose output depends on its state only."""
    n = len(q0)
    I = np.eye(n)
    return AffineSystem(A=I, B=time_step * I, f0=np.zeros(n), C=I, D=np.zeros((n, n)),
                        y0=np.asarray(q0, dtype=float), time_period=time_step)


def set_commanded_displacement(system: AffineSystem, context, displacement: np.ndarray) -> None:
    """Set the integral ``x = q_d - q0`` of :func:`commanded_position_system` in its context."""
    context.SetDiscreteState(np.asarray(displacement, dtype=float))


def add_resolved_rate(builder: DiagramBuilder, arm: ArmModel, robot: RobotConfig, q0: np.ndarray,
                      camera_twist: OutputPort, period: float, offset: float) -> ResolvedRatePorts:
    """The camera twist through differential IK every ``period`` (at ``offset`` after each
    frame) to joint rates, integrated at the torque period to q_d (exact for a held rate)."""
    ik = builder.AddNamedSystem("resolved_rate_ik", ResolvedRateIK(arm, period, robot.velocity_limit_scale,
                                                                    offset=offset))
    builder.Connect(camera_twist, ik.camera_twist_input)
    commanded = builder.AddNamedSystem("commanded_position", commanded_position_system(q0, robot.torque_period))
    builder.Connect(ik.joint_velocity_command_output, commanded.get_input_port())
    builder.Connect(commanded.get_output_port(), ik.commanded_position_input)
    return ResolvedRatePorts(ik, commanded, commanded.get_output_port(), ik.joint_velocity_command_output)


def add_joint_computed_torque(builder: DiagramBuilder, arm: ArmModel, kp: float, kd: float, ki: float,
                              estimated_state: OutputPort, desired_position: OutputPort,
                              desired_velocity: OutputPort) -> OutputPort:
    """Joint-space computed torque ``tau = ID(q, qdot, kp (q_d - q) + kd (qdot_d - qdot))``.

    With ``ki = 0`` it is Drake's ``InverseDynamics`` fed by a ``MatrixGain`` PD: stateless,
    so an all-discrete diagram (discrete plant) is never integrated, and Python systems in it
    cost nothing between their own events (each Python LeafSystem costs about 4 us per
    derivative evaluation when anything in the diagram has continuous state, measured in
    benchmarks/bench_arm.py).  With ``ki > 0`` it is Drake's ``InverseDynamicsController``,
    whose integral term is a continuous state.  Returns the generalized-force port.
    """
    n = arm.num_joints
    if ki > 0:
        desired_state = builder.AddNamedSystem("desired_state", Multiplexer([n, n]))
        builder.Connect(desired_position, desired_state.get_input_port(0))
        builder.Connect(desired_velocity, desired_state.get_input_port(1))
        controller = builder.AddNamedSystem(
            "inverse_dynamics_controller",
            InverseDynamicsController(arm.plant, np.full(n, kp), np.full(n, ki), np.full(n, kd), False))
        builder.Connect(estimated_state, controller.get_input_port_estimated_state())
        builder.Connect(desired_state.get_output_port(), controller.get_input_port_desired_state())
        return controller.get_output_port_control()
    # [q_d; qdot_d; q; qdot] in one Multiplexer (the PD's input, as [desired state; state]).
    errors = builder.AddNamedSystem("state_and_desired_state", Multiplexer([n, n, 2 * n]))
    builder.Connect(desired_position, errors.get_input_port(0))
    builder.Connect(desired_velocity, errors.get_input_port(1))
    builder.Connect(estimated_state, errors.get_input_port(2))
    I = np.eye(n)
    pd = builder.AddNamedSystem("pd_acceleration", MatrixGain(np.hstack([kp * I, kd * I, -kp * I, -kd * I])))
    builder.Connect(errors.get_output_port(), pd.get_input_port())
    inverse_dynamics = builder.AddNamedSystem(
        "inverse_dynamics", InverseDynamics(arm.plant, InverseDynamics.InverseDynamicsMode.kInverseDynamics))
    builder.Connect(estimated_state, inverse_dynamics.get_input_port_estimated_state())
    builder.Connect(pd.get_output_port(), inverse_dynamics.get_input_port_desired_acceleration())
    return inverse_dynamics.get_output_port_generalized_force()


def add_visual_computed_torque(builder: DiagramBuilder, arm: ArmModel, robot: RobotConfig, measurement: Measurement,
                               goal: Goal, state: OutputPort, continuous: bool) -> VisualComputedTorque:
    """The image-space computed-torque law, held at the torque period unless ``continuous``."""
    controller = builder.AddNamedSystem("visual_computed_torque", VisualComputedTorque(
        arm, goal.depths.shape[0], robot.feature_kp, robot.feature_kd,
        period=0.0 if continuous else robot.torque_period))
    builder.Connect(measurement.features, controller.features_input)
    builder.Connect(measurement.depths, controller.depths_input)
    builder.Connect(goal.features_port, controller.desired_features_input)
    builder.Connect(state, controller.robot_state_input)
    return controller


def add_torque_saturation(builder: DiagramBuilder, robot: RobotConfig, arm_plant: ArmPlantPorts,
                          torque_command: OutputPort, torque_limits: np.ndarray, needs_hold: bool
                          ) -> tuple[OutputPort, OutputPort]:
    """Saturate the command at the actuator limits into the plant, held at the torque period
    first when ``needs_hold``.  Returns ``(applied, saturated)``: the (pre-saturation) command
    the plant sees and the saturated torque."""
    saturation = builder.AddNamedSystem("torque_saturation", Saturation(-torque_limits, torque_limits))
    applied = torque_command
    if needs_hold:
        hold = builder.AddNamedSystem("torque_hold", ZeroOrderHold(robot.torque_period, len(torque_limits)))
        builder.Connect(torque_command, hold.get_input_port())
        applied = hold.get_output_port()
    builder.Connect(applied, saturation.get_input_port())
    builder.Connect(saturation.get_output_port(), arm_plant.plant.get_actuation_input_port(arm_plant.model_instance))
    return applied, saturation.get_output_port()
