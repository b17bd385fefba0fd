"""IbvsController on its own: fixed inputs by port name, outputs against NumPy references."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_vs.control_law import IbvsParameters
from drake_vs.interaction import interaction_matrix
from drake_vs.systems import IbvsController

from conftest import autodiff_and_finite_difference_jacobians


def _inputs(rng, n=4):
    s = rng.uniform(-0.3, 0.3, 2 * n)
    return dict(features=s, depths=rng.uniform(0.5, 2.0, n),
                desired_features=s + rng.normal(scale=0.05, size=2 * n), desired_depths=rng.uniform(0.5, 2.0, n))


def _fix(controller, context, inputs):
    for name, value in inputs.items():
        controller.GetInputPort(name).FixValue(context, value)


def _L(inputs, mode):
    L_cur = interaction_matrix(inputs["features"].reshape(-1, 2), inputs["depths"])
    L_des = interaction_matrix(inputs["desired_features"].reshape(-1, 2), inputs["desired_depths"])
    L_const = interaction_matrix(inputs["features"].reshape(-1, 2), np.full(len(inputs["depths"]), 0.9))
    return {"current": L_cur, "desired": L_des, "mean": 0.5 * (L_cur + L_des), "constant": L_const}[mode]


@pytest.mark.parametrize("mode", ["current", "desired", "mean", "constant"])
def test_continuous_law_against_numpy_pinv(rng, mode):
    inputs = _inputs(rng)
    controller = IbvsController(4, IbvsParameters(gain=0.8, depth_mode=mode, period=0.0, constant_depth=0.9))
    context = controller.CreateDefaultContext()
    _fix(controller, context, inputs)
    e = inputs["features"] - inputs["desired_features"]
    L = _L(inputs, mode)
    np.testing.assert_allclose(controller.GetOutputPort("camera_twist").Eval(context), -0.8 * np.linalg.pinv(L) @ e, atol=1e-12)
    np.testing.assert_allclose(controller.GetOutputPort("feature_error").Eval(context), e)
    assert controller.GetOutputPort("interaction_condition").Eval(context)[0] == pytest.approx(np.linalg.cond(L))


def test_sampled_law_holds_the_twist_between_samples(rng):
    inputs = _inputs(rng)
    controller = IbvsController(4, IbvsParameters(gain=0.5, period=0.1))
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    _fix(controller, context, inputs)
    simulator.Initialize()  # the initialization event samples at t = 0
    e = inputs["features"] - inputs["desired_features"]
    expected = -0.5 * np.linalg.pinv(_L(inputs, "current")) @ e
    np.testing.assert_allclose(controller.camera_twist_output.Eval(context), expected, atol=1e-12)
    simulator.AdvanceTo(0.05)  # past the periodic sample at t = 0
    # New measurements between samples do not change the held twist...
    changed = dict(inputs, features=inputs["features"] + 0.01)
    _fix(controller, context, changed)
    simulator.AdvanceTo(0.099)
    np.testing.assert_allclose(controller.camera_twist_output.Eval(context), expected, atol=1e-12)
    # ...until the next sample takes them (the update at t = 0.1 runs at the start of the step after it).
    simulator.AdvanceTo(0.1001)
    e2 = changed["features"] - changed["desired_features"]
    expected2 = -0.5 * np.linalg.pinv(_L(changed, "current")) @ e2
    np.testing.assert_allclose(controller.camera_twist_output.Eval(context), expected2, atol=1e-12)


def test_lost_features_are_dropped(rng):
    inputs = _inputs(rng, n=5)
    controller = IbvsController(5, IbvsParameters(gain=1.0, period=0.0))
    context = controller.CreateDefaultContext()
    _fix(controller, context, inputs)
    valid = np.array([1.0, 0.0, 1.0, 1.0, 1.0])
    controller.GetInputPort("feature_valid").FixValue(context, valid)
    keep = np.repeat(valid > 0, 2)
    e = (inputs["features"] - inputs["desired_features"])[keep]
    L = _L(inputs, "current")[keep]
    np.testing.assert_allclose(controller.camera_twist_output.Eval(context), -np.linalg.pinv(L) @ e, atol=1e-12)
    np.testing.assert_array_equal(controller.feature_error_output.Eval(context)[2:4], [0, 0])
    # Fewer than three valid features: the camera stops and the condition is inf.
    controller.GetInputPort("feature_valid").FixValue(context, [1.0, 0, 0, 0, 1.0])
    np.testing.assert_array_equal(controller.camera_twist_output.Eval(context), np.zeros(6))
    assert controller.interaction_condition_output.Eval(context)[0] == float("inf")


def test_saturation_and_damping_through_the_system(rng):
    inputs = _inputs(rng)
    params = IbvsParameters(gain=50.0, pseudo_inverse="damped", damping=0.1, max_linear_speed=0.05, period=0.0)
    controller = IbvsController(4, params)
    context = controller.CreateDefaultContext()
    _fix(controller, context, inputs)
    twist = controller.camera_twist_output.Eval(context)
    L = _L(inputs, "current")
    e = inputs["features"] - inputs["desired_features"]
    raw = -50.0 * np.linalg.solve(L.T @ L + 0.01 * np.eye(6), L.T @ e)
    scale = min(1.0, 0.05 / np.linalg.norm(raw[:3]))
    np.testing.assert_allclose(twist, raw * scale, atol=1e-12)
    assert np.linalg.norm(twist[:3]) == pytest.approx(min(0.05, np.linalg.norm(raw[:3])))


def test_autodiff_copy_agrees_in_value_and_derivatives(rng):
    inputs = _inputs(rng)
    controller = IbvsController(4, IbvsParameters(gain=0.5, period=0.0))
    ad = controller.ToAutoDiffXd()
    c1, c2 = controller.CreateDefaultContext(), ad.CreateDefaultContext()
    _fix(controller, c1, inputs)
    _fix(ad, c2, inputs)
    twist_ad = [v.value() for v in ad.GetOutputPort("camera_twist").Eval(c2)]
    np.testing.assert_allclose(twist_ad, controller.camera_twist_output.Eval(c1), atol=1e-12)
    for wrt in ("features", "depths"):  # d twist / d s and d twist / d Z: what Linearize uses
        J_ad, J_fd = autodiff_and_finite_difference_jacobians(controller, inputs, wrt, "camera_twist")
        np.testing.assert_allclose(J_ad, J_fd, atol=1e-7 * np.abs(J_fd).max())


@pytest.mark.parametrize("kwargs,match", [
    (dict(gain=0.0), "gain: must be positive"), (dict(gain=-1.0), "gain: must be positive"),
    (dict(gain=1.0, period=-0.1), "period"), (dict(gain=1.0, depth_mode="bogus"), "bogus"),
    (dict(gain=1.0, max_linear_speed=0.0), "max_linear_speed"),
    (dict(gain=1.0, depth_mode="constant"), "constant_depth"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        IbvsParameters(**kwargs)


def test_needs_three_points():
    with pytest.raises(ValueError, match="at least 3 points"):
        IbvsController(2, IbvsParameters(gain=1.0))
