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


def test_feed_forward_at_a_knot_is_the_rate_of_the_step_it_starts(plan):
    """A law sampled at the knots gets step k's rate at t_k, even one ulp early (the exact
    derivative would give step k-1's there); the rate changes half-way between knots."""
    diagram = plan_trajectory_source(plan, units="pixels")
    px = plan.features.reshape(len(plan.t), -1)
    for k in range(len(plan.t) - 1):
        rate = (px[k + 1] - px[k]) / 0.1
        for t in (plan.t[k], np.nextafter(plan.t[k], -1.0), np.nextafter(plan.t[k], 1.0), plan.t[k] + 0.049):
            np.testing.assert_allclose(_outputs(diagram, t)["desired_feature_velocities"], rate, rtol=1e-12)
    for t in (np.nextafter(plan.t[-1], -1.0), plan.t[-1], plan.t[-1] + 1.0):
        np.testing.assert_array_equal(_outputs(diagram, t)["desired_feature_velocities"], 0.0)


def test_gain_schedule_validation():
    with pytest.raises(ValueError, match="switch_fraction must be in"):
        gain_schedule(1.0, switch_fraction=1.0)
    with pytest.raises(ValueError, match="units 'mm' is not one of"):
        from drake_vs.planning.trajectory import feature_trajectory
        feature_trajectory(None, units="mm")


def _track(plan, source, gains=(0.75, 0.1), period=1 / 30, extra=1.0):
    """Kinematic closed loop on the arm's exact kinematics: every control period the ideal
    camera measures s, the law v = L^+ (xi_dot - (lambda / T) e) with e = s - xi(t) gives the
    object twist, qdot = J_o^+ v is held over the period in 1 ms Euler steps.  The seed's
    lambda is read as a per-sample gain (lambda / T per second)."""
    from drake_vs.planning.kinematics import ObjectKinematics
    from drake_vs.planning.trajectory import feature_trajectory

    cell = plan.workcell
    kinematics = ObjectKinematics(cell.arm(), cell.intrinsics, cell.points_O)
    xi = feature_trajectory(plan, units="pixels", source=source)
    xi_dot = xi.derivative(1)
    q, errors, lowest_v = plan.q[0].copy(), [], np.inf
    for i in range(int(round((plan.duration + extra) / period))):
        t = min(i * period, plan.duration)
        state = kinematics.state(q)
        e = state.pixels.ravel() - xi.value(t).ravel()
        feed_forward = xi_dot.value(t).ravel() if i * period < plan.duration else 0.0
        gain = gains[0] if i * period < 0.8 * plan.duration else gains[1]
        v = np.linalg.pinv(state.interaction_matrix(cell.intrinsics)) @ (feed_forward - gain / period * e)
        qdot = np.linalg.pinv(state.J_o) @ v
        for _ in range(int(round(period / 1e-3))):
            q = q + 1e-3 * qdot
        errors.append(np.abs(e).max())
        lowest_v = min(lowest_v, state.pixels[:, 1].min())
    return np.array(errors), lowest_v


def test_the_plan_can_be_tracked_and_the_raw_reference_leaves_the_image():
    """Simulation 1 through the feed-forward law: tracking the plan stays in view and settles
    (measured: largest error 0.33 px, 0.014 px one second after the plan ends, lowest v
    9.53 px); tracking the raw
    Kalman reference instead takes features out of the image (lowest v -9.6 px)."""
    from drake_vs.planning.planner import make_plan
    from drake_vs.planning.synthetic import generate_demonstrations, simulation_1

    generated = generate_demonstrations(simulation_1())
    plan = make_plan(generated.demonstrations, workcell=generated.workcell)
    errors, lowest_v = _track(plan, "plan")
    assert errors.max() < 1.0 and errors[-1] < 0.05
    assert lowest_v > -0.5 + plan.config.image_margin_px - 0.5
    _, lowest_v_reference = _track(plan, "reference")
    assert lowest_v_reference < -0.5
