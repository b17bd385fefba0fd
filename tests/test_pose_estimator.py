"""PoseEstimator on its own: pixels fixed by port name, the pose against the one that made the
pixels (Drake's RigidTransform), holding and warm starts when sampled, the reason output,
and AutoDiff derivatives against finite differences of the float estimate."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator, Simulator_
from servo_geometry import BOX, SQUARE, pose_vector, random_view

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.pose import PoseTarget, estimate_pose
from drake_vs.systems.pose_estimator import PoseEstimator

K = CameraIntrinsics(800.0, 800.0, 319.5, 239.5, 640, 480)


def _pixels(T_CO, points):
    """Pixels by Drake's RigidTransform and the intrinsics matrix."""
    p_C = RigidTransform(T_CO).multiply(points.T).T
    uvw = p_C @ K.K.T
    return (uvw[:, :2] / uvw[:, 2:]).reshape(-1)


@pytest.mark.parametrize("points", [SQUARE, BOX], ids=["square", "box"])
def test_direct_feedthrough_estimate(rng, points):
    estimator = PoseEstimator(points, K)
    context = estimator.CreateDefaultContext()
    for _ in range(5):
        T_CO = random_view(rng, distance=0.7)
        estimator.GetInputPort("pixels").FixValue(context, _pixels(T_CO, points))
        np.testing.assert_allclose(estimator.GetOutputPort("pose_CO").Eval(context), pose_vector(T_CO), atol=1e-9)
        assert estimator.GetOutputPort("pose_valid").Eval(context)[0] == 1.0
        assert estimator.GetOutputPort("reprojection_rms").Eval(context)[0] < 1e-9
        assert estimator.GetOutputPort("estimate_reason").Eval(context) == ""


def test_invalid_estimate_reports_its_reason(rng):
    estimator = PoseEstimator(SQUARE, K)
    context = estimator.CreateDefaultContext()
    estimator.GetInputPort("pixels").FixValue(context, _pixels(random_view(rng), SQUARE))
    estimator.GetInputPort("valid").FixValue(context, [1.0, 0.0, 1.0, 1.0])
    assert estimator.pose_valid_output.Eval(context)[0] == 0.0
    assert estimator.reprojection_rms_output.Eval(context)[0] == np.inf
    assert np.isfinite(estimator.pose_output.Eval(context)).all()
    assert estimator.reason(context) == "3 usable points, a pose needs at least 4"


def test_sampled_estimate_is_held_and_warm_started(rng):
    estimator = PoseEstimator(BOX, K, period=0.1)
    simulator = Simulator(estimator)
    context = simulator.get_mutable_context()
    T_a, T_b = random_view(rng, distance=0.7), random_view(rng, distance=0.7)
    estimator.pixels_input.FixValue(context, _pixels(T_a, BOX))
    simulator.Initialize()
    np.testing.assert_allclose(estimator.pose_output.Eval(context), pose_vector(T_a), atol=1e-9)
    simulator.AdvanceTo(0.05)
    estimator.pixels_input.FixValue(context, _pixels(T_b, BOX))
    simulator.AdvanceTo(0.099)  # held until the next sample
    np.testing.assert_allclose(estimator.pose_output.Eval(context), pose_vector(T_a), atol=1e-9)
    simulator.AdvanceTo(0.1001)
    np.testing.assert_allclose(estimator.pose_output.Eval(context), pose_vector(T_b), atol=1e-9)
    # The sample warm-started from the held estimate: the same pose as a warm start gives.
    warm = estimate_pose(_pixels(T_b, BOX), None, PoseTarget(BOX), K, initial_pose=pose_vector(T_a))
    assert warm.start == "warm"
    np.testing.assert_allclose(estimator.pose_output.Eval(context), warm.pose_CO, atol=1e-15)
    # An invalid sample keeps the last valid pose and says why.
    estimator.valid_input.FixValue(context, [1, 1, 1, 0, 0, 0.0])
    simulator.AdvanceTo(0.2001)
    assert estimator.pose_valid_output.Eval(context)[0] == 0.0
    np.testing.assert_allclose(estimator.pose_output.Eval(context), pose_vector(T_b), atol=1e-9)
    assert estimator.reason(context).startswith("3 usable points")


@pytest.mark.parametrize("period", [0.0, 0.1])
def test_autodiff_derivatives_match_finite_differences(rng, period):
    """At exact pixels (zero residual) the AutoDiff step gives the implicit derivative."""
    estimator = PoseEstimator(BOX, K, period=period)
    ad = estimator.ToAutoDiffXd()
    context = ad.CreateDefaultContext()
    T_CO = random_view(rng, distance=0.7)
    uv = _pixels(T_CO, BOX)
    ad.GetInputPort("pixels").FixValue(context, InitializeAutoDiff(uv).reshape(-1))
    if period > 0:
        simulator = Simulator_[AutoDiffXd](ad, context)
        simulator.Initialize()
        context = simulator.get_context()
    pose = ad.GetOutputPort("pose_CO").Eval(context)
    np.testing.assert_allclose([v.value() for v in pose], pose_vector(T_CO), atol=1e-9)
    target, h = PoseTarget(BOX), 1e-5
    fd = np.column_stack([(estimate_pose(uv + h * e, None, target, K).pose_CO
                           - estimate_pose(uv - h * e, None, target, K).pose_CO) / (2 * h) for e in np.eye(len(uv))])
    np.testing.assert_allclose(ExtractGradient(pose), fd, atol=1e-8)


def test_bad_period():
    with pytest.raises(ValueError, match="period must be 0"):
        PoseEstimator(SQUARE, K, period=-1.0)
