"""The compiled servo laws (kernels PoseLaw, PartitionedLaw) and relative pose against the Python ones.

The reference is ``drake_vs.features.servo_law`` (the twist, the condition, the reason) and the
feature set's ``error``, on random poses of random targets, for every compiled configuration:
pbvs with both translations (depth modes current and desired), hybrid in every depth mode and
reference point, the continuous and the exact-hold forms, saturated and not; the partitioned law
in every depth mode and pseudo-inverse, with lost points and degenerate images.  The twists and
errors must be the Python ones bit for bit when SciPy's BLAS is registered (the products NumPy
hands to BLAS go to the same dgemv), else within 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest

from drake_vs import kernels
from drake_vs.features import Goal, Measurement, ServoParameters, feature_set_for, servo_law
from drake_vs.features.base import FeatureUnavailable
from drake_vs.features.rotation import quaternion_from_theta_u
from drake_vs.systems.relative_pose import relative_pose_vector

native = kernels.active()
pytestmark = pytest.mark.skipif(native is None, reason="compiled kernels not built")
BIT_FOR_BIT = native is not None and native.uses_scipy_lapack()

N = 5
CONFIGURATIONS = [
    dict(law="pbvs"),
    dict(law="pbvs", depth_mode="desired"),
    dict(law="pbvs", pbvs_translation="target_in_camera"),
    dict(law="pbvs", pbvs_translation="target_in_camera", depth_mode="desired"),
    dict(law="pbvs", max_linear_speed=0.05, max_angular_speed=0.2),
    dict(law="pbvs", period=0.04, discretization="exact_hold"),
    dict(law="pbvs", pbvs_translation="target_in_camera", period=0.04, discretization="exact_hold"),
    dict(law="hybrid"),
    dict(law="hybrid", depth_mode="desired"),
    dict(law="hybrid", depth_mode="mean"),
    dict(law="hybrid", depth_mode="constant", constant_depth=0.8),
    dict(law="hybrid", reference_point=2),
    dict(law="hybrid", reference_point=[0.05, -0.02, 0.1]),
    dict(law="hybrid", period=0.04, discretization="exact_hold"),
    dict(law="hybrid", max_linear_speed=0.05),
]


def _random_pose(rng, depth=(0.6, 1.6), angle=2.5):
    axis = rng.normal(size=3)
    theta_u = rng.uniform(0.0, angle) * axis / np.linalg.norm(axis)
    q = quaternion_from_theta_u(theta_u) * rng.uniform(0.9, 1.1)  # the laws take any-norm quaternions
    return np.concatenate([q, [rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(*depth)]])


def _project(pose_CO, points):
    q = pose_CO[:4] / np.linalg.norm(pose_CO[:4])
    w, x, y, z = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    p_C = points @ R.T + pose_CO[4:]
    return (p_C[:, :2] / p_C[:, 2:]).reshape(-1), p_C[:, 2].copy()


def _cases(rng, count):
    for _ in range(count):
        points = rng.uniform(-0.1, 0.1, size=(N, 3))
        pose_CO, pose_DO = _random_pose(rng), _random_pose(rng, angle=rng.choice([0.0, 0.3, 3.1]))
        s, Z = _project(pose_CO, points)
        s_star, Z_star = _project(pose_DO, points)
        valid = None if rng.uniform() < 0.5 else (rng.uniform(size=N) > 0.2).astype(float)
        pose_valid = None if rng.uniform() < 0.7 else np.array([float(rng.uniform() > 0.3)])
        yield points, s, Z, s_star, Z_star, valid, pose_CO, pose_valid, pose_DO


def _python_law(parameters, points, s, Z, s_star, Z_star, valid, pose_CO, pose_valid, pose_DO):
    m = Measurement(s, Z, None if valid is None else valid > 0.5, pose_CO,
                    True if pose_valid is None else pose_valid[0] > 0.5)
    g = Goal(s_star, Z_star, pose_DO)
    twist, condition, reason = servo_law(parameters, m, g, points)
    try:
        if not m.pose_valid:
            raise FeatureUnavailable("the pose is not valid")
        fs = feature_set_for(parameters, m, g, points)
        error = fs.error(fs.value(m, g), fs.desired(g))
    except FeatureUnavailable:
        error = np.zeros(6)
    return twist, condition, reason, error


def _assert_equal(compiled, python, what):
    if BIT_FOR_BIT:
        np.testing.assert_array_equal(compiled, python, err_msg=what)
    else:
        np.testing.assert_allclose(compiled, python, rtol=1e-12, atol=1e-14, err_msg=what)


@pytest.mark.parametrize("configuration", CONFIGURATIONS, ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()))
def test_pose_law_matches_the_python_law(configuration):
    rng = np.random.default_rng(sum(map(ord, str(configuration))))
    parameters = ServoParameters(gain=0.7, **configuration)
    stopped = 0
    for points, s, Z, s_star, Z_star, valid, pose_CO, pose_valid, pose_DO in _cases(rng, 150):
        law = kernels.pose_law(N, parameters, points)
        twist, condition, reason, error = _python_law(parameters, points, s, Z, s_star, Z_star, valid, pose_CO,
                                                      pose_valid, pose_DO)
        k_twist, k_condition, k_reason = law(s, s_star, valid, pose_CO, pose_valid, pose_DO)
        _assert_equal(k_twist, twist, "twist")
        np.testing.assert_allclose(k_condition, condition, rtol=1e-12)
        assert (reason is None) == (k_reason == 0)
        if reason is not None:
            stopped += 1
            assert kernels.POSE_LAW_REASONS[k_reason] in reason, (reason, k_reason)
        out = np.full(6, np.nan)
        assert law.update(s, s_star, valid, pose_CO, pose_valid, pose_DO, out) == k_condition
        np.testing.assert_array_equal(out, k_twist)
        law.error_into(s, s_star, valid, pose_CO, pose_valid, pose_DO, out)
        _assert_equal(out, error, "error")
    assert stopped < 150  # the cases exercise the acting law, not only the stops


def test_configurations_without_a_compiled_form_stay_in_python():
    points = np.eye(4, 3)
    for configuration in (dict(law="pbvs", depth_mode="mean"), dict(law="pbvs", form="pseudo_inverse"),
                          dict(law="hybrid", pseudo_inverse="damped", damping=0.1), dict(law="partitioned"),
                          dict(law="ibvs")):
        assert kernels.pose_law(4, ServoParameters(**configuration), points) is None, configuration


def test_relative_pose_matches_the_python_one():
    rng = np.random.default_rng(7)
    out = np.empty(7)
    for _ in range(500):
        pose_WC, pose_WO = _random_pose(rng, angle=3.1), _random_pose(rng, angle=3.1)
        python = relative_pose_vector(pose_WC, pose_WO)
        np.testing.assert_array_equal(native.relative_pose_vector(pose_WC, pose_WO), python)
        native.relative_pose_vector_into(pose_WC, pose_WO, out)
        np.testing.assert_array_equal(out, python)


def test_bad_shapes_are_named():
    law = kernels.pose_law(N, ServoParameters(law="pbvs"), None)
    pose = np.array([1.0, 0, 0, 0, 0, 0, 1.0])
    with pytest.raises(ValueError, match="pose_CO: expected 7 values, got 6"):
        law(np.zeros(2 * N), np.zeros(2 * N), None, pose[:6], None, pose)
    with pytest.raises(ValueError, match="twist_out: must be a writable"):
        law.update(np.zeros(2 * N), np.zeros(2 * N), None, pose, None, pose, np.zeros(5))


PARTITIONED_CONFIGURATIONS = [
    dict(),
    dict(depth_mode="desired"),
    dict(depth_mode="mean"),
    dict(depth_mode="constant", constant_depth=0.9),
    dict(pseudo_inverse="damped", damping=0.05),
    dict(gain_wz=0.3, gain_vz=1.4, max_linear_speed=0.05, max_angular_speed=0.3),
]


@pytest.mark.parametrize("configuration", PARTITIONED_CONFIGURATIONS,
                         ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()) or "default")
def test_partitioned_law_matches_the_python_law(configuration):
    from drake_vs.systems.servo_controller import ServoController

    rng = np.random.default_rng(sum(map(ord, str(configuration))))
    parameters = ServoParameters(law="partitioned", gain=0.6, **configuration)
    law = kernels.partitioned_law(N, parameters)
    assert law is not None
    with kernels.python_only():
        python_controller = ServoController(N, parameters)
    reasons = set()
    for trial, (points, s, Z, s_star, Z_star, valid, *_) in enumerate(_cases(rng, 200)):
        if trial % 25 == 3:  # a desired image with collinear points
            s_star[1::2] = 0.3 * s_star[0::2] + 0.01
        if trial % 25 == 7:  # the current polygon flipped (mirror image)
            s[0::2] = -s[0::2]
        if trial % 19 == 5:
            Z[rng.integers(N)] = np.nan  # a missing depth drops the point
        m = Measurement(s, Z, None if valid is None else valid > 0.5)
        g = Goal(s_star, Z_star)
        twist, condition, reason = servo_law(parameters, m, g)
        k_twist, k_condition, k_reason = law(s, Z, s_star, Z_star, valid)
        _assert_equal(k_twist, twist, f"twist, trial {trial}")
        np.testing.assert_allclose(k_condition, condition, rtol=1e-12)
        assert (reason is None) == (k_reason == 0), (reason, k_reason)
        if reason is not None:
            assert kernels.PARTITIONED_LAW_REASONS[k_reason] in reason, (reason, k_reason)
        reasons.add(k_reason)
        out = np.full(2 * N + 2, np.nan)
        assert law.update(s, Z, s_star, Z_star, valid, out[:6].copy()) == k_condition
        law.error_into(s, Z, s_star, Z_star, valid, out)
        _assert_equal(out, python_controller.error_on(m, g), f"error, trial {trial}")
    assert {0, 1, 2, 3} <= reasons  # acting, too few points, collinear goal, flipped polygon


def test_partitioned_law_refuses_a_non_finite_matrix():
    law = kernels.partitioned_law(4, ServoParameters(law="partitioned"))
    s = np.array([-0.1, -0.1, 0.1, -0.1, 0.1, 0.1, -0.1, 0.1])
    Z = np.array([1.0, 1.0, 0.0, 1.0])  # a depth of 0: an infinite interaction entry
    with pytest.raises(np.linalg.LinAlgError, match="NaN or infinite"):
        law(s * 1.1, Z, s, np.ones(4), None)
