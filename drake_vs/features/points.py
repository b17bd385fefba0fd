"""Point features: s = (x0, y0, x1, y1, ...), the normalized image coordinates of N points.

``L`` stacks the point interaction matrices of :mod:`drake_vs.interaction`; the law is
:func:`drake_vs.control_law.ibvs_twist`, called exactly as ``IbvsController`` calls it, so the
twists are bit-identical.  Points flagged invalid (or with a non-finite depth) are dropped
from s, s* and L.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_vs.control_law import DepthMode, PseudoInverse, ibvs_twist
from drake_vs.features.base import Goal, Measurement
from drake_vs.interaction import interaction_matrix_from_features
from drake_vs.se3 import scalar_value

#: Fewest points for which a 6-DOF point-based law is defined.
MIN_POINTS = 3


@dataclass(frozen=True)
class PointFeatures:
    """The point set restricted to a mask.

    Attributes:
        valid: (N,) bool mask of the points used, or None for all.
    """

    valid: np.ndarray | None = None

    @staticmethod
    def for_measurement(m: Measurement) -> "PointFeatures":
        """The set of the points ``m`` flags valid with a finite depth (None when all are)."""
        return PointFeatures(usable_points(m))

    def _rows(self):
        return None if self.valid is None else np.repeat(self.valid, 2)

    def value(self, m: Measurement, g: Goal | None = None) -> np.ndarray:
        rows = self._rows()
        return m.features if rows is None else m.features[rows]

    def desired(self, g: Goal) -> np.ndarray:
        rows = self._rows()
        return g.features if rows is None else g.features[rows]

    def error(self, s, s_star) -> np.ndarray:
        return s - s_star

    def depth(self, m: Measurement, g: Goal | None = None):
        return m.depths if self.valid is None else m.depths[self.valid]

    def desired_depth(self, m: Measurement | None, g: Goal):
        return g.depths if self.valid is None else g.depths[self.valid]

    def constant_depth(self, depth, value: float):
        if value is None or not value > 0:
            raise ValueError(f"depth mode 'constant' needs a positive constant_depth, got {value}")
        return np.full(len(depth), value)

    def interaction(self, s, depth) -> np.ndarray:
        return interaction_matrix_from_features(s, depth)

    @property
    def count(self) -> int | None:
        """Number of points used (None: all of the measurement's)."""
        return None if self.valid is None else int(self.valid.sum())


def usable_points(m: Measurement):
    """(N,) bool mask of points flagged valid and with a finite depth, or None if all are (the
    rule of ``IbvsController``: a measured depth may be missing)."""
    if m.valid is None:
        return None
    depths = m.depths
    if depths.dtype == object:
        finite = np.isfinite(np.array([scalar_value(z) for z in depths]))
    else:
        finite = np.isfinite(depths)
    valid = np.asarray(m.valid, dtype=bool) & finite
    return None if valid.all() else valid


def points_twist(m: Measurement, g: Goal, gain: float, depth_mode: DepthMode = DepthMode.CURRENT,
                 pseudo_inverse: PseudoInverse = PseudoInverse.PLAIN, damping: float = 0.0,
                 max_linear_speed: float | None = None, max_angular_speed: float | None = None,
                 constant_depth: float | None = None):
    """``(twist, condition)`` of point IBVS on the usable points (zero twist and an infinite
    condition with fewer than :data:`MIN_POINTS`), saturated: ``IbvsController``'s law (with
    the feed-forward ``g.feature_velocity`` when the goal has one: the tracking law)."""
    valid = usable_points(m)
    s, Z, s_star, Z_star, xi_dot = m.features, m.depths, g.features, g.depths, g.feature_velocity
    if valid is not None:
        if valid.sum() < MIN_POINTS:
            return np.zeros(6, dtype=s.dtype), float("inf")
        rows = np.repeat(valid, 2)
        s, s_star, Z, Z_star = s[rows], s_star[rows], Z[valid], Z_star[valid]
        if xi_dot is not None:
            xi_dot = xi_dot[rows]
    return ibvs_twist(s, Z, s_star, Z_star, gain, depth_mode, pseudo_inverse, damping,
                      max_linear_speed, max_angular_speed, constant_depth, xi_dot)
