"""Preprocessing: the 3-point moving average, linear resampling, and twists from poses."""

import numpy as np

from drake_vs.planning.demonstrations import Demonstration
from drake_vs.planning.preprocess import align_demonstrations, moving_average_3, resample_linear
from drake_vs.se3 import theta_u_from_rotation_matrix


def test_moving_average_keeps_the_ends():
    x = np.array([0.0, 3.0, 0.0, 6.0, 1.0])
    np.testing.assert_allclose(moving_average_3(x), [0.0, 1.0, 3.0, 7.0 / 3.0, 1.0])


def test_resampling_is_exact_on_piecewise_linear_data():
    t = np.array([0.0, 0.5, 0.7, 2.0])
    values = np.column_stack([2 * t + 1, -t])
    out = resample_linear(t, values, 9)
    tau = np.linspace(0, 2, 9)
    np.testing.assert_allclose(out, np.column_stack([2 * tau + 1, -tau]), atol=1e-15)


def _constant_twist_demo(K, twist, dt=1 / 30):
    """A pose path under a constant twist [upsilon; omega] in C (rotation about the object's
    origin): p_k = p_0 + k dt upsilon, R_k = exp(k dt [omega]x) R_0."""
    upsilon, omega = np.asarray(twist[:3]), np.asarray(twist[3:])
    angle = np.linalg.norm(omega)
    axis = omega / angle
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    t = np.arange(K) * dt
    R = [np.eye(3) + np.sin(angle * s) * Kx + (1 - np.cos(angle * s)) * Kx @ Kx for s in t]
    return Demonstration(t=t, features=np.zeros((K, 3, 2)), p_CO=np.array([0, 0, 0.4]) + t[:, None] * upsilon,
                         theta_u_CO=np.array([theta_u_from_rotation_matrix(Rk) for Rk in R]))


def test_align_resamples_to_the_longest_and_recovers_a_constant_twist():
    twist = [0.05, -0.02, 0.01, 0.0, 0.45, 0.1]
    short, long = _constant_twist_demo(40, twist), _constant_twist_demo(61, twist)
    aligned = align_demonstrations([short, long], smooth=False)
    assert aligned.features.shape == (2, 61, 3, 2)
    np.testing.assert_allclose(aligned.t, np.arange(61) / 30.0, atol=1e-15)
    # The longest keeps its twist exactly; the short one is slowed to 61 samples (39/60 of it).
    np.testing.assert_allclose(aligned.twists[1], np.tile(twist, (61, 1)), atol=1e-9)
    np.testing.assert_allclose(aligned.twists[0], np.tile(np.array(twist) * 39 / 60, (61, 1)), atol=2e-5)


def test_orientations_near_half_a_turn_survive_the_theta_u_sign_flip():
    """An object facing the camera is rotated ~180 deg: its theta-u jumps between +pi u and
    -pi u from frame to frame; averaging must not mix the two."""
    from drake_vs.planning.synthetic import _rotations_about

    K = 9
    R = _rotations_about(np.array([0.0, 1.0, 0.0]), np.linspace(-0.02, 0.02, K)) @ np.diag([1.0, -1.0, -1.0])
    theta_u = np.array([theta_u_from_rotation_matrix(Rk) for Rk in R])
    # Ry(a) Rx(pi) is a half turn for every a (trace -1), so -theta_u is the same rotation:
    # a recorder may give either sign; alternate them.
    theta_u[1::2] *= -1.0
    demo = Demonstration(t=np.arange(K) / 30.0, features=np.zeros((K, 3, 2)), p_CO=np.zeros((K, 3)),
                         theta_u_CO=theta_u)
    aligned = align_demonstrations([demo], smooth=True)
    # a centred 3-point mean of rotations about y by a linear angle is the middle one
    np.testing.assert_allclose(aligned.R_CO[0], R, atol=1e-4)
    np.testing.assert_allclose(aligned.twists[0, :-1, 3:], np.tile([0.0, 0.04 / 8 * 30, 0.0], (K - 1, 1)), atol=1e-3)


def test_batched_theta_u_matches_the_projects_theta_u():
    from scipy.spatial.transform import Rotation

    from drake_vs.planning.preprocess import theta_u_of_rotations

    R = Rotation.random(50, random_state=4).as_matrix()
    R[0] = np.diag([1.0, -1.0, -1.0])            # a half turn
    R[1] = np.eye(3)
    expected = np.array([theta_u_from_rotation_matrix(Rk) for Rk in R])
    got = theta_u_of_rotations(R)
    np.testing.assert_allclose(np.abs(got[0]), np.abs(expected[0]), atol=1e-12)  # +-pi u at a half turn
    np.testing.assert_allclose(got[1:], expected[1:], atol=1e-12)
