"""The interaction matrix against finite differences of the projection under camera motion."""

import numpy as np
import pytest

from drake_vs.interaction import (
    analyze_interaction_matrix,
    interaction_matrix,
    interaction_matrix_from_features,
    interaction_matrix_pixels,
    point_interaction_matrices,
)
from drake_vs.intrinsics import CameraIntrinsics

from conftest import expm_twist


def features_after_camera_motion(p_CP, twist, dt):
    """Normalized features of static points after the camera moves by exp(dt twist^)."""
    T = expm_twist(twist, dt)  # X_C0C1
    T_inv = np.linalg.inv(T)
    p1 = p_CP @ T_inv[:3, :3].T + T_inv[:3, 3]
    return p1[:, :2] / p1[:, 2:3]


def test_point_interaction_matrix_by_finite_differences(rng):
    for _ in range(20):
        p_CP = np.c_[rng.uniform(-0.5, 0.5, (5, 2)), rng.uniform(0.4, 3.0, 5)]
        twist = rng.normal(size=6)
        xy, Z = p_CP[:, :2] / p_CP[:, 2:3], p_CP[:, 2]
        h = 1e-6
        sdot_fd = (features_after_camera_motion(p_CP, twist, h) - features_after_camera_motion(p_CP, twist, -h)) / (2 * h)
        L = interaction_matrix(xy, Z)
        np.testing.assert_allclose(L @ twist, sdot_fd.reshape(-1), rtol=1e-6, atol=1e-8)


def test_pixel_interaction_matrix_by_finite_differences(rng):
    K = CameraIntrinsics(fx=820.0, fy=780.0, cx=330.0, cy=250.0, width=640, height=480, skew=3.0)
    p_CP = np.c_[rng.uniform(-0.3, 0.3, (4, 2)), rng.uniform(0.5, 2.0, 4)]
    twist = rng.normal(size=6)
    h = 1e-6
    uv = lambda dt: K.normalized_to_pixel(features_after_camera_motion(p_CP, twist, dt))  # noqa: E731
    uvdot_fd = (uv(h) - uv(-h)) / (2 * h)
    L_px = interaction_matrix_pixels(K.normalized_to_pixel(p_CP[:, :2] / p_CP[:, 2:3]), p_CP[:, 2], K)
    np.testing.assert_allclose(L_px @ twist, uvdot_fd.reshape(-1), rtol=1e-6, atol=1e-5)


def test_stacking_orders_rows_point_by_point(rng):
    xy = rng.uniform(-0.3, 0.3, (4, 2))
    Z = rng.uniform(0.5, 2, 4)
    per_point = point_interaction_matrices(xy, Z)
    stacked = interaction_matrix(xy, Z)
    for i in range(4):
        np.testing.assert_array_equal(stacked[2 * i:2 * i + 2], per_point[i])
    np.testing.assert_array_equal(interaction_matrix_from_features(xy.reshape(-1), Z), stacked)
    # The textbook entries for one point (Chaumette & Hutchinson 2006, eq. 11).
    x, y, z = 0.1, -0.2, 2.0
    expected = [[-1 / z, 0, x / z, x * y, -(1 + x * x), y], [0, -1 / z, y / z, 1 + y * y, -x * y, -x]]
    np.testing.assert_allclose(interaction_matrix([[x, y]], [z]), expected)


def test_rank_condition_and_null_space(rng):
    xy = rng.uniform(-0.3, 0.3, (4, 2))
    a = analyze_interaction_matrix(interaction_matrix(xy, rng.uniform(0.5, 2, 4)))
    assert a.rank == 6 and a.null_space.shape == (6, 0) and a.left_null_space.shape == (8, 2)
    assert a.condition_number == pytest.approx(a.singular_values[0] / a.singular_values[-1])
    # Two points: rank 4, and the null space holds the twists that move neither.
    L2 = interaction_matrix(xy[:2], [1.0, 1.5])
    a2 = analyze_interaction_matrix(L2)
    assert a2.rank == 4 and a2.null_space.shape == (6, 2)
    assert a2.condition_number == pytest.approx(np.linalg.cond(L2))  # over its 4 singular values
    np.testing.assert_allclose(L2 @ a2.null_space, 0, atol=1e-12)
    # A point on the optical axis does not move under rotation about the axis.
    L_axis = interaction_matrix([[0.0, 0.0]], [1.0])
    np.testing.assert_allclose(L_axis @ [0, 0, 0, 0, 0, 1], 0)
    # Three collinear points at one depth: a known rank-deficient configuration.
    L_col = interaction_matrix([[-0.1, 0.0], [0.0, 0.0], [0.1, 0.0]], [1.0, 1.0, 1.0])
    assert analyze_interaction_matrix(L_col).rank < 6
