"""Partitioned features (Corke & Hutchinson 2001): the optical axis is controlled apart.

``s = (x0, y0, ..., x_{N-1}, y_{N-1}, theta_z, log sigma)``:

* the point features of the usable points;
* ``theta_z = atan2(y_j - y_i, x_j - x_i)``, the angle of the image segment between the two
  points ``(i, j)`` farthest apart in the desired image;
* ``sigma = sqrt(|A|)``, A the area of the image polygon whose vertices are the points on the
  convex hull of the desired image, in hull order (shoelace formula).

Both structures are fixed by the desired image (and the valid mask), so they do not jump as
the points move.  Rows of L: the point rows; ``d theta_z = (dx d(dy) - dy d(dx)) / r^2``,
whose ``w_z`` entry is exactly -1 (a rotation about the optical axis turns every image segment
by ``-w_z``); ``d log sigma = dA / (2 A)``.

The law [R: Corke & Hutchinson's, in the gain convention of the other laws]:

* ``w_z = gain_wz (theta_z - theta_z*)`` (wrapped to (-pi, pi]),
* ``v_z = -gain_vz log(sigma / sigma*) / L_sigma,vz`` with ``L_sigma,vz = d log sigma / d v_z``
  from ``L_hat`` (``1/Z`` for a fronto-parallel target).  The paper's ``T_z = gamma ln(sigma*/
  sigma)`` is this law with ``gamma = gain_vz / L_sigma,vz``, so ``gain_vz`` is a rate (1/s)
  like ``gain``, not a speed;
* ``(v_x, v_y, w_x, w_y) = -L_xy^+ (lambda e_points + L_z (v_z, w_z))``, L_xy and L_z the
  columns (0, 1, 3, 4) and (2, 5) of the points' ``L_hat``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from drake_vs.control_law import DepthMode, PseudoInverse, estimated_interaction_matrix, pseudo_inverse_apply
from drake_vs.features.base import FeatureUnavailable, Goal, Measurement, values
from drake_vs.features.points import MIN_POINTS, usable_points
from drake_vs.features.rotation import wrap_angle
from drake_vs.interaction import interaction_matrix_from_features

_XY_COLUMNS = np.array([0, 1, 3, 4])
_Z_COLUMNS = np.array([2, 5])


@dataclass(frozen=True)
class PartitionedFeatures:
    """The partitioned set of the usable points.

    Attributes:
        valid: (N,) bool mask of the points used, or None for all.
        pair: the indices (into the used points) of the segment giving theta_z.
        polygon: the polygon's vertices (indices into the used points, in order).
        area_sign: the sign of the polygon's signed area in the desired image (+1 / -1).
        desired_extra: (theta_z*, log sigma*) of the desired image's values.
    """

    valid: np.ndarray | None
    pair: tuple[int, int]
    polygon: "Polygon"
    area_sign: float
    desired_extra: tuple[float, float]

    @staticmethod
    def for_goal(m: Measurement, g: Goal) -> "PartitionedFeatures":
        """The set for a measurement's usable points and the desired image of ``g``."""
        valid = usable_points(m)
        s_star = g.features if valid is None else g.features[np.repeat(valid, 2)]
        if len(s_star) < 2 * MIN_POINTS:
            raise FeatureUnavailable(f"partitioned: needs at least {MIN_POINTS} usable points, got {len(s_star) // 2}")
        return PartitionedFeatures(valid, *desired_structure(tuple(values(s_star).tolist())))

    def _rows(self):
        return None if self.valid is None else np.repeat(self.valid, 2)

    def _points(self, features):
        rows = self._rows()
        return features if rows is None else features[rows]

    def _extra(self, p):
        """(theta_z, log sigma) of interleaved point features p."""
        return self.polygon.angle_and_log_sigma(p, self.area_sign)[:2]

    def value(self, m: Measurement, g: Goal | None = None) -> np.ndarray:
        p = self._points(m.features)
        return np.concatenate([p, self._extra(p)])

    def desired(self, g: Goal) -> np.ndarray:
        p = self._points(g.features)
        return np.concatenate([p, self._extra(p)])

    def error(self, s, s_star) -> np.ndarray:
        e = s - s_star
        e[-2] = wrap_angle(e[-2])
        return e

    def depth(self, m: Measurement, g=None):
        return m.depths if self.valid is None else m.depths[self.valid]

    def desired_depth(self, m, g: Goal):
        return g.depths if self.valid is None else g.depths[self.valid]

    def constant_depth(self, depth, value: float):
        if value is None or not value > 0:
            raise ValueError(f"depth mode 'constant' needs a positive constant_depth, got {value}")
        return np.full(len(depth), value)

    def interaction(self, s, depth) -> np.ndarray:
        p = s[:-2]
        L_points = interaction_matrix_from_features(p, depth)
        return np.vstack([L_points, self._extra_rows(p, L_points)])

    def _extra_rows(self, p, L_points) -> np.ndarray:
        """The theta_z and log sigma rows from the points' rows."""
        i, j = self.pair
        dx, dy = p[2 * j] - p[2 * i], p[2 * j + 1] - p[2 * i + 1]
        d_dx, d_dy = L_points[2 * j] - L_points[2 * i], L_points[2 * j + 1] - L_points[2 * i + 1]
        theta_row = (dx * d_dy - dy * d_dx) / (dx * dx + dy * dy)
        _, _, grad, signed_area = self.polygon.angle_and_log_sigma(p, self.area_sign)
        sigma_row = (grad @ L_points) / (2.0 * signed_area)
        return np.vstack([theta_row, sigma_row])


