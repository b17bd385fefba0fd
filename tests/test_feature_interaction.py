"""Every feature set's interaction matrix against finite differences of its values along random
camera twists (the camera moved by SciPy's matrix exponential), and the theta-u helpers
against Drake's rotations."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from servo_geometry import BOX, PUMA_OBJECT, SQUARE, goal_of, measure, moved, random_view

from drake_vs.features import HybridFeatures, PartitionedFeatures, PointFeatures, PoseFeatures
from drake_vs.features import rotation as rot

from conftest import random_rotation


def _fd_rate(feature_set, T_CO, points, goal, twist, h=1e-6):
    """Central difference of the feature values along a camera twist."""
    plus = feature_set.value(measure(moved(T_CO, twist, h), points), goal)
    minus = feature_set.value(measure(moved(T_CO, twist, -h), points), goal)
    return (plus - minus) / (2 * h)


SETS = {
    "points": lambda pts: PointFeatures(),
    "pbvs camera_in_desired": lambda pts: PoseFeatures("camera_in_desired"),
    "pbvs target_in_camera": lambda pts: PoseFeatures("target_in_camera"),
    "hybrid centroid": lambda pts: HybridFeatures.for_target(pts),
    "hybrid index 2": lambda pts: HybridFeatures.for_target(pts, 2),
    "hybrid point in O": lambda pts: HybridFeatures.for_target(pts, (0.02, -0.03, 0.01)),
}


@pytest.mark.parametrize("name", list(SETS) + ["partitioned"])
@pytest.mark.parametrize("points", [SQUARE, BOX, PUMA_OBJECT], ids=["square", "box", "puma_object"])
def test_interaction_matrix_matches_finite_differences(rng, name, points):
    for _ in range(5):
        T_CO, T_DO = random_view(rng), random_view(rng, tilt=0.3)
        goal = goal_of(T_DO, points)
        m = measure(T_CO, points)
        fs = PartitionedFeatures.for_goal(m, goal) if name == "partitioned" else SETS[name](points)
        s = fs.value(m, goal)
        L = fs.interaction(s, fs.depth(m, goal))
        for _ in range(3):
            twist = rng.normal(size=6) * np.array([0.1, 0.1, 0.1, 0.3, 0.3, 0.3])
            rate = _fd_rate(fs, T_CO, points, goal, twist)
            np.testing.assert_allclose(L @ twist, rate, atol=1e-7 * max(1.0, np.abs(rate).max()), err_msg=name)


def test_theta_u_helpers_against_drake(rng):
    for _ in range(30):
        R = random_rotation(rng)
        aa = RotationMatrix(R).ToAngleAxis()
        q = rot.quaternion_from_rotation_matrix(R)
        np.testing.assert_allclose(rot.rotation_from_quaternion(q), R, atol=1e-14)
        tu = rot.theta_u_from_quaternion(q)
        np.testing.assert_allclose(tu, aa.angle() * aa.axis(), atol=1e-12)
        np.testing.assert_allclose(rot.rotation_from_theta_u(tu), R, atol=1e-14)
        np.testing.assert_allclose(rot.quaternion_from_theta_u(tu), q, atol=1e-14)
        # L_thetau maps theta-u to itself; V^-1 inverts the SE(3) exponential's V.
        L = rot.theta_u_interaction(tu)
        np.testing.assert_allclose(L @ tu, tu, atol=1e-14)
        t = np.linalg.norm(tu)
        S = rot.skew3(tu)
        V = np.eye(3) + (1 - np.cos(t)) / t**2 * S + (t - np.sin(t)) / t**3 * S @ S
        np.testing.assert_allclose(rot.se3_left_jacobian_inverse(tu) @ V, np.eye(3), atol=1e-13)


def test_theta_u_interaction_is_the_rate_of_theta_u(rng):
    """d(theta u)/dt of R(t) = R exp(t [w]x) (w in the moving frame) equals L_thetau w, also in
    the small-angle series branch and near pi."""
    for angle in (1e-7, 3e-3, 0.5, 2.0, 3.1):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = rot.rotation_from_theta_u(angle * axis)
        w = rng.normal(size=3)
        h = 1e-7 * max(angle, 1e-2)
        tu_of = lambda dt: rot.theta_u_from_quaternion(rot.quaternion_from_rotation_matrix(R @ rot.rotation_from_theta_u(dt * w)))
        rate = (tu_of(h) - tu_of(-h)) / (2 * h)
        np.testing.assert_allclose(rot.theta_u_interaction(angle * axis) @ w, rate, atol=1e-6)


def test_theta_u_series_branches_are_continuous():
    """Both sides of the series switch (theta = 1e-2) agree with a longer series of
    c = (1 - (t/2) cot(t/2)) / t^2 = 1/12 + t^2/720 + t^4/30240 + t^6/1209600 + ..."""
    for t in (0.999e-2, 1.001e-2):
        tu = np.array([0.6 * t, 0.8 * t, 0.0])
        S = rot.skew3(tu)
        c = 1 / 12 + t**2 / 720 + t**4 / 30240 + t**6 / 1209600
        np.testing.assert_allclose(rot.theta_u_interaction(tu), np.eye(3) + 0.5 * S + c * S @ S, atol=1e-16)
