"""Random non-coplanar targets and views for the pose estimator's wrong-minimum checks
(tests/test_pose_estimation.py and benchmarks/pose_minima.py).

A case is a target of k points drawn in a 0.2 m cube about O's origin (kept only when clearly
non-coplanar: the smallest principal spread at least ``min_flatness`` of the largest), seen
by the 640 x 480, f = 800 px camera from a uniformly random orientation, 0.4 to 1.2 m away,
every point at least 0.1 m in front of the camera and inside the image.  A wrong minimum is
judged against the Gauss-Newton refinement started from the true pose (the minimum nearest
the truth): an estimate whose reprojection RMS exceeds that reference's by more than
``WRONG_MINIMUM_RMS_MARGIN`` px ended in another, worse, local minimum.
"""

from __future__ import annotations

import numpy as np

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.pose.refine import refine_pose_python

K = CameraIntrinsics(800.0, 800.0, 319.5, 239.5, 640, 480)

#: px: an estimate this much above the reference RMS is in a worse minimum.
WRONG_MINIMUM_RMS_MARGIN = 1e-3


def _rotation(rng):
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def random_target(rng, k: int, min_flatness: float = 0.1) -> np.ndarray:
    """(k, 3) points in O (m), non-coplanar: sigma_3 / sigma_1 of the centred points >= min_flatness."""
    while True:
        points = rng.uniform(-0.1, 0.1, size=(k, 3))
        sigma = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
        if sigma[2] >= min_flatness * sigma[0]:
            return points


def random_view(rng, points, intrinsics: CameraIntrinsics = K):
    """``(R_CO, p_CO, uv)``: a random pose with every point in front (Z >= 0.1 m) and in the
    image, and the exact pixels (k, 2)."""
    while True:
        R = _rotation(rng)
        z = rng.uniform(0.4, 1.2)
        p = np.array([rng.uniform(-0.3, 0.3) * z, rng.uniform(-0.22, 0.22) * z, z])
        p_C = points @ R.T + p
        if p_C[:, 2].min() < 0.1:
            continue
        uv = intrinsics.normalized_to_pixel(p_C[:, :2] / p_C[:, 2:])
        if (uv >= 0).all() and (uv[:, 0] <= intrinsics.width).all() and (uv[:, 1] <= intrinsics.height).all():
            return R, p, uv


def pose_error(R_est, p_est, R, p):
    """(position error m, rotation error rad)."""
    M = R_est.T @ R
    sin = 0.5 * np.linalg.norm([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    return float(np.linalg.norm(p_est - p)), float(np.arctan2(sin, 0.5 * (np.trace(M) - 1.0)))


def reference_rms(R, p, points, uv, intrinsics: CameraIntrinsics = K) -> float:
    """RMS (px) of the Gauss-Newton refinement started from the true pose (the NumPy path)."""
    K2 = intrinsics.pixel_jacobian
    xy = (uv - [intrinsics.cx, intrinsics.cy]) @ np.linalg.inv(K2).T
    return refine_pose_python(R, p, points, xy, K2, 100).rms


def cases(seed: int, k: int, count: int, sigma: float):
    """``count`` cases ``(points, R_CO, p_CO, exact uv, noisy uv)`` (noise sigma px, seeded)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        points = random_target(rng, k)
        R, p, uv = random_view(rng, points)
        yield points, R, p, uv, uv + rng.normal(scale=sigma, size=uv.shape)
