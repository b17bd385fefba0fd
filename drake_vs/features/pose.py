"""Pose features (PBVS): a translation and the theta-u of ``R_C*C``, from the pose ``X_CO``.

C is the current camera frame, C* the desired one, O the target; the measurement gives
``X_CO`` (measured, estimated or true) and the goal ``X_C*O``, so ``X_C*C = X_C*O X_CO^-1``.
Two variants of the translation (Chaumette & Hutchinson 2006, section V; ViSP
``vpFeatureTranslation::cdMc`` and ``cMo``):

* ``camera_in_desired``: ``s = (p_C*C, theta-u of R_C*C)``, ``s* = 0``.
  ``L = [[R_C*C, 0], [0, L_thetau]]``; the law ``v = -lambda R_C*C^T p_C*C``,
  ``w = -lambda theta u`` gives ``de/dt = -lambda e``: the camera's centre moves on the straight
  line to its goal.
* ``target_in_camera``: ``s = (p_CO, theta-u of R_C*C)``, ``s* = (p_C*O, 0)``.
  ``L = [[-I, [p_CO]x], [0, L_thetau]]``; ``w = -lambda theta u``,
  ``v = lambda (p_CO - p_C*O) + [p_CO]x w``: the target's origin moves on a straight line in C,
  hence on a straight image line.

``L_thetau`` is :func:`drake_vs.features.rotation.theta_u_interaction`; ``L_thetau theta u =
theta u``, which is why the rotation law is ``w = -lambda theta u`` in every depth mode.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from drake_vs.control_law import DepthMode
from drake_vs.features.base import FeatureUnavailable, Goal, Measurement, condition_number
from drake_vs.features.rotation import (
    cross3,
    quaternion_from_theta_u,
    quaternion_product,
    rotation_from_quaternion,
    rotation_from_theta_u,
    skew3,
    theta_u_from_quaternion,
    theta_u_interaction,
)
from drake_vs.se3 import scalar_value


class PbvsTranslation(str, Enum):
    CAMERA_IN_DESIRED = "camera_in_desired"
    TARGET_IN_CAMERA = "target_in_camera"


def _conjugate(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def desired_from_current(pose_CO, pose_DO):
    """``(q_DC, R_DC, p_DC)``: the current camera C in the desired camera D = C*, from the pose
    vectors of O in C and in D (float or AutoDiffXd; quaternions need not be unit)."""
    q_DC = quaternion_product(pose_DO[:4], _conjugate(pose_CO[:4]))
    R_DC = rotation_from_quaternion(q_DC)
    p_DC = pose_DO[4:7] - R_DC @ pose_CO[4:7]
    return q_DC, R_DC, p_DC


def compose_theta_u_error(tu, tu_star) -> np.ndarray:
    """Theta-u of ``R(tu*)^T R(tu)``: the rotation from the desired to the current
    orientation (a rotation composition, not ``tu - tu*``; exactly ``tu`` when ``tu* = 0``)."""
    if all(scalar_value(c) == 0.0 for c in tu_star):
        return np.asarray(tu)
    q = quaternion_product(_conjugate(quaternion_from_theta_u(tu_star)), quaternion_from_theta_u(tu))
    return theta_u_from_quaternion(q)


def rotation_error_of(s, s_star) -> np.ndarray:
    """The theta-u part (last three entries) of an error vector."""
    return compose_theta_u_error(s[3:6], s_star[3:6])


def require_pose(m: Measurement, g: Goal, who: str):
    if m.pose_CO is None:
        raise FeatureUnavailable(f"{who}: the measurement has no pose_CO (the law needs the pose of O in C)")
    if g.pose_CO is None:
        raise FeatureUnavailable(f"{who}: the goal has no pose_CO (the law needs the desired pose X_C*O)")


@dataclass(frozen=True)
class PoseFeatures:
    """PBVS features ``(t, theta u)``; see the module docstring."""

    translation: PbvsTranslation = PbvsTranslation.CAMERA_IN_DESIRED

    def __post_init__(self):
        object.__setattr__(self, "translation", PbvsTranslation(self.translation))

    def value(self, m: Measurement, g: Goal) -> np.ndarray:
        require_pose(m, g, "PBVS")
        q_DC, R_DC, p_DC = desired_from_current(m.pose_CO, g.pose_CO)
        t = p_DC if self.translation is PbvsTranslation.CAMERA_IN_DESIRED else m.pose_CO[4:7]
        return np.concatenate([t, theta_u_from_quaternion(q_DC)])

    def desired(self, g: Goal) -> np.ndarray:
        if self.translation is PbvsTranslation.CAMERA_IN_DESIRED:
            return np.zeros(6)
        return np.concatenate([g.pose_CO[4:7], np.zeros(3)])

    def error(self, s, s_star) -> np.ndarray:
        return np.concatenate([s[:3] - s_star[:3], rotation_error_of(s, s_star)])

    def depth(self, m, g):
        return None

    def desired_depth(self, m, g):
        return None

    def constant_depth(self, depth, value):
        raise ValueError("depth mode 'constant' does not apply to PBVS (its interaction matrix has no depth)")

    def interaction(self, s, depth=None) -> np.ndarray:
        tu = s[3:6]
        L = np.zeros((6, 6), dtype=np.result_type(s, float))
        L[3:, 3:] = theta_u_interaction(tu)
        if self.translation is PbvsTranslation.CAMERA_IN_DESIRED:
            L[:3, :3] = rotation_from_theta_u(tu)
        else:
            L[:3, :3] = -np.eye(3)
            L[:3, 3:] = skew3(s[:3])
        return L

    def closed_form_twist(self, m: Measurement, g: Goal, gain: float, depth_mode: DepthMode):
        """``(twist, condition)``: the law's closed form (before saturation) for the ``current``
        and ``desired`` depth modes (``L_hat = L(s)`` or ``L(s*)``), and cond(L_hat) (NaN for
        AutoDiffXd); ``None`` for the other modes (use the generic law)."""
        depth_mode = DepthMode(depth_mode)
        if depth_mode is not DepthMode.CURRENT and depth_mode is not DepthMode.DESIRED:
            return None
        require_pose(m, g, "PBVS")
        q_DC, R_DC, p_DC = desired_from_current(m.pose_CO, g.pose_CO)
        tu = theta_u_from_quaternion(q_DC)
        w = -gain * tu
        current = depth_mode is DepthMode.CURRENT
        if self.translation is PbvsTranslation.CAMERA_IN_DESIRED:
            v = -gain * (p_DC @ R_DC if current else p_DC)
            # L = blockdiag(R, L_thetau): singular values 1 and (theta/2) / sin(theta/2) (twice).
            condition = _theta_u_condition(tu) if current else 1.0
        else:
            p = m.pose_CO[4:7] if current else g.pose_CO[4:7]
            v = gain * (m.pose_CO[4:7] - g.pose_CO[4:7]) + cross3(p, w)
            if tu.dtype == object:
                condition = float("nan")
            else:
                L = _TARGET_IN_CAMERA_TEMPLATE.copy()
                L[:3, 3:] = skew3(p)
                L[3:, 3:] = theta_u_interaction(tu) if current else np.eye(3)
                condition = condition_number(L)
        return np.concatenate([v, w]), condition

    def regulated_point(self, m: Measurement, g: Goal, k, R_inc):
        """``(p_CP, p_NP)``: the position in the current camera C of the scene point P whose path
        this law makes straight (C*'s origin, or O's), and its position in the next camera N
        when the error has been scaled by ``k`` and the camera turned by ``R_inc = R_CN``
        (used by :mod:`drake_vs.features.exact_hold`)."""
        require_pose(m, g, "PBVS")
        if self.translation is PbvsTranslation.CAMERA_IN_DESIRED:
            _, R_DC, p_DC = desired_from_current(m.pose_CO, g.pose_CO)
            # p_CP = -R_DC^T p_DC; next: R_DN = R_DC R_inc and p_DN = k p_DC.
            p_CP = -(p_DC @ R_DC)
            return p_CP, (k * p_CP) @ R_inc
        p_CO, p_star = m.pose_CO[4:7], g.pose_CO[4:7]
        return p_CO, p_star + k * (p_CO - p_star)


def _theta_u_condition(tu) -> float:
    """cond(L_thetau) = (theta/2) / sin(theta/2) (NaN for AutoDiffXd)."""
    if tu.dtype == object:
        return float("nan")
    half = 0.5 * float(np.sqrt(tu @ tu))
    return half / np.sin(half) if half > 1e-8 else 1.0


_TARGET_IN_CAMERA_TEMPLATE = np.zeros((6, 6))
_TARGET_IN_CAMERA_TEMPLATE[:3, :3] = -np.eye(3)
