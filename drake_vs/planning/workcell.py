"""The learning cell of seed 001 section 6.4.1: a world-fixed camera, an object held by the
Puma 560's gripper, and what the planner needs to know about them.

Frames (Drake monogram notation): W world (= the robot base B here), E flange (the seed's end
point e), C camera (fixed in W at ``X_WC``), O object (fixed to the flange at ``X_EO``).
``p_OP`` are the object's feature points in O (m).  Pixels follow
:mod:`drake_vs.intrinsics` (pixel centres at integers, the image spans -0.5 .. width - 0.5).

:func:`drake_vs.scenario.planning.planning_workcell` builds one from a typed scenario (camera,
``robot`` mount, joint angles and limits, target points); :func:`eye_to_hand_workcell` from a
scenario file or shipped name (default ``puma_eye_to_hand``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform

from drake_vs.arm_model import EYE_TO_HAND, ArmModel, Mount
from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.projection import project_points, transform_points

#: The shipped eye-to-hand scenario whose cell is the default.
DEFAULT_SCENARIO = "puma_eye_to_hand"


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


def eye_to_hand_workcell(scenario: str | Path | None = None, points_O=None) -> Workcell:
    """The cell of an eye-to-hand scenario (a file path or a shipped name; default the shipped
    ``puma_eye_to_hand``), built from the typed scenario by
    :func:`drake_vs.scenario.planning.planning_workcell`.

    ``points_O`` (N x 3, m) replaces the scenario's target points.  Errors are the scenario's
    (:class:`~drake_vs.scenario.ScenarioError`, naming the file and the field).
    """
    # Imported here: the scenario package imports this package's configuration types.
    from drake_vs.scenario import load_scenario
    from drake_vs.scenario.planning import planning_workcell

    cell = planning_workcell(load_scenario(DEFAULT_SCENARIO if scenario is None else scenario))
    return cell if points_O is None else cell.with_points(points_O)
