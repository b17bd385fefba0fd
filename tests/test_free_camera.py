"""FreeCamera on its own: derivatives, integration and the exact hold against expm."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from drake_vs.se3 import pose_vector_from_rigid_transform, quaternion_from_rotation_matrix
from drake_vs.systems import FreeCamera

from conftest import autodiff_and_finite_difference_jacobians, expm_twist, random_rotation


def _pose_of(T):
    return np.r_[quaternion_from_rotation_matrix(T[:3, :3]), T[:3, 3]]


def _same_pose(a, b, atol):
    """Pose vectors equal up to the quaternion's sign."""
    sign = 1.0 if np.dot(a[:4], b[:4]) >= 0 else -1.0
    np.testing.assert_allclose(np.r_[sign * a[:4], a[4:]], b, atol=atol)


@pytest.fixture
def start(rng):
    X = RigidTransform(RotationMatrix(random_rotation(rng)), rng.normal(size=3))
    return X, pose_vector_from_rigid_transform(X), rng.normal(size=6)


def test_derivatives_are_those_of_the_exponential_map(start):
    X, pose, twist = start
    camera = FreeCamera(pose)
    context = camera.CreateDefaultContext()
    camera.camera_twist_input.FixValue(context, twist)
    xdot = camera.EvalTimeDerivatives(context).CopyToVector()
    h = 1e-6
    T0 = X.GetAsMatrix4()
    plus, minus = _pose_of(T0 @ expm_twist(twist, h)), _pose_of(T0 @ expm_twist(twist, -h))
    if np.dot(plus[:4], pose[:4]) < 0:
        plus[:4] *= -1
    if np.dot(minus[:4], pose[:4]) < 0:
        minus[:4] *= -1
    np.testing.assert_allclose(xdot, (plus - minus) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(camera.camera_pose_output.Eval(context), pose, atol=1e-15)


def test_integrated_pose_after_one_period_is_the_exponential(start):
    X, pose, twist = start
    camera = FreeCamera(pose)
    simulator = Simulator(camera)
    camera.camera_twist_input.FixValue(simulator.get_mutable_context(), twist)
    simulator.get_mutable_integrator().set_target_accuracy(1e-12)
    simulator.AdvanceTo(0.04)
    out = camera.camera_pose_output.Eval(simulator.get_context())
    _same_pose(out, _pose_of(X.GetAsMatrix4() @ expm_twist(twist, 0.04)), atol=1e-10)


def test_exact_hold_output_is_the_exponential_at_any_time(start):
    X, pose, twist = start
    camera = FreeCamera(pose, hold_period=0.04)
    simulator = Simulator(camera)
    context = simulator.get_mutable_context()
    camera.camera_twist_input.FixValue(context, twist)
    for t in (0.013, 0.04, 0.1, 0.37):
        simulator.AdvanceTo(t)
        _same_pose(camera.camera_pose_output.Eval(context), _pose_of(X.GetAsMatrix4() @ expm_twist(twist, t)), atol=1e-12)
    # Held state refreshed at the last sample instant.
    held = context.get_discrete_state(0).get_value()
    assert held[7] == pytest.approx(0.36)


def test_quaternion_norm_drift_is_corrected():
    camera = FreeCamera([1.0, 0, 0, 0, 0, 0, 0])
    context = camera.CreateDefaultContext()
    camera.camera_twist_input.FixValue(context, np.zeros(6))
    context.SetContinuousState([1.1, 0, 0, 0, 0, 0, 0])  # |q| > 1 after drift
    xdot = camera.EvalTimeDerivatives(context).CopyToVector()
    assert xdot[0] < 0  # pulled back towards |q| = 1
    np.testing.assert_allclose(camera.camera_pose_output.Eval(context)[:4], [1, 0, 0, 0])


def test_autodiff_copy_agrees(start):
    _, pose, twist = start
    camera = FreeCamera(pose).ToAutoDiffXd()
    context = camera.CreateDefaultContext()
    camera.get_input_port().FixValue(context, twist)
    xdot = np.array([v.value() for v in camera.EvalTimeDerivatives(context).CopyToVector()])
    ref = FreeCamera(pose)
    ref_context = ref.CreateDefaultContext()
    ref.camera_twist_input.FixValue(ref_context, twist)
    np.testing.assert_allclose(xdot, ref.EvalTimeDerivatives(ref_context).CopyToVector(), atol=1e-15)
    # Derivatives: of the ODE's right-hand side, and of the exact hold's pose 0.03 s into a period.
    J_ad, J_fd = autodiff_and_finite_difference_jacobians(
        ref, {"camera_twist": twist}, "camera_twist", lambda s, c: s.EvalTimeDerivatives(c).CopyToVector())
    np.testing.assert_allclose(J_ad, J_fd, atol=1e-9)
    J_ad, J_fd = autodiff_and_finite_difference_jacobians(
        FreeCamera(pose, hold_period=0.04), {"camera_twist": twist}, "camera_twist", "camera_pose", time=0.03)
    np.testing.assert_allclose(J_ad, J_fd, atol=1e-9)
    assert np.abs(J_fd).max() > 1e-3  # the pose does depend on the twist within the period


def test_bad_arguments():
    with pytest.raises(ValueError, match="7 entries"):
        FreeCamera([1.0, 0, 0])
    with pytest.raises(ValueError, match="hold_period"):
        FreeCamera([1.0, 0, 0, 0, 0, 0, 0], hold_period=0.0)
