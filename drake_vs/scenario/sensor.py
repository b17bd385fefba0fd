"""``sensor``: where the features come from (ideal projection or a rendered camera), and
what the controller believes about the camera."""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass, field

import numpy as np

from drake_vs.intrinsics import CameraIntrinsics
from drake_vs.scenario.errors import Where
from drake_vs.scenario.ranges import Range, check_ranges
from drake_vs.scenario.yaml_text import short_repr
from drake_vs.target_model import model_path, read_target_model

SENSOR_KINDS = ("ideal", "rendered")

RANGES = {"pixel_noise": Range(0, 100, unit="px"), "noise_seed": Range(0, 2**63 - 1),
          "saved_frames": Range(0, 1)}
#: A believed focal length within a factor 1000 of the true one; a principal point off by at
#: most 1e5 px; a believed camera orientation off by at most 180 deg about each camera axis.
CALIBRATION_RANGES = {"fx_scale": Range(1e-3, 1e3), "fy_scale": Range(1e-3, 1e3),
                      "cx_offset": Range(-1e5, 1e5, unit="px"), "cy_offset": Range(-1e5, 1e5, unit="px"),
                      "extrinsic_rotation_deg": Range(-180, 180, unit="deg")}
DEPTH_SOURCES = ("image", "model")
#: The render engines a rendered camera can use (drake_vs.rendering builds them).
RENDERERS = ("vtk", "gl")


@dataclass
class CalibrationErrorConfig:
    """How what the controller believes about the camera differs from the truth.

    Intrinsics (any scenario): ``fx_believed = fx_scale * fx``, ``cx_believed = cx + cx_offset``
    (px), likewise y.

    Extrinsics (eye-to-hand arms only): ``extrinsic_rotation_deg = [rx, ry, rz]`` is a rotation
    vector r (degrees; its direction the axis, its norm the angle) expressed in the camera
    frame C (x right, y down, z along the optical axis).  The controller believes the camera
    to be at ``X_WC_believed = X_WC * Rot(r)``: at its true position, turned by r about its own
    centre.  The camera that projects or renders stays at ``robot.X_WC``; the differential IK
    (or the visual computed torque) maps the law's twist to the joints through the believed
    pose, so the arm realizes the commanded relative twist ``[v; w]`` turned into
    ``[R v; R w]`` (``R = Rot(r)``, believed-to-true).  The features and a pose estimate are
    measured in C itself, so they do not change."""

    fx_scale: float = 1.0
    fy_scale: float = 1.0
    cx_offset: float = 0.0
    cy_offset: float = 0.0
    extrinsic_rotation_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def is_none(self) -> bool:
        """No error of the intrinsics (the extrinsic one aside: see :meth:`has_extrinsic_error`)."""
        return (self.fx_scale, self.fy_scale, self.cx_offset, self.cy_offset) == (1.0, 1.0, 0.0, 0.0)

    def has_extrinsic_error(self) -> bool:
        return any(float(x) != 0.0 for x in self.extrinsic_rotation_deg)

    def extrinsic_rotation(self) -> np.ndarray:
        """``R = Rot(r)`` (3 x 3, believed camera frame to true camera frame), the identity when
        there is no extrinsic error."""
        if not self.has_extrinsic_error():
            return np.eye(3)
        from drake_vs.features.rotation import rotation_from_theta_u  # on use: start-up

        return rotation_from_theta_u(np.radians(np.asarray(self.extrinsic_rotation_deg, dtype=float)))

    def believed(self, K: CameraIntrinsics) -> CameraIntrinsics:
        """The believed intrinsics given the true ``K`` (``K`` itself when there is no error)."""
        if self.is_none():
            return K
        return CameraIntrinsics(fx=K.fx * self.fx_scale, fy=K.fy * self.fy_scale, cx=K.cx + self.cx_offset,
                                cy=K.cy + self.cy_offset, width=K.width, height=K.height, skew=K.skew)

    def validate(self, where: Where) -> None:
        for name in ("fx_scale", "fy_scale"):
            if not getattr(self, name) > 0:
                where.field(name).fail(f"must be positive, got {getattr(self, name)}")
        if len(self.extrinsic_rotation_deg) != 3:
            where.field("extrinsic_rotation_deg").fail(
                f"needs a rotation vector [rx, ry, rz] (deg, in the camera frame), got "
                f"{short_repr(self.extrinsic_rotation_deg)}")
        check_ranges(self, where, CALIBRATION_RANGES)
        angle = float(np.linalg.norm(self.extrinsic_rotation_deg))
        if angle > 180.0:
            where.field("extrinsic_rotation_deg").fail(
                f"a rotation of {angle:.6g} deg: give the same rotation with an angle of at most 180 deg")


