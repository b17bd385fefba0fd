"""Rotation helpers of the feature sets that also take AutoDiffXd scalars.

``drake_vs.se3`` has the float (and batched) theta-u functions; the feature sets need the same
maps on ``dtype=object`` arrays too (the stability analysis linearizes the loop with Drake's
``Linearize``), so they are written here in scalar arithmetic, with a series branch near
zero angle where the closed form divides by zero.  The branch is chosen on the scalar's value,
so a derivative taken at exactly zero rotation (the goal of every law) is the series' one.

Conventions (as in ``drake_vs.se3``): quaternions ``[w, x, y, z]``; theta-u vectors are the
angle (rad, in [0, pi]) times the unit axis.
"""

from __future__ import annotations

import math

import numpy as np

from drake_vs.se3 import scalar_value

#: Below this squared angle (rad^2) the series forms are exact to double precision.
_SMALL_ANGLE_SQUARED = 1e-12


def _ops(x):
    """``math`` for floats, ``pydrake.math`` for AutoDiffXd."""
    if isinstance(x, (float, int, np.floating)):
        return math
    import pydrake.math as drake_math

    return drake_math


def is_object(*arrays) -> bool:
    """Whether any of the arrays holds AutoDiffXd (``dtype=object``) scalars."""
    return any(isinstance(a, np.ndarray) and a.dtype == object for a in arrays)


def _floats(a, n):
    """The first n entries of a vector as Python scalars (floats, or the AutoDiffXd objects):
    scalar arithmetic on them is several times cheaper than NumPy on 3- and 4-vectors."""
    if isinstance(a, np.ndarray):
        return a[:n].tolist() if a.ndim == 1 else [a[i] for i in range(n)]
    return [float(v) if isinstance(v, np.floating) else v for v in a[:n]]


def _matrix3(entries) -> np.ndarray:
    """3x3 array of 9 scalars in row order (a flat list and a reshape: a third of the cost of
    ``np.array`` on nested lists)."""
    return np.array(entries).reshape(3, 3)


def theta_u_from_quaternion(q) -> np.ndarray:
    """Theta-u (3,) of a unit quaternion ``[w, x, y, z]`` (float or AutoDiffXd).

    ``angle = 2 atan2(|xyz|, |w|)`` (the quaternion's sign is chosen with ``w >= 0``), and near
    zero ``theta u = (2 / w) (1 - |xyz|^2 / (3 w^2)) xyz``, the series of ``angle / |xyz|``.
    """
    w, x, y, z = _floats(q, 4)
    if scalar_value(w) < 0:
        w, x, y, z = -w, -x, -y, -z
    s2 = x * x + y * y + z * z
    if scalar_value(s2) < _SMALL_ANGLE_SQUARED:
        k = (2.0 / w) * (1.0 - s2 / (3.0 * w * w))
    else:
        m = _ops(s2)
        s = m.sqrt(s2)
        k = 2.0 * m.atan2(s, w) / s
    return np.array([k * x, k * y, k * z])


