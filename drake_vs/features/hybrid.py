"""2-1/2-D features (Malis, Chaumette & Boudet 1999): ``s = (x, y, log(Z/Z*), theta-u of R_C*C)``.

(x, y) are the normalized image coordinates of a reference point P of the target and Z its
depth in C; Z* its depth in the desired camera C*.  P is, by default, the centroid of the
target points (a point of O whose image is the projection of ``X_CO p_OP``), or one of the
target points given by index (its measured image point, its depth from the pose), or any point
of O.  theta-u and Z come from the pose ``X_CO`` (measured, estimated or true) and Z*, and the
desired (x*, y*) from ``X_C*O`` (or the desired image, for an indexed point).  ``s* = (x*, y*,
0, 0)``.

With the camera twist ``[v; w]`` in C::

    L = [[L_v, L_w], [0, L_thetau]],
    L_v = (1/Z) [[-1, 0, x], [0, -1, y], [0, 0, -1]],
    L_w = [[x y, -(1 + x^2), y], [1 + y^2, -x y, -x], [-y, x, 0]]

(the third rows are those of ``d log Z / dt = -v_z / Z - y w_x + x w_y``).  L is upper block
triangular, so the law decouples: ``w = -lambda theta u`` and
``v = -L_v^-1 (lambda e_t + L_w w)`` with ``e_t = (x - x*, y - y*, log(Z/Z*))``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_vs.control_law import DepthMode
from drake_vs.features.base import FeatureUnavailable, Goal, Measurement, condition_number
from drake_vs.features.pose import require_pose, rotation_error_of
from drake_vs.features.rotation import quaternion_product, theta_u_from_quaternion, theta_u_interaction, transform_point


def _ops(x):
    if isinstance(x, (float, int, np.floating)):
        import math

        return math
    import pydrake.math as drake_math

    return drake_math


@dataclass(frozen=True)
class HybridFeatures:
    """The 2-1/2-D set of one reference point.

    Attributes:
        p_OP: (3,) the reference point in O (m).
        index: the target point P is (its measured image point is used), or None: P's image
            is the projection of ``X_CO p_OP``.
    """

    p_OP: np.ndarray
    index: int | None = None

    @staticmethod
    def for_target(points_O, reference=None) -> "HybridFeatures":
        """The set of a target (``points_O`` N x 3, m) for a reference: None (the centroid), an
        int (that point), or a 3-vector (a point of O, m)."""
        points_O = np.asarray(points_O, dtype=float)
        if reference is None:
            return HybridFeatures(points_O.mean(axis=0))
        if isinstance(reference, (int, np.integer)) and not isinstance(reference, bool):
            if not 0 <= reference < len(points_O):
                raise ValueError(f"hybrid reference_point index {reference} is not a target point (0..{len(points_O) - 1})")
            return HybridFeatures(points_O[reference].copy(), int(reference))
        p = np.asarray(reference, dtype=float)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise ValueError(f"hybrid reference_point must be None, a point index or a point [x, y, z] in O (m), got {reference!r}")
        return HybridFeatures(p)

    def _point_in(self, pose):
        return transform_point(pose, self.p_OP)

    def _desired_image(self, g: Goal, p_DP):
        if self.index is None:
            return p_DP[0] / p_DP[2], p_DP[1] / p_DP[2]
        return g.features[2 * self.index], g.features[2 * self.index + 1]

    def reference(self, m: Measurement, g: Goal):
        """``(x, y, Z, x*, y*, Z*, theta u)``: the reference point's image coordinates and depth
        in C and in C*, and the theta-u of ``R_C*C``, all computed once."""
        require_pose(m, g, "hybrid (2.5-D)")
        p_CP, p_DP = self._point_in(m.pose_CO), self._point_in(g.pose_CO)
        Z, Z_star = p_CP[2], p_DP[2]
        if not (_value(Z) > 0 and _value(Z_star) > 0):
            raise FeatureUnavailable(f"hybrid (2.5-D): the reference point is not in front of the camera "
                                     f"(Z = {_value(Z):.6g} m, Z* = {_value(Z_star):.6g} m)")
        if self.index is None:
            x, y = p_CP[0] / Z, p_CP[1] / Z
        else:
            if m.valid is not None and not m.valid[self.index]:
                raise FeatureUnavailable(f"hybrid (2.5-D): the reference point {self.index} is not valid in the image")
            x, y = m.features[2 * self.index], m.features[2 * self.index + 1]
        x_star, y_star = self._desired_image(g, p_DP)
        q_C = m.pose_CO
        tu = theta_u_from_quaternion(quaternion_product(g.pose_CO, [q_C[0], -q_C[1], -q_C[2], -q_C[3]]))
        return x, y, Z, x_star, y_star, Z_star, tu

    def value(self, m: Measurement, g: Goal) -> np.ndarray:
        x, y, Z, _, _, Z_star, tu = self.reference(m, g)
        return np.concatenate([[x, y, _ops(Z).log(Z / Z_star)], tu])

    def desired(self, g: Goal) -> np.ndarray:
        x, y = self._desired_image(g, self._point_in(g.pose_CO))
        return np.array([x, y, 0.0, 0.0, 0.0, 0.0], dtype=float if isinstance(x, (float, np.floating)) else object)

    def error(self, s, s_star) -> np.ndarray:
        return np.concatenate([s[:3] - s_star[:3], rotation_error_of(s, s_star)])

    def depth(self, m, g):
        return self.reference(m, g)[2]

    def desired_depth(self, m, g):
        require_pose(m, g, "hybrid (2.5-D)")
        return self._point_in(g.pose_CO)[2]

    def constant_depth(self, depth, value):
        if value is None or not value > 0:
            raise ValueError(f"depth mode 'constant' needs a positive constant_depth, got {value}")
        return value

    def interaction(self, s, depth) -> np.ndarray:
        x, y = s[0], s[1]
        L = np.zeros((6, 6), dtype=np.result_type(s, float))
        L[:3, :3] = _translation_block(x, y, depth)
        L[:3, 3:] = _rotation_block(x, y)
        L[3:, 3:] = theta_u_interaction(s[3:6])
        return L

    def closed_form_twist(self, m: Measurement, g: Goal, gain: float, depth_mode: DepthMode,
                          constant_depth: float | None = None):
        """``(twist, condition)``: ``w = -gain theta u``, ``v = -L_v^-1 (gain e_t + L_w w)`` with
        the blocks of ``L_hat`` for the depth mode (every mode keeps L_hat block triangular and
        ``L_thetau`` maps theta-u to itself, so this is ``-gain L_hat^-1 e`` exactly), and
        cond(L_hat) (NaN for AutoDiffXd)."""
        depth_mode = DepthMode(depth_mode)
        x, y, Z, xs, ys, Zs, tu = self.reference(m, g)
        log = _ops(Z).log
        e0, e1, e2 = x - xs, y - ys, log(Z / Zs)
        if depth_mode is DepthMode.DESIRED:
            x, y, Z = xs, ys, Zs
        elif depth_mode is DepthMode.CONSTANT:
            Z = self.constant_depth(Z, constant_depth)
        # L_v = [[-a, 0, b], [0, -a, c], [0, 0, -a]] with a = 1/Z, b = x/Z, c = y/Z, and
        # L_w = [[x y, -(1 + x^2), y], [1 + y^2, -x y, -x], [-y, x, 0]].
        a, b, c = 1.0 / Z, x / Z, y / Z
        Lw = [x * y, -(1.0 + x * x), y, 1.0 + y * y, -x * y, -x, -y, x]
        if depth_mode is DepthMode.MEAN:
            a, b, c = 0.5 * (a + 1.0 / Zs), 0.5 * (b + xs / Zs), 0.5 * (c + ys / Zs)
            Ls = [xs * ys, -(1.0 + xs * xs), ys, 1.0 + ys * ys, -xs * ys, -xs, -ys, xs]
            Lw = [0.5 * (u + v) for u, v in zip(Lw, Ls)]
        wx, wy, wz = (-gain * t for t in _scalars(tu))
        r0 = gain * e0 + Lw[0] * wx + Lw[1] * wy + Lw[2] * wz
        r1 = gain * e1 + Lw[3] * wx + Lw[4] * wy + Lw[5] * wz
        r2 = gain * e2 + Lw[6] * wx + Lw[7] * wy
        # v = -L_v^-1 r with L_v^-1 = [[-1/a, 0, -b/a^2], [0, -1/a, -c/a^2], [0, 0, -1/a]].
        ia = 1.0 / a
        twist = np.array([ia * (r0 + b * ia * r2), ia * (r1 + c * ia * r2), ia * r2, wx, wy, wz])
        if tu.dtype == object:
            return twist, float("nan")
        L = np.zeros((6, 6))
        L[0, 0] = L[1, 1] = L[2, 2] = -a
        L[0, 2], L[1, 2] = b, c
        L[:3, 3:] = np.array(Lw + [0.0]).reshape(3, 3)
        if depth_mode is DepthMode.DESIRED:
            L[3:, 3:] = np.eye(3)
        elif depth_mode is DepthMode.MEAN:
            L[3:, 3:] = 0.5 * (theta_u_interaction(tu) + np.eye(3))
        else:
            L[3:, 3:] = theta_u_interaction(tu)
        return twist, condition_number(L)

    def regulated_point(self, m: Measurement, g: Goal, k, R_inc):
        """``(p_CP, p_NP)``: the reference point in C, and in the next camera N once every
        feature error is scaled by ``k`` (``Z_N = Z* (Z/Z*)^k``)."""
        x, y, Z, xs, ys, Zs, _ = self.reference(m, g)
        xn, yn = xs + k * (x - xs), ys + k * (y - ys)
        Zn = Zs * _ops(Z).exp(k * _ops(Z).log(Z / Zs))
        return np.array([x * Z, y * Z, Z]), np.array([xn * Zn, yn * Zn, Zn])


def _translation_block(x, y, Z):
    iz = 1.0 / Z
    zero = 0.0 * iz
    return np.array([[-iz, zero, x * iz], [zero, -iz, y * iz], [zero, zero, -iz]])


def _rotation_block(x, y):
    zero = 0.0 * x
    return np.array([[x * y, -(1.0 + x * x), y], [1.0 + y * y, -x * y, -x], [-y, x, zero]])


def _scalars(a):
    return a.tolist()


def _value(z) -> float:
    return z.value() if hasattr(z, "value") else float(z)
