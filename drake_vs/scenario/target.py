"""``target``: the points the camera sees, in the target frame O, and an optional motion."""

# No "from __future__ import annotations": yaml_load_typed reads the field types at run time.

from dataclasses import dataclass, field

import numpy as np

from drake_vs.control_law import MIN_FEATURES
from drake_vs.scenario.errors import Where
from drake_vs.scenario.ranges import Range, check_ranges
from drake_vs.scenario.yaml_text import short_repr

#: Target points within 10 km of the target frame; a target moving at most 1 km/s, 1000 rad/s.
RANGES = {"points": Range(-1e4, 1e4, unit="m")}
TWIST_RANGES = (Range(-1e3, 1e3, unit="m/s"), Range(-1e3, 1e3, unit="rad/s"))


@dataclass
class TargetConfig:
    """The target: points ``p_OP`` (metres) in the target frame O, and optionally a constant
    body twist ``[v; w]`` of O (m/s, rad/s, in O) for a moving target (free-camera scenarios)."""

    points: list[list[float]] = field(default_factory=list)
    twist: list[float] | None = None

    def p_OP(self) -> np.ndarray:
        """Target points p_OP (N x 3, metres)."""
        return np.asarray(self.points, dtype=float)

    def validate(self, where: Where, has_robot: bool) -> None:
        points_where = where.field("points")
        if any(not isinstance(p, (list, tuple)) or len(p) != 3 for p in self.points):
            points_where.fail(f"each point needs 3 coordinates (x, y, z in metres), got {short_repr(self.points)}")
        points = np.asarray(self.points, dtype=float) if self.points else np.zeros((0, 3))
        if points.ndim != 2 or points.shape[1] != 3:
            points_where.fail(f"each point needs 3 coordinates (x, y, z in metres), got {short_repr(self.points)}")
        if points.shape[0] < MIN_FEATURES:
            points_where.fail(f"IBVS on points needs at least {MIN_FEATURES} points, got {points.shape[0]}")
        if not np.all(np.isfinite(points)):
            points_where.fail(f"coordinates must be finite, got {short_repr(self.points)}")
        if self.twist is not None:
            if len(self.twist) != 6 or not np.all(np.isfinite(self.twist)):
                where.field("twist").fail(f"needs 6 finite numbers [vx, vy, vz, wx, wy, wz] (m/s, rad/s), got {short_repr(self.twist)}")
            if has_robot:
                where.field("twist").fail("a moving target is supported with the free camera (no robot section)")
            for i, value in enumerate(self.twist):
                TWIST_RANGES[i // 3].check(Where(where.source, f"{where.path}.twist[{i}]"), value)
        check_ranges(self, where, RANGES)
