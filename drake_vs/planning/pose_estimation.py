"""The object's pose from its image, for demonstrations recorded without one (seed 001
section 6.4.1: "the pose of the object ... by employing the homography matrix").

A thin adapter on the project's pose estimator (:func:`drake_vs.pose.estimate_pose`: a planar
homography for a coplanar object, EPnP for 6 or more non-coplanar points, every P3P solution for
4 or 5, refined by Gauss-Newton on the pixel reprojection error), applied frame by frame with each frame warm-started from the previous
one's estimate (as a tracker does; the linear start when the warm one fails).
"""

from __future__ import annotations

import numpy as np

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.planning.demonstrations import Demonstration
from drake_vs.planning.preprocess import theta_u_of_rotations
from drake_vs.pose import PoseTarget, estimate_pose


class PoseEstimationError(ValueError):
    """The pose cannot be estimated from these points (names the frame and why)."""


def estimate_object_poses(pixels, points_O, intrinsics: CameraIntrinsics):
    """``(p_CO, R_CO)`` (K, 3), (K, 3, 3) of the object (points ``points_O``, N x 3 m in O) from
    its feature pixels (K, N, 2), every frame through ``intrinsics``.  Raises
    :class:`PoseEstimationError` naming the first frame whose estimate is invalid."""
    pixels = np.asarray(pixels, dtype=float)
    target = PoseTarget(np.asarray(points_O, dtype=float))
    p_CO, R_CO = np.empty((len(pixels), 3)), np.empty((len(pixels), 3, 3))
    previous = None
    for k, uv in enumerate(pixels):
        estimate = estimate_pose(uv, None, target, intrinsics, initial_pose=previous)
        if not estimate.valid:
            raise PoseEstimationError(f"frame {k}: the object's pose cannot be estimated from its features: "
                                      f"{estimate.reason}; give the pose columns in the demonstration file")
        p_CO[k], R_CO[k] = estimate.p_CO, estimate.R_CO
        previous = estimate.pose_CO
    return p_CO, R_CO


def with_estimated_poses(demonstrations: list[Demonstration], points_O, intrinsics: CameraIntrinsics
                         ) -> list[Demonstration]:
    """The demonstrations with ``p_CO``/``theta_u_CO`` estimated from their features where absent."""
    out = []
    for d in demonstrations:
        if d.has_pose:
            out.append(d)
            continue
        try:
            p_CO, R_CO = estimate_object_poses(d.features, points_O, intrinsics)
        except PoseEstimationError as exc:
            raise PoseEstimationError(f"{d.source}: {exc}") from None
        theta_u = theta_u_of_rotations(R_CO)
        out.append(Demonstration(t=d.t, features=d.features, p_CO=p_CO, theta_u_CO=theta_u, source=d.source))
    return out