def quaternion_from_theta_u(theta_u) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` of a theta-u vector (float or AutoDiffXd)."""
    a, b, c = _floats(theta_u, 3)
    t2 = a * a + b * b + c * c
    if scalar_value(t2) < _SMALL_ANGLE_SQUARED:
        k = 0.5 - t2 / 48.0  # sin(t/2) / t
        w = 1.0 - t2 / 8.0
    else:
        m = _ops(t2)
        t = m.sqrt(t2)
        k = m.sin(0.5 * t) / t
        w = m.cos(0.5 * t)
    return np.array([w, k * a, k * b, k * c])


def quaternion_from_rotation_matrix(R) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` with ``w >= 0`` of a rotation matrix (float or
    AutoDiffXd; Shepperd's method: the largest of the four squares is taken as the pivot)."""
    r = [[float(R[i][j]) if isinstance(R[i][j], np.floating) else R[i][j] for j in range(3)] for i in range(3)]
    trace = r[0][0] + r[1][1] + r[2][2]
    pivots = [scalar_value(trace), scalar_value(r[0][0]), scalar_value(r[1][1]), scalar_value(r[2][2])]
    k = int(np.argmax(pivots))
    sqrt = _ops(trace).sqrt
    if k == 0:
        s = 2.0 * sqrt(1.0 + trace)
        q = [0.25 * s, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s]
    elif k == 1:
        s = 2.0 * sqrt(1.0 + r[0][0] - r[1][1] - r[2][2])
        q = [(r[2][1] - r[1][2]) / s, 0.25 * s, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s]
    elif k == 2:
        s = 2.0 * sqrt(1.0 - r[0][0] + r[1][1] - r[2][2])
        q = [(r[0][2] - r[2][0]) / s, (r[0][1] + r[1][0]) / s, 0.25 * s, (r[1][2] + r[2][1]) / s]
    else:
        s = 2.0 * sqrt(1.0 - r[0][0] - r[1][1] + r[2][2])
        q = [(r[1][0] - r[0][1]) / s, (r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, 0.25 * s]
    if scalar_value(q[0]) < 0:
        q = [-c for c in q]
    return np.array(q)


def rotation_from_theta_u(theta_u) -> np.ndarray:
    """3x3 rotation ``exp([theta u]x)`` (Rodrigues; float or AutoDiffXd)."""
    a, b, c = _floats(theta_u, 3)
    t2 = a * a + b * b + c * c
    if scalar_value(t2) < _SMALL_ANGLE_SQUARED:
        s1 = 1.0 - t2 / 6.0   # sin t / t
        s2 = 0.5 - t2 / 24.0  # (1 - cos t) / t^2
    else:
        m = _ops(t2)
        t = m.sqrt(t2)
        s1 = m.sin(t) / t
        h = m.sin(0.5 * t)
        s2 = 2.0 * h * h / t2  # (1 - cos t) / t^2 without the cancellation
    return _matrix3([
        1.0 - s2 * (b * b + c * c), s2 * a * b - s1 * c, s2 * a * c + s1 * b,
        s2 * a * b + s1 * c, 1.0 - s2 * (a * a + c * c), s2 * b * c - s1 * a,
        s2 * a * c - s1 * b, s2 * b * c + s1 * a, 1.0 - s2 * (a * a + b * b),
    ])


def skew3(a) -> np.ndarray:
    """``[a]x`` with ``[a]x b = a x b`` (float or AutoDiffXd)."""
    x, y, z = _floats(a, 3)
    zero = 0.0 * x
    return _matrix3([zero, -z, y, z, zero, -x, -y, x, zero])


def cross3(a, b) -> np.ndarray:
    """``a x b`` of two 3-vectors (scalar arithmetic: float or AutoDiffXd)."""
    a0, a1, a2 = _floats(a, 3)
    b0, b1, b2 = _floats(b, 3)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def theta_u_interaction(theta_u) -> np.ndarray:
    """``L_thetau`` (3x3) with ``d(theta u)/dt = L_thetau w`` for the theta-u of ``R_AC`` (any
    fixed frame A, e.g. the desired camera C*) and the angular velocity ``w`` of C expressed in
    C (Malis 1999; ViSP ``vpFeatureThetaU`` for ``cdRc``)::

        L = I + (theta/2) [u]x + (1 - sinc(theta) / sinc^2(theta/2)) [u]x^2

    written as ``I + [tu]x / 2 + c(theta) [tu]x^2`` with
    ``c = (1 - (theta/2) cot(theta/2)) / theta^2`` (series ``1/12 + theta^2/720 + theta^4/30240``
    below 1e-2 rad, where the closed form loses digits).  ``L theta u = theta u`` for every
    angle; L is singular only at 2 pi.
    """
    return _identity_plus(theta_u, 0.5)


def _identity_plus(phi, half) -> np.ndarray:
    """``I + half [phi]x + c [phi]x^2`` with the c of :func:`theta_u_interaction`, written out
    (``[phi]x^2 = phi phi^T - |phi|^2 I``)."""
    a, b, c = _floats(phi, 3)
    t2 = a * a + b * b + c * c
    if scalar_value(t2) < 1e-4:
        k = 1.0 / 12.0 + t2 * (1.0 / 720.0 + t2 / 30240.0)
    else:
        m = _ops(t2)
        h = 0.5 * m.sqrt(t2)
        k = (1.0 - h * m.cos(h) / m.sin(h)) / t2
    ha, hb, hc = half * a, half * b, half * c
    kab, kac, kbc = k * a * b, k * a * c, k * b * c
    return _matrix3([
        1.0 + k * (a * a - t2), kab - hc, kac + hb,
        kab + hc, 1.0 + k * (b * b - t2), kbc - ha,
        kac - hb, kbc + ha, 1.0 + k * (c * c - t2),
    ])


def se3_left_jacobian_inverse(phi) -> np.ndarray:
    """``V(phi)^-1`` (3x3), the inverse of the matrix that maps a body twist's linear part to
    the translation of its exponential over unit time: ``p = V(w dt) v dt`` (see
    ``drake_vs.se3.se3_exp_pose_increment``).  ``V^-1 = I - [phi]x/2 + c [phi]x^2`` with
    ``c = (1 - (a/2) cot(a/2)) / a^2``, ``a = |phi|``: the same scalar as
    :func:`theta_u_interaction` (float or AutoDiffXd)."""
    return _identity_plus(phi, -0.5)


def quaternion_product(q1, q2) -> np.ndarray:
    """Hamilton product ``q1 ⊗ q2`` of two quaternions (scalar arithmetic; float or AutoDiffXd)."""
    w1, x1, y1, z1 = _floats(q1, 4)
    w2, x2, y2, z2 = _floats(q2, 4)
    return np.array([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])


def rotation_from_quaternion(q) -> np.ndarray:
    """3x3 rotation of a quaternion (used as ``q / |q|``; scalar arithmetic)."""
    w, x, y, z = _floats(q, 4)
    s = 2.0 / (w * w + x * x + y * y + z * z)
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    return _matrix3([
        1.0 - (yy + zz), xy - wz, xz + wy,
        xy + wz, 1.0 - (xx + zz), yz - wx,
        xz - wy, yz + wx, 1.0 - (xx + yy),
    ])


def transform_point(pose, p) -> list:
    """``R p + t`` as three scalars for a pose vector ``[q; t]`` (q used as ``q / |q|``) and a
    point p (3 numbers): ``R p = p + (2 / |q|^2) (w (r x p) + r x (r x p))``, r the vector part."""
    w, x, y, z, tx, ty, tz = _floats(pose, 7)
    a, b, c = _floats(p, 3)
    k = 2.0 / (w * w + x * x + y * y + z * z)
    cx, cy, cz = y * c - z * b, z * a - x * c, x * b - y * a
    dx, dy, dz = y * cz - z * cy, z * cx - x * cz, x * cy - y * cx
    return [a + k * (w * cx + dx) + tx, b + k * (w * cy + dy) + ty, c + k * (w * cz + dz) + tz]


def unit_quaternion(q) -> np.ndarray:
    """``q / |q|`` (float or AutoDiffXd)."""
    w, x, y, z = _floats(q, 4)
    n = _ops(w).sqrt(w * w + x * x + y * y + z * z)
    return np.array([w / n, x / n, y / n, z / n])


def wrap_angle(angle):
    """``angle`` wrapped to ``(-pi, pi]`` (float or AutoDiffXd; the shift is constant)."""
    shift = 2.0 * math.pi * math.floor((math.pi - scalar_value(angle)) / (2.0 * math.pi))
    return angle + shift
