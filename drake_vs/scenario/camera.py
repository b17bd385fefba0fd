"""``camera``: the pinhole intrinsics of the true camera (the one that projects or renders)."""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass

from drake_vs.intrinsics import CameraIntrinsics, IntrinsicsError
from drake_vs.scenario.errors import ScenarioError, Where
from drake_vs.scenario.ranges import Range, check_ranges

#: What a real camera can have (image sizes up to 20k px, focal lengths 1 px to 1e6 px).
RANGES = {
    "width": Range(1, 20000, unit="px"), "height": Range(1, 20000, unit="px"),
    "fx": Range(1, 1e6, unit="px"), "fy": Range(1, 1e6, unit="px"),
    "focal_length": Range(1e-5, 10, unit="m"),
    "pixel_width": Range(1e-8, 1e-2, unit="m"), "pixel_height": Range(1e-8, 1e-2, unit="m"),
    "cx": Range(-1e5, 1e5, unit="px"), "cy": Range(-1e5, 1e5, unit="px"), "skew": Range(-1e5, 1e5, unit="px"),
}


@dataclass
class CameraConfig:
    """Pinhole intrinsics.  Give ``fx``/``fy`` (pixels) or ``focal_length`` with
    ``pixel_width``/``pixel_height`` (metres).  ``cx``/``cy`` default to the image centre
    ``((width-1)/2, (height-1)/2)``."""

    width: int = 640
    height: int = 480
    fx: float | None = None
    fy: float | None = None
    focal_length: float | None = None
    pixel_width: float | None = None
    pixel_height: float | None = None
    cx: float | None = None
    cy: float | None = None
    skew: float = 0.0

    def intrinsics(self, where: Where) -> CameraIntrinsics:
        """The intrinsics (errors name the ``camera.*`` field)."""
        try:
            if self.fx is not None or self.fy is not None:
                if self.focal_length is not None:
                    where.fail("give either fx/fy or focal_length with pixel sizes, not both")
                if self.fx is None or self.fy is None:
                    where.field("fx" if self.fx is None else "fy").fail("fx and fy go together")
                return CameraIntrinsics(
                    fx=self.fx, fy=self.fy,
                    cx=(self.width - 1) / 2.0 if self.cx is None else self.cx,
                    cy=(self.height - 1) / 2.0 if self.cy is None else self.cy,
                    width=self.width, height=self.height, skew=self.skew,
                )
            if self.focal_length is None or self.pixel_width is None:
                where.fail("needs fx and fy (pixels), or focal_length and pixel_width (metres)")
            return CameraIntrinsics.from_focal_length(
                self.focal_length, self.pixel_width,
                self.pixel_height if self.pixel_height is not None else self.pixel_width,
                self.width, self.height, self.cx, self.cy, self.skew,
            )
        except IntrinsicsError as exc:
            raise ScenarioError(f"{where.source}: {exc}") from exc

    def validate(self, where: Where) -> None:
        self.intrinsics(where)
        check_ranges(self, where, RANGES)
