"""PointCamera on its own: projection against RigidTransform arithmetic."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.se3 import pose_vector_from_rigid_transform
from drake_vs.systems import PointCamera

from conftest import autodiff_and_finite_difference_jacobians, random_rotation

K = CameraIntrinsics(fx=800.0, fy=780.0, cx=319.5, cy=239.5, width=640, height=480, skew=1.0)


def test_outputs_match_rigid_transform_projection(rng):
    p_OP = rng.uniform(-0.1, 0.1, (5, 3))
    X_WO = RigidTransform(RotationMatrix(random_rotation(rng)), rng.normal(size=3))
    X_OC = RigidTransform(RotationMatrix(random_rotation(rng)) , [0, 0, 0]) @ RigidTransform([0.0, 0.0, -1.0])
    # Look at the target from 1 m along a random direction: the camera's z axis points at O.
    R_OC = X_OC.rotation()
    X_WC = X_WO @ RigidTransform(R_OC, R_OC.matrix() @ [0.0, 0.0, -1.0])
    camera = PointCamera(p_OP, K)
    context = camera.CreateDefaultContext()
    camera.GetInputPort("camera_pose").FixValue(context, pose_vector_from_rigid_transform(X_WC))
    camera.GetInputPort("target_pose").FixValue(context, pose_vector_from_rigid_transform(X_WO))
    p_CP = np.array([(X_WC.inverse() @ X_WO) @ p for p in p_OP])
    xy = p_CP[:, :2] / p_CP[:, 2:3]
    uv = (np.c_[xy, np.ones(5)] @ K.K.T)[:, :2]
    np.testing.assert_allclose(camera.GetOutputPort("features").Eval(context), xy.reshape(-1), atol=1e-12)
    np.testing.assert_allclose(camera.GetOutputPort("depths").Eval(context), p_CP[:, 2], atol=1e-12)
    np.testing.assert_allclose(camera.GetOutputPort("pixels").Eval(context), uv.reshape(-1), atol=1e-9)
    np.testing.assert_array_equal(camera.GetOutputPort("visible").Eval(context), np.ones(5))


def test_visibility_flags_points_outside_or_behind():
    # Camera at the world origin looking along +z; target frame = world.
    p_OP = np.array([[0.0, 0.0, 1.0],      # centre
                     [0.5, 0.0, 1.0],      # u = 719.5: outside (width 640)
                     [0.0, 0.0, -1.0],     # behind
                     [0.39, 0.3, 1.0]])    # u = 631.8, v = 473.5: inside
    camera = PointCamera(p_OP, K)
    context = camera.CreateDefaultContext()
    identity = [1.0, 0, 0, 0, 0, 0, 0]
    camera.camera_pose_input.FixValue(context, identity)
    camera.target_pose_input.FixValue(context, identity)
    np.testing.assert_array_equal(camera.visible_output.Eval(context), [1, 0, 0, 1])
    assert np.all(np.isfinite(camera.features_output.Eval(context)))
    depths = camera.depths_output.Eval(context)
    assert depths[2] == -1.0  # the true depth, so a monitor can say "behind the camera"


@pytest.mark.parametrize("python", [False, True], ids=["compiled", "python"])
def test_measurement_output_is_the_three_outputs_concatenated(python):
    """``measurement`` (written by the kernel straight into the output, or from the Python
    path's cache) is features, depths and visible, bit for bit, with points inside, outside and
    behind the camera and a believed-intrinsics map."""
    import contextlib

    from drake_vs import kernels

    p_OP = np.array([[0.0, 0.0, 1.0], [0.5, 0.0, 1.0], [0.0, 0.0, -1.0], [0.39, 0.3, 1.0], [0.1, -0.2, 2.0]])
    believed = CameraIntrinsics(fx=840.0, fy=760.0, cx=330.0, cy=230.0, width=640, height=480)
    with kernels.python_only() if python else contextlib.nullcontext():
        camera = PointCamera(p_OP, K, believed_intrinsics=believed)
    assert (camera._projector is None) == (python or kernels.native is None)
    context = camera.CreateDefaultContext()
    camera.GetInputPort("camera_pose").FixValue(context, [1.0, 0, 0, 0, 0.02, -0.01, 0.0])
    camera.GetInputPort("target_pose").FixValue(context, [0.99, 0.1, 0, 0, 0, 0, 0.1])
    expected = np.concatenate([camera.GetOutputPort(name).Eval(context) for name in ("features", "depths", "visible")])
    np.testing.assert_array_equal(camera.GetOutputPort("measurement").Eval(context), expected)
    assert 0.0 < expected[-5:].sum() < 5  # some points visible, some not


def test_autodiff_copy_agrees(rng):
    p_OP = rng.uniform(-0.1, 0.1, (4, 3))
    camera = PointCamera(p_OP, K)
    ad = camera.ToAutoDiffXd()
    pose_WC = [1.0, 0, 0, 0, 0.01, 0.02, -1.0]
    identity = [1.0, 0, 0, 0, 0, 0, 0]
    c1, c2 = camera.CreateDefaultContext(), ad.CreateDefaultContext()
    for system, context in ((camera, c1), (ad, c2)):
        system.GetInputPort("camera_pose").FixValue(context, pose_WC)
        system.GetInputPort("target_pose").FixValue(context, identity)
    f_ad = [v.value() for v in ad.GetOutputPort("features").Eval(c2)]
    np.testing.assert_allclose(f_ad, camera.features_output.Eval(c1), atol=1e-15)
    inputs = {"camera_pose": pose_WC, "target_pose": [0.9, 0.1, -0.3, 0.2, 0.05, -0.02, 0.1]}
    for output in ("features", "depths"):  # derivatives with respect to the camera pose vector
        J_ad, J_fd = autodiff_and_finite_difference_jacobians(camera, inputs, "camera_pose", output)
        np.testing.assert_allclose(J_ad, J_fd, atol=1e-8 * np.abs(J_fd).max())


def test_bad_points():
    with pytest.raises(ValueError, match="N x 3"):
        PointCamera(np.zeros((4, 2)), K)
