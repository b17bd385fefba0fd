"""The sampled form of the pose-based laws that is exact under a zero-order hold.

A camera that holds the body twist ``[v; w]`` for T seconds moves by ``exp(T [v; w]^)``: a screw,
so with ``v`` not parallel to ``w`` its centre leaves the straight line the continuous law
follows, and ``e_{k+1} != (1 - lambda T) e_k`` for the translation (the rotation error does
scale exactly: ``w = -lambda theta u`` keeps its axis).  For the laws whose features determine
the pose (PBVS, 2.5-D), the held twist that makes the next sample's error exactly
``(1 - lambda T) e_k`` has a closed form:

* rotation: ``w = -lambda e_w`` (unchanged), so ``R_CN = exp(-lambda T e_w)`` (N: the camera at the
  next sample);
* translation: the law's regulated scene point P (C*'s or O's origin, the 2.5-D reference
  point) is at ``p_CP`` now and must be at ``p_NP`` (its features scaled by ``1 - lambda T``), so
  the increment is ``p_CN = p_CP - R_CN p_NP`` and ``v = V(T w)^-1 p_CN / T``, V the SE(3)
  exponential's translation matrix.

As ``T -> 0``, ``V -> I`` and this tends to the continuous law.  Exactness needs the true pose
and a static target; the samples then lie on the continuous law's straight line (PBVS
``camera_in_desired``: the camera centre's positions at the sample instants are collinear).
"""

from __future__ import annotations

import numpy as np

from drake_vs.features.base import Goal, Measurement
from drake_vs.features.rotation import rotation_from_theta_u, se3_left_jacobian_inverse


def exact_hold_twist(feature_set, m: Measurement, g: Goal, gain: float, period: float) -> np.ndarray:
    """The held twist ``[v; w]`` (before saturation) that scales the error of ``feature_set``
    (a :class:`~drake_vs.features.pose.PoseFeatures` or
    :class:`~drake_vs.features.hybrid.HybridFeatures`) by exactly ``1 - gain * period`` over one
    period (see the module docstring)."""
    s, s_star = feature_set.value(m, g), feature_set.desired(g)
    e_w = feature_set.error(s, s_star)[3:6]
    w = -gain * e_w
    phi = period * w
    R_inc = rotation_from_theta_u(phi)
    p_CP, p_NP = feature_set.regulated_point(m, g, 1.0 - gain * period, R_inc)
    p_CN = p_CP - R_inc @ p_NP
    v = se3_left_jacobian_inverse(phi) @ p_CN / period
    return np.concatenate([v, w])
