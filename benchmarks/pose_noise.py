"""Accuracy (not speed) of the pose estimator under pixel noise, on the shipped targets.

Run:  python benchmarks/pose_noise.py [--sigma 0.1] [--trials 1000] [--seed 7]

For each target at the pose a shipped scenario servos it to (and at its start), Gaussian
noise of ``--sigma`` px on every pixel coordinate, ``--trials`` seeded draws: the RMS and
the largest position error (mm) and rotation error (mrad) of the estimate, with the
first-order prediction ``sigma^2 (J^T J)^-1`` of the RMS (tests/test_pose_estimation.py checks
the two agree within 20 %).
"""

from __future__ import annotations

import argparse

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.pose import PoseTarget, estimate_pose

K = CameraIntrinsics(800.0, 800.0, 319.5, 239.5, 640, 480)
SQUARE = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])
PUMA_OBJECT = np.array([[0.012, 0.022, 0.0], [-0.012, 0.022, 0.0], [0.0, 0.0, 0.0],
                        [-0.012, -0.022, 0.0], [0.012, -0.022, 0.0]])
BOX = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.05], [-0.1, 0.1, 0.0],
                [0.0, 0.05, -0.08], [0.03, -0.04, 0.1]])


def _rotation(theta_u_deg):
    tu = np.radians(theta_u_deg)
    return RotationMatrix(AngleAxis(np.linalg.norm(tu), tu / np.linalg.norm(tu)))


CASES = [
    ("square, tutorial4pts/rot180z goal (0, 0, 0.75) m", SQUARE, RigidTransform([0.0, 0.0, 0.75])),
    ("square, tutorial4pts start", SQUARE, RigidTransform(_rotation([10.0, -10.0, 50.0]), [0.15, -0.1, 1.0])),
    ("puma object, puma_eye_to_hand goal (0.3 m, facing)", PUMA_OBJECT,
     RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.0, 0.0, 0.3])),
    ("puma object, puma_eye_to_hand start", PUMA_OBJECT,
     RigidTransform(_rotation([8.0, -6.0, 25.0]) @ RotationMatrix.MakeXRotation(np.pi), [0.03, 0.02, 0.36])),
    ("box (6 non-coplanar) at 0.6 m", BOX, RigidTransform(_rotation([10.0, -10.0, 20.0]), [0.02, -0.01, 0.6])),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sigma", type=float, default=0.1)
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"pixel noise sigma = {args.sigma} px, {args.trials} trials, seed {args.seed}")
    for name, points, X_CO in CASES:
        target = PoseTarget(points)
        p_C = X_CO.multiply(points.T).T
        uv = K.normalized_to_pixel(p_C[:, :2] / p_C[:, 2:])
        exact = estimate_pose(uv, None, target, K)
        # Covariance of the body perturbation [dv; dtheta] (p -> exp(dtheta) p + dv); the position
        # error is dv + dtheta x p to first order.
        covariance = args.sigma**2 * np.linalg.inv(exact.jacobian.T @ exact.jacobian)
        x, y, z = X_CO.translation()
        A = np.hstack([np.eye(3), np.array([[0, z, -y], [-z, 0, x], [y, -x, 0]])])
        predicted_position = np.sqrt(np.trace(A @ covariance @ A.T))
        predicted_rotation = np.sqrt(np.trace(covariance[3:, 3:]))
        position, rotation, iterations, invalid = [], [], [], 0
        for _ in range(args.trials):
            estimate = estimate_pose(uv + rng.normal(scale=args.sigma, size=uv.shape), None, target, K)
            if not estimate.valid:
                invalid += 1
                continue
            iterations.append(estimate.iterations)
            position.append(np.linalg.norm(estimate.p_CO - X_CO.translation()))
            rotation.append(RotationMatrix(estimate.R_CO.T @ X_CO.rotation().matrix()).ToAngleAxis().angle())
        position, rotation = 1e3 * np.array(position), 1e3 * np.array(rotation)
        print(f"{name}:\n  position error RMS {np.sqrt((position**2).mean()):.3f} mm (max {position.max():.3f}; "
              f"predicted RMS {1e3 * predicted_position:.3f}), rotation error RMS "
              f"{np.sqrt((rotation**2).mean()):.3f} mrad (max {rotation.max():.3f}; predicted "
              f"{1e3 * predicted_rotation:.3f}); {invalid} invalid; Gauss-Newton iterations mean "
              f"{np.mean(iterations):.1f}, max {max(iterations)}")


if __name__ == "__main__":
    main()