def partitioned_twist(fs: PartitionedFeatures, m: Measurement, g: Goal, gain: float, gain_wz: float, gain_vz: float,
                      depth_mode: DepthMode = DepthMode.CURRENT, pseudo_inverse: PseudoInverse = PseudoInverse.PLAIN,
                      damping: float = 0.0, constant_depth: float | None = None):
    """``(twist, condition)`` of the partitioned law (before saturation); the condition is that
    of the 2N x 4 matrix L_xy."""
    s_p, s_star_p = fs._points(m.features), fs._points(g.features)
    Z, Z_star = fs.depth(m), fs.desired_depth(m, g)
    theta, log_sigma, grad, signed_area = fs.polygon.angle_and_log_sigma(s_p, fs.area_sign)
    theta_star, log_sigma_star = fs.desired_extra if s_star_p.dtype != object else fs._extra(s_star_p)
    depth_mode = DepthMode(depth_mode)
    L = estimated_interaction_matrix(s_p, Z, s_star_p, Z_star, depth_mode, constant_depth)
    # d log sigma / d v_z = (dA/dp . L[:, v_z]) / (2 A) for the same L_hat (mean: the mean of the two).
    # The v_z columns are taken contiguous: a dot product on a strided column rounds differently
    # in NumPy's BLAS, and the compiled law (src/partitioned_law.hpp) reproduces the contiguous one.
    if depth_mode is DepthMode.DESIRED:
        L_sigma_vz = fs.polygon.log_sigma_rate(s_star_p, L[:, 2].copy())
    elif depth_mode is DepthMode.MEAN:
        L_sigma_vz = 0.5 * (fs.polygon.log_sigma_rate(s_p, interaction_matrix_from_features(s_p, Z)[:, 2].copy())
                            + fs.polygon.log_sigma_rate(s_star_p,
                                                        interaction_matrix_from_features(s_star_p, Z_star)[:, 2].copy()))
    else:
        L_sigma_vz = (grad @ L[:, 2].copy()) / (2.0 * signed_area)
    if not _value(L_sigma_vz) > 0:
        raise FeatureUnavailable(f"partitioned: the polygon's area does not grow as the camera approaches "
                                 f"(d log sigma / d v_z = {_value(L_sigma_vz):.3g})")
    w_z = gain_wz * wrap_angle(theta - theta_star)
    v_z = -gain_vz * (log_sigma - log_sigma_star) / L_sigma_vz
    zero = 0.0 * v_z
    r = gain * (s_p - s_star_p) + L @ np.array([zero, zero, v_z, zero, zero, w_z])
    direction, condition = pseudo_inverse_apply(L[:, _XY_COLUMNS], r, pseudo_inverse, damping)
    vx, vy, wx, wy = -direction
    return np.array([vx, vy, v_z, wx, wy, w_z]), condition


