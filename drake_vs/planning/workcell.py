"""The learning cell of seed 001 section 6.4.1: a world-fixed camera, an object held by the
Puma 560's gripper, and what the planner needs to know about them.

Frames (Drake monogram notation): W world (= the robot base B here), E flange (the seed's end
point e), C camera (fixed in W at ``X_WC``), O object (fixed to the flange at ``X_EO``).
``p_OP`` are the object's feature points in O (m).  Pixels follow
:mod:`drake_vs.intrinsics` (pixel centres at integers, the image spans -0.5 .. width - 0.5).

:func:`eye_to_hand_workcell` reads the camera, the mount and the start joint angles from an
eye-to-hand scenario file (by default the shipped ``puma_eye_to_hand.yaml``) through a small
view schema of its own, so this package does not depend on the scenario loader.
"""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform

from drake_vs.arm_model import EYE_TO_HAND, ArmModel, Mount
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.projection import project_points, transform_points


class WorkcellError(ValueError):
    """A work cell that cannot be built; the message names the file and the field."""


@dataclass(frozen=True)
class Workcell:
    """Camera, mount and object model of an eye-to-hand cell.

    Attributes:
        intrinsics: the camera's pinhole intrinsics (pixels).
        X_WC: pose of the camera in the world (m).
        X_EO: pose of the object in the flange frame (m), the rigid grasp.
        points_O: (N, 3) feature points ``p_OP`` in the object frame (m).
        q_guess: (6,) joint angles (rad) near which configurations are solved.
        joint_limits: (6, 2) joint limits (rad) or None for the Puma model's own.
    """

    intrinsics: CameraIntrinsics
    X_WC: RigidTransform
    X_EO: RigidTransform
    points_O: np.ndarray
    q_guess: np.ndarray
    joint_limits: np.ndarray | None = None

    @property
    def num_points(self) -> int:
        return len(self.points_O)

    def mount(self) -> Mount:
        return Mount(EYE_TO_HAND, self.X_WC, self.X_EO)

    def arm(self) -> ArmModel:
        """A fresh control plant of the arm with C and O (a few ms to build: keep it)."""
        return ArmModel(self.mount(), self.joint_limits)

    def with_points(self, points_O) -> "Workcell":
        return Workcell(self.intrinsics, self.X_WC, self.X_EO, np.asarray(points_O, dtype=float),
                        self.q_guess, self.joint_limits)

    def pixels_of(self, X_CO: RigidTransform) -> np.ndarray:
        """(N, 2) pixels of the object's points at ``X_CO``; raises if one is behind the camera."""
        p_CP = transform_points(X_CO.rotation().matrix(), X_CO.translation(), self.points_O)
        xy, _ = project_points(p_CP, where="object point")
        return self.intrinsics.normalized_to_pixel(xy)


# --------------------------------------------------------------------------- YAML view


@dataclass
class _CameraView:
    width: int = 640
    height: int = 480
    fx: float | None = None
    fy: float | None = None
    cx: float | None = None
    cy: float | None = None


@dataclass
class _TargetView:
    points: list[list[float]] = field(default_factory=list)


@dataclass
class _RobotView:
    q_initial_deg: list[float] = field(default_factory=list)
    joint_limits_deg: list[list[float]] | None = None
    mount: str = ""
    X_WC: Transform | None = None
    X_EO: Transform | None = None


@dataclass
class _ScenarioView:
    camera: _CameraView = field(default_factory=_CameraView)
    target: _TargetView = field(default_factory=_TargetView)
    robot: _RobotView | None = None


def shipped_eye_to_hand_path() -> Path:
    return Path(str(resources.files("drake_vs") / "scenarios" / "puma_eye_to_hand.yaml"))


def eye_to_hand_workcell(path: str | Path | None = None, points_O=None) -> Workcell:
    """The cell of an eye-to-hand scenario file (default: the shipped ``puma_eye_to_hand``).

    ``points_O`` (N x 3, m) replaces the scenario's target points (the planning simulations use
    a 6-point object).  The camera must be given by ``fx``/``fy``.
    """
    path = Path(path) if path is not None else shipped_eye_to_hand_path()
    try:
        view = yaml_load_typed(schema=_ScenarioView, filename=str(path), allow_yaml_with_no_schema=True)
    except (RuntimeError, ValueError, TypeError) as exc:
        raise WorkcellError(f"{path}: {exc}") from exc
    robot = view.robot
    if robot is None or robot.mount != EYE_TO_HAND:
        raise WorkcellError(f"{path}: robot.mount: planning needs an eye_to_hand robot section, "
                            f"got {None if robot is None else robot.mount!r}")
    for name in ("X_WC", "X_EO"):
        if getattr(robot, name) is None:
            raise WorkcellError(f"{path}: robot.{name}: required for an eye_to_hand cell")
    cam = view.camera
    if cam.fx is None or cam.fy is None:
        raise WorkcellError(f"{path}: camera.fx, camera.fy: the planner needs focal lengths in pixels")
    intrinsics = CameraIntrinsics(
        fx=cam.fx, fy=cam.fy, width=cam.width, height=cam.height,
        cx=(cam.width - 1) / 2.0 if cam.cx is None else cam.cx,
        cy=(cam.height - 1) / 2.0 if cam.cy is None else cam.cy)
    points = np.asarray(view.target.points if points_O is None else points_O, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 3:
        raise WorkcellError(f"{path}: target.points: need N >= 3 points of 3 coordinates, got shape {points.shape}")
    if len(robot.q_initial_deg) != 6:
        raise WorkcellError(f"{path}: robot.q_initial_deg: need 6 joint angles, got {len(robot.q_initial_deg)}")
    limits = None if robot.joint_limits_deg is None else np.radians(np.asarray(robot.joint_limits_deg, dtype=float))
    return Workcell(
        intrinsics=intrinsics,
        X_WC=robot.X_WC.GetDeterministicValue(),
        X_EO=robot.X_EO.GetDeterministicValue(),
        points_O=points,
        q_guess=np.radians(np.asarray(robot.q_initial_deg, dtype=float)),
        joint_limits=limits,
    )
