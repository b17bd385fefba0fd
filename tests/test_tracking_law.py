"""The tracking law with feed-forward ``v = L_hat^+ (xi_dot - lambda (s - xi))`` (seed 001 section
6.5) on IbvsController and ServoController: inputs fixed by port name, twists against references
computed another way (the interaction matrix written out here, NumPy's pinv, the closed-loop
error rate), and the regulating law kept bit for bit."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_vs.control_law import IbvsParameters, ibvs_twist
from drake_vs.features import ServoParameters
from drake_vs.systems import IbvsController
from drake_vs.systems.servo_controller import ServoController


def _interaction(s, Z):
    """The point interaction matrix written out row by row (Chaumette & Hutchinson 2006)."""
    rows = []
    for (x, y), z in zip(s.reshape(-1, 2), Z):
        rows.append([-1 / z, 0, x / z, x * y, -(1 + x * x), y])
        rows.append([0, -1 / z, y / z, 1 + y * y, -x * y, -x])
    return np.array(rows)


def _inputs(rng, n):
    s = rng.uniform(-0.3, 0.3, 2 * n)
    return dict(features=s, depths=rng.uniform(0.5, 2.0, n), desired_features=s + rng.normal(scale=0.05, size=2 * n),
                desired_depths=rng.uniform(0.5, 2.0, n), desired_feature_velocity=rng.normal(scale=0.2, size=2 * n),
                gain=np.array([rng.uniform(1.0, 25.0)]))


def _controllers(n, period=0.0, **kwargs):
    return (IbvsController(n, IbvsParameters(gain=0.5, period=period, **kwargs), tracking=True),
            ServoController(n, ServoParameters(law="ibvs", gain=0.5, period=period, **kwargs), tracking=True))


def _evaluate(system, inputs, names=("camera_twist", "feature_error", "interaction_condition")):
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    for name, value in inputs.items():
        system.GetInputPort(name).FixValue(context, value)
    simulator.Initialize()
    return [system.GetOutputPort(name).Eval(context).copy() for name in names]


@pytest.mark.parametrize("which", [0, 1])
def test_tracking_twist_against_numpy_pinv_of_the_written_out_matrix(rng, which):
    for n in (4, 6):
        controller = _controllers(n)[which]
        for _ in range(5):
            inputs = _inputs(rng, n)
            twist, error, _ = _evaluate(controller, inputs)
            e = inputs["features"] - inputs["desired_features"]
            L = _interaction(inputs["features"], inputs["depths"])
            expected = np.linalg.pinv(L) @ (inputs["desired_feature_velocity"] - inputs["gain"][0] * e)
            np.testing.assert_allclose(twist, expected, atol=1e-12)
            np.testing.assert_allclose(error, e, atol=0)


@pytest.mark.parametrize("which", [0, 1])
def test_with_three_points_the_error_rate_is_minus_lambda_e(rng, which):
    """Three points: L is square and invertible, so the law's twist makes the image error obey
    de/dt = L v - xi_dot = -lambda e exactly (the tracking law's purpose)."""
    controller = _controllers(3)[which]
    for _ in range(5):
        inputs = _inputs(rng, 3)
        twist = _evaluate(controller, inputs)[0]
        e = inputs["features"] - inputs["desired_features"]
        error_rate = _interaction(inputs["features"], inputs["depths"]) @ twist - inputs["desired_feature_velocity"]
        np.testing.assert_allclose(error_rate, -inputs["gain"][0] * e, atol=1e-10)


@pytest.mark.parametrize("period", [0.0, 0.04])
@pytest.mark.parametrize("kwargs", [{}, {"depth_mode": "mean"}, {"depth_mode": "desired"},
                                    {"pseudo_inverse": "damped", "damping": 0.05, "max_linear_speed": 0.02}])
def test_zero_feed_forward_at_the_constant_gain_is_the_regulating_law_bit_for_bit(rng, period, kwargs):
    n = 5
    regulating = (IbvsController(n, IbvsParameters(gain=0.5, period=period, **kwargs)),
                  ServoController(n, ServoParameters(law="ibvs", gain=0.5, period=period, **kwargs)))
    for trial in range(6):
        inputs = _inputs(rng, n)
        inputs["desired_feature_velocity"] = np.zeros(2 * n)
        inputs["gain"] = np.array([0.5])
        if trial % 2:
            inputs["feature_valid"] = (np.arange(n) != trial % n).astype(float)
        plain = {k: v for k, v in inputs.items() if k not in ("desired_feature_velocity", "gain")}
        for tracking, reference in zip(_controllers(n, period, **kwargs), regulating):
            for a, b in zip(_evaluate(tracking, inputs), _evaluate(reference, plain)):
                np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("which", [0, 1])
def test_lost_features_drop_their_feed_forward_rows(rng, which):
    n = 5
    controller = _controllers(n)[which]
    inputs = _inputs(rng, n)
    valid = np.array([1.0, 0.0, 1.0, 1.0, 1.0])
    twist = _evaluate(controller, dict(inputs, feature_valid=valid))[0]
    keep = np.repeat(valid > 0.5, 2)
    e = (inputs["features"] - inputs["desired_features"])[keep]
    L = _interaction(inputs["features"][keep], inputs["depths"][valid > 0.5])
    expected = np.linalg.pinv(L) @ (inputs["desired_feature_velocity"][keep] - inputs["gain"][0] * e)
    np.testing.assert_allclose(twist, expected, atol=1e-12)


def test_sampled_tracking_law_holds_the_sample_and_uses_the_gain_port(rng):
    n = 4
    for controller in _controllers(n, period=0.1):
        simulator = Simulator(controller)
        context = simulator.get_mutable_context()
        inputs = _inputs(rng, n)
        for name, value in inputs.items():
            controller.GetInputPort(name).FixValue(context, value)
        simulator.Initialize()
        e = inputs["features"] - inputs["desired_features"]
        L = _interaction(inputs["features"], inputs["depths"])
        expected = np.linalg.pinv(L) @ (inputs["desired_feature_velocity"] - inputs["gain"][0] * e)
        np.testing.assert_allclose(controller.camera_twist_output.Eval(context), expected, atol=1e-12)
        simulator.AdvanceTo(0.05)  # past the periodic sample at t = 0
        controller.GetInputPort("gain").FixValue(context, [100.0])  # between samples: held
        simulator.AdvanceTo(0.099)
        np.testing.assert_allclose(controller.camera_twist_output.Eval(context), expected, atol=1e-12)
        simulator.AdvanceTo(0.15)  # the sample at 0.1 uses the new gain
        twice = np.linalg.pinv(L) @ (inputs["desired_feature_velocity"] - 100.0 * e)
        np.testing.assert_allclose(controller.camera_twist_output.Eval(context), twice, atol=1e-10)


def test_regulating_controllers_keep_their_ports():
    for system in (IbvsController(4, IbvsParameters(gain=0.5)), ServoController(4, ServoParameters(gain=0.5))):
        assert not system.HasInputPort("desired_feature_velocity") and not system.HasInputPort("gain")
        assert system.num_input_ports() == 5
    for system in _controllers(4):
        assert system.HasInputPort("desired_feature_velocity") and system.HasInputPort("gain")
        assert system.GetInputPort("desired_feature_velocity").size() == 8


def test_tracking_is_for_point_ibvs_only():
    with pytest.raises(ValueError, match="tracking .* is defined for law ibvs only, got law pbvs"):
        ServoController(4, ServoParameters(law="pbvs", gain=0.5), tracking=True)


def test_the_tracking_controller_converts_to_autodiff(rng):
    from pydrake.autodiffutils import InitializeAutoDiff

    controller = _controllers(4)[0].ToAutoDiffXd()
    context = controller.CreateDefaultContext()
    inputs = _inputs(rng, 4)
    for name, value in inputs.items():
        port = controller.GetInputPort(name)
        port.FixValue(context, InitializeAutoDiff(value).ravel() if name == "features" else value.astype(object))
    twist = controller.GetOutputPort("camera_twist").Eval(context)
    values = np.array([t.value() for t in twist])
    reference = ibvs_twist(inputs["features"], inputs["depths"], inputs["desired_features"],
                           inputs["desired_depths"], inputs["gain"][0], feature_velocity=inputs["desired_feature_velocity"])[0]
    np.testing.assert_allclose(values, reference, atol=1e-12)