@functools.lru_cache(maxsize=64)
def desired_structure(s_star: tuple):
    """``(pair, polygon, area_sign, (theta_z*, log sigma*))`` of a desired image (interleaved
    floats, as a tuple so the result is memoized: a pure function of s* that runs every
    sample)."""
    xy = np.asarray(s_star, dtype=float).reshape(-1, 2)
    d2 = ((xy[:, None, :] - xy[None, :, :]) ** 2).sum(axis=-1)
    i, j = np.unravel_index(int(np.argmax(d2)), d2.shape)
    cycle = _convex_hull(xy)
    if len(cycle) < 3:
        raise FeatureUnavailable("partitioned: the desired image points are collinear (no polygon area)")
    pair = (int(min(i, j)), int(max(i, j)))
    polygon = Polygon(cycle, pair, len(xy))
    sign = 1.0 if polygon.angle_and_log_sigma(xy.reshape(-1), 1.0, check=False)[3] > 0 else -1.0
    theta, log_sigma, _, _ = polygon.angle_and_log_sigma(xy.reshape(-1), sign)
    return pair, polygon, sign, (float(theta), float(log_sigma))


class Polygon:
    """The two image measurements of the partitioned set as linear maps of the interleaved
    points p (2N,), precomputed (immutable):

    * the shoelace area of a polygon through some of the points is a quadratic form,
      ``A = p^T Q p``, so ``dA/dp = G p`` with ``G = Q + Q^T`` and ``A = (G p) . p / 2``;
    * the segment ``(dx, dy) = p_j - p_i`` of the angle's pair is ``D p``.

    ``M = [G; D]`` gives both with one product.
    """

    def __init__(self, cycle, pair, num_points: int):
        self.cycle = tuple(int(k) for k in cycle)
        n2 = 2 * num_points
        Q = np.zeros((n2, n2))
        for k, k_next in zip(self.cycle, self.cycle[1:] + self.cycle[:1]):
            Q[2 * k, 2 * k_next + 1] += 0.5  # x_k y_next
            Q[2 * k_next, 2 * k + 1] -= 0.5  # - x_next y_k
        D = np.zeros((2, n2))
        i, j = pair
        D[0, 2 * j], D[0, 2 * i], D[1, 2 * j + 1], D[1, 2 * i + 1] = 1.0, -1.0, 1.0, -1.0
        self._M = np.vstack([Q + Q.T, D])

    def __repr__(self):
        return f"Polygon({self.cycle})"

    def angle_and_log_sigma(self, p, area_sign, check=True):
        """``(theta_z, log sigma, dA/dp, signed A)`` of interleaved points p (float or AutoDiffXd)."""
        out = self._M @ p
        grad = out[:-2]
        signed = 0.5 * (grad @ p)
        area = area_sign * signed
        if check and not _value(area) > 0:
            raise FeatureUnavailable(f"partitioned: the image polygon has collapsed or flipped (signed area {_value(area):.3g})")
        dx, dy = out[-2], out[-1]
        ops = _ops(dx)
        log_sigma = 0.5 * ops.log(area) if check else 0.0
        return ops.atan2(dy, dx), log_sigma, grad, signed

    def log_sigma_rate(self, p, column):
        """``d log sigma`` along a column of interaction rows: ``(dA/dp . column) / (2 A)``."""
        grad = (self._M @ p)[:-2]
        return (grad @ column) / (grad @ p)


def _convex_hull(xy) -> tuple[int, ...]:
    """Indices of the convex hull's vertices, counter-clockwise in (x, y) (monotone chain)."""
    order = sorted(range(len(xy)), key=lambda k: (xy[k, 0], xy[k, 1]))

    def cross(o, a, b):
        return (xy[a, 0] - xy[o, 0]) * (xy[b, 1] - xy[o, 1]) - (xy[a, 1] - xy[o, 1]) * (xy[b, 0] - xy[o, 0])

    def chain(indices):
        out = []
        for k in indices:
            while len(out) >= 2 and cross(out[-2], out[-1], k) <= 1e-15:
                out.pop()
            out.append(k)
        return out

    lower, upper = chain(order), chain(reversed(order))
    return tuple(lower[:-1] + upper[:-1])


def _ops(x):
    if isinstance(x, (float, int, np.floating)):
        import math

        return math
    import pydrake.math as drake_math

    return drake_math


def _value(z) -> float:
    return z.value() if hasattr(z, "value") else float(z)
