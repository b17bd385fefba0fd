"""CameraOverlay: draws the camera, its frustum, the target points, the rays to them and the
camera's path in Meshcat, for diagrams with or without a SceneGraph.

Meshcat paths (under ``prefix``, default ``/drake_vs``), all in the world frame W:

* ``camera``: frame C at ``X_WC`` (transform set at each publish), with children
  ``camera/triad/{x,y,z}`` (red, green, blue cylinders) and ``camera/frustum`` (line segments
  from C's origin to the image corners at ``frustum_depth``, and the image rectangle there);
* ``target``: frame O at ``X_WO``, with one sphere ``target/point<i>`` at each ``p_OP_i``;
* ``rays/ray<i>``: a unit segment along z, placed at C's origin with z towards point i and
  scaled by its distance (so it is animated by transform and ``scale`` alone, which Meshcat
  recordings keep); hidden while feature i is not valid;
* ``path``: the camera positions published so far (a polyline; geometry, so a recording shows
  the path as it was when the page was written).

Transforms and properties are sent with the context time as ``time_in_recording``, so a
Meshcat recording (``StartRecording`` / ``PublishRecording``) replays them.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.scene_geometry import frustum_corners_C, transform
from drake_vs.se3 import rigid_transform_from_pose_vector

TRIAD_COLORS = {"x": Rgba(0.9, 0.1, 0.1, 1), "y": Rgba(0.1, 0.8, 0.1, 1), "z": Rgba(0.1, 0.3, 0.95, 1)}
RAY_COLOR = Rgba(0.95, 0.6, 0.05, 1)
PATH_COLOR = Rgba(0.1, 0.45, 0.85, 1)
FRUSTUM_COLOR = Rgba(0.2, 0.2, 0.2, 1)
#: The live path is redrawn at each publish from at most this many vertices (decimated).
MAX_PATH_VERTICES = 2000


class CameraOverlay(LeafSystem):
    """Publishes the camera, frustum, target points, rays and camera path to a Meshcat.

    .. pydrake_system::

        name: CameraOverlay
        input_ports:
        - camera_pose
        - target_pose
        - feature_valid (optional)

    ``camera_pose`` and ``target_pose`` are pose vectors ``[q; p]`` of C and O in W (7);
    ``feature_valid`` (N, 1 = valid; all valid when unconnected) hides the rays of lost
    features.  Publishes every ``period`` seconds (from t = 0) and on ``ForcedPublish``; the
    path restarts at each initialization (the positions drawn are kept on the system, as
    Meshcat's own visualizer keeps what it sent: visualization, not state of the model).

    Args:
        meshcat: a ``pydrake.geometry.Meshcat``.
        p_OP: (N, 3) target points in O (m).
        intrinsics: the camera's, for the frustum.
        period: publish period (s); the controller's period, or the log period.
        frustum_depth: depth (m) at which the frustum is drawn (e.g. the desired depth).
        point_colors: (N, 3) uint8 colours of the target points (default orange).
        scale: size of the triad and spheres (m): the triad's axes are ``scale`` long.
    """

    def __init__(self, meshcat, p_OP, intrinsics: CameraIntrinsics, period: float, frustum_depth: float,
                 point_colors=None, scale: float = 0.05, prefix: str = "/drake_vs"):
        super().__init__()
        self.meshcat = meshcat
        self.prefix = prefix.rstrip("/")
        self.p_OP = np.array(p_OP, dtype=float).reshape(-1, 3)
        self.num_points = len(self.p_OP)
        self.camera_pose_input = self.DeclareVectorInputPort("camera_pose", BasicVector(7))
        self.target_pose_input = self.DeclareVectorInputPort("target_pose", BasicVector(7))
        self.feature_valid_input = self.DeclareVectorInputPort("feature_valid", BasicVector(self.num_points))
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)
        self.DeclareInitializationPublishEvent(lambda context: self.clear_path())
        self._path: list[np.ndarray] = []  # visualization only: the positions drawn so far
        #: Redraw the camera path at every frame (the live view); a replay turns it off and
        #: draws the whole path once (Meshcat records lines untimed: only the last one shows).
        self.draw_path_every_frame = True
        self._draw_static(intrinsics, frustum_depth, point_colors, scale)

    # ------------------------------------------------------------------ paths

    def path_of(self, name: str) -> str:
        """The Meshcat path of a part: ``camera``, ``target``, ``rays/ray0``, ``path``, ..."""
        return f"{self.prefix}/{name}"

    # ------------------------------------------------------------------ drawing

    def _draw_static(self, intrinsics, depth, point_colors, scale) -> None:
        m, path = self.meshcat, self.path_of
        radius = 0.04 * scale
        for axis, rotation in (("x", RotationMatrix.MakeYRotation(np.pi / 2)),
                               ("y", RotationMatrix.MakeXRotation(-np.pi / 2)), ("z", RotationMatrix())):
            m.SetObject(path(f"camera/triad/{axis}"), Cylinder(radius, scale), TRIAD_COLORS[axis])
            m.SetTransform(path(f"camera/triad/{axis}"), RigidTransform(rotation, rotation.col(2) * scale / 2))
        corners = frustum_corners_C(intrinsics, depth)
        start = np.vstack([np.zeros((4, 3)), corners])
        end = np.vstack([corners, np.roll(corners, -1, axis=0)])
        m.SetLineSegments(path("camera/frustum"), start.T, end.T, 1.0, FRUSTUM_COLOR)
        colors = np.full((self.num_points, 3), (240, 150, 20)) if point_colors is None else np.asarray(point_colors)
        for i, (p, c) in enumerate(zip(self.p_OP, colors)):
            m.SetObject(path(f"target/point{i}"), Sphere(0.3 * scale), Rgba(*(np.asarray(c[:3]) / 255.0), 1.0))
            m.SetTransform(path(f"target/point{i}"), RigidTransform(p))
        for i in range(self.num_points):
            m.SetLine(path(f"rays/ray{i}"), np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]]), 2.0, RAY_COLOR)

    def _publish(self, context) -> None:
        pose_WC = self.camera_pose_input.Eval(context)
        pose_WO = self.target_pose_input.Eval(context)
        valid = self.feature_valid_input.Eval(context) if self.feature_valid_input.HasValue(context) \
            else np.ones(self.num_points)
        self.draw(context.get_time(), pose_WC, pose_WO, valid)

    def draw(self, t: float, pose_WC, pose_WO, valid) -> None:
        """Send one frame at time ``t`` (also used to replay a log without a diagram)."""
        m, path = self.meshcat, self.path_of
        X_WC, X_WO = rigid_transform_from_pose_vector(pose_WC), rigid_transform_from_pose_vector(pose_WO)
        m.SetTransform(path("camera"), X_WC, t)
        m.SetTransform(path("target"), X_WO, t)
        p_WC = X_WC.translation()
        rays = transform(pose_WO, self.p_OP) - p_WC
        lengths = np.linalg.norm(rays, axis=1)
        for i, (ray, length) in enumerate(zip(rays, lengths)):
            name = path(f"rays/ray{i}")
            shown = bool(valid[i] > 0.5) and length > 1e-9
            if shown:
                m.SetTransform(name, RigidTransform(RotationMatrix.MakeFromOneVector(ray, 2), p_WC), t)
                m.SetProperty(name, "scale", [1.0, 1.0, float(length)], t)
            m.SetProperty(name, "visible", shown, t)
        self._path.append(np.array(p_WC))
        if self.draw_path_every_frame:
            self.draw_path(np.array(self._path))

    def draw_whole_path(self) -> None:
        """Draw the path through every position drawn so far (after frames drawn without it)."""
        self.draw_path(np.array(self._path))

    def clear_path(self) -> None:
        """Forget the positions drawn so far (at each simulator initialization)."""
        self._path.clear()
        self.meshcat.Delete(self.path_of("path"))

    def draw_path(self, points) -> None:
        """Draw the camera path through ``points`` (K, 3) in W (decimated to
        :data:`MAX_PATH_VERTICES`)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if len(points) > MAX_PATH_VERTICES:
            keep = np.unique(np.linspace(0, len(points) - 1, MAX_PATH_VERTICES).astype(int))
            points = points[keep]
        if len(points) >= 2:
            self.meshcat.SetLine(self.path_of("path"), points.T, 2.0, PATH_COLOR)

