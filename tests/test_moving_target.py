"""A moving target: the MovingTarget system, and IBVS's steady tracking error."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from drake_vs import Verdict, load_scenario, scenario_with, simulate
from drake_vs.interaction import interaction_matrix_from_features
from drake_vs.se3 import pose_vector_from_rigid_transform, rigid_transform_from_pose_vector
from drake_vs.systems.moving_target import MovingTarget

from conftest import expm_twist


def test_moving_target_pose_is_the_exponential_of_its_twist():
    X0 = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.5, -0.1, 1.0])
    twist = np.array([0.05, -0.02, 0.01, 0.1, 0.2, -0.3])
    target = MovingTarget(pose_vector_from_rigid_transform(X0), twist)
    context = target.CreateDefaultContext()
    for t in (0.0, 0.7, 3.0):
        context.SetTime(t)
        X = rigid_transform_from_pose_vector(target.GetOutputPort("target_pose").Eval(context))
        np.testing.assert_allclose(X.GetAsMatrix4(), X0.GetAsMatrix4() @ expm_twist(twist, t), atol=1e-12)


def test_ibvs_lags_a_translating_target_by_the_predicted_steady_error():
    """At steady state the camera moves with the target (v = u) and L_hat^+ e = -u / lambda, so
    e = -L u / lambda: a proportional law never catches up."""
    u = np.array([0.02, -0.01, 0.0])  # m/s; O is aligned with C at the goal, so also in C
    s = scenario_with(load_scenario("tutorial4pts"), **{
        "target.twist": [*u, 0.0, 0.0, 0.0], "controller.period": 0.0, "simulation.duration": 25.0,
        "simulation.log_period": 0.5})
    r = simulate(s)
    assert r.summary.verdict == Verdict.TIME_OUT  # never within the tolerance
    L = interaction_matrix_from_features(r.loop.desired_features, r.loop.desired_depths)
    predicted = -L @ np.r_[u, 0.0, 0.0, 0.0] / s.controller.gain
    np.testing.assert_allclose(r.log.error[-1], predicted, atol=0.03 * np.abs(predicted).max())
    np.testing.assert_allclose(r.log.twist[-1][:3], u, atol=1e-4)  # the camera keeps pace
    assert np.ptp(r.log.error_norm[-10:]) < 1e-3 * r.log.error_norm[-1]  # steady


def test_moving_target_is_rejected_for_arm_scenarios():
    from drake_vs.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="target.twist: a moving target is supported with the free camera"):
        scenario_with(load_scenario("puma_eye_in_hand"), **{"target.twist": [0.01, 0, 0, 0, 0, 0]})
