"""Rendered cameras: Drake's RgbdSensor with the VTK render engine, built from the same
:class:`~drake_vs.intrinsics.CameraIntrinsics` as the ideal PointCamera.

The camera is described by Drake's ``CameraConfig`` (:func:`camera_config`), whose
``MakeCameras()`` gives the colour and depth render cameras.  We build the ``RgbdSensor`` from
them ourselves rather than with ``ApplyCameraConfig``, which always adds an LCM image publisher
(an image conversion and a publish per frame that nothing here reads).

Drake's camera frame is this project's (z forward, x right, y down), so the sensor body is
placed at the camera frame C (``X_PB = X_EC`` on the flange, or ``X_WC`` in the world) with
no extra rotation.

Drake's VTK renderer and CameraInfo: images rendered by ``RenderEngineVtk`` (pydrake 1.58) place
a point that ``CameraInfo``'s K projects to ``(u, v)`` on pixel ``(u - 0.5, v - 0.5)``, half a
pixel up-left of CameraInfo's documented convention (pixel centres at integer coordinates).
:func:`render_camera_info` builds the CameraInfo that compensates for it, so that rendered
images follow a :class:`~drake_vs.intrinsics.CameraIntrinsics` exactly.
"""

from __future__ import annotations

from pydrake.common.schema import Transform
from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams
from pydrake.math import RigidTransform
from pydrake.systems.sensors import CameraConfig, CameraInfo, RgbdSensor

from drake_vs.intrinsics import CameraIntrinsics

RENDERER = "vtk"

#: Offset (px, both axes) between Drake's CameraInfo pinhole model and where RenderEngineVtk
#: draws (pydrake 1.58, measured): rendered pixel index = K projection - VTK_PIXEL_OFFSET.
VTK_PIXEL_OFFSET = 0.5


def render_camera_info(intrinsics: CameraIntrinsics, pixel_offset: float = VTK_PIXEL_OFFSET) -> CameraInfo:
    """Drake ``CameraInfo`` for a render camera whose images follow ``intrinsics``.

    The principal point is shifted by ``pixel_offset`` (default: the measured RenderEngineVtk
    half-pixel offset) so that a point that ``intrinsics`` projects to ``(u, v)`` is rendered
    centred on column ``u``, row ``v``.  Pass ``pixel_offset=0`` for the CameraInfo with the same
    numbers as ``intrinsics``.

    Raises:
        ValueError: ``intrinsics`` has a skew (CameraInfo has none).
    """
    if intrinsics.skew != 0.0:
        raise ValueError(f"Drake's CameraInfo has no skew; the intrinsics have skew = {intrinsics.skew}")
    return CameraInfo(width=int(intrinsics.width), height=int(intrinsics.height),
                      focal_x=float(intrinsics.fx), focal_y=float(intrinsics.fy),
                      center_x=float(intrinsics.cx) + pixel_offset, center_y=float(intrinsics.cy) + pixel_offset)


def add_vtk_renderer(scene_graph, name: str = RENDERER) -> str:
    """Register a headless VTK render engine (software EGL; no display needed)."""
    if not scene_graph.HasRenderer(name):
        scene_graph.AddRenderer(name, MakeRenderEngineVtk(RenderEngineVtkParams()))
    return name


def camera_config(intrinsics: CameraIntrinsics, X_PC: RigidTransform, renderer: str = RENDERER, depth: bool = True,
                  fps: float = 30.0, near: float = 0.02, far: float = 10.0,
                  pixel_offset: float = VTK_PIXEL_OFFSET) -> CameraConfig:
    """Drake's ``CameraConfig`` of a camera with frame C at ``X_PC`` in its parent frame whose
    images follow ``intrinsics`` (the principal point shifted by ``pixel_offset``, see
    :func:`render_camera_info`); clipping and depth range ``[near, far]`` (m)."""
    info = render_camera_info(intrinsics, pixel_offset)
    return CameraConfig(
        width=info.width(), height=info.height(), focal=CameraConfig.FocalLength(x=info.focal_x(), y=info.focal_y()),
        center_x=info.center_x(), center_y=info.center_y(), clipping_near=near, clipping_far=far, z_near=near,
        z_far=far, X_PB=Transform(X_PC), renderer_name=renderer, renderer_class="RenderEngineVtk", fps=fps,
        rgb=True, depth=depth)


def make_rgbd_sensor(parent_frame_id, config: CameraConfig) -> RgbdSensor:
    """An RgbdSensor at ``config.X_PB`` in the geometry frame ``parent_frame_id`` with the
    config's colour and depth cameras."""
    color, depth = config.MakeCameras()
    return RgbdSensor(parent_frame_id, config.X_PB.GetDeterministicValue(), color, depth)
