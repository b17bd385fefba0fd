"""The scenario: one dataclass per section (each in its own module), and the checks that
involve more than one section."""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_vs.camera_mount import EYE_TO_HAND, Mount
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.scenario.camera import CameraConfig
from drake_vs.scenario.controller import ControllerConfig
from drake_vs.scenario.demonstrations import DemonstrationsConfig
from drake_vs.scenario.errors import ScenarioError, Where
from drake_vs.scenario.planning import PlanningSection, validate_planning_sections
from drake_vs.scenario.poses import Geometry, PosesConfig, check_points_in_front, checked_transform
from drake_vs.scenario.robot import RobotConfig
from drake_vs.scenario.sensor import SensorConfig
from drake_vs.scenario.simulation import SimulationConfig
from drake_vs.scenario.target import TargetConfig


@dataclass
class Scenario:
    """A visual-servoing scenario (see docs/scenarios.md)."""

    name: str = "unnamed"
    description: str = ""
    camera: CameraConfig = field(default_factory=CameraConfig)
    target: TargetConfig = field(default_factory=TargetConfig)
    poses: PosesConfig = field(default_factory=PosesConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    robot: RobotConfig | None = None
    sensor: SensorConfig = field(default_factory=SensorConfig)
    demonstrations: DemonstrationsConfig | None = None
    planning: PlanningSection | None = None
    #: Where the scenario was loaded from (not a YAML field).
    source: str = field(default="<python>", metadata={"yaml": False})

    def where(self, path: str = "") -> Where:
        return Where(self.source, path)

    def validate(self) -> None:
        """Check values (not just types); raises ScenarioError naming the field."""
        self.camera.validate(self.where("camera"))
        self.target.validate(self.where("target"), has_robot=self.robot is not None)
        p_OP = self.target.p_OP()
        self.controller.validate(self.where("controller"), num_points=len(p_OP))
        self.simulation.validate(self.where("simulation"), (self.camera.width, self.camera.height))
        if self.controller.period > self.simulation.duration:
            self.where("controller.period").fail(
                f"{self.controller.period:g} s is longer than simulation.duration ({self.simulation.duration:g} s): "
                "the run would end before the law's first period")
        self.sensor.validate(self.where("sensor"), p_OP, self.controller.period,
                             resolved_rate_arm=self.robot is not None and self.robot.resolved_rate)
        validate_planning_sections(self)
        if self.robot is None:
            self._check_extrinsic_error()
            self.poses.validate(self.where("poses"), p_OP)
            return
        self.robot.validate(self.where("robot"))
        self._check_extrinsic_error()
        if not self.robot.resolved_rate and self.controller.law != "ibvs":
            self.where("controller.law").fail(
                f"'{self.controller.law}' needs robot.control: resolved_rate (visual computed torque is an "
                "image-space law of its own: it takes only law ibvs)")
        if not self.controller.period > 0:
            self.where("controller.period").fail(
                "an arm scenario needs the camera's frame period (> 0): the IK, the log and the monitor run at it")
        p = self.poses
        if p.given() != ["X_CO_desired"]:
            self.where("poses").fail("an arm scenario gives only X_CO_desired (the start follows from "
                                     "robot.q_initial_deg)")
        X_CO = checked_transform(self.where("poses.X_CO_desired"), p.X_CO_desired)
        check_points_in_front(self.where("poses.X_CO_desired"), X_CO, p_OP)

    def _check_extrinsic_error(self) -> None:
        """``sensor.calibration_error.extrinsic_rotation_deg`` is the believed pose of a world-fixed
        camera: it needs an eye-to-hand arm."""
        if not self.sensor.calibration_error.has_extrinsic_error():
            return
        where = self.where("sensor.calibration_error.extrinsic_rotation_deg")
        value = self.sensor.calibration_error.extrinsic_rotation_deg
        if self.robot is None:
            where.fail(f"{value}: an extrinsic error needs an eye-to-hand arm (robot.mount: eye_to_hand); a free "
                       "camera is moved by its own twist in C, there is no camera-to-base transform to misbelieve")
        if self.robot.mount != EYE_TO_HAND:
            where.fail(f"{value}: an extrinsic error is the believed camera-to-base transform X_WC of an eye-to-hand "
                       f"camera; robot.mount: {self.robot.mount} has none (a hand-eye X_EC error is not modelled)")


# ----------------------------------------------------------------- derived quantities


def make_intrinsics(scenario: Scenario) -> CameraIntrinsics:
    """The true camera's intrinsics (errors name the ``camera.*`` field)."""
    return scenario.camera.intrinsics(scenario.where("camera"))


def believed_intrinsics(scenario: Scenario) -> CameraIntrinsics:
    """The intrinsics the controller believes (the true ones with the calibration error)."""
    return scenario.sensor.calibration_error.believed(make_intrinsics(scenario))


def believed_camera_mount(scenario: Scenario) -> Mount:
    """The camera mount the controller believes: ``robot``'s mount with, for an extrinsic error,
    ``X_WC_believed = X_WC * Rot(r)`` (see :class:`~drake_vs.scenario.sensor.CalibrationErrorConfig`);
    the true mount itself (``robot.camera_mount``) when there is none."""
    robot = scenario.robot
    if robot is None:
        raise ScenarioError(f"{scenario.source}: robot: this scenario has no robot section")
    mount = robot.camera_mount(scenario.where("robot"))
    error = scenario.sensor.calibration_error
    if not error.has_extrinsic_error():
        return mount
    R = RotationMatrix(error.extrinsic_rotation())
    return Mount(mount.kind, mount.X_parent_C @ RigidTransform(R), mount.X_parent_O)


def target_points(scenario: Scenario) -> np.ndarray:
    """Target points p_OP (N x 3, metres)."""
    return scenario.target.p_OP()


def derive_geometry(scenario: Scenario) -> Geometry:
    """World-frame poses from either form of the ``poses`` section (free-camera scenarios)."""
    return scenario.poses.geometry(scenario.where("poses"))


def ibvs_parameters(scenario: Scenario, period: float | None = None):
    """The IBVS law's parameters of a scenario (``period`` overrides the controller's)."""
    return scenario.controller.ibvs_parameters(scenario.where("controller"), period)


def servo_parameters(scenario: Scenario, period: float | None = None, exact_hold: bool = True):
    """The servo law's parameters (:class:`drake_vs.features.ServoParameters`) of a scenario
    (``period`` overrides the controller's; see :meth:`ControllerConfig.servo_parameters`)."""
    return scenario.controller.servo_parameters(scenario.where("controller"), period, exact_hold)
