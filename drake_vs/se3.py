"""Rigid-body helpers: quaternions, theta-u rotations, twists and the SE(3) exponential.

Conventions (see docs/conventions.md):

* A *pose vector* is 7 numbers ``[qw, qx, qy, qz, px, py, pz]``: the unit quaternion of
  ``R_AB`` followed by the position ``p_AB`` in metres, the same order as a Drake floating
  body's generalized positions.  ``pose_vector_WC`` is the pose of frame C in frame W.
* A *camera twist* is ``[vx, vy, vz, wx, wy, wz]``: linear velocity (m/s) first, then angular
  velocity (rad/s), both of the moving frame and expressed in that frame (the body twist of
  the visual-servoing literature, ViSP and Corke).  Drake's ``SpatialVelocity`` stores
  ``[w; v]``; convert only with :func:`spatial_velocity_from_twist` /
  :func:`twist_from_spatial_velocity`.
* A *theta-u* vector is the rotation angle (rad, in [0, pi]) times the unit axis.

One quaternion kernel serves every caller: :func:`hamilton_product` and
:func:`rotate_by_quaternion` are written on components, so the same arithmetic runs on Python
floats (the per-sample paths, where NumPy calls on 4-vectors would cost more than the
arithmetic), on AutoDiffXd scalars (the scalar-templated systems) and on NumPy arrays of any
leading shape (the batched functions below).  Off the hot paths, use Drake's
``RigidTransform_`` / ``RotationMatrix_``.
"""

from __future__ import annotations

import math

import numpy as np
import pydrake.math as drake_math
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity

POSE_VECTOR_SIZE = 7
TWIST_SIZE = 6

#: Below this rotation angle a = |w dt| (rad) the SE(3) exponential uses its Taylor series;
#: with terms to a^8 the series is exact to double precision there, and above it the closed
#: forms lose at most three digits to cancellation in (a - sin a).
SERIES_ANGLE = 0.1


def scalar_value(x) -> float:
    """The float value of a float or AutoDiffXd scalar (its derivatives dropped)."""
    return x.value() if hasattr(x, "value") else float(x)


def scalar_math(x):
    """``math`` for floats (fast), ``pydrake.math`` for AutoDiffXd / symbolic scalars (their
    ``sqrt``, ``sin``, ``cos``)."""
    return math if isinstance(x, (float, int, np.floating)) else drake_math


# --------------------------------------------------------------------------- the kernel


def hamilton_product(w1, x1, y1, z1, w2, x2, y2, z2):
    """Components ``(w, x, y, z)`` of ``q1 ⊗ q2`` (floats, AutoDiffXd or arrays)."""
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    )


def rotate_by_quaternion(w, x, y, z, px, py, pz):
    """Components of ``R(q) p`` for a unit quaternion ``q = (w, r)``, without forming R:
    ``p + 2 w (r x p) + r x (2 r x p)``."""
    tx = 2.0 * (y * pz - z * py)
    ty = 2.0 * (z * px - x * pz)
    tz = 2.0 * (x * py - y * px)
    return (px + w * tx + (y * tz - z * ty),
            py + w * ty + (z * tx - x * tz),
            pz + w * tz + (x * ty - y * tx))


def rotation_matrix_entries(w, x, y, z):
    """The nine entries (row-major) of the rotation of ``q / |q|`` (``q`` need not be unit:
    the formula divides by ``|q|^2``, which is how integrator drift of the norm is tolerated)."""
    s = 2.0 / (w * w + x * x + y * y + z * z)
    xs, ys, zs = x * s, y * s, z * s
    wx, wy, wz = w * xs, w * ys, w * zs
    xx, xy, xz = x * xs, x * ys, x * zs
    yy, yz, zz = y * ys, y * zs, z * zs
    return (1.0 - (yy + zz), xy - wz, xz + wy,
            xy + wz, 1.0 - (xx + zz), yz - wx,
            xz - wy, yz + wx, 1.0 - (xx + yy))


def _components(q):
    q = np.asarray(q)
    return tuple(q[..., i] for i in range(q.shape[-1]))


# --------------------------------------------------------------------------- quaternions


def quaternion_multiply(q1, q2):
    """Hamilton product ``q1 ⊗ q2`` of quaternions ``[w, x, y, z]`` (last axis, batched)."""
    return np.stack(hamilton_product(*_components(q1), *_components(q2)), axis=-1)


