"""CameraOverlay: what it sends to Meshcat for given inputs, against poses composed with
Drake's RigidTransform (not the overlay's numpy), and its publish times in a simulation."""

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.systems.camera_overlay import CameraOverlay

K = CameraIntrinsics(fx=800.0, fy=800.0, cx=319.5, cy=239.5, width=640, height=480)
P_OP = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])


class RecordingMeshcat:
    """Duck-typed Meshcat that keeps the calls (transforms and properties by path and time)."""

    def __init__(self):
        self.transforms, self.properties, self.objects, self.lines = {}, {}, set(), {}

    def SetObject(self, path, shape, rgba=None):
        self.objects.add(path)

    def SetTransform(self, path, X, time_in_recording=None):
        self.transforms.setdefault(path, []).append((time_in_recording, X))

    def SetProperty(self, path, prop, value, time_in_recording=None):
        self.properties.setdefault((path, prop), []).append((time_in_recording, value))

    def SetLine(self, path, vertices, line_width=1.0, rgba=None):
        self.lines[path] = np.array(vertices)

    def SetLineSegments(self, path, start, end, line_width=1.0, rgba=None):
        self.lines[path] = (np.array(start), np.array(end))

    def Delete(self, path=""):
        self.lines.pop(path, None)


def pose_vector(X: RigidTransform) -> np.ndarray:
    q = X.rotation().ToQuaternion()
    return np.r_[q.w(), q.x(), q.y(), q.z(), X.translation()]


def fixed_overlay(meshcat, X_WC, X_WO, valid):
    overlay = CameraOverlay(meshcat, P_OP, K, period=0.04, frustum_depth=0.75)
    context = overlay.CreateDefaultContext()
    overlay.GetInputPort("camera_pose").FixValue(context, pose_vector(X_WC))
    overlay.GetInputPort("target_pose").FixValue(context, pose_vector(X_WO))
    overlay.GetInputPort("feature_valid").FixValue(context, valid)
    context.SetTime(1.25)
    return overlay, context


def test_transforms_rays_and_visibility_follow_the_inputs():
    X_WC = RigidTransform(RollPitchYaw(0.3, -0.2, 1.1), [0.2, -0.1, -0.9])
    X_WO = RigidTransform(RollPitchYaw(0.1, 0.05, -0.4), [0.05, 0.02, 0.1])
    valid = np.array([1.0, 0.0, 1.0, 1.0])
    meshcat = RecordingMeshcat()
    overlay, context = fixed_overlay(meshcat, X_WC, X_WO, valid)
    overlay.ForcedPublish(context)

    (t, X), = meshcat.transforms["/drake_vs/camera"]
    assert t == 1.25
    np.testing.assert_allclose(X.GetAsMatrix4(), X_WC.GetAsMatrix4(), atol=1e-12)
    (_, X), = meshcat.transforms["/drake_vs/target"]
    np.testing.assert_allclose(X.GetAsMatrix4(), X_WO.GetAsMatrix4(), atol=1e-12)
    for i, p_OP in enumerate(P_OP):
        p_WP = X_WO @ p_OP  # Drake's composition
        (_, shown), = meshcat.properties[(f"/drake_vs/rays/ray{i}", "visible")]
        assert shown == bool(valid[i])
        if not shown:
            assert f"/drake_vs/rays/ray{i}" not in meshcat.transforms
            continue
        (_, X_ray), = meshcat.transforms[f"/drake_vs/rays/ray{i}"]
        (_, scale), = meshcat.properties[(f"/drake_vs/rays/ray{i}", "scale")]
        # The unit segment (0,0,0)-(0,0,1), placed and scaled, must run from C's origin to P.
        tip = X_ray @ (np.array([0.0, 0.0, 1.0]) * scale)
        np.testing.assert_allclose(X_ray.translation(), X_WC.translation(), atol=1e-12)
        np.testing.assert_allclose(tip, p_WP, atol=1e-12)
        assert scale[:2] == [1.0, 1.0]


def test_frustum_reaches_the_image_corners_at_its_depth():
    meshcat = RecordingMeshcat()
    fixed_overlay(meshcat, RigidTransform(), RigidTransform(), np.ones(4))
    start, end = meshcat.lines["/drake_vs/camera/frustum"]
    corners = end[:, :4].T  # the four edges from the apex end at the corners
    np.testing.assert_allclose(start[:, :4], 0.0)
    np.testing.assert_allclose(corners[:, 2], 0.75)
    # Projected through K they land on the image's outer pixel borders.
    uv = corners[:, :2] / corners[:, 2:] @ np.diag([K.fx, K.fy]) + [K.cx, K.cy]
    np.testing.assert_allclose(uv, [[-0.5, -0.5], [639.5, -0.5], [639.5, 479.5], [-0.5, 479.5]], atol=1e-9)


def test_publishes_at_its_period_and_draws_the_path_in_a_simulation():
    meshcat = RecordingMeshcat()
    builder = DiagramBuilder()
    overlay = builder.AddSystem(CameraOverlay(meshcat, P_OP, K, period=0.1, frustum_depth=0.5))
    pose = builder.AddSystem(ConstantVectorSource(pose_vector(RigidTransform([0.0, 0.0, -0.5]))))
    builder.Connect(pose.get_output_port(), overlay.GetInputPort("camera_pose"))
    builder.Connect(pose.get_output_port(), overlay.GetInputPort("target_pose"))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.35)
    times = [t for t, _ in meshcat.transforms["/drake_vs/camera"]]
    np.testing.assert_allclose(times, [0.0, 0.1, 0.2, 0.3], atol=1e-12)
    assert meshcat.lines["/drake_vs/path"].shape == (3, 4)  # one vertex per publish
    simulator.Initialize()  # a new run restarts the path
    assert "/drake_vs/path" not in meshcat.lines


def test_real_meshcat_gets_the_paths():
    meshcat = Meshcat()
    overlay, context = fixed_overlay(meshcat, RigidTransform([0, 0, -1.0]), RigidTransform(), np.ones(4))
    overlay.ForcedPublish(context)
    for path in ("camera/triad/z", "camera/frustum", "target/point3", "rays/ray0"):
        assert meshcat.HasPath(f"/drake_vs/{path}"), path


def test_unconnected_validity_means_every_ray_shown():
    meshcat = RecordingMeshcat()
    overlay = CameraOverlay(meshcat, P_OP, K, period=0.04, frustum_depth=0.75)
    context = overlay.CreateDefaultContext()
    overlay.GetInputPort("camera_pose").FixValue(context, pose_vector(RigidTransform([0, 0, -1.0])))
    overlay.GetInputPort("target_pose").FixValue(context, pose_vector(RigidTransform()))
    overlay.ForcedPublish(context)
    assert all(meshcat.properties[(f"/drake_vs/rays/ray{i}", "visible")][0][1] for i in range(4))


def test_quaternion_inputs_are_normalized():
    meshcat = RecordingMeshcat()
    X_WC = RigidTransform(Quaternion(np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2])),
                          [0.1, 0.2, -0.8])
    overlay, context = fixed_overlay(meshcat, X_WC, RigidTransform(), np.ones(4))
    pose = pose_vector(X_WC)
    pose[:4] *= 3.0  # not unit: the overlay normalizes, as the camera systems do
    overlay.GetInputPort("camera_pose").FixValue(context, pose)
    overlay.ForcedPublish(context)
    (_, X), = meshcat.transforms["/drake_vs/camera"]
    np.testing.assert_allclose(X.GetAsMatrix4(), X_WC.GetAsMatrix4(), atol=1e-12)
