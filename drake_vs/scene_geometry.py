"""Geometry shared by the 3-D views of a run (plot.png's scene panels, Meshcat): camera
frustum corners, target points in the world, frame axes.  Plain numpy, no drawing.

Pose vectors are ``[q; p]`` (unit quaternion ``w, x, y, z`` then position, metres), as in the
run log (``pose_WC``, ``pose_WO``).  Camera frame C: z along the optical axis, x right, y down.
"""

from __future__ import annotations

import numpy as np

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.se3 import rotation_matrix_from_quaternion


def frustum_corners_C(intrinsics: CameraIntrinsics, depth: float) -> np.ndarray:
    """(4, 3) points ``p_CK`` (m, in C) where the rays through the image's four corners
    (pixel borders at -0.5 and width - 0.5, height - 0.5; clockwise from top-left) reach
    depth ``depth``."""
    w, h = intrinsics.width - 0.5, intrinsics.height - 0.5
    xy = intrinsics.pixel_to_normalized(np.array([[-0.5, -0.5], [w, -0.5], [w, h], [-0.5, h]]))
    return depth * np.column_stack([xy, np.ones(4)])


def transform(pose, p_AP) -> np.ndarray:
    """Points ``p_WP`` (N, 3) of points ``p_AP`` (N, 3) in a frame A at pose vector ``X_WA``."""
    pose = np.asarray(pose, dtype=float)
    return np.asarray(p_AP, dtype=float) @ rotation_matrix_from_quaternion(pose[:4]).T + pose[4:]


def frame_axes(pose, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Origin (3,) and the (3, 3) tips of the x, y, z axes (rows) of a frame at pose vector
    ``X_WA``, each axis ``length`` metres long."""
    pose = np.asarray(pose, dtype=float)
    return pose[4:].copy(), pose[4:] + length * rotation_matrix_from_quaternion(pose[:4]).T


def target_depth(pose_WC, pose_WO) -> float:
    """Depth of the target frame's origin O along the camera's optical axis (m)."""
    pose_WC = np.asarray(pose_WC, dtype=float)
    R_WC = rotation_matrix_from_quaternion(pose_WC[:4])
    return float(R_WC[:, 2] @ (np.asarray(pose_WO, dtype=float)[4:] - pose_WC[4:]))
