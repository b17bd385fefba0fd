"""Meshcat for drake_vs runs: the live view of a simulation and the offline replay page.

Live (``drake-vs simulate SCENARIO --meshcat``): :func:`add_meshcat` is called on the loop's
``DiagramBuilder`` before ``Build``; it adds Drake's ``MeshcatVisualizer`` on the SceneGraph
(arm loops: the robot and the target model) and a :class:`CameraOverlay` (every loop: camera
frame and frustum, target points, rays to the features, camera path), both publishing at the
controller's rate, connected to the loop's :class:`~drake_vs.loops.ViewPorts`, which the
builders pass to their ``extend`` hook.

Replay (every run, :func:`write_replay`): a small diagram (the same robot and target model
when the run has an arm, and the overlay) is posed at every logged row and published into a
Meshcat recording; ``Meshcat.StaticHtml()`` then gives ``replay.html``, a self-contained page
(about 2.5 MB, the viewer's JavaScript included) that plays the run offline.  Replaying the log
costs nothing during the simulation, which is why every run can afford it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.systems.framework import DiagramBuilder

from drake_vs import puma560
from drake_vs.loops.protocol import ViewPorts
from drake_vs.scene_geometry import transform
from drake_vs.systems.camera_overlay import CameraOverlay
from drake_vs.target_model import add_target, model_path, read_target_model

#: Frames per second of the replay animation (Meshcat interpolates between keyframes).
REPLAY_FPS = 30.0


def start_meshcat() -> Meshcat:
    """A Meshcat server on the first free port from 7000 (its URL: ``meshcat.web_url()``)."""
    return Meshcat(MeshcatParams())


def add_meshcat(builder: DiagramBuilder, parts: ViewPorts, meshcat: Meshcat) -> CameraOverlay:
    """Add the live Meshcat view to a loop's builder (before ``Build``): Drake's
    MeshcatVisualizer on ``parts.scene_graph`` (if any) and a CameraOverlay named
    ``camera_overlay``, both publishing every ``parts.period``.  Returns the overlay."""
    if parts.scene_graph is not None:
        MeshcatVisualizer.AddToBuilder(builder, parts.scene_graph, meshcat,
                                       MeshcatVisualizerParams(publish_period=parts.period, role=Role.kIllustration))
    overlay = builder.AddNamedSystem("camera_overlay", _overlay(meshcat, parts))
    builder.Connect(parts.camera_pose, overlay.camera_pose_input)
    builder.Connect(parts.target_pose, overlay.target_pose_input)
    if parts.feature_valid is not None:
        builder.Connect(parts.feature_valid, overlay.feature_valid_input)
    return overlay


def _overlay(meshcat: Meshcat, parts: ViewPorts) -> CameraOverlay:
    extent = float(np.ptp(parts.p_OP, axis=0).max()) if len(parts.p_OP) > 1 else 0.1
    return CameraOverlay(meshcat, parts.p_OP, parts.intrinsics, parts.period, parts.frustum_depth,
                         point_colors=parts.point_colors, scale=max(0.25 * extent, 0.01))


# ---------------------------------------------------------------------------- replay


def write_replay(result, path: Path, meshcat: Meshcat | None = None) -> Path:
    """Write ``replay.html`` of a run: its log replayed into a Meshcat recording, saved with
    ``StaticHtml()`` (self-contained, opens offline).  ``result`` is a SimulationResult."""
    meshcat = meshcat if meshcat is not None else start_meshcat()
    log, loop = result.log, result.loop
    builder = DiagramBuilder()
    arm = loop.robot.arm if loop.robot is not None else None
    plant, model = _add_arm_scene(builder, loop, meshcat) if arm is not None else (None, None)
    colors = loop.rendered.extractor.dot_colors if loop.rendered is not None else None
    period = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 1.0
    depth = float(np.mean(loop.desired_depths)) if len(loop.desired_depths) else 0.5
    parts = ViewPorts(None, None, log.p_OP, loop.intrinsics, period, depth, point_colors=colors)
    overlay = builder.AddNamedSystem("camera_overlay", _overlay(meshcat, parts))
    overlay.draw_path_every_frame = False  # the path once, at the end (a line is not animated)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    overlay_context = overlay.GetMyMutableContextFromRoot(context)
    plant_context = plant.GetMyMutableContextFromRoot(context) if plant is not None else None
    q = _logged(log, "q", arm.num_joints) if arm is not None else None
    valid = _logged(log, "valid", log.num_points)
    if valid is None:
        valid = np.ones((len(log.t), log.num_points))
    meshcat.StartRecording(REPLAY_FPS, False)
    for k, t in enumerate(log.t):
        context.SetTime(float(t))
        overlay.camera_pose_input.FixValue(overlay_context, log.pose_WC[k])
        overlay.target_pose_input.FixValue(overlay_context, log.pose_WO[k])
        overlay.feature_valid_input.FixValue(overlay_context, valid[k])
        if plant_context is not None:
            plant.SetPositions(plant_context, model, q[k])
        diagram.ForcedPublish(context)
    overlay.draw_whole_path()
    meshcat.StopRecording()
    meshcat.PublishRecording()
    _aim_camera(meshcat, log)
    path = Path(path)
    path.write_text(meshcat.StaticHtml())
    return path


def _logged(log, prefix: str, n: int) -> np.ndarray | None:
    columns = [log.extra_columns.get(f"{prefix}{j}") for j in range(n)]
    return None if any(c is None for c in columns) else np.column_stack(columns)


def _add_arm_scene(builder: DiagramBuilder, loop, meshcat: Meshcat):
    """The run's robot (and target model, if rendered) in a plant of its own, with a
    MeshcatVisualizer (forced publishes only).  Returns the plant."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph  # an arm run only (start-up)

    from drake_vs.arm_model import add_arm_with_frames

    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    mount = loop.robot.arm.mount
    model, _, _ = add_arm_with_frames(plant, mount, loop.robot.arm.joint_limits)
    sensor = getattr(loop.scenario, "sensor", None)
    if sensor is not None and sensor.kind == "rendered" and sensor.target_model:
        parent = plant.world_frame() if mount.kind == "eye_in_hand" else puma560.flange_frame(plant, model)
        add_target(plant, read_target_model(model_path(sensor.target_model)), parent, mount.X_parent_O)
    plant.Finalize()
    MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration))
    return plant, model


def _aim_camera(meshcat: Meshcat, log) -> None:
    """Point the viewer at the middle of the camera path and the target, from far enough
    back to see both (Meshcat's default view looks at the world origin).  A log with no
    row (a run stopped before its first sample) keeps Meshcat's default view."""
    if len(log.t) == 0:
        return
    points = np.vstack([log.pose_WC[:, 4:], transform(log.pose_WO[-1], log.p_OP)])
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    size = max(float(np.ptp(points, axis=0).max()), 0.3)
    meshcat.SetCameraPose(centre + size * np.array([1.2, -1.6, 1.0]), centre)
