import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from drake_vs import se3

from conftest import expm_twist, homogeneous, random_rotation


def test_theta_u_round_trip_and_against_drake(rng):
    for _ in range(50):
        R = random_rotation(rng)
        tu = se3.theta_u_from_rotation_matrix(R)
        aa = RotationMatrix(R).ToAngleAxis()
        np.testing.assert_allclose(np.linalg.norm(tu), aa.angle(), atol=1e-12)
        np.testing.assert_allclose(tu, aa.angle() * aa.axis(), atol=1e-9)
        q = se3.quaternion_from_theta_u(tu)
        np.testing.assert_allclose(se3.rotation_matrix_from_quaternion(q), R, atol=1e-12)


def test_theta_u_near_zero_and_pi():
    tiny = np.array([1e-13, -2e-13, 3e-13])
    np.testing.assert_allclose(se3.theta_u_from_quaternion(se3.quaternion_from_theta_u(tiny)), tiny, atol=1e-25)
    R = RotationMatrix(AngleAxis(np.pi, [0, 0, 1])).matrix()
    np.testing.assert_allclose(np.abs(se3.theta_u_from_rotation_matrix(R)), [0, 0, np.pi], atol=1e-12)


def test_se3_exponential_matches_matrix_exponential(rng):
    for dt in (0.04, 1.0, 1e-9):
        for _ in range(20):
            twist = rng.normal(size=6) * rng.choice([1e-9, 1e-3, 1.0, 3.0])
            q, p = se3.se3_exp_pose_increment(twist, dt)
            T = expm_twist(twist, dt)
            np.testing.assert_allclose(se3.rotation_matrix_from_quaternion(np.array(q)), T[:3, :3], atol=1e-13)
            np.testing.assert_allclose(p, T[:3, 3], atol=1e-13)


def test_compose_pose_with_increment_matches_rigid_transform(rng):
    R = random_rotation(rng)
    X_WA = RigidTransform(RotationMatrix(R), rng.normal(size=3))
    twist = rng.normal(size=6)
    q, p = se3.se3_exp_pose_increment(twist, 0.3)
    pose_WB = se3.compose_pose_with_increment(se3.pose_vector_from_rigid_transform(X_WA), q, p)
    expected = X_WA.GetAsMatrix4() @ expm_twist(twist, 0.3)
    np.testing.assert_allclose(se3.rigid_transform_from_pose_vector(pose_WB).GetAsMatrix4(), expected, atol=1e-12)


def test_relative_pose_vectors_match_rigid_transform(rng):
    poses_A, poses_B, expected = [], [], []
    for _ in range(10):
        X_WA = RigidTransform(RotationMatrix(random_rotation(rng)), rng.normal(size=3))
        X_WB = RigidTransform(RotationMatrix(random_rotation(rng)), rng.normal(size=3))
        poses_A.append(se3.pose_vector_from_rigid_transform(X_WA))
        poses_B.append(se3.pose_vector_from_rigid_transform(X_WB))
        expected.append((X_WA.inverse() @ X_WB).GetAsMatrix4())
    rel = se3.relative_pose_vectors(np.array(poses_A), np.array(poses_B))
    for k in range(10):
        np.testing.assert_allclose(se3.rigid_transform_from_pose_vector(rel[k]).GetAsMatrix4(), expected[k], atol=1e-12)
        R, p = se3.relative_rotation_and_position(poses_A[k], poses_B[k])
        np.testing.assert_allclose(homogeneous(R, p), expected[k], atol=1e-12)


def test_twist_order_conversion_with_drake_spatial_velocity():
    twist = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    V = se3.spatial_velocity_from_twist(twist)
    np.testing.assert_array_equal(V.get_coeffs(), [4, 5, 6, 1, 2, 3])  # Drake: [w; v]
    np.testing.assert_array_equal(se3.twist_from_spatial_velocity(V), twist)


def test_twist_transformation_by_finite_differences(rng):
    """V_A = twist_transformation(X_AB) V_B for frames A, B rigidly attached."""
    X_AB = RigidTransform(RotationMatrix(random_rotation(rng)), rng.normal(size=3))
    T_AB = X_AB.GetAsMatrix4()
    twist_B = rng.normal(size=6)
    eps = 1e-6
    # Moving B by exp(eps twist_B) moves A (attached) by T_AB exp(eps twist_B^) T_AB^-1.
    dT_A = T_AB @ expm_twist(twist_B, eps) @ np.linalg.inv(T_AB)
    w_hat = (dT_A[:3, :3] - dT_A[:3, :3].T) / (2 * eps)
    twist_A = np.r_[dT_A[:3, 3] / eps, w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]]
    np.testing.assert_allclose(se3.twist_transformation(X_AB) @ twist_B, twist_A, atol=1e-5)


@pytest.mark.parametrize("angle", np.geomspace(1e-8, 1e-2, 25))
def test_se3_exponential_near_its_series_switch_matches_expm_to_rounding(angle, rng):
    """Small rotations a = |w dt| in [1e-8, 1e-2], on both sides of the series switch: the
    closed form keeps full precision (the direct (a - sin a)/a^3 lost ~5 digits at a = 1e-6)."""
    for _ in range(5):
        axis = rng.normal(size=3)
        twist = np.r_[rng.normal(size=3), angle * axis / np.linalg.norm(axis)]
        q, p = se3.se3_exp_pose_increment(twist, 1.0)
        T = expm_twist(twist, 1.0)
        np.testing.assert_allclose(se3.rotation_matrix_from_quaternion(np.array(q)), T[:3, :3], rtol=0, atol=2e-16)
        np.testing.assert_allclose(p, T[:3, 3], rtol=0, atol=4e-16 * np.linalg.norm(twist[:3]))
        assert abs(np.linalg.norm(q) - 1.0) < 4e-16


def test_theta_u_near_pi_with_random_axes(rng):
    """Rotations of pi - d about random axes, d from 1e-10 to 1e-3: the angle and the axis
    (up to its sign at exactly pi) come back to rounding."""
    for d in np.geomspace(1e-10, 1e-3, 15):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = np.pi - d
        R = RotationMatrix(AngleAxis(angle, axis)).matrix()
        tu = se3.theta_u_from_rotation_matrix(R)
        assert abs(np.linalg.norm(tu) - angle) < 1e-12
        np.testing.assert_allclose(tu / np.linalg.norm(tu), axis, atol=1e-8)
        np.testing.assert_allclose(se3.rotation_matrix_from_quaternion(se3.quaternion_from_theta_u(tu)), R, atol=1e-14)
