"""Test helpers for the servo laws: measurements of a target from a camera pose, computed with
Drake's and SciPy's rotations (independent of drake_vs.features)."""

import numpy as np
from pydrake.math import RotationMatrix

from drake_vs.features import Goal, Measurement

from conftest import expm_twist, homogeneous, random_rotation

SQUARE = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])
PUMA_OBJECT = np.array([[0.012, 0.022, 0.0], [-0.012, 0.022, 0.0], [0.0, 0.0, 0.0],
                        [-0.012, -0.022, 0.0], [0.012, -0.022, 0.0]])
#: A non-coplanar target: a square and two points off its plane.
BOX = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.05], [-0.1, 0.1, 0.0],
                [0.0, 0.05, -0.08], [0.03, -0.04, 0.1]])


def pose_vector(T) -> np.ndarray:
    """[qw, qx, qy, qz, px, py, pz] of a 4x4 pose, by Drake's RotationMatrix (w >= 0)."""
    q = RotationMatrix(T[:3, :3]).ToQuaternion().wxyz()
    q = q if q[0] >= 0 else -q
    return np.concatenate([q, T[:3, 3]])


def measure(T_CO, points_O, valid=None) -> Measurement:
    """Ideal features, depths and pose of a target seen from a camera (T_CO: 4x4 X_CO)."""
    p_C = points_O @ T_CO[:3, :3].T + T_CO[:3, 3]
    xy = p_C[:, :2] / p_C[:, 2:]
    return Measurement(xy.reshape(-1), p_C[:, 2].copy(), valid, pose_vector(T_CO))


def goal_of(T_DO, points_O) -> Goal:
    m = measure(T_DO, points_O)
    return Goal(m.features, m.depths, m.pose_CO)


def random_view(rng, distance=0.8, tilt=0.4):
    """A random X_CO with the target in front of the camera at about ``distance`` m."""
    R = random_rotation(rng)
    # Keep the rotation moderate so the target faces the camera: blend towards identity.
    axis_angle = RotationMatrix(R).ToAngleAxis()
    R = RotationMatrix(type(axis_angle)(tilt * axis_angle.angle() / np.pi, axis_angle.axis())).matrix()
    p = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), distance + rng.uniform(-0.1, 0.1)])
    return homogeneous(R, p)


def moved(T_CO, twist, dt):
    """X_CO after the camera moves with the body twist [v; w] for dt: exp(dt twist^)^-1 X_CO."""
    return np.linalg.inv(expm_twist(twist, dt)) @ T_CO