@dataclass
class SensorConfig:
    """Where the features come from.

    Attributes:
        kind: ``ideal`` (the PointCamera's exact projection) or ``rendered`` (Drake's
            RgbdSensor with VTK, and the dot FeatureExtractor; arm scenarios).
        target_model: rendered: the target SDF in ``models/`` (its dots must sit at
            ``target.points``).
        pixel_noise: rendered: standard deviation (px) of Gaussian noise on each centroid.
        noise_seed: seed of that noise (a run is reproducible).
        calibration_error: the controller's belief about the intrinsics (and, eye-to-hand,
            about the camera's orientation in the world).
        depth_source: rendered: ``image`` (depths measured in the rendered depth image at each
            dot) or ``model`` (the true depths, as a pose estimate of the known target would
            give; skips rendering the depth image, about 3 ms a frame).
        renderer: rendered: Drake's render engine, ``vtk`` (RenderEngineVtk, headless) or
            ``gl`` (RenderEngineGl: needs an X display, e.g. Xvfb; see docs/rendering.md).
        latency: rendered: seconds from a frame to the command computed from it (the image
            processing time); 0 means the command of frame k comes one frame later.
        saved_frames: rendered: fractions of the run (0 = start, 1 = end) whose camera
            frames are saved with the detected and desired features drawn.
    """

    kind: str = "ideal"
    target_model: str | None = None
    pixel_noise: float = 0.0
    noise_seed: int = 0
    calibration_error: CalibrationErrorConfig = field(default_factory=CalibrationErrorConfig)
    depth_source: str = "image"
    renderer: str = "vtk"
    latency: float = 0.001
    saved_frames: list[float] = field(default_factory=lambda: [0.0, 0.5, 1.0])

    @property
    def rendered(self) -> bool:
        return self.kind == "rendered"

    def validate(self, where: Where, p_OP: np.ndarray, frame_period: float, resolved_rate_arm: bool) -> None:
        """``frame_period``: the controller's period; ``resolved_rate_arm``: the scenario has
        an arm with resolved-rate control (what a rendered camera needs)."""
        if self.kind not in SENSOR_KINDS:
            where.field("kind").fail(f"unknown sensor '{self.kind}'; expected 'ideal' or 'rendered'")
        self.calibration_error.validate(where.field("calibration_error"))
        if self.noise_seed < 0:
            where.field("noise_seed").fail(f"must be >= 0, got {self.noise_seed}")
        if self.depth_source not in DEPTH_SOURCES:
            where.field("depth_source").fail(f"unknown '{self.depth_source}'; expected 'image' or 'model'")
        if self.renderer not in RENDERERS:
            where.field("renderer").fail(f"unknown renderer '{self.renderer}'; expected 'vtk' or 'gl'")
        if not self.pixel_noise >= 0:
            where.field("pixel_noise").fail(f"must be >= 0 px, got {self.pixel_noise}")
        if any(not 0.0 <= f <= 1.0 for f in self.saved_frames):
            where.field("saved_frames").fail(f"fractions of the run must be in [0, 1], got {short_repr(self.saved_frames)}")
        check_ranges(self, where, RANGES)
        if not self.rendered:
            if self.pixel_noise > 0:
                where.field("pixel_noise").fail("pixel noise needs the rendered sensor (sensor.kind: rendered)")
            return
        if not resolved_rate_arm:
            where.field("kind").fail("the rendered camera needs an arm with resolved-rate control (a robot section)")
        if self.target_model is None:
            where.field("target_model").fail("the rendered camera needs a target model (an SDF in models/)")
        if not 0.0 <= self.latency < frame_period:
            where.field("latency").fail(f"must be in [0, controller.period = {frame_period:g}) s, got {self.latency}")
        path = model_path(self.target_model)
        if not path.is_file():
            where.field("target_model").fail(f"no model file {path}")
        model = read_target_model(path)
        if model.points.shape != p_OP.shape or not np.allclose(model.points, p_OP, atol=1e-9):
            Where(where.source, "target.points").fail(f"do not match the dots of {path.name}: {model.points.tolist()}")
