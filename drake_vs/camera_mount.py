"""Where the camera and the target are mounted on the arm: the constants and :class:`Mount`
(pose transforms only, no plant: the scenario's schema imports them; the arm model itself is
:mod:`drake_vs.arm_model`)."""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.math import RigidTransform

EYE_IN_HAND = "eye_in_hand"
EYE_TO_HAND = "eye_to_hand"
CAMERA_FRAME = "camera"
TARGET_FRAME = "target"


@dataclass(frozen=True)
class Mount:
    """Where the camera and the target are.  ``kind`` is eye_in_hand or eye_to_hand; for
    eye-in-hand ``X_parent_C = X_EC`` and ``X_parent_O = X_WO``; for eye-to-hand
    ``X_parent_C = X_WC`` and ``X_parent_O = X_EO``."""

    kind: str
    X_parent_C: RigidTransform
    X_parent_O: RigidTransform

    def __post_init__(self):
        if self.kind not in (EYE_IN_HAND, EYE_TO_HAND):
            raise ValueError(f"camera mount must be '{EYE_IN_HAND}' or '{EYE_TO_HAND}', got '{self.kind}'")
