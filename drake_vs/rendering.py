"""Rendered cameras: Drake's RgbdSensor with the VTK (default) or GL render engine, built from the same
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
from pydrake.geometry import MakeRenderEngineGl, MakeRenderEngineVtk, RenderEngineGlParams, RenderEngineVtkParams
from pydrake.math import RigidTransform
from pydrake.systems.sensors import CameraConfig, CameraInfo, RgbdSensor

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.scenario.errors import ScenarioError
from drake_vs.scenario.sensor import RENDERERS  # the render engines sensor.renderer names

#: The default render engine.
RENDERER = "vtk"
#: Drake's class name of each engine (CameraConfig.renderer_class).
RENDERER_CLASSES = {"vtk": "RenderEngineVtk", "gl": "RenderEngineGl"}

#: Offset (px, both axes) between Drake's CameraInfo pinhole model and where RenderEngineVtk
#: draws (pydrake 1.58, measured): rendered pixel index = K projection - VTK_PIXEL_OFFSET.
VTK_PIXEL_OFFSET = 0.5
#: The same offset for RenderEngineGl (pydrake 1.58, measured in benchmarks/bench_renderers.py:
#: with it, GL's dot centroids are within 0.1 px of VTK's; without it, 0.4-0.7 px off).
GL_PIXEL_OFFSET = 0.5
PIXEL_OFFSETS = {"vtk": VTK_PIXEL_OFFSET, "gl": GL_PIXEL_OFFSET}


class RendererUnavailable(ScenarioError):
    """The scenario's render engine cannot be created here (RenderEngineGl without an X
    display); a ScenarioError, so the command line reports it as one (exit status 2)."""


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


def add_renderer(scene_graph, kind: str = RENDERER) -> str:
    """Register the render engine ``kind`` (``vtk`` or ``gl``) under the name ``kind``; returns
    the name.

    ``vtk`` is headless (VTK over EGL, no display).  ``gl`` is RenderEngineGl, which in pydrake
    1.58 opens an X display through GLX (it has no EGL backend): without ``DISPLAY`` it raises
    :class:`RendererUnavailable` saying how to run it under Xvfb.  Under X, one process should
    render with one of the two: a VTK (EGL) render before a GL one makes X fail the GLX
    context (``BadAccess``, the process exits), GL before VTK makes VTK's eglMakeCurrent fail.
    """
    if kind not in RENDERERS:
        raise ValueError(f"unknown renderer '{kind}'; expected one of {', '.join(RENDERERS)}")
    if scene_graph.HasRenderer(kind):
        return kind
    if kind == "vtk":
        engine = MakeRenderEngineVtk(RenderEngineVtkParams())
    else:
        try:
            engine = MakeRenderEngineGl(RenderEngineGlParams())
        except RuntimeError as error:
            raise RendererUnavailable(
                "sensor.renderer: gl needs an X display (pydrake's RenderEngineGl uses GLX; it has no "
                "headless EGL mode): run under Xvfb, e.g. `apt-get install xvfb` and "
                "`xvfb-run -a drake-vs simulate ...`, or use the headless default sensor.renderer: vtk. "
                f"Drake said: {error}") from error
    scene_graph.AddRenderer(kind, engine)
    return kind


def camera_config(intrinsics: CameraIntrinsics, X_PC: RigidTransform, renderer: str = RENDERER, depth: bool = True,
                  fps: float = 30.0, near: float = 0.02, far: float = 10.0,
                  pixel_offset: float | None = None) -> CameraConfig:
    """Drake's ``CameraConfig`` of a camera with frame C at ``X_PC`` in its parent frame whose
    images follow ``intrinsics`` (the principal point shifted by ``pixel_offset``, by default
    the measured offset of the engine, see :func:`render_camera_info`); clipping and depth range
    ``[near, far]`` (m); rendered by the engine :func:`add_renderer` registered as ``renderer``
    (``vtk`` or ``gl``)."""
    if pixel_offset is None:
        pixel_offset = PIXEL_OFFSETS[renderer]
    info = render_camera_info(intrinsics, pixel_offset)
    return CameraConfig(
        width=info.width(), height=info.height(), focal=CameraConfig.FocalLength(x=info.focal_x(), y=info.focal_y()),
        center_x=info.center_x(), center_y=info.center_y(), clipping_near=near, clipping_far=far, z_near=near,
        z_far=far, X_PB=Transform(X_PC), renderer_name=renderer, renderer_class=RENDERER_CLASSES[renderer], fps=fps,
        rgb=True, depth=depth)


def make_rgbd_sensor(parent_frame_id, config: CameraConfig) -> RgbdSensor:
    """An RgbdSensor at ``config.X_PB`` in the geometry frame ``parent_frame_id`` with the
    config's colour and depth cameras."""
    color, depth = config.MakeCameras()
    return RgbdSensor(parent_frame_id, config.X_PB.GetDeterministicValue(), color, depth)
