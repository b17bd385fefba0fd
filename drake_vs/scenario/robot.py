"""``robot``: an arm in the loop (optional; without it the camera flies freely)."""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass, field

import numpy as np
from pydrake.common.schema import Transform

from drake_vs.camera_mount import EYE_IN_HAND, EYE_TO_HAND, Mount
from drake_vs.scenario.errors import Where
from drake_vs.scenario.poses import checked_transform
from drake_vs.scenario.ranges import Range, check_ranges
from drake_vs.scenario.yaml_text import short_repr

ROBOT_MODELS = ("puma560",)
ROBOT_CONTROLS = ("resolved_rate", "visual_computed_torque")
_MOUNT_FRAMES = {EYE_IN_HAND: ("X_EC", "X_WO"), EYE_TO_HAND: ("X_WC", "X_EO")}

#: Joint angles within +-2 turns; time steps from 10 us to 0.1 s; gains a digital joint loop
#: could use.
RANGES = {
    "q_initial_deg": Range(-720, 720, unit="deg"), "joint_limits_deg": Range(-720, 720, unit="deg"),
    "velocity_limit_scale": Range(0, 10, low_open=True), "plant_time_step": Range(1e-5, 0.1, unit="s", zero_allowed=True),
    "torque_period": Range(1e-5, 0.1, unit="s"), "kp": Range(0, 1e7, low_open=True, unit="1/s^2"),
    "kd": Range(0, 1e5, low_open=True, unit="1/s"), "ki": Range(0, 1e8, unit="1/s^3"),
    "feature_kp": Range(0, 1e5, low_open=True, unit="1/s^2"), "feature_kd": Range(0, 1e4, low_open=True, unit="1/s"),
    "torque_limit_scale": Range(0, 10, low_open=True), "stuck_time": Range(1e-3, 1e6, unit="s"),
}


@dataclass
class RobotConfig:
    """An arm in the loop (see docs/scenarios.md).

    Attributes:
        model: the robot model (``puma560``).
        q_initial_deg: initial joint angles (degrees).
        joint_limits_deg: optional [[lower, upper]] per joint (degrees), overriding the model's.
        velocity_limit_scale: fraction of the model's joint velocity limits the IK may use.
        mount: ``eye_in_hand`` (camera on the flange at X_EC, target in the world at X_WO) or
            ``eye_to_hand`` (camera in the world at X_WC, object on the flange at X_EO).
        plant_time_step: 0 for a continuous plant (Drake integrators; joint limits not
            enforced by the plant), > 0 for a discrete plant (enforces joint limits).
        control: ``resolved_rate`` (IBVS twist -> differential IK -> inverse-dynamics joint
            control) or ``visual_computed_torque`` (second-order feature dynamics through the
            arm's dynamics).
        torque_period: the inner torque loop period (s); torques are held in between.
        kp, kd, ki: joint-space inverse-dynamics gains (1/s^2, 1/s, 1/s^3).
        feature_kp, feature_kd: visual computed torque: e'' + kd e' + kp e = 0 (1/s^2, 1/s).
        torque_limit_scale: fraction of the actuator torque limits applied by the saturation.
        stuck_time: seconds of differential IK stuck (alpha ~ 0) before the run stops with
            ``limit_reached``.
    """

    model: str = "puma560"
    q_initial_deg: list[float] = field(default_factory=list)
    joint_limits_deg: list[list[float]] | None = None
    velocity_limit_scale: float = 1.0
    mount: str = "eye_in_hand"
    X_EC: Transform | None = None
    X_WO: Transform | None = None
    X_WC: Transform | None = None
    X_EO: Transform | None = None
    plant_time_step: float = 0.0
    control: str = "resolved_rate"
    torque_period: float = 0.001
    kp: float = 400.0
    kd: float = 40.0
    ki: float = 0.0
    feature_kp: float = 4.0
    feature_kd: float = 4.0
    torque_limit_scale: float = 1.0
    stuck_time: float = 1.0

    @property
    def resolved_rate(self) -> bool:
        return self.control == "resolved_rate"

    @property
    def discrete_plant(self) -> bool:
        return self.plant_time_step > 0

    def camera_mount(self, where: Where) -> Mount:
        """Where the camera and the target are (the two transforms of the mount)."""
        parent_C, parent_O = _MOUNT_FRAMES[self.mount]
        return Mount(self.mount, checked_transform(where.field(parent_C), getattr(self, parent_C)),
                     checked_transform(where.field(parent_O), getattr(self, parent_O)))

    def joint_limits(self) -> np.ndarray | None:
        """The overriding joint limits (6 x 2, rad), or None for the model's."""
        return None if self.joint_limits_deg is None else np.radians(np.asarray(self.joint_limits_deg, dtype=float))

    def q_initial(self) -> np.ndarray:
        return np.radians(np.asarray(self.q_initial_deg, dtype=float))

    def validate(self, where: Where) -> None:
        """Checks that need no robot model (the arm builder checks the initial configuration
        against the model's limits and field of view)."""
        if self.model not in ROBOT_MODELS:
            where.field("model").fail(f"unknown robot '{self.model}'; available: {', '.join(ROBOT_MODELS)}")
        if len(self.q_initial_deg) != 6 or not np.all(np.isfinite(self.q_initial_deg)):
            where.field("q_initial_deg").fail(f"needs 6 finite joint angles in degrees, got {short_repr(self.q_initial_deg)}")
        if self.joint_limits_deg is not None:
            limits = np.asarray(self.joint_limits_deg, dtype=float)
            if limits.shape != (6, 2) or not np.all(limits[:, 0] < limits[:, 1]):
                where.field("joint_limits_deg").fail(
                    f"needs 6 [lower, upper] pairs with lower < upper, got {short_repr(self.joint_limits_deg)}")
        if self.mount not in _MOUNT_FRAMES:
            where.field("mount").fail(f"unknown mount '{self.mount}'; expected 'eye_in_hand' or 'eye_to_hand'")
        needed = _MOUNT_FRAMES[self.mount]
        unused = next(frames for kind, frames in _MOUNT_FRAMES.items() if kind != self.mount)
        for name in needed:
            if getattr(self, name) is None:
                where.field(name).fail(f"the {self.mount} mount needs {' and '.join(needed)}")
            checked_transform(where.field(name), getattr(self, name))
        for name in unused:
            if getattr(self, name) is not None:
                where.field(name).fail(f"not used by the {self.mount} mount (it takes {' and '.join(needed)})")
        if self.control not in ROBOT_CONTROLS:
            where.field("control").fail(f"unknown control '{self.control}'; expected one of {', '.join(ROBOT_CONTROLS)}")
        if not self.plant_time_step >= 0:
            where.field("plant_time_step").fail(f"must be 0 (continuous) or positive (s), got {self.plant_time_step}")
        for name in ("torque_period", "kp", "kd", "feature_kp", "feature_kd", "velocity_limit_scale",
                     "torque_limit_scale", "stuck_time"):
            if not getattr(self, name) > 0:
                where.field(name).fail(f"must be positive, got {getattr(self, name)}")
        if not self.ki >= 0:
            where.field("ki").fail(f"must be >= 0, got {self.ki}")
        check_ranges(self, where, RANGES)
