"""Pinhole camera intrinsics: the calibration matrix K and pixel <-> normalized coordinates.

Frames and units: the camera frame C has z along the optical axis, x right, y down.
Normalized (canonical, retinal) coordinates are ``x = X/Z, y = Y/Z`` of a point
``p_CP = (X, Y, Z)`` (dimensionless, f = 1).  Pixel coordinates follow

    u = fx x + skew y + cx,        v = fy y + cy,

i.e. ``[u, v, 1]^T = K [x, y, 1]^T`` with ``K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]]``.
Pixel centres sit at integer coordinates, so the image covers ``-0.5 <= u <= width - 0.5``
and ``-0.5 <= v <= height - 0.5`` (the convention of Drake's ``CameraInfo``, whose default
principal point is ``(width/2 - 0.5, height/2 - 0.5)``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class IntrinsicsError(ValueError):
    """Camera intrinsics that cannot describe a camera (non-positive focal length, ...)."""


@dataclass(frozen=True)
class CameraIntrinsics:
    """Intrinsics of a pinhole camera.

    Attributes:
        fx, fy: focal lengths in pixels (focal length / pixel width, / pixel height).
        cx, cy: principal point in pixels.
        width, height: image size in pixels.
        skew: the K[0, 1] entry in pixels (0 for rectangular pixels).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    skew: float = 0.0

    def __post_init__(self):
        for name in ("fx", "fy"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise IntrinsicsError(f"camera intrinsics: {name} must be a positive number of pixels, got {value}")
        for name in ("width", "height"):
            value = getattr(self, name)
            if int(value) != value or value <= 0:
                raise IntrinsicsError(f"camera intrinsics: {name} must be a positive integer, got {value}")
        for name in ("cx", "cy", "skew"):
            if not np.isfinite(getattr(self, name)):
                raise IntrinsicsError(f"camera intrinsics: {name} must be finite, got {getattr(self, name)}")

    @classmethod
    def from_focal_length(
        cls,
        focal_length: float,
        pixel_width: float,
        pixel_height: float,
        width: int,
        height: int,
        cx: float | None = None,
        cy: float | None = None,
        skew: float = 0.0,
    ) -> "CameraIntrinsics":
        """Intrinsics from a focal length and pixel size (same length unit, e.g. metres).

        ``fx = focal_length / pixel_width``, ``fy = focal_length / pixel_height``.  The
        principal point defaults to the image centre ``((width-1)/2, (height-1)/2)``.
        """
        if focal_length <= 0 or pixel_width <= 0 or pixel_height <= 0:
            raise IntrinsicsError(
                "camera intrinsics: focal_length, pixel_width and pixel_height must be positive, got "
                f"{focal_length}, {pixel_width}, {pixel_height}"
            )
        return cls(
            fx=focal_length / pixel_width,
            fy=focal_length / pixel_height,
            cx=(width - 1) / 2.0 if cx is None else cx,
            cy=(height - 1) / 2.0 if cy is None else cy,
            width=width,
            height=height,
            skew=skew,
        )

    @classmethod
    def from_fov_y(cls, fov_y_rad: float, width: int, height: int) -> "CameraIntrinsics":
        """Square-pixel intrinsics from a vertical field of view, as Drake's CameraInfo does."""
        fy = height / (2.0 * np.tan(0.5 * fov_y_rad))
        return cls(fx=fy, fy=fy, cx=width / 2.0 - 0.5, cy=height / 2.0 - 0.5, width=width, height=height)

    @property
    def K(self) -> np.ndarray:
        """The 3x3 calibration matrix."""
        return np.array([[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def pixel_jacobian(self) -> np.ndarray:
        """The 2x2 matrix ``d(u, v)/d(x, y) = [[fx, skew], [0, fy]]``."""
        return np.array([[self.fx, self.skew], [0.0, self.fy]])

    def normalized_to_pixel(self, xy) -> np.ndarray:
        """Pixel coordinates (N, 2) of normalized coordinates (N, 2)."""
        xy = np.asarray(xy, dtype=float)
        u = self.fx * xy[..., 0] + self.skew * xy[..., 1] + self.cx
        v = self.fy * xy[..., 1] + self.cy
        return np.stack([u, v], axis=-1)

    def pixel_to_normalized(self, uv) -> np.ndarray:
        """Normalized coordinates (N, 2) of pixel coordinates (N, 2) (inverse of K)."""
        uv = np.asarray(uv, dtype=float)
        y = (uv[..., 1] - self.cy) / self.fy
        x = (uv[..., 0] - self.cx - self.skew * y) / self.fx
        return np.stack([x, y], axis=-1)

    def in_image(self, uv, margin: float = 0.0) -> np.ndarray:
        """Boolean mask (N,): pixel coordinates inside the image, at least ``margin`` px from
        its border (the border is at -0.5 and width - 0.5; see the module docstring)."""
        uv = np.asarray(uv, dtype=float)
        u, v = uv[..., 0], uv[..., 1]
        lo = -0.5 + margin
        return (u >= lo) & (v >= lo) & (u <= self.width - 0.5 - margin) & (v <= self.height - 0.5 - margin)

    def scaled(self, factor: float) -> "CameraIntrinsics":
        """Intrinsics of the same camera at ``factor`` times the resolution."""
        return CameraIntrinsics(
            fx=self.fx * factor,
            fy=self.fy * factor,
            cx=(self.cx + 0.5) * factor - 0.5,
            cy=(self.cy + 0.5) * factor - 0.5,
            width=int(round(self.width * factor)),
            height=int(round(self.height * factor)),
            skew=self.skew * factor,
        )


class PixelMaps(NamedTuple):
    """The affine maps a point camera applies to normalized coordinates x (N x 2):

    * pixels ``uv = x @ K2_T + principal_point`` (``K2`` the 2 x 2 pixel Jacobian of the
      intrinsics);
    * visibility ``|(uv - uv_centre) * uv_inverse_half_size| <= 1``: the image bounds in pixels
      (see drake_vs.intrinsics) ``[-0.5, width - 0.5] x [-0.5, height - 0.5]``, less the margin;
    * what the controller believes: ``x_believed = x @ calibration_A_T + calibration_b``, from
      ``u = K2 x + c`` for both intrinsics (None without believed intrinsics).
    """

    K2_T: np.ndarray
    principal_point: np.ndarray
    uv_centre: np.ndarray
    uv_inverse_half_size: np.ndarray
    calibration_A_T: np.ndarray | None
    calibration_b: np.ndarray | None


def pixel_maps(intrinsics: CameraIntrinsics, image_margin: float,
               believed_intrinsics: CameraIntrinsics | None = None) -> PixelMaps:
    """The :class:`PixelMaps` of a camera with ``intrinsics``, an image margin (px) and,
    optionally, the intrinsics the controller believes."""
    K = intrinsics
    K2_T = K.pixel_jacobian.T.copy()
    principal_point = np.array([K.cx, K.cy])
    low = -0.5 + image_margin
    high = np.array([K.width - 0.5, K.height - 0.5]) - image_margin
    A_T = b = None
    if believed_intrinsics is not None:
        Kb2_inv = np.linalg.inv(believed_intrinsics.pixel_jacobian)
        A_T = (Kb2_inv @ K2_T.T).T.copy()
        b = Kb2_inv @ (principal_point - np.array([believed_intrinsics.cx, believed_intrinsics.cy]))
    return PixelMaps(K2_T, principal_point, 0.5 * (high + low), 2.0 / (high - low), A_T, b)
