"""What every built loop is: one protocol for the free camera and the arms.

A :class:`Loop` is the Diagram, its named systems, what to log (:class:`LogPlan`) and who
judges a sample (the :class:`~drake_vs.systems.run_judge.RunJudge` in the diagram).  Simulation,
logs, verdicts and outputs are written once against it.  What only some loops have is a part:
the free camera (:class:`FreeCameraParts`), the robot (:class:`RobotParts`, with its joint-level
control) and the rendered camera (:class:`RenderedCamera`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import Diagram, LeafSystem, OutputPort
from pydrake.systems.primitives import VectorLogSink

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.scenario import Geometry, Scenario


@dataclass(frozen=True)
class Measurement:
    """The output ports of what the controller measures: ``features`` (2N normalized),
    ``depths`` (N, m, NaN when unknown), ``valid`` (N, 0/1), for a rendered camera
    ``detections`` (the reasons a dot is invalid), and the ``pixels`` they come from."""

    features: OutputPort
    depths: OutputPort
    valid: OutputPort
    detections: OutputPort | None = None
    #: (2N) the measured pixels ``u0, v0, ...`` (what a PoseEstimator reads).
    pixels: OutputPort | None = None


@dataclass(frozen=True)
class Goal:
    """The desired features s* (2N, normalized, as the controller computes them from the desired
    image with its believed intrinsics) and depths Z* (N, m), and the ports that output them."""

    features: np.ndarray
    depths: np.ndarray
    features_port: OutputPort
    depths_port: OutputPort


@dataclass(frozen=True)
class PosePorts:
    """Where a pose-based law's pose comes from: ``pose_CO`` (7, pose vector of O in C),
    ``desired_pose_CO`` (7, X_C*O, a constant), and, for an estimated pose, its ``valid`` flag
    (1), ``rms`` reprojection error (1, px) and ``reason`` (abstract str); ``source`` is the
    PoseEstimator or the RelativePose system."""

    source: LeafSystem
    pose_CO: OutputPort
    desired_pose_CO: np.ndarray
    valid: OutputPort | None = None
    rms: OutputPort | None = None
    reason: OutputPort | None = None


@dataclass(frozen=True)
class ControllerPorts:
    """What a law exposes: the commanded ``camera_twist`` V_C (6, [v; w] in C), its
    ``interaction_condition`` (1), and the system itself; a ServoController law (not ibvs)
    also its error ``law_error`` (the ``feature_error`` output: 6 for pbvs / hybrid, 2N + 2
    for partitioned) and, for pbvs / hybrid, where its pose comes from."""

    system: LeafSystem
    camera_twist: OutputPort
    interaction_condition: OutputPort
    law_error: OutputPort | None = None
    pose: PosePorts | None = None


@dataclass
class ViewPorts:
    """What a view of the run (Meshcat's live view, a progress bar) connects to, from the loop
    being built: a builder passes it to ``extend(builder, ports)`` just before ``Build``.

    Attributes:
        camera_pose, target_pose: output ports of pose vectors ``[q; p]`` of C and O in W.
        p_OP: (N, 3) target points in O (m).
        intrinsics: the true camera's (for the frustum).
        period: publish period (s): the controller's period (the log period, or 1/30 s, for a
            continuous law).
        frustum_depth: depth of the drawn frustum (m): the mean desired depth.
        feature_valid: output port (N) of the features' validity.
        scene_graph: the loop's SceneGraph (arm loops), or None (free camera: no geometry).
        point_colors: (N, 3) uint8 colours of the target points (the dots'), or None.
    """

    camera_pose: OutputPort
    target_pose: OutputPort
    p_OP: np.ndarray
    intrinsics: CameraIntrinsics
    period: float
    frustum_depth: float
    feature_valid: OutputPort | None = None
    scene_graph: object | None = None
    point_colors: np.ndarray | None = None


@dataclass(frozen=True)
class LoggedSignal:
    """One signal of a VectorLogSink that logs several at once: columns ``[start, start + size)``
    of ``logger``, whose input is a Multiplexer of the signals (one logger and one publish event
    a period for all of them, instead of one each: every system in a diagram costs each
    simulator step, whatever its rate; see :func:`drake_vs.loops.parts.add_shared_logger`)."""

    logger: VectorLogSink
    start: int
    size: int

    def logged(self, root_context) -> tuple[np.ndarray, np.ndarray]:
        """``(times (K,), values (K, size))`` logged so far."""
        log = self.logger.FindLog(root_context)
        return log.sample_times().copy(), log.data()[self.start:self.start + self.size].T.copy()

    def current_value(self, root_context) -> np.ndarray:
        """What the signal carries in ``root_context`` (a sample not logged yet)."""
        port = self.logger.get_input_port()
        value = port.Eval(self.logger.GetMyContextFromRoot(root_context))
        return np.array(value[self.start:self.start + self.size], dtype=float)


@dataclass
class SampleRecord:
    """A sampled system's record of what each of its samples acted on.

    The system holds its last sample as state, with the sample's time.  Loggers at the loop's
    period see sample k at ``t_{k+1}`` (a publish at a sample time runs before that time's
    update); the last sample is read from the final context.  ``offset``: the system samples at
    ``k T + offset`` (a rendered loop's IK samples ``latency`` after the frame).
    """

    sample_time: VectorLogSink | LoggedSignal
    signals: dict[str, VectorLogSink | LoggedSignal]
    offset: float = 0.0


@dataclass
class LogPlan:
    """What a loop logs.

    Attributes:
        period: rows are samples at this period (s), or None: a continuous law's rows are the
            logged integrator steps (or ``simulation.log_period``).
        rows: signals logged at the row times (the state of the world at t_k: poses, features
            measured at t_k, the plant state ...).
        records: what sampled systems decided from the sample of t_k (twists, joint-rate
            commands, measured dots).
        fast: arm loops: plant state and torque command at the torque-loop rate (limit checks).
    """

    period: float | None
    rows: dict[str, VectorLogSink | LoggedSignal]
    records: list[SampleRecord] = field(default_factory=list)
    fast: dict[str, VectorLogSink | LoggedSignal] = field(default_factory=dict)


@dataclass(frozen=True)
class FreeCameraParts:
    """The kinematic camera: ``X_WC`` is its state."""

    camera: LeafSystem  # FreeCamera


@dataclass(frozen=True)
class RobotParts:
    """The arm in the loop.

    Attributes:
        arm: the controllers' model of the robot (:class:`drake_vs.arm_model.ArmModel`).
        plant: the simulated MultibodyPlant (with a SceneGraph when it is rendered or drawn); ``model_instance``
            the robot in it.
        q_initial: initial joint angles (rad).
        torque_limits: the saturation's limits (N m).
        ik: the resolved-rate differential IK (None for visual computed torque).
        commanded_position: the system whose output is q_d (resolved rate), else None.
    """

    arm: object
    plant: object
    model_instance: object
    q_initial: np.ndarray
    torque_limits: np.ndarray
    ik: LeafSystem | None = None
    commanded_position: LeafSystem | None = None


@dataclass(frozen=True)
class RenderedCamera:
    """The rendered camera: Drake's RgbdSensor and the dot FeatureExtractor."""

    sensor: LeafSystem
    extractor: LeafSystem


@dataclass
class Loop:
    """A built visual-servoing diagram and handles on its parts (all owned by ``diagram``).

    Attributes:
        scenario, diagram: what was built and the Diagram.
        geometry: initial and desired poses in the world.
        intrinsics, believed_intrinsics: the true camera's and the controller's belief.
        goal: s*, Z* and their source ports.
        point_camera: the ideal projection (every loop has one: for the record).
        controller: the law's ports.
        judge: the RunJudge deciding when the run is over.
        logs: what is logged.
        free_camera / robot / rendered: the parts only some loops have.
        tracking: a tracking run's plan and trajectory source
            (:class:`~drake_vs.loops.tracking_parts.TrackingParts`), or None (regulation).
    """

    scenario: Scenario
    diagram: Diagram
    geometry: Geometry
    intrinsics: CameraIntrinsics
    believed_intrinsics: CameraIntrinsics
    goal: Goal
    point_camera: LeafSystem
    controller: ControllerPorts
    judge: LeafSystem
    logs: LogPlan
    free_camera: FreeCameraParts | None = None
    robot: RobotParts | None = None
    rendered: RenderedCamera | None = None
    tracking: object | None = None  # drake_vs.loops.tracking_parts.TrackingParts

    @property
    def sampled(self) -> bool:
        """Rows of the log are samples (a sampled law, or any arm loop)."""
        return self.logs.period is not None

    @property
    def desired_features(self) -> np.ndarray:
        return self.goal.features

    @property
    def desired_depths(self) -> np.ndarray:
        return self.goal.depths

    @property
    def sample_delay(self) -> float:
        """Seconds from a sample's time to the last decision taken on it (a rendered loop's IK
        acts ``latency`` after the frame)."""
        return max((record.offset for record in self.logs.records), default=0.0)

    def minimum_steps(self) -> int:
        """A lower bound on the simulator steps a full run takes: every event (controller
        sample, torque or plant step) ends a step, and an integrated loop steps at least every
        ``max_step_size``."""
        sim, robot = self.scenario.simulation, self.scenario.robot
        periods = [self.logs.period] if self.logs.period else []
        if robot is not None:
            periods += [robot.torque_period] + ([robot.plant_time_step] if robot.discrete_plant else [])
        if self.diagram.num_continuous_states():
            periods.append(sim.integrator.max_step_size)
        if not periods:
            return 1
        return int(np.ceil(self.end_time() / min(periods)))

    def end_time(self) -> float:
        """When a run of the full duration ends: at the last sample's last decision for sampled
        loops (so the last row of the log is a complete sample like every other), else at the
        duration."""
        duration = self.scenario.simulation.duration
        if self.logs.period is None:
            return duration
        period = self.logs.period
        return np.floor(duration / period + 1e-9) * period + self.sample_delay