def quaternion_conjugate(q):
    """Conjugate (inverse for a unit quaternion) of ``[w, x, y, z]`` (last axis, batched)."""
    q = np.asarray(q)
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def quaternion_left_matrix(q) -> np.ndarray:
    """4x4 matrix Q with ``q ⊗ p = Q @ p`` (one float or AutoDiffXd quaternion)."""
    w, x, y, z = q
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


def rotation_matrix_from_quaternion(q):
    """3x3 rotation matrix of ``q / |q|`` for quaternions ``[w, x, y, z]`` (batched on the
    leading axes; float or ``dtype=object`` entries)."""
    q = np.asarray(q)
    return np.stack(rotation_matrix_entries(*_components(q)), axis=-1).reshape(q.shape[:-1] + (3, 3))


def quaternion_from_rotation_matrix(R) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` with ``w >= 0`` of a 3x3 float rotation matrix."""
    q = RotationMatrix(np.asarray(R, dtype=float)).ToQuaternion().wxyz()
    return q if q[0] >= 0 else -q


def theta_u_from_quaternion(q) -> np.ndarray:
    """Theta-u vector (angle in [0, pi] times unit axis) of float quaternions (batched).

    Uses ``angle = 2 atan2(|xyz|, |w|)``, accurate at every angle including 0 and pi.
    """
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., :1] < 0, -q, q)
    xyz = q[..., 1:]
    sin_half = np.linalg.norm(xyz, axis=-1)
    angle = 2.0 * np.arctan2(sin_half, q[..., 0])
    # angle / sin(angle/2) -> 2 as angle -> 0.
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(sin_half > 1e-12, angle / np.where(sin_half > 1e-12, sin_half, 1.0), 2.0)
    return xyz * scale[..., None]


def quaternion_from_theta_u(theta_u) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` of a float theta-u vector (batched)."""
    theta_u = np.asarray(theta_u, dtype=float)
    angle = np.linalg.norm(theta_u, axis=-1)
    half = 0.5 * angle
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    return np.concatenate([np.cos(half)[..., None], theta_u * k[..., None]], axis=-1)


def theta_u_from_rotation_matrix(R) -> np.ndarray:
    """Theta-u vector of a 3x3 float rotation matrix."""
    return theta_u_from_quaternion(quaternion_from_rotation_matrix(R))


def rotation_angle_between(q_a, q_b):
    """Angle (rad, in [0, pi]) of the rotation taking orientation ``q_a`` to ``q_b`` (batched)."""
    dq = quaternion_multiply(quaternion_conjugate(q_a), q_b)
    return np.linalg.norm(theta_u_from_quaternion(dq), axis=-1)


# --------------------------------------------------------------------------- pose vectors


def pose_vector_from_rigid_transform(X_AB) -> np.ndarray:
    """``[qw, qx, qy, qz, px, py, pz]`` of a ``RigidTransform_`` (float or AutoDiffXd), with
    ``w >= 0``."""
    q = X_AB.rotation().ToQuaternion()
    wxyz = [q.w(), q.x(), q.y(), q.z()]
    if scalar_value(wxyz[0]) < 0:
        wxyz = [-c for c in wxyz]
    return np.array([*wxyz, *X_AB.translation()])


def rigid_transform_from_pose_vector(pose) -> RigidTransform:
    """RigidTransform of a float pose vector (the quaternion is normalized first)."""
    pose = np.asarray(pose, dtype=float)
    q = pose[:4] / np.linalg.norm(pose[:4])
    return RigidTransform(Quaternion(q), pose[4:7])


def relative_pose_vectors(pose_WA, pose_WB):
    """Pose of B in A, ``X_AB = X_WA^-1 X_WB``, for batched pose vectors (K, 7) -> (K, 7).

    Quaternions are normalized; the result's quaternion has ``w >= 0``.
    """
    pose_WA = np.asarray(pose_WA, dtype=float)
    pose_WB = np.asarray(pose_WB, dtype=float)
    q_WA = pose_WA[..., :4] / np.linalg.norm(pose_WA[..., :4], axis=-1, keepdims=True)
    q_WB = pose_WB[..., :4] / np.linalg.norm(pose_WB[..., :4], axis=-1, keepdims=True)
    q_AW = quaternion_conjugate(q_WA)
    p_AB = np.stack(rotate_by_quaternion(*_components(q_AW), *_components(pose_WB[..., 4:] - pose_WA[..., 4:])),
                    axis=-1)
    q_AB = quaternion_multiply(q_AW, q_WB)
    q_AB = np.where(q_AB[..., :1] < 0, -q_AB, q_AB)
    return np.concatenate([q_AB, p_AB], axis=-1)


def relative_rotation_and_position(pose_WA, pose_WB):
    """``(R_AB, p_AB)`` of ``X_AB = X_WA^-1 X_WB`` from two pose vectors (one pair, float or
    AutoDiffXd; the quaternions need not be unit).  Scalar arithmetic, then one array each:
    cheaper than batched NumPy on 7-vectors."""
    aw, ax, ay, az, apx, apy, apz = (pose_WA[i] for i in range(7))
    bw, bx, by, bz, bpx, bpy, bpz = (pose_WB[i] for i in range(7))
    # R_AB from conj(q_WA) ⊗ q_WB, whose squared norm |q_WA|^2 |q_WB|^2 the entries divide by.
    R_AB = np.array(rotation_matrix_entries(*hamilton_product(aw, -ax, -ay, -az, bw, bx, by, bz))).reshape(3, 3)
    # p_AB = R_WA^T (p_WB - p_WA): rotation by the conjugate of the normalized q_WA.
    n = 1.0 / scalar_math(aw).sqrt(aw * aw + ax * ax + ay * ay + az * az)
    p_AB = np.array(rotate_by_quaternion(aw * n, -ax * n, -ay * n, -az * n, bpx - apx, bpy - apy, bpz - apz))
    return R_AB, p_AB


def compose_pose_with_increment(pose_WA, q_AB, p_AB) -> np.ndarray:
    """Pose vector of B in W given the pose vector of A in W and the increment ``X_AB``
    (``q_AB`` a quaternion ``[w, x, y, z]``, ``p_AB`` in metres).  The quaternion of A is
    normalized first.  Float or AutoDiffXd scalars."""
    w1, x1, y1, z1 = (pose_WA[i] for i in range(4))
    if isinstance(w1, np.floating):
        w1, x1, y1, z1 = float(w1), float(x1), float(y1), float(z1)
    n = 1.0 / scalar_math(w1).sqrt(w1 * w1 + x1 * x1 + y1 * y1 + z1 * z1)
    w1, x1, y1, z1 = w1 * n, x1 * n, y1 * n, z1 * n
    rx, ry, rz = rotate_by_quaternion(w1, x1, y1, z1, *p_AB)
    return np.array([*hamilton_product(w1, x1, y1, z1, *q_AB), pose_WA[4] + rx, pose_WA[5] + ry, pose_WA[6] + rz])


# --------------------------------------------------------------------------- twists


def spatial_velocity_from_twist(V_C) -> SpatialVelocity:
    """Drake ``SpatialVelocity`` (``[w; v]``) from a twist ``V_C = [v; w]`` (same frames)."""
    V_C = np.asarray(V_C)
    return SpatialVelocity(w=V_C[3:6], v=V_C[0:3])


def twist_from_spatial_velocity(V: SpatialVelocity) -> np.ndarray:
    """Twist ``[v; w]`` from a Drake ``SpatialVelocity`` (``[w; v]``) (same frames)."""
    return np.concatenate([V.translational(), V.rotational()])


def skew(w) -> np.ndarray:
    """The 3x3 matrix ``[w]x`` with ``[w]x a = w x a`` (float or AutoDiffXd entries)."""
    zero = 0.0 * w[0]
    return np.array([[zero, -w[2], w[1]], [w[2], zero, -w[0]], [-w[1], w[0], zero]])


def twist_transformation(X_AB: RigidTransform) -> np.ndarray:
    """6x6 matrix mapping a body twist ``[v; w]`` of frame B (in B) to the twist of frame A
    rigidly attached to it, expressed in A: ``V_A = twist_transformation(X_AB) @ V_B``.

    This is ViSP's ``vpVelocityTwistMatrix(aMb)``: ``[[R, [p]x R], [0, R]]`` with
    ``R = R_AB`` and ``p = p_AB``.
    """
    R = X_AB.rotation().matrix()
    p = X_AB.translation()
    V = np.zeros((6, 6), dtype=R.dtype)
    V[:3, :3] = R
    V[:3, 3:] = skew(p) @ R
    V[3:, 3:] = R
    return V


def se3_exp_pose_increment(V_C, dt):
    """Pose increment ``X_C0C1 = exp(dt * V_C^)`` of a frame C moving with a constant body
    twist ``V_C = [v; w]`` (of C, expressed in C) for ``dt`` seconds.

    Returns ``(q, p)``: tuples with the quaternion ``[w, x, y, z]`` of ``R_C0C1`` and the
    position ``p_C0C1`` (m).  Closed form (the SE(3) exponential): ``R = exp([phi]x)``,
    ``p = V u``, ``V = I + c1 [phi]x + c2 [phi]x^2`` with ``phi = w dt``, ``u = v dt``,
    ``a = |phi|``, ``c1 = (1 - cos a)/a^2 = 2 (sin(a/2)/a)^2`` (the half-angle form: no
    cancellation) and ``c2 = (a - sin a)/a^3``, which cancels for small a and so is a Taylor
    series below :data:`SERIES_ANGLE`.  Written in scalar arithmetic because it runs once per
    controller sample; it also accepts AutoDiffXd scalars.
    """
    vx, vy, vz, wx, wy, wz = (V_C[i] for i in range(6))
    if isinstance(vx, np.floating):
        vx, vy, vz, wx, wy, wz = (float(c) for c in (vx, vy, vz, wx, wy, wz))
    ax, ay, az = wx * dt, wy * dt, wz * dt
    ux, uy, uz = vx * dt, vy * dt, vz * dt
    a2 = ax * ax + ay * ay + az * az
    if scalar_value(a2) < SERIES_ANGLE * SERIES_ANGLE:
        sh, ch, c2 = exp_coefficients_series(a2)  # no sqrt at a = 0: AutoDiff derivatives stay finite
    else:
        m = scalar_math(a2)
        a = m.sqrt(a2)
        sh = m.sin(0.5 * a) / a  # sin(a/2)/a
        ch = m.cos(0.5 * a)
        c2 = (a - m.sin(a)) / (a2 * a)
    return increment_from_coefficients(ax, ay, az, ux, uy, uz, sh, ch, c2)


def exp_coefficients_series(a2):
    """``(sin(a/2)/a, cos(a/2), (a - sin a)/a^3)`` as Taylor series in ``a2 = a^2`` to a^8: the
    coefficients of :func:`se3_exp_pose_increment` below :data:`SERIES_ANGLE` (elementwise for
    arrays: the batched camera uses it too)."""
    sh = 0.5 + a2 * (-1.0 / 48.0 + a2 * (1.0 / 3840.0 + a2 * (-1.0 / 645120.0 + a2 / 185794560.0)))
    ch = 1.0 + a2 * (-1.0 / 8.0 + a2 * (1.0 / 384.0 + a2 * (-1.0 / 46080.0 + a2 / 10321920.0)))
    c2 = 1.0 / 6.0 + a2 * (-1.0 / 120.0 + a2 * (1.0 / 5040.0 + a2 * (-1.0 / 362880.0 + a2 / 39916800.0)))
    return sh, ch, c2


def increment_from_coefficients(ax, ay, az, ux, uy, uz, sh, ch, c2):
    """``(q, p)`` tuples of the SE(3) exponential of ``phi = (ax, ay, az)`` (rad) and ``u =
    (ux, uy, uz)`` (m) from its coefficients ``sh = sin(a/2)/a``, ``ch = cos(a/2)``, ``c2 = (a -
    sin a)/a^3``: ``q = (ch, sh phi)``, ``p = u + c1 phi x u + c2 phi x (phi x u)``.  Scalars or
    arrays (elementwise)."""
    c1 = 2.0 * sh * sh  # (1 - cos a)/a^2 = 2 sin^2(a/2)/a^2
    # phi x u and phi x (phi x u)
    cx1 = ay * uz - az * uy
    cy1 = az * ux - ax * uz
    cz1 = ax * uy - ay * ux
    cx2 = ay * cz1 - az * cy1
    cy2 = az * cx1 - ax * cz1
    cz2 = ax * cy1 - ay * cx1
    p = (ux + c1 * cx1 + c2 * cx2, uy + c1 * cy1 + c2 * cy2, uz + c1 * cz1 + c2 * cz2)
    q = (ch, sh * ax, sh * ay, sh * az)
    return q, p
