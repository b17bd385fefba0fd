"""The plan as Drake trajectory sources: desired features, their rate (the feed-forward),
depths and the gain schedule, evaluated by port name."""

import numpy as np
import pytest

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.planning.planner import Plan
from drake_vs.planning.trajectory import gain_schedule, plan_trajectory_source
from drake_vs.planning.workcell import Workcell


@pytest.fixture
def plan():
    """A hand-made plan of 2 features over 5 steps of 0.1 s (no solver involved)."""
    from pydrake.math import RigidTransform

    rng = np.random.default_rng(3)
    K, n = 5, 2
    features = 300 + rng.normal(0, 40, (K, n, 2))
    intrinsics = CameraIntrinsics(fx=800, fy=810, cx=319.5, cy=239.5, width=640, height=480)
    cell = Workcell(intrinsics, RigidTransform(), RigidTransform(), np.zeros((n, 3)), np.zeros(6))
    zeros = np.zeros((K, 3))
    return Plan(t=np.arange(K) * 0.1, features=features, twists=np.zeros((K, 6)), p_CO=zeros, theta_u_CO=zeros,
                depths=0.3 + 0.01 * np.arange(K * n).reshape(K, n), q=np.zeros((K, 6)),
                reference_features=features + 5.0, reference_p_CO=zeros, reference_twists=np.zeros((K, 6)),
                workcell=cell)


def _outputs(diagram, t):
    context = diagram.CreateDefaultContext()
    context.SetTime(t)
    return {name: diagram.GetOutputPort(name).Eval(context)
            for name in ("desired_features", "desired_feature_velocities", "desired_depths", "gain")}


def test_features_and_feed_forward_in_normalized_units(plan):
    diagram = plan_trajectory_source(plan)
    K = plan.workcell.intrinsics
    xy = K.pixel_to_normalized(plan.features).reshape(len(plan.t), -1)
    for k in range(len(plan.t)):
        np.testing.assert_allclose(_outputs(diagram, plan.t[k])["desired_features"], xy[k], atol=1e-15)
    for k in range(len(plan.t) - 1):
        out = _outputs(diagram, plan.t[k] + 0.03)
        rate = (xy[k + 1] - xy[k]) / 0.1       # the step's own rate, held over [t_k, t_k+1)
        np.testing.assert_allclose(out["desired_feature_velocities"], rate, rtol=1e-12)
        np.testing.assert_allclose(out["desired_features"], xy[k] + 0.03 * rate, atol=1e-15)
    after = _outputs(diagram, 10.0)
    np.testing.assert_allclose(after["desired_features"], xy[-1], atol=1e-15)
    np.testing.assert_array_equal(after["desired_feature_velocities"], 0.0)


def test_pixels_reference_depths_and_gain(plan):
    diagram = plan_trajectory_source(plan, units="pixels", source="reference", gains=(0.75, 0.1))
    out = _outputs(diagram, 0.2)
    np.testing.assert_allclose(out["desired_features"], plan.reference_features[2].ravel(), atol=1e-12)
    np.testing.assert_allclose(out["desired_depths"], plan.depths[2], atol=1e-15)
    # the seed's schedule: 0.75 for the first 4/5 of the plan (0.32 s of 0.4 s), then 0.1
    assert _outputs(diagram, 0.319)["gain"][0] == 0.75
    assert _outputs(diagram, 0.321)["gain"][0] == 0.1
    assert _outputs(diagram, 5.0)["gain"][0] == 0.1
    assert diagram.get_name() == "PlanTrajectorySource"


def test_gain_schedule_validation():
    with pytest.raises(ValueError, match="switch_fraction must be in"):
        gain_schedule(1.0, switch_fraction=1.0)
    with pytest.raises(ValueError, match="units 'mm' is not one of"):
        from drake_vs.planning.trajectory import feature_trajectory
        feature_trajectory(None, units="mm")
