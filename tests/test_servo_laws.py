"""The laws as pure functions: closed forms against the generic -lambda L_hat^+ e, the exact-hold
form against the continuous one as T -> 0, and theta-u errors composed as rotations."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from servo_geometry import BOX, goal_of, measure, random_view

from drake_vs.features import Goal, HybridFeatures, Measurement, PoseFeatures, ServoParameters, servo_law
from drake_vs.features.pose import compose_theta_u_error

VARIANTS = [
    dict(law="pbvs"),
    dict(law="pbvs", pbvs_translation="target_in_camera"),
    dict(law="hybrid"),
    dict(law="hybrid", reference_point=3),
    dict(law="hybrid", reference_point=(0.02, -0.03, 0.01)),
]


@pytest.mark.parametrize("kwargs,mode", [(kwargs, mode) for kwargs in VARIANTS
                                         for mode in ("current", "desired", "mean", "constant")
                                         if not (mode == "constant" and kwargs["law"] == "pbvs")])
def test_closed_forms_equal_the_generic_law(rng, kwargs, mode):
    """(PBVS has no depth, so no constant mode.)"""
    extra = dict(constant_depth=0.8) if mode == "constant" else {}
    for _ in range(10):
        m, g = measure(random_view(rng), BOX), goal_of(random_view(rng, tilt=0.3), BOX)
        closed = servo_law(ServoParameters(gain=0.7, depth_mode=mode, **extra, **kwargs), m, g, BOX)
        generic = servo_law(ServoParameters(gain=0.7, depth_mode=mode, form="pseudo_inverse", **extra, **kwargs), m, g, BOX)
        np.testing.assert_allclose(closed[0], generic[0], atol=1e-13)
        assert closed[1] == pytest.approx(generic[1], rel=1e-10)


@pytest.mark.parametrize("kwargs", VARIANTS[:4])
def test_exact_hold_tends_to_the_continuous_law(rng, kwargs):
    m, g = measure(random_view(rng), BOX), goal_of(random_view(rng, tilt=0.3), BOX)
    continuous = servo_law(ServoParameters(gain=0.5, **kwargs), m, g, BOX)[0]
    gaps = [np.abs(servo_law(ServoParameters(gain=0.5, period=T, discretization="exact_hold", **kwargs), m, g, BOX)[0]
                   - continuous).max() for T in (0.04, 0.004)]
    assert gaps[0] > 1e-6 and gaps[1] < 0.2 * gaps[0]  # O(T): a tenth of the period, a tenth of the gap
    # The rotation part is the same as the continuous law's at any period.
    held = servo_law(ServoParameters(gain=0.5, period=0.04, discretization="exact_hold", **kwargs), m, g, BOX)[0]
    np.testing.assert_allclose(held[3:], continuous[3:], atol=1e-15)


def test_theta_u_errors_are_composed_as_rotations(rng):
    for _ in range(20):
        R, R_star = random_view(rng, tilt=1.0)[:3, :3], random_view(rng, tilt=1.0)[:3, :3]
        tu, tu_star = (RotationMatrix(M).ToAngleAxis() for M in (R, R_star))
        e = compose_theta_u_error(tu.angle() * tu.axis(), tu_star.angle() * tu_star.axis())
        expected = RotationMatrix(R_star.T @ R).ToAngleAxis()
        np.testing.assert_allclose(e, expected.angle() * expected.axis(), atol=1e-12)


def test_a_law_that_cannot_act_stops_with_its_reason(rng):
    m, g = measure(random_view(rng), BOX), goal_of(random_view(rng), BOX)
    no_pose = Measurement(m.features, m.depths)
    twist, condition, reason = servo_law(ServoParameters(law="pbvs"), no_pose, g)
    assert not twist.any() and condition == np.inf and "no pose_CO" in reason
    behind = Goal(g.features, g.depths, np.array([1.0, 0, 0, 0, 0, 0, -1.0]))
    reason = servo_law(ServoParameters(law="hybrid"), m, behind, BOX)[2]
    assert "not in front of the camera" in reason
    few = Measurement(m.features, m.depths, np.array([1, 1, 0, 0, 0, 0], dtype=bool))
    assert servo_law(ServoParameters(law="ibvs"), few, g)[2] == "2 usable points, the law needs at least 3"
    assert "at least 3 usable points" in servo_law(ServoParameters(law="partitioned"), few, g)[2]


def test_feature_sets_need_their_inputs():
    with pytest.raises(ValueError, match="needs the target points"):
        servo_law(ServoParameters(law="hybrid"), Measurement(np.zeros(8), np.ones(4), None, np.eye(1, 7)[0]),
                  Goal(np.zeros(8), np.ones(4), np.eye(1, 7)[0]))
    with pytest.raises(ValueError, match="index 9 is not a target point"):
        HybridFeatures.for_target(BOX, 9)
    with pytest.raises(ValueError, match=r"a point \[x, y, z\] in O"):
        HybridFeatures.for_target(BOX, (1.0, 2.0))
    assert PoseFeatures("target_in_camera").translation.value == "target_in_camera"


@pytest.mark.parametrize("mode", ["current", "desired", "mean", "constant"])
def test_the_ibvs_law_is_control_law_ibvs_twist_bit_for_bit(rng, mode):
    from drake_vs.control_law import ibvs_twist

    for _ in range(20):
        m, g = measure(random_view(rng), BOX), goal_of(random_view(rng), BOX)
        twist, condition, _ = servo_law(ServoParameters(gain=0.7, depth_mode=mode, constant_depth=0.9), m, g)
        expected, expected_condition = ibvs_twist(m.features, m.depths, g.features, g.depths, 0.7, mode,
                                                  constant_depth=0.9)
        np.testing.assert_array_equal(twist, expected)
        assert condition == expected_condition
